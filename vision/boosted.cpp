// SPDX-License-Identifier: Apache-2.0
//
// The boosted spatio-chromatic tracker (boosted.h).
#include "boosted.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <utility>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "boosted_train.h"

namespace db::vision {

namespace {

bool frame_ok(const cv::Mat &bgr, std::string &err)
{
	if (bgr.empty()) {
		err = "empty frame";
		return false;
	}
	if (bgr.type() != CV_8UC3) {
		err = "frame must be 8-bit BGR (CV_8UC3), got type " + std::to_string(bgr.type());
		return false;
	}
	return true;
}

bool region_ok(const cv::Mat &bgr, const cv::Rect &region, std::string &err)
{
	if (region.width <= 0 || region.height <= 0) {
		err = "zero-size region";
		return false;
	}
	if ((region & cv::Rect(0, 0, bgr.cols, bgr.rows)) != region) {
		err = "region " + std::to_string(region.x) + "," + std::to_string(region.y) + " " +
		      std::to_string(region.width) + "x" + std::to_string(region.height) +
		      " is not inside the " + std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) +
		      " frame";
		return false;
	}
	return true;
}

// A weak tracker compiled for the fast path: each block points at a box-mean map.
struct FastBlock {
	int map;      // index into Impl::maps
	int dx, dy;
	bool above;
	uint8_t level; // the threshold in 1/256 steps (the trainer's thresholds are on that grid)
};
struct FastWeak {
	int nb;
	FastBlock b[kBoostMaxBlocks];
	float a_pass; // added to the score where all blocks pass (sign * alpha); -a_pass elsewhere
};

constexpr int kChunk = 16; // cells per vectorised inner loop

} // namespace

struct BoostedTracker::Impl {
	BoostedParams p;
	BoostModel model;
	bool offline = false;
	bool ready = false;
	bool lost = false;
	cv::Point2f last;
	cv::Rect2f last_box;
	double total_alpha = 0;
	// Compiled model.
	std::vector<std::pair<int, int>> map_keys; // (ch, n) of each box-mean map
	std::vector<FastWeak> fast;
	// Per frame.
	CellImage ci;
	std::vector<cv::Mat> maps; // CV_8U, padded grid: the level (mean x 256, 0..255) of the n x n block with top-left there
	cv::Mat score;             // CV_32F, cells of the window
	cv::Mat response;          // CV_32F, the frame's cells, NaN outside the window
	std::vector<float> pass;

	void compile()
	{
		map_keys.clear();
		map_reach.clear();
		fast.clear();
		std::map<std::pair<int, int>, int> ids;
		total_alpha = model.total_alpha();
		for (const auto &w : model.weak) {
			FastWeak f{};
			f.nb = w.blocks();
			f.a_pass = float(w.sign * w.alpha);
			for (int k = 0; k < f.nb; ++k) {
				const WeakBlock &b = w.b[size_t(k)];
				const auto key = std::make_pair(int(b.ch), int(b.n));
				auto it = ids.find(key);
				if (it == ids.end()) {
					it = ids.emplace(key, int(map_keys.size())).first;
					map_keys.push_back(key);
					map_reach.push_back(cv::Vec4i(b.dx, b.dx, b.dy, b.dy));
				}
				cv::Vec4i &rc = map_reach[size_t(it->second)];
				rc = cv::Vec4i(std::min<int>(rc[0], b.dx), std::max<int>(rc[1], b.dx),
				               std::min<int>(rc[2], b.dy), std::max<int>(rc[3], b.dy));
				// thr = t / 256 exactly for trained models: mean >= thr <=> level(mean) >= t.
				const int t = std::clamp(int(std::ceil(double(b.thr) * 256.0)), 0, 256);
				if (t == 256) // nothing passes 'above', everything passes 'below'
					f.b[k] = FastBlock{it->second, b.dx, b.dy, !b.above, 0};
				else
					f.b[k] = FastBlock{it->second, b.dx, b.dy, b.above, uint8_t(t)};

			}
			fast.push_back(f);
		}
		maps.assign(map_keys.size(), cv::Mat());
	}

