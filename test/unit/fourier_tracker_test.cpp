// SPDX-License-Identifier: Apache-2.0
//
// The Fourier diver detector and tracker (vision/fourier_tracker.h, thesis §4.2, §9.2) against
// rendered pool sequences with known ground truth (db::sim::Renderer, 720 x 480, 15 fps): a diver
// flutter-kicking at 1.5 Hz while swimming away is found, the same diver gliding (no kick) is not,
// nor is the tiled floor with its lane lines passing under a moving camera (thesis Fig. 9.7);
// two divers at once on synthetic frames (two oscillating patches; clearly not the renderer);
// the per-frame work does not grow with λ (an operation count); bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "../../sim/camera.h"
#include "../../sim/render.h"
#include "../../sim/scene.h"
#include "../../sim/world.h"
#include "../../vision/fourier_tracker.h"

using namespace db::vision;
namespace sim = db::sim;

namespace {

constexpr int kFrames = 75; // 5 s at 15 fps
constexpr int kWarm = 15;   // λ: no detection before

// The camera at (x, y, z), heading yaw, pitched down by pitch (rad), optical centre at the body
// origin.
sim::CameraPose pose_at(const sim::CameraModel &cam, double x, double y, double z, double yaw,
                        double pitch)
{
	sim::CameraModel c = cam;
	c.mount_pos_m[0] = c.mount_pos_m[1] = c.mount_pos_m[2] = 0;
	sim::BodyState b{};
	b.pos_m[0] = x;
	b.pos_m[1] = y;
	b.pos_m[2] = z;
	const double cy = std::cos(yaw / 2), sy = std::sin(yaw / 2), cp = std::cos(pitch / 2),
	             sp = std::sin(pitch / 2);
	b.quat_wxyz[0] = cy * cp; // qz(yaw) * qy(pitch)
	b.quat_wxyz[1] = -sy * sp;
	b.quat_wxyz[2] = cy * sp;
	b.quat_wxyz[3] = sy * cp;
	return sim::camera_pose(c, b);
}

sim::CameraModel camera()
{
	sim::CameraModel cam;
	std::string err;
	EXPECT_TRUE(sim::camera_load("config/cameras/front-720x480.ini", cam, err)) << err;
	return cam;
}

struct Sequence {
	std::vector<cv::Mat> frames;
	std::vector<sim::FrameTruth> truth;
};

// kFrames of scene s seen from a still camera 1.5 m deep, level, looking along +x.
Sequence render_still(const sim::CameraModel &cam, const sim::Scene &s, unsigned seed)
{
	sim::Renderer r(cam, sim::World(), s, seed);
	Sequence q;
	for (int i = 0; i < kFrames; ++i) {
		cv::Mat img;
		sim::FrameTruth t;
		r.render(i / cam.fps, pose_at(cam, 0, 0, -1.5, 0, 0), img, t);
		q.frames.push_back(img);
		q.truth.push_back(t);
	}
	return q;
}

// A diver 3 m ahead (chest 0.3 m left, 0.1 m below the camera) swimming straight away at
// 0.2 m/s, seen from behind: her fins face the camera.  kick_deg 0 = gliding, same path.
Sequence swim_away(double kick_deg, double start_m = 3.0)
{
	const sim::CameraModel cam = camera();
	sim::Scene s;
	s.diver.present = true;
	s.diver.kick_amplitude_deg = kick_deg;
	sim::DiverWaypoint a, b;
	a.pos_m[0] = start_m;
	a.pos_m[1] = 0.3;
	a.pos_m[2] = -1.6;
	b = a;
	b.t_s = 10;
	b.pos_m[0] = start_m + 2;
	s.diver.path = {a, b};
	return render_still(cam, s, 1);
}

// No diver: the camera 0.8 m deep, pitched 57° down at the tiled floor, moving sideways across
// the lanes at speed_m_s (the tiles' grout lines pass at speed / 0.25 m, 1-4 Hz).
Sequence over_lanes(double speed_m_s)
{
	const sim::CameraModel cam = camera();
	sim::Scene s;
	sim::Renderer r(cam, sim::World(), s, 2);
	Sequence q;
	for (int i = 0; i < kFrames; ++i) {
		cv::Mat img;
		sim::FrameTruth t;
		const double ts = i / cam.fps;
		r.render(ts, pose_at(cam, 0, -2 + speed_m_s * ts, -0.8, 0, 1.0), img, t);
		q.frames.push_back(img);
		q.truth.push_back(t);
	}
	return q;
}

const Sequence &kicking()
{
	static const Sequence q = swim_away(25);
	return q;
}

// The detection's centre lies in the truth box grown by one box (40 x 32) each side.
bool near_truth(const cv::Point2f &c, const sim::BoxTruth &t)
{
	return t.visible && c.x >= t.x_px - 40 && c.x <= t.x_px + t.w_px + 40 && c.y >= t.y_px - 32 &&
	       c.y <= t.y_px + t.h_px + 32;
}

// Synthetic frames (NOT the renderer, which draws one diver): textured grey-green 'water' with
// sensor noise and Gaussian blobs (σ = half_px / √2) whose brightness oscillates, A sin(2π f t),
// each a 'diver'.
struct Patch {
	cv::Point centre;
	int half_px;
	double hz, amplitude;
};
cv::Mat synthetic(int i, const std::vector<Patch> &patches, cv::RNG &rng, const cv::Mat &texture)
{
	cv::Mat f = texture.clone();
	for (const Patch &p : patches) {
		const double v = p.amplitude * std::sin(2 * M_PI * p.hz * i / 15.0);
		const int r = 2 * p.half_px;
		for (int y = std::max(0, p.centre.y - r); y < std::min(f.rows, p.centre.y + r); ++y)
			for (int x = std::max(0, p.centre.x - r); x < std::min(f.cols, p.centre.x + r); ++x) {
				const double d2 = double(x - p.centre.x) * (x - p.centre.x) +
				                  double(y - p.centre.y) * (y - p.centre.y);
				const float g = float(v * std::exp(-d2 / (p.half_px * p.half_px)));
				f.at<cv::Vec3f>(y, x) += cv::Vec3f(g, g, g);
			}
	}
	cv::Mat noise(f.size(), CV_32FC3);
	rng.fill(noise, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(3));
	f += noise;
	cv::Mat out;
	f.convertTo(out, CV_8UC3);
	return out;
}

cv::Mat water_texture(unsigned seed)
{
	std::mt19937 g(seed);
	std::uniform_real_distribution<float> u(-25, 25);
	cv::Mat small(12, 18, CV_32FC3);
	for (int y = 0; y < small.rows; ++y)
		for (int x = 0; x < small.cols; ++x)
			small.at<cv::Vec3f>(y, x) = cv::Vec3f(140 + u(g), 120 + u(g), 60 + u(g) / 2);
	cv::Mat t;
	cv::resize(small, t, cv::Size(720, 480), 0, 0, cv::INTER_CUBIC);
	return t;
}

} // namespace

