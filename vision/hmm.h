// SPDX-License-Identifier: Apache-2.0
//
// The dialog engine's uncertainty model (thesis §6.2.1, docs/dialog-uncertainty.md): a discrete
// hidden Markov model whose hidden states are the tokens the diver *meant* and whose observations
// are the tokens the reader *read*.  Π (first token), A (next token given this one) and B (P(read k
// | meant t), the confusion matrix) are estimated by counting and refined by Baum-Welch; Viterbi and
// an N-best decoder turn what was read into the programs that were most probably meant.
//
// The N-best decoder (hmm_nbest) goes beyond a plain HMM: besides a substitution (through B), a
// diver may omit a token (no observation) or insert one (an extra observation, often the same card
// read twice); EditModel holds the probabilities of both, and each position may carry a soft
// observation (several read tokens with weights) instead of one token.
//
// Everything here is pure and deterministic: no clock, no I/O except Hmm::load / Hmm::save, and
// every random draw comes from a generator the caller seeds.  Errors are 0 or a negative errno:
//   -EINVAL  bad argument (empty sequence, a symbol out of range, a weight that is negative or not
//            finite, sizes that do not match, a matrix row that sums to zero)
//   -ENOENT  a token name robochat_lex does not know, or one the vocabulary does not hold
//   -E2BIG   more observations than NBestParams::max_observations
//   -EIO     a file cannot be read or written (Hmm::load / Hmm::save)
// and, where a function takes `std::string &err`, err says what and where.
#ifndef DB_VISION_HMM_H
#define DB_VISION_HMM_H

#include <cstdint>
#include <functional>
#include <random>
#include <string>
#include <unordered_map>
#include <vector>

namespace db::vision {

// ---- vocabulary ----

// Token names <-> indices 0..size()-1.  Names are stored canonical (robochat_lex's: upper case,
// spaces as underscores, the thesis's aliases mapped), so "LEFT", "left" and "TURN LEFT" are all
// the one symbol TURN_LEFT.  There is no <UNK> symbol: a name robochat_lex does not know is
// rejected, and a lookup of a name not in the vocabulary answers -1.
class Vocabulary {
public:
	Vocabulary() = default;
	// The canonical name of a token; false (out unchanged) for a name robochat_lex does not know.
	static bool canonical(const std::string &name, std::string &out);
	// Add a token: its index (the existing one when it is already there), or -ENOENT for a name
	// robochat_lex does not know (nothing is added).
	int add(const std::string &name);
	// The index of a name (any spelling robochat_lex accepts), -1 when not in the vocabulary.
	int index(const std::string &name) const;
	// The canonical name of index i; i must be in 0..size()-1.
	const std::string &name(int i) const;
	int size() const { return (int)names_.size(); }
	const std::vector<std::string> &names() const { return names_; }
	bool operator==(const Vocabulary &o) const { return names_ == o.names_; }

private:
	std::vector<std::string> names_;
	std::unordered_map<std::string, int> index_;
};

// Row-major, rows indexed by the state.
using Matrix = std::vector<std::vector<double>>;

// tunable: no probability of a model is below this after any estimate (rows then renormalised),
// so log-probabilities stay finite and a token never seen in training is improbable, not
// impossible.
constexpr double kHmmMinProb = 1e-12;

// ---- the user's two other kinds of error (hmm_nbest) ----

// Per intended token: with p_omit it leaves no observation (a card not seen, a stroke not drawn);
// otherwise it is read once through B.  After each intended token, extra observations follow with
// probability p_insert each (a geometric number; one is the usual case): a share dup_fraction of
// them is the same token read again through B (the card held up twice, "FOLLOW FOLLOW"), the rest
// any token, uniformly.  All three are in [0, 1); p_omit = p_insert = 0 is the plain HMM.
struct EditModel {
	double p_omit = 0;
	double p_insert = 0;
	double dup_fraction = 0.5;
};

// ---- training ----

struct TrainParams {
	int max_iterations = 100;           // tunable: Baum-Welch stops after this many M steps
	double tolerance_per_symbol = 1e-6; // tunable: ... or when log-likelihood grows by less than
					    // this per observed symbol in one iteration
	// tunable: added to every expected count in the M step (a Dirichlet prior with weights
	// pseudo_count + 1), so with pseudo_count > 0 no probability becomes exactly 0 and EM's
	// objective is log-likelihood + log prior (TrainReport::log_objective), which never decreases.
	double pseudo_count = 1e-3;
	// tunable: floor applied after each M step (then rows renormalised); 0: none.  A floor that
	// acts can make the objective dip slightly: keep pseudo_count > 0 and the floor tiny.
	double min_prob = kHmmMinProb;
	bool update_pi = true, update_a = true, update_b = true;
	// Per-sequence weights (empty: 1 each): a sequence of weight w counts as w copies of it, in
	// the expected counts and in the log-likelihood.
	std::vector<double> weights;
};

struct TrainReport {
	int iterations = 0;  // M steps done
	bool converged = false; // the tolerance was met before max_iterations
	int sequences = 0;   // sequences used
	double symbols = 0;  // observations in them (weighted)
	double initial_log_likelihood = 0, final_log_likelihood = 0; // natural log, all sequences
	// log P(all sequences | model) before each M step and after the last (iterations + 1 values),
	// and the same plus the log prior of the pseudo-counts: EM never decreases log_objective.
	std::vector<double> log_likelihood, log_objective;
	// hmm_train_from_corpus (vision/input_model.h) only: corpus programs used and skipped (a token
	// the input model cannot express), observation sequences simulated.
	int programs_used = 0, programs_skipped = 0, simulated_sequences = 0;
};

// Count-based estimation (Hmm::estimate_supervised).
struct SupervisedParams {
	double pseudo_count = 0.05; // tunable: added to every count of Π, A and B
	bool estimate_pi = true, estimate_a = true, estimate_b = true;
	// B's counts start from prior_weight x prior rows (the input model's confusion matrix, say),
	// then the aligned pairs are counted on top.  Empty prior: counts only.
	Matrix b_prior;
	double b_prior_weight = 0;
	// Per-sequence weights (empty: 1 each), as TrainParams::weights.
	std::vector<double> weights;
};

// ---- the model ----

class Hmm {
public:
	Hmm() = default;
	// A model over v with uniform Π, A and B.
	explicit Hmm(const Vocabulary &v);

