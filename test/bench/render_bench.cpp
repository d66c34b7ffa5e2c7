// SPDX-License-Identifier: Apache-2.0
//
// The simulator's camera: one rendered frame in the pool with the diver and a card in view
// (default optics, noise, vignetting, caustics), at 720 x 480 and 1024 x 768, and at 720 x 480
// while the robot turns (motion blur).  The sim's real-time goal needs about 8 ms or less for a
// 720 x 480 frame (docs/performance.md).  tools/run-bench.sh turns the results into JSON lines.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>
#include <string>

#include "../../sim/camera.h"
#include "../../sim/render.h"

namespace {

db::sim::Scene pool_scene()
{
	db::sim::Scene s;
	s.diver.present = true;
	db::sim::DiverWaypoint a, b;
	a.t_s = 0;
	a.pos_m[0] = 3.5;
	a.pos_m[1] = 1.0;
	a.pos_m[2] = -1.5;
	b = a;
	b.t_s = 1000;
	b.pos_m[1] = -1.0;
	a.yaw_deg = b.yaw_deg = 200; // turned toward the robot, card in view
	s.diver.path = {a, b};
	db::sim::CardShow c;
	c.duration_s = 1e6;
	c.id = 5;
	s.cards.push_back(c);
	db::sim::Target t;
	t.name = "buoy";
	t.pos_m[0] = 6;
	t.pos_m[1] = -1.5;
	t.pos_m[2] = -1.0;
	s.targets.push_back(t);
	return s;
}

void render_loop(benchmark::State &state, const char *camera_file, double yaw_rate_rad_s)
{
	db::sim::CameraModel cam;
	std::string err;
	if (!db::sim::camera_load(camera_file, cam, err)) {
		state.SkipWithError(err.c_str());
		return;
	}
	const db::sim::World world; // the pool
	db::sim::Renderer r(cam, world, pool_scene(), 1);
	db::sim::BodyState b{};
	b.pos_m[0] = 0;
	b.pos_m[2] = -1.5;
	b.quat_wxyz[0] = 1;
	b.omega_body_rad_s[2] = yaw_rate_rad_s;
	const db::sim::CameraPose pose = db::sim::camera_pose(cam, b);
	cv::Mat img;
	db::sim::FrameTruth truth;
	double t = 0;
	r.render(t, pose, img, truth); // first frame: allocations
	for (auto _ : state) {
		t += 1 / cam.fps;
		r.render(t, pose, img, truth);
		benchmark::DoNotOptimize(img.data);
	}
	if (!truth.diver.visible || truth.markers.empty() || !truth.markers[0].visible)
		state.SkipWithError("the diver and the card are not in view");
	state.SetItemsProcessed(state.iterations());
}

void BM_Render720x480(benchmark::State &state)
{
	render_loop(state, "config/cameras/front-720x480.ini", 0);
}
BENCHMARK(BM_Render720x480)->Unit(benchmark::kMillisecond);

void BM_Render1024x768(benchmark::State &state)
{
	render_loop(state, "config/cameras/front-1024x768.ini", 0);
}
BENCHMARK(BM_Render1024x768)->Unit(benchmark::kMillisecond);

// Turning at 1 rad/s: about 3.6 px of blur over the 8 ms exposure.
void BM_Render720x480Turning(benchmark::State &state)
{
	render_loop(state, "config/cameras/front-720x480.ini", 1.0);
}
BENCHMARK(BM_Render720x480Turning)->Unit(benchmark::kMillisecond);

} // namespace

BENCHMARK_MAIN();
