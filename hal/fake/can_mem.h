/* SPDX-License-Identifier: Apache-2.0 */
/*
 * FAKE CAN bus in memory, for tests: several db_can_port endpoints in one process joined like
 * nodes on one wire.  A frame one port sends is delivered to every other port that is not
 * bus-off (never back to the sender, as CAN_RAW without recv_own_msgs); it is timestamped with the
 * bus's time, which the test sets (time is an input).  Faults a test can inject: drop frames,
 * corrupt frames (a flipped data bit or a wrong dlc: what a buggy node puts on the wire, since a
 * real controller discards CRC failures), error frames (warning / error-passive / bus-off /
 * restarted), a full transmit queue.  Wire bits are counted with the exact stuffing of each frame
 * (CRC-15 computed), which gives a measured bus load.  Single-threaded: no locking.
 */
#ifndef HAL_FAKE_CAN_MEM_H
#define HAL_FAKE_CAN_MEM_H

#include <stdbool.h>
#include <stdint.h>

#include "hal_can.h"

#ifdef __cplusplus
extern "C" {
#endif

#define CAN_MEM_MAX_PORTS 8
#define CAN_MEM_RX_DEPTH 512 /* frames each port buffers (like SO_RCVBUF); more are dropped */

struct can_mem_bus;

struct can_mem_port {
	struct db_can_port port; /* what the user holds */
	struct can_mem_bus *bus;
	unsigned index;
	struct db_can_frame rx[CAN_MEM_RX_DEPTH];
	unsigned rx_head, rx_count;
	enum db_can_state state;
	bool tx_full;       /* injected: send() says -EAGAIN */
	bool state_supported, restart_supported; /* false mimics vcan: -ENOTSUP */
	uint32_t tx_frames, rx_frames, rx_overflows;
};

struct can_mem_bus {
	struct can_mem_port ports[CAN_MEM_MAX_PORTS];
	unsigned n_ports;
	uint64_t now_us;
	uint32_t rng;
	/* faults */
	unsigned drop_permille, corrupt_permille; /* random, per delivered frame */
	unsigned drop_next, corrupt_next;         /* the next N frames sent */
	/* the wire */
	uint64_t frames, bits; /* every frame sent, exact stuffed length + interframe space */
	uint32_t dropped, corrupted;
};

void can_mem_bus_init(struct can_mem_bus *b, uint32_t seed);
/* A new port on the bus, or NULL when CAN_MEM_MAX_PORTS are open.  Owned by the bus. */
struct db_can_port *can_mem_port_open(struct can_mem_bus *b);
struct can_mem_port *can_mem_port_of(struct db_can_port *p);
void can_mem_set_time(struct can_mem_bus *b, uint64_t now_us);

void can_mem_drop_next(struct can_mem_bus *b, unsigned n);
void can_mem_corrupt_next(struct can_mem_bus *b, unsigned n);
void can_mem_set_fault_rates(struct can_mem_bus *b, unsigned drop_permille, unsigned corrupt_permille);
/*
 * Put a port's controller into a state and queue the error frame a SocketCAN controller reports
 * for it (DB_CAN_STATE_BUS_OFF: it then neither sends nor receives until restarted).
 */
void can_mem_set_state(struct db_can_port *p, enum db_can_state st);
/* Queue an arbitrary frame at a port, as if received (e.g. garbage from a node we do not model). */
int can_mem_inject(struct db_can_port *p, const struct db_can_frame *f);

/* Exact bits of one frame on the wire, stuff bits and interframe space included. */
unsigned can_mem_frame_bits(const struct db_can_frame *f);

#ifdef __cplusplus
}
#endif
#endif
