/* SPDX-License-Identifier: Apache-2.0 */
#include "imu_mip.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#define G_M_S2 9.80665
#define DEFAULT_REPLY_TIMEOUT_MS 200
#define COMMAND_TRIES 3
/* A quaternion this far from unit norm, or rates and forces beyond the sensor's ranges, are not a
 * measurement (3DM-GX5: +-300 deg/s... 2000 deg/s, +-8 g... 20 g). */
#define QUAT_NORM_TOL 0.05
#define MAX_RATE_RAD_S 40.0
#define MAX_ACCEL_G 25.0

static speed_t speed_of(int baud)
{
	switch (baud) {
	case 115200: return B115200;
	case 230400: return B230400;
	case 460800: return B460800;
	case 921600: return B921600;
	default: return 0;
	}
}

static uint64_t mono_ms(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (uint64_t)ts.tv_sec * 1000u + (uint64_t)ts.tv_nsec / 1000000u;
}

static int write_all(int fd, const uint8_t *p, size_t n)
{
	while (n) {
		ssize_t w = write(fd, p, n);
		if (w < 0 && errno == EINTR)
			continue;
		if (w < 0 && errno == EAGAIN) {
			struct pollfd pf = {.fd = fd, .events = POLLOUT};
			if (poll(&pf, 1, 100) <= 0)
				return -ETIMEDOUT;
			continue;
		}
		if (w < 0)
			return -errno;
		p += w;
		n -= (size_t)w;
	}
	return 0;
}

/*
 * Send one command (set, field descriptor, data) and wait for its ACK field in a reply of the same
 * set; data packets streaming meanwhile are skipped.  extra: a reply field to copy out (0: none).
 * Start-up only: this blocks up to the timeout.
 */
static int command(struct imu_mip *m, int timeout_ms, uint8_t set, uint8_t cmd, const uint8_t *data,
		   size_t n, uint8_t extra, uint8_t *extra_out, size_t extra_len, char *err)
{
	struct db_mip_builder b;
	db_mip_begin(&b, set);
	db_mip_field(&b, cmd, data, n);
	size_t len = db_mip_finish(&b);
	for (int attempt = 0; attempt < COMMAND_TRIES; attempt++) {
		int rc = write_all(m->fd, b.buf, len);
		if (rc) {
			snprintf(err, 256, "IMU: write of command 0x%02x/0x%02x failed: %s", set, cmd, strerror(-rc));
			return rc;
		}
		uint64_t deadline = mono_ms() + (uint64_t)timeout_ms;
		for (;;) {
			uint64_t now = mono_ms();
			if (now >= deadline)
				break;
			struct pollfd pf = {.fd = m->fd, .events = POLLIN};
			int pr = poll(&pf, 1, (int)(deadline - now));
			if (pr < 0 && errno == EINTR)
				continue;
			if (pr <= 0)
				break;
			uint8_t buf[256];
			ssize_t r = read(m->fd, buf, sizeof buf);
			if (r < 0 && (errno == EAGAIN || errno == EINTR))
				continue;
			if (r <= 0) {
				snprintf(err, 256, "IMU: read failed while waiting for a reply: %s",
					 r < 0 ? strerror(errno) : "end of file");
				return -EIO;
			}
			size_t off = 0;
			while (off < (size_t)r) {
				bool got;
				off += db_mip_parse(&m->parser, buf + off, (size_t)r - off, &got);
				if (!got || m->parser.pkt.descriptor_set != set)
					continue;
				bool acked = false;
				uint8_t code = 0;
				size_t fo = 0, flen;
				uint8_t fd;
				const uint8_t *fdata;
				while (db_mip_next_field(&m->parser.pkt, &fo, &fd, &fdata, &flen)) {
					if (fd == DB_MIP_FIELD_ACK && flen >= 2 && fdata[0] == cmd) {
						acked = true;
						code = fdata[1];
					} else if (extra && fd == extra && extra_out && flen >= extra_len) {
						memcpy(extra_out, fdata, extra_len);
					}
				}
				if (!acked)
					continue;
				if (code != DB_MIP_ACK_OK) {
					snprintf(err, 256, "IMU: command 0x%02x/0x%02x refused (error code 0x%02x)", set,
						 cmd, code);
					return -EPROTO;
				}
				return 0;
			}
		}
	}
	snprintf(err, 256, "IMU: no answer to command 0x%02x/0x%02x after %d tries of %d ms (wiring, baud rate?)",
		 set, cmd, COMMAND_TRIES, timeout_ms);
	return -ETIMEDOUT;
}

