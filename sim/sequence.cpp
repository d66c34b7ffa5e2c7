// SPDX-License-Identifier: Apache-2.0
//
// Evaluation sequences (sim/sequence.h): the spec loader, the scripted camera and the render loop.
#include "sequence.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstring>

#include "db_config.h"
#include "recorder.h"
#include "render.h"
#include "scene_ini.h"

namespace db::sim {

namespace {

struct Raw {
	char name[64];
	char description[160];
	int seed;
	double duration_s;
	char camera[256];
	char object[64];
	char follow[64];
	double follow_gain, follow_lag;
};

#define OFF(f) offsetof(Raw, f)
#define SZ(f) sizeof(((Raw *)nullptr)->f)
#define D(sec, key, field, lo, hi, def, help) {sec, key, DB_CONFIG_DOUBLE, OFF(field), 0, lo, hi, def, help}
#define S(sec, key, field, def, help) {sec, key, DB_CONFIG_STRING, OFF(field), SZ(field), 0, 0, def, help}
const db_config_key keys[] = {
	S("sequence", "name", name, "", "text; default the file's stem"),
	S("sequence", "description", description, "", "one line for the results table"),
	{"sequence", "seed", DB_CONFIG_INT, OFF(seed), 0, 0, 2147483647, "1", "sensor-noise seed"},
	D("sequence", "duration_s", duration_s, 0.2, 120, "12", "s of video"),
	S("sequence", "camera", camera, "config/cameras/front-720x480.ini", "camera model file"),
	S("sequence", "object", object, "diver", "what the trackers follow: diver, diver2, a target"),
	S("camera_path", "follow", follow, "", "an object to turn toward (diver, diver2, a target); empty = none"),
	D("camera_path", "follow_gain", follow_gain, 0, 1, "0.7", "0..1 of the way toward it"),
	D("camera_path", "follow_lag_s", follow_lag, 0, 5, "0.5", "s: aims where it was this long ago"),
};
constexpr size_t kKeys = sizeof keys / sizeof keys[0];

int set_why(char *why, size_t n, const std::string &s)
{
	std::snprintf(why, n, "%s", s.c_str());
	return -1;
}

struct Ctx {
	SequenceSpec *s;
	SceneIniCtx scene;
};

int list_key(void *user, const char *section, const char *name, const char *value, int line, char *why,
	     size_t whylen)
{
	Ctx &c = *static_cast<Ctx *>(user);
	std::string w;
	if (const int rc = scene_ini_key(c.scene, section, name, value, line, w))
		return rc < 0 ? set_why(why, whylen, w) : rc;
	const std::string sec = section, key = name;
	const std::vector<std::string> t = scene_ini_split(value);
	if (sec == "camera_path" && key == "key") {
		double v[6];
		if (t.size() != 6)
			return set_why(why, whylen, "expected 't_s x y z yaw_deg pitch_deg' (m, world; pitch positive looks down)");
		for (int i = 0; i < 6; i++)
			if (!scene_ini_number(t[i], v[i]))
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
	scene_ini_init(ctx.scene, s.world, s.scene, false);
	char e[DB_CONFIG_ERR_LEN];
	int lines[kKeys];
	if (db_config_load_lines(path.c_str(), keys, kKeys, &r, list_key, &ctx, lines, e)) {
		err = e;
		return false;
	}
	s.path = path;
	s.name = r.name[0] ? r.name : stem(path);
	// The name is a folder under the render cache: one path component, nothing that climbs out.
	bool plain = !s.name.empty() && s.name != "." && s.name != "..";
	for (char ch : s.name)
		plain = plain && (std::isalnum(static_cast<unsigned char>(ch)) || ch == '-' || ch == '_' || ch == '.');
	if (!plain) {
		err = path + ": [sequence] name '" + s.name +
		      "': expected letters, digits, '-', '_' or '.' (it names the render's folder)";
		return false;
	}
	s.description = r.description;
	s.seed = r.seed;
	s.duration_s = r.duration_s;
	s.camera_file = r.camera;
	s.object = r.object;
	if (!camera_load(s.camera_file, s.camera, err)) {
		err = path + ": [sequence] camera: " + err;
		return false;
	}
	if (!scene_ini_finish(ctx.scene, path, err))
		return false;
	const World &w = s.world;
	if (w.kind == WorldKind::Beach) {
		err = scene_ini_at(path, scene_ini_line(ctx.scene, "world", "type"), "world", "type",
				   "'beach': a sequence's world is pool or open_water (a camera in air is not supported)");
		return false;
	}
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
