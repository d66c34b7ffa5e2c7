// SPDX-License-Identifier: Apache-2.0
// The RoboChat language (vision/robochat.h, docs/robochat.md): the thesis's programs (Tables
// 8.1-8.5) compile and run to the commands the thesis implies; the constructs; every error with
// its position; and random token sequences never crash nor run unbounded.
#include <gtest/gtest.h>

#include <random>
#include <sstream>

#include "../../vision/robochat.h"
#include "../../vision/tokens.h"

using namespace db::vision;

namespace {

// Feeds the tokens one at a time, as the dialog does; fails the test on any error.
std::vector<Command> run_ok(const std::string &prog, RoboChatCompiler &c, RoboChatInterpreter &in)
{
	std::vector<Command> none;
	for (const std::string &t : robochat_split(prog)) {
		FeedResult r = c.feed(t);
		if (r.kind == FeedResult::Error) {
			ADD_FAILURE() << prog << ": compile error at " << r.error.position << " (" << r.error.token
				      << "): " << r.error.message;
			return none;
		}
		if (r.kind == FeedResult::Executed) {
			CommandRecorder rec;
			RoboChatError err;
			if (!in.run(r.program, rec, err)) {
				ADD_FAILURE() << prog << ": run error at " << err.position << " (" << err.token
					      << "): " << err.message << "\n" << r.program.listing();
				return none;
			}
			return rec.commands;
		}
	}
	ADD_FAILURE() << prog << ": no EXECUTE";
	return none;
}

std::vector<Command> run_fresh(const std::string &prog, const RoboChatParams &p = {})
{
	RoboChatCompiler c(p);
	RoboChatInterpreter in(p);
	return run_ok(prog, c, in);
}

// "FORWARD:27 TURN_LEFT:18 STOP": commands with their durations (untimed ones bare).
std::string summary(const std::vector<Command> &cs)
{
	std::string s;
	for (const Command &c : cs) {
		if (!s.empty())
			s += ' ';
		s += to_string(c.action);
		if (param_kind(c.action) == ParamKind::Duration) {
			std::ostringstream d;
			d << c.duration_s;
			s += ":" + d.str();
		} else if (param_kind(c.action) == ParamKind::Count) {
			s += "#" + std::to_string(c.count);
		}
	}
	return s;
}

// The first error a token sequence gives, compiling or running.
RoboChatError first_error(const std::string &prog, RoboChatInterpreter *in = nullptr, bool *ran = nullptr,
			  size_t *commands = nullptr, const RoboChatParams &p = {})
{
	RoboChatCompiler c(p);
	RoboChatInterpreter own(p);
	if (!in)
		in = &own;
	if (ran)
		*ran = false;
	for (const std::string &t : robochat_split(prog)) {
		FeedResult r = c.feed(t);
		if (r.kind == FeedResult::Error)
			return r.error;
		if (r.kind == FeedResult::Executed) {
			if (ran)
				*ran = true;
			CommandRecorder rec;
			RoboChatError err;
			if (in->run(r.program, rec, err)) {
				ADD_FAILURE() << prog << ": no error";
				return {};
			}
			if (commands)
				*commands = rec.commands.size();
			return err;
		}
	}
	ADD_FAILURE() << prog << ": no error and no EXECUTE";
	return {};
}

#define EXPECT_ERROR(prog, pos, tok, words)                                                        \
	do {                                                                                      \
		RoboChatError e_ = first_error(prog);                                             \
		EXPECT_EQ(e_.position, pos) << prog << ": " << e_.message;                        \
		EXPECT_EQ(e_.token, tok) << prog << ": " << e_.message;                           \
		EXPECT_NE(e_.message.find(words), std::string::npos) << prog << ": " << e_.message; \
	} while (0)

} // namespace

// ---- lexer ----

TEST(RoboChatLexer, EveryTokenOfTheShippedCardsLexes)
{
	TokenMap m;
	std::string err;
	ASSERT_TRUE(m.load("config/tokens.ini", err)) << err;
	for (const auto &e : m.entries()) {
		Token t;
		EXPECT_TRUE(robochat_lex(e.second, t)) << e.second;
	}
}

