// SPDX-License-Identifier: Apache-2.0
#include "mission.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include "db_mav.h"

namespace db::vision {

namespace {
struct Syntax {
	const char *word;
	StepKind kind;
	int nargs;
	const char *usage;
	double lo[4], hi[4];
};

const Syntax kSyntax[] = {
	{"arm", StepKind::Arm, 0, "arm", {}, {}},
	{"depth", StepKind::Depth, 4, "depth TARGET_M TOL_M HOLD_S TIMEOUT_S", {0, 0.01, 0, 1}, {100, 10, 600, 3600}},
	{"forward", StepKind::Forward, 2, "forward SURGE SECONDS", {-1, 0}, {1, 3600}},
	{"wait", StepKind::Wait, 1, "wait SECONDS", {0}, {3600}},
	{"surface", StepKind::Surface, 2, "surface MAX_DEPTH_M TIMEOUT_S", {0, 1}, {10, 3600}},
	{"disarm", StepKind::Disarm, 0, "disarm", {}, {}},
	{"say", StepKind::Say, 0, "say info|token|program|prompt|clear TEXT...", {}, {}},
	{"mode", StepKind::Mode, 0, "mode idle|swim|hover|surface|walk", {}, {}},
	{"program", StepKind::Program, 1, "program TIMEOUT_S", {1}, {3600}},
};

struct SayWord {
	const char *word;
	SayKind kind;
	bool needs_text;
};
const SayWord kSayWords[] = {
	{"info", SayKind::Info, true},     {"token", SayKind::Token, true},
	{"program", SayKind::Program, true}, {"prompt", SayKind::Prompt, false},
	{"clear", SayKind::Clear, false},
};

// say KIND TEXT...: the rest of ss after the kind, runs of blanks folded to one space.
bool parse_say(std::istringstream &ss, MissionStep &st, const std::string &where, std::string &err)
{
	const char *usage = " (expected: say info|token|program|prompt|clear TEXT...)";
	std::string kind;
	if (!(ss >> kind)) {
		err = where + "missing kind" + usage;
		return false;
	}
	const SayWord *w = nullptr;
	for (const auto &k : kSayWords)
		if (kind == k.word)
			w = &k;
	if (!w) {
		err = where + "unknown say kind '" + kind + "'" + usage;
		return false;
	}
	std::string text, tok;
	while (ss >> tok)
		text += (text.empty() ? "" : " ") + tok;
	for (unsigned char ch : text)
		if (ch < 0x20 || ch >= 0x7f) {
			err = where + "say text must be printable ASCII (what the OLED font has)";
			return false;
		}
	if (text.size() > kSayTextMax) {
		err = where + "say text is " + std::to_string(text.size()) + " characters; at most " +
		      std::to_string(kSayTextMax) + " fit a DIVEBUDDY_OPERATOR_TEXT";
		return false;
	}
	if (text.empty() && w->needs_text) {
		err = where + "say " + kind + " needs a text" + usage;
		return false;
	}
	st.say_kind = w->kind;
	st.say_text = text;
	return true;
}

// tunable: how long arming may take, and how often the request is repeated.
constexpr double kArmTimeoutS = 10, kArmRetryS = 1;
} // namespace

bool mission_load(const std::string &path, std::vector<MissionStep> &out, std::string &err)
{
	std::ifstream in(path);
	if (!in) {
		err = path + ": cannot open mission file: " + std::strerror(errno);
		return false;
	}
	out.clear();
	std::string line;
	for (int n = 1; std::getline(in, line); n++) {
		std::string body = line.substr(0, line.find('#'));
		std::istringstream ss(body);
		std::string word;
		if (!(ss >> word))
			continue;
		const Syntax *syn = nullptr;
		for (const auto &s : kSyntax)
			if (word == s.word)
				syn = &s;
		auto where = path + ":" + std::to_string(n) + ": ";
		if (!syn) {
			err = where + "unknown step '" + word + "' (known: arm, depth, forward, wait, surface, disarm, say, mode)";
			return false;
		}
		MissionStep st{syn->kind, {0, 0, 0, 0}, n, body, SayKind::Info, {}};
		if (syn->kind == StepKind::Mode) {
			static const struct {
				const char *name;
				int mode;
			} modes[] = {{"idle", DIVEBUDDY_MODE_IDLE}, {"swim", DIVEBUDDY_MODE_SWIM},
				     {"hover", DIVEBUDDY_MODE_HOVER}, {"surface", DIVEBUDDY_MODE_SURFACE},
				     {"walk", DIVEBUDDY_MODE_WALK}};
			std::string name, extra;
			ss >> name;
			st.arg[0] = -1;
			for (const auto &m : modes)
				if (name == m.name)
					st.arg[0] = m.mode;
			if (st.arg[0] < 0 || (ss >> extra)) {
				err = where + (name.empty() ? std::string("mode needs a name") : "'" + name + (st.arg[0] < 0 ? "' is not a mode" : "' takes nothing after it")) +
				      " (expected: " + syn->usage + ")";
				return false;
			}
			out.push_back(st);
			continue;
		}
		if (syn->kind == StepKind::Say) {
			if (!parse_say(ss, st, where, err))
				return false;
			out.push_back(st);
			continue;
		}
		std::string tok;
		int i = 0;
		while (ss >> tok) {
			if (i == syn->nargs) {
				err = where + "too many values (expected: " + syn->usage + ")";
				return false;
			}
			char *end;
			double v = std::strtod(tok.c_str(), &end);
			if (*end || end == tok.c_str() || !std::isfinite(v)) {
				err = where + "'" + tok + "' is not a number (expected: " + syn->usage + ")";
				return false;
			}
			if (v < syn->lo[i] || v > syn->hi[i]) {
				std::ostringstream m;
				m << where << "value " << i + 1 << " (" << v << ") is out of range [" << syn->lo[i]
				  << ", " << syn->hi[i] << "] (" << syn->usage << ")";
				err = m.str();
				return false;
			}
			st.arg[i++] = v;
		}
		if (i != syn->nargs) {
			err = where + "missing values (expected: " + syn->usage + ")";
			return false;
		}
		out.push_back(st);
	}
	if (out.empty()) {
		err = path + ": the mission has no steps";
		return false;
	}
	return true;
}

MissionRunner::MissionRunner(std::vector<MissionStep> steps) : steps_(std::move(steps)) {}

void MissionRunner::fail(const std::string &why)
{
	finished_ = true;
	status_ = 1;
	message_ = "step " + std::to_string(index_ + 1) + " (line " + std::to_string(steps_[index_].line) +
		   ": " + steps_[index_].text + "): " + why;
}

void MissionRunner::begin(double t_s)
{
	step_start_s_ = t_s;
	window_start_s_ = -1;
	last_request_s_ = -1e9;
	advanced_ = true;
}

void MissionRunner::next(double t_s)
{
	index_++;
	if (index_ == steps_.size()) {
		finished_ = true;
		status_ = 0;
		message_ = "mission complete";
		return;
	}
	begin(t_s);
}

void MissionRunner::pause(double t_s)
{
	if (paused_at_s_ < 0)
		paused_at_s_ = t_s;
}

void MissionRunner::resume(double t_s)
{
	if (paused_at_s_ < 0)
		return;
	const double d = std::max(0.0, t_s - paused_at_s_);
	paused_at_s_ = -1;
	step_start_s_ += d;
	if (window_start_s_ >= 0)
		window_start_s_ += d;
	last_request_s_ += d;
}

void MissionRunner::step(double t_s, RobotView &robot, MissionOutput &out)
{
	advanced_ = false;
	if (!started_) {
		started_ = true;
		begin(t_s);
	}
	out = hold_;
	out.send_arm = false;
	out.send_say = false;
	out.send_mode = -1;
	if (finished_)
		return;
	const MissionStep &s = steps_[index_];
	double elapsed = t_s - step_start_s_;
	switch (s.kind) {
	case StepKind::Arm:
	case StepKind::Disarm: {
		bool want = s.kind == StepKind::Arm;
		if (robot.heard && robot.armed == want) {
			next(t_s);
			break;
		}
		if (elapsed > kArmTimeoutS) {
			fail(std::string("the robot did not ") + (want ? "arm" : "disarm") + " within 10 s" +
			     (robot.arm_ack > 0 ? " (last answer: MAV_RESULT " + std::to_string(robot.arm_ack) + ")" : ""));
			break;
		}
		if (t_s - last_request_s_ >= kArmRetryS) {
			out.send_arm = true;
			out.arm_value = want;
			last_request_s_ = t_s;
			robot.arm_ack = -1;
		}
		break;
	}
	case StepKind::Depth: {
		hold_.depth_target_m = out.depth_target_m = s.arg[0];
		if (robot.have_depth && std::fabs(robot.depth_m - s.arg[0]) <= s.arg[1]) {
			if (window_start_s_ < 0)
				window_start_s_ = t_s;
			if (t_s - window_start_s_ >= s.arg[2]) {
				next(t_s);
				break;
			}
		} else {
			window_start_s_ = -1;
		}
		if (elapsed > s.arg[3])
			fail("depth " + std::to_string(robot.depth_m) + " m not held near the target in time");
		break;
	}
	case StepKind::Forward:
		if (elapsed >= s.arg[1]) {
			hold_.surge = out.surge = 0;
			next(t_s);
		} else {
			hold_.surge = out.surge = s.arg[0];
		}
		break;
	case StepKind::Wait:
		if (elapsed >= s.arg[0])
			next(t_s);
		break;
	case StepKind::Mode:
		if (robot.heard && robot.mode == (int)s.arg[0]) {
			next(t_s);
			break;
		}
		if (elapsed > kArmTimeoutS) {
			fail("the robot did not enter mode " + std::to_string((int)s.arg[0]) + " within 10 s (it is in " +
			     std::to_string(robot.mode) + ")");
			break;
		}
		if (t_s - last_request_s_ >= kArmRetryS) {
			out.send_mode = (int)s.arg[0];
			last_request_s_ = t_s;
		}
		break;
	case StepKind::Say: // fire and forget: the control stack does not acknowledge operator text
		out.send_say = true;
		out.say_kind = s.say_kind;
		out.say_text = s.say_text;
		next(t_s);
		break;
	case StepKind::Program:
		// The diver programs the robot with cards and the executive runs it (vision/programmer.h;
		// while it runs, the vision loop sends the executive's commands instead of these).
		if (!program_armed_) {
			program_armed_ = true;
			programs_seen_ = robot.programs_ended;
		}
		hold_.surge = out.surge = 0;
		if (robot.programs_ended != programs_seen_) {
			program_armed_ = false;
			// The program left the robot somewhere else: hold it there, not where this step
			// found it (the next step says where to go).
			if (robot.have_depth)
				hold_.depth_target_m = out.depth_target_m = std::max(0.0, robot.depth_m);
			if (!robot.program_ok)
				fail("the diver's program ended: " + robot.program_end);
			else
				next(t_s);
		} else if (elapsed > s.arg[0]) {
			program_armed_ = false;
			fail("no program from the diver ran to its end within " + std::to_string((int)s.arg[0]) + " s");
		}
		break;
	case StepKind::Surface:
		hold_.depth_target_m = out.depth_target_m = 0;
		hold_.surge = out.surge = 0;
		if (robot.have_depth && robot.depth_m <= s.arg[0])
			next(t_s);
		else if (elapsed > s.arg[1])
			fail("still at " + std::to_string(robot.depth_m) + " m");
		break;
	}
}

} // namespace db::vision
