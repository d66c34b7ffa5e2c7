// SPDX-License-Identifier: Apache-2.0
// The user study's figures with cairo (vision/study_plots.h, docs/user-study.md).
#include "study_plots.h"
#include "strfmt.h"

#include <algorithm>
#include <cairo/cairo.h>
#include <cerrno>
#include <cmath>
#include <cstdarg>
#include <cstdio>

namespace db::vision {

namespace {

struct Rgb {
	double r, g, b;
};
// Colour-blind-safe (Okabe-Ito).
constexpr Rgb kBlue{0.00, 0.45, 0.70}, kOrange{0.90, 0.62, 0.00}, kGreen{0.00, 0.62, 0.45},
    kVermillion{0.84, 0.37, 0.00}, kGrey{0.55, 0.55, 0.55}, kSky{0.34, 0.71, 0.91},
    kPurple{0.80, 0.47, 0.65};

void colour(cairo_t *cr, Rgb c, double a = 1)
{
	cairo_set_source_rgba(cr, c.r, c.g, c.b, a);
}

// Text at (x, y) baseline; align 0 left, 0.5 centred, 1 right.
void text(cairo_t *cr, double x, double y, const std::string &s, double align = 0, double size = 12)
{
	cairo_set_font_size(cr, size);
	cairo_text_extents_t e;
	cairo_text_extents(cr, s.c_str(), &e);
	cairo_move_to(cr, x - align * e.x_advance, y);
	cairo_show_text(cr, s.c_str());
}

void text_vertical(cairo_t *cr, double x, double y, const std::string &s, double size = 12)
{
	cairo_save(cr);
	cairo_set_font_size(cr, size);
	cairo_text_extents_t e;
	cairo_text_extents(cr, s.c_str(), &e);
	cairo_move_to(cr, x, y + e.x_advance / 2);
	cairo_rotate(cr, -M_PI / 2);
	cairo_show_text(cr, s.c_str());
	cairo_restore(cr);
}

double nice_step(double range, int ticks)
{
	if (!(range > 0))
		return 1;
	const double raw = range / ticks, mag = std::pow(10, std::floor(std::log10(raw)));
	for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
		if (raw <= m * mag)
			return m * mag;
	return 10 * mag;
}

// A canvas and one plot frame, values mapped to pixels.
struct Plot {
	cairo_surface_t *surf = nullptr;
	cairo_t *cr = nullptr;
	double x0 = 80, x1 = kStudyPlotWidth - 30, y0 = 60, y1 = kStudyPlotHeight - 80; // frame, px
	double xmin = 0, xmax = 1, ymin = 0, ymax = 1;
	bool xlog = false;

	Plot()
	{
		surf = cairo_image_surface_create(CAIRO_FORMAT_RGB24, kStudyPlotWidth,
						  kStudyPlotHeight);
		cr = cairo_create(surf);
		cairo_set_source_rgb(cr, 1, 1, 1);
		cairo_paint(cr);
		cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL,
				       CAIRO_FONT_WEIGHT_NORMAL);
	}
	~Plot()
	{
		cairo_destroy(cr);
		cairo_surface_destroy(surf);
	}
	Plot(const Plot &) = delete;
	Plot &operator=(const Plot &) = delete;

	double X(double v) const
	{
		if (xlog)
			return x0 + (std::log10(v) - std::log10(xmin)) /
					(std::log10(xmax) - std::log10(xmin)) * (x1 - x0);
		return x0 + (v - xmin) / (xmax - xmin) * (x1 - x0);
	}
	double Y(double v) const { return y1 - (v - ymin) / (ymax - ymin) * (y1 - y0); }

