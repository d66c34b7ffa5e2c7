// SPDX-License-Identifier: Apache-2.0
//
// Visual trackers for following a diver (thesis §2.1.1-2.1.2, §2.2.1.1, §5.2.1): one interface, the
// three colour-based backends below, and, made by tracker_create() from their own headers:
//   boosted         the spatio-chromatic tracker of chapter 5 (vision/boosted.h)
//   fourier         the kicking-diver tracker of chapter 4 (vision/fourier_tracker.h)
//   fourier-colour  the two fused in one UKF (vision/fused_tracker.h)
//   csrt, kcf       OpenCV's, the baselines (vision/tracker_opencv.h)
//
//   blob       segmentation in normalised RGB (r = R/(R+G+B), g = G/(R+G+B)) between thresholds
//              learned as mean +- k*sigma of the target region, the largest connected component
//              near the last position wins (thesis "Color Blob Tracking").
//   histogram  a hue-saturation histogram of the target; fixed-size candidate windows visited in a
//              spiral around the last position, compared by the Bhattacharyya coefficient.
//   meanshift  back-projection of the same histogram and cv::meanShift from the last window.
//
// init() learns the target in a region of one frame (TUNETRACKER shows it in the centre of the
// view); the region should lie on the target (mostly target pixels), not around it.  track() is
// then called once per frame.  Frames are 8-bit BGR (CV_8UC3) of any size; the caller keeps
// ownership, nothing is kept between calls but the model and the last window.
//
// Bad input never throws: init() returns false with the reason in err (and keeps the previous
// model, if any); track() before a successful init() or on a bad frame returns found = false.
// Not thread-safe: one tracker per thread.
#ifndef DB_VISION_TRACKER_H
#define DB_VISION_TRACKER_H

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace db::vision {

struct TrackResult {
	bool found = false;     // the target is in view (confidence passed the backend's threshold)
	cv::Point2f centre;     // the target's centre, pixels of the frame; last known when !found
	cv::Rect2f box;         // its bounding box (blob) or the search window (histogram, meanshift)
	double confidence = 0;  // 0..1, comparable within a backend, not across backends
};

class Tracker {
public:
	virtual ~Tracker() = default;
	// The tracker_names() entry it is made by ("blob", "boosted", ...); a static string.
	virtual const char *name() const = 0;
	// Learn the target in region of bgr (CV_8UC3).  false with err when the frame is empty or of
	// another type, the region is empty or not wholly inside the frame, or it holds too few usable
	// (coloured, not dark) pixels.  A successful init replaces the previous model.
	virtual bool init(const cv::Mat &bgr, const cv::Rect &region, std::string &err) = 0;
	// One frame: where the target is now.  found = false before init, on a bad frame (also one
	// smaller than the search window), or when the target is lost (then centre/box are the last known ones and the search widens).
	virtual TrackResult track(const cv::Mat &bgr) = 0;
};

// For backends: the checks every init() and track() makes.  false with err ("empty frame", "frame
// must be 8-bit BGR (CV_8UC3) ...", "zero-size region", "region ... is not inside the WxH frame").
bool tracker_frame_ok(const cv::Mat &bgr, std::string &err);
bool tracker_region_ok(const cv::Mat &bgr, const cv::Rect &region, std::string &err);

// ---- colour blob ---------------------------------------------------------------------------------

struct BlobParams {
	double k_sigma = 2.5;          // tunable: thresholds are mean +- k_sigma * sigma of the region
	double min_halfwidth = 0.02;   // tunable: at least this much either side of the mean (flat targets)
	int min_sum = 40;              // tunable: pixels with R+G+B below this are too dark for colour
	int open_px = 3;               // tunable: morphological opening (speckle) kernel, 0 = off
	int close_px = 5;              // tunable: closing (holes) kernel, 0 = off
	int min_area_px = 30;          // tunable: smaller components are noise
	double search_radius_frac = 0.3; // tunable: components this far (x frame width) from the last centre are ignored
	double min_confidence = 0.15;  // tunable: below this the target is lost
	// A target of several parts of one colour (a diver's two fins, kicking in antiphase): the
	// components whose centroid lies within join_scale x sqrt(area of the largest) of its
	// centroid are one target; the result's box is their union and its centre the box's centre
	// (between the fins: the kick moves each fin up and down, not the pair's middle).  Scaled
	// by the part's size, so the same value holds at any range.  0: the largest component alone.
	double join_scale = 0;         // tunable
	// The confidence's area term compares the blob with a reference area, the learned one; a
	// target whose area changes by itself (fins face-on, then edge-on, twice a kick; a diver
	// swimming off) would fall below min_confidence while in plain view.  With area_adapt > 0
	// the reference moves this fraction of the way to each found blob's area (per frame).
	double area_adapt = 0;         // tunable: 0..1; 0: the learned area stays the reference
};

class BlobTracker : public Tracker {
public:
	explicit BlobTracker(const BlobParams &p = {});
	~BlobTracker() override;
	BlobTracker(const BlobTracker &) = delete;
	BlobTracker &operator=(const BlobTracker &) = delete;
	const char *name() const override { return "blob"; }
	bool init(const cv::Mat &bgr, const cv::Rect &region, std::string &err) override;
	TrackResult track(const cv::Mat &bgr) override;
	// The box of the largest component (the part the colour was learned on) in the last frame
	// the target was found in (init's, before any); the same as track()'s box when join_scale
	// is 0.  A model learned again should be learned on it, not on the middle of a joined box
	// (a diver's wetsuit between the fins).
	cv::Rect2f part_box() const;
	// Learn the colour again from the target's own pixels on the last frame (its largest part's,
	// not its box's: a thin fin's box is mostly water): the band moves to their mean and keeps
	// its width and the confidence's area.  Refused,
	// with err, when the last frame did not find the target or the new colour lies more than
	// max_drift (normalised rg) from the one init() learned: a model that creeps a little each
	// time would end on the background.
	bool relearn(double max_drift, std::string &err);

private:
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

// ---- histogram + spiral search --------------------------------------------------------------------

// Shared by the histogram and mean-shift trackers: the hue-saturation histogram.
struct HsHistParams {
	int hue_bins = 30;   // tunable: of OpenCV's 0..180 hue
	int sat_bins = 32;   // tunable: of 0..256 saturation
	int min_sat = 40;    // tunable: greyer pixels have no reliable hue and are left out
	int min_val = 30;    // tunable: darker pixels likewise
	int min_pixels = 20; // init fails when the region has fewer usable pixels than this
};

struct HistogramParams {
	HsHistParams hist;
	double step_frac = 0.25;  // tunable: spiral step, x the window's smaller side
	int rings = 6;            // tunable: spiral rings while tracking (radius = rings * step)
	int lost_rings = 20;      // tunable: rings when the target was lost (re-acquisition)
	double accept = 0.95;     // tunable: the spiral stops at the first candidate this similar
	double lost_below = 0.5;  // tunable: best coefficient below this = lost
};

class HistogramTracker : public Tracker {
public:
	explicit HistogramTracker(const HistogramParams &p = {});
	~HistogramTracker() override;
	HistogramTracker(const HistogramTracker &) = delete;
	HistogramTracker &operator=(const HistogramTracker &) = delete;
	const char *name() const override { return "histogram"; }
	bool init(const cv::Mat &bgr, const cv::Rect &region, std::string &err) override;
	TrackResult track(const cv::Mat &bgr) override;

private:
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

// ---- mean shift -----------------------------------------------------------------------------------

struct MeanShiftParams {
	HsHistParams hist;
	// The window is the region scaled by this about its centre: on a uniformly coloured target a
	// window wholly inside it has no gradient to climb, so it must reach the target's edges.
	double window_scale = 2.0; // tunable: about the target's size when the region is its inside
	int max_iter = 10;        // tunable: cv::meanShift iterations per frame
	double eps_px = 1.0;      // tunable: cv::meanShift stops when the window moves less
	double lost_below = 0.25; // tunable: window mass / learned mass below this = lost
	// Background-weighted histogram (Comaniciu, Ramesh & Meer 2003): colours common in a ring
	// around the window (the water, the pool) are weighted down by min(1, b* / b(u)), b* the
	// smallest non-zero background bin, so a region that holds some background does not make the
	// window drift into the water.  The ring reaches this many window sizes out; 0 = off.
	double background_ring = 1.0; // tunable
};

class MeanShiftTracker : public Tracker {
public:
	explicit MeanShiftTracker(const MeanShiftParams &p = {});
	~MeanShiftTracker() override;
	MeanShiftTracker(const MeanShiftTracker &) = delete;
	MeanShiftTracker &operator=(const MeanShiftTracker &) = delete;
	const char *name() const override { return "meanshift"; }
	bool init(const cv::Mat &bgr, const cv::Rect &region, std::string &err) override;
	TrackResult track(const cv::Mat &bgr) override;

private:
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

// "blob", "histogram" or "meanshift" with default parameters; nullptr and err listing the names
// otherwise.
std::unique_ptr<Tracker> tracker_create(const std::string &name, std::string &err);

// What some trackers need to know besides their name.
struct TrackerOptions {
	double fps = 0;    // the frames' rate, Hz; 0 = the tracker's default (15).  The Fourier
			   // tracker's kick band is in Hz, so it must know the rate.
	std::string model; // a model file for a tracker trained offline ("boosted": divebuddy-train);
			   // "" = none (the boosted tracker then learns from the init() frame)
};
// As above, with options: nullptr and err when the model cannot be loaded (file:line: why) or
// the tracker takes no model file.
std::unique_ptr<Tracker> tracker_create(const std::string &name, const TrackerOptions &opt,
					std::string &err);
// Every name tracker_create() takes, in the order tools list them (divebuddy-eval runs them all).
std::vector<std::string> tracker_names();

} // namespace db::vision

#endif // DB_VISION_TRACKER_H
