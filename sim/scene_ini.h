// SPDX-License-Identifier: Apache-2.0
//
// The scene sections that scenario files (sim/scenario.h) and evaluation sequences
// (sim/sequence.h) share, read by one parser so that both formats mean the same by them:
//   [world]                   type, geometry, optics (and, for scenarios, the physics' water)
//   [diver] [diver2] [diver3] kick_hz kick_amplitude_deg height_m gait suit_bgr fin_bgr,
//                             waypoint = t_s x y z [yaw_deg] (repeated)
//   [targets]                 target = name sphere|board x y z radius_m COLOUR (repeated)
//   [light]                   key = t_s factor (repeated)
//   [glare]                   strength glint_spacing_m glint_size_m flicker_hz shafts fade_depth_m
// A loader offers every key of its file to scene_ini_key() first (from its db_config extra hook),
// then calls scene_ini_finish() once the file is read.  Messages are worded as db_config's own,
// so a key reads the same whichever table holds it.  Also the small helpers both loaders use.
#ifndef DB_SIM_SCENE_INI_H
#define DB_SIM_SCENE_INI_H

#include <string>
#include <vector>

#include "scene.h"
#include "world.h"

namespace db::sim {

constexpr int kSceneIniDivers = 3; // [diver], [diver2], [diver3]

// The scalar keys as read (db_config_parse_value writes them by offset), before
// scene_ini_finish() turns them into the World and the Scene.  -1 (or "-1 -1 -1"): the world
// type's preset.
struct SceneIniValues {
	char world[16];
	double density, pool_length, pool_width, pool_start_x, shallow, deep, depth, shoreline, slope, friction;
	double current[3], surge_amplitude, surge_period, surge_wavelength, surge_dir[3];
	double attenuation[3], turbidity, backscatter[3], surface_light;
	bool caustics;
	struct Diver {
		double kick_hz, kick_amplitude_deg, height_m;
		char gait[16];
		double suit[3], fin[3];
	} diver[kSceneIniDivers];
	double glare_strength, glint_spacing, glint_size, flicker_hz, shafts, fade_depth;
};

// One file's parse.  The caller owns world and scene (they must outlive the parse); targets and
// light keys go into scene as they are read, the rest at scene_ini_finish().
struct SceneIniCtx {
	World *world = nullptr;
	Scene *scene = nullptr;
	bool physics_keys = true;  // accept the [world] keys only the physics uses (density, friction,
	                           // current, surge, beach shape); false: they are unknown keys
	SceneIniValues v{};
	std::vector<int> lines;    // per key of the module's table: the line it was set on, 0 = default
	std::vector<DiverWaypoint> paths[kSceneIniDivers];
};

// Ready ctx for a file: every scalar takes its default.
void scene_ini_init(SceneIniCtx &ctx, World &world, Scene &scene, bool physics_keys);

// One key = value at line.  1: taken; 0: not one of this module's keys (the caller tries its
// own, or reports an unknown key); -1: a bad value, why says what is wrong and what is expected
// (for the caller to report as "file:line: [section] key: why").
int scene_ini_key(SceneIniCtx &ctx, const char *section, const char *name, const char *value, int line,
		  std::string &why);

// After the whole file: the world (its type's preset, then what the file sets) and the divers
// (the first is scene.diver, present when it has waypoints; [diver2]/[diver3] with waypoints go to
// scene.divers), the glare.  False with err "path:line: [section] key: why" when a value is
// found wrong only now (an unknown world type, a zero surge_dir, a gait that is not one).
bool scene_ini_finish(SceneIniCtx &ctx, const std::string &path, std::string &err);

// The line the module's key section/name was set on; 0 when it took its default (or is not one).
int scene_ini_line(const SceneIniCtx &ctx, const char *section, const char *name);

// Each world type's defaults: what a pool, the sea and a beach are like when a file is silent.
void scene_ini_world_preset(World &w);

// Helpers both loaders use.
// "path:line: [sec] key: why", without ":line" when line is 0 (a key that took its default).
std::string scene_ini_at(const std::string &path, int line, const char *sec, const char *key,
			 const std::string &why);
// A whole token as a finite number.
bool scene_ini_number(const std::string &tok, double &v);
// value's whitespace-separated tokens.
std::vector<std::string> scene_ini_split(const char *value);
// A colour by name (red green blue yellow orange white black magenta cyan) as B G R 0..255;
// false, bgr untouched, when it is not one.  scene_ini_colour_names() lists them ("red, green, ...").
bool scene_ini_colour(const std::string &name, double bgr[3]);
std::string scene_ini_colour_names();

} // namespace db::sim
#endif
