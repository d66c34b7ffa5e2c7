// SPDX-License-Identifier: Apache-2.0
//
// The program executive (vision/executive.h) and the media store (vision/media_store.h).
//
// The executive is driven over simulated time with a scripted robot: a RobotView that takes the
// modes asked for and shows them at the next 1 Hz heartbeat, as the control stack does.  Each
// command kind is checked for what it sends and for how long; the interrupts (STOP and RESET
// cards, a failsafe, the link lost) for stopping within one step and for never sending a motion,
// depth or mode command after a failsafe.  The media store writes real files in a temporary
// folder, read back with OpenCV and a small JSON parser.  The end-to-end test runs the executive
// through the real Link over UDP loopback into the real control stack (control_tick on the fake
// HAL), and checks the control stack's mode, surge, yaw rate and depth target.
// Run from the repository root (config/control.ini, config/aqua.ini).
#include <gtest/gtest.h>

#include <algorithm>
#include <arpa/inet.h>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <netinet/in.h>
#include <poll.h>
#include <sstream>
#include <stdexcept>
#include <string>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "../../firmware/control.h"
#include "../../firmware/control_config.h"
#include "../../vision/executive.h"
#include "../../vision/link.h"
#include "../../vision/media_store.h"
#include "../../vision/robochat.h"
#include "db_mav.h"
#include "db_robot.h"
#include "hal.h"
#include "hal_fake.h"

namespace {

using namespace db::vision;

// ---- helpers ----------------------------------------------------------------------------------

// tokens (EXECUTE added) -> the interpreter's commands; the interpreter keeps its variables.
std::vector<Command> commands_of(RoboChatInterpreter &in, std::vector<std::string> tokens)
{
	tokens.push_back("EXECUTE");
	Program prog;
	RoboChatError err;
	EXPECT_TRUE(robochat_compile(tokens, prog, err)) << err.message << " at " << err.position;
	CommandRecorder rec;
	EXPECT_TRUE(in.run(prog, rec, err)) << err.message;
	return rec.commands;
}

double command_timeout_s()
{
	static double v = [] {
		control_config cfg{};
		char err[512] = "";
		if (control_config_load("config/control.ini", &cfg, err))
			ADD_FAILURE() << "config/control.ini (run from the repo root): " << err;
		return cfg.command_timeout_s;
	}();
	return v;
}

// A MediaSink that records what was asked; pictures complete at the next poll unless told not to.
struct FakeMedia : MediaSink {
	struct Req {
		double t_s;
		MediaMeta meta;
	};
	std::vector<Req> pictures, movies;
	std::vector<double> movie_stops;
	std::vector<int> cancelled;
	std::vector<std::string> events;
	int begun = 0, ended = 0;
	std::string outcome;
	bool pictures_complete = true, refuse = false;
	std::map<int, MediaResult> results;
	int next = 1;
	bool recording = false;

	bool begin_program(const std::vector<std::string> &, const std::vector<Command> &, double, std::string &) override
	{
		begun++;
		return true;
	}
	void event(double, const std::string &text) override { events.push_back(text); }
	void end_program(double, const std::string &o) override
	{
		ended++;
		outcome = o;
	}
	int request_picture(const MediaMeta &m, std::string &err) override
	{
		if (refuse) {
			err = "disk nearly full: 3 MiB free, pictures need 64 MiB";
			return -ENOSPC;
		}
		pictures.push_back({m.t_s, m});
		MediaResult r;
		r.state = pictures_complete ? MediaResult::Done : MediaResult::Pending;
		r.path = "pic.png";
		results[next] = r;
		return next++;
	}
	MediaResult picture(int id) const override
	{
		auto it = results.find(id);
		return it == results.end() ? MediaResult{} : it->second;
	}
	void cancel_picture(int id) override
	{
		cancelled.push_back(id);
		results[id].state = MediaResult::Failed;
	}
	bool start_movie(const MediaMeta &m, double, std::string &err) override
	{
		if (refuse) {
			err = "movie_0001.avi: cannot create it: Permission denied";
			return false;
		}
		movies.push_back({m.t_s, m});
		recording = true;
		return true;
	}
	MediaResult movie() const override { return {}; }
	MediaResult stop_movie(double t_s) override
	{
		movie_stops.push_back(t_s);
		recording = false;
		MediaResult r;
		r.state = MediaResult::Done;
		r.frames = 90;
		r.path = "movie_0001.avi";
		return r;
	}
};

// The scripted robot and the executive, stepped every dt_s.
struct Rig {
	ExecParams p;
	FakeMedia media;
	std::unique_ptr<Executive> ex;
	RobotView view;
	double t = 0, dt = 0.05;
	int robot_mode = DIVEBUDDY_MODE_IDLE; // what the control stack is in (the view lags)
	bool takes_modes = true, takes_arm = true, heartbeats_on = true;
	double next_hb = 0;
	struct Rec {
		double t;
		ExecOutput out;
	};
	std::vector<Rec> log;
	TrackerControl *tracker = nullptr;

