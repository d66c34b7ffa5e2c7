/* SPDX-License-Identifier: Apache-2.0 */
#include "leg.h"

#include <errno.h>
#include <math.h>
#include <string.h>

static double clamp(double v, double lo, double hi)
{
	return v > hi ? hi : v < lo ? lo : v;
}

const char *leg_config_check(const struct leg_config *c)
{
	if (!(c->kp >= 0 && c->kd_s >= 0) || !isfinite(c->kp + c->kd_s))
		return "leg kp and kd_s >= 0";
	if (!(c->correction_max_rad >= 0) || !isfinite(c->correction_max_rad))
		return "leg correction_max_rad >= 0";
	if (!(c->velocity_ff_gain >= 0 && c->velocity_ff_gain <= 1))
		return "leg velocity_ff_gain in [0, 1]";
	if (!(c->velocity_limit_rad_s > 0) || !(c->torque_limit_n_m > 0))
		return "leg velocity_limit_rad_s and torque_limit_n_m > 0";
	if (!c->continuous)
		for (unsigned i = 0; i < DB_LEGS; i++)
			if (!isfinite(c->angle_min_rad[i]) || !isfinite(c->angle_max_rad[i]) ||
			    !(c->angle_min_rad[i] < c->angle_max_rad[i]))
				return "leg angle_min_rad < angle_max_rad, finite, for every leg";
	return NULL;
}

int leg_control_init(struct leg_control *l, const struct leg_config *cfg, const struct db_robot *robot)
{
	if (!cfg || !robot || leg_config_check(cfg))
		return -EINVAL;
	if (!(robot->motor_max_speed_rad_s > 0) || !(robot->motor_max_torque_n_m > 0) ||
	    !(robot->motor_kp_n_m_rad > 0) || !(robot->motor_kd_n_m_s_rad >= 0))
		return -EINVAL;
	memset(l, 0, sizeof *l);
	l->cfg = *cfg;
	l->cfg.velocity_limit_rad_s = fmin(cfg->velocity_limit_rad_s, robot->motor_max_speed_rad_s);
	l->cfg.torque_limit_n_m = fmin(cfg->torque_limit_n_m, robot->motor_max_torque_n_m);
	l->drive_kp_n_m_rad = robot->motor_kp_n_m_rad;
	l->drive_kd_n_m_s_rad = robot->motor_kd_n_m_s_rad;
	return 0;
}

/* Into the leg's angle range; flags when it had to. */
static double limit_angle(const struct leg_control *l, unsigned leg, double a, unsigned *flags)
{
	if (l->cfg.continuous)
		return a;
	double c = clamp(a, l->cfg.angle_min_rad[leg], l->cfg.angle_max_rad[leg]);
	if (c != a)
		*flags |= LEG_CLAMP_ANGLE;
	return c;
}

unsigned leg_control_step(struct leg_control *l, unsigned leg, const struct leg_target *t,
			  const struct hal_motor_state *meas, double dt_s, struct hal_motor_cmd *out)
{
	if (leg >= DB_LEGS)
		return LEG_INVALID;
	const struct leg_config *c = &l->cfg;
	const double vmax = c->velocity_limit_rad_s, tmax = c->torque_limit_n_m;
	unsigned flags = 0;
	bool meas_ok = isfinite(meas->angle_rad) && isfinite(meas->velocity_rad_s);

	if (meas_ok && meas->status != HAL_MOTOR_ENABLED) {
		/* Track the limp leg so that enabling it does not yank it to an old setpoint. */
		l->setpoint_rad[leg] = meas->angle_rad;
		l->primed[leg] = true;
		*out = (struct hal_motor_cmd){meas->angle_rad, 0, tmax};
		return l->flags[leg] = LEG_NOT_ENABLED;
	}
	if (!meas_ok || !isfinite(t->angle_rad) || !isfinite(t->velocity_rad_s) || !(dt_s >= 0) ||
	    !isfinite(dt_s)) {
		double hold = l->primed[leg] ? l->setpoint_rad[leg] : meas_ok ? meas->angle_rad : 0;
		*out = (struct hal_motor_cmd){hold, 0, tmax};
		return l->flags[leg] = LEG_INVALID;
	}
	if (!l->primed[leg]) {
		l->setpoint_rad[leg] = meas->angle_rad;
		l->primed[leg] = true;
	}

	/* 1-2: target into range, feed-forward. */
	unsigned before = flags;
	double target = limit_angle(l, leg, t->angle_rad, &flags);
	double target_vel = flags != before ? 0 : t->velocity_rad_s;
	double ff = c->velocity_ff_gain * target_vel;
	if (fabs(ff) > vmax) {
		ff = clamp(ff, -vmax, vmax);
		flags |= LEG_CLAMP_VELOCITY;
	}

	/* 3: outer PD on the measured state. */
	double corr = c->kp * (target - meas->angle_rad) + c->kd_s * (target_vel - meas->velocity_rad_s);
	if (fabs(corr) > c->correction_max_rad) {
		corr = clamp(corr, -c->correction_max_rad, c->correction_max_rad);
		flags |= LEG_CLAMP_CORRECTION;
	}
	double sp = target + corr;

	/* 4: the torque the drive would ask for: first the damping part, then the position part. */
	const double kp_d = l->drive_kp_n_m_rad, kd_d = l->drive_kd_n_m_s_rad;
	if (kd_d > 0 && fabs(kd_d * (ff - meas->velocity_rad_s)) > tmax) {
		ff = clamp(ff, meas->velocity_rad_s - tmax / kd_d, meas->velocity_rad_s + tmax / kd_d);
		flags |= LEG_CLAMP_TORQUE;
	}
	double damp = kd_d * (ff - meas->velocity_rad_s);
	double lo = meas->angle_rad + (-tmax - damp) / kp_d, hi = meas->angle_rad + (tmax - damp) / kp_d;
	if (sp < lo || sp > hi) {
		sp = clamp(sp, lo, hi);
		flags |= LEG_CLAMP_TORQUE;
	}

	/* 5: rate of the setpoint. */
	double step = vmax * dt_s, d = sp - l->setpoint_rad[leg];
	if (fabs(d) > step) {
		sp = l->setpoint_rad[leg] + copysign(step, d);
		flags |= LEG_CLAMP_RATE;
	}

	/* 6: the setpoint itself into range; no feed-forward pushing out of it. */
	double lim = limit_angle(l, leg, sp, &flags);
	if ((lim - sp) * ff < 0)
		ff = 0;
	sp = lim;

	l->setpoint_rad[leg] = sp;
	*out = (struct hal_motor_cmd){sp, ff, tmax};
	return l->flags[leg] = flags;
}
