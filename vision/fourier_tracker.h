// SPDX-License-Identifier: Apache-2.0
//
// The Fourier diver tracker (thesis chapter 4, §4.2 "Tracking Biological Motion"; §9.2): a diver
// is found by the periodic luminance change of her flutter-kicking fins (1-2 Hz), not by colour,
// and followed with an Unscented Kalman Filter.  docs/fourier-tracker.md has the algebra.
//
//   FourierDetector  the frame is cut into a grid of boxes of κ = box_w_px x box_h_px (BoxSize)
//                    whose mean luminance (B + G + R) / 3 is taken once per frame in one pass
//                    over the colour image (via ~8 px cells, scaled to the first frame's light;
//                    optionally the grid follows the scene's measured shift, `stabilise`).  Each box ends 17 space-time trajectories (one at
//                    rest, eight directions at a slow and eight at a fast image velocity, a cone
//                    in XYT, thesis Fig. 4.4/4.5) of λ = run_length frames (RunLength).  Along
//                    each, the luminance signal's windowed Fourier transform (exponential recency
//                    weights, its weighted mean removed) is kept at a few fixed frequencies by a
//                    sliding-DFT recursion, so the cost per frame does not depend on λ.  A box is
//                    a diver where the amplitude in the kick band (band_lo_hz..band_hi_hz) is
//                    large, large against the higher frequencies, and the amplitude spectrum
//                    matches a reference diver spectrum (Bhattacharyya coefficient): both of the
//                    thesis's selection rules, combined.  Several divers are reported.
//   FourierTracker   the Tracker "fourier": a 2-D position UKF (five sigma points) started at the
//                    strongest detection (near the init region, or near where the diver was
//                    lost) and updated with the detection nearest its prediction.  It reports
//                    her body, not her fins: the luminance cells around the kick that stand out
//                    of the water and are connected to it, and follows that body through a
//                    missed kick for a few seconds (FourierTrackerParams body_*).
//
// Frames are 8-bit BGR (CV_8UC3) of any size at least 3 x 3 boxes; the caller keeps ownership.
// A frame of another size than the previous one restarts the history.  Bad input never throws.
// Not thread-safe: one detector or tracker per thread.  All image-sized or history-sized buffers
// are made when the first frame of a size arrives; a frame then allocates nothing but the
// detections vector's and the tracker's body scratch vectors' growth.
#ifndef DB_VISION_FOURIER_TRACKER_H
#define DB_VISION_FOURIER_TRACKER_H

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "tracker.h"

