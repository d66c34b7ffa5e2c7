// SPDX-License-Identifier: Apache-2.0
//
// Following a diver (docs/servo.md): a Tracker (vision/tracker.h, chosen by name) fed every camera
// frame, TUNETRACKER's learning of the target shown in the centre of the view, and the visual servo
// (vision/servo.h) that turns the tracked position into the executive's TrackerSetpoint.  This is
// the executive's TrackerControl (vision/executive.h); Programmer owns one.
//
// Frames: on_frame() from the vision loop's thread, the same thread as the executive's calls (not
// thread-safe).  Each frame is downscaled by `scale` (INTER_AREA) before the tracker sees it: the
// colour trackers cost about their pixel count, and at half size a 720x480 frame tracks in a few
// milliseconds, inside a 15 fps loop that also reads cards.  Coordinates given out (last())
// are the full frame's.
//
// TUNETRACKER (tune()): from the next frame on, the central region (tune_region_frac of the frame
// each way) is searched for the largest patch of a colour the rest of the view has little of
// (saturated, not dark, its hue rare outside the region and four times commoner inside: the
// diver's fins against the water); the
// tracker learns the inside of that patch and must then track it for tune_frames frames in a row,
// each centre within tune_max_jump_frac of the width of the last, or the learning starts over on
// the next frame (a whole-object tracker, follow_tracker_whole(), learns the middle half of the
// diver's body round that patch instead: follow_pick_body()).  tuned() says when it held; it stays tuned (also between programs) until the
// next tune().  The executive gives up after its tune_timeout_s.
#ifndef DB_VISION_FOLLOW_H
#define DB_VISION_FOLLOW_H

#include <functional>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

#include "executive.h"
#include "servo.h"
#include "tracker.h"

namespace db::vision {

struct FollowParams {
	// The tracker by name: "blob" (default), "histogram", "meanshift", tracker_create()'s others
	// ("boosted", "fourier-colour", ...: docs/servo.md has them measured), or any name registered
	// with follow_tracker_factory.  Default blob: the thesis's colour blob tracker, and the one of
	// the three whose box is the target's own (its size gives the range); histogram and
	// mean-shift report their fixed search window, so the servo swims at cruise_surge with them.
	std::string tracker = "blob";
	int size_from_box = -1;         // the tracker's box measures the target: 1 yes, 0 no, -1 auto (blob, boosted, fourier-colour)
	// What TUNETRACKER learns (follow_tracker_whole()): 0 a patch, the inside of the rare-hue patch
	// (the fins: a colour tracker wants pixels of one colour); 1 the body, the middle half of the
	// box of what stands out from the water around that patch (a whole-object tracker learns the
	// diver's appearance, and centres the diver); -1 auto: body for whole-object trackers.
	int tune_target = -1;
	// The size the servo keeps: 0 sqrt(box area), 1 the box height, -1 auto: height for
	// whole-object trackers (a diver's box is 2-3x wider side-on than from behind; its height
	// changes little with the heading), area for the others.
	int size_measure = -1;
	// Where the servo points: 0 the tracked box's centre; 1 the diver's body round it
	// (follow_body_round(): a patch tracker holds the fins, which trail a diver seen side on by
	// most of her length); -1 auto: the body for patch trackers, the box for whole-object ones.
	int aim = -1;
	double scale = 0.5;             // tunable: frames downscaled by this before tracking (cost), (0, 1]
	double tune_region_frac = 0.5;  // tunable: TUNETRACKER searches the central region this fraction of the frame
	int tune_frames = 8;            // tunable: tracked this many frames in a row after learning = tuned
	double tune_max_jump_frac = 0.25; // tunable: ... each centre within this x width of the last
	double tune_min_area_frac = 0.002; // tunable: the patch learned covers at least this of the frame
	double tune_max_bg_share = 0.03;   // tunable: its hue bin holds at most this share of the pixels outside the region
	int tune_min_sat = 60;          // tunable: pixels less saturated than this are not a colour
	int tune_min_val = 40;          // tunable: nor darker ones
	// The water takes red first, so a target's colour shifts as its range and depth change: the
	// model is learned again on the inside of the tracked box every relearn_frames frames while the
	// tracker is sure of it (and kept when that learning fails).  0: never.  Whole-object trackers
	// learn once (follow_tracker_whole()): their init() trains a model (100-300 ms for boosted)
	// and restarts the Fourier kick history, so they are never relearned.
	int relearn_frames = 15;        // tunable
	double relearn_min_confidence = 0.3; // tunable
	// The blob learns again from the fins' own pixels (BlobTracker::relearn), never further than
	// this from the colour TUNETRACKER learned (normalised rg): learned on the inside of its box,
	// the colour crept onto the water and the floor within a minute.
	double relearn_max_drift = 0.05; // tunable
	// The blob tracker as made for following ([blob] in config/servo.ini): a wider colour band and
	// a lower confidence floor than tracker.h's defaults, because the diver's fins change colour
	// with range and shape with every kick (rendered pool: the defaults lose them within 1 m).
	BlobParams blob = [] {
		BlobParams b;
		b.k_sigma = 4.0;        // tunable
		b.min_halfwidth = 0.06; // tunable
		b.min_confidence = 0.05; // tunable
		b.min_area_px = 20;     // tunable: a fin at 7 m is about 15 px at half size (30 lost her there, 15 the short follow)
		b.open_px = 0;          // tunable: a fin seen edge-on is 2-3 px thick at half size; an opening erases it
		b.area_adapt = 0.1;     // tunable: the fins' area swings with the kick and falls with range
		b.join_scale = 10;      // tunable: both fins are one target (their middle does not kick)
		return b;
	}();
	ServoParams servo;
};

// The trackers FollowTracker can make by name: "blob" with p.blob, the others of tracker_create
// with their defaults, and whatever is registered here first (the Fourier tracker:
// follow_tracker_register("fourier", [] { return std::make_unique<FourierTracker>(); })); a
// registered name takes precedence.  nullptr and err listing the names for an unknown one.
using TrackerMaker = std::function<std::unique_ptr<Tracker>()>;
void follow_tracker_register(const std::string &name, TrackerMaker make);
std::unique_ptr<Tracker> follow_tracker_make(const std::string &name, const FollowParams &p, std::string &err);

// Whole-object trackers, by name (the tracker's name()): boosted, fourier, fourier-colour, csrt,
// kcf learn the target's appearance from a box on it and track the whole of it; blob, histogram
// and meanshift (and unknown names) track a colour learned from a patch.  TUNETRACKER's region
// (tune_target), the size (size_measure) and relearning follow this.
bool follow_tracker_whole(const std::string &name);

// Load config/servo.ini ([tracker], [yaw], [depth], [range], [lost]; docs/servo.md) over the
// defaults in p.  false with err "path:line: [section] key: what is wrong" on a bad file; a file
// that cannot be opened is an error too (the caller decides whether a missing default file is).
bool follow_config_load(const std::string &path, FollowParams &p, std::string &err);

class FollowTracker : public TrackerControl {
public:
	// The tracker named in p; nullptr with err when the name is unknown or p is out of range.
	static std::unique_ptr<FollowTracker> create(const FollowParams &p, std::string &err);
	// With a tracker of the caller's (tests, or one not registered by name).
	FollowTracker(const FollowParams &p, std::unique_ptr<Tracker> tracker);
	~FollowTracker() override;
	FollowTracker(const FollowTracker &) = delete;
	FollowTracker &operator=(const FollowTracker &) = delete;

