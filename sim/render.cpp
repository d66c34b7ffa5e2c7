// SPDX-License-Identifier: Apache-2.0
//
// How a frame is made (docs/simulator.md, "Camera"):
//  1. Background, one ray per pixel: the ray directions are fixed in the camera frame, so a ray
//     in the world is xu * C0 + yv * C1 + C2 (the columns of R_cam_to_world; xu, yv per column
//     and row, their norm per pixel, all precomputed).  Each ray is cut with the few planes of
//     the world (pool floor, walls, surface; sand floor and beach slope; sky), the hit is
//     textured procedurally (tiles, lane lines, sand ripples, Snell's window) and coloured by
//     the water:  c = albedo * L * exp(-c_k (depth + d)) + B_k * (1 - exp(-(c_k + turb) d))
//     (direct light falling off with the depth of the hit and along the path d, then the veil),
//     both exponentials from look-up tables.
//  2. Objects (diver parts, the card, targets), sorted far to near and painted over (painter's
//     algorithm, no depth buffer: objects are assumed to be in open water, not in the floor).
//     Ellipsoids are projected exactly (dual quadric -> image conic) and filled with cv::ellipse;
//     cards are their marker texture warped with cv::warpPerspective into the card's quad.  Each
//     object is coloured by the water for the distance and depth of its centre.
//  3. Motion blur: the image is averaged along the image-plane flow of the centre ray over the
//     exposure (uniform over the image), then vignetting and additive Gaussian noise.
// The ground truth comes from the same projections in double precision.
#include "render.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <utility>

#include <opencv2/aruco.hpp>
#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/imgproc.hpp>

