// SPDX-License-Identifier: Apache-2.0
//
// The socket I2C bus (hal/linux/i2c_sock.c) and the simulator's I2C host (sim/i2c_host.cpp), as a
// HIL run uses them: the unmodified MS5837 and SSD1306 drivers in this process, their chips'
// emulators behind the host's socket, both drivers on the one bus.  An address nobody answers is
// a NACK; the host going away is an error, not a hang.
#include <gtest/gtest.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <thread>
#include <time.h>

#include "../../hal/linux/depth_ms5837.h"
#include "../../hal/linux/display_ssd1306.h"
#include "../../hal/linux/i2c_sock.h"
#include "../../sim/i2c_host.h"
#include "../../sim/ms5837_emu.h"
#include "../../sim/ssd1306_emu.h"
#include "test_proc.h"

namespace {

int mono_now(hal_clock *, uint64_t *now_us)
{
	timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	*now_us = (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
	return 0;
}
int no_sleep(hal_clock *, uint64_t) { return -ENOTSUP; }
const hal_clock_ops kMonoOps = {mono_now, no_sleep, nullptr};

TEST(I2cSock, DriversReachTheirEmulatorsThroughTheHost)
{
	dbtest::TempDir dir;
	db::sim::Ms5837Emulator depth;
	db::sim::Ssd1306Emulator oled;
	depth.set(120000, 12.0);
	db::sim::I2cHost host;
	host.attach(MS5837_ADDR, depth.bus());
	host.attach(SSD1306_ADDR, oled.bus());
	std::string err;
	ASSERT_TRUE(host.start(dir.file("i2c.sock"), err)) << err;

	i2c_bus bus{};
	char e[256];
	ASSERT_EQ(i2c_sock_open(&bus, dir.file("i2c.sock").c_str(), e), 0) << e;
	EXPECT_EQ(i2c_bus_command(&bus, 0x50, 0x00), -EIO) << "no chip at 0x50: NACK";

	hal_clock clock{&kMonoOps, nullptr};
	ms5837 *ms = nullptr;
	ms5837_config mc{nullptr, 0, 256, 100};
	ASSERT_EQ(ms5837_open(&ms, &mc, &bus, &clock, e), 0) << e;
	ssd1306 *sd = nullptr;
	ssd1306_config sc{nullptr, 0, 0, 0};
	ASSERT_EQ(ssd1306_open(&sd, &sc, &bus, e), 0) << e;
	EXPECT_TRUE(oled.on());

	hal_depth hd{&ms5837_ops, ms};
	hal_depth_sample s{};
	int rc = -EAGAIN;
	for (int i = 0; i < 2000 && rc != 0; i++) {
		rc = hal_depth_read(&hd, &s);
		std::this_thread::sleep_for(std::chrono::milliseconds(1));
	}
	ASSERT_EQ(rc, 0);
	EXPECT_NEAR(s.pressure_pa, 120000, 10);
	EXPECT_NEAR(s.temperature_c, 12.0, 0.011);

	uint8_t fb[HAL_DISPLAY_FB_BYTES] = {};
	hal_fb_set(fb, 10, 20, 1);
	hal_display hdisp{&ssd1306_ops, sd};
	ASSERT_EQ(hal_display_present(&hdisp, fb), 0);
	uint8_t ram[HAL_DISPLAY_FB_BYTES];
	bool same = false;
	for (int i = 0; i < 2000 && !same; i++) { // while the depth worker shares the bus
		std::this_thread::sleep_for(std::chrono::milliseconds(1));
		oled.ram(ram);
		same = std::memcmp(ram, fb, sizeof fb) == 0;
	}
	EXPECT_TRUE(same) << "the frame reached the emulated display RAM";
	EXPECT_GT(host.transactions(), 40u);

	host.stop(); // the simulator ends: the drivers see errors, never a hang
	uint32_t seq = s.seq;
	rc = 0;
	for (int i = 0; i < 3000 && rc != -EIO; i++) {
		rc = hal_depth_read(&hd, &s);
		std::this_thread::sleep_for(std::chrono::milliseconds(1));
	}
	EXPECT_EQ(rc, -EIO) << "after " << MS5837_ERRORS_TO_FAIL << " failed conversions";
	EXPECT_GE(s.seq, seq);
	ms5837_close(ms);
	ssd1306_close(sd);
	i2c_sock_close(&bus);
}

TEST(I2cSock, NoHostIsAClearError)
{
	i2c_bus bus{};
	char e[256];
	EXPECT_EQ(i2c_sock_open(&bus, "/tmp/divebuddy-no-such-i2c-host.sock", e), -ENOENT);
	EXPECT_NE(std::strstr(e, "I2C host"), nullptr) << e;
}

} // namespace
