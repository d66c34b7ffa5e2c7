// SPDX-License-Identifier: Apache-2.0
//
// Tracker evaluation (vision/eval.h): frame sources, the tracking loop, the CSV, the scores and
// the report's tables and cairo figures.
#include "eval.h"

#include <algorithm>
#include <cairo/cairo.h>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <dirent.h>
#include <fstream>
#include <map>
#include <sstream>
#include <sys/stat.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

namespace db::vision {

namespace {

std::string lower(std::string s)
{
	for (char &c : s)
		c = (char)std::tolower((unsigned char)c);
	return s;
}

bool is_image_name(const std::string &name)
{
	const size_t dot = name.rfind('.');
	if (dot == std::string::npos || dot == 0)
		return false;
	static const char *const ext[] = {"png", "jpg", "jpeg", "bmp", "tif", "tiff",
					  "ppm", "pgm", "pnm", "webp"};
	const std::string e = lower(name.substr(dot + 1));
	for (const char *x : ext)
		if (e == x)
			return true;
	return false;
}

// Any decoded image as 8-bit BGR; false when it cannot be.
bool to_bgr8(const cv::Mat &in, cv::Mat &out)
{
	if (in.empty() || in.dims != 2)
		return false;
	cv::Mat m = in;
	if (m.depth() != CV_8U) {
		const double scale = m.depth() == CV_16U ? 1.0 / 257 : m.depth() == CV_16S ? 1.0 / 128
				     : (m.depth() == CV_32F || m.depth() == CV_64F) ? 255.0 : 1.0;
		m.convertTo(m, CV_8U, scale);
	}
	switch (m.channels()) {
	case 1:
		cv::cvtColor(m, out, cv::COLOR_GRAY2BGR);
		return true;
	case 3:
		out = m;
		return true;
	case 4:
		cv::cvtColor(m, out, cv::COLOR_BGRA2BGR);
		return true;
	default:
		return false;
	}
}

// The size a PNG, JPEG or BMP file says it has, read from its header (no decoding), so a huge
// image is refused before OpenCV allocates it.  false for other formats or a short header.
bool header_size(const std::string &path, long &w, long &h)
{
	std::FILE *f = std::fopen(path.c_str(), "rb");
	if (!f)
		return false;
	unsigned char b[32];
	const size_t n = std::fread(b, 1, sizeof b, f);
	bool ok = false;
	auto be32 = [](const unsigned char *p) { return (long)p[0] << 24 | (long)p[1] << 16 | (long)p[2] << 8 | p[3]; };
	if (n >= 24 && !std::memcmp(b, "\x89PNG", 4)) {
		w = be32(b + 16), h = be32(b + 20);
		ok = true;
	} else if (n >= 26 && b[0] == 'B' && b[1] == 'M') {
		w = std::labs((long)(int32_t)(b[18] | b[19] << 8 | b[20] << 16 | (uint32_t)b[21] << 24));
		h = std::labs((long)(int32_t)(b[22] | b[23] << 8 | b[24] << 16 | (uint32_t)b[25] << 24));
		ok = true;
	} else if (n >= 4 && b[0] == 0xff && b[1] == 0xd8) {
		// walk the JPEG markers to the first start-of-frame
		std::fseek(f, 2, SEEK_SET);
		for (int guard = 0; guard < 1000; guard++) {
			unsigned char m[9];
			if (std::fread(m, 1, 4, f) != 4 || m[0] != 0xff)
				break;
			const long len = m[2] << 8 | m[3];
			if (m[1] >= 0xc0 && m[1] <= 0xcf && m[1] != 0xc4 && m[1] != 0xc8 && m[1] != 0xcc) {
				if (std::fread(m, 1, 5, f) == 5) {
					h = m[1] << 8 | m[2], w = m[3] << 8 | m[4];
					ok = true;
				}
				break;
			}
			if (len < 2 || std::fseek(f, len - 2, SEEK_CUR) != 0)
				break;
		}
	}
	std::fclose(f);
	return ok;
}

bool is_dir(const std::string &p)
{
	struct stat st;
	return stat(p.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

} // namespace

// ---- natural sort ---------------------------------------------------------------------------

bool eval_natural_less(const std::string &a, const std::string &b)
{
	size_t i = 0, j = 0;
	while (i < a.size() && j < b.size()) {
		const unsigned char ca = (unsigned char)a[i], cb = (unsigned char)b[j];
		if (std::isdigit(ca) && std::isdigit(cb)) {
			size_t ie = i, je = j;
			while (ie < a.size() && std::isdigit((unsigned char)a[ie]))
				ie++;
			while (je < b.size() && std::isdigit((unsigned char)b[je]))
				je++;
			// compare as numbers of any length: strip leading zeros, then length, then digits
			size_t ia = i, jb = j;
			while (ia + 1 < ie && a[ia] == '0')
				ia++;
			while (jb + 1 < je && b[jb] == '0')
				jb++;
			if (ie - ia != je - jb)
				return ie - ia < je - jb;
			const int c = a.compare(ia, ie - ia, b, jb, je - jb);
			if (c != 0)
				return c < 0;
			i = ie;
			j = je;
			continue;
		}
		const int la = std::tolower(ca), lb = std::tolower(cb);
		if (la != lb)
			return la < lb;
		i++;
		j++;
	}
	if ((a.size() - i) != (b.size() - j))
		return a.size() - i < b.size() - j;
	return a < b;
}

int eval_list_images(const std::string &dir, std::vector<std::string> &out, std::string &err)
{
	DIR *d = opendir(dir.c_str());
	if (!d) {
		err = dir + ": cannot read the folder (" + std::strerror(errno) + ")";
		return -ENOENT;
	}
	std::vector<std::string> names;
	while (dirent *e = readdir(d)) {
		const std::string n = e->d_name;
		if (n[0] != '.' && is_image_name(n))
			names.push_back(n);
	}
	closedir(d);
	if (names.empty()) {
		err = dir + ": no images in the folder (png, jpg, jpeg, bmp, tif, tiff, ppm, pgm, pnm, webp)";
		return -ENODATA;
	}
	std::sort(names.begin(), names.end(), eval_natural_less);
	out.clear();
	const std::string pre = dir.empty() || dir.back() == '/' ? dir : dir + "/";
	for (const std::string &n : names)
		out.push_back(pre + n);
	return 0;
}

// ---- source ---------------------------------------------------------------------------------

struct EvalSource::Impl {
	bool folder = false;
	std::vector<std::string> files;
	size_t next = 0;
	cv::VideoCapture cap;
	std::string path;
	double fps = 0;
	long count = 0;
	cv::Mat first; // the video's first frame, read by open() to prove it decodes
	bool have_first = false;
	long bad_in_row = 0;
};

EvalSource::EvalSource() : impl_(std::make_unique<Impl>()) {}
EvalSource::~EvalSource() = default;

int EvalSource::open(const std::string &path, std::string &err)
{
	impl_ = std::make_unique<Impl>();
	Impl &m = *impl_;
	m.path = path;
	if (is_dir(path)) {
		m.folder = true;
		const int rc = eval_list_images(path, m.files, err);
		m.count = (long)m.files.size();
		return rc == -ENODATA ? -EINVAL : rc;
	}
	struct stat st;
	if (stat(path.c_str(), &st) != 0) {
		err = path + ": no such file or folder";
		return -ENOENT;
	}
	if (!S_ISREG(st.st_mode) || st.st_size == 0) {
		err = path + ": not a video (" + (S_ISREG(st.st_mode) ? "empty file" : "not a regular file") + ")";
		return -EINVAL;
	}
	try {
		// FFmpeg (everything common), then OpenCV's own MJPEG reader; not CAP_ANY, whose
		// image-sequence backend takes "bad.avi" for a pattern and whose GStreamer backend
		// prints pipeline warnings for every file it cannot play
		if (!m.cap.open(path, cv::CAP_FFMPEG) && !m.cap.open(path, cv::CAP_OPENCV_MJPEG)) {
			err = path + ": OpenCV's videoio cannot open it as a video";
			return -EINVAL;
		}
		m.fps = m.cap.get(cv::CAP_PROP_FPS);
		if (!(m.fps > 0 && m.fps < 1000))
			m.fps = 0;
		const double n = m.cap.get(cv::CAP_PROP_FRAME_COUNT);
		m.count = n > 0 && n < 1e9 ? (long)n : 0;
		const double w = m.cap.get(cv::CAP_PROP_FRAME_WIDTH), h = m.cap.get(cv::CAP_PROP_FRAME_HEIGHT);
		if (w * h > (double)kEvalMaxPixels) {
			err = path + ": frames of " + std::to_string((long)w) + "x" + std::to_string((long)h) +
			      " are larger than the evaluation handles (" + std::to_string(kEvalMaxPixels) + " pixels)";
			return -EINVAL;
		}
		cv::Mat f;
		if (!m.cap.read(f) || f.empty()) {
			err = path + ": no frame could be decoded (corrupt or not a video)";
			return -EINVAL;
		}
		m.first = f;
		m.have_first = true;
	} catch (const cv::Exception &e) {
		err = path + ": OpenCV: " + e.what();
		return -EINVAL;
	}
	return 0;
}

bool EvalSource::next(cv::Mat &bgr, std::string &warning)
{
	Impl &m = *impl_;
	warning.clear();
	bgr.release();
	if (m.folder) {
		if (m.next >= m.files.size())
			return false;
		const std::string &f = m.files[m.next++];
		cv::Mat img;
		long w = 0, h = 0;
		if (header_size(f, w, h) && (double)w * (double)h > (double)kEvalMaxPixels) {
			warning = f + ": " + std::to_string(w) + "x" + std::to_string(h) + " is larger than " +
				  std::to_string(kEvalMaxPixels) + " pixels, frame skipped";
			return true;
		}
		try {
			img = cv::imread(f, cv::IMREAD_UNCHANGED);
		} catch (const cv::Exception &e) {
			warning = f + ": " + e.what();
			return true;
		}
		if (!to_bgr8(img, bgr)) {
			bgr.release();
			warning = f + ": cannot decode the image, frame skipped";
		}
		return true;
	}
	if (m.have_first) {
		m.have_first = false;
		return to_bgr8(m.first, bgr) || true;
	}
	if (!m.cap.isOpened())
		return false;
	try {
		cv::Mat f;
		if (!m.cap.read(f) || f.empty())
			return false;
		if (!to_bgr8(f, bgr))
			warning = m.path + ": a frame in an unsupported format, skipped";
	} catch (const cv::Exception &e) {
		warning = m.path + ": OpenCV: " + e.what() + " (stopping here)";
		m.cap.release();
		return false;
	}
	return true;
}

double EvalSource::fps() const { return impl_->fps; }
bool EvalSource::is_folder() const { return impl_->folder; }
long EvalSource::frames_hint() const { return impl_->count; }

// ---- tracking -------------------------------------------------------------------------------

double eval_default_init_scale(const std::string &tracker)
{
	if (tracker == "csrt" || tracker == "kcf" || tracker == "fourier")
		return 1.0;
	return 0.5; // tunable: the colour trackers learn from the middle of the box
}

namespace {

cv::Rect scaled_box(const cv::Rect2d &b, double s, cv::Size frame)
{
	const double cx = b.x + 0.5 * b.width, cy = b.y + 0.5 * b.height;
	const double w = b.width * s, h = b.height * s;
	cv::Rect r((int)std::lround(cx - 0.5 * w), (int)std::lround(cy - 0.5 * h),
		   std::max(1, (int)std::lround(w)), std::max(1, (int)std::lround(h)));
	return r & cv::Rect(0, 0, frame.width, frame.height);
}

std::string box_text(const cv::Rect &r)
{
	return std::to_string(r.x) + "," + std::to_string(r.y) + "," + std::to_string(r.width) + "," +
	       std::to_string(r.height);
}

} // namespace

int eval_track(const EvalTrackParams &p, std::vector<EvalRow> &rows, double &fps_out,
	       cv::Size &size_out, std::vector<std::string> &warnings, std::string &err)
{
	rows.clear();
	std::string object = p.object;
	if (!p.have_init) {
		if (!p.truth) {
			err = "no --init box and no --truth to take it from";
			return -EINVAL;
		}
		if (object.empty()) {
			const std::vector<std::string> names = p.truth->object_names();
			object = names.empty() ? "" : names[0];
		}
		bool any = false;
		for (const TruthFrame &f : p.truth->frames) {
			const TruthObject *o = f.find(object);
			any = any || (o && o->visible);
		}
		if (!any) {
			err = "the ground truth has no frame where '" + object + "' is visible";
			return -EINVAL;
		}
	}
	if (!p.model.empty()) {
		// A bad model file is reported before the input is read (the rate comes from there).
		TrackerOptions check;
		check.model = p.model;
		if (!tracker_create(p.tracker, check, err))
			return -EINVAL;
	}
	EvalSource src;
	int rc = src.open(p.input, err);
	if (rc)
		return rc;
	double fps = p.fps > 0 ? p.fps : src.fps();
	if (!(fps > 0) && p.truth && p.truth->fps > 0)
		fps = p.truth->fps;
	fps_out = fps;
	TrackerOptions topt;
	topt.fps = fps > 0 ? fps : 0;
	topt.model = p.model;
	std::unique_ptr<Tracker> tr = tracker_create(p.tracker, topt, err);
	if (!tr)
		return -EINVAL;
	const double scale = p.init_scale > 0 ? p.init_scale : (p.have_init ? 1.0 : eval_default_init_scale(p.tracker));
	bool started = false;
	int init_failures = 0;
	std::string last_init_err;
	cv::Mat bgr;
	std::string warn;
	uint64_t n = 0;
	size_out = cv::Size();
	while (src.next(bgr, warn)) {
		n++;
		if (!warn.empty() && warnings.size() < 50)
			warnings.push_back(warn);
		EvalRow row;
		row.frame = n;
		row.t_s = fps > 0 ? (double)(n - 1) / fps : 0;
		if (!bgr.empty() && size_out.area() == 0)
			size_out = bgr.size();
		if (!bgr.empty() && !started) {
			cv::Rect box;
			bool want = false;
			if (p.have_init) {
				if (n >= p.init_frame) {
					box = scaled_box(cv::Rect2d(p.init_box), scale, bgr.size());
					if (box != p.init_box && scale == 1.0) {
						err = "--init " + box_text(p.init_box) + " is not inside the " +
						      std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) + " frame";
						return -EINVAL;
					}
					want = true;
				}
			} else if (const TruthFrame *tf = p.truth->at(n)) {
				const TruthObject *o = tf->find(object);
				if (o && o->visible && o->box.width >= p.min_init_px && o->box.height >= p.min_init_px) {
					box = scaled_box(o->box, scale, bgr.size());
					want = box.width > 0 && box.height > 0;
				}
			}
			if (want) {
				const auto t0 = std::chrono::steady_clock::now();
				std::string ie;
				const bool ok = tr->init(bgr, box, ie);
				row.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
				if (ok) {
					started = true;
					row.found = true;
					row.box = cv::Rect2f(box);
					row.centre = cv::Point2f(box.x + 0.5f * box.width, box.y + 0.5f * box.height);
					row.confidence = 1;
				} else if (p.have_init) {
					err = p.tracker + ": init on " + box_text(box) + " of frame " + std::to_string(n) + " failed: " + ie;
					return -EINVAL;
				} else {
					// try again on the next frames: a truth box may be too small or dark
					init_failures++;
					last_init_err = ie;
				}
			}
		} else if (!bgr.empty() && started) {
			const auto t0 = std::chrono::steady_clock::now();
			const TrackResult r = tr->track(bgr);
			row.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
			row.found = r.found;
			row.box = r.box;
			row.centre = r.centre;
			row.confidence = std::isfinite(r.confidence) ? r.confidence : 0;
		}
		rows.push_back(row);
		if (p.max_frames > 0 && (long)n >= p.max_frames)
			break;
	}
	if (rows.empty()) {
		err = p.input + ": no frames";
		return -EINVAL;
	}
	if (init_failures)
		warnings.push_back(p.tracker + ": init failed on " + std::to_string(init_failures) +
				   " frame(s)" + (started ? " before it succeeded" : ", never started") + ": " + last_init_err);
	return 0;
}

// ---- CSV ------------------------------------------------------------------------------------

const char kEvalCsvHeader[] = "frame,t_s,found,cx,cy,x,y,w,h,confidence,ms";

int eval_write_csv(const std::string &path, const std::vector<EvalRow> &rows,
		   const std::string &tracker, const std::string &input, double fps,
		   cv::Size size, std::string &err)
{
	std::FILE *f = path == "-" ? stdout : std::fopen(path.c_str(), "w");
	if (!f) {
		err = path + ": cannot create the CSV (" + std::strerror(errno) + ")";
		return -EIO;
	}
	std::string in = input;
	for (char &c : in)
		if (c == '\n' || c == ' ')
			c = '_';
	std::fprintf(f, "# divebuddy-eval track tracker=%s input=%s fps=%.6g width=%d height=%d\n",
		     tracker.c_str(), in.c_str(), fps, size.width, size.height);
	std::fprintf(f, "%s\n", kEvalCsvHeader);
	for (const EvalRow &r : rows)
		std::fprintf(f, "%llu,%.4f,%d,%.2f,%.2f,%.2f,%.2f,%.2f,%.2f,%.4f,%.3f\n",
			     (unsigned long long)r.frame, r.t_s, r.found ? 1 : 0, r.centre.x, r.centre.y,
			     r.box.x, r.box.y, r.box.width, r.box.height, r.confidence, r.ms);
	const bool bad = std::ferror(f);
	if (f != stdout && std::fclose(f) != 0)
		return err = path + ": write failed", -EIO;
	if (bad)
		return err = path + ": write failed", -EIO;
	return 0;
}

int eval_read_csv(const std::string &path, std::vector<EvalRow> &rows, std::string &tracker,
		  double &fps, cv::Size &size, std::string &err)
{
	std::ifstream in(path);
	if (!in) {
		err = path + ": cannot open the CSV";
		return -ENOENT;
	}
	rows.clear();
	tracker.clear();
	fps = 0;
	size = cv::Size();
	std::string line;
	int n = 0;
	while (std::getline(in, line)) {
		n++;
		if (!line.empty() && line.back() == '\r')
			line.pop_back();
		if (line.empty())
			continue;
		if (line[0] == '#') {
			std::istringstream ls(line.substr(1));
			std::string kv;
			while (ls >> kv) {
				const size_t eq = kv.find('=');
				if (eq == std::string::npos)
					continue;
				const std::string k = kv.substr(0, eq), v = kv.substr(eq + 1);
				if (k == "tracker")
					tracker = v;
				else if (k == "fps")
					fps = std::atof(v.c_str());
				else if (k == "width")
					size.width = std::atoi(v.c_str());
				else if (k == "height")
					size.height = std::atoi(v.c_str());
			}
			continue;
		}
		if (line.rfind("frame,", 0) == 0)
			continue;
		double v[11];
		int k = 0;
		const char *s = line.c_str();
		while (k < 11) {
			char *end;
			v[k] = std::strtod(s, &end);
			if (end == s || !std::isfinite(v[k]))
				break;
			k++;
			s = end;
			if (*s == ',')
				s++;
			else
				break;
		}
		if (k < 11 || *s) {
			err = path + ":" + std::to_string(n) + ": expected 11 numbers " + kEvalCsvHeader;
			return -EINVAL;
		}
		if (v[0] < 1 || v[0] != std::floor(v[0]) || (v[2] != 0 && v[2] != 1)) {
			err = path + ":" + std::to_string(n) + ": frame must count from 1 and found be 0 or 1";
			return -EINVAL;
		}
		EvalRow r;
		r.frame = (uint64_t)v[0];
		r.t_s = v[1];
		r.found = v[2] == 1;
		r.centre = cv::Point2f((float)v[3], (float)v[4]);
		r.box = cv::Rect2f((float)v[5], (float)v[6], (float)v[7], (float)v[8]);
		r.confidence = v[9];
		r.ms = v[10];
		rows.push_back(r);
	}
	if (rows.empty()) {
		err = path + ": no rows (expected the header " + std::string(kEvalCsvHeader) + " and one line per frame)";
		return -EINVAL;
	}
	return 0;
}

// ---- scoring --------------------------------------------------------------------------------

double eval_iou(const cv::Rect2d &a, const cv::Rect2d &b)
{
	if (a.width <= 0 || a.height <= 0 || b.width <= 0 || b.height <= 0)
		return 0;
	const double i = (a & b).area();
	const double u = a.area() + b.area() - i;
	return u > 0 ? i / u : 0;
}

int eval_score(const std::vector<EvalRow> &rows, const TruthSequence &truth,
	       const std::string &object_in, int width, EvalScore &out, std::string &err,
	       double accuracy_frac)
{
	EvalScore s;
	s.object = object_in;
	if (s.object.empty()) {
		const std::vector<std::string> names = truth.object_names();
		s.object = names.empty() ? "" : names[0];
	}
	{
		const std::vector<std::string> names = truth.object_names();
		if (std::find(names.begin(), names.end(), s.object) == names.end()) {
			std::string all;
			for (const std::string &nm : names)
				all += (all.empty() ? "" : ", ") + nm;
			err = "no object '" + s.object + "' in the ground truth (it has: " + all + ")";
			return -EINVAL;
		}
	}
	s.width = width > 0 ? width : truth.width;
	if (s.width <= 0) {
		err = "the frame width is unknown (the truth file does not give it): give the CSV from "
		      "divebuddy-eval track, or --width";
		return -EINVAL;
	}
	s.accuracy_frac = accuracy_frac;
	const double thr = accuracy_frac * s.width;
	double iou_sum = 0, err_sum = 0, ms_sum = 0;
	long timed = 0; // rows in which the tracker ran (init or track): what fps counts
	long err_n = 0;
	s.centre_error_px.assign(rows.size(), -1);
	for (size_t i = 0; i < rows.size(); i++) {
		const EvalRow &r = rows[i];
		ms_sum += r.ms;
		timed += r.ms > 0;
		const TruthFrame *tf = truth.at(r.frame);
		if (!tf)
			continue;
		s.frames++;
		const TruthObject *o = tf->find(s.object);
		const bool vis = o && o->visible && o->box.width > 0 && o->box.height > 0;
		double e = 1e30, iou = 0;
		if (vis && r.found) {
			const double cx = o->box.x + 0.5 * o->box.width, cy = o->box.y + 0.5 * o->box.height;
			e = std::hypot(r.centre.x - cx, r.centre.y - cy);
			iou = eval_iou(cv::Rect2d(r.box), o->box);
			s.centre_error_px[i] = e;
			err_sum += e;
			err_n++;
		}
		if (vis) {
			s.visible++;
			iou_sum += iou;
			if (!r.found)
				s.lost++;
			else if (e < thr)
				s.correct++;
		}
		if (r.found && (!vis || (iou <= 0 && e >= thr)))
			s.false_positives++;
	}
	s.accuracy = s.visible ? (double)s.correct / s.visible : 0;
	s.mean_iou = s.visible ? iou_sum / s.visible : 0;
	s.false_positive_rate = s.frames ? (double)s.false_positives / s.frames : 0;
	s.mean_centre_error_px = err_n ? err_sum / err_n : -1;
	s.fps = ms_sum > 0 ? timed / (ms_sum / 1000) : 0;
	out = s;
	return 0;
}

namespace {

std::string json_str(const std::string &s)
{
	std::string o = "\"";
	for (char c : s) {
		if (c == '"' || c == '\\')
			o += '\\', o += c;
		else if ((unsigned char)c < 0x20)
			o += ' ';
		else
			o += c;
	}
	return o + "\"";
}

std::string num(double v, int prec = 4)
{
	if (!std::isfinite(v))
		return "null";
	char b[64];
	std::snprintf(b, sizeof b, "%.*f", prec, v);
	return b;
}

} // namespace

std::string eval_score_json(const EvalScore &s)
{
	std::string o = "{";
	o += "\"tracker\":" + json_str(s.tracker) + ",\"sequence\":" + json_str(s.sequence) +
	     ",\"object\":" + json_str(s.object);
	o += ",\"frames\":" + std::to_string(s.frames) + ",\"visible\":" + std::to_string(s.visible) +
	     ",\"correct\":" + std::to_string(s.correct) + ",\"lost\":" + std::to_string(s.lost) +
	     ",\"false_positives\":" + std::to_string(s.false_positives);
	o += ",\"accuracy\":" + num(s.accuracy) + ",\"mean_iou\":" + num(s.mean_iou) +
	     ",\"false_positive_rate\":" + num(s.false_positive_rate) +
	     ",\"mean_centre_error_px\":" + num(s.mean_centre_error_px, 2) + ",\"fps\":" + num(s.fps, 1) +
	     ",\"accuracy_frac\":" + num(s.accuracy_frac, 3) + ",\"width\":" + std::to_string(s.width);
	return o + "}";
}

// ---- report ---------------------------------------------------------------------------------

namespace {

struct Rgb {
	double r, g, b;
};
// Okabe-Ito, as vision/study_plots.cpp
const Rgb kPalette[] = {{0.00, 0.45, 0.70}, {0.90, 0.62, 0.00}, {0.00, 0.62, 0.45},
			{0.84, 0.37, 0.00}, {0.34, 0.71, 0.91}, {0.80, 0.47, 0.65},
			{0.55, 0.55, 0.55}, {0.94, 0.89, 0.26}};
constexpr int kW = 900, kH = 480; // px

void text(cairo_t *cr, double x, double y, const std::string &s, double align = 0, double size = 12)
{
	cairo_set_font_size(cr, size);
	cairo_text_extents_t e;
	cairo_text_extents(cr, s.c_str(), &e);
	cairo_move_to(cr, x - align * e.x_advance, y);
	cairo_show_text(cr, s.c_str());
}

cairo_t *begin(cairo_surface_t *&sf)
{
	sf = cairo_image_surface_create(CAIRO_FORMAT_RGB24, kW, kH);
	cairo_t *cr = cairo_create(sf);
	cairo_set_source_rgb(cr, 1, 1, 1);
	cairo_paint(cr);
	cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
	cairo_set_line_width(cr, 1);
	return cr;
}

int finish(cairo_t *cr, cairo_surface_t *sf, const std::string &path, std::string &err)
{
	cairo_destroy(cr);
	const cairo_status_t st = cairo_surface_write_to_png(sf, path.c_str());
	cairo_surface_destroy(sf);
	if (st != CAIRO_STATUS_SUCCESS) {
		err = path + ": cannot write the PNG";
		return -EIO;
	}
	return 0;
}

// Axes box [x0, x1] x [y0, y1] with y ticks from 0 to ymax.
void y_axis(cairo_t *cr, double x0, double y0, double x1, double y1, double ymax, double step,
	    const std::string &label)
{
	cairo_set_source_rgb(cr, 0.85, 0.85, 0.85);
	for (double v = 0; v <= ymax + 1e-9; v += step) {
		const double y = y1 - (y1 - y0) * v / ymax;
		cairo_move_to(cr, x0, y);
		cairo_line_to(cr, x1, y);
		cairo_stroke(cr);
		cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
		char b[32];
		std::snprintf(b, sizeof b, step < 1 ? "%.1f" : "%.0f", v);
		text(cr, x0 - 6, y + 4, b, 1, 11);
		cairo_set_source_rgb(cr, 0.85, 0.85, 0.85);
	}
	cairo_set_source_rgb(cr, 0, 0, 0);
	cairo_rectangle(cr, x0, y0, x1 - x0, y1 - y0);
	cairo_stroke(cr);
	cairo_save(cr);
	cairo_move_to(cr, 16, (y0 + y1) / 2 + 60);
	cairo_rotate(cr, -M_PI / 2);
	cairo_set_font_size(cr, 12);
	cairo_show_text(cr, label.c_str());
	cairo_restore(cr);
}

// Grouped bars: one group per sequence, one bar per tracker (thesis Fig. 9.4's layout).
int bar_chart(const std::vector<std::string> &seqs, const std::vector<std::string> &trackers,
	      const std::map<std::pair<std::string, std::string>, double> &v, double ymax,
	      const std::string &title, const std::string &ylabel, const std::string &path,
	      std::string &err)
{
	cairo_surface_t *sf;
	cairo_t *cr = begin(sf);
	const double x0 = 60, x1 = kW - 150, y0 = 40, y1 = kH - 70;
	cairo_set_source_rgb(cr, 0, 0, 0);
	text(cr, kW / 2.0, 24, title, 0.5, 15);
	y_axis(cr, x0, y0, x1, y1, ymax, ymax / 5, ylabel);
	const double gw = (x1 - x0) / std::max<size_t>(1, seqs.size());
	const double bw = gw * 0.8 / std::max<size_t>(1, trackers.size());
	for (size_t i = 0; i < seqs.size(); i++) {
		for (size_t k = 0; k < trackers.size(); k++) {
			auto it = v.find({trackers[k], seqs[i]});
			if (it == v.end())
				continue;
			const double h = (y1 - y0) * std::min(1.0, std::max(0.0, it->second / ymax));
			const Rgb c = kPalette[k % 8];
			cairo_set_source_rgb(cr, c.r, c.g, c.b);
			cairo_rectangle(cr, x0 + i * gw + 0.1 * gw + k * bw, y1 - h, bw * 0.9, h);
			cairo_fill(cr);
		}
		cairo_set_source_rgb(cr, 0, 0, 0);
		cairo_save(cr);
		cairo_move_to(cr, x0 + (i + 0.5) * gw - 4, y1 + 12);
		cairo_rotate(cr, M_PI / 10);
		cairo_set_font_size(cr, 11);
		cairo_show_text(cr, seqs[i].c_str());
		cairo_restore(cr);
	}
	for (size_t k = 0; k < trackers.size(); k++) {
		const Rgb c = kPalette[k % 8];
		cairo_set_source_rgb(cr, c.r, c.g, c.b);
		cairo_rectangle(cr, x1 + 20, y0 + 10 + 20 * k, 14, 12);
		cairo_fill(cr);
		cairo_set_source_rgb(cr, 0, 0, 0);
		text(cr, x1 + 40, y0 + 21 + 20 * k, trackers[k]);
	}
	return finish(cr, sf, path, err);
}

// Per-frame centre error of every tracker over one sequence, capped, with the 10 % threshold.
int error_plot(const std::string &seq, const std::vector<const EvalScore *> &runs,
	       const std::vector<std::string> &trackers, const std::string &path, std::string &err)
{
	cairo_surface_t *sf;
	cairo_t *cr = begin(sf);
	const double x0 = 60, x1 = kW - 150, y0 = 40, y1 = kH - 60;
	size_t n = 1;
	int width = 0;
	double thr = 0;
	for (const EvalScore *s : runs) {
		n = std::max(n, s->centre_error_px.size());
		width = s->width;
		thr = s->accuracy_frac * s->width;
	}
	const double ymax = std::max(50.0, 0.3 * width); // px, errors above are drawn at the top
	cairo_set_source_rgb(cr, 0, 0, 0);
	text(cr, kW / 2.0, 24, "Centre error per frame: " + seq + " (gaps: not found or not in view)", 0.5, 15);
	y_axis(cr, x0, y0, x1, y1, ymax, ymax / 6 >= 10 ? std::round(ymax / 6 / 10) * 10 : ymax / 6, "centre error, px");
	cairo_set_source_rgb(cr, 0, 0, 0);
	const size_t tick = n >= 100 ? n / 100 * 10 : 10; // about ten frame ticks
	for (size_t f = 0; f <= n; f += tick) {
		const double x = x0 + (x1 - x0) * f / n;
		text(cr, x, y1 + 16, std::to_string(f), 0.5, 11);
	}
	text(cr, (x0 + x1) / 2, y1 + 36, "frame", 0.5, 12);
	// the threshold
	const double ty = y1 - (y1 - y0) * std::min(1.0, thr / ymax);
	cairo_set_source_rgb(cr, 0.3, 0.3, 0.3);
	const double dash[] = {5, 4};
	cairo_set_dash(cr, dash, 2, 0);
	cairo_move_to(cr, x0, ty);
	cairo_line_to(cr, x1, ty);
	cairo_stroke(cr);
	cairo_set_dash(cr, nullptr, 0, 0);
	text(cr, x1 - 4, ty - 4, "10 % of width", 1, 10);
	for (size_t k = 0; k < runs.size(); k++) {
		const EvalScore &s = *runs[k];
		const size_t ti = std::find(trackers.begin(), trackers.end(), s.tracker) - trackers.begin();
		const Rgb c = kPalette[ti % 8];
		cairo_set_source_rgb(cr, c.r, c.g, c.b);
		cairo_set_line_width(cr, 1.5);
		bool pen = false;
		for (size_t f = 0; f < s.centre_error_px.size(); f++) {
			const double e = s.centre_error_px[f];
			if (e < 0) {
				if (pen)
					cairo_stroke(cr);
				pen = false;
				continue;
			}
			const double x = x0 + (x1 - x0) * (f + 0.5) / n;
			const double y = y1 - (y1 - y0) * std::min(1.0, e / ymax);
			if (!pen)
				cairo_move_to(cr, x, y);
			else
				cairo_line_to(cr, x, y);
			pen = true;
		}
		if (pen)
			cairo_stroke(cr);
		cairo_set_line_width(cr, 1);
		cairo_rectangle(cr, x1 + 20, y0 + 10 + 20 * k, 14, 12);
		cairo_fill(cr);
		cairo_set_source_rgb(cr, 0, 0, 0);
		text(cr, x1 + 40, y0 + 21 + 20 * k, s.tracker);
	}
	return finish(cr, sf, path, err);
}

} // namespace

int eval_report(const std::vector<EvalScore> &scores,
		const std::vector<std::pair<std::string, std::string>> &descriptions,
		const std::string &out_dir, std::string &err)
{
	std::vector<std::string> seqs, trackers;
	for (const EvalScore &s : scores) {
		if (std::find(seqs.begin(), seqs.end(), s.sequence) == seqs.end())
			seqs.push_back(s.sequence);
		if (std::find(trackers.begin(), trackers.end(), s.tracker) == trackers.end())
			trackers.push_back(s.tracker);
	}
	std::map<std::pair<std::string, std::string>, const EvalScore *> by;
	for (const EvalScore &s : scores)
		by[{s.tracker, s.sequence}] = &s;

	const std::string jl = out_dir + "/results.jsonl";
	std::FILE *f = std::fopen(jl.c_str(), "w");
	if (!f)
		return err = jl + ": cannot create", -EIO;
	for (const EvalScore &s : scores) {
		const std::string k = s.tracker + "." + s.sequence;
		std::fprintf(f, "{\"name\":\"tracker.accuracy.%s\",\"value\":%s,\"unit\":\"fraction\"}\n", k.c_str(), num(s.accuracy).c_str());
		std::fprintf(f, "{\"name\":\"tracker.iou.%s\",\"value\":%s,\"unit\":\"fraction\"}\n", k.c_str(), num(s.mean_iou).c_str());
		std::fprintf(f, "{\"name\":\"tracker.false_positive_rate.%s\",\"value\":%s,\"unit\":\"fraction\"}\n", k.c_str(), num(s.false_positive_rate).c_str());
		std::fprintf(f, "{\"name\":\"tracker.fps.%s\",\"value\":%s,\"unit\":\"Hz\"}\n", k.c_str(), num(s.fps, 1).c_str());
	}
	std::fclose(f);

	const std::string csv = out_dir + "/summary.csv";
	f = std::fopen(csv.c_str(), "w");
	if (!f)
		return err = csv + ": cannot create", -EIO;
	std::fprintf(f, "tracker,sequence,object,frames,visible,correct,lost,false_positives,accuracy,mean_iou,false_positive_rate,mean_centre_error_px,fps\n");
	for (const EvalScore &s : scores)
		std::fprintf(f, "%s,%s,%s,%ld,%ld,%ld,%ld,%ld,%.4f,%.4f,%.4f,%.2f,%.1f\n", s.tracker.c_str(), s.sequence.c_str(),
			     s.object.c_str(), s.frames, s.visible, s.correct, s.lost, s.false_positives, s.accuracy,
			     s.mean_iou, s.false_positive_rate, s.mean_centre_error_px, s.fps);
	std::fclose(f);

	const std::string md = out_dir + "/summary.md";
	f = std::fopen(md.c_str(), "w");
	if (!f)
		return err = md + ": cannot create", -EIO;
	std::fprintf(f, "# Tracker evaluation\n\nAccuracy (centre within 10 %% of the frame width) / mean IoU / "
		     "false-positive rate / fps, per tracker and sequence.\n\n| sequence |");
	for (const std::string &t : trackers)
		std::fprintf(f, " %s |", t.c_str());
	std::fprintf(f, "\n|---|");
	for (size_t i = 0; i < trackers.size(); i++)
		std::fprintf(f, "---|");
	std::fprintf(f, "\n");
	std::map<std::string, double> acc_sum, iou_sum, fps_sum;
	std::map<std::string, size_t> runs;
	for (const std::string &q : seqs) {
		std::fprintf(f, "| %s |", q.c_str());
		for (const std::string &t : trackers) {
			auto it = by.find({t, q});
			if (it == by.end()) {
				std::fprintf(f, " - |");
				continue;
			}
			const EvalScore &s = *it->second;
			std::fprintf(f, " %.2f / %.2f / %.2f / %.0f |", s.accuracy, s.mean_iou, s.false_positive_rate, s.fps);
			acc_sum[t] += s.accuracy;
			iou_sum[t] += s.mean_iou;
			fps_sum[t] += s.fps;
			runs[t]++;
		}
		std::fprintf(f, "\n");
	}
	std::fprintf(f, "| **mean** |");
	for (const std::string &t : trackers)
		// Over the runs that exist: a run that failed is "-" in its row, not a zero here.
		std::fprintf(f, " **%.2f** / %.2f / - / %.0f |", acc_sum[t] / std::max<size_t>(1, runs[t]),
			     iou_sum[t] / std::max<size_t>(1, runs[t]), fps_sum[t] / std::max<size_t>(1, runs[t]));
	std::fprintf(f, "\n\n");
	if (!descriptions.empty()) {
		std::fprintf(f, "Sequences:\n\n");
		for (const auto &d : descriptions)
			std::fprintf(f, "- `%s`: %s\n", d.first.c_str(), d.second.c_str());
	}
	std::fclose(f);

	std::map<std::pair<std::string, std::string>, double> acc, fpr;
	for (const EvalScore &s : scores) {
		acc[{s.tracker, s.sequence}] = s.accuracy;
		fpr[{s.tracker, s.sequence}] = s.false_positive_rate;
	}
	int rc = bar_chart(seqs, trackers, acc, 1.0, "Frames with correct tracking (accuracy)", "accuracy",
			   out_dir + "/accuracy.png", err);
	if (rc)
		return rc;
	rc = bar_chart(seqs, trackers, fpr, 1.0, "Frames tracking false positives (rate)", "false-positive rate",
		       out_dir + "/false_positives.png", err);
	if (rc)
		return rc;
	for (const std::string &q : seqs) {
		std::vector<const EvalScore *> runs;
		for (const std::string &t : trackers) {
			auto it = by.find({t, q});
			if (it != by.end())
				runs.push_back(it->second);
		}
		rc = error_plot(q, runs, trackers, out_dir + "/error_" + q + ".png", err);
		if (rc)
			return rc;
	}
	return 0;
}

} // namespace db::vision
