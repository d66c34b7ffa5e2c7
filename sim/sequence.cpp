// SPDX-License-Identifier: Apache-2.0
//
// Evaluation sequences (sim/sequence.h): the spec loader, the scripted camera and the render loop.
#include "sequence.h"

#include <cerrno>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>

#include "db_config.h"
#include "recorder.h"
#include "render.h"

namespace db::sim {

namespace {

constexpr int kMaxDivers = 3; // [diver], [diver2], [diver3]

struct RawDiver {
	double kick_hz, kick_amplitude_deg, height_m;
	char gait[16];
	double suit[3], fin[3];
};

struct Raw {
	char name[64];
	char description[160];
	int seed;
	double duration_s;
	char camera[256];
	char object[64];
	char world[16];
	double pool_length, pool_width, pool_start_x, shallow, deep, depth;
	double attenuation[3], turbidity, backscatter[3], surface_light;
	bool caustics;
	RawDiver diver[kMaxDivers];
	double glare_strength, glint_spacing, glint_size, flicker_hz, shafts, fade_depth;
	char follow[64];
	double follow_gain, follow_lag;
};

#define OFF(f) offsetof(Raw, f)
#define SZ(f) sizeof(((Raw *)nullptr)->f)
#define D(sec, key, field, lo, hi, def, help) {sec, key, DB_CONFIG_DOUBLE, OFF(field), 0, lo, hi, def, help}
#define V3(sec, key, field, lo, hi, def, help) {sec, key, DB_CONFIG_DOUBLES, OFF(field), 3, lo, hi, def, help}
#define S(sec, key, field, def, help) {sec, key, DB_CONFIG_STRING, OFF(field), SZ(field), 0, 0, def, help}
#define B(sec, key, field, def, help) {sec, key, DB_CONFIG_BOOL, OFF(field), 0, 0, 0, def, help}
#define DIVER_KEYS(sec, i)                                                                         \
	D(sec, "kick_hz", diver[i].kick_hz, 0.1, 5, "1.5", "flipper-kick frequency, Hz"),          \
	    D(sec, "kick_amplitude_deg", diver[i].kick_amplitude_deg, 0, 60, "25", "deg"),         \
	    D(sec, "height_m", diver[i].height_m, 1, 2.2, "1.75", "m"),                            \
	    S(sec, "gait", diver[i].gait, "flutter", "flutter or frog"),                           \
	    V3(sec, "suit_bgr", diver[i].suit, 0, 255, "40 40 40", "wetsuit colour, B G R"),       \
	    V3(sec, "fin_bgr", diver[i].fin, 0, 255, "0 200 255", "fin colour, B G R")

const db_config_key keys[] = {
	S("sequence", "name", name, "", "text; default the file's stem"),
	S("sequence", "description", description, "", "one line for the results table"),
	{"sequence", "seed", DB_CONFIG_INT, OFF(seed), 0, 0, 2147483647, "1", "sensor-noise seed"},
	D("sequence", "duration_s", duration_s, 0.2, 120, "12", "s of video"),
	S("sequence", "camera", camera, "config/cameras/front-720x480.ini", "camera model file"),
	S("sequence", "object", object, "diver", "what the trackers follow: diver, diver2, a target"),
	S("world", "type", world, "pool", "pool or open_water (beach: camera in air not supported)"),
	D("world", "pool_length_m", pool_length, 5, 100, "25", "m, along x"),
	D("world", "pool_width_m", pool_width, 2, 100, "12.5", "m, along y"),
	D("world", "pool_start_x_m", pool_start_x, -100, 0, "-5", "m, the shallow end's wall"),
	D("world", "shallow_depth_m", shallow, 0.5, 20, "2", "m"),
	D("world", "deep_depth_m", deep, 0.5, 20, "4", "m"),
	D("world", "depth_m", depth, 0.5, 200, "10", "m, sea floor"),
	V3("world", "attenuation_bgr_per_m", attenuation, -1, 10, "-1 -1 -1", "1/m per channel; -1 = the world's"),
	D("world", "turbidity_per_m", turbidity, -1, 10, "-1", "1/m; -1 = the world's"),
	V3("world", "backscatter_bgr", backscatter, -1, 255, "-1 -1 -1", "veiling colour, B G R; -1 = the world's"),
	D("world", "surface_light", surface_light, -1, 10, "-1", "relative daylight; -1 = the world's"),
	B("world", "caustics", caustics, "true", "moving light patterns near the surface"),
	DIVER_KEYS("diver", 0),
	DIVER_KEYS("diver2", 1),
	DIVER_KEYS("diver3", 2),
	D("glare", "strength", glare_strength, 0, 2, "0", "peak extra brightness, x full white; 0 = off"),
	D("glare", "glint_spacing_m", glint_spacing, 0.1, 5, "0.5", "m between glints on the surface"),
	D("glare", "glint_size_m", glint_size, 0.01, 1, "0.08", "m, a glint's radius"),
	D("glare", "flicker_hz", flicker_hz, 0.05, 10, "1.2", "Hz"),
	D("glare", "shafts", shafts, 0, 1, "0.5", "share of the sun shafts, 0..1"),
	D("glare", "fade_depth_m", fade_depth, 0.1, 100, "4", "m: glare falls as exp(-depth / this)"),
	S("camera_path", "follow", follow, "", "an object to turn toward (diver, diver2, a target); empty = none"),
	D("camera_path", "follow_gain", follow_gain, 0, 1, "0.7", "0..1 of the way toward it"),
	D("camera_path", "follow_lag_s", follow_lag, 0, 5, "0.5", "s: aims where it was this long ago"),
};
constexpr size_t kKeys = sizeof keys / sizeof keys[0];

struct Named {
	const char *name;
	double bgr[3];
};
const Named kColours[] = {
	{"red", {0, 0, 255}},      {"green", {0, 200, 0}},      {"blue", {255, 0, 0}},
	{"yellow", {0, 230, 255}}, {"orange", {0, 140, 255}},   {"white", {255, 255, 255}},
	{"black", {0, 0, 0}},      {"magenta", {255, 0, 255}},  {"cyan", {255, 255, 0}},
};

bool number(const std::string &tok, double &v)
{
	char *end;
	v = std::strtod(tok.c_str(), &end);
	return !tok.empty() && !*end && std::isfinite(v);
}

std::vector<std::string> split(const char *value)
{
	std::istringstream in(value);
	std::vector<std::string> out;
	for (std::string t; in >> t;)
		out.push_back(t);
	return out;
}

int set_why(char *why, size_t n, const std::string &s)
{
	std::snprintf(why, n, "%s", s.c_str());
	return -1;
}

struct Ctx {
	SequenceSpec *s;
	std::vector<DiverWaypoint> paths[kMaxDivers];
};

int list_key(void *user, const char *section, const char *name, const char *value, int, char *why,
	     size_t whylen)
{
	Ctx &c = *static_cast<Ctx *>(user);
	const std::string sec = section, key = name;
	const std::vector<std::string> t = split(value);
	int di = -1;
	if (sec == "diver")
		di = 0;
	else if (sec == "diver2")
		di = 1;
	else if (sec == "diver3")
		di = 2;
	if (di >= 0 && key == "waypoint") {
		double v[5];
		if (t.size() < 4 || t.size() > 5)
			return set_why(why, whylen, "expected 't_s x y z [yaw_deg]' (m, world frame)");
		for (size_t i = 0; i < t.size(); i++)
			if (!number(t[i], v[i]))
				return set_why(why, whylen, "'" + t[i] + "' is not a number (expected 't_s x y z [yaw_deg]')");
		std::vector<DiverWaypoint> &p = c.paths[di];
		if (v[0] < 0 || (!p.empty() && v[0] <= p.back().t_s))
			return set_why(why, whylen, "waypoint times must be >= 0 and increase");
		DiverWaypoint w;
		w.t_s = v[0];
		for (int i = 0; i < 3; i++)
			w.pos_m[i] = v[1 + i];
		if (t.size() == 5)
			w.yaw_deg = v[4];
		p.push_back(w);
		return 1;
	}
	if (sec == "targets" && key == "target") {
		Target g;
		double v[4];
		if (t.size() != 7 && t.size() != 9)
			return set_why(why, whylen, "expected 'name sphere|board x y z radius_m COLOUR' (a colour name or 'b g r')");
		g.name = t[0];
		g.shape = t[1];
		if (g.shape != "sphere" && g.shape != "board")
			return set_why(why, whylen, "shape '" + g.shape + "' must be sphere or board");
		for (int i = 0; i < 4; i++)
			if (!number(t[2 + i], v[i]))
				return set_why(why, whylen, "'" + t[2 + i] + "' is not a number");
		for (int i = 0; i < 3; i++)
			g.pos_m[i] = v[i];
		g.radius_m = v[3];
		if (g.radius_m <= 0.01 || g.radius_m > 5)
			return set_why(why, whylen, "radius_m must be in (0.01, 5]");
		if (t.size() == 9) {
			for (int i = 0; i < 3; i++)
				if (!number(t[6 + i], g.bgr[i]) || g.bgr[i] < 0 || g.bgr[i] > 255)
					return set_why(why, whylen, "colour '" + t[6 + i] + "' must be 0..255 (b g r)");
		} else {
			bool found = false;
			for (const Named &n : kColours)
				if (t[6] == n.name) {
					std::memcpy(g.bgr, n.bgr, sizeof g.bgr);
					found = true;
				}
			if (!found)
				return set_why(why, whylen, "unknown colour '" + t[6] + "' (red, green, blue, yellow, orange, white, black, magenta, cyan, or 'b g r')");
		}
		c.s->scene.targets.push_back(g);
		return 1;
	}
	if (sec == "light" && key == "key") {
		double v[2];
		if (t.size() != 2 || !number(t[0], v[0]) || !number(t[1], v[1]))
			return set_why(why, whylen, "expected 't_s factor' (daylight x [world] surface_light)");
		std::vector<LightKey> &k = c.s->scene.light;
		if (v[0] < 0 || (!k.empty() && v[0] <= k.back().t_s))
			return set_why(why, whylen, "times must be >= 0 and increase");
		if (v[1] < 0 || v[1] > 10)
			return set_why(why, whylen, "factor must be in [0, 10]");
		k.push_back(LightKey{v[0], v[1]});
		return 1;
	}
	if (sec == "camera_path" && key == "key") {
		double v[6];
		if (t.size() != 6)
			return set_why(why, whylen, "expected 't_s x y z yaw_deg pitch_deg' (m, world; pitch positive looks down)");
		for (int i = 0; i < 6; i++)
			if (!number(t[i], v[i]))
				return set_why(why, whylen, "'" + t[i] + "' is not a number");
		std::vector<CameraKey> &k = c.s->path_keys;
		if (v[0] < 0 || (!k.empty() && v[0] <= k.back().t_s))
			return set_why(why, whylen, "times must be >= 0 and increase");
		if (std::fabs(v[5]) > 80)
			return set_why(why, whylen, "pitch_deg must be in [-80, 80]");
		CameraKey ck;
		ck.t_s = v[0];
		for (int i = 0; i < 3; i++)
			ck.pos_m[i] = v[1 + i];
		ck.yaw_deg = v[4];
		ck.pitch_deg = v[5];
		k.push_back(ck);
		return 1;
	}
	return 0;
}

// The world type's optics when the spec does not say (as the scenarios' presets).
void world_preset(World &w)
{
	if (w.kind == WorldKind::OpenWater) {
		w.water.density_kg_m3 = 1025;
		w.optics.attenuation_bgr_per_m[0] = 0.08, w.optics.attenuation_bgr_per_m[1] = 0.10;
		w.optics.attenuation_bgr_per_m[2] = 0.45;
		w.optics.turbidity_per_m = 0.15;
		w.optics.backscatter_bgr[0] = 110, w.optics.backscatter_bgr[1] = 120, w.optics.backscatter_bgr[2] = 40;
	} else {
		w.optics.attenuation_bgr_per_m[0] = 0.04, w.optics.attenuation_bgr_per_m[1] = 0.06;
		w.optics.attenuation_bgr_per_m[2] = 0.35;
		w.optics.turbidity_per_m = 0.02;
	}
}

std::string stem(const std::string &path)
{
	size_t a = path.find_last_of('/');
	std::string s = a == std::string::npos ? path : path.substr(a + 1);
	const size_t dot = s.rfind('.');
	return dot == std::string::npos || dot == 0 ? s : s.substr(0, dot);
}

// Catmull-Rom through the keys' values (clamped ends), at t.
double spline(const std::vector<CameraKey> &k, double t, double (*get)(const CameraKey &))
{
	const size_t n = k.size();
	if (n == 1 || t <= k.front().t_s)
		return get(k.front());
	if (t >= k.back().t_s)
		return get(k.back());
	size_t i = 0;
	while (i + 2 < n && t >= k[i + 1].t_s)
		i++;
	const double t0 = k[i].t_s, t1 = k[i + 1].t_s, h = t1 - t0;
	const double u = (t - t0) / h;
	const double p0 = get(k[i]), p1 = get(k[i + 1]);
	// tangents (per unit time), zero at the ends: the camera starts and stops gently
	const double m0 = i > 0 ? (p1 - get(k[i - 1])) / (t1 - k[i - 1].t_s) : 0;
	const double m1 = i + 2 < n ? (get(k[i + 2]) - p0) / (k[i + 2].t_s - t0) : 0;
	const double u2 = u * u, u3 = u2 * u;
	return (2 * u3 - 3 * u2 + 1) * p0 + (u3 - 2 * u2 + u) * h * m0 + (-2 * u3 + 3 * u2) * p1 +
	       (u3 - u2) * h * m1;
}

double kx(const CameraKey &k) { return k.pos_m[0]; }
double ky(const CameraKey &k) { return k.pos_m[1]; }
double kz(const CameraKey &k) { return k.pos_m[2]; }
double kyaw(const CameraKey &k) { return k.yaw_deg; }
double kpitch(const CameraKey &k) { return k.pitch_deg; }

double wrap_pi(double a)
{
	return std::remainder(a, 2 * M_PI);
}

// Where the object called name is at t (world), false when there is no such object.
bool object_at(const SequenceSpec &s, const std::string &name, double t, double p[3])
{
	auto diver = [&](const DiverSpec &d) {
		const DiverPose dp = diver_pose(d, t);
		for (int i = 0; i < 3; i++)
			p[i] = dp.pos_m[i];
		return true;
	};
	if (name == "diver" && s.scene.diver.present)
		return diver(s.scene.diver);
	for (const DiverSpec &d : s.scene.divers)
		if (d.name == name)
			return diver(d);
	for (const Target &g : s.scene.targets)
		if (g.name == name) {
			std::memcpy(p, g.pos_m, sizeof g.pos_m);
			return true;
		}
	return false;
}

void pose_at(const SequenceSpec &s, double t, double pos[3], double &yaw, double &pitch)
{
	pos[0] = spline(s.path_keys, t, kx);
	pos[1] = spline(s.path_keys, t, ky);
	pos[2] = spline(s.path_keys, t, kz);
	yaw = spline(s.path_keys, t, kyaw) * M_PI / 180;
	pitch = spline(s.path_keys, t, kpitch) * M_PI / 180;
	double q[3];
	if (!s.follow.empty() && object_at(s, s.follow, std::max(0.0, t - s.follow_lag_s), q)) {
		const double dx = q[0] - pos[0], dy = q[1] - pos[1], dz = q[2] - pos[2];
		const double h = std::sqrt(dx * dx + dy * dy);
		if (h > 0.3) {
			yaw += s.follow_gain * wrap_pi(std::atan2(dy, dx) - yaw);
			pitch += s.follow_gain * (std::atan2(-dz, h) - pitch);
		}
	}
}

void rotation(double yaw, double pitch, double R[9])
{
	// columns: camera x (image right), y (image down), z (optical axis), in the world
	const double f[3] = {std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw), -std::sin(pitch)};
	const double r[3] = {std::sin(yaw), -std::cos(yaw), 0};
	const double d[3] = {f[1] * r[2] - f[2] * r[1], f[2] * r[0] - f[0] * r[2], f[0] * r[1] - f[1] * r[0]};
	for (int i = 0; i < 3; i++) {
		R[3 * i + 0] = r[i];
		R[3 * i + 1] = d[i];
		R[3 * i + 2] = f[i];
	}
}

} // namespace

