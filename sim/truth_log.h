// SPDX-License-Identifier: Apache-2.0
//
// The ground-truth CSV (RUN_DIR/truth.csv): one row per truth period from the physics and the
// sensors' truth, the same columns whether the simulator runs in lockstep with the control
// stack's sim backend or plays the hardware in real time for HIL (hil_devices.h), so that the two
// runs of a scenario compare column by column (test/hil/hil_dive.sh).
#ifndef DB_SIM_TRUTH_LOG_H
#define DB_SIM_TRUTH_LOG_H

#include <cstdint>
#include <cstdio>

#include "physics.h"
#include "sensors.h"

namespace db::sim {

// t_s, x/y/z (m, world: z up), the body quaternion (w x y z), the velocity, each leg's angle,
// each drive's current and temperature, the battery's terminal voltage, the submerged fraction
// and the hull's air.
void truth_log_header(FILE *f);
void truth_log_row(FILE *f, uint64_t t_us, const Physics &phys, const Sensors &sensors);

} // namespace db::sim

#endif
