// SPDX-License-Identifier: Apache-2.0
//
// The simulated camera: a pinhole model without distortion, mounted on the robot's body, loaded
// from config/cameras/*.ini.  Frames: world x forward, y left, z up (surface z = 0); body x
// forward, y left, z up; camera OpenCV's (z along the optical axis, x right, y down in the
// image).  Pixel coordinates follow OpenCV's calibration convention: the centre of the top-left
// pixel is (0, 0), so u = fx * x / z + cx with cx = (width - 1) / 2 for a centred axis.
#ifndef DB_SIM_CAMERA_H
#define DB_SIM_CAMERA_H

#include <string>

#include "physics.h"

namespace db::sim {

struct CameraModel {
	std::string name = "front";
	int width = 720, height = 480; // px
	double fx = 450, fy = 450;     // focal lengths, px
	double cx = 359.5, cy = 239.5; // principal point, px (pixel-centre convention)
	double fps = 15;	       // frame rate the simulator renders at
	// Mount in the body frame: position of the optical centre, m, and the rotation from the
	// default orientation (optical axis along body +x, image right = body -y, image down = body
	// -z) by roll about body x, then pitch about body y, then yaw about body z (R = Rz Ry Rx,
	// REP-103 sense: positive pitch tilts the view down, positive yaw turns it left).
	double mount_pos_m[3] = {0.30, 0, 0.02};
	double mount_rpy_deg[3] = {0, 0, 0};
	double exposure_s = 0.008; // shutter open time: the length of the motion blur
	double noise_sigma = 2.0;  // additive Gaussian sensor noise, grey levels (0..255)
	double vignetting = 0.25;  // brightness lost at the image corners, 0..1 (cos^4-like)
	int blur_max_px = 12;	   // cap on the motion-blur length, px (0: no blur)
};

// Load and validate config/cameras/*.ini ([camera], [mount], [sensor]).  On error returns false
// with err = "file:line: [section] key: why" (cross-key checks, which have no single line, name
// the file and the key).  out is written only on success.
bool camera_load(const std::string &path, CameraModel &out, std::string &err);

// Where the camera is and how it moves, world frame.
struct CameraPose {
	double pos_m[3];	  // optical centre
	double R_cam_to_world[9]; // row-major; columns are the camera's x, y, z axes in the world
	double vel_m_s[3];	  // of the optical centre
	double omega_world_rad_s[3]; // angular velocity
};
CameraPose camera_pose(const CameraModel &c, const BodyState &b);

// The camera's rotation relative to the body (row-major, camera -> body), from the mount angles.
void camera_mount_rotation(const CameraModel &c, double R_cam_to_body[9]);

} // namespace db::sim
#endif
