// SPDX-License-Identifier: Apache-2.0
//
// The thesis's user study of confirmations (§8.2.2-8.2.5, docs/user-study.md), simulated: users
// enter Table 8.3's three programs three times each through an error-prone input, the dialog
// engine (vision/dialog.h) decides on every program that compiles, and the users follow the
// study's rules until the system's answer is the one they were told to expect.  The same users
// are also measured without the dialog (one entry, only inconsistent programs redone) on the same
// random draws, so that the dialog's cost in time and its benefit in errors caught are known
// exactly.
//
//   study_prepare   the input model and its HMM, trained on the corpus (about 1 s)
//   study_run       every user, program and run: the entries and the trials
//   study_measure   the measures (EFR, false confirmations, time overhead, ...) over any subset
//   study_main      the divebuddy-study program (vision/study/study_main.cpp is only its main)
//
// Deterministic: every random draw comes from a generator seeded by StudyParams::seed and the
// (user, program, run) of the trial, so a trial's draws do not depend on which other trials run.
// No clock is read (times are the user model's, in simulated seconds).  Errors are 0 or a negative
// errno with err saying what: -EINVAL a bad parameter, -EIO a file that cannot be read or written,
// -ENOENT a program token the input cannot express.
#ifndef DB_VISION_USER_STUDY_H
#define DB_VISION_USER_STUDY_H

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "dialog.h"
#include "hmm.h"
#include "input_model.h"

