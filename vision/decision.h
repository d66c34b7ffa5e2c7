// SPDX-License-Identifier: Apache-2.0
//
// The dialog's decision function (thesis §6.2.3, eqs. 6.5-6.6; docs/dialog-cost.md): given the
// programs the diver may have meant, each with its likelihood and simulated cost, which one to
// run and whether to ask the diver to confirm it first, and why, in terms of the tokens.
//
//   chosen  = argmax over candidates of likelihood / C   (eq. 6.6, read as likelihood over cost)
//   tau     = the mean C of the likely candidates (likelihood >= likely_fraction x the best's)
//   confirm = C(chosen) > tau, or an assessor of the chosen is above its absolute limit (or C is
//             above cost_limit), or a prerequisite is missing, or the chosen is not what was read.
//
// Pure: no I/O, no clock; the same input gives the same decision.
#ifndef DB_VISION_DECISION_H
#define DB_VISION_DECISION_H

#include <string>
#include <vector>

#include "robochat.h"
#include "task_sim.h"

namespace db::vision {

// One program the diver may have meant.
struct Candidate {
	std::vector<std::string> tokens; // as fed to the compiler, up to and including EXECUTE
	Program program;
	double likelihood = 1;           // posterior, normalised over the candidates
	TaskCost cost;                   // TaskSimulator::simulate(program); !cost.ok: cannot run, never chosen
};

struct DecisionParams {
	double likely_fraction = 0.1; // tunable: "likely" = likelihood >= this x the best's (0..1]
	// tunable: the chosen is costlier than tau only beyond tau x (1 + this): a likely program a few
	// per cent dearer than its likely alternatives is no risk worth a question (the simulated
	// user study, docs/user-study.md); 0 is the thesis's rule as written
	double tau_margin = 0.1;
	double cost_floor = 0.01;     // tunable: C below this counts as this in likelihood / C
	double cost_limit = -1;       // tunable: C above this is costly whatever the certainty; < 0: none
	double reason_share = 0.15;   // tunable: a limit's reasons name commands causing >= this share of it
	int reason_tokens = 4;        // tunable: ... at most this many per limit
	bool confirm_if_differs = true; // confirm when the chosen is not the program as read
};

// One reason to confirm, grounded in a token of the program as read (or of the chosen, when the
// read one is not among the candidates).  position -1: the program as a whole.
struct Reason {
	int position = -1;
	std::string token; // the command and its number as read, e.g. "FORWARD 9"
	std::string why;   // e.g. "16.2 m of the 43.1 m total distance (limit 40 m)"
};

// Where a candidate falls in the Safety-Likelihood plane (Fig. 6.4).  The shaded corners are
// Execute (likely and safe) and Discard (unlikely and unsafe); the rest is the confirmation space.
enum class SlRegion { Execute, Confirm, Discard };
const char *to_string(SlRegion r);

struct SlPoint {
	int candidate = -1;
	double likelihood = 0; // x
	double safety = 0;     // y = 1 / (1 + C); 0 for a program that cannot run
	double cost = 0;       // C
	double score = 0;      // likelihood / max(C, cost_floor): eq. 6.6's argument
	bool likely = false;   // likelihood >= likely_fraction x the best's
	bool safe = false;     // C <= tau, no limit exceeded, no prerequisite missing
	SlRegion region = SlRegion::Confirm;
};

struct Decision {
	int chosen = -1;     // index into the candidates; -1 when none can run
	double tau = 0;      // the threshold: mean C of the likely candidates
	bool confirm = true;
	std::vector<Reason> reasons; // most important first: missing prerequisites (the chosen's, then
				     // the read one's), differences from what was read, limits (the
				     // chosen's, then the read one's, "as read: "), tau; empty unless confirm
	std::string summary; // at most kDecisionSummaryMax printable ASCII characters (the OLED), e.g.
			     // "CONFIRM? FOLLOW no TUNETRACKER"
	std::string detail;  // several lines, for the console
	std::vector<SlPoint> plane; // one per candidate, in their order
};

constexpr size_t kDecisionSummaryMax = 50; // DIVEBUDDY_OPERATOR_TEXT's text (vision/mission.h)

// Decide.  observed: the index of the program as read among the candidates, -1 when it is not one
// (it did not compile); read_tokens: the tokens as read (needed when observed is -1, to say what
// differs; ignored otherwise).  candidates may be empty (then chosen = -1, confirm).
Decision decision_make(const std::vector<Candidate> &candidates, int observed, const DecisionParams &p = {},
		       const std::vector<std::string> &read_tokens = {});

// "FORWARD 9": the command token at position and the digits that give its number.
std::string decision_token_label(const std::vector<std::string> &tokens, int position);

// ---- config/dialog.ini ----

struct DialogCostConfig {
	TaskSimParams tasksim;  // [tasksim]
	CostParams cost;        // [assessor.total_distance] ... [assessor.prerequisites]: scale, weight, limit
	DecisionParams decision; // [decision]
};

// Load path: every key is checked (type, range) and unknown keys and sections are refused with
// "path:line: [section] key: what is wrong (what is expected)".  Sections listed in
// foreign_sections belong to other loaders of the same file and are skipped.  Keys left out keep
// the defaults above.  false with err; cfg is then unchanged.
bool dialog_cost_config_load(const std::string &path, DialogCostConfig &cfg, std::string &err,
			     const std::vector<std::string> &foreign_sections = {});

} // namespace db::vision

#endif
