// SPDX-License-Identifier: Apache-2.0
//
// The trackers against rendered sequences with known ground truth: an orange-red ellipse (the
// diver's fins, say) moving on a textured, noisy blue-green 'water' background that darkens over
// the sequence, with a yellow distractor in view.  Every backend runs the same suite.
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "../../vision/tracker.h"

using namespace db::vision;

namespace {

constexpr int kW = 320, kH = 240;
constexpr int kFrames = 60;
const cv::Size kAxes(22, 16);                 // the target ellipse's semi-axes, px
const cv::Scalar kTarget(40, 70, 210);        // BGR orange-red
const cv::Scalar kDistractor(40, 200, 220);   // BGR yellow
const cv::Scalar kWater(150, 120, 40);        // BGR blue-green

struct Scene {
	std::mt19937 rng;
	cv::Mat texture; // CV_32FC3, fixed low-frequency variation of the water
	cv::RNG cvrng;   // per-pixel noise, seeded from rng (cv::RNG fills a frame much faster)

	explicit Scene(unsigned seed) : rng(seed), cvrng(rng())
	{
		cv::Mat small(kH / 20, kW / 20, CV_32FC3);
		std::uniform_real_distribution<float> u(-30, 30);
		for (int y = 0; y < small.rows; ++y)
			for (int x = 0; x < small.cols; ++x)
				small.at<cv::Vec3f>(y, x) = cv::Vec3f(u(rng), u(rng), u(rng) / 2);
		cv::resize(small, texture, cv::Size(kW, kH), 0, 0, cv::INTER_CUBIC);
	}