// (1) A kicking diver is found: the best detection's centre within one box of her truth box in
// at least 90 % of the frames after the λ-frame warm-up (measured: 61 of 61).
TEST(FourierDetector, FindsKickingDiver)
{
	const Sequence &q = kicking();
	FourierDetector det;
	int after = 0, hits = 0;
	for (int i = 0; i < kFrames; ++i) {
		ASSERT_EQ(det.process(q.frames[i]), 0);
		if (i < kWarm - 1) {
			EXPECT_TRUE(det.detections().empty()) << "frame " << i << " is in the warm-up";
			continue;
		}
		++after;
		if (!det.detections().empty() && near_truth(det.detections()[0].centre, q.truth[i].diver))
			++hits;
	}
	EXPECT_GE(hits, 0.9 * after) << hits << " of " << after;
	ASSERT_FALSE(det.detections().empty());
	const FourierDetection &d = det.detections()[0];
	EXPECT_GT(d.amplitude, 5) << "grey levels";
	EXPECT_GE(d.extent_boxes, 4);
	EXPECT_GT(d.score, 0.5);
	// The spectrum of the best trajectory peaks in the 1-2 Hz band.
	FourierSpectrum sp;
	const int col = int((d.centre.x - det.box_rect(0, 0).x) / 40), row = int((d.centre.y - det.box_rect(0, 0).y) / 32);
	ASSERT_TRUE(det.spectrum(col, row, d.direction, sp));
	int peak = 0;
	for (int k = 1; k < sp.n; ++k)
		if (sp.amplitude[k] > sp.amplitude[peak])
			peak = k;
	EXPECT_GE(sp.hz[peak], 1.0);
	EXPECT_LE(sp.hz[peak], 2.0);
	EXPECT_EQ(sp.samples, 15);
}

