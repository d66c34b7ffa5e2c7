// SPDX-License-Identifier: Apache-2.0
// The dialog engine's HMM and its N-best decoder (vision/hmm.h, docs/dialog-uncertainty.md).
#include "hmm.h"

#include <algorithm>
#include <cassert>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <queue>
#include <sstream>
#include <unordered_set>

#include "robochat.h"

namespace db::vision {

namespace {

constexpr double kNegInf = -std::numeric_limits<double>::infinity();

double log_add(double a, double b)
{
	if (a == kNegInf)
		return b;
	if (b == kNegInf)
		return a;
	return a > b ? a + std::log1p(std::exp(b - a)) : b + std::log1p(std::exp(a - b));
}

// Renormalise a row to sum 1 and floor it: the floor is applied and the row renormalised until
// no entry is below it (twice is enough unless the floor is near 1/size).
void normalise_row(std::vector<double> &r, double floor)
{
	for (int pass = 0; pass < 3; pass++) {
		double s = 0;
		for (double v : r)
			s += v;
		for (double &v : r)
			v /= s;
		bool low = false;
		for (double &v : r)
			if (v < floor) {
				v = floor;
				low = true;
			}
		if (!low)
			return;
	}
	double s = 0;
	for (double v : r)
		s += v;
	for (double &v : r)
		v /= s;
}

// A row of probabilities from the user: finite, non-negative, a positive sum.
bool check_row(const std::vector<double> &r, size_t n, const std::string &what, std::string &err)
{
	if (r.size() != n) {
		err = what + ": " + std::to_string(r.size()) + " entries, expected " + std::to_string(n);
		return false;
	}
	double s = 0;
	for (double v : r) {
		if (!std::isfinite(v) || v < 0) {
			err = what + ": an entry is negative or not finite";
			return false;
		}
		s += v;
	}
	if (!(s > 0)) {
		err = what + ": sums to 0";
		return false;
	}
	return true;
}

bool symbols_ok(const std::vector<int> &obs, int n)
{
	for (int o : obs)
		if (o < 0 || o >= n)
			return false;
	return true;
}

} // namespace

// ---- vocabulary ----

bool Vocabulary::canonical(const std::string &name, std::string &out)
{
	Token t;
	if (!robochat_lex(name, t))
		return false;
	std::string s;
	for (char c : name)
		s += c == ' ' ? '_' : char(std::toupper((unsigned char)c));
	for (const RoboChatAlias &a : robochat_aliases())
		if (s == a.alias) {
			s = a.canonical;
			break;
		}
	out = s;
	return true;
}

int Vocabulary::add(const std::string &name)
{
	std::string c;
	if (!canonical(name, c))
		return -ENOENT;
	auto it = index_.find(c);
	if (it != index_.end())
		return it->second;
	names_.push_back(c);
	index_[c] = (int)names_.size() - 1;
	return (int)names_.size() - 1;
}

int Vocabulary::index(const std::string &name) const
{
	auto it = index_.find(name); // the common case: already canonical
	if (it != index_.end())
		return it->second;
	std::string c;
	if (!canonical(name, c))
		return -1;
	it = index_.find(c);
	return it == index_.end() ? -1 : it->second;
}

const std::string &Vocabulary::name(int i) const
{
	assert(i >= 0 && i < size());
	return names_[(size_t)i];
}

// ---- the model ----

Hmm::Hmm(const Vocabulary &v) : vocab_(v)
{
	const size_t n = (size_t)v.size();
	pi_.assign(n, n ? 1.0 / double(n) : 0);
	a_.assign(n, std::vector<double>(n, n ? 1.0 / double(n) : 0));
	b_ = a_;
}

int Hmm::set(const Vocabulary &v, const std::vector<double> &pi, const Matrix &a, const Matrix &b,
	     std::string &err, double min_prob)
{
	const size_t n = (size_t)v.size();
	if (n == 0) {
		err = "empty vocabulary";
		return -EINVAL;
	}
	if (!check_row(pi, n, "pi", err))
		return -EINVAL;
	if (a.size() != n || b.size() != n) {
		err = "A and B need " + std::to_string(n) + " rows";
		return -EINVAL;
	}
	for (size_t i = 0; i < n; i++)
		if (!check_row(a[i], n, "A row " + v.name((int)i), err) ||
		    !check_row(b[i], n, "B row " + v.name((int)i), err))
			return -EINVAL;
	vocab_ = v;
	pi_ = pi;
	a_ = a;
	b_ = b;
	normalise_row(pi_, min_prob);
	for (size_t i = 0; i < n; i++) {
		normalise_row(a_[i], min_prob);
		normalise_row(b_[i], min_prob);
	}
	return 0;
}

int Hmm::set_edits(const EditModel &e, std::string &err)
{
	auto ok = [](double p) { return std::isfinite(p) && p >= 0 && p < 1; };
	if (!ok(e.p_omit) || !ok(e.p_insert) || !(std::isfinite(e.dup_fraction) && e.dup_fraction >= 0 &&
						    e.dup_fraction <= 1)) {
		err = "edit model: p_omit and p_insert must be in [0, 1), dup_fraction in [0, 1]";
		return -EINVAL;
	}
	edits_ = e;
	return 0;
}

int Hmm::encode(const std::vector<std::string> &tokens, std::vector<int> &symbols, std::string &err) const
{
	std::vector<int> out;
	out.reserve(tokens.size());
	for (size_t i = 0; i < tokens.size(); i++) {
		int k = vocab_.index(tokens[i]);
		if (k < 0) {
			std::string c;
			err = "token " + std::to_string(i) + " \"" + tokens[i] + "\": " +
			      (Vocabulary::canonical(tokens[i], c) ? "not in the model's vocabulary" : "unknown token");
			return -ENOENT;
		}
		out.push_back(k);
	}
	symbols = std::move(out);
	return 0;
}

int Hmm::forward(const std::vector<int> &obs, Matrix &alpha, std::vector<double> &scale, double &ll) const
{
	const int n = states();
	if (obs.empty() || n == 0 || !symbols_ok(obs, n))
		return -EINVAL;
	const size_t T = obs.size();
	alpha.assign(T, std::vector<double>((size_t)n));
	scale.assign(T, 0);
	ll = 0;
	for (size_t t = 0; t < T; t++) {
		double c = 0;
		for (int j = 0; j < n; j++) {
			double s;
			if (t == 0) {
				s = pi_[(size_t)j];
			} else {
				s = 0;
				for (int i = 0; i < n; i++)
					s += alpha[t - 1][(size_t)i] * a_[(size_t)i][(size_t)j];
			}
			s *= b_[(size_t)j][(size_t)obs[t]];
			alpha[t][(size_t)j] = s;
			c += s;
		}
		// c > 0: every entry of the model is floored above zero.
		for (double &v : alpha[t])
			v /= c;
		scale[t] = c;
		ll += std::log(c);
	}
	return 0;
}

int Hmm::backward(const std::vector<int> &obs, const std::vector<double> &scale, Matrix &beta) const
{
	const int n = states();
	if (obs.empty() || n == 0 || scale.size() != obs.size() || !symbols_ok(obs, n))
		return -EINVAL;
	const size_t T = obs.size();
	beta.assign(T, std::vector<double>((size_t)n, 1.0));
	std::vector<double> v((size_t)n);
	for (size_t t = T - 1; t-- > 0;) {
		for (int j = 0; j < n; j++)
			v[(size_t)j] = b_[(size_t)j][(size_t)obs[t + 1]] * beta[t + 1][(size_t)j] / scale[t + 1];
		for (int i = 0; i < n; i++) {
			double s = 0;
			for (int j = 0; j < n; j++)
				s += a_[(size_t)i][(size_t)j] * v[(size_t)j];
			beta[t][(size_t)i] = s;
		}
	}
	return 0;
}

int Hmm::log_likelihood(const std::vector<int> &obs, double &ll) const
{
	Matrix alpha;
	std::vector<double> scale;
	return forward(obs, alpha, scale, ll);
}

int Hmm::viterbi(const std::vector<int> &obs, std::vector<int> &path, double &log_prob) const
{
	const int n = states();
	if (obs.empty() || n == 0 || !symbols_ok(obs, n))
		return -EINVAL;
	const size_t T = obs.size();
	std::vector<double> d((size_t)n), nd((size_t)n);
	std::vector<std::vector<int>> back(T, std::vector<int>((size_t)n, 0));
	for (int j = 0; j < n; j++)
		d[(size_t)j] = std::log(pi_[(size_t)j]) + std::log(b_[(size_t)j][(size_t)obs[0]]);
	for (size_t t = 1; t < T; t++) {
		for (int j = 0; j < n; j++) {
			double best = kNegInf;
			int arg = 0;
			for (int i = 0; i < n; i++) {
				double s = d[(size_t)i] + std::log(a_[(size_t)i][(size_t)j]);
				if (s > best) {
					best = s;
					arg = i;
				}
			}
			nd[(size_t)j] = best + std::log(b_[(size_t)j][(size_t)obs[t]]);
			back[t][(size_t)j] = arg;
		}
		d.swap(nd);
	}
	int arg = (int)(std::max_element(d.begin(), d.end()) - d.begin());
	log_prob = d[(size_t)arg];
	path.assign(T, 0);
	for (size_t t = T; t-- > 0;) {
		path[t] = arg;
		arg = back[t][(size_t)arg];
	}
	return 0;
}

int Hmm::log_joint(const std::vector<int> &st, const std::vector<int> &obs, double &lp) const
{
	const int n = states();
	if (obs.empty() || st.size() != obs.size() || !symbols_ok(obs, n) || !symbols_ok(st, n))
		return -EINVAL;
	lp = std::log(pi_[(size_t)st[0]]) + std::log(b_[(size_t)st[0]][(size_t)obs[0]]);
	for (size_t t = 1; t < obs.size(); t++)
		lp += std::log(a_[(size_t)st[t - 1]][(size_t)st[t]]) + std::log(b_[(size_t)st[t]][(size_t)obs[t]]);
	return 0;
}

int Hmm::baum_welch(const std::vector<std::vector<int>> &seqs, const TrainParams &p, TrainReport &rep)
{
	rep = TrainReport{};
	const int n = states();
	if (n == 0 || !(p.pseudo_count >= 0) || !(p.min_prob >= 0) || p.max_iterations < 0 ||
	    (!p.weights.empty() && p.weights.size() != seqs.size()))
		return -EINVAL;
	auto weight = [&](size_t s) { return p.weights.empty() ? 1.0 : p.weights[s]; };
	for (size_t s = 0; s < seqs.size(); s++) {
		if (!symbols_ok(seqs[s], n) || !std::isfinite(weight(s)) || weight(s) < 0)
			return -EINVAL;
		if (!seqs[s].empty() && weight(s) > 0) {
			rep.sequences++;
			rep.symbols += weight(s) * double(seqs[s].size());
		}
	}
	if (rep.sequences == 0)
		return -EINVAL;
	const size_t N = (size_t)n;
	auto log_prior = [&]() {
		// The Dirichlet prior's log density up to a constant: pseudo_count x log θ over what is updated.
		if (p.pseudo_count == 0)
			return 0.0;
		double lp = 0;
		for (size_t i = 0; i < N; i++) {
			if (p.update_pi)
				lp += p.pseudo_count * std::log(pi_[i]);
			for (size_t j = 0; j < N; j++) {
				if (p.update_a)
					lp += p.pseudo_count * std::log(a_[i][j]);
				if (p.update_b)
					lp += p.pseudo_count * std::log(b_[i][j]);
			}
		}
		return lp;
	};
	Matrix alpha, beta;
	std::vector<double> scale, v(N);
	for (int it = 0;; it++) {
		// E step: expected counts under the current model.
		std::vector<double> pi_n(N, 0);
		Matrix a_n(N, std::vector<double>(N, 0)), b_n(N, std::vector<double>(N, 0));
		double ll = 0;
		for (size_t q = 0; q < seqs.size(); q++) {
			const auto &s = seqs[q];
			const double wq = weight(q);
			if (s.empty() || wq == 0)
				continue;
			double l;
			forward(s, alpha, scale, l);
			backward(s, scale, beta);
			ll += wq * l;
			const size_t T = s.size();
			for (size_t t = 0; t < T; t++) {
				for (size_t i = 0; i < N; i++) {
					const double g = wq * alpha[t][i] * beta[t][i];
					if (t == 0)
						pi_n[i] += g;
					b_n[i][(size_t)s[t]] += g;
				}
				if (t + 1 == T)
					continue;
				for (size_t j = 0; j < N; j++)
					v[j] = wq * b_[j][(size_t)s[t + 1]] * beta[t + 1][j] / scale[t + 1];
				for (size_t i = 0; i < N; i++) {
					const double ai = alpha[t][i];
					for (size_t j = 0; j < N; j++)
						a_n[i][j] += ai * a_[i][j] * v[j];
				}
			}
		}
		rep.log_likelihood.push_back(ll);
		rep.log_objective.push_back(ll + log_prior());
		if (it == 0)
			rep.initial_log_likelihood = ll;
		rep.final_log_likelihood = ll;
		if (it > 0 && ll - rep.log_likelihood[(size_t)it - 1] < p.tolerance_per_symbol * rep.symbols) {
			rep.converged = true;
			break;
		}
		if (it >= p.max_iterations)
			break;
		// M step: MAP estimate under the pseudo-counts.
		auto m = [&](std::vector<double> &dst, std::vector<double> &cnt) {
			for (double &c : cnt)
				c += p.pseudo_count;
			double s = 0;
			for (double c : cnt)
				s += c;
			if (s > 0) { // a state never visited keeps its row when pseudo_count is 0
				dst = cnt;
				normalise_row(dst, p.min_prob);
			}
		};
		if (p.update_pi)
			m(pi_, pi_n);
		for (size_t i = 0; i < N; i++) {
			if (p.update_a)
				m(a_[i], a_n[i]);
			if (p.update_b)
				m(b_[i], b_n[i]);
		}
		rep.iterations++;
	}
	return 0;
}

int Hmm::estimate_supervised(const std::vector<std::vector<int>> &intended,
			     const std::vector<std::vector<int>> &observed, const SupervisedParams &p,
			     std::string &err)
{
	const int n = states();
	const size_t N = (size_t)n;
	if (n == 0 || !(p.pseudo_count >= 0) || !(p.b_prior_weight >= 0)) {
		err = "empty vocabulary or a negative pseudo-count";
		return -EINVAL;
	}
	if (!p.weights.empty() && p.weights.size() != intended.size()) {
		err = "weights: " + std::to_string(p.weights.size()) + " for " + std::to_string(intended.size()) +
		      " sequences";
		return -EINVAL;
	}
	for (double wt : p.weights)
		if (!std::isfinite(wt) || wt < 0) {
			err = "weights: negative or not finite";
			return -EINVAL;
		}
	if (!observed.empty() && observed.size() != intended.size()) {
		err = "observed: " + std::to_string(observed.size()) + " sequences for " +
		      std::to_string(intended.size()) + " intended";
		return -EINVAL;
	}
	for (size_t s = 0; s < intended.size(); s++) {
		if (!symbols_ok(intended[s], n) || (!observed.empty() && !symbols_ok(observed[s], n))) {
			err = "sequence " + std::to_string(s) + ": a symbol out of range";
			return -EINVAL;
		}
		if (!observed.empty() && observed[s].size() != intended[s].size()) {
			err = "sequence " + std::to_string(s) + ": observed and intended differ in length";
			return -EINVAL;
		}
	}
	const bool prior = !p.b_prior.empty() && p.b_prior_weight > 0;
	if (prior) {
		if (p.b_prior.size() != N) {
			err = "B prior: " + std::to_string(p.b_prior.size()) + " rows, expected " + std::to_string(N);
			return -EINVAL;
		}
		for (size_t i = 0; i < N; i++)
			if (!check_row(p.b_prior[i], N, "B prior row " + vocab_.name((int)i), err))
				return -EINVAL;
	}
	std::vector<double> pi_c(N, p.pseudo_count);
	Matrix a_c(N, std::vector<double>(N, p.pseudo_count)), b_c = a_c;
	for (size_t s = 0; s < intended.size(); s++) {
		const auto &x = intended[s];
		const double wt = p.weights.empty() ? 1.0 : p.weights[s];
		for (size_t t = 0; t < x.size(); t++) {
			if (t == 0)
				pi_c[(size_t)x[0]] += wt;
			else
				a_c[(size_t)x[t - 1]][(size_t)x[t]] += wt;
			if (!observed.empty())
				b_c[(size_t)x[t]][(size_t)observed[s][t]] += wt;
		}
	}
	if (prior)
		for (size_t i = 0; i < N; i++) {
			double s = 0;
			for (double v : p.b_prior[i])
				s += v;
			for (size_t j = 0; j < N; j++)
				b_c[i][j] += p.b_prior_weight * p.b_prior[i][j] / s;
		}
	auto put = [](std::vector<double> &dst, const std::vector<double> &c) {
		double s = 0;
		for (double v : c)
			s += v;
		if (s > 0) { // a state never seen with pseudo_count 0 keeps its row
			dst = c;
			normalise_row(dst, kHmmMinProb);
		}
	};
	if (p.estimate_pi)
		put(pi_, pi_c);
	for (size_t i = 0; i < N; i++) {
		if (p.estimate_a)
			put(a_[i], a_c[i]);
		if (p.estimate_b && (prior || !observed.empty()))
			put(b_[i], b_c[i]);
	}
	return 0;
}

double hmm_uniform01(std::mt19937_64 &rng) { return double(rng() >> 11) * 0x1.0p-53; }

int hmm_draw(const std::vector<double> &p, std::mt19937_64 &rng)
{
	double s = 0;
	for (double v : p)
		s += v > 0 ? v : 0;
	double u = hmm_uniform01(rng) * s;
	int last = -1;
	for (size_t i = 0; i < p.size(); i++) {
		if (!(p[i] > 0))
			continue;
		last = (int)i;
		if (u < p[i])
			return (int)i;
		u -= p[i];
	}
	return last; // rounding at the very end of the range
}

void Hmm::sample(int length, std::mt19937_64 &rng, std::vector<int> &st, std::vector<int> &obs) const
{
	st.clear();
	obs.clear();
	if (states() == 0)
		return;
	for (int t = 0; t < length; t++) {
		const int s = hmm_draw(t == 0 ? pi_ : a_[(size_t)st.back()], rng);
		st.push_back(s);
		obs.push_back(hmm_draw(b_[(size_t)s], rng));
	}
}

// ---- file format ----

std::string Hmm::to_text() const
{
	std::string s = "# divebuddy hidden Markov model (vision/hmm.h, docs/dialog-uncertainty.md)\n"
			"divebuddy-hmm 1\n";
	char buf[64];
	auto num = [&](double v) {
		std::snprintf(buf, sizeof buf, "%.17g", v);
		return std::string(buf);
	};
	auto row = [&](const std::vector<double> &r) {
		std::string l;
		for (size_t i = 0; i < r.size(); i++)
			l += (i ? " " : "") + num(r[i]);
		return l + "\n";
	};
	s += "tokens " + std::to_string(states()) + "\n";
	for (const std::string &t : vocab_.names())
		s += t + "\n";
	s += "edits " + num(edits_.p_omit) + " " + num(edits_.p_insert) + " " + num(edits_.dup_fraction) + "\n";
	s += "pi\n" + row(pi_);
	s += "a\n";
	for (const auto &r : a_)
		s += row(r);
	s += "b\n";
	for (const auto &r : b_)
		s += row(r);
	s += "end\n";
	return s;
}

int Hmm::from_text(const std::string &text, const std::string &name, std::string &err)
{
	// Words in order, each with its line, comments and blank lines dropped.
	std::vector<std::pair<std::string, int>> w;
	{
		std::istringstream in(text);
		std::string line;
		int ln = 0;
		while (std::getline(in, line)) {
			ln++;
			const size_t h = line.find('#');
			if (h != std::string::npos)
				line.resize(h);
			std::istringstream ls(line);
			std::string word;
			while (ls >> word)
				w.emplace_back(word, ln);
		}
	}
	size_t k = 0;
	auto fail = [&](const std::string &m) {
		const int ln = k < w.size() ? w[k].second : (w.empty() ? 1 : w.back().second);
		err = name + ":" + std::to_string(ln) + ": " + m;
		return -EINVAL;
	};
	auto word = [&](const char *want) {
		if (k >= w.size() || w[k].first != want)
			return false;
		k++;
		return true;
	};
	auto number = [&](double &v) {
		if (k >= w.size())
			return false;
		const std::string &s = w[k].first;
		char *end = nullptr;
		const double x = std::strtod(s.c_str(), &end);
		if (end != s.c_str() + s.size() || !std::isfinite(x))
			return false;
		v = x;
		k++;
		return true;
	};
	if (!word("divebuddy-hmm"))
		return fail("expected \"divebuddy-hmm 1\"");
	double ver = 0;
	if (!number(ver) || ver != 1) {
		k -= ver != 0; // the error is the version's line
		return fail("unsupported version (this reads version 1)");
	}
	if (!word("tokens"))
		return fail("expected \"tokens N\"");
	double nd;
	if (!number(nd) || nd < 1 || nd > 10000 || nd != std::floor(nd))
		return fail("expected a token count 1..10000");
	const size_t n = (size_t)nd;
	Vocabulary v;
	for (size_t i = 0; i < n; i++) {
		if (k >= w.size())
			return fail("expected " + std::to_string(n) + " tokens");
		const int before = v.size();
		if (v.add(w[k].first) < 0)
			return fail("unknown token \"" + w[k].first + "\"");
		if (v.size() == before)
			return fail("token \"" + w[k].first + "\" given twice");
		k++;
	}
	EditModel e;
	if (!word("edits") || !number(e.p_omit) || !number(e.p_insert) || !number(e.dup_fraction))
		return fail("expected \"edits P_OMIT P_INSERT DUP_FRACTION\"");
	std::vector<int> lines; // of each row's first number: pi, then a's, then b's
	auto rows = [&](const char *what, size_t count, Matrix &m) {
		if (!word(what))
			return false;
		m.assign(count, std::vector<double>(n));
		for (auto &r : m) {
			if (k < w.size())
				lines.push_back(w[k].second);
			for (double &x : r)
				if (!number(x))
					return false;
		}
		return true;
	};
	Matrix pi, a, b;
	if (!rows("pi", 1, pi))
		return fail("expected \"pi\" and " + std::to_string(n) + " numbers");
	if (!rows("a", n, a))
		return fail("expected \"a\" and " + std::to_string(n) + " x " + std::to_string(n) + " numbers");
	if (!rows("b", n, b))
		return fail("expected \"b\" and " + std::to_string(n) + " x " + std::to_string(n) + " numbers");
	if (!word("end") || k != w.size())
		return fail("expected \"end\" after the last row of b");
	// Rows must already be distributions (a file written by to_text); renormalising hides nothing.
	auto sums_one = [](const std::vector<double> &r) {
		double s = 0;
		for (double x : r)
			s += x;
		return std::fabs(s - 1) < 1e-6;
	};
	for (size_t r = 0; r < 2 * n + 1; r++)
		if (!sums_one(r == 0 ? pi[0] : r <= n ? a[r - 1] : b[r - 1 - n])) {
			err = name + ":" + std::to_string(lines[r]) + ": a row of pi, a or b does not sum to 1";
			return -EINVAL;
		}
	Hmm h;
	std::string e2;
	if (h.set(v, pi[0], a, b, e2, 0) < 0 || h.set_edits(e, e2) < 0)
		return fail(e2);
	*this = std::move(h);
	return 0;
}

int Hmm::save(const std::string &path, std::string &err) const
{
	std::ofstream f(path, std::ios::binary | std::ios::trunc);
	const std::string t = to_text();
	if (!f || !f.write(t.data(), (std::streamsize)t.size()) || !f.flush()) {
		err = path + ": cannot write";
		return -EIO;
	}
	return 0;
}

int Hmm::load(const std::string &path, std::string &err)
{
	std::ifstream f(path, std::ios::binary);
	if (!f) {
		err = path + ": cannot read";
		return -EIO;
	}
	std::ostringstream ss;
	ss << f.rdbuf();
	return from_text(ss.str(), path, err);
}

// ---- N best ----

SoftObservation hard_observation(const std::string &token) { return {TokenWeight{token, 1.0}}; }

std::vector<SoftObservation> hard_observations(const std::vector<std::string> &tokens)
{
	std::vector<SoftObservation> o;
	o.reserve(tokens.size());
	for (const std::string &t : tokens)
		o.push_back(hard_observation(t));
	return o;
}

namespace {

// The search graph (docs/dialog-uncertainty.md "N best"): node (i, s, f) = i observations
// explained, s the last intended token (N: none yet, the start), f = 1 when s was omitted.
// Edges: emit t (read as observation i), omit t, insert (observation i is an extra, s stays), and
// end (i = M).  Every edge consumes an observation or adds a token, and omissions cannot follow
// one another, so the graph is acyclic and has (M + 1)(N + 1)2 nodes.
enum EdgeKind : uint8_t { kEmit, kOmit, kInsert, kEnd };

struct Edge {
	double score; // w + h(child): the best complete score through this edge from its node
	double w;
	int child;    // -1 for kEnd
	int token;    // the token added (emit/omit), -1 otherwise
	EdgeKind kind;
};

struct Graph {
	int M = 0, N = 0;
	bool edits = false, trailing = false;
	double close = 0, l_emit = 0, l_omit = kNegInf, l_ins = kNegInf;
	std::vector<double> lT, Tl; // (N + 1) x N: log A and A, the start row Π
	std::vector<double> lE, El; // M x N: log evidence of intended t at observation i, and exp
	std::vector<double> lI, Il; // M x (N + 1): log of observation i being an insertion after s, and exp
	std::vector<double> h, hs;  // best and summed log score to the end, per node

