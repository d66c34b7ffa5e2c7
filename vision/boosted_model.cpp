// SPDX-License-Identifier: Apache-2.0
//
// Cell image, weak trackers, model file and type report (boosted_model.h).
#include "boosted_model.h"
#include "text_parse.h"

#include <algorithm>
#include <cairo.h>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace db::vision {

namespace {

constexpr const char *kMagic = "divebuddy-boost";
constexpr int kVersion = 1;
const char kChannelName[3] = {'r', 'g', 'b'};

} // namespace

int boost_cell_px(int width, int cells_across)
{
	if (cells_across <= 0)
		return 1;
	return std::max(1, width / cells_across);
}

namespace {

// The c rows of band y summed into acc (n = cols * c * 3 column sums, B G R interleaved as in
// the frame).  Contiguous adds in chunks of 16 the compiler vectorises; Acc is uint16_t when
// c * c * 255 fits (c <= 16), which halves the traffic.
template <class Acc>
void band_sums(const cv::Mat &bgr, int y, int c, int n, Acc *__restrict acc)
{
	constexpr int kLanes = 16;
	const int nv = n / kLanes * kLanes;
	const uint8_t *__restrict src = bgr.ptr<uint8_t>(y * c);
	for (int i = 0; i < n; ++i)
		acc[i] = Acc(src[i]);
	for (int r = 1; r < c; ++r) {
		src = bgr.ptr<uint8_t>(y * c + r);
		for (int i = 0; i < nv; i += kLanes)
			for (int j = 0; j < kLanes; ++j)
				acc[i + j] = Acc(acc[i + j] + src[i + j]);
		for (int i = nv; i < n; ++i)
			acc[i] = Acc(acc[i] + src[i]);
	}
}

// Each cell's c column sums -> its chromaticity (fixed point) in row Y of the padded planes.
template <class Acc>
// 64-bit cell sums: a cell of side c sums to c * c * 765, past 32 bits from c = 2370 (a coarse
// grid on a very large frame).
void band_cells(const Acc *__restrict acc, int cols, int c, uint64_t dark, int32_t *r, int32_t *g,
                int32_t *b)
{
	const int32_t third = int32_t(kBoostOne / 3);
	for (int x = 0; x < cols; ++x) {
		uint64_t sb = 0, sg = 0, sr = 0;
		const Acc *p = acc + x * c * 3;
		for (int j = 0; j < c; ++j, p += 3) {
			sb += p[0];
			sg += p[1];
			sr += p[2];
		}
		const uint64_t sum = sb + sg + sr;
		if (sum == 0 || sum < dark) {
			r[x] = g[x] = b[x] = third;
		} else {
			const float k = float(kBoostOne) / float(sum);
			r[x] = int32_t(float(sr) * k + 0.5f);
			g[x] = int32_t(float(sg) * k + 0.5f);
			b[x] = int32_t(float(sb) * k + 0.5f);
		}
	}
}

} // namespace

