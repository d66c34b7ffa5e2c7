// SPDX-License-Identifier: Apache-2.0
// AprilTag markers through libapriltag (vision/apriltag_markers.h) on rendered tags with exact
// corners: every token tag found with its id and corners, the corner order of the ArUco cards
// (top-left as printed first, clockwise) at every rotation, the tag images equal to the
// library's own, a quality that falls with contrast, and bad input giving nothing.
#include <gtest/gtest.h>

#include <cstdlib>
#include <stdexcept>

#include <opencv2/aruco.hpp>
#include <opencv2/imgproc.hpp>

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h11.h>
#include <apriltag/tagStandard41h12.h>
}

#include "../../vision/apriltag_markers.h"
#include "../../vision/tokens.h"

using namespace db::vision;

namespace {

// Tag id rendered with cells of `cell` px, pasted at (x0, y0) of a grey 640 x 480 image, turned
// by quarter turns k (counter-clockwise); truth gets the black square's corners as printed
// (top-left, top-right, bottom-right, bottom-left) in pixel-centre coordinates.
cv::Mat scene(const AprilTagMarkers &m, int id, int cell, int quarter_turns, std::array<cv::Point2f, 4> &truth)
{
	cv::Mat card = m.render(id, 10 * cell); // tag36h11: 10 cells with the white margin
	EXPECT_EQ(card.cols, 10 * cell);
	const float lo = cell - 0.5f, hi = card.cols - cell - 0.5f;
	std::array<cv::Point2f, 4> c = {cv::Point2f(lo, lo), cv::Point2f(hi, lo), cv::Point2f(hi, hi), cv::Point2f(lo, hi)};
	for (int k = 0; k < quarter_turns; k++) {
		cv::rotate(card, card, cv::ROTATE_90_COUNTERCLOCKWISE);
		for (auto &p : c) // (x, y) -> (y, W - 1 - x)
			p = cv::Point2f(p.y, card.cols - 1 - p.x);
	}
	cv::Mat img(480, 640, CV_8UC1, cv::Scalar(120));
	const int x0 = 200, y0 = 100;
	card.copyTo(img(cv::Rect(x0, y0, card.cols, card.rows)));
	for (auto &p : c)
		p += cv::Point2f((float)x0, (float)y0);
	truth = c;
	return img;
}

} // namespace

TEST(AprilTagMarkers, EveryTokenTagIsFoundWithItsIdAndCornersAtEveryQuarterTurn)
{
	TokenMap map;
	std::string err;
	ASSERT_TRUE(map.load("config/tokens.ini", err)) << err;
	AprilTagMarkers m;
	int tags = 0;
	for (const auto &e : map.entries()) {
		if (e.first.family != MarkerFamily::AprilTag)
			continue;
		tags++;
		std::array<cv::Point2f, 4> t;
		cv::Mat img = scene(m, e.first.id, 16, tags % 4, t);
		auto d = m.detect(img);
		ASSERT_EQ(d.size(), 1u) << "tag " << e.first.id;
		EXPECT_EQ(d[0].id, e.first.id);
		EXPECT_EQ(d[0].bit_errors, 0);
		for (int i = 0; i < 4; i++)
			EXPECT_LT(cv::norm(d[0].corners[i] - t[i]), 0.25)
				<< "tag " << e.first.id << " corner " << i << " at " << d[0].corners[i] << ", truth " << t[i];
		EXPECT_NEAR(d[0].side_px, 8 * 16, 1.5);
		EXPECT_GT(d[0].edge_contrast, 100);
		EXPECT_NEAR(d[0].quality, 1.0, 1e-9);
	}
	EXPECT_EQ(tags, 52); // config/tokens.ini's AprilTag cards
}

TEST(AprilTagMarkers, TagImagesAreTheLibrarysOwn)
{
	struct Fam {
		const char *name;
		apriltag_family_t *(*create)();
		void (*destroy)(apriltag_family_t *);
	};
	for (const Fam &f : {Fam{"tag36h11", tag36h11_create, tag36h11_destroy}, Fam{"tag25h9", tag25h9_create, tag25h9_destroy},
			     Fam{"tagStandard41h12", tagStandard41h12_create, tagStandard41h12_destroy}}) {
		AprilTagParams p;
		p.family = f.name;
		AprilTagMarkers m(p);
		apriltag_family_t *fam = f.create();
		EXPECT_EQ(m.size(), (int)fam->ncodes) << f.name;
		for (int id : {0, 1, 7, 20, (int)fam->ncodes - 1}) {
			image_u8_t *im = apriltag_to_image(fam, id);
			cv::Mat mine = m.render(id, im->width); // one px per cell (+ a margin ring if added)
			const int pad = (mine.cols - im->width) / 2;
			ASSERT_GE(pad, 0);
			for (int y = 0; y < im->height; y++)
				for (int x = 0; x < im->width; x++)
					ASSERT_EQ(mine.at<uint8_t>(y + pad, x + pad) > 127, im->buf[y * im->stride + x] > 127)
						<< f.name << " id " << id << " cell " << x << "," << y;
			// The library allocates with calloc and does not export image_u8_destroy.
			std::free(im->buf);
			std::free(im);
		}
		f.destroy(fam);
	}
}