	// Per map, the block offsets that use it: only the part of the map the window reaches is
	// computed.
	std::vector<cv::Vec4i> map_reach; // dx min, dx max, dy min, dy max

	// Box means over the part of the padded grid the window [x0,x1)x[y0,y1) (frame cells)
	// reaches, as levels: the same double sums and float mean as boost_block_mean, then the
	// trainer's quantisation (floor(mean x 256)), so level >= t <=> mean >= t / 256.  The
	// maps are kChunk columns wider than the grid so the chunked loops below may read past the
	// window's end (those lanes are never used).
	void build_maps(int x0, int y0, int x1, int y1)
	{
		const int W = ci.cols + 2 * kBoostPad, H = ci.rows + 2 * kBoostPad;
		for (size_t m = 0; m < map_keys.size(); ++m) {
			const int ch = map_keys[m].first, n = map_keys[m].second;
			cv::Mat &M = maps[m];
			if (M.rows != H || M.cols != W + kChunk) {
				M.create(H, W + kChunk, CV_8U);
				M.setTo(0);
			}
			const cv::Vec4i &rc = map_reach[m];
			const int X0 = std::max(0, x0 + kBoostPad + rc[0]);
			const int X1 = std::min(W - n + 1, x1 + kBoostPad + rc[1]);
			const int Y0 = std::max(0, y0 + kBoostPad + rc[2]);
			const int Y1 = std::min(H - n + 1, y1 + kBoostPad + rc[3]);
			const cv::Mat &I = ci.integral[ch];
			const double inv = 1.0 / double(n * n);
			for (int Y = Y0; Y < Y1; ++Y) {
				const double *r0 = I.ptr<double>(Y), *r1 = I.ptr<double>(Y + n);
				uint8_t *d = M.ptr<uint8_t>(Y);
				for (int X = X0; X < X1; ++X) {
					const float v = float((r1[X + n] - r1[X] - r0[X + n] + r0[X]) * inv);
					d[X] = uint8_t(std::clamp(int(v * 256.0f), 0, 255));
				}
			}
		}
	}

	// Score (sum of alpha * output) of every cell of the window.  The loops run over chunks
	// of kChunk cells with a constant trip count, which the compiler vectorises at -O2.
	void evaluate(int x0, int y0, int x1, int y1)
	{
		const int w = x1 - x0, h = y1 - y0;
		const int wc = (w + kChunk - 1) / kChunk * kChunk;
		score.create(h, wc, CV_32F);
		score.setTo(0);
		pass.resize(size_t(wc));
		for (const FastWeak &f : fast) {
			for (int y = 0; y < h; ++y) {
				float *s = score.ptr<float>(y);
				const float a = f.a_pass, a2 = 2 * f.a_pass;
				for (int c0 = 0; c0 < wc; c0 += kChunk) {
					uint8_t ok[kChunk];
					for (int j = 0; j < kChunk; ++j)
						ok[j] = 1;
					for (int k = 0; k < f.nb; ++k) {
						const FastBlock &b = f.b[k];
						const uint8_t *m = maps[size_t(b.map)].ptr<uint8_t>(y0 + y + b.dy + kBoostPad) +
						                   (x0 + b.dx + kBoostPad + c0);
						const uint8_t t = b.level;
						if (b.above)
							for (int j = 0; j < kChunk; ++j)
								ok[j] = uint8_t(ok[j] & (m[j] >= t));
						else
							for (int j = 0; j < kChunk; ++j)
								ok[j] = uint8_t(ok[j] & (m[j] < t));
					}
					float ps[kChunk];
					for (int j = 0; j < kChunk; ++j)
						ps[j] = float(ok[j]);
					for (int j = 0; j < kChunk; ++j)
						s[c0 + j] += ps[j] * a2 - a;
				}
			}
		}
	}
};

BoostedTracker::BoostedTracker(const BoostedParams &p) : impl_(std::make_unique<Impl>())
{
	impl_->p = p;
}
BoostedTracker::~BoostedTracker() = default;

void BoostedTracker::set_model(const BoostModel &m)
{
	impl_->model = m;
	impl_->offline = true;
	impl_->ready = false;
	impl_->compile();
}

