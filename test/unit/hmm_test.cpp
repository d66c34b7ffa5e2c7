// SPDX-License-Identifier: Apache-2.0
// The dialog engine's uncertainty model (vision/hmm.h, vision/input_model.h,
// docs/dialog-uncertainty.md): forward/backward and Viterbi against brute force, Baum-Welch
// recovering a known model with a log-likelihood that never falls, the N-best decoder against
// enumeration, the input models, the corpus (every line compiles), the thesis's worked error
// (§8.2.5) and garbage input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include "../../vision/cards.h"
#include "../../vision/hmm.h"
#include "../../vision/input_model.h"
#include "../../vision/robochat.h"
#include "../../vision/tokens.h"

using namespace db::vision;

namespace {

std::string root_file(const std::string &rel)
{
	const char *r = std::getenv("DIVEBUDDY_ROOT");
	return r && *r ? std::string(r) + "/" + rel : rel;
}

// Comma-separated as the thesis's tables print them ("TURN LEFT" keeps its space), else
// space-separated.
std::vector<std::string> words(const std::string &s)
{
	const char sep = s.find(',') != std::string::npos ? ',' : ' ';
	std::vector<std::string> out;
	std::string w;
	for (char c : s + sep)
		if (c == sep) {
			const size_t a = w.find_first_not_of(' '), b = w.find_last_not_of(' ');
			if (a != std::string::npos)
				out.push_back(w.substr(a, b - a + 1));
			w.clear();
		} else {
			w += c;
		}
	return out;
}

std::vector<std::string> canon(const std::vector<std::string> &t)
{
	std::vector<std::string> out;
	for (const std::string &s : t) {
		std::string c;
		EXPECT_TRUE(Vocabulary::canonical(s, c)) << s;
		out.push_back(c);
	}
	return out;
}

std::string join(const std::vector<std::string> &t)
{
	std::string s;
	for (const std::string &x : t)
		s += (s.empty() ? "" : " ") + x;
	return s;
}

// The RoboChat grammar as the dialog uses it: one program, ending with its only EXECUTE.
bool grammar(const std::vector<std::string> &t)
{
	if (t.empty() || t.back() != "EXECUTE" || std::count(t.begin(), t.end(), std::string("EXECUTE")) != 1)
		return false;
	Program p;
	RoboChatError e;
	return robochat_compile(t, p, e);
}

Vocabulary vocab(const std::vector<std::string> &names)
{
	Vocabulary v;
	for (const std::string &n : names)
		EXPECT_GE(v.add(n), 0) << n;
	return v;
}

std::vector<double> random_row(size_t n, std::mt19937_64 &rng)
{
	std::vector<double> r(n);
	double s = 0;
	for (double &x : r)
		s += (x = 0.05 + hmm_uniform01(rng));
	for (double &x : r)
		x /= s;
	return r;
}

Hmm random_hmm(const std::vector<std::string> &names, uint64_t seed)
{
	std::mt19937_64 rng(seed);
	const size_t n = names.size();
	Matrix a, b;
	for (size_t i = 0; i < n; i++) {
		a.push_back(random_row(n, rng));
		b.push_back(random_row(n, rng));
	}
	Hmm h;
	std::string err;
	EXPECT_EQ(0, h.set(vocab(names), random_row(n, rng), a, b, err)) << err;
	return h;
}

// Every state sequence of length T over n states, in lexicographic order.
std::vector<std::vector<int>> all_sequences(int n, int T)
{
	std::vector<std::vector<int>> out;
	std::vector<int> s((size_t)T, 0);
	for (;;) {
		out.push_back(s);
		int k = T - 1;
		while (k >= 0 && ++s[(size_t)k] == n)
			s[(size_t)k--] = 0;
		if (k < 0)
			return out;
	}
}

double brute_joint(const Hmm &h, const std::vector<int> &s, const std::vector<int> &o)
{
	double p = h.pi()[(size_t)s[0]] * h.b()[(size_t)s[0]][(size_t)o[0]];
	for (size_t t = 1; t < o.size(); t++)
		p *= h.a()[(size_t)s[t - 1]][(size_t)s[t]] * h.b()[(size_t)s[t]][(size_t)o[t]];
	return p;
}

const std::vector<std::string> kTiny = {"FORWARD", "UP", "STOP"};

// ---- the thesis's programs ----

const char *kTable82 =
	"FORWARD, TURN LEFT, FORWARD, TURN RIGHT, REVERSE, STOP, FORWARD, SURFACE, TURN RIGHT, SURFACE, STOP, "
	"FORWARD, DEPTH, 1, 0, TURN RIGHT, FORWARD, STOP, TAKE PICTURE, SURFACE, GPSFIX, DEPTH, 1, 5, FORWARD, "
	"TURN RIGHT, FORWARD, TAKE PICTURE, 1, 0, TURN LEFT, FORWARD, SURFACE, STOP, EXECUTE";
const char *kTable83[] = {
	"FORWARD, 3, PICTURE, LEFT, 3, PICTURE, UP, GPSFIX, GPSBEARING, EXECUTE",
	"FORWARD, 9, LEFT, 6, FORWARD, 9, MOVIE, 9, RIGHT, 3, SURFACE, STOP, GPSFIX, EXECUTE",
	"LEFT, 6, RIGHT, 3, MOVIE, 3, TUNETRACKER, FOLLOW, 6, UP, GPSFIX, EXECUTE",
};
// §8.2.5: user 2's trial of program 3.
const char *kWorkedError = "LEFT 9 RIGHT 3 MOVIE 3 FOLLOW FOLLOW 9 UP GPSFIX EXECUTE";

const Hmm &sector_hmm()
{
	static Hmm h;
	static bool done = false;
	if (!done) {
		done = true;
		TrainReport rep;
		std::string err;
		EXPECT_TRUE(hmm_train_from_corpus(root_file("config/robochat-corpus.txt"), SectorGestureInput(), h,
						  rep, err))
			<< err;
	}
	return h;
}

const TokenMap &shipped_tokens()
{
	static TokenMap m;
	static bool loaded = false;
	if (!loaded) {
		std::string err;
		loaded = m.load(root_file("config/tokens.ini"), err);
		EXPECT_TRUE(loaded) << err;
	}
	return m;
}

const MarkerInput &marker_input()
{
	static MarkerInputParams p;
	static bool done = false;
	if (!done) {
		done = true;
		std::string err;
		EXPECT_EQ(0, marker_flipbook_order(shipped_tokens(), MarkerFamily::AprilTag, p.card_order, err)) << err;
	}
	static MarkerInput m(p);
	return m;
}

const Hmm &marker_hmm()
{
	static Hmm h;
	static bool done = false;
	if (!done) {
		done = true;
		TrainReport rep;
		std::string err;
		CorpusTrainParams cp;
		cp.simulations_per_program = 1; // 52 tokens: Baum-Welch costs 52^2 a symbol
		cp.baum_welch.max_iterations = 3;
		EXPECT_TRUE(hmm_train_from_corpus(root_file("config/robochat-corpus.txt"), marker_input(), cp, h, rep,
						  err))
			<< err;
	}
	return h;
}

int rank_of(const NBestResult &r, const std::vector<std::string> &want)
{
	for (size_t i = 0; i < r.hypotheses.size(); i++)
		if (r.hypotheses[i].tokens == want)
			return (int)i;
	return -1;
}

void expect_sorted_unique(const NBestResult &r)
{
	std::set<std::vector<std::string>> seen;
	for (size_t i = 0; i < r.hypotheses.size(); i++) {
		EXPECT_TRUE(seen.insert(r.hypotheses[i].tokens).second) << "duplicate at " << i;
		if (i) {
			EXPECT_LE(r.hypotheses[i].log_prob, r.hypotheses[i - 1].log_prob + 1e-12) << "at " << i;
		}
		EXPECT_GE(r.hypotheses[i].log_prob_all, r.hypotheses[i].log_prob - 1e-9) << "at " << i;
	}
}

} // namespace

