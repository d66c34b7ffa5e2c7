// SPDX-License-Identifier: Apache-2.0
//
// The Fourier detector and tracker of fourier_tracker.h (thesis §4.2).  docs/fourier-tracker.md
// derives the recursions used here.
#include "fourier_tracker.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <complex>

#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/imgproc.hpp>

#include "ukf.h"

namespace db::vision {

namespace {

// The built-in reference spectrum (sub, kick band, high band at the default frequencies 0.5,
// 1, 1.5, 2, 3, 4, 5, 6 Hz): the mean normalised amplitude spectrum of the best detection's
// trajectory on a diver kicking at 1.5 Hz, 25°, swimming away from 3 m, rendered at 15 fps,
// κ 40 x 32, λ 15 (test/bench/fourier_figures.cpp --reference prints it; 136 frames).  The
// 3 Hz value is the kick's second harmonic (two fins in antiphase).
struct RefPoint {
	double hz, amp;
};
constexpr RefPoint kReference[] = {{0.5, 0.45}, {1.0, 0.80}, {1.5, 1.00}, {2.0, 0.77},
                                   {3.0, 0.62}, {4.0, 0.34}, {5.0, 0.32}, {6.0, 0.36}};

double reference_at(double hz)
{
	constexpr int n = int(sizeof kReference / sizeof kReference[0]);
	if (hz <= kReference[0].hz)
		return kReference[0].amp;
	for (int i = 1; i < n; ++i)
		if (hz <= kReference[i].hz) {
			const double t = (hz - kReference[i - 1].hz) / (kReference[i].hz - kReference[i - 1].hz);
			return kReference[i - 1].amp + t * (kReference[i].amp - kReference[i - 1].amp);
		}
	return kReference[n - 1].amp;
}

constexpr double kNoiseFloor = 0.05; // grey levels: keeps the band ratio finite on flat signals

} // namespace

// ==== FourierDetector ============================================================================

struct FourierDetector::Impl {
	FourierParams p;
	// Derived from p.
	int K = 0, k_band0 = 1, n_band = 0, k_high0 = 0, k_ratio0 = 0, n_ratio = 0;
	double hz[kFourierMaxFreqs] = {};
	float rot_c[kFourierMaxFreqs] = {}, rot_s[kFourierMaxFreqs] = {}; // a e^{jω}
	float rem_c[kFourierMaxFreqs] = {}, rem_s[kFourierMaxFreqs] = {}; // a^λ e^{jωλ}
	float a = 0, a_lam = 0;
	double W0 = 0;                                     // Σ a^age, age < λ
	std::complex<double> Wk[kFourierMaxFreqs];         // Σ a^age e^{jω age}
	double ref[kFourierMaxFreqs] = {};                 // normalised to sum 1
	double dir_v[kFourierDirections][2] = {};          // boxes per frame

	// Geometry of the history.  The luminance pass fills a grid of cells (sxc x syc cells a box,
	// about 8 px each); the boxes are summed from the cells at an origin that follows the scene
	// (ego-motion), moving by whole cells within the margin (mcx, mcy cells) and by whole boxes
	// beyond (Ix, Iy: the integer box shift of the scene since the history began).
	int W = 0, H = 0, gw = 0, gh = 0, ncell = 0;
	double x0 = 0, y0 = 0; // the box grid's origin in this frame, px
	int sxc = 1, syc = 1, cw = 1, ch = 1, ncx = 0, ncy = 0, cx0 = 0, cy0 = 0, bx0 = 0, by0 = 0;
	double rx = 0, ry = 0;                // the box origin's offset from bx0, by0 this frame, cells
	double Gx = 0, Gy = 0;                // cumulative scene shift in the image, px
	int Ix = 0, Iy = 0;                   // ... in whole boxes (rounded)
	std::vector<int> ring_ix, ring_iy;    // Ix, Iy of the frame in each ring slot
	std::vector<float> cells[2];          // [buffer] ncy x ncx cell means (this frame, the last)
	int cell_cur = 0;
	cv::Mat pc_win, pc_a, pc_b, pc_fa, pc_fb, pc_c, pc_r; // phase correlation (preallocated)
	cv::Point2f shift_px{0, 0};           // the scene's image shift this frame
	double shift_response = 0;
	double light_ref = 0, gain = 1;       // light normalisation: first frame's mean / this one's
	uint64_t n = 0; // frames in the history
	int head = -1;  // ring slot of the newest frame
	std::vector<float> ring;            // (λ + 1) x ncell box means
	std::vector<float> state[2];        // [buffer] 17 x planes x ncell
	std::vector<uint8_t> len[2];        // [buffer] 17 x ncell samples in the window
	int cur = 0;
	std::vector<uint16_t> acc16;
	std::vector<uint32_t> acc32;
	std::vector<float> best_amp;        // per box, the largest kick-band amplitude of any trajectory
	std::vector<float> best_score;
	std::vector<int8_t> best_dir;
	std::vector<uint8_t> rest_pass; // the at-rest trajectory passed all tests
	std::vector<float> best_ratio, best_sub, best_bc, rest_amp, scratch;
	std::vector<float> band_amp; // 17 x ncell kick-band amplitude of every full trajectory (else 0)
	float threshold = 0;
	std::vector<float> row_threshold; // per grid row (scene_rows), else all `threshold`
	std::vector<int> order, stack;
	std::vector<uint8_t> mark;
	std::vector<FourierDetection> dets;
	uint64_t ops = 0;

	int planes() const { return 1 + 2 * K; }

	bool configure(const FourierParams &q, std::string &err)
	{
		if (!(q.fps > 0) || q.box_w_px < 2 || q.box_h_px < 2) {
			err = "fps must be > 0 and the box at least 2 x 2 px";
			return false;
		}
		if (q.run_length < 4 || q.run_length > 255) {
			err = "run_length must be 4..255 frames";
			return false;
		}
		if (!(q.oldest_weight > 0 && q.oldest_weight <= 1)) {
			err = "oldest_weight must be in (0, 1]";
			return false;
		}
		const double nyq = 0.5 * q.fps, top = 0.42 * q.fps;
		if (!(q.sub_hz > 0 && q.sub_hz < q.band_lo_hz && q.band_lo_hz <= q.band_hi_hz &&
		      q.band_hi_hz < q.high_lo_hz && q.band_hi_hz < nyq) ||
		    q.band_steps < 1 || !(q.high_step_hz > 0)) {
			err = "need 0 < sub_hz < band_lo_hz <= band_hi_hz < high_lo_hz, band below Nyquist, "
			      "band_steps >= 1, high_step_hz > 0";
			return false;
		}
		double f[kFourierMaxFreqs];
		int k = 0;
		f[k++] = q.sub_hz;
		for (int i = 0; i < q.band_steps && k < kFourierMaxFreqs; ++i)
			f[k++] = q.band_steps == 1 ? 0.5 * (q.band_lo_hz + q.band_hi_hz)
			                           : q.band_lo_hz + (q.band_hi_hz - q.band_lo_hz) * i / (q.band_steps - 1);
		const int kh = k;
		for (double h = q.high_lo_hz; h <= top + 1e-9 && k < kFourierMaxFreqs; h += q.high_step_hz)
			f[k++] = h;
		int kr = kh;
		while (kr < k && f[kr] < q.ratio_from_hz - 1e-9)
			++kr;
		if (k - kr < 2) {
			err = "fewer than 2 high-band frequencies between ratio_from_hz and 0.42 fps";
			return false;
		}
		if (!q.reference.empty() && int(q.reference.size()) != k) {
			err = "reference has " + std::to_string(q.reference.size()) + " values, the analysis has " +
			      std::to_string(k) + " frequencies";
			return false;
		}
		if (q.slow_boxes < 0 || q.fast_boxes < 0 || q.row_step < 1 || q.max_detections < 0) {
			err = "negative displacement, row_step < 1 or max_detections < 0";
			return false;
		}
		p = q;
		K = k;
		k_band0 = 1;
		n_band = kh - 1;
		k_high0 = kh;
		k_ratio0 = kr;
		n_ratio = k - kr;
		const int lam = p.run_length;
		const double ad = std::pow(p.oldest_weight, 1.0 / (lam - 1));
		a = float(ad);
		a_lam = float(std::pow(ad, lam));
		W0 = 0;
		for (int i = 0; i < K; ++i) {
			hz[i] = f[i];
			const double w = 2 * M_PI * f[i] / p.fps;
			rot_c[i] = float(ad * std::cos(w));
			rot_s[i] = float(ad * std::sin(w));
			rem_c[i] = float(std::pow(ad, lam) * std::cos(w * lam));
			rem_s[i] = float(std::pow(ad, lam) * std::sin(w * lam));
			Wk[i] = 0;
			for (int age = 0; age < lam; ++age)
				Wk[i] += std::pow(ad, age) * std::polar(1.0, w * age);
		}
		for (int age = 0; age < lam; ++age)
			W0 += std::pow(ad, age);
		double s = 0;
		for (int i = 0; i < K; ++i)
			s += ref[i] = p.reference.empty() ? reference_at(hz[i]) : std::max(0.0, p.reference[i]);
		for (int i = 0; i < K; ++i)
			ref[i] = s > 0 ? ref[i] / s : 1.0 / K;
		for (int d = 0; d < kFourierDirections; ++d) {
			if (d == 0) {
				dir_v[d][0] = dir_v[d][1] = 0;
				continue;
			}
			const double disp = d <= 8 ? p.slow_boxes : p.fast_boxes;
			const double th = ((d - 1) % 8) * M_PI / 4;
			dir_v[d][0] = disp / (lam - 1) * std::cos(th);
			dir_v[d][1] = disp / (lam - 1) * std::sin(th);
		}
		W = H = 0; // the next frame starts a new history
		return true;
	}

