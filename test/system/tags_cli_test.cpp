// SPDX-License-Identifier: Apache-2.0
//
// divebuddy-tags as a user runs it: help and usage errors, generating the cards, reading them
// back with `detect` from the PNG and from a photograph-like JPEG of it, bad images, and
// `decode-fourier`.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <sys/stat.h>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "../../vision/cards.h"
#include "../../vision/fourier_tag.h"
#include "test_proc.h"

using dbtest::bin;
using dbtest::run;
using namespace db::vision;

namespace {

std::string tokens_ini()
{
	const char *r = std::getenv("DIVEBUDDY_ROOT");
	return (r && *r ? std::string(r) + "/" : std::string()) + "config/tokens.ini";
}

std::string tags() { return bin("divebuddy-tags"); }

bool exists(const std::string &p)
{
	struct stat st;
	return stat(p.c_str(), &st) == 0 && st.st_size > 0;
}

std::vector<std::string> lines(const std::string &s)
{
	std::vector<std::string> out;
	std::istringstream in(s);
	std::string l;
	while (std::getline(in, l))
		out.push_back(l);
	return out;
}

// The corners the binary printed for a marker: the "corners" array after `"id":ID,`.
bool corners_of(const std::string &line, const std::string &family, int id, std::array<cv::Point2d, 4> &c)
{
	const std::regex re("\"family\":\"" + family + "\",\"dictionary\":\"[^\"]*\",\"id\":" + std::to_string(id) +
			    ",[^\\[]*\"corners\":\\[\\[([-0-9.]+),([-0-9.]+)\\],\\[([-0-9.]+),([-0-9.]+)\\],\\[([-0-9.]+),"
			    "([-0-9.]+)\\],\\[([-0-9.]+),([-0-9.]+)\\]\\]");
	std::smatch m;
	if (!std::regex_search(line, m, re))
		return false;
	for (int k = 0; k < 4; k++)
		c[k] = cv::Point2d(std::stod(m[1 + 2 * k]), std::stod(m[2 + 2 * k]));
	return true;
}

} // namespace

TEST(TagsCli, HelpExitsZero)
{
	for (std::vector<std::string> args : {std::vector<std::string>{"--help"}, {"generate", "--help"}, {"detect", "-h"}}) {
		args.insert(args.begin(), tags());
		auto r = run(args);
		EXPECT_EQ(r.status, 0) << args[1] << ": " << r.err;
		EXPECT_NE(r.out.find("usage: divebuddy-tags generate"), std::string::npos) << r.out;
		EXPECT_NE(r.out.find("decode-fourier"), std::string::npos);
	}
}

TEST(TagsCli, BadCommandLinesExitTwoNamingTheProblem)
{
	dbtest::TempDir t;
	const std::string out = t.file("o");
	const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
		{{}, "give a command"},
		{{"print"}, "unknown command 'print'"},
		{{"--bogus"}, "unknown option '--bogus'"},
		{{"generate", "--bogus", "1", "--out", out}, "unknown option '--bogus'"},
		{{"generate"}, "--out DIR is required"},
		{{"generate", "--out"}, "option '--out' needs a value"},
		{{"generate", "--family", "qr", "--out", out}, "--family 'qr'"},
		{{"generate", "--layout", "tiles", "--out", out}, "--layout 'tiles'"},
		{{"generate", "--format", "svg", "--out", out}, "--format 'svg'"},
		{{"generate", "--marker-mm", "big", "--out", out}, "--marker-mm 'big'"},
		{{"generate", "--marker-mm", "5", "--out", out}, "--marker-mm '5'"},
		{{"generate", "--dpi", "0", "--out", out}, "--dpi '0'"},
		{{"generate", "--dpi", "72x", "--out", out}, "--dpi '72x'"},
		{{"generate", "--out", out, "stray"}, "unexpected argument 'stray'"},
		{{"generate", "--tokens", "/nonexistent.ini", "--out", out}, "/nonexistent.ini: cannot read"},
		{{"generate", "--marker-mm", "200", "--layout", "sheet", "--tokens", tokens_ini(), "--out", out}, "does not fit"},
		{{"detect"}, "give at least one IMAGE"},
		{{"detect", "--families", "qr", "x.png"}, "bad marker family 'qr'"},
		{{"detect", "--families"}, "needs a value"},
		{{"decode-fourier"}, "give at least one IMAGE"},
		{{"decode-fourier", "--families", "all", "x.png"}, "unknown option '--families'"},
	};
	for (const auto &[args, want] : cases) {
		std::vector<std::string> a = args;
		a.insert(a.begin(), tags());
		std::string cmd;
		for (const auto &s : a)
			cmd += s + " ";
		auto r = run(a);
		EXPECT_EQ(r.status, 2) << cmd << "\nstderr: " << r.err;
		EXPECT_NE(r.err.find(want), std::string::npos) << cmd << "\nexpected '" << want << "' in: " << r.err;
		// A configuration problem (the token file, a size the page cannot hold) is explained
		// without the usage text; a command-line one with it.
		const bool config = want == "does not fit" || want.find("cannot read") != std::string::npos;
		EXPECT_EQ(r.err.find("usage:") != std::string::npos, !config) << cmd << ": " << r.err;
	}
	struct stat st;
	EXPECT_NE(stat(out.c_str(), &st), 0) << "a refused command wrote its output folder";
}

