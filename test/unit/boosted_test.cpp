// SPDX-License-Identifier: Apache-2.0
//
// The boosted spatio-chromatic tracker (vision/boosted*.h): block means from the integral image
// against brute force, each weak tracker type on synthetic colour layouts, AdaBoost on a
// separable toy set (zero training error) and on unlearnable labels (the improvement rule
// stops it), determinism, the model file's round trip and its errors, and online tuning plus
// tracking on frames rendered by the simulator with the light and colour cast changing after
// the tuning frame.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "../../sim/camera.h"
#include "../../sim/render.h"
#include "../../sim/scene.h"
#include "../../sim/world.h"
#include "../../vision/boosted.h"
#include "../../vision/boosted_model.h"
#include "../../vision/boosted_train.h"

using namespace db::vision;

namespace {

cv::Mat random_frame(int w, int h, unsigned seed)
{
	cv::Mat f(h, w, CV_8UC3);
	cv::RNG rng(seed);
	rng.fill(f, cv::RNG::UNIFORM, cv::Scalar::all(0), cv::Scalar::all(256));
	return f;
}

WeakTracker weak(int type, char variant, int sign = 1)
{
	WeakTracker w;
	w.type = type;
	w.variant = variant;
	w.sign = sign;
	w.alpha = 1;
	return w;
}

WeakBlock blk(int ch, int dx, int dy, int n, bool above, float thr)
{
	WeakBlock b;
	b.ch = uint8_t(ch);
	b.dx = int8_t(dx);
	b.dy = int8_t(dy);
	b.n = uint8_t(n);
	b.above = above;
	b.thr = thr;
	return b;
}

// Cells (x, y) of ci where w says +1.
std::vector<cv::Point> on_cells(const WeakTracker &w, const CellImage &ci)
{
	std::vector<cv::Point> out;
	for (int y = 0; y < ci.rows; ++y)
		for (int x = 0; x < ci.cols; ++x)
			if (boost_weak_output(w, ci, x, y) > 0)
				out.emplace_back(x, y);
	return out;
}

constexpr int kCells = 32; // synthetic frames: 128 x 64 px, 4 px cells -> 32 x 16 cells
const cv::Scalar kRed(0, 0, 200), kGreen(0, 200, 0), kBlue(200, 0, 0);

cv::Mat canvas(const cv::Scalar &fill) { return cv::Mat(64, 128, CV_8UC3, fill); }
void paint(cv::Mat &f, int cx0, int cy0, int cx1, int cy1, const cv::Scalar &c) // cells, [0,1)
{
	f(cv::Rect(cx0 * 4, cy0 * 4, (cx1 - cx0) * 4, (cy1 - cy0) * 4)).setTo(c);
}

} // namespace

// ---- cell image and block means -------------------------------------------------------------------

TEST(BoostedCells, IntegralBlockMeansEqualBruteForce)
{
	const cv::Mat f = random_frame(203, 157, 5);
	CellImage ci;
	boost_cell_image(f, 40, 30, ci); // 5 px cells: 40 x 31
	ASSERT_EQ(ci.cell_px, 5);
	ASSERT_EQ(ci.cols, 40);
	ASSERT_EQ(ci.rows, 31);
	std::mt19937 rng(9);
	std::uniform_int_distribution<int> un(1, kBoostMaxBlockCells);
	double worst = 0;
	for (int t = 0; t < 2000; ++t) {
		const int n = un(rng), ch = int(rng() % 3);
		// Anywhere a block can be: reaching into the padding on every side.
		std::uniform_int_distribution<int> ux(-kBoostPad, ci.cols + kBoostPad - n);
		std::uniform_int_distribution<int> uy(-kBoostPad, ci.rows + kBoostPad - n);
		const int x = ux(rng), y = uy(rng);
		double s = 0;
		for (int yy = y; yy < y + n; ++yy)
			for (int xx = x; xx < x + n; ++xx)
				s += boost_cell_value(ci, ch, xx, yy);
		worst = std::max(worst, std::abs(s / (n * n) - boost_block_mean(ci, ch, x, y, n)));
	}
	EXPECT_LT(worst, 1e-5) << "integral-image block mean differs from the brute-force sum";
}

