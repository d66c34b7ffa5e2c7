// SPDX-License-Identifier: Apache-2.0
//
// The simulator's rendered camera against its own ground truth and OpenCV's marker detector:
// card corners, colour attenuation, the diver's box and kick, determinism, motion across the
// image, the camera file loader and the video + truth recorder.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include <opencv2/aruco.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "../../sim/camera.h"
#include "../../sim/recorder.h"
#include "../../sim/render.h"
#include "../../sim/scene.h"
#include "../../sim/world.h"

using namespace db::sim;

namespace {

// A camera at (x, y, z) looking along world heading yaw (level), optical centre at the body origin.
CameraPose pose_at(const CameraModel &cam, double x, double y, double z, double yaw_rad = 0)
{
	CameraModel c = cam;
	c.mount_pos_m[0] = c.mount_pos_m[1] = c.mount_pos_m[2] = 0;
	BodyState b{};
	b.pos_m[0] = x;
	b.pos_m[1] = y;
	b.pos_m[2] = z;
	b.quat_wxyz[0] = std::cos(yaw_rad / 2);
	b.quat_wxyz[3] = std::sin(yaw_rad / 2);
	return camera_pose(c, b);
}

World clear_pool()
{
	World w;
	for (int k = 0; k < 3; k++)
		w.optics.attenuation_bgr_per_m[k] = 0;
	w.optics.turbidity_per_m = 0;
	return w;
}

RenderOptions quiet()
{
	RenderOptions o;
	o.noise = false;
	o.motion_blur = false;
	return o;
}

// A diver hovering (one waypoint) at chest p, heading yaw_deg.
Scene diver_at(double x, double y, double z, double yaw_deg)
{
	Scene s;
	s.diver.present = true;
	DiverWaypoint w;
	w.pos_m[0] = x;
	w.pos_m[1] = y;
	w.pos_m[2] = z;
	w.yaw_deg = yaw_deg;
	s.diver.path.push_back(w);
	return s;
}

// Where the chest must be for the card (sim/render.cpp: 0.84 m ahead of the chest, 0.04 m up,
// for a 1.75 m diver) to be centred at c with the diver heading yaw.
void chest_for_card(const double c[3], double yaw_rad, double out[3])
{
	out[0] = c[0] - 0.84 * std::cos(yaw_rad);
	out[1] = c[1] - 0.84 * std::sin(yaw_rad);
	out[2] = c[2] - 0.04;
}

std::string write_file(const std::string &name, const std::string &text)
{
	const std::string path = ::testing::TempDir() + name;
	std::ofstream(path) << text;
	return path;
}

// Pixels whose colour differs between a and b.
cv::Mat differs(const cv::Mat &a, const cv::Mat &b)
{
	cv::Mat d;
	cv::absdiff(a, b, d);
	std::vector<cv::Mat> ch;
	cv::split(d, ch);
	cv::Mat m = ch[0] | ch[1] | ch[2];
	return m > 0;
}

} // namespace

