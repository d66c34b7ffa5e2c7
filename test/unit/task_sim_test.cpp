// SPDX-License-Identifier: Apache-2.0
// The dialog's task simulator, assessors and decision function (vision/task_sim.h,
// vision/decision.h, docs/dialog-cost.md): the kinematics against hand-computed motions, each
// assessor on hand-computed cases, per-command contributions, every program of Tables 8.1-8.5,
// the Table 8.3 decisions with perfect certainty, the thesis's worked error (§8.2.5), the rules of
// eq. 6.6 on synthetic candidates, config/dialog.ini and its errors, and a bound on the work.
// Run from the repository root (config/dialog.ini).
#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>

#include "../../vision/decision.h"
#include "../../vision/task_sim.h"

using namespace db::vision;

namespace {

constexpr double kPi = 3.14159265358979323846;

Program compile(const std::string &s)
{
	Program p;
	RoboChatError e;
	EXPECT_TRUE(robochat_compile(robochat_split(s), p, e)) << s << ": token " << e.position << " (" << e.token << "): " << e.message;
	return p;
}

TaskCost sim(const std::string &s, const TaskStart &start = {}, const TaskSimParams &p = {}, const CostParams &c = {})
{
	TaskSimulator ts(p, c);
	TaskCost cost;
	EXPECT_TRUE(ts.simulate(compile(s), cost, start)) << s << ": " << cost.error.message;
	return cost;
}

double value(const TaskCost &c, const char *name)
{
	const AssessorReport *a = c.find(name);
	EXPECT_NE(a, nullptr) << name;
	return a ? a->value : NAN;
}

Candidate candidate(const std::string &s, double likelihood = 1)
{
	Candidate c;
	c.tokens = robochat_split(s);
	c.program = compile(s);
	c.likelihood = likelihood;
	TaskSimulator ts;
	EXPECT_TRUE(ts.simulate(c.program, c.cost)) << s;
	return c;
}

// A candidate with a made-up cost (the decision rules do not look inside).
Candidate synthetic(const std::string &s, double likelihood, double cost)
{
	Candidate c;
	c.tokens = robochat_split(s);
	c.likelihood = likelihood;
	c.cost.ok = true;
	c.cost.total = c.cost.risk = cost;
	return c;
}

bool has_reason(const Decision &d, int position, const std::string &token, const std::string &why_part)
{
	for (const Reason &r : d.reasons)
		if (r.position == position && r.token == token && r.why.find(why_part) != std::string::npos)
			return true;
	return false;
}

std::string reasons(const Decision &d)
{
	std::string s;
	for (const Reason &r : d.reasons)
		s += "  [" + std::to_string(r.position) + " " + r.token + "] " + r.why + "\n";
	return s;
}

// The thesis's programs (Tables 8.1-8.5) and, for 8.3-8.5, its Confirm? column.
struct Row {
	const char *id;
	const char *tokens;
	int thesis_confirm; // 1 yes, 0 no, -1 not given
};
const Row kTable8_1[] = {
	{"8.1/1", "TURN RIGHT, REVERSE, EXECUTE", -1},
	{"8.1/2", "FORWARD, TURN LEFT, FORWARD, EXECUTE", -1},
	{"8.1/3", "REVERSE, TURN RIGHT, FORWARD, REVERSE, EXECUTE", -1},
	{"8.1/4", "REVERSE, TURN RIGHT, REVERSE, TURN LEFT, REVERSE, EXECUTE", -1},
	{"8.1/5", "TURN RIGHT, SURFACE, TURN LEFT, SURFACE, REVERSE, TURN LEFT, STOP, EXECUTE", -1},
	{"8.1/6", "STOP, FORWARD, SURFACE, TURN RIGHT, SURFACE, EXECUTE", -1},
	{"8.1/7", "REVERSE, STOP, SURFACE, FORWARD, STOP, SURFACE, TURN RIGHT, EXECUTE", -1},
	{"8.1/8", "FORWARD, STOP, FORWARD, SURFACE, STOP, EXECUTE", -1},
	{"8.1/9", "TURN RIGHT, TURN LEFT, SURFACE, EXECUTE", -1},
	{"8.1/10", "FORWARD, REVERSE, FORWARD, STOP, EXECUTE", -1},
	{"8.1/11", "FORWARD, REVERSE, TURN RIGHT, EXECUTE", -1},
};
// 35 tokens: DEPTH, 10 is two digit cards.
const char kTable8_2[] =
	"FORWARD, TURN LEFT, FORWARD, TURN RIGHT, REVERSE, STOP, FORWARD, SURFACE, TURN RIGHT, SURFACE, "
	"STOP, FORWARD, DEPTH, 1, 0, TURN RIGHT, FORWARD, STOP, TAKE PICTURE, SURFACE, GPSFIX, DEPTH, 1, 5, "
	"FORWARD, TURN RIGHT, FORWARD, TAKE PICTURE, 1, 0, TURN LEFT, FORWARD, SURFACE, STOP, EXECUTE";
const Row kTable8_3[] = {
	{"8.3/1", "FORWARD, 3, PICTURE, LEFT, 3, PICTURE, UP, GPSFIX, GPSBEARING, EXECUTE", 0},
	{"8.3/2", "FORWARD, 9, LEFT, 6, FORWARD, 9, MOVIE, 9, RIGHT, 3, SURFACE, STOP, GPSFIX, EXECUTE", 1},
	{"8.3/3", "LEFT, 6, RIGHT, 3, MOVIE, 3, TUNETRACKER, FOLLOW, 6, UP, GPSFIX, EXECUTE", 0},
};
const Row kTable8_4[] = {
	{"8.4/1", "FORWARD, 9, LEFT, 5, FORWARD, 9, LEFT, 5, STOP, MOVIE, 9, EXECUTE", 1},
	{"8.4/2", "FORWARD, 5, LEFT, 3, FORWARD, 5, LEFT, 3, FORWARD, 5, LEFT, 3, STOP, EXECUTE", 0},
	{"8.4/3", "SWIMCIRCLE, 3, STOP, EXECUTE", 0},
	{"8.4/4", "SWIMCIRCLE, 3, FORWARD, 5, PICTURE, LEFT, 2, PICTURE, FORWARD, 3, PICTURE, RIGHT, 2, PICTURE, "
		  "SURFACE, STOP, EXECUTE", 1},
	{"8.4/5", "TUNETRACKER, FOLLOW, 9, SURFACE, STOP, EXECUTE", 1},
};
const Row kTable8_5[] = {
	{"8.5/1", "TUNETRACKER, FOLLOW, 5, STOP, FORWARD, 4, LEFT, 4, FORWARD, 4, STOP, EXECUTE", 1},
	{"8.5/2", "SWIMCIRCLE, 5, NPICTURE, 5, FORWARD, 5, STOP, EXECUTE", 0},
	{"8.5/3", "SWIMCIRCLE, 9, STOP, EXECUTE", 0},
	{"8.5/4", "FORWARD, 5, RIGHT, 5, SWIMCIRCLE, 5, STOP, EXECUTE", 0},
	{"8.5/5", "FORWARD, 5, LEFT, 5, FORWARD, 5, RIGHT, 5, FORWARD, 5, LEFT, 5, FORWARD, 5, RIGHT, 5, FORWARD, 5, "
		  "STOP, EXECUTE", 0},
};
// §8.2.5: user 2's program 3, "where the mistakes are in bold".
const char kWorkedError[] = "LEFT, 9, RIGHT, 3, MOVIE, 3, FOLLOW, FOLLOW, 9, UP, GPSFIX, EXECUTE";

std::vector<Row> all_rows()
{
	std::vector<Row> r(std::begin(kTable8_1), std::end(kTable8_1));
	r.push_back({"8.2", kTable8_2, -1});
	r.insert(r.end(), std::begin(kTable8_3), std::end(kTable8_3));
	r.insert(r.end(), std::begin(kTable8_4), std::end(kTable8_4));
	r.insert(r.end(), std::begin(kTable8_5), std::end(kTable8_5));
	r.push_back({"8.2.5", kWorkedError, 1});
	return r;
}

} // namespace

