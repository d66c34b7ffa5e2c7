// SPDX-License-Identifier: Apache-2.0
//
// Tracker evaluation (divebuddy-eval, docs/evaluation.md): run a Tracker over a video or a folder
// of images, write what it reported per frame as CSV, and score that against ground truth
// (vision/ground_truth.h: the simulator's truth or hand-labelled x,y,w,h boxes).
//
// Metrics, over the frames that have a truth line (frame numbers from 1, the video's order):
//   visible    the object is in view (truth box present)
//   correct    visible, the tracker found it, and its centre is within accuracy_frac (10 %) of
//              the frame width of the truth box's centre
//   accuracy   correct / visible                                   (thesis Fig. 9.4(a))
//   mean IoU   over the visible frames, intersection over union of the reported and the truth
//              box, 0 when the tracker reported nothing
//   false positive  the tracker reported a target (found) where there is none: the object is not
//              in view, or the reported box misses it entirely (IoU 0) with the centre error
//              above the accuracy threshold                        (thesis Fig. 9.4(b))
//   false_positive_rate  false positives / scored frames
//   lost       visible but not found
//   fps        scored frames / the time spent in Tracker::track() (and init()), from the CSV's ms
//
// Nothing here throws on bad input: errors come back as negative errno with err naming the file.
#ifndef DB_VISION_EVAL_H
#define DB_VISION_EVAL_H

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "ground_truth.h"
#include "tracker.h"

namespace db::vision {

// ---- frames from a video or a folder ---------------------------------------------------------

// "frame2.png" before "frame10.png": digit runs compare as numbers, the rest byte by byte
// (case-insensitively; ties broken by the plain byte order so the order is total).
bool eval_natural_less(const std::string &a, const std::string &b);

// The image files of dir (by extension: png jpg jpeg bmp tif tiff ppm pgm pnm webp, any case), in
// natural order, as dir/name.  0, -ENOENT when dir cannot be read, -ENODATA when it holds none.
int eval_list_images(const std::string &dir, std::vector<std::string> &out, std::string &err);

// A video file (whatever OpenCV's videoio reads) or a folder of images, frame by frame, as 8-bit
// BGR.  Grey, 16-bit and 4-channel images are converted; a frame that cannot be decoded (or has
// more than kEvalMaxPixels) comes back empty with ok = true, so the numbering stays in step with
// the truth.
constexpr int64_t kEvalMaxPixels = 50'000'000; // tunable: larger frames are skipped, not decoded
class EvalSource {
public:
	EvalSource();
	~EvalSource();
	EvalSource(const EvalSource &) = delete;
	EvalSource &operator=(const EvalSource &) = delete;
	// 0; -ENOENT (no such file), -EINVAL (not a video OpenCV can read, or no frames); err names it.
	int open(const std::string &path, std::string &err);
	// The next frame into bgr (empty when that one was bad; warning says why).  false at the end.
	bool next(cv::Mat &bgr, std::string &warning);
	double fps() const;           // the video's rate; 0 for folders or when the file has none
	bool is_folder() const;
	long frames_hint() const;     // frames in the folder, or the container's count (may be 0)

private:
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

// ---- tracking ---------------------------------------------------------------------------------

struct EvalRow {
	uint64_t frame = 0; // from 1
	double t_s = 0;     // (frame - 1) / fps
	bool found = false;
	cv::Rect2f box;     // x, y, w, h; zero when the tracker never ran
	cv::Point2f centre;
	double confidence = 0;
	double ms = 0;      // time in init() (the first frame) or track()
};

struct EvalTrackParams {
	std::string tracker;    // a tracker_names() entry
	std::string input;      // video or folder
	double fps = 0;         // > 0 overrides the source's rate (needed for folders)
	bool have_init = false; // init from init_box on frame init_frame (1 unless given) ...
	cv::Rect init_box;
	uint64_t init_frame = 1;
	const TruthSequence *truth = nullptr; // ... or from the first visible box of object
	std::string object;     // "" = the truth's first object
	double init_scale = -1; // the init box is scaled by this about its centre; < 0 = the
				// tracker's default (eval_default_init_scale)
	int min_init_px = 8;    // tunable: truth boxes smaller than this a side are not used to init
	long max_frames = 0;    // > 0: stop after this many
	std::string model;      // a model file (boosted: divebuddy-train's); "" = none
};

// The init-box scale each tracker learns best from: the colour trackers want a region lying on
// the target (tracker.h), so they get the middle half of the box; template trackers (csrt, kcf)
// the box itself.
double eval_default_init_scale(const std::string &tracker);

// Run p.tracker over p.input.  rows gets one row per frame read.  0; -ENOENT/-EINVAL with err
// (the input, the tracker name, no visible truth box, an init box outside the frame...).
// warnings collects non-fatal problems (bad frames, init retried).
// fps_out: the rate used for t_s (p.fps, else the source's, else 0); size_out: the frame size.
int eval_track(const EvalTrackParams &p, std::vector<EvalRow> &rows, double &fps_out,
	       cv::Size &size_out, std::vector<std::string> &warnings, std::string &err);

// The CSV: a '#' comment line (tracker, input, fps, frame size), the header
//   frame,t_s,found,cx,cy,x,y,w,h,confidence,ms
// and one line per frame.
extern const char kEvalCsvHeader[];
int eval_write_csv(const std::string &path, const std::vector<EvalRow> &rows,
		   const std::string &tracker, const std::string &input, double fps,
		   cv::Size size, std::string &err);
// Read one back: rows; tracker, fps and size from the comment when there ('' / 0 otherwise).
// -ENOENT, or -EINVAL with "path:LINE: what" on a malformed line.
int eval_read_csv(const std::string &path, std::vector<EvalRow> &rows, std::string &tracker,
		  double &fps, cv::Size &size, std::string &err);

// ---- scoring ----------------------------------------------------------------------------------

struct EvalScore {
	std::string tracker, sequence, object;
	long frames = 0;          // scored (rows with a truth line)
	long visible = 0;
	long correct = 0;
	long false_positives = 0;
	long lost = 0;
	double accuracy = 0;      // correct / visible (0 when nothing is visible)
	double mean_iou = 0;
	double false_positive_rate = 0;
	double mean_centre_error_px = -1; // over visible frames where found; -1 when none
	double fps = 0;           // processing rate; 0 when the CSV has no times
	double accuracy_frac = 0.1;
	int width = 0;            // frame width the threshold used
	std::vector<double> centre_error_px; // per row: -1 when not visible or not found
};

double eval_iou(const cv::Rect2d &a, const cv::Rect2d &b);

// Score rows against truth's object ("" = the first object).  width: the frame width for the
// threshold (0 = the truth's; the boxes format does not say, so then it must be given: -EINVAL).
// -EINVAL also for an unknown object.
int eval_score(const std::vector<EvalRow> &rows, const TruthSequence &truth,
	       const std::string &object, int width, EvalScore &out, std::string &err,
	       double accuracy_frac = 0.1);

std::string eval_score_json(const EvalScore &s);

// ---- report: tables and figures over many runs -------------------------------------------------

// results.jsonl lines, summary.md, summary.csv and the PNG figures (accuracy.png,
// false_positives.png, error_SEQUENCE.png) into out_dir.  descriptions: sequence -> one line.
int eval_report(const std::vector<EvalScore> &scores,
		const std::vector<std::pair<std::string, std::string>> &descriptions,
		const std::string &out_dir, std::string &err);

} // namespace db::vision

#endif