// ---- vocabulary ----

TEST(HmmVocabulary, CanonicalisesThroughTheLexerAndRejectsUnknownNames)
{
	Vocabulary v;
	const int left = v.add("LEFT");
	ASSERT_GE(left, 0);
	EXPECT_EQ(left, v.add("TURN_LEFT"));
	EXPECT_EQ(left, v.add("turn left"));
	EXPECT_EQ(left, v.index("Left"));
	EXPECT_EQ("TURN_LEFT", v.name(left));
	EXPECT_EQ(1, v.size());
	EXPECT_EQ(-ENOENT, v.add("WIBBLE"));
	EXPECT_EQ(-ENOENT, v.add(""));
	EXPECT_EQ(1, v.size());
	EXPECT_EQ(-1, v.index("WIBBLE"));
	EXPECT_EQ(-1, v.index("FORWARD")); // a token, but not in this vocabulary
	const int nine = v.add("9");
	EXPECT_EQ(nine, v.index("9"));
	std::string c;
	EXPECT_TRUE(Vocabulary::canonical("movie", c));
	EXPECT_EQ("RECORD_VIDEO", c);
	EXPECT_FALSE(Vocabulary::canonical("<UNK>", c));
}

// ---- forward, backward, Viterbi ----

TEST(Hmm, ForwardBackwardMatchBruteForceEnumeration)
{
	const Hmm h = random_hmm(kTiny, 7);
	const std::vector<int> obs = {0, 2, 2, 1, 0};
	double brute = 0;
	std::vector<std::vector<double>> post(obs.size(), std::vector<double>(3, 0));
	for (const auto &s : all_sequences(3, (int)obs.size())) {
		const double p = brute_joint(h, s, obs);
		brute += p;
		for (size_t t = 0; t < obs.size(); t++)
			post[t][(size_t)s[t]] += p;
	}
	Matrix alpha, beta;
	std::vector<double> scale;
	double ll = 0;
	ASSERT_EQ(0, h.forward(obs, alpha, scale, ll));
	ASSERT_EQ(0, h.backward(obs, scale, beta));
	EXPECT_NEAR(std::log(brute), ll, 1e-12);
	for (size_t t = 0; t < obs.size(); t++)
		for (size_t i = 0; i < 3; i++)
			EXPECT_NEAR(post[t][i] / brute, alpha[t][i] * beta[t][i], 1e-12) << "t " << t << " state " << i;
}

TEST(Hmm, ForwardDoesNotUnderflowOnLongSequences)
{
	const Hmm h = random_hmm(kTiny, 11);
	std::mt19937_64 rng(3);
	for (int len : {200, 10000}) {
		std::vector<int> st, obs;
		h.sample(len, rng, st, obs);
		double ll = 0;
		ASSERT_EQ(0, h.log_likelihood(obs, ll));
		// An independent forward pass in log space.
		std::vector<double> la(3);
		for (size_t j = 0; j < 3; j++)
			la[j] = std::log(h.pi()[j]) + std::log(h.b()[j][(size_t)obs[0]]);
		for (size_t t = 1; t < obs.size(); t++) {
			std::vector<double> nb(3);
			for (size_t j = 0; j < 3; j++) {
				double m = -1e300, s = 0;
				for (size_t i = 0; i < 3; i++)
					m = std::max(m, la[i] + std::log(h.a()[i][j]));
				for (size_t i = 0; i < 3; i++)
					s += std::exp(la[i] + std::log(h.a()[i][j]) - m);
				nb[j] = m + std::log(s) + std::log(h.b()[j][(size_t)obs[t]]);
			}
			la = nb;
		}
		const double m = *std::max_element(la.begin(), la.end());
		const double ref = m + std::log(std::exp(la[0] - m) + std::exp(la[1] - m) + std::exp(la[2] - m));
		EXPECT_TRUE(std::isfinite(ll)) << len;
		EXPECT_LT(ll, -0.1 * len) << len; // far below what a double could hold as a probability
		EXPECT_NEAR(ref, ll, 1e-9 * len) << len;
	}
}

TEST(Hmm, ViterbiEqualsBruteForce)
{
	for (uint64_t seed = 1; seed <= 20; seed++) {
		const Hmm h = random_hmm(kTiny, seed);
		std::mt19937_64 rng(seed * 77);
		std::vector<int> st, obs;
		h.sample(6, rng, st, obs);
		double best = -1;
		std::vector<int> arg;
		for (const auto &s : all_sequences(3, 6)) {
			const double p = brute_joint(h, s, obs);
			if (p > best) {
				best = p;
				arg = s;
			}
		}
		std::vector<int> path;
		double lp = 0;
		ASSERT_EQ(0, h.viterbi(obs, path, lp));
		EXPECT_EQ(arg, path) << "seed " << seed;
		EXPECT_NEAR(std::log(best), lp, 1e-12) << "seed " << seed;
		double lj = 0;
		ASSERT_EQ(0, h.log_joint(path, obs, lj));
		EXPECT_NEAR(lp, lj, 1e-12);
	}
}