// (1) The projected ground-truth corners of a card match what aruco's detector finds within 1 px.
TEST(SimRender, CardCornersMatchDetectorInClearWater)
{
	CameraModel cam;
	std::string err;
	ASSERT_TRUE(camera_load("config/cameras/front-720x480.ini", cam, err)) << err;
	const World w = clear_pool();
	const char *dicts[] = {"DICT_4X4_50", "DICT_APRILTAG_36h11"};
	const int ids[] = {7, 23};
	const double dists[] = {1.0, 1.5, 2.0, 3.0};
	const double yaws[] = {-30, -15, 0, 15, 30};
	const double tilts[] = {0, 25};
	double worst = 0, sum = 0, worst_default = 0;
	int n = 0;
	for (int di = 0; di < 2; di++)
		for (double dist : dists)
			for (double yaw : yaws)
				for (double tilt : tilts) {
					// card centred a little off-axis, the diver facing the
					// camera turned by yaw
					const double c[3] = {dist, 0.15 * (yaw / 30), -1.5 + 0.05};
					const double heading = M_PI + yaw * M_PI / 180;
					double chest[3];
					chest_for_card(c, heading, chest);
					Scene s = diver_at(chest[0], chest[1], chest[2],
							   heading * 180 / M_PI);
					CardShow card;
					card.dictionary = dicts[di];
					card.id = ids[di];
					card.duration_s = 10;
					card.tilt_deg = tilt;
					s.cards.push_back(card);
					Renderer r(cam, w, s, 1, quiet());
					cv::Mat img;
					FrameTruth t;
					r.render(0.5, pose_at(cam, 0, 0, -1.5), img, t);
					ASSERT_EQ(t.markers.size(), 1u);
					const MarkerTruth &m = t.markers[0];
					ASSERT_TRUE(m.visible)
					    << dicts[di] << " d=" << dist << " yaw=" << yaw;
					const cv::Ptr<cv::aruco::Dictionary> dict =
					    cv::aruco::getPredefinedDictionary(
						(cv::aruco::PREDEFINED_DICTIONARY_NAME)
						    render_dictionary_id(dicts[di]));
					// The refinement window is 2 * winSize + 1 px: aruco's
					// default (5) spans more than one bit of a 30 px marker (3
					// m) and pulls the corners inward by up to ~1.5 px; 3 is
					// the window for bits of 4 px and more.  The default's
					// worst error is reported, the tuned one asserted.
					for (int win : {5, 3}) {
						std::vector<int> found;
						std::vector<std::vector<cv::Point2f>> corners;
						cv::Ptr<cv::aruco::DetectorParameters> p =
						    cv::aruco::DetectorParameters::create();
						p->cornerRefinementMethod =
						    cv::aruco::CORNER_REFINE_SUBPIX;
						p->cornerRefinementWinSize = win;
						cv::aruco::detectMarkers(img, dict, corners, found,
									 p);
						int k = -1;
						for (size_t i = 0; i < found.size(); i++)
							if (found[i] == ids[di])
								k = (int)i;
						ASSERT_GE(k, 0)
						    << "marker " << ids[di] << " of " << dicts[di]
						    << " not found at d=" << dist
						    << " m, yaw=" << yaw << " deg, tilt=" << tilt
						    << " (" << found.size() << " others)";
						for (int i = 0; i < 4; i++) {
							const double e = std::hypot(
							    corners[k][i].x - m.corners_px[i][0],
							    corners[k][i].y - m.corners_px[i][1]);
							if (win == 5) {
								worst_default =
								    std::max(worst_default, e);
								continue;
							}
							worst = std::max(worst, e);
							sum += e;
							n++;
							EXPECT_LT(e, 1.0)
							    << dicts[di] << " corner " << i
							    << " d=" << dist << " yaw=" << yaw
							    << " tilt=" << tilt << ": truth ("
							    << m.corners_px[i][0] << ", "
							    << m.corners_px[i][1] << "), detected ("
							    << corners[k][i].x << ", "
							    << corners[k][i].y << ")";
						}
					}
				}
	std::printf(
	    "[ corners  ] %d corners, 1-3 m, yaw +-30 deg: mean error %.3f px, worst %.3f px "
	    "(aruco's default window: worst %.3f px)\n",
	    n, sum / n, worst, worst_default);
}

