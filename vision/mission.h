// SPDX-License-Identifier: Apache-2.0
//
// Scripted missions: a fixed sequence of steps the vision stack sends to the control stack before
// RoboChat exists (and, later, a way to replay one without cards).  Text format, one step a line,
// '#' comments:
//
//   arm                                  arm the robot (retried until it accepts, 10 s at most)
//   depth TARGET_M TOL_M HOLD_S TIMEOUT_S go to TARGET_M and stay within TOL_M for HOLD_S
//   forward SURGE SECONDS                 swim at SURGE (fraction of full thrust, -1..1) at depth
//   wait SECONDS                          hold what was last commanded
//   surface MAX_DEPTH_M TIMEOUT_S         depth target 0; done when shallower than MAX_DEPTH_M
//   disarm                                disarm (legs off)
//   mode NAME                             ask for a mode (idle, swim, hover, surface, walk; retried
//                                         until the heartbeat shows it, 10 s at most)
//   say KIND TEXT...                      show TEXT to the operator (console, OLED, STATUSTEXT)
//
// say sends one DIVEBUDDY_OPERATOR_TEXT and goes on at once.  KIND is one of
//   info     a plain event line
//   token    a RoboChat token read and accepted (the OLED shows the stream of them)
//   program  the program as parsed so far (replaces the last one)
//   prompt   a question for the diver, shown until cleared; without TEXT it takes the prompt down
//   clear    clear the OLED; TEXT, if any, is its first new line
// TEXT is the rest of the line (single spaces kept, ends at '#'), printable ASCII, at most 50
// characters; info, token and program need one.  E.g.  say prompt DIVE TO 3 M? YES/NO
#ifndef DB_VISION_MISSION_H
#define DB_VISION_MISSION_H

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace db::vision {

enum class StepKind { Arm, Depth, Forward, Wait, Surface, Disarm, Say, Mode, Program };

// say: the kinds, with the values of DIVEBUDDY_OPERATOR_KIND.
enum class SayKind : uint8_t { Info = 0, Token = 1, Program = 2, Prompt = 3, Clear = 4 };
constexpr size_t kSayTextMax = 50; // DIVEBUDDY_OPERATOR_TEXT text[50]

struct MissionStep {
	StepKind kind;
	double arg[4] = {0, 0, 0, 0};
	int line = 0;
	std::string text;     // the line, for messages
	SayKind say_kind = SayKind::Info;
	std::string say_text; // say: what to show
};

// Parse a mission file; on error false with err = "file:line: what (expected ...)".
bool mission_load(const std::string &path, std::vector<MissionStep> &out, std::string &err);

// What the runner knows of the robot, from its telemetry.
struct RobotView {
	bool heard = false;      // any heartbeat from the control stack yet
	bool armed = false;
	bool have_depth = false;
	double depth_m = 0;
	int arm_ack = -1;        // last COMMAND_ACK result for ARM_DISARM, -1 none since the request
	int mode = -1;           // the control stack's mode (HEARTBEAT custom_mode, DIVEBUDDY_MODE)

	// For the program executive (vision/executive.h).  The counters only grow: a reader keeps
	// the last value it saw and tells a new message from a repeated look at the same one.
	uint32_t heartbeats = 0;   // HEARTBEATs heard from the control stack
	uint32_t arm_acks = 0;     // ARM_DISARM COMMAND_ACKs heard (arm_ack: the last one's result)
	bool have_heading = false; // VFR_HUD heading, degrees 0..359 (the IMU's yaw, compass frame)
	double heading_deg = 0;
	// The surface GPS (GPS_RAW_INT, 1 Hz; fix type NO_GPS without a receiver, NO_FIX under water).
	uint32_t gps_seq = 0;      // GPS_RAW_INTs heard
	int gps_fix_type = 0;      // GPS_FIX_TYPE of the last one: 3 = a 3D fix
	double lat_deg = 0, lon_deg = 0, gps_alt_m = 0; // of the last one with a fix (fix_type >= 2)
	// STATUSTEXT: the control stack's events (modes, failsafes, refusals; and the operator text
	// the vision stack sent, mirrored back).
	uint32_t statustext_seq = 0; // STATUSTEXTs heard
	int statustext_severity = -1;
	std::string statustext;      // the last one (at most 50 characters)
	// The last "failsafe NAME: ACTION" line (link_parse_failsafe): kept apart from statustext,
	// because the mode change it causes is said in the same tick and would hide it.
	uint32_t failsafe_seq = 0;   // such lines heard
	std::string failsafe_name;   // "leak"
	std::string failsafe_action; // "surface" (failsafe_action_name in firmware/failsafe.c)

	// The failsafes the control stack said are acting with hover or worse ("failsafe NAME:
	// ACTION") and has not said are cleared ("failsafe NAME cleared"), at most 32 names.  While
	// any is, the executive starts nothing and stops what runs.
	std::vector<std::string> failsafes_active;

	// Not telemetry: the vision loop's own count of the diver's programs that ran to an end
	// (vision/programmer.h), and how the last one ended (ok: done, or stopped by the diver's
	// card), for the mission's `program` step.
	uint32_t programs_ended = 0;
	bool program_ok = true;
	std::string program_end;
};

// What the runner wants sent this step.
struct MissionOutput {
	bool send_arm = false;   // a COMMAND_LONG ARM_DISARM this step
	bool arm_value = false;
	double depth_target_m = 0;
	double surge = 0;
	int send_mode = -1;      // a DO_SET_MODE to this DIVEBUDDY_MODE this step (-1: none)
	bool send_say = false;   // a DIVEBUDDY_OPERATOR_TEXT this step (Link::send_operator_text)
	SayKind say_kind = SayKind::Info;
	std::string say_text;
};

class MissionRunner {
public:
	explicit MissionRunner(std::vector<MissionStep> steps);
	// Advance at time t_s with what is known of the robot; fills what to send.
	void step(double t_s, RobotView &robot, MissionOutput &out);
	bool finished() const { return finished_; }
	int status() const { return status_; } // 0 success; 1 a step failed
	const std::string &message() const { return message_; }
	size_t index() const { return index_; }
	size_t size() const { return steps_.size(); }
	// Set when the step changed in the last call (for progress lines).
	bool advanced() const { return advanced_; }
	// While the diver's program runs the runner is not stepped; its step's clock stops too, so a
	// step's time limit counts only the time it had the robot.  resume(t_s) after pause(t_s).
	void pause(double t_s);
	void resume(double t_s);

private:
	void begin(double t_s);
	void fail(const std::string &why);
	void next(double t_s);
	std::vector<MissionStep> steps_;
	size_t index_ = 0;
	double step_start_s_ = 0, window_start_s_ = -1, last_request_s_ = -1e9;
	bool started_ = false, finished_ = false, advanced_ = false;
	bool program_armed_ = false;   // the `program` step has noted programs_ended
	double paused_at_s_ = -1;      // pause() time, -1 while running
	uint32_t programs_seen_ = 0;
	int status_ = 0;
	std::string message_;
	MissionOutput hold_{};
};

} // namespace db::vision
#endif
