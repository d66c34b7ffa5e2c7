// SPDX-License-Identifier: Apache-2.0
//
// A CiA 402 servo drive emulated on a CAN port (hal_can.h): what the CANopen master
// (hal/linux/canopen_master.h) talks to in tests and, on vcan, in the HIL suite.  One object per
// leg.  It implements:
//   - CiA 301: boot-up message, NMT (start / stop / pre-operational / reset node / reset
//     communication), heartbeat producer (0x1017), SDO server (expedited up- and download,
//     segmented upload for the device name 0x1008 or any longer value), 2 RPDOs and 2 TPDOs whose
//     communication (0x1400/0x1401, 0x1800/0x1801) and mapping (0x1600/0x1601, 0x1A00/0x1A01)
//     objects the master writes; synchronous RPDOs are applied at the next SYNC, synchronous TPDOs
//     sampled and sent on each (n-th) SYNC, event RPDOs (254/255) applied on receipt, event TPDOs
//     (254/255; 0 at a SYNC) sent when their data changed; EMCY on a fault and on an RPDO of the
//     wrong length (0x8210, 0x8220); 0x1005/0x1014 read-only at the predefined connection set.
//   - CiA 402: the state machine (controlword 0x6040 / statusword 0x6041) with its faults, quick
//     stop (option code 0x605A), fault reset; modes 0x6060/0x6061 (CSP = 8 only, 0x6502 says so).
// config/divebuddy-drive.eds is its electronic data sheet, for third-party masters; a unit test
// holds the two to each other (test/unit/drive_eds_test.cpp).
// The physical leg comes from outside (Params::physics: the simulator's ODE leg model later); with
// none the drive is ideal: the position follows the setpoint at each SYNC.  setpoint() is what it
// was commanded, in leg units.
//
// Fault injection for HIL tests: stop the heartbeat, go silent, enter Fault with an EMCY, send
// corrupted frames, send out-of-range values.
#ifndef DB_SIM_CIA402_DRIVE_H
#define DB_SIM_CIA402_DRIVE_H

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "hal_can.h"

namespace db::sim {

// The leg as the physics sees it (leg side of the gearbox, SI units).
struct LegPhysical {
	double angle_rad = 0;
	double velocity_rad_s = 0;
	double current_a = 0;
	double temperature_c = 25;
};

// What the master asked for, in leg units.
struct DriveSetpoint {
	bool enabled = false;         // Operation Enabled: the power stage tracks the setpoint
	double angle_rad = 0;
	double velocity_ff_rad_s = 0;
	double torque_limit_n_m = 0;
	int32_t target_counts = 0;    // as on the wire
};

class Cia402Drive {
public:
	struct Params {
		uint8_t node_id = 11;
		std::string device_name = "divebuddy CiA402 emulator";
		uint32_t device_type = 0x00020192; // CiA 402, servo drive
		double gear_ratio = 100;           // config/aqua.ini [motor] gear_ratio
		uint32_t encoder_counts_per_rev = 4096;
		int direction = 1;
		int32_t zero_offset_counts = 0;
		uint32_t rated_torque_mnm = 100;    // motor side: 10 N*m at the leg through 100:1
		uint32_t rated_current_ma = 10000;
		double max_temperature_c = 125;     // aqua.ini max_winding_c: trips with EMCY 0x4310
		// The physics: given the setpoint and the time, the leg now.  Empty: ideal follower.
		std::function<LegPhysical(const DriveSetpoint &, uint64_t now_us)> physics;
	};

	struct Counters {
		uint32_t rx_frames = 0, tx_frames = 0, tx_errors = 0;
		uint32_t rx_bad_length = 0, rx_ignored = 0, sdo_requests = 0, sdo_aborts_sent = 0;
		uint32_t syncs = 0, rpdos_applied = 0, tpdos_sent = 0, emcys_sent = 0, nmt_commands = 0;
		uint32_t state_changes = 0;
	};

	enum class State {
		NotReady,
		SwitchOnDisabled,
		ReadyToSwitchOn,
		SwitchedOn,
		OperationEnabled,
		QuickStopActive,
		FaultReactionActive,
		Fault
	};

	Cia402Drive(db_can_port *port, Params params);
	~Cia402Drive();
	Cia402Drive(const Cia402Drive &) = delete;
	Cia402Drive &operator=(const Cia402Drive &) = delete;

	// Power on: boot-up message, then pre-operational.
	void power_on(uint64_t now_us);
	// Read what came, run the timers, answer.  Bounded work per call.
	void process(uint64_t now_us);

	DriveSetpoint setpoint() const;
	State state() const;
	uint8_t nmt_state() const; // 0x04 stopped, 0x05 operational, 0x7F pre-operational
	uint16_t statusword() const;
	int8_t mode_display() const;
	const Counters &counters() const;
	// Read an object as the SDO server would (for tests); false when it does not exist.
	bool read_object(uint16_t index, uint8_t sub, uint32_t &value) const;

	// ---- fault injection -------------------------------------------------------------------
	void set_heartbeat_stopped(bool stopped);  // NMT still works, no heartbeats go out
	void set_silent(bool silent);              // sends nothing at all (a dead transceiver)
	void inject_fault(uint16_t emcy_code);     // Fault Reaction Active -> Fault, EMCY sent
	// The next n frames go out with a wrong dlc or a flipped bit; length_only: a wrong dlc only
	// (a sender's bug; on a real bus CAN's CRC stops a flipped bit, and a flipped statusword bit
	// would read as a real fault).
	void corrupt_next_frames(unsigned n, bool length_only = false);
	void out_of_range_next_tpdos(unsigned n);  // the next n TPDOs carry impossible values
	// n random frames now; unused_ids_only: only identifiers CANopen's predefined connection set
	// leaves free (0x101-0x17F, 0x680-0x6FF, 0x780-0x7FF: a foreign device on the bus), none
	// that a node would take for NMT, SYNC, EMCY, a PDO, an SDO or a heartbeat.
	void send_garbage(unsigned n, uint32_t seed, bool unused_ids_only = false);

private:
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

const char *to_string(Cia402Drive::State s);

} // namespace db::sim

#endif
