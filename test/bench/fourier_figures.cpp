// SPDX-License-Identifier: Apache-2.0
//
// The Fourier tracker's figures (docs/fourier-tracker.md; thesis §9.2.3, Figs. 9.12 / 9.13), on a
// rendered pool sequence (db::sim::Renderer, 720 x 480, 15 fps, 10 s): a diver flutter-kicking at
// 1.5 Hz swims away from a still camera from 3 m to 5 m.  One JSON line per figure:
//
//   tracker.fourier_fps_720x480     frames per CPU second of FourierTracker::track (detector and
//                                   UKF) with default parameters, rendering excluded (goal >= 500)
//   tracker.fourier_vs_gray_ratio   the tracker's CPU time per frame / one cv::cvtColor BGR2GRAY
//                                   of the same frame, both measured here (goal <= 3)
//   tracker.fourier_accuracy        frames from λ + 2 on with found and the centre within one
//                                   40 x 32 box of the diver's truth box / those frames
//   tracker.fourier_distance_median_rel_err  the distance fit on a hovering diver at 2.5-8 m
//   tracker.fourier_sweep.k<W>x<H>.l<L>.ms        the κ x λ sweep of §9.2.3: CPU ms per frame
//   tracker.fourier_sweep.k<W>x<H>.l<L>.accuracy  and the accuracy as above
//
// Writes fourier_sweep.csv, fourier_fig9_12.png (time) and fourier_fig9_13.png (accuracy) into
// --out-dir.  --reference prints the mean normalised spectrum of the detections (the source of
// the built-in reference in vision/fourier_tracker.cpp).
#include <algorithm>
#include <cairo/cairo.h>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <string>
#include <sys/stat.h>
#include <vector>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "../../sim/camera.h"
#include "../../sim/render.h"
#include "../../sim/scene.h"
#include "../../sim/world.h"
#include "../../vision/fourier_tracker.h"

