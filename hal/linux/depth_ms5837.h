/* SPDX-License-Identifier: Apache-2.0 */
/*
 * The depth sensor: a TE MS5837-30BA absolute pressure sensor on I2C (address 0x76).
 * ms5837_open() resets it, reads the factory calibration PROM and checks its CRC-4, then starts a
 * worker thread that converts D1 (pressure) and D2 (temperature) at the configured oversampling
 * and rate, applies the datasheet's first- and second-order compensation, and publishes each
 * sample; the hal_depth read op (the 1 kHz loop) only copies the latest one, so the bus never
 * blocks the loop.  Bus errors are counted; several in a row make read return -EIO until a
 * conversion succeeds again.
 */
#ifndef HAL_LINUX_DEPTH_MS5837_H
#define HAL_LINUX_DEPTH_MS5837_H

#include <stdbool.h>
#include <stdint.h>

#include "hal_clock.h"
#include "hal_depth.h"
#include "i2c_bus.h"

#ifdef __cplusplus
extern "C" {
#endif

#define MS5837_ADDR 0x76
#define MS5837_CMD_RESET 0x1E
#define MS5837_CMD_ADC_READ 0x00
#define MS5837_CMD_PROM 0xA0      /* + 2 * word, words 0..6 */
#define MS5837_CMD_D1 0x40        /* + 2 * osr_index: pressure conversion */
#define MS5837_CMD_D2 0x50        /* + 2 * osr_index: temperature conversion */
/* tunable: consecutive failed conversions before read reports -EIO */
#define MS5837_ERRORS_TO_FAIL 3

/* The datasheet's maximum conversion time at an oversampling ratio (256..8192), us; 0 if invalid. */
unsigned ms5837_conversion_us(int osr);

/* CRC-4 of the PROM (words 0..6; the CRC's own bits in word 0 are left out), as the datasheet. */
uint8_t ms5837_crc4(const uint16_t prom[7]);

/*
 * The 30BA's compensation (datasheet: first order, then the second-order terms below 20 C and
 * -15 C) from the PROM and the raw D1, D2.  Returns false for a D value the chip cannot produce
 * (0: a conversion read too early or a bus glitch; >= 2^24).
 */
bool ms5837_compute(const uint16_t prom[7], uint32_t d1, uint32_t d2, double *pressure_pa, double *temperature_c);

struct ms5837_config {
	const char *bus_path; /* e.g. /dev/i2c-1; ignored when a bus is passed to ms5837_open */
	uint8_t addr;         /* 0: MS5837_ADDR */
	int osr;              /* 256, 512, 1024, 2048, 4096 or 8192; 0: 4096 */
	double rate_hz;       /* conversions (D1 + D2) per second; 0: 50 */
};

struct ms5837_stats {
	uint64_t conversions;   /* published */
	uint64_t bus_errors;    /* a transaction failed */
	uint64_t bad_values;    /* a D value of 0 or out of range */
};

/* Opaque: the worker thread and the published sample live inside (depth_ms5837.c). */
struct ms5837;

/*
 * Open (allocates; start-up only): bus NULL opens cfg->bus_path with i2c-dev; otherwise that bus is used (the caller keeps it
 * alive).  clock stamps the samples.  0, or a negative errno with err (256 bytes): -EINVAL bad
 * config, -EIO the chip did not answer or its PROM failed the CRC, or the i2c-dev open error.
 */
int ms5837_open(struct ms5837 **out, const struct ms5837_config *cfg, struct i2c_bus *bus,
		struct hal_clock *clock, char *err);
/* Stop the worker and free; NULL is fine. */
void ms5837_close(struct ms5837 *s);
void ms5837_get_stats(const struct ms5837 *s, struct ms5837_stats *out);

/* The hal_depth ops over s (depth->priv = s).  read: -EAGAIN before the first conversion, -EIO
 * after MS5837_ERRORS_TO_FAIL failed ones in a row (bus errors, impossible values). */
extern const struct hal_depth_ops ms5837_ops;

#ifdef __cplusplus
}
#endif
#endif
