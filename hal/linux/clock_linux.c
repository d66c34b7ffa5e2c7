/* SPDX-License-Identifier: Apache-2.0 */
/* The real clock: CLOCK_MONOTONIC, absolute sleeps (clock_nanosleep TIMER_ABSTIME), so the loop's
 * deadlines never drift by the time spent computing. */
#include <errno.h>
#include <time.h>

#include "linux.h"

static int64_t mono_ns(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

void linux_clock_open(struct linux_clock *c)
{
	c->epoch_ns = mono_ns();
	c->on_wake = NULL;
	c->user = NULL;
}

uint64_t linux_clock_now_ns(const struct linux_clock *c)
{
	return (uint64_t)(mono_ns() - c->epoch_ns);
}

static int linux_now(struct hal_clock *clk, uint64_t *now_us)
{
	*now_us = linux_clock_now_ns(clk->priv) / 1000;
	return 0;
}

static int linux_sleep_until(struct hal_clock *clk, uint64_t deadline_us)
{
	struct linux_clock *c = clk->priv;
	int64_t t = c->epoch_ns + (int64_t)deadline_us * 1000;
	struct timespec ts = {.tv_sec = t / 1000000000, .tv_nsec = t % 1000000000};
	int rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL);
	if (rc == EINTR)
		return -EINTR;
	if (rc)
		return -EIO;
	if (c->on_wake)
		c->on_wake(c->user, linux_clock_now_ns(c) / 1000);
	return 0;
}

static int linux_now_ns(struct hal_clock *clk, uint64_t *now_ns)
{
	*now_ns = linux_clock_now_ns(clk->priv);
	return 0;
}

const struct hal_clock_ops linux_clock_ops = {.now = linux_now, .sleep_until = linux_sleep_until,
					      .now_ns = linux_now_ns};
