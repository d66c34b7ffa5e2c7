/* SPDX-License-Identifier: Apache-2.0 */
#include "db_frame_ring.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

static size_t page_round(size_t n) { return (n + 4095) & ~(size_t)4095; }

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
	shm_unlink(name); /* a stale ring of a crashed run */
	r->fd = shm_open(name, O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
	if (r->fd < 0 || ftruncate(r->fd, (off_t)size)) {
		int e = errno;
		snprintf(err, DB_FRAME_RING_ERR_LEN, "frame ring %s: %s (is /dev/shm mounted and writable?)", name, strerror(e));
		if (r->fd >= 0)
			close(r->fd), shm_unlink(name);
		r->fd = -1;
		return -e;
	}
	void *base = mmap(NULL, size, PROT_READ | PROT_WRITE, MAP_SHARED, r->fd, 0);
	if (base == MAP_FAILED) {
		int e = errno;
		snprintf(err, DB_FRAME_RING_ERR_LEN, "frame ring %s: mmap: %s", name, strerror(e));
		close(r->fd);
		shm_unlink(name);
		r->fd = -1;
		return -e;
	}
	r->base = base;
	r->size = size;
	r->h = base;
	r->owner = true;
	strcpy(r->name, name);
	struct db_frame_ring_header *h = r->h;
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
		snprintf(err, DB_FRAME_RING_ERR_LEN, "frame ring %s: too small to be a frame ring", name);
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
	/* Every size checked against the mapping, in 64-bit arithmetic so nothing wraps. */
	uint64_t need = (uint64_t)h->stride * h->height;
	bool ok = h->magic == DB_FRAME_RING_MAGIC && h->version == DB_FRAME_RING_VERSION &&
		  h->format == DB_FRAME_FORMAT_BGR24 && h->slots == DB_FRAME_RING_SLOTS && h->width >= 1 &&
		  h->height >= 1 && (uint64_t)h->stride >= (uint64_t)h->width * 3 && h->slot_bytes >= need &&
		  h->data_offset >= sizeof *h && h->slot_bytes <= size && h->data_offset <= size &&
		  h->data_offset + (uint64_t)DB_FRAME_RING_SLOTS * h->slot_bytes <= size;
	if (!ok) {
		snprintf(err, DB_FRAME_RING_ERR_LEN, "frame ring %s: not a valid frame ring (version %u, expected %u)", name,
			 h->version, DB_FRAME_RING_VERSION);
		munmap(base, size);
		close(fd);
		return -EPROTO;
	}
	r->fd = fd;
	r->base = base;
	r->size = size;
	r->h = base;
	strcpy(r->name, name);
	return 0;
}

void db_frame_ring_close(struct db_frame_ring *r)
{
	if (r->base)
		munmap(r->base, r->size);
	if (r->fd >= 0)
		close(r->fd);
	if (r->owner)
		shm_unlink(r->name);
	memset(r, 0, sizeof *r);
	r->fd = -1;
}

static uint8_t *slot_pixels(const struct db_frame_ring *r, unsigned slot)
{
	return r->base + r->h->data_offset + slot * r->h->slot_bytes;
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
					(size_t)r->h->stride * r->h->height);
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
	info->width = r->h->width;
	info->height = r->h->height;
	info->stride = r->h->stride;
}

const uint8_t *db_frame_ring_peek(const struct db_frame_ring *r, uint64_t frame, struct db_frame_info *info)
{
	if (!frame)
		return NULL;
	const struct db_frame_slot *s = &r->h->slot[frame % DB_FRAME_RING_SLOTS];
	uint64_t l = atomic_load_explicit(&s->lock, memory_order_acquire);
	if ((l & 1) || s->frame != frame)
		return NULL;
	fill_info(r, s, info);
	return slot_pixels(r, (unsigned)(frame % DB_FRAME_RING_SLOTS));
}

int db_frame_ring_read(const struct db_frame_ring *r, uint64_t frame, void *dst, size_t len,
		       struct db_frame_info *info)
{
	const size_t bytes = (size_t)r->h->stride * r->h->height;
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
	struct db_frame_info tmp;
	fill_info(r, s, &tmp);
	memcpy(dst, slot_pixels(r, (unsigned)(frame % DB_FRAME_RING_SLOTS)), bytes);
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
