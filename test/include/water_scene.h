// SPDX-License-Identifier: Apache-2.0
//
// Test support: one printed card in water, rendered with exact ground truth, for the fiducial
// sweeps (test/unit/fiducial_sweep_test.cpp) and the detection-range figures
// (test/bench/vision_range_figures.cpp).  Header-only, like test_proc.h.
//
// The water follows the simulator's camera model (docs/simulator.md, "Camera"), per channel k
// (B, G, R) and pixel, with d the path length in water and depth that of the thing seen:
//   c = albedo * L * exp(-c_k (depth + d)) + B_k * (1 - exp(-(c_k + turbidity) d)),
// L = 255 * surface_light, B_k = backscatter_bgr_k * surface_light * exp(-c_k * camera depth).
// The simulator stops there; this renderer adds what makes turbidity cost resolution and not
// only contrast: forward scatter.  Of the direct light from a thing at distance d, the fraction
// exp(-turbidity d) arrives unscattered; the rest arrives spread by a small angle (a Gaussian
// of kForwardScatterRad, so its width in pixels is fx times that).  Light is conserved; only
// fine detail (a marker's cells) loses contrast, more with turbidity times distance.
//
// Geometry: a pinhole camera (config/cameras/front-1024x768.ini by default), the card a plane
// square at a distance along a line of sight, facing the camera, then turned by yaw (about the
// card's vertical axis), pitch (about its horizontal axis) and roll (in its plane).  The card is
// warped from its bitmap onto a supersampled grid (2..4 x) and averaged down (INTER_AREA), so
// its edges are area-sampled; the truth (the marker square's four corners, printed top-left
// first then clockwise in the image, and its projected centre) is the exact projection, in
// OpenCV's pixel-centre convention (the centre of the top-left pixel is (0, 0)).
//
// Behind the card: a sand floor with ripples, stones, a rope and boxes (squares among them, for
// the detectors' false positives), the water column above it fading into the veil, and a few
// floating things.  Then the sensor: defocus (Gaussian), motion blur (a line), Gaussian noise,
// 8-bit quantisation and optionally JPEG.  The same inputs and seed give the same pixels.
//
// Limits: the card is drawn over everything (nothing comes between it and the camera); the
// whole card takes the water of its centre (as the simulator's objects do); the background is
// rendered once per renderer and sensor setting, and only a window around the card is rendered
// again per frame (the window's edge is invisible: same mean, noise of the same sigma).
#ifndef DB_TEST_WATER_SCENE_H
#define DB_TEST_WATER_SCENE_H

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "../../vision/fiducials.h"

