/* SPDX-License-Identifier: Apache-2.0 */
/*
 * divebuddy-flood: send MAVLink datagrams at a fixed rate to a UDP port, to check that a flood
 * cannot delay the control loop (tools/bench-rt.sh, tests).  Packets are signed HEARTBEATs from a
 * ground station (sysid 255) with a key (each one passes CRC and signature checks, the most work
 * a receiver can be made to do), unsigned HEARTBEATs, or random garbage.  At the end it prints
 * the rate it achieved.
 */
#include <arpa/inet.h>
#include <errno.h>
#include <getopt.h>
#include <netinet/in.h>
#include <signal.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "db_mav.h"

#define BATCH_MAX 64 /* tunable: datagrams per sendmmsg */
#define GCS_COMPID 190 /* MAV_COMP_ID_MISSIONPLANNER */
#define FLOOD_LINK_ID 42

static volatile sig_atomic_t stop_requested;

static void on_signal(int sig)
{
	(void)sig;
	stop_requested = 1;
}

static void usage(FILE *f)
{
	fprintf(f,
		"usage: divebuddy-flood [options]\n"
		"Send MAVLink datagrams to a UDP port at a fixed rate and report the rate achieved.\n"
		"\n"
		"  -t, --to HOST:PORT    destination (default 127.0.0.1:14660, divebuddy-control's host\n"
		"                        backend)\n"
		"  -r, --rate N          datagrams per second (default 50000)\n"
		"  -d, --duration S      stop after S seconds (default: at SIGINT or SIGTERM)\n"
		"  -m, --mode MODE       signed (needs --key) | unsigned | garbage (default: signed with\n"
		"                        --key, else unsigned)\n"
		"  -k, --key FILE        MAVLink signing key (divebuddy-keygen)\n"
		"  -j, --json            print the result as one JSON object\n"
		"  -h, --help            this text\n"
		"\n"
		"Exit status: 0 when done, 1 when the socket failed, 2 on a usage error.\n");
}

