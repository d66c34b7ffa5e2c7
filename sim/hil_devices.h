// SPDX-License-Identifier: Apache-2.0
//
// The simulator playing the robot's devices for the unmodified control stack on its linux board
// (HIL): the six leg drives on a real CAN interface (vcan0 in the HIL suite, or a USB adapter on
// a bench), one CiA 402 drive emulator per leg (sim/cia402_drive.h) on its own SocketCAN socket,
// node ids and gearing as the control stack's CANopen master expects, each an ideal follower of
// its setpoint; the MIP IMU (sim/mip_imu.h) and the operator console on ptys; the MS5837 and
// the SSD1306 behind the I2C host socket (sim/i2c_host.h).  A level robot at rest at a given
// depth, with each sensor's noise (the physics behind them is the next step).
// `divebuddy-sim --emulate-drives IFACE --emulate-devices DIR [--for S]` runs it.
#ifndef SIM_HIL_DEVICES_H
#define SIM_HIL_DEVICES_H

#include <string>


namespace db::sim {

struct HilEmulation {
	std::string can_iface;   // the six drives on this CAN interface ("" none)
	std::string device_dir;  // the serial and I2C devices here ("" none): imu and console (ptys,
	                         // symlinked), i2c.sock (the MS5837 depth sensor and the SSD1306 OLED,
	                         // for hal/linux/i2c_sock.h); the OLED's last frame goes to oled.png
	double seconds = 0;      // 0: until SIGINT/SIGTERM
	std::string drive_faults; // "T KIND [LEG],...": heartbeat_stop | fault | silent LEG, or
	                          // imu_garbage (4 KB of noise on the line) | imu_stall | imu_resume
	double depth_m = 0;      // what the depth sensor reads (fresh water), the robot at rest, level
	bool quiet = false;
};

// Play the hardware until the time is up.  The console's lines are printed as
// "[control] LINE".  Returns the exit status (0 ran, 1 a device could not be set up, 2 usage).
int hil_emulate(const HilEmulation &o);
} // namespace db::sim

#endif
