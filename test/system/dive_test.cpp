// SPDX-License-Identifier: Apache-2.0
//
// The first dive, end to end: divebuddy-sim launches divebuddy-control and divebuddy-vision in
// lockstep, as `make sim` does but as fast as possible, and the ground truth is checked here.
#include <chrono>
#include <cmath>
#include <fstream>
#include <gtest/gtest.h>
#include <sstream>

#include "test_proc.h"

namespace {

struct TruthRow {
	double t_s, z_m, x_m;
};

std::vector<TruthRow> parse_truth(const std::string &csv)
{
	std::vector<TruthRow> rows;
	std::istringstream in(csv);
	std::string line;
	std::getline(in, line); // header
	while (std::getline(in, line)) {
		std::istringstream ls(line);
		std::string f;
		double v[4];
		for (int i = 0; i < 4 && std::getline(ls, f, ','); i++)
			v[i] = std::stod(f);
		rows.push_back({v[0], v[3], v[1]});
	}
	return rows;
}

struct Dive {
	dbtest::Result r;
	std::string truth;
	double wall_s;
};

Dive run_dive(const dbtest::TempDir &dir, int seed)
{
	auto t0 = std::chrono::steady_clock::now();
	Dive d;
	d.r = dbtest::run({dbtest::bin("divebuddy-sim"), "--launch", "--scenario",
			   "config/scenarios/first-dive.ini", "--speed", "0", "--quiet", "--run-dir", dir.path,
			   "--seed", std::to_string(seed)});
	d.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
	d.truth = dbtest::slurp(dir.file("truth.csv"));
	return d;
}

TEST(FirstDive, SettlesAtTwoMetresFasterThanRealTimeAndIsBitIdentical)
{
	dbtest::TempDir a, b, c;
	Dive d1 = run_dive(a, 7);
	ASSERT_EQ(d1.r.status, 0) << "divebuddy-sim failed:\n" << d1.r.out << d1.r.err;
	auto rows = parse_truth(d1.truth);
	ASSERT_GT(rows.size(), 1000u) << "truth log too short";

	// Settles: some 3 s window where every sample is within +/-0.2 m of 2 m depth.
	double best = 0, start = -1;
	for (const auto &row : rows) {
		if (std::fabs(-row.z_m - 2.0) <= 0.2) {
			if (start < 0)
				start = row.t_s;
			best = std::fmax(best, row.t_s - start);
		} else {
			start = -1;
		}
	}
	EXPECT_GE(best, 3.0) << "depth never held within 0.2 m of 2 m for 3 s (longest: " << best << " s)";
	double max_depth = 0;
	for (const auto &row : rows)
		max_depth = std::fmax(max_depth, -row.z_m);
	EXPECT_NEAR(max_depth, 2.0, 0.3) << "the dive overshot or fell short";
	EXPECT_LT(-rows.back().z_m, 0.3) << "did not surface";
	EXPECT_GT(rows.back().x_m, 1.0) << "did not swim forward";
	double sim_s = rows.back().t_s;
	EXPECT_GT(sim_s / d1.wall_s, 1.0) << "lockstep ran slower than real time: " << sim_s << " s in "
					 << d1.wall_s << " s";

	Dive d2 = run_dive(b, 7);
	ASSERT_EQ(d2.r.status, 0) << d2.r.out << d2.r.err;
	EXPECT_TRUE(d1.truth == d2.truth) << "same seed, different trajectories (" << d1.truth.size()
					  << " vs " << d2.truth.size() << " bytes)";

	// The seed must matter, or the comparison above proves nothing.
	Dive d3 = run_dive(c, 8);
	ASSERT_EQ(d3.r.status, 0) << d3.r.out << d3.r.err;
	EXPECT_FALSE(d1.truth == d3.truth) << "a different seed gave the same trajectory";
}

// The legs' state as the CANopen drives deliver it: sampled at each 250 Hz SYNC and some
// milliseconds old when the leg controller uses it (under emulation in the HIL suite, 8 ms and
// more).  The leg controller carries each sample forward by its age; held against the stale
// angle the flippers lost a third of their stroke and this robot never left the surface.
TEST(FirstDive, DivesWithTheLegStateAsTheCanDrivesDeliverIt)
{
	dbtest::TempDir d;
	{
		std::ofstream s(d.file("sensors.ini"));
		s << "[encoder]\nrate_hz = 250\nlatency_ms = 8\n";
		std::ofstream sc(d.file("late-encoder.ini"));
		sc << dbtest::slurp("config/scenarios/first-dive.ini") << "\n[sensors]\nfile = " << d.file("sensors.ini") << "\n";
	}
	dbtest::Result r = dbtest::run({dbtest::bin("divebuddy-sim"), "--launch", "--scenario", d.file("late-encoder.ini"),
					"--quiet", "--run-dir", d.path});
	EXPECT_EQ(r.status, 0) << "the first dive with 8 ms old leg states:\n" << r.out << r.err;
	auto rows = parse_truth(dbtest::slurp(d.file("truth.csv")));
	double max_depth = 0;
	for (const auto &row : rows)
		max_depth = std::fmax(max_depth, -row.z_m);
	EXPECT_NEAR(max_depth, 2.0, 0.3);
}

} // namespace
