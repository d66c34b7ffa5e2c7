// SPDX-License-Identifier: Apache-2.0
//
// divebuddy-vision: the vision stack's process.  Two modes:
//   camera mode (--camera or [camera] source): frames -> fiducials -> tokens (vision/pipeline.h);
//     each accepted token is printed and, with --target, sent to the control stack, which
//     acknowledges it to the diver (OLED) and the operator (console);
//   mission mode (--mission): a scripted mission flown by MAVLink, in lockstep with the simulator
//     (--lockstep) or against a live control stack (--target).
#include <arpa/inet.h>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fcntl.h>
#include <getopt.h>
#include <memory>
#include <stdexcept>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

#include <opencv2/highgui.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "db_mav.h"
#include "frame_source.h"
#include "gestures.h"
#include "link.h"
#include "lockstep_client.h"
#include "mission.h"
#include "pipeline.h"
#include "programmer.h"

namespace {

using namespace db::vision;

volatile sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

// tunable: how long a source may deliver nothing before it is reported (a camera reconnecting)
constexpr uint64_t kNoFrameReportUs = 2000000;
// tunable: how often a source that failed is opened again while the link is kept up
constexpr uint64_t kReopenUs = 2000000;
// tunable: a FrameSource::read waits at most this long, so heartbeats and signals are served
constexpr int kReadTimeoutMs = 100;
// tunable: --record's rate when the source does not say (an image sequence's default)
constexpr double kRecordDefaultFps = 15;

void usage(FILE *f)
{
	std::fprintf(f,
		"usage: divebuddy-vision --camera SOURCE [--target HOST:PORT | --no-link] [options]\n"
		"       divebuddy-vision --config FILE [options]\n"
		"       divebuddy-vision --mission FILE (--lockstep SOCKET | --target HOST:PORT) [options]\n"
		"The divebuddy vision stack.  Camera mode reads RoboChat cards: each frame's fiducials\n"
		"(ArUco, AprilTag, Fourier tags) through the token map and the debouncer; each accepted\n"
		"token is printed on stdout (\"token: PLUS (aruco 12, quality 0.87)\") and, with --target,\n"
		"sent to the control stack (DIVEBUDDY_OPERATOR_TEXT, kind TOKEN), which shows it on the OLED\n"
		"and its console.  The tokens are the diver's RoboChat programs: at EXECUTE the dialog weighs\n"
		"what was read and its likely alternatives (config/robochat-corpus.txt, config/dialog.ini)\n"
		"and runs it, or asks on the OLED to confirm it with the YES / NO cards; STOP and RESET\n"
		"stop a running program (docs/dialog.md, docs/executive.md).  Mission mode flies a\n"
		"scripted mission (config/missions/*.mission); its `program` step waits for the diver's.\n"
		"\n"
		"Camera mode (command-line flags override the config file):\n"
		"  -c, --config FILE       configuration (config/vision.ini): [camera] [fiducials] [tokens]\n"
		"  -C, --camera SOURCE     v4l2:/dev/videoN | file:VIDEO | images:GLOB or FOLDER | sim:/RING\n"
		"                          ([camera] source)\n"
		"      --families LIST     aruco[:DICT] apriltag[:FAMILY] fourier, or all ([fiducials]\n"
		"                          families; default all three)\n"
		"      --tokens FILE       the token map ([tokens] map; default config/tokens.ini)\n"
		"      --stable-frames N   frames in a row before a token counts ([tokens]; default 5)\n"
		"      --gone-frames N     frames without it before it counts again ([tokens]; default 5)\n"
		"      --fps F             rate to ask a camera for; an image sequence's rate ([camera] fps)\n"
		"      --loop              files and image sequences start again at the end ([camera] loop)\n"
		"      --no-link           no control stack: tokens are only printed (the default without\n"
		"                          --target)\n"
		"      --show              a live window: markers, ids, tokens, quality, the last token,\n"
		"                          fps ('q' or Esc stops); without a display it says so and runs\n"
		"                          headless\n"
		"      --record FILE       write the annotated video (MJPG; FILE.avi) at the source's rate\n"
		"      --no-dialog         tokens are acknowledged only: no program is weighed or run\n"
		"\n"
		"Mission mode:\n"
		"  -m, --mission FILE      the mission to fly\n"
		"  -L, --lockstep SOCKET   run in lockstep with divebuddy-sim on this socket\n"
		"  -P, --period S          step period with --target (default 0.1)\n"
		"\n"
		"The link (both modes):\n"
		"  -t, --target HOST:PORT  the control stack's MAVLink UDP port (free-running)\n"
		"  -p, --port PORT         our UDP port, where telemetry comes (default 14551)\n"
		"  -k, --key FILE          MAVLink signing key (divebuddy-keygen)\n"
		"      --allow-unsigned    development only: no signing\n"
		"      --media DIR         where the programs' pictures and movies go, a folder a program\n"
		"                          (default missions)\n"
		"      --servo-config FILE TUNETRACKER's tracker and FOLLOW's visual servo (docs/servo.md;\n"
		"                          default config/servo.ini, built-in defaults when that is absent)\n"
		"  -h, --help              this text\n"
		"\n"
		"Exit status: camera mode 0 when the source ended (a file or image sequence) or a signal\n"
		"stopped it, 1 on a runtime failure (the source failed and there is no link to keep up, the\n"
		"link or the recording failed); mission mode 0 the mission completed, 1 it failed; both 2 on\n"
		"a usage or configuration error (a bad flag or config key, a token map, camera or --record\n"
		"file that cannot be opened).\n");
}

int bad_usage(const std::string &msg)
{
	std::fprintf(stderr, "divebuddy-vision: %s\n", msg.c_str());
	usage(stderr);
	return 2;
}

int fail(int code, const std::string &msg)
{
	std::fprintf(stderr, "divebuddy-vision: %s\n", msg.c_str());
	return code;
}

bool parse_port(const char *s, uint16_t &out)
{
	char *end;
	long v = std::strtol(s, &end, 10);
	if (end == s || *end || v < 0 || v > 65535)
		return false;
	out = (uint16_t)v;
	return true;
}

bool parse_count(const char *s, int &out)
{
	char *end;
	long v = std::strtol(s, &end, 10);
	if (end == s || *end || v < 1 || v > 1000)
		return false;
	out = (int)v;
	return true;
}

uint64_t unix_now_us()
{
	timespec ts;
	clock_gettime(CLOCK_REALTIME, &ts);
	return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000;
}

uint64_t mono_now_us()
{
	timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000;
}

struct Options {
	// mission mode
	std::string mission_path, lockstep;
	double period_s = 0.1;
	bool period_given = false;
	// camera mode
	std::string config_path, camera, families, tokens, record;
	int stable_frames = 0, gone_frames = 0; // 0: not given
	double fps = -1;                        // < 0: not given
	bool loop = false, no_link = false, show = false, no_dialog = false;
	// the link
	std::string target, key_file;
	uint16_t port = 14551;
	bool allow_unsigned = false;
	// the diver's programs: where the executive's mission folders go
	std::string media = "missions";
	// the tracker and the visual servo
	std::string servo_config = "config/servo.ini";
	bool servo_config_given = false;
	FollowParams follow; // loaded from servo_config at start-up
};

// --servo-config (or the default file) into o.follow; 0, or the exit status.  The default file
// may be absent (built-in defaults); a given one must be there, and a bad one is an error.
int load_follow(Options &o)
{
	if (!o.servo_config_given && access(o.servo_config.c_str(), F_OK) != 0)
		return 0;
	std::string err;
	if (!follow_config_load(o.servo_config, o.follow, err))
		return fail(2, "--servo-config: " + err);
	return 0;
}

// --key or --allow-unsigned into key/keyp; 0, or the exit status.
int load_key(const Options &o, uint8_t key[DB_MAV_KEY_BYTES], const uint8_t *&keyp)
{
	keyp = nullptr;
	if (!o.key_file.empty()) {
		char kerr[DB_MAV_ERR_LEN];
		if (db_mav_key_load(o.key_file.c_str(), key, kerr))
			return fail(2, kerr);
		keyp = key;
	} else if (!o.allow_unsigned) {
		return bad_usage("no MAVLink signing key: pass --key FILE (divebuddy-keygen FILE), or "
				 "--allow-unsigned for development");
	}
	return 0;
}

// --target HOST:PORT; 0, or the exit status.
int parse_target(const std::string &target, uint32_t &host, uint16_t &port)
{
	size_t colon = target.rfind(':');
	in_addr a{};
	if (colon == std::string::npos || !inet_aton(target.substr(0, colon).c_str(), &a) ||
	    !parse_port(target.c_str() + colon + 1, port) || !port)
		return bad_usage("--target '" + target + "': expected IPV4:PORT, e.g. 192.168.2.2:14550");
	host = ntohl(a.s_addr);
	return 0;
}

// ---- mission mode -------------------------------------------------------------------------------

// The 1 Hz heartbeat, whoever is in charge of the robot.
void heartbeat(Link &link, uint64_t t_us, uint64_t &next_heartbeat_us)
{
	link.tick(t_us);
	if (t_us >= next_heartbeat_us) {
		link.send_heartbeat();
		next_heartbeat_us = t_us + 1000000;
	}
}

// One mission step: run the mission at t_us and send what it wants.
void act(Link &link, MissionRunner &runner, uint64_t t_us, uint64_t &next_heartbeat_us)
{
	heartbeat(link, t_us, next_heartbeat_us);
	MissionOutput out;
	runner.step(t_us * 1e-6, link.robot(), out);
	if (out.send_arm)
		link.send_arm(out.arm_value);
	if (out.send_mode >= 0)
		link.send_mode(out.send_mode);
	if (out.send_say)
		link.send_operator_text(out.say_kind, out.say_text);
	if (!runner.finished()) {
		link.send_depth_target(out.depth_target_m, t_us);
		link.send_surge(out.surge);
	}
	if (runner.advanced() && runner.index() < runner.size())
		std::printf("[vision]  %7.2f s  step %zu/%zu\n", t_us * 1e-6, runner.index() + 1, runner.size());
	if (runner.finished())
		std::printf("[vision]  %7.2f s  %s\n", t_us * 1e-6, runner.message().c_str());
	std::fflush(stdout);
}

// What the executive wants sent this step (vision/executive.h's order), its lines printed too.
void send_exec(Link &link, const ExecOutput &eo, uint64_t t_us)
{
	if (eo.send_arm)
		link.send_arm(true);
	if (eo.send_mode >= 0)
		link.send_mode(eo.send_mode);
	if (eo.send_depth)
		link.send_depth_target(eo.depth_target_m, t_us);
	if (eo.send_motion)
		link.send_motion(eo.surge, eo.yaw_rate);
	for (const ExecSay &s : eo.say) {
		link.send_operator_text(s.kind, s.text);
		std::printf("[vision]  %7.2f s  exec: %s\n", t_us * 1e-6, s.text.c_str());
	}
	if (!eo.say.empty())
		std::fflush(stdout);
}

// A token accepted: acknowledged as before (the control stack's TOKEN line), then through the
// dialog, whose answer goes to the display and the console.
void on_token(Link *link, Programmer *prog, const AcceptedToken &tok, uint64_t t_us, bool stamped)
{
	char stamp_buf[40] = "";
	if (stamped)
		std::snprintf(stamp_buf, sizeof stamp_buf, "[vision]  %7.2f s  ", t_us * 1e-6);
	const std::string stamp = stamp_buf;
	std::printf("%s%s\n", stamp.c_str(), token_line(tok).c_str());
	if (link)
		link->send_operator_text(SayKind::Token, tok.token);
	if (prog) {
		DialogEvent ev = prog->on_token(tok.token, tok.quality, t_us * 1e-6);
		if (!ev.console.empty()) {
			// One line at a time, each stamped, so a decision's table reads in the log.
			size_t a = 0;
			while (a < ev.console.size()) {
				size_t b = ev.console.find('\n', a);
				if (b == std::string::npos)
					b = ev.console.size();
				std::printf("%sdialog: %s\n", stamp.c_str(), ev.console.substr(a, b - a).c_str());
				a = b + 1;
			}
		}
		if (link && !ev.say.empty())
			link->send_operator_text(ev.say_kind, ev.say);
	}
	std::fflush(stdout);
}

// The dialog and executive for the cards (vision/programmer.h); nullptr, said why, when they
// cannot be set up (the cards are then only acknowledged).
std::unique_ptr<Programmer> make_programmer(const TokenMap &map, const Options &o, const std::string &camera)
{
	ProgrammerConfig pc;
	pc.media.root = o.media;
	pc.follow = o.follow;
	pc.media.camera = camera;
	std::string err;
	std::unique_ptr<Programmer> p = Programmer::create(pc, map, err);
	if (!p)
		std::fprintf(stderr, "divebuddy-vision: the diver's programs will not run: %s\n", err.c_str());
	return p;
}

// While following, once a second: what the tracker sees and the servo wants (the run's log).
void follow_log(const Programmer &prog, uint64_t t_us, uint64_t &next_us)
{
	const FollowTracker &f = prog.follower();
	if (!f.following() || t_us < next_us)
		return;
	next_us = t_us + 1000000;
	const TrackResult &r = f.last();
	const Servo &s = f.servo();
	std::printf("[vision]  %7.2f s  follow: %s %s at %.0f,%.0f size %.3f offsets %+.2f %+.2f\n", t_us * 1e-6,
		    f.tracker_name(), r.found ? "sees the target" : "target lost", r.centre.x, r.centre.y, s.size(),
		    s.x_offset(), s.y_offset());
	std::printf("[vision]  %7.2f s  follow: servo %s: surge %.2f yaw %+.2f depth %+.2f m/s\n", t_us * 1e-6,
		    to_string(s.state()), s.output().surge, s.output().yaw_rate, s.output().depth_rate_m_s);
}

int run_mission(Options &o)
{
	if (int rc = load_follow(o))
		return rc;
	if (o.lockstep.empty() == o.target.empty())
		return bad_usage("give exactly one of --lockstep SOCKET and --target HOST:PORT");
	uint32_t target_host = INADDR_LOOPBACK;
	uint16_t target_port = 0;
	if (!o.target.empty())
		if (int rc = parse_target(o.target, target_host, target_port))
			return rc;

	std::vector<MissionStep> steps;
	std::string err;
	if (!mission_load(o.mission_path, steps, err))
		return fail(2, err);
	uint8_t key[DB_MAV_KEY_BYTES];
	const uint8_t *keyp = nullptr;
	if (int rc = load_key(o, key, keyp))
		return rc;

	std::signal(SIGINT, on_signal);
	std::signal(SIGTERM, on_signal);
	std::signal(SIGPIPE, SIG_IGN);

	Link link;
	bool in_lockstep = !o.lockstep.empty();
	if (!link.open(in_lockstep ? 0 : o.port, in_lockstep, keyp, o.allow_unsigned, unix_now_us(), err))
		return fail(1, err);
	MissionRunner runner(steps);
	uint64_t next_heartbeat_us = 0;

	if (in_lockstep) {
		LockstepClient lc;
		if (!lc.connect(o.lockstep, link.port(), err))
			return fail(1, err);
		link.set_target(INADDR_LOOPBACK, lc.relay_port());
		// With a camera, the frames are also read for cards: each accepted token goes to the
		// control stack (its acknowledgement: console, OLED, STATUSTEXT) and to stdout, in
		// lockstep, so the same scenario gives the same tokens at the same simulated times.
		// The cards' families and the shipped token map; without it the frames are only checked.
		// The cards' programs run through the dialog and the executive; while one runs, the
		// mission waits (its `program` step is where the diver is expected to give one).
		std::unique_ptr<TokenPipeline> cards;
		std::unique_ptr<Programmer> prog;
		if (lc.has_camera()) {
			TokenMap map;
			const VisionConfig vc = vision_config_defaults();
			if (map.load(vc.token_map, err)) {
				try {
					cards = std::make_unique<TokenPipeline>(vc.fiducials, map, vc.debounce);
				} catch (const std::exception &e) {
					std::fprintf(stderr, "divebuddy-vision: cards not read: %s\n", e.what());
				}
				if (cards)
					prog = make_programmer(map, o, "simulator camera");
			} else {
				std::fprintf(stderr, "divebuddy-vision: cards not read: %s\n", err.c_str());
			}
		}
		FrameReport report;
		uint64_t t_us, frame;
		uint32_t incoming;
		uint64_t next_follow_log_us = 0;
		while (!g_stop && lc.next(t_us, incoming, frame, err)) {
			// Read exactly what the simulator relayed: what we know is a function of sim time.
			for (uint32_t i = 0; i < incoming; i++) {
				if (!link.receive(10000, t_us))
					return fail(1, "announced telemetry did not arrive");
			}
			link.reset_sent();
			// While the diver's program runs, or the executive still closes it (HOVER asked
			// for), the executive alone commands the robot and the mission's clock stops.
			bool program_runs = false;
			if (prog) {
				ExecOutput eo;
				prog->step(t_us * 1e-6, link.robot(), eo);
				program_runs = prog->running() || eo.send_arm || eo.send_mode >= 0 || eo.send_depth ||
					       eo.send_motion;
				send_exec(link, eo, t_us);
				RobotView &rv = link.robot();
				rv.programs_ended = prog->programs_ended();
				rv.program_ok = prog->last_ok();
				rv.program_end = prog->last_end();
			}
			if (program_runs)
				runner.pause(t_us * 1e-6);
			else
				runner.resume(t_us * 1e-6);
			if (!runner.finished() && !program_runs)
				act(link, runner, t_us, next_heartbeat_us);
			else if (!runner.finished())
				heartbeat(link, t_us, next_heartbeat_us);
			// The camera frame of this step: checked, so the simulator can prove the stream
			// delivers exactly what it rendered, and read for cards.
			uint64_t seen = 0, seen_sum = 0;
			db_frame_info info;
			if (const uint8_t *px = frame ? lc.frame(frame, info) : nullptr) {
				seen = frame;
				seen_sum = db_frame_checksum(px, (size_t)info.stride * info.height);
				if (cards) {
					Frame f;
					f.bgr = cv::Mat((int)info.height, (int)info.width, CV_8UC3, const_cast<uint8_t *>(px), info.stride);
					f.timestamp_us = t_us;
					f.seq = frame;
					if (prog) {
						prog->on_frame(f.bgr, t_us * 1e-6);
						follow_log(*prog, t_us, next_follow_log_us);
					}
					if (cards->process(f, report) && report.accepted)
						on_token(&link, prog.get(), report.token, t_us, true);
				}
			}
			if (!lc.done(t_us, link.sent(), runner.finished(), runner.status(), seen, seen_sum, err))
				break;
		}
		if (!lc.ended() && !g_stop)
			return fail(1, err);
	} else {
		link.set_target(target_host, target_port);
		uint64_t start = mono_now_us(), period_us = (uint64_t)(o.period_s * 1e6), next = start;
		while (!g_stop && !runner.finished()) {
			uint64_t t = mono_now_us() - start;
			while (link.receive(0, t)) {
			}
			act(link, runner, t, next_heartbeat_us);
			next += period_us;
			uint64_t now = mono_now_us();
			if (next > now) {
				timespec ts{(time_t)((next - now) / 1000000), (long)((next - now) % 1000000) * 1000};
				nanosleep(&ts, nullptr);
			}
		}
	}
	if (runner.finished() && runner.status())
		std::fprintf(stderr, "divebuddy-vision: mission failed: %s\n", runner.message().c_str());
	return runner.finished() ? runner.status() : 1;
}

// ---- camera mode --------------------------------------------------------------------------------

// Can this process open a window?  Debian's OpenCV shows windows through Qt, which aborts the
// process (qFatal) when it cannot reach the display, so the first window is opened in a child:
// if that one dies, we do not try.
bool display_works()
{
	std::fflush(stdout);
	std::fflush(stderr);
	pid_t pid = fork();
	if (pid < 0)
		return false;
	if (pid == 0) {
		int null_fd = open("/dev/null", O_WRONLY);
		if (null_fd >= 0) { // Qt's complaints are the parent's to summarise
			dup2(null_fd, STDOUT_FILENO);
			dup2(null_fd, STDERR_FILENO);
		}
		try {
			cv::namedWindow("divebuddy-vision probe", cv::WINDOW_AUTOSIZE);
			cv::destroyAllWindows();
		} catch (...) {
			_exit(3);
		}
		_exit(0);
	}
	// tunable: a display that takes longer than this to answer is as good as none
	const uint64_t deadline = mono_now_us() + 5000000;
	int st = 0;
	for (;;) {
		pid_t r = waitpid(pid, &st, WNOHANG);
		if (r == pid)
			return WIFEXITED(st) && WEXITSTATUS(st) == 0;
		if (r < 0 || mono_now_us() > deadline) {
			kill(pid, SIGKILL);
			waitpid(pid, &st, 0);
			return false;
		}
		timespec ts{0, 20 * 1000000L};
		nanosleep(&ts, nullptr);
	}
}

// --show: a window when there is a display; without one, say so and go on headless.
bool open_window(const char *name)
{
	const char *x = std::getenv("DISPLAY"), *w = std::getenv("WAYLAND_DISPLAY");
	if (!(x && *x) && !(w && *w)) {
		std::fprintf(stderr, "divebuddy-vision: --show: no display (DISPLAY is not set); running headless\n");
		return false;
	}
	if (!display_works()) {
		std::fprintf(stderr, "divebuddy-vision: --show: cannot open a window on display '%s'; running headless\n",
			     x && *x ? x : w);
		return false;
	}
	try {
		cv::namedWindow(name, cv::WINDOW_AUTOSIZE);
		return true;
	} catch (const cv::Exception &e) {
		std::fprintf(stderr, "divebuddy-vision: --show: cannot open a window (%s); running headless\n",
			     e.err.c_str());
		return false;
	}
}

// The link in camera mode: heartbeats at 1 Hz, telemetry read and dropped (the trackers and the
// executive will want it), tokens sent.  Inactive without --target.
struct CameraLink {
	Link link;
	bool on = false;
	uint64_t start_us = 0, next_heartbeat_us = 0;
	void serve()
	{
		if (!on)
			return;
		uint64_t t = mono_now_us() - start_us;
		while (link.receive(0, t)) {
		}
		link.tick(t);
		if (t >= next_heartbeat_us) {
			link.send_heartbeat();
			next_heartbeat_us = t + 1000000;
		}
	}
};

int run_camera(Options &o)
{
	if (int rc = load_follow(o))
		return rc;
	VisionConfig cfg = vision_config_defaults();
	std::string err;
	if (!o.config_path.empty() && !vision_config_load(o.config_path, cfg, err))
		return fail(2, err);
	if (!o.camera.empty())
		cfg.source = o.camera;
	if (!o.families.empty() && !parse_families(o.families, cfg.fiducials, err))
		return bad_usage("--families '" + o.families + "': " + err);
	if (!o.tokens.empty())
		cfg.token_map = o.tokens;
	if (o.stable_frames)
		cfg.debounce.stable_frames = (unsigned)o.stable_frames;
	if (o.gone_frames)
		cfg.debounce.gone_frames = (unsigned)o.gone_frames;
	if (o.fps >= 0)
		cfg.camera.fps = o.fps;
	if (o.loop)
		cfg.camera.loop = true;
	if (cfg.source.empty())
		return bad_usage(o.config_path.empty() ? "no camera: give --camera SOURCE (or --mission FILE)"
						       : "no camera: " + o.config_path + " has no [camera] source and there is no --camera");
	if (!o.lockstep.empty())
		return bad_usage("--lockstep: camera mode runs free (--target HOST:PORT or no link); lockstep is for --mission");
	if (o.period_given)
		return bad_usage("--period is for --mission with --target; camera mode runs at the camera's rate");
	if (o.no_link && !o.target.empty())
		return bad_usage("--no-link and --target: give one of them");

	const bool link_on = !o.target.empty();
	uint32_t target_host = 0;
	uint16_t target_port = 0;
	uint8_t key[DB_MAV_KEY_BYTES];
	const uint8_t *keyp = nullptr;
	if (link_on) {
		if (int rc = parse_target(o.target, target_host, target_port))
			return rc;
		if (int rc = load_key(o, key, keyp))
			return rc;
	}

	TokenMap map;
	if (!map.load(cfg.token_map, err))
		return fail(2, err);
	std::unique_ptr<TokenPipeline> pipeline;
	try {
		pipeline = std::make_unique<TokenPipeline>(cfg.fiducials, map, cfg.debounce);
	} catch (const std::exception &e) {
		return fail(2, std::string("fiducials: ") + e.what());
	}
	std::unique_ptr<FrameSource> src = frame_source_open(cfg.source, cfg.camera, err);
	if (!src)
		return fail(2, err);
	// Refuse a --record path that cannot be written now, not after the first frame.
	if (!o.record.empty()) {
		FILE *f = std::fopen(o.record.c_str(), "wb");
		if (!f)
			return fail(2, "--record " + o.record + ": cannot create it: " + std::strerror(errno));
		std::fclose(f);
	}

	std::signal(SIGINT, on_signal);
	std::signal(SIGTERM, on_signal);
	std::signal(SIGPIPE, SIG_IGN);

	CameraLink cl;
	if (link_on) {
		if (!cl.link.open(o.port, false, keyp, o.allow_unsigned, unix_now_us(), err))
			return fail(1, err);
		cl.link.set_target(target_host, target_port);
		cl.on = true;
		cl.start_us = mono_now_us();
	}
	// The diver's programs: the dialog decides, the executive runs them through the link.
	std::unique_ptr<Programmer> prog = o.no_dialog ? nullptr : make_programmer(map, o, src->describe());
	// RoboChat Gestures (docs/gestures.md): shapes drawn with the pen card beside the anchor card
	// become tokens too.
	GestureRecognizer gestures;
	const char *kWindow = "divebuddy-vision";
	bool show = o.show && open_window(kWindow);
	std::fprintf(stderr, "divebuddy-vision: camera %s; %zu tokens mapped (%s); %s\n", src->describe().c_str(),
		     map.size(), cfg.token_map.c_str(),
		     link_on ? ("tokens to the control stack at " + o.target).c_str() : "no link: tokens printed only");

	cv::VideoWriter writer;
	cv::Size record_size;
	bool recording = false;
	uint64_t last_frame_us = mono_now_us(), last_open_try_us = 0;
	uint64_t lost_seen = 0, reconnects_seen = 0, dropped_seen = 0;
	bool silence_told = false, source_failed = false;
	double fps = 0;
	int exit_code = 0;
	const bool replay = cfg.source.rfind("file:", 0) == 0 || cfg.source.rfind("images:", 0) == 0;
	bool paced = false;
	uint64_t replay_t0_us = 0, replay_wall0_us = 0;
	Frame frame;
	FrameReport report;
	while (!g_stop) {
		cl.serve();
		if (prog) {
			// Without a link the executive hears no robot and stops any program at once.
			ExecOutput eo;
			const uint64_t t = mono_now_us() - cl.start_us;
			prog->step(t * 1e-6, cl.link.robot(), eo);
			if (cl.on)
				send_exec(cl.link, eo, t);
			else
				for (const ExecSay &s : eo.say)
					std::printf("exec: %s\n", s.text.c_str());
		}
		if (source_failed) {
			// The link is kept up; the source is tried again now and then.
			uint64_t now = mono_now_us();
			if (now - last_open_try_us >= kReopenUs) {
				last_open_try_us = now;
				if (auto again = frame_source_open(cfg.source, cfg.camera, err)) {
					src = std::move(again);
					pipeline->reset();
					source_failed = false;
					lost_seen = reconnects_seen = dropped_seen = 0;
					last_frame_us = now;
					std::fprintf(stderr, "divebuddy-vision: camera back: %s\n", src->describe().c_str());
				}
			}
			timespec ts{0, kReadTimeoutMs * 1000000L};
			nanosleep(&ts, nullptr);
			continue;
		}
		FrameSource::Read r = src->read(frame, kReadTimeoutMs, err);
		const FrameSourceStats &st = src->stats();
		if (st.lost != lost_seen) {
			lost_seen = st.lost;
			std::fprintf(stderr, "divebuddy-vision: camera lost (%llu time(s)): reconnecting every %d ms%s\n",
				     (unsigned long long)st.lost, cfg.camera.reconnect_ms, link_on ? "; the link stays up" : "");
		}
		if (st.reconnects != reconnects_seen) {
			reconnects_seen = st.reconnects;
			std::fprintf(stderr, "divebuddy-vision: camera reconnected (%llu time(s))\n", (unsigned long long)st.reconnects);
		}
		if (st.dropped != dropped_seen) {
			// One line per drop would flood a bad stream's console: the first, then every 100th.
			if (dropped_seen == 0 || st.dropped / 100 != dropped_seen / 100)
				std::fprintf(stderr, "divebuddy-vision: %llu bad frame(s) skipped by the source so far\n",
					     (unsigned long long)st.dropped);
			dropped_seen = st.dropped;
		}
		if (r == FrameSource::Read::End) {
			std::fprintf(stderr, "divebuddy-vision: end of %s\n", cfg.source.c_str());
			break;
		}
		if (r == FrameSource::Read::Error) {
			std::fprintf(stderr, "divebuddy-vision: %s\n", err.c_str());
			if (!link_on) {
				exit_code = 1;
				break;
			}
			std::fprintf(stderr, "divebuddy-vision: trying the camera again every %.0f s; the link stays up\n",
				     kReopenUs * 1e-6);
			src.reset();
			source_failed = true;
			last_open_try_us = mono_now_us();
			continue;
		}
		const uint64_t now = mono_now_us();
		if (r == FrameSource::Read::Timeout) {
			if (!silence_told && now - last_frame_us >= kNoFrameReportUs) {
				silence_told = true;
				std::fprintf(stderr, "divebuddy-vision: no frame from %s for %.0f s\n", cfg.source.c_str(),
					     kNoFrameReportUs * 1e-6);
			}
			continue;
		}
		if (silence_told) {
			silence_told = false;
			std::fprintf(stderr, "divebuddy-vision: frames again after %.1f s\n", (now - last_frame_us) * 1e-6);
		}
		// --show replays a file or an image sequence at its own rate, so a person can follow it;
		// without a window they run as fast as the detectors go.
		if (show && replay) {
			if (!paced)
				paced = true, replay_t0_us = frame.timestamp_us, replay_wall0_us = now;
			const uint64_t due = replay_wall0_us + (frame.timestamp_us - replay_t0_us);
			const uint64_t wall = mono_now_us();
			if (frame.timestamp_us >= replay_t0_us && due > wall && due - wall < 2000000) {
				timespec ts{(time_t)((due - wall) / 1000000), (long)((due - wall) % 1000000) * 1000};
				nanosleep(&ts, nullptr);
			}
		}
		// Processing rate, smoothed over about ten frames.
		const double dt = (now - last_frame_us) * 1e-6;
		if (dt > 0)
			fps = fps > 0 ? 0.9 * fps + 0.1 / dt : 1 / dt;
		last_frame_us = now;

		if (prog)
			prog->on_frame(frame.bgr, (mono_now_us() - cl.start_us) * 1e-6); // pictures and movies
		if (!pipeline->process(frame, report)) {
			const uint64_t bad = pipeline->stats().bad_frames;
			if (bad == 1 || bad % 100 == 0)
				std::fprintf(stderr, "divebuddy-vision: frame %llu is not usable (%dx%d, type %d); %llu skipped so far\n",
					     (unsigned long long)frame.seq, frame.bgr.cols, frame.bgr.rows, frame.bgr.type(),
					     (unsigned long long)bad);
			continue;
		}
		if (report.accepted) {
			errno = 0;
			on_token(cl.on ? &cl.link : nullptr, prog.get(), report.token,
				 prog ? mono_now_us() - cl.start_us : 0, false);
			if (cl.on && errno && errno != EAGAIN)
				std::fprintf(stderr, "divebuddy-vision: token %s could not be sent to %s: %s\n",
					     report.token.token.c_str(), o.target.c_str(), std::strerror(errno));
		}
		if (gestures.feed(frame.timestamp_us * 1e-6, report.markers)) {
			const GestureResult &g = gestures.result();
			if (!g.recognised()) {
				std::printf("gesture: none (%s)\n", g.reason.c_str());
			} else {
				std::printf("gesture: %s -> %s (confidence %.2f)\n", g.shape.c_str(), g.command.c_str(), g.confidence);
				for (const std::string &t : g.tokens) {
					AcceptedToken at;
					at.token = t;
					at.quality = g.confidence;
					at.family = gestures.params().family;
					at.marker_id = gestures.params().pen_id;
					at.timestamp_us = frame.timestamp_us;
					on_token(cl.on ? &cl.link : nullptr, prog.get(), at, prog ? mono_now_us() - cl.start_us : 0,
						 false);
				}
			}
			std::fflush(stdout);
		}
		if (show || !o.record.empty()) {
			cv::Mat annotated = frame.bgr.clone();
			draw_overlay(annotated, report, pipeline->last_accepted(), fps);
			if (!o.record.empty()) {
				if (!recording) {
					const double rate = src->fps() > 0 ? src->fps() : kRecordDefaultFps;
					record_size = annotated.size();
					recording = writer.open(o.record, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), rate,
								record_size, true);
					if (!recording) {
						exit_code = fail(1, "--record " + o.record + ": OpenCV cannot write an MJPG video there "
								 "(use a .avi file name)");
						break;
					}
				}
				// A video has one frame size: a source that changes it (an image sequence
				// of mixed sizes) is scaled to the first.
				if (annotated.size() != record_size) {
					cv::Mat scaled;
					cv::resize(annotated, scaled, record_size, 0, 0, cv::INTER_AREA);
					writer.write(scaled);
				} else {
					writer.write(annotated);
				}
			}
			if (show) {
				cv::imshow(kWindow, annotated);
				int key = cv::waitKey(1);
				if (key == 'q' || key == 27)
					break;
			}
		}
	}
	if (recording)
		writer.release();
	if (show)
		cv::destroyAllWindows();
	const PipelineStats &ps = pipeline->stats();
	std::fprintf(stderr,
		     "divebuddy-vision: %llu frames looked at, %llu unusable, %llu skipped by the source; %llu markers, "
		     "%llu tokens accepted%s\n",
		     (unsigned long long)ps.frames, (unsigned long long)ps.bad_frames,
		     (unsigned long long)(src ? src->stats().dropped : dropped_seen), (unsigned long long)ps.markers,
		     (unsigned long long)ps.accepted, g_stop ? " (stopped by a signal)" : "");
	return exit_code;
}

} // namespace

