// SPDX-License-Identifier: Apache-2.0
#include "executive.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "db_mav.h"
#include "link.h"

namespace db::vision {

bool NoTracker::tune(double, std::string &why)
{
	why = "no tracker: TUNETRACKER cannot run";
	return false;
}

bool NoTracker::follow(bool on, double, std::string &why)
{
	if (!on)
		return true;
	why = "no tracker: FOLLOW cannot run";
	return false;
}

const char *to_string(ExecState s)
{
	switch (s) {
	case ExecState::Idle: return "idle";
	case ExecState::Running: return "running";
	case ExecState::Done: return "done";
	case ExecState::Interrupted: return "interrupted";
	case ExecState::Failed: return "failed";
	}
	return "?";
}

const char *to_string(Interrupt i)
{
	switch (i) {
	case Interrupt::StopCard: return "STOP card";
	case Interrupt::ResetCard: return "RESET card";
	case Interrupt::Failsafe: return "failsafe";
	case Interrupt::LinkLost: return "link lost";
	}
	return "?";
}

namespace {

constexpr int kModes = DIVEBUDDY_MODE_FAULT + 1;

// A line for the OLED: printable ASCII, at most kSayTextMax characters, cut at a word if it must be.
std::string fit(const std::string &in)
{
	std::string s;
	for (unsigned char ch : in)
		s += (ch >= 0x20 && ch < 0x7f) ? (char)ch : '?';
	if (s.size() <= kSayTextMax)
		return s;
	size_t cut = s.rfind(' ', kSayTextMax);
	if (cut == std::string::npos || cut < kSayTextMax / 2)
		cut = kSayTextMax;
	s.resize(cut);
	while (!s.empty() && (s.back() == ' ' || s.back() == ':' || s.back() == ','))
		s.pop_back();
	return s;
}

std::string seconds(double s)
{
	char b[32];
	if (std::fabs(s - std::round(s)) < 1e-9)
		std::snprintf(b, sizeof b, "%.0f", s);
	else
		std::snprintf(b, sizeof b, "%.1f", s);
	return b;
}

bool timed(Action a)
{
	return param_kind(a) == ParamKind::Duration;
}

// The failsafe actions (failsafe_action_name) that take the robot away from the program.
bool stops_program(const std::string &action)
{
	return action == "hover" || action == "surface" || action == "surface open-loop" || action == "stop all" ||
	       action == "kill";
}

// Great-circle bearing (degrees from north) and distance (m) from (lat1, lon1) to (lat2, lon2).
void bearing_to(double lat1, double lon1, double lat2, double lon2, double &bearing_deg, double &dist_m)
{
	const double r = 6371000, d2r = M_PI / 180;
	const double p1 = lat1 * d2r, p2 = lat2 * d2r, dl = (lon2 - lon1) * d2r;
	const double a = std::sin((p2 - p1) / 2) * std::sin((p2 - p1) / 2) +
			 std::cos(p1) * std::cos(p2) * std::sin(dl / 2) * std::sin(dl / 2);
	dist_m = 2 * r * std::atan2(std::sqrt(a), std::sqrt(1 - a));
	bearing_deg = std::atan2(std::sin(dl) * std::cos(p2), std::cos(p1) * std::sin(p2) - std::sin(p1) * std::cos(p2) * std::cos(dl)) / d2r;
	if (bearing_deg < 0)
		bearing_deg += 360;
}

} // namespace

std::string exec_progress_text(const Command &c, size_t i, size_t n)
{
	std::string s = std::to_string(i + 1) + "/" + std::to_string(n) + " " + to_string(c.action);
	if (c.action == Action::NPicture)
		s += " x" + std::to_string(c.count);
	else if (timed(c.action))
		s += " " + seconds(c.duration_s) + "s";
	return fit(s);
}

struct Executive::Impl {
	ExecParams p;
	NoMedia no_media;
	NoTracker no_tracker;
	MediaSink *media = nullptr;
	TrackerControl *tracker = nullptr;

	ExecState state = ExecState::Idle;
	std::vector<Command> cmds;
	std::vector<std::string> tokens;
	bool uses_depth = false;
	size_t index = 0;
	std::vector<CommandOutcome> outcomes;
	std::string progress, message;
	double program_t0 = 0;
	std::vector<ExecSay> queued; // lines from start()/interrupt(), said at the next step

	// The link and the robot, followed on every step.
	bool stepped = false;
	uint32_t hb_seen = 0, fs_seen = 0, acks_seen = 0;
	double hb_t = 0, last_t = 0;
	int mode_seen = -1;

	// An interrupt from a card (or the caller), acted on at the next step.
	bool pending = false;
	Interrupt pending_why = Interrupt::StopCard;
	std::string pending_detail;