TEST(RoboChatLexer, ThesisNamesAreAliasesOfTheCardNames)
{
	for (const RoboChatAlias &a : robochat_aliases()) {
		Token ta, tc;
		ASSERT_TRUE(robochat_lex(a.alias, ta)) << a.alias;
		ASSERT_TRUE(robochat_lex(a.canonical, tc)) << a.canonical;
		EXPECT_EQ(int(ta.kind), int(tc.kind)) << a.alias;
		EXPECT_EQ(int(ta.action), int(tc.action)) << a.alias;
	}
	Token t;
	ASSERT_TRUE(robochat_lex("TURN LEFT", t)) << "the thesis prints names with spaces";
	EXPECT_EQ(t.action, Action::TurnLeft);
	ASSERT_TRUE(robochat_lex("take picture", t));
	EXPECT_EQ(t.action, Action::TakePicture);
	for (const char *n : {"NPICTURE", "GPSFIX", "GPSBEARING", "TUNETRACKER", "SWIMCIRCLE", "POWER_CYCLE"})
		EXPECT_TRUE(robochat_lex(n, t)) << n;
	ASSERT_TRUE(robochat_lex("7", t));
	EXPECT_EQ(t.kind, TokenKind::Digit);
	EXPECT_EQ(t.digit, 7);
	EXPECT_FALSE(robochat_lex("10", t)) << "a card is one digit";
	EXPECT_FALSE(robochat_lex("BANANA", t));
	EXPECT_FALSE(robochat_lex("", t));
}

// ---- the thesis's programs ----

// Table 8.1 (Study A): no numbers, so every timed command has the initial DURATION, 1 unit = 3 s.
TEST(RoboChatThesis, Table8_1_StudyATasks)
{
	const char *tasks[][2] = {
		{"TURN RIGHT, REVERSE, EXECUTE", "TURN_RIGHT:3 BACKWARD:3"},                                 // row 1
		{"FORWARD, TURN LEFT, FORWARD, EXECUTE", "FORWARD:3 TURN_LEFT:3 FORWARD:3"},                 // row 2
		{"REVERSE, TURN RIGHT, FORWARD, REVERSE, EXECUTE", "BACKWARD:3 TURN_RIGHT:3 FORWARD:3 BACKWARD:3"}, // row 3
		{"REVERSE, TURN RIGHT, REVERSE, TURN LEFT, REVERSE, EXECUTE",
		 "BACKWARD:3 TURN_RIGHT:3 BACKWARD:3 TURN_LEFT:3 BACKWARD:3"},                             // row 4
		{"TURN RIGHT, SURFACE, TURN LEFT, SURFACE, REVERSE, TURN LEFT, STOP, EXECUTE",
		 "TURN_RIGHT:3 SURFACE TURN_LEFT:3 SURFACE BACKWARD:3 TURN_LEFT:3 STOP"},                  // row 5
		{"STOP, FORWARD, SURFACE, TURN RIGHT, SURFACE, EXECUTE", "STOP FORWARD:3 SURFACE TURN_RIGHT:3 SURFACE"}, // row 6
		{"REVERSE, STOP, SURFACE, FORWARD, STOP, SURFACE, TURN RIGHT, EXECUTE",
		 "BACKWARD:3 STOP SURFACE FORWARD:3 STOP SURFACE TURN_RIGHT:3"},                           // row 7
		{"FORWARD, STOP, FORWARD, SURFACE, STOP, EXECUTE", "FORWARD:3 STOP FORWARD:3 SURFACE STOP"},  // row 8
		{"TURN RIGHT, TURN LEFT, SURFACE, EXECUTE", "TURN_RIGHT:3 TURN_LEFT:3 SURFACE"},             // row 9
		{"FORWARD, REVERSE, FORWARD, STOP, EXECUTE", "FORWARD:3 BACKWARD:3 FORWARD:3 STOP"},          // row 10
		{"FORWARD, REVERSE, TURN RIGHT, EXECUTE", "FORWARD:3 BACKWARD:3 TURN_RIGHT:3"},               // row 11
	};
	for (auto &t : tasks)
		EXPECT_EQ(summary(run_fresh(t[0])), t[1]) << t[0];
}

// Table 8.2 (Study B's long command): DEPTH, 10 sets the shared DEPTH (no assignment operator);
// TAKE PICTURE takes no number, so its 10 is the next command's (TURN LEFT, 10 x 3 = 30 s).
TEST(RoboChatThesis, Table8_2_LongCommand)
{
	std::vector<Command> cs = run_fresh(
		"FORWARD, TURN LEFT, FORWARD, TURN RIGHT, REVERSE, STOP, FORWARD, SURFACE, TURN RIGHT, SURFACE, "
		"STOP, FORWARD, DEPTH, 1, 0, TURN RIGHT, FORWARD, STOP, TAKE PICTURE, SURFACE, GPSFIX, DEPTH, 1, 5, "
		"FORWARD, TURN RIGHT, FORWARD, TAKE PICTURE, 1, 0, TURN LEFT, FORWARD, SURFACE, STOP, EXECUTE");
	EXPECT_EQ(summary(cs), "FORWARD:3 TURN_LEFT:3 FORWARD:3 TURN_RIGHT:3 BACKWARD:3 STOP FORWARD:3 SURFACE "
			       "TURN_RIGHT:3 SURFACE STOP FORWARD:3 TURN_RIGHT:3 FORWARD:3 STOP TAKE_PICTURE SURFACE "
			       "GPSFIX FORWARD:3 TURN_RIGHT:3 FORWARD:3 TAKE_PICTURE TURN_LEFT:30 FORWARD:30 SURFACE STOP");
	ASSERT_EQ(cs.size(), 26u);
	EXPECT_EQ(cs[11].depth_m, 0);
	EXPECT_EQ(cs[12].depth_m, 10) << "DEPTH, 10 holds for the commands after it";
	EXPECT_EQ(cs[18].depth_m, 15);
	EXPECT_EQ(cs[25].depth_m, 15);
}

