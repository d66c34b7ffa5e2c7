/* SPDX-License-Identifier: Apache-2.0 */
/*
 * HAL hull: the sealed hull's own air, measured by a barometer inside it (pressure and
 * temperature from one chip).  The failsafes read it: a hull whose pressure climbs has water or
 * gas coming in (a leak the probe has not reached, a venting battery); one whose air heats has
 * electronics about to fail.  Like hal_depth, the HAL reports what the chip measured; limits and
 * what they mean are the control stack's business.
 *
 * On the robot: an MS5611-class barometer (or a BMP388/390) on the PC104's i2c bus.  Its range
 * must reach well above the surface pressure the hull is sealed at: the failsafe's limit is
 * 15 kPa above it, and a BMP280 (300..1100 hPa) would saturate below that.  Backends: the
 * MS5611 on I2C (hal/linux/hull_ms5611.c, the linux board), the simulator's hull model and the
 * fake.
 */
#ifndef HAL_HULL_H
#define HAL_HULL_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

struct hal_hull_sample {
	double pressure_pa;    /* absolute, of the air inside the hull */
	double temperature_c;  /* of the air inside the hull (the barometer's die) */
	uint64_t timestamp_us; /* when measured, on the HAL clock */
	uint32_t seq;          /* increments by one per new conversion */
};

struct hal_hull;

struct hal_hull_ops {
	/* Latest conversion.  Never blocks.  -EAGAIN none yet; -EIO sensor error (CRC, bus). */
	int (*read)(struct hal_hull *h, struct hal_hull_sample *s);
};

struct hal_hull {
	const struct hal_hull_ops *ops;
	void *priv;
};

static inline int hal_hull_read(struct hal_hull *h, struct hal_hull_sample *s) { return h->ops->read(h, s); }

#ifdef __cplusplus
}
#endif
#endif
