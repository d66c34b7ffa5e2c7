// SPDX-License-Identifier: Apache-2.0
//
// The simulator as a user runs it: the scenario files of config/scenarios (worlds, the camera
// and its frame stream, scripted faults), their determinism, and the errors a bad scenario
// gets.  Each run is divebuddy-sim --launch with the real control and vision stacks.
#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <sys/stat.h>
#include <cctype>
#include <cmath>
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

// The number just before " word" in text (e.g. 612 in "camera: 612 frames"), or -1.
long number_before(const std::string &text, const std::string &word)
{
	for (size_t at = text.find(" " + word); at != std::string::npos; at = text.find(" " + word, at + 1)) {
		size_t start = at;
		while (start > 0 && std::isdigit((unsigned char)text[start - 1]))
			start--;
		if (start < at)
			return std::stol(text.substr(start, at - start));
	}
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
	// The three AprilTag cards the diver shows (tag36h11 3, 7 and 11: config/tokens.ini's 3, 7 and
	// RESET), read from the rendered frames by the vision stack and acknowledged by the control
	// stack on its console, each once and in order.
	size_t at = 0;
	for (const char *tok : {"TOKEN   3", "TOKEN   7", "TOKEN   RESET"}) {
		size_t k = r1.out.find(tok, at);
		ASSERT_NE(k, std::string::npos) << "the control stack's acknowledgement '" << tok << "' after offset " << at
						<< ":\n" << r1.out;
		at = k + 1;
	}
	size_t tokens = 0;
	for (size_t k = 0; (k = r1.out.find(" TOKEN ", k)) != std::string::npos; k++)
		tokens++;
	EXPECT_EQ(tokens, 3u) << "each card once:\n" << r1.out;
	EXPECT_NE(r1.out.find("token: RESET (apriltag 11"), std::string::npos) << r1.out;
	// The recording: one ground-truth line per frame (after its header comments).
	std::istringstream gt(dbtest::slurp(a.file("camera_truth.txt")));
	long lines = 0;
	for (std::string l; std::getline(gt, l);)
		lines += !l.empty() && l[0] != '#';
	EXPECT_EQ(lines, frames);
	// Frames count from 1, one by one, as in the frame ring, VSTEP and divebuddy-framegrab.
	std::istringstream gt2(dbtest::slurp(a.file("camera_truth.txt")));
	long want = 1;
	for (std::string l; std::getline(gt2, l);) {
		if (l.empty() || l[0] == '#')
			continue;
		ASSERT_EQ(l.rfind("frame=" + std::to_string(want) + " ", 0), 0u) << "line " << want << ": " << l;
		want++;
	}
	EXPECT_GT(dbtest::slurp(a.file("camera.avi")).size(), 100000u);

	dbtest::Result r2 = sim("config/scenarios/pool-diver.ini", b, {"--record"});
	ASSERT_EQ(r2.status, 0) << r2.out << r2.err;
	EXPECT_EQ(dbtest::slurp(a.file("truth.csv")), dbtest::slurp(b.file("truth.csv")))
		<< "same scenario and seed must give a bit-identical ground-truth log";
	EXPECT_EQ(dbtest::slurp(a.file("camera_truth.txt")), dbtest::slurp(b.file("camera_truth.txt")));
}

