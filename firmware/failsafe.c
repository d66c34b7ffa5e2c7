/* SPDX-License-Identifier: Apache-2.0 */
#include "failsafe.h"

#include <math.h>
#include <string.h>

const struct failsafe_info failsafe_table[FS_COUNT] = {
	[FS_VISION_LOST] = {"vision_lost", FSA_HOVER, false, "no vision heartbeat for vision_timeout_s"},
	[FS_VISION_LOST_LONG] = {"vision_lost_long", FSA_SURFACE, false,
				 "no vision heartbeat for vision_timeout_s + vision_surface_s"},
	[FS_GCS_LOST] = {"gcs_lost", FSA_WARN, false, "a ground station went silent for gcs_timeout_s"},
	[FS_PILOT_INPUT] = {"pilot_input", FSA_NEUTRAL, false, "no motion command for command_timeout_s", true},
	[FS_LEAK] = {"leak", FSA_SURFACE, true, "leak line asserted"},
	[FS_DRIVE] = {"drive", FSA_SURFACE, false, "a drive faulted or silent for drive_timeout_s"},
	[FS_DRIVES_LOST] = {"drives_lost", FSA_STOP_ALL, true, "more than max_failed_drives drives failed"},
	[FS_IMU] = {"imu", FSA_SURFACE, false, "IMU invalid, implausible or stale for imu_timeout_s"},
	[FS_DEPTH_SENSOR] = {"depth_sensor", FSA_SURFACE_OPEN_LOOP, false,
			     "depth invalid, out of range, stale for depth_timeout_s or stuck for depth_stuck_s"},
	[FS_BATTERY_LOW] = {"battery_low", FSA_SURFACE, false, "battery below battery_low_v for battery_low_s"},
	[FS_BATTERY_CRITICAL] = {"battery_critical", FSA_SURFACE, true,
				 "battery below battery_critical_v for battery_critical_s"},
	[FS_DEPTH_LIMIT] = {"depth_limit", FSA_SURFACE, false, "deeper than depth_limit_m"},
	[FS_TEMPERATURE] = {"temperature", FSA_SURFACE, false, "a drive winding above temp_limit_c"},
	[FS_ATTITUDE] = {"attitude", FSA_SURFACE, false, "|roll| or |pitch| beyond attitude_limit_deg for attitude_s"},
	[FS_OVERRUN] = {"overrun", FSA_SURFACE_OPEN_LOOP, false, "overrun_limit missed periods within overrun_window_s"},
	[FS_KILL] = {"kill", FSA_KILL, true, "kill switch pulled"},
	[FS_HULL_PRESSURE] = {"hull_pressure", FSA_SURFACE, false,
			      "hull pressure above surface_pressure_pa + hull_pressure_rise_pa for hull_pressure_s"},
	[FS_HULL_TEMP] = {"hull_temp", FSA_SURFACE, false, "hull air above hull_temp_limit_c for hull_temp_s"},
	[FS_HULL_SENSOR] = {"hull_sensor", FSA_WARN, false, "hull sensor invalid or stale for hull_timeout_s"},
	[FS_BATTERY_SENSOR] = {"battery_sensor", FSA_WARN, false,
			       "no battery measurement for battery_timeout_s: the battery failsafes are blind"},
};

const char *failsafe_action_name(enum failsafe_action a)
{
	static const char *const n[] = {"none", "warn", "neutral", "hover", "surface", "surface open-loop",
					"stop all", "kill"};
	return (unsigned)a < sizeof n / sizeof n[0] ? n[a] : "?";
}

void failsafe_init(struct failsafe *f, const struct failsafe_config *cfg)
{
	memset(f, 0, sizeof *f);
	f->cfg = *cfg;
}

static bool older(uint64_t now_us, uint64_t then_us, double limit_s)
{
	return now_us > then_us && (double)(now_us - then_us) > limit_s * 1e6;
}

/* The trigger of each failsafe, this tick (before its delay), as bit 1 << id.  Every trigger
 * is evaluated every tick. */
