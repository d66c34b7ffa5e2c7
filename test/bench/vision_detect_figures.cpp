// SPDX-License-Identifier: Apache-2.0
//
// How fast the vision stack finds markers in a 1024 x 768 frame on one core, against OpenCV's
// and libapriltag's detectors with their default parameters on the same frames in the same run.
// The frames are the simulator's underwater camera in the pool (the diver in view, no card) and
// the same frames with five markers pasted in by a perspective warp (40-160 px, turned, tilted,
// washed out, blurred and noisy), so the detection rate of each detector is known exactly.
//
//   vision.detect_fps_1024x768          the water-tuned ArUco detector, no markers (goal >= 100)
//   vision.detect_fps_1024x768_5tags    the same with five ArUco cards (goal >= 60)
//   vision.detect_speedup_vs_opencv_default    OpenCV's detectMarkers, default parameters, on the
//                                        five-card frames: its time / ours (goal >= 2 at equal or
//                                        better detection rate; both rates are in the line)
//   vision.detect_speedup_vs_apriltag_default  libapriltag's defaults (tag36h11) / ours on the
//                                        frames with five AprilTags (goal >= 1)
//   vision.detect_fps_1024x768_apriltag, _fourier, _all_families: the other configurations
//
// CPU time of this thread (CLOCK_THREAD_CPUTIME_ID), so that other processes on a noisy machine
// do not count; OpenCV is held to one thread.  Prints JSON lines (tools/run-bench.sh).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <functional>
#include <string>
#include <vector>

#include <opencv2/aruco.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
}

#include "../../sim/camera.h"
#include "../../sim/render.h"
#include "../../vision/fiducials.h"
#include "../../vision/tokens.h"

