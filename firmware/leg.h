/* SPDX-License-Identifier: Apache-2.0 */
/*
 * Leg control: a gait's target (angle, velocity) and the drive's measured state -> the drive's
 * cyclic synchronous position setpoint with velocity feed-forward and a torque limit
 * (hal_motor_cmd).  The drive closes its own stiff PD loop (db_robot motor_kp/kd); this layer
 *
 *   1. clamps the target into the leg's angle range (unless the legs turn continuously) and zeroes
 *      the velocity there;
 *   2. velocity feed-forward = velocity_ff_gain * target velocity, clamped to +-velocity_limit;
 *   3. adds an outer PD correction on the measured state,
 *          setpoint = target + clamp(kp (target - angle) + kd (target velocity - velocity),
 *                                    +-correction_max_rad),
 *      which removes the drive's steady lag under load (kp = kd = 0: plain CSP pass-through);
 *   4. keeps the torque the drive would ask for,
 *          motor_kp (setpoint - angle) + motor_kd (feed-forward - velocity),
 *      within torque_limit: first the feed-forward is pulled toward the measured velocity until
 *      the damping part fits, then the setpoint toward the measured angle (so a blocked leg is not
 *      wound up against its limit, and the drive's own clamp is the backstop, not the rule);
 *   5. limits the setpoint's change to velocity_limit * dt per step (this wins over 4 when the two
 *      disagree, e.g. a leg knocked far off its setpoint: the setpoint walks toward it);
 *   6. clamps the setpoint into the angle range again.
 * Each clamp that acted sets a LEG_CLAMP_* flag in the return value (telemetry, tests).
 *
 * Limits are per leg from the configuration, never above the robot's (velocity_limit <=
 * motor_max_speed_rad_s, torque_limit <= motor_max_torque_n_m: larger values are cut to them).
 * Angles are multi-turn (db_robot.h convention).  A drive that is not enabled gets its measured
 * angle back as the setpoint, so enabling it is bumpless.  No allocation, no I/O.
 */
#ifndef FW_LEG_H
#define FW_LEG_H

#include <stdbool.h>

#include "db_robot.h"
#include "gait.h"
#include "hal_motor.h"

#ifdef __cplusplus
extern "C" {
#endif

struct leg_config {
	double kp;                   /* rad of setpoint correction per rad of tracking error */
	double kd_s;                 /* rad of correction per rad/s of velocity error */
	double correction_max_rad;   /* bound of the PD correction */
	double velocity_ff_gain;     /* 0..1 */
	double velocity_limit_rad_s; /* feed-forward and setpoint rate */
	double torque_limit_n_m;     /* to the drive, and the setpoint's expected torque */
	bool continuous;             /* legs turn full circles: no angle range */
	double angle_min_rad[DB_LEGS], angle_max_rad[DB_LEGS]; /* used when !continuous */
};

enum leg_flag {
	LEG_CLAMP_ANGLE = 1u << 0,      /* target or setpoint outside the angle range */
	LEG_CLAMP_VELOCITY = 1u << 1,   /* feed-forward beyond velocity_limit */
	LEG_CLAMP_RATE = 1u << 2,       /* setpoint moved more than velocity_limit * dt */
	LEG_CLAMP_TORQUE = 1u << 3,     /* the setpoint would have asked for more than torque_limit */
	LEG_CLAMP_CORRECTION = 1u << 4, /* the PD correction hit correction_max_rad */
	LEG_INVALID = 1u << 5,          /* leg out of range or a non-finite input: setpoint held */
	LEG_NOT_ENABLED = 1u << 6,      /* the drive is not enabled: setpoint = measured angle */
};

struct leg_control {
	struct leg_config cfg;           /* with the limits already cut to the robot's */
	double drive_kp_n_m_rad, drive_kd_n_m_s_rad;
	double setpoint_rad[DB_LEGS];    /* last angle sent */
	bool primed[DB_LEGS];            /* setpoint_rad holds something */
	unsigned flags[DB_LEGS];         /* of the last step */
};

/* NULL when usable, else which field is wrong (a static string). */
const char *leg_config_check(const struct leg_config *cfg);

/*
 * @retval 0
 * @retval -EINVAL cfg fails leg_config_check, or robot's motor limits or gains are not positive
 */
int leg_control_init(struct leg_control *l, const struct leg_config *cfg, const struct db_robot *robot);

/*
 * One leg, one step of dt_s: write the drive setpoint to out and return the LEG_* flags.  The
 * first step after init starts the rate limit from the measured angle.
 */
unsigned leg_control_step(struct leg_control *l, unsigned leg, const struct leg_target *t,
			  const struct hal_motor_state *meas, double dt_s, struct hal_motor_cmd *out);

#ifdef __cplusplus
}
#endif
#endif
