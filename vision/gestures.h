// SPDX-License-Identifier: Apache-2.0
//
// RoboChat Gestures (thesis §3.3, docs/gestures.md): the diver draws with a pair of fiducial
// markers instead of showing one card per token.  One marker, the anchor, is held still: its
// position is the origin and its side the unit, so a drawing is measured in marker sides and
// reads the same near or far.  The other, the pen, is moved to draw.  The recogniser cuts the
// pen's track into motions, classifies each motion's shape against a fixed gesture set, and turns
// shape, orientation, size and duration into RoboChat tokens ({"FORWARD", "6"}) with a confidence
// and the N best shapes for the dialog.
//
// Pure and deterministic: time is an input (the frames' timestamps), no clock, no I/O, no
// randomness; the same frames give the same results.  Bounded: the track is capped at
// GestureParams::max_points (decimated, never grown), and no input crashes: NaN or huge
// coordinates, a non-positive side, time going backwards or markers that jump across the image
// are ignored frame by frame.  Not thread-safe: one recogniser per camera.
#ifndef DB_VISION_GESTURES_H
#define DB_VISION_GESTURES_H

#include <array>
#include <cstddef>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "fiducials.h"

namespace db::vision {

// Stroke directions: 0 = the diver's right, counter-clockwise in 45° steps (2 = up, 4 = the
// diver's left, 6 = down), as the diver sees the drawing (GestureParams::mirror).
constexpr int kGestureDirections = 8;

struct GestureParams {
	// ---- the two markers ----
	// ArUco DICT_4X4_50 28 and 34: two of the ids config/tokens.ini leaves free, so neither
	// reads as a token (17, also free, is avoided: it is found in plain structure).
	MarkerFamily family = MarkerFamily::Aruco;
	int anchor_id = 28;
	int pen_id = 34;
	// The diver faces the camera, so the image is the mirror of the drawing as the diver sees
	// it: true flips x, and shapes, circle directions and stroke directions are the diver's.
	bool mirror = true;
	// true: "up" is the anchor card's printed up (its top edge, from Marker::corners), so a
	// rolled camera does not rotate the gestures; false: the image's up.  Off by default: a
	// card held askew would rotate every stroke.
	bool use_anchor_rotation = false;

	// ---- segmentation (docs/gestures.md "Segmentation"); lengths in anchor sides ----
	double still_radius_sides = 0.4; // tunable: the pen rests while it stays this close
	double end_still_s = 0.6;        // tunable: a motion ends when the pen rests this long
	double dropout_bridge_s = 0.25;  // tunable: a marker missing up to this long is bridged
	double min_duration_s = 0.15;    // shorter motions are rejected (TooShort)
	double max_duration_s = 8;       // longer motions are rejected (TooLong)
	double min_size_sides = 1.5;     // smaller drawings are rejected (TooShort)
	double hold_s = 1.5;             // tunable: the pen resting this long is a hold (EXECUTE)
	double hold_near_sides = 3;      // ... with its centre this close to the anchor's
	// A marker faster than this (plus still_radius_sides) since its last sighting is a
	// misdetection: that frame's marker is ignored.
	double max_speed_sides_s = 50;
	// The track's cap (at least 32 points): full, every other point is dropped and from then on
	// every other point is stored, so a long or dense track is thinned evenly.
	size_t max_points = 512;

	// ---- classification (docs/gestures.md "Classification", "Confidence") ----
	int resample_points = 64; // the drawing is resampled to this many points (16..256)
	// tunable: a point closer than this to the last stored one is not stored (jitter: a resting
	// pen adds no points, nor does a 1 kHz camera add more than a 15 Hz one)
	double min_step_sides = 0.15;
	double match_sigma = 0.07;     // tunable: distance d -> likelihood exp(-(d/sigma)^2)
	double reject_distance = 0.25; // tunable: the "none of these" class's distance
	double min_confidence = 0.3;   // tunable: under it, no command (Unrecognised)
	// The tilt accepted for box, zigzag, check and cross (strokes, circles, shakes: any).
	double rotation_tolerance_deg = 30;
	// A stroke closer than this to a direction boundary loses confidence in proportion.
	double orientation_margin_deg = 5;
	size_t n_best = 3; // GestureResult::alternatives (at most 16)

	// ---- parameters (docs/gestures.md "Parameters") ----
	// Size (the diameter of the smallest circle around the drawing, in sides): under
	// size_edges_sides[0] -> size_digits[0], under [1] -> [1], else [2].  The thesis's programs
	// use 3, 6 and 9 (Tables 8.3-8.5).
	std::array<double, 2> size_edges_sides = {4, 7};
	std::array<int, 3> size_digits = {3, 6, 9};
	// Duration: under duration_edges_s[0] -> speed_digits[0] (drawn fast: fast), ...
	std::array<double, 2> duration_edges_s = {1.5, 3};
	std::array<int, 3> speed_digits = {3, 2, 1};
	bool emit_speed = false; // true: tokens start with SPEED <speed digit>

