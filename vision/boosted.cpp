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

// A weak tracker compiled for the fast path: each block is a byte offset into the level maps
// (map, row and column folded into one number for the frame's grid) and a threshold.
struct FastBlock {
	int map;       // index into Impl::map_keys
	int dx, dy;
	ptrdiff_t off; // from the evaluated cell's byte in map 0, for the current grid
	// The threshold in 1/256 steps (the trainer's thresholds are on that grid) and the
	// direction (0: level >= t passes, 0xFF: level < t passes), each repeated for the 16 lanes
	// so the inner loop loads them instead of broadcasting.
	uint8_t level[16];
	uint8_t flip[16];
};
struct FastWeak {
	int nb;
	FastBlock b[kBoostMaxBlocks];
	int32_t a2; // 2 * sign * alpha in kScoreOne units of the total alpha, added where all pass
};

constexpr int kChunk = 16; // cells per vectorised inner loop
// The score is integer: each alpha is rounded to 1/2^24 of the total alpha, so the margin is
// exact in 32-bit arithmetic and within K / 2^25 of the double reference (K weak trackers).
constexpr double kScoreOne = double(1 << 24);

} // namespace

struct BoostedTracker::Impl {
	BoostedParams p;
	BoostModel model;
	bool offline = false;
	bool ready = false;
	cv::Point2f last;
	cv::Rect2f last_box;
	double total_alpha = 0;
	int32_t sum_a = 0; // sum of sign * alpha, kScoreOne units
	// Compiled model.
	std::vector<std::pair<int, int>> map_keys; // (ch, n) of each level map
	std::vector<cv::Vec4i> map_reach;          // per map, the blocks' dx min, dx max, dy min, dy max
	std::vector<FastWeak> fast;
	// Per frame (allocated once per grid size).
	CellImage ci;
	// The level maps, one after the other, each the padded grid (H rows, stride S = W + kChunk
	// bytes, so the chunked loops may read past the window's end; those lanes are never used):
	// the level (mean x 256, 0..255) of the n x n block whose top-left cell is there.
	std::vector<uint8_t> levels;
	int grid_w = -1, grid_h = -1, stride = 0;
	cv::Mat response;          // CV_32F, the frame's cells, NaN outside the window
	cv::Mat mask, joined, labels;
	// Tracking state.
	int lost_frames = 0;     // frames since the target was last found (0: tracking)
	double last_cells = 0;   // the target region's cells in the last frame it was found
	double ref_cells = 1;    // ... and at init()
	double ref_margin = 1;   // the target region's mean margin at init() (confidence 1)
	struct Region {
		int cells = 0;
		double sum = 0, sx = 0, sy = 0;
		int bx0 = 1 << 30, by0 = 1 << 30, bx1 = -1, by1 = -1;
		cv::Point2f centre;
		cv::Rect2f box;
	};
	std::vector<Region> acc;
	// The classifier over window w (cells) and the best region: the largest summed margin
	// (x a Gaussian of the distance to last when prior), at least min_cells and at most
	// max_cells (<= 0: no limit).  false when there is none.
	bool search(const cv::Mat &bgr, const cv::Rect &w, bool prior, double max_cells, Region &out);