TEST(BoostedCells, CellsAreNormalisedMeansAndDarkCellsNeutral)
{
	cv::Mat f = random_frame(120, 80, 3);
	f(cv::Rect(0, 0, 8, 8)).setTo(cv::Scalar(3, 4, 5)); // cell (0, 0): R+G+B = 12 < 30
	CellImage ci;
	boost_cell_image(f, 15, 30, ci); // 8 px cells
	ASSERT_EQ(ci.cell_px, 8);
	for (int k = 0; k < 3; ++k)
		EXPECT_NEAR(boost_cell_value(ci, k, 0, 0), 1.0 / 3, 1e-5);
	double worst = 0;
	for (int cy = 1; cy < ci.rows; ++cy)
		for (int cx = 1; cx < ci.cols; ++cx) {
			cv::Scalar m = cv::mean(f(cv::Rect(cx * 8, cy * 8, 8, 8)));
			const double S = m[0] + m[1] + m[2];
			const double v[3] = {boost_cell_value(ci, 0, cx, cy), boost_cell_value(ci, 1, cx, cy),
			                     boost_cell_value(ci, 2, cx, cy)};
			worst = std::max({worst, std::abs(v[0] - m[2] / S), std::abs(v[1] - m[1] / S),
			                  std::abs(v[2] - m[0] / S)});
		}
	EXPECT_LT(worst, 1e-5); // exact sums, one rounding to 1/65536
	// Padding replicates the border, on every side.
	for (int k = 0; k < 3; ++k) {
		EXPECT_EQ(boost_cell_value(ci, k, 3, -kBoostPad), boost_cell_value(ci, k, 3, 0));
		EXPECT_EQ(boost_cell_value(ci, k, -kBoostPad, 4), boost_cell_value(ci, k, 0, 4));
		EXPECT_EQ(boost_cell_value(ci, k, ci.cols + kBoostPad - 1, ci.rows + kBoostPad - 1),
		          boost_cell_value(ci, k, ci.cols - 1, ci.rows - 1));
	}
}

// ---- the four types (thesis §5.2.3) ---------------------------------------------------------------

TEST(BoostedWeak, Type1ThresholdsOneChannel)
{
	cv::Mat f = canvas(kBlue);
	paint(f, 0, 0, 16, 16, kRed); // left half red
	CellImage ci;
	boost_cell_image(f, kCells, 30, ci);
	WeakTracker w = weak(1, '-');
	w.b[0] = blk(0, 0, 0, 1, true, 0.5f); // r >= 0.5
	const auto on = on_cells(w, ci);
	EXPECT_EQ(on.size(), 16u * 16u);
	for (const auto &p : on)
		EXPECT_LT(p.x, 16);
	w.sign = -1; // the opposite everywhere
	EXPECT_EQ(on_cells(w, ci).size(), 16u * 16u);
	EXPECT_EQ(boost_weak_output(w, ci, 3, 3), -1);
	w.sign = 1;
	w.b[0].above = false; // r < 0.5: the blue half
	EXPECT_EQ(boost_weak_output(w, ci, 20, 3), 1);
	EXPECT_EQ(boost_weak_output(w, ci, 3, 3), -1);
}

TEST(BoostedWeak, Type2FindsBordersHorizontallyAndVertically)
{
	cv::Mat f = canvas(kBlue);
	paint(f, 0, 0, 16, 16, kRed); // red | blue, border between cells 15 and 16
	CellImage ci;
	boost_cell_image(f, kCells, 30, ci);
	WeakTracker a = weak(2, 'h'); // 2.a: red block on the left, blue block on the right
	a.b[0] = blk(0, -2, -1, 2, true, 0.75f);
	a.b[1] = blk(2, 0, -1, 2, true, 0.75f);
	auto on = on_cells(a, ci);
	ASSERT_EQ(on.size(), 16u) << "one column of 16 cells";
	for (const auto &p : on)
		EXPECT_EQ(p.x, 16);

	cv::Mat g = canvas(kBlue);
	paint(g, 0, 0, 32, 6, kGreen); // green above, blue below: border between rows 5 and 6
	boost_cell_image(g, kCells, 30, ci);
	WeakTracker b = weak(2, 'v'); // 2.b: green block on top, blue block below
	b.b[0] = blk(1, -1, -3, 3, true, 0.75f);
	b.b[1] = blk(2, -1, 0, 3, true, 0.75f);
	on = on_cells(b, ci);
	ASSERT_EQ(on.size(), 32u) << "one row of 32 cells";
	for (const auto &p : on)
		EXPECT_EQ(p.y, 6);
}

