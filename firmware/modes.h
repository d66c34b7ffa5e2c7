/* SPDX-License-Identifier: Apache-2.0 */
/*
 * The control stack's modes and the transitions between them (docs/control.md draws the graph).
 *
 *   BOOT      sensors not yet valid; drives off.  -> DISARMED by itself once IMU and depth read.
 *   DISARMED  drives off, the robot floats (it is slightly buoyant).  ARM -> IDLE.
 *   IDLE      drives on, legs zeroed and held at the rest pose, no thrust.
 *   SWIM      the swim gait under the autopilot (depth and attitude hold, surge from commands).
 *   HOVER     station keeping: hold depth and attitude, no surge.
 *   SURFACE   swim up to the surface and stay there (the failsafes' usual action).
 *   WALK      the Buehler-clock walk on land or on the seabed.
 *   FAULT     a latched stop (kill switch, too many drives lost): drives off until DISARM and
 *             the cause is gone.
 *
 * Any armed mode may go to DISARMED (a DISARM command) or FAULT (by the failsafes); the armed
 * modes IDLE..WALK may go to one another on request.  A request that the table refuses is
 * answered with the reason (COMMAND_ACK + STATUSTEXT).  Pure functions: no state here.
 */
#ifndef FW_MODES_H
#define FW_MODES_H
#include <stdbool.h>
#ifdef __cplusplus
extern "C" {
#endif

/* Values are the HEARTBEAT custom_mode the robot reports (and accepts in DO_SET_MODE). */
enum control_mode {
	CONTROL_MODE_BOOT = 0,
	CONTROL_MODE_DISARMED = 1,
	CONTROL_MODE_IDLE = 2,
	CONTROL_MODE_SWIM = 3,
	CONTROL_MODE_HOVER = 4,
	CONTROL_MODE_SURFACE = 5,
	CONTROL_MODE_WALK = 6,
	CONTROL_MODE_FAULT = 7,
	CONTROL_MODE_COUNT
};

/* "SWIM" ...; "?" out of range. */
const char *mode_name(enum control_mode m);
/* Parse a mode name (any case); false if none. */
bool mode_parse(const char *text, enum control_mode *out);
/* Drives are powered in this mode. */
bool mode_armed(enum control_mode m);
/*
 * Whether the table allows from -> to.  When not, *why (if given) says why in a few words
 * ("arm first: DISARMED -> IDLE", "latched: DISARM to clear the fault").
 */
bool mode_transition_allowed(enum control_mode from, enum control_mode to, const char **why);

#ifdef __cplusplus
}
#endif
#endif