	void compile()
	{
		map_keys.clear();
		map_reach.clear();
		fast.clear();
		std::map<std::pair<int, int>, int> ids;
		total_alpha = model.total_alpha();
		int32_t sa = 0;
		for (const auto &w : model.weak) {
			FastWeak f{};
			f.nb = w.blocks();
			const int32_t a = int32_t(std::lround(w.alpha / total_alpha * kScoreOne));
			f.a2 = 2 * w.sign * a;
			sa += w.sign * a;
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
				const bool above = t == 256 ? !b.above : b.above; // t = 256: nothing is >=
				FastBlock &fb = f.b[k];
				fb.map = it->second;
				fb.dx = b.dx;
				fb.dy = b.dy;
				fb.off = 0;
				std::fill_n(fb.level, 16, uint8_t(t == 256 ? 0 : t));
				std::fill_n(fb.flip, 16, uint8_t(above ? 0 : 0xFF));
			}
			fast.push_back(f);
		}
		sum_a = sa;
		grid_w = grid_h = -1; // offsets are recomputed for the next frame's grid
	}

	// Size the level maps for the current grid and fold every block's map and offset into
	// one byte offset.  Only when the grid size changes.
	void layout()
	{
		const int W = ci.cols + 2 * kBoostPad, H = ci.rows + 2 * kBoostPad;
		if (W == grid_w && H == grid_h)
			return;
		grid_w = W;
		grid_h = H;
		stride = W + kChunk;
		levels.assign(map_keys.size() * size_t(H) * size_t(stride) + kChunk, 0);
		for (FastWeak &f : fast)
			for (int k = 0; k < f.nb; ++k) {
				FastBlock &b = f.b[k];
				b.off = ptrdiff_t(b.map) * H * stride + ptrdiff_t(b.dy + kBoostPad) * stride +
				        (b.dx + kBoostPad);
			}
	}

	// Levels over the part of the padded grid the window [x0,x1)x[y0,y1) (frame cells)
	// reaches: floor(sum / (n^2 kBoostOne) x 256) = floor((sum >> 8) / n^2), computed as
	// (float((sum >> 8)) + 0.5) / n^2 truncated, exact because sum >> 8 < 2^16 and a non-integer
	// quotient is at least 1/n^2 from the next integer (boost_block_level, the trainer's level).
	void build_maps(int x0, int y0, int x1, int y1)
	{
		const int W = grid_w, H = grid_h;
		for (size_t m = 0; m < map_keys.size(); ++m) {
			const int ch = map_keys[m].first, n = map_keys[m].second;
			const cv::Vec4i &rc = map_reach[m];
			const int X0 = std::max(0, x0 + kBoostPad + rc[0]);
			const int X1 = std::min(W - n + 1, x1 + kBoostPad + rc[1]);
			const int Y0 = std::max(0, y0 + kBoostPad + rc[2]);
			const int Y1 = std::min(H - n + 1, y1 + kBoostPad + rc[3]);
			const cv::Mat &I = ci.integral[ch];
			const float inv = 1.0f / float(n * n);
			const int len = X1 - X0, lv = len / kChunk * kChunk;
			for (int Y = Y0; Y < Y1; ++Y) {
				const uint32_t *__restrict r0 =
				        reinterpret_cast<const uint32_t *>(I.ptr<int32_t>(Y)) + X0;
				const uint32_t *__restrict r1 =
				        reinterpret_cast<const uint32_t *>(I.ptr<int32_t>(Y + n)) + X0;
				uint8_t *__restrict d = levels.data() + (m * size_t(H) + size_t(Y)) * size_t(stride) + X0;
				for (int X = 0; X < lv; X += kChunk)
					for (int j = 0; j < kChunk; ++j) {
						const uint32_t s = r1[X + j + n] - r1[X + j] - r0[X + j + n] + r0[X + j];
						const int q = int((float(int32_t(s >> (kBoostOneShift - 8))) + 0.5f) * inv);
						d[X + j] = uint8_t(q > 255 ? 255 : q);
					}
				for (int X = lv; X < len; ++X)
					d[X] = uint8_t(boost_block_level(r1[X + n] - r1[X] - r0[X + n] + r0[X], n));
			}
		}
	}

	// The normalised margin of every cell of the window into response.  Per chunk of kChunk
	// cells the score stays in registers over all weak trackers; each block is one load at a
	// precomputed offset, a compare and an and (constant trip counts, vectorised at -O2).
	void evaluate(int x0, int y0, int x1, int y1)
	{
		const float inv = float(1.0 / kScoreOne);
		const int32_t base = -sum_a;
		const uint8_t *L = levels.data();
		const size_t nf = fast.size();
		const FastWeak *F = fast.data();
		for (int y = y0; y < y1; ++y) {
			float *out = response.ptr<float>(y);
			const ptrdiff_t row = ptrdiff_t(y) * stride;
			for (int c0 = x0; c0 < x1; c0 += kChunk) {
				int32_t acc[kChunk];
				for (int j = 0; j < kChunk; ++j)
					acc[j] = base;
				const uint8_t *cell = L + row + c0;
				for (size_t i = 0; i < nf; ++i) {
					const FastWeak &f = F[i];
					uint8_t ok[kChunk];
					for (int j = 0; j < kChunk; ++j)
						ok[j] = 0xFF;
					for (int k = 0; k < f.nb; ++k) {
						const FastBlock &b = f.b[k];
						const uint8_t *__restrict m = cell + b.off;
						for (int j = 0; j < kChunk; ++j)
							ok[j] = uint8_t(ok[j] & ((m[j] >= b.level[j] ? 0xFF : 0) ^ b.flip[j]));
					}
					const int32_t a2 = f.a2;
					for (int j = 0; j < kChunk; ++j)
						acc[j] += int32_t(int8_t(ok[j])) & a2;
				}
				const int valid = std::min(kChunk, x1 - c0);
				for (int j = 0; j < valid; ++j)
					out[c0 + j] = float(acc[j]) * inv;
			}
		}
	}
};

