// SPDX-License-Identifier: Apache-2.0
//
// The risk-uncertainty dialog (docs/dialog.md): N best -> compile -> simulate -> decide, and the
// conversation around it.
#include "dialog.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <limits>

namespace db::vision {

// ---- the engine ----

struct DialogEngine::Impl {
	Hmm hmm;
	DialogParams p;
	TaskSimulator sim;
	Impl(const Hmm &h, const DialogParams &prm) : hmm(h), p(prm), sim(prm.cost.tasksim, prm.cost.cost, prm.robochat) {}

	// log P(tokens, observations) along the alignment that reads each token as itself: the
	// language model (Π, A), each position's evidence through B (its weights normalised, as
	// hmm_nbest does) and, with the edit model, no omission and no insertion at each token.
	double read_log_prob(const std::vector<std::string> &tokens, const std::vector<SoftObservation> &obs) const
	{
		const Vocabulary &v = hmm.vocabulary();
		const EditModel &em = hmm.edits();
		const bool edits = p.nbest.use_edits && (em.p_omit > 0 || em.p_insert > 0);
		const double per_token = edits ? std::log1p(-em.p_omit) + std::log1p(-em.p_insert) : 0;
		double lp = 0;
		int prev = -1;
		for (size_t i = 0; i < tokens.size(); i++) {
			const int s = v.index(tokens[i]);
			if (s < 0)
				return -std::numeric_limits<double>::infinity();
			lp += std::log(prev < 0 ? hmm.pi()[(size_t)s] : hmm.a()[(size_t)prev][(size_t)s]);
			double sum = 0, ev = 0;
			for (const TokenWeight &tw : obs[i]) {
				const int k = v.index(tw.token);
				if (k < 0 || !(tw.weight > 0))
					continue;
				sum += tw.weight;
				ev += tw.weight * hmm.b()[(size_t)s][(size_t)k];
			}
			lp += (sum > 0 ? std::log(ev / sum) : 0) + per_token;
			prev = s;
		}
		return lp;
	}