	// Set the whole model.  Rows are renormalised to sum 1 and floored at min_prob.  -EINVAL with
	// err when a size does not match v, an entry is negative or not finite, or a row sums to 0.
	int set(const Vocabulary &v, const std::vector<double> &pi, const Matrix &a, const Matrix &b,
		std::string &err, double min_prob = kHmmMinProb);
	// -EINVAL with err for a probability outside [0, 1) or a dup_fraction outside [0, 1].
	int set_edits(const EditModel &e, std::string &err);

	const Vocabulary &vocabulary() const { return vocab_; }
	int states() const { return vocab_.size(); }
	const std::vector<double> &pi() const { return pi_; }
	const Matrix &a() const { return a_; }
	const Matrix &b() const { return b_; }
	const EditModel &edits() const { return edits_; }

	// Token names to symbol indices; -ENOENT with err naming the first unknown token and its
	// position.
	int encode(const std::vector<std::string> &tokens, std::vector<int> &symbols, std::string &err) const;

	// Scaled forward pass: alpha[t] sums to 1, scale[t] = P(o_t | o_0..t-1), so log P(obs) =
	// sum log scale[t] with no underflow at any length.  -EINVAL for an empty sequence or a
	// symbol out of range.
	int forward(const std::vector<int> &obs, Matrix &alpha, std::vector<double> &scale,
		    double &log_likelihood) const;
	// Scaled backward pass with forward's scale: alpha[t][i] * beta[t][i] = P(state i at t | obs).
	int backward(const std::vector<int> &obs, const std::vector<double> &scale, Matrix &beta) const;
	int log_likelihood(const std::vector<int> &obs, double &log_likelihood) const;
	// The most probable state sequence and its log P(states, obs).
	int viterbi(const std::vector<int> &obs, std::vector<int> &states, double &log_prob) const;
	// log P(states, obs) of a given state sequence (same length as obs).
	int log_joint(const std::vector<int> &states, const std::vector<int> &obs, double &log_prob) const;

	// Baum-Welch over many sequences (empty ones are skipped), from the current model; report
	// filled even on failure.  -EINVAL when no sequence is usable or a symbol is out of range.
	int baum_welch(const std::vector<std::vector<int>> &sequences, const TrainParams &p, TrainReport &report);
	// Count-based estimate: Π and A from the intended sequences, B from (intended[s][t],
	// observed[s][t]) pairs (observed empty: B from the prior alone, or left as it is when there is
	// no prior either).  -EINVAL with err when sizes do not match or a symbol is out of range.
	int estimate_supervised(const std::vector<std::vector<int>> &intended,
				const std::vector<std::vector<int>> &observed, const SupervisedParams &p,
				std::string &err);

