/* SPDX-License-Identifier: Apache-2.0 */
#include "gait.h"

#include <errno.h>
#include <math.h>
#include <string.h>

/* A state counts as arrived (gait_transition_done) within these. */
#define DONE_TOL_RAD 1e-3
#define DONE_TOL_RAD_S 1e-3
/* Walk: |yaw| above which a still robot turns in place, and below which it stops turning so. */
#define WALK_SPIN_IN_YAW 0.1
#define WALK_SPIN_OUT_YAW 0.05

enum source { SRC_ZERO, SRC_WATER, SRC_WALK };

static void set_psi(struct gait *g, unsigned i, double psi);

static double clamp(double v, double lo, double hi)
{
	return v > hi ? hi : v < lo ? lo : v;
}

static double slew(double cur, double target, double max_step)
{
	return cur + clamp(target - cur, -max_step, max_step);
}

/* fmin and fmax as glibc computes them on x86-64 (minsd/maxsd, the non-NaN operand otherwise),
 * without the library call: the real-time path uses them several times per leg per tick. */
static inline double min2(double a, double b)
{
	return a < b || b != b ? a : b;
}

static inline double max2(double a, double b)
{
	return a > b || b != b ? a : b;
}

/*
 * The wraps below take the library call only far from the range the loop lives in: within it
 * the results are x or x -+ 2 pi, which fmod/remainder compute exactly and so does the one
 * subtraction (Sterbenz: the operands are within a factor 2), so the fast paths are bit-identical.
 */
static inline double wrap_2pi(double a)
{
	if (a >= 0 && a < 2 * M_PI)
		return a;
	if (a >= 2 * M_PI && a < 12.0) /* < 4 pi */
		return a - 2 * M_PI;
	if (a < 0 && a > -6.0) /* > -2 pi: fmod returns a */
		return a + 2 * M_PI;
	a = fmod(a, 2 * M_PI);
	return a < 0 ? a + 2 * M_PI : a;
}

/* remainder(x, 2 pi): in [-pi, pi] (ties go to the even quotient 0, as remainder's). */
static inline double rem_2pi(double x)
{
	if (x >= -M_PI && x <= M_PI)
		return x;
	if (x > M_PI && x < 9.0) /* < 3 pi: quotient 1 */
		return x - 2 * M_PI;
	if (x < -M_PI && x > -9.0)
		return x + 2 * M_PI;
	return remainder(x, 2 * M_PI);
}

/* floor(v) for v >= 0 (or NaN): truncation is floor there, and exact below 2^52. */
static inline double floor_nonneg(double v)
{
	return v < 0x1p52 ? (double)(long long)v : floor(v);
}

/* target moved to the turn nearest ref: a leg never unwinds a turn to reach an angle. */
static double nearest_turn(double target, double ref)
{
	return ref + rem_2pi(target - ref);
}

/*
 * Rate- and acceleration-limited tracking of target: the velocity heads for the fastest one that
 * can still stop at the target (the discrete form of sqrt(2 a |e|), and |e| / dt so the last step
 * lands on it), and changes by at most a dt per step.  A state faster than vmax (after a capture) brakes at abrake.
 */
static inline void track2(double *x, double *v, double target, double vmax, double amax, double abrake,
			  double dt)
{
	double e = target - *x, ae = fabs(e);
	if (e == 0 && *v == 0)
		return; /* arrived and at rest: what the steps below compute too */
	/*
	 * Braking from v in steps v, v - a dt, ..., v - m a dt (x += v dt each) covers
	 * dt ((m + 1) v - a dt m (m + 1) / 2), m = floor(n) with a dt^2 n (n + 1) / 2 = |e|: the
	 * largest v that lands on the target, never past it.
	 */
	double adt = amax * dt;
	double m = floor_nonneg(0.5 * (sqrt(1 + 8 * ae / (adt * dt)) - 1));
	double vd = min2(vmax, ae / ((m + 1) * dt) + adt * m / 2);
	if (e < 0)
		vd = -vd;
	double a = fabs(*v) > vmax ? max2(amax, abrake) : amax;
	*v += clamp(vd - *v, -a * dt, a * dt);
	*x += *v * dt;
}

static int fore_aft(unsigned leg)
{
	return leg == DB_LEG_FL || leg == DB_LEG_FR ? 1 : leg == DB_LEG_HL || leg == DB_LEG_HR ? -1 : 0;
}

static enum source source_of(enum gait_kind k)
{
	return k == GAIT_ZERO ? SRC_ZERO : k == GAIT_WALK ? SRC_WALK : SRC_WATER;
}

