// SPDX-License-Identifier: Apache-2.0
#include "media_store.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <map>
#include <mutex>
#include <sstream>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "db_mav.h"

namespace db::vision {

const char *to_string(MediaResult::State s)
{
	switch (s) {
	case MediaResult::None: return "none";
	case MediaResult::Pending: return "pending";
	case MediaResult::Done: return "done";
	case MediaResult::Failed: return "failed";
	}
	return "?";
}

const char *divebuddy_mode_name(int mode)
{
	static const char *const names[] = {"BOOT", "DISARMED", "IDLE", "SWIM", "HOVER", "SURFACE", "WALK", "FAULT"};
	static_assert(DIVEBUDDY_MODE_FAULT == 7 && DIVEBUDDY_MODE_BOOT == 0, "the DIVEBUDDY_MODE numbers");
	return mode >= 0 && mode < (int)(sizeof names / sizeof names[0]) ? names[mode] : "?";
}

std::string json_quote(const std::string &s)
{
	std::string o = "\"";
	for (unsigned char ch : s) {
		switch (ch) {
		case '"': o += "\\\""; break;
		case '\\': o += "\\\\"; break;
		case '\n': o += "\\n"; break;
		case '\t': o += "\\t"; break;
		case '\r': o += "\\r"; break;
		default:
			if (ch < 0x20 || ch >= 0x7f) {
				char b[8];
				std::snprintf(b, sizeof b, "\\u%04x", ch);
				o += b;
			} else {
				o += (char)ch;
			}
		}
	}
	return o + "\"";
}

int NoMedia::request_picture(const MediaMeta &, std::string &err)
{
	err = "no camera: pictures need the camera's frames";
	return -ENODEV;
}

bool NoMedia::start_movie(const MediaMeta &, double, std::string &err)
{
	err = "no camera: movies need the camera's frames";
	return false;
}

namespace {

// A number for JSON: non-finite values are null (JSON has no NaN).
std::string num(double v, int decimals = 3)
{
	if (!std::isfinite(v))
		return "null";
	char b[64];
	std::snprintf(b, sizeof b, "%.*f", decimals, v);
	return b;
}

std::string utc_stamp(double unix_s, bool compact)
{
	if (!std::isfinite(unix_s) || unix_s < 0)
		unix_s = 0;
	const time_t secs = (time_t)std::floor(unix_s);
	int ms = (int)std::floor((unix_s - (double)secs) * 1000);
	if (ms > 999)
		ms = 999;
	tm t{};
	gmtime_r(&secs, &t);
	char b[48];
	if (compact)
		std::strftime(b, sizeof b, "%Y%m%dT%H%M%SZ", &t);
	else {
		char d[32];
		std::strftime(d, sizeof d, "%Y-%m-%dT%H:%M:%S", &t);
		std::snprintf(b, sizeof b, "%s.%03dZ", d, ms);
	}
	return b;
}

double system_unix_s()
{
	timespec ts;
	clock_gettime(CLOCK_REALTIME, &ts);
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

// The whole of data into path, or false with err = "name: why" (errno's words: a full disk is
// "No space left on device").  A partial file is removed.
bool write_file(const std::string &path, const std::string &name, const void *data, size_t len, std::string &err)
{
	FILE *f = std::fopen(path.c_str(), "wb");
	if (!f) {
		err = name + ": cannot create it: " + std::strerror(errno);
		return false;
	}
	bool ok = std::fwrite(data, 1, len, f) == len;
	int e = errno;
	if (ok && std::fflush(f) != 0) {
		ok = false;
		e = errno;
	}
	if (std::fclose(f) != 0 && ok) {
		ok = false;
		e = errno;
	}
	if (!ok) {
		err = name + ": " + std::strerror(e ? e : EIO);
		(void)unlink(path.c_str());
	}
	return ok;
}

// mkdir -p; false with err ("cannot make folder X: why").
bool make_dirs(const std::string &path, std::string &err)
{
	for (size_t i = 0; i <= path.size();) {
		size_t slash = path.find('/', i);
		if (slash == std::string::npos)
			slash = path.size();
		const std::string at = path.substr(0, slash);
		i = slash + 1;
		if (at.empty() || at == "." || at == "..")
			continue;
		int e = mkdir(at.c_str(), 0755) == 0 ? 0 : errno;
		struct stat st;
		if (e == EEXIST)
			e = stat(at.c_str(), &st) != 0 ? errno : S_ISDIR(st.st_mode) ? 0 : ENOTDIR;
		if (e) {
			err = "cannot make folder " + at + ": " + std::strerror(e);
			return false;
		}
	}
	return true;
}

uint64_t file_size(const std::string &path)
{
	struct stat st;
	return stat(path.c_str(), &st) == 0 ? (uint64_t)st.st_size : 0;
}

std::string mib(uint64_t bytes)
{
	char b[32];
	std::snprintf(b, sizeof b, "%.0f MiB", (double)bytes / (1024.0 * 1024.0));
	return b;
}

std::string command_json(const Command &c, size_t index)
{
	std::ostringstream o;
	o << "{\"index\": " << index << ", \"action\": " << json_quote(to_string(c.action))
	  << ", \"duration_s\": " << num(c.duration_s, 1) << ", \"speed\": " << c.speed << ", \"depth_m\": " << c.depth_m
	  << ", \"heading_deg\": " << c.heading_deg << ", \"count\": " << c.count << ", \"position\": " << c.position
	  << "}";
	return o.str();
}

std::string tokens_json(const std::vector<std::string> &tokens)
{
	std::string o = "[";
	for (size_t i = 0; i < tokens.size(); i++)
		o += (i ? ", " : "") + json_quote(tokens[i]);
	return o + "]";
}

std::string robot_json(const RobotView &r)
{
	std::ostringstream o;
	const bool mode_known = r.heard && r.mode >= 0;
	o << "{\"heard\": " << (r.heard ? "true" : "false")
	  << ", \"armed\": " << (r.heard ? (r.armed ? "true" : "false") : "null")
	  << ", \"mode\": " << (mode_known ? json_quote(divebuddy_mode_name(r.mode)) : "null")
	  << ", \"depth_m\": " << (r.have_depth ? num(r.depth_m, 3) : "null")
	  << ", \"heading_deg\": " << (r.have_heading ? num(r.heading_deg, 0) : "null") << "}";
	return o.str();
}

std::string gps_json(const RobotView &r)
{
	if (!r.gps_seq)
		return "null";
	const bool fix = r.gps_fix_type >= GPS_FIX_TYPE_2D_FIX;
	std::ostringstream o;
	o << "{\"fix_type\": " << r.gps_fix_type << ", \"lat_deg\": " << (fix ? num(r.lat_deg, 7) : "null")
	  << ", \"lon_deg\": " << (fix ? num(r.lon_deg, 7) : "null")
	  << ", \"alt_m\": " << (fix ? num(r.gps_alt_m, 2) : "null") << "}";
	return o.str();
}

std::string command_meta_json(const MediaMeta &m)
{
	std::ostringstream o;
	o << "{\"index\": " << m.command_index << ", \"count\": " << m.command_count << ", \"position\": " << m.position
	  << ", \"action\": " << json_quote(m.action) << ", \"picture\": " << m.picture
	  << ", \"pictures\": " << m.pictures << "}";
	return o.str();
}

} // namespace

struct MediaStore::Impl {
	MediaStoreParams p;
	mutable std::mutex mu;
	std::string last_error;

