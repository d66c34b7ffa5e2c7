/* SPDX-License-Identifier: Apache-2.0 */
/* Backend selection by name at start-up: the one place that knows which backends exist, and
 * where a board is composed from more than one backend's devices (the host board; the linux
 * board, composed from config/hardware.ini, is hal/linux/board_linux.c). */
#include <errno.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "hal_backends.h"
#include "linux/linux.h"

/* ---- the host board: fake devices, linux clock and UDP link -------------------------------- */

struct host_board {
	struct hal_board fake_board; /* owns the fake devices */
	struct hal_fake *fake;
	struct linux_clock clock;
	struct udp_link link;
	uint64_t console_dropped; /* lines standard output could not take at once */
};

/*
 * The host board's operator console is the process's standard output: on a PC that is the
 * terminal (or a test's log), where a developer expects the robot's console.  Never blocks: the
 * line goes out only when poll says the output takes it now (a pipe with PIPE_BUF bytes free, a
 * terminal's queue with room: a line of at most HAL_CONSOLE_LINE_MAX + 1 bytes then goes in one
 * write), else it is dropped and counted.  Input stays the fake's (hal_fake_console_push).
 */
static int host_console_write(struct hal_console *con, const char *line)
{
	struct host_board *h = con->priv;
	char buf[HAL_CONSOLE_LINE_MAX + 2];
	size_t n = strnlen(line, HAL_CONSOLE_LINE_MAX);
	memcpy(buf, line, n);
	buf[n++] = '\n';
	struct pollfd p = {.fd = STDOUT_FILENO, .events = POLLOUT};
	if (poll(&p, 1, 0) != 1 || !(p.revents & POLLOUT) || write(STDOUT_FILENO, buf, n) != (ssize_t)n) {
		h->console_dropped++;
		return -EAGAIN;
	}
	return 0;
}

static int host_console_read(struct hal_console *con, char *buf, size_t cap)
{
	struct host_board *h = con->priv;
	return hal_console_read_line(&h->fake_board.console, buf, cap);
}

static void host_board_report(const struct hal_board *b, char *buf, size_t len)
{
	const struct host_board *h = b->priv;
	if (h->console_dropped)
		snprintf(buf, len, "console (stdout): %llu line(s) dropped, the output was not ready",
			 (unsigned long long)h->console_dropped);
}

static const struct hal_console_ops host_console_ops = {.write_line = host_console_write,
							.read_line = host_console_read};

/* A level robot at rest 1 m deep in fresh water, with a fresh sample every tick.  The samples
 * carry a little deterministic noise: the control stack (rightly) takes bit-identical samples
 * for a hung sensor. */
#define HOST_DEPTH_PA (101325.0 + 997.0 * 9.80665 * 1.0)

static void host_on_wake(void *user, uint64_t now_us)
{
	struct hal_fake *f = user;
	f->now_us = now_us; /* the fake motors timestamp their state with it */
	uint32_t n = ++f->imu.seq;
	double wobble = (double)((n * 2654435761u) >> 24) / 255.0 - 0.5; /* [-0.5, 0.5] */
	f->imu.timestamp_us = now_us;
	f->imu.gyro_rad_s[0] = 1e-3 * wobble;
	f->imu.accel_m_s2[2] = -9.81 + 1e-2 * wobble;
	f->depth.timestamp_us = now_us;
	f->depth.pressure_pa = HOST_DEPTH_PA + 2.0 * wobble;
	f->depth.seq++;
	f->hull.timestamp_us = now_us;
	f->hull.pressure_pa = 101325.0 + 2.0 * wobble; /* the hull as sealed, 25 C */
	f->hull.seq++;
}

static void host_board_close(struct hal_board *b)
{
	struct host_board *h = b->priv;
	udp_link_close(&h->link);
	hal_board_close(&h->fake_board);
	free(h);
	b->priv = NULL;
}

int hal_host_open_udp(const struct hal_board_config *cfg, const struct hal_udp_config *udp,
		      struct hal_board *b, char *err)
{
	struct host_board *h = calloc(1, sizeof *h); /* start-up only */
	if (!h)
		return -ENOMEM;
	int rc = hal_fake_open(cfg, &h->fake_board, err);
	if (rc) {
		free(h);
		return rc;
	}
	rc = udp_link_open(&h->link, udp, err);
	if (rc) {
		hal_board_close(&h->fake_board);
		free(h);
		return rc;
	}
	struct hal_fake *f = h->fake = hal_fake_of(&h->fake_board);
	f->imu_rc = 0;
	f->imu = (struct hal_imu_sample){.q_ned_frd = {1, 0, 0, 0}, .accel_m_s2 = {0, 0, -9.81}, .seq = 1};
	f->depth_rc = 0;
	f->depth = (struct hal_depth_sample){.pressure_pa = HOST_DEPTH_PA, .temperature_c = 20, .seq = 1};
	linux_clock_open(&h->clock);
	h->clock.on_wake = host_on_wake;
	h->clock.user = f;

	*b = h->fake_board;
	b->clock = (struct hal_clock){&linux_clock_ops, &h->clock};
	b->link = (struct hal_link){&udp_link_ops, &h->link};
	b->console = (struct hal_console){&host_console_ops, h};
	b->report = host_board_report;
	b->close = host_board_close;
	b->priv = h;
	return 0;
}

int hal_host_open(const struct hal_board_config *cfg, struct hal_board *b, char *err)
{
	return hal_host_open_udp(cfg, NULL, b, err);
}

struct hal_fake *hal_host_fake(struct hal_board *b)
{
	return b->close == host_board_close ? ((struct host_board *)b->priv)->fake : NULL;
}

/* ---- selection by name --------------------------------------------------------------------- */

static const struct {
	const char *name;
	int (*open)(const struct hal_board_config *, struct hal_board *, char *);
} backends[] = {
	{"sim", hal_sim_open},
	{"fake", hal_fake_open},
	{"host", hal_host_open},
	{"linux", hal_linux_open},
};

int hal_board_open(const struct hal_board_config *cfg, struct hal_board *b, char *err)
{
	for (size_t i = 0; i < sizeof backends / sizeof backends[0]; i++)
		if (cfg->backend && !strcmp(cfg->backend, backends[i].name))
			return backends[i].open(cfg, b, err);
	snprintf(err, 256, "unknown HAL backend '%s' (known: sim, fake, host, linux)",
		 cfg->backend ? cfg->backend : "(none)");
	return -EINVAL;
}

bool hal_board_report(const struct hal_board *b, char *buf, size_t len)
{
	if (!b->report || !len)
		return false;
	buf[0] = '\0';
	b->report(b, buf, len);
	return buf[0] != '\0';
}

void hal_board_close(struct hal_board *b)
{
	if (b->close)
		b->close(b);
	b->close = NULL;
}