void boost_cell_image(const cv::Mat &bgr, int cells_across, int min_sum, CellImage &out)
{
	const int c = boost_cell_px(bgr.cols, cells_across);
	const int cols = bgr.cols / c, rows = bgr.rows / c;
	out.cell_px = c;
	out.cols = cols;
	out.rows = rows;
	const int P = kBoostPad, W = cols + 2 * P, H = rows + 2 * P;
	for (int k = 0; k < 3; ++k) {
		out.chroma[k].create(H, W, CV_32S);
		out.integral[k].create(H + 1, W + 1, CV_32S);
	}
	if (cols < 1 || rows < 1)
		return;
	// One pass over the frame, band by band of c rows: 16-bit column sums (exact), then per
	// cell the sums of its c columns and the normalisation, once per cell, written straight
	// into the padded planes.  Measured 2.5x faster than cv::resize(INTER_AREA) + split +
	// three cv::integral on one thread (docs/boosted-tracker.md).
	const int n = cols * c * 3;
	const bool narrow = c <= 16;
	const size_t words = narrow ? size_t(n + 1) / 2 : size_t(n);
	if (out.scratch.size() < words)
		out.scratch.resize(words);
	// Compared with the cell's total, so min_sum is the mean R+G+B of its pixels.
	const uint64_t dark = uint64_t(std::max(0, min_sum)) * uint64_t(c) * uint64_t(c);
	for (int y = 0; y < rows; ++y) {
		int32_t *pr = out.chroma[0].ptr<int32_t>(y + P) + P;
		int32_t *pg = out.chroma[1].ptr<int32_t>(y + P) + P;
		int32_t *pb = out.chroma[2].ptr<int32_t>(y + P) + P;
		if (narrow) {
			uint16_t *acc = reinterpret_cast<uint16_t *>(out.scratch.data());
			band_sums(bgr, y, c, n, acc);
			band_cells(acc, cols, c, dark, pr, pg, pb);
		} else {
			band_sums(bgr, y, c, n, out.scratch.data());
			band_cells(out.scratch.data(), cols, c, dark, pr, pg, pb);
		}
	}
	// Pad by replicating the border, then integrate (uint32, wrapping; see the header).
	for (int k = 0; k < 3; ++k) {
		cv::Mat &C = out.chroma[k];
		for (int Y = P; Y < P + rows; ++Y) {
			int32_t *d = C.ptr<int32_t>(Y);
			std::fill(d, d + P, d[P]);
			std::fill(d + P + cols, d + W, d[P + cols - 1]);
		}
		for (int Y = 0; Y < P; ++Y) {
			std::copy_n(C.ptr<int32_t>(P), W, C.ptr<int32_t>(Y));
			std::copy_n(C.ptr<int32_t>(P + rows - 1), W, C.ptr<int32_t>(P + rows + Y));
		}
		cv::Mat &I = out.integral[k];
		std::fill_n(I.ptr<int32_t>(0), W + 1, 0);
		for (int Y = 0; Y < H; ++Y) {
			const uint32_t *src = reinterpret_cast<const uint32_t *>(C.ptr<int32_t>(Y));
			const uint32_t *i0 = reinterpret_cast<const uint32_t *>(I.ptr<int32_t>(Y));
			uint32_t *i1 = reinterpret_cast<uint32_t *>(I.ptr<int32_t>(Y + 1));
			uint32_t run = 0;
			i1[0] = 0;
			for (int X = 0; X < W; ++X) {
				run += src[X];
				i1[X + 1] = i0[X + 1] + run;
			}
		}
	}
}

float boost_cell_value(const CellImage &ci, int ch, int x, int y)
{
	return float(ci.chroma[ch].at<int32_t>(y + kBoostPad, x + kBoostPad)) / float(kBoostOne);
}

float boost_block_mean(const CellImage &ci, int ch, int x, int y, int n)
{
	return float(double(boost_block_sum(ci, ch, x, y, n)) / (double(n * n) * kBoostOne));
}

double BoostModel::total_alpha() const
{
	double s = 0;
	for (const auto &w : weak)
		s += w.alpha;
	return s;
}

int boost_weak_output(const WeakTracker &w, const CellImage &ci, int x, int y)
{
	bool pass = true;
	for (int k = 0; k < w.blocks() && pass; ++k) {
		const WeakBlock &b = w.b[size_t(k)];
		pass = b.test(boost_block_mean(ci, b.ch, x + b.dx, y + b.dy, b.n));
	}
	return pass ? w.sign : -w.sign;
}

double boost_margin(const BoostModel &m, const CellImage &ci, int x, int y)
{
	double s = 0, a = 0;
	for (const auto &w : m.weak) {
		s += w.alpha * boost_weak_output(w, ci, x, y);
		a += w.alpha;
	}
	return a > 0 ? s / a : 0;
}

