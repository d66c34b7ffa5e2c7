// SPDX-License-Identifier: Apache-2.0
//
// Leg control (firmware/leg.c) against a model of the drive and the leg: the drive's PD loop with
// velocity feed-forward and torque clamp (config/aqua.ini motor kp/kd, as sim/physics.cpp), leg
// inertia and water damping.  Step targets converge, moving targets are tracked with small lag
// thanks to the feed-forward, and every clamp acts and reports its flag.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "../../firmware/gait_config.h"
#include "../../firmware/leg.h"
#include "db_robot.h"
#include "hal_motor.h"

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDt = 1e-3;

struct Fixture {
	db_robot robot{};
	leg_config cfg{};
	Fixture()
	{
		char err[DB_ROBOT_ERR_LEN] = "";
		EXPECT_EQ(db_robot_load("config/aqua.ini", &robot, err), 0) << err;
		gait_settings s;
		char gerr[GAIT_CONFIG_ERR_LEN] = "";
		EXPECT_EQ(gait_config_load("config/gait.ini", &s, gerr), 0) << gerr;
		cfg = s.leg;
	}
};

// The drive and the leg: J a = clamp(kp (sp - q) + kd (ff - v), +-limit) - b v + load.
struct Plant {
	const db_robot &r;
	double q = 0, v = 0, load_n_m = 0, damping = 0.02, last_tau = 0;
	bool stuck = false;
	explicit Plant(const db_robot &robot) : r(robot) {}
	hal_motor_state state() const { return hal_motor_state{q, v, 0, 25, HAL_MOTOR_ENABLED, 0}; }
	void step(const hal_motor_cmd &c)
	{
		const int n = 20;
		const double h = kDt / n;
		double lim = std::min(c.torque_limit_n_m, r.motor_max_torque_n_m);
		for (int i = 0; i < n; i++) {
			double tau = std::clamp(r.motor_kp_n_m_rad * (c.angle_rad - q) + r.motor_kd_n_m_s_rad * (c.velocity_ff_rad_s - v),
						-lim, lim);
			last_tau = tau;
			if (stuck)
				continue;
			v += h * (tau - damping * v + load_n_m) / r.leg_inertia_kg_m2;
			q += h * v;
		}
	}
};

TEST(Leg, InitChecksConfigAndCutsLimitsToTheRobot)
{
	Fixture f;
	leg_control l;
	leg_config c = f.cfg;
	c.velocity_limit_rad_s = 100;
	c.torque_limit_n_m = 100;
	ASSERT_EQ(leg_control_init(&l, &c, &f.robot), 0);
	EXPECT_EQ(l.cfg.velocity_limit_rad_s, f.robot.motor_max_speed_rad_s);
	EXPECT_EQ(l.cfg.torque_limit_n_m, f.robot.motor_max_torque_n_m);
	c = f.cfg;
	c.continuous = false;
	c.angle_min_rad[2] = 1;
	c.angle_max_rad[2] = 0.5;
	EXPECT_EQ(leg_control_init(&l, &c, &f.robot), -EINVAL);
	c = f.cfg;
	c.velocity_ff_gain = 2;
	EXPECT_EQ(leg_control_init(&l, &c, &f.robot), -EINVAL);
	hal_motor_cmd out;
	leg_target t{0, 0};
	hal_motor_state m{0, 0, 0, 25, HAL_MOTOR_ENABLED, 0};
	ASSERT_EQ(leg_control_init(&l, &f.cfg, &f.robot), 0);
	EXPECT_EQ(leg_control_step(&l, 6, &t, &m, kDt, &out), (unsigned)LEG_INVALID);
}

TEST(Leg, StepTargetConvergesAtTheVelocityLimit)
{
	Fixture f;
	leg_control l;
	ASSERT_EQ(leg_control_init(&l, &f.cfg, &f.robot), 0);
	Plant p(f.robot);
	const leg_target t{1.0, 0};
	hal_motor_cmd out;
	double max_v = 0;
	int settle = -1;
	unsigned seen = 0;
	for (int i = 0; i < 1000; i++) {
		hal_motor_state m = p.state();
		seen |= leg_control_step(&l, DB_LEG_MR, &t, &m, kDt, &out);
		p.step(out);
		max_v = std::max(max_v, std::fabs(p.v));
		if (settle < 0 && std::fabs(p.q - t.angle_rad) < 0.002)
			settle = i;
	}
	EXPECT_TRUE(seen & LEG_CLAMP_RATE) << "a step is rate limited";
	EXPECT_NEAR(p.q, 1.0, 1e-3) << "converges";
	EXPECT_NEAR(p.v, 0, 1e-2);
	ASSERT_GE(settle, 0);
	// 1 rad at velocity_limit takes 1 / limit s; allow the drive's lag on top.
	EXPECT_GE(settle * kDt, 1.0 / f.cfg.velocity_limit_rad_s - 2 * kDt);
	EXPECT_LT(settle * kDt, 1.0 / f.cfg.velocity_limit_rad_s + 0.05);
	EXPECT_LT(max_v, 1.3 * f.cfg.velocity_limit_rad_s) << "little overshoot of the commanded rate";
}

