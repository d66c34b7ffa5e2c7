/* SPDX-License-Identifier: Apache-2.0 */
#include "loopstats.h"

#include <math.h>
#include <string.h>

unsigned loopstats_bin(uint32_t ns)
{
	if (ns < LOOPSTATS_SUB)
		return ns;
	unsigned e = 31u - (unsigned)__builtin_clz(ns); /* LOOPSTATS_SUB_BITS..31 */
	unsigned m = (ns >> (e - LOOPSTATS_SUB_BITS)) - LOOPSTATS_SUB;
	return LOOPSTATS_SUB * (e - LOOPSTATS_SUB_BITS + 1) + m;
}

uint32_t loopstats_bin_lower(unsigned bin)
{
	if (bin < LOOPSTATS_SUB)
		return bin;
	unsigned shift = bin / LOOPSTATS_SUB - 1; /* e - LOOPSTATS_SUB_BITS */
	return (uint32_t)((LOOPSTATS_SUB + bin % LOOPSTATS_SUB) << shift);
}

uint32_t loopstats_bin_upper(unsigned bin)
{
	if (bin < LOOPSTATS_SUB)
		return bin;
	unsigned shift = bin / LOOPSTATS_SUB - 1;
	return (uint32_t)(((uint64_t)loopstats_bin_lower(bin) + (1ull << shift)) - 1);
}

void loopstats_reset(struct loopstats *s)
{
	uint32_t budget = s->budget_ns;
	memset(s, 0, sizeof *s);
	s->budget_ns = budget;
	s->min_ns = UINT32_MAX;
}

void loopstats_init(struct loopstats *s, uint32_t budget_ns)
{
	s->budget_ns = budget_ns;
	loopstats_reset(s);
}

void loopstats_add(struct loopstats *s, uint32_t ns)
{
	s->bins[loopstats_bin(ns)]++;
	s->count++;
	s->sum_ns += ns;
	if (ns < s->min_ns)
		s->min_ns = ns;
	if (ns > s->max_ns)
		s->max_ns = ns;
	if (s->budget_ns && ns > s->budget_ns)
		s->overruns++;
}

uint32_t loopstats_percentile(const struct loopstats *s, double q)
{
	if (!s->count)
		return 0;
	/* Nearest rank: the smallest value with at least ceil(q * count) samples at or below it. */
	double r = ceil(q * (double)s->count);
	uint64_t rank = r < 1 ? 1 : r > (double)s->count ? s->count : (uint64_t)r;
	uint64_t seen = 0;
	for (unsigned b = 0; b < LOOPSTATS_BINS; b++) {
		seen += s->bins[b];
		if (seen >= rank) {
			uint32_t up = loopstats_bin_upper(b);
			return up < s->max_ns ? up : s->max_ns;
		}
	}
	return s->max_ns;
}

uint32_t loopstats_mean(const struct loopstats *s)
{
	return s->count ? (uint32_t)((s->sum_ns + s->count / 2) / s->count) : 0;
}

void loopstats_summarize(const struct loopstats *s, struct loopstats_summary *out)
{
	*out = (struct loopstats_summary){
		.count = s->count,
		.min_ns = s->count ? s->min_ns : 0,
		.mean_ns = loopstats_mean(s),
		.p99_ns = loopstats_p99(s),
		.max_ns = s->max_ns,
		.budget_ns = s->budget_ns,
		.overruns = s->overruns,
	};
}

void loopstats_snapshot(struct loopstats *s, struct loopstats_summary *out)
{
	loopstats_summarize(s, out);
	loopstats_reset(s);
}

void loopstats_merge(struct loopstats *into, const struct loopstats *from)
{
	for (unsigned b = 0; b < LOOPSTATS_BINS; b++)
		into->bins[b] += from->bins[b];
	into->count += from->count;
	into->sum_ns += from->sum_ns;
	into->overruns += from->overruns;
	if (from->count && from->min_ns < into->min_ns)
		into->min_ns = from->min_ns;
	if (from->max_ns > into->max_ns)
		into->max_ns = from->max_ns;
}

/* ---- sustained overruns -------------------------------------------------------------------- */

void overrun_detector_init(struct overrun_detector *d, uint32_t limit, uint64_t window_us)
{
	memset(d, 0, sizeof *d);
	d->limit = limit ? limit : 1;
	d->bucket_us = window_us / OVERRUN_BUCKETS ? window_us / OVERRUN_BUCKETS : 1;
}

bool overrun_detector_update(struct overrun_detector *d, uint64_t now_us, uint32_t missed)
{
	if (!d->started) {
		d->started = true;
		d->bucket_start_us = now_us;
	}
	if (now_us >= d->bucket_start_us + d->bucket_us) {
		uint64_t steps = (now_us - d->bucket_start_us) / d->bucket_us;
		if (steps >= OVERRUN_BUCKETS) {
			memset(d->counts, 0, sizeof d->counts);
			d->in_window = 0;
		} else {
			for (uint64_t i = 0; i < steps; i++) {
				d->head = (d->head + 1) % OVERRUN_BUCKETS;
				d->in_window -= d->counts[d->head];
				d->counts[d->head] = 0;
			}
		}
		d->bucket_start_us += steps * d->bucket_us;
	}
	d->counts[d->head] += missed;
	d->in_window += missed;
	bool active = d->in_window >= d->limit;
	if (active && !d->active) {
		d->trips++;
		d->alarm = true;
	}
	d->active = active;
	return active;
}
