/* SPDX-License-Identifier: Apache-2.0 */
#include "console_serial.h"

#include <errno.h>
#include <stdbool.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <termios.h>
#include <unistd.h>

static speed_t speed_of(int baud)
{
	switch (baud) {
	case 9600: return B9600;
	case 19200: return B19200;
	case 38400: return B38400;
	case 57600: return B57600;
	case 115200: return B115200;
	case 230400: return B230400;
	case 460800: return B460800;
	case 921600: return B921600;
	default: return 0;
	}
}

int console_serial_open(struct console_serial *c, const char *device, int baud, char *err)
{
	memset(c, 0, sizeof *c);
	speed_t sp = speed_of(baud);
	if (!sp) {
		snprintf(err, 256, "console: baud %d not supported (9600 ... 921600)", baud);
		c->fd = -1;
		return -EINVAL;
	}
	c->fd = open(device, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
	if (c->fd < 0) {
		int e = errno;
		snprintf(err, 256, "console: cannot open %s: %s", device, strerror(e));
		return -e;
	}
	struct termios t;
	if (tcgetattr(c->fd, &t)) {
		int e = errno;
		snprintf(err, 256, "console: %s is not a serial line: %s", device, strerror(e));
		console_serial_close(c);
		return -e;
	}
	cfmakeraw(&t);
	t.c_cflag |= CLOCAL | CREAD;
	t.c_cc[VMIN] = 1; /* with O_NONBLOCK: no input is EAGAIN, a hang-up end of file */
	t.c_cc[VTIME] = 0;
	cfsetispeed(&t, sp);
	cfsetospeed(&t, sp);
	if (tcsetattr(c->fd, TCSANOW, &t)) {
		int e = errno;
		snprintf(err, 256, "console: cannot configure %s: %s", device, strerror(e));
		console_serial_close(c);
		return -e;
	}
	return 0;
}

void console_serial_close(struct console_serial *c)
{
	if (c->fd >= 0)
		close(c->fd);
	c->fd = -1;
}

/* Send what the tty takes now (at most two write calls: the ring may wrap). */
static void flush(struct console_serial *c)
{
	for (int part = 0; part < 2 && c->len; part++) {
		size_t run = c->len;
		if (c->head + run > sizeof c->out)
			run = sizeof c->out - c->head;
		ssize_t w = write(c->fd, c->out + c->head, run);
		if (w < 0) {
			if (errno != EAGAIN && errno != EINTR) {
				c->stats.write_errors++;
				c->len = 0; /* the line is gone (hung up): nothing to keep */
			}
			return;
		}
		c->head = (c->head + (size_t)w) % sizeof c->out;
		c->len -= (size_t)w;
		if ((size_t)w < run)
			return;
	}
}

static int serial_write_line(struct hal_console *h, const char *line)
{
	struct console_serial *c = h->priv;
	flush(c);
	size_t n = strnlen(line, HAL_CONSOLE_LINE_MAX);
	if (c->len + n + 2 > sizeof c->out) {
		c->stats.lines_dropped++;
		return -EAGAIN;
	}
	for (size_t i = 0; i < n + 2; i++) {
		char ch = i < n ? line[i] : i == n ? '\r' : '\n';
		c->out[(c->head + c->len++) % sizeof c->out] = ch;
	}
	c->stats.lines_out++;
	flush(c);
	return 0;
}

static int serial_read_line(struct hal_console *h, char *buf, size_t cap)
{
	struct console_serial *c = h->priv;
	flush(c);
	/* A chunk per call at most (bounded work under a babbling line); what follows a finished
	 * line stays in rx for the next call. */
	bool refilled = false;
	for (;;) {
		if (c->rx_pos == c->rx_len) {
			if (refilled)
				return -EAGAIN;
			ssize_t r = read(c->fd, c->rx, sizeof c->rx);
			if (r == 0 || (r < 0 && errno != EAGAIN && errno != EINTR))
				c->stats.read_errors++; /* hung up (end of file) or failed: counted, nothing to read */
			if (r <= 0)
				return -EAGAIN;
			c->rx_pos = 0;
			c->rx_len = (size_t)r;
			refilled = true;
		}
		char ch = c->rx[c->rx_pos++];
		if (ch == '\n' && c->last_cr) {
			c->last_cr = 0;
			continue; /* the LF of a CR LF */
		}
		c->last_cr = ch == '\r';
		if (ch == '\r' || ch == '\n') {
			int cut = c->in_cut;
			size_t n = c->in_len;
			c->in_len = 0;
			c->in_cut = 0;
			if (cut)
				c->stats.lines_cut++;
			if (cap == 0)
				return -EINVAL;
			if (n >= cap)
				n = cap - 1;
			memcpy(buf, c->in, n);
			buf[n] = '\0';
			c->stats.lines_in++;
			return (int)n;
		}
		if ((unsigned char)ch < 0x20 || ch == 0x7f) {
			c->stats.bytes_ignored++;
			continue;
		}
		if (c->in_len < HAL_CONSOLE_LINE_MAX)
			c->in[c->in_len++] = ch;
		else
			c->in_cut = 1;
	}
}

const struct hal_console_ops console_serial_ops = {
	.write_line = serial_write_line,
	.read_line = serial_read_line,
};