	// the mission
	int programs = 0;           // begun in this run: the folder's _<n>
	std::string folder;         // "" when none
	std::string folder_error;   // why there is none (after a begin_program that failed)
	std::string tokens_j, commands_j, started_utc, ended_utc, outcome;
	double started_t_s = 0;
	struct Event {
		double t_s;
		std::string utc, text;
	};
	std::vector<Event> events;
	uint64_t events_dropped = 0;
	int n_pictures = 0, n_movies = 0;
	std::vector<std::string> tokens;

	// pictures
	struct Pic {
		MediaMeta meta;
		MediaResult result;
		std::string name;
	};
	std::map<int, Pic> pics; // the newest results are kept; older ones forgotten
	int next_pic_id = 1;

	// the movie
	struct Movie {
		bool active = false;
		MediaMeta meta;
		double limit_s = 0, asked_s = 0;
		std::string name, path;
		cv::VideoWriter writer;
		bool opened = false;
		cv::Size size;
		double t_first = 0, t_last = 0;
		uint64_t slot = 0; // the next frame slot: t_first + slot / fps
		uint64_t max_frames = 0;
		std::string start_utc;
		const char *writer_name = "";
		cv::Mat last; // the last frame written, for the slots up to the stop
		MediaResult result;
	} mv;

	double wall() const { return p.wall_clock ? p.wall_clock() : system_unix_s(); }
	void fail(const std::string &e) { last_error = e; }