	int node(int i, int s, int f) const { return ((i * (N + 1)) + s) * 2 + f; }
	int nodes() const { return (M + 1) * (N + 1) * 2; }
	size_t ti(int s, int t) const { return (size_t)s * (size_t)N + (size_t)t; }
	size_t ei(int i, int t) const { return (size_t)i * (size_t)N + (size_t)t; }
	size_t ii(int i, int s) const { return (size_t)i * (size_t)(N + 1) + (size_t)s; }
	bool can_omit(int i) const { return edits && l_omit > kNegInf && (i < M || trailing); }
	bool can_insert(int i) const { return edits && l_ins > kNegInf && i < M; }

	// Every edge out of (i, s, f), with its weight; fn(kind, token, child, w).
	template <class F> void edges(int i, int s, int f, F fn) const
	{
		if (f == 1 && s == N)
			return; // unreachable: the start is never an omitted token
		if (i < M)
			for (int t = 0; t < N; t++)
				fn(kEmit, t, node(i + 1, t, 0), close + lT[ti(s, t)] + l_emit + lE[ei(i, t)]);
		if (f == 0 && can_omit(i))
			for (int t = 0; t < N; t++)
				fn(kOmit, t, node(i, t, 1), close + lT[ti(s, t)] + l_omit);
		if (f == 0 && can_insert(i))
			fn(kInsert, -1, node(i + 1, s, 0), lI[ii(i, s)]);
		if (i == M && s != N)
			fn(kEnd, -1, -1, close);
	}

