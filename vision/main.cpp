// SPDX-License-Identifier: Apache-2.0
//
// divebuddy-vision: the vision stack's process.  No camera yet: it flies a scripted mission by
// MAVLink, in lockstep with the simulator (--lockstep) or against a live control stack (--target).
#include <arpa/inet.h>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <getopt.h>
#include <string>

#include "db_mav.h"
#include "link.h"
#include "lockstep_client.h"
#include "mission.h"

namespace {

using namespace db::vision;

volatile sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

void usage(FILE *f)
{
	std::fprintf(f,
		"usage: divebuddy-vision --mission FILE (--lockstep SOCKET | --target HOST:PORT) [options]\n"
		"The divebuddy vision stack.  This version has no camera: it flies a scripted mission\n"
		"(config/missions/*.mission) over MAVLink 2.\n"
		"\n"
		"  -m, --mission FILE      the mission to fly; required\n"
		"  -L, --lockstep SOCKET   run in lockstep with divebuddy-sim on this socket\n"
		"  -t, --target HOST:PORT  the control stack's MAVLink UDP port (free-running mode)\n"
		"  -p, --port PORT         our UDP port in free-running mode (default 14551)\n"
		"  -P, --period S          step period in free-running mode (default 0.1)\n"
		"  -k, --key FILE          MAVLink signing key (divebuddy-keygen)\n"
		"      --allow-unsigned    development only: no signing\n"
		"  -h, --help              this text\n"
		"\n"
		"Exit status: 0 the mission completed, 1 it failed, 2 usage or configuration error.\n");
}

int bad_usage(const std::string &msg)
{
	std::fprintf(stderr, "divebuddy-vision: %s\n", msg.c_str());
	usage(stderr);
	return 2;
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

// One mission step: run the mission at t_us and send what it wants.
void act(Link &link, MissionRunner &runner, uint64_t t_us, uint64_t &next_heartbeat_us)
{
	link.tick(t_us);
	MissionOutput out;
	runner.step(t_us * 1e-6, link.robot(), out);
	if (t_us >= next_heartbeat_us) {
		link.send_heartbeat();
		next_heartbeat_us = t_us + 1000000;
	}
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

} // namespace

int main(int argc, char **argv)
{
	std::string mission_path, lockstep, target, key_file;
	uint16_t port = 14551;
	double period_s = 0.1;
	bool allow_unsigned = false;
	enum { OPT_UNSIGNED = 1000 };
	static const option opts[] = {
		{"mission", required_argument, nullptr, 'm'}, {"lockstep", required_argument, nullptr, 'L'},
		{"target", required_argument, nullptr, 't'},  {"port", required_argument, nullptr, 'p'},
		{"period", required_argument, nullptr, 'P'},  {"key", required_argument, nullptr, 'k'},
		{"allow-unsigned", no_argument, nullptr, OPT_UNSIGNED},
		{"help", no_argument, nullptr, 'h'},          {nullptr, 0, nullptr, 0},
	};
	opterr = 0;
	int c;
	while ((c = getopt_long(argc, argv, ":m:L:t:p:P:k:h", opts, nullptr)) != -1) {
		switch (c) {
		case 'm': mission_path = optarg; break;
		case 'L': lockstep = optarg; break;
		case 't': target = optarg; break;
		case 'p':
			if (!parse_port(optarg, port))
				return bad_usage(std::string("--port '") + optarg + "': expected 0..65535");
			break;
		case 'P': {
			char *end;
			period_s = std::strtod(optarg, &end);
			if (end == optarg || *end || !(period_s >= 0.01 && period_s <= 1))
				return bad_usage(std::string("--period '") + optarg + "': expected seconds in [0.01, 1]");
			break;
		}
		case 'k': key_file = optarg; break;
		case OPT_UNSIGNED: allow_unsigned = true; break;
		case 'h': usage(stdout); return 0;
		case ':': return bad_usage(std::string("option '") + argv[optind - 1] + "' needs a value");
		default: return bad_usage(std::string("unknown option '") + argv[optind - 1] + "'");
		}
	}
	if (optind < argc)
		return bad_usage(std::string("unexpected argument '") + argv[optind] + "'");
	if (mission_path.empty())
		return bad_usage("--mission FILE is required");
	if (lockstep.empty() == target.empty())
		return bad_usage("give exactly one of --lockstep SOCKET and --target HOST:PORT");

	uint32_t target_host = INADDR_LOOPBACK;
	uint16_t target_port = 0;
	if (!target.empty()) {
		size_t colon = target.rfind(':');
		in_addr a{};
		if (colon == std::string::npos || !inet_aton(target.substr(0, colon).c_str(), &a) ||
		    !parse_port(target.c_str() + colon + 1, target_port) || !target_port)
			return bad_usage("--target '" + target + "': expected IPV4:PORT, e.g. 192.168.2.2:14550");
		target_host = ntohl(a.s_addr);
	}

	std::vector<MissionStep> steps;
	std::string err;
	if (!mission_load(mission_path, steps, err)) {
		std::fprintf(stderr, "divebuddy-vision: %s\n", err.c_str());
		return 2;
	}
	uint8_t key[DB_MAV_KEY_BYTES];
	const uint8_t *keyp = nullptr;
	if (!key_file.empty()) {
		char kerr[DB_MAV_ERR_LEN];
		if (db_mav_key_load(key_file.c_str(), key, kerr)) {
			std::fprintf(stderr, "divebuddy-vision: %s\n", kerr);
			return 2;
		}
		keyp = key;
	} else if (!allow_unsigned) {
		return bad_usage("no MAVLink signing key: pass --key FILE (divebuddy-keygen FILE), or "
				 "--allow-unsigned for development");
	}

	std::signal(SIGINT, on_signal);
	std::signal(SIGTERM, on_signal);
	std::signal(SIGPIPE, SIG_IGN);

	Link link;
	bool in_lockstep = !lockstep.empty();
	if (!link.open(in_lockstep ? 0 : port, in_lockstep, keyp, allow_unsigned, unix_now_us(), err)) {
		std::fprintf(stderr, "divebuddy-vision: %s\n", err.c_str());
		return 1;
	}
	MissionRunner runner(steps);
	uint64_t next_heartbeat_us = 0;

	if (in_lockstep) {
		LockstepClient lc;
		if (!lc.connect(lockstep, link.port(), err)) {
			std::fprintf(stderr, "divebuddy-vision: %s\n", err.c_str());
			return 1;
		}
		link.set_target(INADDR_LOOPBACK, lc.relay_port());
		uint64_t t_us, frame;
		uint32_t incoming;
		while (!g_stop && lc.next(t_us, incoming, frame, err)) {
			// Read exactly what the simulator relayed: what we know is a function of sim time.
			for (uint32_t i = 0; i < incoming; i++) {
				if (!link.receive(10000, t_us)) {
					std::fprintf(stderr, "divebuddy-vision: announced telemetry did not arrive\n");
					return 1;
				}
			}
			link.reset_sent();
			if (!runner.finished())
				act(link, runner, t_us, next_heartbeat_us);
			// The camera frame of this step.  The trackers and the marker detector arrive with
			// their issues; until then the frame is checked, so the simulator can prove the
			// stream delivers exactly what it rendered.
			uint64_t seen = 0, seen_sum = 0;
			db_frame_info info;
			if (const uint8_t *px = frame ? lc.frame(frame, info) : nullptr) {
				seen = frame;
				seen_sum = db_frame_checksum(px, (size_t)info.stride * info.height);
			}
			if (!lc.done(t_us, link.sent(), runner.finished(), runner.status(), seen, seen_sum, err))
				break;
		}
		if (!lc.ended() && !g_stop) {
			std::fprintf(stderr, "divebuddy-vision: %s\n", err.c_str());
			return 1;
		}
	} else {
		link.set_target(target_host, target_port);
		uint64_t start = mono_now_us(), period_us = (uint64_t)(period_s * 1e6), next = start;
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
