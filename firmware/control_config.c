/* SPDX-License-Identifier: Apache-2.0 */
#include "control_config.h"

#include <errno.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>

#include "db_config.h"

#define OFF(f) offsetof(struct control_config, f)
#define SZ(f) sizeof(((struct control_config *)0)->f)
#define D(sec, key, field, lo, hi, def, help) {sec, key, DB_CONFIG_DOUBLE, OFF(field), 0, lo, hi, def, help}

static const struct db_config_key keys[] = {
	{"hal", "backend", DB_CONFIG_STRING, OFF(backend), SZ(backend), 0, 0, "sim", "sim | fake | host (fake devices, real clock, UDP link) | linux (the robot's devices)"},
	{"hal", "hardware_file", DB_CONFIG_STRING, OFF(hardware_file), SZ(hardware_file), 0, 0, "config/hardware.ini",
	 "linux backend: the devices to open (relative to the working directory)"},
	{"hal", "sim_socket", DB_CONFIG_STRING, OFF(sim_socket), SZ(sim_socket), 0, 0,
	 "/tmp/divebuddy-sim.sock", "path of the simulator's lockstep socket"},
	D("loop", "rate_hz", rate_hz, 100, 1000, "1000", "control loop rate, Hz"),
	{"loop", "priority", DB_CONFIG_INT, OFF(rt_priority), 0, 0, 99, "80",
	 "SCHED_FIFO priority 1..99; 0 = normal scheduling"},
	{"loop", "cpu", DB_CONFIG_INT, OFF(rt_cpu), 0, -1, 1023, "-1", "CPU to pin the loop to; -1 = any"},
	{"loop", "lock_memory", DB_CONFIG_BOOL, OFF(lock_memory), 0, 0, 0, "true",
	 "mlockall(MCL_CURRENT | MCL_FUTURE) and a prefaulted stack"},
	{"loop", "overrun_limit", DB_CONFIG_INT, OFF(overrun_limit), 0, 1, 100000, "50",
	 "missed periods within overrun_window_s that trigger the overrun failsafe"},
	D("loop", "overrun_window_s", overrun_window_s, 0.1, 60, "1", "s"),
	D("loop", "autopilot_hz", autopilot_hz, 10, 1000, "100",
	  "depth and attitude hold rate, Hz (the IMU's; gait and legs run every tick)"),
	{"link", "key_file", DB_CONFIG_STRING, OFF(key_file), SZ(key_file), 0, 0, "",
	 "MAVLink signing key (divebuddy-keygen); empty needs allow_unsigned"},
	{"link", "allow_unsigned", DB_CONFIG_BOOL, OFF(allow_unsigned), 0, 0, 0, "false",
	 "development only: accept unsigned MAVLink"},
	D("link", "command_timeout_s", command_timeout_s, 0.05, 10, "0.5", "s"),
	D("water", "density_kg_m3", water_density_kg_m3, 900, 1100, "997", "fresh 997, sea 1025"),
	D("water", "surface_pressure_pa", surface_pressure_pa, 50000, 120000, "101325", "Pa"),
	D("water", "gravity_m_s2", gravity_m_s2, 9.7, 9.9, "9.80665", "m/s^2"),
	D("depth", "kp", depth_pid.kp, 0, 100, NULL, "heave fraction per m"),
	D("depth", "ki", depth_pid.ki, 0, 100, NULL, "heave fraction per m*s"),
	D("depth", "kd", depth_pid.kd, 0, 100, NULL, "heave fraction per m/s"),
	D("depth", "integral_limit", depth_pid.integral_limit, 0, 1, NULL, "heave fraction"),
	D("depth", "max_depth_m", max_depth_m, 0.1, 100, NULL, "deepest target accepted, m"),
	D("depth", "rate_tau_s", depth_rate_tau_s, 0.001, 5, "0.1", "s"),
	D("attitude", "roll_kp", roll_pid.kp, 0, 100, "0.8", "effort per rad"),
	D("attitude", "roll_ki", roll_pid.ki, 0, 100, "0.05", "effort per rad*s"),
	D("attitude", "roll_kd", roll_pid.kd, 0, 100, "0.3", "effort per rad/s"),
	D("attitude", "pitch_kp", pitch_pid.kp, 0, 100, "3.0", "effort per rad"),
	D("attitude", "pitch_ki", pitch_pid.ki, 0, 100, "0.1", "effort per rad*s"),
	D("attitude", "pitch_kd", pitch_pid.kd, 0, 100, "1.0", "effort per rad/s"),
	D("attitude", "yaw_kp", yaw_pid.kp, 0, 100, "0.6", "effort per rad"),
	D("attitude", "yaw_ki", yaw_pid.ki, 0, 100, "0.02", "effort per rad*s"),
	D("attitude", "yaw_kd", yaw_pid.kd, 0, 100, "0.4", "effort per rad/s"),
	D("attitude", "integral_limit", roll_pid.integral_limit, 0, 1, "0.2", "effort, each axis"),
	D("attitude", "yaw_rate_max_rad_s", yaw_rate_max_rad_s, 0.01, 5, "0.6", "rad/s at full stick"),
	D("attitude", "yaw_lead_max_deg", yaw_lead_max_rad, 1, 180, "20",
	  "deg a commanded turn's heading target may lead the heading"),
	D("failsafe", "vision_timeout_s", failsafe.vision_timeout_s, 0.1, 60, "3", "s without a vision heartbeat: hover"),
	D("failsafe", "vision_surface_s", failsafe.vision_surface_s, 0, 600, "10", "s more: surface"),
	D("failsafe", "gcs_timeout_s", failsafe.gcs_timeout_s, 0.5, 600, "5", "s"),
	D("failsafe", "drive_timeout_s", failsafe.drive_timeout_s, 0.001, 5, "0.05", "s a drive may be silent or faulted"),
	{"failsafe", "max_failed_drives", DB_CONFIG_INT, OFF(failsafe.max_failed_drives), 0, 0, 5, "2",
	 "more failed drives than this: stop all"},
	D("failsafe", "imu_timeout_s", failsafe.imu_timeout_s, 0.01, 5, "0.1", "s without a valid fresh IMU sample"),
	D("failsafe", "depth_timeout_s", failsafe.depth_timeout_s, 0.02, 10, "0.5", "s without a valid depth sample"),
	D("failsafe", "depth_stuck_s", failsafe.depth_stuck_s, 0, 60, "2", "s of bit-identical pressure = stuck; 0 off"),
	D("failsafe", "battery_low_v", failsafe.battery_low_v, 0, 60, "14.0", "V (4S Li-ion: 3.5 V/cell)"),
	D("failsafe", "battery_low_s", failsafe.battery_low_s, 0, 600, "5", "s"),
	D("failsafe", "battery_critical_v", failsafe.battery_critical_v, 0, 60, "13.2", "V (3.3 V/cell)"),
	D("failsafe", "battery_critical_s", failsafe.battery_critical_s, 0, 600, "2", "s"),
	D("failsafe", "battery_timeout_s", failsafe.battery_timeout_s, 0, 600, "2",
	  "s armed without a battery measurement: warn (the battery failsafes are blind); 0 off"),
	D("failsafe", "depth_limit_m", failsafe.depth_limit_m, 0.5, 300, "12", "m"),
	D("failsafe", "temp_warn_c", drive_temp_warn_c, 20, 200, "90", "C, a drive winding: warn"),
	D("failsafe", "temp_limit_c", failsafe.temp_limit_c, 20, 200, "110", "C, a drive winding: surface"),
	D("failsafe", "attitude_limit_deg", failsafe.attitude_limit_rad, 10, 180, "70", "deg of roll or pitch"),
	D("failsafe", "attitude_s", failsafe.attitude_s, 0, 60, "3", "s beyond the limit"),
	D("failsafe", "hull_pressure_rise_pa", hull_pressure_rise_pa, 1000, 100000, "15000",
	  "Pa above [water] surface_pressure_pa in the hull: surface"),
	D("failsafe", "hull_pressure_s", failsafe.hull_pressure_s, 0, 60, "1", "s above the limit"),
	D("failsafe", "hull_temp_limit_c", failsafe.hull_temp_limit_c, 20, 150, "60", "C, the hull's air: surface"),
	D("failsafe", "hull_temp_s", failsafe.hull_temp_s, 0, 60, "1", "s above the limit"),
	D("failsafe", "hull_timeout_s", failsafe.hull_timeout_s, 0.05, 60, "1",
	  "s without a valid fresh hull sample: warn"),
	D("failsafe", "clear_s", failsafe.clear_s, 0, 60, "2", "s a trigger must stay false to clear"),
	{"failsafe", "vision_required", DB_CONFIG_BOOL, OFF(vision_required), 0, 0, 0, "true",
	 "the vision-lost failsafe applies (false: a ground station flies the robot)"},
	D("surface", "depth_m", surface_depth_m, 0.01, 2, "0.3", "shallower counts as surfaced"),
	D("surface", "open_loop_heave", open_loop_heave, 0, 1, "0.6", "up effort without depth feedback"),
	{"gait", "file", DB_CONFIG_STRING, OFF(gait_file), SZ(gait_file), 0, 0, "config/gait.ini",
	 "the gaits and leg control (relative to the working directory)"},
	D("telemetry", "heartbeat_hz", heartbeat_hz, 0.2, 10, "1", "Hz"),
	D("telemetry", "attitude_hz", attitude_hz, 0.2, 100, "10", "Hz"),
	D("telemetry", "depth_hz", depth_hz, 0.2, 100, "10", "Hz"),
	D("telemetry", "display_hz", display_hz, 0.5, 30, "5", "Hz, OLED redraw at most"),
	D("telemetry", "blackbox_hz", blackbox_hz, 1, 1000, "50", "black-box snapshots per s"),
	{"blackbox", "path", DB_CONFIG_STRING, OFF(blackbox_path), SZ(blackbox_path), 0, 0, "",
	 "folder (a file per run, named by its start time) or file; empty = no black box"},
	D("telemetry", "loop_stats_hz", loop_stats_hz, 0.5, 100, "14", "DIVEBUDDY_LOOP_STATS entries per s, one job each"),
	D("telemetry", "gps_hz", gps_hz, 0.2, 10, "1", "GPS fixes read and sent (GPS_RAW_INT) per s"),
};