int main(int argc, char **argv)
{
	Options o;
	enum {
		OPT_UNSIGNED = 1000,
		OPT_FAMILIES,
		OPT_TOKENS,
		OPT_STABLE,
		OPT_GONE,
		OPT_FPS,
		OPT_LOOP,
		OPT_NO_LINK,
		OPT_SHOW,
		OPT_RECORD,
		OPT_NO_DIALOG,
		OPT_MEDIA,
		OPT_SERVO_CONFIG,
	};
	static const option opts[] = {
		{"mission", required_argument, nullptr, 'm'}, {"lockstep", required_argument, nullptr, 'L'},
		{"target", required_argument, nullptr, 't'},  {"port", required_argument, nullptr, 'p'},
		{"period", required_argument, nullptr, 'P'},  {"key", required_argument, nullptr, 'k'},
		{"allow-unsigned", no_argument, nullptr, OPT_UNSIGNED},
		{"config", required_argument, nullptr, 'c'},  {"camera", required_argument, nullptr, 'C'},
		{"families", required_argument, nullptr, OPT_FAMILIES},
		{"tokens", required_argument, nullptr, OPT_TOKENS},
		{"stable-frames", required_argument, nullptr, OPT_STABLE},
		{"gone-frames", required_argument, nullptr, OPT_GONE},
		{"fps", required_argument, nullptr, OPT_FPS},
		{"loop", no_argument, nullptr, OPT_LOOP},
		{"no-link", no_argument, nullptr, OPT_NO_LINK},
		{"show", no_argument, nullptr, OPT_SHOW},
		{"record", required_argument, nullptr, OPT_RECORD},
		{"no-dialog", no_argument, nullptr, OPT_NO_DIALOG},
		{"media", required_argument, nullptr, OPT_MEDIA},
		{"servo-config", required_argument, nullptr, OPT_SERVO_CONFIG},
		{"help", no_argument, nullptr, 'h'},          {nullptr, 0, nullptr, 0},
	};
	bool camera_opts = false; // a camera-mode flag was given (refused with --mission)
	opterr = 0;
	int c;
	while ((c = getopt_long(argc, argv, ":m:L:t:p:P:k:c:C:h", opts, nullptr)) != -1) {
		switch (c) {
		case 'm': o.mission_path = optarg; break;
		case 'L': o.lockstep = optarg; break;
		case 't': o.target = optarg; break;
		case 'p':
			if (!parse_port(optarg, o.port))
				return bad_usage(std::string("--port '") + optarg + "': expected 0..65535");
			break;
		case 'P': {
			char *end;
			o.period_s = std::strtod(optarg, &end);
			if (end == optarg || *end || !(o.period_s >= 0.01 && o.period_s <= 1))
				return bad_usage(std::string("--period '") + optarg + "': expected seconds in [0.01, 1]");
			o.period_given = true;
			break;
		}
		case 'k': o.key_file = optarg; break;
		case OPT_UNSIGNED: o.allow_unsigned = true; break;
		case 'c': o.config_path = optarg; camera_opts = true; break;
		case 'C':
			o.camera = optarg;
			camera_opts = true;
			if (o.camera.empty())
				return bad_usage("--camera '': expected a source, e.g. images:frames/*.png");
			break;
		case OPT_FAMILIES: o.families = optarg; camera_opts = true; break;
		case OPT_TOKENS: o.tokens = optarg; camera_opts = true; break;
		case OPT_STABLE:
			if (!parse_count(optarg, o.stable_frames))
				return bad_usage(std::string("--stable-frames '") + optarg + "': expected frames in [1, 1000]");
			camera_opts = true;
			break;
		case OPT_GONE:
			if (!parse_count(optarg, o.gone_frames))
				return bad_usage(std::string("--gone-frames '") + optarg + "': expected frames in [1, 1000]");
			camera_opts = true;
			break;
		case OPT_FPS: {
			char *end;
			o.fps = std::strtod(optarg, &end);
			if (end == optarg || *end || !(o.fps > 0 && o.fps <= 1000))
				return bad_usage(std::string("--fps '") + optarg + "': expected frames per second in (0, 1000]");
			camera_opts = true;
			break;
		}
		case OPT_LOOP: o.loop = true; camera_opts = true; break;
		case OPT_NO_LINK: o.no_link = true; camera_opts = true; break;
		case OPT_SHOW: o.show = true; camera_opts = true; break;
		case OPT_RECORD:
			o.record = optarg;
			camera_opts = true;
			if (o.record.empty())
				return bad_usage("--record '': expected a file, e.g. tokens.avi");
			break;
		case OPT_NO_DIALOG: o.no_dialog = true; camera_opts = true; break;
		case OPT_MEDIA:
			o.media = optarg;
			if (o.media.empty())
				return bad_usage("--media '': expected a folder for the mission folders, e.g. missions");
			break;
		case OPT_SERVO_CONFIG:
			o.servo_config = optarg;
			o.servo_config_given = true;
			if (o.servo_config.empty())
				return bad_usage("--servo-config '': expected a file, e.g. config/servo.ini");
			break;
		case 'h': usage(stdout); return 0;
		case ':': return bad_usage(std::string("option '") + argv[optind - 1] + "' needs a value");
		default: return bad_usage(std::string("unknown option '") + argv[optind - 1] + "'");
		}
	}
	if (optind < argc)
		return bad_usage(std::string("unexpected argument '") + argv[optind] + "'");
	if (!o.mission_path.empty()) {
		if (camera_opts)
			return bad_usage("--mission flies a scripted mission without the camera: --config, --camera, "
					 "--families, --tokens, --stable-frames, --gone-frames, --fps, --loop, --no-link, "
					 "--show, --record and --no-dialog are for camera mode");
		return run_mission(o);
	}
	if (!camera_opts)
		return bad_usage("give --camera SOURCE (or --config FILE with [camera] source) to read cards, or "
				 "--mission FILE to fly a scripted mission");
	return run_camera(o);
}