	// target centre, distractor centre (none when x < 0), brightness gain 0..1
	cv::Mat render(cv::Point2f target, cv::Point2f distractor, double gain, double angle_deg)
	{
		cv::Mat f(kH, kW, CV_32FC3, kWater);
		f += texture;
		if (distractor.x >= 0)
			cv::ellipse(f, cv::Point(distractor), cv::Size(18, 14), 0, 0, 360, kDistractor, cv::FILLED,
			            cv::LINE_AA);
		cv::ellipse(f, cv::Point(target), kAxes, angle_deg, 0, 360, kTarget, cv::FILLED, cv::LINE_AA);
		cv::GaussianBlur(f, f, cv::Size(3, 3), 0);
		f *= gain;
		cv::Mat noise(kH, kW, CV_32FC3);
		cvrng.fill(noise, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(6));
		f += noise;
		cv::Mat out;
		f.convertTo(out, CV_8UC3); // saturates
		return out;
	}
};

// The inside of the target at c: what TUNETRACKER's centre box would hold.
cv::Rect inner_region(cv::Point2f c)
{
	const int w = int(kAxes.width * 1.2), h = int(kAxes.height * 1.2);
	return {int(c.x) - w / 2, int(c.y) - h / 2, w, h};
}

// A figure-eight starting in the centre of the view; the distractor crosses the bottom.
cv::Point2f target_at(int i)
{
	const double t = double(i) / (kFrames - 1);
	return {float(160 + 80 * std::sin(2 * CV_PI * t)), float(120 + 40 * std::sin(4 * CV_PI * t))};
}
cv::Point2f distractor_at(int i) { return {float(40 + 240.0 * i / (kFrames - 1)), 210.0f}; }
double gain_at(int i) { return 1.0 - 0.45 * i / (kFrames - 1); } // a cloud, or going deeper

class TrackerSuite : public ::testing::TestWithParam<std::string> {
protected:
	std::unique_ptr<Tracker> make()
	{
		std::string err;
		auto t = tracker_create(GetParam(), err);
		EXPECT_NE(t, nullptr) << err;
		return t;
	}
};

TEST_P(TrackerSuite, FollowsMovingTargetThroughBrightnessChangeAndDistractor)
{
	auto t = make();
	ASSERT_NE(t, nullptr);
	EXPECT_EQ(GetParam(), t->name());
	for (unsigned seed : {1u, 2u, 3u}) {
		Scene s(seed);
		std::string err;
		cv::Mat f0 = s.render(target_at(0), distractor_at(0), gain_at(0), 0);
		ASSERT_TRUE(t->init(f0, inner_region(target_at(0)), err)) << err;
		int good = 0;
		double sum_err = 0, max_err = 0;
		for (int i = 1; i <= kFrames; ++i) {
			const cv::Point2f truth = target_at(i);
			cv::Mat f = s.render(truth, distractor_at(i), gain_at(i), 3.0 * i);
			const TrackResult r = t->track(f);
			const double e = cv::norm(r.centre - truth);
			sum_err += e;
			max_err = std::max(max_err, e);
			if (r.found && e < 0.1 * kW)
				++good;
			EXPECT_GE(r.confidence, 0.0);
			EXPECT_LE(r.confidence, 1.0);
		}
		std::printf("  %-9s seed %u: %d/%d frames within 10%% of width, mean error %.1f px, max %.1f px\n",
		            t->name(), seed, good, kFrames, sum_err / kFrames, max_err);
		EXPECT_GE(good, int(0.9 * kFrames)) << t->name() << " seed " << seed << ": mean error "
		                                     << sum_err / kFrames << " px, max " << max_err << " px";
	}
}

TEST_P(TrackerSuite, LosesTargetThatLeavesTheFrame)
{
	auto t = make();
	ASSERT_NE(t, nullptr);
	Scene s(7);
	std::string err;
	auto pos = [](int i) { return cv::Point2f(160.0f + 10.0f * i, 120.0f); };
	const cv::Point2f d(60, 60); // the distractor stays in view the whole time
	ASSERT_TRUE(t->init(s.render(pos(0), d, 1.0, 0), inner_region(pos(0)), err)) << err;
	// Fully out once x - 22 > 320: from i = 35.
	constexpr int kOut = 35, kGrace = 3;
	for (int i = 1; i < 60; ++i) {
		const TrackResult r = t->track(s.render(pos(i), d, 1.0, 0));
		if (i <= 8) {
			EXPECT_TRUE(r.found) << t->name() << " lost the target at frame " << i;
		}
		if (i >= kOut + kGrace) {
			EXPECT_TRUE(!r.found || r.confidence < 0.3)
			        << t->name() << " frame " << i << ": found at " << r.centre << " conf " << r.confidence;
		}
	}
}

TEST_P(TrackerSuite, RejectsBadInput)
{
	auto t = make();
	ASSERT_NE(t, nullptr);
	std::string err;
	Scene s(3);
	const cv::Mat good = s.render(target_at(0), distractor_at(0), 1.0, 0);
	const cv::Rect region = inner_region(target_at(0));

	// Before init: nothing found, never a crash.
	EXPECT_FALSE(t->track(good).found);

	EXPECT_FALSE(t->init(cv::Mat(), region, err));
	EXPECT_NE(err.find("empty"), std::string::npos) << err;
	cv::Mat grey;
	cv::cvtColor(good, grey, cv::COLOR_BGR2GRAY);
	err.clear();
	EXPECT_FALSE(t->init(grey, region, err));
	EXPECT_NE(err.find("CV_8UC3"), std::string::npos) << err;
	err.clear();
	EXPECT_FALSE(t->init(good, cv::Rect(kW - 5, kH - 5, 20, 20), err));
	EXPECT_NE(err.find("not inside"), std::string::npos) << err;
	err.clear();
	EXPECT_FALSE(t->init(good, cv::Rect(-50, -50, 10, 10), err));
	EXPECT_FALSE(err.empty());
	err.clear();
	EXPECT_FALSE(t->init(good, cv::Rect(100, 100, 0, 10), err));
	EXPECT_NE(err.find("zero-size"), std::string::npos) << err;
	// A grey, dark region has no colour to learn.
	cv::Mat dark(kH, kW, CV_8UC3, cv::Scalar(10, 10, 10));
	err.clear();
	EXPECT_FALSE(t->init(dark, region, err));
	EXPECT_FALSE(err.empty());
	EXPECT_FALSE(t->track(good).found);

	// After a good init, bad frames are not found and do not spoil the model.
	ASSERT_TRUE(t->init(good, region, err)) << err;
	EXPECT_FALSE(t->track(cv::Mat()).found);
	EXPECT_FALSE(t->track(grey).found);
	EXPECT_FALSE(t->track(cv::Mat(kH, kW, CV_32FC3, cv::Scalar::all(0))).found);
	EXPECT_FALSE(t->track(dark).found);
	cv::Mat tiny(4, 4, CV_8UC3, cv::Scalar(40, 70, 210));
	(void)t->track(tiny); // smaller than the window: any answer, no crash
	const TrackResult r = t->track(good);
	EXPECT_TRUE(r.found);
	EXPECT_LT(cv::norm(r.centre - target_at(0)), 0.1 * kW);
}

INSTANTIATE_TEST_SUITE_P(All, TrackerSuite, ::testing::Values("blob", "histogram", "meanshift"),
                         [](const auto &info) { return info.param; });

TEST(TrackerFactory, NamesAndUnknown)
{
	std::string err;
	for (const char *n : {"blob", "histogram", "meanshift"}) {
		auto t = tracker_create(n, err);
		ASSERT_NE(t, nullptr) << n << ": " << err;
		EXPECT_STREQ(n, t->name());
	}
	EXPECT_EQ(tracker_create("kalman", err), nullptr);
	for (const char *n : {"kalman", "blob", "histogram", "meanshift"})
		EXPECT_NE(err.find(n), std::string::npos) << err;
}

} // namespace

