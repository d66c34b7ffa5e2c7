// SPDX-License-Identifier: Apache-2.0
#include "fiducials.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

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

bool parse_families(const std::string &list, FiducialConfig &cfg, std::string &err)
{
	FiducialConfig c = cfg;
	c.use_aruco = c.use_apriltag = c.use_fourier = false;
	std::string item;
	std::istringstream in(list);
	int n = 0;
	auto bad = [&](const std::string &why) {
		err = "bad marker family '" + item + "': " + why;
		return false;
	};
	while (std::getline(in, item, ',')) {
		std::istringstream words(item);
		std::string w;
		while (words >> w) {
			item = w;
			n++;
			std::string fam = w, arg;
			size_t colon = w.find(':');
			if (colon != std::string::npos)
				fam = w.substr(0, colon), arg = w.substr(colon + 1);
			if (fam == "all" && arg.empty()) {
				c.use_aruco = c.use_apriltag = c.use_fourier = true;
			} else if (fam == "aruco") {
				if (!arg.empty() && !aruco_dictionary_from_name(arg, c.aruco.dictionary))
					return bad(std::string("the ArUco dictionaries are ") + aruco_dictionary_names());
				c.use_aruco = true;
			} else if (fam == "apriltag") {
				if (!arg.empty()) {
					std::string known = AprilTagMarkers::known_families();
					if ((" " + known + " ").find(" " + arg + " ") == std::string::npos)
						return bad("the AprilTag families are " + known);
					c.apriltag.family = arg;
				}
				c.use_apriltag = true;
			} else if (fam == "fourier" && arg.empty()) {
				c.use_fourier = true;
			} else {
				return bad("expected aruco[:DICT], apriltag[:FAMILY], fourier or all");
			}
		}
	}
	if (!n) {
		item = list;
		return bad("no family given (expected aruco[:DICT], apriltag[:FAMILY], fourier or all)");
	}
	cfg = c;
	return true;
}

struct Fiducials::Impl {
	FiducialConfig cfg;
	std::unique_ptr<ArucoMarkers> aruco;
	std::unique_ptr<AprilTagMarkers> apriltag;
};

Fiducials::Fiducials(const FiducialConfig &cfg) : impl_(new Impl)
{
	impl_->cfg = cfg;
	if (cfg.use_aruco) {
		if (cfg.aruco.dictionary < 0 || cfg.aruco.dictionary >= kNumDicts)
			throw std::invalid_argument("unknown ArUco dictionary " + std::to_string(cfg.aruco.dictionary));
		impl_->aruco = std::make_unique<ArucoMarkers>(cfg.aruco);
	}
	if (cfg.use_apriltag)
		impl_->apriltag = std::make_unique<AprilTagMarkers>(cfg.apriltag);
}

Fiducials::~Fiducials() = default;

const FiducialConfig &Fiducials::config() const { return impl_->cfg; }

std::vector<Marker> Fiducials::detect(const cv::Mat &image) const
{
	std::vector<Marker> out;
	if (image.empty() || image.depth() != CV_8U || image.rows < 8 || image.cols < 8)
		return out;
	cv::Mat grey;
	switch (image.channels()) {
	case 1: grey = image; break;
	case 3: cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY); break;
	case 4: cv::cvtColor(image, grey, cv::COLOR_BGRA2GRAY); break;
	default: return out;
	}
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
	if (impl_->aruco) {
		const char *dict = aruco_dictionary_name(impl_->cfg.aruco.dictionary);
		for (const auto &d : impl_->aruco->detect(grey)) {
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
	if (impl_->apriltag) {
		for (const auto &d : impl_->apriltag->detect(grey)) {
			Marker m;
			m.family = MarkerFamily::AprilTag;
			m.dictionary = impl_->apriltag->family();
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
		if (!impl_->aruco || id < 0 || id >= impl_->aruco->size())
			return {};
		return impl_->aruco->render(id, side_px);
	case MarkerFamily::AprilTag:
		return impl_->apriltag ? impl_->apriltag->render(id, side_px) : cv::Mat();
	case MarkerFamily::Fourier:
		return id >= 0 && id < 256 && impl_->cfg.use_fourier ? fourier_tag_render((uint8_t)id, side_px) : cv::Mat();
	}
	return {};
}

} // namespace db::vision
