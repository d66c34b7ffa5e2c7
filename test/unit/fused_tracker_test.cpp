// SPDX-License-Identifier: Apache-2.0
//
// The fused Fourier + colour tracker (vision/fused_tracker.h) on rendered pool sequences with
// known ground truth (db::sim::Renderer, 720 x 480, 15 fps): it follows a kicking diver through
// a fall of the daylight to 30 %; with a same-coloured second diver who does not kick (gliding)
// crossing in front, it stays with the kicking one where the pure colour tracker (boosted) goes
// to the look-alike at least sometimes; bad input never throws.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "../../sim/camera.h"
#include "../../sim/render.h"
#include "../../sim/scene.h"
#include "../../sim/world.h"
#include "../../vision/boosted.h"
#include "../../vision/fused_tracker.h"

using namespace db::vision;
namespace sim = db::sim;

namespace {

constexpr int kFrames = 90; // 6 s at 15 fps

sim::CameraPose pose_at(const sim::CameraModel &cam, double x, double y, double z)
{
	sim::CameraModel c = cam;
	c.mount_pos_m[0] = c.mount_pos_m[1] = c.mount_pos_m[2] = 0;
	sim::BodyState b{};
	b.pos_m[0] = x;
	b.pos_m[1] = y;
	b.pos_m[2] = z;
	b.quat_wxyz[0] = 1; // looking along +x
	return sim::camera_pose(c, b);
}

sim::CameraModel camera()
{
	sim::CameraModel cam;
	std::string err;
	EXPECT_TRUE(sim::camera_load("config/cameras/front-720x480.ini", cam, err)) << err;
	return cam;
}

sim::DiverWaypoint wp(double t, double x, double y, double z)
{
	sim::DiverWaypoint w;
	w.t_s = t;
	w.pos_m[0] = x;
	w.pos_m[1] = y;
	w.pos_m[2] = z;
	return w;
}

struct Sequence {
	std::vector<cv::Mat> frames;
	std::vector<sim::FrameTruth> truth;
};

Sequence render(const sim::Scene &s, uint64_t seed)
{
	const sim::CameraModel cam = camera();
	sim::Renderer r(cam, sim::World(), s, seed);
	Sequence q;
	for (int i = 0; i < kFrames; ++i) {
		cv::Mat img;
		sim::FrameTruth t;
		r.render(i / cam.fps, pose_at(cam, 0, 0, -1.5), img, t);
		q.frames.push_back(img);
		q.truth.push_back(t);
	}
	return q;
}

sim::DiverSpec kicking_diver()
{
	sim::DiverSpec d;
	d.present = true;
	d.path = {wp(0, 4.0, 0.3, -1.7), wp(6, 5.0, -0.3, -1.6)};
	return d;
}

// The middle half of the truth box (the colour trackers learn from the inside, tracker.h).
cv::Rect init_region(const sim::BoxTruth &t)
{
	return cv::Rect(int(t.x_px + 0.25 * t.w_px), int(t.y_px + 0.25 * t.h_px), int(0.5 * t.w_px),
	                int(0.5 * t.h_px));
}

bool correct(const TrackResult &r, const sim::BoxTruth &t, int width)
{
	if (!t.visible || !r.found)
		return false;
	const double cx = t.x_px + 0.5 * t.w_px, cy = t.y_px + 0.5 * t.h_px;
	return std::hypot(r.centre.x - cx, r.centre.y - cy) <= 0.1 * width;
}

// Frames (after the first) where the tracker's centre is within 10 % of the frame width of the
// diver's box centre.
int run(Tracker &tr, const Sequence &q, std::string &err)
{
	if (!tr.init(q.frames[0], init_region(q.truth[0].diver), err))
		return -1;
	int n = 0;
	for (int i = 1; i < kFrames; ++i)
		n += correct(tr.track(q.frames[i]), q.truth[i].diver, q.frames[i].cols);
	return n;
}

FusedTrackerParams params()
{
	FusedTrackerParams p;
	p.fourier.fps = 15;
	return p;
}

} // namespace

