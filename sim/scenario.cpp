// SPDX-License-Identifier: Apache-2.0
#include "scenario.h"

#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <unistd.h>

#include "db_config.h"

namespace db::sim {

namespace {

// The scalar keys land in this plain struct (db_config writes by offset), then move into the
// Scenario; the list keys (waypoint, show, target, fault) go through list_key().
struct Raw {
	char name[64];
	int seed;
	double max_time_s;
	char world[16];
	double density, pool_length, pool_width, pool_start_x, shallow, deep, depth, shoreline, slope, friction;
	double current[3], surge_amplitude, surge_period, surge_wavelength, surge_dir[3];
	double attenuation[3], turbidity, backscatter[3], surface_light;
	bool caustics;
	double start_pos[3], start_rpy[3];
	char mission[256];
	double vision_period_s;
	char camera[256];
	bool record;
	char sensors[256];
	double kick_hz, kick_amplitude_deg, diver_height_m;
	char gait[16];
	double truth_rate_hz, end_grace_s;
	double e_depth, e_tol, e_settle, e_forward, e_surface, e_max_depth, e_walk;
	char e_mission[16];
	int e_frames;
	double e_surfaced_within;
	char control[256];
	double gcs_until;
};

#define OFF(f) offsetof(Raw, f)
#define SZ(f) sizeof(((Raw *)nullptr)->f)
#define D(sec, key, field, lo, hi, def, help) {sec, key, DB_CONFIG_DOUBLE, OFF(field), 0, lo, hi, def, help}
#define V3(sec, key, field, lo, hi, def, help) {sec, key, DB_CONFIG_DOUBLES, OFF(field), 3, lo, hi, def, help}
#define S(sec, key, field, def, help) {sec, key, DB_CONFIG_STRING, OFF(field), SZ(field), 0, 0, def, help}
#define B(sec, key, field, def, help) {sec, key, DB_CONFIG_BOOL, OFF(field), 0, 0, 0, def, help}

// -1 (or "-1 -1 -1") = the world type's preset (world_preset below).
const db_config_key keys[] = {
	S("scenario", "name", name, nullptr, "text"),
	{"scenario", "seed", DB_CONFIG_INT, OFF(seed), 0, 0, 2147483647, "1", "random seed of every noise source"},
	D("scenario", "max_time_s", max_time_s, 1, 86400, "600", "simulated seconds before the run is failed"),
	S("world", "type", world, "pool", "pool, open_water or beach"),
	D("world", "water_density_kg_m3", density, -1, 1100, "-1", "fresh 997, sea 1025; -1 = the world's"),
	D("world", "pool_length_m", pool_length, 5, 100, "25", "m, along x"),
	D("world", "pool_width_m", pool_width, 2, 100, "12.5", "m, along y"),
	D("world", "pool_start_x_m", pool_start_x, -100, 0, "-5", "m, the shallow end's wall"),
	D("world", "shallow_depth_m", shallow, 0.5, 20, "2", "m, at the shallow end"),
	D("world", "deep_depth_m", deep, 0.5, 20, "4", "m, at the deep end"),
	D("world", "depth_m", depth, 0.5, 200, "10", "m, sea floor (open water; beach offshore)"),
	D("world", "shoreline_x_m", shoreline, -1000, 1000, "5", "m, beach: where the sand leaves the water"),
	D("world", "beach_slope", slope, 0.01, 1, "0.1", "rise per metre along +x"),
	D("world", "friction", friction, -1, 2, "-1", "Coulomb coefficient of ground contacts; -1 = the world's"),
	V3("world", "current_m_s", current, -5, 5, "0 0 0", "x y z, m/s, world frame"),
	D("world", "surge_amplitude_m_s", surge_amplitude, -1, 5, "-1", "m/s at the surface; -1 = the world's"),
	D("world", "surge_period_s", surge_period, 1, 60, "8", "s"),
	D("world", "surge_wavelength_m", surge_wavelength, 1, 1000, "40", "m (sets the decay with depth)"),
	V3("world", "surge_dir", surge_dir, -1, 1, "1 0 0", "direction, world frame (normalised)"),
	V3("world", "attenuation_bgr_per_m", attenuation, -1, 10, "-1 -1 -1", "1/m per channel B G R"),
	D("world", "turbidity_per_m", turbidity, -1, 10, "-1", "1/m of scattering"),
	V3("world", "backscatter_bgr", backscatter, -1, 255, "-1 -1 -1", "the water's veiling colour, B G R"),
	D("world", "surface_light", surface_light, -1, 10, "-1", "daylight at the surface, relative"),
	B("world", "caustics", caustics, "true", "moving light patterns near the surface"),
	V3("start", "position_m", start_pos, -1000, 1000, "0 0 0", "x y z, m; z = 0 is the surface"),
	V3("start", "attitude_deg", start_rpy, -360, 360, "0 0 0", "roll pitch yaw, deg"),
	S("vision", "mission", mission, "", "mission file for divebuddy-vision; empty = no vision stack"),
	D("vision", "period_s", vision_period_s, 0.01, 1, "0.1", "s, a multiple of 1 ms"),
	S("camera", "model", camera, "", "camera model file (config/cameras/*.ini); empty = no camera"),
	B("camera", "record", record, "false", "write the video and its ground truth to the run folder"),
	S("sensors", "file", sensors, "config/sim-sensors.ini", "the simulated sensors' models"),
	D("diver", "kick_hz", kick_hz, 0.1, 5, "1.5", "flipper-kick frequency, Hz"),
	D("diver", "kick_amplitude_deg", kick_amplitude_deg, 0, 60, "25", "deg"),
	S("diver", "gait", gait, "flutter", "flutter or frog"),
	D("diver", "height_m", diver_height_m, 1, 2.2, "1.75", "m"),
	D("log", "truth_rate_hz", truth_rate_hz, 1, 1000, "50", "Hz, a divisor of 1000"),
	D("run", "end_grace_s", end_grace_s, 0, 60, "2", "s simulated after the mission ends"),
	D("expect", "depth_m", e_depth, -1, 200, "-1", "the depth the dive must hold, m"),
	D("expect", "depth_tolerance_m", e_tol, 0.001, 10, "0.2", "m"),
	D("expect", "settle_s", e_settle, 0, 600, "3", "s held within tolerance"),
	D("expect", "min_forward_m", e_forward, -1, 1000, "-1", "m"),
	D("expect", "surface_depth_m", e_surface, -1, 100, "-1", "final depth at most, m"),
	D("expect", "max_depth_m", e_max_depth, -1, 200, "-1", "never deeper than, m"),
	D("expect", "min_walk_m", e_walk, -1, 1000, "-1", "m walked with legs on the ground"),
	S("expect", "mission", e_mission, "", "completes, fails or any"),
	D("expect", "surfaced_within_s", e_surfaced_within, -1, 86400, "-1",
	  "s after the first fault by which the robot is at surface_depth_m (0.3 m if not given)"),
	S("control", "config", control, "", "the control stack's configuration for this scenario"),
	D("gcs", "heartbeat_until_s", gcs_until, -1, 86400, "-1",
	  "a simulated ground station heartbeats at 1 Hz until then, s; -1 = none"),
	{"expect", "min_frames", DB_CONFIG_INT, OFF(e_frames), 0, -1, 100000000, "-1",
	 "camera frames the vision stack must see, checked"},
};

// The dictionaries a card may use: OpenCV's predefined aruco dictionaries.
const char *const kDictionaries[] = {
	"DICT_4X4_50", "DICT_4X4_100", "DICT_4X4_250", "DICT_4X4_1000", "DICT_5X5_50", "DICT_5X5_100",
	"DICT_5X5_250", "DICT_5X5_1000", "DICT_6X6_50", "DICT_6X6_100", "DICT_6X6_250", "DICT_6X6_1000",
	"DICT_7X7_50", "DICT_7X7_100", "DICT_7X7_250", "DICT_7X7_1000", "DICT_ARUCO_ORIGINAL",
	"DICT_APRILTAG_16h5", "DICT_APRILTAG_25h9", "DICT_APRILTAG_36h10", "DICT_APRILTAG_36h11",
};
// The largest id + 1 of each family (by the number in its name, or the AprilTag family size).
int dictionary_size(const std::string &d)
{
	if (d == "DICT_ARUCO_ORIGINAL")
		return 1024;
	if (d == "DICT_APRILTAG_16h5")
		return 30;
	if (d == "DICT_APRILTAG_25h9")
		return 35;
	if (d == "DICT_APRILTAG_36h10")
		return 2320;
	if (d == "DICT_APRILTAG_36h11")
		return 587;
	return std::atoi(d.c_str() + d.rfind('_') + 1);
}

struct Named {
	const char *name;
	double bgr[3];
};
const Named kColours[] = {
	{"red", {0, 0, 255}},     {"green", {0, 200, 0}},   {"blue", {255, 0, 0}},
	{"yellow", {0, 230, 255}}, {"orange", {0, 140, 255}}, {"white", {255, 255, 255}},
	{"black", {0, 0, 0}},     {"magenta", {255, 0, 255}}, {"cyan", {255, 255, 0}},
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

struct ListCtx {
	Scenario *sc = nullptr;
	int first_show_line = 0;          // [cards] show
	std::vector<int> fault_lines;     // [faults] fault, one per sc->faults entry
};

// Every dictionary, compactly: "DICT_{4X4,5X5,6X6,7X7}_{50,100,250,1000}, ...".  Built from
// kDictionaries, so it cannot drift from what is accepted.
std::string dictionary_list()
{
	std::string grids, sizes, april, other;
	for (const char *d : kDictionaries) {
		std::string n = d;
		if (n.rfind("DICT_APRILTAG_", 0) == 0) {
			april += (april.empty() ? "" : ",") + n.substr(14);
		} else if (n.size() > 8 && n[6] == 'X' && n[8] == '_') {
			const std::string g = n.substr(5, 3), z = n.substr(9);
			if (grids.find(g) == std::string::npos)
				grids += (grids.empty() ? "" : ",") + g;
			if (("," + sizes + ",").find("," + z + ",") == std::string::npos)
				sizes += (sizes.empty() ? "" : ",") + z;
		} else {
			other += ", " + n;
		}
	}
	return "DICT_{" + grids + "}_{" + sizes + "}" + other + ", DICT_APRILTAG_{" + april + "}";
}

int set_why(char *why, size_t n, const std::string &s)
{
	std::snprintf(why, n, "%s", s.c_str());
	return -1;
}

int list_key(void *user, const char *section, const char *name, const char *value, int line, char *why,
	     size_t whylen)
{
	ListCtx &ctx = *static_cast<ListCtx *>(user);
	Scenario &sc = *ctx.sc;
	const std::string sec = section, key = name;
	const std::vector<std::string> t = split(value);
	if (sec == "diver" && key == "waypoint") {
		DiverWaypoint w;
		double v[5];
		if (t.size() < 4 || t.size() > 5)
			return set_why(why, whylen, "expected 't_s x y z [yaw_deg]' (m, world frame; yaw: the way the diver faces)");
		for (size_t i = 0; i < t.size(); i++)
			if (!number(t[i], v[i]))
				return set_why(why, whylen, "'" + t[i] + "' is not a number (expected 't_s x y z [yaw_deg]')");
		if (v[0] < 0)
			return set_why(why, whylen, "time must be >= 0");
		if (!sc.scene.diver.path.empty() && v[0] <= sc.scene.diver.path.back().t_s)
			return set_why(why, whylen, "waypoint times must increase");
		w.t_s = v[0];
		for (int i = 0; i < 3; i++)
			w.pos_m[i] = v[1 + i];
		if (t.size() == 5)
			w.yaw_deg = v[4];
		sc.scene.diver.path.push_back(w);
		sc.scene.diver.present = true;
		return 1;
	}
	if (sec == "cards" && key == "show") {
		CardShow c;
		double v[3];
		if (t.size() < 4 || t.size() > 5 || !number(t[0], v[0]) || !number(t[1], v[1]))
			return set_why(why, whylen, "expected 't_s duration_s DICTIONARY id [size_m]', e.g. '5 2 DICT_APRILTAG_36h11 3'");
		bool known = false;
		for (const char *d : kDictionaries)
			known = known || t[2] == d;
		if (!known)
			return set_why(why, whylen, "unknown dictionary '" + t[2] + "' (one of " + dictionary_list() + ")");
		if (!number(t[3], v[2]) || v[2] != std::floor(v[2]) || v[2] < 0 || v[2] >= dictionary_size(t[2]))
			return set_why(why, whylen, "id '" + t[3] + "' is not in " + t[2] + " (0.." +
							    std::to_string(dictionary_size(t[2]) - 1) + ")");
		if (v[0] < 0 || v[1] <= 0)
			return set_why(why, whylen, "time must be >= 0 and duration > 0");
		c.t_s = v[0];
		c.duration_s = v[1];
		c.dictionary = t[2];
		c.id = (int)v[2];
		if (t.size() == 5 && (!number(t[4], c.size_m) || c.size_m < 0.02 || c.size_m > 1))
			return set_why(why, whylen, "size_m '" + t[4] + "' must be a number in [0.02, 1]");
		sc.scene.cards.push_back(c);
		if (!ctx.first_show_line)
			ctx.first_show_line = line;
		return 1;
	}
	if (sec == "targets" && key == "target") {
		Target g;
		double v[7];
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
			if (!found) {
				std::string all;
				for (const Named &n : kColours)
					all += std::string(all.empty() ? "" : ", ") + n.name;
				return set_why(why, whylen, "unknown colour '" + t[6] + "' (" + all + ", or 'b g r')");
			}
		}
		sc.scene.targets.push_back(g);
		return 1;
	}
	if (sec == "expect" && key == "console") {
		Expect::ConsoleLine l;
		std::istringstream in(value);
		if (!(in >> l.by_s) || !std::isfinite(l.by_s) || l.by_s < 0)
			return set_why(why, whylen, "expected '<by_s> <text>': the time by which the control console shows text");
		std::getline(in >> std::ws, l.text);
		if (l.text.empty())
			return set_why(why, whylen, "no text after the time");
		sc.expect.console.push_back(l);
		return 1;
	}
	if (sec == "faults" && key == "fault") {
		Fault f;
		std::string w;
		if (!fault_parse(value, f, w))
			return set_why(why, whylen, w);
		sc.faults.push_back(f);
		ctx.fault_lines.push_back(line);
		return 1;
	}
	return 0;
}

// Each world's own defaults: what a pool, the sea and a beach are like, when the file is silent.
void world_preset(World &w)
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

// "path:line: [sec] key: why"; without the line when the key took its default (line 0).
std::string at_line(const std::string &path, int line, const char *sec, const char *key, const std::string &why)
{
	return path + (line > 0 ? ":" + std::to_string(line) : std::string()) + ": [" + sec + "] " + key + ": " + why;
}

constexpr size_t kKeys = sizeof keys / sizeof keys[0];

// The line keys[] entry sec/name was set on (0: its default).
int line_of(const int (&lines)[kKeys], const char *sec, const char *name)
{
	for (size_t i = 0; i < kKeys; i++)
		if (!std::strcmp(keys[i].section, sec) && !std::strcmp(keys[i].name, name))
			return lines[i];
	return 0;
}

} // namespace

bool scenario_load(const std::string &path, Scenario &out, std::string &err)
{
	Raw r{};
	Scenario sc;
	ListCtx ctx;
	ctx.sc = &sc;
	char e[DB_CONFIG_ERR_LEN];
	int lines[kKeys];
	if (db_config_load_lines(path.c_str(), keys, kKeys, &r, list_key, &ctx, lines, e)) {
		err = e;
		return false;
	}
	// A check made after loading, reported at the line of the key it is about.
	auto at = [&](const char *sec, const char *key, const std::string &why) {
		return at_line(path, line_of(lines, sec, key), sec, key, why);
	};
	sc.path = path;
	sc.name = r.name;
	sc.seed = r.seed;
	sc.max_time_s = r.max_time_s;
	for (size_t i = 0; i < sc.faults.size(); i++)
		if (sc.faults[i].t_s >= sc.max_time_s) {
			char buf[160];
			std::snprintf(buf, sizeof buf, "time %.10g s is not before [scenario] max_time_s (%.10g s): it would never happen",
				      sc.faults[i].t_s, sc.max_time_s);
			return err = at_line(path, ctx.fault_lines[i], "faults", "fault", buf), false;
		}
	World &w = sc.world;
	if (!world_kind_parse(r.world, w.kind))
		return err = at("world", "type", std::string("'") + r.world + "' is not a world (pool, open_water, beach)"), false;
	world_preset(w);
	if (r.density >= 0) {
		if (r.density < 900)
			return err = at("world", "water_density_kg_m3", "must be in [900, 1100] or -1"), false;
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
	double n = std::sqrt(r.surge_dir[0] * r.surge_dir[0] + r.surge_dir[1] * r.surge_dir[1] + r.surge_dir[2] * r.surge_dir[2]);
	if (n < 1e-6)
		return err = at("world", "surge_dir", "must not be zero"), false;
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

	std::memcpy(sc.start_pos_m, r.start_pos, sizeof r.start_pos);
	std::memcpy(sc.start_rpy_deg, r.start_rpy, sizeof r.start_rpy);
	if (sc.start_pos_m[2] < w.ground_z(sc.start_pos_m[0], sc.start_pos_m[1]))
		return err = at("start", "position_m", "the start is below the ground of this world"), false;
	if (!w.inside(sc.start_pos_m[0], sc.start_pos_m[1]))
		return err = at("start", "position_m", "the start is outside the pool"), false;
	sc.mission = r.mission;
	sc.vision_period_s = r.vision_period_s;
	double steps_ms = sc.vision_period_s * 1000.0;
	if (std::fabs(steps_ms - std::round(steps_ms)) > 1e-6)
		return err = at("vision", "period_s", "must be a whole number of milliseconds"), false;
	sc.camera = r.camera;
	sc.record = r.record;
	if (sc.record && sc.camera.empty())
		return err = at("camera", "record", "needs a camera: set [camera] model"), false;
	sc.sensors = r.sensors;

	DiverSpec &d = sc.scene.diver;
	d.kick_hz = r.kick_hz;
	d.kick_amplitude_deg = r.kick_amplitude_deg;
	d.gait = r.gait;
	d.height_m = r.diver_height_m;
	if (d.gait != "flutter" && d.gait != "frog")
		return err = at("diver", "gait", "'" + d.gait + "' is not a gait (flutter or frog)"), false;
	if (!sc.scene.cards.empty() && !d.present)
		return err = at_line(path, ctx.first_show_line, "cards", "show",
				     "cards need a diver to hold them: add [diver] waypoint lines"), false;

	sc.truth_rate_hz = r.truth_rate_hz;
	double per_us = 1e6 / sc.truth_rate_hz;
	if (std::fabs(per_us / 1000 - std::round(per_us / 1000)) > 1e-6)
		return err = at("log", "truth_rate_hz", "must divide 1000 (a whole number of 1 ms ticks)"), false;
	sc.end_grace_s = r.end_grace_s;

	Expect &x = sc.expect;
	x.hold_depth = r.e_depth >= 0;
	x.depth_m = r.e_depth;
	x.depth_tolerance_m = r.e_tol;
	x.settle_s = r.e_settle;
	x.check_forward = r.e_forward >= 0;
	x.min_forward_m = r.e_forward;
	x.check_surface = r.e_surface >= 0;
	x.surface_depth_m = r.e_surface;
	x.check_max_depth = r.e_max_depth >= 0;
	x.max_depth_m = r.e_max_depth;
	x.check_walk = r.e_walk >= 0;
	x.min_walk_m = r.e_walk;
	x.min_frames = r.e_frames;
	x.surfaced_within_s = r.e_surfaced_within;
	if (x.surfaced_within_s >= 0 && sc.faults.empty())
		return err = at("expect", "surfaced_within_s", "counts from the first fault: add a [faults] line"), false;
	if (x.surfaced_within_s >= 0 && !x.check_surface)
		x.surface_depth_m = 0.3;
	sc.control_config = r.control;
	sc.gcs_heartbeat_until_s = r.gcs_until;
	if (!sc.control_config.empty() && access(sc.control_config.c_str(), R_OK))
		return err = at("control", "config", "cannot read '" + sc.control_config + "'"), false;
	const std::string m = r.e_mission;
	if (m.empty())
		x.mission = sc.mission.empty() ? Expect::Mission::Any : Expect::Mission::Completes;
	else if (m == "completes")
		x.mission = Expect::Mission::Completes;
	else if (m == "fails")
		x.mission = Expect::Mission::Fails;
	else if (m == "any")
		x.mission = Expect::Mission::Any;
	else
		return err = at("expect", "mission", "'" + m + "' must be completes, fails or any"), false;
	if (x.mission != Expect::Mission::Any && sc.mission.empty())
		return err = at("expect", "mission", "there is no [vision] mission to complete"), false;
	if (x.min_frames > 0 && (sc.camera.empty() || sc.mission.empty()))
		return err = at("expect", "min_frames", "needs a camera and a vision stack"), false;
	out = std::move(sc);
	return true;
}

void scenario_start_quat(const Scenario &sc, double q[4])
{
	const double d = M_PI / 360; // half angles
	double cr = std::cos(sc.start_rpy_deg[0] * d), sr = std::sin(sc.start_rpy_deg[0] * d);
	double cp = std::cos(sc.start_rpy_deg[1] * d), sp = std::sin(sc.start_rpy_deg[1] * d);
	double cy = std::cos(sc.start_rpy_deg[2] * d), sy = std::sin(sc.start_rpy_deg[2] * d);
	q[0] = cr * cp * cy + sr * sp * sy;
	q[1] = sr * cp * cy - cr * sp * sy;
	q[2] = cr * sp * cy + sr * cp * sy;
	q[3] = cr * cp * sy - sr * sp * cy;
}

} // namespace db::sim
