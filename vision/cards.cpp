// SPDX-License-Identifier: Apache-2.0
#include "cards.h"

#include <algorithm>
#include <cerrno>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <sstream>
#include <stdexcept>

#include <cairo-pdf.h>
#include <cairo.h>
#include <opencv2/imgproc.hpp>

#include "apriltag_markers.h"
#include "aruco_markers.h"
#include "fiducials.h"
#include "fourier_tag.h"

// fontconfig (under cairo's text) keeps its configuration until FcFini(), which the vision
// library does not link; tell LeakSanitizer (SAN=1 builds) that those blocks are not ours, in
// every program that prints cards.  Unused otherwise (tools/blackbox.c does the same).
extern "C" const char *__lsan_default_suppressions();
extern "C" const char *__lsan_default_suppressions() { return "leak:libfontconfig.so\n"; }

namespace db::vision {

const char *to_string(CardLayout l)
{
	return l == CardLayout::Sheet ? "sheet" : "flipbook";
}

namespace {

const char *const kGroupNames[kCardGroups] = {"commands", "parameters", "digits", "operators", "control", "dialog"};
enum { kCommands, kParameters, kDigits, kOperators, kControl, kDialog };

// Light tab colours (RGB), one a group, so that a glance at the edge tells the groups apart even
// where the label is worn; light enough for black text and for a grey-scale printer.
const double kGroupRgb[kCardGroups][3] = {
	{0.99, 0.80, 0.55}, {0.70, 0.85, 0.99}, {0.80, 0.95, 0.70},
	{0.95, 0.75, 0.90}, {0.95, 0.95, 0.60}, {0.85, 0.85, 0.85},
};

constexpr double kMmPerInch = 25.4;
constexpr double kPtPerMm = 72.0 / kMmPerInch;
// tunable: the Fourier tag image's resolution in the PDF.  Its finest band has a period of about
// 2.6 mm on a 60 mm tag, 30 pixels at 300 dpi; the printer interpolates between them.
constexpr double kPdfFourierDpi = 300;
const char *const kFont = "DejaVu Sans";

// The text sizes and spaces of a card, from the marker's side: a quiet zone of white around the
// marker (at least one cell of a 4x4 ArUco marker), the token name's cap height, the small print.
struct CardMetrics {
	double quiet_mm, name_mm, small_mm, text_mm; // text_mm: the text block under the marker
	explicit CardMetrics(double marker_mm)
	{
		// tunable: 7.5 mm at 60 mm, three quarters of a 4x4 ArUco marker's cell, on every side:
		// text closer than that under the marker merges with its bottom edge in a blurred,
		// thresholded photograph and pulls the detected corners off by several pixels.
		quiet_mm = std::max(5.0, 0.125 * marker_mm);
		name_mm = std::clamp(0.12 * marker_mm, 5.0, 16.0); // tunable: token name cap height
		small_mm = std::clamp(0.042 * marker_mm, 2.2, 4.0);
		text_mm = name_mm * 1.4 + small_mm * 2.2;
	}
	double card_w(double marker_mm) const { return marker_mm + 2 * quiet_mm; }
	// Six 60 mm cards fit an A4 sheet with 8 mm margins.
	double card_h(double marker_mm) const { return quiet_mm + marker_mm + quiet_mm + text_mm + 0.2 * quiet_mm; }
};

void set_marker(CardPlacement &c, double x_mm, double y_mm, double side_mm)
{
	c.corners_mm = {cv::Point2d(x_mm, y_mm), cv::Point2d(x_mm + side_mm, y_mm),
			cv::Point2d(x_mm + side_mm, y_mm + side_mm), cv::Point2d(x_mm, y_mm + side_mm)};
	c.centre_mm = cv::Point2d(x_mm + side_mm / 2, y_mm + side_mm / 2);
}

std::string fmt_mm(double v)
{
	char b[32];
	std::snprintf(b, sizeof b, "%g", v);
	return b;
}

// The dictionary's name and size; false with err for an unknown one.
bool family_info(MarkerFamily family, const CardParams &p, std::string &dict, int &ids, std::string &err)
{
	try {
		switch (family) {
		case MarkerFamily::Aruco: {
			dict = aruco_dictionary_name(p.aruco_dictionary);
			if (dict == "?") {
				err = "unknown ArUco dictionary " + std::to_string(p.aruco_dictionary) + " (known: " +
				      aruco_dictionary_names() + ")";
				return false;
			}
			ArucoParams ap;
			ap.dictionary = p.aruco_dictionary;
			ids = ArucoMarkers(ap).size();
			return true;
		}
		case MarkerFamily::AprilTag: {
			AprilTagParams ap;
			ap.family = p.apriltag_family;
			AprilTagMarkers m(ap);
			dict = m.family();
			ids = m.size();
			return true;
		}
		case MarkerFamily::Fourier:
			dict = "fourier8";
			ids = 1 << kFourierTagBits;
			return true;
		}
	} catch (const std::exception &e) {
		err = e.what();
		return false;
	}
	err = "unknown marker family";
	return false;
}

} // namespace

const char *card_group_name(int group)
{
	return group >= 0 && group < kCardGroups ? kGroupNames[group] : "?";
}

int card_group_of(const std::string &t)
{
	if (t.size() == 1 && t[0] >= '0' && t[0] <= '9')
		return kDigits;
	for (const char *s : {"PLUS", "MINUS", "TIMES", "DIVIDE", "LESS", "GREATER", "EQUAL"})
		if (t == s)
			return kOperators;
	for (const char *s : {"DURATION", "SPEED", "DEPTH", "HEADING"})
		if (t == s)
			return kParameters;
	if (t.rfind("VAR_", 0) == 0)
		return kParameters;
	for (const char *s : {"IF", "ELSE", "REPEAT", "MACRO", "RUN_MACRO"})
		if (t == s)
			return kControl;
	for (const char *s : {"EXECUTE", "RESET", "YES", "NO"})
		if (t == s)
			return kDialog;
	return kCommands;
}

bool cards_layout(const TokenMap &tokens, MarkerFamily family, CardLayout layout, const CardParams &p,
		  CardDocument &doc, std::string &err)
{
	CardDocument d;
	d.layout = layout;
	d.family = family;
	d.params = p;
	int ids = 0;
	if (!family_info(family, p, d.dictionary, ids, err))
		return false;
	if (!(p.marker_mm >= 10 && p.marker_mm <= 250)) {
		err = "marker side " + fmt_mm(p.marker_mm) + " mm: expected 10..250 mm";
		return false;
	}
	std::vector<CardPlacement> cards;
	for (const auto &[key, token] : tokens.entries()) {
		if (key.family != family)
			continue;
		if (key.id < 0 || key.id >= ids) {
			err = std::string(to_string(family)) + " id " + std::to_string(key.id) + " (" + token +
			      ") is not in " + d.dictionary + ", which has " + std::to_string(ids) + " ids";
			return false;
		}
		CardPlacement c;
		c.family = family;
		c.id = key.id;
		c.token = token;
		c.group = card_group_of(token);
		cards.push_back(c);
	}
	if (cards.empty()) {
		err = std::string("no token is mapped to a ") + to_string(family) + " marker";
		return false;
	}
	const CardMetrics m(p.marker_mm);
	const double cw = m.card_w(p.marker_mm), ch = m.card_h(p.marker_mm);
	if (layout == CardLayout::Sheet) {
		d.page_w_mm = p.sheet_w_mm;
		d.page_h_mm = p.sheet_h_mm;
		const int cols = (int)std::floor((p.sheet_w_mm - 2 * p.sheet_margin_mm) / cw);
		const int rows = (int)std::floor((p.sheet_h_mm - 2 * p.sheet_margin_mm) / ch);
		if (cols < 1 || rows < 1) {
			err = "a card for a " + fmt_mm(p.marker_mm) + " mm marker (" + fmt_mm(std::round(cw)) + " x " +
			      fmt_mm(std::round(ch)) + " mm) does not fit a " + fmt_mm(p.sheet_w_mm) + " x " +
			      fmt_mm(p.sheet_h_mm) + " mm sheet";
			return false;
		}
		const int per_page = cols * rows;
		// The grid centred on the page, so the cut lines' crop marks fall in the margins.
		const double x0 = (p.sheet_w_mm - cols * cw) / 2, y0 = (p.sheet_h_mm - rows * ch) / 2;
		for (size_t i = 0; i < cards.size(); i++) {
			CardPlacement &c = cards[i];
			c.page = (int)i / per_page;
			const int k = (int)i % per_page, col = k % cols, row = k / cols;
			c.card_mm = cv::Rect2d(x0 + col * cw, y0 + row * ch, cw, ch);
			set_marker(c, c.card_mm.x + m.quiet_mm, c.card_mm.y + m.quiet_mm, p.marker_mm);
		}
		d.pages.resize(cards.back().page + 1);
		d.cards = cards;
	} else {
		d.page_w_mm = p.flip_w_mm;
		d.page_h_mm = p.flip_h_mm;
		const double body_w = p.flip_w_mm - p.tab_depth_mm;
		if (p.tab_depth_mm < 8 || body_w < cw || p.flip_h_mm < ch + 10) {
			err = "a card for a " + fmt_mm(p.marker_mm) + " mm marker (" + fmt_mm(std::round(cw)) + " x " +
			      fmt_mm(std::round(ch)) + " mm) does not fit a " + fmt_mm(p.flip_w_mm) + " x " +
			      fmt_mm(p.flip_h_mm) + " mm flipbook page with a " + fmt_mm(p.tab_depth_mm) + " mm tab";
			return false;
		}
		// Groups in tab order, tokens in id order within a group; a leaf holds two of one group.
		std::stable_sort(cards.begin(), cards.end(),
				 [](const CardPlacement &a, const CardPlacement &b) { return a.group < b.group; });
		// tunable: the tab slots share the edge between these margins (the corners of a leaf get
		// bent first, and a tab there would be torn off).
		const double edge_margin_mm = 10, gap_mm = 1.5;
		const double slot_mm = (p.flip_h_mm - 2 * edge_margin_mm) / kCardGroups;
		std::vector<CardPlacement> out;
		for (size_t i = 0; i < cards.size();) {
			const int g = cards[i].group;
			std::vector<CardPlacement *> leaf = {&cards[i]};
			if (i + 1 < cards.size() && cards[i + 1].group == g)
				leaf.push_back(&cards[i + 1]);
			i += leaf.size();
			const std::string front = leaf[0]->token, back = leaf.size() > 1 ? leaf[1]->token : "";
			for (int side = 0; side < 2; side++) {
				CardPage pg;
				pg.back = side == 1;
				pg.group = g;
				pg.tab_lines = {card_group_name(g), front, back};
				const double ty = edge_margin_mm + g * slot_mm + gap_mm / 2;
				const double tx = pg.back ? 0 : body_w;
				pg.tab_mm = cv::Rect2d(tx, ty, p.tab_depth_mm, slot_mm - gap_mm);
				const int page = (int)d.pages.size();
				d.pages.push_back(pg);
				if (side >= (int)leaf.size())
					continue; // the blank back of a group's odd last leaf
				CardPlacement c = *leaf[side];
				c.page = page;
				c.back = pg.back;
				const double bx = pg.back ? p.tab_depth_mm : 0;
				c.card_mm = cv::Rect2d(bx, 0, body_w, p.flip_h_mm);
				// The card block (marker and text) centred in the body.
				const double cx = bx + body_w / 2, top = (p.flip_h_mm - ch) / 2 + m.quiet_mm;
				set_marker(c, cx - p.marker_mm / 2, top, p.marker_mm);
				out.push_back(c);
			}
		}
		d.cards = out;
	}
	doc = std::move(d);
	return true;
}

std::array<cv::Point2d, 4> card_corners_px(const CardPlacement &c, double dpi)
{
	std::array<cv::Point2d, 4> out;
	const double s = dpi / kMmPerInch;
	for (int i = 0; i < 4; i++)
		out[i] = cv::Point2d(c.corners_mm[i].x * s - 0.5, c.corners_mm[i].y * s - 0.5);
	return out;
}

cv::Point2d card_centre_px(const CardPlacement &c, double dpi)
{
	const double s = dpi / kMmPerInch;
	return cv::Point2d(c.centre_mm.x * s - 0.5, c.centre_mm.y * s - 0.5);
}

cv::Size card_page_size_px(const CardDocument &doc, double dpi)
{
	const double s = dpi / kMmPerInch;
	return cv::Size((int)std::lround(doc.page_w_mm * s), (int)std::lround(doc.page_h_mm * s));
}

std::string cards_file_stem(const CardDocument &doc)
{
	return std::string(doc.layout == CardLayout::Sheet ? "cards-" : "flipbook-") + to_string(doc.family);
}

// ---- drawing ---------------------------------------------------------------------------------

namespace {

struct SurfaceDeleter {
	void operator()(cairo_surface_t *s) const { cairo_surface_destroy(s); }
};
using SurfacePtr = std::unique_ptr<cairo_surface_t, SurfaceDeleter>;

// What drawing a document needs beyond its layout: the square markers' cell grids (one pixel a
// cell, as the detectors' own renderers give them) and the resolution of Fourier tag images.
struct Painter {
	const CardDocument &doc;
	double fourier_dpi;
	std::unique_ptr<ArucoMarkers> aruco;
	std::unique_ptr<AprilTagMarkers> apriltag;

