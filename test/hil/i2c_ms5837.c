/* SPDX-License-Identifier: Apache-2.0 */
/*
 * The MS5837 driver over the kernel's real I2C path (i2c-dev on i2c-stub): the chip's registers
 * are written first through the same /dev/i2c-N (PROM: the datasheet's calibration with its CRC-4;
 * the ADC result register: one value D, which i2c-stub, a static register file, returns for D1 and
 * D2 alike), then the unmodified driver opens it, checks the CRC, converts, and must read exactly
 * what the compensation gives for (D, D); a PROM byte changed afterwards must fail the CRC.
 * Usage: i2c_ms5837 /dev/i2c-N.  Exit 0 when both hold.
 */
#include <errno.h>
#include <fcntl.h>
#include <linux/i2c-dev.h>
#include <linux/i2c.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <sys/ioctl.h>
#include <time.h>
#include <unistd.h>

#include "../../hal/linux/depth_ms5837.h"

static int put(int fd, uint8_t reg, uint8_t v)
{
	union i2c_smbus_data d = {.byte = v};
	struct i2c_smbus_ioctl_data x = {.read_write = I2C_SMBUS_WRITE, .command = reg, .size = I2C_SMBUS_BYTE_DATA, .data = &d};
	return ioctl(fd, I2C_SMBUS, &x);
}

static int now_us(struct hal_clock *c, uint64_t *t)
{
	(void)c;
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	*t = (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
	return 0;
}
static int no_sleep(struct hal_clock *c, uint64_t d) { (void)c; (void)d; return -ENOTSUP; }

int main(int argc, char **argv)
{
	if (argc != 2) {
		fprintf(stderr, "usage: i2c_ms5837 /dev/i2c-N\n");
		return 2;
	}
	uint16_t prom[7] = {0, 34982, 36352, 20328, 22354, 26646, 26146};
	prom[0] = (uint16_t)(prom[0] | ms5837_crc4(prom) << 12);
	const uint32_t d = 6815414;
	int fd = open(argv[1], O_RDWR);
	if (fd < 0 || ioctl(fd, I2C_SLAVE, MS5837_ADDR) < 0) {
		fprintf(stderr, "i2c_ms5837: %s: %s\n", argv[1], strerror(errno));
		return 1;
	}
	for (int i = 0; i < 7; i++)
		if (put(fd, (uint8_t)(MS5837_CMD_PROM + 2 * i), (uint8_t)(prom[i] >> 8)) ||
		    put(fd, (uint8_t)(MS5837_CMD_PROM + 2 * i + 1), (uint8_t)prom[i])) {
			fprintf(stderr, "i2c_ms5837: writing the PROM: %s\n", strerror(errno));
			return 1;
		}
	if (put(fd, 0, (uint8_t)(d >> 16)) || put(fd, 1, (uint8_t)(d >> 8)) || put(fd, 2, (uint8_t)d)) {
		fprintf(stderr, "i2c_ms5837: writing the ADC register: %s\n", strerror(errno));
		return 1;
	}
	const struct hal_clock_ops ops = {now_us, no_sleep, NULL};
	struct hal_clock clock = {&ops, NULL};
	struct ms5837_config cfg = {argv[1], 0, 256, 20};
	struct ms5837 *s = NULL;
	char err[256];
	if (ms5837_open(&s, &cfg, NULL, &clock, err)) {
		fprintf(stderr, "i2c_ms5837: %s\n", err);
		return 1;
	}
	struct hal_depth dev = {&ms5837_ops, s};
	struct hal_depth_sample smp;
	int rc = -EAGAIN;
	for (int i = 0; i < 400 && rc; i++) {
		usleep(5000);
		rc = hal_depth_read(&dev, &smp);
	}
	ms5837_close(s);
	double p, t;
	ms5837_compute(prom, d, d, &p, &t);
	printf("driver: rc %d pressure %.1f Pa temperature %.2f C; expected %.1f Pa %.2f C\n", rc, smp.pressure_pa,
	       smp.temperature_c, p, t);
	if (rc || smp.pressure_pa != p || smp.temperature_c != t)
		return 1;
	/* One PROM bit off: the CRC must refuse it. */
	if (put(fd, MS5837_CMD_PROM + 7, (uint8_t)(prom[3] ^ 0x04))) {
		fprintf(stderr, "i2c_ms5837: corrupting the PROM: %s\n", strerror(errno));
		return 1;
	}
	if (ms5837_open(&s, &cfg, NULL, &clock, err) == 0) {
		ms5837_close(s);
		printf("a corrupted PROM was accepted\n");
		return 1;
	}
	printf("corrupted PROM refused: %s\n", err);
	close(fd);
	return 0;
}
