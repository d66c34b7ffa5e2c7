/* SPDX-License-Identifier: Apache-2.0 */
/*
 * HAL power: the battery pack's measurements (on the robot, the power board's ADC).  The
 * failsafes read it; the control stack never assumes a charge it has not measured.
 */
#ifndef HAL_POWER_H
#define HAL_POWER_H
#include <stdint.h>
#ifdef __cplusplus
extern "C" {
#endif
struct hal_power_sample {
	double battery_v;      /* pack terminal voltage */
	double current_a;      /* drawn from the pack; NaN when the board does not measure it */
	uint64_t timestamp_us; /* when measured, on the HAL clock */
};
struct hal_power;
struct hal_power_ops {
	/* Latest sample.  Never blocks.  -EAGAIN none yet, -EIO the measurement failed. */
	int (*read)(struct hal_power *p, struct hal_power_sample *s);
};
struct hal_power {
	const struct hal_power_ops *ops;
	void *priv;
};
static inline int hal_power_read(struct hal_power *p, struct hal_power_sample *s) { return p->ops->read(p, s); }
#ifdef __cplusplus
}
#endif
#endif