namespace db::vision {

constexpr int kFourierDirections = 17; // 1 at rest + 8 slow + 8 fast (thesis §4.2.2)
constexpr int kFourierMaxFreqs = 12;   // analysis frequencies at most (sub + kick band + high)

struct FourierParams {
	double fps = 15;          // frame rate of the frames given to the detector, Hz (the camera's)
	int box_w_px = 40;        // κ, BoxSize: box width, px (thesis 40 x 30 at 768 x 576)
	int box_h_px = 32;        //    and height, px (5:4 as in the §9.2.3 sweep)
	int run_length = 15;      // λ, RunLength: frames in each trajectory's window (thesis: 15)
	double oldest_weight = 0.35; // tunable: recency weight of the oldest of the λ samples (newest 1)
	// Analysis frequencies, Hz: sub_hz (below the kick), the kick band band_lo_hz..band_hi_hz in
	// band_steps frequencies, and the high band from high_lo_hz in high_step_hz steps up to
	// 0.42 fps (fewer than 2 of them at >= ratio_from_hz is a parameter error).
	double sub_hz = 0.5;
	double band_lo_hz = 1.0;  // the flutter kick, 1-2 Hz (thesis §4.2 after [101])
	double band_hi_hz = 2.0;
	int band_steps = 3;
	double high_lo_hz = 3.0;
	double high_step_hz = 1.0;
	// The moving trajectories' displacement over the λ frames, boxes (slow and fast cones).
	double slow_boxes = 1.0;
	double fast_boxes = 2.0;
	int row_step = 1;            // tunable: luminance from every row_step-th pixel row (1 = all)
	// Detection: a box's best trajectory must pass all of these (tuned on rendered pool
	// sequences, docs/fourier-tracker.md "Selecting boxes").
	double min_amplitude = 2.0;    // tunable: kick-band sinusoid amplitude, grey levels (0..255)
	double scene_factor = 8.0;     // tunable: ... and this x the 75th percentile of the boxes'
	                               // at-rest kick-band amplitude (a moving camera makes the whole
	                               // floor flicker; a diver must stand out of that)
	int scene_rows = 0;            // tunable: > 0 = that 75th percentile over the box's own grid
	                               // row +- scene_rows rows only (glare at the top of the view,
	                               // a floor at the bottom); 0 = over the whole grid
	double min_sub_ratio = 3.0;    // tunable: kick band / sub_hz amplitude (a passing edge or
	                               // lane line is a transient: most of its energy is below the band)
	double min_high_ratio = 2.0;   // tunable: kick band / mean amplitude at >= ratio_from_hz
	double ratio_from_hz = 3.5;    // the high band of the ratio starts here: between band_hi_hz
	                               // and this lies the kick's 2nd harmonic (two fins in antiphase)
	double min_bhattacharyya = 0.85; // tunable: against the reference spectrum; 0 = do not use
	// Reference amplitude spectrum at the analysis frequencies (sub, band, high order), any
	// scale; empty = the built-in one (a rendered 1.5 Hz flutter kick at 3 m, see the doc),
	// resampled when the frequencies differ from the defaults.
	std::vector<double> reference;
	double amplitude_scale = 4.0; // tunable: score = (1 - exp(-amplitude / scale)) * bhattacharyya
	int max_detections = 4;
	int merge_gap_boxes = 1;       // passing boxes with at most this many boxes between them are one diver
	int min_group_boxes = 2;       // tunable: smaller groups are edges passing one trajectory, not fins
	int min_rest_boxes = 0;        // tunable: boxes of a group whose at-rest trajectory passes:
	                               // fins beat in place; a moving trajectory alone also "sees"
	                               // periodicity in any texture it slides over (edges, a glider)
	int warmup_frames = 0;         // frames before detecting; 0 = run_length
	// Vehicle motion (thesis §4.2: the method "accounts for both diver and vehicle motion"): the
	// scene's image shift is measured every frame (phase correlation of ~8 px luminance cells)
	// and the box grid follows it, so a trajectory at rest stays on the same piece of the scene
	// while the camera pans.  The grid is then one box narrower and lower, to leave room.
	// Off by default: with it the rendered panning sequences need scene_factor 3 and are
	// tracked far better, but a camera translating over the lane lines (parallax, which one
	// shift cannot follow) then gives detections (docs/fourier-tracker.md, "Vehicle motion").
	bool stabilise = false;
	double min_shift_response = 0.08; // tunable: weaker correlation peaks = no measurable shift
	double shift_whitening_floor = 1.0; // tunable: ε of the whitening C / (|C| + ε), x mean |C|
	                                    // (0 = pure phase correlation)
	// Light: every frame's box means are scaled to the first frame's mean luminance, so a
	// change of the daylight or of the camera's exposure does not look like a transient.
	bool normalise_light = true;
};

struct FourierDetection {
	cv::Point2f centre;        // px; the score-weighted centre of the group's boxes (her fins)
	cv::Rect2f box;            // the bounding box of the group of boxes, px
	int direction = 0;         // 0 at rest, 1-8 slow, 9-16 fast (45° steps from image +x, y down)
	cv::Point2f velocity_px_s; // the trajectory's image velocity
	double amplitude = 0;      // kick-band amplitude, grey levels
	double sub_ratio = 0;      // kick band / sub
	double band_ratio = 0;     // kick band / mean high band (>= ratio_from_hz)
	double bhattacharyya = 0;  // with the reference spectrum (1 when it is not used)
	double score = 0;          // 0..1, what the detections are sorted by (descending)
	int extent_boxes = 0;      // boxes in the group
};

// Amplitude spectrum of one trajectory (for figures and tests).
struct FourierSpectrum {
	int n = 0;                        // frequencies
	double hz[kFourierMaxFreqs] = {}; // sub, band..., high...
	double amplitude[kFourierMaxFreqs] = {}; // sinusoid amplitude, grey levels
	int samples = 0;                  // samples in the window (λ when full)
};

class FourierDetector {
public:
	explicit FourierDetector(const FourierParams &p = {});
	~FourierDetector();
	FourierDetector(const FourierDetector &) = delete;
	FourierDetector &operator=(const FourierDetector &) = delete;

