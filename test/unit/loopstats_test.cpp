// SPDX-License-Identifier: Apache-2.0
//
// The loop's timing statistics: histogram bins (width <= 1.6 % of the value), percentiles of
// known distributions within one bin, min/mean/max/overruns, snapshot and merge, and the
// sustained-overrun detector's sliding window.  Pure arithmetic: nothing here reads a clock.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <gtest/gtest.h>
#include <random>
#include <vector>

#include "../../firmware/loopstats.h"

namespace {

// The exact nearest-rank percentile of a sample set.
uint32_t exact_percentile(std::vector<uint32_t> v, double q)
{
	std::sort(v.begin(), v.end());
	size_t rank = (size_t)std::ceil(q * (double)v.size());
	return v[std::max<size_t>(rank, 1) - 1];
}

// p must be the upper edge of the bin holding the exact value (or the max when that is lower).
void expect_same_bin(const loopstats &s, uint32_t reported, uint32_t exact)
{
	unsigned b = loopstats_bin(exact);
	EXPECT_EQ(reported, std::min(loopstats_bin_upper(b), s.max_ns))
		<< "exact " << exact << " is in bin " << b << " [" << loopstats_bin_lower(b) << ", "
		<< loopstats_bin_upper(b) << "]";
	EXPECT_GE(reported, exact);
}

TEST(LoopStats, BinsCoverEveryValueContiguouslyAndAreNarrow)
{
	EXPECT_EQ(loopstats_bin(0), 0u);
	EXPECT_EQ(loopstats_bin(UINT32_MAX), (unsigned)LOOPSTATS_BINS - 1);
	EXPECT_EQ(loopstats_bin_upper(LOOPSTATS_BINS - 1), UINT32_MAX);
	for (unsigned b = 0; b + 1 < LOOPSTATS_BINS; b++) {
		ASSERT_EQ((uint64_t)loopstats_bin_upper(b) + 1, (uint64_t)loopstats_bin_lower(b + 1)) << "bin " << b;
		ASSERT_EQ(loopstats_bin(loopstats_bin_lower(b)), b);
		ASSERT_EQ(loopstats_bin(loopstats_bin_upper(b)), b);
		double width = (double)loopstats_bin_upper(b) - loopstats_bin_lower(b) + 1;
		if (loopstats_bin_lower(b) >= LOOPSTATS_SUB)
			ASSERT_LE(width / loopstats_bin_lower(b), 0.02) << "bin " << b;
		else
			ASSERT_EQ(width, 1.0);
	}
}

TEST(LoopStats, EmptyIsAllZero)
{
	static loopstats s;
	loopstats_init(&s, 1000);
	loopstats_summary m;
	loopstats_summarize(&s, &m);
	EXPECT_EQ(m.count, 0u);
	EXPECT_EQ(m.min_ns, 0u);
	EXPECT_EQ(m.mean_ns, 0u);
	EXPECT_EQ(m.p99_ns, 0u);
	EXPECT_EQ(m.max_ns, 0u);
	EXPECT_EQ(m.budget_ns, 1000u);
	EXPECT_EQ(m.overruns, 0u);
}

TEST(LoopStats, UniformDistribution)
{
	// 1..100000 ns, each once: p99 is 99000, mean 50000.5, min 1, max 100000.
	static loopstats s;
	loopstats_init(&s, 0);
	std::vector<uint32_t> v;
	for (uint32_t i = 100000; i >= 1; i--) {
		loopstats_add(&s, i);
		v.push_back(i);
	}
	loopstats_summary m;
	loopstats_summarize(&s, &m);
	EXPECT_EQ(m.count, 100000u);
	EXPECT_EQ(m.min_ns, 1u);
	EXPECT_EQ(m.max_ns, 100000u);
	EXPECT_EQ(m.mean_ns, 50001u); // 50000.5 rounded
	expect_same_bin(s, m.p99_ns, 99000);
	EXPECT_LE((m.p99_ns - 99000.0) / 99000.0, 0.02);
	expect_same_bin(s, loopstats_percentile(&s, 0.5), exact_percentile(v, 0.5));
	EXPECT_EQ(loopstats_percentile(&s, 1.0), 100000u) << "the 100th percentile is the max";
}

TEST(LoopStats, HeavyTailLikeAWakeUpLatency)
{
	// 98.5 % around 20 us, 1.5 % around 1.3 ms: the p99 falls in the tail.
	static loopstats s;
	loopstats_init(&s, 0);
	std::mt19937 rng(7);
	std::normal_distribution<double> body(20000, 3000), tail(1300000, 100000);
	std::vector<uint32_t> v;
	for (int i = 0; i < 20000; i++) {
		double x = (i % 200) < 3 ? tail(rng) : body(rng);
		uint32_t ns = (uint32_t)std::max(0.0, x);
		v.push_back(ns);
		loopstats_add(&s, ns);
	}
	expect_same_bin(s, loopstats_p99(&s), exact_percentile(v, 0.99));
	EXPECT_GT(loopstats_p99(&s), 1000000u);
	expect_same_bin(s, loopstats_percentile(&s, 0.5), exact_percentile(v, 0.5));
	EXPECT_EQ(s.max_ns, *std::max_element(v.begin(), v.end()));
	EXPECT_EQ(s.min_ns, *std::min_element(v.begin(), v.end()));
}

TEST(LoopStats, ConstantSamplesReportTheValueItself)
{
	static loopstats s;
	loopstats_init(&s, 0);
	for (int i = 0; i < 1000; i++)
		loopstats_add(&s, 22000);
	// The bin's upper edge is above 22000, but never above the max seen.
	EXPECT_EQ(loopstats_p99(&s), 22000u);
	EXPECT_EQ(loopstats_mean(&s), 22000u);
}

TEST(LoopStats, OverrunsCountSamplesAboveTheBudgetOnly)
{
	static loopstats s;
	loopstats_init(&s, 5000);
	for (uint32_t ns : {1000u, 5000u, 5001u, 9000u, 4999u, 100000u})
		loopstats_add(&s, ns);
	EXPECT_EQ(s.overruns, 3u) << "5000 is within the budget; 5001, 9000 and 100000 are over";
	loopstats_add_overruns(&s, 2);
	EXPECT_EQ(s.overruns, 5u);
	EXPECT_EQ(s.count, 6u);

	static loopstats none;
	loopstats_init(&none, 0);
	loopstats_add(&none, UINT32_MAX);
	EXPECT_EQ(none.overruns, 0u) << "budget 0 means no budget";
	EXPECT_EQ(none.max_ns, UINT32_MAX);
}

TEST(LoopStats, SnapshotResetsButKeepsTheBudget)
{
	static loopstats s;
	loopstats_init(&s, 300);
	for (uint32_t ns = 100; ns <= 500; ns += 100)
		loopstats_add(&s, ns);
	loopstats_summary m;
	loopstats_snapshot(&s, &m);
	EXPECT_EQ(m.count, 5u);
	EXPECT_EQ(m.min_ns, 100u);
	EXPECT_EQ(m.max_ns, 500u);
	EXPECT_EQ(m.mean_ns, 300u);
	EXPECT_EQ(m.overruns, 2u);
	EXPECT_EQ(m.budget_ns, 300u);
	loopstats_summary after;
	loopstats_summarize(&s, &after);
	EXPECT_EQ(after.count, 0u);
	EXPECT_EQ(after.overruns, 0u);
	EXPECT_EQ(after.budget_ns, 300u);
	loopstats_add(&s, 700);
	EXPECT_EQ(s.min_ns, 700u) << "min starts over after a reset";
}

TEST(LoopStats, MergeEqualsAddingEverythingToOne)
{
	static loopstats a, b, all;
	loopstats_init(&a, 1000);
	loopstats_init(&b, 1000);
	loopstats_init(&all, 1000);
	std::mt19937 rng(3);
	std::uniform_int_distribution<uint32_t> d(0, 3000000);
	for (int i = 0; i < 5000; i++) {
		uint32_t ns = d(rng);
		loopstats_add(i % 3 ? &a : &b, ns);
		loopstats_add(&all, ns);
	}
	loopstats_merge(&a, &b);
	loopstats_summary m, n;
	loopstats_summarize(&a, &m);
	loopstats_summarize(&all, &n);
	EXPECT_EQ(m.count, n.count);
	EXPECT_EQ(m.min_ns, n.min_ns);
	EXPECT_EQ(m.max_ns, n.max_ns);
	EXPECT_EQ(m.mean_ns, n.mean_ns);
	EXPECT_EQ(m.p99_ns, n.p99_ns);
	EXPECT_EQ(m.overruns, n.overruns);

	static loopstats empty;
	loopstats_init(&empty, 0);
	loopstats_merge(&a, &empty);
	EXPECT_EQ(a.min_ns, n.min_ns) << "merging nothing keeps min";
}

TEST(OverrunDetector, AlarmsWhenTheLimitIsReachedWithinTheWindow)
{
	overrun_detector d;
	overrun_detector_init(&d, 5, 1000000); // 5 missed periods within 1 s
	uint64_t t = 0;
	for (int i = 0; i < 4; i++, t += 1000)
		EXPECT_FALSE(overrun_detector_update(&d, t, 1)) << "after " << i + 1 << " missed";
	EXPECT_FALSE(d.alarm);
	EXPECT_TRUE(overrun_detector_update(&d, t, 1));
	EXPECT_TRUE(d.alarm);
	EXPECT_EQ(d.trips, 1u);
}

TEST(OverrunDetector, SparseMissesNeverAlarm)
{
	overrun_detector d;
	overrun_detector_init(&d, 3, 1000000);
	// One missed period every 0.6 s, ticks in between: never 3 within 1 s.
	for (uint64_t t = 0; t < 60000000; t += 1000)
		overrun_detector_update(&d, t, t % 600000 == 0 ? 1 : 0);
	EXPECT_FALSE(d.alarm);
	EXPECT_EQ(d.trips, 0u);
	EXPECT_LE(d.in_window, 2u);
}

TEST(OverrunDetector, OldMissesAgeOutAndTheAlarmLatchesUntilCleared)
{
	overrun_detector d;
	overrun_detector_init(&d, 10, 160000); // 16 buckets of 10 ms
	EXPECT_TRUE(overrun_detector_update(&d, 0, 10));
	EXPECT_TRUE(d.active);
	// Ticks without misses for more than the window: the count ages out.
	for (uint64_t t = 1000; t <= 200000; t += 1000)
		overrun_detector_update(&d, t, 0);
	EXPECT_FALSE(d.active);
	EXPECT_EQ(d.in_window, 0u);
	EXPECT_TRUE(overrun_detector_alarm(&d)) << "the alarm latches";
	overrun_detector_clear(&d);
	EXPECT_FALSE(overrun_detector_alarm(&d));
	// A jump far ahead (a stall) clears the whole window at once.
	overrun_detector_update(&d, 200000, 9);
	overrun_detector_update(&d, 10000000, 0);
	EXPECT_EQ(d.in_window, 0u);
	EXPECT_EQ(d.trips, 1u);
}

TEST(OverrunDetector, CountsWithinTheLastWindowOnly)
{
	overrun_detector d;
	overrun_detector_init(&d, 100, 160000);
	overrun_detector_update(&d, 0, 4);      // bucket 0
	overrun_detector_update(&d, 75000, 3);  // bucket 7
	EXPECT_EQ(d.in_window, 7u);
	overrun_detector_update(&d, 165000, 0); // bucket 16: bucket 0 has aged out
	EXPECT_EQ(d.in_window, 3u);
	overrun_detector_update(&d, 235000, 0); // bucket 23: bucket 7 has aged out
	EXPECT_EQ(d.in_window, 0u);
}

} // namespace
