/* SPDX-License-Identifier: Apache-2.0 */
/*
 * An I2C bus as the device drivers here use it: the three SMBus transactions that the MS5837
 * depth sensor and the SSD1306 OLED need (the Linux kernel's own ms5611 and ssd1307 drivers use
 * the same ones).  SMBus, not raw I2C messages, so that one driver runs on a real adapter (the
 * kernel emulates SMBus over plain I2C), on i2c-stub in the HIL VM (which speaks SMBus only), and
 * on the simulator's chip emulators (sim/ms5837_emu.h), which implement these ops directly.
 * i2c_dev_open() is the real one (Linux i2c-dev, /dev/i2c-N, the I2C_SMBUS ioctl).
 * Transactions block for their time on the wire (about 100 us for a few bytes at 400 kHz), so
 * drivers call them from a worker thread, never from the 1 kHz loop.
 */
#ifndef HAL_LINUX_I2C_BUS_H
#define HAL_LINUX_I2C_BUS_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define I2C_BUS_BLOCK_MAX 32 /* SMBus I2C block transfers carry at most 32 bytes */

struct i2c_bus;

/* Each returns 0, -EIO (no acknowledge, bus error), -EINVAL (n out of range), or another -errno. */
struct i2c_bus_ops {
	/* SMBus "send byte": a single command byte. */
	int (*command)(struct i2c_bus *bus, uint8_t addr, uint8_t cmd);
	/* SMBus "I2C block read": cmd, repeated start, n (1..32) bytes back. */
	int (*read_block)(struct i2c_bus *bus, uint8_t addr, uint8_t cmd, uint8_t *data, size_t n);
	/* SMBus "I2C block write": cmd then n (0..32) bytes. */
	int (*write_block)(struct i2c_bus *bus, uint8_t addr, uint8_t cmd, const uint8_t *data, size_t n);
};

struct i2c_bus {
	const struct i2c_bus_ops *ops;
	void *priv;
	int fd; /* i2c-dev: the open /dev/i2c-N; -1 otherwise */
};

static inline int i2c_bus_command(struct i2c_bus *b, uint8_t addr, uint8_t cmd)
{
	return b->ops->command(b, addr, cmd);
}
static inline int i2c_bus_read_block(struct i2c_bus *b, uint8_t addr, uint8_t cmd, uint8_t *d, size_t n)
{
	return b->ops->read_block(b, addr, cmd, d, n);
}
static inline int i2c_bus_write_block(struct i2c_bus *b, uint8_t addr, uint8_t cmd, const uint8_t *d, size_t n)
{
	return b->ops->write_block(b, addr, cmd, d, n);
}

/* Open /dev/i2c-N (path).  0, or -errno with err (256 bytes) saying what (no such bus, not an
 * i2c-dev node, an adapter without the SMBus transactions above). */
int i2c_dev_open(struct i2c_bus *bus, const char *path, char *err);
void i2c_dev_close(struct i2c_bus *bus);

#ifdef __cplusplus
}
#endif
#endif
