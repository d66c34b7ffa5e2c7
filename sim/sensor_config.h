// SPDX-License-Identifier: Apache-2.0
//
// The simulated sensors' imperfections (config/sim-sensors.ini): rate, noise, bias, latency and
// range of every sensor the control stack reads, and the battery model.  Every key, its unit,
// range and default is in one table in sensor_config.cpp; the .ini file documents the sources.
//
// Timing of every sensor: it measures at t = k / rate_hz (k = 0, 1, ...) and the control stack
// sees that measurement from t + latency_ms on.  Latency is held in a fixed ring of
// kSensorRingLen samples, so rate_hz * latency_ms / 1000 must stay below kSensorRingLen - 1
// (checked on load).
#ifndef DB_SIM_SENSOR_CONFIG_H
#define DB_SIM_SENSOR_CONFIG_H

#include <string>

#include "db_robot.h"

namespace db::sim {

// Samples in flight per sensor (a compile-time bound keeps the sensors allocation-free).
constexpr unsigned kSensorRingLen = 128;
// Points of the battery's open-circuit-voltage curve: SoC 0, 0.1, ..., 1.
constexpr unsigned kOcvPoints = 11;

struct SensorTiming {
	double rate_hz;
	double latency_ms;
};

struct ImuConfig {
	SensorTiming timing;            // rate_hz < 0 (the default): the robot file's imu_rate_hz
	double gyro_noise_rad_s;        // 1-sigma white noise; < 0: the robot file's value
	double gyro_bias_rad_s[3];      // constant, FRD
	double gyro_bias_walk_rad_s_sqrt_s; // random walk of the gyro bias, rad/s per sqrt(s)
	double accel_noise_m_s2;        // 1-sigma; < 0: the robot file's value
	double accel_bias_m_s2[3];      // constant, FRD
	double orientation_noise_rad;   // 1-sigma per axis, small rotation on the attitude output
};

struct PressureConfig {
	SensorTiming timing;            // rate_hz < 0: the robot file's depth_rate_hz
	double noise_pa;                // 1-sigma; < 0: the robot file's depth_noise_pa
	double bias_pa;
	double resolution_pa;           // output quantum (0: none)
	double full_scale_pa;           // the sensor saturates here (MS5837-30BA: 30 bar absolute)
	double temperature_noise_c;
};

struct EncoderConfig {
	SensorTiming timing;            // the drive's whole state (angle, velocity, current, temp.)
	double counts_per_rev;          // at the leg (absolute encoder on the output shaft)
	double noise_counts;            // 1-sigma, before quantisation
	double velocity_noise_rad_s;
};

struct MotorConfig {
	double current_noise_a;
	double temperature_noise_c;
};

struct BatteryConfig {
	SensorTiming timing;            // of the voltage measurement (ADC) the control stack reads
	int cells;                      // in series
	double capacity_ah;
	double internal_resistance_ohm; // pack, ohmic part: the instant sag
	double polarization_resistance_ohm; // pack, slow part (one RC pair): the partial recovery
	double polarization_time_s;     // its time constant
	double ocv_v[kOcvPoints];       // per cell, at SoC 0, 0.1, ..., 1
	double start_soc;               // 0 .. 1
	double hotel_current_a;         // computers, sensors, camera: always drawn
	double noise_v;                 // 1-sigma of the measurement
};

struct LeakConfig {
	double delay_ms;                // from the leak to the probe reading wet
};

struct GpsConfig {
	SensorTiming timing;
	double horizontal_noise_m;      // 1-sigma per axis (north, east)
	double vertical_noise_m;
	double hdop;
	double antenna_m[3];            // body frame (x fwd, y left, z up) from the centre of mass
	double reacquire_s;             // antenna continuously above water this long before a fix
	double datum_lat_deg;           // world origin
	double datum_lon_deg;
};

// The barometer inside the hull and the hull's air it measures (hull.h has the model).
struct HullConfig {
	SensorTiming timing;            // the barometer's conversions
	double noise_pa;                // 1-sigma
	double resolution_pa;           // output quantum (0: none)
	double full_scale_pa;           // the reading saturates here (MS5611: 1200 mbar)
	double temperature_noise_c;     // 1-sigma
	double seal_pressure_pa;        // the air when the hull was closed; < 0: the world's atmospheric
	double seal_temperature_c;      // ... and its temperature, where the run starts
	double air_volume_l;            // free air inside the sealed hull
	double heat_capacity_j_k;       // the air and what warms with it (boards, frame), lumped
	double water_k_w;               // thermal resistance from that node to the water, K/W
	double electronics_heat_w;      // computers, sensors, camera: always
	double motor_heat_fraction;     // of the drives' copper loss I^2 R that warms the air
	double leak_ingress_ml_s;       // water entering while the leak fault is on
};

struct SensorConfig {
	ImuConfig imu;
	PressureConfig pressure;
	EncoderConfig encoder;
	MotorConfig motor;
	BatteryConfig battery;
	LeakConfig leak;
	GpsConfig gps;
	HullConfig hull;
};

// The table's defaults (the values config/sim-sensors.ini ships with).
SensorConfig sensor_config_defaults();
// The ideal sensors the first physics tests assume: the robot file's IMU and pressure rates and
// noise, and otherwise no bias, no latency, no quantisation, no orientation or temperature noise
// (the hull's barometer likewise: no noise, quantum or latency); battery, leak, GPS and the hull's
// air as the defaults.
SensorConfig sensor_config_ideal();
// Load path and resolve it against robot (its [sensors] rates and noise where a key says -1);
// false with err = "path:line: [section] key: why (help)" (or "path: [section] key: why") on any
// error, out untouched.
bool sensor_config_load(const std::string &path, const db_robot &robot, SensorConfig &out, std::string &err);
// Replace the "from the robot file" values (< 0) with robot's; resolved values are left alone.
void sensor_config_resolve(SensorConfig &c, const db_robot &robot);
// After resolve: every sensor's latency fits its ring.  false with err naming section and key.
bool sensor_config_check(const SensorConfig &c, std::string &err);

} // namespace db::sim
#endif
