// SPDX-License-Identifier: Apache-2.0
// The printable RoboChat cards (vision/cards.h): the layout holds every mapped token once, the
// flipbook's tabs sit by group, bad input is an error, and -- the check -- every card the tool
// prints is detected with the right id after a print-and-photograph transform, its corners where
// the layout said, carried through the same homography.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "../../vision/cards.h"
#include "../../vision/fiducials.h"
#include "test_proc.h"

using namespace db::vision;

namespace {

const MarkerFamily kFamilies[] = {MarkerFamily::Aruco, MarkerFamily::AprilTag, MarkerFamily::Fourier};

std::string root_file(const std::string &rel)
{
	const char *r = std::getenv("DIVEBUDDY_ROOT");
	return r && *r ? std::string(r) + "/" + rel : rel;
}

const TokenMap &shipped_tokens()
{
	static TokenMap m;
	static bool loaded = false;
	if (!loaded) {
		std::string err;
		loaded = m.load(root_file("config/tokens.ini"), err);
		EXPECT_TRUE(loaded) << err;
	}
	return m;
}

std::map<int, std::string> mapped(const TokenMap &t, MarkerFamily f)
{
	std::map<int, std::string> out;
	for (const auto &[k, tok] : t.entries())
		if (k.family == f)
			out[k.id] = tok;
	return out;
}

CardDocument layout_of(MarkerFamily f, CardLayout l, const CardParams &p = {})
{
	CardDocument d;
	std::string err;
	EXPECT_TRUE(cards_layout(shipped_tokens(), f, l, p, d, err)) << to_string(f) << " " << to_string(l) << ": " << err;
	return d;
}

} // namespace

TEST(CardsLayout, EveryMappedTokenAppearsOnceOnItsPage)
{
	for (MarkerFamily f : kFamilies)
		for (CardLayout l : {CardLayout::Sheet, CardLayout::Flipbook}) {
			SCOPED_TRACE(std::string(to_string(f)) + " " + to_string(l));
			CardDocument d = layout_of(f, l);
			const auto want = mapped(shipped_tokens(), f);
			// ArUco's DICT_4X4_50 holds 45 of the tokens (config/tokens.ini); the others all 52.
			ASSERT_EQ(want.size(), f == MarkerFamily::Aruco ? 45u : 52u);
			std::map<int, int> seen;
			for (const auto &c : d.cards) {
				seen[c.id]++;
				ASSERT_TRUE(want.count(c.id)) << "id " << c.id;
				EXPECT_EQ(c.token, want.at(c.id));
				EXPECT_EQ(c.group, card_group_of(c.token));
				ASSERT_GE(c.page, 0);
				ASSERT_LT(c.page, (int)d.pages.size());
				const double side = c.corners_mm[1].x - c.corners_mm[0].x;
				EXPECT_NEAR(side, 60.0, 1e-9);
				// Inside the page with the printer's margin, and inside its own card.
				for (const auto &p : c.corners_mm) {
					EXPECT_GE(p.x, 10.0);
					EXPECT_LE(p.x, d.page_w_mm - 10.0);
					EXPECT_GE(p.y, 10.0);
					EXPECT_LE(p.y, d.page_h_mm - 10.0);
					EXPECT_TRUE(c.card_mm.contains(p) || p == c.card_mm.br()) << c.token;
				}
			}
			for (const auto &[id, n] : want)
				EXPECT_EQ(seen[id], 1) << "id " << id << " (" << n << ")";
			// No two cards overlap on a page.
			for (size_t i = 0; i < d.cards.size(); i++)
				for (size_t j = i + 1; j < d.cards.size(); j++)
					if (d.cards[i].page == d.cards[j].page) {
						EXPECT_LE((d.cards[i].card_mm & d.cards[j].card_mm).area(), 1e-6)
							<< d.cards[i].token << " and " << d.cards[j].token;
					}
			if (l == CardLayout::Sheet) {
				EXPECT_EQ(d.pages.size(), (want.size() + 5) / 6); // six 60 mm cards an A4 sheet
			}
		}
}

