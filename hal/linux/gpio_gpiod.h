/* SPDX-License-Identifier: Apache-2.0 */
/*
 * The robot's discrete lines through libgpiod (the GPIO character device, /dev/gpiochipN): leak
 * and kill-switch inputs, status LED and motor-power outputs, each on a configured chip and
 * offset with its active level; inputs are debounced in software (libgpiod 1.6, Debian 12's, has
 * no debounce setting), outputs start de-asserted (motor power off).  hal_gpio values are logical:
 * libgpiod applies the active level.
 */
#ifndef HAL_LINUX_GPIO_GPIOD_H
#define HAL_LINUX_GPIO_GPIOD_H

#include <stdbool.h>
#include <stdint.h>

#include "hal_clock.h"
#include "hal_gpio.h"

#ifdef __cplusplus
extern "C" {
#endif

/* An input's debouncer: the value reported changes only once the raw value has held for
 * debounce_us.  Pure, so it is tested without a GPIO chip. */
struct gpio_debounce {
	uint64_t debounce_us;
	int stable;          /* the value reported */
	int candidate;       /* a different raw value seen ... */
	uint64_t since_us;   /* ... since then */
	bool primed;         /* the first sample is taken as stable */
};

void gpio_debounce_init(struct gpio_debounce *d, uint64_t debounce_us);
/* Feed one raw sample at now_us; returns the debounced value. */
int gpio_debounce_step(struct gpio_debounce *d, int raw, uint64_t now_us);

struct gpio_line_config {
	const char *chip;    /* "gpiochip0", or a path; NULL or "": the line is not wired (-ENODEV) */
	unsigned offset;
	bool active_low;
	double debounce_ms;  /* inputs; 0: none */
};

struct gpio_gpiod {
	struct gpiod_chip *chip[HAL_GPIO_LINES];
	struct gpiod_line *line[HAL_GPIO_LINES];
	struct gpio_debounce deb[HAL_GPIO_LINES];
	int out_value[HAL_GPIO_LINES];
	struct hal_clock *clock;
	uint64_t read_errors;
};

/*
 * Request every wired line (consumer "divebuddy").  0, or -errno with err (256 bytes) naming the
 * line, chip and offset: -ENOENT no such chip, -EINVAL offset out of range, -EBUSY the line is
 * taken by another consumer.
 */
int gpio_gpiod_open(struct gpio_gpiod *g, const struct gpio_line_config cfg[HAL_GPIO_LINES],
		    struct hal_clock *clock, char *err);
void gpio_gpiod_close(struct gpio_gpiod *g);

/* The hal_gpio ops (gpio->priv = g): get of an unwired line is -ENODEV. */
extern const struct hal_gpio_ops gpio_gpiod_ops;

#ifdef __cplusplus
}
#endif
#endif
