// SPDX-License-Identifier: Apache-2.0
// The dialog's task simulator and assessors (vision/task_sim.h, docs/dialog-cost.md).
#include "task_sim.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace db::vision {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180;

// ---- the built-in assessors ----

// Sums what each step adds (total distance, execution time).
class SumAssessor : public Assessor {
public:
	void begin(const TaskState &, size_t n) override { per_.assign(n, 0.0); total_ = 0; }
	double value() const override { return total_; }
	const std::vector<double> &contributions() const override { return per_; }

protected:
	void add(int command, double v)
	{
		per_[size_t(command)] += v;
		total_ += v;
	}

private:
	std::vector<double> per_;
	double total_ = 0;
};

class TotalDistance final : public SumAssessor {
public:
	const char *name() const override { return "total_distance"; }
	const char *unit() const override { return "m"; }
	const char *label() const override { return "total distance"; }
	AssessorKind kind() const override { return AssessorKind::Overhead; }
	void step(const TaskState &s, double, int command) override { add(command, s.step_m); }
};

class ExecutionTime final : public SumAssessor {
public:
	const char *name() const override { return "execution_time"; }
	const char *unit() const override { return "s"; }
	const char *label() const override { return "execution time"; }
	AssessorKind kind() const override { return AssessorKind::Overhead; }
	void step(const TaskState &, double dt_s, int command) override { add(command, dt_s); }
};

// A running maximum; a command's contribution is how much it raised the maximum.
class MaxAssessor : public Assessor {
public:
	void begin(const TaskState &start, size_t n) override
	{
		per_.assign(n, 0.0);
		base_ = max_ = of(start);
	}
	void step(const TaskState &s, double, int command) override
	{
		double v = of(s);
		if (v > max_) {
			per_[size_t(command)] += v - max_;
			max_ = v;
		}
	}
	double value() const override { return max_; }
	double baseline() const override { return base_; }
	const std::vector<double> &contributions() const override { return per_; }

protected:
	virtual double of(const TaskState &s) const = 0;

private:
	std::vector<double> per_;
	double base_ = 0, max_ = 0;
};

class FarthestDistance final : public MaxAssessor {
public:
	const char *name() const override { return "farthest_distance"; }
	const char *unit() const override { return "m"; }
	const char *label() const override { return "farthest distance"; }
	AssessorKind kind() const override { return AssessorKind::Risk; }

protected:
	// Along a straight step the distance is convex, so its maximum is at an end: exact.
	double of(const TaskState &s) const override { return s.range_m; }
};

class MaxDepth final : public MaxAssessor {
public:
	const char *name() const override { return "depth"; }
	const char *unit() const override { return "m"; }
	const char *label() const override { return "maximum depth"; }
	AssessorKind kind() const override { return AssessorKind::Risk; }

protected:
	double of(const TaskState &s) const override { return s.depth_m; }
};

// The time average of the distance from the start.  A command's contribution is what its own
// moves add to the average: a step that takes the robot dr further away adds dr for the rest of
// the program (half of it during the step), so swimming out early costs more than late, and
// waiting far away costs nothing more (the swim out is the cause).  Negative for a command that
// brings the robot back.  Exact for the trapezoidal integral of the distance, which over-estimates
// the true one (the distance is convex along a straight step), as an assessor should.
class AverageDistance final : public Assessor {
public:
	const char *name() const override { return "average_distance"; }
	const char *unit() const override { return "m"; }
	const char *label() const override { return "average distance"; }
	AssessorKind kind() const override { return AssessorKind::Risk; }
	void begin(const TaskState &start, size_t n) override
	{
		a_.assign(n, 0.0);
		b_.assign(n, 0.0);
		per_.assign(n, 0.0);
		t_ = 0;
		start_ = start.range_m;
	}
	void step(const TaskState &s, double dt_s, int command) override
	{
		// r(T) integrated = r0 T + sum over steps of dr (T - t_end + dt / 2): keep sum dr and
		// sum dr (t_end - dt / 2) per command, T is known at the end.
		double dr = s.range_m - s.range_prev_m;
		t_ += dt_s;
		a_[size_t(command)] += dr;
		b_[size_t(command)] += dr * (t_ - 0.5 * dt_s);
	}
	void end(const TaskState &) override
	{
		for (size_t k = 0; k < per_.size(); k++)
			per_[k] = t_ > 0 ? a_[k] - b_[k] / t_ : 0;
	}
	double value() const override
	{
		double sum = start_;
		for (double v : per_)
			sum += v;
		return sum;
	}
	double baseline() const override { return start_; }
	const std::vector<double> &contributions() const override { return per_; }

private:
	std::vector<double> a_, b_, per_;
	double t_ = 0, start_ = 0;
};