namespace db::vision {

enum class StudyInput { Sector, Marker };
const char *to_string(StudyInput i);

// One program of the study (Table 8.3) and what the users were told to expect of it.
struct StudyProgram {
	std::vector<std::string> tokens; // canonical, up to and including EXECUTE
	// The thesis's "Confirm?" column.  false: a confirmation means the program was entered
	// wrong, the user redoes it; true: the user reads the assessor values shown and redoes the
	// program if one exceeds the correct program's by more than StudyUserParams::redo_margin,
	// else YES.
	bool expect_confirm = false;
};
// Table 8.3, canonical names (PICTURE = TAKE_PICTURE, MOVIE = RECORD_VIDEO, FOLLOW = FOLLOW_DIVER).
std::vector<StudyProgram> study_table83();

// The user model.  Each user's own values are drawn once from the ranges (uniform); per-stroke
// values jitter around them.  docs/user-study.md gives each one's source or reasoning.
struct StudyUserParams {
	// ---- the sector (mouse-stroke) input ----
	double sigma_min_deg = 2, sigma_max_deg = 5; // tunable: a user's angular noise, 1 s.d.
	double stroke_min_s = 1.5, stroke_max_s = 3; // tunable: a user's mean time per stroke
	// ---- the marker (card) input ----
	// tunable: a user's slip rates are MarkerInputParams' (p_neighbour, p_other, p_omit,
	// p_insert) times a factor drawn in [slip_scale_min, slip_scale_max]
	double slip_scale_min = 0.5, slip_scale_max = 2;
	double card_min_s = 2.5, card_max_s = 5; // tunable: a user's mean time per card (flipbook)
	double quality_min = 0.7, quality_max = 1; // tunable: each card's read quality, uniform
	// ---- both ----
	// tunable: a user's omission and insertion probability per token (the sector input; for
	// cards, the marker params scaled as above)
	double p_omit_min = 0.005, p_omit_max = 0.02;
	double p_insert_min = 0.005, p_insert_max = 0.02;
	double dup_fraction = 0.5; // tunable: an insertion repeats the token meant (else any token)
	// tunable: a token's time is the user's mean x (1 + this x N(0,1)), at least a fifth of it
	double token_jitter = 0.25;
	double start_s = 4;	 // tunable: before each entry: looking at the program sheet
	double error_read_s = 3; // tunable: reading "inconsistent program" before redoing
	// tunable: reading a confirmation (programs 1 and 3) and deciding to redo
	double confirm_read_s = 4;
	// tunable: program 2: comparing the assessor values shown with the expected ones
	double assessor_read_s = 10;
	double answer_s = 2;	   // tunable: giving YES (one more stroke or card)
	double redo_margin = 0.10; // the thesis: redo when a value exceeds the expected by 10 %
	int max_attempts = 6;	   // tunable: entries per trial at most (a trial always ends)
};

struct StudyParams {
	int users = 10; // the thesis's 10
	int runs = 3;	// each program entered 3 times
	uint64_t seed = 1;
	StudyInput input = StudyInput::Sector;
	std::vector<StudyProgram> programs = study_table83();
	StudyUserParams user;
	SectorGestureParams sector; // the reader's and the HMM's model of strokes (its sigma_deg is
				    // the model's, not the users'; read_sigma_deg the reader's)
	MarkerInputParams marker;   // card_order empty: config/tokens.ini's AprilTag flipbook
	std::string tokens_path = "config/tokens.ini"; // for the flipbook order
	DialogParams dialog;
	CorpusTrainParams train;
};

// The dialog's models for one input, trained once (study_prepare) and shared by runs.
struct StudyModel {
	StudyInput input = StudyInput::Sector;
	SectorGestureParams sector;
	std::unique_ptr<MarkerInput> marker; // Marker only
	Hmm hmm;
	TrainReport report;
};

// Train the HMM for p.input on corpus_path (config/robochat-corpus.txt).  -EIO / -EINVAL with err.
int study_prepare(const StudyParams &p, const std::string &corpus_path, StudyModel &out,
		  std::string &err);

// One simulated user, as drawn.
struct StudyUser {
	int id = 0;
	double sigma_deg = 0;  // Sector
	double slip_scale = 1; // Marker
	double token_s = 0;    // mean time per stroke or card
	double p_omit = 0, p_insert = 0;
};

// Outcome of one entry.
enum class EntryOutcome {
	Inconsistent, // did not compile: the user was told and redid it
	Executed,     // no confirmation: the program as read ran (the trial's last entry)
	Redo,	      // confirmed, the user redid the program
	Yes,	// confirmed, the user answered YES: the program as read ran (the trial's last)
	Capped, // the last allowed entry ended without a program run (inconsistent or redo)
};
const char *to_string(EntryOutcome o);

// One attempt at one program.
struct StudyEntry {
	int user = 0, program = 0, run = 0, attempt = 0; // all from 0
	std::vector<std::string> intended, read;	 // canonical, up to and including EXECUTE
	int substitutions = 0, omissions = 0, insertions = 0; // the user's slips in this entry
	bool error = false;				      // read != intended
	bool compiled = false;				      // robochat_compile accepted read
	bool confirmed = false;				      // the dialog asked (compiled only)
	bool chose_read = true; // the dialog's chosen was the program as read
	std::vector<std::string>
	    chosen;		       // the dialog's chosen program (compiled only; may be empty)
	std::string summary;	       // the decision's one-line summary
	std::string reasons;	       // "token: why; ..." (the decision's reasons)
	double tau = 0, read_cost = 0; // the decision's threshold and the read program's C
	EntryOutcome outcome = EntryOutcome::Executed;
	bool in_baseline = false; // also part of the no-dialog trial (the entries up to the first
				  // that compiled)
	double entry_s = 0;	  // strokes or cards, and the look at the program sheet before
	double response_s = 0;	  // after it: reading the error, the confirmation, answering YES
	int slips() const { return substitutions + omissions + insertions; }
};

// One trial: a user's run of a program, from the first entry to a program run (or the cap).
struct StudyTrial {
	int user = 0, program = 0, run = 0;
	int first_entry = 0, entries = 0; // into StudyResult::entries
	int attempts = 0, confirmations = 0;
	bool capped = false;	  // no program ran within max_attempts
	bool final_error = false; // the program that ran is not the one intended
	double time_s = 0;	  // with the dialog
	// Without the dialog: the same entries up to the first that compiled, which runs.
	int baseline_attempts = 0;
	bool baseline_capped = false, baseline_final_error = false;
	double baseline_time_s = 0;
};

struct StudyResult {
	StudyInput input = StudyInput::Sector;
	uint64_t seed = 0;
	std::vector<StudyUser> users;
	std::vector<StudyProgram> programs;
	std::vector<StudyTrial> trials;	 // user-major, then program, then run
	std::vector<StudyEntry> entries; // in trial order
	// The worked error's decision (§8.2.5) under this run's model, for Fig. 6.4: strokes at the
	// sectors' centres, or cards read at quality 0.9 (empty candidates if the input cannot
	// express it).
	DialogOutcome worked_error;
};

// Run the study.  model: study_prepare's for p.input.  -EINVAL with err for bad params (users or
// runs < 1, a range with min > max, a probability outside [0, 1), max_attempts < 1, no programs,
// a program that does not compile), -ENOENT for a program token the input cannot express.
int study_run(const StudyParams &p, const StudyModel &model, StudyResult &out, std::string &err);

// ---- measures ----

// Counts and times over a set of trials and their entries.  Definitions (docs/user-study.md):
struct StudyMeasures {
	int trials = 0;
	int entries = 0;	     // attempts
	int confirmations = 0;	     // entries the dialog asked about
	int errors = 0;		     // erroneous entries: read != intended
	int errors_inconsistent = 0; // ... that did not compile (the grammar caught them)
	int errors_reached = 0;	     // ... that compiled: the dialog decided on them
	int errors_confirmed = 0;    // ... of those, confirmed
	int errors_executed = 0; // ... of those, run without a confirmation (the dangerous ones)
	int errors_accepted = 0; // ... confirmed, and the user answered YES (program 2's rule)
	int correct = 0;	 // entries read as intended
	// ... of programs that expect no confirmation (1 and 3)
	int correct_no_confirm_expected = 0;
	int false_confirmations = 0;  // ... of those, confirmed anyway
	int missed_confirmations = 0; // correct entries of programs expecting one, not confirmed
	int slips = 0;		      // the users' slips (substitutions + omissions + insertions)
	int trials_capped = 0, trials_final_error = 0;
	int baseline_entries = 0, baseline_capped = 0, baseline_final_error = 0;
	double time_s = 0, baseline_time_s = 0;			 // sums over the trials
	double trial_time_mean_s = 0, trial_time_sd_s = 0;	 // with the dialog, per trial
	double baseline_time_mean_s = 0, baseline_time_sd_s = 0; // without it
	double attempts_mean = 0, attempts_sd = 0;		 // per trial
	// errors_confirmed / errors_reached (1 when no error reached the dialog)
	double efr() const;
	// errors_confirmed / errors: inconsistent programs counted as errors the dialog did not
	// confirm (1 when there is no error)
	double efr_all_errors() const;
	// The thesis's formula read literally: all confirmations / all erroneous entries (0 when
	// there is no error).
	double efr_thesis_ratio() const;
	// false_confirmations / correct_no_confirm_expected (0 when there are none)
	double false_confirm_rate() const;
	// time_s / baseline_time_s - 1
	double time_overhead() const;
	// errors / entries
	double error_rate() const;
};

// Over the trials of `user` (-1: all) and `program` (-1: all); entries are the trials' own.
StudyMeasures study_measure(const StudyResult &r, int user = -1, int program = -1);
// The same over hand-built records: trials index entries through first_entry / entries;
// expect_confirm[program] says which programs expect a confirmation.
StudyMeasures study_measure(const std::vector<StudyTrial> &trials,
			    const std::vector<StudyEntry> &entries,
			    const std::vector<bool> &expect_confirm, int user = -1,
			    int program = -1);

// Mistakes against program length (Fig. 8.12): per intended length, the entries and their slips.
struct StudyLengthPoint {
	int length = 0; // tokens meant, EXECUTE included
	int entries = 0;
	int erroneous = 0; // entries with read != intended
	double slips_mean = 0, slips_sd = 0;
	double slips_per_token = 0;
};
std::vector<StudyLengthPoint> study_mistakes_by_length(const std::vector<StudyEntry> &entries);

// Mean and sample s.d. (0 for fewer than two values).
void study_mean_sd(const std::vector<double> &v, double &mean, double &sd);

// ---- output ----

// Every entry, one CSV row (header first): user, program, run, attempt, intended, read, slips,
// error, compiled, confirmed, chosen, outcome, baseline, reasons, entry_s, response_s, time_s.
// -EIO with err.
int study_write_csv(const StudyResult &r, const std::string &path, std::string &err);
// The measures overall, per program and per user, and the parameters, as one JSON object.
std::string study_summary_json(const StudyResult &r, const StudyParams &p);
// A few lines like the thesis's figures, in numbers.
std::string study_summary_text(const StudyResult &r);

// ---- the program ----

struct StudyCli {
	int users = 10, runs = 3;
	uint64_t seed = 1;
	StudyInput input = StudyInput::Sector;
	double sigma_min_deg = 2, sigma_max_deg = 5;
	double quality_min = 0.7, quality_max = 1;
	std::string out_dir; // empty: only the summary on stdout
	std::string corpus = "config/robochat-corpus.txt";
	// Loaded if it exists; when given (--dialog-config), it must.
	std::string dialog_config = "config/dialog.ini";
	bool dialog_config_given = false;
	bool help = false;
};
// Parse argv.  0, or -EINVAL with err naming the flag and how to fix it.
int study_parse_args(int argc, char **argv, StudyCli &out, std::string &err);
const char *study_usage();
// divebuddy-study: 0 done, 1 a file cannot be read or written, 2 a usage error (message on
// stderr).  Output on stdout.
int study_main(int argc, char **argv);

} // namespace db::vision

#endif
