/* SPDX-License-Identifier: Apache-2.0 */
/*
 * Gaits: from a body command (surge, heave, pitch, roll, yaw) to an angle and velocity setpoint
 * per leg, at the loop rate, with every change continuous in angle and velocity.
 *
 * Angles follow db_robot.h: 0 = flipper points straight back, +pi/2 = straight down, pi = forward;
 * legs FL ML HL FR MR HR; db_leg_side() = +1 for the left legs.  Angles are multi-turn (the walk
 * gait turns the legs full circles and the drive's angle is not wrapped), so a setpoint may be any
 * real number; the gait never asks a leg to unwind a turn.
 *
 * Command convention (struct gait_cmd), normalised efforts in [-1, 1] (values outside are
 * clamped, non-finite ones read as 0).  Body FRD as in MAVLink / ArduSub for the rotations;
 * heave positive UP as ArduSub's throttle (MANUAL_CONTROL z above neutral) and the depth loop:
 *   surge  + forward                              (body x forward)
 *   heave  + up                                    (against gravity)
 *   pitch  + nose up                               (FRD pitch)
 *   roll   + right side down                       (FRD roll)
 *   yaw    + nose right, clockwise seen from above (FRD yaw; heading increases)
 *
 * Water gaits (REST, SWIM, HOVER, SURFACE): six oscillators,
 *     angle_i = A_i cos(phi_i) + offset_i,   phi_i' = 2 pi f + kappa_i,
 * phi the master phase (integrated from the slewed frequency f, never jumps), psi_i the gait's
 * per-leg phase and kappa_i -> clamp(phase_gain (phi + psi_i - phi_i), +-phase_rate), itself
 * slewed at phase_gain * phase_rate per second (so a new gait's phases never jump the velocity).  A flipper pushes toward its root: pointing back (0) thrusts forward, down
 * (+pi/2) thrusts up, forward (pi) backward, up (-pi/2) down (sim/physics.cpp).  The mixer gives
 * each leg a thrust vector in the body x-z plane
 *     tx_i = surge + bias_i + yaw_gain * yaw * side_i
 *     tz_i = heave + pitch_gain * pitch * fb_i + roll_gain * roll * side_i
 * (fb = +1 front, 0 middle, -1 hind; bias = -b front, 0 middle, +b hind so the front legs push back
 * and the hind legs forward and their surge cancels when surge = 0, as swim.c did) and points the
 * leg at it: offset_i = atan2(tz_i, tx_i), A_i = amplitude_max * min(1, |t_i|) (saturation keeps
 * the direction).  HOVER is the same mixer with its own bias, amplitude and frequency and surge
 * scaled by hover surge_scale (0 = station keeping ignores surge).  SURFACE keeps the flippers
 * below the hull: tz = keel (a constant downward tilt), heave, pitch and roll are ignored, and
 * A_i is cut so that offset +- A stays in [margin, pi - margin] (once its transition is done).
 * REST: amplitude 0, offset = the rest pose.  Frequency, amplitude, offset and phase are slewed:
 * amplitude and offset by a rate- AND acceleration-limited tracker, so their derivatives (which
 * enter the velocity setpoint) never jump either.
 *
 * WALK: RHex's Buehler clock.  A clock p in cycles runs at surge / period_s (slewed; negative walks
 * backward); leg i at q = p + psi_i (cycles) is in stance for q in [0, duty): it turns slowly from
 * pi/2 + offset + sweep/2 to pi/2 + offset - sweep/2 (through straight down, foot moving back),
 * then recirculates fast through back, up and forward for the rest of the turn, always in the
 * decreasing-angle sense.  The speed steps at touch-down and lift-off are smoothed by raised-cosine
 * ramps `smoothing` cycles wide, so the walk's velocity is continuous too.  Alternating tripods:
 * psi = 0 for FL HL MR, 0.5 for ML FR HR.  Turning: the stance sweep per side is
 * sweep * (1 +- turn_gain * yaw) (the left side strides longer for yaw > 0, nose right), slewed.
 * heave, pitch and roll are ignored.  Turning in place (|surge| < spin_below_surge, |yaw| > 0.1;
 * hysteresis: out above 1.5x that surge or below |yaw| 0.05): the sides run in opposite senses, as
 * RHex does, at clock rate spin_gain * |yaw| / period_s.  A leg of a side running backward is at
 * q_r = duty - q (the mirror of its forward phase about the stance centre), so its stance comes
 * at the same time as its tripod partners' on the other side and sweeps the same arc the other
 * way, pushing that side backward; it recirculates in the increasing-angle sense.  A side changes
 * direction only once the clock has slewed to rest; its legs are then captured like a gait
 * change (a correction that decays within the capture limits), so the change is continuous too.
 *
 * ZERO (leg zeroing, where gait_init starts): each leg moves from its start angle to the rest pose
 * (the nearest turn of it) at most zero speed_rad_s, then gait_zeroed() is true.  A gait_set()
 * before that is deferred until zeroing ends.
 *
 * Transitions: gait_set() never blends two outputs.  The gait that takes over captures each leg's
 * last angle and velocity into its own state (water: A = 0, offset = angle, offset rate =
 * velocity; walk: a per-leg correction = angle - clock angle, rate likewise, that then decays to 0;
 * zero: the tracker's position and velocity), so the first setpoint after a switch is the
 * continuation of the last, and the rate/acceleration limits carry it to the new gait.  A state
 * moving faster than its rate limit after a capture is braked at brake_accel_rad_s2.  Hence, for
 * every pair of gaits and every command step: |d angle| per tick <= V dt and |d velocity| per tick
 * <= a dt with V and a sums of the configured rates and accelerations (test/unit/gait_test.cpp
 * derives them).
 *
 * Failed legs: gait_set_leg_enabled(g, i, false) parks leg i: its velocity setpoint ramps to 0 at
 * hold_accel_rad_s2 and its angle then stays put (no motion) until it is enabled again, when it is
 * captured back into the running gait.  Water gaits redistribute its thrust over the enabled legs:
 * the minimum-norm change of their thrust vectors that keeps the total surge force and yaw moment
 * (x components, basis 1 and side) and the total heave force, roll and pitch moments (z components,
 * basis 1, side and fore-aft) -- so its tripod partners and side neighbours push harder, within
 * their saturation.  Walk lengthens the stance sweep of the side that lost a leg by 3 / (legs left
 * on that side), up to sweep_max_rad.
 *
 * No allocation, no I/O, no clock: gait_step is a pure function of the state, the command and dt.
 */