int BoostedTracker::load_model(const std::string &path, std::string &err)
{
	BoostModel m;
	const int rc = boost_model_load(path, m, err);
	if (rc)
		return rc;
	set_model(m);
	return 0;
}

void BoostedTracker::clear_model()
{
	impl_->model = BoostModel();
	impl_->model.weak.clear();
	impl_->offline = false;
	impl_->ready = false;
	impl_->compile();
}

bool BoostedTracker::has_offline_model() const { return impl_->offline; }
const BoostModel &BoostedTracker::model() const { return impl_->model; }
const cv::Mat &BoostedTracker::response() const { return impl_->response; }
int BoostedTracker::cell_px() const { return impl_->ci.cell_px; }

bool BoostedTracker::init(const cv::Mat &bgr, const cv::Rect &region, std::string &err)
{
	Impl &I = *impl_;
	if (!frame_ok(bgr, err) || !region_ok(bgr, region, err))
		return false;
	if (!I.offline) {
		const BoostedParams &p = I.p;
		BoostTrainParams tp;
		tp.max_rounds = p.online_max_rounds;
		tp.min_improvement = p.online_min_improvement;
		tp.improvement_window = p.online_window;
		tp.candidates = p.online_candidates;
		tp.per_round = p.online_per_round;
		tp.seed = p.seed;
		tp.cells_across = p.cells_across;
		tp.min_sum = p.min_sum;
		tp.object = "online";
		const auto t0 = std::chrono::steady_clock::now();
		BoostTrainer trainer(tp);
		if (p.online_variants.empty())
			trainer.add_region(bgr, cv::Rect2d(region), p.online_gap_frac, p.online_max_pos,
			                   p.online_max_neg);
		cv::Mat v;
		for (const cv::Vec4f &k : p.online_variants) {
			cv::multiply(bgr, cv::Scalar(k[0] * k[1], k[0] * k[2], k[0] * k[3]), v);
			trainer.add_region(v, cv::Rect2d(region), p.online_gap_frac, p.online_max_pos,
			                   p.online_max_neg);
		}
		const int variants = std::max<int>(1, int(p.online_variants.size()));
		if (int(trainer.positives()) < p.online_min_pos * variants) {
			err = "region covers " + std::to_string(trainer.positives() / size_t(variants)) +
			      " cells, fewer than " + std::to_string(p.online_min_pos) + " (cell " +
			      std::to_string(boost_cell_px(bgr.cols, p.cells_across)) + " px)";
			return false;
		}
		BoostModel m;
		BoostTrainSummary sum;
		const double budget = p.online_budget_ms;
		const int rc = trainer.train(m, sum, err, [&](const BoostRoundInfo &) {
			if (budget <= 0)
				return true;
			const double ms = std::chrono::duration<double, std::milli>(
			                          std::chrono::steady_clock::now() - t0).count();
			return ms < budget;
		});
		if (rc)
			return false;
		I.model = std::move(m);
		I.compile();
	}
	I.last = cv::Point2f(region.x + region.width / 2.0f, region.y + region.height / 2.0f);
	I.last_box = cv::Rect2f(region);
	I.lost = false;
	I.ready = true;
	return true;
}