TEST(CardsLayout, FlipbookLeavesPairAGroupAndTabsSitByGroup)
{
	CardDocument d = layout_of(MarkerFamily::Aruco, CardLayout::Flipbook);
	ASSERT_EQ(d.pages.size() % 2, 0u);
	std::map<int, cv::Rect2d> tab_of_group;
	for (size_t i = 0; i < d.pages.size(); i++) {
		const CardPage &p = d.pages[i];
		EXPECT_EQ(p.back, i % 2 == 1) << "page " << i + 1;
		ASSERT_GE(p.group, 0);
		ASSERT_LT(p.group, kCardGroups);
		// On the outer edge: the right of a front page, the left of a back page.
		if (p.back)
			EXPECT_NEAR(p.tab_mm.x, 0, 1e-9);
		else
			EXPECT_NEAR(p.tab_mm.br().x, d.page_w_mm, 1e-9);
		if (i % 2 == 1) { // both sides of a leaf: one group, one tab height, the same label
			const CardPage &f = d.pages[i - 1];
			EXPECT_EQ(f.group, p.group);
			EXPECT_EQ(f.tab_mm.y, p.tab_mm.y);
			EXPECT_EQ(f.tab_lines, p.tab_lines);
		}
		auto it = tab_of_group.find(p.group);
		if (it == tab_of_group.end()) {
			tab_of_group[p.group] = p.tab_mm;
		} else {
			EXPECT_EQ(it->second.y, p.tab_mm.y) << "page " << i + 1;
			EXPECT_EQ(it->second.height, p.tab_mm.height);
		}
		ASSERT_EQ(p.tab_lines.size(), 3u);
		EXPECT_EQ(p.tab_lines[0], card_group_name(p.group));
	}
	// Every group of the vocabulary has a tab, and tabs of different groups do not overlap.
	EXPECT_EQ(tab_of_group.size(), (size_t)kCardGroups);
	for (auto a = tab_of_group.begin(); a != tab_of_group.end(); ++a)
		for (auto b = std::next(a); b != tab_of_group.end(); ++b) {
			const double lo = std::max(a->second.y, b->second.y);
			const double hi = std::min(a->second.br().y, b->second.br().y);
			EXPECT_LE(hi - lo, 0) << card_group_name(a->first) << " and " << card_group_name(b->first);
		}
	// Cards: one a page, the page's group, on the side its page says, the tab naming it.
	std::set<int> pages;
	for (const auto &c : d.cards) {
		EXPECT_TRUE(pages.insert(c.page).second) << "two cards on page " << c.page + 1;
		const CardPage &p = d.pages[c.page];
		EXPECT_EQ(c.group, p.group) << c.token;
		EXPECT_EQ(c.back, p.back) << c.token;
		EXPECT_EQ(p.tab_lines[c.back ? 2 : 1], c.token);
		EXPECT_LE((c.card_mm & p.tab_mm).area(), 1e-6) << c.token << ": the card runs into its tab";
	}
	// Groups of the shipped vocabulary.
	EXPECT_STREQ(card_group_name(card_group_of("7")), "digits");
	EXPECT_STREQ(card_group_name(card_group_of("PLUS")), "operators");
	EXPECT_STREQ(card_group_name(card_group_of("VAR_B")), "parameters");
	EXPECT_STREQ(card_group_name(card_group_of("RUN_MACRO")), "control");
	EXPECT_STREQ(card_group_name(card_group_of("YES")), "dialog");
	EXPECT_STREQ(card_group_name(card_group_of("GAIT_SWIM")), "commands");
	EXPECT_STREQ(card_group_name(card_group_of("SOMETHING_NEW")), "commands");
}

