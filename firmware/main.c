/* SPDX-License-Identifier: Apache-2.0 */
/* divebuddy-control: the control stack's process.  Start-up (arguments, configuration, HAL),
 * then the fixed-rate loop on the HAL clock until the time source ends or a signal stops it. */
#include <errno.h>
#include <getopt.h>
#include <limits.h>
#include <sched.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "blackbox.h"
#include "control.h"
#include "db_mav.h"
#include "db_robot.h"
#include "hal.h"
#include "hal_backends.h"
#include "loopstats.h"
#include "rt.h"

static volatile sig_atomic_t stop_requested;

static void on_signal(int sig)
{
	(void)sig;
	stop_requested = 1;
}

static int parse_long(const char *s, long lo, long hi, long *out)
{
	char *end;
	errno = 0;
	long v = strtol(s, &end, 10);
	if (!*s || *end || errno || v < lo || v > hi)
		return -EINVAL;
	*out = v;
	return 0;
}

static int bad_value(const char *opt, const char *value, const char *expected)
{
	fprintf(stderr, "divebuddy-control: %s '%s': expected %s\n", opt, value, expected);
	return 2;
}

static void tick(void *user, uint64_t now_us)
{
	control_tick(user, now_us);
}

/* Wake-up latency at 1 us resolution over the same range as cyclictest -h 10000, so a benchmark
 * compares the two with one method (tools/bench-rt.sh). */
#define WAKE_HIST_US 10000
static uint32_t wake_hist[WAKE_HIST_US];
static uint64_t wake_hist_overflow;

static void json_stats(FILE *f, const char *name, const struct loopstats *s, bool overruns)
{
	struct loopstats_summary m;
	loopstats_summarize(s, &m);
	fprintf(f, "\"%s\": {\"count\": %llu, \"min\": %u, \"mean\": %u, \"p99\": %u, \"max\": %u", name,
		(unsigned long long)m.count, m.min_ns, m.mean_ns, m.p99_ns, m.max_ns);
	if (overruns)
		fprintf(f, ", \"overruns\": %llu", (unsigned long long)m.overruns);
	fprintf(f, "}");
}

static int write_stats_json(const char *path, const char *backend, const struct rt_loop *l,
			    const struct rt_report *rt, bool rt_applied, int cpu,
			    const struct control *ctl, const struct hal_board *board)
{
	FILE *f = fopen(path, "w");
	if (!f)
		return -errno;
	fprintf(f, "{\"backend\": \"%s\", \"period_ns\": %llu, \"ticks\": %llu, \"missed_periods\": %llu, "
		   "\"overrun_trips\": %llu, ",
		backend, (unsigned long long)l->period_us * 1000, (unsigned long long)l->ticks,
		(unsigned long long)l->missed, (unsigned long long)l->overrun.trips);
	fprintf(f, "\"rt\": {\"applied\": %s, \"scheduler\": \"%s\", \"priority\": %d, \"cpu\": %d, "
		   "\"memory_locked\": %s}, ",
		rt_applied ? "true" : "false", rt->policy == SCHED_FIFO ? "SCHED_FIFO" : "normal",
		rt->priority, rt->affinity == RT_ON ? cpu : -1, rt->memory == RT_ON ? "true" : "false");
	json_stats(f, "wake_latency_ns", &l->wake, false);
	fprintf(f, ", ");
	json_stats(f, "tick_duration_ns", &l->tick, true);
	fprintf(f, ", \"wake_latency_us_histogram\": {\"overflow\": %llu, \"counts\": [",
		(unsigned long long)wake_hist_overflow);
	const char *sep = "";
	for (unsigned i = 0; i < WAKE_HIST_US; i++)
		if (wake_hist[i]) {
			fprintf(f, "%s[%u, %u]", sep, i, wake_hist[i]);
			sep = ", ";
		}
	fprintf(f, "]}, \"mav\": {\"rx_datagrams\": %llu, \"rx_messages\": %llu}",
		(unsigned long long)ctl->mav.stats.rx_datagrams,
		(unsigned long long)ctl->mav.stats.rx_messages);
	struct hal_udp_stats u;
	if (hal_udp_link_stats(&board->link, &u) == 0)
		fprintf(f, ", \"udp\": {\"rx_datagrams\": %llu, \"rx_dropped\": %llu, \"rx_truncated\": %llu, "
			   "\"tx_datagrams\": %llu, \"tx_dropped\": %llu}",
			(unsigned long long)u.rx_datagrams, (unsigned long long)u.rx_dropped,
			(unsigned long long)u.rx_truncated, (unsigned long long)u.tx_datagrams,
			(unsigned long long)u.tx_dropped);
	fprintf(f, "}\n");
	return fclose(f) ? -errno : 0;
}