	void title(const std::string &t, const std::string &sub = "")
	{
		cairo_set_source_rgb(cr, 0, 0, 0);
		text(cr, x0, 24, t, 0, 15);
		if (!sub.empty()) {
			cairo_set_source_rgb(cr, 0.3, 0.3, 0.3);
			text(cr, x0, 42, sub, 0, 11);
		}
	}
	// Horizontal grid and y ticks every step (format f), the frame, the y label.
	void y_axis(double step, const char *f, const std::string &label, double tick_max = NAN)
	{
		cairo_set_line_width(cr, 1);
		const double top = std::isnan(tick_max) ? ymax : tick_max;
		for (double v = ymin; v <= top + 1e-9 * (ymax - ymin); v += step) {
			cairo_set_source_rgb(cr, 0.9, 0.9, 0.9);
			cairo_move_to(cr, x0, Y(v));
			cairo_line_to(cr, x1, Y(v));
			cairo_stroke(cr);
			cairo_set_source_rgb(cr, 0, 0, 0);
			text(cr, x0 - 6, Y(v) + 4, strfmt(f, v), 1);
		}
		text_vertical(cr, x0 - 50, (y0 + y1) / 2, label);
	}
	void frame()
	{
		cairo_set_source_rgb(cr, 0, 0, 0);
		cairo_set_line_width(cr, 1);
		cairo_rectangle(cr, x0, y0, x1 - x0, y1 - y0);
		cairo_stroke(cr);
	}
	void x_label(const std::string &label)
	{
		cairo_set_source_rgb(cr, 0, 0, 0);
		text(cr, (x0 + x1) / 2, y1 + 44, label, 0.5);
	}
	// Legend box at the frame's top right: filled squares (or a line when dashed >= 0).
	struct Key {
		std::string label;
		Rgb c;
		int kind = 0; // 0 square, 1 line, 2 dashed line, 3 dot, 4 ring
	};
	void legend(const std::vector<Key> &keys, bool left = false)
	{
		cairo_set_font_size(cr, 12);
		double w = 0;
		for (const Key &k : keys) {
			cairo_text_extents_t e;
			cairo_text_extents(cr, k.label.c_str(), &e);
			w = std::max(w, e.x_advance);
		}
		const double bw = w + 44, bh = 8 + 18.0 * keys.size();
		const double bx = left ? x0 + 10 : x1 - bw - 10, by = y0 + 10;
		cairo_set_source_rgba(cr, 1, 1, 1, 0.9);
		cairo_rectangle(cr, bx, by, bw, bh);
		cairo_fill_preserve(cr);
		cairo_set_source_rgb(cr, 0.6, 0.6, 0.6);
		cairo_set_line_width(cr, 1);
		cairo_stroke(cr);
		double y = by + 18;
		for (const Key &k : keys) {
			colour(cr, k.c);
			if (k.kind == 0) {
				cairo_rectangle(cr, bx + 8, y - 10, 18, 11);
				cairo_fill(cr);
			} else if (k.kind == 3 || k.kind == 4) {
				cairo_new_sub_path(cr);
				cairo_arc(cr, bx + 17, y - 4, 5, 0, 2 * M_PI);
				if (k.kind == 3)
					cairo_fill(cr);
				else {
					cairo_set_line_width(cr, 2);
					cairo_stroke(cr);
				}
			} else {
				const double dash[] = {6, 4};
				cairo_set_dash(cr, dash, k.kind == 2 ? 2 : 0, 0);
				cairo_set_line_width(cr, 2);
				cairo_move_to(cr, bx + 6, y - 4);
				cairo_line_to(cr, bx + 28, y - 4);
				cairo_stroke(cr);
				cairo_set_dash(cr, dash, 0, 0);
			}
			cairo_set_source_rgb(cr, 0, 0, 0);
			text(cr, bx + 34, y, k.label);
			y += 18;
		}
	}
	void bar(double cx, double w, double v, Rgb c)
	{
		colour(cr, c);
		cairo_rectangle(cr, cx - w / 2, Y(std::max(v, ymin)), w,
				Y(ymin) - Y(std::max(v, ymin)));
		cairo_fill(cr);
	}
	void error_bar(double cx, double lo, double hi)
	{
		cairo_set_source_rgb(cr, 0, 0, 0);
		cairo_set_line_width(cr, 1.5);
		lo = std::max(lo, ymin), hi = std::min(hi, ymax);
		cairo_move_to(cr, cx, Y(lo));
		cairo_line_to(cr, cx, Y(hi));
		for (double v : {lo, hi}) {
			cairo_move_to(cr, cx - 5, Y(v));
			cairo_line_to(cr, cx + 5, Y(v));
		}
		cairo_stroke(cr);
	}
	void hline(double v, Rgb c, bool dashed, const std::string &label = "")
	{
		colour(cr, c);
		cairo_set_line_width(cr, 2);
		const double dash[] = {6, 4};
		cairo_set_dash(cr, dash, dashed ? 2 : 0, 0);
		cairo_move_to(cr, x0, Y(v));
		cairo_line_to(cr, x1, Y(v));
		cairo_stroke(cr);
		cairo_set_dash(cr, dash, 0, 0);
		if (!label.empty())
			text(cr, x0 + 6, Y(v) - 5, label, 0, 11);
	}
	int write(const std::string &path, std::string &err)
	{
		cairo_surface_flush(surf);
		if (cairo_surface_write_to_png(surf, path.c_str()) != CAIRO_STATUS_SUCCESS) {
			err = path + ": cannot write the PNG";
			return -EIO;
		}
		return 0;
	}
};

std::string program_label(const StudyResult &r, size_t i)
{
	return strfmt("program %zu (%zu tokens, %s)", i + 1, r.programs[i].tokens.size(),
		   r.programs[i].expect_confirm ? "confirm" : "no confirm");
}

std::string study_subtitle(const StudyResult &r)
{
	int runs = 0;
	for (const StudyTrial &t : r.trials)
		runs = std::max(runs, t.run + 1);
	return strfmt("simulated: %zu users x %zu programs x %d runs, %s input, seed %llu "
		   "(docs/user-study.md)",
		   r.users.size(), r.programs.size(), runs, to_string(r.input),
		   (unsigned long long)r.seed);
}

} // namespace