	// Arming -> Commands while Running; Closing (asking for the final mode) or Quiet after.
	enum Phase { Arming, Commands, Closing, Quiet } phase = Quiet;
	double arm_t0 = 0, last_arm_t = -1e9;
	bool begun = false; // the current command has begun

	// What the executive commands.
	int want_mode = -1;
	double want_since = 0, last_mode_t = -1e9;
	double asked_t[kModes];
	double surge = 0, yaw = 0, last_motion_t = -1e9;
	bool motion_now = false;
	bool have_target = false;
	double target = 0, last_depth_t = -1e9, sent_target = NAN;
	bool walking = false;
	double close_until = 0;

	// The current command.
	double cmd_t0 = 0, ramp_base = 0;
	int pics = 0, pic_done = 0, pic_id = 0;
	double pic_next_t = 0, pic_req_t = 0;
	bool movie_on = false, following = false, surfaced = false;
	double lost_since = -1, surfaced_t = 0;
	uint32_t gps_seq0 = 0;
	bool have_ref_fix = false;
	double ref_lat = 0, ref_lon = 0;
	CommandOutcome::Kind trouble_kind = CommandOutcome::Done;

	// During step().
	const RobotView *r = nullptr;
	ExecOutput *out = nullptr;
	double t = 0;

	Impl()
	{
		for (double &a : asked_t)
			a = -1e9;
	}

	MediaSink &ms() { return media ? *media : no_media; }
	TrackerControl &tr() { return tracker ? *tracker : no_tracker; }

	void say(SayKind k, const std::string &text) { out->say.push_back({k, fit(text)}); }
	void log(const std::string &text) { ms().event(t, text); }
	std::string at() const
	{
		return std::to_string(std::min(index + 1, cmds.size())) + "/" + std::to_string(cmds.size());
	}
	int move_mode() const { return walking ? DIVEBUDDY_MODE_WALK : DIVEBUDDY_MODE_SWIM; }
	int hold_mode() const { return walking ? DIVEBUDDY_MODE_WALK : DIVEBUDDY_MODE_HOVER; }

	double speed_of(const Command &c) const
	{
		return (double)std::clamp<int64_t>(c.speed, p.speed_min, p.speed_max);
	}
	// A motion's size at the command's SPEED: its SPEED 1 value and a step per unit above.
	double at_speed(const Command &c, double speed1, double per_speed) const
	{
		return speed1 + (speed_of(c) - 1) * per_speed;
	}

	void set_mode(int m)
	{
		if (m != want_mode) {
			want_mode = m;
			want_since = t;
			last_mode_t = -1e9;
		}
	}
	void set_motion(double s, double y)
	{
		s = std::clamp(s, -1.0, 1.0);
		y = std::clamp(y, -1.0, 1.0);
		if (s != surge || y != yaw)
			motion_now = true;
		surge = s;
		yaw = y;
	}
	void set_target(double d)
	{
		target = std::clamp(d, 0.0, p.max_depth_m);
		have_target = true;
	}

	MediaMeta meta(const Command &c, int k, int n) const
	{
		MediaMeta m;
		m.t_s = t;
		m.command_index = index + 1;
		m.command_count = cmds.size();
		m.position = c.position;
		m.action = to_string(c.action);
		m.picture = k;
		m.pictures = n;
		m.robot = *r;
		return m;
	}

	// A mode the heartbeat shows that the executive did not cause.
	bool ours(int mode, int before) const
	{
		if (mode == want_mode)
			return true;
		if (mode >= 0 && mode < kModes && t - asked_t[mode] <= p.mode_grace_s)
			return true;
		// The control stack starts the swim itself on a motion or depth command in IDLE.
		return before == DIVEBUDDY_MODE_IDLE && mode == DIVEBUDDY_MODE_SWIM;
	}

	// ---- the end of a program ----

	void stop_actions(const char *why)
	{
		if (movie_on) {
			movie_on = false;
			MediaResult m = ms().stop_movie(t);
			log(std::string("movie stopped (") + why + "): " + to_string(m.state) + (m.error.empty() ? "" : ", " + m.error));
		}
		if (following) {
			following = false;
			std::string w;
			tr().follow(false, t, w);
		}
		if (pic_id > 0) {
			ms().cancel_picture(pic_id);
			pic_id = 0;
		}
	}

	void end_command(CommandOutcome::Kind k, const std::string &note)
	{
		if (index < outcomes.size() && outcomes[index].kind == CommandOutcome::Running) {
			outcomes[index].kind = k;
			if (!note.empty())
				outcomes[index].note = note;
		}
	}

	// Zero motion now (a last MANUAL_CONTROL); nothing else.
	void zero_motion_now()
	{
		surge = yaw = 0;
		out->send_motion = true;
		out->surge = out->yaw_rate = 0;
		last_motion_t = t;
	}

