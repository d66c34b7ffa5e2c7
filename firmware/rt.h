/* SPDX-License-Identifier: Apache-2.0 */
/*
 * Real-time execution of the control loop: the process set-up (locked memory, CPU pinning,
 * SCHED_FIFO) and the fixed-period schedule on the HAL clock (absolute deadlines; a missed
 * period is counted and skipped, never caught up in a burst), with its timing statistics.
 *
 * rt_setup is called once at start-up, before the loop.  rt_loop_step is the loop's body: it
 * does not allocate, print or block except in the HAL clock's sleep_until.
 */
#ifndef FW_RT_H
#define FW_RT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hal_clock.h"
#include "loopstats.h"

#ifdef __cplusplus
extern "C" {
#endif

/* tunable: stack touched after mlockall so the loop never takes a page fault on its stack. */
#define RT_STACK_PREFAULT_BYTES (256 * 1024)

struct rt_config {
	int priority;     /* SCHED_FIFO priority 1..99; 0 = normal scheduling */
	int cpu;          /* pin the calling thread to this CPU; -1 = any */
	bool lock_memory; /* mlockall(MCL_CURRENT | MCL_FUTURE) and a prefaulted stack */
	/* Ask the kernel (PM QoS, /dev/cpu_dma_latency) to keep CPU wake-up from idle states within
	 * this many microseconds, as cyclictest does (0: the shallowest idle state); -1 = leave the
	 * default.  Costs idle power.  The request holds while the process lives. */
	int cpu_dma_latency_us;
};

enum rt_state {
	RT_NOT_REQUESTED = 0,
	RT_ON,
	RT_NO_PRIVILEGE,  /* refused for lack of privilege (EPERM, or ENOMEM from RLIMIT_MEMLOCK) */
	RT_FAILED,        /* any other error (e.g. EINVAL: no such CPU, priority out of range) */
	RT_UNSUPPORTED,   /* not possible in this build (memory locking under AddressSanitizer) */
};

struct rt_report {
	enum rt_state memory, affinity, scheduler, pm_qos;
	int memory_err, affinity_err, scheduler_err, pm_qos_err; /* -errno when not RT_ON, else 0 */
	int pm_qos_fd;    /* open while the PM QoS request is to hold (never closed here); -1 */
	int policy;       /* sched_getscheduler() afterwards (SCHED_FIFO, SCHED_OTHER, ...) */
	int priority;     /* the priority read back (0 under SCHED_OTHER) */
};

/*
 * Apply cfg to the calling process (memory) and thread (CPU, scheduler).  A step refused for
 * lack of privilege degrades and says so; nothing is fatal, the loop runs anyway.  msg (n bytes,
 * may be NULL) gets one line: the degradations first ("running at normal priority: SCHED_FIFO
 * needs root or CAP_SYS_NICE"), then what is on.
 * @retval 0        every requested feature is on
 * @retval -EPERM   degraded: at least one was refused for lack of privilege (or is not
 *                  possible in this build); the rest is on
 * @retval -errno   another step failed (the first such error; e.g. -EINVAL for a CPU that
 *                  does not exist): report it as a configuration error
 */
int rt_setup(const struct rt_config *cfg, struct rt_report *out, char *msg, size_t n);

/* The fixed-period schedule and what it measured. */
struct rt_loop {
	uint64_t period_us;
	uint64_t deadline_us;  /* of the next tick */
	uint64_t start_us;     /* deadline of the first tick */
	uint64_t ticks;
	uint64_t missed;       /* periods skipped because the loop was late */
	uint64_t last_wake_us; /* when the last tick woke (its now_us) */
	uint32_t last_missed;  /* periods skipped after the last tick */
	/* Whole run; the interval copies below are what rt_loop_interval() reports and resets. */
	struct loopstats wake;          /* wake-up latency: woke - deadline, ns */
	struct loopstats tick;          /* tick duration, ns; its overruns are the missed periods */
	struct loopstats wake_interval, tick_interval;
	struct overrun_detector overrun;
};

typedef void (*rt_tick_fn)(void *user, uint64_t now_us);

/*
 * First deadline at start_us.  overrun_limit missed periods within overrun_window_us raise
 * l->overrun.alarm.  l is large (4 histograms, ~28 KiB): make it static.
 */
void rt_loop_init(struct rt_loop *l, uint64_t period_us, uint64_t start_us, uint32_t overrun_limit,
		  uint64_t overrun_window_us);

/*
 * Sleep until the next deadline, call tick(user, now_us) and account for it: wake-up latency,
 * tick duration, and, if the tick ended after the following deadline, the periods missed, which
 * are skipped (the next deadline is the first one still in the future).
 * @return 0, or the clock's error from sleep_until (-EINTR: nothing ran, call again;
 *         -ESHUTDOWN: the time source ended; -EIO)
 */
int rt_loop_step(struct rt_loop *l, struct hal_clock *clk, rt_tick_fn tick, void *user);

/*
 * The statistics since the last call (for telemetry), then reset them; the whole-run
 * statistics (l->wake, l->tick) are kept.  Either pointer may be NULL.
 */
void rt_loop_interval(struct rt_loop *l, struct loopstats_summary *wake,
		      struct loopstats_summary *tick);

#ifdef __cplusplus
}
#endif
#endif
