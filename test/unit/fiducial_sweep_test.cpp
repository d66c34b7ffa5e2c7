// SPDX-License-Identifier: Apache-2.0
// The three fiducial families (vision/fiducials.h) on cards rendered in water with exact ground
// truth (test/include/water_scene.h), swept over distance, angle, blur, noise, JPEG and the
// simulator's three waters, as OpenCV's test_arucodetection.cpp sweeps poses: for each condition
// N renders (ids, signs of the tilt, roll and place in the frame varying), the detection rate,
// the corner (Fourier: centre) error against the truth, and never a wrong id or a wrong known
// bit.  Each family's thresholds are one table below; every run prints the measured table.
#include <gtest/gtest.h>

#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core/utility.hpp>

#include "../../vision/fiducials.h"
#include "../../vision/tokens.h"
#include "water_scene.h"

using db::vision::FiducialConfig;
using db::vision::Fiducials;
using db::vision::Marker;
using db::vision::MarkerFamily;

namespace {

// ---- conditions and thresholds ---------------------------------------------------------------
//
// Every card is 0.20 m across its marker (the black square; a Fourier tag's border circle), the
// size the cards are printed at.  "big": the 1024 x 768 camera (config/cameras/front-1024x768.ini,
// fx 640), for every row where the distance matters; "small": the same field of view at 640 x 480
// (fx 400), where the distance only sets the marker's size (1.0 m: 80 px, 1.5 m: 53 px).  The
// sensor is defocus sigma 0.5 px and noise sigma 2 unless the row says otherwise.  yaw/pitch are
// applied with alternating signs; roll is anything.
struct Condition {
	const char *name;
	bool big;
	const char *water; // clear (pool), turbid (open_water), murky (beach)
	double distance_m, yaw_deg, pitch_deg;
	double blur_px = 0.5, motion_px = 0, noise = 2;
	int jpeg = 0;
};

// Square markers' thresholds: detection rate at least min_rate; mean (over the renders found)
// of the four corners' mean error and the largest corner error of any at most those px.
struct SquareRow {
	Condition c;
	double min_rate, max_mean_px, max_corner_px;
};

// Fourier tags: found (a tag at the card, whatever it could read) at least min_found; all 8 bits
// known at least min_full; the mean of known_bits at least min_known; the centre within the px.
// No known bit is ever wrong (asserted for every row, not a column).
struct FourierRow {
	Condition c;
	double min_found, min_full, min_known, max_mean_px, max_centre_px;
};

// Why the numbers.  Rows well inside a family's reach ask for every card (0.9: one miss in 12)
// and corners a step over what the defaults measured (docs/vision.md has the measured tables):
// enough room for the tuning of the defaults, not for a real regression.  Rows at the edge of a
// family's reach (the farthest distance, the worst blur, murky water) ask for what the defaults
// measured, rounded down a step, so that they fail when the reach shrinks.  The corner limits
// grow where the edge is wider than a pixel (defocus, motion, murk).
// tunable: the rows and thresholds.
const SquareRow kAruco[] = {
	// condition                                                      rate  mean  max
	{{"clear 1 m", true, "clear", 1.0, 15, 0}, 0.9, 0.5, 1.5},
	{{"clear 2 m", true, "clear", 2.0, 15, 0}, 0.9, 0.5, 1.5},
	{{"clear 3 m", true, "clear", 3.0, 15, 0}, 0.9, 0.5, 1.5},
	{{"clear 4 m", true, "clear", 4.0, 15, 0}, 0.9, 0.6, 1.5},
	{{"clear 5 m", true, "clear", 5.0, 15, 0}, 0.9, 0.6, 1.5},
	{{"clear 6 m", true, "clear", 6.0, 15, 0}, 0.9, 0.6, 1.5},
	{{"clear 7 m", true, "clear", 7.0, 15, 0}, 0.75, 0.8, 2.5}, // 18 px: near the edge
	{{"yaw 30", false, "clear", 1.0, 30, 0}, 0.9, 0.5, 1.5},
	{{"yaw 50", false, "clear", 1.0, 50, 0}, 0.9, 0.5, 1.5},
	{{"yaw 60", false, "clear", 1.0, 60, 0}, 0.9, 0.6, 1.5},
	{{"yaw 40 pitch 30", false, "clear", 1.0, 40, 30}, 0.9, 0.5, 1.5},
	{{"defocus 1.0", false, "clear", 1.5, 15, 0, 1.0}, 0.9, 0.6, 1.5},
	{{"defocus 1.5", false, "clear", 1.5, 15, 0, 1.5}, 0.9, 0.8, 1.5},
	{{"defocus 2.5", false, "clear", 1.5, 15, 0, 2.5}, 0.9, 2.0, 5.0}, // corners pulled in
	{{"motion 4 px", false, "clear", 1.5, 15, 0, 0.5, 4}, 0.9, 0.6, 1.5},
	{{"motion 8 px", false, "clear", 1.5, 15, 0, 0.5, 8}, 0.9, 2.5, 5.0},
	{{"noise 5", false, "clear", 1.5, 15, 0, 0.5, 0, 5}, 0.9, 0.5, 1.5},
	{{"noise 10", false, "clear", 1.5, 15, 0, 0.5, 0, 10}, 0.9, 0.5, 1.5},
	{{"noise 15", false, "clear", 1.5, 15, 0, 0.5, 0, 15}, 0.9, 0.6, 1.5},
	{{"jpeg 60", false, "clear", 1.5, 15, 0, 0.5, 0, 2, 60}, 0.9, 0.5, 1.5},
	{{"jpeg 30 noise 4", false, "clear", 1.5, 15, 0, 0.5, 0, 4, 30}, 0.9, 0.6, 1.5},
	{{"turbid 2 m", true, "turbid", 2.0, 15, 0}, 0.9, 0.5, 1.5},
	{{"turbid 3 m", true, "turbid", 3.0, 15, 0}, 0.9, 0.6, 1.5},
	{{"turbid 4 m", true, "turbid", 4.0, 15, 0}, 0.9, 0.8, 1.5},
	{{"turbid 5 m", true, "turbid", 5.0, 15, 0}, 0.9, 0.8, 1.5}, // 0.25 with a 9 px window, offset 10
	{{"murky 1.5 m", true, "murky", 1.5, 15, 0}, 0.9, 0.6, 1.5},
	{{"murky 2.5 m", true, "murky", 2.5, 15, 0}, 0.9, 0.8, 1.5},
	{{"murky 3 m", true, "murky", 3.0, 15, 0}, 0.9, 0.8, 1.5}, // 0.83, corners 1.7 px with 9 px, 10
	{{"murky 3.5 m", true, "murky", 3.5, 15, 0}, 0.9, 1.0, 2.0}, // 0.58, 2.3 px likewise
};

// AprilTag's corners, in the library's convention moved to OpenCV's, are within 0.1 px on clean
// views (measured with the 0.5 px shift removed: see docs/vision.md), so the limits are tighter
// than ArUco's.
const SquareRow kAprilTag[] = {
	// condition                                                      rate  mean  max
	{{"clear 1 m", true, "clear", 1.0, 15, 0}, 0.9, 0.3, 1.0},
	{{"clear 2 m", true, "clear", 2.0, 15, 0}, 0.9, 0.3, 1.0},
	{{"clear 3 m", true, "clear", 3.0, 15, 0}, 0.9, 0.3, 1.0},
	{{"clear 4 m", true, "clear", 4.0, 15, 0}, 0.9, 0.3, 1.0},
	{{"clear 5 m", true, "clear", 5.0, 15, 0}, 0.9, 0.3, 1.0},
	{{"clear 6 m", true, "clear", 6.0, 15, 0}, 0.9, 0.4, 2.0},
	{{"clear 7 m", true, "clear", 7.0, 15, 0}, 0.35, 0.6, 3.0}, // 18 px: the edge (0.58 over the first 45 ids, 0.42 over all 52)
	{{"yaw 30", false, "clear", 1.0, 30, 0}, 0.9, 0.3, 1.0},
	{{"yaw 50", false, "clear", 1.0, 50, 0}, 0.9, 0.3, 1.0},
	{{"yaw 60", false, "clear", 1.0, 60, 0}, 0.9, 0.3, 1.0},
	{{"yaw 40 pitch 30", false, "clear", 1.0, 40, 30}, 0.9, 0.3, 1.0},
	{{"defocus 1.0", false, "clear", 1.5, 15, 0, 1.0}, 0.9, 0.3, 1.0},
	{{"defocus 1.5", false, "clear", 1.5, 15, 0, 1.5}, 0.9, 0.3, 1.0},
	{{"defocus 2.5", false, "clear", 1.5, 15, 0, 2.5}, 0.9, 0.6, 1.5},
	{{"motion 4 px", false, "clear", 1.5, 15, 0, 0.5, 4}, 0.9, 0.3, 1.0},
	{{"motion 8 px", false, "clear", 1.5, 15, 0, 0.5, 8}, 0.9, 0.5, 1.5},
	{{"noise 5", false, "clear", 1.5, 15, 0, 0.5, 0, 5}, 0.9, 0.3, 1.0},
	{{"noise 10", false, "clear", 1.5, 15, 0, 0.5, 0, 10}, 0.9, 0.3, 1.0},
	{{"noise 15", false, "clear", 1.5, 15, 0, 0.5, 0, 15}, 0.9, 0.3, 1.0},
	{{"jpeg 60", false, "clear", 1.5, 15, 0, 0.5, 0, 2, 60}, 0.9, 0.3, 1.0},
	{{"jpeg 30 noise 4", false, "clear", 1.5, 15, 0, 0.5, 0, 4, 30}, 0.9, 0.3, 1.0},
	{{"turbid 2 m", true, "turbid", 2.0, 15, 0}, 0.9, 0.3, 1.0},
	{{"turbid 3 m", true, "turbid", 3.0, 15, 0}, 0.9, 0.3, 1.0},
	{{"turbid 4 m", true, "turbid", 4.0, 15, 0}, 0.9, 0.3, 1.0},
	{{"turbid 5 m", true, "turbid", 5.0, 15, 0}, 0.9, 0.3, 1.0},
	{{"murky 1.5 m", true, "murky", 1.5, 15, 0}, 0.9, 0.3, 1.0},
	{{"murky 2.5 m", true, "murky", 2.5, 15, 0}, 0.9, 0.3, 1.0},
	{{"murky 3 m", true, "murky", 3.0, 15, 0}, 0.9, 0.4, 1.0},
	{{"murky 3.5 m", true, "murky", 3.5, 15, 0}, 0.9, 0.4, 1.0},
};

// Fourier tags: a 0 in the full or known column is not asked for (the tag is too small for
// all its bits there).  Under defocus and motion blur the decoder's blur rule (it measures the
// blur at the border's edge and drops the bands it attenuates below 0.6) leaves fewer bits
// known, and none wrong: before that rule, 1 to 6 of these rows' 12 tags had a wrong known bit.  The full payload needs a data radius of 32 px (a border about 92 px
// across, 1.4 m for 0.2 m at fx 640); the MSB one of 4 px and a 2.25 px ring (about 19 px,
// 6.6 m).
const FourierRow kFourier[] = {
	// condition                                                    found full known mean  max
	{{"clear 0.75 m", true, "clear", 0.75, 15, 0}, 0.9, 0.9, 7.5, 0.6, 3.0},
	{{"clear 1 m", true, "clear", 1.0, 15, 0}, 0.9, 0.9, 7.5, 0.5, 2.5},
	{{"clear 1.5 m", true, "clear", 1.5, 15, 0}, 0.9, 0.1, 6.5, 0.4, 1.5}, // the full payload's edge
	{{"clear 2 m", true, "clear", 2.0, 15, 0}, 0.9, 0.0, 4.0, 0.4, 1.5},
	{{"clear 3 m", true, "clear", 3.0, 15, 0}, 0.9, 0.0, 2.5, 0.3, 1.0},
	{{"clear 5 m", true, "clear", 5.0, 15, 0}, 0.9, 0.0, 1.5, 0.3, 1.0},
	{{"clear 6 m", true, "clear", 6.0, 15, 0}, 0.9, 0.0, 1.0, 0.3, 1.0},
	{{"clear 7 m", true, "clear", 7.0, 15, 0}, 0.6, 0.0, 0.0, 0.3, 1.0}, // found, bits unknown
	{{"yaw 30", false, "clear", 1.0, 30, 0}, 0.9, 0.0, 5.0, 0.5, 1.5},
	{{"yaw 50", false, "clear", 1.0, 50, 0}, 0.9, 0.0, 3.5, 0.6, 2.0},
	{{"yaw 40 pitch 30", false, "clear", 1.0, 40, 30}, 0.9, 0.0, 3.5, 0.6, 2.5},
	{{"defocus 1.0", false, "clear", 1.0, 15, 0, 1.0}, 0.9, 0.0, 3.0, 0.3, 1.0}, // the blur rule
	{{"defocus 1.5", false, "clear", 1.0, 15, 0, 1.5}, 0.9, 0.0, 2.5, 0.3, 1.0},
	{{"defocus 2.5", false, "clear", 1.0, 15, 0, 2.5}, 0.9, 0.0, 1.5, 0.4, 1.0},
	{{"motion 4 px", false, "clear", 1.0, 15, 0, 0.5, 4}, 0.9, 0.0, 3.0, 0.4, 1.5},
	{{"motion 8 px", false, "clear", 1.0, 15, 0, 0.5, 8}, 0.9, 0.0, 2.0, 0.5, 2.0},
	{{"noise 10", false, "clear", 1.0, 15, 0, 0.5, 0, 10}, 0.9, 0.0, 5.5, 0.5, 3.0},
	{{"jpeg 30 noise 4", false, "clear", 1.0, 15, 0, 0.5, 0, 4, 30}, 0.9, 0.0, 5.0, 0.4, 1.5},
	{{"turbid 1 m", true, "turbid", 1.0, 15, 0}, 0.9, 0.75, 7.5, 0.4, 2.5},
	{{"turbid 3 m", true, "turbid", 3.0, 15, 0}, 0.9, 0.0, 2.0, 0.3, 1.0},
	{{"turbid 4 m", true, "turbid", 4.0, 15, 0}, 0.5, 0.0, 0.0, 0.3, 1.0},
	{{"murky 1 m", true, "murky", 1.0, 15, 0}, 0.9, 0.2, 6.5, 0.5, 2.5},
	{{"murky 2 m", true, "murky", 2.0, 15, 0}, 0.9, 0.0, 2.5, 0.3, 1.0},
	{{"murky 2.5 m", true, "murky", 2.5, 15, 0}, 0.15, 0.0, 0.0, 0.6, 1.5}, // the border fades
};

// Renders per condition: the ids cycle through the family's list below.
constexpr int kRendersPerCondition = 12;
constexpr double kMarkerSideM = 0.20;

// The payloads of the Fourier rows: both MSB values, all-ones and all-zeros, alternating bits,
// and a spread of others (the token payloads, 0..44, all have a 0 MSB).
const int kFourierPayloads[] = {0x00, 0xFF, 0xD2, 0x55, 0xAA, 0x0F, 0xF0, 0x81, 0x3C, 0xC3, 0x2B, 0x96};

// ---- harness ---------------------------------------------------------------------------------

// OpenCV on one thread while a sweep runs (the numbers do not depend on it, the time does less
// on a loaded machine); the setting before is restored.
struct OneThread {
	int prev = cv::getNumThreads();
	OneThread() { cv::setNumThreads(1); }
	~OneThread() { cv::setNumThreads(prev); }
};

dbtest::WaterOptics water_named(const std::string &name)
{
	for (const auto &w : dbtest::waters_all())
		if (name == w.name)
			return w;
	ADD_FAILURE() << "no water named " << name;
	return dbtest::water_clear();
}

// One renderer per camera and water, built on first use (the background costs ~0.1 s).
dbtest::WaterRenderer &renderer(bool big, const std::string &water)
{
	static std::map<std::string, std::unique_ptr<dbtest::WaterRenderer>> cache;
	const std::string key = (big ? "big/" : "small/") + water;
	auto &r = cache[key];
	if (!r)
		r = std::make_unique<dbtest::WaterRenderer>(big ? dbtest::camera_1024x768() : dbtest::camera_640x480(),
							   water_named(water), 17);
	return *r;
}

std::vector<int> token_ids(MarkerFamily family)
{
	db::vision::TokenMap map;
	std::string err;
	EXPECT_TRUE(map.load("config/tokens.ini", err)) << err;
	std::vector<int> ids;
	for (const auto &e : map.entries())
		if (e.first.family == family)
			ids.push_back(e.first.id);
	return ids;
}

Fiducials &detector(MarkerFamily f)
{
	static std::map<MarkerFamily, std::unique_ptr<Fiducials>> cache;
	auto &d = cache[f];
	if (!d) {
		FiducialConfig cfg; // the defaults under tuning
		cfg.use_aruco = f == MarkerFamily::Aruco;
		cfg.use_apriltag = f == MarkerFamily::AprilTag;
		cfg.use_fourier = f == MarkerFamily::Fourier;
		cfg.fourier_min_known_bits = 0; // a tag found with no bit known is a row of its own
		d = std::make_unique<Fiducials>(cfg);
	}
	return *d;
}

// Render number i of a condition: the pose and place, varied deterministically.  false if no
// place in the frame fits the card (a test bug: the rows are chosen to fit).
bool render_case(const Condition &c, const dbtest::CardBitmap &card, int i, uint32_t seed, dbtest::WaterFrame &f)
{
	dbtest::WaterRenderer &r = renderer(c.big, c.water);
	cv::RNG rng(seed);
	dbtest::CardPose p;
	p.distance_m = c.distance_m;
	p.yaw_deg = (i % 2 ? -1 : 1) * c.yaw_deg;
	p.pitch_deg = (i / 2 % 2 ? -1 : 1) * c.pitch_deg;
	p.roll_deg = rng.uniform(0.0, 360.0);
	const double ox = rng.uniform(-0.3, 0.3) * r.camera().width, oy = rng.uniform(-0.3, 0.3) * r.camera().height;
	dbtest::SensorModel s;
	s.blur_sigma_px = c.blur_px;
	s.motion_px = c.motion_px;
	s.motion_deg = rng.uniform(0.0, 180.0);
	s.noise_sigma = c.noise;
	s.jpeg_quality = c.jpeg;
	for (double k : {1.0, 0.5, 0.0}) { // nearer the centre if the card does not fit
		p.offset_px = cv::Point2d(k * ox, k * oy);
		if (r.render(card, kMarkerSideM, p, s, seed, f))
			return true;
	}
	return false;
}

uint32_t case_seed(int family, int row, int i) { return 1000003u * (uint32_t)family + 7919u * (uint32_t)row + (uint32_t)i + 1; }

struct SquareResult {
	int n = 0, found = 0, wrong = 0;
	double sum_mean = 0, max_corner = 0;
	double rate() const { return n ? (double)found / n : 0; }
	double mean() const { return found ? sum_mean / found : 0; }
};

SquareResult run_square(MarkerFamily fam, int row_index, const Condition &c, const std::vector<int> &ids)
{
	Fiducials &det = detector(fam);
	SquareResult res;
	dbtest::WaterFrame f; // reused: its buffer is the frame's
	for (int i = 0; i < kRendersPerCondition; i++) {
		const int id = ids[(size_t)(i * 7 + row_index) % ids.size()];
		const dbtest::CardBitmap card = dbtest::make_card(det, fam, id, 480);
		EXPECT_FALSE(card.grey.empty()) << "no card for id " << id;
		if (!render_case(c, card, i, case_seed((int)fam, row_index, i), f)) {
			ADD_FAILURE() << c.name << ": the card does not fit in the frame";
			continue;
		}
		res.n++;
		bool hit = false;
		for (const Marker &m : det.detect(f.bgr)) {
			if (m.family != fam || m.id != id || hit) {
				res.wrong++; // another id, another family or the same card twice
				continue;
			}
			hit = true;
			double mean_px, max_px;
			dbtest::corner_errors(m.corners, f.corners, mean_px, max_px);
			res.found++;
			res.sum_mean += mean_px;
			res.max_corner = std::max(res.max_corner, max_px);
		}
	}
	return res;
}

void sweep_square(MarkerFamily fam, const char *title, const SquareRow *rows, size_t n_rows)
{
	OneThread one;
	const std::vector<int> ids = token_ids(fam);
	ASSERT_GE(ids.size(), 10u) << "config/tokens.ini has too few " << title << " ids";
	std::vector<SquareResult> res;
	for (size_t r = 0; r < n_rows; r++)
		res.push_back(run_square(fam, (int)r, rows[r].c, ids));
	std::printf("\n%s, %d renders per condition, marker %.2f m (measured | asked)\n", title, kRendersPerCondition,
		    kMarkerSideM);
	std::printf("  %-18s %6s %6s %9s %8s | %5s %9s %8s\n", "condition", "rate", "wrong", "mean px", "max px", "rate",
		    "mean px", "max px");
	for (size_t r = 0; r < n_rows; r++)
		std::printf("  %-18s %6.2f %6d %9.3f %8.3f | %5.2f %9.2f %8.2f\n", rows[r].c.name, res[r].rate(), res[r].wrong,
			    res[r].mean(), res[r].max_corner, rows[r].min_rate, rows[r].max_mean_px, rows[r].max_corner_px);
	std::fflush(stdout);
	for (size_t r = 0; r < n_rows; r++) {
		const SquareRow &w = rows[r];
		EXPECT_EQ(res[r].wrong, 0) << title << " " << w.c.name << ": false detections (wrong id or family)";
		EXPECT_GE(res[r].rate(), w.min_rate) << title << " " << w.c.name << ": detection rate";
		EXPECT_LE(res[r].mean(), w.max_mean_px) << title << " " << w.c.name << ": mean corner error (px)";
		EXPECT_LE(res[r].max_corner, w.max_corner_px) << title << " " << w.c.name << ": largest corner error (px)";
	}
}

} // namespace

