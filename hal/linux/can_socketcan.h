/* SPDX-License-Identifier: Apache-2.0 */
/*
 * SocketCAN backend of the CAN port (hal_can.h): a nonblocking AF_CAN / CAN_RAW socket bound to
 * one interface (can0, vcan0).
 *
 * - Receive buffer: SO_RCVBUF set to rcvbuf_bytes (the kernel doubles it); an overrun is counted
 *   from SO_RXQ_OVFL, never silent.
 * - Error frames: CAN_RAW_ERR_FILTER takes bus-off, controller (warning / error-passive / active)
 *   and restarted reports; they come out of recv() as DB_CAN_FLAG_ERR frames and also update the
 *   state this backend tracks.
 * - Timestamps: SO_TIMESTAMP on every frame (kernel receive time, CLOCK_REALTIME), converted to
 *   the HAL clock by the offset between the two clocks at open; 0 if the kernel gave none.
 * - State and restart: libsocketcan's can_get_state / can_do_restart (netlink).  A vcan interface
 *   has no CAN controller, so netlink gives no state and cannot restart: state() then reports what
 *   the error frames said (ACTIVE until one arrives), restart() -ENOTSUP.  Restarting also needs
 *   CAP_NET_ADMIN; with "ip link set can0 type can restart-ms N" the kernel restarts by itself and
 *   a RESTARTED error frame tells us.
 * A kernel without CAN (no AF_CAN: CONFIG_CAN unset or can-raw not loaded) fails at open with
 * -EAFNOSUPPORT and a message saying so.
 */
#ifndef HAL_LINUX_CAN_SOCKETCAN_H
#define HAL_LINUX_CAN_SOCKETCAN_H

#include <stdbool.h>
#include <stdint.h>

#include "hal_can.h"

#ifdef __cplusplus
extern "C" {
#endif

#define CAN_SOCKETCAN_ERR_LEN 256

struct can_socketcan {
	struct db_can_port port; /* hand &port to the CANopen master */
	int fd;
	char ifname[16];
	int64_t realtime_minus_mono_us; /* SO_TIMESTAMP (realtime) -> HAL clock (monotonic) */
	int64_t epoch_us;               /* the HAL clock's zero, CLOCK_MONOTONIC microseconds */
	enum db_can_state err_state;    /* from error frames, when netlink cannot say */
	bool netlink_state;             /* can_get_state worked once: a real controller */
	uint32_t kernel_drops;          /* last SO_RXQ_OVFL count */
	uint32_t rx_frames, tx_frames, rx_errors, tx_errors, rx_error_frames;
};

/*
 * Open ifname.  epoch_us: CLOCK_MONOTONIC microseconds of the HAL clock's zero, so timestamps are
 * on the HAL clock (0: raw CLOCK_MONOTONIC).  rcvbuf_bytes 0: the kernel default.  err: at least
 * CAN_SOCKETCAN_ERR_LEN bytes, filled on failure.
 * @retval -EAFNOSUPPORT no CAN in this kernel
 * @retval -ENODEV       no such interface
 * @retval -errno        any other socket failure (err says which call)
 */
int can_socketcan_open(struct can_socketcan *c, const char *ifname, int64_t epoch_us, int rcvbuf_bytes,
		       char *err);
void can_socketcan_close(struct can_socketcan *c);

#ifdef __cplusplus
}
#endif
#endif
