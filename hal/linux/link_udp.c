/* SPDX-License-Identifier: Apache-2.0 */
/*
 * The real link: one non-blocking IPv4 UDP socket.  The receive queue is bounded (SO_RCVBUF), so
 * a flood costs the loop nothing beyond the datagrams it chooses to read; what the kernel drops
 * for a full queue is counted from SO_RXQ_OVFL.
 */
#include <arpa/inet.h>
#include <errno.h>
#include <linux/sock_diag.h>
#include <netinet/in.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "linux.h"

/* "[ADDR:]PORT" or "HOST:PORT" (IPv4 dotted quad or "localhost"). */
static int parse_addr(const char *s, bool need_host, uint32_t *addr, uint16_t *port)
{
	char host[64] = "127.0.0.1";
	const char *colon = strrchr(s, ':');
	const char *p = s;
	if (colon) {
		size_t n = (size_t)(colon - s);
		if (n == 0 || n >= sizeof host)
			return -EINVAL;
		memcpy(host, s, n);
		host[n] = '\0';
		p = colon + 1;
	} else if (need_host) {
		return -EINVAL;
	}
	char *end;
	long v = strtol(p, &end, 10);
	if (!*p || *end || v < 0 || v > 65535)
		return -EINVAL;
	struct in_addr in;
	if (!strcmp(host, "localhost"))
		strcpy(host, "127.0.0.1");
	if (inet_pton(AF_INET, host, &in) != 1)
		return -EINVAL;
	*addr = in.s_addr;
	*port = htons((uint16_t)v);
	return 0;
}

int udp_link_open(struct udp_link *u, const struct hal_udp_config *cfg, char *err)
{
	static const struct hal_udp_config defaults = {0};
	if (!cfg)
		cfg = &defaults;
	const char *bind_s = cfg->bind ? cfg->bind : HAL_UDP_DEFAULT_BIND;
	const char *peer_s = cfg->peer ? cfg->peer : HAL_UDP_DEFAULT_PEER;
	memset(u, 0, sizeof *u);
	u->fd = -1;
	uint32_t baddr;
	uint16_t bport;
	if (parse_addr(bind_s, false, &baddr, &bport)) {
		snprintf(err, 256, "UDP bind address '%s': expected [ADDR:]PORT, e.g. 14660 or "
			 "127.0.0.1:14660", bind_s);
		return -EINVAL;
	}
	if (parse_addr(peer_s, true, &u->peer_addr, &u->peer_port) || !u->peer_port) {
		snprintf(err, 256, "UDP peer '%s': expected HOST:PORT, e.g. 127.0.0.1:14661", peer_s);
		return -EINVAL;
	}
	int fd = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
	if (fd < 0) {
		int e = errno;
		snprintf(err, 256, "UDP socket: %s", strerror(e));
		return -e;
	}
	int one = 1, rcvbuf = cfg->rcvbuf_bytes > 0 ? cfg->rcvbuf_bytes : HAL_UDP_DEFAULT_RCVBUF;
	(void)setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one);
	if (setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf)) {
		int e = errno;
		snprintf(err, 256, "UDP SO_RCVBUF %d: %s", rcvbuf, strerror(e));
		close(fd);
		return -e;
	}
	struct sockaddr_in sa = {.sin_family = AF_INET, .sin_port = bport, .sin_addr.s_addr = baddr};
	if (bind(fd, (struct sockaddr *)&sa, sizeof sa)) {
		int e = errno;
		snprintf(err, 256, "UDP bind %s: %s", bind_s, strerror(e));
		close(fd);
		return -e;
	}
	socklen_t len = sizeof sa;
	if (getsockname(fd, (struct sockaddr *)&sa, &len) == 0)
		u->stats.port = ntohs(sa.sin_port);
	u->fd = fd;
	return 0;
}

void udp_link_close(struct udp_link *u)
{
	if (u->fd >= 0)
		close(u->fd);
	u->fd = -1;
}

static int udp_recv(struct hal_link *l, void *buf, size_t cap)
{
	struct udp_link *u = l->priv;
	struct iovec iov = {.iov_base = buf, .iov_len = cap};
	union {
		struct cmsghdr align;
		char space[CMSG_SPACE(sizeof(uint32_t))];
	} ctl;
	struct msghdr mh = {.msg_iov = &iov, .msg_iovlen = 1, .msg_control = ctl.space,
			    .msg_controllen = sizeof ctl.space};
	ssize_t n = recvmsg(u->fd, &mh, MSG_DONTWAIT);
	if (n < 0) {
		if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)
			return -EAGAIN;
		u->stats.rx_errors++;
		return -errno;
	}
	for (struct cmsghdr *c = CMSG_FIRSTHDR(&mh); c; c = CMSG_NXTHDR(&mh, c)) {
		if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL) {
			uint32_t drops;
			memcpy(&drops, CMSG_DATA(c), sizeof drops);
			/* The kernel's running total for this socket (wraps at 2^32). */
			u->stats.rx_dropped += (uint32_t)(drops - u->kernel_drops);
			u->kernel_drops = drops;
		}
	}
	u->stats.rx_datagrams++;
	if (mh.msg_flags & MSG_TRUNC)
		u->stats.rx_truncated++;
	return (int)n;
}

static int udp_send(struct hal_link *l, const void *buf, size_t len)
{
	struct udp_link *u = l->priv;
	if (len > HAL_LINK_MTU)
		return -EMSGSIZE;
	struct sockaddr_in to = {.sin_family = AF_INET, .sin_port = u->peer_port,
				 .sin_addr.s_addr = u->peer_addr};
	if (sendto(u->fd, buf, len, MSG_DONTWAIT, (struct sockaddr *)&to, sizeof to) < 0) {
		if (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS) {
			u->stats.tx_dropped++;
			return -EAGAIN;
		}
		u->stats.tx_errors++;
		return -errno;
	}
	u->stats.tx_datagrams++;
	return 0;
}

const struct hal_link_ops udp_link_ops = {.recv = udp_recv, .send = udp_send};

int hal_udp_link_stats(const struct hal_link *l, struct hal_udp_stats *out)
{
	if (l->ops != &udp_link_ops)
		return -ENOTSUP;
	const struct udp_link *u = l->priv;
	*out = u->stats;
	/* SO_RXQ_OVFL tells the drops only with the next datagram read; the socket's own count
	 * (SO_MEMINFO, Linux 4.17+) includes those since.  A system call: not for the loop. */
	uint32_t mem[SK_MEMINFO_VARS];
	socklen_t len = sizeof mem;
	if (u->fd >= 0 && getsockopt(u->fd, SOL_SOCKET, SO_MEMINFO, mem, &len) == 0 &&
	    len > SK_MEMINFO_DROPS * sizeof mem[0])
		out->rx_dropped += (uint32_t)(mem[SK_MEMINFO_DROPS] - u->kernel_drops);
	return 0;
}