	// Free space where the mission goes; false with err below min_free_bytes.
	bool space_ok(const char *what, std::string &err)
	{
		struct statvfs vs;
		if (statvfs(folder.c_str(), &vs) != 0) {
			err = folder + ": " + std::strerror(errno);
			return false;
		}
		const uint64_t free_b = (uint64_t)vs.f_bavail * (uint64_t)vs.f_frsize;
		if (free_b < p.min_free_bytes) {
			err = std::string("disk nearly full: ") + mib(free_b) + " free, " + what + " need " +
			      mib(p.min_free_bytes);
			return false;
		}
		return true;
	}

	bool usable(std::string &err)
	{
		if (folder.empty()) {
			err = folder_error.empty() ? "no mission folder: no program has begun" : folder_error;
			return false;
		}
		return true;
	}

	// One event into mission.json; false (and last_error) when it could not be written.
	bool log(double t_s, const std::string &text)
	{
		if (folder.empty())
			return false;
		if (events.size() >= p.max_events) {
			// Counted, and written with the next event that is kept (or the program's end):
			// a full log is not rewritten for each one it drops.
			events_dropped++;
			return true;
		}
		events.push_back({t_s, utc_stamp(wall(), false), text});
		return write_mission();
	}

	bool write_mission()
	{
		if (folder.empty())
			return false;
		std::ostringstream o;
		o << "{\n  \"folder\": " << json_quote(folder) << ",\n  \"camera\": " << json_quote(p.camera)
		  << ",\n  \"started_utc\": " << json_quote(started_utc) << ",\n  \"started_t_s\": " << num(started_t_s)
		  << ",\n  \"ended_utc\": " << (ended_utc.empty() ? "null" : json_quote(ended_utc))
		  << ",\n  \"outcome\": " << (outcome.empty() ? "null" : json_quote(outcome))
		  << ",\n  \"program\": {\"tokens\": " << tokens_j << ",\n    \"commands\": " << commands_j << "},\n"
		  << "  \"pictures\": " << n_pictures << ",\n  \"movies\": " << n_movies << ",\n  \"events\": [";
		for (size_t i = 0; i < events.size(); i++)
			o << (i ? ",\n" : "\n") << "    {\"t_s\": " << num(events[i].t_s) << ", \"utc\": "
			  << json_quote(events[i].utc) << ", \"text\": " << json_quote(events[i].text) << "}";
		o << "\n  ],\n  \"events_dropped\": " << events_dropped << "\n}\n";
		const std::string s = o.str(), tmp = folder + "/.mission.json.tmp", path = folder + "/mission.json";
		std::string err;
		if (!write_file(tmp, "mission.json", s.data(), s.size(), err)) {
			fail(err);
			return false;
		}
		if (std::rename(tmp.c_str(), path.c_str()) != 0) {
			fail("mission.json: " + std::string(std::strerror(errno)));
			return false;
		}
		return true;
	}

	std::string sidecar_common(const MediaMeta &m, const std::string &file) const
	{
		std::ostringstream o;
		o << "  \"file\": " << json_quote(file) << ",\n  \"t_s\": " << num(m.t_s) << ",\n  \"program\": "
		  << tokens_json(tokens) << ",\n  \"command\": " << command_meta_json(m) << ",\n  \"robot\": "
		  << robot_json(m.robot) << ",\n  \"gps\": " << gps_json(m.robot) << ",\n  \"camera\": " << json_quote(p.camera);
		return o.str();
	}

