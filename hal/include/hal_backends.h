/* SPDX-License-Identifier: Apache-2.0 */
/* The backends hal_board_open() can choose from (one opener per backend), and the few
 * backend-specific settings and counters that start-up code, tools and tests need. */
#ifndef HAL_BACKENDS_H
#define HAL_BACKENDS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hal.h"
#include "hal_fake.h"

#ifdef __cplusplus
extern "C" {
#endif

int hal_sim_open(const struct hal_board_config *cfg, struct hal_board *b, char *err);
int hal_fake_open(const struct hal_board_config *cfg, struct hal_board *b, char *err);

/* ---- the UDP link (hal/linux/link_udp.c) --------------------------------------------------- */

#define HAL_UDP_DEFAULT_BIND "127.0.0.1:14660"
#define HAL_UDP_DEFAULT_PEER "127.0.0.1:14661"
/* tunable: SO_RCVBUF asked for; the kernel doubles it for its bookkeeping.  Small on purpose:
 * the receive queue is bounded, a flood is dropped by the kernel (and counted), and the loop
 * reads at most a fixed number of datagrams per tick. */
#define HAL_UDP_DEFAULT_RCVBUF 32768

struct hal_udp_config {
	const char *bind; /* "[ADDR:]PORT" (IPv4) to receive on; NULL: HAL_UDP_DEFAULT_BIND; port 0: any */
	const char *peer; /* "HOST:PORT" (IPv4) telemetry goes to; NULL: HAL_UDP_DEFAULT_PEER */
	int rcvbuf_bytes; /* 0: HAL_UDP_DEFAULT_RCVBUF */
};

struct hal_udp_stats {
	uint64_t rx_datagrams;
	uint64_t rx_truncated;     /* longer than the caller's buffer */
	uint64_t rx_dropped;       /* dropped by the kernel: the bounded receive queue was full */
	uint64_t rx_errors;
	uint64_t tx_datagrams;
	uint64_t tx_dropped;       /* send queue full (EAGAIN, ENOBUFS) */
	uint64_t tx_errors;        /* any other send error (e.g. no route, peer unreachable) */
	uint16_t port;             /* the port bound (useful after binding port 0) */
};

/* Counters of a board's link if it is the UDP link; -ENOTSUP otherwise.  Makes a system call
 * (the kernel's drop count): call it for reports, not every tick. */
int hal_udp_link_stats(const struct hal_link *l, struct hal_udp_stats *out);

/* ---- the host board: fake devices, the real CLOCK_MONOTONIC clock, the real UDP link ------- */

/*
 * For running the control stack in real time on a PC (benchmarks, tests).  The fake devices
 * report a level robot at rest 1 m deep with a new depth conversion every tick, so the control
 * stack runs its normal path.  udp: NULL for the defaults.  Returns 0, -EINVAL (bad address;
 * err says which), -EADDRINUSE or another -errno.
 */
int hal_host_open_udp(const struct hal_board_config *cfg, const struct hal_udp_config *udp,
		      struct hal_board *b, char *err);
int hal_host_open(const struct hal_board_config *cfg, struct hal_board *b, char *err);
/* The fake devices behind a host board (to script sensors in tests), or NULL for another board. */
struct hal_fake *hal_host_fake(struct hal_board *b);

/* ---- the linux board: the robot's real devices (hal/linux/board_linux.c) ------------------- */

/*
 * Open every device config/hardware.ini (cfg->hardware_file) enables: CANopen drives on
 * SocketCAN, the MIP IMU, MS5837 depth, MS5611 hull barometer, SSD1306 OLED, libgpiod lines,
 * serial console, gpsd, the UDP link ([link], or udp's non-NULL fields), the CLOCK_MONOTONIC
 * clock.  A disabled device answers -ENODEV (the display and console drop and count instead);
 * the battery monitor is not fitted (power reads -ENODEV, docs/hardware.md).  The CANopen
 * master starts here and is processed by the clock after each wake-up.  On failure nothing
 * stays open and err says "hardware [device]: what failed".
 * @retval -EINVAL / -ENOENT the hardware file is invalid / missing (err: file:line: [section] key)
 * @retval -EAFNOSUPPORT     [can] enabled on a kernel without CAN
 * @retval -ENODEV           no such CAN interface
 * @retval -ENOENT           no such device node (serial line, i2c bus, gpio chip)
 * @retval -errno            another failure of the named device (-ETIMEDOUT: the IMU is silent)
 */
int hal_linux_open(const struct hal_board_config *cfg, struct hal_board *b, char *err);
int hal_linux_open_udp(const struct hal_board_config *cfg, const struct hal_udp_config *udp,
		       struct hal_board *b, char *err);
/* One line saying which device is where and what is disabled; -ENOTSUP for another board. */
int hal_linux_describe(const struct hal_board *b, char *buf, size_t len);

struct hal_linux_stats {
	bool can_open;          /* [can] enabled and its interface opened */
	bool drives_ready;      /* every drive configured and operational */
	uint64_t imu_samples;   /* published by the IMU backend */
	uint64_t display_dropped, console_dropped; /* by the absent display / console */
};
/* Counters for reports and tests (not every tick); -ENOTSUP for another board. */
int hal_linux_get_stats(const struct hal_board *b, struct hal_linux_stats *out);

#ifdef __cplusplus
}
#endif
#endif
