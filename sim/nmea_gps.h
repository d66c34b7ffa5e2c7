// SPDX-License-Identifier: Apache-2.0
//
// An emulated NMEA 0183 GPS receiver on a serial line (a pty's master side, which gpsd reads in
// HIL): GGA, GSA and RMC once per period from the position it is given, with a fix only while the
// antenna has the sky (the robot at the surface), "no fix" sentences otherwise, as a real
// receiver keeps talking under water.  Faults: silence (the receiver lost) and garbage bytes.
// Time is an input: poll() takes the simulation's time; UTC is that plus a fixed epoch.
#ifndef SIM_NMEA_GPS_H
#define SIM_NMEA_GPS_H

#include <cstddef>
#include <cstdint>
#include <string>

namespace db::sim {

struct NmeaGpsTruth {
	bool sky = true;            // antenna above water
	double lat_deg = 45.5048;   // Montreal (McGill, the thesis's lab)
	double lon_deg = -73.5772;
	double alt_m = 0.2;
	double hdop = 0.9;
	int satellites = 9;
};

class NmeaGpsEmulator {
public:
	// fd: the emulator's end (non-blocking; the caller owns it).  period_us: 1 s like a real one.
	explicit NmeaGpsEmulator(int fd, uint64_t period_us = 1000000, uint64_t utc_epoch_s = 1796000000);

	void poll(uint64_t now_us, const NmeaGpsTruth &truth);
	void set_silent(bool on) { silent_ = on; }
	void inject_garbage(size_t bytes);

	uint64_t sentences() const { return sentences_; }
	uint64_t tx_dropped() const { return dropped_; }

	// "$" + body + "*" + checksum + CRLF (exposed for tests).
	static std::string sentence(const std::string &body);

private:
	void send(const std::string &s);

	int fd_;
	uint64_t period_us_, epoch_s_, next_us_ = 0;
	bool started_ = false, silent_ = false;
	uint64_t sentences_ = 0, dropped_ = 0;
	uint32_t garbage_state_ = 12345;
};

} // namespace db::sim

#endif