TEST(TagsCli, GenerateWritesPdfPngAndLayout)
{
	dbtest::TempDir t;
	const std::string dir = t.file("cards"); // not there yet: generate makes it
	auto r = run({tags(), "generate", "--family", "aruco", "--tokens", tokens_ini(), "--dpi", "100", "--out", dir});
	ASSERT_EQ(r.status, 0) << r.err;
	for (const char *stem : {"cards-aruco", "flipbook-aruco"}) {
		const std::string base = dir + "/" + stem;
		EXPECT_NE(r.out.find("wrote " + base + ".pdf"), std::string::npos) << r.out;
		const std::string pdf = dbtest::slurp(base + ".pdf");
		EXPECT_GT(pdf.size(), 1000u) << base;
		EXPECT_EQ(pdf.rfind("%PDF", 0), 0u) << base;
		EXPECT_NE(pdf.find("%%EOF"), std::string::npos) << base;
		const std::string png = dbtest::slurp(base + "-01.png");
		EXPECT_EQ(png.rfind("\x89PNG", 0), 0u) << base;
		const std::string js = dbtest::slurp(base + ".json");
		EXPECT_NE(js.find("\"corners_px\""), std::string::npos) << base;
		EXPECT_NE(js.find("\"token\":\"FOLLOW_DIVER\""), std::string::npos) << base;
	}
	// 45 cards: 8 A4 sheets of 6; 24 flipbook leaves (odd groups leave a blank back) = 48 pages.
	EXPECT_TRUE(exists(dir + "/cards-aruco-08.png"));
	EXPECT_FALSE(exists(dir + "/cards-aruco-09.png"));
	EXPECT_TRUE(exists(dir + "/flipbook-aruco-48.png"));
	EXPECT_FALSE(exists(dir + "/flipbook-aruco-49.png"));
	EXPECT_FALSE(exists(dir + "/cards-apriltag.pdf"));

	// Only what was asked for; an output path that is a file is an error, not a crash.
	r = run({tags(), "generate", "--family", "fourier", "--layout", "sheet", "--format", "pdf", "--tokens", tokens_ini(),
		 "--out", dir});
	ASSERT_EQ(r.status, 0) << r.err;
	EXPECT_TRUE(exists(dir + "/cards-fourier.pdf"));
	EXPECT_FALSE(exists(dir + "/cards-fourier-01.png"));
	EXPECT_FALSE(exists(dir + "/flipbook-fourier.pdf"));
	r = run({tags(), "generate", "--family", "aruco", "--tokens", tokens_ini(), "--out", dir + "/cards-aruco.pdf"});
	EXPECT_EQ(r.status, 1);
	EXPECT_NE(r.err.find("not a directory"), std::string::npos) << r.err;
	r = run({tags(), "generate", "--family", "aruco", "--tokens", tokens_ini(), "--out", "/nonexistent/deep/dir"});
	EXPECT_EQ(r.status, 1);
	EXPECT_NE(r.err.find("/nonexistent/deep/dir: cannot create"), std::string::npos) << r.err;
}