TEST(Hmm, BadSequencesAreErrors)
{
	const Hmm h = random_hmm(kTiny, 1);
	Matrix alpha;
	std::vector<double> scale;
	std::vector<int> path;
	double ll = 0;
	EXPECT_EQ(-EINVAL, h.forward({}, alpha, scale, ll));
	EXPECT_EQ(-EINVAL, h.forward({0, 3}, alpha, scale, ll));
	EXPECT_EQ(-EINVAL, h.viterbi({-1}, path, ll));
	EXPECT_EQ(-EINVAL, Hmm().log_likelihood({0}, ll));
	std::vector<int> sym;
	std::string err;
	EXPECT_EQ(-ENOENT, h.encode({"FORWARD", "LEFT"}, sym, err));
	EXPECT_NE(std::string::npos, err.find("token 1 \"LEFT\": not in the model's vocabulary")) << err;
	EXPECT_EQ(-ENOENT, h.encode({"WIBBLE"}, sym, err));
	EXPECT_NE(std::string::npos, err.find("unknown token")) << err;
	Hmm g;
	EXPECT_EQ(-EINVAL, g.set(vocab(kTiny), {1, 0}, {}, {}, err)); // pi has two entries for three tokens
	EXPECT_EQ(-EINVAL, g.set(vocab(kTiny), {1, 0, NAN}, Matrix(3, {1, 1, 1}), Matrix(3, {1, 1, 1}), err));
	EXPECT_EQ(-EINVAL, g.set(vocab(kTiny), {1, 0, 0}, Matrix(3, {0, 0, 0}), Matrix(3, {1, 1, 1}), err));
	EXPECT_EQ(-EINVAL, g.set_edits(EditModel{1.0, 0, 0.5}, err));
	EXPECT_EQ(-EINVAL, g.set_edits(EditModel{0, -0.1, 0.5}, err));
}

// ---- training ----

namespace {

struct TwoState {
	Hmm truth, start;
	std::vector<std::vector<int>> data;
	TwoState()
	{
		const Vocabulary v2 = vocab({"FORWARD", "STOP"});
		const Matrix b = {{0.7, 0.2, 0.1}, {0.1, 0.3, 0.6}};
		// Three symbols need three tokens; the third state is made unreachable.
		const Vocabulary v3 = vocab({"FORWARD", "STOP", "UP"});
		std::string err;
		EXPECT_EQ(0, truth.set(v3, {0.6, 0.4, 0}, {{0.85, 0.15, 0}, {0.2, 0.8, 0}, {0.5, 0.5, 0}},
				       {b[0], b[1], {1, 1, 1}}, err, 0))
			<< err;
		EXPECT_EQ(0, start.set(v3, {0.5, 0.5, 0}, {{0.6, 0.4, 0}, {0.4, 0.6, 0}, {0.5, 0.5, 0}},
				       {{0.5, 0.3, 0.2}, {0.2, 0.3, 0.5}, {1, 1, 1}}, err, 0))
			<< err;
		std::mt19937_64 rng(2024);
		for (int s = 0; s < 100; s++) {
			std::vector<int> st, obs;
			truth.sample(200, rng, st, obs);
			data.push_back(obs);
		}
	}
};

} // namespace

TEST(HmmBaumWelch, RecoversAKnownModelAndLogLikelihoodNeverFalls)
{
	TwoState m;
	Hmm h = m.start;
	TrainParams p;
	p.pseudo_count = 0; // plain EM: the log-likelihood itself never falls
	p.min_prob = 0;
	p.max_iterations = 500;
	p.tolerance_per_symbol = 1e-10;
	TrainReport r;
	ASSERT_EQ(0, h.baum_welch(m.data, p, r));
	EXPECT_EQ(100, r.sequences);
	EXPECT_EQ(20000.0, r.symbols);
	EXPECT_TRUE(r.converged) << r.iterations << " iterations";
	ASSERT_EQ((size_t)r.iterations + 1, r.log_likelihood.size());
	for (size_t i = 1; i < r.log_likelihood.size(); i++)
		EXPECT_GE(r.log_likelihood[i], r.log_likelihood[i - 1] - 1e-9 * std::fabs(r.log_likelihood[i]))
			<< "iteration " << i;
	EXPECT_GT(r.final_log_likelihood, r.initial_log_likelihood + 100);
	// The same states as the truth: the start's state 0 emits symbol 0 most, as the truth's does.
	for (size_t i = 0; i < 2; i++) {
		for (size_t j = 0; j < 2; j++)
			EXPECT_NEAR(m.truth.a()[i][j], h.a()[i][j], 0.05) << "A " << i << j;
		for (size_t k = 0; k < 3; k++)
			EXPECT_NEAR(m.truth.b()[i][k], h.b()[i][k], 0.05) << "B " << i << k;
		EXPECT_NEAR(m.truth.pi()[i], h.pi()[i], 0.15) << "pi " << i; // 100 first symbols only
	}
	// It is at least as good as the truth on its own data (a maximum of the likelihood).
	double truth_ll = 0;
	for (const auto &s : m.data) {
		double l = 0;
		ASSERT_EQ(0, m.truth.log_likelihood(s, l));
		truth_ll += l;
	}
	EXPECT_GE(r.final_log_likelihood, truth_ll - 1e-6);
}

TEST(HmmBaumWelch, WithPseudoCountsTheObjectiveNeverFallsAndNothingIsZero)
{
	TwoState m;
	Hmm h = m.start;
	TrainParams p;
	p.pseudo_count = 0.5;
	p.min_prob = 0;
	p.max_iterations = 40;
	TrainReport r;
	ASSERT_EQ(0, h.baum_welch(m.data, p, r));
	for (size_t i = 1; i < r.log_objective.size(); i++)
		EXPECT_GE(r.log_objective[i], r.log_objective[i - 1] - 1e-9 * std::fabs(r.log_objective[i]))
			<< "iteration " << i;
	// The unreachable third state's row and column: pseudo-counts keep them above zero.
	for (size_t i = 0; i < 3; i++) {
		EXPECT_GT(h.pi()[i], 0);
		for (size_t j = 0; j < 3; j++) {
			EXPECT_GT(h.a()[i][j], 0) << i << j;
			EXPECT_GT(h.b()[i][j], 0) << i << j;
		}
	}
	// And the stopping rule: max_iterations when the tolerance cannot be met.
	Hmm g = m.start;
	p.max_iterations = 3;
	p.tolerance_per_symbol = 0;
	ASSERT_EQ(0, g.baum_welch(m.data, p, r));
	EXPECT_EQ(3, r.iterations);
	EXPECT_FALSE(r.converged);
	// A weight of 2 is the sequence twice.
	Hmm w1 = m.start, w2 = m.start;
	TrainReport r1, r2;
	p.weights = {2, 1};
	ASSERT_EQ(0, w1.baum_welch({m.data[0], m.data[1]}, p, r1));
	p.weights.clear();
	ASSERT_EQ(0, w2.baum_welch({m.data[0], m.data[0], m.data[1]}, p, r2));
	EXPECT_NEAR(r2.final_log_likelihood, r1.final_log_likelihood, 1e-9 * std::fabs(r2.final_log_likelihood));
	for (size_t i = 0; i < 2; i++)
		for (size_t j = 0; j < 2; j++)
			EXPECT_NEAR(w2.a()[i][j], w1.a()[i][j], 1e-12);
	p.weights = {1};
	EXPECT_EQ(-EINVAL, g.baum_welch({m.data[0], m.data[1]}, p, r)); // one weight for two
	p.weights.clear();
	EXPECT_EQ(-EINVAL, g.baum_welch({}, p, r));
	EXPECT_EQ(-EINVAL, g.baum_welch({{0, 9}}, p, r));
}

