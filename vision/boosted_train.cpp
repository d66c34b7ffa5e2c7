// SPDX-License-Identifier: Apache-2.0
//
// Discrete AdaBoost over the spatio-chromatic weak trackers (boosted_train.h).
#include "boosted_train.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <map>
#include <random>
#include <tuple>

namespace db::vision {

namespace {

constexpr int kLevels = 256; // block means are quantised to 1/256

inline uint8_t quantise(float v)
{
	// v * 256 is exact in float, so q >= t  <=>  v >= t / 256 for integer t: the thresholds the
	// trainer picks on q are exactly the model's tests on v.
	const int q = int(v * 256.0f);
	return uint8_t(std::clamp(q, 0, kLevels - 1));
}

struct Candidate {
	WeakTracker shape;             // thresholds not yet fitted
	int block_id[kBoostMaxBlocks]; // into Impl::vals
};

struct FitResult {
	double err = 1;
	int t[kBoostMaxBlocks] = {0, 0, 0, 0}; // level thresholds (1..255)
	bool above[kBoostMaxBlocks] = {true, true, true, true};
	int sign = 1;
};

} // namespace

int boost_cell_label(double cx, double cy, const cv::Rect2d &box, double margin)
{
	const double mx = margin * box.width, my = margin * box.height;
	if (cx >= box.x + mx && cx <= box.x + box.width - mx && cy >= box.y + my &&
	    cy <= box.y + box.height - my)
		return 1;
	if (cx >= box.x - mx && cx <= box.x + box.width + mx && cy >= box.y - my &&
	    cy <= box.y + box.height + my)
		return 0;
	return -1;
}

struct BoostTrainer::Impl {
	BoostTrainParams p;
	std::mt19937_64 rng;
	std::vector<Candidate> pool;
	std::vector<std::tuple<int, int, int, int>> blocks; // distinct (ch, dx, dy, n)
	std::vector<std::vector<uint8_t>> vals;             // per block, per sample
	std::vector<int8_t> label;                          // per sample, +1 / -1
	size_t npos = 0;
	CellImage ci; // scratch

	explicit Impl(const BoostTrainParams &params) : p(params), rng(params.seed)
	{
		make_pool();
	}

	WeakTracker random_shape()
	{
		const int wsum = p.type_weights[0] + p.type_weights[1] + p.type_weights[2] + p.type_weights[3];
		std::uniform_int_distribution<int> ut(0, std::max(0, wsum - 1));
		std::vector<int> sides;
		for (int n : p.block_sides)
			if (n >= 1 && n <= kBoostMaxBlockCells)
				sides.push_back(n);
		if (sides.empty())
			sides.push_back(2);
		for (;;) {
			WeakTracker w;
			int pick = ut(rng), type = 1;
			for (int k = 0; k < 4; ++k) {
				if (pick < p.type_weights[size_t(k)]) {
					type = k + 1;
					break;
				}
				pick -= p.type_weights[size_t(k)];
			}
			w.type = type;
			w.variant = (type == 2 || type == 3) ? (rng() & 1 ? 'h' : 'v') : '-';
			const int n = sides[size_t(rng() % sides.size())];
			const int smax = std::min(n, 6);
			std::uniform_int_distribution<int> us(-smax, smax);
			const int sx = us(rng), sy = us(rng), h = n / 2;
			int pos[4][2] = {};
			switch (type) {
			case 1: pos[0][0] = -h + sx; pos[0][1] = -h + sy; break;
			case 2:
				if (w.variant == 'h') { // 2.a: left | right
					pos[0][0] = -n + sx; pos[0][1] = -h + sy;
					pos[1][0] = sx;      pos[1][1] = -h + sy;
				} else {                // 2.b: top / bottom
					pos[0][0] = -h + sx; pos[0][1] = -n + sy;
					pos[1][0] = -h + sx; pos[1][1] = sy;
				}
				break;
			case 3: // centre, then both neighbours along the line
				for (int k = 0; k < 3; ++k) {
					const int off = (k == 0 ? 0 : k == 1 ? -n : n);
					pos[k][0] = -h + sx + (w.variant == 'h' ? off : 0);
					pos[k][1] = -h + sy + (w.variant == 'v' ? off : 0);
				}
				break;
			default: // the location, right, below, diagonally right-below (§5.2.3)
				pos[0][0] = -n + sx; pos[0][1] = -n + sy;
				pos[1][0] = sx;      pos[1][1] = -n + sy;
				pos[2][0] = -n + sx; pos[2][1] = sy;
				pos[3][0] = sx;      pos[3][1] = sy;
				break;
			}
			for (int k = 0; k < type; ++k) {
				WeakBlock &b = w.b[size_t(k)];
				b.ch = uint8_t(rng() % 3);
				b.dx = int8_t(pos[k][0]);
				b.dy = int8_t(pos[k][1]);
				b.n = uint8_t(n);
			}
			std::string why;
			if (boost_weak_valid(w, why, true))
				return w;
		}
	}

