// SPDX-License-Identifier: Apache-2.0
//
// The simulator's underwater camera: renders the world (pool, open water or beach), the diver
// with the card being shown, and the targets from a camera pose, through the water's optics, and
// reports the exact ground truth of the frame.  docs/simulator.md describes the models.
//
// Deterministic: the same camera, world, scene, seed, time and pose give identical pixels (no
// threads, no clocks; the noise comes from a table filled from the seed at construction).
// Real-time path: every image-sized buffer is made in the constructor (the card textures too);
// render() itself only makes small ones (the card's homography, the truth's name strings) and
// reallocates the caller's image only if its size differs.
#ifndef DB_SIM_RENDER_H
#define DB_SIM_RENDER_H

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "camera.h"
#include "scene.h"
#include "world.h"

namespace db::sim {

struct MarkerTruth {
	std::string dictionary; // aruco predefined dictionary name, as in the scene
	int id = 0;
	// The marker's outer corners (black border included) in px, in the order aruco's detector
	// returns them: the top-left, top-right, bottom-right, bottom-left of the marker as drawn.
	double corners_px[4][2] = {};
	// In front of the camera, facing it, all four corners inside the image, and no diver part
	// drawn over the card overlaps the marker's bounding box (conservative occlusion test).
	bool visible = false;
	double distance_m = 0; // camera to the marker's centre
};

struct BoxTruth {
	std::string name; // "diver" or the target's name
	// The box has a non-empty intersection with the image and the object is in front of the
	// camera; targets also need their centre not to be under a nearer diver part.
	bool visible = false;
	// Tight box of the part of the projected outline inside the image (diver: body, head,
	// tank, arms, legs, fins and the card in hand), px: x, y of the top-left corner and the
	// size, in the corners' coordinates (pixel centres at integers, so the image spans -0.5 ..
	// width - 0.5).  The outlines are exact; the drawing is anti-aliased and may tint pixels up
	// to about 1.5 px outside.  Zero when not visible.
	double x_px = 0, y_px = 0, w_px = 0, h_px = 0;
	double pos_world_m[3] = {0, 0, 0}; // diver: the chest; target: its centre
	double pos_cam_m[3] = {0, 0, 0};   // the same point in the camera frame
	double distance_m = 0;
};

struct FrameTruth {
	uint64_t frame = 0; // llround(t_s * fps)
	uint64_t t_us = 0;  // llround(t_s * 1e6), the middle of the exposure
	BoxTruth diver;
	double diver_kick_hz = 0;
	double diver_yaw_rad = 0;
	// The two fin tips (left, right; the middle of each fin's trailing edge), px, and whether
	// each is in front of the camera.  Used to check the kick.
	double fin_tip_px[2][2] = {};
	bool fin_tip_valid[2] = {false, false};
	std::vector<MarkerTruth> markers; // the card being shown (at most one today)
	std::vector<BoxTruth> targets;	  // in Scene::targets order
};

// Renderer options not in the camera file (tests turn effects off).
struct RenderOptions {
	bool noise = true;	 // sensor noise (CameraModel::noise_sigma)
	bool motion_blur = true; // directional blur from the camera's motion over the exposure
	bool vignetting = true;
	bool draw_diver = true; // false: the diver and the card are neither drawn nor reported
};

class Renderer
{
      public:
	// Keeps copies of cam, world and scene.  seed selects the noise.
	Renderer(const CameraModel &cam, const World &world, const Scene &scene, uint64_t seed,
		 const RenderOptions &opt = RenderOptions());
	~Renderer();
	Renderer(const Renderer &) = delete;
	Renderer &operator=(const Renderer &) = delete;

	// Render the view at t_s from pose into out (CV_8UC3 BGR, cam.height x cam.width;
	// reallocated only if the size or type differs) and fill truth.
	void render(double t_s, const CameraPose &pose, cv::Mat &out, FrameTruth &truth);

	const CameraModel &camera() const;

      private:
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

// The card texture the renderer uses (also for tools and tests): a white square of
// card_px x card_px with the marker (border_bits = 1) drawn by cv::aruco::drawMarker in its
// middle, marker_px wide.  The marker's outer corners in the texture, pixel-centre convention,
// are at (q - 0.5, q - 0.5) .. (q + marker_px - 0.5, ...), q = (card_px - marker_px) / 2.
// Returns false for an unknown dictionary name or an id outside it.
bool render_card_texture(const std::string &dictionary, int id, int marker_px, int card_px,
			 cv::Mat &out_gray);
// An aruco predefined dictionary by name ("DICT_4X4_50", ...); -1 when unknown.
int render_dictionary_id(const std::string &name);

} // namespace db::sim
#endif
