// SPDX-License-Identifier: Apache-2.0
//
// The gaits (firmware/gait.c) with the defaults of config/gait.ini: zeroing, the thrust mixer's
// signs against the physics convention (a flipper pointing at angle a pushes the body along
// (cos a, sin a) in body (x forward, z up): back = forward thrust, down = up thrust), hover's
// symmetry, the surface envelope, limits, the Buehler clock (tripods, stance vs swing, turning),
// failed legs, and continuity in angle and velocity for every pair of gaits and command steps.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <string>

#include "../../firmware/gait.h"
#include "../../firmware/gait_config.h"

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDt = 1e-3;

gait_config load()
{
	gait_settings s;
	char err[GAIT_CONFIG_ERR_LEN] = "";
	int rc = gait_config_load("config/gait.ini", &s, err);
	EXPECT_EQ(rc, 0) << "config/gait.ini: " << err;
	return s.gait;
}

int fb(unsigned leg)
{
	return leg == DB_LEG_FL || leg == DB_LEG_FR ? 1 : leg == DB_LEG_HL || leg == DB_LEG_HR ? -1 : 0;
}

// A gait that has finished zeroing from the rest pose and runs kind.
void ready(gait &g, const gait_config &c, gait_kind kind)
{
	ASSERT_EQ(gait_init(&g, &c, c.rest_angle_rad), 0);
	leg_target out[DB_LEGS];
	gait_cmd zero{};
	for (int i = 0; i < 100 && !gait_zeroed(&g); i++)
		gait_step(&g, &zero, kDt, out);
	ASSERT_TRUE(gait_zeroed(&g));
	ASSERT_EQ(gait_set(&g, kind), 0);
}

void run(gait &g, const gait_cmd &cmd, double s, leg_target out[DB_LEGS])
{
	for (int i = 0; i < (int)std::lround(s / kDt); i++)
		gait_step(&g, &cmd, kDt, out);
}

// Body effort of the water gait's steady state: sum over legs of A (cos off, sin off) and its
// moments (side: roll and yaw, fore-aft: pitch).
struct Effort {
	double fx = 0, fz = 0, roll = 0, pitch = 0, yaw = 0;
};
Effort effort(const gait &g)
{
	Effort e;
	for (unsigned i = 0; i < DB_LEGS; i++) {
		if (!g.leg[i].enabled)
			continue;
		double x = g.leg[i].amp_rad * std::cos(g.leg[i].off_rad);
		double z = g.leg[i].amp_rad * std::sin(g.leg[i].off_rad);
		e.fx += x;
		e.fz += z;
		e.roll += db_leg_side(i) * z;  // left up, right down: right side down (FRD +roll)
		e.pitch += fb(i) * z;          // front up, hind down: nose up
		e.yaw += db_leg_side(i) * x;   // left forward, right back: nose right (FRD +yaw)
	}
	return e;
}

TEST(Gait, ConfigLoadsWithTripods)
{
	gait_config c = load();
	for (unsigned l = 0; l < DB_LEGS; l++) {
		bool b = l == DB_LEG_ML || l == DB_LEG_FR || l == DB_LEG_HR;
		EXPECT_NEAR(c.swim.phase_rad[l], b ? kPi : 0, 1e-6) << db_leg_name(l);
		EXPECT_NEAR(c.walk_phase[l], b ? 0.5 : 0, 1e-12) << db_leg_name(l);
	}
	gait_config bad = c;
	bad.walk_smoothing = 0.6;
	EXPECT_NE(gait_config_check(&bad), nullptr) << "smoothing wider than the swing";
	gait g;
	EXPECT_EQ(gait_init(&g, &bad, c.rest_angle_rad), -EINVAL);
	double nan_start[DB_LEGS] = {0, 0, NAN, 0, 0, 0};
	EXPECT_EQ(gait_init(&g, &c, nan_start), -EINVAL);
	EXPECT_EQ(gait_init(&g, &c, c.rest_angle_rad), 0);
	EXPECT_EQ(gait_set(&g, (gait_kind)99), -EINVAL);
	EXPECT_EQ(gait_set_leg_enabled(&g, 6, false), -EINVAL);
}

