// SPDX-License-Identifier: Apache-2.0
//
// The vision stack's glue (vision/programmer.h): cards -> dialog -> executive, with the shipped
// corpus, dialog.ini and token map, against a scripted robot.
#include <gtest/gtest.h>

#include <cstdlib>
#include <sstream>
#include <unistd.h>

#include "../../vision/programmer.h"

using namespace db::vision;

namespace {

struct Rig {
	std::unique_ptr<Programmer> prog;
	RobotView robot;
	double t = 0;
	std::string media_dir;
	std::vector<ExecOutput> outs;

	Rig()
	{
		char tmpl[] = "/tmp/programmer-test-XXXXXX";
		media_dir = mkdtemp(tmpl);
		TokenMap map;
		std::string err;
		EXPECT_TRUE(map.load("config/tokens.ini", err)) << err;
		ProgrammerConfig pc;
		pc.media.root = media_dir;
		prog = Programmer::create(pc, map, err);
		EXPECT_TRUE(prog) << err;
		robot.heard = true;
		robot.armed = true;
		robot.mode = 4; // HOVER
		robot.have_depth = true;
		robot.depth_m = 2;
	}
	~Rig() { std::system(("rm -rf " + media_dir).c_str()); }

	// Steps at 10 Hz for secs; the robot takes whatever mode it is asked for at once.
	void run(double secs)
	{
		for (double end = t + secs; t < end; t += 0.1) {
			robot.heartbeats++;
			ExecOutput o;
			prog->step(t, robot, o);
			if (o.send_mode >= 0)
				robot.mode = o.send_mode;
			outs.push_back(o);
		}
	}
	DialogEvent show(const std::string &tokens)
	{
		DialogEvent last;
		for (const std::string &tk : robochat_split(tokens)) {
			last = prog->on_token(tk, 1.0, t);
			run(1.0);
		}
		return last;
	}
};

} // namespace

TEST(Programmer, ACheapProgramRunsAndEndsAndAStopCardInterruptsAnother)
{
	Rig rig;
	ASSERT_TRUE(rig.prog);
	rig.run(1);
	DialogEvent ev = rig.show("FORWARD 3 STOP EXECUTE");
	ASSERT_EQ(ev.kind, DialogEventKind::Run) << ev.console;
	EXPECT_TRUE(rig.prog->running());
	bool surged = false;
	for (const ExecOutput &o : rig.outs)
		surged |= o.send_motion && o.surge > 0.5;
	EXPECT_TRUE(surged) << "FORWARD sends surge";
	rig.run(15);
	EXPECT_FALSE(rig.prog->running());
	EXPECT_EQ(rig.prog->programs_ended(), 1u);
	EXPECT_EQ(rig.prog->executive().state(), ExecState::Done) << rig.prog->executive().message();

	// A long one, stopped by the STOP card while it runs: no motion after.
	ev = rig.show("FORWARD 6 STOP EXECUTE");
	ASSERT_EQ(ev.kind, DialogEventKind::Run) << ev.console;
	rig.run(2);
	ASSERT_TRUE(rig.prog->running());
	ev = rig.prog->on_token("STOP", 1.0, rig.t);
	EXPECT_EQ(ev.kind, DialogEventKind::Stop);
	const size_t from = rig.outs.size();
	rig.run(1);
	EXPECT_FALSE(rig.prog->running());
	EXPECT_EQ(rig.prog->executive().state(), ExecState::Interrupted);
	for (size_t i = from + 1; i < rig.outs.size(); i++)
		EXPECT_FALSE(rig.outs[i].send_motion && rig.outs[i].surge != 0) << "motion after STOP, step " << i;
	EXPECT_EQ(rig.prog->programs_ended(), 2u);
}

TEST(Programmer, ACostlyProgramWaitsForYesAndCardsWhileRunningAreIgnored)
{
	Rig rig;
	ASSERT_TRUE(rig.prog);
	DialogEvent ev = rig.show("FORWARD 9 LEFT 6 FORWARD 9 MOVIE 9 RIGHT 3 SURFACE STOP GPSFIX EXECUTE");
	ASSERT_EQ(ev.kind, DialogEventKind::Confirm) << ev.console;
	EXPECT_FALSE(rig.prog->running()) << "nothing runs before the answer";
	ev = rig.prog->on_token("YES", 1.0, rig.t);
	ASSERT_EQ(ev.kind, DialogEventKind::Run) << ev.console;
	rig.run(1);
	EXPECT_TRUE(rig.prog->running());
	ev = rig.prog->on_token("TURN_LEFT", 1.0, rig.t);
	EXPECT_EQ(ev.kind, DialogEventKind::None);
	EXPECT_TRUE(rig.prog->running());
}

TEST(Programmer, AProgramWithNothingToRunStillEndsAndAFailsafeEndIsNotOk)
{
	Rig rig;
	ASSERT_TRUE(rig.prog);
	DialogEvent ev = rig.show("0 REPEAT FORWARD EXECUTE");
	if (ev.kind == DialogEventKind::Confirm) // an unusual program: the model may well ask
		ev = rig.prog->on_token("YES", 1.0, rig.t);
	ASSERT_EQ(ev.kind, DialogEventKind::Run) << ev.console;
	EXPECT_TRUE(ev.commands.empty());
	EXPECT_EQ(rig.prog->programs_ended(), 1u) << "a mission waiting for it goes on";
	EXPECT_TRUE(rig.prog->last_ok());

	ev = rig.show("FORWARD 6 STOP EXECUTE");
	ASSERT_EQ(ev.kind, DialogEventKind::Run) << ev.console;
	rig.run(2);
	ASSERT_TRUE(rig.prog->running());
	rig.robot.failsafes_active = {"leak"};
	rig.run(1);
	EXPECT_FALSE(rig.prog->running());
	EXPECT_EQ(rig.prog->programs_ended(), 2u);
	EXPECT_FALSE(rig.prog->last_ok());
	EXPECT_NE(rig.prog->last_end().find("leak"), std::string::npos) << rig.prog->last_end();
}

TEST(Programmer, ABadCorpusIsAClearErrorAtStart)
{
	TokenMap map;
	std::string err;
	ASSERT_TRUE(map.load("config/tokens.ini", err)) << err;
	ProgrammerConfig pc;
	pc.corpus = "/nonexistent/corpus.txt";
	EXPECT_FALSE(Programmer::create(pc, map, err));
	EXPECT_NE(err.find("/nonexistent/corpus.txt"), std::string::npos) << err;
	pc = ProgrammerConfig{};
	pc.dialog_config = "/nonexistent/dialog.ini";
	EXPECT_FALSE(Programmer::create(pc, map, err));
	EXPECT_NE(err.find("dialog.ini"), std::string::npos) << err;
}
