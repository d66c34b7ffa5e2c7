/* SPDX-License-Identifier: Apache-2.0 */
#include <errno.h>
#include <stdlib.h>
#include <string.h>

#include "fake.h"

static void fake_board_close(struct hal_board *b)
{
	free(b->priv);
	b->priv = NULL;
}

int hal_fake_open(const struct hal_board_config *cfg, struct hal_board *b, char *err)
{
	(void)cfg;
	(void)err;
	struct hal_fake *f = calloc(1, sizeof *f);
	if (!f)
		return -ENOMEM;
	f->motor_ideal = true;
	f->imu.q_ned_frd[0] = 1.0;
	f->imu_rc = -EAGAIN;
	f->depth_rc = -EAGAIN;
	f->power.battery_v = 16.4; /* a charged 4S pack at rest */
	f->power.current_a = 2.5;
	/* the hull as sealed on deck; seq 1: a test that runs armed advances it (a stale sample warns) */
	f->hull = (struct hal_hull_sample){.pressure_pa = 101325, .temperature_c = 25, .seq = 1};
	*b = (struct hal_board){
		.clock = {&fake_clock_ops, f},
		.motor = {&fake_motor_ops, f},
		.imu = {&fake_imu_ops, f},
		.depth = {&fake_depth_ops, f},
		.power = {&fake_power_ops, f},
		.hull = {&fake_hull_ops, f},
		.gpio = {&fake_gpio_ops, f},
		.display = {&fake_display_ops, f},
		.console = {&fake_console_ops, f},
		.gps = {&fake_gps_ops, f},
		.link = {&fake_link_ops, f},
		.close = fake_board_close,
		.priv = f,
	};
	return 0;
}

struct hal_fake *hal_fake_of(struct hal_board *b)
{
	return b->clock.ops == &fake_clock_ops ? b->priv : NULL;
}