// A swim stroke: 0.6 rad at 2 Hz; tracking error with and without velocity feed-forward.
double stroke_error(const Fixture &f, double ff_gain, double kp, double load)
{
	leg_config c = f.cfg;
	c.velocity_ff_gain = ff_gain;
	c.kp = kp;
	c.kd_s = kp > 0 ? c.kd_s : 0;
	leg_control l;
	EXPECT_EQ(leg_control_init(&l, &c, &f.robot), 0);
	Plant p(f.robot);
	p.q = 0.6;
	p.load_n_m = load;
	const double w = 2 * kPi * 2;
	double worst = 0;
	hal_motor_cmd out;
	for (int i = 0; i < 3000; i++) {
		double t = i * kDt;
		leg_target tg{0.6 * std::cos(w * t), -0.6 * w * std::sin(w * t)};
		hal_motor_state m = p.state();
		leg_control_step(&l, DB_LEG_FL, &tg, &m, kDt, &out);
		p.step(out);
		double tn = (i + 1) * kDt; // the plant is now at the end of the tick
		if (i > 1000)
			worst = std::max(worst, std::fabs(p.q - 0.6 * std::cos(w * tn)));
	}
	return worst;
}

TEST(Leg, FeedForwardTracksAMovingTargetWithSmallLag)
{
	Fixture f;
	double with_ff = stroke_error(f, 1.0, 0, 0);
	double without = stroke_error(f, 0.0, 0, 0);
	EXPECT_LT(with_ff, 0.02) << "rad, 0.6 rad 2 Hz stroke";
	EXPECT_LT(with_ff, 0.3 * without) << "feed-forward: " << with_ff << " rad, none: " << without << " rad";
	// Under a steady load the outer PD takes out part of the drive's droop.
	double droop = stroke_error(f, 1.0, 0, 2.0);
	double pd = stroke_error(f, 1.0, f.cfg.kp, 2.0);
	EXPECT_LT(pd, 0.9 * droop) << "outer PD " << pd << " rad vs plain CSP " << droop << " rad under 2 N*m";
}

TEST(Leg, VelocityFeedForwardIsClamped)
{
	Fixture f;
	leg_control l;
	ASSERT_EQ(leg_control_init(&l, &f.cfg, &f.robot), 0);
	hal_motor_state m{0, 17, 0, 25, HAL_MOTOR_ENABLED, 0}; // moving: the damping torque is small
	hal_motor_cmd out;
	leg_target t{0, 50};
	unsigned fl = leg_control_step(&l, 0, &t, &m, kDt, &out);
	EXPECT_TRUE(fl & LEG_CLAMP_VELOCITY);
	EXPECT_EQ(out.velocity_ff_rad_s, f.cfg.velocity_limit_rad_s);
	t.velocity_rad_s = 16;
	fl = leg_control_step(&l, 0, &t, &m, kDt, &out);
	EXPECT_FALSE(fl & LEG_CLAMP_VELOCITY);
	EXPECT_DOUBLE_EQ(out.velocity_ff_rad_s, 16.0);
	// Standing still, the same feed-forward would ask for kd * 16 N*m of damping: cut to the limit.
	m.velocity_rad_s = 0;
	fl = leg_control_step(&l, 0, &t, &m, kDt, &out);
	EXPECT_TRUE(fl & LEG_CLAMP_TORQUE);
	EXPECT_NEAR(out.velocity_ff_rad_s, f.cfg.torque_limit_n_m / f.robot.motor_kd_n_m_s_rad, 1e-12);
}

TEST(Leg, AngleRangeClampsTargetAndSetpoint)
{
	Fixture f;
	leg_config c = f.cfg;
	c.continuous = false;
	for (unsigned i = 0; i < DB_LEGS; i++) {
		c.angle_min_rad[i] = -0.5;
		c.angle_max_rad[i] = 1.0;
	}
	leg_control l;
	ASSERT_EQ(leg_control_init(&l, &c, &f.robot), 0);
	Plant p(f.robot);
	hal_motor_cmd out;
	leg_target t{2.0, 3.0};
	unsigned seen = 0;
	double highest = -1e9;
	for (int i = 0; i < 500; i++) {
		hal_motor_state m = p.state();
		seen |= leg_control_step(&l, 1, &t, &m, kDt, &out);
		highest = std::max(highest, out.angle_rad);
		p.step(out);
	}
	EXPECT_TRUE(seen & LEG_CLAMP_ANGLE);
	EXPECT_LE(highest, 1.0) << "the setpoint never leaves the range";
	EXPECT_NEAR(p.q, 1.0, 2e-3) << "the leg settles at the limit";
	EXPECT_EQ(out.velocity_ff_rad_s, 0.0) << "no feed-forward out of the range";
	// Continuous legs: no range.
	leg_control cont;
	ASSERT_EQ(leg_control_init(&cont, &f.cfg, &f.robot), 0);
	hal_motor_state m{1.99, 0, 0, 25, HAL_MOTOR_ENABLED, 0};
	t = leg_target{2.0, 0};
	unsigned fl = leg_control_step(&cont, 1, &t, &m, kDt, &out);
	EXPECT_FALSE(fl & LEG_CLAMP_ANGLE);
	EXPECT_NEAR(out.angle_rad, 2.0 + f.cfg.kp * 0.01, 1e-9);
}

