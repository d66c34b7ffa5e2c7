// SPDX-License-Identifier: Apache-2.0
// Input models, the corpus and the corpus-trained HMM (vision/input_model.h,
// docs/dialog-uncertainty.md).
#include "input_model.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "cards.h"

namespace db::vision {

namespace {

double wrap_deg(double a)
{
	a = std::fmod(a, 360.0);
	return a < 0 ? a + 360.0 : a;
}

// A standard normal draw (Box-Muller on hmm_uniform01: the same with every standard library).
double normal01(std::mt19937_64 &rng)
{
	const double u1 = 1.0 - hmm_uniform01(rng); // (0, 1]
	const double u2 = hmm_uniform01(rng);
	return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

void floor_rows(Matrix &b, double floor)
{
	for (auto &r : b) {
		for (double &v : r)
			v = std::max(v, floor);
		double s = 0;
		for (double v : r)
			s += v;
		for (double &v : r)
			v /= s;
	}
}

} // namespace

std::vector<int> InputModel::simulate(const std::vector<int> &x, std::mt19937_64 &rng, bool with_edits) const
{
	std::vector<int> y;
	const int n = vocab_.size();
	const std::vector<double> uniform((size_t)n, 1.0);
	for (int t : x) {
		if (t < 0 || t >= n)
			continue;
		if (with_edits && hmm_uniform01(rng) < edits_.p_omit)
			continue;
		y.push_back(hmm_draw(b_[(size_t)t], rng));
		while (with_edits && hmm_uniform01(rng) < edits_.p_insert)
			y.push_back(hmm_uniform01(rng) < edits_.dup_fraction ? hmm_draw(b_[(size_t)t], rng)
									   : hmm_draw(uniform, rng));
	}
	return y;
}

// ---- sectors ----

const std::vector<std::string> &SectorGestureInput::sector_tokens()
{
	// Our choice, docs/dialog-uncertainty.md "The 18 sectors": TURN_RIGHT at 10°-30° is the
	// thesis's; 6 beside 9 and TUNETRACKER beside FOLLOW_DIVER because the thesis's one worked
	// error confuses exactly those pairs; the motion commands, the camera and GPS commands, the
	// digits in order, EXECUTE between the digits and TURN_LEFT (which mirrors TURN_RIGHT about
	// FORWARD).
	static const std::vector<std::string> t = {
		"FORWARD",	"TURN_RIGHT", "UP",	   "DOWN",	   "SURFACE", "STOP",
		"TAKE_PICTURE", "RECORD_VIDEO", "GPSFIX", "GPSBEARING", "TUNETRACKER", "FOLLOW_DIVER",
		"3",		"5",	      "6",	   "9",		   "EXECUTE", "TURN_LEFT",
	};
	return t;
}

double SectorGestureInput::sector_centre_deg(int k) { return kSectorWidthDeg * k; }

int SectorGestureInput::sector_of(double a)
{
	if (!std::isfinite(a))
		return -1;
	const int k = (int)std::floor(wrap_deg(a + kSectorWidthDeg / 2) / kSectorWidthDeg);
	return std::clamp(k, 0, kSectors - 1); // wrap_deg's 360 - epsilon rounding
}

double SectorGestureInput::arc_mass(double lo, double hi, double mean, double sigma)
{
	// Wrapped: every copy of the arc 360° apart within 8 s.d. of the mean.
	const int wraps = 1 + (int)std::ceil(8 * sigma / 360.0);
	auto cdf = [&](double x) { return 0.5 * std::erfc(-(x - mean) / (sigma * std::sqrt(2.0))); };
	double m = 0;
	for (int w = -wraps; w <= wraps; w++)
		m += cdf(hi + 360.0 * w) - cdf(lo + 360.0 * w);
	return std::clamp(m, 0.0, 1.0);
}

SectorGestureInput::SectorGestureInput(const SectorGestureParams &p) : p_(p)
{
	for (const std::string &t : sector_tokens())
		vocab_.add(t);
	const double sigma = std::max(p.sigma_deg, 1e-6);
	b_.assign(kSectors, std::vector<double>(kSectors));
	for (int t = 0; t < kSectors; t++)
		for (int k = 0; k < kSectors; k++) {
			const double c = sector_centre_deg(k);
			b_[(size_t)t][(size_t)k] =
				arc_mass(c - kSectorWidthDeg / 2, c + kSectorWidthDeg / 2, sector_centre_deg(t), sigma);
		}
	floor_rows(b_, p.min_prob);
	edits_ = EditModel{p.p_omit, p.p_insert, p.dup_fraction};
}

SoftObservation SectorGestureInput::observe(double angle) const
{
	SoftObservation o;
	if (!std::isfinite(angle))
		return o;
	if (!(p_.read_sigma_deg > 0))
		return hard_observation(sector_tokens()[(size_t)sector_of(angle)]);
	for (int k = 0; k < kSectors; k++) {
		const double c = sector_centre_deg(k);
		const double m = arc_mass(c - kSectorWidthDeg / 2, c + kSectorWidthDeg / 2, angle, p_.read_sigma_deg);
		if (m > 1e-9)
			o.push_back(TokenWeight{sector_tokens()[(size_t)k], m});
	}
	return o;
}

double SectorGestureInput::draw_angle_deg(int sector, std::mt19937_64 &rng) const
{
	return wrap_deg(sector_centre_deg(sector) + p_.sigma_deg * normal01(rng));
}

// ---- cards ----

MarkerInput::MarkerInput(const MarkerInputParams &p) : p_(p)
{
	for (const std::string &t : p.card_order) {
		const int before = vocab_.size();
		if (vocab_.add(t) < 0 || vocab_.size() == before)
			skipped_.push_back(t); // unknown, or a second card of one token
	}
	const int n = vocab_.size();
	std::vector<int> group((size_t)n);
	for (int i = 0; i < n; i++)
		group[(size_t)i] = card_group_of(vocab_.name(i));
	nb_.assign((size_t)n, {});
	for (int t = 0; t < n; t++)
		for (int u = 0; u < n; u++) {
			const int d = std::abs(u - t); // vocabulary order is flipbook order
			if (u != t && d <= p.neighbour_radius && group[(size_t)u] == group[(size_t)t])
				nb_[(size_t)t].emplace_back(u, 1.0 / d);
		}
	b_.assign((size_t)n, std::vector<double>((size_t)n, 0));
	for (int t = 0; t < n; t++) {
		auto &r = b_[(size_t)t];
		double wsum = 0;
		for (const auto &[u, w] : nb_[(size_t)t])
			wsum += w;
		const double p_nb = wsum > 0 ? p.p_neighbour : 0;
		const double p_any = n > 1 ? p.p_other : 0;
		r[(size_t)t] = 1 - p_nb - p_any;
		for (const auto &[u, w] : nb_[(size_t)t])
			r[(size_t)u] += p_nb * w / wsum;
		for (int u = 0; u < n; u++)
			if (u != t)
				r[(size_t)u] += p_any / (n - 1);
	}
	floor_rows(b_, p.min_prob);
	edits_ = EditModel{p.p_omit, p.p_insert, p.dup_fraction};
}

SoftObservation MarkerInput::observe(const std::string &token, double q) const
{
	const int t = vocab_.index(token);
	if (t < 0)
		return hard_observation(token);
	q = std::isfinite(q) ? std::clamp(q, 0.0, 1.0) : 0.0;
	const double w_read = std::max(q, p_.min_read_weight);
	SoftObservation o{TokenWeight{vocab_.name(t), w_read}};
	if (w_read >= 1)
		return o;
	const auto &nb = nb_[(size_t)t];
	double wsum = 0;
	for (const auto &[u, w] : nb)
		wsum += w;
	if (wsum > 0) {
		for (const auto &[u, w] : nb)
			o.push_back(TokenWeight{vocab_.name(u), (1 - w_read) * w / wsum});
	} else {
		for (int u = 0; u < vocab_.size(); u++)
			if (u != t)
				o.push_back(TokenWeight{vocab_.name(u), (1 - w_read) / (vocab_.size() - 1)});
	}
	return o;
}

int marker_flipbook_order(const TokenMap &tokens, MarkerFamily family, std::vector<std::string> &order,
			  std::string &err)
{
	CardDocument doc;
	if (!cards_layout(tokens, family, CardLayout::Flipbook, CardParams{}, doc, err))
		return -EINVAL;
	order.clear();
	for (const CardPlacement &c : doc.cards)
		order.push_back(c.token);
	return 0;
}

// ---- corpus ----

int robochat_corpus_parse(const std::string &text, const std::string &name,
			  std::vector<std::vector<std::string>> &programs, std::string &err)
{
	std::vector<std::vector<std::string>> out;
	std::istringstream in(text);
	std::string line;
	for (int ln = 1; std::getline(in, line); ln++) {
		const size_t h = line.find('#');
		if (h != std::string::npos)
			line.resize(h);
		std::replace(line.begin(), line.end(), ',', ' ');
		std::istringstream ls(line);
		std::vector<std::string> prog;
		std::string tok;
		while (ls >> tok) {
			std::string c;
			if (!Vocabulary::canonical(tok, c)) {
				err = name + ":" + std::to_string(ln) + ": unknown token \"" + tok + "\"";
				return -EINVAL;
			}
			prog.push_back(c);
		}
		if (prog.empty())
			continue;
		if (prog.back() != "EXECUTE" ||
		    std::count(prog.begin(), prog.end(), std::string("EXECUTE")) != 1) {
			err = name + ":" + std::to_string(ln) + ": a program must end with EXECUTE (and hold no other)";
			return -EINVAL;
		}
		out.push_back(std::move(prog));
	}
	programs = std::move(out);
	return 0;
}

int robochat_corpus_load(const std::string &path, std::vector<std::vector<std::string>> &programs,
			 std::string &err)
{
	std::ifstream f(path, std::ios::binary);
	if (!f) {
		err = path + ": cannot read";
		return -EIO;
	}
	std::ostringstream ss;
	ss << f.rdbuf();
	return robochat_corpus_parse(ss.str(), path, programs, err);
}

bool hmm_train_from_programs(const std::vector<std::vector<std::string>> &programs, const InputModel &input,
			     const CorpusTrainParams &params, Hmm &out, TrainReport &report, std::string &err)
{
	report = TrainReport{};
	const Vocabulary &v = input.vocabulary();
	if (v.size() == 0) {
		err = "the input model has no tokens";
		return false;
	}
	std::vector<std::vector<int>> intended;
	int skipped = 0;
	for (const auto &prog : programs) {
		std::vector<int> x;
		bool ok = !prog.empty();
		for (const std::string &t : prog) {
			const int k = v.index(t);
			if (k < 0) {
				std::string c;
				if (!Vocabulary::canonical(t, c)) {
					err = "unknown token \"" + t + "\"";
					return false;
				}
				ok = false;
				break;
			}
			x.push_back(k);
		}
		if (ok)
			intended.push_back(std::move(x));
		else
			skipped++;
	}
	if (intended.empty()) {
		err = "no corpus program can be entered with this input's " + std::to_string(v.size()) + " tokens";
		return false;
	}
	// Weights: 1 / (programs with the same skeleton, digits blanked).
	std::vector<double> weights(intended.size(), 1.0);
	if (params.weight_by_skeleton) {
		std::map<std::vector<int>, int> count;
		std::vector<std::vector<int>> skel;
		for (const auto &x : intended) {
			std::vector<int> k = x;
			for (int &t : k)
				if (card_group_of(v.name(t)) == card_group_of("0"))
					t = -1;
			count[k]++;
			skel.push_back(std::move(k));
		}
		for (size_t i = 0; i < intended.size(); i++)
			weights[i] = 1.0 / count[skel[i]];
	}
	// Π and A: the language, counted; B: the input's.
	Hmm h;
	std::vector<double> pi((size_t)v.size(), 1.0);
	Matrix a((size_t)v.size(), pi);
	if (h.set(v, pi, a, input.confusion(), err) < 0 || h.set_edits(input.edits(), err) < 0)
		return false;
	SupervisedParams sp;
	sp.pseudo_count = params.language_pseudo_count;
	sp.estimate_b = false;
	sp.weights = weights;
	if (h.estimate_supervised(intended, {}, sp, err) < 0)
		return false;
	// Baum-Welch on what a user would have entered.
	std::mt19937_64 rng(params.seed);
	std::vector<std::vector<int>> sims;
	TrainParams bw = params.baum_welch;
	bw.weights.clear();
	for (size_t i = 0; i < intended.size(); i++)
		for (int s = 0; s < params.simulations_per_program; s++) {
			sims.push_back(input.simulate(intended[i], rng, false));
			bw.weights.push_back(weights[i]);
		}
	if (!sims.empty()) {
		const int r = h.baum_welch(sims, bw, report);
		if (r < 0) {
			err = "Baum-Welch: invalid parameters";
			return false;
		}
	}
	report.programs_used = (int)intended.size();
	report.programs_skipped = skipped;
	report.simulated_sequences = (int)sims.size();
	out = std::move(h);
	return true;
}

bool hmm_train_from_corpus(const std::string &path, const InputModel &input, const CorpusTrainParams &params,
			   Hmm &out, TrainReport &report, std::string &err)
{
	std::vector<std::vector<std::string>> programs;
	if (robochat_corpus_load(path, programs, err) < 0)
		return false;
	return hmm_train_from_programs(programs, input, params, out, report, err);
}

bool hmm_train_from_corpus(const std::string &path, const InputModel &input, Hmm &out, TrainReport &report,
			   std::string &err)
{
	return hmm_train_from_corpus(path, input, CorpusTrainParams{}, out, report, err);
}

} // namespace db::vision
