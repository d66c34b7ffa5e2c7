// SPDX-License-Identifier: Apache-2.0
//
// The world the robot is in, chosen by the scenario ([world] type): the water (density, current,
// surge, optics) and the ground (pool floor and walls, open-water sand, a beach rising out of the
// water).  Shared by the physics (buoyancy, contacts, flow), the sensors (pressure) and the camera
// renderer (what is seen and how the water colours it).
//
// Frame: world x forward (north at start), y left, z up; the still water surface is z = 0, so a
// floor at depth d is z = -d and dry land is z > 0.  Pure data and pure functions of (t, x, y):
// deterministic, no state.
#ifndef DB_SIM_WORLD_H
#define DB_SIM_WORLD_H

namespace db::sim {

enum class WorldKind {
	Pool,      // 25 m long along x, floor sloping from shallow_depth_m to deep_depth_m, tiled, lane lines
	OpenWater, // flat sand at depth_m (10 m by default), current and surge, turbid
	Beach,     // a sand slope rising along +x from depth_m out of the water at shoreline_x_m
};

struct Water {
	double density_kg_m3 = 997.0;  // fresh water at 25 C; sea water about 1025
	double gravity_m_s2 = 9.80665;
	double atmospheric_pa = 101325.0;
	double temperature_c = 20.0;
	double current_m_s[3] = {0, 0, 0}; // world frame, steady part
	// Surge: an oscillating flow along surge_dir (unit, world) of this amplitude and period, with
	// the amplitude decaying with depth as exp(-k*depth), k = 2*pi / surge_wavelength_m (linear
	// wave theory's deep-water profile).  Amplitude 0 = no surge.
	double surge_amplitude_m_s = 0;
	double surge_period_s = 8;
	double surge_wavelength_m = 40;
	double surge_dir[3] = {1, 0, 0};
};

// What the camera sees through: per-channel attenuation (B, G, R order, OpenCV's), 1/m, so that
// a colour fades as exp(-c * distance); red goes first in real water.
struct Optics {
	double attenuation_bgr_per_m[3] = {0.05, 0.07, 0.35}; // clear pool water
	double turbidity_per_m = 0.02;     // extra scattering: raises backscatter, lowers contrast
	double backscatter_bgr[3] = {90, 70, 20}; // the veiling colour distant things fade into, 0..255
	double surface_light = 1.0;        // daylight at the surface, relative
	bool caustics = true;              // moving light patterns on surfaces near the top
};

struct World {
	WorldKind kind = WorldKind::Pool;
	Water water;
	Optics optics;
	// pool: x in [pool_start_x_m, pool_start_x_m + pool_length_m], y in [-w/2, w/2]
	double pool_length_m = 25;
	double pool_width_m = 12.5;
	double pool_start_x_m = -5;
	double shallow_depth_m = 2;        // at pool_start_x_m
	double deep_depth_m = 4;           // at the far end
	double tile_m = 0.25;              // floor tile pitch (render)
	double lane_spacing_m = 2.5;       // dark lane lines along x on the floor (render)
	// open water and beach: the sea floor's depth (open water: everywhere; beach: offshore)
	double depth_m = 10;
	double shoreline_x_m = 5;          // beach: where the slope meets the waterline
	double beach_slope = 0.1;          // beach: rise per metre along +x
	double ground_friction = 0.8;      // Coulomb coefficient of leg and hull contacts

	// Height of the floor or ground under (x, y), world z.  Below 0 it is under water.
	double ground_z(double x_m, double y_m) const;
	// Whether (x, y) is inside the pool's walls (always true for open water and beach).
	bool inside(double x_m, double y_m) const;
	// Water velocity at world point p and time t: current plus surge; zero above the surface.
	void flow(double t_s, const double p[3], double out_m_s[3]) const;
};

const char *world_kind_name(WorldKind k);
// "pool", "open_water", "beach"; false for anything else.
bool world_kind_parse(const char *text, WorldKind &out);

} // namespace db::sim
#endif