int imu_mip_open(struct imu_mip *m, const struct imu_mip_config *cfg, struct hal_clock *clock, char *err)
{
	memset(m, 0, sizeof *m);
	m->fd = -1;
	m->clock = clock;
	db_mip_parser_init(&m->parser);
	speed_t sp = speed_of(cfg->baud);
	if (!sp) {
		snprintf(err, 256, "IMU: baud %d not supported (115200, 230400, 460800 or 921600)", cfg->baud);
		return -EINVAL;
	}
	if (!(cfg->rate_hz > 0 && cfg->rate_hz <= 1000)) {
		snprintf(err, 256, "IMU: rate_hz %g out of range (0, 1000]", cfg->rate_hz);
		return -EINVAL;
	}
	int timeout = cfg->reply_timeout_ms > 0 ? cfg->reply_timeout_ms : DEFAULT_REPLY_TIMEOUT_MS;
	m->fd = open(cfg->device, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
	if (m->fd < 0) {
		int e = errno;
		snprintf(err, 256, "IMU: cannot open %s: %s", cfg->device, strerror(e));
		return -e;
	}
	struct termios t;
	if (tcgetattr(m->fd, &t) == 0) {
		cfmakeraw(&t);
		t.c_cflag |= CLOCAL | CREAD;
		/* With O_NONBLOCK, VMIN 1 makes "no data" EAGAIN and a hung-up line (unplugged, the
		 * emulator gone) end of file; VMIN 0 would read 0 for both. */
		t.c_cc[VMIN] = 1;
		t.c_cc[VTIME] = 0;
		cfsetispeed(&t, sp);
		cfsetospeed(&t, sp);
		if (tcsetattr(m->fd, TCSANOW, &t)) {
			int e = errno;
			snprintf(err, 256, "IMU: cannot configure %s: %s", cfg->device, strerror(e));
			imu_mip_close(m);
			return -e;
		}
		(void)tcflush(m->fd, TCIOFLUSH);
	} else {
		int e = errno;
		snprintf(err, 256, "IMU: %s is not a serial line: %s", cfg->device, strerror(e));
		imu_mip_close(m);
		return -e;
	}

	int rc;
	uint8_t rate[2] = {0, 0};
	if ((rc = command(m, timeout, DB_MIP_SET_BASE, DB_MIP_CMD_IDLE, NULL, 0, 0, NULL, 0, err)) ||
	    (rc = command(m, timeout, DB_MIP_SET_BASE, DB_MIP_CMD_PING, NULL, 0, 0, NULL, 0, err)) ||
	    (rc = command(m, timeout, DB_MIP_SET_3DM, DB_MIP_CMD_IMU_BASE_RATE, NULL, 0, DB_MIP_FIELD_BASE_RATE,
			  rate, sizeof rate, err))) {
		imu_mip_close(m);
		return rc;
	}
	m->base_rate_hz = db_mip_get_u16(rate);
	double dec = m->base_rate_hz / cfg->rate_hz;
	if (m->base_rate_hz == 0 || fabs(dec - round(dec)) > 1e-9 || dec < 1 || dec > 65535) {
		snprintf(err, 256, "IMU: rate %g Hz does not divide the device's base rate %u Hz", cfg->rate_hz,
			 m->base_rate_hz);
		imu_mip_close(m);
		return -EINVAL;
	}
	uint16_t d = (uint16_t)round(dec);
	const uint8_t fields[3] = {DB_MIP_FIELD_ACCEL, DB_MIP_FIELD_GYRO, DB_MIP_FIELD_QUAT};
	uint8_t fmt[2 + 3 * 3];
	fmt[0] = DB_MIP_FUNC_APPLY;
	fmt[1] = 3;
	for (int i = 0; i < 3; i++) {
		fmt[2 + 3 * i] = fields[i];
		db_mip_put_u16(fmt + 3 + 3 * i, d);
	}
	const uint8_t stream[3] = {DB_MIP_FUNC_APPLY, 1, 1};
	if ((rc = command(m, timeout, DB_MIP_SET_3DM, DB_MIP_CMD_IMU_FORMAT, fmt, sizeof fmt, 0, NULL, 0, err)) ||
	    (rc = command(m, timeout, DB_MIP_SET_3DM, DB_MIP_CMD_STREAM, stream, sizeof stream, 0, NULL, 0, err)) ||
	    (rc = command(m, timeout, DB_MIP_SET_BASE, DB_MIP_CMD_RESUME, NULL, 0, 0, NULL, 0, err))) {
		imu_mip_close(m);
		return rc;
	}
	return 0;
}

void imu_mip_close(struct imu_mip *m)
{
	if (m->fd >= 0)
		close(m->fd);
	m->fd = -1;
}

static bool finite_n(const double *v, int n, double limit)
{
	for (int i = 0; i < n; i++)
		if (!isfinite(v[i]) || fabs(v[i]) > limit)
			return false;
	return true;
}

/* One data packet into a sample: all three fields, finite and plausible, or nothing. */
static void take(struct imu_mip *m, const struct db_mip_packet *pkt, uint64_t now_us)
{
	struct hal_imu_sample s = {0};
	unsigned have = 0;
	size_t off = 0, len;
	uint8_t fd;
	const uint8_t *d;
	while (db_mip_next_field(pkt, &off, &fd, &d, &len)) {
		if (fd == DB_MIP_FIELD_ACCEL && len == 12) {
			for (int i = 0; i < 3; i++)
				s.accel_m_s2[i] = db_mip_get_f32(d + 4 * i) * G_M_S2;
			have |= 1;
		} else if (fd == DB_MIP_FIELD_GYRO && len == 12) {
			for (int i = 0; i < 3; i++)
				s.gyro_rad_s[i] = db_mip_get_f32(d + 4 * i);
			have |= 2;
		} else if (fd == DB_MIP_FIELD_QUAT && len == 16) {
			for (int i = 0; i < 4; i++)
				s.q_ned_frd[i] = db_mip_get_f32(d + 4 * i);
			have |= 4;
		}
	}
	if (have != 7) {
		m->stats.incomplete++;
		return;
	}
	const double *q = s.q_ned_frd;
	double qn = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
	if (!finite_n(s.accel_m_s2, 3, MAX_ACCEL_G * G_M_S2) || !finite_n(s.gyro_rad_s, 3, MAX_RATE_RAD_S) ||
	    !isfinite(qn) || fabs(qn - 1) > QUAT_NORM_TOL) {
		m->stats.invalid++;
		return;
	}
	for (int i = 0; i < 4; i++)
		s.q_ned_frd[i] /= qn; /* single precision on the wire: renormalise */
	s.timestamp_us = now_us;
	s.seq = m->latest.seq + 1;
	m->latest = s;
	m->have_sample = true;
	m->stats.samples++;
}

static int mip_read(struct hal_imu *imu, struct hal_imu_sample *out)
{
	struct imu_mip *m = imu->priv;
	uint8_t buf[IMU_MIP_READ_MAX];
	ssize_t r = m->fd >= 0 ? read(m->fd, buf, sizeof buf) : -1;
	if (r < 0 && (errno == EAGAIN || errno == EINTR)) {
		m->failed = false; /* nothing yet */
	} else if (r <= 0) {
		/* End of file: the line hung up (a USB adapter unplugged, the emulator gone); EIO. */
		m->stats.read_errors++;
		m->failed = true;
	} else {
		m->failed = false;
		m->stats.rx_bytes += (uint64_t)r;
		uint64_t now_us = 0;
		(void)hal_clock_now(m->clock, &now_us);
		size_t off = 0;
		while (off < (size_t)r) {
			bool got;
			off += db_mip_parse(&m->parser, buf + off, (size_t)r - off, &got);
			if (got && m->parser.pkt.descriptor_set == DB_MIP_SET_IMU_DATA)
				take(m, &m->parser.pkt, now_us);
		}
		for (bool got = true; got;) { /* packets a resync left whole in the parser */
			db_mip_parse(&m->parser, buf, 0, &got);
			if (got && m->parser.pkt.descriptor_set == DB_MIP_SET_IMU_DATA)
				take(m, &m->parser.pkt, now_us);
		}
	}
	m->stats.parser = m->parser.stats;
	if (m->failed)
		return -EIO;
	if (!m->have_sample)
		return -EAGAIN;
	*out = m->latest;
	return 0;
}

const struct hal_imu_ops imu_mip_ops = {
	.read = mip_read,
};
