// SPDX-License-Identifier: Apache-2.0
//
// The robot in open water on ODE: one rigid body (the hull) driven by forces we compute here, and
// six 1-DOF legs integrated alongside it.  There is no collision geometry: no floor, no walls.
//
// Models and their limits (issue 2: "buoyancy, drag, a simple per-flipper thrust"):
//
//  * Weight: m*g at the centre of mass.  ODE's own gravity is off for the body, because every
//    force we apply goes through the added-mass scaling below, and weight must be scaled with the
//    rest (added mass is inertia, not weight).
//
//  * Buoyancy: ratio*m*g when fully submerged, upward.  The hull box is split into a grid of
//    vertical cells (kHullCellsX x kHullCellsY); each cell carries its share of the buoyancy times
//    its own submerged fraction, (0 - zmin) / (zmax - zmin) clamped to [0, 1] over the world z of
//    the cell's corners, at its centre offset by cob_m.  Fully submerged, the shares sum to
//    ratio*m*g at cob_m exactly, so a cob above the centre of mass rights the robot.  At the
//    surface, the deeper cells carry more, which gives the waterplane's (metacentric) righting
//    moment that a single point at cob_m would miss.  The hull's submerged fraction is the mean
//    over cells.  Exact for a level box; for a tilted one an approximation that is continuous in
//    position and attitude.  Limits: within a cell the centre of buoyancy does not move with the
//    waterline; the flippers and legs displace nothing; no waves, no surface suction.
//
//  * Wave-making damping at the surface: a hull that pierces the waterline radiates waves when it
//    heaves, pitches or rolls, which damps its bobbing far more than the quadratic drag does at
//    small amplitude (that one vanishes with the speed, and left alone a floating hull bobs for
//    minutes).  Modelled per cell as a linear force on the cell's vertical speed; the total
//    c = 2*zeta*sqrt(k*M) with k = rho*g*L*W the waterplane stiffness and M = m + Ma_z gives the
//    heave mode a damping ratio zeta (and pitch and roll about the same).  A cell's share fades in
//    over a few mm as the waterline reaches its top or bottom, so the force stays continuous.
//    Limits: no frequency dependence, no wave forces, no radiated wave field.
//
//  * Hull drag: quadratic per body axis on the velocity relative to the water,
//    F_i = -0.5*rho*Cd_i*A_i*|v_i|*v_i with the box's frontal areas, at the centre of mass, times
//    the submerged fraction.  Rotational damping tau_i = -c_i*w_i*|w_i| on body rates, also times
//    the submerged fraction.  Limits: no lift, no cross-coupling, no linear (skin friction) term.
//
//  * Added mass and inertia (ODE has no added-mass matrix): the sum of every external force and
//    torque is taken into the body frame and each axis is scaled by m/(m + f*Ma_i) (torque by
//    I_i/(I_i + f*Ia_i)), f the submerged fraction, before ODE integrates it with the dry mass.
//    For a free body with a diagonal added-mass matrix this is exact for the translational and
//    rotational accelerations, neglecting the Munk moment and the added-mass Coriolis terms (and
//    ODE's gyroscopic term uses the dry inertia only).  It is unconditionally stable, unlike an
//    explicit -Ma*a fed back from the previous step (unstable whenever Ma > m).
//
//  * Legs: a rotor about the body's lateral axis at each hip; angle 0 = flipper back, +pi/2 =
//    down (so positive angle is a rotation about body -y).  Not an ODE joint: the leg's own state
//    is integrated here with substeps.  The drive is a PD position loop with velocity feed-forward,
//    clamped in torque and speed; a disabled drive gives no torque.  The PD (and the water's
//    damping of the leg) is integrated implicitly, so the stiff drive (kp/J = 40000 /s^2) is
//    stable at any step; the setpoint is held over the step.  The leg's inertia is not fed back to
//    the hull (its reaction, J*theta_ddot, is small next to the water's load).  Torques in
//    LegState are in the leg angle's sense (+ drives the angle up, toward down): the hydro torque
//    is r*F_n = -(r*d x F)_y in body axes.  Both are means over the step's substeps.
//
//  * Flipper: a quasi-steady flat plate, normal force only, at the centre of pressure 0.6*L along
//    the paddle: F = -0.5*rho*Cd*A*(v.n)|v.n| * n with v the centre of pressure's velocity relative
//    to the water.  The paddle bends passively in the direction of its load, beta =
//    clamp(flex*F_n, +-flex_max) (F_n the force along n), which tilts n: that tilt is the only
//    source of thrust, so a rigid paddle oscillating symmetrically gives zero mean thrust, as it
//    should.  The bend follows its static value through a first-order lag (a stand-in for the
//    paddle's own bending dynamics, and what keeps the load <-> bend loop stable).  Limits: no
//    lift, no added mass of the paddle, no unsteady wake effects, no shielding between flippers or
//    by the hull; the bend rate does not add to the paddle's velocity.
//
// Everything is deterministic: fixed substep counts, no threads, no randomness.
#include "physics.h"

