/* SPDX-License-Identifier: Apache-2.0 */
/*
 * The 128x64 OLED: an SSD1306 on I2C (address 0x3C).  ssd1306_open() sends the power-up sequence
 * (charge pump on, horizontal addressing, segment and COM remap for the mounting) and starts a
 * worker thread; the hal_display present op (the loop) copies the frame and wakes the worker,
 * which sends it as 32 data blocks of 32 bytes (about 25 ms at 400 kHz).  A frame presented while
 * the previous one is still on the wire is dropped with -EBUSY, as hal_display.h says; a display
 * that stops answering makes present return -EIO until a frame goes through again.
 */
#ifndef HAL_LINUX_DISPLAY_SSD1306_H
#define HAL_LINUX_DISPLAY_SSD1306_H

#include <stdint.h>

#include "hal_display.h"
#include "i2c_bus.h"

#ifdef __cplusplus
extern "C" {
#endif

#define SSD1306_ADDR 0x3C
#define SSD1306_CONTROL_CMD 0x00  /* control byte: the bytes that follow are commands */
#define SSD1306_CONTROL_DATA 0x40 /* ... display data */

struct ssd1306_config {
	const char *bus_path; /* e.g. /dev/i2c-1; ignored when a bus is passed */
	uint8_t addr;         /* 0: SSD1306_ADDR */
	uint8_t contrast;     /* 0: 0xCF */
	int flip;             /* 1: rotate 180 degrees (mounted upside down) */
};

struct ssd1306_stats {
	uint64_t frames_sent;
	uint64_t frames_dropped; /* presented while one was on the wire */
	uint64_t bus_errors;
};

struct ssd1306; /* opaque: the worker thread and the frame buffers live inside */

/* 0, or -errno with err (256 bytes): -EIO the display did not answer the power-up sequence. */
int ssd1306_open(struct ssd1306 **out, const struct ssd1306_config *cfg, struct i2c_bus *bus, char *err);
/* Stop the worker (after the frame on the wire) and free; NULL is fine. */
void ssd1306_close(struct ssd1306 *d);
void ssd1306_get_stats(struct ssd1306 *d, struct ssd1306_stats *out);

/* The hal_display ops (display->priv = the ssd1306). */
extern const struct hal_display_ops ssd1306_ops;

#ifdef __cplusplus
}
#endif
#endif