TEST(Gait, ZeroingReachesRestSlowlyAndDefersOtherGaits)
{
	const gait_config c = load();
	const double start[DB_LEGS] = {2.0, -1.0, 3.0, 0.3, -2.5, 6.0};
	gait g;
	ASSERT_EQ(gait_init(&g, &c, start), 0);
	EXPECT_EQ(gait_current(&g), GAIT_ZERO);
	EXPECT_FALSE(gait_zeroed(&g));
	EXPECT_EQ(gait_set(&g, GAIT_SWIM), 0);
	EXPECT_EQ(gait_current(&g), GAIT_ZERO) << "swim waits for zeroing";
	leg_target out[DB_LEGS];
	double max_speed = 0;
	int ticks = 0;
	gait_cmd cmd{1, 0, 0, 0, 0};
	while (!gait_zeroed(&g) && ticks < 20000) {
		gait_step(&g, &cmd, kDt, out);
		for (unsigned l = 0; l < DB_LEGS; l++)
			max_speed = std::max(max_speed, std::fabs(out[l].velocity_rad_s));
		ticks++;
	}
	ASSERT_TRUE(gait_zeroed(&g)) << "after " << ticks << " ticks";
	EXPECT_LE(max_speed, c.zero_speed_rad_s + 1e-9);
	EXPECT_GT(max_speed, 0.99 * c.zero_speed_rad_s) << "the far legs move at the zeroing speed";
	// Leg HR started at 6.0: its nearest rest pose is 2 pi, not 0.  Slowest leg: |3.0 - 0| rad.
	EXPECT_GT(ticks * kDt, 3.0 / c.zero_speed_rad_s) << "no faster than the zeroing speed allows";
	EXPECT_LT(ticks * kDt, 3.0 / c.zero_speed_rad_s + c.zero_speed_rad_s / c.zero_accel_rad_s2 + 0.1);
	for (unsigned l = 0; l < DB_LEGS; l++) {
		double want = c.rest_angle_rad[l] + 2 * kPi * std::round((start[l] - c.rest_angle_rad[l]) / (2 * kPi));
		EXPECT_NEAR(out[l].angle_rad, want, c.zero_tolerance_rad) << db_leg_name(l);
	}
	EXPECT_EQ(gait_current(&g), GAIT_SWIM) << "the deferred gait starts when zeroing ends";
}

TEST(Gait, SwimMixerSigns)
{
	const gait_config c = load();
	struct Case {
		const char *name;
		gait_cmd cmd;
	} cases[] = {
		{"surge+", {0.6, 0, 0, 0, 0}}, {"surge-", {-0.6, 0, 0, 0, 0}}, {"heave+", {0, 0.6, 0, 0, 0}},
		{"heave-", {0, -0.6, 0, 0, 0}}, {"pitch+", {0, 0, 0.6, 0, 0}}, {"roll+", {0, 0, 0, 0.6, 0}},
		{"yaw+", {0, 0, 0, 0, 0.6}},
	};
	Effort rest;
	{
		gait g;
		ready(g, c, GAIT_SWIM);
		leg_target out[DB_LEGS];
		run(g, gait_cmd{}, 3, out);
		rest = effort(g);
		EXPECT_NEAR(rest.fx, 0, 1e-9) << "swim at zero command: front and hind biases cancel";
	}
	for (const Case &k : cases) {
		gait g;
		ready(g, c, GAIT_SWIM);
		leg_target out[DB_LEGS];
		run(g, k.cmd, 3, out);
		Effort e = effort(g);
		std::string n = k.name;
		const double eps = 1e-6;
		if (n == "surge+") {
			EXPECT_GT(e.fx, 0.5) << n;
		}
		if (n == "surge-") {
			EXPECT_LT(e.fx, -0.5) << n;
		}
		if (n == "heave+") {
			EXPECT_GT(e.fz, 0.5) << n << ": legs point down, push up";
		}
		if (n == "heave-") {
			EXPECT_LT(e.fz, -0.5) << n;
		}
		if (n == "pitch+") {
			EXPECT_GT(e.pitch, 0.2) << n << ": front pushes up, hind down";
			EXPECT_NEAR(e.fz, 0, eps) << n;
			EXPECT_NEAR(e.roll, 0, eps) << n;
		}
		if (n == "roll+") {
			EXPECT_GT(e.roll, 0.2) << n << ": left pushes up, right down";
			EXPECT_NEAR(e.fz, 0, eps) << n;
			EXPECT_NEAR(e.pitch, 0, eps) << n;
		}
		if (n == "yaw+") {
			EXPECT_GT(e.yaw, 0.2) << n << ": left pushes forward harder";
			EXPECT_NEAR(e.fx, 0, eps) << n;
		}
		if (n.rfind("surge", 0) == 0 || n == "yaw+") {
			for (unsigned l = 0; l < DB_LEGS; l++)
				EXPECT_NEAR(std::sin(g.leg[l].off_rad) * g.leg[l].amp_rad, 0, eps) << n << " " << db_leg_name(l);
		}
	}
}

TEST(Gait, AmplitudeNeverExceedsItsMaximum)
{
	const gait_config c = load();
	for (gait_kind k : {GAIT_SWIM, GAIT_HOVER, GAIT_SURFACE}) {
		gait g;
		ready(g, c, k);
		const double amax = k == GAIT_SWIM ? c.swim.amplitude_max_rad : k == GAIT_HOVER ? c.hover.amplitude_max_rad
												  : c.surface.amplitude_max_rad;
		std::mt19937 rng(7);
		std::uniform_real_distribution<double> u(-3, 3);
		leg_target out[DB_LEGS];
		double seen = 0;
		for (int i = 0; i < 10000; i++) {
			gait_cmd cmd{u(rng), u(rng), u(rng), u(rng), u(rng)};
			for (int j = 0; j < 5; j++, i++)
				gait_step(&g, &cmd, kDt, out);
			for (unsigned l = 0; l < DB_LEGS; l++) {
				ASSERT_LE(g.leg[l].amp_rad, amax + 1e-9) << gait_name(k) << " " << db_leg_name(l);
				ASSERT_GE(g.leg[l].amp_rad, 0.0) << gait_name(k) << " " << db_leg_name(l);
				seen = std::max(seen, g.leg[l].amp_rad);
			}
		}
		EXPECT_GT(seen, 0.5 * amax) << gait_name(k);
	}
}

