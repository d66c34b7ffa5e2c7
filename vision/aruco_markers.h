// SPDX-License-Identifier: Apache-2.0
//
// ArUco markers through OpenCV's aruco module (contrib 4.6), the RoboChat cards' default family,
// with parameters for water and a quality per detection that the dialog engine will use as the
// observation's confidence.  The first step of issue 6's fiducials: AprilTag through libapriltag
// and the measured comparison of the two come next (docs/vision.md).
#ifndef DB_VISION_ARUCO_MARKERS_H
#define DB_VISION_ARUCO_MARKERS_H

#include <array>
#include <memory>
#include <vector>

#include <opencv2/core.hpp>

namespace db::vision {

struct ArucoParams {
	int dictionary = 0; // cv::aruco::DICT_4X4_50 (config/tokens.ini's [aruco] ids)
	// tunable: adaptive threshold windows (px, odd).  Water's uneven light and backscatter want a
	// wider range than OpenCV's default 3..23: cards held close fill large windows.
	int thresh_win_min = 5, thresh_win_max = 45, thresh_win_step = 10;
	// tunable: the smallest marker, as a fraction of the image's larger side (OpenCV's default
	// 0.03 loses a 20 px marker in a 1024 px frame).
	double min_perimeter_rate = 0.015;
	// Corners refined to sub-pixel accuracy (the dialog does not need it; pose and servoing do).
	bool subpixel = true;
	// tunable: a detection is kept only with at most this many bit errors against its word and at
	// least this contrast between its black border and the white margin (grey levels): what
	// OpenCV's error correction accepts in noise or silt is not a card.
	int max_bit_errors = 1;
	double min_edge_contrast = 20;
	// tunable: the contrast at which a detection's quality stops growing (murky water halves it).
	double full_contrast = 80;
};

struct ArucoDetection {
	int id = -1;
	std::array<cv::Point2f, 4> corners; // OpenCV's order: clockwise from the marker's top-left
	// Quality: bit errors of the sampled code against the dictionary's word (0 best), the side in
	// pixels (the mean of the four), the contrast between the black border and the white margin
	// (grey levels), and their combination in [0, 1] (quality()).
	int bit_errors = 0;
	double side_px = 0, edge_contrast = 0;
	double quality = 0;
};

class ArucoMarkers {
public:
	explicit ArucoMarkers(const ArucoParams &p = {});
	~ArucoMarkers();
	ArucoMarkers(const ArucoMarkers &) = delete;
	ArucoMarkers &operator=(const ArucoMarkers &) = delete;
	// The markers in an 8-bit grey or BGR image, sorted by id.  Empty or odd images: none.
	std::vector<ArucoDetection> detect(const cv::Mat &image) const;
	// A marker's image (white margin of one cell around it) for cards and tests.
	cv::Mat render(int id, int side_px) const;

private:
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

} // namespace db::vision

#endif
