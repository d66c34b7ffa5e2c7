// SPDX-License-Identifier: Apache-2.0
//
// Simulated sensors: sample the physics at each sensor's rate with noise, bias, quantisation and
// latency from config/sim-sensors.ini (sensor_config.h), in the real sensors' own conventions
// (IMU in FRD/NED like a MicroStrain; pressure like an MS5837-30BA; leg drives like CiA 402
// drives with an absolute encoder at the leg), plus the battery, the leak probe, the GPS and the
// barometer inside the hull with the hull's air it measures (hull.h), and the sensor faults the
// scenario scripts (faults.h).
//
// Timing: each sensor measures at t = k * period (from t = 0; a step that jumps past a due time
// skips it rather than bursting) and the control stack sees that measurement from t + latency on.
// A sample's timestamp_us is its measurement time, so now - timestamp_us is the latency the
// control stack can observe; seq counts the sensor's samples from 1.
//
// Deterministic: one mt19937_64 seeded by the caller, drawn in a fixed order within an update
// (IMU, pressure, the six drives in leg order, battery, GPS), and only for a noise that is not
// zero or a fault that needs random values.  The hull's barometer draws from a second generator
// of its own, so adding it left every other sensor's samples as they were.  Same seed, config,
// physics and fault script: the same samples, bit for bit.  No allocation after construction.
#ifndef DB_SIM_SENSORS_H
#define DB_SIM_SENSORS_H

#include <array>
#include <cstdint>
#include <random>

#include "db_robot.h"
#include "faults.h"
#include "hull.h"
#include "hal_depth.h"
#include "hal_gps.h"
#include "hal_hull.h"
#include "hal_imu.h"
#include "hal_motor.h"
#include "hal_sim_wire.h"
#include "physics.h"
#include "sensor_config.h"

namespace db::sim {

// A 4S Li-ion pack: SoC integrates the current drawn; the terminal voltage is
// OCV(SoC) - I * (R_int + R_extra) - V_pol, with V_pol an RC pair (R_pol, tau) that charges under
// load, so the voltage drops at once when a load starts, sags further over tau, and after the load
// stops recovers the ohmic part at once and the rest over tau (a little less than it lost: SoC
// fell).  Discharge only: no charging, no regeneration.
class Battery {
public:
	explicit Battery(const BatteryConfig &c);
	// Draw current_a (>= 0) for dt_s.
	void step(double dt_s, double current_a);
	double terminal_v() const;       // under the current of the last step
	double ocv_v() const;            // open-circuit voltage of the pack at the present SoC
	double soc() const { return soc_; }
	double current_a() const { return current_a_; }
	// A failing cell: extra series resistance (battery_sag fault), 0 = none.
	void set_extra_resistance_ohm(double r) { extra_ohm_ = r; }

private:
	BatteryConfig c_;
	double soc_, current_a_ = 0, pol_v_ = 0, extra_ohm_ = 0;
};

// A fixed-capacity queue of samples waiting out their latency.
template <typename T> class SampleRing {
public:
	// Queue a sample the control stack may see from visible_us on.  A full ring drops its
	// oldest sample (sensor_config_check makes that impossible for a checked config).
	void push(uint64_t visible_us, const T &s)
	{
		if (n_ == kSensorRingLen) {
			head_ = (head_ + 1) % kSensorRingLen;
			n_--;
		}
		buf_[(head_ + n_) % kSensorRingLen] = {visible_us, s};
		n_++;
	}
	// Move every sample visible at t_us, oldest first, into latest; false if there was none.
	bool pop_visible(uint64_t t_us, T &latest)
	{
		bool any = false;
		while (n_ && buf_[head_].visible_us <= t_us) {
			latest = buf_[head_].sample;
			head_ = (head_ + 1) % kSensorRingLen;
			n_--;
			any = true;
		}
		return any;
	}

private:
	struct Entry {
		uint64_t visible_us;
		T sample;
	};
	std::array<Entry, kSensorRingLen> buf_{};
	unsigned head_ = 0, n_ = 0;
};

class Sensors {
public:
	// The ideal sensors of sensor_config_ideal() (the robot file's IMU and pressure noise and
	// rates, no bias, no latency): what the physics tests use.
	Sensors(const db_robot &robot, const World &world, uint64_t seed);
	// config as sensor_config_load gave it (values < 0 are resolved against robot here; the
	// config must pass sensor_config_check: a programmer error otherwise).
	Sensors(const db_robot &robot, const World &world, const SensorConfig &config, uint64_t seed);

	// Sample whatever is due at t_us and integrate the battery since the last call.  Call once
	// per physics step, after Physics::step (and after FaultSchedule::apply), with t_us
	// non-decreasing; the first call is normally at t = 0.
	void update(uint64_t t_us, const Physics &p);