namespace dbtest {

// ---- water -----------------------------------------------------------------------------------

// One water, as sim/world.h's Optics: B, G, R order.
struct WaterOptics {
	const char *name = "clear";
	double attenuation_bgr_per_m[3] = {0.04, 0.06, 0.35};
	double turbidity_per_m = 0.02;
	double backscatter_bgr[3] = {90, 70, 20};
	double surface_light = 1.0;
};

// The simulator's three worlds (sim/scenario.cpp, world_preset; Optics' defaults for the veil of
// the pool): clear = pool, turbid = open_water, murky = beach.
inline WaterOptics water_clear()
{
	return WaterOptics{"clear", {0.04, 0.06, 0.35}, 0.02, {90, 70, 20}, 1.0};
}
inline WaterOptics water_turbid()
{
	return WaterOptics{"turbid", {0.08, 0.10, 0.45}, 0.15, {110, 120, 40}, 1.0};
}
inline WaterOptics water_murky()
{
	return WaterOptics{"murky", {0.10, 0.12, 0.50}, 0.30, {100, 130, 90}, 1.0};
}
inline std::vector<WaterOptics> waters_all() { return {water_clear(), water_turbid(), water_murky()}; }

// tunable: forward scatter's angular spread (rad, Gaussian sigma).  About 0.3 deg: small-angle
// scattering in coastal water has most of its energy within a degree.  At fx = 640 it is 3.8 px.
constexpr double kForwardScatterRad = 0.006;
// tunable: printed card reflectance: laser-printer black is not black, paper not perfectly white.
constexpr double kInkAlbedo = 0.04, kPaperAlbedo = 0.85;

// ---- camera, card, pose, sensor ----------------------------------------------------------------

struct PinholeCamera {
	int width = 1024, height = 768;
	double fx = 640, fy = 640, cx = 511.5, cy = 383.5;
};
// config/cameras/front-1024x768.ini: about 77 deg wide in water.
inline PinholeCamera camera_1024x768() { return PinholeCamera{}; }
// The same field of view at 640 x 480, for sweeps where the frame size does not matter.
inline PinholeCamera camera_640x480() { return PinholeCamera{640, 480, 400, 400, 319.5, 239.5}; }

// A printed card: its bitmap (8-bit grey, white margin included) and where its marker lies in
// it, in pixel-edge coordinates (0 = the bitmap's left/top edge): the black square of a square
// marker, or the bounding square of a Fourier tag's locating border (its outer circle).
struct CardBitmap {
	cv::Mat grey;
	double lo_px = 0, hi_px = 0;
	bool circle = false;
};

// A square marker's card: the black square found in the bitmap's middle row and column (the
// outer border is black on every side for ArUco and AprilTag; the margin is white).  Empty
// grey when the bitmap is not such a card.
inline CardBitmap card_square(const cv::Mat &grey)
{
	CardBitmap c;
	if (grey.empty() || grey.type() != CV_8UC1 || grey.rows != grey.cols)
		return c;
	const int n = grey.cols, mid = n / 2;
	int l = 0, r = n - 1, t = 0, b = n - 1;
	while (l < n && grey.at<uint8_t>(mid, l) > 127)
		l++;
	while (r >= 0 && grey.at<uint8_t>(mid, r) > 127)
		r--;
	while (t < n && grey.at<uint8_t>(t, mid) > 127)
		t++;
	while (b >= 0 && grey.at<uint8_t>(b, mid) > 127)
		b--;
	if (l >= r || t >= b || l != t || r != b || l != n - 1 - r)
		return c; // not a centred square with a white margin
	c.grey = grey;
	c.lo_px = l;
	c.hi_px = r + 1;
	return c;
}

// A Fourier tag's card (fourier_tag_render's geometry: the border's outer circle at
// ring_out_frac of the half-size, centred).
inline CardBitmap card_circle(const cv::Mat &grey, double ring_out_frac)
{
	CardBitmap c;
	if (grey.empty() || grey.type() != CV_8UC1 || grey.rows != grey.cols)
		return c;
	const double h = grey.cols / 2.0;
	c.grey = grey;
	c.lo_px = h - ring_out_frac * h;
	c.hi_px = h + ring_out_frac * h;
	c.circle = true;
	return c;
}

// The card of one marker, about px across, from the vision library's own renderer.
inline CardBitmap make_card(const db::vision::Fiducials &fid, db::vision::MarkerFamily family, int id, int px)
{
	cv::Mat g = fid.render(family, id, px);
	if (family == db::vision::MarkerFamily::Fourier)
		return card_circle(g, fid.config().fourier.style.ring_out_frac);
	return card_square(g);
}

struct CardPose {
	double distance_m = 2;	// camera centre to the marker's centre
	double yaw_deg = 0;	// turned about the card's vertical axis (+: its right edge away)
	double pitch_deg = 0;	// about its horizontal axis (+: its top edge away)
	double roll_deg = 0;	// in its plane, clockwise in the image
	cv::Point2d offset_px;	// where the marker's centre projects, from the principal point
};

struct SensorModel {
	double blur_sigma_px = 0.5; // defocus, Gaussian
	double motion_px = 0;	    // motion blur: length of the smear (px) ...
	double motion_deg = 0;	    // ... and its direction in the image
	double noise_sigma = 2.0;   // additive Gaussian, grey levels (config/cameras: 2)
	int jpeg_quality = 0;	    // 1..100: the frame goes through JPEG; 0: not
};

struct WaterFrame {
	cv::Mat bgr; // CV_8UC3, the camera's size
	// The marker square's corners (a Fourier tag: its border's bounding square's), printed
	// top-left first, then clockwise in the image; pixel-centre convention.
	std::array<cv::Point2f, 4> corners{};
	cv::Point2f centre;	 // the marker's projected centre
	double side_px = 0;	 // mean of the four projected sides
	double marker_px = 0;	 // the marker's apparent size: sqrt of the projected area
};

// ---- the renderer ----------------------------------------------------------------------------

class WaterRenderer {
public:
	// camera_depth_m: the camera's (and the card's) depth below the surface; floor_depth_m:
	// the sand's.  background_seed picks the background's texture, clutter and noise.
	WaterRenderer(const PinholeCamera &cam, const WaterOptics &water, uint32_t background_seed, double camera_depth_m = 3,
		      double floor_depth_m = 6)
	    : cam_(cam), water_(water), seed_(background_seed), cam_depth_m_(camera_depth_m), floor_depth_m_(floor_depth_m)
	{
		build_background();
	}