bool boost_weak_valid(const WeakTracker &w, std::string &why, bool allow_zero_alpha)
{
	if (w.type < 1 || w.type > 4) {
		why = "type must be 1..4";
		return false;
	}
	const bool oriented = w.type == 2 || w.type == 3;
	if (oriented ? (w.variant != 'h' && w.variant != 'v') : w.variant != '-') {
		why = oriented ? "variant of types 2 and 3 must be h or v" : "variant of types 1 and 4 must be -";
		return false;
	}
	if (w.sign != 1 && w.sign != -1) {
		why = "sign must be + or -";
		return false;
	}
	if (!std::isfinite(w.alpha) || w.alpha < 0 || (!allow_zero_alpha && w.alpha == 0)) {
		why = "alpha must be a finite number > 0";
		return false;
	}
	for (int k = 0; k < w.blocks(); ++k) {
		const WeakBlock &b = w.b[size_t(k)];
		if (b.ch > 2) {
			why = "channel must be r, g or b";
			return false;
		}
		if (b.n < 1 || b.n > kBoostMaxBlockCells) {
			why = "block side n must be 1.." + std::to_string(kBoostMaxBlockCells);
			return false;
		}
		if (b.dx < -kBoostMaxReach || b.dy < -kBoostMaxReach || b.dx + b.n > kBoostMaxReach ||
		    b.dy + b.n > kBoostMaxReach) {
			why = "block reaches further than " + std::to_string(kBoostMaxReach) + " cells";
			return false;
		}
		if (!std::isfinite(b.thr) || b.thr < 0 || b.thr > 1) {
			why = "threshold must be in [0, 1]";
			return false;
		}
	}
	return true;
}

std::string boost_model_format(const BoostModel &m)
{
	std::ostringstream o;
	char buf[128];
	o << kMagic << ' ' << kVersion << '\n';
	o << "# The boosted spatio-chromatic tracker's model (vision/boosted_model.h,\n"
	     "# docs/boosted-tracker.md).  One weak tracker a line:\n"
	     "#   weak TYPE VARIANT SIGN ALPHA  then TYPE blocks ch,dx,dy,n,op,threshold\n"
	     "# (cells relative to the evaluated cell; op >= or <; normalised r, g or b).\n";
	o << "object " << m.object << '\n';
	o << "cells_across " << m.cells_across << '\n';
	o << "min_sum " << m.min_sum << '\n';
	for (const auto &kv : m.info)
		o << kv.first << ' ' << kv.second << '\n';
	o << "weak_trackers " << m.weak.size() << '\n';
	for (const auto &w : m.weak) {
		std::snprintf(buf, sizeof buf, "weak %d %c %c %.17g", w.type, w.variant,
			      w.sign > 0 ? '+' : '-', w.alpha);
		o << buf;
		for (int k = 0; k < w.blocks(); ++k) {
			const WeakBlock &b = w.b[size_t(k)];
			std::snprintf(buf, sizeof buf, " %c,%d,%d,%d,%s,%.9g", kChannelName[b.ch], b.dx,
				      b.dy, b.n, b.above ? ">=" : "<", double(b.thr));
			o << buf;
		}
		o << '\n';
	}
	return o.str();
}

int boost_model_save(const BoostModel &m, const std::string &path, std::string &err)
{
	std::ofstream f(path, std::ios::binary | std::ios::trunc);
	if (!f) {
		err = path + ": cannot create the model file";
		return -EIO;
	}
	f << boost_model_format(m);
	f.close();
	if (!f) {
		err = path + ": write failed";
		return -EIO;
	}
	return 0;
}

namespace {

bool parse_int(const std::string &s, long lo, long hi, long &out)
{
	if (s.empty())
		return false;
	char *end = nullptr;
	errno = 0;
	const long v = std::strtol(s.c_str(), &end, 10);
	if (errno || *end || v < lo || v > hi)
		return false;
	out = v;
	return true;
}

bool parse_block(const std::string &tok, WeakBlock &b, std::string &why)
{
	const auto f = text_split(tok, ',');
	if (f.size() != 6) {
		why = "block '" + tok + "' must be ch,dx,dy,n,op,threshold";
		return false;
	}
	if (f[0] == "r")
		b.ch = 0;
	else if (f[0] == "g")
		b.ch = 1;
	else if (f[0] == "b")
		b.ch = 2;
	else {
		why = "block '" + tok + "': channel must be r, g or b";
		return false;
	}
	long dx, dy, n;
	if (!parse_int(f[1], -kBoostMaxReach, kBoostMaxReach, dx) ||
	    !parse_int(f[2], -kBoostMaxReach, kBoostMaxReach, dy) ||
	    !parse_int(f[3], 1, kBoostMaxBlockCells, n)) {
		why = "block '" + tok + "': dx, dy must be integers within +-" +
		      std::to_string(kBoostMaxReach) + ", n 1.." + std::to_string(kBoostMaxBlockCells);
		return false;
	}
	b.dx = int8_t(dx);
	b.dy = int8_t(dy);
	b.n = uint8_t(n);
	if (f[4] == ">=")
		b.above = true;
	else if (f[4] == "<")
		b.above = false;
	else {
		why = "block '" + tok + "': op must be >= or <";
		return false;
	}
	double t;
	if (!text_number(f[5], t) || t < 0 || t > 1) {
		why = "block '" + tok + "': threshold must be a number in [0, 1]";
		return false;
	}
	b.thr = float(t);
	return true;
}

} // namespace

