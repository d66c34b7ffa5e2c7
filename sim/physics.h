// SPDX-License-Identifier: Apache-2.0
//
// Rigid-body physics of the six-flipper robot in water, on ODE (double precision).
//
// World frame: x forward (north at start), y left, z up; the water surface is z = 0, so depth is
// -z.  Body frame: x forward, y left, z up, origin at the centre of mass (db_robot.h).  Leg angle:
// rotation about body y, 0 = flipper pointing back (-x), +pi/2 = pointing down (-z), pi = forward.
//
// Deterministic: the same robot, water and command sequence give bit-identical states (no
// threads, no clocks, no unseeded randomness).
#ifndef DB_SIM_PHYSICS_H
#define DB_SIM_PHYSICS_H

#include <memory>

#include "db_robot.h"
#include "world.h"

namespace db::sim {

// What a leg drive is told each step (CiA 402 cyclic synchronous position).
struct LegCommand {
	bool enabled = false;          // false: power stage off, the leg is free (water only)
	double angle_rad = 0;
	double velocity_ff_rad_s = 0;
	double torque_limit_n_m = 1e9; // also clamped to the robot's max torque
};

struct LegState {
	double angle_rad = 0;
	double velocity_rad_s = 0;
	double torque_n_m = 0;         // motor torque applied this step (+ toward increasing angle)
	double hydro_torque_n_m = 0;   // water load on the flipper about the hip (same sign convention)
	double force_body_n[3] = {0, 0, 0}; // hydrodynamic force of this flipper on the body, body frame
	// motor and gearbox model
	double current_a = 0;          // motor winding current (sign of the torque), A
	double supply_current_a = 0;   // drawn from the battery (>= 0, regeneration not returned), A
	double temperature_c = 25;     // winding temperature
	bool faulted = false;          // the drive tripped (over-temperature) or is dead
	bool in_contact = false;       // the flipper touches the ground this step
	// added: ground load on the flipper about the hip (sign as torque_n_m), and the case temperature
	double contact_torque_n_m = 0;
	double case_temperature_c = 25;
	double copper_loss_w = 0;      // I^2 R(T) in the winding over the last step (no fault heat), W
};

// Faults a drive can be given (scripted by the scenario, sim/faults.h).
enum class DriveFault {
	None,
	Dead,     // no torque, no answer: the power stage is gone (the leg is limp)
	Stuck,    // the gearbox is jammed: the leg holds its angle whatever the torque
	Overheat, // extra heat of `value` W into the winding until the drive trips
};

struct BodyState {
	double pos_m[3];          // world, centre of mass
	double quat_wxyz[4];      // body -> world rotation
	double vel_m_s[3];        // world, centre of mass
	double omega_body_rad_s[3];
	double accel_m_s2[3];     // world, of the centre of mass, over the last step
};

struct Forces {                // world frame, of the last step
	double gravity_n[3];
	double buoyancy_n[3];
	double body_drag_n[3];
	double flipper_n[3];       // sum over the six flippers (water only)
	double submerged_fraction; // 0 .. 1
	double contact_n[3];       // ground and walls on the hull and the flippers
	double flow_inertia_n[3];  // Froude-Krylov and added-mass force of the accelerating water (surge)
};

class Physics {
public:
	Physics(const db_robot &robot, const World &world);
	~Physics();
	Physics(const Physics &) = delete;
	Physics &operator=(const Physics &) = delete;

	// Place the robot at rest at pos_m (world) with heading yaw_rad, legs at angle 0.  Drive
	// temperatures return to the water's, trips and faults are cleared.
	void reset(const double pos_m[3], double yaw_rad);
	// As reset, with a full attitude (body -> world, w x y z; normalised here): tests, scenarios.
	void reset_pose(const double pos_m[3], const double quat_wxyz[4]);
	// Set leg i's angle (at rest) after a reset: a robot placed standing on its legs.
	void set_leg_angle(unsigned i, double angle_rad);
	// Advance by dt_s (the lockstep tick, 1 ms) with these leg commands.
	void step(double dt_s, const LegCommand cmd[DB_LEGS]);

	BodyState body() const;
	LegState leg(unsigned i) const;
	Forces forces() const;
	// Accelerometer's specific force at the centre of mass, body frame (x fwd, y left, z up):
	// (a - g) rotated into the body; +9.81 on z at rest, level.
	void specific_force_body(double out[3]) const;
	double time_s() const;
	// Diagnostic: leg i's passive paddle bend (rad, same sense as the leg angle); 0 out of range.
	double leg_bend_rad(unsigned i) const;

	// Give leg i's drive a fault from now on (DriveFault::None clears it); value: Overheat's W.
	void set_drive_fault(unsigned i, DriveFault f, double value = 0);
	// The supply voltage the drives see (the battery's terminal voltage): limits their speed
	// through the back-EMF.  Until called: the robot's motor_supply_voltage_v.  Clamped to >= 0.
	void set_supply_voltage(double v);
	// An external torque on the hull, body frame (N*m), until changed: a fault that rolls the
	// robot over (a line caught on it, a wave); zero removes it.
	void set_external_torque(const double torque_body_n_m[3]);
	const World &world() const;

private:
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

} // namespace db::sim
#endif
