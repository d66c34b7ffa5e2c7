// SPDX-License-Identifier: Apache-2.0
//
// The linux board (hal/linux/board_linux.c) and its hardware file (hal/linux/hardware_config.c):
// the shipped config/hardware.ini and the defaults, every loader error with its file:line; the
// board opened on this host from generated hardware files, with the IMU and the console on ptys
// (the IMU played by db::sim::MipImuEmulator), the GPS at a gpsd that is not running, and each real
// bus this host lacks (AF_CAN, /dev/i2c-*, GPIO chips) enabled: a clear error naming the device,
// nothing left open.  Then the unmodified control stack on that board: it takes the IMU's
// samples and refuses to arm without depth and drives, saying so on the console.  Also: the
// MS5611 hull barometer (hal/linux/hull_ms5611.c) against its datasheet and an emulated chip, and
// the two firmware behaviours the board needs (arming names what is missing; an unmeasured
// battery warns) on the fake board.  Run from the repository root.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fcntl.h>
#include <fstream>
#include <memory>
#include <mutex>
#include <netinet/in.h>
#include <pty.h>
#include <string>
#include <sys/socket.h>
#include <termios.h>
#include <thread>
#include <unistd.h>

#include "../../firmware/control.h"
#include "../../firmware/control_config.h"
#include "../../hal/linux/hardware_config.h"
#include "../../hal/linux/hull_ms5611.h"
#include "../../sim/mip_imu.h"
#include "db_mav.h"
#include "db_robot.h"
#include "hal.h"
#include "hal_backends.h"
#include "hal_fake.h"