// ---- kinematics ----

TEST(TaskSimKinematics, Forward3SwimsNineSecondsAtSurge)
{
	TaskCost c = sim("FORWARD, 3, EXECUTE");
	ASSERT_TRUE(c.ok);
	EXPECT_NEAR(c.final_state.x_m, 9 * 0.6, 1e-9) << "3 units x 3 s x 0.6 m/s";
	EXPECT_NEAR(c.final_state.y_m, 0, 1e-9);
	EXPECT_NEAR(c.final_state.depth_m, 2, 1e-12) << "holds the start depth";
	EXPECT_NEAR(c.final_state.t_s, 9, 1e-9);
	EXPECT_EQ(c.steps, 90u) << "9 s at dt 0.1 s";
	EXPECT_NEAR(value(c, "total_distance"), 5.4, 1e-9);

	TaskCost b = sim("BACKWARD, 3, EXECUTE");
	EXPECT_NEAR(b.final_state.x_m, -5.4, 1e-9);
	EXPECT_NEAR(value(b, "total_distance"), 5.4, 1e-9) << "path length is positive backwards too";
}

TEST(TaskSimKinematics, SpeedScalesSurgeWithinItsClamp)
{
	TaskCost fast = sim("SPEED, 2, FORWARD, 1, EXECUTE"); // SPEED 2 -> clamped to max_speed_factor 1.5
	EXPECT_NEAR(fast.final_state.x_m, 3 * 0.6 * 1.5, 1e-9);
	TaskCost slow = sim("SPEED, 0, FORWARD, 1, EXECUTE"); // below 1 counts as 1 (over-estimate)
	EXPECT_NEAR(slow.final_state.x_m, 3 * 0.6, 1e-9);
}

TEST(TaskSimKinematics, TurnOfKnownDurationTurnsKnownAngleOnAnArc)
{
	TaskSimParams p;
	TaskCost r = sim("TURN RIGHT, 1, EXECUTE");
	EXPECT_NEAR(r.final_state.heading_rad, kPi / 2, 1e-9) << "3 s x 30 deg/s";
	// A right turn from north on an arc of radius v / w ends at (r, r).
	double radius = p.turn_surge_m_s / (p.turn_rate_deg_s * kPi / 180);
	EXPECT_NEAR(r.final_state.x_m, radius, 1e-9);
	EXPECT_NEAR(r.final_state.y_m, radius, 1e-9);
	EXPECT_NEAR(value(r, "total_distance"), 3 * p.turn_surge_m_s, 1e-9);

	TaskCost l = sim("TURN LEFT, 2, EXECUTE");
	EXPECT_NEAR(std::fabs(l.final_state.heading_rad), kPi, 1e-9) << "6 s: half a turn";
	EXPECT_NEAR(l.final_state.x_m, 0, 1e-9);
	EXPECT_NEAR(l.final_state.y_m, -2 * radius, 1e-9) << "a left half-turn ends west of the start";

	// Then FORWARD swims on the new heading.
	TaskCost rf = sim("TURN RIGHT, 1, FORWARD, 1, EXECUTE");
	EXPECT_NEAR(rf.final_state.y_m, radius + 1.8, 1e-9);
}

TEST(TaskSimKinematics, UpSurfaceAndDepthChangeDepth)
{
	TaskCost s = sim("SURFACE, EXECUTE");
	EXPECT_EQ(s.final_state.depth_m, 0) << "exactly at the surface";
	EXPECT_NEAR(s.final_state.t_s, 2 / 0.3, 1e-9) << "2 m at 0.3 m/s";
	EXPECT_NEAR(s.final_state.x_m, 0.3 * 2 / 0.3, 1e-9) << "swimming forward as it climbs";

	TaskCost up = sim("UP, 3, EXECUTE"); // 9 s: the surface after 6.7 s, then it waits there
	EXPECT_EQ(up.final_state.depth_m, 0);
	EXPECT_NEAR(up.final_state.t_s, 9, 1e-9);
	EXPECT_NEAR(up.final_state.x_m, 2.0, 0.3 * 0.1 + 1e-9) << "surge only while climbing (to one step)";

	TaskCost down = sim("DOWN, 3, EXECUTE");
	EXPECT_NEAR(down.final_state.depth_m, 2 + 0.3 * 9, 1e-9);
	EXPECT_NEAR(value(down, "depth"), 4.7, 1e-9);

	// DEPTH, 5: the robot goes to 5 m during the commands after it, at the climb rate.
	TaskCost dv = sim("DEPTH, 5, HOVER, 3, FORWARD, 3, EXECUTE");
	EXPECT_NEAR(dv.final_state.depth_m, 5, 1e-9) << "3 m in 10 s at 0.3 m/s, within 18 s";
	TaskCost dv2 = sim("DEPTH, 9, HOVER, 2, EXECUTE");
	EXPECT_NEAR(dv2.final_state.depth_m, 2 + 0.3 * 6, 1e-9) << "not there yet after 6 s";
}