// What a command needs done before it: FOLLOW_DIVER a tuned tracker (TUNETRACKER), GPSBEARING a
// GPS fix (GPSFIX, not lost by diving since).  The state carries both (TaskStart for what an
// earlier program did); value = the number of issues.
class Prerequisites final : public Assessor {
public:
	const char *name() const override { return "prerequisites"; }
	const char *unit() const override { return "issues"; }
	const char *label() const override { return "missing prerequisites"; }
	AssessorKind kind() const override { return AssessorKind::Risk; }
	void begin(const TaskState &, size_t n) override
	{
		per_.assign(n, 0.0);
		issues_.clear();
	}
	void command_begin(const TaskState &s, const Command &c, int command) override
	{
		if (c.action == Action::FollowDiver && !s.tuned)
			add(c, command, "FOLLOW_DIVER without TUNETRACKER before it: the tracker is not tuned to this diver");
		if (c.action == Action::GpsBearing && !s.gps_fixed)
			add(c, command, "GPSBEARING without GPSFIX before it (or dived since): no position to steer by");
	}
	void step(const TaskState &, double, int) override {}
	double value() const override { return double(issues_.size()); }
	const std::vector<double> &contributions() const override { return per_; }
	void issues(std::vector<TaskIssue> &out) const override { out.insert(out.end(), issues_.begin(), issues_.end()); }

private:
	void add(const Command &c, int command, const char *why)
	{
		per_[size_t(command)] += 1;
		issues_.push_back(TaskIssue{command, c.position, c.action, why});
	}
	std::vector<double> per_;
	std::vector<TaskIssue> issues_;
};

// ---- the kinematic model ----

enum class Vert {
	Hold,  // approach target_depth_m at climb rate (DEPTH changes), else stay
	Climb, // up at climb rate, stopping at the surface (surge stops there too)
	Dive,  // down at climb rate
};

struct Segment {
	double duration_s = 0;
	double surge_m_s = 0; // signed: BACKWARD < 0
	double yaw_rad_s = 0; // > 0 turns right
	Vert vert = Vert::Hold;
	bool ends_at_surface = false; // its duration is the climb to 0: set depth 0 exactly at the end
};

double wrap_pi(double a)
{
	a = std::fmod(a + kPi, 2 * kPi);
	if (a < 0)
		a += 2 * kPi;
	return a - kPi;
}

} // namespace

const char *to_string(AssessorKind k) { return k == AssessorKind::Risk ? "risk" : "overhead"; }

std::unique_ptr<Assessor> assessor_total_distance() { return std::make_unique<TotalDistance>(); }
std::unique_ptr<Assessor> assessor_farthest_distance() { return std::make_unique<FarthestDistance>(); }
std::unique_ptr<Assessor> assessor_execution_time() { return std::make_unique<ExecutionTime>(); }
std::unique_ptr<Assessor> assessor_average_distance() { return std::make_unique<AverageDistance>(); }
std::unique_ptr<Assessor> assessor_max_depth() { return std::make_unique<MaxDepth>(); }
std::unique_ptr<Assessor> assessor_prerequisites() { return std::make_unique<Prerequisites>(); }

const AssessorReport *TaskCost::find(const std::string &name) const
{
	for (const AssessorReport &a : assessors)
		if (a.name == name)
			return &a;
	return nullptr;
}

struct TaskSimulator::Impl : RobotActions {
	TaskSimParams p;
	RoboChatParams rc;
	struct Plugin {
		std::unique_ptr<Assessor> a;
		AssessorParams params;
	};
	std::vector<Plugin> plugins;

	// One simulation's state.
	TaskState s;
	std::vector<Command> *commands = nullptr;
	int64_t last_depth_var = 0;
	uint64_t steps = 0;
	bool truncated = false;

	void reset(const TaskStart &start, size_t ncommands_hint)
	{
		s = TaskState{};
		s.depth_m = s.target_depth_m = p.start_depth_m;
		s.tuned = start.tuned;
		s.gps_fixed = start.gps_fixed && p.start_depth_m <= p.gps_lost_depth_m;
		last_depth_var = start.interpreter ? start.interpreter->get(Var::Depth) : rc.initial[int(Var::Depth)];
		steps = 0;
		truncated = false;
		for (Plugin &pl : plugins)
			pl.a->begin(s, ncommands_hint);
	}