bool sequence_load(const std::string &path, SequenceSpec &out, std::string &err)
{
	Raw r{};
	SequenceSpec s;
	Ctx ctx;
	ctx.s = &s;
	char e[DB_CONFIG_ERR_LEN];
	int lines[kKeys];
	if (db_config_load_lines(path.c_str(), keys, kKeys, &r, list_key, &ctx, lines, e)) {
		err = e;
		return false;
	}
	s.path = path;
	s.name = r.name[0] ? r.name : stem(path);
	s.description = r.description;
	s.seed = r.seed;
	s.duration_s = r.duration_s;
	s.camera_file = r.camera;
	s.object = r.object;
	if (!camera_load(s.camera_file, s.camera, err)) {
		err = path + ": [sequence] camera: " + err;
		return false;
	}
	World &w = s.world;
	if (!world_kind_parse(r.world, w.kind) || w.kind == WorldKind::Beach) {
		err = path + ": [world] type: '" + r.world + "' (pool or open_water)";
		return false;
	}
	world_preset(w);
	w.pool_length_m = r.pool_length;
	w.pool_width_m = r.pool_width;
	w.pool_start_x_m = r.pool_start_x;
	w.shallow_depth_m = r.shallow;
	w.deep_depth_m = r.deep;
	w.depth_m = r.depth;
	for (int i = 0; i < 3; i++) {
		if (r.attenuation[i] >= 0)
			w.optics.attenuation_bgr_per_m[i] = r.attenuation[i];
		if (r.backscatter[i] >= 0)
			w.optics.backscatter_bgr[i] = r.backscatter[i];
	}
	if (r.turbidity >= 0)
		w.optics.turbidity_per_m = r.turbidity;
	if (r.surface_light >= 0)
		w.optics.surface_light = r.surface_light;
	w.optics.caustics = r.caustics;
	static const char *const names[kMaxDivers] = {"diver", "diver2", "diver3"};
	for (int i = 0; i < kMaxDivers; i++) {
		if (ctx.paths[i].empty())
			continue;
		DiverSpec d;
		d.present = true;
		d.name = names[i];
		d.path = ctx.paths[i];
		d.kick_hz = r.diver[i].kick_hz;
		d.kick_amplitude_deg = r.diver[i].kick_amplitude_deg;
		d.height_m = r.diver[i].height_m;
		d.gait = r.diver[i].gait;
		if (d.gait != "flutter" && d.gait != "frog") {
			err = path + ": [" + names[i] + "] gait: '" + d.gait + "' (flutter or frog)";
			return false;
		}
		std::memcpy(d.suit_bgr, r.diver[i].suit, sizeof d.suit_bgr);
		std::memcpy(d.fin_bgr, r.diver[i].fin, sizeof d.fin_bgr);
		if (i == 0)
			s.scene.diver = d;
		else
			s.scene.divers.push_back(d);
	}
	SurfaceGlare &g = s.scene.glare;
	g.strength = r.glare_strength;
	g.glint_spacing_m = r.glint_spacing;
	g.glint_size_m = r.glint_size;
	g.flicker_hz = r.flicker_hz;
	g.shafts = r.shafts;
	g.fade_depth_m = r.fade_depth;
	s.follow = r.follow;
	s.follow_gain = r.follow_gain;
	s.follow_lag_s = r.follow_lag;
	if (s.path_keys.empty()) {
		err = path + ": [camera_path] key: at least one 't_s x y z yaw_deg pitch_deg' line is needed";
		return false;
	}
	double p[3];
	if (!s.follow.empty() && !object_at(s, s.follow, 0, p)) {
		err = path + ": [camera_path] follow: no object '" + s.follow + "' in the sequence";
		return false;
	}
	if (!object_at(s, s.object, 0, p)) {
		err = path + ": [sequence] object: no object '" + s.object + "' in the sequence";
		return false;
	}
	for (const CameraKey &k : s.path_keys)
		if (k.pos_m[2] >= -0.05 || k.pos_m[2] < w.ground_z(k.pos_m[0], k.pos_m[1]) ||
		    !w.inside(k.pos_m[0], k.pos_m[1])) {
			char buf[160];
			std::snprintf(buf, sizeof buf, "the camera at %.3g s (%.3g %.3g %.3g) is not under water inside the world",
				      k.t_s, k.pos_m[0], k.pos_m[1], k.pos_m[2]);
			err = path + ": [camera_path] key: " + buf;
			return false;
		}
	out = std::move(s);
	return true;
}

