/* SPDX-License-Identifier: Apache-2.0 */
/*
 * The failsafes: one table of trigger, time bound and action (docs/control.md prints it).  The
 * control stack evaluates them every tick from what it measured itself; it never trusts another
 * process to be alive.  Pure: inputs in, the raised failsafes and the action out.
 *
 * A trigger must hold for its delay (the time bound's first part) before the failsafe is
 * raised; the action then starts on the same tick.  A raised failsafe clears when its trigger
 * has been false for clear_s, except the latched ones (kill switch, leak, drives lost), which
 * clear only when disarmed.  The action taken is the most severe of all raised ones.
 */
#ifndef FW_FAILSAFE_H
#define FW_FAILSAFE_H
#include <stdbool.h>
#include <stdint.h>
#include "db_robot.h"
#ifdef __cplusplus
extern "C" {
#endif

enum failsafe_id {
	FS_VISION_LOST,      /* no vision-stack heartbeat for vision_timeout_s: hover */
	FS_VISION_LOST_LONG, /* ... and still none vision_surface_s later: surface */
	FS_GCS_LOST,         /* a ground station was seen and went silent: warn */
	FS_PILOT_INPUT,      /* no motion command for command_timeout_s: neutral (stop surging) */
	FS_LEAK,             /* water in the hull: surface at once (latched) */
	FS_DRIVE,            /* a drive faulted or went silent: stop that leg, surface on the rest */
	FS_DRIVES_LOST,      /* more than max_failed_drives: stop all, float up (latched) */
	FS_IMU,              /* IMU invalid or stale: open-loop attitude, surface */
	FS_DEPTH_SENSOR,     /* depth invalid, stale or stuck: open-loop surfacing */
	FS_BATTERY_LOW,      /* below battery_low_v: surface */
	FS_BATTERY_CRITICAL, /* below battery_critical_v: surface, disarm at the surface */
	FS_DEPTH_LIMIT,      /* deeper than depth_limit_m: surface */
	FS_TEMPERATURE,      /* a drive's winding above temp_limit_c: surface */
	FS_ATTITUDE,         /* |roll| or |pitch| beyond attitude_limit for attitude_s (crash): surface */
	FS_OVERRUN,          /* sustained missed periods of the loop: open-loop surfacing */
	FS_KILL,             /* magnetic kill switch pulled: stop all motors (latched; no surfacing) */
	/* The hull's own air (hal_hull.h); appended, so the ids the black box recorded stay. */
	FS_HULL_PRESSURE,    /* hull pressure above hull_pressure_max_pa for hull_pressure_s: surface */
	FS_HULL_TEMP,        /* hull air above hull_temp_limit_c for hull_temp_s: surface */
	FS_HULL_SENSOR,      /* no valid fresh hull sample for hull_timeout_s: warn */
	FS_BATTERY_SENSOR,   /* armed without a battery measurement for battery_timeout_s: warn */
	FS_COUNT
};

/* In order of severity: a later action overrides an earlier one. */
enum failsafe_action {
	FSA_NONE,
	FSA_WARN,              /* tell the operator, change nothing */
	FSA_NEUTRAL,           /* zero the motion commands (surge, yaw), keep the mode */
	FSA_HOVER,             /* hold depth and attitude here */
	FSA_SURFACE,           /* swim to the surface under depth control */
	FSA_SURFACE_OPEN_LOOP, /* swim up with a fixed effort, no depth feedback */
	FSA_STOP_ALL,          /* drives off; the robot floats up by its buoyancy */
	FSA_KILL,              /* drives off at once, nothing else: the diver asked for it */
};

struct failsafe_config {
	double vision_timeout_s, vision_surface_s;
	double gcs_timeout_s;
	double command_timeout_s;
	double drive_timeout_s;
	int max_failed_drives;
	double imu_timeout_s;
	double depth_timeout_s, depth_stuck_s;
	double battery_low_v, battery_low_s, battery_critical_v, battery_critical_s;
	double battery_timeout_s;  /* armed this long without a measurement: warn; 0: off */
	double depth_limit_m;
	double temp_warn_c, temp_limit_c;
	double attitude_limit_rad, attitude_s;
	double hull_pressure_max_pa, hull_pressure_s; /* absolute, Pa: [water] surface_pressure_pa + rise */
	double hull_temp_limit_c, hull_temp_s;
	double hull_timeout_s;
	double clear_s;            /* a trigger false this long clears its failsafe */
};

/* What the control stack measured this tick. */
struct failsafe_inputs {
	uint64_t now_us;
	bool armed;
	bool vision_seen, gcs_seen;
	uint64_t vision_heartbeat_us, gcs_heartbeat_us;
	bool motion_active;        /* a non-zero motion command is being obeyed */
	uint64_t motion_cmd_us;    /* when it was last refreshed */
	bool leak, kill;
	uint64_t drive_ok_us[DB_LEGS]; /* last time each drive answered without a fault */
	bool imu_ok;               /* valid, fresh and plausible (the sensors job decides) */
	uint64_t imu_ok_us;        /* last time it was */
	bool depth_ok;
	uint64_t depth_ok_us;
	double battery_v;          /* NaN or <= 0: not measured */
	uint64_t battery_ok_us;    /* last valid measurement; 0: none yet */
	double depth_m;
	double max_drive_temp_c;
	double roll_rad, pitch_rad;
	bool overrun_alarm;        /* the loop's overrun detector */
	bool hull_ok;              /* the hull sensor: valid and fresh (the sensors job decides) */
	uint64_t hull_ok_us;       /* last time it was */
	double hull_pressure_pa, hull_temp_c; /* its last valid sample; NaN before the first */
};

struct failsafe_result {
	uint32_t raised;           /* bit per failsafe_id, raised now */
	uint32_t newly_raised, newly_cleared;
	enum failsafe_action action;
	uint8_t failed_legs;       /* bit per leg to stop */
};

struct failsafe {
	struct failsafe_config cfg;
	uint64_t true_since_us[FS_COUNT];  /* 0: the trigger is false */
	uint64_t false_since_us[FS_COUNT]; /* 0: the trigger is true */
	uint32_t raised;
	uint8_t failed_legs;
	bool temp_warned;
};

struct failsafe_info {
	const char *name;        /* "vision_lost" */
	enum failsafe_action action;
	bool latched;
	const char *trigger;     /* for docs and STATUSTEXT */
	bool routine;            /* acts once and stands down at once (no clear_s), so a fresh
				  * command is obeyed; said at INFO, its clearing not said */
};
extern const struct failsafe_info failsafe_table[FS_COUNT];
const char *failsafe_action_name(enum failsafe_action a);

void failsafe_init(struct failsafe *f, const struct failsafe_config *cfg);
void failsafe_update(struct failsafe *f, const struct failsafe_inputs *in, struct failsafe_result *out);
/* Disarmed: clear the latched failsafes whose trigger is gone. */
void failsafe_disarmed(struct failsafe *f, const struct failsafe_inputs *in);

#ifdef __cplusplus
}
#endif
#endif