	// One camera frame (CV_8UC3 BGR) taken at t_s; the caller keeps it.  Tunes while tune()
	// asked for it, tracks once tuned, and feeds the servo while following.
	void on_frame(const cv::Mat &bgr, double t_s);

	bool tune(double t_s, std::string &why) override;
	bool tuned() const override;
	bool follow(bool on, double t_s, std::string &why) override;
	bool target_visible() const override;
	// While following and the servo has not given up: its output (also while it holds or
	// searches for a lost target: zero motion, or the search's yaw).
	bool setpoint(double t_s, TrackerSetpoint &out) override;
	bool take_report(std::string &line) override;

	bool tuning() const;
	bool following() const;
	const char *tracker_name() const;
	// The last frame's result in full-frame pixels (found = false before tuning).
	const TrackResult &last() const;
	// The body the servo pointed at on the last frame (aim), full-frame pixels; false when it
	// pointed at the tracked box.
	bool last_aim(cv::Rect2f &body) const;
	const Servo &servo() const;

private:
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

// TUNETRACKER's choice of what to learn in bgr: the inside of the largest patch of a colour rare
// outside the central region (FollowParams' tune_*).  false with why when there is none.
bool follow_pick_target(const cv::Mat &bgr, const FollowParams &p, cv::Rect &region, std::string &why);
// TUNETRACKER's choice for a whole-object tracker: that patch found first (it says which thing in
// the centre is the diver), then the pixels that stand out from the water beside them row by row
// (the suit, the fins, the skin), joined, and the component holding the patch; region = the
// middle half of its box (as divebuddy-eval initialises these trackers from truth).  body, when
// given, gets the whole box.  false with why when there is no patch or the body is the background.
bool follow_pick_body(const cv::Mat &bgr, const FollowParams &p, cv::Rect &region, std::string &why,
		      cv::Rect *body = nullptr);
// The diver's body round a patch known to be hers (the fins, the tracked box): the pixels
// within 1.5x the patch's larger side of it that stand out from their row's water (modelled on
// that window's left and right edges), joined by a closing, and the component holding the
// patch's centre.  false with why when there is none or it is the background (more than 0.3 of
// the frame or 0.8 of that window; letting the servo's aim take up to 0.6 let the floor in).
// TUNETRACKER's body pick and the servo's aim (FollowParams::aim) both use it.
bool follow_body_round(const cv::Mat &bgr, const cv::Rect &patch, cv::Rect &body, std::string &why);

} // namespace db::vision

#endif