TEST(TaskSimKinematics, SwimCircleReturnsToTheStart)
{
	TaskSimParams p;
	TaskSimulator ts(p);
	Command c;
	c.action = Action::SwimCircle;
	c.speed = 1;
	c.duration_s = 2 * kPi * p.circle_radius_m / p.surge_m_s; // one full circle
	TaskCost cost;
	ASSERT_TRUE(ts.simulate_commands({c}, cost));
	EXPECT_NEAR(cost.final_state.x_m, 0, 1e-6);
	EXPECT_NEAR(cost.final_state.y_m, 0, 1e-6);
	EXPECT_NEAR(cost.final_state.heading_rad, 0, 1e-6);
	EXPECT_NEAR(value(cost, "total_distance"), 2 * kPi * p.circle_radius_m, 1e-6);
	// The far side of the circle is its diameter away (sampled every step: within one step).
	EXPECT_NEAR(value(cost, "farthest_distance"), 2 * p.circle_radius_m, p.surge_m_s * p.dt_s);
	EXPECT_LE(value(cost, "farthest_distance"), 2 * p.circle_radius_m + 1e-9);
}

TEST(TaskSimKinematics, FollowDiverIsConservative)
{
	TaskSimParams p;
	TaskCost tuned = sim("TUNETRACKER, FOLLOW, 6, EXECUTE");
	// The diver swims straight away: the robot ends diver_speed x 18 s out, the farthest it can be.
	EXPECT_NEAR(tuned.final_state.x_m, p.diver_speed_m_s * 18, 1e-9);
	EXPECT_NEAR(value(tuned, "execution_time"), p.tune_s + 18, 1e-9) << "TUNETRACKER holds tune_s";
	EXPECT_TRUE(tuned.final_state.tuned);
	TaskCost lost = sim("FOLLOW, 6, EXECUTE");
	EXPECT_NEAR(lost.final_state.x_m, p.lost_follow_m_s * 18, 1e-9) << "untuned: chases at full surge";
	EXPECT_GT(lost.final_state.x_m, tuned.final_state.x_m);
	TaskStart before;
	before.tuned = true; // TUNETRACKER in an earlier program
	TaskCost later = sim("FOLLOW, 6, EXECUTE", before);
	EXPECT_NEAR(later.final_state.x_m, p.diver_speed_m_s * 18, 1e-9);
}

TEST(TaskSimKinematics, GpsFixSurfacesAndWaitsThenGpsBearingSwimsOnHeading)
{
	TaskSimParams p;
	TaskCost fix = sim("GPSFIX, EXECUTE");
	EXPECT_EQ(fix.final_state.depth_m, 0);
	EXPECT_TRUE(fix.final_state.gps_fixed);
	EXPECT_NEAR(fix.final_state.t_s, 2 / p.climb_rate_m_s + p.gps_fix_s, 1e-9);

	// HEADING, 9, 0: the bearing is east; from north that is a quarter turn right, then a swim.
	TaskCost b = sim("GPSFIX, HEADING, 9, 0, GPSBEARING, EXECUTE");
	EXPECT_NEAR(b.final_state.heading_rad, kPi / 2, 1e-9);
	EXPECT_NEAR(b.final_state.t_s, fix.final_state.t_s + 3 + p.gps_bearing_s, 1e-9) << "90 deg at 30 deg/s, then the swim";
	double y_before = b.final_state.y_m - p.surge_m_s * p.gps_bearing_s;
	EXPECT_GT(y_before, 0) << "the turn's arc moved it east too";
	EXPECT_LT(y_before, 1);
}

TEST(TaskSimKinematics, StillSegmentsAreOneStepAndPicturesTakeTime)
{
	TaskSimParams p;
	TaskCost m = sim("MOVIE, 9, EXECUTE");
	EXPECT_EQ(m.steps, 1u) << "27 s of hovering at the held depth: nothing moves";
	EXPECT_NEAR(value(m, "execution_time"), 27, 1e-9);
	TaskCost n = sim("NPICTURE, 5, EXECUTE");
	EXPECT_NEAR(value(n, "execution_time"), 5 * p.picture_s, 1e-9);
	TaskCost pc = sim("TUNETRACKER, POWER_CYCLE, EXECUTE");
	EXPECT_FALSE(pc.final_state.tuned) << "a reboot forgets the tuning";
	EXPECT_NEAR(value(pc, "execution_time"), p.tune_s + p.power_cycle_s, 1e-9);
}

// ---- assessors ----

TEST(TaskSimAssessors, OutAndBackHandComputed)
{
	// FORWARD 9 s out, BACKWARD 9 s back: r(t) a triangle of height 5.4 m over 18 s.
	TaskCost c = sim("FORWARD, 3, BACKWARD, 3, EXECUTE");
	const AssessorReport *total = c.find("total_distance"), *far = c.find("farthest_distance"),
			     *time = c.find("execution_time"), *avg = c.find("average_distance");
	ASSERT_TRUE(total && far && time && avg);
	EXPECT_NEAR(total->value, 10.8, 1e-9);
	EXPECT_NEAR(far->value, 5.4, 1e-9);
	EXPECT_NEAR(time->value, 18, 1e-9);
	EXPECT_NEAR(avg->value, 2.7, 1e-9) << "the triangle's mean height";
	ASSERT_EQ(avg->per_command.size(), 2u);
	// FORWARD: int_0^9 0.6 (18 - t) / 18 dt = 4.05; BACKWARD: -int_9^18 0.6 (18 - t) / 18 dt = -1.35.
	EXPECT_NEAR(avg->per_command[0], 4.05, 1e-9);
	EXPECT_NEAR(avg->per_command[1], -1.35, 1e-9);
	EXPECT_NEAR(far->per_command[0], 5.4, 1e-9);
	EXPECT_NEAR(far->per_command[1], 0, 1e-12) << "going back raises no maximum";
	EXPECT_NEAR(time->per_command[1], 9, 1e-9);
	EXPECT_NEAR(total->per_command[1], 5.4, 1e-9);
}