// The same with the default sensor (noise, vignetting) and the default pool water at 1.5 m.
TEST(SimRender, CardCornersWithNoiseAndWater)
{
	CameraModel cam;
	std::string err;
	ASSERT_TRUE(camera_load("config/cameras/front-720x480.ini", cam, err)) << err;
	const World w; // default optics: red attenuates at 0.35 /m
	double worst = 0;
	for (double yaw : {-20.0, 0.0, 20.0}) {
		const double c[3] = {1.5, 0, -1.45};
		const double heading = M_PI + yaw * M_PI / 180;
		double chest[3];
		chest_for_card(c, heading, chest);
		Scene s = diver_at(chest[0], chest[1], chest[2], heading * 180 / M_PI);
		CardShow card;
		card.dictionary = "DICT_4X4_50";
		card.id = 11;
		card.duration_s = 10;
		s.cards.push_back(card);
		RenderOptions o;
		o.motion_blur = false;
		Renderer r(cam, w, s, 3, o);
		cv::Mat img;
		FrameTruth t;
		r.render(0.5, pose_at(cam, 0, 0, -1.5), img, t);
		std::vector<int> found;
		std::vector<std::vector<cv::Point2f>> corners;
		cv::Ptr<cv::aruco::DetectorParameters> p = cv::aruco::DetectorParameters::create();
		p->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
		p->cornerRefinementWinSize = 3;
		cv::aruco::detectMarkers(img,
					 cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50),
					 corners, found, p);
		ASSERT_EQ(found.size(), 1u) << "yaw " << yaw;
		ASSERT_EQ(found[0], 11);
		for (int i = 0; i < 4; i++) {
			const double e =
			    std::hypot(corners[0][i].x - t.markers[0].corners_px[i][0],
				       corners[0][i].y - t.markers[0].corners_px[i][1]);
			worst = std::max(worst, e);
			EXPECT_LT(e, 1.0) << "corner " << i << " yaw " << yaw;
		}
	}
	std::printf("[ corners  ] noisy, default water: worst %.3f px\n", worst);
}

// A card seen from behind is drawn blank and reported not visible.
TEST(SimRender, CardFromBehindIsNotVisible)
{
	CameraModel cam;
	const double c[3] = {2, 0, -1.45};
	double chest[3];
	chest_for_card(c, 0, chest); // facing away from the camera
	Scene s = diver_at(chest[0], chest[1], chest[2], 0);
	CardShow card;
	card.duration_s = 10;
	s.cards.push_back(card);
	Renderer r(cam, clear_pool(), s, 1, quiet());
	cv::Mat img;
	FrameTruth t;
	r.render(0.5, pose_at(cam, 0, 0, -1.5), img, t);
	ASSERT_EQ(t.markers.size(), 1u);
	EXPECT_FALSE(t.markers[0].visible);
	std::vector<int> found;
	std::vector<std::vector<cv::Point2f>> corners;
	cv::aruco::detectMarkers(img,
				 cv::aruco::getPredefinedDictionary(cv::aruco::DICT_APRILTAG_36h11),
				 corners, found);
	EXPECT_TRUE(found.empty());
}

// (2) Red goes first: a white board's red/blue ratio falls with distance.
TEST(SimRender, RedAttenuatesFirst)
{
	CameraModel cam;
	const World w; // default pool optics
	double last = 1e9, first = 0;
	for (double d : {1.0, 2.0, 4.0, 8.0}) {
		Scene s;
		Target tg;
		tg.name = "white";
		tg.shape = "board";
		tg.radius_m = 0.1 * d; // keep it a similar size in the image
		tg.pos_m[0] = -4 + d;
		tg.pos_m[2] = -1.5;
		tg.bgr[0] = tg.bgr[1] = tg.bgr[2] = 255;
		s.targets.push_back(tg);
		Renderer r(cam, w, s, 1, quiet());
		cv::Mat img;
		FrameTruth t;
		r.render(0, pose_at(cam, -4, 0, -1.5), img, t);
		ASSERT_EQ(t.targets.size(), 1u);
		const BoxTruth &b = t.targets[0];
		ASSERT_TRUE(b.visible);
		EXPECT_NEAR(b.distance_m, d, 1e-9);
		const cv::Rect inner((int)std::ceil(b.x_px + 2), (int)std::ceil(b.y_px + 2),
				     (int)(b.w_px - 4), (int)(b.h_px - 4));
		ASSERT_GT(inner.area(), 50);
		const cv::Scalar m = cv::mean(img(inner));
		const double ratio = m[2] / m[0];
		std::printf("[ colour   ] white board at %.0f m: BGR %.0f %.0f %.0f, R/B %.3f\n", d,
			    m[0], m[1], m[2], ratio);
		EXPECT_LT(ratio, last) << "at " << d << " m";
		if (d == 1.0)
			first = ratio;
		last = ratio;
	}
	EXPECT_LT(last, 0.5 * first);
}

