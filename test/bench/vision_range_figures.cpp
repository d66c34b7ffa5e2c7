// SPDX-License-Identifier: Apache-2.0
// Detection range against marker size in rendered water (test/include/water_scene.h), AprilTag
// vs ArUco vs Fourier tags side by side: for each marker size and each of the simulator's three
// waters, the distance is stepped out until fewer than 9 of 10 renders (ids, tilts, rolls and
// places in the frame varying) are read right; the range is the last distance before that.
// For Fourier tags, "read right" is the full 8-bit payload (fourier) or the MSB alone, known and
// right (fourier_msb).
//
// Usage: vision_range_figures --out-dir DIR
// stdout: JSON lines only (tools/run-bench.sh appends them to the results), one per family and
// water: {"name": "vision.range_m.<family>.<water>", "value": <range at 0.20 m>, "unit": "m",
// "marker_m": 0.2, "by_size": {"0.1": r, ...}}.  DIR/vision_range.csv and DIR/vision_range.png
// (one panel per water, range against marker size).  Progress and errors on stderr; non-zero
// exit on an error.
#include <cairo/cairo.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core/utility.hpp>

#include "../../vision/fiducials.h"
#include "../../vision/tokens.h"
#include "water_scene.h"

using db::vision::FiducialConfig;
using db::vision::Fiducials;
using db::vision::Marker;
using db::vision::MarkerFamily;

