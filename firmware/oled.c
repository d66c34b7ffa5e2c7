/* SPDX-License-Identifier: Apache-2.0 */
#include "oled.h"

#include <stdbool.h>
#include <string.h>

void oled_clear(uint8_t fb[HAL_DISPLAY_FB_BYTES])
{
	memset(fb, 0, HAL_DISPLAY_FB_BYTES);
}

static const uint8_t *glyph(unsigned char ch)
{
	if (ch < OLED_FONT_FIRST || ch > OLED_FONT_LAST)
		return oled_font_unknown;
	return oled_font5x7[ch - OLED_FONT_FIRST];
}

int oled_text(uint8_t fb[HAL_DISPLAY_FB_BYTES], int col, int row, const char *s)
{
	int c = col;
	bool on_row = row >= 0 && row < OLED_ROWS;
	uint8_t *page = fb + (on_row ? row : 0) * HAL_DISPLAY_WIDTH;
	for (; *s; s++, c++) {
		/* Off screen nothing is drawn, but the count goes on (the return value). */
		if (!on_row || c < 0 || c >= (HAL_DISPLAY_WIDTH + OLED_CELL_W - 1) / OLED_CELL_W)
			continue;
		const uint8_t *g = glyph((unsigned char)*s);
		int x0 = c * OLED_CELL_W;
		for (int i = 0; i < OLED_CELL_W; i++) {
			int x = x0 + i;
			if (x >= HAL_DISPLAY_WIDTH)
				break;
			page[x] = i < OLED_GLYPH_W ? g[i] : 0;
		}
	}
	return c;
}

void oled_invert_row(uint8_t fb[HAL_DISPLAY_FB_BYTES], int row)
{
	if (row < 0 || row >= OLED_ROWS)
		return;
	uint8_t *page = fb + row * HAL_DISPLAY_WIDTH;
	for (int x = 0; x < HAL_DISPLAY_WIDTH; x++)
		page[x] = (uint8_t)~page[x];
}

void oled_bar(uint8_t fb[HAL_DISPLAY_FB_BYTES], int x, int y, int w, int h, double fraction)
{
	if (w < 2 || h < 2)
		return;
	if (!(fraction > 0)) /* also NaN */
		fraction = 0;
	if (fraction > 1)
		fraction = 1;
	int fill = (int)((w - 2) * fraction + 0.5);
	for (int j = 0; j < h; j++)
		for (int i = 0; i < w; i++) {
			int edge = i == 0 || j == 0 || i == w - 1 || j == h - 1;
			hal_fb_set(fb, x + i, y + j, edge || i - 1 < fill);
		}
}
