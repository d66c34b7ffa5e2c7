/* SPDX-License-Identifier: Apache-2.0 */
/* SocketCAN CAN port (see can_socketcan.h).  Tested natively only where the kernel has vcan; on
 * this project's host it is exercised inside a QEMU VM (make hil). */
#include "can_socketcan.h"

#include <errno.h>
#include <fcntl.h>
#include <libsocketcan.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <stdio.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <time.h>
#include <unistd.h>

_Static_assert(DB_CAN_ERR_BUSOFF == CAN_ERR_BUSOFF && DB_CAN_ERR_CRTL == CAN_ERR_CRTL &&
		       DB_CAN_ERR_RESTARTED == CAN_ERR_RESTARTED && DB_CAN_ERR_CRTL_RX_PASSIVE == CAN_ERR_CRTL_RX_PASSIVE &&
		       DB_CAN_ERR_CRTL_TX_PASSIVE == CAN_ERR_CRTL_TX_PASSIVE && DB_CAN_ERR_CRTL_ACTIVE == CAN_ERR_CRTL_ACTIVE,
	       "hal_can.h error bits mirror <linux/can/error.h>");

static int64_t clock_us(clockid_t id)
{
	struct timespec ts;
	clock_gettime(id, &ts);
	return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

static void track_error(struct can_socketcan *c, const struct db_can_frame *f)
{
	c->rx_error_frames++;
	if (f->id & DB_CAN_ERR_BUSOFF)
		c->err_state = DB_CAN_STATE_BUS_OFF;
	else if (f->id & DB_CAN_ERR_RESTARTED)
		c->err_state = DB_CAN_STATE_ACTIVE;
	else if (f->id & DB_CAN_ERR_CRTL) {
		uint8_t d = f->data[1];
		if (d & (DB_CAN_ERR_CRTL_RX_PASSIVE | DB_CAN_ERR_CRTL_TX_PASSIVE))
			c->err_state = DB_CAN_STATE_PASSIVE;
		else if (d & (DB_CAN_ERR_CRTL_RX_WARNING | DB_CAN_ERR_CRTL_TX_WARNING))
			c->err_state = DB_CAN_STATE_WARNING;
		else if (d & DB_CAN_ERR_CRTL_ACTIVE)
			c->err_state = DB_CAN_STATE_ACTIVE;
	}
}

static int sc_send(struct db_can_port *p, const struct db_can_frame *f)
{
	struct can_socketcan *c = p->priv;
	if (f->dlc > CAN_MAX_DLEN || (f->flags & DB_CAN_FLAG_ERR))
		return -EINVAL;
	bool ext = f->flags & DB_CAN_FLAG_EXT;
	if (f->id > (ext ? DB_CAN_EFF_MASK : DB_CAN_SFF_MASK))
		return -EINVAL;
	struct can_frame k;
	memset(&k, 0, sizeof(k));
	k.can_id = f->id | (ext ? CAN_EFF_FLAG : 0) | ((f->flags & DB_CAN_FLAG_RTR) ? CAN_RTR_FLAG : 0);
	k.can_dlc = f->dlc;
	memcpy(k.data, f->data, f->dlc);
	ssize_t n = write(c->fd, &k, sizeof(k));
	if (n == (ssize_t)sizeof(k)) {
		c->tx_frames++;
		return 0;
	}
	c->tx_errors++;
	if (n < 0 && (errno == EAGAIN || errno == ENOBUFS))
		return -EAGAIN; /* ENOBUFS: the qdisc/driver queue is full, the usual CAN case */
	if (n < 0 && (errno == ENETDOWN || errno == ENXIO))
		return -ENETDOWN;
	return -EIO;
}

static int sc_recv(struct db_can_port *p, struct db_can_frame *f)
{
	struct can_socketcan *c = p->priv;
	struct can_frame k;
	struct iovec iov = {.iov_base = &k, .iov_len = sizeof(k)};
	union {
		char buf[CMSG_SPACE(sizeof(struct timeval)) + CMSG_SPACE(sizeof(uint32_t))];
		struct cmsghdr align;
	} ctl;
	struct msghdr msg = {.msg_iov = &iov, .msg_iovlen = 1, .msg_control = ctl.buf,
			     .msg_controllen = sizeof(ctl.buf)};
	ssize_t n = recvmsg(c->fd, &msg, MSG_DONTWAIT);
	if (n < 0) {
		if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)
			return -EAGAIN;
		c->rx_errors++;
		return -EIO;
	}
	if (n != (ssize_t)sizeof(k) || k.can_dlc > CAN_MAX_DLEN) {
		c->rx_errors++; /* a CAN FD frame cannot arrive: CAN_RAW_FD_FRAMES is off */
		return -EAGAIN;
	}
	memset(f, 0, sizeof(*f));
	f->timestamp_us = 0;
	for (struct cmsghdr *cm = CMSG_FIRSTHDR(&msg); cm; cm = CMSG_NXTHDR(&msg, cm)) {
		if (cm->cmsg_level != SOL_SOCKET)
			continue;
		if (cm->cmsg_type == SO_TIMESTAMP) {
			struct timeval tv;
			memcpy(&tv, CMSG_DATA(cm), sizeof(tv));
			int64_t us = (int64_t)tv.tv_sec * 1000000 + tv.tv_usec - c->realtime_minus_mono_us - c->epoch_us;
			f->timestamp_us = us > 0 ? (uint64_t)us : 0;
		} else if (cm->cmsg_type == SO_RXQ_OVFL) {
			memcpy(&c->kernel_drops, CMSG_DATA(cm), sizeof(uint32_t));
		}
	}
	if (k.can_id & CAN_ERR_FLAG) {
		f->flags = DB_CAN_FLAG_ERR;
		f->id = k.can_id & CAN_ERR_MASK;
	} else {
		f->flags = (uint8_t)(((k.can_id & CAN_EFF_FLAG) ? DB_CAN_FLAG_EXT : 0) |
				     ((k.can_id & CAN_RTR_FLAG) ? DB_CAN_FLAG_RTR : 0));
		f->id = k.can_id & ((k.can_id & CAN_EFF_FLAG) ? CAN_EFF_MASK : CAN_SFF_MASK);
	}
	f->dlc = k.can_dlc;
	memcpy(f->data, k.data, sizeof(f->data));
	if (f->flags & DB_CAN_FLAG_ERR)
		track_error(c, f);
	else
		c->rx_frames++;
	return 0;
}