	// log sum_t T[s][t] exp(v[t]) for every s, in the linear domain (N exps, not N^2).
	void log_mix(const std::vector<double> &v, std::vector<double> &out) const
	{
		const double m = *std::max_element(v.begin(), v.end());
		out.assign((size_t)N + 1, kNegInf);
		if (m == kNegInf)
			return;
		std::vector<double> u((size_t)N);
		for (int t = 0; t < N; t++)
			u[(size_t)t] = std::exp(v[(size_t)t] - m);
		for (int s = 0; s <= N; s++) {
			double acc = 0;
			for (int t = 0; t < N; t++)
				acc += Tl[ti(s, t)] * u[(size_t)t];
			out[(size_t)s] = acc > 0 ? m + std::log(acc) : kNegInf;
		}
	}

	// h (max) and hs (sum) from the end back to the start.  Within one i, the omitted-token nodes
	// (i, t, 1) come first: (i, s, 0) reaches them by an omission.
	void solve()
	{
		h.assign((size_t)nodes(), kNegInf);
		hs.assign((size_t)nodes(), kNegInf);
		std::vector<double> ve((size_t)N), vo((size_t)N), me, mo;
		for (int i = M; i >= 0; i--) {
			// Emission into i + 1: v[t] = lE[i][t] + (h or hs)(i + 1, t, 0).
			std::vector<double> be((size_t)N + 1, kNegInf), se((size_t)N + 1, kNegInf);
			if (i < M) {
				for (int t = 0; t < N; t++) {
					ve[(size_t)t] = lE[ei(i, t)] + h[(size_t)node(i + 1, t, 0)];
					vo[(size_t)t] = lE[ei(i, t)] + hs[(size_t)node(i + 1, t, 0)];
				}
				for (int s = 0; s <= N; s++) {
					double best = kNegInf;
					for (int t = 0; t < N; t++)
						best = std::max(best, lT[ti(s, t)] + ve[(size_t)t]);
					be[(size_t)s] = close + l_emit + best;
				}
				log_mix(vo, me);
				for (int s = 0; s <= N; s++)
					se[(size_t)s] = close + l_emit + me[(size_t)s];
			}
			const double end = i == M ? close : kNegInf;
			for (int s = 0; s < N; s++) {
				h[(size_t)node(i, s, 1)] = std::max(be[(size_t)s], end);
				hs[(size_t)node(i, s, 1)] = log_add(se[(size_t)s], end);
			}
			std::vector<double> bo((size_t)N + 1, kNegInf), so((size_t)N + 1, kNegInf);
			if (can_omit(i)) {
				for (int t = 0; t < N; t++) {
					ve[(size_t)t] = h[(size_t)node(i, t, 1)];
					vo[(size_t)t] = hs[(size_t)node(i, t, 1)];
				}
				for (int s = 0; s <= N; s++) {
					double best = kNegInf;
					for (int t = 0; t < N; t++)
						best = std::max(best, lT[ti(s, t)] + ve[(size_t)t]);
					bo[(size_t)s] = close + l_omit + best;
				}
				log_mix(vo, mo);
				for (int s = 0; s <= N; s++)
					so[(size_t)s] = close + l_omit + mo[(size_t)s];
			}
			for (int s = 0; s <= N; s++) {
				double best = std::max(be[(size_t)s], bo[(size_t)s]);
				double sum = log_add(se[(size_t)s], so[(size_t)s]);
				if (can_insert(i)) {
					best = std::max(best, lI[ii(i, s)] + h[(size_t)node(i + 1, s, 0)]);
					sum = log_add(sum, lI[ii(i, s)] + hs[(size_t)node(i + 1, s, 0)]);
				}
				if (s != N) {
					best = std::max(best, end);
					sum = log_add(sum, end);
				}
				h[(size_t)node(i, s, 0)] = best;
				hs[(size_t)node(i, s, 0)] = sum;
			}
		}
	}