TEST(BoostedWeak, Type3IsCentreSurround)
{
	cv::Mat f = canvas(kBlue);
	paint(f, 10, 0, 12, 16, kGreen); // a green stripe two cells wide on blue
	paint(f, 24, 0, 26, 16, kGreen); // and a second one
	paint(f, 26, 0, 32, 16, kRed);   // with red, not blue, on its right: no surround
	CellImage ci;
	boost_cell_image(f, kCells, 30, ci);
	WeakTracker w = weak(3, 'h'); // centre green, both neighbours blue
	w.b[0] = blk(1, -1, -1, 2, true, 0.75f); // centre: cells x-1, x
	w.b[1] = blk(2, -3, -1, 2, true, 0.75f); // left
	w.b[2] = blk(2, 1, -1, 2, true, 0.75f);  // right
	const auto on = on_cells(w, ci);
	ASSERT_EQ(on.size(), 16u);
	for (const auto &p : on)
		EXPECT_EQ(p.x, 11);
	// The vertical variant on the transposed layout.
	cv::Mat g = canvas(kBlue);
	paint(g, 0, 7, 32, 9, kGreen);
	boost_cell_image(g, kCells, 30, ci);
	WeakTracker v = weak(3, 'v');
	v.b[0] = blk(1, -1, -1, 2, true, 0.75f);
	v.b[1] = blk(2, -1, -3, 2, true, 0.75f);
	v.b[2] = blk(2, -1, 1, 2, true, 0.75f);
	const auto onv = on_cells(v, ci);
	ASSERT_EQ(onv.size(), 32u);
	for (const auto &p : onv)
		EXPECT_EQ(p.y, 8);
}

TEST(BoostedWeak, Type4MatchesAFourBlockArrangement)
{
	cv::Mat f = canvas(kBlue);
	paint(f, 0, 0, 16, 8, kRed);    // top-left red
	paint(f, 16, 0, 32, 8, kGreen); // top-right green
	paint(f, 16, 8, 32, 16, kRed);  // bottom-right red, bottom-left stays blue
	CellImage ci;
	boost_cell_image(f, kCells, 30, ci);
	WeakTracker w = weak(4, '-'); // the location, right, below, diagonally right-below
	w.b[0] = blk(0, -2, -2, 2, true, 0.75f);
	w.b[1] = blk(1, 0, -2, 2, true, 0.75f);
	w.b[2] = blk(2, -2, 0, 2, true, 0.75f);
	w.b[3] = blk(0, 0, 0, 2, true, 0.75f);
	const auto on = on_cells(w, ci);
	ASSERT_EQ(on.size(), 1u);
	EXPECT_EQ(on[0], cv::Point(16, 8));
}

TEST(BoostedWeak, ValidationRejectsBadShapes)
{
	std::string why;
	WeakTracker w = weak(2, '-');
	w.b[0] = blk(0, 0, 0, 1, true, 0.5f);
	w.b[1] = blk(0, 1, 0, 1, true, 0.5f);
	EXPECT_FALSE(boost_weak_valid(w, why));
	w.variant = 'h';
	EXPECT_TRUE(boost_weak_valid(w, why)) << why;
	w.b[1].dx = int8_t(kBoostMaxReach); // + n goes past the reach
	EXPECT_FALSE(boost_weak_valid(w, why));
	w.b[1].dx = 1;
	w.b[1].thr = 1.5f;
	EXPECT_FALSE(boost_weak_valid(w, why));
	w.b[1].thr = 0.5f;
	w.alpha = 0;
	EXPECT_FALSE(boost_weak_valid(w, why));
}

// ---- AdaBoost (Algorithm 1) -------------------------------------------------------------------------

