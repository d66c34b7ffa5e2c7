// SPDX-License-Identifier: Apache-2.0
//
// control_tick on the fake board for N ticks, armed and swimming under a signed link, for
// callgrind: tools/bench-rt.sh runs it as
//   valgrind --tool=callgrind --toggle-collect=control_tick control_callgrind --ticks N
// and reports the instructions counted inside control_tick divided by N
// (control.instructions_per_tick).  The fake board makes no system calls, so the count is the
// stack's own work at the robot's sensor rates (aqua.ini): sensors, link parsing (the vision stack's commands at 10 Hz, each signature
// checked), safety, autopilot, gait, legs and telemetry packing and signing.
// Not a Google Benchmark program: tools/run-bench.sh runs it only under callgrind.
// Run from the repository root.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "../../firmware/control.h"
#include "db_mav.h"
#include "db_robot.h"
#include "hal.h"
#include "hal_fake.h"

namespace {

const uint8_t kKey[DB_MAV_KEY_BYTES] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16,
					17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32};
constexpr uint64_t kUnixT0_us = 1700000000ull * 1000000ull;

[[noreturn]] void die(const char *what, const char *err)
{
	std::fprintf(stderr, "control_callgrind: %s: %s\n", what, err);
	std::exit(1);
}

void push(hal_fake *f, db_mav *vision, const mavlink_message_t &msg)
{
	uint8_t buf[MAVLINK_MAX_PACKET_LEN];
	uint16_t n = db_mav_serialize(vision, &msg, buf);
	if (hal_fake_link_push(f, buf, n))
		die("link", "fake queue full");
}

} // namespace

int main(int argc, char **argv)
{
	long ticks = 20000;
	for (int i = 1; i < argc; i++) {
		if (!std::strcmp(argv[i], "--ticks") && i + 1 < argc)
			ticks = std::strtol(argv[++i], nullptr, 10);
		else if (!std::strcmp(argv[i], "--help")) {
			std::printf("usage: control_callgrind [--ticks N]  (run under callgrind; see tools/bench-rt.sh)\n");
			return 0;
		} else {
			std::fprintf(stderr, "control_callgrind: unknown argument '%s'\n", argv[i]);
			return 2;
		}
	}
	if (ticks < 1)
		die("--ticks", "expected N >= 1");

	static db_robot robot;
	static control_config cfg;
	char err[CONTROL_CONFIG_ERR_LEN];
	if (db_robot_load("config/aqua.ini", &robot, err))
		die("config/aqua.ini", err);
	if (control_config_load("config/control.ini", &cfg, err))
		die("config/control.ini", err);
	hal_board_config bc{"fake", nullptr, nullptr};
	static hal_board board;
	char herr[256];
	if (hal_board_open(&bc, &board, herr))
		die("fake board", herr);
	hal_fake *f = hal_fake_of(&board);
	f->imu_rc = 0;
	f->imu = hal_imu_sample{{1, 0, 0, 0}, {0, 0, 0}, {0, 0, -9.81}, 0, 1};
	f->depth_rc = 0;
	f->depth = hal_depth_sample{101325 + 997 * 9.80665 * 1.5, 20, 0, 1};

	static control c;
	if (control_init(&c, &robot, &cfg, &board, kKey, kUnixT0_us))
		die("control_init", "refused");
	static db_mav vision;
	db_mav_init(&vision, DB_MAV_SYSID, DB_MAV_COMPID_VISION, 1, kKey, false, kUnixT0_us);

	// The sensors stream at the robot's rates (config/aqua.ini [sensors]: IMU 100 Hz, depth 50 Hz),
	// the drives' state every tick (one CiA 402 TPDO per SYNC).
	const long imu_every = std::max(1L, std::lround(cfg.rate_hz / robot.imu_rate_hz));
	const long depth_every = std::max(1L, std::lround(cfg.rate_hz / robot.depth_rate_hz));
	mavlink_message_t msg;
	uint64_t t = 0;
	for (long k = 0; k < ticks; k++, t += c.period_us) {
		f->now_us = t;
		// A live sensor's noise: the stack takes bit-identical samples for a hung sensor.
		if (k % imu_every == 0) {
			f->imu.timestamp_us = t;
			f->imu.seq++;
			double wobble = (double)((f->imu.seq * 2654435761u) >> 24) / 255.0 - 0.5;
			f->imu.gyro_rad_s[0] = 1e-3 * wobble;
			f->imu.accel_m_s2[2] = -9.81 + 1e-2 * wobble;
		}
		if (k % 100 == 0) { // the hull's barometer at 10 Hz
			f->hull.timestamp_us = t;
			f->hull.seq++;
		}
		if (k % depth_every == 0) {
			f->depth.timestamp_us = t;
			f->depth.seq++;
			double wobble = (double)((f->depth.seq * 2654435761u) >> 24) / 255.0 - 0.5;
			f->depth.pressure_pa = 101325 + 997 * 9.80665 * 1.5 + 2.0 * wobble;
		}
		f->link_out_count = 0;
		db_mav_tick(&vision, t);
		// The vision stack at 10 Hz: heartbeat, then (armed) a depth target and a surge command.
		if (k % 100 == 0) {
			mavlink_msg_heartbeat_pack_status(vision.sysid, vision.compid, db_mav_tx(&vision), &msg,
							  MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID, 0, 0,
							  MAV_STATE_ACTIVE);
			push(f, &vision, msg);
			if (k == 100) { // after BOOT -> DISARMED (sensors valid)
				mavlink_msg_command_long_pack_status(vision.sysid, vision.compid, db_mav_tx(&vision),
								     &msg, 1, 1, MAV_CMD_COMPONENT_ARM_DISARM, 0,
								     1, 0, 0, 0, 0, 0, 0);
				push(f, &vision, msg);
			} else if (k > 100) {
				mavlink_msg_set_position_target_local_ned_pack_status(
					vision.sysid, vision.compid, db_mav_tx(&vision), &msg, (uint32_t)(t / 1000), 1,
					1, MAV_FRAME_LOCAL_NED, 0xffb, 0, 0, 2.0f, 0, 0, 0, 0, 0, 0, 0, 0);
				push(f, &vision, msg);
				mavlink_msg_manual_control_pack_status(vision.sysid, vision.compid, db_mav_tx(&vision),
								       &msg, 1, 600, 0, 500, 0, 0, 0, 0, 0, 0, 0,
								       0, 0, 0, 0, 0);
				push(f, &vision, msg);
			}
		}
		control_tick(&c, t);
	}
	bool swimming = c.mode == CONTROL_MODE_SWIM && f->motor_cmds[0] > 0 && c.surge_cmd > 0 &&
			c.fsr.raised == 0;
	std::printf("control_callgrind: %ld ticks, %s (mode %s, failsafes raised 0x%x), %llu messages "
		    "accepted, %llu rejected\n",
		    ticks, swimming ? "armed and swimming" : "NOT SWIMMING", mode_name(c.mode),
		    (unsigned)c.fsr.raised,
		    (unsigned long long)c.mav.stats.rx_messages,
		    (unsigned long long)(c.mav.stats.rx_bad_crc + c.mav.stats.rx_bad_signature +
					 c.mav.stats.rx_replay + c.mav.stats.rx_unsigned));
	hal_board_close(&board);
	return swimming ? 0 : 1;
}