int boost_model_parse(const std::string &text, const std::string &name, BoostModel &out,
		      std::string &err)
{
	BoostModel m;
	m.object.clear();
	m.cells_across = 0;
	m.min_sum = -1;
	long declared = -1;
	bool have_magic = false;
	std::istringstream in(text);
	std::string raw;
	int lineno = 0;
	auto fail = [&](const std::string &what) {
		err = name + ":" + std::to_string(lineno) + ": " + what;
		return -EINVAL;
	};
	while (std::getline(in, raw)) {
		++lineno;
		const auto hash = raw.find('#');
		std::string line = hash == std::string::npos ? raw : raw.substr(0, hash);
		std::istringstream ls(line);
		std::vector<std::string> tok;
		for (std::string t; ls >> t;)
			tok.push_back(t);
		if (tok.empty())
			continue;
		if (!have_magic) {
			if (tok.size() != 2 || tok[0] != kMagic)
				return fail(std::string("not a boosted-tracker model (expected '") + kMagic +
					    " " + std::to_string(kVersion) + "' as the first line)");
			if (tok[1] != std::to_string(kVersion))
				return fail("model format version " + tok[1] + " is not supported (expected " +
					    std::to_string(kVersion) + ")");
			have_magic = true;
			continue;
		}
		const std::string &key = tok[0];
		if (key == "weak") {
			if (declared < 0)
				return fail("'weak' before 'weak_trackers N'");
			if (tok.size() < 6)
				return fail("expected 'weak TYPE VARIANT SIGN ALPHA BLOCK...'");
			WeakTracker w;
			long type;
			if (!parse_int(tok[1], 1, 4, type))
				return fail("weak tracker type '" + tok[1] + "' must be 1..4");
			w.type = int(type);
			if (tok[2].size() != 1)
				return fail("variant '" + tok[2] + "' must be h, v or -");
			w.variant = tok[2][0];
			if (tok[3] == "+")
				w.sign = 1;
			else if (tok[3] == "-")
				w.sign = -1;
			else
				return fail("sign '" + tok[3] + "' must be + or -");
			// The trainer's alphas are ln((1 - e) / e) with e >= min_error: positive and small.
			// Larger ones would make the model's total infinite and every vote round to 0.
			if (!text_number(tok[4], w.alpha) || !(w.alpha > 0 && w.alpha <= 1000))
				return fail("alpha '" + tok[4] + "' must be a number in (0, 1000]");
			if (tok.size() != size_t(5 + w.type))
				return fail("a type " + tok[1] + " tracker has " + tok[1] + " blocks, found " +
					    std::to_string(tok.size() - 5));
			for (int k = 0; k < w.type; ++k) {
				std::string why;
				if (!parse_block(tok[size_t(5 + k)], w.b[size_t(k)], why))
					return fail(why);
			}
			std::string why;
			if (!boost_weak_valid(w, why))
				return fail(why);
			m.weak.push_back(w);
			continue;
		}
		if (tok.size() != 2)
			return fail("expected 'key value' (found " + std::to_string(tok.size()) + " fields)");
		long v;
		if (key == "object") {
			m.object = tok[1];
		} else if (key == "cells_across") {
			if (!parse_int(tok[1], 4, 4096, v))
				return fail("cells_across must be an integer 4..4096");
			m.cells_across = int(v);
		} else if (key == "min_sum") {
			if (!parse_int(tok[1], 0, 765, v))
				return fail("min_sum must be an integer 0..765");
			m.min_sum = int(v);
		} else if (key == "weak_trackers") {
			if (declared >= 0)
				return fail("weak_trackers given twice");
			if (!parse_int(tok[1], 1, 100000, declared))
				return fail("weak_trackers must be an integer 1..100000");
		} else {
			m.info.emplace_back(key, tok[1]);
		}
	}
	++lineno;
	if (!have_magic)
		return fail("empty file (expected '" + std::string(kMagic) + " 1')");
	if (m.cells_across == 0)
		return fail("missing 'cells_across N'");
	if (m.min_sum < 0)
		return fail("missing 'min_sum N'");
	if (declared < 0)
		return fail("missing 'weak_trackers N'");
	if (long(m.weak.size()) != declared)
		return fail("weak_trackers says " + std::to_string(declared) + " but " +
			    std::to_string(m.weak.size()) + " 'weak' lines follow");
	if (m.object.empty())
		m.object = "target";
	out = std::move(m);
	return 0;
}

