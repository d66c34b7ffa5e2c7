// SPDX-License-Identifier: Apache-2.0
//
// Sanity checks of the simulator's physics and sensors (sim/physics.cpp, sensors.cpp): statics
// (neutral, floating, righting, resting on the seabed and on land), the leg drive and its motor
// (current, heat, trips, faults, supply voltage), a steady swim and its force balance, steering by
// the gait's offsets and amplitudes, current and surge, walking on the beach, determinism, and the
// sensors' rates and frames.  Run from the repo root (config/aqua.ini).
//
// Open water (flat sand 10 m down) unless a test says otherwise: the default pool's floor is only
// 2-4 m deep.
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

// The swim gait with a per-leg amplitude and offset.
void gait_legs(double t_s, const double amp_rad[DB_LEGS], const double offset_rad[DB_LEGS],
	       LegCommand cmd[DB_LEGS])
{
	const double w = 2 * kPi * kGaitFrequency_hz;
	for (unsigned i = 0; i < DB_LEGS; i++) {
		cmd[i].enabled = true;
		cmd[i].angle_rad = amp_rad[i] * std::cos(w * t_s + kTripodPhase_rad[i]) + offset_rad[i];
		cmd[i].velocity_ff_rad_s = -amp_rad[i] * w * std::sin(w * t_s + kTripodPhase_rad[i]);
	}
}

void gait(double t_s, double offset_rad, LegCommand cmd[DB_LEGS])
{
	double amp[DB_LEGS], off[DB_LEGS];
	for (unsigned i = 0; i < DB_LEGS; i++) {
		amp[i] = kGaitAmplitude_rad;
		off[i] = offset_rad;
	}
	gait_legs(t_s, amp, off, cmd);
}

// RHex's Buehler clock (Saranli, Buehler & Koditschek, IJRR 20(7), 2001), alternating tripods:
// each leg turns once per period (angle decreasing: the tip moves back along the ground), slowly
// through the stance sweep centred on "down" during the duty fraction, fast through the rest.
constexpr double kWalkPeriod_s = 1.0;
constexpr double kWalkDuty = 0.55;
constexpr double kWalkSweep_rad = 0.7;

void buehler(double t_s, LegCommand cmd[DB_LEGS])
{
	for (unsigned i = 0; i < DB_LEGS; i++) {
		const double u = t_s / kWalkPeriod_s + (kTripodPhase_rad[i] > 0 ? 0.5 : 0.0);
		const double cycles = std::floor(u), tau = u - cycles;
		double a, v;
		if (tau < kWalkDuty) {
			a = kPi / 2 + kWalkSweep_rad / 2 - kWalkSweep_rad * tau / kWalkDuty;
			v = -kWalkSweep_rad / (kWalkDuty * kWalkPeriod_s);
		} else {
			const double swing = 2 * kPi - kWalkSweep_rad;
			a = kPi / 2 - kWalkSweep_rad / 2 - swing * (tau - kWalkDuty) / (1 - kWalkDuty);
			v = -swing / ((1 - kWalkDuty) * kWalkPeriod_s);
		}
		cmd[i].enabled = true;
		cmd[i].angle_rad = a - 2 * kPi * cycles;
		cmd[i].velocity_ff_rad_s = v;
	}
}

// Attitude from the body -> world quaternion (x fwd, y left, z up).
struct Attitude {
	double nose_up_rad;   // forward axis above the horizon
	double left_up_rad;   // left axis above the horizon: positive roll (right side down)
	double heading_rad;   // of the forward axis, counter-clockwise from +x seen from above
};

