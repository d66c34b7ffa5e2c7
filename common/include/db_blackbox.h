/* SPDX-License-Identifier: Apache-2.0 */
/*
 * The black box's on-disk format: a file header, then length- and CRC-framed records (mode
 * changes, commands, failsafes, faults, operator text, telemetry snapshots).  Shared by the
 * firmware's writer (firmware/blackbox.c) and the reader/converter (tools/blackbox.c).
 * docs/blackbox.md describes the format byte by byte.
 *
 * Every multi-byte field is little-endian and written byte by byte, so the format does not
 * depend on the host.  Integrity: CRC-32C (Castagnoli, reflected polynomial 0x82F63B78, init and
 * final XOR 0xFFFFFFFF; check value crc32c("123456789") = 0xE3069283).
 *
 * A file is outside input for a reader: db_bb_reader_next() checks every length against the
 * buffer and every record against its CRC, resynchronises after torn or corrupt bytes, and never
 * reads outside the buffer it was given, whatever the bytes.
 */
#ifndef DB_BLACKBOX_H
#define DB_BLACKBOX_H
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "db_robot.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- file header (DB_BB_HEADER_LEN bytes at offset 0) ---------------------------------------- */
#define DB_BB_FILE_MAGIC "DBBLKBOX" /* 8 bytes, no NUL on disk */
#define DB_BB_VERSION 1
#define DB_BB_HEADER_LEN 64
#define DB_BB_ROBOT_ID_LEN 16    /* on disk, NUL-padded; the decoded string is NUL-terminated */
#define DB_BB_FIRMWARE_ID_LEN 12

struct db_bb_file_header {
	uint16_t version;        /* DB_BB_VERSION */
	uint32_t segment;        /* 0 for the first file of a run, 1, 2, ... after each rotation */
	uint64_t start_unix_us;  /* wall clock (CLOCK_REALTIME) when the file was opened */
	uint64_t start_t_us;     /* the records' clock (t_us) at the same moment */
	char robot_id[DB_BB_ROBOT_ID_LEN + 1];
	char firmware_id[DB_BB_FIRMWARE_ID_LEN + 1];
};

/* Encode h into dst (DB_BB_HEADER_LEN bytes); strings longer than their field are cut. */
void db_bb_header_encode(uint8_t dst[DB_BB_HEADER_LEN], const struct db_bb_file_header *h);
/*
 * Decode a header from the first len bytes of src.
 * @retval 0        decoded (a version other than DB_BB_VERSION is decoded and left to the caller)
 * @retval -ENODATA len < DB_BB_HEADER_LEN
 * @retval -EPROTO  wrong magic, header length or CRC
 */
int db_bb_header_decode(const uint8_t *src, size_t len, struct db_bb_file_header *h);

/* ---- records --------------------------------------------------------------------------------
 *   off  size
 *   0    2    sync 0xDB 0xBB
 *   2    2    len: payload bytes, 0..DB_BB_PAYLOAD_MAX
 *   4    1    kind (enum db_bb_kind)
 *   5    8    t_us: the writer's clock (the control loop's now_us)
 *   13   len  payload
 *   13+len 4  CRC-32C of bytes [2, 13+len): length, kind, time and payload
 */
#define DB_BB_SYNC0 0xDBu
#define DB_BB_SYNC1 0xBBu
#define DB_BB_FRAME_HEAD 13
#define DB_BB_FRAME_OVERHEAD 17 /* head + CRC */
#define DB_BB_PAYLOAD_MAX 240   /* also the writer's ring slot size */
#define DB_BB_RECORD_MAX (DB_BB_FRAME_OVERHEAD + DB_BB_PAYLOAD_MAX)
#define DB_BB_TEXT_MAX 200      /* text carried by a record, bytes */

enum db_bb_kind {
	DB_BB_KIND_MODE = 1,     /* u8 from, u8 to, reason text */
	DB_BB_KIND_COMMAND = 2,  /* u32 msgid, u8 sysid, u8 compid, u16 command, u8 result, summary */
	DB_BB_KIND_FAILSAFE = 3, /* u8 id, u8 action, u8 active, text */
	DB_BB_KIND_FAULT = 4,    /* u8 severity (MAV_SEVERITY), text */
	DB_BB_KIND_TEXT = 5,     /* u8 severity (MAV_SEVERITY), operator line */
	DB_BB_KIND_SNAPSHOT = 6, /* struct db_bb_snapshot, DB_BB_SNAPSHOT_LEN bytes */
	DB_BB_KIND_LOST = 7,     /* u64 records the writer dropped so far (ring full); written by the writer */
	DB_BB_KIND_COUNT_
};
#define DB_BB_COMMAND_NONE 0      /* command field of a message that is not COMMAND_LONG/INT */
#define DB_BB_RESULT_NONE 0xFFu   /* result field when there is no MAV_RESULT */

/* Indices of db_bb_snapshot.effort. */
enum db_bb_effort { DB_BB_SURGE, DB_BB_HEAVE, DB_BB_PITCH, DB_BB_ROLL, DB_BB_YAW, DB_BB_EFFORTS };

/*
 * One telemetry snapshot; the record's t_us is its time.  Every field is 4 bytes, so the encoded
 * payload is these words in order, each little-endian (DB_BB_SNAPSHOT_LEN bytes).  Adding a field
 * means a new format version.
 */