TEST(CardsLayout, BadInputIsAnErrorNamingTheProblem)
{
	CardDocument d;
	std::string err;
	CardParams p;
	p.marker_mm = 300;
	EXPECT_FALSE(cards_layout(shipped_tokens(), MarkerFamily::Aruco, CardLayout::Sheet, p, d, err));
	EXPECT_NE(err.find("10..250"), std::string::npos) << err;
	p.marker_mm = 200;
	EXPECT_FALSE(cards_layout(shipped_tokens(), MarkerFamily::Aruco, CardLayout::Sheet, p, d, err));
	EXPECT_NE(err.find("does not fit"), std::string::npos) << err;
	EXPECT_FALSE(cards_layout(shipped_tokens(), MarkerFamily::Aruco, CardLayout::Flipbook, p, d, err));
	EXPECT_NE(err.find("flipbook"), std::string::npos) << err;
	p.marker_mm = std::nan("");
	EXPECT_FALSE(cards_layout(shipped_tokens(), MarkerFamily::Aruco, CardLayout::Sheet, p, d, err));

	TokenMap none, big;
	EXPECT_FALSE(cards_layout(none, MarkerFamily::Fourier, CardLayout::Sheet, {}, d, err));
	EXPECT_NE(err.find("no token"), std::string::npos) << err;
	ASSERT_TRUE(big.parse("[aruco]\n60 = PLUS\n[fourier]\n255 = MINUS\n", "big.ini", err)) << err;
	EXPECT_FALSE(cards_layout(big, MarkerFamily::Aruco, CardLayout::Sheet, {}, d, err));
	EXPECT_NE(err.find("aruco id 60 (PLUS) is not in DICT_4X4_50"), std::string::npos) << err;
	EXPECT_TRUE(cards_layout(big, MarkerFamily::Fourier, CardLayout::Flipbook, {}, d, err)) << err;
	CardParams q;
	q.apriltag_family = "tag99h99";
	EXPECT_FALSE(cards_layout(shipped_tokens(), MarkerFamily::AprilTag, CardLayout::Sheet, q, d, err));
	EXPECT_FALSE(err.empty());
	q = {};
	q.aruco_dictionary = 99;
	EXPECT_FALSE(cards_layout(shipped_tokens(), MarkerFamily::Aruco, CardLayout::Sheet, q, d, err));
	EXPECT_NE(err.find("unknown ArUco dictionary"), std::string::npos) << err;

	// Unwritable output: an error naming the file, nothing thrown, nothing crashed.
	ASSERT_TRUE(cards_layout(big, MarkerFamily::Fourier, CardLayout::Sheet, {}, d, err)) << err;
	std::vector<std::string> files;
	EXPECT_FALSE(cards_write_pdf(d, "/nonexistent-dir/x.pdf", err));
	EXPECT_NE(err.find("/nonexistent-dir/x.pdf"), std::string::npos) << err;
	EXPECT_FALSE(cards_write_png(d, "/nonexistent-dir/x", 150, files, err));
	EXPECT_NE(err.find("/nonexistent-dir/x-01.png"), std::string::npos) << err;
	EXPECT_TRUE(files.empty());
	dbtest::TempDir t;
	EXPECT_FALSE(cards_write_png(d, t.file("x"), 5, files, err));
	EXPECT_NE(err.find("dpi"), std::string::npos) << err;
	EXPECT_FALSE(cards_write_pdf(CardDocument{}, t.file("empty.pdf"), err));
	EXPECT_TRUE(cards_render_page(d, 7, 150).empty());
	EXPECT_TRUE(cards_render_page(d, 0, 0).empty());

	EXPECT_EQ(json_string("a\"b\\c\n\x01"), "\"a\\\"b\\\\c\\n\\u0001\"");
	EXPECT_EQ(json_number(-0.0001, 2), "0.00");
	EXPECT_EQ(json_number(1.0 / 0.0, 2), "null");
}

TEST(CardsLayout, PdfAndPngFilesAndTheLayoutJson)
{
	dbtest::TempDir t;
	CardDocument d = layout_of(MarkerFamily::AprilTag, CardLayout::Flipbook);
	std::string err;
	ASSERT_TRUE(cards_write_pdf(d, t.file("f.pdf"), err)) << err;
	const std::string pdf = dbtest::slurp(t.file("f.pdf"));
	EXPECT_EQ(pdf.rfind("%PDF", 0), 0u);
	// One page object a page.
	size_t pages = 0;
	for (size_t at = 0; (at = pdf.find("/Type /Page\n", at)) != std::string::npos; at++)
		pages++;
	if (pages == 0)
		for (size_t at = 0; (at = pdf.find("/Type /Page ", at)) != std::string::npos; at++)
			pages++;
	EXPECT_EQ(pages, d.pages.size());
	std::vector<std::string> files;
	ASSERT_TRUE(cards_write_png(d, t.file("f"), 100, files, err)) << err;
	ASSERT_EQ(files.size(), d.pages.size());
	EXPECT_EQ(files[0], t.file("f-01.png"));
	cv::Mat img = cv::imread(files[3], cv::IMREAD_UNCHANGED);
	ASSERT_FALSE(img.empty());
	EXPECT_EQ(img.size(), card_page_size_px(d, 100));
	const std::string js = cards_layout_json(d, 100);
	EXPECT_NE(js.find("\"token\":\"PLUS\""), std::string::npos);
	EXPECT_NE(js.find("\"corners_px\""), std::string::npos);
	EXPECT_NE(js.find("\"group\":\"operators\""), std::string::npos);
}

