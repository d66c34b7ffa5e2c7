/* SPDX-License-Identifier: Apache-2.0 */
/*
 * A ring of camera frames in POSIX shared memory: one writer (the simulator's camera), any number
 * of readers (the vision stack, viewers, recorders).  No copies through a socket, no locks: each
 * slot has a sequence lock, so a reader never blocks the writer and always knows whether what it
 * copied is whole.
 *
 * Two ways to read:
 *  - frame-lockstep (deterministic tests): the simulator tells the reader which frame is new in
 *    its VSTEP and does not render again until the reader answers, so db_frame_ring_peek() gives
 *    the pixels in place, stable until the answer;
 *  - live: db_frame_ring_read() copies the newest (or a given) frame and says if it was torn or
 *    already overwritten.
 *
 * The shared memory is outside input for a reader: every size in its header is checked against
 * the mapping once, at open, and copied into struct db_frame_ring; the reader uses only that
 * copy, so a corrupt or hostile segment gives -EPROTO, and a header changed after open cannot
 * make a reader index outside its mapping.
 *
 * Frames count from 1: the ring, the VSTEP message, divebuddy-framegrab and the recorded
 * camera_truth.txt use the same number for the same frame.
 */
#ifndef DB_FRAME_RING_H
#define DB_FRAME_RING_H
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#ifdef __cplusplus
extern "C" {
#endif

/* Only the C functions below touch these atomically; C++ sees the same layout as plain words. */
#ifdef __cplusplus
#define DB_ATOMIC_U64 alignas(8) uint64_t
#else
#include <stdatomic.h>
#define DB_ATOMIC_U64 _Alignas(8) _Atomic uint64_t
#endif

#define DB_FRAME_RING_MAGIC 0x474E5246u /* "FRNG" */
#define DB_FRAME_RING_VERSION 1
#define DB_FRAME_RING_SLOTS 4 /* tunable: a live reader may lag this many frames minus one */
#define DB_FRAME_RING_NAME_MAX 64
#define DB_FRAME_RING_ERR_LEN 256
#define DB_FRAME_FORMAT_BGR24 1u /* 8-bit B, G, R per pixel, rows of stride bytes (OpenCV CV_8UC3) */

struct db_frame_slot {
	DB_ATOMIC_U64 lock; /* even: stable; odd: being written */
	uint64_t frame;        /* frame number held (1, 2, ...); 0 = never written */
	uint64_t t_us;         /* simulated time the frame shows */
	uint64_t checksum;     /* db_frame_checksum() of the pixels */
};

struct db_frame_ring_header {
	uint32_t magic, version;
	uint32_t width, height, stride, format;
	uint32_t slots;
	uint32_t owner_pid;   /* the writer's pid: a ring whose writer is gone is stale */
	uint64_t slot_bytes;  /* >= stride * height */
	uint64_t data_offset; /* from the start of the mapping to slot 0's pixels */
	DB_ATOMIC_U64 latest; /* newest complete frame number, 0 = none yet */
	struct db_frame_slot slot[DB_FRAME_RING_SLOTS];
};

/*
 * One open ring.  The geometry fields are the writer's values, or for a reader the header's as
 * checked at open: every access goes through them, never through the header again.
 */
struct db_frame_ring {
	int fd;
	uint8_t *base;
	size_t size; /* bytes mapped */
	struct db_frame_ring_header *h;
	char name[DB_FRAME_RING_NAME_MAX];
	bool owner; /* the writer: unlinks the name on close (if it still names this ring) */
	uint32_t width, height, stride; /* pixels, pixels, bytes per row */
	uint64_t slot_bytes, data_offset;
	uint64_t dev, ino; /* the writer's segment, to tell it from a newer one of the same name */
};
/* An initialiser for a ring not open (fd -1), for C++ members. */
#define DB_FRAME_RING_CLOSED {-1, NULL, 0, NULL, {0}, false, 0, 0, 0, 0, 0, 0, 0}

struct db_frame_info {
	uint64_t frame, t_us, checksum;
	uint32_t width, height, stride;
};

/*
 * Writer: create the ring under name ("/divebuddy-frames-1234"), width and height in 16..8192,
 * with its tmpfs space reserved.  0, or a negative errno with err (DB_FRAME_RING_ERR_LEN bytes)
 * saying why:
 * @retval -EINVAL bad name or size
 * @retval -EBUSY  a ring of that name belongs to a running process (err names /dev/shm/NAME);
 *                 one whose writer is gone is replaced
 * @retval -ENOSPC not enough room in /dev/shm (err says how many MB it needs)
 */
int db_frame_ring_create(struct db_frame_ring *r, const char *name, uint32_t width, uint32_t height,
			 char *err);
/*
 * Reader: map an existing ring read-only.  -ENOENT no such ring, -EPROTO not a valid ring (or
 * one still being built: retry), err naming the header field that failed and its value.
 */
int db_frame_ring_open(struct db_frame_ring *r, const char *name, char *err);
/* Unmap; the writer also unlinks the name, unless it now names another process's ring. */
void db_frame_ring_close(struct db_frame_ring *r);

/* Writer: the pixels of the slot that will hold frame (>= 1); write them, then commit. */
uint8_t *db_frame_ring_begin(struct db_frame_ring *r, uint64_t frame);
void db_frame_ring_commit(struct db_frame_ring *r, uint64_t frame, uint64_t t_us);

/*
 * Reader, frame-lockstep: the pixels of frame in place, or NULL if the ring does not hold it
 * (overwritten, never written, or the segment shrank under the mapping).  Stable only while the
 * writer waits for this reader.
 */
const uint8_t *db_frame_ring_peek(const struct db_frame_ring *r, uint64_t frame,
				  struct db_frame_info *info);
/*
 * Reader, live: copy frame (0 = the newest) into dst (len >= stride * height).
 * @retval 0       copied whole; info filled
 * @retval -EAGAIN no frame yet
 * @retval -ESTALE the frame was overwritten before or while it was copied (try again: newest)
 * @retval -EINVAL dst too small
 * @retval -EPROTO the segment shrank under the mapping (a broken writer)
 */
int db_frame_ring_read(const struct db_frame_ring *r, uint64_t frame, void *dst, size_t len,
		       struct db_frame_info *info);

/* A fast 64-bit checksum of n bytes (not cryptographic): proves frames arrive unchanged. */
uint64_t db_frame_checksum(const void *p, size_t n);

#ifdef __cplusplus
}
#endif
#endif