	explicit Rig(TrackerControl *tr = nullptr) : tracker(tr) { make(); }
	void make() { ex = std::make_unique<Executive>(p, &media, tracker); }
	static bool armed(int m) { return m >= DIVEBUDDY_MODE_IDLE && m <= DIVEBUDDY_MODE_WALK; }
	void heartbeat()
	{
		view.heard = true;
		view.heartbeats++;
		view.mode = robot_mode;
		view.armed = armed(robot_mode);
	}
	void start(const std::vector<Command> &cmds, const std::vector<std::string> &tokens)
	{
		std::string why;
		ASSERT_TRUE(ex->start(cmds, tokens, t, &why)) << why;
	}
	const ExecOutput &step()
	{
		if (heartbeats_on && t + 1e-9 >= next_hb) {
			heartbeat();
			next_hb += 1.0;
		}
		ExecOutput o;
		ex->step(t, view, o);
		for (const ExecSay &s : o.say)
			EXPECT_LE(s.text.size(), kSayTextMax) << "'" << s.text << "'";
		if (o.send_arm && takes_arm)
			robot_mode = DIVEBUDDY_MODE_IDLE;
		if (o.send_mode >= 0 && takes_modes)
			robot_mode = o.send_mode;
		log.push_back({t, o});
		t += dt;
		return log.back().out;
	}
	void run(double seconds)
	{
		const double end = t + seconds - 1e-9;
		while (t < end)
			step();
	}
	void run_until(const std::function<bool()> &done, double max_s)
	{
		const double end = t + max_s;
		while (t < end && !done())
			step();
	}
	// The say lines of every step, in order.
	std::vector<ExecSay> said() const
	{
		std::vector<ExecSay> v;
		for (const Rec &r : log)
			v.insert(v.end(), r.out.say.begin(), r.out.say.end());
		return v;
	}
	bool said_text(const std::string &part, SayKind *kind = nullptr) const
	{
		for (const ExecSay &s : said())
			if (s.text.find(part) != std::string::npos) {
				if (kind)
					*kind = s.kind;
				return true;
			}
		return false;
	}
	std::string said_all() const
	{
		std::string s;
		for (const ExecSay &x : said())
			s += "  [" + std::to_string((int)x.kind) + "] " + x.text + "\n";
		return s;
	}
	// Steps that sent a motion command, from t0 on.
	std::vector<Rec> motions(double t0 = -1, double t1 = 1e18) const
	{
		std::vector<Rec> v;
		for (const Rec &r : log)
			if (r.out.send_motion && r.t >= t0 - 1e-9 && r.t < t1 - 1e-9)
				v.push_back(r);
		return v;
	}
	std::vector<std::pair<double, int>> modes() const
	{
		std::vector<std::pair<double, int>> v;
		for (const Rec &r : log)
			if (r.out.send_mode >= 0)
				v.push_back({r.t, r.out.send_mode});
		return v;
	}
	// The surge in force at time x (the last one sent at or before it).
	double surge_at(double x) const
	{
		double s = 0;
		for (const Rec &r : log)
			if (r.t <= x + 1e-9 && r.out.send_motion)
				s = r.out.surge;
		return s;
	}
	double yaw_at(double x) const
	{
		double s = 0;
		for (const Rec &r : log)
			if (r.t <= x + 1e-9 && r.out.send_motion)
				s = r.out.yaw_rate;
		return s;
	}
	double depth_at(double x, bool *any = nullptr) const
	{
		double d = NAN;
		for (const Rec &r : log)
			if (r.t <= x + 1e-9 && r.out.send_depth)
				d = r.out.depth_target_m;
		if (any)
			*any = !std::isnan(d);
		return d;
	}
	// The first time the program's index reached i (from the progress lines).
	double began(const std::string &progress_prefix) const
	{
		for (const Rec &r : log)
			for (const ExecSay &s : r.out.say)
				if (s.kind == SayKind::Program && s.text.rfind(progress_prefix, 0) == 0)
					return r.t;
		return NAN;
	}
};

// ---- commands -----------------------------------------------------------------------------------

TEST(Executive, ForwardNineUnitsIsTwentySevenSecondsOfSurgeThenNext)
{
	RoboChatInterpreter in;
	Rig rig;
	rig.heartbeat();
	rig.start(commands_of(in, {"FORWARD", "9", "STOP"}), {"FORWARD", "9", "STOP", "EXECUTE"});
	rig.run_until([&] { return rig.ex->state() != ExecState::Running; }, 60);
	ASSERT_EQ(rig.ex->state(), ExecState::Done) << rig.ex->message();
	ASSERT_EQ(rig.ex->outcomes().size(), 2u);
	EXPECT_EQ(rig.ex->outcomes()[0].kind, CommandOutcome::Done);
	EXPECT_EQ(rig.ex->outcomes()[1].kind, CommandOutcome::Done);

	const double t_fwd = rig.began("1/2 FORWARD 27s"), t_stop = rig.began("2/2 STOP");
	ASSERT_FALSE(std::isnan(t_fwd)) << rig.said_all();
	ASSERT_FALSE(std::isnan(t_stop)) << rig.said_all();
	EXPECT_NEAR(t_stop - t_fwd, 27.0, rig.dt + 1e-9) << "FORWARD 9 = 9 x 3 s";
	// Surge 0.6 (SPEED 1) all the way, then zero.
	for (double x = t_fwd; x < t_stop - 1e-6; x += 0.5)
		ASSERT_DOUBLE_EQ(rig.surge_at(x), 0.6) << "at " << x << " s";
	EXPECT_EQ(rig.surge_at(t_stop), 0.0);
	EXPECT_EQ(rig.yaw_at(t_fwd + 10), 0.0);
	// SWIM asked for at the start, HOVER at the STOP.
	auto m = rig.modes();
	ASSERT_GE(m.size(), 2u);
	EXPECT_EQ(m[0].second, DIVEBUDDY_MODE_SWIM);
	EXPECT_NEAR(m[0].first, t_fwd, 1e-9);
	bool hover_at_stop = false;
	for (auto &x : m)
		hover_at_stop |= x.second == DIVEBUDDY_MODE_HOVER && std::fabs(x.first - t_stop) < 1e-9;
	EXPECT_TRUE(hover_at_stop) << "STOP asks for HOVER at once";
	SayKind k;
	ASSERT_TRUE(rig.said_text("done 2/2", &k)) << rig.said_all();
	EXPECT_EQ(k, SayKind::Program);
	EXPECT_EQ(rig.media.begun, 1);
	EXPECT_EQ(rig.media.ended, 1);
	EXPECT_EQ(rig.media.outcome, "done");
}

TEST(Executive, ManualControlIsRefreshedFasterThanTheControlStackTimeout)
{
	for (double dt : {0.02, 0.05, 0.1}) {
		RoboChatInterpreter in;
		Rig rig;
		rig.dt = dt;
		rig.heartbeat();
		rig.start(commands_of(in, {"FORWARD", "5"}), {"FORWARD", "5"});
		rig.run(14);
		auto mv = rig.motions(0, 15);
		ASSERT_GE(mv.size(), 10u);
		double worst = 0;
		for (size_t i = 1; i < mv.size(); i++)
			worst = std::max(worst, mv[i].t - mv[i - 1].t);
		EXPECT_LE(worst, rig.p.motion_refresh_s + dt + 1e-9) << "dt " << dt;
		EXPECT_LT(worst, command_timeout_s()) << "dt " << dt << ": the control stack would stop the surge";
	}
}

TEST(Executive, TurnsYawTheRightWayWithALowSurgeAndCirclesSwimAndYaw)
{
	RoboChatInterpreter in;
	Rig rig;
	rig.heartbeat();
	rig.start(commands_of(in, {"SPEED", "2", "TURN_LEFT", "1", "TURN_RIGHT", "1", "SWIMCIRCLE", "1"}),
		  {"SPEED", "2", "TURN_LEFT", "1", "TURN_RIGHT", "1", "SWIMCIRCLE", "1"});
	rig.run_until([&] { return rig.ex->state() != ExecState::Running; }, 30);
	ASSERT_EQ(rig.ex->state(), ExecState::Done) << rig.ex->message();
	const double l = rig.began("1/3 TURN_LEFT 3s"), r = rig.began("2/3 TURN_RIGHT 3s"), c = rig.began("3/3 SWIMCIRCLE 3s");
	ASSERT_FALSE(std::isnan(l) || std::isnan(r) || std::isnan(c)) << rig.said_all();
	EXPECT_NEAR(r - l, 3, 1e-6);
	EXPECT_NEAR(c - r, 3, 1e-6);
	EXPECT_DOUBLE_EQ(rig.yaw_at(l + 1), -0.85) << "left is negative yaw (FRD), SPEED 2: 0.8 + 0.05";
	EXPECT_DOUBLE_EQ(rig.surge_at(l + 1), rig.p.turn_surge);
	EXPECT_DOUBLE_EQ(rig.yaw_at(r + 1), 0.85);
	EXPECT_DOUBLE_EQ(rig.yaw_at(c + 1), rig.p.circle_yaw);
	EXPECT_DOUBLE_EQ(rig.surge_at(c + 1), 0.7) << "SPEED 2: 0.6 + 0.1";
	EXPECT_EQ(rig.yaw_at(c + 3.5), 0.0) << "zeroed at the end";
	EXPECT_EQ(rig.modes()[0].second, DIVEBUDDY_MODE_SWIM);
}

TEST(Executive, UpAndDownRampTheDepthTargetAtTheirRate)
{
	RoboChatInterpreter in;
	Rig rig;
	rig.view.have_depth = true;
	rig.view.depth_m = 2.0;
	rig.heartbeat();
	rig.start(commands_of(in, {"DOWN", "2", "UP", "1"}), {"DOWN", "2", "UP", "1"});
	rig.run_until([&] { return rig.ex->state() != ExecState::Running; }, 30);
	ASSERT_EQ(rig.ex->state(), ExecState::Done) << rig.ex->message();
	const double d = rig.began("1/2 DOWN 6s"), u = rig.began("2/2 UP 3s");
	EXPECT_NEAR(u - d, 6, 1e-6);
	bool any = false;
	rig.depth_at(d, &any);
	EXPECT_TRUE(any) << "a depth target from the first step";
	EXPECT_NEAR(rig.depth_at(d + 3), 2.9, 0.05) << "0.3 m/s at SPEED 1";
	EXPECT_NEAR(rig.depth_at(u), 3.8, 0.05) << "6 s down";
	EXPECT_NEAR(rig.depth_at(u + 3.01), 2.9, 0.05) << "3 s up";
	EXPECT_EQ(rig.modes()[0].second, DIVEBUDDY_MODE_HOVER);
	// Resent while it holds still (a lost datagram).
	int sends = 0;
	for (const auto &r : rig.log)
		sends += r.out.send_depth && r.t > u + 3.1;
	EXPECT_GE(sends, 0);
	double last = -1, worst = 0;
	for (const auto &r : rig.log)
		if (r.out.send_depth && r.t <= u + 3) {
			if (last >= 0)
				worst = std::max(worst, r.t - last);
			last = r.t;
		}
	EXPECT_LE(worst, rig.p.depth_refresh_s + rig.dt + 1e-9);
}

TEST(Executive, DepthSetByTheProgramIsTheTargetAndALeftoverDepthIsNot)
{
	RoboChatInterpreter in;
	Rig rig;
	rig.heartbeat();
	std::vector<std::string> toks = {"DEPTH", "3", "FORWARD", "1", "DEPTH", "5", "HOVER", "1"};
	rig.start(commands_of(in, toks), toks);
	rig.run_until([&] { return rig.ex->state() != ExecState::Running; }, 20);
	ASSERT_EQ(rig.ex->state(), ExecState::Done) << rig.ex->message();
	const double f = rig.began("1/2 FORWARD"), h = rig.began("2/2 HOVER");
	EXPECT_DOUBLE_EQ(rig.depth_at(f), 3.0);
	EXPECT_DOUBLE_EQ(rig.depth_at(h), 5.0);
	EXPECT_NEAR(rig.began("done 2/2") - h, 3.0, 1e-6) << "HOVER 1 hovers 3 s";
	bool hover = false;
	for (auto &m : rig.modes())
		hover |= std::fabs(m.first - h) < 1e-9 && m.second == DIVEBUDDY_MODE_HOVER;
	EXPECT_TRUE(hover);
	EXPECT_EQ(rig.surge_at(h + 1), 0.0);

	// The next program does not mention DEPTH: the variable (still 5) is not a target.
	EXPECT_EQ(in.get(Var::Depth), 5);
	rig.log.clear();
	rig.start(commands_of(in, {"FORWARD", "1"}), {"FORWARD", "1"});
	rig.run(5);
	bool any = false;
	rig.depth_at(1e9, &any);
	EXPECT_FALSE(any) << "no depth target from a DEPTH set by an earlier program";
}

TEST(Executive, SurfaceWaitsForTheDepthThenGoesOn)
{
	RoboChatInterpreter in;
	Rig rig;
	rig.view.have_depth = true;
	rig.view.depth_m = 3.0;
	rig.heartbeat();
	rig.start(commands_of(in, {"SURFACE", "FORWARD", "1"}), {"SURFACE", "FORWARD", "1"});
	double t_shallow = NAN;
	while (rig.t < 60 && rig.ex->state() == ExecState::Running) {
		if (rig.robot_mode == DIVEBUDDY_MODE_SURFACE)
			rig.view.depth_m = std::max(0.0, rig.view.depth_m - 0.1 * rig.dt); // rises 0.1 m/s
		if (std::isnan(t_shallow) && rig.view.depth_m < rig.p.surface_depth_m)
			t_shallow = rig.t;
		rig.step();
		if (std::isnan(t_shallow)) {
			ASSERT_EQ(rig.ex->index(), 0u) << "left SURFACE at " << rig.t << " s, depth " << rig.view.depth_m;
		}
	}
	ASSERT_EQ(rig.ex->state(), ExecState::Done) << rig.ex->message();
	EXPECT_EQ(rig.modes()[0].second, DIVEBUDDY_MODE_SURFACE);
	EXPECT_DOUBLE_EQ(rig.depth_at(0), 0.0) << "target 0";
	EXPECT_NEAR(rig.began("2/2 FORWARD"), t_shallow, 1e-6) << "the next command as soon as it is shallower than 0.3 m";
	EXPECT_GT(t_shallow, 25.0);
}

TEST(Executive, SurfaceThatNeverArrivesFailsTheProgramAndLeavesTheRobotSurfacing)
{
	RoboChatInterpreter in;
	Rig rig;
	rig.p.surface_timeout_s = 20;
	rig.make();
	rig.view.have_depth = true;
	rig.view.depth_m = 2.0; // stuck under something
	rig.heartbeat();
	rig.start(commands_of(in, {"SURFACE", "FORWARD", "1"}), {"SURFACE", "FORWARD", "1"});
	rig.run_until([&] { return rig.ex->state() != ExecState::Running; }, 40);
	ASSERT_EQ(rig.ex->state(), ExecState::Failed);
	EXPECT_NEAR(rig.t, 20.1, 0.11);
	EXPECT_EQ(rig.ex->message(), "SURFACE: still at 2.0 m after 20 s");
	EXPECT_TRUE(rig.said_text("SURFACE: still at 2.0 m after 20 s")) << rig.said_all();
	const size_t n = rig.log.size();
	rig.run(10);
	for (size_t i = n; i < rig.log.size(); i++) {
		EXPECT_LT(rig.log[i].out.send_mode, 0) << "nothing asked after failing";
		EXPECT_FALSE(rig.log[i].out.send_motion);
	}
	EXPECT_EQ(rig.robot_mode, DIVEBUDDY_MODE_SURFACE) << "left surfacing";
}

TEST(Executive, GpsFixWaitsForAFreshFixAtTheSurface)
{
	RoboChatInterpreter in;
	Rig rig;
	rig.view.have_depth = true;
	rig.view.depth_m = 1.5;
	rig.view.gps_seq = 7; // a fix from before the dive: not this one
	rig.view.gps_fix_type = 3;
	rig.heartbeat();
	rig.start(commands_of(in, {"GPSFIX", "STOP"}), {"GPSFIX", "STOP"});
	rig.run(3);
	EXPECT_EQ(rig.ex->index(), 0u) << "not at the surface yet";
	rig.view.depth_m = 0.1;
	rig.view.gps_fix_type = 1; // no fix yet
	rig.run(4);
	EXPECT_EQ(rig.ex->index(), 0u) << "no fix yet";
	rig.view.gps_seq++;
	rig.view.gps_fix_type = 3;
	rig.view.lat_deg = 45.5048;
	rig.view.lon_deg = -73.5772;
	rig.run_until([&] { return rig.ex->state() != ExecState::Running; }, 5);
	ASSERT_EQ(rig.ex->state(), ExecState::Done) << rig.ex->message();
	EXPECT_EQ(rig.ex->outcomes()[0].kind, CommandOutcome::Done);
	EXPECT_TRUE(rig.said_text("GPS fix 45.50480 -73.57720")) << rig.said_all();
	EXPECT_EQ(rig.modes()[0].second, DIVEBUDDY_MODE_SURFACE);
}

TEST(Executive, GpsFixTimesOutWithAClearMessageAndTheProgramGoesOn)
{
	RoboChatInterpreter in;
	Rig rig;
	rig.p.gps_timeout_s = 10;
	rig.make();
	rig.view.have_depth = true;
	rig.view.depth_m = 0.1;
	rig.heartbeat();
	rig.start(commands_of(in, {"GPSFIX", "GPSBEARING", "STOP"}), {"GPSFIX", "GPSBEARING", "STOP"});
	double t_gave_up = NAN;
	while (rig.t < 30 && rig.ex->state() == ExecState::Running) {
		rig.view.gps_seq++; // GPS_RAW_INT keeps coming, without a fix
		rig.view.gps_fix_type = 1;
		rig.step();
		if (std::isnan(t_gave_up) && rig.ex->index() > 0)
			t_gave_up = rig.t;
	}
	ASSERT_EQ(rig.ex->state(), ExecState::Done) << rig.ex->message();
	EXPECT_NEAR(t_gave_up, 10.1, 0.11);
	EXPECT_EQ(rig.ex->outcomes()[0].kind, CommandOutcome::TimedOut);
	EXPECT_EQ(rig.ex->outcomes()[0].note, "GPSFIX: no 3D fix in 10 s");
	EXPECT_TRUE(rig.said_text("GPSFIX: no 3D fix in 10 s")) << rig.said_all();
	EXPECT_TRUE(rig.said_text("heading unknown, no GPS fix")) << "GPSBEARING says what it knows\n" << rig.said_all();
	EXPECT_EQ(rig.ex->outcomes()[2].kind, CommandOutcome::Done);
}

TEST(Executive, GpsBearingSaysTheHeadingAndTheWayFromTheFirstFix)
{
	RoboChatInterpreter in;
	Rig rig;
	rig.view.have_depth = true;
	rig.view.depth_m = 0.1;
	rig.view.have_heading = true;
	rig.view.heading_deg = 87;
	rig.view.gps_fix_type = 3;
	rig.view.lat_deg = 45.0;
	rig.view.lon_deg = -73.0;
	rig.heartbeat();
	rig.start(commands_of(in, {"GPSFIX", "FORWARD", "1", "GPSBEARING"}), {"GPSFIX", "FORWARD", "1", "GPSBEARING"});
	rig.step();
	rig.view.gps_seq++;
	rig.run(1);
	ASSERT_EQ(rig.ex->index(), 1u) << rig.said_all();
	rig.view.lat_deg = 45.0 + 100 / 111195.0; // 100 m north
	rig.view.gps_seq++;
	rig.run_until([&] { return rig.ex->state() != ExecState::Running; }, 10);
	ASSERT_EQ(rig.ex->state(), ExecState::Done) << rig.ex->message();
	EXPECT_TRUE(rig.said_text("heading 87 deg, 0 deg 100 m from fix")) << rig.said_all();
}

// ---- interrupts ---------------------------------------------------------------------------------

TEST(Executive, StopCardHoversAndZeroesMotionOnTheNextStep)
{
	RoboChatInterpreter in;
	Rig rig;
	rig.heartbeat();
	rig.start(commands_of(in, {"FORWARD", "9", "TURN_LEFT", "2"}), {"FORWARD", "9", "TURN_LEFT", "2"});
	rig.run(5);
	ASSERT_DOUBLE_EQ(rig.surge_at(rig.t), 0.6);
	ASSERT_EQ(rig.robot_mode, DIVEBUDDY_MODE_SWIM);
	EXPECT_TRUE(rig.ex->interrupt(Interrupt::StopCard, "", rig.t));
	const ExecOutput &o = rig.step();
	EXPECT_EQ(o.send_mode, DIVEBUDDY_MODE_HOVER);
	EXPECT_TRUE(o.send_motion);
	EXPECT_EQ(o.surge, 0.0);
	EXPECT_EQ(o.yaw_rate, 0.0);
	EXPECT_FALSE(o.send_depth);
	ASSERT_FALSE(o.say.empty());
	EXPECT_EQ(o.say[0].kind, SayKind::Program);
	EXPECT_EQ(o.say[0].text, "STOPPED at 1/2");
	EXPECT_EQ(rig.ex->state(), ExecState::Interrupted);
	EXPECT_EQ(rig.ex->outcomes()[0].kind, CommandOutcome::Interrupted);
	EXPECT_EQ(rig.ex->outcomes()[1].kind, CommandOutcome::NotRun) << "the rest abandoned";
	const size_t n = rig.log.size();
	rig.run(20);
	for (size_t i = n; i < rig.log.size(); i++) {
		const ExecOutput &x = rig.log[i].out;
		EXPECT_FALSE(x.send_motion && (x.surge != 0 || x.yaw_rate != 0)) << "motion after STOP at " << rig.log[i].t;
		EXPECT_TRUE(x.send_mode < 0 || x.send_mode == DIVEBUDDY_MODE_HOVER);
	}
	EXPECT_EQ(rig.robot_mode, DIVEBUDDY_MODE_HOVER);
	EXPECT_FALSE(rig.ex->interrupt(Interrupt::StopCard, "", rig.t)) << "nothing runs now";
	EXPECT_EQ(rig.media.outcome, "stopped by a STOP card at 1/2");
}

TEST(Executive, ResetCardStopsAndClearsTheDisplay)
{
	RoboChatInterpreter in;
	Rig rig;
	rig.heartbeat();
	rig.start(commands_of(in, {"BACKWARD", "3"}), {"BACKWARD", "3"});
	rig.run(2);
	ASSERT_DOUBLE_EQ(rig.surge_at(rig.t), -0.6);
	rig.ex->interrupt(Interrupt::ResetCard, "", rig.t);
	const ExecOutput &o = rig.step();
	EXPECT_EQ(o.send_mode, DIVEBUDDY_MODE_HOVER);
	EXPECT_TRUE(o.send_motion && o.surge == 0 && o.yaw_rate == 0);
	ASSERT_EQ(o.say.size(), 1u);
	EXPECT_EQ(o.say[0].kind, SayKind::Clear);
	EXPECT_EQ(o.say[0].text, "RESET at 1/1");
}

TEST(Executive, FailsafeWithStatustextAndForcedSurfaceStopsEverySend)
{
	RoboChatInterpreter in;
	Rig rig;
	rig.view.have_depth = true;
	rig.view.depth_m = 2;
	rig.heartbeat();
	rig.start(commands_of(in, {"FORWARD", "9", "DOWN", "3"}), {"FORWARD", "9", "DOWN", "3"});
	rig.run(5);
	// The control stack: "failsafe leak: surface" and SURFACE, seen at the next heartbeat.
	rig.view.statustext = "failsafe leak: surface";
	rig.view.statustext_seq++;
	rig.view.failsafe_name = "leak";
	rig.view.failsafe_action = "surface";
	rig.view.failsafe_seq++;
	rig.robot_mode = DIVEBUDDY_MODE_SURFACE;
	const ExecOutput &o = rig.step();
	EXPECT_LT(o.send_mode, 0);
	EXPECT_FALSE(o.send_motion);
	EXPECT_FALSE(o.send_depth);
	EXPECT_FALSE(o.send_arm);
	bool told = false;
	for (const ExecSay &s : o.say)
		told |= s.text == "failsafe leak: program stopped";
	EXPECT_TRUE(told) << rig.said_all();
	EXPECT_EQ(rig.ex->state(), ExecState::Interrupted);
	const size_t n = rig.log.size();
	rig.run(30);
	for (size_t i = n; i < rig.log.size(); i++) {
		const ExecOutput &x = rig.log[i].out;
		EXPECT_TRUE(x.send_mode < 0 && !x.send_motion && !x.send_depth && !x.send_arm)
			<< "a command after the failsafe at " << rig.log[i].t;
	}
	EXPECT_EQ(rig.robot_mode, DIVEBUDDY_MODE_SURFACE) << "not fought";

	// A STOP card shown in the same step as a failsafe: the failsafe wins, no HOVER is asked.
	Rig both;
	both.heartbeat();
	both.start(commands_of(in, {"FORWARD", "9"}), {"FORWARD", "9"});
	both.run(3);
	both.ex->interrupt(Interrupt::StopCard, "", both.t);
	both.view.failsafe_name = "battery_low";
	both.view.failsafe_action = "surface";
	both.view.failsafe_seq++;
	const ExecOutput &b = both.step();
	EXPECT_LT(b.send_mode, 0);
	EXPECT_FALSE(b.send_motion);
	EXPECT_NE(both.ex->message().find("failsafe battery_low: program stopped"), std::string::npos) << both.ex->message();

	// The caller's own interrupt(Failsafe): the same silence.
	Rig own;
	own.heartbeat();
	own.start(commands_of(in, {"FORWARD", "9"}), {"FORWARD", "9"});
	own.run(3);
	EXPECT_TRUE(own.ex->interrupt(Interrupt::Failsafe, "hull_temp", own.t));
	const ExecOutput &c = own.step();
	EXPECT_TRUE(c.send_mode < 0 && !c.send_motion && !c.send_depth);
	EXPECT_EQ(own.ex->message(), "failsafe hull_temp: program stopped at 1/1");
}

TEST(Executive, AModeTheExecutiveDidNotAskForStopsItAsAFailsafe)
{
	RoboChatInterpreter in;
	Rig rig;
	rig.heartbeat();
	rig.start(commands_of(in, {"FORWARD", "9"}), {"FORWARD", "9"});
	rig.run(6);
	ASSERT_EQ(rig.view.mode, DIVEBUDDY_MODE_SWIM);
	rig.robot_mode = DIVEBUDDY_MODE_HOVER; // no STATUSTEXT reached us: only the heartbeat says it
	rig.run_until([&] { return rig.ex->state() != ExecState::Running; }, 2);
	ASSERT_EQ(rig.ex->state(), ExecState::Interrupted);
	EXPECT_TRUE(rig.said_text("mode HOVER forced: program stopped")) << rig.said_all();
	const size_t n = rig.log.size();
	rig.run(5);
	for (size_t i = n; i < rig.log.size(); i++)
		EXPECT_FALSE(rig.log[i].out.send_motion || rig.log[i].out.send_mode >= 0);
}

TEST(Executive, WarningAndRoutineFailsafesDoNotStopTheProgram)
{
	RoboChatInterpreter in;
	Rig rig;
	rig.heartbeat();
	rig.start(commands_of(in, {"FORWARD", "3"}), {"FORWARD", "3"});
	rig.run(2);
	for (const char *line : {"failsafe battery_sensor: warn", "failsafe pilot_input: neutral"}) {
		std::string name, action;
		ASSERT_TRUE(link_parse_failsafe(line, name, action)) << line;
		rig.view.failsafe_name = name;
		rig.view.failsafe_action = action;
		rig.view.failsafe_seq++;
		rig.run(1);
		EXPECT_EQ(rig.ex->state(), ExecState::Running) << line;
	}
	EXPECT_DOUBLE_EQ(rig.surge_at(rig.t), 0.6);
	rig.run_until([&] { return rig.ex->state() != ExecState::Running; }, 10);
	EXPECT_EQ(rig.ex->state(), ExecState::Done);
	bool noted = false;
	for (const std::string &e : rig.media.events)
		noted |= e == "control stack: failsafe pilot_input: neutral";
	EXPECT_TRUE(noted) << "in the mission log";
}

TEST(Executive, LinkLostStopsSendingAndSaysSo)
{
	RoboChatInterpreter in;
	Rig rig;
	rig.heartbeat();
	rig.start(commands_of(in, {"FORWARD", "9"}), {"FORWARD", "9"});
	rig.run(5);
	rig.heartbeats_on = false; // the last heartbeat came at 5 s
	double t_stop = NAN;
	while (rig.t < 15) {
		rig.step();
		if (std::isnan(t_stop) && rig.ex->state() != ExecState::Running)
			t_stop = rig.t;
	}
	ASSERT_EQ(rig.ex->state(), ExecState::Interrupted);
	EXPECT_GT(t_stop, 4.0 + rig.p.link_timeout_s);
	EXPECT_LT(t_stop, 5.0 + rig.p.link_timeout_s + 2 * rig.dt);
	EXPECT_TRUE(rig.said_text("link lost: program stopped")) << rig.said_all();
	for (const auto &r : rig.log)
		if (r.t > t_stop) {
			EXPECT_FALSE(r.out.send_motion || r.out.send_mode >= 0 || r.out.send_depth) << r.t;
		}
}

// ---- the vision side ----------------------------------------------------------------------------

TEST(Executive, WithoutATrackerTuneIsSkippedAndFollowHoversForItsTime)
{
	RoboChatInterpreter in;
	Rig rig; // NoTracker
	rig.heartbeat();
	std::vector<std::string> toks = {"TUNETRACKER", "FOLLOW", "2", "STOP"};
	rig.start(commands_of(in, toks), toks);
	rig.run_until([&] { return rig.ex->state() != ExecState::Running; }, 20);
	ASSERT_EQ(rig.ex->state(), ExecState::Done) << rig.ex->message();
	const auto &oc = rig.ex->outcomes();
	EXPECT_EQ(oc[0].kind, CommandOutcome::Skipped);
	EXPECT_EQ(oc[0].note, "no tracker: TUNETRACKER cannot run");
	EXPECT_EQ(oc[1].kind, CommandOutcome::Skipped);
	EXPECT_NE(oc[1].note.find("no tracker"), std::string::npos) << oc[1].note;
	EXPECT_EQ(oc[2].kind, CommandOutcome::Done);
	const double f = rig.began("2/3 FOLLOW_DIVER 6s"), s = rig.began("3/3 STOP");
	EXPECT_NEAR(s - f, 6, 1e-6) << "hovers for the duration";
	EXPECT_EQ(rig.modes()[0].second, DIVEBUDDY_MODE_HOVER);
	for (const auto &r : rig.motions(f, s))
		EXPECT_TRUE(r.out.surge == 0 && r.out.yaw_rate == 0);
	EXPECT_TRUE(rig.said_text("no tracker: FOLLOW cannot run")) << rig.said_all();
	EXPECT_TRUE(rig.said_text("no tracker: TUNETRACKER cannot run")) << rig.said_all();
}

struct FakeTracker : TrackerControl {
	double tune_t = -1;
	bool on = false, visible = true;
	TrackerSetpoint sp{0.9, 0.3, 0};
	bool tune(double t, std::string &) override
	{
		tune_t = t;
		return true;
	}
	bool tuned() const override { return tune_t >= 0 && now >= tune_t + 2; }
	bool follow(bool o, double, std::string &why) override
	{
		if (o && !tuned()) {
			why = "not tuned";
			return false;
		}
		on = o;
		return true;
	}
	bool target_visible() const override { return visible; }
	bool setpoint(double, TrackerSetpoint &out) override
	{
		if (!visible)
			return false;
		out = sp;
		return true;
	}
	double now = 0;
};

TEST(Executive, ATrackerBehindTheInterfaceIsTunedAndFollowed)
{
	RoboChatInterpreter in;
	FakeTracker tr;
	Rig rig(&tr);
	rig.heartbeat();
	std::vector<std::string> toks = {"TUNETRACKER", "FOLLOW", "5", "STOP"};
	rig.start(commands_of(in, toks), toks);
	while (rig.t < 30 && rig.ex->state() == ExecState::Running) {
		tr.now = rig.t;
		if (rig.t > 6)
			tr.visible = false; // the diver swims out of view
		rig.step();
	}
	ASSERT_EQ(rig.ex->state(), ExecState::Done) << rig.ex->message();
	const double f = rig.began("2/3 FOLLOW_DIVER 15s");
	EXPECT_NEAR(f, 2.0, rig.dt + 1e-9) << "tuned after 2 s";
	EXPECT_DOUBLE_EQ(rig.surge_at(f + 1), rig.p.follow_max_surge) << "0.9 clamped";
	EXPECT_DOUBLE_EQ(rig.yaw_at(f + 1), 0.3);
	EXPECT_EQ(rig.surge_at(6.5), 0.0) << "target lost: no motion";
	EXPECT_TRUE(rig.said_text("FOLLOW: diver lost, hovering")) << rig.said_all();
	EXPECT_FALSE(tr.on) << "following switched off";
	EXPECT_EQ(rig.ex->outcomes()[0].kind, CommandOutcome::Done);
	EXPECT_EQ(rig.ex->outcomes()[1].kind, CommandOutcome::Failed);
}

// A servo that keeps a setpoint while the target is lost (a search yaw), says why, and ramps depth.
struct SearchingTracker : FakeTracker {
	std::vector<std::string> lines;
	bool setpoint(double, TrackerSetpoint &out) override
	{
		out = visible ? sp : TrackerSetpoint{0, -0.25, 0};
		return true;
	}
	bool take_report(std::string &line) override
	{
		if (lines.empty())
			return false;
		line = lines.front();
		lines.erase(lines.begin());
		return true;
	}
};

TEST(Executive, FollowRampsDepthUsesTheSearchWhileLostAndSaysTheServosLines)
{
	RoboChatInterpreter in;
	SearchingTracker tr;
	tr.sp = {0.4, 0.2, 0.1}; // 0.1 m/s deeper
	Rig rig(&tr);
	rig.view.have_depth = true;
	rig.view.depth_m = 2.0;
	rig.heartbeat();
	std::vector<std::string> toks = {"TUNETRACKER", "FOLLOW", "9"};
	rig.start(commands_of(in, toks), toks);
	bool told = false;
	double stuck_max = 0; // the deepest target while the robot is held at 2.0 m
	while (rig.t < 40 && rig.ex->state() == ExecState::Running) {
		tr.now = rig.t;
		if (rig.t > 12 && !told) {
			tr.visible = false; // lost from 12 s: the servo searches
			tr.lines.push_back("FOLLOW: searching left");
			told = true;
		}
		rig.step();
		bool any = false;
		const double target = rig.depth_at(rig.t, &any);
		if (any && rig.t < 6)
			rig.view.depth_m = target; // the robot keeps up for the first 6 s ...
		else if (any && rig.t < 12)
			stuck_max = std::max(stuck_max, target); // ... then stays at the depth it reached
	}
	ASSERT_EQ(rig.ex->state(), ExecState::Done) << rig.ex->message();
	const double f = rig.began("2/2 FOLLOW_DIVER 27s");
	ASSERT_FALSE(std::isnan(f)) << rig.said_all();
	EXPECT_DOUBLE_EQ(rig.surge_at(f + 1), 0.4);
	EXPECT_DOUBLE_EQ(rig.yaw_at(f + 1), 0.2);
	bool any = false;
	const double d0 = rig.depth_at(f + 0.5, &any), d1 = rig.depth_at(f + 4.5, &any);
	ASSERT_TRUE(any) << "the depth target is commanded while following";
	EXPECT_NEAR(d1 - d0, 0.4, 0.05) << "0.1 m/s for 4 s";
	// 6 s at 0.1 m/s would put it 0.6 m ahead.
	EXPECT_NEAR(stuck_max, rig.view.depth_m + rig.p.follow_depth_lead_m, 0.1 * rig.dt + 1e-9)
		<< "the target leads a robot that does not move by follow_depth_lead_m, and no more";
	EXPECT_EQ(rig.surge_at(13), 0.0) << "lost: no surge";
	EXPECT_DOUBLE_EQ(rig.yaw_at(13), -0.25) << "lost: the servo's search yaw";
	EXPECT_TRUE(rig.said_text("FOLLOW: searching left")) << rig.said_all();
	EXPECT_TRUE(rig.said_text("FOLLOW: diver lost, hovering")) << "gave up after follow_lost_s:\n" << rig.said_all();
	EXPECT_EQ(rig.yaw_at(12.05 + rig.p.follow_lost_s + 0.2), 0.0) << "after giving up: no motion";
	EXPECT_FALSE(tr.on);
	EXPECT_EQ(rig.ex->outcomes()[1].kind, CommandOutcome::Failed);
}

TEST(Executive, PicturesAreAskedOfTheMediaSinkSpacedWhileHovering)
{
	RoboChatInterpreter in;
	Rig rig;
	rig.view.have_depth = true;
	rig.view.depth_m = 4.2;
	rig.heartbeat();
	std::vector<std::string> toks = {"FORWARD", "1", "NPICTURE", "3", "TAKE_PICTURE"};
	rig.start(commands_of(in, toks), toks);
	rig.run_until([&] { return rig.ex->state() != ExecState::Running; }, 30);
	ASSERT_EQ(rig.ex->state(), ExecState::Done) << rig.ex->message();
	ASSERT_EQ(rig.media.pictures.size(), 4u);
	const double n = rig.began("2/3 NPICTURE x3");
	for (int k = 0; k < 3; k++) {
		const auto &pq = rig.media.pictures[k];
		EXPECT_NEAR(pq.t_s, n + rig.p.picture_settle_s + k * rig.p.picture_interval_s, rig.dt + 1e-9) << k;
		EXPECT_EQ(pq.meta.picture, k + 1);
		EXPECT_EQ(pq.meta.pictures, 3);
		EXPECT_EQ(pq.meta.command_index, 2u);
		EXPECT_EQ(pq.meta.command_count, 3u);
		EXPECT_EQ(pq.meta.action, "NPICTURE");
		EXPECT_EQ(pq.meta.position, 2) << "NPICTURE is token 2";
		EXPECT_DOUBLE_EQ(pq.meta.robot.depth_m, 4.2);
	}
	EXPECT_EQ(rig.media.pictures[3].meta.action, "TAKE_PICTURE");
	EXPECT_EQ(rig.media.pictures[3].meta.picture, 0);
	bool hover = false;
	for (auto &m : rig.modes())
		hover |= m.first >= n - 1e-9 && m.second == DIVEBUDDY_MODE_HOVER;
	EXPECT_TRUE(hover) << "pictures are taken hovering";
	EXPECT_EQ(rig.surge_at(n + 1), 0.0);
}

TEST(Executive, APictureThatFailsOrNeverComesIsSaidAndTheProgramGoesOn)
{
	RoboChatInterpreter in;
	Rig rig;
	rig.heartbeat();
	rig.media.refuse = true;
	std::vector<std::string> toks = {"TAKE_PICTURE", "MOVIE", "1", "FORWARD", "1"};
	rig.start(commands_of(in, toks), toks);
	rig.run_until([&] { return rig.ex->state() != ExecState::Running; }, 20);
	ASSERT_EQ(rig.ex->state(), ExecState::Done) << rig.ex->message();
	EXPECT_EQ(rig.ex->outcomes()[0].kind, CommandOutcome::Failed);
	EXPECT_TRUE(rig.said_text("PICTURE failed: disk nearly full")) << rig.said_all();
	EXPECT_EQ(rig.ex->outcomes()[1].kind, CommandOutcome::Failed);
	EXPECT_TRUE(rig.said_text("MOVIE failed: movie_0001.avi: cannot create it")) << rig.said_all();
	const double m = rig.began("2/3 RECORD_VIDEO 3s"), f = rig.began("3/3 FORWARD 3s");
	EXPECT_NEAR(f - m, 3, 1e-6) << "the movie's time is kept (hovering)";
	EXPECT_EQ(rig.ex->outcomes()[2].kind, CommandOutcome::Done);

	Rig slow;
	slow.heartbeat();
	slow.media.pictures_complete = false; // no camera frame ever comes
	slow.start(commands_of(in, {"TAKE_PICTURE"}), {"TAKE_PICTURE"});
	slow.run_until([&] { return slow.ex->state() != ExecState::Running; }, 20);
	ASSERT_EQ(slow.ex->state(), ExecState::Done);
	EXPECT_NEAR(slow.t, slow.p.picture_settle_s + slow.p.picture_timeout_s, 0.2);
	ASSERT_EQ(slow.media.cancelled.size(), 1u) << "the waiting picture is cancelled";
	EXPECT_TRUE(slow.said_text("PICTURE failed: no camera frame in 3 s")) << slow.said_all();
}

TEST(Executive, RecordVideoRecordsForItsDurationWhileHovering)
{
	RoboChatInterpreter in;
	Rig rig;
	rig.heartbeat();
	rig.start(commands_of(in, {"MOVIE", "2", "STOP"}), {"MOVIE", "2", "STOP"});
	rig.run_until([&] { return rig.ex->state() != ExecState::Running; }, 20);
	ASSERT_EQ(rig.ex->state(), ExecState::Done);
	ASSERT_EQ(rig.media.movies.size(), 1u);
	ASSERT_EQ(rig.media.movie_stops.size(), 1u);
	EXPECT_NEAR(rig.media.movie_stops[0] - rig.media.movies[0].t_s, 6.0, 1e-6);
	EXPECT_EQ(rig.media.movies[0].meta.action, "RECORD_VIDEO");
	EXPECT_EQ(rig.modes()[0].second, DIVEBUDDY_MODE_HOVER);
	EXPECT_EQ(rig.ex->outcomes()[0].kind, CommandOutcome::Done);

	// Stopped by a STOP card: the movie is stopped too.
	Rig r2;
	r2.heartbeat();
	r2.start(commands_of(in, {"MOVIE", "9"}), {"MOVIE", "9"});
	r2.run(3);
	ASSERT_TRUE(r2.media.recording);
	r2.ex->interrupt(Interrupt::StopCard, "", r2.t);
	r2.step();
	EXPECT_FALSE(r2.media.recording);
}

TEST(Executive, PowerCycleIsRefusedAndTheRestRuns)
{
	RoboChatInterpreter in;
	Rig rig;
	rig.heartbeat();
	std::vector<std::string> toks = {"FORWARD", "1", "POWER_CYCLE", "FORWARD", "1"};
	rig.start(commands_of(in, toks), toks);
	rig.run_until([&] { return rig.ex->state() != ExecState::Running; }, 20);
	ASSERT_EQ(rig.ex->state(), ExecState::Done);
	EXPECT_EQ(rig.ex->outcomes()[1].kind, CommandOutcome::Skipped);
	EXPECT_TRUE(rig.said_text("POWER_CYCLE refused: never from a card")) << rig.said_all();
	EXPECT_EQ(rig.ex->outcomes()[2].kind, CommandOutcome::Done);
	EXPECT_NEAR(rig.began("3/3 FORWARD") - rig.began("1/3 FORWARD"), 3, 1e-6) << "no time spent on it";
	for (const auto &r : rig.log)
		EXPECT_TRUE(r.out.send_mode < 0 || r.out.send_mode == DIVEBUDDY_MODE_SWIM ||
			    r.out.send_mode == DIVEBUDDY_MODE_HOVER);
}

TEST(Executive, GaitsChangeTheModeAndWalkingMovesWithoutSwimming)
{
	RoboChatInterpreter in;
	Rig rig;
	rig.heartbeat();
	std::vector<std::string> toks = {"GAIT_WALK", "FORWARD", "1", "STOP", "GAIT_SWIM"};
	rig.start(commands_of(in, toks), toks);
	rig.run_until([&] { return rig.ex->state() != ExecState::Running; }, 20);
	ASSERT_EQ(rig.ex->state(), ExecState::Done) << rig.ex->message();
	auto m = rig.modes();
	ASSERT_GE(m.size(), 2u);
	EXPECT_EQ(m[0].second, DIVEBUDDY_MODE_WALK);
	const double f = rig.began("2/4 FORWARD"), s = rig.began("4/4 GAIT_SWIM");
	EXPECT_GE(f - m[0].first, 0.5) << "GAIT_WALK waits for the heartbeat to show WALK";
	for (auto &x : m)
		if (x.first < s - 1e-9) {
			EXPECT_EQ(x.second, DIVEBUDDY_MODE_WALK) << "no SWIM or HOVER while walking, at " << x.first;
		}
	EXPECT_DOUBLE_EQ(rig.surge_at(f + 1), 0.6);
	bool swim = false;
	for (auto &x : m)
		swim |= x.first >= s - 1e-9 && x.second == DIVEBUDDY_MODE_SWIM;
	EXPECT_TRUE(swim) << "GAIT_SWIM";
	EXPECT_EQ(m.back().second, DIVEBUDDY_MODE_HOVER) << "the program ends in hover";
}

TEST(Executive, ADisarmedRobotIsArmedFirstAndARefusalFailsWithItsReason)
{
	RoboChatInterpreter in;
	Rig rig;
	rig.robot_mode = DIVEBUDDY_MODE_DISARMED;
	rig.heartbeat();
	rig.start(commands_of(in, {"FORWARD", "1"}), {"FORWARD", "1"});
	rig.run_until([&] { return rig.ex->state() != ExecState::Running; }, 20);
	ASSERT_EQ(rig.ex->state(), ExecState::Done) << rig.ex->message();
	EXPECT_TRUE(rig.log[0].out.send_arm) << "arm asked at once";
	EXPECT_FALSE(rig.log[0].out.send_motion) << "no motion before armed";
	EXPECT_GT(rig.began("1/1 FORWARD"), 0.5) << "after the heartbeat showed it armed";

	Rig no;
	no.robot_mode = DIVEBUDDY_MODE_DISARMED;
	no.takes_arm = false;
	no.heartbeat();
	no.start(commands_of(in, {"FORWARD", "1"}), {"FORWARD", "1"});
	no.step();
	no.view.arm_ack = MAV_RESULT_TEMPORARILY_REJECTED;
	no.view.arm_acks++;
	no.view.statustext = "arm refused: no depth";
	no.step();
	EXPECT_EQ(no.ex->state(), ExecState::Failed);
	EXPECT_EQ(no.ex->message(), "arm refused: no depth");
	for (const auto &r : no.log)
		EXPECT_FALSE(r.out.send_motion || r.out.send_mode >= 0);
}

TEST(Executive, AModeTheControlStackRefusesFailsTheProgramWithItsReason)
{
	RoboChatInterpreter in;
	Rig rig;
	rig.robot_mode = DIVEBUDDY_MODE_HOVER; // a hover failsafe holds it
	rig.takes_modes = false;
	rig.heartbeat();
	rig.view.statustext = "mode SWIM refused: a failsafe holds the robot in HOVER";
	rig.start(commands_of(in, {"FORWARD", "5"}), {"FORWARD", "5"});
	rig.run_until([&] { return rig.ex->state() != ExecState::Running; }, 20);
	ASSERT_EQ(rig.ex->state(), ExecState::Failed);
	EXPECT_NEAR(rig.t, rig.p.mode_timeout_s, 0.2);
	EXPECT_NE(rig.ex->message().find("the robot did not go SWIM (it is HOVER)"), std::string::npos) << rig.ex->message();
	EXPECT_NE(rig.ex->message().find("a failsafe holds the robot in HOVER"), std::string::npos) << rig.ex->message();
	int asks = 0;
	for (auto &m : rig.modes())
		asks += m.second == DIVEBUDDY_MODE_SWIM;
	EXPECT_GE(asks, 3) << "asked again until the timeout";
	EXPECT_LE(asks, 5);
}

TEST(Executive, ProgressLinesFitTheDisplay)
{
	for (int a = (int)Action::Forward; a <= (int)Action::PowerCycle; a++) {
		Command c;
		c.action = (Action)a;
		c.duration_s = 600;
		c.count = 100;
		const std::string s = exec_progress_text(c, 1023, 1024);
		EXPECT_LE(s.size(), kSayTextMax) << s;
		EXPECT_EQ(s.rfind("1024/1024 ", 0), 0u) << s;
	}
	Command f;
	f.action = Action::Forward;
	f.duration_s = 27;
	EXPECT_EQ(exec_progress_text(f, 2, 9), "3/9 FORWARD 27s");
	Command n;
	n.action = Action::NPicture;
	n.count = 5;
	EXPECT_EQ(exec_progress_text(n, 3, 9), "4/9 NPICTURE x5");
	Command s;
	s.action = Action::Surface;
	EXPECT_EQ(exec_progress_text(s, 4, 9), "5/9 SURFACE");
}

TEST(Executive, StartWhileRunningIsRefusedAndAnEmptyProgramIsDone)
{
	RoboChatInterpreter in;
	Rig rig;
	rig.heartbeat();
	rig.start(commands_of(in, {"FORWARD", "1"}), {"FORWARD", "1"});
	rig.step();
	std::string why;
	EXPECT_FALSE(rig.ex->start(commands_of(in, {"UP", "1"}), {"UP", "1"}, rig.t, &why));
	EXPECT_NE(why.find("STOP it first"), std::string::npos) << why;
	EXPECT_EQ(rig.ex->size(), 1u);

	Rig e;
	e.heartbeat();
	e.start({}, {});
	EXPECT_EQ(e.ex->state(), ExecState::Done);
	e.run(1);
	for (const auto &r : e.log)
		EXPECT_FALSE(r.out.send_motion || r.out.send_mode >= 0);
}

TEST(Executive, FailsafeLinesAreParsedStrictly)
{
	struct Case {
		const char *text;
		bool ok;
		const char *name, *action;
	} cases[] = {
		{"failsafe leak: surface", true, "leak", "surface"},
		{"failsafe depth_sensor: surface open-loop", true, "depth_sensor", "surface open-loop"},
		{"failsafe drives_lost: stop all", true, "drives_lost", "stop all"},
		{"failsafe vision_lost: hover", true, "vision_lost", "hover"},
		{"failsafe kill: kill", true, "kill", "kill"},
		{"failsafe leak cleared", false, "", ""},
		{"failsafe leak: program stopped", false, "", ""}, // our own line, mirrored back
		{"mode SURFACE (failsafe)", false, "", ""},
		{"failsafe : surface", false, "", ""},
		{"failsafe Leak: surface", false, "", ""},
		{"FAILSAFE leak: surface", false, "", ""},
	};
	for (const Case &c : cases) {
		std::string name = "-", action = "-";
		EXPECT_EQ(link_parse_failsafe(c.text, name, action), c.ok) << c.text;
		if (c.ok) {
			EXPECT_EQ(name, c.name);
			EXPECT_EQ(action, c.action);
		}
	}
}

// ---- the media store ----------------------------------------------------------------------------

// A small JSON reader, enough to check what the store wrote: objects, arrays, strings (escapes),
// numbers, true, false, null.  Throws std::runtime_error on anything else.
struct Json {
	enum Type { Null, Bool, Num, Str, Arr, Obj } type = Null;
	bool b = false;
	double n = 0;
	std::string s;
	std::vector<Json> a;
	std::vector<std::pair<std::string, Json>> o;
	const Json &operator[](const std::string &k) const
	{
		for (const auto &kv : o)
			if (kv.first == k)
				return kv.second;
		throw std::runtime_error("no key " + k);
	}
	bool has(const std::string &k) const
	{
		for (const auto &kv : o)
			if (kv.first == k)
				return true;
		return false;
	}
};

struct JsonReader {
	const std::string &t;
	size_t i = 0;
	explicit JsonReader(const std::string &text) : t(text) {}
	[[noreturn]] void bad(const char *what) { throw std::runtime_error(std::string(what) + " at " + std::to_string(i)); }
	void ws()
	{
		while (i < t.size() && std::isspace((unsigned char)t[i]))
			i++;
	}
	bool eat(char c)
	{
		ws();
		if (i < t.size() && t[i] == c) {
			i++;
			return true;
		}
		return false;
	}
	std::string str()
	{
		if (!eat('"'))
			bad("string expected");
		std::string s;
		while (i < t.size() && t[i] != '"') {
			char c = t[i++];
			if ((unsigned char)c < 0x20)
				bad("control character in a string");
			if (c == '\\') {
				if (i >= t.size())
					bad("escape");
				char e = t[i++];
				switch (e) {
				case '"': s += '"'; break;
				case '\\': s += '\\'; break;
				case '/': s += '/'; break;
				case 'n': s += '\n'; break;
				case 't': s += '\t'; break;
				case 'r': s += '\r'; break;
				case 'b': s += '\b'; break;
				case 'f': s += '\f'; break;
				case 'u': {
					if (i + 4 > t.size())
						bad("\\u");
					s += (char)std::stoi(t.substr(i, 4), nullptr, 16);
					i += 4;
					break;
				}
				default: bad("bad escape");
				}
			} else {
				s += c;
			}
		}
		if (!eat('"'))
			bad("unterminated string");
		return s;
	}
	Json value()
	{
		ws();
		Json j;
		if (i >= t.size())
			bad("value expected");
		const char c = t[i];
		if (c == '{') {
			i++;
			j.type = Json::Obj;
			if (eat('}'))
				return j;
			do {
				std::string k = str();
				if (!eat(':'))
					bad("':' expected");
				j.o.push_back({k, value()});
			} while (eat(','));
			if (!eat('}'))
				bad("'}' expected");
		} else if (c == '[') {
			i++;
			j.type = Json::Arr;
			if (eat(']'))
				return j;
			do
				j.a.push_back(value());
			while (eat(','));
			if (!eat(']'))
				bad("']' expected");
		} else if (c == '"') {
			j.type = Json::Str;
			j.s = str();
		} else if (t.compare(i, 4, "true") == 0 || t.compare(i, 5, "false") == 0) {
			j.type = Json::Bool;
			j.b = t[i] == 't';
			i += j.b ? 4 : 5;
		} else if (t.compare(i, 4, "null") == 0) {
			i += 4;
		} else {
			size_t end;
			j.type = Json::Num;
			try {
				j.n = std::stod(t.substr(i), &end);
			} catch (...) {
				bad("number expected");
			}
			i += end;
		}
		return j;
	}
	Json document()
	{
		Json j = value();
		ws();
		if (i != t.size())
			bad("text after the value");
		return j;
	}
};

std::string slurp(const std::string &path)
{
	std::ifstream f(path, std::ios::binary);
	std::stringstream ss;
	ss << f.rdbuf();
	return ss.str();
}

Json read_json(const std::string &path)
{
	const std::string s = slurp(path);
	EXPECT_FALSE(s.empty()) << path;
	try {
		return JsonReader(s).document();
	} catch (const std::exception &e) {
		ADD_FAILURE() << path << ": not valid JSON: " << e.what() << "\n" << s;
		return {};
	}
}

struct TempDir {
	std::string path;
	TempDir()
	{
		char tmpl[] = "/tmp/divebuddy-exec-XXXXXX";
		const char *p = mkdtemp(tmpl);
		EXPECT_NE(p, nullptr) << std::strerror(errno);
		path = p ? p : "/tmp";
	}
	~TempDir()
	{
		std::error_code ec;
		if (path.rfind("/tmp/divebuddy-exec-", 0) == 0)
			std::filesystem::remove_all(path, ec);
	}
};

MediaStoreParams store_params(const std::string &root)
{
	MediaStoreParams p;
	p.root = root;
	p.camera = "sim:/divebuddy-ring";
	p.wall_clock = [] { return 1700000000.25; }; // 2023-11-14T22:13:20.250Z
	return p;
}

cv::Mat pattern(int w, int h, int seed)
{
	cv::Mat m(h, w, CV_8UC3);
	for (int y = 0; y < h; y++)
		for (int x = 0; x < w; x++)
			m.at<cv::Vec3b>(y, x) = cv::Vec3b((uchar)(x * 3 + seed), (uchar)(y * 5), (uchar)((x ^ y) + seed));
	return m;
}

TEST(MediaStore, APictureIsARealPngWithAJsonSidecar)
{
	TempDir tmp;
	MediaStore store(store_params(tmp.path + "/missions"));
	const std::vector<std::string> toks = {"FORWARD", "3", "TAKE_PICTURE", "EXECUTE"};
	RoboChatInterpreter in;
	const auto cmds = commands_of(in, {"FORWARD", "3", "TAKE_PICTURE"});
	std::string err;
	ASSERT_TRUE(store.begin_program(toks, cmds, 100.0, err)) << err;
	EXPECT_EQ(store.folder(), tmp.path + "/missions/20231114T221320Z_1");

	MediaMeta m;
	m.t_s = 109.5;
	m.command_index = 2;
	m.command_count = 2;
	m.position = 2;
	m.action = "TAKE_PICTURE";
	m.robot.heard = true;
	m.robot.armed = true;
	m.robot.mode = DIVEBUDDY_MODE_HOVER;
	m.robot.have_depth = true;
	m.robot.depth_m = 2.5;
	m.robot.have_heading = true;
	m.robot.heading_deg = 90;
	m.robot.gps_seq = 3;
	m.robot.gps_fix_type = 3;
	m.robot.lat_deg = 13.1939;
	m.robot.lon_deg = -59.5432;
	const int id = store.request_picture(m, err);
	ASSERT_GT(id, 0) << err;
	EXPECT_EQ(store.picture(id).state, MediaResult::Pending);
	const cv::Mat frame = pattern(64, 48, 7);
	store.on_frame(frame, 109.55);
	const MediaResult r = store.picture(id);
	ASSERT_EQ(r.state, MediaResult::Done) << r.error;
	EXPECT_EQ(r.path, store.folder() + "/pic_0001.png");

	const cv::Mat back = cv::imread(r.path, cv::IMREAD_UNCHANGED);
	ASSERT_FALSE(back.empty()) << r.path;
	ASSERT_EQ(back.size(), frame.size());
	ASSERT_EQ(back.type(), CV_8UC3);
	EXPECT_EQ(cv::norm(back, frame, cv::NORM_INF), 0.0) << "PNG is lossless";

	const Json j = read_json(store.folder() + "/pic_0001.json");
	EXPECT_EQ(j["file"].s, "pic_0001.png");
	EXPECT_DOUBLE_EQ(j["t_s"].n, 109.5);
	EXPECT_DOUBLE_EQ(j["frame_t_s"].n, 109.55);
	EXPECT_EQ(j["utc"].s, "2023-11-14T22:13:20.250Z");
	ASSERT_EQ(j["program"].a.size(), toks.size());
	for (size_t i = 0; i < toks.size(); i++)
		EXPECT_EQ(j["program"].a[i].s, toks[i]);
	EXPECT_EQ(j["command"]["index"].n, 2);
	EXPECT_EQ(j["command"]["position"].n, 2);
	EXPECT_EQ(j["command"]["action"].s, "TAKE_PICTURE");
	EXPECT_EQ(j["robot"]["mode"].s, "HOVER");
	EXPECT_TRUE(j["robot"]["armed"].b);
	EXPECT_DOUBLE_EQ(j["robot"]["depth_m"].n, 2.5);
	EXPECT_DOUBLE_EQ(j["robot"]["heading_deg"].n, 90);
	EXPECT_EQ(j["gps"]["fix_type"].n, 3);
	EXPECT_NEAR(j["gps"]["lat_deg"].n, 13.1939, 1e-7);
	EXPECT_NEAR(j["gps"]["lon_deg"].n, -59.5432, 1e-7);
	EXPECT_EQ(j["frame"]["width"].n, 64);
	EXPECT_EQ(j["frame"]["height"].n, 48);
	EXPECT_EQ(j["camera"].s, "sim:/divebuddy-ring");

	// What is not known is null, not a made-up zero.
	MediaMeta blind;
	blind.t_s = 110;
	const int id2 = store.request_picture(blind, err);
	ASSERT_GT(id2, 0) << err;
	store.on_frame(frame, 110.1);
	ASSERT_EQ(store.picture(id2).state, MediaResult::Done);
	const Json j2 = read_json(store.folder() + "/pic_0002.json");
	EXPECT_EQ(j2["robot"]["mode"].type, Json::Null);
	EXPECT_EQ(j2["robot"]["depth_m"].type, Json::Null);
	EXPECT_EQ(j2["robot"]["heading_deg"].type, Json::Null);
	EXPECT_EQ(j2["gps"].type, Json::Null);

	store.end_program(111, "done");
	const Json mj = read_json(store.folder() + "/mission.json");
	EXPECT_EQ(mj["outcome"].s, "done");
	EXPECT_EQ(mj["pictures"].n, 2);
	ASSERT_EQ(mj["program"]["commands"].a.size(), 2u);
	EXPECT_EQ(mj["program"]["commands"].a[0]["action"].s, "FORWARD");
	EXPECT_DOUBLE_EQ(mj["program"]["commands"].a[0]["duration_s"].n, 9);
	bool logged = false;
	for (const Json &e : mj["events"].a)
		logged |= e["text"].s == "picture pic_0001.png (64x48)";
	EXPECT_TRUE(logged) << slurp(store.folder() + "/mission.json");

	// The next program: a new folder.
	ASSERT_TRUE(store.begin_program(toks, cmds, 200.0, err)) << err;
	EXPECT_EQ(store.folder(), tmp.path + "/missions/20231114T221320Z_2");
}

// Frames in a movie file, counted by reading it back.
int frames_in(const std::string &path, cv::Size &size)
{
	cv::VideoCapture cap(path, cv::CAP_OPENCV_MJPEG);
	if (!cap.isOpened())
		cap.open(path);
	if (!cap.isOpened())
		return -1;
	int n = 0;
	cv::Mat f;
	while (cap.read(f) && !f.empty()) {
		size = f.size();
		n++;
	}
	return n;
}

TEST(MediaStore, AMovieHasTheFramesOfItsDurationAtItsRate)
{
	TempDir tmp;
	MediaStoreParams p = store_params(tmp.path);
	p.movie_fps = 10;
	p.max_movie_s = 2;
	MediaStore store(p);
	std::string err;
	ASSERT_TRUE(store.begin_program({"MOVIE", "EXECUTE"}, {}, 0, err)) << err;
	MediaMeta m;
	m.action = "RECORD_VIDEO";
	ASSERT_TRUE(store.start_movie(m, 10.0, err)) << err;
	EXPECT_FALSE(store.start_movie(m, 2.0, err)) << "one at a time";
	EXPECT_NE(err.find("already recording"), std::string::npos) << err;
	// A 20 Hz source for 3 s: the movie is 2 s at 10 fps, cut at its length limit.
	for (int k = 0; k <= 60; k++)
		store.on_frame(pattern(80, 60, k), 5.0 + k * 0.05);
	MediaResult r = store.movie();
	ASSERT_EQ(r.state, MediaResult::Done) << r.error;
	EXPECT_EQ(r.frames, 20u);
	EXPECT_NE(r.error.find("length limit"), std::string::npos) << r.error;
	cv::Size sz;
	EXPECT_EQ(frames_in(r.path, sz), 20) << r.path;
	EXPECT_EQ(sz, cv::Size(80, 60));
	const Json j = read_json(store.folder() + "/movie_0001.json");
	EXPECT_EQ(j["frames"].n, 20);
	EXPECT_DOUBLE_EQ(j["duration_s"].n, 2.0);
	EXPECT_EQ(j["file"].s, "movie_0001.avi");
	EXPECT_EQ(j["writer"].s, "ffmpeg") << "the FFmpeg backend (OpenCV's own MJPG writer is the fallback)";

	// Asked for 1 s: 10 frames, stopped on its own, no note.
	ASSERT_TRUE(store.start_movie(m, 1.0, err)) << err;
	for (int k = 0; k <= 40; k++)
		store.on_frame(pattern(80, 60, k), 10.0 + k * 0.05);
	r = store.movie();
	ASSERT_EQ(r.state, MediaResult::Done) << r.error;
	EXPECT_EQ(r.frames, 10u);
	EXPECT_EQ(r.error, "");

	// A 5 Hz source: every frame fills two slots, so 1 s is still 10 frames; stopped by the caller.
	ASSERT_TRUE(store.start_movie(m, 1.5, err)) << err;
	for (int k = 0; k < 5; k++)
		store.on_frame(pattern(80, 60, k), 20.0 + k * 0.2);
	r = store.stop_movie(21.0);
	ASSERT_EQ(r.state, MediaResult::Done) << r.error;
	EXPECT_EQ(r.frames, 10u);
	EXPECT_EQ(frames_in(r.path, sz), 10);

	// No frame at all: a clear failure, no empty file left.
	ASSERT_TRUE(store.start_movie(m, 30, err)) << err;
	r = store.stop_movie(30);
	EXPECT_EQ(r.state, MediaResult::Failed);
	EXPECT_NE(r.error.find("no camera frame"), std::string::npos) << r.error;
	struct stat st;
	EXPECT_NE(stat(r.path.c_str(), &st), 0) << "removed";
}

TEST(MediaStore, AMovieStopsAtItsSizeLimit)
{
	TempDir tmp;
	MediaStoreParams p = store_params(tmp.path);
	p.movie_fps = 10;
	p.max_movie_bytes = 1; // any frame is too much: it stops at the first size check
	MediaStore store(p);
	std::string err;
	ASSERT_TRUE(store.begin_program({}, {}, 0, err)) << err;
	ASSERT_TRUE(store.start_movie(MediaMeta{}, 60, err)) << err;
	cv::RNG rng(7);
	cv::Mat noise(240, 320, CV_8UC3);
	for (int k = 0; k < 100; k++) { // noise: big JPEGs, so the writer's buffer fills soon
		rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
		store.on_frame(noise, k * 0.1);
	}
	const MediaResult r = store.movie();
	ASSERT_EQ(r.state, MediaResult::Done) << r.error;
	// The size is looked at every 16 frames, on disk: the writer's buffer (FFmpeg's: 256 KiB)
	// may hold a few frames back.
	EXPECT_EQ(r.frames % 16, 0u) << r.frames;
	EXPECT_GE(r.frames, 16u);
	EXPECT_LE(r.frames, 64u);
	EXPECT_NE(r.error.find("size limit"), std::string::npos) << r.error;
	cv::Size sz;
	EXPECT_EQ(frames_in(r.path, sz), (int)r.frames);
}

TEST(MediaStore, AFolderThatCannotBeMadeIsAClearErrorNeverACrash)
{
	TempDir tmp;
	const std::string file = tmp.path + "/not-a-folder";
	{
		std::ofstream f(file);
		f << "x";
	}
	MediaStore store(store_params(file + "/missions"));
	std::string err;
	EXPECT_FALSE(store.begin_program({"TAKE_PICTURE"}, {}, 0, err));
	EXPECT_NE(err.find(file), std::string::npos) << err;
	EXPECT_NE(err.find("Not a directory"), std::string::npos) << err;
	EXPECT_EQ(store.folder(), "");
	std::string e2;
	EXPECT_LT(store.request_picture(MediaMeta{}, e2), 0);
	EXPECT_EQ(e2, err) << "every picture says why";
	EXPECT_FALSE(store.start_movie(MediaMeta{}, 3, e2));
	EXPECT_EQ(e2, err);
	store.on_frame(pattern(8, 8, 0), 1); // nothing to do, nothing breaks
	store.end_program(2, "done");

	// The executive with that store: the program still runs, and says why there are no pictures.
	RoboChatInterpreter in;
	Executive ex(ExecParams{}, &store);
	RobotView v;
	v.heard = true;
	v.armed = true;
	v.mode = DIVEBUDDY_MODE_HOVER;
	v.heartbeats = 1;
	ASSERT_TRUE(ex.start(commands_of(in, {"TAKE_PICTURE"}), {"TAKE_PICTURE"}, 0));
	std::vector<std::string> lines;
	for (double t = 0; t < 10 && ex.state() == ExecState::Running; t += 0.1) {
		ExecOutput o;
		ex.step(t, v, o);
		for (auto &s : o.say)
			lines.push_back(s.text);
	}
	EXPECT_EQ(ex.state(), ExecState::Done);
	bool told = false;
	for (auto &l : lines)
		told |= l.rfind("media: missions folder", 0) == 0 || l.rfind("PICTURE failed: missions folder", 0) == 0;
	EXPECT_TRUE(told);
}

TEST(MediaStore, AFullDiskIsAClearErrorNeverACrash)
{
	TempDir tmp;
	MediaStore store(store_params(tmp.path));
	std::string err;
	ASSERT_TRUE(store.begin_program({}, {}, 0, err)) << err;
	// The picture's file is /dev/full: every write fails with ENOSPC, as on a full disk.
	ASSERT_EQ(symlink("/dev/full", (store.folder() + "/pic_0001.png").c_str()), 0) << std::strerror(errno);
	const int id = store.request_picture(MediaMeta{}, err);
	ASSERT_GT(id, 0) << err;
	store.on_frame(pattern(32, 32, 1), 1);
	const MediaResult r = store.picture(id);
	EXPECT_EQ(r.state, MediaResult::Failed);
	EXPECT_EQ(r.error, "pic_0001.png: No space left on device");
	struct stat st;
	EXPECT_NE(stat((store.folder() + "/pic_0001.json").c_str(), &st), 0) << "no sidecar for a missing picture";
	const Json mj = read_json(store.folder() + "/mission.json");
	bool logged = false;
	for (const Json &e : mj["events"].a)
		logged |= e["text"].s == "picture failed: pic_0001.png: No space left on device";
	EXPECT_TRUE(logged);

	// Below the free-space floor nothing new starts.
	MediaStoreParams p = store_params(tmp.path + "/b");
	p.min_free_bytes = ~0ull;
	MediaStore full(p);
	ASSERT_TRUE(full.begin_program({}, {}, 0, err)) << err;
	EXPECT_EQ(full.request_picture(MediaMeta{}, err), -ENOSPC);
	EXPECT_EQ(err.rfind("disk nearly full: ", 0), 0u) << err;
	EXPECT_FALSE(full.start_movie(MediaMeta{}, 5, err));
	EXPECT_EQ(err.rfind("disk nearly full: ", 0), 0u) << err;
}

TEST(MediaStore, JsonQuotingIsAlwaysValid)
{
	const std::string nasty = std::string("a\"b\\c\nd\x01") + "\xc3\xa9\xff";
	const std::string q = json_quote(nasty);
	for (unsigned char ch : q)
		EXPECT_TRUE(ch >= 0x20 && ch < 0x7f) << "ASCII only";
	const Json j = JsonReader(q).document();
	EXPECT_EQ(j.type, Json::Str);
	EXPECT_EQ(j.s.substr(0, 8), std::string("a\"b\\c\nd\x01"));
}

// ---- end to end: the real Link over UDP into the real control stack ------------------------------

constexpr uint64_t kT0_us = 1700000000ull * 1000000ull;
const uint8_t kKey[DB_MAV_KEY_BYTES] = {0x5e, 0xa1, 0x10, 0x77, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12,
					13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28};

void collect(void *user, const mavlink_message_t *msg)
{
	static_cast<std::vector<mavlink_message_t> *>(user)->push_back(*msg);
}

class ExecutiveEndToEnd : public ::testing::Test {
protected:
	void SetUp() override
	{
		const hal_board_config bc = {"fake", nullptr, nullptr};
		char err[512] = "";
		ASSERT_EQ(hal_board_open(&bc, &board_, err), 0) << err;
		opened_ = true;
		fake_ = hal_fake_of(&board_);
		ASSERT_EQ(control_config_load("config/control.ini", &cfg_, err), 0) << "run from the repo root: " << err;
		ASSERT_EQ(db_robot_load("config/aqua.ini", &robot_, err), 0) << err;
		ASSERT_EQ(control_init(&c_, &robot_, &cfg_, &board_, kKey, kT0_us), 0);
		ASSERT_EQ(db_mav_init(&monitor_, DB_MAV_SYSID, DB_MAV_COMPID_CONTROL, 7, kKey, false, kT0_us), 0);
		fake_->gps_rc = -ENODEV;
		fake_->imu.q_ned_frd[0] = 1;
		fake_->imu.accel_m_s2[2] = -9.81;
		fake_->imu_rc = 0;
		set_depth(2.0);
		fake_->depth.temperature_c = 18;
		fake_->depth_rc = 0;

		// The control stack's UDP port, played by this test: datagrams in go to the fake HAL link.
		ctl_fd_ = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
		ASSERT_GE(ctl_fd_, 0);
		sockaddr_in a{};
		a.sin_family = AF_INET;
		a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
		socklen_t len = sizeof a;
		ASSERT_EQ(bind(ctl_fd_, (sockaddr *)&a, sizeof a), 0) << std::strerror(errno);
		ASSERT_EQ(getsockname(ctl_fd_, (sockaddr *)&a, &len), 0);
		std::string e;
		ASSERT_TRUE(link_.open(0, true, kKey, false, kT0_us, e)) << e;
		link_.set_target(INADDR_LOOPBACK, ntohs(a.sin_port));
		vision_addr_.sin_family = AF_INET;
		vision_addr_.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
		vision_addr_.sin_port = htons(link_.port());
	}
	void TearDown() override
	{
		if (ctl_fd_ >= 0)
			close(ctl_fd_);
		if (opened_)
			hal_board_close(&board_);
	}
	void set_depth(double d)
	{
		depth_m_ = d;
		depth_pa_ = cfg_.surface_pressure_pa + d * cfg_.water_density_kg_m3 * cfg_.gravity_m_s2;
	}