	void finish(ExecState s, const std::string &msg, const std::string &outcome_log)
	{
		state = s;
		message = msg;
		ms().end_program(t, outcome_log);
	}

	// STOP, RESET: hover (or stand, walking), zero motion, and ask until it shows.
	void close_with_hover(Interrupt why)
	{
		stop_actions(to_string(why));
		end_command(CommandOutcome::Interrupted, std::string("by a ") + to_string(why));
		const std::string where = at();
		if (why == Interrupt::ResetCard)
			say(SayKind::Clear, "RESET at " + where);
		else
			say(SayKind::Program, "STOPPED at " + where);
		progress = (why == Interrupt::ResetCard ? "RESET at " : "STOPPED at ") + where;
		finish(ExecState::Interrupted, std::string("stopped by a ") + to_string(why) + " at " + where,
		       std::string("stopped by a ") + to_string(why) + " at " + where);
		begin_closing(r->armed ? hold_mode() : -1);
	}

	void begin_closing(int mode)
	{
		phase = Closing;
		close_until = t + p.close_s;
		want_mode = mode;
		want_since = t;
		last_mode_t = -1e9;
		zero_motion_now();
		emit_mode();
	}

	// A failsafe or the link lost: say so, and from now on send nothing.
	void go_quiet(Interrupt why, const std::string &detail)
	{
		stop_actions(to_string(why));
		const std::string where = at();
		end_command(CommandOutcome::Interrupted, std::string("by ") + to_string(why) + (detail.empty() ? "" : " " + detail));
		std::string line;
		if (why == Interrupt::Failsafe)
			line = (detail.empty() ? std::string("failsafe") : detail.rfind("mode ", 0) == 0 ? detail + " forced" : "failsafe " + detail) +
			       ": program stopped";
		else
			line = "link lost: program stopped";
		say(SayKind::Program, (why == Interrupt::Failsafe ? "FAILSAFE at " : "LINK LOST at ") + where);
		say(SayKind::Info, line);
		progress = (why == Interrupt::Failsafe ? "FAILSAFE at " : "LINK LOST at ") + where;
		finish(ExecState::Interrupted, line + " at " + where, line + " at " + where);
		phase = Quiet;
		want_mode = -1;
	}

	// The program cannot go on: zero motion once, say why, and send nothing more (the robot
	// keeps the mode it is in; nothing is asked of a control stack that just refused).
	void fail_program(const std::string &why)
	{
		stop_actions("failed");
		const std::string where = at();
		end_command(CommandOutcome::Failed, why);
		say(SayKind::Program, "FAILED at " + where);
		say(SayKind::Info, why);
		progress = "FAILED at " + where;
		finish(ExecState::Failed, why, "failed at " + where + ": " + why);
		if (r->armed)
			zero_motion_now();
		phase = Quiet;
		want_mode = -1;
	}

	void program_done()
	{
		size_t skipped = 0;
		for (const CommandOutcome &o : outcomes)
			skipped += o.kind != CommandOutcome::Done;
		const std::string n = std::to_string(cmds.size());
		progress = "done " + n + "/" + n;
		say(SayKind::Program, progress);
		std::string msg = "program done: " + n + " commands in " + seconds(std::round(t - program_t0)) + " s";
		if (skipped)
			msg += " (" + std::to_string(skipped) + " not as asked: see the log)";
		finish(ExecState::Done, msg, "done");
		// It ends in hover; a robot surfacing or walking stays as it is (and a last STOP's
		// HOVER is still asked for until it shows).
		begin_closing(want_mode == DIVEBUDDY_MODE_SWIM ? DIVEBUDDY_MODE_HOVER : want_mode);
	}

	// ---- sends ----

	void emit_mode()
	{
		if (want_mode < 0 || (r->heard && r->mode == want_mode))
			return;
		if (t - last_mode_t >= p.mode_retry_s) {
			out->send_mode = want_mode;
			last_mode_t = t;
			asked_t[want_mode] = t;
		}
	}

	void emit_setpoints()
	{
		emit_mode();
		if (have_target && (std::isnan(sent_target) || std::fabs(target - sent_target) >= p.depth_resend_m - 1e-9 ||
				    t - last_depth_t >= p.depth_refresh_s - 1e-9)) {
			out->send_depth = true;
			out->depth_target_m = target;
			sent_target = target;
			last_depth_t = t;
		}
		if (motion_now || t - last_motion_t >= p.motion_refresh_s - 1e-9) {
			out->send_motion = true;
			out->surge = surge;
			out->yaw_rate = yaw;
			last_motion_t = t;
			motion_now = false;
		}
	}

	// ---- commands ----

	enum class Next { Stay, Go };

