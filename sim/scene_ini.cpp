// SPDX-License-Identifier: Apache-2.0
//
// The shared scene sections (sim/scene_ini.h): the key table, the list keys, the world presets.
#include "scene_ini.h"

#include <cassert>
#include <cmath>
#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <sstream>

#include "db_config.h"

namespace db::sim {

namespace {

const char *const kDiverSections[kSceneIniDivers] = {"diver", "diver2", "diver3"};

struct SceneKey {
	db_config_key key;
	bool physics; // only the physics uses it: a scenario's, not a sequence's
};

#define OFF(f) offsetof(SceneIniValues, f)
#define SZ(f) sizeof(((SceneIniValues *)nullptr)->f)
#define D(sec, key, field, lo, hi, def, help) {sec, key, DB_CONFIG_DOUBLE, OFF(field), 0, lo, hi, def, help}
#define V3(sec, key, field, lo, hi, def, help) {sec, key, DB_CONFIG_DOUBLES, OFF(field), 3, lo, hi, def, help}
#define S(sec, key, field, def, help) {sec, key, DB_CONFIG_STRING, OFF(field), SZ(field), 0, 0, def, help}
#define B(sec, key, field, def, help) {sec, key, DB_CONFIG_BOOL, OFF(field), 0, 0, 0, def, help}
#define DIVER_KEYS(sec, i)                                                                            \
	{D(sec, "kick_hz", diver[i].kick_hz, 0.1, 5, "1.5", "flipper-kick frequency, Hz"), false},    \
	    {D(sec, "kick_amplitude_deg", diver[i].kick_amplitude_deg, 0, 60, "25", "deg"), false},   \
	    {D(sec, "height_m", diver[i].height_m, 1, 2.2, "1.75", "m"), false},                      \
	    {S(sec, "gait", diver[i].gait, "flutter", "flutter or frog"), false},                     \
	    {V3(sec, "suit_bgr", diver[i].suit, 0, 255, "40 40 40", "wetsuit colour, B G R"), false}, \
	    {V3(sec, "fin_bgr", diver[i].fin, 0, 255, "0 200 255", "fin colour, B G R"), false}

const SceneKey keys[] = {
	{S("world", "type", world, "pool", "pool, open_water or beach"), false},
	{D("world", "water_density_kg_m3", density, -1, 1100, "-1", "fresh 997, sea 1025; -1 = the world's"), true},
	{D("world", "pool_length_m", pool_length, 5, 100, "25", "m, along x"), false},
	{D("world", "pool_width_m", pool_width, 2, 100, "12.5", "m, along y"), false},
	{D("world", "pool_start_x_m", pool_start_x, -100, 0, "-5", "m, the shallow end's wall"), false},
	{D("world", "shallow_depth_m", shallow, 0.5, 20, "2", "m, at the shallow end"), false},
	{D("world", "deep_depth_m", deep, 0.5, 20, "4", "m, at the deep end"), false},
	{D("world", "depth_m", depth, 0.5, 200, "10", "m, sea floor (open water; beach offshore)"), false},
	{D("world", "shoreline_x_m", shoreline, -1000, 1000, "5", "m, beach: where the sand leaves the water"), true},
	{D("world", "beach_slope", slope, 0.01, 1, "0.1", "rise per metre along +x"), true},
	{D("world", "friction", friction, -1, 2, "-1", "Coulomb coefficient of ground contacts; -1 = the world's"), true},
	{V3("world", "current_m_s", current, -5, 5, "0 0 0", "x y z, m/s, world frame"), true},
	{D("world", "surge_amplitude_m_s", surge_amplitude, -1, 5, "-1", "m/s at the surface; -1 = the world's"), true},
	{D("world", "surge_period_s", surge_period, 1, 60, "8", "s"), true},
	{D("world", "surge_wavelength_m", surge_wavelength, 1, 1000, "40", "m (sets the decay with depth)"), true},
	{V3("world", "surge_dir", surge_dir, -1, 1, "1 0 0", "direction, world frame (normalised)"), true},
	{V3("world", "attenuation_bgr_per_m", attenuation, -1, 10, "-1 -1 -1", "1/m per channel B G R; -1 = the world's"), false},
	{D("world", "turbidity_per_m", turbidity, -1, 10, "-1", "1/m of scattering; -1 = the world's"), false},
	{V3("world", "backscatter_bgr", backscatter, -1, 255, "-1 -1 -1", "the water's veiling colour, B G R; -1 = the world's"), false},
	{D("world", "surface_light", surface_light, -1, 10, "-1", "daylight at the surface, relative; -1 = the world's"), false},
	{B("world", "caustics", caustics, "true", "moving light patterns near the surface"), false},
	DIVER_KEYS("diver", 0),
	DIVER_KEYS("diver2", 1),
	DIVER_KEYS("diver3", 2),
	{D("glare", "strength", glare_strength, 0, 2, "0", "peak extra brightness, x full white; 0 = off"), false},
	{D("glare", "glint_spacing_m", glint_spacing, 0.1, 5, "0.5", "m between glints on the surface"), false},
	{D("glare", "glint_size_m", glint_size, 0.01, 1, "0.08", "m, a glint's radius"), false},
	{D("glare", "flicker_hz", flicker_hz, 0.05, 10, "1.2", "Hz"), false},
	{D("glare", "shafts", shafts, 0, 1, "0.5", "share of the sun shafts, 0..1"), false},
	{D("glare", "fade_depth_m", fade_depth, 0.1, 100, "4", "m: glare falls as exp(-depth / this)"), false},
};
constexpr size_t kKeys = sizeof keys / sizeof keys[0];

struct Named {
	const char *name;
	double bgr[3];
};
const Named kColours[] = {
	{"red", {0, 0, 255}},      {"green", {0, 200, 0}},    {"blue", {255, 0, 0}},
	{"yellow", {0, 230, 255}}, {"orange", {0, 140, 255}}, {"white", {255, 255, 255}},
	{"black", {0, 0, 0}},      {"magenta", {255, 0, 255}}, {"cyan", {255, 255, 0}},
};

int diver_index(const std::string &sec)
{
	for (int i = 0; i < kSceneIniDivers; i++)
		if (sec == kDiverSections[i])
			return i;
	return -1;
}

int fail(std::string &why, const std::string &s)
{
	why = s;
	return -1;
}

// [diverN] waypoint = t_s x y z [yaw_deg], times increasing.
int waypoint(std::vector<DiverWaypoint> &path, const std::vector<std::string> &t, std::string &why)
{
	double v[5];
	if (t.size() < 4 || t.size() > 5)
		return fail(why, "expected 't_s x y z [yaw_deg]' (m, world frame; yaw: the way the diver faces)");
	for (size_t i = 0; i < t.size(); i++)
		if (!scene_ini_number(t[i], v[i]))
			return fail(why, "'" + t[i] + "' is not a number (expected 't_s x y z [yaw_deg]')");
	if (v[0] < 0)
		return fail(why, "time must be >= 0");
	if (!path.empty() && v[0] <= path.back().t_s)
		return fail(why, "waypoint times must increase");
	DiverWaypoint w;
	w.t_s = v[0];
	for (int i = 0; i < 3; i++)
		w.pos_m[i] = v[1 + i];
	if (t.size() == 5)
		w.yaw_deg = v[4];
	path.push_back(w);
	return 1;
}

// [targets] target = name sphere|board x y z radius_m COLOUR (a name or b g r).
int target(std::vector<Target> &out, const std::vector<std::string> &t, std::string &why)
{
	Target g;
	double v[4];
	if (t.size() != 7 && t.size() != 9)
		return fail(why, "expected 'name sphere|board x y z radius_m COLOUR' (a colour name or 'b g r')");
	g.name = t[0];
	g.shape = t[1];
	if (g.shape != "sphere" && g.shape != "board")
		return fail(why, "shape '" + g.shape + "' must be sphere or board");
	for (int i = 0; i < 4; i++)
		if (!scene_ini_number(t[2 + i], v[i]))
			return fail(why, "'" + t[2 + i] + "' is not a number");
	for (int i = 0; i < 3; i++)
		g.pos_m[i] = v[i];
	g.radius_m = v[3];
	if (g.radius_m <= 0.01 || g.radius_m > 5)
		return fail(why, "radius_m must be in (0.01, 5]");
	if (t.size() == 9) {
		for (int i = 0; i < 3; i++)
			if (!scene_ini_number(t[6 + i], g.bgr[i]) || g.bgr[i] < 0 || g.bgr[i] > 255)
				return fail(why, "colour '" + t[6 + i] + "' must be 0..255 (b g r)");
	} else if (!scene_ini_colour(t[6], g.bgr)) {
		return fail(why, "unknown colour '" + t[6] + "' (" + scene_ini_colour_names() + ", or 'b g r')");
	}
	out.push_back(g);
	return 1;
}

// [light] key = t_s factor, times increasing.
int light_key(std::vector<LightKey> &k, const std::vector<std::string> &t, std::string &why)
{
	double v[2];
	if (t.size() != 2 || !scene_ini_number(t[0], v[0]) || !scene_ini_number(t[1], v[1]))
		return fail(why, "expected 't_s factor' (daylight x [world] surface_light)");
	if (v[0] < 0 || (!k.empty() && v[0] <= k.back().t_s))
		return fail(why, "times must be >= 0 and increase");
	if (v[1] < 0 || v[1] > 10)
		return fail(why, "factor must be in [0, 10]");
	k.push_back(LightKey{v[0], v[1]});
	return 1;
}

} // namespace

void scene_ini_init(SceneIniCtx &ctx, World &world, Scene &scene, bool physics_keys)
{
	ctx.world = &world;
	ctx.scene = &scene;
	ctx.physics_keys = physics_keys;
	ctx.v = SceneIniValues{};
	ctx.lines.assign(kKeys, 0);
	for (std::vector<DiverWaypoint> &p : ctx.paths)
		p.clear();
	char why[160];
	for (const SceneKey &k : keys) {
		const int rc = db_config_parse_value(&k.key, k.key.dflt, &ctx.v, why, sizeof why);
		(void)rc;
		assert(rc == 0 && "a bad default in the scene key table");
	}
}

int scene_ini_key(SceneIniCtx &ctx, const char *section, const char *name, const char *value, int line,
		  std::string &why)
{
	for (size_t i = 0; i < kKeys; i++) {
		const db_config_key &k = keys[i].key;
		if (std::strcmp(k.section, section) || std::strcmp(k.name, name))
			continue;
		if (keys[i].physics && !ctx.physics_keys)
			return 0;
		// worded as db_config's loader words its own keys
		if (ctx.lines[i])
			return fail(why, "duplicate key (first set on line " + std::to_string(ctx.lines[i]) + ")");
		ctx.lines[i] = line;
		char w[160];
		if (db_config_parse_value(&k, value, &ctx.v, w, sizeof w))
			return fail(why, std::string(w) + " (" + k.help + ")");
		return 1;
	}
	const std::string sec = section, key = name;
	const int di = diver_index(sec);
	if (di >= 0 && key == "waypoint")
		return waypoint(ctx.paths[di], scene_ini_split(value), why);
	if (sec == "targets" && key == "target")
		return target(ctx.scene->targets, scene_ini_split(value), why);
	if (sec == "light" && key == "key")
		return light_key(ctx.scene->light, scene_ini_split(value), why);
	return 0;
}

int scene_ini_line(const SceneIniCtx &ctx, const char *section, const char *name)
{
	for (size_t i = 0; i < kKeys && i < ctx.lines.size(); i++)
		if (!std::strcmp(keys[i].key.section, section) && !std::strcmp(keys[i].key.name, name))
			return ctx.lines[i];
	return 0;
}

bool scene_ini_finish(SceneIniCtx &ctx, const std::string &path, std::string &err)
{
	const SceneIniValues &r = ctx.v;
	auto at = [&](const char *sec, const char *key, const std::string &why) {
		err = scene_ini_at(path, scene_ini_line(ctx, sec, key), sec, key, why);
		return false;
	};
	World &w = *ctx.world;
	if (!world_kind_parse(r.world, w.kind))
		return at("world", "type", std::string("'") + r.world + "' is not a world (pool, open_water, beach)");
	scene_ini_world_preset(w);
	if (r.density >= 0) {
		if (r.density < 900)
			return at("world", "water_density_kg_m3", "must be in [900, 1100] or -1");
		w.water.density_kg_m3 = r.density;
	}
	w.pool_length_m = r.pool_length;
	w.pool_width_m = r.pool_width;
	w.pool_start_x_m = r.pool_start_x;
	w.shallow_depth_m = r.shallow;
	w.deep_depth_m = r.deep;
	w.depth_m = r.depth;
	w.shoreline_x_m = r.shoreline;
	w.beach_slope = r.slope;
	if (r.friction >= 0)
		w.ground_friction = r.friction;
	if (r.current[0] || r.current[1] || r.current[2])
		std::memcpy(w.water.current_m_s, r.current, sizeof r.current);
	if (r.surge_amplitude >= 0)
		w.water.surge_amplitude_m_s = r.surge_amplitude;
	w.water.surge_period_s = r.surge_period;
	w.water.surge_wavelength_m = r.surge_wavelength;
	const double n = std::sqrt(r.surge_dir[0] * r.surge_dir[0] + r.surge_dir[1] * r.surge_dir[1] +
				   r.surge_dir[2] * r.surge_dir[2]);
	if (n < 1e-6)
		return at("world", "surge_dir", "must not be zero");
	for (int i = 0; i < 3; i++)
		w.water.surge_dir[i] = r.surge_dir[i] / n;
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

	Scene &s = *ctx.scene;
	for (int i = 0; i < kSceneIniDivers; i++) {
		const SceneIniValues::Diver &rd = r.diver[i];
		DiverSpec d;
		d.name = kDiverSections[i];
		d.path = ctx.paths[i];
		d.present = !d.path.empty();
		d.kick_hz = rd.kick_hz;
		d.kick_amplitude_deg = rd.kick_amplitude_deg;
		d.height_m = rd.height_m;
		d.gait = rd.gait;
		if (d.gait != "flutter" && d.gait != "frog")
			return at(kDiverSections[i], "gait", "'" + d.gait + "' is not a gait (flutter or frog)");
		std::memcpy(d.suit_bgr, rd.suit, sizeof d.suit_bgr);
		std::memcpy(d.fin_bgr, rd.fin, sizeof d.fin_bgr);
		if (i == 0)
			s.diver = d;
		else if (d.present)
			s.divers.push_back(d);
	}

	SurfaceGlare &g = s.glare;
	g.strength = r.glare_strength;
	g.glint_spacing_m = r.glint_spacing;
	g.glint_size_m = r.glint_size;
	g.flicker_hz = r.flicker_hz;
	g.shafts = r.shafts;
	g.fade_depth_m = r.fade_depth;
	return true;
}

void scene_ini_world_preset(World &w)
{
	switch (w.kind) {
	case WorldKind::Pool:
		w.water.density_kg_m3 = 997;
		w.optics.attenuation_bgr_per_m[0] = 0.04, w.optics.attenuation_bgr_per_m[1] = 0.06;
		w.optics.attenuation_bgr_per_m[2] = 0.35;
		w.optics.turbidity_per_m = 0.02;
		w.ground_friction = 0.6; // wet tiles
		break;
	case WorldKind::OpenWater:
		w.water.density_kg_m3 = 1025;
		w.water.current_m_s[1] = 0.1; // a gentle cross current
		w.optics.attenuation_bgr_per_m[0] = 0.08, w.optics.attenuation_bgr_per_m[1] = 0.10;
		w.optics.attenuation_bgr_per_m[2] = 0.45;
		w.optics.turbidity_per_m = 0.15;
		w.optics.backscatter_bgr[0] = 110, w.optics.backscatter_bgr[1] = 120, w.optics.backscatter_bgr[2] = 40;
		w.ground_friction = 0.7; // sand
		break;
	case WorldKind::Beach:
		w.water.density_kg_m3 = 1025;
		w.water.surge_amplitude_m_s = 0.2;
		w.optics.attenuation_bgr_per_m[0] = 0.10, w.optics.attenuation_bgr_per_m[1] = 0.12;
		w.optics.attenuation_bgr_per_m[2] = 0.50;
		w.optics.turbidity_per_m = 0.3; // stirred-up sand
		w.optics.backscatter_bgr[0] = 100, w.optics.backscatter_bgr[1] = 130, w.optics.backscatter_bgr[2] = 90;
		w.ground_friction = 0.7;
		break;
	}
}

std::string scene_ini_at(const std::string &path, int line, const char *sec, const char *key,
			 const std::string &why)
{
	return path + (line > 0 ? ":" + std::to_string(line) : std::string()) + ": [" + sec + "] " + key + ": " + why;
}

bool scene_ini_number(const std::string &tok, double &v)
{
	char *end;
	v = std::strtod(tok.c_str(), &end);
	return !tok.empty() && !*end && std::isfinite(v);
}

std::vector<std::string> scene_ini_split(const char *value)
{
	std::istringstream in(value);
	std::vector<std::string> out;
	for (std::string t; in >> t;)
		out.push_back(t);
	return out;
}

bool scene_ini_colour(const std::string &name, double bgr[3])
{
	for (const Named &n : kColours)
		if (name == n.name) {
			std::memcpy(bgr, n.bgr, sizeof n.bgr);
			return true;
		}
	return false;
}

std::string scene_ini_colour_names()
{
	std::string all;
	for (const Named &n : kColours)
		all += std::string(all.empty() ? "" : ", ") + n.name;
	return all;
}

} // namespace db::sim