TEST(FiducialSweep, ArucoInWater)
{
	sweep_square(MarkerFamily::Aruco, "ArUco DICT_4X4_50", kAruco, sizeof kAruco / sizeof kAruco[0]);
}

TEST(FiducialSweep, AprilTagInWater)
{
	sweep_square(MarkerFamily::AprilTag, "AprilTag tag36h11", kAprilTag, sizeof kAprilTag / sizeof kAprilTag[0]);
}

TEST(FiducialSweep, FourierTagsInWater)
{
	OneThread one;
	Fiducials &det = detector(MarkerFamily::Fourier);
	constexpr size_t kRows = sizeof kFourier / sizeof kFourier[0];
	constexpr int kPayloads = sizeof kFourierPayloads / sizeof kFourierPayloads[0];
	struct Result {
		int n = 0, found = 0, full = 0, known_sum = 0, wrong_bits = 0, strays = 0;
		double centre_sum = 0, centre_max = 0;
	} res[kRows];
	dbtest::WaterFrame f;
	for (size_t r = 0; r < kRows; r++) {
		const Condition &c = kFourier[r].c;
		for (int i = 0; i < kRendersPerCondition; i++) {
			const int payload = kFourierPayloads[(i * 5 + (int)r) % kPayloads];
			const dbtest::CardBitmap card = dbtest::make_card(det, MarkerFamily::Fourier, payload, 480);
			ASSERT_FALSE(card.grey.empty());
			if (!render_case(c, card, i, case_seed(2, (int)r, i), f)) {
				ADD_FAILURE() << c.name << ": the card does not fit in the frame";
				continue;
			}
			Result &s = res[r];
			s.n++;
			bool hit = false;
			for (const Marker &m : det.detect(f.bgr)) {
				// The card's tag: its centre within a quarter of the border's radius of the
				// truth.  Anything else is a stray detection.
				const double e = cv::norm(m.centre - f.centre);
				if (m.family != MarkerFamily::Fourier || e > 0.25 * f.side_px / 2 || hit) {
					s.strays++;
					continue;
				}
				hit = true;
				s.found++;
				s.known_sum += m.known_bits;
				s.full += m.complete && m.known_bits == 8;
				// The known bits (from the MSB down) must be the payload's.
				const int mask = m.known_bits ? (0xFF << (8 - m.known_bits)) & 0xFF : 0;
				if ((m.id & mask) != (payload & mask) || (m.id & ~mask) != 0)
					s.wrong_bits++;
				s.centre_sum += e;
				s.centre_max = std::max(s.centre_max, e);
			}
		}
	}
	std::printf("\nFourier tags, %d renders per condition, border %.2f m (measured | asked)\n", kRendersPerCondition,
		    kMarkerSideM);
	std::printf("  %-18s %5s %5s %6s %6s %6s %8s %7s | %5s %5s %5s %6s %6s\n", "condition", "found", "full", "known",
		    "wrong", "stray", "mean px", "max px", "found", "full", "known", "mean", "max");
	for (size_t r = 0; r < kRows; r++) {
		const Result &s = res[r];
		const FourierRow &w = kFourier[r];
		std::printf("  %-18s %5.2f %5.2f %6.2f %6d %6d %8.3f %7.3f | %5.2f %5.2f %5.1f %6.2f %6.2f\n", w.c.name,
			    s.n ? (double)s.found / s.n : 0, s.n ? (double)s.full / s.n : 0,
			    s.found ? (double)s.known_sum / s.found : 0, s.wrong_bits, s.strays,
			    s.found ? s.centre_sum / s.found : 0, s.centre_max, w.min_found, w.min_full, w.min_known,
			    w.max_mean_px, w.max_centre_px);
	}
	std::fflush(stdout);
	for (size_t r = 0; r < kRows; r++) {
		const Result &s = res[r];
		const FourierRow &w = kFourier[r];
		const char *name = w.c.name;
		ASSERT_GT(s.n, 0) << name;
		EXPECT_EQ(s.wrong_bits, 0) << "Fourier " << name << ": a known bit was wrong";
		EXPECT_EQ(s.strays, 0) << "Fourier " << name << ": detections away from the card";
		EXPECT_GE((double)s.found / s.n, w.min_found) << "Fourier " << name << ": found rate";
		if (w.min_full > 0) {
			EXPECT_GE((double)s.full / s.n, w.min_full) << "Fourier " << name << ": full-payload rate";
		}
		if (w.min_known > 0) {
			EXPECT_GE(s.found ? (double)s.known_sum / s.found : 0, w.min_known)
			    << "Fourier " << name << ": mean known bits";
		}
		EXPECT_LE(s.found ? s.centre_sum / s.found : 1e9, w.max_mean_px) << "Fourier " << name << ": mean centre error";
		EXPECT_LE(s.centre_max, w.max_centre_px) << "Fourier " << name << ": largest centre error";
	}
}

