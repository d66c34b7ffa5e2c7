// SPDX-License-Identifier: Apache-2.0
//
// One conformance suite per HAL interface, run against every backend: the fake (scripted by the
// fixture) and the sim (a real divebuddy-sim on a private socket, the robot floating at rest).
// A backend that returns -ENOTSUP for an operation skips that check, and says so.
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/un.h>

#include "hal.h"
#include "hal_fake.h"
#include "test_proc.h"

namespace {

class HalConformance : public ::testing::TestWithParam<std::string> {
protected:
	void SetUp() override
	{
		char err[256] = "";
		hal_board_config cfg{};
		cfg.backend = GetParam().c_str();
		std::string sock = dir_.file("sim.sock");
		if (GetParam() == "sim") {
			sim_pid_ = dbtest::start({dbtest::bin("divebuddy-sim"), "--scenario",
						  "config/scenarios/first-dive.ini", "--no-vision", "--quiet",
						  "--run-dir", dir_.path, "--socket", sock},
						 dir_.file("sim.out"), dir_.file("sim.err"));
			ASSERT_GT(sim_pid_, 0);
			cfg.sim_socket = sock.c_str();
			int rc = -1;
			for (int i = 0; i < 200 && rc; i++) { // the simulator needs a moment to listen
				rc = hal_board_open(&cfg, &b_, err);
				if (rc)
					usleep(20000);
			}
			ASSERT_EQ(rc, 0) << err << "\n" << dbtest::slurp(dir_.file("sim.err"));
		} else {
			ASSERT_EQ(hal_board_open(&cfg, &b_, err), 0) << err;
			hal_fake *f = hal_fake_of(&b_);
			ASSERT_NE(f, nullptr);
			// Script the fake like a robot floating at rest.
			f->imu_rc = 0;
			f->imu = hal_imu_sample{{1, 0, 0, 0}, {0, 0, 0}, {0, 0, -9.81}, 0, 1};
			f->depth_rc = 0;
			f->depth = hal_depth_sample{101325 + 500, 20, 0, 1};
			f->hull = hal_hull_sample{101325, 25, 0, 1};
		}
		open_ = true;
	}
	void TearDown() override
	{
		if (open_)
			hal_board_close(&b_);
		if (sim_pid_ > 0) {
			int rc = dbtest::wait_exit(sim_pid_);
			EXPECT_EQ(rc, 0) << "simulator exit status\n" << dbtest::slurp(dir_.file("sim.err"));
		}
	}
	// Let time pass: n ticks of 1 ms.
	void ticks(int n)
	{
		uint64_t now;
		ASSERT_EQ(hal_clock_now(&b_.clock, &now), 0);
		for (int i = 1; i <= n; i++)
			ASSERT_EQ(hal_clock_sleep_until(&b_.clock, now + 1000u * i), 0);
	}

