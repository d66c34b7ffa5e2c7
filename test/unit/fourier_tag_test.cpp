// SPDX-License-Identifier: Apache-2.0
//
// Fourier tags against their own renders: every payload at a comfortable size, graceful
// degradation as the tag shrinks (known bits right, fewer of them, the MSB outliving the LSB), a
// tag in a cluttered, warped, noisy JPEG frame, and bad input.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "../../vision/fourier_tag.h"

using namespace db::vision;

namespace {

// The tag shrunk from a large render to size_px (INTER_AREA, as a camera's pixels integrate), on
// a white canvas, then blur sigma 0.5 px and Gaussian noise sigma 3 grey levels.
cv::Mat small_tag(const cv::Mat &big, int size_px, cv::RNG &rng)
{
	cv::Mat small;
	cv::resize(big, small, cv::Size(size_px, size_px), 0, 0, cv::INTER_AREA);
	const int pad = std::max(8, size_px / 4);
	cv::Mat canvas(size_px + 2 * pad, size_px + 2 * pad, CV_8UC1, cv::Scalar(255));
	small.copyTo(canvas(cv::Rect(pad, pad, size_px, size_px)));
	cv::GaussianBlur(canvas, canvas, cv::Size(0, 0), 0.5);
	cv::Mat noise(canvas.size(), CV_16SC1);
	rng.fill(noise, cv::RNG::NORMAL, 0, 3);
	cv::Mat out;
	canvas.convertTo(out, CV_16SC1);
	out += noise;
	out.convertTo(out, CV_8UC1);
	return out;
}

// Known bits that disagree with the payload.
int wrong_bits(const FourierTagDetection &d, uint8_t payload)
{
	int wrong = 0;
	for (int k = 0; k < kFourierTagBits; k++)
		if (d.bits[k].known && d.bits[k].value != bool(payload & (0x80 >> k)))
			wrong++;
	return wrong;
}

uint8_t high_bits(uint8_t payload, int n)
{
	return n <= 0 ? 0 : uint8_t(payload & (0xFF << (8 - n)));
}

} // namespace

TEST(FourierTag, RenderIsGreyInRangeWithBorder)
{
	const cv::Mat img = fourier_tag_render(255, 200);
	ASSERT_EQ(img.type(), CV_8UC1);
	ASSERT_EQ(img.rows, 200);
	// The signal's samples stay inside [margin, 255 - margin] (bar the 2 x 2 supersampled
	// edge).
	double lo = 255, hi = 0;
	for (int y = 0; y < 200; y++)
		for (int x = 0; x < 200; x++) {
			const double r = std::hypot(x + 0.5 - 100, y + 0.5 - 100) / 100;
			if (r < 0.58) {
				lo = std::min(lo, double(img.at<uint8_t>(y, x)));
				hi = std::max(hi, double(img.at<uint8_t>(y, x)));
			}
		}
	EXPECT_GE(lo, kFourierTagMarginGrey - 1);
	EXPECT_LE(hi, 255 - kFourierTagMarginGrey + 1);
	EXPECT_EQ(img.at<uint8_t>(100, 100 + 76), 0);	// ring
	EXPECT_EQ(img.at<uint8_t>(100, 100 + 95), 255); // margin
	EXPECT_TRUE(fourier_tag_render(1, 4).empty());
}

TEST(FourierTag, EveryPayloadDecodesAt200px)
{
	for (int p = 0; p < 256; p++) {
		const cv::Mat img = fourier_tag_render(uint8_t(p), 200);
		const std::vector<FourierTagDetection> d = fourier_tag_detect(img);
		ASSERT_EQ(d.size(), 1u) << "payload " << p;
		EXPECT_EQ(d[0].known_bits, 8) << "payload " << p;
		EXPECT_EQ(int(d[0].payload), p) << "payload " << p;
		EXPECT_NEAR(d[0].centre.x, 100, 1.0) << "payload " << p;
		EXPECT_NEAR(d[0].radius_px, 86, 1.5) << "payload " << p;
		EXPECT_GT(d[0].quality, 0.6) << "payload " << p;
	}
}