	// Cells per box along one axis: the largest divisor of the box size that leaves cells of at
	// least kCellPx (the ego-motion estimate's resolution and the grid origin's step).
	static int cells_per_box(int box_px)
	{
		constexpr int kCellPx = 8; // tunable: cell size, px
		for (int s = std::max(1, box_px / kCellPx); s > 1; --s)
			if (box_px % s == 0)
				return s;
		return 1;
	}

	void start(int w, int h)
	{
		W = w;
		H = h;
		sxc = cells_per_box(p.box_w_px);
		syc = cells_per_box(p.box_h_px);
		cw = p.box_w_px / sxc;
		ch = p.box_h_px / syc;
		ncx = W / cw;
		ncy = H / ch;
		cx0 = (W - ncx * cw) / 2;
		cy0 = (H - ncy * ch) / 2;
		// One box less than fits, when at least 3 remain, leaves the origin room to follow the
		// scene by up to half a box each way.
		gw = W / p.box_w_px;
		gh = H / p.box_h_px;
		if (p.stabilise && gw > 3 && ncx - gw * sxc < sxc)
			--gw;
		if (p.stabilise && gh > 3 && ncy - gh * syc < syc)
			--gh;
		bx0 = (ncx - gw * sxc) / 2;
		by0 = (ncy - gh * syc) / 2;
		rx = ry = 0;
		x0 = cx0 + bx0 * cw;
		y0 = cy0 + by0 * ch;
		ncell = gw * gh;
		n = 0;
		head = -1;
		Gx = Gy = 0;
		Ix = Iy = 0;
		shift_px = {0, 0};
		shift_response = 0;
		light_ref = 0;
		gain = 1;
		ring.assign(size_t(p.run_length + 1) * ncell, 0.f);
		ring_ix.assign(size_t(p.run_length + 1), 0);
		ring_iy.assign(size_t(p.run_length + 1), 0);
		for (int b = 0; b < 2; ++b) {
			state[b].assign(size_t(kFourierDirections) * planes() * ncell, 0.f);
			len[b].assign(size_t(kFourierDirections) * ncell, 0);
			cells[b].assign(size_t(ncx) * ncy, 0.f);
		}
		cell_cur = 0;
		acc16.assign(size_t(ncx) * cw * 3, 0);
		acc32.assign(ncx, 0);
		best_amp.assign(ncell, 0.f);
		best_score.assign(ncell, 0.f);
		best_dir.assign(ncell, 0);
		rest_pass.assign(ncell, 0);
		best_ratio.assign(ncell, 0.f);
		best_sub.assign(ncell, 0.f);
		rest_amp.assign(ncell, 0.f);
		scratch.assign(ncell, 0.f);
		best_bc.assign(ncell, 0.f);
		band_amp.assign(size_t(kFourierDirections) * ncell, 0.f);
		order.reserve(ncell);
		stack.reserve(ncell);
		mark.assign(ncell, 0);
		dets.reserve(size_t(std::max(1, p.max_detections)));
		const int ph = cv::getOptimalDFTSize(ncy), pw = cv::getOptimalDFTSize(ncx);
		cv::createHanningWindow(pc_win, cv::Size(ncx, ncy), CV_32F);
		pc_a.create(ph, pw, CV_32F);
		pc_b.create(ph, pw, CV_32F);
		pc_fa.create(ph, pw, CV_32FC2);
		pc_fb.create(ph, pw, CV_32FC2);
		pc_c.create(ph, pw, CV_32FC2);
		pc_r.create(ph, pw, CV_32F);
	}

	// Mean luminance (B + G + R) / 3 of every cell, one pass over the frame: each pixel row's
	// bytes are added into 16-bit column accumulators (SIMD), which are folded into the cells
	// once per cell row (and every 256 rows, before 16 bits could overflow).
	void luminance(const cv::Mat &bgr, float *out)
	{
		const int span = ncx * cw * 3;
		int nrows = 0;
		for (int r = 0; r < ch; r += p.row_step)
			++nrows;
		const float scale = 1.0f / (3.0f * cw * nrows);
		uint16_t *acc = acc16.data();
		for (int gy = 0; gy < ncy; ++gy) {
			std::fill(acc32.begin(), acc32.end(), 0u);
			std::fill(acc16.begin(), acc16.end(), uint16_t(0));
			int in_acc = 0;
			auto fold = [&]() {
				const int n3 = cw * 3;
				for (int gx = 0; gx < ncx; ++gx) {
					const uint16_t *a16 = acc + gx * n3;
					uint32_t s = 0;
					int i = 0;
#if CV_SIMD128
					cv::v_uint32x4 vs = cv::v_setzero_u32();
					for (; i + 8 <= n3; i += 8) {
						cv::v_uint32x4 lo, hi;
						cv::v_expand(cv::v_load(a16 + i), lo, hi);
						vs += lo + hi;
					}
					s = cv::v_reduce_sum(vs);
#endif
					for (; i < n3; ++i)
						s += a16[i];
					acc32[gx] += s;
				}
				std::fill(acc16.begin(), acc16.end(), uint16_t(0));
				in_acc = 0;
			};
			for (int r = 0; r < ch; r += p.row_step) {
				const uint8_t *src = bgr.ptr<uint8_t>(cy0 + gy * ch + r) + cx0 * 3;
				int i = 0;
#if CV_SIMD128
				for (; i + 16 <= span; i += 16) {
					cv::v_uint16x8 lo, hi;
					cv::v_expand(cv::v_load(src + i), lo, hi);
					cv::v_store(acc + i, cv::v_load(acc + i) + lo);
					cv::v_store(acc + i + 8, cv::v_load(acc + i + 8) + hi);
				}
#endif
				for (; i < span; ++i)
					acc[i] = uint16_t(acc[i] + src[i]);
				if (++in_acc == 256)
					fold();
			}
			if (in_acc)
				fold();
			for (int gx = 0; gx < ncx; ++gx)
				out[gy * ncx + gx] = float(acc32[gx]) * scale;
		}
	}

