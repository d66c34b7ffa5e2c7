// SPDX-License-Identifier: Apache-2.0
//
// Open-water sanity checks of the simulator's physics and sensors (sim/physics.cpp, sensors.cpp):
// statics (neutral, floating, righting), the leg drive, a steady swim, the sign of the flipper
// forces for each gait offset, determinism, and the sensors' rates and frames.  Run from the repo
// root (config/aqua.ini).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>

#include "../../sim/physics.h"
#include "../../sim/sensors.h"

namespace {

using db::sim::BodyState;
using db::sim::Forces;
using db::sim::LegCommand;
using db::sim::LegState;
using db::sim::Physics;
using db::sim::Sensors;
using db::sim::World;

constexpr double kDt_s = 1e-3;
constexpr double kPi = 3.14159265358979323846;
constexpr int kStepsPerSecond = 1000;

// The swim gait of the brief: amplitude 0.5 rad at 2 Hz, alternating tripods (FL, HL, MR at phase
// 0; ML, FR, HR at pi), in leg order FL ML HL FR MR HR.
constexpr double kGaitAmplitude_rad = 0.5;
constexpr double kGaitFrequency_hz = 2.0;
constexpr double kTripodPhase_rad[DB_LEGS] = {0, kPi, 0, kPi, 0, kPi};

void gait(double t_s, double offset_rad, LegCommand cmd[DB_LEGS])
{
	const double w = 2 * kPi * kGaitFrequency_hz;
	for (unsigned i = 0; i < DB_LEGS; i++) {
		cmd[i].enabled = true;
		cmd[i].angle_rad = kGaitAmplitude_rad * std::cos(w * t_s + kTripodPhase_rad[i]) + offset_rad;
		cmd[i].velocity_ff_rad_s = -kGaitAmplitude_rad * w * std::sin(w * t_s + kTripodPhase_rad[i]);
	}
}

double roll_rad(const double q[4])
{
	return std::atan2(2 * (q[0] * q[1] + q[2] * q[3]), 1 - 2 * (q[1] * q[1] + q[2] * q[2]));
}

double dist(const double a[3], const double b[3])
{
	return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
			 (a[2] - b[2]) * (a[2] - b[2]));
}

class SimPhysics : public ::testing::Test {
protected:
	void SetUp() override
	{
		char err[DB_ROBOT_ERR_LEN] = "";
		const int rc = db_robot_load("config/aqua.ini", &robot_, err);
		ASSERT_EQ(rc, 0) << "db_robot_load(config/aqua.ini): " << err
				 << " (run the test from the repo root)";
	}
	db_robot robot_{};
	World water_{};
};

struct GaitResult {
	double start_m[3], end_m[3];
	double mean_vel_m_s[3];     // world, over the last averaging window
	double mean_flipper_n[3];   // world, same window
	double mean_body_drag_n[3]; // world, same window
};

// Swim the tripod gait around offset_rad for seconds, averaging over the last avg_s.
GaitResult swim(const db_robot &robot, const World &water, double offset_rad, double depth_m,
		double seconds, double avg_s)
{
	Physics p(robot, water);
	const double start[3] = {0, 0, -depth_m};
	p.reset(start, 0);
	GaitResult r{};
	std::memcpy(r.start_m, start, sizeof start);
	const int steps = static_cast<int>(seconds * kStepsPerSecond);
	const int avg_from = steps - static_cast<int>(avg_s * kStepsPerSecond);
	LegCommand cmd[DB_LEGS];
	int n = 0;
	for (int k = 0; k < steps; k++) {
		gait(p.time_s(), offset_rad, cmd);
		p.step(kDt_s, cmd);
		if (k >= avg_from) {
			const BodyState b = p.body();
			const Forces f = p.forces();
			for (int i = 0; i < 3; i++) {
				r.mean_vel_m_s[i] += b.vel_m_s[i];
				r.mean_flipper_n[i] += f.flipper_n[i];
				r.mean_body_drag_n[i] += f.body_drag_n[i];
			}
			n++;
		}
	}
	for (int i = 0; i < 3; i++) {
		r.mean_vel_m_s[i] /= n;
		r.mean_flipper_n[i] /= n;
		r.mean_body_drag_n[i] /= n;
	}
	std::memcpy(r.end_m, p.body().pos_m, sizeof r.end_m);
	return r;
}