// (3a) Every pixel the diver changes lies inside the ground-truth box, and the box is tight.
TEST(SimRender, DiverBoxContainsTheDiver)
{
	CameraModel cam;
	const World w;
	struct Case {
		double x, y, z, yaw_deg, t_s;
	} cases[] = {{3, 0, -1.5, 90, 0.1},
		     {4, 1, -1.2, 180, 0.4},
		     {2.5, -0.5, -2.0, 45, 0.7},
		     {5, 2.5, -1.0, -30, 1.3},
		     {3, -2.2, -1.5, 90, 0.2}};
	for (const Case &c : cases) {
		Scene s = diver_at(c.x, c.y, c.z, c.yaw_deg);
		CardShow card;
		card.duration_s = 10;
		s.cards.push_back(card);
		RenderOptions with;
		with.motion_blur = false; // noise on: both renders draw the same noise
		RenderOptions without = with;
		without.draw_diver = false;
		Renderer a(cam, w, s, 5, with), b(cam, w, s, 5, without);
		cv::Mat ia, ib;
		FrameTruth ta, tb;
		const CameraPose p = pose_at(cam, 0, 0, -1.5);
		a.render(c.t_s, p, ia, ta);
		b.render(c.t_s, p, ib, tb);
		ASSERT_TRUE(ta.diver.visible);
		EXPECT_FALSE(tb.diver.visible);
		const cv::Mat m = differs(ia, ib);
		ASSERT_GT(cv::countNonZero(m), 100);
		// the outlines are drawn anti-aliased (cv::LINE_AA), which tints up to about 1.5 px
		// beyond the exact outline: 2 px of slack
		const double x0 = ta.diver.x_px - 2, y0 = ta.diver.y_px - 2;
		const double x1 = ta.diver.x_px + ta.diver.w_px + 2,
			     y1 = ta.diver.y_px + ta.diver.h_px + 2;
		int outside = 0, minx = cam.width, maxx = -1, miny = cam.height, maxy = -1;
		for (int v = 0; v < m.rows; v++)
			for (int u = 0; u < m.cols; u++)
				if (m.at<uint8_t>(v, u)) {
					if (u < x0 || u > x1 || v < y0 || v > y1)
						outside++;
					minx = std::min(minx, u);
					maxx = std::max(maxx, u);
					miny = std::min(miny, v);
					maxy = std::max(maxy, v);
				}
		EXPECT_EQ(outside, 0) << "diver at " << c.x << "," << c.y << " yaw " << c.yaw_deg;
		// tight: the changed pixels reach every side of the box, within the same 2 px
		EXPECT_NEAR(minx, ta.diver.x_px, 2.0);
		EXPECT_NEAR(maxx, ta.diver.x_px + ta.diver.w_px, 2.0);
		EXPECT_NEAR(miny, ta.diver.y_px, 2.0);
		EXPECT_NEAR(maxy, ta.diver.y_px + ta.diver.h_px, 2.0);
	}
}

namespace {

// Frequency (Hz) of the strongest component of x (sampled at fs) between lo and hi.
double peak_hz(const std::vector<double> &x, double fs, double lo, double hi)
{
	double mean = 0;
	for (double v : x)
		mean += v;
	mean /= x.size();
	double best = 0, best_f = 0;
	for (double f = lo; f <= hi; f += 0.01) {
		double re = 0, im = 0;
		for (size_t i = 0; i < x.size(); i++) {
			re += (x[i] - mean) * std::cos(2 * M_PI * f * i / fs);
			im += (x[i] - mean) * std::sin(2 * M_PI * f * i / fs);
		}
		if (re * re + im * im > best) {
			best = re * re + im * im;
			best_f = f;
		}
	}
	return best_f;
}

} // namespace

