/* SPDX-License-Identifier: Apache-2.0 */
#include "control.h"

#include "blackbox.h"
#include "rt.h"

#include <errno.h>
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

/* tunable: most datagrams handled per tick, so a flood cannot stretch a tick. */
#define CONTROL_MAX_RX_PER_TICK 16
/* tunable: what an IMU can plausibly report on this robot (beyond it the sample is rejected). */
#define IMU_MAX_RATE_RAD_S 20.0
#define IMU_MAX_ACCEL_M_S2 80.0
#define IMU_QUAT_NORM_TOL 0.05
/* tunable: the pressures an MS5837-30BA can report (absolute). */
#define DEPTH_MIN_PA 50000.0
#define DEPTH_MAX_PA 3000000.0
/* tunable: what an MS5611-class hull barometer can report (its datasheet's 10..1200 mbar, with
 * margin for a BMP388's 1250 hPa) and its operating temperatures; beyond them a sample is
 * garbage, not a reading. */
#define HULL_MIN_PA 10000.0
#define HULL_MAX_PA 130000.0
#define HULL_MIN_C -40.0
#define HULL_MAX_C 125.0
/* tunable: consecutive ticks the leak input may fail to read before it counts as water. */
#define LEAK_UNREADABLE_TICKS 100
/* tunable: time at the surface before a critical battery disarms. */
#define SURFACED_DISARM_S 2.0
/* tunable: at most one console line per this time about refused operator lines from the vision
 * stack (each is counted); a broken vision stack must not flood the console and STATUSTEXT. */
#define WIRE_REFUSED_REPORT_US 5000000u
/* tunable: the battery failsafes judge the pack's voltage low-passed over this time constant:
 * each flipper stroke sags it for a moment, which says nothing about the charge. */
#define BATTERY_TAU_S 1.0

static double clamp(double v, double lo, double hi)
{
	return v > hi ? hi : v < lo ? lo : v;
}

static double wrap_pi(double a)
{
	while (a > M_PI)
		a -= 2 * M_PI;
	while (a < -M_PI)
		a += 2 * M_PI;
	return a;
}

static void console(struct control *c, const char *line)
{
	/* A full console queue drops the line; the loop must not wait for an operator. */
	(void)hal_console_write_line(&c->hal->console, line);
}

static void send_msg(struct control *c, const mavlink_message_t *msg)
{
	uint8_t buf[MAVLINK_MAX_PACKET_LEN];
	uint16_t len = db_mav_serialize(&c->mav, msg, buf);
	if (hal_link_send(&c->hal->link, buf, len))
		c->count.link_dropped_tx++;
}

/* One event for the operator, in three places: the console line, the OLED's event list and a
 * STATUSTEXT to any ground station.  Events only, never every tick. */
static void operator_say(struct control *c, enum operator_kind kind, uint8_t severity, const char *text)
{
	const struct operator_line *l = operator_event(&c->op, kind, severity, text, c->now_us);
	if (!l)
		return;
	char line[HAL_CONSOLE_LINE_MAX + 1];
	operator_console_line(l, line, sizeof line);
	console(c, line);
	if (c->bb)
		(void)blackbox_log_text(c->bb, c->now_us, l->severity, l->text);
	mavlink_message_t msg;
	char t[MAVLINK_MSG_STATUSTEXT_FIELD_TEXT_LEN] = {0};
	memcpy(t, l->text, strnlen(l->text, sizeof t)); /* MAVLink: not NUL-terminated when full */
	mavlink_msg_statustext_pack_status(c->mav.sysid, c->mav.compid, db_mav_tx(&c->mav), &msg,
					   l->severity, t, 0, 0);
	send_msg(c, &msg);
}

static void statustext(struct control *c, uint8_t severity, const char *text)
{
	operator_say(c, OPERATOR_INFO, severity, text);
}

static bool finite3(const double v[3])
{
	return isfinite(v[0]) && isfinite(v[1]) && isfinite(v[2]);
}

static double norm3(const double v[3])
{
	return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

/* ---- modes --------------------------------------------------------------------------------- */

static void drives(struct control *c, bool on)
{
	for (unsigned i = 0; i < DB_LEGS; i++) {
		if (on && !(c->legs_stopped & (1u << i)))
			(void)hal_motor_enable(&c->hal->motor, i);
		else
			(void)hal_motor_disable(&c->hal->motor, i);
	}
}

/* The one place the mode changes.  reason: for the operator ("failsafe leak", "command"). */
static void set_mode(struct control *c, enum control_mode to, const char *reason)
{
	enum control_mode from = c->mode;
	if (to == from)
		return;
	if (c->bb)
		(void)blackbox_log_mode(c->bb, c->now_us, (uint8_t)from, (uint8_t)to, reason);
	c->mode = to;
	c->mode_since_us = c->now_us;
	bool was = mode_armed(from), is = mode_armed(to);
	if (is && !was) {
		pid_reset(&c->depth_pid);
		pid_reset(&c->roll_pid);
		pid_reset(&c->pitch_pid);
		pid_reset(&c->yaw_pid);
		c->yaw_target_rad = c->yaw_rad;
		c->roll_target_rad = c->pitch_target_rad = 0;
		c->attitude_target = false;
		c->surge_cmd = c->yaw_rate_cmd = 0;
		/* Vision silence counts from arming if it has not spoken since. */
		if (!c->vision_seen)
			c->vision_heartbeat_us = c->now_us;
		/* Leg zeroing starts from where the legs are. */
		double start[DB_LEGS];
		for (unsigned i = 0; i < DB_LEGS; i++) {
			start[i] = isfinite(c->motor[i].angle_rad) ? c->motor[i].angle_rad : 0;
			c->drive_ok_us[i] = c->now_us;
		}
		(void)gait_init(&c->gait, &c->cfg->gait.gait, start);
		(void)leg_control_init(&c->leg, &c->cfg->gait.leg, c->robot);
		for (unsigned i = 0; i < DB_LEGS; i++)
			if (c->legs_stopped & (1u << i))
				(void)gait_set_leg_enabled(&c->gait, i, false);
		drives(c, true);
	} else if (!is && was) {
		drives(c, false);
	}
	if (to == CONTROL_MODE_SURFACE)
		c->depth_target_m = 0;
	if (to != CONTROL_MODE_SWIM && to != CONTROL_MODE_WALK)
		c->surge_cmd = 0;
	char line[HAL_CONSOLE_LINE_MAX];
	snprintf(line, sizeof line, "mode %s (%s)", mode_name(to), reason);
	statustext(c, to == CONTROL_MODE_FAULT ? MAV_SEVERITY_CRITICAL : MAV_SEVERITY_NOTICE, line);
}

/* What the failsafes currently forbid: a mode less cautious than their action. */
static const char *failsafe_forbids(const struct control *c, enum control_mode to)
{
	enum failsafe_action a = c->fsr.action;
	if (!mode_armed(to))
		return NULL; /* disarming is always allowed */
	if (a >= FSA_STOP_ALL)
		return "a failsafe stopped the drives: DISARM";
	if (a >= FSA_SURFACE && to != CONTROL_MODE_SURFACE)
		return "a failsafe is surfacing the robot";
	if (a == FSA_HOVER && to == CONTROL_MODE_SWIM)
		return "a failsafe holds the robot in HOVER";
	return NULL;
}

/* What keeps the robot from arming, each missing piece by name (on a bench rig several may be),
 * short enough for a STATUSTEXT after "arm refused: " (OPERATOR_TEXT_MAX): "no depth, drives",
 * "no IMU, depth, drive FL ML HL FR MR", "no drive MR".  NULL when the IMU, the depth sensor and
 * every drive answer.  The text lives in c->arm_why. */
static const char *not_ready(struct control *c)
{
	const uint8_t all = (uint8_t)((1u << DB_LEGS) - 1);
	if (c->imu_ok && c->depth_ok && c->drives_up == all)
		return NULL;
	const size_t cap = sizeof c->arm_why;
	size_t n = (size_t)snprintf(c->arm_why, cap, "no");
	if (!c->imu_ok)
		n += (size_t)snprintf(c->arm_why + n, cap - n, " IMU");
	if (!c->depth_ok && n < cap)
		n += (size_t)snprintf(c->arm_why + n, cap - n, "%s depth", c->imu_ok ? "" : ",");
	if (c->drives_up != all && n < cap) {
		n += (size_t)snprintf(c->arm_why + n, cap - n, "%s drive%s", c->imu_ok && c->depth_ok ? "" : ",",
				      c->drives_up ? "" : "s");
		for (unsigned i = 0; c->drives_up && i < DB_LEGS && n < cap; i++)
			if (!(c->drives_up & (1u << i)))
				n += (size_t)snprintf(c->arm_why + n, cap - n, " %s", db_leg_name(i));
	}
	return c->arm_why;
}

int control_request_mode(struct control *c, enum control_mode to, const char **why)
{
	const char *w = NULL;
	if (!mode_transition_allowed(c->mode, to, &w)) {
		/* Still booting (IMU or depth never valid): say which, and what else is missing. */
		if (c->mode == CONTROL_MODE_BOOT && mode_armed(to))
			w = not_ready(c) ? c->arm_why : w;
		goto refuse;
	}
	if (to == CONTROL_MODE_IDLE && !mode_armed(c->mode)) {
		if ((w = not_ready(c)))
			goto refuse;
		if (c->leak || c->kill) {
			w = c->leak ? "leak detected" : "kill switch out";
			goto refuse;
		}
		if (c->battery_v > 0 && c->battery_v < c->cfg->failsafe.battery_critical_v) {
			w = "battery critical";
			goto refuse;
		}
		/* What would raise hull_pressure or hull_temp the moment it armed (NaN: unread). */
		if (c->hull_pressure_pa > c->cfg->failsafe.hull_pressure_max_pa ||
		    c->hull_temp_c > c->cfg->failsafe.hull_temp_limit_c) {
			w = c->hull_temp_c > c->cfg->failsafe.hull_temp_limit_c ? "hull too hot" : "hull pressure high";
			goto refuse;
		}
	}
	if ((w = failsafe_forbids(c, to)))
		goto refuse;
	set_mode(c, to, "command");
	return 0;
refuse:
	if (why)
		*why = w;
	c->count.commands_refused++;
	return -EPERM;
}

/* ---- jobs ---------------------------------------------------------------------------------- */

static void quat_to_euler(const double q[4], double *roll, double *pitch, double *yaw)
{
	double w = q[0], x = q[1], y = q[2], z = q[3];
	*roll = atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y));
	*pitch = asin(clamp(2 * (w * y - z * x), -1, 1));
	*yaw = atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z));
}

