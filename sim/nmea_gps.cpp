// SPDX-License-Identifier: Apache-2.0
#include "nmea_gps.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <unistd.h>

namespace db::sim {

namespace {
// ddmm.mmmmm / dddmm.mmmmm and the hemisphere.
std::string coord(double deg, bool lat)
{
	char hemi = lat ? (deg >= 0 ? 'N' : 'S') : (deg >= 0 ? 'E' : 'W');
	double a = std::fabs(deg);
	int d = (int)a;
	double m = (a - d) * 60.0;
	char buf[32];
	std::snprintf(buf, sizeof buf, lat ? "%02d%08.5f,%c" : "%03d%08.5f,%c", d, m, hemi);
	return buf;
}
} // namespace

NmeaGpsEmulator::NmeaGpsEmulator(int fd, uint64_t period_us, uint64_t utc_epoch_s)
	: fd_(fd), period_us_(period_us), epoch_s_(utc_epoch_s)
{
}

std::string NmeaGpsEmulator::sentence(const std::string &body)
{
	unsigned ck = 0;
	for (char c : body)
		ck ^= (unsigned char)c;
	char tail[8];
	std::snprintf(tail, sizeof tail, "*%02X\r\n", ck);
	return "$" + body + tail;
}

void NmeaGpsEmulator::send(const std::string &s)
{
	const char *p = s.data();
	size_t n = s.size();
	while (n) {
		ssize_t w = ::write(fd_, p, n);
		if (w < 0 && errno == EINTR)
			continue;
		if (w <= 0) {
			dropped_++;
			return;
		}
		p += w;
		n -= (size_t)w;
	}
}

void NmeaGpsEmulator::poll(uint64_t now_us, const NmeaGpsTruth &t)
{
	uint8_t sink[256];
	while (::read(fd_, sink, sizeof sink) > 0) {
	} // whatever gpsd sends (probes) is ignored: a plain NMEA receiver
	if (!started_) {
		started_ = true;
		next_us_ = now_us;
	}
	if (now_us < next_us_)
		return;
	next_us_ = now_us - (now_us - next_us_) % period_us_ + period_us_;
	if (silent_)
		return;
	time_t utc = (time_t)(epoch_s_ + now_us / 1000000u);
	struct tm tm;
	gmtime_r(&utc, &tm);
	char hms[48], dmy[40];
	std::snprintf(hms, sizeof hms, "%02d%02d%02d.%02u", tm.tm_hour, tm.tm_min, tm.tm_sec,
		      (unsigned)(now_us % 1000000u / 10000u));
	std::snprintf(dmy, sizeof dmy, "%02d%02d%02d", tm.tm_mday, tm.tm_mon + 1, tm.tm_year % 100);
	char buf[160];
	if (t.sky) {
		std::snprintf(buf, sizeof buf, "GPGGA,%s,%s,%s,1,%02d,%.1f,%.1f,M,-32.0,M,,", hms,
			      coord(t.lat_deg, true).c_str(), coord(t.lon_deg, false).c_str(), t.satellites, t.hdop,
			      t.alt_m);
		send(sentence(buf));
		std::snprintf(buf, sizeof buf, "GPGSA,A,3,02,05,07,09,13,16,20,26,29,,,,%.1f,%.1f,%.1f", t.hdop * 1.6,
			      t.hdop, t.hdop * 1.3);
		send(sentence(buf));
		std::snprintf(buf, sizeof buf, "GPRMC,%s,A,%s,%s,0.0,0.0,%s,,,A", hms, coord(t.lat_deg, true).c_str(),
			      coord(t.lon_deg, false).c_str(), dmy);
		send(sentence(buf));
		// Satellites in view, four per GSV sentence (gpsd reports DOPs with them, in SKY).
		const int n = t.satellites < 0 ? 0 : t.satellites > 12 ? 12 : t.satellites;
		const int msgs = (n + 3) / 4;
		for (int m = 0; m < msgs; m++) {
			std::string body = "GPGSV," + std::to_string(msgs) + "," + std::to_string(m + 1) + "," +
					   (n < 10 ? "0" : "") + std::to_string(n);
			for (int k = 4 * m; k < n && k < 4 * m + 4; k++) {
				char sat[32];
				std::snprintf(sat, sizeof sat, ",%02d,%02d,%03d,%02d", 2 + 3 * k, 20 + 5 * k, (37 * k) % 360,
					      38 + k % 7);
				body += sat;
			}
			send(sentence(body));
		}
		sentences_ += (uint64_t)msgs;
	} else {
		std::snprintf(buf, sizeof buf, "GPGGA,%s,,,,,0,00,99.9,,M,,M,,", hms);
		send(sentence(buf));
		send(sentence("GPGSA,A,1,,,,,,,,,,,,,99.9,99.9,99.9"));
		send(sentence("GPGSV,1,1,00"));
		std::snprintf(buf, sizeof buf, "GPRMC,%s,V,,,,,,,%s,,,N", hms, dmy);
		send(sentence(buf));
	}
	sentences_ += 3;
}

void NmeaGpsEmulator::inject_garbage(size_t bytes)
{
	std::string g;
	for (size_t i = 0; i < bytes; i++) {
		garbage_state_ = garbage_state_ * 1103515245u + 12345u;
		g.push_back((char)(garbage_state_ >> 16));
	}
	send(g);
}

} // namespace db::sim