TEST(FourierTag, DegradesGracefullyWithSize)
{
	const int sizes[] = {200, 160, 128, 96, 80, 64, 48, 40, 32, 24, 20, 16, 12};
	constexpr int kSizes = sizeof sizes / sizeof sizes[0];
	std::vector<uint8_t> payloads = {0x00, 0xFF, 0xD2, 0x55, 0xAA, 0x0F, 0xF0, 0x81};
	cv::RNG rng(20071);
	for (int i = 0; i < 24; i++)
		payloads.push_back(uint8_t(rng.uniform(0, 256)));

	int known[kSizes] = {}, wrong[kSizes] = {}, found[kSizes] = {}, msb_ok[kSizes] = {},
	    lsb_known[kSizes] = {};
	for (uint8_t p : payloads) {
		const cv::Mat big = fourier_tag_render(p, 800);
		int prev_known = 8;
		for (int si = 0; si < kSizes; si++) {
			const cv::Mat img = small_tag(big, sizes[si], rng);
			const std::vector<FourierTagDetection> d = fourier_tag_detect(img);
			if (d.empty()) {
				prev_known = 0;
				continue;
			}
			found[si]++;
			known[si] += d[0].known_bits;
			wrong[si] += wrong_bits(d[0], p);
			msb_ok[si] += d[0].bits[0].known && d[0].bits[0].value == bool(p & 0x80);
			lsb_known[si] += d[0].bits[7].known;
			EXPECT_EQ(d[0].payload, high_bits(p, d[0].known_bits))
			    << "payload " << int(p) << " at " << sizes[si] << " px: " << d.size()
			    << " detections, the first at (" << d[0].centre.x << ", "
			    << d[0].centre.y << ") radius " << d[0].radius_px << " px";
			// Monotone within one bit as the tag shrinks (a tag not found counts 0
			// known).
			EXPECT_LE(d[0].known_bits, prev_known + 1)
			    << "payload " << int(p) << " at " << sizes[si] << " px";
			prev_known = d[0].known_bits;
		}
	}
	const int n = int(payloads.size());
	std::printf("  size px  found  mean known bits  wrong known bits  MSB right  LSB known\n");
	for (int si = 0; si < kSizes; si++)
		std::printf("  %7d  %2d/%2d  %15.2f  %16d  %6d/%2d  %6d/%2d\n", sizes[si],
			    found[si], n, found[si] ? double(known[si]) / found[si] : 0.0,
			    wrong[si], msb_ok[si], n, lsb_known[si], n);
	for (int si = 0; si < kSizes; si++) {
		// No confident wrong bit at any size.
		EXPECT_EQ(wrong[si], 0) << sizes[si] << " px";
		if (sizes[si] >= 20) {
			EXPECT_EQ(found[si], n) << sizes[si] << " px";
		}
		if (si > 0 && found[si] && found[si - 1]) {
			EXPECT_LE(double(known[si]) / found[si],
				  double(known[si - 1]) / found[si - 1] + 0.25)
			    << sizes[si] << " px";
		}
	}
	EXPECT_EQ(known[0], 8 * n); // 200 px: everything
	// 24 px: the MSB still known and right for every payload, the LSB unknown for all.
	const int i24 = 9;
	ASSERT_EQ(sizes[i24], 24);
	EXPECT_EQ(msb_ok[i24], n);
	EXPECT_EQ(lsb_known[i24], 0);
}

