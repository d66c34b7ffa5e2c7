// SPDX-License-Identifier: Apache-2.0
//
// The dialog engine's figures (docs/user-study.md, docs/performance.md): the thesis's user study of
// confirmations (§8.2) simulated with its design, 10 users x 3 programs x 3 runs on the 18-sector
// mouse-stroke input, seed 1, and the time of one decision on Table 8.2's 35-token program.
//
//   dialog.efr                 erroneous entries confirmed / erroneous entries that reached the
//                              dialog (compiled) (goal >= 0.90; thesis Fig. 8.11: 0.728)
//   dialog.false_confirm_rate  correct entries of programs 1 and 3 confirmed / those entries
//                              (goal <= 0.05)
//   dialog.time_overhead       programming time with the dialog / without - 1 (thesis: about 0.5)
//   dialog.efr_thesis_ratio    all confirmations / all erroneous entries (the thesis's formula)
//   dialog.error_rate          erroneous entries / entries
//   dialog.decision_ms_table82 one DialogEngine::evaluate of Table 8.2's program with the cards'
//                              soft observations, median CPU ms (goal <= 5); _hard: hard ones
//   dialog.marker_efr, dialog.marker_false_confirm_rate: the same study with fiducial cards
//                              (50 users, since cards err ten times less often)
//
// Each study line also carries the 100-user value of the same measure (a steadier estimate) and
// the counts it rests on.  Writes dialog_fig8_10a.png, dialog_fig8_10b.png, dialog_fig8_11.png,
// dialog_fig8_12.png, dialog_fig6_4.png and dialog_study_entries.csv into --out-dir.
#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <sstream>
#include <string>
#include <sys/stat.h>
#include <vector>

#include "../../vision/study_plots.h"
#include "../../vision/user_study.h"

namespace {

using namespace db::vision;

double cpu_s()
{
	timespec ts;
	clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
	return ts.tv_sec + ts.tv_nsec * 1e-9;
}

void line(const char *name, double value, const char *unit, const std::string &extra = "")
{
	std::printf("{\"name\": \"%s\", \"value\": %.4f, \"unit\": \"%s\"%s}\n", name, value, unit,
		    extra.c_str());
	std::fflush(stdout);
}

[[noreturn]] void fail(const std::string &what)
{
	std::fprintf(stderr, "dialog_figures: %s\n", what.c_str());
	std::exit(1);
}

StudyResult run_study(const StudyParams &p, const StudyModel &m)
{
	StudyResult r;
	std::string err;
	if (study_run(p, m, r, err) < 0)
		fail(err);
	return r;
}

const char *kTable82 =
    "FORWARD TURN_LEFT FORWARD TURN_RIGHT REVERSE STOP FORWARD SURFACE TURN_RIGHT SURFACE STOP "
    "FORWARD DEPTH 1 0 TURN_RIGHT FORWARD STOP TAKE_PICTURE SURFACE GPSFIX DEPTH 1 5 FORWARD "
    "TURN_RIGHT FORWARD TAKE_PICTURE 1 0 TURN_LEFT FORWARD SURFACE STOP EXECUTE";

// Median CPU ms of `runs` evaluations.
double decision_ms(DialogEngine &engine, const std::vector<std::string> &tokens,
		   const std::vector<SoftObservation> &obs, int runs, DialogOutcome &o)
{
	std::vector<double> ms;
	std::string err;
	for (int i = 0; i < runs; i++) {
		const double t0 = cpu_s();
		if (engine.evaluate(tokens, obs, o, err) < 0)
			fail("Table 8.2: " + err);
		ms.push_back((cpu_s() - t0) * 1e3);
	}
	std::sort(ms.begin(), ms.end());
	return ms[ms.size() / 2];
}

} // namespace