int study_plot_times(const StudyResult &r, const std::string &path, std::string &err)
{
	Plot p;
	const size_t n = r.programs.size();
	std::vector<StudyMeasures> m;
	double top = 1;
	for (size_t i = 0; i < n; i++) {
		m.push_back(study_measure(r, -1, (int)i));
		top = std::max({top, m[i].trial_time_mean_s + m[i].trial_time_sd_s,
				m[i].baseline_time_mean_s + m[i].baseline_time_sd_s});
	}
	const double step = nice_step(top * 1.15, 6);
	p.ymax = std::ceil(top * 1.15 / step) * step;
	p.xmin = 0, p.xmax = (double)std::max<size_t>(n, 1);
	p.title("Fig. 8.10(a): programming time per program, with and without confirmations",
		study_subtitle(r));
	p.y_axis(step, "%.0f", "time per trial, first stroke to program accepted (s)");
	const double gw = (p.x1 - p.x0) / p.xmax, bw = gw * 0.28;
	for (size_t i = 0; i < n; i++) {
		const double cx = p.x0 + gw * (i + 0.5);
		p.bar(cx - bw * 0.55, bw, m[i].trial_time_mean_s, kBlue);
		p.error_bar(cx - bw * 0.55, m[i].trial_time_mean_s - m[i].trial_time_sd_s,
			    m[i].trial_time_mean_s + m[i].trial_time_sd_s);
		p.bar(cx + bw * 0.55, bw, m[i].baseline_time_mean_s, kOrange);
		p.error_bar(cx + bw * 0.55, m[i].baseline_time_mean_s - m[i].baseline_time_sd_s,
			    m[i].baseline_time_mean_s + m[i].baseline_time_sd_s);
		cairo_set_source_rgb(p.cr, 0, 0, 0);
		text(p.cr, cx - bw * 0.55, p.Y(m[i].trial_time_mean_s) - 4,
		     strfmt("%.0f", m[i].trial_time_mean_s), 1.1, 11);
		text(p.cr, cx + bw * 0.55, p.Y(m[i].baseline_time_mean_s) - 4,
		     strfmt("%.0f", m[i].baseline_time_mean_s), -0.1, 11);
		text(p.cr, cx, p.y1 + 18, program_label(r, i), 0.5);
		text(p.cr, cx, p.y1 + 32, strfmt("%+.0f %%", 100 * m[i].time_overhead()), 0.5, 11);
	}
	p.frame();
	const StudyMeasures all = study_measure(r);
	p.x_label(strfmt("all programs: %+.0f %% time with confirmations (thesis: about +50 %%)",
		      100 * all.time_overhead()));
	p.legend({{"with confirmations (the dialog), mean +- s.d.", kBlue},
		  {"without (one entry; only inconsistent programs redone)", kOrange}},
		 true);
	return p.write(path, err);
}