static int sc_state(struct db_can_port *p, enum db_can_state *st)
{
	struct can_socketcan *c = p->priv;
	int s;
	if (can_get_state(c->ifname, &s) == 0) {
		c->netlink_state = true;
		switch (s) {
		case CAN_STATE_ERROR_ACTIVE: *st = DB_CAN_STATE_ACTIVE; break;
		case CAN_STATE_ERROR_WARNING: *st = DB_CAN_STATE_WARNING; break;
		case CAN_STATE_ERROR_PASSIVE: *st = DB_CAN_STATE_PASSIVE; break;
		case CAN_STATE_BUS_OFF: *st = DB_CAN_STATE_BUS_OFF; break;
		case CAN_STATE_STOPPED: *st = DB_CAN_STATE_STOPPED; break;
		default: *st = DB_CAN_STATE_UNKNOWN; break;
		}
		return 0;
	}
	/* vcan (no controller, no IFLA_CAN_STATE): what the error frames said */
	*st = c->err_state;
	return 0;
}

static int sc_restart(struct db_can_port *p)
{
	struct can_socketcan *c = p->priv;
	if (!c->netlink_state) {
		int s;
		if (can_get_state(c->ifname, &s) != 0)
			return -ENOTSUP; /* vcan: nothing to restart */
		c->netlink_state = true;
	}
	/* fails when the controller is not bus-off, without CAP_NET_ADMIN, or with restart-ms set */
	return can_do_restart(c->ifname) == 0 ? 0 : -ENOTSUP;
}

