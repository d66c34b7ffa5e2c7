// SPDX-License-Identifier: Apache-2.0
//
// The boosted spatio-chromatic tracker's speed (docs/boosted-tracker.md, docs/performance.md):
// a model of 100 weak trackers trained here (seed 1, 100 rounds, no early stop) on 1024 x 768
// frames the simulator renders of a diver swimming in the pool, then tracking on 24 other
// rendered frames of the same size, CPU time of the calling thread, OpenCV on one thread.
//
//   tracker.boosted_fps_1024x768   frames per second of track() searching the WHOLE frame
//                                  (goal >= 100); the search-window figure is in the same line
//   tracker.boosted_vs_gray_ratio  per-frame track() time / one cv::cvtColor(BGR2GRAY) of the
//                                  same frame, same run (goal <= 5)
//
// --out-dir DIR: also writes boosted_bench_model.boost and boosted_bench_types.png there.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "../../sim/camera.h"
#include "../../sim/render.h"
#include "../../sim/scene.h"
#include "../../sim/world.h"
#include "../../vision/boosted.h"
#include "../../vision/boosted_model.h"
#include "../../vision/boosted_train.h"

namespace {

using namespace db::vision;

double cpu_s()
{
	timespec ts;
	clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
	return double(ts.tv_sec) + double(ts.tv_nsec) * 1e-9;
}

[[noreturn]] void fail(const std::string &what)
{
	std::fprintf(stderr, "boosted_figures: %s\n", what.c_str());
	std::exit(1);
}

db::sim::Scene diver_scene()
{
	db::sim::Scene s;
	s.diver.present = true;
	db::sim::DiverWaypoint a, b, c;
	a.t_s = 0;
	a.pos_m[0] = 4.0; a.pos_m[1] = 2.0; a.pos_m[2] = -0.8;
	b.t_s = 10;
	b.pos_m[0] = 3.0; b.pos_m[1] = -1.5; b.pos_m[2] = -1.2;
	c.t_s = 20;
	c.pos_m[0] = 6.0; c.pos_m[1] = 0.5; c.pos_m[2] = -0.6;
	s.diver.path = {a, b, c};
	db::sim::Target buoy;
	buoy.name = "buoy";
	buoy.pos_m[0] = 5; buoy.pos_m[1] = 1.5; buoy.pos_m[2] = -1.0;
	s.targets.push_back(buoy);
	return s;
}

db::sim::CameraPose level_pose(const db::sim::CameraModel &cam)
{
	db::sim::BodyState b{};
	b.pos_m[2] = -0.9;
	b.quat_wxyz[0] = 1;
	return db::sim::camera_pose(cam, b);
}

} // namespace

