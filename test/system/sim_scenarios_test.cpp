// SPDX-License-Identifier: Apache-2.0
//
// The simulator as a user runs it: the scenario files of config/scenarios (worlds, the camera
// and its frame stream, scripted faults), their determinism, and the errors a bad scenario
// gets.  Each run is divebuddy-sim --launch with the real control and vision stacks.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <regex>
#include <sstream>
#include <thread>
#include <unistd.h>

#include "test_proc.h"

namespace {

using dbtest::bin;
using dbtest::TempDir;

dbtest::Result sim(const std::string &scenario, const TempDir &dir, std::vector<std::string> extra = {})
{
	std::vector<std::string> args = {bin("divebuddy-sim"), "--launch", "--scenario", scenario, "--quiet",
					 "--run-dir", dir.path};
	args.insert(args.end(), extra.begin(), extra.end());
	return dbtest::run(args);
}

// The number after `key` in text (e.g. "camera: 612 frames"), or -1.
long number_before(const std::string &text, const std::string &word)
{
	std::smatch m;
	if (std::regex_search(text, m, std::regex("([0-9]+) " + word)))
		return std::stol(m[1]);
	return -1;
}

std::string write_file(const TempDir &dir, const std::string &name, const std::string &text)
{
	std::ofstream(dir.file(name)) << text;
	return dir.file(name);
}

// Column `name` of a truth.csv, every row.
std::vector<double> column(const std::string &csv, const std::string &name)
{
	std::istringstream in(csv);
	std::string line, f;
	std::getline(in, line);
	std::istringstream h(line);
	int idx = -1;
	for (int i = 0; std::getline(h, f, ','); i++)
		if (f == name)
			idx = i;
	std::vector<double> out;
	if (idx < 0)
		return out;
	while (std::getline(in, line)) {
		std::istringstream ls(line);
		for (int i = 0; std::getline(ls, f, ','); i++)
			if (i == idx)
				out.push_back(std::stod(f));
	}
	return out;
}

TEST(SimScenarios, PoolDiverStreamsEveryFrameIntactAndIsBitIdentical)
{
	TempDir a, b;
	dbtest::Result r1 = sim("config/scenarios/pool-diver.ini", a, {"--record"});
	ASSERT_EQ(r1.status, 0) << r1.out << r1.err;
	long frames = number_before(r1.out, "frames of 720x480");
	long sent = number_before(r1.out, "sent to the vision stack");
	long intact = number_before(r1.out, "seen intact");
	long bad = number_before(r1.out, "not");
	EXPECT_GT(frames, 500) << r1.out;
	EXPECT_GT(sent, 500) << "the vision stack steps at every frame while its mission runs:\n" << r1.out;
	EXPECT_LE(sent, frames);
	EXPECT_EQ(intact, sent) << "every frame must reach the vision stack unchanged:\n" << r1.out;
	EXPECT_EQ(bad, 0) << r1.out;
	// The recording: one ground-truth line per frame (after its header comments).
	std::istringstream gt(dbtest::slurp(a.file("camera_truth.txt")));
	long lines = 0;
	for (std::string l; std::getline(gt, l);)
		lines += !l.empty() && l[0] != '#';
	EXPECT_EQ(lines, frames);
	EXPECT_GT(dbtest::slurp(a.file("camera.avi")).size(), 100000u);

	dbtest::Result r2 = sim("config/scenarios/pool-diver.ini", b, {"--record"});
	ASSERT_EQ(r2.status, 0) << r2.out << r2.err;
	EXPECT_EQ(dbtest::slurp(a.file("truth.csv")), dbtest::slurp(b.file("truth.csv")))
		<< "same scenario and seed must give a bit-identical ground-truth log";
	EXPECT_EQ(dbtest::slurp(a.file("camera_truth.txt")), dbtest::slurp(b.file("camera_truth.txt")));
}

TEST(SimScenarios, LiveReaderGetsIntactFramesWithoutJoiningTheLockstep)
{
	TempDir dir;
	const std::string ring = "/divebuddy-test-" + std::to_string(getpid());
	// The beach scenario has a camera and no vision stack; at 2x real time it streams 30 fps.
	pid_t s = dbtest::start({bin("divebuddy-sim"), "--launch", "--scenario", "config/scenarios/beach.ini",
				 "--quiet", "--run-dir", dir.path, "--speed", "2", "--frame-ring", ring},
				dir.file("sim.out"), dir.file("sim.err"));
	ASSERT_GT(s, 0);
	dbtest::Result g = dbtest::run({bin("divebuddy-framegrab"), "--ring", ring, "--count", "10", "--out",
					dir.path, "--wait", "20"});
	int st = dbtest::wait_exit(s);
	EXPECT_EQ(g.status, 0) << g.out << g.err;
	EXPECT_NE(g.out.find("took 10 frames, 0 damaged"), std::string::npos) << g.out;
	EXPECT_EQ(st, 0) << dbtest::slurp(dir.file("sim.out")) << dbtest::slurp(dir.file("sim.err"));
	// A saved frame is a real image of the configured size.
	std::string ppm = dbtest::slurp(dir.file("frame-000010.ppm"));
	if (ppm.empty()) { // frame numbers depend on when the reader attached; take any
		FILE *p = popen(("ls " + dir.path + "/frame-*.ppm | head -1").c_str(), "r");
		char path[512] = "";
		if (p && fgets(path, sizeof path, p))
			path[strcspn(path, "\n")] = '\0';
		if (p)
			pclose(p);
		ppm = dbtest::slurp(path);
	}
	EXPECT_EQ(ppm.rfind("P6\n720 480\n255\n", 0), 0u) << "not a 720x480 PPM";
	EXPECT_EQ(ppm.size(), 15u + 720u * 480u * 3u);
}

TEST(SimScenarios, BeachRobotRestsOnTheSandWithoutSinking)
{
	TempDir dir;
	dbtest::Result r = sim("config/scenarios/beach.ini", dir);
	ASSERT_EQ(r.status, 0) << r.out << r.err;
	std::string csv = dbtest::slurp(dir.file("truth.csv"));
	std::vector<double> z = column(csv, "z_m"), x = column(csv, "x_m");
	ASSERT_GT(z.size(), 500u);
	// Ground under x = 2 m is z = 0.2 m; the centre of mass rests above it (hull half-height
	// 0.065 m, or higher on its legs), still, and dry.
	EXPECT_GT(z.back(), 0.2) << "sank into the sand";
	EXPECT_LT(z.back(), 0.6) << "did not come to rest on the ground";
	EXPECT_NEAR(z.back(), z[z.size() - 50], 0.005) << "still moving after 19 s";
	EXPECT_NEAR(x.back(), 2.0, 0.3) << "slid along the beach";
}

TEST(SimScenarios, VisionKilledMidDiveAndTheControlStackSurfacesAlone)
{
	TempDir dir;
	dbtest::Result r = sim("config/scenarios/fault-vision-kill.ini", dir);
	ASSERT_EQ(r.status, 0) << r.out << r.err;
	std::string ev = dbtest::slurp(dir.file("events.log"));
	EXPECT_NE(ev.find("15.000 fault vision_kill"), std::string::npos) << ev;
	std::vector<double> t = column(dbtest::slurp(dir.file("truth.csv")), "t_s");
	EXPECT_GE(t.back(), 59.0) << "the simulation must go on without the vision stack";
}

TEST(SimScenarios, LinkCutDropsTrafficBothWaysForItsDuration)
{
	TempDir dir;
	dbtest::Result r = sim("config/scenarios/fault-link-cut.ini", dir);
	ASSERT_EQ(r.status, 0) << r.out << r.err;
	std::string ev = dbtest::slurp(dir.file("events.log"));
	EXPECT_NE(ev.find("15.000 fault link_cut on"), std::string::npos) << ev;
	EXPECT_NE(ev.find("25.000 fault link_cut off"), std::string::npos) << ev;
	long dropped = number_before(r.out, "dropped by link cuts");
	// 10 s of telemetry (tens of messages a second) and vision heartbeats/commands.
	EXPECT_GT(dropped, 100) << r.out;
}

TEST(SimScenarios, EveryScriptedFaultSwitchesAtItsTime)
{
	TempDir dir;
	dbtest::Result r = sim("config/scenarios/fault-sensors.ini", dir);
	ASSERT_EQ(r.status, 0) << "the control stack must survive every kind of bad sensor data\n" << r.out << r.err;
	std::string ev = dbtest::slurp(dir.file("events.log"));
	for (const char *want : {"2.000 fault imu_frozen on", "4.000 fault imu_frozen off", "5.000 fault imu_nan on",
				 "7.000 fault imu_garbage on", "9.000 fault pressure_stuck on",
				 "12.000 fault pressure_out_of_range on", "14.000 fault encoder_glitch leg=FL value=0.5 on",
				 "16.000 fault drive_dead leg=ML on", "19.000 fault drive_dead leg=ML off",
				 "20.000 fault drive_stuck leg=HR on", "24.000 fault drive_overheat leg=FR value=60 on",
				 "29.000 fault battery_sag value=0.5 on", "34.000 fault leak on"})
		EXPECT_NE(ev.find(want), std::string::npos) << "missing '" << want << "' in events.log:\n" << ev;
	// The sag shows in the logged battery voltage (ground truth of the sensor's input).
	std::string csv = dbtest::slurp(dir.file("truth.csv"));
	std::vector<double> t = column(csv, "t_s"), v = column(csv, "battery_v");
	ASSERT_EQ(t.size(), v.size());
	double before = 0, during = 0;
	for (size_t i = 0; i < t.size(); i++) {
		if (t[i] > 27 && t[i] < 28.9)
			before = v[i];
		if (t[i] > 30 && t[i] < 32.9)
			during = v[i];
	}
	EXPECT_GT(before, 0);
	EXPECT_LT(during, before) << "battery_sag must lower the voltage";
}

TEST(SimScenarios, BadScenarioLinesNameFileLineAndWhatIsValid)
{
	TempDir dir;
	struct Case {
		std::string body, want;
	} cases[] = {
		{"[faults]\nfault = 3 drive_dead\n", ":4: [faults] fault:"},
		{"[faults]\nfault = 3 warp_core_breach\n", "imu_frozen"},
		{"[world]\ntype = moon\n", "pool, open_water, beach"},
		{"[diver]\nwaypoint = 0 1 2\n", ":4: [diver] waypoint: expected 't_s x y z [yaw_deg]'"},
		{"[diver]\nwaypoint = 0 1 0 -2\n[cards]\nshow = 1 2 DICT_9X9_1 3\n", "unknown dictionary 'DICT_9X9_1'"},
		{"[diver]\nwaypoint = 0 1 0 -2\n[cards]\nshow = 1 2 DICT_4X4_50 50\n", "is not in DICT_4X4_50 (0..49)"},
		{"[targets]\ntarget = buoy cube 1 0 -1 0.2 red\n", "sphere or board"},
		{"[targets]\ntarget = buoy sphere 1 0 -1 0.2 mauve\n", "unknown colour 'mauve'"},
		{"[start]\nposition_m = 0 0 -9\n", "below the ground"},
		{"[cards]\nshow = 1 2 DICT_4X4_50 3\n", "cards need a diver"},
	};
	for (const Case &c : cases) {
		std::string path = write_file(dir, "bad.ini", "[scenario]\nname = bad\n" + c.body);
		dbtest::Result r = dbtest::run({bin("divebuddy-sim"), "--scenario", path, "--run-dir", dir.path});
		EXPECT_EQ(r.status, 2) << c.body << r.err;
		EXPECT_NE(r.err.find(c.want), std::string::npos) << "for:\n" << c.body << "expected '" << c.want
								 << "' in:\n" << r.err;
	}
}

} // namespace