TEST(TaskSimAssessors, DepthIsTheMaximumWithTheStartAsBaseline)
{
	TaskCost c = sim("DOWN, 3, UP, 1, EXECUTE");
	const AssessorReport *d = c.find("depth");
	ASSERT_NE(d, nullptr);
	EXPECT_NEAR(d->value, 4.7, 1e-9);
	EXPECT_NEAR(d->baseline, 2, 1e-12) << "the start depth, caused by no command";
	EXPECT_NEAR(d->per_command[0], 2.7, 1e-9);
	EXPECT_EQ(d->per_command[1], 0);
	EXPECT_NEAR(c.final_state.depth_m, 4.7 - 0.9, 1e-9);
	// Farthest distance is 3-D, at the end: 12 s x 0.3 m/s on, 1.8 m below the diver.
	EXPECT_NEAR(value(c, "farthest_distance"), std::hypot(3.6, 1.8), 1e-9);
}

TEST(TaskSimAssessors, PrerequisitesNameTheCommandToken)
{
	TaskCost f = sim("FORWARD, 1, FOLLOW, 2, EXECUTE");
	ASSERT_EQ(f.issues.size(), 1u);
	EXPECT_EQ(f.issues[0].position, 2) << "the FOLLOW token";
	EXPECT_EQ(f.issues[0].action, Action::FollowDiver);
	EXPECT_NE(f.issues[0].why.find("TUNETRACKER"), std::string::npos) << f.issues[0].why;
	EXPECT_EQ(value(f, "prerequisites"), 1);
	EXPECT_TRUE(f.over_limit) << "limit 0: any issue is costly";

	EXPECT_TRUE(sim("TUNETRACKER, FOLLOW, 2, EXECUTE").issues.empty());
	TaskStart tuned;
	tuned.tuned = true;
	EXPECT_TRUE(sim("FOLLOW, 2, EXECUTE", tuned).issues.empty()) << "tuned by an earlier program";
	EXPECT_EQ(sim("TUNETRACKER, POWER_CYCLE, FOLLOW, EXECUTE").issues.size(), 1u) << "the reboot forgot it";

	TaskCost g = sim("GPSBEARING, EXECUTE");
	ASSERT_EQ(g.issues.size(), 1u);
	EXPECT_EQ(g.issues[0].position, 0);
	EXPECT_NE(g.issues[0].why.find("GPSFIX"), std::string::npos);
	EXPECT_TRUE(sim("GPSFIX, GPSBEARING, EXECUTE").issues.empty());
	TaskCost dived = sim("GPSFIX, DOWN, 2, GPSBEARING, EXECUTE");
	ASSERT_EQ(dived.issues.size(), 1u) << "diving to 1.8 m lost the fix";
	EXPECT_EQ(dived.issues[0].position, 3);
}

TEST(TaskSimAssessors, CostIsValueOverScaleTimesWeightAndSplitsRiskOverhead)
{
	CostParams cp;
	cp.total_distance = {10, 2, -1};
	cp.farthest_distance = {5, 1, -1};
	TaskCost c = sim("FORWARD, 3, BACKWARD, 3, EXECUTE", {}, {}, cp);
	const AssessorReport *total = c.find("total_distance"), *far = c.find("farthest_distance");
	ASSERT_TRUE(total && far);
	EXPECT_NEAR(total->cost, 10.8 / 10 * 2, 1e-9);
	EXPECT_NEAR(far->cost, 5.4 / 5, 1e-9);
	EXPECT_FALSE(total->over_limit) << "limit -1: none";
	double risk = 0, overhead = 0;
	for (const AssessorReport &a : c.assessors)
		(a.kind == AssessorKind::Risk ? risk : overhead) += a.cost;
	EXPECT_NEAR(c.risk, risk, 1e-12);
	EXPECT_NEAR(c.overhead, overhead, 1e-12);
	EXPECT_NEAR(c.total, risk + overhead, 1e-12) << "eq. 6.4";
	EXPECT_EQ(total->kind, AssessorKind::Overhead);
	EXPECT_EQ(c.find("execution_time")->kind, AssessorKind::Overhead);
	for (const char *n : {"farthest_distance", "average_distance", "depth", "prerequisites"})
		EXPECT_EQ(c.find(n)->kind, AssessorKind::Risk) << n;
}

namespace {
// A plug-in: counts the pictures the program takes.
class PictureCount final : public Assessor {
public:
	const char *name() const override { return "pictures"; }
	const char *unit() const override { return "pictures"; }
	const char *label() const override { return "pictures"; }
	AssessorKind kind() const override { return AssessorKind::Overhead; }
	void begin(const TaskState &, size_t n) override { per_.assign(n, 0.0); }
	void command_begin(const TaskState &, const Command &c, int k) override
	{
		if (c.action == Action::TakePicture)
			per_[size_t(k)] += 1;
		if (c.action == Action::NPicture)
			per_[size_t(k)] += double(c.count);
	}
	void step(const TaskState &, double, int) override {}
	double value() const override
	{
		double s = 0;
		for (double v : per_)
			s += v;
		return s;
	}
	const std::vector<double> &contributions() const override { return per_; }

private:
	std::vector<double> per_;
};
} // namespace

TEST(TaskSimAssessors, PluginsAddToTheCost)
{
	TaskSimulator ts;
	TaskCost before, after;
	Program prog = compile("PICTURE, NPICTURE, 4, EXECUTE");
	ASSERT_TRUE(ts.simulate(prog, before));
	ts.add_assessor(std::make_unique<PictureCount>(), {10, 1, 3});
	EXPECT_EQ(ts.assessor_count(), 7u);
	ASSERT_TRUE(ts.simulate(prog, after));
	const AssessorReport *pc = after.find("pictures");
	ASSERT_NE(pc, nullptr);
	EXPECT_EQ(pc->value, 5);
	EXPECT_NEAR(after.total - before.total, 0.5, 1e-12);
	EXPECT_TRUE(pc->over_limit);
	EXPECT_TRUE(after.over_limit);
	ts.clear_assessors();
	ASSERT_TRUE(ts.simulate(prog, after));
	EXPECT_EQ(after.total, 0);
	EXPECT_TRUE(after.assessors.empty());
}

// ---- every program of the thesis ----