namespace db::sim {

namespace {

constexpr int kLutSize = 8192;
constexpr float kLutStep_m = 0.0125f;	 // 102 m of path: beyond it the veil is complete
constexpr int kCausticTex = 256;	 // texels per side of the periodic caustic tile
constexpr float kCausticTile_m = 2.0f;	 // tunable: size of the caustic cells' period
constexpr float kCausticStrength = 1.1f; // tunable: peak extra light of a caustic ridge
constexpr double kCausticDepth_m = 2.5;	 // tunable: caustics fade as exp(-depth / this)
constexpr double kWaterIndex = 1.333;
constexpr double kNear_m = 0.05;   // parts closer than this to the camera are skipped
constexpr double kCardScale = 1.5; // card side / marker side: a quarter-side quiet zone
constexpr int kCardLevels = 4;	   // texture mip levels of a card
constexpr int kMaxParts = 24;
constexpr int kDiverParts = 12;	   // a further diver (Scene::divers): 11 parts, no card
constexpr int kShaftTex = 1024;	   // texels of the periodic sun-shaft profile (glare)

struct V3 {
	double x, y, z;
};
V3 operator+(V3 a, V3 b)
{
	return {a.x + b.x, a.y + b.y, a.z + b.z};
}
V3 operator-(V3 a, V3 b)
{
	return {a.x - b.x, a.y - b.y, a.z - b.z};
}
V3 operator*(double s, V3 a)
{
	return {s * a.x, s * a.y, s * a.z};
}
double dot(V3 a, V3 b)
{
	return a.x * b.x + a.y * b.y + a.z * b.z;
}
V3 cross(V3 a, V3 b)
{
	return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
double norm(V3 a)
{
	return std::sqrt(dot(a, a));
}
V3 unit(V3 a)
{
	const double n = norm(a);
	return n > 0 ? (1 / n) * a : V3{1, 0, 0};
}

inline uint8_t sat8(float v)
{
	return (uint8_t)(int)(std::min(std::max(v, 0.0f), 255.0f) + 0.5f);
}

uint64_t splitmix64(uint64_t x)
{
	x += 0x9e3779b97f4a7c15ull;
	x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
	x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
	return x ^ (x >> 31);
}

// A projected ellipse: centre, shape matrix M ((x - c)^T M^-1 (x - c) = 1).
struct Ellipse2 {
	double cx, cy, m11, m12, m22;
};

enum class PartKind { Ellipsoid, Card, Board };

struct Part {
	PartKind kind;
	V3 c;	       // centre (world)
	V3 a[3];       // ellipsoid semi-axis vectors; card/board: right, down (half sides), normal
	double alb[3]; // albedo, BGR 0..1
	bool diver;    // a part of the diver's body (the card is not, but counts in its box)
	int target;    // index in Scene::targets, or -1
	// filled while drawing
	double dist;
	bool drawn;
	Ellipse2 e;
	double box[4];	  // x0 y0 x1 y1, unclipped
	cv::Point2f q[4]; // card/board: the projected corners
	bool in_image;	  // some of the outline is inside the image
	double vis[4];	  // x0 y0 x1 y1 of the outline's part inside the image
};

struct CardTex {
	cv::Mat level[kCardLevels];  // CV_8UC3 grey texture, card_px >> L
	cv::Mat tinted[kCardLevels]; // per-frame coloured copy
	int card_px = 0, marker_px = 0;
};

} // namespace

int render_dictionary_id(const std::string &name)
{
	static const std::pair<const char *, int> names[] = {
	    {"DICT_4X4_50", cv::aruco::DICT_4X4_50},
	    {"DICT_4X4_100", cv::aruco::DICT_4X4_100},
	    {"DICT_4X4_250", cv::aruco::DICT_4X4_250},
	    {"DICT_4X4_1000", cv::aruco::DICT_4X4_1000},
	    {"DICT_5X5_50", cv::aruco::DICT_5X5_50},
	    {"DICT_5X5_100", cv::aruco::DICT_5X5_100},
	    {"DICT_5X5_250", cv::aruco::DICT_5X5_250},
	    {"DICT_5X5_1000", cv::aruco::DICT_5X5_1000},
	    {"DICT_6X6_50", cv::aruco::DICT_6X6_50},
	    {"DICT_6X6_100", cv::aruco::DICT_6X6_100},
	    {"DICT_6X6_250", cv::aruco::DICT_6X6_250},
	    {"DICT_6X6_1000", cv::aruco::DICT_6X6_1000},
	    {"DICT_7X7_50", cv::aruco::DICT_7X7_50},
	    {"DICT_7X7_100", cv::aruco::DICT_7X7_100},
	    {"DICT_7X7_250", cv::aruco::DICT_7X7_250},
	    {"DICT_7X7_1000", cv::aruco::DICT_7X7_1000},
	    {"DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL},
	    {"DICT_APRILTAG_16h5", cv::aruco::DICT_APRILTAG_16h5},
	    {"DICT_APRILTAG_25h9", cv::aruco::DICT_APRILTAG_25h9},
	    {"DICT_APRILTAG_36h10", cv::aruco::DICT_APRILTAG_36h10},
	    {"DICT_APRILTAG_36h11", cv::aruco::DICT_APRILTAG_36h11},
	};
	for (const auto &n : names)
		if (name == n.first)
			return n.second;
	return -1;
}

bool render_card_texture(const std::string &dictionary, int id, int marker_px, int card_px,
			 cv::Mat &out_gray)
{
	const int d = render_dictionary_id(dictionary);
	if (d < 0 || card_px < marker_px || (card_px - marker_px) % 2)
		return false;
	cv::Ptr<cv::aruco::Dictionary> dict =
	    cv::aruco::getPredefinedDictionary((cv::aruco::PREDEFINED_DICTIONARY_NAME)d);
	if (id < 0 || id >= dict->bytesList.rows)
		return false;
	cv::Mat marker;
	cv::aruco::drawMarker(dict, id, marker_px, marker, 1);
	out_gray.create(card_px, card_px, CV_8UC1);
	out_gray.setTo(255);
	const int q = (card_px - marker_px) / 2;
	marker.copyTo(out_gray(cv::Rect(q, q, marker_px, marker_px)));
	return true;
}

struct Renderer::Impl {
	CameraModel cam;
	World world;
	Scene scene;
	RenderOptions opt;
	uint64_t seed;

	// per-pixel rays (camera frame, unnormalised (xu, yv, 1)) and their norms; rows padded to
	// Wpad (a multiple of 16) for the vectorised row passes
	int Wpad = 0;
	std::vector<float> xu, yv, ray_norm_pad, inv_norm_pad;
	std::vector<float> row_dx, row_dy, row_dz, row_t, row_what, row_fp, row_ifp;
	std::vector<float> row_alb[3], row_l0, row_l1, row_vg, row_se, row_sf, row_caus;
	std::vector<int> row_c1, row_c2;
	std::vector<uint8_t> row_out;
	// water look-up rows of 4 floats (B, G, R, 0) per kLutStep_m of path:
	std::vector<float> lut4_direct; // 255 * surface_light * exp(-c_k s), s = depth + d
	std::vector<float> lut4_veil;	// 1 - exp(-(c_k + turb) d), times the frame's veil colour
	std::vector<uint8_t> caustic;	// kCausticTex^2, periodic
	std::vector<int8_t> noise;	// 2 * W * H * 3 Gaussian samples
	std::vector<uint16_t> gain;	// vignetting, Q8, per byte
	cv::Mat blur_acc;		// CV_16UC3, one row
	cv::Mat blur_src;
	std::map<std::pair<std::string, int>, CardTex> cards;
	Part parts[kMaxParts + 2];
	std::vector<Part> target_parts;
	std::vector<Part> extra_parts; // kDiverParts per Scene::divers entry
	int extra_n[8] = {};	       // parts used by each further diver this frame (first 8 reported)
	cv::Mat glare_layer;	       // CV_8UC3, the glare drawn before it is added (glare on only)
	std::vector<float> shaft_tex;  // kShaftTex, periodic 0..1 profile of the sun shafts
	double light = 1;	       // this frame's Scene::light factor
	double lut_light = 1;	       // the factor lut4_direct was made with
	std::vector<Part *> order;

	// the frame being drawn
	V3 o;		// camera centre
	double Rwc[9];	// world -> camera
	double veil[3]; // B_k for this frame
	float veil_f[3];

	Impl(const CameraModel &c, const World &w, const Scene &s, uint64_t sd,
	     const RenderOptions &op)
	    : cam(c), world(w), scene(s), opt(op), seed(sd)
	{
		const int W = cam.width, H = cam.height;
		Wpad = (W + 15) / 16 * 16;
		xu.resize(Wpad);
		yv.resize(H);
		ray_norm_pad.resize((size_t)Wpad * H);
		inv_norm_pad.resize((size_t)Wpad * H);
		for (std::vector<float> *r :
		     {&row_dx, &row_dy, &row_dz, &row_t, &row_what, &row_fp, &row_ifp, &row_alb[0],
		      &row_alb[1], &row_alb[2], &row_l0, &row_l1, &row_vg, &row_se, &row_sf,
		      &row_caus})
			r->resize(Wpad);
		for (std::vector<int> *r : {&row_c1, &row_c2})
			r->resize(Wpad);
		row_out.resize(3 * (size_t)Wpad);
		for (int u = 0; u < Wpad; u++)
			xu[u] = (float)((u - cam.cx) / cam.fx);
		for (int v = 0; v < H; v++)
			yv[v] = (float)((v - cam.cy) / cam.fy);
		for (int v = 0; v < H; v++)
			for (int u = 0; u < Wpad; u++) {
				const double n =
				    std::sqrt((double)xu[u] * xu[u] + (double)yv[v] * yv[v] + 1.0);
				ray_norm_pad[(size_t)v * Wpad + u] = (float)n;
				inv_norm_pad[(size_t)v * Wpad + u] = (float)(1 / n);
			}

		const Optics &op2 = world.optics;
		lut4_direct.assign(4 * kLutSize, 0.f);
		lut4_veil.assign(4 * kLutSize, 0.f);
		for (int i = 0; i < kLutSize; i++) {
			const double s_m = i * (double)kLutStep_m;
			for (int k = 0; k < 3; k++) {
				const double ck = op2.attenuation_bgr_per_m[k];
				lut4_direct[4 * i + k] =
				    (float)(255 * op2.surface_light * lut_light * std::exp(-ck * s_m));
				lut4_veil[4 * i + k] =
				    (float)(1 - std::exp(-(ck + op2.turbidity_per_m) * s_m));
			}
		}

		// Caustic tile: bright ridges where a sum of four periodic waves crosses zero.
		caustic.resize(kCausticTex * kCausticTex);
		static const int waves[4][2] = {{3, 1}, {-1, 4}, {2, -3}, {5, 2}};
		static const double phase[4] = {0.3, 1.7, 4.1, 2.6};
		for (int y = 0; y < kCausticTex; y++)
			for (int x = 0; x < kCausticTex; x++) {
				double v = 0;
				for (int i = 0; i < 4; i++)
					v += std::sin(2 * M_PI *
							  (waves[i][0] * x + waves[i][1] * y) /
							  kCausticTex +
						      phase[i]);
				const double r = 1 - std::fabs(v) / 4;
				caustic[y * kCausticTex + x] =
				    (uint8_t)std::lround(255 * std::pow(r, 8));
			}

		// Noise table: filled once from the seed; each frame starts at a seeded offset.
		const size_t n = (size_t)W * H * 3;
		if (opt.noise && cam.noise_sigma > 0) {
			noise.resize(2 * n);
			cv::Mat nf(1, (int)(2 * n), CV_32F);
			cv::RNG rng(sd ? sd : 1);
			rng.fill(nf, cv::RNG::NORMAL, 0, cam.noise_sigma);
			const float *f = nf.ptr<float>(0);
			for (size_t i = 0; i < 2 * n; i++)
				noise[i] =
				    (int8_t)std::max(-127.f, std::min(127.f, std::round(f[i])));
		}

		gain.resize(n);
		const double rc2 = cam.cx * cam.cx + cam.cy * cam.cy;
		for (int v = 0; v < H; v++)
			for (int u = 0; u < W; u++) {
				const double r2 =
				    ((u - cam.cx) * (u - cam.cx) + (v - cam.cy) * (v - cam.cy)) /
				    rc2;
				const double g = opt.vignetting ? 1 - cam.vignetting * r2 : 1;
				const uint16_t q = (uint16_t)std::lround(256 * std::max(0.0, g));
				for (int k = 0; k < 3; k++)
					gain[((size_t)v * W + u) * 3 + k] = q;
			}
		blur_acc.create(1, W, CV_16UC3);
		blur_src.create(H, W, CV_8UC3);

		for (const CardShow &cs : scene.cards)
			card_texture(cs.dictionary, cs.id);
		target_parts.resize(scene.targets.size());
		extra_parts.resize((size_t)kDiverParts * scene.divers.size());
		order.reserve(kMaxParts + 2 + scene.targets.size() + extra_parts.size());
		if (scene.glare.strength > 0) {
			glare_layer.create(H, W, CV_8UC3);
			shaft_tex.resize(kShaftTex);
			// a few soft sheets of different widths: a sum of raised cosines, sharpened
			static const int freq[3] = {3, 7, 11};
			static const double ph[3] = {0.4, 2.1, 5.0};
			for (int i = 0; i < kShaftTex; i++) {
				double v = 0;
				for (int j = 0; j < 3; j++)
					v += 0.5 + 0.5 * std::cos(2 * M_PI * freq[j] * i / kShaftTex + ph[j]);
				shaft_tex[i] = (float)std::pow(v / 3, 4);
			}
		}
	}

	CardTex *card_texture(const std::string &dict, int id)
	{
		auto key = std::make_pair(dict, id);
		auto it = cards.find(key);
		if (it != cards.end())
			return it->second.card_px ? &it->second : nullptr;
		CardTex &t = cards[key];
		const int d = render_dictionary_id(dict);
		if (d < 0)
			return nullptr;
		const int bits =
		    cv::aruco::getPredefinedDictionary((cv::aruco::PREDEFINED_DICTIONARY_NAME)d)
			->markerSize +
		    2;
		// 32 texels per bit at level 0, so every level down to 4 per bit stays a whole
		// number
		const int marker_px = bits * 32;
		const int q = marker_px / 4;
		cv::Mat g;
		if (!render_card_texture(dict, id, marker_px, marker_px + 2 * q, g))
			return nullptr;
		t.card_px = g.cols;
		t.marker_px = marker_px;
		cv::Mat g3;
		cv::cvtColor(g, g3, cv::COLOR_GRAY2BGR);
		t.level[0] = g3;
		for (int L = 1; L < kCardLevels; L++)
			cv::resize(t.level[L - 1], t.level[L], cv::Size(), 0.5, 0.5,
				   cv::INTER_AREA);
		for (int L = 0; L < kCardLevels; L++)
			t.tinted[L].create(t.level[L].size(), CV_8UC3);
		return &t;
	}

	// ---- camera ----------------------------------------------------------------------------
	V3 to_cam(V3 p) const
	{
		const V3 d = p - o;
		return {Rwc[0] * d.x + Rwc[1] * d.y + Rwc[2] * d.z,
			Rwc[3] * d.x + Rwc[4] * d.y + Rwc[5] * d.z,
			Rwc[6] * d.x + Rwc[7] * d.y + Rwc[8] * d.z};
	}
	V3 rot_cam(V3 d) const
	{
		return {Rwc[0] * d.x + Rwc[1] * d.y + Rwc[2] * d.z,
			Rwc[3] * d.x + Rwc[4] * d.y + Rwc[5] * d.z,
			Rwc[6] * d.x + Rwc[7] * d.y + Rwc[8] * d.z};
	}
	bool project(V3 p, double &u, double &v) const
	{
		const V3 c = to_cam(p);
		if (c.z < kNear_m)
			return false;
		u = cam.fx * c.x / c.z + cam.cx;
		v = cam.fy * c.y / c.z + cam.cy;
		return true;
	}

	// Exact outline of an ellipsoid c + A s, |s| <= 1: the dual quadric projects to the dual
	// conic K (c c^T - A A^T) K^T (camera frame).  False if any of it is nearer than kNear_m.
	bool project_ellipsoid(const Part &p, Ellipse2 &e) const
	{
		const V3 c = to_cam(p.c);
		const V3 a[3] = {rot_cam(p.a[0]), rot_cam(p.a[1]), rot_cam(p.a[2])};
		const double zext = std::sqrt(a[0].z * a[0].z + a[1].z * a[1].z + a[2].z * a[2].z);
		if (c.z - zext < kNear_m)
			return false;
		const double cc[3] = {c.x, c.y, c.z};
		double N[3][3];
		for (int r = 0; r < 3; r++)
			for (int q = 0; q < 3; q++) {
				const double ar[3] = {a[0].x, a[0].y, a[0].z},
					     br[3] = {a[1].x, a[1].y, a[1].z},
					     cr[3] = {a[2].x, a[2].y, a[2].z};
				N[r][q] =
				    cc[r] * cc[q] - (ar[r] * ar[q] + br[r] * br[q] + cr[r] * cr[q]);
			}
		// C = K N K^T with K = [fx 0 cx; 0 fy cy; 0 0 1]
		const double fx = cam.fx, fy = cam.fy, px = cam.cx, py = cam.cy;
		const double C33 = N[2][2];
		const double C13 = fx * N[0][2] + px * N[2][2];
		const double C23 = fy * N[1][2] + py * N[2][2];
		const double C11 = fx * fx * N[0][0] + 2 * fx * px * N[0][2] + px * px * N[2][2];
		const double C22 = fy * fy * N[1][1] + 2 * fy * py * N[1][2] + py * py * N[2][2];
		const double C12 =
		    fx * fy * N[0][1] + fx * py * N[0][2] + px * fy * N[1][2] + px * py * N[2][2];
		e.cx = C13 / C33;
		e.cy = C23 / C33;
		e.m11 = e.cx * e.cx - C11 / C33;
		e.m22 = e.cy * e.cy - C22 / C33;
		e.m12 = e.cx * e.cy - C12 / C33;
		return e.m11 > 0 && e.m22 > 0;
	}

	// ---- water ---------------------------------------------------------------------------
	static int lut_index(double s_m)
	{
		const double i = s_m / kLutStep_m;
		return i <= 0 ? 0 : i >= kLutSize - 1 ? kLutSize - 1 : (int)i;
	}
	// Colour of a flat-shaded object of albedo alb with centre at p, seen from the camera.
	void object_colour(const double alb[3], V3 p, double shade, double out[3]) const
	{
		const double d = norm(p - o);
		const double depth = std::max(0.0, -p.z);
		double d_water = d;
		if (o.z > 0) // camera in air: only the part of the path under water counts
			d_water = p.z < 0 ? d * depth / (depth + o.z) : 0;
		const Optics &op = world.optics;
		for (int k = 0; k < 3; k++) {
			const double ck = op.attenuation_bgr_per_m[k];
			const double direct =
			    255 * op.surface_light * light * std::exp(-ck * (depth + d_water));
			const double v = 1 - std::exp(-(ck + op.turbidity_per_m) * d_water);
			out[k] = std::min(255.0, alb[k] * shade * direct + veil[k] * v);
		}
	}

	// ---- background ----------------------------------------------------------------------
	// Pass 1 of a row, the ray-plane cuts, written as fixed blocks of 8 with selects so the
	// compiler vectorises it (divisions included): hit parameter t, what was hit (0 nothing,
	// 1 floor, 2 wall x, 3 wall y, 4 surface), the pixel's footprint on the surface (m) and its
	// inverse.  Rows are padded to a multiple of 16.
	struct RowCut {
		float A_floor, g, oz, ox, oy, x0, x1, yw, fx;
		// beach (cut_row<., true>): also the plane z = s (x - shore), A_slope = s (ox -
		// shore) - oz
		float A_slope, s_slope;
	};
	template <bool kWalls, bool kSlope> void cut_row(int v, const float C[9], const RowCut &rc)
	{
		// OpenCV's universal intrinsics (SSE, NEON, or plain C++): the compiler will not
		// if-convert float compares under the default -ftrapping-math.
		using cv::v_float32x4;
		const float bx = yv[v] * C[1] + C[2], by = yv[v] * C[4] + C[5],
			    bz = yv[v] * C[7] + C[8];
		const float *nrm = &ray_norm_pad[(size_t)v * Wpad];
		const v_float32x4 eps = cv::v_setall_f32(1e-7f), neps = cv::v_setall_f32(-1e-7f);
		const v_float32x4 inf = cv::v_setall_f32(1e30f), zero = cv::v_setzero_f32();
		const v_float32x4 vbx = cv::v_setall_f32(bx), vby = cv::v_setall_f32(by),
				  vbz = cv::v_setall_f32(bz);
		const v_float32x4 c0 = cv::v_setall_f32(C[0]), c3 = cv::v_setall_f32(C[3]),
				  c6 = cv::v_setall_f32(C[6]);
		const v_float32x4 g = cv::v_setall_f32(rc.g), Af = cv::v_setall_f32(rc.A_floor);
		const v_float32x4 As = cv::v_setall_f32(rc.A_slope),
				  ss = cv::v_setall_f32(rc.s_slope);
		const v_float32x4 moz = cv::v_setall_f32(-rc.oz);
		const v_float32x4 wx1 = cv::v_setall_f32(rc.x1 - rc.ox),
				  wx0 = cv::v_setall_f32(rc.ox - rc.x0);
		const v_float32x4 wy1 = cv::v_setall_f32(rc.yw - rc.oy),
				  wy0 = cv::v_setall_f32(rc.yw + rc.oy);
		const v_float32x4 one = cv::v_setall_f32(1.f), two = cv::v_setall_f32(2.f),
				  three = cv::v_setall_f32(3.f);
		const v_float32x4 four = cv::v_setall_f32(4.f), k05 = cv::v_setall_f32(0.05f),
				  vfx = cv::v_setall_f32(rc.fx);
		for (int u = 0; u < Wpad; u += 4) {
			const v_float32x4 x = cv::v_load(&xu[u]);
			const v_float32x4 dx = vbx + x * c0, dy = vby + x * c3, dz = vbz + x * c6;
			const v_float32x4 den = dz + g * dx;
			const v_float32x4 hf = den < neps;
			v_float32x4 t = cv::v_select(hf, Af / cv::v_min(den, neps), inf);
			v_float32x4 what = cv::v_select(hf, one, zero);
			v_float32x4 cosn = zero - den;
			if (kSlope) {
				const v_float32x4 den2 = dz - ss * dx;
				const v_float32x4 t2 = As / cv::v_min(den2, neps);
				const v_float32x4 use = (den2 < neps) & (t2 > zero) & (t2 < t);
				t = cv::v_select(use, t2, t);
				what = cv::v_select(use, one, what);
				cosn = cv::v_select(use, zero - den2, cosn);
			}
			const v_float32x4 tsf = moz / cv::v_max(dz, eps);
			const v_float32x4 hs = (dz > eps) & (tsf < t);
			t = cv::v_select(hs, tsf, t);
			what = cv::v_select(hs, four, what);
			cosn = cv::v_select(hs, dz, cosn);
			if (kWalls) {
				const v_float32x4 adx = cv::v_abs(dx), ady = cv::v_abs(dy);
				const v_float32x4 twx =
				    cv::v_select(dx > zero, wx1, wx0) / cv::v_max(adx, eps);
				const v_float32x4 hx = (adx > eps) & (twx < t);
				t = cv::v_select(hx, twx, t);
				what = cv::v_select(hx, two, what);
				cosn = cv::v_select(hx, adx, cosn);
				const v_float32x4 twy =
				    cv::v_select(dy > zero, wy1, wy0) / cv::v_max(ady, eps);
				const v_float32x4 hy = (ady > eps) & (twy < t);
				t = cv::v_select(hy, twy, t);
				what = cv::v_select(hy, three, what);
				cosn = cv::v_select(hy, ady, cosn);
			}
			const v_float32x4 n = cv::v_load(&nrm[u]);
			const v_float32x4 fp = t * n * n / (vfx * cv::v_max(cosn, k05 * n));
			cv::v_store(&row_dx[u], dx);
			cv::v_store(&row_dy[u], dy);
			cv::v_store(&row_dz[u], dz);
			cv::v_store(&row_t[u], t);
			cv::v_store(&row_what[u], what);
			cv::v_store(&row_fp[u], fp);
			cv::v_store(&row_ifp[u], one / fp);
		}
	}

	// Pass 3 of a row: colour = alb * (L0 + L1 * caustic) * E[se] + vg * F[sf] per channel,
	// with E = 255 L exp(-c s) and F = veil (1 - exp(-(c + turb) s)) from look-up rows of 4
	// floats (B, G, R, 0): one load each.
	// One vector of pixels' shading terms into the row buffers that combine_row() reads.
	void store_shading(int u, const cv::v_float32x4 alb[3], const cv::v_float32x4 &l0, const cv::v_float32x4 &l1,
			   const cv::v_float32x4 &se, const cv::v_float32x4 &sf, const cv::v_float32x4 &vg)
	{
		for (int c = 0; c < 3; c++)
			cv::v_store(&row_alb[c][u], alb[c]);
		cv::v_store(&row_l0[u], l0);
		cv::v_store(&row_l1[u], l1);
		cv::v_store(&row_se[u], se);
		cv::v_store(&row_sf[u], sf);
		cv::v_store(&row_vg[u], vg);
	}

	void combine_row(uint8_t *row)
	{
		using V = cv::v_float32x4;
		const uint8_t *cs = caustic.data();
		const float *E0 = lut4_direct.data(), *F0 = lut4_veil.data();
		const V kc = cv::v_setall_f32(1.0f / (255.0f * 255.0f));
		const V inv_step = cv::v_setall_f32(1.0f / kLutStep_m),
			kmax = cv::v_setall_f32((float)(kLutSize - 1));
		const V zero = cv::v_setzero_f32();
		for (int u = 0; u < Wpad; u += 4) {
			// per-lane scalars for 4 pixels
			const V light =
			    cv::v_load(&row_l0[u]) +
			    cv::v_load(&row_l1[u]) * kc *
				cv::v_cvt_f32(cv::v_int32x4(cs[row_c1[u]] * cs[row_c2[u]],
							    cs[row_c1[u + 1]] * cs[row_c2[u + 1]],
							    cs[row_c1[u + 2]] * cs[row_c2[u + 2]],
							    cs[row_c1[u + 3]] * cs[row_c2[u + 3]]));
			cv::v_store(&row_caus[u], light);
			cv::v_store(&row_c1[u],
				    cv::v_trunc(cv::v_min(
					cv::v_max(cv::v_load(&row_se[u]) * inv_step, zero), kmax)));
			cv::v_store(&row_c2[u],
				    cv::v_trunc(cv::v_min(
					cv::v_max(cv::v_load(&row_sf[u]) * inv_step, zero), kmax)));
		}
		const V veil4 = cv::v_float32x4(veil_f[0], veil_f[1], veil_f[2], 0);
		uint8_t *dst = row_out.data();
		for (int u0 = 0; u0 < Wpad; u0 += 4) {
			cv::v_int32x4 iv[4];
			for (int q = 0; q < 4; q++) {
				const int u = u0 + q;
				const V alb =
				    cv::v_float32x4(row_alb[0][u], row_alb[1][u], row_alb[2][u], 0);
				const V col = alb * cv::v_setall_f32(row_caus[u]) *
						  cv::v_load(E0 + 4 * row_c1[u]) +
					      cv::v_setall_f32(row_vg[u]) * veil4 *
						  cv::v_load(F0 + 4 * row_c2[u]);
				iv[q] = cv::v_round(col);
			}
			cv::v_uint8x16 px =
			    cv::v_pack_u(cv::v_pack(iv[0], iv[1]), cv::v_pack(iv[2], iv[3]));
			uint8_t tmp[16];
			cv::v_store(tmp, px);
			uint8_t *d = dst + 3 * u0;
			for (int q = 0; q < 4; q++) {
				d[3 * q] = tmp[4 * q];
				d[3 * q + 1] = tmp[4 * q + 1];
				d[3 * q + 2] = tmp[4 * q + 2];
			}
		}
		std::memcpy(row, dst, 3 * (size_t)cam.width);
	}

	// Shared vector helpers of the shading passes.
	struct VConst {
		cv::v_float32x4 zero, one, half, inv_step, cc, inv_1mcc, kmax_f;
		cv::v_int32x4 kmax, mask;
		cv::v_float32x4 cs, big, c1a, c1b, c2a, c2b;
	};
	VConst vconst(float ts) const
	{
		constexpr float s = kCausticTex / kCausticTile_m;
		const float cc = (float)std::sqrt(1 - 1 / (kWaterIndex * kWaterIndex));
		VConst k;
		k.zero = cv::v_setzero_f32();
		k.one = cv::v_setall_f32(1.f);
		k.half = cv::v_setall_f32(0.5f);
		k.inv_step = cv::v_setall_f32(1.0f / kLutStep_m);
		k.cc = cv::v_setall_f32(cc);
		k.inv_1mcc = cv::v_setall_f32(1 / (1 - cc));
		k.kmax_f = cv::v_setall_f32((float)(kLutSize - 1));
		k.kmax = cv::v_setall_s32(kLutSize - 1);
		k.mask = cv::v_setall_s32(kCausticTex - 1);
		k.cs = cv::v_setall_f32(s);
		k.big = cv::v_setall_f32((float)(1 << 20));
		// the two caustic layers drift in different directions; layer 2 is 0.77x finer,
		// transposed
		k.c1a = cv::v_setall_f32(0.11f * s * ts);
		k.c1b = cv::v_setall_f32(0.05f * s * ts);
		k.c2a = cv::v_setall_f32(-0.08f * s * ts);
		k.c2b = cv::v_setall_f32(0.09f * s * ts);
		return k;
	}
	static cv::v_float32x4 vcover(cv::v_float32x4 delta, cv::v_float32x4 h, cv::v_float32x4 fp,
				      cv::v_float32x4 ifp, const VConst &k)
	{
		const cv::v_float32x4 lo = cv::v_max(delta - k.half * fp, k.zero - h);
		const cv::v_float32x4 hi = cv::v_min(delta + k.half * fp, h);
		return cv::v_min(cv::v_max((hi - lo) * ifp, k.zero), k.one);
	}
	static cv::v_float32x4 vfrac_centred(cv::v_float32x4 x, const VConst &k) // x - round(x)
	{
		return x - cv::v_cvt_f32(cv::v_floor(x + k.half));
	}
	void vcaustic_index(cv::v_float32x4 a, cv::v_float32x4 b, const VConst &k, int u)
	{
		const cv::v_float32x4 s2 = cv::v_setall_f32(0.77f) * k.cs;
		const cv::v_int32x4 i1 = cv::v_trunc(a * k.cs + k.c1a + k.big) & k.mask;
		const cv::v_int32x4 j1 = cv::v_trunc(b * k.cs + k.c1b + k.big) & k.mask;
		const cv::v_int32x4 i2 = cv::v_trunc(b * s2 + k.c2a + k.big) & k.mask;
		const cv::v_int32x4 j2 = cv::v_trunc(a * s2 + k.c2b + k.big) & k.mask;
		cv::v_store(&row_c1[u], cv::v_shl<8>(j1) | i1);
		cv::v_store(&row_c2[u], cv::v_shl<8>(j2) | i2);
	}
	// Snell's window for surface hits: sky in the cone, else tir_alb over 2 d (or the veil).
	void vsurface(cv::v_float32x4 sm, cv::v_float32x4 up, cv::v_float32x4 d,
		      const float tir_alb[3], cv::v_float32x4 &l0, cv::v_float32x4 &l1,
		      cv::v_float32x4 alb[3], cv::v_float32x4 &se, cv::v_float32x4 &sf,
		      const VConst &k) const
	{
		static const float sky[3] = {1.0f, 0.96f, 0.88f};
		const cv::v_float32x4 win = up > k.cc;
		const cv::v_float32x4 sw = cv::v_max((up - k.cc) * k.inv_1mcc, k.zero);
		const cv::v_float32x4 bright =
		    cv::v_setall_f32(0.45f) + cv::v_setall_f32(0.55f) * cv::v_sqrt(sw);
		const cv::v_float32x4 two_d = d + d;
		for (int c = 0; c < 3; c++) {
			const cv::v_float32x4 in = cv::v_setall_f32(sky[c]) * bright;
			alb[c] = cv::v_select(
			    sm, cv::v_select(win, in, cv::v_setall_f32(tir_alb[c])), alb[c]);
		}
		l0 = cv::v_select(sm, cv::v_select(win, cv::v_setall_f32(0.8f), k.one), l0);
		l1 = cv::v_select(sm, cv::v_select(win, cv::v_setall_f32(0.4f), k.zero), l1);
		se = cv::v_select(sm, cv::v_select(win, d, two_d + k.one), se);
		sf = cv::v_select(sm, cv::v_select(win, d, two_d), sf);
	}

	void background_pool(double t_s, const float C[9], cv::Mat &out)
	{
		using V = cv::v_float32x4;
		const int H = cam.height;
		const float ox = (float)o.x, oy = (float)o.y, oz = (float)o.z, ts = (float)t_s;
		const float x0 = (float)world.pool_start_x_m,
			    x1 = (float)(world.pool_start_x_m + world.pool_length_m);
		const float yw = (float)(0.5 * world.pool_width_m);
		const float g =
		    (float)((world.deep_depth_m - world.shallow_depth_m) / world.pool_length_m);
		const RowCut rc{-(float)world.shallow_depth_m - g * (ox - x0) - oz,
				g,
				oz,
				ox,
				oy,
				x0,
				x1,
				yw,
				(float)cam.fx,
				0,
				0};
		const float tile = (float)world.tile_m, lane = (float)world.lane_spacing_m;
		constexpr float grout_h = 0.005f, lane_h = 0.125f, tee_h = 0.5f;
		static const float tile_alb[3] = {0.86f, 0.80f, 0.66f},
				   grout_alb[3] = {0.55f, 0.55f, 0.52f};
		static const float lane_alb[3] = {0.30f, 0.12f, 0.06f},
				   wall_alb[3] = {0.88f, 0.84f, 0.74f};
		static const float tir_alb[3] = {0.62f, 0.58f,
						 0.48f}; // the tiles mirrored in the surface
		const VConst k = vconst(ts);
		const V vox = cv::v_setall_f32(ox), voy = cv::v_setall_f32(oy),
			voz = cv::v_setall_f32(oz);
		const V vtile = cv::v_setall_f32(tile), vitile = cv::v_setall_f32(1 / tile);
		const V vlane = cv::v_setall_f32(lane), vilane = cv::v_setall_f32(1 / lane),
			vyw = cv::v_setall_f32(yw);
		const V vgh = cv::v_setall_f32(grout_h), vlh = cv::v_setall_f32(lane_h),
			vth = cv::v_setall_f32(tee_h);
		const V lane_lo = cv::v_setall_f32(x0 + 2 - tee_h),
			lane_hi = cv::v_setall_f32(x1 - 2 + tee_h);
		const V tee0 = cv::v_setall_f32(x0 + 2), tee1 = cv::v_setall_f32(x1 - 2);
		const V tee0e = cv::v_setall_f32(x0 + 2 + lane_h),
			tee1e = cv::v_setall_f32(x1 - 2 - lane_h);
		const V one = k.one, two = cv::v_setall_f32(2.f), four = cv::v_setall_f32(4.f);
		const V vkd = cv::v_setall_f32((float)(1 / kCausticDepth_m));
		const V vks = cv::v_setall_f32(world.optics.caustics ? kCausticStrength : 0.f);
		const V k6 = cv::v_setall_f32(1.f / 6);
		for (int v = 0; v < H; v++) {
			cut_row<true, false>(v, C, rc);
			const float *nrm = &ray_norm_pad[(size_t)v * Wpad];
			const float *inrm = &inv_norm_pad[(size_t)v * Wpad];
			for (int u = 0; u < Wpad; u += 4) {
				const V t = cv::v_load(&row_t[u]), what = cv::v_load(&row_what[u]);
				const V dz = cv::v_load(&row_dz[u]);
				const V fp = cv::v_load(&row_fp[u]), ifp = cv::v_load(&row_ifp[u]);
				const V d = t * cv::v_load(&nrm[u]);
				const V hx = vox + t * cv::v_load(&row_dx[u]),
					hy = voy + t * cv::v_load(&row_dy[u]);
				const V hz = voz + t * dz;
				const V isF = what == one, isX = what == two, isS = what == four;
				const V a = cv::v_select(isX, hy, hx);
				const V b = cv::v_select(isF | isS, hy, hz);
				const V ca =
				    vcover(vfrac_centred(a * vitile, k) * vtile, vgh, fp, ifp, k);
				const V cb =
				    vcover(vfrac_centred(b * vitile, k) * vtile, vgh, fp, ifp, k);
				const V cov = ca + cb - ca * cb;
				// lane lines down the middle of each lane, with a T bar 2 m from
				// each end
				const V dl = vfrac_centred((hy + vyw) * vilane - k.half, k) * vlane;
				const V on_lane = isF & (hx > lane_lo) & (hx < lane_hi);
				V cl = vcover(dl, vlh, fp, ifp, k);
				const V near_end = on_lane & ((hx < tee0e) | (hx > tee1e));
				if (cv::v_check_any(near_end)) {
					const V dt = cv::v_select(hx < tee0e, hx - tee0, hx - tee1);
					const V clt =
					    cv::v_max(cl, vcover(dt, vlh, fp, ifp, k) *
							      vcover(dl, vth, fp, ifp, k));
					cl = cv::v_select(near_end, clt, cl);
				}
				cl = cv::v_select(on_lane, cl, k.zero);
				V alb[3];
				for (int c = 0; c < 3; c++) {
					const V base =
					    cv::v_select(isF, cv::v_setall_f32(tile_alb[c]),
							 cv::v_setall_f32(wall_alb[c]));
					const V ag =
					    base + (cv::v_setall_f32(grout_alb[c]) - base) * cov;
					alb[c] = ag + (cv::v_setall_f32(lane_alb[c]) - ag) * cl;
				}
				const V depth = cv::v_max(k.zero - hz, k.zero);
				// caustics fade with depth: 1 / (1 + y + y^2/2 + y^3/6) ~ exp(-y),
				// y = depth / 2.5 m
				const V y = depth * vkd;
				V l1 = vks / (one + y * (one + y * (k.half + y * k6)));
				V l0 = one;
				V se = depth + d, sf = d;
				if (cv::v_check_any(isS))
					vsurface(isS, dz * cv::v_load(&inrm[u]), d, tir_alb, l0, l1,
						 alb, se, sf, k);
				vcaustic_index(a, b, k, u);
				store_shading(u, alb, l0, l1, se, sf, one);
			}
			combine_row(out.ptr<uint8_t>(v));
		}
	}

	// Open water (flat sand) and the beach (flat sand offshore, a slope rising along +x).
	void background_sea(double t_s, const float C[9], cv::Mat &out)
	{
		using V = cv::v_float32x4;
		const int H = cam.height;
		const float ox = (float)o.x, oy = (float)o.y, oz = (float)o.z, ts = (float)t_s;
		const bool beach = world.kind == WorldKind::Beach;
		const float floor_z = (float)-world.depth_m;
		const float slope = (float)world.beach_slope, shore = (float)world.shoreline_x_m;
		const RowCut rc{
		    floor_z - oz, 0, oz, ox, oy, 0, 0, 0, (float)cam.fx, slope * (ox - shore) - oz,
		    slope};
		static const float sand_alb[3] = {0.55f, 0.70f, 0.78f};
		float tir_alb[3];
		for (int c = 0; c < 3; c++)
			tir_alb[c] =
			    0.55f * veil_f[c] / 255.f; // the deep water mirrored: about the veil
		const VConst k = vconst(ts);
		const V vox = cv::v_setall_f32(ox), voy = cv::v_setall_f32(oy),
			voz = cv::v_setall_f32(oz);
		const V one = k.one, four = cv::v_setall_f32(4.f);
		const V vkd = cv::v_setall_f32((float)(1 / kCausticDepth_m));
		const V vks = cv::v_setall_f32(world.optics.caustics ? kCausticStrength : 0.f);
		const V k6 = cv::v_setall_f32(1.f / 6);
		// tunable: sand ripples, crests 0.11 m apart across x, wavering along y over 1.7 m,
		// and broad patches 3.1 m x 2.3 m (triangle waves: no look-ups)
		const V r_k = cv::v_setall_f32(1 / 0.11f), r_wy = cv::v_setall_f32(1 / 1.7f),
			r_wa = cv::v_setall_f32(0.6f);
		const V p_x = cv::v_setall_f32(1 / 3.1f), p_y = cv::v_setall_f32(1 / 2.3f);
		for (int v = 0; v < H; v++) {
			if (beach)
				cut_row<false, true>(v, C, rc);
			else
				cut_row<false, false>(v, C, rc);
			const float *nrm = &ray_norm_pad[(size_t)v * Wpad];
			const float *inrm = &inv_norm_pad[(size_t)v * Wpad];
			for (int u = 0; u < Wpad; u += 4) {
				const V t = cv::v_load(&row_t[u]), what = cv::v_load(&row_what[u]);
				const V dz = cv::v_load(&row_dz[u]);
				const V d = t * cv::v_load(&nrm[u]);
				const V hx = vox + t * cv::v_load(&row_dx[u]),
					hy = voy + t * cv::v_load(&row_dy[u]);
				const V hz = voz + t * dz;
				const V up = dz * cv::v_load(&inrm[u]);
				const V none = what == k.zero, isS = what == four;
				const V wob = cv::v_abs(vfrac_centred(hy * r_wy, k)) * r_wa;
				const V rip =
				    cv::v_abs(vfrac_centred(hx * r_k + wob, k)); // 0 .. 0.5
				const V patch = cv::v_abs(vfrac_centred(hx * p_x, k)) +
						cv::v_abs(vfrac_centred(hy * p_y, k));
				// ripples fade once a pixel covers a crest spacing
				const V fp = cv::v_load(&row_fp[u]);
				const V rfade =
				    cv::v_max(k.zero, one - fp * cv::v_setall_f32(1 / 0.06f));
				const V m = cv::v_setall_f32(0.9f) +
					    cv::v_setall_f32(0.5f) *
						(rip - cv::v_setall_f32(0.25f)) * rfade +
					    cv::v_setall_f32(0.12f) * (patch - k.half);
				V alb[3];
				for (int c = 0; c < 3; c++)
					alb[c] = cv::v_select(none, k.zero,
							      cv::v_setall_f32(sand_alb[c]) * m);
				const V depth = cv::v_max(k.zero - hz, k.zero);
				const V y = depth * vkd;
				V l1 = vks / (one + y * (one + y * (k.half + y * k6)));
				V l0 = one;
				V se = depth + d, sf = cv::v_select(none, k.kmax_f / k.inv_step, d);
				if (cv::v_check_any(isS))
					vsurface(isS, up, d, tir_alb, l0, l1, alb, se, sf, k);
				vcaustic_index(hx, hy, k, u);
				// the veil is brighter looking up
				store_shading(u, alb, l0, l1, se, sf,
					      cv::v_setall_f32(0.8f) +
						      cv::v_setall_f32(0.4f) * cv::v_max(up, cv::v_setall_f32(-0.5f)));
			}
			combine_row(out.ptr<uint8_t>(v));
		}
	}

	// Camera above the water (the robot on the beach): air, no attenuation; the water surface
	// is a flat blend of sky reflection and water colour.
	void background_air(const float C[9], cv::Mat &out) const
	{
		const int W = cam.width, H = cam.height;
		const float ox = (float)o.x, oz = (float)o.z;
		const bool beach = world.kind == WorldKind::Beach;
		const float slope = (float)world.beach_slope, shore = (float)world.shoreline_x_m;
		const float A_slope = slope * (ox - shore) - oz;
		const float L = (float)(255 * world.optics.surface_light * light);
		for (int v = 0; v < H; v++) {
			uint8_t *row = out.ptr<uint8_t>(v);
			const float *nrm = &ray_norm_pad[(size_t)v * Wpad];
			const float bx = yv[v] * C[1] + C[2], bz = yv[v] * C[7] + C[8];
			for (int u = 0; u < W; u++) {
				const float dx = bx + xu[u] * C[0], dz = bz + xu[u] * C[6];
				uint8_t *px = row + 3 * u;
				const float up = dz / nrm[u];
				float t_w = dz < -1e-7f ? -oz / dz : 1e30f, t_g = 1e30f;
				if (beach) {
					const float den = dz - slope * dx;
					if (den < -1e-7f && A_slope / den > 0)
						t_g = A_slope / den;
				}
				float b, g, r;
				if (t_g < t_w) {
					b = 0.60f, g = 0.78f, r = 0.86f; // dry sand
				} else if (t_w < 1e30f) {
					b = 0.45f + 0.3f * (1 + up), g = 0.38f + 0.2f * (1 + up),
					r = 0.18f;
				} else {
					const float s = std::min(1.f, up * 3);
					b = 0.95f, g = 0.82f + 0.1f * (1 - s),
					r = 0.62f + 0.3f * (1 - s);
				}
				px[0] = sat8(b * L);
				px[1] = sat8(g * L);
				px[2] = sat8(r * L);
			}
		}
	}

	// ---- objects --------------------------------------------------------------------------
	int build_diver(double t_s, FrameTruth &truth, const CardShow *&card, V3 &card_c,
			V3 &card_r, V3 &card_d, V3 &card_n)
	{
		return build_diver_parts(scene.diver, parts, t_s, &truth, card, card_c, card_r,
					 card_d, card_n);
	}
	// A further diver (Scene::divers): the same body, no card, nothing in the truth but its box.
	int build_other_diver(const DiverSpec &ds, Part *dst, double t_s)
	{
		const CardShow *card = nullptr;
		V3 c{0, 0, 0}, r{0, 0, 0}, d{0, 0, 0}, nn{1, 0, 0};
		return build_diver_parts(ds, dst, t_s, nullptr, card, c, r, d, nn);
	}
	// The parts of diver ds into dst; truth (fins, kick, heading) and the card only for the
	// diver (truth not null).
	int build_diver_parts(const DiverSpec &ds, Part *dst, double t_s, FrameTruth *truth,
			      const CardShow *&card, V3 &card_c, V3 &card_r, V3 &card_d,
			      V3 &card_n)
	{
		const DiverPose dp = diver_pose(ds, t_s);
		if (truth) {
			truth->diver_kick_hz = ds.kick_hz;
			truth->diver_yaw_rad = dp.yaw_rad;
		}
		const double k = ds.height_m / 1.75;
		const V3 P{dp.pos_m[0], dp.pos_m[1], dp.pos_m[2]};
		const V3 f{std::cos(dp.yaw_rad), std::sin(dp.yaw_rad), 0}, l{-f.y, f.x, 0},
		    up{0, 0, 1};
		double suit[3], fin[3];
		for (int i = 0; i < 3; i++) {
			suit[i] = ds.suit_bgr[i] / 255;
			fin[i] = ds.fin_bgr[i] / 255;
		}
		static const double tank_alb[3] = {0.62, 0.64, 0.66};
		int n = 0;
		auto ell = [&](V3 c, V3 a0, V3 a1, V3 a2, const double alb[3]) {
			Part &p = dst[n++];
			p.kind = PartKind::Ellipsoid;
			p.c = c;
			p.a[0] = a0;
			p.a[1] = a1;
			p.a[2] = a2;
			for (int i = 0; i < 3; i++)
				p.alb[i] = alb[i];
			p.diver = true;
			p.target = -1;
		};
		// Ellipsoid from a to b with round radius r (limbs).
		auto limb = [&](V3 a, V3 b, double r, const double alb[3]) {
			const V3 ax = b - a;
			const V3 e1 = unit(ax);
			V3 e2 = cross(e1, up);
			e2 = norm(e2) < 1e-6 ? l : unit(e2);
			const V3 e3 = cross(e1, e2);
			ell(0.5 * (a + b), 0.5 * ax, r * e2, r * e3, alb);
		};
		ell(P - (0.15 * k) * f, (0.40 * k) * f, (0.20 * k) * l, (0.13 * k) * up,
		    suit); // torso
		ell(P + (0.40 * k) * f + (0.03 * k) * up, (0.12 * k) * f, (0.10 * k) * l,
		    (0.11 * k) * up,
		    suit); // head
		ell(P - (0.15 * k) * f + (0.20 * k) * up, (0.33 * k) * f, (0.09 * k) * l,
		    (0.09 * k) * up,
		    tank_alb); // tank
		const double amp = ds.kick_amplitude_deg * M_PI / 180;
		const bool frog = ds.gait == "frog";
		for (int s = 0; s < 2; s++) { // 0 left, 1 right
			const double ph = dp.kick_phase_rad + (s == 1 && !frog ? M_PI : 0);
			const double th = amp * std::sin(ph);
			const double bend =
			    -0.5 * amp * std::cos(ph); // the fin lags the leg's swing
			const V3 side = (s == 0 ? 0.11 * k : -0.11 * k) * l;
			const V3 hip = P - (0.52 * k) * f + side - (0.02 * k) * up;
			const V3 dir = -std::cos(th) * f + std::sin(th) * up;
			const V3 ankle = hip + (0.84 * k) * dir;
			limb(hip, ankle, 0.075 * k, suit);
			const V3 fdir = -std::cos(th + bend) * f + std::sin(th + bend) * up;
			const V3 fn = cross(fdir, l);
			const V3 tip = ankle + (0.55 * k) * fdir;
			ell(ankle + (0.275 * k) * fdir, (0.275 * k) * fdir, (0.11 * k) * l,
			    (0.02 * k) * fn, fin);
			double u, v;
			if (truth) {
				truth->fin_tip_valid[s] = project(tip, u, v);
				truth->fin_tip_px[s][0] = truth->fin_tip_valid[s] ? u : 0;
				truth->fin_tip_px[s][1] = truth->fin_tip_valid[s] ? v : 0;
			}
		}
		card = truth ? card_at(scene, t_s) : nullptr;
		if (card && !card_texture(card->dictionary, card->id))
			card = nullptr;
		for (int s = 0; s < 2; s++) {
			const V3 side = (s == 0 ? 0.18 * k : -0.18 * k) * l;
			const V3 shoulder = P + (0.22 * k) * f + side + (0.02 * k) * up;
			V3 hand;
			if (card) {
				const double half = 0.5 * kCardScale * card->size_m;
				hand = P + (0.80 * k) * f + (0.04 * k) * up +
				       (s == 0 ? 0.8 * half : -0.8 * half) * l;
			} else {
				hand = shoulder - (0.50 * k) * f + (0.6 * side) - (0.05 * k) * up;
			}
			limb(shoulder, hand, 0.05 * k, suit);
		}
		if (card) {
			// Facing along the heading; for a viewer in front, the texture's +x is the
			// diver's left and +y is down, turned by tilt_deg about the normal.
			const double half = 0.5 * kCardScale * card->size_m;
			const double ta = card->tilt_deg * M_PI / 180;
			const V3 down{0, 0, -1};
			card_c = P + (0.84 * k) * f + (0.04 * k) * up;
			card_n = f;
			card_r = half * (std::cos(ta) * l + std::sin(ta) * down);
			card_d = half * (-std::sin(ta) * l + std::cos(ta) * down);
			Part &p = dst[n++];
			p.kind = PartKind::Card;
			p.c = card_c;
			p.a[0] = card_r;
			p.a[1] = card_d;
			p.a[2] = card_n;
			p.diver = false;
			p.target = -1;
			for (int i = 0; i < 3; i++)
				p.alb[i] = 0.9;
		}
		return n;
	}

	static void box_of_ellipse(const Ellipse2 &e, double b[4])
	{
		const double hx = std::sqrt(e.m11), hy = std::sqrt(e.m22);
		b[0] = e.cx - hx;
		b[1] = e.cy - hy;
		b[2] = e.cx + hx;
		b[3] = e.cy + hy;
	}

	void fill_ellipse(cv::Mat &img, const Ellipse2 &e, const double col[3]) const
	{
		// principal axes of M
		const double tr = 0.5 * (e.m11 + e.m22);
		const double dd =
		    std::sqrt(0.25 * (e.m11 - e.m22) * (e.m11 - e.m22) + e.m12 * e.m12);
		const double l1 = tr + dd, l2 = std::max(tr - dd, 0.0);
		const double ang = 0.5 * std::atan2(2 * e.m12, e.m11 - e.m22) * 180 / M_PI;
		constexpr int shift = 4, one = 1 << shift;
		const double lim =
		    4.0 * (cam.width + cam.height); // keep huge (very near) outlines sane
		const cv::Point c((int)std::lround(std::max(-lim, std::min(lim, e.cx)) * one),
				  (int)std::lround(std::max(-lim, std::min(lim, e.cy)) * one));
		const cv::Size ax((int)std::lround(std::min(lim, std::sqrt(l1)) * one),
				  (int)std::lround(std::min(lim, std::sqrt(l2)) * one));
		cv::ellipse(img, c, ax, ang, 0, 360, cv::Scalar(col[0], col[1], col[2]), cv::FILLED,
			    cv::LINE_AA, shift);
	}

	// The quad c +- r +- d projected; false if any corner is too near.
	bool project_quad(const Part &p, cv::Point2f q[4], double b[4]) const
	{
		const V3 corners[4] = {p.c - p.a[0] - p.a[1], p.c + p.a[0] - p.a[1],
				       p.c + p.a[0] + p.a[1], p.c - p.a[0] + p.a[1]};
		b[0] = b[1] = 1e30;
		b[2] = b[3] = -1e30;
		for (int i = 0; i < 4; i++) {
			double u, v;
			if (!project(corners[i], u, v))
				return false;
			q[i] = cv::Point2f((float)u, (float)v);
			b[0] = std::min(b[0], u);
			b[1] = std::min(b[1], v);
			b[2] = std::max(b[2], u);
			b[3] = std::max(b[3], v);
		}
		return true;
	}

	void fill_quad(cv::Mat &img, const cv::Point2f q[4], const double col[3]) const
	{
		constexpr int shift = 4;
		cv::Point pts[4];
		for (int i = 0; i < 4; i++)
			pts[i] = cv::Point((int)std::lround(q[i].x * (1 << shift)),
					   (int)std::lround(q[i].y * (1 << shift)));
		cv::fillConvexPoly(img, pts, 4, cv::Scalar(col[0], col[1], col[2]), cv::LINE_AA,
				   shift);
	}

	void draw_card(cv::Mat &img, Part &p, const CardShow &cs, bool front)
	{
		cv::Point2f *q = p.q;
		if (!project_quad(p, q, p.box))
			return;
		p.drawn = true;
		const double W = cam.width, H = cam.height;
		if (p.box[2] < -0.5 || p.box[0] > W - 0.5 || p.box[3] < -0.5 || p.box[1] > H - 0.5)
			return;
		double col[3];
		if (!front) {
			const double grey[3] = {0.75, 0.75, 0.75};
			object_colour(grey, p.c, 1.0, col);
			fill_quad(img, q, col);
			return;
		}
		CardTex *t = card_texture(cs.dictionary, cs.id);
		// mip level: the largest whose texture is still at least ~1.5x the card's size on
		// screen
		double side = 0;
		for (int i = 0; i < 4; i++)
			side = std::max(side, (double)cv::norm(q[(i + 1) % 4] - q[i]));
		int L = 0;
		while (L + 1 < kCardLevels && (t->card_px >> (L + 1)) >= 1.5 * side)
			L++;
		// tint: grey level g -> the colour of albedo 0.04 .. 0.92 under this water
		double black[3], white[3];
		const double ab[3] = {0.04, 0.04, 0.04}, aw[3] = {0.92, 0.92, 0.92};
		object_colour(ab, p.c, 1.0, black);
		object_colour(aw, p.c, 1.0, white);
		uint8_t lut[256][3];
		for (int g = 0; g < 256; g++)
			for (int k = 0; k < 3; k++)
				lut[g][k] =
				    sat8((float)(black[k] + (white[k] - black[k]) * g / 255.0));
		const cv::Mat &src = t->level[L];
		cv::Mat &dst = t->tinted[L];
		for (int y = 0; y < src.rows; y++) {
			const uint8_t *s = src.ptr<uint8_t>(y);
			uint8_t *d = dst.ptr<uint8_t>(y);
			for (int x = 0; x < src.cols; x++)
				for (int k = 0; k < 3; k++)
					d[3 * x + k] = lut[s[3 * x]][k];
		}
		const float e = (float)src.cols - 0.5f;
		const cv::Point2f sq[4] = {{-0.5f, -0.5f}, {e, -0.5f}, {e, e}, {-0.5f, e}};
		const int x0 = std::max(0, (int)std::floor(p.box[0]) - 1),
			  y0 = std::max(0, (int)std::floor(p.box[1]) - 1);
		const int x1 = std::min(cam.width, (int)std::ceil(p.box[2]) + 2);
		const int y1 = std::min(cam.height, (int)std::ceil(p.box[3]) + 2);
		if (x1 <= x0 || y1 <= y0)
			return;
		cv::Point2f dq[4];
		for (int i = 0; i < 4; i++)
			dq[i] = q[i] - cv::Point2f((float)x0, (float)y0);
		const cv::Mat Hm = cv::getPerspectiveTransform(sq, dq);
		cv::Mat roi = img(cv::Rect(x0, y0, x1 - x0, y1 - y0));
		cv::warpPerspective(dst, roi, Hm, roi.size(), cv::INTER_LINEAR,
				    cv::BORDER_TRANSPARENT);
	}

	// Surface glare (Scene::glare): glints on the underside of the surface around the camera,
	// projected from the world (so they move with the view and flicker with the waves), and
	// sheets of sun light slanting down from the top of the image, drifting with time.  Added
	// to the background before the objects are painted (they are behind everything).
	void draw_glare(double t_s, cv::Mat &out)
	{
		const SurfaceGlare &g = scene.glare;
		const int W = cam.width, H = cam.height;
		const double fade = std::exp(-std::max(0.0, -o.z) / std::max(0.1, g.fade_depth_m)) *
				    light * world.optics.surface_light;
		glare_layer.setTo(cv::Scalar::all(0));
		// glints: one per surface cell, jittered, lit while sin(...) is near its peak
		const double cell = std::max(0.1, g.glint_spacing_m);
		const int R = (int)std::ceil(12.0 / cell); // tunable: glints up to ~12 m away
		const long ci = (long)std::floor(o.x / cell), cj = (long)std::floor(o.y / cell);
		const double glint = 255 * std::min(2.0, g.strength) * (1 - 0.5 * g.shafts) * fade;
		for (long i = ci - R; i <= ci + R; i++)
			for (long j = cj - R; j <= cj + R; j++) {
				const uint64_t h = splitmix64(seed * 7919 + (uint64_t)(i * 92821 + j));
				const double jx = (h & 0xffff) / 65536.0, jy = ((h >> 16) & 0xffff) / 65536.0;
				const double ph = ((h >> 32) & 0xffff) / 65536.0 * 2 * M_PI;
				const double w = 2 * M_PI * g.flicker_hz * (0.7 + 0.6 * ((h >> 48) & 0xff) / 255.0);
				const double f = std::sin(w * t_s + ph);
				if (f < 0.6)
					continue;
				const double x = (i + jx) * cell + 0.1 * std::sin(0.9 * t_s + ph);
				const double y = (j + jy) * cell + 0.1 * std::cos(0.7 * t_s + ph);
				if (!world.inside(x, y))
					continue;
				double u, v;
				const V3 P{x, y, -0.01};
				if (!project(P, u, v) || u < -20 || v < -20 || u > W + 20 || v > H + 20)
					continue;
				const double d = norm(P - o);
				const double r_px = std::min(14.0, std::max(1.0, cam.fx * g.glint_size_m / d));
				const double a = glint * std::pow((f - 0.6) / 0.4, 2);
				double col[3];
				for (int k = 0; k < 3; k++)
					col[k] = a * std::exp(-world.optics.attenuation_bgr_per_m[k] * d);
				cv::ellipse(glare_layer, cv::Point((int)std::lround(u * 16), (int)std::lround(v * 16)),
					    cv::Size((int)std::lround(r_px * 16 * 1.6), (int)std::lround(r_px * 16)), 0, 0, 360,
					    cv::Scalar(col[0], col[1], col[2]), cv::FILLED, cv::LINE_AA, 4);
			}
		cv::GaussianBlur(glare_layer, glare_layer, cv::Size(5, 5), 0);
		// sheets: bright near the top of the image, slanted, drifting sideways
		if (g.shafts > 0) {
			const double peak = 255 * std::min(2.0, g.strength) * g.shafts * fade;
			const double drift = 40 * t_s + 25 * std::sin(0.5 * t_s);
			const int rows = (int)(0.7 * H);
			for (int v = 0; v < rows; v++) {
				const double fv = 1 - (double)v / rows;
				const float a = (float)(peak * fv * fv);
				uint8_t *p = glare_layer.ptr<uint8_t>(v);
				const double off = 0.45 * v + drift;
				for (int u = 0; u < W; u++) {
					const long ti = (long)std::lround(u + off);
					const float s = a * shaft_tex[(size_t)(((ti % kShaftTex) + kShaftTex) % kShaftTex)];
					// warm white: more in green and red than the water's blue veil
					p[3 * u] = sat8(p[3 * u] + 0.85f * s);
					p[3 * u + 1] = sat8(p[3 * u + 1] + 0.95f * s);
					p[3 * u + 2] = sat8(p[3 * u + 2] + s);
				}
			}
		}
		cv::add(out, glare_layer, out);
	}

	void render(double t_s, const CameraPose &pose, cv::Mat &out, FrameTruth &truth)
	{
		const int W = cam.width, H = cam.height;
		if (out.rows != H || out.cols != W || out.type() != CV_8UC3)
			out.create(H, W, CV_8UC3);
		o = {pose.pos_m[0], pose.pos_m[1], pose.pos_m[2]};
		const double *R = pose.R_cam_to_world;
		for (int r = 0; r < 3; r++)
			for (int c = 0; c < 3; c++)
				Rwc[3 * r + c] = R[3 * c + r];
		float C[9];
		for (int i = 0; i < 9; i++)
			C[i] = (float)R[i];
		const Optics &op = world.optics;
		light = light_factor(scene, t_s);
		if (!(light >= 0))
			light = 0;
		if (light != lut_light) { // 8192 x 3 exp: well under a millisecond
			lut_light = light;
			for (int i = 0; i < kLutSize; i++)
				for (int k = 0; k < 3; k++)
					lut4_direct[4 * i + k] = (float)(255 * op.surface_light * light *
									  std::exp(-op.attenuation_bgr_per_m[k] *
										   i * (double)kLutStep_m));
		}
		const double cam_depth = std::max(0.0, -o.z);
		for (int k = 0; k < 3; k++) {
			veil[k] = op.backscatter_bgr[k] * op.surface_light * light *
				  std::exp(-op.attenuation_bgr_per_m[k] * cam_depth);
			veil_f[k] = (float)veil[k];
		}

		truth.frame = (uint64_t)std::llround(std::max(0.0, t_s) * cam.fps);
		truth.t_us = (uint64_t)std::llround(std::max(0.0, t_s) * 1e6);
		truth.markers.clear();
		truth.targets.clear();
		truth.diver = BoxTruth();
		truth.diver.name = "diver";
		truth.diver_kick_hz = 0;
		truth.diver_yaw_rad = 0;
		truth.fin_tip_valid[0] = truth.fin_tip_valid[1] = false;

		if (o.z > 0)
			background_air(C, out);
		else if (world.kind == WorldKind::Pool)
			background_pool(t_s, C, out);
		else
			background_sea(t_s, C, out);
		if (scene.glare.strength > 0 && o.z < 0)
			draw_glare(t_s, out);

		// ---- objects, far to near
		int n = 0;
		const CardShow *card = nullptr;
		V3 card_c{0, 0, 0}, card_r{0, 0, 0}, card_d{0, 0, 0}, card_n{1, 0, 0};
		const bool diver =
		    scene.diver.present && opt.draw_diver && !scene.diver.path.empty();
		if (diver)
			n = build_diver(t_s, truth, card, card_c, card_r, card_d, card_n);
		order.clear();
		for (int i = 0; i < n; i++)
			order.push_back(&parts[i]);
		for (size_t i = 0; i < scene.divers.size(); i++) {
			const DiverSpec &ds = scene.divers[i];
			Part *dst = &extra_parts[i * kDiverParts];
			const int m = ds.path.empty() || !opt.draw_diver
					  ? 0
					  : build_other_diver(ds, dst, t_s);
			if (i < 8)
				extra_n[i] = m;
			for (int j = 0; j < m; j++)
				order.push_back(&dst[j]);
		}
		for (size_t i = 0; i < scene.targets.size(); i++) {
			const Target &tg = scene.targets[i];
			Part &p = target_parts[i];
			p.c = {tg.pos_m[0], tg.pos_m[1], tg.pos_m[2]};
			const double r = tg.radius_m;
			if (tg.shape == "board") {
				p.kind = PartKind::Board;
				p.a[0] = {0, -r, 0};
				p.a[1] = {0, 0, -r};
				p.a[2] = {-1, 0, 0};
			} else {
				p.kind = PartKind::Ellipsoid;
				p.a[0] = {r, 0, 0};
				p.a[1] = {0, r, 0};
				p.a[2] = {0, 0, r};
			}
			for (int k = 0; k < 3; k++)
				p.alb[k] = tg.bgr[k] / 255;
			p.diver = false;
			p.target = (int)i;
			order.push_back(&p);
		}
		for (Part *p : order) {
			p->dist = norm(p->c - o);
			p->drawn = false;
		}
		std::stable_sort(order.begin(), order.end(),
				 [](const Part *a, const Part *b) { return a->dist > b->dist; });

		for (Part *p : order) {
			double col[3];
			if (p->kind == PartKind::Ellipsoid) {
				if (!project_ellipsoid(*p, p->e))
					continue;
				p->drawn = true;
				box_of_ellipse(p->e, p->box);
				if (p->box[2] < -0.5 || p->box[0] > W - 0.5 || p->box[3] < -0.5 ||
				    p->box[1] > H - 0.5)
					continue;
				// a darker rim and a lit core offset toward the top: cheap volume
				object_colour(p->alb, p->c, 0.7, col);
				fill_ellipse(out, p->e, col);
				Ellipse2 core = p->e;
				core.m11 *= 0.45;
				core.m12 *= 0.45;
				core.m22 *= 0.45;
				core.cy -= 0.2 * std::sqrt(p->e.m22);
				object_colour(p->alb, p->c, 1.0, col);
				fill_ellipse(out, core, col);
			} else if (p->kind == PartKind::Board) {
				if (!project_quad(*p, p->q, p->box))
					continue;
				p->drawn = true;
				object_colour(p->alb, p->c, 1.0, col);
				fill_quad(out, p->q, col);
			} else {
				draw_card(out, *p, *card, dot(o - card_c, card_n) > 0);
			}
		}
		for (Part *p : order)
			p->in_image = p->drawn && visible_extent(*p, p->vis);

		// ---- ground truth
		if (diver) {
			const DiverPose dp = diver_pose(scene.diver, t_s);
			BoxTruth &b = truth.diver;
			const V3 P{dp.pos_m[0], dp.pos_m[1], dp.pos_m[2]};
			fill_position(b, P);
			// the diver's box: every part in the image, the card in hand included
			double bx[4] = {1e30, 1e30, -1e30, -1e30};
			for (int i = 0; i < n; i++)
				if (parts[i].in_image)
					for (int j = 0; j < 2; j++) {
						bx[j] = std::min(bx[j], parts[i].vis[j]);
						bx[j + 2] =
						    std::max(bx[j + 2], parts[i].vis[j + 2]);
					}
			clip_box(b, bx);
		}
		if (card) {
			MarkerTruth m;
			m.dictionary = card->dictionary;
			m.id = card->id;
			m.distance_m = norm(card_c - o);
			const double s = 1 / kCardScale; // marker half side / card half side
			const V3 corners[4] = {
			    card_c - s * card_r - s * card_d, card_c + s * card_r - s * card_d,
			    card_c + s * card_r + s * card_d, card_c - s * card_r + s * card_d};
			bool ok = dot(o - card_c, card_n) > 0;
			double mb[4] = {1e30, 1e30, -1e30, -1e30};
			for (int i = 0; i < 4; i++) {
				double u, v;
				if (!project(corners[i], u, v)) {
					ok = false;
					continue;
				}
				m.corners_px[i][0] = u;
				m.corners_px[i][1] = v;
				ok = ok && u >= 0 && v >= 0 && u <= W - 1 && v <= H - 1;
				mb[0] = std::min(mb[0], u);
				mb[1] = std::min(mb[1], v);
				mb[2] = std::max(mb[2], u);
				mb[3] = std::max(mb[3], v);
			}
			// occluded when a part painted after the card overlaps the marker's box
			bool after = false;
			for (Part *p : order) {
				if (p->kind == PartKind::Card) {
					after = true;
					continue;
				}
				if (after && p->in_image && p->vis[0] < mb[2] &&
				    p->vis[2] > mb[0] && p->vis[1] < mb[3] && p->vis[3] > mb[1])
					ok = false;
			}
			m.visible = ok;
			truth.markers.push_back(m);
		}
		for (size_t i = 0; i < scene.targets.size(); i++) {
			const Part &p = target_parts[i];
			BoxTruth b;
			b.name = scene.targets[i].name;
			fill_position(b, p.c);
			if (p.in_image) {
				clip_box(b, p.vis);
				double u, v;
				if (b.visible && project(p.c, u, v)) {
					for (int j = 0; j < n; j++) {
						const Part &q = parts[j];
						if (!q.drawn || q.dist >= p.dist ||
						    q.kind != PartKind::Ellipsoid)
							continue;
						if (inside_ellipse(q.e, u, v))
							b.visible = false;
					}
				}
				if (!b.visible)
					b.x_px = b.y_px = b.w_px = b.h_px = 0;
			}
			truth.targets.push_back(b);
		}
		for (size_t i = 0; i < scene.divers.size(); i++) {
			const DiverSpec &ds = scene.divers[i];
			BoxTruth b;
			b.name = ds.name;
			if (!ds.path.empty()) {
				const DiverPose dp = diver_pose(ds, t_s);
				fill_position(b, V3{dp.pos_m[0], dp.pos_m[1], dp.pos_m[2]});
			}
			const int m = i < 8 ? extra_n[i] : 0;
			double bx[4] = {1e30, 1e30, -1e30, -1e30};
			const Part *dp = i < 8 ? &extra_parts[i * kDiverParts] : nullptr;
			for (int j = 0; j < m; j++)
				if (dp[j].in_image)
					for (int q = 0; q < 2; q++) {
						bx[q] = std::min(bx[q], dp[j].vis[q]);
						bx[q + 2] = std::max(bx[q + 2], dp[j].vis[q + 2]);
					}
			if (m > 0)
				clip_box(b, bx);
			truth.targets.push_back(b);
		}

		if (opt.motion_blur)
			motion_blur(pose, out);
		finish(out);
	}

	static bool inside_ellipse(const Ellipse2 &e, double u, double v)
	{
		const double x = u - e.cx, y = v - e.cy;
		const double det = e.m11 * e.m22 - e.m12 * e.m12;
		if (det <= 0)
			return false;
		return (e.m22 * x * x - 2 * e.m12 * x * y + e.m11 * y * y) / det <= 1;
	}

	void fill_position(BoxTruth &b, V3 p) const
	{
		b.pos_world_m[0] = p.x;
		b.pos_world_m[1] = p.y;
		b.pos_world_m[2] = p.z;
		const V3 c = to_cam(p);
		b.pos_cam_m[0] = c.x;
		b.pos_cam_m[1] = c.y;
		b.pos_cam_m[2] = c.z;
		b.distance_m = norm(p - o);
	}

	// The extent of the part of p's outline inside the image (pixel centres at integers, the
	// image spanning -0.5 .. W - 0.5).  Exact for convex outlines: the y-extent of the outline
	// cut by the image's columns, clipped to its rows, and the other way round (for a convex
	// set the projection of its cut by a strip is its projection clipped to the strip).
	bool visible_extent(const Part &p, double out[4]) const
	{
		const double X0 = -0.5, X1 = cam.width - 0.5, Y0 = -0.5, Y1 = cam.height - 0.5;
		if (p.kind == PartKind::Ellipsoid) {
			const Ellipse2 &e = p.e;
			const double det = e.m11 * e.m22 - e.m12 * e.m12;
			if (det <= 0)
				return false;
			const double sx = std::sqrt(e.m11), sy = std::sqrt(e.m22);
			// along y, over the columns dx in [a, b]
			double a = std::max(X0 - e.cx, -sx), b = std::min(X1 - e.cx, sx);
			if (a > b)
				return false;
			auto half_y = [&](double dx) {
				return std::sqrt(
				    std::max(0.0, det / e.m11 * (1 - dx * dx / e.m11)));
			};
			const double xt = -e.m12 / sy,
				     xb = e.m12 / sy; // columns of the top and bottom points
			const double at = std::min(std::max(xt, a), b),
				     ab = std::min(std::max(xb, a), b);
			const double top = e.cy + e.m12 / e.m11 * at - half_y(at);
			const double bot = e.cy + e.m12 / e.m11 * ab + half_y(ab);
			// along x, over the rows dy in [c, d]
			const double c = std::max(Y0 - e.cy, -sy), d = std::min(Y1 - e.cy, sy);
			if (c > d)
				return false;
			auto half_x = [&](double dy) {
				return std::sqrt(
				    std::max(0.0, det / e.m22 * (1 - dy * dy / e.m22)));
			};
			const double yl = -e.m12 / sx, yr = e.m12 / sx;
			const double al = std::min(std::max(yl, c), d),
				     ar = std::min(std::max(yr, c), d);
			const double left = e.cx + e.m12 / e.m22 * al - half_x(al);
			const double right = e.cx + e.m12 / e.m22 * ar + half_x(ar);
			out[0] = std::max(left, X0);
			out[1] = std::max(top, Y0);
			out[2] = std::min(right, X1);
			out[3] = std::min(bot, Y1);
			return out[0] < out[2] && out[1] < out[3];
		}
		// quads: clip the polygon by the columns for the y-extent, by the rows for the
		// x-extent
		double ylo = 1e30, yhi = -1e30, xlo = 1e30, xhi = -1e30;
		for (int axis = 0; axis < 2; axis++) {
			double pts[16][2], tmp[16][2];
			int n = 4;
			for (int i = 0; i < 4; i++) {
				pts[i][0] = p.q[i].x;
				pts[i][1] = p.q[i].y;
			}
			const double lim[2] = {axis == 0 ? X0 : Y0, axis == 0 ? X1 : Y1};
			for (int side = 0; side < 2 && n > 0; side++) {
				int m = 0;
				for (int i = 0; i < n; i++) {
					const double *A = pts[i], *B = pts[(i + 1) % n];
					const double fa =
					    side ? lim[1] - A[axis] : A[axis] - lim[0];
					const double fb =
					    side ? lim[1] - B[axis] : B[axis] - lim[0];
					if (fa >= 0) {
						tmp[m][0] = A[0];
						tmp[m][1] = A[1];
						m++;
					}
					if ((fa >= 0) != (fb >= 0)) {
						const double t = fa / (fa - fb);
						tmp[m][0] = A[0] + t * (B[0] - A[0]);
						tmp[m][1] = A[1] + t * (B[1] - A[1]);
						m++;
					}
				}
				n = m;
				std::memcpy(pts, tmp, sizeof(double) * 2 * (size_t)n);
			}
			for (int i = 0; i < n; i++) {
				const double other = pts[i][1 - axis];
				if (axis == 0) {
					ylo = std::min(ylo, other);
					yhi = std::max(yhi, other);
				} else {
					xlo = std::min(xlo, other);
					xhi = std::max(xhi, other);
				}
			}
		}
		out[0] = std::max(xlo, X0);
		out[1] = std::max(ylo, Y0);
		out[2] = std::min(xhi, X1);
		out[3] = std::min(yhi, Y1);
		return out[0] < out[2] && out[1] < out[3];
	}

	void clip_box(BoxTruth &b, const double bx[4]) const
	{
		const double x0 = std::max(bx[0], -0.5), y0 = std::max(bx[1], -0.5);
		const double x1 = std::min(bx[2], cam.width - 0.5),
			     y1 = std::min(bx[3], cam.height - 0.5);
		b.visible = x1 > x0 && y1 > y0;
		if (b.visible) {
			b.x_px = x0;
			b.y_px = y0;
			b.w_px = x1 - x0;
			b.h_px = y1 - y0;
		}
	}

	// Blur along the flow of the centre ray's hit point over the exposure, centred on t.
	void motion_blur(const CameraPose &pose, cv::Mat &img)
	{
		const double T = cam.exposure_s;
		if (T <= 0 || cam.blur_max_px <= 0)
			return;
		// a point on the optical axis, 3 m away (typical subject distance)
		const double *R = pose.R_cam_to_world;
		const V3 axis{R[2], R[5], R[8]};
		const V3 X = o + 3.0 * axis;
		// the camera at t + T/2 and t - T/2: position along the velocity, rotation by omega
		double du = 0, dv = 0;
		for (int s = -1; s <= 1; s += 2) {
			const double h = 0.5 * T * s;
			const V3 w{pose.omega_world_rad_s[0] * h, pose.omega_world_rad_s[1] * h,
				   pose.omega_world_rad_s[2] * h};
			const V3 c =
			    o + V3{pose.vel_m_s[0] * h, pose.vel_m_s[1] * h, pose.vel_m_s[2] * h};
			// small rotation: the world point seen from a camera rotated by w is, in
			// the old frame, rotated by -w about the centre
			const V3 rel = X - c;
			const V3 rel2 = rel - cross(w, rel);
			const V3 pc = rot_cam(rel2);
			if (pc.z <= kNear_m)
				return;
			const double u = cam.fx * pc.x / pc.z, v = cam.fy * pc.y / pc.z;
			du += s * u;
			dv += s * v;
		}
		const double len = std::sqrt(du * du + dv * dv);
		if (len < 1.0)
			return;
		const double cap = std::min(len, (double)cam.blur_max_px);
		du *= cap / len;
		dv *= cap / len;
		const int K = std::min(64, (int)std::ceil(cap) + 1);
		img.copyTo(blur_src);
		const int W = cam.width, H = cam.height, W3 = 3 * W;
		int sx[64], sy[64];
		for (int k = 0; k < K; k++) {
			const double f = (double)k / (K - 1) - 0.5;
			sx[k] = (int)std::lround(f * du);
			sy[k] = (int)std::lround(f * dv);
		}
		const uint16_t inv = (uint16_t)(65536 / K);
		const cv::v_uint16x8 vinv = cv::v_setall_u16(inv),
				     vhalf = cv::v_setall_u16((uint16_t)(K / 2));
		uint16_t *acc =
		    blur_acc.ptr<uint16_t>(0); // one row is enough: rows are done one by one
		for (int y = 0; y < H; y++) {
			std::memset(acc, 0, sizeof(uint16_t) * (size_t)W3);
			for (int k = 0; k < K; k++) {
				const uint8_t *src =
				    blur_src.ptr<uint8_t>(std::max(0, std::min(H - 1, y + sy[k])));
				const int xa = std::max(0, -sx[k]),
					  xb = std::max(xa, std::min(W, W - sx[k]));
				for (int x = 0; x < xa; x++) // beyond the edges: the edge pixel
					for (int c = 0; c < 3; c++)
						acc[3 * x + c] += src[c];
				const uint8_t *s2 = src + 3 * sx[k];
				int i = 3 * xa;
				for (; i + 16 <= 3 * xb; i += 16) {
					cv::v_uint16x8 lo, hi;
					cv::v_expand(cv::v_load(s2 + i), lo, hi);
					cv::v_store(acc + i, cv::v_load(acc + i) + lo);
					cv::v_store(acc + i + 8, cv::v_load(acc + i + 8) + hi);
				}
				for (; i < 3 * xb; i++)
					acc[i] += s2[i];
				for (int x = xb; x < W; x++)
					for (int c = 0; c < 3; c++)
						acc[3 * x + c] += src[3 * (W - 1) + c];
			}
			uint8_t *d = img.ptr<uint8_t>(y);
			int i = 0;
			for (; i + 16 <= W3; i += 16) {
				const cv::v_uint16x8 lo =
				    cv::v_mul_hi(cv::v_load(acc + i) + vhalf, vinv);
				const cv::v_uint16x8 hi =
				    cv::v_mul_hi(cv::v_load(acc + i + 8) + vhalf, vinv);
				cv::v_store(d + i, cv::v_pack(lo, hi));
			}
			for (; i < W3; i++)
				d[i] = (uint8_t)std::min(255u,
							 ((acc[i] + (unsigned)K / 2) * inv) >> 16);
		}
	}

	// Vignetting and sensor noise, in place.
	void finish(cv::Mat &img) const
	{
		const bool vig = opt.vignetting && cam.vignetting > 0;
		const bool nz = opt.noise && cam.noise_sigma > 0;
		if (!vig && !nz)
			return;
		const size_t n = (size_t)cam.width * cam.height * 3;
		const size_t off = nz ? splitmix64(seed ^ splitmix64(frame_key)) % n : 0;
		const int W3 = 3 * cam.width;
		for (int y = 0; y < cam.height; y++) {
			const size_t base = (size_t)y * W3;
			const int8_t *ns = nz ? &noise[off + base] : nullptr;
			if (vig && nz)
				finish_row<true, true>(img.ptr<uint8_t>(y), &gain[base], ns, W3);
			else if (vig)
				finish_row<true, false>(img.ptr<uint8_t>(y), &gain[base], ns, W3);
			else
				finish_row<false, true>(img.ptr<uint8_t>(y), &gain[base], ns, W3);
		}
	}
	template <bool kVig, bool kNoise>
	static void finish_row(uint8_t *p, const uint16_t *g, const int8_t *ns, int n)
	{
		int i = 0;
		const cv::v_uint16x8 half = cv::v_setall_u16(128);
		for (; i + 16 <= n; i += 16) {
			cv::v_uint16x8 lo, hi;
			cv::v_expand(cv::v_load(p + i), lo, hi);
			if (kVig) {
				lo = cv::v_shr<8>(cv::v_mul_wrap(lo, cv::v_load(g + i)) + half);
				hi = cv::v_shr<8>(cv::v_mul_wrap(hi, cv::v_load(g + i + 8)) + half);
			}
			cv::v_int16x8 a = cv::v_reinterpret_as_s16(lo),
				      b = cv::v_reinterpret_as_s16(hi);
			if (kNoise) {
				cv::v_int16x8 n0, n1;
				cv::v_expand(cv::v_load(ns + i), n0, n1);
				a = a + n0;
				b = b + n1;
			}
			cv::v_store(p + i, cv::v_pack_u(a, b));
		}
		for (; i < n; i++) {
			int v = kVig ? (p[i] * g[i] + 128) >> 8 : p[i];
			if (kNoise)
				v += ns[i];
			p[i] = (uint8_t)(v < 0 ? 0 : v > 255 ? 255 : v);
		}
	}
	uint64_t frame_key = 0;
};

Renderer::Renderer(const CameraModel &cam, const World &world, const Scene &scene, uint64_t seed,
		   const RenderOptions &opt)
    : impl_(std::make_unique<Impl>(cam, world, scene, seed, opt))
{
}

Renderer::~Renderer() = default;

void Renderer::render(double t_s, const CameraPose &pose, cv::Mat &out, FrameTruth &truth)
{
	uint64_t bits;
	std::memcpy(&bits, &t_s, sizeof bits);
	impl_->frame_key = bits;
	impl_->render(t_s, pose, out, truth);
}

const CameraModel &Renderer::camera() const
{
	return impl_->cam;
}

} // namespace db::sim