int main(int argc, char **argv)
{
	std::string out_dir;
	for (int i = 1; i < argc; i++) {
		if (!std::strcmp(argv[i], "--out-dir") && i + 1 < argc)
			out_dir = argv[++i];
		else {
			std::fprintf(stderr, "usage: %s --out-dir DIR\n", argv[0]);
			return 2;
		}
	}
	if (out_dir.empty()) {
		std::fprintf(stderr, "usage: %s --out-dir DIR\n", argv[0]);
		return 2;
	}
	::mkdir(out_dir.c_str(), 0777);
	std::string err;

	StudyParams p; // the thesis's design: 10 users x 3 runs, Table 8.3, seed 1, sector input
	struct stat st;
	if (::stat("config/dialog.ini", &st) == 0 &&
	    !dialog_cost_config_load("config/dialog.ini", p.dialog.cost, err))
		fail(err);
	const std::string corpus = "config/robochat-corpus.txt";

	// ---- the sector study ----
	StudyModel sector;
	if (study_prepare(p, corpus, sector, err) < 0)
		fail(err);
	const StudyResult r = run_study(p, sector);
	const StudyMeasures m = study_measure(r);
	StudyParams p100 = p;
	p100.users = 100;
	const StudyMeasures m100 = study_measure(run_study(p100, sector));

	char buf[512];
	std::snprintf(buf, sizeof buf,
		      ", \"goal\": \">= 0.90\", \"thesis\": 0.728, \"errors_confirmed\": %d, "
		      "\"errors_reached\": %d, "
		      "\"users\": %zu, \"efr_100_users\": %.4f, \"errors_reached_100_users\": %d",
		      m.errors_confirmed, m.errors_reached, r.users.size(), m100.efr(),
		      m100.errors_reached);
	line("dialog.efr", m.efr(), "ratio", buf);
	std::snprintf(
	    buf, sizeof buf,
	    ", \"goal\": \"<= 0.05\", \"false_confirmations\": %d, \"correct_entries_p1_p3\": %d, "
	    "\"false_confirm_rate_100_users\": %.4f, \"correct_entries_100_users\": %d",
	    m.false_confirmations, m.correct_no_confirm_expected, m100.false_confirm_rate(),
	    m100.correct_no_confirm_expected);
	line("dialog.false_confirm_rate", m.false_confirm_rate(), "ratio", buf);
	std::snprintf(buf, sizeof buf,
		      ", \"thesis\": 0.5, \"time_s\": %.1f, \"baseline_time_s\": %.1f, "
		      "\"time_overhead_100_users\": %.4f",
		      m.time_s, m.baseline_time_s, m100.time_overhead());
	line("dialog.time_overhead", m.time_overhead(), "ratio", buf);
	std::snprintf(
	    buf, sizeof buf,
	    ", \"confirmations\": %d, \"errors\": %d, \"efr_thesis_ratio_100_users\": %.4f",
	    m.confirmations, m.errors, m100.efr_thesis_ratio());
	line("dialog.efr_thesis_ratio", m.efr_thesis_ratio(), "ratio", buf);
	std::snprintf(buf, sizeof buf,
		      ", \"errors\": %d, \"entries\": %d, \"errors_inconsistent\": %d, "
		      "\"wrong_programs_run\": %d, "
		      "\"wrong_programs_run_without_dialog\": %d, \"error_rate_100_users\": %.4f",
		      m.errors, m.entries, m.errors_inconsistent, m.trials_final_error,
		      m.baseline_final_error, m100.error_rate());
	line("dialog.error_rate", m.error_rate(), "ratio", buf);

	std::vector<std::string> written;
	if (study_plot_all(r, out_dir, "dialog_fig", written, err,
			   p.dialog.cost.decision.likely_fraction) < 0)
		fail(err);
	if (study_write_csv(r, out_dir + "/dialog_study_entries.csv", err) < 0)
		fail(err);

	// ---- the marker study and Table 8.2's decision time ----
	StudyParams pm = p;
	pm.input = StudyInput::Marker;
	pm.users = 50;
	StudyModel marker;
	if (study_prepare(pm, corpus, marker, err) < 0)
		fail(err);
	const StudyMeasures mm = study_measure(run_study(pm, marker));
	std::snprintf(buf, sizeof buf,
		      ", \"users\": %d, \"errors_confirmed\": %d, \"errors_reached\": %d, "
		      "\"error_rate\": %.4f",
		      pm.users, mm.errors_confirmed, mm.errors_reached, mm.error_rate());
	line("dialog.marker_efr", mm.efr(), "ratio", buf);
	std::snprintf(
	    buf, sizeof buf,
	    ", \"users\": %d, \"false_confirmations\": %d, \"correct_entries_p1_p3\": %d, "
	    "\"quality\": \"%.2f-%.2f\"",
	    pm.users, mm.false_confirmations, mm.correct_no_confirm_expected, pm.user.quality_min,
	    pm.user.quality_max);
	line("dialog.marker_false_confirm_rate", mm.false_confirm_rate(), "ratio", buf);

	const std::vector<std::string> t82 = robochat_split(kTable82);
	Program prog;
	RoboChatError ce;
	if (!robochat_compile(t82, prog, ce, p.dialog.robochat))
		fail("Table 8.2 does not compile: token " + std::to_string(ce.position) + " " +
		     ce.token + ": " + ce.message);
	DialogEngine engine(marker.hmm, p.dialog);
	std::vector<SoftObservation> soft;
	for (const std::string &t : t82) {
		std::string c;
		Vocabulary::canonical(t, c);
		soft.push_back(marker.marker->observe(c, 0.8));
	}
	const int runs = 60;
	DialogOutcome o_hard, o_soft;
	const double hard_ms = decision_ms(engine, t82, {}, runs, o_hard);
	const double soft_ms = decision_ms(engine, t82, soft, runs, o_soft);
	std::snprintf(buf, sizeof buf,
		      ", \"goal\": \"<= 5\", \"tokens\": %zu, \"runs\": %d, \"observations\": "
		      "\"cards, quality 0.8\", "
		      "\"candidates\": %zu, \"paths\": %d, \"confirm\": %s, \"hard_ms\": %.3f",
		      t82.size(), runs, o_soft.candidates.size(), o_soft.nbest.paths,
		      o_soft.decision.confirm ? "true" : "false", hard_ms);
	line("dialog.decision_ms_table82", soft_ms, "ms", buf);
	std::snprintf(buf, sizeof buf,
		      ", \"goal\": \"<= 5\", \"tokens\": %zu, \"runs\": %d, \"candidates\": %zu, "
		      "\"paths\": %d",
		      t82.size(), runs, o_hard.candidates.size(), o_hard.nbest.paths);
	line("dialog.decision_ms_table82_hard", hard_ms, "ms", buf);
	return 0;
}
