// SPDX-License-Identifier: Apache-2.0
//
// Real-time execution: the fixed-period schedule on the fake clock (absolute deadlines, a missed
// period skipped and counted, never run in a burst; tick duration; the sustained-overrun alarm),
// rt_setup's degradation without privileges and its effect with root (each in a forked child, so
// this process keeps its scheduling), the host board (real clock, non-blocking UDP link, bounded
// receive queue with drop counters, fake sensors) and divebuddy-control's real-time options.
// Nothing here asserts a duration: these machines are noisy.  Run from the repository root.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <netinet/in.h>
#include <sched.h>
#include <string>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

#include "../../firmware/control.h"
#include "../../firmware/control_config.h"
#include "../../firmware/loopstats.h"
#include "../../firmware/rt.h"
#include "db_mav.h"
#include "db_robot.h"
#include "hal.h"
#include "hal_backends.h"
#include "hal_fake.h"
#include "test_proc.h"

namespace {

// ---- the schedule on the fake clock --------------------------------------------------------

struct Script {
	hal_fake *f;
	std::vector<uint64_t> woke;      // now_us of every tick
	std::vector<uint64_t> late_us;   // late_us for the sleep after tick i (0 past the end)
	std::vector<uint64_t> busy_us;   // how long tick i "takes" (the fake clock moves on)
};

void scripted_tick(void *user, uint64_t now_us)
{
	auto *s = static_cast<Script *>(user);
	size_t i = s->woke.size();
	s->woke.push_back(now_us);
	if (i < s->busy_us.size())
		s->f->now_us += s->busy_us[i];
	s->f->late_us = i < s->late_us.size() ? s->late_us[i] : 0;
}

class Schedule : public ::testing::Test {
protected:
	void SetUp() override
	{
		const hal_board_config bc = {"fake", nullptr, nullptr};
		char err[256] = "";
		ASSERT_EQ(hal_board_open(&bc, &board_, err), 0) << err;
		script_.f = hal_fake_of(&board_);
		ASSERT_NE(script_.f, nullptr);
	}
	void TearDown() override { hal_board_close(&board_); }
	void run(unsigned ticks)
	{
		for (unsigned i = 0; i < ticks; i++)
			ASSERT_EQ(rt_loop_step(&loop_, &board_.clock, scripted_tick, &script_), 0) << "step " << i;
	}
	hal_board board_;
	Script script_;
	static rt_loop loop_;
};
rt_loop Schedule::loop_;

TEST_F(Schedule, OnTimeTicksFollowAbsoluteDeadlines)
{
	rt_loop_init(&loop_, 1000, 5000, 50, 1000000);
	run(10);
	ASSERT_EQ(script_.woke.size(), 10u);
	for (unsigned i = 0; i < 10; i++)
		EXPECT_EQ(script_.woke[i], 5000 + 1000 * i) << "tick " << i;
	EXPECT_EQ(loop_.ticks, 10u);
	EXPECT_EQ(loop_.missed, 0u);
	EXPECT_EQ(loop_.deadline_us, 15000u);
	EXPECT_EQ(loop_.wake_interval.max_ns, 0u);
	EXPECT_EQ(loop_.wake_interval.count, 10u);
}

TEST_F(Schedule, ALateWakeUpSkipsTheMissedPeriodsInsteadOfBursting)
{
	rt_loop_init(&loop_, 1000, 0, 50, 1000000);
	// Tick 3 (deadline 3000) wakes 3.5 periods late, at 6500: the deadlines 4000, 5000 and 6000
	// have passed.  The next tick runs at 7000, and every tick after it on its own period.
	script_.late_us = {0, 0, 3500};
	run(8);
	const std::vector<uint64_t> expect = {0, 1000, 2000, 6500, 7000, 8000, 9000, 10000};
	EXPECT_EQ(script_.woke, expect);
	for (size_t i = 1; i < script_.woke.size(); i++)
		EXPECT_GE(script_.woke[i] - script_.woke[i - 1], 500u) << "a burst at tick " << i;
	EXPECT_EQ(loop_.missed, 3u);
	EXPECT_EQ(loop_.tick_interval.overruns, 3u) << "the whole tick's overruns are the missed periods";
	EXPECT_EQ(loop_.wake_interval.max_ns, 3500000u) << "wake-up latency 3.5 ms";
	EXPECT_EQ(loop_.ticks, 8u);
}

TEST_F(Schedule, ALongTickSkipsThePeriodsItOverran)
{
	rt_loop_init(&loop_, 1000, 0, 50, 1000000);
	// Tick 1 (at 1000) takes 2.5 ms: it ends at 3500, after the deadlines 2000 and 3000.
	script_.busy_us = {0, 2500};
	run(4);
	const std::vector<uint64_t> expect = {0, 1000, 4000, 5000};
	EXPECT_EQ(script_.woke, expect);
	EXPECT_EQ(loop_.missed, 2u);
	EXPECT_EQ(loop_.tick_interval.max_ns, 2500000u);
	EXPECT_EQ(loop_.wake_interval.max_ns, 0u) << "every tick woke at its deadline";
}

TEST_F(Schedule, AWakeUpExactlyAtTheNextDeadlineIsNotAMiss)
{
	rt_loop_init(&loop_, 1000, 0, 50, 1000000);
	script_.busy_us = {1000};
	run(2);
	const std::vector<uint64_t> expect = {0, 1000};
	EXPECT_EQ(script_.woke, expect);
	EXPECT_EQ(loop_.missed, 0u);
}

TEST_F(Schedule, SustainedOverrunsRaiseTheAlarm)
{
	// 5 missed periods within 100 ms.  Every tick ends 1.5 periods late: one miss per tick.
	rt_loop_init(&loop_, 1000, 0, 5, 100000);
	script_.busy_us.assign(20, 1500);
	run(4);
	EXPECT_EQ(loop_.missed, 4u);
	EXPECT_FALSE(loop_.overrun.alarm);
	run(1);
	EXPECT_TRUE(loop_.overrun.alarm) << "5 missed periods within the window";
	EXPECT_EQ(loop_.overrun.trips, 1u);
}

TEST_F(Schedule, OccasionalMissesDoNotRaiseTheAlarm)
{
	rt_loop_init(&loop_, 1000, 0, 5, 100000);
	// One late tick every 200 ticks: a miss every 200 ms, never 5 within 100 ms.
	for (int i = 0; i < 2000; i++)
		script_.late_us.push_back(i % 200 == 199 ? 1500 : 0);
	run(2000);
	EXPECT_GT(loop_.missed, 5u);
	EXPECT_FALSE(loop_.overrun.alarm);
}

TEST_F(Schedule, ClockErrorsPassThroughAndNothingRuns)
{
	rt_loop_init(&loop_, 1000, 0, 50, 1000000);
	script_.f->sleep_rc = -ESHUTDOWN;
	EXPECT_EQ(rt_loop_step(&loop_, &board_.clock, scripted_tick, &script_), -ESHUTDOWN);
	script_.f->sleep_rc = -EINTR;
	EXPECT_EQ(rt_loop_step(&loop_, &board_.clock, scripted_tick, &script_), -EINTR);
	EXPECT_TRUE(script_.woke.empty());
	EXPECT_EQ(loop_.ticks, 0u);
	EXPECT_EQ(loop_.deadline_us, 0u) << "the deadline stays for the retry";
}

TEST_F(Schedule, IntervalReportsAndResetsWhileTheRunTotalsKeepEverything)
{
	rt_loop_init(&loop_, 1000, 0, 50, 1000000);
	script_.late_us = {0, 200, 0, 0};
	run(5);
	loopstats_summary w, t;
	rt_loop_interval(&loop_, &w, &t);
	EXPECT_EQ(w.count, 5u);
	EXPECT_EQ(w.max_ns, 200000u);
	EXPECT_EQ(t.count, 5u);
	run(3);
	rt_loop_interval(&loop_, &w, nullptr);
	EXPECT_EQ(w.count, 3u);
	EXPECT_EQ(w.max_ns, 0u);
	EXPECT_EQ(loop_.wake.count, 8u);
	EXPECT_EQ(loop_.wake.max_ns, 200000u);
	EXPECT_EQ(loop_.tick.count, 8u);
}

// ---- rt_setup, in forked children ----------------------------------------------------------

struct ChildResult {
	int rc;
	rt_report report;
	int policy_after;
	long vmlck_kb;
	int only_cpu; // the single CPU in the affinity mask, or -1
	char msg[512];
};

long vmlck_kb()
{
	std::ifstream in("/proc/self/status");
	std::string line;
	while (std::getline(in, line))
		if (line.rfind("VmLck:", 0) == 0)
			return std::stol(line.substr(6));
	return -1;
}

// Run fn in a child and bring its ChildResult back through a pipe.
template <typename Fn> bool in_child(Fn fn, ChildResult *out)
{
	int p[2];
	if (pipe(p))
		return false;
	pid_t pid = fork();
	if (pid == 0) {
		close(p[0]);
		ChildResult r{};
		fn(&r);
		r.policy_after = sched_getscheduler(0);
		r.vmlck_kb = vmlck_kb();
		cpu_set_t set;
		r.only_cpu = -1;
		if (sched_getaffinity(0, sizeof set, &set) == 0 && CPU_COUNT(&set) == 1)
			for (int c = 0; c < CPU_SETSIZE; c++)
				if (CPU_ISSET(c, &set))
					r.only_cpu = c;
		ssize_t n = write(p[1], &r, sizeof r);
		_exit(n == (ssize_t)sizeof r ? 0 : 1);
	}
	close(p[1]);
	ssize_t n = read(p[0], out, sizeof *out);
	close(p[0]);
	int st = 0;
	waitpid(pid, &st, 0);
	return n == (ssize_t)sizeof *out && WIFEXITED(st) && WEXITSTATUS(st) == 0;
}

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAsan = true;
#else
constexpr bool kAsan = false;
#endif

TEST(RtSetup, WithoutPrivilegesItDegradesAndSaysSo)
{
	ChildResult r{};
	ASSERT_TRUE(in_child(
		[](ChildResult *r) {
			// No real-time priority and no locked memory allowed; then become nobody.
			struct rlimit zero = {0, 0};
			setrlimit(RLIMIT_RTPRIO, &zero);
			setrlimit(RLIMIT_MEMLOCK, &zero);
			if (geteuid() == 0 && (setgid(65534) || setuid(65534))) {
				r->rc = 12345;
				return;
			}
			rt_config cfg = {10, -1, true, 0};
			r->rc = rt_setup(&cfg, &r->report, r->msg, sizeof r->msg);
		},
		&r));
	ASSERT_NE(r.rc, 12345) << "could not drop root in the child";
	EXPECT_EQ(r.rc, -EPERM) << r.msg;
	EXPECT_EQ(r.report.scheduler, RT_NO_PRIVILEGE);
	EXPECT_EQ(r.report.scheduler_err, -EPERM);
	EXPECT_EQ(r.policy_after, SCHED_OTHER);
	EXPECT_NE(std::string(r.msg).find("running at normal priority: SCHED_FIFO needs root or CAP_SYS_NICE"),
		  std::string::npos)
		<< r.msg;
	EXPECT_EQ(r.report.memory, kAsan ? RT_UNSUPPORTED : RT_NO_PRIVILEGE);
	EXPECT_NE(std::string(r.msg).find("memory not locked"), std::string::npos) << r.msg;
	EXPECT_NE(r.report.pm_qos, RT_ON) << "/dev/cpu_dma_latency is root's";
	EXPECT_EQ(std::string(r.msg).find('\n'), std::string::npos) << "one line: " << r.msg;
}

TEST(RtSetup, NothingRequestedIsNotAnError)
{
	rt_config cfg = {0, -1, false, -1};
	rt_report rep;
	char msg[256];
	EXPECT_EQ(rt_setup(&cfg, &rep, msg, sizeof msg), 0) << msg;
	EXPECT_EQ(rep.scheduler, RT_NOT_REQUESTED);
	EXPECT_EQ(rep.memory, RT_NOT_REQUESTED);
	EXPECT_EQ(rep.affinity, RT_NOT_REQUESTED);
	EXPECT_NE(std::string(msg).find("normal priority (not requested)"), std::string::npos) << msg;
}

TEST(RtSetup, ANonexistentCpuIsAnErrorNotADegradation)
{
	ChildResult r{};
	ASSERT_TRUE(in_child(
		[](ChildResult *r) {
			rt_config cfg = {0, CPU_SETSIZE - 1, false, -1};
			r->rc = rt_setup(&cfg, &r->report, r->msg, sizeof r->msg);
		},
		&r));
	EXPECT_EQ(r.rc, -EINVAL) << r.msg;
	EXPECT_EQ(r.report.affinity, RT_FAILED);
	EXPECT_NE(std::string(r.msg).find("not pinned to CPU"), std::string::npos) << r.msg;
}

TEST(RtSetup, AsRootTheLoopRunsUnderSchedFifoPinnedWithLockedMemory)
{
	if (geteuid() != 0)
		GTEST_SKIP() << "needs root (or CAP_SYS_NICE and CAP_IPC_LOCK)";
	ChildResult r{};
	ASSERT_TRUE(in_child(
		[](ChildResult *r) {
			rt_config cfg = {10, 0, !kAsan, 0};
			r->rc = rt_setup(&cfg, &r->report, r->msg, sizeof r->msg);
		},
		&r));
	if (r.report.scheduler == RT_NO_PRIVILEGE)
		GTEST_SKIP() << "root without CAP_SYS_NICE here: " << r.msg;
	EXPECT_EQ(r.rc, r.report.pm_qos == RT_UNSUPPORTED ? -EPERM : 0) << r.msg; // under ASan lock_memory is off here, so nothing is refused
	EXPECT_EQ(r.policy_after, SCHED_FIFO);
	EXPECT_EQ(r.report.priority, 10);
	EXPECT_EQ(r.only_cpu, 0);
	EXPECT_NE(std::string(r.msg).find("SCHED_FIFO priority 10"), std::string::npos) << r.msg;
	if (r.report.pm_qos != RT_UNSUPPORTED) { // no /dev/cpu_dma_latency in some containers
		EXPECT_EQ(r.report.pm_qos, RT_ON) << r.msg;
	}
	if (!kAsan) {
		EXPECT_EQ(r.report.memory, RT_ON);
		EXPECT_GT(r.vmlck_kb, 0) << "VmLck in /proc/self/status";
		EXPECT_GE(r.vmlck_kb, RT_STACK_PREFAULT_BYTES / 1024) << "the prefaulted stack is locked";
	}
}

// ---- the host board --------------------------------------------------------------------------

int udp_socket(uint16_t *port)
{
	int fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
	sockaddr_in a{};
	a.sin_family = AF_INET;
	a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
	if (bind(fd, (sockaddr *)&a, sizeof a))
		return -1;
	socklen_t len = sizeof a;
	getsockname(fd, (sockaddr *)&a, &len);
	*port = ntohs(a.sin_port);
	timeval tv = {2, 0}; // a safety net so a broken link cannot hang the test
	setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
	return fd;
}

void send_to(int fd, uint16_t port, const void *buf, size_t len)
{
	sockaddr_in a{};
	a.sin_family = AF_INET;
	a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
	a.sin_port = htons(port);
	ASSERT_EQ(sendto(fd, buf, len, 0, (sockaddr *)&a, sizeof a), (ssize_t)len) << strerror(errno);
}

class HostBoard : public ::testing::Test {
protected:
	void SetUp() override
	{
		peer_fd_ = udp_socket(&peer_port_);
		ASSERT_GE(peer_fd_, 0);
		std::string peer = "127.0.0.1:" + std::to_string(peer_port_);
		hal_udp_config u = {"127.0.0.1:0", peer.c_str(), rcvbuf_};
		const hal_board_config bc = {"host", nullptr, nullptr};
		char err[256] = "";
		ASSERT_EQ(hal_host_open_udp(&bc, &u, &board_, err), 0) << err;
		opened_ = true;
		hal_udp_stats st;
		ASSERT_EQ(hal_udp_link_stats(&board_.link, &st), 0);
		port_ = st.port;
		ASSERT_NE(port_, 0);
	}
	void TearDown() override
	{
		if (opened_)
			hal_board_close(&board_);
		if (peer_fd_ >= 0)
			close(peer_fd_);
	}
	hal_udp_stats stats()
	{
		hal_udp_stats st{};
		EXPECT_EQ(hal_udp_link_stats(&board_.link, &st), 0);
		return st;
	}
	int rcvbuf_ = 0;
	hal_board board_{};
	bool opened_ = false;
	int peer_fd_ = -1;
	uint16_t peer_port_ = 0, port_ = 0;
};

TEST_F(HostBoard, OpensByNameWithTheDefaults)
{
	// hal_board_open("host") binds HAL_UDP_DEFAULT_BIND; that port may be taken on a shared
	// machine, which is the only acceptable failure.
	const hal_board_config bc = {"host", nullptr, nullptr};
	hal_board b;
	char err[256] = "";
	int rc = hal_board_open(&bc, &b, err);
	if (rc == -EADDRINUSE)
		GTEST_SKIP() << err;
	ASSERT_EQ(rc, 0) << err;
	hal_udp_stats st;
	ASSERT_EQ(hal_udp_link_stats(&b.link, &st), 0);
	EXPECT_EQ(st.port, 14660);
	EXPECT_NE(hal_host_fake(&b), nullptr);
	hal_board_close(&b);
}

TEST_F(HostBoard, BadAddressesAreRefusedWithTheReason)
{
	const hal_board_config bc = {"host", nullptr, nullptr};
	hal_board b;
	char err[256] = "";
	hal_udp_config bad_bind = {"nohost:x", nullptr, 0};
	EXPECT_EQ(hal_host_open_udp(&bc, &bad_bind, &b, err), -EINVAL);
	EXPECT_NE(std::string(err).find("nohost:x"), std::string::npos) << err;
	hal_udp_config bad_peer = {"127.0.0.1:0", "14661", 0};
	EXPECT_EQ(hal_host_open_udp(&bc, &bad_peer, &b, err), -EINVAL);
	EXPECT_NE(std::string(err).find("HOST:PORT"), std::string::npos) << err;
}

TEST_F(HostBoard, ReceivesAndSendsDatagramsWithoutBlocking)
{
	uint8_t buf[HAL_LINK_MTU];
	EXPECT_EQ(hal_link_recv(&board_.link, buf, sizeof buf), -EAGAIN) << "nothing pending: no wait";

	const char hello[] = "hello control";
	send_to(peer_fd_, port_, hello, sizeof hello);
	int n = hal_link_recv(&board_.link, buf, sizeof buf);
	ASSERT_EQ(n, (int)sizeof hello);
	EXPECT_EQ(std::memcmp(buf, hello, sizeof hello), 0);
	EXPECT_EQ(hal_link_recv(&board_.link, buf, sizeof buf), -EAGAIN);

	const char tm[] = "telemetry";
	ASSERT_EQ(hal_link_send(&board_.link, tm, sizeof tm), 0);
	char got[64] = {0};
	ASSERT_EQ(recv(peer_fd_, got, sizeof got, 0), (ssize_t)sizeof tm) << "sent to the --udp-peer";
	EXPECT_STREQ(got, tm);

	std::vector<uint8_t> big(HAL_LINK_MTU + 1);
	EXPECT_EQ(hal_link_send(&board_.link, big.data(), big.size()), -EMSGSIZE);

	hal_udp_stats st = stats();
	EXPECT_EQ(st.rx_datagrams, 1u);
	EXPECT_EQ(st.tx_datagrams, 1u);
	EXPECT_EQ(st.rx_dropped, 0u);
}

TEST_F(HostBoard, ALongDatagramIsTruncatedAndCounted)
{
	std::vector<uint8_t> big(600, 0xab);
	send_to(peer_fd_, port_, big.data(), big.size());
	uint8_t buf[HAL_LINK_MTU];
	EXPECT_EQ(hal_link_recv(&board_.link, buf, sizeof buf), HAL_LINK_MTU);
	EXPECT_EQ(stats().rx_truncated, 1u);
}

TEST_F(HostBoard, TheClockIsMonotonicAndSleepsToAbsoluteDeadlines)
{
	uint64_t a, b;
	ASSERT_EQ(hal_clock_now(&board_.clock, &a), 0);
	ASSERT_EQ(hal_clock_sleep_until(&board_.clock, a + 2000), 0);
	ASSERT_EQ(hal_clock_now(&board_.clock, &b), 0);
	EXPECT_GE(b, a + 2000) << "woke before the deadline";
	EXPECT_EQ(hal_clock_sleep_until(&board_.clock, b - 1), 0) << "a past deadline returns at once";
}

TEST_F(HostBoard, FakeSensorsGiveFreshPlausibleSamplesEveryTick)
{
	hal_imu_sample i0, i1;
	hal_depth_sample d0, d1;
	ASSERT_EQ(hal_imu_read(&board_.imu, &i0), 0);
	ASSERT_EQ(hal_depth_read(&board_.depth, &d0), 0);
	uint64_t now;
	hal_clock_now(&board_.clock, &now);
	ASSERT_EQ(hal_clock_sleep_until(&board_.clock, now + 1000), 0);
	ASSERT_EQ(hal_imu_read(&board_.imu, &i1), 0);
	ASSERT_EQ(hal_depth_read(&board_.depth, &d1), 0);
	EXPECT_EQ(i1.seq, i0.seq + 1);
	EXPECT_EQ(d1.seq, d0.seq + 1);
	EXPECT_GT(d1.pressure_pa, 101325.0) << "under water";
	EXPECT_DOUBLE_EQ(i1.q_ned_frd[0], 1.0) << "level";
	ASSERT_NE(hal_host_fake(&board_), nullptr);
	EXPECT_EQ(hal_fake_of(&board_), nullptr) << "the clock is not the fake's";
}

class HostFlood : public HostBoard {
protected:
	void SetUp() override
	{
		rcvbuf_ = 4096; // a small queue, so a modest flood overflows it
		HostBoard::SetUp();
	}
};

TEST_F(HostFlood, TheLoopKeepsTickingReadsABoundedNumberPerTickAndDropsAreCounted)
{
	static db_robot robot;
	static control_config cfg;
	static control c;
	char err[CONTROL_CONFIG_ERR_LEN];
	ASSERT_EQ(db_robot_load("config/aqua.ini", &robot, err), 0) << err;
	ASSERT_EQ(control_config_load("config/control.ini", &cfg, err), 0) << err;
	cfg.allow_unsigned = true;
	ASSERT_EQ(control_init(&c, &robot, &cfg, &board_, nullptr, 1700000000000000ull), 0);

	// 2,000 heartbeats at once: far more than the bounded queue holds.
	db_mav gcs;
	ASSERT_EQ(db_mav_init(&gcs, DB_MAV_SYSID_GCS, 190, 0, nullptr, true, 1700000000000000ull), 0);
	uint8_t buf[MAVLINK_MAX_PACKET_LEN];
	for (int i = 0; i < 2000; i++) {
		uint16_t n = db_mav_heartbeat(&gcs, MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, 0, 0, 0, buf);
		send_to(peer_fd_, port_, buf, n);
	}

	static rt_loop loop;
	uint64_t now;
	hal_clock_now(&board_.clock, &now);
	rt_loop_init(&loop, c.period_us, now, 1000000, 1000000);
	const unsigned ticks = 20;
	auto tick = [](void *u, uint64_t t) { control_tick(static_cast<control *>(u), t); };
	for (unsigned i = 0; i < ticks / 2; i++)
		ASSERT_EQ(rt_loop_step(&loop, &board_.clock, tick, &c), 0);
	// A few more after the queue drained: each carries the kernel's drop count (SO_RXQ_OVFL).
	for (int i = 0; i < 5; i++) {
		uint16_t n = db_mav_heartbeat(&gcs, MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, 0, 0, 0, buf);
		send_to(peer_fd_, port_, buf, n);
	}
	for (unsigned i = ticks / 2; i < ticks; i++)
		ASSERT_EQ(rt_loop_step(&loop, &board_.clock, tick, &c), 0);
	EXPECT_EQ(c.count.ticks, ticks) << "the loop kept ticking";

	hal_udp_stats st = stats();
	EXPECT_GT(st.rx_datagrams, 0u);
	EXPECT_LE(st.rx_datagrams, 16u * ticks) << "at most 16 datagrams read per tick";
	EXPECT_GT(st.rx_dropped, 0u) << "the kernel dropped what the bounded queue could not hold";
	EXPECT_EQ(c.mav.stats.rx_datagrams, st.rx_datagrams);
	EXPECT_EQ(st.rx_datagrams + st.rx_dropped, 2005u) << "every datagram read or counted as dropped";
}

// ---- divebuddy-control's real-time options ---------------------------------------------------

// config/control.ini with these keys replaced (every other key as shipped).
std::string write_config(const dbtest::TempDir &t, const std::string &backend)
{
	const std::vector<std::pair<std::string, std::string>> set = {
		{"backend", backend}, {"priority", "0"}, {"cpu", "-1"}, {"lock_memory", "false"},
		{"allow_unsigned", "true"}};
	std::ifstream in("config/control.ini");
	std::string path = t.file("control.ini"), line;
	std::ofstream out(path);
	while (std::getline(in, line)) {
		for (const auto &kv : set)
			if (line.rfind(kv.first + " ", 0) == 0 || line.rfind(kv.first + "=", 0) == 0)
				line = kv.first + " = " + kv.second;
		out << line << "\n";
	}
	return path;
}

long json_number(const std::string &json, const std::string &key)
{
	size_t at = json.find("\"" + key + "\": ");
	return at == std::string::npos ? -1 : std::stol(json.substr(at + key.size() + 4));
}

TEST(ControlProgram, FakeBackendSkipsRealTimeAndRunsForTheGivenLoopTime)
{
	dbtest::TempDir t;
	auto r = dbtest::run({dbtest::bin("divebuddy-control"), "--config", write_config(t, "fake"),
			      "--run-for", "0.25", "--stats-json", t.file("stats.json")});
	ASSERT_EQ(r.status, 0) << r.err;
	EXPECT_NE(r.err.find("real-time set-up skipped"), std::string::npos) << r.err;
	std::string js = dbtest::slurp(t.file("stats.json"));
	EXPECT_EQ(json_number(js, "ticks"), 250) << js.substr(0, 400);
	EXPECT_EQ(json_number(js, "missed_periods"), 0);
	EXPECT_NE(js.find("\"wake_latency_ns\": {\"count\": 250"), std::string::npos) << js.substr(0, 400);
}

TEST(ControlProgram, HostBackendRunsInRealTimeAndReportsItsTiming)
{
	dbtest::TempDir t;
	auto r = dbtest::run({dbtest::bin("divebuddy-control"), "--config", write_config(t, "host"),
			      "--udp-port", "127.0.0.1:0", "--udp-peer", "127.0.0.1:9", "--run-for", "0.3",
			      "--stats-json", t.file("stats.json")});
	ASSERT_EQ(r.status, 0) << r.err;
	EXPECT_NE(r.err.find("real-time: normal priority (not requested)"), std::string::npos) << r.err;
	std::string js = dbtest::slurp(t.file("stats.json"));
	long ticks = json_number(js, "ticks"), missed = json_number(js, "missed_periods");
	EXPECT_GT(ticks, 0) << js.substr(0, 400);
	EXPECT_GE(ticks + missed, 300) << "every period of 0.3 s is either run or counted as missed";
	for (const char *k : {"wake_latency_ns", "tick_duration_ns", "p99", "wake_latency_us_histogram", "udp"})
		EXPECT_NE(js.find(k), std::string::npos) << k << " in " << js.substr(0, 400);
}

TEST(ControlProgram, RealTimeOptionsAreChecked)
{
	for (auto args : std::vector<std::vector<std::string>>{{"--rt-priority", "100"},
							      {"--cpu", "x"},
							      {"--run-for", "0"},
							      {"--udp-port", "14660"}}) {
		std::vector<std::string> argv = {dbtest::bin("divebuddy-control"), "--allow-unsigned",
						 "--backend", "fake"};
		argv.insert(argv.end(), args.begin(), args.end());
		auto r = dbtest::run(argv);
		EXPECT_EQ(r.status, 2) << args[0] << " " << args[1] << ": " << r.err;
		EXPECT_NE(r.err.find(args[0]), std::string::npos) << r.err;
	}
}

} // namespace