int boost_model_load(const std::string &path, BoostModel &out, std::string &err)
{
	std::ifstream f(path, std::ios::binary);
	if (!f) {
		err = path + ": cannot open the model file";
		return -ENOENT;
	}
	std::ostringstream ss;
	ss << f.rdbuf();
	return boost_model_parse(ss.str(), path, out, err);
}

// ---- type report ---------------------------------------------------------------------------------

BoostTypeReport boost_type_report(const BoostModel &m)
{
	BoostTypeReport r;
	const char *labels[6] = {"1", "2.a (h)", "2.b (v)", "3 (h)", "3 (v)", "4"};
	r.rows.resize(6);
	for (int i = 0; i < 6; ++i)
		r.rows[size_t(i)].label = labels[i];
	for (const auto &w : m.weak) {
		int i = 0;
		switch (w.type) {
		case 1: i = 0; break;
		case 2: i = w.variant == 'h' ? 1 : 2; break;
		case 3: i = w.variant == 'h' ? 3 : 4; break;
		default: i = 5; break;
		}
		auto &row = r.rows[size_t(i)];
		++row.count;
		row.alpha += w.alpha;
		for (int k = 0; k < w.blocks(); ++k)
			++row.channel_blocks[w.b[size_t(k)].ch];
		++r.total;
		r.total_alpha += w.alpha;
	}
	return r;
}

std::string boost_type_report_text(const BoostTypeReport &r)
{
	std::ostringstream o;
	char buf[200];
	o << "Weak trackers chosen by AdaBoost, by type (thesis Fig. 9.5):\n";
	o << "  type      count  share   alpha  alpha share   blocks on r   g     b\n";
	for (const auto &row : r.rows) {
		std::snprintf(buf, sizeof buf, "  %-8s %6d %5.1f%% %7.2f %10.1f%%   %9d %5d %5d\n",
			      row.label.c_str(), row.count, r.total ? 100.0 * row.count / r.total : 0.0,
			      row.alpha, r.total_alpha > 0 ? 100.0 * row.alpha / r.total_alpha : 0.0,
			      row.channel_blocks[0], row.channel_blocks[1], row.channel_blocks[2]);
		o << buf;
	}
	std::snprintf(buf, sizeof buf, "  total    %6d        %7.2f\n", r.total, r.total_alpha);
	o << buf;
	return o.str();
}