// Table 8.3 (user study): the number after a command counts 3-second units (§8.2.5: 6 x 3 = 18 s),
// and a command without one repeats the last (shared DURATION).
TEST(RoboChatThesis, Table8_3_UserStudyPrograms)
{
	// row 1
	EXPECT_EQ(summary(run_fresh("FORWARD, 3, PICTURE, LEFT, 3, PICTURE, UP, GPSFIX, GPSBEARING, EXECUTE")),
		  "FORWARD:9 TAKE_PICTURE TURN_LEFT:9 TAKE_PICTURE UP:9 GPSFIX GPSBEARING");
	// row 2
	EXPECT_EQ(summary(run_fresh("FORWARD, 9, LEFT, 6, FORWARD, 9, MOVIE, 9, RIGHT, 3, SURFACE, STOP, GPSFIX, EXECUTE")),
		  "FORWARD:27 TURN_LEFT:18 FORWARD:27 RECORD_VIDEO:27 TURN_RIGHT:9 SURFACE STOP GPSFIX");
	// row 3
	EXPECT_EQ(summary(run_fresh("LEFT, 6, RIGHT, 3, MOVIE, 3, TUNETRACKER, FOLLOW, 6, UP, GPSFIX, EXECUTE")),
		  "TURN_LEFT:18 TURN_RIGHT:9 RECORD_VIDEO:9 TUNETRACKER FOLLOW_DIVER:18 UP:18 GPSFIX");
	// §8.2.5, user 2's mistaken row 3: "6 x 3 = 18 seconds to 9 x 3 = 27 seconds"
	EXPECT_EQ(summary(run_fresh("LEFT, 9, RIGHT, 3, MOVIE, 3, FOLLOW, FOLLOW, 9, UP, GPSFIX, EXECUTE")),
		  "TURN_LEFT:27 TURN_RIGHT:9 RECORD_VIDEO:9 FOLLOW_DIVER:9 FOLLOW_DIVER:27 UP:27 GPSFIX");
}

// Table 8.4 (Lake Ouareau field trials).
TEST(RoboChatThesis, Table8_4_LakeOuareauPrograms)
{
	// row 1
	EXPECT_EQ(summary(run_fresh("FORWARD, 9, LEFT, 5, FORWARD, 9, LEFT, 5, STOP, MOVIE, 9, EXECUTE")),
		  "FORWARD:27 TURN_LEFT:15 FORWARD:27 TURN_LEFT:15 STOP RECORD_VIDEO:27");
	// row 2
	EXPECT_EQ(summary(run_fresh("FORWARD, 5, LEFT, 3, FORWARD, 5, LEFT, 3, FORWARD, 5, LEFT, 3, STOP, EXECUTE")),
		  "FORWARD:15 TURN_LEFT:9 FORWARD:15 TURN_LEFT:9 FORWARD:15 TURN_LEFT:9 STOP");
	// row 3
	EXPECT_EQ(summary(run_fresh("SWIMCIRCLE, 3, STOP, EXECUTE")), "SWIMCIRCLE:9 STOP");
	// row 4
	EXPECT_EQ(summary(run_fresh("SWIMCIRCLE, 3, FORWARD, 5, PICTURE, LEFT, 2, PICTURE, FORWARD, 3, PICTURE, "
				    "RIGHT, 2, PICTURE, SURFACE, STOP, EXECUTE")),
		  "SWIMCIRCLE:9 FORWARD:15 TAKE_PICTURE TURN_LEFT:6 TAKE_PICTURE FORWARD:9 TAKE_PICTURE "
		  "TURN_RIGHT:6 TAKE_PICTURE SURFACE STOP");
	// row 5
	EXPECT_EQ(summary(run_fresh("TUNETRACKER, FOLLOW, 9, SURFACE, STOP, EXECUTE")),
		  "TUNETRACKER FOLLOW_DIVER:27 SURFACE STOP");
}