TEST(FusedTracker, FollowsKickingDiverThroughLightChange)
{
	sim::Scene s;
	s.diver = kicking_diver();
	s.light = {{0, 1.0}, {1.5, 1.0}, {3.0, 0.3}, {4.5, 0.3}, {6, 1.1}};
	const Sequence q = render(s, 3);
	FusedDiverTracker fu(params());
	std::string err;
	const int n = run(fu, q, err);
	ASSERT_GE(n, 0) << err;
	EXPECT_GE(n, int(0.9 * (kFrames - 1))) << "correct frames of " << kFrames - 1;
}

TEST(FusedTracker, PrefersKickingDiverOverGlidingLookAlike)
{
	sim::Scene s;
	s.diver = kicking_diver();
	sim::DiverSpec twin; // same suit and fins, gliding: no kick
	twin.present = true;
	twin.name = "diver2";
	twin.kick_amplitude_deg = 0;
	twin.path = {wp(0, 3.2, -2.2, -1.7), wp(3, 3.2, 0.2, -1.7), wp(6, 3.2, 2.6, -1.6)};
	s.divers = {twin};
	const Sequence q = render(s, 4);
	std::string err;
	BoostedTracker colour;
	const int nc = run(colour, q, err);
	ASSERT_GE(nc, 0) << err;
	FusedDiverTracker fu(params());
	const int nf = run(fu, q, err);
	ASSERT_GE(nf, 0) << err;
	// The pure colour tracker is taken by the look-alike at least sometimes ...
	EXPECT_LT(nc, kFrames - 1) << "boosted alone was never wrong: the scene does not test the fusion";
	// ... the fusion stays with the kicking diver, and does better.
	EXPECT_GE(nf, nc + 6) << "boosted " << nc << " fused " << nf;
	EXPECT_GE(nf, int(0.7 * (kFrames - 1))) << "boosted " << nc << " fused " << nf;
}

TEST(FusedTracker, BadInputNeverThrows)
{
	FusedDiverTracker fu(params());
	std::string err;
	const cv::Mat empty, grey(480, 720, CV_8UC1, cv::Scalar(90)), tiny(10, 10, CV_8UC3, cv::Scalar(1, 2, 3));
	const cv::Mat frame(480, 720, CV_8UC3, cv::Scalar(120, 90, 30));
	EXPECT_FALSE(fu.track(frame).found); // before init
	EXPECT_FALSE(fu.init(empty, cv::Rect(0, 0, 10, 10), err));
	EXPECT_FALSE(fu.init(grey, cv::Rect(0, 0, 10, 10), err));
	EXPECT_FALSE(fu.init(frame, cv::Rect(700, 470, 50, 50), err)); // outside
	EXPECT_FALSE(fu.init(frame, cv::Rect(), err));
	EXPECT_FALSE(err.empty());
	// A real target, then garbage frames.
	sim::Scene s;
	s.diver = kicking_diver();
	sim::Renderer r(camera(), sim::World(), s, 5);
	cv::Mat img;
	sim::FrameTruth t;
	r.render(0, pose_at(camera(), 0, 0, -1.5), img, t);
	ASSERT_TRUE(fu.init(img, init_region(t.diver), err)) << err;
	EXPECT_NO_THROW({
		EXPECT_FALSE(fu.track(empty).found);
		EXPECT_FALSE(fu.track(grey).found);
		EXPECT_FALSE(fu.track(tiny).found);
		for (int i = 0; i < 20; ++i)
			fu.track(i % 2 ? frame : img);
		const cv::Mat black(480, 720, CV_8UC3, cv::Scalar(0, 0, 0));
		for (int i = 0; i < 20; ++i)
			fu.track(black);
	});
	const TrackResult res = fu.track(img);
	EXPECT_TRUE(std::isfinite(res.centre.x) && std::isfinite(res.centre.y));
	EXPECT_GE(res.confidence, 0.0);
	EXPECT_LE(res.confidence, 1.0);
}