static const struct gait_osc_config *osc_of(const struct gait *g, enum gait_kind k)
{
	switch (k) {
	case GAIT_SWIM:
		return &g->cfg.swim;
	case GAIT_HOVER:
		return &g->cfg.hover;
	case GAIT_SURFACE:
		return &g->cfg.surface;
	default:
		return NULL;
	}
}

const char *gait_name(enum gait_kind kind)
{
	static const char *const names[GAIT_KINDS] = {"rest", "zero", "swim", "hover", "surface", "walk"};
	return (unsigned)kind < GAIT_KINDS ? names[kind] : "?";
}

/* ---- configuration ------------------------------------------------------------------------- */

static bool pos(double v)
{
	return isfinite(v) && v > 0;
}

static const char *check_osc(const struct gait_osc_config *o, const char *what_f, const char *what_a,
			     const char *what_p)
{
	if (!pos(o->frequency_hz))
		return what_f;
	if (!(o->amplitude_max_rad >= 0 && o->amplitude_max_rad <= M_PI / 2))
		return what_a;
	for (unsigned i = 0; i < DB_LEGS; i++)
		if (!isfinite(o->phase_rad[i]))
			return what_p;
	return NULL;
}

const char *gait_config_check(const struct gait_config *c)
{
	const char *why;
	for (unsigned i = 0; i < DB_LEGS; i++)
		if (!isfinite(c->rest_angle_rad[i]))
			return "rest angle_rad: not finite";
	if (!pos(c->zero_speed_rad_s) || !pos(c->zero_accel_rad_s2) || !pos(c->zero_tolerance_rad))
		return "zero: speed, accel and tolerance must be > 0";
	if ((why = check_osc(&c->swim, "swim frequency_hz > 0", "swim amplitude_max_rad in [0, pi/2]",
			     "swim phase_rad")))
		return why;
	if ((why = check_osc(&c->hover, "hover frequency_hz > 0", "hover amplitude_max_rad in [0, pi/2]",
			     "hover phase_rad")))
		return why;
	if ((why = check_osc(&c->surface, "surface frequency_hz > 0",
			     "surface amplitude_max_rad in [0, pi/2]", "surface phase_rad")))
		return why;
	if (!(c->swim.bias >= 0 && c->swim.bias <= 1) || !(c->hover.bias >= 0 && c->hover.bias <= 1))
		return "swim/hover bias in [0, 1]";
	if (!(c->hover.surge_scale >= 0 && c->hover.surge_scale <= 1))
		return "hover surge_scale in [0, 1]";
	if (!pos(c->surface.keel) || !(c->surface.margin_rad >= 0 && c->surface.margin_rad < M_PI / 4))
		return "surface: keel > 0, margin_rad in [0, pi/4)";
	if (!(c->pitch_gain >= 0 && c->roll_gain >= 0 && c->yaw_gain >= 0) ||
	    !isfinite(c->pitch_gain + c->roll_gain + c->yaw_gain))
		return "water: pitch/roll/yaw gains >= 0";
	if (!pos(c->frequency_rate_hz_s) || !pos(c->amplitude_rate_rad_s) || !pos(c->amplitude_accel_rad_s2) ||
	    !pos(c->offset_rate_rad_s) || !pos(c->offset_accel_rad_s2) || !pos(c->phase_rate_rad_s) ||
	    !pos(c->phase_gain_1_s))
		return "water: rates, accelerations and the phase gain must be > 0";
	if (!pos(c->brake_accel_rad_s2) || !pos(c->capture_rate_rad_s) || !pos(c->capture_accel_rad_s2) ||
	    !pos(c->hold_accel_rad_s2))
		return "transition: rates and accelerations must be > 0";
	if (!pos(c->walk_period_s))
		return "walk period_s > 0";
	if (!(c->walk_duty > 0 && c->walk_duty < 1))
		return "walk duty in (0, 1)";
	if (!pos(c->walk_sweep_rad) || !(c->walk_sweep_max_rad >= c->walk_sweep_rad) ||
	    !(c->walk_sweep_max_rad < 2 * M_PI))
		return "walk: 0 < sweep_rad <= sweep_max_rad < 2 pi";
	if (!isfinite(c->walk_offset_rad) || fabs(c->walk_offset_rad) > M_PI / 2)
		return "walk offset_rad in [-pi/2, pi/2]";
	if (!(c->walk_smoothing >= 0 && c->walk_smoothing <= fmin(c->walk_duty, 1 - c->walk_duty)))
		return "walk smoothing in [0, min(duty, 1 - duty)]";
	if (!(c->walk_turn_gain >= 0 && c->walk_turn_gain <= 1))
		return "walk turn_gain in [0, 1]";
	if (!(c->walk_spin_gain >= 0 && c->walk_spin_gain <= 2) ||
	    !(c->walk_spin_below_surge >= 0 && c->walk_spin_below_surge < 1))
		return "walk: spin_gain in [0, 2], spin_below_surge in [0, 1)";
	for (unsigned i = 0; i < DB_LEGS; i++)
		if (!(c->walk_phase[i] >= 0 && c->walk_phase[i] < 1))
			return "walk phase: cycles in [0, 1)";
	if (!pos(c->walk_clock_accel_hz_s) || !pos(c->walk_sweep_rate_rad_s) || !pos(c->walk_sweep_accel_rad_s2))
		return "walk: clock_accel, sweep_rate and sweep_accel must be > 0";
	return NULL;
}

