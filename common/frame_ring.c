/* SPDX-License-Identifier: Apache-2.0 */
#include "db_frame_ring.h"

#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

static size_t page_round(size_t n) { return (n + 4095) & ~(size_t)4095; }

/* tunable: a ring with no owner recorded yet is taken for one being built for this long, s. */
#define DB_FRAME_RING_BUILD_S 5

static void shm_path(char *buf, size_t len, const char *name)
{
	snprintf(buf, len, "/dev/shm%s", name); /* where glibc keeps shm_open() names */
}

/*
 * An existing segment of our name: whether it is a stale ring (its writer is gone, or it never
 * got one and is old), which the caller may replace.  Fills why when it is not.
 */
static bool ring_is_stale(const char *name, char *why, size_t whylen)
{
	char path[DB_FRAME_RING_NAME_MAX + 16];
	shm_path(path, sizeof path, name);
	int fd = shm_open(name, O_RDONLY | O_CLOEXEC, 0);
	if (fd < 0) {
		int e = errno;
		snprintf(why, whylen, "%s exists and cannot be read: %s", path, strerror(e));
		return e == ENOENT; /* gone meanwhile: try again */
	}
	struct stat st;
	uint32_t pid = 0, magic = 0;
	bool ok = !fstat(fd, &st);
	int fstat_errno = errno;
	if (ok && (size_t)st.st_size >= sizeof(struct db_frame_ring_header)) {
		struct db_frame_ring_header *h = mmap(NULL, sizeof *h, PROT_READ, MAP_SHARED, fd, 0);
		if (h != MAP_FAILED) {
			pid = h->owner_pid;
			magic = h->magic;
			munmap(h, sizeof *h);
		}
	}
	close(fd);
	if (!ok) {
		snprintf(why, whylen, "%s: %s", path, strerror(fstat_errno));
		return false;
	}
	if (pid) {
		if (kill((pid_t)pid, 0) == 0 || errno == EPERM) {
			snprintf(why, whylen, "%s is in use by process %u (another divebuddy-sim with the same "
				 "--frame-ring?)", path, pid);
			return false;
		}
		return true; /* its writer died without closing it */
	}
	if (magic != DB_FRAME_RING_MAGIC && time(NULL) - st.st_mtime < DB_FRAME_RING_BUILD_S) {
		snprintf(why, whylen, "%s is in use (another process is creating it)", path);
		return false;
	}
	return true; /* no owner recorded, and not new: an older build's leftover */
}

static int fail_create(struct db_frame_ring *r, const char *name, int e, char *err, const char *fmt, ...)
	__attribute__((format(printf, 5, 6)));
static int fail_create(struct db_frame_ring *r, const char *name, int e, char *err, const char *fmt, ...)
{
	va_list ap;
	va_start(ap, fmt);
	vsnprintf(err, DB_FRAME_RING_ERR_LEN, fmt, ap);
	va_end(ap);
	if (r->fd >= 0) {
		close(r->fd);
		shm_unlink(name); /* ours: created with O_EXCL just now */
	}
	r->fd = -1;
	return -e;
}

