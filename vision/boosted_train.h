// SPDX-License-Identifier: Apache-2.0
//
// Discrete AdaBoost over the spatio-chromatic weak trackers (thesis Algorithm 1, §5.2.2;
// training as in §9.1.1).  Samples are cells of frames, labelled +1 (target) or -1 from a box:
//
//   The thesis counts a tracker's output as correct "if the target location falls within the
//   boundary of the target region ... or is within +-10% of the original boundary size" (§9.1.1).
//   Per cell: +1 when the cell's centre is inside the box shrunk by label_margin (10 %) of its
//   width and height on every side, -1 when it is outside the box grown by the same margin; the
//   band between is left out (a response there is neither required nor an error).  Frames
//   without the target give negatives only.
//
// A pool of `candidates` weak trackers of all four types (random geometry and channels, seeded)
// is made once; block means of every sample are quantised to 1/256 for it.  Each round a random
// `per_round` of the pool is fitted to the weighted samples (thresholds, directions and sign by
// coordinate descent on the weighted error, exact per block over the 256 levels) and the best
// is kept: eps_m = weighted error (5.2), alpha_m = ln((1 - eps_m)/eps_m) (5.3), the weights of
// the samples it gets wrong grow by exp(alpha_m) (5.4).  Training stops after max_rounds, or
// when the training error of the strong classifier (5.5) improved by less than min_improvement
// over the last improvement_window rounds ("until the difference in improvement in the training
// error is less than 0.01", §9.1.1), or at zero training error, or when no candidate beats
// chance (§5.2.2: "any tracker that has more than 50 per cent error rate is discarded").
//
// Deterministic: the same samples, parameters and seed give the same model.  Single-threaded.
#ifndef DB_VISION_BOOSTED_TRAIN_H
#define DB_VISION_BOOSTED_TRAIN_H

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "boosted_model.h"

namespace db::vision {

struct BoostTrainParams {
	int max_rounds = 4000;          // thesis §9.1.1
	double min_improvement = 0.01;  // thesis §9.1.1's epsilon, training error (0..1)
	int improvement_window = 25;    // tunable: rounds over which the improvement is measured
	int min_rounds = 10;            // tunable: never stop by the improvement rule before this
	// tunable: never stop before this many weak trackers, not even at zero training error (an
	// easy target is separated by one weak tracker; more, each a different rule that also
	// separates the samples, make the margin a vote among them, which means something on
	// frames the training never saw).  With zero error left the weights stop changing, and the
	// random choice of candidates per round keeps the rules different.
	int min_weak = 1;
	// tunable: the weighted error alpha is computed from is at least this (alpha <= ln((1 -
	// e) / e)), so that a weak tracker without errors does not outvote all later ones.
	double min_error = 1e-10;
	int candidates = 1000;          // tunable: the pool of weak trackers
	int per_round = 100;            // tunable: pool members tried per round (0 = all)
	uint64_t seed = 1;
	int cells_across = 128;         // tunable: the cell grid (BoostModel::cells_across)
	int min_sum = 30;               // tunable: darker cells are neutral (BoostModel::min_sum)
	double label_margin = 0.10;     // thesis §9.1.1's +-10 %
	// Initial weights: 1/N for every sample (Algorithm 1, step 1) when false; when true each
	// class gets half the weight (the sampling already draws about as many of each).
	bool balance_classes = true;
	std::array<int, 4> type_weights{{1, 1, 1, 1}}; // relative frequency of types 1..4 in the pool
	std::array<int, 6> block_sides{{1, 2, 3, 4, 6, 8}}; // block sides n the pool draws from, cells
	std::string object = "target";  // written into the model
};

struct BoostRoundInfo {
	int round = 0, max_rounds = 0;
	double weighted_error = 0;  // eps_m of this round's weak tracker
	double training_error = 0;  // of the strong classifier so far
};

struct BoostTrainSummary {
	int rounds = 0;
	double training_error = 1;
	std::string stop_reason;          // "max_rounds", "improvement < ...", "zero training error", ...
	std::vector<double> error_curve;  // training error after each round
	size_t samples = 0, positives = 0;
};

class BoostTrainer {
public:
	explicit BoostTrainer(const BoostTrainParams &p = {});
	~BoostTrainer();
	BoostTrainer(const BoostTrainer &) = delete;
	BoostTrainer &operator=(const BoostTrainer &) = delete;

	// Samples of one frame (CV_8UC3) with the target's box (px, x, y top-left) or none
	// (visible = false).  At most max_pos positives and max_neg negatives, drawn at random (half
	// the negatives from around the box).  Returns the samples added (0 for a bad frame).
	int add_frame(const cv::Mat &bgr, const cv::Rect2d &box, bool visible, int max_pos,
		      int max_neg);
	// Online tuning (TUNETRACKER): cells with their centre in region are positive, cells outside
	// region grown by gap_frac of its size on every side are negative.
	int add_region(const cv::Mat &bgr, const cv::Rect2d &region, double gap_frac, int max_pos,
		       int max_neg);
	size_t samples() const;
	size_t positives() const;

	// Called after every round; return false to stop (e.g. a time budget).
	using Progress = std::function<bool(const BoostRoundInfo &)>;
	// Run AdaBoost.  0 with out set; -EINVAL with err when there are no samples of one class,
	// or no weak tracker was better than chance in round 1.
	int train(BoostModel &out, BoostTrainSummary &summary, std::string &err,
		  const Progress &progress = {});

private:
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

// Label of the cell centred at (cx, cy) px for a box, by the rule above: +1, -1, or 0 (the band).
int boost_cell_label(double cx, double cy, const cv::Rect2d &box, double margin);

} // namespace db::vision

#endif // DB_VISION_BOOSTED_TRAIN_H
