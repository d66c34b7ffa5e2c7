/* SPDX-License-Identifier: Apache-2.0 */
/*
 * HAL fake backend, for unit tests: scripted inputs, recorded outputs.  A test opens a board with
 * backend "fake", then reaches the fake's state with hal_fake_of() to script sensors (directly,
 * or per tick from a callback) and to inspect what the code under test commanded.
 */
#ifndef HAL_FAKE_H
#define HAL_FAKE_H

#include <stdbool.h>
#include <stdint.h>

#include "hal.h"

#ifdef __cplusplus
extern "C" {
#endif

#define HAL_FAKE_QUEUE 64

struct hal_fake {
	/* clock: sleep_until(d) sets now_us = d (+ late_us, to script a late wake-up) */
	uint64_t now_us;
	uint64_t late_us;
	unsigned sleeps;
	int sleep_rc;          /* returned by sleep_until when non-zero (e.g. -ESHUTDOWN) */
	void (*on_tick)(struct hal_fake *f, void *user); /* called after each sleep_until */
	void *user;

	/* inputs: what the devices return (rc != 0 is returned instead of data) */
	struct hal_imu_sample imu;
	int imu_rc;
	struct hal_depth_sample depth;
	int depth_rc;
	struct hal_power_sample power; /* battery: 16.4 V until a test changes it */
	int power_rc;
	struct hal_hull_sample hull;   /* 101325 Pa, 25 C, seq 1 until a test changes it */
	int hull_rc;
	struct hal_gps_fix gps;
	int gps_rc;
	int gpio[HAL_GPIO_LINES];
	int gpio_rc[HAL_GPIO_LINES];   /* nonzero: get of that line returns it (-EIO, -ENODEV) */

	/* motors: enable state and the last command per leg, with a count */
	bool motor_enabled[HAL_MOTOR_LEGS];
	struct hal_motor_cmd motor_cmd[HAL_MOTOR_LEGS];
	unsigned motor_cmds[HAL_MOTOR_LEGS];
	struct hal_motor_state motor[HAL_MOTOR_LEGS];
	bool motor_ideal;      /* true (default): the state follows each command at once */

	/* display: the last frame and how many were presented */
	uint8_t fb[HAL_DISPLAY_FB_BYTES];
	unsigned frames;

	/* console: lines written (the oldest kept), and lines waiting to be read */
	char console_out[HAL_FAKE_QUEUE][HAL_CONSOLE_LINE_MAX + 1];
	unsigned console_out_count;
	char console_in[HAL_FAKE_QUEUE][HAL_CONSOLE_LINE_MAX + 1];
	unsigned console_in_head, console_in_count;

	/* link: datagrams to deliver to recv(), and datagrams sent */
	uint8_t link_in[HAL_FAKE_QUEUE][HAL_LINK_MTU];
	uint16_t link_in_len[HAL_FAKE_QUEUE];
	unsigned link_in_head, link_in_count;
	uint8_t link_out[HAL_FAKE_QUEUE][HAL_LINK_MTU];
	uint16_t link_out_len[HAL_FAKE_QUEUE];
	unsigned link_out_count; /* total sent; only the first HAL_FAKE_QUEUE are kept */
};

/* The fake behind a board opened with backend "fake". */
struct hal_fake *hal_fake_of(struct hal_board *b);

/* Queue a datagram for the link's recv().  -ENOSPC when the queue is full. */
int hal_fake_link_push(struct hal_fake *f, const void *data, size_t len);
/* Queue an operator input line.  -ENOSPC when full. */
int hal_fake_console_push(struct hal_fake *f, const char *line);

/* Scale of the PNG of the display: HAL_DISPLAY_WIDTH x HAL_DISPLAY_HEIGHT -> 512 x 256 px. */
#define HAL_FAKE_PNG_SCALE 4
/*
 * Save the last frame presented (f->fb; all dark before the first) as a PNG of
 * HAL_FAKE_PNG_SCALE x the display, lit pixels white (0xffffff) and dark ones black, each display
 * pixel an exact square (no smoothing), so a test can read it back pixel by pixel.  Uses cairo;
 * for tests and tools, never from the control loop.
 * @retval 0
 * @retval -ENOMEM the image could not be made
 * @retval -EIO    the file could not be written (path unwritable, disk full)
 */
int hal_fake_display_save_png(const struct hal_fake *f, const char *path);
/* The same for any frame in the SSD1306 layout of hal_display.h. */
int hal_fake_fb_save_png(const uint8_t fb[HAL_DISPLAY_FB_BYTES], const char *path);

#ifdef __cplusplus
}
#endif
#endif