namespace {

using namespace db::vision;
namespace sim = db::sim;

double cpu_s()
{
	timespec ts;
	clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
	return ts.tv_sec + ts.tv_nsec * 1e-9;
}

void line(const std::string &name, double value, const char *unit, const std::string &extra = "")
{
	std::printf("{\"name\": \"%s\", \"value\": %.4f, \"unit\": \"%s\"%s}\n", name.c_str(), value, unit,
	            extra.c_str());
	std::fflush(stdout);
}

[[noreturn]] void fail(const std::string &what)
{
	std::fprintf(stderr, "fourier_figures: %s\n", what.c_str());
	std::exit(1);
}

sim::CameraPose still_camera(const sim::CameraModel &cam)
{
	sim::CameraModel c = cam;
	c.mount_pos_m[0] = c.mount_pos_m[1] = c.mount_pos_m[2] = 0;
	sim::BodyState b{};
	b.pos_m[2] = -1.5;
	b.quat_wxyz[0] = 1;
	return sim::camera_pose(c, b);
}

struct Sequence {
	std::vector<cv::Mat> frames;
	std::vector<sim::FrameTruth> truth;
};

// path: "away" (3 m -> 5 m in 10 s) or "hover" at dist_m, facing away.
Sequence render(const sim::CameraModel &cam, const char *path, double dist_m, int n)
{
	sim::Scene s;
	s.diver.present = true;
	sim::DiverWaypoint a;
	a.pos_m[0] = dist_m;
	a.pos_m[1] = 0.3;
	a.pos_m[2] = -1.6;
	a.yaw_deg = 0;
	sim::DiverWaypoint b = a;
	b.t_s = 10;
	if (!std::strcmp(path, "away"))
		b.pos_m[0] = dist_m + 2;
	s.diver.path = {a, b};
	sim::Renderer r(cam, sim::World(), s, 1);
	Sequence q;
	for (int i = 0; i < n; ++i) {
		cv::Mat img;
		sim::FrameTruth t;
		r.render(i / cam.fps, still_camera(cam), img, t);
		q.frames.push_back(img);
		q.truth.push_back(t);
	}
	return q;
}

bool near_truth(const cv::Point2f &c, const sim::BoxTruth &t)
{
	return t.visible && c.x >= t.x_px - 40 && c.x <= t.x_px + t.w_px + 40 && c.y >= t.y_px - 32 &&
	       c.y <= t.y_px + t.h_px + 32;
}

struct RunResult {
	double ms_per_frame = 0, accuracy = 0;
};

// CPU time of track() over the sequence (reps passes, the history restarted each pass) and the
// accuracy of the first pass.
RunResult run(const Sequence &q, const FourierTrackerParams &p, int reps)
{
	RunResult r;
	double t = 0;
	int frames = 0;
	for (int rep = 0; rep < reps; ++rep) {
		FourierTracker tr(p);
		std::string err;
		if (!tr.init(q.frames[0], cv::Rect(), err))
			fail("init: " + err);
		int after = 0, ok = 0;
		for (size_t i = 1; i < q.frames.size(); ++i) {
			const double t0 = cpu_s();
			const TrackResult res = tr.track(q.frames[i]);
			t += cpu_s() - t0;
			++frames;
			if (int(i) >= p.detector.run_length + 2) {
				++after;
				ok += res.found && near_truth(res.centre, q.truth[i].diver);
			}
		}
		if (rep == 0)
			r.accuracy = after ? double(ok) / after : 0;
	}
	r.ms_per_frame = 1e3 * t / frames;
	return r;
}

// ---- plots ----
constexpr int kW = 900, kH = 560;

void plot_lines(const std::string &path, const std::string &title, const std::string &ylabel,
                const std::vector<int> &lams, const std::vector<std::string> &names,
                const std::vector<std::vector<double>> &ys, double ymax)
{
	cairo_surface_t *s = cairo_image_surface_create(CAIRO_FORMAT_RGB24, kW, kH);
	cairo_t *cr = cairo_create(s);
	cairo_set_source_rgb(cr, 1, 1, 1);
	cairo_paint(cr);
	cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
	const double x0 = 80, x1 = kW - 170, y0 = 60, y1 = kH - 80;
	auto X = [&](double v) { return x0 + (v - 0) / (lams.back() + 2) * (x1 - x0); };
	auto Y = [&](double v) { return y1 - v / ymax * (y1 - y0); };
	cairo_set_source_rgb(cr, 0, 0, 0);
	cairo_set_font_size(cr, 15);
	cairo_move_to(cr, x0, 30);
	cairo_show_text(cr, title.c_str());
	cairo_set_font_size(cr, 12);
	cairo_set_line_width(cr, 1);
	for (int i = 0; i <= 5; ++i) {
		const double v = ymax * i / 5;
		cairo_set_source_rgb(cr, 0.9, 0.9, 0.9);
		cairo_move_to(cr, x0, Y(v));
		cairo_line_to(cr, x1, Y(v));
		cairo_stroke(cr);
		cairo_set_source_rgb(cr, 0, 0, 0);
		char b[32];
		std::snprintf(b, sizeof b, ymax < 2 ? "%.2f" : "%.1f", v);
		cairo_move_to(cr, x0 - 45, Y(v) + 4);
		cairo_show_text(cr, b);
	}
	for (int l : lams) {
		char b[16];
		std::snprintf(b, sizeof b, "%d", l);
		cairo_move_to(cr, X(l) - 6, y1 + 18);
		cairo_show_text(cr, b);
	}
	cairo_move_to(cr, (x0 + x1) / 2 - 60, y1 + 40);
	cairo_show_text(cr, "RunLength λ (frames)");
	cairo_save(cr);
	cairo_move_to(cr, 24, (y0 + y1) / 2 + 60);
	cairo_rotate(cr, -M_PI / 2);
	cairo_show_text(cr, ylabel.c_str());
	cairo_restore(cr);
	cairo_rectangle(cr, x0, y0, x1 - x0, y1 - y0);
	cairo_stroke(cr);
	static const double col[5][3] = {{0, 0.45, 0.70}, {0.90, 0.62, 0}, {0, 0.62, 0.45}, {0.84, 0.37, 0}, {0.80, 0.47, 0.65}};
	for (size_t k = 0; k < ys.size(); ++k) {
		cairo_set_source_rgb(cr, col[k % 5][0], col[k % 5][1], col[k % 5][2]);
		cairo_set_line_width(cr, 2);
		for (size_t i = 0; i < lams.size(); ++i) {
			const double v = std::min(ys[k][i], ymax);
			if (i == 0)
				cairo_move_to(cr, X(lams[i]), Y(v));
			else
				cairo_line_to(cr, X(lams[i]), Y(v));
		}
		cairo_stroke(cr);
		for (size_t i = 0; i < lams.size(); ++i) {
			cairo_arc(cr, X(lams[i]), Y(std::min(ys[k][i], ymax)), 4, 0, 2 * M_PI);
			cairo_fill(cr);
		}
		cairo_rectangle(cr, x1 + 15, y0 + 20 * k, 14, 10);
		cairo_fill(cr);
		cairo_set_source_rgb(cr, 0, 0, 0);
		cairo_move_to(cr, x1 + 35, y0 + 20 * k + 10);
		cairo_show_text(cr, names[k].c_str());
	}
	cairo_destroy(cr);
	if (cairo_surface_write_to_png(s, path.c_str()) != CAIRO_STATUS_SUCCESS)
		std::fprintf(stderr, "fourier_figures: cannot write %s\n", path.c_str());
	cairo_surface_destroy(s);
}

} // namespace

