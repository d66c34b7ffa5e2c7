// SPDX-License-Identifier: Apache-2.0
//
// The mode table (firmware/modes.c) and the failsafe table (firmware/failsafe.c) as pure
// functions: every transition allowed or refused with a reason, and every failsafe's trigger,
// time bound, action, latching and clearing.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>

#include "../../firmware/failsafe.h"
#include "../../firmware/modes.h"

namespace {

TEST(Modes, EveryTransitionIsAllowedOrRefusedWithAReason)
{
	// The documented graph (docs/control.md): from -> the modes it may go to.
	const char *expect[CONTROL_MODE_COUNT] = {
		/* BOOT */ "DISARMED FAULT",
		/* DISARMED */ "IDLE FAULT",
		/* IDLE */ "DISARMED SWIM HOVER SURFACE WALK FAULT",
		/* SWIM */ "DISARMED IDLE HOVER SURFACE WALK FAULT",
		/* HOVER */ "DISARMED IDLE SWIM SURFACE WALK FAULT",
		/* SURFACE */ "DISARMED IDLE SWIM HOVER WALK FAULT",
		/* WALK */ "DISARMED IDLE SWIM HOVER SURFACE FAULT",
		/* FAULT */ "DISARMED",
	};
	for (unsigned f = 0; f < CONTROL_MODE_COUNT; f++)
		for (unsigned t = 0; t < CONTROL_MODE_COUNT; t++) {
			const char *why = "unset";
			bool ok = mode_transition_allowed((control_mode)f, (control_mode)t, &why);
			std::string list = std::string(" ") + expect[f] + " ";
			bool want = list.find(std::string(" ") + mode_name((control_mode)t) + " ") != std::string::npos;
			EXPECT_EQ(ok, want) << mode_name((control_mode)f) << " -> " << mode_name((control_mode)t);
			if (ok)
				EXPECT_EQ(why, nullptr);
			else
				EXPECT_TRUE(why && *why) << "a refusal needs a reason: " << mode_name((control_mode)f)
							 << " -> " << mode_name((control_mode)t);
		}
	const char *why = nullptr;
	EXPECT_FALSE(mode_transition_allowed(CONTROL_MODE_FAULT, CONTROL_MODE_SWIM, &why));
	EXPECT_NE(std::string(why).find("DISARM"), std::string::npos) << why;
	EXPECT_FALSE(mode_transition_allowed(CONTROL_MODE_DISARMED, CONTROL_MODE_SWIM, &why));
	EXPECT_NE(std::string(why).find("ARM first"), std::string::npos) << why;
	EXPECT_FALSE(mode_transition_allowed(CONTROL_MODE_COUNT, CONTROL_MODE_SWIM, &why));
}

TEST(Modes, NamesRoundTripAndArmedModes)
{
	for (unsigned m = 0; m < CONTROL_MODE_COUNT; m++) {
		control_mode back;
		ASSERT_TRUE(mode_parse(mode_name((control_mode)m), &back));
		EXPECT_EQ(back, (control_mode)m);
	}
	control_mode x;
	EXPECT_TRUE(mode_parse("swim", &x));
	EXPECT_FALSE(mode_parse("DIVE", &x));
	EXPECT_STREQ(mode_name(CONTROL_MODE_COUNT), "?");
	EXPECT_FALSE(mode_armed(CONTROL_MODE_BOOT));
	EXPECT_FALSE(mode_armed(CONTROL_MODE_DISARMED));
	EXPECT_FALSE(mode_armed(CONTROL_MODE_FAULT));
	for (control_mode m : {CONTROL_MODE_IDLE, CONTROL_MODE_SWIM, CONTROL_MODE_HOVER, CONTROL_MODE_SURFACE,
			       CONTROL_MODE_WALK})
		EXPECT_TRUE(mode_armed(m)) << mode_name(m);
}

class Failsafe : public ::testing::Test {
protected:
	void SetUp() override
	{
		cfg_.vision_timeout_s = 3;
		cfg_.vision_surface_s = 10;
		cfg_.gcs_timeout_s = 5;
		cfg_.command_timeout_s = 0.5;
		cfg_.drive_timeout_s = 0.05;
		cfg_.max_failed_drives = 2;
		cfg_.imu_timeout_s = 0.1;
		cfg_.depth_timeout_s = 0.5;
		cfg_.depth_stuck_s = 2;
		cfg_.battery_low_v = 14;
		cfg_.battery_low_s = 5;
		cfg_.battery_critical_v = 13.2;
		cfg_.battery_critical_s = 2;
		cfg_.depth_limit_m = 12;
		cfg_.temp_warn_c = 90;
		cfg_.temp_limit_c = 110;
		cfg_.attitude_limit_rad = 70 * M_PI / 180;
		cfg_.attitude_s = 3;
		cfg_.hull_pressure_max_pa = 101325 + 15000;
		cfg_.hull_pressure_s = 1;
		cfg_.hull_temp_limit_c = 60;
		cfg_.hull_temp_s = 1;
		cfg_.hull_timeout_s = 1;
		cfg_.clear_s = 2;
		failsafe_init(&fs_, &cfg_);
		in_.armed = true;
		in_.imu_ok = in_.depth_ok = in_.hull_ok = true;
		in_.hull_pressure_pa = 101325;
		in_.hull_temp_c = 35;
		in_.battery_v = 16.4;
		in_.depth_m = 2;
		in_.max_drive_temp_c = 30;
	}
	// Advance to t_s with everything healthy and "now" refreshed, then evaluate.
	failsafe_result at(double t_s)
	{
		in_.now_us = (uint64_t)std::llround(t_s * 1e6);
		if (healthy_vision_)
			in_.vision_heartbeat_us = in_.now_us;
		if (in_.imu_ok)
			in_.imu_ok_us = in_.now_us;
		if (in_.depth_ok)
			in_.depth_ok_us = in_.now_us;
		if (in_.hull_ok)
			in_.hull_ok_us = in_.now_us;
		for (unsigned i = 0; i < DB_LEGS; i++)
			if (!(dead_ & (1u << i)))
				in_.drive_ok_us[i] = in_.now_us;
		failsafe_result r;
		failsafe_update(&fs_, &in_, &r);
		return r;
	}
	static bool has(const failsafe_result &r, failsafe_id id) { return r.raised & (1u << id); }