	bool still(const Segment &g) const
	{
		if (g.yaw_rad_s != 0)
			return false;
		switch (g.vert) {
		case Vert::Hold: return g.surge_m_s == 0 && s.depth_m == s.target_depth_m;
		case Vert::Climb: return s.depth_m <= 0 || (g.surge_m_s == 0 && p.climb_rate_m_s == 0);
		case Vert::Dive: return g.surge_m_s == 0 && p.climb_rate_m_s == 0;
		}
		return false;
	}

	// One step of dt.  (c, sn) = cos, sin of the heading, kept by the caller; on an arc, (cd, sd) =
	// cos, sin of the step's turn yaw x dt, so the heading advances by a rotation, not sin/cos.
	void step(const Segment &g, double dt, double &c, double &sn, double cd, double sd, int command)
	{
		double v = g.surge_m_s;
		if (g.vert == Vert::Climb && s.depth_m <= 0)
			v = 0; // on the surface: UP is done
		if (g.yaw_rad_s == 0) {
			s.x_m += v * c * dt;
			s.y_m += v * sn * dt;
		} else {
			double c1 = c * cd - sn * sd, s1 = sn * cd + c * sd;
			double r = v / g.yaw_rad_s; // the chord of the arc, exactly
			s.x_m += r * (s1 - sn);
			s.y_m += r * (c - c1);
			s.heading_rad += g.yaw_rad_s * dt;
			c = c1;
			sn = s1;
		}
		double d0 = s.depth_m, dz_max = p.climb_rate_m_s * dt;
		switch (g.vert) {
		case Vert::Hold: s.depth_m += std::clamp(s.target_depth_m - s.depth_m, -dz_max, dz_max); break;
		case Vert::Climb: s.depth_m = std::max(0.0, s.depth_m - dz_max); break;
		case Vert::Dive: s.depth_m += dz_max; break;
		}
		double horiz = std::fabs(v) * dt, dz = s.depth_m - d0;
		s.step_m = dz == 0 ? horiz : std::sqrt(horiz * horiz + dz * dz); // a helix's length when both are constant
		s.range_prev_m = s.range_m;
		double rz = s.depth_m - p.start_depth_m;
		s.range_m = std::sqrt(s.x_m * s.x_m + s.y_m * s.y_m + rz * rz);
		s.t_s += dt;
		if (s.depth_m > p.gps_lost_depth_m)
			s.gps_fixed = false;
		steps++;
		for (Plugin &pl : plugins)
			pl.a->step(s, dt, command);
	}

	void integrate(const Segment &g0, int command)
	{
		Segment g = g0;
		double room = p.max_sim_s - s.t_s;
		if (g.duration_s > room) {
			truncated = true;
			g.duration_s = std::max(0.0, room);
			g.ends_at_surface = false;
		}
		if (!(g.duration_s > 0))
			return;
		double c = std::cos(s.heading_rad), sn = std::sin(s.heading_rad);
		double cd = std::cos(g.yaw_rad_s * p.dt_s), sd = std::sin(g.yaw_rad_s * p.dt_s);
		double left = g.duration_s;
		while (left > 0) {
			if (!still(g) && left > p.dt_s * (1 + 1e-9)) {
				step(g, p.dt_s, c, sn, cd, sd, command);
				left -= p.dt_s;
			} else { // nothing moves, or the last step: one step of what is left is exact
				step(g, left, c, sn, std::cos(g.yaw_rad_s * left), std::sin(g.yaw_rad_s * left), command);
				break;
			}
			if (left < 1e-9 * g.duration_s)
				break;
		}
		if (g.ends_at_surface)
			s.depth_m = 0;
	}

	Segment surfacing() const
	{
		Segment g;
		g.duration_s = p.climb_rate_m_s > 0 ? s.depth_m / p.climb_rate_m_s : 0;
		g.surge_m_s = p.climb_surge_m_s;
		g.vert = Vert::Climb;
		g.ends_at_surface = true;
		return g;
	}

