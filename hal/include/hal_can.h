/* SPDX-License-Identifier: Apache-2.0 */
/*
 * HAL CAN port: one classic CAN (2.0A/B, 8 data bytes) interface, nonblocking.  Backends:
 * hal/linux/can_socketcan.c (AF_CAN / CAN_RAW on can0 or vcan0) and hal/fake/can_mem.c (an
 * in-memory bus joining several ports in one process, with fault injection).  The CANopen master
 * (hal/linux/canopen_master.h) and the CiA 402 drive emulator (sim/cia402_drive.h) use only this.
 *
 * Error frames: the controller's error reports come in through recv() like data frames, with
 * DB_CAN_FLAG_ERR set, the error class in id (DB_CAN_ERR_*, the values of <linux/can/error.h>)
 * and the controller detail in data[1] (DB_CAN_ERR_CRTL_*).
 */
#ifndef HAL_CAN_H
#define HAL_CAN_H

#include <stdbool.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define DB_CAN_MAX_DLC 8
#define DB_CAN_SFF_MASK 0x000007FFu /* 11-bit identifier */
#define DB_CAN_EFF_MASK 0x1FFFFFFFu /* 29-bit identifier */

enum db_can_flag {
	DB_CAN_FLAG_EXT = 1u << 0, /* 29-bit identifier */
	DB_CAN_FLAG_RTR = 1u << 1, /* remote request: dlc is the requested length, no data */
	DB_CAN_FLAG_ERR = 1u << 2, /* error frame (receive only): id holds DB_CAN_ERR_* */
};

/* Error classes in the id of an error frame (same bits as Linux CAN_ERR_*). */
#define DB_CAN_ERR_TX_TIMEOUT 0x001u
#define DB_CAN_ERR_LOSTARB    0x002u
#define DB_CAN_ERR_CRTL       0x004u /* controller problems, detail in data[1] */
#define DB_CAN_ERR_PROT       0x008u
#define DB_CAN_ERR_TRX        0x010u
#define DB_CAN_ERR_ACK        0x020u
#define DB_CAN_ERR_BUSOFF     0x040u
#define DB_CAN_ERR_BUSERROR   0x080u
#define DB_CAN_ERR_RESTARTED  0x100u
/* data[1] of a DB_CAN_ERR_CRTL frame */
#define DB_CAN_ERR_CRTL_RX_OVERFLOW 0x01u
#define DB_CAN_ERR_CRTL_TX_OVERFLOW 0x02u
#define DB_CAN_ERR_CRTL_RX_WARNING  0x04u
#define DB_CAN_ERR_CRTL_TX_WARNING  0x08u
#define DB_CAN_ERR_CRTL_RX_PASSIVE  0x10u
#define DB_CAN_ERR_CRTL_TX_PASSIVE  0x20u
#define DB_CAN_ERR_CRTL_ACTIVE      0x40u /* back to error active */

struct db_can_frame {
	uint32_t id;    /* 11 or 29 bits (DB_CAN_FLAG_EXT); error class for DB_CAN_FLAG_ERR */
	uint8_t flags;  /* enum db_can_flag */
	uint8_t dlc;    /* 0..8 */
	uint8_t data[DB_CAN_MAX_DLC];
	uint64_t timestamp_us; /* receive time on the port's clock (0 when sent) */
};

enum db_can_state {
	DB_CAN_STATE_ACTIVE = 0,  /* error active: normal */
	DB_CAN_STATE_WARNING,     /* an error counter passed 96 */
	DB_CAN_STATE_PASSIVE,     /* an error counter passed 127: still sends, may not flag errors */
	DB_CAN_STATE_BUS_OFF,     /* transmit counter passed 255: off the bus until restarted */
	DB_CAN_STATE_STOPPED,     /* interface down */
	DB_CAN_STATE_UNKNOWN,
};

struct db_can_port;

struct db_can_port_ops {
	/*
	 * Queue one frame for sending.  Never blocks.
	 * @retval -EAGAIN   the transmit queue is full: the frame was not sent
	 * @retval -ENETDOWN the controller is bus-off or the interface is down
	 * @retval -EINVAL   dlc > 8, an id too wide for its format, or an error frame
	 * @retval -EIO      any other send failure
	 */
	int (*send)(struct db_can_port *p, const struct db_can_frame *f);
	/*
	 * Take the oldest received frame (data, remote or error frame).  Never blocks.
	 * @retval -EAGAIN nothing received
	 * @retval -EIO    the receive path failed
	 */
	int (*recv)(struct db_can_port *p, struct db_can_frame *f);
	/* The controller's state.  -ENOTSUP when the backend cannot tell (e.g. vcan). */
	int (*state)(struct db_can_port *p, enum db_can_state *st);
	/* Restart a bus-off controller.  -ENOTSUP when it cannot (vcan; auto restart-ms in use). */
	int (*restart)(struct db_can_port *p);
};

struct db_can_port {
	const struct db_can_port_ops *ops;
	void *priv;
};

static inline int db_can_send(struct db_can_port *p, const struct db_can_frame *f)
{
	return p->ops->send(p, f);
}
static inline int db_can_recv(struct db_can_port *p, struct db_can_frame *f)
{
	return p->ops->recv(p, f);
}
static inline int db_can_state(struct db_can_port *p, enum db_can_state *st)
{
	return p->ops->state(p, st);
}
static inline int db_can_restart(struct db_can_port *p)
{
	return p->ops->restart(p);
}

/*
 * Bits one frame takes on the wire, interframe space included: the nominal length, and the worst
 * case with every possible stuff bit (one per 4 bits after the first of the stuffed part, SOF
 * through CRC).  Used by the bus-load budget (canopen_master.c) and the in-memory bus.
 */
static inline unsigned db_can_frame_bits(bool ext, unsigned dlc, bool worst_stuffing)
{
	/* SOF 1, arbitration 12 (11-bit) or 32 (29-bit), control 6, data, CRC 15: stuffed part */
	unsigned stuffed = 1 + (ext ? 32 : 12) + 6 + 8 * dlc + 15;
	/* CRC delimiter, ACK slot and delimiter, EOF 7, intermission 3: never stuffed */
	unsigned fixed = 1 + 2 + 7 + 3;
	return stuffed + fixed + (worst_stuffing ? (stuffed - 1) / 4 : 0);
}

#ifdef __cplusplus
}
#endif
#endif
