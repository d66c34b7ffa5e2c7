// SPDX-License-Identifier: Apache-2.0
//
// The risk-uncertainty dialog end to end (vision/dialog.h): the HMM trained on the shipped corpus,
// the N best the grammar accepts, the task simulator and the decision, and the conversation with
// the diver.  The thesis's checks: Table 8.3's correctly entered programs get the decision the
// table gives, and the worked error of §8.2.5 is confirmed naming FOLLOW without TUNETRACKER and
// the longer durations.
#include <gtest/gtest.h>

#include <sstream>

#include "../../vision/dialog.h"

using namespace db::vision;

namespace {

struct Program83 {
	const char *tokens;
	bool confirm;
};
// Table 8.3: the user study's programs and whether the thesis's system asked to confirm them.
const Program83 kTable83[] = {
	{"FORWARD 3 PICTURE LEFT 3 PICTURE UP GPSFIX GPSBEARING EXECUTE", false},
	{"FORWARD 9 LEFT 6 FORWARD 9 MOVIE 9 RIGHT 3 SURFACE STOP GPSFIX EXECUTE", true},
	{"LEFT 6 RIGHT 3 MOVIE 3 TUNETRACKER FOLLOW 6 UP GPSFIX EXECUTE", false},
};
const char *kWorkedError = "LEFT 9 RIGHT 3 MOVIE 3 FOLLOW FOLLOW 9 UP GPSFIX EXECUTE";

// The shipped models, trained once for the whole file (training is the slow part).
const Hmm &sector_hmm()
{
	static Hmm h = [] {
		Hmm m;
		TrainReport rep;
		std::string err;
		SectorGestureInput in;
		EXPECT_TRUE(hmm_train_from_corpus("config/robochat-corpus.txt", in, m, rep, err)) << err;
		return m;
	}();
	return h;
}

const MarkerInput &marker_input()
{
	static MarkerInput in = [] {
		TokenMap map;
		std::string err;
		EXPECT_TRUE(map.load("config/tokens.ini", err)) << err;
		MarkerInputParams p;
		EXPECT_EQ(marker_flipbook_order(map, MarkerFamily::AprilTag, p.card_order, err), 0) << err;
		return MarkerInput(p);
	}();
	return in;
}

const Hmm &marker_hmm()
{
	static Hmm h = [] {
		Hmm m;
		TrainReport rep;
		std::string err;
		EXPECT_TRUE(hmm_train_from_corpus("config/robochat-corpus.txt", marker_input(), m, rep, err)) << err;
		return m;
	}();
	return h;
}

// Strokes drawn at the centre of each token's arc: what a careful user draws.
std::vector<SoftObservation> centred_strokes(const std::vector<std::string> &tokens)
{
	SectorGestureInput in;
	std::vector<SoftObservation> obs;
	for (const std::string &t : tokens) {
		std::string c;
		EXPECT_TRUE(Vocabulary::canonical(t, c)) << t;
		const auto &st = SectorGestureInput::sector_tokens();
		auto it = std::find(st.begin(), st.end(), c);
		EXPECT_NE(it, st.end()) << t << " has no sector";
		obs.push_back(in.observe(SectorGestureInput::sector_centre_deg(int(it - st.begin()))));
	}
	return obs;
}

std::string reasons_of(const Decision &d)
{
	std::string s;
	for (const Reason &r : d.reasons)
		s += "[" + std::to_string(r.position) + " " + r.token + ": " + r.why + "] ";
	return s;
}

} // namespace

TEST(Dialog, Table83CorrectProgramsGetTheThesisDecisionWithEitherInput)
{
	DialogEngine sector(sector_hmm());
	DialogEngine marker(marker_hmm());
	for (const Program83 &p : kTable83) {
		SCOPED_TRACE(p.tokens);
		const auto tokens = robochat_split(p.tokens);
		DialogOutcome o;
		std::string err;
		ASSERT_EQ(sector.evaluate(tokens, centred_strokes(tokens), o, err), 0) << err;
		ASSERT_GE(o.observed, 0);
		EXPECT_EQ(o.decision.chosen, o.observed) << "a careful stroke is read as drawn";
		EXPECT_EQ(o.decision.confirm, p.confirm) << o.decision.detail;
		EXPECT_GT(o.candidates.size(), 1u) << "the HMM proposes alternatives";

		std::vector<SoftObservation> cards;
		for (const std::string &t : tokens)
			cards.push_back(marker_input().observe(t, 0.9));
		ASSERT_EQ(marker.evaluate(tokens, cards, o, err), 0) << err;
		EXPECT_EQ(o.decision.chosen, o.observed);
		EXPECT_EQ(o.decision.confirm, p.confirm) << o.decision.detail;
		// A confirmation says why, in tokens, and fits the robot's display.
		if (o.decision.confirm) {
			EXPECT_FALSE(o.decision.reasons.empty());
			EXPECT_LE(o.decision.summary.size(), kSayTextMax);
			EXPECT_EQ(o.decision.summary.rfind("CONFIRM?", 0), 0u) << o.decision.summary;
		}
	}
}