// OpenCV's aruco module carries tag36h11 as DICT_APRILTAG_36h11 with the same ids, but draws each
// tag turned by half a turn from the library's (and the official images'): the same id, the
// corners two places round.  Our corners follow the library; the simulator draws its AprilTag
// cards with OpenCV, so its truth corners are two places round from ours (docs/vision.md).
TEST(AprilTagMarkers, OpenCvsDrawingOfTag36h11IsTheLibrarysTurnedByHalfATurn)
{
	AprilTagMarkers m;
	auto dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_APRILTAG_36h11);
	for (int id : {0, 5, 12, 44, 586}) {
		cv::Mat ours = m.render(id, 10)(cv::Rect(1, 1, 8, 8)).clone(), theirs;
		dict->drawMarker(id, 8, theirs, 1);
		cv::rotate(theirs, theirs, cv::ROTATE_180);
		EXPECT_EQ(cv::countNonZero(theirs != ours), 0) << "id " << id;
	}
}

TEST(AprilTagMarkers, QualityFallsWithContrastAndLowContrastIsRefused)
{
	AprilTagMarkers m;
	std::array<cv::Point2f, 4> t;
	double last = 2;
	for (double scale : {1.0, 0.4, 0.25, 0.15}) {
		cv::Mat img = scene(m, 3, 10, 0, t), low;
		img.convertTo(low, CV_8U, scale, 128 * (1 - scale));
		auto d = m.detect(low);
		ASSERT_EQ(d.size(), 1u) << "contrast scale " << scale;
		EXPECT_LT(d[0].quality, last + 1e-9) << scale;
		last = d[0].quality;
	}
	EXPECT_LT(last, 0.5);
	cv::Mat img = scene(m, 3, 10, 0, t), flat;
	img.convertTo(flat, CV_8U, 0.06, 120); // 15 grey levels between black and white
	EXPECT_TRUE(m.detect(flat).empty());
}

TEST(AprilTagMarkers, UnknownFamilyIsAnErrorNamingTheKnownOnes)
{
	AprilTagParams p;
	p.family = "tag99h1";
	try {
		AprilTagMarkers m(p);
		FAIL() << "no exception";
	} catch (const std::invalid_argument &e) {
		EXPECT_NE(std::string(e.what()).find("tag99h1"), std::string::npos) << e.what();
		EXPECT_NE(std::string(e.what()).find("tag36h11"), std::string::npos) << e.what();
	}
}

TEST(AprilTagMarkers, BadImagesGiveNothing)
{
	AprilTagMarkers m;
	EXPECT_TRUE(m.detect(cv::Mat()).empty());
	EXPECT_TRUE(m.detect(cv::Mat(1, 1, CV_8UC1, cv::Scalar(0))).empty());
	EXPECT_TRUE(m.detect(cv::Mat(7, 640, CV_8UC1, cv::Scalar(0))).empty());
	EXPECT_TRUE(m.detect(cv::Mat(100, 100, CV_32FC1, cv::Scalar(0))).empty());
	EXPECT_TRUE(m.detect(cv::Mat(100, 100, CV_8UC2, cv::Scalar(0))).empty());
	cv::Mat noise(480, 640, CV_8UC1);
	cv::randu(noise, 0, 256);
	EXPECT_TRUE(m.detect(noise).empty());
	// A region of interest (a view with a stride larger than its width) and BGR both work.
	std::array<cv::Point2f, 4> t;
	cv::Mat img = scene(m, 5, 12, 0, t), bgr;
	cv::Mat roi = img(cv::Rect(100, 50, 400, 300));
	auto d = m.detect(roi);
	ASSERT_EQ(d.size(), 1u);
	EXPECT_LT(cv::norm(d[0].corners[0] - (t[0] - cv::Point2f(100, 50))), 0.25);
	cv::cvtColor(img, bgr, cv::COLOR_GRAY2BGR);
	EXPECT_EQ(m.detect(bgr).size(), 1u);
	EXPECT_TRUE(m.render(-1, 100).empty());
	EXPECT_TRUE(m.render(m.size(), 100).empty());
}