	// What the control stack sees at the last update (latency applied).
	const hal_imu_sample &imu() const { return imu_; }
	bool imu_ready() const { return imu_.seq > 0; }
	// 0; -EAGAIN no sample yet; -EIO the driver rejected the last packet (imu_garbage value=1).
	int imu_status() const;
	const hal_depth_sample &depth() const { return depth_; }
	bool depth_ready() const { return depth_.seq > 0; }
	// 0; -EAGAIN no conversion yet; -EIO the chip stopped answering (pressure_stuck value=1).
	// A reading beyond full scale is not an error: it saturates at full_scale_pa, as the chip does.
	int depth_status() const;
	// Leg i's drive state (status: HAL_MOTOR_FAULT if the drive reported a fault or is dead,
	// else HAL_MOTOR_ENABLED; fill() turns that into DISABLED for a drive not enabled).
	// A dead drive's state is its last answer (timestamp frozen), with status FAULT.
	hal_motor_state motor(unsigned leg) const;
	const hal_gps_fix &gps() const { return gps_; }
	bool leak() const { return leak_wet_; }
	// The battery voltage as the control stack measures it (rate, noise, latency of [battery]).
	double battery_v() const { return battery_meas_v_; }
	// The true terminal voltage now.  Sensors never changes the physics: the caller passes this
	// to Physics::set_supply_voltage after each update, so the drives feel the sag.
	double battery_voltage() const { return battery_.terminal_v(); }
	const Battery &battery() const { return battery_; }
	// Extra battery load besides the drives and the hotel load (a payload; tests), A.
	void set_extra_load_a(double a) { extra_load_a_ = a; }
	// The hull's barometer as the control stack sees it (latency applied): 0, or -EAGAIN before
	// its first conversion.  Beyond full scale it reads full scale, as the chip does.
	const hal_hull_sample &hull() const { return hull_; }
	int hull_status() const { return hull_status_; }
	// The hull's air now (truth), which Sensors integrates each update.
	const HullAir &hull_air() const { return hull_air_; }

	// Switch a sensor fault on or off (FaultSchedule::apply does; tests may).  leg for
	// DriveDead and EncoderGlitch; value as faults.h lists (HullOverheat and HullPressure act on
	// the hull's air; Leak also lets water into it).  DriveStuck, DriveOverheat,
	// LinkCut and VisionKill do not concern the sensors and are ignored.
	void set_fault(FaultKind kind, bool active, int leg, double value);

	// Write every sensor field of a STEP: imu + imu_status, depth + depth_status, motor[6]
	// (status DISABLED for a drive !drive_enabled[i] unless it is in FAULT), gpio[HAL_GPIO_LEAK]
	// and gpio[HAL_GPIO_KILL] (0: the kill switch is in place; the outputs are the control
	// stack's and left alone), gps, battery_v, hull + hull_status.  Leaves h, time_us and records to the caller.
	void fill(sim_wire_step &step, const bool drive_enabled[DB_LEGS]) const;

	const SensorConfig &config() const { return c_; }

private:
	struct ImuSample {
		hal_imu_sample s;
		int status;
	};
	struct DepthSample {
		hal_depth_sample s;
		int status;
	};
	double gauss(double sigma);
	double uniform();                    // [0, 1)
	void sample_imu(uint64_t t_us, const Physics &p);
	void sample_depth(uint64_t t_us, const Physics &p);
	void sample_motors(uint64_t t_us, const Physics &p);
	void sample_gps(uint64_t t_us, const Physics &p);
	void sample_hull(uint64_t t_us);

	db_robot robot_;
	SensorConfig c_;
	Water water_;
	std::mt19937_64 rng_;
	Battery battery_;
	HullAir hull_air_;
	std::mt19937_64 hull_rng_;

	uint64_t imu_period_us_, depth_period_us_, motor_period_us_, battery_period_us_, gps_period_us_;
	uint64_t imu_latency_us_, depth_latency_us_, motor_latency_us_, battery_latency_us_, gps_latency_us_;
	uint64_t next_imu_us_ = 0, next_depth_us_ = 0, next_motor_us_ = 0, next_battery_us_ = 0, next_gps_us_ = 0;
	uint64_t hull_period_us_, hull_latency_us_, next_hull_us_ = 0;
	uint32_t hull_seq_ = 0;
	bool started_ = false;
	uint64_t last_t_us_ = 0;

	// measured side (before latency)
	double gyro_bias_rad_s_[3];
	hal_imu_sample imu_good_{};          // last fault-free measurement (frozen faults repeat it)
	uint32_t imu_seq_ = 0;
	hal_depth_sample depth_good_{};
	uint32_t depth_seq_ = 0;
	static constexpr uint64_t kNever = UINT64_MAX;
	uint64_t gps_above_since_us_ = kNever;
	uint64_t leak_since_us_ = kNever;
	double extra_load_a_ = 0;

	// faults
	bool imu_frozen_ = false, imu_nan_ = false, imu_garbage_ = false;
	double imu_frozen_value_ = 0, imu_garbage_value_ = 0;
	bool depth_stuck_ = false, depth_oor_ = false;
	double depth_stuck_value_ = 0, depth_oor_pa_ = 0;
	bool leak_on_ = false;
	bool kill_on_ = false; // kill switch pulled (a fault)
	bool drive_dead_[DB_LEGS] = {};
	bool encoder_glitch_[DB_LEGS] = {};
	double encoder_glitch_rad_[DB_LEGS] = {};
	double hull_extra_heat_w_ = 0;  // hull_overheat
	double hull_gas_pa_s_ = 0;      // hull_pressure

	// latency rings
	SampleRing<ImuSample> imu_ring_;
	SampleRing<DepthSample> depth_ring_;
	SampleRing<hal_motor_state> motor_ring_[DB_LEGS];
	SampleRing<double> battery_ring_;
	SampleRing<hal_gps_fix> gps_ring_;
	SampleRing<hal_hull_sample> hull_ring_;

	// what the control stack sees
	hal_imu_sample imu_{};
	int imu_status_ = -EAGAIN;
	hal_depth_sample depth_{};
	int depth_status_ = -EAGAIN;
	hal_motor_state motor_[DB_LEGS] = {};
	hal_gps_fix gps_{};
	bool leak_wet_ = false;
	double battery_meas_v_;
	hal_hull_sample hull_{};
	int hull_status_ = -EAGAIN;
};

} // namespace db::sim
#endif
