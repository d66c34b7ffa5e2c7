// SPDX-License-Identifier: Apache-2.0
//
// The printable RoboChat cards (divebuddy-tags generate): every token config/tokens.ini maps in a
// marker family, laid out either as A4 sheets of labelled cards to cut apart, or as a tabbed
// flipbook the diver carries (thesis §8.1.1.2), and written as PDF (vector) or PNG (one file a
// page).  ArUco and AprilTag markers are drawn as exact squares, one filled rectangle a cell, so a
// printer reproduces their edges at its own resolution; Fourier tags, whose signal is a smooth
// radial grey ramp, are embedded as a high-resolution image.
//
// The layout is computed first (cards_layout) and says where every marker's corners are on its
// page, in mm and, for a PNG of a given dpi, in pixels: the tests photograph the pages and
// compare the detector's corners with these.
//
// The flipbook, as in the thesis' study B: one leaf per pair of tokens of the same group, the
// front on an odd page and the back on the next (print double-sided, flip on the long edge); each
// page has a tab on its outer edge whose height on the edge is the group's (digits, operators,
// parameters, control, commands, dialog), labelled with the group and the two tokens of the leaf,
// so the diver's thumb finds the group and the tab tells which of its leaves holds the token.  The
// back page's tab is mirrored to the other side so that, printed, both sides' tabs coincide.
#ifndef DB_VISION_CARDS_H
#define DB_VISION_CARDS_H

#include <array>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "tokens.h"

namespace db::vision {

enum class CardLayout { Sheet, Flipbook };
const char *to_string(CardLayout l); // "sheet", "flipbook"

// The token groups of the flipbook, in the order of their tabs from the top of the edge.
constexpr int kCardGroups = 6;
// "commands", "parameters", "digits", "operators", "control", "dialog" for 0..kCardGroups-1.
const char *card_group_name(int group);
// A token's group: digits 0..9; PLUS MINUS TIMES DIVIDE LESS GREATER EQUAL; the parameters
// DURATION SPEED DEPTH HEADING and VAR_*; control IF ELSE REPEAT MACRO RUN_MACRO; dialog EXECUTE
// RESET YES NO; every other token is a robot command (the open part of the vocabulary).
int card_group_of(const std::string &token);

struct CardParams {
	// The marker's printed side (mm): the black square of an ArUco or AprilTag marker, the outer
	// diameter of a Fourier tag's black locating ring.  The white quiet zone comes on top.
	double marker_mm = 60; // tunable: 60 mm reads at about 2 m with the robot's camera
	// The dictionaries the cards are printed from (config/tokens.ini's ids are in these).
	int aruco_dictionary = 0; // cv::aruco::DICT_4X4_50
	std::string apriltag_family = "tag36h11";
	// Sheets: A4 portrait, this margin kept free for the printer.
	double sheet_w_mm = 210, sheet_h_mm = 297, sheet_margin_mm = 8;
	// Flipbook pages: A5 portrait, with a tab strip this deep on the outer edge.
	double flip_w_mm = 148, flip_h_mm = 210;
	double tab_depth_mm = 18; // tunable: deep enough for three lines of a thumb-sized label
};

// Page coordinates are mm from the page's top-left corner, x right, y down.
struct CardPlacement {
	MarkerFamily family = MarkerFamily::Aruco;
	int id = -1;
	std::string token;
	int group = 0;	   // card_group_of(token)
	int page = 0;	   // 0-based page of the document
	bool back = false; // flipbook: on the back of its leaf (an even page)
	// The marker's corners: the black square's (Fourier tags: the locating ring's bounding
	// square), the marker's top-left as printed first, then clockwise: TL, TR, BR, BL.
	std::array<cv::Point2d, 4> corners_mm{};
	cv::Point2d centre_mm;
	cv::Rect2d card_mm; // the card's cut outline (sheets) or the leaf's body (flipbook)
};

struct CardPage {
	// Flipbook: the page's tab (on the right of a front page, the left of a back page), its group
	// and its label lines (the group, then the leaf's front and back tokens; "" for a blank back).
	// Sheets: tab_mm empty, group -1.
	cv::Rect2d tab_mm;
	int group = -1;
	std::vector<std::string> tab_lines;
	bool back = false;
};

struct CardDocument {
	CardLayout layout = CardLayout::Sheet;
	MarkerFamily family = MarkerFamily::Aruco;
	std::string dictionary; // "DICT_4X4_50", "tag36h11", "fourier8"
	CardParams params;
	double page_w_mm = 0, page_h_mm = 0;
	std::vector<CardPage> pages;
	std::vector<CardPlacement> cards; // in page order; every mapped id of the family exactly once
};

// The layout of every token tokens maps in family.  False with err on: no token in the family, an
// id the dictionary does not have ("aruco id 60 (PLUS) is not in DICT_4X4_50, which has 50 ids"),
// an unknown dictionary, a marker size that does not fit the page or is not in 10..250 mm.
bool cards_layout(const TokenMap &tokens, MarkerFamily family, CardLayout layout, const CardParams &params,
		  CardDocument &doc, std::string &err);

// The marker corners of a card in a PNG of the document at dpi, in OpenCV's pixel convention
// (pixel centres at integer coordinates, so an edge at x mm is at x / 25.4 * dpi - 0.5).
std::array<cv::Point2d, 4> card_corners_px(const CardPlacement &c, double dpi);
cv::Point2d card_centre_px(const CardPlacement &c, double dpi);
// The size in pixels of the document's pages at dpi (what cards_write_png writes).
cv::Size card_page_size_px(const CardDocument &doc, double dpi);

// "cards-aruco" / "flipbook-apriltag": the stem of the document's files.
std::string cards_file_stem(const CardDocument &doc);

// Write the document as one PDF (vector; Fourier tags as 300 dpi images).  False with err =
// "PATH: cannot write: ..." when the file cannot be written.
bool cards_write_pdf(const CardDocument &doc, const std::string &path, std::string &err);
// Write one PNG a page, PREFIX-01.png, PREFIX-02.png ..., RGB (the tabs are tinted by group), at
// dpi (30..1200); the paths written are appended to files.  False with err naming the file on a
// failure.
bool cards_write_png(const CardDocument &doc, const std::string &prefix, double dpi,
		     std::vector<std::string> &files, std::string &err);
// Render one page (0-based) at dpi as an 8-bit grey image (empty for a bad page or dpi).
cv::Mat cards_render_page(const CardDocument &doc, int page, double dpi);
// The layout as JSON, for tools and tests: one object with the pages and, per card, its token,
// id, page (1-based, as the PNG files count), corners in mm and in pixels at dpi.
std::string cards_layout_json(const CardDocument &doc, double dpi);

// JSON helpers shared with divebuddy-tags: a string with quotes and escapes, a number with fixed
// decimals (non-finite numbers as null).
std::string json_string(const std::string &s);
std::string json_number(double v, int decimals);

} // namespace db::vision

#endif