TEST_F(SimPhysics, NeutralRobotAtRestStaysPut)
{
	robot_.buoyancy_ratio = 1.0;
	ASSERT_GT(robot_.cob_m[2], 0) << "this test assumes the centre of buoyancy above the centre of mass";
	Physics p(robot_, water_);
	const double start[3] = {0, 0, -2};
	p.reset(start, 0);
	const LegCommand idle[DB_LEGS];
	for (int k = 0; k < 60 * kStepsPerSecond; k++)
		p.step(kDt_s, idle);
	const BodyState b = p.body();
	EXPECT_LT(dist(b.pos_m, start), 0.05)
		<< "expected drift < 5 cm in 60 s, got " << dist(b.pos_m, start) << " m (at " << b.pos_m[0]
		<< ", " << b.pos_m[1] << ", " << b.pos_m[2] << ")";
	EXPECT_NEAR(std::fabs(roll_rad(b.quat_wxyz)), 0, 1e-6) << "a level neutral robot should stay level";
	EXPECT_DOUBLE_EQ(p.forces().submerged_fraction, 1.0);
	double f[3];
	p.specific_force_body(f);
	EXPECT_NEAR(f[0], 0, 1e-9);
	EXPECT_NEAR(f[1], 0, 1e-9);
	EXPECT_NEAR(f[2], water_.water.gravity_m_s2, 1e-9) << "at rest the accelerometer reads +g up (x fwd, y left, z up)";
}

TEST_F(SimPhysics, PositivelyBuoyantRobotFloatsAtTheSurface)
{
	robot_.buoyancy_ratio = 1.02;
	Physics p(robot_, water_);
	const double start[3] = {0, 0, -2};
	p.reset(start, 0);
	const LegCommand idle[DB_LEGS];
	double max_z_m = -1e9;
	for (int k = 0; k < 60 * kStepsPerSecond; k++) {
		p.step(kDt_s, idle);
		max_z_m = std::max(max_z_m, p.body().pos_m[2]);
	}
	const BodyState b = p.body();
	const double half_h = 0.5 * robot_.size_m[2];
	// Level box: submerged fraction 1/ratio, so the centre of mass sits half_h*(1 - 2/ratio) deep.
	const double z_eq = half_h * (1 - 2 / robot_.buoyancy_ratio);
	std::printf("[   info   ] float: CoM z %.4f m (analytic %.4f), hull top %.1f mm above the water, "
		    "vz %.2e m/s, submerged %.4f\n",
		    b.pos_m[2], z_eq, 1e3 * (b.pos_m[2] + half_h), b.vel_m_s[2], p.forces().submerged_fraction);
	EXPECT_LT(std::fabs(b.pos_m[2]), half_h + 0.005)
		<< "expected the centre of mass within half the hull height (" << half_h << " m) of the surface, got z = " << b.pos_m[2];
	EXPECT_NEAR(b.pos_m[2], z_eq, 0.005) << "expected the level-box float height";
	EXPECT_GT(b.pos_m[2] + half_h, 0) << "the hull top should be out of the water";
	EXPECT_LT(std::fabs(b.vel_m_s[2]), 0.01) << "expected it to have settled, vertical speed " << b.vel_m_s[2] << " m/s";
	EXPECT_LT(max_z_m, 0) << "it should float, not jump out: its centre of mass reached z = " << max_z_m;
	EXPECT_LT(std::fabs(roll_rad(b.quat_wxyz)), 0.01);
}