int db_frame_ring_create(struct db_frame_ring *r, const char *name, uint32_t width, uint32_t height,
			 char *err)
{
	memset(r, 0, sizeof *r);
	r->fd = -1;
	if (!name || name[0] != '/' || strlen(name) >= sizeof r->name || strchr(name + 1, '/')) {
		snprintf(err, DB_FRAME_RING_ERR_LEN, "frame ring name '%s': expected '/name' of at most %d characters",
			 name ? name : "", DB_FRAME_RING_NAME_MAX - 1);
		return -EINVAL;
	}
	if (width < 16 || height < 16 || width > 8192 || height > 8192) {
		snprintf(err, DB_FRAME_RING_ERR_LEN, "frame ring %s: size %ux%u out of range (16..8192)", name, width, height);
		return -EINVAL;
	}
	const uint32_t stride = width * 3;
	const size_t data_offset = page_round(sizeof(struct db_frame_ring_header));
	const size_t slot_bytes = page_round((size_t)stride * height);
	const size_t size = data_offset + DB_FRAME_RING_SLOTS * slot_bytes;
	/* Never unlink another run's ring: O_EXCL, and replace an existing one only when stale. */
	for (int attempt = 0;; attempt++) {
		r->fd = shm_open(name, O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
		if (r->fd >= 0 || errno != EEXIST || attempt == 2)
			break;
		char why[DB_FRAME_RING_ERR_LEN - 64];
		if (!ring_is_stale(name, why, sizeof why))
			return fail_create(r, name, EBUSY, err, "frame ring %s: %s", name, why);
		shm_unlink(name);
	}
	if (r->fd < 0)
		return fail_create(r, name, errno, err, "frame ring %s: %s (is /dev/shm mounted and writable?)", name,
				   strerror(errno));
	if (ftruncate(r->fd, (off_t)size))
		return fail_create(r, name, errno, err, "frame ring %s: %s", name, strerror(errno));
	/* ftruncate reserves nothing on tmpfs: without this a full /dev/shm shows up as SIGBUS at the
	 * first frame instead of an error here. */
	int e = posix_fallocate(r->fd, 0, (off_t)size);
	if (e == ENOSPC || e == EFBIG)
		return fail_create(r, name, ENOSPC, err, "frame ring %s: need %zu MB in /dev/shm (df -h /dev/shm)",
				   name, (size + (1u << 20) - 1) >> 20);
	if (e && e != EOPNOTSUPP && e != EINVAL)
		return fail_create(r, name, e, err, "frame ring %s: reserving %zu bytes: %s", name, size, strerror(e));
	struct stat st;
	if (fstat(r->fd, &st))
		return fail_create(r, name, errno, err, "frame ring %s: %s", name, strerror(errno));
	void *base = mmap(NULL, size, PROT_READ | PROT_WRITE, MAP_SHARED, r->fd, 0);
	if (base == MAP_FAILED)
		return fail_create(r, name, errno, err, "frame ring %s: mmap: %s", name, strerror(errno));
	r->base = base;
	r->size = size;
	r->h = base;
	r->owner = true;
	r->width = width;
	r->height = height;
	r->stride = stride;
	r->slot_bytes = slot_bytes;
	r->data_offset = data_offset;
	r->dev = (uint64_t)st.st_dev;
	r->ino = (uint64_t)st.st_ino;
	strcpy(r->name, name);
	struct db_frame_ring_header *h = r->h;
	h->owner_pid = (uint32_t)getpid();
	h->width = width;
	h->height = height;
	h->stride = stride;
	h->format = DB_FRAME_FORMAT_BGR24;
	h->slots = DB_FRAME_RING_SLOTS;
	h->slot_bytes = slot_bytes;
	h->data_offset = data_offset;
	atomic_store(&h->latest, 0);
	h->version = DB_FRAME_RING_VERSION;
	atomic_thread_fence(memory_order_release);
	h->magic = DB_FRAME_RING_MAGIC; /* last: a reader that sees the magic sees the rest */
	return 0;
}

/* The first header field that makes h unusable in a mapping of size bytes, into why; false if none. */
static bool header_bad(const struct db_frame_ring_header *h, size_t size, char *why, size_t len)
{
	/* 64-bit arithmetic throughout, so nothing wraps. */
	const uint64_t need = (uint64_t)h->stride * h->height;
	if (h->magic != DB_FRAME_RING_MAGIC)
		snprintf(why, len, "magic 0x%08x, expected 0x%08x (not a frame ring, or still being built)", h->magic,
			 DB_FRAME_RING_MAGIC);
	else if (h->version != DB_FRAME_RING_VERSION)
		snprintf(why, len, "version %u, expected %u", h->version, DB_FRAME_RING_VERSION);
	else if (h->format != DB_FRAME_FORMAT_BGR24)
		snprintf(why, len, "format %u, expected %u (BGR24)", h->format, DB_FRAME_FORMAT_BGR24);
	else if (h->slots != DB_FRAME_RING_SLOTS)
		snprintf(why, len, "slots %u, expected %u", h->slots, DB_FRAME_RING_SLOTS);
	else if (h->width < 16 || h->width > 8192)
		snprintf(why, len, "width %u, expected 16..8192", h->width);
	else if (h->height < 16 || h->height > 8192)
		snprintf(why, len, "height %u, expected 16..8192", h->height);
	else if ((uint64_t)h->stride != (uint64_t)h->width * 3)
		snprintf(why, len, "stride %u, expected width * 3 = %u", h->stride, h->width * 3);
	else if (h->slot_bytes < need)
		snprintf(why, len, "slot_bytes %" PRIu64 ", expected >= stride * height = %" PRIu64, h->slot_bytes, need);
	else if (h->data_offset < sizeof *h)
		snprintf(why, len, "data_offset %" PRIu64 ", expected >= %zu (the header)", h->data_offset, sizeof *h);
	else if (h->slot_bytes > size || h->data_offset > size ||
		 h->data_offset + (uint64_t)DB_FRAME_RING_SLOTS * h->slot_bytes > size)
		snprintf(why, len, "data_offset %" PRIu64 " + %u slots of slot_bytes %" PRIu64 " exceed the segment's %zu bytes",
			 h->data_offset, DB_FRAME_RING_SLOTS, h->slot_bytes, size);
	else
		return false;
	return true;
}

int db_frame_ring_open(struct db_frame_ring *r, const char *name, char *err)
{
	memset(r, 0, sizeof *r);
	r->fd = -1;
	if (!name || strlen(name) >= sizeof r->name) {
		snprintf(err, DB_FRAME_RING_ERR_LEN, "frame ring name missing or too long");
		return -EINVAL;
	}
	int fd = shm_open(name, O_RDONLY | O_CLOEXEC, 0);
	if (fd < 0) {
		int e = errno;
		snprintf(err, DB_FRAME_RING_ERR_LEN, "frame ring %s: %s (is divebuddy-sim running with a camera?)", name,
			 strerror(e));
		return -e;
	}
	struct stat st;
	if (fstat(fd, &st) || (size_t)st.st_size < sizeof(struct db_frame_ring_header)) {
		snprintf(err, DB_FRAME_RING_ERR_LEN, "frame ring %s: too small to be a frame ring (%lld bytes)", name,
			 (long long)st.st_size);
		close(fd);
		return -EPROTO;
	}
	size_t size = (size_t)st.st_size;
	void *base = mmap(NULL, size, PROT_READ, MAP_SHARED, fd, 0);
	if (base == MAP_FAILED) {
		int e = errno;
		snprintf(err, DB_FRAME_RING_ERR_LEN, "frame ring %s: mmap: %s", name, strerror(e));
		close(fd);
		return -e;
	}
	const struct db_frame_ring_header *h = base;
	atomic_thread_fence(memory_order_acquire); /* pairs with the writer's fence before magic */
	char why[DB_FRAME_RING_ERR_LEN - 96];
	if (header_bad(h, size, why, sizeof why)) {
		snprintf(err, DB_FRAME_RING_ERR_LEN, "frame ring %s: not a valid frame ring: %s", name, why);
		munmap(base, size);
		close(fd);
		return -EPROTO;
	}
	/* From here on only these copies are used: the header may change, they do not. */
	r->width = h->width;
	r->height = h->height;
	r->stride = h->stride;
	r->slot_bytes = h->slot_bytes;
	r->data_offset = h->data_offset;
	r->fd = fd;
	r->base = base;
	r->size = size;
	r->h = base;
	strcpy(r->name, name);
	return 0;
}

void db_frame_ring_close(struct db_frame_ring *r)
{
	if (r->owner && r->fd >= 0) {
		/* Unlink the name only if it is still ours: a later run may have replaced a ring it
		 * took for stale, and its readers must keep finding it. */
		char path[DB_FRAME_RING_NAME_MAX + 16];
		struct stat st;
		shm_path(path, sizeof path, r->name);
		if (!stat(path, &st) && (uint64_t)st.st_dev == r->dev && (uint64_t)st.st_ino == r->ino)
			shm_unlink(r->name);
	}
	if (r->base)
		munmap(r->base, r->size);
	if (r->fd >= 0)
		close(r->fd);
	memset(r, 0, sizeof *r);
	r->fd = -1;
}

/* Whether the segment still covers the mapping (a reader's defence against a shrunk segment). */
static bool still_mapped(const struct db_frame_ring *r)
{
	if (r->owner)
		return true;
	struct stat st;
	return !fstat(r->fd, &st) && (uint64_t)st.st_size >= r->size;
}

/* Slot slot's pixels, from the geometry checked at open (never the header): inside the mapping. */
static uint8_t *slot_pixels(const struct db_frame_ring *r, unsigned slot)
{
	if (slot >= DB_FRAME_RING_SLOTS || r->data_offset + (slot + 1) * r->slot_bytes > r->size)
		return NULL;
	return r->base + r->data_offset + slot * r->slot_bytes;
}

uint8_t *db_frame_ring_begin(struct db_frame_ring *r, uint64_t frame)
{
	struct db_frame_slot *s = &r->h->slot[frame % DB_FRAME_RING_SLOTS];
	atomic_fetch_add_explicit(&s->lock, 1, memory_order_acq_rel); /* odd: being written */
	atomic_thread_fence(memory_order_release);
	return slot_pixels(r, (unsigned)(frame % DB_FRAME_RING_SLOTS));
}

void db_frame_ring_commit(struct db_frame_ring *r, uint64_t frame, uint64_t t_us)
{
	struct db_frame_slot *s = &r->h->slot[frame % DB_FRAME_RING_SLOTS];
	s->frame = frame;
	s->t_us = t_us;
	s->checksum = db_frame_checksum(slot_pixels(r, (unsigned)(frame % DB_FRAME_RING_SLOTS)),
					(size_t)r->stride * r->height);
	atomic_fetch_add_explicit(&s->lock, 1, memory_order_release); /* even again: stable */
	atomic_store_explicit(&r->h->latest, frame, memory_order_release);
}

static void fill_info(const struct db_frame_ring *r, const struct db_frame_slot *s, struct db_frame_info *info)
{
	if (!info)
		return;
	info->frame = s->frame;
	info->t_us = s->t_us;
	info->checksum = s->checksum;
	info->width = r->width;
	info->height = r->height;
	info->stride = r->stride;
}

const uint8_t *db_frame_ring_peek(const struct db_frame_ring *r, uint64_t frame, struct db_frame_info *info)
{
	if (!frame)
		return NULL;
	const struct db_frame_slot *s = &r->h->slot[frame % DB_FRAME_RING_SLOTS];
	uint64_t l = atomic_load_explicit(&s->lock, memory_order_acquire);
	if ((l & 1) || s->frame != frame || !still_mapped(r))
		return NULL;
	fill_info(r, s, info);
	return slot_pixels(r, (unsigned)(frame % DB_FRAME_RING_SLOTS));
}

int db_frame_ring_read(const struct db_frame_ring *r, uint64_t frame, void *dst, size_t len,
		       struct db_frame_info *info)
{
	const size_t bytes = (size_t)r->stride * r->height;
	if (len < bytes)
		return -EINVAL;
	if (!frame)
		frame = atomic_load_explicit(&r->h->latest, memory_order_acquire);
	if (!frame)
		return -EAGAIN;
	const struct db_frame_slot *s = &r->h->slot[frame % DB_FRAME_RING_SLOTS];
	uint64_t l1 = atomic_load_explicit(&s->lock, memory_order_acquire);
	if ((l1 & 1) || s->frame != frame)
		return -ESTALE;
	const uint8_t *px = slot_pixels(r, (unsigned)(frame % DB_FRAME_RING_SLOTS));
	if (!px || !still_mapped(r))
		return -EPROTO;
	struct db_frame_info tmp;
	fill_info(r, s, &tmp);
	memcpy(dst, px, bytes);
	atomic_thread_fence(memory_order_acquire);
	if (atomic_load_explicit(&s->lock, memory_order_relaxed) != l1)
		return -ESTALE; /* the writer came round while we copied */
	if (info)
		*info = tmp;
	return 0;
}

uint64_t db_frame_checksum(const void *p, size_t n)
{
	/* Four lanes of multiply-xor over 8-byte words: about 10 GB/s, enough to check every frame. */
	const uint8_t *b = p;
	uint64_t h[4] = {0x9E3779B97F4A7C15ull, 0xC2B2AE3D27D4EB4Full, 0x165667B19E3779F9ull, 0x27D4EB2F165667C5ull};
	size_t i = 0;
	for (; i + 32 <= n; i += 32)
		for (int k = 0; k < 4; k++) {
			uint64_t w;
			memcpy(&w, b + i + 8 * k, 8);
			h[k] = (h[k] ^ w) * 0x100000001B3ull;
		}
	/* Fold the lanes so that a change in any one of them changes the result (each step is a
	 * bijection of the lane folded in). */
	uint64_t x = h[0];
	for (int k = 1; k < 4; k++)
		x = (x * 0x100000001B3ull) ^ h[k];
	x ^= n;
	for (; i < n; i++)
		x = (x ^ b[i]) * 0x100000001B3ull;
	return x;
}
