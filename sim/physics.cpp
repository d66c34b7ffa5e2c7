// SPDX-License-Identifier: Apache-2.0
//
// The robot in the world on ODE: one rigid body (the hull) driven by forces we compute here, and
// six 1-DOF legs integrated alongside it with their motors.  No ODE collision geometry: the ground
// (World::ground_z) and the pool walls are penalty contacts computed here.
//
// Models and their limits:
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
//    over cells; out of the water (on the beach) it is 0 and so is every water force on the hull.
//    Limits: within a cell the centre of buoyancy does not move with the waterline; the flippers
//    and legs displace nothing; no waves, no surface suction.
//
//  * Wave-making damping at the surface: a hull that pierces the waterline radiates waves when it
//    heaves, pitches or rolls.  Modelled per cell as a linear force on the cell's vertical speed;
//    the total c = 2*zeta*sqrt(k*M) with k = rho*g*L*W the waterplane stiffness and M = m + Ma_z
//    gives the heave mode a damping ratio zeta.  A cell's share fades in over a few mm as the
//    waterline reaches its top or bottom.  Limits: no frequency dependence, no wave forces.
//
//  * Water velocity: World::flow(t, p) (current + surge).  Hull drag uses the velocity relative to
//    the flow at the centre of mass, each flipper the one relative to the flow at its hip.  An
//    accelerating flow (surge) also pushes the hull with the Froude-Krylov and added-mass force
//    (rho*V + Ma_i) * du/dt per body axis (du/dt by finite difference over the step), so that a
//    neutral body in a uniform oscillating flow moves with the water (Morison's equation, inertia
//    term; J. N. Newman, Marine Hydrodynamics, MIT Press 1977, sec. 4.13).
//
//  * Hull drag: quadratic per body axis on the relative velocity, F_i = -0.5*rho*Cd_i*A_i*|v_i|*v_i
//    with the box's frontal areas, at the centre of mass, times the submerged fraction.
//    Rotational damping tau_i = -c_i*w_i*|w_i| on body rates, also times the submerged fraction.
//    Limits: no lift, no cross-coupling, no skin-friction term, no air drag.
//
//  * Added mass and inertia (ODE has no added-mass matrix): the sum of every external force and
//    torque is taken into the body frame and each axis is scaled by m/(m + f*Ma_i) (torque by
//    I_i/(I_i + f*Ia_i)), f the submerged fraction, before ODE integrates it with the dry mass.
//    Exact for a free body with a diagonal added-mass matrix, neglecting the Munk moment and the
//    added-mass Coriolis terms.  Unconditionally stable, unlike an explicit -Ma*a feedback.
//
//  * Flipper hydrodynamics: quasi-steady flat plate, single point at the centre of pressure
//    (kCopFraction of the length along the bent paddle).  v is the point's velocity relative to
//    the water (hull motion, leg rotation, flow at the hip), split into v_d along the paddle and
//    v_n along its normal (the spanwise part is ignored: cross-flow principle); U^2 = v_d^2 + v_n^2
//    and the angle of attack a = atan(|v_n| / |v_d|).  Lift (perpendicular to the relative flow,
//    in the plate's plane of motion) and drag (along it) use the flat-plate form of Wang, Birch &
//    Dickinson, J. Exp. Biol. 207:449-460 (2004):
//        CL = CLmax * sin(2a),   CD = CD0 + (CD90 - CD0) * sin^2(a),
//    with CD90 = [flipper] drag_coefficient (Georgiades' 1.12), CLmax = lift_coefficient,
//    CD0 = skin_drag_coefficient.  In the paddle's own axes this is, with K = 0.5*rho*A,
//        F_n = -K * v_n * (2*CLmax*v_d^2 + CD*U^2) / U,   F_d = K * v_d * (2*CLmax*v_n^2 - CD*U^2) / U,
//    no trigonometry.  Thrust comes from the oscillation two ways: the lift of a paddle that
//    moves across the oncoming flow tilts forward (leading-edge suction, the Knoller-Betz effect),
//    and the paddle bends passively with its normal load, beta = clamp(flex*F_n, +-flex_max)
//    through a first-order lag, which tilts the normal force forward.  A paddle held still in a
//    flow only drags.  The gait's offset turns the mean thrust direction, which steers.  Limits:
//    no added mass of the paddle, no wake capture or other unsteady effects, no stall delay, no
//    shielding between flippers or by the hull; the bend rate does not add to the velocity.  Out
//    of the water the paddle is unloaded (a ramp over its width).
//
//  * Legs: a rotor about the body's lateral axis at each hip; angle 0 = flipper back, +pi/2 =
//    down.  Not an ODE joint: the leg's state is integrated here in kLegSubsteps with the hull's
//    state frozen over the step.  The drive is a PD position loop with velocity feed-forward,
//    integrated implicitly (so the stiff loop and the water's and ground's damping are stable),
//    clamped by the command's and the robot's torque limit, by the motor's voltage (below) and by
//    the drive's speed limit.  The leg's inertia is not fed back to the hull.  Torques in LegState
//    are in the leg angle's sense and are means over the step's substeps.
//
//  * Motor and gearbox, per leg (DC motor equations; a brushless motor with its commutation is
//    the same at this level): leg torque tau = eta*N*Kt*I, winding voltage V_m = R(T)*I +
//    Ke*N*w (Ke = Kt in SI units), |V_m| <= supply voltage.  So the torque a drive can give at leg
//    speed w lies in [(-V - Ke*N*w), (V - Ke*N*w)] * eta*N*Kt/R (the no-load speed V/(Ke*N) falls
//    with the battery), and in +-min(command limit, max_torque).  The gearbox efficiency is used
//    both ways (no separate back-driving efficiency).  Current = tau / (Kt*N*eta); the supply
//    current is max(0, V_m*I)/V (no regeneration) plus idle_current_a while enabled.  Heat: copper
//    loss I^2*R(T), R(T) = R25*(1 + 0.00393*(T - 25)), into a two-node thermal model winding ->
//    case -> ambient (the water's temperature; the case's resistance to it blends between water
//    and air with the hull's submerged fraction).  At max_winding_c the drive trips (faulted, no
//    torque); it is re-armed when the command is disabled while the winding is below
//    reset_winding_c.  Faults: Dead = no torque, faulted; Stuck = the leg is held still whatever
//    the torque (the loop saturates against it, and heats); Overheat = extra W into the winding
//    while the drive is not tripped.  Limits: no inductance, no iron or gearbox losses, no
//    cogging, no gearbox backlash or compliance, a single ambient temperature.
//
//  * Ground and walls: penalty contacts at the hull box's 8 corners (once per step) and at two
//    points of each flipper, mid-length and tip (every leg substep).  Normal force
//    max(0, k*depth - c*v_n) along the ground's normal (from World::ground_z, its slope by finite
//    difference under the hull); friction is an elastic-Coulomb (stick-slip) model: a tangential
//    spring-damper to an anchor laid down at touch-down, capped at mu*F_n, the anchor dragged along
//    while sliding, so a robot standing on a slope stays put (static friction) and a sliding one
//    feels mu*F_n.  mu = World::ground_friction.  Flipper contacts act on the hull and, by their
//    moment about the hip, on the leg, so legs pushing on the ground lift and walk the robot.  Pool
//    walls: frictionless penalty planes up to kWallTop_m.  Skipped when nothing can reach the
//    ground or a wall.  Limits: point contacts only (an edge or face resting is carried by its
//    corners), the flipper's bend ignores ground loads, no sinking into sand, no hull-leg contact.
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
// tunable: contact stiffness and damping per contact point, normal and tangential.  Four corners
// carry a 17 kg hull with 2 mm of sink, and its bounce (about 11 Hz, damping ratio ~0.5) is
// resolved by the 1 ms step (omega*dt = 0.07).
constexpr double kContactStiffness_n_m = 20000;
constexpr double kContactDamping_n_s_m = 300;
// tunable: penetration beyond which the contact force grows no more (bounds the force on a point
// that starts inside the ground).
constexpr double kContactMaxDepth_m = 0.05;
// tunable: pool walls stop contact points up to this height above the water (the deck).
constexpr double kWallTop_m = 0.5;
// Copper's temperature coefficient of resistance (at 20-25 C), 1/K.
constexpr double kCopperTempco_per_k = 0.00393;
constexpr double kResistanceRef_c = 25;

