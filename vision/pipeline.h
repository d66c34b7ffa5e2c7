// SPDX-License-Identifier: Apache-2.0
//
// The vision stack's perception pipeline as far as tokens: each camera frame through the fiducial
// detectors (fiducials.h), the mapped markers as token sightings (tokens.h: a Fourier tag only
// when all 8 bits are known), and the debouncer, which says when a card counts.  Plus what
// divebuddy-vision needs around it: its configuration file (config/vision.ini), the console line
// of an accepted token, and the overlay drawn for --show and --record.
//
// Frames come from a FrameSource (frame_source.h); what happens to an accepted token (printed,
// sent to the control stack) is the caller's business.
#ifndef DB_VISION_PIPELINE_H
#define DB_VISION_PIPELINE_H

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "fiducials.h"
#include "frame_source.h"
#include "tokens.h"

namespace db::vision {

// config/vision.ini: every key, with its default.  Paths are as given (relative ones to the
// working directory, like every other divebuddy config).
struct VisionConfig {
	// [camera]
	std::string source;            // a FrameSource spec (frame_source.h); "" = none configured
	FrameSourceParams camera;      // width, height, fps, reconnect_ms, loop
	// [fiducials]
	std::string families = "aruco apriltag fourier"; // parse_families() syntax
	FiducialConfig fiducials;      // what families says
	// [tokens]
	std::string token_map = "config/tokens.ini";
	TokenDebounceParams debounce;  // stable_frames, gone_frames
};

// Load path into cfg; a key the file does not set takes its default (vision_config_defaults).
// false with err = "FILE:LINE: [section] key: what is wrong (what is expected)" for
// an unknown key, a bad value, a missing file or a bad family list.
bool vision_config_load(const std::string &path, VisionConfig &cfg, std::string &err);

// The defaults every key takes when a file does not set it (as in config/vision.ini).
VisionConfig vision_config_defaults();

// A frame the pipeline will not look at: empty, not 8-bit BGR, or an implausible size.
constexpr int kMinFrameSide = 16;   // below this no card can be read
constexpr int kMaxFrameSide = 8192; // above this it is not a camera we have
bool frame_is_usable(const cv::Mat &bgr);

// A token the debouncer accepted, with the marker that showed it (the best-quality sighting of
// that token in the accepting frame).
struct AcceptedToken {
	std::string token;
	MarkerFamily family = MarkerFamily::Aruco;
	int marker_id = -1;
	double quality = 0;
	uint64_t frame_seq = 0, timestamp_us = 0;
};

// "token: PLUS (aruco 12, quality 0.87)": the vision stack's console line for it.
std::string token_line(const AcceptedToken &t);

// One frame's result.
struct FrameReport {
	std::vector<Marker> markers;     // every detection, in Fiducials::detect's order
	std::vector<std::string> tokens; // per marker: its token, "" when not mapped or incomplete
	bool accepted = false;           // a token was accepted in this frame
	AcceptedToken token;             // ... this one
};

struct PipelineStats {
	uint64_t frames = 0;     // looked at
	uint64_t bad_frames = 0; // skipped: frame_is_usable said no
	uint64_t markers = 0;    // detections, over all frames
	uint64_t sightings = 0;  // ... of mapped, complete markers
	uint64_t accepted = 0;   // tokens accepted
};

class TokenPipeline {
public:
	// Throws std::invalid_argument for a family or dictionary Fiducials does not know.
	TokenPipeline(const FiducialConfig &fiducials, const TokenMap &map, const TokenDebounceParams &debounce);
	~TokenPipeline();
	TokenPipeline(const TokenPipeline &) = delete;
	TokenPipeline &operator=(const TokenPipeline &) = delete;

	// One frame.  false (and out cleared, nothing else changed but the bad-frame count) when the
	// frame is not usable; a bad frame is not a frame without cards, so it does not move the
	// debouncer either way.
	bool process(const Frame &frame, FrameReport &out);
	// Forget the debouncer's state (a source that restarted: its first frame is a new view).
	void reset();
	const PipelineStats &stats() const;
	const std::string &last_accepted() const;

private:
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

// Draw the overlay onto bgr (8-bit BGR, modified in place): each marker's outline, family and id,
// its token and quality; the last accepted token (highlighted in the frame that accepted it) and
// the frame rate in the top-left corner.
void draw_overlay(cv::Mat &bgr, const FrameReport &r, const std::string &last_token, double fps);

} // namespace db::vision

#endif
