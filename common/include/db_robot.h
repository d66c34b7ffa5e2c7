/* SPDX-License-Identifier: Apache-2.0 */
/*
 * The robot description (config/aqua.ini): the numbers the control stack and the simulator share.
 *
 * Frames: body x forward, y left, z up, origin at the centre of mass.  Legs are numbered in the
 * order FL, ML, HL, FR, MR, HR (front/middle/hind, left/right).  A leg angle is a rotation about
 * the body's lateral axis: 0 = the flipper points straight back, +pi/2 = straight down, pi =
 * forward (Independent Robotics' aquacore convention for the swim command
 * angle = amplitude * cos(2*pi*f*t + phase) + offset).
 */
#ifndef DB_ROBOT_H
#define DB_ROBOT_H

#include <stdbool.h>

#ifdef __cplusplus
extern "C" {
#endif

#define DB_LEGS 6

enum db_leg { DB_LEG_FL, DB_LEG_ML, DB_LEG_HL, DB_LEG_FR, DB_LEG_MR, DB_LEG_HR };

struct db_robot {
	char name[32];
	/* body */
	double mass_kg;
	double size_m[3];              /* length, width, height of the hull box */
	double inertia_kg_m2[3];       /* principal moments about x, y, z */
	double buoyancy_ratio;         /* buoyant force / weight, fully submerged */
	double cob_m[3];               /* centre of buoyancy relative to the centre of mass */
	double added_mass_kg[3];       /* surge, sway, heave */
	double added_inertia_kg_m2[3]; /* roll, pitch, yaw */
	double drag_coefficient[3];    /* quadratic drag Cd along x, y, z */
	double angular_drag_n_m_s2[3]; /* quadratic rotational damping about x, y, z, N*m per (rad/s)^2 */
	/* flippers */
	double flipper_length_m;
	double flipper_width_m;
	/* quasi-steady flat plate: CL = lift*sin(2a), CD = skin + (drag - skin)*sin^2(a), a the angle
	 * of attack of the paddle (sim/physics.cpp) */
	double flipper_drag_coefficient;      /* CD broadside (a = 90 deg) */
	double flipper_lift_coefficient;      /* CL peak (a = 45 deg) */
	double flipper_skin_drag_coefficient; /* CD edge-on (a = 0) */
	double flipper_flex_rad_per_n; /* passive bend of the flexible paddle per newton of normal load */
	double flipper_flex_max_rad;
	double hip_m[DB_LEGS][3];      /* hip axis positions in the body frame */
	/* motors and gearboxes (at the leg) */
	double motor_max_speed_rad_s;
	double motor_max_torque_n_m;
	double motor_kp_n_m_rad;       /* drive's internal position loop */
	double motor_kd_n_m_s_rad;
	double leg_inertia_kg_m2;      /* leg + flipper + reflected rotor inertia about the hip */
	/* the motor behind each drive: DC (brushless, commutated) motor, gearbox, two-node thermal model */
	double motor_gear_ratio;              /* motor turns per leg turn */
	double motor_torque_constant_n_m_a;   /* Kt = back-EMF constant Ke, V*s/rad, motor side */
	double motor_winding_resistance_ohm;  /* phase-to-phase terminal resistance at 25 C */
	double motor_gearbox_efficiency;      /* 0..1, leg torque = eta * N * motor torque */
	double motor_idle_current_a;          /* drawn by an enabled drive at no load */
	double motor_supply_voltage_v;        /* nominal supply (full battery) until told otherwise */
	double motor_winding_case_k_w;        /* thermal resistance winding -> case, K/W */
	double motor_winding_heat_j_k;        /* heat capacity of the winding, J/K */
	double motor_case_heat_j_k;           /* of the case, gearbox and mount, J/K */
	double motor_case_water_k_w;          /* case -> ambient with the hull under water, K/W */
	double motor_case_air_k_w;            /* case -> ambient with the hull in air, K/W */
	double motor_max_winding_c;           /* the drive trips at this winding temperature */
	double motor_reset_winding_c;         /* ... and may be re-enabled below this one */
	int can_node_id[DB_LEGS];
	/* sensors */
	double imu_rate_hz;
	double imu_gyro_noise_rad_s;
	double imu_accel_noise_m_s2;
	double depth_rate_hz;
	double depth_noise_pa;
	double depth_sensor_m[3];      /* pressure port position in the body frame */
};

/* Error text buffer size for db_robot_load. */
#define DB_ROBOT_ERR_LEN 512

/*
 * Load and validate a robot description.  Returns 0, -ENOENT (cannot open) or -EINVAL; err
 * (DB_ROBOT_ERR_LEN bytes) then says file, line, key and what is expected.
 */
int db_robot_load(const char *path, struct db_robot *robot, char *err);

/* "FL" ... "HR"; "?" for an index out of range. */
const char *db_leg_name(unsigned leg);

/* +1 for the left legs (FL, ML, HL), -1 for the right. */
int db_leg_side(unsigned leg);

#ifdef __cplusplus
}
#endif
#endif