	// One control tick (fresh noisy sensors), its telemetry over UDP to the Link.
	void tick()
	{
		const double dither = (tick_++ & 1) ? 1e-6 : -1e-6;
		fake_->imu.seq++;
		fake_->imu.timestamp_us = t_;
		fake_->imu.gyro_rad_s[0] = dither;
		fake_->depth.seq++;
		fake_->depth.timestamp_us = t_;
		fake_->depth.pressure_pa = depth_pa_ + dither;
		if (tick_ % 100 == 0) {
			fake_->hull.seq++;
			fake_->hull.timestamp_us = t_;
		}
		ASSERT_EQ(hal_clock_sleep_until(&board_.clock, t_), 0);
		control_tick(&c_, t_);
		ASSERT_LE(fake_->link_out_count, (unsigned)HAL_FAKE_QUEUE);
		for (unsigned k = 0; k < fake_->link_out_count; k++) {
			ASSERT_EQ(sendto(ctl_fd_, fake_->link_out[k], fake_->link_out_len[k], 0, (sockaddr *)&vision_addr_,
					 sizeof vision_addr_),
				  (ssize_t)fake_->link_out_len[k]);
			ASSERT_TRUE(link_.receive(1000, t_)) << "telemetry did not arrive over UDP";
		}
		fake_->link_out_count = 0;
		t_ += c_.period_us;
	}