	// Compile tokens; the grammar's verdict for the N-best search.  A program ends at its one
	// EXECUTE (robochat_compile alone would ignore what follows the first).
	bool compiles(const std::vector<std::string> &tokens, Program *out) const
	{
		if (tokens.empty() || std::count(tokens.begin(), tokens.end(), std::string("EXECUTE")) != 1 ||
		    tokens.back() != "EXECUTE")
			return false;
		Program prog;
		RoboChatError e;
		if (!robochat_compile(tokens, prog, e, p.robochat))
			return false;
		if (out)
			*out = std::move(prog);
		return true;
	}
};

DialogEngine::DialogEngine(const Hmm &hmm, const DialogParams &p) : impl_(std::make_unique<Impl>(hmm, p)) {}
DialogEngine::~DialogEngine() = default;
const DialogParams &DialogEngine::params() const { return impl_->p; }
const Hmm &DialogEngine::hmm() const { return impl_->hmm; }

int DialogEngine::evaluate(const std::vector<std::string> &read_in, const std::vector<SoftObservation> &obs_in,
			   DialogOutcome &out, std::string &err, const Program *read_program, const TaskStart &start)
{
	Impl &m = *impl_;
	out = DialogOutcome{};
	if (read_in.empty()) {
		err = "dialog: no tokens to decide on";
		return -EINVAL;
	}
	if (!obs_in.empty() && obs_in.size() != read_in.size()) {
		err = "dialog: " + std::to_string(obs_in.size()) + " observations for " + std::to_string(read_in.size()) +
		      " tokens";
		return -EINVAL;
	}
	std::vector<std::string> read(read_in.size());
	for (size_t i = 0; i < read_in.size(); i++)
		if (!Vocabulary::canonical(read_in[i], read[i])) {
			err = "dialog: token " + std::to_string(i) + " '" + read_in[i] + "' is not a RoboChat token";
			return -ENOENT;
		}
	const std::vector<SoftObservation> obs = obs_in.empty() ? hard_observations(read) : obs_in;

	// The N best the grammar accepts.
	NBestParams np = m.p.nbest;
	np.accept = [&m](const std::vector<std::string> &t) { return m.compiles(t, nullptr); };
	int rc = hmm_nbest(m.hmm, obs, np, out.nbest, err);
	if (rc < 0)
		return rc;
	out.read = read;

	// Candidates: the hypotheses, plus the program as read when the search did not reach it (its
	// score from a search that accepts only it), so that it is always weighed.
	std::vector<Hypothesis> hyps = std::move(out.nbest.hypotheses);
	out.nbest.hypotheses.clear();
	int observed = -1;
	for (size_t i = 0; i < hyps.size(); i++)
		if (hyps[i].tokens == read)
			observed = int(i);
	Program read_compiled;
	const bool read_ok = read_program ? true : m.compiles(read, &read_compiled);
	if (observed < 0 && read_ok) {
		// The search did not reach it: score it along the alignment in which every token was
		// read as itself (a lower bound of its sum over alignments, so never flattered).
		Hypothesis h;
		h.tokens = read;
		h.log_prob = h.log_prob_all = m.read_log_prob(read, obs);
		hyps.push_back(std::move(h));
		observed = int(hyps.size()) - 1;
	}
	double top = -std::numeric_limits<double>::infinity();
	for (const Hypothesis &h : hyps)
		top = std::max(top, h.log_prob_all);
	double z = 0;
	for (const Hypothesis &h : hyps)
		z += std::exp(h.log_prob_all - top);

	TaskStart st = start;
	for (size_t i = 0; i < hyps.size(); i++) {
		Candidate c;
		c.tokens = hyps[i].tokens;
		c.likelihood = z > 0 ? std::exp(hyps[i].log_prob_all - top) / z : 0;
		bool ok = int(i) == observed && read_program ? (c.program = *read_program, true) : m.compiles(c.tokens, &c.program);
		if (ok)
			m.sim.simulate(c.program, c.cost, st);
		out.candidates.push_back(std::move(c));
	}
	out.observed = observed;
	out.decision = decision_make(out.candidates, observed, m.p.cost.decision, read);
	if (!(z > 0) || !std::isfinite(z)) {
		// No candidate has a probability the model can tell from zero (a model file with
		// zeros): nothing was weighed, so ask.
		out.decision.confirm = true;
		out.decision.reasons.insert(out.decision.reasons.begin(),
					    {-1, "", "the language model gives every reading probability 0"});
		out.decision.summary = "CONFIRM? program not assessed";
	}
	return 0;
}

// ---- the conversation ----

const char *to_string(DialogEventKind k)
{
	switch (k) {
	case DialogEventKind::None: return "none";
	case DialogEventKind::Token: return "token";
	case DialogEventKind::Error: return "error";
	case DialogEventKind::Reset: return "reset";
	case DialogEventKind::Confirm: return "confirm";
	case DialogEventKind::Run: return "run";
	case DialogEventKind::Discarded: return "discarded";
	case DialogEventKind::Stop: return "stop";
	}
	return "?";
}

namespace {

// At most kSayTextMax printable characters, the end kept when it must be cut (the newest tokens
// are the ones the diver is checking).
std::string fit_tail(const std::string &s)
{
	std::string o;
	for (char c : s)
		o += (c >= 32 && c < 127) ? c : '?';
	if (o.size() > kSayTextMax)
		o = ".." + o.substr(o.size() - (kSayTextMax - 2));
	return o;
}

std::string fit(const std::string &s)
{
	std::string o;
	for (char c : s) {
		if (o.size() >= kSayTextMax)
			break;
		o += (c >= 32 && c < 127) ? c : '?';
	}
	return o;
}

} // namespace

struct DialogSession::Impl {
	DialogEngine &engine;
	const MarkerInput *input;
	RoboChatCompiler compiler;
	RoboChatInterpreter interp;
	std::vector<std::string> entered;
	std::vector<SoftObservation> obs;
	bool tuned = false, gps_fixed = false;
	// awaiting an answer: the program as read, compiled, and its decision
	bool pending = false;
	Program pending_program;
	std::vector<std::string> pending_tokens;
	std::shared_ptr<const DialogOutcome> pending_outcome;