Attitude attitude(const double q[4])
{
	const double w = q[0], x = q[1], y = q[2], z = q[3];
	const double fx = 1 - 2 * (y * y + z * z), fy = 2 * (x * y + w * z), fz = 2 * (x * z - w * y);
	const double ly_z = 2 * (y * z + w * x);
	return {std::asin(fz), std::asin(ly_z), std::atan2(fy, fx)};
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
	World water_ = open_water();

	static World open_water()
	{
		World w;
		w.kind = db::sim::WorldKind::OpenWater;
		return w;
	}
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

// ---- steering: the expected signs -----------------------------------------------------------
// Offsets toward "down" (+) tilt a flipper's thrust upward, toward "up" (-) downward.  So:
//   front legs + and hind legs -  -> nose up;      left legs + and right legs -  -> left side up
//   (positive roll);  left amplitude > right       -> more thrust on the left: turns right
//   (heading decreases);  left legs pointing forward (offset pi: thrust backward), right ones
//   back                                           -> turns left (heading increases).

Attitude swim_attitude(const db_robot &robot, const World &water, const double amp[DB_LEGS],
		       const double off[DB_LEGS], double seconds, double *mean_yaw_rate_rad_s = nullptr)
{
	Physics p(robot, water);
	const double start[3] = {0, 0, -4};
	p.reset(start, 0);
	LegCommand cmd[DB_LEGS];
	const int steps = static_cast<int>(seconds * kStepsPerSecond);
	double yaw_rate = 0;
	for (int k = 0; k < steps; k++) {
		gait_legs(p.time_s(), amp, off, cmd);
		p.step(kDt_s, cmd);
		if (2 * k >= steps)
			yaw_rate += p.body().omega_body_rad_s[2] / (steps - steps / 2);
	}
	if (mean_yaw_rate_rad_s)
		*mean_yaw_rate_rad_s = yaw_rate;
	return attitude(p.body().quat_wxyz);
}

TEST_F(SimPhysics, FrontDownHindUpOffsetsPitchTheNoseUp)
{
	robot_.buoyancy_ratio = 1.0;
	const double amp[DB_LEGS] = {0.5, 0.5, 0.5, 0.5, 0.5, 0.5};
	const double up[DB_LEGS] = {0.5, 0, -0.5, 0.5, 0, -0.5}; // FL ML HL FR MR HR
	const double down[DB_LEGS] = {-0.5, 0, 0.5, -0.5, 0, 0.5};
	const Attitude a = swim_attitude(robot_, water_, amp, up, 2);
	const Attitude b = swim_attitude(robot_, water_, amp, down, 2);
	std::printf("[   info   ] pitch: front +/hind - %.1f deg nose up, front -/hind + %.1f deg; roll %.2f, %.2f deg\n",
		    a.nose_up_rad * 180 / kPi, b.nose_up_rad * 180 / kPi, a.left_up_rad * 180 / kPi,
		    b.left_up_rad * 180 / kPi);
	EXPECT_GT(a.nose_up_rad, 5 * kPi / 180) << "front down / hind up offsets should pitch the nose up";
	EXPECT_LT(b.nose_up_rad, -5 * kPi / 180) << "front up / hind down offsets should pitch the nose down";
	EXPECT_LT(std::fabs(a.left_up_rad), 0.5 * std::fabs(a.nose_up_rad)) << "mostly pitch, little roll";
}

TEST_F(SimPhysics, LeftDownRightUpOffsetsRollTheLeftSideUp)
{
	robot_.buoyancy_ratio = 1.0;
	const double amp[DB_LEGS] = {0.5, 0.5, 0.5, 0.5, 0.5, 0.5};
	const double off[DB_LEGS] = {0.5, 0.5, 0.5, -0.5, -0.5, -0.5};
	const double rev[DB_LEGS] = {-0.5, -0.5, -0.5, 0.5, 0.5, 0.5};
	const Attitude a = swim_attitude(robot_, water_, amp, off, 2);
	const Attitude b = swim_attitude(robot_, water_, amp, rev, 2);
	std::printf("[   info   ] roll: left +/right - %.1f deg left up, reversed %.1f deg\n",
		    a.left_up_rad * 180 / kPi, b.left_up_rad * 180 / kPi);
	EXPECT_GT(a.left_up_rad, 5 * kPi / 180) << "left down / right up offsets should raise the left side";
	EXPECT_LT(b.left_up_rad, -5 * kPi / 180) << "the reverse should raise the right side";
}

TEST_F(SimPhysics, LeftRightAsymmetryYaws)
{
	// Yaw rate about body z (up): + turns left.  Measured over the second half of 3 s (the robot
	// stays level: a yaw rate about body z is one about world z).
	robot_.buoyancy_ratio = 1.0;
	const double amp_l[DB_LEGS] = {0.6, 0.6, 0.6, 0.3, 0.3, 0.3};
	const double amp_r[DB_LEGS] = {0.3, 0.3, 0.3, 0.6, 0.6, 0.6};
	const double zero[DB_LEGS] = {0, 0, 0, 0, 0, 0};
	const double amp[DB_LEGS] = {0.5, 0.5, 0.5, 0.5, 0.5, 0.5};
	const double spin[DB_LEGS] = {kPi, kPi, kPi, 0, 0, 0}; // left forward (reverse), right back
	double r_l, r_r, r_spin;
	const Attitude a = swim_attitude(robot_, water_, amp_l, zero, 3, &r_l);
	swim_attitude(robot_, water_, amp_r, zero, 3, &r_r);
	swim_attitude(robot_, water_, amp, spin, 3, &r_spin);
	std::printf("[   info   ] yaw rate: left amplitude 0.6 / right 0.3: %.2f rad/s, mirrored %.2f rad/s; "
		    "left reversed: %.2f rad/s\n",
		    r_l, r_r, r_spin);
	EXPECT_LT(r_l, -0.1) << "more thrust on the left should turn it right";
	EXPECT_GT(r_r, 0.1) << "more thrust on the right should turn it left";
	EXPECT_NEAR(r_l, -r_r, 0.2 * std::fabs(r_l)) << "mirror images should turn alike (the tripods are not mirror-symmetric, so not exactly)";
	EXPECT_GT(r_spin, 0.1) << "left thrusting back, right forward should spin it left";
	EXPECT_LT(std::fabs(a.left_up_rad), 15 * kPi / 180) << "turning, not rolling";
}

// ---- the surface, the seabed, current and surge --------------------------------------------

TEST_F(SimPhysics, FloatingRobotSwimsOnTheSurface)
{
	robot_.buoyancy_ratio = 1.02;
	Physics p(robot_, water_);
	const double z_eq = 0.5 * robot_.size_m[2] * (1 - 2 / robot_.buoyancy_ratio);
	const double start[3] = {0, 0, z_eq};
	p.reset(start, 0);
	LegCommand cmd[DB_LEGS];
	double frac_sum = 0, z_min = 0, z_max = -1;
	int n = 0;
	for (int k = 0; k < 20 * kStepsPerSecond; k++) {
		gait(p.time_s(), 0, cmd);
		p.step(kDt_s, cmd);
		if (k >= 10 * kStepsPerSecond) {
			frac_sum += p.forces().submerged_fraction;
			z_min = std::min(z_min, p.body().pos_m[2]);
			z_max = std::max(z_max, p.body().pos_m[2]);
			n++;
		}
	}
	const BodyState b = p.body();
	std::printf("[   info   ] surface swim: %.2f m in 20 s, %.3f m/s, z %.3f .. %.3f m, mean submerged %.3f\n",
		    b.pos_m[0], b.vel_m_s[0], z_min, z_max, frac_sum / n);
	EXPECT_GT(b.pos_m[0], 3.0) << "expected to swim forward at the surface";
	EXPECT_LT(frac_sum / n, 1.0) << "the hull should stay partly out of the water";
	EXPECT_GT(z_min, -0.5 * robot_.size_m[2] - 0.1) << "it should not dive away from the surface";
}

TEST_F(SimPhysics, NegativelyBuoyantRobotRestsOnTheSeabed)
{
	robot_.buoyancy_ratio = 0.95;
	Physics p(robot_, water_);
	const double half_h = 0.5 * robot_.size_m[2];
	const double start[3] = {0, 0, -water_.depth_m + 1.0};
	p.reset(start, 0);
	const LegCommand idle[DB_LEGS];
	double landed[3] = {0, 0, 0};
	for (int k = 0; k < 30 * kStepsPerSecond; k++) {
		p.step(kDt_s, idle);
		if (k == 15 * kStepsPerSecond)
			std::memcpy(landed, p.body().pos_m, sizeof landed);
	}
	const BodyState b = p.body();
	const double bottom = b.pos_m[2] - half_h;
	const Forces f = p.forces();
	std::printf("[   info   ] seabed: hull bottom %.4f m (floor %.1f), contact %.2f N up, vz %.1e m/s\n", bottom,
		    -water_.depth_m, f.contact_n[2], b.vel_m_s[2]);
	EXPECT_NEAR(bottom, -water_.depth_m, 0.005) << "the hull should rest on the floor, not sink into it";
	EXPECT_LT(std::fabs(b.vel_m_s[2]), 1e-3);
	ASSERT_LT(landed[2] - half_h, -water_.depth_m + 0.01) << "it should have landed within 15 s";
	EXPECT_LT(dist(b.pos_m, landed), 1e-3) << "once down it should not slide on a flat floor";
	EXPECT_LT(std::hypot(b.pos_m[0], b.pos_m[1]), 0.05) << "nor wander far while sinking (limp legs flap)";
	const double net_weight = (1 - robot_.buoyancy_ratio) * robot_.mass_kg * water_.water.gravity_m_s2;
	EXPECT_NEAR(f.contact_n[2], net_weight, 0.01 * net_weight) << "the floor carries the weight in water";
}

TEST_F(SimPhysics, CurrentCarriesARobotAtRest)
{
	robot_.buoyancy_ratio = 1.0;
	water_.water.current_m_s[0] = 0.2;
	Physics p(robot_, water_);
	const double start[3] = {0, 0, -5};
	p.reset(start, 0);
	const LegCommand idle[DB_LEGS];
	for (int k = 0; k < 60 * kStepsPerSecond; k++)
		p.step(kDt_s, idle);
	const BodyState b = p.body();
	std::printf("[   info   ] current 0.2 m/s: after 60 s vx %.3f m/s, drifted %.2f m\n", b.vel_m_s[0],
		    b.pos_m[0]);
	EXPECT_GT(b.vel_m_s[0], 0.17) << "it should drift at nearly the current's speed after 60 s";
	EXPECT_LT(b.vel_m_s[0], 0.2 + 1e-6) << "not faster than the water";
	EXPECT_GT(b.pos_m[0], 6.0);
	EXPECT_LT(std::fabs(b.pos_m[1]), 0.05);
	EXPECT_LT(std::fabs(b.pos_m[2] - start[2]), 0.05);
}

TEST_F(SimPhysics, NeutralRobotMovesWithTheSurge)
{
	robot_.buoyancy_ratio = 1.0;
	water_.water.surge_amplitude_m_s = 0.3;
	water_.water.surge_period_s = 8;
	Physics p(robot_, water_);
	const double start[3] = {0, 0, -2};
	p.reset(start, 0);
	const LegCommand idle[DB_LEGS];
	double max_err = 0, max_u = 0;
	for (int k = 0; k < 16 * kStepsPerSecond; k++) {
		p.step(kDt_s, idle);
		const BodyState b = p.body();
		double u[3];
		water_.flow(p.time_s(), b.pos_m, u);
		max_err = std::max(max_err, std::fabs(b.vel_m_s[0] - u[0]));
		max_u = std::max(max_u, std::fabs(u[0]));
	}
	std::printf("[   info   ] surge: water up to %.3f m/s, body speed off by at most %.4f m/s\n", max_u, max_err);
	EXPECT_GT(max_u, 0.2);
	EXPECT_LT(max_err, 0.1 * max_u) << "a neutral body should move with an oscillating flow";
}

// ---- on land ----------------------------------------------------------------------------------

struct Beach {
	World world;
	double x_m = 10; // dry sand, well above the shoreline
	Beach()
	{
		world.kind = db::sim::WorldKind::Beach;
	}
	double ground(double x) const { return world.ground_z(x, 0); }
};

// Place the robot standing on its legs (pointing down) on the beach, drives holding them.
void stand(Physics &p, const db_robot &robot, const Beach &b, LegCommand cmd[DB_LEGS])
{
	const double start[3] = {b.x_m, 0, b.ground(b.x_m) + robot.flipper_length_m + 0.005};
	p.reset(start, 0);
	for (unsigned i = 0; i < DB_LEGS; i++) {
		p.set_leg_angle(i, kPi / 2);
		cmd[i].enabled = true;
		cmd[i].angle_rad = kPi / 2;
		cmd[i].velocity_ff_rad_s = 0;
	}
}

TEST_F(SimPhysics, StandsOnItsLegsOnDrySand)
{
	Beach beach;
	ASSERT_GT(beach.ground(beach.x_m), 0.3) << "the test needs dry land";
	Physics p(robot_, beach.world);
	LegCommand cmd[DB_LEGS];
	stand(p, robot_, beach, cmd);
	double z5 = 0;
	for (int k = 0; k < 10 * kStepsPerSecond; k++) {
		p.step(kDt_s, cmd);
		if (k == 5 * kStepsPerSecond)
			z5 = p.body().pos_m[2];
	}
	const BodyState b = p.body();
	const double clearance = b.pos_m[2] - 0.5 * robot_.size_m[2] - beach.ground(b.pos_m[0]);
	std::printf("[   info   ] standing: hull %.3f m above the sand, moved %.2e m in the last 5 s\n", clearance,
		    b.pos_m[2] - z5);
	EXPECT_GT(clearance, 0.1) << "the legs should hold the hull off the ground";
	EXPECT_LT(std::fabs(b.pos_m[2] - z5), 1e-3) << "it should not sink into the ground";
	EXPECT_LT(std::fabs(b.pos_m[0] - beach.x_m), 0.01) << "static friction should hold it on the slope";
	EXPECT_EQ(p.forces().submerged_fraction, 0.0) << "on dry land";
	EXPECT_EQ(p.forces().flipper_n[0], 0.0) << "no water forces on land";
	for (unsigned i = 0; i < DB_LEGS; i++)
		EXPECT_TRUE(p.leg(i).in_contact) << db_leg_name(i);
	const double weight = robot_.mass_kg * water_.water.gravity_m_s2;
	EXPECT_NEAR(p.forces().contact_n[2], weight, 0.01 * weight) << "the legs carry the whole weight";
}

TEST_F(SimPhysics, BuehlerClockWalksUpTheBeach)
{
	Beach beach;
	Physics p(robot_, beach.world);
	LegCommand cmd[DB_LEGS];
	stand(p, robot_, beach, cmd);
	for (int k = 0; k < 2 * kStepsPerSecond; k++)
		p.step(kDt_s, cmd);
	const BodyState b0 = p.body();
	double max_tilt = 0;
	for (int k = 0; k < 10 * kStepsPerSecond; k++) {
		buehler(k * kDt_s, cmd);
		p.step(kDt_s, cmd);
		const Attitude a = attitude(p.body().quat_wxyz);
		max_tilt = std::max({max_tilt, std::fabs(a.left_up_rad), std::fabs(a.nose_up_rad - std::atan(beach.world.beach_slope))});
	}
	const BodyState b = p.body();
	const double dx = b.pos_m[0] - b0.pos_m[0];
	std::printf("[   info   ] walk: %.2f m up the beach in 10 s (%.3f m/s), %.2f m sideways, max tilt %.1f deg, "
		    "leg FL %.1f C\n",
		    dx, dx / 10, b.pos_m[1] - b0.pos_m[1], max_tilt * 180 / kPi, p.leg(0).temperature_c);
	EXPECT_GT(dx, 1.0) << "the walk should carry it forward by a clear margin";
	EXPECT_LT(std::fabs(b.pos_m[1] - b0.pos_m[1]), 0.3 * dx) << "and roughly straight";
	EXPECT_LT(max_tilt, 25 * kPi / 180) << "without tipping over";
	EXPECT_GT(b.pos_m[2] - 0.5 * robot_.size_m[2] - beach.ground(b.pos_m[0]), 0.0) << "hull above the sand";
}

// ---- motor and drive ----------------------------------------------------------------------------

double tau_per_amp(const db_robot &r)
{
	return r.motor_torque_constant_n_m_a * r.motor_gear_ratio * r.motor_gearbox_efficiency;
}

// Mean |current| of leg 0 oscillating at amp_rad, 2 Hz, in water, over the last of 3 s.
double mean_current(const db_robot &robot, const World &water, double amp_rad, double *max_err)
{
	Physics p(robot, water);
	const double start[3] = {0, 0, -4};
	p.reset(start, 0);
	LegCommand cmd[DB_LEGS];
	const double w = 2 * kPi * kGaitFrequency_hz;
	double sum = 0;
	int n = 0;
	for (int k = 0; k < 3 * kStepsPerSecond; k++) {
		const double t = p.time_s();
		cmd[0].enabled = true;
		cmd[0].angle_rad = amp_rad * std::cos(w * t);
		cmd[0].velocity_ff_rad_s = -amp_rad * w * std::sin(w * t);
		p.step(kDt_s, cmd);
		const LegState l = p.leg(0);
		*max_err = std::max(*max_err, std::fabs(l.current_a - l.torque_n_m / tau_per_amp(robot)));
		EXPECT_GE(l.supply_current_a, robot.motor_idle_current_a) << "an enabled drive draws its idle current";
		EXPECT_EQ(p.leg(1).supply_current_a, 0.0) << "a disabled drive draws nothing";
		if (k >= 2 * kStepsPerSecond) {
			sum += std::fabs(l.current_a);
			n++;
		}
	}
	return sum / n;
}

TEST_F(SimPhysics, MotorCurrentRisesWithLoad)
{
	robot_.buoyancy_ratio = 1.0;
	double err = 0;
	const double small = mean_current(robot_, water_, 0.2, &err);
	const double big = mean_current(robot_, water_, 0.6, &err);
	std::printf("[   info   ] motor: mean |I| %.2f A at 0.2 rad, %.2f A at 0.6 rad (2 Hz)\n", small, big);
	EXPECT_GT(big, 2 * small) << "a bigger stroke loads the motor more";
	EXPECT_LT(err, 1e-9) << "current = torque / (Kt * N * eta)";
}

TEST_F(SimPhysics, StallHeatsTheMotorUntilItTripsThenItRecovers)
{
	robot_.buoyancy_ratio = 1.0;
	Physics p(robot_, water_);
	const double start[3] = {0, 0, -4};
	p.reset(start, 0);
	p.set_drive_fault(0, db::sim::DriveFault::Stuck);
	LegCommand cmd[DB_LEGS];
	cmd[0].enabled = true;
	cmd[0].angle_rad = 1.0; // the jammed leg cannot get there: the loop saturates
	const double i_max = robot_.motor_max_torque_n_m / tau_per_amp(robot_);
	double t_trip = -1, t_prev = p.leg(0).temperature_c;
	for (int k = 0; k < 120 * kStepsPerSecond && t_trip < 0; k++) {
		p.step(kDt_s, cmd);
		const LegState l = p.leg(0);
		EXPECT_EQ(l.velocity_rad_s, 0.0) << "a stuck leg does not move";
		if (l.faulted) {
			t_trip = p.time_s();
			break;
		}
		EXPECT_NEAR(l.current_a, i_max, 1e-6 * i_max) << "the stalled drive sits at its current limit";
		EXPECT_GE(l.temperature_c, t_prev) << "and heats";
		t_prev = l.temperature_c;
	}
	std::printf("[   info   ] stall at %.1f A: tripped after %.1f s at %.1f C\n", i_max, t_trip,
		    p.leg(0).temperature_c);
	ASSERT_GT(t_trip, 0) << "the drive never tripped";
	EXPECT_NEAR(p.leg(0).temperature_c, robot_.motor_max_winding_c, 1.0) << "it trips at its limit";
	p.step(kDt_s, cmd); // the trip takes effect from the step after the one that reached the limit
	EXPECT_TRUE(p.leg(0).faulted);
	EXPECT_EQ(p.leg(0).torque_n_m, 0.0) << "a tripped drive gives no torque";
	EXPECT_EQ(p.leg(0).current_a, 0.0);
	// Still enabled: it stays tripped however long it cools.
	for (int k = 0; k < 60 * kStepsPerSecond; k++)
		p.step(kDt_s, cmd);
	EXPECT_LT(p.leg(0).temperature_c, robot_.motor_reset_winding_c);
	EXPECT_TRUE(p.leg(0).faulted) << "a trip is only cleared by disabling the drive";
	// Disable once cool, then enable: it drives again.
	cmd[0].enabled = false;
	p.step(kDt_s, cmd);
	EXPECT_FALSE(p.leg(0).faulted) << "disabled below the reset temperature clears the trip";
	cmd[0].enabled = true;
	p.step(kDt_s, cmd);
	EXPECT_FALSE(p.leg(0).faulted);
	EXPECT_GT(p.leg(0).torque_n_m, 0.0) << "the re-enabled drive pushes again";
}

TEST_F(SimPhysics, TripDoesNotClearWhileHot)
{
	robot_.buoyancy_ratio = 1.0;
	Physics p(robot_, water_);
	const double start[3] = {0, 0, -4};
	p.reset(start, 0);
	p.set_drive_fault(0, db::sim::DriveFault::Overheat, 200);
	LegCommand cmd[DB_LEGS];
	cmd[0].enabled = true;
	int k = 0;
	while (!p.leg(0).faulted && k++ < 60 * kStepsPerSecond)
		p.step(kDt_s, cmd);
	ASSERT_TRUE(p.leg(0).faulted);
	cmd[0].enabled = false; // disabled at once, still hot
	p.step(kDt_s, cmd);
	ASSERT_GT(p.leg(0).temperature_c, robot_.motor_reset_winding_c);
	EXPECT_TRUE(p.leg(0).faulted) << "a disable above the reset temperature must not clear the trip";
}

TEST_F(SimPhysics, DeadDriveIsLimpAndFaulted)
{
	robot_.buoyancy_ratio = 1.0;
	Physics p(robot_, water_);
	const double start[3] = {0, 0, -4};
	p.reset(start, 0);
	p.set_drive_fault(0, db::sim::DriveFault::Dead);
	LegCommand cmd[DB_LEGS]; // only the dead drive is told to move: nothing else stirs the water
	cmd[0].enabled = true;
	cmd[0].angle_rad = 1.0;
	for (int k = 0; k < 500; k++) {
		p.step(kDt_s, cmd);
		EXPECT_EQ(p.leg(0).torque_n_m, 0.0);
		EXPECT_EQ(p.leg(0).current_a, 0.0);
		EXPECT_EQ(p.leg(0).supply_current_a, 0.0) << "a dead drive draws nothing";
		EXPECT_TRUE(p.leg(0).faulted);
	}
	EXPECT_LT(std::fabs(p.leg(0).angle_rad), 1e-6) << "the dead leg should not move toward its setpoint";
	p.set_drive_fault(0, db::sim::DriveFault::None);
	p.step(kDt_s, cmd);
	EXPECT_FALSE(p.leg(0).faulted) << "clearing the fault revives the drive";
	EXPECT_GT(p.leg(0).torque_n_m, 0.0);
	for (int k = 0; k < 500; k++)
		p.step(kDt_s, cmd);
	EXPECT_NEAR(p.leg(0).angle_rad, 1.0, 0.01) << "and it reaches its setpoint";
}

TEST_F(SimPhysics, OverheatFaultHeatsUntilTheTripOnly)
{
	robot_.buoyancy_ratio = 1.0;
	Physics p(robot_, water_);
	const double start[3] = {0, 0, -4};
	p.reset(start, 0);
	p.set_drive_fault(0, db::sim::DriveFault::Overheat, 100);
	LegCommand cmd[DB_LEGS];
	cmd[0].enabled = cmd[1].enabled = true; // holding still: no load, no copper loss to speak of
	double t_trip = -1;
	for (int k = 0; k < 60 * kStepsPerSecond && t_trip < 0; k++) {
		p.step(kDt_s, cmd);
		if (p.leg(0).faulted)
			t_trip = p.time_s();
	}
	const double t_at_trip = p.leg(0).temperature_c;
	std::printf("[   info   ] overheat 100 W: tripped after %.1f s; healthy leg %.2f C\n", t_trip,
		    p.leg(1).temperature_c);
	ASSERT_GT(t_trip, 0) << "100 W into the winding should trip the drive within a minute";
	EXPECT_LT(p.leg(1).temperature_c, water_.water.temperature_c + 1) << "the healthy drive stays cool";
	for (int k = 0; k < 10 * kStepsPerSecond; k++)
		p.step(kDt_s, cmd);
	EXPECT_LT(p.leg(0).temperature_c, t_at_trip - 10) << "after the trip the extra heat stops and it cools";
}

TEST_F(SimPhysics, LowerSupplyVoltageLowersLegSpeed)
{
	robot_.buoyancy_ratio = 1.0;
	double speed[2];
	const double volts[2] = {16.8, 8.0};
	for (int run = 0; run < 2; run++) {
		Physics p(robot_, water_);
		const double start[3] = {0, 0, -4};
		p.reset(start, 0);
		p.set_supply_voltage(volts[run]);
		LegCommand cmd[DB_LEGS];
		cmd[0].enabled = true;
		double sum = 0;
		for (int k = 0; k < 2 * kStepsPerSecond; k++) {
			cmd[0].angle_rad = 40.0 * p.time_s(); // faster than it can: the leg spins at its limit
			cmd[0].velocity_ff_rad_s = 40.0;
			p.step(kDt_s, cmd);
			if (k >= kStepsPerSecond)
				sum += p.leg(0).velocity_rad_s;
		}
		speed[run] = sum / kStepsPerSecond;
	}
	const double no_load_8v = volts[1] / (robot_.motor_torque_constant_n_m_a * robot_.motor_gear_ratio);
	std::printf("[   info   ] spinning in water: %.1f rad/s at %.1f V, %.1f rad/s at %.1f V (no-load %.1f)\n",
		    speed[0], volts[0], speed[1], volts[1], no_load_8v);
	EXPECT_LT(speed[1], 0.8 * speed[0]) << "a lower supply should lower the leg's top speed";
	EXPECT_LT(speed[1], no_load_8v) << "never above the back-EMF's no-load speed";
	EXPECT_GT(speed[1], 0.3 * no_load_8v);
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
		EXPECT_EQ(std::memcmp(&legs[0][i].current_a, &legs[1][i].current_a, sizeof(double)), 0) << "leg " << i;
		EXPECT_EQ(std::memcmp(&legs[0][i].temperature_c, &legs[1][i].temperature_c, sizeof(double)), 0)
			<< "leg " << i;
	}
}

