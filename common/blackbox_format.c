/* SPDX-License-Identifier: Apache-2.0 */
#include "db_blackbox.h"

#include <errno.h>
#include <string.h>

_Static_assert(sizeof(struct db_bb_snapshot) == DB_BB_SNAPSHOT_LEN, "snapshot: every field 4 bytes, no padding");
_Static_assert(sizeof(float) == 4, "IEEE-754 single");
_Static_assert(DB_BB_TEXT_MAX + 10 <= DB_BB_PAYLOAD_MAX, "the largest fixed part plus text fits a payload");
_Static_assert(DB_BB_SNAPSHOT_LEN <= DB_BB_PAYLOAD_MAX, "a snapshot fits a payload");

/* CRC-32C (Castagnoli), reflected polynomial 0x82F63B78: table of one byte at a time. */
static const uint32_t crc32c_table[256] = {
	0x00000000, 0xf26b8303, 0xe13b70f7, 0x1350f3f4, 0xc79a971f, 0x35f1141c,
	0x26a1e7e8, 0xd4ca64eb, 0x8ad958cf, 0x78b2dbcc, 0x6be22838, 0x9989ab3b,
	0x4d43cfd0, 0xbf284cd3, 0xac78bf27, 0x5e133c24, 0x105ec76f, 0xe235446c,
	0xf165b798, 0x030e349b, 0xd7c45070, 0x25afd373, 0x36ff2087, 0xc494a384,
	0x9a879fa0, 0x68ec1ca3, 0x7bbcef57, 0x89d76c54, 0x5d1d08bf, 0xaf768bbc,
	0xbc267848, 0x4e4dfb4b, 0x20bd8ede, 0xd2d60ddd, 0xc186fe29, 0x33ed7d2a,
	0xe72719c1, 0x154c9ac2, 0x061c6936, 0xf477ea35, 0xaa64d611, 0x580f5512,
	0x4b5fa6e6, 0xb93425e5, 0x6dfe410e, 0x9f95c20d, 0x8cc531f9, 0x7eaeb2fa,
	0x30e349b1, 0xc288cab2, 0xd1d83946, 0x23b3ba45, 0xf779deae, 0x05125dad,
	0x1642ae59, 0xe4292d5a, 0xba3a117e, 0x4851927d, 0x5b016189, 0xa96ae28a,
	0x7da08661, 0x8fcb0562, 0x9c9bf696, 0x6ef07595, 0x417b1dbc, 0xb3109ebf,
	0xa0406d4b, 0x522bee48, 0x86e18aa3, 0x748a09a0, 0x67dafa54, 0x95b17957,
	0xcba24573, 0x39c9c670, 0x2a993584, 0xd8f2b687, 0x0c38d26c, 0xfe53516f,
	0xed03a29b, 0x1f682198, 0x5125dad3, 0xa34e59d0, 0xb01eaa24, 0x42752927,
	0x96bf4dcc, 0x64d4cecf, 0x77843d3b, 0x85efbe38, 0xdbfc821c, 0x2997011f,
	0x3ac7f2eb, 0xc8ac71e8, 0x1c661503, 0xee0d9600, 0xfd5d65f4, 0x0f36e6f7,
	0x61c69362, 0x93ad1061, 0x80fde395, 0x72966096, 0xa65c047d, 0x5437877e,
	0x4767748a, 0xb50cf789, 0xeb1fcbad, 0x197448ae, 0x0a24bb5a, 0xf84f3859,
	0x2c855cb2, 0xdeeedfb1, 0xcdbe2c45, 0x3fd5af46, 0x7198540d, 0x83f3d70e,
	0x90a324fa, 0x62c8a7f9, 0xb602c312, 0x44694011, 0x5739b3e5, 0xa55230e6,
	0xfb410cc2, 0x092a8fc1, 0x1a7a7c35, 0xe811ff36, 0x3cdb9bdd, 0xceb018de,
	0xdde0eb2a, 0x2f8b6829, 0x82f63b78, 0x709db87b, 0x63cd4b8f, 0x91a6c88c,
	0x456cac67, 0xb7072f64, 0xa457dc90, 0x563c5f93, 0x082f63b7, 0xfa44e0b4,
	0xe9141340, 0x1b7f9043, 0xcfb5f4a8, 0x3dde77ab, 0x2e8e845f, 0xdce5075c,
	0x92a8fc17, 0x60c37f14, 0x73938ce0, 0x81f80fe3, 0x55326b08, 0xa759e80b,
	0xb4091bff, 0x466298fc, 0x1871a4d8, 0xea1a27db, 0xf94ad42f, 0x0b21572c,
	0xdfeb33c7, 0x2d80b0c4, 0x3ed04330, 0xccbbc033, 0xa24bb5a6, 0x502036a5,
	0x4370c551, 0xb11b4652, 0x65d122b9, 0x97baa1ba, 0x84ea524e, 0x7681d14d,
	0x2892ed69, 0xdaf96e6a, 0xc9a99d9e, 0x3bc21e9d, 0xef087a76, 0x1d63f975,
	0x0e330a81, 0xfc588982, 0xb21572c9, 0x407ef1ca, 0x532e023e, 0xa145813d,
	0x758fe5d6, 0x87e466d5, 0x94b49521, 0x66df1622, 0x38cc2a06, 0xcaa7a905,
	0xd9f75af1, 0x2b9cd9f2, 0xff56bd19, 0x0d3d3e1a, 0x1e6dcdee, 0xec064eed,
	0xc38d26c4, 0x31e6a5c7, 0x22b65633, 0xd0ddd530, 0x0417b1db, 0xf67c32d8,
	0xe52cc12c, 0x1747422f, 0x49547e0b, 0xbb3ffd08, 0xa86f0efc, 0x5a048dff,
	0x8ecee914, 0x7ca56a17, 0x6ff599e3, 0x9d9e1ae0, 0xd3d3e1ab, 0x21b862a8,
	0x32e8915c, 0xc083125f, 0x144976b4, 0xe622f5b7, 0xf5720643, 0x07198540,
	0x590ab964, 0xab613a67, 0xb831c993, 0x4a5a4a90, 0x9e902e7b, 0x6cfbad78,
	0x7fab5e8c, 0x8dc0dd8f, 0xe330a81a, 0x115b2b19, 0x020bd8ed, 0xf0605bee,
	0x24aa3f05, 0xd6c1bc06, 0xc5914ff2, 0x37faccf1, 0x69e9f0d5, 0x9b8273d6,
	0x88d28022, 0x7ab90321, 0xae7367ca, 0x5c18e4c9, 0x4f48173d, 0xbd23943e,
	0xf36e6f75, 0x0105ec76, 0x12551f82, 0xe03e9c81, 0x34f4f86a, 0xc69f7b69,
	0xd5cf889d, 0x27a40b9e, 0x79b737ba, 0x8bdcb4b9, 0x988c474d, 0x6ae7c44e,
	0xbe2da0a5, 0x4c4623a6, 0x5f16d052, 0xad7d5351,
};