/* ---- thrust redistribution over the enabled legs ------------------------------------------- */

static double basis(unsigned leg, unsigned k)
{
	return k == 0 ? 1.0 : k == 1 ? (double)db_leg_side(leg) : (double)fore_aft(leg);
}

/* Inverse of the symmetric n x n (n <= 3) matrix a; false when (nearly) singular. */
static bool invert(unsigned n, double a[3][3], double inv[3][3])
{
	if (n == 1) {
		if (fabs(a[0][0]) < 1e-9)
			return false;
		inv[0][0] = 1 / a[0][0];
		return true;
	}
	if (n == 2) {
		double det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
		if (fabs(det) < 1e-9)
			return false;
		inv[0][0] = a[1][1] / det;
		inv[0][1] = -a[0][1] / det;
		inv[1][0] = -a[1][0] / det;
		inv[1][1] = a[0][0] / det;
		return true;
	}
	double c00 = a[1][1] * a[2][2] - a[1][2] * a[2][1];
	double c01 = a[1][2] * a[2][0] - a[1][0] * a[2][2];
	double c02 = a[1][0] * a[2][1] - a[1][1] * a[2][0];
	double det = a[0][0] * c00 + a[0][1] * c01 + a[0][2] * c02;
	if (fabs(det) < 1e-9)
		return false;
	inv[0][0] = c00 / det;
	inv[1][0] = c01 / det;
	inv[2][0] = c02 / det;
	inv[0][1] = (a[0][2] * a[2][1] - a[0][1] * a[2][2]) / det;
	inv[1][1] = (a[0][0] * a[2][2] - a[0][2] * a[2][0]) / det;
	inv[2][1] = (a[0][1] * a[2][0] - a[0][0] * a[2][1]) / det;
	inv[0][2] = (a[0][1] * a[1][2] - a[0][2] * a[1][1]) / det;
	inv[1][2] = (a[0][2] * a[1][0] - a[0][0] * a[1][2]) / det;
	inv[2][2] = (a[0][0] * a[1][1] - a[0][1] * a[1][0]) / det;
	return true;
}

/*
 * m[j][i]: how much of leg i's raw thrust leg j produces.  Enabled legs keep their own; a disabled
 * leg's is spread over the enabled ones by the minimum-norm change that keeps its projections on
 * the first nb basis functions (1, side, fore-aft); fewer when the enabled legs cannot span them.
 */
static void build_mix(double m[DB_LEGS][DB_LEGS], const struct gait_leg *legs, unsigned nb)
{
	memset(m, 0, sizeof(double) * DB_LEGS * DB_LEGS);
	for (unsigned j = 0; j < DB_LEGS; j++)
		if (legs[j].enabled)
			m[j][j] = 1;
	for (unsigned n = nb; n >= 1; n--) {
		double a[3][3] = {{0}}, inv[3][3];
		for (unsigned j = 0; j < DB_LEGS; j++)
			if (legs[j].enabled)
				for (unsigned r = 0; r < n; r++)
					for (unsigned c = 0; c < n; c++)
						a[r][c] += basis(j, r) * basis(j, c);
		if (!invert(n, a, inv))
			continue;
		for (unsigned i = 0; i < DB_LEGS; i++) {
			if (legs[i].enabled)
				continue;
			for (unsigned j = 0; j < DB_LEGS; j++) {
				if (!legs[j].enabled)
					continue;
				double s = 0;
				for (unsigned r = 0; r < n; r++)
					for (unsigned c = 0; c < n; c++)
						s += basis(j, r) * inv[r][c] * basis(i, c);
				m[j][i] = s;
			}
		}
		return;
	}
}

