/* SPDX-License-Identifier: Apache-2.0 */
/*
 * The GPS through gpsd (libgps): gpsd owns the receiver (NMEA over serial on the robot, the
 * simulator's emulated receiver on a pty in HIL) and this backend is one of its clients.  A
 * worker thread watches gpsd's JSON stream and keeps the latest fix; the hal_gps read op (the
 * loop) only copies it, never waiting on the socket.  A fix older than stale_s reads as no fix (the
 * receiver lost the sky: the robot dived); gpsd unreachable reads -EIO, and the worker reconnects
 * every second.
 */
#ifndef HAL_LINUX_GPS_GPSD_H
#define HAL_LINUX_GPS_GPSD_H

#include <stdint.h>

#include "hal_clock.h"
#include "hal_gps.h"

#ifdef __cplusplus
extern "C" {
#endif

struct gps_gpsd_config {
	const char *host;  /* NULL: "localhost" */
	const char *port;  /* NULL: "2947" (gpsd's) */
	double stale_s;    /* 0: 3 (a 1 Hz receiver missing two fixes) */
};

struct gps_gpsd_stats {
	uint64_t reports;     /* position reports with a 2D or 3D fix */
	uint64_t no_fix;      /* reports without one */
	uint64_t connects;    /* successful connections to gpsd */
	uint64_t disconnects; /* gpsd went away */
};

struct gps_gpsd; /* opaque: the worker thread and the gpsd connection */

/* Start the worker (it connects by itself; gpsd need not be up yet).  0 or -ENOMEM/-EAGAIN
 * with err (256 bytes). */
int gps_gpsd_open(struct gps_gpsd **out, const struct gps_gpsd_config *cfg, struct hal_clock *clock, char *err);
void gps_gpsd_close(struct gps_gpsd *g);
void gps_gpsd_get_stats(struct gps_gpsd *g, struct gps_gpsd_stats *out);

/* The hal_gps ops (gps->priv = the gps_gpsd). */
extern const struct hal_gps_ops gps_gpsd_ops;

#ifdef __cplusplus
}
#endif
#endif
