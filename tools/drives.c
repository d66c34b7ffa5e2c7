/* SPDX-License-Identifier: Apache-2.0 */
/*
 * divebuddy-drives: bring up the six leg drives on a CAN interface with the control stack's own
 * CANopen master, and say what happened: each node's boot-up, device name, PDO configuration and
 * CiA 402 state; with --enable, Operation Enabled and a hold at the current position for a while.
 * --nodes brings up fewer, or other ids: one drive on the bench, or a third-party drive.
 * For the robot's bench bring-up (docs/hardware.md) and the HIL suite (test/hil/canopen_boot.sh,
 * test/hil/canopen_interop.sh).
 * Exit status: 0 every drive got there, 1 one did not (the report says which), 2 usage.
 */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "../hal/linux/can_socketcan.h"
#include "../hal/linux/canopen_master.h"

#define TICK_US 1000

static void usage(FILE *f)
{
	fprintf(f,
		"usage: divebuddy-drives --can IFACE [--nodes ID,...] [--enable] [--hold S] [--timeout S] [--json FILE]\n"
		"  --can IFACE    the CAN interface (can0 on the robot, vcan0 in the HIL suite)\n"
		"  --nodes ID,... the drives' node ids, 1 to %d distinct ones in 1..127, legs 0, 1, ... in\n"
		"                 that order (default 11,12,13,14,15,16: config/aqua.ini [legs] can_node_id)\n"
		"  --enable       drive every leg to Operation Enabled, then hold its position\n"
		"  --hold S       how long to hold (default 2)\n"
		"  --timeout S    how long the drives may take to boot and configure (default 3)\n"
		"  --json FILE    write the result as JSON (per node: ready, state, name, counters)\n"
		"  --heartbeat-timeout-ms N, --pdo-timeout-ms N\n"
		"                 supervision timeouts (defaults 125 and 32: the control stack's); longer\n"
		"                 ones for a CPU that cannot keep real time (the HIL suite under QEMU)\n",
		CANOPEN_MAX_NODES);
}

/* "11,12,...": 1..CANOPEN_MAX_NODES distinct ids in 1..127; their count, or 0 if not so. */
static unsigned parse_nodes(const char *arg, uint8_t *ids)
{
	unsigned n = 0;
	const char *p = arg;
	for (;;) {
		char *end = NULL;
		if (*p < '0' || *p > '9')
			return 0; /* also "", ",", a sign or a space */
		long v = strtol(p, &end, 10);
		if (v < 1 || v > 127 || n == CANOPEN_MAX_NODES)
			return 0;
		for (unsigned k = 0; k < n; k++)
			if (ids[k] == v)
				return 0;
		ids[n++] = (uint8_t)v;
		if (*end == '\0')
			return n;
		if (*end != ',')
			return 0;
		p = end + 1;
	}
}

static uint64_t mono_us(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

/* Run the master at 1 kHz until done() or timeout_us; returns whether done() came. */
static bool run(struct canopen_master *m, uint64_t t0, uint64_t *now, uint64_t until_us,
		bool (*done)(const struct canopen_master *))
{
	struct timespec next;
	clock_gettime(CLOCK_MONOTONIC, &next);
	while (*now < until_us) {
		if (done && done(m))
			return true;
		next.tv_nsec += TICK_US * 1000;
		if (next.tv_nsec >= 1000000000) {
			next.tv_nsec -= 1000000000;
			next.tv_sec++;
		}
		while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL) == EINTR)
			;
		*now = mono_us() - t0;
		canopen_master_process(m, *now);
	}
	return done ? done(m) : true;
}

static bool all_enabled(const struct canopen_master *m)
{
	for (unsigned i = 0; i < m->cfg.n_nodes; i++) {
		struct canopen_drive_state st;
		if (canopen_master_get(m, i, &st) || st.state != CIA402_OPERATION_ENABLED || st.fault)
			return false;
	}
	return true;
}

