// SPDX-License-Identifier: Apache-2.0
//
// RoboChat (thesis §3.2.1, docs/robochat.md): the lexer from token names to token kinds, the
// one-pass compiler that takes a diver's tokens one at a time, and the interpreter that runs a
// compiled program against the robot's actions.
//
// Everything here is pure: no I/O, no clock, no randomness; the same tokens give the same program
// and the same commands.  Everything is bounded (params below): a program can never hang, recurse
// or grow without limit, and no input crashes: every problem is a RoboChatError.
#ifndef DB_VISION_ROBOCHAT_H
#define DB_VISION_ROBOCHAT_H

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace db::vision {

// Every problem, at compile or run time.  position is the token's index in the program being
// entered (0 = the first token after the last EXECUTE, RESET or error), token its name as fed.
struct RoboChatError {
	int position = -1;
	std::string token;
	std::string message;
};

// ---- lexer ----

enum class TokenKind {
	Digit,      // 0..9
	Operator,   // PLUS MINUS TIMES DIVIDE LESS GREATER EQUAL
	Variable,   // DURATION SPEED DEPTH HEADING VAR_A VAR_B
	Action,     // a robot command
	If, Else, Repeat, Macro, RunMacro,
	Execute, Reset,
	Yes, No,    // the dialog's answers; not part of a program
};

enum class Op { Plus, Minus, Times, Divide, Less, Greater, Equal };
enum class Var { Duration, Speed, Depth, Heading, VarA, VarB, Count_ }; // Count_: number of vars
enum class Action {
	Forward, Backward, TurnLeft, TurnRight, Up, Down, Hover, Surface, Stop, FollowDiver,
	TakePicture, GaitSwim, GaitWalk, NPicture, RecordVideo, GpsFix, GpsBearing, TuneTracker,
	SwimCircle, PowerCycle,
};
const char *to_string(Action a);
const char *to_string(Var v);

// What a command's number means (docs/robochat.md "Commands").
enum class ParamKind { None, Duration, Count };
ParamKind param_kind(Action a);

struct Token {
	TokenKind kind = TokenKind::Digit;
	int digit = 0;            // Digit
	Op op = Op::Plus;         // Operator
	Var var = Var::Duration;  // Variable
	Action action = Action::Stop; // Action
};

// A token name (tokens.ini's, or a thesis alias, upper or lower case, spaces as underscores) to
// its token; false for an unknown name.
bool robochat_lex(const std::string &name, Token &out);

// A program written out: its token names as written (robochat_lex or Vocabulary::canonical give
// their meaning).  With a comma anywhere it is split at commas only, so the thesis's tables read
// as printed ("FORWARD, TURN LEFT, 3": "TURN LEFT" is one name); otherwise at blanks.
std::vector<std::string> robochat_split(const std::string &text);
// Token names with one space between them.
std::string robochat_join(const std::vector<std::string> &tokens);

// One row of the alias table (the thesis's names, Tables 8.1-8.5, for tokens.ini's).
struct RoboChatAlias {
	const char *alias;
	const char *canonical;
};
const std::vector<RoboChatAlias> &robochat_aliases();

// ---- program form ----

// An expression in reverse Polish order, evaluated at run time (variables change as it runs).
struct ExprItem {
	enum Kind { Literal, Load, Binop } kind = Literal;
	int64_t value = 0;
	Var var = Var::Duration;
	Op op = Op::Plus;
	int position = -1; // of the operator, for division by zero and overflow
};
using Expr = std::vector<ExprItem>;

struct Instr {
	enum Kind {
		Assign,      // var := expr (var == Var::Count_: NPICTURE's count, not a token variable)
		Command,     // run action with the shared variables as they are now
		JumpIfFalse, // if !expr: pc += offset
		Jump,        // pc += offset
		LoopBegin,   // push expr as a count (0..max_repeat); if 0: pc += offset (past LoopEnd)
		LoopEnd,     // count--; if still > 0: pc += offset (back to the body's start), else pop
	} kind = Command;
	Var var = Var::Duration;
	Action action = Action::Stop;
	Expr expr;
	int offset = 0;    // relative, so a macro's code is inlined by copying it
	int position = -1; // the token that made it
	std::string token;
};

struct Program {
	std::vector<Instr> code;
	std::string listing() const; // one line per instruction, for the dialog and for tests
};

struct RoboChatParams {
	double duration_unit_s = 3;     // tunable: seconds per unit of DURATION (thesis §8.2.5: 6 x 3 = 18 s)
	size_t max_instructions = 1024; // tunable: a longer program (macros inlined) is an error
	size_t max_stack = 16;          // tunable: operands waiting in one expression
	int max_digits = 6;             // tunable: digits in one number
	int64_t max_value = 1000000000; // tunable: |any value|; beyond is an overflow error
	int64_t max_repeat = 100;       // tunable: the largest REPEAT count
	uint64_t max_steps = 100000;    // tunable: instructions one run may execute
	int64_t max_duration_units = 200; // tunable: the largest DURATION a command accepts (10 min)
	int64_t max_count = 100;        // tunable: the largest NPICTURE count
	// The shared variables' values before anything sets them.
	int64_t initial[int(Var::Count_)] = {1, 1, 0, 0, 0, 0}; // DURATION 1 unit, SPEED 1
	int64_t initial_count = 1;
};

// ---- compiler ----

struct FeedResult {
	enum Kind {
		Accepted, // the token is part of the program so far
		Executed, // EXECUTE completed a program: it is in `program` (possibly empty)
		Reset,    // RESET discarded the program so far
		Answer,   // YES or NO (answer true/false): for the dialog, the program is unchanged
		Error,    // `error`; the program so far is discarded (as by RESET)
	} kind = Accepted;
	Program program;
	bool answer = false;
	RoboChatError error;
};

// One-pass compiler: tokens in, instructions out, one token at a time.  Macros live here: a macro
// defined in a program that EXECUTE completed stays defined until the compiler is destroyed or
// defined again; one defined in a program that was reset or failed is forgotten.
class RoboChatCompiler {
public:
	explicit RoboChatCompiler(const RoboChatParams &p = {});
	~RoboChatCompiler();
	RoboChatCompiler(const RoboChatCompiler &) = delete;
	RoboChatCompiler &operator=(const RoboChatCompiler &) = delete;

	FeedResult feed(const std::string &token);
	// Discard the program so far (what RESET does); macros of earlier programs are kept.
	void reset();
	// The tokens of the program so far, as fed (for the dialog's display).
	const std::vector<std::string> &tokens_so_far() const;
	bool macro_defined(int number) const;

private:
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

// Compile a whole sequence: tokens up to and including the first EXECUTE.  false with err on an
// error, or when the sequence ends without EXECUTE (err.position = the token count).
bool robochat_compile(const std::vector<std::string> &tokens, Program &out, RoboChatError &err,
		      const RoboChatParams &p = {});

// ---- interpreter ----

// One robot command with its parameters as the program had them when it ran.
struct Command {
	Action action = Action::Stop;
	double duration_s = 0; // DURATION x duration_unit_s; 0 for untimed commands
	int64_t speed = 0;     // SPEED, DEPTH (m), HEADING (deg): the shared variables, all commands
	int64_t depth_m = 0;
	int64_t heading_deg = 0;
	int64_t count = 0;     // NPICTURE's pictures; 0 for others
	int position = -1;     // the command's token
};

struct RobotActions {
	virtual ~RobotActions() = default;
	virtual void command(const Command &c) = 0;
};

// Runs programs; the shared variables keep their values from one program to the next (thesis:
// "after a parameter has been set once, all subsequent commands ... acknowledge the previous
// value").
class RoboChatInterpreter {
public:
	explicit RoboChatInterpreter(const RoboChatParams &p = {});
	// Run prog.  It is first run without the robot: a program that would fail (division by zero,
	// a bad count, too many steps) fails before any command reaches `robot`, and the variables are
	// unchanged.  Returns false with err then.  steps (optional) = instructions executed.
	bool run(const Program &prog, RobotActions &robot, RoboChatError &err, uint64_t *steps = nullptr);
	int64_t get(Var v) const { return vars_[int(v)]; }
	void set(Var v, int64_t value) { vars_[int(v)] = value; }

private:
	bool exec(const Program &prog, RobotActions *robot, int64_t *vars, int64_t &count,
		  RoboChatError &err, uint64_t &steps) const;
	RoboChatParams p_;
	int64_t vars_[int(Var::Count_)];
	int64_t count_;
};

// A RobotActions that collects the commands (tests, the dialog's preview).
struct CommandRecorder : RobotActions {
	std::vector<Command> commands;
	void command(const Command &c) override { commands.push_back(c); }
};

} // namespace db::vision

#endif