static bool imu_plausible(const struct hal_imu_sample *s)
{
	const double *q = s->q_ned_frd;
	double qn = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
	return isfinite(qn) && fabs(qn - 1) < IMU_QUAT_NORM_TOL && finite3(s->gyro_rad_s) &&
	       finite3(s->accel_m_s2) && norm3(s->gyro_rad_s) < IMU_MAX_RATE_RAD_S &&
	       norm3(s->accel_m_s2) < IMU_MAX_ACCEL_M_S2;
}

static void sensors_imu(struct control *c, uint64_t now_us)
{
	const struct failsafe_config *k = &c->cfg->failsafe;
	struct hal_imu_sample s;
	int rc = hal_imu_read(&c->hal->imu, &s);
	if (rc == 0 && c->imu_valid && s.seq == c->imu_read_seq) {
		/* The sample already taken (the IMU streams slower than the loop): only its age changes. */
	} else if (rc == 0 && imu_plausible(&s)) {
		c->imu_read_seq = s.seq;
		/* A new sample must show a new measurement: a hung filter repeats bit-identical
		 * values with a fresh sequence number, which no live sensor's noise ever does. */
		bool fresh = s.seq != c->imu_seq &&
			     (memcmp(s.gyro_rad_s, c->imu.gyro_rad_s, sizeof s.gyro_rad_s) ||
			      memcmp(s.accel_m_s2, c->imu.accel_m_s2, sizeof s.accel_m_s2));
		if (fresh || !c->imu_valid) {
			c->imu_seq = s.seq;
			c->imu_seq_us = now_us;
		}
		c->imu = s;
		c->imu_valid = true;
		quat_to_euler(s.q_ned_frd, &c->roll_rad, &c->pitch_rad, &c->yaw_rad);
	} else if (rc == 0) {
		c->count.imu_rejected++;
		c->imu_ok = false;
		return;
	} else if (rc != -EAGAIN) {
		c->count.imu_errors++;
		c->imu_ok = false;
		return;
	}
	c->imu_ok = c->imu_valid && (double)(now_us - c->imu_seq_us) <= k->imu_timeout_s * 1e6;
	if (c->imu_ok)
		c->imu_ok_us = now_us;
	else if (c->imu_valid)
		c->imu_ok_us = c->imu_seq_us; /* frozen: untrustworthy since its last new measurement */
}

static void sensors_depth(struct control *c, uint64_t now_us)
{
	const struct control_config *k = c->cfg;
	struct hal_depth_sample d;
	int rc = hal_depth_read(&c->hal->depth, &d);
	if (rc == 0 && d.seq != c->depth_seq) {
		if (!isfinite(d.pressure_pa) || d.pressure_pa < DEPTH_MIN_PA || d.pressure_pa >= DEPTH_MAX_PA) {
			c->count.depth_rejected++;
			c->depth_ok = false;
			return;
		}
		double depth = (d.pressure_pa - k->surface_pressure_pa) /
			       (k->water_density_kg_m3 * k->gravity_m_s2);
		if (c->depth_valid && d.timestamp_us > c->depth_time_us) {
			double dt = (double)(d.timestamp_us - c->depth_time_us) * 1e-6;
			double raw_rate = (depth - c->depth_m) / dt;
			double a = dt / (k->depth_rate_tau_s + dt);
			c->depth_rate_m_s += a * (raw_rate - c->depth_rate_m_s);
		}
		if (d.pressure_pa != c->depth_last_pa || !c->depth_valid)
			c->depth_change_us = now_us;
		c->depth_last_pa = d.pressure_pa;
		c->depth_m = depth;
		c->depth_seq = d.seq;
		c->depth_seq_us = now_us;
		c->depth_time_us = d.timestamp_us;
		c->pressure_pa = d.pressure_pa;
		c->water_temp_c = d.temperature_c;
		c->depth_valid = true;
	} else if (rc != 0 && rc != -EAGAIN) {
		c->count.depth_errors++;
		c->depth_ok = false;
		return;
	}
	const struct failsafe_config *f = &k->failsafe;
	bool fresh = (double)(now_us - c->depth_seq_us) <= f->depth_timeout_s * 1e6;
	bool moving = f->depth_stuck_s <= 0 || (double)(now_us - c->depth_change_us) <= f->depth_stuck_s * 1e6;
	c->depth_ok = c->depth_valid && fresh && moving;
	if (c->depth_ok)
		c->depth_ok_us = now_us;
	else if (c->depth_valid && fresh)
		c->depth_ok_us = c->depth_change_us; /* stuck: untrustworthy since it stopped changing */
}