int study_plot_attempts(const StudyResult &r, const std::string &path, std::string &err)
{
	Plot p;
	const size_t n = r.programs.size();
	std::vector<StudyMeasures> m;
	double top = 1;
	for (size_t i = 0; i < n; i++) {
		m.push_back(study_measure(r, -1, (int)i));
		top = std::max({top, (double)m[i].entries, (double)m[i].confirmations});
	}
	const double step = nice_step(top * 1.15, 6);
	p.ymax = std::ceil(top * 1.15 / step) * step;
	p.xmax = (double)std::max<size_t>(n, 1);
	p.title("Fig. 8.10(b): programming attempts and confirmations per program",
		study_subtitle(r));
	p.y_axis(step, "%.0f", "count, all users and runs");
	const double gw = (p.x1 - p.x0) / p.xmax, bw = gw * 0.2;
	for (size_t i = 0; i < n; i++) {
		const double cx = p.x0 + gw * (i + 0.5);
		const double v[4] = {(double)m[i].trials, (double)m[i].entries,
				     (double)m[i].confirmations, (double)m[i].errors};
		const Rgb c[4] = {kGrey, kBlue, kVermillion, kOrange};
		for (int k = 0; k < 4; k++) {
			const double x = cx + (k - 1.5) * bw * 1.05;
			p.bar(x, bw, v[k], c[k]);
			cairo_set_source_rgb(p.cr, 0, 0, 0);
			text(p.cr, x, p.Y(v[k]) - 4, strfmt("%.0f", v[k]), 0.5, 11);
		}
		text(p.cr, cx, p.y1 + 18, program_label(r, i), 0.5);
		text(p.cr, cx, p.y1 + 32, strfmt("%.2f attempts a trial", m[i].attempts_mean), 0.5,
		     11);
	}
	p.frame();
	p.x_label("");
	p.legend({{"trials", kGrey},
		  {"attempts (entries)", kBlue},
		  {"confirmations", kVermillion},
		  {"erroneous entries (read != meant)", kOrange}},
		 true);
	return p.write(path, err);
}

