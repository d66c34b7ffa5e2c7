// SPDX-License-Identifier: Apache-2.0
// HIL environment check: a pseudo-terminal pair carries every byte value (0x00..0xFF) both ways in
// raw mode at 115200 baud, and the slave reports the line settings it was given.  This is the
// transport of the IMU (MIP) and GPS (NMEA) HIL tests: the device emulator holds the master, the
// control stack's termios backend opens the slave by name.
// Exit 0 when all holds, 1 with what was expected and what came otherwise.
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <unistd.h>

enum { PTY_TIMEOUT_MS = 10000 }; // tunable: generous, an emulated CPU is slow

static int fail(const char *what, int err)
{
	fprintf(stderr, "FAIL: %s: %s\n", what, err ? strerror(err) : "unexpected value");
	return 1;
}

// Read exactly len bytes from fd, or fail on timeout / error; returns bytes read.
static size_t read_all(int fd, unsigned char *buf, size_t len)
{
	size_t got = 0;
	while (got < len) {
		struct pollfd p = {.fd = fd, .events = POLLIN};
		if (poll(&p, 1, PTY_TIMEOUT_MS) <= 0)
			break;
		ssize_t n = read(fd, buf + got, len - got);
		if (n <= 0)
			break;
		got += (size_t)n;
	}
	return got;
}

static int write_all(int fd, const unsigned char *buf, size_t len)
{
	while (len > 0) {
		ssize_t n = write(fd, buf, len);
		if (n < 0 && errno == EINTR)
			continue;
		if (n <= 0)
			return -errno;
		buf += n;
		len -= (size_t)n;
	}
	return 0;
}

// Send all 256 byte values from one end and compare what the other end receives.
static int transfer(int from, int to, const char *dir)
{
	unsigned char out[256], in[256];
	for (int i = 0; i < 256; i++)
		out[i] = (unsigned char)i;
	int rc = write_all(from, out, sizeof out);
	if (rc)
		return fail(dir, -rc);
	size_t got = read_all(to, in, sizeof in);
	if (got != sizeof in) {
		fprintf(stderr, "FAIL: %s: expected 256 bytes, got %zu\n", dir, got);
		return 1;
	}
	for (int i = 0; i < 256; i++) {
		if (in[i] != out[i]) {
			fprintf(stderr, "FAIL: %s: byte %d: expected 0x%02x, got 0x%02x\n", dir, i,
				out[i], in[i]);
			return 1;
		}
	}
	printf("ok: %s: 256 byte values intact\n", dir);
	return 0;
}

static int make_raw(int fd, speed_t speed, const char *what)
{
	struct termios t;
	if (tcgetattr(fd, &t))
		return fail(what, errno);
	cfmakeraw(&t);
	t.c_cc[VMIN] = 1;
	t.c_cc[VTIME] = 0;
	if (cfsetspeed(&t, speed) || tcsetattr(fd, TCSANOW, &t))
		return fail(what, errno);
	return 0;
}

int main(void)
{
	int master = posix_openpt(O_RDWR | O_NOCTTY);
	if (master < 0)
		return fail("posix_openpt", errno);
	if (grantpt(master) || unlockpt(master))
		return fail("grantpt/unlockpt", errno);
	const char *name = ptsname(master);
	if (!name)
		return fail("ptsname", errno);
	int slave = open(name, O_RDWR | O_NOCTTY);
	if (slave < 0)
		return fail(name, errno);
	printf("pty pair: master /dev/ptmx, slave %s\n", name);

	// Raw on both ends: no echo, no CR/LF translation, no XON/XOFF, all 8 bits.
	if (make_raw(slave, B115200, "slave termios") ||
	    make_raw(master, B115200, "master termios"))
		return 1;
	struct termios t;
	if (tcgetattr(slave, &t))
		return fail("tcgetattr slave", errno);
	if (cfgetospeed(&t) != B115200 || cfgetispeed(&t) != B115200 ||
	    (t.c_lflag & (ECHO | ICANON)) || (t.c_cflag & CSIZE) != CS8)
		return fail("slave settings after tcsetattr (115200 8N1 raw)", 0);

	if (transfer(master, slave, "master -> slave") ||
	    transfer(slave, master, "slave -> master"))
		return 1;

	// Closing the slave must show on the master as hang-up (an emulator sees its client go).
	close(slave);
	struct pollfd p = {.fd = master, .events = POLLIN};
	if (poll(&p, 1, PTY_TIMEOUT_MS) != 1 || !(p.revents & POLLHUP))
		return fail("master did not see POLLHUP after the slave closed", 0);
	printf("ok: master sees POLLHUP when the slave closes\n");
	close(master);
	return 0;
}