namespace {

// A red rectangle on noisy blue water; the box is aligned with the 4 px cells.
cv::Mat toy_frame(unsigned seed, cv::Rect &box)
{
	std::mt19937 rng(seed);
	cv::Mat f(96, 128, CV_8UC3, cv::Scalar(170, 110, 30));
	cv::Mat noise(f.size(), CV_8UC3);
	cv::RNG(seed).fill(noise, cv::RNG::UNIFORM, cv::Scalar::all(0), cv::Scalar::all(20));
	f += noise;
	const int cx = 2 + int(rng() % 18), cy = 2 + int(rng() % 12);
	box = cv::Rect(cx * 4, cy * 4, 40, 32);
	f(box).setTo(cv::Scalar(30, 40, 190));
	return f;
}

BoostTrainParams toy_params()
{
	BoostTrainParams p;
	p.cells_across = 32;
	p.candidates = 200;
	p.per_round = 0;
	p.max_rounds = 300;
	return p;
}

} // namespace

TEST(BoostedTrain, SeparableToySetReachesZeroTrainingError)
{
	BoostTrainer t(toy_params());
	for (unsigned s = 0; s < 6; ++s) {
		cv::Rect box;
		const cv::Mat f = toy_frame(s, box);
		EXPECT_GT(t.add_frame(f, cv::Rect2d(box), true, 60, 60), 0);
	}
	ASSERT_GT(t.positives(), 100u);
	BoostModel m;
	BoostTrainSummary sum;
	std::string err;
	ASSERT_EQ(t.train(m, sum, err), 0) << err;
	EXPECT_EQ(sum.training_error, 0.0) << "after " << sum.rounds << " rounds";
	EXPECT_EQ(sum.stop_reason, "zero training error");
	EXPECT_LE(sum.rounds, 5);
	// And the model says so on a new frame: inside the rectangle +, far from it -.
	cv::Rect box;
	const cv::Mat f = toy_frame(77, box);
	CellImage ci;
	boost_cell_image(f, m.cells_across, m.min_sum, ci);
	const cv::Point in((box.x + box.width / 2) / 4, (box.y + box.height / 2) / 4);
	EXPECT_GT(boost_margin(m, ci, in.x, in.y), 0);
	EXPECT_LT(boost_margin(m, ci, in.x < 16 ? 30 : 1, 1), 0);
}

TEST(BoostedTrain, ImprovementRuleStopsOnUnlearnableLabels)
{
	BoostTrainParams p = toy_params();
	p.per_round = 50;
	p.max_rounds = 4000;
	p.improvement_window = 10;
	BoostTrainer t(p);
	// Each noise frame twice, with the box in two different places: the cells of one box are
	// positive in one copy and negative in the other, so the error cannot reach zero.
	for (unsigned s = 0; s < 3; ++s) {
		const cv::Mat f = random_frame(128, 96, 100 + s);
		t.add_frame(f, cv::Rect2d(8, 8, 40, 40), true, 80, 80);
		t.add_frame(f, cv::Rect2d(72, 40, 40, 40), true, 80, 80);
	}
	BoostModel m;
	BoostTrainSummary sum;
	std::string err;
	ASSERT_EQ(t.train(m, sum, err), 0) << err;
	EXPECT_LT(sum.rounds, 200) << "stop: " << sum.stop_reason;
	EXPECT_NE(sum.stop_reason.find("improved by"), std::string::npos) << sum.stop_reason;
	EXPECT_GT(sum.training_error, 0.02); // contradictory labels: never zero
}

TEST(BoostedTrain, SameSeedSameModel)
{
	std::string texts[2];
	for (int k = 0; k < 2; ++k) {
		BoostTrainParams p = toy_params();
		p.max_rounds = 20;
		p.per_round = 30;
		BoostTrainer t(p);
		for (unsigned s = 0; s < 3; ++s)
			t.add_frame(random_frame(128, 96, s), cv::Rect2d(30, 20, 40, 40), true, 40, 40);
		BoostModel m;
		BoostTrainSummary sum;
		std::string err;
		ASSERT_EQ(t.train(m, sum, err), 0) << err;
		texts[k] = boost_model_format(m);
	}
	EXPECT_EQ(texts[0], texts[1]);
}

