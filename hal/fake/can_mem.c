/* SPDX-License-Identifier: Apache-2.0 */
/* FAKE in-memory CAN bus (see can_mem.h). */
#include "can_mem.h"

#include <errno.h>
#include <stddef.h>
#include <string.h>

static uint32_t rng_next(struct can_mem_bus *b)
{
	/* xorshift32: deterministic per seed, so a failing fault test replays */
	uint32_t x = b->rng;
	x ^= x << 13;
	x ^= x >> 17;
	x ^= x << 5;
	b->rng = x;
	return x;
}

void can_mem_bus_init(struct can_mem_bus *b, uint32_t seed)
{
	memset(b, 0, sizeof(*b));
	b->rng = seed ? seed : 0x2545F491u;
}

struct can_mem_port *can_mem_port_of(struct db_can_port *p)
{
	return (struct can_mem_port *)p->priv;
}

static int rx_push(struct can_mem_port *mp, const struct db_can_frame *f)
{
	if (mp->rx_count == CAN_MEM_RX_DEPTH) {
		mp->rx_overflows++;
		return -ENOBUFS;
	}
	struct db_can_frame *slot = &mp->rx[(mp->rx_head + mp->rx_count) % CAN_MEM_RX_DEPTH];
	*slot = *f;
	slot->timestamp_us = mp->bus->now_us;
	mp->rx_count++;
	return 0;
}

/* ---- exact wire length ------------------------------------------------------------------- */

struct bitbuf {
	uint8_t bit[160];
	unsigned n;
};

static void put_bits(struct bitbuf *bb, uint32_t v, unsigned width)
{
	for (unsigned i = width; i-- > 0;)
		bb->bit[bb->n++] = (uint8_t)((v >> i) & 1u);
}

unsigned can_mem_frame_bits(const struct db_can_frame *f)
{
	struct bitbuf bb = {.n = 0};
	bool ext = f->flags & DB_CAN_FLAG_EXT, rtr = f->flags & DB_CAN_FLAG_RTR;
	unsigned dlc = f->dlc > 8 ? 8 : f->dlc;
	put_bits(&bb, 0, 1); /* SOF */
	if (ext) {
		put_bits(&bb, (f->id >> 18) & 0x7FF, 11);
		put_bits(&bb, 1, 1); /* SRR */
		put_bits(&bb, 1, 1); /* IDE */
		put_bits(&bb, f->id & 0x3FFFF, 18);
		put_bits(&bb, rtr, 1);
		put_bits(&bb, 0, 2); /* r1 r0 */
	} else {
		put_bits(&bb, f->id & 0x7FF, 11);
		put_bits(&bb, rtr, 1);
		put_bits(&bb, 0, 2); /* IDE r0 */
	}
	put_bits(&bb, f->dlc & 0xF, 4);
	if (!rtr)
		for (unsigned i = 0; i < dlc; i++)
			put_bits(&bb, f->data[i], 8);
	/* CRC-15/CAN over everything so far */
	uint16_t crc = 0;
	for (unsigned i = 0; i < bb.n; i++) {
		unsigned next = bb.bit[i] ^ ((crc >> 14) & 1u);
		crc = (uint16_t)((crc << 1) & 0x7FFF);
		if (next)
			crc ^= 0x4599;
	}
	put_bits(&bb, crc, 15);
	/* a stuff bit after every run of five equal bits; the stuff bit starts the next run */
	unsigned stuff = 0, run = 1;
	uint8_t last = bb.bit[0];
	for (unsigned i = 1; i < bb.n; i++) {
		if (bb.bit[i] == last) {
			if (++run == 5) {
				stuff++;
				last = (uint8_t)!last;
				run = 1;
			}
		} else {
			last = bb.bit[i];
			run = 1;
		}
	}
	return bb.n + stuff + 13; /* CRC delimiter, ACK 2, EOF 7, intermission 3 */
}

/* ---- the port ops ------------------------------------------------------------------------ */

static bool valid_frame(const struct db_can_frame *f)
{
	if (f->dlc > DB_CAN_MAX_DLC || (f->flags & DB_CAN_FLAG_ERR))
		return false;
	return f->id <= ((f->flags & DB_CAN_FLAG_EXT) ? DB_CAN_EFF_MASK : DB_CAN_SFF_MASK);
}

static void corrupt(struct can_mem_bus *b, struct db_can_frame *f)
{
	uint32_t r = rng_next(b);
	if ((r & 1u) || f->dlc == 0) {
		uint8_t dlc = (uint8_t)((r >> 1) % 9);
		f->dlc = dlc == f->dlc ? (uint8_t)((dlc + 1) % 9) : dlc;
	} else {
		f->data[(r >> 1) % f->dlc] ^= (uint8_t)(1u << ((r >> 8) & 7u));
	}
	b->corrupted++;
}