TEST(Leg, TorqueLimitBoundsWhatTheSetpointAsksFor)
{
	Fixture f;
	leg_control l;
	ASSERT_EQ(leg_control_init(&l, &f.cfg, &f.robot), 0);
	Plant p(f.robot);
	p.stuck = true; // a blocked flipper: the error grows, the torque must not
	hal_motor_cmd out;
	unsigned seen = 0;
	double worst_tau = 0;
	for (int i = 0; i < 300; i++) {
		leg_target t{i * 0.01, 10};
		hal_motor_state m = p.state();
		seen |= leg_control_step(&l, 4, &t, &m, kDt, &out);
		p.step(out);
		double tau = f.robot.motor_kp_n_m_rad * (out.angle_rad - p.q) + f.robot.motor_kd_n_m_s_rad * (out.velocity_ff_rad_s - p.v);
		worst_tau = std::max(worst_tau, std::fabs(tau));
		EXPECT_EQ(out.torque_limit_n_m, f.cfg.torque_limit_n_m);
	}
	EXPECT_TRUE(seen & LEG_CLAMP_TORQUE);
	EXPECT_LE(worst_tau, f.cfg.torque_limit_n_m + 1e-9) << "N*m asked of a blocked leg";
	EXPECT_LT(out.angle_rad, 0.1) << "the setpoint is not wound up to the target (2.99 rad)";
}

TEST(Leg, CorrectionIsBoundedAndFlagged)
{
	Fixture f;
	leg_control l;
	ASSERT_EQ(leg_control_init(&l, &f.cfg, &f.robot), 0);
	hal_motor_state m{0.0, 0, 0, 25, HAL_MOTOR_ENABLED, 0};
	hal_motor_cmd out;
	leg_target t{0.005, 0}; // within one tick's rate
	unsigned fl = leg_control_step(&l, 2, &t, &m, kDt, &out);
	EXPECT_FALSE(fl & LEG_CLAMP_CORRECTION);
	EXPECT_NEAR(out.angle_rad, 0.005 * (1 + f.cfg.kp), 1e-12);
	m.velocity_rad_s = -100; // a wild measurement
	fl = leg_control_step(&l, 2, &t, &m, 1.0, &out);
	EXPECT_TRUE(fl & LEG_CLAMP_CORRECTION);
}

TEST(Leg, DisabledDriveAndBadInputsHoldTheSetpoint)
{
	Fixture f;
	leg_control l;
	ASSERT_EQ(leg_control_init(&l, &f.cfg, &f.robot), 0);
	hal_motor_cmd out;
	hal_motor_state m{0.7, 0, 0, 25, HAL_MOTOR_DISABLED, 0};
	leg_target t{3.0, 0.0};
	EXPECT_EQ(leg_control_step(&l, 3, &t, &m, kDt, &out), (unsigned)LEG_NOT_ENABLED);
	EXPECT_EQ(out.angle_rad, 0.7) << "a limp leg: setpoint follows it";
	EXPECT_EQ(out.velocity_ff_rad_s, 0.0);
	m.status = HAL_MOTOR_ENABLED;
	unsigned fl = leg_control_step(&l, 3, &t, &m, kDt, &out);
	EXPECT_TRUE(fl & LEG_CLAMP_RATE);
	EXPECT_TRUE(fl & LEG_CLAMP_TORQUE) << "2.3 rad of error would ask for far more than the limit";
	EXPECT_NEAR(out.angle_rad, 0.7 + f.cfg.velocity_limit_rad_s * kDt, 1e-12) << "bumpless enable";
	double held = out.angle_rad;
	leg_target bad{NAN, 0};
	EXPECT_EQ(leg_control_step(&l, 3, &bad, &m, kDt, &out), (unsigned)LEG_INVALID);
	EXPECT_EQ(out.angle_rad, held);
	EXPECT_EQ(out.velocity_ff_rad_s, 0.0);
}

} // namespace