TEST_F(SimPhysics, IdenticalWalksOnTheBeachAreBitIdentical)
{
	// Contacts keep friction anchors from step to step: they must replay exactly too.
	BodyState s[2];
	double temp[2];
	for (int run = 0; run < 2; run++) {
		Beach beach;
		beach.x_m = 5.5; // just above the shoreline: walks into and out of the water's edge
		Physics p(robot_, beach.world);
		LegCommand cmd[DB_LEGS];
		stand(p, robot_, beach, cmd);
		p.set_drive_fault(2, db::sim::DriveFault::Stuck);
		for (int k = 0; k < 5 * kStepsPerSecond; k++) {
			buehler(k * kDt_s, cmd);
			p.step(kDt_s, cmd);
		}
		s[run] = p.body();
		temp[run] = p.leg(2).temperature_c;
	}
	EXPECT_EQ(std::memcmp(s[0].pos_m, s[1].pos_m, sizeof s[0].pos_m), 0)
		<< "pos x " << s[0].pos_m[0] << " vs " << s[1].pos_m[0];
	EXPECT_EQ(std::memcmp(s[0].quat_wxyz, s[1].quat_wxyz, sizeof s[0].quat_wxyz), 0);
	EXPECT_EQ(std::memcmp(s[0].vel_m_s, s[1].vel_m_s, sizeof s[0].vel_m_s), 0);
	EXPECT_EQ(std::memcmp(&temp[0], &temp[1], sizeof temp[0]), 0);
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