int study_plot_efr(const StudyResult &r, const std::string &path, std::string &err)
{
	Plot p;
	const size_t n = r.users.size();
	p.ymax = 1.35; // room for the legend above the bars
	p.xmax = (double)n + 1;
	const StudyMeasures all = study_measure(r);
	p.title("Fig. 8.11: error filter rate, per user and overall", study_subtitle(r));
	p.y_axis(0.1, "%.1f", "EFR: erroneous entries confirmed / those that compiled", 1.0);
	const double gw = (p.x1 - p.x0) / p.xmax, bw = gw * 0.6;
	for (size_t i = 0; i <= n; i++) {
		const bool total = i == n;
		const StudyMeasures m = total ? all : study_measure(r, r.users[i].id, -1);
		const double cx = p.x0 + gw * (i + 0.5);
		if (m.errors_reached > 0) {
			p.bar(cx, bw, m.efr(), total ? kVermillion : kBlue);
			cairo_set_source_rgb(p.cr, 0, 0, 0);
			text(p.cr, cx, p.Y(m.efr()) - 4,
			     strfmt("%d/%d", m.errors_confirmed, m.errors_reached), 0.5, 10);
		} else {
			cairo_set_source_rgb(p.cr, 0.4, 0.4, 0.4);
			text(p.cr, cx, p.Y(0) - 6, "none", 0.5, 10);
		}
		cairo_set_source_rgb(p.cr, 0, 0, 0);
		text(p.cr, cx, p.y1 + 16, total ? "all" : std::to_string(i + 1), 0.5);
		if (!total && r.input == StudyInput::Sector)
			text(p.cr, cx, p.y1 + 30, strfmt("%.1f°", r.users[i].sigma_deg), 0.5, 10);
	}
	p.hline(0.728, kGreen, true);
	if (all.efr_thesis_ratio() <= 1)
		p.hline(all.efr_thesis_ratio(), kPurple, true);
	p.frame();
	p.x_label(r.input == StudyInput::Sector ? "user (and the user's angular noise, 1 s.d.)"
						: "user");
	p.legend({{"user's EFR (confirmed/compiled errors)", kBlue},
		  {strfmt("all users: %.1f %%", 100 * all.efr()), kVermillion},
		  {"thesis, Fig. 8.11: 72.8 %", kGreen, 2},
		  {strfmt("confirmations / all erroneous entries (the thesis's formula read "
		       "literally): %.0f %%%s",
		       100 * all.efr_thesis_ratio(),
		       all.efr_thesis_ratio() > 1 ? ", off the scale" : ""),
		   kPurple, 2}},
		 true);
	return p.write(path, err);
}

int study_plot_mistakes(const StudyResult &r, const std::string &path, std::string &err)
{
	const auto pts = study_mistakes_by_length(r.entries);
	if (pts.empty()) {
		err = path + ": no entries to plot";
		return -EINVAL;
	}
	Plot p;
	int top = 1;
	for (const StudyEntry &e : r.entries)
		top = std::max(top, e.slips());
	p.ymax = top + 2; // room for the numbers at the top
	p.xmin = pts.front().length - 2, p.xmax = pts.back().length + 2;
	p.title("Fig. 8.12: mistakes against program length", study_subtitle(r));
	p.y_axis(nice_step(p.ymax, 6), "%.0f",
		 "slips in one entry (substituted, omitted, inserted tokens)");
	cairo_set_source_rgb(p.cr, 0, 0, 0);
	for (int x = (int)std::ceil(p.xmin); x <= (int)p.xmax; x++)
		text(p.cr, p.X(x), p.y1 + 16, std::to_string(x), 0.5);
	// Every entry a dot, spread sideways by its index so that equal counts do not hide each
	// other.
	std::vector<int> seen(1000, 0);
	for (size_t i = 0; i < r.entries.size(); i++) {
		const StudyEntry &e = r.entries[i];
		const int len = (int)e.intended.size();
		const size_t key = (size_t)std::min(999, len * 20 + std::min(19, e.slips()));
		const int k = seen[key]++ % 31; // 0, 1, -1, 2, -2, ...
		const double dx = ((k + 1) / 2) * (k % 2 ? 1 : -1) * 0.04;
		colour(p.cr, e.error ? kOrange : kSky, 0.6);
		cairo_new_sub_path(p.cr);
		cairo_arc(p.cr, p.X(len + dx), p.Y(e.slips()), 2.5, 0, 2 * M_PI);
		cairo_fill(p.cr);
	}
	colour(p.cr, kVermillion);
	cairo_set_line_width(p.cr, 2);
	for (size_t i = 0; i < pts.size(); i++)
		(i ? cairo_line_to : cairo_move_to)(p.cr, p.X(pts[i].length),
						    p.Y(pts[i].slips_mean));
	cairo_stroke(p.cr);
	for (const StudyLengthPoint &pt : pts) {
		p.error_bar(p.X(pt.length), pt.slips_mean - pt.slips_sd,
			    pt.slips_mean + pt.slips_sd);
		colour(p.cr, kVermillion);
		cairo_new_sub_path(p.cr);
		cairo_arc(p.cr, p.X(pt.length), p.Y(pt.slips_mean), 5, 0, 2 * M_PI);
		cairo_fill(p.cr);
		cairo_set_source_rgb(p.cr, 0, 0, 0);
	}
	cairo_set_source_rgb(p.cr, 0, 0, 0);
	double ty = p.y0 + 20;
	for (const StudyLengthPoint &pt : pts) {
		text(p.cr, p.x0 + 12, ty,
		     strfmt("%d tokens: %.2f +- %.2f slips an entry (%.1f %% a token), %d of %d "
			 "entries wrong",
			 pt.length, pt.slips_mean, pt.slips_sd, 100 * pt.slips_per_token,
			 pt.erroneous, pt.entries),
		     0, 11);
		ty += 16;
	}
	p.frame();
	p.x_label("program length (tokens meant, EXECUTE included)");
	p.legend({{"an entry read as meant", kSky, 3},
		  {"an erroneous entry", kOrange, 3},
		  {"mean +- s.d. over the entries", kVermillion, 1}});
	return p.write(path, err);
}