	// log P(x, observations) over every alignment of the intended sequence x: the same moves,
	// constrained to x, in the linear domain with one scale a row (j = tokens placed); alignments
	// 1e-300 times less likely than their row's best underflow and are dropped.
	double sum_alignments(const std::vector<int> &x) const
	{
		const size_t L = x.size(), W = (size_t)(M + 1) * 2;
		const double c_emit = std::exp(close + l_emit), c_omit = std::exp(close + l_omit);
		std::vector<double> row(W, 0), next(W, 0);
		row[0] = 1; // (i = 0, f = 0)
		double log_scale = 0;
		for (size_t j = 0;; j++) {
			const int s = j == 0 ? N : x[j - 1];
			if (edits && l_ins > kNegInf)
				for (int i = 0; i < M; i++)
					row[(size_t)(i + 1) * 2] += row[(size_t)i * 2] * Il[ii(i, s)];
			double m = 0;
			for (double v : row)
				m = std::max(m, v);
			if (m == 0)
				return kNegInf;
			for (double &v : row)
				v /= m;
			log_scale += std::log(m);
			if (j == L)
				return s == N ? kNegInf : log_scale + std::log(row[(size_t)M * 2] + row[(size_t)M * 2 + 1]) + close;
			std::fill(next.begin(), next.end(), 0);
			const int t = x[j];
			const double tr = Tl[ti(s, t)];
			for (int i = 0; i <= M; i++) {
				const double r0 = row[(size_t)i * 2], r1 = row[(size_t)i * 2 + 1];
				if (i < M)
					next[(size_t)(i + 1) * 2] += (r0 + r1) * tr * c_emit * El[ei(i, t)];
				if (can_omit(i))
					next[(size_t)i * 2 + 1] += r0 * tr * c_omit;
			}
			row.swap(next);
		}
	}
};

// A node's out-edges, best first, ordered lazily: most nodes are asked for rank 0 and 1 only.
struct EdgeList {
	std::vector<Edge> e;
	size_t sorted = 0;
	bool built = false;
};

bool edge_before(const Edge &a, const Edge &b)
{
	if (a.score != b.score)
		return a.score > b.score;
	if (a.kind != b.kind)
		return a.kind < b.kind;
	return a.token < b.token; // deterministic ties
}

struct PathRec {
	std::vector<int> nodes;    // nodes[k]: where edge k starts (nodes[0] = the start)
	std::vector<int> ranks;    // ranks[k]: the rank of edge k among its node's sorted edges
	std::vector<double> g;     // g[k]: score up to nodes[k]
};

struct QEntry {
	double f;
	int parent; // path whose first `depth` edges this one shares
	int depth;
	int rank;   // the edge taken at nodes[depth]
	bool operator<(const QEntry &o) const { return f < o.f; }
};

} // namespace

int hmm_nbest(const Hmm &hmm, const std::vector<SoftObservation> &obs, const NBestParams &p, NBestResult &out,
	      std::string &err)
{
	out = NBestResult{};
	const int N = hmm.states();
	const int M = (int)obs.size();
	if (N == 0) {
		err = "the model has no tokens";
		return -EINVAL;
	}
	if (M == 0) {
		err = "no observations";
		return -EINVAL;
	}
	if (M > p.max_observations) {
		err = std::to_string(M) + " observations: more than max_observations (" +
		      std::to_string(p.max_observations) + ")";
		return -E2BIG;
	}
	if (p.n < 1 || p.max_paths < 1) {
		err = "n and max_paths must be at least 1";
		return -EINVAL;
	}
	const Matrix &A = hmm.a(), &B = hmm.b();
	const EditModel &em = hmm.edits();
	Graph G;
	G.M = M;
	G.N = N;
	G.edits = p.use_edits && (em.p_omit > 0 || em.p_insert > 0);
	G.trailing = p.allow_trailing_omission;
	if (G.edits) {
		G.close = std::log1p(-em.p_insert);
		G.l_emit = std::log1p(-em.p_omit);
		G.l_omit = em.p_omit > 0 ? std::log(em.p_omit) : kNegInf;
		G.l_ins = em.p_insert > 0 ? std::log(em.p_insert) : kNegInf;
	}
	G.lT.resize((size_t)(N + 1) * (size_t)N);
	for (int s = 0; s <= N; s++)
		for (int t = 0; t < N; t++)
			G.lT[(size_t)s * (size_t)N + (size_t)t] =
				std::log(s == N ? hmm.pi()[(size_t)t] : A[(size_t)s][(size_t)t]);
	// The evidence of each position: normalised weights over read symbols, through B.
	G.lE.resize((size_t)M * (size_t)N);
	G.lI.resize((size_t)M * (size_t)(N + 1));
	std::vector<std::pair<int, double>> w;
	for (int i = 0; i < M; i++) {
		w.clear();
		double sum = 0;
		int dropped = 0;
		for (const TokenWeight &tw : obs[(size_t)i]) {
			if (!std::isfinite(tw.weight) || tw.weight < 0) {
				err = "observation " + std::to_string(i) + " \"" + tw.token +
				      "\": weight negative or not finite";
				return -EINVAL;
			}
			const int k = hmm.vocabulary().index(tw.token);
			if (k < 0) {
				if (p.unknown_uninformative) {
					dropped++;
					continue;
				}
				std::string c;
				err = "observation " + std::to_string(i) + " \"" + tw.token + "\": " +
				      (Vocabulary::canonical(tw.token, c) ? "not in the model's vocabulary" : "unknown token");
				return -ENOENT;
			}
			if (tw.weight > 0) {
				w.emplace_back(k, tw.weight);
				sum += tw.weight;
			}
		}
		if (w.empty() && dropped == 0) {
			err = "observation " + std::to_string(i) + ": no token with a positive weight";
			return -EINVAL;
		}
		for (auto &e : w)
			e.second /= sum;
		const bool flat = w.empty(); // only unknown tokens, allowed: the same evidence for all
		for (int t = 0; t < N; t++) {
			double l = 0;
			for (const auto &[k, wk] : w)
				l += wk * B[(size_t)t][(size_t)k];
			G.lE[(size_t)i * (size_t)N + (size_t)t] = flat ? -std::log(double(N)) : std::log(l);
		}
		// An insertion: the same token again (through B) or any token, uniformly.
		for (int s = 0; s <= N; s++) {
			double l = 0;
			for (const auto &[k, wk] : w)
				l += wk * ((s == N ? 0 : em.dup_fraction * B[(size_t)s][(size_t)k]) +
					   (s == N ? 1.0 : 1.0 - em.dup_fraction) / double(N));
			G.lI[(size_t)i * (size_t)(N + 1) + (size_t)s] =
				G.l_ins + (flat ? -std::log(double(N)) : std::log(l));
		}
	}
	G.Tl.resize(G.lT.size());
	G.El.resize(G.lE.size());
	G.Il.resize(G.lI.size());
	for (size_t k = 0; k < G.lT.size(); k++)
		G.Tl[k] = std::exp(G.lT[k]);
	for (size_t k = 0; k < G.lE.size(); k++)
		G.El[k] = std::exp(G.lE[k]);
	for (size_t k = 0; k < G.lI.size(); k++)
		G.Il[k] = std::exp(G.lI[k]);
	G.solve();
	const int start = G.node(0, N, 0);
	out.log_evidence = G.hs[(size_t)start];
	if (G.h[(size_t)start] == kNegInf) {
		err = "no token sequence explains the observations";
		return -EINVAL;
	}

	// Out-edges, built the first time a node is reached and ordered as far as asked.
	std::vector<EdgeList> succ((size_t)G.nodes());
	auto edge_at = [&](int v, size_t rank) -> const Edge * {
		EdgeList &l = succ[(size_t)v];
		if (!l.built) {
			l.built = true;
			const int f = v % 2, s = (v / 2) % (N + 1), i = v / 2 / (N + 1);
			G.edges(i, s, f, [&](EdgeKind kind, int token, int child, double wt) {
				const double sc = wt + (child < 0 ? 0 : G.h[(size_t)child]);
				if (sc > kNegInf)
					l.e.push_back(Edge{sc, wt, child, token, kind});
			});
		}
		if (rank >= l.e.size())
			return nullptr;
		while (rank >= l.sorted) {
			// The next best few, in order: the ones before `sorted` are the best already.
			const size_t want = std::min(l.e.size(), std::max<size_t>(4, 2 * l.sorted));
			std::partial_sort(l.e.begin() + (long)l.sorted, l.e.begin() + (long)want, l.e.end(), edge_before);
			l.sorted = want;
		}
		return &l.e[rank];
	};

	// Paths in order of score (docs: each queue entry is a path = a parent's prefix, one
	// deviation edge, then the best completion; with the exact h every completion is optimal, so
	// the pops come out best first, each path once).
	std::vector<PathRec> paths;
	std::priority_queue<QEntry> q;
	std::unordered_set<std::string> seen;
	q.push(QEntry{G.h[(size_t)start], -1, 0, 0});
	while (!q.empty() && (int)out.hypotheses.size() < p.n) {
		if (out.paths >= p.max_paths) {
			out.truncated = true;
			break;
		}
		const QEntry e = q.top();
		q.pop();
		out.paths++;
		PathRec r;
		if (e.parent < 0) {
			r.nodes.push_back(start);
			r.g.push_back(0);
		} else {
			const PathRec &par = paths[(size_t)e.parent];
			r.nodes.assign(par.nodes.begin(), par.nodes.begin() + e.depth + 1);
			r.ranks.assign(par.ranks.begin(), par.ranks.begin() + e.depth);
			r.g.assign(par.g.begin(), par.g.begin() + e.depth + 1);
		}
		int rank = e.rank;
		for (;;) {
			const Edge &ed = *edge_at(r.nodes.back(), (size_t)rank);
			r.ranks.push_back(rank);
			if (ed.child < 0)
				break;
			r.g.push_back(r.g.back() + ed.w);
			r.nodes.push_back(ed.child);
			rank = 0;
		}
		const int id = (int)paths.size();
		for (size_t k = (size_t)e.depth; k < r.ranks.size(); k++) {
			const int next = r.ranks[k] + 1;
			if (const Edge *nx = edge_at(r.nodes[k], (size_t)next))
				q.push(QEntry{r.g[k] + nx->score, id, (int)k, next});
		}
		// The path's tokens and alignment.
		Hypothesis hyp;
		std::vector<int> x;
		std::string key;
		double score = 0;
		for (size_t k = 0; k < r.ranks.size(); k++) {
			const Edge &ed = *edge_at(r.nodes[k], (size_t)r.ranks[k]);
			score += ed.w;
			const int i = r.nodes[k] / 2 / (N + 1);
			if (ed.kind == kEmit || ed.kind == kOmit) {
				x.push_back(ed.token);
				hyp.source.push_back(ed.kind == kEmit ? i : -1);
				for (int byte = 0; byte < 4; byte++)
					key += char((unsigned)ed.token >> (8 * byte) & 0xffu);
			} else if (ed.kind == kInsert) {
				hyp.inserted.push_back(i);
			}
		}
		paths.push_back(std::move(r));
		if (!seen.insert(key).second) {
			out.duplicates++;
			continue;
		}
		for (int t : x)
			hyp.tokens.push_back(hmm.vocabulary().name(t));
		if (p.accept && !p.accept(hyp.tokens)) {
			out.rejected++;
			continue;
		}
		hyp.log_prob = score;
		hyp.log_prob_all = G.sum_alignments(x);
		out.hypotheses.push_back(std::move(hyp));
	}
	out.exhausted = q.empty() && !out.truncated;
	double z = kNegInf;
	for (const Hypothesis &h : out.hypotheses)
		z = log_add(z, h.log_prob_all);
	for (Hypothesis &h : out.hypotheses)
		h.posterior = std::exp(h.log_prob_all - z);
	return 0;
}

} // namespace db::vision