uint32_t db_bb_crc32c(uint32_t crc, const void *p, size_t n)
{
	const uint8_t *b = p;
	crc = ~crc;
	while (n--)
		crc = crc32c_table[(crc ^ *b++) & 0xFF] ^ (crc >> 8);
	return ~crc;
}

static void put_u16(uint8_t *d, uint16_t v) { d[0] = (uint8_t)v, d[1] = (uint8_t)(v >> 8); }
static void put_u32(uint8_t *d, uint32_t v)
{
	for (int i = 0; i < 4; i++)
		d[i] = (uint8_t)(v >> (8 * i));
}
static void put_u64(uint8_t *d, uint64_t v)
{
	for (int i = 0; i < 8; i++)
		d[i] = (uint8_t)(v >> (8 * i));
}
static uint16_t get_u16(const uint8_t *s) { return (uint16_t)(s[0] | s[1] << 8); }
static uint32_t get_u32(const uint8_t *s)
{
	return (uint32_t)s[0] | (uint32_t)s[1] << 8 | (uint32_t)s[2] << 16 | (uint32_t)s[3] << 24;
}
static uint64_t get_u64(const uint8_t *s) { return (uint64_t)get_u32(s) | (uint64_t)get_u32(s + 4) << 32; }

/* Copy at most max bytes of a NUL-terminated string (NULL = empty); returns the bytes copied. */
static uint16_t put_text(uint8_t *d, const char *text, size_t max)
{
	size_t n = text ? strnlen(text, max) : 0;
	memcpy(d, text ? text : "", n);
	return (uint16_t)n;
}