	void make_pool()
	{
		std::map<std::tuple<int, int, int, int>, int> ids;
		const int n = std::max(1, p.candidates);
		pool.reserve(size_t(n));
		for (int i = 0; i < n; ++i) {
			Candidate c;
			c.shape = random_shape();
			for (int k = 0; k < c.shape.blocks(); ++k) {
				const WeakBlock &b = c.shape.b[size_t(k)];
				const auto key = std::make_tuple(int(b.ch), int(b.dx), int(b.dy), int(b.n));
				auto it = ids.find(key);
				if (it == ids.end()) {
					it = ids.emplace(key, int(blocks.size())).first;
					blocks.push_back(key);
				}
				c.block_id[k] = it->second;
			}
			pool.push_back(c);
		}
		vals.resize(blocks.size());
	}

	void add_sample(int x, int y, int lab)
	{
		for (size_t b = 0; b < blocks.size(); ++b) {
			const auto &[ch, dx, dy, n] = blocks[b];
			vals[b].push_back(quantise(boost_block_mean(ci, ch, x + dx, y + dy, n)));
		}
		label.push_back(int8_t(lab));
		if (lab > 0)
			++npos;
	}

	// pos: cells labelled +1 by labeller; negatives drawn from cells labelled -1, half of
	// them inside ring (when not empty).
	template <class Labeller>
	int add_cells(const cv::Mat &bgr, Labeller lab, const cv::Rect2d &ring, int max_pos, int max_neg)
	{
		if (bgr.empty() || bgr.type() != CV_8UC3)
			return 0;
		boost_cell_image(bgr, p.cells_across, p.min_sum, ci);
		const double c = ci.cell_px;
		std::vector<std::pair<int, int>> pos, neg_ring, neg_any;
		for (int y = 0; y < ci.rows; ++y)
			for (int x = 0; x < ci.cols; ++x) {
				const double cx = x * c + (c - 1) / 2, cy = y * c + (c - 1) / 2;
				const int l = lab(cx, cy);
				if (l > 0)
					pos.emplace_back(x, y);
				else if (l < 0) {
					neg_any.emplace_back(x, y);
					if (ring.width > 0 && ring.contains(cv::Point2d(cx, cy)))
						neg_ring.emplace_back(x, y);
				}
			}
		auto take = [&](std::vector<std::pair<int, int>> &v, int k, int l) {
			std::shuffle(v.begin(), v.end(), rng);
			const int m = std::min<int>(k, int(v.size()));
			for (int i = 0; i < m; ++i)
				add_sample(v[size_t(i)].first, v[size_t(i)].second, l);
			return m;
		};
		int added = take(pos, max_pos, 1);
		const int from_ring = take(neg_ring, max_neg / 2, -1);
		added += from_ring;
		// The rest anywhere (a cell may be drawn twice, once from the ring: harmless).
		added += take(neg_any, max_neg - from_ring, -1);
		return added;
	}