static void usage(FILE *f)
{
	fprintf(f,
		"usage: divebuddy-control [options]\n"
		"The divebuddy control stack: the 1 kHz loop that swims the robot and keeps it safe.\n"
		"\n"
		"  -c, --config FILE     runtime configuration (default config/control.ini)\n"
		"  -r, --robot FILE      robot description (default config/aqua.ini)\n"
		"  -b, --backend NAME    HAL backend: sim | fake | host | linux (overrides [hal] backend);\n"
		"                        host = fake devices with the real clock and a real UDP link, to\n"
		"                        run the stack in real time on a PC; linux = the robot's devices\n"
		"      --hardware FILE   linux backend: the device wiring (overrides [hal] hardware_file,\n"
		"                        default config/hardware.ini)\n"
		"  -s, --sim-socket PATH simulator socket (overrides [hal] sim_socket)\n"
		"      --udp-port [ADDR:]PORT  host and linux backends: where MAVLink is received\n"
		"                        (host default " HAL_UDP_DEFAULT_BIND "; linux: [link] bind)\n"
		"      --udp-peer HOST:PORT    host and linux backends: where telemetry goes\n"
		"                        (host default " HAL_UDP_DEFAULT_PEER "; linux: [link] peer)\n"
		"      --rt-priority N   SCHED_FIFO priority 1..99, 0 = normal (overrides [loop] priority)\n"
		"      --cpu N           pin the loop to CPU N, -1 = any (overrides [loop] cpu)\n"
		"      --run-for S       stop after S seconds of loop time\n"
		"      --stats-json FILE at exit, write the loop's timing (wake-up latency, tick\n"
		"                        duration, missed periods) to FILE as one JSON object\n"
		"  -k, --key FILE        MAVLink signing key (overrides [link] key_file)\n"
		"      --blackbox PATH   black box: a folder (one file per run, named by its start\n"
		"                        time) or a new file (overrides [blackbox] path)\n"
		"      --oled-png FILE   host and fake backends: at exit, save the OLED's last frame\n"
		"                        as a PNG (4x, lit pixels white)\n"
		"      --allow-unsigned  development only: accept unsigned MAVLink\n"
		"  -q, --quiet           no start-up and shutdown lines on stderr\n"
		"  -h, --help            this text\n"
		"\n"
		"Exit status: 0 when the time source ended or a signal stopped it, 1 on a runtime\n"
		"error, 2 on a usage or configuration error.\n");
}

