// SPDX-License-Identifier: Apache-2.0
//
// The OLED text renderer (firmware/oled.c) on the SSD1306 frame layout: glyph bytes at the right
// place, whole-cell overwrite, clipping at every edge, inverse rows, the gauge; and the PNG of a
// frame from the fake HAL (cairo) and from the simulator (OpenCV), read back pixel by pixel.
#include <gtest/gtest.h>

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "../../firmware/oled.h"
#include "../../sim/oled_png.h"
#include "hal.h"
#include "hal_fake.h"
#include "test_proc.h"

namespace {

using Frame = std::vector<uint8_t>;

Frame blank() { return Frame(HAL_DISPLAY_FB_BYTES, 0); }

std::string hex(const uint8_t *p, int n)
{
	std::string s;
	char b[8];
	for (int i = 0; i < n; i++) {
		std::snprintf(b, sizeof b, "%s%02x", i ? " " : "", p[i]);
		s += b;
	}
	return s;
}

// Bytes of fb that differ from ref, as "index" list (for messages).
std::vector<int> diff(const Frame &a, const Frame &b)
{
	std::vector<int> d;
	for (int i = 0; i < HAL_DISPLAY_FB_BYTES; i++)
		if (a[i] != b[i])
			d.push_back(i);
	return d;
}

TEST(OledText, GlyphAAtOriginIsTheFontsColumnBytes)
{
	Frame fb = blank();
	EXPECT_EQ(oled_text(fb.data(), 0, 0, "A"), 1);
	const uint8_t a[6] = {0x7c, 0x12, 0x11, 0x12, 0x7c, 0x00};
	EXPECT_EQ(hex(fb.data(), 6), hex(a, 6));
	// The same as pixels: the apex of 'A' is x 2, y 0; its crossbar y 4; its feet y 6; row 7 blank.
	EXPECT_EQ(hal_fb_get(fb.data(), 2, 0), 1);
	EXPECT_EQ(hal_fb_get(fb.data(), 0, 0), 0);
	for (int x = 0; x < 5; x++)
		EXPECT_EQ(hal_fb_get(fb.data(), x, 4), 1) << "crossbar x " << x;
	EXPECT_EQ(hal_fb_get(fb.data(), 0, 6), 1);
	EXPECT_EQ(hal_fb_get(fb.data(), 4, 6), 1);
	for (int x = 0; x < 6; x++)
		EXPECT_EQ(hal_fb_get(fb.data(), x, 7), 0) << "blank line under the text, x " << x;
	// Nothing else drawn.
	for (int i = 6; i < HAL_DISPLAY_FB_BYTES; i++)
		ASSERT_EQ(fb[i], 0) << "byte " << i;
}

TEST(OledText, CellAtColumnAndRowIsSixBytesOfItsPage)
{
	Frame fb = blank();
	EXPECT_EQ(oled_text(fb.data(), 3, 2, "Hi"), 5);
	const int at = 2 * HAL_DISPLAY_WIDTH + 3 * OLED_CELL_W;
	EXPECT_EQ(hex(&fb[at], 12), hex(oled_font5x7['H' - OLED_FONT_FIRST], 5) + " 00 " +
					 hex(oled_font5x7['i' - OLED_FONT_FIRST], 5) + " 00");
	Frame ref = blank();
	std::memcpy(&ref[at], &fb[at], 12);
	EXPECT_TRUE(diff(fb, ref).empty()) << "bytes outside the two cells were written";
}

TEST(OledText, ACellIsWrittenWholeSoTextOverwrites)
{
	Frame fb(HAL_DISPLAY_FB_BYTES, 0xff);
	oled_text(fb.data(), 0, 1, " ");
	for (int i = 0; i < 6; i++)
		EXPECT_EQ(fb[HAL_DISPLAY_WIDTH + i], 0) << "column " << i;
	EXPECT_EQ(fb[HAL_DISPLAY_WIDTH + 6], 0xff);
	EXPECT_EQ(fb[0], 0xff) << "row 0 untouched";
	EXPECT_EQ(fb[2 * HAL_DISPLAY_WIDTH], 0xff) << "row 2 untouched";
}

TEST(OledText, ClipsAtTheRightEdgeWithoutWrapping)
{
	Frame fb = blank();
	// Column 20 is x 120..125, column 21 is cut after 2 px (x 126, 127), column 22 is off screen.
	EXPECT_EQ(oled_text(fb.data(), 20, 0, "AMW"), 23);
	EXPECT_EQ(hex(&fb[120], 6), hex(oled_font5x7['A' - OLED_FONT_FIRST], 5) + " 00");
	EXPECT_EQ(hex(&fb[126], 2), hex(oled_font5x7['M' - OLED_FONT_FIRST], 2));
	for (int i = HAL_DISPLAY_WIDTH; i < HAL_DISPLAY_FB_BYTES; i++)
		ASSERT_EQ(fb[i], 0) << "byte " << i << ": text ran onto the next row";
	for (int i = 0; i < 120; i++)
		ASSERT_EQ(fb[i], 0) << "byte " << i;

	// A long line: exactly 21 cells and 2 px, nothing more.
	Frame fb2 = blank();
	std::string line(40, 'W');
	EXPECT_EQ(oled_text(fb2.data(), 0, 7, line.c_str()), 40);
	for (int x = 0; x < HAL_DISPLAY_WIDTH; x++)
		EXPECT_EQ(fb2[7 * HAL_DISPLAY_WIDTH + x], x % 6 == 5 ? 0 : oled_font5x7['W' - OLED_FONT_FIRST][x % 6])
			<< "x " << x;
}

TEST(OledText, ClipsAtTheLeftEdgeAndOffScreenRows)
{
	Frame fb = blank();
	EXPECT_EQ(oled_text(fb.data(), -2, 0, "xyB"), 1);
	EXPECT_EQ(hex(&fb[0], 6), hex(oled_font5x7['B' - OLED_FONT_FIRST], 5) + " 00");
	Frame ref = blank();
	std::memcpy(&ref[0], &fb[0], 6);
	EXPECT_TRUE(diff(fb, ref).empty());

	Frame fb2 = blank();
	oled_text(fb2.data(), 0, -1, "ABC");
	oled_text(fb2.data(), 0, OLED_ROWS, "ABC");
	oled_text(fb2.data(), 1000, 3, "ABC");
	EXPECT_TRUE(diff(fb2, blank()).empty()) << "off-screen text drew something";
}

TEST(OledText, UnprintableBytesAreABox)
{
	Frame fb = blank();
	oled_text(fb.data(), 0, 0, "\t\x7f\xc3");
	for (int c = 0; c < 3; c++)
		EXPECT_EQ(hex(&fb[c * 6], 5), hex(oled_font_unknown, 5)) << "cell " << c;
}

TEST(OledText, FontKeepsTheBottomLineClearAndDrawsEveryPrintable)
{
	for (int ch = OLED_FONT_FIRST; ch <= OLED_FONT_LAST; ch++) {
		int lit = 0;
		for (int i = 0; i < OLED_GLYPH_W; i++) {
			EXPECT_EQ(oled_font5x7[ch - OLED_FONT_FIRST][i] & 0x80, 0) << "'" << (char)ch << "'";
			lit += oled_font5x7[ch - OLED_FONT_FIRST][i] != 0;
		}
		if (ch != ' ') {
			EXPECT_GT(lit, 0) << "'" << (char)ch << "' is empty";
		}
	}
}

TEST(OledText, InvertRowIsInverseVideo)
{
	Frame fb = blank();
	oled_text(fb.data(), 0, 0, "A");
	oled_invert_row(fb.data(), 0);
	EXPECT_EQ(fb[0], (uint8_t)~0x7c);
	EXPECT_EQ(fb[5], 0xff);
	EXPECT_EQ(fb[127], 0xff) << "the whole row, to the edge";
	EXPECT_EQ(fb[128], 0) << "row 1 untouched";
	oled_invert_row(fb.data(), 8); // ignored
	oled_invert_row(fb.data(), -1);
	EXPECT_EQ(fb[128], 0);
}

TEST(OledBar, OutlineAndFillInProportion)
{
	Frame fb = blank();
	oled_bar(fb.data(), 10, 8, 12, 5, 0.5); // inner width 10: 5 columns filled
	for (int x = 10; x < 22; x++) {
		EXPECT_EQ(hal_fb_get(fb.data(), x, 8), 1) << "top edge x " << x;
		EXPECT_EQ(hal_fb_get(fb.data(), x, 12), 1) << "bottom edge x " << x;
	}
	for (int x = 11; x < 21; x++)
		EXPECT_EQ(hal_fb_get(fb.data(), x, 10), x < 16 ? 1 : 0) << "inside x " << x;
	EXPECT_EQ(hal_fb_get(fb.data(), 9, 10), 0);
	EXPECT_EQ(hal_fb_get(fb.data(), 22, 10), 0);

	Frame empty = blank(), full = blank();
	oled_bar(empty.data(), 0, 0, 12, 5, std::nan(""));
	oled_bar(full.data(), 0, 0, 12, 5, 7.0);
	EXPECT_EQ(hal_fb_get(empty.data(), 5, 2), 0);
	EXPECT_EQ(hal_fb_get(full.data(), 10, 2), 1);
	oled_bar(full.data(), 120, 60, 30, 30, 1.0); // clipped, not a crash
}

// Every pixel of a 4x PNG against the frame.
void expect_png_matches(const std::string &path, const Frame &fb)
{
	cv::Mat img = cv::imread(path, cv::IMREAD_GRAYSCALE);
	ASSERT_FALSE(img.empty()) << path << ": not a readable image";
	ASSERT_EQ(img.cols, 512);
	ASSERT_EQ(img.rows, 256);
	int bad = 0;
	for (int y = 0; y < img.rows; y++)
		for (int x = 0; x < img.cols; x++) {
			int want = hal_fb_get(fb.data(), x / 4, y / 4) ? 255 : 0;
			if (img.at<uint8_t>(y, x) != want && bad++ < 5)
				ADD_FAILURE() << path << ": pixel (" << x << ", " << y << ") is " << (int)img.at<uint8_t>(y, x)
					      << ", expected " << want;
		}
	EXPECT_EQ(bad, 0) << "pixels that differ";
}

Frame sample_frame()
{
	Frame fb = blank();
	oled_text(fb.data(), 0, 0, "SWIM   2.4m  87%");
	oled_invert_row(fb.data(), 0);
	oled_text(fb.data(), 0, 3, "Hello, diver!");
	oled_text(fb.data(), 18, 7, "edge");
	oled_bar(fb.data(), 90, 40, 30, 8, 0.3);
	return fb;
}

TEST(OledPng, FakeDisplaySavesTheLastFramePresented)
{
	const hal_board_config bc = {"fake", nullptr, nullptr};
	hal_board board;
	char err[512] = "";
	ASSERT_EQ(hal_board_open(&bc, &board, err), 0) << err;
	hal_fake *f = hal_fake_of(&board);
	ASSERT_NE(f, nullptr);

	Frame fb = sample_frame();
	ASSERT_EQ(hal_display_present(&board.display, fb.data()), 0);
	EXPECT_EQ(f->frames, 1u);
	EXPECT_EQ(std::memcmp(f->fb, fb.data(), HAL_DISPLAY_FB_BYTES), 0) << "the fake keeps the frame";

	dbtest::TempDir t;
	std::string png = t.file("fake.png");
	ASSERT_EQ(hal_fake_display_save_png(f, png.c_str()), 0);
	expect_png_matches(png, fb);
	cv::Mat color = cv::imread(png, cv::IMREAD_COLOR);
	ASSERT_FALSE(color.empty());
	EXPECT_EQ(color.at<cv::Vec3b>(0, 0), cv::Vec3b(255, 255, 255)) << "header: lit is white";

	EXPECT_EQ(hal_fake_display_save_png(f, (t.path + "/no/such/dir/x.png").c_str()), -EIO);
	hal_board_close(&board);
}

TEST(OledPng, SimulatorSavesTheSameImage)
{
	Frame fb = sample_frame();
	dbtest::TempDir t;
	std::string png = t.file("sim.png"), err;
	ASSERT_TRUE(db::sim::oled_save_png(fb.data(), png, err)) << err;
	expect_png_matches(png, fb);

	std::string bad = t.path + "/no/such/dir/x.png";
	EXPECT_FALSE(db::sim::oled_save_png(fb.data(), bad, err));
	EXPECT_NE(err.find(bad), std::string::npos) << err;
}

} // namespace