	// false with err for parameters that cannot work (non-positive sizes, λ < 4 or > 255, a band
	// above Nyquist, too few high frequencies, a reference of the wrong length).  The detector
	// then keeps the previous (valid) parameters.
	bool set_params(const FourierParams &p, std::string &err);
	const FourierParams &params() const;

	// One frame.  0, or -EINVAL for an empty frame or one not CV_8UC3 (nothing changes), -ERANGE
	// for one smaller than 3 x 3 boxes.  After warm-up, detections() holds this frame's divers.
	int process(const cv::Mat &bgr);
	void reset();                    // forget the history (the next frame starts a new one)
	const std::vector<FourierDetection> &detections() const; // best first; may be empty
	uint64_t frames() const;         // frames since the history began

	// Grid geometry of the current history (0 before a frame).  box_rect is where the box lies
	// in the last frame: with stabilise the grid's origin follows the scene.
	int grid_cols() const;
	int grid_rows() const;
	cv::Rect box_rect(int col, int row) const;
	// The spectrum of trajectory `direction` ending in box (col, row); false when out of range.
	bool spectrum(int col, int row, int direction, FourierSpectrum &out) const;
	// Image velocity of a direction, px/s.
	cv::Point2f direction_velocity(int direction) const;
	// The amplitude a box needed in the last frame: max(min_amplitude, scene_factor x P75) over
	// the whole grid (with scene_rows, each row band has its own level, not reported here).
	double last_threshold() const;
	// The scene's image shift measured from the previous frame to this one, px (0 when
	// stabilise is off or the scene had too little texture), and the correlation peak (0..1).
	cv::Point2f last_shift_px() const;
	double last_shift_response() const;
	// The factor this frame's luminance was scaled by (normalise_light), 1 when off.
	double light_gain() const;
	// This frame's luminance cells (the ~8 px cells the boxes are summed from, before the light
	// gain): a CV_32F header over the detector's buffer (valid until the next process() or
	// reset(); empty before a frame), the frame position of cell (0, 0)'s corner and the cell
	// size, px.
	cv::Mat cell_luminance(cv::Point &origin_px, cv::Size &cell_px) const;
	// Arithmetic operations of the last process() after the luminance pass (recursion updates,
	// window-end removals and spectrum evaluations): independent of λ by construction, counted
	// where they happen.
	uint64_t last_ops() const;