TEST(HmmSupervised, CountsAlignedPairsWithPseudoCountsAndAPrior)
{
	Hmm h(vocab(kTiny));
	SupervisedParams p;
	p.pseudo_count = 0;
	std::string err;
	// Intended: F U U S / F S; observed: F U S S / U S.
	ASSERT_EQ(0, h.estimate_supervised({{0, 1, 1, 2}, {0, 2}}, {{0, 1, 2, 2}, {1, 2}}, p, err)) << err;
	EXPECT_NEAR(1.0, h.pi()[0], 1e-9);
	EXPECT_NEAR(0.5, h.a()[0][1], 1e-9); // F -> U once, F -> S once
	EXPECT_NEAR(0.5, h.a()[0][2], 1e-9);
	EXPECT_NEAR(0.5, h.a()[1][1], 1e-9);
	EXPECT_NEAR(0.5, h.b()[0][0], 1e-9); // F read as F once, as U once
	EXPECT_NEAR(0.5, h.b()[1][2], 1e-9); // U read as S once of twice
	EXPECT_NEAR(1.0, h.b()[2][2], 1e-9);
	EXPECT_GT(h.b()[2][0], 0); // floored, never exactly zero
	// A prior of weight 2 on the identity: S now has 2 prior + 2 counted readings as S.
	p.b_prior = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
	p.b_prior_weight = 2;
	ASSERT_EQ(0, h.estimate_supervised({{0, 1, 1, 2}, {0, 2}}, {{0, 1, 2, 2}, {1, 2}}, p, err)) << err;
	EXPECT_NEAR(0.75, h.b()[0][0], 1e-9); // (2 + 1) / (2 + 2)
	// Weights: the first sequence twice, the second not at all.
	Hmm w1(vocab(kTiny)), w2(vocab(kTiny));
	SupervisedParams pw;
	ASSERT_EQ(0, w2.estimate_supervised({{0, 1, 1, 2}, {0, 1, 1, 2}}, {}, pw, err)) << err;
	pw.weights = {2, 0};
	ASSERT_EQ(0, w1.estimate_supervised({{0, 1, 1, 2}, {0, 2}}, {}, pw, err)) << err;
	EXPECT_EQ(w2.to_text(), w1.to_text());
	pw.weights = {-1, 0};
	EXPECT_EQ(-EINVAL, w1.estimate_supervised({{0, 1, 1, 2}, {0, 2}}, {}, pw, err));
	EXPECT_EQ(-EINVAL, h.estimate_supervised({{0, 1}}, {{0}}, p, err));
	EXPECT_NE(std::string::npos, err.find("differ in length")) << err;
	EXPECT_EQ(-EINVAL, h.estimate_supervised({{0, 5}}, {}, p, err));
}

TEST(HmmFile, SaveLoadRoundTripIsExactAndBadFilesAreErrors)
{
	Hmm h = random_hmm({"FORWARD", "LEFT", "9", "EXECUTE"}, 5);
	std::string err;
	ASSERT_EQ(0, h.set_edits(EditModel{0.01, 0.02, 0.7}, err));
	const std::string path = testing::TempDir() + "hmm_test_model.txt";
	ASSERT_EQ(0, h.save(path, err)) << err;
	Hmm g;
	ASSERT_EQ(0, g.load(path, err)) << err;
	std::remove(path.c_str());
	EXPECT_EQ(h.to_text(), g.to_text());
	EXPECT_EQ(h.vocabulary().names(), g.vocabulary().names());
	EXPECT_EQ("TURN_LEFT", g.vocabulary().name(1));
	for (size_t i = 0; i < 4; i++) {
		EXPECT_EQ(h.pi()[i], g.pi()[i]);
		EXPECT_EQ(h.a()[i], g.a()[i]);
		EXPECT_EQ(h.b()[i], g.b()[i]);
	}
	EXPECT_EQ(0.7, g.edits().dup_fraction);

	const std::string good = h.to_text();
	auto replaced = [&](const std::string &from, const std::string &to) {
		std::string s = good;
		const size_t at = s.find(from);
		EXPECT_NE(std::string::npos, at) << from;
		return s.replace(at, from.size(), to);
	};
	auto replaced_first_number_after = [&](const std::string &from, const std::string &to) {
		std::string s = good;
		const size_t at = s.find(from) + from.size();
		return s.replace(at, s.find(' ', at) - at, to);
	};
	struct Bad {
		std::string text, message;
	} bad[] = {
		{"", "expected \"divebuddy-hmm 1\""},
		{replaced("divebuddy-hmm 1", "divebuddy-hmm 2"), ":2: unsupported version"},
		{replaced("TURN_LEFT", "WIBBLE"), ":5: unknown token \"WIBBLE\""},
		{replaced("TURN_LEFT", "FORWARD"), "given twice"},
		{replaced("\nend", ""), "expected \"end\""},
		{replaced("\npi\n", "\npi\n0.9 "), "expected \"a\""}, // one number too many
		{replaced_first_number_after("\npi\n", "0.9"), ":10: a row of pi, a or b does not sum to 1"},
		{replaced("edits 0.01", "edits 1.5"), "edit model"},
	};
	for (const Bad &b : bad) {
		Hmm x = h;
		EXPECT_EQ(-EINVAL, x.from_text(b.text, "m.txt", err));
		EXPECT_NE(std::string::npos, err.find(b.message)) << "got: " << err;
		EXPECT_EQ(good, x.to_text()); // unchanged on error
	}
	EXPECT_EQ(-EIO, g.load("/nonexistent/dir/model.txt", err));
	EXPECT_EQ(-EIO, h.save("/nonexistent/dir/model.txt", err));
}