/* The hull's air, taken once per new sample (the barometer converts at about 10 Hz).  A bad
 * sample is counted and leaves the last valid one in place; the hull_sensor failsafe warns
 * when none has been valid and new for hull_timeout_s. */
static void sensors_hull(struct control *c, uint64_t now_us)
{
	struct hal_hull_sample h;
	int rc = hal_hull_read(&c->hal->hull, &h);
	if (rc == 0 && h.seq != c->hull_seq) {
		c->hull_seq = h.seq;
		/* Below the sensor's range or not a number: garbage.  Above it: a saturated reading,
		 * "at least the ceiling", which is what a fast breach deep down reads; it must reach
		 * the hull_pressure and hull_temp triggers, not be thrown away as garbage. */
		c->hull_bad = !isfinite(h.pressure_pa) || h.pressure_pa < HULL_MIN_PA || !isfinite(h.temperature_c) ||
			      h.temperature_c < HULL_MIN_C;
		if (c->hull_bad) {
			c->count.hull_rejected++;
		} else {
			if (h.pressure_pa > HULL_MAX_PA || h.temperature_c > HULL_MAX_C)
				c->count.hull_saturated++;
			c->hull_pressure_pa = fmin(h.pressure_pa, HULL_MAX_PA);
			c->hull_temp_c = fmin(h.temperature_c, HULL_MAX_C);
			c->hull_seq_us = now_us;
			c->hull_valid = true;
		}
	} else if (rc != 0 && rc != -EAGAIN) {
		c->count.hull_errors++;
		c->hull_bad = true; /* until a new sample passes */
	}
	c->hull_ok = c->hull_valid && !c->hull_bad &&
		     (double)(now_us - c->hull_seq_us) <= c->cfg->failsafe.hull_timeout_s * 1e6;
	if (c->hull_ok)
		c->hull_ok_us = now_us;
	else if (c->hull_valid && !c->hull_bad)
		c->hull_ok_us = c->hull_seq_us; /* stale: untrustworthy since its last new sample */
}

static void job_sensors(struct control *c, uint64_t now_us)
{
	sensors_imu(c, now_us);
	sensors_depth(c, now_us);
	sensors_hull(c, now_us);
	double tmax = -INFINITY;
	for (unsigned i = 0; i < DB_LEGS; i++) {
		struct hal_motor_state m;
		int rc = hal_motor_read(&c->hal->motor, i, &m);
		c->drives_up &= (uint8_t)~(1u << i);
		if (rc == 0) {
			c->motor[i] = m;
			if (m.status != HAL_MOTOR_FAULT) {
				c->drive_ok_us[i] = now_us;
				c->drives_up |= (uint8_t)(1u << i);
			}
			if (isfinite(m.temperature_c) && m.temperature_c > tmax)
				tmax = m.temperature_c;
		} else if (rc != -EAGAIN) {
			c->count.motor_errors++;
		}
	}
	c->max_drive_temp_c = tmax;
	int v = 0;
	/* The leak input that cannot be read (a broken line, a vanished GPIO chip) is counted, and
	 * after LEAK_UNREADABLE_TICKS in a row taken as water: surfacing is the safe side.  Not
	 * wired at all (-ENODEV, a bench rig without a probe) reads dry.  An unreadable kill input
	 * keeps its last value (counted): stopping every motor on a read error is not safer. */
	int rc = hal_gpio_get(&c->hal->gpio, HAL_GPIO_LEAK, &v);
	if (rc == 0) {
		c->leak = v;
		c->leak_read_fails = 0;
	} else if (rc == -ENODEV) {
		c->leak = false;
	} else {
		c->count.gpio_errors++;
		if (++c->leak_read_fails >= LEAK_UNREADABLE_TICKS)
			c->leak = true;
	}
	rc = hal_gpio_get(&c->hal->gpio, HAL_GPIO_KILL, &v);
	if (rc == 0)
		c->kill = v;
	else if (rc != -ENODEV)
		c->count.gpio_errors++;
	struct hal_power_sample p;
	int prc = hal_power_read(&c->hal->power, &p);
	if (prc && prc != -EAGAIN)
		c->count.power_errors++;
	if (prc == 0 && isfinite(p.battery_v) && p.battery_v > 0) {
		c->battery_ok_us = now_us;
		if (!(c->battery_v > 0)) {
			c->battery_v = p.battery_v;
		} else {
			double a = c->tick_dt_s / BATTERY_TAU_S; /* the time this tick stands for */
			c->battery_v += a * (p.battery_v - c->battery_v);
		}
	}
}

static void on_message(void *user, const mavlink_message_t *msg)
{
	struct control *c = user;
	control_handle_message(c, msg, c->now_us);
}

static void job_link_rx(struct control *c, uint64_t now_us)
{
	uint8_t buf[HAL_LINK_MTU];
	db_mav_tick(&c->mav, now_us);
	for (int i = 0; i < CONTROL_MAX_RX_PER_TICK; i++) {
		int n = hal_link_recv(&c->hal->link, buf, sizeof buf);
		if (n < 0)
			break;
		db_mav_parse(&c->mav, buf, (size_t)n, now_us, on_message, c);
	}
}

static void announce_failsafes(struct control *c, const struct failsafe_result *r)
{
	if (!(r->newly_raised | r->newly_cleared))
		return; /* the usual tick: nothing changed */
	char line[HAL_CONSOLE_LINE_MAX];
	for (unsigned id = 0; id < FS_COUNT; id++) {
		const struct failsafe_info *fi = &failsafe_table[id];
		if (c->bb && ((r->newly_raised | r->newly_cleared) & (1u << id)))
			(void)blackbox_log_failsafe(c->bb, c->now_us, (uint8_t)id, (uint8_t)fi->action,
						    (r->newly_raised >> id) & 1, fi->name);
		if ((r->newly_raised & (1u << id)) && fi->routine) {
			snprintf(line, sizeof line, "failsafe %s: %s", fi->name, failsafe_action_name(fi->action));
			statustext(c, MAV_SEVERITY_INFO, line);
		} else if (r->newly_raised & (1u << id)) {
			snprintf(line, sizeof line, "failsafe %s: %s", fi->name, failsafe_action_name(fi->action));
			statustext(c, fi->action >= FSA_SURFACE ? MAV_SEVERITY_CRITICAL : MAV_SEVERITY_WARNING, line);
		} else if ((r->newly_cleared & (1u << id)) && !fi->routine) {
			snprintf(line, sizeof line, "failsafe %s cleared", fi->name);
			statustext(c, MAV_SEVERITY_INFO, line);
		}
	}
}

/* The control stack never trusts the vision stack (or anything else) to stay alive: every
 * failsafe is judged here from this stack's own measurements. */
