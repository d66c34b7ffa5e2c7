// SPDX-License-Identifier: Apache-2.0
//
// Evaluation sequences (config/eval/*.ini, docs/evaluation.md): a short rendered video with its
// exact ground truth, made by the camera renderer (sim/render.h) from a scripted camera path,
// without physics.  A spec gives the world and its optics, up to three divers (the first is
// "diver", the others are reported as targets "diver2", "diver3"), coloured targets, daylight
// keyframes, surface glare, and the camera's path: keyframes of position and heading, optionally
// turned toward an object ("follow", like a pilot keeping the diver roughly in view).  The scene's
// sections are read as scenario files read them (sim/scene_ini.h), without the physics' keys.
//
// Deterministic: the same spec gives the same frames and truth.
#ifndef DB_SIM_SEQUENCE_H
#define DB_SIM_SEQUENCE_H

#include <string>
#include <vector>

#include "camera.h"
#include "scene.h"
#include "world.h"

namespace db::sim {

// Where the camera is at t_s: position (world, m), heading (yaw, deg, 0 = +x, positive turns
// left) and pitch (deg, positive looks down).  Interpolated with Catmull-Rom splines (smooth),
// held before the first and after the last key.
struct CameraKey {
	double t_s = 0;
	double pos_m[3] = {0, 0, -2};
	double yaw_deg = 0;
	double pitch_deg = 0;
};

struct SequenceSpec {
	std::string path;               // the file it was loaded from
	std::string name;               // [sequence] name; the file's stem when not given
	int seed = 1;                   // sensor noise
	double duration_s = 12;         // frames: round(duration_s * camera fps), at t = 1/fps, 2/fps ...
	std::string camera_file = "config/cameras/front-720x480.ini";
	std::string object = "diver";   // what trackers follow in it (docs/evaluation.md)
	std::string description;        // [sequence] description: one line for the results table
	CameraModel camera;             // loaded from camera_file
	World world;
	Scene scene;
	std::vector<CameraKey> path_keys; // at least one
	std::string follow;             // "" or an object name ("diver", "diver2", a target)
	double follow_gain = 0.7;       // 0..1: how much of the way from the key's heading toward it
	double follow_lag_s = 0.5;      // the camera aims where the object was this long ago
};

// Load and validate; false with err "file:line: [section] key: why" (or "file: why").  Relative
// camera paths are taken as they are (the repository's root is the working directory).
bool sequence_load(const std::string &path, SequenceSpec &out, std::string &err);

// The camera's pose at t_s (velocity and rotation rate by central differences, for the renderer's
// motion blur).
CameraPose sequence_camera_pose(const SequenceSpec &s, double t_s);

// The number of frames of the sequence.
int sequence_frames(const SequenceSpec &s);

// Render every frame into out_dir/video.avi (Motion-JPEG) and out_dir/truth.txt (sim/recorder.h
// format); the folder must exist.  0, or -EIO with err naming the file.  progress(i, n) is called
// after each frame when not null.
int sequence_render(const SequenceSpec &s, const std::string &out_dir, std::string &err,
		    void (*progress)(int done, int total) = nullptr);

} // namespace db::sim
#endif