static uint32_t triggers(const struct failsafe *f, const struct failsafe_inputs *in, uint8_t *failed_legs)
{
	const struct failsafe_config *k = &f->cfg;
	const uint64_t now = in->now_us;
	const bool armed = in->armed;
	uint32_t t = 0;
#define TRIG(id, cond) (t |= (uint32_t)(bool)(cond) << (id))
	/* Vision: silence counts from its last heartbeat, or from arming if it never spoke while
	 * the robot was armed (vision_heartbeat_us is then the arming time). */
	TRIG(FS_VISION_LOST, armed && older(now, in->vision_heartbeat_us, k->vision_timeout_s));
	TRIG(FS_VISION_LOST_LONG,
	     armed && older(now, in->vision_heartbeat_us, k->vision_timeout_s + k->vision_surface_s));
	TRIG(FS_GCS_LOST, in->gcs_seen && older(now, in->gcs_heartbeat_us, k->gcs_timeout_s));
	TRIG(FS_PILOT_INPUT, armed && in->motion_active && older(now, in->motion_cmd_us, k->command_timeout_s));
	TRIG(FS_LEAK, in->leak);
	uint8_t failed = 0;
	if (armed)
		for (unsigned i = 0; i < DB_LEGS; i++)
			if (older(now, in->drive_ok_us[i], k->drive_timeout_s))
				failed |= (uint8_t)(1u << i);
	*failed_legs = failed;
	unsigned nfailed = failed | f->failed_legs; /* popcount of 8 bits, without libgcc's call */
	nfailed = nfailed - ((nfailed >> 1) & 0x55u);
	nfailed = (nfailed & 0x33u) + ((nfailed >> 2) & 0x33u);
	nfailed = (nfailed + (nfailed >> 4)) & 0x0fu;
	TRIG(FS_DRIVE, nfailed > 0);
	TRIG(FS_DRIVES_LOST, (int)nfailed > k->max_failed_drives);
	TRIG(FS_IMU, armed && !in->imu_ok && older(now, in->imu_ok_us, k->imu_timeout_s));
	TRIG(FS_DEPTH_SENSOR, armed && !in->depth_ok && older(now, in->depth_ok_us, k->depth_timeout_s));
	bool have_v = in->battery_v > 0;
	TRIG(FS_BATTERY_LOW, armed && have_v && in->battery_v < k->battery_low_v);
	TRIG(FS_BATTERY_CRITICAL, armed && have_v && in->battery_v < k->battery_critical_v);
	/* Without a measurement the two above can never fire: say so rather than stay silent. */
	TRIG(FS_BATTERY_SENSOR, armed && k->battery_timeout_s > 0 && older(now, in->battery_ok_us, k->battery_timeout_s));
	TRIG(FS_DEPTH_LIMIT, armed && in->depth_ok && in->depth_m > k->depth_limit_m);
	TRIG(FS_TEMPERATURE, armed && in->max_drive_temp_c > k->temp_limit_c);
	TRIG(FS_ATTITUDE, armed && in->imu_ok &&
				  (fabs(in->roll_rad) > k->attitude_limit_rad || fabs(in->pitch_rad) > k->attitude_limit_rad));
	TRIG(FS_OVERRUN, armed && in->overrun_alarm);
	TRIG(FS_KILL, in->kill);
	/* The last valid hull sample judges the hull even once the sensor goes stale: a hull that
	 * was overheating when its sensor died is not trusted to have cooled (NaN: never read). */
	TRIG(FS_HULL_PRESSURE, armed && in->hull_pressure_pa > k->hull_pressure_max_pa);
	TRIG(FS_HULL_TEMP, armed && in->hull_temp_c > k->hull_temp_limit_c);
	TRIG(FS_HULL_SENSOR, armed && !in->hull_ok && older(now, in->hull_ok_us, k->hull_timeout_s));
#undef TRIG
	return t;
}

/* How long a trigger must hold before its failsafe is raised. */
static double delay_s(const struct failsafe_config *k, enum failsafe_id id)
{
	switch (id) {
	case FS_BATTERY_LOW: return k->battery_low_s;
	case FS_BATTERY_CRITICAL: return k->battery_critical_s;
	case FS_ATTITUDE: return k->attitude_s;
	case FS_HULL_PRESSURE: return k->hull_pressure_s;
	case FS_HULL_TEMP: return k->hull_temp_s;
	default: return 0;
	}
}

void failsafe_update(struct failsafe *f, const struct failsafe_inputs *in, struct failsafe_result *out)
{
	uint8_t failed;
	const uint32_t t = triggers(f, in, &failed);
	const uint64_t now = in->now_us;
	const uint32_t before = f->raised;
	/* An untriggered failsafe forgets when its trigger was true; one neither triggered nor
	 * raised has nothing else to do, so only the others (few, normally none) take the full
	 * evaluation below. */
	if (!t)
		memset(f->true_since_us, 0, sizeof f->true_since_us);
	else
		for (unsigned id = 0; id < FS_COUNT; id++)
			f->true_since_us[id] &= -(uint64_t)((t >> id) & 1);
	for (uint32_t todo = t | f->raised; todo; todo &= todo - 1) {
		unsigned id = (unsigned)__builtin_ctz(todo);
		uint32_t bit = 1u << id;
		if (t & bit) {
			f->false_since_us[id] = 0;
			if (!f->true_since_us[id])
				f->true_since_us[id] = now ? now : 1;
			if (!(f->raised & bit) && !older(now, f->true_since_us[id], delay_s(&f->cfg, id)) &&
			    delay_s(&f->cfg, id) > 0)
				continue;
			f->raised |= bit;
		} else {
			/* raised, trigger gone (true_since_us already cleared above) */
			if (failsafe_table[id].latched)
				continue;
			if (!f->false_since_us[id])
				f->false_since_us[id] = now ? now : 1;
			if (failsafe_table[id].routine || older(now, f->false_since_us[id], f->cfg.clear_s) ||
			    f->cfg.clear_s <= 0)
				f->raised &= ~bit;
		}
	}
	/* A failed leg stays stopped until disarmed: a drive that flickers back is not trusted. */
	if (in->armed)
		f->failed_legs |= failed;
	out->raised = f->raised;
	out->newly_raised = f->raised & ~before;
	out->newly_cleared = before & ~f->raised;
	out->failed_legs = f->failed_legs;
	out->action = FSA_NONE;
	for (uint32_t r = f->raised; r; r &= r - 1) {
		unsigned id = (unsigned)__builtin_ctz(r);
		if (failsafe_table[id].action > out->action)
			out->action = failsafe_table[id].action;
	}
	if (f->raised & (1u << FS_TEMPERATURE))
		f->temp_warned = true;
}

void failsafe_disarmed(struct failsafe *f, const struct failsafe_inputs *in)
{
	uint8_t failed;
	struct failsafe_inputs idle = *in;
	idle.armed = false;
	const uint32_t t = triggers(f, &idle, &failed);
	for (unsigned id = 0; id < FS_COUNT; id++)
		if (!(t & (1u << id))) {
			f->raised &= ~(1u << id);
			f->true_since_us[id] = 0;
		}
	f->failed_legs = 0;
}
