/* SPDX-License-Identifier: Apache-2.0 */
#include "rt.h"

#include <errno.h>
#include <fcntl.h>
#include <sched.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

/* ---- set-up -------------------------------------------------------------------------------- */

#if defined(__SANITIZE_ADDRESS__)
#define RT_UNDER_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define RT_UNDER_ASAN 1
#endif
#endif
#ifndef RT_UNDER_ASAN
#define RT_UNDER_ASAN 0
#endif

/* Touch RT_STACK_PREFAULT_BYTES of stack below the caller, so that, with memory locked, the
 * loop's deepest calls find their pages already mapped. */
__attribute__((noinline)) static void prefault_stack(void)
{
	volatile unsigned char buf[RT_STACK_PREFAULT_BYTES];
	long page = sysconf(_SC_PAGESIZE);
	if (page <= 0)
		page = 4096;
	for (size_t i = 0; i < sizeof buf; i += (size_t)page)
		buf[i] = 0;
	buf[sizeof buf - 1] = 0;
}

static bool privilege_error(int err)
{
	return err == EPERM || err == EACCES;
}

struct line {
	char *buf;
	size_t n, len;
};

static void say(struct line *l, const char *sep, const char *fmt, ...)
{
	if (!l->buf || !l->n)
		return;
	if (l->len && l->len < l->n)
		l->len += (size_t)snprintf(l->buf + l->len, l->n - l->len, "%s", sep);
	if (l->len >= l->n)
		return;
	va_list ap;
	va_start(ap, fmt);
	l->len += (size_t)vsnprintf(l->buf + l->len, l->n - l->len, fmt, ap);
	va_end(ap);
}

int rt_setup(const struct rt_config *cfg, struct rt_report *out, char *msg, size_t n)
{
	struct rt_report r = {.pm_qos_fd = -1};
	int first_error = 0;
	bool denied = false;

	if (cfg->lock_memory && RT_UNDER_ASAN) {
		/* Its shadow memory is terabytes of reserved address space: locking would fault it in. */
		r.memory = RT_UNSUPPORTED;
		r.memory_err = -ENOTSUP;
	} else if (cfg->lock_memory) {
		if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
			r.memory = RT_ON;
			prefault_stack();
		} else {
			r.memory_err = -errno;
			/* Unprivileged, mlockall fails with ENOMEM once RLIMIT_MEMLOCK is exceeded. */
			r.memory = privilege_error(errno) || errno == ENOMEM ? RT_NO_PRIVILEGE : RT_FAILED;
		}
	}
	if (cfg->cpu >= 0) {
		cpu_set_t set;
		CPU_ZERO(&set);
		if (cfg->cpu >= CPU_SETSIZE) {
			r.affinity = RT_FAILED;
			r.affinity_err = -EINVAL;
		} else {
			CPU_SET(cfg->cpu, &set);
			if (sched_setaffinity(0, sizeof set, &set) == 0) {
				r.affinity = RT_ON;
			} else {
				r.affinity_err = -errno;
				r.affinity = privilege_error(errno) ? RT_NO_PRIVILEGE : RT_FAILED;
			}
		}
	}
	if (cfg->priority > 0) {
		struct sched_param sp = {.sched_priority = cfg->priority};
		if (sched_setscheduler(0, SCHED_FIFO, &sp) == 0) {
			r.scheduler = RT_ON;
		} else {
			r.scheduler_err = -errno;
			r.scheduler = privilege_error(errno) ? RT_NO_PRIVILEGE : RT_FAILED;
		}
	}
	if (cfg->cpu_dma_latency_us >= 0) {
		int32_t us = cfg->cpu_dma_latency_us;
		int fd = open("/dev/cpu_dma_latency", O_WRONLY | O_CLOEXEC);
		if (fd >= 0 && write(fd, &us, sizeof us) == (ssize_t)sizeof us) {
			r.pm_qos = RT_ON;
			r.pm_qos_fd = fd;
		} else {
			int e = fd < 0 ? errno : EIO;
			if (fd >= 0)
				close(fd);
			r.pm_qos_err = -e;
			/* Missing on some kernels and in containers: a degradation, never an error. */
			r.pm_qos = privilege_error(e) ? RT_NO_PRIVILEGE : RT_UNSUPPORTED;
		}
	}
	r.policy = sched_getscheduler(0);
	struct sched_param now;
	r.priority = sched_getparam(0, &now) == 0 ? now.sched_priority : 0;

	/* One line: what degraded or failed first, then what is on. */
	struct line l = {msg, n, 0};
	if (msg && n)
		msg[0] = '\0';
	if (r.scheduler == RT_NO_PRIVILEGE)
		say(&l, "; ", "running at normal priority: SCHED_FIFO needs root or CAP_SYS_NICE");
	else if (r.scheduler == RT_FAILED)
		say(&l, "; ", "running at normal priority: SCHED_FIFO priority %d: %s", cfg->priority,
		    strerror(-r.scheduler_err));
	if (r.memory == RT_NO_PRIVILEGE)
		say(&l, "; ", "memory not locked: mlockall needs root or CAP_IPC_LOCK (or a larger "
			      "RLIMIT_MEMLOCK)");
	else if (r.memory == RT_FAILED)
		say(&l, "; ", "memory not locked: mlockall: %s", strerror(-r.memory_err));
	else if (r.memory == RT_UNSUPPORTED)
		say(&l, "; ", "memory not locked: not in an AddressSanitizer build");
	if (r.affinity == RT_NO_PRIVILEGE)
		say(&l, "; ", "not pinned to CPU %d: sched_setaffinity refused", cfg->cpu);
	else if (r.affinity == RT_FAILED)
		say(&l, "; ", "not pinned to CPU %d: %s", cfg->cpu, strerror(-r.affinity_err));
	if (r.pm_qos == RT_NO_PRIVILEGE)
		say(&l, "; ", "CPU idle states unrestricted: /dev/cpu_dma_latency needs root");
	else if (r.pm_qos == RT_UNSUPPORTED)
		say(&l, "; ", "CPU idle states unrestricted: /dev/cpu_dma_latency: %s", strerror(-r.pm_qos_err));
	if (r.scheduler == RT_ON)
		say(&l, "; ", "SCHED_FIFO priority %d", r.priority);
	else if (r.scheduler == RT_NOT_REQUESTED)
		say(&l, "; ", "normal priority (not requested)");
	if (r.affinity == RT_ON)
		say(&l, ", ", "pinned to CPU %d", cfg->cpu);
	if (r.memory == RT_ON)
		say(&l, ", ", "memory locked (%d KiB of stack prefaulted)", RT_STACK_PREFAULT_BYTES / 1024);
	if (r.pm_qos == RT_ON)
		say(&l, ", ", "CPU wake-up latency held at %d us", cfg->cpu_dma_latency_us);
	else if (r.memory == RT_NOT_REQUESTED)
		say(&l, ", ", "memory not locked (not requested)");

	const enum rt_state states[] = {r.memory, r.affinity, r.scheduler, r.pm_qos};
	const int errs[] = {r.memory_err, r.affinity_err, r.scheduler_err, r.pm_qos_err};
	for (unsigned i = 0; i < 4; i++) {
		if (states[i] == RT_NO_PRIVILEGE || states[i] == RT_UNSUPPORTED)
			denied = true;
		else if (states[i] == RT_FAILED && !first_error)
			first_error = errs[i];
	}
	if (out)
		*out = r;
	return first_error ? first_error : denied ? -EPERM : 0;
}

