// SPDX-License-Identifier: Apache-2.0
//
// The vision stack's V4L2 frame source (vision/frame_source.h) against a real V4L2 driver, vivid
// in the HIL guest: open NODE asking for WxH at FPS, read N frames, and check each is W x H BGR
// with a strictly increasing sequence number and driver timestamp.  Prints what it negotiated
// and the rate it measured; the first frame goes to OUT.png.  Exit 0 ok, 1 a check failed, 2 usage.
//   v4l2_source NODE W H FPS N OUT.png [--through-unplug SECONDS]
// With --through-unplug, after the N frames it prints "unplug now" and keeps reading: the test
// unplugs the camera (vivid's Disconnect control, then the module reloaded), and the source must
// report the loss, reconnect by itself and deliver N more good frames within SECONDS.
#include <cstdio>
#include <cstdlib>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "../../vision/frame_source.h"

int main(int argc, char **argv)
{
	double unplug_s = 0;
	if (argc == 9 && std::string(argv[7]) == "--through-unplug")
		unplug_s = std::atof(argv[8]);
	else if (argc != 7) {
		std::fprintf(stderr, "usage: v4l2_source NODE W H FPS N OUT.png [--through-unplug SECONDS]\n");
		return 2;
	}
	db::vision::FrameSourceParams p;
	p.width = std::atoi(argv[2]);
	p.height = std::atoi(argv[3]);
	p.fps = std::atof(argv[4]);
	const int n = std::atoi(argv[5]);
	std::string err;
	auto s = db::vision::frame_source_open(std::string("v4l2:") + argv[1], p, err);
	if (!s) {
		std::fprintf(stderr, "v4l2_source: %s\n", err.c_str());
		return 1;
	}
	std::printf("v4l2_source: %s\n", s->describe().c_str());
	if (s->width() != p.width || s->height() != p.height) {
		std::fprintf(stderr, "v4l2_source: asked %dx%d, the driver gave %dx%d\n", p.width, p.height, s->width(), s->height());
		return 1;
	}
	db::vision::Frame f;
	uint64_t first_ts = 0, last_ts = 0, last_seq = 0;
	for (int i = 0; i < n; i++) {
		auto r = s->read(f, 5000, err);
		if (r != db::vision::FrameSource::Read::Frame) {
			std::fprintf(stderr, "v4l2_source: frame %d: %s\n", i, r == db::vision::FrameSource::Read::Timeout ? "no frame in 5 s" : err.c_str());
			return 1;
		}
		if (f.bgr.cols != p.width || f.bgr.rows != p.height || f.bgr.type() != CV_8UC3 || f.seq != last_seq + 1 ||
		    (i && f.timestamp_us <= last_ts)) {
			std::fprintf(stderr, "v4l2_source: frame %d: %dx%d type %d seq %llu ts %llu after %llu\n", i, f.bgr.cols,
				     f.bgr.rows, f.bgr.type(), (unsigned long long)f.seq, (unsigned long long)f.timestamp_us,
				     (unsigned long long)last_ts);
			return 1;
		}
		if (!i) {
			first_ts = f.timestamp_us;
			if (!cv::imwrite(argv[6], f.bgr))
				std::fprintf(stderr, "v4l2_source: cannot write %s\n", argv[6]);
		}
		last_ts = f.timestamp_us;
		last_seq = f.seq;
	}
	double secs = (last_ts - first_ts) * 1e-6;
	std::printf("v4l2_source: %d frames of %dx%d, %.1f fps by the driver's timestamps, %llu dropped\n", n, p.width,
		    p.height, secs > 0 ? (n - 1) / secs : 0, (unsigned long long)s->stats().dropped);
	if (unplug_s <= 0)
		return 0;

	// Through an unplug: read on (short timeouts, as the pipeline does) until the source has
	// lost the device and reconnected, then N more frames.
	std::printf("v4l2_source: unplug now\n");
	std::fflush(stdout);
	const int tries = (int)(unplug_s * 1000 / 200);
	bool told_lost = false;
	int got = 0;
	for (int t = 0; t < tries && got < n; t++) {
		auto r = s->read(f, 200, err);
		if (!told_lost && s->stats().lost) {
			std::printf("v4l2_source: lost: %s\n", s->describe().c_str());
			std::fflush(stdout);
			told_lost = true;
		}
		if (r == db::vision::FrameSource::Read::Error) {
			std::fprintf(stderr, "v4l2_source: read failed instead of reconnecting: %s\n", err.c_str());
			return 1;
		}
		if (r != db::vision::FrameSource::Read::Frame)
			continue;
		if (!s->stats().lost)
			continue; // still the old stream: the unplug has not happened yet
		if (f.bgr.cols != p.width || f.bgr.rows != p.height || f.bgr.type() != CV_8UC3 || f.seq <= last_seq) {
			std::fprintf(stderr, "v4l2_source: after the reconnect: %dx%d type %d seq %llu after %llu\n", f.bgr.cols,
				     f.bgr.rows, f.bgr.type(), (unsigned long long)f.seq, (unsigned long long)last_seq);
			return 1;
		}
		if (!got)
			std::printf("v4l2_source: reconnected (%llu reconnects): %s\n", (unsigned long long)s->stats().reconnects,
				    s->describe().c_str());
		last_seq = f.seq;
		got++;
	}
	if (got < n) {
		std::fprintf(stderr, "v4l2_source: %d of %d frames within %.0f s of the unplug (lost %llu, reconnects %llu): %s\n", got,
			     n, unplug_s, (unsigned long long)s->stats().lost, (unsigned long long)s->stats().reconnects,
			     s->describe().c_str());
		return 1;
	}
	std::printf("v4l2_source: %d frames after the reconnect, %llu lost, %llu reconnects\n", got,
		    (unsigned long long)s->stats().lost, (unsigned long long)s->stats().reconnects);
	return s->stats().reconnects >= 1 ? 0 : 1;
}