TEST_F(SimPhysics, TiltedRobotRightsItself)
{
	// "Idle" here is drives on, legs held at 0: the real robot holds its flippers while it waits.
	robot_.buoyancy_ratio = 1.0;
	Physics p(robot_, water_);
	const double start[3] = {0, 0, -2};
	const double roll0 = 20 * kPi / 180;
	const double q0[4] = {std::cos(0.5 * roll0), std::sin(0.5 * roll0), 0, 0};
	p.reset_pose(start, q0);
	ASSERT_NEAR(roll_rad(p.body().quat_wxyz), roll0, 1e-9);
	LegCommand hold[DB_LEGS];
	for (LegCommand &c : hold)
		c.enabled = true;
	double first_zero_s = -1, max_4_6 = 0, max_8_10 = 0;
	for (int k = 0; k < 10 * kStepsPerSecond; k++) {
		p.step(kDt_s, hold);
		const double r = roll_rad(p.body().quat_wxyz);
		const double t = p.time_s();
		if (k == 250) {
			EXPECT_LT(p.body().omega_body_rad_s[0], 0) << "the righting moment should roll it back toward level";
		}
		if (first_zero_s < 0 && r <= 0)
			first_zero_s = t;
		if (t >= 4 && t < 6)
			max_4_6 = std::max(max_4_6, std::fabs(r));
		if (t >= 8)
			max_8_10 = std::max(max_8_10, std::fabs(r));
	}
	std::printf("[   info   ] righting: level after %.2f s, max roll 4-6 s %.1f deg, 8-10 s %.1f deg\n",
		    first_zero_s, max_4_6 * 180 / kPi, max_8_10 * 180 / kPi);
	EXPECT_GT(first_zero_s, 0) << "never came back to level";
	EXPECT_LT(first_zero_s, 2.0) << "expected level within 2 s, took " << first_zero_s << " s";
	EXPECT_LT(max_4_6, 10 * kPi / 180) << "expected |roll| < 10 deg after 4 s, got " << max_4_6 * 180 / kPi;
	EXPECT_LT(max_8_10, 5 * kPi / 180) << "expected |roll| < 5 deg after 8 s, got " << max_8_10 * 180 / kPi;
}

TEST_F(SimPhysics, LegDriveTracksWithinItsLimits)
{
	robot_.buoyancy_ratio = 1.0;
	Physics p(robot_, water_);
	const double start[3] = {0, 0, -2};
	p.reset(start, 0);
	LegCommand cmd[DB_LEGS];
	cmd[0].enabled = true;
	cmd[0].angle_rad = 1.0;
	cmd[1].enabled = true;
	cmd[1].angle_rad = 1.0;
	cmd[1].torque_limit_n_m = 1.0; // below the motor's own limit
	double max_t0 = 0, max_t1 = 0, max_v0 = 0;
	for (int k = 0; k < 500; k++) {
		p.step(kDt_s, cmd);
		max_t0 = std::max(max_t0, std::fabs(p.leg(0).torque_n_m));
		max_t1 = std::max(max_t1, std::fabs(p.leg(1).torque_n_m));
		max_v0 = std::max(max_v0, std::fabs(p.leg(0).velocity_rad_s));
		EXPECT_EQ(p.leg(2).torque_n_m, 0.0) << "a disabled drive gives no torque";
	}
	EXPECT_NEAR(p.leg(0).angle_rad, 1.0, 0.01) << "leg 0 should have reached its setpoint in 0.5 s";
	EXPECT_LE(max_t0, robot_.motor_max_torque_n_m + 1e-12);
	EXPECT_LE(max_t1, 1.0 + 1e-12) << "the command's torque limit must hold";
	EXPECT_LE(max_v0, robot_.motor_max_speed_rad_s + 1e-12);
	EXPECT_LT(p.leg(1).angle_rad, p.leg(0).angle_rad + 1e-9) << "the torque-limited leg cannot be ahead";
	// (A limp leg is not expected to stay put: the hull moves under the other legs' reaction, and a
	// nearly weightless flipper weathervanes into the flow that makes.)
}

TEST_F(SimPhysics, TripodGaitReachesSteadyForwardSpeed)
{
	robot_.buoyancy_ratio = 1.0;
	const GaitResult r = swim(robot_, water_, 0, 3, 30, 5);
	const GaitResult a = swim(robot_, water_, 0, 3, 27.5, 2.5); // first half of the last 5 s
	const double v = r.mean_vel_m_s[0];
	const double v_first = a.mean_vel_m_s[0];
	const double v_second = 2 * v - v_first; // the other half
	std::printf("[   info   ] swim: %.3f m/s forward (%.3f then %.3f over the last 5 s); thrust %.3f N, "
		    "hull drag %.3f N; lateral drift %.3f m, depth change %.3f m\n",
		    v, v_first, v_second, r.mean_flipper_n[0], r.mean_body_drag_n[0], r.end_m[1] - r.start_m[1],
		    r.end_m[2] - r.start_m[2]);
	EXPECT_GT(v, 0.3) << "terminal forward speed (m/s) expected in 0.3 .. 1.5";
	EXPECT_LT(v, 1.5) << "terminal forward speed (m/s) expected in 0.3 .. 1.5";
	EXPECT_NEAR(v_first, v_second, 0.02 * v) << "speed should be steady over the last 5 s";
	EXPECT_NEAR(r.mean_flipper_n[0], -r.mean_body_drag_n[0], 0.05 * r.mean_flipper_n[0])
		<< "at terminal speed the mean thrust should balance the hull's drag";
	EXPECT_LT(std::fabs(r.end_m[1] - r.start_m[1]), 0.5) << "the symmetric gait should swim straight";
	EXPECT_LT(std::fabs(r.end_m[2] - r.start_m[2]), 0.5) << "the symmetric gait should hold depth";
}

