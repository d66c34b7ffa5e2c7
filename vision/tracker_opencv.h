// SPDX-License-Identifier: Apache-2.0
//
// OpenCV's CSRT and KCF trackers (opencv_contrib's tracking module, cv::TrackerCSRT and
// cv::TrackerKCF) behind db::vision::Tracker: the evaluation's baselines (docs/evaluation.md).
//
// Unlike the colour trackers, these learn an appearance template from a box around the target:
// init()'s region is the target's bounding box.  Confidence: OpenCV 4.6 gives neither tracker a
// score, only update()'s bool, so confidence is 1 when update() succeeded and the box overlaps the
// frame, 0 otherwise (found likewise).  KCF reports failure when its response peak is weak; CSRT
// when its channel reliability falls below its threshold (psr_threshold).  When lost, centre and
// box are the last good ones; OpenCV keeps searching around its last estimate.
//
// Bad input never throws: OpenCV exceptions become init() false with err / track() found = false.
#ifndef DB_VISION_TRACKER_OPENCV_H
#define DB_VISION_TRACKER_OPENCV_H

#include <memory>
#include <string>

#include "tracker.h"

namespace db::vision {

struct OpenCvTrackerParams {
	int min_side_px = 8; // init fails on smaller regions (both trackers need some texture)
};

class CsrtTracker : public Tracker {
public:
	explicit CsrtTracker(const OpenCvTrackerParams &p = {});
	~CsrtTracker() override;
	CsrtTracker(const CsrtTracker &) = delete;
	CsrtTracker &operator=(const CsrtTracker &) = delete;
	const char *name() const override { return "csrt"; }
	bool init(const cv::Mat &bgr, const cv::Rect &region, std::string &err) override;
	TrackResult track(const cv::Mat &bgr) override;

	struct Impl;

private:
	std::unique_ptr<Impl> impl_;
};

class KcfTracker : public Tracker {
public:
	explicit KcfTracker(const OpenCvTrackerParams &p = {});
	~KcfTracker() override;
	KcfTracker(const KcfTracker &) = delete;
	KcfTracker &operator=(const KcfTracker &) = delete;
	const char *name() const override { return "kcf"; }
	bool init(const cv::Mat &bgr, const cv::Rect &region, std::string &err) override;
	TrackResult track(const cv::Mat &bgr) override;

	struct Impl;

private:
	std::unique_ptr<Impl> impl_;
};

} // namespace db::vision

#endif