	// The built-in reference spectrum at the default analysis frequencies.
	static std::vector<double> default_reference();

private:
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

// Distance from a detection (docs/fourier-tracker.md "Distance"): d = a * amplitude^b, m, the
// kick-band amplitude in grey levels.  Fitted on a rendered diver kicking at 1.5 Hz, 25°, seen
// from behind at 2.5-8 m in the default pool water with the default detector (κ 40 x 32, λ 15):
// median error 9 %, 90th percentile 23 %.  The amplitude is the fins' contrast against the water
// times the share of the box they sweep, so it holds only for similar water, light, fins and κ.
struct FourierDistanceFit {
	double a = 30.1;   // m at amplitude 1
	double b = -0.657;
};

// The tracker's detector settings: FourierParams with `stabilise` on, scene_factor 3 (the
// camera follows the diver by turning; docs/fourier-tracker.md "Vehicle motion") and the scene
// level per grid row +- 2 (scene_rows: glints at the top of the view).  A floor seen
// at a slant then gives detections; the tracker does not take those up, since it starts a track
// away from the init region only on a kick with a compact body beside it (body_required).
inline FourierParams fourier_tracker_detector_params()
{
	FourierParams p;
	p.stabilise = true;
	p.scene_factor = 3;
	p.scene_rows = 2;
	return p;
}

struct FourierTrackerParams {
	FourierParams detector = fourier_tracker_detector_params();
	// UKF (state: image position, px).
	double process_forward_px = 6;  // tunable: s.d. per frame along the line to the image centre
	double process_vertical_px = 4; // tunable: s.d. per frame, image vertical
	double process_lateral_px = 3;  // tunable: s.d. per frame, image horizontal
	double forward_speed_m_s = 0.3; // tunable: expected swim speed away from the camera
	double default_distance_m = 3;  // used by the motion model until distance_m() has a value
	double measurement_boxes = 0.35; // tunable: detection s.d., x box size (scaled by 1/score)
	double gate_mahalanobis = 3.5;  // tunable: detections farther (in s.d.) are not this diver
	int coast_frames = 8;           // tunable: frames without an update before the target is lost
	double min_confidence = 0.2;    // found = confidence above this
	double prior_boxes = 1.5;       // init region: detections within this (+ half its size) win
	// While lost, the search keeps to the last place (moving with the scene), growing by this
	// many boxes a second; after reacquire_anywhere_s (< 0: never) any detection may start a track.
	double reacquire_growth_boxes = 2.0; // tunable
	double reacquire_anywhere_s = 4.0;   // tunable
	// Until the detector's first full window (λ frames) the init region is reported as found
	// with this confidence (the region is the diver; nothing has been measured yet), fading by
	// 0.85 a frame after; 0 = report not found until the first detection.
	double prior_confidence = 0.3;
	// Without body_extent, the body from her motion: fins + body_lead_s x her image velocity
	// against the scene (half a diver's length over her speed, ~1.1 m / 0.45 m/s), at most
	// max_body_offset_boxes; just after acquisition the init region's own offset, handed over
	// with time constant init_offset_s.
	double body_lead_s = 0;           // tunable; 0 = off (the default: see the doc, it hurt)
	double max_body_offset_boxes = 4; // tunable
	double init_offset_s = 0;         // tunable; 0 = off
	// The body's extent (docs/fourier-tracker.md "The body, not the fins"): the cells (~8 px
	// luminance means) around the kicking region that differ from the water's level (from the
	// search window's rim) by more than body_contrast grey levels (and body_contrast_mads x the
	// rim's spread) and are connected to the kicking region make up the diver, unless they reach
	// the window's rim; the reported centre is their bounding box's centre (the fins' estimate +
	// a smoothed offset), the reported box theirs.
	bool body_extent = true;
	bool body_required = true;        // starting a track away from the init region (none, or
	                                  // after a loss) needs a kick with such a body beside it
	double body_window_boxes = 3;     // tunable: the window reaches at least this many boxes
	                                  // beyond the kicking region (else her expected length)
	double body_contrast = 12;        // tunable: grey levels from the water's level
	double body_contrast_mads = 3;    // tunable: ... and this x 1.4826 x the rim's median deviation
	double body_smoothing = 0.35;     // tunable: EMA weight of each frame's body offset (her length: 0.1)
	// Without a kick in the gate, the body found where the filter expects it updates the filter
	// (s.d. body_follow_boxes), for at most body_follow_s since the last kick; 0 = off.
	double body_follow_s = 3;         // tunable
	double body_follow_boxes = 0.5;   // tunable
	double body_max_growth = 1.6;     // tunable: a body longer than this x the expected length
	                                  // (from the init region, then the bodies found) is not hers
	double velocity_smoothing = 0.1;  // tunable: EMA weight of each update's velocity
	double predict_with_velocity = 0; // tunable: share of that velocity in the UKF's prediction
	FourierDistanceFit distance;    // see FourierDistanceFit
};

class FourierTracker : public Tracker {
public:
	explicit FourierTracker(const FourierTrackerParams &p = {});
	~FourierTracker() override;
	FourierTracker(const FourierTracker &) = delete;
	FourierTracker &operator=(const FourierTracker &) = delete;
	const char *name() const override { return "fourier"; }
	// Restarts the history with this frame.  region: a prior on where the diver is (the first
	// acquisition prefers detections near it, and the filter starts there); an empty region
	// (cv::Rect()) means no prior, the strongest detection anywhere is taken.  false with err for
	// a bad frame (empty, not CV_8UC3, smaller than 3 x 3 boxes) or a non-empty region not wholly
	// inside it.  The Fourier detector needs λ frames before the first detection: until then
	// track() reports the region itself (found, confidence prior_confidence: the caller says the
	// diver is there and nothing has been measured yet), or found = false without a region.
	bool init(const cv::Mat &bgr, const cv::Rect &region, std::string &err) override;
	// The UKF position (centre), the associated detection's box (or the last one, centred on the
	// estimate) and a confidence: the detection's score, fading while coasting.
	TrackResult track(const cv::Mat &bgr) override;

	const std::vector<FourierDetection> &detections() const; // this frame's, best first
	// Distance to the tracked diver from the detections' amplitude (FourierDistanceFit, smoothed
	// over frames), m; < 0 when no diver has been measured yet.
	double distance_m() const;
	// The UKF's covariance trace, px² (uncertainty); iterations since (re)acquisition.
	double position_variance_px2() const;
	int ukf_iterations() const;
	const FourierDetector &detector() const;

private:
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

} // namespace db::vision

#endif // DB_VISION_FOURIER_TRACKER_H
