/* SPDX-License-Identifier: Apache-2.0 */
/*
 * divebuddy-framegrab: read the simulator's live camera stream (the shared-memory frame ring,
 * db_frame_ring.h) without taking part in its lockstep, check each frame's checksum, and save
 * frames as PPM images.  A viewer's and a recorder's view of the stream; also its test.
 */
#include <errno.h>
#include <getopt.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "db_frame_ring.h"

static int usage(FILE *f, int rc)
{
	fprintf(f, "usage: divebuddy-framegrab --ring NAME [options]\n"
		   "Copy new frames from a running divebuddy-sim's camera ring, verify them, and save them.\n"
		   "\n"
		   "  -r, --ring NAME      the ring (divebuddy-sim --frame-ring NAME; default there:\n"
		   "                       /divebuddy-frames-PID)\n"
		   "  -n, --count N        frames to take (default 1)\n"
		   "  -o, --out DIR        save each as DIR/frame-NNNNNN.ppm (default: save nothing)\n"
		   "  -w, --wait S         give up after S seconds without a new frame (default 10)\n"
		   "  -h, --help           this text\n"
		   "\n"
		   "Prints one line per frame: number, simulated time, size, checksum verdict.\n"
		   "Exit status: 0 all frames taken and intact, 1 timeout or a damaged frame, 2 usage.\n");
	return rc;
}

static double mono_s(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

static int save_ppm(const char *path, const uint8_t *bgr, const struct db_frame_info *in)
{
	FILE *f = fopen(path, "wb");
	if (!f)
		return -errno;
	uint8_t *row = malloc((size_t)in->width * 3); /* the ring's width, checked at open */
	if (!row) {
		fclose(f);
		return -ENOMEM;
	}
	fprintf(f, "P6\n%u %u\n255\n", in->width, in->height);
	for (uint32_t y = 0; y < in->height; y++) {
		const uint8_t *p = bgr + (size_t)y * in->stride;
		for (uint32_t x = 0; x < in->width; x++) {
			row[3 * x] = p[3 * x + 2];
			row[3 * x + 1] = p[3 * x + 1];
			row[3 * x + 2] = p[3 * x];
		}
		fwrite(row, 3, in->width, f);
	}
	free(row);
	int e = ferror(f) ? EIO : 0;
	if (fclose(f) && !e)
		e = errno;
	return -e;
}

int main(int argc, char **argv)
{
	static const struct option opts[] = {
		{"ring", required_argument, NULL, 'r'}, {"count", required_argument, NULL, 'n'},
		{"out", required_argument, NULL, 'o'},  {"wait", required_argument, NULL, 'w'},
		{"help", no_argument, NULL, 'h'},       {NULL, 0, NULL, 0},
	};
	const char *ring_name = NULL, *out = NULL;
	long count = 1;
	double wait_s = 10;
	int c;
	opterr = 0;
	while ((c = getopt_long(argc, argv, ":r:n:o:w:h", opts, NULL)) != -1) {
		char *end;
		switch (c) {
		case 'r': ring_name = optarg; break;
		case 'o': out = optarg; break;
		case 'n':
			count = strtol(optarg, &end, 10);
			if (*end || end == optarg || count < 1 || count > 1000000) {
				fprintf(stderr, "divebuddy-framegrab: --count '%s': expected 1..1000000\n", optarg);
				return 2;
			}
			break;
		case 'w':
			wait_s = strtod(optarg, &end);
			if (*end || end == optarg || !(wait_s > 0 && wait_s <= 3600)) {
				fprintf(stderr, "divebuddy-framegrab: --wait '%s': expected seconds in (0, 3600]\n", optarg);
				return 2;
			}
			break;
		case 'h': return usage(stdout, 0);
		case ':':
			if (optopt)
				fprintf(stderr, "divebuddy-framegrab: option '-%c' needs a value\n", optopt);
			else
				fprintf(stderr, "divebuddy-framegrab: option '%s' needs a value\n", argv[optind - 1]);
			return usage(stderr, 2);
		default:
			if (optopt)
				fprintf(stderr, "divebuddy-framegrab: unknown option '-%c'\n", optopt);
			else
				fprintf(stderr, "divebuddy-framegrab: unknown option '%s'\n", argv[optind - 1]);
			return usage(stderr, 2);
		}
	}
	if (optind < argc || !ring_name) {
		fprintf(stderr, "divebuddy-framegrab: %s\n", ring_name ? "unexpected argument" : "--ring NAME is required");
		return usage(stderr, 2);
	}
	struct db_frame_ring ring;
	char err[DB_FRAME_RING_ERR_LEN];
	double t0 = mono_s();
	int rc;
	/* The simulator may still be starting: wait for the ring to appear (-ENOENT) and to be
	 * finished (-EPROTO: a header not yet written looks invalid), until --wait runs out. */
	while (((rc = db_frame_ring_open(&ring, ring_name, err)) == -ENOENT || rc == -EPROTO) &&
	       mono_s() - t0 < wait_s)
		usleep(20000);
	if (rc) {
		fprintf(stderr, "divebuddy-framegrab: %s\n", err);
		return 1;
	}
	size_t bytes = (size_t)ring.stride * ring.height;
	uint8_t *buf = malloc(bytes);
	if (!buf) {
		fprintf(stderr, "divebuddy-framegrab: out of memory for a %zu-byte frame\n", bytes);
		db_frame_ring_close(&ring);
		return 1;
	}
	uint64_t last = 0;
	long taken = 0, torn = 0, damaged = 0;
	double last_new = mono_s();
	int status = 0;
	while (taken < count) {
		struct db_frame_info info;
		rc = db_frame_ring_read(&ring, 0, buf, bytes, &info);
		if (rc == 0 && info.frame != last) {
			last = info.frame;
			last_new = mono_s();
			bool intact = db_frame_checksum(buf, bytes) == info.checksum;
			damaged += !intact;
			printf("frame %" PRIu64 " t %.3f s %ux%u checksum %s\n", info.frame, info.t_us * 1e-6, info.width,
			       info.height, intact ? "ok" : "MISMATCH");
			if (out) {
				char path[4096];
				snprintf(path, sizeof path, "%s/frame-%06" PRIu64 ".ppm", out, info.frame);
				if ((rc = save_ppm(path, buf, &info))) {
					fprintf(stderr, "divebuddy-framegrab: %s: %s\n", path, strerror(-rc));
					status = 1;
					break;
				}
			}
			taken++;
			continue;
		}
		torn += rc == -ESTALE;
		if (mono_s() - last_new > wait_s) {
			fprintf(stderr, "divebuddy-framegrab: no new frame for %.1f s (took %ld of %ld)\n", wait_s, taken, count);
			status = 1;
			break;
		}
		usleep(2000);
	}
	printf("took %ld frames, %ld damaged, %ld reads retried (overwritten while copying)\n", taken, damaged, torn);
	free(buf);
	db_frame_ring_close(&ring);
	return status ? status : damaged ? 1 : 0;
}