static void rebuild(struct gait *g)
{
	build_mix(g->mix_x, g->leg, 2); /* surge force, yaw moment */
	build_mix(g->mix_z, g->leg, 3); /* heave force, roll and pitch moments */
	g->mix_identity = true;
	for (unsigned i = 0; i < DB_LEGS; i++)
		g->mix_identity = g->mix_identity && g->leg[i].enabled;
	for (unsigned s = 0; s < 2; s++) {
		unsigned n = 0;
		for (unsigned i = 0; i < DB_LEGS; i++)
			n += g->leg[i].enabled && (db_leg_side(i) > 0) == (s == 0);
		g->side_comp[s] = n ? 3.0 / n : 1.0;
	}
}

/* ---- walk: the Buehler clock --------------------------------------------------------------- */

/*
 * Turn travelled since touch-down L(q) at clock phase q in [0, 1) (the leg angle is the touch-down
 * angle minus L), with dL/dq and dL/dS.  Stance [0, duty) at S / duty rad per cycle, recirculation
 * at (2 pi - S) / (1 - duty); each step between the two speeds is a raised-cosine ramp of width w
 * centred on it, whose integral equals the step's, so L(0) = 0, L(duty) = S and L(1) = 2 pi except
 * within w / 2 of the switch points.
 */
static void walk_ramp(double ds, double dds_ds, double u, double w, double *l, double *dl_dq, double *dl_ds)
{
	double x = M_PI * u / w;
	double half = u > w / 2;
	double r = u / 2 - w / (2 * M_PI) * sin(x) - (half ? u - w / 2 : 0);
	*l += ds * r;
	*dl_dq += ds * (0.5 - 0.5 * cos(x) - half);
	*dl_ds += dds_ds * r;
}

static void walk_shape(const struct gait_config *c, double q, double s, double *l, double *dl_dq,
		       double *dl_ds)
{
	double d = c->walk_duty, w = c->walk_smoothing;
	double st = s / d, sw = (2 * M_PI - s) / (1 - d);
	double dst = 1 / d, dsw = -1 / (1 - d);
	if (q < d) {
		*l = st * q;
		*dl_dq = st;
		*dl_ds = q / d;
	} else {
		*l = s + sw * (q - d);
		*dl_dq = sw;
		*dl_ds = 1 - (q - d) / (1 - d);
	}
	if (w <= 0)
		return;
	double u = q - (d - w / 2);
	if (u >= 0 && u <= w)
		walk_ramp(sw - st, dsw - dst, u, w, l, dl_dq, dl_ds);
	u = q < w / 2 ? q + w / 2 : q > 1 - w / 2 ? q - 1 + w / 2 : -1;
	if (u >= 0)
		walk_ramp(st - sw, dst - dsw, u, w, l, dl_dq, dl_ds);
}

/*
 * Walk angle and velocity of leg i without its correction.  The turn travelled since a reference
 * touch-down, unwrapped, is L(frac x) + 2 pi floor(x) at phase x: x = clock + psi running forward,
 * x = duty - (clock + psi) running backward (side_dir -1), so the angle, base - that, is
 * continuous in the clock whichever way it runs.
 */
static void walk_leg(const struct gait *g, unsigned i, double *angle, double *vel)
{
	const struct gait_config *c = &g->cfg;
	unsigned s = db_leg_side(i) > 0 ? 0 : 1;
	const int dir = g->side_dir[s];
	double x = g->clock + c->walk_phase[i];
	if (dir < 0)
		x = c->walk_duty - x; /* in (duty - 2, duty] */
	double turn = x >= 1 ? 1 : x < 0 ? (x < -1 ? -2 : -1) : 0;
	double l, dl_dq, dl_ds;
	walk_shape(c, x - turn, g->sweep_rad[s], &l, &dl_dq, &dl_ds);
	*angle = g->leg[i].walk_base_rad - 2 * M_PI * turn + M_PI / 2 + c->walk_offset_rad +
		 g->sweep_rad[s] / 2 - l;
	*vel = -dl_dq * dir * g->clock_rate_hz + (0.5 - dl_ds) * g->sweep_rate_rad_s[s];
}

/* ---- captures: the gait taking over continues each leg's last angle and velocity ----------- */

static void capture(struct gait *g, unsigned i, enum source src)
{
	struct gait_leg *l = &g->leg[i];
	double a = g->last[i].angle_rad, v = g->last[i].velocity_rad_s;
	switch (src) {
	case SRC_ZERO:
		l->z_rad = a;
		l->z_rate_rad_s = v;
		l->z_target_rad = nearest_turn(g->cfg.rest_angle_rad[i], a);
		break;
	case SRC_WATER:
		l->amp_rad = l->amp_rate_rad_s = 0;
		l->off_rad = a;
		l->off_rate_rad_s = v;
		break;
	case SRC_WALK: {
		double wa, wv;
		l->walk_base_rad = 0;
		walk_leg(g, i, &wa, &wv);
		l->walk_base_rad = 2 * M_PI * round((a - wa) / (2 * M_PI));
		l->corr_rad = a - (wa + l->walk_base_rad);
		l->corr_rate_rad_s = v - wv;
		break;
	}
	}
}

