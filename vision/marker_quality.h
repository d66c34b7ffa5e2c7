// SPDX-License-Identifier: Apache-2.0
//
// One input rule for every detector, and one quality rule for the square markers (ArUco and
// AprilTag), so that the dialog engine reads the same confidence from either family: each bit error costs a third, a marker under 20 px a
// side or with less than full_contrast grey levels between its black border and white margin is
// proportionally less sure.
#ifndef DB_VISION_MARKER_QUALITY_H
#define DB_VISION_MARKER_QUALITY_H

#include <algorithm>

#include <opencv2/imgproc.hpp>
namespace db::vision {

// tunable: the side (px) at which a square marker's quality stops growing with size.
constexpr double kMarkerFullSidePx = 20.0;

inline double square_marker_quality(int bit_errors, double side_px, double edge_contrast, double full_contrast)
{
	double q = std::max(0.0, 1.0 - bit_errors / 3.0);
	q *= std::min(1.0, side_px / kMarkerFullSidePx);
	q *= std::clamp(edge_contrast / full_contrast, 0.0, 1.0);
	return q;
}

// The detectors' one input rule: an 8-bit grey, BGR or BGRA image of at least 8 x 8 px, as grey
// in grey (a view of image when it is grey already).  false for anything else: no detection.
inline bool marker_input_grey(const cv::Mat &image, cv::Mat &grey)
{
	if (image.empty() || image.depth() != CV_8U || image.rows < 8 || image.cols < 8)
		return false;
	switch (image.channels()) {
	case 1: grey = image; return true;
	case 3: cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY); return true;
	case 4: cv::cvtColor(image, grey, cv::COLOR_BGRA2GRAY); return true;
	default: return false;
	}
}

} // namespace db::vision

#endif