// ---- N best ----

TEST(HmmNBest, WithoutEditsItIsTheExactEnumerationAndItsFirstIsViterbi)
{
	for (uint64_t seed = 1; seed <= 5; seed++) {
		const Hmm h = random_hmm(kTiny, seed);
		std::mt19937_64 rng(seed);
		std::vector<int> st, obs;
		h.sample(4, rng, st, obs);
		std::vector<std::string> tokens;
		for (int o : obs)
			tokens.push_back(h.vocabulary().name(o));
		NBestParams p;
		p.use_edits = false;
		p.n = 100;
		NBestResult r;
		std::string err;
		ASSERT_EQ(0, hmm_nbest(h, hard_observations(tokens), p, r, err)) << err;
		ASSERT_EQ(81u, r.hypotheses.size()); // 3^4: every sequence, then the search is exhausted
		EXPECT_TRUE(r.exhausted);
		expect_sorted_unique(r);
		std::vector<std::pair<double, std::vector<int>>> brute;
		double z = 0;
		for (const auto &s : all_sequences(3, 4)) {
			const double pj = brute_joint(h, s, obs);
			brute.emplace_back(pj, s);
			z += pj;
		}
		std::sort(brute.begin(), brute.end(), [](auto &a, auto &b) { return a.first > b.first; });
		for (size_t i = 0; i < 10; i++) {
			EXPECT_NEAR(std::log(brute[i].first), r.hypotheses[i].log_prob, 1e-9) << i;
			EXPECT_NEAR(r.hypotheses[i].log_prob, r.hypotheses[i].log_prob_all, 1e-9) << i; // one alignment
			EXPECT_NEAR(brute[i].first / z, r.hypotheses[i].posterior, 1e-9) << i;
		}
		EXPECT_NEAR(std::log(z), r.log_evidence, 1e-9);
		std::vector<int> vit;
		double lp = 0;
		ASSERT_EQ(0, h.viterbi(obs, vit, lp));
		std::vector<std::string> vt;
		for (int s : vit)
			vt.push_back(h.vocabulary().name(s));
		EXPECT_EQ(vt, r.hypotheses[0].tokens);
		EXPECT_NEAR(lp, r.hypotheses[0].log_prob, 1e-9);
	}
}

TEST(HmmNBest, WithEditsEveryAlignmentIsCountedOnce)
{
	// Small enough to enumerate: every sequence of every alignment, whose probabilities must add
	// up to the forward sum over the whole graph.
	Hmm h = random_hmm({"FORWARD", "STOP"}, 3);
	std::string err;
	ASSERT_EQ(0, h.set_edits(EditModel{0.1, 0.15, 0.6}, err));
	NBestParams p;
	p.n = 100000;
	p.max_paths = 1000000;
	for (bool trailing : {false, true}) {
		p.allow_trailing_omission = trailing;
		NBestResult r;
		ASSERT_EQ(0, hmm_nbest(h, hard_observations({"FORWARD", "STOP", "STOP"}), p, r, err)) << err;
		EXPECT_TRUE(r.exhausted);
		EXPECT_FALSE(r.truncated);
		expect_sorted_unique(r);
		EXPECT_GT(r.duplicates, 0); // "STOP STOP" read, "STOP" meant: an insertion, or not
		double sum = 0;
		size_t longest = 0, shortest = 99;
		for (const Hypothesis &x : r.hypotheses) {
			sum += std::exp(x.log_prob_all);
			longest = std::max(longest, x.tokens.size());
			shortest = std::min(shortest, x.tokens.size());
			EXPECT_EQ(x.tokens.size(), x.source.size());
			EXPECT_EQ(3u, x.inserted.size() + std::count_if(x.source.begin(), x.source.end(),
									[](int s) { return s >= 0; }));
		}
		EXPECT_NEAR(std::exp(r.log_evidence), sum, 1e-12 + 1e-9 * sum);
		EXPECT_EQ(trailing ? 7u : 6u, longest); // an omission before each observation (and after)
		EXPECT_EQ(1u, shortest);               // one token, two insertions
	}
}

TEST(HmmNBest, AcceptKeepsOnlyWhatTheGrammarTakes)
{
	const Hmm &h = sector_hmm();
	NBestParams p;
	p.accept = grammar;
	NBestResult r;
	std::string err;
	ASSERT_EQ(0, hmm_nbest(h, hard_observations(words("FORWARD 3 STOP EXECUTE")), p, r, err)) << err;
	ASSERT_EQ(20u, r.hypotheses.size());
	for (const Hypothesis &x : r.hypotheses)
		EXPECT_TRUE(grammar(x.tokens)) << join(x.tokens);
	EXPECT_GT(r.rejected, 0);
	EXPECT_EQ(canon(words("FORWARD 3 STOP EXECUTE")), r.hypotheses[0].tokens);
	double s = 0;
	for (const Hypothesis &x : r.hypotheses)
		s += x.posterior;
	EXPECT_NEAR(1.0, s, 1e-9);
	// A grammar that takes nothing: bounded by max_paths, an empty list, not a hang.
	p.accept = [](const std::vector<std::string> &) { return false; };
	p.max_paths = 3000;
	ASSERT_EQ(0, hmm_nbest(h, hard_observations(words("FORWARD 3 STOP EXECUTE")), p, r, err)) << err;
	EXPECT_TRUE(r.hypotheses.empty());
	EXPECT_TRUE(r.truncated);
	EXPECT_EQ(3000, r.paths);
}

// ---- input models ----

TEST(SectorGestureInput, EighteenTwentyDegreeArcsWithRightAtTenToThirty)
{
	const auto &t = SectorGestureInput::sector_tokens();
	ASSERT_EQ(18u, t.size());
	EXPECT_EQ(18u, std::set<std::string>(t.begin(), t.end()).size());
	for (const std::string &s : t) {
		std::string c;
		EXPECT_TRUE(Vocabulary::canonical(s, c) && c == s) << s;
	}
	// Table 8.3's tokens are all there.
	for (const char *prog : kTable83)
		for (const std::string &w : canon(words(prog)))
			EXPECT_NE(t.end(), std::find(t.begin(), t.end(), w)) << w;
	EXPECT_EQ("TURN_RIGHT", t[(size_t)SectorGestureInput::sector_of(10)]); // §8.2.3
	EXPECT_EQ("TURN_RIGHT", t[(size_t)SectorGestureInput::sector_of(29.9)]);
	EXPECT_EQ("FORWARD", t[(size_t)SectorGestureInput::sector_of(9.9)]);
	EXPECT_EQ("FORWARD", t[(size_t)SectorGestureInput::sector_of(-10)]);
	EXPECT_EQ("FORWARD", t[(size_t)SectorGestureInput::sector_of(359.99)]);
	EXPECT_EQ("FORWARD", t[(size_t)SectorGestureInput::sector_of(720)]);
	EXPECT_EQ(-1, SectorGestureInput::sector_of(NAN));
}

