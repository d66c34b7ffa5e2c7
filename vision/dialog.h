// SPDX-License-Identifier: Apache-2.0
//
// The risk-uncertainty dialog (thesis ch. 6, §8.2; docs/dialog.md): what a diver's program was
// most probably meant to be, what each likely program would cost, and whether to ask before
// running it.
//
//   DialogEngine   one decision: the tokens as read, with what the reader saw of each (soft
//                  observations), through the HMM's N best (vision/hmm.h) that the RoboChat
//                  grammar accepts, each simulated and assessed (vision/task_sim.h), into the
//                  decision function (vision/decision.h).
//   DialogSession  the conversation with the diver, one token at a time: the program being
//                  entered, the decision at EXECUTE, the confirmation asked on the display and
//                  answered with the YES / NO cards, and STOP / RESET while a program runs.
//
// Both are pure: no I/O, no clock, no randomness; the same tokens give the same decisions.
#ifndef DB_VISION_DIALOG_H
#define DB_VISION_DIALOG_H

#include <memory>
#include <string>
#include <vector>

#include "decision.h"
#include "hmm.h"
#include "input_model.h"
#include "mission.h"
#include "robochat.h"
#include "task_sim.h"

namespace db::vision {

struct DialogParams {
	// tunable: alternatives the HMM proposes (each is compiled and simulated: ~20 us each for
	// Table 8.2's program); the search examines at most nbest.max_paths alignments.
	NBestParams nbest;
	RoboChatParams robochat;
	DialogCostConfig cost; // [tasksim], [assessor.*], [decision] of config/dialog.ini
	DialogParams() { nbest.n = 20; }
};

// One decision, with everything that went into it (for the console, the study and the figures).
struct DialogOutcome {
	std::vector<std::string> read;  // the tokens as read, canonical, up to and including EXECUTE
	std::vector<Candidate> candidates; // the programs it may have been, likeliest first
	int observed = -1;              // the program as read among them; -1: it cannot be compiled
	Decision decision;
	NBestResult nbest;              // the search's own numbers (hypotheses moved into candidates)
	// The chosen candidate, or nullptr (none can run).
	const Candidate *chosen() const
	{
		return decision.chosen >= 0 ? &candidates[(size_t)decision.chosen] : nullptr;
	}
};

class DialogEngine {
public:
	// hmm: the language and input model (hmm_train_from_corpus); copied.
	DialogEngine(const Hmm &hmm, const DialogParams &p = {});
	~DialogEngine();
	DialogEngine(const DialogEngine &) = delete;
	DialogEngine &operator=(const DialogEngine &) = delete;

	// Decide on a program as read.  read: its tokens up to and including EXECUTE (any spelling
	// robochat_lex accepts); obs: what the reader saw at each (same length; empty: each token a
	// hard observation).  read_program: the program as the session's compiler made it (its
	// macros); nullptr: compiled here.  start: what the robot already did (tuned tracker, GPS fix,
	// the shared variables).  Returns 0, or -EINVAL / -ENOENT / -E2BIG with err (hmm.h's codes:
	// sizes differ, an unknown token, too long); on error out holds no decision.
	int evaluate(const std::vector<std::string> &read, const std::vector<SoftObservation> &obs,
		     DialogOutcome &out, std::string &err, const Program *read_program = nullptr,
		     const TaskStart &start = {});

	const DialogParams &params() const;
	const Hmm &hmm() const;

private:
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

// ---- the conversation ----

enum class DialogEventKind {
	None,      // nothing to do (a NO or YES with nothing to answer, a token ignored while running)
	Token,     // the token joined the program being entered
	Error,     // the program being entered had an error and was discarded (say what and where)
	Reset,     // RESET discarded the program being entered, or the one awaiting confirmation
	Confirm,   // EXECUTE: the decision asks the diver to confirm (say: the question)
	Run,       // run `commands` now (EXECUTE that needs no confirmation, or YES)
	Discarded, // NO: the program awaiting confirmation is dropped
	Stop,      // STOP or RESET while a program runs: interrupt the executive
};
const char *to_string(DialogEventKind k);

struct DialogEvent {
	DialogEventKind kind = DialogEventKind::None;
	// For the display: the control stack's OLED and console (DIVEBUDDY_OPERATOR_TEXT, at most
	// kSayTextMax characters) and the vision stack's console (any length, several lines).
	SayKind say_kind = SayKind::Info;
	std::string say;
	std::string console;
	// Run: what to run, in order, and the program's tokens (the executive's progress and the
	// mission folder's metadata).
	std::vector<Command> commands;
	std::vector<std::string> tokens;
	// Confirm and Run after EXECUTE: the decision.
	std::shared_ptr<const DialogOutcome> outcome;
};

class DialogSession {
public:
	// engine and input must outlive the session.  input: how a token's reading becomes a soft
	// observation (MarkerInput::observe for cards); nullptr: every token is a hard observation.
	DialogSession(DialogEngine &engine, const MarkerInput *input);
	~DialogSession();
	DialogSession(const DialogSession &) = delete;
	DialogSession &operator=(const DialogSession &) = delete;

	// One token the debouncer accepted, with its reading's quality (0..1).
	DialogEvent feed(const std::string &token, double quality = 1);
	// The executive's state, so that STOP and RESET interrupt it and other cards wait.
	void set_running(bool running) { running_ = running; }
	bool running() const { return running_; }
	bool awaiting_answer() const;
	// What the robot already did (a tuned tracker, a GPS fix) for the next decisions.
	void set_start(bool tuned, bool gps_fixed);
	// The program being entered, as read (for the display).
	const std::vector<std::string> &entered() const;

private:
	struct Impl;
	std::unique_ptr<Impl> impl_;
	bool running_ = false;
};

} // namespace db::vision

#endif
