// SPDX-License-Identifier: Apache-2.0
//
// Where the executive's pictures and movies go (docs/executive.md "Media").
//
// MediaSink is what the executive asks: begin a program, log its events, take a picture of the
// next camera frame, record a movie, end the program.  MediaStore is the real one: one mission
// folder per program, <root>/<UTC date-time>_<n>/ (e.g. missions/20261212T101500Z_1/), holding
//
//   mission.json          the program (its tokens and commands) and every event, with times; it is
//                         rewritten whole (a temporary file, then rename) after each event, so it
//                         is valid JSON even if the vision stack dies mid-dive
//   pic_0001.png  + .json a picture (PNG) and its sidecar: time, program tokens, command index and
//                         token position, robot mode/depth/heading and GPS when known (null when
//                         not), frame size, camera
//   movie_0001.avi + .json a movie (MJPG in AVI, OpenCV's own writer) and its sidecar
//
// Frames come from the frame source through MediaStore::on_frame; a picture is the first frame
// after its request, a movie every frame from its start to its stop, resampled to movie_fps by
// the frames' time (a slower source repeats frames, so the movie plays in real time).  Every
// problem (folder not writable, disk full, a codec that will not open) is an error string and a
// Failed result, never an exception or a crash; movies are bounded by length and size.
//
// Threads: every MediaStore method may be called from any thread (one mutex); on_frame does the
// file I/O of the frame it is given (a PNG encode, or one MJPG frame), in the caller's thread.
#ifndef DB_VISION_MEDIA_STORE_H
#define DB_VISION_MEDIA_STORE_H

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "mission.h"
#include "robochat.h"

namespace db::vision {

// What a picture or a movie is of: the sidecar's content besides the frame.
struct MediaMeta {
	double t_s = 0;            // the request, on the executive's clock
	size_t command_index = 0;  // 1-based index of the command in the program
	size_t command_count = 0;
	int position = -1;         // the command's token position (Command::position)
	std::string action;        // "TAKE_PICTURE", "NPICTURE", "RECORD_VIDEO"
	int picture = 0;           // NPICTURE: this is picture k of n (1-based); 0 otherwise
	int pictures = 0;
	RobotView robot;           // the telemetry at the request (have_* / heard say what is known)
};

struct MediaResult {
	enum State { None, Pending, Done, Failed } state = None;
	std::string path;   // the file written (Done), or that failed (Failed; may be empty)
	std::string error;  // Failed: why, e.g. "pic_0001.png: No space left on device"; Done: a
			    // note, e.g. a movie cut at its length limit ("" when none)
	uint64_t frames = 0; // a movie's frames written
	uint64_t bytes = 0;  // the file's size
};

const char *to_string(MediaResult::State s);

class MediaSink {
public:
	virtual ~MediaSink() = default;
	// A program starts: its tokens and commands open a new mission.  false with err when
	// nothing can be stored (the folder cannot be made); the program still runs, and each
	// picture or movie then fails with that reason.
	virtual bool begin_program(const std::vector<std::string> &tokens, const std::vector<Command> &cmds,
				   double t_s, std::string &err) = 0;
	// One line for the mission's log.
	virtual void event(double t_s, const std::string &text) = 0;
	// The program ended: how ("done", "stopped by a STOP card at 3/9", ...).  A movie still
	// recording is stopped.
	virtual void end_program(double t_s, const std::string &outcome) = 0;

	// Ask for a picture of the next frame: an id > 0, or a negative errno with err.
	virtual int request_picture(const MediaMeta &m, std::string &err) = 0;
	// Its state: Pending until a frame came, then Done or Failed; None for an unknown id.
	virtual MediaResult picture(int id) const = 0;
	// Give up a pending picture (the executive's timeout); its result becomes Failed.
	virtual void cancel_picture(int id) = 0;

	// Start a movie of about duration_s (the store stops it at its own length limit if that
	// is shorter); false with err when it cannot start (one already running, disk full).
	virtual bool start_movie(const MediaMeta &m, double duration_s, std::string &err) = 0;
	// The movie's state: Pending while it records, Done/Failed once it stopped, None before
	// the first.
	virtual MediaResult movie() const = 0;
	// Stop it and close the file; returns its final state.
	virtual MediaResult stop_movie(double t_s) = 0;
};

// No camera: every picture and movie fails with one clear reason; programs still log nowhere.
class NoMedia : public MediaSink {
public:
	bool begin_program(const std::vector<std::string> &, const std::vector<Command> &, double, std::string &) override
	{
		return true;
	}
	void event(double, const std::string &) override {}
	void end_program(double, const std::string &) override {}
	int request_picture(const MediaMeta &, std::string &err) override;
	MediaResult picture(int) const override { return {}; }
	void cancel_picture(int) override {}
	bool start_movie(const MediaMeta &, double, std::string &err) override;
	MediaResult movie() const override { return {}; }
	MediaResult stop_movie(double) override { return {}; }
};

struct MediaStoreParams {
	std::string root = "missions"; // where mission folders are made (created if missing)
	std::string camera = "camera"; // the frame source, as it describes itself (sidecars)
	double movie_fps = 15;          // tunable: a movie's frame rate (frames resampled to it)
	double max_movie_s = 300;       // tunable: a movie stops at this length, whatever was asked
	uint64_t max_movie_bytes = 1ull << 30; // tunable: ... or at this size (1 GiB)
	uint64_t min_free_bytes = 64ull << 20; // tunable: below this free space nothing new starts,
						// and a movie stops (64 MiB)
	int jpeg_quality = 90;          // tunable: MJPG quality, 0..100
	int png_compression = 3;        // tunable: 0 (fast, big) .. 9 (slow, small)
	size_t max_events = 2000;       // tunable: mission.json keeps this many events (then counts)
	size_t max_pending_pictures = 16; // requests waiting for a frame; more are refused
	// The wall clock, Unix seconds, for folder names and UTC stamps; empty: the system clock.
	std::function<double()> wall_clock;
};

class MediaStore : public MediaSink {
public:
	explicit MediaStore(const MediaStoreParams &p = {});
	~MediaStore() override;
	MediaStore(const MediaStore &) = delete;
	MediaStore &operator=(const MediaStore &) = delete;

	// A camera frame (BGR 8-bit, or grey) at t_s on the executive's clock.  The caller keeps
	// ownership; it is encoded here if a picture or a movie wants it, otherwise only looked at.
	void on_frame(const cv::Mat &frame, double t_s);

	// The current mission's folder ("" before the first program or when it could not be made).
	std::string folder() const;
	// The last error (any operation), "" if none yet.
	std::string last_error() const;

	bool begin_program(const std::vector<std::string> &tokens, const std::vector<Command> &cmds, double t_s,
			   std::string &err) override;
	void event(double t_s, const std::string &text) override;
	void end_program(double t_s, const std::string &outcome) override;
	int request_picture(const MediaMeta &m, std::string &err) override;
	MediaResult picture(int id) const override;
	void cancel_picture(int id) override;
	bool start_movie(const MediaMeta &m, double duration_s, std::string &err) override;
	MediaResult movie() const override;
	MediaResult stop_movie(double t_s) override;

private:
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

// JSON string literal of s (quotes included): ", \ and control characters escaped, and every byte
// above 0x7f as \u00XX, so the result is valid JSON (ASCII) whatever the bytes.  For the sidecars
// and mission.json; exposed for tests.
std::string json_quote(const std::string &s);

// A DIVEBUDDY_MODE's name ("HOVER"); "?" for a number that is none.
const char *divebuddy_mode_name(int mode);

} // namespace db::vision

#endif