	Next skip(const Command &c, const std::string &why, CommandOutcome::Kind k = CommandOutcome::Skipped)
	{
		say(SayKind::Info, why);
		log(std::string(to_string(c.action)) + " " + (k == CommandOutcome::Skipped ? "skipped" : "not as asked") + ": " + why);
		end_command(k, why);
		return Next::Go;
	}

	// The diver's DEPTH, in a program that sets it: taken when it changes (docs/executive.md).
	void apply_depth_var(const Command &c)
	{
		if (!uses_depth || walking || c.action == Action::Surface || c.action == Action::GpsFix)
			return;
		const bool changed = index == 0 ? c.depth_m > 0 : c.depth_m != cmds[index - 1].depth_m;
		if (changed)
			set_target((double)c.depth_m);
	}

	void gps_report(const Command &c)
	{
		std::string line, logline;
		const bool fix_now = r->gps_seq > 0 && r->gps_fix_type >= GPS_FIX_TYPE_3D_FIX;
		char b[96];
		if (r->have_heading)
			std::snprintf(b, sizeof b, "heading %.0f deg", r->heading_deg);
		else
			std::snprintf(b, sizeof b, "heading unknown");
		line = b;
		if (fix_now && have_ref_fix) {
			double brg, dist;
			bearing_to(ref_lat, ref_lon, r->lat_deg, r->lon_deg, brg, dist);
			std::snprintf(b, sizeof b, ", %.0f deg %.0f m from fix", brg, dist);
			line += b;
		} else if (fix_now) { // no reference yet: where it is
			std::snprintf(b, sizeof b, ", at %.5f %.5f", r->lat_deg, r->lon_deg);
			line += b;
		} else {
			line += ", no GPS fix";
		}
		logline = line;
		if (fix_now) {
			std::snprintf(b, sizeof b, " (here %.7f %.7f)", r->lat_deg, r->lon_deg);
			logline += b;
		}
		say(SayKind::Info, line);
		log(std::string(to_string(c.action)) + ": " + logline);
		if (!r->have_heading && !fix_now)
			end_command(CommandOutcome::Skipped, "no heading and no GPS fix");
		else
			end_command(CommandOutcome::Done, logline);
	}

	// Something went wrong in the current command that does not stop the program: it ends as
	// k (Failed, Skipped) with the note, when its time is up.
	void trouble(CommandOutcome::Kind k, const std::string &note)
	{
		trouble_kind = k;
		if (index < outcomes.size())
			outcomes[index].note = note;
	}

	Next begin(const Command &c)
	{
		cmd_t0 = t;
		trouble_kind = CommandOutcome::Done;
		pics = pic_done = pic_id = 0;
		movie_on = following = surfaced = false;
		lost_since = -1;
		outcomes[index].kind = CommandOutcome::Running;
		progress = exec_progress_text(c, index, cmds.size());
		say(SayKind::Program, progress);
		log("command " + progress);
		apply_depth_var(c);
		std::string why;
		switch (c.action) {
		case Action::Forward:
		case Action::Backward:
			set_mode(move_mode());
			set_motion((c.action == Action::Forward ? 1 : -1) * at_speed(c, p.surge_speed1, p.surge_per_speed), 0);
			break;
		case Action::TurnLeft:
		case Action::TurnRight:
			set_mode(move_mode());
			set_motion(walking ? 0 : p.turn_surge,
				   (c.action == Action::TurnRight ? 1 : -1) * at_speed(c, p.turn_yaw_speed1, p.turn_yaw_per_speed));
			break;
		case Action::SwimCircle:
			if (walking)
				return skip(c, "SWIMCIRCLE: not while walking (GAIT_SWIM first)");
			set_mode(DIVEBUDDY_MODE_SWIM);
			set_motion(at_speed(c, p.surge_speed1, p.surge_per_speed), p.circle_yaw);
			break;
		case Action::Up:
		case Action::Down: {
			if (walking)
				return skip(c, std::string(to_string(c.action)) + ": not while walking (GAIT_SWIM first)");
			const double base = have_target ? target : r->have_depth ? r->depth_m : NAN;
			if (!std::isfinite(base))
				return skip(c, std::string(to_string(c.action)) + ": no depth reading from the robot yet");
			ramp_base = std::clamp(base, 0.0, p.max_depth_m);
			set_target(base);
			set_mode(DIVEBUDDY_MODE_HOVER);
			set_motion(0, 0);
			break;
		}
		case Action::Hover:
		case Action::Stop:
			set_mode(hold_mode());
			set_motion(0, 0);
			break;
		case Action::Surface:
		case Action::GpsFix:
			set_mode(DIVEBUDDY_MODE_SURFACE);
			set_motion(0, 0);
			set_target(0);
			walking = false;
			break;
		case Action::GpsBearing:
			gps_report(c);
			break;
		case Action::TakePicture:
		case Action::NPicture:
			set_mode(hold_mode());
			set_motion(0, 0);
			pics = c.action == Action::TakePicture ? 1 : (int)std::max<int64_t>(0, c.count);
			pic_next_t = t + p.picture_settle_s;
			if (!pics)
				return skip(c, "NPICTURE 0: no picture to take", CommandOutcome::Done);
			break;
		case Action::RecordVideo:
			set_mode(hold_mode());
			set_motion(0, 0);
			if (ms().start_movie(meta(c, 0, 0), c.duration_s, why)) {
				movie_on = true;
			} else { // the choreography keeps its time: hover for the duration
				say(SayKind::Info, "MOVIE failed: " + why);
				log("RECORD_VIDEO: hovering for " + seconds(c.duration_s) + " s without a movie: " + why);
				trouble(CommandOutcome::Failed, why);
			}
			break;
		case Action::TuneTracker:
			set_mode(hold_mode());
			set_motion(0, 0);
			if (!tr().tune(t, why))
				return skip(c, why);
			break;
		case Action::FollowDiver:
			if (tr().follow(true, t, why)) {
				following = true;
				set_mode(move_mode());
				set_motion(0, 0);
			} else {
				set_mode(hold_mode());
				set_motion(0, 0);
				say(SayKind::Info, why);
				log("FOLLOW_DIVER: hovering for " + seconds(c.duration_s) + " s instead: " + why);
				trouble(CommandOutcome::Skipped, "hovered instead: " + why);
			}
			break;
		case Action::GaitSwim:
			walking = false;
			set_mode(DIVEBUDDY_MODE_SWIM);
			set_motion(0, 0);
			break;
		case Action::GaitWalk:
			walking = true;
			set_mode(DIVEBUDDY_MODE_WALK);
			set_motion(0, 0);
			break;
		case Action::PowerCycle:
			return skip(c, "POWER_CYCLE refused: never from a card");
		}
		return Next::Stay;
	}