int main(int argc, char **argv)
{
	const char *config_path = "config/control.ini", *robot_path = "config/aqua.ini";
	const char *backend = NULL, *sim_socket = NULL, *key_file = NULL;
	const char *udp_bind = NULL, *udp_peer = NULL, *stats_json = NULL, *bb_path = NULL;
	const char *hardware = NULL, *oled_png = NULL;
	bool allow_unsigned = false, quiet = false;
	long rt_priority = LONG_MIN, rt_cpu = LONG_MIN;
	double run_for_s = 0;
	static const struct option opts[] = {
		{"config", required_argument, 0, 'c'},  {"robot", required_argument, 0, 'r'},
		{"backend", required_argument, 0, 'b'}, {"sim-socket", required_argument, 0, 's'},
		{"key", required_argument, 0, 'k'},     {"allow-unsigned", no_argument, 0, 'U'},
		{"quiet", no_argument, 0, 'q'},         {"help", no_argument, 0, 'h'},
		{"udp-port", required_argument, 0, 'P'}, {"udp-peer", required_argument, 0, 'E'},
		{"rt-priority", required_argument, 0, 'R'}, {"cpu", required_argument, 0, 'C'},
		{"run-for", required_argument, 0, 'T'}, {"stats-json", required_argument, 0, 'J'},
		{"blackbox", required_argument, 0, 'B'}, {"hardware", required_argument, 0, 'H'},
		{"oled-png", required_argument, 0, 'O'},
		{0, 0, 0, 0},
	};
	int o;
	opterr = 0;
	while ((o = getopt_long(argc, argv, ":c:r:b:s:k:qh", opts, NULL)) != -1) {
		switch (o) {
		case 'c': config_path = optarg; break;
		case 'r': robot_path = optarg; break;
		case 'b': backend = optarg; break;
		case 's': sim_socket = optarg; break;
		case 'k': key_file = optarg; break;
		case 'U': allow_unsigned = true; break;
		case 'q': quiet = true; break;
		case 'P': udp_bind = optarg; break;
		case 'E': udp_peer = optarg; break;
		case 'J': stats_json = optarg; break;
		case 'B': bb_path = optarg; break;
		case 'H': hardware = optarg; break;
		case 'O': oled_png = optarg; break;
		case 'R':
			if (parse_long(optarg, 0, 99, &rt_priority))
				return bad_value("--rt-priority", optarg, "0..99");
			break;
		case 'C':
			if (parse_long(optarg, -1, 1023, &rt_cpu))
				return bad_value("--cpu", optarg, "-1..1023");
			break;
		case 'T': {
			char *end;
			run_for_s = strtod(optarg, &end);
			if (!*optarg || *end || !(run_for_s > 0) || run_for_s > 1e7)
				return bad_value("--run-for", optarg, "seconds > 0");
			break;
		}
		case 'h': usage(stdout); return 0;
		case ':':
			fprintf(stderr, "divebuddy-control: option '%s' needs a value\n", argv[optind - 1]);
			usage(stderr);
			return 2;
		default:
			fprintf(stderr, "divebuddy-control: unknown option '%s'\n", argv[optind - 1]);
			usage(stderr);
			return 2;
		}
	}
	if (optind < argc) {
		fprintf(stderr, "divebuddy-control: unexpected argument '%s'\n", argv[optind]);
		usage(stderr);
		return 2;
	}

	static struct db_robot robot;
	static struct control_config cfg;
	char err[DB_ROBOT_ERR_LEN > CONTROL_CONFIG_ERR_LEN ? DB_ROBOT_ERR_LEN : CONTROL_CONFIG_ERR_LEN];
	if (db_robot_load(robot_path, &robot, err)) {
		fprintf(stderr, "divebuddy-control: %s\n", err);
		return 2;
	}
	if (control_config_load(config_path, &cfg, err)) {
		fprintf(stderr, "divebuddy-control: %s\n", err);
		return 2;
	}
#define OVERRIDE(field, value)                                                                     \
	do {                                                                                       \
		if ((value) && snprintf(cfg.field, sizeof cfg.field, "%s", (value)) >= (int)sizeof cfg.field) { \
			fprintf(stderr, "divebuddy-control: %s: value too long\n", #field);        \
			return 2;                                                                  \
		}                                                                                  \
	} while (0)
	OVERRIDE(backend, backend);
	OVERRIDE(sim_socket, sim_socket);
	OVERRIDE(key_file, key_file);
	OVERRIDE(hardware_file, hardware);
	if (allow_unsigned)
		cfg.allow_unsigned = true;
	if (rt_priority != LONG_MIN)
		cfg.rt_priority = (int)rt_priority;
	if (rt_cpu != LONG_MIN)
		cfg.rt_cpu = (int)rt_cpu;
	bool host = !strcmp(cfg.backend, "host"), linux_board = !strcmp(cfg.backend, "linux");
	if ((udp_bind || udp_peer) && !host && !linux_board) {
		fprintf(stderr, "divebuddy-control: --udp-port and --udp-peer need --backend host or linux\n");
		return 2;
	}
	if (oled_png && !host && strcmp(cfg.backend, "fake")) {
		fprintf(stderr, "divebuddy-control: --oled-png needs --backend host or fake (the simulator "
				"saves the sim backend's OLED in its run folder)\n");
		return 2;
	}
	if (hardware && !linux_board) {
		fprintf(stderr, "divebuddy-control: --hardware needs --backend linux\n");
		return 2;
	}

	uint8_t key[DB_MAV_KEY_BYTES];
	const uint8_t *keyp = NULL;
	if (cfg.key_file[0]) {
		char kerr[DB_MAV_ERR_LEN];
		if (db_mav_key_load(cfg.key_file, key, kerr)) {
			fprintf(stderr, "divebuddy-control: %s\n", kerr);
			return 2;
		}
		keyp = key;
	} else if (!cfg.allow_unsigned) {
		fprintf(stderr, "divebuddy-control: no MAVLink signing key: set [link] key_file in %s or "
				"pass --key FILE (make one with divebuddy-keygen FILE); --allow-unsigned is "
				"for development only\n", config_path);
		return 2;
	}

	struct hal_board_config bcfg = {.backend = cfg.backend, .sim_socket = cfg.sim_socket,
					.hardware_file = cfg.hardware_file};
	static struct hal_board board;
	char herr[256];
	/* The host board's UDP addresses are command-line only ([hal] has no keys for them yet);
	 * the linux board's are in its hardware file ([link]), and the flags override them. */
	struct hal_udp_config ucfg = {.bind = udp_bind, .peer = udp_peer};
	int rc = host		 ? hal_host_open_udp(&bcfg, &ucfg, &board, herr)
		 : linux_board ? hal_linux_open_udp(&bcfg, &ucfg, &board, herr)
			       : hal_board_open(&bcfg, &board, herr);
	if (rc) {
		fprintf(stderr, "divebuddy-control: %s\n", herr);
		return rc == -EINVAL ? 2 : 1;
	}
	char desc[512];
	if (linux_board && !quiet && hal_linux_describe(&board, desc, sizeof desc) == 0)
		fprintf(stderr, "divebuddy-control: %s\n", desc);

	struct timespec wall;
	clock_gettime(CLOCK_REALTIME, &wall);
	static struct control ctl;
	if (control_init(&ctl, &robot, &cfg, &board, keyp,
			 (uint64_t)wall.tv_sec * 1000000u + (uint64_t)wall.tv_nsec / 1000)) {
		fprintf(stderr, "divebuddy-control: invalid link configuration\n");
		hal_board_close(&board);
		return 2;
	}
	memset(key, 0, sizeof key);

	struct sigaction sa = {.sa_handler = on_signal};
	sigaction(SIGINT, &sa, NULL);
	sigaction(SIGTERM, &sa, NULL);
	if (!quiet)
		fprintf(stderr, "divebuddy-control: %s backend, %.0f Hz, MAVLink %s\n", cfg.backend,
			cfg.rate_hz, keyp ? "signed" : "UNSIGNED (development)");

	/* The black box, before the loop is pinned: its writer thread must not share the loop's CPU
	 * or inherit SCHED_FIFO. */
	static struct blackbox bb;
	bool bb_open = false;
	const char *bbp = bb_path ? bb_path : cfg.blackbox_path;
	if (bbp && *bbp) {
		char bberr[256];
		uint64_t now0 = 0;
		hal_clock_now(&board.clock, &now0);
		struct blackbox_config bc = {.start_t_us = now0, .robot_id = robot.name, .firmware_id = "divebuddy"};
		if (blackbox_open(&bb, bbp, &bc, bberr)) {
			fprintf(stderr, "divebuddy-control: black box %s: %s (running without it)\n", bbp, bberr);
		} else {
			bb_open = true;
			ctl.bb = &bb;
			if (!quiet)
				fprintf(stderr, "divebuddy-control: black box %s\n", blackbox_path(&bb));
		}
	} else if (!quiet) {
		fprintf(stderr, "divebuddy-control: no black box ([blackbox] path or --blackbox)\n");
	}

	/* Real-time set-up, only where the clock is real: under the sim backend sleep_until is the
	 * lockstep exchange, and the fake clock jumps; neither has a latency worth measuring, and
	 * a never-sleeping loop must not run at SCHED_FIFO. */
	bool rt_applies = strcmp(cfg.backend, "sim") && strcmp(cfg.backend, "fake");
	struct rt_report rtr = {.policy = SCHED_OTHER, .pm_qos_fd = -1};
	char rtmsg[512];
	if (rt_applies) {
		/* A SCHED_FIFO loop also wants fast wake-ups from idle (as cyclictest asks). */
		struct rt_config rcfg = {.priority = cfg.rt_priority, .cpu = cfg.rt_cpu,
					 .lock_memory = cfg.lock_memory,
					 .cpu_dma_latency_us = cfg.rt_priority > 0 ? 0 : -1};
		rc = rt_setup(&rcfg, &rtr, rtmsg, sizeof rtmsg);
		if (rc && rc != -EPERM) {
			fprintf(stderr, "divebuddy-control: real-time set-up: %s\n", rtmsg);
			control_stop(&ctl);
			hal_board_close(&board);
			return 2;
		}
		if (!quiet || rc)
			fprintf(stderr, "divebuddy-control: real-time: %s\n", rtmsg);
	} else if (!quiet) {
		fprintf(stderr, "divebuddy-control: real-time set-up skipped: the %s backend's clock %s\n",
			cfg.backend, !strcmp(cfg.backend, "sim")
					     ? "is the lockstep exchange (loop latency figures are meaningless)"
					     : "does not sleep");
	}

	static struct rt_loop loop;
	uint64_t start;
	hal_clock_now(&board.clock, &start);
	rt_loop_init(&loop, ctl.period_us, start, (uint32_t)cfg.overrun_limit,
		     (uint64_t)(cfg.overrun_window_s * 1e6));
	ctl.loop = &loop; /* its overrun detector feeds the overrun failsafe, its stats telemetry */
	uint64_t run_for_us = (uint64_t)(run_for_s * 1e6);
	int exit_code = 0;
	while (!stop_requested) {
		if (run_for_us && loop.deadline_us - loop.start_us >= run_for_us)
			break;
		uint64_t deadline = loop.deadline_us;
		rc = rt_loop_step(&loop, &board.clock, tick, &ctl);
		if (rc == -EINTR)
			continue;
		if (rc == -ESHUTDOWN)
			break;
		if (rc) {
			fprintf(stderr, "divebuddy-control: clock failed: %s\n", strerror(-rc));
			exit_code = 1;
			break;
		}
		uint64_t lat = loop.last_wake_us > deadline ? loop.last_wake_us - deadline : 0;
		if (lat < WAKE_HIST_US)
			wake_hist[lat]++;
		else
			wake_hist_overflow++;
	}
	rt_loop_interval(&loop, NULL, NULL); /* fold the last interval into the run's totals */
	control_stop(&ctl);
	if (bb_open) {
		ctl.bb = NULL;
		if (blackbox_close(&bb))
			fprintf(stderr, "divebuddy-control: black box: closing failed (records may be missing)\n");
	}
	if (oled_png) {
		struct hal_fake *f = host ? hal_host_fake(&board) : hal_fake_of(&board);
		rc = f ? hal_fake_display_save_png(f, oled_png) : -ENODEV;
		if (rc) {
			fprintf(stderr, "divebuddy-control: --oled-png %s: %s\n", oled_png, strerror(-rc));
			exit_code = 1;
		}
	}
	if (stats_json) {
		rc = write_stats_json(stats_json, cfg.backend, &loop, &rtr, rt_applies, cfg.rt_cpu, &ctl, &board);
		if (rc) {
			fprintf(stderr, "divebuddy-control: --stats-json %s: %s\n", stats_json, strerror(-rc));
			exit_code = 1;
		}
	}
	if (!quiet) {
		struct loopstats_summary w;
		loopstats_summarize(&loop.wake, &w);
		fprintf(stderr, "divebuddy-control: wake-up latency mean %.1f us, p99 %.1f us, max %.1f us; "
				"%llu overrun alarm(s)\n",
			w.mean_ns / 1e3, w.p99_ns / 1e3, w.max_ns / 1e3,
			(unsigned long long)loop.overrun.trips);
		char bus[320];
		if (hal_board_report(&board, bus, sizeof bus))
			fprintf(stderr, "divebuddy-control: %s\n", bus);
		struct hal_udp_stats u;
		if (hal_udp_link_stats(&board.link, &u) == 0)
			fprintf(stderr, "divebuddy-control: udp port %u: rx %llu datagrams, %llu dropped "
					"(queue full), %llu truncated; tx %llu, %llu dropped\n",
				u.port, (unsigned long long)u.rx_datagrams, (unsigned long long)u.rx_dropped,
				(unsigned long long)u.rx_truncated, (unsigned long long)u.tx_datagrams,
				(unsigned long long)u.tx_dropped);
	}
	if (!quiet) {
		uint64_t refused = 0;
		for (unsigned i = OPERATOR_WIRE_OK + 1; i < OPERATOR_WIRE_VERDICTS; i++)
			refused += ctl.count.operator_wire[i];
		fprintf(stderr, "divebuddy-control: operator lines from the vision stack: %llu shown, %llu refused\n",
			(unsigned long long)ctl.count.operator_wire[OPERATOR_WIRE_OK], (unsigned long long)refused);
	}
	if (!quiet)
		fprintf(stderr,
			"divebuddy-control: stopped after %llu ticks (%llu missed); link rx %llu ok, %llu "
			"rejected\n",
			(unsigned long long)ctl.count.ticks, (unsigned long long)loop.missed,
			(unsigned long long)ctl.mav.stats.rx_messages,
			(unsigned long long)(ctl.mav.stats.rx_bad_crc + ctl.mav.stats.rx_unsigned +
					     ctl.mav.stats.rx_bad_signature + ctl.mav.stats.rx_replay +
					     ctl.mav.stats.rx_foreign + ctl.mav.stats.rx_truncated));
	hal_board_close(&board);
	return exit_code;
}
