// SPDX-License-Identifier: Apache-2.0
// The simulated user study of thesis §8.2 (vision/user_study.h, vision/study_plots.h,
// docs/user-study.md): the same seed gives the same study; a perfect user gets exactly Table 8.3's
// decisions; a very noisy one makes many errors and the dialog confirms most of them; every
// measure's definition on records built by hand; the attempt cap; the command line's usage
// errors; the plots are PNG files of the documented size.
#include <gtest/gtest.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>

#include "../../vision/study_plots.h"
#include "../../vision/user_study.h"

using namespace db::vision;

namespace {

std::string root_file(const std::string &rel)
{
	const char *r = std::getenv("DIVEBUDDY_ROOT");
	return r && *r ? std::string(r) + "/" + rel : rel;
}

StudyParams small_params(StudyInput in = StudyInput::Sector)
{
	StudyParams p;
	p.users = 3;
	p.runs = 2;
	p.input = in;
	p.tokens_path = root_file("config/tokens.ini");
	return p;
}

// The models, trained once for the whole file (about 1 s each).
const StudyModel &sector_model()
{
	static StudyModel m = [] {
		StudyModel s;
		std::string err;
		EXPECT_EQ(
		    study_prepare(small_params(), root_file("config/robochat-corpus.txt"), s, err),
		    0)
		    << err;
		return s;
	}();
	return m;
}

const StudyModel &marker_model()
{
	static StudyModel m = [] {
		StudyModel s;
		std::string err;
		EXPECT_EQ(study_prepare(small_params(StudyInput::Marker),
					root_file("config/robochat-corpus.txt"), s, err),
			  0)
		    << err;
		return s;
	}();
	return m;
}

StudyResult run(const StudyParams &p, const StudyModel &m)
{
	StudyResult r;
	std::string err;
	EXPECT_EQ(study_run(p, m, r, err), 0) << err;
	return r;
}

StudyParams perfect_users(StudyParams p)
{
	p.user.sigma_min_deg = p.user.sigma_max_deg = 0;
	p.user.p_omit_min = p.user.p_omit_max = 0;
	p.user.p_insert_min = p.user.p_insert_max = 0;
	return p;
}

// A fresh directory under /tmp (the test removes what it wrote).
std::string tmp_dir()
{
	char buf[] = "/tmp/user_study_test_XXXXXX";
	const char *d = mkdtemp(buf);
	EXPECT_NE(d, nullptr);
	return d ? d : "/tmp";
}

} // namespace

TEST(UserStudy, TheSameSeedGivesTheSameStudyAndAnotherSeedAnother)
{
	const StudyParams p = small_params();
	const StudyResult a = run(p, sector_model()), b = run(p, sector_model());
	ASSERT_EQ(a.entries.size(), b.entries.size());
	ASSERT_EQ(a.trials.size(), 3u * 3u * 2u) << "users x programs x runs";
	for (size_t i = 0; i < a.entries.size(); i++) {
		SCOPED_TRACE(i);
		EXPECT_EQ(a.entries[i].read, b.entries[i].read);
		EXPECT_EQ(a.entries[i].confirmed, b.entries[i].confirmed);
		EXPECT_EQ(a.entries[i].chosen, b.entries[i].chosen);
		EXPECT_EQ(a.entries[i].outcome, b.entries[i].outcome);
		EXPECT_EQ(a.entries[i].entry_s, b.entries[i].entry_s);
		EXPECT_EQ(a.entries[i].response_s, b.entries[i].response_s);
	}
	const StudyMeasures ma = study_measure(a), mb = study_measure(b);
	EXPECT_EQ(ma.errors, mb.errors);
	EXPECT_EQ(ma.confirmations, mb.confirmations);
	EXPECT_EQ(ma.time_s, mb.time_s);
	EXPECT_EQ(study_summary_json(a, p), study_summary_json(b, p));

	StudyParams q = p;
	q.seed = 2;
	const StudyResult c = run(q, sector_model());
	bool differs = c.entries.size() != a.entries.size();
	for (size_t i = 0; !differs && i < a.entries.size(); i++)
		differs = a.entries[i].entry_s != c.entries[i].entry_s ||
			  a.entries[i].read != c.entries[i].read;
	EXPECT_TRUE(differs) << "seed 2 drew the same study as seed 1";

	// A trial's draws depend only on (seed, user, program, run): a study of more users begins
	// with the same trials.
	StudyParams more = p;
	more.users = 4;
	const StudyResult d = run(more, sector_model());
	ASSERT_GE(d.entries.size(), a.entries.size());
	for (size_t i = 0; i < a.entries.size(); i++)
		EXPECT_EQ(d.entries[i].read, a.entries[i].read) << i;
}