namespace {

cv::Rect window_cells(const CellImage &ci, cv::Point2f centre, double half_w, double half_h)
{
	const double c = ci.cell_px;
	const int x0 = std::clamp(int(std::floor((centre.x - half_w) / c)), 0, ci.cols - 1);
	const int x1 = std::clamp(int(std::ceil((centre.x + half_w) / c)), x0 + 1, ci.cols);
	const int y0 = std::clamp(int(std::floor((centre.y - half_h) / c)), 0, ci.rows - 1);
	const int y1 = std::clamp(int(std::ceil((centre.y + half_h) / c)), y0 + 1, ci.rows);
	return cv::Rect(x0, y0, x1 - x0, y1 - y0);
}

} // namespace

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
	if (!tracker_frame_ok(bgr, err) || !tracker_region_ok(bgr, region, err))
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
		tp.min_weak = p.online_min_weak;
		tp.min_error = p.online_min_error;
		tp.block_sides = p.online_block_sides;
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
	I.lost_frames = 0;
	// Calibrate: the region the model finds at the given one on this frame is confidence 1 and
	// the size re-acquisition expects.  When the model does not find it there (an offline
	// model on a view it does not know) the raw margin is the confidence.
	boost_cell_image(bgr, I.model.cells_across, I.model.min_sum, I.ci);
	I.ref_margin = 1;
	const double c = I.ci.cell_px;
	I.ref_cells = std::max(1.0, std::floor(region.width / c) * std::floor(region.height / c));
	if (!I.fast.empty() && I.ci.cols > 0 && I.ci.rows > 0) {
		const cv::Rect w = window_cells(I.ci, I.last, I.p.window_scale * region.width / 2,
		                                I.p.window_scale * region.height / 2);
		Impl::Region a;
		if (I.search(bgr, w, true, 0, a) && cv::Rect2f(region).contains(a.centre)) {
			I.ref_margin = std::clamp(a.sum / a.cells, 0.2, 1.0);
			I.ref_cells = std::max(I.ref_cells, double(a.cells));
		}
	}
	I.last_cells = I.ref_cells;
	I.ready = true;
	return true;
}