// Table 8.5 (Barbados open-ocean field trials).
TEST(RoboChatThesis, Table8_5_BarbadosPrograms)
{
	// row 1
	EXPECT_EQ(summary(run_fresh("TUNETRACKER, FOLLOW, 5, STOP, FORWARD, 4, LEFT, 4, FORWARD, 4, STOP, EXECUTE")),
		  "TUNETRACKER FOLLOW_DIVER:15 STOP FORWARD:12 TURN_LEFT:12 FORWARD:12 STOP");
	// row 2: NPICTURE's number is a count of pictures, not a duration
	EXPECT_EQ(summary(run_fresh("SWIMCIRCLE, 5, NPICTURE, 5, FORWARD, 5, STOP, EXECUTE")),
		  "SWIMCIRCLE:15 NPICTURE#5 FORWARD:15 STOP");
	// row 3
	EXPECT_EQ(summary(run_fresh("SWIMCIRCLE, 9, STOP, EXECUTE")), "SWIMCIRCLE:27 STOP");
	// row 4
	EXPECT_EQ(summary(run_fresh("FORWARD, 5, RIGHT, 5, SWIMCIRCLE, 5, STOP, EXECUTE")),
		  "FORWARD:15 TURN_RIGHT:15 SWIMCIRCLE:15 STOP");
	// row 5
	EXPECT_EQ(summary(run_fresh("FORWARD, 5, LEFT, 5, FORWARD, 5, RIGHT, 5, FORWARD, 5, LEFT, 5, FORWARD, 5, "
				    "RIGHT, 5, FORWARD, 5, STOP, EXECUTE")),
		  "FORWARD:15 TURN_LEFT:15 FORWARD:15 TURN_RIGHT:15 FORWARD:15 TURN_LEFT:15 FORWARD:15 "
		  "TURN_RIGHT:15 FORWARD:15 STOP");
}

// ---- numbers, expressions, shared variables ----

TEST(RoboChatLanguage, DigitTokensInARowFormOneNumber)
{
	EXPECT_EQ(summary(run_fresh("FORWARD, 1, 2, EXECUTE")), "FORWARD:36");
	EXPECT_EQ(summary(run_fresh("FORWARD, 0, 0, 7, EXECUTE")), "FORWARD:21");
	EXPECT_ERROR("1, 2, 3, 4, 5, 6, 7", 6, "7", "digits");
}

TEST(RoboChatLanguage, ReversePolishExpressionsAndAssignmentWithoutOperator)
{
	// Digits in a row are one number, so two literals never stand side by side: "2, 3" is 23.
	EXPECT_EQ(summary(run_fresh("VAR_A, 5, PLUS, FORWARD, EXECUTE")), "FORWARD:15") << "a value before a command is its number";
	EXPECT_EQ(summary(run_fresh("DURATION, 1, 2, TIMES, DURATION, FORWARD, EXECUTE")), "FORWARD:36") << "value VARIABLE assigns";
	EXPECT_EQ(summary(run_fresh("DURATION, 2, PLUS, DURATION, FORWARD, EXECUTE")), "FORWARD:9") << "1 + 2";
	EXPECT_EQ(summary(run_fresh("DURATION, 8, PLUS, 2, DIVIDE, FORWARD, EXECUTE")), "FORWARD:12") << "(1 + 8) / 2 = 4, integers";
	EXPECT_EQ(summary(run_fresh("VAR_A, VAR_B, PLUS, 3, PLUS, FORWARD, EXECUTE")), "FORWARD:9") << "two variables read";
	std::vector<Command> cs = run_fresh("SPEED, 5, STOP, 9, 0, HEADING, FORWARD, EXECUTE");
	ASSERT_EQ(cs.size(), 2u);
	EXPECT_EQ(cs[0].speed, 5) << "VARIABLE value also assigns (Table 8.2's DEPTH, 10)";
	EXPECT_EQ(cs[1].speed, 5);
	EXPECT_EQ(cs[0].heading_deg, 0);
	EXPECT_EQ(cs[1].heading_deg, 90);
	EXPECT_ERROR("SPEED, 5, HEADING, 9, 0, FORWARD", 5, "FORWARD", "operator is missing");
}

TEST(RoboChatLanguage, SharedVariablesKeepTheirValuesAcrossPrograms)
{
	RoboChatCompiler c;
	RoboChatInterpreter in;
	EXPECT_EQ(summary(run_ok("FORWARD, 4, EXECUTE", c, in)), "FORWARD:12");
	EXPECT_EQ(summary(run_ok("LEFT, EXECUTE", c, in)), "TURN_LEFT:12");
	EXPECT_EQ(in.get(Var::Duration), 4);
	EXPECT_EQ(summary(run_ok("VAR_A, 7, RIGHT, VAR_A, DURATION, UP, EXECUTE", c, in)), "TURN_RIGHT:12 UP:21");
}

TEST(RoboChatLanguage, DurationUnitIsConfigurable)
{
	RoboChatParams p;
	p.duration_unit_s = 2;
	EXPECT_EQ(summary(run_fresh("FORWARD, 6, EXECUTE", p)), "FORWARD:12");
}

// ---- macros ----

TEST(RoboChatMacros, DefineAndCallInOneProgram)
{
	EXPECT_EQ(summary(run_fresh("MACRO, 1, FORWARD, 2, LEFT, 3, MACRO, RUN_MACRO, 1, RUN_MACRO, 1, EXECUTE")),
		  "FORWARD:6 TURN_LEFT:9 FORWARD:6 TURN_LEFT:9");
	EXPECT_EQ(summary(run_fresh("2, MACRO, STOP, MACRO, 2, RUN_MACRO, EXECUTE")), "STOP") << "RPN forms";
}