// The check through the binary: the pages it wrote, read back by its own `detect` from the PNG
// and from a photograph-like JPEG of it (a 30 degree perspective, ink 40 on paper 210, blur,
// noise, JPEG 70), with the right ids, tokens and corners.
TEST(TagsCli, DetectReadsBackTheGeneratedCards)
{
	dbtest::TempDir t;
	const double dpi = 100;
	auto r = run({tags(), "generate", "--family", "all", "--layout", "sheet", "--format", "png", "--tokens",
		      tokens_ini(), "--dpi", "100", "--out", t.path});
	ASSERT_EQ(r.status, 0) << r.err;
	TokenMap tokens;
	std::string err;
	ASSERT_TRUE(tokens.load(tokens_ini(), err)) << err;
	for (MarkerFamily f : {MarkerFamily::Aruco, MarkerFamily::AprilTag, MarkerFamily::Fourier}) {
		CardDocument d;
		ASSERT_TRUE(cards_layout(tokens, f, CardLayout::Sheet, {}, d, err)) << err;
		const std::string page = t.file(cards_file_stem(d) + "-02.png");
		cv::Mat img = cv::imread(page, cv::IMREAD_GRAYSCALE);
		ASSERT_FALSE(img.empty()) << page;
		// The photograph: the page's corners to a trapezoid, as from a camera tilted about 30
		// degrees, at about 55 % of the page's resolution (markers of about 120 px); Fourier
		// tags, whose LSB needs about 200 px with this blur, at about 95 %.
		const double z = f == MarkerFamily::Fourier ? 1.75 : 1.0;
		const cv::Point2f src[4] = {{0, 0}, {(float)img.cols, 0}, {(float)img.cols, (float)img.rows}, {0, (float)img.rows}};
		cv::Point2f dst[4] = {{60, 40}, {440, 20}, {470, 700}, {30, 660}};
		for (auto &p : dst)
			p *= z;
		cv::Matx33d h = cv::getPerspectiveTransform(src, dst);
		cv::Mat small, photo;
		const double a = std::min(1.0, 0.5 * z); // shrink first (area), then warp: no aliasing
		cv::resize(img, small, cv::Size(), a, a, cv::INTER_AREA);
		const double ax = (double)small.cols / img.cols, ay = (double)small.rows / img.rows;
		cv::Matx33d h_small = h * cv::Matx33d(1 / ax, 0, 0.5 / ax - 0.5, 0, 1 / ay, 0.5 / ay - 0.5, 0, 0, 1);
		cv::warpPerspective(small, photo, h_small, cv::Size((int)(500 * z), (int)(720 * z)), cv::INTER_LINEAR,
				    cv::BORDER_CONSTANT, cv::Scalar(90));
		photo.convertTo(photo, CV_8U, 170.0 / 255, 40);
		cv::GaussianBlur(photo, photo, cv::Size(0, 0), 1.0);
		cv::Mat noise(photo.size(), CV_16S);
		cv::RNG rng(7);
		rng.fill(noise, cv::RNG::NORMAL, 0, 3);
		cv::Mat p16;
		photo.convertTo(p16, CV_16S);
		p16 += noise;
		p16.convertTo(photo, CV_8U);
		const std::string jpg = t.file(std::string(to_string(f)) + "-photo.jpg");
		ASSERT_TRUE(cv::imwrite(jpg, photo, {cv::IMWRITE_JPEG_QUALITY, 70}));

		r = run({tags(), "detect", "--tokens", tokens_ini(), page, jpg});
		EXPECT_EQ(r.status, 0) << r.err;
		auto out = lines(r.out);
		ASSERT_EQ(out.size(), 2u) << r.out;
		EXPECT_EQ(out[0].rfind("{\"image\":\"" + page + "\",\"width\":" + std::to_string(img.cols), 0), 0u) << out[0];
		int n = 0;
		for (const auto &c : d.cards) {
			if (c.page != 1)
				continue;
			n++;
			const std::string fam = to_string(f);
			for (int shot = 0; shot < 2; shot++) {
				const std::string what = fam + " " + c.token + (shot ? " in the photograph" : " on the page");
				const std::string want = "\"family\":\"" + fam + "\",\"dictionary\":\"" + d.dictionary + "\",\"id\":" +
							 std::to_string(c.id) + ",\"token\":\"" + c.token + "\"";
				EXPECT_NE(out[shot].find(want), std::string::npos) << what << ": " << out[shot];
				if (f == MarkerFamily::Fourier) {
					EXPECT_NE(out[shot].find(want + ",\"known_bits\":8,\"complete\":true"), std::string::npos)
						<< what;
					continue;
				}
				std::array<cv::Point2d, 4> got;
				ASSERT_TRUE(corners_of(out[shot], fam, c.id, got)) << what << ": " << out[shot];
				const auto truth = card_corners_px(c, dpi);
				for (int k = 0; k < 4; k++) {
					cv::Point2d w = truth[k];
					if (shot) {
						cv::Vec3d q = h * cv::Vec3d(w.x, w.y, 1);
						w = cv::Point2d(q[0] / q[2], q[1] / q[2]);
					}
					EXPECT_LT(cv::norm(got[k] - w), 2.0) << what << " corner " << k << ": " << got[k] << " vs " << w;
				}
			}
		}
		EXPECT_EQ(n, 6);
	}
}