TEST(UserStudy, APerfectUserGetsExactlyTable83sDecisions)
{
	for (StudyInput in : {StudyInput::Sector, StudyInput::Marker}) {
		SCOPED_TRACE(to_string(in));
		StudyParams p = perfect_users(small_params(in));
		p.user.slip_scale_min = p.user.slip_scale_max = 0; // cards: no slips either
		p.user.quality_min = p.user.quality_max = 1;
		const StudyResult r =
		    run(p, in == StudyInput::Sector ? sector_model() : marker_model());
		ASSERT_EQ(r.trials.size(), 18u);
		ASSERT_EQ(r.entries.size(), 18u) << "one entry a trial";
		for (const StudyEntry &e : r.entries) {
			SCOPED_TRACE("program " + std::to_string(e.program + 1));
			EXPECT_FALSE(e.error);
			EXPECT_EQ(e.slips(), 0);
			EXPECT_TRUE(e.compiled);
			EXPECT_TRUE(e.chose_read);
			EXPECT_EQ(e.confirmed, r.programs[(size_t)e.program].expect_confirm)
			    << e.reasons;
			// Program 2's values are exactly the expected ones: YES.
			EXPECT_EQ(e.outcome,
				  e.confirmed ? EntryOutcome::Yes : EntryOutcome::Executed);
			EXPECT_TRUE(e.in_baseline);
		}
		const StudyMeasures m = study_measure(r);
		EXPECT_EQ(m.errors, 0);
		EXPECT_EQ(m.false_confirmations, 0);
		EXPECT_EQ(m.missed_confirmations, 0);
		EXPECT_EQ(m.confirmations, 6) << "program 2, 3 users x 2 runs";
		EXPECT_EQ(m.correct_no_confirm_expected, 12);
		EXPECT_DOUBLE_EQ(m.efr(), 1.0) << "no error reached the dialog";
		EXPECT_DOUBLE_EQ(m.efr_thesis_ratio(), 0.0) << "no errors";
		// The only time the dialog adds: reading program 2's values and answering YES.
		EXPECT_NEAR(m.time_s - m.baseline_time_s,
			    6 * (p.user.assessor_read_s + p.user.answer_s), 1e-9);
		EXPECT_EQ(m.trials_final_error + m.baseline_final_error + m.trials_capped, 0);
	}
}

TEST(UserStudy, AVeryNoisyUserMakesManyErrorsAndMostAreConfirmed)
{
	StudyParams p = small_params();
	p.users = 2;
	p.runs = 3;
	p.user.sigma_min_deg = p.user.sigma_max_deg = 12;
	const StudyResult r = run(p, sector_model());
	const StudyMeasures m = study_measure(r);
	EXPECT_GT(m.error_rate(), 0.6) << m.errors << " of " << m.entries;
	EXPECT_GE(m.errors_reached, 10);
	EXPECT_GE(m.efr(), 0.75) << m.errors_confirmed << " of " << m.errors_reached;
	EXPECT_GT(m.errors_inconsistent, 0) << "some errors do not even compile";
	EXPECT_GT(m.time_overhead(), 0.5);
	// The baseline is the dialog trial's own first entries, up to the first that compiled.
	for (const StudyTrial &t : r.trials) {
		EXPECT_LE(t.baseline_attempts, t.attempts);
		EXPECT_LE(t.baseline_time_s, t.time_s + 1e-9);
		for (int i = 0; i < t.entries; i++) {
			const StudyEntry &e = r.entries[(size_t)(t.first_entry + i)];
			EXPECT_EQ(e.in_baseline, i < t.baseline_attempts);
			if (i + 1 < t.baseline_attempts) {
				EXPECT_FALSE(e.compiled);
			}
		}
	}
	// A careful user of the same study makes fewer.
	StudyParams careful = p;
	careful.user.sigma_min_deg = careful.user.sigma_max_deg = 2;
	EXPECT_LT(study_measure(run(careful, sector_model())).error_rate(), m.error_rate());
}

