// SPDX-License-Identifier: Apache-2.0
//
// The program executive (docs/executive.md): runs the commands of a program RoboChat accepted by
// saying, step by step, what to send the control stack (mode, depth target, surge and yaw rate,
// operator text) and by starting vision-side actions (pictures and movies through a MediaSink,
// tracker tuning and following through a TrackerControl).
//
// A pure state machine, like MissionRunner: time is an input (t_s, any monotonic clock, the same
// for every call), the robot is what its telemetry says (RobotView), and every call's wishes come
// out in an ExecOutput that the caller turns into Link sends.  No I/O, no clock, no threads.
//
// Call step() on every pass of the vision loop, also while nothing runs (it follows the link and
// the robot's mode), at 10 Hz or faster: surge and yaw rate are resent every motion_refresh_s,
// well inside the control stack's [link] command_timeout_s (0.5 s), after which it stops them.
//
// Interruptions:
//   - a STOP card (interrupt(StopCard)): HOVER, zero motion, the program abandoned, "STOPPED at
//     3/9" on the display, on the next step;
//   - a RESET card: the same, and the display cleared ("RESET at 3/9");
//   - a failsafe: the control stack said "failsafe NAME: ACTION" (STATUSTEXT) with an action of
//     hover or worse, or its mode changed to one the executive did not ask for.  From that step
//     on nothing is sent to the control stack but the line "failsafe NAME: program stopped": the
//     executive never fights a failsafe;
//   - the link lost (no heartbeat for link_timeout_s): nothing more is sent; the control stack
//     has failsafes of its own for a silent vision stack.
#ifndef DB_VISION_EXECUTIVE_H
#define DB_VISION_EXECUTIVE_H

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "media_store.h"
#include "mission.h"
#include "robochat.h"

namespace db::vision {

// ---- the tracker (vision/follow.h's FollowTracker is the real one) -------------------------------

// What the visual servo wants while following.
struct TrackerSetpoint {
	double surge = 0;          // forward effort, -1..1
	double yaw_rate = 0;       // fraction of the control stack's yaw_rate_max_rad_s, -1..1, + = right
	double depth_rate_m_s = 0; // change of the depth target, m/s, + = deeper (the executive ramps
	                           // the depth target by it: the control stack holds pitch level itself)
};

class TrackerControl {
public:
	virtual ~TrackerControl() = default;
	// Start learning the target in view (TUNETRACKER) at t_s; false with why when it cannot.
	virtual bool tune(double t_s, std::string &why) = 0;
	// A target model is ready (tuning finished).
	virtual bool tuned() const = 0;
	// Start (on) or stop following; false with why when it cannot start (not tuned).
	virtual bool follow(bool on, double t_s, std::string &why) = 0;
	// The target is in view now.
	virtual bool target_visible() const = 0;
	// The servo's setpoint at t_s while following; false when it has none (not following, or it
	// gave up on a lost target).  While the target is lost it may still have one (hold still,
	// search): the executive uses it and counts follow_lost_s from target_visible().
	virtual bool setpoint(double t_s, TrackerSetpoint &out) = 0;
	// A line for the operator (tuned, target lost, searching, found again; at most 50 printable
	// characters) since the last call; false when there is none.
	virtual bool take_report(std::string &line)
	{
		(void)line;
		return false;
	}
};

// No tracker (an executive made without one): nothing can be tuned or followed, and it says so.
class NoTracker : public TrackerControl {
public:
	bool tune(double, std::string &why) override;
	bool tuned() const override { return false; }
	bool follow(bool on, double, std::string &why) override;
	bool target_visible() const override { return false; }
	bool setpoint(double, TrackerSetpoint &) override { return false; }
};

// ---- the executive ------------------------------------------------------------------------------

enum class ExecState {
	Idle,        // no program yet
	Running,     // a program runs
	Done,        // the last program ran to its end (commands skipped on the way are in message())
	Interrupted, // a STOP or RESET card, a failsafe, the link lost
	Failed,      // the robot would not arm or take a mode, or SURFACE did not reach the surface
};
const char *to_string(ExecState s);

enum class Interrupt { StopCard, ResetCard, Failsafe, LinkLost };
const char *to_string(Interrupt i);

// One line for the operator (DIVEBUDDY_OPERATOR_TEXT; Link::send_operator_text), printable ASCII,
// at most kSayTextMax (50) characters.
struct ExecSay {
	SayKind kind = SayKind::Info;
	std::string text;
};

// What to send this step, in this order: arm, mode, depth target, motion, then the lines.
struct ExecOutput {
	bool send_arm = false;      // COMMAND_LONG ARM_DISARM, arm (Link::send_arm(true))
	int send_mode = -1;         // DO_SET_MODE to this DIVEBUDDY_MODE (Link::send_mode); -1 none
	bool send_depth = false;    // SET_POSITION_TARGET_LOCAL_NED z (Link::send_depth_target)
	double depth_target_m = 0;
	bool send_motion = false;   // MANUAL_CONTROL (Link::send_motion(surge, yaw_rate))
	double surge = 0;           // -1..1, + = forward
	double yaw_rate = 0;        // -1..1 of yaw_rate_max_rad_s, + = right
	std::vector<ExecSay> say;   // operator lines, oldest first
};

struct ExecParams {
	// The link to the control stack.
	double motion_refresh_s = 0.2; // tunable: MANUAL_CONTROL resent this often ([link] command_timeout_s is 0.5 s)
	double depth_refresh_s = 1.0;  // tunable: the depth target resent this often (a lost datagram)
	double depth_resend_m = 0.02;  // tunable: ... or when it moved this much (UP/DOWN ramps)
	double mode_retry_s = 1.5;     // tunable: a mode asked for again until the 1 Hz heartbeat shows it (longer than
	                               // its period, so a mode already taken is not asked again: "already in that mode")
	double mode_timeout_s = 5.0;   // tunable: not shown by then: the program fails (the control stack refused)
	double mode_grace_s = 3.0;     // tunable: a mode asked for this recently is ours when the 1 Hz heartbeat shows it late
	double link_timeout_s = 3.0;   // tunable: no heartbeat this long: the program stops
	bool arm_at_start = true;      // a disarmed robot is armed when a program starts (false: the program fails)
	double arm_timeout_s = 10.0;   // tunable: arming retried at mode_retry_s until this
	double close_s = 5.0;          // tunable: after STOP, RESET or the end, HOVER is asked for until shown, this long at most

