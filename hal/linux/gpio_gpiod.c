/* SPDX-License-Identifier: Apache-2.0 */
#include "gpio_gpiod.h"

#include <errno.h>
#include <gpiod.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#define CONSUMER "divebuddy"

static bool is_output(unsigned line)
{
	return line == HAL_GPIO_LED || line == HAL_GPIO_POWER_EN;
}

static const char *line_name(unsigned line)
{
	static const char *const names[HAL_GPIO_LINES] = {"leak", "kill", "led", "power_en"};
	return line < HAL_GPIO_LINES ? names[line] : "?";
}

void gpio_debounce_init(struct gpio_debounce *d, uint64_t debounce_us)
{
	memset(d, 0, sizeof *d);
	d->debounce_us = debounce_us;
}

int gpio_debounce_step(struct gpio_debounce *d, int raw, uint64_t now_us)
{
	raw = raw != 0;
	if (!d->primed) {
		d->primed = true;
		d->stable = d->candidate = raw;
		d->since_us = now_us;
		return raw;
	}
	if (raw == d->stable) {
		d->candidate = raw; /* a bounce back: start over */
		return d->stable;
	}
	if (raw != d->candidate) {
		d->candidate = raw;
		d->since_us = now_us;
	}
	if (now_us - d->since_us >= d->debounce_us)
		d->stable = raw;
	return d->stable;
}

int gpio_gpiod_open(struct gpio_gpiod *g, const struct gpio_line_config cfg[HAL_GPIO_LINES],
		    struct hal_clock *clock, char *err)
{
	memset(g, 0, sizeof *g);
	g->clock = clock;
	for (unsigned i = 0; i < HAL_GPIO_LINES; i++) {
		const struct gpio_line_config *c = &cfg[i];
		double db = c->debounce_ms > 0 && isfinite(c->debounce_ms) ? c->debounce_ms : 0;
		gpio_debounce_init(&g->deb[i], (uint64_t)llround(db * 1000));
		if (!c->chip || !c->chip[0])
			continue;
		g->chip[i] = c->chip[0] == '/' ? gpiod_chip_open(c->chip) : gpiod_chip_open_by_name(c->chip);
		if (!g->chip[i]) {
			int e = errno ? errno : ENOENT;
			snprintf(err, 256, "gpio %s: cannot open chip %s: %s", line_name(i), c->chip, strerror(e));
			gpio_gpiod_close(g);
			return -e;
		}
		g->line[i] = gpiod_chip_get_line(g->chip[i], c->offset);
		if (!g->line[i]) {
			snprintf(err, 256, "gpio %s: chip %s has no line %u (it has %u)", line_name(i), c->chip,
				 c->offset, gpiod_chip_num_lines(g->chip[i]));
			gpio_gpiod_close(g);
			return -EINVAL;
		}
		int flags = c->active_low ? GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW : 0;
		int rc = is_output(i) ? gpiod_line_request_output_flags(g->line[i], CONSUMER, flags, 0)
				      : gpiod_line_request_input_flags(g->line[i], CONSUMER, flags);
		if (rc) {
			int e = errno ? errno : EIO;
			snprintf(err, 256, "gpio %s: cannot request %s line %u: %s", line_name(i), c->chip, c->offset,
				 strerror(e));
			g->line[i] = NULL;
			gpio_gpiod_close(g);
			return -e;
		}
	}
	return 0;
}

void gpio_gpiod_close(struct gpio_gpiod *g)
{
	for (unsigned i = 0; i < HAL_GPIO_LINES; i++) {
		if (g->line[i])
			gpiod_line_release(g->line[i]);
		if (g->chip[i])
			gpiod_chip_close(g->chip[i]);
		g->line[i] = NULL;
		g->chip[i] = NULL;
	}
}

static int gpiod_get(struct hal_gpio *h, enum hal_gpio_line line, int *value)
{
	struct gpio_gpiod *g = h->priv;
	if ((unsigned)line >= HAL_GPIO_LINES)
		return -EINVAL;
	if (!g->line[line])
		return -ENODEV;
	if (is_output(line)) {
		*value = g->out_value[line];
		return 0;
	}
	int raw = gpiod_line_get_value(g->line[line]);
	if (raw < 0) {
		g->read_errors++;
		return -EIO;
	}
	uint64_t now = 0;
	(void)hal_clock_now(g->clock, &now);
	*value = gpio_debounce_step(&g->deb[line], raw, now);
	return 0;
}

static int gpiod_set(struct hal_gpio *h, enum hal_gpio_line line, int value)
{
	struct gpio_gpiod *g = h->priv;
	if ((unsigned)line >= HAL_GPIO_LINES)
		return -EINVAL;
	if (!is_output(line))
		return -EPERM;
	if (!g->line[line])
		return -ENODEV;
	if (gpiod_line_set_value(g->line[line], value != 0))
		return -EIO;
	g->out_value[line] = value != 0;
	return 0;
}

const struct hal_gpio_ops gpio_gpiod_ops = {
	.get = gpiod_get,
	.set = gpiod_set,
};