namespace {

using namespace db::vision;

double cpu_s()
{
	timespec ts;
	clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
	return ts.tv_sec + ts.tv_nsec * 1e-9;
}

struct Truth {
	int id;
	cv::Point2f centre;
};

struct Frame {
	cv::Mat grey;
	std::vector<Truth> tags;
};

// Pool frames with the diver swimming across, no card shown.
std::vector<cv::Mat> backgrounds(int n)
{
	db::sim::CameraModel cam;
	std::string err;
	if (!db::sim::camera_load("config/cameras/front-1024x768.ini", cam, err)) {
		std::fprintf(stderr, "vision_detect_figures: %s\n", err.c_str());
		std::exit(1);
	}
	db::sim::Scene s;
	s.diver.present = true;
	db::sim::DiverWaypoint a, b;
	a.pos_m[0] = 3.0, a.pos_m[1] = 1.2, a.pos_m[2] = -1.5, a.yaw_deg = 200;
	b = a;
	b.t_s = 10, b.pos_m[1] = -1.2;
	s.diver.path = {a, b};
	const db::sim::World world;
	db::sim::Renderer r(cam, world, s, 1);
	db::sim::BodyState body{};
	body.pos_m[2] = -1.5;
	body.quat_wxyz[0] = 1;
	std::vector<cv::Mat> out;
	for (int i = 0; i < n; i++) {
		cv::Mat bgr, grey;
		db::sim::FrameTruth truth;
		r.render(10.0 * i / n, db::sim::camera_pose(cam, body), bgr, truth);
		cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
		out.push_back(grey);
	}
	return out;
}

// Five markers pasted into each background: sides 40..160 px, turned, tilted, at 55 % contrast
// over the water's grey, then blur sigma 0.8 and noise sigma 3 over the whole frame.
std::vector<Frame> with_tags(const std::vector<cv::Mat> &bg, const std::function<cv::Mat(int)> &render,
			     const std::vector<int> &ids, uint64_t seed)
{
	cv::RNG rng(seed);
	std::vector<Frame> out;
	const int sides[5] = {40, 60, 85, 115, 160};
	for (size_t f = 0; f < bg.size(); f++) {
		Frame fr;
		cv::Mat img = bg[f].clone();
		for (int k = 0; k < 5; k++) {
			int id = ids[(f * 5 + k) % ids.size()];
			cv::Mat card = render(id);
			// Five cells of the frame (a 3 x 2 grid, one left empty for the diver).
			const cv::Point2f cell_c(170.0f + 340.0f * (k % 3), 192.0f + 384.0f * (k / 3));
			const float half = sides[(k + f) % 5] / 2.0f, ang = (float)rng.uniform(0.0, 2 * CV_PI);
			const float tilt = (float)rng.uniform(0.0, 0.35);
			std::array<cv::Point2f, 4> src = {cv::Point2f(0, 0), cv::Point2f((float)card.cols, 0),
							  cv::Point2f((float)card.cols, (float)card.rows), cv::Point2f(0, (float)card.rows)};
			std::array<cv::Point2f, 4> dst;
			const float base[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
			for (int i = 0; i < 4; i++) {
				float x = base[i][0] * half * (1 - tilt * (base[i][1] > 0)), y = base[i][1] * half;
				dst[i] = cell_c + cv::Point2f(x * std::cos(ang) - y * std::sin(ang), x * std::sin(ang) + y * std::cos(ang));
			}
			cv::Mat h = cv::getPerspectiveTransform(src.data(), dst.data()), warped, mask;
			cv::Mat washed;
			card.convertTo(washed, CV_8U, 0.55, 50); // black 50, white 190
			cv::warpPerspective(washed, warped, h, img.size(), cv::INTER_AREA);
			cv::warpPerspective(cv::Mat(card.size(), CV_8UC1, cv::Scalar(255)), mask, h, img.size(), cv::INTER_NEAREST);
			warped.copyTo(img, mask);
			fr.tags.push_back({id, cell_c});
		}
		cv::GaussianBlur(img, img, cv::Size(0, 0), 0.8);
		cv::Mat noise(img.size(), CV_16S), t;
		rng.fill(noise, cv::RNG::NORMAL, 0, 3);
		img.convertTo(t, CV_16S);
		t += noise;
		t.convertTo(fr.grey, CV_8U);
		out.push_back(fr);
	}
	return out;
}

struct Result {
	double s_per_frame = 0;
	double rate = 0; // tags found with the right id / tags pasted
	int wrong = 0;	 // detections that are no pasted tag
};

// Each frame through detect() repeatedly for at least min_s of CPU time.  detect returns the
// ids and centres it found.
using Detect = std::function<std::vector<Truth>(const cv::Mat &)>;
Result measure(const std::vector<Frame> &frames, const Detect &detect, double min_s)
{
	Result r;
	int found = 0, total = 0;
	for (const auto &f : frames) {
		for (const auto &d : detect(f.grey)) {
			bool ok = false;
			for (const auto &t : f.tags)
				ok = ok || (t.id == d.id && cv::norm(t.centre - d.centre) < 20);
			found += ok;
			r.wrong += !ok;
		}
		total += (int)f.tags.size();
	}
	r.rate = total ? (double)found / total : 1;
	long n = 0;
	double t0 = cpu_s(), t;
	do {
		for (const auto &f : frames)
			detect(f.grey);
		n += (long)frames.size();
	} while ((t = cpu_s()) - t0 < min_s);
	r.s_per_frame = (t - t0) / n;
	return r;
}

cv::Point2f centre4(const cv::Point2f *c) { return (c[0] + c[1] + c[2] + c[3]) * 0.25f; }

void line(const char *name, double value, const char *unit, const std::string &extra = "")
{
	std::printf("{\"name\": \"%s\", \"value\": %.3f, \"unit\": \"%s\"%s}\n", name, value, unit, extra.c_str());
}

} // namespace

int main(int argc, char **argv)
{
	double min_s = 2.0; // CPU seconds per configuration
	for (int i = 1; i < argc; i++) {
		if (!std::strcmp(argv[i], "--out-dir") && i + 1 < argc)
			i++; // nothing written but the JSON lines
		else if (!std::strcmp(argv[i], "--quick"))
			min_s = 0.3;
		else {
			std::fprintf(stderr, "usage: vision_detect_figures [--out-dir DIR] [--quick]\n");
			return 2;
		}
	}
	cv::setNumThreads(1);
	TokenMap map;
	std::string err;
	if (!map.load("config/tokens.ini", err)) {
		std::fprintf(stderr, "vision_detect_figures: %s\n", err.c_str());
		return 1;
	}
	std::vector<int> aruco_ids, april_ids;
	for (const auto &e : map.entries())
		(e.first.family == MarkerFamily::Aruco ? aruco_ids : april_ids).push_back(e.first.id);
	april_ids.erase(std::remove_if(april_ids.begin(), april_ids.end(),
				       [&](int id) { return !map.find(MarkerFamily::AprilTag, id); }),
			april_ids.end());

	const auto bg = backgrounds(8);
	std::vector<Frame> empty;
	for (const auto &b : bg)
		empty.push_back({b, {}});

	FiducialConfig aruco_only;
	aruco_only.use_apriltag = aruco_only.use_fourier = false;
	Fiducials ours(aruco_only);
	const auto aruco_frames = with_tags(bg, [&](int id) { return ours.render(MarkerFamily::Aruco, id, 160); }, aruco_ids, 1);
	Detect ours_d = [&](const cv::Mat &g) {
		std::vector<Truth> v;
		for (const auto &m : ours.detect(g))
			v.push_back({m.id, m.centre});
		return v;
	};
	auto dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
	auto def_params = cv::aruco::DetectorParameters::create();
	Detect opencv_d = [&](const cv::Mat &g) {
		std::vector<std::vector<cv::Point2f>> c;
		std::vector<int> ids;
		cv::aruco::detectMarkers(g, dict, c, ids, def_params);
		std::vector<Truth> v;
		for (size_t k = 0; k < ids.size(); k++)
			v.push_back({ids[k], centre4(c[k].data())});
		return v;
	};

	Result r_empty = measure(empty, ours_d, min_s);
	line("vision.detect_fps_1024x768", 1 / r_empty.s_per_frame, "frames/s",
	     ", \"family\": \"aruco DICT_4X4_50\", \"false_detections\": " + std::to_string(r_empty.wrong));
	Result r5 = measure(aruco_frames, ours_d, min_s), r5_cv = measure(aruco_frames, opencv_d, min_s);
	char buf[256];
	std::snprintf(buf, sizeof buf, ", \"detection_rate\": %.3f, \"false_detections\": %d", r5.rate, r5.wrong);
	line("vision.detect_fps_1024x768_5tags", 1 / r5.s_per_frame, "frames/s", buf);
	std::snprintf(buf, sizeof buf,
		      ", \"baseline\": %.3f, \"ours_fps\": %.1f, \"detection_rate\": %.3f, \"baseline_detection_rate\": %.3f, "
		      "\"baseline_false_detections\": %d, \"baseline_name\": \"cv::aruco::detectMarkers, default parameters\"",
		      1 / r5_cv.s_per_frame, 1 / r5.s_per_frame, r5.rate, r5_cv.rate, r5_cv.wrong);
	line("vision.detect_speedup_vs_opencv_default", r5_cv.s_per_frame / r5.s_per_frame, "x", buf);

	// AprilTag: ours against the library's defaults on frames with five tag36h11 tags.
	FiducialConfig april_only;
	april_only.use_aruco = april_only.use_fourier = false;
	Fiducials april(april_only);
	const auto april_frames = with_tags(bg, [&](int id) { return april.render(MarkerFamily::AprilTag, id, 160); }, april_ids, 2);
	Detect april_d = [&](const cv::Mat &g) {
		std::vector<Truth> v;
		for (const auto &m : april.detect(g))
			v.push_back({m.id, m.centre});
		return v;
	};
	apriltag_family_t *tf = tag36h11_create();
	apriltag_detector_t *td = apriltag_detector_create();
	apriltag_detector_add_family(td, tf);
	Detect lib_d = [&](const cv::Mat &g) {
		image_u8_t im = {g.cols, g.rows, (int32_t)g.step[0], g.data};
		zarray_t *dets = apriltag_detector_detect(td, &im);
		std::vector<Truth> v;
		for (int k = 0; k < zarray_size(dets); k++) {
			apriltag_detection_t *d;
			zarray_get(dets, k, &d);
			v.push_back({d->id, cv::Point2f((float)d->c[0], (float)d->c[1])});
		}
		apriltag_detections_destroy(dets);
		return v;
	};
	Result ra = measure(april_frames, april_d, min_s), ra_lib = measure(april_frames, lib_d, min_s);
	std::snprintf(buf, sizeof buf,
		      ", \"baseline\": %.3f, \"ours_fps\": %.1f, \"detection_rate\": %.3f, \"baseline_detection_rate\": %.3f, "
		      "\"baseline_false_detections\": %d, \"baseline_name\": \"libapriltag 3.3 defaults, tag36h11\"",
		      1 / ra_lib.s_per_frame, 1 / ra.s_per_frame, ra.rate, ra_lib.rate, ra_lib.wrong);
	line("vision.detect_speedup_vs_apriltag_default", ra_lib.s_per_frame / ra.s_per_frame, "x", buf);
	apriltag_detector_destroy(td);
	tag36h11_destroy(tf);
	std::snprintf(buf, sizeof buf, ", \"detection_rate\": %.3f, \"false_detections\": %d", ra.rate, ra.wrong);
	line("vision.detect_fps_1024x768_apriltag_5tags", 1 / ra.s_per_frame, "frames/s", buf);
	Result ra_empty = measure(empty, april_d, min_s);
	line("vision.detect_fps_1024x768_apriltag", 1 / ra_empty.s_per_frame, "frames/s");

	FiducialConfig fourier_only;
	fourier_only.use_aruco = fourier_only.use_apriltag = false;
	Fiducials fourier(fourier_only);
	Detect fourier_d = [&](const cv::Mat &g) {
		std::vector<Truth> v;
		for (const auto &m : fourier.detect(g))
			v.push_back({m.id, m.centre});
		return v;
	};
	line("vision.detect_fps_1024x768_fourier", 1 / measure(empty, fourier_d, min_s).s_per_frame, "frames/s");
	Fiducials all;
	Detect all_d = [&](const cv::Mat &g) {
		std::vector<Truth> v;
		for (const auto &m : all.detect(g))
			v.push_back({m.id, m.centre});
		return v;
	};
	line("vision.detect_fps_1024x768_all_families", 1 / measure(empty, all_d, min_s).s_per_frame, "frames/s");
	return 0;
}
