/* SPDX-License-Identifier: Apache-2.0 */
#include "gps_gpsd.h"

#include <errno.h>
#include <gps.h>
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define WAIT_US 200000     /* the worker notices a close within this */
#define RECONNECT_S 1

struct gps_gpsd {
	char host[64], port[16];
	uint64_t stale_us;
	struct hal_clock *clock;
	pthread_t thread;
	bool thread_started;
	atomic_bool stop;
	pthread_mutex_t mu;       /* the fields below; the loop only ever trylocks it */
	bool connected;
	struct hal_gps_fix fix;   /* the latest 2D/3D fix, stamped on the HAL clock */
	bool have_fix;
	double hdop;              /* the last one gpsd reported (NaN before) */
	struct gps_gpsd_stats stats;
	/* The reader's own copy (the loop thread only), for a tick on which the lock is taken. */
	bool r_connected, r_have;
	struct hal_gps_fix r_fix;
};

static uint64_t now_us(struct gps_gpsd *g)
{
	uint64_t t = 0;
	(void)hal_clock_now(g->clock, &t);
	return t;
}

static void set_connected(struct gps_gpsd *g, bool on)
{
	pthread_mutex_lock(&g->mu);
	if (on)
		g->stats.connects++;
	else if (g->connected)
		g->stats.disconnects++;
	g->connected = on;
	pthread_mutex_unlock(&g->mu);
}

static void take(struct gps_gpsd *g, const struct gps_data_t *d)
{
	/* gpsd reports dilution of precision apart from the position (SKY, not TPV); libgps keeps
	 * the last DOPs in d->dop (NaN until one came): take them whenever they are there. */
	if (isfinite(d->dop.hdop) && d->dop.hdop != g->hdop) {
		pthread_mutex_lock(&g->mu);
		g->hdop = d->dop.hdop;
		g->fix.hdop = d->dop.hdop;
		pthread_mutex_unlock(&g->mu);
	}
	if (!(d->set & MODE_SET))
		return;
	pthread_mutex_lock(&g->mu);
	if (d->fix.mode >= MODE_2D && isfinite(d->fix.latitude) && isfinite(d->fix.longitude)) {
		g->fix.fix = d->fix.mode >= MODE_3D ? HAL_GPS_FIX_3D : HAL_GPS_FIX_2D;
		g->fix.lat_deg = d->fix.latitude;
		g->fix.lon_deg = d->fix.longitude;
		g->fix.alt_m = d->fix.mode >= MODE_3D && isfinite(d->fix.altMSL) ? d->fix.altMSL : NAN;
		g->fix.hdop = g->hdop;
		g->fix.timestamp_us = now_us(g);
		g->have_fix = true;
		g->stats.reports++;
	} else {
		g->have_fix = false; /* the receiver says it lost the fix: believe it at once */
		g->stats.no_fix++;
	}
	pthread_mutex_unlock(&g->mu);
}

static void *worker(void *arg)
{
	struct gps_gpsd *g = arg;
	/* A write to a socket gpsd has closed raises SIGPIPE in the writing thread: block it here
	 * so the write fails with EPIPE instead of killing the control stack. */
	sigset_t pipe;
	sigemptyset(&pipe);
	sigaddset(&pipe, SIGPIPE);
	pthread_sigmask(SIG_BLOCK, &pipe, NULL);
	while (!atomic_load(&g->stop)) {
		struct gps_data_t d;
		memset(&d, 0, sizeof d);
		if (gps_open(g->host, g->port, &d) != 0) {
			for (int i = 0; i < RECONNECT_S * 10 && !atomic_load(&g->stop); i++)
				nanosleep(&(struct timespec){0, 100000000}, NULL);
			continue;
		}
		(void)gps_stream(&d, WATCH_ENABLE | WATCH_JSON, NULL);
		set_connected(g, true);
		bool lost = false;
		while (!atomic_load(&g->stop)) {
			if (!gps_waiting(&d, WAIT_US))
				continue;
			d.set = 0; /* libgps only clears PACKET_SET: what is set now came in this message */
			if (gps_read(&d, NULL, 0) < 0) {
				lost = true; /* gpsd closed the socket */
				break;
			}
			take(g, &d);
		}
		set_connected(g, false);
		if (!lost)
			(void)gps_stream(&d, WATCH_DISABLE, NULL);
		(void)gps_close(&d);
	}
	return NULL;
}

int gps_gpsd_open(struct gps_gpsd **out, const struct gps_gpsd_config *cfg, struct hal_clock *clock, char *err)
{
	*out = NULL;
	struct gps_gpsd *g = calloc(1, sizeof *g);
	if (!g) {
		snprintf(err, 256, "gpsd: out of memory");
		return -ENOMEM;
	}
	snprintf(g->host, sizeof g->host, "%s", cfg->host ? cfg->host : "localhost");
	snprintf(g->port, sizeof g->port, "%s", cfg->port ? cfg->port : DEFAULT_GPSD_PORT);
	g->stale_us = (uint64_t)llround((cfg->stale_s > 0 ? cfg->stale_s : 3.0) * 1e6);
	g->clock = clock;
	g->hdop = NAN;
	pthread_mutex_init(&g->mu, NULL);
	if (pthread_create(&g->thread, NULL, worker, g)) {
		snprintf(err, 256, "gpsd: cannot start the client thread");
		pthread_mutex_destroy(&g->mu);
		free(g);
		return -EAGAIN;
	}
	g->thread_started = true;
	*out = g;
	return 0;
}

void gps_gpsd_close(struct gps_gpsd *g)
{
	if (!g)
		return;
	atomic_store(&g->stop, true);
	if (g->thread_started)
		pthread_join(g->thread, NULL);
	pthread_mutex_destroy(&g->mu);
	free(g);
}

void gps_gpsd_get_stats(struct gps_gpsd *g, struct gps_gpsd_stats *out)
{
	pthread_mutex_lock(&g->mu);
	*out = g->stats;
	pthread_mutex_unlock(&g->mu);
}

static int gpsd_read(struct hal_gps *h, struct hal_gps_fix *f)
{
	struct gps_gpsd *g = h->priv;
	if (pthread_mutex_trylock(&g->mu) == 0) { /* else the worker is storing a fix: last copy */
		g->r_connected = g->connected;
		g->r_have = g->have_fix;
		g->r_fix = g->fix;
		pthread_mutex_unlock(&g->mu);
	}
	bool connected = g->r_connected, have = g->r_have;
	struct hal_gps_fix fix = g->r_fix;
	if (!connected)
		return -EIO;
	uint64_t now = now_us(g);
	if (!have || now - fix.timestamp_us > g->stale_us) {
		memset(f, 0, sizeof *f);
		f->fix = HAL_GPS_NO_FIX;
		f->lat_deg = f->lon_deg = f->alt_m = f->hdop = NAN;
		f->timestamp_us = now;
		return 0;
	}
	*f = fix;
	return 0;
}

const struct hal_gps_ops gps_gpsd_ops = {
	.read = gpsd_read,
};