TEST(SectorGestureInput, ConfusionMatrixIsTheGaussianOverTheArcsAndMatchesDrawnStrokes)
{
	SectorGestureParams sp;
	sp.sigma_deg = 8;
	const SectorGestureInput in(sp);
	const Matrix &b = in.confusion();
	const double hit = std::erf(10 / (8 * std::sqrt(2.0))); // P(|noise| < 10°)
	for (size_t t = 0; t < 18; t++) {
		double s = 0;
		for (double v : b[t])
			s += v;
		EXPECT_NEAR(1, s, 1e-12);
		EXPECT_NEAR(hit, b[t][t], 1e-6) << t;
		EXPECT_NEAR(b[t][(t + 1) % 18], b[t][(t + 17) % 18], 1e-12) << t; // symmetric
		EXPECT_NEAR(b[0][(18 - t) % 18], b[t][0], 1e-12) << t;          // circulant
		EXPECT_GT(b[t][(t + 9) % 18], 0);                               // floored
	}
	// Monte Carlo: strokes drawn by the user model, binned into sectors.
	std::mt19937_64 rng(9);
	std::vector<double> hist(18, 0);
	const int n = 100000;
	for (int i = 0; i < n; i++)
		hist[(size_t)SectorGestureInput::sector_of(in.draw_angle_deg(5, rng))] += 1.0 / n;
	for (size_t k = 0; k < 18; k++)
		EXPECT_NEAR(b[5][k], hist[k], 0.005) << k;
	// observe(): a stroke on a boundary is half one arc, half the other.
	const SoftObservation o = in.observe(10);
	ASSERT_EQ(2u, o.size());
	EXPECT_NEAR(0.5, o[0].weight, 1e-6);
	EXPECT_NEAR(0.5, o[1].weight, 1e-6);
	const SoftObservation c = in.observe(-60); // 300°: the centre of 9
	ASSERT_EQ(1u, c.size());
	EXPECT_EQ("9", c[0].token);
	EXPECT_TRUE(in.observe(INFINITY).empty());
}

TEST(MarkerInput, NeighboursAreFlipbookNeighboursOfOneGroup)
{
	const MarkerInput &in = marker_input();
	EXPECT_TRUE(in.skipped().empty());
	size_t cards = 0;
	for (const auto &[key, token] : shipped_tokens().entries())
		cards += key.family == MarkerFamily::AprilTag;
	EXPECT_EQ((int)cards, in.vocabulary().size()); // every AprilTag card, one symbol each
	const Vocabulary &v = in.vocabulary();
	const int fwd = v.index("FORWARD");
	ASSERT_GE(fwd, 0);
	for (const auto &[u, w] : in.neighbours(fwd)) {
		EXPECT_EQ(0, card_group_of(v.name(u))) << v.name(u); // commands, like FORWARD
		EXPECT_LE(std::abs(u - fwd), 2);
		EXPECT_GT(w, 0);
	}
	const Matrix &b = in.confusion();
	for (size_t t = 0; t < b.size(); t++) {
		double s = 0;
		for (double x : b[t])
			s += x;
		EXPECT_NEAR(1, s, 1e-12);
		EXPECT_GT(b[t][t], 0.99);
	}
	// A nine is misread as a digit near it, not as a command.
	const int nine = v.index("9"), eight = v.index("8");
	EXPECT_GT(b[(size_t)nine][(size_t)eight], 100 * b[(size_t)nine][(size_t)fwd]);
	const SoftObservation o = in.observe("9", 0.7);
	ASSERT_GE(o.size(), 2u);
	EXPECT_EQ("9", o[0].token);
	EXPECT_NEAR(0.7, o[0].weight, 1e-12);
	double s = 0;
	for (const TokenWeight &w : o) {
		s += w.weight;
		EXPECT_EQ(2, card_group_of(w.token)) << w.token;
	}
	EXPECT_NEAR(1, s, 1e-12);
	EXPECT_EQ(1u, in.observe("9", 1.0).size());
	EXPECT_NEAR(0.1, in.observe("9", 0.0)[0].weight, 1e-12); // min_read_weight
	EXPECT_GT(in.edits().p_omit, 0);
	EXPECT_GT(in.edits().p_insert, 0);
	MarkerInputParams bad;
	bad.card_order = {"FORWARD", "WIBBLE", "FORWARD"};
	const MarkerInput m(bad);
	EXPECT_EQ(1, m.vocabulary().size());
	EXPECT_EQ(2u, m.skipped().size());
}

TEST(InputModel, SimulationIsSeededAndMakesEachKindOfError)
{
	SectorGestureParams sp;
	sp.p_omit = 0.1;
	sp.p_insert = 0.1;
	const SectorGestureInput in(sp);
	std::vector<int> x(2000, 14); // "6", again and again
	std::mt19937_64 a(4), b(4);
	const std::vector<int> y = in.simulate(x, a, true);
	EXPECT_EQ(y, in.simulate(x, b, true));
	const double n = double(y.size());
	EXPECT_NEAR(2000 * (0.9 + 0.1), n, 120); // omitted 10%, inserted 10% (of the rest)
	const double nines = double(std::count(y.begin(), y.end(), 15));
	EXPECT_NEAR(in.confusion()[14][15], nines / n, 0.02);
	std::mt19937_64 c(4);
	EXPECT_EQ(x.size(), in.simulate(x, c, false).size());
}

// ---- the corpus ----