TEST(RoboChatMacros, DefinedInAnExecutedProgramStayDefinedAndCanBeRedefined)
{
	RoboChatCompiler c;
	RoboChatInterpreter in;
	EXPECT_EQ(summary(run_ok("MACRO, 1, FORWARD, MACRO, EXECUTE", c, in)), "") << "a definition runs nothing";
	EXPECT_TRUE(c.macro_defined(1));
	EXPECT_EQ(summary(run_ok("RUN_MACRO, 1, STOP, EXECUTE", c, in)), "FORWARD:3 STOP");
	EXPECT_EQ(summary(run_ok("MACRO, 1, SURFACE, MACRO, RUN_MACRO, 1, EXECUTE", c, in)), "SURFACE");
	// A call uses the definition in force when it was read.
	EXPECT_EQ(summary(run_ok("MACRO, 2, UP, MACRO, RUN_MACRO, 2, MACRO, 2, DOWN, MACRO, RUN_MACRO, 2, EXECUTE", c, in)),
		  "UP:3 DOWN:3");
	// Macros call macros.
	EXPECT_EQ(summary(run_ok("MACRO, 3, RUN_MACRO, 1, RUN_MACRO, 2, MACRO, RUN_MACRO, 3, EXECUTE", c, in)),
		  "SURFACE DOWN:3");
}

TEST(RoboChatMacros, UndefinedAndForgotten)
{
	EXPECT_ERROR("RUN_MACRO, 7, EXECUTE", 0, "RUN_MACRO", "not defined");
	RoboChatCompiler c;
	RoboChatInterpreter in;
	c.feed("MACRO");
	c.feed("4");
	c.feed("STOP");
	c.feed("MACRO");
	EXPECT_EQ(c.feed("RESET").kind, FeedResult::Reset);
	EXPECT_FALSE(c.macro_defined(4)) << "a reset program's macros are forgotten";
	for (const char *t : {"MACRO", "5", "STOP", "MACRO", "PLUS"})
		c.feed(t);
	EXPECT_FALSE(c.macro_defined(5)) << "so are a failed program's";
	EXPECT_EQ(c.feed("RUN_MACRO").kind, FeedResult::Accepted);
	c.feed("5");
	FeedResult r = c.feed("EXECUTE");
	ASSERT_EQ(r.kind, FeedResult::Error);
	EXPECT_NE(r.error.message.find("not defined"), std::string::npos);
}

TEST(RoboChatMacros, DefinitionErrors)
{
	EXPECT_ERROR("MACRO, STOP, MACRO", 0, "MACRO", "without its number");
	EXPECT_ERROR("MACRO, 1, STOP, EXECUTE", 0, "MACRO", "not closed");
	EXPECT_ERROR("RUN_MACRO, EXECUTE", 0, "RUN_MACRO", "without its macro number");
	EXPECT_ERROR("RUN_MACRO, VAR_A, 1, PLUS, EXECUTE", 0, "RUN_MACRO", "digits");
	EXPECT_ERROR("VAR_A, 1, EQUAL, IF, MACRO, 1, STOP, MACRO", 4, "MACRO", "cannot be the statement");
	EXPECT_ERROR("MACRO, 1, VAR_A, 1, EQUAL, IF, MACRO", 5, "IF", "no statement");
}

// ---- control flow ----

TEST(RoboChatControl, IfElse)
{
	const char *prog = "VAR_A, 0, EQUAL, IF, FORWARD, 2, ELSE, LEFT, 2, STOP, EXECUTE";
	RoboChatCompiler c;
	RoboChatInterpreter in;
	EXPECT_EQ(summary(run_ok(prog, c, in)), "FORWARD:6 STOP");
	in.set(Var::VarA, 1);
	EXPECT_EQ(summary(run_ok(prog, c, in)), "TURN_LEFT:6 STOP");
	EXPECT_EQ(summary(run_ok("VAR_A, 1, EQUAL, IF, SURFACE, STOP, EXECUTE", c, in)), "SURFACE STOP");
	EXPECT_EQ(summary(run_ok("VAR_A, 1, GREATER, IF, SURFACE, STOP, EXECUTE", c, in)), "STOP");
	EXPECT_EQ(summary(run_fresh("VAR_A, 0, LESS, IF, 2, DURATION, UP, EXECUTE")), "UP:3")
		<< "an assignment is a statement: the IF's body";
}