	Impl(DialogEngine &e, const MarkerInput *in)
		: engine(e), input(in), compiler(e.params().robochat), interp(e.params().robochat)
	{
	}

	void clear_entry()
	{
		entered.clear();
		obs.clear();
	}

	// Run prog: its commands with the shared variables as they stand (they keep their new values).
	DialogEvent run(const Program &prog, const std::vector<std::string> &tokens,
			std::shared_ptr<const DialogOutcome> outcome, const std::string &why)
	{
		DialogEvent ev;
		CommandRecorder rec;
		RoboChatError e;
		if (!interp.run(prog, rec, e)) {
			ev.kind = DialogEventKind::Error;
			ev.say_kind = SayKind::Info;
			ev.say = fit("ERROR at " + std::to_string(e.position) + " " + e.token + ": " + e.message);
			ev.console = "program cannot run: token " + std::to_string(e.position) + " " + e.token + ": " +
				     e.message;
			return ev;
		}
		ev.kind = DialogEventKind::Run;
		ev.commands = std::move(rec.commands);
		ev.tokens = tokens;
		ev.outcome = std::move(outcome);
		ev.say_kind = SayKind::Program;
		ev.say = fit("RUN " + std::to_string(ev.commands.size()) + " commands" + why);
		ev.console = "run: " + robochat_join(tokens) + " (" + std::to_string(ev.commands.size()) + " commands" + why + ")";
		return ev;
	}
};

DialogSession::DialogSession(DialogEngine &engine, const MarkerInput *input)
	: impl_(std::make_unique<Impl>(engine, input))
{
}
DialogSession::~DialogSession() = default;
bool DialogSession::awaiting_answer() const { return impl_->pending; }
const std::vector<std::string> &DialogSession::entered() const { return impl_->entered; }
void DialogSession::set_start(bool tuned, bool gps_fixed)
{
	impl_->tuned = tuned;
	impl_->gps_fixed = gps_fixed;
}

DialogEvent DialogSession::feed(const std::string &token, double quality)
{
	Impl &m = *impl_;
	DialogEvent ev;
	Token tk;
	const bool known = robochat_lex(token, tk);

	// While a program runs, STOP and RESET interrupt it; every other card waits.
	if (running_) {
		if (known && (tk.kind == TokenKind::Reset || (tk.kind == TokenKind::Action && tk.action == Action::Stop))) {
			ev.kind = DialogEventKind::Stop;
			ev.say_kind = SayKind::Info;
			ev.say = fit(std::string(tk.kind == TokenKind::Reset ? "RESET" : "STOP") + ": program stopped");
			ev.console = ev.say;
			m.compiler.reset();
			m.clear_entry();
			return ev;
		}
		ev.kind = DialogEventKind::None;
		ev.say_kind = SayKind::Info;
		ev.say = fit("busy: " + token + " ignored (STOP/RESET)");
		ev.console = "token " + token + " ignored while a program runs: show STOP or RESET to interrupt it";
		return ev;
	}

	// Awaiting an answer: YES runs the program as read, NO drops it, RESET too; any other card
	// drops it and starts the next program (the diver reprogramming, as the thesis's users did).
	if (m.pending && known && (tk.kind == TokenKind::Yes || tk.kind == TokenKind::No || tk.kind == TokenKind::Reset)) {
		m.pending = false;
		auto outcome = std::move(m.pending_outcome);
		if (tk.kind == TokenKind::Yes)
			return m.run(m.pending_program, m.pending_tokens, std::move(outcome), ", confirmed");
		ev.kind = tk.kind == TokenKind::No ? DialogEventKind::Discarded : DialogEventKind::Reset;
		ev.say_kind = SayKind::Info;
		ev.say = tk.kind == TokenKind::No ? "NO: program dropped, enter it again" : "RESET: program dropped";
		ev.console = ev.say + ": " + robochat_join(m.pending_tokens);
		ev.outcome = std::move(outcome);
		return ev;
	}
	if (m.pending) {
		m.pending = false;
		m.pending_outcome.reset();
		ev.console = "unconfirmed program dropped: " + robochat_join(m.pending_tokens) + "; ";
	}

	FeedResult r = m.compiler.feed(token);
	switch (r.kind) {
	case FeedResult::Accepted: {
		m.entered.push_back(token);
		m.obs.push_back(m.input ? m.input->observe(token, quality) : hard_observation(token));
		ev.kind = DialogEventKind::Token;
		ev.say_kind = SayKind::Program;
		ev.say = fit_tail(robochat_join(m.entered));
		ev.console += "program: " + robochat_join(m.entered);
		return ev;
	}
	case FeedResult::Reset:
		m.clear_entry();
		ev.kind = DialogEventKind::Reset;
		ev.say_kind = SayKind::Clear;
		ev.say = "RESET";
		ev.console += "RESET: program discarded";
		return ev;
	case FeedResult::Answer:
		ev.kind = DialogEventKind::None;
		ev.say_kind = SayKind::Info;
		ev.say = fit(token + ": nothing to answer");
		ev.console += ev.say;
		return ev;
	case FeedResult::Error: {
		m.clear_entry();
		ev.kind = DialogEventKind::Error;
		ev.say_kind = SayKind::Info;
		ev.say = fit("ERROR " + std::to_string(r.error.position) + " " + r.error.token + ": " + r.error.message);
		ev.console += "error at token " + std::to_string(r.error.position) + " (" + r.error.token +
			      "): " + r.error.message + "; the program is discarded, enter it again";
		return ev;
	}
	case FeedResult::Executed:
		break;
	}

	// EXECUTE: decide.
	m.entered.push_back(token);
	m.obs.push_back(m.input ? m.input->observe(token, quality) : hard_observation(token));
	std::vector<std::string> tokens = std::move(m.entered);
	std::vector<SoftObservation> obs = std::move(m.obs);
	m.clear_entry();
	if (r.program.code.empty()) {
		ev.kind = DialogEventKind::None;
		ev.say_kind = SayKind::Info;
		ev.say = "EXECUTE: empty program";
		ev.console += ev.say;
		return ev;
	}
	auto outcome = std::make_shared<DialogOutcome>();
	TaskStart start;
	start.tuned = m.tuned;
	start.gps_fixed = m.gps_fixed;
	start.interpreter = &m.interp;
	std::string err;
	if (m.engine.evaluate(tokens, obs, *outcome, err, &r.program, start) < 0) {
		// The model cannot weigh it (a token it does not hold): ask, never run unweighed.
		outcome->decision = Decision{};
		outcome->decision.reasons.push_back({-1, "", "the dialog could not weigh it: " + err});
		outcome->decision.summary = "CONFIRM? program not assessed";
		outcome->decision.detail = "decision: CONFIRM: " + err + "\n";
	}
	// Only the program as read is ever run, so it must be the one decided on: a decision for
	// another reading (DecisionParams::confirm_if_differs off) asks too.
	if (!outcome->decision.confirm && outcome->decision.chosen == outcome->observed)
		return m.run(r.program, tokens, std::move(outcome), "");
	m.pending = true;
	m.pending_program = std::move(r.program);
	m.pending_tokens = tokens;
	ev.kind = DialogEventKind::Confirm;
	ev.say_kind = SayKind::Prompt;
	ev.say = fit(outcome->decision.summary);
	ev.console += "confirm? " + robochat_join(tokens) + "\n" + outcome->decision.detail + "show YES to run it, NO to drop it";
	ev.tokens = tokens;
	ev.outcome = std::move(outcome);
	m.pending_outcome = ev.outcome;
	return ev;
}

} // namespace db::vision
