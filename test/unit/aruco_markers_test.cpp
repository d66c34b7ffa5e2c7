// SPDX-License-Identifier: Apache-2.0
// ArUco markers (vision/aruco_markers.h) on rendered cards with exact corners, over sizes, tilts,
// blur, noise and JPEG, as OpenCV's own aruco tests do: the id, the corners within a stated
// error, and a quality that falls as the view gets worse.
#include <gtest/gtest.h>

#include <random>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "../../vision/aruco_markers.h"

using db::vision::ArucoDetection;
using db::vision::ArucoMarkers;

namespace {
// Marker id at side_px, rotated by angle_deg and foreshortened by tilt (0: square on), on a grey
// 640x480 background; truth gets the four outer corners of its black square.
cv::Mat scene(const ArucoMarkers &a, int id, int side_px, double angle_deg, double tilt, std::array<cv::Point2f, 4> &truth)
{
	cv::Mat card = a.render(id, side_px); // one cell of white margin around the marker
	const float cell = card.cols / 8.0f;  // 4x4 bits + border = 6 cells, + 2 margin cells
	// The black square's outer edges in pixel-centre coordinates (OpenCV's): half a pixel out
	// from the first and last of its pixels.
	const float lo = cell - 0.5f, hi = card.cols - cell - 0.5f;
	std::array<cv::Point2f, 4> src = {cv::Point2f(lo, lo), cv::Point2f(hi, lo), cv::Point2f(hi, hi), cv::Point2f(lo, hi)};
	const cv::Point2f c(320, 240);
	const double a_r = angle_deg * CV_PI / 180, half = (card.cols - 2 * cell) / 2.0;
	std::array<cv::Point2f, 4> dst;
	const double base[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
	for (int i = 0; i < 4; i++) {
		double x = base[i][0] * half * (1 - tilt * (base[i][1] > 0 ? 1 : 0)), y = base[i][1] * half * (1 - tilt / 2);
		dst[i] = c + cv::Point2f((float)(x * std::cos(a_r) - y * std::sin(a_r)), (float)(x * std::sin(a_r) + y * std::cos(a_r)));
	}
	cv::Mat h = cv::getPerspectiveTransform(src.data(), dst.data());
	cv::Mat img(480, 640, CV_8UC1, cv::Scalar(140)), warped, mask;
	cv::warpPerspective(card, warped, h, img.size(), cv::INTER_AREA, cv::BORDER_CONSTANT, cv::Scalar(0));
	cv::warpPerspective(cv::Mat(card.size(), CV_8UC1, cv::Scalar(255)), mask, h, img.size(), cv::INTER_NEAREST);
	warped.copyTo(img, mask);
	truth = dst;
	return img;
}

double corner_error(const ArucoDetection &d, const std::array<cv::Point2f, 4> &t)
{
	double e = 0;
	for (int i = 0; i < 4; i++)
		e = std::max(e, (double)cv::norm(d.corners[i] - t[i]));
	return e;
}
} // namespace

TEST(ArucoMarkers, EveryTokenCardIsFoundWithItsIdAndCorners)
{
	ArucoMarkers a;
	for (int id = 0; id < 45; id++) {
		std::array<cv::Point2f, 4> t;
		cv::Mat img = scene(a, id, 160, 7 * id, 0, t);
		auto d = a.detect(img);
		ASSERT_EQ(d.size(), 1u) << "id " << id;
		EXPECT_EQ(d[0].id, id);
		EXPECT_LT(corner_error(d[0], t), 1.0) << "id " << id << ": corners within 1 px";
		EXPECT_EQ(d[0].bit_errors, 0);
		EXPECT_GT(d[0].edge_contrast, 100);
		EXPECT_NEAR(d[0].quality, 1.0, 1e-9);
	}
}

TEST(ArucoMarkers, SweepOfSizeTiltBlurNoiseAndJpeg)
{
	ArucoMarkers a;
	struct Row {
		int side;
		double tilt, blur;
		double max_corner_px;
	} rows[] = {
		{200, 0.0, 0.0, 1.0}, {120, 0.3, 0.8, 1.5}, {80, 0.4, 1.0, 1.5}, {48, 0.3, 1.0, 2.0}, {32, 0.2, 0.8, 2.0}, {24, 0.0, 0.6, 2.5},
	};
	for (const auto &r : rows) {
		int found = 0, n = 10;
		double worst = 0;
		for (int k = 0; k < n; k++) {
			std::array<cv::Point2f, 4> t;
			int id = (k * 7) % 45;
			cv::Mat img = scene(a, id, r.side, 12.0 * k, r.tilt, t);
			if (r.blur > 0)
				cv::GaussianBlur(img, img, cv::Size(0, 0), r.blur);
			cv::Mat noise(img.size(), CV_16SC1);
			cv::randn(noise, 0, 4);
			img.convertTo(img, CV_16SC1);
			img = img + noise;
			img.convertTo(img, CV_8UC1);
			std::vector<uint8_t> jpg;
			cv::imencode(".jpg", img, jpg, {cv::IMWRITE_JPEG_QUALITY, 80});
			img = cv::imdecode(jpg, cv::IMREAD_GRAYSCALE);
			auto d = a.detect(img);
			for (const auto &m : d)
				EXPECT_EQ(m.id, id) << "side " << r.side << ": a wrong id is worse than none";
			if (d.size() == 1 && d[0].id == id) {
				found++;
				worst = std::max(worst, corner_error(d[0], t));
			}
		}
		EXPECT_GE(found, n - 1) << "side " << r.side << " px, tilt " << r.tilt << ", blur " << r.blur;
		EXPECT_LT(worst, r.max_corner_px) << "side " << r.side;
	}
}

TEST(ArucoMarkers, QualityFallsWithSizeAndContrast)
{
	ArucoMarkers a;
	std::array<cv::Point2f, 4> t;
	auto big = a.detect(scene(a, 5, 160, 0, 0, t));
	cv::Mat small = scene(a, 5, 16 * 8 / 6 + 1, 0, 0, t); // a marker side of about 16 px
	auto s = a.detect(small);
	ASSERT_EQ(big.size(), 1u);
	ASSERT_EQ(s.size(), 1u);
	EXPECT_LT(s[0].quality, big[0].quality) << "side " << s[0].side_px << " px";
	cv::Mat faded;
	scene(a, 5, 160, 0, 0, t).convertTo(faded, CV_8UC1, 0.2, 100); // murky water: 50 grey levels of contrast
	auto f = a.detect(faded);
	ASSERT_EQ(f.size(), 1u);
	EXPECT_LT(f[0].edge_contrast, 60);
	EXPECT_LT(f[0].quality, big[0].quality);
}

TEST(ArucoMarkers, BadImagesGiveNothing)
{
	ArucoMarkers a;
	EXPECT_TRUE(a.detect(cv::Mat()).empty());
	EXPECT_TRUE(a.detect(cv::Mat(1, 1, CV_8UC1, cv::Scalar(0))).empty());
	EXPECT_TRUE(a.detect(cv::Mat(100, 100, CV_32FC1, cv::Scalar(0))).empty());
	EXPECT_TRUE(a.detect(cv::Mat(100, 100, CV_8UC2, cv::Scalar(0))).empty());
	cv::Mat noise(480, 640, CV_8UC1);
	cv::RNG rng(12345);
	for (int k = 0; k < 5; k++) { // a few noise images: none may read as a card
		rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
		EXPECT_TRUE(a.detect(noise).empty()) << "noise image " << k;
	}
	std::array<cv::Point2f, 4> t;
	cv::Mat colour;
	cv::cvtColor(scene(a, 9, 120, 0, 0, t), colour, cv::COLOR_GRAY2BGR);
	auto d = a.detect(colour);
	ASSERT_EQ(d.size(), 1u);
	EXPECT_EQ(d[0].id, 9);
}
