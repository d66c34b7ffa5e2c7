/* SPDX-License-Identifier: Apache-2.0 */
/*
 * Text on the operator OLED: draws into a 128x64 frame in the SSD1306 layout of hal_display.h
 * (8 pages of 128 columns, one byte per column per page, bit 0 the top row of the page).
 *
 * Text lives on a grid of OLED_ROWS rows of 8 px (one row = one SSD1306 page) by OLED_COLS
 * columns of 6 px (a 5x7 glyph and one blank column; 21 x 6 = 126 px, the last 2 px stay free).
 * Because a text row is exactly one page, a glyph cell is six whole bytes of the frame: drawing a
 * character writes its cell whole (lit and unlit pixels), so text overwrites what was there.
 *
 * Pure functions on a caller-owned frame (HAL_DISPLAY_FB_BYTES bytes): no allocation, no state,
 * no clock.  Bounded cost: a call touches at most one row (or the rectangle it is given).
 */
#ifndef FW_OLED_H
#define FW_OLED_H

#include <stdint.h>

#include "hal_display.h"

#ifdef __cplusplus
extern "C" {
#endif

#define OLED_GLYPH_W 5				     /* px of a glyph, without its spacing */
#define OLED_CELL_W (OLED_GLYPH_W + 1)		     /* px per text column */
#define OLED_CELL_H 8				     /* px per text row (one page) */
#define OLED_COLS (HAL_DISPLAY_WIDTH / OLED_CELL_W)  /* 21 */
#define OLED_ROWS (HAL_DISPLAY_HEIGHT / OLED_CELL_H) /* 8 */

/*
 * The font: printable ASCII 0x20..0x7e, 5 column bytes per glyph, bit 0 the top row, bit 7 always
 * clear (so a row keeps one blank pixel line under the text).  Any other byte is drawn as
 * oled_font_unknown (an empty box).  Defined in font5x7.c.
 */
#define OLED_FONT_FIRST 0x20
#define OLED_FONT_LAST 0x7e
extern const uint8_t oled_font5x7[OLED_FONT_LAST - OLED_FONT_FIRST + 1][OLED_GLYPH_W];
extern const uint8_t oled_font_unknown[OLED_GLYPH_W];

/* All pixels off. */
void oled_clear(uint8_t fb[HAL_DISPLAY_FB_BYTES]);

/*
 * Draw s (NUL-terminated) from text cell (col, row) rightwards; no wrapping.  Cells off the
 * screen are skipped and a cell cut by the edge is drawn clipped, so any col (even negative) is
 * safe; a row outside 0..OLED_ROWS-1 draws nothing.
 * Returns the column after the last character (col + strlen(s)), for chaining.
 */
int oled_text(uint8_t fb[HAL_DISPLAY_FB_BYTES], int col, int row, const char *s);

/* Invert a whole text row (128 px x 8 px): draw the text, then invert, for inverse video. */
void oled_invert_row(uint8_t fb[HAL_DISPLAY_FB_BYTES], int row);

/*
 * A gauge: a 1 px outline of w x h px with its top-left corner at pixel (x, y), filled from the
 * left in proportion to fraction (clamped to 0..1; NaN draws it empty).  Pixels off the screen
 * are ignored.  For battery or depth, e.g. oled_bar(fb, 98, 1, 28, 6, battery_frac).
 */
void oled_bar(uint8_t fb[HAL_DISPLAY_FB_BYTES], int x, int y, int w, int h, double fraction);

#ifdef __cplusplus
}
#endif
#endif