TEST(RoboChatControl, NestedIfElse)
{
	const char *prog = "VAR_A, 0, EQUAL, IF, VAR_B, 0, EQUAL, IF, FORWARD, ELSE, LEFT, ELSE, RIGHT, STOP, EXECUTE";
	const char *want[2][2] = {{"FORWARD:3 STOP", "TURN_LEFT:3 STOP"}, {"TURN_RIGHT:3 STOP", "TURN_RIGHT:3 STOP"}};
	for (int a = 0; a < 2; a++)
		for (int b = 0; b < 2; b++) {
			RoboChatCompiler c;
			RoboChatInterpreter in;
			in.set(Var::VarA, a);
			in.set(Var::VarB, b);
			EXPECT_EQ(summary(run_ok(prog, c, in)), want[a][b]) << a << " " << b;
		}
	// Without the outer ELSE, a dangling ELSE belongs to the nearest IF.
	RoboChatCompiler c;
	RoboChatInterpreter in;
	in.set(Var::VarA, 1);
	EXPECT_EQ(summary(run_ok("VAR_A, 0, EQUAL, IF, VAR_B, 0, EQUAL, IF, FORWARD, ELSE, LEFT, STOP, EXECUTE", c, in)),
		  "STOP");
}

TEST(RoboChatControl, RepeatIteratesTheNextStatement)
{
	EXPECT_EQ(summary(run_fresh("3, REPEAT, FORWARD, 2, STOP, EXECUTE")), "FORWARD:6 FORWARD:6 FORWARD:6 STOP");
	EXPECT_EQ(summary(run_fresh("0, REPEAT, FORWARD, STOP, EXECUTE")), "STOP");
	EXPECT_EQ(run_fresh("2, REPEAT, 3, REPEAT, LEFT, EXECUTE").size(), 6u) << "nested";
	EXPECT_EQ(summary(run_fresh("MACRO, 1, FORWARD, LEFT, MACRO, 2, REPEAT, RUN_MACRO, 1, EXECUTE")),
		  "FORWARD:3 TURN_LEFT:3 FORWARD:3 TURN_LEFT:3") << "a macro is a many-statement body";
	// The indexed iterator: a variable counts the iterations.
	EXPECT_EQ(summary(run_fresh("1, MACRO, VAR_A, 1, PLUS, VAR_A, MACRO, 4, REPEAT, RUN_MACRO, 1, "
				    "VAR_A, 4, EQUAL, IF, SURFACE, EXECUTE")),
		  "SURFACE");
	EXPECT_EQ(summary(run_fresh("2, REPEAT, VAR_A, 1, EQUAL, IF, UP, ELSE, DOWN, EXECUTE")), "DOWN:3 DOWN:3");
}

TEST(RoboChatControl, ResetMidProgramAndEmptyExecute)
{
	RoboChatCompiler c;
	RoboChatInterpreter in;
	c.feed("FORWARD");
	c.feed("9");
	EXPECT_EQ(c.tokens_so_far().size(), 2u);
	EXPECT_EQ(c.feed("RESET").kind, FeedResult::Reset);
	EXPECT_TRUE(c.tokens_so_far().empty());
	EXPECT_EQ(summary(run_ok("LEFT, EXECUTE", c, in)), "TURN_LEFT:3") << "nothing of FORWARD 9 is left";
	FeedResult r = c.feed("EXECUTE");
	EXPECT_EQ(r.kind, FeedResult::Executed) << "EXECUTE with nothing is an empty program, not an error";
	EXPECT_TRUE(r.program.code.empty());
	CommandRecorder rec;
	RoboChatError err;
	EXPECT_TRUE(in.run(r.program, rec, err));
	EXPECT_TRUE(rec.commands.empty());
	c.feed("STOP");
	r = c.feed("YES");
	EXPECT_EQ(r.kind, FeedResult::Answer);
	EXPECT_TRUE(r.answer);
	EXPECT_FALSE(c.feed("NO").answer);
	EXPECT_EQ(c.tokens_so_far().size(), 1u) << "answers are not part of the program";
	EXPECT_EQ(summary(run_ok("EXECUTE", c, in)), "STOP");
}

TEST(RoboChatControl, ProgramListingShowsTheProgramSoFar)
{
	Program prog;
	RoboChatError err;
	ASSERT_TRUE(robochat_compile(robochat_split("2, REPEAT, FORWARD, 3, EXECUTE"), prog, err)) << err.message;
	EXPECT_EQ(prog.listing(), "0: repeat 2 else jump 4\n1: DURATION := 3\n2: FORWARD\n3: loop -2\n");
	EXPECT_FALSE(robochat_compile(robochat_split("FORWARD, 3"), prog, err));
	EXPECT_EQ(err.position, 2);
	EXPECT_NE(err.message.find("no EXECUTE"), std::string::npos);
}

// ---- errors ----

