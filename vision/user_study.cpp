// SPDX-License-Identifier: Apache-2.0
// The simulated user study of thesis §8.2 (vision/user_study.h, docs/user-study.md).
#include "user_study.h"
#include "strfmt.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <sys/stat.h>

#include "study_plots.h"
#include "tokens.h"
#include "text_parse.h"

namespace db::vision {

namespace {

std::vector<std::string> canonical_all(const std::vector<std::string> &in)
{
	std::vector<std::string> out;
	for (const std::string &t : in) {
		std::string c;
		out.push_back(Vocabulary::canonical(t, c) ? c : t);
	}
	return out;
}

// SplitMix64: a trial's seed from the study's and the trial's indices, so a trial's draws do not
// depend on the others.
uint64_t mix64(uint64_t x)
{
	x += 0x9e3779b97f4a7c15ull;
	x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
	x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
	return x ^ (x >> 31);
}

uint64_t seed_of(uint64_t seed, uint64_t kind, int a, int b = 0, int c = 0)
{
	uint64_t h = mix64(seed ^ mix64(kind));
	h = mix64(h ^ (uint64_t)(uint32_t)a);
	h = mix64(h ^ ((uint64_t)(uint32_t)b << 20));
	return mix64(h ^ ((uint64_t)(uint32_t)c << 40));
}

constexpr uint64_t kUserStream = 1, kTrialStream = 2;

double uniform(std::mt19937_64 &rng, double lo, double hi)
{
	return lo + (hi - lo) * hmm_uniform01(rng);
}

// Box-Muller on hmm_uniform01: the same draws with every standard library.
double normal01(std::mt19937_64 &rng)
{
	const double u1 = 1.0 - hmm_uniform01(rng);
	const double u2 = hmm_uniform01(rng);
	return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

bool is_probability(double p)
{
	return std::isfinite(p) && p >= 0 && p < 1;
}

bool check_range(const char *name, double lo, double hi, double min_allowed, std::string &err)
{
	if (!std::isfinite(lo) || !std::isfinite(hi) || lo > hi || lo < min_allowed) {
		err = strfmt("study: %s range %g:%g is not a range of values >= %g (min <= max)", name,
			  lo, hi, min_allowed);
		return false;
	}
	return true;
}

int validate(const StudyParams &p, std::string &err)
{
	const StudyUserParams &u = p.user;
	if (p.users < 1 || p.runs < 1) {
		err = strfmt("study: users (%d) and runs (%d) must be at least 1", p.users, p.runs);
		return -EINVAL;
	}
	if (p.programs.empty()) {
		err = "study: no programs";
		return -EINVAL;
	}
	if (u.max_attempts < 1) {
		err = strfmt("study: max_attempts %d must be at least 1", u.max_attempts);
		return -EINVAL;
	}
	if (!check_range("sigma_deg", u.sigma_min_deg, u.sigma_max_deg, 0, err) ||
	    !check_range("stroke_s", u.stroke_min_s, u.stroke_max_s, 0, err) ||
	    !check_range("slip_scale", u.slip_scale_min, u.slip_scale_max, 0, err) ||
	    !check_range("card_s", u.card_min_s, u.card_max_s, 0, err) ||
	    !check_range("quality", u.quality_min, u.quality_max, 0, err) ||
	    !check_range("p_omit", u.p_omit_min, u.p_omit_max, 0, err) ||
	    !check_range("p_insert", u.p_insert_min, u.p_insert_max, 0, err))
		return -EINVAL;
	if (!is_probability(u.p_omit_max) || !is_probability(u.p_insert_max) || u.quality_max > 1 ||
	    !(u.dup_fraction >= 0 && u.dup_fraction <= 1)) {
		err = "study: p_omit and p_insert must be in [0, 1), quality and dup_fraction in "
		      "[0, 1]";
		return -EINVAL;
	}
	const double times[] = {u.token_jitter,	   u.start_s,  u.error_read_s, u.confirm_read_s,
				u.assessor_read_s, u.answer_s, u.redo_margin};
	for (double t : times)
		if (!std::isfinite(t) || t < 0) {
			err = "study: times, token_jitter and redo_margin must be finite and >= 0";
			return -EINVAL;
		}
	return 0;
}

// A user's time for one token: the user's mean, jittered, at least a fifth of it.
double token_time(const StudyUser &u, const StudyUserParams &p, std::mt19937_64 &rng)
{
	return u.token_s * std::max(0.2, 1 + p.token_jitter * normal01(rng));
}

// What a user entered for one program: tokens read, soft observations, slips.
struct Drawn {
	std::vector<std::string> read;
	std::vector<SoftObservation> obs;
	int subs = 0, omits = 0, inserts = 0;
	double time_s = 0;
};

// Per-user state that depends on the input.
struct UserInput {
	StudyUser user;
	std::unique_ptr<SectorGestureInput> strokes; // Sector: draws with the user's sigma
	std::unique_ptr<MarkerInput> cards;	     // Marker: picks with the user's slip rates
};

int sector_index(const std::string &token)
{
	const auto &st = SectorGestureInput::sector_tokens();
	auto it = std::find(st.begin(), st.end(), token);
	return it == st.end() ? -1 : int(it - st.begin());
}

Drawn draw_sector(const UserInput &ui, const StudyUserParams &up, const SectorGestureInput &reader,
		  const std::vector<std::string> &intended, std::mt19937_64 &rng)
{
	Drawn d;
	const auto &st = SectorGestureInput::sector_tokens();
	const StudyUser &u = ui.user;
	auto stroke = [&](double angle) {
		d.read.push_back(st[(size_t)SectorGestureInput::sector_of(angle)]);
		d.obs.push_back(reader.observe(angle));
		d.time_s += token_time(u, up, rng);
		return d.read.back() == "EXECUTE"; // the system answers: the entry ends here
	};
	for (const std::string &t : intended) {
		const int k = sector_index(t);
		if (hmm_uniform01(rng) < u.p_omit) {
			d.omits++;
		} else {
			const bool end = stroke(ui.strokes->draw_angle_deg(k, rng));
			d.subs += d.read.back() != t;
			if (end)
				return d;
		}
		while (hmm_uniform01(rng) < u.p_insert) {
			d.inserts++;
			const bool dup = hmm_uniform01(rng) < up.dup_fraction;
			if (stroke(dup ? ui.strokes->draw_angle_deg(k, rng)
				       : 360.0 * hmm_uniform01(rng)))
				return d;
		}
	}
	return d;
}

Drawn draw_marker(const UserInput &ui, const StudyUserParams &up, const MarkerInput &reader,
		  const std::vector<std::string> &intended, std::mt19937_64 &rng)
{
	Drawn d;
	const StudyUser &u = ui.user;
	const MarkerInput &cards = *ui.cards;
	const Vocabulary &v = cards.vocabulary();
	const std::vector<double> any((size_t)v.size(), 1.0);
	auto card = [&](int k) {
		d.read.push_back(v.name(k));
		d.obs.push_back(
		    reader.observe(v.name(k), uniform(rng, up.quality_min, up.quality_max)));
		d.time_s += token_time(u, up, rng);
		return d.read.back() == "EXECUTE"; // the system answers: the entry ends here
	};
	for (const std::string &t : intended) {
		const int k = v.index(t);
		if (hmm_uniform01(rng) < cards.edits().p_omit) {
			d.omits++;
		} else {
			const int r = hmm_draw(cards.confusion()[(size_t)k], rng);
			const bool end = card(r);
			d.subs += r != k;
			if (end)
				return d;
		}
		while (hmm_uniform01(rng) < cards.edits().p_insert) {
			d.inserts++;
			const bool dup = hmm_uniform01(rng) < cards.edits().dup_fraction;
			if (card(dup ? hmm_draw(cards.confusion()[(size_t)k], rng)
				     : hmm_draw(any, rng)))
				return d;
		}
	}
	return d;
}

std::string reasons_text(const Decision &d)
{
	std::string s;
	for (const Reason &r : d.reasons) {
		if (!s.empty())
			s += "; ";
		s += (r.token.empty() ? std::string("program") : r.token) + ": " + r.why;
	}
	return s;
}

// Program 2's rule: does any assessor value shown exceed the correct program's by > margin?
bool exceeds_expected(const TaskCost &shown, const TaskCost &expected, double margin)
{
	if (!shown.ok)
		return true; // nothing sensible to compare: the user redoes it
	for (const AssessorReport &e : expected.assessors) {
		const AssessorReport *s = shown.find(e.name);
		if (!s || s->value > e.value * (1 + margin) + 1e-9)
			return true;
	}
	return false;
}

StudyUser draw_user(const StudyParams &p, int id)
{
	std::mt19937_64 rng(seed_of(p.seed, kUserStream, id));
	const StudyUserParams &u = p.user;
	StudyUser s;
	s.id = id;
	s.sigma_deg = uniform(rng, u.sigma_min_deg, u.sigma_max_deg);
	s.slip_scale = uniform(rng, u.slip_scale_min, u.slip_scale_max);
	const bool cards = p.input == StudyInput::Marker;
	s.token_s = cards ? uniform(rng, u.card_min_s, u.card_max_s)
			  : uniform(rng, u.stroke_min_s, u.stroke_max_s);
	s.p_omit = uniform(rng, u.p_omit_min, u.p_omit_max);
	s.p_insert = uniform(rng, u.p_insert_min, u.p_insert_max);
	return s;
}

double clamp_p(double p)
{
	return std::clamp(p, 0.0, 0.999);
}

const char *kWorkedError = "LEFT 9 RIGHT 3 MOVIE 3 FOLLOW FOLLOW 9 UP GPSFIX EXECUTE";

// Everything a trial needs that does not change from one trial to the next.
struct TrialContext {
	const StudyParams &p;
	const StudyModel &model;
	const SectorGestureInput &reader;
	DialogEngine &engine;
	const std::vector<TaskCost> &expected; // the correct programs' costs
};

UserInput make_user(const StudyParams &p, const StudyModel &model, int id)
{
	UserInput ui;
	ui.user = draw_user(p, id);
	if (p.input == StudyInput::Sector) {
		SectorGestureParams sp = model.sector;
		sp.sigma_deg = ui.user.sigma_deg;
		ui.strokes = std::make_unique<SectorGestureInput>(sp);
		return ui;
	}
	MarkerInputParams mp = model.marker->params();
	const double s = ui.user.slip_scale;
	mp.p_neighbour = clamp_p(mp.p_neighbour * s);
	mp.p_other = clamp_p(mp.p_other * s);
	mp.p_omit = clamp_p(mp.p_omit * s);
	mp.p_insert = clamp_p(mp.p_insert * s);
	ui.cards = std::make_unique<MarkerInput>(mp);
	ui.user.p_omit = mp.p_omit;
	ui.user.p_insert = mp.p_insert;
	return ui;
}

// The dialog's decision on a compiled entry and what the user does about it (the study's
// rules); done: a program ran.  -EINVAL with err when the engine cannot weigh it.
int decide(const TrialContext &c, const StudyProgram &sp, size_t program, const Drawn &d,
	   const Program &prog, StudyEntry &e, bool &done, std::string &err)
{
	const StudyUserParams &up = c.p.user;
	DialogOutcome o;
	if (c.engine.evaluate(e.read, d.obs, o, err, &prog) < 0)
		return -EINVAL;
	const Decision &dec = o.decision;
	const TaskCost *read_cost =
	    o.observed >= 0 ? &o.candidates[(size_t)o.observed].cost : nullptr;
	e.confirmed = dec.confirm;
	e.chose_read = dec.chosen >= 0 && dec.chosen == o.observed;
	if (const Candidate *ch = o.chosen())
		e.chosen = ch->tokens;
	e.summary = dec.summary;
	e.reasons = reasons_text(dec);
	e.tau = dec.tau;
	e.read_cost = read_cost ? read_cost->total : 0;
	done = false;
	if (!e.confirmed) {
		e.outcome = EntryOutcome::Executed;
		done = true;
	} else if (!sp.expect_confirm) {
		// Programs 1 and 3: a confirmation means a mistake; the user enters it again.
		e.outcome = EntryOutcome::Redo;
		e.response_s = up.confirm_read_s;
	} else {
		// Program 2: the values shown (the program as read: YES runs it) against the
		// expected.
		e.response_s = up.assessor_read_s;
		if (!read_cost ||
		    exceeds_expected(*read_cost, c.expected[program], up.redo_margin)) {
			e.outcome = EntryOutcome::Redo;
		} else {
			e.outcome = EntryOutcome::Yes;
			e.response_s += up.answer_s;
			done = true;
		}
	}
	return 0;
}

// One trial: entries until a program runs or the cap; the baseline (no dialog) is its entries up
// to the first that compiled, on the same draws.
int run_trial(const TrialContext &c, const UserInput &ui, int program, int run, StudyResult &out,
	      std::string &err)
{
	const StudyParams &p = c.p;
	const StudyUserParams &up = p.user;
	const StudyProgram &sp = p.programs[(size_t)program];
	const int u = ui.user.id;
	std::mt19937_64 rng(seed_of(p.seed, kTrialStream, u, program, run));
	StudyTrial tr;
	tr.user = u, tr.program = program, tr.run = run;
	tr.first_entry = (int)out.entries.size();
	bool done = false, baseline_done = false;
	for (int a = 0; a < up.max_attempts && !done; a++) {
		Drawn d = p.input == StudyInput::Sector
			      ? draw_sector(ui, up, c.reader, sp.tokens, rng)
			      : draw_marker(ui, up, *c.model.marker, sp.tokens, rng);
		StudyEntry e;
		e.user = u, e.program = program, e.run = run, e.attempt = a;
		e.intended = sp.tokens;
		e.read = d.read;
		e.substitutions = d.subs, e.omissions = d.omits, e.insertions = d.inserts;
		e.error = e.read != e.intended;
		e.entry_s = up.start_s + d.time_s;
		e.in_baseline = !baseline_done;
		Program prog;
		RoboChatError ce;
		e.compiled =
		    !e.read.empty() && robochat_compile(e.read, prog, ce, p.dialog.robochat);
		if (!e.compiled) {
			e.outcome = EntryOutcome::Inconsistent;
			e.response_s = up.error_read_s;
		} else {
			if (!baseline_done)
				tr.baseline_final_error = e.error; // without the dialog it runs
			baseline_done = true;
			std::string derr;
			if (decide(c, sp, (size_t)program, d, prog, e, done, derr) < 0) {
				err = strfmt("study: user %d program %d run %d attempt %d: %s", u + 1,
					  program + 1, run + 1, a + 1, derr.c_str());
				return -EINVAL;
			}
			tr.confirmations += e.confirmed;
		}
		if (!done && a + 1 == up.max_attempts)
			e.outcome = EntryOutcome::Capped;
		if (done)
			tr.final_error = e.error;
		tr.attempts++;
		tr.time_s += e.entry_s + e.response_s;
		if (e.in_baseline) {
			// Without the dialog: the message for an inconsistent program; nothing
			// after one that compiled (it runs).
			tr.baseline_attempts++;
			tr.baseline_time_s += e.entry_s + (e.compiled ? 0 : e.response_s);
		}
		out.entries.push_back(std::move(e));
	}
	tr.capped = !done;
	tr.baseline_capped = !baseline_done;
	tr.entries = (int)out.entries.size() - tr.first_entry;
	out.trials.push_back(tr);
	return 0;
}

} // namespace

const char *to_string(StudyInput i)
{
	return i == StudyInput::Marker ? "marker" : "sector";
}

const char *to_string(EntryOutcome o)
{
	switch (o) {
	case EntryOutcome::Inconsistent:
		return "inconsistent";
	case EntryOutcome::Executed:
		return "executed";
	case EntryOutcome::Redo:
		return "redo";
	case EntryOutcome::Yes:
		return "yes";
	case EntryOutcome::Capped:
		return "capped";
	}
	return "?";
}

std::vector<StudyProgram> study_table83()
{
	return {
	    {canonical_all(robochat_split("FORWARD 3 PICTURE LEFT 3 PICTURE UP GPSFIX GPSBEARING EXECUTE")),
	     false},
	    {canonical_all(
		 robochat_split("FORWARD 9 LEFT 6 FORWARD 9 MOVIE 9 RIGHT 3 SURFACE STOP GPSFIX EXECUTE")),
	     true},
	    {canonical_all(robochat_split("LEFT 6 RIGHT 3 MOVIE 3 TUNETRACKER FOLLOW 6 UP GPSFIX EXECUTE")),
	     false},
	};
}

int study_prepare(const StudyParams &p, const std::string &corpus_path, StudyModel &out,
		  std::string &err)
{
	out.input = p.input;
	out.sector = p.sector;
	out.marker.reset();
	if (p.input == StudyInput::Marker) {
		MarkerInputParams mp = p.marker;
		if (mp.card_order.empty()) {
			TokenMap map;
			if (!map.load(p.tokens_path, err))
				return -EIO;
			if (marker_flipbook_order(map, MarkerFamily::AprilTag, mp.card_order, err) <
			    0)
				return -EINVAL;
		}
		out.marker = std::make_unique<MarkerInput>(mp);
		if (!hmm_train_from_corpus(corpus_path, *out.marker, p.train, out.hmm, out.report,
					   err))
			return -EIO;
		return 0;
	}
	SectorGestureInput in(p.sector);
	if (!hmm_train_from_corpus(corpus_path, in, p.train, out.hmm, out.report, err))
		return -EIO;
	return 0;
}

int study_run(const StudyParams &p, const StudyModel &model, StudyResult &out, std::string &err)
{
	out = StudyResult{};
	int rc = validate(p, err);
	if (rc < 0)
		return rc;
	if (model.input != p.input || (p.input == StudyInput::Marker && !model.marker)) {
		err = "study: the model was prepared for another input";
		return -EINVAL;
	}
	out.input = p.input;
	out.seed = p.seed;
	out.programs = p.programs;
	const SectorGestureInput reader(model.sector);

	// The correct programs: they must compile, be expressible with the input, and their costs
	// are what the users of program 2 were told to expect.
	TaskSimulator sim(p.dialog.cost.tasksim, p.dialog.cost.cost, p.dialog.robochat);
	std::vector<TaskCost> expected(p.programs.size());
	for (size_t i = 0; i < p.programs.size(); i++) {
		const StudyProgram &sp = p.programs[i];
		Program prog;
		RoboChatError e;
		if (!robochat_compile(sp.tokens, prog, e, p.dialog.robochat)) {
			err = strfmt("study: program %zu does not compile: token %d %s: %s", i + 1,
				  e.position, e.token.c_str(), e.message.c_str());
			return -EINVAL;
		}
		for (const std::string &t : sp.tokens) {
			const bool ok = p.input == StudyInput::Marker
					    ? model.marker->vocabulary().index(t) >= 0
					    : sector_index(t) >= 0;
			if (!ok) {
				err = strfmt("study: program %zu: the %s input has no token %s", i + 1,
					  to_string(p.input), t.c_str());
				return -ENOENT;
			}
		}
		sim.simulate(prog, expected[i]);
	}

	DialogEngine engine(model.hmm, p.dialog);
	const TrialContext ctx{p, model, reader, engine, expected};
	for (int u = 0; u < p.users; u++) {
		const UserInput ui = make_user(p, model, u);
		out.users.push_back(ui.user);
		for (size_t pi = 0; pi < p.programs.size(); pi++)
			for (int run = 0; run < p.runs; run++)
				if ((rc = run_trial(ctx, ui, (int)pi, run, out, err)) < 0)
					return rc;
	}

	// The worked error of §8.2.5, drawn carefully (stroke centres, or cards read well).
	const auto worked = canonical_all(robochat_split(kWorkedError));
	std::vector<SoftObservation> wobs;
	bool expressible = true;
	for (const std::string &t : worked) {
		if (p.input == StudyInput::Sector) {
			const int k = sector_index(t);
			expressible &= k >= 0;
			if (k >= 0)
				wobs.push_back(
				    reader.observe(SectorGestureInput::sector_centre_deg(k)));
		} else {
			expressible &= model.marker->vocabulary().index(t) >= 0;
			wobs.push_back(model.marker->observe(t, 0.9));
		}
	}
	std::string werr;
	if (!expressible || engine.evaluate(worked, wobs, out.worked_error, werr) < 0)
		out.worked_error = DialogOutcome{};
	return 0;
}

// ---- measures ----

double StudyMeasures::efr() const
{
	return errors_reached ? double(errors_confirmed) / errors_reached : 1.0;
}
double StudyMeasures::efr_all_errors() const
{
	return errors ? double(errors_confirmed) / errors : 1.0;
}
double StudyMeasures::efr_thesis_ratio() const
{
	return errors ? double(confirmations) / errors : 0.0;
}
double StudyMeasures::false_confirm_rate() const
{
	return correct_no_confirm_expected
		   ? double(false_confirmations) / correct_no_confirm_expected
		   : 0.0;
}
double StudyMeasures::time_overhead() const
{
	return baseline_time_s > 0 ? time_s / baseline_time_s - 1 : 0.0;
}
double StudyMeasures::error_rate() const
{
	return entries ? double(errors) / entries : 0.0;
}

void study_mean_sd(const std::vector<double> &v, double &mean, double &sd)
{
	mean = sd = 0;
	if (v.empty())
		return;
	for (double x : v)
		mean += x;
	mean /= (double)v.size();
	if (v.size() < 2)
		return;
	double s = 0;
	for (double x : v)
		s += (x - mean) * (x - mean);
	sd = std::sqrt(s / double(v.size() - 1));
}

StudyMeasures study_measure(const std::vector<StudyTrial> &trials,
			    const std::vector<StudyEntry> &entries,
			    const std::vector<bool> &expect_confirm, int user, int program)
{
	StudyMeasures m;
	std::vector<double> t, tb, att;
	for (const StudyTrial &tr : trials) {
		if ((user >= 0 && tr.user != user) || (program >= 0 && tr.program != program))
			continue;
		m.trials++;
		m.trials_capped += tr.capped;
		m.trials_final_error += tr.final_error;
		m.baseline_entries += tr.baseline_attempts;
		m.baseline_capped += tr.baseline_capped;
		m.baseline_final_error += tr.baseline_final_error;
		m.time_s += tr.time_s;
		m.baseline_time_s += tr.baseline_time_s;
		t.push_back(tr.time_s);
		tb.push_back(tr.baseline_time_s);
		att.push_back(tr.attempts);
		const bool expects = tr.program >= 0 &&
				     (size_t)tr.program < expect_confirm.size() &&
				     expect_confirm[(size_t)tr.program];
		for (int i = tr.first_entry;
		     i < tr.first_entry + tr.entries && i < (int)entries.size(); i++) {
			const StudyEntry &e = entries[(size_t)i];
			m.entries++;
			m.confirmations += e.confirmed;
			m.slips += e.slips();
			if (e.error) {
				m.errors++;
				if (!e.compiled) {
					m.errors_inconsistent++;
				} else {
					m.errors_reached++;
					m.errors_confirmed += e.confirmed;
					m.errors_executed += !e.confirmed;
					m.errors_accepted +=
					    e.confirmed && e.outcome == EntryOutcome::Yes;
				}
			} else {
				m.correct++;
				if (!expects) {
					m.correct_no_confirm_expected++;
					m.false_confirmations += e.confirmed;
				} else {
					m.missed_confirmations += !e.confirmed;
				}
			}
		}
	}
	study_mean_sd(t, m.trial_time_mean_s, m.trial_time_sd_s);
	study_mean_sd(tb, m.baseline_time_mean_s, m.baseline_time_sd_s);
	study_mean_sd(att, m.attempts_mean, m.attempts_sd);
	return m;
}

StudyMeasures study_measure(const StudyResult &r, int user, int program)
{
	std::vector<bool> expect;
	for (const StudyProgram &p : r.programs)
		expect.push_back(p.expect_confirm);
	return study_measure(r.trials, r.entries, expect, user, program);
}

std::vector<StudyLengthPoint> study_mistakes_by_length(const std::vector<StudyEntry> &entries)
{
	std::vector<int> lengths;
	for (const StudyEntry &e : entries)
		lengths.push_back((int)e.intended.size());
	std::sort(lengths.begin(), lengths.end());
	lengths.erase(std::unique(lengths.begin(), lengths.end()), lengths.end());
	std::vector<StudyLengthPoint> out;
	for (int len : lengths) {
		StudyLengthPoint pt;
		pt.length = len;
		std::vector<double> s;
		for (const StudyEntry &e : entries)
			if ((int)e.intended.size() == len) {
				pt.entries++;
				pt.erroneous += e.error;
				s.push_back(e.slips());
			}
		study_mean_sd(s, pt.slips_mean, pt.slips_sd);
		pt.slips_per_token = len > 0 ? pt.slips_mean / len : 0;
		out.push_back(pt);
	}
	return out;
}

// ---- output ----

namespace {

std::string csv_field(const std::string &s)
{
	if (s.find_first_of(",\"\n") == std::string::npos)
		return s;
	std::string o = "\"";
	for (char c : s)
		o += c == '"' ? std::string("\"\"") : std::string(1, c == '\n' ? ' ' : c);
	return o + "\"";
}

std::string json_string(const std::string &s)
{
	std::string o = "\"";
	for (char c : s) {
		if (c == '"' || c == '\\')
			o += std::string("\\") + c;
		else if ((unsigned char)c < 0x20)
			o += strfmt("\\u%04x", (unsigned)(unsigned char)c);
		else
			o += c;
	}
	return o + "\"";
}

std::string json_number(double v)
{
	return std::isfinite(v) ? strfmt("%.6g", v) : "null";
}

std::string measures_json(const StudyMeasures &m)
{
	std::string s = "{";
	s += strfmt("\"trials\": %d, \"entries\": %d, \"confirmations\": %d, \"errors\": %d, "
		 "\"errors_inconsistent\": %d, \"errors_reached\": %d, \"errors_confirmed\": %d, "
		 "\"errors_executed\": %d, \"errors_accepted\": %d, \"correct\": %d, "
		 "\"correct_no_confirm_expected\": %d, \"false_confirmations\": %d, "
		 "\"missed_confirmations\": %d, "
		 "\"slips\": %d, \"trials_capped\": %d, \"trials_final_error\": %d, "
		 "\"baseline_entries\": %d, "
		 "\"baseline_capped\": %d, \"baseline_final_error\": %d, ",
		 m.trials, m.entries, m.confirmations, m.errors, m.errors_inconsistent,
		 m.errors_reached, m.errors_confirmed, m.errors_executed, m.errors_accepted,
		 m.correct, m.correct_no_confirm_expected, m.false_confirmations,
		 m.missed_confirmations, m.slips, m.trials_capped, m.trials_final_error,
		 m.baseline_entries, m.baseline_capped, m.baseline_final_error);
	s += "\"time_s\": " + json_number(m.time_s) +
	     ", \"baseline_time_s\": " + json_number(m.baseline_time_s);
	s += ", \"trial_time_mean_s\": " + json_number(m.trial_time_mean_s) +
	     ", \"trial_time_sd_s\": " + json_number(m.trial_time_sd_s);
	s += ", \"baseline_time_mean_s\": " + json_number(m.baseline_time_mean_s) +
	     ", \"baseline_time_sd_s\": " + json_number(m.baseline_time_sd_s);
	s += ", \"attempts_mean\": " + json_number(m.attempts_mean) +
	     ", \"attempts_sd\": " + json_number(m.attempts_sd);
	s += ", \"efr\": " + json_number(m.efr()) +
	     ", \"efr_all_errors\": " + json_number(m.efr_all_errors()) +
	     ", \"efr_thesis_ratio\": " + json_number(m.efr_thesis_ratio());
	s += ", \"false_confirm_rate\": " + json_number(m.false_confirm_rate());
	s += ", \"time_overhead\": " + json_number(m.time_overhead()) +
	     ", \"error_rate\": " + json_number(m.error_rate());
	return s + "}";
}

} // namespace

int study_write_csv(const StudyResult &r, const std::string &path, std::string &err)
{
	std::ofstream f(path, std::ios::binary);
	if (!f) {
		err = path + ": cannot write";
		return -EIO;
	}
	f << "user,program,run,attempt,intended,read,slips,error,compiled,confirmed,chosen,outcome,"
	     "baseline,reasons,"
	     "entry_s,response_s,time_s\n";
	for (const StudyEntry &e : r.entries) {
		f << e.user + 1 << ',' << e.program + 1 << ',' << e.run + 1 << ',' << e.attempt + 1
		  << ',' << csv_field(robochat_join(e.intended)) << ',' << csv_field(robochat_join(e.read)) << ','
		  << e.slips() << ',' << int(e.error) << ',' << int(e.compiled) << ','
		  << int(e.confirmed) << ',' << csv_field(robochat_join(e.chosen)) << ','
		  << to_string(e.outcome) << ',' << int(e.in_baseline) << ','
		  << csv_field(e.reasons) << ','
		  << strfmt("%.2f,%.2f,%.2f", e.entry_s, e.response_s, e.entry_s + e.response_s)
		  << '\n';
	}
	f.close();
	if (!f) {
		err = path + ": write failed";
		return -EIO;
	}
	return 0;
}

std::string study_summary_json(const StudyResult &r, const StudyParams &p)
{
	std::string s = "{";
	s += strfmt("\"input\": \"%s\", \"users\": %d, \"runs\": %d, \"seed\": %llu, ",
		 to_string(r.input), p.users, p.runs, (unsigned long long)r.seed);
	s += strfmt("\"sigma_deg\": [%g, %g], \"quality\": [%g, %g], \"max_attempts\": %d, ",
		 p.user.sigma_min_deg, p.user.sigma_max_deg, p.user.quality_min, p.user.quality_max,
		 p.user.max_attempts);
	s += "\"overall\": " + measures_json(study_measure(r));
	s += ", \"programs\": [";
	for (size_t i = 0; i < r.programs.size(); i++) {
		s += std::string(i ? ", " : "") + "{\"program\": " + std::to_string(i + 1) +
		     ", \"tokens\": " + json_string(robochat_join(r.programs[i].tokens)) +
		     ", \"expect_confirm\": " + (r.programs[i].expect_confirm ? "true" : "false") +
		     ", \"measures\": " + measures_json(study_measure(r, -1, (int)i)) + "}";
	}
	s += "], \"users_detail\": [";
	for (size_t i = 0; i < r.users.size(); i++) {
		const StudyUser &u = r.users[i];
		s += std::string(i ? ", " : "") + "{\"user\": " + std::to_string(u.id + 1);
		s += ", \"sigma_deg\": " + json_number(u.sigma_deg) +
		     ", \"slip_scale\": " + json_number(u.slip_scale);
		s += ", \"token_s\": " + json_number(u.token_s) +
		     ", \"p_omit\": " + json_number(u.p_omit) +
		     ", \"p_insert\": " + json_number(u.p_insert);
		s += ", \"measures\": " + measures_json(study_measure(r, u.id, -1)) + "}";
	}
	s += "], \"mistakes_by_length\": [";
	const auto pts = study_mistakes_by_length(r.entries);
	for (size_t i = 0; i < pts.size(); i++)
		s += std::string(i ? ", " : "") +
		     strfmt("{\"length\": %d, \"entries\": %d, \"erroneous\": %d, ", pts[i].length,
			 pts[i].entries, pts[i].erroneous) +
		     "\"slips_mean\": " + json_number(pts[i].slips_mean) +
		     ", \"slips_sd\": " + json_number(pts[i].slips_sd) +
		     ", \"slips_per_token\": " + json_number(pts[i].slips_per_token) + "}";
	s += "]}";
	return s;
}

std::string study_summary_text(const StudyResult &r)
{
	std::string s;
	const StudyMeasures all = study_measure(r);
	s += strfmt("user study (%s input, %zu users, seed %llu): %d trials, %d entries\n",
		 to_string(r.input), r.users.size(), (unsigned long long)r.seed, all.trials,
		 all.entries);
	s += "program  confirm?  attempts     confirms  errors  reached  confirmed  ran-unconf "
	     "false-conf  "
	     "time with (s)   time without (s)  overhead\n";
	for (size_t i = 0; i <= r.programs.size(); i++) {
		const bool total = i == r.programs.size();
		const StudyMeasures m = total ? all : study_measure(r, -1, (int)i);
		s +=
		    strfmt("%-7s  %-8s  %4.2f+-%4.2f  %8d  %6d  %7d  %9d  %9d  %4d/%-5d  "
			"%6.1f+-%-6.1f  %6.1f+-%-6.1f    %+5.1f%%\n",
			total ? "all" : std::to_string(i + 1).c_str(),
			total ? "" : (r.programs[i].expect_confirm ? "yes" : "no"), m.attempts_mean,
			m.attempts_sd, m.confirmations, m.errors, m.errors_reached,
			m.errors_confirmed, m.errors_executed, m.false_confirmations,
			m.correct_no_confirm_expected, m.trial_time_mean_s, m.trial_time_sd_s,
			m.baseline_time_mean_s, m.baseline_time_sd_s, 100 * m.time_overhead());
	}
	s += strfmt("EFR (errors confirmed / errors that reached the dialog): %.1f%% (%d/%d; thesis "
		 "Fig. 8.11: 72.8%%)\n",
		 100 * all.efr(), all.errors_confirmed, all.errors_reached);
	s += strfmt(
	    "errors confirmed / all erroneous entries (inconsistent ones too): %.1f%% (%d/%d)\n",
	    100 * all.efr_all_errors(), all.errors_confirmed, all.errors);
	s += strfmt("thesis ratio (confirmations / erroneous entries): %.1f%% (%d/%d)\n",
		 100 * all.efr_thesis_ratio(), all.confirmations, all.errors);
	s += strfmt("false confirmations (correct programs 1 and 3 confirmed): %.1f%% (%d/%d)\n",
		 100 * all.false_confirm_rate(), all.false_confirmations,
		 all.correct_no_confirm_expected);
	s += strfmt("erroneous entries: %.1f%% (%d/%d; %d did not compile); wrong programs run: %d "
		 "with the dialog "
		 "(%d confirmed and accepted), %d without\n",
		 100 * all.error_rate(), all.errors, all.entries, all.errors_inconsistent,
		 all.errors_executed + all.errors_accepted, all.errors_accepted,
		 all.baseline_final_error);
	s += strfmt("programming time: %+.1f%% with confirmations (thesis: about +50%%); trials "
		 "capped: %d\n",
		 100 * all.time_overhead(), all.trials_capped);
	s += "mistakes by program length:";
	for (const StudyLengthPoint &pt : study_mistakes_by_length(r.entries))
		s += strfmt(" %d tokens %.2f+-%.2f slips (%d/%d entries wrong);", pt.length,
			 pt.slips_mean, pt.slips_sd, pt.erroneous, pt.entries);
	s += "\n";
	return s;
}

// ---- the program ----

const char *study_usage()
{
	return "usage: divebuddy-study [options]\n"
	       "Simulate the thesis's user study of confirmations (§8.2): N users enter Table "
	       "8.3's three\n"
	       "programs R times each through an error-prone input; the dialog engine decides on "
	       "each.\n"
	       "Prints a summary table; with --out-dir also writes entries.csv, summary.json and "
	       "the plots.\n"
	       "\n"
	       "  --users N            simulated users (default 10, as in the thesis)\n"
	       "  --runs N             runs of each program per user (default 3)\n"
	       "  --seed N             random seed (default 1); the same seed gives the same "
	       "study\n"
	       "  --input sector|marker  mouse strokes on 18 sectors of 20 deg (default, the "
	       "thesis's)\n"
	       "                       or fiducial cards from the flipbook\n"
	       "  --sigma-deg A:B      sector input: each user's angular noise (1 s.d.) is drawn\n"
	       "                       uniformly in [A, B] degrees (default 2:5)\n"
	       "  --quality A:B        marker input: each card's read quality, uniform in [A, B]\n"
	       "                       (default 0.7:1)\n"
	       "  --out-dir DIR        write entries.csv, summary.json and fig*.png into DIR "
	       "(created)\n"
	       "  --corpus FILE        the language model's programs (default "
	       "config/robochat-corpus.txt)\n"
	       "  --dialog-config FILE the cost model (default config/dialog.ini, if it exists)\n"
	       "  -h, --help           this text\n"
	       "\n"
	       "Exit status: 0 done, 1 a file cannot be read or written, 2 a usage error.\n";
}

namespace {

bool parse_int(const char *s, long lo, long hi, long &out)
{
	if (!s || !*s)
		return false;
	char *end = nullptr;
	errno = 0;
	long v = std::strtol(s, &end, 10);
	if (errno || *end || v < lo || v > hi)
		return false;
	out = v;
	return true;
}

// "A:B", or "A" for A:A.
bool parse_range(const std::string &s, double &lo, double &hi)
{
	const size_t c = s.find(':');
	if (c == std::string::npos)
		return text_number(s, lo) && text_number(s, hi);
	return text_number(s.substr(0, c), lo) && text_number(s.substr(c + 1), hi);
}

int mkdirs(const std::string &dir)
{
	std::string cur;
	std::istringstream in(dir);
	if (!dir.empty() && dir[0] == '/')
		cur = "/";
	for (std::string part; std::getline(in, part, '/');) {
		if (part.empty())
			continue;
		cur += part + "/";
		if (::mkdir(cur.c_str(), 0777) < 0 && errno != EEXIST)
			return -errno;
	}
	struct stat st;
	return ::stat(dir.c_str(), &st) == 0 && S_ISDIR(st.st_mode) ? 0 : -ENOTDIR;
}

bool file_exists(const std::string &path)
{
	struct stat st;
	return ::stat(path.c_str(), &st) == 0;
}

} // namespace

int study_parse_args(int argc, char **argv, StudyCli &out, std::string &err)
{
	out = StudyCli{};
	for (int i = 1; i < argc; i++) {
		const std::string a = argv[i];
		auto value = [&](const char *what) -> const char * {
			if (i + 1 >= argc) {
				err = a + " needs a value: " + what;
				return nullptr;
			}
			return argv[++i];
		};
		long n = 0;
		if (a == "-h" || a == "--help") {
			out.help = true;
		} else if (a == "--users" || a == "--runs") {
			const char *v = value("a whole number, 1 to 10000");
			if (!v)
				return -EINVAL;
			if (!parse_int(v, 1, 10000, n)) {
				err = a + " '" + v +
				      "': give a whole number from 1 to 10000, e.g. " + a + " 10";
				return -EINVAL;
			}
			(a == "--users" ? out.users : out.runs) = (int)n;
		} else if (a == "--seed") {
			const char *v = value("a whole number >= 0");
			if (!v)
				return -EINVAL;
			char *end = nullptr;
			errno = 0;
			unsigned long long s = std::strtoull(v, &end, 10);
			if (!*v || *end || errno || v[0] == '-') {
				err = std::string("--seed '") + v +
				      "': give a whole number >= 0, e.g. --seed 1";
				return -EINVAL;
			}
			out.seed = s;
		} else if (a == "--input") {
			const char *v = value("sector or marker");
			if (!v)
				return -EINVAL;
			if (!std::strcmp(v, "sector"))
				out.input = StudyInput::Sector;
			else if (!std::strcmp(v, "marker"))
				out.input = StudyInput::Marker;
			else {
				err = std::string("--input '") + v +
				      "': give sector (mouse strokes) or marker (cards)";
				return -EINVAL;
			}
		} else if (a == "--sigma-deg" || a == "--quality") {
			const bool sig = a == "--sigma-deg";
			const double top = sig ? 90 : 1;
			const char *v = value(sig ? "A:B, degrees, 0 <= A <= B <= 90"
						  : "A:B, 0 <= A <= B <= 1");
			if (!v)
				return -EINVAL;
			double lo = 0, hi = 0;
			if (!parse_range(v, lo, hi) || lo < 0 || hi < lo || hi > top) {
				err = a + " '" + v + "': give A:B with 0 <= A <= B <= " +
				      (sig ? "90 (degrees), e.g. --sigma-deg 2:5"
					   : "1, e.g. --quality 0.5:1");
				return -EINVAL;
			}
			if (sig)
				out.sigma_min_deg = lo, out.sigma_max_deg = hi;
			else
				out.quality_min = lo, out.quality_max = hi;
		} else if (a == "--out-dir" || a == "--corpus" || a == "--dialog-config") {
			const char *v = value(a == "--out-dir" ? "a directory" : "a file");
			if (!v)
				return -EINVAL;
			if (!*v) {
				err = a + ": the path is empty";
				return -EINVAL;
			}
			if (a == "--out-dir")
				out.out_dir = v;
			else if (a == "--corpus")
				out.corpus = v;
			else
				out.dialog_config = v, out.dialog_config_given = true;
		} else {
			err = "unknown option '" + a + "' (see --help)";
			return -EINVAL;
		}
	}
	return 0;
}

int study_main(int argc, char **argv)
{
	StudyCli cli;
	std::string err;
	if (study_parse_args(argc, argv, cli, err) < 0) {
		std::fprintf(stderr,
			     "divebuddy-study: %s\n(divebuddy-study --help lists the options)\n",
			     err.c_str());
		return 2;
	}
	if (cli.help) {
		std::fputs(study_usage(), stdout);
		return 0;
	}
	StudyParams p;
	p.users = cli.users;
	p.runs = cli.runs;
	p.seed = cli.seed;
	p.input = cli.input;
	p.user.sigma_min_deg = cli.sigma_min_deg;
	p.user.sigma_max_deg = cli.sigma_max_deg;
	p.user.quality_min = cli.quality_min;
	p.user.quality_max = cli.quality_max;
	if (cli.dialog_config_given || file_exists(cli.dialog_config)) {
		if (!dialog_cost_config_load(cli.dialog_config, p.dialog.cost, err)) {
			std::fprintf(stderr, "divebuddy-study: %s\n", err.c_str());
			return 1;
		}
	}
	StudyModel model;
	if (study_prepare(p, cli.corpus, model, err) < 0) {
		std::fprintf(stderr, "divebuddy-study: %s\n", err.c_str());
		return 1;
	}
	StudyResult r;
	if (study_run(p, model, r, err) < 0) {
		std::fprintf(stderr, "divebuddy-study: %s\n", err.c_str());
		return 1;
	}
	std::fputs(study_summary_text(r).c_str(), stdout);
	if (cli.out_dir.empty())
		return 0;
	if (int rc = mkdirs(cli.out_dir); rc < 0) {
		std::fprintf(stderr, "divebuddy-study: --out-dir %s: cannot create it (%s)\n",
			     cli.out_dir.c_str(), std::strerror(-rc));
		return 1;
	}
	const std::string dir = cli.out_dir + "/";
	if (study_write_csv(r, dir + "entries.csv", err) < 0) {
		std::fprintf(stderr, "divebuddy-study: %s\n", err.c_str());
		return 1;
	}
	{
		std::ofstream f(dir + "summary.json", std::ios::binary);
		f << study_summary_json(r, p) << "\n";
		f.close();
		if (!f) {
			std::fprintf(stderr, "divebuddy-study: %ssummary.json: cannot write\n",
				     dir.c_str());
			return 1;
		}
	}
	std::vector<std::string> written;
	if (study_plot_all(r, cli.out_dir, "fig", written, err,
			   p.dialog.cost.decision.likely_fraction) < 0) {
		std::fprintf(stderr, "divebuddy-study: %s\n", err.c_str());
		return 1;
	}
	std::printf("wrote %sentries.csv, %ssummary.json", dir.c_str(), dir.c_str());
	for (const std::string &w : written)
		std::printf(", %s", w.c_str());
	std::printf("\n");
	return 0;
}

} // namespace db::vision