// (3b) The fins move at the kick frequency: in the pixels (frog kick, both fins together) and in
// the ground truth (flutter kick, the fins in antiphase).
TEST(SimRender, FinsKickAtTheKickFrequency)
{
	CameraModel cam;
	const World w = clear_pool();
	for (const char *gait : {"frog", "flutter"}) {
		Scene s = diver_at(3.5, 0, -1.5, 90); // side on, head to the left of the image
		s.diver.gait = gait;
		s.diver.kick_hz = 1.3;
		Renderer r(cam, w, s, 1, quiet());
		const double fs = 30;
		std::vector<double> fin_y, tip_l, tip_r;
		cv::Mat img;
		FrameTruth t;
		for (int i = 0; i < 150; i++) {
			r.render(i / fs, pose_at(cam, 0, 0, -1.5), img, t);
			ASSERT_TRUE(t.fin_tip_valid[0] && t.fin_tip_valid[1]);
			tip_l.push_back(t.fin_tip_px[0][1]);
			tip_r.push_back(t.fin_tip_px[1][1]);
			// fin pixels: yellow (clear water: red and green high, blue low)
			double sum = 0;
			int n = 0;
			for (int v = 0; v < img.rows; v++)
				for (int u = 0; u < img.cols; u++) {
					const cv::Vec3b p = img.at<cv::Vec3b>(v, u);
					if (p[2] > 120 && p[1] > 100 && p[0] < 60) {
						sum += v;
						n++;
					}
				}
			ASSERT_GT(n, 30) << gait << " frame " << i;
			fin_y.push_back(sum / n);
		}
		const double f_tip = peak_hz(tip_l, fs, 0.3, 5);
		EXPECT_NEAR(f_tip, 1.3, 0.05) << gait;
		double corr = 0, nl = 0, nr = 0, ml = 0, mr = 0;
		for (size_t i = 0; i < tip_l.size(); i++) {
			ml += tip_l[i] / tip_l.size();
			mr += tip_r[i] / tip_r.size();
		}
		for (size_t i = 0; i < tip_l.size(); i++) {
			corr += (tip_l[i] - ml) * (tip_r[i] - mr);
			nl += (tip_l[i] - ml) * (tip_l[i] - ml);
			nr += (tip_r[i] - mr) * (tip_r[i] - mr);
		}
		corr /= std::sqrt(nl * nr);
		if (std::string(gait) == "frog") {
			EXPECT_GT(corr, 0.95);
			const double f_px = peak_hz(fin_y, fs, 0.3, 5);
			std::printf("[ kick     ] frog: fin-pixel centroid peaks at %.2f Hz, tips "
				    "at %.2f Hz (1.30 set)\n",
				    f_px, f_tip);
			EXPECT_NEAR(f_px, 1.3, 0.05);
		} else {
			EXPECT_LT(corr, -0.9);
			std::printf(
			    "[ kick     ] flutter: tips at %.2f Hz, left/right correlation %.2f\n",
			    f_tip, corr);
		}
	}
}

// (4) Same seed, time and pose: identical pixels; another seed: other noise, same scene.
TEST(SimRender, Deterministic)
{
	CameraModel cam;
	const World w;
	Scene s = diver_at(3, 0.5, -1.4, 200);
	CardShow card;
	card.duration_s = 10;
	s.cards.push_back(card);
	CameraPose p = pose_at(cam, 0, 0, -1.5, 0.1);
	p.omega_world_rad_s[2] = 0.8; // some motion blur too
	Renderer a(cam, w, s, 42), b(cam, w, s, 42), c(cam, w, s, 43);
	cv::Mat ia, ia2, ib, ic;
	FrameTruth t;
	a.render(1.25, p, ia, t);
	a.render(0.5, p, ia2, t);
	a.render(1.25, p, ia2, t);
	b.render(1.25, p, ib, t);
	c.render(1.25, p, ic, t);
	EXPECT_EQ(cv::norm(ia, ib, cv::NORM_INF), 0);
	EXPECT_EQ(cv::norm(ia, ia2, cv::NORM_INF), 0);
	EXPECT_GT(cv::norm(ia, ic, cv::NORM_INF), 0);
	cv::Mat d;
	cv::absdiff(ia, ic, d);
	const cv::Scalar md = cv::mean(d);
	EXPECT_LT(md[0] + md[1] + md[2], 3 * 3 * cam.noise_sigma); // only the noise differs
	// consecutive frames get different noise
	cv::Mat f1, f2;
	a.render(2.0, p, f1, t);
	a.render(2.0 + 1 / cam.fps, p, f2, t);
	EXPECT_GT(cv::norm(f1, f2, cv::NORM_INF), 0);
}

