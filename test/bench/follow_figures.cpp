// SPDX-License-Identifier: Apache-2.0
//
// The closed-loop follow's figure (docs/servo.md, docs/performance.md): a 5-minute follow dive in
// the simulator with the real control and vision stacks (divebuddy-sim --launch --record).  The
// diver shows TUNETRACKER FOLLOW 1 0 0 EXECUTE (FOLLOW_DIVER 300 s), turns round, swims off down
// the pool and then laps an oval (13 x 7 m, about 0.3 m/s) clockwise seen from above, rising and
// sinking between 2.0 and 2.5 m.  A second dive is the same but for the oval's sense: at its start
// she turns straight back and swims over the robot, 1.7 m above it, then laps anticlockwise.
//
//   tracker.follow_in_view_fraction  frames of the follow whose diver box centre lies in the
//                                    central 40 % of the image (|dx| <= 0.2 w, |dy| <= 0.2 h)
//                                    / frames of the follow (goal >= 0.90)
//   tracker.follow_visible_fraction  ... with the diver anywhere in the image
//   tracker.follow_s                 simulated seconds of following measured
//   tracker.follow_wall_s            wall-clock seconds of the whole run
//   tracker.follow_uturn_*           the same four for the second dive (no goal)
//
// Usage: follow_figures --out-dir DIR (run from the repository's top).  The simulator is
// $DIVEBUDDY_BIN/divebuddy-sim, else ../bin/divebuddy-sim next to this program's folder
// (build/<target>/bench/ -> build/<target>/bin/).  Writes follow_5min.ini, follow_uturn.ini and
// their runs' consoles (.txt) into DIR.
//
// A 5-minute FOLLOW is costly (config/dialog.ini's execution-time limit, 120 s), so the robot asks
// on its OLED before running it; the diver answers with the YES card, and the program as read runs
// (docs/dialog.md: YES runs what was read, even when the language model would rather have read a
// shorter one).  The run uses the repository's config/ as it is: the figure is the system as a
// diver would use it, the dialog included.  The console's prompt and confirmation lines are
// printed with the figures.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>

#include "../include/test_proc.h"