TEST(Dialog, TheWorkedErrorIsConfirmedNamingFollowWithoutTunetrackerAndTheLongerDurations)
{
	DialogEngine engine(sector_hmm());
	const auto tokens = robochat_split(kWorkedError);
	DialogOutcome o;
	std::string err;
	ASSERT_EQ(engine.evaluate(tokens, centred_strokes(tokens), o, err), 0) << err;
	const Decision &d = o.decision;
	ASSERT_TRUE(d.confirm) << d.detail;
	const std::string why = reasons_of(d);
	// FOLLOW (token 6 or 7) without TUNETRACKER, first among the reasons and on the display.
	bool follow = false, longer = false;
	for (const Reason &r : d.reasons) {
		if (r.token.rfind("FOLLOW", 0) == 0 && r.why.find("TUNETRACKER") != std::string::npos)
			follow = true;
		if ((r.position == 1 || r.position == 8) && r.why.find("27") != std::string::npos)
			longer = true; // "9": 27 s where 6 (18 s) ...
	}
	EXPECT_TRUE(follow) << why;
	EXPECT_TRUE(longer) << why;
	EXPECT_NE(d.summary.find("FOLLOW"), std::string::npos) << d.summary;
	EXPECT_NE(d.summary.find("TUNETRACKER"), std::string::npos) << d.summary;
	// The program meant (Table 8.3's third) is among the likely alternatives the dialog weighed.
	const auto meant = robochat_split(kTable83[2].tokens);
	std::vector<std::string> canon;
	for (const auto &t : meant) {
		std::string c;
		ASSERT_TRUE(Vocabulary::canonical(t, c));
		canon.push_back(c);
	}
	bool found = false;
	for (const Candidate &c : o.candidates)
		found |= c.tokens == canon;
	EXPECT_TRUE(found) << "the intended program is among the N best";
}

TEST(Dialog, AProgramOutsideTheModelIsWeighedNotRunBlind)
{
	DialogEngine engine(marker_hmm());
	DialogOutcome o;
	std::string err;
	// Not a RoboChat token: refused with the position.
	EXPECT_EQ(engine.evaluate({"FORWARD", "BANANA", "EXECUTE"}, {}, o, err), -ENOENT);
	EXPECT_NE(err.find("BANANA"), std::string::npos) << err;
	// Sizes that differ.
	EXPECT_EQ(engine.evaluate({"FORWARD", "EXECUTE"}, {hard_observation("FORWARD")}, o, err), -EINVAL);
	EXPECT_EQ(engine.evaluate({}, {}, o, err), -EINVAL);
	// An RPN program the corpus never saw still gets a decision, its read form among the candidates.
	ASSERT_EQ(engine.evaluate(robochat_split("VAR_A 2 PLUS FORWARD STOP EXECUTE"), {}, o, err), 0) << err;
	EXPECT_GE(o.observed, 0);
	EXPECT_GE(o.decision.chosen, 0);
}

// ---- the conversation ----

namespace {

std::vector<DialogEvent> feed_all(DialogSession &s, const std::string &tokens)
{
	std::vector<DialogEvent> ev;
	for (const std::string &t : robochat_split(tokens))
		ev.push_back(s.feed(t, 1.0));
	return ev;
}

} // namespace

TEST(DialogSession, ACheapProgramRunsAtExecuteAndACostlyOneWaitsForYes)
{
	DialogEngine engine(marker_hmm());
	DialogSession s(engine, &marker_input());
	auto ev = feed_all(s, kTable83[0].tokens);
	for (size_t i = 0; i + 1 < ev.size(); i++) {
		EXPECT_EQ(ev[i].kind, DialogEventKind::Token) << i;
		EXPECT_EQ(ev[i].say_kind, SayKind::Program);
		EXPECT_LE(ev[i].say.size(), kSayTextMax);
	}
	ASSERT_EQ(ev.back().kind, DialogEventKind::Run) << ev.back().console;
	EXPECT_FALSE(ev.back().commands.empty());
	EXPECT_EQ(ev.back().commands[0].action, Action::Forward);
	EXPECT_DOUBLE_EQ(ev.back().commands[0].duration_s, 9.0); // 3 x 3 s
	ASSERT_TRUE(ev.back().outcome);
	EXPECT_FALSE(ev.back().outcome->decision.confirm);

	// Program 2: asked, then YES runs it as read.
	ev = feed_all(s, kTable83[1].tokens);
	ASSERT_EQ(ev.back().kind, DialogEventKind::Confirm) << ev.back().console;
	EXPECT_EQ(ev.back().say_kind, SayKind::Prompt);
	EXPECT_EQ(ev.back().say.rfind("CONFIRM?", 0), 0u) << ev.back().say;
	EXPECT_NE(ev.back().console.find("YES"), std::string::npos);
	EXPECT_TRUE(s.awaiting_answer());
	DialogEvent yes = s.feed("YES");
	ASSERT_EQ(yes.kind, DialogEventKind::Run);
	EXPECT_FALSE(s.awaiting_answer());
	EXPECT_EQ(yes.commands[0].action, Action::Forward);
	EXPECT_DOUBLE_EQ(yes.commands[0].duration_s, 27.0);
	EXPECT_EQ(yes.tokens, robochat_split(kTable83[1].tokens));
}

