/* SPDX-License-Identifier: Apache-2.0 */
#include <errno.h>
#include <stdlib.h>

#include "hal_backends.h"
#include "sim_session.h"

static void sim_board_close(struct hal_board *b)
{
	struct sim_session *s = b->priv;
	sim_session_close(s);
	free(s);
}

int hal_sim_open(const struct hal_board_config *cfg, struct hal_board *b, char *err)
{
	struct sim_session *s = malloc(sizeof *s); /* start-up only; nothing allocates after */
	if (!s)
		return -ENOMEM;
	int rc = sim_session_open(s, cfg->sim_socket, err);
	if (rc) {
		free(s);
		return rc;
	}
	*b = (struct hal_board){
		.clock = {&sim_clock_ops, s},
		.motor = {&sim_motor_ops, s},
		.imu = {&sim_imu_ops, s},
		.depth = {&sim_depth_ops, s},
		.power = {&sim_power_ops, s},
		.hull = {&sim_hull_ops, s},
		.gpio = {&sim_gpio_ops, s},
		.display = {&sim_display_ops, s},
		.console = {&sim_console_ops, s},
		.gps = {&sim_gps_ops, s},
		.link = {&sim_link_ops, s},
		.close = sim_board_close,
		.priv = s,
	};
	return 0;
}