/* Printable ASCII, NUL-terminated, into dst (DB_BB_TEXT_MAX + 1 bytes). */
static void get_text(char *dst, const uint8_t *s, size_t n)
{
	if (n > DB_BB_TEXT_MAX)
		n = DB_BB_TEXT_MAX;
	for (size_t i = 0; i < n; i++)
		dst[i] = s[i] >= 0x20 && s[i] < 0x7F ? (char)s[i] : '?';
	dst[n] = 0;
}

/* ---- header ---------------------------------------------------------------------------------- */

void db_bb_header_encode(uint8_t dst[DB_BB_HEADER_LEN], const struct db_bb_file_header *h)
{
	memset(dst, 0, DB_BB_HEADER_LEN);
	memcpy(dst, DB_BB_FILE_MAGIC, 8);
	put_u16(dst + 8, h->version);
	put_u16(dst + 10, DB_BB_HEADER_LEN);
	put_u32(dst + 12, h->segment);
	put_u64(dst + 16, h->start_unix_us);
	put_u64(dst + 24, h->start_t_us);
	put_text(dst + 32, h->robot_id, DB_BB_ROBOT_ID_LEN);
	put_text(dst + 48, h->firmware_id, DB_BB_FIRMWARE_ID_LEN);
	put_u32(dst + 60, db_bb_crc32c(0, dst, 60));
}

int db_bb_header_decode(const uint8_t *src, size_t len, struct db_bb_file_header *h)
{
	if (len < DB_BB_HEADER_LEN)
		return -ENODATA;
	if (memcmp(src, DB_BB_FILE_MAGIC, 8) || get_u16(src + 10) != DB_BB_HEADER_LEN ||
	    get_u32(src + 60) != db_bb_crc32c(0, src, 60))
		return -EPROTO;
	memset(h, 0, sizeof *h);
	h->version = get_u16(src + 8);
	h->segment = get_u32(src + 12);
	h->start_unix_us = get_u64(src + 16);
	h->start_t_us = get_u64(src + 24);
	get_text(h->robot_id, src + 32, strnlen((const char *)src + 32, DB_BB_ROBOT_ID_LEN));
	get_text(h->firmware_id, src + 48, strnlen((const char *)src + 48, DB_BB_FIRMWARE_ID_LEN));
	return 0;
}

/* ---- payloads -------------------------------------------------------------------------------- */

uint16_t db_bb_mode_encode(uint8_t *dst, uint8_t from, uint8_t to, const char *reason)
{
	dst[0] = from;
	dst[1] = to;
	return (uint16_t)(2 + put_text(dst + 2, reason, DB_BB_TEXT_MAX));
}

uint16_t db_bb_command_encode(uint8_t *dst, uint32_t msgid, uint8_t sysid, uint8_t compid,
			      uint16_t command, uint8_t result, const char *summary)
{
	put_u32(dst, msgid);
	dst[4] = sysid;
	dst[5] = compid;
	put_u16(dst + 6, command);
	dst[8] = result;
	return (uint16_t)(9 + put_text(dst + 9, summary, DB_BB_TEXT_MAX));
}

uint16_t db_bb_failsafe_encode(uint8_t *dst, uint8_t id, uint8_t action, bool active, const char *text)
{
	dst[0] = id;
	dst[1] = action;
	dst[2] = active;
	return (uint16_t)(3 + put_text(dst + 3, text, DB_BB_TEXT_MAX));
}