	Next pictures(const Command &c)
	{
		std::string why;
		if (pic_id > 0) {
			MediaResult m = ms().picture(pic_id);
			bool over = false;
			if (m.state == MediaResult::Done) {
				over = true;
			} else if (m.state == MediaResult::Failed || m.state == MediaResult::None) {
				why = m.error.empty() ? "the picture was lost" : m.error;
				over = true;
			} else if (t - pic_req_t > p.picture_timeout_s) {
				ms().cancel_picture(pic_id);
				why = "no camera frame in " + seconds(p.picture_timeout_s) + " s";
				over = true;
			}
			if (!over)
				return Next::Stay;
			if (!why.empty()) {
				say(SayKind::Info, "PICTURE failed: " + why);
				log("picture " + std::to_string(pic_done + 1) + " failed: " + why);
				trouble(CommandOutcome::Failed, "picture " + std::to_string(pic_done + 1) + " failed: " + why);
			}
			pic_done++;
			pic_id = 0;
			pic_next_t = pic_req_t + p.picture_interval_s;
		}
		if (pic_done >= pics)
			return Next::Go;
		if (t + 1e-9 < pic_next_t)
			return Next::Stay;
		pic_req_t = t;
		const int id = ms().request_picture(meta(c, c.action == Action::NPicture ? pic_done + 1 : 0,
							c.action == Action::NPicture ? pics : 0),
						    why);
		if (id > 0) {
			pic_id = id;
			return Next::Stay;
		}
		say(SayKind::Info, "PICTURE failed: " + why);
		trouble(CommandOutcome::Failed, "picture " + std::to_string(pic_done + 1) + " failed: " + why);
		log("picture " + std::to_string(pic_done + 1) + " failed: " + why);
		pic_done++;
		pic_next_t = t + p.picture_interval_s;
		return pic_done >= pics ? pictures(c) : Next::Stay;
	}

	// The tracker's lines (tuned, lost, searching, found again) go to the operator and the log.
	void tracker_reports(const Command &c)
	{
		for (std::string line; tr().take_report(line);) {
			say(SayKind::Info, line);
			log(std::string(to_string(c.action)) + ": " + line);
		}
	}

