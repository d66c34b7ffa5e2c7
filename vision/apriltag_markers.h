// SPDX-License-Identifier: Apache-2.0
//
// AprilTag markers through the AprilTag 3 library (Debian's libapriltag 3.3), with parameters for
// water and the same quality per detection as the ArUco cards (marker_quality.h).  Published
// underwater evaluations of fiducials found AprilTag the most robust system overall; the
// comparison measured here, on the same frames, is in docs/vision.md.
#ifndef DB_VISION_APRILTAG_MARKERS_H
#define DB_VISION_APRILTAG_MARKERS_H

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace db::vision {

struct AprilTagParams {
	// The family: tag36h11 (config/tokens.ini's [apriltag] ids), tag25h9, tag16h5, tag36h10,
	// tagStandard41h12, tagStandard52h13, tagCircle21h7, tagCircle49h12 or tagCustom48h12.
	std::string family = "tag36h11";
	// tunable: quads are found on an image decimated by this factor (the library's default, 2);
	// corners and codes are then read at full resolution.  1 finds smaller tags at 3 x the cost.
	float quad_decimate = 2.0f;
	// tunable: Gaussian blur (sigma, px of the decimated image) before segmentation; the
	// library's default is 0.  Sensor noise and silt speckle break the decimated image into
	// thousands of small clusters, each fitted for a quad: 0.6 halves the work on the pool's
	// frames (vision_detect_figures) and loses only tags under about 40 px.
	float quad_sigma = 0.6f;
	bool refine_edges = true;
	double decode_sharpening = 0.25;
	// Bits the library may correct (2 is its default for the families it ships).
	int max_hamming = 2;
	// tunable: a detection is kept only with at most this many corrected bits and at least this
	// contrast (grey levels) between the tag's black and white cells; see ArucoParams.
	int max_bit_errors = 1;
	double min_edge_contrast = 20;
	double full_contrast = 80;
	// tunable: the library's minimum difference between the white and black models of a quad
	// (its default 5; murky water's cards are grey on grey).
	int min_white_black_diff = 5;
	// tunable: the library's smallest pixel cluster worth fitting a quad to (its default 5) and
	// its corner candidates per cluster (default 10).  Sand ripples and silt make thousands of
	// small clusters; a tag's border at the smallest size we read has hundreds of pixels.
	int min_cluster_pixels = 40;
	int max_nmaxima = 10;
	int nthreads = 1; // the vision stack's pipeline gives detection one core
};

struct AprilTagDetection {
	int id = -1;
	// OpenCV's order, as ArucoDetection: the tag's top-left corner (as printed) first, then
	// clockwise in the image.  The corners are those of the black square.
	std::array<cv::Point2f, 4> corners;
	int bit_errors = 0;         // bits the library corrected
	double decision_margin = 0; // the library's own measure of decoding margin
	double side_px = 0, edge_contrast = 0;
	double quality = 0;
};

class AprilTagMarkers {
public:
	// Throws std::invalid_argument for an unknown family.
	explicit AprilTagMarkers(const AprilTagParams &p = {});
	~AprilTagMarkers();
	AprilTagMarkers(const AprilTagMarkers &) = delete;
	AprilTagMarkers &operator=(const AprilTagMarkers &) = delete;
	// The tags in an 8-bit grey, BGR or BGRA image, sorted by id.  Empty or odd images: none.  Not
	// reentrant: the library's detector keeps per-call state (its time profile, its worker
	// pool); use one AprilTagMarkers per thread.
	std::vector<AprilTagDetection> detect(const cv::Mat &image) const;
	// A tag's image with its white margin (the family's total width), about side_px across.
	cv::Mat render(int id, int side_px) const;
	// The number of ids in the family, and its name.
	int size() const;
	const std::string &family() const;
	// The families this build knows, space-separated (for error messages).
	static const char *known_families();

private:
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

} // namespace db::vision

#endif