static int mem_send(struct db_can_port *p, const struct db_can_frame *f)
{
	struct can_mem_port *mp = can_mem_port_of(p);
	struct can_mem_bus *b = mp->bus;
	if (!valid_frame(f))
		return -EINVAL;
	if (mp->state == DB_CAN_STATE_BUS_OFF || mp->state == DB_CAN_STATE_STOPPED)
		return -ENETDOWN;
	if (mp->tx_full)
		return -EAGAIN;
	struct db_can_frame w = *f;
	w.timestamp_us = 0;
	mp->tx_frames++;
	if (b->drop_next) {
		b->drop_next--;
		b->dropped++;
		return 0; /* lost on the wire: the sender cannot tell */
	}
	if (b->drop_permille && rng_next(b) % 1000 < b->drop_permille) {
		b->dropped++;
		return 0;
	}
	if (b->corrupt_next) {
		b->corrupt_next--;
		corrupt(b, &w);
	} else if (b->corrupt_permille && rng_next(b) % 1000 < b->corrupt_permille) {
		corrupt(b, &w);
	}
	b->frames++;
	b->bits += can_mem_frame_bits(&w);
	for (unsigned i = 0; i < b->n_ports; i++) {
		struct can_mem_port *to = &b->ports[i];
		if (to == mp || to->state == DB_CAN_STATE_BUS_OFF || to->state == DB_CAN_STATE_STOPPED)
			continue;
		if (rx_push(to, &w) == 0)
			to->rx_frames++;
	}
	return 0;
}

static int mem_recv(struct db_can_port *p, struct db_can_frame *f)
{
	struct can_mem_port *mp = can_mem_port_of(p);
	if (!mp->rx_count)
		return -EAGAIN;
	*f = mp->rx[mp->rx_head];
	mp->rx_head = (mp->rx_head + 1) % CAN_MEM_RX_DEPTH;
	mp->rx_count--;
	return 0;
}

static int mem_state(struct db_can_port *p, enum db_can_state *st)
{
	struct can_mem_port *mp = can_mem_port_of(p);
	if (!mp->state_supported)
		return -ENOTSUP;
	*st = mp->state;
	return 0;
}

static int mem_restart(struct db_can_port *p)
{
	struct can_mem_port *mp = can_mem_port_of(p);
	if (!mp->restart_supported)
		return -ENOTSUP;
	if (mp->state != DB_CAN_STATE_BUS_OFF)
		return 0;
	can_mem_set_state(p, DB_CAN_STATE_ACTIVE);
	return 0;
}

static const struct db_can_port_ops can_mem_ops = {
	.send = mem_send,
	.recv = mem_recv,
	.state = mem_state,
	.restart = mem_restart,
};

struct db_can_port *can_mem_port_open(struct can_mem_bus *b)
{
	if (b->n_ports == CAN_MEM_MAX_PORTS)
		return NULL;
	struct can_mem_port *mp = &b->ports[b->n_ports];
	memset(mp, 0, sizeof(*mp));
	mp->bus = b;
	mp->index = b->n_ports++;
	mp->state = DB_CAN_STATE_ACTIVE;
	mp->state_supported = true;
	mp->restart_supported = true;
	mp->port.ops = &can_mem_ops;
	mp->port.priv = mp;
	return &mp->port;
}

void can_mem_set_time(struct can_mem_bus *b, uint64_t now_us) { b->now_us = now_us; }
void can_mem_drop_next(struct can_mem_bus *b, unsigned n) { b->drop_next = n; }
void can_mem_corrupt_next(struct can_mem_bus *b, unsigned n) { b->corrupt_next = n; }

void can_mem_set_fault_rates(struct can_mem_bus *b, unsigned drop_permille, unsigned corrupt_permille)
{
	b->drop_permille = drop_permille > 1000 ? 1000 : drop_permille;
	b->corrupt_permille = corrupt_permille > 1000 ? 1000 : corrupt_permille;
}

void can_mem_set_state(struct db_can_port *p, enum db_can_state st)
{
	struct can_mem_port *mp = can_mem_port_of(p);
	enum db_can_state was = mp->state;
	struct db_can_frame e = {.flags = DB_CAN_FLAG_ERR, .dlc = 8};
	if (st == DB_CAN_STATE_BUS_OFF) {
		e.id = DB_CAN_ERR_BUSOFF;
		mp->rx_count = 0; /* a bus-off controller has lost what it had not read: as on hardware */
	} else if (st == DB_CAN_STATE_ACTIVE && was == DB_CAN_STATE_BUS_OFF) {
		e.id = DB_CAN_ERR_RESTARTED;
	} else {
		e.id = DB_CAN_ERR_CRTL;
		e.data[1] = st == DB_CAN_STATE_PASSIVE   ? (DB_CAN_ERR_CRTL_RX_PASSIVE | DB_CAN_ERR_CRTL_TX_PASSIVE)
			    : st == DB_CAN_STATE_WARNING ? (DB_CAN_ERR_CRTL_RX_WARNING | DB_CAN_ERR_CRTL_TX_WARNING)
							 : DB_CAN_ERR_CRTL_ACTIVE;
	}
	mp->state = st;
	(void)rx_push(mp, &e);
}

int can_mem_inject(struct db_can_port *p, const struct db_can_frame *f)
{
	if (f->dlc > DB_CAN_MAX_DLC)
		return -EINVAL;
	return rx_push(can_mem_port_of(p), f);
}