	void follow_step(double dt)
	{
		// Lost time counts from what the tracker sees; the servo may still want something while
		// the target is lost (hold still, then a slow search yaw).
		const bool seen = tr().target_visible();
		if (seen)
			lost_since = -1;
		else if (lost_since < 0)
			lost_since = t;
		if (!seen && t - lost_since > p.follow_lost_s) {
			set_motion(0, 0);
			std::string w;
			tr().follow(false, t, w);
			following = false;
			set_mode(hold_mode());
			say(SayKind::Info, "FOLLOW: diver lost, hovering");
			log("FOLLOW_DIVER: the diver lost for " + seconds(p.follow_lost_s) + " s: hovering for the rest");
			trouble(CommandOutcome::Failed, "the diver was lost");
			return;
		}
		TrackerSetpoint sp;
		if (!tr().setpoint(t, sp)) {
			set_motion(0, 0);
			return;
		}
		set_mode(DIVEBUDDY_MODE_SWIM);
		const double surge_cmd = std::isfinite(sp.surge) ? sp.surge : 0;
		const double yaw_cmd = std::isfinite(sp.yaw_rate) ? sp.yaw_rate : 0;
		set_motion(std::clamp(surge_cmd, -p.follow_max_surge, p.follow_max_surge), yaw_cmd);
		if (std::isfinite(sp.depth_rate_m_s) && sp.depth_rate_m_s != 0) {
			double base = have_target ? target : r->have_depth ? r->depth_m : NAN;
			// The robot reaches a new depth seconds after the servo asks: a target moved at the
			// servo's rate from the last target alone would run far past the diver and back.
			if (std::isfinite(base) && r->have_depth)
				base = std::clamp(base, r->depth_m - p.follow_depth_lead_m, r->depth_m + p.follow_depth_lead_m);
			if (std::isfinite(base))
				set_target(std::clamp(base, 0.0, p.max_depth_m) + sp.depth_rate_m_s * dt);
		}
	}

	Next update(const Command &c, double dt)
	{
		const double el = t - cmd_t0;
		switch (c.action) {
		case Action::Up:
		case Action::Down: {
			const double rate = at_speed(c, p.depth_rate_speed1_m_s, p.depth_rate_per_speed_m_s);
			const double d = std::min(el, c.duration_s) * rate;
			set_target(c.action == Action::Up ? ramp_base - d : ramp_base + d);
			break;
		}
		case Action::FollowDiver:
			if (following) {
				tracker_reports(c);
				follow_step(dt);
			}
			break;
		case Action::Stop:
		case Action::GpsBearing:
		case Action::PowerCycle:
			end_command(CommandOutcome::Done, "");
			return Next::Go;
		case Action::Surface:
			if (r->have_depth && r->depth_m < p.surface_depth_m) {
				end_command(CommandOutcome::Done, "");
				return Next::Go;
			}
			if (el > p.surface_timeout_s) {
				char b[96];
				if (r->have_depth)
					std::snprintf(b, sizeof b, "SURFACE: still at %.1f m after %s s", r->depth_m,
						      seconds(p.surface_timeout_s).c_str());
				else
					std::snprintf(b, sizeof b, "SURFACE: no depth reading after %s s",
						      seconds(p.surface_timeout_s).c_str());
				fail_program(b);
				return Next::Stay;
			}
			return Next::Stay;
		case Action::GpsFix:
			if (!surfaced) {
				if (r->have_depth && r->depth_m < p.surface_depth_m) {
					surfaced = true;
					surfaced_t = t;
					gps_seq0 = r->gps_seq; // a fix from before the surfacing is not this one
				} else if (el > p.surface_timeout_s) {
					fail_program("GPSFIX: not at the surface after " + seconds(p.surface_timeout_s) + " s");
					return Next::Stay;
				}
				return Next::Stay;
			}
			if (r->gps_seq != gps_seq0 && r->gps_fix_type >= GPS_FIX_TYPE_3D_FIX) {
				char b[64];
				std::snprintf(b, sizeof b, "GPS fix %.5f %.5f", r->lat_deg, r->lon_deg);
				say(SayKind::Info, b);
				char l[96];
				std::snprintf(l, sizeof l, "GPSFIX: 3D fix %.7f %.7f after %.0f s", r->lat_deg, r->lon_deg, t - cmd_t0);
				log(l);
				if (!have_ref_fix) {
					have_ref_fix = true;
					ref_lat = r->lat_deg;
					ref_lon = r->lon_deg;
				}
				end_command(CommandOutcome::Done, l);
				return Next::Go;
			}
			if (t - surfaced_t > p.gps_timeout_s)
				return skip(c, "GPSFIX: no 3D fix in " + seconds(p.gps_timeout_s) + " s", CommandOutcome::TimedOut);
			return Next::Stay;
		case Action::TakePicture:
		case Action::NPicture:
			if (pictures(c) == Next::Stay)
				return Next::Stay;
			end_command(trouble_kind, "");
			return Next::Go;
		case Action::TuneTracker:
			tracker_reports(c);
			if (tr().tuned()) {
				log("TUNETRACKER: tuned after " + seconds(std::round(el)) + " s");
				end_command(CommandOutcome::Done, "");
				return Next::Go;
			}
			if (el > p.tune_timeout_s)
				return skip(c, "TUNETRACKER: not tuned in " + seconds(p.tune_timeout_s) + " s", CommandOutcome::TimedOut);
			return Next::Stay;
		case Action::GaitSwim:
		case Action::GaitWalk:
			if (r->heard && r->mode == want_mode) {
				end_command(CommandOutcome::Done, "");
				return Next::Go;
			}
			return Next::Stay; // the mode timeout fails the program if it never shows
		default:
			break;
		}
		// A timed command.
		if (el + 1e-9 < c.duration_s)
			return Next::Stay;
		if (movie_on) {
			movie_on = false;
			MediaResult m = ms().stop_movie(t);
			if (m.state == MediaResult::Done) {
				log("MOVIE: " + std::to_string(m.frames) + " frames in " + m.path + (m.error.empty() ? "" : " (" + m.error + ")"));
			} else {
				say(SayKind::Info, "MOVIE failed: " + m.error);
				log("MOVIE failed: " + m.error);
				trouble(CommandOutcome::Failed, m.error);
			}
		}
		if (following) {
			following = false;
			std::string w;
			tr().follow(false, t, w);
		}
		end_command(trouble_kind, "");
		return Next::Go;
	}