static void job_safety(struct control *c, uint64_t now_us)
{
	const struct control_config *k = c->cfg;
	bool armed = mode_armed(c->mode);
	struct failsafe_inputs in = {
		.now_us = now_us,
		.armed = armed,
		.vision_seen = c->vision_seen,
		.gcs_seen = c->gcs_seen,
		.vision_heartbeat_us = k->vision_required ? c->vision_heartbeat_us : now_us,
		.gcs_heartbeat_us = c->gcs_heartbeat_us,
		.motion_active = c->surge_cmd != 0 || c->yaw_rate_cmd != 0,
		.motion_cmd_us = c->motion_us,
		.leak = c->leak,
		.kill = c->kill,
		.imu_ok = c->imu_ok,
		.imu_ok_us = c->imu_ok_us,
		.depth_ok = c->depth_ok,
		.depth_ok_us = c->depth_ok_us,
		.battery_v = c->battery_v,
		.battery_ok_us = c->battery_ok_us,
		.depth_m = c->depth_m,
		.max_drive_temp_c = c->max_drive_temp_c,
		.roll_rad = c->roll_rad,
		.pitch_rad = c->pitch_rad,
		.overrun_alarm = c->loop && overrun_detector_alarm(&c->loop->overrun),
		.hull_ok = c->hull_ok,
		.hull_ok_us = c->hull_ok_us,
		.hull_pressure_pa = c->hull_pressure_pa,
		.hull_temp_c = c->hull_temp_c,
	};
	memcpy(in.drive_ok_us, c->drive_ok_us, sizeof in.drive_ok_us);
	if (!armed)
		failsafe_disarmed(&c->fs, &in);
	struct failsafe_result r;
	failsafe_update(&c->fs, &in, &r);
	c->fsr = r;
	announce_failsafes(c, &r);

	/* Warnings that are not failsafes. */
	if (armed && !c->temp_warned && c->max_drive_temp_c > k->drive_temp_warn_c) {
		statustext(c, MAV_SEVERITY_WARNING, "drive temperature high");
		c->temp_warned = true;
	}

	/* Legs the failsafes took out stay powered down (the gait swims on the others). */
	uint8_t newly = r.failed_legs & (uint8_t)~c->legs_stopped;
	for (unsigned i = 0; newly && i < DB_LEGS; i++)
		if (newly & (1u << i)) {
			(void)hal_motor_disable(&c->hal->motor, i);
			char line[HAL_CONSOLE_LINE_MAX];
			snprintf(line, sizeof line, "leg %s stopped: drive failed", db_leg_name(i));
			statustext(c, MAV_SEVERITY_CRITICAL, line);
		}
	c->legs_stopped |= newly;
	for (unsigned i = 0; newly && i < DB_LEGS; i++)
		if (newly & (1u << i))
			(void)gait_set_leg_enabled(&c->gait, i, false);
	if (!armed)
		c->legs_stopped = r.failed_legs;

	const bool open_depth = r.raised & ((1u << FS_DEPTH_SENSOR) | (1u << FS_OVERRUN));
	c->open_loop_depth = open_depth;
	c->open_loop_attitude = r.raised & (1u << FS_IMU);
	switch (r.action) {
	case FSA_KILL:
		if (c->mode != CONTROL_MODE_FAULT && c->mode != CONTROL_MODE_DISARMED && c->mode != CONTROL_MODE_BOOT)
			set_mode(c, CONTROL_MODE_FAULT, "failsafe kill");
		break;
	case FSA_STOP_ALL:
		if (armed)
			set_mode(c, CONTROL_MODE_FAULT, "failsafe: drives lost");
		break;
	case FSA_SURFACE:
	case FSA_SURFACE_OPEN_LOOP:
		if (armed && c->mode != CONTROL_MODE_SURFACE)
			set_mode(c, CONTROL_MODE_SURFACE, "failsafe");
		break;
	case FSA_HOVER: /* stop where it is: only a robot on the move needs to */
		if (c->mode == CONTROL_MODE_SWIM || c->mode == CONTROL_MODE_WALK)
			set_mode(c, CONTROL_MODE_HOVER, "failsafe");
		break;
	default:
		break;
	}
	/* NEUTRAL acts on the tick it is raised, whatever outranks it. */
	for (unsigned id = 0; r.newly_raised && id < FS_COUNT; id++)
		if ((r.newly_raised & (1u << id)) && failsafe_table[id].action == FSA_NEUTRAL)
			c->surge_cmd = c->yaw_rate_cmd = 0;

	/* Surfaced on a critical battery: power down there, where the diver can pick it up. */
	if (c->mode == CONTROL_MODE_SURFACE && c->depth_m < k->surface_depth_m) {
		if (!c->surfaced_since_us)
			c->surfaced_since_us = now_us;
		if ((r.raised & (1u << FS_BATTERY_CRITICAL)) &&
		    (double)(now_us - c->surfaced_since_us) > SURFACED_DISARM_S * 1e6)
			set_mode(c, CONTROL_MODE_DISARMED, "battery critical, surfaced");
	} else {
		c->surfaced_since_us = 0;
	}
}

static void job_modes(struct control *c, uint64_t now_us)
{
	(void)now_us;
	if (c->mode == CONTROL_MODE_BOOT && c->imu_ok && c->depth_ok)
		set_mode(c, CONTROL_MODE_DISARMED, "sensors ready");
}

/* The time a job's run stands for: elapsed_us since its last run, at most CONTROL_MAX_TICK_PERIODS
 * nominal periods (0: the first run, the nominal period).  No floor: the loop wakes at the measured
 * time, so a late tick is followed by an early one, and only the sum of the two is real time.
 * Exact for a tick that comes on time: (double)1000 * 1e-6 is the nominal 1e-3, bit for bit. */
static double elapsed_s(uint64_t elapsed_us, double nominal_s)
{
	if (!elapsed_us)
		return nominal_s;
	return fmin((double)elapsed_us * 1e-6, CONTROL_MAX_TICK_PERIODS * nominal_s);
}

static void job_autopilot(struct control *c, uint64_t now_us)
{
	const struct control_config *k = c->cfg;
	const double dt = elapsed_s(c->ticked ? now_us - c->last_autopilot_us : 0, c->autopilot_dt_s);
	c->last_autopilot_us = now_us;
	struct control_efforts e = {0};
	bool swimming = c->mode == CONTROL_MODE_SWIM || c->mode == CONTROL_MODE_HOVER ||
			c->mode == CONTROL_MODE_SURFACE;
	if (!swimming) {
		c->eff = e;
		return;
	}
	/* Depth: the PID's positive output pushes down; the efforts' heave is positive up. */
	if (c->mode == CONTROL_MODE_SURFACE && (c->open_loop_depth || !c->depth_valid))
		e.heave = k->open_loop_heave;
	else if (c->depth_valid)
		e.heave = -pid_step(&c->depth_pid, c->depth_target_m - c->depth_m, c->depth_rate_m_s, dt);
	/* Attitude (NED/FRD): hold the targets; yaw follows the commanded rate. */
	if (c->imu_ok && !c->open_loop_attitude) {
		if (c->yaw_rate_cmd != 0) {
			c->yaw_target_rad = wrap_pi(c->yaw_target_rad + c->yaw_rate_cmd * dt);
			/* A turn faster than the robot can swim does not wind the target up: it leads
			 * the heading by at most yaw_lead_max_rad, so the robot stops turning (or turns
			 * back) as soon as it is told, not after unwinding a lead of many degrees. */
			const double lead = wrap_pi(c->yaw_target_rad - c->yaw_rad);
			if (fabs(lead) > k->yaw_lead_max_rad)
				c->yaw_target_rad = wrap_pi(c->yaw_rad + copysign(k->yaw_lead_max_rad, lead));
		}
		const double *w = c->imu.gyro_rad_s;
		e.roll = pid_step(&c->roll_pid, wrap_pi(c->roll_target_rad - c->roll_rad), w[0], dt);
		e.pitch = pid_step(&c->pitch_pid, wrap_pi(c->pitch_target_rad - c->pitch_rad), w[1], dt);
		/* Damping on the rate error: turning at the commanded rate is not braked. */
		e.yaw = pid_step(&c->yaw_pid, wrap_pi(c->yaw_target_rad - c->yaw_rad), w[2] - c->yaw_rate_cmd, dt);
	} else {
		e.yaw = clamp(c->yaw_rate_cmd / k->yaw_rate_max_rad_s, -1, 1); /* open loop */
	}
	e.surge = c->mode == CONTROL_MODE_SWIM ? c->surge_cmd : 0;
	c->eff = e;
}

