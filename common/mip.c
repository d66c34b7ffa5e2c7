/* SPDX-License-Identifier: Apache-2.0 */
#include "db_mip.h"

#include <string.h>

uint16_t db_mip_checksum(const uint8_t *bytes, size_t n)
{
	uint8_t a = 0, b = 0;
	for (size_t i = 0; i < n; i++) {
		a = (uint8_t)(a + bytes[i]);
		b = (uint8_t)(b + a);
	}
	return (uint16_t)(a << 8 | b);
}

/* ---- building --------------------------------------------------------------------------- */

void db_mip_begin(struct db_mip_builder *b, uint8_t descriptor_set)
{
	b->buf[0] = DB_MIP_SYNC1;
	b->buf[1] = DB_MIP_SYNC2;
	b->buf[2] = descriptor_set;
	b->buf[3] = 0;
	b->len = DB_MIP_HEADER;
	b->overflow = false;
}

void db_mip_field(struct db_mip_builder *b, uint8_t descriptor, const void *data, size_t n)
{
	size_t field = n + 2;
	if (b->overflow || field > 255 || b->len + field > DB_MIP_HEADER + DB_MIP_MAX_PAYLOAD) {
		b->overflow = true;
		return;
	}
	b->buf[b->len] = (uint8_t)field;
	b->buf[b->len + 1] = descriptor;
	if (n)
		memcpy(b->buf + b->len + 2, data, n);
	b->len += field;
}

size_t db_mip_finish(struct db_mip_builder *b)
{
	if (b->overflow)
		return 0;
	b->buf[3] = (uint8_t)(b->len - DB_MIP_HEADER);
	uint16_t ck = db_mip_checksum(b->buf, b->len);
	b->buf[b->len] = (uint8_t)(ck >> 8);
	b->buf[b->len + 1] = (uint8_t)ck;
	return b->len + 2;
}

void db_mip_put_u16(uint8_t *p, uint16_t v)
{
	p[0] = (uint8_t)(v >> 8);
	p[1] = (uint8_t)v;
}

void db_mip_put_u32(uint8_t *p, uint32_t v)
{
	p[0] = (uint8_t)(v >> 24);
	p[1] = (uint8_t)(v >> 16);
	p[2] = (uint8_t)(v >> 8);
	p[3] = (uint8_t)v;
}

void db_mip_put_f32(uint8_t *p, float v)
{
	uint32_t u;
	memcpy(&u, &v, sizeof u);
	db_mip_put_u32(p, u);
}

uint16_t db_mip_get_u16(const uint8_t *p)
{
	return (uint16_t)(p[0] << 8 | p[1]);
}

uint32_t db_mip_get_u32(const uint8_t *p)
{
	return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3];
}

float db_mip_get_f32(const uint8_t *p)
{
	uint32_t u = db_mip_get_u32(p);
	float v;
	memcpy(&v, &u, sizeof v);
	return v;
}

/* ---- parsing ---------------------------------------------------------------------------- */

void db_mip_parser_init(struct db_mip_parser *p)
{
	memset(p, 0, sizeof *p);
}

bool db_mip_fields_ok(const uint8_t *payload, size_t len)
{
	size_t off = 0;
	while (off < len) {
		size_t l = payload[off];
		if (l < 2 || off + l > len)
			return false;
		off += l;
	}
	return true;
}

/* Drop the first byte of the candidate and scan what is left for the next sync pair. */
static void slide(struct db_mip_parser *p)
{
	size_t k = 1;
	while (k < p->rlen && p->raw[k] != DB_MIP_SYNC1)
		k++;
	p->stats.skipped_bytes += k;
	memmove(p->raw, p->raw + k, p->rlen - k);
	p->rlen -= k;
}

/*
 * Examine the candidate in raw[]: drop what cannot start a packet, return true when raw[] holds
 * exactly one complete, valid packet (copied to pkt).  Loops because a slide may expose another
 * complete candidate inside the bytes already held.
 */
static bool examine(struct db_mip_parser *p)
{
	for (;;) {
		if (p->rlen == 0)
			return false;
		if (p->raw[0] != DB_MIP_SYNC1 || (p->rlen >= 2 && p->raw[1] != DB_MIP_SYNC2)) {
			slide(p);
			continue;
		}
		if (p->rlen < DB_MIP_HEADER)
			return false;
		size_t need = DB_MIP_HEADER + (size_t)p->raw[3] + 2;
		if (p->rlen < need)
			return false;
		size_t body = need - 2;
		uint16_t ck = db_mip_checksum(p->raw, body);
		bool sum_ok = p->raw[body] == (uint8_t)(ck >> 8) && p->raw[body + 1] == (uint8_t)ck;
		if (!sum_ok) {
			p->stats.bad_checksum++;
			slide(p); /* a packet may start inside the bad one */
			continue;
		}
		bool fields_ok = db_mip_fields_ok(p->raw + DB_MIP_HEADER, p->raw[3]);
		if (fields_ok) {
			p->pkt.descriptor_set = p->raw[2];
			p->pkt.payload_len = p->raw[3];
			memcpy(p->pkt.payload, p->raw + DB_MIP_HEADER, p->raw[3]);
			p->stats.packets++;
		} else {
			p->stats.bad_fields++;
		}
		/* Keep what came after the packet (only when a slide left bytes behind it). */
		memmove(p->raw, p->raw + need, p->rlen - need);
		p->rlen -= need;
		if (fields_ok)
			return true;
	}
}

size_t db_mip_parse(struct db_mip_parser *p, const uint8_t *bytes, size_t n, bool *got)
{
	*got = false;
	/* Bytes still held after a packet (from a slide) may already hold the next one. */
	if (p->rlen && examine(p)) {
		*got = true;
		return 0;
	}
	size_t used = 0;
	while (used < n) {
		if (p->rlen == 0 && bytes[used] != DB_MIP_SYNC1) {
			p->stats.skipped_bytes++; /* the common case of garbage: not copied */
			used++;
			continue;
		}
		p->raw[p->rlen++] = bytes[used++];
		if (examine(p)) {
			*got = true;
			break;
		}
	}
	return used;
}

bool db_mip_next_field(const struct db_mip_packet *pkt, size_t *off, uint8_t *descriptor,
		       const uint8_t **data, size_t *len)
{
	if (*off + 2 > pkt->payload_len)
		return false;
	size_t l = pkt->payload[*off];
	if (l < 2 || *off + l > pkt->payload_len)
		return false;
	*descriptor = pkt->payload[*off + 1];
	*data = pkt->payload + *off + 2;
	*len = l - 2;
	*off += l;
	return true;
}
