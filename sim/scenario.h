// SPDX-License-Identifier: Apache-2.0
//
// Scenario files (config/scenarios/*.ini): the world, the start, the divers and what the diver
// shows, targets, daylight and glare, faults, what the vision stack is asked to do, and the
// outcome a run must show.  The scene's sections are read as evaluation sequences read them
// (sim/scene_ini.h).  The format is documented in docs/simulator.md; every key is checked, and a
// bad one is reported with file, line and key.
#ifndef DB_SIM_SCENARIO_H
#define DB_SIM_SCENARIO_H

#include <cstdint>
#include <string>
#include <vector>

#include "faults.h"
#include "scene.h"
#include "world.h"

namespace db::sim {

// The outcome a run must show.  Each check is made only when the scenario asks for it.
struct Expect {
	bool hold_depth = false;        // [expect] depth_m given
	double depth_m = 0, depth_tolerance_m = 0.2, settle_s = 3;
	bool check_forward = false;
	double min_forward_m = 0;
	bool check_surface = false;
	double surface_depth_m = 0.3;   // final depth at most
	bool check_max_depth = false;
	double max_depth_m = 0;         // never deeper than
	enum class Mission { Any, Completes, Fails } mission = Mission::Any;
	long min_frames = -1;           // camera frames the vision stack must have seen, checked
	bool check_walk = false;
	double min_walk_m = 0;          // distance covered over the ground with legs in contact
	// The control stack's console must show each text by its time (a failsafe's action and
	// its time bound): [expect] console = <by_s> <text...>, repeated.
	struct ConsoleLine {
		double by_s;
		std::string text;
	};
	std::vector<ConsoleLine> console;
	double surfaced_within_s = -1;  // after the first fault: at surface_depth_m by then
};

struct Scenario {
	std::string path;
	std::string name;
	int seed = 1;
	double max_time_s = 600;
	World world;
	double start_pos_m[3] = {0, 0, 0};
	double start_rpy_deg[3] = {0, 0, 0};
	std::string mission;            // the vision stack's mission file; "" = no vision stack
	double vision_period_s = 0.1;
	std::string camera;             // camera model file; "" = no camera
	bool record = false;            // write RUN_DIR/camera.avi and camera_truth.txt
	std::string sensors = "config/sim-sensors.ini";
	double gcs_heartbeat_until_s = -1; // [gcs] heartbeat_until_s: a simulated ground station
	                                // sends signed 1 Hz heartbeats until then (-1: no GCS)
	std::string control_config;     // [control] config: the control stack's configuration
	                                // for this scenario ("" = divebuddy-sim's --control-config)
	Scene scene;
	std::vector<Fault> faults;
	double truth_rate_hz = 50;
	double end_grace_s = 2;
	Expect expect;
};

// The start attitude (roll, pitch, yaw in degrees, z-y-x) as a body -> world quaternion (w x y z).
void scenario_start_quat(const Scenario &sc, double q[4]);

// Load and validate; on error returns false with err = "file:line: [section] key: ...".
bool scenario_load(const std::string &path, Scenario &out, std::string &err);

} // namespace db::sim
#endif
