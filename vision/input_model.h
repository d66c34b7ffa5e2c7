// SPDX-License-Identifier: Apache-2.0
//
// How a diver's intended tokens become what the reader reads (docs/dialog-uncertainty.md "Input
// models"): the confusion matrix B of the HMM (vision/hmm.h), the omission and insertion
// probabilities, soft observations from a reading, and a simulator of a user, for two inputs:
//
//   SectorGestureInput  the thesis's user study (§8.2.2-8.2.3): 18 tokens, each a 20° arc of
//                       stroke orientation; a user draws the arc's centre plus Gaussian noise.
//   MarkerInput         the fiducial cards in their flipbook (§8.1.1.2): the diver may pick a
//                       neighbouring card, the reader reports a quality.
//
// And the corpus of programs (config/robochat-corpus.txt) the language model is trained on, with
// hmm_train_from_corpus, which builds the whole HMM: Π and A counted from the programs, B from the
// input model, then Baum-Welch on observations simulated from the programs through the input.
//
// Pure and deterministic like hmm.h: randomness only from a generator the caller seeds, I/O only in
// robochat_corpus_load and hmm_train_from_corpus (which read the corpus file).  Angles are degrees,
// counter-clockwise from a stroke drawn to the right (+x), any value (wrapped to [0, 360)).
#ifndef DB_VISION_INPUT_MODEL_H
#define DB_VISION_INPUT_MODEL_H

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "hmm.h"
#include "tokens.h"

namespace db::vision {

// An input: what the HMM needs from it.  The vocabulary, B and the edit model are fixed at
// construction.
class InputModel {
public:
	virtual ~InputModel() = default;
	const Vocabulary &vocabulary() const { return vocab_; }
	// B[t][k] = P(read k | meant t); rows sum to 1, no entry below the model's floor.
	const Matrix &confusion() const { return b_; }
	const EditModel &edits() const { return edits_; }
	// What the reader reports when the user means `intended` (vocabulary indices): each token read
	// through B; with_edits, also omitted with p_omit and followed by insertions with p_insert (a
	// share dup_fraction through B of the same token, the rest uniform).
	std::vector<int> simulate(const std::vector<int> &intended, std::mt19937_64 &rng, bool with_edits) const;

protected:
	Vocabulary vocab_;
	Matrix b_;
	EditModel edits_;
};

// ---- the thesis's mouse-gesture input ----

struct SectorGestureParams {
	double sigma_deg = 6;      // tunable: the user's angular noise, 1 s.d.; 6° reads ~10% of
				   // strokes in a neighbouring arc (the study was built to induce errors)
	double read_sigma_deg = 1; // tunable: the reader's own uncertainty in a stroke's angle (a
				   // short mouse stroke's end points are pixels); 0: observe() is hard
	double p_omit = 0.01;      // tunable: a stroke not drawn
	double p_insert = 0.01;    // tunable: an extra stroke after one ...
	double dup_fraction = 0.5; // tunable: ... half of them the same token again
	double min_prob = 1e-9;    // tunable: floor of B (an arc far from the one meant)
};

class SectorGestureInput : public InputModel {
public:
	static constexpr int kSectors = 18;
	static constexpr double kSectorWidthDeg = 20;
	// The 18 tokens (canonical names) in sector order: sector k is centred at 20k° and spans
	// [20k - 10°, 20k + 10°).  The order is our choice (the thesis's Fig. 8.8 is not in our copy)
	// but for TURN_RIGHT at 10°-30°, which the text gives (§8.2.3); docs/dialog-uncertainty.md
	// says why the rest are where they are.
	static const std::vector<std::string> &sector_tokens();
	static double sector_centre_deg(int sector);
	// The sector an angle falls in; -1 for an angle that is not finite.
	static int sector_of(double angle_deg);

	explicit SectorGestureInput(const SectorGestureParams &p = {});
	const SectorGestureParams &params() const { return p_; }