TEST(RoboChatCorpus, StartsWithTheThesisTablesAndEveryLineCompiles)
{
	std::vector<std::vector<std::string>> progs;
	std::string err;
	ASSERT_EQ(0, robochat_corpus_load(root_file("config/robochat-corpus.txt"), progs, err)) << err;
	ASSERT_GE(progs.size(), 300u);
	// Table 8.1 (11), 8.2 (1), 8.3 (3), 8.4 (5), 8.5 (5): the first 25 lines, in order.
	EXPECT_EQ(canon(words("TURN RIGHT, REVERSE, EXECUTE")), progs[0]);
	EXPECT_EQ(canon(words("FORWARD, REVERSE, TURN_RIGHT, EXECUTE")), progs[10]);
	EXPECT_EQ(canon(words(kTable82)), progs[11]);
	EXPECT_EQ(35u, progs[11].size());
	for (int i = 0; i < 3; i++)
		EXPECT_EQ(canon(words(kTable83[i])), progs[12 + (size_t)i]) << i;
	EXPECT_EQ(canon(words("TUNETRACKER FOLLOW 9 SURFACE STOP EXECUTE")), progs[19]);
	EXPECT_EQ(canon(words("FORWARD 5 LEFT 5 FORWARD 5 RIGHT 5 FORWARD 5 LEFT 5 FORWARD 5 RIGHT 5 FORWARD 5 "
			      "STOP EXECUTE")),
		  progs[24]);
	std::set<std::vector<std::string>> unique;
	for (size_t i = 0; i < progs.size(); i++) {
		Program prog;
		RoboChatError e;
		EXPECT_TRUE(robochat_compile(progs[i], prog, e))
			<< "program " << i << " " << join(progs[i]) << ": " << e.message << " at " << e.position;
		EXPECT_TRUE(grammar(progs[i])) << i;
		unique.insert(progs[i]);
	}
	EXPECT_EQ(progs.size(), unique.size()); // the expansion keeps no line twice

	EXPECT_EQ(-EINVAL, robochat_corpus_parse("FORWARD 3\n", "c.txt", progs, err));
	EXPECT_NE(std::string::npos, err.find("c.txt:1: a program must end with EXECUTE")) << err;
	EXPECT_EQ(-EINVAL, robochat_corpus_parse("# ok\nFORWARD EXECUTE STOP EXECUTE\n", "c.txt", progs, err));
	EXPECT_NE(std::string::npos, err.find("c.txt:2:")) << err;
	EXPECT_EQ(-EINVAL, robochat_corpus_parse("FORWARD, WIBBLE, EXECUTE", "c.txt", progs, err));
	EXPECT_NE(std::string::npos, err.find("unknown token \"WIBBLE\"")) << err;
	ASSERT_EQ(0, robochat_corpus_parse("left, 6 ,EXECUTE # comment\n\n", "c.txt", progs, err)) << err;
	ASSERT_EQ(1u, progs.size());
	EXPECT_EQ(canon(words("TURN_LEFT 6 EXECUTE")), progs[0]);
	EXPECT_EQ(-EIO, robochat_corpus_load("/nonexistent/corpus.txt", progs, err));
}

TEST(RoboChatCorpus, TrainingIsDeterministicAndLearnsTheLanguage)
{
	const SectorGestureInput in;
	Hmm a, b;
	TrainReport ra, rb;
	std::string err;
	CorpusTrainParams cp;
	cp.baum_welch.max_iterations = 5;
	ASSERT_TRUE(hmm_train_from_corpus(root_file("config/robochat-corpus.txt"), in, cp, a, ra, err)) << err;
	ASSERT_TRUE(hmm_train_from_corpus(root_file("config/robochat-corpus.txt"), in, cp, b, rb, err)) << err;
	EXPECT_EQ(a.to_text(), b.to_text());
	EXPECT_GT(ra.programs_used, 100);
	EXPECT_GT(ra.programs_skipped, 0); // REVERSE, SWIMCIRCLE ...: not among the 18
	EXPECT_EQ(ra.programs_used * cp.simulations_per_program, ra.simulated_sequences);
	EXPECT_GE(ra.final_log_likelihood, ra.initial_log_likelihood);
	for (size_t i = 1; i < ra.log_objective.size(); i++)
		EXPECT_GE(ra.log_objective[i], ra.log_objective[i - 1] - 1e-9 * std::fabs(ra.log_objective[i]));
	for (size_t t = 0; t < 18; t++) // B is the input's, not re-estimated
		for (size_t k = 0; k < 18; k++)
			EXPECT_NEAR(in.confusion()[t][k], a.b()[t][k], 1e-12) << t << " " << k;
	EXPECT_EQ(in.edits().p_omit, a.edits().p_omit);
	// What the language says: TUNETRACKER comes before FOLLOW_DIVER, not FOLLOW_DIVER twice.
	const Vocabulary &v = a.vocabulary();
	const size_t tt = (size_t)v.index("TUNETRACKER"), fol = (size_t)v.index("FOLLOW"), ex = (size_t)v.index("EXECUTE");
	EXPECT_GT(a.a()[tt][fol], 0.9);
	EXPECT_LT(a.a()[fol][fol], 0.01);
	EXPECT_LT(a.pi()[ex], 0.01);
	for (const auto &row : a.a())
		for (double x : row)
			EXPECT_GT(x, 0);
	// An input that can express none of it.
	MarkerInputParams mp;
	mp.card_order = {"YES", "NO"};
	EXPECT_FALSE(hmm_train_from_corpus(root_file("config/robochat-corpus.txt"), MarkerInput(mp), a, ra, err));
	EXPECT_NE(std::string::npos, err.find("no corpus program")) << err;
	EXPECT_FALSE(hmm_train_from_corpus("/nonexistent/corpus.txt", in, a, ra, err));
}

// ---- the thesis's programs through the decoder ----

TEST(HmmDialog, TheThesisWorkedErrorFindsTheIntendedProgram)
{
	const Hmm &h = sector_hmm();
	const std::vector<std::string> intended = canon(words(kTable83[2]));
	NBestParams p;
	p.n = 20;
	p.accept = grammar;
	NBestResult r;
	std::string err;
	ASSERT_EQ(0, hmm_nbest(h, hard_observations(words(kWorkedError)), p, r, err)) << err;
	ASSERT_EQ(20u, r.hypotheses.size());
	expect_sorted_unique(r);
	const int rank = rank_of(r, intended);
	std::printf("[ worked error ] intended program at rank %d of %zu (posterior %.3g among them); best: %s\n",
		    rank, r.hypotheses.size(), rank >= 0 ? r.hypotheses[(size_t)rank].posterior : 0.0,
		    join(r.hypotheses[0].tokens).c_str());
	ASSERT_GE(rank, 0) << "the intended program is not in the 20 best";
	EXPECT_LE(rank, 5);
	// The top reading repairs FOLLOW FOLLOW: a FOLLOW_DIVER without TUNETRACKER is what the
	// language never says.
	const auto &best = r.hypotheses[0].tokens;
	EXPECT_NE(best.end(), std::find(best.begin(), best.end(), std::string("TUNETRACKER")));
	// The observed sequence itself compiles, but is far less likely than the repaired ones.
	const int as_read = rank_of(r, canon(words(kWorkedError)));
	EXPECT_TRUE(as_read < 0 || as_read > rank) << as_read;
}