TEST(UserStudy, TheAttemptCapEndsEveryTrial)
{
	StudyParams p = small_params();
	p.user.sigma_min_deg = p.user.sigma_max_deg = 25;
	p.user.max_attempts = 2;
	const StudyResult r = run(p, sector_model());
	int capped = 0;
	for (const StudyTrial &t : r.trials) {
		EXPECT_LE(t.attempts, 2);
		EXPECT_EQ(t.attempts, t.entries);
		if (t.capped) {
			capped++;
			EXPECT_EQ(t.attempts, 2);
			EXPECT_EQ(r.entries[(size_t)(t.first_entry + t.entries - 1)].outcome,
				  EntryOutcome::Capped);
			EXPECT_FALSE(t.final_error) << "nothing ran";
		}
	}
	EXPECT_GT(capped, 0) << "25 deg of noise and two attempts: some trials must end at the cap";
	EXPECT_EQ(study_measure(r).trials_capped, capped);
}

TEST(UserStudy, MeasuresOnHandBuiltRecords)
{
	// Two programs: 0 expects no confirmation, 1 expects one.  Two trials of each.
	auto entry = [](int program, bool error, bool compiled, bool confirmed, EntryOutcome o,
			int slips = 0) {
		StudyEntry e;
		e.program = program;
		e.error = error;
		e.compiled = compiled;
		e.confirmed = confirmed;
		e.outcome = o;
		e.substitutions = slips;
		e.intended = std::vector<std::string>((size_t)(program ? 12 : 10), "FORWARD");
		return e;
	};
	std::vector<StudyEntry> es = {
	    // trial 0, program 0: inconsistent, error confirmed (redo), correct but confirmed
	    // (false), correct
	    entry(0, true, false, false, EntryOutcome::Inconsistent, 1),
	    entry(0, true, true, true, EntryOutcome::Redo, 2),
	    entry(0, false, true, true, EntryOutcome::Redo),
	    entry(0, false, true, false, EntryOutcome::Executed),
	    // trial 1, program 0: an error run without a confirmation (dangerous)
	    entry(0, true, true, false, EntryOutcome::Executed, 1),
	    // trial 2, program 1: an error confirmed and accepted
	    entry(1, true, true, true, EntryOutcome::Yes, 1),
	    // trial 3, program 1: correct, confirmed, YES; then nothing
	    entry(1, false, true, true, EntryOutcome::Yes),
	};
	std::vector<StudyTrial> ts(4);
	const int firsts[] = {0, 4, 5, 6}, counts[] = {4, 1, 1, 1};
	const double times[] = {100, 30, 50, 45}, base[] = {40, 30, 30, 30};
	for (int i = 0; i < 4; i++) {
		ts[(size_t)i].user = i % 2;
		ts[(size_t)i].program = i < 2 ? 0 : 1;
		ts[(size_t)i].first_entry = firsts[i];
		ts[(size_t)i].entries = ts[(size_t)i].attempts = counts[i];
		ts[(size_t)i].time_s = times[i];
		ts[(size_t)i].baseline_time_s = base[i];
	}
	const std::vector<bool> expect = {false, true};
	const StudyMeasures m = study_measure(ts, es, expect);
	EXPECT_EQ(m.trials, 4);
	EXPECT_EQ(m.entries, 7);
	EXPECT_EQ(m.errors, 4);
	EXPECT_EQ(m.errors_inconsistent, 1);
	EXPECT_EQ(m.errors_reached, 3);
	EXPECT_EQ(m.errors_confirmed, 2);
	EXPECT_EQ(m.errors_executed, 1);
	EXPECT_EQ(m.errors_accepted, 1);
	EXPECT_EQ(m.correct, 3);
	EXPECT_EQ(m.correct_no_confirm_expected, 2);
	EXPECT_EQ(m.false_confirmations, 1);
	EXPECT_EQ(m.missed_confirmations, 0);
	EXPECT_EQ(m.confirmations, 4);
	EXPECT_EQ(m.slips, 5);
	EXPECT_DOUBLE_EQ(m.efr(), 2.0 / 3.0);
	EXPECT_DOUBLE_EQ(m.efr_all_errors(), 2.0 / 4.0);
	EXPECT_DOUBLE_EQ(m.efr_thesis_ratio(), 4.0 / 4.0);
	EXPECT_DOUBLE_EQ(m.false_confirm_rate(), 1.0 / 2.0);
	EXPECT_DOUBLE_EQ(m.time_overhead(), 225.0 / 130.0 - 1);
	EXPECT_DOUBLE_EQ(m.error_rate(), 4.0 / 7.0);
	EXPECT_DOUBLE_EQ(m.attempts_mean, 7.0 / 4.0);
	EXPECT_DOUBLE_EQ(m.trial_time_mean_s, 225.0 / 4.0);
	EXPECT_NEAR(m.trial_time_sd_s,
		    std::sqrt((43.75 * 43.75 + 26.25 * 26.25 + 6.25 * 6.25 + 11.25 * 11.25) / 3),
		    1e-9);

	// Subsets: program 1 alone, user 0 alone.
	const StudyMeasures p1 = study_measure(ts, es, expect, -1, 1);
	EXPECT_EQ(p1.entries, 2);
	EXPECT_DOUBLE_EQ(p1.efr(), 1.0);
	EXPECT_DOUBLE_EQ(p1.false_confirm_rate(), 0.0) << "program 1 expects its confirmations";
	const StudyMeasures u0 = study_measure(ts, es, expect, 0, -1);
	EXPECT_EQ(u0.trials, 2); // trials 0 and 2
	EXPECT_EQ(u0.entries, 5);
	EXPECT_DOUBLE_EQ(u0.time_overhead(), 150.0 / 70.0 - 1);

	// Mistakes by length: 10 tokens (program 0) and 12 (program 1).
	const auto pts = study_mistakes_by_length(es);
	ASSERT_EQ(pts.size(), 2u);
	EXPECT_EQ(pts[0].length, 10);
	EXPECT_EQ(pts[0].entries, 5);
	EXPECT_EQ(pts[0].erroneous, 3);
	EXPECT_DOUBLE_EQ(pts[0].slips_mean, 4.0 / 5.0);
	EXPECT_DOUBLE_EQ(pts[0].slips_per_token, 0.08);
	EXPECT_EQ(pts[1].length, 12);
	EXPECT_DOUBLE_EQ(pts[1].slips_mean, 0.5);

	// Nothing to divide by.
	const StudyMeasures none = study_measure({}, {}, expect);
	EXPECT_DOUBLE_EQ(none.efr(), 1.0);
	EXPECT_DOUBLE_EQ(none.false_confirm_rate(), 0.0);
	EXPECT_DOUBLE_EQ(none.time_overhead(), 0.0);
	EXPECT_DOUBLE_EQ(none.error_rate(), 0.0);
}