TEST(TagsCli, DetectReportsUnreadableImagesAndGoesOn)
{
	dbtest::TempDir t;
	std::ofstream(t.file("notes.png")) << "this is not a PNG\n";
	std::ofstream(t.file("empty.jpg"));
	cv::Mat card(300, 300, CV_8UC1, cv::Scalar(255));
	fourier_tag_render(12, 240).copyTo(card(cv::Rect(30, 30, 240, 240)));
	ASSERT_TRUE(cv::imwrite(t.file("good.png"), card));
	const std::string weird = t.file("we\"ird\\name.png");
	auto r = run({tags(), "detect", "--tokens", tokens_ini(), t.file("missing.png"), t.file("notes.png"), t.file("empty.jpg"),
		      t.path, weird, t.file("good.png")});
	EXPECT_EQ(r.status, 1) << r.err;
	auto out = lines(r.out);
	ASSERT_EQ(out.size(), 6u) << r.out;
	EXPECT_EQ(out[0], "{\"image\":\"" + t.file("missing.png") + "\",\"error\":\"cannot open: No such file or directory\"}");
	EXPECT_NE(out[1].find("\"error\":\"not an image OpenCV can read\""), std::string::npos) << out[1];
	EXPECT_NE(out[2].find("\"error\""), std::string::npos) << out[2];
	EXPECT_NE(out[3].find("\"error\":\"not a regular file\""), std::string::npos) << out[3];
	EXPECT_NE(out[4].find("we\\\"ird\\\\name.png"), std::string::npos) << out[4]; // escaped
	EXPECT_NE(out[5].find("\"markers\":[{\"family\":\"fourier\",\"dictionary\":\"fourier8\",\"id\":12,\"token\":\"PLUS\""),
		  std::string::npos)
		<< out[5];
	EXPECT_NE(r.err.find(t.file("missing.png") + ": cannot open"), std::string::npos) << r.err;
	EXPECT_NE(r.err.find(t.file("notes.png") + ": not an image"), std::string::npos) << r.err;
}

TEST(TagsCli, DecodeFourierPrintsEveryBitAndThePayload)
{
	dbtest::TempDir t;
	cv::Mat card(300, 300, CV_8UC1, cv::Scalar(255));
	fourier_tag_render(0xD2, 240).copyTo(card(cv::Rect(30, 30, 240, 240)));
	ASSERT_TRUE(cv::imwrite(t.file("d2.png"), card));
	auto r = run({tags(), "generate", "--family", "fourier", "--layout", "sheet", "--format", "png", "--dpi", "100",
		      "--tokens", tokens_ini(), "--out", t.path});
	ASSERT_EQ(r.status, 0) << r.err;
	r = run({tags(), "decode-fourier", "--tokens", tokens_ini(), t.file("d2.png"), t.file("cards-fourier-03.png")});
	EXPECT_EQ(r.status, 0) << r.err;
	auto out = lines(r.out);
	ASSERT_EQ(out.size(), 2u) << r.out;
	EXPECT_NE(out[0].find("\"payload\":210,\"payload_hex\":\"0xD2\",\"known_bits\":8,\"complete\":true,\"token\":null"),
		  std::string::npos)
		<< out[0];
	// 0xD2 = 11010010, MSB first.
	const int want[8] = {1, 1, 0, 1, 0, 0, 1, 0};
	for (int b = 0; b < 8; b++) {
		const std::string s = "{\"bit\":" + std::to_string(7 - b) + ",\"value\":" + std::to_string(want[b]) + ",\"known\":true,";
		EXPECT_NE(out[0].find(s), std::string::npos) << s << " in " << out[0];
	}
	EXPECT_NE(r.err.find("bits 11010010, payload 0xD2 (8/8 known)"), std::string::npos) << r.err;
	// The third sheet: the cards of ids 12..17, PLUS to EQUAL.
	for (const char *tok : {"PLUS", "MINUS", "TIMES", "DIVIDE", "LESS", "GREATER"})
		EXPECT_NE(out[1].find("\"complete\":true,\"token\":\"" + std::string(tok) + "\""), std::string::npos)
			<< tok << " in " << out[1];
}