TEST(HmmDialog, CorrectlyEnteredTable83ProgramsRankFirst)
{
	const Hmm &h = sector_hmm();
	NBestParams p;
	p.accept = grammar;
	for (const char *prog : kTable83) {
		NBestResult r;
		std::string err;
		ASSERT_EQ(0, hmm_nbest(h, hard_observations(words(prog)), p, r, err)) << err;
		ASSERT_FALSE(r.hypotheses.empty());
		EXPECT_EQ(canon(words(prog)), r.hypotheses[0].tokens) << prog;
		EXPECT_GT(r.hypotheses[0].posterior, 0.2) << prog;
	}
	// From strokes: each drawn 4° off its arc's centre, soft-read.
	const SectorGestureInput in;
	const auto &sec = SectorGestureInput::sector_tokens();
	std::vector<SoftObservation> obs;
	for (const std::string &t : canon(words(kTable83[1]))) {
		const int k = (int)(std::find(sec.begin(), sec.end(), t) - sec.begin());
		obs.push_back(in.observe(SectorGestureInput::sector_centre_deg(k) + 4));
	}
	NBestResult r;
	std::string err;
	ASSERT_EQ(0, hmm_nbest(h, obs, p, r, err)) << err;
	ASSERT_FALSE(r.hypotheses.empty());
	EXPECT_EQ(canon(words(kTable83[1])), r.hypotheses[0].tokens);
}

TEST(HmmDialog, Table82DecodesTwentyBestInUnderFiveMilliseconds)
{
	const Hmm &h = marker_hmm();
	const MarkerInput &in = marker_input();
	std::vector<SoftObservation> obs;
	for (const std::string &t : words(kTable82))
		obs.push_back(in.observe(t, 0.95)); // a good read, still soft
	ASSERT_EQ(35u, obs.size());
	NBestParams p;
	p.n = 20;
	p.accept = grammar;
	NBestResult r;
	std::string err;
	double best_ms = 1e9;
	for (int rep = 0; rep < 10; rep++) {
		const auto t0 = std::chrono::steady_clock::now();
		ASSERT_EQ(0, hmm_nbest(h, obs, p, r, err)) << err;
		const auto t1 = std::chrono::steady_clock::now();
		best_ms = std::min(best_ms, std::chrono::duration<double, std::milli>(t1 - t0).count());
	}
	std::printf("[ timing ] Table 8.2 (35 soft observations, %d tokens), N = 20 with the grammar: %.3f ms "
		    "(best of 10; %d alignments examined, %d rejected, %d duplicates)\n",
		    h.states(), best_ms, r.paths, r.rejected, r.duplicates);
	ASSERT_EQ(20u, r.hypotheses.size());
	EXPECT_EQ(canon(words(kTable82)), r.hypotheses[0].tokens);
	expect_sorted_unique(r);
#if defined(__SANITIZE_ADDRESS__)
	EXPECT_LT(best_ms, 100.0);
#else
	EXPECT_LT(best_ms, 5.0);
#endif
}

// ---- garbage ----

TEST(HmmDialog, GarbageGivesClearErrorsOrBoundedResults)
{
	const Hmm &h = sector_hmm();
	NBestParams p;
	p.accept = grammar;
	NBestResult r;
	std::string err;
	EXPECT_EQ(-EINVAL, hmm_nbest(h, {}, p, r, err));
	EXPECT_EQ("no observations", err);
	EXPECT_EQ(-ENOENT, hmm_nbest(h, hard_observations({"FORWARD", "WIBBLE", "EXECUTE"}), p, r, err));
	EXPECT_NE(std::string::npos, err.find("observation 1 \"WIBBLE\": unknown token")) << err;
	EXPECT_EQ(-ENOENT, hmm_nbest(h, hard_observations({"FORWARD", "REVERSE", "EXECUTE"}), p, r, err));
	EXPECT_NE(std::string::npos, err.find("not in the model's vocabulary")) << err;
	EXPECT_TRUE(r.hypotheses.empty());
	// Unknown tokens as no evidence: still a bounded, sorted answer.
	p.unknown_uninformative = true;
	ASSERT_EQ(0, hmm_nbest(h, hard_observations({"FORWARD", "WIBBLE", "EXECUTE"}), p, r, err)) << err;
	EXPECT_FALSE(r.hypotheses.empty());
	expect_sorted_unique(r);
	p.unknown_uninformative = false;
	EXPECT_EQ(-EINVAL, hmm_nbest(h, {SoftObservation{}}, p, r, err));
	EXPECT_EQ(-EINVAL, hmm_nbest(h, {SoftObservation{{"FORWARD", -1}}}, p, r, err));
	EXPECT_EQ(-EINVAL, hmm_nbest(h, {SoftObservation{{"FORWARD", NAN}}}, p, r, err));
	EXPECT_EQ(-EINVAL, hmm_nbest(h, {SoftObservation{{"FORWARD", 0}}}, p, r, err));
	EXPECT_EQ(-EINVAL, hmm_nbest(Hmm(), hard_observations({"FORWARD"}), p, r, err));
	NBestParams q = p;
	q.n = 0;
	EXPECT_EQ(-EINVAL, hmm_nbest(h, hard_observations({"FORWARD"}), q, r, err));
	// 10k tokens: too long for the decoder (an error), fine for the forward pass.
	std::mt19937_64 rng(8);
	std::vector<std::string> big;
	const auto &sec = SectorGestureInput::sector_tokens();
	for (int i = 0; i < 10000; i++)
		big.push_back(sec[rng() % sec.size()]);
	EXPECT_EQ(-E2BIG, hmm_nbest(h, hard_observations(big), p, r, err));
	EXPECT_NE(std::string::npos, err.find("10000 observations")) << err;
	std::vector<int> sym;
	ASSERT_EQ(0, h.encode(big, sym, err)) << err;
	double ll = 0;
	ASSERT_EQ(0, h.log_likelihood(sym, ll));
	EXPECT_TRUE(std::isfinite(ll));
	// 1000 random tokens, the most allowed: bounded by max_paths, no crash.
	big.resize(1000);
	big.back() = "EXECUTE";
	p.max_paths = 2000;
	ASSERT_EQ(0, hmm_nbest(h, hard_observations(big), p, r, err)) << err;
	EXPECT_LE(r.paths, 2000);
	expect_sorted_unique(r);
}
