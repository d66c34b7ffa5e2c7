// SPDX-License-Identifier: Apache-2.0
//
// The boosted spatio-chromatic tracker (thesis ch. 5, §9.1; docs/boosted-tracker.md): an
// AdaBoost ensemble of weak colour trackers over normalised RGB (boosted_model.h) evaluated on a
// grid of cells; the cells the strong classifier calls target form a response map whose
// connected region nearest the last position (by score and distance) is the target.
//
// Two ways to get the ensemble:
//   offline  set_model() / load_model() with a model trained by divebuddy-train on labelled
//            sequences (config/trackers/diver.boost); init() then only sets the start position.
//   online   without a model, init() trains a quick one from that single frame (TUNETRACKER: the
//            region shown in the centre of the view is the target, the rest of the frame
//            background), bounded by online_max_rounds and online_budget_ms.
//
// track(): the classifier runs on the cells of a search window around the last position
// (window_scale x the last box, at least window_min_frac of the frame width), on the whole
// frame when lost or when whole_frame is set.  TrackResult: centre = the region's
// margin-weighted centroid, box = its bounding box (cells, in px), confidence = its mean
// normalised margin (0..1).  Frames are CV_8UC3 BGR of any size (a model is resolution-free:
// its geometry is in cells, the grid is cells_across wide).
//
// Bad input never throws (tracker.h).  Not thread-safe: one tracker per thread.  The online
// training reads a steady clock for its budget (the only clock read; give online_budget_ms <= 0
// for a purely round-bounded, deterministic tune).
#ifndef DB_VISION_BOOSTED_H
#define DB_VISION_BOOSTED_H

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "boosted_model.h"
#include "tracker.h"

namespace db::vision {

struct BoostedParams {
	// Online tuning (init() without an offline model).
	int cells_across = 128;         // tunable: the cell grid of an online model
	int min_sum = 30;               // tunable: darker cells are neutral (mean R+G+B of a cell)
	int online_max_rounds = 150;    // tunable: AdaBoost rounds at most
	double online_budget_ms = 0;    // tunable: and at most this long (<= 0: no time limit, the
					// default: the rounds bound it and the result does not depend
					// on the machine's load)
	int online_candidates = 400;    // tunable: pool of weak trackers
	int online_per_round = 60;      // tunable: tried per round
	double online_min_improvement = 0.002; // tunable: stop when the error improves less over
	int online_window = 20;                // this many rounds
	int online_min_weak = 25;       // tunable: at least this many weak trackers (BoostTrainParams::min_weak)
	double online_min_error = 0.01; // tunable: alpha <= ln(99) (BoostTrainParams::min_error)
	// tunable: block sides of the online pool, cells.  Small blocks learn the target's colours
	// and their local arrangement, not the silhouette of the one view in the tuning frame (a
	// diver seen from behind is not the diver side on).
	std::array<int, 6> online_block_sides{{1, 1, 2, 2, 3, 4}};
	double online_gap_frac = 0.5;   // tunable: negatives start this far (x region size) outside the region
	int online_max_pos = 200;       // tunable: positive cells sampled from the region (per variant)
	int online_max_neg = 800;       // tunable: negative cells sampled from the rest (per variant)
	int online_min_pos = 4;         // init fails when the region covers fewer cells
	// The tuning frame is also learned under these photometric variants (gain x per-channel
	// factors B, G, R), so that one frame teaches what the water does to colour with distance
	// and light (red lost first, dimmer, bluer); the thesis trains on synthetic data too (§5.2.2).
	// Sampling (online_max_pos/neg) is per variant.  Empty: the frame as it is only.
	std::vector<cv::Vec4f> online_variants{{1, 1, 1, 1},     {0.6f, 1, 1, 1},      {1, 1, 1, 0.5f},
	                                       {0.7f, 1, 0.9f, 0.35f}, {1, 0.8f, 1, 0.7f}};
	uint64_t seed = 1;
	// Tracking.
	double decision_margin = 0.0;   // tunable: cells whose normalised margin exceeds this are target
	double window_scale = 2.0;      // tunable: search window = last box x this ...
	double window_min_frac = 0.1;   // tunable: ... but at least this x frame width on a side
	bool whole_frame = false;       // search the whole frame every time
	// tunable: sigma of the preference for regions near the last centre, x the last box's
	// larger side (at least 0.05 x the frame width); while tracking, a region whose centre is
	// further than max_step x that side from the last centre is not the target (a look-alike
	// joining the target's region drags the centroid towards it, a step at a time)
	double proximity_frac = 0.5;
	double max_step = 0.75;
	int min_cells = 3;              // tunable: smaller regions are noise
	double min_confidence = 0.20;   // tunable: below this confidence the target is lost
	double max_growth = 4.0;        // tunable: a region may have at most this x the cells of the
	                                // last one (x those at init when re-acquiring)
	// Lost: the window grows by this x its tracking size per lost frame, around the last
	// position (still preferring regions near it) ...
	double lost_window_growth = 0.5; // tunable
	int reacquire_after = 8;         // tunable: ... until the whole frame is searched after this many
	// tunable: a target found while lost further than the last box's size from where it was
	// lost needs this confidence, and at most reacquire_growth x the cells it had at init.
	double reacquire_confidence = 0.6;
	double reacquire_growth = 2.0;
};

class BoostedTracker : public Tracker {
public:
	explicit BoostedTracker(const BoostedParams &p = {});
	~BoostedTracker() override;
	BoostedTracker(const BoostedTracker &) = delete;
	BoostedTracker &operator=(const BoostedTracker &) = delete;
	const char *name() const override { return "boosted"; }

	// An offline model (copied).  The tracker needs init() (the start position) afterwards.
	void set_model(const BoostModel &m);
	// boost_model_load + set_model: 0, or -ENOENT / -EINVAL with err "path:LINE: ..." (the
	// previous model, if any, stays).
	int load_model(const std::string &path, std::string &err);
	// Forget the offline model: the next init() tunes online again.
	void clear_model();
	bool has_offline_model() const;
	// The model in use (offline, or the one the last init() trained); empty before.
	const BoostModel &model() const;

	// With an offline model: checks the frame and region and starts tracking at the region.
	// Without: trains the online model from region (positive) and the rest of the frame.
	bool init(const cv::Mat &bgr, const cv::Rect &region, std::string &err) override;
	TrackResult track(const cv::Mat &bgr) override;

	// The last track()'s normalised margin per cell (CV_32F, cells_across wide; NaN outside
	// the search window), for tools and figures.  Empty before the first track().
	const cv::Mat &response() const;
	int cell_px() const; // of the last frame

private:
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

} // namespace db::vision

#endif // DB_VISION_BOOSTED_H