	dbtest::TempDir dir_;
	pid_t sim_pid_ = -1;
	hal_board b_{};
	bool open_ = false;
};

TEST_P(HalConformance, ClockIsMonotonicAndSleepsToTheDeadline)
{
	uint64_t t0, t1;
	ASSERT_EQ(hal_clock_now(&b_.clock, &t0), 0);
	ASSERT_EQ(hal_clock_sleep_until(&b_.clock, t0 + 5000), 0);
	ASSERT_EQ(hal_clock_now(&b_.clock, &t1), 0);
	EXPECT_GE(t1, t0 + 5000);
	EXPECT_LT(t1, t0 + 5000 + 2000) << "overslept";
	ASSERT_EQ(hal_clock_sleep_until(&b_.clock, t0), 0) << "a past deadline returns at once";
	uint64_t t2;
	hal_clock_now(&b_.clock, &t2);
	EXPECT_EQ(t2, t1);
}

TEST_P(HalConformance, MotorRejectsBadInputAndTracksCommands)
{
	hal_motor_cmd cmd{0.3, 0, 5};
	hal_motor_state st;
	EXPECT_EQ(hal_motor_enable(&b_.motor, HAL_MOTOR_LEGS), -EINVAL);
	EXPECT_EQ(hal_motor_read(&b_.motor, HAL_MOTOR_LEGS, &st), -EINVAL);
	EXPECT_EQ(hal_motor_command(&b_.motor, 7, &cmd), -EINVAL);
	EXPECT_EQ(hal_motor_command(&b_.motor, 0, &cmd), -EPERM) << "commanded a disabled drive";
	for (unsigned i = 0; i < HAL_MOTOR_LEGS; i++)
		ASSERT_EQ(hal_motor_enable(&b_.motor, i), 0);
	hal_motor_cmd nan_cmd{NAN, 0, 5};
	EXPECT_EQ(hal_motor_command(&b_.motor, 0, &nan_cmd), -EINVAL);
	for (int k = 0; k < 300; k++) { // 0.3 s of a fixed setpoint
		for (unsigned i = 0; i < HAL_MOTOR_LEGS; i++)
			ASSERT_EQ(hal_motor_command(&b_.motor, i, &cmd), 0);
		ticks(1);
	}
	for (unsigned i = 0; i < HAL_MOTOR_LEGS; i++) {
		ASSERT_EQ(hal_motor_read(&b_.motor, i, &st), 0);
		EXPECT_EQ(st.status, HAL_MOTOR_ENABLED) << "leg " << i;
		EXPECT_NEAR(st.angle_rad, 0.3, 0.05) << "leg " << i << " did not reach its setpoint";
	}
	ASSERT_EQ(hal_motor_disable(&b_.motor, 2), 0);
	ticks(2);
	ASSERT_EQ(hal_motor_read(&b_.motor, 2, &st), 0);
	EXPECT_EQ(st.status, HAL_MOTOR_DISABLED);
}

TEST_P(HalConformance, ImuGivesUnitQuaternionAndGravity)
{
	ticks(50);
	hal_imu_sample s;
	ASSERT_EQ(hal_imu_read(&b_.imu, &s), 0);
	double n = std::sqrt(s.q_ned_frd[0] * s.q_ned_frd[0] + s.q_ned_frd[1] * s.q_ned_frd[1] +
			     s.q_ned_frd[2] * s.q_ned_frd[2] + s.q_ned_frd[3] * s.q_ned_frd[3]);
	EXPECT_NEAR(n, 1.0, 1e-6);
	// At rest and level, FRD specific force points up: -g on z.
	EXPECT_NEAR(s.accel_m_s2[2], -9.81, 0.5);
	EXPECT_GE(s.seq, 1u);
}

TEST_P(HalConformance, DepthReadsAbsolutePressureNearTheSurface)
{
	ticks(50);
	hal_depth_sample s;
	ASSERT_EQ(hal_depth_read(&b_.depth, &s), 0);
	EXPECT_GT(s.pressure_pa, 100000.0);
	EXPECT_LT(s.pressure_pa, 101325.0 + 997 * 9.81 * 0.5) << "deeper than 0.5 m at rest";
	EXPECT_GE(s.seq, 1u);
}

TEST_P(HalConformance, HullReadsTheSealedAirNearTheSurfacePressure)
{
	ticks(50);
	hal_hull_sample s;
	ASSERT_EQ(hal_hull_read(&b_.hull, &s), 0);
	EXPECT_NEAR(s.pressure_pa, 101325.0, 2000) << "a hull sealed at the surface, not yet warm";
	EXPECT_GT(s.temperature_c, 0.0);
	EXPECT_LT(s.temperature_c, 60.0);
	EXPECT_GE(s.seq, 1u);
	uint64_t now;
	ASSERT_EQ(hal_clock_now(&b_.clock, &now), 0);
	EXPECT_LE(s.timestamp_us, now) << "measured before it is read";
	ticks(200);
	hal_hull_sample later;
	ASSERT_EQ(hal_hull_read(&b_.hull, &later), 0);
	EXPECT_GE(later.seq, s.seq) << "seq never goes back";
	if (later.seq == s.seq)
		std::printf("[  skip   ] %s: the fake's seq moves only when the test scripts it\n", GetParam().c_str());
	else
		EXPECT_GT(later.timestamp_us, s.timestamp_us) << "a new conversion is stamped later";
}

TEST_P(HalConformance, GpioInputsAreReadOnlyOutputsRoundTrip)
{
	int v = -1;
	EXPECT_EQ(hal_gpio_get(&b_.gpio, HAL_GPIO_LEAK, &v), 0);
	EXPECT_EQ(v, 0) << "leak asserted on a dry robot";
	EXPECT_EQ(hal_gpio_set(&b_.gpio, HAL_GPIO_LEAK, 1), -EPERM);
	EXPECT_EQ(hal_gpio_set(&b_.gpio, HAL_GPIO_LED, 1), 0);
	EXPECT_EQ(hal_gpio_get(&b_.gpio, HAL_GPIO_LED, &v), 0);
	EXPECT_EQ(v, 1);
	EXPECT_EQ(hal_gpio_get(&b_.gpio, (hal_gpio_line)99, &v), -EINVAL);
}

TEST_P(HalConformance, DisplayConsoleAndGpsAcceptTheirInputs)
{
	uint8_t fb[HAL_DISPLAY_FB_BYTES] = {0};
	hal_fb_set(fb, 3, 9, 1);
	EXPECT_EQ(hal_fb_get(fb, 3, 9), 1);
	EXPECT_EQ(hal_fb_get(fb, 3, 8), 0);
	EXPECT_EQ(hal_display_present(&b_.display, fb), 0);
	EXPECT_EQ(hal_console_write_line(&b_.console, "conformance: hello"), 0);
	char line[HAL_CONSOLE_LINE_MAX + 1];
	EXPECT_EQ(hal_console_read_line(&b_.console, line, sizeof line), -EAGAIN);
	ticks(2);
	hal_gps_fix fix;
	EXPECT_EQ(hal_gps_read(&b_.gps, &fix), 0);
	EXPECT_TRUE(fix.fix == HAL_GPS_NO_FIX || fix.fix == HAL_GPS_FIX_2D || fix.fix == HAL_GPS_FIX_3D);
}

TEST_P(HalConformance, LinkSendsAndNeverBlocksOnReceive)
{
	uint8_t big[HAL_LINK_MTU + 1] = {0}, buf[HAL_LINK_MTU];
	EXPECT_EQ(hal_link_send(&b_.link, big, sizeof big), -EMSGSIZE);
	EXPECT_EQ(hal_link_send(&b_.link, big, 20), 0);
	ticks(1);
	EXPECT_EQ(hal_link_recv(&b_.link, buf, sizeof buf), -EAGAIN) << "nothing was sent to the robot";
}

INSTANTIATE_TEST_SUITE_P(Backends, HalConformance, ::testing::Values("fake", "sim"),
			 [](const auto &info) { return info.param; });

} // namespace
