/* SPDX-License-Identifier: Apache-2.0 */
/*
 * HAL sim backend: the session every sim device shares.  The clock's sleep_until is the lockstep
 * exchange (send the outputs gathered this tick, wait for the next sensor state); every other
 * device reads the last STEP or writes into the next ACT.  Private to hal/sim/.
 */
#ifndef HAL_SIM_SESSION_H
#define HAL_SIM_SESSION_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hal.h"
#include "hal_sim_wire.h"

/* tunable: datagrams and console lines buffered per direction between two exchanges. */
#define SIM_SESSION_QUEUE 64

struct sim_datagram {
	uint16_t len;
	uint8_t data[HAL_LINK_MTU];
};

struct sim_session {
	int fd;
	bool ended;
	struct sim_wire_step step;  /* the latest sensor state */
	struct sim_wire_act act;    /* outputs for the next exchange */
	/* link: received datagrams waiting for recv(), and sent ones waiting for the exchange */
	struct sim_datagram rx[SIM_SESSION_QUEUE];
	unsigned rx_head, rx_count;
	struct sim_datagram tx[SIM_SESSION_QUEUE];
	unsigned tx_count;
	/* console lines queued for the next exchange */
	char console[SIM_SESSION_QUEUE][HAL_CONSOLE_LINE_MAX + 1];
	unsigned console_count;
	/* operator input lines from the simulator, waiting for read_line() */
	char console_in[SIM_SESSION_QUEUE][HAL_CONSOLE_LINE_MAX + 1];
	unsigned console_in_head, console_in_count;
	uint64_t dropped_rx, dropped_tx, dropped_console;
	uint8_t buf[SIM_WIRE_MAX_MSG];
};

int sim_session_open(struct sim_session *s, const char *path, char *err);
void sim_session_close(struct sim_session *s);
/* Send the pending ACT and wait for the next STEP.  0, -ESHUTDOWN (END), -EIO, -EPROTO. */
int sim_session_exchange(struct sim_session *s);

extern const struct hal_clock_ops sim_clock_ops;
extern const struct hal_motor_ops sim_motor_ops;
extern const struct hal_imu_ops sim_imu_ops;
extern const struct hal_depth_ops sim_depth_ops;
extern const struct hal_power_ops sim_power_ops;
extern const struct hal_hull_ops sim_hull_ops;
extern const struct hal_gpio_ops sim_gpio_ops;
extern const struct hal_display_ops sim_display_ops;
extern const struct hal_console_ops sim_console_ops;
extern const struct hal_gps_ops sim_gps_ops;
extern const struct hal_link_ops sim_link_ops;

#endif
