// SPDX-License-Identifier: Apache-2.0
//
// The scenario loader (sim/scenario.cpp): every shipped scenario loads, the worlds get their
// presets unless the file overrides them, and list entries keep their order and values.
#include <gtest/gtest.h>

#include <cmath>
#include <dirent.h>
#include <fstream>
#include <string>
#include <unistd.h>

#include "../../sim/scenario.h"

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
	ASSERT_EQ(faults.faults.size(), 11u);
	EXPECT_EQ(faults.faults[6].kind, FaultKind::DriveDead);
	EXPECT_EQ(faults.faults[6].leg, 1) << "ML";
	EXPECT_DOUBLE_EQ(faults.faults[6].duration_s, 3);
}

} // namespace
