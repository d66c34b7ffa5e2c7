/* SPDX-License-Identifier: Apache-2.0 */
/* Ops of devices the board does not have (absent.h): -ENODEV, and counted where dropped. */
#include "absent.h"

#include <errno.h>

static int motor_enable(struct hal_motor *m, unsigned leg)
{
	(void)m;
	return leg < HAL_MOTOR_LEGS ? -ENODEV : -EINVAL;
}

static int motor_command(struct hal_motor *m, unsigned leg, const struct hal_motor_cmd *cmd)
{
	(void)cmd;
	return motor_enable(m, leg);
}

static int motor_read(struct hal_motor *m, unsigned leg, struct hal_motor_state *st)
{
	(void)st;
	return motor_enable(m, leg);
}

const struct hal_motor_ops absent_motor_ops = {
	.enable = motor_enable,
	.disable = motor_enable,
	.command = motor_command,
	.read = motor_read,
};

static int imu_read(struct hal_imu *i, struct hal_imu_sample *s)
{
	(void)i;
	(void)s;
	return -ENODEV;
}
const struct hal_imu_ops absent_imu_ops = {.read = imu_read};

static int depth_read(struct hal_depth *d, struct hal_depth_sample *s)
{
	(void)d;
	(void)s;
	return -ENODEV;
}
const struct hal_depth_ops absent_depth_ops = {.read = depth_read};

static int hull_read(struct hal_hull *h, struct hal_hull_sample *s)
{
	(void)h;
	(void)s;
	return -ENODEV;
}
const struct hal_hull_ops absent_hull_ops = {.read = hull_read};

static int power_read(struct hal_power *p, struct hal_power_sample *s)
{
	(void)p;
	(void)s;
	return -ENODEV;
}
const struct hal_power_ops absent_power_ops = {.read = power_read};

static int gpio_get(struct hal_gpio *g, enum hal_gpio_line line, int *value)
{
	(void)g;
	(void)value;
	return (unsigned)line < HAL_GPIO_LINES ? -ENODEV : -EINVAL;
}

static int gpio_set(struct hal_gpio *g, enum hal_gpio_line line, int value)
{
	(void)value;
	return gpio_get(g, line, NULL);
}
const struct hal_gpio_ops absent_gpio_ops = {.get = gpio_get, .set = gpio_set};

static int gps_read(struct hal_gps *g, struct hal_gps_fix *f)
{
	(void)g;
	(void)f;
	return -ENODEV;
}
const struct hal_gps_ops absent_gps_ops = {.read = gps_read};

static int display_present(struct hal_display *d, const uint8_t *fb)
{
	(void)fb;
	((struct absent_counts *)d->priv)->frames_dropped++;
	return -ENODEV;
}
const struct hal_display_ops absent_display_ops = {.present = display_present};

static int console_write(struct hal_console *c, const char *line)
{
	(void)line;
	((struct absent_counts *)c->priv)->lines_dropped++;
	return -ENODEV;
}

static int console_read(struct hal_console *c, char *buf, size_t cap)
{
	(void)c;
	if (cap)
		buf[0] = '\0';
	return -ENODEV;
}
const struct hal_console_ops absent_console_ops = {.write_line = console_write, .read_line = console_read};