namespace {

const uint8_t kKey[DB_MAV_KEY_BYTES] = {0x5e, 0x11, 0x0a, 0x77, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12,
					13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28};

uint64_t mono_us()
{
	timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

uint64_t wall_us()
{
	timespec ts;
	clock_gettime(CLOCK_REALTIME, &ts);
	return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

// A private temporary folder for the generated files.
class TempDir {
public:
	TempDir()
	{
		char tmpl[] = "/tmp/board_linux_test.XXXXXX";
		const char *d = mkdtemp(tmpl);
		path_ = d ? d : "";
	}
	~TempDir()
	{
		if (!path_.empty())
			(void)!system(("rm -rf '" + path_ + "'").c_str());
	}
	std::string write(const std::string &name, const std::string &text) const
	{
		std::string p = path_ + "/" + name;
		std::ofstream(p) << text;
		return p;
	}

private:
	std::string path_;
};

// ---- config/hardware.ini ---------------------------------------------------------------------

TEST(HardwareConfig, ShippedFileIsTheDefaultsAndTheRobotsWiring)
{
	hardware_config shipped, dflt;
	char err[HW_CONFIG_ERR_LEN] = "";
	ASSERT_EQ(hardware_config_load("config/hardware.ini", &shipped, err), 0) << err;
	hardware_config_default(&dflt);
	EXPECT_EQ(memcmp(&shipped, &dflt, sizeof dflt), 0) << "config/hardware.ini and the key table's defaults differ";
	EXPECT_TRUE(shipped.can.enabled);
	EXPECT_STREQ(shipped.can.interface, "can0");
	EXPECT_EQ(shipped.can.bitrate_bps, 1000000);
	for (int i = 0; i < CANOPEN_MAX_NODES; i++) {
		EXPECT_EQ(shipped.can.node_id[i], 11 + i) << "leg " << i << ": config/aqua.ini [legs] can_node_id";
		EXPECT_EQ(shipped.can.direction[i], 1);
	}
	EXPECT_DOUBLE_EQ(shipped.can.sync_hz, 250);
	EXPECT_STREQ(shipped.imu.device, "/dev/ttyS1");
	EXPECT_EQ(shipped.imu.baud, 115200);
	EXPECT_DOUBLE_EQ(shipped.imu.rate_hz, 100);
	EXPECT_STREQ(shipped.depth.bus, "/dev/i2c-1");
	EXPECT_EQ(shipped.depth.addr, 0x76);
	EXPECT_EQ(shipped.oled.addr, 0x3C);
	EXPECT_EQ(shipped.hull.addr, 0x77);
	EXPECT_STREQ(shipped.gps.port, "2947");
	EXPECT_STREQ(shipped.gpio.line[HAL_GPIO_KILL].chip, "gpiochip0");
	EXPECT_TRUE(shipped.gpio.line[HAL_GPIO_KILL].active_low);

	canopen_master_config mc;
	hardware_config_canopen(&shipped, &mc);
	EXPECT_EQ(mc.sync_period_us, CANOPEN_SYNC_PERIOD_US);
	EXPECT_EQ(mc.encoder_counts_per_rev, CANOPEN_ENCODER_COUNTS_PER_REV);
	EXPECT_LE(canopen_bus_load_worst(&mc), HW_CAN_LOAD_LIMIT);
	canopen_master_config want;
	canopen_master_config_default(&want);
	EXPECT_EQ(memcmp(&mc, &want, sizeof mc), 0) << "the robot's [can] is the master's default configuration";
}

TEST(HardwareConfig, KeysLeftOutTakeTheirDefaults)
{
	TempDir d;
	std::string p = d.write("hw.ini", "[oled]\nenabled = false\n[can]\ndirection = 1 1 1 -1 -1 -1\n");
	hardware_config hw, dflt;
	char err[HW_CONFIG_ERR_LEN] = "";
	ASSERT_EQ(hardware_config_load(p.c_str(), &hw, err), 0) << err;
	hardware_config_default(&dflt);
	EXPECT_FALSE(hw.oled.enabled);
	EXPECT_EQ(hw.can.direction[3], -1);
	EXPECT_EQ(hw.can.direction[2], 1);
	EXPECT_STREQ(hw.imu.device, dflt.imu.device);
	EXPECT_EQ(hw.depth.addr, 0x76);
	canopen_master_config mc;
	hardware_config_canopen(&hw, &mc);
	EXPECT_EQ(mc.direction[4], -1);
}

struct BadCase {
	const char *text;
	const char *where;  // "file:LINE: [section] key" expected at the start, after the path
	const char *says;   // and this somewhere in the message
};

class HardwareConfigError : public ::testing::TestWithParam<BadCase> {};

TEST_P(HardwareConfigError, NamesFileLineSectionKeyAndWhatIsExpected)
{
	TempDir d;
	std::string p = d.write("hw.ini", GetParam().text);
	hardware_config hw;
	char err[HW_CONFIG_ERR_LEN] = "";
	EXPECT_EQ(hardware_config_load(p.c_str(), &hw, err), -EINVAL) << GetParam().text;
	std::string msg = err, want = p + ":" + GetParam().where;
	EXPECT_EQ(msg.rfind(want, 0), 0u) << "expected it to start with '" << want << "'; got: " << msg;
	EXPECT_NE(msg.find(GetParam().says), std::string::npos) << "expected '" << GetParam().says << "' in: " << msg;
}

INSTANTIATE_TEST_SUITE_P(
	EveryPath, HardwareConfigError,
	::testing::Values(
		BadCase{"[can]\nenable = true\n", "2: [can] enable", "unknown key"},
		BadCase{"[imu]\nenabled = true\n[cam]\nenabled = 1\n", "4: [cam] enabled", "unknown key"},
		BadCase{"[gps]\nenabled = perhaps\n", "2: [gps] enabled", "not a boolean"},
		BadCase{"[imu]\ndevice = /dev/ttyS1\ndevice = /dev/ttyS2\n", "3: [imu] device", "duplicate"},
		BadCase{"[can]\nbitrate = 2000000\n", "2: [can] bitrate", "out of range"},
		BadCase{"[can]\nnode_ids = 11 12 13 14 15\n", "2: [can] node_ids", "6"},
		BadCase{"[can]\nnode_ids = 11 12 13 14 15 128\n", "2: [can] node_ids", "out of range"},
		BadCase{"\n[can]\nnode_ids = 11 12 13 14 15 11\n", "3: [can] node_ids", "node id 11 appears twice"},
		BadCase{"[can]\ndirection = 1 1 0 1 1 1\n", "2: [can] direction", "+1 or -1"},
		BadCase{"[can]\nsync_hz = 1000\n", "2: [can] sync_hz", "budget"},
		BadCase{"[can]\nsync_hz = 300\n", "2: [can] sync_hz", "whole number of us"},
		BadCase{"[can]\nheartbeat_ms = 100\nheartbeat_timeout_ms = 100\n", "3: [can] heartbeat_timeout_ms",
			"longer than heartbeat_ms"},
		BadCase{"[can]\ninterface = a_name_far_too_long\n", "2: [can] interface", "longer than"},
		BadCase{"[imu]\nbaud = 200000\n", "2: [imu] baud", "115200, 230400"},
		BadCase{"[imu]\nrate_hz = fast\n", "2: [imu] rate_hz", "not a number"},
		BadCase{"[console]\nbaud = 12345\n", "2: [console] baud", "standard tty rate"},
		BadCase{"[depth]\naddr = 0x80\n", "2: [depth] addr", "0x03..0x77"},
		BadCase{"[oled]\naddr = sixty\n", "2: [oled] addr", "0x03..0x77"},
		BadCase{"[depth]\nosr = 3000\n", "2: [depth] osr", "256, 512"},
		BadCase{"[hull]\nosr = 8192\n", "2: [hull] osr", "out of range"},
		BadCase{"[hull]\nenabled = true\naddr = 0x76\n", "3: [hull] addr", "depth sensor has that address"},
		BadCase{"[gpio]\nleak_offset = -1\n", "2: [gpio] leak_offset", "out of range"},
		BadCase{"[gpio]\nled_debounce_ms = 5\n", "2: [gpio] led_debounce_ms", "unknown key"},
		BadCase{"[link]\n bind = 1\n", "2: indented", "beginning of the line"}));

TEST(HardwareConfig, MissingFileIsENOENT)
{
	hardware_config hw;
	char err[HW_CONFIG_ERR_LEN] = "";
	EXPECT_EQ(hardware_config_load("/nonexistent/hardware.ini", &hw, err), -ENOENT);
	EXPECT_NE(std::string(err).find("/nonexistent/hardware.ini"), std::string::npos) << err;
}

// ---- the board on this host --------------------------------------------------------------------

// Two ptys: the IMU's (played by the emulator, in a thread, with a little noise: a live sensor
// never repeats itself bit for bit) and the console's (read by the test).
class LinuxBoard : public ::testing::Test {
protected:
	void SetUp() override
	{
		ASSERT_EQ(openpty(&imu_master_, &imu_slave_, imu_name_, nullptr, nullptr), 0) << strerror(errno);
		ASSERT_EQ(fcntl(imu_master_, F_SETFL, fcntl(imu_master_, F_GETFL) | O_NONBLOCK), 0);
		ASSERT_EQ(openpty(&con_master_, &con_slave_, con_name_, nullptr, nullptr), 0) << strerror(errno);
		ASSERT_EQ(fcntl(con_master_, F_SETFL, fcntl(con_master_, F_GETFL) | O_NONBLOCK), 0);
		termios t;
		tcgetattr(con_master_, &t);
		cfmakeraw(&t);
		tcsetattr(con_master_, TCSANOW, &t);
		emu_ = std::make_unique<db::sim::MipImuEmulator>(imu_master_);
		running_ = true;
		thread_ = std::thread([this] {
			db::sim::MipImuTruth truth;
			for (unsigned n = 0; running_; n++) {
				truth.gyro_rad_s[0] = (n & 1) ? 1e-4 : -1e-4;
				emu_->poll(mono_us(), truth);
				std::this_thread::sleep_for(std::chrono::microseconds(500));
			}
		});
		gps_port_ = unused_port();
	}
	void TearDown() override
	{
		if (opened_)
			hal_board_close(&board_);
		running_ = false;
		thread_.join();
		close(imu_master_);
		close(imu_slave_);
		close(con_master_);
		close(con_slave_);
	}

	// A TCP port nobody listens on: bound, then released.
	static int unused_port()
	{
		int s = socket(AF_INET, SOCK_STREAM, 0);
		sockaddr_in a{};
		a.sin_family = AF_INET;
		a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
		socklen_t len = sizeof a;
		int port = 1;
		if (s >= 0 && bind(s, (sockaddr *)&a, sizeof a) == 0 && getsockname(s, (sockaddr *)&a, &len) == 0)
			port = ntohs(a.sin_port);
		close(s);
		return port;
	}

	// The bench rig: the IMU and the console on ptys, the GPS at no gpsd, CAN and every I2C
	// device and GPIO off unless extra (appended, later sections' keys) turns them on.
	std::string hardware(const std::string &can = "enabled = false", const std::string &extra = "")
	{
		return "[can]\n" + can + "\n[imu]\ndevice = " + imu_name_ + "\nreply_timeout_ms = 500\n" +
		       "[console]\ndevice = " + con_name_ + "\n[gps]\nhost = 127.0.0.1\nport = " +
		       std::to_string(gps_port_) + "\n[link]\nbind = 127.0.0.1:0\npeer = 127.0.0.1:9\n" + extra +
		       (extra.find("[depth]") == std::string::npos ? "[depth]\nenabled = false\n" : "") +
		       (extra.find("[oled]") == std::string::npos ? "[oled]\nenabled = false\n" : "") +
		       (extra.find("[gpio]") == std::string::npos ? "[gpio]\nenabled = false\n" : "");
	}
	int open(const std::string &text)
	{
		file_ = dir_.write("hardware.ini", text);
		hal_board_config bc{"linux", nullptr, file_.c_str()};
		err_[0] = '\0';
		int rc = hal_board_open(&bc, &board_, err_);
		opened_ = rc == 0;
		return rc;
	}
	std::string console_text()
	{
		char buf[4096];
		ssize_t n;
		while ((n = read(con_master_, buf, sizeof buf)) > 0)
			console_.append(buf, (size_t)n);
		return console_;
	}

	TempDir dir_;
	std::string file_, console_;
	int imu_master_ = -1, imu_slave_ = -1, con_master_ = -1, con_slave_ = -1;
	char imu_name_[128] = "", con_name_[128] = "";
	int gps_port_ = 1;
	std::unique_ptr<db::sim::MipImuEmulator> emu_;
	std::atomic<bool> running_{false};
	std::thread thread_;
	hal_board board_{};
	bool opened_ = false;
	char err_[256] = "";
};

TEST_F(LinuxBoard, OpensTheBenchRigAndDisabledDevicesAnswerENODEV)
{
	ASSERT_EQ(open(hardware()), 0) << err_;
	char desc[512];
	ASSERT_EQ(hal_linux_describe(&board_, desc, sizeof desc), 0);
	EXPECT_NE(std::string(desc).find("disabled: drives depth hull oled gpio"), std::string::npos) << desc;
	hal_motor_state m;
	EXPECT_EQ(hal_motor_read(&board_.motor, 0, &m), -ENODEV);
	EXPECT_EQ(hal_motor_enable(&board_.motor, 5), -ENODEV);
	EXPECT_EQ(hal_motor_read(&board_.motor, HAL_MOTOR_LEGS, &m), -EINVAL);
	hal_depth_sample d;
	EXPECT_EQ(hal_depth_read(&board_.depth, &d), -ENODEV);
	hal_hull_sample h;
	EXPECT_EQ(hal_hull_read(&board_.hull, &h), -ENODEV);
	hal_power_sample p;
	EXPECT_EQ(hal_power_read(&board_.power, &p), -ENODEV) << "no battery monitor on this board";
	int v = 7;
	EXPECT_EQ(hal_gpio_get(&board_.gpio, HAL_GPIO_LEAK, &v), -ENODEV);
	EXPECT_EQ(hal_gpio_set(&board_.gpio, HAL_GPIO_POWER_EN, 1), -ENODEV);
	uint8_t fb[HAL_DISPLAY_FB_BYTES] = {};
	EXPECT_EQ(hal_display_present(&board_.display, fb), -ENODEV);
	hal_linux_stats st;
	ASSERT_EQ(hal_linux_get_stats(&board_, &st), 0);
	EXPECT_EQ(st.display_dropped, 1u) << "counted";
	EXPECT_FALSE(st.can_open);

	// The console is the pty's, the IMU streams, the GPS reads -EIO (no gpsd there).
	EXPECT_EQ(hal_console_write_line(&board_.console, "hello bench"), 0);
	hal_imu_sample s{};
	int rc = -EAGAIN;
	for (int i = 0; i < 500 && rc != 0; i++) {
		rc = hal_imu_read(&board_.imu, &s);
		std::this_thread::sleep_for(std::chrono::milliseconds(1));
	}
	EXPECT_EQ(rc, 0) << "no IMU sample within 0.5 s";
	EXPECT_NEAR(s.accel_m_s2[2], -9.80665, 1e-3);
	hal_gps_fix f;
	EXPECT_EQ(hal_gps_read(&board_.gps, &f), -EIO);
	std::this_thread::sleep_for(std::chrono::milliseconds(20));
	EXPECT_NE(console_text().find("hello bench\r\n"), std::string::npos) << console_;
	hal_udp_stats u;
	ASSERT_EQ(hal_udp_link_stats(&board_.link, &u), 0);
	EXPECT_NE(u.port, 0) << "the UDP link is bound";
}

TEST_F(LinuxBoard, EachAbsentBusIsAClearErrorNamingTheDevice)
{
	struct Case {
		std::string can, extra, section, says;
		int rc_a, rc_b; // either (a kernel with CAN has no such interface instead)
	} cases[] = {
		{"interface = dbnocan7", "", "hardware [can]", "dbnocan7", -EAFNOSUPPORT, -ENODEV},
		{"enabled = false", "[depth]\nbus = /dev/i2c-77\n", "hardware [depth]", "/dev/i2c-77", -ENOENT, -ENOENT},
		{"enabled = false", "[oled]\nbus = /dev/i2c-78\n", "hardware [oled]", "/dev/i2c-78", -ENOENT, -ENOENT},
		{"enabled = false", "[hull]\nenabled = true\nbus = /dev/i2c-79\n", "hardware [hull]", "/dev/i2c-79", -ENOENT,
		 -ENOENT},
		{"enabled = false", "[gpio]\nleak_chip = gpiochip77\n", "hardware [gpio]", "gpiochip77", -ENOENT, -ENOENT},
	};
	for (auto &c : cases) {
		int rc = open(hardware(c.can, c.extra));
		EXPECT_TRUE(rc == c.rc_a || rc == c.rc_b) << c.section << ": rc " << rc << ": " << err_;
		std::string e = err_;
		EXPECT_EQ(e.rfind(c.section, 0), 0u) << e;
		EXPECT_NE(e.find(c.says), std::string::npos) << e;
		EXPECT_FALSE(opened_);
	}
	// No IMU on the line named: fails before anything else is left open.
	std::string text = hardware();
	text.replace(text.find(imu_name_), strlen(imu_name_), "/dev/ttyDBNONE");
	EXPECT_EQ(open(text), -ENOENT) << err_;
	EXPECT_EQ(std::string(err_).rfind("hardware [imu]", 0), 0u) << err_;
	// A bad hardware file: the loader's message, file and line.
	EXPECT_EQ(open("[can]\nbogus = 1\n"), -EINVAL);
	EXPECT_EQ(std::string(err_).rfind(file_ + ":2: [can] bogus", 0), 0u) << err_;
	// And after all of that, the same ptys still open a working board (nothing held them).
	ASSERT_EQ(open(hardware()), 0) << err_;
}

TEST_F(LinuxBoard, ThisHostHasNoCanAndSaysSo)
{
	// The robot's own interface name: on a kernel without CAN, AF_CAN is refused outright.
	int rc = open(hardware("interface = can0"));
	ASSERT_NE(rc, 0);
	std::string e = err_;
	if (rc == -EAFNOSUPPORT)
		EXPECT_NE(e.find("CAN"), std::string::npos) << e;
	else
		EXPECT_EQ(rc, -ENODEV) << e; // a kernel with CAN but no can0
	EXPECT_EQ(e.rfind("hardware [can]", 0), 0u) << e;
}

// The unmodified control stack on the bench rig, in real time: it takes the IMU's samples, and
// an ARM over the real UDP link is refused with the reasons on the serial console.
TEST_F(LinuxBoard, ControlStackTakesImuSamplesAndRefusesToArmWithoutDepthAndDrives)
{
	ASSERT_EQ(open(hardware()), 0) << err_;
	static control_config cfg;
	static db_robot robot;
	static control c;
	char err[512] = "";
	ASSERT_EQ(control_config_load("config/control.ini", &cfg, err), 0) << err;
	ASSERT_EQ(db_robot_load("config/aqua.ini", &robot, err), 0) << err;
	memset(&c, 0, sizeof c);
	ASSERT_EQ(control_init(&c, &robot, &cfg, &board_, kKey, wall_us()), 0);

	hal_udp_stats u;
	ASSERT_EQ(hal_udp_link_stats(&board_.link, &u), 0);
	int tx = socket(AF_INET, SOCK_DGRAM, 0);
	ASSERT_GE(tx, 0);
	sockaddr_in to{};
	to.sin_family = AF_INET;
	to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
	to.sin_port = htons(u.port);
	static db_mav vision;
	ASSERT_EQ(db_mav_init(&vision, DB_MAV_SYSID, DB_MAV_COMPID_VISION, 1, kKey, false, wall_us()), 0);

	uint64_t deadline = 0;
	ASSERT_EQ(hal_clock_now(&board_.clock, &deadline), 0);
	const int ticks = 400;
	for (int i = 0; i < ticks; i++) {
		if (i == 300) { // the stack has had 0.3 s to see its sensors
			mavlink_message_t msg;
			db_mav_tick(&vision, wall_us());
			mavlink_msg_command_long_pack_status(vision.sysid, vision.compid, db_mav_tx(&vision), &msg,
							     DB_MAV_SYSID, DB_MAV_COMPID_CONTROL,
							     MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0);
			uint8_t buf[MAVLINK_MAX_PACKET_LEN];
			uint16_t n = db_mav_serialize(&vision, &msg, buf);
			ASSERT_EQ(sendto(tx, buf, n, 0, (sockaddr *)&to, sizeof to), (ssize_t)n) << strerror(errno);
		}
		deadline += c.period_us;
		int rc = hal_clock_sleep_until(&board_.clock, deadline);
		ASSERT_TRUE(rc == 0) << rc;
		uint64_t now = 0;
		ASSERT_EQ(hal_clock_now(&board_.clock, &now), 0);
		control_tick(&c, now);
	}
	close(tx);

	EXPECT_EQ(c.count.ticks, (uint64_t)ticks);
	hal_linux_stats st;
	ASSERT_EQ(hal_linux_get_stats(&board_, &st), 0);
	EXPECT_GE(st.imu_samples, 20u) << "100 Hz for 0.4 s";
	EXPECT_TRUE(c.imu_ok) << "the emulated IMU is live";
	EXPECT_EQ(c.count.imu_errors, 0u);
	EXPECT_EQ(c.count.imu_rejected, 0u);
	EXPECT_NEAR(c.roll_rad, 0, 1e-6);
	EXPECT_FALSE(c.depth_ok);
	EXPECT_GT(c.count.depth_errors, 0u) << "-ENODEV each tick: counted";
	EXPECT_GT(c.count.motor_errors, 0u);
	EXPECT_GT(c.count.power_errors, 0u);
	EXPECT_EQ(c.drives_up, 0u);
	EXPECT_EQ(c.mode, CONTROL_MODE_BOOT) << "never past BOOT without depth, never armed";
	EXPECT_GT(st.display_dropped, 0u) << "the OLED job ran against the absent display";
	std::string con = console_text();
	EXPECT_NE(con.find("arm refused: no depth, drives\r\n"), std::string::npos)
		<< "the reasons, on the serial console:\n" << con;
	EXPECT_EQ(con.find("IMU"), std::string::npos) << "the IMU was ready: " << con;
	control_stop(&c);
}

// ---- MS5611 hull barometer ---------------------------------------------------------------------

// The datasheet's example calibration and conversion (MS5611-01BA03, "Pressure and temperature
// calculation" table): C1..C6, D1, D2 -> dT 2366, TEMP 2007 (20.07 C), P 100009 (1000.09 mbar).
constexpr uint16_t kC[8] = {0x0000, 40127, 36924, 23317, 23282, 33464, 28312, 0x0000};
constexpr uint32_t kD1 = 9085466, kD2 = 8569150;

// TE's AN520 reference code, as published (the test's independent check of ms5611_crc4).
unsigned char an520_crc4(unsigned int n_prom[])
{
	unsigned int n_rem = 0, crc_read = n_prom[7];
	n_prom[7] = (0xFF00 & (n_prom[7]));
	for (int cnt = 0; cnt < 16; cnt++) {
		if (cnt % 2 == 1)
			n_rem ^= (unsigned short)((n_prom[cnt >> 1]) & 0x00FF);
		else
			n_rem ^= (unsigned short)(n_prom[cnt >> 1] >> 8);
		for (unsigned char n_bit = 8; n_bit > 0; n_bit--)
			n_rem = (n_rem & 0x8000) ? (n_rem << 1) ^ 0x3000 : (n_rem << 1);
	}
	n_rem = (0x000F & (n_rem >> 12));
	n_prom[7] = crc_read;
	return (unsigned char)(n_rem ^ 0x00);
}

TEST(Ms5611, DatasheetWorkedExample)
{
	double p, t;
	ASSERT_TRUE(ms5611_compute(kC, kD1, kD2, &p, &t));
	EXPECT_DOUBLE_EQ(t, 20.07);
	EXPECT_DOUBLE_EQ(p, 100009.0) << "1000.09 mbar";
	EXPECT_FALSE(ms5611_compute(kC, 0, kD2, &p, &t)) << "a conversion read too early";
	EXPECT_FALSE(ms5611_compute(kC, kD1, 1u << 24, &p, &t));
}

TEST(Ms5611, SecondOrderIsContinuousAt20CAndCorrectsTheCold)
{
	// D2 steps of 30 counts are about 0.1 C: either side of 20 C the two orders agree within a Pa.
	double p_above, t_above, p_below, t_below;
	uint32_t d2_20c = ((uint32_t)kC[5] << 8); // dT = 0: TEMP 2000 exactly
	ASSERT_TRUE(ms5611_compute(kC, kD1, d2_20c + 30, &p_above, &t_above));
	ASSERT_TRUE(ms5611_compute(kC, kD1, d2_20c - 30, &p_below, &t_below));
	EXPECT_NEAR(t_above, 20.0, 0.2);
	EXPECT_NEAR(t_below, 20.0, 0.2);
	EXPECT_NEAR(p_above, p_below, 30.0);
	// Very cold (-30 C): the second-order terms lower the temperature and raise the pressure
	// against the first-order result, as the datasheet's T2 and OFF2 > SENS2 * D1 / 2^21 do.
	int64_t dt = (-3000 - 2000) * (int64_t)(1 << 23) / kC[6];
	uint32_t d2 = (uint32_t)((int64_t)d2_20c + dt);
	double p, t;
	ASSERT_TRUE(ms5611_compute(kC, kD1, d2, &p, &t));
	double t1 = (2000 + ((dt * kC[6]) >> 23)) / 100.0;
	EXPECT_NEAR(t1, -30.0, 0.01);
	EXPECT_DOUBLE_EQ(t, t1 - (double)((dt * dt) >> 31) / 100.0) << "T2 = dT^2 / 2^31";
	const int64_t off1 = ((int64_t)kC[2] << 16) + ((kC[4] * dt) >> 7);
	const int64_t sens1 = ((int64_t)kC[1] << 15) + ((kC[3] * dt) >> 8);
	const double p_first = (double)(((((int64_t)kD1 * sens1) >> 21) - off1) >> 15);
	EXPECT_NE(p, p_first) << "OFF2 and SENS2 applied";
	EXPECT_GT(p, 10000.0);
	EXPECT_LT(p, 130000.0);
}

TEST(Ms5611, Crc4MatchesAn520)
{
	std::srand(5611);
	for (int k = 0; k < 200; k++) {
		uint16_t w[8];
		unsigned int ref[8];
		for (int i = 0; i < 8; i++)
			ref[i] = w[i] = (uint16_t)(std::rand() & 0xFFFF);
		EXPECT_EQ(ms5611_crc4(w), an520_crc4(ref)) << "PROM set " << k;
	}
}

// The chip behind the I2C bus interface: reset, PROM with its CRC, D1/D2 conversions that take
// the datasheet's time (an ADC read before the end reads 0), the datasheet's example values.
class Ms5611Chip {
public:
	Ms5611Chip()
	{
		static const i2c_bus_ops ops = {cmd, read, write};
		bus_ = {&ops, this, -1};
		memcpy(prom_, kC, sizeof prom_);
		prom_[7] = (uint16_t)(prom_[7] | ms5611_crc4(prom_));
	}
	i2c_bus *bus() { return &bus_; }
	std::mutex mu;
	bool nack = false, corrupt = false;
	uint32_t d1 = kD1, d2 = kD2;

private:
	static int cmd(i2c_bus *b, uint8_t addr, uint8_t c)
	{
		auto *e = static_cast<Ms5611Chip *>(b->priv);
		std::lock_guard<std::mutex> l(e->mu);
		if (e->nack || addr != MS5611_ADDR)
			return -EIO;
		if (c == MS5611_CMD_RESET)
			return e->pending_ = 0, 0;
		if ((c & 0xE1) != 0x40 || (c & 0x0F) > 8)
			return -EIO;
		e->pending_ = c;
		e->done_ = std::chrono::steady_clock::now() +
			   std::chrono::microseconds(ms5611_conversion_us(256 << ((c & 0x0F) / 2)));
		return 0;
	}
	static int read(i2c_bus *b, uint8_t addr, uint8_t c, uint8_t *data, size_t n)
	{
		auto *e = static_cast<Ms5611Chip *>(b->priv);
		std::lock_guard<std::mutex> l(e->mu);
		if (e->nack || addr != MS5611_ADDR)
			return -EIO;
		if (c >= MS5611_CMD_PROM && c <= MS5611_CMD_PROM + 14 && !(c & 1) && n == 2) {
			uint16_t w = e->prom_[(c - MS5611_CMD_PROM) / 2];
			if (e->corrupt && c == MS5611_CMD_PROM + 4)
				w ^= 0x0010;
			data[0] = (uint8_t)(w >> 8);
			data[1] = (uint8_t)w;
			return 0;
		}
		if (c == MS5611_CMD_ADC_READ && n == 3) {
			uint32_t v = 0;
			if (e->pending_ && std::chrono::steady_clock::now() >= e->done_)
				v = e->pending_ < MS5611_CMD_D2 ? e->d1 : e->d2;
			e->pending_ = 0;
			data[0] = (uint8_t)(v >> 16);
			data[1] = (uint8_t)(v >> 8);
			data[2] = (uint8_t)v;
			return 0;
		}
		return -EIO;
	}
	static int write(i2c_bus *, uint8_t, uint8_t, const uint8_t *, size_t) { return -EIO; }

	i2c_bus bus_{};
	uint16_t prom_[8];
	uint8_t pending_ = 0;
	std::chrono::steady_clock::time_point done_;
};

int mono_now(hal_clock *, uint64_t *now_us)
{
	*now_us = mono_us();
	return 0;
}
int no_sleep(hal_clock *, uint64_t) { return -ENOTSUP; }
const hal_clock_ops kMonoOps = {mono_now, no_sleep, nullptr};

class Ms5611Driver : public ::testing::Test {
protected:
	void TearDown() override { ms5611_close(dev_); }
	int open(int osr = 1024, double rate = 40)
	{
		ms5611_config cfg{nullptr, 0, osr, rate};
		int rc = ms5611_open(&dev_, &cfg, chip_.bus(), &clock_, err_);
		hull_ = {&ms5611_ops, dev_};
		return rc;
	}
	int wait_new(uint32_t seq, hal_hull_sample *s, int ms = 2000)
	{
		int rc = -EAGAIN;
		for (int i = 0; i < ms; i++) {
			rc = hal_hull_read(&hull_, s);
			if (rc == 0 && s->seq > seq)
				return 0;
			std::this_thread::sleep_for(std::chrono::milliseconds(1));
		}
		return rc == 0 ? -ETIMEDOUT : rc;
	}
	Ms5611Chip chip_;
	hal_clock clock_{&kMonoOps, nullptr};
	ms5611 *dev_ = nullptr;
	hal_hull hull_{};
	char err_[256] = "";
};

TEST_F(Ms5611Driver, ConvertsWhatTheChipMeasures)
{
	ASSERT_EQ(open(), 0) << err_;
	hal_hull_sample s{};
	ASSERT_EQ(wait_new(0, &s), 0);
	EXPECT_DOUBLE_EQ(s.pressure_pa, 100009.0);
	EXPECT_DOUBLE_EQ(s.temperature_c, 20.07);
	EXPECT_GT(s.timestamp_us, 0u);
	uint32_t seq = s.seq;
	ASSERT_EQ(wait_new(seq, &s), 0);
	EXPECT_EQ(s.seq, seq + 1) << "one per conversion";
	ms5611_stats st;
	ms5611_get_stats(dev_, &st);
	EXPECT_GE(st.conversions, 2u);
	EXPECT_EQ(st.bad_values, 0u) << "the driver waits the datasheet's conversion time";
}

TEST_F(Ms5611Driver, BusErrorsFailReadsUntilTheChipAnswersAgain)
{
	ASSERT_EQ(open(256, 40), 0) << err_;
	hal_hull_sample s{};
	ASSERT_EQ(wait_new(0, &s), 0);
	{
		std::lock_guard<std::mutex> l(chip_.mu);
		chip_.nack = true;
	}
	int rc = 0;
	for (int i = 0; i < 1000 && rc != -EIO; i++) {
		rc = hal_hull_read(&hull_, &s);
		std::this_thread::sleep_for(std::chrono::milliseconds(1));
	}
	EXPECT_EQ(rc, -EIO) << "after MS5611_ERRORS_TO_FAIL failed conversions";
	{
		std::lock_guard<std::mutex> l(chip_.mu);
		chip_.nack = false;
	}
	rc = -EIO;
	for (int i = 0; i < 1000 && rc != 0; i++) {
		rc = hal_hull_read(&hull_, &s);
		std::this_thread::sleep_for(std::chrono::milliseconds(1));
	}
	EXPECT_EQ(rc, 0) << "recovers with the next good conversion";
}

TEST_F(Ms5611Driver, StartUpFaultsSayWhat)
{
	chip_.corrupt = true;
	EXPECT_EQ(open(), -EIO);
	EXPECT_NE(std::string(err_).find("CRC"), std::string::npos) << err_;
	chip_.corrupt = false;
	chip_.nack = true;
	EXPECT_EQ(open(), -EIO);
	EXPECT_NE(std::string(err_).find("0x77"), std::string::npos) << err_;
	chip_.nack = false;
	EXPECT_EQ(open(8192), -EINVAL) << "the MS5611 has no OSR 8192";
	EXPECT_EQ(open(4096, 100), -EINVAL) << "two 9 ms conversions do not fit 100 Hz";
	ms5611_config cfg{"/dev/i2c-dbnone", 0, 4096, 10};
	EXPECT_EQ(ms5611_open(&dev_, &cfg, nullptr, &clock_, err_), -ENOENT);
	EXPECT_NE(std::string(err_).find("/dev/i2c-dbnone"), std::string::npos) << err_;
}

// ---- what the control stack does with absent drives and an unmeasured battery (fake board) ----

class ControlOnAbsentDevices : public ::testing::Test {
protected:
	void SetUp() override
	{
		hal_board_config bc{"fake", nullptr, nullptr};
		char err[512] = "";
		ASSERT_EQ(hal_board_open(&bc, &board_, err), 0) << err;
		opened_ = true;
		fake_ = hal_fake_of(&board_);
		ASSERT_EQ(control_config_load("config/control.ini", &cfg_, err), 0) << err;
		ASSERT_EQ(db_robot_load("config/aqua.ini", &robot_, err), 0) << err;
		ASSERT_EQ(control_init(&c_, &robot_, &cfg_, &board_, kKey, 1700000000ull * 1000000ull), 0);
		fake_->imu_rc = 0;
		fake_->depth_rc = 0;
		fake_->depth.pressure_pa = cfg_.surface_pressure_pa + 9000;
	}
	void TearDown() override
	{
		if (opened_)
			hal_board_close(&board_);
	}
	void run(int ticks)
	{
		for (int i = 0; i < ticks; i++) {
			fake_->imu.seq++;
			fake_->imu.gyro_rad_s[0] = (i & 1) ? 1e-6 : -1e-6;
			fake_->depth.seq++;
			fake_->depth.timestamp_us = t_;
			fake_->depth.pressure_pa += (i & 1) ? 1e-3 : -1e-3;
			ASSERT_EQ(hal_clock_sleep_until(&board_.clock, t_), 0);
			control_tick(&c_, t_);
			t_ += c_.period_us;
			fake_->link_out_count = 0;
		}
	}
	hal_board board_{};
	bool opened_ = false;
	hal_fake *fake_ = nullptr;
	control_config cfg_{};
	db_robot robot_{};
	control c_{};
	uint64_t t_ = 1000;
};

TEST_F(ControlOnAbsentDevices, ArmingNamesEachDriveThatDoesNotAnswer)
{
	fake_->motor_ideal = false;
	fake_->motor[DB_LEG_ML].status = HAL_MOTOR_FAULT;
	fake_->motor[DB_LEG_HR].status = HAL_MOTOR_FAULT;
	run(10);
	const char *why = nullptr;
	EXPECT_EQ(control_request_mode(&c_, CONTROL_MODE_IDLE, &why), -EPERM);
	ASSERT_NE(why, nullptr);
	EXPECT_STREQ(why, "no drive ML HR");
	fake_->motor[DB_LEG_ML].status = HAL_MOTOR_DISABLED;
	fake_->motor[DB_LEG_HR].status = HAL_MOTOR_DISABLED;
	run(1);
	EXPECT_EQ(control_request_mode(&c_, CONTROL_MODE_IDLE, &why), 0) << why;
}

TEST_F(ControlOnAbsentDevices, ArmingWithoutAnyDeviceNamesThemAll)
{
	fake_->imu_rc = -ENODEV;
	fake_->depth_rc = -ENODEV;
	fake_->motor_ideal = false;
	for (auto &m : fake_->motor)
		m.status = HAL_MOTOR_FAULT;
	run(10);
	const char *why = nullptr;
	EXPECT_EQ(control_request_mode(&c_, CONTROL_MODE_IDLE, &why), -EPERM);
	ASSERT_NE(why, nullptr);
	EXPECT_STREQ(why, "no IMU, depth, drives");
	fake_->motor[DB_LEG_HR].status = HAL_MOTOR_DISABLED;
	run(1);
	EXPECT_EQ(control_request_mode(&c_, CONTROL_MODE_IDLE, &why), -EPERM);
	EXPECT_STREQ(why, "no IMU, depth, drive FL ML HL FR MR") << "the longest: fits a STATUSTEXT after 'arm refused: '";
	EXPECT_LE(strlen("arm refused: ") + strlen(why), 50u);
	EXPECT_EQ(c_.mode, CONTROL_MODE_BOOT);
}

TEST_F(ControlOnAbsentDevices, AnUnmeasuredBatteryWarnsOnceArmedInsteadOfStayingSilent)
{
	fake_->power_rc = -ENODEV; // the linux board's battery monitor
	run(10);
	const char *why = nullptr;
	ASSERT_EQ(control_request_mode(&c_, CONTROL_MODE_IDLE, &why), 0) << why;
	EXPECT_GT(c_.count.power_errors, 0u);
	run((int)(cfg_.failsafe.battery_timeout_s * 1000) - 100);
	EXPECT_FALSE(c_.fsr.raised & (1u << FS_BATTERY_SENSOR)) << "within battery_timeout_s of boot";
	run(200);
	EXPECT_TRUE(c_.fsr.raised & (1u << FS_BATTERY_SENSOR)) << "armed, blind battery failsafes: warn";
	EXPECT_EQ(failsafe_table[FS_BATTERY_SENSOR].action, FSA_WARN);
	EXPECT_TRUE(mode_armed(c_.mode)) << "a warning, not an abort";
	// A measurement clears it (after clear_s), and a stale one raises it again.
	fake_->power_rc = 0;
	run((int)(cfg_.failsafe.clear_s * 1000) + 100);
	EXPECT_FALSE(c_.fsr.raised & (1u << FS_BATTERY_SENSOR));
	fake_->power_rc = -EIO;
	run((int)(cfg_.failsafe.battery_timeout_s * 1000) + 100);
	EXPECT_TRUE(c_.fsr.raised & (1u << FS_BATTERY_SENSOR)) << "a monitor that stops answering";
}

} // namespace