int main(int argc, char **argv)
{
	const char *iface = NULL, *json = NULL;
	bool enable = false;
	double hold_s = 2, timeout_s = 3;
	long hb_timeout_ms = 0, pdo_timeout_ms = 0;
	uint8_t node_ids[CANOPEN_MAX_NODES];
	unsigned n_node_ids = 0; /* 0: the default six */
	static const struct option opts[] = {{"can", required_argument, 0, 'c'},   {"enable", no_argument, 0, 'e'},
					     {"hold", required_argument, 0, 'H'},  {"timeout", required_argument, 0, 't'},
					     {"json", required_argument, 0, 'j'},  {"help", no_argument, 0, 'h'},
					     {"heartbeat-timeout-ms", required_argument, 0, 'B'},
					     {"pdo-timeout-ms", required_argument, 0, 'P'},
					     {"nodes", required_argument, 0, 'n'},
					     {0, 0, 0, 0}};
	for (int o; (o = getopt_long(argc, argv, "", opts, NULL)) != -1;) {
		char *end = NULL;
		switch (o) {
		case 'c': iface = optarg; break;
		case 'e': enable = true; break;
		case 'j': json = optarg; break;
		case 'H':
		case 't': {
			double v = strtod(optarg, &end);
			if (!*optarg || *end || !(v >= 0 && v <= 3600)) {
				fprintf(stderr, "divebuddy-drives: --%s '%s': expected seconds in [0, 3600]\n",
					o == 'H' ? "hold" : "timeout", optarg);
				return 2;
			}
			*(o == 'H' ? &hold_s : &timeout_s) = v;
			break;
		}
		case 'B':
		case 'P': {
			long v = strtol(optarg, &end, 10);
			if (!*optarg || *end || v < 1 || v > 60000) {
				fprintf(stderr, "divebuddy-drives: --%s '%s': expected milliseconds in [1, 60000]\n",
					o == 'B' ? "heartbeat-timeout-ms" : "pdo-timeout-ms", optarg);
				return 2;
			}
			*(o == 'B' ? &hb_timeout_ms : &pdo_timeout_ms) = v;
			break;
		}
		case 'n':
			n_node_ids = parse_nodes(optarg, node_ids);
			if (!n_node_ids) {
				fprintf(stderr,
					"divebuddy-drives: --nodes '%s': expected 1 to %d distinct node ids in 1..127, "
					"comma-separated\n",
					optarg, CANOPEN_MAX_NODES);
				return 2;
			}
			break;
		case 'h': usage(stdout); return 0;
		default: usage(stderr); return 2;
		}
	}
	if (!iface || optind != argc) {
		fprintf(stderr, "divebuddy-drives: %s\n", iface ? "unexpected argument" : "--can IFACE is required");
		usage(stderr);
		return 2;
	}

	const uint64_t t0 = mono_us();
	char err[256];
	static struct can_socketcan can;
	if (can_socketcan_open(&can, iface, (int64_t)t0, 0, err)) {
		fprintf(stderr, "divebuddy-drives: %s\n", err);
		return 1;
	}
	static struct canopen_master m;
	struct canopen_master_config cfg;
	canopen_master_config_default(&cfg);
	if (hb_timeout_ms)
		cfg.heartbeat_timeout_ms = (uint32_t)hb_timeout_ms;
	if (pdo_timeout_ms)
		cfg.pdo_timeout_us = (uint32_t)pdo_timeout_ms * 1000u;
	if (n_node_ids) {
		cfg.n_nodes = n_node_ids;
		memcpy(cfg.node_id, node_ids, n_node_ids);
	}
	if (canopen_master_init(&m, &cfg, &can.port, err)) {
		fprintf(stderr, "divebuddy-drives: %s\n", err);
		can_socketcan_close(&can);
		return 1;
	}
	printf("divebuddy-drives: %s, %u nodes, SYNC every %u us, worst-case bus load %.3f of %u bit/s\n", iface,
	       cfg.n_nodes, cfg.sync_period_us, canopen_bus_load_worst(&cfg), cfg.bitrate_bps);
	uint64_t now = 0;
	canopen_master_start(&m, now);
	bool ready = run(&m, t0, &now, (uint64_t)(timeout_s * 1e6), canopen_master_all_ready);
	uint64_t ready_us = now;
	bool enabled = false;
	if (ready && enable) {
		for (unsigned i = 0; i < cfg.n_nodes; i++)
			(void)canopen_master_enable(&m, i);
		enabled = run(&m, t0, &now, now + 1000000, all_enabled);
		/* Hold where each leg is: setpoints every tick, as the control stack sends them. */
		double at[CANOPEN_MAX_NODES];
		for (unsigned i = 0; i < cfg.n_nodes; i++) {
			struct canopen_drive_state st;
			at[i] = canopen_master_get(&m, i, &st) == 0 ? st.angle_rad : 0;
		}
		uint64_t until = now + (uint64_t)(hold_s * 1e6);
		while (enabled && now < until) {
			for (unsigned i = 0; i < cfg.n_nodes; i++)
				(void)canopen_master_set_target(&m, i, at[i], 0, 5);
			(void)run(&m, t0, &now, now + TICK_US, NULL);
			enabled = all_enabled(&m);
		}
		for (unsigned i = 0; i < cfg.n_nodes; i++)
			(void)canopen_master_disable(&m, i);
		(void)run(&m, t0, &now, now + 50000, NULL);
	}

	bool ok = ready && (!enable || enabled);
	FILE *j = json ? fopen(json, "w") : NULL;
	if (json && !j)
		fprintf(stderr, "divebuddy-drives: cannot write %s: %s\n", json, strerror(errno));
	if (j)
		fprintf(j, "{\"interface\": \"%s\", \"ok\": %s, \"ready_ms\": %.1f, \"nodes\": [", iface,
			ok ? "true" : "false", ready ? ready_us / 1000.0 : -1.0);
	for (unsigned i = 0; i < cfg.n_nodes; i++) {
		struct canopen_drive_state st;
		int rc = canopen_master_get(&m, i, &st);
		const struct canopen_node *n = &m.node[i];
		char name[CANOPEN_NAME_LEN]; /* what the drive said, safe for a terminal and JSON */
		size_t k = 0;
		for (; k + 1 < sizeof name && n->device_name[k]; k++) {
			char ch = n->device_name[k];
			name[k] = ch < 0x20 || ch == 0x7f || ch == '"' || ch == '\\' ? '?' : ch;
		}
		name[k] = '\0';
		printf("  node %3u (leg %u): %-6s %-24s boot-ups %u  EMCY %u (last 0x%04x)  %s\n", n->id, i,
		       rc == 0 && st.ready ? "ready" : "NOT", rc == 0 ? cia402_state_name(st.state) : "no PDO",
		       n->bootups, rc == 0 ? st.emcy_count : 0, rc == 0 ? st.emcy_code : 0, name);
		if (j)
			fprintf(j, "%s{\"id\": %u, \"ready\": %s, \"state\": \"%s\", \"name\": \"%s\", \"bootups\": %u}",
				i ? ", " : "", n->id, rc == 0 && st.ready ? "true" : "false",
				rc == 0 ? cia402_state_name(st.state) : "none", name, n->bootups);
	}
	const struct canopen_master_stats *s = &m.stats;
	printf("  frames rx %u tx %u, SYNC %u, SDO timeouts %u aborts %u, heartbeat losses %u, PDO timeouts %u, "
	       "error frames %u\n",
	       s->rx_frames, s->tx_frames, s->sync_sent, s->sdo_timeouts, s->sdo_aborts_rx, s->heartbeat_losses,
	       s->pdo_timeouts, s->rx_error_frames);
	printf("divebuddy-drives: %s\n", !ready ? "NOT all drives configured" :
					 enable && !enabled ? "NOT all drives enabled" : enable ? "all enabled and held" : "all ready");
	if (j) {
		fprintf(j, "], \"rx_frames\": %u, \"tx_frames\": %u, \"heartbeat_losses\": %u, \"pdo_timeouts\": %u}\n",
			s->rx_frames, s->tx_frames, s->heartbeat_losses, s->pdo_timeouts);
		fclose(j);
	}
	can_socketcan_close(&can);
	return ok ? 0 : 1;
}
