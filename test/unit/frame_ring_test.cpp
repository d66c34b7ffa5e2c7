// SPDX-License-Identifier: Apache-2.0
//
// The camera frame ring (common/frame_ring.c): one writer, readers in place (frame-lockstep) and
// by copy (live), torn and overwritten frames detected, and a corrupt segment refused.
#include <gtest/gtest.h>

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

#include "db_frame_ring.h"

namespace {

std::string ring_name(const char *what) { return "/divebuddy-ut-" + std::to_string(getpid()) + "-" + what; }

void paint(uint8_t *px, size_t n, uint8_t v)
{
	for (size_t i = 0; i < n; i++)
		px[i] = (uint8_t)(v + i * 7);
}

TEST(FrameRing, WriterAndReadersAgreeFrameByFrame)
{
	const std::string name = ring_name("rw");
	db_frame_ring w, r;
	char err[DB_FRAME_RING_ERR_LEN];
	ASSERT_EQ(db_frame_ring_create(&w, name.c_str(), 64, 48, err), 0) << err;
	ASSERT_EQ(db_frame_ring_open(&r, name.c_str(), err), 0) << err;
	const size_t bytes = 64 * 3 * 48;
	std::vector<uint8_t> buf(bytes);
	db_frame_info info{};
	EXPECT_EQ(db_frame_ring_read(&r, 0, buf.data(), bytes, &info), -EAGAIN) << "nothing written yet";
	for (uint64_t f = 1; f <= 10; f++) {
		uint8_t *px = db_frame_ring_begin(&w, f);
		paint(px, bytes, (uint8_t)f);
		db_frame_ring_commit(&w, f, f * 66000);
		const uint8_t *p = db_frame_ring_peek(&r, f, &info);
		ASSERT_NE(p, nullptr) << "frame " << f;
		EXPECT_EQ(info.frame, f);
		EXPECT_EQ(info.t_us, f * 66000);
		EXPECT_EQ(db_frame_checksum(p, bytes), info.checksum);
		ASSERT_EQ(db_frame_ring_read(&r, 0, buf.data(), bytes, &info), 0);
		EXPECT_EQ(info.frame, f) << "0 reads the newest";
		EXPECT_EQ(std::memcmp(buf.data(), p, bytes), 0);
	}
	// Frame 10 - DB_FRAME_RING_SLOTS is gone: its slot holds a newer frame.
	EXPECT_EQ(db_frame_ring_peek(&r, 10 - DB_FRAME_RING_SLOTS, &info), nullptr);
	EXPECT_EQ(db_frame_ring_read(&r, 10 - DB_FRAME_RING_SLOTS, buf.data(), bytes, &info), -ESTALE);
	EXPECT_NE(db_frame_ring_peek(&r, 10 - DB_FRAME_RING_SLOTS + 1, &info), nullptr) << "still held";
	EXPECT_EQ(db_frame_ring_read(&r, 0, buf.data(), bytes - 1, &info), -EINVAL) << "buffer too small";
	db_frame_ring_close(&r);
	db_frame_ring_close(&w);
	EXPECT_EQ(db_frame_ring_open(&r, name.c_str(), err), -ENOENT) << "the writer unlinks the ring";
}

TEST(FrameRing, AFrameBeingWrittenIsNeverHandedOut)
{
	const std::string name = ring_name("torn");
	db_frame_ring w, r;
	char err[DB_FRAME_RING_ERR_LEN];
	ASSERT_EQ(db_frame_ring_create(&w, name.c_str(), 32, 32, err), 0) << err;
	ASSERT_EQ(db_frame_ring_open(&r, name.c_str(), err), 0) << err;
	std::vector<uint8_t> buf(32 * 3 * 32);
	db_frame_info info{};
	db_frame_ring_begin(&w, 1);
	db_frame_ring_commit(&w, 1, 0);
	db_frame_ring_begin(&w, 1 + DB_FRAME_RING_SLOTS); // same slot, now mid-write
	EXPECT_EQ(db_frame_ring_peek(&r, 1, &info), nullptr);
	EXPECT_EQ(db_frame_ring_peek(&r, 1 + DB_FRAME_RING_SLOTS, &info), nullptr);
	EXPECT_EQ(db_frame_ring_read(&r, 1, buf.data(), buf.size(), &info), -ESTALE);
	db_frame_ring_commit(&w, 1 + DB_FRAME_RING_SLOTS, 5);
	EXPECT_NE(db_frame_ring_peek(&r, 1 + DB_FRAME_RING_SLOTS, &info), nullptr);
	db_frame_ring_close(&r);
	db_frame_ring_close(&w);
}

TEST(FrameRing, CorruptOrForeignSegmentsAreRefusedNotTrusted)
{
	char err[DB_FRAME_RING_ERR_LEN];
	db_frame_ring r;
	// Too small to be a ring.
	std::string name = ring_name("small");
	int fd = shm_open(name.c_str(), O_RDWR | O_CREAT | O_EXCL, 0600);
	ASSERT_GE(fd, 0);
	ASSERT_EQ(ftruncate(fd, 16), 0);
	EXPECT_EQ(db_frame_ring_open(&r, name.c_str(), err), -EPROTO);
	close(fd);
	shm_unlink(name.c_str());
	// A valid ring whose header then claims more than the segment holds.
	name = ring_name("lies");
	db_frame_ring w;
	ASSERT_EQ(db_frame_ring_create(&w, name.c_str(), 64, 64, err), 0) << err;
	w.h->height = 100000;
	EXPECT_EQ(db_frame_ring_open(&r, name.c_str(), err), -EPROTO);
	EXPECT_NE(std::strstr(err, "not a valid frame ring: height 100000"), nullptr) << err;
	w.h->height = 64;
	w.h->magic = 0;
	EXPECT_EQ(db_frame_ring_open(&r, name.c_str(), err), -EPROTO);
	EXPECT_NE(std::strstr(err, "magic 0x00000000"), nullptr) << "name the field that failed: " << err;
	w.h->magic = DB_FRAME_RING_MAGIC;
	// Each field a reader relies on is checked, and the message names it with its value.
	struct Lie {
		uint32_t db_frame_ring_header::*field;
		uint32_t value;
		const char *want;
	} lies[] = {
		{&db_frame_ring_header::width, 100000, "width 100000, expected 16..8192"},
		{&db_frame_ring_header::width, 8, "width 8, expected 16..8192"},
		{&db_frame_ring_header::stride, 64 * 3 + 1, "stride 193, expected width * 3 = 192"},
		{&db_frame_ring_header::version, 7, "version 7, expected 1"},
		{&db_frame_ring_header::format, 9, "format 9"},
		{&db_frame_ring_header::slots, 3, "slots 3"},
	};
	for (const Lie &l : lies) {
		const uint32_t keep = w.h->*l.field;
		w.h->*l.field = l.value;
		EXPECT_EQ(db_frame_ring_open(&r, name.c_str(), err), -EPROTO) << l.want;
		EXPECT_NE(std::strstr(err, l.want), nullptr) << "expected '" << l.want << "' in: " << err;
		w.h->*l.field = keep;
	}
	// A width in range whose frames the slots cannot hold.
	w.h->width = 8192;
	w.h->stride = 8192 * 3;
	EXPECT_EQ(db_frame_ring_open(&r, name.c_str(), err), -EPROTO);
	EXPECT_NE(std::strstr(err, "slot_bytes"), nullptr) << err;
	w.h->width = 64;
	w.h->stride = 64 * 3;
	ASSERT_EQ(db_frame_ring_open(&r, name.c_str(), err), 0) << err;
	db_frame_ring_close(&r);
	db_frame_ring_close(&w);
	// Names and sizes a writer refuses.
	EXPECT_EQ(db_frame_ring_create(&w, "no-slash", 64, 64, err), -EINVAL);
	EXPECT_EQ(db_frame_ring_create(&w, "/a/b", 64, 64, err), -EINVAL);
	EXPECT_EQ(db_frame_ring_create(&w, ring_name("tiny").c_str(), 4, 4, err), -EINVAL);
}

// The geometry is checked once, at open: a writer that changes the header afterwards (or a
// segment that shrinks) cannot make a reader read outside its mapping.
TEST(FrameRing, HeaderChangedAfterOpenIsNotTrusted)
{
	const std::string name = ring_name("after");
	db_frame_ring w, r;
	char err[DB_FRAME_RING_ERR_LEN];
	ASSERT_EQ(db_frame_ring_create(&w, name.c_str(), 64, 48, err), 0) << err;
	ASSERT_EQ(db_frame_ring_open(&r, name.c_str(), err), 0) << err;
	const size_t bytes = 64 * 3 * 48;
	paint(db_frame_ring_begin(&w, 1), bytes, 1);
	db_frame_ring_commit(&w, 1, 10);
	// What a hostile writer would change to send readers astray.
	w.h->data_offset = UINT64_C(1) << 40;
	w.h->slot_bytes = UINT64_C(1) << 40;
	w.h->height = 8192;
	w.h->width = w.h->stride = 8192;
	std::vector<uint8_t> buf(bytes);
	db_frame_info info{};
	ASSERT_EQ(db_frame_ring_read(&r, 0, buf.data(), bytes, &info), 0);
	EXPECT_EQ(info.width, 64u);
	EXPECT_EQ(info.height, 48u);
	EXPECT_EQ(info.stride, 64u * 3);
	EXPECT_EQ(db_frame_checksum(buf.data(), bytes), info.checksum);
	const uint8_t *p = db_frame_ring_peek(&r, 1, &info);
	ASSERT_NE(p, nullptr);
	EXPECT_EQ(db_frame_checksum(p, bytes), info.checksum);
	EXPECT_EQ(r.height, 48u) << "the reader's copy";
	// The segment shrinks under the reader's mapping: refused, not SIGBUS.
	ASSERT_EQ(ftruncate(w.fd, 4096), 0);
	EXPECT_EQ(db_frame_ring_read(&r, 1, buf.data(), bytes, &info), -EPROTO);
	EXPECT_EQ(db_frame_ring_peek(&r, 1, &info), nullptr);
	db_frame_ring_close(&r);
	db_frame_ring_close(&w);
}

// Two writers of one name: the second is refused while the first lives, naming the segment;
// a ring left by a process that died is replaced, and closing the dead one's handle does not
// unlink the new ring.
TEST(FrameRing, ANameInUseIsRefusedAStaleOneReplaced)
{
	const std::string name = ring_name("excl");
	db_frame_ring a, b, r;
	char err[DB_FRAME_RING_ERR_LEN];
	ASSERT_EQ(db_frame_ring_create(&a, name.c_str(), 32, 32, err), 0) << err;
	EXPECT_EQ(db_frame_ring_create(&b, name.c_str(), 32, 32, err), -EBUSY);
	EXPECT_NE(std::strstr(err, ("/dev/shm" + name + " is in use by process " + std::to_string(getpid())).c_str()),
		  nullptr) << err;
	ASSERT_EQ(db_frame_ring_open(&r, name.c_str(), err), 0) << "the first ring is untouched: " << err;
	db_frame_ring_close(&r);

	// Make a's owner a process that is gone.
	pid_t child = fork();
	if (child == 0)
		_exit(0);
	ASSERT_GT(child, 0);
	ASSERT_EQ(waitpid(child, nullptr, 0), child);
	a.h->owner_pid = (uint32_t)child;
	ASSERT_EQ(db_frame_ring_create(&b, name.c_str(), 48, 32, err), 0) << "a stale ring is replaced: " << err;
	db_frame_ring_close(&a); // the dead writer's handle: the name is b's now
	ASSERT_EQ(db_frame_ring_open(&r, name.c_str(), err), 0) << "b's ring must survive a's close: " << err;
	EXPECT_EQ(r.width, 48u);
	db_frame_ring_close(&r);
	db_frame_ring_close(&b);
	EXPECT_EQ(db_frame_ring_open(&r, name.c_str(), err), -ENOENT) << "b unlinks its own ring";
}

TEST(FrameRing, ChecksumSeesEveryByte)
{
	std::vector<uint8_t> a(720 * 480 * 3, 7);
	const uint64_t base = db_frame_checksum(a.data(), a.size());
	for (size_t at : {size_t(0), size_t(31), size_t(32), a.size() / 2, a.size() - 1}) {
		a[at] ^= 1;
		EXPECT_NE(db_frame_checksum(a.data(), a.size()), base) << "a flipped bit at " << at;
		a[at] ^= 1;
	}
	EXPECT_EQ(db_frame_checksum(a.data(), a.size()), base);
}

} // namespace
