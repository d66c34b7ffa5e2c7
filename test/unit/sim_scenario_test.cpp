// SPDX-License-Identifier: Apache-2.0
//
// The scenario loader (sim/scenario.cpp): every shipped scenario loads, the worlds get their
// presets unless the file overrides them, and list entries keep their order and values.  The
// scene's sections are read by sim/scene_ini.cpp for scenarios and sequences alike.
#include <gtest/gtest.h>

#include <cmath>
#include <dirent.h>
#include <fstream>
#include <string>
#include <unistd.h>

#include "../../sim/scenario.h"
#include "../../sim/sequence.h"
#include "db_config.h"

namespace {

using namespace db::sim;

TEST(SimScenario, EveryShippedScenarioLoads)
{
	DIR *d = opendir("config/scenarios");
	ASSERT_NE(d, nullptr) << "run from the repository root";
	int n = 0;
	while (dirent *e = readdir(d)) {
		std::string f = e->d_name;
		if (f.size() < 4 || f.substr(f.size() - 4) != ".ini")
			continue;
		Scenario sc;
		std::string err;
		EXPECT_TRUE(scenario_load("config/scenarios/" + f, sc, err)) << f << ": " << err;
		if (!sc.mission.empty()) {
			EXPECT_EQ(access(sc.mission.c_str(), R_OK), 0) << f << ": mission " << sc.mission;
		}
		if (!sc.camera.empty()) {
			EXPECT_EQ(access(sc.camera.c_str(), R_OK), 0) << f << ": camera " << sc.camera;
		}
		n++;
	}
	closedir(d);
	EXPECT_GE(n, 7);
}

TEST(SimScenario, PoolDiverHasItsDiverCardsAndTargetsInOrder)
{
	Scenario sc;
	std::string err;
	ASSERT_TRUE(scenario_load("config/scenarios/pool-diver.ini", sc, err)) << err;
	EXPECT_EQ(sc.world.kind, WorldKind::Pool);
	EXPECT_DOUBLE_EQ(sc.world.water.density_kg_m3, 997);
	ASSERT_TRUE(sc.scene.diver.present);
	ASSERT_EQ(sc.scene.diver.path.size(), 6u);
	EXPECT_DOUBLE_EQ(sc.scene.diver.path[3].yaw_deg, 180);
	EXPECT_TRUE(std::isnan(sc.scene.diver.path[0].yaw_deg)) << "no yaw: face the way of travel";
	ASSERT_EQ(sc.scene.cards.size(), 3u);
	EXPECT_EQ(sc.scene.cards[1].id, 7);
	EXPECT_EQ(sc.scene.cards[1].dictionary, "DICT_APRILTAG_36h11");
	EXPECT_DOUBLE_EQ(sc.scene.cards[2].size_m, 0.25);
	ASSERT_EQ(sc.scene.targets.size(), 2u);
	EXPECT_EQ(sc.scene.targets[0].name, "buoy");
	EXPECT_DOUBLE_EQ(sc.scene.targets[0].bgr[2], 255) << "red";
	EXPECT_EQ(sc.expect.min_frames, 300);
	EXPECT_TRUE(sc.expect.hold_depth);
	EXPECT_FALSE(sc.expect.check_forward);
}

TEST(SimScenario, WorldsHaveTheirPresetsAndFilesOverrideThem)
{
	Scenario sea, beach, faults;
	std::string err;
	ASSERT_TRUE(scenario_load("config/scenarios/open-water.ini", sea, err)) << err;
	EXPECT_EQ(sea.world.kind, WorldKind::OpenWater);
	EXPECT_DOUBLE_EQ(sea.world.water.density_kg_m3, 1025) << "sea water by default";
	EXPECT_DOUBLE_EQ(sea.world.water.current_m_s[1], 0.15) << "the file's current";
	EXPECT_DOUBLE_EQ(sea.world.ground_z(100, -40), -10);
	EXPECT_GT(sea.world.optics.turbidity_per_m, 0.1) << "open water is turbid";
	ASSERT_TRUE(scenario_load("config/scenarios/beach.ini", beach, err)) << err;
	EXPECT_GT(beach.world.ground_z(2, 0), 0) << "dry land up the beach";
	EXPECT_LT(beach.world.ground_z(-10, 0), 0) << "under water offshore";
	EXPECT_GT(beach.world.water.surge_amplitude_m_s, 0) << "surf";
	ASSERT_TRUE(scenario_load("config/scenarios/fault-sensors.ini", faults, err)) << err;
	ASSERT_EQ(faults.faults.size(), 13u);
	EXPECT_EQ(faults.faults[6].kind, FaultKind::DriveDead);
	EXPECT_EQ(faults.faults[6].leg, 1) << "ML";
	EXPECT_DOUBLE_EQ(faults.faults[6].duration_s, 3);
}

// A scenario file with body after a minimal header (line 1 [scenario], 2 name, 3 max_time_s).
std::string write_scenario(const std::string &body)
{
	std::string path = "/tmp/divebuddy-ut-scenario-" + std::to_string(getpid()) + ".ini";
	std::ofstream(path) << "[scenario]\nname = t\nmax_time_s = 60\n" << body;
	return path;
}

// A scenario of body (after write_scenario's header) is refused with want in a message that
// starts with the file's path.
void expect_refused(const std::string &body, const std::string &want)
{
	const std::string path = write_scenario(body);
	Scenario sc;
	std::string err;
	EXPECT_FALSE(scenario_load(path, sc, err)) << body;
	EXPECT_NE(err.find(want), std::string::npos) << "for:\n" << body << "expected '" << want << "' in:\n" << err;
	EXPECT_EQ(err.rfind(path, 0), 0u) << err;
	unlink(path.c_str());
}

// Errors found after parsing still say the line of the key they are about.
TEST(SimScenario, ChecksAfterParsingNameTheLine)
{
	struct Case {
		std::string body, want;
	} cases[] = {
		{"[start]\nposition_m = 0 0 -9\n", ":5: [start] position_m: the start is below the ground"},
		{"[cards]\nshow = 1 2 DICT_4X4_50 3\n", ":5: [cards] show: cards need a diver"},
		{"[diver]\nwaypoint = 0 1 0 -2\n[cards]\nshow = 1 2 DICT_4X4_50 3\nshow = 4 2 DICT_4X4_50 3\n"
		 "[vision]\nperiod_s = 0.0125\n",
		 ":10: [vision] period_s: must be a whole number of milliseconds"},
		{"[log]\n; why\ntruth_rate_hz = 3\n", ":6: [log] truth_rate_hz: must divide 1000"},
		{"[diver]\ngait = crawl\n", ":5: [diver] gait: 'crawl' is not a gait"},
		{"[expect]\nmin_frames = 10\n", ":5: [expect] min_frames: needs a camera"},
		{"[world]\ntype = moon\n", ":5: [world] type: 'moon' is not a world"},
		{"[faults]\nfault = 5 leak\nfault = 60 leak\n", ":6: [faults] fault: time 60 s is not before [scenario] max_time_s"},
		{"[faults]\nfault = 1e300 leak\n", ":5: [faults] fault: time '1e300' is not a number of seconds in [0, 86400]"},
		{"[faults]\nfault = 1 leak for=1e300\n", ":5: [faults] fault: for='1e300' is not a duration"},
		{"[faults]\nfault = 1 pressure_out_of_range value=1e300\n", "expected Pa within"},
		{"[faults]\nfault = 1 battery_sag value=1e9\n", "expected extra internal resistance in ohm, > 0 and <= 100"},
		{"[faults]\nfault = 1 encoder_glitch leg=FL value=-1e12\n", "expected an offset in rad"},
		{"[faults]\nfault = 1 drive_overheat leg=FL value=1e12\n", "expected extra heat in W"},
	};
	for (const Case &c : cases)
		expect_refused(c.body, c.want);
	// A check on a key set in the file names the line of that key.
	const std::string path = write_scenario("[diver]\nwaypoint = 0 1 0 -2\n[expect]\nmission = completes\n");
	Scenario sc;
	std::string err;
	EXPECT_FALSE(scenario_load(path, sc, err));
	EXPECT_NE(err.find(path + ":7: [expect] mission: there is no [vision] mission"), std::string::npos) << err;
	unlink(path.c_str());
}

// The scene sections sequences have ([diver2], suit colours, [light], [glare]) work in a scenario.
TEST(SimScenario, ScenarioSetsFurtherDiversLightAndGlare)
{
	const std::string path = write_scenario("[diver]\nwaypoint = 0 1 0 -2\nsuit_bgr = 10 20 30\n"
						"[diver2]\nwaypoint = 0 3 1 -2\nwaypoint = 5 3 -1 -2\ngait = frog\n"
						"[light]\nkey = 0 1\nkey = 4 0.3\n[glare]\nstrength = 0.8\n");
	Scenario sc;
	std::string err;
	ASSERT_TRUE(scenario_load(path, sc, err)) << err;
	unlink(path.c_str());
	ASSERT_TRUE(sc.scene.diver.present);
	EXPECT_DOUBLE_EQ(sc.scene.diver.suit_bgr[2], 30);
	ASSERT_EQ(sc.scene.divers.size(), 1u);
	EXPECT_EQ(sc.scene.divers[0].name, "diver2");
	EXPECT_EQ(sc.scene.divers[0].gait, "frog");
	ASSERT_EQ(sc.scene.divers[0].path.size(), 2u);
	EXPECT_DOUBLE_EQ(sc.scene.divers[0].path[1].pos_m[1], -1);
	ASSERT_EQ(sc.scene.light.size(), 2u);
	EXPECT_DOUBLE_EQ(light_factor(sc.scene, 2), 0.65);
	EXPECT_DOUBLE_EQ(sc.scene.glare.strength, 0.8);
	EXPECT_DOUBLE_EQ(sc.scene.glare.fade_depth_m, 4) << "the default";

	// The shared keys are checked and worded as the loader's own keys are.
	expect_refused("[diver2]\nkick_hz = 9\n", ":5: [diver2] kick_hz: 9 is out of range [0.1, 5] (flipper-kick frequency, Hz)");
	expect_refused("[world]\ntype = pool\ntype = beach\n", ":6: [world] type: duplicate key (first set on line 5)");
	expect_refused("[diver3]\ngait = crawl\n", ":5: [diver3] gait: 'crawl' is not a gait");
	expect_refused("[light]\nkey = 1 0.5\nkey = 0.5 1\n", ":6: [light] key: times must be >= 0 and increase");
	expect_refused("[glare]\nsparkle = 1\n", ":5: [glare] sparkle: unknown key");
}

void expect_same_diver(const DiverSpec &a, const DiverSpec &b)
{
	EXPECT_EQ(a.present, b.present);
	EXPECT_EQ(a.name, b.name);
	ASSERT_EQ(a.path.size(), b.path.size()) << a.name;
	for (size_t i = 0; i < a.path.size(); i++) {
		EXPECT_EQ(a.path[i].t_s, b.path[i].t_s);
		for (int k = 0; k < 3; k++)
			EXPECT_EQ(a.path[i].pos_m[k], b.path[i].pos_m[k]) << a.name << " waypoint " << i;
		EXPECT_TRUE(a.path[i].yaw_deg == b.path[i].yaw_deg ||
			    (std::isnan(a.path[i].yaw_deg) && std::isnan(b.path[i].yaw_deg)));
	}
	EXPECT_EQ(a.kick_hz, b.kick_hz);
	EXPECT_EQ(a.kick_amplitude_deg, b.kick_amplitude_deg);
	EXPECT_EQ(a.gait, b.gait);
	EXPECT_EQ(a.height_m, b.height_m);
	for (int k = 0; k < 3; k++) {
		EXPECT_EQ(a.suit_bgr[k], b.suit_bgr[k]);
		EXPECT_EQ(a.fin_bgr[k], b.fin_bgr[k]);
	}
}

// The same scene text read as a scenario and as an evaluation sequence gives the same world and
// scene; the physics-only [world] keys stay unknown to a sequence.
TEST(SimScenario, ScenarioAndSequenceReadTheSameScene)
{
	const std::string text =
		"[world]\ntype = open_water\ndepth_m = 8\nturbidity_per_m = 0.2\ncaustics = false\n"
		"[diver]\nwaypoint = 0 4 0 -2\nwaypoint = 6 4 -2 -2.2 90\nkick_hz = 1.2\nheight_m = 1.6\n"
		"fin_bgr = 0 0 255\n[diver2]\nwaypoint = 0 6 2 -3\nkick_amplitude_deg = 30\n"
		"[targets]\ntarget = buoy sphere 5 1 -1 0.2 orange\ntarget = sign board 7 0 -2 0.3 10 20 30\n"
		"[light]\nkey = 0 1\nkey = 3 0.4\n[glare]\nstrength = 0.6\nshafts = 0.2\n";
	const std::string sc_path = write_scenario(text);
	const std::string sq_path = "/tmp/divebuddy-ut-sequence-" + std::to_string(getpid()) + ".ini";
	std::ofstream(sq_path) << "[sequence]\nduration_s = 1\n[camera_path]\nkey = 0 0 0 -1.5 0 0\n" << text;
	Scenario sc;
	SequenceSpec sq;
	std::string err;
	ASSERT_TRUE(scenario_load(sc_path, sc, err)) << err;
	ASSERT_TRUE(sequence_load(sq_path, sq, err)) << err;
	const World &a = sc.world, &b = sq.world;
	EXPECT_EQ(a.kind, b.kind);
	EXPECT_EQ(a.depth_m, b.depth_m);
	EXPECT_EQ(a.water.density_kg_m3, b.water.density_kg_m3);
	for (int k = 0; k < 3; k++) {
		EXPECT_EQ(a.optics.attenuation_bgr_per_m[k], b.optics.attenuation_bgr_per_m[k]);
		EXPECT_EQ(a.optics.backscatter_bgr[k], b.optics.backscatter_bgr[k]);
	}
	EXPECT_EQ(a.optics.turbidity_per_m, b.optics.turbidity_per_m);
	EXPECT_EQ(a.optics.surface_light, b.optics.surface_light);
	EXPECT_EQ(a.optics.caustics, b.optics.caustics);
	expect_same_diver(sc.scene.diver, sq.scene.diver);
	ASSERT_EQ(sc.scene.divers.size(), 1u);
	ASSERT_EQ(sq.scene.divers.size(), 1u);
	expect_same_diver(sc.scene.divers[0], sq.scene.divers[0]);
	ASSERT_EQ(sc.scene.targets.size(), 2u);
	ASSERT_EQ(sq.scene.targets.size(), 2u);
	for (size_t i = 0; i < 2; i++) {
		const Target &x = sc.scene.targets[i], &y = sq.scene.targets[i];
		EXPECT_EQ(x.name, y.name);
		EXPECT_EQ(x.shape, y.shape);
		EXPECT_EQ(x.radius_m, y.radius_m);
		for (int k = 0; k < 3; k++) {
			EXPECT_EQ(x.pos_m[k], y.pos_m[k]);
			EXPECT_EQ(x.bgr[k], y.bgr[k]);
		}
	}
	EXPECT_DOUBLE_EQ(sc.scene.targets[1].bgr[2], 30);
	ASSERT_EQ(sc.scene.light.size(), sq.scene.light.size());
	for (size_t i = 0; i < sc.scene.light.size(); i++) {
		EXPECT_EQ(sc.scene.light[i].t_s, sq.scene.light[i].t_s);
		EXPECT_EQ(sc.scene.light[i].factor, sq.scene.light[i].factor);
	}
	const SurfaceGlare &g = sc.scene.glare, &h = sq.scene.glare;
	EXPECT_EQ(g.strength, h.strength);
	EXPECT_EQ(g.glint_spacing_m, h.glint_spacing_m);
	EXPECT_EQ(g.glint_size_m, h.glint_size_m);
	EXPECT_EQ(g.flicker_hz, h.flicker_hz);
	EXPECT_EQ(g.shafts, h.shafts);
	EXPECT_EQ(g.fade_depth_m, h.fade_depth_m);

	std::ofstream(sq_path) << "[sequence]\n[camera_path]\nkey = 0 0 0 -1.5 0 0\n[diver]\nwaypoint = 0 4 0 -2\n"
			       << "[world]\ncurrent_m_s = 0 1 0\n";
	EXPECT_FALSE(sequence_load(sq_path, sq, err));
	EXPECT_NE(err.find(":7: [world] current_m_s: unknown key"), std::string::npos) << err;
	unlink(sc_path.c_str());
	unlink(sq_path.c_str());
}

// The unknown-dictionary message lists every family and fits the loader's message buffer.
TEST(SimScenario, UnknownDictionaryListsEveryFamilyWhole)
{
	// A long path, so that the message has the least room it will have in practice.
	const std::string dir = "/tmp/divebuddy-ut-" + std::to_string(getpid()) + "-" + std::string(60, 'd');
	ASSERT_EQ(system(("mkdir -p " + dir).c_str()), 0);
	const std::string path = dir + "/bad.ini";
	std::ofstream(path) << "[scenario]\nname = t\n[diver]\nwaypoint = 0 1 0 -2\n[cards]\nshow = 1 2 DICT_9X9_1 3\n";
	Scenario sc;
	std::string err;
	EXPECT_FALSE(scenario_load(path, sc, err));
	EXPECT_LT(err.size(), (size_t)DB_CONFIG_ERR_LEN - 1) << "cut at the buffer's end: " << err;
	for (const char *want : {":6: [cards] show: unknown dictionary 'DICT_9X9_1'", "4X4", "7X7", "1000",
				 "DICT_ARUCO_ORIGINAL", "16h5", "25h9", "36h10", "36h11}"})
		EXPECT_NE(err.find(want), std::string::npos) << "no '" << want << "' in: " << err;
	unlink(path.c_str());
	rmdir(dir.c_str());
}

} // namespace