// (5) A diver swimming across from the camera's left to its right moves left to right in the
// image; one swimming toward it grows.
TEST(SimRender, DiverSwimsAcrossAndToward)
{
	CameraModel cam;
	const World w;
	Scene s;
	s.diver.present = true;
	DiverWaypoint a, b;
	a.t_s = 0;
	a.pos_m[0] = 5;
	a.pos_m[1] = 3; // world +y is the camera's left
	a.pos_m[2] = -1.5;
	b = a;
	b.t_s = 6;
	b.pos_m[1] = -3;
	s.diver.path = {a, b};
	RenderOptions o = quiet();
	RenderOptions none = o;
	none.draw_diver = false;
	Renderer r(cam, w, s, 1, o), empty(cam, w, s, 1, none);
	const CameraPose p = pose_at(cam, 0, 0, -1.5);
	double last_box = -1e9, last_px = -1e9;
	cv::Mat img, bg;
	FrameTruth t, tb;
	for (double ts = 1.0; ts <= 5.0; ts += 0.5) {
		r.render(ts, p, img, t);
		empty.render(ts, p, bg, tb);
		ASSERT_TRUE(t.diver.visible) << ts;
		EXPECT_NEAR(t.diver_yaw_rad, -M_PI / 2, 1e-9); // facing the direction of travel
		const double cx = t.diver.x_px + 0.5 * t.diver.w_px;
		const cv::Moments mo = cv::moments(differs(img, bg), true);
		ASSERT_GT(mo.m00, 50);
		const double px = mo.m10 / mo.m00;
		EXPECT_GT(cx, last_box + 20) << "t=" << ts;
		EXPECT_GT(px, last_px + 20) << "t=" << ts;
		EXPECT_NEAR(px, cx, 0.25 * t.diver.w_px);
		last_box = cx;
		last_px = px;
	}
	// toward: from 9 m to 3 m straight at the camera
	Scene s2;
	s2.diver.present = true;
	a.pos_m[0] = 9;
	a.pos_m[1] = 0.3;
	b = a;
	b.t_s = 6;
	b.pos_m[0] = 3;
	s2.diver.path = {a, b};
	Renderer r2(cam, w, s2, 1, o);
	double last_h = 0, last_d = 1e9;
	for (double ts = 0.5; ts <= 5.5; ts += 1.0) {
		r2.render(ts, p, img, t);
		ASSERT_TRUE(t.diver.visible);
		EXPECT_GT(t.diver.h_px, last_h);
		EXPECT_LT(t.diver.distance_m, last_d);
		EXPECT_GT(t.diver.pos_cam_m[2], 0);
		last_h = t.diver.h_px;
		last_d = t.diver.distance_m;
	}
}

// The mount: offset and tilt of the camera on the body; camera_pose's velocities.
TEST(SimRender, CameraPoseFollowsTheMount)
{
	CameraModel c;
	c.mount_pos_m[0] = 0.3;
	c.mount_pos_m[1] = 0;
	c.mount_pos_m[2] = 0.1;
	c.mount_rpy_deg[1] = 30; // looking 30 deg down
	BodyState b{};
	b.pos_m[0] = 1;
	b.pos_m[2] = -2;
	b.quat_wxyz[0] = std::cos(M_PI / 4); // heading 90 deg: body x = world y
	b.quat_wxyz[3] = std::sin(M_PI / 4);
	b.omega_body_rad_s[2] = 1; // yawing at 1 rad/s
	const CameraPose p = camera_pose(c, b);
	EXPECT_NEAR(p.pos_m[0], 1, 1e-12);
	EXPECT_NEAR(p.pos_m[1], 0.3, 1e-12);
	EXPECT_NEAR(p.pos_m[2], -1.9, 1e-12);
	// optical axis (third column): along world y, 30 deg down
	EXPECT_NEAR(p.R_cam_to_world[2], 0, 1e-12);
	EXPECT_NEAR(p.R_cam_to_world[5], std::cos(M_PI / 6), 1e-12);
	EXPECT_NEAR(p.R_cam_to_world[8], -std::sin(M_PI / 6), 1e-12);
	// image right (first column) is the body's right: world -x
	EXPECT_NEAR(p.R_cam_to_world[0], 1, 1e-12);
	// omega x r: 1 rad/s about z, lever 0.3 m along world y -> -0.3 m/s along world x
	EXPECT_NEAR(p.vel_m_s[0], -0.3, 1e-12);
	EXPECT_NEAR(p.omega_world_rad_s[2], 1, 1e-12);
}