	// Coordinate descent for one candidate (see the header).  w: normalised weights.
	FitResult fit(const Candidate &c, const std::vector<double> &wpos, const std::vector<double> &wneg,
		      std::vector<uint8_t> &fails) const
	{
		const int K = c.shape.blocks();
		const size_t N = label.size();
		const uint8_t *q[kBoostMaxBlocks] = {};
		for (int k = 0; k < K; ++k)
			q[k] = vals[size_t(c.block_id[k])].data();
		FitResult r;
		// Start with every block passing everything (t = 0, above): the first sweep then
		// fits each block given the others exactly.
		for (int k = 0; k < K; ++k) {
			r.t[k] = 0;
			r.above[k] = true;
		}
		std::fill(fails.begin(), fails.begin() + long(N), 0);
		double hp[kLevels], hn[kLevels];
		const int sweeps = K == 1 ? 1 : 2;
		for (int s = 0; s < sweeps; ++s)
			for (int k = 0; k < K; ++k) {
				std::memset(hp, 0, sizeof hp);
				std::memset(hn, 0, sizeof hn);
				double C = 0; // positives the other blocks already reject
				const uint8_t *qk = q[k];
				const int tk = r.t[k];
				const bool ak = r.above[k];
				for (size_t i = 0; i < N; ++i) {
					const bool passk = ak ? qk[i] >= tk : qk[i] < tk;
					const int others = fails[i] - (passk ? 0 : 1);
					if (others == 0) {
						hp[qk[i]] += wpos[i];
						hn[qk[i]] += wneg[i];
					} else {
						C += wpos[i];
					}
				}
				double PO = 0, NO = 0;
				for (int l = 0; l < kLevels; ++l) {
					PO += hp[l];
					NO += hn[l];
				}
				// Suffix sums: P_ge(t), N_ge(t) for t = 255 .. 1.
				double Pge = 0, Nge = 0, best = 2;
				int bt = r.t[k], bsign = r.sign;
				bool babove = r.above[k];
				for (int t = kLevels - 1; t >= 1; --t) {
					Pge += hp[t];
					Nge += hn[t];
					const double e_above = C + Nge + (PO - Pge);
					const double e_below = C + (NO - Nge) + Pge;
					// sign -1: every decision flips; the total weight is 1.
					const double cand[4] = {e_above, 1 - e_above, e_below, 1 - e_below};
					for (int j = 0; j < 4; ++j)
						if (cand[j] < best - 1e-15) {
							best = cand[j];
							bt = t;
							babove = j < 2;
							bsign = (j & 1) ? -1 : 1;
						}
				}
				// Update the fail counts for the new test of block k.
				for (size_t i = 0; i < N; ++i) {
					const bool oldp = ak ? qk[i] >= tk : qk[i] < tk;
					const bool newp = babove ? qk[i] >= bt : qk[i] < bt;
					fails[i] = uint8_t(fails[i] - (oldp ? 0 : 1) + (newp ? 0 : 1));
				}
				r.t[k] = bt;
				r.above[k] = babove;
				r.sign = bsign;
				r.err = best;
			}
		return r;
	}
};

BoostTrainer::BoostTrainer(const BoostTrainParams &p) : impl_(std::make_unique<Impl>(p)) {}
BoostTrainer::~BoostTrainer() = default;

int BoostTrainer::add_frame(const cv::Mat &bgr, const cv::Rect2d &box, bool visible, int max_pos,
			    int max_neg)
{
	const double m = impl_->p.label_margin;
	if (!visible || box.width <= 0 || box.height <= 0)
		return impl_->add_cells(bgr, [](double, double) { return -1; }, cv::Rect2d(), 0, max_neg);
	const cv::Rect2d ring(box.x - box.width, box.y - box.height, 3 * box.width, 3 * box.height);
	return impl_->add_cells(
	        bgr, [&](double cx, double cy) { return boost_cell_label(cx, cy, box, m); }, ring,
	        max_pos, max_neg);
}

int BoostTrainer::add_region(const cv::Mat &bgr, const cv::Rect2d &region, double gap_frac,
			     int max_pos, int max_neg)
{
	if (region.width <= 0 || region.height <= 0)
		return 0;
	const double gx = gap_frac * region.width, gy = gap_frac * region.height;
	const cv::Rect2d keep_out(region.x - gx, region.y - gy, region.width + 2 * gx,
				  region.height + 2 * gy);
	const cv::Rect2d ring(keep_out.x - region.width, keep_out.y - region.height,
			      keep_out.width + 2 * region.width, keep_out.height + 2 * region.height);
	return impl_->add_cells(
	        bgr,
	        [&](double cx, double cy) {
		        if (region.contains(cv::Point2d(cx, cy)))
			        return 1;
		        return keep_out.contains(cv::Point2d(cx, cy)) ? 0 : -1;
	        },
	        ring, max_pos, max_neg);
}

size_t BoostTrainer::samples() const { return impl_->label.size(); }
size_t BoostTrainer::positives() const { return impl_->npos; }

int BoostTrainer::train(BoostModel &out, BoostTrainSummary &sum, std::string &err,
			const Progress &progress)
{
	Impl &I = *impl_;
	const BoostTrainParams &p = I.p;
	const size_t N = I.label.size();
	const size_t npos = I.npos, nneg = N - npos;
	sum = BoostTrainSummary();
	sum.samples = N;
	sum.positives = npos;
	if (npos == 0 || nneg == 0) {
		err = "training needs positive and negative samples (have " + std::to_string(npos) +
		      " positive, " + std::to_string(nneg) + " negative)";
		return -EINVAL;
	}
	// Step 1 of Algorithm 1 (or class-balanced, see BoostTrainParams).
	std::vector<double> w(N), w0(N);
	for (size_t i = 0; i < N; ++i)
		w0[i] = p.balance_classes ? 0.5 / double(I.label[i] > 0 ? npos : nneg) : 1.0 / double(N);
	w = w0;
	std::vector<double> wpos(N), wneg(N), score(N, 0.0);
	std::vector<uint8_t> fails(N);
	std::vector<int8_t> h(N);
	std::vector<size_t> order(I.pool.size());
	for (size_t i = 0; i < order.size(); ++i)
		order[i] = i;
	const size_t tries = (p.per_round <= 0 || size_t(p.per_round) > order.size())
	                             ? order.size() : size_t(p.per_round);

	BoostModel m;
	m.object = p.object;
	m.cells_across = p.cells_across;
	m.min_sum = p.min_sum;
	sum.stop_reason = "max_rounds";
	for (int round = 1; round <= p.max_rounds; ++round) {
		for (size_t i = 0; i < N; ++i) {
			wpos[i] = I.label[i] > 0 ? w[i] : 0;
			wneg[i] = I.label[i] > 0 ? 0 : w[i];
		}
		// A random subset of the pool (partial Fisher-Yates, seeded).
		for (size_t i = 0; i < tries; ++i) {
			std::uniform_int_distribution<size_t> u(i, order.size() - 1);
			std::swap(order[i], order[u(I.rng)]);
		}
		FitResult best;
		size_t best_c = 0;
		for (size_t j = 0; j < tries; ++j) {
			const FitResult r = I.fit(I.pool[order[j]], wpos, wneg, fails);
			if (r.err < best.err) {
				best = r;
				best_c = order[j];
			}
		}
		if (!(best.err < 0.5 - 1e-9)) {
			if (m.weak.empty()) {
				err = "no weak tracker does better than chance on these samples";
				return -EINVAL;
			}
			sum.stop_reason = "no weak tracker better than chance";
			break;
		}
		// The chosen weak tracker's outputs and its error (5.1, 5.2).
		const Candidate &c = I.pool[best_c];
		WeakTracker wt = c.shape;
		wt.sign = best.sign;
		for (int k = 0; k < wt.blocks(); ++k) {
			wt.b[size_t(k)].above = best.above[k];
			wt.b[size_t(k)].thr = float(best.t[k]) / 256.0f;
		}
		double eps = 0, wsum = 0;
		for (size_t i = 0; i < N; ++i) {
			bool pass = true;
			for (int k = 0; k < wt.blocks() && pass; ++k) {
				const uint8_t qv = I.vals[size_t(c.block_id[k])][i];
				pass = best.above[k] ? qv >= best.t[k] : qv < best.t[k];
			}
			h[i] = int8_t(pass ? wt.sign : -wt.sign);
			if (h[i] != I.label[i])
				eps += w[i];
			wsum += w[i];
		}
		eps /= wsum;
		const double e = std::clamp(eps, std::clamp(p.min_error, 1e-10, 0.25), 0.5);
		wt.alpha = std::log((1 - e) / e); // (5.3)
		if (!(wt.alpha > 0)) {
			sum.stop_reason = "no weak tracker better than chance";
			break;
		}
		const double grow = std::exp(wt.alpha);
		double train_err = 0, wn = 0;
		for (size_t i = 0; i < N; ++i) {
			if (h[i] != I.label[i])
				w[i] *= grow; // (5.4)
			wn += w[i];
			score[i] += wt.alpha * h[i];
			const int pred = score[i] > 0 ? 1 : -1;
			if (pred != I.label[i])
				train_err += w0[i];
		}
		for (size_t i = 0; i < N; ++i)
			w[i] /= wn;
		m.weak.push_back(wt);
		sum.error_curve.push_back(train_err);
		sum.rounds = round;
		sum.training_error = train_err;
		BoostRoundInfo info;
		info.round = round;
		info.max_rounds = p.max_rounds;
		info.weighted_error = eps;
		info.training_error = train_err;
		if (progress && !progress(info)) {
			sum.stop_reason = "stopped by the caller";
			break;
		}
		if (round < p.min_weak)
			continue;
		if (train_err <= 0) {
			sum.stop_reason = "zero training error";
			break;
		}
		const int W = std::max(1, p.improvement_window);
		if (round >= std::max(W + 1, p.min_rounds)) {
			const double before = sum.error_curve[size_t(round - 1 - W)];
			if (before - train_err < p.min_improvement) {
				char buf[128];
				std::snprintf(buf, sizeof buf, "training error improved by %.4f < %.4f over %d rounds",
				              before - train_err, p.min_improvement, W);
				sum.stop_reason = buf;
				break;
			}
		}
	}
	char buf[64];
	m.info.emplace_back("rounds", std::to_string(sum.rounds));
	std::snprintf(buf, sizeof buf, "%.6f", sum.training_error);
	m.info.emplace_back("training_error", buf);
	m.info.emplace_back("samples", std::to_string(N));
	m.info.emplace_back("positives", std::to_string(npos));
	m.info.emplace_back("seed", std::to_string(p.seed));
	out = std::move(m);
	return 0;
}

} // namespace db::vision