TEST(RoboChatErrors, CompileErrorsHaveTheirTokenAndPosition)
{
	EXPECT_ERROR("FORWARD, BANANA", 1, "BANANA", "unknown token");
	EXPECT_ERROR("FORWARD, 3, PLUS", 2, "PLUS", "stack underflow");
	EXPECT_ERROR("VAR_A, 2, LESS, 3, PLUS", 4, "PLUS", "type mismatch");
	EXPECT_ERROR("3, IF", 1, "IF", "type mismatch");
	EXPECT_ERROR("VAR_A, 2, LESS, REPEAT", 3, "REPEAT", "type mismatch");
	EXPECT_ERROR("VAR_A, 2, LESS, FORWARD", 3, "FORWARD", "type mismatch");
	EXPECT_ERROR("VAR_A, 2, LESS, DURATION, STOP", 4, "STOP", "type mismatch");
	EXPECT_ERROR("IF, FORWARD", 0, "IF", "without its condition");
	EXPECT_ERROR("REPEAT, FORWARD", 0, "REPEAT", "without its count");
	EXPECT_ERROR("VAR_A, 1, EQUAL, IF, EXECUTE", 3, "IF", "without its statement");
	EXPECT_ERROR("STOP, 2, REPEAT, EXECUTE", 2, "REPEAT", "without its statement");
	EXPECT_ERROR("VAR_A, 2, VAR_B, REPEAT", 3, "REPEAT", "one operand");
	EXPECT_ERROR("FORWARD, ELSE", 1, "ELSE", "ELSE without IF");
	EXPECT_ERROR("STOP, 3, SURFACE", 2, "SURFACE", "nowhere to go");
	EXPECT_ERROR("VAR_A, 1, PLUS, 4, FORWARD", 4, "FORWARD", "two values");
	EXPECT_ERROR("1, PLUS, 2, 3, FORWARD", 1, "PLUS", "stack underflow");
	EXPECT_ERROR("1, VAR_A, 2, FORWARD", 3, "FORWARD", "operator is missing");
	EXPECT_ERROR("VAR_A, VAR_A, VAR_A, VAR_A, VAR_A, VAR_A, VAR_A, VAR_A, VAR_A, VAR_A, VAR_A, VAR_A, VAR_A, VAR_A, "
		     "VAR_A, VAR_A, VAR_A",
		     16, "VAR_A", "expression too long");
}

TEST(RoboChatErrors, ProgramTooLong)
{
	RoboChatParams p;
	p.max_instructions = 4;
	RoboChatError e = first_error("STOP, STOP, STOP, STOP, STOP, EXECUTE", nullptr, nullptr, nullptr, p);
	EXPECT_EQ(e.position, 5) << e.message; // the fifth STOP is emitted when EXECUTE completes it
	EXPECT_NE(e.message.find("too long"), std::string::npos);
	// Inlining: 10 x 10 x 11 > 1024.
	std::string m = "MACRO, 1, STOP, STOP, STOP, STOP, STOP, STOP, STOP, STOP, STOP, STOP, MACRO, MACRO, 2";
	for (int i = 0; i < 10; i++)
		m += ", RUN_MACRO, 1";
	m += ", MACRO, MACRO, 3";
	for (int i = 0; i < 10; i++)
		m += ", RUN_MACRO, 2";
	m += ", MACRO, RUN_MACRO, 3, RUN_MACRO, 3, EXECUTE";
	e = first_error(m);
	EXPECT_NE(e.message.find("too long"), std::string::npos) << e.message;
	EXPECT_EQ(e.token, "RUN_MACRO");
}

TEST(RoboChatErrors, RunTimeErrorsStopTheProgramBeforeTheRobotMoves)
{
	RoboChatInterpreter in;
	bool ran = false;
	size_t n = 99;
	RoboChatError e = first_error("FORWARD, VAR_A, 4, PLUS, VAR_B, DIVIDE, DURATION, FORWARD, EXECUTE", &in, &ran, &n);
	EXPECT_TRUE(ran);
	EXPECT_EQ(e.position, 5);
	EXPECT_EQ(e.token, "DIVIDE");
	EXPECT_NE(e.message.find("division by zero"), std::string::npos);
	EXPECT_EQ(n, 0u) << "the first FORWARD never reached the robot";
	EXPECT_EQ(in.get(Var::Duration), 1) << "and the variables are unchanged";

	e = first_error("VAR_A, 3, MINUS, DURATION, FORWARD, EXECUTE");
	EXPECT_EQ(e.position, 4);
	EXPECT_NE(e.message.find("DURATION -3"), std::string::npos) << e.message;
	e = first_error("1, 0, 1, REPEAT, STOP, EXECUTE");
	EXPECT_EQ(e.position, 3);
	EXPECT_NE(e.message.find("REPEAT count 101"), std::string::npos) << e.message;
	e = first_error("NPICTURE, 2, 0, 0, EXECUTE");
	EXPECT_NE(e.message.find("count 200"), std::string::npos) << e.message;
	e = first_error("VAR_A, 9, 9, 9, 9, 9, 9, PLUS, 9, 9, 9, 9, 9, 9, TIMES, VAR_A, EXECUTE");
	EXPECT_EQ(e.position, 14);
	EXPECT_NE(e.message.find("out of range"), std::string::npos) << e.message;
	RoboChatInterpreter big;
	big.set(Var::VarA, INT64_MAX);
	e = first_error("VAR_A, 1, PLUS, VAR_A, EXECUTE", &big);
	EXPECT_EQ(e.token, "PLUS");
	EXPECT_NE(e.message.find("out of range"), std::string::npos) << e.message;
}