uint16_t db_bb_text_encode(uint8_t *dst, uint8_t severity, const char *text)
{
	dst[0] = severity;
	return (uint16_t)(1 + put_text(dst + 1, text, DB_BB_TEXT_MAX));
}

uint16_t db_bb_snapshot_encode(uint8_t *dst, const struct db_bb_snapshot *s)
{
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
	/* The struct's memory already is the encoding (4-byte words, no padding, little-endian):
	 * one copy, ~15 ns instead of ~100 ns word by word, in the 1 kHz path. */
	memcpy(dst, s, DB_BB_SNAPSHOT_LEN);
#else
	uint32_t w[DB_BB_SNAPSHOT_WORDS];
	memcpy(w, s, sizeof w);
	for (int i = 0; i < DB_BB_SNAPSHOT_WORDS; i++)
		put_u32(dst + 4 * i, w[i]);
#endif
	return DB_BB_SNAPSHOT_LEN;
}

uint16_t db_bb_lost_encode(uint8_t *dst, uint64_t dropped)
{
	put_u64(dst, dropped);
	return 8;
}

size_t db_bb_frame(uint8_t *dst, size_t cap, uint8_t kind, uint64_t t_us, const void *payload, uint16_t len)
{
	if (len > DB_BB_PAYLOAD_MAX || cap < (size_t)DB_BB_FRAME_OVERHEAD + len || (len && !payload))
		return 0;
	dst[0] = DB_BB_SYNC0;
	dst[1] = DB_BB_SYNC1;
	put_u16(dst + 2, len);
	dst[4] = kind;
	put_u64(dst + 5, t_us);
	if (len)
		memcpy(dst + DB_BB_FRAME_HEAD, payload, len);
	put_u32(dst + DB_BB_FRAME_HEAD + len, db_bb_crc32c(0, dst + 2, (size_t)DB_BB_FRAME_HEAD - 2 + len));
	return (size_t)DB_BB_FRAME_OVERHEAD + len;
}

/* ---- decoding -------------------------------------------------------------------------------- */

int db_bb_decode(uint8_t kind, const uint8_t *p, uint16_t len, struct db_bb_record *rec)
{
	rec->kind = kind;
	rec->len = len;
	rec->payload = p;
	rec->text[0] = 0;
	memset(&rec->u, 0, sizeof rec->u);
	switch (kind) {
	case DB_BB_KIND_MODE:
		if (len < 2 || len > 2 + DB_BB_TEXT_MAX)
			return -EPROTO;
		rec->u.mode.from = p[0];
		rec->u.mode.to = p[1];
		get_text(rec->text, p + 2, len - 2u);
		return 0;
	case DB_BB_KIND_COMMAND:
		if (len < 9 || len > 9 + DB_BB_TEXT_MAX)
			return -EPROTO;
		rec->u.command.msgid = get_u32(p);
		rec->u.command.sysid = p[4];
		rec->u.command.compid = p[5];
		rec->u.command.command = get_u16(p + 6);
		rec->u.command.result = p[8];
		get_text(rec->text, p + 9, len - 9u);
		return 0;
	case DB_BB_KIND_FAILSAFE:
		if (len < 3 || len > 3 + DB_BB_TEXT_MAX)
			return -EPROTO;
		rec->u.failsafe.id = p[0];
		rec->u.failsafe.action = p[1];
		rec->u.failsafe.active = p[2];
		get_text(rec->text, p + 3, len - 3u);
		return 0;
	case DB_BB_KIND_FAULT:
	case DB_BB_KIND_TEXT:
		if (len < 1 || len > 1 + DB_BB_TEXT_MAX)
			return -EPROTO;
		rec->u.text.severity = p[0];
		get_text(rec->text, p + 1, len - 1u);
		return 0;
	case DB_BB_KIND_SNAPSHOT: {
		if (len != DB_BB_SNAPSHOT_LEN)
			return -EPROTO;
		uint32_t w[DB_BB_SNAPSHOT_WORDS];
		for (int i = 0; i < DB_BB_SNAPSHOT_WORDS; i++)
			w[i] = get_u32(p + 4 * i);
		memcpy(&rec->u.snapshot, w, sizeof w);
		return 0;
	}
	case DB_BB_KIND_LOST:
		if (len != 8)
			return -EPROTO;
		rec->u.lost.dropped = get_u64(p);
		return 0;
	default:
		return -ENOENT;
	}
}