	void run_commands(double dt)
	{
		int instant = 0;
		while (state == ExecState::Running && index < cmds.size()) {
			const Command &c = cmds[index];
			Next n = Next::Stay;
			if (!begun) {
				begun = true;
				n = begin(c);
				if (state != ExecState::Running)
					return;
			}
			if (n == Next::Stay)
				n = update(c, dt);
			if (state != ExecState::Running || n == Next::Stay)
				return;
			const bool instantly = t - cmd_t0 < 1e-9;
			index++;
			begun = false;
			if (instantly && ++instant >= p.max_instant_per_step)
				return;
		}
		if (state == ExecState::Running && index >= cmds.size())
			program_done();
	}

	// ---- a step ----

	void arming()
	{
		if (!r->heard)
			return; // the link timeout decides
		if (r->armed) {
			phase = Commands;
			log(std::string("armed; the robot is ") + divebuddy_mode_name(r->mode));
			return;
		}
		if (!p.arm_at_start) {
			fail_program(std::string("the robot is ") + divebuddy_mode_name(r->mode) + ": arm it first");
			return;
		}
		if (r->arm_acks != acks_seen && r->arm_ack != MAV_RESULT_ACCEPTED) {
			const bool said = r->statustext.rfind("arm refused", 0) == 0;
			fail_program(said ? r->statustext : "arm refused (MAV_RESULT " + std::to_string(r->arm_ack) + ")");
			return;
		}
		if (t - arm_t0 > p.arm_timeout_s) {
			fail_program("the robot did not arm in " + seconds(p.arm_timeout_s) + " s");
			return;
		}
		if (t - last_arm_t >= p.mode_retry_s) {
			out->send_arm = true;
			last_arm_t = t;
			asked_t[DIVEBUDDY_MODE_IDLE] = t;
		}
	}