namespace {

[[noreturn]] void fail(const std::string &what)
{
	std::fprintf(stderr, "follow_figures: %s\n", what.c_str());
	std::exit(1);
}

std::string bin_dir(const char *argv0)
{
	if (const char *d = std::getenv("DIVEBUDDY_BIN"); d && *d)
		return d;
	char self[4096];
	const ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
	std::string p = n > 0 ? std::string(self, (size_t)n) : std::string(argv0);
	p = p.substr(0, p.rfind('/'));          // .../bench
	return p.substr(0, p.rfind('/')) + "/bin"; // .../bin
}

// uturn: the oval anticlockwise, entered by turning straight back over the robot.
std::string scenario_text(bool uturn)
{
	std::ostringstream s;
	s << "; Written by test/bench/follow_figures.cpp: the 5-minute follow dive.\n"
	     "[scenario]\nname = follow-5min\nseed = 8\nmax_time_s = 420\n\n"
	     "[world]\ntype = pool\nshallow_depth_m = 3\ndeep_depth_m = 4\n\n"
	     "[start]\nposition_m = 0 0 -0.0625\nattitude_deg = 0 0 0\n\n"
	     "[vision]\nmission = config/missions/diver-program.mission\n\n"
	     "[camera]\nmodel = config/cameras/front-720x480.ini\nrecord = false\n\n"
	     "[diver]\nkick_hz = 1.5\ngait = flutter\n"
	     "waypoint = 0 6.0 -3.0 -2.0\nwaypoint = 12 3.5 -1.0 -2.0\n"
	     "waypoint = 17 3.5 0.0 -2.0 180\nwaypoint = 29.7 3.5 0.0 -2.0 180\n"
	     "waypoint = 30.7 3.5 0.0 -2.0 0\n";
	// Away down the pool to (10, 3.5), then the oval x = 10 + 6.5 cos(th), y = 3.5 sin(th) from
	// th = pi/2 (heading on, +x), clockwise seen from above (turning right first), 110 s a
	// lap, two and a half laps, the depth rising and sinking between 2.0 and 2.5 m.  uturn:
	// x = 10 - 6.5 cos(th), heading back (-x) at once, anticlockwise.
	s << "waypoint = 35.5 3.5 0.0 -2.0\nwaypoint = 59.5 10.0 3.5 -2.2\n";
	const double t0 = 59.5, lap_s = 110, end = 35.5 + 310, sense = uturn ? -1 : 1;
	for (double t = t0 + 5; t <= end + 1e-9; t += 5) {
		const double th = M_PI / 2 - 2 * M_PI * (t - t0) / lap_s;
		char b[96];
		std::snprintf(b, sizeof b, "waypoint = %.1f %.3f %.3f %.3f\n", t, 10 + sense * 6.5 * std::cos(th), 3.5 * std::sin(th),
			      -2.25 + 0.25 * std::sin(2 * M_PI * (t - t0) / 45));
		s << b;
	}
	s << "\n[cards]\n";
	// TUNETRACKER FOLLOW 1 0 0 EXECUTE, then YES when the robot asks (it reads EXECUTE at about
	// 26.8 s and asks at once; the diver shows YES 1.7 s after EXECUTE, as the next card).
	const int ids[] = {49, 39, 1, 0, 0, 10, 43};
	double t = 18;
	for (int id : ids) {
		char b[80];
		std::snprintf(b, sizeof b, "show = %.1f 1.2 DICT_APRILTAG_36h11 %d\n", t, id);
		s << b;
		t += 1.7;
	}
	s << "\n[expect]\nmission = completes\nsurface_depth_m = 0.3\nmax_depth_m = 3.5\n";
	return s.str();
}

double stamp_of(const std::string &out, const std::string &what, size_t from = 0)
{
	const size_t k = out.find(what, from);
	if (k == std::string::npos)
		return NAN;
	const size_t start = out.rfind("[vision]", k);
	double t = NAN;
	if (start != std::string::npos)
		std::sscanf(out.c_str() + start, "[vision] %lf", &t);
	return t;
}

// One dive: its scenario written to DIR/NAME.ini and run, its console kept in DIR/NAME.txt, its
// figures printed as tracker.follow<tag>_*.
void dive(const std::string &out_dir, const char *argv0, const std::string &name, bool uturn, const std::string &tag)
{
	const std::string scenario = out_dir + "/" + name + ".ini";
	std::ofstream(scenario) << scenario_text(uturn);
	if (!std::ifstream(scenario))
		fail("cannot write " + scenario);
	dbtest::TempDir run;
	char here[4096];
	if (!getcwd(here, sizeof here))
		fail("getcwd");
	std::string bins = bin_dir(argv0);
	if (bins[0] != '/')
		bins = std::string(here) + "/" + bins;
	const std::string abs_scenario = scenario[0] == '/' ? scenario : std::string(here) + "/" + scenario;
	const auto w0 = std::chrono::steady_clock::now();
	dbtest::Result r = dbtest::run({bins + "/divebuddy-sim", "--launch", "--scenario", abs_scenario, "--quiet",
					"--run-dir", run.path, "--record"});
	const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
	const std::string console = out_dir + "/" + name + ".txt";
	std::ofstream(console) << r.out << r.err;
	if (r.status != 0 && r.status != 1)
		fail("divebuddy-sim exited " + std::to_string(r.status) + ": " + r.err);
	// The dialog: asked, answered YES, and ran the program as read.
	{
		std::istringstream con(r.out);
		for (std::string l; std::getline(con, l);)
			if (l.rfind("[vision]", 0) == 0 &&
			    (l.find("dialog: confirm?") != std::string::npos || l.find("dialog: decision:") != std::string::npos ||
			     l.find("dialog: show YES") != std::string::npos || l.find("dialog: run:") != std::string::npos))
				std::printf("# %s: %s\n", name.c_str(), l.c_str());
	}
	if (r.out.find("dialog: run: TUNETRACKER FOLLOW_DIVER 1 0 0 EXECUTE") == std::string::npos)
		fail("the dialog did not run the program as read (see " + console + ")");
	// The follow: from the first FOLLOW_DIVER command to the end of the program.
	const double t0 = stamp_of(r.out, "FOLLOW_DIVER 300s");
	double t1 = stamp_of(r.out, "exec: done");
	if (std::isnan(t1))
		t1 = stamp_of(r.out, "exec: FAILED");
	if (std::isnan(t0) || std::isnan(t1))
		fail("the follow did not run (see " + console + ")");
	std::istringstream gt(dbtest::slurp(run.file("camera_truth.txt")));
	long n = 0, visible = 0, central = 0;
	for (std::string l; std::getline(gt, l);) {
		if (l.empty() || l[0] == '#')
			continue;
		unsigned long long t_us = 0;
		int v = 0;
		double x, y, w, h;
		const size_t a = l.find(" t_us="), d = l.find(" diver=");
		if (a == std::string::npos || d == std::string::npos || std::sscanf(l.c_str() + a, " t_us=%llu", &t_us) != 1 ||
		    std::sscanf(l.c_str() + d, " diver=%d,%lf,%lf,%lf,%lf", &v, &x, &y, &w, &h) != 5)
			continue;
		const double t = t_us * 1e-6;
		if (t < t0 || t > t1)
			continue;
		n++;
		visible += v == 1;
		central += v == 1 && std::fabs(x + w / 2 - 359.5) <= 0.2 * 720 && std::fabs(y + h / 2 - 239.5) <= 0.2 * 480;
	}
	if (n == 0)
		fail("no camera truth for the follow (" + name + ")");
	const char *g = tag.c_str();
	std::printf("{\"name\": \"tracker.follow%s_in_view_fraction\", \"value\": %.4f, \"unit\": \"fraction\", \"frames\": %ld}\n",
		    g, double(central) / n, n);
	std::printf("{\"name\": \"tracker.follow%s_visible_fraction\", \"value\": %.4f, \"unit\": \"fraction\"}\n", g,
		    double(visible) / n);
	std::printf("{\"name\": \"tracker.follow%s_s\", \"value\": %.1f, \"unit\": \"s\"}\n", g, t1 - t0);
	std::printf("{\"name\": \"tracker.follow%s_wall_s\", \"value\": %.1f, \"unit\": \"s\"}\n", g, wall_s);
	std::fflush(stdout);
}

} // namespace

int main(int argc, char **argv)
{
	std::string out_dir;
	for (int i = 1; i < argc; i++) {
		if (!std::strcmp(argv[i], "--out-dir") && i + 1 < argc) {
			out_dir = argv[++i];
		} else {
			std::fprintf(stderr, "usage: %s --out-dir DIR\n", argv[0]);
			return 2;
		}
	}
	if (out_dir.empty()) {
		std::fprintf(stderr, "usage: %s --out-dir DIR\n", argv[0]);
		return 2;
	}
	dive(out_dir, argv[0], "follow_5min", false, "");
	dive(out_dir, argv[0], "follow_uturn", true, "_uturn");
	return 0;
}
