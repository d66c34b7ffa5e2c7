// SPDX-License-Identifier: Apache-2.0
//
// The fused diver tracker "fourier-colour" (thesis ch. 4 conclusion: "Using these filters and
// training for a particular diver's flipper, robust color information can be incorporated in the
// Fourier tracking mechanism, and be directly used as an input to the UKF"; docs/fused-tracker.md).
//
// Two measurements per frame go into one UKF over the diver's body position in the image (px,
// Ukf<2, 2>, five sigma points as in §4.2.3):
//   colour   an online-tuned boosted tracker (boosted.h, init() trains it from the region) says
//            where the diver's colours are: the body position and box;
//   kick     the Fourier detector (fourier_tracker.h) says where something flutter-kicks at
//            1-2 Hz: the fins, which lie within a radius of the body (behind it, or ~1 box
//            beside it side on).
// Association: the colour measurement is taken while it stays near the filter's prediction; the
// kick detections near the colour box confirm it is the kicking diver (a support score), and,
// through the learned body-to-fin offset, also update the filter.  When the colour jumps away
// and the kick stays at the prediction (a same-coloured look-alike that does not kick, or a
// second diver crossing), the colour is rejected and re-positioned at the filter's estimate;
// when the colour is lost, kicks near the estimate carry the filter and a kick the colour model
// confirms there re-positions the colour tracker (re-acquisition).  The reported centre is the
// filter's, the box the colour tracker's (re-centred), the confidence combines both.
//
// Bad input never throws (tracker.h).  Not thread-safe: one tracker per thread.
#ifndef DB_VISION_FUSED_TRACKER_H
#define DB_VISION_FUSED_TRACKER_H

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "boosted.h"
#include "fourier_tracker.h"
#include "tracker.h"

namespace db::vision {

struct FusedTrackerParams {
	FourierParams fourier;  // the kick detector; fourier.fps must be the frames' rate
	BoostedParams colour;   // the colour tracker (online-tuned from init()'s region)
	// UKF, all lengths as fractions of the frame width (the same values hold at any resolution).
	double process_frac = 0.012;     // tunable: random-walk s.d. of the body per frame
	double colour_sigma_frac = 0.012; // tunable: colour measurement s.d. (/ its confidence)
	double kick_sigma_frac = 0.05;   // tunable: body-from-fins measurement s.d. (/ its score)
	double colour_gate_frac = 0.12;  // tunable: a colour centre further than this (+ 2 filter
	                                 // s.d.) from the prediction is a jump, not a step
	// A kick supports the colour box when its centre lies within the box grown by this x its
	// larger side (fins behind the body, or beside it side on) plus fin_radius_frac.
	double fin_radius_box = 0.6;     // tunable
	double fin_radius_frac = 0.04;   // tunable
	// Once that offset is learned, a kick agrees with a body position when the body it implies
	// (fins - offset) lies within agree_frac of it.  A colour centre the strong kick at the
	// prediction does not agree with, disagree_frames frames running, is a look-alike.
	double agree_frac = 0.07;        // tunable
	int disagree_frames = 2;         // tunable
	int lockout_frames = 10;         // tunable: after that, the colour is taken only within
	                                 // agree_frac of the estimate for this many frames
	double support_rate = 0.08;      // tunable: EMA weight per frame of the kick-support score
	double offset_rate = 0.1;        // tunable: EMA weight of the learned body-to-fin offset
	double max_offset_frac = 0.15;   // tunable: that offset is clamped to this length
	// Re-acquisition: while the colour is lost (or its support stays below reacquire_support),
	// a kick detection at least reacquire_score, that the colour model also finds (a probe
	// boosted tracker positioned there, confidence >= probe_confidence), re-positions the
	// colour tracker; kicks alone carry the filter for at most coast_frames.
	double reacquire_score = 0.35;   // tunable
	double reacquire_support = 0;    // tunable; 0 = off (tuning: a floor flicker the probe
	                                 // confirmed took the colour off a diver whose kick was unseen)
	double probe_confidence = 0.3;   // tunable
	int coast_frames = 15;           // tunable: frames without any measurement before lost
	double min_confidence = 0.15;    // found = confidence above this
	bool use_kick_updates = true;    // tunable: fins (with the learned offset) update the filter
};

class FusedDiverTracker : public Tracker {
public:
	explicit FusedDiverTracker(const FusedTrackerParams &p = {});
	~FusedDiverTracker() override;
	FusedDiverTracker(const FusedDiverTracker &) = delete;
	FusedDiverTracker &operator=(const FusedDiverTracker &) = delete;
	const char *name() const override { return "fourier-colour"; }
	// Trains the colour model on region (it should lie on the diver, tracker.h) and restarts
	// the kick history with this frame.  false with err for a bad frame or region (the colour
	// tracker's reasons; the previous state stays).  The first λ frames have no kick detections:
	// the colour alone carries the filter then.
	bool init(const cv::Mat &bgr, const cv::Rect &region, std::string &err) override;
	// centre: the filter's body position; box: the colour box centred there (the last one while
	// coasting); confidence: colour confidence and kick support combined, fading while coasting.
	TrackResult track(const cv::Mat &bgr) override;

	// Diagnostics of the last track(): the kick detections, the support score (0..1: how
	// often lately a kick was seen at the colour box), whether the colour measurement was
	// used, and re-positionings of the colour tracker since init().
	const std::vector<FourierDetection> &detections() const;
	double kick_support() const;
	bool colour_used() const;
	int repositions() const;

private:
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

} // namespace db::vision

#endif // DB_VISION_FUSED_TRACKER_H
