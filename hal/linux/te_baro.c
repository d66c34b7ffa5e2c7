/* SPDX-License-Identifier: Apache-2.0 */
#include "te_baro.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

void te_baro_sleep_us(unsigned us)
{
	struct timespec ts = {.tv_sec = us / 1000000u, .tv_nsec = (long)(us % 1000000u) * 1000};
	while (clock_nanosleep(CLOCK_MONOTONIC, 0, &ts, &ts) == EINTR)
		;
}

int te_baro_reset_read_prom(struct i2c_bus *bus, uint8_t addr, uint16_t *prom, int words, const char *chip,
			    char *err)
{
	int rc = i2c_bus_command(bus, addr, TE_BARO_CMD_RESET);
	if (rc) {
		snprintf(err, 256, "%s: no answer at address 0x%02x: %s (wiring, address?)", chip, addr, strerror(-rc));
		return -EIO;
	}
	te_baro_sleep_us(TE_BARO_RESET_WAIT_US);
	for (int i = 0; i < words; i++) {
		uint8_t b[2];
		if ((rc = i2c_bus_read_block(bus, addr, (uint8_t)(TE_BARO_CMD_PROM + 2 * i), b, 2))) {
			snprintf(err, 256, "%s: PROM word %d read failed: %s", chip, i, strerror(-rc));
			return -EIO;
		}
		prom[i] = (uint16_t)(b[0] << 8 | b[1]);
	}
	return 0;
}

int te_baro_convert(struct i2c_bus *bus, uint8_t addr, uint8_t cmd, unsigned conv_us, uint32_t *out)
{
	int rc = i2c_bus_command(bus, addr, cmd);
	if (rc)
		return rc;
	te_baro_sleep_us(conv_us);
	uint8_t v[3];
	if ((rc = i2c_bus_read_block(bus, addr, TE_BARO_CMD_ADC_READ, v, sizeof v)))
		return rc;
	*out = (uint32_t)v[0] << 16 | (uint32_t)v[1] << 8 | v[2];
	return 0;
}
