// SPDX-License-Identifier: Apache-2.0
//
// The black box: its record format (common/blackbox_format.c: framing, CRC, every kind, the
// reader's resynchronisation after torn, corrupt and random bytes) and its writer
// (firmware/blackbox.c: files, the SPSC ring, drops when full, never blocking, fsync policy).
#include <gtest/gtest.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <fcntl.h>
#include <pthread.h>
#include <random>
#include <sched.h>
#include <string>
#include <sys/stat.h>
#include <thread>
#include <unistd.h>
#include <vector>

#include "../../firmware/blackbox.h"
#include "db_blackbox.h"
#include "test_proc.h"

namespace {

using bytes = std::vector<uint8_t>;

db_bb_snapshot make_snapshot(uint32_t seq)
{
	db_bb_snapshot s{};
	s.mode = seq % 2;
	s.failsafe_bits = 0x5u ^ seq;
	s.depth_m = 1.5f + 0.001f * (float)seq;
	s.depth_target_m = 2.0f;
	s.roll_rad = 0.01f, s.pitch_rad = -0.02f, s.yaw_rad = 3.1f;
	for (int i = 0; i < DB_BB_EFFORTS; i++)
		s.effort[i] = 0.1f * (float)i - 0.2f;
	for (int i = 0; i < DB_LEGS; i++) {
		s.leg_angle_rad[i] = 0.5f * (float)i;
		s.leg_target_rad[i] = 0.5f * (float)i + 0.01f;
		s.leg_current_a[i] = 1.0f + (float)i;
		s.leg_temp_c[i] = 30.0f + (float)i;
	}
	s.battery_v = 16.4f;
	s.loop_max_ns = 123456;
	s.loop_overruns = seq;
	return s;
}

void append_record(bytes &out, uint8_t kind, uint64_t t_us, const uint8_t *pl, uint16_t len)
{
	uint8_t rec[DB_BB_RECORD_MAX];
	size_t n = db_bb_frame(rec, sizeof rec, kind, t_us, pl, len);
	ASSERT_EQ(n, (size_t)DB_BB_FRAME_OVERHEAD + len);
	out.insert(out.end(), rec, rec + n);
}

bytes file_header()
{
	db_bb_file_header h{};
	h.version = DB_BB_VERSION;
	h.segment = 3;
	h.start_unix_us = 1765500000000000ull;
	h.start_t_us = 42;
	strcpy(h.robot_id, "aqua-1");
	strcpy(h.firmware_id, "fw-0.1");
	bytes out(DB_BB_HEADER_LEN);
	db_bb_header_encode(out.data(), &h);
	return out;
}

// One record of every kind; offsets[i] = where record i begins.
bytes every_kind(std::vector<size_t> *offsets = nullptr)
{
	bytes f = file_header();
	uint8_t pl[DB_BB_PAYLOAD_MAX];
	auto add = [&](uint8_t kind, uint64_t t, uint16_t len) {
		if (offsets)
			offsets->push_back(f.size());
		append_record(f, kind, t, pl, len);
	};
	add(DB_BB_KIND_MODE, 1000, db_bb_mode_encode(pl, 0, 1, "armed by vision"));
	add(DB_BB_KIND_COMMAND, 2000, db_bb_command_encode(pl, 76, 1, 191, 400, 0, "ARM"));
	add(DB_BB_KIND_FAILSAFE, 3000, db_bb_failsafe_encode(pl, 2, 1, true, "vision link lost"));
	add(DB_BB_KIND_FAULT, 4000, db_bb_text_encode(pl, 3, "leg FL over temperature"));
	add(DB_BB_KIND_TEXT, 5000, db_bb_text_encode(pl, 6, "operator: hello"));
	db_bb_snapshot s = make_snapshot(7);
	add(DB_BB_KIND_SNAPSHOT, 6000, db_bb_snapshot_encode(pl, &s));
	add(DB_BB_KIND_LOST, 7000, db_bb_lost_encode(pl, 12345678901ull));
	return f;
}

std::vector<db_bb_record> read_all(const bytes &f, db_bb_reader *r)
{
	std::vector<db_bb_record> out;
	db_bb_reader_init(r, f.data(), f.size());
	db_bb_record rec;
	while (db_bb_reader_next(r, &rec) == 1)
		out.push_back(rec);
	return out;
}

TEST(BlackBoxFormat, Crc32cCheckValue)
{
	EXPECT_EQ(db_bb_crc32c(0, "123456789", 9), 0xE3069283u) << "CRC-32C (Castagnoli) check value";
	EXPECT_EQ(db_bb_crc32c(db_bb_crc32c(0, "1234", 4), "56789", 5), 0xE3069283u) << "continued";
}

TEST(BlackBoxFormat, HeaderRoundTripAndRefusal)
{
	bytes f = file_header();
	db_bb_file_header h;
	ASSERT_EQ(db_bb_header_decode(f.data(), f.size(), &h), 0);
	EXPECT_EQ(h.version, DB_BB_VERSION);
	EXPECT_EQ(h.segment, 3u);
	EXPECT_EQ(h.start_unix_us, 1765500000000000ull);
	EXPECT_EQ(h.start_t_us, 42u);
	EXPECT_STREQ(h.robot_id, "aqua-1");
	EXPECT_STREQ(h.firmware_id, "fw-0.1");
	EXPECT_EQ(db_bb_header_decode(f.data(), f.size() - 1, &h), -ENODATA);
	f[20] ^= 1;
	EXPECT_EQ(db_bb_header_decode(f.data(), f.size(), &h), -EPROTO) << "CRC";
}

TEST(BlackBoxFormat, RoundTripOfEveryKind)
{
	bytes f = every_kind();
	db_bb_reader r;
	auto recs = read_all(f, &r);
	EXPECT_TRUE(r.have_header);
	ASSERT_EQ(recs.size(), 7u);
	EXPECT_EQ(r.stats.bytes_skipped, 0u);
	EXPECT_EQ(r.stats.crc_failures, 0u);
	EXPECT_FALSE(r.stats.truncated_tail);
	for (size_t i = 0; i < recs.size(); i++)
		EXPECT_EQ(recs[i].t_us, 1000 * (i + 1));
	EXPECT_EQ(recs[0].kind, DB_BB_KIND_MODE);
	EXPECT_EQ(recs[0].u.mode.from, 0);
	EXPECT_EQ(recs[0].u.mode.to, 1);
	EXPECT_STREQ(recs[0].text, "armed by vision");
	EXPECT_EQ(recs[1].kind, DB_BB_KIND_COMMAND);
	EXPECT_EQ(recs[1].u.command.msgid, 76u);
	EXPECT_EQ(recs[1].u.command.sysid, 1);
	EXPECT_EQ(recs[1].u.command.compid, 191);
	EXPECT_EQ(recs[1].u.command.command, 400);
	EXPECT_EQ(recs[1].u.command.result, 0);
	EXPECT_STREQ(recs[1].text, "ARM");
	EXPECT_EQ(recs[2].kind, DB_BB_KIND_FAILSAFE);
	EXPECT_EQ(recs[2].u.failsafe.id, 2);
	EXPECT_EQ(recs[2].u.failsafe.action, 1);
	EXPECT_EQ(recs[2].u.failsafe.active, 1);
	EXPECT_STREQ(recs[2].text, "vision link lost");
	EXPECT_EQ(recs[3].kind, DB_BB_KIND_FAULT);
	EXPECT_EQ(recs[3].u.text.severity, 3);
	EXPECT_STREQ(recs[3].text, "leg FL over temperature");
	EXPECT_EQ(recs[4].kind, DB_BB_KIND_TEXT);
	EXPECT_STREQ(recs[4].text, "operator: hello");
	EXPECT_EQ(recs[5].kind, DB_BB_KIND_SNAPSHOT);
	db_bb_snapshot want = make_snapshot(7);
	EXPECT_EQ(memcmp(&recs[5].u.snapshot, &want, sizeof want), 0) << "snapshot bit for bit";
	EXPECT_EQ(recs[6].kind, DB_BB_KIND_LOST);
	EXPECT_EQ(recs[6].u.lost.dropped, 12345678901ull);
	for (int k = 1; k < DB_BB_KIND_COUNT_; k++)
		EXPECT_EQ(r.stats.by_kind[k], 1u) << db_bb_kind_name((uint8_t)k);
}

TEST(BlackBoxFormat, TextIsCutAndMadePrintable)
{
	std::string longtext(300, 'x');
	longtext[5] = '\n';
	uint8_t pl[DB_BB_PAYLOAD_MAX];
	uint16_t len = db_bb_text_encode(pl, 1, longtext.c_str());
	EXPECT_EQ(len, 1 + DB_BB_TEXT_MAX);
	bytes f = file_header();
	append_record(f, DB_BB_KIND_TEXT, 1, pl, len);
	db_bb_reader r;
	auto recs = read_all(f, &r);
	ASSERT_EQ(recs.size(), 1u);
	EXPECT_EQ(strlen(recs[0].text), (size_t)DB_BB_TEXT_MAX);
	EXPECT_EQ(recs[0].text[5], '?');
	EXPECT_EQ(db_bb_frame(pl, sizeof pl, 1, 0, pl, DB_BB_PAYLOAD_MAX + 1), 0u) << "too long to frame";
}

// Any single corrupt byte of one record costs exactly that record; the reader resyncs on the next.
TEST(BlackBoxFormat, CorruptByteSkipsThatRecordOnly)
{
	std::vector<size_t> off;
	const bytes good = every_kind(&off);
	const size_t victim = 3; // the FAULT record
	const size_t begin = off[victim], end = off[victim + 1];
	for (size_t at = begin; at < end; at++) {
		for (uint8_t x : {0x01, 0x80, 0xFF}) {
			bytes f = good;
			f[at] ^= x;
			db_bb_reader r;
			auto recs = read_all(f, &r);
			ASSERT_EQ(recs.size(), 6u) << "byte " << at - begin << " of the record ^ " << int(x);
			for (size_t i = 0, j = 0; i < 7; i++) {
				if (i == victim)
					continue;
				EXPECT_EQ(recs[j].offset, off[i]);
				EXPECT_EQ(recs[j].t_us, 1000 * (i + 1));
				j++;
			}
			EXPECT_EQ(r.stats.bytes_skipped, end - begin) << "byte " << at - begin;
			EXPECT_EQ(r.stats.gaps, 1u);
			EXPECT_FALSE(r.stats.truncated_tail);
		}
	}
	// A payload byte flipped: the frame is whole but its CRC is wrong, and says so.
	bytes f = good;
	f[begin + DB_BB_FRAME_HEAD + 2] ^= 0x10;
	db_bb_reader r;
	read_all(f, &r);
	EXPECT_EQ(r.stats.crc_failures, 1u);
}

TEST(BlackBoxFormat, TruncatedTailAtEveryLength)
{
	std::vector<size_t> off;
	const bytes good = every_kind(&off);
	off.push_back(good.size());
	for (size_t cut = DB_BB_HEADER_LEN; cut <= good.size(); cut++) {
		bytes f(good.begin(), good.begin() + (long)cut);
		db_bb_reader r;
		auto recs = read_all(f, &r);
		size_t whole = 0;
		while (whole + 1 < off.size() && off[whole + 1] <= cut)
			whole++;
		const bool torn = cut != off[whole];
		ASSERT_EQ(recs.size(), whole) << "cut at " << cut;
		EXPECT_EQ(r.stats.truncated_tail, torn) << "cut at " << cut;
		EXPECT_EQ(r.stats.bytes_skipped, cut - off[whole]);
		EXPECT_EQ(r.stats.crc_failures, 0u);
	}
}

TEST(BlackBoxFormat, RandomGarbageNeverCrashesAndYieldsNothing)
{
	std::mt19937_64 rng(20261212);
	for (int trial = 0; trial < 300; trial++) {
		bytes f(rng() % 5000);
		for (auto &b : f)
			b = (uint8_t)rng();
		// Plenty of sync pairs with plausible lengths, so the slow path is exercised too.
		for (size_t i = 0; i + 4 < f.size(); i += 1 + rng() % 64) {
			f[i] = DB_BB_SYNC0, f[i + 1] = DB_BB_SYNC1;
			f[i + 2] = (uint8_t)(rng() % 250), f[i + 3] = (trial % 3) ? 0 : (uint8_t)rng();
		}
		db_bb_reader r;
		auto recs = read_all(f, &r);
		EXPECT_EQ(recs.size(), 0u) << "trial " << trial;
		EXPECT_EQ(r.stats.bytes_skipped, f.size() - (r.have_header ? DB_BB_HEADER_LEN : 0));
	}
	// Empty and NULL buffers.
	db_bb_reader r;
	db_bb_record rec;
	EXPECT_EQ(db_bb_reader_init(&r, nullptr, 100), -EPROTO);
	EXPECT_EQ(db_bb_reader_next(&r, &rec), 0);
	EXPECT_EQ(db_bb_reader_init(&r, "", 0), -EPROTO);
	EXPECT_EQ(db_bb_reader_next(&r, &rec), 0);
}

TEST(BlackBoxFormat, GarbageBetweenRecordsAndNoHeader)
{
	std::vector<size_t> off;
	bytes good = every_kind(&off);
	bytes f(good.begin() + DB_BB_HEADER_LEN, good.end()); // no header
	bytes junk = {0xDB, 0xBB, 0x10, 0x00, 0xDB, 0x00, 0x42};
	f.insert(f.begin() + (long)(off[2] - DB_BB_HEADER_LEN), junk.begin(), junk.end());
	db_bb_reader r;
	auto recs = read_all(f, &r);
	EXPECT_FALSE(r.have_header);
	EXPECT_EQ(recs.size(), 7u);
	EXPECT_EQ(r.stats.bytes_skipped, junk.size());
	EXPECT_EQ(r.stats.gaps, 1u);
}

TEST(BlackBoxFormat, UnknownKindAndMalformedPayloadAreCountedAndSkipped)
{
	bytes f = file_header();
	uint8_t pl[DB_BB_PAYLOAD_MAX] = {1, 2, 3};
	append_record(f, 99, 1, pl, 3);                 // a kind from a newer writer
	append_record(f, DB_BB_KIND_SNAPSHOT, 2, pl, 3); // a snapshot of the wrong size
	append_record(f, DB_BB_KIND_TEXT, 3, pl, 3);
	db_bb_reader r;
	auto recs = read_all(f, &r);
	ASSERT_EQ(recs.size(), 1u);
	EXPECT_EQ(recs[0].kind, DB_BB_KIND_TEXT);
	EXPECT_EQ(r.stats.unknown, 1u);
	EXPECT_EQ(r.stats.malformed, 1u);
	EXPECT_EQ(r.stats.bytes_skipped, 0u);
}

// ---- the writer --------------------------------------------------------------------------------

bytes read_file(const std::string &path)
{
	std::string s = dbtest::slurp(path);
	return bytes(s.begin(), s.end());
}

template <class F> bool wait_for(F cond, int ms = 3000)
{
	for (int i = 0; i < ms; i++) {
		if (cond())
			return true;
		std::this_thread::sleep_for(std::chrono::milliseconds(1));
	}
	return cond();
}

TEST(BlackBoxWriter, WritesEveryKindInOrderAndRefusesToOverwrite)
{
	dbtest::TempDir dir;
	const std::string path = dir.file("bb.dbb");
	blackbox b{};
	char err[BLACKBOX_ERR_LEN];
	blackbox_config cfg{};
	cfg.robot_id = "aqua-test";
	cfg.firmware_id = "unit";
	cfg.start_t_us = 500;
	ASSERT_EQ(blackbox_open(&b, path.c_str(), &cfg, err), 0) << err;
	EXPECT_EQ(std::string(blackbox_path(&b)), path);
	db_bb_snapshot s = make_snapshot(1);
	EXPECT_TRUE(blackbox_log_mode(&b, 1000, 0, 1, "armed"));
	EXPECT_TRUE(blackbox_log_command(&b, 1001, 76, 1, 191, 400, 0, "ARM"));
	EXPECT_TRUE(blackbox_log_failsafe(&b, 1002, 1, 2, true, "depth sensor lost"));
	EXPECT_TRUE(blackbox_log_fault(&b, 1003, 2, "CAN bus off"));
	EXPECT_TRUE(blackbox_log_text(&b, 1004, 6, "hello"));
	EXPECT_TRUE(blackbox_log_snapshot(&b, 1005, &s));
	uint8_t pl[4] = {9, 8, 7, 6};
	EXPECT_TRUE(blackbox_log(&b, DB_BB_KIND_TEXT, 1006, pl, 4));
	EXPECT_FALSE(blackbox_log(&b, DB_BB_KIND_TEXT, 1007, pl, DB_BB_PAYLOAD_MAX + 1)) << "too long";
	struct blackbox_stats st;
	blackbox_stats(&b, &st);
	EXPECT_EQ(st.logged, 7u);
	EXPECT_EQ(st.rejected, 1u);
	EXPECT_EQ(st.dropped, 0u);

	blackbox b2{};
	EXPECT_EQ(blackbox_open(&b2, path.c_str(), &cfg, err), -EEXIST) << "must not overwrite";
	EXPECT_NE(std::string(err).find("refusing to overwrite"), std::string::npos) << err;

	ASSERT_EQ(blackbox_close(&b), 0);
	EXPECT_EQ(blackbox_close(&b), 0) << "closing twice is harmless";
	EXPECT_FALSE(blackbox_log(&b, DB_BB_KIND_TEXT, 1, pl, 1)) << "closed";

	bytes f = read_file(path);
	db_bb_reader r;
	auto recs = read_all(f, &r);
	ASSERT_TRUE(r.have_header);
	EXPECT_STREQ(r.header.robot_id, "aqua-test");
	EXPECT_STREQ(r.header.firmware_id, "unit");
	EXPECT_EQ(r.header.start_t_us, 500u);
	ASSERT_EQ(recs.size(), 7u);
	const uint8_t kinds[7] = {DB_BB_KIND_MODE, DB_BB_KIND_COMMAND, DB_BB_KIND_FAILSAFE, DB_BB_KIND_FAULT,
				  DB_BB_KIND_TEXT,  DB_BB_KIND_SNAPSHOT, DB_BB_KIND_TEXT};
	for (size_t i = 0; i < 7; i++) {
		EXPECT_EQ(recs[i].kind, kinds[i]) << i;
		EXPECT_EQ(recs[i].t_us, 1000 + i);
	}
	EXPECT_STREQ(recs[2].text, "depth sensor lost");
	EXPECT_EQ(memcmp(&recs[5].u.snapshot, &s, sizeof s), 0);
	EXPECT_EQ(r.stats.bytes_skipped, 0u);
}

TEST(BlackBoxWriter, FolderGivesNamesByStartTimeNeverReused)
{
	dbtest::TempDir dir;
	blackbox a{}, b{};
	char err[BLACKBOX_ERR_LEN];
	ASSERT_EQ(blackbox_open(&a, dir.path.c_str(), nullptr, err), 0) << err;
	ASSERT_EQ(blackbox_open(&b, dir.path.c_str(), nullptr, err), 0) << err;
	const std::string pa = blackbox_path(&a), pb = blackbox_path(&b);
	EXPECT_NE(pa, pb);
	EXPECT_EQ(pa.rfind(dir.path + "/blackbox-", 0), 0u) << pa;
	EXPECT_EQ(pa.substr(pa.size() - 4), ".dbb");
	EXPECT_EQ(blackbox_close(&a), 0);
	EXPECT_EQ(blackbox_close(&b), 0);
	struct stat st;
	EXPECT_EQ(stat(pa.c_str(), &st), 0);
	EXPECT_EQ(stat(pb.c_str(), &st), 0);
}

TEST(BlackBoxWriter, BadConfigAndPathsAreRefused)
{
	blackbox b{};
	char err[BLACKBOX_ERR_LEN];
	blackbox_config cfg{};
	cfg.ring_slots = 1000;
	dbtest::TempDir dir;
	EXPECT_EQ(blackbox_open(&b, dir.file("x.dbb").c_str(), &cfg, err), -EINVAL) << "not a power of two";
	EXPECT_EQ(blackbox_open(&b, "/nonexistent-folder/x.dbb", nullptr, err), -ENOENT);
	EXPECT_NE(std::string(err).find("nonexistent"), std::string::npos) << err;
	EXPECT_EQ(b.p, nullptr);
}

TEST(BlackBoxWriter, RotatesIntoNumberedSegments)
{
	dbtest::TempDir dir;
	const std::string path = dir.file("run.dbb");
	blackbox b{};
	char err[BLACKBOX_ERR_LEN];
	blackbox_config cfg{};
	cfg.rotate_bytes = 4096;
	ASSERT_EQ(blackbox_open(&b, path.c_str(), &cfg, err), 0) << err;
	for (uint32_t i = 0; i < 100; i++) {
		db_bb_snapshot s = make_snapshot(i);
		ASSERT_TRUE(blackbox_log_snapshot(&b, i, &s));
	}
	ASSERT_EQ(blackbox_close(&b), 0);
	uint32_t seq = 0;
	for (uint32_t seg = 0;; seg++) {
		char name[64];
		snprintf(name, sizeof name, "run-%03u.dbb", seg);
		const std::string p = seg ? dir.file(name) : path;
		struct stat st;
		if (stat(p.c_str(), &st))
			break;
		EXPECT_LE(st.st_size, 4096) << p;
		bytes f = read_file(p);
		db_bb_reader r;
		auto recs = read_all(f, &r);
		ASSERT_TRUE(r.have_header) << p;
		EXPECT_EQ(r.header.segment, seg);
		for (auto &rec : recs)
			EXPECT_EQ(rec.u.snapshot.loop_overruns, seq++);
	}
	EXPECT_EQ(seq, 100u) << "every record in some segment, in order";
}

// A writer stuck in write(2) (a pipe nobody reads): blackbox_log still returns at once, the ring
// fills, the excess is dropped and counted, and the file says so with a LOST record.
TEST(BlackBoxWriter, StalledWriterNeverBlocksTheLoopRingFullDropsAndCounts)
{
	int fds[2];
	ASSERT_EQ(pipe(fds), 0);
	fcntl(fds[1], F_SETPIPE_SZ, 4096);
	blackbox b{};
	char err[BLACKBOX_ERR_LEN];
	blackbox_config cfg{};
	cfg.ring_slots = 64;
	cfg.poll_ms = 1;
	ASSERT_EQ(blackbox_open_fd(&b, fds[1], &cfg, err), 0) << err;
	// Let the writer fill the pipe and block in write().
	const int n = 20000;
	int ok = 0;
	db_bb_snapshot s{};
	uint64_t worst_ns = 0;
	for (int i = 0; i < n; i++) {
		s.loop_overruns = (uint32_t)i;
		auto t0 = std::chrono::steady_clock::now();
		ok += blackbox_log_snapshot(&b, (uint64_t)i, &s);
		auto dt = std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0);
		worst_ns = std::max<uint64_t>(worst_ns, (uint64_t)dt.count());
		if (i % 1000 == 0)
			std::this_thread::sleep_for(std::chrono::milliseconds(2)); // the writer's chance to run
	}
	struct blackbox_stats st;
	blackbox_stats(&b, &st);
	EXPECT_EQ((uint64_t)ok, st.logged);
	EXPECT_EQ(st.logged + st.dropped, (uint64_t)n);
	EXPECT_EQ(blackbox_dropped(&b), st.dropped);
	EXPECT_GT(st.dropped, (uint64_t)n / 2) << "the writer is stuck: most must be dropped";
	EXPECT_EQ(blackbox_pending(&b), 64u) << "the ring is full";
	// Generous: a blocked call would never return at all; this only catches a sleep or a lock.
	EXPECT_LT(worst_ns, 50u * 1000 * 1000) << "longest blackbox_log call";
	const uint64_t written = st.written;
	std::this_thread::sleep_for(std::chrono::milliseconds(20));
	blackbox_stats(&b, &st);
	EXPECT_EQ(st.written, written) << "the writer really is stalled";