#ifndef FW_GAIT_H
#define FW_GAIT_H

#include <stdbool.h>
#include <stddef.h>

#include "db_robot.h"

#ifdef __cplusplus
extern "C" {
#endif

enum gait_kind {
	GAIT_REST,    /* legs held at the rest pose */
	GAIT_ZERO,    /* leg zeroing: from where they are to the rest pose, slowly; then done */
	GAIT_SWIM,    /* six oscillators and the thrust mixer */
	GAIT_HOVER,   /* station keeping: front/hind surge cancels, responds to heave/pitch/roll/yaw */
	GAIT_SURFACE, /* swimming at the surface: flippers kept below the hull, surge and yaw only */
	GAIT_WALK,    /* Buehler clock, alternating tripods, turning by per-side sweep */
	GAIT_KINDS
};

/* Normalised efforts in [-1, 1]; signs in the comment at the top of this file. */
struct gait_cmd {
	double surge, heave, pitch, roll, yaw;
};

/* What a leg should do this tick: velocity_rad_s is the exact derivative of the angle trajectory. */
struct leg_target {
	double angle_rad, velocity_rad_s;
};

/* An oscillating water gait.  Fields a gait does not use are ignored (see the config file). */
struct gait_osc_config {
	double frequency_hz;
	double amplitude_max_rad;
	double phase_rad[DB_LEGS];  /* psi_i */
	double bias;                /* SWIM, HOVER: front legs back / hind legs forward, thrust fraction */
	double surge_scale;         /* HOVER: surge command multiplier (SWIM: 1) */
	double keel;                /* SURFACE: downward thrust tilt, fraction (offset = atan2(keel, tx)) */
	double margin_rad;          /* SURFACE: flippers stay this far below the horizontal */
};

struct gait_config {
	double rest_angle_rad[DB_LEGS];
	/* zeroing */
	double zero_speed_rad_s, zero_accel_rad_s2, zero_tolerance_rad;
	/* water gaits */
	struct gait_osc_config swim, hover, surface;
	double pitch_gain, roll_gain, yaw_gain;       /* thrust fraction per unit command */
	double frequency_rate_hz_s;                   /* tunable: slew limits of the oscillators */
	double amplitude_rate_rad_s, amplitude_accel_rad_s2;
	double offset_rate_rad_s, offset_accel_rad_s2;
	double phase_rate_rad_s, phase_gain_1_s;      /* psi changes: at most rate, gain on the error */
	/* transitions and failed legs */
	double brake_accel_rad_s2;                    /* a captured state faster than its limit */
	double capture_rate_rad_s, capture_accel_rad_s2; /* walk: the capture correction decays so */
	double hold_accel_rad_s2;                     /* a disabled leg stops so */
	/* walk */
	double walk_period_s;          /* one clock cycle at |surge| = 1 */
	double walk_duty;              /* stance fraction of the cycle, (0, 1) */
	double walk_sweep_rad;         /* stance sweep at yaw 0 */
	double walk_sweep_max_rad;     /* cap of a side's sweep (turning, a lost leg) */
	double walk_offset_rad;        /* stance centre relative to straight down, + = forward */
	double walk_smoothing;         /* cycles: width of the speed ramps, <= min(duty, 1 - duty) */
	double walk_turn_gain;         /* per-side sweep change per unit yaw, fraction */
	double walk_spin_gain;         /* turning in place: clock rate per unit |yaw|, of 1 / period_s */
	double walk_spin_below_surge;  /* turn in place while |surge| is below this */
	double walk_phase[DB_LEGS];    /* psi_i in cycles [0, 1) */
	double walk_clock_accel_hz_s;  /* clock rate slew */
	double walk_sweep_rate_rad_s, walk_sweep_accel_rad_s2;
};

/* The last thrust vector a water gait aimed a leg at, and the targets it gave (gait.c aim()). */
struct gait_aim {
	enum gait_kind kind;                  /* GAIT_REST (never aimed) = none yet */
	double x, z;
	double amp_rad, off_rad;
	bool pointed;                         /* |(x, z)| > 0: off_rad is a direction */
};

/* Runtime state of one leg (read-only outside gait.c; tests look at it). */
struct gait_leg {
	/* water oscillator */
	double phase_rad, omega_rad_s;        /* phi_i in [0, 2 pi), its rate */
	double phase_corr_rad_s;              /* omega_i - 2 pi f: pulls phi_i to phi + psi_i */
	double amp_rad, amp_rate_rad_s;
	double off_rad, off_rate_rad_s;
	/* walk: angle = base + clock shape + correction */
	double walk_base_rad, corr_rad, corr_rate_rad_s;
	/* zero tracker, also the parked state of a disabled leg */
	double z_rad, z_rate_rad_s, z_target_rad;
	struct gait_aim aim;
	bool enabled;
};

struct gait {
	struct gait_config cfg;
	enum gait_kind kind;          /* running (ZERO until zeroed) */
	enum gait_kind pending;       /* asked for before zeroing ended; GAIT_KINDS = none */
	bool zeroed, done;
	double phase_rad, frequency_hz;   /* master oscillator */
	double clock, clock_rate_hz;      /* walk clock in cycles [0, 1) and its rate */
	double sweep_rad[2], sweep_rate_rad_s[2]; /* [0] left, [1] right */
	int side_dir[2];                  /* walk: +1 a side's legs turn forward (angle decreasing), -1 back */
	bool spinning;                    /* walk: turning in place (the sides' directions opposite) */
	double mix_x[DB_LEGS][DB_LEGS], mix_z[DB_LEGS][DB_LEGS]; /* thrust redistribution */
	double side_comp[2];              /* walk: sweep factor of a side that lost legs */
	bool mix_identity;                /* all legs enabled: mix_x and mix_z are the identity */
	double side[DB_LEGS], fb[DB_LEGS]; /* db_leg_side and fore-aft (+1 front, 0, -1 hind) */
	double psi_rad[DB_LEGS], psi_cos[DB_LEGS], psi_sin[DB_LEGS]; /* cos/sin of the phases psi_i */
	struct gait_leg leg[DB_LEGS];
	struct leg_target last[DB_LEGS];  /* the previous tick's output */
};

/*
 * Check a configuration; NULL when usable, else a static string saying which field is wrong.
 */
const char *gait_config_check(const struct gait_config *cfg);

/*
 * Start in GAIT_ZERO from the legs' measured angles (all legs enabled).
 * @retval 0
 * @retval -EINVAL cfg fails gait_config_check, or a start angle is not finite
 */
int gait_init(struct gait *g, const struct gait_config *cfg, const double start_angle_rad[DB_LEGS]);

/*
 * Switch to kind; the change is continuous (see the top of this file).  Before zeroing has ended
 * a kind other than GAIT_ZERO is remembered and started when it ends (the latest one wins).
 * Asking for the running kind does nothing.
 * @retval 0
 * @retval -EINVAL kind out of range
 */
int gait_set(struct gait *g, enum gait_kind kind);

/*
 * Advance by dt_s with command cmd (NULL = all zero) and write the six setpoints.  dt_s <= 0 or
 * not finite: nothing advances and out repeats the last setpoints.
 */
void gait_step(struct gait *g, const struct gait_cmd *cmd, double dt_s, struct leg_target out[DB_LEGS]);

enum gait_kind gait_current(const struct gait *g);
/* The running gait's state has reached what the last command asked for (targets, phases, clock). */
bool gait_transition_done(const struct gait *g);
/* Zeroing has ended once since gait_init. */
bool gait_zeroed(const struct gait *g);

/*
 * Drop (on = false) or restore a leg; see "Failed legs" above.
 * @retval 0
 * @retval -EINVAL leg out of range
 */
int gait_set_leg_enabled(struct gait *g, unsigned leg, bool on);

/* "rest" ... "walk"; "?" out of range. */
const char *gait_name(enum gait_kind kind);

#ifdef __cplusplus
}
#endif
#endif
