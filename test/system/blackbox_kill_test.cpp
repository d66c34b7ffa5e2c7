// SPDX-License-Identifier: Apache-2.0
//
// The black box survives kill -9: a child process logs 1 kHz snapshots and events through the
// real writer, the parent kills it with SIGKILL mid-flight and reads the file back.  Every record
// the child had handed to the kernel is there, intact and in order, the newest is within 0.2 s of
// the kill, and divebuddy-blackbox turns the file into CSV and a PNG that cairo reads back.
#include <gtest/gtest.h>

#include <algorithm>
#include <cairo/cairo.h>
#include <cerrno>
#include <cinttypes>
#include <cmath>
#include <cstring>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>
#include <vector>

#include "../../firmware/blackbox.h"
#include "db_blackbox.h"
#include "test_proc.h"

namespace {

uint64_t mono_us()
{
	timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

// What the child tells the parent every 20 ms.
struct Report {
	uint64_t logged, written, dropped, synced;
	uint64_t max_unsynced_us; // most time a logged record has waited to be covered by fdatasync
	uint64_t sync_max_us;
	uint64_t t_newest_us; // t_us of the newest record logged
};

// The child's schedule: tick i logs a snapshot (seq i); every so often an event too, in this order.
int events_at(uint64_t i)
{
	return (i % 100 == 0) + (i % 250 == 0) + (i % 400 == 0) + (i % 700 == 0);
}

[[noreturn]] void child(const std::string &path, int report_fd)
{
	blackbox b{};
	char err[BLACKBOX_ERR_LEN];
	blackbox_config cfg{};
	cfg.robot_id = "aqua-kill";
	cfg.firmware_id = "test";
	cfg.start_t_us = mono_us();
	if (blackbox_open(&b, path.c_str(), &cfg, err)) {
		fprintf(stderr, "child: %s\n", err);
		_exit(3);
	}
	timespec next;
	clock_gettime(CLOCK_MONOTONIC, &next);
	Report rep{};
	for (uint64_t i = 0; i < 20000; i++) { // 20 s at most: the parent kills it long before
		const uint64_t t = mono_us();
		db_bb_snapshot s{};
		s.mode = (uint32_t)(i / 250 % 2);
		s.depth_m = (float)(1.0 + 0.5 * std::sin((double)i * 1e-3 * 2));
		s.depth_target_m = 1.2f;
		s.roll_rad = (float)(0.1 * std::sin((double)i * 1e-3 * 5));
		s.pitch_rad = (float)(0.05 * std::cos((double)i * 1e-3 * 3));
		s.yaw_rad = (float)((double)i * 1e-4);
		for (int k = 0; k < DB_BB_EFFORTS; k++)
			s.effort[k] = (float)(0.8 * std::sin((double)i * 1e-3 * (k + 1)));
		s.battery_v = 16.0f;
		s.loop_overruns = (uint32_t)i; // the sequence number the parent checks
		blackbox_log_snapshot(&b, t, &s);
		if (i % 100 == 0)
			blackbox_log_text(&b, t, 6, "tick");
		if (i % 250 == 0)
			blackbox_log_mode(&b, t, (uint8_t)(i / 250 % 2 ? 0 : 1), (uint8_t)(i / 250 % 2), "schedule");
		if (i % 400 == 0)
			blackbox_log_failsafe(&b, t, 1, 2, i % 800 == 0, "vision link lost");
		if (i % 700 == 0)
			blackbox_log_command(&b, t, 76, 1, 191, 400, 0, "COMMAND_LONG ARM");
		struct blackbox_stats st;
		blackbox_stats(&b, &st);
		if (st.synced && t - st.synced_t_us > rep.max_unsynced_us)
			rep.max_unsynced_us = t - st.synced_t_us;
		if (i % 20 == 0) {
			rep.logged = st.logged, rep.written = st.written, rep.dropped = st.dropped, rep.synced = st.synced;
			rep.sync_max_us = st.sync_max_us;
			rep.t_newest_us = t;
			if (write(report_fd, &rep, sizeof rep) != (ssize_t)sizeof rep)
				_exit(4);
		}
		next.tv_nsec += 1000000;
		if (next.tv_nsec >= 1000000000)
			next.tv_sec++, next.tv_nsec -= 1000000000;
		clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
	}
	_exit(5);
}

TEST(BlackBoxKill, ReadBackAfterKillDashNine)
{
	dbtest::TempDir dir;
	const std::string path = dir.file("kill.dbb");
	int p[2];
	ASSERT_EQ(pipe(p), 0);
	const uint64_t t_start = mono_us();
	pid_t pid = fork();
	ASSERT_GE(pid, 0);
	if (pid == 0) {
		close(p[0]);
		child(path, p[1]);
	}
	close(p[1]);
	Report last{};
	size_t reports = 0;
	auto take = [&](int timeout_ms) {
		pollfd pf{p[0], POLLIN, 0};
		if (poll(&pf, 1, timeout_ms) <= 0)
			return false;
		Report r;
		ssize_t k = read(p[0], &r, sizeof r);
		if (k != (ssize_t)sizeof r)
			return false;
		last = r, reports++;
		return true;
	};
	while (mono_us() - t_start < 1500000)
		take(10);
	ASSERT_EQ(kill(pid, SIGKILL), 0);
	const uint64_t t_kill = mono_us();
	int status = 0;
	ASSERT_EQ(waitpid(pid, &status, 0), pid);
	ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "child status " << status;
	while (take(0)) {
	}
	close(p[0]);
	ASSERT_GT(reports, 10u) << "the child reported";
	EXPECT_EQ(last.dropped, 0u) << "the ring never filled";

	// Read back.
	std::string s = dbtest::slurp(path);
	db_bb_reader r;
	db_bb_reader_init(&r, s.data(), s.size());
	ASSERT_TRUE(r.have_header);
	EXPECT_STREQ(r.header.robot_id, "aqua-kill");
	db_bb_record rec;
	uint64_t seq = 0, records = 0, last_t = 0;
	int events_pending = 0;
	while (db_bb_reader_next(&r, &rec) == 1) {
		records++;
		EXPECT_GE(rec.t_us, last_t) << "in time order";
		last_t = rec.t_us;
		if (rec.kind == DB_BB_KIND_SNAPSHOT) {
			EXPECT_EQ(events_pending, 0) << "events of tick " << seq - 1 << " missing";
			ASSERT_EQ(rec.u.snapshot.loop_overruns, seq) << "snapshots contiguous";
			events_pending = events_at(seq);
			seq++;
		} else {
			ASSERT_NE(rec.kind, DB_BB_KIND_LOST);
			EXPECT_GT(events_pending--, 0) << "unexpected " << db_bb_kind_name(rec.kind) << " after seq " << seq;
		}
	}
	// Every record until the last is intact: the only damage allowed is a torn final record.
	EXPECT_EQ(r.stats.crc_failures, 0u);
	EXPECT_LE(r.stats.gaps, 1u);
	EXPECT_LT(r.stats.bytes_skipped, (uint64_t)DB_BB_RECORD_MAX);
	if (r.stats.bytes_skipped) {
		EXPECT_TRUE(r.stats.truncated_tail);
	}
	EXPECT_GE(records, last.written) << "everything the child had handed to the kernel is in the file";
	EXPECT_LE(records, last.logged + 200) << "no more than the child logged (plus its last 20 ms)";
	ASSERT_GT(last_t, 0u);
	const double lag_s = ((double)t_kill - (double)last_t) * 1e-6;
	// What the black box lost of what the child had logged by its last report: < 0.2 s always.
	EXPECT_GE(last_t + 200000, last.t_newest_us) << "newest record older than 0.2 s before the last report";
	// Against the kill itself, as long as the child was not descheduled (a loaded 2-core VM).
	const bool child_on_time = t_kill - last.t_newest_us < 50000;
	if (child_on_time) {
		EXPECT_LT(lag_s, 0.2) << "newest record " << lag_s << " s before the kill";
	} else {
		printf("[blackbox] note: the child had logged nothing for %.0f ms before the kill (descheduled)\n",
		       ((double)t_kill - (double)last.t_newest_us) * 1e-3);
	}
	EXPECT_LT(last.max_unsynced_us, 1000000u) << "power-loss window";
	printf("[blackbox] kill -9 after %.2f s: %" PRIu64 " records (%" PRIu64 " snapshots) read back, last %.1f ms before "
	       "the kill; last report: %" PRIu64 " logged, %" PRIu64 " written; torn tail %" PRIu64 " bytes; "
	       "power-loss window (max unsynced) %.1f ms, longest fdatasync %.1f ms\n",
	       (double)(t_kill - t_start) * 1e-6, records, seq, lag_s * 1e3, last.logged, last.written,
	       r.stats.bytes_skipped, (double)last.max_unsynced_us * 1e-3, (double)last.sync_max_us * 1e-3);

	// The tool: CSV (snapshots + events), PNG and summary.
	const std::string csv = dir.file("kill.csv"), png = dir.file("kill.png");
	auto res = dbtest::run({dbtest::bin("divebuddy-blackbox"), path, "--csv", csv, "--png", png, "--summary"});
	ASSERT_EQ(res.status, 0) << res.err;
	EXPECT_NE(res.out.find("SNAPSHOT " + std::to_string(seq)), std::string::npos) << res.out;
	std::string c = dbtest::slurp(csv), e = dbtest::slurp(dir.file("kill-events.csv"));
	EXPECT_EQ(c.rfind("t_us,t_s,mode,", 0), 0u) << "CSV header";
	EXPECT_EQ((uint64_t)std::count(c.begin(), c.end(), '\n'), seq + 1) << "header + one row per snapshot";
	EXPECT_EQ((uint64_t)std::count(e.begin(), e.end(), '\n'), records - seq + 1) << "header + one row per event";
	EXPECT_NE(e.find("MODE"), std::string::npos);
	EXPECT_NE(e.find("\"vision link lost\""), std::string::npos);
	std::string img = dbtest::slurp(png);
	ASSERT_GE(img.size(), 8u);
	EXPECT_EQ(img.compare(0, 8, "\x89PNG\r\n\x1a\n", 8), 0) << "PNG signature";
	cairo_surface_t *sf = cairo_image_surface_create_from_png(png.c_str());
	EXPECT_EQ(cairo_surface_status(sf), CAIRO_STATUS_SUCCESS);
	EXPECT_EQ(cairo_image_surface_get_width(sf), 1200);
	EXPECT_EQ(cairo_image_surface_get_height(sf), 1000);
	cairo_surface_destroy(sf);
}

TEST(BlackBoxTool, UsageErrorsAndDamagedFiles)
{
	const std::string tool = dbtest::bin("divebuddy-blackbox");
	auto r = dbtest::run({tool});
	EXPECT_EQ(r.status, 2);
	EXPECT_NE(r.err.find("no FILE given"), std::string::npos) << r.err;
	r = dbtest::run({tool, "--bogus", "x"});
	EXPECT_EQ(r.status, 2);
	EXPECT_NE(r.err.find("usage:"), std::string::npos) << r.err;
	r = dbtest::run({tool, "a", "b"});
	EXPECT_EQ(r.status, 2);
	r = dbtest::run({tool, "--help"});
	EXPECT_EQ(r.status, 0);
	EXPECT_NE(r.out.find("usage: "), std::string::npos);

	dbtest::TempDir dir;
	r = dbtest::run({tool, dir.file("missing.dbb")});
	EXPECT_EQ(r.status, 1);
	// Garbage: nothing readable.
	const std::string junk = dir.file("junk.dbb");
	{
		std::string g(10000, '\0');
		for (size_t i = 0; i < g.size(); i++)
			g[i] = (char)(i * 2654435761u >> 13);
		FILE *f = fopen(junk.c_str(), "wb");
		fwrite(g.data(), 1, g.size(), f);
		fclose(f);
	}
	r = dbtest::run({tool, junk, "--summary"});
	EXPECT_EQ(r.status, 1) << r.out << r.err;
	EXPECT_NE(r.err.find("nothing readable"), std::string::npos) << r.err;
	// A real file with a corrupt middle and a torn tail: converted, with a warning.
	const std::string bb = dir.file("d.dbb");
	{
		blackbox b{};
		char err[BLACKBOX_ERR_LEN];
		ASSERT_EQ(blackbox_open(&b, bb.c_str(), nullptr, err), 0) << err;
		db_bb_snapshot s{};
		for (uint32_t i = 0; i < 50; i++) {
			s.depth_m = 0.1f * (float)i;
			blackbox_log_snapshot(&b, 1000u * i, &s);
		}
		blackbox_log_failsafe(&b, 50000, 3, 1, true, "leak");
		ASSERT_EQ(blackbox_close(&b), 0);
	}
	std::string d = dbtest::slurp(bb);
	d[DB_BB_HEADER_LEN + 5 * (DB_BB_FRAME_OVERHEAD + DB_BB_SNAPSHOT_LEN) + 20] ^= 0x55;
	d.resize(d.size() - 3);
	{
		FILE *f = fopen(bb.c_str(), "wb");
		fwrite(d.data(), 1, d.size(), f);
		fclose(f);
	}
	const std::string csv = dir.file("d.csv"), ev = dir.file("ev.csv"), png = dir.file("d.png");
	r = dbtest::run({tool, bb, "--csv", csv, "--events", ev, "--png", png, "--summary"});
	EXPECT_EQ(r.status, 0) << r.err;
	EXPECT_NE(r.err.find("warning"), std::string::npos) << r.err;
	EXPECT_NE(r.out.find("1 CRC failures"), std::string::npos) << r.out;
	EXPECT_NE(r.out.find("torn tail: yes"), std::string::npos) << r.out;
	std::string c = dbtest::slurp(csv);
	EXPECT_EQ(std::count(c.begin(), c.end(), '\n'), 1 + 49) << "one snapshot lost to the corrupt byte";
	std::string e = dbtest::slurp(ev);
	EXPECT_EQ(std::count(e.begin(), e.end(), '\n'), 1) << "the torn FAILSAFE is gone: header only";
}

} // namespace