namespace {

// tunable: the sweep.  Marker sizes (m: the black square; a Fourier tag's border circle), the
// distance step and limit, renders per distance and the rate that counts as "still reads".
const double kSizesM[] = {0.10, 0.15, 0.20, 0.30};
constexpr double kRefSizeM = 0.20; // the printed cards' size: the JSON value
constexpr double kStepM = 0.25, kCoarseStepM = 1.0, kMaxM = 15.0;
constexpr int kRenders = 10;
constexpr double kMinRate = 0.9;
// The poses of the renders, in turn: square on, and turned either way about either axis.
const double kYawDeg[] = {0, 20, -20, 35, -35, 10, -10, 25, -25, 0};
const double kPitchDeg[] = {0, 0, 10, -10, 0, 20, -20, 0, 10, -15};
// Fourier payloads: both MSB values among them (the token payloads are all below 0x80).
const int kFourierPayloads[] = {0xD2, 0x2B, 0xFF, 0x55, 0x96, 0x0F, 0xAA, 0x00, 0xC3, 0x3C};

struct Rates {
	double read = 0; // square markers: the right id; Fourier: the full payload
	double msb = 0;	 // Fourier: the MSB known and right
	int wrong = 0;	 // wrong ids, wrong known bits, detections away from the card
};

struct Family {
	const char *name;
	MarkerFamily family;
	std::unique_ptr<Fiducials> det;
	std::vector<int> ids;
	double card_over_marker; // the card's side over the marker's (white margin)
};

std::unique_ptr<Fiducials> detector_of(MarkerFamily f)
{
	FiducialConfig cfg; // the defaults
	cfg.use_aruco = f == MarkerFamily::Aruco;
	cfg.use_apriltag = f == MarkerFamily::AprilTag;
	cfg.use_fourier = f == MarkerFamily::Fourier;
	return std::make_unique<Fiducials>(cfg);
}

// N renders of one family at one size and distance, and how many were read.
Rates measure(Family &fam, dbtest::WaterRenderer &r, double size_m, double dist_m, uint32_t seed0, dbtest::WaterFrame &f)
{
	Rates out;
	int read = 0, msb = 0, n = 0;
	for (int i = 0; i < kRenders; i++) {
		const int id = fam.ids[(size_t)i % fam.ids.size()];
		static std::map<std::pair<int, int>, dbtest::CardBitmap> cards;
		auto key = std::make_pair((int)fam.family, id);
		if (!cards.count(key))
			cards[key] = dbtest::make_card(*fam.det, fam.family, id, 480);
		const dbtest::CardBitmap &card = cards[key];
		cv::RNG rng(seed0 + (uint32_t)i * 7919u);
		dbtest::CardPose p;
		p.distance_m = dist_m;
		p.yaw_deg = kYawDeg[i % 10];
		p.pitch_deg = kPitchDeg[i % 10];
		p.roll_deg = rng.uniform(0.0, 360.0);
		const double ox = rng.uniform(-0.3, 0.3) * r.camera().width, oy = rng.uniform(-0.3, 0.3) * r.camera().height;
		dbtest::SensorModel s; // defocus 0.5 px, noise 2
		bool ok = false;
		for (double k : {1.0, 0.5, 0.0}) {
			p.offset_px = cv::Point2d(k * ox, k * oy);
			if ((ok = r.render(card, size_m, p, s, seed0 ^ (uint32_t)i, f)))
				break;
		}
		if (!ok)
			continue; // too close for the frame: the caller starts farther out
		n++;
		bool hit = false;
		for (const Marker &m : fam.det->detect(f.bgr)) {
			if (fam.family != MarkerFamily::Fourier) {
				if (m.id == id && !hit)
					hit = true, read++;
				else
					out.wrong++;
				continue;
			}
			if (cv::norm(m.centre - f.centre) > 0.25 * f.side_px / 2 || hit) {
				out.wrong++;
				continue;
			}
			hit = true;
			const int mask = m.known_bits ? (0xFF << (8 - m.known_bits)) & 0xFF : 0;
			if ((m.id & mask) != (id & mask))
				out.wrong++;
			read += m.complete && m.id == id;
			msb += m.known_bits >= 1 && (m.id & 0x80) == (id & 0x80);
		}
	}
	out.read = n ? (double)read / n : 0;
	out.msb = n ? (double)msb / n : 0;
	return out;
}

// The far end of the first run of distances (multiples of kStepM from start_m) that pass:
// the first passing distance is looked for in fine steps (a Fourier tag's full payload fails
// close up at 35 deg, where its perspective is strongest, and reads only over a short span),
// then the run is followed in coarse steps and the first coarse failure searched back in fine
// ones.  0 if nothing passes within kSearchM of the start; first_m gets the run's near end.
constexpr double kSearchM = 4.0;
double find_range(const std::function<bool(double)> &pass, double start_m, double &first_m)
{
	first_m = 0;
	double d = start_m;
	while (d <= std::min(kMaxM, start_m + kSearchM) + 1e-9 && !pass(d))
		d += kStepM;
	if (d > std::min(kMaxM, start_m + kSearchM) + 1e-9)
		return 0;
	first_m = d;
	double good = d;
	for (d = good + kCoarseStepM; d <= kMaxM + 1e-9 && pass(d); d += kCoarseStepM)
		good = d;
	for (double e = good + kStepM; e < d - 1e-9 && e <= kMaxM + 1e-9; e += kStepM) {
		if (!pass(e))
			break;
		good = e;
	}
	return good;
}

// ---- plot ------------------------------------------------------------------------------------

struct Series {
	std::string family, water;
	std::vector<double> range; // by kSizesM
	int wrong = 0;		   // wrong ids or known bits, strays, over every render of the series
};

bool plot(const std::string &path, const std::vector<Series> &all, const std::vector<std::string> &waters)
{
	const int W = 1260, H = 460, panels = (int)waters.size();
	cairo_surface_t *surf = cairo_image_surface_create(CAIRO_FORMAT_RGB24, W, H);
	cairo_t *cr = cairo_create(surf);
	cairo_set_source_rgb(cr, 1, 1, 1);
	cairo_paint(cr);
	double ymax = 2;
	for (const auto &s : all)
		for (double r : s.range)
			ymax = std::max(ymax, r);
	ymax = std::ceil(ymax / 2) * 2;
	const double xmin = 0.05, xmax = 0.35;
	struct Style {
		const char *family, *label;
		double r, g, b;
		bool dashed;
	} styles[] = {
	    {"apriltag", "AprilTag tag36h11", 0.85, 0.35, 0.05, false},
	    {"aruco", "ArUco DICT_4X4_50", 0.10, 0.35, 0.80, false},
	    {"fourier", "Fourier tag, all 8 bits", 0.10, 0.60, 0.20, false},
	    {"fourier_msb", "Fourier tag, MSB only", 0.10, 0.60, 0.20, true},
	};
	cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
	const double pw = (W - 60.0) / panels;
	for (int p = 0; p < panels; p++) {
		const double x0 = 60 + p * pw + 10, x1 = 60 + (p + 1) * pw - 20, y0 = 50, y1 = H - 60;
		auto X = [&](double v) { return x0 + (v - xmin) / (xmax - xmin) * (x1 - x0); };
		auto Y = [&](double v) { return y1 - v / ymax * (y1 - y0); };
		cairo_set_source_rgb(cr, 0.92, 0.92, 0.92); // grid
		cairo_set_line_width(cr, 1);
		for (double v = 0; v <= ymax + 1e-9; v += 2) {
			cairo_move_to(cr, x0, Y(v));
			cairo_line_to(cr, x1, Y(v));
		}
		for (double s : kSizesM) {
			cairo_move_to(cr, X(s), y0);
			cairo_line_to(cr, X(s), y1);
		}
		cairo_stroke(cr);
		cairo_set_source_rgb(cr, 0, 0, 0); // axes and labels
		cairo_rectangle(cr, x0, y0, x1 - x0, y1 - y0);
		cairo_stroke(cr);
		cairo_set_font_size(cr, 12);
		char buf[64];
		for (double v = 0; v <= ymax + 1e-9; v += 2) {
			std::snprintf(buf, sizeof buf, "%.0f", v);
			cairo_move_to(cr, x0 - 22, Y(v) + 4);
			cairo_show_text(cr, buf);
		}
		for (double s : kSizesM) {
			std::snprintf(buf, sizeof buf, "%.2f", s);
			cairo_move_to(cr, X(s) - 12, y1 + 16);
			cairo_show_text(cr, buf);
		}
		cairo_move_to(cr, (x0 + x1) / 2 - 40, y1 + 36);
		cairo_show_text(cr, "marker side (m)");
		if (p == 0) {
			cairo_save(cr);
			cairo_move_to(cr, x0 - 34, (y0 + y1) / 2 + 60);
			cairo_rotate(cr, -M_PI / 2);
			cairo_show_text(cr, "range: 9 of 10 read (m)");
			cairo_restore(cr);
		}
		cairo_set_font_size(cr, 15);
		cairo_move_to(cr, x0, y0 - 12);
		cairo_show_text(cr, (waters[p] + " water").c_str());
		for (const Style &st : styles) {
			for (const auto &s : all) {
				if (s.family != st.family || s.water != waters[p])
					continue;
				cairo_set_source_rgb(cr, st.r, st.g, st.b);
				cairo_set_line_width(cr, 2.5);
				const double dash[] = {6, 4};
				cairo_set_dash(cr, dash, st.dashed ? 2 : 0, 0);
				for (size_t i = 0; i < s.range.size(); i++)
					(i ? cairo_line_to : cairo_move_to)(cr, X(kSizesM[i]), Y(s.range[i]));
				cairo_stroke(cr);
				cairo_set_dash(cr, dash, 0, 0);
				for (size_t i = 0; i < s.range.size(); i++) {
					cairo_arc(cr, X(kSizesM[i]), Y(s.range[i]), 3.5, 0, 2 * M_PI);
					cairo_fill(cr);
				}
			}
		}
		if (p == 0) { // legend
			double ly = y0 + 16;
			cairo_set_font_size(cr, 12);
			for (const Style &st : styles) {
				cairo_set_source_rgb(cr, st.r, st.g, st.b);
				cairo_set_line_width(cr, 2.5);
				const double dash[] = {6, 4};
				cairo_set_dash(cr, dash, st.dashed ? 2 : 0, 0);
				cairo_move_to(cr, x0 + 10, ly - 4);
				cairo_line_to(cr, x0 + 36, ly - 4);
				cairo_stroke(cr);
				cairo_set_dash(cr, dash, 0, 0);
				cairo_set_source_rgb(cr, 0, 0, 0);
				cairo_move_to(cr, x0 + 42, ly);
				cairo_show_text(cr, st.label);
				ly += 17;
			}
		}
	}
	cairo_set_source_rgb(cr, 0, 0, 0);
	cairo_set_font_size(cr, 13);
	cairo_move_to(cr, 60, 20);
	cairo_show_text(cr, "Detection range against marker size, rendered water, 1024 x 768 camera (fx 640), "
			    "defaults of vision/fiducials.h");
	cairo_destroy(cr);
	const bool ok = cairo_surface_write_to_png(surf, path.c_str()) == CAIRO_STATUS_SUCCESS;
	cairo_surface_destroy(surf);
	return ok;
}

} // namespace