#include <ode/ode.h>

#include <algorithm>
#include <cmath>

namespace db::sim {
namespace {

// tunable: leg substeps per physics step (1 ms -> 0.1 ms).  The PD part is integrated
// implicitly, so this is for accuracy of the load <-> bend <-> leg coupling, not stability.
constexpr int kLegSubsteps = 10;
// tunable: centre of pressure along the paddle, fraction of its length from the hip.
constexpr double kCopFraction = 0.6;
// tunable: time constant of the paddle's bend following its load; a flexible flipper's first
// bending mode is tens of Hz, so a few ms, well under the 2 Hz gait period.
constexpr double kFlexTau_s = 0.005;
// tunable: hull cells for buoyancy and surface damping, along x and y.  4 x 4 gives the
// waterplane's pitch and roll stiffness to within about 6 % of the continuous box.
constexpr int kHullCellsX = 4, kHullCellsY = 4;
// tunable: damping ratio of the heave mode at the surface from wave radiation; a flat, barge-like
// hull heaving near its natural frequency radiates about this much (order of magnitude).
constexpr double kSurfaceHeaveZeta = 0.2;
// tunable: height over which a cell's surface damping fades in as the waterline nears its top or
// bottom (keeps the force continuous).
constexpr double kSurfaceFade_m = 0.005;

struct Vec3 {
	double x, y, z;
};

Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
Vec3 operator*(double s, Vec3 a) { return {s * a.x, s * a.y, s * a.z}; }
double dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
Vec3 cross(Vec3 a, Vec3 b)
{
	return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
Vec3 vec(const double *p) { return {p[0], p[1], p[2]}; }
void put(Vec3 v, double *out)
{
	out[0] = v.x;
	out[1] = v.y;
	out[2] = v.z;
}

// ODE's dMatrix3 is row-major 3x4: world = R * body.
Vec3 to_world(const dReal *R, Vec3 b)
{
	return {R[0] * b.x + R[1] * b.y + R[2] * b.z, R[4] * b.x + R[5] * b.y + R[6] * b.z,
		R[8] * b.x + R[9] * b.y + R[10] * b.z};
}
Vec3 to_body(const dReal *R, Vec3 w)
{
	return {R[0] * w.x + R[4] * w.y + R[8] * w.z, R[1] * w.x + R[5] * w.y + R[9] * w.z,
		R[2] * w.x + R[6] * w.y + R[10] * w.z};
}

double clamp(double v, double lo, double hi) { return std::min(std::max(v, lo), hi); }

// ODE's global state: once per process, and never dCloseODE (other Physics objects may live on;
// the process exit reclaims it).  A function-local static is initialised thread-safely.
void ode_init_once()
{
	static const bool done = [] {
		dInitODE2(0);
		return true;
	}();
	(void)done;
}

struct Leg {
	double angle_rad = 0, velocity_rad_s = 0;
	double bend_rad = 0; // passive flex of the paddle, added to angle for its shape
	// averages over the last step's substeps: what the hull actually received
	double torque_n_m = 0, hydro_torque_n_m = 0;
	Vec3 force_body_n{0, 0, 0};
};

} // namespace

struct Physics::Impl {
	db_robot robot;
	World world_desc;
	Water water;
	dWorldID world = nullptr;
	dBodyID body = nullptr;
	double t_s = 0;
	Leg legs[DB_LEGS];
	Vec3 accel_world{0, 0, 0};
	Forces forces{};