static enum gait_kind gait_of(enum control_mode m)
{
	switch (m) {
	case CONTROL_MODE_SWIM: return GAIT_SWIM;
	case CONTROL_MODE_HOVER: return GAIT_HOVER;
	case CONTROL_MODE_SURFACE: return GAIT_SURFACE;
	case CONTROL_MODE_WALK: return GAIT_WALK;
	default: return GAIT_REST;
	}
}

static void job_gait(struct control *c, uint64_t now_us)
{
	(void)now_us;
	if (!mode_armed(c->mode))
		return;
	const double dt = c->tick_dt_s;
	enum gait_kind want = gait_of(c->mode);
	if (gait_current(&c->gait) != want && c->gait.pending != want)
		(void)gait_set(&c->gait, want); /* continuous: the gait hands each leg over */
	struct gait_cmd cmd = {
		.surge = c->eff.surge, .heave = c->eff.heave, .pitch = c->eff.pitch,
		.roll = c->eff.roll, .yaw = c->eff.yaw,
	};
	if (c->mode == CONTROL_MODE_WALK)
		cmd.surge = c->surge_cmd;
	gait_step(&c->gait, &cmd, dt, c->legs);
}

/* Leg i's state carried forward to now: the drive measured it at timestamp_us (a SYNC period
 * or more ago on CAN), and at full stroke a flipper moves 0.06 rad in 8 ms, which is the whole
 * window the torque limit leaves the leg controller (firmware/leg.c step 4): held against a stale
 * angle, the legs lose their stroke and the robot cannot dive.  At most LEG_PREDICT_MAX_US ahead;
 * a sample from the future (a clock step) is taken as it is. */
static struct hal_motor_state motor_now(const struct control *c, unsigned i)
{
	struct hal_motor_state m = c->motor[i];
	if (m.timestamp_us && c->now_us > m.timestamp_us) {
		uint64_t age_us = c->now_us - m.timestamp_us;
		if (age_us > LEG_PREDICT_MAX_US)
			age_us = LEG_PREDICT_MAX_US;
		if (isfinite(m.velocity_rad_s))
			m.angle_rad += m.velocity_rad_s * ((double)age_us * 1e-6);
	}
	return m;
}

static void job_legs(struct control *c, uint64_t now_us)
{
	(void)now_us;
	if (!mode_armed(c->mode))
		return;
	const double dt = c->tick_dt_s;
	for (unsigned i = 0; i < DB_LEGS; i++) {
		if (c->legs_stopped & (1u << i))
			continue;
		struct hal_motor_cmd cmd;
		const struct hal_motor_state meas = motor_now(c, i);
		c->leg_flags[i] = leg_control_step(&c->leg, i, &c->legs[i], &meas, dt, &cmd);
		if (hal_motor_command(&c->hal->motor, i, &cmd))
			c->count.motor_errors++;
	}
}

static void job_heartbeat(struct control *c, uint64_t now_us)
{
	(void)now_us;
	uint8_t base = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
	if (mode_armed(c->mode))
		base |= MAV_MODE_FLAG_SAFETY_ARMED | MAV_MODE_FLAG_STABILIZE_ENABLED;
	uint8_t state = c->mode == CONTROL_MODE_BOOT   ? MAV_STATE_BOOT
			: c->mode == CONTROL_MODE_FAULT ? MAV_STATE_EMERGENCY
			: c->fsr.action >= FSA_HOVER     ? MAV_STATE_CRITICAL
			: mode_armed(c->mode)            ? MAV_STATE_ACTIVE
							 : MAV_STATE_STANDBY;
	uint8_t buf[MAVLINK_MAX_PACKET_LEN];
	uint16_t len = db_mav_heartbeat(&c->mav, MAV_TYPE_SUBMARINE, MAV_AUTOPILOT_GENERIC, base,
					(uint32_t)c->mode, state, buf);
	if (hal_link_send(&c->hal->link, buf, len))
		c->count.link_dropped_tx++;
	/* SYS_STATUS: battery, and the failsafes as unhealthy "sensors" a ground station shows. */
	mavlink_message_t msg;
	uint32_t present = MAV_SYS_STATUS_SENSOR_3D_GYRO | MAV_SYS_STATUS_SENSOR_3D_ACCEL |
			   MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS |
			   MAV_SYS_STATUS_SENSOR_BATTERY;
	uint32_t healthy = present;
	if (!c->imu_ok)
		healthy &= ~(uint32_t)(MAV_SYS_STATUS_SENSOR_3D_GYRO | MAV_SYS_STATUS_SENSOR_3D_ACCEL);
	if (!c->depth_ok)
		healthy &= ~(uint32_t)MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE;
	if (c->legs_stopped)
		healthy &= ~(uint32_t)MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS;
	if (c->fsr.raised & ((1u << FS_BATTERY_LOW) | (1u << FS_BATTERY_CRITICAL)))
		healthy &= ~(uint32_t)MAV_SYS_STATUS_SENSOR_BATTERY;
	mavlink_msg_sys_status_pack_status(c->mav.sysid, c->mav.compid, db_mav_tx(&c->mav), &msg, present,
					   present, healthy, 0,
					   c->battery_v > 0 ? (uint16_t)clamp(c->battery_v * 1000, 0, 65534) : UINT16_MAX, -1,
					   -1, 0, (uint16_t)clamp((double)c->count.link_dropped_tx, 0, 65535), 0,
					   0, 0, 0, 0, 0, 0);
	send_msg(c, &msg);
}

static void job_attitude(struct control *c, uint64_t now_us)
{
	if (!c->imu_valid)
		return;
	mavlink_message_t msg;
	mavlink_msg_attitude_pack_status(c->mav.sysid, c->mav.compid, db_mav_tx(&c->mav), &msg,
					 (uint32_t)(now_us / 1000), (float)c->roll_rad, (float)c->pitch_rad,
					 (float)c->yaw_rad, (float)c->imu.gyro_rad_s[0],
					 (float)c->imu.gyro_rad_s[1], (float)c->imu.gyro_rad_s[2]);
	send_msg(c, &msg);
}

/* The OLED: its header follows the state every tick (compares only); a redraw happens when
 * something shown changed, at most at the display rate. */
static void job_display(struct control *c, uint64_t now_us)
{
	const struct failsafe_config *k = &c->cfg->failsafe;
	double full_v = 16.8; /* tunable: a full 4S Li-ion pack */
	double frac = c->battery_v > 0 ? clamp((c->battery_v - k->battery_critical_v) / (full_v - k->battery_critical_v), 0, 1)
				       : NAN;
	operator_status(&c->op, mode_name(c->mode), c->depth_valid ? c->depth_m : NAN, frac, c->fsr.action >= FSA_HOVER);
	if (operator_render_due(&c->op, now_us)) {
		operator_render(&c->op, c->fb);
		if (hal_display_present(&c->hal->display, c->fb) == -EBUSY)
			operator_invalidate(&c->op);
	}
}