TEST(Gait, HoverCancelsSurgeAndTurnsInPlace)
{
	const gait_config c = load();
	gait g;
	ready(g, c, GAIT_HOVER);
	leg_target out[DB_LEGS];
	run(g, gait_cmd{}, 3, out);
	Effort e = effort(g);
	EXPECT_NEAR(e.fx, 0, 1e-9) << "front legs push back as much as hind legs push forward";
	EXPECT_NEAR(e.fz, 0, 1e-9);
	EXPECT_GT(g.leg[DB_LEG_HL].amp_rad, 0.1) << "hovering still oscillates";
	// Mean surge drive over whole periods from the actual angles: sum of (angle - rest) is not the
	// thrust; use each leg's angle-weighted thrust direction cos(angle) over one period.
	double mean = 0;
	const int period = (int)std::lround(1 / (c.hover.frequency_hz * kDt));
	for (int i = 0; i < period; i++) {
		gait_step(&g, nullptr, kDt, out);
		for (unsigned l = 0; l < DB_LEGS; l++)
			mean += g.leg[l].amp_rad * std::cos(out[l].angle_rad);
	}
	EXPECT_NEAR(mean / period, 0, 1e-6) << "symmetric: no net surge";
	run(g, gait_cmd{0, 0.5, 0, 0, 0.5}, 3, out);
	e = effort(g);
	EXPECT_NEAR(e.fx, 0, 1e-9) << "yaw in hover: no net surge";
	EXPECT_GT(e.yaw, 0.1);
	EXPECT_GT(e.fz, 0.5);
	// Surge is scaled down in hover.
	gait s;
	ready(s, c, GAIT_SWIM);
	run(s, gait_cmd{0.5, 0, 0, 0, 0}, 3, out);
	run(g, gait_cmd{0.5, 0, 0, 0, 0}, 3, out);
	EXPECT_GT(effort(g).fx, 0);
	EXPECT_LT(effort(g).fx, 0.5 * effort(s).fx);
}

TEST(Gait, SurfaceKeepsFlippersBelowAndPushesForward)
{
	const gait_config c = load();
	gait g;
	ready(g, c, GAIT_SURFACE);
	leg_target out[DB_LEGS];
	for (double surge : {1.0, -1.0, 0.3}) {
		gait_cmd cmd{surge, 1, 1, 1, 0.4}; // heave, pitch, roll ignored at the surface
		run(g, cmd, 3, out);
		ASSERT_TRUE(gait_transition_done(&g)) << "surge " << surge;
		double lo = 1e9, hi = -1e9;
		for (int i = 0; i < 1000; i++) {
			gait_step(&g, &cmd, kDt, out);
			for (unsigned l = 0; l < DB_LEGS; l++) {
				double a = std::remainder(out[l].angle_rad, 2 * kPi);
				lo = std::min(lo, a);
				hi = std::max(hi, a);
			}
		}
		EXPECT_GE(lo, c.surface.margin_rad - 1e-6) << "surge " << surge;
		EXPECT_LE(hi, kPi - c.surface.margin_rad + 1e-6) << "surge " << surge;
		Effort e = effort(g);
		EXPECT_GT(e.fx * surge, 0.1) << "surge " << surge;
		EXPECT_GT(e.yaw, 0.0) << "surge " << surge;
	}
}

// ---- walk -------------------------------------------------------------------------------------