TEST(BoostedTrain, LabelsFollowTheTenPercentRule)
{
	const cv::Rect2d box(100, 100, 100, 50);
	EXPECT_EQ(boost_cell_label(150, 125, box, 0.1), 1);
	EXPECT_EQ(boost_cell_label(105, 125, box, 0.1), 0); // inside, but in the outer 10 %
	EXPECT_EQ(boost_cell_label(95, 125, box, 0.1), 0);  // outside, within 10 %
	EXPECT_EQ(boost_cell_label(89, 125, box, 0.1), -1);
	EXPECT_EQ(boost_cell_label(150, 156, box, 0.1), -1);
}

// ---- model file ---------------------------------------------------------------------------------------

TEST(BoostedModel, SaveLoadRoundTrip)
{
	BoostTrainParams p = toy_params();
	p.max_rounds = 15;
	p.per_round = 40;
	BoostTrainer t(p);
	for (unsigned s = 0; s < 3; ++s)
		t.add_frame(random_frame(128, 96, 40 + s), cv::Rect2d(30, 20, 40, 40), true, 40, 40);
	BoostModel m;
	BoostTrainSummary sum;
	std::string err;
	ASSERT_EQ(t.train(m, sum, err), 0) << err;
	ASSERT_GE(m.weak.size(), 2u);
	const std::string path = ::testing::TempDir() + "boosted_roundtrip.boost";
	ASSERT_EQ(boost_model_save(m, path, err), 0) << err;
	BoostModel back;
	ASSERT_EQ(boost_model_load(path, back, err), 0) << err;
	EXPECT_EQ(boost_model_format(back), boost_model_format(m));
	const cv::Mat f = random_frame(128, 96, 99);
	CellImage ci;
	boost_cell_image(f, m.cells_across, m.min_sum, ci);
	for (int y = 0; y < ci.rows; y += 3)
		for (int x = 0; x < ci.cols; x += 3)
			ASSERT_EQ(boost_margin(back, ci, x, y), boost_margin(m, ci, x, y)) << x << "," << y;
}

TEST(BoostedModel, BadFilesNameTheLine)
{
	const std::string head = "divebuddy-boost 1\nobject diver\ncells_across 128\nmin_sum 30\n";
	const std::string good_weak = "weak 2 h + 0.5 r,-2,-1,2,>=,0.3 g,0,-1,2,<,0.4\n";
	struct Case {
		std::string text, expect;
	} cases[] = {
	        {"", ":1: empty file"},
	        {"divebuddy-model 1\n", ":1: not a boosted-tracker model"},
	        {"divebuddy-boost 2\n", ":1: model format version 2"},
	        {head + good_weak, ":5: 'weak' before 'weak_trackers N'"},
	        {head + "weak_trackers 1\nweak 5 - + 0.5 r,0,0,1,>=,0.3\n", ":6: weak tracker type '5'"},
	        {head + "weak_trackers 1\nweak 2 h + 0.5 r,0,0,1,>=,0.3\n", ":6: a type 2 tracker has 2 blocks"},
	        {head + "weak_trackers 1\nweak 1 - + 0.5 x,0,0,1,>=,0.3\n", ":6: block 'x,0,0,1,>=,0.3': channel"},
	        {head + "weak_trackers 1\nweak 1 - + 0.5 r,0,0,1,>=,1.3\n", ":6: block 'r,0,0,1,>=,1.3': threshold"},
	        {head + "weak_trackers 1\nweak 1 - + 0.5 r,0,0,1,=,0.3\n", ":6: block 'r,0,0,1,=,0.3': op"},
	        {head + "weak_trackers 1\nweak 1 - + nan r,0,0,1,>=,0.3\n", ":6: alpha 'nan'"},
	        {head + "weak_trackers 1\nweak 1 - + 1e308 r,0,0,1,>=,0.3\n", ":6: alpha '1e308' must be"},
	        {head + "weak_trackers 1\nweak 1 - + -0.5 r,0,0,1,>=,0.3\n", ":6: alpha '-0.5' must be"},
	        {head + "weak_trackers 1\nweak 1 h + 0.5 r,0,0,1,>=,0.3\n", ":6: variant of types 1 and 4"},
	        {head + "weak_trackers 1\nweak 1 - + 0.5 r,20,0,8,>=,0.3\n", ":6: block reaches further"},
	        {head + "weak_trackers 2\n" + good_weak, ":7: weak_trackers says 2 but 1"},
	        {"divebuddy-boost 1\nmin_sum 30\nweak_trackers 1\n" + good_weak, ":5: missing 'cells_across N'"},
	        {"divebuddy-boost 1\ncells_across 2\n", ":2: cells_across must be"},
	        {head + "weak_trackers 1 2\n", ":5: expected 'key value'"},
	        {"divebuddy-boost 1\n\x01\x02 \xff garbage\n", ":2: expected 'key value'"},
	};
	for (const auto &c : cases) {
		BoostModel m;
		m.object = "unchanged";
		std::string err;
		EXPECT_EQ(boost_model_parse(c.text, "m.boost", m, err), -EINVAL) << c.text;
		EXPECT_NE(err.find("m.boost" + c.expect), std::string::npos)
		        << "expected '" << c.expect << "', got '" << err << "'";
		EXPECT_EQ(m.object, "unchanged") << "the model must not change on error";
	}
	BoostModel m;
	std::string err;
	EXPECT_EQ(boost_model_parse(head + "weak_trackers 1\n# a comment\n" + good_weak + "\n", "ok", m, err), 0)
	        << err;
	EXPECT_EQ(boost_model_load("/nonexistent/diver.boost", m, err), -ENOENT);
	EXPECT_NE(err.find("/nonexistent/diver.boost"), std::string::npos) << err;
	BoostedTracker tr;
	EXPECT_EQ(tr.load_model("/nonexistent/diver.boost", err), -ENOENT);
	EXPECT_FALSE(tr.has_offline_model());
}