TEST(UserStudy, BadParametersAndProgramsAreRefused)
{
	StudyResult r;
	std::string err;
	StudyParams p = small_params();
	p.users = 0;
	EXPECT_EQ(study_run(p, sector_model(), r, err), -EINVAL);
	EXPECT_NE(err.find("users"), std::string::npos) << err;
	p = small_params();
	p.user.sigma_min_deg = 9, p.user.sigma_max_deg = 4;
	EXPECT_EQ(study_run(p, sector_model(), r, err), -EINVAL);
	EXPECT_NE(err.find("sigma"), std::string::npos) << err;
	p = small_params();
	p.user.max_attempts = 0;
	EXPECT_EQ(study_run(p, sector_model(), r, err), -EINVAL);
	p = small_params();
	p.programs = {{{"FORWARD", "PLUS", "EXECUTE"}, false}};
	EXPECT_EQ(study_run(p, sector_model(), r, err), -EINVAL);
	EXPECT_NE(err.find("does not compile"), std::string::npos) << err;
	p = small_params();
	p.programs = {{{"SWIMCIRCLE", "3", "EXECUTE"}, false}}; // no SWIMCIRCLE sector
	EXPECT_EQ(study_run(p, sector_model(), r, err), -ENOENT);
	EXPECT_NE(err.find("SWIMCIRCLE"), std::string::npos) << err;
	p = small_params(StudyInput::Marker);
	EXPECT_EQ(study_run(p, sector_model(), r, err), -EINVAL)
	    << "a sector model for the marker study";
	StudyModel m;
	EXPECT_LT(study_prepare(small_params(), "/nonexistent/corpus.txt", m, err), 0);
}