TEST(Gait, WalkTripodsAlternateStanceSlowSwingFast)
{
	const gait_config c = load();
	gait g;
	ready(g, c, GAIT_WALK);
	leg_target out[DB_LEGS], prev[DB_LEGS];
	gait_cmd fwd{1, 0, 0, 0, 0};
	run(g, fwd, 4, out);
	ASSERT_TRUE(gait_transition_done(&g));
	EXPECT_NEAR(g.clock_rate_hz, 1 / c.walk_period_s, 1e-12);
	std::copy(out, out + DB_LEGS, prev);
	const double start_fl = out[DB_LEG_FL].angle_rad;
	const int cycle = (int)std::lround(c.walk_period_s / kDt);
	const double stance_speed = c.walk_sweep_rad / (c.walk_duty * c.walk_period_s);
	const double swing_speed = (2 * kPi - c.walk_sweep_rad) / ((1 - c.walk_duty) * c.walk_period_s);
	const double w = c.walk_smoothing / 2;
	int both_tripods_down = 0, one_down = 0, pure_stance = 0, pure_swing = 0;
	for (int i = 0; i < 2 * cycle; i++) {
		gait_step(&g, &fwd, kDt, out);
		// Tripod members move together; the two tripods are half a cycle apart.
		ASSERT_NEAR(out[DB_LEG_HL].velocity_rad_s, out[DB_LEG_FL].velocity_rad_s, 1e-9) << i;
		ASSERT_NEAR(out[DB_LEG_MR].velocity_rad_s, out[DB_LEG_FL].velocity_rad_s, 1e-9) << i;
		ASSERT_NEAR(out[DB_LEG_FR].velocity_rad_s, out[DB_LEG_ML].velocity_rad_s, 1e-9) << i;
		ASSERT_NEAR(out[DB_LEG_HR].velocity_rad_s, out[DB_LEG_ML].velocity_rad_s, 1e-9) << i;
		bool down[DB_LEGS];
		for (unsigned l = 0; l < DB_LEGS; l++) {
			ASSERT_LT(out[l].velocity_rad_s, 0) << "legs turn one way only (foot backward on the ground)";
			double q = std::fmod(g.clock + c.walk_phase[l], 1.0);
			down[l] = q < c.walk_duty;
			double from_down = std::remainder(out[l].angle_rad - kPi / 2, 2 * kPi);
			if (q > w && q < c.walk_duty - w) { // stance, away from the speed ramps
				pure_stance++;
				ASSERT_NEAR(-out[l].velocity_rad_s, stance_speed, 1e-9) << db_leg_name(l) << " q " << q;
				ASSERT_LE(std::fabs(from_down), c.walk_sweep_rad / 2) << db_leg_name(l) << " q " << q;
			} else if (q > c.walk_duty + w && q < 1 - w) {
				pure_swing++;
				ASSERT_NEAR(-out[l].velocity_rad_s, swing_speed, 1e-9) << db_leg_name(l) << " q " << q;
				ASSERT_GT(std::fabs(from_down), c.walk_sweep_rad / 2) << db_leg_name(l) << " q " << q;
			}
		}
		both_tripods_down += down[DB_LEG_FL] && down[DB_LEG_ML];
		one_down += down[DB_LEG_FL] != down[DB_LEG_ML];
		ASSERT_TRUE(down[DB_LEG_FL] || down[DB_LEG_ML]) << "step " << i << ": one tripod is always down";
	}
	EXPECT_GT(swing_speed, 5 * stance_speed) << "stance slow, swing fast";
	EXPECT_GT(pure_stance, 1000);
	EXPECT_GT(pure_swing, 1000);
	EXPECT_GT(one_down, 0);
	EXPECT_GT(both_tripods_down, 0) << "duty > 0.5: both tripods share the ground at the switch";
	EXPECT_NEAR(out[DB_LEG_FL].angle_rad - start_fl, -4 * kPi, 1e-6) << "two cycles = two full turns";
}

TEST(Gait, WalkTurnsBySideSweepAndWalksBackward)
{
	const gait_config c = load();
	gait g;
	ready(g, c, GAIT_WALK);
	leg_target out[DB_LEGS];
	run(g, gait_cmd{1, 0, 0, 0, 0.8}, 4, out);
	EXPECT_NEAR(g.sweep_rad[0], c.walk_sweep_rad * (1 + 0.8 * c.walk_turn_gain), 1e-9) << "left strides longer";
	EXPECT_NEAR(g.sweep_rad[1], c.walk_sweep_rad * (1 - 0.8 * c.walk_turn_gain), 1e-9);
	// The left stance is faster (longer sweep in the same stance time): the robot turns right.
	double left = 0, right = 0;
	gait_cmd turn{1, 0, 0, 0, 0.8};
	for (int i = 0; i < 2000; i++) {
		gait_step(&g, &turn, kDt, out);
		if (std::fabs(std::remainder(out[DB_LEG_FL].angle_rad - kPi / 2, 2 * kPi)) < 0.1)
			left = std::max(left, -out[DB_LEG_FL].velocity_rad_s);
		if (std::fabs(std::remainder(out[DB_LEG_FR].angle_rad - kPi / 2, 2 * kPi)) < 0.1)
			right = std::max(right, -out[DB_LEG_FR].velocity_rad_s);
	}
	EXPECT_NEAR(left / right, g.sweep_rad[0] / g.sweep_rad[1], 0.02) << "stance speeds follow the sweeps";
	run(g, gait_cmd{}, 2, out);
	EXPECT_NEAR(g.clock_rate_hz, 0, 1e-12) << "surge 0: the clock stops";
	EXPECT_NEAR(g.sweep_rad[0], c.walk_sweep_rad, 1e-6);
	run(g, gait_cmd{-1, 0, 0, 0, 0}, 3, out);
	EXPECT_NEAR(g.clock_rate_hz, -1 / c.walk_period_s, 1e-12);
	for (unsigned l = 0; l < DB_LEGS; l++)
		EXPECT_GT(out[l].velocity_rad_s, 0) << db_leg_name(l) << ": backward walk turns the other way";
}

