// SPDX-License-Identifier: Apache-2.0
#include "fiducials.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "marker_quality.h"

namespace db::vision {

namespace {

const char *const kDictNames[] = {
	"DICT_4X4_50",	 "DICT_4X4_100",  "DICT_4X4_250",  "DICT_4X4_1000",	  "DICT_5X5_50",	 "DICT_5X5_100",
	"DICT_5X5_250",	 "DICT_5X5_1000", "DICT_6X6_50",   "DICT_6X6_100",	  "DICT_6X6_250",	 "DICT_6X6_1000",
	"DICT_7X7_50",	 "DICT_7X7_100",  "DICT_7X7_250",  "DICT_7X7_1000",	  "DICT_ARUCO_ORIGINAL", "DICT_APRILTAG_16h5",
	"DICT_APRILTAG_25h9", "DICT_APRILTAG_36h10", "DICT_APRILTAG_36h11",
};
constexpr int kNumDicts = sizeof kDictNames / sizeof kDictNames[0];

} // namespace

bool aruco_dictionary_from_name(const std::string &name, int &dictionary)
{
	for (int i = 0; i < kNumDicts; i++)
		if (name == kDictNames[i]) {
			dictionary = i;
			return true;
		}
	return false;
}

const char *aruco_dictionary_name(int dictionary)
{
	return dictionary >= 0 && dictionary < kNumDicts ? kDictNames[dictionary] : "?";
}

const char *aruco_dictionary_names()
{
	static const std::string all = [] {
		std::string s;
		for (int i = 0; i < kNumDicts; i++)
			s += (i ? " " : "") + std::string(kDictNames[i]);
		return s;
	}();
	return all.c_str();
}

// tunable: what "any" reads.  Each size of ArUco code in its largest dictionary whose words are
// far enough apart for a photograph's clutter (the smaller ones are its first ids: DICT_6X6_250's
// id 7 is DICT_6X6_1000's), but 4 x 4 only in the cards' DICT_4X4_50 (DICT_4X4_1000's words are 2
// bits apart); the original ArUco set; the AprilTag families in common use but tag16h5 (5 bits
// apart, the library's own warning); Fourier tags.
const char *const kAnyFamilies = "aruco:DICT_4X4_50 aruco:DICT_5X5_1000 aruco:DICT_6X6_1000 aruco:DICT_7X7_1000 "
				 "aruco:DICT_ARUCO_ORIGINAL apriltag:tag36h11 apriltag:tag25h9 apriltag:tagStandard41h12 "
				 "fourier";

bool parse_families(const std::string &list, FiducialConfig &cfg, std::string &err)
{
	FiducialConfig c = cfg;
	c.use_aruco = c.use_apriltag = c.use_fourier = false;
	c.aruco_dictionaries.clear();
	c.apriltag_families.clear();
	const FiducialConfig defaults;
	auto add_dict = [&](int d) {
		if (std::find(c.aruco_dictionaries.begin(), c.aruco_dictionaries.end(), d) == c.aruco_dictionaries.end())
			c.aruco_dictionaries.push_back(d);
	};
	auto add_family = [&](const std::string &f) {
		if (std::find(c.apriltag_families.begin(), c.apriltag_families.end(), f) == c.apriltag_families.end())
			c.apriltag_families.push_back(f);
	};
	// Words, separated by commas or blanks; "any" stands for its list.
	std::vector<std::string> words;
	{
		std::string t = list;
		std::replace(t.begin(), t.end(), ',', ' ');
		std::istringstream in(t);
		for (std::string w; in >> w;) {
			if (w == "any") {
				std::istringstream any(kAnyFamilies);
				for (std::string x; any >> x;)
					words.push_back(x);
			} else {
				words.push_back(w);
			}
		}
	}
	const char *expected = "expected aruco[:DICT], apriltag[:FAMILY], fourier, all or any";
	if (words.empty()) {
		err = "bad marker family '" + list + "': no family given (" + expected + ")";
		return false;
	}
	for (const std::string &w : words) {
		auto bad = [&](const std::string &why) {
			err = "bad marker family '" + w + "': " + why;
			return false;
		};
		std::string fam = w, arg;
		const size_t colon = w.find(':');
		if (colon != std::string::npos)
			fam = w.substr(0, colon), arg = w.substr(colon + 1);
		if (fam == "all" && arg.empty()) {
			c.use_aruco = c.use_apriltag = c.use_fourier = true;
			add_dict(defaults.aruco.dictionary);
			add_family(defaults.apriltag.family);
		} else if (fam == "aruco") {
			int d = defaults.aruco.dictionary;
			if (!arg.empty() && !aruco_dictionary_from_name(arg, d))
				return bad(std::string("the ArUco dictionaries are ") + aruco_dictionary_names());
			c.use_aruco = true;
			add_dict(d);
		} else if (fam == "apriltag") {
			std::string f = defaults.apriltag.family;
			if (!arg.empty()) {
				const std::string known = AprilTagMarkers::known_families();
				if ((" " + known + " ").find(" " + arg + " ") == std::string::npos)
					return bad("the AprilTag families are " + known);
				f = arg;
			}
			c.use_apriltag = true;
			add_family(f);
		} else if (fam == "fourier" && arg.empty()) {
			c.use_fourier = true;
		} else {
			return bad(expected);
		}
	}
	if (!c.aruco_dictionaries.empty())
		c.aruco.dictionary = c.aruco_dictionaries.front();
	if (!c.apriltag_families.empty())
		c.apriltag.family = c.apriltag_families.front();
	cfg = c;
	return true;
}

FiducialConfig fiducials_thorough(FiducialConfig cfg)
{
	cfg.aruco.small_marker_pass = true;
	cfg.apriltag.quad_decimate = 1.0f;
	cfg.apriltag.quad_sigma = 0.0f;
	cfg.apriltag.min_cluster_pixels = 5;
	return cfg;
}

struct Fiducials::Impl {
	FiducialConfig cfg;
	std::vector<std::unique_ptr<ArucoMarkers>> aruco; // one per dictionary, in the config's order
	std::vector<std::unique_ptr<AprilTagMarkers>> apriltag;
};

Fiducials::Fiducials(const FiducialConfig &cfg) : impl_(new Impl)
{
	impl_->cfg = cfg;
	if (cfg.use_aruco) {
		std::vector<int> dicts = cfg.aruco_dictionaries;
		if (dicts.empty())
			dicts.push_back(cfg.aruco.dictionary);
		for (int d : dicts) {
			if (d < 0 || d >= kNumDicts)
				throw std::invalid_argument("unknown ArUco dictionary " + std::to_string(d));
			ArucoParams p = cfg.aruco;
			p.dictionary = d;
			impl_->aruco.push_back(std::make_unique<ArucoMarkers>(p));
		}
	}
	if (cfg.use_apriltag) {
		std::vector<std::string> fams = cfg.apriltag_families;
		if (fams.empty())
			fams.push_back(cfg.apriltag.family);
		for (const auto &f : fams) {
			AprilTagParams p = cfg.apriltag;
			p.family = f;
			impl_->apriltag.push_back(std::make_unique<AprilTagMarkers>(p));
		}
	}
}

Fiducials::~Fiducials() = default;

const FiducialConfig &Fiducials::config() const { return impl_->cfg; }

std::vector<Marker> Fiducials::detect(const cv::Mat &image) const
{
	std::vector<Marker> out;
	cv::Mat grey;
	if (!marker_input_grey(image, grey))
		return out;
	auto centre_of = [](const std::array<cv::Point2f, 4> &c) {
		// The diagonals' intersection: the projected centre of a square.
		cv::Point2f a = c[0], b = c[2], p = c[1], q = c[3];
		cv::Point2f r = b - a, s = q - p;
		float den = r.x * s.y - r.y * s.x;
		if (std::fabs(den) < 1e-6f)
			return (a + b + p + q) * 0.25f;
		float t = ((p.x - a.x) * s.y - (p.y - a.y) * s.x) / den;
		return a + r * t;
	};
	for (size_t k = 0; k < impl_->aruco.size(); k++) {
		const ArucoMarkers &det = *impl_->aruco[k];
		const char *dict = aruco_dictionary_name(det.dictionary());
		for (const auto &d : det.detect(grey)) {
			Marker m;
			m.family = MarkerFamily::Aruco;
			m.dictionary = dict;
			m.id = d.id;
			m.corners = d.corners;
			m.centre = centre_of(d.corners);
			m.bit_errors = d.bit_errors;
			m.side_px = d.side_px;
			m.edge_contrast = d.edge_contrast;
			m.quality = d.quality;
			out.push_back(m);
		}
	}
	for (const auto &det : impl_->apriltag) {
		for (const auto &d : det->detect(grey)) {
			Marker m;
			m.family = MarkerFamily::AprilTag;
			m.dictionary = det->family();
			m.id = d.id;
			m.corners = d.corners;
			m.centre = centre_of(d.corners);
			m.bit_errors = d.bit_errors;
			m.side_px = d.side_px;
			m.edge_contrast = d.edge_contrast;
			m.quality = d.quality;
			out.push_back(m);
		}
	}
	if (impl_->cfg.use_fourier) {
		std::vector<Marker> f;
		for (const auto &d : fourier_tag_detect(grey, impl_->cfg.fourier)) {
			if (d.known_bits < impl_->cfg.fourier_min_known_bits)
				continue;
			Marker m;
			m.family = MarkerFamily::Fourier;
			m.dictionary = "fourier8";
			m.id = d.payload;
			m.known_bits = d.known_bits;
			m.complete = d.known_bits == kFourierTagBits;
			cv::Point2f pts[4];
			d.ellipse.points(pts); // bottom-left, top-left, top-right, bottom-right
			m.corners = {pts[1], pts[2], pts[3], pts[0]};
			m.centre = d.centre;
			m.side_px = 2 * d.radius_px;
			m.edge_contrast = d.border_contrast;
			m.quality = d.quality;
			f.push_back(m);
		}
		std::sort(f.begin(), f.end(), [](const Marker &a, const Marker &b) { return a.id < b.id; });
		out.insert(out.end(), f.begin(), f.end());
	}
	return out;
}

cv::Mat Fiducials::render(MarkerFamily family, int id, int side_px) const
{
	switch (family) {
	case MarkerFamily::Aruco:
		if (impl_->aruco.empty() || id < 0 || id >= impl_->aruco.front()->size())
			return {};
		return impl_->aruco.front()->render(id, side_px);
	case MarkerFamily::AprilTag:
		return impl_->apriltag.empty() ? cv::Mat() : impl_->apriltag.front()->render(id, side_px);
	case MarkerFamily::Fourier:
		return id >= 0 && id < 256 && impl_->cfg.use_fourier ? fourier_tag_render((uint8_t)id, side_px) : cv::Mat();
	}
	return {};
}

} // namespace db::vision