	const PinholeCamera &camera() const { return cam_; }
	const WaterOptics &water() const { return water_; }

	// Renders card, its marker marker_side_m across, at pose, through sensor, into out; seed
	// picks the noise in the card's window.  False (out untouched) when a corner of the card
	// would be behind the camera, the card is seen from behind, or the card is not wholly in
	// the frame.
	bool render(const CardBitmap &card, double marker_side_m, const CardPose &pose, const SensorModel &sensor,
		    uint32_t seed, WaterFrame &out)
	{
		if (card.grey.empty() || card.hi_px <= card.lo_px || marker_side_m <= 0 || pose.distance_m <= 0)
			return false;
		// The card's frame in the camera: its centre on the line of sight through offset_px,
		// turned to face the camera, then tilted.
		const cv::Vec3d ray = normalize(cv::Vec3d(pose.offset_px.x / cam_.fx, pose.offset_px.y / cam_.fy, 1));
		const cv::Vec3d C = ray * pose.distance_m;
		const cv::Matx33d R = face(ray) * rot_y(-pose.yaw_deg) * rot_x(-pose.pitch_deg) * rot_z(pose.roll_deg);
		const cv::Vec3d normal = R * cv::Vec3d(0, 0, 1); // into the card, away from its print
		if (normal.dot(C) <= 0)
			return false;
		const double centre_e = 0.5 * (card.lo_px + card.hi_px); // edge coords
		const double m_per_px = marker_side_m / (card.hi_px - card.lo_px);
		auto project_edge = [&](double xe, double ye, cv::Point2d &p) {
			const cv::Vec3d P = C + R * cv::Vec3d((xe - centre_e) * m_per_px, (ye - centre_e) * m_per_px, 0);
			if (P[2] < 0.01)
				return false;
			p = cv::Point2d(cam_.fx * P[0] / P[2] + cam_.cx, cam_.fy * P[1] / P[2] + cam_.cy);
			return true;
		};
		const int W = card.grey.cols;
		cv::Point2d outer[4], sq[4];
		const double oe[4][2] = {{0, 0}, {(double)W, 0}, {(double)W, (double)W}, {0, (double)W}};
		const double lo = card.lo_px, hi = card.hi_px;
		const double se[4][2] = {{lo, lo}, {hi, lo}, {hi, hi}, {lo, hi}};
		for (int i = 0; i < 4; i++)
			if (!project_edge(oe[i][0], oe[i][1], outer[i]) || !project_edge(se[i][0], se[i][1], sq[i]))
				return false;
		cv::Point2d ctr;
		project_edge(centre_e, centre_e, ctr);
		double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
		for (const auto &p : outer)
			x0 = std::min(x0, p.x), y0 = std::min(y0, p.y), x1 = std::max(x1, p.x), y1 = std::max(y1, p.y);
		if (x0 < 0 || y0 < 0 || x1 > cam_.width - 1 || y1 > cam_.height - 1)
			return false;

		ensure_sensor(sensor);
		// The window: the card's box plus what forward scatter, defocus and motion spread
		// (pad), rendered over an outer window a pad wider so the blurs see real surroundings.
		const double spread = 3 * (cam_.fx * kForwardScatterRad + sensor.blur_sigma_px) + sensor.motion_px;
		const int pad = (int)std::ceil(spread) + 3;
		const cv::Rect frame(0, 0, cam_.width, cam_.height);
		const cv::Rect inner = cv::Rect(cv::Point((int)std::floor(x0) - pad, (int)std::floor(y0) - pad),
						cv::Point((int)std::ceil(x1) + pad + 1, (int)std::ceil(y1) + pad + 1)) &
				       frame;
		const cv::Rect outer_r =
		    cv::Rect(inner.tl() - cv::Point(pad, pad), inner.br() + cv::Point(pad, pad)) & frame;

		// Area-sampled coverage (alpha) and albedo (premultiplied) of the card in the window:
		// warped onto a grid S times finer, then averaged down.  tunable: S, finer for small
		// cards, whose edges are a larger part of what the detectors read.
		const double card_px = std::max(x1 - x0, y1 - y0);
		const int S = card_px < 120 ? 4 : card_px < 300 ? 3 : 2;
		cv::Point2f src[4], dst[4];
		const float b[4][2] = {{-0.5f, -0.5f}, {W - 0.5f, -0.5f}, {W - 0.5f, W - 0.5f}, {-0.5f, W - 0.5f}};
		for (int i = 0; i < 4; i++) {
			src[i] = cv::Point2f(b[i][0], b[i][1]);
			// window-relative, on the S x grid: U = S (u - x0) + (S - 1) / 2
			dst[i] = cv::Point2f((float)(S * (outer[i].x - outer_r.x) + 0.5 * (S - 1)),
					     (float)(S * (outer[i].y - outer_r.y) + 0.5 * (S - 1)));
		}
		cv::Mat H = cv::getPerspectiveTransform(src, dst);
		// 8 bits (the grey and a coverage of 255) warp several times faster than floats, and
		// the S x S average gives back the precision.  Only the card's box on the fine grid
		// is warped; the rest of it is empty.
		cv::Mat card2;
		cv::merge(std::vector<cv::Mat>{card.grey, cv::Mat(card.grey.size(), CV_8U, cv::Scalar(255))}, card2);
		cv::Mat big(outer_r.height * S, outer_r.width * S, CV_8UC2, cv::Scalar(0, 0));
		const cv::Rect box = cv::Rect(cv::Point((int)std::floor(S * (x0 - outer_r.x)) - 2, (int)std::floor(S * (y0 - outer_r.y)) - 2),
					      cv::Point((int)std::ceil(S * (x1 - outer_r.x + 1)) + 2, (int)std::ceil(S * (y1 - outer_r.y + 1)) + 2)) &
				     cv::Rect(0, 0, big.cols, big.rows);
		const cv::Matx33d shift(1, 0, -box.x, 0, 1, -box.y, 0, 0, 1);
		H = cv::Mat(shift) * H;
		cv::Mat big_box = big(box);
		cv::warpPerspective(card2, big_box, H, box.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0, 0));
		cv::Mat small;
		cv::resize(big, small, outer_r.size(), 0, 0, cv::INTER_AREA);
		cv::Mat g8, c8, alb, cov;
		cv::extractChannel(small, g8, 0);
		cv::extractChannel(small, c8, 1);
		c8.convertTo(cov, CV_32F, 1 / 255.0);
		// Premultiplied albedo: ink + (paper - ink) * grey, times the coverage.
		g8.convertTo(alb, CV_32F, (kPaperAlbedo - kInkAlbedo) / 255.0);
		alb += cov * kInkAlbedo;