// ---- failed legs ------------------------------------------------------------------------------

TEST(Gait, DisabledLegStopsAndOthersCompensate)
{
	const gait_config c = load();
	const gait_cmd cmd{0.3, 0.2, 0.1, 0.1, 0.1}; // small enough that nobody saturates
	gait all;
	ready(all, c, GAIT_SWIM);
	leg_target out[DB_LEGS];
	run(all, cmd, 3, out);
	const Effort want = effort(all);
	for (unsigned dead = 0; dead < DB_LEGS; dead++) {
		gait g;
		ready(g, c, GAIT_SWIM);
		run(g, cmd, 1.5, out);
		ASSERT_EQ(gait_set_leg_enabled(&g, dead, false), 0);
		run(g, cmd, 3, out);
		const double parked = out[dead].angle_rad;
		double moved = 0;
		for (int i = 0; i < 1000; i++) {
			gait_step(&g, &cmd, kDt, out);
			moved = std::max(moved, std::fabs(out[dead].angle_rad - parked));
			ASSERT_EQ(out[dead].velocity_rad_s, 0.0) << db_leg_name(dead);
		}
		EXPECT_EQ(moved, 0.0) << db_leg_name(dead) << " is parked";
		Effort e = effort(g);
		EXPECT_NEAR(e.fx, want.fx, 1e-6) << "without " << db_leg_name(dead);
		EXPECT_NEAR(e.yaw, want.yaw, 1e-6) << "without " << db_leg_name(dead);
		EXPECT_NEAR(e.fz, want.fz, 1e-6) << "without " << db_leg_name(dead);
		EXPECT_NEAR(e.roll, want.roll, 1e-6) << "without " << db_leg_name(dead);
		EXPECT_NEAR(e.pitch, want.pitch, 1e-6) << "without " << db_leg_name(dead);
	}
	// Walk: a side that lost a leg lengthens its stride.
	gait w;
	ready(w, c, GAIT_WALK);
	ASSERT_EQ(gait_set_leg_enabled(&w, DB_LEG_ML, false), 0);
	run(w, gait_cmd{1, 0, 0, 0, 0}, 3, out);
	EXPECT_NEAR(w.sweep_rad[0], std::min(c.walk_sweep_max_rad, 1.5 * c.walk_sweep_rad), 1e-6);
	EXPECT_NEAR(w.sweep_rad[1], c.walk_sweep_rad, 1e-6);
}

// ---- continuity -------------------------------------------------------------------------------
//
// Bounds from the rate limits (dt = one tick), written out from the gait's equations:
// water: angle = A cos(phi) + off, |phi'| <= w = 2 pi f_max + phase_rate, |A'| <= amp_rate,
//   |off'| <= off_rate, so |angle'| <= V_water = A_max w + amp_rate + off_rate; and
//   |angle''| <= A_max w^2 + 2 amp_rate w + A_max (2 pi f_rate + phase_gain phase_rate) + amp_accel
//   + off_accel (+ brake_accel while a captured state brakes).
// walk: angle = base + td(S) - L(q, S) + c, |L_q| <= Lq = max(S_max / duty, 2 pi / (1 - duty)),
//   |q'| <= 1 / period, |1/2 - L_S| <= Ls = 1/2 + (1/duty + 1/(1-duty)) w / 4, |c'| <= capture_rate:
//   V_walk = Lq / period + Ls sweep_rate + capture_rate; the ramps give |L_qq| <= Lq pi / (2 w) and
//   |L_qS| <= 1.5 (1/duty + 1/(1-duty)), so |angle''| <= L_qq / period^2 + Lq clock_accel
//   + 2 L_qS sweep_rate / period + Ls max(sweep_accel, brake) + max(capture_accel, brake).
// A capture hands the velocity of one gait to the other, which brakes it: the speed bound of a
// transition is the sum of the two (V_water + V_walk + zero speed), the acceleration bound the sum of
// all terms (plus the zero and hold accelerations).
struct Bounds {
	double v, a, v_water, a_water;
};
Bounds bounds(const gait_config &c)
{
	Bounds b;
	double f = std::max({c.swim.frequency_hz, c.hover.frequency_hz, c.surface.frequency_hz});
	double amax = std::max({c.swim.amplitude_max_rad, c.hover.amplitude_max_rad, c.surface.amplitude_max_rad});
	double w = 2 * kPi * f + c.phase_rate_rad_s;
	b.v_water = amax * w + c.amplitude_rate_rad_s + c.offset_rate_rad_s;
	b.a_water = amax * w * w + 2 * c.amplitude_rate_rad_s * w +
		    amax * (2 * kPi * c.frequency_rate_hz_s + c.phase_gain_1_s * c.phase_rate_rad_s) +
		    c.amplitude_accel_rad_s2 + c.offset_accel_rad_s2;
	double d = c.walk_duty, ww = c.walk_smoothing;
	double lq = std::max(c.walk_sweep_max_rad / d, 2 * kPi / (1 - d));
	double ls = 0.5 + (1 / d + 1 / (1 - d)) * ww / 4;
	double v_walk = lq / c.walk_period_s + ls * c.walk_sweep_rate_rad_s + c.capture_rate_rad_s;
	double lqq = lq * kPi / (2 * ww), lqs = 1.5 * (1 / d + 1 / (1 - d));
	double a_walk = lqq / (c.walk_period_s * c.walk_period_s) + lq * c.walk_clock_accel_hz_s +
			2 * lqs * c.walk_sweep_rate_rad_s / c.walk_period_s +
			ls * std::max(c.walk_sweep_accel_rad_s2, c.brake_accel_rad_s2) +
			std::max(c.capture_accel_rad_s2, c.brake_accel_rad_s2);
	b.v = b.v_water + v_walk + c.zero_speed_rad_s;
	b.a = b.a_water + a_walk + c.brake_accel_rad_s2 + c.zero_accel_rad_s2 + c.hold_accel_rad_s2;
	return b;
}

