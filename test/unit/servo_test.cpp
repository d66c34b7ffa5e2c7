// SPDX-License-Identifier: Apache-2.0
//
// The visual servo (vision/servo.h): the signs of every axis against the executive's conventions
// (+ yaw = right, + depth rate = deeper, + surge = forward), limits, dead band, anti-windup, and
// the lost sequence (hold, search toward the side last seen, give up) with its times and lines.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "../../vision/servo.h"

using namespace db::vision;

namespace {

constexpr int kW = 720, kH = 480;

ServoMeasurement at(double x, double y, double size_frac)
{
	ServoMeasurement m;
	m.found = true;
	m.x_px = x;
	m.y_px = y;
	m.size_px = size_frac * kH;
	m.width = kW;
	m.height = kH;
	return m;
}

ServoMeasurement lost()
{
	ServoMeasurement m;
	m.width = kW;
	m.height = kH;
	return m;
}

// Feed the same measurement at 15 fps from t0 for seconds; the last output.
ServoOutput hold(Servo &s, const ServoMeasurement &m, double t0, double seconds)
{
	ServoOutput o;
	for (double t = t0; t < t0 + seconds - 1e-9; t += 1.0 / 15) {
		s.measure(m, t);
		o = s.step(t);
	}
	return o;
}

std::vector<std::string> reports(Servo &s)
{
	std::vector<std::string> v;
	for (std::string l; s.take_report(l);)
		v.push_back(l);
	return v;
}

const double kCx = (kW - 1) / 2.0, kCy = (kH - 1) / 2.0;

} // namespace

TEST(Servo, IdleUntilStartedAndAfterStop)
{
	Servo s;
	s.measure(at(700, 10, 0.01), 0);
	ServoOutput o = s.step(0);
	EXPECT_EQ(o.state, ServoState::Idle);
	EXPECT_EQ(o.surge, 0);
	EXPECT_EQ(o.yaw_rate, 0);
	s.start(0);
	hold(s, at(700, 240, 0.01), 0, 1);
	s.stop();
	o = s.step(2);
	EXPECT_EQ(o.state, ServoState::Idle);
	EXPECT_EQ(o.yaw_rate, 0);
}

TEST(Servo, TargetRightTurnsRightLeftTurnsLeft)
{
	for (double x : {kCx + 200, kCx - 200}) {
		Servo s;
		s.start(0);
		const ServoOutput o = hold(s, at(x, kCy, s.params().desired_size), 0, 1);
		EXPECT_EQ(o.state, ServoState::Tracking);
		if (x > kCx)
			EXPECT_GT(o.yaw_rate, 0.3) << "target right of centre: turn right (+)";
		else
			EXPECT_LT(o.yaw_rate, -0.3) << "target left of centre: turn left (-)";
		EXPECT_LE(std::fabs(o.yaw_rate), s.params().yaw.out_max + 1e-12);
	}
}

TEST(Servo, TargetAboveRisesBelowDives)
{
	Servo up, down;
	up.start(0);
	down.start(0);
	const double sz = up.params().desired_size;
	const ServoOutput a = hold(up, at(kCx, kCy - 150, sz), 0, 2);
	const ServoOutput b = hold(down, at(kCx, kCy + 150, sz), 0, 2);
	EXPECT_LT(a.depth_rate_m_s, -0.05) << "above the centre: shallower (depth rate < 0)";
	EXPECT_GT(b.depth_rate_m_s, 0.05) << "below: deeper";
	EXPECT_LE(std::fabs(a.depth_rate_m_s), up.params().depth.out_max + 1e-12);
}

TEST(Servo, SmallTargetGoesForwardLargeOneStops)
{
	ServoParams p;
	Servo far(p), near(p);
	far.start(0);
	near.start(0);
	const ServoOutput f = hold(far, at(kCx, kCy, p.desired_size / 2), 0, 2);
	const ServoOutput n = hold(near, at(kCx, kCy, p.desired_size * 2), 0, 2);
	EXPECT_GT(f.surge, 0.2) << "too small (far): forward";
	EXPECT_LE(f.surge, p.range.out_max + 1e-12);
	EXPECT_EQ(n.surge, 0) << "too big (near): no surge (min_surge 0)";
	p.min_surge = -0.3;
	Servo back(p);
	back.start(0);
	const ServoOutput b = hold(back, at(kCx, kCy, p.desired_size * 2), 0, 2);
	EXPECT_LT(b.surge, 0) << "with min_surge < 0 it backs off";
	EXPECT_GE(b.surge, -0.3 - 1e-12);
}

TEST(Servo, TurnsFirstWhenTheTargetIsFarToTheSide)
{
	ServoParams p;
	Servo centred(p), side(p);
	centred.start(0);
	side.start(0);
	const ServoOutput c = hold(centred, at(kCx, kCy, p.desired_size / 2), 0, 1);
	const ServoOutput s = hold(side, at(kW - 5, kCy, p.desired_size / 2), 0, 1);
	EXPECT_GT(c.surge, 0.2);
	EXPECT_EQ(s.surge, 0) << "|x offset| >= turn_cut: no surge";
	// Half-way to turn_cut: the linear cut halves the surge, the power 1.5 keeps 1 - 0.5^1.5.
	ServoParams lin = p;
	lin.turn_cut_power = 1;
	Servo a(lin), b(p);
	a.start(0);
	b.start(0);
	const double x = kCx + 0.5 * p.turn_cut * kW / 2; // x offset = turn_cut / 2 (offsets in half-widths)
	const ServoOutput ol = hold(a, at(x, kCy, p.desired_size / 2), 0, 1);
	const ServoOutput op = hold(b, at(x, kCy, p.desired_size / 2), 0, 1);
	EXPECT_GT(op.surge, ol.surge * 1.15) << "power 1.5 keeps more surge a little off-centre";
	EXPECT_GT(ol.surge, 0);
}