// The diver programs the robot (thesis §8.2.5, Table 8.3): the worked error is shown first and the
// robot asks on its OLED before running it; the diver answers NO and enters program 1, which runs
// without a question: two pictures into the mission folder, then up and a GPS fix at the surface.
TEST(SimScenarios, PoolProgramConfirmsTheWorkedErrorAndRunsTableProgramOne)
{
	TempDir dir;
	dbtest::Result r = sim("config/scenarios/pool-program.ini", dir);
	ASSERT_EQ(r.status, 0) << r.out << r.err;
	// The question, on the control stack's console (and OLED), naming FOLLOW without TUNETRACKER;
	// on the vision stack's, the question, the NO, then program 1 run as read, to its end (the two
	// consoles reach the output each at its own pace, so each is read in its own order).
	EXPECT_NE(r.out.find("PROMPT  CONFIRM? FOLLOW_DIVER no TUNETRACKER"), std::string::npos) << r.out;
	size_t q = r.out.find("dialog: confirm? TURN_LEFT 9 TURN_RIGHT 3 RECORD_VIDEO 3 FOLLOW_DIVER FOLLOW_DIVER 9");
	ASSERT_NE(q, std::string::npos) << r.out;
	EXPECT_NE(r.out.find("FOLLOW_DIVER at token 6: as read: FOLLOW_DIVER without TUNETRACKER", q), std::string::npos)
		<< r.out;
	size_t no = r.out.find("dialog: NO: program dropped", q);
	ASSERT_NE(no, std::string::npos) << r.out;
	size_t run = r.out.find("dialog: run: FORWARD 3 TAKE_PICTURE TURN_LEFT 3 TAKE_PICTURE UP GPSFIX GPSBEARING EXECUTE", no);
	ASSERT_NE(run, std::string::npos) << r.out;
	size_t done = r.out.find("exec: done 7/7", run);
	EXPECT_NE(done, std::string::npos) << r.out;
	EXPECT_EQ(r.out.find("RECORD_VIDEO 9s"), std::string::npos) << "the unconfirmed program never ran:\n" << r.out;
	EXPECT_NE(r.out.find("mode SURFACE (command)"), std::string::npos) << "GPSFIX surfaces:\n" << r.out;
	EXPECT_NE(r.out.find("exec: GPS fix 13.19"), std::string::npos) << r.out;
	// The pictures: a PNG of the camera's size and its metadata each, in the run's mission folder.
	FILE *ls = popen(("ls -d " + dir.path + "/missions/*/").c_str(), "r");
	ASSERT_TRUE(ls);
	char folder[1024] = "";
	ASSERT_TRUE(fgets(folder, sizeof folder, ls)) << "no mission folder";
	pclose(ls);
	folder[strcspn(folder, "\n")] = '\0';
	for (const char *n : {"pic_0001", "pic_0002"}) {
		const std::string png = dbtest::slurp(std::string(folder) + n + ".png");
		EXPECT_EQ(png.rfind("\x89PNG", 0), 0u) << folder << n;
		EXPECT_GT(png.size(), 10000u) << "a rendered frame, not a blank";
		const std::string js = dbtest::slurp(std::string(folder) + n + ".json");
		EXPECT_NE(js.find("\"action\": \"TAKE_PICTURE\""), std::string::npos) << js;
		EXPECT_NE(js.find("\"width\": 720, \"height\": 480"), std::string::npos) << js;
	}
	const std::string mission = dbtest::slurp(std::string(folder) + "mission.json");
	EXPECT_NE(mission.find("GPSBEARING"), std::string::npos) << mission;
	// The robot swam the program: FORWARD 3 is 9 s at SPEED 1's surge.
	size_t fw = r.out.find("(forward ");
	ASSERT_NE(fw, std::string::npos) << r.out;
	EXPECT_GT(std::stod(r.out.substr(fw + 9)), 3.0) << r.out.substr(fw, 60);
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

double now_s()
{
	return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// A camera at 0.1 fps: ten simulated seconds between vision steps, far more telemetry than a UDP
// receive buffer holds.  Each VSTEP must announce only what arrives (the vision stack used to
// fail "announced telemetry did not arrive").
TEST(SimScenarios, SlowCameraLongGapsBetweenVisionStepsLoseNothingAnnounced)
{
	TempDir dir;
	std::string cam = dbtest::slurp("config/cameras/front-720x480.ini");
	ASSERT_NE(cam.find("\nfps = 15\n"), std::string::npos);
	cam.replace(cam.find("\nfps = 15\n"), 10, "\nfps = 0.1\n");
	const std::string cam_path = write_file(dir, "slow-camera.ini", cam);
	std::string sc = dbtest::slurp("config/scenarios/pool-diver.ini");
	const std::string model = "model = config/cameras/front-720x480.ini";
	ASSERT_NE(sc.find(model), std::string::npos);
	sc.replace(sc.find(model), model.size(), "model = " + cam_path);
	// What this is about is the relay, not the dive: whether the mission can be flown on a
	// heartbeat every 10 s is the control stack's business (its vision-lost failsafe).
	ASSERT_NE(sc.find("\n[expect]\n"), std::string::npos);
	sc = sc.substr(0, sc.find("\n[expect]\n")) + "\n[expect]\nmission = any\n";
	dbtest::Result r = sim(write_file(dir, "slow.ini", sc), dir);
	EXPECT_EQ(r.err.find("did not arrive"), std::string::npos) << r.err;
	EXPECT_EQ(r.status, 0) << r.out << r.err;
	EXPECT_GT(number_before(r.out, "dropped between vision steps"), 0) << r.out;
	EXPECT_GT(number_before(r.out, "sent to the vision stack"), 5) << r.out;
}

// After the vision mission ends nothing more is relayed to it (it gets no more VSTEPs).
TEST(SimScenarios, NothingIsRelayedToVisionAfterItsMissionEnds)
{
	TempDir a, b;
	// first-dive ends its mission some seconds before max_time_s; a long grace after it would
	// have relayed telemetry all that time.
	std::string sc = dbtest::slurp("config/scenarios/first-dive.ini");
	ASSERT_NE(sc.find("end_grace_s = 2"), std::string::npos);
	dbtest::Result r1 = sim("config/scenarios/first-dive.ini", a);
	ASSERT_EQ(r1.status, 0) << r1.out << r1.err;
	sc.replace(sc.find("end_grace_s = 2"), 15, "end_grace_s = 30");
	dbtest::Result r2 = sim(write_file(b, "long-grace.ini", sc), b);
	ASSERT_EQ(r2.status, 0) << r2.out << r2.err;
	EXPECT_EQ(number_before(r1.out, "to vision"), number_before(r2.out, "to vision"))
		<< "28 s more after the mission ended must relay nothing more:\n" << r1.out << r2.out;
}

// A ring name in use by a running simulator is refused by a second one, naming the segment;
// Ctrl-C / SIGTERM ends a simulator waiting for its clients at once, and its ring goes with it.
TEST(SimScenarios, SameFrameRingTwiceIsRefusedAndSigtermEndsTheWait)
{
	TempDir a, b;
	const std::string ring = "/divebuddy-test-busy-" + std::to_string(getpid());
	// Without --launch the simulator waits (20 s) for clients, its ring created.
	pid_t first = dbtest::start({bin("divebuddy-sim"), "--scenario", "config/scenarios/beach.ini", "--quiet",
				     "--run-dir", a.path, "--frame-ring", ring},
				    a.file("out"), a.file("err"));
	ASSERT_GT(first, 0);
	struct stat st;
	for (int i = 0; i < 200 && stat(("/dev/shm" + ring).c_str(), &st); i++)
		usleep(10000);
	ASSERT_EQ(stat(("/dev/shm" + ring).c_str(), &st), 0) << "the first simulator made no ring";
	dbtest::Result second = dbtest::run({bin("divebuddy-sim"), "--scenario", "config/scenarios/beach.ini",
					     "--quiet", "--run-dir", b.path, "--frame-ring", ring});
	EXPECT_EQ(second.status, 1) << second.err;
	EXPECT_NE(second.err.find("/dev/shm" + ring + " is in use by process " + std::to_string(first)), std::string::npos)
		<< second.err;
	EXPECT_EQ(stat(("/dev/shm" + ring).c_str(), &st), 0) << "the second simulator removed the first's ring";

	usleep(300000);
	const double t0 = now_s();
	kill(first, SIGTERM);
	EXPECT_EQ(dbtest::wait_exit(first), 1);
	EXPECT_LT(now_s() - t0, 2.0) << "SIGTERM was ignored while waiting for clients";
	EXPECT_NE(dbtest::slurp(a.file("err")).find("interrupted"), std::string::npos) << dbtest::slurp(a.file("err"));
	EXPECT_NE(stat(("/dev/shm" + ring).c_str(), &st), 0) << "the ring outlived its simulator";
}

// A launched child that dies at start-up is reported as such, at once, not as a timeout.
TEST(SimScenarios, ALaunchedChildThatDiesAtStartUpIsReported)
{
	TempDir dir;
	const std::string fake = write_file(dir, "divebuddy-control", "#!/bin/sh\nexit 3\n");
	ASSERT_EQ(chmod(fake.c_str(), 0755), 0);
	const double t0 = now_s();
	dbtest::Result r = sim("config/scenarios/first-dive.ini", dir, {"--no-vision", "--bindir", dir.path});
	EXPECT_EQ(r.status, 1) << r.err;
	EXPECT_NE(r.err.find("divebuddy-control exited with status 3"), std::string::npos) << r.err;
	EXPECT_LT(now_s() - t0, 5.0) << "waited for the connection timeout";
}

// The logs are opened before anything starts: one that cannot be written is a usage error.
TEST(SimScenarios, UnwritableTruthLogIsRefusedBeforeTheRunStarts)
{
	TempDir dir;
	dbtest::Result r = sim("config/scenarios/first-dive.ini", dir, {"--truth-log", "/nonexistent-dir/truth.csv"});
	EXPECT_EQ(r.status, 2) << r.err;
	EXPECT_NE(r.err.find("--truth-log /nonexistent-dir/truth.csv"), std::string::npos) << r.err;
	struct stat st;
	EXPECT_NE(stat(dir.file("signing.key").c_str(), &st), 0) << "the clients were started anyway";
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
				 "29.000 fault battery_sag value=0.5 on", "34.000 fault leak on",
				 "35.000 fault hull_overheat value=300 on", "37.000 fault hull_pressure value=1000 on"})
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
	// The hull's air: warmed by hull_overheat, pressed by the leak's water and the vented gas.
	std::vector<double> hp = column(csv, "hull_pressure_pa"), ht = column(csv, "hull_temp_c");
	ASSERT_EQ(hp.size(), t.size());
	ASSERT_EQ(ht.size(), t.size());
	double p33 = 0, t35 = 0, t37 = 0, p39 = 0;
	for (size_t i = 0; i < t.size(); i++) {
		if (t[i] <= 33.0)
			p33 = hp[i];
		if (t[i] <= 35.0)
			t35 = ht[i];
		if (t[i] <= 37.0)
			t37 = ht[i];
		if (t[i] <= 39.0)
			p39 = hp[i];
	}
	EXPECT_GT(t37, t35 + 0.5) << "300 W for 2 s into 600 J/K: +1 K";
	EXPECT_GT(p39, p33 + 2000) << "2 kPa of gas, the leak's water and the warmer air";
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

TEST(SimScenarios, BeachWalkCoversGroundOnItsLegs)
{
	TempDir dir;
	dbtest::Result r = sim("config/scenarios/beach-walk.ini", dir);
	ASSERT_EQ(r.status, 0) << r.out << r.err;
	EXPECT_NE(r.out.find("mode WALK (command)"), std::string::npos) << "the mission's 'mode walk' step:\n" << r.out;
	long walked_cm = -1;
	size_t at = r.out.find("walked ");
	if (at != std::string::npos)
		walked_cm = std::lround(std::stod(r.out.substr(at + 7)) * 100);
	EXPECT_GE(walked_cm, 100) << "the walking gait must carry the robot up the beach:\n" << r.out;
	std::vector<double> z = column(dbtest::slurp(dir.file("truth.csv")), "z_m");
	ASSERT_FALSE(z.empty());
	EXPECT_GT(z.back(), 0.2) << "still on dry land, higher up the slope";
}

} // namespace
