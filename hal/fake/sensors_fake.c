/* SPDX-License-Identifier: Apache-2.0 */
#include <errno.h>

#include "fake.h"

static int fake_imu_read(struct hal_imu *i, struct hal_imu_sample *s)
{
	struct hal_fake *f = i->priv;
	if (f->imu_rc)
		return f->imu_rc;
	*s = f->imu;
	return 0;
}

static int fake_depth_read(struct hal_depth *d, struct hal_depth_sample *s)
{
	struct hal_fake *f = d->priv;
	if (f->depth_rc)
		return f->depth_rc;
	*s = f->depth;
	return 0;
}

static int fake_gps_read(struct hal_gps *g, struct hal_gps_fix *fix)
{
	struct hal_fake *f = g->priv;
	if (f->gps_rc)
		return f->gps_rc;
	*fix = f->gps;
	return 0;
}

static int fake_gpio_get(struct hal_gpio *g, enum hal_gpio_line line, int *value)
{
	struct hal_fake *f = g->priv;
	if ((unsigned)line >= HAL_GPIO_LINES)
		return -EINVAL;
	if (f->gpio_rc[line])
		return f->gpio_rc[line];
	*value = f->gpio[line];
	return 0;
}

static int fake_gpio_set(struct hal_gpio *g, enum hal_gpio_line line, int value)
{
	struct hal_fake *f = g->priv;
	if ((unsigned)line >= HAL_GPIO_LINES)
		return -EINVAL;
	if (line == HAL_GPIO_LEAK || line == HAL_GPIO_KILL)
		return -EPERM;
	f->gpio[line] = value ? 1 : 0;
	return 0;
}

const struct hal_imu_ops fake_imu_ops = {.read = fake_imu_read};
static int fake_power_read(struct hal_power *p, struct hal_power_sample *s)
{
	struct hal_fake *f = p->priv;
	if (f->power_rc)
		return f->power_rc;
	*s = f->power;
	return 0;
}

const struct hal_power_ops fake_power_ops = {.read = fake_power_read};

static int fake_hull_read(struct hal_hull *h, struct hal_hull_sample *s)
{
	struct hal_fake *f = h->priv;
	if (f->hull_rc)
		return f->hull_rc;
	*s = f->hull;
	return 0;
}

const struct hal_hull_ops fake_hull_ops = {.read = fake_hull_read};
const struct hal_depth_ops fake_depth_ops = {.read = fake_depth_read};
const struct hal_gps_ops fake_gps_ops = {.read = fake_gps_read};
const struct hal_gpio_ops fake_gpio_ops = {.get = fake_gpio_get, .set = fake_gpio_set};
