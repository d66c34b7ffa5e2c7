// SPDX-License-Identifier: Apache-2.0
//
// ArUco markers through OpenCV's aruco module (contrib 4.6), the RoboChat cards' default family,
// with parameters for water and a quality per detection that the dialog engine will use as the
// observation's confidence (marker_quality.h).  docs/vision.md compares it with AprilTag.
#ifndef DB_VISION_ARUCO_MARKERS_H
#define DB_VISION_ARUCO_MARKERS_H

#include <array>
#include <memory>
#include <vector>

#include <opencv2/core.hpp>

namespace db::vision {

struct ArucoParams {
	int dictionary = 0; // cv::aruco::DICT_4X4_50 (config/tokens.ini's [aruco] ids)
	// tunable: candidates are searched on an image pyramid (full, 1/2, 1/4, ... resolution),
	// each level thresholded once with an adaptive window of thresh_win px, instead of
	// OpenCV's default of three windows (3, 13, 23) at full resolution.  A fixed window at a
	// coarser level is a wider window on the scene, so a marker held close (large cells that
	// a small window cannot span) is found where it is small, and a distant one at full
	// resolution, at about half the default's thresholding and contour cost (docs/vision.md).
	// 15 px: in murky water a 9 px window lost the cards the veiling light had washed out
	// (water_scene renders at 3.5 m: 2 of 12 found, against 12).
	int thresh_win = 15;
	// tunable: a pixel is dark when this many grey levels below its window's mean (OpenCV's
	// default 7; 10 needs a third fewer contours in textured ground but lost murky water's
	// cards at 3.5 m; 8 keeps them at 2.5 x OpenCV's default speed, where 7 gives 2.1 x).
	double thresh_offset = 8;
	int pyramid_levels = 4;
	// tunable: the smallest marker searched for at full resolution (side, px), and at each
	// coarser level (side at that level; markers smaller than this there were the finer
	// levels' to find).  12 px is a 4x4 marker's two pixels per cell.
	double min_side_px = 12;
	double min_side_coarse_px = 16;
	// tunable: one more full-resolution pass with a small window for markers of 8-16 px a side
	// (two or three pixels a cell), which the 15 px window misses: 20 of 20 found at 12 px where
	// the pyramid alone finds none; it costs about as much as the pyramid again, so only the
	// thorough preset (fiducials.h: divebuddy-tags detect) turns it on.
	bool small_marker_pass = false;
	int small_thresh_win = 7;
	double small_thresh_offset = 7;
	double small_min_side_px = 8;
	// Corners refined to sub-pixel accuracy at full resolution (the dialog does not need it;
	// pose and servoing do).
	bool subpixel = true;
	// tunable: a detection is kept only with at most this many bit errors against its word and at
	// least this contrast between its black border and the white margin (grey levels), both
	// measured again at full resolution: what OpenCV's error correction accepts in noise or silt
	// is not a card.
	int max_bit_errors = 1;
	double min_edge_contrast = 20;
	// tunable: the contrast at which a detection's quality stops growing (murky water halves it).
	double full_contrast = 80;
	// OpenCV's own detector with its default parameters, for comparison (the benchmark's
	// baseline): one full-resolution pass with its three windows; the gates above still apply.
	bool opencv_default = false;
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
	// The markers in an 8-bit grey, BGR or BGRA image, sorted by id.  Empty or odd images: none.
	// Reentrant: one detector may serve several threads.
	std::vector<ArucoDetection> detect(const cv::Mat &image) const;
	// A marker's image (white margin of one cell around it) for cards and tests.
	cv::Mat render(int id, int side_px) const;
	// The number of ids in the dictionary, and the dictionary (cv::aruco::PREDEFINED_DICTIONARY_NAME).
	int size() const;
	int dictionary() const;

private:
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

} // namespace db::vision

#endif