int main(int argc, char **argv)
{
	std::string out_dir;
	for (int i = 1; i < argc; ++i) {
		if (!std::strcmp(argv[i], "--out-dir") && i + 1 < argc)
			out_dir = argv[++i];
		else {
			std::fprintf(stderr, "usage: boosted_figures [--out-dir DIR]\n");
			return 2;
		}
	}
	cv::setNumThreads(1); // CPU time of this thread is the measure, for both sides
	db::sim::CameraModel cam;
	std::string err;
	if (!db::sim::camera_load("config/cameras/front-1024x768.ini", cam, err))
		fail(err + " (run from the repository root)");
	const db::sim::World world;
	const db::sim::Scene scene = diver_scene();
	db::sim::Renderer r(cam, world, scene, 7);
	const db::sim::CameraPose pose = level_pose(cam);

	// Train: 40 frames over the first 20 s.
	BoostTrainParams tp;
	tp.max_rounds = 100;
	tp.min_improvement = -1; // exactly 100 weak trackers
	tp.seed = 1;
	tp.object = "diver";
	BoostTrainer trainer(tp);
	cv::Mat f;
	db::sim::FrameTruth truth;
	for (int i = 0; i < 40; ++i) {
		r.render(0.5 * i, pose, f, truth);
		const auto &d = truth.diver;
		trainer.add_frame(f, cv::Rect2d(d.x_px, d.y_px, d.w_px, d.h_px), d.visible, 64, 64);
	}
	BoostModel model;
	BoostTrainSummary sum;
	const double t_train0 = cpu_s();
	if (trainer.train(model, sum, err))
		fail("training: " + err);
	const double t_train = cpu_s() - t_train0;
	if (model.weak.size() != 100)
		fail("expected 100 weak trackers, got " + std::to_string(model.weak.size()) + " (" +
		     sum.stop_reason + ")");
	if (!out_dir.empty()) {
		if (boost_model_save(model, out_dir + "/boosted_bench_model.boost", err))
			fail(err);
		if (boost_type_report_png(boost_type_report(model), "bench model (100 weak trackers)",
		                          out_dir + "/boosted_bench_types.png", err))
			fail(err);
	}

	// Test frames: 24 others, 0.25 s apart from t = 0.25 s.
	std::vector<cv::Mat> frames;
	std::vector<db::sim::BoxTruth> boxes;
	for (int i = 0; i < 24; ++i) {
		r.render(0.25 + 0.8 * i, pose, f, truth);
		frames.push_back(f.clone());
		boxes.push_back(truth.diver);
	}
	auto run = [&](bool whole, int reps, int &found, int &correct) {
		BoostedParams p;
		p.whole_frame = whole;
		BoostedTracker t(p);
		t.set_model(model);
		const auto &d = boxes[0];
		const cv::Rect start = cv::Rect(cv::Rect2d(d.x_px, d.y_px, d.w_px, d.h_px)) &
		                       cv::Rect(0, 0, cam.width, cam.height);
		std::string e;
		if (!t.init(frames[0], start, e))
			fail("init: " + e);
		found = correct = 0;
		double total = 0;
		for (int k = 0; k < reps; ++k)
			for (size_t i = 0; i < frames.size(); ++i) {
				const double t0 = cpu_s();
				const TrackResult res = t.track(frames[i]);
				total += cpu_s() - t0;
				if (k == 0 && res.found) {
					++found;
					const auto &b = boxes[i];
					const cv::Rect2d g(b.x_px - 0.1 * b.w_px, b.y_px - 0.1 * b.h_px, 1.2 * b.w_px,
					                   1.2 * b.h_px);
					correct += b.visible && g.contains(cv::Point2d(res.centre));
				}
			}
		return total / double(reps * int(frames.size()));
	};
	int found_w = 0, correct_w = 0, found_l = 0, correct_l = 0;
	run(true, 1, found_w, correct_w); // warm-up
	const double whole_s = run(true, 10, found_w, correct_w);
	const double local_s = run(false, 10, found_l, correct_l);
	cv::Mat gray;
	cv::cvtColor(frames[0], gray, cv::COLOR_BGR2GRAY);
	double gray_total = 0;
	const int gray_reps = 40;
	for (int k = 0; k < gray_reps; ++k)
		for (const auto &fr : frames) {
			const double t0 = cpu_s();
			cv::cvtColor(fr, gray, cv::COLOR_BGR2GRAY);
			gray_total += cpu_s() - t0;
		}
	const double gray_s = gray_total / double(gray_reps * int(frames.size()));
	// The cell image alone (resize + normalise + integral), for the record.
	CellImage ci;
	double cells_total = 0;
	for (int k = 0; k < 10; ++k)
		for (const auto &fr : frames) {
			const double t0 = cpu_s();
			boost_cell_image(fr, model.cells_across, model.min_sum, ci);
			cells_total += cpu_s() - t0;
		}
	const double cells_s = cells_total / double(10 * int(frames.size()));

	std::printf("{\"name\": \"tracker.boosted_fps_1024x768\", \"value\": %.1f, \"unit\": \"fps\", "
	            "\"mode\": \"whole frame\", \"goal\": 100, \"ms_per_frame\": %.3f, "
	            "\"window_fps\": %.1f, \"window_ms_per_frame\": %.3f, \"cell_image_ms\": %.3f, "
	            "\"weak_trackers\": %zu, \"cell_px\": %d, \"frames\": %zu, \"found\": %d, "
	            "\"correct_10pct\": %d, \"window_correct_10pct\": %d, \"train_cpu_s\": %.2f, "
	            "\"train_error\": %.4f}\n",
	            1.0 / whole_s, whole_s * 1e3, 1.0 / local_s, local_s * 1e3, cells_s * 1e3,
	            model.weak.size(), ci.cell_px, frames.size(), found_w, correct_w, correct_l, t_train,
	            sum.training_error);
	std::printf("{\"name\": \"tracker.boosted_vs_gray_ratio\", \"value\": %.2f, \"unit\": \"x\", "
	            "\"baseline\": %.4f, \"baseline_unit\": \"ms\", \"ratio\": %.2f, \"goal\": 5, "
	            "\"boosted_ms\": %.4f, \"window_ratio\": %.2f, "
	            "\"baseline_name\": \"cv::cvtColor BGR2GRAY, 1024x768, one thread\"}\n",
	            whole_s / gray_s, gray_s * 1e3, whole_s / gray_s, whole_s * 1e3, local_s / gray_s);
	return 0;
}