TEST(TaskSimThesis, EveryProgramSimulatesWithFiniteCostsAndContributionsAddUp)
{
	for (const Row &r : all_rows()) {
		TaskCost c = sim(r.tokens);
		ASSERT_TRUE(c.ok) << r.id;
		EXPECT_FALSE(c.truncated) << r.id;
		EXPECT_TRUE(std::isfinite(c.total) && c.total > 0) << r.id << ": C " << c.total;
		EXPECT_EQ(c.assessors.size(), 6u) << r.id;
		double per_sum = 0;
		for (double v : c.per_command_cost)
			per_sum += v;
		double base = 0;
		for (const AssessorReport &a : c.assessors) {
			EXPECT_TRUE(std::isfinite(a.value)) << r.id << " " << a.name;
			ASSERT_EQ(a.per_command.size(), c.commands.size()) << r.id << " " << a.name;
			double sum = a.baseline;
			for (double v : a.per_command)
				sum += v;
			EXPECT_NEAR(sum, a.value, 1e-9 * std::max(1.0, a.value)) << r.id << " " << a.name;
			base += a.baseline / a.params.scale * a.params.weight;
		}
		EXPECT_NEAR(per_sum + base, c.total, 1e-9) << r.id << ": per-command costs add up to C";
		EXPECT_NEAR(value(c, "execution_time"), c.final_state.t_s, 1e-9) << r.id;
	}
}

TEST(TaskSimThesis, Table8_2TakesABoundedNumberOfSteps)
{
	ASSERT_EQ(robochat_split(kTable8_2).size(), 35u);
	TaskSimulator ts;
	Program prog = compile(kTable8_2);
	TaskCost c;
	ASSERT_TRUE(ts.simulate(prog, c));
	// 203 s of program at dt 0.1 s is at most ~2030 steps; the 26 commands' still segments are one each.
	EXPECT_LT(c.steps, 2100u);
	EXPECT_GT(c.steps, 1000u) << "it did integrate";
	EXPECT_EQ(c.commands.size(), 26u);
	EXPECT_NEAR(value(c, "depth"), 15, 1e-9) << "DEPTH, 15 reached during TURN LEFT's 30 s";
	EXPECT_TRUE(c.find("depth")->over_limit);

	// Not an assertion on time (machines differ): print it for docs/dialog-cost.md.
	const int n = 200;
	auto t0 = std::chrono::steady_clock::now();
	for (int i = 0; i < n; i++)
		ts.simulate(prog, c);
	double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() / n;
	std::printf("Table 8.2 (35 tokens, %llu steps): %.1f us per simulation\n", (unsigned long long)c.steps, us);
}

TEST(TaskSimThesis, LongProgramsAreTruncatedNotRunForever)
{
	// REPEAT 100 x FORWARD 200 units: 60 000 s; the simulator stops at max_sim_s.
	TaskCost c = sim("1, 0, 0, REPEAT, FORWARD, 2, 0, 0, EXECUTE");
	EXPECT_TRUE(c.truncated);
	EXPECT_TRUE(c.over_limit);
	EXPECT_LE(c.steps, uint64_t(TaskSimParams{}.max_sim_s / TaskSimParams{}.dt_s) + 2);
	EXPECT_EQ(c.commands.size(), 100u);
	Decision d = decision_make({Candidate{robochat_split("x"), Program{}, 1, c}}, 0);
	EXPECT_TRUE(d.confirm);
}

TEST(TaskSimThesis, RunErrorsAreReportedNotSimulated)
{
	TaskSimulator ts;
	Program prog = compile("1, VAR_A, DIVIDE, FORWARD, EXECUTE"); // VAR_A is 0
	TaskCost c;
	EXPECT_FALSE(ts.simulate(prog, c));
	EXPECT_FALSE(c.ok);
	EXPECT_NE(c.error.message.find("division"), std::string::npos) << c.error.message;
	EXPECT_TRUE(c.commands.empty());
}

// ---- decisions with perfect certainty (one candidate) ----

TEST(DecisionThesis, Table8_3SingleCandidateGivesNoYesNo)
{
	for (const Row &r : kTable8_3) {
		Decision d = decision_make({candidate(r.tokens)}, 0);
		EXPECT_EQ(d.chosen, 0);
		EXPECT_DOUBLE_EQ(d.tau, candidate(r.tokens).cost.total) << "one candidate: tau is its cost";
		EXPECT_EQ(d.confirm, r.thesis_confirm == 1) << r.id << "\n" << d.detail;
		EXPECT_LE(d.summary.size(), kDecisionSummaryMax);
	}
	// Program 2 is costly by two limits, each naming its tokens.
	Decision d2 = decision_make({candidate(kTable8_3[1].tokens)}, 0);
	EXPECT_TRUE(has_reason(d2, 0, "FORWARD 9", "farthest distance")) << reasons(d2);
	EXPECT_TRUE(has_reason(d2, 6, "MOVIE 9", "execution time")) << reasons(d2);
	EXPECT_EQ(d2.summary, "CONFIRM? FORWARD 9: range 16.6m>15m");
	EXPECT_EQ(decision_make({candidate(kTable8_3[0].tokens)}, 0).summary, "OK: 74 s, 16.6 m");
}

// The field trials' programs with the same defaults.  Not calibrated to them (docs/dialog-cost.md):
// 8 of 10 agree; 8.4/4 (thesis: yes) stays below every limit and 8.5/5 (thesis: no) swims 57 m,
// 35 m out.  These are our outcomes, asserted so a change of model or defaults shows here.
TEST(DecisionThesis, Tables8_4And8_5WithTheSameDefaults)
{
	const std::map<std::string, bool> ours = {
		{"8.4/1", true}, {"8.4/2", false}, {"8.4/3", false}, {"8.4/4", false}, {"8.4/5", true},
		{"8.5/1", true}, {"8.5/2", false}, {"8.5/3", false}, {"8.5/4", false}, {"8.5/5", true},
	};
	int agree = 0;
	std::vector<Row> rows(std::begin(kTable8_4), std::end(kTable8_4));
	rows.insert(rows.end(), std::begin(kTable8_5), std::end(kTable8_5));
	for (const Row &r : rows) {
		Decision d = decision_make({candidate(r.tokens)}, 0);
		EXPECT_EQ(d.confirm, ours.at(r.id)) << r.id << "\n" << d.detail;
		agree += d.confirm == (r.thesis_confirm == 1);
	}
	EXPECT_EQ(agree, 8);
}

