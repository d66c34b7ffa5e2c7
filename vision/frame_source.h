// SPDX-License-Identifier: Apache-2.0
//
// Where the vision stack's frames come from, behind one interface: a V4L2 camera (mmap streaming,
// the driver's format, size and rate negotiated, the driver's timestamps, reconnecting after an
// unplug), a video file, an image sequence, or the simulator's live frame ring.  Chosen by a
// source string (command line or config):
//   v4l2:/dev/video0            a camera
//   file:dive.avi               a video file (whatever OpenCV's FFmpeg backend reads)
//   images:frames/*.png         an image sequence, in name order (a glob, or a folder)
//   sim:/divebuddy-frames-PID   the simulator's frame ring (newest frame each read)
// Every frame comes out as 8-bit BGR with a timestamp (µs, CLOCK_MONOTONIC for cameras and the
// simulator, the file's own timeline for files) and a sequence number.
//
// Bad input never crashes: a missing file, a device that is not a capture device, an odd-sized
// or empty frame, a camera that vanishes mid-stream.  Each is an error saying what and where, or
// (a camera gone) a reconnect.
#ifndef DB_VISION_FRAME_SOURCE_H
#define DB_VISION_FRAME_SOURCE_H

#include <cstdint>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

namespace db::vision {

struct Frame {
	cv::Mat bgr;           // CV_8UC3, owned (valid until the next read)
	uint64_t timestamp_us = 0;
	uint64_t seq = 0;      // 1, 2, ... per frame delivered by this source
};

struct FrameSourceParams {
	// Cameras: what to ask the driver for; it may give something else, which is then what the
	// source reports (width(), height(), fps()).  0: the driver's current setting.
	int width = 0, height = 0;
	double fps = 0;
	// Cameras: how often to try the device again once it is gone (ms).
	int reconnect_ms = 500;
	// Image sequences and files: loop at the end instead of ending.
	bool loop = false;
};

struct FrameSourceStats {
	uint64_t frames = 0;       // delivered
	uint64_t dropped = 0;      // bad frames skipped (odd size, a failed decode, a torn ring read)
	uint64_t reconnects = 0;   // a camera came back after it had gone
	uint64_t lost = 0;         // times it went away
};

class FrameSource {
public:
	enum class Read { Frame, Timeout, End, Error };
	virtual ~FrameSource() = default;
	// The next frame, waiting at most timeout_ms.  Frame: out is filled.  Timeout: none came (a
	// camera reconnecting counts as that).  End: a file or sequence is over.  Error: err says why
	// (the source cannot go on).
	virtual Read read(Frame &out, int timeout_ms, std::string &err) = 0;
	virtual int width() const = 0;
	virtual int height() const = 0;
	virtual double fps() const = 0; // 0: unknown
	virtual std::string describe() const = 0; // "v4l2 /dev/video0 (vivid): 640x360 YUYV at 30 fps"
	const FrameSourceStats &stats() const { return stats_; }

protected:
	FrameSourceStats stats_;
};

// Open a source; nullptr and err ("frame source 'SPEC': ...", saying how to fix it) on failure.
std::unique_ptr<FrameSource> frame_source_open(const std::string &spec, const FrameSourceParams &p,
					       std::string &err);

} // namespace db::vision

#endif
