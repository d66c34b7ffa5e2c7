/* SPDX-License-Identifier: Apache-2.0 */
#include <errno.h>
#include <string.h>

#include <cairo.h>

#include "fake.h"

static int fake_present(struct hal_display *d, const uint8_t *fb)
{
	struct hal_fake *f = d->priv;
	memcpy(f->fb, fb, HAL_DISPLAY_FB_BYTES);
	f->frames++;
	return 0;
}

int hal_fake_fb_save_png(const uint8_t fb[HAL_DISPLAY_FB_BYTES], const char *path)
{
	const int k = HAL_FAKE_PNG_SCALE;
	cairo_surface_t *s =
		cairo_image_surface_create(CAIRO_FORMAT_RGB24, HAL_DISPLAY_WIDTH * k, HAL_DISPLAY_HEIGHT * k);
	if (cairo_surface_status(s) != CAIRO_STATUS_SUCCESS) {
		cairo_surface_destroy(s);
		return -ENOMEM;
	}
	/* Pixels written directly, not painted: exact squares, no antialiasing to read back around. */
	cairo_surface_flush(s);
	unsigned char *data = cairo_image_surface_get_data(s);
	int stride = cairo_image_surface_get_stride(s);
	for (int y = 0; y < HAL_DISPLAY_HEIGHT * k; y++) {
		uint32_t *row = (uint32_t *)(void *)(data + (size_t)y * (size_t)stride);
		for (int x = 0; x < HAL_DISPLAY_WIDTH * k; x++)
			row[x] = hal_fb_get(fb, x / k, y / k) ? 0xffffffu : 0x000000u;
	}
	cairo_surface_mark_dirty(s);
	cairo_status_t st = cairo_surface_write_to_png(s, path);
	cairo_surface_destroy(s);
	if (st == CAIRO_STATUS_NO_MEMORY)
		return -ENOMEM;
	return st == CAIRO_STATUS_SUCCESS ? 0 : -EIO;
}

int hal_fake_display_save_png(const struct hal_fake *f, const char *path)
{
	return hal_fake_fb_save_png(f->fb, path);
}

static int fake_write_line(struct hal_console *c, const char *line)
{
	struct hal_fake *f = c->priv;
	if (f->console_out_count == HAL_FAKE_QUEUE)
		return -EAGAIN;
	char *dst = f->console_out[f->console_out_count++];
	size_t n = strnlen(line, HAL_CONSOLE_LINE_MAX);
	memcpy(dst, line, n);
	dst[n] = '\0';
	return 0;
}

static int fake_read_line(struct hal_console *c, char *buf, size_t cap)
{
	struct hal_fake *f = c->priv;
	if (!f->console_in_count)
		return -EAGAIN;
	if (!cap)
		return -EINVAL;
	const char *line = f->console_in[f->console_in_head];
	size_t n = strlen(line);
	if (n >= cap)
		n = cap - 1;
	memcpy(buf, line, n);
	buf[n] = '\0';
	f->console_in_head = (f->console_in_head + 1) % HAL_FAKE_QUEUE;
	f->console_in_count--;
	return (int)n;
}

int hal_fake_console_push(struct hal_fake *f, const char *line)
{
	if (f->console_in_count == HAL_FAKE_QUEUE)
		return -ENOSPC;
	unsigned slot = (f->console_in_head + f->console_in_count++) % HAL_FAKE_QUEUE;
	size_t n = strnlen(line, HAL_CONSOLE_LINE_MAX);
	memcpy(f->console_in[slot], line, n);
	f->console_in[slot][n] = '\0';
	return 0;
}

static int fake_link_recv(struct hal_link *l, void *buf, size_t cap)
{
	struct hal_fake *f = l->priv;
	if (!f->link_in_count)
		return -EAGAIN;
	size_t n = f->link_in_len[f->link_in_head];
	if (n > cap)
		n = cap;
	memcpy(buf, f->link_in[f->link_in_head], n);
	f->link_in_head = (f->link_in_head + 1) % HAL_FAKE_QUEUE;
	f->link_in_count--;
	return (int)n;
}

int hal_fake_link_push(struct hal_fake *f, const void *data, size_t len)
{
	if (f->link_in_count == HAL_FAKE_QUEUE || len > HAL_LINK_MTU)
		return -ENOSPC;
	unsigned slot = (f->link_in_head + f->link_in_count++) % HAL_FAKE_QUEUE;
	memcpy(f->link_in[slot], data, len);
	f->link_in_len[slot] = (uint16_t)len;
	return 0;
}

static int fake_link_send(struct hal_link *l, const void *buf, size_t len)
{
	struct hal_fake *f = l->priv;
	if (len > HAL_LINK_MTU)
		return -EMSGSIZE;
	if (f->link_out_count < HAL_FAKE_QUEUE) {
		memcpy(f->link_out[f->link_out_count], buf, len);
		f->link_out_len[f->link_out_count] = (uint16_t)len;
	}
	f->link_out_count++;
	return 0;
}

const struct hal_display_ops fake_display_ops = {.present = fake_present};
const struct hal_console_ops fake_console_ops = {.write_line = fake_write_line, .read_line = fake_read_line};
const struct hal_link_ops fake_link_ops = {.recv = fake_link_recv, .send = fake_link_send};
