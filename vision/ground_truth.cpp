// SPDX-License-Identifier: Apache-2.0
#include "ground_truth.h"
#include "text_parse.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace db::vision {

namespace {

// A box field of the boxes format: a finite number, or any spelling of NaN (strtod's: "nan",
// "-nan", "NaN", "nan(1)", ...), which says the target is absent.
bool parse_box_field(const std::string &s, double &out, bool &nan)
{
	if (s.empty())
		return false;
	char *end = nullptr;
	errno = 0;
	const double v = std::strtod(s.c_str(), &end);
	if (end != s.c_str() + s.size() || errno == ERANGE)
		return false;
	if (std::isnan(v)) {
		nan = true;
		return true;
	}
	out = v;
	return std::isfinite(v);
}

bool parse_u64(const std::string &s, uint64_t &out)
{
	if (s.empty() || s[0] == '-' || s[0] == '+')
		return false;
	char *end = nullptr;
	errno = 0;
	out = std::strtoull(s.c_str(), &end, 10);
	return end == s.c_str() + s.size() && errno != ERANGE;
}

std::string where(const std::string &name, int line)
{
	return name + ":" + std::to_string(line) + ": ";
}

// V,X,Y,W,H,XW,YW,ZW,XC,YC,ZC,D starting at v[first].
bool parse_box(const std::vector<std::string> &v, size_t first, TruthObject &o)
{
	double f[12];
	for (int i = 0; i < 12; i++)
		if (!text_number(v[first + i], f[i]))
			return false;
	if (f[0] != 0 && f[0] != 1)
		return false;
	o.visible = f[0] == 1;
	o.box = o.visible ? cv::Rect2d(f[1], f[2], f[3], f[4]) : cv::Rect2d();
	if (o.visible && (!(f[3] >= 0) || !(f[4] >= 0)))
		return false;
	o.distance_m = f[11];
	return true;
}

int parse_divebuddy(std::istream &in, const std::string &name, TruthSequence &out,
		    std::string &err)
{
	std::string line;
	int n = 0;
	while (std::getline(in, line)) {
		n++;
		if (!line.empty() && line.back() == '\r')
			line.pop_back();
		if (line.empty())
			continue;
		if (line[0] == '#') {
			if (line.rfind("# camera ", 0) == 0) {
				std::istringstream ls(line.substr(9));
				std::string kv;
				while (ls >> kv) {
					const size_t eq = kv.find('=');
					if (eq == std::string::npos)
						continue;
					const std::string k = kv.substr(0, eq), v = kv.substr(eq + 1);
					double d = 0;
					// Out-of-range values are left unknown (0): the frames say.
					if (k == "width" && text_number(v, d) && d >= 1 && d <= 100000)
						out.width = (int)d;
					else if (k == "height" && text_number(v, d) && d >= 1 && d <= 100000)
						out.height = (int)d;
					else if (k == "fps" && text_number(v, d) && d > 0 && d <= 10000)
						out.fps = d;
				}
			}
			continue;
		}
		TruthFrame f;
		bool have_frame = false;
		std::istringstream ls(line);
		std::string kv;
		while (ls >> kv) {
			const size_t eq = kv.find('=');
			if (eq == std::string::npos) {
				err = where(name, n) + "'" + kv + "': expected KEY=VALUE fields (sim/recorder.h)";
				return -EINVAL;
			}
			const std::string k = kv.substr(0, eq), v = kv.substr(eq + 1);
			if (k == "frame") {
				if (!parse_u64(v, f.frame) || f.frame == 0) {
					err = where(name, n) + "frame=" + v + ": expected a frame number from 1";
					return -EINVAL;
				}
				have_frame = true;
			} else if (k == "t_us") {
				if (!parse_u64(v, f.t_us)) {
					err = where(name, n) + "t_us=" + v + ": expected microseconds";
					return -EINVAL;
				}
			} else if (k == "diver") {
				const std::vector<std::string> p = text_split(v, ',');
				TruthObject o;
				o.name = "diver";
				if (p.size() != 13 || !parse_box(p, 0, o) || !text_number(p[12], o.kick_hz)) {
					err = where(name, n) + "diver=" + v +
					      ": expected V,X,Y,W,H,XW,YW,ZW,XC,YC,ZC,D,KICK (V 0 or 1)";
					return -EINVAL;
				}
				f.objects.push_back(o);
			} else if (k == "target") {
				const std::vector<std::string> p = text_split(v, ',');
				TruthObject o;
				if (p.size() != 13 || p[0].empty() || !parse_box(p, 1, o)) {
					err = where(name, n) + "target=" + v +
					      ": expected NAME,V,X,Y,W,H,XW,YW,ZW,XC,YC,ZC,D (V 0 or 1)";
					return -EINVAL;
				}
				o.name = p[0];
				f.objects.push_back(o);
			}
			// markers=, marker=, targets= and keys of later versions: not needed here.
		}
		if (!have_frame) {
			err = where(name, n) + "no frame=N field";
			return -EINVAL;
		}
		out.frames.push_back(std::move(f));
	}
	return 0;
}

int parse_boxes(std::istream &in, const std::string &name, TruthSequence &out, std::string &err)
{
	std::string line;
	int n = 0;
	uint64_t next = 1;
	while (std::getline(in, line)) {
		n++;
		for (char &c : line)
			if (c == ',' || c == '\t' || c == '\r' || c == ';')
				c = ' ';
		const size_t hash = line.find('#');
		if (hash != std::string::npos)
			line.resize(hash);
		std::istringstream ls(line);
		std::vector<std::string> v;
		std::string w;
		while (ls >> w)
			v.push_back(w);
		if (v.empty())
			continue;
		if (v.size() != 4 && v.size() != 5) {
			err = where(name, n) + "expected 'x,y,w,h' or 'frame,x,y,w,h', got " +
			      std::to_string(v.size()) + " fields";
			return -EINVAL;
		}
		TruthFrame f;
		size_t first = 0;
		if (v.size() == 5) {
			if (!parse_u64(v[0], f.frame) || f.frame == 0) {
				err = where(name, n) + "'" + v[0] + "': expected a frame number from 1";
				return -EINVAL;
			}
			first = 1;
		} else {
			if (next == 0) {
				err = where(name, n) + "no frame number, and the one before was the largest there is";
				return -EINVAL;
			}
			f.frame = next;
		}
		next = f.frame + 1; // 0 after the largest number: refused above if a line follows
		double b[4] = {0, 0, 0, 0};
		bool nan = false;
		for (int i = 0; i < 4; i++) {
			const std::string &s = v[first + i];
			if (!parse_box_field(s, b[i], nan)) {
				err = where(name, n) + "'" + s + "': expected a finite number (or NaN for no target)";
				return -EINVAL;
			}
		}
		TruthObject o;
		o.name = "target";
		if (!nan && !(b[0] == 0 && b[1] == 0 && b[2] == 0 && b[3] == 0)) {
			if (!(b[2] > 0) || !(b[3] > 0)) {
				err = where(name, n) + "the box's width and height must be positive";
				return -EINVAL;
			}
			o.visible = true;
			o.box = cv::Rect2d(b[0], b[1], b[2], b[3]);
		}
		f.objects.push_back(o);
		out.frames.push_back(std::move(f));
	}
	return 0;
}

} // namespace