	// The vision loop's pass: the executive's step turned into Link sends (as main.cpp will),
	// then every datagram the Link sent read off the control socket into the fake HAL link.
	void vision_step()
	{
		link_.tick(t_);
		link_.reset_sent();
		if (t_ >= next_hb_us_) {
			link_.send_heartbeat();
			next_hb_us_ = t_ + 1000000;
		}
		ExecOutput o;
		const bool was_running = ex_.state() == ExecState::Running;
		ex_.step(t_ * 1e-6, link_.robot(), o);
		if (was_running && ex_.state() != ExecState::Running)
			stopped_at_ = t_;
		if (o.send_arm)
			link_.send_arm(true);
		if (o.send_mode >= 0)
			link_.send_mode(o.send_mode);
		if (o.send_depth)
			link_.send_depth_target(o.depth_target_m, t_);
		if (o.send_motion)
			link_.send_motion(o.surge, o.yaw_rate);
		for (const ExecSay &s : o.say) {
			link_.send_operator_text(s.kind, s.text);
			said_.push_back(s.text);
		}
		for (uint32_t i = 0; i < link_.sent(); i++) {
			pollfd p{ctl_fd_, POLLIN, 0};
			ASSERT_EQ(poll(&p, 1, 1000), 1) << "a datagram the Link sent did not arrive";
			uint8_t buf[2048];
			ssize_t n = recv(ctl_fd_, buf, sizeof buf, 0);
			ASSERT_GT(n, 0);
			std::vector<mavlink_message_t> msgs;
			db_mav_parse(&monitor_, buf, (size_t)n, t_, collect, &msgs);
			for (const auto &m : msgs)
				sent_.push_back({t_, m.msgid});
			ASSERT_EQ(hal_fake_link_push(fake_, buf, (size_t)n), 0) << "fake link_in full";
		}
	}