	void take_picture(Pic &pic, const cv::Mat &frame, double t_s)
	{
		const std::string path = folder + "/" + pic.name + ".png";
		pic.result.path = path;
		std::vector<uchar> png;
		std::string err;
		try {
			if (!cv::imencode(".png", frame, png, {cv::IMWRITE_PNG_COMPRESSION, p.png_compression}))
				err = pic.name + ".png: OpenCV could not encode the frame";
		} catch (const cv::Exception &e) {
			err = pic.name + ".png: " + e.err;
		}
		if (err.empty())
			write_file(path, pic.name + ".png", png.data(), png.size(), err);
		if (err.empty()) {
			std::ostringstream j;
			j << "{\n" << sidecar_common(pic.meta, pic.name + ".png") << ",\n  \"utc\": " << json_quote(utc_stamp(wall(), false))
			  << ",\n  \"frame_t_s\": " << num(t_s) << ",\n  \"frame\": {\"width\": " << frame.cols << ", \"height\": "
			  << frame.rows << ", \"channels\": " << frame.channels() << "}\n}\n";
			const std::string s = j.str();
			write_file(folder + "/" + pic.name + ".json", pic.name + ".json", s.data(), s.size(), err);
		}
		if (!err.empty()) {
			pic.result.state = MediaResult::Failed;
			pic.result.error = err;
			fail(err);
			log(t_s, "picture failed: " + err);
			return;
		}
		pic.result.state = MediaResult::Done;
		pic.result.bytes = png.size();
		log(t_s, "picture " + pic.name + ".png (" + std::to_string(frame.cols) + "x" + std::to_string(frame.rows) + ")");
	}

	// Close the movie with a state and a note; writes its sidecar when it has frames.  pad: a
	// stop by the caller at t_s, so the slots up to then repeat the last frame (at most a second).
	void finish_movie(double t_s, const std::string &note, bool pad = false)
	{
		if (!mv.active)
			return;
		mv.active = false;
		if (pad && mv.opened && mv.result.state != MediaResult::Failed && !mv.last.empty())
			for (uint64_t k = 0; k < (uint64_t)std::ceil(p.movie_fps) && mv.result.frames < mv.max_frames &&
					     mv.t_first + (double)mv.slot / p.movie_fps < t_s - 1e-6;
			     k++) {
				mv.writer.write(mv.last);
				mv.result.frames++;
				mv.slot++;
			}
		if (mv.opened)
			mv.writer.release();
		mv.last.release();
		mv.result.bytes = file_size(mv.path);
		if (mv.result.state == MediaResult::Failed) {
			(void)unlink(mv.path.c_str());
			log(t_s, "movie failed: " + mv.result.error);
			return;
		}
		if (mv.result.frames == 0) {
			mv.result.state = MediaResult::Failed;
			mv.result.error = mv.name + ".avi: no camera frame came while it recorded";
			(void)unlink(mv.path.c_str());
			fail(mv.result.error);
			log(t_s, "movie failed: " + mv.result.error);
			return;
		}
		mv.result.state = MediaResult::Done;
		mv.result.error = note;
		std::ostringstream j;
		j << "{\n" << sidecar_common(mv.meta, mv.name + ".avi") << ",\n  \"utc\": " << json_quote(mv.start_utc)
		  << ",\n  \"ended_utc\": " << json_quote(utc_stamp(wall(), false)) << ",\n  \"frames\": " << mv.result.frames
		  << ",\n  \"fps\": " << num(p.movie_fps, 3) << ",\n  \"duration_s\": " << num((double)mv.result.frames / p.movie_fps)
		  << ",\n  \"bytes\": " << mv.result.bytes << ",\n  \"writer\": " << json_quote(mv.writer_name)
		  << ",\n  \"frame\": {\"width\": " << mv.size.width
		  << ", \"height\": " << mv.size.height << "},\n  \"note\": " << (note.empty() ? "null" : json_quote(note)) << "\n}\n";
		const std::string s = j.str();
		std::string err;
		if (!write_file(folder + "/" + mv.name + ".json", mv.name + ".json", s.data(), s.size(), err)) {
			mv.result.state = MediaResult::Failed;
			mv.result.error = err;
			fail(err);
		}
		log(t_s, "movie " + mv.name + ".avi: " + std::to_string(mv.result.frames) + " frames" +
				 (note.empty() ? "" : " (" + note + ")"));
	}