// (2) The same diver on the same path gliding (no kick): no detection in any frame (allowing
// one), though she moves through the boxes as much as the kicking one.
TEST(FourierDetector, IgnoresGlidingDiver)
{
	const Sequence q = swim_away(0);
	FourierDetector det;
	int with = 0;
	for (int i = 0; i < kFrames; ++i) {
		ASSERT_EQ(det.process(q.frames[i]), 0);
		with += !det.detections().empty();
	}
	EXPECT_LE(with, 1) << "frames with a detection";
}

// (3) Thesis Fig. 9.7: the pool floor passing under a moving camera (tiles 0.25 m, dark lane
// lines every 2.5 m) is not a diver, at three speeds.  Not vacuous: without the scene-level
// threshold (scene_factor 0) the same frames do give detections.
TEST(FourierDetector, IgnoresLaneLinesUnderAMovingCamera)
{
	for (double v : {0.25, 0.6, 1.0}) {
		const Sequence q = over_lanes(v);
		FourierDetector det;
		FourierParams loose;
		loose.scene_factor = 0;
		FourierDetector naive(loose);
		int with = 0, naive_with = 0;
		for (int i = 0; i < kFrames; ++i) {
			ASSERT_EQ(det.process(q.frames[i]), 0);
			ASSERT_EQ(naive.process(q.frames[i]), 0);
			with += !det.detections().empty();
			naive_with += !naive.detections().empty();
		}
		EXPECT_LE(with, 1) << "camera at " << v << " m/s: frames with a detection";
		if (v == 0.6) {
			EXPECT_GT(naive_with, 10) << "the floor should flicker in the kick band at 0.6 m/s";
		}
	}
}

// (4) Several divers, on SYNTHETIC frames (the renderer draws one diver): two blobs
// oscillating at 1.5 and 1.8 Hz far apart are both reported, each within one box of its centre,
// in 90 % of the frames after warm-up; a third flickering at 5 Hz (out of the kick band) is not.
TEST(FourierDetector, ReportsTwoDiversSyntheticPatches)
{
	const std::vector<Patch> patches = {{{180, 160}, 40, 1.5, 30},
	                                    {{540, 330}, 40, 1.8, 20},
	                                    {{540, 120}, 40, 5.0, 30}};
	const cv::Mat tex = water_texture(5);
	cv::RNG rng(11);
	FourierDetector det;
	int after = 0, both = 0, wrong = 0;
	for (int i = 0; i < kFrames; ++i) {
		ASSERT_EQ(det.process(synthetic(i, patches, rng, tex)), 0);
		if (i < kWarm - 1)
			continue;
		++after;
		bool found[2] = {false, false};
		for (const FourierDetection &d : det.detections()) {
			bool matched = false;
			for (int k = 0; k < 2; ++k)
				if (std::abs(d.centre.x - patches[k].centre.x) <= 40 &&
				    std::abs(d.centre.y - patches[k].centre.y) <= 32)
					found[k] = matched = true;
			wrong += !matched;
		}
		both += found[0] && found[1];
	}
	EXPECT_GE(both, 0.9 * after) << both << " of " << after;
	EXPECT_LE(wrong, 2) << "detections on neither oscillating patch";
}

// (5) Incremental: the work per frame after the luminance pass, counted where it is done, is
// the same for λ = 8, 15 and 30 (a direct windowed DFT would grow 4x), on the same frames.
TEST(FourierDetector, PerFrameCostDoesNotGrowWithRunLength)
{
	const std::vector<Patch> patches = {{{300, 200}, 40, 1.5, 25}};
	const cv::Mat tex = water_texture(6);
	std::vector<uint64_t> ops;
	for (int lam : {8, 15, 30}) {
		FourierParams p;
		p.run_length = lam;
		p.min_amplitude = 1e9; // every box is rejected at its first test: only the recursion counts
		FourierDetector det(p);
		cv::RNG rng(1);
		uint64_t last = 0;
		for (int i = 0; i < 40; ++i) {
			ASSERT_EQ(det.process(synthetic(i, patches, rng, tex)), 0);
			last = det.last_ops();
		}
		ops.push_back(last);
	}
	EXPECT_EQ(ops[0], ops[1]);
	EXPECT_EQ(ops[1], ops[2]);
	// 18 x 15 boxes, 17 trajectories, (1 + 8 frequencies) recursions each, and at most 3 band
	// amplitudes per full-window trajectory (plus the at-rest ones once more for the scene level).
	const uint64_t boxes = 18 * 15, rec = boxes * 17 * 9;
	EXPECT_GE(ops[0], rec);
	EXPECT_LE(ops[0], rec + boxes * 18 * 3);
}