constexpr int kHullPoints = 8;
constexpr int kLegPoints = 2;
constexpr double kLegPointFraction[kLegPoints] = {0.5, 1.0}; // of the paddle's length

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

Vec3 flow_at(const World &w, double t_s, Vec3 p)
{
	const double pp[3] = {p.x, p.y, p.z};
	double u[3];
	w.flow(t_s, pp, u);
	return vec(u);
}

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

// A contact point's friction anchor on the ground (world); inactive while not touching.
struct Anchor {
	bool active = false;
	Vec3 p{0, 0, 0};
};

// The ground and walls near the robot this step.
struct Ground {
	const World *world = nullptr;
	bool near = false;  // anything within reach at all (else every contact is skipped)
	Vec3 normal{0, 0, 1}; // the ground's unit normal under the hull
	double mu = 0;
	bool walls = false; // pool walls, at x0 .. x1, y0 .. y1
	double x0 = 0, x1 = 0, y0 = 0, y1 = 0;
};

// Contact force (world) on a point at p moving at v (world).  *ground_touch: it touches the
// ground (friction anchored); *touch: the ground or a wall.
Vec3 contact_force(const Ground &g, Vec3 p, Vec3 v, Anchor &a, bool *ground_touch, bool *touch)
{
	constexpr double k = kContactStiffness_n_m, c = kContactDamping_n_s_m;
	Vec3 f{0, 0, 0};
	*ground_touch = false;
	// A point placed deep inside the ground (a bad start pose) is pushed out, not shot out.
	const double depth = std::min((g.world->ground_z(p.x, p.y) - p.z) * g.normal.z, kContactMaxDepth_m);
	if (depth > 0) {
		const Vec3 N = g.normal;
		const double vn = dot(v, N);
		const double fn = std::max(0.0, k * depth - c * vn);
		if (!a.active) {
			a.active = true;
			a.p = p;
		}
		Vec3 sl = p - a.p;
		sl = sl - dot(sl, N) * N;
		const Vec3 vt = v - vn * N;
		Vec3 ft = (-k) * sl - c * vt;
		const double ft_n = std::sqrt(dot(ft, ft)), lim = g.mu * fn;
		if (ft_n > lim) {
			ft = (lim / ft_n) * ft;
			a.p = p + (1.0 / k) * ft; // slide: the spring alone now carries the limit
		}
		f = fn * N + ft;
		*ground_touch = *touch = true;
	} else {
		a.active = false;
	}
	if (g.walls && p.z < kWallTop_m) {
		if (p.x < g.x0)
			f.x += std::max(0.0, k * (g.x0 - p.x) - c * v.x), *touch = true;
		if (p.x > g.x1)
			f.x -= std::max(0.0, k * (p.x - g.x1) + c * v.x), *touch = true;
		if (p.y < g.y0)
			f.y += std::max(0.0, k * (g.y0 - p.y) - c * v.y), *touch = true;
		if (p.y > g.y1)
			f.y -= std::max(0.0, k * (p.y - g.y1) + c * v.y), *touch = true;
	}
	return f;
}