TEST(FourierTag, FoundInClutteredWarpedJpegFrame)
{
	cv::RNG rng(7);
	cv::Mat frame(480, 640, CV_8UC1);
	rng.fill(frame, cv::RNG::UNIFORM, 90, 170);
	cv::GaussianBlur(frame, frame, cv::Size(0, 0), 3);
	for (int i = 0; i < 40; i++) { // clutter: rectangles, circles and lines, dark and light
		const cv::Point a(rng.uniform(0, 640), rng.uniform(0, 480));
		const cv::Point b(a.x + rng.uniform(-80, 80), a.y + rng.uniform(-80, 80));
		const cv::Scalar col(rng.uniform(0, 2) ? rng.uniform(0, 60)
						       : rng.uniform(200, 256));
		switch (i % 3) {
		case 0:
			cv::rectangle(frame, a, b, col, rng.uniform(0, 2) ? -1 : 3);
			break;
		case 1:
			cv::circle(frame, a, rng.uniform(5, 40), col, rng.uniform(0, 2) ? -1 : 4);
			break;
		default:
			cv::line(frame, a, b, col, rng.uniform(1, 6));
			break;
		}
	}
	const uint8_t payload = 0xD2; // the thesis's 210
	const cv::Mat tag = fourier_tag_render(payload, 600);
	// Into a 170 px quadrilateral at (380, 200), with a moderate perspective tilt.
	const cv::Point2f src[4] = {{0, 0}, {600, 0}, {600, 600}, {0, 600}};
	const cv::Point2f dst[4] = {{380, 200}, {545, 212}, {538, 372}, {386, 380}};
	const cv::Mat H = cv::getPerspectiveTransform(src, dst);
	cv::Mat warped, mask;
	cv::warpPerspective(tag, warped, H, frame.size(), cv::INTER_AREA);
	cv::warpPerspective(cv::Mat(600, 600, CV_8UC1, cv::Scalar(255)), mask, H, frame.size());
	warped.copyTo(frame, mask > 128);
	cv::GaussianBlur(frame, frame, cv::Size(0, 0), 0.8);
	cv::Mat noise(frame.size(), CV_16SC1), f16;
	rng.fill(noise, cv::RNG::NORMAL, 0, 4);
	frame.convertTo(f16, CV_16SC1);
	f16 += noise;
	f16.convertTo(frame, CV_8UC1);
	std::vector<uint8_t> jpeg;
	ASSERT_TRUE(cv::imencode(".jpg", frame, jpeg, {cv::IMWRITE_JPEG_QUALITY, 75}));
	const cv::Mat decoded = cv::imdecode(jpeg, cv::IMREAD_GRAYSCALE);

	const std::vector<FourierTagDetection> d = fourier_tag_detect(decoded);
	ASSERT_EQ(d.size(), 1u);
	std::vector<cv::Point2f> centre = {{300, 300}}, seen;
	cv::perspectiveTransform(centre, seen, H);
	EXPECT_NEAR(d[0].centre.x, seen[0].x, 1.5);
	EXPECT_NEAR(d[0].centre.y, seen[0].y, 1.5);
	EXPECT_EQ(wrong_bits(d[0], payload), 0);
	EXPECT_EQ(d[0].known_bits, 8);
	EXPECT_EQ(d[0].payload, high_bits(payload, d[0].known_bits));

	// The same frame in colour decodes the same.
	cv::Mat bgr;
	cv::cvtColor(decoded, bgr, cv::COLOR_GRAY2BGR);
	const std::vector<FourierTagDetection> dc = fourier_tag_detect(bgr);
	ASSERT_EQ(dc.size(), 1u);
	EXPECT_EQ(dc[0].payload, d[0].payload);
	EXPECT_EQ(dc[0].known_bits, d[0].known_bits);
}

// Blur takes the high bands.  A 160 px tag (all 8 bits known when sharp) blurred by sigma 1 to
// 3 px: the decoder measures the blur at the border's edge, divides each band by the
// attenuation it expects and leaves the bands it cannot trust unknown, so that no known bit is
// wrong.  Before the blur rule, a 1 bit weakened to 0.1-0.35 of its amplitude read as a
// confident 0 (the water sweep's defocus and motion rows).
TEST(FourierTag, BlurLeavesBitsUnknownNeverWrong)
{
	cv::RNG rng(11);
	int total_known_sharp = 0;
	for (double sigma : {0.0, 1.0, 2.0, 3.0}) {
		int wrong = 0, known = 0, found = 0;
		double sigma_err = 0;
		for (int i = 0; i < 32; i++) {
			const uint8_t payload = (uint8_t)(i * 37 + 11);
			cv::Mat img = small_tag(fourier_tag_render(payload, 640), 160, rng);
			if (sigma > 0)
				cv::GaussianBlur(img, img, cv::Size(0, 0), sigma);
			auto d = fourier_tag_detect(img);
			if (d.size() != 1)
				continue;
			found++;
			wrong += wrong_bits(d[0], payload);
			known += d[0].known_bits;
			// The measured blur: the render's own (pixel integration and sigma 0.5) and
			// this one's, in quadrature.
			sigma_err = std::max(sigma_err, std::fabs(d[0].blur_sigma_px - std::hypot(sigma, 0.7)));
		}
		std::printf("blur %.1f px: %d/32 found, mean known %.2f, wrong %d, blur error <= %.2f px\n", sigma, found,
			    found ? (double)known / found : 0, wrong, sigma_err);
		EXPECT_EQ(found, 32) << "blur " << sigma;
		EXPECT_EQ(wrong, 0) << "blur " << sigma;
		EXPECT_LT(sigma_err, 0.6) << "blur " << sigma;
		if (sigma == 0) {
			total_known_sharp = known;
			EXPECT_EQ(known, 32 * 8);
		} else {
			EXPECT_LT(known, total_known_sharp) << "blur " << sigma << " must cost bits";
		}
		if (sigma == 1.0) {
			EXPECT_GE(known, 32 * 3) << "the high bits survive a 1 px blur";
		}
	}
}