static void start(struct gait *g, enum gait_kind kind)
{
	enum source from = source_of(g->kind), to = source_of(kind);
	g->kind = kind;
	g->done = false;
	if (from == to)
		return;
	if (to == SRC_WALK) {
		/* The clock and sweeps did not run meanwhile: start them from rest. */
		g->clock_rate_hz = 0;
		g->sweep_rate_rad_s[0] = g->sweep_rate_rad_s[1] = 0;
	}
	for (unsigned i = 0; i < DB_LEGS; i++)
		if (g->leg[i].enabled)
			capture(g, i, to);
}

/* ---- lifecycle ----------------------------------------------------------------------------- */

int gait_init(struct gait *g, const struct gait_config *cfg, const double start_angle_rad[DB_LEGS])
{
	if (!cfg || gait_config_check(cfg))
		return -EINVAL;
	for (unsigned i = 0; i < DB_LEGS; i++)
		if (!isfinite(start_angle_rad[i]))
			return -EINVAL;
	memset(g, 0, sizeof *g);
	g->cfg = *cfg;
	g->kind = GAIT_ZERO;
	g->pending = GAIT_KINDS;
	g->frequency_hz = cfg->swim.frequency_hz;
	g->sweep_rad[0] = g->sweep_rad[1] = cfg->walk_sweep_rad;
	g->side_dir[0] = g->side_dir[1] = 1;
	for (unsigned i = 0; i < DB_LEGS; i++) {
		g->side[i] = db_leg_side(i);
		g->fb[i] = fore_aft(i);
		set_psi(g, i, cfg->swim.phase_rad[i]);
		g->leg[i].enabled = true;
		g->leg[i].phase_rad = wrap_2pi(cfg->swim.phase_rad[i]);
		g->leg[i].omega_rad_s = 2 * M_PI * g->frequency_hz;
		g->last[i].angle_rad = start_angle_rad[i];
		g->last[i].velocity_rad_s = 0;
		capture(g, i, SRC_ZERO);
	}
	rebuild(g);
	return 0;
}

int gait_set(struct gait *g, enum gait_kind kind)
{
	if ((unsigned)kind >= GAIT_KINDS)
		return -EINVAL;
	if (!g->zeroed && kind != GAIT_ZERO) {
		g->pending = kind;
		return 0;
	}
	if (kind == GAIT_ZERO)
		g->pending = GAIT_KINDS;
	if (kind != g->kind)
		start(g, kind);
	return 0;
}

int gait_set_leg_enabled(struct gait *g, unsigned leg, bool on)
{
	if (leg >= DB_LEGS)
		return -EINVAL;
	struct gait_leg *l = &g->leg[leg];
	if (on == l->enabled)
		return 0;
	l->enabled = on;
	if (on) {
		capture(g, leg, source_of(g->kind));
	} else {
		l->z_rad = g->last[leg].angle_rad;
		l->z_rate_rad_s = g->last[leg].velocity_rad_s;
	}
	rebuild(g);
	g->done = false;
	return 0;
}

enum gait_kind gait_current(const struct gait *g)
{
	return g->kind;
}

bool gait_transition_done(const struct gait *g)
{
	return g->done;
}

bool gait_zeroed(const struct gait *g)
{
	return g->zeroed;
}

/* ---- one tick ------------------------------------------------------------------------------ */

static double effort(double v)
{
	return isfinite(v) ? clamp(v, -1, 1) : 0;
}

static bool step_zero(struct gait *g, double dt)
{
	const struct gait_config *c = &g->cfg;
	bool done = true;
	for (unsigned i = 0; i < DB_LEGS; i++) {
		struct gait_leg *l = &g->leg[i];
		if (!l->enabled)
			continue;
		track2(&l->z_rad, &l->z_rate_rad_s, l->z_target_rad, c->zero_speed_rad_s, c->zero_accel_rad_s2,
		       c->brake_accel_rad_s2, dt);
		g->last[i] = (struct leg_target){l->z_rad, l->z_rate_rad_s};
		done = done && fabs(l->z_rad - l->z_target_rad) < c->zero_tolerance_rad &&
		       fabs(l->z_rate_rad_s) < DONE_TOL_RAD_S;
	}
	return done;
}