static const struct db_can_port_ops socketcan_ops = {
	.send = sc_send,
	.recv = sc_recv,
	.state = sc_state,
	.restart = sc_restart,
};

int can_socketcan_open(struct can_socketcan *c, const char *ifname, int64_t epoch_us, int rcvbuf_bytes,
		       char *err)
{
	memset(c, 0, sizeof(*c));
	c->fd = -1;
	c->err_state = DB_CAN_STATE_ACTIVE;
	if (strlen(ifname) >= sizeof(c->ifname) || strlen(ifname) >= IFNAMSIZ) {
		snprintf(err, CAN_SOCKETCAN_ERR_LEN, "CAN interface name '%s' too long", ifname);
		return -EINVAL;
	}
	snprintf(c->ifname, sizeof(c->ifname), "%s", ifname);
	int fd = socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
	if (fd < 0) {
		int e = errno;
		if (e == EAFNOSUPPORT || e == EPROTONOSUPPORT)
			snprintf(err, CAN_SOCKETCAN_ERR_LEN,
				 "no CAN in this kernel (socket(AF_CAN, CAN_RAW): %s): needs CONFIG_CAN and the can-raw "
				 "module; on a host without them run the HIL tests in the VM (make hil)",
				 strerror(e));
		else
			snprintf(err, CAN_SOCKETCAN_ERR_LEN, "socket(AF_CAN): %s", strerror(e));
		return e == EPROTONOSUPPORT ? -EAFNOSUPPORT : -e;
	}
	c->fd = fd;
	unsigned idx = if_nametoindex(ifname);
	if (!idx) {
		snprintf(err, CAN_SOCKETCAN_ERR_LEN, "no CAN interface '%s' (ip link add %s type vcan?)", ifname, ifname);
		can_socketcan_close(c);
		return -ENODEV;
	}
	can_err_mask_t mask = CAN_ERR_BUSOFF | CAN_ERR_CRTL | CAN_ERR_RESTARTED | CAN_ERR_TX_TIMEOUT;
	int one = 1;
	const char *what = NULL;
	if (setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &mask, sizeof(mask)))
		what = "CAN_RAW_ERR_FILTER";
	else if (setsockopt(fd, SOL_SOCKET, SO_TIMESTAMP, &one, sizeof(one)))
		what = "SO_TIMESTAMP";
	else if (setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof(one)))
		what = "SO_RXQ_OVFL";
	else if (rcvbuf_bytes > 0 && setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf_bytes, sizeof(rcvbuf_bytes)))
		what = "SO_RCVBUF";
	if (what) {
		int e = errno;
		snprintf(err, CAN_SOCKETCAN_ERR_LEN, "setsockopt(%s) on %s: %s", what, ifname, strerror(e));
		can_socketcan_close(c);
		return -e;
	}
	struct sockaddr_can addr;
	memset(&addr, 0, sizeof(addr));
	addr.can_family = AF_CAN;
	addr.can_ifindex = (int)idx;
	if (bind(fd, (struct sockaddr *)&addr, sizeof(addr))) {
		int e = errno;
		snprintf(err, CAN_SOCKETCAN_ERR_LEN, "bind(%s): %s", ifname, strerror(e));
		can_socketcan_close(c);
		return -e;
	}
	c->realtime_minus_mono_us = clock_us(CLOCK_REALTIME) - clock_us(CLOCK_MONOTONIC);
	c->epoch_us = epoch_us;
	int s;
	c->netlink_state = can_get_state(ifname, &s) == 0;
	c->port.ops = &socketcan_ops;
	c->port.priv = c;
	return 0;
}

void can_socketcan_close(struct can_socketcan *c)
{
	if (c->fd >= 0)
		close(c->fd);
	c->fd = -1;
}