	// A movie that reached its frames: cut short by max_movie_s, or simply as long as asked.
	std::string length_note() const
	{
		return mv.limit_s < mv.asked_s ? "stopped at its length limit, " + num(mv.limit_s, 1) + " s" : "";
	}

	void movie_frame(const cv::Mat &in, double t_s)
	{
		const double fps = p.movie_fps;
		cv::Mat frame = in;
		if (in.channels() == 1)
			cv::cvtColor(in, frame, cv::COLOR_GRAY2BGR);
		else if (in.channels() == 4)
			cv::cvtColor(in, frame, cv::COLOR_BGRA2BGR);
		if (!mv.opened) {
			mv.size = frame.size();
			// FFmpeg's MJPG encoder first: OpenCV's own (parallel) one sometimes writes a frame
			// that decoders call corrupt (opencv/opencv#24171, seen here with 4.6); it is the
			// fallback for a build without FFmpeg.
			const struct {
				int api;
				const char *name;
			} writers[] = {{cv::CAP_FFMPEG, "ffmpeg"}, {cv::CAP_OPENCV_MJPEG, "opencv-mjpeg"}};
			for (const auto &w : writers) {
				try {
					mv.opened = mv.writer.open(mv.path, w.api, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps,
								   mv.size, true);
				} catch (const cv::Exception &) {
					mv.opened = false;
				}
				if (mv.opened) {
					mv.writer_name = w.name;
					(void)mv.writer.set(cv::VIDEOWRITER_PROP_QUALITY, p.jpeg_quality);
					break;
				}
			}
			if (!mv.opened) {
				mv.result.state = MediaResult::Failed;
				mv.result.error = mv.name + ".avi: OpenCV's MJPG writer cannot open it";
				fail(mv.result.error);
				finish_movie(t_s, "");
				return;
			}
			mv.t_first = t_s;
		}
		if (t_s < mv.t_last)
			return; // a frame from the past (a clock step): not in the movie
		mv.t_last = t_s;
		cv::Mat sized = frame;
		if (frame.size() != mv.size) // one size per movie: a source that changes it is scaled
			cv::resize(frame, sized, mv.size, 0, 0, cv::INTER_AREA);
		// Each slot due by now gets this frame; at most a second of repeats for a gap.
		const double eps = 1e-6;
		uint64_t written = 0;
		while (mv.t_first + (double)mv.slot / fps <= t_s + eps && written < (uint64_t)std::ceil(fps)) {
			if (mv.result.frames >= mv.max_frames) {
				finish_movie(t_s, length_note());
				return;
			}
			mv.writer.write(sized);
			if (mv.last.empty() || written == 0)
				sized.copyTo(mv.last);
			mv.result.frames++;
			mv.slot++;
			written++;
			if (mv.result.frames % 16 == 0) {
				mv.result.bytes = file_size(mv.path);
				std::string err;
				if (mv.result.bytes >= p.max_movie_bytes) {
					finish_movie(t_s, "stopped at its size limit, " + mib(p.max_movie_bytes));
					return;
				}
				if (!space_ok("movies", err)) {
					finish_movie(t_s, "stopped: " + err);
					return;
				}
			}
		}
		if (mv.t_first + (double)mv.slot / fps <= t_s + eps) // a longer gap: start counting again from now
			mv.slot = (uint64_t)std::floor((t_s - mv.t_first) * fps) + 1;
		if (mv.result.frames >= mv.max_frames)
			finish_movie(t_s, length_note());
	}
};

MediaStore::MediaStore(const MediaStoreParams &p) : impl_(std::make_unique<Impl>())
{
	impl_->p = p;
	if (!(impl_->p.movie_fps > 0) || !std::isfinite(impl_->p.movie_fps))
		impl_->p.movie_fps = 15;
}

MediaStore::~MediaStore()
{
	std::lock_guard<std::mutex> g(impl_->mu);
	if (impl_->mv.active && impl_->mv.opened)
		impl_->mv.writer.release();
}

std::string MediaStore::folder() const
{
	std::lock_guard<std::mutex> g(impl_->mu);
	return impl_->folder;
}

std::string MediaStore::last_error() const
{
	std::lock_guard<std::mutex> g(impl_->mu);
	return impl_->last_error;
}

bool MediaStore::begin_program(const std::vector<std::string> &tokens, const std::vector<Command> &cmds, double t_s,
			       std::string &err)
{
	std::lock_guard<std::mutex> g(impl_->mu);
	Impl &m = *impl_;
	if (m.mv.active)
		m.finish_movie(t_s, "stopped: a new program began");
	m.folder.clear();
	m.folder_error.clear();
	m.events.clear();
	m.events_dropped = 0;
	m.n_pictures = m.n_movies = 0;
	m.pics.clear();
	m.ended_utc.clear();
	m.outcome.clear();
	m.programs++;
	const double now = m.wall();
	if (!make_dirs(m.p.root, err)) {
		err = "missions folder " + m.p.root + " is not usable: " + err;
		m.folder_error = err;
		m.fail(err);
		return false;
	}
	const std::string stamp = utc_stamp(now, true);
	std::string path;
	// tunable: folders tried when the name is taken (a restart within the same second)
	for (int n = m.programs, tries = 0; tries < 1000; n++, tries++) {
		path = m.p.root + "/" + stamp + "_" + std::to_string(n);
		if (mkdir(path.c_str(), 0755) == 0)
			break;
		if (errno != EEXIST) {
			err = "cannot make mission folder " + path + ": " + std::strerror(errno);
			m.folder_error = err;
			m.fail(err);
			return false;
		}
		path.clear();
	}
	if (path.empty()) {
		err = "cannot make a mission folder in " + m.p.root + ": 1000 names taken";
		m.folder_error = err;
		m.fail(err);
		return false;
	}
	m.folder = path;
	m.tokens = tokens;
	m.tokens_j = tokens_json(tokens);
	m.commands_j = "[";
	for (size_t i = 0; i < cmds.size(); i++)
		m.commands_j += (i ? ",\n      " : "\n      ") + command_json(cmds[i], i + 1);
	m.commands_j += "]";
	m.started_utc = utc_stamp(now, false);
	m.started_t_s = t_s;
	if (!m.log(t_s, "program of " + std::to_string(cmds.size()) + " commands begins")) {
		err = "mission folder " + path + " is not writable: " + m.last_error;
		m.folder_error = err;
		m.folder.clear();
		m.fail(err);
		return false;
	}
	return true;
}

void MediaStore::event(double t_s, const std::string &text)
{
	std::lock_guard<std::mutex> g(impl_->mu);
	impl_->log(t_s, text);
}

void MediaStore::end_program(double t_s, const std::string &outcome)
{
	std::lock_guard<std::mutex> g(impl_->mu);
	Impl &m = *impl_;
	if (m.mv.active)
		m.finish_movie(t_s, "stopped: the program ended");
	for (auto &kv : m.pics)
		if (kv.second.result.state == MediaResult::Pending) {
			kv.second.result.state = MediaResult::Failed;
			kv.second.result.error = "the program ended before a frame came";
		}
	if (m.folder.empty())
		return;
	m.outcome = outcome;
	m.ended_utc = utc_stamp(m.wall(), false);
	if (!m.log(t_s, "program ended: " + outcome) || m.events_dropped)
		m.write_mission(); // the outcome and the count of dropped events, even when the log is full
}

int MediaStore::request_picture(const MediaMeta &meta, std::string &err)
{
	std::lock_guard<std::mutex> g(impl_->mu);
	Impl &m = *impl_;
	if (!m.usable(err) || !m.space_ok("pictures", err)) {
		m.fail(err);
		return err.rfind("disk nearly full", 0) == 0 ? -ENOSPC : -EIO;
	}
	size_t pending = 0;
	for (const auto &kv : m.pics)
		pending += kv.second.result.state == MediaResult::Pending;
	if (pending >= m.p.max_pending_pictures) {
		err = "too many pictures waiting for a frame (" + std::to_string(pending) + "): is the camera delivering?";
		m.fail(err);
		return -EBUSY;
	}
	// tunable: results kept for polling; the oldest go first
	while (m.pics.size() >= 64)
		m.pics.erase(m.pics.begin());
	const int id = m.next_pic_id++;
	Impl::Pic &pic = m.pics[id];
	pic.meta = meta;
	pic.result.state = MediaResult::Pending;
	char name[32];
	std::snprintf(name, sizeof name, "pic_%04d", ++m.n_pictures);
	pic.name = name;
	return id;
}

MediaResult MediaStore::picture(int id) const
{
	std::lock_guard<std::mutex> g(impl_->mu);
	auto it = impl_->pics.find(id);
	return it == impl_->pics.end() ? MediaResult{} : it->second.result;
}

void MediaStore::cancel_picture(int id)
{
	std::lock_guard<std::mutex> g(impl_->mu);
	auto it = impl_->pics.find(id);
	if (it != impl_->pics.end() && it->second.result.state == MediaResult::Pending) {
		it->second.result.state = MediaResult::Failed;
		it->second.result.error = it->second.name + ": no camera frame came in time";
		impl_->fail(it->second.result.error);
		impl_->log(it->second.meta.t_s, "picture failed: " + it->second.result.error);
	}
}

bool MediaStore::start_movie(const MediaMeta &meta, double duration_s, std::string &err)
{
	std::lock_guard<std::mutex> g(impl_->mu);
	Impl &m = *impl_;
	if (m.mv.active) {
		err = "a movie is already recording (" + m.mv.name + ".avi)";
		m.fail(err);
		return false;
	}
	if (!m.usable(err) || !m.space_ok("movies", err)) {
		m.fail(err);
		return false;
	}
	char name[32];
	std::snprintf(name, sizeof name, "movie_%04d", m.n_movies + 1);
	const std::string path = m.folder + "/" + name + ".avi";
	// Refuse a file that cannot be written now, not at the first frame.
	FILE *f = std::fopen(path.c_str(), "wb");
	if (!f) {
		err = std::string(name) + ".avi: cannot create it: " + std::strerror(errno);
		m.fail(err);
		return false;
	}
	std::fclose(f);
	m.n_movies++;
	Impl::Movie &mv = m.mv;
	mv = Impl::Movie{};
	mv.active = true;
	mv.meta = meta;
	mv.name = name;
	mv.path = path;
	mv.asked_s = std::isfinite(duration_s) && duration_s > 0 ? duration_s : m.p.max_movie_s;
	mv.limit_s = std::min(mv.asked_s, m.p.max_movie_s);
	mv.max_frames = (uint64_t)std::ceil(mv.limit_s * m.p.movie_fps - 1e-6);
	mv.start_utc = utc_stamp(m.wall(), false);
	mv.result.state = MediaResult::Pending;
	mv.result.path = path;
	m.log(meta.t_s, "movie " + mv.name + ".avi starts (" + num(mv.limit_s, 1) + " s at most)");
	return true;
}

MediaResult MediaStore::movie() const
{
	std::lock_guard<std::mutex> g(impl_->mu);
	return impl_->mv.result;
}

MediaResult MediaStore::stop_movie(double t_s)
{
	std::lock_guard<std::mutex> g(impl_->mu);
	impl_->finish_movie(t_s, "", true);
	return impl_->mv.result;
}

void MediaStore::on_frame(const cv::Mat &frame, double t_s)
{
	std::lock_guard<std::mutex> g(impl_->mu);
	Impl &m = *impl_;
	const bool wanted = m.mv.active || [&] {
		for (const auto &kv : m.pics)
			if (kv.second.result.state == MediaResult::Pending)
				return true;
		return false;
	}();
	if (!wanted)
		return;
	const int depth = frame.depth(), ch = frame.channels();
	if (frame.empty() || depth != CV_8U || (ch != 1 && ch != 3 && ch != 4)) {
		m.fail("a frame the store cannot use (" + std::to_string(frame.cols) + "x" + std::to_string(frame.rows) +
		       ", type " + std::to_string(frame.type()) + "): 8-bit grey, BGR or BGRA expected");
		return; // pictures and movies wait for a usable frame (and the executive's timeout)
	}
	for (auto &kv : m.pics)
		if (kv.second.result.state == MediaResult::Pending)
			m.take_picture(kv.second, frame, t_s);
	if (m.mv.active)
		m.movie_frame(frame, t_s);
}

} // namespace db::vision