	// The scene's image shift from the last frame's cells to this one's, px, by phase
	// correlation (Hann window, the normalised cross-power spectrum's peak, refined by a 3 x 3
	// centroid).  Also its response (the peak's height, 1 for a pure shift): under
	// min_shift_response the scene has too little texture and the shift is taken as 0.
	void ego_motion(const float *now, const float *before)
	{
		shift_px = {0, 0};
		shift_response = 0;
		auto fill = [&](const float *c, cv::Mat &dst) {
			double m = 0;
			for (int i = 0; i < ncx * ncy; ++i)
				m += c[i];
			m /= ncx * ncy;
			dst.setTo(0);
			for (int y = 0; y < ncy; ++y) {
				float *d = dst.ptr<float>(y);
				const float *w = pc_win.ptr<float>(y);
				for (int x = 0; x < ncx; ++x)
					d[x] = float((c[y * ncx + x] - m) * w[x]);
			}
		};
		fill(before, pc_a);
		fill(now, pc_b);
		cv::dft(pc_a, pc_fa, cv::DFT_COMPLEX_OUTPUT);
		cv::dft(pc_b, pc_fb, cv::DFT_COMPLEX_OUTPUT);
		cv::mulSpectrums(pc_fa, pc_fb, pc_c, 0, true);
		// Regularised whitening C / (|C| + ε): frequencies far below the mean power (mostly
		// noise on a smooth scene) count less than in pure phase correlation, which keeps the
		// peak from jumping between neighbouring cells.  The response is normalised so that a
		// pure shift still gives 1.
		double msum = 0;
		for (int y = 0; y < pc_c.rows; ++y) {
			const cv::Vec2f *c = pc_c.ptr<cv::Vec2f>(y);
			for (int x = 0; x < pc_c.cols; ++x)
				msum += std::sqrt(double(c[x][0]) * c[x][0] + double(c[x][1]) * c[x][1]);
		}
		const double eps = p.shift_whitening_floor * msum / (pc_c.rows * pc_c.cols) + 1e-12;
		double wsum = 0;
		for (int y = 0; y < pc_c.rows; ++y) {
			cv::Vec2f *c = pc_c.ptr<cv::Vec2f>(y);
			for (int x = 0; x < pc_c.cols; ++x) {
				const double m = std::sqrt(double(c[x][0]) * c[x][0] + double(c[x][1]) * c[x][1]);
				wsum += m / (m + eps);
				const float k = float(1.0 / (m + eps));
				c[x] = cv::Vec2f(c[x][0] * k, c[x][1] * k);
			}
		}
		cv::idft(pc_c, pc_r, cv::DFT_REAL_OUTPUT | cv::DFT_SCALE);
		if (wsum > 0)
			pc_r *= double(pc_c.rows * pc_c.cols) / wsum;
		double vmax;
		cv::Point pk;
		cv::minMaxLoc(pc_r, nullptr, &vmax, nullptr, &pk);
		const int rw = pc_r.cols, rh = pc_r.rows;
		double sw = 0, sx = 0, sy = 0;
		for (int j = -1; j <= 1; ++j)
			for (int i = -1; i <= 1; ++i) {
				const float v = pc_r.at<float>((pk.y + j + rh) % rh, (pk.x + i + rw) % rw);
				if (v > 0) {
					sw += v;
					sx += v * i;
					sy += v * j;
				}
			}
		shift_response = vmax;
		if (!(vmax >= p.min_shift_response) || !(sw > 0))
			return;
		double dx = pk.x + sx / sw, dy = pk.y + sy / sw;
		if (dx > rw / 2.0)
			dx -= rw;
		if (dy > rh / 2.0)
			dy -= rh;
		// The peak of IDFT(A conj(B)) lies at minus the shift of B (now) against A (before).
		shift_px = cv::Point2f(float(-dx * cw), float(-dy * ch));
	}

	// Box means of this frame from the cells, at the (fractional) origin that follows the
	// scene: the cells on a box's edges count by how much of them it covers, so the grid moves
	// smoothly with the scene instead of in steps of a cell (which would make every textured
	// box jump).
	void boxes_from_cells(const float *c, float *out)
	{
		const float s = 1.0f / float(sxc * syc);
		const int ix = int(std::floor(rx)), iy = int(std::floor(ry));
		const float fx = float(rx - ix), fy = float(ry - iy);
		const int ox = bx0 + ix, oy = by0 + iy;
		for (int by = 0; by < gh; ++by)
			for (int bx = 0; bx < gw; ++bx) {
				float sum = 0;
				for (int j = 0; j <= syc; ++j) {
					const float wy = j == 0 ? 1 - fy : j == syc ? fy : 1.f;
					if (wy <= 0)
						continue;
					const float *row = c + size_t(oy + by * syc + j) * ncx + ox + bx * sxc;
					float rs = (1 - fx) * row[0];
					for (int i = 1; i < sxc; ++i)
						rs += row[i];
					if (fx > 0)
						rs += fx * row[sxc];
					sum += wy * rs;
				}
				out[by * gw + bx] = sum * s;
			}
	}

	// Integer trajectory offset of direction d at frame m (boxes): the rounded line m * v.
	void offset(int d, uint64_t m, int &ox, int &oy) const
	{
		ox = int(std::floor(double(m) * dir_v[d][0] + 0.5));
		oy = int(std::floor(double(m) * dir_v[d][1] + 0.5));
	}

	// X(n, c) = x_n(c) + a e^{jω} X(n-1, c - s_n) - a^λ e^{jωλ} x_{n-λ}(c - o_n), per direction.
	void recurse(const float *x)
	{
		const int lam = p.run_length, P = planes(), nxt = 1 - cur;
		const float *old = n > uint64_t(lam) ? &ring[size_t((head + 1) % (lam + 1)) * ncell] : nullptr;
		// The scene's whole-box steps: this frame's, and since frame n - λ.
		const int prev = (head + lam) % (lam + 1), oslot = (head + 1) % (lam + 1);
		const int gx = n > 1 ? Ix - ring_ix[prev] : 0, gy = n > 1 ? Iy - ring_iy[prev] : 0;
		const int hx = old ? Ix - ring_ix[oslot] : 0, hy = old ? Iy - ring_iy[oslot] : 0;
		for (int d = 0; d < kFourierDirections; ++d) {
			int px, py, qx, qy, rx = 0, ry = 0;
			offset(d, n, px, py);
			offset(d, n - 1, qx, qy);
			if (old)
				offset(d, n - lam, rx, ry);
			const int sx = px - qx + gx, sy = py - qy + gy, ox = px - rx + hx, oy = py - ry + hy;
			const float *src = &state[cur][size_t(d) * P * ncell];
			float *dst = &state[nxt][size_t(d) * P * ncell];
			const uint8_t *lsrc = &len[cur][size_t(d) * ncell];
			uint8_t *ldst = &len[nxt][size_t(d) * ncell];
			for (int y = 0; y < gh; ++y) {
				const int ys = y - sy;
				for (int xx = 0; xx < gw; ++xx) {
					const int c = y * gw + xx, xs = xx - sx;
					const float v = x[c];
					const bool in = ys >= 0 && ys < gh && xs >= 0 && xs < gw;
					const int cs = in ? ys * gw + xs : 0;
					const int L = in ? lsrc[cs] : 0;
					float xo = 0;
					if (L == lam) { // the window is full: the sample leaving it was inside
						const int yo = y - oy, xq = xx - ox;
						if (yo >= 0 && yo < gh && xq >= 0 && xq < gw)
							xo = old[yo * gw + xq];
					}
					ldst[c] = uint8_t(L == lam ? lam : L + 1);
					if (!in) {
						dst[c] = v;
						for (int k = 0; k < K; ++k) {
							dst[(1 + 2 * k) * ncell + c] = v;
							dst[(2 + 2 * k) * ncell + c] = 0;
						}
						continue;
					}
					dst[c] = a * src[cs] + v - a_lam * xo;
					for (int k = 0; k < K; ++k) {
						const float re = src[(1 + 2 * k) * ncell + cs], im = src[(2 + 2 * k) * ncell + cs];
						dst[(1 + 2 * k) * ncell + c] = rot_c[k] * re - rot_s[k] * im + v - rem_c[k] * xo;
						dst[(2 + 2 * k) * ncell + c] = rot_s[k] * re + rot_c[k] * im - rem_s[k] * xo;
					}
					ops += uint64_t(K + 1);
				}
			}
		}
		cur = nxt;
	}