static void job_depth_telemetry(struct control *c, uint64_t now_us)
{
	if (!c->depth_valid)
		return;
	mavlink_message_t msg;
	double heading = c->yaw_rad * 180 / M_PI;
	if (heading < 0)
		heading += 360;
	/* ArduSub's convention: VFR_HUD altitude is minus the depth. */
	mavlink_msg_vfr_hud_pack_status(c->mav.sysid, c->mav.compid, db_mav_tx(&c->mav), &msg, 0, 0,
					(int16_t)heading, (uint16_t)(fabs(c->surge_cmd) * 100),
					(float)-c->depth_m, (float)-c->depth_rate_m_s);
	send_msg(c, &msg);
	mavlink_msg_scaled_pressure_pack_status(c->mav.sysid, c->mav.compid, db_mav_tx(&c->mav), &msg,
						(uint32_t)(now_us / 1000), (float)(c->pressure_pa / 100.0), 0,
						isfinite(c->water_temp_c) ? (int16_t)clamp(c->water_temp_c * 100, -32767, 32767) : 0, 0);
	send_msg(c, &msg);
}

/* The surface GPS: its fix as GPS_RAW_INT, and on the console when it is gained or lost (under
 * water there is none: radio does not cross water).  A board without a GPS (-ENODEV) says nothing. */
static void job_gps(struct control *c, uint64_t now_us)
{
	struct hal_gps_fix f;
	int rc = hal_gps_read(&c->hal->gps, &f);
	if (rc == -ENODEV)
		return;
	const bool fix = rc == 0 && f.fix != HAL_GPS_NO_FIX && isfinite(f.lat_deg) && isfinite(f.lon_deg) &&
			 fabs(f.lat_deg) <= 90 && fabs(f.lon_deg) <= 180;
	const int state = rc ? 1 : fix ? 3 : 2; /* receiver lost, fix, no fix (0: not heard yet) */
	if (state != c->gps_state) {
		char text[64];
		if (state == 3)
			snprintf(text, sizeof text, "gps: %s fix %.5f %.5f", f.fix == HAL_GPS_FIX_3D ? "3D" : "2D",
				 f.lat_deg, f.lon_deg);
		else
			snprintf(text, sizeof text, "gps: %s", state == 1 ? "receiver lost" : "no fix");
		if (c->gps_state || state != 2) /* only the first "no fix" at boot is no news */
			statustext(c, state == 1 ? MAV_SEVERITY_WARNING : MAV_SEVERITY_INFO, text);
		c->gps_state = state;
	}
	mavlink_message_t msg;
	uint8_t type = rc ? GPS_FIX_TYPE_NO_GPS : !fix ? GPS_FIX_TYPE_NO_FIX :
		       f.fix == HAL_GPS_FIX_3D ? GPS_FIX_TYPE_3D_FIX : GPS_FIX_TYPE_2D_FIX;
	double hdop = fix && isfinite(f.hdop) ? clamp(f.hdop * 100, 0, 65534) : UINT16_MAX;
	mavlink_msg_gps_raw_int_pack_status(c->mav.sysid, c->mav.compid, db_mav_tx(&c->mav), &msg, now_us, type,
					    fix ? (int32_t)llround(f.lat_deg * 1e7) : 0,
					    fix ? (int32_t)llround(f.lon_deg * 1e7) : 0,
					    fix && isfinite(f.alt_m) ? (int32_t)llround(clamp(f.alt_m, -1e6, 1e6) * 1000) : 0,
					    (uint16_t)hdop, UINT16_MAX, UINT16_MAX, UINT16_MAX, UINT8_MAX, 0, 0, 0, 0, 0, 0);
	send_msg(c, &msg);
}

/* The job table: every periodic job, in execution order, with its rate (a [telemetry] key of
 * the configuration, or every tick). */
#define EVERY_TICK SIZE_MAX
static void job_loop_stats(struct control *c, uint64_t now_us);

/* The black box's telemetry snapshot (copies only; the writer thread does the I/O). */
static void job_blackbox(struct control *c, uint64_t now_us)
{
	if (!c->bb)
		return;
	struct db_bb_snapshot s;
	memset(&s, 0, sizeof s);
	s.mode = (uint32_t)c->mode;
	s.failsafe_bits = c->fsr.raised;
	s.depth_m = (float)c->depth_m;
	s.depth_target_m = (float)c->depth_target_m;
	s.roll_rad = (float)c->roll_rad;
	s.pitch_rad = (float)c->pitch_rad;
	s.yaw_rad = (float)c->yaw_rad;
	const double e[5] = {c->eff.surge, c->eff.heave, c->eff.pitch, c->eff.roll, c->eff.yaw};
	for (int i = 0; i < 5; i++)
		s.effort[i] = (float)e[i];
	for (unsigned i = 0; i < DB_LEGS; i++) {
		s.leg_angle_rad[i] = (float)c->motor[i].angle_rad;
		s.leg_target_rad[i] = (float)c->legs[i].angle_rad;
		s.leg_current_a[i] = (float)c->motor[i].current_a;
		s.leg_temp_c[i] = (float)c->motor[i].temperature_c;
	}
	s.battery_v = (float)c->battery_v;
	if (c->loop) {
		s.loop_max_ns = c->loop->tick.max_ns;
		s.loop_overruns = (uint32_t)c->loop->missed;
	}
	(void)blackbox_log_snapshot(c->bb, now_us, &s);
}

/* tunable: each job's time budget, ns (a run over it counts as an overrun in its statistics);
 * the sum stays well inside the 1 ms period on a Pentium-M class PC104. */
static const struct control_job {
	const char *name;
	void (*run)(struct control *c, uint64_t now_us);
	size_t rate_hz_offset; /* offsetof(struct control_config, ...), or EVERY_TICK */
	uint32_t budget_ns;
} jobs[] = {
	{"sensors", job_sensors, EVERY_TICK, 20000},
	{"link_rx", job_link_rx, EVERY_TICK, 100000},
	{"safety", job_safety, EVERY_TICK, 20000},
	{"modes", job_modes, EVERY_TICK, 5000},
	{"autopilot", job_autopilot, offsetof(struct control_config, autopilot_hz), 20000},
	{"gait", job_gait, EVERY_TICK, 30000},
	{"legs", job_legs, EVERY_TICK, 30000},
	{"display", job_display, offsetof(struct control_config, display_hz), 100000},
	{"heartbeat", job_heartbeat, offsetof(struct control_config, heartbeat_hz), 50000},
	{"attitude", job_attitude, offsetof(struct control_config, attitude_hz), 20000},
	{"depth", job_depth_telemetry, offsetof(struct control_config, depth_hz), 30000},
	{"loop_stats", job_loop_stats, offsetof(struct control_config, loop_stats_hz), 20000},
	{"gps", job_gps, offsetof(struct control_config, gps_hz), 20000},
	{"blackbox", job_blackbox, offsetof(struct control_config, blackbox_hz), 5000},
};
#define N_JOBS (sizeof jobs / sizeof jobs[0])

static uint32_t sat32(uint64_t v) { return v > UINT32_MAX ? UINT32_MAX : (uint32_t)v; }

/* Loop timing in telemetry: one DIVEBUDDY_LOOP_STATS per call, cycling through the jobs, then
 * the whole tick (job 255) and the wake-up latency (254), each over the interval since it was
 * last sent.  One entry per call keeps the cost of a call small and constant. */
static void job_loop_stats(struct control *c, uint64_t now_us)
{
	struct loopstats_summary s = {0}, wake = {0}, tick = {0};
	const char *name;
	uint8_t job;
	if (c->stats_cursor < N_JOBS) {
		loopstats_snapshot(&c->job_stats[c->stats_cursor], &s);
		name = jobs[c->stats_cursor].name;
		job = (uint8_t)c->stats_cursor;
	} else if (c->loop) {
		rt_loop_interval(c->loop, &wake, &tick);
		bool w = c->stats_cursor == N_JOBS + 1;
		s = w ? wake : tick;
		name = w ? "wake" : "tick";
		job = w ? 254 : 255;
		s.budget_ns = sat32(c->period_us * 1000);
	} else {
		c->stats_cursor = 0;
		return;
	}
	c->stats_cursor = c->stats_cursor + 1 >= N_JOBS + 2 ? 0 : c->stats_cursor + 1;
	char n16[16] = {0};
	memcpy(n16, name, strnlen(name, sizeof n16));
	mavlink_message_t msg;
	mavlink_msg_divebuddy_loop_stats_pack_status(c->mav.sysid, c->mav.compid, db_mav_tx(&c->mav), &msg,
						     (uint32_t)(now_us / 1000), sat32(s.count), s.min_ns, s.mean_ns,
						     s.p99_ns, s.max_ns, s.budget_ns, sat32(s.overruns), job, n16);
	send_msg(c, &msg);
}

