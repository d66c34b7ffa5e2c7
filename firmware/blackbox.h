/* SPDX-License-Identifier: Apache-2.0 */
/*
 * The black box writer.  The 1 kHz loop hands records to blackbox_log(), which copies them into a
 * preallocated single-producer/single-consumer ring and returns: no lock, no allocation, no
 * system call, never a wait.  A writer thread (SCHED_OTHER, set explicitly so it never inherits
 * the loop's SCHED_FIFO) drains the ring every poll_ms, frames the records (db_blackbox.h) and
 * write(2)s them; it fdatasync()s on the policy below.  docs/blackbox.md has the whole story.
 *
 * fsync policy (all tunable in struct blackbox_config):
 *  - write(2) after every drain, every poll_ms (10 ms): a kill -9 of the process loses only what
 *    was still in the ring, i.e. at most the last poll_ms of records;
 *  - fdatasync() once sync_period_ms (100 ms) has passed since the last one, or sync_bytes
 *    (64 KiB) have been written since it, whichever comes first, and right after any drain that
 *    held a MODE, FAILSAFE or FAULT record: a power loss loses at most about
 *    poll_ms + sync_period_ms + one fdatasync's duration of records.
 *
 * Threads: blackbox_log() from one thread only (the control loop); the other functions from the
 * thread that opened the black box.  blackbox_stats() and blackbox_dropped() from any thread.
 */
#ifndef FW_BLACKBOX_H
#define FW_BLACKBOX_H

#include <stdbool.h>
#include <stdint.h>

#include "db_blackbox.h"

#ifdef __cplusplus
extern "C" {
#endif

#define BLACKBOX_ERR_LEN 256
#define BLACKBOX_PATH_MAX 512

/* Zero in any field means its default. */
struct blackbox_config {
	uint32_t ring_slots;     /* power of two, default 4096 (4 s of 1 kHz records); 256 bytes each */
	uint32_t poll_ms;        /* writer wakes and writes this often; default 10 */
	uint32_t sync_period_ms; /* fdatasync at least this often while records arrive; default 100 */
	uint32_t sync_bytes;     /* ... or after this many bytes; default 65536 */
	uint64_t rotate_bytes;   /* start a new file past this size; default 0 = never */
	uint64_t start_t_us;     /* the records' clock (the loop's now_us) at open, for the header */
	const char *robot_id;    /* for the header; NULL = "" (copied at open) */
	const char *firmware_id;
};

struct blackbox_stats {
	uint64_t logged;         /* accepted by blackbox_log */
	uint64_t dropped;        /* refused by blackbox_log: ring full */
	uint64_t rejected;       /* refused by blackbox_log: payload longer than DB_BB_PAYLOAD_MAX */
	uint64_t written;        /* records handed to the kernel (write(2) returned) */
	uint64_t synced;         /* records covered by a completed fdatasync */
	uint64_t synced_t_us;    /* t_us of the newest of those */
	uint64_t bytes_written;  /* including file headers */
	uint64_t syncs;
	uint64_t sync_max_us;    /* longest fdatasync */
	uint64_t write_errors;   /* failed write/fdatasync/rotation calls; their records are lost */
	int last_errno;          /* of the last of those, positive; 0 none */
	uint32_t ring_high_water;/* most slots in use at once */
	uint32_t segment;        /* current file's segment number (rotations so far) */
	int writer_policy;       /* the writer thread's scheduling policy (SCHED_OTHER) */
};

struct blackbox_impl;
struct blackbox {
	struct blackbox_impl *p; /* owned; NULL when closed */
};

/*
 * Create the black box file and start the writer thread.  path: a file to create, or an existing
 * folder, in which the file is named by its UTC start time, blackbox-YYYYMMDDTHHMMSSZ.dbb (-2,
 * -3, ... appended if taken).  An existing file is never overwritten.  Rotated segments are
 * named like the first with -001, -002, ... before ".dbb" (or after the name if it has none).
 * cfg: NULL for every default.  Allocates everything here, at start-up.
 * @retval 0        running; blackbox_path() names the file
 * @retval -EEXIST  path exists and is not a folder (refused: the black box never overwrites)
 * @retval -EINVAL  ring_slots not a power of two, or path too long
 * @retval -errno   the file could not be created or written, or the thread not started (err says)
 */
int blackbox_open(struct blackbox *b, const char *path, const struct blackbox_config *cfg, char *err);
/*
 * The same on a file descriptor that the caller opened and still owns (a pipe, a socket, a
 * file).  fdatasync only where fd is a regular file; never rotates.
 */
int blackbox_open_fd(struct blackbox *b, int fd, const struct blackbox_config *cfg, char *err);

/*
 * Hand one record to the writer (kind: enum db_bb_kind; payload: len bytes, encoded with the
 * db_bb_*_encode functions; copied).  Real-time safe: never blocks, allocates or makes a system
 * call.  false: not logged (ring full: counted in dropped; len > DB_BB_PAYLOAD_MAX: rejected; or
 * the black box is not open).
 */
bool blackbox_log(struct blackbox *b, uint8_t kind, uint64_t t_us, const void *payload, uint16_t len);

/* Encode-and-log helpers for the loop (the same guarantees: a payload on the stack, no calls out). */
bool blackbox_log_snapshot(struct blackbox *b, uint64_t t_us, const struct db_bb_snapshot *s);
bool blackbox_log_mode(struct blackbox *b, uint64_t t_us, uint8_t from, uint8_t to, const char *reason);
bool blackbox_log_command(struct blackbox *b, uint64_t t_us, uint32_t msgid, uint8_t sysid, uint8_t compid,
			  uint16_t command, uint8_t result, const char *summary);
bool blackbox_log_failsafe(struct blackbox *b, uint64_t t_us, uint8_t id, uint8_t action, bool active,
			   const char *text);
bool blackbox_log_fault(struct blackbox *b, uint64_t t_us, uint8_t severity, const char *text);
bool blackbox_log_text(struct blackbox *b, uint64_t t_us, uint8_t severity, const char *text);

/* Records refused because the ring was full, since open. */
uint64_t blackbox_dropped(const struct blackbox *b);
/* Slots in use now (logged, not yet framed by the writer). */
uint32_t blackbox_pending(const struct blackbox *b);
void blackbox_stats(const struct blackbox *b, struct blackbox_stats *out);
/* Name of the file being written ("" for blackbox_open_fd). */
const char *blackbox_path(const struct blackbox *b);

/*
 * Write everything logged so far, fdatasync, stop and join the writer, close the file and free.
 * Returns 0, or the negative errno of the last write error since open.  Safe on a closed or
 * never-opened (zeroed) black box.
 */
int blackbox_close(struct blackbox *b);

#ifdef __cplusplus
}
#endif
#endif