/* ---- the schedule -------------------------------------------------------------------------- */

static uint32_t us_to_ns32(uint64_t us)
{
	return us >= UINT32_MAX / 1000 ? UINT32_MAX : (uint32_t)(us * 1000);
}

void rt_loop_init(struct rt_loop *l, uint64_t period_us, uint64_t start_us, uint32_t overrun_limit,
		  uint64_t overrun_window_us)
{
	memset(l, 0, sizeof *l);
	l->period_us = period_us ? period_us : 1;
	l->deadline_us = start_us;
	l->start_us = start_us;
	loopstats_init(&l->wake, 0);
	loopstats_init(&l->tick, 0); /* overruns: the missed periods, counted below */
	loopstats_init(&l->wake_interval, 0);
	loopstats_init(&l->tick_interval, 0);
	overrun_detector_init(&l->overrun, overrun_limit, overrun_window_us);
}

int rt_loop_step(struct rt_loop *l, struct hal_clock *clk, rt_tick_fn tick, void *user)
{
	int rc = hal_clock_sleep_until(clk, l->deadline_us);
	if (rc)
		return rc;
	uint64_t woke = 0, done = 0;
	hal_clock_now(clk, &woke);
	tick(user, woke);
	hal_clock_now(clk, &done);

	uint32_t lat = us_to_ns32(woke > l->deadline_us ? woke - l->deadline_us : 0);
	uint32_t dur = us_to_ns32(done > woke ? done - woke : 0);
	loopstats_add(&l->wake_interval, lat);
	loopstats_add(&l->tick_interval, dur);
	l->ticks++;
	l->last_wake_us = woke;

	/* Next deadline; if the tick ended after it, skip every period already begun. */
	l->deadline_us += l->period_us;
	uint32_t missed = 0;
	if (done > l->deadline_us) {
		uint64_t m = (done - l->deadline_us) / l->period_us + 1;
		l->deadline_us += m * l->period_us;
		missed = m > UINT32_MAX ? UINT32_MAX : (uint32_t)m;
	}
	l->last_missed = missed;
	l->missed += missed;
	loopstats_add_overruns(&l->tick_interval, missed);
	overrun_detector_update(&l->overrun, done, missed);
	return 0;
}

void rt_loop_interval(struct rt_loop *l, struct loopstats_summary *wake,
		      struct loopstats_summary *tick)
{
	if (wake)
		loopstats_summarize(&l->wake_interval, wake);
	if (tick)
		loopstats_summarize(&l->tick_interval, tick);
	loopstats_merge(&l->wake, &l->wake_interval);
	loopstats_merge(&l->tick, &l->tick_interval);
	loopstats_reset(&l->wake_interval);
	loopstats_reset(&l->tick_interval);
}
