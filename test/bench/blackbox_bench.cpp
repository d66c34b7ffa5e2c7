// SPDX-License-Identifier: Apache-2.0
//
// Cost of the black box on the real-time side: one blackbox_log call from the 1 kHz loop (a
// telemetry snapshot, a short event, and a refused call when the ring is full).  The writer runs
// for real (into /dev/null, so the disk does not set the pace); when the ring nears full, timing
// pauses until the writer has drained it, so only the copy path is measured.
#include <benchmark/benchmark.h>
#include <cstdlib>
#include <fcntl.h>
#include <thread>
#include <unistd.h>

#include "../../firmware/blackbox.h"

namespace {

struct Box {
	blackbox b{};
	int fd;
	explicit Box(uint32_t slots, uint32_t poll_ms = 1)
	{
		fd = open("/dev/null", O_WRONLY | O_CLOEXEC);
		blackbox_config cfg{};
		cfg.ring_slots = slots;
		cfg.poll_ms = poll_ms;
		char err[BLACKBOX_ERR_LEN];
		if (fd < 0 || blackbox_open_fd(&b, fd, &cfg, err))
			std::abort();
	}
	~Box()
	{
		blackbox_close(&b);
		close(fd);
	}
	void drain_if_nearly_full(benchmark::State &state)
	{
		if (blackbox_pending(&b) < 3000)
			return;
		state.PauseTiming();
		while (blackbox_pending(&b))
			std::this_thread::yield();
		state.ResumeTiming();
	}
};

void BM_BlackboxLogSnapshot(benchmark::State &state)
{
	Box box(4096);
	db_bb_snapshot s{};
	s.depth_m = 1.5f;
	uint64_t t = 0;
	for (auto _ : state) {
		s.loop_overruns++;
		benchmark::DoNotOptimize(blackbox_log_snapshot(&box.b, t += 1000, &s));
		box.drain_if_nearly_full(state);
	}
	if (blackbox_dropped(&box.b))
		state.SkipWithError("records dropped: the measurement included the full-ring path");
}
BENCHMARK(BM_BlackboxLogSnapshot);

void BM_BlackboxLogRawSnapshot(benchmark::State &state)
{
	Box box(4096);
	db_bb_snapshot s{};
	uint8_t pl[DB_BB_PAYLOAD_MAX];
	const uint16_t len = db_bb_snapshot_encode(pl, &s);
	uint64_t t = 0;
	for (auto _ : state) {
		benchmark::DoNotOptimize(blackbox_log(&box.b, DB_BB_KIND_SNAPSHOT, t += 1000, pl, len));
		box.drain_if_nearly_full(state);
	}
}
BENCHMARK(BM_BlackboxLogRawSnapshot);

void BM_BlackboxLogMode(benchmark::State &state)
{
	Box box(4096);
	uint64_t t = 0;
	for (auto _ : state) {
		benchmark::DoNotOptimize(blackbox_log_mode(&box.b, t += 1000, 0, 1, "armed by vision"));
		box.drain_if_nearly_full(state);
	}
}
BENCHMARK(BM_BlackboxLogMode);

// The ring full (a writer that never wakes in time): the refusal path.
void BM_BlackboxLogRingFull(benchmark::State &state)
{
	Box box(2, 100000);
	db_bb_snapshot s{};
	blackbox_log_snapshot(&box.b, 0, &s);
	blackbox_log_snapshot(&box.b, 0, &s);
	for (auto _ : state)
		benchmark::DoNotOptimize(blackbox_log_snapshot(&box.b, 1, &s));
}
BENCHMARK(BM_BlackboxLogRingFull);

} // namespace

BENCHMARK_MAIN();