TEST(UserStudy, TheCardStudyRunsOnTheSameRules)
{
	StudyParams p = small_params(StudyInput::Marker);
	p.users = 4;
	p.user.slip_scale_min = p.user.slip_scale_max = 8; // about 8 % of cards wrong: some errors
	const StudyResult r = run(p, marker_model());
	const StudyMeasures m = study_measure(r);
	EXPECT_EQ(m.trials, 24); // 4 users x 3 programs x 2 runs
	EXPECT_GT(m.errors, 0);
	EXPECT_GE(m.efr(), 0.5) << m.errors_confirmed << " of " << m.errors_reached;
	for (const StudyUser &u : r.users)
		EXPECT_GT(u.token_s, p.user.card_min_s - 1e-9);
	ASSERT_FALSE(r.worked_error.candidates.empty());
	EXPECT_TRUE(r.worked_error.decision.confirm)
	    << "the worked error is confirmed with cards too";
}

// ---- the program ----

namespace {

int parse(std::vector<std::string> args, StudyCli &cli, std::string &err)
{
	args.insert(args.begin(), "divebuddy-study");
	std::vector<char *> argv;
	for (std::string &a : args)
		argv.push_back(a.data());
	argv.push_back(nullptr);
	return study_parse_args((int)args.size(), argv.data(), cli, err);
}

int main_of(std::vector<std::string> args)
{
	args.insert(args.begin(), "divebuddy-study");
	std::vector<char *> argv;
	for (std::string &a : args)
		argv.push_back(a.data());
	argv.push_back(nullptr);
	return study_main((int)args.size(), argv.data());
}

} // namespace

TEST(StudyCli, FlagsParseAndUsageErrorsNameTheFlagAndExitTwo)
{
	StudyCli cli;
	std::string err;
	ASSERT_EQ(parse({"--users", "4", "--runs", "2", "--seed", "7", "--input", "marker",
			 "--sigma-deg", "3:6", "--quality", "0.8:1", "--out-dir", "out", "--corpus",
			 "c.txt", "--dialog-config", "d.ini"},
			cli, err),
		  0)
	    << err;
	EXPECT_EQ(cli.users, 4);
	EXPECT_EQ(cli.runs, 2);
	EXPECT_EQ(cli.seed, 7u);
	EXPECT_EQ(cli.input, StudyInput::Marker);
	EXPECT_DOUBLE_EQ(cli.sigma_min_deg, 3);
	EXPECT_DOUBLE_EQ(cli.sigma_max_deg, 6);
	EXPECT_DOUBLE_EQ(cli.quality_min, 0.8);
	EXPECT_EQ(cli.out_dir, "out");
	EXPECT_EQ(cli.corpus, "c.txt");
	EXPECT_EQ(cli.dialog_config, "d.ini");
	EXPECT_TRUE(cli.dialog_config_given);
	ASSERT_EQ(parse({}, cli, err), 0);
	EXPECT_EQ(cli.users, 10);
	EXPECT_EQ(cli.runs, 3);
	EXPECT_EQ(cli.input, StudyInput::Sector);
	EXPECT_FALSE(cli.dialog_config_given);

	const struct {
		std::vector<std::string> args;
		const char *names;
	} bad[] = {
	    {{"--users", "0"}, "--users"},
	    {{"--users", "ten"}, "--users"},
	    {{"--runs"}, "--runs"},
	    {{"--seed", "-1"}, "--seed"},
	    {{"--input", "keyboard"}, "--input"},
	    {{"--sigma-deg", "9:4"}, "--sigma-deg"},
	    {{"--sigma-deg", "x"}, "--sigma-deg"},
	    {{"--quality", "0.5:2"}, "--quality"},
	    {{"--out-dir", ""}, "--out-dir"},
	    {{"--frobnicate"}, "--frobnicate"},
	};
	for (const auto &b : bad) {
		SCOPED_TRACE(b.names);
		err.clear();
		EXPECT_EQ(parse(b.args, cli, err), -EINVAL);
		EXPECT_NE(err.find(b.names), std::string::npos) << err;
		EXPECT_EQ(main_of(b.args), 2);
	}
	EXPECT_EQ(main_of({"--help"}), 0);
	EXPECT_NE(std::string(study_usage()).find("--sigma-deg"), std::string::npos);
	// A file that cannot be read is not a usage error.
	EXPECT_EQ(main_of({"--corpus", "/nonexistent/corpus.txt"}), 1);
	EXPECT_EQ(main_of({"--dialog-config", "/nonexistent/dialog.ini"}), 1);
}