	void step(double now, const RobotView &robot, ExecOutput &o)
	{
		o = ExecOutput{};
		r = &robot;
		out = &o;
		t = now;
		if (!stepped) {
			stepped = true;
			hb_seen = robot.heartbeats;
			fs_seen = robot.failsafe_seq;
			acks_seen = robot.arm_acks;
			mode_seen = robot.heard ? robot.mode : -1;
			hb_t = last_t = now;
		}
		const double dt = std::max(0.0, now - last_t);
		last_t = now;
		if (robot.heartbeats != hb_seen) {
			hb_seen = robot.heartbeats;
			hb_t = now;
		}
		const int before = mode_seen;
		const bool mode_changed = robot.heard && robot.mode != mode_seen;
		if (robot.heard)
			mode_seen = robot.mode;
		const bool fs_new = robot.failsafe_seq != fs_seen;
		fs_seen = robot.failsafe_seq;

		for (ExecSay &s : queued)
			o.say.push_back(std::move(s));
		queued.clear();

		const bool active = state == ExecState::Running || phase == Closing;
		if (active) {
			// What the control stack did comes first: a STOP card in the same step as a
			// failsafe must not ask for HOVER against it.
			bool quiet = true;
			Interrupt why = Interrupt::Failsafe;
			std::string detail;
			if (fs_new && stops_program(robot.failsafe_action)) {
				detail = robot.failsafe_name;
			} else if (mode_changed && !ours(robot.mode, before)) {
				detail = std::string("mode ") + divebuddy_mode_name(robot.mode);
			} else if (!robot.failsafes_active.empty()) {
				// A failsafe still acting (a program started under it, or one whose first
				// line this stack missed): nothing is asked of the robot until it clears.
				detail = robot.failsafes_active.front() + " active";
			} else if (now - hb_t > p.link_timeout_s) {
				why = Interrupt::LinkLost;
			} else if (pending && (pending_why == Interrupt::Failsafe || pending_why == Interrupt::LinkLost)) {
				why = pending_why;
				detail = pending_detail;
			} else {
				quiet = false;
			}
			if (fs_new && !quiet && state == ExecState::Running) // warn, neutral: the control stack coped
				log("control stack: failsafe " + robot.failsafe_name + ": " + robot.failsafe_action);
			if (quiet) {
				pending = false;
				if (state == ExecState::Running)
					go_quiet(why, detail);
				else
					phase = Quiet; // closing: stop asking for anything
				acks_seen = robot.arm_acks;
				return;
			}
			if (pending) {
				pending = false;
				if (state == ExecState::Running) {
					close_with_hover(pending_why);
					acks_seen = robot.arm_acks;
					return;
				}
			}
		}
		if (state == ExecState::Running) {
			if (phase == Arming)
				arming();
			if (state == ExecState::Running && phase == Commands)
				run_commands(dt);
			if (state == ExecState::Running) {
				if (phase == Commands) {
					if (want_mode >= 0 && robot.heard && robot.mode != want_mode &&
					    now - want_since > p.mode_timeout_s) {
						std::string why = std::string("the robot did not go ") + divebuddy_mode_name(want_mode) +
								  " (it is " + divebuddy_mode_name(robot.mode) + ")";
						if (!robot.statustext.empty())
							log("the control stack said: " + robot.statustext);
						fail_program(why + (robot.statustext.find("refused") != std::string::npos
									    ? ": " + robot.statustext
									    : ""));
					} else {
						emit_setpoints();
					}
				}
			}
		} else if (phase == Closing) {
			if (want_mode < 0 || (robot.heard && robot.mode == want_mode) || now > close_until)
				phase = Quiet;
			else
				emit_mode();
		}
		acks_seen = robot.arm_acks;
	}
};

Executive::Executive(const ExecParams &p, MediaSink *media, TrackerControl *tracker) : impl_(std::make_unique<Impl>())
{
	impl_->p = p;
	impl_->media = media;
	impl_->tracker = tracker;
}

Executive::~Executive() = default;

bool Executive::start(std::vector<Command> cmds, const std::vector<std::string> &tokens, double t_s, std::string *why)
{
	Impl &m = *impl_;
	if (m.state == ExecState::Running) {
		if (why)
			*why = "a program is running (" + m.progress + "): STOP it first";
		return false;
	}
	m.cmds = std::move(cmds);
	m.tokens = tokens;
	m.uses_depth = false;
	for (const std::string &tok : tokens) {
		Token k;
		if (robochat_lex(tok, k) && k.kind == TokenKind::Variable && k.var == Var::Depth)
			m.uses_depth = true;
	}
	m.index = 0;
	m.begun = false;
	m.outcomes.assign(m.cmds.size(), CommandOutcome{});
	m.message.clear();
	m.progress.clear();
	m.pending = false;
	m.state = ExecState::Running;
	m.phase = Impl::Arming;
	m.program_t0 = m.arm_t0 = t_s;
	m.last_arm_t = -1e9;
	m.want_mode = -1;
	m.last_motion_t = -1e9;
	m.motion_now = true;
	m.surge = m.yaw = 0;
	m.have_target = false;
	m.sent_target = NAN;
	m.have_ref_fix = false;
	m.walking = m.stepped && m.mode_seen == DIVEBUDDY_MODE_WALK;
	// A program started long after the last step: the link's silence counts from now.
	m.hb_t = std::max(m.hb_t, t_s);
	std::string err;
	m.t = t_s;
	if (!m.ms().begin_program(m.tokens, m.cmds, t_s, err))
		m.queued.push_back({SayKind::Info, fit("media: " + err)});
	if (m.cmds.empty()) {
		m.state = ExecState::Done;
		m.phase = Impl::Quiet;
		m.message = "empty program: nothing to do";
		m.progress = "done 0/0";
		m.ms().end_program(t_s, "empty program");
	}
	return true;
}

void Executive::step(double t_s, const RobotView &robot, ExecOutput &out)
{
	impl_->step(t_s, robot, out);
}

bool Executive::interrupt(Interrupt why, const std::string &detail, double t_s)
{
	Impl &m = *impl_;
	(void)t_s;
	if (m.state != ExecState::Running && m.phase != Impl::Closing)
		return false;
	m.pending = true;
	m.pending_why = why;
	m.pending_detail = detail;
	return m.state == ExecState::Running;
}

ExecState Executive::state() const { return impl_->state; }
size_t Executive::index() const { return impl_->index; }
size_t Executive::size() const { return impl_->cmds.size(); }
const std::string &Executive::progress() const { return impl_->progress; }
const std::string &Executive::message() const { return impl_->message; }
const std::vector<CommandOutcome> &Executive::outcomes() const { return impl_->outcomes; }

} // namespace db::vision
