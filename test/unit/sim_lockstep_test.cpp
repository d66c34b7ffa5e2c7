// SPDX-License-Identifier: Apache-2.0
//
// The simulator's side of the lockstep (sim/lockstep.cpp), against fake control and vision
// clients in this process: the relay to the vision stack announces exactly what arrives, a link
// cut passes nothing (also what was queued before it), accept() refuses roles not asked for,
// keeps one deadline whatever strangers do, and gives up when told to.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <chrono>
#include <cstring>
#include <netinet/in.h>
#include <string>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>
#include <vector>

#include "../../sim/lockstep.h"

namespace {

using db::sim::Lockstep;

double now_s()
{
	return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::string socket_path(const char *what)
{
	return "/tmp/divebuddy-ut-ls-" + std::to_string(getpid()) + "-" + what + ".sock";
}

int connect_to(const std::string &path)
{
	int fd = socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
	sockaddr_un sa{};
	sa.sun_family = AF_UNIX;
	std::snprintf(sa.sun_path, sizeof sa.sun_path, "%s", path.c_str());
	EXPECT_EQ(connect(fd, (sockaddr *)&sa, sizeof sa), 0) << std::strerror(errno);
	return fd;
}

// A client: connected, HELLO sent (the WELCOME is read after accept()).
int hello(const std::string &path, uint32_t role, uint16_t udp_port = 0)
{
	int fd = connect_to(path);
	sim_wire_hello h{};
	sim_wire_init(&h.h, SIM_WIRE_HELLO, sizeof h);
	h.role = role;
	h.pid = (uint32_t)getpid();
	h.udp_port = udp_port;
	EXPECT_EQ(send(fd, &h, sizeof h, 0), (ssize_t)sizeof h);
	return fd;
}

// Receive one message (waiting at most 2 s); its length, 0 when the peer closed, -1 on timeout.
long receive(int fd, std::vector<uint8_t> &buf)
{
	timeval tv{2, 0};
	setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
	buf.resize(SIM_WIRE_MAX_MSG);
	return recv(fd, buf.data(), buf.size(), 0);
}

int udp_socket(uint16_t &port)
{
	int fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
	sockaddr_in in{};
	in.sin_family = AF_INET;
	in.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
	socklen_t len = sizeof in;
	EXPECT_EQ(bind(fd, (sockaddr *)&in, sizeof in), 0);
	EXPECT_EQ(getsockname(fd, (sockaddr *)&in, &len), 0);
	port = ntohs(in.sin_port);
	return fd;
}

// The control client's ACT, sent ahead of the STEP it answers, carrying n datagrams of len bytes
// (the first byte of each: tag + i).
void send_act(int fd, unsigned n, size_t len, uint8_t tag)
{
	std::vector<uint8_t> m(sizeof(sim_wire_act));
	sim_wire_act a{};
	a.records = n;
	for (unsigned i = 0; i < n; i++) {
		sim_wire_record_header rh{SIM_WIRE_REC_DATAGRAM, (uint16_t)len};
		const uint8_t *p = (const uint8_t *)&rh;
		m.insert(m.end(), p, p + sizeof rh);
		std::vector<uint8_t> d(len, 0);
		d[0] = (uint8_t)(tag + i);
		m.insert(m.end(), d.begin(), d.end());
	}
	sim_wire_init(&a.h, SIM_WIRE_ACT, (uint32_t)m.size());
	std::memcpy(m.data(), &a, sizeof a);
	ASSERT_EQ(send(fd, m.data(), m.size(), 0), (ssize_t)m.size());
}

void send_vdone(int fd, uint64_t t_us, uint32_t sent)
{
	sim_wire_vdone d{};
	sim_wire_init(&d.h, SIM_WIRE_VDONE, sizeof d);
	d.time_us = t_us;
	d.datagrams_sent = sent;
	ASSERT_EQ(send(fd, &d, sizeof d, 0), (ssize_t)sizeof d);
}

struct Pair {
	Lockstep ls;
	std::string path;
	int control = -1, vision = -1, udp = -1;
	uint16_t udp_port = 0;
	std::vector<uint8_t> buf;

	explicit Pair(const char *what) : path(socket_path(what))
	{
		std::string err;
		EXPECT_TRUE(ls.open(path, 1, 100000, err)) << err;
		udp = udp_socket(udp_port);
		control = hello(path, SIM_WIRE_ROLE_CONTROL);
		vision = hello(path, SIM_WIRE_ROLE_VISION, udp_port);
		EXPECT_TRUE(ls.accept(true, true, 5, nullptr, err)) << err;
		EXPECT_GT(receive(control, buf), 0) << "WELCOME";
		EXPECT_GT(receive(vision, buf), 0) << "WELCOME";
	}
	~Pair()
	{
		for (int fd : {control, vision, udp})
			if (fd >= 0)
				close(fd);
	}
	// One control tick whose ACT carries n datagrams for the vision stack.
	void tick(uint64_t t_us, unsigned n, uint8_t tag)
	{
		send_act(control, n, 100, tag);
		sim_wire_step step{};
		step.time_us = t_us;
		db::sim::ActResult act;
		std::string err;
		ASSERT_TRUE(ls.control_exchange(step, act, err)) << err;
		ASSERT_GT(receive(control, buf), 0) << "STEP";
	}
	// The STEP just received: how many datagrams it carried.
	uint32_t step_records() const
	{
		sim_wire_step s;
		std::memcpy(&s, buf.data(), sizeof s);
		return s.records;
	}
	// One vision step; the datagrams_sent its VSTEP announced.
	uint32_t vstep(uint64_t t_us)
	{
		send_vdone(vision, t_us, 0);
		db::sim::VisionResult vr;
		std::string err;
		EXPECT_TRUE(ls.vision_exchange(t_us, 0, vr, err)) << err;
		EXPECT_GT(receive(vision, buf), 0) << "VSTEP";
		sim_wire_vstep v;
		std::memcpy(&v, buf.data(), sizeof v);
		return v.datagrams_sent;
	}
	// Datagrams waiting at the vision stack's UDP port, and the first byte of the last.
	unsigned drain_udp(uint8_t &last)
	{
		unsigned n = 0;
		uint8_t dg[2048];
		while (recv(udp, dg, sizeof dg, MSG_DONTWAIT) > 0) {
			last = dg[0];
			n++;
		}
		return n;
	}
};

// Long gaps between vision steps (a slow camera): many more datagrams than a UDP receive buffer
// holds.  Each VSTEP must announce exactly what arrives, so the vision stack never waits for a
// datagram the kernel dropped.
TEST(SimLockstep, VisionGetsExactlyWhatEachVstepAnnounces)
{
	Pair p("relay");
	for (unsigned k = 0; k < 20; k++)
		p.tick(k * 1000, 50, (uint8_t)k);
	const uint32_t announced = p.vstep(20000);
	uint8_t last = 0;
	const unsigned arrived = p.drain_udp(last);
	EXPECT_EQ(announced, Lockstep::kMaxVisionDatagramsPerStep) << "the per-step limit";
	EXPECT_EQ(arrived, announced) << "announced " << announced << ", arrived " << arrived;
	EXPECT_EQ(last, (uint8_t)(19 + 49)) << "the newest are kept, in order";
	EXPECT_EQ(p.ls.dropped_to_vision(), 1000 - Lockstep::kMaxVisionDatagramsPerStep);
	EXPECT_EQ(p.ls.relayed_to_vision(), Lockstep::kMaxVisionDatagramsPerStep);

	// Under the limit, everything goes, at the next VSTEP and not before.
	p.tick(21000, 5, 0);
	EXPECT_EQ(p.drain_udp(last), 0u) << "held until the VSTEP";
	EXPECT_EQ(p.vstep(22000), 5u);
	EXPECT_EQ(p.drain_udp(last), 5u);

	// The mission is over: nothing more relayed, nor counted as relayed.
	p.ls.stop_vision_relay();
	p.tick(23000, 5, 0);
	EXPECT_EQ(p.vstep(24000), 0u);
	EXPECT_EQ(p.drain_udp(last), 0u);
	EXPECT_EQ(p.ls.relayed_to_vision(), Lockstep::kMaxVisionDatagramsPerStep + 5);
}

// Datagrams from the vision stack queued for control before a cut are dropped when it comes.
TEST(SimLockstep, LinkCutDropsWhatWasQueuedBeforeIt)
{
	Pair p("cut");
	sockaddr_in relay{};
	relay.sin_family = AF_INET;
	relay.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
	relay.sin_port = htons(p.ls.relay_port());
	for (int i = 0; i < 3; i++) {
		uint8_t dg[20] = {(uint8_t)i};
		ASSERT_EQ(sendto(p.udp, dg, sizeof dg, 0, (sockaddr *)&relay, sizeof relay), (ssize_t)sizeof dg);
	}
	send_vdone(p.vision, 0, 3);
	db::sim::VisionResult vr;
	std::string err;
	ASSERT_TRUE(p.ls.vision_exchange(0, 0, vr, err)) << err;
	ASSERT_GT(receive(p.vision, p.buf), 0);
	// 3 datagrams wait for the control stack; the cut comes; the next STEP carries none of them
	// (and the ACT's 4 for the vision stack go nowhere either).
	p.ls.set_link_cut(true);
	p.tick(1000, 4, 0);
	EXPECT_EQ(p.step_records(), 0u) << "a cut passes nothing, also what was queued before it";
	EXPECT_EQ(p.ls.dropped_by_cut(), 3u + 4u);
	// 2 datagrams wait for the vision stack; the cut comes; its VSTEP announces none.
	p.ls.set_link_cut(false);
	p.tick(2000, 2, 0);
	p.ls.set_link_cut(true);
	EXPECT_EQ(p.vstep(3000), 0u);
	EXPECT_EQ(p.ls.dropped_by_cut(), 3u + 4u + 2u);
	uint8_t last;
	EXPECT_EQ(p.drain_udp(last), 0u);
	EXPECT_EQ(p.ls.relayed_to_control(), 0u);
	EXPECT_EQ(p.ls.relayed_to_vision(), 0u);
}

TEST(SimLockstep, ARoleNotAskedForIsRefused)
{
	Lockstep ls;
	const std::string path = socket_path("role");
	std::string err;
	ASSERT_TRUE(ls.open(path, 1, 100000, err)) << err;
	int vision = hello(path, SIM_WIRE_ROLE_VISION, 9);
	int control = hello(path, SIM_WIRE_ROLE_CONTROL);
	ASSERT_TRUE(ls.accept(true, false, 5, nullptr, err)) << err; // --no-vision
	EXPECT_TRUE(ls.has_control());
	EXPECT_FALSE(ls.has_vision()) << "a VISION hello accepted though no vision stack was asked for";
	std::vector<uint8_t> buf;
	EXPECT_EQ(receive(vision, buf), 0) << "refused: closed without a WELCOME";
	EXPECT_GT(receive(control, buf), 0);
	close(vision);
	close(control);
}

// Strangers neither delay the real client nor move the deadline; a silent one blocks nobody.
TEST(SimLockstep, AcceptKeepsOneDeadlineWhateverStrangersDo)
{
	Lockstep ls;
	const std::string path = socket_path("deadline");
	std::string err;
	ASSERT_TRUE(ls.open(path, 1, 100000, err)) << err;
	int silent = connect_to(path);
	int garbage = connect_to(path);
	ASSERT_EQ(send(garbage, "hi", 2, 0), 2);
	int control = hello(path, SIM_WIRE_ROLE_CONTROL);
	double t0 = now_s();
	ASSERT_TRUE(ls.accept(true, false, 5, nullptr, err)) << err;
	EXPECT_LT(now_s() - t0, 1.0) << "a silent stranger held up the real client";
	close(control);
	close(garbage);

	Lockstep ls2;
	const std::string path2 = socket_path("deadline2");
	ASSERT_TRUE(ls2.open(path2, 1, 100000, err)) << err;
	std::vector<int> strangers;
	t0 = now_s();
	// Strangers keep coming while it waits (from the abort hook, one each 50 ms), some silent,
	// some with a HELLO of no known role.
	double next = t0;
	auto more = [&](std::string &) {
		if (now_s() >= next) {
			next += 0.05;
			strangers.push_back(strangers.size() % 2 ? hello(path2, 99) : connect_to(path2));
		}
		return false;
	};
	EXPECT_FALSE(ls2.accept(true, false, 0.5, more, err));
	const double took = now_s() - t0;
	EXPECT_NE(err.find("no control stack connected within"), std::string::npos) << err;
	EXPECT_GE(took, 0.45);
	EXPECT_LT(took, 1.5) << "each stranger restarted the timeout";
	EXPECT_GE(strangers.size(), 5u);
	for (int fd : strangers)
		close(fd);
	close(silent);
}

TEST(SimLockstep, AcceptGivesUpWhenItsHookSaysSo)
{
	Lockstep ls;
	const std::string path = socket_path("abort");
	std::string err;
	ASSERT_TRUE(ls.open(path, 1, 100000, err)) << err;
	const double t0 = now_s();
	int calls = 0;
	auto stop = [&](std::string &why) {
		if (++calls < 3)
			return false;
		why = "divebuddy-control exited with status 2 before it connected";
		return true;
	};
	EXPECT_FALSE(ls.accept(true, true, 20, stop, err));
	EXPECT_EQ(err, "divebuddy-control exited with status 2 before it connected");
	EXPECT_LT(now_s() - t0, 1.0);
}

} // namespace