// ---- output ----

TEST(StudyOutput, PlotsArePngFilesOfTheDocumentedSizeAndTheCsvHasEveryEntry)
{
	const StudyParams p = small_params();
	const StudyResult r = run(p, sector_model());
	const std::string dir = tmp_dir();
	std::vector<std::string> written;
	std::string err;
	ASSERT_EQ(study_plot_all(r, dir, "fig", written, err), 0) << err;
	ASSERT_EQ(written.size(), 5u) << "8.10a, 8.10b, 8.11, 8.12, 6.4";
	EXPECT_EQ(written[0], dir + "/fig8_10a.png");
	EXPECT_EQ(written[4], dir + "/fig6_4.png");
	for (const std::string &f : written) {
		SCOPED_TRACE(f);
		cv::Mat img = cv::imread(f, cv::IMREAD_COLOR);
		ASSERT_FALSE(img.empty());
		EXPECT_EQ(img.cols, kStudyPlotWidth);
		EXPECT_EQ(img.rows, kStudyPlotHeight);
		cv::Scalar mean, sd;
		cv::meanStdDev(img, mean, sd);
		EXPECT_GT(sd[0], 10) << "something is drawn on the white page";
	}
	// The worked error: confirmed, the read program among the candidates.
	ASSERT_FALSE(r.worked_error.candidates.empty());
	EXPECT_TRUE(r.worked_error.decision.confirm);
	EXPECT_GE(r.worked_error.observed, 0);
	EXPECT_EQ(r.worked_error.decision.plane.size(), r.worked_error.candidates.size());

	EXPECT_EQ(study_plot_safety_likelihood(DialogOutcome{}, 0.1, "empty", dir + "/x.png", err),
		  -EINVAL);
	EXPECT_EQ(study_plot_times(r, "/nonexistent/dir/a.png", err), -EIO);
	EXPECT_NE(err.find("/nonexistent/dir/a.png"), std::string::npos) << err;

	ASSERT_EQ(study_write_csv(r, dir + "/entries.csv", err), 0) << err;
	std::ifstream f(dir + "/entries.csv");
	std::string header, l;
	std::getline(f, header);
	EXPECT_EQ(header.rfind("user,program,run,attempt,intended,read,", 0), 0u) << header;
	size_t rows = 0;
	while (std::getline(f, l))
		rows++;
	EXPECT_EQ(rows, r.entries.size());
	EXPECT_EQ(study_write_csv(r, "/nonexistent/dir/e.csv", err), -EIO);

	const std::string json = study_summary_json(r, p);
	for (const char *k :
	     {"\"overall\"", "\"efr\"", "\"false_confirm_rate\"", "\"time_overhead\"",
	      "\"programs\"", "\"users_detail\"", "\"mistakes_by_length\""})
		EXPECT_NE(json.find(k), std::string::npos) << k;
	const std::string text = study_summary_text(r);
	EXPECT_NE(text.find("EFR"), std::string::npos);

	for (const std::string &f : written)
		std::remove(f.c_str());
	std::remove((dir + "/entries.csv").c_str());
	::rmdir(dir.c_str());
}
