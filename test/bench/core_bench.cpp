// SPDX-License-Identifier: Apache-2.0
//
// Micro-benchmarks of the per-tick work: one physics step, one control tick (fake HAL), one
// MAVLink datagram parse.  tools/run-bench.sh turns the results into build/bench/results.jsonl.
#include <benchmark/benchmark.h>
#include <cstring>

#include "../../firmware/control.h"
#include "../../sim/physics.h"
#include "db_mav.h"
#include "db_robot.h"
#include "hal.h"
#include "hal_fake.h"

namespace {

db_robot load_robot()
{
	db_robot r;
	char err[DB_ROBOT_ERR_LEN];
	if (db_robot_load("config/aqua.ini", &r, err))
		std::abort();
	return r;
}

void BM_PhysicsStep(benchmark::State &state)
{
	db_robot robot = load_robot();
	db::sim::Physics p(robot, db::sim::World{});
	double pos[3] = {0, 0, -2};
	p.reset(pos, 0);
	db::sim::LegCommand legs[DB_LEGS];
	double t = 0;
	for (auto _ : state) {
		for (unsigned i = 0; i < DB_LEGS; i++) {
			legs[i].enabled = true;
			legs[i].angle_rad = 0.5 * std::cos(2 * M_PI * 2 * t + (i % 2) * M_PI);
		}
		p.step(0.001, legs);
		t += 0.001;
	}
}
BENCHMARK(BM_PhysicsStep);

void BM_ControlTick(benchmark::State &state)
{
	db_robot robot = load_robot();
	control_config cfg;
	char err[CONTROL_CONFIG_ERR_LEN];
	if (control_config_load("config/control.ini", &cfg, err))
		std::abort();
	cfg.allow_unsigned = true;
	hal_board_config bc{"fake", nullptr, nullptr};
	hal_board b;
	char herr[256];
	if (hal_board_open(&bc, &b, herr))
		std::abort();
	hal_fake *f = hal_fake_of(&b);
	f->imu_rc = 0;
	f->imu = hal_imu_sample{{1, 0, 0, 0}, {0, 0, 0}, {0, 0, -9.81}, 0, 1};
	f->depth_rc = 0;
	f->depth = hal_depth_sample{101325 + 10000, 20, 0, 1};
	static control c;
	control_init(&c, &robot, &cfg, &b, nullptr, 1700000000000000ull);
	mavlink_message_t msg;
	mavlink_msg_command_long_pack(1, DB_MAV_COMPID_VISION, &msg, 1, 1, MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0,
				      0, 0, 0, 0, 0);
	uint8_t buf[MAVLINK_MAX_PACKET_LEN];
	hal_fake_link_push(f, buf, mavlink_msg_to_send_buffer(buf, &msg));
	uint64_t t = 0;
	for (auto _ : state) {
		f->now_us = t;
		f->depth.seq++;
		f->depth.timestamp_us = t;
		f->link_out_count = 0;
		control_tick(&c, t);
		t += c.period_us;
	}
	hal_board_close(&b);
}
BENCHMARK(BM_ControlTick);

void BM_MavParseSignedHeartbeat(benchmark::State &state)
{
	uint8_t key[DB_MAV_KEY_BYTES];
	std::memset(key, 7, sizeof key);
	db_mav tx, rx;
	db_mav_init(&tx, 1, 191, 1, key, false, 1700000000000000ull);
	db_mav_init(&rx, 1, 1, 0, key, false, 1700000000000000ull);
	uint8_t buf[MAVLINK_MAX_PACKET_LEN];
	uint64_t t = 0;
	for (auto _ : state) {
		db_mav_tick(&tx, t);
		uint16_t n = db_mav_heartbeat(&tx, MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID, 0, 0, 0, buf);
		benchmark::DoNotOptimize(db_mav_parse(&rx, buf, n, t, nullptr, nullptr));
		t += 100;
	}
	if (rx.stats.rx_messages != (uint64_t)state.iterations())
		state.SkipWithError("signed heartbeats were rejected");
}
BENCHMARK(BM_MavParseSignedHeartbeat);

} // namespace

BENCHMARK_MAIN();
