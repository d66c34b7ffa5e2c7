// SPDX-License-Identifier: Apache-2.0
//
// The MS5837-30BA depth sensor driver (hal/linux/depth_ms5837.c) against the datasheet's worked
// example and against the emulated chip (sim/ms5837_emu.cpp) on the I2C bus interface: PROM CRC-4,
// first- and second-order compensation, the worker's conversions reaching the hal_depth read op,
// and every bus fault (no answer, a corrupted PROM, impossible ADC values), plus bad configs.
#include <gtest/gtest.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <thread>
#include <time.h>

#include "../../hal/linux/depth_ms5837.h"
#include "../../sim/ms5837_emu.h"

namespace {

const uint16_t kExample[7] = {0, 34982, 36352, 20328, 22354, 26646, 26146}; // datasheet C1..C6

TEST(Ms5837, DatasheetWorkedExample)
{
	double p, t;
	ASSERT_TRUE(ms5837_compute(kExample, 4958179, 6815414, &p, &t));
	EXPECT_DOUBLE_EQ(t, 19.81) << "datasheet: TEMP = 1981";
	EXPECT_DOUBLE_EQ(p, 399980.0) << "datasheet: P = 39998 (0.1 mbar)";
}

TEST(Ms5837, SecondOrderCompensationColdWarmAndVeryCold)
{
	// Golden values from an independent implementation of the datasheet's formulas.
	struct {
		uint32_t d2;
		double t_c, p_pa;
	} v[] = {{6340121, 4.20, 392440}, {5538028, -25.75, 379250}, {7142213, 29.98, 405280}};
	for (const auto &x : v) {
		double p, t;
		ASSERT_TRUE(ms5837_compute(kExample, 4958179, x.d2, &p, &t));
		EXPECT_DOUBLE_EQ(t, x.t_c) << "D2 " << x.d2;
		EXPECT_DOUBLE_EQ(p, x.p_pa) << "D2 " << x.d2;
	}
	double p, t;
	EXPECT_FALSE(ms5837_compute(kExample, 0, 6815414, &p, &t)) << "D1 0: read before the conversion ended";
	EXPECT_FALSE(ms5837_compute(kExample, 4958179, 1u << 24, &p, &t));
}

TEST(Ms5837, Crc4)
{
	EXPECT_EQ(ms5837_crc4(kExample), 2) << "independent implementation of the datasheet's CRC-4";
	uint16_t w[7];
	std::memcpy(w, kExample, sizeof w);
	w[0] |= 0xF000; // the stored CRC's own bits are not covered
	EXPECT_EQ(ms5837_crc4(w), 2);
	w[4] ^= 0x0040;
	EXPECT_NE(ms5837_crc4(w), 2) << "a flipped bit changes it";
}

int mono_now(hal_clock *, uint64_t *now_us)
{
	timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	*now_us = (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
	return 0;
}
int no_sleep(hal_clock *, uint64_t) { return -ENOTSUP; }
const hal_clock_ops kMonoOps = {mono_now, no_sleep, nullptr};

class Ms5837Driver : public ::testing::Test {
protected:
	void TearDown() override { ms5837_close(dev_); }
	int open(int osr = 1024, double rate = 50)
	{
		ms5837_config cfg{nullptr, 0, osr, rate};
		int rc = ms5837_open(&dev_, &cfg, emu_.bus(), &clock_, err_);
		depth_.ops = &ms5837_ops;
		depth_.priv = dev_;
		return rc;
	}
	// Poll like the loop until a sample newer than seq arrives (or give up after ms).
	int wait_new(uint32_t seq, hal_depth_sample *s, int ms = 2000)
	{
		int rc = -EAGAIN;
		for (int i = 0; i < ms; i++) {
			rc = hal_depth_read(&depth_, s);
			if (rc == 0 && s->seq > seq)
				return 0;
			std::this_thread::sleep_for(std::chrono::milliseconds(1));
		}
		return rc == 0 ? -ETIMEDOUT : rc;
	}

	db::sim::Ms5837Emulator emu_;
	hal_clock clock_{&kMonoOps, nullptr};
	ms5837 *dev_ = nullptr;
	hal_depth depth_{};
	char err_[256] = "";
};

TEST_F(Ms5837Driver, ConvertsWhatTheChipMeasures)
{
	emu_.set(101325 + 997 * 9.80665 * 2.0, 14.5); // 2 m of fresh water
	ASSERT_EQ(open(), 0) << err_;
	hal_depth_sample s{};
	ASSERT_EQ(wait_new(0, &s), 0);
	EXPECT_NEAR(s.pressure_pa, 101325 + 997 * 9.80665 * 2.0, 10.0) << "resolution 0.1 mbar";
	EXPECT_NEAR(s.temperature_c, 14.5, 0.011);
	EXPECT_GT(s.timestamp_us, 0u);
	emu_.set(150000, 25.0);
	uint32_t seq = s.seq;
	for (int i = 0; i < 3; i++) { // what was converting when the value changed
		ASSERT_EQ(wait_new(seq, &s), 0);
		seq = s.seq;
	}
	EXPECT_NEAR(s.pressure_pa, 150000, 10.0);
	EXPECT_NEAR(s.temperature_c, 25.0, 0.011);
	ms5837_stats st;
	ms5837_get_stats(dev_, &st);
	EXPECT_GE(st.conversions, 4u);
	EXPECT_EQ(st.bus_errors + st.bad_values, 0u);
}

TEST_F(Ms5837Driver, BusErrorsFailReadsUntilTheChipAnswersAgain)
{
	ASSERT_EQ(open(256, 100), 0) << err_;
	hal_depth_sample s{};
	ASSERT_EQ(wait_new(0, &s), 0);
	emu_.set_nack(true);
	int rc = 0;
	for (int i = 0; i < 500 && rc != -EIO; i++) {
		rc = hal_depth_read(&depth_, &s);
		std::this_thread::sleep_for(std::chrono::milliseconds(1));
	}
	EXPECT_EQ(rc, -EIO) << "after " << MS5837_ERRORS_TO_FAIL << " failed conversions";
	emu_.set_nack(false);
	EXPECT_EQ(wait_new(s.seq, &s), 0) << "recovers on the next good conversion";
	ms5837_stats st;
	ms5837_get_stats(dev_, &st);
	EXPECT_GE(st.bus_errors, (uint64_t)MS5837_ERRORS_TO_FAIL);
}

TEST_F(Ms5837Driver, ZeroAdcValuesAreBadNotZeroPressure)
{
	ASSERT_EQ(open(256, 100), 0) << err_;
	hal_depth_sample s{};
	ASSERT_EQ(wait_new(0, &s), 0);
	emu_.set_zero_adc(true);
	int rc = 0;
	for (int i = 0; i < 500 && rc != -EIO; i++) {
		rc = hal_depth_read(&depth_, &s);
		if (rc == 0) {
			EXPECT_GT(s.pressure_pa, 50000) << "a 0 reading never becomes a pressure";
		}
		std::this_thread::sleep_for(std::chrono::milliseconds(1));
	}
	EXPECT_EQ(rc, -EIO);
	ms5837_stats st;
	ms5837_get_stats(dev_, &st);
	EXPECT_GE(st.bad_values, (uint64_t)MS5837_ERRORS_TO_FAIL);
}

TEST_F(Ms5837Driver, StartUpFaultsSayWhat)
{
	emu_.corrupt_prom(true);
	EXPECT_EQ(open(), -EIO);
	EXPECT_NE(std::strstr(err_, "CRC"), nullptr) << err_;
	emu_.corrupt_prom(false);
	emu_.set_nack(true);
	EXPECT_EQ(open(), -EIO);
	EXPECT_NE(std::strstr(err_, "no answer"), nullptr) << err_;
	emu_.set_nack(false);
	EXPECT_EQ(open(300), -EINVAL);
	EXPECT_NE(std::strstr(err_, "osr"), nullptr) << err_;
	EXPECT_EQ(open(8192, 100), -EINVAL) << "two 18 ms conversions do not fit in 10 ms";
	ms5837_config cfg{"/dev/i2c-99-nonexistent", 0, 0, 0};
	EXPECT_EQ(ms5837_open(&dev_, &cfg, nullptr, &clock_, err_), -ENOENT);
	EXPECT_NE(std::strstr(err_, "i2c-dev"), nullptr) << err_;
}

} // namespace