	// Buoyancy and surface damping of the hull cells, world frame, moments about the centre of
	// mass.  Returns the hull's submerged fraction.
	double hull(Vec3 pos, const dReal *R, Vec3 vel_rel_w, Vec3 omega_w, Vec3 *buoy, Vec3 *buoy_moment,
		    Vec3 *damp, Vec3 *damp_moment) const;
	// Integrate leg i over dt_s with the hull's state frozen; returns the mean hydrodynamic
	// force on the hull and its moment about the centre of mass, body frame.
	void step_leg(unsigned i, double dt_s, const LegCommand &cmd, Vec3 pos, const dReal *R,
		      Vec3 v_rel_body, Vec3 omega_body, Vec3 *force_body, Vec3 *moment_body);
};

double Physics::Impl::hull(Vec3 pos, const dReal *R, Vec3 vel_rel_w, Vec3 omega_w, Vec3 *buoy,
			   Vec3 *buoy_moment, Vec3 *damp, Vec3 *damp_moment) const
{
	constexpr int n = kHullCellsX * kHullCellsY;
	const double L = robot.size_m[0], W = robot.size_m[1], H = robot.size_m[2];
	const double dx = L / kHullCellsX, dy = W / kHullCellsY;
	// Half the vertical extent of one cell in the world: its corners are at +-dx/2, +-dy/2, +-H/2.
	const double e = 0.5 * (std::fabs(R[8]) * dx + std::fabs(R[9]) * dy + std::fabs(R[10]) * H);
	const double cell_buoy_n = robot.buoyancy_ratio * robot.mass_kg * water.gravity_m_s2 / n;
	const double k_wp = water.density_kg_m3 * water.gravity_m_s2 * L * W;
	const double cell_damp_n_s_m =
		2.0 * kSurfaceHeaveZeta * std::sqrt(k_wp * (robot.mass_kg + robot.added_mass_kg[2])) / n;
	const Vec3 cob = vec(robot.cob_m);

	double frac_sum = 0;
	Vec3 fb{0, 0, 0}, mb{0, 0, 0}, fd{0, 0, 0}, md{0, 0, 0};
	for (int i = 0; i < kHullCellsX; i++) {
		for (int j = 0; j < kHullCellsY; j++) {
			const Vec3 c{(i + 0.5) * dx - 0.5 * L, (j + 0.5) * dy - 0.5 * W, 0};
			const Vec3 c_w = to_world(R, c);
			const double zc = pos.z + c_w.z;
			const double frac = clamp(0.5 - zc / (2.0 * e), 0.0, 1.0);
			frac_sum += frac;
			const Vec3 f{0, 0, cell_buoy_n * frac};
			fb = fb + f;
			mb = mb + cross(to_world(R, c + cob), f);
			const double wet = clamp((zc + e) / kSurfaceFade_m, 0.0, 1.0) *
					   clamp((e - zc) / kSurfaceFade_m, 0.0, 1.0);
			if (wet > 0) {
				const double vz = vel_rel_w.z + cross(omega_w, c_w).z;
				const Vec3 g{0, 0, -cell_damp_n_s_m * wet * vz};
				fd = fd + g;
				md = md + cross(c_w, g);
			}
		}
	}
	*buoy = fb;
	*buoy_moment = mb;
	*damp = fd;
	*damp_moment = md;
	return frac_sum / n;
}

void Physics::Impl::step_leg(unsigned i, double dt_s, const LegCommand &cmd, Vec3 pos,
			     const dReal *R, Vec3 v_rel_body, Vec3 omega_body, Vec3 *force_body,
			     Vec3 *moment_body)
{
	Leg &leg = legs[i];
	const double h = dt_s / kLegSubsteps;
	const double r_m = kCopFraction * robot.flipper_length_m;
	const double k = 0.5 * water.density_kg_m3 * robot.flipper_drag_coefficient *
			 robot.flipper_length_m * robot.flipper_width_m;
	const double J = robot.leg_inertia_kg_m2;
	const double kp = robot.motor_kp_n_m_rad, kd = robot.motor_kd_n_m_s_rad;
	const double torque_max = std::max(0.0, std::min(cmd.torque_limit_n_m, robot.motor_max_torque_n_m));
	const double speed_max = robot.motor_max_speed_rad_s;
	const double flex_max = robot.flipper_flex_max_rad;
	const double flex_alpha = h / (kFlexTau_s + h); // implicit first-order lag
	const Vec3 hip = vec(robot.hip_m[i]);

	Vec3 f_sum{0, 0, 0}, m_sum{0, 0, 0};
	double tm_sum = 0, th_sum = 0;
	for (int s = 0; s < kLegSubsteps; s++) {
		const double th_eff = leg.angle_rad + leg.bend_rad;
		const Vec3 d{-std::cos(th_eff), 0, -std::sin(th_eff)};
		const Vec3 n{std::sin(th_eff), 0, -std::cos(th_eff)}; // = dd/dtheta
		const Vec3 cop = hip + r_m * d;
		// Out of water the paddle is unloaded; a ramp over the paddle's width keeps it continuous.
		const double cop_z = pos.z + to_world(R, cop).z;
		const double wet = clamp(0.5 - cop_z / robot.flipper_width_m, 0.0, 1.0);
		const Vec3 v = v_rel_body + cross(omega_body, cop) + (leg.velocity_rad_s * r_m) * n;
		const double vn = dot(v, n);
		const double fn = -k * wet * vn * std::fabs(vn); // force along n
		const Vec3 f = fn * n;
		// Generalised force on the leg angle: the cop moves by r*n per radian.
		const double tau_h = r_m * fn;
		// d(tau_h)/d(theta_dot) <= 0: taken implicitly so that water damping never destabilises.
		const double dtau_dv = -2.0 * k * wet * r_m * r_m * std::fabs(vn);

		const double v0 = leg.velocity_rad_s;
		double v1, tau_m = 0;
		if (cmd.enabled) {
			// Implicit in the PD: J(v1 - v0)/h = kp(c - th - h v1) + kd(vff - v1) + tau_h + D(v1 - v0)
			v1 = (J * v0 + h * (kp * (cmd.angle_rad - leg.angle_rad) + kd * cmd.velocity_ff_rad_s +
					    tau_h - dtau_dv * v0)) /
			     (J + h * kd + h * h * kp - h * dtau_dv);
			tau_m = kp * (cmd.angle_rad - leg.angle_rad - h * v1) + kd * (cmd.velocity_ff_rad_s - v1);
			if (std::fabs(tau_m) > torque_max) {
				tau_m = clamp(tau_m, -torque_max, torque_max);
				v1 = (J * v0 + h * (tau_m + tau_h - dtau_dv * v0)) / (J - h * dtau_dv);
			}
			v1 = clamp(v1, -speed_max, speed_max);
		} else {
			v1 = (J * v0 + h * (tau_h - dtau_dv * v0)) / (J - h * dtau_dv);
		}
		leg.velocity_rad_s = v1;
		leg.angle_rad += h * v1;
		// The paddle bends the way its load pushes it (fn > 0 pushes toward increasing angle).
		const double bend_target = clamp(robot.flipper_flex_rad_per_n * fn, -flex_max, flex_max);
		leg.bend_rad += flex_alpha * (bend_target - leg.bend_rad);

		f_sum = f_sum + f;
		m_sum = m_sum + cross(cop, f);
		tm_sum += tau_m;
		th_sum += tau_h;
	}
	const double inv = 1.0 / kLegSubsteps;
	leg.force_body_n = inv * f_sum;
	leg.torque_n_m = inv * tm_sum;
	leg.hydro_torque_n_m = inv * th_sum;
	*force_body = inv * f_sum;
	*moment_body = inv * m_sum;
}

Physics::Physics(const db_robot &robot, const World &world) : impl_(std::make_unique<Impl>())
{
	ode_init_once();
	Impl &s = *impl_;
	s.robot = robot;
	s.world_desc = world;
	s.water = world.water;
	s.world = dWorldCreate();
	dWorldSetGravity(s.world, 0, 0, 0);
	s.body = dBodyCreate(s.world);
	dMass mass;
	dMassSetZero(&mass);
	dMassSetParameters(&mass, robot.mass_kg, 0, 0, 0, robot.inertia_kg_m2[0], robot.inertia_kg_m2[1],
			   robot.inertia_kg_m2[2], 0, 0, 0);
	dBodySetMass(s.body, &mass);
	dBodySetGravityMode(s.body, 0);
	const double origin[3] = {0, 0, 0};
	reset(origin, 0);
}

Physics::~Physics()
{
	dBodyDestroy(impl_->body);
	dWorldDestroy(impl_->world);
}

void Physics::reset(const double pos_m[3], double yaw_rad)
{
	const double q[4] = {std::cos(0.5 * yaw_rad), 0, 0, std::sin(0.5 * yaw_rad)};
	reset_pose(pos_m, q);
}

void Physics::reset_pose(const double pos_m[3], const double quat_wxyz[4])
{
	Impl &s = *impl_;
	const double qn = std::sqrt(quat_wxyz[0] * quat_wxyz[0] + quat_wxyz[1] * quat_wxyz[1] +
				    quat_wxyz[2] * quat_wxyz[2] + quat_wxyz[3] * quat_wxyz[3]);
	dQuaternion q = {quat_wxyz[0] / qn, quat_wxyz[1] / qn, quat_wxyz[2] / qn, quat_wxyz[3] / qn};
	dBodySetPosition(s.body, pos_m[0], pos_m[1], pos_m[2]);
	dBodySetQuaternion(s.body, q);
	dBodySetLinearVel(s.body, 0, 0, 0);
	dBodySetAngularVel(s.body, 0, 0, 0);
	dBodySetForce(s.body, 0, 0, 0);
	dBodySetTorque(s.body, 0, 0, 0);
	for (Leg &l : s.legs)
		l = Leg{};
	s.t_s = 0;
	s.accel_world = {0, 0, 0};
	s.forces = Forces{};
	Vec3 f, m, g, h;
	s.forces.submerged_fraction =
		s.hull(vec(pos_m), dBodyGetRotation(s.body), Vec3{0, 0, 0}, Vec3{0, 0, 0}, &f, &m, &g, &h);
}

void Physics::step(double dt_s, const LegCommand cmd[DB_LEGS])
{
	Impl &s = *impl_;
	const db_robot &rb = s.robot;
	const Water &w = s.water;
	const dReal *R = dBodyGetRotation(s.body);
	const Vec3 pos = vec(dBodyGetPosition(s.body));
	const Vec3 vel0 = vec(dBodyGetLinearVel(s.body));
	const Vec3 omega_w = vec(dBodyGetAngularVel(s.body));
	const Vec3 omega_b = to_body(R, omega_w);
	const Vec3 v_rel_w = vel0 - vec(w.current_m_s);
	const Vec3 v_rel_b = to_body(R, v_rel_w);

	const Vec3 gravity_w{0, 0, -rb.mass_kg * w.gravity_m_s2};
	Vec3 buoy_w, buoy_m_w, wave_w, wave_m_w;
	const double frac = s.hull(pos, R, v_rel_w, omega_w, &buoy_w, &buoy_m_w, &wave_w, &wave_m_w);

	const double L = rb.size_m[0], W = rb.size_m[1], H = rb.size_m[2];
	const double area[3] = {W * H, L * H, L * W};
	const double vb[3] = {v_rel_b.x, v_rel_b.y, v_rel_b.z};
	const double wb[3] = {omega_b.x, omega_b.y, omega_b.z};
	double drag_b[3], ang_drag_b[3];
	for (int i = 0; i < 3; i++) {
		drag_b[i] = -0.5 * w.density_kg_m3 * rb.drag_coefficient[i] * area[i] * std::fabs(vb[i]) *
			    vb[i] * frac;
		ang_drag_b[i] = -rb.angular_drag_n_m_s2[i] * std::fabs(wb[i]) * wb[i] * frac;
	}
	const Vec3 drag_w = to_world(R, vec(drag_b)) + wave_w;

	Vec3 flip_f_b{0, 0, 0}, flip_m_b{0, 0, 0};
	for (unsigned i = 0; i < DB_LEGS; i++) {
		Vec3 f, m;
		s.step_leg(i, dt_s, cmd[i], pos, R, v_rel_b, omega_b, &f, &m);
		flip_f_b = flip_f_b + f;
		flip_m_b = flip_m_b + m;
	}
	const Vec3 flip_w = to_world(R, flip_f_b);

	const Vec3 force_w = gravity_w + buoy_w + drag_w + flip_w;
	const Vec3 torque_w = buoy_m_w + wave_m_w + to_world(R, vec(ang_drag_b) + flip_m_b);

	// Added mass: scale each body axis so that ODE's dry-mass integration gives F/(m + Ma).
	Vec3 fb = to_body(R, force_w), tb = to_body(R, torque_w);
	fb.x *= rb.mass_kg / (rb.mass_kg + frac * rb.added_mass_kg[0]);
	fb.y *= rb.mass_kg / (rb.mass_kg + frac * rb.added_mass_kg[1]);
	fb.z *= rb.mass_kg / (rb.mass_kg + frac * rb.added_mass_kg[2]);
	tb.x *= rb.inertia_kg_m2[0] / (rb.inertia_kg_m2[0] + frac * rb.added_inertia_kg_m2[0]);
	tb.y *= rb.inertia_kg_m2[1] / (rb.inertia_kg_m2[1] + frac * rb.added_inertia_kg_m2[1]);
	tb.z *= rb.inertia_kg_m2[2] / (rb.inertia_kg_m2[2] + frac * rb.added_inertia_kg_m2[2]);
	const Vec3 fw = to_world(R, fb), tw = to_world(R, tb);
	dBodyAddForce(s.body, fw.x, fw.y, fw.z);
	dBodyAddTorque(s.body, tw.x, tw.y, tw.z);

	dWorldStep(s.world, dt_s); // R now points at the new rotation: not used below

	const Vec3 vel1 = vec(dBodyGetLinearVel(s.body));
	s.accel_world = (1.0 / dt_s) * (vel1 - vel0);
	put(gravity_w, s.forces.gravity_n);
	put(buoy_w, s.forces.buoyancy_n);
	put(drag_w, s.forces.body_drag_n);
	put(flip_w, s.forces.flipper_n);
	s.forces.submerged_fraction = frac;
	s.t_s += dt_s;
}

BodyState Physics::body() const
{
	const Impl &s = *impl_;
	BodyState b;
	const dReal *p = dBodyGetPosition(s.body);
	const dReal *q = dBodyGetQuaternion(s.body);
	const dReal *v = dBodyGetLinearVel(s.body);
	for (int i = 0; i < 3; i++) {
		b.pos_m[i] = p[i];
		b.vel_m_s[i] = v[i];
	}
	for (int i = 0; i < 4; i++)
		b.quat_wxyz[i] = q[i];
	put(to_body(dBodyGetRotation(s.body), vec(dBodyGetAngularVel(s.body))), b.omega_body_rad_s);
	put(s.accel_world, b.accel_m_s2);
	return b;
}

LegState Physics::leg(unsigned i) const
{
	LegState out;
	if (i >= DB_LEGS)
		return out;
	const Leg &l = impl_->legs[i];
	out.angle_rad = l.angle_rad;
	out.velocity_rad_s = l.velocity_rad_s;
	out.torque_n_m = l.torque_n_m;
	out.hydro_torque_n_m = l.hydro_torque_n_m;
	put(l.force_body_n, out.force_body_n);
	return out;
}

Forces Physics::forces() const { return impl_->forces; }

void Physics::specific_force_body(double out[3]) const
{
	const Impl &s = *impl_;
	const Vec3 g_w{0, 0, -s.water.gravity_m_s2};
	put(to_body(dBodyGetRotation(s.body), s.accel_world - g_w), out);
}

double Physics::time_s() const { return impl_->t_s; }

double Physics::leg_bend_rad(unsigned i) const
{
	return i < DB_LEGS ? impl_->legs[i].bend_rad : 0.0;
}

// Interim: the drive faults and the supply voltage are accepted and not yet modelled.
void Physics::set_drive_fault(unsigned, DriveFault, double) {}
void Physics::set_supply_voltage(double) {}
const World &Physics::world() const { return impl_->world_desc; }

} // namespace db::sim
