/* SPDX-License-Identifier: Apache-2.0 */
#include "db_robot.h"

#include <errno.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "db_config.h"

struct robot_file {
	struct db_robot r;
	char order[64];
	double hip_x_m[DB_LEGS], hip_y_m[DB_LEGS], hip_z_m[DB_LEGS];
};

#define OFF(f) offsetof(struct robot_file, f)
#define D(sec, key, field, lo, hi, help) {sec, key, DB_CONFIG_DOUBLE, OFF(field), 0, lo, hi, NULL, help}
#define V(sec, key, field, n, lo, hi, help) {sec, key, DB_CONFIG_DOUBLES, OFF(field), n, lo, hi, NULL, help}

static const struct db_config_key keys[] = {
	{"robot", "name", DB_CONFIG_STRING, OFF(r.name), sizeof((struct db_robot *)0)->name, 0, 0, NULL, "text"},
	D("body", "mass_kg", r.mass_kg, 1, 200, "kg"),
	V("body", "size_m", r.size_m, 3, 0.01, 5, "length width height, m"),
	V("body", "inertia_kg_m2", r.inertia_kg_m2, 3, 1e-4, 100, "Ixx Iyy Izz, kg*m^2"),
	D("body", "buoyancy_ratio", r.buoyancy_ratio, 0.5, 2, "buoyant force / weight"),
	V("body", "cob_m", r.cob_m, 3, -1, 1, "x y z from the centre of mass, m"),
	V("body", "added_mass_kg", r.added_mass_kg, 3, 0, 500, "surge sway heave, kg"),
	V("body", "added_inertia_kg_m2", r.added_inertia_kg_m2, 3, 0, 100, "roll pitch yaw, kg*m^2"),
	V("body", "drag_coefficient", r.drag_coefficient, 3, 0, 10, "Cd along x y z"),
	V("body", "angular_drag_n_m_s2", r.angular_drag_n_m_s2, 3, 0, 100, "N*m/(rad/s)^2 about x y z"),
	D("flipper", "length_m", r.flipper_length_m, 0.01, 1, "m"),
	D("flipper", "width_m", r.flipper_width_m, 0.01, 1, "m"),
	D("flipper", "drag_coefficient", r.flipper_drag_coefficient, 0, 5, "Cd of the paddle broadside"),
	D("flipper", "lift_coefficient", r.flipper_lift_coefficient, 0, 5, "peak CL of the paddle (45 deg)"),
	D("flipper", "skin_drag_coefficient", r.flipper_skin_drag_coefficient, 0, 1, "Cd of the paddle edge-on"),
	D("flipper", "flex_rad_per_n", r.flipper_flex_rad_per_n, 0, 1, "rad of bend per N of normal load"),
	D("flipper", "flex_max_rad", r.flipper_flex_max_rad, 0, 1.5, "rad"),
	{"legs", "order", DB_CONFIG_STRING, OFF(order), sizeof((struct robot_file *)0)->order, 0, 0, NULL,
	 "must be: FL ML HL FR MR HR"},
	V("legs", "hip_x_m", hip_x_m, DB_LEGS, -2, 2, "one per leg, m"),
	V("legs", "hip_y_m", hip_y_m, DB_LEGS, -2, 2, "one per leg, m"),
	V("legs", "hip_z_m", hip_z_m, DB_LEGS, -2, 2, "one per leg, m"),
	{"legs", "can_node_id", DB_CONFIG_INTS, OFF(r.can_node_id), DB_LEGS, 1, 127, NULL,
	 "CANopen node id per leg, 1..127"},
	D("motor", "max_speed_rad_s", r.motor_max_speed_rad_s, 0.1, 200, "leg speed limit, rad/s"),
	D("motor", "max_torque_n_m", r.motor_max_torque_n_m, 0.01, 500, "leg torque limit, N*m"),
	D("motor", "kp_n_m_rad", r.motor_kp_n_m_rad, 0, 1e4, "drive position gain, N*m/rad"),
	D("motor", "kd_n_m_s_rad", r.motor_kd_n_m_s_rad, 0, 1e3, "drive damping, N*m*s/rad"),
	D("motor", "leg_inertia_kg_m2", r.leg_inertia_kg_m2, 1e-6, 10, "about the hip, kg*m^2"),
	D("motor", "gear_ratio", r.motor_gear_ratio, 1, 1e4, "motor turns per leg turn"),
	D("motor", "torque_constant_n_m_a", r.motor_torque_constant_n_m_a, 1e-4, 10, "Kt, N*m/A (motor side)"),
	D("motor", "winding_resistance_ohm", r.motor_winding_resistance_ohm, 1e-3, 100, "ohm at 25 C"),
	D("motor", "gearbox_efficiency", r.motor_gearbox_efficiency, 0.05, 1, "0..1"),
	D("motor", "idle_current_a", r.motor_idle_current_a, 0, 10, "A per enabled drive"),
	D("motor", "supply_voltage_v", r.motor_supply_voltage_v, 1, 100, "V, nominal"),
	D("motor", "winding_case_k_w", r.motor_winding_case_k_w, 1e-3, 100, "K/W"),
	D("motor", "winding_heat_j_k", r.motor_winding_heat_j_k, 0.01, 1e4, "J/K"),
	D("motor", "case_heat_j_k", r.motor_case_heat_j_k, 0.1, 1e5, "J/K"),
	D("motor", "case_water_k_w", r.motor_case_water_k_w, 1e-3, 100, "K/W"),
	D("motor", "case_air_k_w", r.motor_case_air_k_w, 1e-3, 1000, "K/W"),
	D("motor", "max_winding_c", r.motor_max_winding_c, 30, 300, "trip temperature, C"),
	D("motor", "reset_winding_c", r.motor_reset_winding_c, 0, 300, "re-enable below, C"),
	D("sensors", "imu_rate_hz", r.imu_rate_hz, 1, 1000, "Hz"),
	D("sensors", "imu_gyro_noise_rad_s", r.imu_gyro_noise_rad_s, 0, 1, "1-sigma, rad/s"),
	D("sensors", "imu_accel_noise_m_s2", r.imu_accel_noise_m_s2, 0, 10, "1-sigma, m/s^2"),
	D("sensors", "depth_rate_hz", r.depth_rate_hz, 1, 1000, "Hz"),
	D("sensors", "depth_noise_pa", r.depth_noise_pa, 0, 1e4, "1-sigma, Pa"),
	V("sensors", "depth_sensor_m", r.depth_sensor_m, 3, -2, 2, "pressure port x y z, m"),
};

