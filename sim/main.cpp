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
#include <memory>
#include <sched.h>
#include <spawn.h>
#include <string>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

#include "camera.h"
#include "db_frame_ring.h"
#include "db_mav.h"
#include "db_robot.h"
#include "hil_devices.h"
#include "lockstep.h"
#include "faults.h"
#include "oled_png.h"
#include "physics.h"
#include "recorder.h"
#include "render.h"
#include "scenario.h"
#include "sensor_config.h"
#include "sensors.h"
#include "truth_log.h"

extern char **environ;

namespace {

using namespace db::sim;

volatile sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

struct Options {
	std::string scenario, robot = "config/aqua.ini", control_config = "config/control.ini";
	std::string run_dir = "build/run/sim", socket, truth, bindir, camera, frame_ring;
	bool launch = false, no_vision = false, no_camera = false, record = false, quiet = false;
	bool control_config_given = false;
	std::string emulate_drives, emulate_devices, drive_faults; // HIL: play the hardware only
	double for_s = 0;
	double speed = 0;
	long seed = -1;
	int cpu = -1; // -1: the CPU we start on; -2: any (no pinning)
};

void usage(FILE *f)
{
	std::fprintf(f,
		"usage: divebuddy-sim --scenario FILE [options]\n"
		"The simulated Aqua robot: ODE physics, sensors, faults and a rendered underwater camera,\n"
		"in lockstep with divebuddy-control (1 kHz, HAL sim backend) and divebuddy-vision (at\n"
		"each camera frame, or at the scenario's vision period without a camera).\n"
		"\n"
		"  -S, --scenario FILE      scenario to run (config/scenarios/*.ini); required\n"
		"  -r, --robot FILE         robot description (default config/aqua.ini)\n"
		"  -l, --launch             start divebuddy-control and divebuddy-vision as children\n"
		"                           (with a fresh signing key) and judge the whole run\n"
		"      --control-config F   control configuration for --launch (default config/control.ini)\n"
		"      --bindir DIR         where the other programs are (default: beside this one)\n"
		"      --no-vision          run without a vision stack (control only)\n"
		"      --camera FILE        camera model (config/cameras/*.ini), overriding the scenario's\n"
		"      --no-camera          render nothing, whatever the scenario says\n"
		"      --record             write RUN_DIR/camera.avi and RUN_DIR/camera_truth.txt\n"
		"      --frame-ring NAME    shared-memory name of the live frame ring (default\n"
		"                           /divebuddy-frames-PID); readers: divebuddy-framegrab\n"
		"  -x, --speed N            N x real time; 0 = as fast as possible (default 0)\n"
		"      --cpu N|any          run the simulator and its children on CPU N (default: the\n"
		"                           one it starts on; the lockstep runs one process at a time,\n"
		"                           and a wake-up on another CPU costs more than a step)\n"
		"  -d, --run-dir DIR        output folder (default build/run/sim)\n"
		"  -s, --socket PATH        lockstep socket (default RUN_DIR/sim.sock)\n"
		"  -t, --truth-log FILE     ground-truth CSV (default RUN_DIR/truth.csv)\n"
		"      --seed N             override the scenario's seed\n"
		"  -q, --quiet              no per-second status lines\n"
		"      --emulate-drives IF  play the six CiA 402 leg drives on CAN interface IF (HIL: vcan0)\n"
		"                           for --for S seconds (0: until a signal); with --scenario the\n"
		"                           scenario's physics in real time behind every emulated device\n"
		"                           (truth.csv in RUN_DIR), without it ideal followers\n"
		"      --drive-faults LIST  with --emulate-*: 'T KIND [LEG],...': heartbeat_stop | fault |\n"
		"                           silent | corrupt | out_of_range | garbage LEG (0..5), or\n"
		"                           imu_garbage | imu_stall | imu_resume | gps_lost | gps_resume\n"
		"      --emulate-devices D  play the IMU, the console and the NMEA GPS on ptys D/imu,\n"
		"                           D/console and D/gps (for gpsd), the\n"
		"                           MS5837 and SSD1306 behind D/i2c.sock (hardware.ini: bus =\n"
		"                           sim:D/i2c.sock), without --scenario a level robot at rest; the\n"
		"                           console's lines are printed as [control] T LINE, the OLED\n"
		"                           saved to D/oled.png\n"
		"  -h, --help               this text\n"
		"\n"
		"Scenario file (INI; docs/simulator.md has every key):\n"
		"  [scenario] name seed max_time_s        [start] position_m attitude_deg\n"
		"  [world] type = pool | open_water | beach, geometry, water_density_kg_m3, current_m_s,\n"
		"          surge_*, attenuation_bgr_per_m, turbidity_per_m, backscatter_bgr, caustics\n"
		"  [vision] mission period_s              [camera] model record      [sensors] file\n"
		"  [control] config (its control configuration)   [gcs] heartbeat_until_s (a ground station)\n"
		"  [diver] [diver2] [diver3] kick_hz kick_amplitude_deg gait suit_bgr fin_bgr,\n"
		"          waypoint = t x y z [yaw_deg] (repeated)\n"
		"  [light] key = t factor (daylight x surface_light; repeated)   [glare] (surface glints, sun shafts)\n"
		"  [cards] show = t duration DICTIONARY id [size_m] (repeated)\n"
		"  [targets] target = name sphere|board x y z radius COLOUR (repeated)\n"
		"  [faults] fault = t KIND [leg=FL..HR] [for=S] [value=V] (repeated); KIND is one of\n"
		"          drive_dead drive_stuck drive_overheat encoder_glitch imu_frozen imu_nan\n"
		"          imu_garbage pressure_stuck pressure_out_of_range leak battery_sag link_cut\n"
		"          vision_kill kill_switch capsize control_stall\n"
		"  [log] truth_rate_hz   [run] end_grace_s\n"
		"  [expect] depth_m depth_tolerance_m settle_s min_forward_m surface_depth_m\n"
		"           max_depth_m min_walk_m mission min_frames surfaced_within_s, console = BY_S TEXT\n"
		"\n"
		"Outputs in RUN_DIR: truth.csv (ground truth), events.log (faults, checks), oled.png,\n"
		"blackbox.dbb (the control stack's black box, with --launch; divebuddy-blackbox reads it), with\n"
		"--record or [camera] record: camera.avi and camera_truth.txt (per-frame ground truth).\n"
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
	enum { OPT_CONTROL_CONFIG = 1000, OPT_BINDIR, OPT_NO_VISION, OPT_SEED, OPT_CAMERA, OPT_NO_CAMERA,
	       OPT_RECORD, OPT_FRAME_RING, OPT_CPU, OPT_EMULATE_DRIVES, OPT_DRIVE_FAULTS, OPT_FOR, OPT_EMULATE_DEVICES };
	static const option opts[] = {
		{"scenario", required_argument, nullptr, 'S'},
		{"robot", required_argument, nullptr, 'r'},
		{"launch", no_argument, nullptr, 'l'},
		{"control-config", required_argument, nullptr, OPT_CONTROL_CONFIG},
		{"bindir", required_argument, nullptr, OPT_BINDIR},
		{"no-vision", no_argument, nullptr, OPT_NO_VISION},
		{"camera", required_argument, nullptr, OPT_CAMERA},
		{"no-camera", no_argument, nullptr, OPT_NO_CAMERA},
		{"record", no_argument, nullptr, OPT_RECORD},
		{"frame-ring", required_argument, nullptr, OPT_FRAME_RING},
		{"cpu", required_argument, nullptr, OPT_CPU},
		{"emulate-drives", required_argument, nullptr, OPT_EMULATE_DRIVES},
		{"emulate-devices", required_argument, nullptr, OPT_EMULATE_DEVICES},
		{"drive-faults", required_argument, nullptr, OPT_DRIVE_FAULTS},
		{"for", required_argument, nullptr, OPT_FOR},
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
		case OPT_CONTROL_CONFIG:
			o.control_config = optarg;
			o.control_config_given = true;
			break;
		case OPT_BINDIR: o.bindir = optarg; break;
		case OPT_NO_VISION: o.no_vision = true; break;
		case OPT_CAMERA: o.camera = optarg; break;
		case OPT_NO_CAMERA: o.no_camera = true; break;
		case OPT_RECORD: o.record = true; break;
		case OPT_EMULATE_DRIVES: o.emulate_drives = optarg; break;
		case OPT_EMULATE_DEVICES: o.emulate_devices = optarg; break;
		case OPT_DRIVE_FAULTS: o.drive_faults = optarg; break;
		case OPT_FOR:
			if (!parse_double(optarg, o.for_s) || o.for_s < 0 || o.for_s > 86400) {
				std::fprintf(stderr, "divebuddy-sim: --for '%s': expected seconds in [0, 86400]\n", optarg);
				return 2;
			}
			break;
		case OPT_CPU: {
			double v;
			if (!std::strcmp(optarg, "any")) {
				o.cpu = -2;
			} else if (parse_double(optarg, v) && v >= 0 && v < CPU_SETSIZE && v == std::floor(v)) {
				o.cpu = (int)v;
			} else {
				std::fprintf(stderr, "divebuddy-sim: --cpu '%s': expected a CPU number or 'any'\n", optarg);
				return 2;
			}
			break;
		}
		case OPT_FRAME_RING:
			if (optarg[0] != '/' || std::strchr(optarg + 1, '/') || std::strlen(optarg) >= DB_FRAME_RING_NAME_MAX) {
				std::fprintf(stderr, "divebuddy-sim: --frame-ring '%s': expected '/name' (one component, < %d characters)\n",
					     optarg, DB_FRAME_RING_NAME_MAX);
				return 2;
			}
			o.frame_ring = optarg;
			break;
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
			// optopt: the letter for a short option (argv[optind - 1] may be a cluster like -qs);
			// 0 for a long one, which argv[optind - 1] then names.
			if (optopt > 0 && optopt < OPT_CONTROL_CONFIG)
				std::fprintf(stderr, "divebuddy-sim: option '-%c' needs a value\n", optopt);
			else
				std::fprintf(stderr, "divebuddy-sim: option '%s' needs a value\n", argv[optind - 1]);
			usage(stderr);
			return 2;
		default:
			if (optopt > 0 && optopt < OPT_CONTROL_CONFIG)
				std::fprintf(stderr, "divebuddy-sim: unknown option '-%c'\n", optopt);
			else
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
	if (!o.emulate_drives.empty() || !o.emulate_devices.empty())
		return 0; /* the hardware: a scenario is optional (main runs it) */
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

// "exited with status 3", "was killed by signal 9" (waitpid's st).
std::string exit_text(int st)
{
	return WIFEXITED(st) ? "exited with status " + std::to_string(WEXITSTATUS(st))
			     : "was killed by signal " + std::to_string(WTERMSIG(st));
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
	double max_depth_m = 0, path_m = 0, walk_m = 0, forward_m = 0, final_depth_m = 0;
	double window_start_s = -1, best_window_s = 0, best_window_start_s = 0;
	double last_xy[2] = {0, 0};
	bool have_last = false;

	void add(double t_s, const BodyState &b, const double start[3], bool on_ground)
	{
		double depth = -b.pos_m[2];
		max_depth_m = std::fmax(max_depth_m, depth);
		final_depth_m = depth;
		if (have_last) {
			double step = std::hypot(b.pos_m[0] - last_xy[0], b.pos_m[1] - last_xy[1]);
			path_m += step;
			if (on_ground)
				walk_m += step;
		}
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

// The time of camera frame k (k = 0, 1, ...), on the 1 ms tick grid.
uint64_t frame_time_us(uint64_t k, double fps)
{
	return (uint64_t)std::floor(k * 1000.0 / fps + 1e-9) * 1000;
}

// Everything the camera needs: model, renderer, ring, optional recording.
struct Camera {
	CameraModel model;
	std::unique_ptr<Renderer> renderer;
	db_frame_ring ring DB_FRAME_RING_CLOSED;
	FrameRecorder recorder;
	bool recording = false;
	FrameTruth truth;
	uint64_t count = 0, next_index = 0, sent = 0, seen_ok = 0, seen_bad = 0;
	uint64_t last_checksum = 0;
	double render_s = 0;
	~Camera()
	{
		if (recording)
			recorder.close();
		if (ring.base)
			db_frame_ring_close(&ring);
	}
};

} // namespace

int main(int argc, char **argv)
{
	Options o;
	if (int rc = parse_args(argc, argv, o))
		return rc;
	const bool hil = !o.emulate_drives.empty() || !o.emulate_devices.empty();
	HilEmulation h; // the hardware (HIL), when asked for
	h.can_iface = o.emulate_drives;
	h.device_dir = o.emulate_devices;
	h.seconds = o.for_s;
	h.drive_faults = o.drive_faults;
	h.quiet = o.quiet;
	if (hil && o.scenario.empty()) // the hardware alone, a robot at rest
		return hil_emulate(h);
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
	SensorConfig scfg;
	if (!sensor_config_load(sc.sensors, robot, scfg, err)) {
		std::fprintf(stderr, "divebuddy-sim: %s\n", err.c_str());
		return 2;
	}
	if (hil) { // the hardware with the scenario's physics behind it
		if (!mkdir_p(o.run_dir)) {
			std::fprintf(stderr, "divebuddy-sim: --run-dir %s: %s\n", o.run_dir.c_str(), std::strerror(errno));
			return 2;
		}
		h.scenario = &sc;
		h.robot = &robot;
		h.sensor_config = &scfg;
		h.run_dir = o.run_dir;
		return hil_emulate(h);
	}
	bool want_vision = !o.no_vision && !sc.mission.empty();
	if (o.launch && want_vision && access(sc.mission.c_str(), R_OK)) {
		std::fprintf(stderr, "divebuddy-sim: %s: [vision] mission: cannot read '%s': %s\n",
			     o.scenario.c_str(), sc.mission.c_str(), std::strerror(errno));
		return 2;
	}
	Camera cam;
	std::string camera_file = o.no_camera ? "" : !o.camera.empty() ? o.camera : sc.camera;
	if (!camera_file.empty() && !camera_load(camera_file, cam.model, err)) {
		std::fprintf(stderr, "divebuddy-sim: %s\n", err.c_str());
		return 2;
	}
	if (o.record && camera_file.empty()) {
		std::fprintf(stderr, o.no_camera ? "divebuddy-sim: --record needs a camera, and --no-camera turns it off\n"
						 : "divebuddy-sim: --record needs a camera (the scenario has none: give --camera FILE)\n");
		return 2;
	}
	if (!mkdir_p(o.run_dir)) {
		std::fprintf(stderr, "divebuddy-sim: --run-dir %s: %s\n", o.run_dir.c_str(), std::strerror(errno));
		return 2;
	}
	if (o.socket.empty() && o.run_dir.size() + 9 > Lockstep::max_socket_path()) {
		std::fprintf(stderr, "divebuddy-sim: --socket: the default %s/sim.sock is longer than %zu characters: "
				     "give a shorter --socket PATH or --run-dir\n", o.run_dir.c_str(), Lockstep::max_socket_path());
		return 2;
	}
	if (o.socket.size() > Lockstep::max_socket_path()) {
		std::fprintf(stderr, "divebuddy-sim: --socket '%s': longer than %zu characters (a Unix socket path)\n",
			     o.socket.c_str(), Lockstep::max_socket_path());
		return 2;
	}
	if (o.socket.empty())
		o.socket = o.run_dir + "/sim.sock";
	if (o.truth.empty())
		o.truth = o.run_dir + "/truth.csv";
	if (o.bindir.empty())
		o.bindir = exe_dir();

	// One CPU for the whole lockstep (children inherit it): the processes run strictly one after
	// another, and on this class of VM a cross-CPU wake-up costs about 30 us, ten physics steps.
	if (o.cpu != -2) {
		int cpu = o.cpu >= 0 ? o.cpu : sched_getcpu();
		cpu_set_t set;
		CPU_ZERO(&set);
		CPU_SET(cpu < 0 ? 0 : cpu, &set);
		if (sched_setaffinity(0, sizeof set, &set) && o.cpu >= 0) {
			std::fprintf(stderr, "divebuddy-sim: --cpu %d: %s\n", o.cpu, std::strerror(errno));
			return 2;
		}
	}

	std::signal(SIGINT, on_signal);
	std::signal(SIGTERM, on_signal);
	std::signal(SIGPIPE, SIG_IGN);

	// The logs first: a run that cannot write its results should not start its clients.
	struct FileCloser {
		void operator()(FILE *f) const { std::fclose(f); }
	};
	using File = std::unique_ptr<FILE, FileCloser>;
	const std::string events_path = o.run_dir + "/events.log";
	File truth_file(std::fopen(o.truth.c_str(), "w"));
	if (!truth_file) {
		std::fprintf(stderr, "divebuddy-sim: --truth-log %s: %s\n", o.truth.c_str(), std::strerror(errno));
		return 2;
	}
	File events_file(std::fopen(events_path.c_str(), "w"));
	if (!events_file) {
		std::fprintf(stderr, "divebuddy-sim: %s: %s\n", events_path.c_str(), std::strerror(errno));
		return 2;
	}
	FILE *const truth = truth_file.get(), *const events = events_file.get();

	const World &world = sc.world;
	Physics phys(robot, world);
	double q0[4];
	scenario_start_quat(sc, q0);
	phys.reset_pose(sc.start_pos_m, q0);
	Sensors sensors(robot, world, scfg, (uint64_t)sc.seed);
	FaultSchedule faults(sc.faults);

	if (!camera_file.empty()) {
		cam.renderer = std::make_unique<Renderer>(cam.model, world, sc.scene, (uint64_t)sc.seed);
		std::string name = o.frame_ring.empty() ? "/divebuddy-frames-" + std::to_string(getpid()) : o.frame_ring;
		char ferr[DB_FRAME_RING_ERR_LEN];
		if (db_frame_ring_create(&cam.ring, name.c_str(), (uint32_t)cam.model.width, (uint32_t)cam.model.height, ferr)) {
			std::fprintf(stderr, "divebuddy-sim: %s\n", ferr);
			return 1;
		}
		if (o.record || sc.record) {
			if (!cam.recorder.open(o.run_dir + "/camera.avi", o.run_dir + "/camera_truth.txt", cam.model, err)) {
				std::fprintf(stderr, "divebuddy-sim: %s\n", err.c_str());
				return 1;
			}
			cam.recording = true;
		}
	}

	const uint32_t vision_period_us = (uint32_t)std::lround(sc.vision_period_s * 1e6);
	Lockstep ls;
	if (cam.ring.base)
		ls.set_frame_ring(cam.ring.name);
	if (!ls.open(o.socket, (uint64_t)sc.seed, vision_period_us, err)) {
		std::fprintf(stderr, "divebuddy-sim: %s\n", err.c_str());
		return 1;
	}

	pid_t control_pid = -1, vision_pid = -1;
	db_mav gcs{};
	bool have_gcs = false; // a simulated ground station ([gcs] heartbeat_until_s)
	if (o.launch) {
		std::string key = o.run_dir + "/signing.key";
		unlink(key.c_str());
		unlink((o.run_dir + "/blackbox.dbb").c_str()); /* the black box never overwrites: a fresh run */
		char kerr[DB_MAV_ERR_LEN];
		if (db_mav_key_create(key.c_str(), kerr)) {
			std::fprintf(stderr, "divebuddy-sim: %s\n", kerr);
			return 1;
		}
		if (sc.gcs_heartbeat_until_s >= 0) {
			uint8_t kb[DB_MAV_KEY_BYTES];
			timespec wall;
			clock_gettime(CLOCK_REALTIME, &wall);
			if (db_mav_key_load(key.c_str(), kb, kerr) ||
			    db_mav_init(&gcs, DB_MAV_SYSID_GCS, MAV_COMP_ID_MISSIONPLANNER, 9, kb, false,
					(uint64_t)wall.tv_sec * 1000000u + (uint64_t)wall.tv_nsec / 1000)) {
				std::fprintf(stderr, "divebuddy-sim: simulated ground station: %s\n", kerr);
				return 1;
			}
			have_gcs = true;
		}
		if (!o.control_config_given && !sc.control_config.empty())
			o.control_config = sc.control_config; /* the scenario's own, unless overridden */
		control_pid = spawn({o.bindir + "/divebuddy-control", "--config", o.control_config, "--robot", o.robot,
				     "--backend", "sim", "--sim-socket", o.socket, "--key", key, "--quiet",
				     "--blackbox", o.run_dir + "/blackbox.dbb"},
				    err);
		if (control_pid > 0 && want_vision)
			vision_pid = spawn({o.bindir + "/divebuddy-vision", "--lockstep", o.socket, "--mission",
					    sc.mission, "--key", key, "--media", o.run_dir + "/missions"},
					   err);
		if (control_pid < 0 || (want_vision && vision_pid < 0)) {
			std::fprintf(stderr, "divebuddy-sim: %s\n", err.c_str());
			if (control_pid > 0)
				kill(control_pid, SIGTERM), reap(control_pid, 2);
			return 1;
		}
	}
	// Waiting for the clients ends at Ctrl-C / SIGTERM, and when a child we launched dies
	// (a bad configuration, a missing library): its status is the news, not a timeout.
	auto abort_wait = [&](std::string &why) {
		if (g_stop) {
			why = "interrupted while waiting for the control and vision stacks";
			return true;
		}
		for (pid_t *pid : {&control_pid, &vision_pid}) {
			int st;
			if (*pid > 0 && waitpid(*pid, &st, WNOHANG) == *pid) {
				why = std::string(pid == &control_pid ? "divebuddy-control" : "divebuddy-vision") + " " +
				      exit_text(st) + " before it connected";
				*pid = -1;
				return true;
			}
		}
		return false;
	};
	if (!ls.accept(true, want_vision, 20, abort_wait, err)) {
		std::fprintf(stderr, "divebuddy-sim: %s\n", err.c_str());
		ls.end(g_stop ? -EINTR : -ETIMEDOUT);
		for (pid_t pid : {control_pid, vision_pid})
			if (pid > 0)
				kill(pid, SIGTERM);
		reap(control_pid, 2);
		reap(vision_pid, 2);
		return 1;
	}
	truth_log_header(truth);
	const uint64_t truth_period_us = (uint64_t)std::llround(1e6 / sc.truth_rate_hz);
	auto event = [&](uint64_t t_us, const std::string &what) {
		std::fprintf(events, "%.3f %s\n", t_us * 1e-6, what.c_str());
		if (!o.quiet)
			std::printf("[sim]     %7.2f s  %s\n", t_us * 1e-6, what.c_str());
	};

	faults.apply(0, phys, sensors);
	sensors.update(0, phys);
	Judge judge{sc.expect.depth_m, sc.expect.depth_tolerance_m};
	uint8_t oled_fb[HAL_DISPLAY_FB_BYTES] = {0};
	uint64_t oled_frames = 0, oled_saved_us = UINT64_MAX;
	// For the failsafe checks: when each expected console text first appeared, and when the
	// robot reached the surface after the first fault.
	std::vector<double> console_seen_s(sc.expect.console.size(), -1);
	double first_fault_s = -1, surfaced_after_fault_s = -1;
	for (const Fault &f : sc.faults)
		if (first_fault_s < 0 || f.t_s < first_fault_s)
			first_fault_s = f.t_s;
	LegCommand legs[DB_LEGS];
	uint64_t t_us = 0, end_us = (uint64_t)(sc.max_time_s * 1e6);
	bool mission_finished = false, timed_out = true, vision_killed = false;
	int mission_status = -1;
	double wall0 = now_wall_s();
	int exit_code = 0;

	while (!g_stop) {
		// 0. Faults (switched at the end of the last tick, before the sensors sampled): what they
		//    do to the links between the stacks.
		ls.set_link_cut(faults.link_cut(t_us));
		if (faults.vision_kill_due(t_us) && ls.has_vision()) {
			if (vision_pid > 0) {
				kill(vision_pid, SIGKILL);
				reap(vision_pid, 5);
				vision_pid = -1;
			}
			ls.drop_vision();
			vision_killed = true;
		}
		for (const std::string &e : faults.take_events())
			event(t_us, e.substr(e.find(" s ") == std::string::npos ? 0 : e.find(" s ") + 3));

		// A simulated ground station's heartbeat, once a second while it is on.
		if (have_gcs && t_us % 1000000 == 0 && t_us * 1e-6 <= sc.gcs_heartbeat_until_s) {
			uint8_t hb[MAVLINK_MAX_PACKET_LEN];
			db_mav_tick(&gcs, t_us);
			uint16_t n = db_mav_heartbeat(&gcs, MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, 0, 0, MAV_STATE_ACTIVE, hb);
			ls.inject_to_control(hb, n);
		}

		// 1. The camera, when a frame is due: rendered from ground truth at t, into the ring.
		uint64_t frame = 0;
		if (cam.renderer && t_us == frame_time_us(cam.next_index, cam.model.fps)) {
			double w0 = now_wall_s();
			cam.next_index++;
			frame = ++cam.count;
			uint8_t *px = db_frame_ring_begin(&cam.ring, frame);
			cv::Mat slot(cam.model.height, cam.model.width, CV_8UC3, px, (size_t)cam.ring.stride);
			cv::Mat out = slot; // rendered in place, straight into shared memory
			cam.renderer->render(t_us * 1e-6, camera_pose(cam.model, phys.body()), out, cam.truth);
			cam.truth.frame = frame; // the ring's number: the recording, VSTEP and framegrab agree
			if (out.data != slot.data)
				out.copyTo(slot);
			db_frame_ring_commit(&cam.ring, frame, t_us);
			cam.last_checksum = cam.ring.h->slot[frame % DB_FRAME_RING_SLOTS].checksum;
			if (cam.recording)
				cam.recorder.write(slot, cam.truth);
			cam.render_s += now_wall_s() - w0;
		}

		// 2. The vision stack at each frame (or its period without a camera): it sees
		//    telemetry up to now, and its commands reach the control stack with the next STEP.
		bool vision_due = cam.renderer ? frame != 0 : t_us % vision_period_us == 0;
		if (ls.has_vision() && vision_due && !mission_finished) {
			VisionResult vr;
			if (!ls.vision_exchange(t_us, frame, vr, err)) {
				std::fprintf(stderr, "divebuddy-sim: %s\n", err.c_str());
				exit_code = 1;
				break;
			}
			if (frame) {
				cam.sent++;
				bool ok = vr.frame == frame && vr.frame_checksum == cam.last_checksum;
				(ok ? cam.seen_ok : cam.seen_bad)++;
			}
			if (vr.finished) {
				mission_finished = true;
				ls.stop_vision_relay(); // it gets no more VSTEPs: nothing more to read its datagrams
				mission_status = vr.exit_status;
				uint64_t grace = t_us + (uint64_t)(sc.end_grace_s * 1e6);
				if (grace < end_us)
					end_us = grace;
				event(t_us, "vision mission " + std::string(vr.exit_status ? "failed" : "completed"));
			}
		}

		// 3. The control stack: sensors at t, its outputs back.
		//    A control_stall fault makes the control computer late: it is exchanged with only
		//    every N ms (its loop sees the missed periods), the drives keep its last commands.
		const unsigned stall_ms = faults.control_stall_ms(t_us);
		if (!stall_ms || (t_us / 1000) % stall_ms == 0) {
			sim_wire_step step{};
			step.time_us = t_us;
			bool enabled[DB_LEGS];
			for (unsigned i = 0; i < DB_LEGS; i++)
				enabled[i] = legs[i].enabled;
			sensors.fill(step, enabled);
			ActResult act;
			if (!ls.control_exchange(step, act, err)) {
				std::fprintf(stderr, "divebuddy-sim: %s\n", err.c_str());
				exit_code = o.launch ? 1 : 0; // without --launch a client leaving ends the run
				timed_out = false;
				break;
			}
			if (act.act.display_dirty) {
				std::memcpy(oled_fb, act.act.fb, sizeof oled_fb);
				oled_frames++;
				// With a recording, the OLED too: a PNG per new frame, at most one per second.
				if ((o.record || sc.record) && (oled_saved_us == UINT64_MAX || t_us - oled_saved_us >= 1000000)) {
					char name[64];
					std::snprintf(name, sizeof name, "/oled-%08.3f.png", t_us * 1e-6);
					std::string e;
					if (oled_save_png(oled_fb, o.run_dir + name, e))
						oled_saved_us = t_us;
				}
			}
			for (const auto &line : act.console)
				for (size_t k = 0; k < sc.expect.console.size(); k++)
					if (console_seen_s[k] < 0 && line.find(sc.expect.console[k].text) != std::string::npos)
						console_seen_s[k] = t_us * 1e-6;
			for (const auto &line : act.console)
				std::printf("[control] %7.2f s  %s\n", t_us * 1e-6, line.c_str());
			for (unsigned i = 0; i < DB_LEGS; i++) {
				legs[i].enabled = act.act.motor_enable[i];
				legs[i].angle_rad = act.act.motor[i].angle_rad;
				legs[i].velocity_ff_rad_s = act.act.motor[i].velocity_ff_rad_s;
				legs[i].torque_limit_n_m = act.act.motor[i].torque_limit_n_m;
			}

		}
		// 4. Physics and sensors to t + 1 ms; the drives run on what the battery gives.
		phys.set_supply_voltage(sensors.battery_voltage());
		phys.step(SIM_WIRE_TICK_US * 1e-6, legs);
		t_us += SIM_WIRE_TICK_US;
		faults.apply(t_us, phys, sensors);
		sensors.update(t_us, phys);
		BodyState b = phys.body();
		bool on_ground = false;
		for (unsigned i = 0; i < DB_LEGS; i++)
			on_ground = on_ground || phys.leg(i).in_contact;
		judge.add(t_us * 1e-6, b, sc.start_pos_m, on_ground);
		if (first_fault_s >= 0 && surfaced_after_fault_s < 0 && t_us * 1e-6 >= first_fault_s &&
		    -b.pos_m[2] <= sc.expect.surface_depth_m)
			surfaced_after_fault_s = t_us * 1e-6;

		if (t_us % truth_period_us == 0)
			truth_log_row(truth, t_us, phys, sensors);
		if (!o.quiet && t_us % 1000000 == 0) {
			double fwd[3] = {1, 0, 0}, up[3] = {0, 0, 1}, f[3], u[3];
			rotate(b.quat_wxyz, fwd, f);
			rotate(b.quat_wxyz, up, u);
			double pitch = std::atan2(f[2], std::hypot(f[0], f[1])) * 180 / M_PI;
			double roll = std::atan2(-u[1], u[2]) * 180 / M_PI;
			std::printf("[sim]     %7.2f s  depth %5.2f m  x %6.2f m  y %6.2f m  speed %4.2f m/s  "
				    "pitch %5.1f deg  roll %5.1f deg  battery %5.2f V%s\n",
				    t_us * 1e-6, -b.pos_m[2], b.pos_m[0], b.pos_m[1],
				    std::hypot(b.vel_m_s[0], b.vel_m_s[1]), pitch, roll, sensors.battery_voltage(),
				    cam.renderer ? ("  frames " + std::to_string(cam.count)).c_str() : "");
			std::fflush(stdout);
		}
		if (o.speed > 0) {
			double ahead = t_us * 1e-6 / o.speed - (now_wall_s() - wall0);
			if (ahead > 0.002)
				usleep((useconds_t)(ahead * 1e6));
		}
		if (t_us >= end_us) {
			timed_out = !mission_finished && want_vision && !vision_killed;
			break;
		}
	}
	truth_file.reset();
	ls.end(g_stop ? -EINTR : 0);
	int control_rc = reap(control_pid, 5);
	int vision_rc = reap(vision_pid, 5);
	double wall = now_wall_s() - wall0;

	std::printf("[sim] summary: %s, %.1f s simulated in %.1f s (x%.0f), max depth %.2f m, distance %.2f m "
		    "(forward %.2f m, walked %.2f m), final depth %.2f m\n",
		    sc.name.c_str(), t_us * 1e-6, wall, wall > 0 ? t_us * 1e-6 / wall : 0, judge.max_depth_m,
		    judge.path_m, judge.forward_m, judge.walk_m, judge.final_depth_m);
	if (cam.renderer)
		std::printf("[sim] camera: %" PRIu64 " frames of %dx%d (%.1f ms each to render%s), %" PRIu64
			    " sent to the vision stack, %" PRIu64 " seen intact, %" PRIu64 " not\n",
			    cam.count, cam.model.width, cam.model.height, cam.count ? 1e3 * cam.render_s / cam.count : 0,
			    cam.recording ? " and record" : "", cam.sent, cam.seen_ok, cam.seen_bad);
	if (oled_frames) { // the operator's OLED as the run left it
		std::string e;
		if (!oled_save_png(oled_fb, o.run_dir + "/oled.png", e))
			std::fprintf(stderr, "divebuddy-sim: %s\n", e.c_str());
	}
	if (g_stop) {
		std::printf("[sim] interrupted\n");
		return 1;
	}
	if (!o.launch)
		return exit_code;

	bool ok = exit_code == 0;
	const Expect &x = sc.expect;
	auto check = [&](bool pass, const std::string &what) {
		std::printf("[sim] check %-52s %s\n", what.c_str(), pass ? "ok" : "FAILED");
		std::fprintf(events, "check %s %s\n", what.c_str(), pass ? "ok" : "FAILED");
		ok = ok && pass;
	};
	char buf[200];
	if (x.hold_depth) {
		std::snprintf(buf, sizeof buf, "depth %.2f +/- %.2f m held %.1f s (held %.1f s from %.1f s)", x.depth_m,
			      x.depth_tolerance_m, x.settle_s, judge.best_window_s, judge.best_window_start_s);
		check(judge.best_window_s >= x.settle_s, buf);
	}
	if (x.check_forward) {
		std::snprintf(buf, sizeof buf, "forward >= %.2f m (%.2f m)", x.min_forward_m, judge.forward_m);
		check(judge.forward_m >= x.min_forward_m, buf);
	}
	if (x.check_walk) {
		std::snprintf(buf, sizeof buf, "walked >= %.2f m (%.2f m)", x.min_walk_m, judge.walk_m);
		check(judge.walk_m >= x.min_walk_m, buf);
	}
	if (x.check_max_depth) {
		std::snprintf(buf, sizeof buf, "never deeper than %.2f m (%.2f m)", x.max_depth_m, judge.max_depth_m);
		check(judge.max_depth_m <= x.max_depth_m, buf);
	}
	if (x.check_surface) {
		std::snprintf(buf, sizeof buf, "surfaced: final depth <= %.2f m (%.2f m)", x.surface_depth_m,
			      judge.final_depth_m);
		check(judge.final_depth_m <= x.surface_depth_m, buf);
	}
	if (want_vision && x.mission == Expect::Mission::Completes) {
		check(mission_finished && mission_status == 0 && !timed_out,
		      mission_finished ? "vision mission completed" : "vision mission completed (timed out)");
		std::snprintf(buf, sizeof buf, "vision stack exited cleanly (status %d)", vision_rc);
		check(vision_rc == 0, buf);
	} else if (want_vision && x.mission == Expect::Mission::Fails) {
		check(mission_finished && mission_status != 0, "vision mission failed, as expected");
	}
	for (size_t k = 0; k < x.console.size(); k++) {
		std::snprintf(buf, sizeof buf, "control says '%.60s' by %.2f s (%s)", x.console[k].text.c_str(),
			      x.console[k].by_s, console_seen_s[k] < 0 ? "never" : (std::to_string(console_seen_s[k]).substr(0, 6) + " s").c_str());
		check(console_seen_s[k] >= 0 && console_seen_s[k] <= x.console[k].by_s + 1e-9, buf);
	}
	if (x.surfaced_within_s >= 0) {
		double took = surfaced_after_fault_s < 0 ? -1 : surfaced_after_fault_s - first_fault_s;
		std::snprintf(buf, sizeof buf, "surfaced within %.1f s of the fault at %.1f s (%s)", x.surfaced_within_s,
			      first_fault_s, took < 0 ? "never" : (std::to_string(took).substr(0, 5) + " s").c_str());
		check(took >= 0 && took <= x.surfaced_within_s, buf);
	}
	if (x.min_frames >= 0 && cam.renderer) {
		std::snprintf(buf, sizeof buf, "camera frames seen intact >= %ld (%" PRIu64 ", %" PRIu64 " bad)",
			      x.min_frames, cam.seen_ok, cam.seen_bad);
		check(cam.seen_ok >= (uint64_t)x.min_frames && cam.seen_bad == 0, buf);
	}
	std::snprintf(buf, sizeof buf, "control stack exited cleanly (status %d)", control_rc);
	check(control_rc == 0, buf);
	std::printf("[sim] %s (relayed %" PRIu64 " datagrams to control, %" PRIu64 " to vision, %" PRIu64
		    " dropped by link cuts, %" PRIu64 " dropped between vision steps; truth log %s)\n",
		    ok ? "PASS" : "FAIL", ls.relayed_to_control(), ls.relayed_to_vision(), ls.dropped_by_cut(),
		    ls.dropped_to_vision(), o.truth.c_str());
	return ok ? 0 : 1;
}