	// Amplitudes of trajectory d ending in box c (meaningful on a full window): the kick band's
	// into amp[] (returning their largest) when band, the sub and high ones when rest.
	float amplitudes(int d, int c, float *amp, bool band_too, bool rest)
	{
		const int P = planes();
		const float *s = &state[cur][size_t(d) * P * ncell];
		const double mean = s[c] / W0, sc = 2.0 / W0;
		float band = 0;
		auto one = [&](int k) {
			const double re = s[(1 + 2 * k) * ncell + c] - Wk[k].real() * mean;
			const double im = s[(2 + 2 * k) * ncell + c] - Wk[k].imag() * mean;
			++ops;
			return float(sc * std::sqrt(re * re + im * im));
		};
		if (band_too)
			for (int k = k_band0; k < k_band0 + n_band; ++k)
				band = std::max(band, amp[k] = one(k));
		if (rest) {
			amp[0] = one(0);
			for (int k = k_high0; k < K; ++k)
				amp[k] = one(k);
		}
		return band;
	}

	void score_box(int c)
	{
		float amp[kFourierMaxFreqs];
		best_score[c] = 0;
		best_dir[c] = -1;
		rest_pass[c] = 0;
		for (int d = 0; d < kFourierDirections; ++d) {
			if (len[cur][size_t(d) * ncell + c] < p.run_length)
				continue;
			const float band = band_amp[size_t(d) * ncell + c];
			if (band < row_threshold[c / gw])
				continue;
			amplitudes(d, c, amp, true, false);
			amplitudes(d, c, amp, false, true);
			const double sub_ratio = band / (amp[0] + kNoiseFloor);
			if (sub_ratio < p.min_sub_ratio)
				continue;
			double high = 0;
			for (int k = k_ratio0; k < K; ++k)
				high += amp[k];
			high /= n_ratio;
			const double ratio = band / (high + kNoiseFloor);
			if (ratio < p.min_high_ratio)
				continue;
			double bc = 1;
			if (p.min_bhattacharyya > 0) {
				double sum = 0;
				for (int k = 0; k < K; ++k)
					sum += amp[k];
				bc = 0;
				for (int k = 0; k < K; ++k)
					bc += std::sqrt(ref[k] * amp[k] / sum);
				if (bc < p.min_bhattacharyya)
					continue;
			}
			const double score = (1 - std::exp(-band / p.amplitude_scale)) * bc;
			if (d == 0)
				rest_pass[c] = 1;
			if (score > best_score[c]) {
				best_score[c] = float(score);
				best_dir[c] = int8_t(d);
				best_ratio[c] = float(ratio);
				best_sub[c] = float(sub_ratio);
				best_bc[c] = float(bc);
			}
		}
	}

	// Passing boxes closer than merge_gap_boxes + 1 (Chebyshev) are one diver: her fins, legs
	// and the space they sweep light up several boxes.  One detection per group.
	void detect()
	{
		dets.clear();
		const uint64_t warm = uint64_t(p.warmup_frames > 0 ? p.warmup_frames : p.run_length);
		if (n < warm)
			return;
		// The scene's flicker level: the 75th percentile of the at-rest trajectories' kick-band
		// amplitude.
		float amp[kFourierMaxFreqs];
		int nl = 0;
		for (int c = 0; c < ncell; ++c) {
			rest_amp[c] = len[cur][c] >= p.run_length ? amplitudes(0, c, amp, true, false) : 0.f;
			scratch[nl++] = rest_amp[c];
		}
		std::nth_element(scratch.begin(), scratch.begin() + (3 * nl) / 4, scratch.begin() + nl);
		threshold = float(std::max(p.min_amplitude, p.scene_factor * scratch[(3 * nl) / 4]));
		// scene_rows: the level of the rows around each box instead (sun glints flicker over
		// the surface at the top of the view, a floor at the bottom; a diver between them must
		// stand out of her own rows' flicker, not of theirs).
		row_threshold.assign(size_t(gh), threshold);
		if (p.scene_rows > 0)
			for (int y = 0; y < gh; ++y) {
				const int ya = std::max(0, y - p.scene_rows), yb = std::min(gh - 1, y + p.scene_rows);
				int m = 0;
				for (int c = ya * gw; c < (yb + 1) * gw; ++c)
					scratch[m++] = rest_amp[c];
				std::nth_element(scratch.begin(), scratch.begin() + (3 * m) / 4, scratch.begin() + m);
				row_threshold[y] = float(std::max(p.min_amplitude, p.scene_factor * scratch[(3 * m) / 4]));
			}
		// Every full trajectory's kick-band amplitude, once.
		for (int c = 0; c < ncell; ++c) {
			best_amp[c] = 0;
			for (int d = 0; d < kFourierDirections; ++d) {
				float b = 0;
				if (len[cur][size_t(d) * ncell + c] >= p.run_length)
					b = d == 0 ? rest_amp[c] : amplitudes(d, c, amp, true, false);
				band_amp[size_t(d) * ncell + c] = b;
				best_amp[c] = std::max(best_amp[c], b);
			}
		}
		order.clear();
		for (int c = 0; c < ncell; ++c) {
			score_box(c);
			if (best_score[c] > 0)
				order.push_back(c);
		}
		std::sort(order.begin(), order.end(), [&](int i, int j) {
			return best_score[i] != best_score[j] ? best_score[i] > best_score[j] : i < j;
		});
		std::fill(mark.begin(), mark.end(), 0);
		const int reach = std::max(1, p.merge_gap_boxes + 1);
		for (int c0 : order) {
			if (mark[c0])
				continue;
			stack.clear();
			stack.push_back(c0);
			mark[c0] = 1;
			double sw = 0, sx = 0, sy = 0, amax = 0;
			int count = 0, rest = 0, xmin = gw, xmax = -1, ymin = gh, ymax = -1;
			while (!stack.empty()) {
				const int c = stack.back();
				stack.pop_back();
				const int x = c % gw, y = c / gw;
				const double w = best_score[c];
				sw += w;
				sx += w * x;
				sy += w * y;
				amax = std::max(amax, double(best_amp[c]));
				++count;
				rest += rest_pass[c];
				xmin = std::min(xmin, x);
				xmax = std::max(xmax, x);
				ymin = std::min(ymin, y);
				ymax = std::max(ymax, y);
				for (int j = std::max(0, y - reach); j <= std::min(gh - 1, y + reach); ++j)
					for (int i = std::max(0, x - reach); i <= std::min(gw - 1, x + reach); ++i) {
						const int cc = j * gw + i;
						if (!mark[cc] && best_score[cc] > 0) {
							mark[cc] = 1;
							stack.push_back(cc);
						}
					}
			}
			if (int(dets.size()) >= p.max_detections || count < p.min_group_boxes ||
			    rest < p.min_rest_boxes)
				continue; // the group stays marked: its weaker boxes do not come back
			FourierDetection d;
			d.centre = cv::Point2f(float(x0 + (sx / sw + 0.5) * p.box_w_px - 0.5),
			                       float(y0 + (sy / sw + 0.5) * p.box_h_px - 0.5));
			d.box = cv::Rect2f(float(x0 + xmin * p.box_w_px), float(y0 + ymin * p.box_h_px),
			                   float((xmax - xmin + 1) * p.box_w_px),
			                   float((ymax - ymin + 1) * p.box_h_px));
			d.direction = best_dir[c0];
			d.velocity_px_s = velocity(d.direction);
			d.amplitude = amax;
			d.band_ratio = best_ratio[c0];
			d.sub_ratio = best_sub[c0];
			d.bhattacharyya = best_bc[c0];
			d.score = best_score[c0];
			d.extent_boxes = count;
			dets.push_back(d);
		}
	}