// Detected on the page as rendered, with no transform: the layout's pixel corners are where the
// detector puts them (this pins the mm -> pixel convention the photograph check relies on).
TEST(CardsRender, UnwarpedPageCornersAreTheLayouts)
{
	for (MarkerFamily f : {MarkerFamily::Aruco, MarkerFamily::AprilTag}) {
		CardDocument d = layout_of(f, CardLayout::Sheet);
		cv::Mat page = cards_render_page(d, 0, 100);
		ASSERT_FALSE(page.empty());
		FiducialConfig cfg;
		cfg.use_aruco = f == MarkerFamily::Aruco, cfg.use_apriltag = f == MarkerFamily::AprilTag, cfg.use_fourier = false;
		Fiducials fid(cfg);
		auto found = fid.detect(page);
		int n = 0;
		cv::Point2d bias(0, 0);
		double worst = 0;
		for (const auto &c : d.cards) {
			if (c.page != 0)
				continue;
			n++;
			auto want = card_corners_px(c, 100);
			auto it = std::find_if(found.begin(), found.end(), [&](const Marker &m) { return m.id == c.id; });
			ASSERT_NE(it, found.end()) << to_string(f) << " " << c.token;
			for (int k = 0; k < 4; k++) {
				const cv::Point2d e = cv::Point2d(it->corners[k]) - want[k];
				bias += e;
				worst = std::max(worst, cv::norm(e));
				EXPECT_LT(cv::norm(e), 1.0)
					<< to_string(f) << " " << c.token << " corner " << k << ": " << it->corners[k] << " vs " << want[k];
			}
		}
		EXPECT_EQ(n, 6);
		std::printf("[ RESULT   ] %s unwarped at 100 dpi: worst corner %.2f px, mean offset (%.2f, %.2f) px\n",
			    to_string(f), worst, bias.x / (4 * n), bias.y / (4 * n));
	}
	// The quiet zone: white all round every marker, at least 6 mm (0.6 of a 4x4 ArUco cell).
	for (MarkerFamily f : kFamilies)
		for (CardLayout l : {CardLayout::Sheet, CardLayout::Flipbook}) {
			CardDocument d = layout_of(f, l);
			for (int pg : {0, 1}) {
				cv::Mat page = cards_render_page(d, pg, 100);
				ASSERT_FALSE(page.empty());
				for (const auto &c : d.cards) {
					if (c.page != pg)
						continue;
					const double s = 100 / 25.4, q = 6 * s;
					const auto cp = card_corners_px(c, 100);
					cv::Rect outer((int)std::floor(cp[0].x - q), (int)std::floor(cp[0].y - q),
						       (int)std::ceil(cp[2].x - cp[0].x + 2 * q), (int)std::ceil(cp[2].y - cp[0].y + 2 * q));
					cv::Mat mask(page.size(), CV_8U, cv::Scalar(0));
					cv::rectangle(mask, outer, cv::Scalar(255), cv::FILLED);
					if (f == MarkerFamily::Fourier)
						cv::circle(mask, card_centre_px(c, 100), (int)std::ceil((cp[1].x - cp[0].x) / 2 + 2), cv::Scalar(0),
							   cv::FILLED);
					else
						cv::rectangle(mask, cv::Rect((int)cp[0].x - 1, (int)cp[0].y - 1, (int)(cp[1].x - cp[0].x) + 3,
									     (int)(cp[2].y - cp[1].y) + 3),
							      cv::Scalar(0), cv::FILLED);
					double lo = 0;
					cv::minMaxLoc(page, &lo, nullptr, nullptr, nullptr, mask);
					EXPECT_GE(lo, 250) << to_string(f) << " " << to_string(l) << " " << c.token
							   << ": something printed in the quiet zone";
				}
			}
		}
}