	// A drawn stroke's soft observation: the mass of each arc under a Gaussian of read_sigma_deg
	// centred at the angle (arcs with less than 1e-9 left out); one sector when read_sigma_deg is
	// 0.  An angle that is not finite gives an empty observation (hmm_nbest rejects it).
	SoftObservation observe(double angle_deg) const;
	// A user drawing `sector`: its centre plus Gaussian noise of sigma_deg, in [0, 360).
	double draw_angle_deg(int sector, std::mt19937_64 &rng) const;
	// The mass of the arc [lo, hi) under a wrapped Gaussian (mean, sigma > 0), all in degrees.
	static double arc_mass(double lo_deg, double hi_deg, double mean_deg, double sigma_deg);

private:
	SectorGestureParams p_;
};

// ---- fiducial cards ----

struct MarkerInputParams {
	// The cards in flipbook order (marker_flipbook_order): neighbours in it, within one group
	// (vision/cards.h's card_group_of), are the cards a diver picks by mistake.  Names
	// robochat_lex does not know are skipped (skipped()).
	std::vector<std::string> card_order;
	int neighbour_radius = 2;  // tunable: cards this many places apart or fewer are neighbours
	// tunable: the thesis saw about 5% of commands in error with cards (§8.1.3), at 4-5 tokens a
	// command about 1% a token, shared out as follows.
	double p_neighbour = 0.005; // a neighbouring card picked (spread as 1/distance)
	double p_other = 0.001;     // any other card (uniform): a card from the wrong tab
	double p_omit = 0.002;      // a card not seen (the debouncer never settled on it)
	double p_insert = 0.002;    // a card read again or a stray card in view ...
	double dup_fraction = 0.9;  // ... mostly the same card twice ("FOLLOW FOLLOW")
	double min_read_weight = 0.1; // tunable: observe()'s weight for the card read at quality 0
	double min_prob = 1e-9;     // tunable: floor of B
};

class MarkerInput : public InputModel {
public:
	explicit MarkerInput(const MarkerInputParams &p);
	const MarkerInputParams &params() const { return p_; }
	const std::vector<std::string> &skipped() const { return skipped_; }
	// Cards that are neighbours of card t (vocabulary index) with their weights (1/distance).
	const std::vector<std::pair<int, double>> &neighbours(int t) const { return nb_[(size_t)t]; }
	// A card read with quality q in [0, 1] (vision/marker_quality.h): weight max(q,
	// min_read_weight) on it, the rest on its neighbours as 1/distance (uniform over every other
	// card when it has none).  A token not in the vocabulary gives a hard observation of it
	// (hmm_nbest then reports it).
	SoftObservation observe(const std::string &token, double quality) const;

private:
	MarkerInputParams p_;
	std::vector<std::string> skipped_;
	std::vector<std::vector<std::pair<int, double>>> nb_;
};

// The tokens of family's flipbook in page order, as the card generator lays it out
// (cards_layout); -EINVAL with err when there is no flipbook for the family.
int marker_flipbook_order(const TokenMap &tokens, MarkerFamily family, std::vector<std::string> &order,
			  std::string &err);

// ---- the corpus and training ----

// Programs, one a line (config/robochat-corpus.txt's header): tokens separated by spaces or
// commas, '#' comments, each line ending with EXECUTE and holding no other.  Names are returned
// canonical.  -EINVAL with err = "NAME:LINE: ..." for an unknown token or a line not ending with
// (or holding two) EXECUTE; -EIO for a file that cannot be read.
int robochat_corpus_parse(const std::string &text, const std::string &name,
			  std::vector<std::vector<std::string>> &programs, std::string &err);
int robochat_corpus_load(const std::string &path, std::vector<std::vector<std::string>> &programs,
			 std::string &err);

struct CorpusTrainParams {
	uint64_t seed = 1;                 // the simulation's generator
	int simulations_per_program = 4;   // tunable: observation sequences per program for Baum-Welch
	double language_pseudo_count = 0.05; // tunable: Π's and A's pseudo-count when counting
	// Programs that differ only in their digits share one program's weight (each of n such
	// programs weighs 1/n), so the corpus's digit variants (rule R1) smooth the numbers a diver
	// writes without making numbered programs outweigh the others 8 to 1.  false: 1 each.
	bool weight_by_skeleton = true;
	TrainParams baum_welch;            // defaults below: B kept (it is the input model's)
	CorpusTrainParams()
	{
		baum_welch.update_b = false;
		baum_welch.max_iterations = 30; // tunable
	}
};

// The HMM for an input from corpus programs:
//   vocabulary  the input model's; a program using a token it cannot express is skipped;
//   Π, A        counted from the programs (intended token sequences), with language_pseudo_count,
//               weighted as weight_by_skeleton says;
//   B, edits    the input model's;
//   then        Baum-Welch (params.baum_welch) on simulations_per_program observation sequences a
//               program, simulated through the input (substitutions only: the HMM has no
//               omissions or insertions; hmm_nbest adds them from the edit model), each with its
//               program's weight.
// report: Baum-Welch's, plus programs used and skipped.  false with err when the corpus cannot be
// read or parsed, or no program can be entered with this input.
bool hmm_train_from_programs(const std::vector<std::vector<std::string>> &programs, const InputModel &input,
			     const CorpusTrainParams &params, Hmm &out, TrainReport &report, std::string &err);
bool hmm_train_from_corpus(const std::string &path, const InputModel &input, const CorpusTrainParams &params,
			   Hmm &out, TrainReport &report, std::string &err);
bool hmm_train_from_corpus(const std::string &path, const InputModel &input, Hmm &out, TrainReport &report,
			   std::string &err);

} // namespace db::vision

#endif
