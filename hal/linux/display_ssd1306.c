/* SPDX-License-Identifier: Apache-2.0 */
#include "display_ssd1306.h"

#include <errno.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct ssd1306 {
	struct i2c_bus bus;
	struct i2c_bus *io;
	uint8_t addr;
	pthread_mutex_t mu;
	pthread_cond_t wake;
	pthread_t thread;
	bool thread_started, stop;
	bool pending;   /* next[] holds a frame to send */
	bool sending;   /* the worker is on the wire */
	bool failing;   /* the last frame failed */
	uint8_t next[HAL_DISPLAY_FB_BYTES];
	uint8_t wire[HAL_DISPLAY_FB_BYTES];
	struct ssd1306_stats stats;        /* frames_sent, bus_errors: under mu */
	atomic_uint_fast64_t dropped;      /* counted without the lock */
};

static int commands(struct ssd1306 *d, const uint8_t *c, size_t n)
{
	return i2c_bus_write_block(d->io, d->addr, SSD1306_CONTROL_CMD, c, n);
}

/* The whole frame: address window = the screen, then the data in 32-byte blocks. */
static int send_frame(struct ssd1306 *d, const uint8_t *fb)
{
	static const uint8_t window[] = {0x21, 0, HAL_DISPLAY_WIDTH - 1, 0x22, 0, HAL_DISPLAY_HEIGHT / 8 - 1};
	int rc = commands(d, window, sizeof window);
	for (size_t off = 0; !rc && off < HAL_DISPLAY_FB_BYTES; off += I2C_BUS_BLOCK_MAX)
		rc = i2c_bus_write_block(d->io, d->addr, SSD1306_CONTROL_DATA, fb + off, I2C_BUS_BLOCK_MAX);
	return rc;
}

static void *worker(void *arg)
{
	struct ssd1306 *d = arg;
	pthread_mutex_lock(&d->mu);
	for (;;) {
		while (!d->pending && !d->stop)
			pthread_cond_wait(&d->wake, &d->mu);
		if (d->stop)
			break;
		memcpy(d->wire, d->next, sizeof d->wire);
		d->pending = false;
		d->sending = true;
		pthread_mutex_unlock(&d->mu);
		int rc = send_frame(d, d->wire);
		pthread_mutex_lock(&d->mu);
		d->sending = false;
		d->failing = rc != 0;
		if (rc)
			d->stats.bus_errors++;
		else
			d->stats.frames_sent++;
	}
	pthread_mutex_unlock(&d->mu);
	return NULL;
}

int ssd1306_open(struct ssd1306 **out, const struct ssd1306_config *cfg, struct i2c_bus *bus, char *err)
{
	*out = NULL;
	struct ssd1306 *d = calloc(1, sizeof *d);
	if (!d) {
		snprintf(err, 256, "SSD1306: out of memory");
		return -ENOMEM;
	}
	d->addr = cfg->addr ? cfg->addr : SSD1306_ADDR;
	d->bus.fd = -1;
	pthread_mutex_init(&d->mu, NULL);
	pthread_cond_init(&d->wake, NULL);
	if (bus) {
		d->io = bus;
	} else {
		int rc = i2c_dev_open(&d->bus, cfg->bus_path ? cfg->bus_path : "", err);
		if (rc) {
			ssd1306_close(d);
			return rc;
		}
		d->io = &d->bus;
	}
	const uint8_t flip = cfg->flip ? 1 : 0;
	const uint8_t init[] = {
		0xAE,                    /* display off */
		0xD5, 0x80,              /* clock divide, oscillator */
		0xA8, HAL_DISPLAY_HEIGHT - 1, /* multiplex */
		0xD3, 0x00,              /* display offset */
		0x40,                    /* start line 0 */
		0x8D, 0x14,              /* charge pump on (no external VCC) */
		0x20, 0x00,              /* horizontal addressing */
		(uint8_t)(0xA0 | (flip ? 0 : 1)), /* segment remap */
		(uint8_t)(flip ? 0xC0 : 0xC8),    /* COM scan direction */
		0xDA, 0x12,              /* COM pins: alternative, 128x64 */
		0x81, cfg->contrast ? cfg->contrast : 0xCF,
		0xD9, 0xF1,              /* pre-charge */
		0xDB, 0x40,              /* VCOMH deselect */
		0xA4,                    /* show RAM */
		0xA6,                    /* not inverted */
		0xAF,                    /* display on */
	};
	static const uint8_t blank[HAL_DISPLAY_FB_BYTES];
	int rc = commands(d, init, sizeof init);
	if (!rc)
		rc = send_frame(d, blank);
	if (rc) {
		snprintf(err, 256, "SSD1306: no answer at address 0x%02x: %s (wiring, address?)", d->addr,
			 strerror(-rc));
		ssd1306_close(d);
		return -EIO;
	}
	if (pthread_create(&d->thread, NULL, worker, d)) {
		snprintf(err, 256, "SSD1306: cannot start its thread");
		ssd1306_close(d);
		return -EAGAIN;
	}
	d->thread_started = true;
	*out = d;
	return 0;
}

void ssd1306_close(struct ssd1306 *d)
{
	if (!d)
		return;
	if (d->thread_started) {
		pthread_mutex_lock(&d->mu);
		d->stop = true;
		pthread_cond_signal(&d->wake);
		pthread_mutex_unlock(&d->mu);
		pthread_join(d->thread, NULL);
	}
	if (d->io == &d->bus)
		i2c_dev_close(&d->bus);
	pthread_cond_destroy(&d->wake);
	pthread_mutex_destroy(&d->mu);
	free(d);
}

void ssd1306_get_stats(struct ssd1306 *d, struct ssd1306_stats *out)
{
	pthread_mutex_lock(&d->mu);
	*out = d->stats;
	pthread_mutex_unlock(&d->mu);
	out->frames_dropped = atomic_load(&d->dropped);
}

/* The loop's side: never waits for the bus.  The lock is held by the worker only to swap flags
 * and copy a frame (microseconds), never during a transfer; trylock keeps even that off the
 * loop: a busy lock is reported like a frame on the wire. */
static int ssd_present(struct hal_display *h, const uint8_t *fb)
{
	struct ssd1306 *d = h->priv;
	if (pthread_mutex_trylock(&d->mu)) {
		atomic_fetch_add(&d->dropped, 1);
		return -EBUSY;
	}
	int rc = 0;
	if (d->failing) {
		rc = -EIO; /* still try this frame: the display may be back */
	}
	if (d->sending || d->pending) {
		atomic_fetch_add(&d->dropped, 1);
		rc = -EBUSY;
	} else {
		memcpy(d->next, fb, HAL_DISPLAY_FB_BYTES);
		d->pending = true;
		pthread_cond_signal(&d->wake);
	}
	pthread_mutex_unlock(&d->mu);
	return rc;
}

const struct hal_display_ops ssd1306_ops = {
	.present = ssd_present,
};
