// SPDX-License-Identifier: Apache-2.0
// The dialog's decision function and config/dialog.ini (vision/decision.h, docs/dialog-cost.md).
#include "decision.h"
#include "strfmt.h"

#include <algorithm>
#include <cctype>
#include <cstdarg>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstring>
#include <limits>

#include "db_config.h"

namespace db::vision {

namespace {

// A number for a sentence: 16.2, 43, 0.35.
std::string num(double v)
{
	if (!std::isfinite(v))
		return "inf";
	double a = std::fabs(v);
	if (a >= 100 || std::fabs(a - std::round(a)) < 1e-6)
		return strfmt("%.0f", v);
	return strfmt(a >= 10 ? "%.1f" : "%.2g", v);
}

bool is_digit_token(const std::string &t) { return t.size() == 1 && t[0] >= '0' && t[0] <= '9'; }

// The token as the language sees it, so "LEFT" and "TURN_LEFT" are the same card.
std::string canon(const std::string &name)
{
	Token t;
	if (robochat_lex(name, t)) {
		switch (t.kind) {
		case TokenKind::Digit: return std::to_string(t.digit);
		case TokenKind::Action: return to_string(t.action);
		case TokenKind::Variable: return to_string(t.var);
		default: break;
		}
	}
	std::string s;
	for (char c : name)
		s += c == ' ' ? '_' : char(std::toupper((unsigned char)c));
	return s;
}

bool takes_number(const std::string &name)
{
	Token t;
	return robochat_lex(name, t) && t.kind == TokenKind::Action && param_kind(t.action) != ParamKind::None;
}

// The action token whose number the digit at position i is part of; -1 if none.
int number_owner(const std::vector<std::string> &tokens, int i)
{
	int a = i;
	while (a >= 0 && is_digit_token(tokens[size_t(a)]))
		a--;
	if (a >= 0 && a < i && takes_number(tokens[size_t(a)]))
		return a; // the thesis's form: FORWARD, 9
	int b = i;
	while (b < int(tokens.size()) && is_digit_token(tokens[size_t(b)]))
		b++;
	if (b > i && b < int(tokens.size()) && takes_number(tokens[size_t(b)]))
		return b; // RPN form: 9, FORWARD
	return -1;
}

const Command *command_at(const TaskCost &c, int position)
{
	for (const Command &cmd : c.commands)
		if (cmd.position == position)
			return &cmd;
	return nullptr;
}

// The DEPTH token that set the depth a command went down to (it was not UP/DOWN): the last
// DEPTH before the command; -1 if none.
int depth_setter(const std::vector<std::string> &tokens, const Command &c)
{
	if (c.action == Action::Down || c.action == Action::Up)
		return -1;
	for (int i = std::min(c.position, int(tokens.size())) - 1; i >= 0; i--)
		if (canon(tokens[size_t(i)]) == "DEPTH")
			return i;
	return -1;
}

// Edit alignment of the read tokens against the chosen's (Levenshtein on canon()).
struct Edit {
	enum Kind { Match, Substitute, Delete /* read has it */, Insert /* chosen has it */ } kind;
	int read = -1, chosen = -1; // positions; Insert: read = where it would go
};

std::vector<Edit> align(const std::vector<std::string> &r, const std::vector<std::string> &c)
{
	size_t n = r.size(), m = c.size();
	std::vector<std::string> rc(n), cc(m);
	for (size_t i = 0; i < n; i++)
		rc[i] = canon(r[i]);
	for (size_t j = 0; j < m; j++)
		cc[j] = canon(c[j]);
	std::vector<int> d((n + 1) * (m + 1));
	auto at = [&](size_t i, size_t j) -> int & { return d[i * (m + 1) + j]; };
	for (size_t i = 0; i <= n; i++)
		at(i, 0) = int(i);
	for (size_t j = 0; j <= m; j++)
		at(0, j) = int(j);
	for (size_t i = 1; i <= n; i++)
		for (size_t j = 1; j <= m; j++)
			at(i, j) = std::min({at(i - 1, j - 1) + (rc[i - 1] == cc[j - 1] ? 0 : 1), at(i - 1, j) + 1,
					     at(i, j - 1) + 1});
	std::vector<Edit> out;
	size_t i = n, j = m;
	while (i > 0 || j > 0) {
		if (i > 0 && j > 0 && at(i, j) == at(i - 1, j - 1) + (rc[i - 1] == cc[j - 1] ? 0 : 1)) {
			out.push_back({rc[i - 1] == cc[j - 1] ? Edit::Match : Edit::Substitute, int(i - 1), int(j - 1)});
			i--, j--;
		} else if (i > 0 && at(i, j) == at(i - 1, j) + 1) {
			out.push_back({Edit::Delete, int(i - 1), -1});
			i--;
		} else {
			out.push_back({Edit::Insert, int(i), int(j - 1)});
			j--;
		}
	}
	std::reverse(out.begin(), out.end());
	return out;
}

// A short name for the OLED.
const char *short_name(const std::string &assessor)
{
	if (assessor == "total_distance") return "path";
	if (assessor == "farthest_distance") return "range";
	if (assessor == "execution_time") return "time";
	if (assessor == "average_distance") return "avg range";
	if (assessor == "depth") return "depth";
	return assessor.c_str();
}

std::string oled(const std::string &s)
{
	std::string o;
	for (char c : s) {
		if (o.size() >= kDecisionSummaryMax)
			break;
		o += (c >= 32 && c < 127) ? c : '?';
	}
	return o;
}

// A position in a program's tokens to one in the program as read (to_read empty: the same).
int map_pos(const std::vector<int> &to_read, int pos)
{
	return pos >= 0 && pos < int(to_read.size()) ? to_read[size_t(pos)] : pos;
}

std::string command_label(const std::vector<std::string> &tokens, int pos)
{
	std::string l = decision_token_label(tokens, pos);
	return l.empty() ? std::string("command") : l;
}

// One reason per missing prerequisite of cost (a program of tokens); none already given.
void prerequisite_reasons(const TaskCost &cost, const std::vector<std::string> &tokens, const std::vector<int> &to_read,
			  const std::string &prefix, std::vector<Reason> &out, std::string &oled)
{
	for (const TaskIssue &is : cost.issues) {
		std::string tok = is.position >= 0 && is.position < int(tokens.size()) ? tokens[size_t(is.position)]
										       : to_string(is.action);
		Reason r{map_pos(to_read, is.position), tok, prefix + is.why};
		bool given = std::any_of(out.begin(), out.end(), [&](const Reason &x) {
			return x.position == r.position && x.why.size() >= is.why.size() &&
			       x.why.compare(x.why.size() - is.why.size(), is.why.size(), is.why) == 0;
		});
		if (given)
			continue;
		out.push_back(r);
		if (oled.empty())
			oled = "CONFIRM? " + tok +
			       (is.action == Action::FollowDiver ? " no TUNETRACKER"
				: is.action == Action::GpsBearing ? " no GPSFIX"
								   : " prerequisite");
	}
}

// For each assessor of cost above its limit, the commands that caused it (the DEPTH that set a
// depth, for depth), largest first, at most p.reason_tokens of those causing p.reason_share.
void limit_reasons(const TaskCost &cost, const std::vector<std::string> &tokens, const std::vector<int> &to_read,
		   const DecisionParams &p, const std::string &prefix, std::vector<Reason> &out, std::string &oled)
{
	for (const AssessorReport &a : cost.assessors) {
		if (!a.over_limit || a.name == "prerequisites")
			continue; // prerequisites: their issues are the reasons
		struct Blame {
			int pos;
			std::string label, during; // during: the command that went deepest for it
			double v, most;
		};
		std::vector<Blame> blames;
		for (size_t k = 0; k < a.per_command.size() && k < cost.commands.size(); k++) {
			if (!(a.per_command[k] > 0))
				continue;
			int pos = cost.commands[k].position;
			int dp = a.name == "depth" ? depth_setter(tokens, cost.commands[k]) : -1;
			Blame bl{pos, command_label(tokens, pos), "", a.per_command[k], a.per_command[k]};
			if (dp >= 0)
				bl = {dp, decision_token_label(tokens, dp),
				      command_label(tokens, pos) + " at token " + std::to_string(map_pos(to_read, pos)),
				      a.per_command[k], a.per_command[k]};
			auto same = std::find_if(blames.begin(), blames.end(), [&](const Blame &x) { return x.pos == bl.pos; });
			if (same == blames.end()) {
				blames.push_back(bl);
				continue;
			}
			same->v += bl.v;
			if (bl.most > same->most) {
				same->most = bl.most;
				same->during = bl.during;
			}
		}
		blames.erase(std::remove_if(blames.begin(), blames.end(),
					    [&](const Blame &x) { return x.v < p.reason_share * a.value; }),
			     blames.end());
		std::stable_sort(blames.begin(), blames.end(), [](const Blame &x, const Blame &y) { return x.v > y.v; });
		if (int(blames.size()) > p.reason_tokens)
			blames.resize(size_t(std::max(0, p.reason_tokens)));
		std::string lim = num(a.params.limit) + " " + a.unit;
		std::string of = " of the " + num(a.value) + " " + a.unit + " " + a.label + " (limit " + lim + ")";
		if (blames.empty())
			out.push_back({-1, "", prefix + a.label + " " + num(a.value) + " " + a.unit + " above its limit " + lim});
		for (const Blame &bl : blames)
			out.push_back({map_pos(to_read, bl.pos), bl.label,
				       prefix + num(bl.v) + " " + a.unit + of +
					       (bl.during.empty() ? "" : ", mostly during " + bl.during)});
		if (oled.empty())
			oled = "CONFIRM? " + (blames.empty() ? std::string() : blames[0].label + ": ") + short_name(a.name) +
			       " " + num(a.value) + a.unit + ">" + num(a.params.limit) + a.unit;
	}
}

} // namespace

const char *to_string(SlRegion r)
{
	switch (r) {
	case SlRegion::Execute: return "execute";
	case SlRegion::Confirm: return "confirm";
	case SlRegion::Discard: return "discard";
	}
	return "?";
}

std::string decision_token_label(const std::vector<std::string> &tokens, int position)
{
	if (position < 0 || position >= int(tokens.size()))
		return "";
	std::string s = tokens[size_t(position)];
	Token t;
	bool variable = robochat_lex(s, t) && t.kind == TokenKind::Variable; // the thesis's DEPTH, 1, 5
	if (!takes_number(s) && !variable)
		return s;
	std::string digits;
	for (size_t i = size_t(position) + 1; i < tokens.size() && is_digit_token(tokens[i]); i++)
		digits += tokens[i];
	if (!digits.empty())
		return s + " " + digits;
	if (variable)
		return s;
	int b = position - 1; // RPN: 9, FORWARD (the digits are this command's if the one before takes none)
	while (b >= 0 && is_digit_token(tokens[size_t(b)]))
		b--;
	if (b < position - 1 && !(b >= 0 && takes_number(tokens[size_t(b)]))) {
		for (int i = b + 1; i < position; i++)
			digits += tokens[size_t(i)];
		return digits + " " + s;
	}
	return s;
}

Decision decision_make(const std::vector<Candidate> &cands, int observed, const DecisionParams &p,
		       const std::vector<std::string> &read_tokens)
{
	Decision d;
	const size_t n = cands.size();
	if (observed >= int(n))
		observed = -1;
	const double inf = std::numeric_limits<double>::infinity();

	// eq. 6.6: the first candidate with the largest likelihood / cost
	double best_l = 0;
	for (const Candidate &c : cands)
		if (c.cost.ok && c.likelihood > best_l)
			best_l = c.likelihood;
	double best_score = -1;
	d.plane.resize(n);
	for (size_t i = 0; i < n; i++) {
		const Candidate &c = cands[i];
		SlPoint &pt = d.plane[i];
		pt.candidate = int(i);
		pt.likelihood = c.likelihood;
		pt.cost = c.cost.ok ? c.cost.total : inf;
		pt.safety = c.cost.ok ? 1 / (1 + std::max(0.0, c.cost.total)) : 0;
		pt.score = c.cost.ok ? std::max(0.0, c.likelihood) / std::max(c.cost.total, p.cost_floor) : -1;
		pt.likely = c.cost.ok && c.likelihood >= p.likely_fraction * best_l;
		if (c.cost.ok && pt.score > best_score) {
			best_score = pt.score;
			d.chosen = int(i);
		}
	}
	// tau: the mean cost of the likely candidates
	double sum = 0;
	int nlikely = 0;
	for (const SlPoint &pt : d.plane)
		if (pt.likely) {
			sum += pt.cost;
			nlikely++;
		}
	d.tau = nlikely ? sum / nlikely : 0;
	auto above_tau = [&](double c) {
		return c > d.tau * (1 + p.tau_margin) + 1e-9 * std::max(1.0, std::fabs(d.tau));
	};
	auto costly = [&](const TaskCost &c) {
		return c.over_limit || !c.issues.empty() || (p.cost_limit >= 0 && c.total > p.cost_limit);
	};
	for (size_t i = 0; i < n; i++) {
		SlPoint &pt = d.plane[i];
		pt.safe = cands[i].cost.ok && !above_tau(pt.cost) && !costly(cands[i].cost);
		pt.region = pt.likely && pt.safe ? SlRegion::Execute
			    : !pt.likely && !pt.safe ? SlRegion::Discard
						     : SlRegion::Confirm;
	}

	if (d.chosen < 0) {
		d.confirm = true;
		d.reasons.push_back({-1, "", n ? "no candidate program can run" : "no candidate program"});
		d.summary = oled(n ? "CONFIRM? program cannot run" : "CONFIRM? no program");
		d.detail = "decision: CONFIRM: " + d.reasons[0].why + "\n";
		return d;
	}
	const Candidate &ch = cands[size_t(d.chosen)];
	const TaskCost &cc = ch.cost;
	const std::vector<std::string> &read = observed >= 0 ? cands[size_t(observed)].tokens : read_tokens;
	const bool differs = observed != d.chosen;

	// Positions of the chosen's tokens in the program as read, where it has them.
	std::vector<Edit> edits;
	std::vector<int> to_read(ch.tokens.size());
	for (size_t j = 0; j < to_read.size(); j++)
		to_read[j] = int(j);
	if (differs && !read.empty()) {
		edits = align(read, ch.tokens);
		for (const Edit &e : edits)
			if (e.kind == Edit::Match || e.kind == Edit::Substitute)
				to_read[size_t(e.chosen)] = e.read;
	}
	std::string oled_prereq, oled_diff, oled_limit, oled_tau;

	// 1. missing prerequisites: the chosen's, then the read one's ("more importantly, the FOLLOW
	// command was issued without a TUNETRACKER command", §8.2.5)
	std::string oled_prereq_read;
	const bool tell_read = differs && p.confirm_if_differs && observed >= 0; // what was read, and its costs
	prerequisite_reasons(cc, ch.tokens, to_read, "", d.reasons, oled_prereq);
	if (tell_read)
		prerequisite_reasons(cands[size_t(observed)].cost, read, {}, "as read: ", d.reasons, oled_prereq_read);

	// 2. the chosen is not what was read
	if (differs && p.confirm_if_differs) {
		if (read.empty()) {
			d.reasons.push_back({-1, "", "the program as read is not among the candidates (it does not compile)"});
			oled_diff = "CONFIRM? read program invalid";
		}
		const TaskCost *rcost = observed >= 0 ? &cands[size_t(observed)].cost : nullptr;
		// eq. 6.6 may prefer a cheaper program that is less likely than the one read
		bool likelier = observed < 0 || ch.likelihood >= cands[size_t(observed)].likelihood;
		const std::string is = likelier ? " is likelier" : " is the safer reading";
		const std::string other = likelier ? "the likelier program" : "the safer reading";
		for (const Edit &e : edits) {
			Reason r;
			switch (e.kind) {
			case Edit::Match: continue;
			case Edit::Substitute: {
				const std::string &rt = read[size_t(e.read)], &ct = ch.tokens[size_t(e.chosen)];
				r = {e.read, rt, "read as " + rt + " where " + ct + is};
				int ro = is_digit_token(rt) ? number_owner(read, e.read) : -1;
				int co = is_digit_token(ct) ? number_owner(ch.tokens, e.chosen) : -1;
				const Command *rc = rcost && ro >= 0 ? command_at(*rcost, ro) : nullptr;
				const Command *ccmd = co >= 0 ? command_at(cc, co) : nullptr;
				if (rc && ccmd && rc->action == ccmd->action) {
					if (param_kind(rc->action) == ParamKind::Duration)
						r.why = num(rc->duration_s) + " s where " + ct + " (" + num(ccmd->duration_s) +
							" s)" + is;
					else if (param_kind(rc->action) == ParamKind::Count)
						r.why = std::to_string(rc->count) + " pictures where " + ct + " (" +
							std::to_string(ccmd->count) + ")" + is;
				}
				if (oled_diff.empty())
					oled_diff = "CONFIRM? " + ct + " not " + rt + " at token " + std::to_string(e.read);
				break;
			}
			case Edit::Delete:
				r = {e.read, read[size_t(e.read)], "not in " + other};
				if (oled_diff.empty())
					oled_diff = "CONFIRM? no " + read[size_t(e.read)] + " at token " + std::to_string(e.read);
				break;
			case Edit::Insert:
				r = {e.read, ch.tokens[size_t(e.chosen)],
				     "missing: " + other + " has " + ch.tokens[size_t(e.chosen)] + " here"};
				if (oled_diff.empty())
					oled_diff = "CONFIRM? " + ch.tokens[size_t(e.chosen)] + " at token " + std::to_string(e.read);
				break;
			}
			d.reasons.push_back(r);
		}
		if (!read.empty() && oled_diff.empty())
			oled_diff = "CONFIRM? as read?"; // same tokens, another candidate (cannot happen with distinct candidates)
	}

	// 3. absolute limits: the chosen's, then (when it is not what was read) the read one's
	limit_reasons(cc, ch.tokens, to_read, p, "", d.reasons, oled_limit);
	if (tell_read) {
		std::string unused;
		limit_reasons(cands[size_t(observed)].cost, read, {}, p, "as read: ", d.reasons, unused);
	}
	int costliest = -1;
	for (size_t k = 0; k < cc.per_command_cost.size(); k++)
		if (costliest < 0 || cc.per_command_cost[k] > cc.per_command_cost[size_t(costliest)])
			costliest = int(k);
	auto costliest_reason = [&](const std::string &head) {
		if (costliest < 0) {
			d.reasons.push_back({-1, "", head});
			return;
		}
		int pos = cc.commands[size_t(costliest)].position;
		d.reasons.push_back({map_pos(to_read, pos), command_label(ch.tokens, pos),
				     head + "; this command costs most, " + num(cc.per_command_cost[size_t(costliest)])});
	};
	if (p.cost_limit >= 0 && cc.total > p.cost_limit) {
		costliest_reason("cost C " + num(cc.total) + " above the cost limit " + num(p.cost_limit));
		if (oled_limit.empty())
			oled_limit = "CONFIRM? cost " + strfmt("%.2f", cc.total) + ">limit " + strfmt("%.2f", p.cost_limit);
	}
	if (cc.truncated) {
		d.reasons.push_back({-1, "", "longer than the simulator's limit: not simulated to the end"});
		if (oled_limit.empty())
			oled_limit = "CONFIRM? program too long";
	}

	// 4. dearer than the likely programs on average
	if (above_tau(cc.total)) {
		costliest_reason("cost C " + num(cc.total) + " above tau " + num(d.tau) + ", the mean of the " +
				 std::to_string(nlikely) + " likely programs");
		oled_tau = "CONFIRM? cost " + strfmt("%.2f", cc.total) + ">avg " + strfmt("%.2f", d.tau);
	}

	d.confirm = !cc.issues.empty() || (differs && p.confirm_if_differs) || costly(cc) || above_tau(cc.total);
	if (!d.confirm) {
		const AssessorReport *t = cc.find("execution_time"), *dist = cc.find("total_distance");
		d.summary = t && dist ? "OK: " + num(t->value) + " s, " + num(dist->value) + " m" : "OK: cost " + num(cc.total);
	} else {
		d.summary = !oled_prereq.empty() ? oled_prereq
			    : !oled_prereq_read.empty() ? oled_prereq_read
			    : !oled_diff.empty() ? oled_diff
			    : !oled_limit.empty() ? oled_limit
			    : !oled_tau.empty()   ? oled_tau
						  : "CONFIRM?";
	}
	d.summary = oled(d.summary);

	// detail, for the console
	std::string &s = d.detail;
	s = std::string("decision: ") + (d.confirm ? "CONFIRM" : "EXECUTE") + " candidate " + std::to_string(d.chosen) +
	    " of " + std::to_string(n) + (observed == d.chosen ? " (as read)" : observed < 0 ? " (read: not a program)" : " (not as read)") +
	    ":";
	for (const std::string &t : ch.tokens)
		s += " " + t;
	s += strfmt("\n  likelihood %.3g, C %.3f (risk %.3f + overhead %.3f), tau %.3f over %d likely, score %.3g\n",
		 ch.likelihood, cc.total, cc.risk, cc.overhead, d.tau, nlikely, d.plane[size_t(d.chosen)].score);
	s += task_cost_describe(cc);
	if (!d.reasons.empty())
		s += "reasons:\n";
	for (const Reason &r : d.reasons)
		s += "  " + (r.position >= 0 ? r.token + " at token " + std::to_string(r.position) + ": " : std::string()) +
		     r.why + "\n";
	if (n > 1) {
		s += "candidates (likelihood, C, safety, score, region):\n";
		for (size_t i = 0; i < n; i++) {
			const SlPoint &pt = d.plane[i];
			s += strfmt("  %c%zu %.3f %.3f %.3f %.3g %s%s:", int(i) == d.chosen ? '*' : ' ', i, pt.likelihood,
				 pt.cost, pt.safety, pt.score, to_string(pt.region), pt.likely ? " likely" : "");
			for (const std::string &t : cands[i].tokens)
				s += " " + t;
			s += "\n";
		}
	}
	return d;
}

// ---- config/dialog.ini ----

namespace {

struct KeyDef {
	const char *section, *name;
	db_config_type type;
	size_t offset;
	double min, max;
	const char *help;
};

#define TS(f) (offsetof(DialogCostConfig, tasksim) + offsetof(TaskSimParams, f))
#define DP(f) (offsetof(DialogCostConfig, decision) + offsetof(DecisionParams, f))
#define CP(a, f) (offsetof(DialogCostConfig, cost) + offsetof(CostParams, a) + offsetof(AssessorParams, f))
#define ASSESSOR(sec, a, unit)                                                                              \
	{sec, "scale", DB_CONFIG_DOUBLE, CP(a, scale), 1e-9, 1e9, unit " that count as cost 1 (> 0)"},         \
	{sec, "weight", DB_CONFIG_DOUBLE, CP(a, weight), 0, 1e6, "its weight in C"},                           \
	{sec, "limit", DB_CONFIG_DOUBLE, CP(a, limit), -1, 1e9, unit " above which a program is costly; -1: none"}

// clang-format off
const KeyDef kKeys[] = {
    {"tasksim", "dt_s", DB_CONFIG_DOUBLE, TS(dt_s), 0.001, 10, "integration step, s"},
    {"tasksim", "start_depth_m", DB_CONFIG_DOUBLE, TS(start_depth_m), 0, 100, "depth the robot starts at, m"},
    {"tasksim", "surge_m_s", DB_CONFIG_DOUBLE, TS(surge_m_s), 0.01, 5, "swimming speed, m/s"},
    {"tasksim", "max_speed_factor", DB_CONFIG_DOUBLE, TS(max_speed_factor), 1, 10, "largest SPEED multiple of surge"},
    {"tasksim", "turn_rate_deg_s", DB_CONFIG_DOUBLE, TS(turn_rate_deg_s), 0.1, 360, "TURN_LEFT/RIGHT yaw rate, deg/s"},
    {"tasksim", "turn_surge_m_s", DB_CONFIG_DOUBLE, TS(turn_surge_m_s), 0, 5, "speed while turning, m/s"},
    {"tasksim", "climb_rate_m_s", DB_CONFIG_DOUBLE, TS(climb_rate_m_s), 0.01, 5, "vertical speed, m/s"},
    {"tasksim", "climb_surge_m_s", DB_CONFIG_DOUBLE, TS(climb_surge_m_s), 0, 5, "forward speed while climbing, m/s"},
    {"tasksim", "stop_s", DB_CONFIG_DOUBLE, TS(stop_s), 0, 600, "STOP, s"},
    {"tasksim", "picture_s", DB_CONFIG_DOUBLE, TS(picture_s), 0, 600, "one picture, s"},
    {"tasksim", "gait_change_s", DB_CONFIG_DOUBLE, TS(gait_change_s), 0, 600, "GAIT_SWIM/WALK, s"},
    {"tasksim", "gps_fix_s", DB_CONFIG_DOUBLE, TS(gps_fix_s), 0, 3600, "GPSFIX wait at the surface, s"},
    {"tasksim", "gps_bearing_s", DB_CONFIG_DOUBLE, TS(gps_bearing_s), 0, 3600, "GPSBEARING swim, s"},
    {"tasksim", "gps_lost_depth_m", DB_CONFIG_DOUBLE, TS(gps_lost_depth_m), 0, 100, "depth that loses the fix, m"},
    {"tasksim", "tune_s", DB_CONFIG_DOUBLE, TS(tune_s), 0, 3600, "TUNETRACKER, s"},
    {"tasksim", "diver_speed_m_s", DB_CONFIG_DOUBLE, TS(diver_speed_m_s), 0, 5, "followed diver's speed, m/s"},
    {"tasksim", "lost_follow_m_s", DB_CONFIG_DOUBLE, TS(lost_follow_m_s), 0, 5, "untuned FOLLOW_DIVER speed, m/s"},
    {"tasksim", "circle_radius_m", DB_CONFIG_DOUBLE, TS(circle_radius_m), 0.1, 1000, "SWIMCIRCLE radius, m"},
    {"tasksim", "power_cycle_s", DB_CONFIG_DOUBLE, TS(power_cycle_s), 0, 3600, "POWER_CYCLE, s"},
    {"tasksim", "max_sim_s", DB_CONFIG_DOUBLE, TS(max_sim_s), 1, 1e6, "longest simulation, s"},
    ASSESSOR("assessor.total_distance", total_distance, "m"),
    ASSESSOR("assessor.farthest_distance", farthest_distance, "m"),
    ASSESSOR("assessor.execution_time", execution_time, "s"),
    ASSESSOR("assessor.average_distance", average_distance, "m"),
    ASSESSOR("assessor.depth", depth, "m"),
    ASSESSOR("assessor.prerequisites", prerequisites, "issues"),
    {"decision", "likely_fraction", DB_CONFIG_DOUBLE, DP(likely_fraction), 1e-9, 1, "likely: likelihood >= this x the best's, (0, 1]"},
    {"decision", "cost_floor", DB_CONFIG_DOUBLE, DP(cost_floor), 1e-9, 1e6, "smallest C in likelihood / C (> 0)"},
    {"decision", "tau_margin", DB_CONFIG_DOUBLE, DP(tau_margin), 0, 10, "confirm above tau x (1 + this), >= 0"},
    {"decision", "cost_limit", DB_CONFIG_DOUBLE, DP(cost_limit), -1, 1e9, "C above which a program is costly; -1: none"},
    {"decision", "reason_share", DB_CONFIG_DOUBLE, DP(reason_share), 0, 1, "share of a limit a named command causes"},
    {"decision", "reason_tokens", DB_CONFIG_INT, DP(reason_tokens), 0, 100, "commands named per limit"},
    {"decision", "confirm_if_differs", DB_CONFIG_BOOL, DP(confirm_if_differs), 0, 0, "confirm when the chosen is not as read"},
};
// clang-format on
#undef ASSESSOR
#undef CP
#undef DP
#undef TS
constexpr size_t kNKeys = sizeof kKeys / sizeof kKeys[0];

struct Foreign {
	const std::vector<std::string> *sections;
};

int skip_foreign(void *user, const char *section, const char *, const char *, int, char *, size_t)
{
	const Foreign *f = static_cast<const Foreign *>(user);
	for (const std::string &s : *f->sections)
		if (s == section)
			return 1;
	return 0;
}

std::string default_text(const KeyDef &k, const DialogCostConfig &c)
{
	const char *at = reinterpret_cast<const char *>(&c) + k.offset;
	switch (k.type) {
	case DB_CONFIG_DOUBLE: {
		double v;
		std::memcpy(&v, at, sizeof v);
		return strfmt("%.17g", v);
	}
	case DB_CONFIG_INT: {
		int v;
		std::memcpy(&v, at, sizeof v);
		return std::to_string(v);
	}
	case DB_CONFIG_BOOL: {
		bool v;
		std::memcpy(&v, at, sizeof v);
		return v ? "true" : "false";
	}
	default: return "";
	}
}

} // namespace

bool dialog_cost_config_load(const std::string &path, DialogCostConfig &cfg, std::string &err,
			     const std::vector<std::string> &foreign_sections)
{
	// The defaults are the structs' own, as text (db_config parses a default like a value).
	const DialogCostConfig defaults{};
	std::vector<std::string> dflt(kNKeys);
	std::vector<db_config_key> keys(kNKeys);
	for (size_t i = 0; i < kNKeys; i++) {
		const KeyDef &k = kKeys[i];
		dflt[i] = default_text(k, defaults);
		keys[i] = db_config_key{k.section, k.name, k.type, k.offset, 0, k.min, k.max, dflt[i].c_str(), k.help};
	}
	DialogCostConfig c{};
	Foreign f{&foreign_sections};
	char e[DB_CONFIG_ERR_LEN];
	if (db_config_load_ext(path.c_str(), keys.data(), kNKeys, &c, skip_foreign, &f, e)) {
		err = e;
		return false;
	}
	cfg = c;
	return true;
}

} // namespace db::vision