		// Light: the card's direct light and veil, at its centre's distance and depth.
		const double d = pose.distance_m;
		cv::Vec3f card_light, card_veil;
		for (int k = 0; k < 3; k++) {
			const double ck = water_.attenuation_bgr_per_m[k];
			card_light[k] = (float)(255 * water_.surface_light * std::exp(-ck * (cam_depth_m_ + d)));
			card_veil[k] = (float)(veil_k(k) * (1 - std::exp(-(ck + water_.turbidity_per_m) * d)));
		}
		const float e_card = (float)std::exp(-water_.turbidity_per_m * d);

		// Two layers, each forward-scattered with its own distance: the background where the
		// card does not cover it, and the card.
		cv::Mat bgd = bg_direct_(outer_r).clone();
		const cv::Mat bge = bg_e_(outer_r);
		std::vector<cv::Mat> ch(3);
		cv::split(bgd, ch);
		cv::Mat one_minus_cov = 1.0 - cov;
		for (int k = 0; k < 3; k++)
			ch[k] = ch[k].mul(one_minus_cov);
		cv::merge(ch, bgd);
		cv::Mat rad = scatter(bgd, bge);
		cv::Mat card3;
		cv::merge(std::vector<cv::Mat>{alb * card_light[0], alb * card_light[1], alb * card_light[2]}, card3);
		cv::Mat card_scat = scatter_uniform(card3, e_card);
		rad += card_scat;
		// Veil: the card's where it covers, the background's elsewhere.
		cv::Mat veil = bg_veil_(outer_r).clone();
		cv::Mat cov3;
		cv::merge(std::vector<cv::Mat>{cov, cov, cov}, cov3);
		veil = veil.mul(cv::Scalar::all(1) - cov3) + cov3.mul(cv::Scalar(card_veil[0], card_veil[1], card_veil[2]));
		rad += veil;

