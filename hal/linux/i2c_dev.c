/* SPDX-License-Identifier: Apache-2.0 */
/* The I2C bus over Linux i2c-dev: the I2C_SMBUS ioctl (what libi2c's i2c_smbus_* wrap), with the
 * slave address set per transaction by I2C_SLAVE. */
#include "i2c_bus.h"

#include <errno.h>
#include <fcntl.h>
#include <linux/i2c-dev.h>
#include <linux/i2c.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <unistd.h>

#define NEEDED (I2C_FUNC_SMBUS_WRITE_BYTE | I2C_FUNC_SMBUS_READ_I2C_BLOCK | I2C_FUNC_SMBUS_WRITE_I2C_BLOCK)

/* The slave address is per open file and set by its own ioctl: the two calls of a transaction
 * must not interleave with another thread's (the MS5837's and the SSD1306's workers may share a
 * bus), hence a lock per bus. */
static int smbus(struct i2c_bus *bus, uint8_t addr, char rw, uint8_t cmd, int size, union i2c_smbus_data *d)
{
	pthread_mutex_t *mu = bus->priv;
	pthread_mutex_lock(mu);
	int rc = 0;
	struct i2c_smbus_ioctl_data x = {.read_write = rw, .command = cmd, .size = size, .data = d};
	if (ioctl(bus->fd, I2C_SLAVE, (unsigned long)addr) < 0)
		rc = -errno;
	else if (ioctl(bus->fd, I2C_SMBUS, &x) < 0)
		rc = errno == ENXIO || errno == EREMOTEIO ? -EIO : -errno;
	pthread_mutex_unlock(mu);
	return rc;
}

static int dev_command(struct i2c_bus *bus, uint8_t addr, uint8_t cmd)
{
	return smbus(bus, addr, I2C_SMBUS_WRITE, cmd, I2C_SMBUS_BYTE, NULL);
}

static int dev_read_block(struct i2c_bus *bus, uint8_t addr, uint8_t cmd, uint8_t *data, size_t n)
{
	if (n < 1 || n > I2C_BUS_BLOCK_MAX)
		return -EINVAL;
	union i2c_smbus_data d;
	d.block[0] = (uint8_t)n;
	int rc = smbus(bus, addr, I2C_SMBUS_READ, cmd, I2C_SMBUS_I2C_BLOCK_DATA, &d);
	if (rc)
		return rc;
	if (d.block[0] < n)
		return -EIO;
	memcpy(data, d.block + 1, n);
	return 0;
}

static int dev_write_block(struct i2c_bus *bus, uint8_t addr, uint8_t cmd, const uint8_t *data, size_t n)
{
	if (n > I2C_BUS_BLOCK_MAX)
		return -EINVAL;
	union i2c_smbus_data d;
	d.block[0] = (uint8_t)n;
	if (n)
		memcpy(d.block + 1, data, n);
	return smbus(bus, addr, I2C_SMBUS_WRITE, cmd, I2C_SMBUS_I2C_BLOCK_DATA, &d);
}

static const struct i2c_bus_ops i2c_dev_ops = {
	.command = dev_command,
	.read_block = dev_read_block,
	.write_block = dev_write_block,
};

int i2c_dev_open(struct i2c_bus *bus, const char *path, char *err)
{
	bus->ops = &i2c_dev_ops;
	bus->priv = malloc(sizeof(pthread_mutex_t)); /* start-up only */
	bus->fd = -1;
	if (!bus->priv) {
		snprintf(err, 256, "i2c: out of memory");
		return -ENOMEM;
	}
	pthread_mutex_init(bus->priv, NULL);
	bus->fd = open(path, O_RDWR | O_CLOEXEC);
	if (bus->fd < 0) {
		int e = errno;
		snprintf(err, 256, "i2c: cannot open %s: %s (is the i2c-dev module loaded?)", path, strerror(e));
		i2c_dev_close(bus);
		return -e;
	}
	unsigned long funcs = 0;
	if (ioctl(bus->fd, I2C_FUNCS, &funcs) < 0) {
		int e = errno;
		snprintf(err, 256, "i2c: %s is not an i2c-dev node: %s", path, strerror(e));
		i2c_dev_close(bus);
		return -e;
	}
	if ((funcs & NEEDED) != NEEDED) {
		snprintf(err, 256, "i2c: the adapter behind %s lacks SMBus send-byte or I2C-block transfers "
			 "(functionality 0x%lx)", path, funcs);
		i2c_dev_close(bus);
		return -EOPNOTSUPP;
	}
	return 0;
}

void i2c_dev_close(struct i2c_bus *bus)
{
	if (bus->fd >= 0)
		close(bus->fd);
	bus->fd = -1;
	if (bus->priv) {
		pthread_mutex_destroy(bus->priv);
		free(bus->priv);
		bus->priv = NULL;
	}
}