	void command(const Command &c) override
	{
		int k = int(commands->size());
		commands->push_back(c);
		for (Plugin &pl : plugins)
			pl.a->command_begin(s, c, k);
		if (c.depth_m != last_depth_var) { // DEPTH changed: hold the new depth from now on
			s.target_depth_m = std::max<double>(0, double(c.depth_m));
			last_depth_var = c.depth_m;
		}
		double f = std::clamp(double(c.speed), 1.0, std::max(1.0, p.max_speed_factor));
		double v = p.surge_m_s * f, yaw = p.turn_rate_deg_s * kDeg;
		double d = std::max(0.0, c.duration_s);
		Segment g;
		g.duration_s = d;
		switch (c.action) {
		case Action::Forward: g.surge_m_s = v; integrate(g, k); break;
		case Action::Backward: g.surge_m_s = -v; integrate(g, k); break;
		case Action::TurnLeft:
		case Action::TurnRight:
			g.surge_m_s = p.turn_surge_m_s;
			g.yaw_rad_s = c.action == Action::TurnRight ? yaw : -yaw;
			integrate(g, k);
			break;
		case Action::Up:
		case Action::Down:
			g.surge_m_s = p.climb_surge_m_s;
			g.vert = c.action == Action::Up ? Vert::Climb : Vert::Dive;
			integrate(g, k);
			s.target_depth_m = s.depth_m;
			break;
		case Action::Hover:
		case Action::RecordVideo: integrate(g, k); break;
		case Action::Stop: g.duration_s = p.stop_s; integrate(g, k); break;
		case Action::Surface:
			integrate(surfacing(), k);
			s.target_depth_m = 0;
			break;
		case Action::FollowDiver:
			g.surge_m_s = s.tuned ? std::min(p.diver_speed_m_s, v) : p.lost_follow_m_s;
			integrate(g, k);
			break;
		case Action::TakePicture: g.duration_s = p.picture_s; integrate(g, k); break;
		case Action::NPicture:
			g.duration_s = p.picture_s * double(std::max<int64_t>(0, c.count));
			integrate(g, k);
			break;
		case Action::GaitSwim:
		case Action::GaitWalk: g.duration_s = p.gait_change_s; integrate(g, k); break;
		case Action::GpsFix:
			integrate(surfacing(), k);
			s.target_depth_m = 0;
			g.duration_s = p.gps_fix_s;
			integrate(g, k);
			if (!truncated)
				s.gps_fixed = true;
			break;
		case Action::GpsBearing: {
			integrate(surfacing(), k);
			s.target_depth_m = 0;
			double turn = wrap_pi(double(c.heading_deg) * kDeg - s.heading_rad);
			Segment t;
			t.duration_s = yaw > 0 ? std::fabs(turn) / yaw : 0;
			t.surge_m_s = p.turn_surge_m_s;
			t.yaw_rad_s = turn >= 0 ? yaw : -yaw;
			integrate(t, k);
			if (!truncated)
				s.heading_rad = wrap_pi(double(c.heading_deg) * kDeg); // exactly on the bearing
			g.duration_s = p.gps_bearing_s;
			g.surge_m_s = v;
			integrate(g, k);
			break;
		}
		case Action::TuneTracker:
			g.duration_s = p.tune_s;
			integrate(g, k);
			if (!truncated)
				s.tuned = true;
			break;
		case Action::SwimCircle:
			g.surge_m_s = v;
			g.yaw_rad_s = p.circle_radius_m > 0 ? v / p.circle_radius_m : 0;
			integrate(g, k);
			break;
		case Action::PowerCycle:
			g.duration_s = p.power_cycle_s;
			integrate(g, k);
			s.tuned = false;
			s.gps_fixed = false;
			break;
		}
		for (Plugin &pl : plugins)
			pl.a->command_end(s, c, k);
	}

	void finish(TaskCost &out)
	{
		for (Plugin &pl : plugins)
			pl.a->end(s);
		out.ok = true;
		out.steps = steps;
		out.truncated = truncated;
		out.over_limit = truncated;
		out.final_state = s;
		out.final_state.heading_rad = wrap_pi(s.heading_rad);
		size_t n = out.commands.size();
		out.per_command_cost.assign(n, 0.0);
		out.assessors.clear();
		out.issues.clear();
		for (Plugin &pl : plugins) {
			const Assessor &a = *pl.a;
			AssessorReport r;
			r.name = a.name();
			r.unit = a.unit();
			r.label = a.label();
			r.kind = a.kind();
			r.params = pl.params;
			r.value = a.value();
			r.baseline = a.baseline();
			double per_unit = pl.params.scale > 0 ? pl.params.weight / pl.params.scale : 0;
			r.cost = r.value * per_unit;
			r.over_limit = pl.params.limit >= 0 && r.value > pl.params.limit;
			r.per_command = a.contributions();
			r.per_command.resize(n, 0.0);
			for (size_t k = 0; k < n; k++)
				out.per_command_cost[k] += r.per_command[k] * per_unit;
			(r.kind == AssessorKind::Risk ? out.risk : out.overhead) += r.cost;
			out.over_limit = out.over_limit || r.over_limit;
			a.issues(out.issues);
			out.assessors.push_back(std::move(r));
		}
		std::stable_sort(out.issues.begin(), out.issues.end(),
				 [](const TaskIssue &a, const TaskIssue &b) { return a.command < b.command; });
		out.total = out.risk + out.overhead;
	}
};

