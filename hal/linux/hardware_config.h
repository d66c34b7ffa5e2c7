/* SPDX-License-Identifier: Apache-2.0 */
/*
 * The robot's hardware configuration (config/hardware.ini): which devices the linux board opens,
 * on which bus, port, address or line, and their protocol settings.  Loaded with the table-driven
 * loader (db_config.h): every key checked, unknown keys refused, each error one line
 * "file:line: [section] key: what is expected".  Every device has `enabled`; a disabled one is
 * not opened and its ops answer -ENODEV (absent.h).  The defaults are the robot's wiring
 * (docs/hardware.md, "The linux board and config/hardware.ini").
 */
#ifndef HAL_LINUX_HARDWARE_CONFIG_H
#define HAL_LINUX_HARDWARE_CONFIG_H

#include <stdbool.h>
#include <stdint.h>

#include "canopen_master.h"
#include "hal_gpio.h"

#ifdef __cplusplus
extern "C" {
#endif

#define HW_PATH_LEN 108
#define HW_CONFIG_ERR_LEN 512
#define HW_CAN_LOAD_LIMIT 0.70 /* the bus-load budget (docs/hardware.md, "Bus load") */

struct hw_gpio_line {
	char chip[64];       /* "gpiochip0" or a path; "" = not wired (its get answers -ENODEV) */
	int offset;
	bool active_low;
	double debounce_ms;  /* inputs only (leak, kill); 0 for the outputs */
};

/* A pressure sensor of the MS58xx family on I2C (the depth sensor, the hull barometer). */
struct hw_pressure_sensor {
	bool enabled;
	char bus[HW_PATH_LEN];
	uint8_t addr;
	int osr;
	double rate_hz; /* D1 + D2 conversions per second */
};

struct hardware_config {
	struct {
		bool enabled;
		char interface[16];
		int bitrate_bps;                 /* must match `ip link ... bitrate`; the load budget */
		int node_id[CANOPEN_MAX_NODES];  /* leg order FL ML HL FR MR HR */
		int direction[CANOPEN_MAX_NODES];
		int zero_offset_counts[CANOPEN_MAX_NODES];
		int counts_per_rev;              /* motor encoder, after quadrature */
		double gear_ratio;
		double max_speed_rad_s;          /* at the leg; faster samples are implausible */
		double sync_hz;
		int heartbeat_ms, heartbeat_timeout_ms;
		int pdo_timeout_ms; /* 0: the master's default, 8 SYNC periods */
		int rcvbuf_bytes;                /* 0: the kernel's default */
	} can;
	struct {
		bool enabled;
		char device[HW_PATH_LEN];
		int baud;
		double rate_hz;
		int reply_timeout_ms;
	} imu;
	struct hw_pressure_sensor depth; /* MS5837-30BA */
	struct hw_pressure_sensor hull;  /* MS5611, the hull's air */
	struct {
		bool enabled;
		char bus[HW_PATH_LEN];
		uint8_t addr;
		bool flip;
		int contrast;
	} oled;
	struct {
		bool enabled;
		struct hw_gpio_line line[HAL_GPIO_LINES]; /* by enum hal_gpio_line */
	} gpio;
	struct {
		bool enabled;
		char device[HW_PATH_LEN];
		int baud;
	} console;
	struct {
		bool enabled;
		char host[64];
		char port[16];
		double stale_s;
	} gps;
	struct {
		char bind[64]; /* "[ADDR:]PORT" */
		char peer[64]; /* "HOST:PORT" */
		int rcvbuf_bytes;
	} link;
	/* the address keys as written (hex or decimal), parsed into addr above */
	char depth_addr_text[8], hull_addr_text[8], oled_addr_text[8];
};

/* Every key's default: the robot's wiring. */
void hardware_config_default(struct hardware_config *hw);

/*
 * Load path.  0, -ENOENT (cannot open) or -EINVAL; err (HW_CONFIG_ERR_LEN bytes) holds
 * "path:line: [section] key: what is wrong (what is expected)".  Beyond each key's own range this
 * checks what needs several keys: distinct CAN node ids, the cyclic bus load within
 * HW_CAN_LOAD_LIMIT, baud rates a tty supports, I2C addresses, an oversampling the chip has.
 */
int hardware_config_load(const char *path, struct hardware_config *hw, char *err);

/* The CANopen master's configuration from [can] (the master's defaults for what [can] lacks). */
void hardware_config_canopen(const struct hardware_config *hw, struct canopen_master_config *out);

#ifdef __cplusplus
}
#endif
#endif