struct Watch {
	double vb, ab; // per-second bounds
	Watch(double v, double a) : vb(v), ab(a) {}
	leg_target prev[DB_LEGS] = {};
	bool have = false;
	double max_d = 0, max_dv = 0, max_fd_err = 0;
	bool ok = true;
	void check(const leg_target out[DB_LEGS], const std::string &what)
	{
		for (unsigned l = 0; l < DB_LEGS && have; l++) {
			double d = out[l].angle_rad - prev[l].angle_rad;
			double dv = out[l].velocity_rad_s - prev[l].velocity_rad_s;
			double fd = d / kDt;
			max_d = std::max(max_d, std::fabs(d));
			max_dv = std::max(max_dv, std::fabs(dv));
			max_fd_err = std::max(max_fd_err, std::fabs(fd - out[l].velocity_rad_s));
			if (std::fabs(d) > vb * kDt || std::fabs(dv) > ab * kDt ||
			    std::fabs(fd - out[l].velocity_rad_s) > ab * kDt) {
				ADD_FAILURE() << what << " leg " << db_leg_name(l) << ": angle step " << d << " (bound "
					      << vb * kDt << "), velocity step " << dv << " (bound " << ab * kDt
					      << "), velocity " << out[l].velocity_rad_s << " vs finite difference " << fd;
				ok = false;
			}
		}
		std::copy(out, out + DB_LEGS, prev);
		have = true;
	}
};

gait_cmd command_for(gait_kind k)
{
	return k == GAIT_WALK ? gait_cmd{1, 0, 0, 0, 0.5} : gait_cmd{0.8, 0.3, -0.2, 0.2, 0.4};
}

// Turning in place: with no surge the sides run in opposite senses (yaw > 0, nose right: the left
// legs forward, angle decreasing; the right legs back), each tripod's legs still in stance
// together, continuously in and out of the spin and when the turn reverses.
TEST(Gait, WalkTurnsInPlaceWithTripodsInStep)
{
	const gait_config c = load();
	const Bounds b = bounds(c);
	gait g;
	ready(g, c, GAIT_WALK);
	Watch w(b.v, b.a);
	leg_target out[DB_LEGS];
	auto stance = [&](double a) { // the leg points down within the stance sweep (+ the ramps)
		double r = std::remainder(a - (kPi / 2 + c.walk_offset_rad), 2 * kPi);
		return std::fabs(r) < c.walk_sweep_max_rad / 2 + 0.05;
	};
	gait_cmd walk{0.6, 0, 0, 0, 0}, spin{0, 0, 0, 0, 0.8}, spin_left{0, 0, 0, 0, -0.8};
	for (int i = 0; i < 3000; i++) {
		gait_step(&g, &walk, kDt, out);
		w.check(out, "walk");
	}
	double start[DB_LEGS];
	for (int i = 0; i < 2500; i++) { // stop the clock, turn the right side round, spin up
		gait_step(&g, &spin, kDt, out);
		w.check(out, "into the spin");
	}
	EXPECT_TRUE(g.spinning);
	EXPECT_EQ(g.side_dir[0], 1);
	EXPECT_EQ(g.side_dir[1], -1);
	for (unsigned l = 0; l < DB_LEGS; l++)
		start[l] = out[l].angle_rad;
	int apart = 0, n = 0;
	for (int i = 0; i < 4000; i++) {
		gait_step(&g, &spin, kDt, out);
		w.check(out, "spinning");
		// Tripod A (FL HL MR) and B (ML FR HR) each: a left and a right leg in step.
		apart += stance(out[DB_LEG_FL].angle_rad) != stance(out[DB_LEG_MR].angle_rad);
		apart += stance(out[DB_LEG_ML].angle_rad) != stance(out[DB_LEG_FR].angle_rad);
		n += 2;
	}
	for (unsigned l = 0; l < DB_LEGS; l++) {
		double turned = out[l].angle_rad - start[l];
		if (db_leg_side(l) > 0)
			EXPECT_LT(turned, -2 * kPi) << db_leg_name(l) << ": left legs turn forward (0.6 Hz for 4 s)";
		else
			EXPECT_GT(turned, 2 * kPi) << db_leg_name(l) << ": right legs turn backward";
	}
	EXPECT_LT(apart, n / 10) << "tripod partners across the body touch down and lift off together";
	for (int i = 0; i < 5000; i++) { // reverse the turn
		gait_step(&g, &spin_left, kDt, out);
		w.check(out, "reversing the spin");
	}
	EXPECT_EQ(g.side_dir[0], -1);
	EXPECT_EQ(g.side_dir[1], 1);
	for (int i = 0; i < 5000; i++) { // and walk on
		gait_step(&g, &walk, kDt, out);
		w.check(out, "out of the spin");
	}
	EXPECT_FALSE(g.spinning);
	EXPECT_EQ(g.side_dir[0], 1);
	EXPECT_EQ(g.side_dir[1], 1);
	EXPECT_TRUE(w.ok);
}

