// SPDX-License-Identifier: Apache-2.0
// Frame sources (vision/frame_source.h): image sequences, video files and the simulator's frame
// ring here; the V4L2 camera against vivid in the HIL suite (test/hil/vivid_capture.sh), and here
// only its refusals.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <unistd.h>

#include "../../vision/frame_source.h"
#include "db_frame_ring.h"
#include "test_proc.h"

using db::vision::Frame;
using db::vision::FrameSource;
using db::vision::FrameSourceParams;
using db::vision::frame_source_open;

namespace {
cv::Mat pattern(int k, int w = 64, int h = 48)
{
	cv::Mat m(h, w, CV_8UC3, cv::Scalar(10 * k, 255 - 10 * k, 100));
	cv::rectangle(m, cv::Rect(4 + k, 4, 10, 10), cv::Scalar(255, 255, 255), cv::FILLED);
	return m;
}
} // namespace

TEST(FrameSource, ImageSequenceInNameOrderSkippingWhatDoesNotRead)
{
	dbtest::TempDir d;
	for (int k = 0; k < 3; k++)
		ASSERT_TRUE(cv::imwrite(d.file("f" + std::to_string(k) + ".png"), pattern(k)));
	cv::Mat grey;
	cv::cvtColor(pattern(3), grey, cv::COLOR_BGR2GRAY);
	ASSERT_TRUE(cv::imwrite(d.file("f3.png"), grey));
	std::ofstream(d.file("f1b.png")) << "not a PNG";
	std::string err;
	auto s = frame_source_open("images:" + d.path, {}, err);
	ASSERT_TRUE(s) << err;
	Frame f;
	std::vector<uint64_t> seqs;
	std::vector<int> marks;
	while (s->read(f, 0, err) == FrameSource::Read::Frame) {
		ASSERT_EQ(f.bgr.type(), CV_8UC3) << "every frame as 8-bit BGR, the grey one too";
		ASSERT_EQ(f.bgr.size(), cv::Size(64, 48));
		seqs.push_back(f.seq);
		// where the white square starts says which file it was
		int x = 0;
		while (x < 64 && f.bgr.at<cv::Vec3b>(8, x)[0] != 255)
			x++;
		marks.push_back(x - 4);
	}
	EXPECT_EQ(seqs, (std::vector<uint64_t>{1, 2, 3, 4}));
	EXPECT_EQ(marks, (std::vector<int>{0, 1, 2, 3})) << "f0 f1 (f1b skipped) f2 f3";
	EXPECT_EQ(s->stats().dropped, 1u) << "the file that is not an image";
	EXPECT_EQ(s->read(f, 0, err), FrameSource::Read::End);
	EXPECT_NE(s->describe().find("5 files"), std::string::npos) << s->describe();

	FrameSourceParams loop;
	loop.loop = true;
	loop.fps = 10;
	auto l = frame_source_open("images:" + d.path + "/f[02].png", loop, err);
	ASSERT_TRUE(l) << err;
	uint64_t last_ts = 0;
	for (int i = 0; i < 5; i++) {
		ASSERT_EQ(l->read(f, 0, err), FrameSource::Read::Frame) << "looping";
		if (i) {
			EXPECT_EQ(f.timestamp_us - last_ts, 100000u) << "10 fps";
		}
		last_ts = f.timestamp_us;
	}
}

TEST(FrameSource, VideoFileFrameByFrameThenEnd)
{
	dbtest::TempDir d;
	const std::string path = d.file("clip.avi");
	{
		cv::VideoWriter w(path, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 20, cv::Size(64, 48));
		ASSERT_TRUE(w.isOpened()) << "OpenCV's FFmpeg backend cannot write MJPG here";
		for (int k = 0; k < 10; k++)
			w.write(pattern(k));
	}
	std::string err;
	auto s = frame_source_open("file:" + path, {}, err);
	ASSERT_TRUE(s) << err;
	EXPECT_EQ(s->width(), 64);
	EXPECT_EQ(s->height(), 48);
	EXPECT_NEAR(s->fps(), 20, 0.01);
	Frame f;
	int n = 0;
	while (s->read(f, 0, err) == FrameSource::Read::Frame) {
		EXPECT_EQ(f.seq, (uint64_t)n + 1);
		EXPECT_EQ(f.bgr.size(), cv::Size(64, 48));
		n++;
	}
	EXPECT_EQ(n, 10);
}

TEST(FrameSource, SimulatorRingNewestFrameOnceEach)
{
	db_frame_ring w DB_FRAME_RING_CLOSED;
	char e[DB_FRAME_RING_ERR_LEN];
	const std::string name = "/divebuddy-test-fs-" + std::to_string(getpid());
	ASSERT_EQ(db_frame_ring_create(&w, name.c_str(), 32, 24, e), 0) << e;
	std::string err;
	auto s = frame_source_open("sim:" + name, {}, err);
	ASSERT_TRUE(s) << err;
	Frame f;
	EXPECT_EQ(s->read(f, 20, err), FrameSource::Read::Timeout) << "no frame yet";
	for (uint64_t k = 1; k <= 2; k++) {
		uint8_t *px = db_frame_ring_begin(&w, k);
		std::memset(px, (int)(40 * k), (size_t)w.stride * 24);
		db_frame_ring_commit(&w, k, 1000 * k);
		ASSERT_EQ(s->read(f, 100, err), FrameSource::Read::Frame) << err;
		EXPECT_EQ(f.timestamp_us, 1000 * k);
		EXPECT_EQ(f.bgr.at<cv::Vec3b>(3, 3)[1], 40 * k);
		EXPECT_EQ(s->read(f, 20, err), FrameSource::Read::Timeout) << "the same frame is not given twice";
	}
	db_frame_ring_close(&w);
}

TEST(FrameSource, BadSourcesAreClearErrors)
{
	struct Case {
		std::string spec, expect;
	} cases[] = {
		{"", "expected v4l2:/dev/videoN, file:VIDEO, images:GLOB|FOLDER or sim:/RING"},
		{"webcam", "expected v4l2:"},
		{"file:", "expected v4l2:"},
		{"file:/nonexistent/dive.avi", "no such file"},
		{"file:/tmp", "not a regular file"},
		{"file:/etc/hostname", "cannot read it as a video"},
		{"images:/nonexistent/*.png", "no image matches"},
		{"v4l2:/nonexistent/video9", "no such camera"},
		{"v4l2:/dev/null", "not a V4L2 device"},
		{"sim:/divebuddy-no-such-ring", "is divebuddy-sim running"},
	};
	for (const auto &c : cases) {
		std::string err;
		EXPECT_FALSE(frame_source_open(c.spec, {}, err)) << c.spec;
		EXPECT_NE(err.find(c.expect), std::string::npos) << c.spec << ": " << err;
	}
}