// (6) The Tracker "fourier": no region (cv::Rect()), the UKF starts at the strongest detection
// and follows the diver: found in 85 % of the frames from λ + 2 on, the centre within one box of
// the truth box; the distance from the kick-band amplitude within 35 % of the truth.
TEST(FourierTracker, FollowsKickingDiverWithoutARegion)
{
	const Sequence &q = kicking();
	FourierTracker tr;
	std::string err;
	ASSERT_TRUE(tr.init(q.frames[0], cv::Rect(), err)) << err;
	EXPECT_STREQ(tr.name(), "fourier");
	int after = 0, ok = 0;
	double worst_dist = 0;
	for (int i = 1; i < kFrames; ++i) {
		const TrackResult r = tr.track(q.frames[i]);
		if (i < kWarm - 1) {
			EXPECT_FALSE(r.found) << "frame " << i;
			continue;
		}
		if (i < kWarm + 2)
			continue;
		++after;
		if (r.found && near_truth(r.centre, q.truth[i].diver))
			++ok;
		if (tr.distance_m() > 0)
			worst_dist = std::max(worst_dist, std::abs(tr.distance_m() - q.truth[i].diver.distance_m) /
			                                      q.truth[i].diver.distance_m);
		EXPECT_GE(r.confidence, 0);
		EXPECT_LE(r.confidence, 1);
	}
	EXPECT_GE(ok, 0.85 * after) << ok << " of " << after;
	EXPECT_GT(tr.distance_m(), 0);
	EXPECT_LT(worst_dist, 0.35) << "relative distance error";
	EXPECT_GT(tr.ukf_iterations(), 10);
}

// (7) A prior region picks the diver: two synthetic 'divers', the stronger at the top left; a
// region on the weaker one makes the tracker follow that one.
TEST(FourierTracker, RegionIsAPrior)
{
	const std::vector<Patch> patches = {{{180, 160}, 40, 1.5, 40}, {{540, 330}, 40, 1.4, 15}};
	const cv::Mat tex = water_texture(9);
	for (int use_region = 0; use_region < 2; ++use_region) {
		cv::RNG rng(4);
		FourierTracker tr;
		std::string err;
		const cv::Rect region = use_region ? cv::Rect(500, 290, 80, 80) : cv::Rect();
		ASSERT_TRUE(tr.init(synthetic(0, patches, rng, tex), region, err)) << err;
		TrackResult r;
		for (int i = 1; i < 40; ++i)
			r = tr.track(synthetic(i, patches, rng, tex));
		ASSERT_TRUE(r.found);
		const Patch &want = patches[use_region ? 1 : 0];
		EXPECT_LT(std::abs(r.centre.x - want.centre.x), 40) << "region " << use_region;
		EXPECT_LT(std::abs(r.centre.y - want.centre.y), 32) << "region " << use_region;
	}
}