TEST(DialogSession, NoDropsTheProgramAndANewCardStartsTheNext)
{
	DialogEngine engine(marker_hmm());
	DialogSession s(engine, &marker_input());
	auto ev = feed_all(s, kWorkedError);
	ASSERT_EQ(ev.back().kind, DialogEventKind::Confirm);
	DialogEvent no = s.feed("NO");
	EXPECT_EQ(no.kind, DialogEventKind::Discarded);
	EXPECT_FALSE(s.awaiting_answer());
	EXPECT_EQ(s.feed("YES").kind, DialogEventKind::None) << "nothing left to answer";

	// Asked again; this time the diver simply enters the program again, correctly.
	ev = feed_all(s, kWorkedError);
	ASSERT_EQ(ev.back().kind, DialogEventKind::Confirm);
	ev = feed_all(s, kTable83[2].tokens);
	EXPECT_EQ(ev[0].kind, DialogEventKind::Token);
	EXPECT_NE(ev[0].console.find("unconfirmed program dropped"), std::string::npos);
	ASSERT_EQ(ev.back().kind, DialogEventKind::Run) << ev.back().console;
}

TEST(DialogSession, StopAndResetInterruptARunningProgramAndOtherCardsWait)
{
	DialogEngine engine(marker_hmm());
	DialogSession s(engine, &marker_input());
	s.set_running(true);
	DialogEvent e = s.feed("FORWARD");
	EXPECT_EQ(e.kind, DialogEventKind::None);
	EXPECT_NE(e.console.find("STOP"), std::string::npos);
	EXPECT_TRUE(s.entered().empty());
	EXPECT_EQ(s.feed("STOP").kind, DialogEventKind::Stop);
	EXPECT_EQ(s.feed("RESET").kind, DialogEventKind::Stop);
	s.set_running(false);
	// Back to programming: STOP is a command again.
	EXPECT_EQ(s.feed("STOP").kind, DialogEventKind::Token);
	EXPECT_EQ(s.feed("RESET").kind, DialogEventKind::Reset);
	EXPECT_TRUE(s.entered().empty());
}

TEST(DialogSession, ErrorsAreReportedWithThePositionAndDiscardTheProgram)
{
	DialogEngine engine(marker_hmm());
	DialogSession s(engine, &marker_input());
	EXPECT_EQ(s.feed("FORWARD").kind, DialogEventKind::Token);
	DialogEvent e = s.feed("PLUS"); // stack underflow
	EXPECT_EQ(e.kind, DialogEventKind::Error);
	EXPECT_NE(e.console.find("token 1"), std::string::npos) << e.console;
	EXPECT_LE(e.say.size(), kSayTextMax);
	EXPECT_TRUE(s.entered().empty());
	e = s.feed("BANANA");
	EXPECT_EQ(e.kind, DialogEventKind::Error);
	// A tuned tracker counts: FOLLOW after an earlier TUNETRACKER is no missing prerequisite.
	s.set_start(true, false);
	auto ev = feed_all(s, "FOLLOW 2 STOP EXECUTE");
	ASSERT_TRUE(ev.back().outcome);
	const DialogOutcome &o = *ev.back().outcome;
	ASSERT_GE(o.observed, 0);
	EXPECT_TRUE(o.candidates[(size_t)o.observed].cost.issues.empty());
	s.set_start(false, false);
	ev = feed_all(s, "FOLLOW 2 STOP EXECUTE");
	ASSERT_TRUE(ev.back().outcome);
	const DialogOutcome &o2 = *ev.back().outcome;
	ASSERT_GE(o2.observed, 0);
	EXPECT_FALSE(o2.candidates[(size_t)o2.observed].cost.issues.empty());
}