		// The sensor, on the outer window; the inner one goes into the frame.
		cv::Mat win8 = sensor_apply(rad, sensor, seed);
		bg_final_.copyTo(out.bgr); // reuses out's buffer when it has one
		const cv::Rect in_rel(inner.tl() - outer_r.tl(), inner.size());
		win8(in_rel).copyTo(out.bgr(inner));
		if (sensor.jpeg_quality > 0) {
			std::vector<uint8_t> buf;
			cv::imencode(".jpg", out.bgr, buf, {cv::IMWRITE_JPEG_QUALITY, sensor.jpeg_quality});
			out.bgr = cv::imdecode(buf, cv::IMREAD_COLOR);
		}
		for (int i = 0; i < 4; i++)
			out.corners[i] = cv::Point2f((float)sq[i].x, (float)sq[i].y);
		out.centre = cv::Point2f((float)ctr.x, (float)ctr.y);
		double side = 0, area = 0;
		for (int i = 0; i < 4; i++) {
			const cv::Point2d a = sq[i], q = sq[(i + 1) % 4];
			side += cv::norm(q - a) / 4;
			area += 0.5 * (a.x * q.y - q.x * a.y);
		}
		out.side_px = side;
		out.marker_px = std::sqrt(std::fabs(area) * (card.circle ? CV_PI / 4 : 1.0));
		return true;
	}

private:
	PinholeCamera cam_;
	WaterOptics water_;
	uint32_t seed_;
	double cam_depth_m_, floor_depth_m_;
	cv::Mat bg_direct_; // CV_32FC3: the background's direct light, not yet scattered
	cv::Mat bg_e_;	    // CV_32F: its unscattered fraction, exp(-turbidity d)
	cv::Mat bg_veil_;   // CV_32FC3
	cv::Mat bg_final_;  // CV_8UC3: the whole frame through the current sensor
	bool have_sensor_ = false;
	SensorModel sensor_{};