int boost_type_report_png(const BoostTypeReport &r, const std::string &title,
			  const std::string &path, std::string &err)
{
	const int W = 900, H = 560;
	const double x0 = 80, y0 = 60, x1 = W - 40, y1 = H - 80;
	cairo_surface_t *surf = cairo_image_surface_create(CAIRO_FORMAT_RGB24, W, H);
	cairo_t *cr = cairo_create(surf);
	cairo_set_source_rgb(cr, 1, 1, 1);
	cairo_paint(cr);
	cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
	auto text = [&](double x, double y, const std::string &s, double align, double size) {
		cairo_set_font_size(cr, size);
		cairo_text_extents_t e;
		cairo_text_extents(cr, s.c_str(), &e);
		cairo_move_to(cr, x - align * e.x_advance, y);
		cairo_show_text(cr, s.c_str());
	};
	cairo_set_source_rgb(cr, 0, 0, 0);
	text(W / 2.0, 30, title, 0.5, 16);
	// Percent axis 0..max share (rounded up to 10 %).
	double maxp = 10;
	for (const auto &row : r.rows) {
		maxp = std::max(maxp, r.total ? 100.0 * row.count / r.total : 0.0);
		maxp = std::max(maxp, r.total_alpha > 0 ? 100.0 * row.alpha / r.total_alpha : 0.0);
	}
	maxp = std::ceil(maxp / 10) * 10;
	cairo_set_line_width(cr, 1);
	for (double p = 0; p <= maxp + 1e-9; p += 10) {
		const double y = y1 - (y1 - y0) * p / maxp;
		cairo_set_source_rgb(cr, 0.9, 0.9, 0.9);
		cairo_move_to(cr, x0, y);
		cairo_line_to(cr, x1, y);
		cairo_stroke(cr);
		cairo_set_source_rgb(cr, 0.3, 0.3, 0.3);
		text(x0 - 8, y + 4, std::to_string(int(p)) + " %", 1, 11);
	}
	cairo_set_source_rgb(cr, 0, 0, 0);
	cairo_move_to(cr, x0, y0);
	cairo_line_to(cr, x0, y1);
	cairo_line_to(cr, x1, y1);
	cairo_stroke(cr);
	const double slot = (x1 - x0) / double(r.rows.size());
	const double rgbc[3][3] = {{0.85, 0.2, 0.2}, {0.2, 0.65, 0.25}, {0.2, 0.35, 0.85}};
	for (size_t i = 0; i < r.rows.size(); ++i) {
		const auto &row = r.rows[i];
		const double share = r.total ? 100.0 * row.count / r.total : 0.0;
		const double ashare = r.total_alpha > 0 ? 100.0 * row.alpha / r.total_alpha : 0.0;
		const double bx = x0 + slot * double(i) + slot * 0.15, bw = slot * 0.32;
		// Count share, split by the channels of its blocks (stacked r, g, b).
		const int nb = row.channel_blocks[0] + row.channel_blocks[1] + row.channel_blocks[2];
		double ytop = y1;
		for (int c = 0; c < 3; ++c) {
			const double h = nb ? (y1 - y0) * share / maxp * row.channel_blocks[c] / nb : 0;
			cairo_set_source_rgb(cr, rgbc[c][0], rgbc[c][1], rgbc[c][2]);
			cairo_rectangle(cr, bx, ytop - h, bw, h);
			cairo_fill(cr);
			ytop -= h;
		}
		// Alpha share, grey.
		const double ha = (y1 - y0) * ashare / maxp;
		cairo_set_source_rgb(cr, 0.55, 0.55, 0.55);
		cairo_rectangle(cr, bx + bw + 4, y1 - ha, bw, ha);
		cairo_fill(cr);
		cairo_set_source_rgb(cr, 0, 0, 0);
		char lab[64];
		std::snprintf(lab, sizeof lab, "%.0f%%", share);
		text(bx + bw / 2, ytop - 4, lab, 0.5, 10);
		text(x0 + slot * (double(i) + 0.5), y1 + 18, "type " + row.label, 0.5, 12);
	}
	text(W / 2.0, H - 40, "weak tracker type (thesis \xc2\xa7" "5.2.3)", 0.5, 12);
	// Legend.
	const char *leg[4] = {"count, blocks on r", "g", "b", "share of alpha"};
	const double legc[4][3] = {{0.85, 0.2, 0.2}, {0.2, 0.65, 0.25}, {0.2, 0.35, 0.85}, {0.55, 0.55, 0.55}};
	double lx = x0 + 10;
	for (int k = 0; k < 4; ++k) {
		cairo_set_source_rgb(cr, legc[k][0], legc[k][1], legc[k][2]);
		cairo_rectangle(cr, lx, H - 22, 12, 12);
		cairo_fill(cr);
		cairo_set_source_rgb(cr, 0, 0, 0);
		text(lx + 16, H - 12, leg[k], 0, 11);
		lx += k == 3 ? 0 : (k == 0 ? 140 : 40);
	}
	cairo_set_source_rgb(cr, 0.3, 0.3, 0.3);
	text(14, y0 - 12, "% of weak trackers", 0, 11);
	cairo_destroy(cr);
	const cairo_status_t st = cairo_surface_write_to_png(surf, path.c_str());
	cairo_surface_destroy(surf);
	if (st != CAIRO_STATUS_SUCCESS) {
		err = path + ": " + cairo_status_to_string(st);
		return -EIO;
	}
	return 0;
}

} // namespace db::vision