	// Unstall: read the stream, close, and check what arrived.
	bytes stream;
	std::thread reader([&] {
		uint8_t buf[4096];
		ssize_t k;
		while ((k = read(fds[0], buf, sizeof buf)) > 0)
			stream.insert(stream.end(), buf, buf + k);
	});
	const uint64_t dropped = st.dropped, logged = st.logged;
	EXPECT_EQ(blackbox_close(&b), 0);
	close(fds[1]);
	reader.join();
	close(fds[0]);
	db_bb_reader r;
	auto recs = read_all(stream, &r);
	EXPECT_EQ(r.stats.bytes_skipped, 0u);
	uint64_t snaps = 0, lost_last = 0;
	int64_t last_seq = -1;
	for (auto &rec : recs) {
		if (rec.kind == DB_BB_KIND_LOST) {
			EXPECT_GE(rec.u.lost.dropped, lost_last);
			lost_last = rec.u.lost.dropped;
			continue;
		}
		ASSERT_EQ(rec.kind, DB_BB_KIND_SNAPSHOT);
		EXPECT_GT((int64_t)rec.u.snapshot.loop_overruns, last_seq) << "in order";
		last_seq = rec.u.snapshot.loop_overruns;
		snaps++;
	}
	EXPECT_EQ(snaps, logged) << "every accepted record written";
	EXPECT_EQ(lost_last, dropped) << "the LOST records add up to the drops";
}

