/* SPDX-License-Identifier: Apache-2.0 */
/*
 * divebuddy-cmd: a small scripted MAVLink peer for the control stack over UDP, signed, speaking
 * as the vision stack (or a ground station): heartbeats at 1 Hz, the latest depth target and
 * surge at 10 Hz as a visual servo sends them, and commands from the command line, printing what
 * the control stack answers (COMMAND_ACK, STATUSTEXT).  For bench bring-up and the HIL suite.
 *
 *   divebuddy-cmd --key FILE [--to HOST:PORT] [--listen [ADDR:]PORT] [--as vision|gcs] STEP...
 *   STEP: arm | disarm | depth M | surge X | wait S | expect TEXT S
 *
 * Exit status: 0 every step succeeded (a command accepted, an expected text seen in time), 1 one
 * did not (which one is printed), 2 usage.
 */
#include <arpa/inet.h>
#include <errno.h>
#include <math.h>
#include <netinet/in.h>
#include <poll.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "db_mav.h"

struct peer {
	int fd;
	struct sockaddr_in to;
	struct db_mav mav;
	uint64_t t0_us, next_hb_us, next_servo_us;
	bool have_depth, have_surge;
	float depth_m, surge;
	/* what came back */
	int ack_result;          /* the last COMMAND_ACK's result for the command waited on, -1 none */
	uint16_t ack_command;
	char last_text[64];
	bool text_seen;          /* a text matched the expect pattern */
	const char *pattern;
	/* Every text received, so that one that came during an earlier step still counts for a
	 * later expect (an expect consumes texts up to and including the one it matched). */
	char history[64][64];
	unsigned n_history, consumed;
};

/* Does a text not yet consumed match p->pattern?  Consumes up to it. */
static bool match_history(struct peer *p)
{
	unsigned n = p->n_history < 64 ? p->n_history : 64;
	for (unsigned k = p->consumed; k < p->n_history; k++)
		if (p->n_history - k <= n && strstr(p->history[k % 64], p->pattern)) {
			p->consumed = k + 1;
			return true;
		}
	return false;
}

