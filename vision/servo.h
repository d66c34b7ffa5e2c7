// SPDX-License-Identifier: Apache-2.0
//
// The visual servo (thesis §2.2.1.1, §5.2.1; docs/servo.md): where the tracked target is in the
// image becomes what the robot should do to keep it in the middle of the view at a set size.
//
//   image x offset  -> yaw rate        (PID; + = target right of centre = turn right)
//   image y offset  -> depth rate      (PID; + = target below centre = go deeper)
//   apparent size   -> surge           (PID on (desired - size) / desired; small = far = forward)
//
// Depth rate, not pitch: the control stack holds pitch level with its own loop and obeys a depth
// target in SWIM (SET_POSITION_TARGET_LOCAL_NED z), which the executive ramps by the rate; a pitch
// target (SET_ATTITUDE_TARGET) would also overwrite its yaw target and fight the yaw rate.
//
// Each axis: a dead band (errors inside count as zero, errors outside are reduced by it, so the
// output is continuous), derivative on the low-passed measurement (no kick when the desired size
// changes), an integral clamped to i_max and frozen while the output is saturated in the
// direction of the error (anti-windup), and the output clamped to out_max.  The measurements are
// low-passed first: a diver's fins kick up and down at 1-2 Hz and the servo should follow the
// diver, not the kick.
//
// Target lost (a measurement with found = false, or none for stale_s): for hold_s the robot holds
// (zero motion) in case the tracker picks it up again, then searches for search_s (a slow yaw
// toward the side it was last seen on, nothing else), then gives up (zero motion, state GaveUp,
// which the executive's follow_lost_s also reaches).  Each change of state leaves one line for
// the operator (take_report).  Found again at any point: tracking resumes; the integrals are kept
// through a hold and cleared once a search began.
//
// Pure: time is an input (t_s, monotonic, the same clock for measure() and step()); no I/O.
// step() may be called at any rate; the executive calls it on every pass (>= 10 Hz).
#ifndef DB_VISION_SERVO_H
#define DB_VISION_SERVO_H

#include <string>
#include <vector>

namespace db::vision {

struct PidParams {
	double kp = 0, ki = 0, kd = 0; // tunable: on the error's own units per second
	double i_max = 0;     // tunable: |integral term| at most this, output units (anti-windup)
	double out_max = 1;   // tunable: |output| at most this
	double dead_band = 0; // tunable: |error| below this counts as zero
};

struct ServoParams {
	// Errors: x and y offsets as a fraction of the half-width / half-height (-1..1); range as
	// (desired - size) / desired.
	PidParams yaw{0.8, 0.2, 0.5, 0.4, 1.0, 0.04};      // -> yaw rate, fraction of yaw_rate_max_rad_s
	PidParams depth{0.35, 0, 0, 0, 0.15, 0.10};    // -> depth rate, m/s
	PidParams range{3.0, 0.6, 0.3, 0.5, 0.6, 0.05};     // -> surge, -1..1
	double min_surge = 0;         // tunable: lowest surge (0: a target too near gives no backing off)
	double cruise_surge = 0.3;    // tunable: surge when the tracker gives no size (centred target)
	double turn_cut = 0.8;        // tunable: surge scaled by 1 - (|x offset| / turn_cut)^turn_cut_power (turn first)
	double turn_cut_power = 1.5;  // tunable: 1 linear; > 1 keeps more surge near the centre
	double far_surge = 0;         // tunable: surge at least this while the target is smaller than desired (feed-forward; 0 off)
	double desired_size = 0.25;   // tunable: the target's size (sqrt of box area, or the box height: FollowParams::size_measure, / image height) to keep
	double x_tau_s = 0.15;        // tunable: low-pass of the x offset, s
	double y_tau_s = 0.6;         // tunable: of the y offset (the kick moves the fins up and down)
	double size_tau_s = 0.8;      // tunable: of the size
	double stale_s = 0.5;         // tunable: no measurement this long = lost
	double hold_s = 1.0;          // tunable: lost: hold still this long first
	double search_s = 3.5;        // tunable: then search this long (hold + search < give_up_s)
	double search_yaw = 0.25;     // tunable: search yaw rate, fraction of yaw_rate_max_rad_s
	double give_up_s = 5.0;       // the executive's follow_lost_s: lost this long = gave up
	double report_lost_s = 0.5;   // tunable: a loss is told the operator once it lasts this long (a frame's miss is not)
};

// What a tracker saw in one frame, in that frame's pixels.
struct ServoMeasurement {
	bool found = false;
	double x_px = 0, y_px = 0; // the target's centre
	double size_px = 0;        // sqrt(box width x height); <= 0: the tracker gives no size
	int width = 0, height = 0; // the frame's
};

enum class ServoState { Idle, Tracking, Holding, Searching, GaveUp };
const char *to_string(ServoState s);

struct ServoOutput {
	double surge = 0;          // -1..1, + = forward
	double yaw_rate = 0;       // -1..1 of yaw_rate_max_rad_s, + = right
	double depth_rate_m_s = 0; // + = deeper
	ServoState state = ServoState::Idle;
};

class Servo {
public:
	explicit Servo(const ServoParams &p = {});
	const ServoParams &params() const { return p_; }
	// Start (or restart) following at t_s: integrals cleared, state Tracking until a
	// measurement says otherwise (a first lost measurement starts the hold at once).
	void start(double t_s);
	// Stop: state Idle, zero output.
	void stop();
	// One frame's measurement, taken at t_s.  Ignored while Idle.
	void measure(const ServoMeasurement &m, double t_s);
	// What to do at t_s (the lost timeline advances here too).
	ServoOutput step(double t_s);
	ServoState state() const { return state_; }
	// The last output (of measure() or step()).
	const ServoOutput &output() const { return out_; }
	// The filtered offsets and size, for logs and tests.
	double x_offset() const { return fx_; }
	double y_offset() const { return fy_; }
	double size() const { return fs_; }
	// A line for the operator (OLED, at most 50 characters) since the last call; false if none.
	bool take_report(std::string &line);

private:
	struct Axis {
		double integral = 0, last_meas = 0, out = 0;
		bool have_last = false;
		double update(const PidParams &p, double error, double meas, double dt, double lo, double hi);
		void clear() { integral = 0, have_last = false, out = 0; }
	};
	void enter(ServoState s, double t_s);
	ServoParams p_;
	ServoState state_ = ServoState::Idle;
	Axis yaw_, depth_, range_;
	double fx_ = 0, fy_ = 0, fs_ = 0;
	bool have_meas_ = false, have_size_ = false, told_lost_ = false;
	double last_meas_t_ = 0, last_seen_t_ = 0, lost_since_ = 0;
	ServoOutput out_;
	std::vector<std::string> reports_; // oldest first
};

} // namespace db::vision

#endif