TEST_F(SimPhysics, GaitOffsetDownPushesTheBodyDown)
{
	robot_.buoyancy_ratio = 1.0;
	const GaitResult r = swim(robot_, water_, -kPi / 2, 3, 10, 5);
	EXPECT_LT(r.mean_flipper_n[2], 0) << "flippers pointing up should push down, mean force z = " << r.mean_flipper_n[2] << " N";
	EXPECT_LT(r.end_m[2] - r.start_m[2], -0.3) << "expected to dive more than 0.3 m in 10 s";
}

TEST_F(SimPhysics, GaitOffsetUpPushesTheBodyUp)
{
	robot_.buoyancy_ratio = 1.0;
	const GaitResult r = swim(robot_, water_, kPi / 2, 4, 10, 5);
	EXPECT_GT(r.mean_flipper_n[2], 0) << "flippers pointing down should push up, mean force z = " << r.mean_flipper_n[2] << " N";
	EXPECT_GT(r.end_m[2] - r.start_m[2], 0.3) << "expected to rise more than 0.3 m in 10 s";
}

TEST_F(SimPhysics, GaitOffsetForwardSwimsBackward)
{
	robot_.buoyancy_ratio = 1.0;
	const GaitResult r = swim(robot_, water_, kPi, 3, 10, 2);
	EXPECT_LT(r.mean_flipper_n[0], 0) << "flippers pointing forward should push back, mean force x = " << r.mean_flipper_n[0] << " N";
	EXPECT_LT(r.mean_vel_m_s[0], -0.1) << "expected to swim backward, vx = " << r.mean_vel_m_s[0] << " m/s";
	EXPECT_LT(r.end_m[0] - r.start_m[0], -0.5);
}

TEST_F(SimPhysics, IdenticalRunsAreBitIdentical)
{
	BodyState s[2];
	LegState legs[2][DB_LEGS];
	for (int run = 0; run < 2; run++) {
		Physics p(robot_, water_);
		const double start[3] = {0.5, -1, -0.3}; // near the surface, to cross it
		p.reset(start, 0.3);
		LegCommand cmd[DB_LEGS];
		for (int k = 0; k < 5 * kStepsPerSecond; k++) {
			gait(p.time_s(), 0.2, cmd);
			cmd[4].torque_limit_n_m = 0.5; // asymmetric, saturating
			cmd[5].enabled = k % 1000 < 500;
			p.step(kDt_s, cmd);
		}
		s[run] = p.body();
		for (unsigned i = 0; i < DB_LEGS; i++)
			legs[run][i] = p.leg(i);
	}
	EXPECT_EQ(std::memcmp(s[0].pos_m, s[1].pos_m, sizeof s[0].pos_m), 0)
		<< "pos x " << s[0].pos_m[0] << " vs " << s[1].pos_m[0];
	EXPECT_EQ(std::memcmp(s[0].quat_wxyz, s[1].quat_wxyz, sizeof s[0].quat_wxyz), 0);
	EXPECT_EQ(std::memcmp(s[0].vel_m_s, s[1].vel_m_s, sizeof s[0].vel_m_s), 0);
	EXPECT_EQ(std::memcmp(s[0].omega_body_rad_s, s[1].omega_body_rad_s, sizeof s[0].omega_body_rad_s), 0);
	EXPECT_EQ(std::memcmp(s[0].accel_m_s2, s[1].accel_m_s2, sizeof s[0].accel_m_s2), 0);
	for (unsigned i = 0; i < DB_LEGS; i++) {
		EXPECT_EQ(std::memcmp(&legs[0][i].angle_rad, &legs[1][i].angle_rad, sizeof(double)), 0) << "leg " << i;
		EXPECT_EQ(std::memcmp(&legs[0][i].velocity_rad_s, &legs[1][i].velocity_rad_s, sizeof(double)), 0)
			<< "leg " << i;
	}
}