// ---- the print-and-photograph check ----------------------------------------------------------

namespace {

// A camera's view of a printed page: a 640 x 480 frame, focal length 1000 px (a 35 degree field,
// a phone or the robot's camera a few tens of cm from the card), perspective from 20-35 degrees
// off the page's normal at any roll, the marker 60-150 px across (Fourier tags 200-240 px: with
// blur sigma 1 the LSB's band needs that to be known, see below), a slight radial distortion
// in half the shots, ink at ~40 and paper at ~210 grey, an illumination gradient of 15-30 %,
// blur sigma 1, noise sigma 3, JPEG at quality 70.
//
// Measured while choosing these (docs/vision.md): with a 600 px focal length (the camera half as
// far away, so stronger perspective across the tag) or Fourier tags over 260 px, the Fourier
// decoder reported some tags complete with low bits wrong (payload 7 read as 0); at 170-210 px
// with sigma 1 about a fifth of the Fourier tags lost their LSB (7 bits known, none wrong).
struct Photo {
	cv::Mat image;
	cv::Matx33d h; // page px -> undistorted image px
	double k1 = 0; // radial distortion (normalised by the focal length)
	cv::Point2d c; // principal point
	double f = 0;

	// Where a page pixel lands in the photograph.
	cv::Point2d project(const cv::Point2d &page_px) const
	{
		cv::Vec3d q = h * cv::Vec3d(page_px.x, page_px.y, 1);
		cv::Point2d u(q[0] / q[2], q[1] / q[2]), d = u;
		for (int i = 0; i < 20; i++) { // invert u = c + (d - c)(1 + k1 |d - c|^2 / f^2)
			const cv::Point2d v = d - c;
			d = c + (u - c) * (1.0 / (1 + k1 * (v.dot(v)) / (f * f)));
		}
		return d;
	}
};

cv::Matx33d rotation(const cv::Vec3d &axis_angle)
{
	cv::Mat r;
	cv::Rodrigues(cv::Mat(axis_angle), r);
	return cv::Matx33d(r);
}

Photo photograph(const cv::Mat &page, const cv::Point2d &marker_centre_px, double marker_side_px, double target_px,
		 cv::RNG &rng)
{
	Photo ph;
	const cv::Size out(640, 480);
	ph.f = 1000;
	ph.c = cv::Point2d(out.width / 2.0 - 0.5, out.height / 2.0 - 0.5);
	const double tilt = rng.uniform(20.0, 35.0) * CV_PI / 180, axis = rng.uniform(0.0, CV_PI * 2);
	const double roll = rng.uniform(-CV_PI, CV_PI);
	const cv::Matx33d R = rotation(cv::Vec3d(std::cos(axis), std::sin(axis), 0) * tilt) * rotation(cv::Vec3d(0, 0, roll));
	// Page px relative to the marker's centre, at the distance that gives target_px a side.
	const double z = ph.f * marker_side_px / target_px;
	// The marker up to 90 px left or right of the frame's centre and 50 px up or down.
	const cv::Vec3d t(rng.uniform(-90.0, 90.0) * z / ph.f, rng.uniform(-50.0, 50.0) * z / ph.f, z);
	const cv::Matx33d K(ph.f, 0, ph.c.x, 0, ph.f, ph.c.y, 0, 0, 1);
	const cv::Matx33d Rt(R(0, 0), R(0, 1), t[0], R(1, 0), R(1, 1), t[1], R(2, 0), R(2, 1), t[2]);
	const cv::Matx33d S(1, 0, -marker_centre_px.x, 0, 1, -marker_centre_px.y, 0, 0, 1);
	ph.h = K * Rt * S;
	ph.k1 = rng.uniform(0, 2) ? rng.uniform(-0.08, 0.08) : 0;
	// Shrink the page first (area averaging, as a sensor integrates) to about twice the photo's
	// scale, so the bilinear warp does not alias.
	const double scale = target_px / marker_side_px, a = std::min(1.0, 2 * scale);
	cv::Mat small;
	cv::resize(page, small, cv::Size(), a, a, cv::INTER_AREA);
	const double ax = (double)small.cols / page.cols, ay = (double)small.rows / page.rows;
	// small px u' = (u + 0.5) a - 0.5
	const cv::Matx33d A(ax, 0, 0.5 * ax - 0.5, 0, ay, 0.5 * ay - 0.5, 0, 0, 1);
	const cv::Matx33d inv = A * ph.h.inv();
	cv::Mat mx(out, CV_32F), my(out, CV_32F);
	for (int y = 0; y < out.height; y++)
		for (int x = 0; x < out.width; x++) {
			const cv::Point2d v = cv::Point2d(x, y) - ph.c;
			const cv::Point2d u = ph.c + v * (1 + ph.k1 * v.dot(v) / (ph.f * ph.f));
			cv::Vec3d q = inv * cv::Vec3d(u.x, u.y, 1);
			mx.at<float>(y, x) = (float)(q[0] / q[2]);
			my.at<float>(y, x) = (float)(q[1] / q[2]);
		}
	cv::Mat warped;
	cv::remap(small, warped, mx, my, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(90));
	// Paper and ink, and light falling off across the frame.
	cv::Mat g;
	warped.convertTo(g, CV_32F, (210.0 - 40.0) / 255.0, 40.0);
	const double ga = rng.uniform(0.0, CV_PI * 2), depth = rng.uniform(0.15, 0.3), level = rng.uniform(0.85, 1.0);
	for (int y = 0; y < out.height; y++)
		for (int x = 0; x < out.width; x++) {
			const double s = ((x - ph.c.x) * std::cos(ga) + (y - ph.c.y) * std::sin(ga)) / (out.width / 2.0);
			g.at<float>(y, x) *= (float)(level * (1 + depth * std::clamp(s, -1.0, 1.0)));
		}
	cv::GaussianBlur(g, g, cv::Size(0, 0), 1.0);
	cv::Mat noise(out, CV_32F);
	rng.fill(noise, cv::RNG::NORMAL, 0, 3.0);
	g += noise;
	cv::Mat u8;
	g.convertTo(u8, CV_8U);
	std::vector<uchar> jpg;
	cv::imencode(".jpg", u8, jpg, {cv::IMWRITE_JPEG_QUALITY, 70});
	ph.image = cv::imdecode(jpg, cv::IMREAD_GRAYSCALE);
	return ph;
}

struct FamilyResult {
	int total = 0, found = 0;
	double worst_corner_px = 0, worst_centre_px = 0, worst_centre0_px = 0; // centre0: Fourier payload 0
};

FamilyResult print_and_photograph(MarkerFamily family, uint64_t seed)
{
	FamilyResult r;
	const double dpi = 150;
	dbtest::TempDir t;
	cv::RNG rng(seed);
	FiducialConfig cfg;
	cfg.use_aruco = family == MarkerFamily::Aruco;
	cfg.use_apriltag = family == MarkerFamily::AprilTag;
	cfg.use_fourier = family == MarkerFamily::Fourier;
	Fiducials fid(cfg);
	for (CardLayout l : {CardLayout::Sheet, CardLayout::Flipbook}) {
		CardDocument d = layout_of(family, l);
		std::vector<std::string> files;
		std::string err;
		EXPECT_TRUE(cards_write_png(d, t.file(cards_file_stem(d)), dpi, files, err)) << err;
		if (files.size() != d.pages.size())
			return r;
		for (size_t p = 0; p < files.size(); p++) {
			cv::Mat page = cv::imread(files[p], cv::IMREAD_GRAYSCALE);
			EXPECT_EQ(page.size(), card_page_size_px(d, dpi)) << files[p];
			for (const CardPlacement &c : d.cards) {
				if (c.page != (int)p)
					continue;
				r.total++;
				const auto truth = card_corners_px(c, dpi);
				const double side = cv::norm(truth[1] - truth[0]);
				const double target = family == MarkerFamily::Fourier ? rng.uniform(200.0, 240.0) : rng.uniform(60.0, 150.0);
				Photo ph = photograph(page, card_centre_px(c, dpi), side, target, rng);
				const std::string what = std::string(to_string(family)) + " " + to_string(l) + " page " +
							 std::to_string(p + 1) + " " + c.token + " (id " + std::to_string(c.id) + ")";
				cv::Point2d want_c = ph.project(card_centre_px(c, dpi));
				std::array<cv::Point2d, 4> want;
				for (int k = 0; k < 4; k++)
					want[k] = ph.project(truth[k]);
				const Marker *best = nullptr;
				const std::vector<Marker> seen = fid.detect(ph.image); // best points into it
				for (const Marker &m : seen) {
					const double dc = cv::norm(cv::Point2d(m.centre) - want_c);
					if (dc < target / 3) { // a detection on this card
						// A partial Fourier read gives the known high bits only; they must agree.
						const int drop = m.family == MarkerFamily::Fourier ? 8 - m.known_bits : 0;
						EXPECT_EQ(m.id >> drop, c.id >> drop)
							<< what << ": read as id " << m.id << " (" << (m.complete ? "complete" : "partial")
							<< ", " << m.known_bits << " bits known)";
						if ((m.id >> drop) == (c.id >> drop))
							best = &m;
					}
				}
				if (!best) {
					ADD_FAILURE() << what << ": not found (marker " << target << " px)";
					continue;
				}
				if (family == MarkerFamily::Fourier) {
					EXPECT_TRUE(best->complete) << what << ": " << best->known_bits << " bits known";
					if (!best->complete)
						continue;
				}
				r.found++;
				const double dc = cv::norm(cv::Point2d(best->centre) - want_c);
				if (c.id != 0 || family != MarkerFamily::Fourier)
					r.worst_centre_px = std::max(r.worst_centre_px, dc);
				if (family == MarkerFamily::Fourier) {
					// A circle's corners are the fitted ellipse's box, not the square's image: the
					// centre is the check.  Payload 0 has a flat data disc, which leaves the
					// decoder's perspective correction of the centre nothing to align (measured up
					// to 6 px, 3 % of the tag); every other payload within 2 px.
					if (c.id == 0) {
						r.worst_centre0_px = std::max(r.worst_centre0_px, dc);
						EXPECT_LT(dc, 0.04 * best->side_px) << what << ": centre " << best->centre << " vs " << want_c;
						continue;
					}
					EXPECT_LT(dc, 2.0) << what << ": centre " << best->centre << " vs " << want_c;
				} else {
					for (int k = 0; k < 4; k++) {
						const double e = cv::norm(cv::Point2d(best->corners[k]) - want[k]);
						r.worst_corner_px = std::max(r.worst_corner_px, e);
						EXPECT_LT(e, 2.0) << what << " corner " << k << ": " << best->corners[k] << " vs " << want[k];
					}
				}
			}
		}
	}
	std::printf("[ RESULT   ] %s: %d/%d cards read back, worst corner %.2f px, worst centre %.2f px%s\n", to_string(family),
		    r.found, r.total, r.worst_corner_px, r.worst_centre_px,
		    family == MarkerFamily::Fourier ? (" (payload 0: " + std::to_string(r.worst_centre0_px).substr(0, 4) + " px)").c_str()
						    : "");
	return r;
}

} // namespace

TEST(CardsPrintAndPhotograph, EveryArucoCardReadsBack)
{
	FamilyResult r = print_and_photograph(MarkerFamily::Aruco, 0xC0FFEE01);
	EXPECT_EQ(r.total, 90); // 45 on the sheets, 45 in the flipbook
	EXPECT_EQ(r.found, r.total);
}

TEST(CardsPrintAndPhotograph, EveryAprilTagCardReadsBack)
{
	FamilyResult r = print_and_photograph(MarkerFamily::AprilTag, 0xC0FFEE02);
	EXPECT_EQ(r.total, 104); // 52 on the sheets, 52 in the flipbook
	EXPECT_EQ(r.found, r.total);
}

TEST(CardsPrintAndPhotograph, EveryFourierCardReadsBackInFull)
{
	FamilyResult r = print_and_photograph(MarkerFamily::Fourier, 0xC0FFEE03);
	EXPECT_EQ(r.total, 104);
	EXPECT_EQ(r.found, r.total);
}
