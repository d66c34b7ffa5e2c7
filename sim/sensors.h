// SPDX-License-Identifier: Apache-2.0
//
// Simulated sensors: sample the physics at each sensor's rate with noise from a seeded generator,
// in the real sensors' own conventions (IMU in FRD/NED like a MicroStrain; pressure like an MS5837).
#ifndef DB_SIM_SENSORS_H
#define DB_SIM_SENSORS_H

#include <cstdint>
#include <random>

#include "db_robot.h"
#include "hal_depth.h"
#include "hal_imu.h"
#include "hal_motor.h"
#include "physics.h"

namespace db::sim {

class Sensors {
public:
	Sensors(const db_robot &robot, const World &world, uint64_t seed);
	// Sample whatever is due at t_us (call once per physics step, after Physics::step).
	void update(uint64_t t_us, const Physics &p);
	const hal_imu_sample &imu() const { return imu_; }
	const hal_depth_sample &depth() const { return depth_; }
	bool imu_ready() const { return imu_.seq > 0; }
	bool depth_ready() const { return depth_.seq > 0; }

private:
	double gauss(double sigma);
	db_robot robot_;
	Water water_;
	std::mt19937_64 rng_;
	uint64_t imu_period_us_, depth_period_us_;
	uint64_t next_imu_us_ = 0, next_depth_us_ = 0;
	hal_imu_sample imu_{};
	hal_depth_sample depth_{};
};

} // namespace db::sim
#endif
