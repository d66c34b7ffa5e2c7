// SPDX-License-Identifier: Apache-2.0
//
// divebuddy-sim: the simulated robot.  ODE physics and sensors at 1 kHz in lockstep with the
// control stack (HAL sim backend), the vision stack stepped at its own period, the MAVLink relay
// between them, a ground-truth log, and a verdict on the scenario's expected outcome.
#include <cerrno>
#include <cinttypes>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <getopt.h>
#include <spawn.h>
#include <string>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

#include "db_mav.h"
#include "db_robot.h"
#include "lockstep.h"
#include "physics.h"
#include "scenario.h"
#include "sensors.h"

extern char **environ;

namespace {

using namespace db::sim;

volatile sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

struct Options {
	std::string scenario, robot = "config/aqua.ini", control_config = "config/control.ini";
	std::string run_dir = "build/run/sim", socket, truth, bindir;
	bool launch = false, no_vision = false, quiet = false;
	double speed = 0;
	long seed = -1;
};

void usage(FILE *f)
{
	std::fprintf(f,
		"usage: divebuddy-sim --scenario FILE [options]\n"
		"The simulated Aqua robot: ODE physics and sensors in lockstep with divebuddy-control\n"
		"(1 kHz, HAL sim backend) and divebuddy-vision (at the scenario's vision period).\n"
		"\n"
		"  -S, --scenario FILE      scenario to run (config/scenarios/*.ini); required\n"
		"  -r, --robot FILE         robot description (default config/aqua.ini)\n"
		"  -l, --launch             start divebuddy-control and divebuddy-vision as children\n"
		"                           (with a fresh signing key) and judge the whole run\n"
		"      --control-config F   control configuration for --launch (default config/control.ini)\n"
		"      --bindir DIR         where the other programs are (default: beside this one)\n"
		"      --no-vision          run without a vision stack (control only)\n"
		"  -x, --speed N            N x real time; 0 = as fast as possible (default 0)\n"
		"  -d, --run-dir DIR        output folder (default build/run/sim)\n"
		"  -s, --socket PATH        lockstep socket (default RUN_DIR/sim.sock)\n"
		"  -t, --truth-log FILE     ground-truth CSV (default RUN_DIR/truth.csv)\n"
		"      --seed N             override the scenario's seed\n"
		"  -q, --quiet              no per-second status lines\n"
		"  -h, --help               this text\n"
		"\n"
		"Same scenario and seed give a bit-identical ground-truth log at any speed.\n"
		"Exit status: 0 the run went as the scenario expects, 1 it did not (or a runtime\n"
		"error), 2 usage or configuration error.\n");
}

bool parse_double(const char *s, double &out)
{
	char *end;
	errno = 0;
	out = std::strtod(s, &end);
	return end != s && !*end && !errno && std::isfinite(out);
}

int parse_args(int argc, char **argv, Options &o)
{
	enum { OPT_CONTROL_CONFIG = 1000, OPT_BINDIR, OPT_NO_VISION, OPT_SEED };
	static const option opts[] = {
		{"scenario", required_argument, nullptr, 'S'},
		{"robot", required_argument, nullptr, 'r'},
		{"launch", no_argument, nullptr, 'l'},
		{"control-config", required_argument, nullptr, OPT_CONTROL_CONFIG},
		{"bindir", required_argument, nullptr, OPT_BINDIR},
		{"no-vision", no_argument, nullptr, OPT_NO_VISION},
		{"speed", required_argument, nullptr, 'x'},
		{"run-dir", required_argument, nullptr, 'd'},
		{"socket", required_argument, nullptr, 's'},
		{"truth-log", required_argument, nullptr, 't'},
		{"seed", required_argument, nullptr, OPT_SEED},
		{"quiet", no_argument, nullptr, 'q'},
		{"help", no_argument, nullptr, 'h'},
		{nullptr, 0, nullptr, 0},
	};
	opterr = 0;
	int c;
	while ((c = getopt_long(argc, argv, ":S:r:lx:d:s:t:qh", opts, nullptr)) != -1) {
		switch (c) {
		case 'S': o.scenario = optarg; break;
		case 'r': o.robot = optarg; break;
		case 'l': o.launch = true; break;
		case OPT_CONTROL_CONFIG: o.control_config = optarg; break;
		case OPT_BINDIR: o.bindir = optarg; break;
		case OPT_NO_VISION: o.no_vision = true; break;
		case 'x':
			if (!parse_double(optarg, o.speed) || o.speed < 0 || o.speed > 1000) {
				std::fprintf(stderr, "divebuddy-sim: --speed '%s': expected a number in [0, 1000] (0 = as fast as possible)\n", optarg);
				return 2;
			}
			break;
		case 'd': o.run_dir = optarg; break;
		case 's': o.socket = optarg; break;
		case 't': o.truth = optarg; break;
		case OPT_SEED: {
			double v;
			if (!parse_double(optarg, v) || v < 0 || v > 2147483647 || v != std::floor(v)) {
				std::fprintf(stderr, "divebuddy-sim: --seed '%s': expected an integer in [0, 2147483647]\n", optarg);
				return 2;
			}
			o.seed = (long)v;
			break;
		}
		case 'q': o.quiet = true; break;
		case 'h': usage(stdout); std::exit(0);
		case ':':
			std::fprintf(stderr, "divebuddy-sim: option '%s' needs a value\n", argv[optind - 1]);
			usage(stderr);
			return 2;
		default:
			std::fprintf(stderr, "divebuddy-sim: unknown option '%s'\n", argv[optind - 1]);
			usage(stderr);
			return 2;
		}
	}
	if (optind < argc) {
		std::fprintf(stderr, "divebuddy-sim: unexpected argument '%s'\n", argv[optind]);
		usage(stderr);
		return 2;
	}
	if (o.scenario.empty()) {
		std::fprintf(stderr, "divebuddy-sim: --scenario FILE is required\n");
		usage(stderr);
		return 2;
	}
	return 0;
}

// mkdir -p: build/run/sim on a fresh clone.
bool mkdir_p(const std::string &dir)
{
	for (size_t i = 1; i <= dir.size(); i++)
		if (i == dir.size() || dir[i] == '/')
			if (mkdir(dir.substr(0, i).c_str(), 0755) && errno != EEXIST)
				return false;
	return true;
}

std::string exe_dir()
{
	char buf[4096];
	ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
	if (n <= 0)
		return ".";
	buf[n] = '\0';
	std::string p(buf);
	return p.substr(0, p.rfind('/'));
}

pid_t spawn(const std::vector<std::string> &args, std::string &err)
{
	std::vector<char *> argv;
	for (const auto &a : args)
		argv.push_back(const_cast<char *>(a.c_str()));
	argv.push_back(nullptr);
	pid_t pid;
	int rc = posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ);
	if (rc) {
		err = "cannot start " + args[0] + ": " + std::strerror(rc);
		return -1;
	}
	return pid;
}