TEST(Servo, DeadBandAndNoSizeCruise)
{
	Servo s;
	s.start(0);
	const ServoOutput o = hold(s, at(kCx + 5, kCy + 5, s.params().desired_size), 0, 3);
	EXPECT_EQ(o.yaw_rate, 0) << "5 px is inside the dead band";
	EXPECT_EQ(o.depth_rate_m_s, 0);
	EXPECT_EQ(o.surge, 0);
	ServoMeasurement m = at(kCx, kCy, 0);
	m.size_px = 0; // a tracker without a size
	Servo c;
	c.start(0);
	EXPECT_DOUBLE_EQ(hold(c, m, 0, 1).surge, c.params().cruise_surge);
}

TEST(Servo, AntiWindupLetsTheOutputTurnAroundAtOnce)
{
	ServoParams p;
	p.yaw.kp = 1.2; // saturates at the edge of the image
	p.yaw.ki = 1.0;
	p.yaw.i_max = 0.3;
	Servo s(p);
	s.start(0);
	// 30 s saturated to the right: the integral must not grow past i_max.
	ServoOutput o = hold(s, at(kW - 1, kCy, p.desired_size), 0, 30);
	EXPECT_DOUBLE_EQ(o.yaw_rate, p.yaw.out_max);
	// The target is now as far to the left as it was past the dead band to the right: within a
	// second the yaw rate is to the left (an unbounded integral would hold it right for ~30 s).
	o = hold(s, at(kCx - 0.6 * kW / 2, kCy, p.desired_size), 30, 1);
	EXPECT_LT(o.yaw_rate, 0) << "integral wound up";
}

TEST(Servo, LostHoldsThenSearchesTowardWhereItWasThenGivesUp)
{
	ServoParams p; // hold 1 s, search 3.5 s, give up at 5 s
	Servo s(p);
	s.start(0);
	hold(s, at(kCx + 100, kCy, p.desired_size / 2), 0, 10); // last seen right of centre
	reports(s);
	struct Want {
		double t;
		ServoState state;
		double yaw_sign;
	};
	const Want want[] = {
		{10.05, ServoState::Holding, 0},  {10.9, ServoState::Holding, 0},   {11.1, ServoState::Searching, +1},
		{14.4, ServoState::Searching, +1}, {14.6, ServoState::Holding, 0},  {15.1, ServoState::GaveUp, 0},
		{30.0, ServoState::GaveUp, 0},
	};
	s.measure(lost(), 10.0);
	for (const Want &w : want) {
		const ServoOutput o = s.step(w.t);
		EXPECT_EQ(o.state, w.state) << "at " << w.t << " s: " << to_string(o.state);
		EXPECT_EQ(o.surge, 0) << w.t;
		EXPECT_EQ(o.depth_rate_m_s, 0) << w.t;
		if (w.yaw_sign > 0)
			EXPECT_DOUBLE_EQ(o.yaw_rate, p.search_yaw) << "searches right, where it was seen, at " << w.t;
		else
			EXPECT_EQ(o.yaw_rate, 0) << w.t;
	}
	const std::vector<std::string> r = reports(s);
	ASSERT_EQ(r.size(), 3u);
	EXPECT_EQ(r[0], "FOLLOW: diver lost, holding");
	EXPECT_EQ(r[1], "FOLLOW: searching right");
	EXPECT_EQ(r[2], "FOLLOW: search over, holding");
	for (const std::string &l : r)
		EXPECT_LE(l.size(), 50u);
}

TEST(Servo, OneMissedFrameIsNotToldAndFoundAgainResumes)
{
	Servo s;
	s.start(0);
	hold(s, at(kCx - 100, kCy, 0.05), 0, 2);
	s.measure(lost(), 2.0);
	EXPECT_EQ(s.step(2.0).state, ServoState::Holding);
	hold(s, at(kCx - 100, kCy, 0.05), 2.07, 1);
	EXPECT_TRUE(reports(s).empty()) << "one missed frame is not the operator's business";
	// A real loss, searching left (last seen left), then found again.
	s.measure(lost(), 3.1);
	EXPECT_LT(s.step(4.5).yaw_rate, 0);
	const ServoOutput o = hold(s, at(kCx - 100, kCy, 0.05), 4.6, 0.5);
	EXPECT_EQ(o.state, ServoState::Tracking);
	EXPECT_LT(o.yaw_rate, 0) << "tracking again toward the target";
	const std::vector<std::string> r = reports(s);
	ASSERT_EQ(r.size(), 3u);
	EXPECT_EQ(r[1], "FOLLOW: searching left");
	EXPECT_EQ(r[2], "FOLLOW: diver in view again");
}

TEST(Servo, NoMeasurementsForStaleSIsLost)
{
	Servo s;
	s.start(0);
	hold(s, at(kCx, kCy, 0.05), 0, 1);
	EXPECT_EQ(s.step(1.3).state, ServoState::Tracking);
	EXPECT_EQ(s.step(1.6).state, ServoState::Holding) << "no frame for more than stale_s (0.5 s)";
	EXPECT_EQ(s.step(2.3).state, ServoState::Searching) << "hold counted from the last sight";
}