	// Draw `length` steps from the model.
	void sample(int length, std::mt19937_64 &rng, std::vector<int> &states, std::vector<int> &obs) const;

	// The text format (docs/dialog-uncertainty.md "File format"): exact to the last bit (%.17g).
	std::string to_text() const;
	// Parse text as the file `name` would be; -EINVAL with err = "NAME:LINE: ..." (the model is
	// unchanged on error).
	int from_text(const std::string &text, const std::string &name, std::string &err);
	int save(const std::string &path, std::string &err) const;
	int load(const std::string &path, std::string &err);

private:
	Vocabulary vocab_;
	std::vector<double> pi_;
	Matrix a_, b_;
	EditModel edits_;
};

// A draw from a discrete distribution p (non-negative, any positive sum) with rng: the same seed
// gives the same draws with every standard library (no std::*_distribution).
int hmm_draw(const std::vector<double> &p, std::mt19937_64 &rng);
double hmm_uniform01(std::mt19937_64 &rng); // in [0, 1), 53 random bits

// ---- decoding: N best ----

// One observed position: what the reader may have read, each with a weight, the likelihood of
// that reading (virtual evidence: only ratios matter, so any positive scale; a recogniser's
// posterior over symbols works when its prior is flat).  The evidence for an intended token t is
// sum_k weight_k B[t][k].  A hard token is one entry of weight 1.
struct TokenWeight {
	std::string token;
	double weight = 1;
};
using SoftObservation = std::vector<TokenWeight>;
SoftObservation hard_observation(const std::string &token);
std::vector<SoftObservation> hard_observations(const std::vector<std::string> &tokens);

struct NBestParams {
	int n = 20; // tunable: hypotheses wanted
	// Omissions and insertions as the model's EditModel says; false: substitutions only (the plain
	// HMM, whose best hypothesis is Hmm::viterbi's).
	bool use_edits = true;
	// An omitted token after the last observation.  Off: the decoder is run when EXECUTE has been
	// read, and tokens meant after it are not part of the program.
	bool allow_trailing_omission = false;
	// A read token the vocabulary does not hold: false, -ENOENT; true, dropped from its position
	// (a position left with nothing is uninformative: the same evidence for every token).
	bool unknown_uninformative = false;
	// tunable: complete alignments examined at most (each is one pop of the search); bounds the
	// time when `accept` rejects most of them (each costs O(observations x log queue)).
	int max_paths = 20000;
	int max_observations = 1000; // tunable: longer input is -E2BIG (the search is O(length))
	// Keep only the sequences this accepts (the RoboChat grammar: robochat_compile); empty: all.
	std::function<bool(const std::vector<std::string> &)> accept;
};

struct Hypothesis {
	std::vector<std::string> tokens; // canonical names, what was meant
	// log P(tokens, observations) along the best alignment (natural log): the sort key.
	double log_prob = 0;
	// log P(tokens, observations) summed over every alignment (>= log_prob).
	double log_prob_all = 0;
	// exp(log_prob_all), normalised over the hypotheses returned.
	double posterior = 0;
	// The best alignment: per token, the observation it was read as (-1: omitted), and the
	// observations read as insertions.
	std::vector<int> source;
	std::vector<int> inserted;
};

struct NBestResult {
	std::vector<Hypothesis> hypotheses; // best first (log_prob descending), no two alike
	// log P(observations) over every token sequence, grammar or not: exp(log_prob_all -
	// log_evidence) is a hypothesis's posterior among everything the model allows.
	double log_evidence = 0;
	int paths = 0;      // alignments examined
	int duplicates = 0; // of them, a sequence already seen with a better alignment
	int rejected = 0;   // sequences `accept` refused
	bool exhausted = false; // every alignment was examined: the list is complete
	bool truncated = false; // max_paths was reached before n hypotheses were accepted
};

// The n most probable intended token sequences given the observations, exactly in order of their
// best alignment (docs/dialog-uncertainty.md "N best": A* with the exact backward Viterbi scores as
// heuristic, siblings expanded lazily).  On error the result is empty.
int hmm_nbest(const Hmm &hmm, const std::vector<SoftObservation> &obs, const NBestParams &p, NBestResult &out,
	      std::string &err);

} // namespace db::vision

#endif