struct Leg {
	double angle_rad = 0, velocity_rad_s = 0;
	double bend_rad = 0; // passive flex of the paddle, added to angle for its shape
	// averages over the last step's substeps: what the hull actually received
	double torque_n_m = 0, hydro_torque_n_m = 0, contact_torque_n_m = 0;
	Vec3 force_body_n{0, 0, 0};
	// motor
	double current_a = 0, supply_current_a = 0;
	double winding_c = 25, case_c = 25;
	double copper_loss_w = 0;
	bool tripped = false;
	DriveFault fault = DriveFault::None;
	double fault_value = 0;
	bool in_contact = false;
	Anchor anchors[kLegPoints];
};

// The hull's state over one step, frozen while the legs are substepped.
struct Frame {
	Vec3 pos, vel, omega_w, omega_b;
	const dReal *R;
};

} // namespace

struct Physics::Impl {
	Vec3 external_torque_b{0, 0, 0}; // a fault's torque on the hull, body frame
	db_robot robot;
	World world_desc;
	Water water;
	dWorldID world = nullptr;
	dBodyID body = nullptr;
	double t_s = 0;
	double supply_v = 0;
	double reach_m = 0; // farthest contact point from the centre of mass
	Leg legs[DB_LEGS];
	Anchor hull_anchors[kHullPoints];
	Vec3 accel_world{0, 0, 0};
	Forces forces{};