// diver_pose: interpolation, heading along the travel, holding still outside the path.
TEST(SimRender, DiverPoseAlongThePath)
{
	DiverSpec d;
	DiverWaypoint a, b, c;
	a.t_s = 1;
	b.t_s = 3;
	b.pos_m[0] = 2;
	c = b;
	c.t_s = 5;
	c.pos_m[1] = 2;
	c.yaw_deg = 45;
	d.path = {a, b, c};
	DiverPose p = diver_pose(d, 2);
	EXPECT_NEAR(p.pos_m[0], 1, 1e-12);
	EXPECT_NEAR(p.yaw_rad, 0, 1e-12);
	EXPECT_NEAR(p.speed_m_s, 1, 1e-12);
	p = diver_pose(d, 4);
	EXPECT_NEAR(p.pos_m[1], 1, 1e-12);
	EXPECT_NEAR(p.yaw_rad, M_PI / 2, 1e-12);
	p = diver_pose(d, 0);
	EXPECT_NEAR(p.pos_m[0], 0, 1e-12);
	EXPECT_EQ(p.speed_m_s, 0);
	p = diver_pose(d, 9);
	EXPECT_NEAR(p.pos_m[1], 2, 1e-12);
	EXPECT_NEAR(p.yaw_rad, M_PI / 4, 1e-12); // the last waypoint's yaw
	EXPECT_NEAR(diver_pose(d, 0.5).kick_phase_rad, 2 * M_PI * 1.5 * 0.5, 1e-12);
	Scene s;
	CardShow k;
	k.t_s = 2;
	k.duration_s = 1;
	k.id = 9;
	s.cards.push_back(k);
	EXPECT_EQ(card_at(s, 1.9), nullptr);
	ASSERT_NE(card_at(s, 2.5), nullptr);
	EXPECT_EQ(card_at(s, 2.5)->id, 9);
	EXPECT_EQ(card_at(s, 3.0), nullptr);
}

