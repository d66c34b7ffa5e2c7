// SPDX-License-Identifier: Apache-2.0
//
// The simulator playing the six leg drives on a real CAN interface (vcan0 in the HIL suite, or a
// USB adapter on a bench): one CiA 402 drive emulator per leg (sim/cia402_drive.h) on a SocketCAN
// port, node ids and gearing as the control stack's CANopen master expects them, each an ideal
// follower of its setpoint.  `divebuddy-sim --emulate-drives IFACE [--for S]` runs it.
#ifndef SIM_HIL_DRIVES_H
#define SIM_HIL_DRIVES_H

#include <string>

namespace db::sim {

// Run until seconds have passed (0: until SIGINT/SIGTERM); faults from a list of "T KIND LEG"
// items (KIND: heartbeat_stop, fault, silent) may be scripted for HIL tests.  Returns the exit
// status (0 ran, 1 the interface could not be opened).
int hil_emulate_drives(const std::string &iface, double seconds, const std::string &faults, bool quiet);

} // namespace db::sim

#endif
