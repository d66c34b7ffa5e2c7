// SPDX-License-Identifier: Apache-2.0
//
// Simulated IMU and pressure sensor.  The physics works in x forward, y left, z up (body and
// world); the IMU reports FRD/NED, which is the same frames turned 180 degrees about x: a vector
// (x, y, z) becomes (x, -y, -z) and an orientation (w, x, y, z) becomes (w, x, -y, -z).
//
// Noise draws happen in a fixed order (gyro xyz, accel xyz, then pressure) only when a sample is
// due, so a seed and a step sequence give the same samples every run.
#include "sensors.h"

#include <cmath>

namespace db::sim {
namespace {

uint64_t period_us(double rate_hz) { return static_cast<uint64_t>(std::llround(1e6 / rate_hz)); }

// tunable: water temperature reported by the pressure sensor (the physics has no temperature).
constexpr double kWaterTemperature_c = 20.0;

} // namespace

Sensors::Sensors(const db_robot &robot, const World &world, uint64_t seed)
	: robot_(robot), water_(world.water), rng_(seed), imu_period_us_(period_us(robot.imu_rate_hz)),
	  depth_period_us_(period_us(robot.depth_rate_hz))
{
}

double Sensors::gauss(double sigma)
{
	// normal_distribution requires sigma > 0; a noiseless sensor draws nothing.
	if (!(sigma > 0))
		return 0.0;
	std::normal_distribution<double> n(0.0, sigma);
	return n(rng_);
}

void Sensors::update(uint64_t t_us, const Physics &p)
{
	if (t_us >= next_imu_us_) {
		const BodyState b = p.body();
		double f[3];
		p.specific_force_body(f);
		const double sg = robot_.imu_gyro_noise_rad_s, sa = robot_.imu_accel_noise_m_s2;
		imu_.gyro_rad_s[0] = b.omega_body_rad_s[0] + gauss(sg);
		imu_.gyro_rad_s[1] = -b.omega_body_rad_s[1] + gauss(sg);
		imu_.gyro_rad_s[2] = -b.omega_body_rad_s[2] + gauss(sg);
		imu_.accel_m_s2[0] = f[0] + gauss(sa);
		imu_.accel_m_s2[1] = -f[1] + gauss(sa);
		imu_.accel_m_s2[2] = -f[2] + gauss(sa);
		const double *q = b.quat_wxyz;
		const double qn = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
		imu_.q_ned_frd[0] = q[0] / qn;
		imu_.q_ned_frd[1] = q[1] / qn;
		imu_.q_ned_frd[2] = -q[2] / qn;
		imu_.q_ned_frd[3] = -q[3] / qn;
		imu_.timestamp_us = t_us;
		imu_.seq++;
		// Keep the sensor's own cadence; skip samples a caller stepped past rather than burst.
		while (next_imu_us_ <= t_us)
			next_imu_us_ += imu_period_us_;
	}
	if (t_us >= next_depth_us_) {
		const BodyState b = p.body();
		const double *q = b.quat_wxyz;
		const double *r = robot_.depth_sensor_m;
		// z row of the body -> world rotation matrix of q
		const double rz[3] = {2 * (q[1] * q[3] - q[0] * q[2]), 2 * (q[2] * q[3] + q[0] * q[1]),
				      1 - 2 * (q[1] * q[1] + q[2] * q[2])};
		const double port_z_m = b.pos_m[2] + rz[0] * r[0] + rz[1] * r[1] + rz[2] * r[2];
		const double depth_m = port_z_m < 0 ? -port_z_m : 0.0;
		depth_.pressure_pa = water_.atmospheric_pa +
				     water_.density_kg_m3 * water_.gravity_m_s2 * depth_m +
				     gauss(robot_.depth_noise_pa);
		depth_.temperature_c = kWaterTemperature_c;
		depth_.timestamp_us = t_us;
		depth_.seq++;
		while (next_depth_us_ <= t_us)
			next_depth_us_ += depth_period_us_;
	}
}

} // namespace db::sim