struct db_bb_snapshot {
	uint32_t mode;                 /* enum control_mode */
	uint32_t failsafe_bits;        /* bit i set: failsafe id i active */
	float depth_m;                 /* positive down */
	float depth_target_m;
	float roll_rad, pitch_rad, yaw_rad; /* NED */
	float effort[DB_BB_EFFORTS];   /* commanded efforts, normalised -1..1 */
	float leg_angle_rad[DB_LEGS];  /* measured, leg order of db_robot.h */
	float leg_target_rad[DB_LEGS];
	float leg_current_a[DB_LEGS];
	float leg_temp_c[DB_LEGS];
	float battery_v;
	uint32_t loop_max_ns;          /* longest tick since the previous snapshot */
	uint32_t loop_overruns;        /* ticks over budget since start */
};
#define DB_BB_SNAPSHOT_WORDS 39
#define DB_BB_SNAPSHOT_LEN (4 * DB_BB_SNAPSHOT_WORDS)

/* ---- payload encoders: dst holds DB_BB_PAYLOAD_MAX bytes; each returns the payload length.
 * Text longer than DB_BB_TEXT_MAX is cut; NULL text is empty. */
uint16_t db_bb_mode_encode(uint8_t *dst, uint8_t from, uint8_t to, const char *reason);
uint16_t db_bb_command_encode(uint8_t *dst, uint32_t msgid, uint8_t sysid, uint8_t compid,
			      uint16_t command, uint8_t result, const char *summary);
uint16_t db_bb_failsafe_encode(uint8_t *dst, uint8_t id, uint8_t action, bool active, const char *text);
uint16_t db_bb_text_encode(uint8_t *dst, uint8_t severity, const char *text); /* FAULT and TEXT */
uint16_t db_bb_snapshot_encode(uint8_t *dst, const struct db_bb_snapshot *s);
uint16_t db_bb_lost_encode(uint8_t *dst, uint64_t dropped);

/*
 * Frame one record into dst (cap bytes).  Returns the bytes written (DB_BB_FRAME_OVERHEAD + len),
 * or 0 if len > DB_BB_PAYLOAD_MAX or the record does not fit in cap.
 */
size_t db_bb_frame(uint8_t *dst, size_t cap, uint8_t kind, uint64_t t_us, const void *payload, uint16_t len);

/* CRC-32C of n bytes, continuing from crc (start with 0). */
uint32_t db_bb_crc32c(uint32_t crc, const void *p, size_t n);

/* ---- decoding ---------------------------------------------------------------------------------- */
struct db_bb_record {
	uint8_t kind;
	uint16_t len;
	uint64_t t_us;
	size_t offset;            /* of the sync bytes, from the start of the buffer */
	const uint8_t *payload;   /* len bytes inside the reader's buffer (the caller still owns it) */
	union {
		struct { uint8_t from, to; } mode;
		struct { uint32_t msgid; uint8_t sysid, compid, result; uint16_t command; } command;
		struct { uint8_t id, action, active; } failsafe;
		struct { uint8_t severity; } text; /* FAULT and TEXT */
		struct db_bb_snapshot snapshot;
		struct { uint64_t dropped; } lost;
	} u;
	/* The record's text, NUL-terminated; bytes outside printable ASCII become '?', so the text is
	 * safe for a terminal (not yet for CSV: quote it). */
	char text[DB_BB_TEXT_MAX + 1];
};

/*
 * Decode a payload of a given kind into rec (kind, len, payload, u, text; t_us and offset are
 * left alone).  0, -EPROTO when the length does not fit the kind, -ENOENT unknown kind.
 */
int db_bb_decode(uint8_t kind, const uint8_t *payload, uint16_t len, struct db_bb_record *rec);

struct db_bb_reader_stats {
	uint64_t records;          /* valid records returned, by kind below */
	uint64_t by_kind[DB_BB_KIND_COUNT_];
	uint64_t bytes_skipped;    /* bytes in no valid record (not counting the file header) */
	uint64_t gaps;             /* runs of skipped bytes */
	uint64_t crc_failures;     /* a frame where one was expected, whole, but with a wrong CRC */
	uint64_t malformed;        /* CRC right but the payload does not fit its kind */
	uint64_t unknown;          /* CRC right but a kind this reader does not know */
	bool truncated_tail;       /* the buffer ends inside a frame that began where one was expected */
	uint64_t first_t_us, last_t_us; /* of the valid records (0 when none) */
};

struct db_bb_reader {
	const uint8_t *buf;
	size_t len, pos;
	bool have_header;
	bool expect;               /* pos is where a record should start (no skipping under way) */
	struct db_bb_file_header header;
	struct db_bb_reader_stats stats;
};

/*
 * Start reading buf (len bytes; the caller owns it and keeps it alive).
 * @retval 0       header valid, records follow it
 * @retval -EPROTO no valid header: records are still scanned for from offset 0
 */
int db_bb_reader_init(struct db_bb_reader *r, const void *buf, size_t len);
/*
 * The next valid record.  1: rec filled; 0: end of buffer.  Torn, corrupt, malformed and unknown
 * records are skipped and counted in r->stats; the reader resynchronises on the next sync bytes
 * that start a whole frame with a valid CRC.
 */
int db_bb_reader_next(struct db_bb_reader *r, struct db_bb_record *rec);

/* Name of a kind ("MODE", "SNAPSHOT", ...), "?" if unknown. */
const char *db_bb_kind_name(uint8_t kind);

#ifdef __cplusplus
}
#endif
#endif
