/* SPDX-License-Identifier: Apache-2.0 */
/*
 * A board: every device the control stack uses, all from one backend chosen at start-up by
 * configuration ([hal] backend = sim | fake | host | linux), never by #ifdef in control logic.
 */
#ifndef HAL_H
#define HAL_H

#include <stdbool.h>
#include <stddef.h>

#include "hal_clock.h"
#include "hal_console.h"
#include "hal_depth.h"
#include "hal_display.h"
#include "hal_gpio.h"
#include "hal_gps.h"
#include "hal_hull.h"
#include "hal_power.h"
#include "hal_imu.h"
#include "hal_link.h"
#include "hal_motor.h"

#ifdef __cplusplus
extern "C" {
#endif

struct hal_board {
	struct hal_clock clock;
	struct hal_motor motor;
	struct hal_imu imu;
	struct hal_depth depth;
	struct hal_gpio gpio;
	struct hal_display display;
	struct hal_console console;
	struct hal_gps gps;
	struct hal_power power;
	struct hal_hull hull;
	struct hal_link link;
	void (*close)(struct hal_board *b);
	/* One line of the backend's bus statistics for a run's summary (NULL: it keeps none). */
	void (*report)(const struct hal_board *b, char *buf, size_t len);
	void *priv;
};

/* The linux board's device wiring when hardware_file is NULL or "" (config/hardware.ini). */
#define HAL_DEFAULT_HARDWARE_FILE "config/hardware.ini"

struct hal_board_config {
	const char *backend;       /* "sim", "fake", "host" or "linux" */
	const char *sim_socket;    /* sim: the simulator's lockstep socket path */
	const char *hardware_file; /* linux: the devices to open; NULL: HAL_DEFAULT_HARDWARE_FILE */
};

/*
 * Open every device of the chosen backend.  Returns 0, -EINVAL unknown backend (err says which
 * exist), or the backend's error (-ECONNREFUSED: no simulator listening; linux: the failing
 * device's -errno, or -EINVAL / -ENOENT for its hardware file).  err: 256 bytes.
 */
int hal_board_open(const struct hal_board_config *cfg, struct hal_board *b, char *err);
void hal_board_close(struct hal_board *b);
/* The backend's bus statistics as one line into buf (len bytes); false when it keeps none. */
bool hal_board_report(const struct hal_board *b, char *buf, size_t len);

#ifdef __cplusplus
}
#endif
#endif
