// SPDX-License-Identifier: Apache-2.0
//
// The SSD1306 OLED driver (hal/linux/display_ssd1306.c) against the emulated controller
// (sim/ssd1306_emu.cpp): power-up turns the display on with a blank screen, a presented frame
// lands byte for byte in the controller's RAM through the worker, a frame presented while one is
// on the wire is dropped with -EBUSY (present never waits for the bus), and a display that stops
// answering is reported and recovers.
#include <gtest/gtest.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <thread>

#include "../../hal/linux/display_ssd1306.h"
#include "../../sim/ssd1306_emu.h"

namespace {

class Ssd1306 : public ::testing::Test {
protected:
	void TearDown() override { ssd1306_close(dev_); }
	int open()
	{
		ssd1306_config cfg{nullptr, 0, 0, 0};
		int rc = ssd1306_open(&dev_, &cfg, emu_.bus(), err_);
		disp_.ops = &ssd1306_ops;
		disp_.priv = dev_;
		return rc;
	}
	// Wait until the worker has sent n frames in all.
	bool wait_sent(uint64_t n)
	{
		for (int i = 0; i < 2000; i++) {
			ssd1306_stats st;
			ssd1306_get_stats(dev_, &st);
			if (st.frames_sent >= n)
				return true;
			std::this_thread::sleep_for(std::chrono::milliseconds(1));
		}
		return false;
	}
	db::sim::Ssd1306Emulator emu_;
	ssd1306 *dev_ = nullptr;
	hal_display disp_{};
	char err_[256] = "";
};

TEST_F(Ssd1306, PowerUpShowsABlankScreen)
{
	uint8_t junk[HAL_DISPLAY_FB_BYTES];
	ASSERT_EQ(open(), 0) << err_;
	EXPECT_TRUE(emu_.on()) << "display on, charge pump on";
	emu_.ram(junk);
	for (uint8_t b : junk)
		ASSERT_EQ(b, 0);
	EXPECT_EQ(emu_.unknown_commands(), 0u);
}

TEST_F(Ssd1306, FramesLandByteForByte)
{
	ASSERT_EQ(open(), 0) << err_;
	uint8_t fb[HAL_DISPLAY_FB_BYTES] = {};
	for (int x = 0; x < HAL_DISPLAY_WIDTH; x++)
		hal_fb_set(fb, x, (x * 7) % HAL_DISPLAY_HEIGHT, 1); // a sawtooth over every page
	hal_fb_set(fb, 127, 63, 1);
	ASSERT_EQ(hal_display_present(&disp_, fb), 0);
	ASSERT_TRUE(wait_sent(1));
	uint8_t ram[HAL_DISPLAY_FB_BYTES];
	emu_.ram(ram);
	EXPECT_EQ(std::memcmp(ram, fb, sizeof fb), 0);
	EXPECT_EQ(emu_.data_bytes(), 2u * HAL_DISPLAY_FB_BYTES) << "the blank frame at power-up and this one";
}

TEST_F(Ssd1306, PresentNeverWaitsForTheBus)
{
	ASSERT_EQ(open(), 0) << err_;
	emu_.set_delay_us(1000); // 33 transactions a frame: about 33 ms on the wire
	uint8_t fb[HAL_DISPLAY_FB_BYTES] = {};
	int busy = 0, ok = 0;
	for (int i = 0; i < 200; i++) {
		fb[0] = (uint8_t)i;
		int rc = hal_display_present(&disp_, fb);
		busy += rc == -EBUSY;
		ok += rc == 0;
	}
	EXPECT_GE(ok, 1);
	EXPECT_GE(busy, 100) << "presents during a transfer are dropped, not waited for";
	EXPECT_EQ(ok + busy, 200) << "each present either queues or is dropped";
	ssd1306_stats st;
	ssd1306_get_stats(dev_, &st);
	EXPECT_EQ(st.frames_dropped, (uint64_t)busy);
}

TEST_F(Ssd1306, ADeadDisplayIsReportedAndRecovers)
{
	emu_.set_nack(true);
	EXPECT_EQ(open(), -EIO);
	EXPECT_NE(std::strstr(err_, "no answer"), nullptr) << err_;
	emu_.set_nack(false);
	ASSERT_EQ(open(), 0) << err_;
	uint8_t fb[HAL_DISPLAY_FB_BYTES] = {};
	emu_.set_nack(true);
	ASSERT_EQ(hal_display_present(&disp_, fb), 0);
	int rc = 0;
	for (int i = 0; i < 2000 && rc != -EIO; i++) {
		std::this_thread::sleep_for(std::chrono::milliseconds(1));
		rc = hal_display_present(&disp_, fb);
	}
	EXPECT_EQ(rc, -EIO);
	emu_.set_nack(false);
	ssd1306_stats st;
	ssd1306_get_stats(dev_, &st);
	uint64_t sent = st.frames_sent;
	for (int i = 0; i < 2000 && st.frames_sent == sent; i++) {
		std::this_thread::sleep_for(std::chrono::milliseconds(1));
		(void)hal_display_present(&disp_, fb);
		ssd1306_get_stats(dev_, &st);
	}
	EXPECT_GT(st.frames_sent, sent) << "back";
	EXPECT_GE(st.bus_errors, 1u);
}

} // namespace
