// SPDX-License-Identifier: Apache-2.0
//
// Per-tick cost of the gait and leg layers: one gait_step and six leg_control_step, the work the
// gait and legs jobs do every 1 ms tick, in the swim (thrust mixer, oscillators) and walk (Buehler
// clock) gaits.  tools/run-bench.sh turns the results into build/bench/results.jsonl.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>

#include "../../firmware/gait.h"
#include "../../firmware/gait_config.h"
#include "../../firmware/leg.h"
#include "db_robot.h"

namespace {

void tick(benchmark::State &state, gait_kind kind)
{
	db_robot robot;
	char err[DB_ROBOT_ERR_LEN];
	gait_settings s;
	char gerr[GAIT_CONFIG_ERR_LEN];
	if (db_robot_load("config/aqua.ini", &robot, err) || gait_config_load("config/gait.ini", &s, gerr))
		std::abort();
	static gait g;
	static leg_control lc;
	if (gait_init(&g, &s.gait, s.gait.rest_angle_rad) || leg_control_init(&lc, &s.leg, &robot))
		std::abort();
	leg_target out[DB_LEGS];
	for (int i = 0; i < 100; i++)
		gait_step(&g, nullptr, 1e-3, out);
	gait_set(&g, kind);
	hal_motor_state m[DB_LEGS] = {};
	for (auto &x : m)
		x.status = HAL_MOTOR_ENABLED;
	hal_motor_cmd cmd[DB_LEGS];
	unsigned k = 0;
	for (auto _ : state) {
		// A command that keeps changing, so the mixer and the limiters always work.
		double u = std::sin(k * 1e-3);
		gait_cmd c{0.8 * u, 0.3, -0.2 * u, 0.1, 0.4 * u};
		gait_step(&g, &c, 1e-3, out);
		for (unsigned i = 0; i < DB_LEGS; i++) {
			benchmark::DoNotOptimize(leg_control_step(&lc, i, &out[i], &m[i], 1e-3, &cmd[i]));
			m[i].angle_rad = cmd[i].angle_rad; // an ideal drive
			m[i].velocity_rad_s = cmd[i].velocity_ff_rad_s;
		}
		k++;
	}
	benchmark::DoNotOptimize(cmd);
}

void BM_GaitLegsTickSwim(benchmark::State &state)
{
	tick(state, GAIT_SWIM);
}
BENCHMARK(BM_GaitLegsTickSwim);

void BM_GaitLegsTickWalk(benchmark::State &state)
{
	tick(state, GAIT_WALK);
}
BENCHMARK(BM_GaitLegsTickWalk);

} // namespace

BENCHMARK_MAIN();
