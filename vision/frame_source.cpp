// SPDX-License-Identifier: Apache-2.0
#include "frame_source.h"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fcntl.h>
#include <glob.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "db_frame_ring.h"

namespace db::vision {

namespace {

uint64_t mono_us()
{
	timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

void sleep_ms(int ms)
{
	if (ms <= 0)
		return;
	timespec ts{ms / 1000, (long)(ms % 1000) * 1000000L};
	while (nanosleep(&ts, &ts) && errno == EINTR) {
	}
}

std::string fourcc_text(uint32_t f)
{
	std::string s;
	for (int i = 0; i < 4; i++) {
		char c = (char)((f >> (8 * i)) & 0xFF);
		s += (c >= 32 && c < 127) ? c : '?';
	}
	return s;
}

int xioctl(int fd, unsigned long req, void *arg)
{
	int r;
	do
		r = ioctl(fd, req, arg);
	while (r < 0 && errno == EINTR);
	return r;
}

// ---- V4L2 ------------------------------------------------------------------------------------

// The pixel formats we convert, in order of preference (uncompressed first: no decode cost).
const uint32_t kV4l2Formats[] = {V4L2_PIX_FMT_BGR24, V4L2_PIX_FMT_RGB24, V4L2_PIX_FMT_YUYV,
				 V4L2_PIX_FMT_UYVY, V4L2_PIX_FMT_GREY, V4L2_PIX_FMT_MJPEG};

class V4l2Source : public FrameSource {
public:
	V4l2Source(std::string path, const FrameSourceParams &p) : path_(std::move(path)), p_(p) {}
	~V4l2Source() override { close_device(); }

	bool open_device(std::string &err)
	{
		fd_ = ::open(path_.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
		if (fd_ < 0)
			return fail(err, std::string("cannot open: ") + std::strerror(errno) +
						 (errno == ENOENT ? " (no such camera: is it plugged in? v4l2-ctl --list-devices)" : ""));
		v4l2_capability cap{};
		if (xioctl(fd_, VIDIOC_QUERYCAP, &cap))
			return fail(err, std::string("not a V4L2 device (VIDIOC_QUERYCAP: ") + std::strerror(errno) + ")");
		uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
		if (!(caps & V4L2_CAP_VIDEO_CAPTURE))
			return fail(err, "not a video capture node (" + std::string((const char *)cap.card) +
						 "): pick its capture node, v4l2-ctl --list-devices");
		if (!(caps & V4L2_CAP_STREAMING))
			return fail(err, "the driver cannot stream (no V4L2_CAP_STREAMING)");
		card_ = (const char *)cap.card;
		// The format: the most convenient one the driver offers, at the size asked for.
		uint32_t chosen = 0;
		for (uint32_t want : kV4l2Formats) {
			v4l2_fmtdesc d{};
			d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
			for (d.index = 0; !xioctl(fd_, VIDIOC_ENUM_FMT, &d); d.index++)
				if (d.pixelformat == want)
					chosen = want;
			if (chosen)
				break;
		}
		if (!chosen)
			return fail(err, "offers none of the pixel formats this source converts (BGR3, RGB3, YUYV, UYVY, "
					 "GREY, MJPG)");
		v4l2_format f{};
		f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		if (xioctl(fd_, VIDIOC_G_FMT, &f))
			return fail(err, std::string("VIDIOC_G_FMT: ") + std::strerror(errno));
		f.fmt.pix.pixelformat = chosen;
		if (p_.width > 0 && p_.height > 0) {
			f.fmt.pix.width = (uint32_t)p_.width;
			f.fmt.pix.height = (uint32_t)p_.height;
		}
		f.fmt.pix.field = V4L2_FIELD_NONE;
		if (xioctl(fd_, VIDIOC_S_FMT, &f))
			return fail(err, std::string("VIDIOC_S_FMT ") + fourcc_text(chosen) + ": " + std::strerror(errno));
		fmt_ = f.fmt.pix; // what the driver took
		if (fmt_.pixelformat != chosen || fmt_.width == 0 || fmt_.height == 0 || fmt_.width > 8192 ||
		    fmt_.height > 8192)
			return fail(err, "the driver answered format " + fourcc_text(fmt_.pixelformat) + " " +
						 std::to_string(fmt_.width) + "x" + std::to_string(fmt_.height) +
						 ", not one this source converts");
		// The rate, if asked and the driver lets us.
		v4l2_streamparm sp{};
		sp.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		if (p_.fps > 0 && !xioctl(fd_, VIDIOC_G_PARM, &sp) && (sp.parm.capture.capability & V4L2_CAP_TIMEPERFRAME)) {
			sp.parm.capture.timeperframe.numerator = 1000;
			sp.parm.capture.timeperframe.denominator = (uint32_t)(p_.fps * 1000 + 0.5);
			(void)xioctl(fd_, VIDIOC_S_PARM, &sp);
		}
		fps_ = 0;
		if (!xioctl(fd_, VIDIOC_G_PARM, &sp) && sp.parm.capture.timeperframe.numerator)
			fps_ = (double)sp.parm.capture.timeperframe.denominator / sp.parm.capture.timeperframe.numerator;
		// Buffers: mmap streaming, four in flight.
		v4l2_requestbuffers rb{};
		rb.count = 4;
		rb.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		rb.memory = V4L2_MEMORY_MMAP;
		if (xioctl(fd_, VIDIOC_REQBUFS, &rb) || rb.count < 2)
			return fail(err, std::string("VIDIOC_REQBUFS (mmap): ") + (rb.count < 2 ? "too few buffers" : std::strerror(errno)));
		bufs_.assign(rb.count, Buf{});
		for (uint32_t i = 0; i < rb.count; i++) {
			v4l2_buffer b{};
			b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
			b.memory = V4L2_MEMORY_MMAP;
			b.index = i;
			if (xioctl(fd_, VIDIOC_QUERYBUF, &b))
				return fail(err, std::string("VIDIOC_QUERYBUF: ") + std::strerror(errno));
			void *m = mmap(nullptr, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, b.m.offset);
			if (m == MAP_FAILED)
				return fail(err, std::string("mmap: ") + std::strerror(errno));
			bufs_[i] = {m, b.length};
			if (xioctl(fd_, VIDIOC_QBUF, &b))
				return fail(err, std::string("VIDIOC_QBUF: ") + std::strerror(errno));
		}
		v4l2_buf_type t = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		if (xioctl(fd_, VIDIOC_STREAMON, &t))
			return fail(err, std::string("VIDIOC_STREAMON: ") + std::strerror(errno));
		return true;
	}

	Read read(Frame &out, int timeout_ms, std::string &err) override
	{
		const uint64_t deadline = mono_us() + (uint64_t)std::max(0, timeout_ms) * 1000u;
		if (fd_ < 0 && !reconnect(deadline))
			return Read::Timeout;
		for (;;) {
			int left_ms = (int)std::max<int64_t>(0, (int64_t)(deadline - mono_us()) / 1000);
			pollfd pfd{fd_, POLLIN, 0};
			int n = poll(&pfd, 1, left_ms);
			if (n < 0 && errno == EINTR)
				continue;
			if (n < 0 || (pfd.revents & (POLLERR | POLLHUP | POLLNVAL))) {
				gone();
				return reconnect(deadline) ? read_after_reconnect(out, deadline, err) : Read::Timeout;
			}
			if (n == 0)
				return Read::Timeout;
			v4l2_buffer b{};
			b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
			b.memory = V4L2_MEMORY_MMAP;
			if (xioctl(fd_, VIDIOC_DQBUF, &b)) {
				if (errno == EAGAIN)
					continue;
				gone(); // ENODEV, EIO: unplugged or the driver died
				return Read::Timeout;
			}
			bool ok = b.index < bufs_.size() && !(b.flags & V4L2_BUF_FLAG_ERROR) && convert(bufs_[b.index].p, b.bytesused, out.bgr);
			uint64_t ts = mono_us();
			if ((b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC &&
			    (b.timestamp.tv_sec || b.timestamp.tv_usec))
				ts = (uint64_t)b.timestamp.tv_sec * 1000000u + (uint64_t)b.timestamp.tv_usec;
			if (xioctl(fd_, VIDIOC_QBUF, &b)) {
				gone();
				return Read::Timeout;
			}
			if (!ok) {
				stats_.dropped++;
				if (mono_us() >= deadline)
					return Read::Timeout;
				continue;
			}
			out.timestamp_us = ts;
			out.seq = ++stats_.frames;
			return Read::Frame;
		}
	}

	int width() const override { return (int)fmt_.width; }
	int height() const override { return (int)fmt_.height; }
	double fps() const override { return fps_; }
	std::string describe() const override
	{
		char b[64];
		std::snprintf(b, sizeof b, "%ux%u %s at %.3g fps", fmt_.width, fmt_.height, fourcc_text(fmt_.pixelformat).c_str(), fps_);
		return "v4l2 " + path_ + " (" + card_ + "): " + b + (fd_ < 0 ? " [gone, reconnecting]" : "");
	}

private:
	struct Buf {
		void *p = nullptr;
		size_t len = 0;
	};

	bool fail(std::string &err, const std::string &what)
	{
		err = "frame source 'v4l2:" + path_ + "': " + what;
		close_device();
		return false;
	}

	void close_device()
	{
		if (fd_ >= 0) {
			v4l2_buf_type t = V4L2_BUF_TYPE_VIDEO_CAPTURE;
			(void)xioctl(fd_, VIDIOC_STREAMOFF, &t);
		}
		for (auto &b : bufs_)
			if (b.p)
				munmap(b.p, b.len);
		bufs_.clear();
		if (fd_ >= 0)
			::close(fd_);
		fd_ = -1;
	}

	void gone()
	{
		close_device();
		stats_.lost++;
		next_try_us_ = mono_us();
	}

	// Try the device again (at most once per reconnect_ms); true when it is back.
	bool reconnect(uint64_t deadline)
	{
		for (;;) {
			uint64_t now = mono_us();
			if (now >= next_try_us_) {
				next_try_us_ = now + (uint64_t)std::max(1, p_.reconnect_ms) * 1000u;
				std::string e;
				if (open_device(e)) {
					stats_.reconnects++;
					return true;
				}
			}
			if (now >= deadline)
				return false;
			sleep_ms((int)std::min<uint64_t>((deadline - now) / 1000 + 1, (next_try_us_ - std::min(next_try_us_, now)) / 1000 + 1));
		}
	}

	Read read_after_reconnect(Frame &out, uint64_t deadline, std::string &err)
	{
		int left_ms = (int)std::max<int64_t>(0, (int64_t)(deadline - mono_us()) / 1000);
		return read(out, left_ms, err);
	}

	// The driver's bytes to BGR; false for a frame that is short or does not decode.
	bool convert(const void *p, size_t n, cv::Mat &bgr)
	{
		const int w = (int)fmt_.width, h = (int)fmt_.height;
		const size_t stride = fmt_.bytesperline;
		auto need = [&](size_t bpp) { return n >= (size_t)(h - 1) * std::max(stride, w * bpp) + w * bpp; };
		void *d = const_cast<void *>(p);
		switch (fmt_.pixelformat) {
		case V4L2_PIX_FMT_BGR24:
			if (!need(3))
				return false;
			cv::Mat(h, w, CV_8UC3, d, std::max(stride, (size_t)w * 3)).copyTo(bgr);
			return true;
		case V4L2_PIX_FMT_RGB24:
			if (!need(3))
				return false;
			cv::cvtColor(cv::Mat(h, w, CV_8UC3, d, std::max(stride, (size_t)w * 3)), bgr, cv::COLOR_RGB2BGR);
			return true;
		case V4L2_PIX_FMT_YUYV:
		case V4L2_PIX_FMT_UYVY:
			if (!need(2) || (w & 1))
				return false;
			cv::cvtColor(cv::Mat(h, w, CV_8UC2, d, std::max(stride, (size_t)w * 2)), bgr,
				     fmt_.pixelformat == V4L2_PIX_FMT_YUYV ? cv::COLOR_YUV2BGR_YUYV : cv::COLOR_YUV2BGR_UYVY);
			return true;
		case V4L2_PIX_FMT_GREY:
			if (!need(1))
				return false;
			cv::cvtColor(cv::Mat(h, w, CV_8UC1, d, std::max(stride, (size_t)w)), bgr, cv::COLOR_GRAY2BGR);
			return true;
		case V4L2_PIX_FMT_MJPEG: {
			if (n < 4)
				return false;
			cv::Mat img = cv::imdecode(cv::Mat(1, (int)n, CV_8UC1, d), cv::IMREAD_COLOR);
			if (img.empty() || img.cols != w || img.rows != h)
				return false;
			bgr = img;
			return true;
		}
		default: return false;
		}
	}

	std::string path_, card_;
	FrameSourceParams p_;
	int fd_ = -1;
	v4l2_pix_format fmt_{};
	double fps_ = 0;
	std::vector<Buf> bufs_;
	uint64_t next_try_us_ = 0;
};

// ---- a video file ------------------------------------------------------------------------------

// Anything that is not 8-bit BGR, as 8-bit BGR; false for what cannot be (empty, odd depths).
bool to_bgr(const cv::Mat &in, cv::Mat &out)
{
	if (in.empty() || in.depth() != CV_8U)
		return false;
	switch (in.channels()) {
	case 3: out = in; return true;
	case 1: cv::cvtColor(in, out, cv::COLOR_GRAY2BGR); return true;
	case 4: cv::cvtColor(in, out, cv::COLOR_BGRA2BGR); return true;
	default: return false;
	}
}

class FileSource : public FrameSource {
public:
	FileSource(std::string path, const FrameSourceParams &p) : path_(std::move(path)), p_(p) {}
	bool open(std::string &err)
	{
		struct stat st;
		if (stat(path_.c_str(), &st)) {
			err = "frame source 'file:" + path_ + "': " + (errno == ENOENT ? "no such file" : std::strerror(errno));
			return false;
		}
		if (!S_ISREG(st.st_mode)) {
			err = "frame source 'file:" + path_ + "': not a regular file";
			return false;
		}
		if (!cap_.open(path_, cv::CAP_FFMPEG) || !cap_.isOpened()) {
			err = "frame source 'file:" + path_ + "': OpenCV's FFmpeg backend cannot read it as a video";
			return false;
		}
		w_ = (int)cap_.get(cv::CAP_PROP_FRAME_WIDTH);
		h_ = (int)cap_.get(cv::CAP_PROP_FRAME_HEIGHT);
		fps_ = cap_.get(cv::CAP_PROP_FPS);
		return true;
	}
	Read read(Frame &out, int, std::string &) override
	{
		for (int tries = 0; tries < 2; tries++) {
			cv::Mat img;
			while (cap_.read(img)) {
				if (!to_bgr(img, out.bgr)) {
					stats_.dropped++;
					continue;
				}
				double ms = cap_.get(cv::CAP_PROP_POS_MSEC);
				out.timestamp_us = ms > 0 ? (uint64_t)(ms * 1000) : (uint64_t)(stats_.frames * (fps_ > 0 ? 1e6 / fps_ : 0));
				out.seq = ++stats_.frames;
				return Read::Frame;
			}
			if (!p_.loop || !stats_.frames)
				return Read::End;
			cap_.set(cv::CAP_PROP_POS_FRAMES, 0);
		}
		return Read::End;
	}
	int width() const override { return w_; }
	int height() const override { return h_; }
	double fps() const override { return fps_; }
	std::string describe() const override
	{
		return "file " + path_ + ": " + std::to_string(w_) + "x" + std::to_string(h_) + " at " + std::to_string(fps_).substr(0, 5) + " fps";
	}

private:
	std::string path_;
	FrameSourceParams p_;
	cv::VideoCapture cap_;
	int w_ = 0, h_ = 0;
	double fps_ = 0;
};

// ---- an image sequence -------------------------------------------------------------------------

class ImagesSource : public FrameSource {
public:
	ImagesSource(std::string pattern, const FrameSourceParams &p) : pattern_(std::move(pattern)), p_(p) {}
	bool open(std::string &err)
	{
		struct stat st;
		std::vector<std::string> patterns;
		if (!stat(pattern_.c_str(), &st) && S_ISDIR(st.st_mode)) {
			for (const char *ext : {"png", "jpg", "jpeg", "bmp", "tif", "tiff", "pgm", "ppm"})
				patterns.push_back(pattern_ + "/*." + ext);
		} else {
			patterns.push_back(pattern_); // the shell's glob(7) patterns: *, ?, [...]
		}
		for (const auto &pat : patterns) {
			glob_t g{};
			if (::glob(pat.c_str(), 0, nullptr, &g) == 0)
				for (size_t i = 0; i < g.gl_pathc; i++)
					files_.push_back(g.gl_pathv[i]);
			globfree(&g);
		}
		std::sort(files_.begin(), files_.end());
		if (files_.empty()) {
			err = "frame source 'images:" + pattern_ + "': no image matches (a folder or a glob such as frames/*.png)";
			return false;
		}
		fps_ = p_.fps > 0 ? p_.fps : 15;
		return true;
	}
	Read read(Frame &out, int, std::string &) override
	{
		for (size_t tried = 0; tried < files_.size(); tried++) {
			if (next_ >= files_.size()) {
				if (!p_.loop)
					return Read::End;
				next_ = 0;
			}
			const size_t k = next_++;
			cv::Mat img = cv::imread(files_[k], cv::IMREAD_COLOR);
			if (!to_bgr(img, out.bgr)) {
				stats_.dropped++; // unreadable or not an image: skipped, counted
				continue;
			}
			if (!w_) {
				w_ = out.bgr.cols;
				h_ = out.bgr.rows;
			}
			out.timestamp_us = (uint64_t)(stats_.frames * 1e6 / fps_);
			out.seq = ++stats_.frames;
			return Read::Frame;
		}
		return Read::End; // none of them reads
	}
	int width() const override { return w_; }
	int height() const override { return h_; }
	double fps() const override { return fps_; }
	std::string describe() const override
	{
		return "images " + pattern_ + ": " + std::to_string(files_.size()) + " files at " + std::to_string(fps_).substr(0, 5) + " fps";
	}

private:
	std::string pattern_;
	FrameSourceParams p_;
	std::vector<std::string> files_;
	size_t next_ = 0;
	int w_ = 0, h_ = 0;
	double fps_ = 15;
};

// ---- the simulator's live frame ring -------------------------------------------------------------

class SimRingSource : public FrameSource {
public:
	explicit SimRingSource(std::string name) : name_(std::move(name)) {}
	~SimRingSource() override
	{
		if (ring_.base)
			db_frame_ring_close(&ring_);
	}
	bool open(std::string &err)
	{
		char e[DB_FRAME_RING_ERR_LEN];
		if (db_frame_ring_open(&ring_, name_.c_str(), e)) {
			err = "frame source 'sim:" + name_ + "': " + e + " (is divebuddy-sim running with a camera?)";
			return false;
		}
		buf_.resize((size_t)ring_.stride * ring_.height);
		return true;
	}
	Read read(Frame &out, int timeout_ms, std::string &err) override
	{
		const uint64_t deadline = mono_us() + (uint64_t)std::max(0, timeout_ms) * 1000u;
		for (;;) {
			db_frame_info info{};
			int rc = db_frame_ring_read(&ring_, 0, buf_.data(), buf_.size(), &info);
			if (rc == 0 && info.frame != last_frame_) {
				last_frame_ = info.frame;
				cv::Mat(ring_.height, ring_.width, CV_8UC3, buf_.data(), ring_.stride).copyTo(out.bgr);
				out.timestamp_us = info.t_us;
				out.seq = ++stats_.frames;
				return Read::Frame;
			}
			if (rc == -ESTALE)
				stats_.dropped++;
			else if (rc && rc != -EAGAIN) {
				err = "frame source 'sim:" + name_ + "': the ring is broken (" + std::strerror(-rc) + ")";
				return Read::Error;
			}
			if (mono_us() >= deadline)
				return Read::Timeout;
			sleep_ms(2);
		}
	}
	int width() const override { return (int)ring_.width; }
	int height() const override { return (int)ring_.height; }
	double fps() const override { return 0; }
	std::string describe() const override
	{
		return "sim " + name_ + ": " + std::to_string(ring_.width) + "x" + std::to_string(ring_.height);
	}

private:
	std::string name_;
	db_frame_ring ring_ DB_FRAME_RING_CLOSED;
	std::vector<uint8_t> buf_;
	uint64_t last_frame_ = 0;
};

} // namespace

std::unique_ptr<FrameSource> frame_source_open(const std::string &spec, const FrameSourceParams &p, std::string &err)
{
	size_t colon = spec.find(':');
	std::string kind = colon == std::string::npos ? "" : spec.substr(0, colon), rest = colon == std::string::npos ? "" : spec.substr(colon + 1);
	if (rest.empty() || (kind != "v4l2" && kind != "file" && kind != "images" && kind != "sim")) {
		err = "frame source '" + spec + "': expected v4l2:/dev/videoN, file:VIDEO, images:GLOB|FOLDER or sim:/RING";
		return nullptr;
	}
	if (kind == "v4l2") {
		auto s = std::make_unique<V4l2Source>(rest, p);
		return s->open_device(err) ? std::move(s) : nullptr;
	}
	if (kind == "file") {
		auto s = std::make_unique<FileSource>(rest, p);
		return s->open(err) ? std::move(s) : nullptr;
	}
	if (kind == "images") {
		auto s = std::make_unique<ImagesSource>(rest, p);
		return s->open(err) ? std::move(s) : nullptr;
	}
	auto s = std::make_unique<SimRingSource>(rest);
	return s->open(err) ? std::move(s) : nullptr;
}

} // namespace db::vision
