// SPDX-License-Identifier: Apache-2.0
//
// The serial console backend (hal/linux/console_serial.c) on a real pty: lines out with CR LF,
// lines in with any line ending, control bytes dropped, overlong lines cut, and a line nobody
// reads filling the queue without ever blocking the caller.
#include <gtest/gtest.h>

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <pty.h>
#include <string>
#include <termios.h>
#include <unistd.h>

#include "../../hal/linux/console_serial.h"

namespace {

class ConsoleSerial : public ::testing::Test {
protected:
	void SetUp() override
	{
		ASSERT_EQ(openpty(&master_, &slave_, name_, nullptr, nullptr), 0);
		ASSERT_EQ(fcntl(master_, F_SETFL, fcntl(master_, F_GETFL) | O_NONBLOCK), 0);
		termios t;
		tcgetattr(master_, &t);
		cfmakeraw(&t);
		tcsetattr(master_, TCSANOW, &t);
		char err[256];
		ASSERT_EQ(console_serial_open(&c_, name_, 115200, err), 0) << err;
		h_.ops = &console_serial_ops;
		h_.priv = &c_;
	}
	void TearDown() override
	{
		console_serial_close(&c_);
		close(master_);
		close(slave_);
	}
	std::string drain()
	{
		std::string s;
		char b[4096];
		ssize_t n;
		while ((n = read(master_, b, sizeof b)) > 0)
			s.append(b, (size_t)n);
		return s;
	}
	void type(const std::string &s) { ASSERT_EQ(write(master_, s.data(), s.size()), (ssize_t)s.size()); }
	std::string line()
	{
		char buf[HAL_CONSOLE_LINE_MAX + 1];
		for (int i = 0; i < 100; i++) {
			int n = hal_console_read_line(&h_, buf, sizeof buf);
			if (n >= 0)
				return std::string(buf, (size_t)n);
			usleep(1000);
		}
		return "<none>";
	}
	int master_ = -1, slave_ = -1;
	char name_[128] = "";
	console_serial c_{};
	hal_console h_{};
};

TEST_F(ConsoleSerial, LinesOutEndWithCrLf)
{
	ASSERT_EQ(hal_console_write_line(&h_, "mode SWIM"), 0);
	ASSERT_EQ(hal_console_write_line(&h_, "failsafe leak: surface"), 0);
	usleep(20000);
	EXPECT_EQ(drain(), "mode SWIM\r\nfailsafe leak: surface\r\n");
	std::string longer(300, 'x');
	ASSERT_EQ(hal_console_write_line(&h_, longer.c_str()), 0);
	usleep(20000);
	EXPECT_EQ(drain(), std::string(HAL_CONSOLE_LINE_MAX, 'x') + "\r\n") << "cut at HAL_CONSOLE_LINE_MAX";
}

TEST_F(ConsoleSerial, LinesInWithAnyEndingAndNoControlBytes)
{
	type("arm\r\ndepth 2\nsur\x07" "face\rstatus\r");
	EXPECT_EQ(line(), "arm");
	EXPECT_EQ(line(), "depth 2");
	EXPECT_EQ(line(), "surface") << "the BEL is dropped";
	EXPECT_EQ(line(), "status");
	EXPECT_EQ(line(), "<none>");
	EXPECT_EQ(c_.stats.lines_in, 4u);
	EXPECT_EQ(c_.stats.bytes_ignored, 1u);
	type(std::string(500, 'y') + "\nok\n");
	EXPECT_EQ(line(), std::string(HAL_CONSOLE_LINE_MAX, 'y'));
	EXPECT_EQ(line(), "ok");
	EXPECT_EQ(c_.stats.lines_cut, 1u);
}

TEST_F(ConsoleSerial, NobodyReadingNeverBlocksAndDropsAreCounted)
{
	std::string l(100, 'z');
	int dropped = 0;
	for (int i = 0; i < 2000; i++) // about 200 KB into a pty nobody reads
		dropped += hal_console_write_line(&h_, l.c_str()) == -EAGAIN;
	EXPECT_GT(dropped, 0);
	EXPECT_EQ(c_.stats.lines_dropped, (uint64_t)dropped);
	std::string got = drain();
	usleep(20000);
	got += drain();
	EXPECT_GT(got.size(), 0u);
	// After the reader catches up the queue drains and lines go through again.
	for (int i = 0; i < 50; i++) {
		(void)hal_console_write_line(&h_, "x");
		drain();
	}
	EXPECT_EQ(hal_console_write_line(&h_, "again"), 0);
}

} // namespace
