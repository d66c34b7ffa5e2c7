// SPDX-License-Identifier: Apache-2.0
//
// An emulated MicroStrain 3DM-GX5 class IMU on a serial line (a pty's master side for HIL): it
// answers the MIP commands the IMU backend sends at start-up (common/include/db_mip.h: ping, idle,
// resume, IMU base rate, IMU message format, stream enable) and streams accelerometer, gyro and
// quaternion packets at the configured decimation of its base rate, from the attitude and motion
// it is given (the simulator's physics in HIL).  Bus-level faults for HIL tests: garbage bytes on
// the line, a stall (silence), corrupted checksums, non-finite values.
// Time is an input: poll() is called with the simulation's time.
#ifndef SIM_MIP_IMU_H
#define SIM_MIP_IMU_H

#include <cstddef>
#include <cstdint>
#include <random>

#include "db_mip.h"

namespace db::sim {

// What the sensor measures, in its own conventions (hal_imu.h): FRD body, NED world.
struct MipImuTruth {
	double q_ned_frd[4] = {1, 0, 0, 0};
	double gyro_rad_s[3] = {0, 0, 0};
	double accel_m_s2[3] = {0, 0, -9.80665};
};

struct MipImuParams {
	uint16_t base_rate_hz = 1000; // 3DM-GX5-25: 1 kHz IMU base rate
};

struct MipImuStats {
	uint64_t commands = 0;        // well-formed commands answered
	uint64_t refused = 0;         // answered with an error code
	uint64_t packets_sent = 0;
	uint64_t tx_dropped = 0;      // the line's buffer was full (the host stopped reading)
	db_mip_parser_stats parser{}; // what came in
};

class MipImuEmulator {
public:
	// fd: the emulator's end of the line (non-blocking; the caller owns it).
	MipImuEmulator(int fd, const MipImuParams &params = {});

	// Answer pending commands and send the data due up to now_us.
	void poll(uint64_t now_us, const MipImuTruth &truth);

	// ---- faults ----
	void inject_garbage(size_t bytes, uint32_t seed); // random bytes, once, now
	void set_stalled(bool on) { stalled_ = on; }       // no data packets (still answers commands)
	void corrupt_next(unsigned packets) { corrupt_ += packets; } // wrong checksum on the next n
	void set_non_finite(bool on) { nan_ = on; }        // NaN gyro values

	bool streaming() const { return stream_on_ && resumed_ && decimation_ > 0; }
	unsigned decimation() const { return decimation_; }
	const MipImuStats &stats() const { return stats_; }

private:
	void handle(const db_mip_packet &pkt);
	void reply(uint8_t set, uint8_t cmd, uint8_t code, uint8_t extra_field = 0, const uint8_t *extra = nullptr,
		   size_t extra_len = 0);
	void send(const uint8_t *bytes, size_t n);
	void send_sample(const MipImuTruth &truth);

	int fd_;
	MipImuParams params_;
	db_mip_parser parser_{};
	MipImuStats stats_;
	bool resumed_ = true;   // a GX5 powers up streaming its last saved format...
	bool stream_on_ = false; // ...which here is none until configured
	unsigned decimation_ = 0;
	uint64_t next_us_ = 0;
	bool stalled_ = false, nan_ = false;
	unsigned corrupt_ = 0;
	std::mt19937 rng_;
};

} // namespace db::sim

#endif