TEST(Gait, ContinuousAcrossEveryPairOfGaits)
{
	const gait_config c = load();
	const Bounds b = bounds(c);
	const gait_kind kinds[] = {GAIT_REST, GAIT_ZERO, GAIT_SWIM, GAIT_HOVER, GAIT_SURFACE, GAIT_WALK};
	double worst_d = 0, worst_dv = 0;
	for (gait_kind from : kinds) {
		for (gait_kind to : kinds) {
			if (from == to)
				continue;
			for (double switch_back_s : {-1.0, 0.05}) {
				gait g;
				ready(g, c, from);
				Watch w(b.v, b.a);
				leg_target out[DB_LEGS];
				std::string what = std::string(gait_name(from)) + " -> " + gait_name(to) +
						   (switch_back_s > 0 ? " -> back" : "");
				for (int i = 0; i < 6000 && w.ok; i++) {
					if (i == 1500)
						gait_set(&g, to);
					if (switch_back_s > 0 && i == 1500 + (int)(switch_back_s / kDt))
						gait_set(&g, from);
					gait_cmd cmd = command_for(gait_current(&g));
					gait_step(&g, &cmd, kDt, out);
					w.check(out, what + " tick " + std::to_string(i));
				}
				ASSERT_TRUE(w.ok) << what;
				worst_d = std::max(worst_d, w.max_d / (b.v * kDt));
				worst_dv = std::max(worst_dv, w.max_dv / (b.a * kDt));
			}
		}
	}
	RecordProperty("worst_angle_step_fraction_of_bound", std::to_string(worst_d));
	RecordProperty("worst_velocity_step_fraction_of_bound", std::to_string(worst_dv));
	EXPECT_GT(worst_d, 0.2) << "the angle bound is not vacuous";
}

TEST(Gait, ContinuousThroughCommandStepsInEveryGait)
{
	const gait_config c = load();
	const Bounds b = bounds(c);
	for (gait_kind k : {GAIT_REST, GAIT_SWIM, GAIT_HOVER, GAIT_SURFACE, GAIT_WALK}) {
		// Every command axis stepped -1 -> +1 -> -1, one at a time, then random steps.
		gait g;
		ready(g, c, k);
		Watch w(b.v, b.a);
		leg_target out[DB_LEGS];
		for (int axis = 0; axis < 5; axis++) {
			for (int i = 0; i < 3000 && w.ok; i++) {
				gait_cmd cmd{};
				double v = (i / 700) % 2 ? 1.0 : -1.0;
				double *f[] = {&cmd.surge, &cmd.heave, &cmd.pitch, &cmd.roll, &cmd.yaw};
				*f[axis] = v;
				gait_step(&g, &cmd, kDt, out);
				w.check(out, std::string(gait_name(k)) + " axis " + std::to_string(axis));
			}
		}
		std::mt19937 rng(11);
		std::uniform_real_distribution<double> u(-1.5, 1.5);
		std::uniform_int_distribution<int> hold(1, 300);
		gait_cmd cmd{};
		int left = 0;
		for (int i = 0; i < 20000 && w.ok; i++) {
			if (left-- <= 0) {
				cmd = gait_cmd{u(rng), u(rng), u(rng), u(rng), u(rng)};
				left = hold(rng);
			}
			if (i == 5000)
				gait_set_leg_enabled(&g, DB_LEG_MR, false);
			if (i == 9000)
				gait_set_leg_enabled(&g, DB_LEG_MR, true);
			gait_step(&g, &cmd, kDt, out);
			w.check(out, std::string(gait_name(k)) + " random");
		}
		ASSERT_TRUE(w.ok) << gait_name(k);
	}
}