TEST(BoostedTracker, FastResponseEqualsReferenceMargin)
{
	// The tracker's vectorised, quantised evaluation against boost_margin, cell by cell.
	BoostTrainParams p = toy_params();
	p.max_rounds = 40;
	p.min_improvement = -1;
	p.per_round = 40;
	BoostTrainer t(p);
	for (unsigned s = 0; s < 4; ++s) {
		cv::Rect box;
		t.add_frame(random_frame(128, 96, 60 + s), cv::Rect2d(20 + 10 * s, 20, 40, 40), true, 60, 60);
	}
	BoostModel m;
	BoostTrainSummary sum;
	std::string err;
	ASSERT_EQ(t.train(m, sum, err), 0) << err;
	ASSERT_GE(m.weak.size(), 20u); // noise: it may reach zero training error first
	BoostedParams bp;
	bp.whole_frame = true;
	BoostedTracker tr(bp);
	tr.set_model(m);
	const cv::Mat f = random_frame(128, 96, 61);
	ASSERT_TRUE(tr.init(f, cv::Rect(40, 20, 30, 30), err)) << err;
	tr.track(f);
	const cv::Mat &resp = tr.response();
	CellImage ci;
	boost_cell_image(f, m.cells_across, m.min_sum, ci);
	ASSERT_EQ(resp.cols, ci.cols);
	ASSERT_EQ(resp.rows, ci.rows);
	double worst = 0;
	for (int y = 0; y < ci.rows; ++y)
		for (int x = 0; x < ci.cols; ++x)
			worst = std::max(worst, std::abs(double(resp.at<float>(y, x)) - boost_margin(m, ci, x, y)));
	EXPECT_LT(worst, 1e-5);
}

// ---- online tuning and tracking on rendered frames ---------------------------------------------------

namespace {

db::sim::CameraModel small_camera()
{
	db::sim::CameraModel c;
	c.width = 360;
	c.height = 240;
	c.fx = c.fy = 225;
	c.cx = 179.5;
	c.cy = 119.5;
	c.mount_pos_m[0] = c.mount_pos_m[1] = c.mount_pos_m[2] = 0;
	return c;
}

db::sim::CameraPose pose(const db::sim::CameraModel &cam, double x, double yaw_rad, double z = -1.0)
{
	db::sim::BodyState b{};
	b.pos_m[0] = x;
	b.pos_m[2] = z;
	b.quat_wxyz[0] = std::cos(yaw_rad / 2);
	b.quat_wxyz[3] = std::sin(yaw_rad / 2);
	return db::sim::camera_pose(cam, b);
}

} // namespace