int main(int argc, char **argv)
{
	std::string out_dir;
	bool reference = false;
	for (int i = 1; i < argc; ++i) {
		if (!std::strcmp(argv[i], "--out-dir") && i + 1 < argc)
			out_dir = argv[++i];
		else if (!std::strcmp(argv[i], "--reference"))
			reference = true;
		else {
			std::fprintf(stderr, "usage: %s --out-dir DIR [--reference]\n", argv[0]);
			return 2;
		}
	}
	if (out_dir.empty()) {
		std::fprintf(stderr, "usage: %s --out-dir DIR [--reference]\n", argv[0]);
		return 2;
	}
	::mkdir(out_dir.c_str(), 0777);
	cv::setNumThreads(1); // one core: cvtColor would otherwise spread over threads this clock misses
	sim::CameraModel cam;
	std::string err;
	if (!sim::camera_load("config/cameras/front-720x480.ini", cam, err))
		fail(err);
	const Sequence q = render(cam, "away", 3.0, 150);

	// ---- speed, against cvtColor on the same frames ----
	const FourierTrackerParams def;
	const RunResult base = run(q, def, 6);
	double gray_s = 0;
	int gray_n = 0;
	cv::Mat gray;
	for (int rep = 0; rep < 6; ++rep)
		for (const cv::Mat &f : q.frames) {
			const double t0 = cpu_s();
			cv::cvtColor(f, gray, cv::COLOR_BGR2GRAY);
			gray_s += cpu_s() - t0;
			++gray_n;
		}
	const double gray_ms = 1e3 * gray_s / gray_n;
	char buf[256];
	// "baseline" is what was measured in the same run (the grey conversion); goals are "goal".
	std::snprintf(buf, sizeof buf, ", \"goal\": 500, \"ms_per_frame\": %.4f", base.ms_per_frame);
	line("tracker.fourier_fps_720x480", 1e3 / base.ms_per_frame, "frames/s", buf);
	std::snprintf(buf, sizeof buf,
	              ", \"baseline\": %.4f, \"baseline_unit\": \"ms\", \"ratio\": %.4f, \"goal\": 3, "
	              "\"tracker_ms\": %.4f, \"baseline_name\": \"cv::cvtColor BGR2GRAY, 720x480, one thread\"",
	              gray_ms, base.ms_per_frame / gray_ms, base.ms_per_frame);
	line("tracker.fourier_vs_gray_ratio", base.ms_per_frame / gray_ms, "x", buf);
	line("tracker.fourier_accuracy", base.accuracy, "fraction");

	// ---- distance fit on a hovering diver ----
	std::vector<double> rel;
	for (double d : {2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 5.5, 6.0, 6.5, 7.0, 8.0}) {
		const Sequence h = render(cam, "hover", d, 60);
		FourierTracker tr;
		if (!tr.init(h.frames[0], cv::Rect(), err))
			fail(err);
		for (size_t i = 1; i < h.frames.size(); ++i) {
			tr.track(h.frames[i]);
			for (const FourierDetection &det : tr.detections())
				if (det.amplitude > 0) {
					const double est = def.distance.a * std::pow(det.amplitude, def.distance.b);
					rel.push_back(std::abs(est - h.truth[i].diver.distance_m) / h.truth[i].diver.distance_m);
					break;
				}
		}
	}
	std::sort(rel.begin(), rel.end());
	if (!rel.empty()) {
		std::snprintf(buf, sizeof buf, ", \"p90\": %.4f, \"n\": %zu", rel[rel.size() * 9 / 10], rel.size());
		line("tracker.fourier_distance_median_rel_err", rel[rel.size() / 2], "fraction", buf);
	}

	// ---- reference spectrum ----
	if (reference) {
		FourierDetector det;
		std::vector<double> acc;
		int n = 0;
		for (const cv::Mat &f : q.frames) {
			det.process(f);
			if (det.detections().empty())
				continue;
			const FourierDetection &d = det.detections()[0];
			const cv::Rect b0 = det.box_rect(0, 0);
			FourierSpectrum sp;
			if (!det.spectrum(int((d.centre.x - b0.x) / b0.width), int((d.centre.y - b0.y) / b0.height),
			                  d.direction, sp))
				continue;
			double s = 0;
			for (int k = 0; k < sp.n; ++k)
				s += sp.amplitude[k];
			acc.resize(sp.n, 0);
			for (int k = 0; k < sp.n && s > 0; ++k)
				acc[k] += sp.amplitude[k] / s;
			++n;
		}
		const double m = acc.empty() ? 1 : *std::max_element(acc.begin(), acc.end());
		std::fprintf(stderr, "reference (%d frames):", n);
		for (double v : acc)
			std::fprintf(stderr, " %.2f", v / m);
		std::fprintf(stderr, "\n");
	}

	// ---- κ x λ sweep (§9.2.3) ----
	const int ks[5][2] = {{10, 8}, {20, 16}, {40, 32}, {80, 64}, {160, 128}};
	const std::vector<int> lams = {8, 15, 30};
	const std::string csv_path = out_dir + "/fourier_sweep.csv";
	FILE *csv = std::fopen(csv_path.c_str(), "w");
	if (!csv)
		fail("cannot write " + csv_path + ": " + std::strerror(errno));
	std::fprintf(csv, "box_w_px,box_h_px,run_length,ms_per_frame,ms_per_run,accuracy\n");
	std::vector<std::vector<double>> ms(5), acc(5);
	std::vector<std::string> names;
	for (int k = 0; k < 5; ++k) {
		names.push_back("BoxSize " + std::to_string(ks[k][0]) + "x" + std::to_string(ks[k][1]));
		for (int lam : lams) {
			FourierTrackerParams p;
			p.detector.box_w_px = ks[k][0];
			p.detector.box_h_px = ks[k][1];
			p.detector.run_length = lam;
			const RunResult r = run(q, p, 2);
			ms[k].push_back(r.ms_per_frame);
			acc[k].push_back(r.accuracy);
			const std::string key = "tracker.fourier_sweep.k" + std::to_string(ks[k][0]) + "x" +
			                        std::to_string(ks[k][1]) + ".l" + std::to_string(lam);
			line(key + ".ms", r.ms_per_frame, "ms/frame");
			line(key + ".accuracy", r.accuracy, "fraction");
			std::fprintf(csv, "%d,%d,%d,%.4f,%.4f,%.4f\n", ks[k][0], ks[k][1], lam, r.ms_per_frame,
			             r.ms_per_frame * lam, r.accuracy);
		}
	}
	std::fclose(csv);
	double msmax = 0;
	for (const auto &v : ms)
		for (double x : v)
			msmax = std::max(msmax, x);
	plot_lines(out_dir + "/fourier_fig9_12.png",
	           "Fourier tracker: CPU time per frame vs RunLength (cf. thesis Fig. 9.12)", "ms per frame",
	           lams, names, ms, std::ceil(msmax * 1.1 * 10) / 10);
	plot_lines(out_dir + "/fourier_fig9_13.png",
	           "Fourier tracker: accuracy vs RunLength (cf. thesis Fig. 9.13)", "fraction of frames on the diver",
	           lams, names, acc, 1.0);
	return 0;
}