/* ---- commands ------------------------------------------------------------------------------ */

static void ack(struct control *c, const mavlink_message_t *from, uint16_t command, uint8_t result)
{
	if (c->bb) /* every command the robot answered, with its answer */
		(void)blackbox_log_command(c->bb, c->now_us, from->msgid, from->sysid, from->compid, command, result, "");
	mavlink_message_t msg;
	mavlink_msg_command_ack_pack_status(c->mav.sysid, c->mav.compid, db_mav_tx(&c->mav), &msg,
					    command, result, 0, 0, from->sysid, from->compid);
	send_msg(c, &msg);
}

static bool for_us(const struct control *c, uint8_t sys, uint8_t comp)
{
	return (sys == 0 || sys == c->mav.sysid) && (comp == 0 || comp == c->mav.compid);
}

/* A refused operator line: counted by the caller; said at most every WIRE_REFUSED_REPORT_US, with
 * the count so far, so a flood costs the loop no more than the check. */
static void wire_refused(struct control *c, enum operator_wire_verdict v)
{
	if (c->wire_refused_told && c->now_us - c->wire_refused_told_us < WIRE_REFUSED_REPORT_US)
		return;
	c->wire_refused_told = true;
	c->wire_refused_told_us = c->now_us;
	uint64_t total = 0;
	for (unsigned i = OPERATOR_WIRE_OK + 1; i < OPERATOR_WIRE_VERDICTS; i++)
		total += c->count.operator_wire[i];
	char line[OPERATOR_TEXT_MAX + 1];
	snprintf(line, sizeof line, "vision text refused: %s (%llu)", operator_wire_verdict_name(v),
		 (unsigned long long)total);
	statustext(c, MAV_SEVERITY_WARNING, line);
}

/* Answer a refused request: the ACK (when it was a command) and the reason in words. */
static void refuse(struct control *c, const mavlink_message_t *msg, int command, const char *what,
		   const char *why)
{
	if (command >= 0)
		ack(c, msg, (uint16_t)command, MAV_RESULT_DENIED);
	char line[HAL_CONSOLE_LINE_MAX];
	snprintf(line, sizeof line, "%s refused: %s", what, why ? why : "not allowed");
	statustext(c, MAV_SEVERITY_WARNING, line);
}

static void mode_command(struct control *c, const mavlink_message_t *msg, int command, uint32_t custom_mode)
{
	const char *why = NULL;
	if (custom_mode >= CONTROL_MODE_COUNT) {
		refuse(c, msg, command, "mode change", "unknown mode number");
		return;
	}
	enum control_mode to = (enum control_mode)custom_mode;
	if (control_request_mode(c, to, &why)) {
		char what[32];
		snprintf(what, sizeof what, "mode %s", mode_name(to));
		refuse(c, msg, command, what, why);
		return;
	}
	if (command >= 0)
		ack(c, msg, (uint16_t)command, MAV_RESULT_ACCEPTED);
}

/* A motion or depth command in IDLE starts the swim: the robot moves when told to move. */
static void start_swimming(struct control *c)
{
	if (c->mode == CONTROL_MODE_IDLE && !failsafe_forbids(c, CONTROL_MODE_SWIM))
		set_mode(c, CONTROL_MODE_SWIM, "motion command");
}

/* A forward effort from any command: obeyed in SWIM and WALK (IDLE starts the swim first). */
/* A failsafe of hover or worse holds the robot where it is: motion commands from outside (the
 * vision stack's executive, a pilot) are not obeyed until it clears, whatever mode they find. */
static bool motion_held(const struct control *c) { return c->fsr.action >= FSA_HOVER; }

static void set_surge(struct control *c, double surge, uint64_t now_us)
{
	c->surge_cmd = clamp(surge, -1, 1);
	c->motion_us = now_us;
	if (c->surge_cmd != 0)
		start_swimming(c);
	if (c->mode != CONTROL_MODE_SWIM && c->mode != CONTROL_MODE_WALK)
		c->surge_cmd = 0;
}

