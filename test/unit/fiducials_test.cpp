// SPDX-License-Identifier: Apache-2.0
// Every family behind one call (vision/fiducials.h): the family lists the command line and the
// config give, several dictionaries at once, the thorough preset's small markers, and one corner
// order for every family.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "../../vision/fiducials.h"

using namespace db::vision;

TEST(Fiducials, FamilyListsAndTheirErrors)
{
	FiducialConfig c;
	std::string err;
	ASSERT_TRUE(parse_families("aruco", c, err)) << err;
	EXPECT_TRUE(c.use_aruco);
	EXPECT_FALSE(c.use_apriltag);
	EXPECT_FALSE(c.use_fourier);
	ASSERT_TRUE(parse_families("aruco:DICT_6X6_250, apriltag:tag25h9 fourier", c, err)) << err;
	EXPECT_TRUE(c.use_aruco && c.use_apriltag && c.use_fourier);
	EXPECT_EQ(c.aruco_dictionaries, std::vector<int>{10});
	EXPECT_EQ(c.apriltag_families, std::vector<std::string>{"tag25h9"});
	ASSERT_TRUE(parse_families("aruco aruco:DICT_6X6_250 aruco:DICT_4X4_50", c, err)) << err;
	EXPECT_EQ(c.aruco_dictionaries, (std::vector<int>{0, 10})) << "each dictionary once, in order";
	ASSERT_TRUE(parse_families("all", c, err)) << err;
	EXPECT_EQ(c.aruco_dictionaries, std::vector<int>{0});
	EXPECT_EQ(c.apriltag_families, std::vector<std::string>{"tag36h11"});
	EXPECT_TRUE(c.use_fourier);
	ASSERT_TRUE(parse_families("any", c, err)) << err;
	EXPECT_EQ(c.aruco_dictionaries.size(), 5u);
	EXPECT_EQ(c.apriltag_families.size(), 3u);
	EXPECT_TRUE(c.use_fourier);
	struct Bad {
		const char *list, *expect;
	};
	for (const Bad &b : {Bad{"", "no family given"}, Bad{" , ", "no family given"}, Bad{"arcuo", "'arcuo'"},
			     Bad{"aruco:DICT_9X9_1", "the ArUco dictionaries are DICT_4X4_50"},
			     Bad{"apriltag:tag99h9", "the AprilTag families are tag36h11"}, Bad{"fourier:8", "'fourier:8'"}}) {
		FiducialConfig keep;
		keep.use_fourier = false;
		EXPECT_FALSE(parse_families(b.list, keep, err)) << b.list;
		EXPECT_NE(err.find(b.expect), std::string::npos) << "'" << b.list << "': " << err;
		EXPECT_FALSE(keep.use_fourier) << "a bad list leaves the config as it was";
	}
}

namespace {
// A marker of side_px (its black square) pasted at (x, y) of a grey 640 x 480 frame, washed to 70 %
// contrast, blurred and noisy.
cv::Mat small_marker(const Fiducials &f, MarkerFamily fam, int id, int side_px, int x, int y, cv::RNG &rng)
{
	const int cells = fam == MarkerFamily::Aruco ? 8 : 10; // with the one-cell white margin
	cv::Mat card = f.render(fam, id, 400), small, washed;
	const int total = (int)std::lround(side_px * cells / (double)(cells - 2));
	cv::resize(card, small, cv::Size(total, total), 0, 0, cv::INTER_AREA);
	small.convertTo(washed, CV_8U, 0.7, 30);
	cv::Mat img(480, 640, CV_8UC1, cv::Scalar(110)), noise(img.size(), CV_16S), t;
	washed.copyTo(img(cv::Rect(x, y, total, total)));
	cv::GaussianBlur(img, img, cv::Size(0, 0), 0.7);
	rng.fill(noise, cv::RNG::NORMAL, 0, 3);
	img.convertTo(t, CV_16S);
	t += noise;
	t.convertTo(img, CV_8U);
	return img;
}
} // namespace

// Real-time parameters find square markers from about 16-20 px a side; the thorough preset
// (divebuddy-tags detect) from 12 px.
TEST(Fiducials, ThoroughPresetReadsTwelvePixelMarkers)
{
	for (MarkerFamily fam : {MarkerFamily::Aruco, MarkerFamily::AprilTag}) {
		FiducialConfig c;
		c.use_aruco = fam == MarkerFamily::Aruco;
		c.use_apriltag = fam == MarkerFamily::AprilTag;
		c.use_fourier = false;
		Fiducials realtime(c), thorough(fiducials_thorough(c));
		int found_rt = 0, found_th = 0, wrong = 0;
		cv::RNG rng(12);
		for (int i = 0; i < 20; i++) {
			const int id = (i * 7) % 45 == 17 ? 3 : (i * 7) % 45; // DICT_4X4_50 17: not a token
			cv::Mat img = small_marker(realtime, fam, id, 12, 100 + rng.uniform(0, 400), 100 + rng.uniform(0, 250), rng);
			for (const auto &m : realtime.detect(img))
				m.id == id ? found_rt++ : wrong++;
			for (const auto &m : thorough.detect(img))
				m.id == id ? found_th++ : wrong++;
		}
		std::printf("%s at 12 px: real-time %d/20, thorough %d/20\n", to_string(fam), found_rt, found_th);
		EXPECT_GE(found_th, 16) << to_string(fam); // measured 20 (ArUco), 18 (AprilTag)
		EXPECT_GT(found_th, found_rt) << to_string(fam);
		EXPECT_EQ(wrong, 0) << to_string(fam);
	}
}

// Every family's corners start at the marker's top-left as printed and go clockwise.
TEST(Fiducials, EveryFamilyGivesTheSameCornerOrder)
{
	Fiducials f;
	for (MarkerFamily fam : {MarkerFamily::Aruco, MarkerFamily::AprilTag, MarkerFamily::Fourier}) {
		cv::Mat card = f.render(fam, 5, 240);
		ASSERT_FALSE(card.empty()) << to_string(fam);
		cv::Mat img(480, 640, CV_8UC1, cv::Scalar(128));
		card.copyTo(img(cv::Rect(200, 100, card.cols, card.rows)));
		auto ms = f.detect(img);
		ASSERT_EQ(ms.size(), 1u) << to_string(fam);
		const auto &c = ms[0].corners;
		EXPECT_EQ(ms[0].id, 5) << to_string(fam);
		EXPECT_LT(c[0].x, c[1].x) << to_string(fam) << ": corner 1 right of corner 0";
		EXPECT_LT(c[1].y, c[2].y) << to_string(fam) << ": corner 2 below corner 1";
		EXPECT_GT(c[2].x, c[3].x) << to_string(fam) << ": corner 3 left of corner 2";
		EXPECT_GT(c[3].y, c[0].y) << to_string(fam) << ": corner 3 below corner 0";
		EXPECT_NEAR(ms[0].centre.x, 200 + (card.cols - 1) / 2.0, 1.5) << to_string(fam);
		EXPECT_GT(ms[0].edge_contrast, 100) << to_string(fam);
	}
}