TrackResult BoostedTracker::track(const cv::Mat &bgr)
{
	Impl &I = *impl_;
	TrackResult r;
	r.centre = I.last;
	r.box = I.last_box;
	std::string err;
	if (!I.ready || I.fast.empty() || !frame_ok(bgr, err))
		return r;
	const BoostedParams &p = I.p;
	boost_cell_image(bgr, I.model.cells_across, I.model.min_sum, I.ci);
	const CellImage &ci = I.ci;
	const double c = ci.cell_px;
	if (ci.cols < 1 || ci.rows < 1)
		return r;
	// The search window, cells.
	int x0 = 0, y0 = 0, x1 = ci.cols, y1 = ci.rows;
	const bool local = !I.lost && !p.whole_frame;
	if (local) {
		const double half_w = std::max(p.window_scale * I.last_box.width,
		                               p.window_min_frac * bgr.cols) / 2;
		const double half_h = std::max(p.window_scale * I.last_box.height,
		                               p.window_min_frac * bgr.cols) / 2;
		x0 = std::clamp(int(std::floor((I.last.x - half_w) / c)), 0, ci.cols - 1);
		x1 = std::clamp(int(std::ceil((I.last.x + half_w) / c)), x0 + 1, ci.cols);
		y0 = std::clamp(int(std::floor((I.last.y - half_h) / c)), 0, ci.rows - 1);
		y1 = std::clamp(int(std::ceil((I.last.y + half_h) / c)), y0 + 1, ci.rows);
	}
	I.build_maps(x0, y0, x1, y1);
	I.evaluate(x0, y0, x1, y1);
	const float inv_a = I.total_alpha > 0 ? float(1.0 / I.total_alpha) : 0.0f;
	I.response.create(ci.rows, ci.cols, CV_32F);
	I.response.setTo(std::numeric_limits<float>::quiet_NaN());
	cv::Mat win = I.response(cv::Rect(x0, y0, x1 - x0, y1 - y0));
	I.score(cv::Rect(0, 0, x1 - x0, y1 - y0)).convertTo(win, CV_32F, inv_a);
	// Response map -> regions.  A one-cell dilation joins the parts of one object (a diver's
	// suit and fins); the statistics are over the cells themselves.
	cv::Mat mask = win > float(p.decision_margin), joined, labels, stats, cents;
	cv::dilate(mask, joined, cv::Mat());
	const int n = cv::connectedComponentsWithStats(joined, labels, stats, cents, 8, CV_32S);
	struct Acc {
		int cells = 0;
		double sum = 0, sx = 0, sy = 0;
		int bx0 = 1 << 30, by0 = 1 << 30, bx1 = -1, by1 = -1;
	};
	std::vector<Acc> acc(size_t(std::max(n, 1)));
	for (int y = 0; y < win.rows; ++y) {
		const float *v = win.ptr<float>(y);
		const uint8_t *mk = mask.ptr<uint8_t>(y);
		const int *lb = labels.ptr<int>(y);
		for (int x = 0; x < win.cols; ++x) {
			if (!mk[x])
				continue;
			Acc &a = acc[size_t(lb[x])];
			++a.cells;
			a.sum += v[x];
			a.sx += v[x] * (x + x0);
			a.sy += v[x] * (y + y0);
			a.bx0 = std::min(a.bx0, x + x0);
			a.by0 = std::min(a.by0, y + y0);
			a.bx1 = std::max(a.bx1, x + x0);
			a.by1 = std::max(a.by1, y + y0);
		}
	}
	const double sigma = p.proximity_frac * bgr.cols;
	int best = 0;
	double best_score = 0;
	for (int i = 1; i < n; ++i) {
		const Acc &a = acc[size_t(i)];
		if (a.cells < p.min_cells || a.sum <= 0)
			continue;
		const double cx = (a.sx / a.sum) * c + (c - 1) / 2, cy = (a.sy / a.sum) * c + (c - 1) / 2;
		double s = a.sum;
		if (local) {
			const double d2 = (cx - I.last.x) * (cx - I.last.x) + (cy - I.last.y) * (cy - I.last.y);
			s *= std::exp(-d2 / (2 * sigma * sigma));
		}
		if (s > best_score) {
			best_score = s;
			best = i;
		}
	}
	if (best == 0) {
		I.lost = true;
		return r;
	}
	const Acc &a = acc[size_t(best)];
	const double conf = std::clamp(a.sum / a.cells, 0.0, 1.0);
	r.confidence = conf;
	if (conf < p.min_confidence) {
		I.lost = true;
		return r;
	}
	r.found = true;
	r.centre = cv::Point2f(float((a.sx / a.sum) * c + (c - 1) / 2),
	                       float((a.sy / a.sum) * c + (c - 1) / 2));
	r.box = cv::Rect2f(float(a.bx0 * c - 0.5), float(a.by0 * c - 0.5),
	                   float((a.bx1 - a.bx0 + 1) * c), float((a.by1 - a.by0 + 1) * c));
	I.last = r.centre;
	I.last_box = r.box;
	I.lost = false;
	return r;
}

} // namespace db::vision