	failsafe_config cfg_{};
	failsafe fs_{};
	failsafe_inputs in_{};
	bool healthy_vision_ = true;
	unsigned dead_ = 0;
};

TEST_F(Failsafe, HealthyRobotRaisesNothing)
{
	for (double t = 0.001; t < 30; t += 0.25) {
		failsafe_result r = at(t);
		ASSERT_EQ(r.raised, 0u) << "at " << t << " s";
		ASSERT_EQ(r.action, FSA_NONE);
	}
}

TEST_F(Failsafe, VisionLossHoversAtItsTimeoutThenSurfaces)
{
	at(1.0);
	healthy_vision_ = false; // last heartbeat at 1.0 s
	EXPECT_FALSE(has(at(3.999), FS_VISION_LOST));
	failsafe_result r = at(4.001);
	EXPECT_TRUE(has(r, FS_VISION_LOST));
	EXPECT_TRUE(r.newly_raised & (1u << FS_VISION_LOST));
	EXPECT_EQ(r.action, FSA_HOVER);
	EXPECT_EQ(at(13.999).action, FSA_HOVER);
	r = at(14.001);
	EXPECT_TRUE(has(r, FS_VISION_LOST_LONG));
	EXPECT_EQ(r.action, FSA_SURFACE);
	// Heard again: both clear after clear_s.
	healthy_vision_ = true;
	EXPECT_EQ(at(15.0).action, FSA_SURFACE) << "not before clear_s";
	r = at(17.1);
	EXPECT_EQ(r.raised, 0u);
	EXPECT_TRUE(r.newly_cleared & (1u << FS_VISION_LOST));
}

TEST_F(Failsafe, LeakSurfacesAtOnceAndLatchesUntilDisarmed)
{
	at(1);
	in_.leak = true;
	failsafe_result r = at(1.001);
	EXPECT_TRUE(has(r, FS_LEAK)) << "no delay";
	EXPECT_EQ(r.action, FSA_SURFACE);
	in_.leak = false;
	EXPECT_TRUE(has(at(10), FS_LEAK)) << "latched";
	in_.armed = false;
	failsafe_disarmed(&fs_, &in_);
	EXPECT_FALSE(has(at(11), FS_LEAK));
}

TEST_F(Failsafe, KillSwitchStopsMotorsAndOverridesEverything)
{
	at(1);
	in_.leak = true;
	in_.kill = true;
	failsafe_result r = at(1.001);
	EXPECT_TRUE(has(r, FS_KILL));
	EXPECT_EQ(r.action, FSA_KILL) << "kill outranks the leak's surfacing";
	in_.kill = false;
	EXPECT_TRUE(has(at(5), FS_KILL)) << "latched";
}

TEST_F(Failsafe, FailedDriveStopsItsLegTooManyStopAll)
{
	at(1);
	dead_ = 1u << DB_LEG_ML;
	EXPECT_FALSE(has(at(1.04), FS_DRIVE)) << "within drive_timeout_s";
	failsafe_result r = at(1.06);
	EXPECT_TRUE(has(r, FS_DRIVE));
	EXPECT_EQ(r.failed_legs, 1u << DB_LEG_ML);
	EXPECT_EQ(r.action, FSA_SURFACE) << "surface on the other five";
	dead_ = 0; // it flickers back: not trusted
	EXPECT_EQ(at(5).failed_legs, 1u << DB_LEG_ML);
	dead_ = (1u << DB_LEG_FL) | (1u << DB_LEG_HR);
	r = at(5.1);
	EXPECT_TRUE(has(r, FS_DRIVES_LOST)) << "3 failed > max_failed_drives 2";
	EXPECT_EQ(r.action, FSA_STOP_ALL);
}

TEST_F(Failsafe, ImuAndDepthSensorsStaleOrInvalid)
{
	at(1);
	in_.imu_ok = false; // last ok at 1.0
	EXPECT_FALSE(has(at(1.09), FS_IMU));
	failsafe_result r = at(1.11);
	EXPECT_TRUE(has(r, FS_IMU));
	EXPECT_EQ(r.action, FSA_SURFACE);
	in_.depth_ok = false; // last ok at 1.11
	EXPECT_FALSE(has(at(1.6), FS_DEPTH_SENSOR));
	r = at(1.62);
	EXPECT_TRUE(has(r, FS_DEPTH_SENSOR));
	EXPECT_EQ(r.action, FSA_SURFACE_OPEN_LOOP) << "no depth: surface without depth feedback";
}

TEST_F(Failsafe, BatteryLowAndCriticalAfterTheirDelays)
{
	at(1);
	in_.battery_v = 13.8;
	EXPECT_FALSE(has(at(1.1), FS_BATTERY_LOW)) << "a dip under load is not yet low";
	EXPECT_FALSE(has(at(6.0), FS_BATTERY_LOW));
	EXPECT_TRUE(has(at(6.2), FS_BATTERY_LOW)) << "below for battery_low_s";
	in_.battery_v = 13.0;
	EXPECT_FALSE(has(at(8.1), FS_BATTERY_CRITICAL));
	EXPECT_FALSE(has(at(10.0), FS_BATTERY_CRITICAL));
	failsafe_result r = at(10.2);
	EXPECT_TRUE(has(r, FS_BATTERY_CRITICAL));
	EXPECT_EQ(r.action, FSA_SURFACE);
	in_.battery_v = 0.0 / 0.0; // not measured: not a failsafe of its own
	failsafe_init(&fs_, &cfg_);
	EXPECT_EQ(at(20).raised, 0u);
}

TEST_F(Failsafe, DepthLimitTemperatureAttitudeOverrunGcsAndPilotInput)
{
	at(1);
	in_.depth_m = 12.5;
	EXPECT_TRUE(has(at(1.001), FS_DEPTH_LIMIT));
	in_.depth_m = 2;
	in_.max_drive_temp_c = 115;
	EXPECT_TRUE(has(at(1.002), FS_TEMPERATURE));
	in_.max_drive_temp_c = 30;
	in_.roll_rad = 1.5;
	EXPECT_FALSE(has(at(2), FS_ATTITUDE));
	EXPECT_TRUE(has(at(5.1), FS_ATTITUDE)) << "beyond the limit for attitude_s";
	in_.roll_rad = 0;
	in_.overrun_alarm = true;
	failsafe_result r = at(5.2);
	EXPECT_TRUE(has(r, FS_OVERRUN));
	EXPECT_EQ(r.action, FSA_SURFACE_OPEN_LOOP);
	in_.overrun_alarm = false;
	in_.gcs_seen = true;
	in_.gcs_heartbeat_us = 5200000;
	EXPECT_FALSE(has(at(10.1), FS_GCS_LOST));
	EXPECT_TRUE(has(at(10.3), FS_GCS_LOST));
	in_.motion_active = true;
	in_.motion_cmd_us = 10300000;
	EXPECT_FALSE(has(at(10.7), FS_PILOT_INPUT));
	EXPECT_TRUE(has(at(10.9), FS_PILOT_INPUT));
	in_.motion_active = false; // the stack zeroed the command
	EXPECT_FALSE(has(at(10.901), FS_PILOT_INPUT)) << "stands down at once so a new command is obeyed";
}

TEST_F(Failsafe, HullPressureAndTemperatureSurfaceAfterTheirDelays)
{
	at(1);
	in_.hull_pressure_pa = cfg_.hull_pressure_max_pa + 100; // from 1.0 s
	EXPECT_FALSE(has(at(1.001), FS_HULL_PRESSURE)) << "one high sample is not yet a hull filling up";
	EXPECT_FALSE(has(at(1.999), FS_HULL_PRESSURE));
	failsafe_result r = at(2.002);
	EXPECT_TRUE(has(r, FS_HULL_PRESSURE)) << "above the limit for hull_pressure_s";
	EXPECT_EQ(r.action, FSA_SURFACE);
	EXPECT_FALSE(failsafe_table[FS_HULL_PRESSURE].latched);
	in_.hull_pressure_pa = cfg_.hull_pressure_max_pa - 100;
	EXPECT_TRUE(has(at(2.5), FS_HULL_PRESSURE)) << "held for clear_s";
	EXPECT_TRUE(has(at(4.4), FS_HULL_PRESSURE));
	EXPECT_FALSE(has(at(4.6), FS_HULL_PRESSURE)) << "cleared clear_s after it fell";

	in_.hull_temp_c = 61;
	EXPECT_FALSE(has(at(5.0), FS_HULL_TEMP));
	EXPECT_FALSE(has(at(5.9), FS_HULL_TEMP));
	r = at(6.002);
	EXPECT_TRUE(has(r, FS_HULL_TEMP)) << "above hull_temp_limit_c for hull_temp_s";
	EXPECT_EQ(r.action, FSA_SURFACE);
	EXPECT_FALSE(has(r, FS_TEMPERATURE)) << "the drives' windings are another failsafe";
	in_.hull_temp_c = 0.0 / 0.0; // never read: judges nothing
	in_.hull_pressure_pa = 0.0 / 0.0;
	failsafe_init(&fs_, &cfg_);
	EXPECT_EQ(at(10).raised, 0u);
}

TEST_F(Failsafe, HullSensorInvalidOrStaleOnlyWarns)
{
	at(1);
	in_.hull_ok = false; // last ok at 1.0 s
	EXPECT_FALSE(has(at(1.99), FS_HULL_SENSOR));
	failsafe_result r = at(2.01);
	EXPECT_TRUE(has(r, FS_HULL_SENSOR)) << "no valid fresh hull sample for hull_timeout_s";
	EXPECT_EQ(r.action, FSA_WARN) << "the robot can still dive; the operator is told";
	// Its last valid sample still judges the hull: a hot hull whose sensor died stays hot.
	in_.hull_temp_c = 70;
	at(2.5);
	r = at(3.6);
	EXPECT_TRUE(has(r, FS_HULL_TEMP));
	EXPECT_EQ(r.action, FSA_SURFACE);
}

TEST_F(Failsafe, NothingButLeakKillAndGcsActsWhileDisarmed)
{
	in_.armed = false;
	healthy_vision_ = false;
	in_.imu_ok = in_.depth_ok = in_.hull_ok = false;
	in_.hull_pressure_pa = 200000;
	in_.hull_temp_c = 90;
	in_.battery_v = 12;
	in_.depth_m = 50;
	failsafe_result r = at(100);
	EXPECT_EQ(r.raised, 0u) << "a disarmed robot on the bench has nothing to surface from";
	in_.leak = true;
	EXPECT_TRUE(has(at(100.1), FS_LEAK));
}

TEST(FailsafeTable, EveryEntryIsNamedAndDocumented)
{
	for (unsigned i = 0; i < FS_COUNT; i++) {
		EXPECT_TRUE(failsafe_table[i].name && *failsafe_table[i].name) << i;
		EXPECT_TRUE(failsafe_table[i].trigger && *failsafe_table[i].trigger) << i;
		EXPECT_NE(failsafe_table[i].action, FSA_NONE) << failsafe_table[i].name;
		EXPECT_STRNE(failsafe_action_name(failsafe_table[i].action), "?");
	}
	EXPECT_EQ(failsafe_table[FS_KILL].action, FSA_KILL) << "the one action that does not surface";
}

} // namespace