// (6) camera_load: the shipped files load; bad files are refused with file and line.
TEST(SimRender, CameraLoadAcceptsShippedRejectsBad)
{
	CameraModel c;
	std::string err;
	ASSERT_TRUE(camera_load("config/cameras/front-720x480.ini", c, err)) << err;
	EXPECT_EQ(c.width, 720);
	EXPECT_EQ(c.height, 480);
	EXPECT_EQ(c.fps, 15);
	ASSERT_TRUE(camera_load("config/cameras/front-1024x768.ini", c, err)) << err;
	EXPECT_EQ(c.width, 1024);
	EXPECT_EQ(c.height, 768);
	EXPECT_EQ(c.name, "front-1024x768");

	const std::string good = "[camera]\nname = t\nwidth = 640\nheight = 480\nfx = 500\nfy = "
				 "500\ncx = 319.5\ncy = 239.5\n";
	std::string p = write_file("cam_good.ini", good);
	ASSERT_TRUE(camera_load(p, c, err)) << err;
	EXPECT_EQ(c.noise_sigma, 2.0); // default

	struct Bad {
		const char *name, *text, *expect;
	} bad[] = {
	    {"cam_unknown.ini",
	     "[camera]\nname = t\nwidth = 640\nheight = 480\nfx = 500\nfy = 500\ncx = 319.5\ncy = "
	     "239.5\nzoom = 2\n",
	     ":9: [camera] zoom"},
	    {"cam_range.ini",
	     "[camera]\nname = t\nwidth = 640\nheight = 480\nfx = -5\nfy = 500\ncx = 319.5\ncy = "
	     "239.5\n",
	     ":5: [camera] fx"},
	    {"cam_nan.ini",
	     "[camera]\nname = t\nwidth = 640\nheight = 480\nfx = 500\nfy = 500\ncx = 319.5\ncy = "
	     "239.5\n[sensor]\nnoise_sigma = lots\n",
	     ":10: [sensor] noise_sigma"},
	    {"cam_missing.ini",
	     "[camera]\nname = t\nwidth = 640\nheight = 480\nfy = 500\ncx = 319.5\ncy = 239.5\n",
	     "fx"},
	    {"cam_cx.ini",
	     "[camera]\nname = t\nwidth = 640\nheight = 480\nfx = 500\nfy = 500\ncx = 700\ncy = "
	     "239.5\n",
	     "[camera] cx"},
	    {"cam_mount.ini",
	     "[camera]\nname = t\nwidth = 640\nheight = 480\nfx = 500\nfy = 500\ncx = 319.5\ncy = "
	     "239.5\n[mount]\nrpy_deg = 0 10\n",
	     ":10: [mount] rpy_deg"},
	};
	for (const Bad &b : bad) {
		p = write_file(b.name, b.text);
		CameraModel out;
		out.width = 1;
		err.clear();
		EXPECT_FALSE(camera_load(p, out, err)) << b.name;
		EXPECT_NE(err.find(p), std::string::npos) << err;
		EXPECT_NE(err.find(b.expect), std::string::npos) << b.name << ": " << err;
		EXPECT_EQ(out.width, 1) << "out written on error";
	}
	EXPECT_FALSE(camera_load(::testing::TempDir() + "no-such-camera.ini", c, err));
}

// (7) The recorder writes a video OpenCV reads back and one truth line per frame.
TEST(SimRender, RecorderWritesVideoAndTruth)
{
	CameraModel cam;
	const World w;
	Scene s = diver_at(3, 0, -1.5, 180);
	CardShow card;
	card.duration_s = 10;
	s.cards.push_back(card);
	Target tg;
	tg.name = "red ball";
	tg.pos_m[0] = 4;
	tg.pos_m[1] = -1;
	tg.pos_m[2] = -1.5;
	s.targets.push_back(tg);
	Renderer r(cam, w, s, 1);
	const std::string video = ::testing::TempDir() + "sim_render.avi";
	const std::string truth = ::testing::TempDir() + "sim_render.truth";
	FrameRecorder rec;
	std::string err;
	ASSERT_TRUE(rec.open(video, truth, cam, err)) << err;
	const int N = 12;
	cv::Mat img;
	FrameTruth t;
	for (int i = 0; i < N; i++) {
		r.render(i / cam.fps, pose_at(cam, 0, 0, -1.5), img, t);
		rec.write(img, t);
	}
	EXPECT_EQ(rec.frames(), (uint64_t)N);
	rec.close();

	cv::VideoCapture cap(video);
	ASSERT_TRUE(cap.isOpened());
	int n = 0;
	cv::Mat f;
	while (cap.read(f)) {
		EXPECT_EQ(f.cols, cam.width);
		EXPECT_EQ(f.rows, cam.height);
		n++;
	}
	EXPECT_EQ(n, N);

	std::ifstream in(truth);
	std::string line, last;
	int lines = 0;
	while (std::getline(in, line)) {
		if (line.empty() || line[0] == '#')
			continue;
		lines++;
		last = line;
	}
	EXPECT_EQ(lines, N);
	EXPECT_EQ(last.rfind("frame=11 t_us=733333 diver=1,", 0), 0u) << last;
	EXPECT_NE(last.find(" markers=1 marker=DICT_APRILTAG_36h11,0,1,"), std::string::npos)
	    << last;
	EXPECT_NE(last.find(" targets=1 target=red_ball,1,"), std::string::npos) << last;
	EXPECT_EQ(last, FrameRecorder::truth_line(t));

	FrameRecorder bad;
	EXPECT_FALSE(bad.open(video, "/nonexistent-dir/x.truth", cam, err));
	EXPECT_NE(err.find("/nonexistent-dir/x.truth"), std::string::npos);
}