// (8) Bad input never throws or crashes; the detector rejects what it cannot use.
TEST(FourierTracker, BadInput)
{
	FourierTracker tr;
	std::string err;
	const cv::Mat good(480, 720, CV_8UC3, cv::Scalar(120, 100, 50));
	EXPECT_FALSE(tr.track(good).found) << "before init";
	EXPECT_FALSE(tr.init(cv::Mat(), cv::Rect(), err));
	EXPECT_FALSE(err.empty());
	EXPECT_FALSE(tr.init(cv::Mat(480, 720, CV_8UC1, cv::Scalar(9)), cv::Rect(), err));
	EXPECT_FALSE(tr.init(cv::Mat(480, 720, CV_32FC3), cv::Rect(), err));
	EXPECT_FALSE(tr.init(cv::Mat(50, 60, CV_8UC3), cv::Rect(), err)) << "smaller than 3 x 3 boxes";
	EXPECT_FALSE(tr.init(good, cv::Rect(700, 10, 50, 50), err)) << "region outside";
	ASSERT_TRUE(tr.init(good, cv::Rect(10, 10, 50, 50), err)) << err;
	EXPECT_FALSE(tr.track(cv::Mat()).found);
	EXPECT_FALSE(tr.track(cv::Mat(480, 720, CV_8UC1)).found);
	EXPECT_FALSE(tr.track(cv::Mat(20, 20, CV_8UC3)).found);
	// Size changes restart the history; odd sizes, saturated and black frames are fine.
	for (const cv::Mat &m : {cv::Mat(481, 723, CV_8UC3, cv::Scalar::all(255)),
	                         cv::Mat(97, 121, CV_8UC3, cv::Scalar::all(0)), good})
		for (int i = 0; i < 20; ++i)
			EXPECT_FALSE(tr.track(m).found);
	// A view into a larger image (non-contiguous rows).
	cv::Mat big(600, 900, CV_8UC3, cv::Scalar(1, 2, 3));
	for (int i = 0; i < 20; ++i)
		EXPECT_FALSE(tr.track(big(cv::Rect(33, 17, 720, 480))).found);

	FourierDetector det;
	FourierParams p;
	p.run_length = 2;
	EXPECT_FALSE(det.set_params(p, err));
	p = FourierParams();
	p.band_hi_hz = 9; // above Nyquist at 15 fps
	EXPECT_FALSE(det.set_params(p, err));
	p = FourierParams();
	p.reference = {1, 2, 3};
	EXPECT_FALSE(det.set_params(p, err)) << "reference of the wrong length";
	EXPECT_EQ(det.params().run_length, 15) << "a refused set keeps the old parameters";
	p = FourierParams();
	p.fps = 30;
	p.run_length = 30;
	EXPECT_TRUE(det.set_params(p, err)) << err;
	EXPECT_EQ(det.process(cv::Mat()), -EINVAL);
	EXPECT_EQ(det.process(cv::Mat(40, 40, CV_8UC3)), -ERANGE);
	EXPECT_EQ(FourierDetector::default_reference().size(), 8u);
}

// (9) Vehicle motion: a textured scene panned by a known shift per frame is measured to within
// 0.75 px (a tenth of an 8 px cell; the 3 x 3 centroid is biased toward whole cells), with the right sign (scene moving left and down), and the stabilised grid follows it.
TEST(FourierDetector, MeasuresTheScenesShift)
{
	cv::Mat big(600, 900, CV_8UC3);
	cv::RNG rng(3);
	rng.fill(big, cv::RNG::UNIFORM, 0, 255);
	cv::GaussianBlur(big, big, cv::Size(0, 0), 6);
	cv::normalize(big, big, 0, 255, cv::NORM_MINMAX);
	FourierParams p;
	p.stabilise = true;
	FourierDetector det(p);
	const int x00 = 60, y00 = 60;
	for (int i = 0; i < 8; ++i) {
		ASSERT_EQ(det.process(big(cv::Rect(x00 + 7 * i, y00 - 3 * i, 720, 480)).clone()), 0);
		if (i == 0)
			continue;
		EXPECT_NEAR(det.last_shift_px().x, -7, 0.75) << "frame " << i;
		EXPECT_NEAR(det.last_shift_px().y, 3, 0.75) << "frame " << i;
		EXPECT_GT(det.last_shift_response(), 0.5);
	}
	// The grid is one box narrower and lower, to leave it room to follow.
	EXPECT_EQ(det.grid_cols(), 17);
	EXPECT_EQ(det.grid_rows(), 14);
	FourierDetector still;
	ASSERT_EQ(still.process(big(cv::Rect(0, 0, 720, 480)).clone()), 0);
	EXPECT_EQ(still.grid_cols(), 18) << "stabilise is off by default";
	EXPECT_EQ(still.last_shift_px().x, 0);
}