static void set_psi(struct gait *g, unsigned i, double psi)
{
	g->psi_rad[i] = psi;
	g->psi_cos[i] = cos(psi);
	g->psi_sin[i] = sin(psi);
}

/*
 * cos and sin of leg i's phase phi_i from those of the master phase phi: phi_i stays within a
 * small d of phi + psi_i (the phase loop pulls it there), so it is the rotation of phi by the
 * cached psi_i and then by d, whose cos and sin are short series (|d| <= PHASE_SERIES_MAX: first
 * dropped terms below 2e-17).  Far from it (a new gait's phases) the library computes them.
 */
#define PHASE_SERIES_MAX 0.03
static void leg_cos_sin(struct gait *g, unsigned i, double psi, double phi, double cphi, double sphi,
			double phi_i, double *c, double *s)
{
	if (psi != g->psi_rad[i])
		set_psi(g, i, psi);
	double d = rem_2pi(phi_i - phi - psi);
	if (!(fabs(d) <= PHASE_SERIES_MAX)) {
		*c = cos(phi_i);
		*s = sin(phi_i);
		return;
	}
	double d2 = d * d;
	double cd = 1 - d2 * (0.5 - d2 * (1.0 / 24 - d2 * (1.0 / 720)));
	double sd = d * (1 - d2 * (1.0 / 6 - d2 * (1.0 / 120 - d2 * (1.0 / 5040))));
	double cp = cphi * g->psi_cos[i] - sphi * g->psi_sin[i];
	double sp = sphi * g->psi_cos[i] + cphi * g->psi_sin[i];
	*c = cp * cd - sp * sd;
	*s = sp * cd + cp * sd;
}

/* a and b are the same double, -0 and +0 apart (atan2 tells them apart). */
static inline bool same_bits(double a, double b)
{
	return memcmp(&a, &b, sizeof a) == 0;
}

/*
 * A leg's thrust vector (x, z) into its amplitude and offset targets.  The result depends on the
 * gait and (x, z) alone, so the leg keeps the last one (struct gait_aim) and this runs only when
 * they change: the autopilot updates the efforts at its own rate (control.ini autopilot_hz, 100 Hz)
 * while the gait runs at 1 kHz, and the libm calls here are most of a tick's arithmetic.
 * hypot and atan2 stay exact: the trackers and the amplitude's clamp at 0 amplify even a 1-ulp
 * change of their targets into visible trajectory differences.
 */
static void aim(const struct gait_osc_config *o, enum gait_kind kind, double x, double z, struct gait_aim *m)
{
	m->kind = kind;
	m->x = x;
	m->z = z;
	m->pointed = true;
	if (kind == GAIT_SURFACE) {
		m->off_rad = atan2(o->keel, x); /* in (0, pi): below the horizontal */
		double amp = min2(o->amplitude_max_rad * min2(1, fabs(x)),
				  min2(m->off_rad - o->margin_rad, M_PI - o->margin_rad - m->off_rad));
		m->amp_rad = max2(0, amp);
		return;
	}
	double mag = hypot(x, z);
	m->amp_rad = o->amplitude_max_rad * min2(1, mag);
	m->pointed = mag > 1e-6;
	m->off_rad = m->pointed ? atan2(z, x) : 0;
}

