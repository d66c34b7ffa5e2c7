/* SPDX-License-Identifier: Apache-2.0 */
/*
 * Timing statistics of the control loop: a fixed-size log-linear histogram of durations in
 * nanoseconds (no allocation, O(1) per sample, safe in the real-time loop), with min, mean,
 * max, count and overruns against a time budget, and the overrun detector behind the
 * sustained-overrun failsafe.
 *
 * Histogram: values 0..63 ns have a bin each; above, every power of two [2^e, 2^(e+1)) is split
 * into 64 equal bins, so a bin is at most 1/64 (1.6 %) of its lower edge wide.  Percentiles are
 * reported as the upper edge of the bin that holds them (never above the maximum seen), so they
 * never understate.  Values above UINT32_MAX ns (4.29 s) are clamped.
 */
#ifndef FW_LOOPSTATS_H
#define FW_LOOPSTATS_H

#include <stdbool.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define LOOPSTATS_SUB_BITS 6 /* 64 bins per power of two: <= 1.6 % relative bin width */
#define LOOPSTATS_SUB (1u << LOOPSTATS_SUB_BITS)
#define LOOPSTATS_BINS (LOOPSTATS_SUB * (32 - LOOPSTATS_SUB_BITS + 1))

struct loopstats {
	uint32_t budget_ns;   /* a sample above it is an overrun; 0 = no budget */
	uint32_t min_ns, max_ns;
	uint64_t count;
	uint64_t sum_ns;
	uint64_t overruns;
	uint32_t bins[LOOPSTATS_BINS];
};

/* What a report interval carries (e.g. DIVEBUDDY_LOOP_STATS).  All zero when count is 0. */
struct loopstats_summary {
	uint64_t count;
	uint32_t min_ns, mean_ns, p99_ns, max_ns;
	uint32_t budget_ns;
	uint64_t overruns;
};

/* Empty statistics with a budget (0: none). */
void loopstats_init(struct loopstats *s, uint32_t budget_ns);
/* Forget every sample; keeps the budget. */
void loopstats_reset(struct loopstats *s);

/* One sample.  O(1), no allocation. */
void loopstats_add(struct loopstats *s, uint32_t ns);
/* Count overruns that are not samples (the whole tick: periods missed and skipped). */
static inline void loopstats_add_overruns(struct loopstats *s, uint64_t n) { s->overruns += n; }

/* The q-quantile (0 < q <= 1, nearest rank) as its bin's upper edge, capped at max; 0 if empty. */
uint32_t loopstats_percentile(const struct loopstats *s, double q);
static inline uint32_t loopstats_p99(const struct loopstats *s) { return loopstats_percentile(s, 0.99); }
uint32_t loopstats_mean(const struct loopstats *s);

/* Summarise (reads the 1,700 bins once: call it per report interval, not per sample). */
void loopstats_summarize(const struct loopstats *s, struct loopstats_summary *out);
/* Summarise, then reset: the statistics of one report interval. */
void loopstats_snapshot(struct loopstats *s, struct loopstats_summary *out);
/* Add every sample and overrun of from into into (budgets are not compared). */
void loopstats_merge(struct loopstats *into, const struct loopstats *from);

/* The histogram's bin of a value, and the smallest and largest value of a bin (for tests). */
unsigned loopstats_bin(uint32_t ns);
uint32_t loopstats_bin_lower(unsigned bin);
uint32_t loopstats_bin_upper(unsigned bin);

/*
 * Sustained-overrun detector: alarm when at least limit missed periods fall within a sliding
 * window.  The window is kept as OVERRUN_BUCKETS buckets, so it is resolved to 1/16 of its
 * length (it spans between 15/16 and 16/16 of window_us).  The alarm latches until
 * overrun_detector_clear(); active says whether the window is over the limit right now.
 */
#define OVERRUN_BUCKETS 16

struct overrun_detector {
	uint32_t limit;
	uint64_t bucket_us;
	uint64_t bucket_start_us; /* start of the current bucket */
	uint32_t counts[OVERRUN_BUCKETS];
	unsigned head;
	uint64_t in_window;
	bool started;
	bool active;  /* in_window >= limit now */
	bool alarm;   /* latched: active was true at some point since the last clear */
	uint64_t trips; /* times active went from false to true */
};

/* limit >= 1, window_us >= OVERRUN_BUCKETS. */
void overrun_detector_init(struct overrun_detector *d, uint32_t limit, uint64_t window_us);
/* Record missed periods (0 is fine: it ages the window) at now_us; returns active. */
bool overrun_detector_update(struct overrun_detector *d, uint64_t now_us, uint32_t missed);
static inline bool overrun_detector_alarm(const struct overrun_detector *d) { return d->alarm; }
static inline void overrun_detector_clear(struct overrun_detector *d) { d->alarm = false; }

#ifdef __cplusplus
}
#endif
#endif
