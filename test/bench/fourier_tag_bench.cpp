// SPDX-License-Identifier: Apache-2.0
//
// Fourier tags: find and decode one 120 px tag in a 320 x 240 grey frame (noise, clutter), per
// call.  Goal: vision.fourier_tag_decodes_per_s >= 1000 on one core (docs/vision.md);
// tools/run-bench.sh turns the per-decode time into that figure, and the decodes_per_s counter
// here says the same.
#include <benchmark/benchmark.h>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "../../vision/fourier_tag.h"

namespace {

cv::Mat bench_frame()
{
	cv::RNG rng(11);
	cv::Mat frame(240, 320, CV_8UC1);
	rng.fill(frame, cv::RNG::UNIFORM, 90, 170);
	cv::GaussianBlur(frame, frame, cv::Size(0, 0), 2);
	for (int i = 0; i < 12; i++)
		cv::rectangle(frame, cv::Rect(rng.uniform(0, 300), rng.uniform(0, 220), 20, 15),
			      cv::Scalar(rng.uniform(0, 256)), -1);
	const cv::Mat tag = db::vision::fourier_tag_render(0xD2, 120);
	tag.copyTo(frame(cv::Rect(150, 60, 120, 120)));
	cv::Mat noise(frame.size(), CV_8UC1);
	rng.fill(noise, cv::RNG::NORMAL, 0, 3);
	cv::add(frame, noise, frame);
	return frame;
}

void BM_FourierTagDecode(benchmark::State &state)
{
	cv::setNumThreads(1); // the goal is for one core
	const cv::Mat frame = bench_frame();
	int decoded = 0;
	for (auto _ : state) {
		std::vector<db::vision::FourierTagDetection> d =
		    db::vision::fourier_tag_detect(frame);
		decoded += !d.empty() && d[0].payload == 0xD2;
		benchmark::DoNotOptimize(d.data());
	}
	if (decoded != int(state.iterations()))
		state.SkipWithError("the tag did not decode to 0xD2 every time");
	state.counters["decodes_per_s"] =
	    benchmark::Counter(double(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_FourierTagDecode)->Unit(benchmark::kMicrosecond);

} // namespace

BENCHMARK_MAIN();