bool BoostedTracker::Impl::search(const cv::Mat &bgr, const cv::Rect &w, bool prior,
                                  double max_cells, Region &out)
{
	const BoostedParams &q = p;
	const double c = ci.cell_px;
	layout();
	build_maps(w.x, w.y, w.x + w.width, w.y + w.height);
	response.create(ci.rows, ci.cols, CV_32F);
	response.setTo(std::numeric_limits<float>::quiet_NaN());
	evaluate(w.x, w.y, w.x + w.width, w.y + w.height);
	cv::Mat win = response(w);
	// Response map -> regions.  A one-cell dilation joins the parts of one object (a diver's
	// suit and fins); the statistics are over the cells themselves.
	cv::compare(win, float(q.decision_margin), mask, cv::CMP_GT);
	cv::dilate(mask, joined, cv::Mat());
	const int n = cv::connectedComponents(joined, labels, 8, CV_32S);
	acc.assign(size_t(std::max(n, 1)), Region());
	for (int y = 0; y < win.rows; ++y) {
		const float *v = win.ptr<float>(y);
		const uint8_t *mk = mask.ptr<uint8_t>(y);
		const int *lb = labels.ptr<int>(y);
		for (int x = 0; x < win.cols; ++x) {
			if (!mk[x])
				continue;
			Region &a = acc[size_t(lb[x])];
			++a.cells;
			a.sum += v[x];
			a.sx += v[x] * (x + w.x);
			a.sy += v[x] * (y + w.y);
			a.bx0 = std::min(a.bx0, x + w.x);
			a.by0 = std::min(a.by0, y + w.y);
			a.bx1 = std::max(a.bx1, x + w.x);
			a.by1 = std::max(a.by1, y + w.y);
		}
	}
	const double side = std::max({double(last_box.width), double(last_box.height), 0.05 * bgr.cols});
	const double sigma = q.proximity_frac * side;
	int best = 0;
	double best_score = 0;
	for (int i = 1; i < n; ++i) {
		Region &a = acc[size_t(i)];
		if (a.cells < q.min_cells || a.sum <= 0 || (max_cells > 0 && a.cells > max_cells))
			continue;
		a.centre = cv::Point2f(float((a.sx / a.sum) * c + (c - 1) / 2),
		                       float((a.sy / a.sum) * c + (c - 1) / 2));
		double sc = a.sum;
		if (prior) {
			const double dx = a.centre.x - last.x, dy = a.centre.y - last.y;
			sc *= std::exp(-(dx * dx + dy * dy) / (2 * sigma * sigma));
		}
		if (sc > best_score) {
			best_score = sc;
			best = i;
		}
	}
	if (best == 0)
		return false;
	out = acc[size_t(best)];
	out.box = cv::Rect2f(float(out.bx0 * c - 0.5), float(out.by0 * c - 0.5),
	                     float((out.bx1 - out.bx0 + 1) * c), float((out.by1 - out.by0 + 1) * c));
	return true;
}

TrackResult BoostedTracker::track(const cv::Mat &bgr)
{
	Impl &I = *impl_;
	TrackResult r;
	r.centre = I.last;
	r.box = I.last_box;
	std::string err;
	if (!I.ready || I.fast.empty() || !tracker_frame_ok(bgr, err))
		return r;
	const BoostedParams &p = I.p;
	boost_cell_image(bgr, I.model.cells_across, I.model.min_sum, I.ci);
	const CellImage &ci = I.ci;
	if (ci.cols < 1 || ci.rows < 1)
		return r;
	// Tracking: a window around the last position, regions near it preferred, and the target
	// may not grow by more than max_growth in one frame.  Lost: the window grows every frame
	// (the target is most likely near where it was), until reacquire_after frames the whole
	// frame; re-acquisition needs reacquire_confidence and a size like the target's at init.
	const bool tracking = I.lost_frames == 0;
	const int grow = tracking ? 0 : I.lost_frames;
	const bool whole = p.whole_frame || grow >= p.reacquire_after;
	cv::Rect w(0, 0, ci.cols, ci.rows);
	if (!whole) {
		const double k = 1 + p.lost_window_growth * grow;
		const double half_w = k * std::max(p.window_scale * I.last_box.width,
		                                   p.window_min_frac * bgr.cols) / 2;
		const double half_h = k * std::max(p.window_scale * I.last_box.height,
		                                   p.window_min_frac * bgr.cols) / 2;
		w = window_cells(ci, I.last, half_w, half_h);
	}
	const bool prior = tracking || !whole;
	const double max_cells = tracking ? p.max_growth * std::max(I.last_cells, I.ref_cells / 4)
	                                  : p.reacquire_growth * I.ref_cells;
	Impl::Region a;
	bool ok = I.search(bgr, w, prior, max_cells, a);
	if (ok) {
		const double conf = std::clamp(a.sum / a.cells / I.ref_margin, 0.0, 1.0);
		r.confidence = conf;
		const double reach = std::max(I.last_box.width, I.last_box.height);
		const double step = cv::norm(a.centre - I.last);
		const bool near = step <= reach;
		ok = conf >= (tracking || near ? p.min_confidence : p.reacquire_confidence) &&
		     (!tracking || step <= p.max_step * std::max(double(reach), 0.05 * bgr.cols));
	}
	if (!ok) {
		++I.lost_frames;
		return r;
	}
	r.found = true;
	r.centre = a.centre;
	r.box = a.box;
	I.last = r.centre;
	I.last_box = r.box;
	I.last_cells = a.cells;
	I.lost_frames = 0;
	return r;
}

} // namespace db::vision