	cv::Point2f velocity(int d) const
	{
		if (d < 0 || d >= kFourierDirections)
			return {0, 0};
		return cv::Point2f(float(dir_v[d][0] * p.box_w_px * p.fps), float(dir_v[d][1] * p.box_h_px * p.fps));
	}

	int process(const cv::Mat &bgr)
	{
		if (bgr.empty() || bgr.type() != CV_8UC3 || bgr.dims != 2)
			return -EINVAL;
		if (bgr.cols < 3 * p.box_w_px || bgr.rows < 3 * p.box_h_px)
			return -ERANGE;
		if (bgr.cols != W || bgr.rows != H)
			start(bgr.cols, bgr.rows);
		ops = 0;
		const int slots = p.run_length + 1;
		head = (head + 1) % slots;
		float *x = &ring[size_t(head) * ncell];
		const float *before = cells[cell_cur].data();
		cell_cur ^= 1;
		float *now = cells[cell_cur].data();
		luminance(bgr, now);
		// Ego-motion: the grid follows the scene (whole boxes, and whole cells within the margin).
		if (p.stabilise && n > 0) {
			ego_motion(now, before);
			Gx += shift_px.x;
			Gy += shift_px.y;
		} else {
			shift_px = {0, 0};
		}
		Ix = int(std::floor(Gx / p.box_w_px + 0.5));
		Iy = int(std::floor(Gy / p.box_h_px + 0.5));
		const int mx = ncx - gw * sxc, my = ncy - gh * syc;
		// (the last cell of the margin is only reached with weight 0: stay a hair inside it)
		rx = std::clamp((Gx - Ix * p.box_w_px) / cw, double(-bx0), std::max(double(-bx0), mx - bx0 - 1e-3));
		ry = std::clamp((Gy - Iy * p.box_h_px) / ch, double(-by0), std::max(double(-by0), my - by0 - 1e-3));
		x0 = cx0 + (bx0 + rx) * cw;
		y0 = cy0 + (by0 + ry) * ch;
		ring_ix[head] = Ix;
		ring_iy[head] = Iy;
		boxes_from_cells(now, x);
		// Light: scale to the first frame's median box, so a change of the daylight or the
		// camera's exposure does not leak into every trajectory's spectrum.  The median, not the
		// mean: a diver's kick covering part of the view must not modulate the whole grid.
		std::copy(x, x + ncell, scratch.begin());
		std::nth_element(scratch.begin(), scratch.begin() + ncell / 2, scratch.begin() + ncell);
		const double level = scratch[ncell / 2];
		if (n == 0)
			light_ref = level;
		gain = p.normalise_light && level > 1 && light_ref > 1 ? light_ref / level : 1.0;
		if (gain != 1.0)
			for (int i = 0; i < ncell; ++i)
				x[i] = float(x[i] * gain);
		++n;
		// ring slot (head + 1) % slots now holds frame n - λ (when n > λ): recurse reads it.
		recurse(x);
		detect();
		return 0;
	}
};

FourierDetector::FourierDetector(const FourierParams &p) : impl_(std::make_unique<Impl>())
{
	std::string err;
	if (!impl_->configure(p, err)) {
		const bool ok = impl_->configure(FourierParams{}, err);
		(void)ok;
	}
}

FourierDetector::~FourierDetector() = default;

bool FourierDetector::set_params(const FourierParams &p, std::string &err)
{
	return impl_->configure(p, err); // checks everything before changing anything
}

const FourierParams &FourierDetector::params() const { return impl_->p; }
int FourierDetector::process(const cv::Mat &bgr) { return impl_->process(bgr); }
void FourierDetector::reset() { impl_->W = impl_->H = 0; impl_->dets.clear(); }
const std::vector<FourierDetection> &FourierDetector::detections() const { return impl_->dets; }
uint64_t FourierDetector::frames() const { return impl_->W ? impl_->n : 0; }
int FourierDetector::grid_cols() const { return impl_->W ? impl_->gw : 0; }
int FourierDetector::grid_rows() const { return impl_->W ? impl_->gh : 0; }
uint64_t FourierDetector::last_ops() const { return impl_->ops; }
double FourierDetector::last_threshold() const { return impl_->threshold; }
cv::Point2f FourierDetector::last_shift_px() const { return impl_->W ? impl_->shift_px : cv::Point2f(0, 0); }
double FourierDetector::last_shift_response() const { return impl_->W ? impl_->shift_response : 0; }
double FourierDetector::light_gain() const { return impl_->W ? impl_->gain : 1; }
cv::Point2f FourierDetector::direction_velocity(int d) const { return impl_->velocity(d); }

cv::Mat FourierDetector::cell_luminance(cv::Point &origin_px, cv::Size &cell_px) const
{
	Impl &m = *impl_;
	origin_px = {m.cx0, m.cy0};
	cell_px = {m.cw, m.ch};
	if (!m.W || m.n == 0)
		return {};
	return cv::Mat(m.ncy, m.ncx, CV_32F, m.cells[m.cell_cur].data());
}

cv::Rect FourierDetector::box_rect(int col, int row) const
{
	const Impl &m = *impl_;
	if (!m.W || col < 0 || col >= m.gw || row < 0 || row >= m.gh)
		return {};
	return {int(std::lround(m.x0)) + col * m.p.box_w_px, int(std::lround(m.y0)) + row * m.p.box_h_px,
	        m.p.box_w_px, m.p.box_h_px};
}

bool FourierDetector::spectrum(int col, int row, int direction, FourierSpectrum &out) const
{
	Impl &m = *impl_;
	if (!m.W || col < 0 || col >= m.gw || row < 0 || row >= m.gh || direction < 0 ||
	    direction >= kFourierDirections)
		return false;
	const int c = row * m.gw + col;
	float amp[kFourierMaxFreqs];
	const uint64_t ops = m.ops;
	m.amplitudes(direction, c, amp, true, true);
	m.ops = ops;
	out.n = m.K;
	for (int k = 0; k < m.K; ++k) {
		out.hz[k] = m.hz[k];
		out.amplitude[k] = amp[k];
	}
	out.samples = m.len[m.cur][size_t(direction) * m.ncell + c];
	return true;
}

std::vector<double> FourierDetector::default_reference()
{
	FourierDetector d;
	std::vector<double> r;
	for (int k = 0; k < d.impl_->K; ++k)
		r.push_back(reference_at(d.impl_->hz[k]));
	return r;
}

// ==== FourierTracker =============================================================================

struct FourierTracker::Impl {
	FourierTrackerParams p;
	FourierDetector det;
	Ukf<2, 2> ukf;
	bool ready = false, tracking = false, have_prior = false;
	cv::Rect2f prior;        // the init region, or (while lost) the last box, moving with the scene
	int lost_frames = 0;     // frames since the track was lost (the search region grows)
	int coast = 0;
	double confidence = 0, dist_m = -1;
	cv::Rect2f box;          // the associated detection's box (the kicking region)
	cv::Point2f last;        // the reported centre (the diver's body: fins + offset)
	// Diver motion against the scene (ego-motion removed), px per frame, smoothed; the fins'
	// position in scene coordinates at the last update; the scene's cumulative image shift.
	cv::Point2f v_rel{0, 0}, scene_pos{0, 0};
	int since_update = 0;
	double gx = 0, gy = 0;
	// Body offset: learnt from the init region at acquisition (the region IS the diver), then
	// handed over to the motion-based estimate body_lead_s x v_rel.
	cv::Point2f offset0{0, 0};
	int since_acquire = 0;
	bool prior_report = false; // reporting the init region while the detector warms up
	// The body (body_extent): the offset from the fins' estimate to the body box's centre,
	// smoothed, and the last body box; scratch for the region growing (kept, not reallocated).
	cv::Point2f body_off{0, 0};
	cv::Rect2f body;
	bool have_body = false;
	std::vector<uint8_t> body_mark;
	std::vector<int> body_stack;
	std::vector<float> body_rim;
	double body_len = 0; // the diver's expected length in the image (her box's larger side), px
	int body_only = 0;   // body-following updates since the last kick
	bool body_len_known = false; // from the init region or the bodies found since