int control_config_load(const char *path, struct control_config *cfg, char *err)
{
	int rc = db_config_load(path, keys, sizeof keys / sizeof keys[0], cfg, err);
	if (!rc) {
		cfg->depth_pid.output_limit = 1.0;
		cfg->roll_pid.output_limit = cfg->pitch_pid.output_limit = cfg->yaw_pid.output_limit = 1.0;
		cfg->pitch_pid.integral_limit = cfg->yaw_pid.integral_limit = cfg->roll_pid.integral_limit;
		cfg->failsafe.attitude_limit_rad *= M_PI / 180;
		cfg->yaw_lead_max_rad *= M_PI / 180;
		cfg->failsafe.command_timeout_s = cfg->command_timeout_s;
		cfg->failsafe.hull_pressure_max_pa = cfg->surface_pressure_pa + cfg->hull_pressure_rise_pa;
		if (cfg->failsafe.battery_critical_v > cfg->failsafe.battery_low_v) {
			snprintf(err, CONTROL_CONFIG_ERR_LEN,
				 "%s: [failsafe] battery_critical_v: %.2f V is above battery_low_v (%.2f V)", path,
				 cfg->failsafe.battery_critical_v, cfg->failsafe.battery_low_v);
			return -EINVAL;
		}
		char gerr[GAIT_CONFIG_ERR_LEN];
		if ((rc = gait_config_load(cfg->gait_file, &cfg->gait, gerr))) {
			snprintf(err, CONTROL_CONFIG_ERR_LEN, "%s: [gait] file: %.400s", path, gerr);
			return rc;
		}
		if (cfg->drive_temp_warn_c > cfg->failsafe.temp_limit_c) {
			snprintf(err, CONTROL_CONFIG_ERR_LEN, "%s: [failsafe] temp_warn_c: above temp_limit_c", path);
			return -EINVAL;
		}
	}
	return rc;
}