void control_handle_message(struct control *c, const mavlink_message_t *msg, uint64_t now_us)
{
	char line[HAL_CONSOLE_LINE_MAX];
	switch (msg->msgid) {
	case MAVLINK_MSG_ID_HEARTBEAT:
		if (msg->compid == DB_MAV_COMPID_VISION && msg->sysid == c->mav.sysid) {
			c->vision_heartbeat_us = now_us;
			c->vision_seen = true;
		} else if (msg->sysid == DB_MAV_SYSID_GCS) {
			c->gcs_heartbeat_us = now_us;
			c->gcs_seen = true;
		}
		break;
	case MAVLINK_MSG_ID_COMMAND_LONG: {
		mavlink_command_long_t cmd;
		mavlink_msg_command_long_decode(msg, &cmd);
		if (!for_us(c, cmd.target_system, cmd.target_component))
			break;
		if (cmd.command == MAV_CMD_COMPONENT_ARM_DISARM) {
			bool arm = cmd.param1 > 0.5f;
			if (arm && mode_armed(c->mode)) {
				ack(c, msg, cmd.command, MAV_RESULT_ACCEPTED); /* already armed */
				break;
			}
			const char *why = NULL;
			if (control_request_mode(c, arm ? CONTROL_MODE_IDLE : CONTROL_MODE_DISARMED, &why)) {
				if (arm) {
					ack(c, msg, cmd.command, MAV_RESULT_TEMPORARILY_REJECTED);
					snprintf(line, sizeof line, "arm refused: %s", why);
					statustext(c, MAV_SEVERITY_WARNING, line);
				} else {
					ack(c, msg, cmd.command, c->mode == CONTROL_MODE_DISARMED ? MAV_RESULT_ACCEPTED
												 : MAV_RESULT_DENIED);
				}
				break;
			}
			ack(c, msg, cmd.command, MAV_RESULT_ACCEPTED);
		} else if (cmd.command == MAV_CMD_DO_SET_MODE) {
			/* Floats from outside: range-checked before any conversion (an out-of-range
			 * float-to-integer conversion is undefined). */
			bool flag_ok = isfinite(cmd.param1) && cmd.param1 >= 0 && cmd.param1 < 256 &&
				       ((unsigned)cmd.param1 & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED);
			if (!flag_ok || !isfinite(cmd.param2) || cmd.param2 < 0 || cmd.param2 >= 256) {
				refuse(c, msg, cmd.command, "mode change", "custom mode flag and number expected");
				break;
			}
			mode_command(c, msg, cmd.command, (uint32_t)cmd.param2);
		} else {
			c->count.commands_refused++;
			ack(c, msg, cmd.command, MAV_RESULT_UNSUPPORTED);
		}
		break;
	}
	case MAVLINK_MSG_ID_SET_MODE: {
		mavlink_set_mode_t sm;
		mavlink_msg_set_mode_decode(msg, &sm);
		if (sm.target_system != c->mav.sysid)
			break;
		mode_command(c, msg, -1, sm.custom_mode);
		break;
	}
	case MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED: {
		mavlink_set_position_target_local_ned_t sp;
		mavlink_msg_set_position_target_local_ned_decode(msg, &sp);
		if (!for_us(c, sp.target_system, sp.target_component) ||
		    (sp.type_mask & POSITION_TARGET_TYPEMASK_Z_IGNORE) || !isfinite(sp.z))
			break;
		double target = clamp(sp.z, 0, c->cfg->max_depth_m);
		if (c->fsr.action >= FSA_SURFACE && target > 0)
			break; /* surfacing on a failsafe: no deeper target until it clears */
		if (fabs(target - c->depth_target_m) > 0.05) {
			snprintf(line, sizeof line, "depth target %.2f m", target);
			console(c, line);
		}
		c->depth_target_m = target;
		if (target > 0)
			start_swimming(c);
		break;
	}
	case MAVLINK_MSG_ID_MANUAL_CONTROL: {
		mavlink_manual_control_t mc;
		mavlink_msg_manual_control_decode(msg, &mc);
		if (mc.target != 0 && mc.target != c->mav.sysid)
			break;
		if (motion_held(c)) {
			c->count.commands_refused++;
			c->yaw_rate_cmd = 0;
			c->surge_cmd = 0;
			break;
		}
		c->yaw_rate_cmd = clamp(mc.r / 1000.0, -1, 1) * c->cfg->yaw_rate_max_rad_s;
		set_surge(c, mc.x / 1000.0, now_us);
		break;
	}
	case MAVLINK_MSG_ID_SET_ATTITUDE_TARGET: {
		mavlink_set_attitude_target_t at;
		mavlink_msg_set_attitude_target_decode(msg, &at);
		if (!for_us(c, at.target_system, at.target_component))
			break;
		if (motion_held(c)) {
			c->count.commands_refused++;
			break;
		}
		if (!(at.type_mask & ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE)) {
			double q[4] = {at.q[0], at.q[1], at.q[2], at.q[3]}, r, p, y;
			double n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
			if (!isfinite(n) || n < 0.5)
				break;
			for (int i = 0; i < 4; i++)
				q[i] /= n;
			quat_to_euler(q, &r, &p, &y);
			c->roll_target_rad = clamp(r, -0.5, 0.5);
			c->pitch_target_rad = clamp(p, -0.8, 0.8);
			c->yaw_target_rad = y;
			c->attitude_target = true;
		}
		if (!(at.type_mask & ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE) && isfinite(at.body_yaw_rate)) {
			c->yaw_rate_cmd = clamp(at.body_yaw_rate, -c->cfg->yaw_rate_max_rad_s, c->cfg->yaw_rate_max_rad_s);
			c->motion_us = now_us;
		}
		if (!(at.type_mask & ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE) && isfinite(at.thrust)) {
			set_surge(c, at.thrust, now_us); /* thrust is the forward effort (a swimmer has no throttle) */
		}
		break;
	}
	case MAVLINK_MSG_ID_DIVEBUDDY_OPERATOR_TEXT: {
		mavlink_divebuddy_operator_text_t ot;
		mavlink_msg_divebuddy_operator_text_decode(msg, &ot); /* copies at most the message */
		if (!for_us(c, ot.target_system, ot.target_component))
			break;
		/* MAVLink 2 trims trailing zeros, so a short payload is normal (the decoder fills
		 * zeros back in); a longer one is not this dialect's message. */
		enum operator_wire_verdict v = msg->len > MAVLINK_MSG_ID_DIVEBUDDY_OPERATOR_TEXT_LEN
						       ? OPERATOR_WIRE_BAD_LENGTH
						       : operator_wire_check(ot.kind, ot.text, sizeof ot.text);
		c->count.operator_wire[v]++;
		if (v != OPERATOR_WIRE_OK) {
			wire_refused(c, v);
			break;
		}
		char text[sizeof ot.text + 1];
		memcpy(text, ot.text, sizeof ot.text);
		text[sizeof ot.text] = '\0';
		operator_say(c, (enum operator_kind)ot.kind, operator_kind_severity((enum operator_kind)ot.kind), text);
		break;
	}
	default:
		break;
	}
}

/* ---- lifecycle ----------------------------------------------------------------------------- */

int control_init(struct control *c, const struct db_robot *robot, const struct control_config *cfg,
		 struct hal_board *hal, const uint8_t *key, uint64_t unix_time_us)
{
	memset(c, 0, sizeof *c);
	c->robot = robot;
	c->cfg = cfg;
	c->hal = hal;
	c->period_us = (uint64_t)llround(1e6 / cfg->rate_hz);
	int rc = db_mav_init(&c->mav, DB_MAV_SYSID, DB_MAV_COMPID_CONTROL, 0, key, cfg->allow_unsigned,
			     unix_time_us);
	if (rc)
		return rc;
	(void)db_mav_accept(&c->mav, DB_MAV_SYSID_GCS);
	pid_init(&c->depth_pid, &cfg->depth_pid);
	pid_init(&c->roll_pid, &cfg->roll_pid);
	pid_init(&c->pitch_pid, &cfg->pitch_pid);
	pid_init(&c->yaw_pid, &cfg->yaw_pid);
	failsafe_init(&c->fs, &cfg->failsafe);
	operator_init(&c->op, cfg->display_hz);
	double rest[DB_LEGS] = {0};
	if (gait_init(&c->gait, &cfg->gait.gait, rest) || leg_control_init(&c->leg, &cfg->gait.leg, robot))
		return -EINVAL;
	_Static_assert(N_JOBS <= sizeof c->job_period / sizeof c->job_period[0], "job table");
	for (unsigned i = 0; i < N_JOBS; i++) {
		double r = 0;
		if (jobs[i].rate_hz_offset != EVERY_TICK)
			memcpy(&r, (const char *)cfg + jobs[i].rate_hz_offset, sizeof r);
		c->job_period[i] = r > 0 ? (uint32_t)fmax(1, llround(cfg->rate_hz / r)) : 1;
		c->job_countdown[i] = 1; /* every job runs on the first tick */
		if (jobs[i].run == job_autopilot)
			c->autopilot_dt_s = (double)(c->period_us * c->job_period[i]) * 1e-6;
		loopstats_init(&c->job_stats[i], jobs[i].budget_ns);
	}
	c->mode = CONTROL_MODE_BOOT;
	c->battery_v = NAN;
	c->hull_pressure_pa = c->hull_temp_c = NAN;
	for (unsigned i = 0; i < DB_LEGS; i++)
		(void)hal_motor_disable(&hal->motor, i);
	return 0;
}

void control_tick(struct control *c, uint64_t now_us)
{
	c->now_us = now_us;
	c->tick_dt_s = elapsed_s(c->ticked ? now_us - c->last_tick_us : 0, (double)c->period_us * 1e-6);
	uint64_t t0 = hal_clock_now_ns(&c->hal->clock);
	for (unsigned i = 0; i < N_JOBS; i++) {
		if (--c->job_countdown[i])
			continue; /* a job of period p runs on ticks 0, p, 2p, ... */
		c->job_countdown[i] = c->job_period[i];
		jobs[i].run(c, now_us);
		uint64_t t1 = hal_clock_now_ns(&c->hal->clock);
		loopstats_add(&c->job_stats[i], sat32(t1 - t0));
		t0 = t1;
	}
	c->last_tick_us = now_us;
	c->ticked = true;
	c->count.ticks++;
}

void control_stop(struct control *c)
{
	set_mode(c, CONTROL_MODE_DISARMED, "shutdown");
}
