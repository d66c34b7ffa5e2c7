/* SPDX-License-Identifier: Apache-2.0 */
/*
 * MicroStrain's MIP serial protocol (3DM-GX5 class IMUs), the part the robot uses: framing,
 * checksum, a byte-at-a-time parser that resynchronises after garbage, field iteration, and
 * builders for the commands and data packets.  Both the IMU backend (hal/linux/imu_mip.c) and the
 * simulator's emulated IMU (sim/mip_imu.cpp) speak it through this file.
 *
 * A packet:  0x75 0x65 | descriptor set | payload length N | N payload bytes | MSB LSB
 * The payload is a sequence of fields, each  length L (2..N, itself included) | descriptor |
 * L - 2 data bytes.  The checksum is Fletcher-16 over everything before it: two 8-bit running
 * sums a += byte, b += a, sent a then b.  Numbers are big-endian; floats are IEEE-754 single.
 *
 * Written by hand: MicroStrain's own MIP SDK (mip_sdk, MIT) is not packaged in Debian, and the
 * subset used here is a few hundred lines.  docs/hardware.md lists the commands and fields.
 */
#ifndef DB_MIP_H
#define DB_MIP_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define DB_MIP_SYNC1 0x75
#define DB_MIP_SYNC2 0x65
#define DB_MIP_HEADER 4
#define DB_MIP_MAX_PAYLOAD 255
#define DB_MIP_MAX_PACKET (DB_MIP_HEADER + DB_MIP_MAX_PAYLOAD + 2)

/* Descriptor sets. */
#define DB_MIP_SET_BASE 0x01      /* base commands */
#define DB_MIP_SET_3DM 0x0C       /* 3DM (device) commands */
#define DB_MIP_SET_IMU_DATA 0x80  /* sensor data */

/* Base commands (set 0x01). */
#define DB_MIP_CMD_PING 0x01
#define DB_MIP_CMD_IDLE 0x02
#define DB_MIP_CMD_DEVICE_INFO 0x03
#define DB_MIP_CMD_RESUME 0x06
/* 3DM commands (set 0x0C). */
#define DB_MIP_CMD_IMU_BASE_RATE 0x06 /* reply field 0x83: base rate, Hz (u16) */
#define DB_MIP_CMD_IMU_FORMAT 0x08    /* function, count, (descriptor u8, decimation u16) x count */
#define DB_MIP_CMD_STREAM 0x11        /* function, device (1 = IMU), enable (0/1) */
#define DB_MIP_FUNC_APPLY 0x01        /* the "use new settings" function selector */

/* Reply fields. */
#define DB_MIP_FIELD_ACK 0xF1         /* echoed command descriptor, error code (0 = OK) */
#define DB_MIP_FIELD_BASE_RATE 0x83
/* IMU data fields (set 0x80). */
#define DB_MIP_FIELD_ACCEL 0x04       /* scaled accelerometer, 3 floats, g (specific force, FRD) */
#define DB_MIP_FIELD_GYRO 0x05        /* scaled gyro, 3 floats, rad/s (FRD) */
#define DB_MIP_FIELD_QUAT 0x0A        /* complementary-filter quaternion, 4 floats, w x y z */

/* ACK error codes. */
#define DB_MIP_ACK_OK 0x00
#define DB_MIP_ACK_UNKNOWN 0x01
#define DB_MIP_ACK_INVALID 0x02

uint16_t db_mip_checksum(const uint8_t *bytes, size_t n);

/* ---- building --------------------------------------------------------------------------- */

struct db_mip_builder {
	uint8_t buf[DB_MIP_MAX_PACKET];
	size_t len;    /* bytes used so far (header included) */
	bool overflow; /* a field did not fit: db_mip_finish refuses */
};

void db_mip_begin(struct db_mip_builder *b, uint8_t descriptor_set);
/* Append a field of n data bytes; sets overflow when it does not fit. */
void db_mip_field(struct db_mip_builder *b, uint8_t descriptor, const void *data, size_t n);
/* Write the length and checksum; the packet's size, or 0 after an overflow. */
size_t db_mip_finish(struct db_mip_builder *b);

/* Big-endian helpers (no alignment assumed). */
void db_mip_put_u16(uint8_t *p, uint16_t v);
void db_mip_put_u32(uint8_t *p, uint32_t v);
void db_mip_put_f32(uint8_t *p, float v);
uint16_t db_mip_get_u16(const uint8_t *p);
uint32_t db_mip_get_u32(const uint8_t *p);
float db_mip_get_f32(const uint8_t *p);

/* ---- parsing ---------------------------------------------------------------------------- */

struct db_mip_packet {
	uint8_t descriptor_set;
	uint8_t payload_len;
	uint8_t payload[DB_MIP_MAX_PAYLOAD];
};

struct db_mip_parser_stats {
	uint64_t packets;        /* well-formed packets returned */
	uint64_t bad_checksum;   /* framed but the checksum failed */
	uint64_t bad_fields;     /* checksum right, field lengths wrong (not returned) */
	uint64_t skipped_bytes;  /* bytes outside any packet (garbage, lost sync) */
};

struct db_mip_parser {
	struct db_mip_packet pkt;     /* the last packet returned */
	uint8_t raw[DB_MIP_MAX_PACKET]; /* the candidate packet so far, from its sync bytes */
	size_t rlen;
	struct db_mip_parser_stats stats;
};

void db_mip_parser_init(struct db_mip_parser *p);

/*
 * Feed bytes; stops after the first complete packet.  Returns the bytes consumed (<= n) and sets
 * *got when p->pkt holds a packet that passed the checksum and whose fields tile the payload
 * exactly.  After a checksum failure the parser rescans from the byte after the bad packet's
 * sync, so a packet hidden in garbage is still found.  Never reads past n.
 */
size_t db_mip_parse(struct db_mip_parser *p, const uint8_t *bytes, size_t n, bool *got);

/* Fields of a packet: *off starts at 0; returns false at the end.  Only valid packets (from
 * db_mip_parse) are guaranteed to tile; a malformed one ends the iteration. */
bool db_mip_next_field(const struct db_mip_packet *pkt, size_t *off, uint8_t *descriptor,
		       const uint8_t **data, size_t *len);

/* Does a packet tile its payload with well-formed fields? */
bool db_mip_fields_ok(const uint8_t *payload, size_t len);

#ifdef __cplusplus
}
#endif
#endif