int main(int argc, char **argv)
{
	std::string out_dir;
	for (int i = 1; i < argc; i++) {
		if (!std::strcmp(argv[i], "--out-dir") && i + 1 < argc)
			out_dir = argv[++i];
		else {
			std::fprintf(stderr, "usage: %s --out-dir DIR\n", argv[0]);
			return 2;
		}
	}
	if (out_dir.empty()) {
		std::fprintf(stderr, "usage: %s --out-dir DIR\n", argv[0]);
		return 2;
	}
	cv::setNumThreads(1);
	const auto t0 = std::chrono::steady_clock::now();

	db::vision::TokenMap map;
	std::string err;
	if (!map.load("config/tokens.ini", err)) {
		std::fprintf(stderr, "vision_range_figures: %s (run from the repository's top)\n", err.c_str());
		return 1;
	}
	std::vector<Family> fams;
	fams.push_back({"aruco", MarkerFamily::Aruco, detector_of(MarkerFamily::Aruco), {}, 8.0 / 6});
	fams.push_back({"apriltag", MarkerFamily::AprilTag, detector_of(MarkerFamily::AprilTag), {}, 10.0 / 8});
	fams.push_back({"fourier", MarkerFamily::Fourier, detector_of(MarkerFamily::Fourier), {}, 1 / 0.86});
	for (auto &f : fams) {
		if (f.family == MarkerFamily::Fourier) {
			f.ids.assign(std::begin(kFourierPayloads), std::end(kFourierPayloads));
			continue;
		}
		for (const auto &e : map.entries())
			if (e.first.family == f.family)
				f.ids.push_back(e.first.id);
		// Ten ids spread over the family's tokens.
		std::vector<int> pick;
		for (int i = 0; i < kRenders && !f.ids.empty(); i++)
			pick.push_back(f.ids[(size_t)i * f.ids.size() / kRenders]);
		f.ids = pick;
		if (f.ids.empty()) {
			std::fprintf(stderr, "vision_range_figures: config/tokens.ini has no %s ids\n", f.name);
			return 1;
		}
	}

	const dbtest::PinholeCamera cam = dbtest::camera_1024x768();
	std::vector<Series> series;
	std::vector<std::string> water_names;
	int wrong_total = 0;
	dbtest::WaterFrame frame;
	for (const auto &w : dbtest::waters_all()) {
		water_names.push_back(w.name);
		dbtest::WaterRenderer r(cam, w, 23);
		for (auto &fam : fams) {
			Series s{fam.name, w.name, {}, 0}, smsb{"fourier_msb", w.name, {}, 0};
			for (double size : kSizesM) {
				// Start where the card, turned any way, fits in 80 % of the frame's height.
				const double card_m = size * fam.card_over_marker * std::sqrt(2.0);
				const double start = std::max(kStepM, std::ceil(card_m * cam.fy / (0.8 * cam.height) / kStepM) * kStepM);
				std::map<long, Rates> memo;
				auto at = [&](double d) -> const Rates & {
					const long k = std::lround(d / kStepM);
					auto it = memo.find(k);
					if (it == memo.end()) {
						const uint32_t seed = (uint32_t)(k * 104729 + (long)(size * 1000) * 31 + (long)fam.family);
						it = memo.emplace(k, measure(fam, r, size, d, seed, frame)).first;
						wrong_total += it->second.wrong;
						s.wrong += it->second.wrong;
						smsb.wrong += it->second.wrong;
						if (it->second.wrong)
							std::fprintf(stderr, "  %s %s %.2f m at %.2f m: %d wrong reads\n", fam.name,
								     w.name, size, d, it->second.wrong);
					}
					return it->second;
				};
				double first = 0, first_msb = 0;
				const double range = find_range([&](double d) { return at(d).read >= kMinRate; }, start, first);
				s.range.push_back(range);
				char msb[48] = "";
				if (fam.family == MarkerFamily::Fourier) {
					smsb.range.push_back(
					    find_range([&](double d) { return at(d).msb >= kMinRate; }, start, first_msb));
					std::snprintf(msb, sizeof msb, ", MSB %.2f..%.2f m", first_msb, smsb.range.back());
				}
				std::fprintf(stderr,
					     "vision_range_figures: %-8s %-6s %.2f m: %.2f..%.2f m%s (%zu distances, %.0f s)\n",
					     fam.name, w.name, size, first, range, msb, memo.size(),
					     std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
			}
			series.push_back(s);
			if (fam.family == MarkerFamily::Fourier)
				series.push_back(smsb);
		}
	}

	// JSON lines, the families in a fixed order.
	const char *order[] = {"aruco", "apriltag", "fourier", "fourier_msb"};
	for (const char *fn : order)
		for (const auto &s : series) {
			if (s.family != fn)
				continue;
			double ref = 0;
			std::string by = "{";
			for (size_t i = 0; i < s.range.size(); i++) {
				char b[48];
				std::snprintf(b, sizeof b, "%s\"%g\": %.2f", i ? ", " : "", kSizesM[i], s.range[i]);
				by += b;
				if (std::fabs(kSizesM[i] - kRefSizeM) < 1e-9)
					ref = s.range[i];
			}
			by += "}";
			std::printf("{\"name\": \"vision.range_m.%s.%s\", \"value\": %.2f, \"unit\": \"m\", \"marker_m\": %.2f, "
				    "\"by_size\": %s, \"wrong_reads\": %d}\n",
				    s.family.c_str(), s.water.c_str(), ref, kRefSizeM, by.c_str(), s.wrong);
		}
	std::fflush(stdout);

	const std::string csv = out_dir + "/vision_range.csv", png = out_dir + "/vision_range.png";
	FILE *fc = std::fopen(csv.c_str(), "w");
	if (!fc) {
		std::fprintf(stderr, "vision_range_figures: cannot write %s: %s\n", csv.c_str(), std::strerror(errno));
		return 1;
	}
	std::fprintf(fc, "family,water,marker_m,range_m\n");
	for (const auto &s : series)
		for (size_t i = 0; i < s.range.size(); i++)
			std::fprintf(fc, "%s,%s,%.2f,%.2f\n", s.family.c_str(), s.water.c_str(), kSizesM[i], s.range[i]);
	if (std::fclose(fc) != 0) {
		std::fprintf(stderr, "vision_range_figures: cannot write %s\n", csv.c_str());
		return 1;
	}
	if (!plot(png, series, water_names)) {
		std::fprintf(stderr, "vision_range_figures: cannot write %s\n", png.c_str());
		return 1;
	}
	std::fprintf(stderr, "vision_range_figures: %d wrong reads in all; %s, %s; %.0f s\n", wrong_total, csv.c_str(),
		     png.c_str(), std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
	return 0;
}
