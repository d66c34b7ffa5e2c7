// SPDX-License-Identifier: Apache-2.0
#include "mip_imu.h"

#include <cerrno>
#include <cmath>
#include <unistd.h>

namespace db::sim {

namespace {
constexpr double kG = 9.80665;
} // namespace

MipImuEmulator::MipImuEmulator(int fd, const MipImuParams &params) : fd_(fd), params_(params)
{
	db_mip_parser_init(&parser_);
}

void MipImuEmulator::send(const uint8_t *bytes, size_t n)
{
	while (n) {
		ssize_t w = ::write(fd_, bytes, n);
		if (w < 0 && errno == EINTR)
			continue;
		if (w <= 0) { // EAGAIN: nobody reads; EIO: the other end is closed
			stats_.tx_dropped++;
			return;
		}
		bytes += w;
		n -= (size_t)w;
	}
}

void MipImuEmulator::reply(uint8_t set, uint8_t cmd, uint8_t code, uint8_t extra_field, const uint8_t *extra,
			   size_t extra_len)
{
	db_mip_builder b;
	db_mip_begin(&b, set);
	const uint8_t ack[2] = {cmd, code};
	db_mip_field(&b, DB_MIP_FIELD_ACK, ack, sizeof ack);
	if (extra_field && code == DB_MIP_ACK_OK)
		db_mip_field(&b, extra_field, extra, extra_len);
	size_t n = db_mip_finish(&b);
	send(b.buf, n);
	stats_.commands++;
	if (code != DB_MIP_ACK_OK)
		stats_.refused++;
}

void MipImuEmulator::handle(const db_mip_packet &pkt)
{
	size_t off = 0, len;
	uint8_t cmd;
	const uint8_t *d;
	while (db_mip_next_field(&pkt, &off, &cmd, &d, &len)) {
		if (pkt.descriptor_set == DB_MIP_SET_BASE) {
			switch (cmd) {
			case DB_MIP_CMD_PING:
			case DB_MIP_CMD_DEVICE_INFO:
				reply(pkt.descriptor_set, cmd, DB_MIP_ACK_OK);
				break;
			case DB_MIP_CMD_IDLE:
				resumed_ = false;
				reply(pkt.descriptor_set, cmd, DB_MIP_ACK_OK);
				break;
			case DB_MIP_CMD_RESUME:
				resumed_ = true;
				reply(pkt.descriptor_set, cmd, DB_MIP_ACK_OK);
				break;
			default:
				reply(pkt.descriptor_set, cmd, DB_MIP_ACK_UNKNOWN);
			}
		} else if (pkt.descriptor_set == DB_MIP_SET_3DM) {
			if (cmd == DB_MIP_CMD_IMU_BASE_RATE) {
				uint8_t rate[2];
				db_mip_put_u16(rate, params_.base_rate_hz);
				reply(pkt.descriptor_set, cmd, DB_MIP_ACK_OK, DB_MIP_FIELD_BASE_RATE, rate, sizeof rate);
			} else if (cmd == DB_MIP_CMD_IMU_FORMAT) {
				// function, count, then (descriptor, decimation u16) per field; all three
				// fields at one decimation is what this emulator supports.
				bool ok = len >= 2 && d[0] == DB_MIP_FUNC_APPLY && len == 2 + 3 * (size_t)d[1] && d[1] > 0;
				unsigned dec = 0;
				for (size_t i = 0; ok && i < d[1]; i++) {
					uint8_t f = d[2 + 3 * i];
					unsigned di = db_mip_get_u16(d + 3 + 3 * i);
					ok = (f == DB_MIP_FIELD_ACCEL || f == DB_MIP_FIELD_GYRO || f == DB_MIP_FIELD_QUAT) &&
					     di > 0 && (dec == 0 || di == dec);
					dec = di;
				}
				if (ok)
					decimation_ = dec;
				reply(pkt.descriptor_set, cmd, ok ? DB_MIP_ACK_OK : DB_MIP_ACK_INVALID);
			} else if (cmd == DB_MIP_CMD_STREAM) {
				bool ok = len == 3 && d[0] == DB_MIP_FUNC_APPLY && d[1] == 1 && d[2] <= 1;
				if (ok)
					stream_on_ = d[2] == 1;
				reply(pkt.descriptor_set, cmd, ok ? DB_MIP_ACK_OK : DB_MIP_ACK_INVALID);
			} else {
				reply(pkt.descriptor_set, cmd, DB_MIP_ACK_UNKNOWN);
			}
		}
	}
}

void MipImuEmulator::send_sample(const MipImuTruth &t)
{
	db_mip_builder b;
	db_mip_begin(&b, DB_MIP_SET_IMU_DATA);
	uint8_t v[16];
	for (int i = 0; i < 3; i++)
		db_mip_put_f32(v + 4 * i, (float)(t.accel_m_s2[i] / kG));
	db_mip_field(&b, DB_MIP_FIELD_ACCEL, v, 12);
	for (int i = 0; i < 3; i++)
		db_mip_put_f32(v + 4 * i, nan_ ? NAN : (float)t.gyro_rad_s[i]);
	db_mip_field(&b, DB_MIP_FIELD_GYRO, v, 12);
	for (int i = 0; i < 4; i++)
		db_mip_put_f32(v + 4 * i, (float)t.q_ned_frd[i]);
	db_mip_field(&b, DB_MIP_FIELD_QUAT, v, 16);
	size_t n = db_mip_finish(&b);
	if (corrupt_) {
		corrupt_--;
		b.buf[n - 1] ^= 0x5a;
	}
	send(b.buf, n);
	stats_.packets_sent++;
}

void MipImuEmulator::poll(uint64_t now_us, const MipImuTruth &truth)
{
	uint8_t buf[256];
	for (;;) {
		ssize_t r = ::read(fd_, buf, sizeof buf);
		if (r <= 0)
			break;
		size_t off = 0;
		while (off < (size_t)r) {
			bool got;
			off += db_mip_parse(&parser_, buf + off, (size_t)r - off, &got);
			if (got)
				handle(parser_.pkt);
		}
	}
	stats_.parser = parser_.stats;
	if (!streaming()) {
		next_us_ = now_us;
		return;
	}
	const uint64_t period_us = (uint64_t)std::llround(1e6 * decimation_ / params_.base_rate_hz);
	if (now_us < next_us_)
		return;
	if (!stalled_)
		send_sample(truth);
	next_us_ += period_us;
	if (next_us_ <= now_us) // fell behind (the host paused): the next one period from now
		next_us_ = now_us + period_us;
}

void MipImuEmulator::inject_garbage(size_t bytes, uint32_t seed)
{
	rng_.seed(seed);
	uint8_t buf[256];
	while (bytes) {
		size_t n = bytes < sizeof buf ? bytes : sizeof buf;
		for (size_t i = 0; i < n; i++)
			buf[i] = (uint8_t)rng_();
		send(buf, n);
		bytes -= n;
	}
}

} // namespace db::sim