// TUNETRACKER on a red buoy in the pool, then the camera pans and closes in while the light
// dims to 55 % and red is absorbed almost twice as fast (a colour cast towards blue-green) --
// the world of the frames after tuning differs from the tuning frame's.  A yellow board comes
// into view as a distractor.
TEST(BoostedTracker, OnlineTuneFollowsTargetThroughLightAndColourCastChange)
{
	const auto cam = small_camera();
	db::sim::World tune_world;
	db::sim::World later = tune_world;
	later.optics.surface_light = 0.55;
	later.optics.attenuation_bgr_per_m[2] = 0.65;
	later.optics.turbidity_per_m = 0.05;
	db::sim::Scene scene;
	db::sim::Target buoy;
	buoy.name = "buoy";
	buoy.pos_m[0] = 4.0;
	buoy.pos_m[2] = -1.0;
	buoy.radius_m = 0.2;
	buoy.bgr[0] = 0; buoy.bgr[1] = 0; buoy.bgr[2] = 255;
	db::sim::Target board;
	board.name = "board";
	board.shape = "board";
	board.pos_m[0] = 5.0;
	board.pos_m[1] = 1.4;
	board.pos_m[2] = -1.0;
	board.radius_m = 0.2;
	board.bgr[0] = 0; board.bgr[1] = 220; board.bgr[2] = 255;
	scene.targets = {buoy, board};
	db::sim::Renderer r0(cam, tune_world, scene, 1), r1(cam, later, scene, 2);

	cv::Mat f;
	db::sim::FrameTruth truth;
	r0.render(0, pose(cam, 0, -0.2), f, truth);
	ASSERT_TRUE(truth.targets[0].visible);
	const auto &tb = truth.targets[0];
	const cv::Rect region(int(tb.x_px + 0.2 * tb.w_px), int(tb.y_px + 0.2 * tb.h_px),
	                      int(0.6 * tb.w_px), int(0.6 * tb.h_px));
	BoostedTracker t;
	std::string err;
	ASSERT_TRUE(t.init(f, region, err)) << err; // its time is a benchmark figure, not a test
	EXPECT_FALSE(t.has_offline_model());
	EXPECT_GE(t.model().weak.size(), 10u) << "online_min_weak: an easy target still gets an ensemble";

	constexpr int kFrames = 40;
	int good = 0, visible = 0;
	double sum_e = 0;
	for (int i = 1; i <= kFrames; ++i) {
		const double s = double(i) / kFrames;
		const double yaw = -0.2 + 0.45 * std::sin(CV_PI * s); // pans right, then back
		r1.render(i / 15.0, pose(cam, 1.2 * s, yaw), f, truth);
		const auto &b = truth.targets[0];
		if (!b.visible)
			continue;
		++visible;
		const cv::Point2f c(float(b.x_px + b.w_px / 2), float(b.y_px + b.h_px / 2));
		const TrackResult res = t.track(f);
		const double e = cv::norm(res.centre - c);
		sum_e += e;
		if (res.found && e < 0.1 * cam.width)
			++good;
		EXPECT_GE(res.confidence, 0.0);
		EXPECT_LE(res.confidence, 1.0);
	}
	std::printf("  boosted online: %d/%d frames within 10%% of width, mean error %.1f px, "
	            "%zu weak trackers\n", good, visible, visible ? sum_e / visible : 0.0, t.model().weak.size());
	ASSERT_GE(visible, kFrames * 3 / 4);
	EXPECT_GE(good, int(0.9 * visible)) << "mean error " << sum_e / visible << " px";
}