const TruthObject *TruthFrame::find(const std::string &name) const
{
	for (const TruthObject &o : objects)
		if (o.name == name)
			return &o;
	return nullptr;
}

const TruthFrame *TruthSequence::at(uint64_t frame) const
{
	// Files are in frame order almost always: try the direct index first.
	if (frame >= 1 && frame <= frames.size() && frames[frame - 1].frame == frame)
		return &frames[frame - 1];
	for (const TruthFrame &f : frames)
		if (f.frame == frame)
			return &f;
	return nullptr;
}

std::vector<std::string> TruthSequence::object_names() const
{
	std::vector<std::string> names;
	for (const TruthFrame &f : frames)
		for (const TruthObject &o : f.objects) {
			bool seen = false;
			for (const std::string &s : names)
				seen = seen || s == o.name;
			if (!seen)
				names.push_back(o.name);
		}
	return names;
}

int truth_parse(const std::string &text, const std::string &name, TruthSequence &out,
		std::string &err)
{
	TruthSequence s;
	std::istringstream in(text);
	const bool ours = text.find("# divebuddy camera ground truth") != std::string::npos ||
			  text.rfind("frame=", 0) == 0 || text.find("\nframe=") != std::string::npos;
	s.format = ours ? "divebuddy" : "boxes";
	const int rc = ours ? parse_divebuddy(in, name, s, err) : parse_boxes(in, name, s, err);
	if (rc != 0)
		return rc;
	if (s.frames.empty()) {
		err = name + ": no frames (expected one line per frame; see vision/ground_truth.h)";
		return -EINVAL;
	}
	out = std::move(s);
	return 0;
}

int truth_load(const std::string &path, TruthSequence &out, std::string &err)
{
	std::ifstream f(path, std::ios::binary);
	if (!f) {
		err = path + ": cannot open the ground-truth file";
		return -ENOENT;
	}
	std::ostringstream ss;
	ss << f.rdbuf();
	return truth_parse(ss.str(), path, out, err);
}

} // namespace db::vision