// Wait for a child at most timeout_s, then kill it; returns its exit status (128+sig if killed).
int reap(pid_t pid, double timeout_s)
{
	if (pid <= 0)
		return 0;
	int st = 0;
	for (int i = 0; i < (int)(timeout_s * 100); i++) {
		if (waitpid(pid, &st, WNOHANG) == pid)
			return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
		usleep(10000);
	}
	kill(pid, SIGKILL);
	waitpid(pid, &st, 0);
	return 128 + SIGKILL;
}

double now_wall_s()
{
	timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

// Body -> world rotation of v by q (w x y z).
void rotate(const double q[4], const double v[3], double out[3])
{
	double w = q[0], x = q[1], y = q[2], z = q[3];
	double r[3][3] = {{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
			  {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
			  {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}};
	for (int i = 0; i < 3; i++)
		out[i] = r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2];
}

// The verdict's inputs, gathered every tick from ground truth.
struct Judge {
	double target_m, tol_m;
	double max_depth_m = 0, path_m = 0, forward_m = 0, final_depth_m = 0;
	double window_start_s = -1, best_window_s = 0, best_window_start_s = 0;
	double last_xy[2] = {0, 0};
	bool have_last = false;

	void add(double t_s, const BodyState &b, const double start[3])
	{
		double depth = -b.pos_m[2];
		max_depth_m = std::fmax(max_depth_m, depth);
		final_depth_m = depth;
		if (have_last)
			path_m += std::hypot(b.pos_m[0] - last_xy[0], b.pos_m[1] - last_xy[1]);
		last_xy[0] = b.pos_m[0];
		last_xy[1] = b.pos_m[1];
		have_last = true;
		forward_m = std::fmax(forward_m, b.pos_m[0] - start[0]);
		if (std::fabs(depth - target_m) <= tol_m) {
			if (window_start_s < 0)
				window_start_s = t_s;
			if (t_s - window_start_s > best_window_s) {
				best_window_s = t_s - window_start_s;
				best_window_start_s = window_start_s;
			}
		} else {
			window_start_s = -1;
		}
	}
};

} // namespace

int main(int argc, char **argv)
{
	Options o;
	if (int rc = parse_args(argc, argv, o))
		return rc;
	Scenario sc;
	std::string err;
	if (!scenario_load(o.scenario, sc, err)) {
		std::fprintf(stderr, "divebuddy-sim: %s\n", err.c_str());
		return 2;
	}
	if (o.seed >= 0)
		sc.seed = (int)o.seed;
	db_robot robot;
	char rerr[DB_ROBOT_ERR_LEN];
	if (db_robot_load(o.robot.c_str(), &robot, rerr)) {
		std::fprintf(stderr, "divebuddy-sim: %s\n", rerr);
		return 2;
	}
	bool want_vision = !o.no_vision;
	if (o.launch && want_vision && access(sc.mission, R_OK)) {
		std::fprintf(stderr, "divebuddy-sim: %s: [vision] mission: cannot read '%s': %s\n",
			     o.scenario.c_str(), sc.mission, std::strerror(errno));
		return 2;
	}
	if (!mkdir_p(o.run_dir)) {
		std::fprintf(stderr, "divebuddy-sim: --run-dir %s: %s\n", o.run_dir.c_str(), std::strerror(errno));
		return 2;
	}
	if (o.socket.empty())
		o.socket = o.run_dir + "/sim.sock";
	if (o.truth.empty())
		o.truth = o.run_dir + "/truth.csv";
	if (o.bindir.empty())
		o.bindir = exe_dir();

	std::signal(SIGINT, on_signal);
	std::signal(SIGTERM, on_signal);
	std::signal(SIGPIPE, SIG_IGN);

	const uint32_t vision_period_us = (uint32_t)std::lround(sc.vision_period_s * 1e6);
	Lockstep ls;
	if (!ls.open(o.socket, (uint64_t)sc.seed, vision_period_us, err)) {
		std::fprintf(stderr, "divebuddy-sim: %s\n", err.c_str());
		return 1;
	}

	pid_t control_pid = -1, vision_pid = -1;
	if (o.launch) {
		std::string key = o.run_dir + "/signing.key";
		unlink(key.c_str());
		char kerr[DB_MAV_ERR_LEN];
		if (db_mav_key_create(key.c_str(), kerr)) {
			std::fprintf(stderr, "divebuddy-sim: %s\n", kerr);
			return 1;
		}
		control_pid = spawn({o.bindir + "/divebuddy-control", "--config", o.control_config, "--robot", o.robot,
				     "--backend", "sim", "--sim-socket", o.socket, "--key", key, "--quiet"},
				    err);
		if (control_pid > 0 && want_vision)
			vision_pid = spawn({o.bindir + "/divebuddy-vision", "--lockstep", o.socket, "--mission",
					    sc.mission, "--key", key},
					   err);
		if (control_pid < 0 || (want_vision && vision_pid < 0)) {
			std::fprintf(stderr, "divebuddy-sim: %s\n", err.c_str());
			if (control_pid > 0)
				kill(control_pid, SIGTERM), reap(control_pid, 2);
			return 1;
		}
	}
	if (!ls.accept(true, want_vision, 20, err)) {
		std::fprintf(stderr, "divebuddy-sim: %s\n", err.c_str());
		ls.end(-ETIMEDOUT);
		reap(control_pid, 2);
		reap(vision_pid, 2);
		return 1;
	}

	World world;
	world.water.density_kg_m3 = sc.water_density_kg_m3;
	world.deep_depth_m = world.shallow_depth_m = sc.pool_depth_m;
	Physics phys(robot, world);
	phys.reset(sc.start_pos_m, sc.start_yaw_deg * M_PI / 180);
	Sensors sensors(robot, world, (uint64_t)sc.seed);
	sensors.update(0, phys);

	FILE *truth = std::fopen(o.truth.c_str(), "w");
	if (!truth) {
		std::fprintf(stderr, "divebuddy-sim: %s: %s\n", o.truth.c_str(), std::strerror(errno));
		ls.end(-EIO);
		return 1;
	}
	std::fprintf(truth, "t_s,x_m,y_m,z_m,qw,qx,qy,qz,vx_m_s,vy_m_s,vz_m_s");
	for (unsigned i = 0; i < DB_LEGS; i++)
		std::fprintf(truth, ",leg_%s_rad", db_leg_name(i));
	std::fprintf(truth, "\n");
	const uint64_t truth_period_us = (uint64_t)std::llround(1e6 / sc.truth_rate_hz);

	Judge judge{sc.expect_depth_m, sc.expect_depth_tolerance_m};
	LegCommand legs[DB_LEGS];
	uint64_t t_us = 0, end_us = (uint64_t)(sc.max_time_s * 1e6);
	bool mission_finished = false, timed_out = true;
	int mission_status = -1;
	double wall0 = now_wall_s();
	int exit_code = 0;
	const double lat0_deg = 13.19, lon0_deg = -59.64; // reference point: Barbados, Aqua's field trials

	while (!g_stop) {
		// 1. The vision stack, when its step is due: it sees telemetry up to now, and its
		//    commands reach the control stack with the next STEP.
		if (ls.has_vision() && t_us % vision_period_us == 0 && !mission_finished) {
			VisionResult vr;
			if (!ls.vision_exchange(t_us, 0, vr, err)) {
				std::fprintf(stderr, "divebuddy-sim: %s\n", err.c_str());
				exit_code = 1;
				break;
			}
			if (vr.finished) {
				mission_finished = true;
				mission_status = vr.exit_status;
				uint64_t grace = t_us + (uint64_t)(sc.end_grace_s * 1e6);
				if (grace < end_us)
					end_us = grace;
			}
		}
		// 2. The control stack: sensors at t, its outputs back.
		sim_wire_step step{};
		step.time_us = t_us;
		step.imu = sensors.imu();
		step.imu_status = sensors.imu_ready() ? 0 : -EAGAIN;
		step.depth = sensors.depth();
		step.depth_status = sensors.depth_ready() ? 0 : -EAGAIN;
		for (unsigned i = 0; i < DB_LEGS; i++) {
			LegState l = phys.leg(i);
			step.motor[i].angle_rad = l.angle_rad;
			step.motor[i].velocity_rad_s = l.velocity_rad_s;
			step.motor[i].current_a = 0;       // the motor model arrives with the simulator issue
			step.motor[i].temperature_c = 25;
			step.motor[i].status = legs[i].enabled ? HAL_MOTOR_ENABLED : HAL_MOTOR_DISABLED;
			step.motor[i].timestamp_us = t_us;
		}
		BodyState b = phys.body();
		// GPS antenna on the top plate: a fix only while the hull top is out of the water.
		if (b.pos_m[2] + 0.5 * robot.size_m[2] > 0) {
			step.gps.fix = HAL_GPS_FIX_3D;
			step.gps.lat_deg = lat0_deg + b.pos_m[0] / 111320.0;
			step.gps.lon_deg = lon0_deg - b.pos_m[1] / (111320.0 * std::cos(lat0_deg * M_PI / 180));
			step.gps.hdop = 1.2;
			step.gps.timestamp_us = t_us;
		}
		step.battery_v = 16.8;
		ActResult act;
		if (!ls.control_exchange(step, act, err)) {
			std::fprintf(stderr, "divebuddy-sim: %s\n", err.c_str());
			exit_code = o.launch ? 1 : 0; // without --launch a client leaving ends the run
			timed_out = false;
			break;
		}
		for (const auto &line : act.console)
			std::printf("[control] %7.2f s  %s\n", t_us * 1e-6, line.c_str());
		for (unsigned i = 0; i < DB_LEGS; i++) {
			legs[i].enabled = act.act.motor_enable[i];
			legs[i].angle_rad = act.act.motor[i].angle_rad;
			legs[i].velocity_ff_rad_s = act.act.motor[i].velocity_ff_rad_s;
			legs[i].torque_limit_n_m = act.act.motor[i].torque_limit_n_m;
		}

		// 3. Physics and sensors to t + 1 ms.
		phys.step(SIM_WIRE_TICK_US * 1e-6, legs);
		t_us += SIM_WIRE_TICK_US;
		sensors.update(t_us, phys);
		b = phys.body();
		judge.add(t_us * 1e-6, b, sc.start_pos_m);

		if (t_us % truth_period_us == 0) {
			std::fprintf(truth, "%.3f,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g",
				     t_us * 1e-6, b.pos_m[0], b.pos_m[1], b.pos_m[2], b.quat_wxyz[0], b.quat_wxyz[1],
				     b.quat_wxyz[2], b.quat_wxyz[3], b.vel_m_s[0], b.vel_m_s[1], b.vel_m_s[2]);
			for (unsigned i = 0; i < DB_LEGS; i++)
				std::fprintf(truth, ",%.17g", phys.leg(i).angle_rad);
			std::fprintf(truth, "\n");
		}
		if (!o.quiet && t_us % 1000000 == 0) {
			double fwd[3] = {1, 0, 0}, up[3] = {0, 0, 1}, f[3], u[3];
			rotate(b.quat_wxyz, fwd, f);
			rotate(b.quat_wxyz, up, u);
			double pitch = std::atan2(f[2], std::hypot(f[0], f[1])) * 180 / M_PI;
			double roll = std::atan2(-u[1], u[2]) * 180 / M_PI;
			std::printf("[sim]     %7.2f s  depth %5.2f m  x %6.2f m  y %6.2f m  speed %4.2f m/s  "
				    "pitch %5.1f deg  roll %5.1f deg\n",
				    t_us * 1e-6, -b.pos_m[2], b.pos_m[0], b.pos_m[1],
				    std::hypot(b.vel_m_s[0], b.vel_m_s[1]), pitch, roll);
			std::fflush(stdout);
		}
		if (o.speed > 0) {
			double ahead = t_us * 1e-6 / o.speed - (now_wall_s() - wall0);
			if (ahead > 0.002)
				usleep((useconds_t)(ahead * 1e6));
		}
		if (t_us >= end_us) {
			timed_out = !mission_finished && want_vision;
			break;
		}
	}
	std::fclose(truth);
	ls.end(g_stop ? -EINTR : 0);
	int control_rc = reap(control_pid, 5);
	int vision_rc = reap(vision_pid, 5);
	double wall = now_wall_s() - wall0;

	std::printf("[sim] summary: %s, %.1f s simulated in %.1f s (x%.0f), max depth %.2f m, distance %.2f m "
		    "(forward %.2f m), final depth %.2f m\n",
		    sc.name, t_us * 1e-6, wall, wall > 0 ? t_us * 1e-6 / wall : 0, judge.max_depth_m,
		    judge.path_m, judge.forward_m, judge.final_depth_m);
	if (g_stop) {
		std::printf("[sim] interrupted\n");
		return 1;
	}
	if (!o.launch)
		return exit_code;

	bool ok = exit_code == 0;
	auto check = [&](bool pass, const std::string &what) {
		std::printf("[sim] check %-52s %s\n", what.c_str(), pass ? "ok" : "FAILED");
		ok = ok && pass;
	};
	char buf[160];
	std::snprintf(buf, sizeof buf, "depth %.2f +/- %.2f m held %.1f s (held %.1f s from %.1f s)",
		      sc.expect_depth_m, sc.expect_depth_tolerance_m, sc.expect_settle_s, judge.best_window_s,
		      judge.best_window_start_s);
	check(judge.best_window_s >= sc.expect_settle_s, buf);
	std::snprintf(buf, sizeof buf, "forward >= %.2f m (%.2f m)", sc.expect_min_forward_m, judge.forward_m);
	check(judge.forward_m >= sc.expect_min_forward_m, buf);
	std::snprintf(buf, sizeof buf, "surfaced: final depth <= %.2f m (%.2f m)", sc.expect_surface_depth_m,
		      judge.final_depth_m);
	check(judge.final_depth_m <= sc.expect_surface_depth_m, buf);
	if (want_vision) {
		check(mission_finished && mission_status == 0 && !timed_out,
		      mission_finished ? "vision mission completed" : "vision mission completed (timed out)");
		std::snprintf(buf, sizeof buf, "vision stack exited cleanly (status %d)", vision_rc);
		check(vision_rc == 0, buf);
	}
	std::snprintf(buf, sizeof buf, "control stack exited cleanly (status %d)", control_rc);
	check(control_rc == 0, buf);
	std::printf("[sim] %s (relayed %" PRIu64 " datagrams to control, %" PRIu64 " to vision; truth log %s)\n",
		    ok ? "PASS" : "FAIL", ls.relayed_to_control(), ls.relayed_to_vision(), o.truth.c_str());
	return ok ? 0 : 1;
}
