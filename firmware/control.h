/* SPDX-License-Identifier: Apache-2.0 */
/*
 * The control stack's core: one call per tick runs every periodic job of the job table
 * (sensors -> link -> safety -> modes -> autopilot -> gait -> legs -> telemetry).  Time is an
 * input (now_us from the HAL clock); nothing here reads a clock, allocates or blocks.
 *
 * Modes (modes.h) are changed only through set_mode() in control.c; failsafes (failsafe.h)
 * are evaluated every tick from what this stack measured itself.
 */
#ifndef FW_CONTROL_H
#define FW_CONTROL_H

#include <stdbool.h>
#include <stdint.h>

#include "control_config.h"
#include "db_mav.h"
#include "db_robot.h"
#include "failsafe.h"
#include "hal.h"
#include "modes.h"
#include "operator.h"
#include "gait.h"
#include "leg.h"
#include "loopstats.h"
#include "pid.h"

#ifdef __cplusplus
extern "C" {
#endif

struct rt_loop;
struct blackbox;

struct control_counters {
	uint64_t ticks;
	uint64_t imu_errors, imu_rejected, depth_errors, depth_rejected, motor_errors;
	uint64_t hull_errors, hull_rejected; /* hull sensor: read errors; NaN or out-of-range samples */
	uint64_t hull_saturated;             /* samples at or past the sensor's ceiling (kept, clamped) */
	uint64_t gpio_errors;                /* leak or kill input reads that failed */
	uint64_t power_errors;     /* battery monitor: read errors (-ENODEV: none fitted) */
	uint64_t link_dropped_tx;
	uint64_t commands_refused;
	/* DIVEBUDDY_OPERATOR_TEXT lines from the vision stack refused (operator_wire_check), by
	 * verdict; [OPERATOR_WIRE_OK] counts the lines shown */
	uint64_t operator_wire[OPERATOR_WIRE_VERDICTS];
};

/* The five efforts the autopilot asks of the gait, each in [-1, 1].  Body FRD / NED
 * conventions: surge + forward, heave + up (against NED z), roll + right side down, pitch + nose
 * up, yaw + turning right (clockwise seen from above). */
struct control_efforts {
	double surge, heave, roll, pitch, yaw;
};

/* The most periods one late tick (or autopilot run) makes up for: 10 ms of a 2 Hz gait is 7
 * degrees of phase, and every slew limit times 10 ms is a step the legs take smoothly. */
#define CONTROL_MAX_TICK_PERIODS 10
/* The furthest the leg controller carries a drive's measured angle forward by its velocity (the
 * sample's age: its SYNC period and the bus).  An older sample is carried 20 ms and no more; the
 * drive's supervision (heartbeat, PDO timeout) decides when it is lost. */
#define LEG_PREDICT_MAX_US 20000

struct control {
	const struct db_robot *robot;
	const struct control_config *cfg;
	struct hal_board *hal;
	struct db_mav mav;
	uint64_t period_us;
	uint64_t now_us;       /* of the tick being run */
	/* The time this tick stands for (s): now - the last tick's now, at most
	 * CONTROL_MAX_TICK_PERIODS periods.  A tick that comes late (the loop missed periods) moves
	 * the gait and the legs on by the time that really passed, not by one period: a loaded CPU
	 * must not slow the flippers down (at two thirds of its frequency the swim gait cannot dive
	 * the robot), nor jitter speed them up (an early tick after a late one stands for less).
	 * Longer stalls lose the rest: the overrun failsafe's business. */
	double tick_dt_s;
	uint64_t last_tick_us;
	uint64_t last_autopilot_us;
	bool ticked;           /* last_tick_us / last_autopilot_us hold a time */

	enum control_mode mode;
	uint64_t mode_since_us;
	/* estimates and sensor health (job_sensors) */
	struct hal_imu_sample imu;
	bool imu_valid;        /* a plausible sample has been read */
	bool imu_ok;           /* ... and it is fresh */
	uint64_t imu_ok_us;
	uint32_t imu_read_seq; /* of the last sample taken */
	uint32_t imu_seq;
	uint64_t imu_seq_us;   /* when imu_seq last changed */
	double roll_rad, pitch_rad, yaw_rad; /* NED, from the IMU quaternion */
	double depth_m, depth_rate_m_s;
	bool depth_valid, depth_ok;
	int gps_state;         /* job_gps: 0 not heard, 1 receiver lost, 2 no fix, 3 fix */
	uint64_t depth_ok_us;
	uint32_t depth_seq;
	uint64_t depth_time_us, depth_seq_us;
	double pressure_pa, water_temp_c;
	double depth_last_pa;
	uint64_t depth_change_us; /* when the pressure reading last changed value */
	/* the hull's air: its last valid sample (NaN before the first) and the sensor's health */
	double hull_pressure_pa, hull_temp_c;
	bool hull_valid, hull_ok;
	bool hull_bad;         /* the latest read failed or its sample was rejected */
	uint64_t hull_ok_us;
	uint32_t hull_seq;     /* of the last sample taken */
	uint64_t hull_seq_us;  /* when it was taken */
	struct hal_motor_state motor[DB_LEGS];
	uint64_t drive_ok_us[DB_LEGS];
	double max_drive_temp_c;
	bool leak, kill;
	unsigned leak_read_fails; /* consecutive failed reads of the leak input */
	double battery_v;      /* pack voltage, low-passed (BATTERY_TAU_S) */
	uint64_t battery_ok_us; /* last valid measurement; 0: none yet */
	uint8_t drives_up;     /* bit per leg: its last read answered without a fault */
	char arm_why[96];      /* why arming was last refused (control_request_mode's *why) */
	/* commands, with the time each was last refreshed */
	double depth_target_m;
	double surge_cmd, yaw_rate_cmd;
	uint64_t motion_us;
	bool attitude_target;  /* SET_ATTITUDE_TARGET gave roll/pitch targets */
	double roll_target_rad, pitch_target_rad, yaw_target_rad;
	uint64_t vision_heartbeat_us, gcs_heartbeat_us;
	bool vision_seen, gcs_seen;
	/* safety */
	struct failsafe fs;
	struct failsafe_result fsr;
	bool drive_warned[DB_LEGS];
	bool temp_warned;
	uint64_t surfaced_since_us;
	/* control */
	struct pid depth_pid, roll_pid, pitch_pid, yaw_pid;
	struct control_efforts eff;
	bool open_loop_depth, open_loop_attitude;
	struct gait gait;
	struct leg_control leg;
	struct leg_target legs[DB_LEGS]; /* the gait's setpoints this tick */
	unsigned leg_flags[DB_LEGS];     /* what leg control clamped (LEG_CLAMP_*) */
	uint8_t legs_stopped;            /* bit per leg the failsafes took out */
	struct control_counters count;
	/* operator feedback: console, OLED, STATUSTEXT */
	struct operator_feed op;
	uint8_t fb[HAL_DISPLAY_FB_BYTES];
	uint64_t wire_refused_told_us; /* when a refused vision line was last reported */
	bool wire_refused_told;
	/* job scheduling: period of each job in ticks; timing of each (ns, from the real clock) */
	uint32_t job_period[16];
	uint32_t job_countdown[16];     /* ticks until each job runs next */
	double autopilot_dt_s;          /* the autopilot's nominal period (cfg->autopilot_hz); it is
	                                   stepped by the time since its last run, up to
	                                   CONTROL_MAX_TICK_PERIODS of these */
	struct loopstats job_stats[16];
	unsigned stats_cursor;          /* the next DIVEBUDDY_LOOP_STATS entry to send */
	struct rt_loop *loop;           /* the real-time loop (main sets it; NULL in tests) */
	struct blackbox *bb;            /* the black box (main sets it; NULL: none) */
};

/*
 * Set up the control stack on an opened board.  key: the signing key or NULL (only with
 * cfg->allow_unsigned).  unix_time_us seeds MAVLink signature timestamps.  Returns 0 or -EINVAL.
 */
int control_init(struct control *c, const struct db_robot *robot, const struct control_config *cfg,
		 struct hal_board *hal, const uint8_t *key, uint64_t unix_time_us);

/* One tick at now_us (the loop calls it once per period, right after waking). */
void control_tick(struct control *c, uint64_t now_us);

/* Power the legs down (on shutdown). */
void control_stop(struct control *c);

/* Handle one received MAVLink message (the link job calls it; exposed for tests). */
void control_handle_message(struct control *c, const mavlink_message_t *msg, uint64_t now_us);

/*
 * Ask for a mode, as a command would: 0 when done, -EPERM refused (why says why; the caller
 * answers the sender).  The failsafes use the same path with force set.
 */
int control_request_mode(struct control *c, enum control_mode to, const char **why);

#ifdef __cplusplus
}
#endif
#endif