	explicit Impl(const FourierTrackerParams &q) : p(q), det(q.detector) {}

	int frame_w = 0, frame_h = 0;
	cv::Point2f image_centre() const { return {0.5f * (frame_w - 1), 0.5f * (frame_h - 1)}; }

	double distance_from(const FourierDetection &d) const
	{
		if (!(d.amplitude > 0) || !(p.distance.a > 0))
			return -1;
		return p.distance.a * std::pow(d.amplitude, p.distance.b);
	}

	// The motion model (docs/fourier-tracker.md "UKF"): a diver swimming away at
	// forward_speed_m_s from distance Z closes on the image centre by Z / (Z + v dt); the
	// vehicle's motion (the scene's measured shift) and her own smoothed motion against the
	// scene are added.
	Ukf<2, 2>::State motion(const Ukf<2, 2>::State &x, const cv::Point2f &c, const cv::Point2f &u) const
	{
		const double z = dist_m > 0 ? dist_m : p.default_distance_m;
		const double rho = z / (z + p.forward_speed_m_s / p.detector.fps);
		return Ukf<2, 2>::State(c.x + (x(0) - c.x) * rho + u.x, c.y + (x(1) - c.y) * rho + u.y);
	}

	Ukf<2, 2>::StateCov process_noise(const Ukf<2, 2>::State &x, const cv::Point2f &c) const
	{
		Eigen::Vector2d r(x(0) - c.x, x(1) - c.y);
		const double rn = r.norm();
		r = rn > 1 ? Eigen::Vector2d(r / rn) : Eigen::Vector2d(1, 0);
		Ukf<2, 2>::StateCov Q = Ukf<2, 2>::StateCov::Zero();
		Q(0, 0) = p.process_lateral_px * p.process_lateral_px;
		Q(1, 1) = p.process_vertical_px * p.process_vertical_px;
		Q += p.process_forward_px * p.process_forward_px * r * r.transpose();
		return Q;
	}

	Ukf<2, 2>::MeasCov meas_noise(const FourierDetection &d) const
	{
		const double s = p.measurement_boxes / std::sqrt(std::max(0.05, d.score));
		Ukf<2, 2>::MeasCov R = Ukf<2, 2>::MeasCov::Zero();
		R(0, 0) = std::pow(s * p.detector.box_w_px, 2);
		R(1, 1) = std::pow(s * p.detector.box_h_px, 2);
		return R;
	}

	cv::Point2f body_offset() const
	{
		// Fins to body: the diver swims head first, so her body lies ahead of the fins along
		// her motion against the scene, body_lead_s seconds of it (half her length over her
		// speed, which makes it independent of distance and focal length).
		const float lead = float(p.body_lead_s * p.detector.fps);
		cv::Point2f m(v_rel.x * lead, v_rel.y * lead);
		const float cap = float(p.max_body_offset_boxes);
		m.x = std::clamp(m.x, -cap * p.detector.box_w_px, cap * p.detector.box_w_px);
		m.y = std::clamp(m.y, -cap * p.detector.box_h_px, cap * p.detector.box_h_px);
		const float w = p.init_offset_s > 0 ? float(std::exp(-since_acquire / (p.init_offset_s * p.detector.fps))) : 0.f;
		return offset0 * w + m * (1 - w);
	}

	// The diver's extent around the kicking region `kick` (px): the luminance cells connected
	// to it (8-neighbours) that differ from the water's level by more than the threshold, inside
	// a window of her expected length around it (docs/fourier-tracker.md "The body").  The
	// water's level is a blend of the medians of the window's four sides, its spread the rim's
	// median deviation from that.  false when nothing stands out, or when what does reaches the
	// window's rim or is far longer than she is (the floor, a lane line: not her body).
	bool find_body(const cv::Rect2f &kick, cv::Rect2f &out)
	{
		cv::Point org;
		cv::Size cs;
		const cv::Mat L = det.cell_luminance(org, cs);
		if (L.empty())
			return false;
		// The window: the kicking region's centre +- the diver's expected length (her whole body
		// lies within it wherever the fins are), at least body_window_boxes beyond the region.
		const double ex = std::max(p.body_window_boxes * p.detector.box_w_px, body_len - kick.width / 2),
		             ey = std::max(p.body_window_boxes * p.detector.box_h_px, body_len - kick.height / 2);
		const int x0 = std::max(0, int(std::floor((kick.x - ex - org.x) / cs.width)));
		const int y0 = std::max(0, int(std::floor((kick.y - ey - org.y) / cs.height)));
		const int x1 = std::min(L.cols - 1, int(std::ceil((kick.x + kick.width + ex - org.x) / cs.width)) - 1);
		const int y1 = std::min(L.rows - 1, int(std::ceil((kick.y + kick.height + ey - org.y) / cs.height)) - 1);
		const int ww = x1 - x0 + 1, wh = y1 - y0 + 1;
		if (ww < 4 || wh < 4)
			return false;
		// The water's level: a blend of the rim's four sides' medians (the light falls off with
		// depth and toward the view's edges, so one level would call half the window foreground).
		body_rim.clear();
		auto side_median = [&](int xa, int ya, int dx, int dy, int n) {
			const size_t b = body_rim.size();
			for (int i = 0; i < n; ++i)
				body_rim.push_back(L.at<float>(ya + i * dy, xa + i * dx));
			std::nth_element(body_rim.begin() + b, body_rim.begin() + b + n / 2, body_rim.end());
			return body_rim[b + n / 2];
		};
		const float top = side_median(x0, y0, 1, 0, ww), bottom = side_median(x0, y1, 1, 0, ww);
		const float left = side_median(x0, y0, 0, 1, wh), right = side_median(x1, y0, 0, 1, wh);
		auto level = [&](int x, int y) {
			const float u = float(x - x0) / float(ww - 1), v = float(y - y0) / float(wh - 1);
			return 0.5f * (top * (1 - v) + bottom * v + left * (1 - u) + right * u);
		};
		body_rim.clear();
		for (int x = x0; x <= x1; ++x) {
			body_rim.push_back(std::abs(L.at<float>(y0, x) - level(x, y0)));
			body_rim.push_back(std::abs(L.at<float>(y1, x) - level(x, y1)));
		}
		for (int y = y0 + 1; y < y1; ++y) {
			body_rim.push_back(std::abs(L.at<float>(y, x0) - level(x0, y)));
			body_rim.push_back(std::abs(L.at<float>(y, x1) - level(x1, y)));
		}
		const size_t mid = body_rim.size() / 2;
		std::nth_element(body_rim.begin(), body_rim.begin() + mid, body_rim.end());
		const float thr = float(std::max(p.body_contrast, p.body_contrast_mads * 1.4826 * body_rim[mid]));
		auto fg = [&](int x, int y) { return std::abs(L.at<float>(y, x) - level(x, y)) > thr; };
		body_mark.assign(size_t(ww) * wh, 0);
		body_stack.clear();
		// Seeds: the foreground cells whose centre lies in the kicking region.
		for (int y = y0; y <= y1; ++y)
			for (int x = x0; x <= x1; ++x) {
				const float cx = org.x + (x + 0.5f) * cs.width, cy = org.y + (y + 0.5f) * cs.height;
				if (cx >= kick.x && cx < kick.x + kick.width && cy >= kick.y && cy < kick.y + kick.height &&
				    fg(x, y)) {
					body_mark[size_t(y - y0) * ww + (x - x0)] = 1;
					body_stack.push_back(y * L.cols + x);
				}
			}
		if (body_stack.empty())
			return false;
		int bx0 = x1, bx1 = x0, by0 = y1, by1 = y0, count = 0;
		while (!body_stack.empty()) {
			const int c = body_stack.back();
			body_stack.pop_back();
			const int x = c % L.cols, y = c / L.cols;
			++count;
			bx0 = std::min(bx0, x);
			bx1 = std::max(bx1, x);
			by0 = std::min(by0, y);
			by1 = std::max(by1, y);
			for (int j = std::max(y0, y - 1); j <= std::min(y1, y + 1); ++j)
				for (int i = std::max(x0, x - 1); i <= std::min(x1, x + 1); ++i) {
					uint8_t &mk = body_mark[size_t(j - y0) * ww + (i - x0)];
					if (!mk && fg(i, j)) {
						mk = 1;
						body_stack.push_back(j * L.cols + i);
					}
				}
		}
		const double bw = (bx1 - bx0 + 1) * cs.width, bh = (by1 - by0 + 1) * cs.height;
		// The window holds her whole body wherever the fins are: what reaches its rim runs on
		// beyond her (the floor, a lane line she swims over), or she is cut by the frame's edge.
		const bool rim = bx0 == x0 || bx1 == x1 || by0 == y0 || by1 == y1;
		if (count < 3 || rim || (body_len_known && std::max(bw, bh) > p.body_max_growth * body_len))
			return false;
		out = cv::Rect2f(float(org.x + bx0 * cs.width), float(org.y + by0 * cs.height),
		                 float((bx1 - bx0 + 1) * cs.width), float((by1 - by0 + 1) * cs.height));
		return true;
	}

