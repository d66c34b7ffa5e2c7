// SPDX-License-Identifier: Apache-2.0
//
// What is in the water besides the robot, as the scenario file describes it: the diver (a path
// with times, a kick gait), the cards the diver shows and when, and coloured targets.  The
// renderer draws them; the ground truth reports them.  Plain data, world frame (x forward, y
// left, z up, surface z = 0).
#ifndef DB_SIM_SCENE_H
#define DB_SIM_SCENE_H

#include <string>
#include <vector>

namespace db::sim {

// The diver is at pos_m at time t_s and moves in a straight line to the next waypoint.  Heading
// follows the direction of travel unless yaw_deg is given (NaN = follow); before the first and
// after the last waypoint the diver holds still.
struct DiverWaypoint {
	double t_s = 0;
	double pos_m[3] = {0, 0, 0}; // the diver's chest
	double yaw_deg = 0.0 / 0.0;  // NaN: face the direction of travel
};

struct DiverSpec {
	bool present = false;
	std::string name = "diver";      // Scene::divers: the name the ground truth reports it by
	std::vector<DiverWaypoint> path;
	double kick_hz = 1.5;            // flutter-kick frequency, the thesis's 1-2 Hz band
	double kick_amplitude_deg = 25;  // each leg's swing about the hip, peak
	std::string gait = "flutter";    // "flutter" (legs in antiphase) or "frog" (in phase)
	double suit_bgr[3] = {40, 40, 40};   // a black wetsuit
	double fin_bgr[3] = {0, 200, 255};   // yellow fins (BGR)
	double height_m = 1.75;
};

// A card held by the diver at arm's length in front of the chest, facing along the diver's
// heading, from t_s for duration_s.  dictionary: an OpenCV aruco predefined dictionary name
// ("DICT_4X4_50", "DICT_APRILTAG_36h11", ...).
struct CardShow {
	double t_s = 0;
	double duration_s = 1;
	std::string dictionary = "DICT_APRILTAG_36h11";
	int id = 0;
	double size_m = 0.20;      // marker side, black border included
	double tilt_deg = 0;       // rotation of the card about its own normal
};

// A coloured target fixed in the world.
struct Target {
	std::string name;
	std::string shape = "sphere"; // "sphere" or "board" (a square facing -x, side 2 * radius)
	double pos_m[3] = {0, 0, 0};
	double radius_m = 0.15;
	double bgr[3] = {0, 0, 255};  // red
};

// Daylight over time: at t_s the surface light is this factor times World::optics.surface_light;
// linear between keys, held before the first and after the last (clouds, the sun going behind a
// boat, a dive light switched on).
struct LightKey {
	double t_s = 0;
	double factor = 1;
};

// Surface glare (a render effect): sun glints sparkling on the underside of the surface (seen
// where the view reaches the surface) and bright moving sheets of light slanting down from the
// top of the image (sun shafts).  Both fade with the camera's depth.  strength 0 = off.
struct SurfaceGlare {
	double strength = 0;        // 0..2, peak extra brightness relative to full white
	double glint_spacing_m = 0.5; // tunable: one glint per cell of this size on the surface
	double glint_size_m = 0.08;   // tunable: a glint's radius on the surface
	double flicker_hz = 1.2;      // tunable: how fast glints come and go
	double shafts = 0.5;          // sheets' share of the strength, 0 = glints only
	double fade_depth_m = 4;      // tunable: the effect falls as exp(-camera depth / this)
};

struct Scene {
	DiverSpec diver;
	std::vector<CardShow> cards;
	std::vector<Target> targets;
	// Further divers (no cards): drawn like the diver and reported in FrameTruth::targets after
	// the targets, each by its DiverSpec::name ("diver2", ...).  Empty by default.
	std::vector<DiverSpec> divers;
	std::vector<LightKey> light; // empty: constant daylight
	SurfaceGlare glare;          // off by default
};

// The daylight factor of s.light at t (1 when there are no keys).
inline double light_factor(const Scene &s, double t_s)
{
	const std::vector<LightKey> &k = s.light;
	if (k.empty())
		return 1;
	if (t_s <= k.front().t_s)
		return k.front().factor;
	for (size_t i = 0; i + 1 < k.size(); i++)
		if (t_s < k[i + 1].t_s) {
			const double dt = k[i + 1].t_s - k[i].t_s;
			const double u = dt > 0 ? (t_s - k[i].t_s) / dt : 1;
			return k[i].factor + u * (k[i + 1].factor - k[i].factor);
		}
	return k.back().factor;
}

// The diver's pose and kick phase at time t (interpolated along the path).
struct DiverPose {
	double pos_m[3];
	double yaw_rad;
	double kick_phase_rad; // 2*pi*kick_hz*t: the left leg's swing is amplitude * sin(phase)
	double speed_m_s;
};
DiverPose diver_pose(const DiverSpec &d, double t_s);
// The card being shown at t, or nullptr.
const CardShow *card_at(const Scene &s, double t_s);

} // namespace db::sim
#endif
