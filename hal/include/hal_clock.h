/* SPDX-License-Identifier: Apache-2.0 */
/*
 * HAL clock: the only place the control stack reads time.  Control code takes now_us as an input;
 * under the simulator this clock is driven by the simulation, which makes runs deterministic and
 * faster than real time.
 */
#ifndef HAL_CLOCK_H
#define HAL_CLOCK_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

struct hal_clock;

struct hal_clock_ops {
	/* Monotonic time since an arbitrary epoch (the backend's start), microseconds. */
	int (*now)(struct hal_clock *clk, uint64_t *now_us);
	/*
	 * Block until the clock reads at least deadline_us.  This is the control loop's tick
	 * boundary: a lockstep backend exchanges actuator outputs and sensor inputs with the
	 * simulator here.
	 * @retval 0           the deadline has passed
	 * @retval -EINTR      interrupted by a signal; call again
	 * @retval -ESHUTDOWN  the time source has ended (the simulation is over)
	 * @retval -EIO        the time source failed
	 */
	int (*sleep_until)(struct hal_clock *clk, uint64_t deadline_us);
	/*
	 * Optional: a real clock in nanoseconds, to time the loop's jobs.  NULL where time is
	 * simulated (fake, sim): job timings are then meaningless and read 0, which also keeps
	 * lockstep telemetry deterministic.
	 */
	int (*now_ns)(struct hal_clock *clk, uint64_t *now_ns);
};

struct hal_clock {
	const struct hal_clock_ops *ops;
	void *priv;
};

static inline int hal_clock_now(struct hal_clock *c, uint64_t *now_us)
{
	return c->ops->now(c, now_us);
}

/* Nanoseconds of the real clock, or 0 without one. */
static inline uint64_t hal_clock_now_ns(struct hal_clock *c)
{
	uint64_t ns = 0;
	if (c->ops->now_ns && c->ops->now_ns(c, &ns))
		ns = 0;
	return ns;
}
static inline int hal_clock_sleep_until(struct hal_clock *c, uint64_t deadline_us)
{
	return c->ops->sleep_until(c, deadline_us);
}

#ifdef __cplusplus
}
#endif
#endif
