/* SPDX-License-Identifier: Apache-2.0 */
/*
 * Devices the linux board does not have: disabled in config/hardware.ini, or not fitted (the
 * power board's ADC).  Every op answers -ENODEV at once, so the control stack sees the device as
 * failed, never as healthy: an absent IMU, depth sensor or drive keeps the robot from arming and
 * raises its failsafe; an absent hull barometer or battery monitor raises their warnings once
 * armed.  The display and the console drop what they are given and count it (the loop ignores
 * their errors: an operator aid must never stop it).  No state but those counters.
 */
#ifndef HAL_LINUX_ABSENT_H
#define HAL_LINUX_ABSENT_H

#include <stdint.h>

#include "hal.h"

#ifdef __cplusplus
extern "C" {
#endif

/* What the absent display and console dropped (their priv); may be shared by both. */
struct absent_counts {
	uint64_t frames_dropped, lines_dropped;
};

extern const struct hal_motor_ops absent_motor_ops;
extern const struct hal_imu_ops absent_imu_ops;
extern const struct hal_depth_ops absent_depth_ops;
extern const struct hal_hull_ops absent_hull_ops;
extern const struct hal_power_ops absent_power_ops;
extern const struct hal_gpio_ops absent_gpio_ops;
extern const struct hal_gps_ops absent_gps_ops;
extern const struct hal_display_ops absent_display_ops;   /* priv: struct absent_counts */
extern const struct hal_console_ops absent_console_ops;   /* priv: struct absent_counts */

#ifdef __cplusplus
}
#endif
#endif