	static cv::Vec3d normalize(const cv::Vec3d &v) { return v * (1.0 / cv::norm(v)); }
	static cv::Matx33d rot_x(double deg)
	{
		const double a = deg * CV_PI / 180, c = std::cos(a), s = std::sin(a);
		return cv::Matx33d(1, 0, 0, 0, c, -s, 0, s, c);
	}
	static cv::Matx33d rot_y(double deg)
	{
		const double a = deg * CV_PI / 180, c = std::cos(a), s = std::sin(a);
		return cv::Matx33d(c, 0, s, 0, 1, 0, -s, 0, c);
	}
	static cv::Matx33d rot_z(double deg)
	{
		const double a = deg * CV_PI / 180, c = std::cos(a), s = std::sin(a);
		return cv::Matx33d(c, -s, 0, s, c, 0, 0, 0, 1);
	}
	// The smallest rotation taking the optical axis to ray: a card at R = face(ray) is square on
	// to its line of sight, its print towards the camera.
	static cv::Matx33d face(const cv::Vec3d &ray)
	{
		const cv::Vec3d z(0, 0, 1);
		const cv::Vec3d axis = z.cross(ray);
		const double s = cv::norm(axis), c = z.dot(ray);
		if (s < 1e-12)
			return cv::Matx33d::eye();
		// Rodrigues: R = I + sin(a) K + (1 - cos(a)) K^2, K the unit axis' cross-product matrix.
		const cv::Vec3d k = axis * (1 / s);
		const cv::Matx33d K(0, -k[2], k[1], k[2], 0, -k[0], -k[1], k[0], 0);
		return cv::Matx33d::eye() + K * s + K * K * (1 - c);
	}
	double veil_k(int k) const
	{
		return water_.backscatter_bgr[k] * water_.surface_light *
		       std::exp(-water_.attenuation_bgr_per_m[k] * cam_depth_m_);
	}

	cv::Mat scatter(const cv::Mat &direct, const cv::Mat &e) const
	{
		const double sigma = cam_.fx * kForwardScatterRad;
		cv::Mat g;
		cv::GaussianBlur(direct, g, cv::Size(), sigma);
		cv::Mat e3;
		cv::merge(std::vector<cv::Mat>{e, e, e}, e3);
		return direct.mul(e3) + g.mul(cv::Scalar::all(1) - e3);
	}
	cv::Mat scatter_uniform(const cv::Mat &direct, float e) const
	{
		const double sigma = cam_.fx * kForwardScatterRad;
		cv::Mat g;
		cv::GaussianBlur(direct, g, cv::Size(), sigma);
		return direct * e + g * (1 - e);
	}

	// Defocus, motion blur, noise and 8 bits (rad, float BGR, is overwritten).
	static cv::Mat sensor_apply(cv::Mat &rad, const SensorModel &s, uint32_t seed)
	{
		if (s.blur_sigma_px > 0)
			cv::GaussianBlur(rad, rad, cv::Size(), s.blur_sigma_px);
		if (s.motion_px >= 1) {
			const int n = 2 * (int)std::ceil(s.motion_px / 2) + 1;
			cv::Mat k = cv::Mat::zeros(n, n, CV_32F);
			const double a = s.motion_deg * CV_PI / 180, c = n / 2;
			// A line of length motion_px through the kernel's centre, deposited bilinearly.
			for (double t = -0.5 * s.motion_px; t <= 0.5 * s.motion_px + 1e-9; t += 0.05) {
				const double x = c + t * std::cos(a), y = c + t * std::sin(a);
				const int x0 = std::clamp((int)std::floor(x), 0, n - 2), y0 = std::clamp((int)std::floor(y), 0, n - 2);
				const float fx = (float)(x - x0), fy = (float)(y - y0);
				k.at<float>(y0, x0) += (1 - fx) * (1 - fy);
				k.at<float>(y0, x0 + 1) += fx * (1 - fy);
				k.at<float>(y0 + 1, x0) += (1 - fx) * fy;
				k.at<float>(y0 + 1, x0 + 1) += fx * fy;
			}
			k /= cv::sum(k)[0];
			cv::filter2D(rad, rad, -1, k);
		}
		if (s.noise_sigma > 0) {
			cv::Mat n(rad.size(), CV_32FC3);
			cv::RNG rng(0x9e3779b97f4a7c15ull ^ seed);
			rng.fill(n, cv::RNG::NORMAL, 0, s.noise_sigma);
			rad += n;
		}
		cv::Mat out;
		rad.convertTo(out, CV_8UC3);
		return out;
	}