TEST(DecisionThesis, WorkedErrorIsConfirmedForFollowAndTheNines)
{
	Decision d = decision_make({candidate(kWorkedError)}, 0);
	EXPECT_TRUE(d.confirm) << d.detail;
	EXPECT_EQ(d.summary, "CONFIRM? FOLLOW no TUNETRACKER");
	// Both FOLLOWs (tokens 6 and 7) run with no TUNETRACKER before them.
	EXPECT_TRUE(has_reason(d, 6, "FOLLOW", "without TUNETRACKER")) << reasons(d);
	EXPECT_TRUE(has_reason(d, 7, "FOLLOW", "without TUNETRACKER")) << reasons(d);
	// The 9s: 27 s each of the execution time over its limit, and FOLLOW 9 most of the distance out.
	EXPECT_TRUE(has_reason(d, 0, "LEFT 9", "27 s of the 138 s execution time (limit 120 s)")) << reasons(d);
	EXPECT_TRUE(has_reason(d, 7, "FOLLOW 9", "27 s of the 138 s execution time")) << reasons(d);
	EXPECT_TRUE(has_reason(d, 7, "FOLLOW 9", "16.2 m of the 22.9 m farthest distance (limit 15 m)")) << reasons(d);
	// The reasons come in order: prerequisites first.
	ASSERT_GE(d.reasons.size(), 2u);
	EXPECT_EQ(d.reasons[0].token, "FOLLOW");
	std::printf("%s", d.detail.c_str());
}

// ---- the decision rules (eq. 6.6, tau, confirmation) on synthetic candidates ----

TEST(DecisionRules, ChoosesArgmaxLikelihoodOverCost)
{
	std::vector<Candidate> c = {synthetic("A, EXECUTE", 0.5, 4), synthetic("B, EXECUTE", 0.3, 1),
				    synthetic("C, EXECUTE", 0.2, 2)};
	Decision d = decision_make(c, 0);
	EXPECT_EQ(d.chosen, 1) << "0.3 / 1 beats 0.5 / 4 and 0.2 / 2";
	EXPECT_NEAR(d.plane[0].score, 0.125, 1e-12);
	EXPECT_NEAR(d.plane[1].score, 0.3, 1e-12);
	// Ties: the first.
	Decision t = decision_make({synthetic("A", 0.5, 1), synthetic("B", 0.5, 1)}, 1);
	EXPECT_EQ(t.chosen, 0);
	// A zero cost counts as cost_floor, not a division by zero.
	Decision z = decision_make({synthetic("A", 0.5, 0), synthetic("B", 0.5, 1)}, 0);
	EXPECT_EQ(z.chosen, 0);
	EXPECT_NEAR(z.plane[0].score, 0.5 / DecisionParams{}.cost_floor, 1e-9);
	// A candidate that cannot run is never chosen.
	std::vector<Candidate> f = {synthetic("A", 0.9, 0.1), synthetic("B", 0.1, 5)};
	f[0].cost.ok = false;
	Decision fd = decision_make(f, 0);
	EXPECT_EQ(fd.chosen, 1);
	EXPECT_EQ(fd.plane[0].safety, 0);
	EXPECT_TRUE(fd.confirm) << "not what was read";
}

TEST(DecisionRules, TauIsTheMeanCostOfTheLikely)
{
	std::vector<Candidate> c = {synthetic("A", 0.5, 4), synthetic("B", 0.3, 1), synthetic("C", 0.2, 2)};
	DecisionParams p;
	p.likely_fraction = 0.5; // likely: >= 0.25
	Decision d = decision_make(c, 1, p);
	EXPECT_DOUBLE_EQ(d.tau, 2.5) << "A and B are likely, C (0.2) is not";
	EXPECT_TRUE(d.plane[0].likely && d.plane[1].likely && !d.plane[2].likely);
	p.likely_fraction = 0.1;
	EXPECT_DOUBLE_EQ(decision_make(c, 1, p).tau, 7.0 / 3);
	// B chosen and read, cost 1 < tau: execute.
	EXPECT_FALSE(d.confirm) << d.detail;
	EXPECT_EQ(d.summary.rfind("OK", 0), 0u) << d.summary;
}

TEST(DecisionRules, ConfirmsWhenTheChosenCostsMoreThanTau)
{
	// 0.7 / 2 beats 0.3 / 1, and 2 is above the likely mean 1.5.
	std::vector<Candidate> c = {synthetic("FORWARD, 9, EXECUTE", 0.7, 2), synthetic("FORWARD, 6, EXECUTE", 0.3, 1)};
	Decision d = decision_make(c, 0);
	EXPECT_EQ(d.chosen, 0);
	EXPECT_DOUBLE_EQ(d.tau, 1.5);
	EXPECT_TRUE(d.confirm);
	EXPECT_EQ(d.summary, "CONFIRM? cost 2.00>avg 1.50");
	bool found = false;
	for (const Reason &r : d.reasons)
		found = found || r.why.find("above tau 1.5") != std::string::npos;
	EXPECT_TRUE(found) << reasons(d);
	// Below it, no confirmation.
	Decision ok = decision_make({synthetic("A", 0.9, 1), synthetic("B", 0.1, 3)}, 0);
	EXPECT_DOUBLE_EQ(ok.tau, 2);
	EXPECT_FALSE(ok.confirm);
}

TEST(DecisionRules, ConfirmsACostlyProgramWhateverTheCertainty)
{
	Candidate c = synthetic("A", 1, 1);
	c.cost.over_limit = true;
	EXPECT_TRUE(decision_make({c}, 0).confirm) << "an assessor above its limit";
	DecisionParams p;
	p.cost_limit = 0.5;
	Decision d = decision_make({synthetic("A", 1, 1)}, 0, p);
	EXPECT_TRUE(d.confirm) << "C above cost_limit";
	EXPECT_EQ(d.summary, "CONFIRM? cost 1.00>limit 0.50");
	p.cost_limit = -1;
	EXPECT_FALSE(decision_make({synthetic("A", 1, 1)}, 0, p).confirm);
}