static const char *const leg_names[DB_LEGS] = {"FL", "ML", "HL", "FR", "MR", "HR"};

const char *db_leg_name(unsigned leg)
{
	return leg < DB_LEGS ? leg_names[leg] : "?";
}

int db_leg_side(unsigned leg)
{
	return leg < 3 ? 1 : -1;
}

int db_robot_load(const char *path, struct db_robot *robot, char *err)
{
	struct robot_file f;
	memset(&f, 0, sizeof f);
	int rc = db_config_load(path, keys, sizeof keys / sizeof keys[0], &f, err);
	if (rc)
		return rc;
	if (strcmp(f.order, "FL ML HL FR MR HR")) {
		snprintf(err, DB_ROBOT_ERR_LEN,
			 "%s: [legs] order: '%s' is not supported (must be 'FL ML HL FR MR HR': every "
			 "per-leg list in this file is given in that order)",
			 path, f.order);
		return -EINVAL;
	}
	for (unsigned i = 0; i < DB_LEGS; i++) {
		f.r.hip_m[i][0] = f.hip_x_m[i];
		f.r.hip_m[i][1] = f.hip_y_m[i];
		f.r.hip_m[i][2] = f.hip_z_m[i];
		for (unsigned j = 0; j < i; j++) {
			if (f.r.can_node_id[i] == f.r.can_node_id[j]) {
				snprintf(err, DB_ROBOT_ERR_LEN,
					 "%s: [legs] can_node_id: legs %s and %s share node id %d (each "
					 "drive needs its own)",
					 path, leg_names[j], leg_names[i], f.r.can_node_id[i]);
				return -EINVAL;
			}
		}
	}
	if (!(f.r.motor_reset_winding_c < f.r.motor_max_winding_c)) {
		snprintf(err, DB_ROBOT_ERR_LEN,
			 "%s: [motor] reset_winding_c: %g C must be below max_winding_c (%g C), or a "
			 "tripped drive could never be re-enabled",
			 path, f.r.motor_reset_winding_c, f.r.motor_max_winding_c);
		return -EINVAL;
	}
	*robot = f.r;
	return 0;
}
