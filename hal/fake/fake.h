/* SPDX-License-Identifier: Apache-2.0 */
/* HAL fake backend internals: the ops tables, private to hal/fake/. */
#ifndef HAL_FAKE_INTERNAL_H
#define HAL_FAKE_INTERNAL_H

#include "hal_backends.h"
#include "hal_fake.h"

extern const struct hal_clock_ops fake_clock_ops;
extern const struct hal_motor_ops fake_motor_ops;
extern const struct hal_imu_ops fake_imu_ops;
extern const struct hal_depth_ops fake_depth_ops;
extern const struct hal_power_ops fake_power_ops;
extern const struct hal_hull_ops fake_hull_ops;
extern const struct hal_gpio_ops fake_gpio_ops;
extern const struct hal_display_ops fake_display_ops;
extern const struct hal_console_ops fake_console_ops;
extern const struct hal_gps_ops fake_gps_ops;
extern const struct hal_link_ops fake_link_ops;

#endif