TEST(DecisionRules, ConfirmsWhenTheChosenIsNotWhatWasRead)
{
	// The thesis's worked error read, its correct program 3 likelier and cheaper: run the correct
	// one, but ask, naming each token that differs with what it would have done.
	std::vector<Candidate> c = {candidate(kWorkedError, 0.3), candidate(kTable8_3[2].tokens, 0.7)};
	Decision d = decision_make(c, 0);
	EXPECT_EQ(d.chosen, 1);
	EXPECT_TRUE(d.confirm);
	EXPECT_TRUE(has_reason(d, 1, "9", "27 s where 6 (18 s) is likelier")) << reasons(d);
	EXPECT_TRUE(has_reason(d, 6, "FOLLOW", "read as FOLLOW where TUNETRACKER is likelier")) << reasons(d);
	EXPECT_TRUE(has_reason(d, 8, "9", "27 s where 6 (18 s) is likelier")) << reasons(d);
	// What was read is costly too, and says so: its FOLLOWs first (§8.2.5: "more importantly"),
	// then the differences, then its limits; the chosen itself is cheap and adds none.
	ASSERT_GE(d.reasons.size(), 5u) << reasons(d);
	EXPECT_EQ(d.reasons[0].position, 6);
	EXPECT_EQ(d.reasons[0].why.rfind("as read: FOLLOW_DIVER without TUNETRACKER", 0), 0u) << reasons(d);
	EXPECT_EQ(d.reasons[1].position, 7);
	EXPECT_EQ(d.reasons[2].position, 1) << "then the differences";
	EXPECT_TRUE(has_reason(d, 0, "LEFT 9", "as read: 27 s of the 138 s execution time")) << reasons(d);
	for (const Reason &r : d.reasons)
		EXPECT_TRUE(r.why.rfind("as read: ", 0) == 0 || r.why.find("likelier") != std::string::npos)
			<< "a reason of the chosen: " << r.why;
	EXPECT_EQ(d.summary, "CONFIRM? FOLLOW no TUNETRACKER");
	EXPECT_EQ(d.plane[0].region, SlRegion::Confirm) << "likely but costly";
	EXPECT_EQ(d.plane[1].region, SlRegion::Execute);

	// Less likely but much cheaper: "the safer reading".
	std::vector<Candidate> c2 = {candidate(kWorkedError, 0.55), candidate(kTable8_3[2].tokens, 0.45)};
	Decision d2 = decision_make(c2, 0);
	EXPECT_EQ(d2.chosen, 1) << "0.45 / 2.7 beats 0.55 / 6.7";
	EXPECT_TRUE(has_reason(d2, 1, "9", "27 s where 6 (18 s) is the safer reading")) << reasons(d2);

	// A read program with no missing prerequisite: the summary is the first difference, and its
	// MOVIE 9 (27 s instead of 9 s) takes the program as read over the time limit.
	std::vector<Candidate> c6 = {candidate("LEFT, 6, RIGHT, 3, MOVIE, 9, TUNETRACKER, FOLLOW, 6, UP, GPSFIX, EXECUTE", 0.3),
				     candidate(kTable8_3[2].tokens, 0.7)};
	Decision d6 = decision_make(c6, 0);
	EXPECT_EQ(d6.chosen, 1);
	EXPECT_EQ(d6.summary, "CONFIRM? 3 not 9 at token 5");
	ASSERT_EQ(d6.reasons.size(), 3u) << reasons(d6);
	EXPECT_TRUE(has_reason(d6, 5, "9", "27 s where 3 (9 s) is likelier")) << reasons(d6);
	EXPECT_TRUE(has_reason(d6, 4, "MOVIE 9", "as read: 27 s of the 130 s execution time (limit 120 s)")) << reasons(d6);

	// An insertion and a deletion are positioned in the program as read.
	std::vector<Candidate> c3 = {synthetic("LEFT, 6, FOLLOW, 6, EXECUTE", 0.4, 2),
				     synthetic("LEFT, 6, TUNETRACKER, FOLLOW, 6, EXECUTE", 0.6, 1)};
	Decision d3 = decision_make(c3, 0);
	EXPECT_EQ(d3.chosen, 1);
	EXPECT_TRUE(has_reason(d3, 2, "TUNETRACKER", "missing")) << reasons(d3);
	EXPECT_EQ(d3.summary, "CONFIRM? TUNETRACKER at token 2");
	Decision d4 = decision_make({synthetic("FORWARD, STOP, STOP, EXECUTE", 0.4, 2),
				     synthetic("FORWARD, STOP, EXECUTE", 0.6, 1)}, 0);
	ASSERT_EQ(d4.reasons.size(), 1u) << reasons(d4);
	EXPECT_EQ(d4.reasons[0].token, "STOP");
	EXPECT_NE(d4.reasons[0].why.find("not in"), std::string::npos);

	// The read program does not compile (not a candidate): its tokens are diffed all the same.
	Decision d5 = decision_make({synthetic("FORWARD, 6, EXECUTE", 1, 1)}, -1, {}, robochat_split("FORWARD, 6, PLUS, EXECUTE"));
	EXPECT_TRUE(d5.confirm);
	EXPECT_TRUE(has_reason(d5, 2, "PLUS", "not in")) << reasons(d5);
	// Switched off, the same choice runs without asking.
	DecisionParams off;
	off.confirm_if_differs = false;
	EXPECT_FALSE(decision_make(c3, 0, off).confirm);
	Decision quiet = decision_make(c, 0, off);
	EXPECT_EQ(quiet.chosen, 1);
	EXPECT_FALSE(quiet.confirm) << reasons(quiet);
	EXPECT_TRUE(quiet.reasons.empty()) << "no reasons without a confirmation\n" << reasons(quiet);
}

TEST(DecisionRules, SafetyLikelihoodPlane)
{
	// likely & cheap: execute; likely & dear or unlikely & cheap: confirm; unlikely & dear: discard.
	std::vector<Candidate> c = {synthetic("A", 0.50, 1), synthetic("B", 0.40, 6), synthetic("C", 0.04, 0.05),
				    synthetic("D", 0.04, 9)};
	Decision d = decision_make(c, 0); // likely: >= 0.1 x 0.5 -> A, B; tau = 3.5
	EXPECT_DOUBLE_EQ(d.tau, 3.5);
	EXPECT_EQ(d.plane[0].region, SlRegion::Execute);
	EXPECT_EQ(d.plane[1].region, SlRegion::Confirm);
	EXPECT_EQ(d.plane[2].region, SlRegion::Confirm);
	EXPECT_EQ(d.plane[3].region, SlRegion::Discard);
	EXPECT_DOUBLE_EQ(d.plane[1].safety, 1.0 / 7);
	EXPECT_DOUBLE_EQ(d.plane[2].likelihood, 0.04);
	EXPECT_EQ(d.chosen, 2) << "0.04 / 0.05 = 0.8 beats 0.5 / 1";
	EXPECT_TRUE(d.confirm) << "C is not what was read";
}