// A diver's two fins, kicking in antiphase: two ellipses of one colour above and below a point
// that moves little, swapping sizes as the fins turn.  Joined, the blob's box spans both and its
// centre stays between them; alone, it follows one fin up and down.
TEST(BlobJoin, TwoFinsAreOneTargetWhoseMiddleDoesNotKick)
{
	Scene scene(11);
	const cv::Point2f hip(160, 120);
	auto fins = [&](int i) {
		const double ph = 2 * M_PI * i / 10.0; // 1.5 Hz at 15 fps
		const float up = float(50 + 20 * std::sin(ph)), down = up; // antiphase: apart, then together
		cv::Mat f = scene.render(cv::Point2f(hip.x, hip.y - up), cv::Point2f(-1, -1), 1.0, 0);
		// the second fin, smaller (edge-on) when the first is large
		cv::ellipse(f, cv::Point(cv::Point2f(hip.x + 4, hip.y + down)), cv::Size(14, 10), 0, 0, 360, kTarget,
			    cv::FILLED, cv::LINE_AA);
		return f;
	};
	BlobParams alone, joined;
	joined.join_scale = 10;
	joined.area_adapt = 0.1;
	BlobTracker a(alone), j(joined);
	const cv::Mat f0 = fins(0);
	const cv::Rect on(int(hip.x) - 8, int(hip.y) - 50 - 6, 16, 12); // the inside of the upper fin
	std::string err;
	ASSERT_TRUE(a.init(f0, on, err)) << err;
	ASSERT_TRUE(j.init(f0, on, err)) << err;
	double a_lo = 1e9, a_hi = -1e9, j_lo = 1e9, j_hi = -1e9;
	for (int i = 1; i <= 30; ++i) {
		const cv::Mat f = fins(i);
		const TrackResult ra = a.track(f), rj = j.track(f);
		ASSERT_TRUE(ra.found) << "frame " << i;
		ASSERT_TRUE(rj.found) << "frame " << i << " confidence " << rj.confidence;
		a_lo = std::min(a_lo, double(ra.centre.y)), a_hi = std::max(a_hi, double(ra.centre.y));
		j_lo = std::min(j_lo, double(rj.centre.y)), j_hi = std::max(j_hi, double(rj.centre.y));
		EXPECT_GT(rj.box.height, 60) << "frame " << i << ": the box spans both fins";
		EXPECT_LE(j.part_box().height, 40) << "frame " << i << ": the part is one fin";
		EXPECT_TRUE(rj.box.contains(cv::Point2f(j.part_box().x + 1, j.part_box().y + 1))) << "frame " << i;
	}
	std::printf("  centre y: alone %.0f..%.0f, joined %.0f..%.0f (hip %.0f)\n", a_lo, a_hi, j_lo, j_hi, hip.y);
	EXPECT_GT(a_hi - a_lo, 30) << "one fin kicks up and down";
	EXPECT_LT(j_hi - j_lo, 20) << "the pair's middle hardly moves";
	EXPECT_NEAR((j_lo + j_hi) / 2, hip.y, 12);
}

// The blob learns its colour again from the target's own pixels on the last frame: a small shift
// is followed, one beyond max_drift from the colour init() learned is refused, and so is a frame
// that did not find the target.
TEST(BlobRelearn, FollowsASmallColourShiftAndRefusesADriftOrALostTarget)
{
	Scene scene(5);
	const cv::Point2f at(160, 120);
	const cv::Mat f0 = scene.render(at, cv::Point2f(-1, -1), 1.0, 0);
	BlobParams p; // as made for following (vision/follow.h): a band at least 0.06 either side
	p.k_sigma = 4;
	p.min_halfwidth = 0.06;
	BlobTracker b(p);
	std::string err;
	ASSERT_TRUE(b.init(f0, cv::Rect(int(at.x) - 8, int(at.y) - 6, 16, 12), err)) << err;
	ASSERT_TRUE(b.track(f0).found);
	EXPECT_TRUE(b.relearn(0.05, err)) << err;
	// The same target a little greener (normalised r -0.025, g +0.027: about 0.037 away).
	cv::Mat f1 = scene.render(cv::Point2f(-100, -100), cv::Point2f(-1, -1), 1.0, 0);
	cv::ellipse(f1, cv::Point(at), kAxes, 0, 0, 360, cv::Scalar(40, 80, 205), cv::FILLED, cv::LINE_AA);
	const TrackResult r1 = b.track(f1);
	ASSERT_TRUE(r1.found) << "confidence " << r1.confidence;
	EXPECT_FALSE(b.relearn(0.02, err)) << "0.037 from the first colour, at most 0.02 allowed";
	EXPECT_NE(err.find("from the one first learned"), std::string::npos) << err;
	EXPECT_TRUE(b.relearn(0.05, err)) << err;
	EXPECT_TRUE(b.track(f1).found) << "the band moved with it";
	// Gone: nothing to learn from.
	const cv::Mat empty = scene.render(cv::Point2f(-100, -100), cv::Point2f(-1, -1), 1.0, 0);
	EXPECT_FALSE(b.track(empty).found);
	EXPECT_FALSE(b.relearn(0.10, err)) << "lost";
	EXPECT_NE(err.find("did not find"), std::string::npos) << err;
	// A fresh tracker has found nothing yet.
	BlobTracker fresh;
	EXPECT_FALSE(fresh.relearn(0.10, err));
}
