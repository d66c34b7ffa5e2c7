// SPDX-License-Identifier: Apache-2.0
//
// The MIP protocol (common/mip.c), the serial IMU backend (hal/linux/imu_mip.c) and the emulated
// IMU (sim/mip_imu.cpp), talking over a real pty: framing and checksum against MicroStrain's
// documented ping packet, resynchronisation after garbage and inside corrupted packets, malformed
// fields, start-up configuration, streaming at the asked rate with the values intact, and every
// line fault (garbage, bad checksums, non-finite values, a stall, the device vanishing, no device).
#include <gtest/gtest.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fcntl.h>
#include <mutex>
#include <pty.h>
#include <random>
#include <thread>
#include <time.h>
#include <unistd.h>
#include <vector>

#include "../../hal/linux/imu_mip.h"
#include "../../sim/mip_imu.h"
#include "db_mip.h"

namespace {

std::vector<uint8_t> packet(uint8_t set, uint8_t field, std::vector<uint8_t> data)
{
	db_mip_builder b;
	db_mip_begin(&b, set);
	db_mip_field(&b, field, data.data(), data.size());
	size_t n = db_mip_finish(&b);
	return std::vector<uint8_t>(b.buf, b.buf + n);
}

// Feed everything; return the packets found.
std::vector<db_mip_packet> parse_all(db_mip_parser &p, const std::vector<uint8_t> &bytes)
{
	std::vector<db_mip_packet> out;
	size_t off = 0;
	bool got = false;
	while (off < bytes.size()) {
		off += db_mip_parse(&p, bytes.data() + off, bytes.size() - off, &got);
		if (got)
			out.push_back(p.pkt);
	}
	for (got = true; got;) {
		db_mip_parse(&p, bytes.data(), 0, &got);
		if (got)
			out.push_back(p.pkt);
	}
	return out;
}

TEST(Mip, PingMatchesTheDocumentedBytes)
{
	// MicroStrain's MIP examples: Ping is 75 65 01 02 02 01 E0 C6.
	auto ping = packet(DB_MIP_SET_BASE, DB_MIP_CMD_PING, {});
	std::vector<uint8_t> want = {0x75, 0x65, 0x01, 0x02, 0x02, 0x01, 0xE0, 0xC6};
	EXPECT_EQ(ping, want);
	EXPECT_EQ(db_mip_checksum(want.data(), 6), 0xE0C6);
}

TEST(Mip, BuilderRefusesWhatDoesNotFit)
{
	db_mip_builder b;
	db_mip_begin(&b, DB_MIP_SET_IMU_DATA);
	std::vector<uint8_t> big(200, 1);
	db_mip_field(&b, 1, big.data(), big.size());
	EXPECT_FALSE(b.overflow);
	db_mip_field(&b, 2, big.data(), 60); // 202 + 62 > 255
	EXPECT_TRUE(b.overflow);
	EXPECT_EQ(db_mip_finish(&b), 0u);
}

TEST(Mip, ParserFindsPacketsInGarbageAndInsideCorruptedOnes)
{
	auto a = packet(DB_MIP_SET_BASE, DB_MIP_CMD_PING, {});
	auto b = packet(DB_MIP_SET_IMU_DATA, DB_MIP_FIELD_GYRO, std::vector<uint8_t>(12, 7));
	std::vector<uint8_t> line = {0x00, 0x75, 0x11, 0x75}; // false starts
	line.insert(line.end(), a.begin(), a.end());
	// A packet whose header promises 200 bytes swallows b unless the parser rescans after
	// the bad checksum.
	std::vector<uint8_t> liar = {0x75, 0x65, 0x80, 200};
	line.insert(line.end(), liar.begin(), liar.end());
	line.insert(line.end(), b.begin(), b.end());
	line.resize(line.size() + 200, 0x33);
	line.insert(line.end(), a.begin(), a.end());

	db_mip_parser p;
	db_mip_parser_init(&p);
	auto got = parse_all(p, line);
	ASSERT_EQ(got.size(), 3u) << "ping, the gyro packet inside the liar, ping";
	EXPECT_EQ(got[0].descriptor_set, DB_MIP_SET_BASE);
	EXPECT_EQ(got[1].descriptor_set, DB_MIP_SET_IMU_DATA);
	EXPECT_EQ(got[1].payload_len, 14);
	EXPECT_EQ(got[2].descriptor_set, DB_MIP_SET_BASE);
	EXPECT_GE(p.stats.bad_checksum, 1u);
	EXPECT_GT(p.stats.skipped_bytes, 200u);

	// Byte by byte finds the same.
	db_mip_parser q;
	db_mip_parser_init(&q);
	size_t n = 0;
	for (uint8_t byte : line) {
		std::vector<uint8_t> one = {byte};
		n += parse_all(q, one).size();
	}
	EXPECT_EQ(n, 3u);
}

TEST(Mip, MalformedFieldsAreCountedNotReturned)
{
	// A right checksum over fields that do not tile the payload: length 0, and one running past.
	for (std::vector<uint8_t> payload : {std::vector<uint8_t>{0x00, 0x05}, std::vector<uint8_t>{0x06, 0x05, 1, 2}}) {
		std::vector<uint8_t> pkt = {0x75, 0x65, 0x80, (uint8_t)payload.size()};
		pkt.insert(pkt.end(), payload.begin(), payload.end());
		uint16_t ck = db_mip_checksum(pkt.data(), pkt.size());
		pkt.push_back((uint8_t)(ck >> 8));
		pkt.push_back((uint8_t)ck);
		db_mip_parser p;
		db_mip_parser_init(&p);
		EXPECT_TRUE(parse_all(p, pkt).empty());
		EXPECT_EQ(p.stats.bad_fields, 1u);
	}
}

TEST(Mip, RandomBytesNeverCrashAndValidPacketsSurvive)
{
	std::mt19937 rng(3);
	auto good = packet(DB_MIP_SET_IMU_DATA, DB_MIP_FIELD_ACCEL, std::vector<uint8_t>(12, 9));
	db_mip_parser p;
	db_mip_parser_init(&p);
	size_t found = 0;
	for (int round = 0; round < 2000; round++) {
		std::vector<uint8_t> junk(rng() % 300);
		for (auto &b : junk)
			b = (uint8_t)(rng() % 4 == 0 ? 0x75 : rng() % 4 == 0 ? 0x65 : rng());
		junk.insert(junk.end(), good.begin(), good.end());
		for (const auto &pkt : parse_all(p, junk))
			found += pkt.descriptor_set == DB_MIP_SET_IMU_DATA && pkt.payload_len == 14;
	}
	// A random header may swallow a good packet now and then; nearly all must come through.
	EXPECT_GT(found, 1900u);
}

// ---- the backend and the emulator over a pty ---------------------------------------------------

int mono_now(hal_clock *, uint64_t *now_us)
{
	timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	*now_us = (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
	return 0;
}
int no_sleep(hal_clock *, uint64_t) { return -ENOTSUP; }
const hal_clock_ops kMonoOps = {mono_now, no_sleep, nullptr};

class ImuMip : public ::testing::Test {
protected:
	void SetUp() override
	{
		ASSERT_EQ(openpty(&master_, &slave_, name_, nullptr, nullptr), 0) << strerror(errno);
		ASSERT_EQ(fcntl(master_, F_SETFL, fcntl(master_, F_GETFL) | O_NONBLOCK), 0);
		emu_ = std::make_unique<db::sim::MipImuEmulator>(master_);
		truth_.q_ned_frd[0] = std::cos(0.15);
		truth_.q_ned_frd[1] = std::sin(0.15); // 0.3 rad of roll
		truth_.gyro_rad_s[2] = 0.25;
		truth_.accel_m_s2[0] = 0.5;
		clock_.ops = &kMonoOps;
		running_ = true;
		thread_ = std::thread([this] {
			while (running_) {
				{
					std::lock_guard<std::mutex> l(mu_);
					uint64_t now;
					mono_now(nullptr, &now);
					if (master_ >= 0)
						emu_->poll(now, truth_);
				}
				std::this_thread::sleep_for(std::chrono::microseconds(500));
			}
		});
	}
	void TearDown() override
	{
		running_ = false;
		thread_.join();
		imu_mip_close(&imu_);
		if (master_ >= 0)
			close(master_);
		close(slave_);
	}
	int open_imu(double rate_hz = 100, int baud = 115200)
	{
		imu_mip_config cfg{name_, baud, rate_hz, 100};
		int rc = imu_mip_open(&imu_, &cfg, &clock_, err_);
		hal_.ops = &imu_mip_ops;
		hal_.priv = &imu_;
		return rc;
	}
	// Read like the loop does, every millisecond, for ms; count the new samples.
	int read_for(int ms, hal_imu_sample *last = nullptr, int *errors = nullptr)
	{
		int fresh = 0;
		for (int i = 0; i < ms; i++) {
			hal_imu_sample s;
			int rc = hal_imu_read(&hal_, &s);
			if (rc == 0 && s.seq != seq_) {
				fresh++;
				seq_ = s.seq;
				if (last)
					*last = s;
			}
			if (rc == -EIO && errors)
				++*errors;
			std::this_thread::sleep_for(std::chrono::milliseconds(1));
		}
		return fresh;
	}
	template <typename F> void with_emulator(F f)
	{
		std::lock_guard<std::mutex> l(mu_);
		f(*emu_);
	}

	int master_ = -1, slave_ = -1;
	char name_[128] = "";
	char err_[256] = "";
	std::unique_ptr<db::sim::MipImuEmulator> emu_;
	db::sim::MipImuTruth truth_;
	hal_clock clock_{};
	imu_mip imu_{};
	hal_imu hal_{};
	uint32_t seq_ = 0;
	std::mutex mu_;
	std::atomic<bool> running_{false};
	std::thread thread_;
};

TEST_F(ImuMip, ConfiguresAndStreamsAtTheAskedRateWithTheValuesIntact)
{
	ASSERT_EQ(open_imu(100), 0) << err_;
	EXPECT_EQ(imu_.base_rate_hz, 1000);
	with_emulator([](db::sim::MipImuEmulator &e) {
		EXPECT_TRUE(e.streaming());
		EXPECT_EQ(e.decimation(), 10u) << "1000 Hz base / 100 Hz";
		EXPECT_EQ(e.stats().refused, 0u);
	});
	hal_imu_sample s{};
	auto t0 = std::chrono::steady_clock::now();
	int n = read_for(400, &s);
	for (int i = 0; i < 5000 && n < 10; i++) // a loaded machine runs the emulator late
		n += read_for(1, &s);
	double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
	// 100 Hz: one sample per 10 ms of wall time, never more.
	EXPECT_GE(n, 10);
	EXPECT_LE(n, ms / 10 + 3) << n << " samples in " << ms << " ms";
	EXPECT_NEAR(s.q_ned_frd[0], std::cos(0.15), 1e-6);
	EXPECT_NEAR(s.q_ned_frd[1], std::sin(0.15), 1e-6);
	EXPECT_NEAR(s.gyro_rad_s[2], 0.25, 1e-6);
	EXPECT_NEAR(s.accel_m_s2[0], 0.5, 1e-5) << "g on the wire, m/s^2 in the HAL";
	EXPECT_NEAR(s.accel_m_s2[2], -9.80665, 1e-5);
	EXPECT_GT(s.timestamp_us, 0u);
	EXPECT_EQ(imu_.stats.parser.bad_checksum, 0u);
}

TEST_F(ImuMip, GarbageAndBadChecksumsAreSkippedAndStreamingGoesOn)
{
	ASSERT_EQ(open_imu(), 0) << err_;
	ASSERT_GT(read_for(100), 3);
	with_emulator([](db::sim::MipImuEmulator &e) {
		e.inject_garbage(3000, 42);
		e.corrupt_next(5);
	});
	int n = 0;
	for (int i = 0; i < 5000 && n < 20; i++)
		n += read_for(1);
	EXPECT_GE(n, 20) << "samples after the garbage and the five corrupted packets";
	EXPECT_GE(imu_.stats.parser.skipped_bytes, 2000u);
	EXPECT_GE(imu_.stats.parser.bad_checksum, 5u);
}

TEST_F(ImuMip, NonFiniteValuesAreRejectedAndAStallShowsAsAnUnchangedSeq)
{
	ASSERT_EQ(open_imu(), 0) << err_;
	ASSERT_GT(read_for(100), 3);
	with_emulator([](db::sim::MipImuEmulator &e) { e.set_non_finite(true); });
	read_for(30); // what was already on the line
	// Until ten NaN packets have come (however slowly a loaded machine runs the emulator):
	// none of them may become a sample.
	const uint64_t invalid0 = imu_.stats.invalid;
	int fresh = 0;
	for (int i = 0; i < 5000 && imu_.stats.invalid < invalid0 + 10; i++)
		fresh += read_for(1);
	EXPECT_GE(imu_.stats.invalid, invalid0 + 10) << "NaN packets seen and counted";
	EXPECT_EQ(fresh, 0) << "NaN gyro: no sample published";
	with_emulator([](db::sim::MipImuEmulator &e) {
		e.set_non_finite(false);
		e.set_stalled(true);
	});
	read_for(30);
	hal_imu_sample s;
	EXPECT_EQ(hal_imu_read(&hal_, &s), 0) << "the last sample stays readable";
	EXPECT_EQ(read_for(200), 0) << "stalled: seq unchanged, the control stack's staleness check fires";
	with_emulator([](db::sim::MipImuEmulator &e) { e.set_stalled(false); });
	int back = 0;
	for (int i = 0; i < 5000 && back < 10; i++)
		back += read_for(1);
	EXPECT_GE(back, 10) << "streaming again";
}

TEST_F(ImuMip, AVanishedDeviceIsAnErrorNotACrash)
{
	ASSERT_EQ(open_imu(), 0) << err_;
	ASSERT_GT(read_for(100), 3);
	with_emulator([this](db::sim::MipImuEmulator &) {
		close(master_);
		master_ = -1;
	});
	int errors = 0;
	read_for(50, nullptr, &errors);
	EXPECT_GT(errors, 40) << "EIO from the hung-up line";
	EXPECT_GT(imu_.stats.read_errors, 40u);
}

TEST_F(ImuMip, StartUpErrorsSayWhat)
{
	EXPECT_EQ(open_imu(100, 12345), -EINVAL);
	EXPECT_NE(std::strstr(err_, "baud"), nullptr) << err_;
	EXPECT_EQ(open_imu(300), -EINVAL) << "300 Hz does not divide 1000 Hz";
	EXPECT_NE(std::strstr(err_, "base rate"), nullptr) << err_;
	imu_mip_config cfg{"/dev/nonexistent-imu", 115200, 100, 50};
	EXPECT_EQ(imu_mip_open(&imu_, &cfg, &clock_, err_), -ENOENT);
	EXPECT_NE(std::strstr(err_, "/dev/nonexistent-imu"), nullptr) << err_;
}

TEST(ImuMipSilent, NoAnswerTimesOut)
{
	int master, slave;
	char name[128];
	ASSERT_EQ(openpty(&master, &slave, name, nullptr, nullptr), 0);
	hal_clock clock{&kMonoOps, nullptr};
	imu_mip m;
	char err[256];
	imu_mip_config cfg{name, 115200, 100, 20};
	EXPECT_EQ(imu_mip_open(&m, &cfg, &clock, err), -ETIMEDOUT);
	EXPECT_NE(std::strstr(err, "no answer"), nullptr) << err;
	close(master);
	close(slave);
}

} // namespace