	// The seed of the body check at acquisition, for a kick centred at c: the boxes around it
	// (a group's whole box may also hold what its weaker boxes lit up, the floor below her; for
	// the offset, once tracking, the group's box is the better seed: her legs).
	cv::Rect2f kick_seed(const cv::Point2f &c) const
	{
		const float w = float(p.detector.box_w_px), h = float(p.detector.box_h_px);
		return {c.x - w, c.y - h, 2 * w, 2 * h};
	}

	void acquire(const std::vector<FourierDetection> &ds)
	{
		// Thesis §4.2.3: start at the trajectory with the highest low-frequency amplitude, near
		// the prior when there is one: the init region, or where the diver was lost (that search
		// region grows by reacquire_growth_boxes a second; after reacquire_anywhere_s anywhere).
		const FourierDetection *best = nullptr;
		const bool anywhere = !have_prior ||
		                      (lost_frames > 0 && p.reacquire_anywhere_s >= 0 &&
		                       lost_frames > p.reacquire_anywhere_s * p.detector.fps);
		const double grow = lost_frames * p.reacquire_growth_boxes / p.detector.fps;
		const cv::Point2f pc(prior.x + prior.width / 2, prior.y + prior.height / 2);
		double best_key = 0;
		cv::Rect2f b;
		for (const FourierDetection &d : ds) {
			// Away from the init region, a kick without a compact body beside it is the floor, a
			// lane line or the glare (near the region, the caller has said she is there).
			if (p.body_extent && p.body_required && (anywhere || lost_frames > 0) && !find_body(kick_seed(d.centre), b))
				continue;
			double key = d.amplitude;
			if (!anywhere) {
				const double gxp = prior.width / 2 + (p.prior_boxes + grow) * p.detector.box_w_px,
				             gyp = prior.height / 2 + (p.prior_boxes + grow) * p.detector.box_h_px;
				const double ex = std::abs(d.centre.x - pc.x) / gxp, ey = std::abs(d.centre.y - pc.y) / gyp;
				if (ex > 1 || ey > 1)
					continue;
				key = d.score / (1 + ex * ex + ey * ey); // near and diver-like, not the loudest
			}
			if (!best || key > best_key) {
				best = &d;
				best_key = key;
			}
		}
		if (!best)
			return;
		Ukf<2, 2>::StateCov P0 = meas_noise(*best);
		ukf.init(Ukf<2, 2>::State(best->centre.x, best->centre.y), P0);
		if (lost_frames == 0 && have_prior) // the init region: learn where the body is
			offset0 = pc - best->centre;
		else
			offset0 = body_offset();
		since_acquire = 0;
		tracking = true;
		have_prior = false;
		lost_frames = 0;
		prior_report = false;
		coast = 0;
		since_update = 0;
		scene_pos = cv::Point2f(float(best->centre.x - gx), float(best->centre.y - gy));
		confidence = best->score;
		box = best->box;
		if (dist_m <= 0)
			dist_m = distance_from(*best);
	}

	TrackResult result() const
	{
		TrackResult r;
		r.centre = last;
		r.box = box;
		if (prior_report) {
			r.confidence = confidence;
			r.found = confidence > p.min_confidence;
			return r;
		}
		r.confidence = tracking ? confidence : 0;
		r.found = tracking && confidence > p.min_confidence;
		return r;
	}

	// The body-following update (body_extent, no kick in the gate): her body found around where
	// the filter predicts it (the last body box, moved with the prediction) gives a measurement of
	// the fins' position, body centre - offset, with body_follow_boxes s.d.  false (nothing done)
	// without a body so far, after body_follow_s of such updates without a kick, or when the body
	// is not found.
	template <class H> bool follow_body(const H &h)
	{
		if (!p.body_extent || !have_body || !(p.body_follow_s > 0) ||
		    since_update >= p.body_follow_s * p.detector.fps) // frames since the last kick
			return false;
		const cv::Point2f c(float(ukf.mean()(0)) + body_off.x, float(ukf.mean()(1)) + body_off.y);
		const cv::Rect2f seed(c.x - body.width / 4, c.y - body.height / 4, body.width / 2, body.height / 2);
		cv::Rect2f b;
		if (!find_body(seed, b))
			return false;
		const cv::Point2f bc(b.x + b.width / 2, b.y + b.height / 2);
		Ukf<2, 2>::MeasCov R = Ukf<2, 2>::MeasCov::Zero();
		R(0, 0) = std::pow(p.body_follow_boxes * p.detector.box_w_px, 2);
		R(1, 1) = std::pow(p.body_follow_boxes * p.detector.box_h_px, 2);
		if (ukf.update(h, Ukf<2, 2>::Meas(bc.x - body_off.x, bc.y - body_off.y), R) != 0)
			return false;
		++body_only;
		body = b;
		confidence = std::max(confidence * 0.98, p.min_confidence + 0.05);
		return true;
	}

	void lose()
	{
		have_body = false;
		body_only = 0;
		tracking = false;
		have_prior = true;
		lost_frames = 1;
		prior = cv::Rect2f(float(ukf.mean()(0)) - box.width / 2, float(ukf.mean()(1)) - box.height / 2,
		                   box.width, box.height);
	}