// Each leg keeps its last aim (amplitude and offset targets from its thrust vector) and
// recomputes it only when the vector changes: the outputs are bit-identical to a gait that
// recomputes it every tick, through held commands, steps, sign changes of zero, a disabled leg
// and gait changes.
TEST(Gait, AimCacheChangesNothing)
{
	const gait_config c = load();
	gait cached, fresh;
	ready(cached, c, GAIT_SWIM);
	ready(fresh, c, GAIT_SWIM);
	std::mt19937 rng(5);
	std::uniform_real_distribution<double> u(-1.2, 1.2);
	std::uniform_int_distribution<int> hold(1, 40);
	gait_cmd cmd{};
	int left = 0, recomputed = 0;
	leg_target a[DB_LEGS], b[DB_LEGS];
	const gait_kind kinds[] = {GAIT_SWIM, GAIT_HOVER, GAIT_SURFACE, GAIT_SWIM};
	for (int i = 0; i < 12000; i++) {
		if (left-- <= 0) {
			cmd = gait_cmd{u(rng), u(rng), u(rng), u(rng), u(rng)};
			if (i % 7 == 0)
				cmd = gait_cmd{0.0, -0.0, 0.0, -0.0, 0.0}; // no direction: keep the offset
			left = hold(rng);
		}
		if (i % 3000 == 0) {
			ASSERT_EQ(gait_set(&cached, kinds[i / 3000]), 0);
			ASSERT_EQ(gait_set(&fresh, kinds[i / 3000]), 0);
		}
		if (i == 4500 || i == 7500) {
			gait_set_leg_enabled(&cached, DB_LEG_ML, i == 7500);
			gait_set_leg_enabled(&fresh, DB_LEG_ML, i == 7500);
		}
		for (auto &l : fresh.leg)
			l.aim.kind = GAIT_REST; // forget: aim again this tick
		double before = cached.leg[DB_LEG_FL].aim.x;
		gait_step(&cached, &cmd, kDt, a);
		gait_step(&fresh, &cmd, kDt, b);
		recomputed += cached.leg[DB_LEG_FL].aim.x != before;
		for (unsigned l = 0; l < DB_LEGS; l++) {
			ASSERT_EQ(std::memcmp(&a[l], &b[l], sizeof a[l]), 0)
				<< "tick " << i << " leg " << db_leg_name(l) << ": " << a[l].angle_rad << " vs "
				<< b[l].angle_rad;
		}
	}
	EXPECT_LT(recomputed, 12000 / 5) << "held commands reuse the aim";
	EXPECT_GT(recomputed, 100) << "changed commands re-aim";
}

TEST(Gait, SteadySwimUsesTheWaterBoundTightly)
{
	// The water-only bound is close to what a full swim does, so the bounds above are not slack by
	// orders of magnitude.
	const gait_config c = load();
	const Bounds b = bounds(c);
	gait g;
	ready(g, c, GAIT_SWIM);
	Watch w(b.v_water, b.a_water);
	leg_target out[DB_LEGS];
	gait_cmd fwd{1, 0, 0, 0, 0};
	for (int i = 0; i < 4000; i++) {
		gait_step(&g, &fwd, kDt, out);
		if (i > 1000)
			w.check(out, "steady swim");
	}
	EXPECT_TRUE(w.ok);
	EXPECT_GT(w.max_d, 0.5 * b.v_water * kDt);
	EXPECT_GT(w.max_dv, 0.2 * b.a_water * kDt);
}

TEST(Gait, ZeroOrBadDtRepeatsTheLastSetpoint)
{
	const gait_config c = load();
	gait g;
	ready(g, c, GAIT_SWIM);
	leg_target a[DB_LEGS], b[DB_LEGS];
	gait_cmd cmd{0.7, 0.3, 0, 0, 0};
	run(g, cmd, 1, a);
	gait_step(&g, &cmd, 0, b);
	for (unsigned l = 0; l < DB_LEGS; l++)
		EXPECT_EQ(a[l].angle_rad, b[l].angle_rad);
	gait_step(&g, &cmd, NAN, b);
	for (unsigned l = 0; l < DB_LEGS; l++)
		EXPECT_EQ(a[l].angle_rad, b[l].angle_rad);
	gait_cmd junk{NAN, INFINITY, -INFINITY, NAN, NAN};
	gait_step(&g, &junk, kDt, b);
	for (unsigned l = 0; l < DB_LEGS; l++)
		EXPECT_TRUE(std::isfinite(b[l].angle_rad) && std::isfinite(b[l].velocity_rad_s));
}

TEST(Gait, RestReturnsToThePoseAndReportsDone)
{
	const gait_config c = load();
	gait g;
	ready(g, c, GAIT_WALK);
	leg_target out[DB_LEGS];
	run(g, gait_cmd{1, 0, 0, 0, 0}, 2.3, out);
	gait_set(&g, GAIT_REST);
	EXPECT_FALSE(gait_transition_done(&g));
	run(g, gait_cmd{1, 1, 1, 1, 1}, 5, out);
	EXPECT_TRUE(gait_transition_done(&g));
	for (unsigned l = 0; l < DB_LEGS; l++) {
		EXPECT_NEAR(std::remainder(out[l].angle_rad - c.rest_angle_rad[l], 2 * kPi), 0, 1e-3) << db_leg_name(l);
		EXPECT_NEAR(out[l].velocity_rad_s, 0, 1e-3) << db_leg_name(l);
	}
}

} // namespace
