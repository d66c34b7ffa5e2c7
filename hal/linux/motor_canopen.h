/* SPDX-License-Identifier: Apache-2.0 */
/*
 * The hal_motor ops on the CANopen master: leg i is the master's node i (so the master's
 * configuration lists the node ids in the leg order FL, ML, HL, FR, MR, HR).
 *
 * - enable: asks for Operation Enabled (and a fault reset if one is latched); the drive gets there
 *   over the next few SYNC cycles, status says ENABLED once the statusword does.  -EIO when the
 *   node is not up (not configured, heartbeat or PDOs lost, bus-off).
 * - disable: Shutdown (Ready to Switch On: power stage off).
 * - command: setpoint for the next SYNC; -EPERM unless enabled (asked for, no fault latched).
 * - read: HAL_MOTOR_FAULT on a drive fault, lost heartbeat/PDOs or bus-off, latched until enable.
 * Not registered in hal/board.c yet: the board opener composes it with can_socketcan.
 */
#ifndef HAL_LINUX_MOTOR_CANOPEN_H
#define HAL_LINUX_MOTOR_CANOPEN_H

#include "canopen_master.h"
#include "hal_motor.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Fill out with ops over master (which the caller owns, processes each tick and outlives out). */
void motor_canopen_open(struct hal_motor *out, struct canopen_master *master);
extern const struct hal_motor_ops canopen_motor_ops;

#ifdef __cplusplus
}
#endif
#endif