TEST_F(SimPhysics, SensorsSampleAtTheirRatesInFrdNed)
{
	robot_.buoyancy_ratio = 1.0;
	Physics p(robot_, water_);
	const double start[3] = {0, 0, -2};
	const double yaw = 30 * kPi / 180; // toward the left (y) in the sim's frame: west of north
	p.reset(start, yaw);
	Sensors s(robot_, water_, 42);
	EXPECT_FALSE(s.imu_ready());
	EXPECT_FALSE(s.depth_ready());
	const LegCommand idle[DB_LEGS];
	s.update(0, p);
	ASSERT_TRUE(s.imu_ready());
	ASSERT_TRUE(s.depth_ready());
	EXPECT_EQ(s.imu().timestamp_us, 0u);
	EXPECT_EQ(s.depth().timestamp_us, 0u);
	for (uint64_t k = 1; k < 1000; k++) {
		p.step(kDt_s, idle);
		s.update(k * 1000, p);
	}
	EXPECT_EQ(s.imu().seq, 100u) << "imu at " << robot_.imu_rate_hz << " Hz over 1 s";
	EXPECT_EQ(s.depth().seq, 50u) << "depth at " << robot_.depth_rate_hz << " Hz over 1 s";
	EXPECT_EQ(s.imu().timestamp_us, 990000u);
	EXPECT_EQ(s.depth().timestamp_us, 980000u);

	const hal_imu_sample &imu = s.imu();
	const double g = water_.water.gravity_m_s2, sa = 5 * robot_.imu_accel_noise_m_s2;
	EXPECT_NEAR(imu.accel_m_s2[0], 0, sa);
	EXPECT_NEAR(imu.accel_m_s2[1], 0, sa);
	EXPECT_NEAR(imu.accel_m_s2[2], -g, sa) << "FRD: -g on z at rest, level";
	for (int i = 0; i < 3; i++)
		EXPECT_NEAR(imu.gyro_rad_s[i], 0, 5 * robot_.imu_gyro_noise_rad_s);
	// A left turn in the sim is a negative yaw about NED's down axis.
	EXPECT_NEAR(imu.q_ned_frd[0], std::cos(0.5 * yaw), 1e-9);
	EXPECT_NEAR(imu.q_ned_frd[1], 0, 1e-9);
	EXPECT_NEAR(imu.q_ned_frd[2], 0, 1e-9);
	EXPECT_NEAR(imu.q_ned_frd[3], -std::sin(0.5 * yaw), 1e-9);

	const double p_expect = water_.water.atmospheric_pa + water_.water.density_kg_m3 * g * 2.0;
	EXPECT_NEAR(s.depth().pressure_pa, p_expect, 5 * robot_.depth_noise_pa) << "pressure at 2 m";
	EXPECT_DOUBLE_EQ(s.depth().temperature_c, 20.0);
}

TEST_F(SimPhysics, ImuSeesNoseUpAsPositivePitch)
{
	Physics p(robot_, water_);
	const double start[3] = {0, 0, -2};
	const double pitch = 10 * kPi / 180;
	// Nose up in x fwd / y left / z up is a negative rotation about +y.
	const double q[4] = {std::cos(0.5 * pitch), 0, -std::sin(0.5 * pitch), 0};
	p.reset_pose(start, q);
	Sensors s(robot_, water_, 1);
	s.update(0, p);
	const double *qn = s.imu().q_ned_frd;
	const double pitch_ned = std::asin(2 * (qn[0] * qn[2] - qn[3] * qn[1]));
	EXPECT_NEAR(pitch_ned, pitch, 1e-9) << "NED/FRD pitch is positive nose up";
	// The port is at the tail, which a nose-up robot holds deeper.
	const double tail_depth_m = 2 - robot_.depth_sensor_m[0] * std::sin(pitch);
	EXPECT_NEAR(s.depth().pressure_pa,
		    water_.water.atmospheric_pa + water_.water.density_kg_m3 * water_.water.gravity_m_s2 * tail_depth_m,
		    5 * robot_.depth_noise_pa);
}

} // namespace