	// Buoyancy and surface damping of the hull cells, world frame, moments about the centre of
	// mass.  Returns the hull's submerged fraction.
	double hull(Vec3 pos, const dReal *R, Vec3 vel_rel_w, Vec3 omega_w, Vec3 *buoy, Vec3 *buoy_moment,
		    Vec3 *damp, Vec3 *damp_moment) const;
	Ground ground_near(Vec3 pos) const;
	// Integrate leg i over dt_s with the hull's state frozen; returns the mean hydrodynamic and
	// contact forces on the hull and their moment about the centre of mass, body frame.
	void step_leg(unsigned i, double dt_s, const LegCommand &cmd, const Frame &fr, Vec3 v_rel_body,
		      const Ground &g, double frac, Vec3 *hydro_body, Vec3 *contact_body, Vec3 *moment_body);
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

Ground Physics::Impl::ground_near(Vec3 pos) const
{
	const World &w = world_desc;
	Ground g;
	g.world = &w;
	g.mu = w.ground_friction;
	const double r = reach_m;
	// The highest ground within reach: ground_z is piecewise linear and monotone in x (pool,
	// beach) or flat, so the centre and the corners of the square around the hull bound it.
	double zmax = w.ground_z(pos.x, pos.y);
	zmax = std::max(zmax, w.ground_z(pos.x - r, pos.y - r));
	zmax = std::max(zmax, w.ground_z(pos.x + r, pos.y - r));
	zmax = std::max(zmax, w.ground_z(pos.x - r, pos.y + r));
	zmax = std::max(zmax, w.ground_z(pos.x + r, pos.y + r));
	bool near = pos.z - r < zmax + 0.01;
	if (w.kind == WorldKind::Pool) {
		g.x0 = w.pool_start_x_m;
		g.x1 = w.pool_start_x_m + w.pool_length_m;
		g.y0 = -0.5 * w.pool_width_m;
		g.y1 = 0.5 * w.pool_width_m;
		g.walls = pos.x - r < g.x0 || pos.x + r > g.x1 || pos.y - r < g.y0 || pos.y + r > g.y1;
		near = near || g.walls;
	}
	g.near = near;
	if (near) {
		constexpr double e = 0.05; // finite-difference half step for the slope, m
		const double gx = (w.ground_z(pos.x + e, pos.y) - w.ground_z(pos.x - e, pos.y)) / (2 * e);
		const double gy = (w.ground_z(pos.x, pos.y + e) - w.ground_z(pos.x, pos.y - e)) / (2 * e);
		const double inv = 1.0 / std::sqrt(1 + gx * gx + gy * gy);
		g.normal = {-gx * inv, -gy * inv, inv};
	}
	return g;
}

void Physics::Impl::step_leg(unsigned i, double dt_s, const LegCommand &cmd, const Frame &fr,
			     Vec3 v_rel_body, const Ground &g, double frac, Vec3 *hydro_body,
			     Vec3 *contact_body, Vec3 *moment_body)
{
	Leg &leg = legs[i];
	const db_robot &rb = robot;
	const double h = dt_s / kLegSubsteps;
	const double len = rb.flipper_length_m;
	const double r_m = kCopFraction * len;
	const double kq = 0.5 * water.density_kg_m3 * len * rb.flipper_width_m;
	const double cl = rb.flipper_lift_coefficient, cd0 = rb.flipper_skin_drag_coefficient;
	const double cd90 = rb.flipper_drag_coefficient;
	const double J = rb.leg_inertia_kg_m2;
	const double kp = rb.motor_kp_n_m_rad, kd = rb.motor_kd_n_m_s_rad;
	const double torque_max = std::max(0.0, std::min(cmd.torque_limit_n_m, rb.motor_max_torque_n_m));
	const double speed_max = rb.motor_max_speed_rad_s;
	const double flex_max = rb.flipper_flex_max_rad;
	const double flex_alpha = h / (kFlexTau_s + h); // implicit first-order lag
	const Vec3 hip = vec(rb.hip_m[i]);

	// Motor: leg torque per amp, the winding's resistance at its temperature, and the voltage
	// bound tau in [-a - b*w, a - b*w] (stall torque a, back-EMF damping b, both at the leg).
	const double N = rb.motor_gear_ratio, kt = rb.motor_torque_constant_n_m_a;
	const double tau_per_a = rb.motor_gearbox_efficiency * N * kt;
	const double r_ohm = rb.motor_winding_resistance_ohm *
			     std::max(0.1, 1 + kCopperTempco_per_k * (leg.winding_c - kResistanceRef_c));
	const double a_v = tau_per_a * supply_v / r_ohm;
	const double b_v = tau_per_a * kt * N / r_ohm;

	// A tripped drive is re-armed by a disable once the winding has cooled.
	if (leg.tripped && !cmd.enabled && leg.winding_c < rb.motor_reset_winding_c)
		leg.tripped = false;
	const bool dead = leg.fault == DriveFault::Dead;
	const bool stuck = leg.fault == DriveFault::Stuck;
	const bool powered = cmd.enabled && !dead && !leg.tripped;

	Vec3 fh_sum{0, 0, 0}, fc_sum{0, 0, 0}, m_sum{0, 0, 0};
	double tm_sum = 0, th_sum = 0, tc_sum = 0, i_sum = 0, i2_sum = 0, p_sum = 0;
	bool touched = false;
	for (int s = 0; s < kLegSubsteps; s++) {
		const double th_eff = leg.angle_rad + leg.bend_rad;
		const double cth = std::cos(th_eff), sth = std::sin(th_eff);
		const Vec3 d{-cth, 0, -sth};
		const Vec3 n{sth, 0, -cth}; // = dd/dtheta
		const Vec3 cop = hip + r_m * d;

		// Water.  Out of water the paddle is unloaded; a ramp over its width keeps it continuous.
		double fn = 0, fd = 0, dfn_dvn = 0;
		const double cop_z = fr.pos.z + to_world(fr.R, cop).z;
		const double wet = clamp(0.5 - cop_z / rb.flipper_width_m, 0.0, 1.0);
		if (wet > 0) {
			const Vec3 v = v_rel_body + cross(fr.omega_b, cop) + (leg.velocity_rad_s * r_m) * n;
			const double vd = dot(v, d), vn = dot(v, n);
			const double u2 = vd * vd + vn * vn;
			if (u2 > 1e-18) {
				const double u = std::sqrt(u2);
				const double cd_u2 = cd0 * u2 + (cd90 - cd0) * vn * vn; // CD * U^2
				const double gn = 2 * cl * vd * vd + cd_u2;
				const double kw = kq * wet;
				fn = -kw * vn * gn / u;
				fd = kw * vd * (2 * cl * vn * vn - cd_u2) / u;
				// d(fn)/d(vn) <= 0, taken implicitly so that the water never destabilises the leg.
				dfn_dvn = -kw * (gn * vd * vd / u2 + 2 * cd90 * vn * vn) / u;
			}
		}
		const Vec3 f = fd * d + fn * n;
		// Generalised force on the leg angle: the cop moves by r*n per radian.
		const double tau_h = r_m * fn;
		double dtau_dv = r_m * r_m * dfn_dvn;

		// Ground and walls at the paddle's middle and tip.
		double tau_c = 0;
		if (g.near) {
			for (int k = 0; k < kLegPoints; k++) {
				const double rho = kLegPointFraction[k] * len;
				const Vec3 p_b = hip + rho * d;
				const Vec3 p_rel_w = to_world(fr.R, p_b);
				const Vec3 v_w = fr.vel + cross(fr.omega_w, p_rel_w) +
						 to_world(fr.R, (leg.velocity_rad_s * rho) * n);
				bool on_ground = false;
				const Vec3 fc_w = contact_force(g, fr.pos + p_rel_w, v_w, leg.anchors[k],
								&on_ground, &touched);
				if (fc_w.x == 0 && fc_w.y == 0 && fc_w.z == 0)
					continue;
				const Vec3 fc = to_body(fr.R, fc_w);
				tau_c += rho * dot(fc, n);
				dtau_dv -= kContactDamping_n_s_m * rho * rho;
				fc_sum = fc_sum + fc;
				m_sum = m_sum + cross(p_b, fc);
			}
		} else {
			leg.anchors[0].active = leg.anchors[1].active = false;
		}
		const double tau_ext = tau_h + tau_c;

		const double v0 = leg.velocity_rad_s;
		double v1, tau_m = 0;
		if (powered && stuck) {
			// The position loop pushes against the jam with the leg at rest.
			v1 = 0;
			tau_m = kp * (cmd.angle_rad - leg.angle_rad) + kd * cmd.velocity_ff_rad_s;
			tau_m = clamp(tau_m, std::max(-torque_max, -a_v), std::min(torque_max, a_v));
		} else if (powered) {
			// Implicit in the PD: J(v1 - v0)/h = kp(c - th - h v1) + kd(vff - v1) + tau_ext + D(v1 - v0)
			v1 = (J * v0 + h * (kp * (cmd.angle_rad - leg.angle_rad) + kd * cmd.velocity_ff_rad_s +
					    tau_ext - dtau_dv * v0)) /
			     (J + h * kd + h * h * kp - h * dtau_dv);
			tau_m = kp * (cmd.angle_rad - leg.angle_rad - h * v1) + kd * (cmd.velocity_ff_rad_s - v1);
			// Saturation: the current limit (a constant torque) or the supply voltage (a torque
			// falling with the speed, also implicit), whichever binds.
			const double hi = std::min(torque_max, a_v - b_v * v1);
			const double lo = std::max(-torque_max, -a_v - b_v * v1);
			if (tau_m > hi || tau_m < lo) {
				const bool up = tau_m > hi;
				const double a_lim = up ? a_v : -a_v;
				const double t_lim = up ? torque_max : -torque_max;
				if (up ? (torque_max <= a_v - b_v * v1) : (-torque_max >= -a_v - b_v * v1)) {
					tau_m = t_lim;
					v1 = (J * v0 + h * (tau_m + tau_ext - dtau_dv * v0)) / (J - h * dtau_dv);
				} else {
					v1 = (J * v0 + h * (a_lim + tau_ext - dtau_dv * v0)) / (J + h * b_v - h * dtau_dv);
					tau_m = clamp(a_lim - b_v * v1, -torque_max, torque_max);
				}
			}
			v1 = clamp(v1, -speed_max, speed_max);
		} else {
			v1 = stuck ? 0.0 : (J * v0 + h * (tau_ext - dtau_dv * v0)) / (J - h * dtau_dv);
		}
		leg.velocity_rad_s = v1;
		leg.angle_rad += h * v1;
		// The paddle bends the way its load pushes it (fn > 0 pushes toward increasing angle).
		const double bend_target = clamp(rb.flipper_flex_rad_per_n * fn, -flex_max, flex_max);
		leg.bend_rad += flex_alpha * (bend_target - leg.bend_rad);

		const double current = tau_m / tau_per_a;
		const double v_m = current * r_ohm + kt * N * v1;
		fh_sum = fh_sum + f;
		m_sum = m_sum + cross(cop, f);
		tm_sum += tau_m;
		th_sum += tau_h;
		tc_sum += tau_c;
		i_sum += current;
		i2_sum += current * current;
		p_sum += std::max(0.0, v_m * current);
	}
	const double inv = 1.0 / kLegSubsteps;
	leg.force_body_n = inv * fh_sum;
	leg.torque_n_m = inv * tm_sum;
	leg.hydro_torque_n_m = inv * th_sum;
	leg.contact_torque_n_m = inv * tc_sum;
	leg.current_a = inv * i_sum;
	leg.supply_current_a =
		(supply_v > 0 ? inv * p_sum / supply_v : 0.0) + (cmd.enabled && !dead ? rb.motor_idle_current_a : 0.0);
	leg.in_contact = touched;
	*hydro_body = inv * fh_sum;
	*contact_body = inv * fc_sum;
	*moment_body = inv * m_sum;

	// Heat: winding -> case -> ambient (water's temperature; the case cools faster in water).
	leg.copper_loss_w = inv * i2_sum * r_ohm;
	const double heat_w = leg.copper_loss_w +
			      (leg.fault == DriveFault::Overheat && !leg.tripped ? leg.fault_value : 0.0);
	const double q_wc = (leg.winding_c - leg.case_c) / rb.motor_winding_case_k_w;
	const double g_ca = frac / rb.motor_case_water_k_w + (1 - frac) / rb.motor_case_air_k_w;
	const double q_ca = (leg.case_c - water.temperature_c) * g_ca;
	leg.winding_c += dt_s * (heat_w - q_wc) / rb.motor_winding_heat_j_k;
	leg.case_c += dt_s * (q_wc - q_ca) / rb.motor_case_heat_j_k;
	if (leg.winding_c >= rb.motor_max_winding_c)
		leg.tripped = true;
}

Physics::Physics(const db_robot &robot, const World &world) : impl_(std::make_unique<Impl>())
{
	ode_init_once();
	Impl &s = *impl_;
	s.robot = robot;
	s.world_desc = world;
	s.water = world.water;
	s.supply_v = robot.motor_supply_voltage_v;
	const double hx = 0.5 * robot.size_m[0], hy = 0.5 * robot.size_m[1], hz = 0.5 * robot.size_m[2];
	s.reach_m = std::sqrt(hx * hx + hy * hy + hz * hz);
	for (unsigned i = 0; i < DB_LEGS; i++) {
		const Vec3 hip = vec(robot.hip_m[i]);
		s.reach_m = std::max(s.reach_m, std::sqrt(dot(hip, hip)) + robot.flipper_length_m);
	}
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
	for (Leg &l : s.legs) {
		l = Leg{};
		l.winding_c = l.case_c = s.water.temperature_c;
	}
	for (Anchor &a : s.hull_anchors)
		a = Anchor{};
	s.t_s = 0;
	s.accel_world = {0, 0, 0};
	s.forces = Forces{};
	Vec3 f, m, g, h;
	s.forces.submerged_fraction =
		s.hull(vec(pos_m), dBodyGetRotation(s.body), Vec3{0, 0, 0}, Vec3{0, 0, 0}, &f, &m, &g, &h);
}

void Physics::set_leg_angle(unsigned i, double angle_rad)
{
	if (i >= DB_LEGS)
		return;
	Leg &l = impl_->legs[i];
	l.angle_rad = angle_rad;
	l.velocity_rad_s = 0;
	l.bend_rad = 0;
	l.anchors[0] = l.anchors[1] = Anchor{};
}

void Physics::step(double dt_s, const LegCommand cmd[DB_LEGS])
{
	Impl &s = *impl_;
	const db_robot &rb = s.robot;
	const Water &w = s.water;
	const World &wd = s.world_desc;
	Frame fr;
	fr.R = dBodyGetRotation(s.body);
	fr.pos = vec(dBodyGetPosition(s.body));
	fr.vel = vec(dBodyGetLinearVel(s.body));
	fr.omega_w = vec(dBodyGetAngularVel(s.body));
	fr.omega_b = to_body(fr.R, fr.omega_w);
	const dReal *R = fr.R;
	const Vec3 pos = fr.pos, vel0 = fr.vel;

	// The water at the centre of mass, and its acceleration over the step (surge).
	const Vec3 u_c = flow_at(wd, s.t_s, pos);
	const Vec3 du_c = (1.0 / dt_s) * (flow_at(wd, s.t_s + dt_s, pos) - u_c);
	const Vec3 v_rel_w = vel0 - u_c;
	const Vec3 v_rel_b = to_body(R, v_rel_w);

	const Vec3 gravity_w{0, 0, -rb.mass_kg * w.gravity_m_s2};
	Vec3 buoy_w, buoy_m_w, wave_w, wave_m_w;
	const double frac = s.hull(pos, R, v_rel_w, fr.omega_w, &buoy_w, &buoy_m_w, &wave_w, &wave_m_w);

	const double L = rb.size_m[0], W = rb.size_m[1], H = rb.size_m[2];
	const double area[3] = {W * H, L * H, L * W};
	const double vb[3] = {v_rel_b.x, v_rel_b.y, v_rel_b.z};
	const double wb[3] = {fr.omega_b.x, fr.omega_b.y, fr.omega_b.z};
	const Vec3 du_b = to_body(R, du_c);
	const double dub[3] = {du_b.x, du_b.y, du_b.z};
	const double displaced_kg = rb.buoyancy_ratio * rb.mass_kg;
	double drag_b[3], ang_drag_b[3], flow_in_b[3];
	for (int i = 0; i < 3; i++) {
		drag_b[i] = -0.5 * w.density_kg_m3 * rb.drag_coefficient[i] * area[i] * std::fabs(vb[i]) *
			    vb[i] * frac;
		ang_drag_b[i] = -rb.angular_drag_n_m_s2[i] * std::fabs(wb[i]) * wb[i] * frac;
		flow_in_b[i] = frac * (displaced_kg + rb.added_mass_kg[i]) * dub[i];
	}
	const Vec3 drag_w = to_world(R, vec(drag_b)) + wave_w;
	const Vec3 flow_in_w = to_world(R, vec(flow_in_b));

	// Ground and walls on the hull's corners.
	const Ground g = s.ground_near(pos);
	Vec3 hull_c_w{0, 0, 0}, hull_c_m_w{0, 0, 0};
	for (int k = 0; k < kHullPoints; k++) {
		if (!g.near) {
			s.hull_anchors[k].active = false;
			continue;
		}
		const Vec3 c_b{(k & 1 ? 0.5 : -0.5) * L, (k & 2 ? 0.5 : -0.5) * W, (k & 4 ? 0.5 : -0.5) * H};
		const Vec3 c_w = to_world(R, c_b);
		bool on_ground = false, touch = false;
		const Vec3 f = contact_force(g, pos + c_w, vel0 + cross(fr.omega_w, c_w), s.hull_anchors[k],
					     &on_ground, &touch);
		hull_c_w = hull_c_w + f;
		hull_c_m_w = hull_c_m_w + cross(c_w, f);
	}

	Vec3 flip_f_b{0, 0, 0}, leg_c_b{0, 0, 0}, leg_m_b{0, 0, 0};
	for (unsigned i = 0; i < DB_LEGS; i++) {
		// The flipper sees the flow at its hip (matters at the surface and in a surge).
		const Vec3 hip_w = pos + to_world(R, vec(rb.hip_m[i]));
		const Vec3 v_leg_b = to_body(R, vel0 - flow_at(wd, s.t_s, hip_w));
		Vec3 fh, fc, m;
		s.step_leg(i, dt_s, cmd[i], fr, v_leg_b, g, frac, &fh, &fc, &m);
		flip_f_b = flip_f_b + fh;
		leg_c_b = leg_c_b + fc;
		leg_m_b = leg_m_b + m;
	}
	const Vec3 flip_w = to_world(R, flip_f_b);
	const Vec3 contact_w = hull_c_w + to_world(R, leg_c_b);

	const Vec3 force_w = gravity_w + buoy_w + drag_w + flip_w + contact_w + flow_in_w;
	const Vec3 torque_w =
		buoy_m_w + wave_m_w + hull_c_m_w + to_world(R, vec(ang_drag_b) + leg_m_b + s.external_torque_b);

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
	put(contact_w, s.forces.contact_n);
	put(flow_in_w, s.forces.flow_inertia_n);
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
	out.current_a = l.current_a;
	out.supply_current_a = l.supply_current_a;
	out.temperature_c = l.winding_c;
	out.case_temperature_c = l.case_c;
	out.copper_loss_w = l.copper_loss_w;
	out.faulted = l.tripped || l.fault == DriveFault::Dead;
	out.in_contact = l.in_contact;
	out.contact_torque_n_m = l.contact_torque_n_m;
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

void Physics::set_drive_fault(unsigned i, DriveFault f, double value)
{
	if (i >= DB_LEGS)
		return;
	Leg &l = impl_->legs[i];
	l.fault = f;
	l.fault_value = f == DriveFault::Overheat ? std::max(0.0, value) : 0.0;
}

void Physics::set_supply_voltage(double v) { impl_->supply_v = std::max(0.0, v); }

const World &Physics::world() const { return impl_->world_desc; }

void Physics::set_external_torque(const double torque_body_n_m[3])
{
	impl_->external_torque_b = vec(torque_body_n_m);
}

} // namespace db::sim
