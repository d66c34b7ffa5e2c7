/* SPDX-License-Identifier: Apache-2.0 */
/* IMU, depth, hull, power, GPIO and GPS: read from the last STEP (one file: each is a copy of a field). */
#include <errno.h>

#include "sim_session.h"

static int sim_imu_read(struct hal_imu *i, struct hal_imu_sample *out)
{
	struct sim_session *s = i->priv;
	if (s->step.imu_status)
		return s->step.imu_status;
	*out = s->step.imu;
	return 0;
}

static int sim_depth_read(struct hal_depth *d, struct hal_depth_sample *out)
{
	struct sim_session *s = d->priv;
	if (s->step.depth_status)
		return s->step.depth_status;
	*out = s->step.depth;
	return 0;
}

static int sim_hull_read(struct hal_hull *h, struct hal_hull_sample *out)
{
	struct sim_session *s = h->priv;
	if (s->step.hull_status)
		return s->step.hull_status;
	*out = s->step.hull;
	return 0;
}

static bool is_output(enum hal_gpio_line line)
{
	return line == HAL_GPIO_LED || line == HAL_GPIO_POWER_EN;
}

static int sim_gpio_get(struct hal_gpio *g, enum hal_gpio_line line, int *value)
{
	struct sim_session *s = g->priv;
	if ((unsigned)line >= HAL_GPIO_LINES)
		return -EINVAL;
	*value = is_output(line) ? s->act.gpio_out[line] : s->step.gpio[line];
	return 0;
}

static int sim_gpio_set(struct hal_gpio *g, enum hal_gpio_line line, int value)
{
	struct sim_session *s = g->priv;
	if ((unsigned)line >= HAL_GPIO_LINES)
		return -EINVAL;
	if (!is_output(line))
		return -EPERM;
	s->act.gpio_out[line] = value ? 1 : 0;
	return 0;
}

static int sim_gps_read(struct hal_gps *g, struct hal_gps_fix *f)
{
	struct sim_session *s = g->priv;
	*f = s->step.gps;
	return 0;
}

static int sim_power_read(struct hal_power *p, struct hal_power_sample *out)
{
	struct sim_session *s = p->priv;
	if (!(s->step.battery_v > 0))
		return -EAGAIN;
	out->battery_v = s->step.battery_v;
	out->current_a = 0.0 / 0.0; /* the simulated power board measures voltage only */
	out->timestamp_us = s->step.time_us;
	return 0;
}

const struct hal_power_ops sim_power_ops = {.read = sim_power_read};
const struct hal_imu_ops sim_imu_ops = {.read = sim_imu_read};
const struct hal_depth_ops sim_depth_ops = {.read = sim_depth_read};
const struct hal_hull_ops sim_hull_ops = {.read = sim_hull_read};
const struct hal_gpio_ops sim_gpio_ops = {.get = sim_gpio_get, .set = sim_gpio_set};
const struct hal_gps_ops sim_gps_ops = {.read = sim_gps_read};