int study_plot_safety_likelihood(const DialogOutcome &o, double likely_fraction,
				 const std::string &title, const std::string &path,
				 std::string &err)
{
	const auto &pl = o.decision.plane;
	if (pl.empty()) {
		err = path + ": no candidates to plot";
		return -EINVAL;
	}
	Plot p;
	double lmax = 0, lmin = 1;
	for (const SlPoint &s : pl) {
		lmax = std::max(lmax, s.likelihood);
		if (s.likelihood > 0)
			lmin = std::min(lmin, s.likelihood);
	}
	const double floor_l = std::pow(10, std::floor(std::log10(std::max(lmin, 1e-12))));
	p.xlog = true;
	p.xmin = floor_l, p.xmax = 1;
	p.ymin = 0, p.ymax = 1;
	const double tau_safety = 1 / (1 + o.decision.tau), l_likely = likely_fraction * lmax;
	// The shaded corners: Execute (likely and safe) and Discard (unlikely and unsafe).
	colour(p.cr, kGreen, 0.13);
	cairo_rectangle(p.cr, p.X(l_likely), p.y0, p.x1 - p.X(l_likely), p.Y(tau_safety) - p.y0);
	cairo_fill(p.cr);
	colour(p.cr, kVermillion, 0.10);
	cairo_rectangle(p.cr, p.x0, p.Y(tau_safety), p.X(l_likely) - p.x0, p.y1 - p.Y(tau_safety));
	cairo_fill(p.cr);
	p.title(title, "Fig. 6.4: each candidate program at (likelihood, safety = 1 / (1 + C)); "
		       "the unshaded space asks for confirmation");
	p.y_axis(0.1, "%.1f", "safety 1 / (1 + C)");
	cairo_set_source_rgb(p.cr, 0, 0, 0);
	for (double v = p.xmin; v <= 1.0001; v *= 10) {
		cairo_set_source_rgb(p.cr, 0.9, 0.9, 0.9);
		cairo_move_to(p.cr, p.X(v), p.y0);
		cairo_line_to(p.cr, p.X(v), p.y1);
		cairo_stroke(p.cr);
		cairo_set_source_rgb(p.cr, 0, 0, 0);
		text(p.cr, p.X(v), p.y1 + 16,
		     v >= 0.01 ? strfmt("%g", v) : strfmt("1e%d", (int)std::lround(std::log10(v))), 0.5);
	}
	p.hline(tau_safety, kGrey, true,
		strfmt("tau = %.3f  (safety %.3f)", o.decision.tau, tau_safety));
	colour(p.cr, kGrey);
	cairo_set_line_width(p.cr, 1.5);
	const double dash[] = {3, 3};
	cairo_set_dash(p.cr, dash, 2, 0);
	cairo_move_to(p.cr, p.X(l_likely), p.y0);
	cairo_line_to(p.cr, p.X(l_likely), p.y1);
	cairo_stroke(p.cr);
	cairo_set_dash(p.cr, dash, 0, 0);
	text(p.cr, p.X(l_likely) - 4, p.y1 - 6,
	     strfmt("likely: >= %.2g x the best's likelihood", likely_fraction), 1, 10);
	auto region_colour = [](SlRegion r) {
		return r == SlRegion::Execute	? kGreen
		       : r == SlRegion::Discard ? kVermillion
						: kBlue;
	};
	for (size_t i = 0; i < pl.size(); i++) {
		const SlPoint &s = pl[i];
		const double x = p.X(std::max(s.likelihood, p.xmin)), y = p.Y(s.safety);
		colour(p.cr, region_colour(s.region));
		cairo_new_sub_path(p.cr);
		cairo_arc(p.cr, x, y, 5, 0, 2 * M_PI);
		cairo_fill(p.cr);
		if ((int)i == o.observed) {
			cairo_set_source_rgb(p.cr, 0, 0, 0);
			cairo_set_line_width(p.cr, 1.5);
			cairo_rectangle(p.cr, x - 8, y - 8, 16, 16);
			cairo_stroke(p.cr);
		}
		if ((int)i == o.decision.chosen) {
			cairo_set_source_rgb(p.cr, 0, 0, 0);
			cairo_set_line_width(p.cr, 2.5);
			cairo_new_sub_path(p.cr);
			cairo_arc(p.cr, x, y, 10, 0, 2 * M_PI);
			cairo_stroke(p.cr);
		}
		if (i < 3 || (int)i == o.observed || (int)i == o.decision.chosen) {
			cairo_set_source_rgb(p.cr, 0.2, 0.2, 0.2);
			text(p.cr, x + 12, y + 4, strfmt("p%zu", i + 1), 0, 10);
		}
	}
	// What the chosen and the read programs are, under the frame.
	cairo_set_source_rgb(p.cr, 0, 0, 0);
	std::string read, chosen;
	for (const std::string &t : o.read)
		read += (read.empty() ? "" : " ") + t;
	if (const Candidate *c = o.chosen())
		for (const std::string &t : c->tokens)
			chosen += (chosen.empty() ? "" : " ") + t;
	text(p.cr, p.x0, p.y1 + 34, strfmt("read (square, p%d): %s", o.observed + 1, read.c_str()), 0,
	     10);
	text(p.cr, p.x0, p.y1 + 48,
	     strfmt("chosen (ring, p%d): %s  ->  %s", o.decision.chosen + 1, chosen.c_str(),
		 o.decision.confirm ? "CONFIRM" : "EXECUTE"),
	     0, 10);
	text(p.cr, p.x1, p.y1 + 62, "likelihood (posterior over the candidates, log scale)", 1, 11);
	p.frame();
	p.legend({{"Execute: likely and safe", kGreen, 3},
		  {"Confirm: the confirmation space", kBlue, 3},
		  {"Discard: unlikely and unsafe", kVermillion, 3},
		  {"the chosen program", {0, 0, 0}, 4}},
		 true);
	return p.write(path, err);
}

int study_plot_all(const StudyResult &r, const std::string &dir, const std::string &prefix,
		   std::vector<std::string> &written, std::string &err, double likely_fraction)
{
	written.clear();
	const std::string base = (dir.empty() ? std::string(".") : dir) + "/" + prefix;
	struct Fig {
		const char *suffix;
		int (*draw)(const StudyResult &, const std::string &, std::string &);
	} figs[] = {
	    {"8_10a.png", study_plot_times},
	    {"8_10b.png", study_plot_attempts},
	    {"8_11.png", study_plot_efr},
	    {"8_12.png", study_plot_mistakes},
	};
	for (const Fig &f : figs) {
		const std::string path = base + f.suffix;
		if (int rc = f.draw(r, path, err); rc < 0)
			return rc;
		written.push_back(path);
	}
	if (!r.worked_error.candidates.empty()) {
		const std::string path = base + "6_4.png";
		if (int rc = study_plot_safety_likelihood(
			r.worked_error, likely_fraction,
			"The worked error of §8.2.5 in the Safety-Likelihood graph", path, err);
		    rc < 0)
			return rc;
		written.push_back(path);
	}
	return 0;
}

} // namespace db::vision
