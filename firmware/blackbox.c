/* SPDX-License-Identifier: Apache-2.0 */
#include "blackbox.h"

#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <stdalign.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

/* Defaults of struct blackbox_config (all tunable there). */
#define BLACKBOX_DEFAULT_SLOTS 4096u
#define BLACKBOX_DEFAULT_POLL_MS 10u
#define BLACKBOX_DEFAULT_SYNC_PERIOD_MS 100u
#define BLACKBOX_DEFAULT_SYNC_BYTES 65536u
#define BLACKBOX_SLOTS_MAX (1u << 20)
/* The writer's staging buffer: one write(2) per this many bytes at most. */
#define BLACKBOX_STAGE_BYTES (64u * 1024u)

struct blackbox_slot {
	uint64_t t_us;
	uint16_t len;
	uint8_t kind;
	uint8_t pad_[5];
	uint8_t payload[DB_BB_PAYLOAD_MAX];
};
_Static_assert(sizeof(struct blackbox_slot) == 256, "a slot is 256 bytes");

struct blackbox_impl {
	/* The producer's cache line: written only by blackbox_log. */
	alignas(64) _Atomic uint64_t head; /* slots ever published */
	uint64_t tail_cache;               /* the producer's last look at tail */
	_Atomic uint64_t dropped, rejected;
	/* The consumer's cache line. */
	alignas(64) _Atomic uint64_t tail; /* slots ever consumed */
	/* Read-mostly after open. */
	alignas(64) struct blackbox_slot *slots;
	uint32_t nslots, mask;
	struct blackbox_config cfg;
	char robot_id[DB_BB_ROBOT_ID_LEN + 1], firmware_id[DB_BB_FIRMWARE_ID_LEN + 1];
	uint64_t start_unix_us;
	int fd;
	bool own_fd, regular;
	char path[BLACKBOX_PATH_MAX];
	pthread_t thread;
	_Atomic bool stop;
	/* Only the writer's sleep and blackbox_close use these: close wakes the writer at once. */
	pthread_mutex_t sleep_lock;
	pthread_cond_t sleep_cond;
	/* The writer thread's own state. */
	uint8_t *stage;
	size_t stage_len;
	uint64_t stage_records, stage_last_t_us;
	uint64_t written_t_us;  /* t_us of the newest record written */
	uint64_t file_bytes, bytes_since_sync, last_sync_mono_us;
	uint64_t dropped_reported, last_t_us;
	/* Figures for blackbox_stats(), written by the writer. */
	_Atomic uint64_t written, synced, synced_t_us, bytes_written, syncs, sync_max_us, write_errors;
	_Atomic int last_errno, policy;
	_Atomic uint32_t high_water, segment;
};