int sequence_frames(const SequenceSpec &s)
{
	return std::max(1, (int)std::lround(s.duration_s * s.camera.fps));
}

CameraPose sequence_camera_pose(const SequenceSpec &s, double t_s)
{
	CameraPose c{};
	double yaw, pitch;
	pose_at(s, t_s, c.pos_m, yaw, pitch);
	rotation(yaw, pitch, c.R_cam_to_world);
	const double h = 1e-3;
	double pa[3], pb[3], ya, yb, pia, pib;
	pose_at(s, t_s + h, pa, ya, pia);
	pose_at(s, std::max(0.0, t_s - h), pb, yb, pib);
	const double dt = t_s + h - std::max(0.0, t_s - h);
	for (int i = 0; i < 3; i++)
		c.vel_m_s[i] = (pa[i] - pb[i]) / dt;
	// omega: yaw about world z, pitch about the camera's x axis (image right; positive pitch
	// looks down, a rotation about +right)
	const double wy = wrap_pi(ya - yb) / dt, wp = (pia - pib) / dt;
	for (int i = 0; i < 3; i++)
		c.omega_world_rad_s[i] = wp * c.R_cam_to_world[3 * i];
	c.omega_world_rad_s[2] += wy;
	return c;
}

int sequence_render(const SequenceSpec &s, const std::string &out_dir, std::string &err,
		    void (*progress)(int done, int total))
{
	Renderer r(s.camera, s.world, s.scene, (uint64_t)s.seed);
	FrameRecorder rec;
	if (!rec.open(out_dir + "/video.avi", out_dir + "/truth.txt", s.camera, err))
		return -EIO;
	const int n = sequence_frames(s);
	cv::Mat img;
	FrameTruth truth;
	for (int i = 0; i < n; i++) {
		const double t = (i + 1) / s.camera.fps;
		r.render(t, sequence_camera_pose(s, t), img, truth);
		rec.write(img, truth);
		if (progress)
			progress(i + 1, n);
	}
	rec.close();
	return 0;
}

} // namespace db::sim
