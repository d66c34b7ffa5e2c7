// SPDX-License-Identifier: Apache-2.0
#include "sensor_config.h"

#include <cassert>
#include <cmath>
#include <cstddef>
#include <cstdio>

#include "db_config.h"

namespace db::sim {

namespace {
#define OFF(f) offsetof(SensorConfig, f)
#define D(sec, key, field, lo, hi, def, help) {sec, key, DB_CONFIG_DOUBLE, OFF(field), 0, lo, hi, def, help}
#define V(sec, key, field, n, lo, hi, def, help) {sec, key, DB_CONFIG_DOUBLES, OFF(field), n, lo, hi, def, help}
#define RATE(sec, field, lo, def) D(sec, "rate_hz", field.rate_hz, lo, 1000, def, "Hz")
#define LATENCY(sec, field, def) D(sec, "latency_ms", field.latency_ms, 0, 1000, def, "ms from measurement to the control stack")

// The defaults here are the values config/sim-sensors.ini documents; keep the two in step.
const db_config_key keys[] = {
	D("imu", "rate_hz", imu.timing.rate_hz, -1, 1000, "-1", "Hz; -1: the robot file's imu_rate_hz"),
	LATENCY("imu", imu.timing, "2"),
	D("imu", "gyro_noise_rad_s", imu.gyro_noise_rad_s, -1, 1, "-1", "1-sigma, rad/s; -1: the robot file's"),
	V("imu", "gyro_bias_rad_s", imu.gyro_bias_rad_s, 3, -1, 1, "0.001 -0.0005 0.0008", "x y z FRD, rad/s"),
	D("imu", "gyro_bias_walk_rad_s_sqrt_s", imu.gyro_bias_walk_rad_s_sqrt_s, 0, 0.1, "0.00002", "rad/s/sqrt(s)"),
	D("imu", "accel_noise_m_s2", imu.accel_noise_m_s2, -1, 10, "-1", "1-sigma, m/s^2; -1: the robot file's"),
	V("imu", "accel_bias_m_s2", imu.accel_bias_m_s2, 3, -2, 2, "0.02 -0.01 0.03", "x y z FRD, m/s^2"),
	D("imu", "orientation_noise_rad", imu.orientation_noise_rad, 0, 0.5, "0.002", "1-sigma per axis, rad"),

	D("pressure", "rate_hz", pressure.timing.rate_hz, -1, 1000, "-1", "Hz; -1: the robot file's depth_rate_hz"),
	LATENCY("pressure", pressure.timing, "20"),
	D("pressure", "noise_pa", pressure.noise_pa, -1, 1e4, "-1", "1-sigma, Pa; -1: the robot file's"),
	D("pressure", "bias_pa", pressure.bias_pa, -1e5, 1e5, "0", "Pa"),
	D("pressure", "resolution_pa", pressure.resolution_pa, 0, 1e4, "10", "output quantum, Pa"),
	D("pressure", "full_scale_pa", pressure.full_scale_pa, 1e5, 1e8, "3000000", "saturation, Pa absolute"),
	D("pressure", "temperature_noise_c", pressure.temperature_noise_c, 0, 10, "0.01", "1-sigma, C"),

	RATE("encoder", encoder.timing, 1, "1000"),
	LATENCY("encoder", encoder.timing, "1"),
	D("encoder", "counts_per_rev", encoder.counts_per_rev, 0, 1e9, "16384", "per leg revolution; 0: exact"),
	D("encoder", "noise_counts", encoder.noise_counts, 0, 1e6, "0", "1-sigma, counts"),
	D("encoder", "velocity_noise_rad_s", encoder.velocity_noise_rad_s, 0, 10, "0.01", "1-sigma, rad/s"),

	D("motor", "current_noise_a", motor.current_noise_a, 0, 10, "0.05", "1-sigma, A"),
	D("motor", "temperature_noise_c", motor.temperature_noise_c, 0, 10, "0.2", "1-sigma, C"),

	RATE("battery", battery.timing, 1, "10"),
	LATENCY("battery", battery.timing, "0"),
	{"battery", "cells", DB_CONFIG_INT, OFF(battery.cells), 0, 1, 24, "4", "in series"},
	D("battery", "capacity_ah", battery.capacity_ah, 0.01, 1000, "10", "Ah"),
	D("battery", "internal_resistance_ohm", battery.internal_resistance_ohm, 0, 10, "0.06", "pack, ohm"),
	D("battery", "polarization_resistance_ohm", battery.polarization_resistance_ohm, 0, 10, "0.03", "pack, ohm"),
	D("battery", "polarization_time_s", battery.polarization_time_s, 0.1, 3600, "20", "s"),
	V("battery", "ocv_v", battery.ocv_v, kOcvPoints, 0, 5,
	  "3.00 3.45 3.55 3.62 3.68 3.74 3.80 3.88 3.96 4.06 4.20",
	  "per cell at SoC 0 0.1 ... 1, V, non-decreasing"),
	D("battery", "start_soc", battery.start_soc, 0, 1, "1", "0 .. 1"),
	D("battery", "hotel_current_a", battery.hotel_current_a, 0, 100, "2.5", "A"),
	D("battery", "noise_v", battery.noise_v, 0, 1, "0.01", "1-sigma, V"),

	D("leak", "delay_ms", leak.delay_ms, 0, 60000, "200", "ms"),

	RATE("gps", gps.timing, 0.1, "1"),
	LATENCY("gps", gps.timing, "100"),
	D("gps", "horizontal_noise_m", gps.horizontal_noise_m, 0, 100, "1.5", "1-sigma per axis, m"),
	D("gps", "vertical_noise_m", gps.vertical_noise_m, 0, 100, "3", "1-sigma, m"),
	D("gps", "hdop", gps.hdop, 0.5, 99, "1.2", "reported"),
	V("gps", "antenna_m", gps.antenna_m, 3, -2, 2, "0.0 0.0 0.08", "x y z body frame, m"),
	D("gps", "reacquire_s", gps.reacquire_s, 0, 600, "3", "s above water before a fix"),
	D("gps", "datum_lat_deg", gps.datum_lat_deg, -89, 89, "13.19", "world origin, deg"),
	D("gps", "datum_lon_deg", gps.datum_lon_deg, -180, 180, "-59.64", "world origin, deg"),

	RATE("hull", hull.timing, 1, "10"),
	LATENCY("hull", hull.timing, "20"),
	D("hull", "noise_pa", hull.noise_pa, 0, 1e4, "2", "1-sigma, Pa"),
	D("hull", "resolution_pa", hull.resolution_pa, 0, 1e4, "1", "output quantum, Pa"),
	D("hull", "full_scale_pa", hull.full_scale_pa, 5e4, 1e7, "120000", "saturation, Pa absolute"),
	D("hull", "temperature_noise_c", hull.temperature_noise_c, 0, 10, "0.01", "1-sigma, C"),
	D("hull", "seal_pressure_pa", hull.seal_pressure_pa, -1, 2e5, "-1", "Pa; -1: the world's atmospheric"),
	D("hull", "seal_temperature_c", hull.seal_temperature_c, -20, 60, "25", "C"),
	D("hull", "air_volume_l", hull.air_volume_l, 0.1, 1000, "10", "L"),
	D("hull", "heat_capacity_j_k", hull.heat_capacity_j_k, 1, 1e6, "600", "J/K"),
	D("hull", "water_k_w", hull.water_k_w, 0.001, 100, "0.5", "K/W"),
	D("hull", "electronics_heat_w", hull.electronics_heat_w, 0, 10000, "40", "W"),
	D("hull", "motor_heat_fraction", hull.motor_heat_fraction, 0, 1, "0.5", "of the drives' copper loss"),
	D("hull", "leak_ingress_ml_s", hull.leak_ingress_ml_s, 0, 1e5, "5", "mL/s while the leak fault is on"),
};
constexpr size_t kKeys = sizeof keys / sizeof keys[0];

bool check_timing(const char *section, const SensorTiming &t, std::string &err)
{
	if (!(t.rate_hz > 0)) {
		err = std::string("[") + section + "] rate_hz: must be > 0 (-1 where allowed: the robot file's)";
		return false;
	}
	const double in_flight = t.rate_hz * t.latency_ms * 1e-3;
	if (in_flight >= kSensorRingLen - 1) {
		char buf[200];
		std::snprintf(buf, sizeof buf,
			      "[%s] latency_ms: %g ms at %g Hz keeps %.0f samples in flight (at most %u)", section,
			      t.latency_ms, t.rate_hz, std::ceil(in_flight), kSensorRingLen - 2);
		err = buf;
		return false;
	}
	return true;
}

} // namespace

SensorConfig sensor_config_defaults()
{
	SensorConfig c{};
	char why[128];
	for (const db_config_key &k : keys) {
		const int rc = db_config_parse_value(&k, k.dflt, &c, why, sizeof why);
		assert(rc == 0 && "a default in the sensor key table does not parse");
		(void)rc;
	}
	return c;
}

SensorConfig sensor_config_ideal()
{
	SensorConfig c = sensor_config_defaults();
	c.imu.timing.latency_ms = 0;
	for (int i = 0; i < 3; i++)
		c.imu.gyro_bias_rad_s[i] = c.imu.accel_bias_m_s2[i] = 0;
	c.imu.gyro_bias_walk_rad_s_sqrt_s = 0;
	c.imu.orientation_noise_rad = 0;
	c.pressure.timing.latency_ms = 0;
	c.pressure.bias_pa = 0;
	c.pressure.resolution_pa = 0;
	c.pressure.temperature_noise_c = 0;
	c.encoder.timing.latency_ms = 0;
	c.encoder.counts_per_rev = 0;
	c.encoder.velocity_noise_rad_s = 0;
	c.motor.current_noise_a = c.motor.temperature_noise_c = 0;
	c.hull.timing.latency_ms = 0;
	c.hull.noise_pa = c.hull.resolution_pa = c.hull.temperature_noise_c = 0;
	return c;
}

bool sensor_config_load(const std::string &path, const db_robot &robot, SensorConfig &out, std::string &err)
{
	SensorConfig c{};
	char e[DB_CONFIG_ERR_LEN];
	if (db_config_load(path.c_str(), keys, kKeys, &c, e)) {
		err = e;
		return false;
	}
	for (unsigned i = 1; i < kOcvPoints; i++)
		if (c.battery.ocv_v[i] < c.battery.ocv_v[i - 1]) {
			err = path + ": [battery] ocv_v: must not decrease with SoC (value " + std::to_string(i + 1) + ")";
			return false;
		}
	sensor_config_resolve(c, robot);
	if (!sensor_config_check(c, err)) {
		err = path + ": " + err;
		return false;
	}
	out = c;
	return true;
}

void sensor_config_resolve(SensorConfig &c, const db_robot &robot)
{
	if (c.imu.timing.rate_hz < 0)
		c.imu.timing.rate_hz = robot.imu_rate_hz;
	if (c.imu.gyro_noise_rad_s < 0)
		c.imu.gyro_noise_rad_s = robot.imu_gyro_noise_rad_s;
	if (c.imu.accel_noise_m_s2 < 0)
		c.imu.accel_noise_m_s2 = robot.imu_accel_noise_m_s2;
	if (c.pressure.timing.rate_hz < 0)
		c.pressure.timing.rate_hz = robot.depth_rate_hz;
	if (c.pressure.noise_pa < 0)
		c.pressure.noise_pa = robot.depth_noise_pa;
}

bool sensor_config_check(const SensorConfig &c, std::string &err)
{
	return check_timing("imu", c.imu.timing, err) && check_timing("pressure", c.pressure.timing, err) &&
	       check_timing("encoder", c.encoder.timing, err) && check_timing("battery", c.battery.timing, err) &&
	       check_timing("gps", c.gps.timing, err) && check_timing("hull", c.hull.timing, err);
}

} // namespace db::sim
