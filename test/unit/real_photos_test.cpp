// SPDX-License-Identifier: Apache-2.0
//
// The detectors on real photographs that nobody here made: the pictures of OpenCV's ArUco and
// ChArUco tutorials (Debian's opencv-doc, installed by make deps), with the markers each shows
// counted by eye, and photographs of that documentation with no marker at all.  Each is also
// degraded the way a camera under water degrades it (smaller, blurred, compressed, unevenly
// lit, noisy, washed out), and the water-tuned detector must find at least what OpenCV's own
// detector with its default parameters finds, and never a marker that is not there.
#include <gtest/gtest.h>

#include <cstdio>
#include <set>
#include <string>
#include <vector>

#include <opencv2/aruco.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "../../vision/fiducials.h"
#include "../../vision/tokens.h"

namespace {

using namespace db::vision;

const std::string kDoc = "/usr/share/doc/opencv-doc/";
const std::string kHtml = kDoc + "opencv4/html/";

struct Photo {
	const char *file;
	int dictionary;
	std::set<int> ids; // counted by eye
};

// singlemarkersoriginal.jpg: six DICT_6X6_250 markers on a sheet, an iPhone photo, 640 x 480,
// markers 35-50 px.  choriginal.jpg: a ChArUco board (17 DICT_6X6_250 markers, 20-30 px) lying
// on a table in uneven daylight.
const Photo kPhotos[] = {
	{"singlemarkersoriginal.jpg", cv::aruco::DICT_6X6_250, {23, 40, 62, 98, 124, 203}},
	{"choriginal.jpg", cv::aruco::DICT_6X6_250, {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16}},
};

cv::Mat load(const std::string &path)
{
	cv::Mat g = cv::imread(path, cv::IMREAD_GRAYSCALE);
	if (g.empty())
		ADD_FAILURE() << "cannot read " << path << ": the opencv-doc package (make deps) installs it";
	return g;
}

cv::Mat jpeg(const cv::Mat &g, int quality)
{
	std::vector<uchar> buf;
	cv::imencode(".jpg", g, buf, {cv::IMWRITE_JPEG_QUALITY, quality});
	return cv::imdecode(buf, cv::IMREAD_GRAYSCALE);
}

struct Degradation {
	const char *name;
	cv::Mat (*apply)(const cv::Mat &);
};

const Degradation kDegradations[] = {
	{"as taken", [](const cv::Mat &g) { return g.clone(); }},
	{"0.7 x", [](const cv::Mat &g) { cv::Mat o; cv::resize(g, o, {}, 0.7, 0.7, cv::INTER_AREA); return o; }},
	{"0.5 x", [](const cv::Mat &g) { cv::Mat o; cv::resize(g, o, {}, 0.5, 0.5, cv::INTER_AREA); return o; }},
	{"2 x", [](const cv::Mat &g) { cv::Mat o; cv::resize(g, o, {}, 2, 2, cv::INTER_CUBIC); return o; }},
	{"blur 1.5", [](const cv::Mat &g) { cv::Mat o; cv::GaussianBlur(g, o, {0, 0}, 1.5); return o; }},
	{"blur 2.5", [](const cv::Mat &g) { cv::Mat o; cv::GaussianBlur(g, o, {0, 0}, 2.5); return o; }},
	{"JPEG 12", [](const cv::Mat &g) { return jpeg(g, 12); }},
	{"light falling to 1/4", [](const cv::Mat &g) {
		 cv::Mat o(g.size(), CV_8U);
		 for (int y = 0; y < g.rows; y++)
			 for (int x = 0; x < g.cols; x++)
				 o.at<uchar>(y, x) = cv::saturate_cast<uchar>(g.at<uchar>(y, x) * (0.25 + 0.75 * x / g.cols));
		 return o;
	 }},
	{"noise 10", [](const cv::Mat &g) {
		 cv::Mat n(g.size(), CV_16S), t, o;
		 cv::RNG rng(7);
		 rng.fill(n, cv::RNG::NORMAL, 0, 10);
		 g.convertTo(t, CV_16S);
		 t += n;
		 t.convertTo(o, CV_8U);
		 return o;
	 }},
	{"washed out (35 %)", [](const cv::Mat &g) { cv::Mat o; g.convertTo(o, CV_8U, 0.35, 110); return o; }},
	{"0.7 x, blur 1, JPEG 30", [](const cv::Mat &g) {
		 cv::Mat o;
		 cv::resize(g, o, {}, 0.7, 0.7, cv::INTER_AREA);
		 cv::GaussianBlur(o, o, {0, 0}, 1.0);
		 return jpeg(o, 30);
	 }},
};

int count_found(const std::vector<ArucoDetection> &ds, const std::set<int> &ids, int &wrong)
{
	std::set<int> seen;
	for (const auto &d : ds) {
		if (ids.count(d.id))
			seen.insert(d.id);
		else
			wrong++;
	}
	return (int)seen.size();
}

TEST(RealPhotos, ArucoFindsWhatOpenCvsDefaultFindsAndNothingElse)
{
	int ours_total = 0, theirs_total = 0, marked = 0;
	for (const auto &photo : kPhotos) {
		cv::Mat g = load(kHtml + photo.file);
		ASSERT_FALSE(g.empty());
		ArucoParams ours_p, theirs_p;
		ours_p.dictionary = theirs_p.dictionary = photo.dictionary;
		theirs_p.opencv_default = true;
		ArucoMarkers ours(ours_p), theirs(theirs_p);
		std::printf("%-26s %-24s %6s %8s (of %zu)\n", photo.file, "", "ours", "default", photo.ids.size());
		for (const auto &deg : kDegradations) {
			cv::Mat img = deg.apply(g);
			int wrong_ours = 0, wrong_theirs = 0;
			auto ds = ours.detect(img);
			int n_ours = count_found(ds, photo.ids, wrong_ours);
			int n_theirs = count_found(theirs.detect(img), photo.ids, wrong_theirs);
			std::printf("%-26s %-24s %6d %8d\n", "", deg.name, n_ours, n_theirs);
			EXPECT_EQ(wrong_ours, 0) << photo.file << ", " << deg.name << ": a marker that is not there";
			// Two markers fewer than OpenCV's default in one condition is the noise of the
			// comparison (a 21 px marker read by one of its three windows and not by our
			// one); the totals below must not be worse.
			EXPECT_GE(n_ours, n_theirs - 2) << photo.file << ", " << deg.name;
			ours_total += n_ours, theirs_total += n_theirs;
			marked += (int)photo.ids.size();
			for (const auto &d : ds) {
				EXPECT_GT(d.quality, 0) << photo.file << ", " << deg.name << ": id " << d.id;
				EXPECT_LE(d.quality, 1);
			}
		}
		// As taken, every marker, and at the same place as OpenCV's (its sub-pixel corners are
		// no truth here: its 11 px window reaches the ChArUco board's chessboard corners a cell
		// away; corner accuracy is asserted on renders with exact corners, fiducial_sweep_test).
		auto ds = ours.detect(g);
		std::vector<std::vector<cv::Point2f>> ref_c;
		std::vector<int> ref_ids;
		auto ref_p = cv::aruco::DetectorParameters::create();
		ref_p->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
		cv::aruco::detectMarkers(g, cv::aruco::getPredefinedDictionary(photo.dictionary), ref_c, ref_ids, ref_p);
		EXPECT_EQ(ds.size(), photo.ids.size()) << photo.file;
		for (const auto &d : ds) {
			for (size_t k = 0; k < ref_ids.size(); k++) {
				if (ref_ids[k] != d.id)
					continue;
				for (int i = 0; i < 4; i++)
					EXPECT_LT(cv::norm(d.corners[i] - ref_c[k][i]), 3.5)
						<< photo.file << ": id " << d.id << " corner " << i;
			}
		}
	}
	std::printf("total: ours %d, OpenCV's default %d, of %d\n", ours_total, theirs_total, marked);
	EXPECT_GE(ours_total, theirs_total);
	// Measured: ours 190 of 253, OpenCV's default 188 (the losses are 0.5 x, blur 1.5 and 2.5
	// on the ChArUco board's 20-30 px markers, which neither detector reads); floor 0.7.
	EXPECT_GE(ours_total, 0.7 * marked);
}

// Photographs without a marker: circuit boards, buildings, cars, a chessboard, text, gradients,
// thresholded pictures.  OpenCV's default detector finds DICT_4X4_50 id 17 (a dark square with a light
// 2 x 2 block) in four of them; that id is not a token (config/tokens.ini).
const char *const kNoMarker[] = {
	"examples/data/board.jpg",	       "examples/data/building.jpg",	"examples/data/fruits.jpg",
	"examples/data/left01.jpg",	       "examples/data/baboon.jpg",	"examples/data/messi5.jpg",
	"opencv4/html/gradients.jpg",	       "opencv4/html/opencv_bus_res.jpg", "opencv4/html/houghlines5.jpg",
	"opencv4/html/black_car.jpg",	       "opencv4/html/res_mario.jpg",	"opencv4/html/aero_thresh_det.jpg",
	"opencv4/html/ada_threshold.jpg",      "examples/text/scenetext_segmented_word02.jpg",
	"examples/data/home.jpg",	       "examples/data/blox.jpg",	"examples/data/licenseplate_motion.jpg",
};

TEST(RealPhotos, NoTokenInPhotographsWithoutMarkers)
{
	TokenMap map;
	std::string err;
	ASSERT_TRUE(map.load("config/tokens.ini", err)) << err;
	FiducialConfig all;
	Fiducials fid(all);
	ArucoParams p6;
	p6.dictionary = cv::aruco::DICT_6X6_250;
	ArucoMarkers six(p6);
	int photos = 0;
	for (const char *f : kNoMarker) {
		cv::Mat img = cv::imread(kDoc + f, cv::IMREAD_COLOR);
		if (img.empty()) {
			ADD_FAILURE() << "cannot read " << kDoc + f << " (opencv-doc, make deps)";
			continue;
		}
		photos++;
		for (const auto &m : fid.detect(img)) {
			const std::string *tok = map.find(m.family, m.id);
			bool token = tok && (m.family != MarkerFamily::Fourier || m.complete);
			EXPECT_FALSE(token) << f << ": " << to_string(m.family) << " " << m.id << " read as token " << *tok
					    << " (quality " << m.quality << ")";
			EXPECT_NE(m.family, MarkerFamily::AprilTag) << f << ": AprilTag " << m.id;
		}
		EXPECT_TRUE(six.detect(img).empty()) << f << ": a DICT_6X6_250 marker";
	}
	EXPECT_EQ(photos, (int)(sizeof kNoMarker / sizeof kNoMarker[0]));
}

// divebuddy-tags detect reads whatever a photograph shows (parse_families "any": ArUco 4 x 4 to
// 7 x 7 and the original set, three AprilTag families, Fourier tags; the thorough preset).  The two photographs with
// markers: exactly their markers, as DICT_6X6_1000 (whose first 250 ids are DICT_6X6_250's),
// and nothing else but DICT_4X4_50 id 17 on the cardboard box's symbols; the photographs without
// markers: nothing but that id 17 and Fourier tags read in part (a capacitor's top: a dark ring
// on a light ground, never all 8 bits, so never a token).
TEST(RealPhotos, EveryFamilyAtOnceFindsThePrintedMarkersAndNoOtherCode)
{
	FiducialConfig any;
	std::string err;
	ASSERT_TRUE(parse_families("any", any, err)) << err;
	ASSERT_GE(any.aruco_dictionaries.size(), 5u);
	ASSERT_GE(any.apriltag_families.size(), 3u);
	Fiducials fid(fiducials_thorough(any)); // what divebuddy-tags detect reads with
	auto stray = [](const Marker &m) {
		return !(m.family == MarkerFamily::Aruco && m.dictionary == "DICT_4X4_50" && m.id == 17) &&
		       !(m.family == MarkerFamily::Fourier && !m.complete && m.known_bits <= 2);
	};
	for (const auto &photo : kPhotos) {
		cv::Mat img = cv::imread(kHtml + photo.file, cv::IMREAD_COLOR);
		ASSERT_FALSE(img.empty()) << photo.file;
		std::set<int> found;
		for (const auto &m : fid.detect(img)) {
			if (m.family == MarkerFamily::Aruco && m.dictionary == "DICT_6X6_1000" && photo.ids.count(m.id))
				found.insert(m.id);
			else
				EXPECT_FALSE(stray(m)) << photo.file << ": " << to_string(m.family) << " " << m.dictionary << " " << m.id;
		}
		EXPECT_EQ(found, photo.ids) << photo.file;
	}
	for (const char *f : kNoMarker) {
		cv::Mat img = cv::imread(kDoc + f, cv::IMREAD_COLOR);
		ASSERT_FALSE(img.empty()) << f;
		for (const auto &m : fid.detect(img))
			EXPECT_FALSE(stray(m)) << f << ": " << to_string(m.family) << " " << m.dictionary << " " << m.id
					       << " (known bits " << m.known_bits << ")";
	}
}

} // namespace