	Painter(const CardDocument &d, double fdpi) : doc(d), fourier_dpi(fdpi)
	{
		if (d.family == MarkerFamily::Aruco) {
			ArucoParams ap;
			ap.dictionary = d.params.aruco_dictionary;
			aruco = std::make_unique<ArucoMarkers>(ap);
		} else if (d.family == MarkerFamily::AprilTag) {
			AprilTagParams ap;
			ap.family = d.params.apriltag_family;
			apriltag = std::make_unique<AprilTagMarkers>(ap);
		}
	}

	cv::Mat cells(int id) const
	{
		// side 1 px: the renderers then use one pixel a cell, margin included.
		return aruco ? aruco->render(id, 1) : apriltag ? apriltag->render(id, 1) : cv::Mat();
	}
};

void text_at(cairo_t *cr, const std::string &s, double cx, double baseline, double cap_mm, double max_w,
	     bool bold)
{
	if (s.empty())
		return;
	cairo_select_font_face(cr, kFont, CAIRO_FONT_SLANT_NORMAL, bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
	double size = cap_mm / 0.73; // DejaVu Sans: cap height 0.73 em
	cairo_set_font_size(cr, size);
	cairo_text_extents_t e;
	cairo_text_extents(cr, s.c_str(), &e);
	if (e.x_advance > max_w && e.x_advance > 0) {
		size *= max_w / e.x_advance;
		cairo_set_font_size(cr, size);
		cairo_text_extents(cr, s.c_str(), &e);
	}
	cairo_move_to(cr, cx - e.x_advance / 2, baseline);
	cairo_show_text(cr, s.c_str());
}

void draw_square_marker(cairo_t *cr, const Painter &pt, const CardPlacement &c)
{
	cv::Mat g = pt.cells(c.id);
	if (g.empty())
		return;
	// The black square's cells: the bounding box of the dark ones (the border ring is black).
	int x0 = g.cols, y0 = g.rows, x1 = -1, y1 = -1;
	for (int y = 0; y < g.rows; y++)
		for (int x = 0; x < g.cols; x++)
			if (g.at<uint8_t>(y, x) < 128)
				x0 = std::min(x0, x), y0 = std::min(y0, y), x1 = std::max(x1, x), y1 = std::max(y1, y);
	if (x1 < 0)
		return;
	const double cell = (c.corners_mm[1].x - c.corners_mm[0].x) / (x1 - x0 + 1);
	const double ox = c.corners_mm[0].x - x0 * cell, oy = c.corners_mm[0].y - y0 * cell;
	// All black cells in one path, filled once: abutting rectangles filled separately would leave
	// anti-aliasing seams between them in the PNG.
	cairo_new_path(cr);
	for (int y = y0; y <= y1; y++)
		for (int x = x0; x <= x1; x++)
			if (g.at<uint8_t>(y, x) < 128)
				cairo_rectangle(cr, ox + x * cell, oy + y * cell, cell, cell);
	cairo_set_source_rgb(cr, 0, 0, 0);
	cairo_set_fill_rule(cr, CAIRO_FILL_RULE_WINDING);
	cairo_fill(cr);
}

void draw_fourier_tag(cairo_t *cr, const Painter &pt, const CardPlacement &c)
{
	const FourierTagStyle style{};
	const double side_mm = (c.corners_mm[1].x - c.corners_mm[0].x) / style.ring_out_frac;
	// tunable: twice the output resolution (at most 2400 px), so the filter's downscaling, not
	// the renderer's, sets the final pixels.
	const int n = std::clamp((int)std::lround(side_mm / kMmPerInch * pt.fourier_dpi), 64, 2400);
	cv::Mat tag = fourier_tag_render((uint8_t)c.id, n, style);
	if (tag.empty())
		return;
	SurfacePtr img(cairo_image_surface_create(CAIRO_FORMAT_RGB24, n, n));
	if (cairo_surface_status(img.get()) != CAIRO_STATUS_SUCCESS)
		return;
	cairo_surface_flush(img.get());
	unsigned char *data = cairo_image_surface_get_data(img.get());
	const int stride = cairo_image_surface_get_stride(img.get());
	for (int y = 0; y < n; y++) {
		auto *row = reinterpret_cast<uint32_t *>(data + (size_t)y * stride);
		const uint8_t *src = tag.ptr<uint8_t>(y);
		for (int x = 0; x < n; x++)
			row[x] = 0xff000000u | (uint32_t)src[x] << 16 | (uint32_t)src[x] << 8 | src[x];
	}
	cairo_surface_mark_dirty(img.get());
	cairo_save(cr);
	cairo_translate(cr, c.centre_mm.x - side_mm / 2, c.centre_mm.y - side_mm / 2);
	cairo_scale(cr, side_mm / n, side_mm / n);
	cairo_set_source_surface(cr, img.get(), 0, 0);
	cairo_pattern_set_filter(cairo_get_source(cr), CAIRO_FILTER_GOOD);
	cairo_rectangle(cr, 0, 0, n, n);
	cairo_fill(cr);
	cairo_restore(cr);
}

void draw_card(cairo_t *cr, const Painter &pt, const CardPlacement &c)
{
	const CardParams &p = pt.doc.params;
	const CardMetrics m(p.marker_mm);
	if (c.family == MarkerFamily::Fourier)
		draw_fourier_tag(cr, pt, c);
	else
		draw_square_marker(cr, pt, c);
	const double cx = c.centre_mm.x, max_w = m.card_w(p.marker_mm) - 4;
	double y = c.corners_mm[2].y + m.quiet_mm + m.name_mm * 1.1;
	cairo_set_source_rgb(cr, 0, 0, 0);
	text_at(cr, c.token, cx, y, m.name_mm, max_w, true);
	y += m.name_mm * 0.3 + m.small_mm * 1.6;
	cairo_set_source_rgb(cr, 0.3, 0.3, 0.3);
	const std::string dict = c.family == MarkerFamily::Fourier ? "tag" : pt.doc.dictionary;
	std::string small = std::string(to_string(c.family)) + " " + dict + "  id " + std::to_string(c.id) +
			    "  \xc2\xb7  " + card_group_name(c.group);
	text_at(cr, small, cx, y, m.small_mm, max_w, false);
}

void draw_sheet_cuts(cairo_t *cr, const CardDocument &doc, int page)
{
	// Thin grey cut lines on every card's outline, and crop marks continuing the grid's lines
	// into the margin, where they survive the first cuts.
	const double mark = 5, gap = 1.5;
	cairo_set_line_width(cr, 0.12);
	cairo_set_source_rgb(cr, 0.55, 0.55, 0.55);
	double gx0 = 1e9, gy0 = 1e9, gx1 = -1e9, gy1 = -1e9;
	std::vector<double> xs, ys;
	for (const auto &c : doc.cards) {
		if (c.page != page)
			continue;
		cairo_rectangle(cr, c.card_mm.x, c.card_mm.y, c.card_mm.width, c.card_mm.height);
		gx0 = std::min(gx0, c.card_mm.x), gy0 = std::min(gy0, c.card_mm.y);
		gx1 = std::max(gx1, c.card_mm.br().x), gy1 = std::max(gy1, c.card_mm.br().y);
		xs.insert(xs.end(), {c.card_mm.x, c.card_mm.br().x});
		ys.insert(ys.end(), {c.card_mm.y, c.card_mm.br().y});
	}
	cairo_stroke(cr);
	if (xs.empty())
		return;
	cairo_set_line_width(cr, 0.2);
	cairo_set_source_rgb(cr, 0, 0, 0);
	for (double x : xs) {
		cairo_move_to(cr, x, gy0 - gap), cairo_line_to(cr, x, gy0 - gap - mark);
		cairo_move_to(cr, x, gy1 + gap), cairo_line_to(cr, x, gy1 + gap + mark);
	}
	for (double y : ys) {
		cairo_move_to(cr, gx0 - gap, y), cairo_line_to(cr, gx0 - gap - mark, y);
		cairo_move_to(cr, gx1 + gap, y), cairo_line_to(cr, gx1 + gap + mark, y);
	}
	cairo_stroke(cr);
}

void draw_tab(cairo_t *cr, const CardDocument &doc, const CardPage &pg)
{
	const cv::Rect2d &t = pg.tab_mm;
	const double W = doc.page_w_mm, H = doc.page_h_mm;
	const double *rgb = kGroupRgb[std::clamp(pg.group, 0, kCardGroups - 1)];
	cairo_set_source_rgb(cr, rgb[0], rgb[1], rgb[2]);
	cairo_rectangle(cr, t.x, t.y, t.width, t.height);
	cairo_fill(cr);
	// The cut: the leaf's edge down the strip, out round the tab and back (dashed).
	const double edge = pg.back ? t.br().x : t.x, outer = pg.back ? 0 : W;
	cairo_set_source_rgb(cr, 0.4, 0.4, 0.4);
	cairo_set_line_width(cr, 0.2);
	const double dash[] = {1.5, 1.0};
	cairo_set_dash(cr, dash, 2, 0);
	cairo_move_to(cr, edge, 0);
	cairo_line_to(cr, edge, t.y);
	cairo_line_to(cr, outer, t.y);
	cairo_move_to(cr, outer, t.br().y);
	cairo_line_to(cr, edge, t.br().y);
	cairo_line_to(cr, edge, H);
	cairo_stroke(cr);
	cairo_set_dash(cr, nullptr, 0, 0);
	// The label along the tab, its top towards the outer edge: the group, then the leaf's two
	// tokens, this side's in bold.
	cairo_save(cr);
	cairo_translate(cr, t.x + t.width / 2, t.y + t.height / 2);
	cairo_rotate(cr, pg.back ? -M_PI / 2 : M_PI / 2);
	const double len = t.height - 3, depth = t.width;
	double v = -depth / 2 + 1.2;
	cairo_set_source_rgb(cr, 0, 0, 0);
	const double group_mm = std::min(5.0, depth * 0.26), tok_mm = std::min(3.4, depth * 0.18);
	v += group_mm;
	std::string g = pg.tab_lines.empty() ? "" : pg.tab_lines[0];
	for (auto &ch : g)
		ch = (char)std::toupper((unsigned char)ch);
	text_at(cr, g, 0, v, group_mm, len, true);
	for (size_t i = 1; i < pg.tab_lines.size() && i < 3; i++) {
		v += tok_mm * 1.55;
		const bool mine = (i == 2) == pg.back;
		// A filled dot marks this side's token, a ring the other side's: "flip for it".
		const std::string s = pg.tab_lines[i].empty() ? "" : (mine ? "\xe2\x97\x8f " : "\xe2\x97\x8b ") + pg.tab_lines[i];
		text_at(cr, s, 0, v, tok_mm, len, mine);
	}
	cairo_restore(cr);
}

void draw_page(cairo_t *cr, const Painter &pt, int page)
{
	const CardDocument &doc = pt.doc;
	cairo_set_source_rgb(cr, 1, 1, 1);
	cairo_paint(cr);
	if (doc.layout == CardLayout::Sheet)
		draw_sheet_cuts(cr, doc, page);
	else if (page >= 0 && page < (int)doc.pages.size())
		draw_tab(cr, doc, doc.pages[page]);
	for (const auto &c : doc.cards)
		if (c.page == page)
			draw_card(cr, pt, c);
}

bool probe_writable(const std::string &path, std::string &err)
{
	// cairo reports only "error while writing to output stream"; the file name and errno are
	// what the user needs.
	FILE *f = std::fopen(path.c_str(), "wb");
	if (!f) {
		err = path + ": cannot write: " + std::strerror(errno);
		return false;
	}
	std::fclose(f);
	return true;
}

bool make_painter(const CardDocument &doc, double fdpi, std::unique_ptr<Painter> &pt, std::string &err)
{
	try {
		pt = std::make_unique<Painter>(doc, fdpi);
	} catch (const std::exception &e) {
		err = e.what();
		return false;
	}
	return true;
}

// An RGB image surface of the page at dpi, drawn.
SurfacePtr render_surface(const Painter &pt, int page, double dpi)
{
	const cv::Size sz = card_page_size_px(pt.doc, dpi);
	SurfacePtr s(cairo_image_surface_create(CAIRO_FORMAT_RGB24, sz.width, sz.height));
	if (cairo_surface_status(s.get()) != CAIRO_STATUS_SUCCESS)
		return nullptr;
	cairo_t *cr = cairo_create(s.get());
	cairo_scale(cr, dpi / kMmPerInch, dpi / kMmPerInch);
	draw_page(cr, pt, page);
	cairo_destroy(cr);
	cairo_surface_flush(s.get());
	return s;
}

} // namespace

bool cards_write_pdf(const CardDocument &doc, const std::string &path, std::string &err)
{
	if (doc.pages.empty()) {
		err = path + ": the document has no pages";
		return false;
	}
	if (!probe_writable(path, err))
		return false;
	std::unique_ptr<Painter> pt;
	if (!make_painter(doc, kPdfFourierDpi, pt, err))
		return false;
	SurfacePtr s(cairo_pdf_surface_create(path.c_str(), doc.page_w_mm * kPtPerMm, doc.page_h_mm * kPtPerMm));
	if (cairo_surface_status(s.get()) != CAIRO_STATUS_SUCCESS) {
		err = path + ": cannot write: " + cairo_status_to_string(cairo_surface_status(s.get()));
		return false;
	}
	cairo_pdf_surface_set_metadata(s.get(), CAIRO_PDF_METADATA_TITLE,
				       ("divebuddy RoboChat " + cards_file_stem(doc)).c_str());
	cairo_t *cr = cairo_create(s.get());
	cairo_scale(cr, kPtPerMm, kPtPerMm);
	for (int i = 0; i < (int)doc.pages.size(); i++) {
		draw_page(cr, *pt, i);
		cairo_show_page(cr);
	}
	cairo_status_t st = cairo_status(cr);
	cairo_destroy(cr);
	cairo_surface_finish(s.get());
	if (st == CAIRO_STATUS_SUCCESS)
		st = cairo_surface_status(s.get());
	if (st != CAIRO_STATUS_SUCCESS) {
		err = path + ": cannot write: " + cairo_status_to_string(st);
		return false;
	}
	return true;
}

bool cards_write_png(const CardDocument &doc, const std::string &prefix, double dpi, std::vector<std::string> &files,
		     std::string &err)
{
	if (!(dpi >= 30 && dpi <= 1200)) {
		err = "dpi " + fmt_mm(dpi) + ": expected 30..1200";
		return false;
	}
	std::unique_ptr<Painter> pt;
	if (!make_painter(doc, 2 * dpi, pt, err))
		return false;
	for (int i = 0; i < (int)doc.pages.size(); i++) {
		char num[24];
		std::snprintf(num, sizeof num, "-%02d.png", i + 1);
		const std::string path = prefix + num;
		if (!probe_writable(path, err))
			return false;
		SurfacePtr s = render_surface(*pt, i, dpi);
		if (!s) {
			err = path + ": cannot allocate the page image";
			return false;
		}
		cairo_status_t st = cairo_surface_write_to_png(s.get(), path.c_str());
		if (st != CAIRO_STATUS_SUCCESS) {
			err = path + ": cannot write: " + cairo_status_to_string(st);
			return false;
		}
		files.push_back(path);
	}
	return true;
}

cv::Mat cards_render_page(const CardDocument &doc, int page, double dpi)
{
	if (page < 0 || page >= (int)doc.pages.size() || !(dpi >= 30 && dpi <= 1200))
		return {};
	std::unique_ptr<Painter> pt;
	std::string err;
	if (!make_painter(doc, 2 * dpi, pt, err))
		return {};
	SurfacePtr s = render_surface(*pt, page, dpi);
	if (!s)
		return {};
	cv::Mat bgra(cairo_image_surface_get_height(s.get()), cairo_image_surface_get_width(s.get()), CV_8UC4,
		     cairo_image_surface_get_data(s.get()), (size_t)cairo_image_surface_get_stride(s.get()));
	cv::Mat grey;
	cv::cvtColor(bgra, grey, cv::COLOR_BGRA2GRAY);
	return grey;
}

std::string json_string(const std::string &s)
{
	std::string o = "\"";
	for (unsigned char c : s) {
		switch (c) {
		case '"': o += "\\\""; break;
		case '\\': o += "\\\\"; break;
		case '\n': o += "\\n"; break;
		case '\r': o += "\\r"; break;
		case '\t': o += "\\t"; break;
		default:
			if (c < 0x20) {
				char b[8];
				std::snprintf(b, sizeof b, "\\u%04x", c);
				o += b;
			} else {
				o += (char)c;
			}
		}
	}
	return o + "\"";
}

std::string json_number(double v, int decimals)
{
	if (!std::isfinite(v))
		return "null";
	char b[400]; // %.12f of DBL_MAX is 322 characters
	std::snprintf(b, sizeof b, "%.*f", std::clamp(decimals, 0, 12), v);
	if (std::strcmp(b, "-0") == 0 || (b[0] == '-' && std::strspn(b + 1, "0.") == std::strlen(b + 1)))
		return b + 1; // no "-0.00"
	return b;
}

std::string cards_layout_json(const CardDocument &doc, double dpi)
{
	auto pt = [](const cv::Point2d &p, int dec) { return "[" + json_number(p.x, dec) + "," + json_number(p.y, dec) + "]"; };
	std::ostringstream o;
	const cv::Size px = card_page_size_px(doc, dpi);
	o << "{\"layout\":" << json_string(to_string(doc.layout)) << ",\"family\":" << json_string(to_string(doc.family))
	  << ",\"dictionary\":" << json_string(doc.dictionary) << ",\"marker_mm\":" << json_number(doc.params.marker_mm, 3)
	  << ",\"page_mm\":[" << json_number(doc.page_w_mm, 3) << "," << json_number(doc.page_h_mm, 3)
	  << "],\"dpi\":" << json_number(dpi, 1) << ",\"page_px\":[" << px.width << "," << px.height << "],\"pages\":[";
	for (size_t i = 0; i < doc.pages.size(); i++) {
		const CardPage &p = doc.pages[i];
		o << (i ? "," : "") << "{\"page\":" << i + 1 << ",\"back\":" << (p.back ? "true" : "false");
		if (p.group >= 0) {
			o << ",\"group\":" << json_string(card_group_name(p.group)) << ",\"tab_mm\":["
			  << json_number(p.tab_mm.x, 3) << "," << json_number(p.tab_mm.y, 3) << ","
			  << json_number(p.tab_mm.width, 3) << "," << json_number(p.tab_mm.height, 3) << "]";
		}
		o << "}";
	}
	o << "],\"cards\":[";
	for (size_t i = 0; i < doc.cards.size(); i++) {
		const CardPlacement &c = doc.cards[i];
		const auto cp = card_corners_px(c, dpi);
		o << (i ? ",\n" : "\n") << "{\"token\":" << json_string(c.token) << ",\"id\":" << c.id
		  << ",\"group\":" << json_string(card_group_name(c.group)) << ",\"page\":" << c.page + 1
		  << ",\"back\":" << (c.back ? "true" : "false") << ",\"corners_mm\":[";
		for (int k = 0; k < 4; k++)
			o << (k ? "," : "") << pt(c.corners_mm[k], 3);
		o << "],\"corners_px\":[";
		for (int k = 0; k < 4; k++)
			o << (k ? "," : "") << pt(cp[k], 2);
		o << "],\"centre_px\":" << pt(card_centre_px(c, dpi), 2) << "}";
	}
	o << "\n]}\n";
	return o.str();
}

} // namespace db::vision