TEST(RoboChatErrors, StepLimitBoundsEveryRun)
{
	uint64_t steps = 0;
	Program prog;
	RoboChatError err;
	ASSERT_TRUE(robochat_compile(robochat_split("8, 1, REPEAT, 8, 1, REPEAT, 8, 1, REPEAT, STOP, EXECUTE"),
				     prog, err)) << err.message;
	RoboChatInterpreter in;
	CommandRecorder rec;
	EXPECT_FALSE(in.run(prog, rec, err, &steps));
	EXPECT_NE(err.message.find("step limit"), std::string::npos) << err.message;
	EXPECT_EQ(steps, RoboChatParams{}.max_steps + 1);
	EXPECT_TRUE(rec.commands.empty());
}

TEST(RoboChatErrors, HandMadeMalformedProgramsAreErrorsNotCrashes)
{
	RoboChatInterpreter in;
	CommandRecorder rec;
	RoboChatError err;
	Program p;
	p.code.resize(1);
	p.code[0].kind = Instr::Jump;
	p.code[0].offset = 5;
	EXPECT_FALSE(in.run(p, rec, err));
	p.code[0].kind = Instr::LoopEnd;
	EXPECT_FALSE(in.run(p, rec, err));
	p.code[0].kind = Instr::Assign;
	p.code[0].expr.clear();
	EXPECT_FALSE(in.run(p, rec, err));
	p.code[0].kind = Instr::Jump;
	p.code[0].offset = 0; // a jump to itself: the step limit ends it
	EXPECT_FALSE(in.run(p, rec, err));
	EXPECT_NE(err.message.find("step limit"), std::string::npos);
}

// ---- fuzz ----

TEST(RoboChatFuzz, RandomTokenSequencesNeverCrashAndAlwaysEnd)
{
	std::vector<std::string> vocab = {"0", "1", "2", "3", "4", "5", "6", "7", "8", "9", "BANANA"};
	for (const char *n : {"PLUS", "MINUS", "TIMES", "DIVIDE", "LESS", "GREATER", "EQUAL", "DURATION", "SPEED",
			      "DEPTH", "HEADING", "VAR_A", "VAR_B", "IF", "ELSE", "REPEAT", "MACRO", "RUN_MACRO",
			      "EXECUTE", "EXECUTE", "EXECUTE", "RESET", "YES", "NO", "FORWARD", "LEFT", "STOP",
			      "NPICTURE", "SURFACE", "MOVIE", "REPEAT", "RUN_MACRO", "MACRO"})
		vocab.push_back(n);
	std::mt19937 rng(20261212);
	RoboChatCompiler c;
	RoboChatInterpreter in;
	const RoboChatParams p;
	int executed = 0, ran_ok = 0, compile_errors = 0, run_errors = 0;
	for (int seq = 0; seq < 10000; seq++) {
		int len = 1 + int(rng() % 40);
		for (int i = 0; i < len; i++) {
			const std::string &t = vocab[rng() % vocab.size()];
			size_t before = c.tokens_so_far().size();
			FeedResult r = c.feed(t);
			switch (r.kind) {
			case FeedResult::Error:
				compile_errors++;
				ASSERT_GE(r.error.position, 0) << t;
				ASSERT_LE(r.error.position, int(before)) << t;
				ASSERT_FALSE(r.error.message.empty());
				ASSERT_TRUE(c.tokens_so_far().empty());
				break;
			case FeedResult::Executed: {
				executed++;
				ASSERT_LE(r.program.code.size(), p.max_instructions);
				CommandRecorder rec;
				RoboChatError err;
				uint64_t steps = 0;
				if (in.run(r.program, rec, err, &steps)) {
					ran_ok++;
				} else {
					run_errors++;
					ASSERT_FALSE(err.message.empty());
					ASSERT_TRUE(rec.commands.empty());
				}
				ASSERT_LE(steps, p.max_steps + 1);
				ASSERT_LE(rec.commands.size(), p.max_steps);
				break;
			}
			default:
				break;
			}
		}
	}
	// The sequences reach every outcome (a fuzz test that only ever fails tests little).
	EXPECT_GT(executed, 100);
	EXPECT_GT(ran_ok, 50);
	EXPECT_GT(compile_errors, 1000);
	std::cout << "executed " << executed << " (ok " << ran_ok << ", run errors " << run_errors
		  << "), compile errors " << compile_errors << "\n";
}