	// What SPEED means: the variable, clamped to speed_min..speed_max, scales every motion.
	int speed_min = 1, speed_max = 5;
	// Each motion is its SPEED 1 value plus a step for each SPEED unit above 1 (clamped to 1), so
	// the default SPEED 1 is the robot's normal pace and the dialog's task simulator
	// (config/dialog.ini [tasksim]) models the same motions.
	double surge_speed1 = 0.6;           // tunable: FORWARD/BACKWARD surge at SPEED 1 (0.6 m/s is full, docs/simulator.md)
	double surge_per_speed = 0.1;        // tunable: ... more per SPEED unit (SPEED 5 = full)
	double turn_yaw_speed1 = 0.8;        // tunable: TURN yaw rate at SPEED 1, of yaw_rate_max_rad_s 0.6: 27.5 deg/s
	double turn_yaw_per_speed = 0.05;    // tunable: ... more per SPEED unit (SPEED 5 = full)
	double turn_surge = 0.1;             // tunable: the low surge a turn keeps (a swimmer turns while moving)
	double circle_yaw = 0.3;             // tunable: SWIMCIRCLE yaw rate (to the right), with FORWARD's surge
	double depth_rate_speed1_m_s = 0.3;  // tunable: UP/DOWN depth target rate at SPEED 1
	double depth_rate_per_speed_m_s = 0.05; // tunable: ... more per SPEED unit
	double max_depth_m = 10;             // the control stack's [depth] max_depth_m (it clamps too)

	double surface_depth_m = 0.3;  // [surface] depth_m: shallower counts as surfaced
	double surface_timeout_s = 120; // tunable: SURFACE (and GPSFIX's surfacing) gives up after this
	double gps_timeout_s = 120;    // tunable: GPSFIX waits this long for a 3D fix (surfacing included)
	double picture_settle_s = 1.0; // tunable: hover this long before the first picture
	double picture_interval_s = 2.0; // tunable: NPICTURE's spacing
	double picture_timeout_s = 3.0;  // tunable: a picture whose frame has not come by then failed
	double tune_timeout_s = 30;    // tunable: TUNETRACKER waits this long for tuned()
	double follow_lost_s = 5;      // tunable: FOLLOW gives up after the target is lost this long (then hovers)
	double follow_max_surge = 0.6; // tunable: the servo's surge is clamped to this
	double follow_depth_lead_m = 0.25; // tunable: the servo's depth target leads the measured depth by at most this
	int max_instant_per_step = 8;  // commands that take no time, at most this many per step
};

// A command's outcome, for the log and for tests.
struct CommandOutcome {
	enum Kind { NotRun, Running, Done, Skipped, TimedOut, Failed, Interrupted } kind = NotRun;
	std::string note; // why it was skipped, failed or timed out
};

class Executive {
public:
	// media and tracker: the caller keeps them alive as long as the executive; nullptr means
	// none (pictures and movies fail with a clear reason; NoTracker).
	explicit Executive(const ExecParams &p = {}, MediaSink *media = nullptr, TrackerControl *tracker = nullptr);
	~Executive();
	Executive(const Executive &) = delete;
	Executive &operator=(const Executive &) = delete;

	// Start a program: its commands (RoboChatInterpreter's, in order) and the tokens it came
	// from (for the mission log and for whether it sets DEPTH).  false with why while another
	// one runs (STOP it first).  The first command begins on the next step.
	bool start(std::vector<Command> cmds, const std::vector<std::string> &tokens, double t_s,
		   std::string *why = nullptr);
	// Advance to t_s with what is known of the robot; out is overwritten with what to send.
	void step(double t_s, const RobotView &robot, ExecOutput &out);
	// Stop the program; acted on at the next step.  false (and nothing happens) when no program
	// runs.  detail: for the log (e.g. the failsafe's name).
	bool interrupt(Interrupt why, const std::string &detail, double t_s);

	ExecState state() const;
	bool running() const { return state() == ExecState::Running; }
	size_t index() const;  // the current command (0-based); size() when none is left
	size_t size() const;   // commands in the program
	const std::string &progress() const; // the last progress line, "3/9 FORWARD 27s"
	const std::string &message() const;  // how the program ended, or the last problem
	const std::vector<CommandOutcome> &outcomes() const;

private:
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

// "3/9 FORWARD 27s", "4/9 NPICTURE x5", "5/9 SURFACE": the progress line of command i (0-based)
// of n; at most kSayTextMax characters.
std::string exec_progress_text(const Command &c, size_t i, size_t n);

} // namespace db::vision

#endif
