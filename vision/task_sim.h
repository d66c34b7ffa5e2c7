// SPDX-License-Identifier: Apache-2.0
//
// The dialog's task simulator and its assessors (thesis §6.2.2; docs/dialog-cost.md).
//
// A compiled RoboChat Program runs through RoboChatInterpreter against a fast kinematic model of
// the robot (2-D position, depth, heading), integrated at a fixed time step.  Assessors are
// plug-ins that watch the simulated state after every step and every command and say what the
// program would cost: each reports a raw value in its unit, a normalised cost (value / scale x
// weight) and how much of its value each command caused, so the dialog can name the costly token.
// Eq. 6.4: C = f(risk assessors) + phi(overhead assessors), f and phi both weighted sums.
//
// The model is deliberately conservative (thesis: "a conservative (i.e., over-estimated) guess"):
// a followed diver swims straight away, a climbing robot swims forward as it climbs, an untuned
// tracker chases at full surge.  Everything is deterministic and allocation is per simulation
// only (no I/O, no clock).  A TaskSimulator is not reentrant (its assessors hold one
// simulation's state): one per thread.
#ifndef DB_VISION_TASK_SIM_H
#define DB_VISION_TASK_SIM_H

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "robochat.h"

namespace db::vision {

// The kinematic model's numbers ([tasksim] in config/dialog.ini).  Frame: x north, y east (m),
// the start point (the diver, the robot next to him) at the origin; depth positive down; heading
// clockwise from north (a right turn increases it), 0 = the heading the robot starts with.
struct TaskSimParams {
	double dt_s = 0.1;               // tunable: integration step; a segment without motion is one step
	double start_depth_m = 2;        // tunable: where the diver holds the robot when he programs it
	double surge_m_s = 0.6;          // Aqua's swimming speed (docs/simulator.md: 0.60-0.63 m/s)
	double max_speed_factor = 1.5;   // tunable: SPEED x surge, SPEED clamped to [1, this] (below 1: 1)
	double turn_rate_deg_s = 30;     // tunable: 1 unit (3 s) = 90 deg; control.ini's max is 34 deg/s
	double turn_surge_m_s = 0.2;     // tunable: Aqua turns with flipper offsets while swimming slowly
	double climb_rate_m_s = 0.3;     // tunable: UP/DOWN/SURFACE and DEPTH changes, vertical
	double climb_surge_m_s = 0.3;    // tunable: ... and forward while climbing (Aqua pitches and swims)
	double stop_s = 1;               // tunable: STOP: coming to rest
	double picture_s = 2;            // tunable: TAKE_PICTURE (hold); NPICTURE: count x this
	double gait_change_s = 2;        // tunable: GAIT_SWIM / GAIT_WALK
	double gps_fix_s = 30;           // tunable: GPSFIX at the surface: re-acquiring satellites after a dive
	double gps_bearing_s = 10;       // tunable: GPSBEARING: swim on the bearing this long at the surface
	double gps_lost_depth_m = 0.5;   // tunable: deeper than this, the GPS fix is lost
	double tune_s = 10;              // tunable: TUNETRACKER: hold while the tracker learns the diver
	double diver_speed_m_s = 0.5;    // tunable: FOLLOW_DIVER: the diver swims straight away this fast
	double lost_follow_m_s = 0.6;    // tunable: FOLLOW_DIVER untuned: the robot chases at full surge
	double circle_radius_m = 2;      // tunable: SWIMCIRCLE, turning right at surge speed
	double power_cycle_s = 60;       // tunable: POWER_CYCLE: reboot, holding; forgets tuning and fix
	double max_sim_s = 3600;         // tunable: simulate at most this long; longer is "truncated"
};

// The robot as the simulator sees it, after each step.
struct TaskState {
	double t_s = 0;
	double x_m = 0, y_m = 0;   // north, east of the start point
	double depth_m = 0;
	double heading_rad = 0;    // clockwise from the start heading
	double target_depth_m = 0; // the depth it holds between depth-changing commands
	bool tuned = false;        // TUNETRACKER has run (or the tracker was tuned before)
	bool gps_fixed = false;    // a GPS fix, not lost by diving since
	// Derived, for the assessors (so each need not recompute them):
	double range_m = 0;        // 3-D distance from the start point (the diver) now
	double range_prev_m = 0;   // ... at the start of this step
	double step_m = 0;         // 3-D path length of this step
};

// Where a simulation starts besides the params: what the robot already did.
struct TaskStart {
	bool tuned = false;     // TUNETRACKER ran in an earlier program
	bool gps_fixed = false; // ... and a GPS fix it still has
	// The shared variables to start from (a copy is made; not owned).  nullptr: a fresh
	// interpreter with RoboChatParams' initial values.
	const RoboChatInterpreter *interpreter = nullptr;
};

// Eq. 6.4's two groups: risk alpha (to the diver and the robot) and overhead beta (the robot's).
enum class AssessorKind { Risk, Overhead };
const char *to_string(AssessorKind k);

// One problem an assessor found with one command (prerequisites).
struct TaskIssue {
	int command = -1;  // index into TaskCost::commands
	int position = -1; // the command's token
	Action action = Action::Stop;
	std::string why;   // e.g. "FOLLOW_DIVER without TUNETRACKER before it"
};

// An assessor plug-in.  The simulator calls begin once, then for every command command_begin,
// step after each integration step (state = after the step; dt_s > 0), command_end; end once
// after the last command, then reads the results.  `command` is the index into the program's commands (0..ncommands).
// contributions()[k] is the part of value() command k caused; value() = baseline() + their sum.
class Assessor {
public:
	virtual ~Assessor() = default;
	virtual const char *name() const = 0; // config section [assessor.NAME], report key
	virtual const char *unit() const = 0;
	virtual const char *label() const = 0; // for sentences: "total distance"
	virtual AssessorKind kind() const = 0;
	virtual void begin(const TaskState &start, size_t ncommands) = 0;
	virtual void command_begin(const TaskState &, const Command &, int /*command*/) {}
	virtual void step(const TaskState &s, double dt_s, int command) = 0;
	virtual void command_end(const TaskState &, const Command &, int /*command*/) {}
	virtual void end(const TaskState &) {}
	virtual double value() const = 0;
	virtual double baseline() const { return 0; }
	virtual const std::vector<double> &contributions() const = 0;
	virtual void issues(std::vector<TaskIssue> &) const {}
};

// How an assessor's value becomes cost, and its absolute limit ([assessor.NAME]).
struct AssessorParams {
	double scale = 1;   // value in unit that counts as cost 1 (before weight); > 0
	double weight = 1;  // its share of C
	double limit = -1;  // value above this: costly whatever the certainty; < 0: no limit
};

// The built-in assessors' params ([assessor.*] in config/dialog.ini).  Defaults: docs/dialog-cost.md
// "Calibration"; scale = limit, so each cost reads as the fraction of its limit.
struct CostParams {
	AssessorParams total_distance{50, 1, 50};    // m, overhead: wear and energy (thesis §8.2 (i))
	AssessorParams farthest_distance{15, 1, 15}; // m, risk: out of the diver's sight (ii)
	AssessorParams execution_time{120, 1, 120};  // s, overhead: the diver waits, task-loaded (iii)
	AssessorParams average_distance{10, 1, 10};  // m, risk (iv)
	AssessorParams depth{10, 1, 10};             // m, risk: max depth (field trials); control.ini max_depth_m
	AssessorParams prerequisites{1, 1, 0};       // issues, risk: any one is costly
};

// One assessor's report.
struct AssessorReport {
	std::string name, unit, label;
	AssessorKind kind = AssessorKind::Risk;
	AssessorParams params;
	double value = 0;    // raw, in unit
	double baseline = 0; // the part no command caused (the start depth)
	double cost = 0;     // value / scale x weight
	bool over_limit = false;
	std::vector<double> per_command; // value caused by each command (same order as commands)
};

// What a program would cost.
struct TaskCost {
	bool ok = false;            // false: the program fails to run (error), cost unknown
	RoboChatError error;
	std::vector<Command> commands;       // as run, in order
	std::vector<AssessorReport> assessors;
	std::vector<TaskIssue> issues;       // all assessors', in command order
	std::vector<double> per_command_cost; // normalised cost each command caused (sum of the assessors')
	double risk = 0, overhead = 0, total = 0; // f, phi, C = f + phi
	bool over_limit = false;    // an assessor above its limit, or truncated
	bool truncated = false;     // longer than max_sim_s: not simulated to the end
	uint64_t steps = 0;         // integration steps
	TaskState final_state;
	const AssessorReport *find(const std::string &name) const; // nullptr if none
};

// The built-in assessors: total distance, farthest distance, execution time, average distance
// (thesis §8.2 (i)-(iv)), depth (the field trials'), prerequisites (FOLLOW_DIVER needs a
// TUNETRACKER, GPSBEARING a GPSFIX, before it in the program or since the start).
std::unique_ptr<Assessor> assessor_total_distance();
std::unique_ptr<Assessor> assessor_farthest_distance();
std::unique_ptr<Assessor> assessor_execution_time();
std::unique_ptr<Assessor> assessor_average_distance();
std::unique_ptr<Assessor> assessor_max_depth();
std::unique_ptr<Assessor> assessor_prerequisites();

class TaskSimulator {
public:
	// With the six built-in assessors, configured by cost.
	explicit TaskSimulator(const TaskSimParams &p = {}, const CostParams &cost = {},
			       const RoboChatParams &rc = {});
	~TaskSimulator();
	TaskSimulator(const TaskSimulator &) = delete;
	TaskSimulator &operator=(const TaskSimulator &) = delete;

	// Plug-ins: add one more (the simulator owns it), or start from none.
	void add_assessor(std::unique_ptr<Assessor> a, const AssessorParams &p);
	void clear_assessors();
	size_t assessor_count() const;

	// Run prog through a RoboChatInterpreter (start's variables) and assess it.  false when the
	// program fails to run (out.ok = false, out.error as RoboChatInterpreter::run gives it).
	bool simulate(const Program &prog, TaskCost &out, const TaskStart &start = {});
	// The same for commands already run (tests, a preview).
	bool simulate_commands(const std::vector<Command> &commands, TaskCost &out, const TaskStart &start = {});

	const TaskSimParams &params() const;

private:
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

// A multi-line table of a cost (the console's detail view).
std::string task_cost_describe(const TaskCost &c);

} // namespace db::vision

#endif