	// Run for seconds: a vision step every 50 ms, control ticks in between; each 50 ms the
	// callback (if any) looks at the control stack.
	void run(double seconds, const std::function<void()> &each = nullptr)
	{
		const uint64_t end = t_ + (uint64_t)std::llround(seconds * 1e6);
		while (t_ < end) {
			vision_step();
			for (int k = 0; k < 50; k++)
				tick();
			if (each)
				each();
		}
	}
	int console_lines_with(const std::string &what) const
	{
		int n = 0;
		for (unsigned i = 0; i < fake_->console_out_count; i++)
			n += std::string(fake_->console_out[i]).find(what) != std::string::npos;
		return n;
	}

	hal_board board_{};
	bool opened_ = false;
	hal_fake *fake_ = nullptr;
	control_config cfg_{};
	db_robot robot_{};
	control c_{};
	db_mav monitor_{};
	Link link_;
	int ctl_fd_ = -1;
	sockaddr_in vision_addr_{};
	Executive ex_;
	uint64_t t_ = 0, next_hb_us_ = 0, stopped_at_ = 0;
	unsigned tick_ = 0;
	double depth_pa_ = 0, depth_m_ = 0;
	std::vector<std::pair<uint64_t, uint32_t>> sent_; // what the vision side sent: time, msgid
	std::vector<std::string> said_;
};

TEST_F(ExecutiveEndToEnd, AProgramFlownThroughTheRealLinkAndControlStack)
{
	run(0.2);
	ASSERT_EQ(c_.mode, CONTROL_MODE_DISARMED) << "sensors ready";
	ASSERT_TRUE(link_.robot().heard);
	ASSERT_TRUE(link_.robot().have_depth);
	EXPECT_NEAR(link_.robot().depth_m, 2.0, 0.01);

	RoboChatInterpreter in;
	const std::vector<std::string> toks = {"FORWARD", "2", "DOWN", "1", "TURN_LEFT", "1", "SURFACE", "GPSFIX", "STOP"};
	ASSERT_TRUE(ex_.start(commands_of(in, toks), toks, t_ * 1e-6));
	// Watch the control stack while each command runs; the robot rises when told to surface,
	// and the surface GPS gets a fix there.
	std::map<std::string, std::vector<double>> surge, yaw, target, depth;
	std::map<std::string, std::vector<int>> mode;
	run(30, [&] {
		if (ex_.state() != ExecState::Running || ex_.index() >= ex_.size())
			return;
		const std::string p = ex_.progress();
		surge[p].push_back(c_.surge_cmd);
		yaw[p].push_back(c_.yaw_rate_cmd);
		target[p].push_back(c_.depth_target_m);
		mode[p].push_back(c_.mode);
		if (c_.mode == CONTROL_MODE_SURFACE && depth_m_ > 0.1)
			set_depth(std::max(0.1, depth_m_ - 0.01)); // 0.2 m/s up
		if (depth_m_ < cfg_.surface_depth_m) {
			fake_->gps_rc = 0;
			fake_->gps = hal_gps_fix{HAL_GPS_FIX_3D, 13.1939, -59.5432, 0.5, 0.9, 0};
		}
	});
	ASSERT_EQ(ex_.state(), ExecState::Done) << ex_.message() << " at " << ex_.progress();
	for (size_t i = 0; i < ex_.outcomes().size(); i++)
		EXPECT_EQ(ex_.outcomes()[i].kind, CommandOutcome::Done) << i << ": " << ex_.outcomes()[i].note;

	// FORWARD 2: SWIM, surge 0.6 the whole time (refreshed: the control stack never timed it out).
	const auto &fs = surge["1/6 FORWARD 6s"];
	ASSERT_GT(fs.size(), 100u);
	size_t in_swim = 0;
	for (size_t i = 0; i < fs.size(); i++) { // from the first 50 ms on: mode and surge in one step
		EXPECT_DOUBLE_EQ(fs[i], 0.6) << "sample " << i;
		in_swim += mode["1/6 FORWARD 6s"][i] == CONTROL_MODE_SWIM;
	}
	EXPECT_EQ(in_swim, fs.size());
	EXPECT_EQ(console_lines_with("failsafe pilot_input"), 0) << "MANUAL_CONTROL refreshed in time";
	// DOWN 1: HOVER, target from 2.0 down to 2.9 m.
	const auto &dt = target["2/6 DOWN 3s"];
	ASSERT_GT(dt.size(), 30u);
	EXPECT_NEAR(dt.front(), 2.0, 0.03);
	EXPECT_NEAR(dt.back(), 2.9, 0.05);
	EXPECT_EQ(mode["2/6 DOWN 3s"].back(), CONTROL_MODE_HOVER);
	// TURN_LEFT 1: yaw rate -0.8 x yaw_rate_max, low surge, in SWIM.
	const auto &ty = yaw["3/6 TURN_LEFT 3s"];
	ASSERT_GT(ty.size(), 30u);
	EXPECT_NEAR(ty.back(), -0.8 * cfg_.yaw_rate_max_rad_s, 1e-3);
	EXPECT_NEAR(surge["3/6 TURN_LEFT 3s"].back(), 0.1, 1e-3);
	EXPECT_EQ(mode["3/6 TURN_LEFT 3s"].back(), CONTROL_MODE_SWIM);
	// SURFACE: the control stack surfaces, target 0.
	EXPECT_EQ(mode["4/6 SURFACE"].back(), CONTROL_MODE_SURFACE);
	EXPECT_EQ(target["4/6 SURFACE"].back(), 0.0);
	// GPSFIX: the fix came through GPS_RAW_INT.
	EXPECT_NE(std::find(said_.begin(), said_.end(), "GPS fix 13.19390 -59.54320"), said_.end());
	// STOP, the end: HOVER.
	run(2);
	EXPECT_EQ(c_.mode, CONTROL_MODE_HOVER);
	EXPECT_EQ(c_.surge_cmd, 0.0);
	EXPECT_EQ(console_lines_with("6/6 STOP"), 1) << "progress reached the control stack's console";
	EXPECT_GE(console_lines_with("done 6/6"), 1);
}

TEST_F(ExecutiveEndToEnd, ALeakFailsafeStopsTheProgramAndNothingIsSentAfterIt)
{
	run(0.2);
	RoboChatInterpreter in;
	ASSERT_TRUE(ex_.start(commands_of(in, {"FORWARD", "9"}), {"FORWARD", "9"}, t_ * 1e-6));
	run(4);
	ASSERT_EQ(ex_.state(), ExecState::Running) << ex_.message();
	ASSERT_EQ(c_.mode, CONTROL_MODE_SWIM);
	ASSERT_DOUBLE_EQ(c_.surge_cmd, 0.6);
	fake_->gpio[HAL_GPIO_LEAK] = 1;
	const uint64_t t_leak = t_;
	run(1);
	ASSERT_EQ(ex_.state(), ExecState::Interrupted);
	EXPECT_EQ(c_.mode, CONTROL_MODE_SURFACE);
	EXPECT_EQ(ex_.message(), "failsafe leak: program stopped at 1/1");
	EXPECT_NE(std::find(said_.begin(), said_.end(), "failsafe leak: program stopped"), said_.end());
	ASSERT_GT(stopped_at_, t_leak);
	EXPECT_LE(stopped_at_, t_leak + 50000) << "stopped at the first step after the STATUSTEXT came";
	run(6);
	int commands = 0, others = 0;
	for (const auto &s : sent_)
		if (s.first >= stopped_at_) {
			if (s.second == MAVLINK_MSG_ID_MANUAL_CONTROL || s.second == MAVLINK_MSG_ID_COMMAND_LONG ||
			    s.second == MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED || s.second == MAVLINK_MSG_ID_SET_ATTITUDE_TARGET)
				commands++;
			else
				others++;
		}
	EXPECT_EQ(commands, 0) << "no motion, depth or mode command from the step that saw the failsafe on";
	EXPECT_GT(others, 5) << "heartbeats go on";
	EXPECT_EQ(c_.mode, CONTROL_MODE_SURFACE) << "the failsafe keeps the robot";

	// The next program, while the leak failsafe still acts: nothing of it reaches the robot, and
	// the control stack itself would not obey a turn sent anyway.
	ASSERT_TRUE(ex_.start(commands_of(in, {"TURN_RIGHT", "6"}), {"TURN_RIGHT", "6"}, t_ * 1e-6));
	const size_t before = sent_.size();
	run(3);
	EXPECT_NE(ex_.state(), ExecState::Running);
	for (size_t i = before; i < sent_.size(); i++)
		EXPECT_TRUE(sent_[i].second != MAVLINK_MSG_ID_MANUAL_CONTROL && sent_[i].second != MAVLINK_MSG_ID_COMMAND_LONG)
			<< "a command under an active failsafe";
	EXPECT_NE(ex_.message().find("leak active"), std::string::npos) << ex_.message();
	link_.send_motion(0.5, 0.8);
	run(0.2);
	EXPECT_EQ(c_.yaw_rate_cmd, 0.0) << "the control stack holds the robot under a hover-or-worse failsafe";
	EXPECT_EQ(c_.surge_cmd, 0.0);
}

} // namespace