TEST(BoostedTracker, RejectsBadInputAndKeepsWorking)
{
	BoostedTracker t;
	std::string err;
	EXPECT_FALSE(t.track(cv::Mat()).found);
	EXPECT_FALSE(t.init(cv::Mat(), cv::Rect(0, 0, 4, 4), err));
	EXPECT_EQ(err, "empty frame");
	cv::Mat grey(64, 64, CV_8UC1, cv::Scalar(100));
	EXPECT_FALSE(t.init(grey, cv::Rect(0, 0, 4, 4), err));
	cv::Mat f = canvas(kBlue);
	paint(f, 12, 4, 20, 12, kRed);
	EXPECT_FALSE(t.init(f, cv::Rect(120, 60, 20, 20), err)); // not inside the frame
	EXPECT_FALSE(t.init(f, cv::Rect(10, 10, 0, 5), err));
	EXPECT_FALSE(t.init(f, cv::Rect(60, 30, 1, 1), err)); // covers no cell centre
	EXPECT_NE(err.find("fewer than"), std::string::npos) << err;
	// A good init after the bad ones, on the synthetic red square.
	BoostedParams p;
	p.cells_across = 32;
	BoostedTracker u(p);
	ASSERT_TRUE(u.init(f, cv::Rect(52, 20, 24, 24), err)) << err;
	const TrackResult r = u.track(f);
	EXPECT_TRUE(r.found);
	EXPECT_NEAR(r.centre.x, 63.5, 4);
	EXPECT_NEAR(r.centre.y, 31.5, 4);
	EXPECT_FALSE(u.track(grey).found);
	// A loaded model replaces online tuning: init only sets the position.
	BoostedTracker v;
	v.set_model(u.model());
	EXPECT_TRUE(v.has_offline_model());
	ASSERT_TRUE(v.init(f, cv::Rect(52, 20, 24, 24), err)) << err;
	EXPECT_EQ(boost_model_format(v.model()), boost_model_format(u.model()));
	EXPECT_TRUE(v.track(f).found);
}

// The shipped model (config/trackers/diver.boost, trained by divebuddy-train on other rendered
// sequences; docs/boosted-tracker.md) finds a diver swimming across the pool at 720 x 480, the
// camera at the surface as in its training sequences (a camera 1 m down, a view it never saw,
// defeats it: a known limit, docs/boosted-tracker.md).
TEST(BoostedTracker, ShippedDiverModelFindsTheDiver)
{
	std::string err;
	{
		BoostedTracker t;
		ASSERT_EQ(t.load_model("config/trackers/diver.boost", err), 0) << err;
		EXPECT_EQ(t.model().object, "diver");
	}
	db::sim::CameraModel cam;
	cam.mount_pos_m[0] = cam.mount_pos_m[1] = cam.mount_pos_m[2] = 0;
	db::sim::Scene scene;
	scene.diver.present = true;
	db::sim::DiverWaypoint a, b;
	a.t_s = 0;
	a.pos_m[0] = 4.5; a.pos_m[1] = 2.0; a.pos_m[2] = -1.0;
	b.t_s = 8;
	b.pos_m[0] = 3.5; b.pos_m[1] = -2.0; b.pos_m[2] = -1.1;
	scene.diver.path = {a, b};
	db::sim::World world;
	cv::Mat f;
	db::sim::FrameTruth truth;
	// At the surface as in the sim recordings, and 1 m down (the rendered training views).
	for (const double z : {-0.04, -1.0}) {
		db::sim::Renderer r(cam, world, scene, 3);
		BoostedTracker t;
		ASSERT_EQ(t.load_model("config/trackers/diver.boost", err), 0) << err;
		const auto p = pose(cam, 0, 0, z);
		r.render(0, p, f, truth);
		ASSERT_TRUE(truth.diver.visible);
		auto box = [&](const db::sim::BoxTruth &d) { return cv::Rect2d(d.x_px, d.y_px, d.w_px, d.h_px); };
		ASSERT_TRUE(t.init(f, cv::Rect(box(truth.diver)) & cv::Rect(0, 0, f.cols, f.rows), err)) << err;
		int good = 0, n = 0;
		for (int i = 1; i <= 16; ++i) {
			r.render(0.5 * i, p, f, truth);
			if (!truth.diver.visible)
				continue;
			++n;
			const TrackResult res = t.track(f);
			const cv::Rect2d g = box(truth.diver);
			const cv::Rect2d grown(g.x - 0.1 * g.width, g.y - 0.1 * g.height, 1.2 * g.width, 1.2 * g.height);
			good += res.found && grown.contains(cv::Point2d(res.centre));
		}
		std::printf("  shipped diver model, camera at %.2f m: %d/%d frames with the centre in the diver's box +-10%%\n",
		            -z, good, n);
		ASSERT_GE(n, 12);
		// The centroid of the target cells sits towards the diver's body, the box's centre
		// between body and fins: the thesis's rule on most frames, not all.
		EXPECT_GE(good, n * 3 / 4) << "camera at " << -z << " m";
	}
}