// With every family on (the vision stack's default), each family's card is read by its own
// family only, at a near and a far-ish distance in clear and turbid water: no detector reads
// another family's card as one of its own.
TEST(FiducialSweep, EveryFamilyOnReadsOnlyTheCardShown)
{
	OneThread one;
	Fiducials all; // every family, the defaults
	const Condition conds[] = {
		{"clear 1.5 m", true, "clear", 1.5, 20, 10},
		{"turbid 3 m", true, "turbid", 3.0, 20, 10},
	};
	const MarkerFamily fams[] = {MarkerFamily::Aruco, MarkerFamily::AprilTag, MarkerFamily::Fourier};
	int renders = 0, own = 0;
	for (MarkerFamily fam : fams) {
		std::vector<int> ids = fam == MarkerFamily::Fourier
					   ? std::vector<int>(std::begin(kFourierPayloads), std::end(kFourierPayloads))
					   : token_ids(fam);
		for (size_t ci = 0; ci < 2; ci++)
			for (int i = 0; i < 6; i++) {
				const int id = ids[(size_t)(i * 5 + 3) % ids.size()];
				const dbtest::CardBitmap card = dbtest::make_card(all, fam, id, 480);
				dbtest::WaterFrame f;
				ASSERT_TRUE(render_case(conds[ci], card, i, case_seed(10 + (int)fam, (int)ci, i), f));
				renders++;
				for (const Marker &m : all.detect(f.bgr)) {
					EXPECT_EQ(m.family, fam) << db::vision::to_string(fam) << " card " << id << " at "
								 << conds[ci].name << " read as " << db::vision::to_string(m.family)
								 << " " << m.id;
					if (m.family == fam) {
						const int mask = m.known_bits ? (0xFF << (8 - m.known_bits)) & 0xFF : 0;
						const bool right = fam == MarkerFamily::Fourier ? (m.id & mask) == (id & mask) : m.id == id;
						EXPECT_TRUE(right) << db::vision::to_string(fam) << " card " << id << " read as " << m.id;
						own += right;
					}
				}
			}
	}
	// And they are read: not an empty pass.
	EXPECT_GE(own, renders * 9 / 10) << own << " of " << renders << " cards read with every family on";
}

