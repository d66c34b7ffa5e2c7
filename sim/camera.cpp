// SPDX-License-Identifier: Apache-2.0
#include "camera.h"

#include <cmath>
#include <cstddef>

#include "db_config.h"

namespace db::sim {

namespace {

// The loader writes into a plain struct (db_config needs fixed-size storage), then we copy.
struct CameraRaw {
	char name[64];
	int width, height;
	double fx, fy, cx, cy, fps;
	double mount_pos_m[3];
	double mount_rpy_deg[3];
	double exposure_s, noise_sigma, vignetting;
	int blur_max_px;
};

// clang-format off
#define OFF(f) offsetof(CameraRaw, f)
#define D(sec, key, field, lo, hi, def, help) {sec, key, DB_CONFIG_DOUBLE, OFF(field), 0, lo, hi, def, help}
#define I(sec, key, field, lo, hi, def, help) {sec, key, DB_CONFIG_INT, OFF(field), 0, lo, hi, def, help}
// clang-format on

const db_config_key keys[] = {
    {"camera", "name", DB_CONFIG_STRING, OFF(name), sizeof(CameraRaw::name), 0, 0, nullptr, "text"},
    I("camera", "width", width, 16, 8192, nullptr, "image width, px"),
    I("camera", "height", height, 16, 8192, nullptr, "image height, px"),
    D("camera", "fx", fx, 1, 1e5, nullptr, "focal length along x, px"),
    D("camera", "fy", fy, 1, 1e5, nullptr, "focal length along y, px"),
    D("camera", "cx", cx, -1e5, 1e5, nullptr,
      "principal point x, px; (width - 1) / 2 when centred"),
    D("camera", "cy", cy, -1e5, 1e5, nullptr,
      "principal point y, px; (height - 1) / 2 when centred"),
    D("camera", "fps", fps, 0.1, 1000, "15", "frames per second"),
    {"mount", "position_m", DB_CONFIG_DOUBLES, OFF(mount_pos_m), 3, -5, 5, "0.30 0 0.02",
     "x y z of the optical centre in the body frame, m"},
    {"mount", "rpy_deg", DB_CONFIG_DOUBLES, OFF(mount_rpy_deg), 3, -180, 180, "0 0 0",
     "roll pitch yaw from looking along body +x, deg (positive pitch looks down)"},
    D("sensor", "exposure_s", exposure_s, 0, 1, "0.008", "shutter time, s (motion blur length)"),
    D("sensor", "noise_sigma", noise_sigma, 0, 50, "2", "Gaussian noise, grey levels"),
    D("sensor", "vignetting", vignetting, 0, 1, "0.25", "brightness lost in the corners, 0..1"),
    I("sensor", "blur_max_px", blur_max_px, 0, 64, "12", "cap on the motion-blur length, px"),
};

void mat_mul3(const double a[9], const double b[9], double out[9])
{
	for (int r = 0; r < 3; r++)
		for (int c = 0; c < 3; c++)
			out[3 * r + c] =
			    a[3 * r] * b[c] + a[3 * r + 1] * b[3 + c] + a[3 * r + 2] * b[6 + c];
}

void mat_vec3(const double m[9], const double v[3], double out[3])
{
	for (int r = 0; r < 3; r++)
		out[r] = m[3 * r] * v[0] + m[3 * r + 1] * v[1] + m[3 * r + 2] * v[2];
}

} // namespace

bool camera_load(const std::string &path, CameraModel &out, std::string &err)
{
	CameraRaw raw{};
	char e[DB_CONFIG_ERR_LEN];
	if (db_config_load(path.c_str(), keys, sizeof keys / sizeof keys[0], &raw, e)) {
		err = e;
		return false;
	}
	if (raw.cx < 0 || raw.cx > raw.width - 1) {
		err = path + ": [camera] cx: must lie inside the image, 0 .. width - 1";
		return false;
	}
	if (raw.cy < 0 || raw.cy > raw.height - 1) {
		err = path + ": [camera] cy: must lie inside the image, 0 .. height - 1";
		return false;
	}
	if (raw.exposure_s > 1.0 / raw.fps) {
		err = path + ": [sensor] exposure_s: longer than one frame (1 / fps)";
		return false;
	}
	CameraModel c;
	c.name = raw.name;
	c.width = raw.width;
	c.height = raw.height;
	c.fx = raw.fx;
	c.fy = raw.fy;
	c.cx = raw.cx;
	c.cy = raw.cy;
	c.fps = raw.fps;
	for (int i = 0; i < 3; i++) {
		c.mount_pos_m[i] = raw.mount_pos_m[i];
		c.mount_rpy_deg[i] = raw.mount_rpy_deg[i];
	}
	c.exposure_s = raw.exposure_s;
	c.noise_sigma = raw.noise_sigma;
	c.vignetting = raw.vignetting;
	c.blur_max_px = raw.blur_max_px;
	out = c;
	return true;
}

void camera_mount_rotation(const CameraModel &c, double R[9])
{
	// Default: camera x (right) = body -y, camera y (down) = body -z, camera z = body +x.
	static const double R0[9] = {0, 0, 1, -1, 0, 0, 0, -1, 0};
	const double k = M_PI / 180;
	const double cr = std::cos(c.mount_rpy_deg[0] * k), sr = std::sin(c.mount_rpy_deg[0] * k);
	const double cp = std::cos(c.mount_rpy_deg[1] * k), sp = std::sin(c.mount_rpy_deg[1] * k);
	const double cyw = std::cos(c.mount_rpy_deg[2] * k), syw = std::sin(c.mount_rpy_deg[2] * k);
	const double Rz[9] = {cyw, -syw, 0, syw, cyw, 0, 0, 0, 1};
	const double Ry[9] = {cp, 0, sp, 0, 1, 0, -sp, 0, cp};
	const double Rx[9] = {1, 0, 0, 0, cr, -sr, 0, sr, cr};
	double zy[9], rpy[9];
	mat_mul3(Rz, Ry, zy);
	mat_mul3(zy, Rx, rpy);
	mat_mul3(rpy, R0, R);
}

CameraPose camera_pose(const CameraModel &c, const BodyState &b)
{
	double w = b.quat_wxyz[0], x = b.quat_wxyz[1], y = b.quat_wxyz[2], z = b.quat_wxyz[3];
	const double n = std::sqrt(w * w + x * x + y * y + z * z);
	if (n > 0) {
		w /= n;
		x /= n;
		y /= n;
		z /= n;
	} else {
		w = 1;
	}
	const double Rb[9] = {
	    1 - 2 * (y * y + z * z), 2 * (x * y - w * z),     2 * (x * z + w * y),
	    2 * (x * y + w * z),     1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
	    2 * (x * z - w * y),     2 * (y * z + w * x),     1 - 2 * (x * x + y * y)};
	double Rcb[9];
	camera_mount_rotation(c, Rcb);
	CameraPose p;
	mat_mul3(Rb, Rcb, p.R_cam_to_world);
	double m[3];
	mat_vec3(Rb, c.mount_pos_m, m);
	const double *wb = b.omega_body_rad_s;
	const double *r = c.mount_pos_m;
	const double wxr_body[3] = {wb[1] * r[2] - wb[2] * r[1], wb[2] * r[0] - wb[0] * r[2],
				    wb[0] * r[1] - wb[1] * r[0]};
	double wxr[3];
	mat_vec3(Rb, wxr_body, wxr);
	mat_vec3(Rb, wb, p.omega_world_rad_s);
	for (int i = 0; i < 3; i++) {
		p.pos_m[i] = b.pos_m[i] + m[i];
		p.vel_m_s[i] = b.vel_m_s[i] + wxr[i];
	}
	return p;
}

} // namespace db::sim