	TrackResult track(const cv::Mat &bgr)
	{
		if (!ready || det.process(bgr) < 0) {
			TrackResult r = result();
			r.found = false;
			return r;
		}
		if (bgr.cols != frame_w || bgr.rows != frame_h) {
			// Another frame size restarts the detector's history; the init region belonged to the
			// old geometry, so it is neither reported nor used as a prior any more.
			prior_report = false;
			if (lost_frames == 0)
				have_prior = false;
			// ... and so does the body: its box, offset and length are in the old pixels.
			have_body = false;
			body_only = 0;
			body_len_known = false;
		}
		frame_w = bgr.cols;
		frame_h = bgr.rows;
		const cv::Point2f sh = det.last_shift_px();
		gx += sh.x;
		gy += sh.y;
		const std::vector<FourierDetection> &ds = det.detections();
		bool kicked = false; // the filter was updated with a kick this frame
		auto h = [](const Ukf<2, 2>::State &x) { return x; };
		if (!tracking) {
			if (have_prior) { // the init region or the lost diver's last place moves with the scene
				if (lost_frames > 0) {
					prior.x += sh.x;
					prior.y += sh.y;
					++lost_frames;
				}
			}
			acquire(ds);
			kicked = tracking;
			if (!tracking && prior_report) {
				// Warm-up: the region given to init() is the diver until the detector has a
				// window's worth of frames (it cannot see anything before); then it fades.
				const uint64_t warm = uint64_t(det.params().warmup_frames > 0 ? det.params().warmup_frames
				                                                              : det.params().run_length);
				if (det.frames() >= warm)
					confidence *= 0.85;
				return result();
			}
		} else {
			const cv::Point2f c = image_centre();
			const Ukf<2, 2>::State m = ukf.mean();
			const float pv = float(p.predict_with_velocity);
			const cv::Point2f u(sh.x + pv * v_rel.x, sh.y + pv * v_rel.y);
			auto f = [&](const Ukf<2, 2>::State &x) { return motion(x, c, u); };
			if (ukf.predict(f, process_noise(m, c)) < 0) {
				lose();
				return result();
			}
			++since_update;
			++since_acquire;
			const FourierDetection *best = nullptr;
			double best_d2 = p.gate_mahalanobis * p.gate_mahalanobis;
			for (const FourierDetection &d : ds) {
				Ukf<2, 2>::Meas zhat;
				Ukf<2, 2>::MeasCov S;
				Ukf<2, 2>::Cross Pxz;
				if (ukf.predict_measurement(h, meas_noise(d), zhat, S, Pxz) < 0)
					continue;
				const Ukf<2, 2>::Meas nu(d.centre.x - zhat(0), d.centre.y - zhat(1));
				const double d2 = nu.dot(S.ldlt().solve(nu));
				if (d2 < best_d2) {
					best_d2 = d2;
					best = &d;
				}
			}
			if (best && ukf.update(h, Ukf<2, 2>::Meas(best->centre.x, best->centre.y),
			                       meas_noise(*best)) == 0) {
				coast = 0;
				confidence = best->score;
				box = best->box;
				const double dm = distance_from(*best);
				if (dm > 0)
					dist_m = dist_m > 0 ? 0.7 * dist_m + 0.3 * dm : dm;
				// Her motion against the scene since the last update, smoothed.
				const cv::Point2f sp(float(ukf.mean()(0) - gx), float(ukf.mean()(1) - gy));
				const cv::Point2f vi = (sp - scene_pos) * (1.0f / float(std::max(1, since_update)));
				const float a = float(p.velocity_smoothing);
				v_rel = v_rel * (1 - a) + vi * a;
				scene_pos = sp;
				since_update = 0;
				body_only = 0;
				kicked = true;
			} else if (follow_body(h)) {
				// No kick this frame, but her body is where the filter expects it: a weak update
				// from it keeps the track on her through a missed kick (body_follow_s at most).
			} else if (++coast > p.coast_frames) {
				lose();
			} else {
				confidence *= 0.85;
			}
		}
		if (tracking && p.body_extent) {
			const cv::Point2f fins(float(ukf.mean()(0)), float(ukf.mean()(1)));
			box.x = fins.x - box.width / 2;
			box.y = fins.y - box.height / 2;
			cv::Rect2f b;
			if (kicked && find_body(box, b)) {
				const cv::Point2f o(b.x + b.width / 2 - fins.x, b.y + b.height / 2 - fins.y);
				const float a = have_body ? float(p.body_smoothing) : 1.f;
				body_off = body_off * (1 - a) + o * a;
				body = b;
				body_len = body_len_known ? body_len + 0.1 * (std::max(b.width, b.height) - body_len)
				                          : std::max(b.width, b.height);
				body_len_known = true;
				have_body = true;
			}
			if (have_body) {
				last = fins + body_off;
				last.x = std::clamp(last.x, 0.f, float(frame_w - 1));
				last.y = std::clamp(last.y, 0.f, float(frame_h - 1));
				TrackResult r = result();
				r.box = cv::Rect2f(last.x - body.width / 2, last.y - body.height / 2, body.width, body.height);
				return r;
			}
		}
		if (tracking) {
			const cv::Point2f fins(float(ukf.mean()(0)), float(ukf.mean()(1)));
			const cv::Point2f off = body_offset();
			last = fins + off;
			last.x = std::clamp(last.x, 0.f, float(frame_w - 1));
			last.y = std::clamp(last.y, 0.f, float(frame_h - 1));
			box.x = fins.x - box.width / 2; // the kicking region, on the estimate
			box.y = fins.y - box.height / 2;
			// Reported: that region grown toward the body, centred on the reported centre.
			const float w = box.width + 2 * std::abs(off.x), hh = box.height + 2 * std::abs(off.y);
			TrackResult r = result();
			r.box = cv::Rect2f(last.x - w / 2, last.y - hh / 2, w, hh);
			return r;
		}
		return result();
	}
};

FourierTracker::FourierTracker(const FourierTrackerParams &p) : impl_(std::make_unique<Impl>(p)) {}
FourierTracker::~FourierTracker() = default;

bool FourierTracker::init(const cv::Mat &bgr, const cv::Rect &region, std::string &err)
{
	Impl &m = *impl_;
	if (!tracker_frame_ok(bgr, err))
		return false;
	const FourierParams &dp = m.det.params();
	if (bgr.cols < 3 * dp.box_w_px || bgr.rows < 3 * dp.box_h_px) {
		err = "frame " + std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) +
		      " is smaller than 3 x 3 boxes of " + std::to_string(dp.box_w_px) + "x" + std::to_string(dp.box_h_px);
		return false;
	}
	const bool empty = region.width <= 0 || region.height <= 0;
	if (!empty && (region & cv::Rect(0, 0, bgr.cols, bgr.rows)) != region) {
		err = "region is not inside the frame";
		return false;
	}
	m.det.reset();
	m.tracking = false;
	m.have_prior = !empty;
	m.prior = cv::Rect2f(region);
	m.lost_frames = 0;
	m.prior_report = !empty && m.p.prior_confidence > 0;
	m.confidence = empty ? 0 : m.p.prior_confidence;
	m.dist_m = -1;
	m.coast = 0;
	m.v_rel = m.scene_pos = m.offset0 = cv::Point2f(0, 0);
	m.gx = m.gy = 0;
	m.since_update = m.since_acquire = 0;
	m.body_off = cv::Point2f(0, 0);
	m.have_body = false;
	m.body_only = 0;
	// Without a region her size is unknown (the window's rim alone then bounds her body).
	m.body_len = empty ? 4.0 * dp.box_w_px : std::max(region.width, region.height);
	m.body_len_known = !empty;
	m.last = empty ? cv::Point2f(0.5f * (bgr.cols - 1), 0.5f * (bgr.rows - 1))
	               : cv::Point2f(region.x + region.width / 2.0f, region.y + region.height / 2.0f);
	m.box = empty ? cv::Rect2f() : cv::Rect2f(region);
	m.ready = true;
	m.frame_w = bgr.cols;
	m.frame_h = bgr.rows;
	m.det.process(bgr);
	return true;
}

TrackResult FourierTracker::track(const cv::Mat &bgr) { return impl_->track(bgr); }
const std::vector<FourierDetection> &FourierTracker::detections() const { return impl_->det.detections(); }
double FourierTracker::distance_m() const { return impl_->dist_m; }
double FourierTracker::position_variance_px2() const { return impl_->ukf.cov().trace(); }
int FourierTracker::ukf_iterations() const { return impl_->tracking ? impl_->ukf.iterations() : 0; }
const FourierDetector &FourierTracker::detector() const { return impl_->det; }

} // namespace db::vision
