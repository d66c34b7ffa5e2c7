// SPDX-License-Identifier: Apache-2.0
//
// The simulator playing the robot's devices for the unmodified control stack on its linux board
// (HIL): the six leg drives on a real CAN interface (vcan0 in the HIL suite, or a USB adapter on
// a bench), one CiA 402 drive emulator per leg (sim/cia402_drive.h) on its own SocketCAN socket,
// node ids and gearing as the control stack's CANopen master expects, each an ideal follower of
// its setpoint; the MIP IMU (sim/mip_imu.h), the NMEA GPS (sim/nmea_gps.h, for gpsd) and the
// operator console on ptys; the MS5837 and
// the SSD1306 behind the I2C host socket (sim/i2c_host.h).
//
// Two kinds of robot behind them:
//   - with a scenario (`--scenario FILE`): the simulator's own ODE physics and sensor models
//     (sim/physics.h, sim/sensors.h), stepped at 1 kHz against the wall clock.  Each drive's
//     position, speed, current and temperature are the physical leg's, its setpoint drives that
//     leg; the IMU streams the simulated IMU's samples, the MS5837 converts the simulated
//     pressure.  The ground truth goes to RUN_DIR/truth.csv in the lockstep run's columns
//     (truth_log.h), so a HIL dive and the sim-backend dive of one scenario compare directly.
//   - without: a level robot at rest at a given depth, each sensor with its noise, the drives
//     ideal followers of their setpoints (the CANopen and device tests need no more).
// `divebuddy-sim [--scenario FILE] --emulate-drives IFACE --emulate-devices DIR [--for S]` runs it.
#ifndef SIM_HIL_DEVICES_H
#define SIM_HIL_DEVICES_H

#include <string>

#include "db_robot.h"
#include "scenario.h"
#include "sensor_config.h"

namespace db::sim {

struct HilEmulation {
	std::string can_iface;   // the six drives on this CAN interface ("" none)
	std::string device_dir;  // the serial and I2C devices here ("" none): imu, console and gps
	                         // (ptys, symlinked), i2c.sock (the MS5837 depth sensor and the SSD1306 OLED,
	                         // for hal/linux/i2c_sock.h); the OLED's last frame goes to oled.png
	double seconds = 0;      // 0: until SIGINT/SIGTERM
	std::string drive_faults; // "T KIND [LEG],...", T in [0, 86400] s: heartbeat_stop | fault |
	                          // silent LEG, corrupt LEG (its next 6 frames with a wrong length),
	                          // out_of_range LEG (its next 6 TPDOs with impossible speed, current,
	                          // temperature), garbage LEG (64 random frames on identifiers no
	                          // node uses, from its socket), or
	                          // imu_garbage (4 KB of noise on the line) | imu_stall | imu_resume
	                          // | gps_lost (the receiver falls silent) | gps_resume
	double depth_m = 0;      // without a scenario: what the depth sensor reads (fresh water)
	// The physics (all three, or none): the scenario's world, start and seed, the robot, the
	// simulated sensors' configuration.  The scenario's [faults] are refused: HIL scripts its
	// faults on the buses (drive_faults); its vision mission and camera are not played here.
	const Scenario *scenario = nullptr;
	const db_robot *robot = nullptr;
	const SensorConfig *sensor_config = nullptr;
	std::string run_dir;     // truth.csv goes here (with a scenario)
	bool quiet = false;
};

// Play the hardware until the time is up.  The console's lines are printed as
// "[control] T LINE" (T: the emulation's time, s).  Returns the exit status (0 ran, 1 a device
// could not be set up or the truth log not written, 2 usage).
int hil_emulate(const HilEmulation &o);
} // namespace db::sim

#endif