static bool step_water(struct gait *g, const struct gait_cmd *cmd, double dt)
{
	const struct gait_config *c = &g->cfg;
	const struct gait_osc_config *o = osc_of(g, g->kind);
	const struct gait_osc_config *ph = o ? o : &c->swim; /* REST keeps the swim phases */
	double f_target = o ? o->frequency_hz : g->frequency_hz;
	g->frequency_hz = slew(g->frequency_hz, f_target, c->frequency_rate_hz_s * dt);
	double w = 2 * M_PI * g->frequency_hz;
	g->phase_rad = wrap_2pi(g->phase_rad + w * dt);
	const double phi = g->phase_rad, cphi = cos(phi), sphi = sin(phi);

	/* The mixer: a thrust vector per leg, then the redistribution of the disabled legs' share. */
	double tx[DB_LEGS], tz[DB_LEGS];
	const double yaw = c->yaw_gain * cmd->yaw;
	if (g->kind == GAIT_SURFACE) {
		for (unsigned i = 0; i < DB_LEGS; i++) {
			tx[i] = cmd->surge + yaw * g->side[i];
			tz[i] = 0;
		}
	} else if (o) {
		const double surge = cmd->surge * (g->kind == GAIT_HOVER ? o->surge_scale : 1.0);
		const double pitch = c->pitch_gain * cmd->pitch, roll = c->roll_gain * cmd->roll;
		for (unsigned i = 0; i < DB_LEGS; i++) {
			tx[i] = surge - g->fb[i] * o->bias + yaw * g->side[i];
			tz[i] = cmd->heave + pitch * g->fb[i] + roll * g->side[i];
		}
	} else {
		for (unsigned i = 0; i < DB_LEGS; i++)
			tx[i] = tz[i] = 0;
	}
	bool done = fabs(g->frequency_hz - f_target) < 1e-9;
	for (unsigned i = 0; i < DB_LEGS; i++) {
		struct gait_leg *l = &g->leg[i];
		if (!l->enabled)
			continue;
		double x = 0, z = 0;
		if (g->mix_identity) { /* the sum below with one 1 and zeros: 0 + t keeps its +0 */
			x += tx[i];
			z += tz[i];
		} else {
			for (unsigned j = 0; j < DB_LEGS; j++) {
				x += g->mix_x[i][j] * tx[j];
				z += g->mix_z[i][j] * tz[j];
			}
		}
		double amp_t, off_t;
		if (!o) {
			amp_t = 0;
			off_t = c->rest_angle_rad[i];
		} else {
			struct gait_aim *m = &l->aim;
			if (!(m->kind == g->kind && same_bits(m->x, x) && same_bits(m->z, z)))
				aim(o, g->kind, x, z, m);
			amp_t = m->amp_rad;
			/* No direction to point at: keep the current offset. */
			off_t = m->pointed ? m->off_rad : l->off_rad;
		}
		off_t = nearest_turn(off_t, l->off_rad);

		double err = rem_2pi(g->phase_rad + ph->phase_rad[i] - l->phase_rad);
		double want = clamp(c->phase_gain_1_s * err, -c->phase_rate_rad_s, c->phase_rate_rad_s);
		l->phase_corr_rad_s = slew(l->phase_corr_rad_s, want, c->phase_gain_1_s * c->phase_rate_rad_s * dt);
		l->omega_rad_s = w + l->phase_corr_rad_s;
		l->phase_rad = wrap_2pi(l->phase_rad + l->omega_rad_s * dt);
		track2(&l->amp_rad, &l->amp_rate_rad_s, amp_t, c->amplitude_rate_rad_s, c->amplitude_accel_rad_s2,
		       c->brake_accel_rad_s2, dt);
		if (l->amp_rad < 0) { /* a landing overshoot of at most a dt^2 */
			l->amp_rad = 0;
			l->amp_rate_rad_s = fmax(0, l->amp_rate_rad_s);
		}
		track2(&l->off_rad, &l->off_rate_rad_s, off_t, c->offset_rate_rad_s, c->offset_accel_rad_s2,
		       c->brake_accel_rad_s2, dt);
		double cs, sn;
		leg_cos_sin(g, i, ph->phase_rad[i], phi, cphi, sphi, l->phase_rad, &cs, &sn);
		g->last[i].angle_rad = l->amp_rad * cs + l->off_rad;
		g->last[i].velocity_rad_s = -l->amp_rad * l->omega_rad_s * sn + l->amp_rate_rad_s * cs +
					    l->off_rate_rad_s;
		done = done && fabs(l->amp_rad - amp_t) < DONE_TOL_RAD && fabs(l->off_rad - off_t) < DONE_TOL_RAD &&
		       fabs(l->amp_rate_rad_s) < DONE_TOL_RAD_S && fabs(l->off_rate_rad_s) < DONE_TOL_RAD_S &&
		       (l->amp_rad < DONE_TOL_RAD || fabs(err) < DONE_TOL_RAD);
	}
	return done;
}

/* Walk: turn in place or not (with hysteresis), the sides' directions that asks for, and the
 * clock rate. */
static double walk_plan(struct gait *g, const struct gait_cmd *cmd, int dir[2])
{
	const struct gait_config *c = &g->cfg;
	const double below = c->walk_spin_below_surge, ayaw = fabs(cmd->yaw), asurge = fabs(cmd->surge);
	if (g->spinning)
		g->spinning = asurge <= 1.5 * below && ayaw >= WALK_SPIN_OUT_YAW && c->walk_spin_gain > 0;
	else
		g->spinning = asurge < below && ayaw > WALK_SPIN_IN_YAW && c->walk_spin_gain > 0;
	if (!g->spinning) {
		dir[0] = dir[1] = 1;
		return cmd->surge / c->walk_period_s;
	}
	dir[0] = cmd->yaw > 0 ? 1 : -1; /* nose right: the left side forward, the right side back */
	dir[1] = -dir[0];
	return c->walk_spin_gain * ayaw / c->walk_period_s;
}