TaskSimulator::TaskSimulator(const TaskSimParams &p, const CostParams &cost, const RoboChatParams &rc)
	: impl_(new Impl)
{
	impl_->p = p;
	impl_->rc = rc;
	add_assessor(assessor_total_distance(), cost.total_distance);
	add_assessor(assessor_farthest_distance(), cost.farthest_distance);
	add_assessor(assessor_execution_time(), cost.execution_time);
	add_assessor(assessor_average_distance(), cost.average_distance);
	add_assessor(assessor_max_depth(), cost.depth);
	add_assessor(assessor_prerequisites(), cost.prerequisites);
}

TaskSimulator::~TaskSimulator() = default;

void TaskSimulator::add_assessor(std::unique_ptr<Assessor> a, const AssessorParams &p)
{
	if (a)
		impl_->plugins.push_back(Impl::Plugin{std::move(a), p});
}

void TaskSimulator::clear_assessors() { impl_->plugins.clear(); }
size_t TaskSimulator::assessor_count() const { return impl_->plugins.size(); }
const TaskSimParams &TaskSimulator::params() const { return impl_->p; }

namespace {
// Commands are not known before the run; the assessors' vectors grow to this many and are cut to
// the real count at the end.  The interpreter's dry run bounds them: at most max_steps commands.
struct Counter : RobotActions {
	size_t n = 0;
	void command(const Command &) override { n++; }
};
} // namespace

bool TaskSimulator::simulate(const Program &prog, TaskCost &out, const TaskStart &start)
{
	out = TaskCost{};
	RoboChatInterpreter in = start.interpreter ? *start.interpreter : RoboChatInterpreter(impl_->rc);
	// First count the commands (the run is deterministic), so each assessor sizes its vectors once.
	Counter count;
	RoboChatInterpreter dry = in;
	if (!dry.run(prog, count, out.error)) {
		out.ok = false;
		return false;
	}
	impl_->commands = &out.commands;
	out.commands.reserve(count.n);
	impl_->reset(start, count.n);
	if (!in.run(prog, *impl_, out.error)) { // cannot fail where the dry run did not
		out.ok = false;
		return false;
	}
	impl_->finish(out);
	return true;
}

bool TaskSimulator::simulate_commands(const std::vector<Command> &commands, TaskCost &out, const TaskStart &start)
{
	out = TaskCost{};
	impl_->commands = &out.commands;
	out.commands.reserve(commands.size());
	impl_->reset(start, commands.size());
	for (const Command &c : commands)
		static_cast<RobotActions &>(*impl_).command(c);
	impl_->finish(out);
	return true;
}

std::string task_cost_describe(const TaskCost &c)
{
	char line[256];
	std::string s;
	if (!c.ok) {
		std::snprintf(line, sizeof line, "does not run: token %d (%s): %s\n", c.error.position,
			      c.error.token.c_str(), c.error.message.c_str());
		return line;
	}
	std::snprintf(line, sizeof line, "C = %.3f = risk %.3f + overhead %.3f; %zu commands, %llu steps%s\n", c.total,
		      c.risk, c.overhead, c.commands.size(), (unsigned long long)c.steps,
		      c.truncated ? ", TRUNCATED" : "");
	s += line;
	for (const AssessorReport &a : c.assessors) {
		char lim[32] = "none";
		if (a.params.limit >= 0)
			std::snprintf(lim, sizeof lim, "%.4g %s", a.params.limit, a.unit.c_str());
		std::snprintf(line, sizeof line, "  %-18s %-8s %9.2f %-6s cost %.3f  limit %s%s\n", a.name.c_str(),
			      to_string(a.kind), a.value, a.unit.c_str(), a.cost, lim, a.over_limit ? "  OVER" : "");
		s += line;
	}
	for (const TaskIssue &i : c.issues) {
		std::snprintf(line, sizeof line, "  issue at token %d: %s\n", i.position, i.why.c_str());
		s += line;
	}
	return s;
}

} // namespace db::vision