// (10) A region is the diver until the detector can see anything: reported as found, at the
// region, with the low prior confidence, during the λ-frame warm-up; without a region not.
TEST(FourierTracker, ReportsTheRegionDuringWarmUp)
{
	const Sequence &q = kicking();
	const sim::BoxTruth &t0 = q.truth[0].diver;
	ASSERT_TRUE(t0.visible);
	const cv::Rect region(int(t0.x_px), int(t0.y_px), int(t0.w_px), int(t0.h_px));
	FourierTracker tr, none;
	std::string err;
	ASSERT_TRUE(tr.init(q.frames[0], region, err)) << err;
	ASSERT_TRUE(none.init(q.frames[0], cv::Rect(), err)) << err;
	for (int i = 1; i < kWarm - 1; ++i) {
		const TrackResult r = tr.track(q.frames[i]);
		EXPECT_TRUE(r.found) << "frame " << i;
		EXPECT_NEAR(r.centre.x, region.x + region.width / 2.0, 1);
		EXPECT_NEAR(r.centre.y, region.y + region.height / 2.0, 1);
		EXPECT_LE(r.confidence, FourierTrackerParams().prior_confidence);
		EXPECT_FALSE(none.track(q.frames[i]).found) << "frame " << i;
	}
}

namespace {

// A diver 4 m ahead swimming across the view from left to right at 0.3 m/s, kicking at 1.5 Hz,
// facing her direction of travel: seen side-on, her fins are half her length (~0.9 m, ~100 px)
// behind the centre of her box.  The camera is still.
Sequence side_on()
{
	const sim::CameraModel cam = camera();
	sim::Scene s;
	s.diver.present = true;
	sim::DiverWaypoint a, b;
	a.pos_m[0] = 4.0;
	a.pos_m[1] = 0.9;
	a.pos_m[2] = -1.6;
	b = a;
	b.t_s = 10;
	b.pos_m[1] = 0.9 - 3.0;
	s.diver.path = {a, b};
	return render_still(cam, s, 3);
}

double centre_error(const cv::Point2f &c, const sim::BoxTruth &t)
{
	return std::hypot(c.x - (t.x_px + t.w_px / 2), c.y - (t.y_px + t.h_px / 2));
}

} // namespace

// (11) The body, not the fins (body_extent): a diver seen side-on, the tracker started on her
// truth box.  From λ + 2 on, the reported centre is within 36 px (5 % of the frame width, half
// the evaluation's tolerance) of her box's centre in at least 80 % of the frames, while the kick
// detection nearest her (her fins) is on average more than 40 px from it, and the reported
// centre's mean error is under 0.6 x the fins' (measured: 57 of 58 frames; 22 px against 52 px).
TEST(FourierTracker, ReportsTheBodyOfASideOnDiver)
{
	const Sequence q = side_on();
	const sim::BoxTruth &t0 = q.truth[0].diver;
	ASSERT_TRUE(t0.visible);
	FourierTracker tr;
	std::string err;
	ASSERT_TRUE(tr.init(q.frames[0], cv::Rect(int(t0.x_px), int(t0.y_px), int(t0.w_px), int(t0.h_px)), err)) << err;
	int after = 0, ok = 0, with_det = 0;
	double fins_err = 0, body_err = 0;
	for (int i = 1; i < kFrames; ++i) {
		const TrackResult r = tr.track(q.frames[i]);
		if (i < kWarm + 2 || !q.truth[i].diver.visible)
			continue;
		++after;
		const double e = centre_error(r.centre, q.truth[i].diver);
		body_err += e;
		ok += r.found && e <= 36;
		double best = 1e9;
		for (const FourierDetection &d : tr.detections())
			best = std::min(best, centre_error(d.centre, q.truth[i].diver));
		if (best < 1e9) {
			fins_err += best;
			++with_det;
		}
	}
	ASSERT_GT(after, 40);
	EXPECT_GE(ok, 0.8 * after) << ok << " of " << after << " within 36 px; mean error "
	                           << body_err / after << " px";
	ASSERT_GT(with_det, 0.5 * after);
	EXPECT_GT(fins_err / with_det, 40) << "the kick (fins) should lie well behind her centre";
	EXPECT_LT(body_err / after, 0.6 * fins_err / with_det) << "mean error, reported against fins";
}