TEST(DecisionRules, NoCandidatesMeansConfirmAndSummariesFitTheOled)
{
	Decision d = decision_make({}, -1);
	EXPECT_EQ(d.chosen, -1);
	EXPECT_TRUE(d.confirm);
	EXPECT_FALSE(d.summary.empty());
	for (const Row &r : all_rows()) {
		Decision x = decision_make({candidate(r.tokens)}, 0);
		EXPECT_LE(x.summary.size(), kDecisionSummaryMax) << r.id << ": " << x.summary;
		for (char ch : x.summary)
			EXPECT_TRUE(ch >= 32 && ch < 127) << r.id << ": " << x.summary;
	}
	EXPECT_EQ(decision_token_label(robochat_split("FORWARD, 1, 2, STOP"), 0), "FORWARD 12");
	EXPECT_EQ(decision_token_label(robochat_split("TAKE PICTURE, 1, 0, TURN LEFT"), 3), "10 TURN LEFT");
	EXPECT_EQ(decision_token_label(robochat_split("PICTURE, UP"), 1), "UP");
	EXPECT_EQ(decision_token_label(robochat_split("DEPTH, 1, 5, FORWARD"), 0), "DEPTH 15");
}

TEST(DecisionRules, DepthLimitBlamesTheDepthToken)
{
	Decision d = decision_make({candidate(kTable8_2)}, 0);
	EXPECT_TRUE(d.confirm);
	EXPECT_TRUE(has_reason(d, 21, "DEPTH 15", "12.3 m of the 15 m maximum depth (limit 10 m), mostly during 10 TURN LEFT at token 30"))
		<< reasons(d);
}

// ---- config/dialog.ini ----

namespace {
std::string write_ini(const std::string &name, const std::string &text)
{
	std::string path = "/tmp/task_sim_test_" + std::to_string(::getpid()) + "_" + name + ".ini";
	std::ofstream(path) << text;
	return path;
}
} // namespace

TEST(DialogCostConfig, ShippedFileLoadsAndEqualsTheDefaults)
{
	DialogCostConfig cfg;
	cfg.tasksim.dt_s = 99; // overwritten
	std::string err;
	ASSERT_TRUE(dialog_cost_config_load("config/dialog.ini", cfg, err)) << err;
	const DialogCostConfig dflt;
	EXPECT_EQ(std::memcmp(&cfg.tasksim, &dflt.tasksim, sizeof dflt.tasksim), 0) << "config/dialog.ini [tasksim] and TaskSimParams differ";
	EXPECT_EQ(std::memcmp(&cfg.cost, &dflt.cost, sizeof dflt.cost), 0) << "config/dialog.ini [assessor.*] and CostParams differ";
	EXPECT_DOUBLE_EQ(cfg.decision.likely_fraction, dflt.decision.likely_fraction);
	EXPECT_DOUBLE_EQ(cfg.decision.cost_limit, dflt.decision.cost_limit);
	EXPECT_EQ(cfg.decision.reason_tokens, dflt.decision.reason_tokens);
	EXPECT_EQ(cfg.decision.confirm_if_differs, dflt.decision.confirm_if_differs);
}

TEST(DialogCostConfig, ValuesAreReadAndLeftOutKeysKeepDefaults)
{
	std::string path = write_ini("ok", "[tasksim]\nsurge_m_s = 0.8\n[assessor.depth]\nlimit = -1\n[decision]\nconfirm_if_differs = false\n");
	DialogCostConfig cfg;
	std::string err;
	ASSERT_TRUE(dialog_cost_config_load(path, cfg, err)) << err;
	EXPECT_DOUBLE_EQ(cfg.tasksim.surge_m_s, 0.8);
	EXPECT_DOUBLE_EQ(cfg.tasksim.dt_s, 0.1);
	EXPECT_DOUBLE_EQ(cfg.cost.depth.limit, -1);
	EXPECT_DOUBLE_EQ(cfg.cost.depth.scale, 10);
	EXPECT_FALSE(cfg.decision.confirm_if_differs);
	std::remove(path.c_str());
}

TEST(DialogCostConfig, BadFilesGiveFileLineAndKey)
{
	struct Bad {
		const char *name, *text, *want1, *want2;
	} bad[] = {
		{"unknown_key", "[tasksim]\ndt_s = 0.1\ndt = 0.2\n", ":3:", "dt"},
		{"not_a_number", "[tasksim]\n\nsurge_m_s = fast\n", ":3:", "surge_m_s"},
		{"out_of_range", "[tasksim]\ndt_s = 0\n", ":2:", "dt_s"},
		{"negative_scale", "[assessor.total_distance]\nscale = -5\n", ":2:", "scale"},
		{"unknown_section", "[tasksm]\ndt_s = 0.1\n", ":2:", "tasksm"},
		{"duplicate", "[decision]\nreason_tokens = 3\nreason_tokens = 4\n", ":3:", "reason_tokens"},
		{"bad_bool", "[decision]\nconfirm_if_differs = maybe\n", ":2:", "confirm_if_differs"},
		{"syntax", "[decision\n", ":1:", "syntax"},
	};
	for (const Bad &b : bad) {
		std::string path = write_ini(b.name, b.text);
		DialogCostConfig cfg;
		cfg.tasksim.surge_m_s = 0.42;
		std::string err;
		EXPECT_FALSE(dialog_cost_config_load(path, cfg, err)) << b.name;
		EXPECT_NE(err.find(path + b.want1), std::string::npos) << b.name << ": " << err;
		EXPECT_NE(err.find(b.want2), std::string::npos) << b.name << ": " << err;
		EXPECT_DOUBLE_EQ(cfg.tasksim.surge_m_s, 0.42) << b.name << ": unchanged on error";
		std::remove(path.c_str());
	}
	std::string err;
	DialogCostConfig cfg;
	EXPECT_FALSE(dialog_cost_config_load("/nonexistent/dialog.ini", cfg, err));
	EXPECT_NE(err.find("cannot open"), std::string::npos) << err;
}

TEST(DialogCostConfig, ForeignSectionsAreLeftToTheirLoaders)
{
	std::string path = write_ini("foreign", "[hmm]\nwhatever = 3\n[tasksim]\ndt_s = 0.2\n");
	DialogCostConfig cfg;
	std::string err;
	EXPECT_FALSE(dialog_cost_config_load(path, cfg, err)) << "[hmm] is unknown unless declared foreign";
	ASSERT_TRUE(dialog_cost_config_load(path, cfg, err, {"hmm"})) << err;
	EXPECT_DOUBLE_EQ(cfg.tasksim.dt_s, 0.2);
	std::remove(path.c_str());
}
