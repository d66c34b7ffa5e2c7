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
#include "scene_ini.h"

namespace db::sim {

namespace {

// The scalar keys land in this plain struct (db_config writes by offset), then move into the
// Scenario; the scene's sections ([world], [diver]..., [targets], [light], [glare]: sim/scene_ini.h)
// and the list keys (show, console, fault) go through list_key().
struct Raw {
	char name[64];
	int seed;
	double max_time_s;
	double start_pos[3], start_rpy[3];
	char mission[256];
	double vision_period_s;
	char camera[256];
	bool record;
	char sensors[256];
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

const db_config_key keys[] = {
	S("scenario", "name", name, nullptr, "text"),
	{"scenario", "seed", DB_CONFIG_INT, OFF(seed), 0, 0, 2147483647, "1", "random seed of every noise source"},
	D("scenario", "max_time_s", max_time_s, 1, 86400, "600", "simulated seconds before the run is failed"),
	V3("start", "position_m", start_pos, -1000, 1000, "0 0 0", "x y z, m; z = 0 is the surface"),
	V3("start", "attitude_deg", start_rpy, -360, 360, "0 0 0", "roll pitch yaw, deg"),
	S("vision", "mission", mission, "", "mission file for divebuddy-vision; empty = no vision stack"),
	D("vision", "period_s", vision_period_s, 0.01, 1, "0.1", "s, a multiple of 1 ms"),
	S("camera", "model", camera, "", "camera model file (config/cameras/*.ini); empty = no camera"),
	B("camera", "record", record, "false", "write the video and its ground truth to the run folder"),
	S("sensors", "file", sensors, "config/sim-sensors.ini", "the simulated sensors' models"),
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

struct ListCtx {
	Scenario *sc = nullptr;
	SceneIniCtx scene;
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
	std::string w;
	if (const int rc = scene_ini_key(ctx.scene, section, name, value, line, w))
		return rc < 0 ? set_why(why, whylen, w) : rc;
	const std::string sec = section, key = name;
	const std::vector<std::string> t = scene_ini_split(value);
	if (sec == "cards" && key == "show") {
		CardShow c;
		double v[3];
		if (t.size() < 4 || t.size() > 5 || !scene_ini_number(t[0], v[0]) || !scene_ini_number(t[1], v[1]))
			return set_why(why, whylen, "expected 't_s duration_s DICTIONARY id [size_m]', e.g. '5 2 DICT_APRILTAG_36h11 3'");
		bool known = false;
		for (const char *d : kDictionaries)
			known = known || t[2] == d;
		if (!known)
			return set_why(why, whylen, "unknown dictionary '" + t[2] + "' (one of " + dictionary_list() + ")");
		if (!scene_ini_number(t[3], v[2]) || v[2] != std::floor(v[2]) || v[2] < 0 || v[2] >= dictionary_size(t[2]))
			return set_why(why, whylen, "id '" + t[3] + "' is not in " + t[2] + " (0.." +
							    std::to_string(dictionary_size(t[2]) - 1) + ")");
		if (v[0] < 0 || v[1] <= 0)
			return set_why(why, whylen, "time must be >= 0 and duration > 0");
		c.t_s = v[0];
		c.duration_s = v[1];
		c.dictionary = t[2];
		c.id = (int)v[2];
		if (t.size() == 5 && (!scene_ini_number(t[4], c.size_m) || c.size_m < 0.02 || c.size_m > 1))
			return set_why(why, whylen, "size_m '" + t[4] + "' must be a number in [0.02, 1]");
		sc.scene.cards.push_back(c);
		if (!ctx.first_show_line)
			ctx.first_show_line = line;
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
		if (!fault_parse(value, f, w))
			return set_why(why, whylen, w);
		sc.faults.push_back(f);
		ctx.fault_lines.push_back(line);
		return 1;
	}
	return 0;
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
	scene_ini_init(ctx.scene, sc.world, sc.scene, true);
	char e[DB_CONFIG_ERR_LEN];
	int lines[kKeys];
	if (db_config_load_lines(path.c_str(), keys, kKeys, &r, list_key, &ctx, lines, e)) {
		err = e;
		return false;
	}
	// A check made after loading, reported at the line of the key it is about.
	auto at = [&](const char *sec, const char *key, const std::string &why) {
		return scene_ini_at(path, line_of(lines, sec, key), sec, key, why);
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
			return err = scene_ini_at(path, ctx.fault_lines[i], "faults", "fault", buf), false;
		}
	if (!scene_ini_finish(ctx.scene, path, err))
		return false;
	const World &w = sc.world;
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

	if (!sc.scene.cards.empty() && !sc.scene.diver.present)
		return err = scene_ini_at(path, ctx.first_show_line, "cards", "show",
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
