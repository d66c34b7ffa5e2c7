// SPDX-License-Identifier: Apache-2.0
//
// Ground truth for tracker training and evaluation (divebuddy-train, divebuddy-eval): per video
// frame, where each labelled object is.  Two formats are read, told apart by their content:
//
//   divebuddy  the simulator's camera truth (sim/recorder.h, "# divebuddy camera ground truth"):
//              objects "diver" and every target by name (a second diver is a target too); the
//              camera line gives the frame size and rate.
//   boxes      one line per frame, the common hand-labelling format (OTB, VOT, CVAT exports):
//              "x,y,w,h" or "frame,x,y,w,h", separated by commas, blanks or tabs; '#' comments.
//              The object is called "target".  A frame where it is absent is "0,0,0,0" or has
//              NaN fields.  Without frame numbers, lines are frames 1, 2, 3 ...
//
// Boxes are pixels of the frame, x, y the top-left corner; frame numbers count from 1 (the
// video's first frame is 1).
#ifndef DB_VISION_GROUND_TRUTH_H
#define DB_VISION_GROUND_TRUTH_H

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace db::vision {

struct TruthObject {
	std::string name;       // "diver", a target's name, or "target" (boxes format)
	bool visible = false;   // in view in this frame; box is empty when not
	cv::Rect2d box;         // px
	double distance_m = -1; // camera to the object, m; -1 when the file does not say
	double kick_hz = -1;    // the diver's kick frequency; -1 when not given
};

struct TruthFrame {
	uint64_t frame = 0; // from 1
	uint64_t t_us = 0;  // divebuddy format only (0 otherwise)
	std::vector<TruthObject> objects;
	// The object of that name in this frame, or nullptr.
	const TruthObject *find(const std::string &name) const;
};

struct TruthSequence {
	std::string format;          // "divebuddy" or "boxes"
	int width = 0, height = 0;   // from the file's camera line; 0 when unknown
	double fps = 0;              // likewise
	std::vector<TruthFrame> frames; // in file order
	// Frame n (from 1), found by number; nullptr when the file has no line for it.
	const TruthFrame *at(uint64_t frame) const;
	// The names of the objects, in order of first appearance.
	std::vector<std::string> object_names() const;
};

// Read path into out.  0; -ENOENT when it cannot be opened; -EINVAL with err "path:LINE: what
// is wrong (expected ...)" on a malformed line (nothing is returned then).
int truth_load(const std::string &path, TruthSequence &out, std::string &err);
// The same from text already in memory; name is used in messages.
int truth_parse(const std::string &text, const std::string &name, TruthSequence &out,
		std::string &err);

} // namespace db::vision

#endif // DB_VISION_GROUND_TRUTH_H
