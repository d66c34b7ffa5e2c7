/* SPDX-License-Identifier: Apache-2.0 */
#include "gait_config.h"

#include <errno.h>
#include <stddef.h>
#include <stdio.h>

#include "db_config.h"

#define OFF(f) offsetof(struct gait_settings, f)
#define D(sec, key, field, lo, hi, def, help) {sec, key, DB_CONFIG_DOUBLE, OFF(field), 0, lo, hi, def, help}
#define DS(sec, key, field, lo, hi, def, help) \
	{sec, key, DB_CONFIG_DOUBLES, OFF(field), DB_LEGS, lo, hi, def, help}
#define LEGS6 "one per leg, FL ML HL FR MR HR"

static const struct db_config_key keys[] = {
	DS("rest", "angle_rad", gait.rest_angle_rad, -7, 7, NULL, "rest pose, rad, " LEGS6),
	D("zero", "speed_rad_s", gait.zero_speed_rad_s, 0.01, 5, NULL, "zeroing speed, rad/s"),
	D("zero", "accel_rad_s2", gait.zero_accel_rad_s2, 0.1, 100, NULL, "rad/s^2"),
	D("zero", "tolerance_rad", gait.zero_tolerance_rad, 1e-4, 0.2, "0.005", "rad"),

	D("water", "pitch_gain", gait.pitch_gain, 0, 2, NULL, "thrust fraction per unit pitch"),
	D("water", "roll_gain", gait.roll_gain, 0, 2, NULL, "thrust fraction per unit roll"),
	D("water", "yaw_gain", gait.yaw_gain, 0, 2, NULL, "thrust fraction per unit yaw"),
	D("water", "frequency_rate_hz_s", gait.frequency_rate_hz_s, 0.01, 100, NULL, "Hz/s"),
	D("water", "amplitude_rate_rad_s", gait.amplitude_rate_rad_s, 0.01, 100, NULL, "rad/s"),
	D("water", "amplitude_accel_rad_s2", gait.amplitude_accel_rad_s2, 0.1, 10000, NULL, "rad/s^2"),
	D("water", "offset_rate_rad_s", gait.offset_rate_rad_s, 0.01, 100, NULL, "rad/s"),
	D("water", "offset_accel_rad_s2", gait.offset_accel_rad_s2, 0.1, 10000, NULL, "rad/s^2"),
	D("water", "phase_rate_rad_s", gait.phase_rate_rad_s, 0.01, 100, NULL, "rad/s"),
	D("water", "phase_gain_1_s", gait.phase_gain_1_s, 0.01, 1000, NULL, "1/s"),

	D("swim", "frequency_hz", gait.swim.frequency_hz, 0.1, 5, NULL, "Hz"),
	D("swim", "amplitude_max_rad", gait.swim.amplitude_max_rad, 0, 1.5, NULL, "rad"),
	D("swim", "bias", gait.swim.bias, 0, 1, NULL, "thrust fraction"),
	DS("swim", "phase_rad", gait.swim.phase_rad, -7, 7, NULL, "rad, " LEGS6),
	D("hover", "frequency_hz", gait.hover.frequency_hz, 0.1, 5, NULL, "Hz"),
	D("hover", "amplitude_max_rad", gait.hover.amplitude_max_rad, 0, 1.5, NULL, "rad"),
	D("hover", "bias", gait.hover.bias, 0, 1, NULL, "thrust fraction"),
	D("hover", "surge_scale", gait.hover.surge_scale, 0, 1, NULL, "fraction"),
	DS("hover", "phase_rad", gait.hover.phase_rad, -7, 7, NULL, "rad, " LEGS6),
	D("surface", "frequency_hz", gait.surface.frequency_hz, 0.1, 5, NULL, "Hz"),
	D("surface", "amplitude_max_rad", gait.surface.amplitude_max_rad, 0, 1.5, NULL, "rad"),
	D("surface", "keel", gait.surface.keel, 0.05, 5, NULL, "downward thrust tilt, fraction"),
	D("surface", "margin_rad", gait.surface.margin_rad, 0, 0.7, NULL, "rad below the horizontal"),
	DS("surface", "phase_rad", gait.surface.phase_rad, -7, 7, NULL, "rad, " LEGS6),

	D("walk", "period_s", gait.walk_period_s, 0.2, 10, NULL, "s per cycle at full surge"),
	D("walk", "duty", gait.walk_duty, 0.05, 0.95, NULL, "stance fraction"),
	D("walk", "sweep_rad", gait.walk_sweep_rad, 0.05, 3, NULL, "rad"),
	D("walk", "sweep_max_rad", gait.walk_sweep_max_rad, 0.05, 3, NULL, "rad"),
	D("walk", "offset_rad", gait.walk_offset_rad, -1.5, 1.5, "0", "stance centre from straight down, rad"),
	D("walk", "smoothing", gait.walk_smoothing, 0, 0.5, NULL, "cycles"),
	D("walk", "turn_gain", gait.walk_turn_gain, 0, 1, NULL, "fraction of the sweep per unit yaw"),
	DS("walk", "phase", gait.walk_phase, 0, 0.999999, NULL, "cycles, " LEGS6),
	D("walk", "spin_gain", gait.walk_spin_gain, 0, 2, "0.6", "turning in place: clock rate per unit yaw, of 1 / period_s"),
	D("walk", "spin_below_surge", gait.walk_spin_below_surge, 0, 0.9, "0.15", "turn in place while |surge| is below this"),
	D("walk", "clock_accel_hz_s", gait.walk_clock_accel_hz_s, 0.01, 100, NULL, "Hz/s"),
	D("walk", "sweep_rate_rad_s", gait.walk_sweep_rate_rad_s, 0.01, 100, NULL, "rad/s"),
	D("walk", "sweep_accel_rad_s2", gait.walk_sweep_accel_rad_s2, 0.1, 10000, NULL, "rad/s^2"),

	D("transition", "brake_accel_rad_s2", gait.brake_accel_rad_s2, 1, 10000, NULL, "rad/s^2"),
	D("transition", "capture_rate_rad_s", gait.capture_rate_rad_s, 0.01, 100, NULL, "rad/s"),
	D("transition", "capture_accel_rad_s2", gait.capture_accel_rad_s2, 0.1, 10000, NULL, "rad/s^2"),
	D("transition", "hold_accel_rad_s2", gait.hold_accel_rad_s2, 0.1, 10000, NULL, "rad/s^2"),

	D("leg", "kp", leg.kp, 0, 10, NULL, "rad per rad"),
	D("leg", "kd_s", leg.kd_s, 0, 1, NULL, "rad per rad/s"),
	D("leg", "correction_max_rad", leg.correction_max_rad, 0, 1, NULL, "rad"),
	D("leg", "velocity_ff_gain", leg.velocity_ff_gain, 0, 1, "1", "fraction"),
	D("leg", "velocity_limit_rad_s", leg.velocity_limit_rad_s, 0.1, 100, NULL, "rad/s"),
	D("leg", "torque_limit_n_m", leg.torque_limit_n_m, 0.01, 100, NULL, "N*m"),
	{"leg", "continuous", DB_CONFIG_BOOL, OFF(leg.continuous), 0, 0, 0, NULL,
	 "legs turn full circles: no angle range"},
	DS("leg", "angle_min_rad", leg.angle_min_rad, -100, 100, NULL, "rad, " LEGS6),
	DS("leg", "angle_max_rad", leg.angle_max_rad, -100, 100, NULL, "rad, " LEGS6),
};

int gait_config_load(const char *path, struct gait_settings *out, char *err)
{
	int rc = db_config_load(path, keys, sizeof keys / sizeof keys[0], out, err);
	if (rc)
		return rc;
	const char *why = gait_config_check(&out->gait);
	if (!why)
		why = leg_config_check(&out->leg);
	if (why) {
		snprintf(err, GAIT_CONFIG_ERR_LEN, "%s: %s", path, why);
		return -EINVAL;
	}
	return 0;
}