static uint64_t mono_us(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

static uint64_t unix_us(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_REALTIME, &ts);
	return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

static int parse_addr(const char *s, struct sockaddr_in *a)
{
	char host[64] = "127.0.0.1";
	const char *colon = strrchr(s, ':'), *port = s;
	if (colon) {
		size_t n = (size_t)(colon - s);
		if (!n || n >= sizeof host)
			return -1;
		memcpy(host, s, n);
		host[n] = 0;
		port = colon + 1;
	}
	char *end;
	long p = strtol(port, &end, 10);
	memset(a, 0, sizeof *a);
	a->sin_family = AF_INET;
	a->sin_port = htons((uint16_t)p);
	if (!*port || *end || p < 1 || p > 65535 || inet_pton(AF_INET, strcmp(host, "localhost") ? host : "127.0.0.1", &a->sin_addr) != 1)
		return -1;
	return 0;
}

static void send_msg(struct peer *p, const mavlink_message_t *m)
{
	uint8_t buf[MAVLINK_MAX_PACKET_LEN];
	uint16_t n = db_mav_serialize(&p->mav, m, buf);
	(void)sendto(p->fd, buf, n, 0, (struct sockaddr *)&p->to, sizeof p->to);
}

static void on_msg(void *user, const mavlink_message_t *m)
{
	struct peer *p = user;
	if (m->msgid == MAVLINK_MSG_ID_COMMAND_ACK) {
		mavlink_command_ack_t a;
		mavlink_msg_command_ack_decode(m, &a);
		printf("  <- COMMAND_ACK %u result %u\n", a.command, a.result);
		if (a.command == p->ack_command)
			p->ack_result = a.result;
	} else if (m->msgid == MAVLINK_MSG_ID_STATUSTEXT) {
		mavlink_statustext_t t;
		mavlink_msg_statustext_decode(m, &t);
		char text[sizeof t.text + 1];
		memcpy(text, t.text, sizeof t.text);
		text[sizeof t.text] = 0;
		printf("  <- STATUSTEXT %u %s\n", t.severity, text);
		snprintf(p->last_text, sizeof p->last_text, "%s", text);
		snprintf(p->history[p->n_history % 64], sizeof p->history[0], "%s", text);
		p->n_history++;
		if (p->pattern && !p->text_seen)
			p->text_seen = match_history(p);
	}
	fflush(stdout);
}

/* Serve the link for ms: receive and print, heartbeat and servo messages on time. */
static void serve(struct peer *p, int ms, bool (*done)(const struct peer *))
{
	uint64_t until = mono_us() + (uint64_t)ms * 1000u;
	for (;;) {
		uint64_t now = mono_us();
		if (now >= until || (done && done(p)))
			return;
		db_mav_tick(&p->mav, now - p->t0_us);
		mavlink_message_t m;
		if (now >= p->next_hb_us) {
			p->next_hb_us = now + 1000000;
			mavlink_msg_heartbeat_pack_status(p->mav.sysid, p->mav.compid, db_mav_tx(&p->mav), &m,
							  MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID, 0, 0,
							  MAV_STATE_ACTIVE);
			send_msg(p, &m);
		}
		if (now >= p->next_servo_us) {
			p->next_servo_us = now + 100000;
			if (p->have_depth) {
				mavlink_msg_set_position_target_local_ned_pack_status(
					p->mav.sysid, p->mav.compid, db_mav_tx(&p->mav), &m, (uint32_t)(now / 1000), DB_MAV_SYSID,
					DB_MAV_COMPID_CONTROL, MAV_FRAME_LOCAL_NED, 0xffb, 0, 0, p->depth_m, 0, 0, 0, 0, 0, 0, 0, 0);
				send_msg(p, &m);
			}
			if (p->have_surge) {
				mavlink_msg_manual_control_pack_status(p->mav.sysid, p->mav.compid, db_mav_tx(&p->mav), &m,
								       DB_MAV_SYSID, (int16_t)lrintf(p->surge * 1000), 0, 500, 0,
								       0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0);
				send_msg(p, &m);
			}
		}
		struct pollfd pf = {.fd = p->fd, .events = POLLIN};
		if (poll(&pf, 1, 10) > 0) {
			uint8_t buf[2048];
			ssize_t n;
			while ((n = recv(p->fd, buf, sizeof buf, MSG_DONTWAIT)) > 0)
				db_mav_parse(&p->mav, buf, (size_t)n, mono_us() - p->t0_us, on_msg, p);
		}
	}
}

static bool acked(const struct peer *p) { return p->ack_result >= 0; }
static bool seen(const struct peer *p) { return p->text_seen; }

static bool command(struct peer *p, uint16_t cmd, float param1)
{
	mavlink_message_t m;
	p->ack_command = cmd;
	p->ack_result = -1;
	for (int attempt = 0; attempt < 3 && !acked(p); attempt++) {
		mavlink_msg_command_long_pack_status(p->mav.sysid, p->mav.compid, db_mav_tx(&p->mav), &m, DB_MAV_SYSID,
						     DB_MAV_COMPID_CONTROL, cmd, (uint8_t)attempt, param1, 0, 0, 0, 0, 0, 0);
		send_msg(p, &m);
		serve(p, 1000, acked);
	}
	return p->ack_result == MAV_RESULT_ACCEPTED;
}

static void usage(FILE *f)
{
	fprintf(f, "usage: divebuddy-cmd --key FILE [--to HOST:PORT] [--listen [ADDR:]PORT] [--as vision|gcs] STEP...\n"
		   "  --to      the control stack's MAVLink port (default 127.0.0.1:14660)\n"
		   "  --listen  where its telemetry comes (its peer; default 127.0.0.1:14661)\n"
		   "  STEP      arm | disarm | depth M (0..100) | surge X (-1..1) | wait S | expect TEXT S\n"
		   "            (S in seconds, 0..3600)\n");
}

/* Run (or with dry, only check) the steps argv[i..argc).  0 done, 1 a step failed, 2 a bad step. */
static int run_steps(struct peer *p, int argc, char **argv, int i, bool dry)
{
	for (; i < argc; i++) {
		const char *s = argv[i];
		char *end = NULL;
		bool ok = true;
		if (!strcmp(s, "arm") || !strcmp(s, "disarm")) {
			if (dry)
				continue;
			printf("-> %s\n", s);
			ok = command(p, MAV_CMD_COMPONENT_ARM_DISARM, !strcmp(s, "arm") ? 1.0f : 0.0f);
		} else if ((!strcmp(s, "depth") || !strcmp(s, "surge") || !strcmp(s, "wait")) && i + 1 < argc) {
			double v = strtod(argv[++i], &end);
			double lo = s[0] == 'd' ? 0 : s[0] == 's' ? -1 : 0, hi = s[0] == 'd' ? 100 : s[0] == 's' ? 1 : 3600;
			if (*end || !isfinite(v) || v < lo || v > hi) {
				fprintf(stderr, "divebuddy-cmd: %s '%s': expected a number in [%g, %g]\n", s, argv[i], lo, hi);
				return 2;
			}
			if (dry)
				continue;
			printf("-> %s %g\n", s, v);
			if (s[0] == 'd') {
				p->depth_m = (float)v;
				p->have_depth = true;
			} else if (s[0] == 's') {
				p->surge = (float)v;
				p->have_surge = true;
			} else {
				serve(p, (int)(v * 1000), NULL);
			}
		} else if (!strcmp(s, "expect") && i + 2 < argc) {
			p->pattern = argv[++i];
			double secs = strtod(argv[++i], &end);
			if (*end || !(secs >= 0 && secs <= 3600)) {
				fprintf(stderr, "divebuddy-cmd: expect '%s' '%s': expected TEXT SECONDS\n", p->pattern, argv[i]);
				return 2;
			}
			if (dry) {
				p->pattern = NULL;
				continue;
			}
			printf("-> expect \"%s\" within %g s\n", p->pattern, secs);
			p->text_seen = match_history(p); /* it may have come already */
			if (!p->text_seen)
				serve(p, (int)(secs * 1000), seen);
			ok = p->text_seen;
			p->pattern = NULL;
		} else {
			fprintf(stderr, "divebuddy-cmd: bad step '%s'\n", s);
			usage(stderr);
			return 2;
		}
		if (!ok) {
			printf("divebuddy-cmd: step '%s' failed (last text: %s)\n", s, p->last_text);
			return 1;
		}
	}
	return 0;
}

int main(int argc, char **argv)
{
	const char *key_path = NULL, *to = "127.0.0.1:14660", *listen_at = "127.0.0.1:14661", *as = "vision";
	int i = 1;
	for (; i < argc && !strncmp(argv[i], "--", 2); i += 2) {
		if (!strcmp(argv[i], "--help")) {
			usage(stdout);
			return 0;
		}
		if (i + 1 >= argc) {
			fprintf(stderr, "divebuddy-cmd: %s needs a value\n", argv[i]);
			return 2;
		}
		if (!strcmp(argv[i], "--key"))
			key_path = argv[i + 1];
		else if (!strcmp(argv[i], "--to"))
			to = argv[i + 1];
		else if (!strcmp(argv[i], "--listen"))
			listen_at = argv[i + 1];
		else if (!strcmp(argv[i], "--as"))
			as = argv[i + 1];
		else {
			fprintf(stderr, "divebuddy-cmd: unknown option %s\n", argv[i]);
			usage(stderr);
			return 2;
		}
	}
	static struct peer p;
	if (run_steps(&p, argc, argv, i, true))
		return 2; /* a bad step: nothing was sent */
	struct sockaddr_in me;
	if (!key_path || parse_addr(to, &p.to) || parse_addr(listen_at, &me) || (strcmp(as, "vision") && strcmp(as, "gcs"))) {
		fprintf(stderr, "divebuddy-cmd: %s\n", !key_path ? "--key FILE is required" : "bad --to, --listen or --as");
		usage(stderr);
		return 2;
	}
	uint8_t key[DB_MAV_KEY_BYTES];
	char err[DB_MAV_ERR_LEN];
	if (db_mav_key_load(key_path, key, err)) {
		fprintf(stderr, "divebuddy-cmd: %s\n", err);
		return 2;
	}
	bool gcs = !strcmp(as, "gcs");
	p.t0_us = mono_us();
	db_mav_init(&p.mav, gcs ? DB_MAV_SYSID_GCS : DB_MAV_SYSID, gcs ? MAV_COMP_ID_MISSIONPLANNER : DB_MAV_COMPID_VISION,
		    gcs ? 3 : 1, key, false, unix_us());
	(void)db_mav_accept(&p.mav, DB_MAV_SYSID);
	p.fd = socket(AF_INET, SOCK_DGRAM, 0);
	if (p.fd < 0 || bind(p.fd, (struct sockaddr *)&me, sizeof me)) {
		fprintf(stderr, "divebuddy-cmd: cannot listen on %s: %s\n", listen_at, strerror(errno));
		return 1;
	}
	p.ack_result = -1;
	int rc = run_steps(&p, argc, argv, i, false);
	if (rc)
		return rc;
	printf("divebuddy-cmd: all steps done\n");
	return 0;
}