const char *db_bb_kind_name(uint8_t kind)
{
	static const char *const names[DB_BB_KIND_COUNT_] = {
		[DB_BB_KIND_MODE] = "MODE",	    [DB_BB_KIND_COMMAND] = "COMMAND", [DB_BB_KIND_FAILSAFE] = "FAILSAFE",
		[DB_BB_KIND_FAULT] = "FAULT",	    [DB_BB_KIND_TEXT] = "TEXT",       [DB_BB_KIND_SNAPSHOT] = "SNAPSHOT",
		[DB_BB_KIND_LOST] = "LOST",
	};
	return kind < DB_BB_KIND_COUNT_ && names[kind] ? names[kind] : "?";
}

int db_bb_reader_init(struct db_bb_reader *r, const void *buf, size_t len)
{
	memset(r, 0, sizeof *r);
	r->buf = buf;
	r->len = buf ? len : 0;
	r->expect = true;
	if (db_bb_header_decode(r->buf, r->len, &r->header) == 0) {
		r->have_header = true;
		r->pos = DB_BB_HEADER_LEN;
		return 0;
	}
	return -EPROTO;
}

/* Bytes [r->pos, r->pos + n) are in no record. */
static void skip(struct db_bb_reader *r, size_t n)
{
	if (r->expect)
		r->stats.gaps++;
	r->expect = false;
	r->stats.bytes_skipped += n;
	r->pos += n;
}

int db_bb_reader_next(struct db_bb_reader *r, struct db_bb_record *rec)
{
	while (r->pos < r->len) {
		const uint8_t *p = r->buf + r->pos;
		const size_t left = r->len - r->pos;
		if (p[0] != DB_BB_SYNC0 || (left >= 2 && p[1] != DB_BB_SYNC1)) {
			/* Jump to the next possible sync byte at once. */
			const uint8_t *q = memchr(p + 1, DB_BB_SYNC0, left - 1);
			skip(r, q ? (size_t)(q - p) : left);
			continue;
		}
		if (left < DB_BB_FRAME_HEAD) {
			if (r->expect)
				r->stats.truncated_tail = true;
			skip(r, left);
			continue;
		}
		const uint16_t len = get_u16(p + 2);
		if (len > DB_BB_PAYLOAD_MAX) {
			skip(r, 1);
			continue;
		}
		const size_t total = (size_t)DB_BB_FRAME_OVERHEAD + len;
		if (total > left) {
			/* Either the torn last record or false sync bytes: look on inside it. */
			if (r->expect)
				r->stats.truncated_tail = true;
			skip(r, 1);
			continue;
		}
		if (get_u32(p + DB_BB_FRAME_HEAD + len) != db_bb_crc32c(0, p + 2, (size_t)DB_BB_FRAME_HEAD - 2 + len)) {
			if (r->expect)
				r->stats.crc_failures++;
			skip(r, 1);
			continue;
		}
		/* A whole frame with a valid CRC: later frames cannot be the torn tail. */
		r->stats.truncated_tail = false;
		r->expect = true;
		r->pos += total;
		const uint8_t kind = p[4];
		int rc = db_bb_decode(kind, p + DB_BB_FRAME_HEAD, len, rec);
		if (rc == -ENOENT) {
			r->stats.unknown++;
			continue;
		}
		if (rc) {
			r->stats.malformed++;
			continue;
		}
		rec->t_us = get_u64(p + 5);
		rec->offset = (size_t)(p - r->buf);
		r->stats.records++;
		r->stats.by_kind[kind]++;
		if (r->stats.records == 1)
			r->stats.first_t_us = rec->t_us;
		r->stats.last_t_us = rec->t_us;
		return 1;
	}
	return 0;
}
