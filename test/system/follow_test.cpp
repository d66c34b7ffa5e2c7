// SPDX-License-Identifier: Apache-2.0
//
// The closed-loop follow in the simulator (config/scenarios/pool-follow.ini, docs/servo.md): the
// diver shows TUNETRACKER FOLLOW 9 EXECUTE, turns round and swims off down the pool changing
// direction and depth; the robot learns a fin, tracks both fins as one target and follows for 27 s.  Judged from the run's
// outputs: camera_truth.txt (the diver's box in every frame) for how much of the follow the diver
// stayed in the middle of the view, truth.csv for how far the robot went after the diver.
//
// "In the middle": the centre of the diver's box within the central 40 % of the image on both
// axes (|x - cx| <= 0.2 width and |y - cy| <= 0.2 height).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "test_proc.h"

namespace {

using dbtest::bin;
using dbtest::TempDir;

struct DiverFrame {
	double t_s;
	bool visible;
	double cx, cy;       // the box centre, px
	double world[3];     // the chest
};

std::vector<DiverFrame> diver_frames(const std::string &text)
{
	std::vector<DiverFrame> v;
	std::istringstream in(text);
	for (std::string l; std::getline(in, l);) {
		if (l.empty() || l[0] == '#')
			continue;
		DiverFrame f{};
		unsigned long long t_us = 0;
		int vis = 0;
		double x, y, w, h;
		const size_t at = l.find(" t_us=");
		const size_t d = l.find(" diver=");
		if (at == std::string::npos || d == std::string::npos ||
		    std::sscanf(l.c_str() + at, " t_us=%llu", &t_us) != 1 ||
		    std::sscanf(l.c_str() + d, " diver=%d,%lf,%lf,%lf,%lf,%lf,%lf,%lf", &vis, &x, &y, &w, &h, &f.world[0],
				&f.world[1], &f.world[2]) != 8)
			continue;
		f.t_s = t_us * 1e-6;
		f.visible = vis == 1;
		f.cx = x + w / 2;
		f.cy = y + h / 2;
		v.push_back(f);
	}
	return v;
}

// Rows of truth.csv: t, x, y, z.
std::vector<std::array<double, 4>> robot_track(const std::string &csv)
{
	std::vector<std::array<double, 4>> v;
	std::istringstream in(csv);
	std::string line;
	std::getline(in, line); // t_s,x_m,y_m,z_m,...
	while (std::getline(in, line)) {
		std::array<double, 4> r{};
		if (std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf", &r[0], &r[1], &r[2], &r[3]) == 4)
			v.push_back(r);
	}
	return v;
}

// The time stamped on the vision stack's line containing what, or NaN.
double stamp_of(const std::string &out, const std::string &what)
{
	const size_t k = out.find(what);
	if (k == std::string::npos)
		return NAN;
	const size_t start = out.rfind("[vision]", k);
	double t = NAN;
	if (start != std::string::npos)
		std::sscanf(out.c_str() + start, "[vision] %lf", &t);
	return t;
}

std::array<double, 4> robot_at(const std::vector<std::array<double, 4>> &track, double t)
{
	for (const auto &r : track)
		if (r[0] >= t)
			return r;
	return track.back();
}

} // namespace

TEST(Follow, TheRobotLearnsTheFinsAndFollowsTheDiverInView)
{
	TempDir dir;
	dbtest::Result r = dbtest::run({bin("divebuddy-sim"), "--launch", "--scenario", "config/scenarios/pool-follow.ini",
					"--quiet", "--run-dir", dir.path, "--record"});
	ASSERT_EQ(r.status, 0) << r.out << r.err;
	EXPECT_NE(r.out.find("dialog: run: TUNETRACKER FOLLOW_DIVER 9 EXECUTE"), std::string::npos) << r.out;
	const double tuned = stamp_of(r.out, "exec: TUNETRACKER: tuned (");
	const double t0 = stamp_of(r.out, "exec: 2/2 FOLLOW_DIVER 27s");
	const double t1 = stamp_of(r.out, "exec: done 2/2");
	ASSERT_FALSE(std::isnan(tuned)) << "TUNETRACKER learned nothing:\n" << r.out;
	ASSERT_FALSE(std::isnan(t0)) << r.out;
	ASSERT_FALSE(std::isnan(t1)) << r.out;
	EXPECT_NEAR(t1 - t0, 27, 0.2) << "FOLLOW 9 = 27 s";
	EXPECT_EQ(r.out.find("FOLLOW: diver lost, hovering"), std::string::npos) << "the robot gave up:\n" << r.out;

	// In view for most of the follow.
	const std::vector<DiverFrame> frames = diver_frames(dbtest::slurp(dir.file("camera_truth.txt")));
	ASSERT_GT(frames.size(), 500u);
	int n = 0, visible = 0, central = 0;
	for (const DiverFrame &f : frames) {
		if (f.t_s < t0 || f.t_s > t1)
			continue;
		n++;
		visible += f.visible;
		central += f.visible && std::fabs(f.cx - 359.5) <= 0.2 * 720 && std::fabs(f.cy - 239.5) <= 0.2 * 480;
	}
	ASSERT_GT(n, 350) << "15 fps for 27 s";
	const double in_view = double(visible) / n, in_middle = double(central) / n;
	std::printf("  follow: %d frames, diver visible %.3f, in the central 40%% %.3f\n", n, in_view, in_middle);
	EXPECT_GE(in_view, 0.9) << "the diver in the image";
	// Measured 0.585 with the range kept at 4 m and the gentler turn cut (0.75 before, when the
	// robot fell behind and lost the diver 43 s into the 5-minute dive; docs/servo.md).
	EXPECT_GE(in_middle, 0.55) << "the diver's box centre in the central 40% of the image";

	// The robot went after the diver: it swam several metres, and ended nearer the diver than
	// where it started following.
	const auto track = robot_track(dbtest::slurp(dir.file("truth.csv")));
	ASSERT_FALSE(track.empty());
	const auto a = robot_at(track, t0), b = robot_at(track, t1);
	const double moved = std::hypot(b[1] - a[1], b[2] - a[2]);
	const DiverFrame *end = nullptr;
	for (const DiverFrame &f : frames)
		if (f.t_s <= t1)
			end = &f;
	ASSERT_NE(end, nullptr);
	const double stay = std::hypot(end->world[0] - a[1], end->world[1] - a[2]);
	const double now = std::hypot(end->world[0] - b[1], end->world[1] - b[2]);
	std::printf("  follow: robot swam %.2f m; the diver %.2f m away at the end (%.2f m had it stayed)\n", moved, now, stay);
	EXPECT_GT(moved, 2.0) << "the robot swam after the diver";
	EXPECT_LT(now, stay - 2.0) << "and closed on the diver";
	double deepest = 0;
	for (const auto &row : track)
		if (row[0] >= t0 && row[0] <= t1)
			deepest = std::max(deepest, -row[3]);
	EXPECT_GT(deepest, robot_at(track, t0)[3] * -1 + 0.2) << "went down after the diver (from 2.0 to 2.6 m)";
}
