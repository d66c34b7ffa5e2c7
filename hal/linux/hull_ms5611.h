/* SPDX-License-Identifier: Apache-2.0 */
/*
 * The hull barometer: a TE MS5611-01BA03 (10..1200 mbar) inside the sealed hull, on the same I2C
 * bus as the depth sensor, at 0x77 (CSB low; the MS5837 is fixed at 0x76).  ms5611_open() resets
 * it, reads its PROM (words 0..7: factory data, C1..C6, and the CRC-4 in word 7's low nibble, as
 * TE's application note AN520 computes it) and starts a worker thread that converts D1 and D2 at
 * the configured oversampling and rate and applies the datasheet's first- and second-order
 * compensation.  The hal_hull read op (the loop) takes the latest sample with a trylock: when the
 * worker holds it for the few stores of a new sample, read returns the previous one again (same
 * seq), never waiting.  Failed conversions are counted; MS5611_ERRORS_TO_FAIL in a row make read
 * return -EIO until one succeeds.
 */
#ifndef HAL_LINUX_HULL_MS5611_H
#define HAL_LINUX_HULL_MS5611_H

#include <stdbool.h>
#include <stdint.h>

#include "hal_clock.h"
#include "hal_hull.h"
#include "i2c_bus.h"

#ifdef __cplusplus
extern "C" {
#endif

#define MS5611_ADDR 0x77
#define MS5611_CMD_RESET 0x1E
#define MS5611_CMD_ADC_READ 0x00
#define MS5611_CMD_PROM 0xA0 /* + 2 * word, words 0..7 */
#define MS5611_CMD_D1 0x40   /* + 2 * osr_index (OSR 256 << index, 0..4) */
#define MS5611_CMD_D2 0x50
/* tunable: consecutive failed conversions before read reports -EIO (at 10 Hz: 0.3 s) */
#define MS5611_ERRORS_TO_FAIL 3

/* The datasheet's maximum conversion time at an oversampling ratio (256..4096), us; 0 invalid. */
unsigned ms5611_conversion_us(int osr);
/* AN520's CRC-4 over PROM words 0..7 (word 7's low byte, which holds it, taken as 0). */
uint8_t ms5611_crc4(const uint16_t prom[8]);
/*
 * The datasheet's compensation (first order; second order below 20 C and -15 C) from the PROM
 * and raw D1, D2, flooring its power-of-two divisions.  false for a D value of 0 (read before the
 * conversion ended, or a glitch) or >= 2^24.
 */
bool ms5611_compute(const uint16_t prom[8], uint32_t d1, uint32_t d2, double *pressure_pa, double *temperature_c);

struct ms5611_config {
	const char *bus_path; /* e.g. /dev/i2c-1; ignored when a bus is passed to ms5611_open */
	uint8_t addr;         /* 0: MS5611_ADDR */
	int osr;              /* 256, 512, 1024, 2048 or 4096; 0: 4096 */
	double rate_hz;       /* conversions (D1 + D2) per second; 0: 10 */
};

struct ms5611_stats {
	uint64_t conversions, bus_errors, bad_values;
};

struct ms5611; /* opaque: the worker thread and the latest sample */

/*
 * Open (allocates; start-up only).  bus NULL: open cfg->bus_path with i2c-dev; else use bus (the
 * caller keeps it alive).  0, or -errno with err (256 bytes): -EINVAL bad config, -EIO no answer
 * or a PROM failing its CRC, or the i2c-dev open error.
 */
int ms5611_open(struct ms5611 **out, const struct ms5611_config *cfg, struct i2c_bus *bus,
		struct hal_clock *clock, char *err);
void ms5611_close(struct ms5611 *s); /* NULL is fine */
void ms5611_get_stats(struct ms5611 *s, struct ms5611_stats *out);

/* The hal_hull ops (hull->priv = the ms5611).  read: -EAGAIN before the first conversion, -EIO
 * after MS5611_ERRORS_TO_FAIL failed ones in a row. */
extern const struct hal_hull_ops ms5611_ops;

#ifdef __cplusplus
}
#endif
#endif
