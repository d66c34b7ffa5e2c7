// SPDX-License-Identifier: Apache-2.0
//
// Every fiducial family the vision stack reads, behind one call: ArUco (aruco_markers.h),
// AprilTag (apriltag_markers.h) and Fourier tags (fourier_tag.h), each detection as a Marker with
// the same quality fields, which the token stream (tokens.h), divebuddy-tags and the dialog read.
#ifndef DB_VISION_FIDUCIALS_H
#define DB_VISION_FIDUCIALS_H

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "apriltag_markers.h"
#include "aruco_markers.h"
#include "fourier_tag.h"
#include "tokens.h"

namespace db::vision {

struct Marker {
	MarkerFamily family = MarkerFamily::Aruco;
	std::string dictionary; // "DICT_4X4_50", "tag36h11", ... or "fourier8"
	// The marker's id.  A Fourier tag's is its payload when all 8 bits are known (complete);
	// otherwise the known high bits in place, the rest zero, and complete is false.
	int id = -1;
	bool complete = true;
	int known_bits = 0; // Fourier tags: bits known from the MSB down (0..8); square markers: 0
	// Square markers: the corners of the black square, the marker's top-left as printed first,
	// then clockwise in the image (OpenCV's order).  Fourier tags: the corners of the locating
	// border ellipse's bounding rotated rectangle, in the same order.
	std::array<cv::Point2f, 4> corners{};
	cv::Point2f centre;
	// Quality: bit errors corrected (square markers), side in pixels (a Fourier tag's border
	// diameter), contrast between black border and white margin in grey levels, and the
	// observation's confidence in [0, 1].
	int bit_errors = 0;
	double side_px = 0, edge_contrast = 0;
	double quality = 0;
};

struct FiducialConfig {
	bool use_aruco = true, use_apriltag = true, use_fourier = true;
	ArucoParams aruco;
	AprilTagParams apriltag;
	FourierTagDetectParams fourier;
	// More than one dictionary or family at once (divebuddy-tags detect reads whatever a
	// photograph shows): when not empty, these replace aruco.dictionary and apriltag.family, each
	// with the parameters above.
	std::vector<int> aruco_dictionaries;
	std::vector<std::string> apriltag_families;
	// tunable: a Fourier tag is reported with at least this many bits known: with none it is
	// only a dark ring on a light ground (a fish's eye, a capacitor seen from above).
	int fourier_min_known_bits = 1;
};

// ArUco dictionary names as OpenCV spells them ("DICT_4X4_50" ... "DICT_APRILTAG_36h11").
bool aruco_dictionary_from_name(const std::string &name, int &dictionary);
const char *aruco_dictionary_name(int dictionary); // "?" for an unknown value
const char *aruco_dictionary_names();              // space-separated, for error messages

// Parse a family list as the command line and config give it: comma- or space-separated items
// "aruco", "aruco:DICT_6X6_250", "apriltag", "apriltag:tag25h9", "fourier"; "all" is the three
// defaults (the cards' DICT_4X4_50, tag36h11 and Fourier tags); "any" is every family a
// photograph is likely to show (kAnyFamilies).  An item may repeat with other dictionaries (all
// are read).  Sets the use_* flags (only the listed families on) and the dictionaries; false
// with err naming the bad item and the accepted ones.
extern const char *const kAnyFamilies;
bool parse_families(const std::string &list, FiducialConfig &cfg, std::string &err);

// The thorough preset, for photographs read offline (divebuddy-tags detect): the same families,
// with ArUco's extra small-marker pass and AprilTag's quads sought at full resolution without
// blur (tags from 12 px a side: 18 of 20 found, against 4 with the real-time parameters).  About
// 3 x the real-time parameters' time.
FiducialConfig fiducials_thorough(FiducialConfig cfg);

class Fiducials {
public:
	// Throws std::invalid_argument for an unknown family or dictionary.
	explicit Fiducials(const FiducialConfig &cfg = {});
	~Fiducials();
	Fiducials(const Fiducials &) = delete;
	Fiducials &operator=(const Fiducials &) = delete;
	// Every marker of the enabled families in an 8-bit grey or BGR(A) image: ArUco, then
	// AprilTag, then Fourier tags, each dictionary by id.  Empty, tiny or odd images give none.
	// Not reentrant when AprilTag is enabled (apriltag_markers.h): one Fiducials per thread.
	std::vector<Marker> detect(const cv::Mat &image) const;
	const FiducialConfig &config() const;
	// The family's printable image of a marker (white margin included), about side_px across,
	// in its first dictionary; empty for an id the family does not have or a disabled family.
	cv::Mat render(MarkerFamily family, int id, int side_px) const;

private:
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

} // namespace db::vision

#endif
