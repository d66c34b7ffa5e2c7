/* SPDX-License-Identifier: Apache-2.0 */
/* Runtime configuration of the control stack (config/control.ini), loaded with libinih. */
#ifndef FW_CONTROL_CONFIG_H
#define FW_CONTROL_CONFIG_H

#include <stdbool.h>

#include "failsafe.h"
#include "gait_config.h"
#include "pid.h"

#ifdef __cplusplus
extern "C" {
#endif

struct control_config {
	char backend[16];
	char sim_socket[108];
	char hardware_file[256];   /* linux backend: config/hardware.ini */
	double rate_hz;
	int rt_priority;           /* SCHED_FIFO priority 1..99; 0 = normal scheduling */
	int rt_cpu;                /* CPU to pin the loop to; -1 = any */
	bool lock_memory;          /* mlockall and a prefaulted stack */
	int overrun_limit;         /* this many missed periods within overrun_window_s: failsafe */
	double overrun_window_s;
	double autopilot_hz;       /* depth and attitude hold run this often (<= rate_hz) */
	char key_file[256];
	bool allow_unsigned;
	double command_timeout_s;  /* motion command older than this: surge 0 */
	double water_density_kg_m3;
	double surface_pressure_pa;
	double gravity_m_s2;
	struct pid_gains depth_pid;
	double max_depth_m;
	double depth_rate_tau_s;   /* low-pass of the depth rate estimate */
	struct pid_gains roll_pid, pitch_pid, yaw_pid; /* attitude hold: effort per rad */
	double yaw_rate_max_rad_s;   /* MANUAL_CONTROL r = +-1000 turns this fast */
	double yaw_lead_max_rad;     /* a commanded turn's heading target leads the heading by at most this */
	struct failsafe_config failsafe;
	double surface_depth_m;      /* shallower than this counts as at the surface */
	double open_loop_heave;      /* up effort of open-loop surfacing, 0..1 */
	double drive_temp_warn_c;
	double hull_pressure_rise_pa; /* the hull_pressure failsafe's limit above surface_pressure_pa */
	bool vision_required;        /* the vision-lost failsafe applies (off: a GCS flies it) */
	char gait_file[256];         /* config/gait.ini: the gaits and leg control */
	struct gait_settings gait;   /* loaded from gait_file */
	double heartbeat_hz, attitude_hz, depth_hz;
	double display_hz;           /* OLED redraws at most this often */
	double loop_stats_hz;        /* DIVEBUDDY_LOOP_STATS entries per second (one job each) */
	double gps_hz;               /* GPS fixes read and sent (GPS_RAW_INT) per second */
	double blackbox_hz;          /* black-box telemetry snapshots per second */
	char blackbox_path[256];     /* folder or file of the black box; "" = none */
};

#define CONTROL_CONFIG_ERR_LEN 512

/* 0, -ENOENT or -EINVAL with err saying file, line, key and what is expected. */
int control_config_load(const char *path, struct control_config *cfg, char *err);

#ifdef __cplusplus
}
#endif
#endif