static bool step_walk(struct gait *g, const struct gait_cmd *cmd, double dt)
{
	const struct gait_config *c = &g->cfg;
	int dir[2];
	double rate_t = walk_plan(g, cmd, dir);
	bool turning = dir[0] != g->side_dir[0] || dir[1] != g->side_dir[1];
	if (turning && g->clock_rate_hz == 0) {
		/* At rest: the sides that change direction take their legs over like a new gait. */
		for (unsigned s = 0; s < 2; s++) {
			if (dir[s] == g->side_dir[s])
				continue;
			g->side_dir[s] = dir[s];
			for (unsigned i = 0; i < DB_LEGS; i++)
				if (g->leg[i].enabled && (db_leg_side(i) > 0) == (s == 0))
					capture(g, i, SRC_WALK);
		}
		turning = false;
	}
	if (turning)
		rate_t = 0; /* stop the clock first */
	g->clock_rate_hz = slew(g->clock_rate_hz, rate_t, c->walk_clock_accel_hz_s * dt);
	bool done = fabs(g->clock_rate_hz - rate_t) < 1e-9 && !turning;
	for (unsigned s = 0; s < 2; s++) {
		double side = s == 0 ? 1 : -1;
		double yaw = g->spinning ? 0 : cmd->yaw; /* spinning: both sides stride the same */
		double want = clamp(c->walk_sweep_rad * (1 + side * c->walk_turn_gain * yaw) * g->side_comp[s],
				    0, c->walk_sweep_max_rad);
		track2(&g->sweep_rad[s], &g->sweep_rate_rad_s[s], want, c->walk_sweep_rate_rad_s,
		       c->walk_sweep_accel_rad_s2, c->brake_accel_rad_s2, dt);
		done = done && fabs(g->sweep_rad[s] - want) < DONE_TOL_RAD;
	}
	g->clock += g->clock_rate_hz * dt;
	double turns = floor(g->clock); /* one cycle is one turn of every leg */
	if (turns != 0) {
		g->clock -= turns;
		for (unsigned i = 0; i < DB_LEGS; i++)
			g->leg[i].walk_base_rad -= 2 * M_PI * turns * g->side_dir[db_leg_side(i) > 0 ? 0 : 1];
	}
	for (unsigned i = 0; i < DB_LEGS; i++) {
		struct gait_leg *l = &g->leg[i];
		if (!l->enabled)
			continue;
		double a, v;
		walk_leg(g, i, &a, &v);
		track2(&l->corr_rad, &l->corr_rate_rad_s, 0, c->capture_rate_rad_s, c->capture_accel_rad_s2,
		       c->brake_accel_rad_s2, dt);
		g->last[i].angle_rad = a + l->corr_rad;
		g->last[i].velocity_rad_s = v + l->corr_rate_rad_s;
		done = done && fabs(l->corr_rad) < DONE_TOL_RAD && fabs(l->corr_rate_rad_s) < DONE_TOL_RAD_S;
	}
	return done;
}

/* A disabled leg: its velocity ramps to zero, then it stays where it stopped. */
static void step_parked(struct gait *g, double dt)
{
	double dv = g->cfg.hold_accel_rad_s2 * dt;
	for (unsigned i = 0; i < DB_LEGS; i++) {
		struct gait_leg *l = &g->leg[i];
		if (l->enabled)
			continue;
		l->z_rate_rad_s = slew(l->z_rate_rad_s, 0, dv);
		l->z_rad += l->z_rate_rad_s * dt;
		g->last[i] = (struct leg_target){l->z_rad, l->z_rate_rad_s};
	}
}

void gait_step(struct gait *g, const struct gait_cmd *cmd, double dt_s, struct leg_target out[DB_LEGS])
{
	if (dt_s > 0 && isfinite(dt_s)) {
		struct gait_cmd c = {0};
		if (cmd)
			c = (struct gait_cmd){effort(cmd->surge), effort(cmd->heave), effort(cmd->pitch),
					      effort(cmd->roll), effort(cmd->yaw)};
		switch (source_of(g->kind)) {
		case SRC_ZERO:
			g->done = step_zero(g, dt_s);
			break;
		case SRC_WATER:
			g->done = step_water(g, &c, dt_s);
			break;
		case SRC_WALK:
			g->done = step_walk(g, &c, dt_s);
			break;
		}
		step_parked(g, dt_s);
		if (g->kind == GAIT_ZERO && g->done && !g->zeroed) {
			g->zeroed = true;
			if (g->pending != GAIT_KINDS) {
				enum gait_kind k = g->pending;
				g->pending = GAIT_KINDS;
				start(g, k);
			}
		}
	}
	memcpy(out, g->last, sizeof g->last);
}
