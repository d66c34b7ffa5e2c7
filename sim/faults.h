// SPDX-License-Identifier: Apache-2.0
//
// Scripted faults: a scenario lists lines "<t_s> <kind> [leg=FL|ML|HL|FR|MR|HR] [for=<s>]
// [value=<v>]" and the schedule switches each fault on at t_s and off after for= seconds (never,
// without for=).  Drive faults go to the physics (Physics::set_drive_fault); sensor faults to the
// sensors (Sensors::set_fault); link_cut and vision_kill are questions the simulator's main loop
// asks (link_cut(), vision_kill_due()).
//
// What each kind does, and its value (the default in brackets):
//   drive_dead          leg  the drive's power stage is gone and it answers nothing: the leg is
//                            limp; its state freezes at the last answer, status HAL_MOTOR_FAULT
//   drive_stuck         leg  the gearbox jams: the leg holds its angle whatever the torque
//   drive_overheat      leg  value W of extra heat into the winding until the drive trips [30]
//   encoder_glitch      leg  value != 0: the angle reads value rad off; value 0: every sample a
//                            random count in [0, counts_per_rev) [0]
//   imu_frozen               value 0: same sample over and over, seq and timestamp advancing
//                            (a hung filter); value 1: no new samples at all (seq stops) [0]
//   imu_nan                  every field NaN, seq advancing, status 0
//   imu_garbage              value 0: every field random and implausible (|gyro| 50..100 rad/s,
//                            |accel| 200..400 m/s^2, a quaternion of norm >= 2), seq advancing,
//                            status 0 (the packets pass their checksum); value 1: corrupt packets
//                            the driver rejects: status -EIO, the last good sample stays [0]
//   pressure_stuck           value 0: the last good conversion repeated, seq and timestamp
//                            advancing; value 1: the chip stops answering on I2C: status -EIO,
//                            the last good sample stays [0]
//   pressure_out_of_range    reads value Pa (outside the 0 .. full scale a sensor can give) [4e6]
//   leak                     the leak line reads 1 from t + [leak] delay_ms while on
//   battery_sag              value ohm more internal resistance (a failing cell) [0.25]
//   link_cut                 the vision <-> control link passes nothing while on
//   vision_kill              the vision process is killed at t (instantaneous: no for=)
//   kill_switch              the magnetic kill switch is pulled: its line reads 1 while on
//   capsize                  value N*m about the body's x axis rolls the robot over while on [20]
//   control_stall            the control computer stalls: each exchange with it is value ms
//                            late (the physics runs on with its last commands) [5]
//   hull_overheat            value W of extra heat into the hull's air while on (a failing
//                            converter, a hot cell) [200]
//   hull_pressure            gas released inside the hull while on (a venting cell): its
//                            pressure rises value Pa/s (at the seal temperature); the gas stays
//                            after the fault ends, as in a sealed hull [500]
#ifndef DB_SIM_FAULTS_H
#define DB_SIM_FAULTS_H

#include <cstdint>
#include <string>
#include <vector>

#include "physics.h"

namespace db::sim {

class Sensors;

enum class FaultKind {
	DriveDead,
	DriveStuck,
	DriveOverheat,
	EncoderGlitch,
	ImuFrozen,
	ImuNan,
	ImuGarbage,
	PressureStuck,
	PressureOutOfRange,
	Leak,
	BatterySag,
	LinkCut,
	VisionKill,
	KillSwitch,
	Capsize,
	ControlStall,
	HullOverheat,
	HullPressure,
};
constexpr unsigned kFaultKinds = 18;

struct Fault {
	double t_s = 0;
	double duration_s = 0; // 0 = until the end
	FaultKind kind = FaultKind::Leak;
	int leg = -1;          // 0..5 (FL ML HL FR MR HR) for drive and encoder faults, else -1
	double value = 0;      // the kind's meaning and default above
};

// "drive_dead", ...; "?" out of range.
const char *fault_kind_name(FaultKind k);
// The value a kind gets when its line gives none.
double fault_default_value(FaultKind k);
// Whether the kind needs leg= (and refuses it otherwise).
bool fault_kind_takes_leg(FaultKind k);
// Parse one scenario line; false with why (one sentence, naming the offending word and what is
// valid) on any error: unknown kind, missing or unexpected leg, unknown leg, bad or negative
// number, unknown or repeated option, for= on vision_kill.  out is untouched on error.
bool fault_parse(const std::string &text, Fault &out, std::string &why);
// The line fault_parse reads back into f: "12.5 imu_frozen for=5 value=0".
std::string fault_describe(const Fault &f);

class FaultSchedule {
public:
	FaultSchedule() = default;
	explicit FaultSchedule(std::vector<Fault> faults);
	// Each tick, before the sensors sample (after Physics::step and before Sensors::update):
	// switches faults whose time has come on or off.  When faults of the same target overlap,
	// the target stays faulted while any is on; a drive given several kinds at once takes the
	// worst (dead over stuck over overheat), sensors likewise (NaN over garbage over frozen).
	void apply(uint64_t t_us, Physics &p, Sensors &s);
	// Whether the vision <-> control link is cut at t (a pure function of the schedule).
	bool link_cut(uint64_t t_us) const;
	// While a control_stall is on: the exchange period with the control stack, ms (0: none).
	unsigned control_stall_ms(uint64_t t_us) const;
	// True once per vision_kill line, on the first call at or after its time.
	bool vision_kill_due(uint64_t t_us);
	// Transitions since the last call, in order, e.g. "12.500 s fault imu_frozen on",
	// "30.000 s fault drive_dead leg=ML on", "17.500 s fault imu_frozen off",
	// "5.000 s fault drive_overheat leg=FR value=45 on" (value only when not the default),
	// "60.000 s fault vision_kill" (when vision_kill_due reported it).
	std::vector<std::string> take_events();
	const std::vector<Fault> &faults() const { return faults_; }

private:
	bool active(const Fault &f, uint64_t t_us) const;
	std::vector<Fault> faults_;
	std::vector<bool> on_;         // per fault, as last applied
	std::vector<bool> kill_done_;  // per fault, vision_kill reported
	std::vector<std::string> events_;
	// As last applied, per kind and target (index DB_LEGS: no leg).
	bool target_on_[kFaultKinds][DB_LEGS + 1] = {};
	double target_value_[kFaultKinds][DB_LEGS + 1] = {};
	DriveFault drive_[DB_LEGS] = {DriveFault::None, DriveFault::None, DriveFault::None,
				      DriveFault::None, DriveFault::None, DriveFault::None};
	double drive_value_[DB_LEGS] = {0, 0, 0, 0, 0, 0};
};

} // namespace db::sim
#endif
