/* SPDX-License-Identifier: Apache-2.0 */
/* HAL linux backend internals: the devices' state and ops tables, private to hal/ (the board
 * openers compose them).  One file per device: clock_linux.c, link_udp.c. */
#ifndef HAL_LINUX_INTERNAL_H
#define HAL_LINUX_INTERNAL_H

#include <stdint.h>

#include "hal_backends.h"

/* CLOCK_MONOTONIC; now_us counts from linux_clock_open(). */
struct linux_clock {
	int64_t epoch_ns;
	/* Called after each wake-up with the time read then (e.g. to refresh fake sensors); may
	 * be NULL.  Runs in the loop: must not block or allocate. */
	void (*on_wake)(void *user, uint64_t now_us);
	void *user;
};

void linux_clock_open(struct linux_clock *c);
/* Nanosecond reading of the same clock (the HAL clock interface is in microseconds). */
uint64_t linux_clock_now_ns(const struct linux_clock *c);
extern const struct hal_clock_ops linux_clock_ops;

struct udp_link {
	int fd;
	uint32_t peer_addr; /* network order */
	uint16_t peer_port; /* network order */
	uint32_t kernel_drops; /* last SO_RXQ_OVFL count seen */
	struct hal_udp_stats stats;
};

/* 0, or -EINVAL (bad address, err says which) or -errno (err says what failed).  err: 256. */
int udp_link_open(struct udp_link *u, const struct hal_udp_config *cfg, char *err);
void udp_link_close(struct udp_link *u);
extern const struct hal_link_ops udp_link_ops;

#endif