// (12) The tracker's detector runs with stabilise and scene_factor 3, which sees the floor's
// parallax under a translating camera (Fig. 9.7's frames) as kicks; the tracker, given no
// region, does not take them up: no compact body lies beside them.  Found in at most 1 of the
// 75 frames at each speed; not vacuous: its detector does report the floor at 0.6 m/s.
TEST(FourierTracker, IgnoresLaneLinesUnderAMovingCamera)
{
	for (double v : {0.25, 0.6, 1.0}) {
		const Sequence q = over_lanes(v);
		FourierTracker tr;
		std::string err;
		ASSERT_TRUE(tr.init(q.frames[0], cv::Rect(), err)) << err;
		int found = 0, detected = 0;
		for (int i = 1; i < kFrames; ++i) {
			found += tr.track(q.frames[i]).found;
			detected += !tr.detections().empty();
		}
		EXPECT_LE(found, 1) << "camera at " << v << " m/s: frames found";
		if (v == 0.6) {
			EXPECT_GT(detected, 10) << "the tracker's detector should see the floor at 0.6 m/s";
		}
	}
}


// (13) Sun glints (scene_rows), on SYNTHETIC frames: the top 40 % of the view is covered with
// small blobs flickering at 1.3-1.5 Hz in random phases (the surface-glare sequence's glints),
// and a 'diver' below them oscillates at 1.5 Hz with less amplitude.  With the tracker's
// detector settings (the scene level of the box's own rows +- 2) she is the best detection
// within one box in at least 80 % of the frames after the warm-up; with the level of the whole
// grid (scene_rows 0) the glare hides her (under 20 %): the test is not vacuous.
TEST(FourierDetector, SceneLevelOfItsOwnRowsFindsADiverBelowTheGlare)
{
	const cv::Mat tex = water_texture(12);
	std::mt19937 g(7);
	std::uniform_real_distribution<double> u(0, 1);
	struct Glint {
		cv::Point c;
		double hz, phase;
	};
	std::vector<Glint> glints;
	for (int y = 16; y < 192; y += 24)
		for (int x = 16; x < 720; x += 30)
			glints.push_back({{x + int(8 * u(g)), y + int(6 * u(g))}, 1.3 + 0.2 * u(g), 2 * M_PI * u(g)});
	const cv::Point diver(360, 330);
	FourierParams rows = fourier_tracker_detector_params(), global = rows;
	global.scene_rows = 0;
	FourierDetector by_rows(rows), by_grid(global);
	cv::RNG rng(21);
	int after = 0, hit_rows = 0, hit_grid = 0;
	for (int i = 0; i < kFrames; ++i) {
		cv::Mat f = tex.clone();
		auto blob = [&](cv::Point c, int half, double v) {
			for (int y = std::max(0, c.y - 2 * half); y < std::min(f.rows, c.y + 2 * half); ++y)
				for (int x = std::max(0, c.x - 2 * half); x < std::min(f.cols, c.x + 2 * half); ++x) {
					const double d2 = double(x - c.x) * (x - c.x) + double(y - c.y) * (y - c.y);
					const float w = float(v * std::exp(-d2 / (half * half)));
					f.at<cv::Vec3f>(y, x) += cv::Vec3f(w, w, w);
				}
		};
		for (const Glint &gl : glints)
			blob(gl.c, 8, 40 * (0.5 + 0.5 * std::sin(2 * M_PI * gl.hz * i / 15.0 + gl.phase)));
		blob(diver, 40, 6 * std::sin(2 * M_PI * 1.5 * i / 15.0));
		cv::Mat noise(f.size(), CV_32FC3);
		rng.fill(noise, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(3));
		f += noise;
		cv::Mat frame;
		f.convertTo(frame, CV_8UC3);
		ASSERT_EQ(by_rows.process(frame), 0);
		ASSERT_EQ(by_grid.process(frame), 0);
		if (i < kWarm - 1)
			continue;
		++after;
		auto on_her = [&](const FourierDetector &d) {
			return !d.detections().empty() && std::abs(d.detections()[0].centre.x - diver.x) <= 40 &&
			       std::abs(d.detections()[0].centre.y - diver.y) <= 32;
		};
		hit_rows += on_her(by_rows);
		hit_grid += on_her(by_grid);
	}
	EXPECT_GE(hit_rows, 0.8 * after) << hit_rows << " of " << after << " with the rows' level";
	EXPECT_LT(hit_grid, 0.2 * after) << hit_grid << " of " << after << " with the grid's level";
}