	void ensure_sensor(const SensorModel &s)
	{
		if (have_sensor_ && s.blur_sigma_px == sensor_.blur_sigma_px && s.motion_px == sensor_.motion_px &&
		    s.motion_deg == sensor_.motion_deg && s.noise_sigma == sensor_.noise_sigma)
			return;
		cv::Mat rad = scatter(bg_direct_, bg_e_);
		rad += bg_veil_;
		bg_final_ = sensor_apply(rad, s, seed_ * 2654435761u + 1);
		sensor_ = s;
		have_sensor_ = true;
	}

	// The background: albedo and distance per pixel (sand floor, clutter, open water), then
	// its direct light, unscattered fraction and veil.
	void build_background()
	{
		const int Wd = cam_.width, Ht = cam_.height;
		cv::RNG rng(seed_ * 747796405u + 2891336453u);
		// The floor's texture in floor coordinates: x across (-16..16 m), z ahead (0..64 m).
		constexpr double kTexX0 = -16, kTexX1 = 16, kTexZ1 = 64;
		constexpr int kTex = 1024;
		cv::Mat tex(kTex, kTex, CV_32F, cv::Scalar(0));
		for (int octave = 16; octave <= 512; octave *= 4) { // value noise: blobs of sand and silt
			cv::Mat n(octave, octave, CV_32F);
			rng.fill(n, cv::RNG::UNIFORM, -1, 1);
			cv::Mat up;
			cv::resize(n, up, tex.size(), 0, 0, cv::INTER_CUBIC);
			tex += up * (0.10 * std::sqrt(16.0 / octave));
		}
		for (int y = 0; y < kTex; y++) { // ripples, about 35 cm apart, across the view
			float *t = tex.ptr<float>(y);
			const double z = kTexZ1 * y / kTex;
			for (int x = 0; x < kTex; x++) {
				const double xm = kTexX0 + (kTexX1 - kTexX0) * x / kTex;
				t[x] += (float)(0.06 * std::sin(2 * CV_PI * z / 0.35 + 0.8 * std::sin(xm * 0.7)));
			}
		}
		tex += 0.5;
		auto tex_pt = [&](double xm, double zm) {
			return cv::Point((int)((xm - kTexX0) / (kTexX1 - kTexX0) * kTex), (int)(zm / kTexZ1 * kTex));
		};
		for (int i = 0; i < 60; i++) { // stones, dark or pale
			const double xm = rng.uniform(-8.0, 8.0), zm = rng.uniform(1.0, 30.0), r = rng.uniform(0.05, 0.4);
			cv::ellipse(tex, tex_pt(xm, zm),
				    cv::Size(std::max(1, (int)(r / 32 * kTex)), std::max(1, (int)(r / 64 * kTex))),
				    rng.uniform(0.0, 180.0), 0, 360, cv::Scalar(rng.uniform(0.1, 0.9)), cv::FILLED);
		}
		for (int i = 0; i < 6; i++) { // boxes and slabs with sharp corners
			const double xm = rng.uniform(-6.0, 6.0), zm = rng.uniform(2.0, 20.0), s = rng.uniform(0.2, 0.8);
			const cv::Point c = tex_pt(xm, zm);
			const cv::Size2f sz((float)(s / 32 * kTex), (float)(s * rng.uniform(0.5, 1.5) / 64 * kTex));
			cv::Point2f p[4];
			cv::RotatedRect(cv::Point2f(c), sz, (float)rng.uniform(0.0, 90.0)).points(p);
			std::vector<cv::Point> poly(p, p + 4);
			cv::fillConvexPoly(tex, poly, cv::Scalar(i % 2 ? 0.08 : 0.9));
		}
		cv::line(tex, tex_pt(-10, 3), tex_pt(7, 40), cv::Scalar(0.15), 2); // a rope
		cv::GaussianBlur(tex, tex, cv::Size(), 0.7);

		cv::Mat albedo(Ht, Wd, CV_32F), dist(Ht, Wd, CV_32F), depth(Ht, Wd, CV_32F);
		cv::Mat mapx(Ht, Wd, CV_32F), mapy(Ht, Wd, CV_32F);
		const double drop = floor_depth_m_ - cam_depth_m_; // the floor, below the camera
		constexpr double kFar = 60;			     // beyond this, only veil
		for (int v = 0; v < Ht; v++)
			for (int u = 0; u < Wd; u++) {
				const double dx = (u - cam_.cx) / cam_.fx, dy = (v - cam_.cy) / cam_.fy;
				const double t = dy > 1e-6 ? drop / dy : 1e9;
				const double dd = t * std::sqrt(dx * dx + dy * dy + 1);
				const bool floor = dd < kFar;
				mapx.at<float>(v, u) = floor ? (float)((t * dx - kTexX0) / (kTexX1 - kTexX0) * kTex) : -10.f;
				mapy.at<float>(v, u) = floor ? (float)(t / kTexZ1 * kTex) : -10.f;
				dist.at<float>(v, u) = floor ? (float)dd : -1.f; // -1: open water
				depth.at<float>(v, u) = (float)floor_depth_m_;
			}
		cv::remap(tex, albedo, mapx, mapy, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
		// Floating things in the water column: debris, a fish's dark flank, a pale slab.
		for (int i = 0; i < 10; i++) {
			const double dm = rng.uniform(3.0, 12.0);
			const cv::Point c(rng.uniform(0, Wd), rng.uniform(0, Ht * 2 / 3));
			const int s = std::max(3, (int)(cam_.fx * rng.uniform(0.1, 0.5) / dm));
			const float a = (float)rng.uniform(0.05, 0.9);
			cv::Mat m(Ht, Wd, CV_8U, cv::Scalar(0));
			if (i % 3 == 0)
				cv::circle(m, c, s / 2, cv::Scalar(255), cv::FILLED);
			else if (i % 3 == 1)
				cv::rectangle(m, cv::Rect(c.x, c.y, s, s), cv::Scalar(255), cv::FILLED);
			else
				cv::line(m, c, c + cv::Point(3 * s, s / 2), cv::Scalar(255), std::max(1, s / 8));
			albedo.setTo(a, m);
			dist.setTo((float)dm, m);
			depth.setTo((float)cam_depth_m_, m);
		}

		bg_direct_.create(Ht, Wd, CV_32FC3);
		bg_veil_.create(Ht, Wd, CV_32FC3);
		bg_e_.create(Ht, Wd, CV_32F);
		const double tint_bgr[3] = {0.80, 0.95, 1.0}; // yellowish sand
		for (int v = 0; v < Ht; v++)
			for (int u = 0; u < Wd; u++) {
				const double dd = dist.at<float>(v, u), a = std::clamp((double)albedo.at<float>(v, u), 0.0, 1.0);
				const bool open = dd < 0;
				// Looking up, the open water is brighter (the simulator's veil does the same).
				const double dy = (v - cam_.cy) / cam_.fy;
				const double up = open ? 1 + 0.3 * std::clamp(-dy, 0.0, 1.0) : 1.0;
				cv::Vec3f dir, vl;
				for (int k = 0; k < 3; k++) {
					const double ck = water_.attenuation_bgr_per_m[k];
					dir[k] = open ? 0.f
						      : (float)(a * tint_bgr[k] * 255 * water_.surface_light *
								std::exp(-ck * (depth.at<float>(v, u) + dd)));
					vl[k] = (float)(veil_k(k) * up *
							(open ? 1.0 : 1 - std::exp(-(ck + water_.turbidity_per_m) * dd)));
				}
				bg_direct_.at<cv::Vec3f>(v, u) = dir;
				bg_veil_.at<cv::Vec3f>(v, u) = vl;
				bg_e_.at<float>(v, u) = open ? 0.f : (float)std::exp(-water_.turbidity_per_m * dd);
			}
	}
};

// ---- truth helpers ---------------------------------------------------------------------------

// Mean and largest distance between detected and true corners (same order).
inline void corner_errors(const std::array<cv::Point2f, 4> &got, const std::array<cv::Point2f, 4> &truth, double &mean_px,
			  double &max_px)
{
	mean_px = max_px = 0;
	for (int i = 0; i < 4; i++) {
		const double e = cv::norm(got[i] - truth[i]);
		mean_px += e / 4;
		max_px = std::max(max_px, e);
	}
}

} // namespace dbtest

#endif