static uint64_t mono_us(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

/* ---- producer (the real-time side) ------------------------------------------------------------ */

static struct blackbox_slot *slot_reserve(struct blackbox_impl *p)
{
	const uint64_t head = atomic_load_explicit(&p->head, memory_order_relaxed);
	if (head - p->tail_cache >= p->nslots) {
		p->tail_cache = atomic_load_explicit(&p->tail, memory_order_acquire);
		if (head - p->tail_cache >= p->nslots) {
			/* Only this thread writes dropped: a load and a store, no locked instruction. */
			atomic_store_explicit(&p->dropped, atomic_load_explicit(&p->dropped, memory_order_relaxed) + 1,
					      memory_order_relaxed);
			return NULL;
		}
	}
	return &p->slots[head & p->mask];
}

static void slot_commit(struct blackbox_impl *p, struct blackbox_slot *s, uint8_t kind, uint64_t t_us, uint16_t len)
{
	s->kind = kind;
	s->t_us = t_us;
	s->len = len;
	atomic_store_explicit(&p->head, atomic_load_explicit(&p->head, memory_order_relaxed) + 1, memory_order_release);
}

bool blackbox_log(struct blackbox *b, uint8_t kind, uint64_t t_us, const void *payload, uint16_t len)
{
	struct blackbox_impl *p = b->p;
	if (!p)
		return false;
	if (len > DB_BB_PAYLOAD_MAX || (len && !payload)) {
		atomic_store_explicit(&p->rejected, atomic_load_explicit(&p->rejected, memory_order_relaxed) + 1,
				      memory_order_relaxed);
		return false;
	}
	struct blackbox_slot *s = slot_reserve(p);
	if (!s)
		return false;
	memcpy(s->payload, payload, len);
	slot_commit(p, s, kind, t_us, len);
	return true;
}

/* The helpers encode straight into the slot: one copy of the data, as blackbox_log. */
#define LOG_ENCODED(b, kind, t_us, encode_call)                                                            \
	do {                                                                                               \
		struct blackbox_impl *p_ = (b)->p;                                                         \
		struct blackbox_slot *s_ = p_ ? slot_reserve(p_) : NULL;                                   \
		if (!s_)                                                                                   \
			return false;                                                                      \
		uint8_t *dst = s_->payload;                                                                \
		uint16_t len_ = encode_call;                                                               \
		slot_commit(p_, s_, (kind), (t_us), len_);                                                 \
		return true;                                                                               \
	} while (0)

bool blackbox_log_snapshot(struct blackbox *b, uint64_t t_us, const struct db_bb_snapshot *s)
{
	LOG_ENCODED(b, DB_BB_KIND_SNAPSHOT, t_us, db_bb_snapshot_encode(dst, s));
}

bool blackbox_log_mode(struct blackbox *b, uint64_t t_us, uint8_t from, uint8_t to, const char *reason)
{
	LOG_ENCODED(b, DB_BB_KIND_MODE, t_us, db_bb_mode_encode(dst, from, to, reason));
}

bool blackbox_log_command(struct blackbox *b, uint64_t t_us, uint32_t msgid, uint8_t sysid, uint8_t compid,
			  uint16_t command, uint8_t result, const char *summary)
{
	LOG_ENCODED(b, DB_BB_KIND_COMMAND, t_us, db_bb_command_encode(dst, msgid, sysid, compid, command, result, summary));
}

bool blackbox_log_failsafe(struct blackbox *b, uint64_t t_us, uint8_t id, uint8_t action, bool active,
			   const char *text)
{
	LOG_ENCODED(b, DB_BB_KIND_FAILSAFE, t_us, db_bb_failsafe_encode(dst, id, action, active, text));
}

bool blackbox_log_fault(struct blackbox *b, uint64_t t_us, uint8_t severity, const char *text)
{
	LOG_ENCODED(b, DB_BB_KIND_FAULT, t_us, db_bb_text_encode(dst, severity, text));
}

bool blackbox_log_text(struct blackbox *b, uint64_t t_us, uint8_t severity, const char *text)
{
	LOG_ENCODED(b, DB_BB_KIND_TEXT, t_us, db_bb_text_encode(dst, severity, text));
}

uint64_t blackbox_dropped(const struct blackbox *b)
{
	return b->p ? atomic_load_explicit(&b->p->dropped, memory_order_relaxed) : 0;
}

uint32_t blackbox_pending(const struct blackbox *b)
{
	if (!b->p)
		return 0;
	uint64_t tail = atomic_load_explicit(&b->p->tail, memory_order_acquire);
	uint64_t head = atomic_load_explicit(&b->p->head, memory_order_acquire);
	return (uint32_t)(head - tail);
}

/* ---- writer thread ---------------------------------------------------------------------------- */

static void note_error(struct blackbox_impl *p, int e)
{
	atomic_fetch_add(&p->write_errors, 1);
	atomic_store(&p->last_errno, e);
}

static int write_all(int fd, const uint8_t *buf, size_t n)
{
	while (n) {
		ssize_t w = write(fd, buf, n);
		if (w < 0) {
			if (errno == EINTR)
				continue;
			return -errno;
		}
		buf += w;
		n -= (size_t)w;
	}
	return 0;
}

static void sync_now(struct blackbox_impl *p)
{
	const uint64_t t0 = mono_us();
	if (p->regular && fdatasync(p->fd))
		note_error(p, errno);
	const uint64_t t1 = mono_us();
	p->last_sync_mono_us = t0; /* the period runs start to start: a slow sync does not stretch it */
	p->bytes_since_sync = 0;
	atomic_fetch_add(&p->syncs, 1);
	if (t1 - t0 > atomic_load(&p->sync_max_us))
		atomic_store(&p->sync_max_us, t1 - t0);
	atomic_store(&p->synced_t_us, p->written_t_us);
	atomic_store(&p->synced, atomic_load(&p->written));
}

/* The policy of blackbox.h: bytes or period since the last sync, or force (an urgent record). */
static void maybe_sync(struct blackbox_impl *p, bool force)
{
	if (!p->bytes_since_sync)
		return;
	if (force || p->bytes_since_sync >= p->cfg.sync_bytes ||
	    mono_us() - p->last_sync_mono_us >= (uint64_t)p->cfg.sync_period_ms * 1000u)
		sync_now(p);
}

static void flush_stage(struct blackbox_impl *p)
{
	if (!p->stage_len)
		return;
	int rc = p->fd >= 0 ? write_all(p->fd, p->stage, p->stage_len) : -EBADF;
	if (rc) {
		note_error(p, -rc); /* those records are lost; a torn one is skipped by the reader */
	} else {
		p->file_bytes += p->stage_len;
		p->bytes_since_sync += p->stage_len;
		p->written_t_us = p->stage_last_t_us;
		atomic_fetch_add(&p->bytes_written, p->stage_len);
		atomic_fetch_add(&p->written, p->stage_records);
	}
	p->stage_len = 0;
	p->stage_records = 0;
}

static int fsync_parent(const char *path)
{
	char dir[BLACKBOX_PATH_MAX];
	snprintf(dir, sizeof dir, "%s", path);
	char *slash = strrchr(dir, '/');
	if (slash == dir)
		dir[1] = 0;
	else if (slash)
		*slash = 0;
	else
		strcpy(dir, ".");
	int fd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
	if (fd < 0)
		return -errno;
	int rc = fsync(fd) ? -errno : 0;
	close(fd);
	return rc == -EINVAL ? 0 : rc; /* some file systems cannot sync a folder */
}

/* Write the header of the current segment to p->fd. */
static int write_header(struct blackbox_impl *p)
{
	struct db_bb_file_header h = {.version = DB_BB_VERSION,
				      .segment = atomic_load(&p->segment),
				      .start_unix_us = p->start_unix_us,
				      .start_t_us = p->cfg.start_t_us};
	memcpy(h.robot_id, p->robot_id, sizeof h.robot_id);
	memcpy(h.firmware_id, p->firmware_id, sizeof h.firmware_id);
	uint8_t buf[DB_BB_HEADER_LEN];
	db_bb_header_encode(buf, &h);
	int rc = write_all(p->fd, buf, sizeof buf);
	if (!rc) {
		p->file_bytes = sizeof buf;
		atomic_fetch_add(&p->bytes_written, sizeof buf);
	}
	return rc;
}

/* Create path (never over an existing file), write its header, make both durable. */
static int create_file(struct blackbox_impl *p, const char *path)
{
	int fd = open(path, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
	if (fd < 0)
		return -errno;
	p->fd = fd;
	p->regular = true;
	int rc = write_header(p);
	if (!rc && fdatasync(fd))
		rc = -errno;
	if (!rc)
		rc = fsync_parent(path);
	if (rc) {
		close(fd);
		unlink(path);
		p->fd = -1;
	}
	return rc;
}

/* Name of segment n (>= 1) of the run whose first file is first. */
static int segment_name(char *dst, size_t cap, const char *first, uint32_t n)
{
	size_t len = strlen(first);
	const bool ext = len > 4 && !strcmp(first + len - 4, ".dbb");
	int w = snprintf(dst, cap, "%.*s-%03u%s", (int)(ext ? len - 4 : len), first, n, ext ? ".dbb" : "");
	return w < 0 || (size_t)w >= cap ? -ENAMETOOLONG : 0;
}

static void rotate(struct blackbox_impl *p)
{
	flush_stage(p);
	maybe_sync(p, true);
	close(p->fd);
	p->fd = -1;
	const uint32_t n = atomic_load(&p->segment) + 1;
	char name[BLACKBOX_PATH_MAX];
	int rc = segment_name(name, sizeof name, p->path, n);
	atomic_store(&p->segment, n);
	if (!rc)
		rc = create_file(p, name);
	if (rc)
		note_error(p, -rc); /* later records are lost (counted as write errors) */
}

static void stage_record(struct blackbox_impl *p, uint8_t kind, uint64_t t_us, const uint8_t *payload, uint16_t len)
{
	const size_t need = (size_t)DB_BB_FRAME_OVERHEAD + len;
	if (p->cfg.rotate_bytes && p->own_fd && p->fd >= 0 &&
	    p->file_bytes + p->stage_len + need > p->cfg.rotate_bytes && p->file_bytes + p->stage_len > DB_BB_HEADER_LEN)
		rotate(p);
	if (p->stage_len + need > BLACKBOX_STAGE_BYTES) {
		flush_stage(p);
		maybe_sync(p, false);
	}
	p->stage_len += db_bb_frame(p->stage + p->stage_len, BLACKBOX_STAGE_BYTES - p->stage_len, kind, t_us, payload, len);
	p->stage_records++;
	p->stage_last_t_us = t_us;
	p->last_t_us = t_us;
}

/* Frame and write everything in the ring; then sync if the policy says so. */
static void drain(struct blackbox_impl *p)
{
	const uint64_t head = atomic_load_explicit(&p->head, memory_order_acquire);
	uint64_t tail = atomic_load_explicit(&p->tail, memory_order_relaxed);
	if ((uint32_t)(head - tail) > atomic_load(&p->high_water))
		atomic_store(&p->high_water, (uint32_t)(head - tail));
	bool urgent = false;
	for (; tail != head; tail++) {
		const struct blackbox_slot *s = &p->slots[tail & p->mask];
		stage_record(p, s->kind, s->t_us, s->payload, s->len);
		urgent |= s->kind == DB_BB_KIND_MODE || s->kind == DB_BB_KIND_FAILSAFE || s->kind == DB_BB_KIND_FAULT;
		atomic_store_explicit(&p->tail, tail + 1, memory_order_release);
	}
	/* Drops happened when the ring was full, i.e. at or after the records just framed. */
	const uint64_t dropped = atomic_load_explicit(&p->dropped, memory_order_relaxed);
	if (dropped != p->dropped_reported) {
		uint8_t pl[8];
		stage_record(p, DB_BB_KIND_LOST, p->last_t_us, pl, db_bb_lost_encode(pl, dropped));
		p->dropped_reported = dropped;
	}
	flush_stage(p);
	maybe_sync(p, urgent);
}

static void *writer_main(void *arg)
{
	struct blackbox_impl *p = arg;
	int policy = -1;
	struct sched_param sp;
	if (!pthread_getschedparam(pthread_self(), &policy, &sp))
		atomic_store(&p->policy, policy);
	pthread_setname_np(pthread_self(), "blackbox");
	for (;;) {
		const bool stop = atomic_load(&p->stop); /* read before the drain: nothing logged before close is left */
		drain(p);
		if (stop)
			break;
		struct timespec until;
		clock_gettime(CLOCK_MONOTONIC, &until);
		until.tv_sec += p->cfg.poll_ms / 1000;
		until.tv_nsec += (long)(p->cfg.poll_ms % 1000) * 1000000L;
		if (until.tv_nsec >= 1000000000L)
			until.tv_sec++, until.tv_nsec -= 1000000000L;
		pthread_mutex_lock(&p->sleep_lock);
		while (!atomic_load(&p->stop) &&
		       pthread_cond_timedwait(&p->sleep_cond, &p->sleep_lock, &until) != ETIMEDOUT) {
		}
		pthread_mutex_unlock(&p->sleep_lock);
	}
	flush_stage(p);
	if (p->bytes_since_sync)
		sync_now(p);
	return NULL;
}

/* ---- open / close ----------------------------------------------------------------------------- */

static int setup(struct blackbox *b, const struct blackbox_config *cfg, char *err, struct blackbox_impl **out)
{
	b->p = NULL;
	struct blackbox_config c = cfg ? *cfg : (struct blackbox_config){0};
	if (!c.ring_slots)
		c.ring_slots = BLACKBOX_DEFAULT_SLOTS;
	if (!c.poll_ms)
		c.poll_ms = BLACKBOX_DEFAULT_POLL_MS;
	if (!c.sync_period_ms)
		c.sync_period_ms = BLACKBOX_DEFAULT_SYNC_PERIOD_MS;
	if (!c.sync_bytes)
		c.sync_bytes = BLACKBOX_DEFAULT_SYNC_BYTES;
	if (c.ring_slots & (c.ring_slots - 1) || c.ring_slots < 2 || c.ring_slots > BLACKBOX_SLOTS_MAX) {
		snprintf(err, BLACKBOX_ERR_LEN, "black box: ring_slots %u: expected a power of two in 2..%u",
			 c.ring_slots, BLACKBOX_SLOTS_MAX);
		return -EINVAL;
	}
	struct blackbox_impl *p = NULL;
	if (posix_memalign((void **)&p, 64, sizeof *p))
		p = NULL;
	uint8_t *stage = malloc(BLACKBOX_STAGE_BYTES);
	struct blackbox_slot *slots = NULL;
	if (posix_memalign((void **)&slots, 64, (size_t)c.ring_slots * sizeof *slots))
		slots = NULL;
	if (!p || !stage || !slots) {
		free(p), free(stage), free(slots);
		snprintf(err, BLACKBOX_ERR_LEN, "black box: out of memory for %u slots", c.ring_slots);
		return -ENOMEM;
	}
	memset(p, 0, sizeof *p);
	/* Touch every page now, so the loop's first pass over the ring takes no page faults. */
	memset(slots, 0, (size_t)c.ring_slots * sizeof *slots);
	memset(stage, 0, BLACKBOX_STAGE_BYTES);
	p->slots = slots;
	p->stage = stage;
	p->nslots = c.ring_slots;
	p->mask = c.ring_slots - 1;
	p->fd = -1;
	p->policy = -1;
	snprintf(p->robot_id, sizeof p->robot_id, "%s", c.robot_id ? c.robot_id : "");
	snprintf(p->firmware_id, sizeof p->firmware_id, "%s", c.firmware_id ? c.firmware_id : "");
	c.robot_id = p->robot_id;
	c.firmware_id = p->firmware_id;
	p->cfg = c;
	struct timespec ts;
	clock_gettime(CLOCK_REALTIME, &ts);
	p->start_unix_us = (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
	p->last_sync_mono_us = mono_us();
	pthread_mutex_init(&p->sleep_lock, NULL);
	pthread_condattr_t ca;
	pthread_condattr_init(&ca);
	pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
	pthread_cond_init(&p->sleep_cond, &ca);
	pthread_condattr_destroy(&ca);
	*out = p;
	return 0;
}

static void impl_free(struct blackbox_impl *p)
{
	pthread_cond_destroy(&p->sleep_cond);
	pthread_mutex_destroy(&p->sleep_lock);
	free(p->slots);
	free(p->stage);
	free(p);
}

/* Start the writer: SCHED_OTHER set explicitly (never inherited), every signal blocked. */
static int start_thread(struct blackbox *b, struct blackbox_impl *p, char *err)
{
	pthread_attr_t a;
	struct sched_param sp = {.sched_priority = 0};
	int rc = pthread_attr_init(&a);
	if (!rc)
		rc = pthread_attr_setinheritsched(&a, PTHREAD_EXPLICIT_SCHED);
	if (!rc)
		rc = pthread_attr_setschedpolicy(&a, SCHED_OTHER);
	if (!rc)
		rc = pthread_attr_setschedparam(&a, &sp);
	sigset_t all, old;
	sigfillset(&all);
	pthread_sigmask(SIG_SETMASK, &all, &old); /* the thread inherits the mask: no window */
	if (!rc)
		rc = pthread_create(&p->thread, &a, writer_main, p);
	pthread_sigmask(SIG_SETMASK, &old, NULL);
	pthread_attr_destroy(&a);
	if (rc) {
		snprintf(err, BLACKBOX_ERR_LEN, "black box: cannot start the writer thread: %s", strerror(rc));
		return -rc;
	}
	b->p = p;
	return 0;
}

int blackbox_open(struct blackbox *b, const char *path, const struct blackbox_config *cfg, char *err)
{
	struct blackbox_impl *p;
	int rc = setup(b, cfg, err, &p);
	if (rc)
		return rc;
	if (!path || !*path) {
		snprintf(err, BLACKBOX_ERR_LEN, "black box: no path given");
		impl_free(p);
		return -EINVAL;
	}
	struct stat st;
	if (!stat(path, &st) && S_ISDIR(st.st_mode)) {
		/* A folder: name the file by its UTC start time, never reusing a name. */
		char stamp[32];
		struct tm tm;
		const time_t now = (time_t)(p->start_unix_us / 1000000u);
		gmtime_r(&now, &tm);
		strftime(stamp, sizeof stamp, "%Y%m%dT%H%M%SZ", &tm);
		const size_t dl = strlen(path);
		const char *sep = dl && path[dl - 1] == '/' ? "" : "/";
		rc = -EEXIST;
		for (int n = 1; n < 100 && rc == -EEXIST; n++) {
			char suffix[8] = "";
			if (n > 1)
				snprintf(suffix, sizeof suffix, "-%d", n);
			int w = snprintf(p->path, sizeof p->path, "%s%sblackbox-%s%s.dbb", path, sep, stamp, suffix);
			rc = w < 0 || (size_t)w >= sizeof p->path ? -ENAMETOOLONG : create_file(p, p->path);
		}
	} else {
		int w = snprintf(p->path, sizeof p->path, "%s", path);
		rc = w < 0 || (size_t)w >= sizeof p->path ? -ENAMETOOLONG : create_file(p, p->path);
	}
	if (rc) {
		if (rc == -EEXIST)
			snprintf(err, BLACKBOX_ERR_LEN, "black box %.180s: exists; refusing to overwrite it", p->path);
		else
			snprintf(err, BLACKBOX_ERR_LEN, "black box %.180s: %.60s", p->path, strerror(-rc));
		impl_free(p);
		return rc == -ENAMETOOLONG ? -EINVAL : rc;
	}
	p->own_fd = true;
	rc = start_thread(b, p, err);
	if (rc) {
		close(p->fd);
		impl_free(p);
	}
	return rc;
}

int blackbox_open_fd(struct blackbox *b, int fd, const struct blackbox_config *cfg, char *err)
{
	struct blackbox_impl *p;
	int rc = setup(b, cfg, err, &p);
	if (rc)
		return rc;
	struct stat st;
	if (fd < 0 || fstat(fd, &st)) {
		snprintf(err, BLACKBOX_ERR_LEN, "black box: fd %d is not open", fd);
		impl_free(p);
		return -EBADF;
	}
	p->fd = fd;
	p->regular = S_ISREG(st.st_mode);
	rc = write_header(p);
	if (rc) {
		snprintf(err, BLACKBOX_ERR_LEN, "black box: writing the header to fd %d: %s", fd, strerror(-rc));
		impl_free(p);
		return rc;
	}
	rc = start_thread(b, p, err);
	if (rc)
		impl_free(p);
	return rc;
}

void blackbox_stats(const struct blackbox *b, struct blackbox_stats *o)
{
	memset(o, 0, sizeof *o);
	struct blackbox_impl *p = b->p;
	if (!p)
		return;
	o->logged = atomic_load(&p->head);
	o->dropped = atomic_load(&p->dropped);
	o->rejected = atomic_load(&p->rejected);
	o->written = atomic_load(&p->written);
	o->synced = atomic_load(&p->synced);
	o->synced_t_us = atomic_load(&p->synced_t_us);
	o->bytes_written = atomic_load(&p->bytes_written);
	o->syncs = atomic_load(&p->syncs);
	o->sync_max_us = atomic_load(&p->sync_max_us);
	o->write_errors = atomic_load(&p->write_errors);
	o->last_errno = atomic_load(&p->last_errno);
	o->ring_high_water = atomic_load(&p->high_water);
	o->segment = atomic_load(&p->segment);
	o->writer_policy = atomic_load(&p->policy);
}

const char *blackbox_path(const struct blackbox *b)
{
	return b->p ? b->p->path : "";
}

int blackbox_close(struct blackbox *b)
{
	struct blackbox_impl *p = b->p;
	if (!p)
		return 0;
	pthread_mutex_lock(&p->sleep_lock);
	atomic_store(&p->stop, true);
	pthread_cond_signal(&p->sleep_cond);
	pthread_mutex_unlock(&p->sleep_lock);
	pthread_join(p->thread, NULL);
	int rc = atomic_load(&p->write_errors) ? -atomic_load(&p->last_errno) : 0;
	if (p->own_fd && p->fd >= 0 && close(p->fd) && !rc)
		rc = -errno;
	b->p = NULL;
	impl_free(p);
	return rc;
}