// fsync policy: nothing urgent and a long period -> written but not yet synced; a MODE record
// forces a sync at the next drain.
TEST(BlackBoxWriter, ModeRecordForcesSync)
{
	dbtest::TempDir dir;
	blackbox b{};
	char err[BLACKBOX_ERR_LEN];
	blackbox_config cfg{};
	cfg.sync_period_ms = 60000;
	cfg.sync_bytes = 1u << 30;
	ASSERT_EQ(blackbox_open(&b, dir.file("s.dbb").c_str(), &cfg, err), 0) << err;
	db_bb_snapshot s{};
	blackbox_log_snapshot(&b, 1, &s);
	struct blackbox_stats st;
	ASSERT_TRUE(wait_for([&] { return blackbox_stats(&b, &st), st.written == 1; }));
	std::this_thread::sleep_for(std::chrono::milliseconds(50));
	blackbox_stats(&b, &st);
	EXPECT_EQ(st.synced, 0u) << "no sync yet under this policy";
	blackbox_log_mode(&b, 2, 0, 1, "armed");
	ASSERT_TRUE(wait_for([&] { return blackbox_stats(&b, &st), st.synced == 2; }))
		<< "synced " << st.synced << " written " << st.written;
	EXPECT_EQ(st.synced_t_us, 2u);
	EXPECT_GE(st.syncs, 1u);
	EXPECT_EQ(blackbox_close(&b), 0);
}

// The writer thread is SCHED_OTHER even when the thread that opens it is SCHED_FIFO.
TEST(BlackBoxWriter, WriterThreadIsNotRealTime)
{
	int old_policy;
	sched_param old_sp;
	pthread_getschedparam(pthread_self(), &old_policy, &old_sp);
	sched_param fifo{};
	fifo.sched_priority = 10;
	const bool rt = pthread_setschedparam(pthread_self(), SCHED_FIFO, &fifo) == 0;
	dbtest::TempDir dir;
	blackbox b{};
	char err[BLACKBOX_ERR_LEN];
	int rc = blackbox_open(&b, dir.file("rt.dbb").c_str(), nullptr, err);
	if (rt)
		pthread_setschedparam(pthread_self(), old_policy, &old_sp);
	ASSERT_EQ(rc, 0) << err;
	struct blackbox_stats st;
	ASSERT_TRUE(wait_for([&] { return blackbox_stats(&b, &st), st.writer_policy != -1; }));
	EXPECT_EQ(st.writer_policy, SCHED_OTHER);
	EXPECT_EQ(blackbox_close(&b), 0);
	if (!rt)
		GTEST_SKIP() << "could not make the test thread SCHED_FIFO (no privilege): checked the default case only";
}

} // namespace