// Close up under strong perspective the rays disagree: their mean cancels a 1 bit's band.  The
// agreement rule keeps such a band unknown instead of a confident 0.
TEST(FourierTag, StrongPerspectiveCloseUpGivesNoWrongBit)
{
	cv::RNG rng(5);
	int wrong = 0, found = 0;
	for (int i = 0; i < 24; i++) {
		const uint8_t payload = (uint8_t)(i * 53 + 7);
		cv::Mat tag = fourier_tag_render(payload, 400);
		// A square card seen from near: one side much nearer than the other (its far
		// edge 0.55-0.65 of its near edge).
		const float w = (float)tag.cols;
		std::array<cv::Point2f, 4> src = {cv::Point2f(0, 0), cv::Point2f(w, 0), cv::Point2f(w, w), cv::Point2f(0, w)};
		const float sq = 0.55f + 0.1f * (float)rng.uniform(0.0, 1.0);
		std::array<cv::Point2f, 4> dst = {cv::Point2f(100, 100), cv::Point2f(420, 100 + 160 * (1 - sq)),
						  cv::Point2f(420, 420 - 160 * (1 - sq)), cv::Point2f(100, 420)};
		cv::Mat h = cv::getPerspectiveTransform(src.data(), dst.data()), img;
		cv::warpPerspective(tag, img, h, cv::Size(520, 520), cv::INTER_AREA, cv::BORDER_CONSTANT, cv::Scalar(255));
		cv::GaussianBlur(img, img, cv::Size(0, 0), 0.5);
		auto d = fourier_tag_detect(img);
		if (d.empty())
			continue;
		found++;
		wrong += wrong_bits(d[0], payload);
	}
	std::printf("strong perspective: %d/24 found, %d wrong known bits\n", found, wrong);
	EXPECT_GE(found, 12);
	EXPECT_EQ(wrong, 0);
}

TEST(FourierTag, BadInputGivesNoDetection)
{
	EXPECT_TRUE(fourier_tag_detect(cv::Mat()).empty());
	EXPECT_TRUE(fourier_tag_detect(cv::Mat(1, 1, CV_8UC1, cv::Scalar(0))).empty());
	EXPECT_TRUE(fourier_tag_detect(cv::Mat(7, 200, CV_8UC1, cv::Scalar(0))).empty());
	EXPECT_TRUE(fourier_tag_detect(cv::Mat(100, 100, CV_32FC1, cv::Scalar(0))).empty());
	EXPECT_TRUE(fourier_tag_detect(cv::Mat(100, 100, CV_8UC2, cv::Scalar(0))).empty());
	EXPECT_TRUE(fourier_tag_detect(cv::Mat(240, 320, CV_8UC1, cv::Scalar(128))).empty());
	EXPECT_TRUE(fourier_tag_detect(cv::Mat(240, 320, CV_8UC3, cv::Scalar(0, 0, 0))).empty());
	// Noise and plain shapes: a filled black disc and a black ring without a white margin test.
	cv::RNG rng(3);
	cv::Mat noise(240, 320, CV_8UC1);
	rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
	EXPECT_TRUE(fourier_tag_detect(noise).empty());
	cv::Mat shapes(240, 320, CV_8UC1, cv::Scalar(128));
	cv::rectangle(shapes, cv::Rect(20, 20, 80, 60), cv::Scalar(0), -1);
	cv::line(shapes, cv::Point(0, 200), cv::Point(320, 150), cv::Scalar(20), 5);
	EXPECT_TRUE(fourier_tag_detect(shapes).empty());
	// A tag cut by the image edge is not reported.
	const cv::Mat tag = fourier_tag_render(0xAA, 200);
	EXPECT_TRUE(fourier_tag_detect(tag(cv::Rect(60, 0, 140, 200)).clone()).empty());
}