// The renderer itself: the same seed gives the same pixels, another seed other noise in the
// card's window only, and the truth lies where the pixels say: the marker's black border inside
// the corners, the white margin outside.
TEST(FiducialSweep, WaterRendererIsDeterministicAndTruthful)
{
	Fiducials &det = detector(MarkerFamily::Aruco);
	const dbtest::CardBitmap card = dbtest::make_card(det, MarkerFamily::Aruco, 3, 480);
	ASSERT_FALSE(card.grey.empty());
	EXPECT_NEAR(card.lo_px / card.grey.cols, 1.0 / 8, 1e-9); // DICT_4X4: one cell of margin in 8
	dbtest::WaterRenderer r(dbtest::camera_640x480(), dbtest::water_clear(), 5);
	dbtest::CardPose p;
	p.distance_m = 1.0, p.yaw_deg = 20, p.roll_deg = 30, p.offset_px = {40, -30};
	dbtest::SensorModel s;
	dbtest::WaterFrame a, b, c;
	ASSERT_TRUE(r.render(card, 0.2, p, s, 1, a));
	ASSERT_TRUE(r.render(card, 0.2, p, s, 1, b));
	ASSERT_TRUE(r.render(card, 0.2, p, s, 2, c));
	EXPECT_EQ(cv::norm(a.bgr, b.bgr, cv::NORM_INF), 0.0);
	EXPECT_GT(cv::norm(a.bgr, c.bgr, cv::NORM_INF), 0.0);
	EXPECT_EQ(cv::norm(a.bgr(cv::Rect(0, 0, 40, 40)), c.bgr(cv::Rect(0, 0, 40, 40)), cv::NORM_INF), 0.0)
	    << "the frame away from the card is the cached background";
	// 0.2 m at 1 m with fx 400: 80 px a side, less the yaw's foreshortening.
	EXPECT_NEAR(a.side_px, 80 * (1 + std::cos(20 * CV_PI / 180)) / 2, 3.0);
	cv::Mat grey;
	cv::cvtColor(a.bgr, grey, cv::COLOR_BGR2GRAY);
	for (int i = 0; i < 4; i++) {
		// 2 px in from a corner along the diagonal: the black border; 4 px out: white margin.
		const cv::Point2f d = (a.centre - a.corners[i]) * (1.0f / (float)cv::norm(a.centre - a.corners[i]));
		const cv::Point2f in = a.corners[i] + d * 2.0f, out = a.corners[i] - d * 4.0f;
		EXPECT_LT(grey.at<uint8_t>(cvRound(in.y), cvRound(in.x)) + 40, grey.at<uint8_t>(cvRound(out.y), cvRound(out.x)))
		    << "corner " << i;
	}
	// Water: the same card farther away in murky water has less contrast.
	dbtest::WaterRenderer m(dbtest::camera_640x480(), dbtest::water_murky(), 5);
	p.distance_m = 3;
	dbtest::WaterFrame far;
	ASSERT_TRUE(m.render(card, 0.2, p, s, 1, far));
	cv::Mat g2;
	cv::cvtColor(far.bgr, g2, cv::COLOR_BGR2GRAY);
	auto contrast = [](const cv::Mat &g, const dbtest::WaterFrame &f) {
		const cv::Point2f d = (f.centre - f.corners[0]) * (1.0f / (float)cv::norm(f.centre - f.corners[0]));
		const cv::Point2f in = f.corners[0] + d * 1.5f, out = f.corners[0] - d * 2.5f;
		return (int)g.at<uint8_t>(cvRound(out.y), cvRound(out.x)) - (int)g.at<uint8_t>(cvRound(in.y), cvRound(in.x));
	};
	EXPECT_LT(contrast(g2, far) * 2, contrast(grey, a));
}
