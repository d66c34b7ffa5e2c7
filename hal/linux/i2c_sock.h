/* SPDX-License-Identifier: Apache-2.0 */
/*
 * An I2C bus whose chips live in another process: each transaction is one request and one reply
 * over a UNIX SOCK_SEQPACKET socket to the simulator's I2C host (sim/i2c_host.h), which hands it
 * to a chip emulator.  For hardware-in-the-loop runs: the kernel's i2c-stub is a static register
 * file and cannot play an MS5837's conversions or an SSD1306's display RAM, so the real drivers
 * (depth_ms5837.c, display_ssd1306.c) talk to the emulators through this instead of i2c-dev;
 * i2c_dev.c itself is exercised against i2c-stub.  Transactions block for one round trip (tens of
 * microseconds) or until I2C_SOCK_TIMEOUT_MS: call them from a worker thread, as for i2c-dev.
 */
#ifndef HAL_LINUX_I2C_SOCK_H
#define HAL_LINUX_I2C_SOCK_H

#include <stdint.h>

#include "i2c_bus.h"

#ifdef __cplusplus
extern "C" {
#endif

#define I2C_SOCK_TIMEOUT_MS 200

/* The wire format: one request, one reply, native byte order (same machine). */
enum i2c_sock_op { I2C_SOCK_COMMAND = 1, I2C_SOCK_READ_BLOCK = 2, I2C_SOCK_WRITE_BLOCK = 3 };
struct i2c_sock_request {
	uint8_t op, addr, cmd, n;
	uint8_t data[I2C_BUS_BLOCK_MAX];
};
struct i2c_sock_reply {
	int16_t rc; /* 0 or -errno */
	uint8_t n;
	uint8_t data[I2C_BUS_BLOCK_MAX];
};

/* Connect to the host at path.  0, or -errno with err (256 bytes). */
int i2c_sock_open(struct i2c_bus *bus, const char *path, char *err);
void i2c_sock_close(struct i2c_bus *bus);

#ifdef __cplusplus
}
#endif
#endif