static double mono_s(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

static uint64_t xorshift(uint64_t *s)
{
	uint64_t x = *s;
	x ^= x << 13;
	x ^= x >> 7;
	x ^= x << 17;
	return *s = x;
}

enum mode { MODE_SIGNED, MODE_UNSIGNED, MODE_GARBAGE };

int main(int argc, char **argv)
{
	const char *to = "127.0.0.1:14660", *key_file = NULL, *mode_s = NULL;
	double rate = 50000, duration = 0;
	bool json = false;
	static const struct option opts[] = {
		{"to", required_argument, 0, 't'},   {"rate", required_argument, 0, 'r'},
		{"duration", required_argument, 0, 'd'}, {"mode", required_argument, 0, 'm'},
		{"key", required_argument, 0, 'k'},  {"json", no_argument, 0, 'j'},
		{"help", no_argument, 0, 'h'},       {0, 0, 0, 0},
	};
	int o;
	char *end;
	opterr = 0;
	while ((o = getopt_long(argc, argv, ":t:r:d:m:k:jh", opts, NULL)) != -1) {
		switch (o) {
		case 't': to = optarg; break;
		case 'r':
			rate = strtod(optarg, &end);
			if (!*optarg || *end || !(rate > 0) || rate > 1e7) {
				fprintf(stderr, "divebuddy-flood: --rate '%s': expected 0 < N <= 1e7\n", optarg);
				return 2;
			}
			break;
		case 'd':
			duration = strtod(optarg, &end);
			if (!*optarg || *end || !(duration > 0)) {
				fprintf(stderr, "divebuddy-flood: --duration '%s': expected seconds > 0\n", optarg);
				return 2;
			}
			break;
		case 'm': mode_s = optarg; break;
		case 'k': key_file = optarg; break;
		case 'j': json = true; break;
		case 'h': usage(stdout); return 0;
		case ':':
			fprintf(stderr, "divebuddy-flood: option '%s' needs a value\n", argv[optind - 1]);
			usage(stderr);
			return 2;
		default:
			fprintf(stderr, "divebuddy-flood: unknown option '%s'\n", argv[optind - 1]);
			usage(stderr);
			return 2;
		}
	}
	if (optind < argc) {
		fprintf(stderr, "divebuddy-flood: unexpected argument '%s'\n", argv[optind]);
		return 2;
	}
	enum mode mode = key_file ? MODE_SIGNED : MODE_UNSIGNED;
	if (mode_s) {
		if (!strcmp(mode_s, "signed"))
			mode = MODE_SIGNED;
		else if (!strcmp(mode_s, "unsigned"))
			mode = MODE_UNSIGNED;
		else if (!strcmp(mode_s, "garbage"))
			mode = MODE_GARBAGE;
		else {
			fprintf(stderr, "divebuddy-flood: --mode '%s': expected signed, unsigned or garbage\n",
				mode_s);
			return 2;
		}
	}
	if (mode == MODE_SIGNED && !key_file) {
		fprintf(stderr, "divebuddy-flood: --mode signed needs --key FILE\n");
		return 2;
	}

	struct sockaddr_in dst = {.sin_family = AF_INET};
	{
		char host[64];
		const char *colon = strrchr(to, ':');
		long port = colon ? strtol(colon + 1, &end, 10) : -1;
		size_t n = colon ? (size_t)(colon - to) : 0;
		if (!colon || !colon[1] || *end || port < 1 || port > 65535 || n == 0 || n >= sizeof host) {
			fprintf(stderr, "divebuddy-flood: --to '%s': expected HOST:PORT\n", to);
			return 2;
		}
		memcpy(host, to, n);
		host[n] = '\0';
		if (!strcmp(host, "localhost"))
			strcpy(host, "127.0.0.1");
		if (inet_pton(AF_INET, host, &dst.sin_addr) != 1) {
			fprintf(stderr, "divebuddy-flood: --to '%s': HOST must be an IPv4 address\n", to);
			return 2;
		}
		dst.sin_port = htons((uint16_t)port);
	}

	static struct db_mav mav;
	struct timespec wall;
	clock_gettime(CLOCK_REALTIME, &wall);
	uint64_t unix_us = (uint64_t)wall.tv_sec * 1000000u + (uint64_t)wall.tv_nsec / 1000;
	if (mode == MODE_SIGNED) {
		uint8_t key[DB_MAV_KEY_BYTES];
		char kerr[DB_MAV_ERR_LEN];
		if (db_mav_key_load(key_file, key, kerr)) {
			fprintf(stderr, "divebuddy-flood: %s\n", kerr);
			return 2;
		}
		db_mav_init(&mav, DB_MAV_SYSID_GCS, GCS_COMPID, FLOOD_LINK_ID, key, false, unix_us);
		memset(key, 0, sizeof key);
	} else {
		db_mav_init(&mav, DB_MAV_SYSID_GCS, GCS_COMPID, 0, NULL, true, unix_us);
	}

	int fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
	if (fd < 0) {
		fprintf(stderr, "divebuddy-flood: socket: %s\n", strerror(errno));
		return 1;
	}
	struct sigaction sa = {.sa_handler = on_signal};
	sigaction(SIGINT, &sa, NULL);
	sigaction(SIGTERM, &sa, NULL);

	static uint8_t bufs[BATCH_MAX][MAVLINK_MAX_PACKET_LEN];
	struct iovec iov[BATCH_MAX];
	struct mmsghdr mm[BATCH_MAX];
	uint64_t seed = 0x9e3779b97f4a7c15ull ^ unix_us, sent = 0, errors = 0;
	double t0 = mono_s(), now = t0;
	struct timespec next;
	clock_gettime(CLOCK_MONOTONIC, &next);
	/* Every millisecond, send what the rate owes by now (at most 10 ms' worth at once). */
	while (!stop_requested && (!duration || now - t0 < duration)) {
		double owed = rate * (now - t0) - (double)(sent + errors);
		double cap = rate / 100 > BATCH_MAX ? rate / 100 : BATCH_MAX;
		uint64_t todo = owed > cap ? (uint64_t)cap : owed > 0 ? (uint64_t)owed : 0;
		while (todo && !stop_requested) {
			unsigned n = todo > BATCH_MAX ? BATCH_MAX : (unsigned)todo;
			for (unsigned i = 0; i < n; i++) {
				size_t len;
				if (mode == MODE_GARBAGE) {
					len = 8 + xorshift(&seed) % (MAVLINK_MAX_PACKET_LEN - 8);
					for (size_t b = 0; b < len; b++)
						bufs[i][b] = (uint8_t)xorshift(&seed);
				} else {
					len = db_mav_heartbeat(&mav, MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, 0, 0,
							       MAV_STATE_ACTIVE, bufs[i]);
				}
				iov[i] = (struct iovec){.iov_base = bufs[i], .iov_len = len};
				mm[i] = (struct mmsghdr){.msg_hdr = {.msg_name = &dst, .msg_namelen = sizeof dst,
								     .msg_iov = &iov[i], .msg_iovlen = 1}};
			}
			int k = sendmmsg(fd, mm, n, 0);
			if (k < 0) {
				if (errno == EINTR)
					continue;
				errors += n; /* e.g. ECONNREFUSED after an ICMP: keep flooding */
				k = (int)n;
			} else {
				sent += (unsigned)k;
				if ((unsigned)k < n)
					errors += n - (unsigned)k;
			}
			todo -= n;
		}
		next.tv_nsec += 1000000;
		if (next.tv_nsec >= 1000000000) {
			next.tv_nsec -= 1000000000;
			next.tv_sec++;
		}
		clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL);
		now = mono_s();
		/* Far behind (stopped, or a slow machine): restart the schedule rather than burst. */
		struct timespec cur;
		clock_gettime(CLOCK_MONOTONIC, &cur);
		if (cur.tv_sec > next.tv_sec + 1)
			next = cur;
	}
	double elapsed = mono_s() - t0;
	close(fd);
	double achieved = elapsed > 0 ? (double)sent / elapsed : 0;
	const char *mname = mode == MODE_SIGNED ? "signed" : mode == MODE_UNSIGNED ? "unsigned" : "garbage";
	if (json)
		printf("{\"sent\": %llu, \"errors\": %llu, \"seconds\": %.3f, \"rate\": %.1f, \"goal\": %.1f, "
		       "\"mode\": \"%s\"}\n",
		       (unsigned long long)sent, (unsigned long long)errors, elapsed, achieved, rate, mname);
	else
		printf("divebuddy-flood: %llu %s datagrams in %.2f s: %.0f datagrams/s (asked %.0f), %llu "
		       "send errors\n",
		       (unsigned long long)sent, mname, elapsed, achieved, rate,
		       (unsigned long long)errors);
	return 0;
}
