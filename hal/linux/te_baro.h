/* SPDX-License-Identifier: Apache-2.0 */
/*
 * What TE's MS58xx barometers share on I2C (the MS5837-30BA depth sensor, depth_ms5837.c, and
 * the MS5611 hull barometer, hull_ms5611.c): reset 0x1E, PROM words at 0xA0 + 2i read MSB
 * first, a D1/D2 conversion command followed by its conversion time and a 24-bit ADC read at
 * 0x00.  Their PROM layouts, CRC-4 placement and compensation differ and stay in each driver.
 * Blocking (the conversion time): worker threads only.
 */
#ifndef HAL_LINUX_TE_BARO_H
#define HAL_LINUX_TE_BARO_H

#include <stdint.h>

#include "i2c_bus.h"

#ifdef __cplusplus
extern "C" {
#endif

#define TE_BARO_CMD_RESET 0x1E
#define TE_BARO_CMD_ADC_READ 0x00
#define TE_BARO_CMD_PROM 0xA0
#define TE_BARO_RESET_WAIT_US 10000 /* datasheets: the PROM reloads within 2.8 ms of a reset */

void te_baro_sleep_us(unsigned us);

/* Reset, wait, read words PROM words.  0, or -EIO with err (256 bytes) naming chip, the address
 * and what failed ("no answer ...", "PROM word N ..."). */
int te_baro_reset_read_prom(struct i2c_bus *bus, uint8_t addr, uint16_t *prom, int words, const char *chip,
			    char *err);

/* One conversion: cmd, conv_us, the 24-bit result.  0 or the bus's -errno. */
int te_baro_convert(struct i2c_bus *bus, uint8_t addr, uint8_t cmd, unsigned conv_us, uint32_t *out);

#ifdef __cplusplus
}
#endif
#endif