	// ---- commands: RoboChat token names (robochat_lex's; the constructor checks them) ----
	// Strokes by direction (kGestureDirections order): the robot turns or moves toward where
	// the diver points; it faces the diver, so the diver's right is its left.
	std::array<std::string, kGestureDirections> stroke_commands = {
		"TURN_LEFT",  "FORWARD",  "UP",   "FORWARD", // right, up-right, up, up-left
		"TURN_RIGHT", "BACKWARD", "DOWN", "BACKWARD", // left, down-left, down, down-right
	};
	std::string circle_command = "SWIMCIRCLE";
	std::string box_command = "TAKE_PICTURE";
	std::string zigzag_command = "STOP"; // out of band (GestureResult::out_of_band)
	std::string check_command = "YES";
	std::string cross_command = "RESET";
	std::string shake_command = "NO";
	std::string hold_command = "EXECUTE";
};

enum class GestureStatus {
	Recognised,   // command and tokens are set
	TooShort,     // under min_duration_s or min_size_sides
	TooLong,      // over max_duration_s (reported when the limit passes, not when it stops)
	AnchorLost,   // the anchor gone longer than dropout_bridge_s while the pen was drawing
	Unrecognised, // no shape matched well enough: confidence < min_confidence, or "none" won
};
const char *to_string(GestureStatus s);

// The gesture set's shape names, as GestureResult::shape and ::alternatives give them.
// "stroke" "circle_cw" "circle_ccw" "box" "zigzag" "check" "cross" "shake", and "hold".
const std::vector<std::string> &gesture_shapes();

struct GestureResult {
	GestureStatus status = GestureStatus::Unrecognised;
	std::string reason; // why it was rejected, for the dialog's log; "" when recognised
	// The command (a RoboChat token name) and the tokens to feed RoboChatCompiler in order,
	// e.g. {"FORWARD", "6"}; both empty unless recognised.
	std::string command;
	std::vector<std::string> tokens;
	// An emergency signal (the zig-zag's STOP): act on it now, do not append it to the program.
	bool out_of_band = false;
	int parameter = -1; // the size digit in tokens; -1 when the command takes no number
	int speed = -1;     // the duration's digit (speed_digits); in tokens only with emit_speed
	// Confidence in [0, 1]: the margin between the best and the second-best class's
	// probability, "none of these" included (docs/gestures.md "Confidence"); 1 for a hold, 0
	// when "none of these" won.
	double confidence = 0;
	// The best shape's template distance: the RMS distance in RMS radii after alignment (0 =
	// the template itself; unrelated shapes are about 1 apart; reject_distance is "none").
	double distance = 0;
	// The best shape (gesture_shapes()), also when Unrecognised; "" for the other rejections.
	std::string shape;
	int direction = -1; // strokes: 0..7 (kGestureDirections); -1 otherwise
	// Strokes: the direction in degrees counter-clockwise from the diver's right, [0, 360);
	// box, zigzag, check, cross: the tilt from the nearest template variant, within
	// +-rotation_tolerance_deg; shake: its axis's direction; circles, hold: 0.
	double orientation_deg = 0;
	double size_sides = 0; // the smallest enclosing circle's diameter, in anchor sides
	double duration_s = 0;
	double t_start_s = 0, t_end_s = 0;
	// The n_best shapes with their probabilities, best first (for the dialog's N-best).
	std::vector<std::pair<std::string, double>> alternatives;
	bool recognised() const { return status == GestureStatus::Recognised; }
};

class GestureRecognizer {
public:
	enum class State {
		Idle,     // waiting: the pen resting (a hold builds up) or a marker not in view
		Drawing,  // a motion is being recorded
		Cooldown, // after TooLong: waiting for the pen to stop or leave
	};

	// Throws std::invalid_argument when anchor_id == pen_id or a command is not a RoboChat
	// token (robochat_lex; a digit is not a command).
	explicit GestureRecognizer(const GestureParams &p = {});
	~GestureRecognizer();
	GestureRecognizer(const GestureRecognizer &) = delete;
	GestureRecognizer &operator=(const GestureRecognizer &) = delete;

	// One frame: its time and every marker detected in it (any order, any families; markers
	// other than the anchor and the pen are ignored; of several with the same id, the one of
	// highest quality counts).  Returns true when a motion ended or a hold completed in this
	// frame: result() then holds it, recognised or rejected (GestureResult::status).  At most
	// one result a frame.
	bool feed(double t_s, const std::vector<Marker> &markers);
	// The same from positions (pixels): the anchor's centre, side and in-plane rotation (the
	// direction of its top edge in the image, radians; used with use_anchor_rotation), and the
	// pen's centre.  A frame whose t_s is not finite or earlier than the last one is ignored.
	bool feed_points(double t_s, bool anchor_seen, cv::Point2f anchor_px, bool pen_seen,
			 cv::Point2f pen_px, float anchor_side_px, float anchor_angle_rad = 0);

	// The last motion that ended; a default GestureResult before the first.
	const GestureResult &result() const;
	// Forget the motion in progress and the markers' tracks (the dialog was reset).
	void reset();
	State state() const;
	size_t track_points() const; // points stored for the motion in progress (<= max_points)
	const GestureParams &params() const;

	// Classify a drawing without segmentation: points in anchor sides, x to the diver's right,
	// y up, in drawing order.  The status is Recognised, TooShort (size or duration) or
	// Unrecognised.  For tests and offline tools.
	GestureResult classify(const std::vector<cv::Point2f> &points_sides, double t_start_s,
			       double t_end_s) const;

private:
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

} // namespace db::vision

#endif
