// SPDX-License-Identifier: Apache-2.0
//
// The control stack (firmware/control.c) on the fake HAL, with config/control.ini and
// config/aqua.ini and a signed link: arming and its preconditions, leg commands, depth hold
// direction, manual surge and its timeout, the vision-loss failsafe, and telemetry rates.  Time is
// the fake clock's; commands go in through hal_fake_link_push() as signed datagrams from a vision
// link, and everything the stack sends is parsed back from the fake's link_out by that link.
// Run from the repository root.
#include <gtest/gtest.h>

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <set>
#include <string>
#include <vector>
#include <unistd.h>

#include "../../firmware/control.h"
#include "../../firmware/control_config.h"
#include "../../firmware/rt.h"
#include "db_mav.h"
#include "db_robot.h"
#include "hal.h"
#include "hal_fake.h"

namespace {

constexpr uint64_t kT0_us = 1700000000ull * 1000000ull; // the wall clock at start
const uint8_t kKey[DB_MAV_KEY_BYTES] = {
	0xc0, 0xff, 0xee, 0x01, 0x23, 0x45, 0x67, 0x89, 0xab, 0xcd, 0xef, 0x10, 0x32, 0x54, 0x76, 0x98,
	0xba, 0xdc, 0xfe, 0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77, 0x88, 0x99, 0xaa, 0xbb, 0xcc, 0xdd};

// Ignore every field of SET_POSITION_TARGET_LOCAL_NED but z.
constexpr uint16_t kOnlyZ = POSITION_TARGET_TYPEMASK_X_IGNORE | POSITION_TARGET_TYPEMASK_Y_IGNORE |
			    POSITION_TARGET_TYPEMASK_VX_IGNORE | POSITION_TARGET_TYPEMASK_VY_IGNORE |
			    POSITION_TARGET_TYPEMASK_VZ_IGNORE | POSITION_TARGET_TYPEMASK_AX_IGNORE |
			    POSITION_TARGET_TYPEMASK_AY_IGNORE | POSITION_TARGET_TYPEMASK_AZ_IGNORE |
			    POSITION_TARGET_TYPEMASK_YAW_IGNORE | POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE;

// The generated decoders copy the payload; the field getters load from it in place, which is a
// misaligned access for a (packed) mavlink_message_t held in a std::vector (UBSan).
template <typename T> T decode(const mavlink_message_t &m, void (*fn)(const mavlink_message_t *, T *))
{
	T v;
	fn(&m, &v);
	return v;
}

void collect(void *user, const mavlink_message_t *msg)
{
	static_cast<std::vector<mavlink_message_t> *>(user)->push_back(*msg);
}

class Control : public ::testing::Test {
protected:
	void SetUp() override
	{
		const hal_board_config bc = {"fake", nullptr, nullptr};
		char err[512] = "";
		ASSERT_EQ(hal_board_open(&bc, &board_, err), 0) << err;
		opened_ = true;
		fake_ = hal_fake_of(&board_);
		ASSERT_NE(fake_, nullptr);
		int rc = control_config_load("config/control.ini", &cfg_, err);
		ASSERT_EQ(rc, 0) << "config/control.ini (run from the repo root): " << rc << ": " << err;
		rc = db_robot_load("config/aqua.ini", &robot_, err);
		ASSERT_EQ(rc, 0) << "config/aqua.ini: " << rc << ": " << err;
		rc = control_init(&c_, &robot_, &cfg_, &board_, kKey, kT0_us);
		ASSERT_EQ(rc, 0) << "control_init: " << rc;
		ASSERT_EQ(db_mav_init(&vision_, DB_MAV_SYSID, DB_MAV_COMPID_VISION, 1, kKey, false, kT0_us), 0);
		monitor_ = &vision_;
		ASSERT_EQ(c_.period_us, 1000u) << "control.ini rate_hz 1000";
	}
	void TearDown() override
	{
		if (opened_)
			hal_board_close(&board_);
	}

	// ---- time and sensors --------------------------------------------------------------------

	// One control period per tick, the loop of firmware/main.c on the fake clock.  Fresh sensor
	// samples every tick once their rc is 0; everything sent is parsed into out_.
	void run(int ticks)
	{
		for (int i = 0; i < ticks; i++) {
			// Live sensors are noisy: a bit-identical repeat is what a hung one sends.
			const double dither = (tick_++ & 1) ? 1e-6 : -1e-6;
			if (fake_->imu_rc == 0 && live_imu_) {
				fake_->imu.seq++;
				fake_->imu.timestamp_us = t_;
				fake_->imu.gyro_rad_s[0] = dither;
			}
			if (fake_->depth_rc == 0 && live_depth_) {
				fake_->depth.seq++;
				fake_->depth.timestamp_us = t_;
				fake_->depth.pressure_pa = depth_pa_ + dither; // a micropascal
			}
			if (fake_->hull_rc == 0 && live_hull_ && tick_ % 100 == 0) { // the hull's 10 Hz
				fake_->hull.seq++;
				fake_->hull.timestamp_us = t_;
			}
			ASSERT_EQ(hal_clock_sleep_until(&board_.clock, t_), 0);
			control_tick(&c_, t_);
			t_ += step_us_ ? step_us_ : c_.period_us;
			drain();
		}
	}
	void run_s(double seconds) { run((int)std::lround(seconds * 1e6 / (double)c_.period_us)); }
	// As run_s, with the vision stack alive (a heartbeat every 0.5 s).
	void run_alive(double seconds)
	{
		for (double done = 0; done < seconds - 1e-9; done += 0.5) {
			vision_heartbeat();
			run_s(std::fmin(0.5, seconds - done));
		}
	}

	void drain()
	{
		ASSERT_LE(fake_->link_out_count, (unsigned)HAL_FAKE_QUEUE) << "fake link_out overflowed";
		for (unsigned k = 0; k < fake_->link_out_count; k++)
			db_mav_parse(monitor_, fake_->link_out[k], fake_->link_out_len[k], t_, collect, &out_);
		sent_ += fake_->link_out_count;
		fake_->link_out_count = 0;
	}

	void imu_ready(double roll_rad = 0)
	{
		fake_->imu.q_ned_frd[0] = std::cos(roll_rad / 2);
		fake_->imu.q_ned_frd[1] = std::sin(roll_rad / 2);
		fake_->imu.q_ned_frd[2] = 0;
		fake_->imu.q_ned_frd[3] = 0;
		fake_->imu.accel_m_s2[2] = -9.81;
		fake_->imu_rc = 0;
	}
	double pressure_at(double depth_m) const
	{
		return cfg_.surface_pressure_pa + depth_m * cfg_.water_density_kg_m3 * cfg_.gravity_m_s2;
	}
	void depth_ready(double depth_m)
	{
		depth_pa_ = pressure_at(depth_m);
		fake_->depth.pressure_pa = depth_pa_;
		fake_->depth.temperature_c = 18.5;
		fake_->depth_rc = 0;
	}

	// ---- messages to the control stack ---------------------------------------------------------

	void push(db_mav &from, const mavlink_message_t &msg)
	{
		uint8_t buf[MAVLINK_MAX_PACKET_LEN];
		uint16_t n = db_mav_serialize(&from, &msg, buf);
		ASSERT_EQ(hal_fake_link_push(fake_, buf, n), 0) << "fake link_in full";
	}
	void command(uint16_t cmd, float param1, uint8_t target_system = DB_MAV_SYSID,
		     uint8_t target_component = DB_MAV_COMPID_CONTROL, db_mav *from = nullptr)
	{
		db_mav &l = from ? *from : vision_;
		db_mav_tick(&l, t_);
		mavlink_message_t msg;
		mavlink_msg_command_long_pack_status(l.sysid, l.compid, db_mav_tx(&l), &msg, target_system,
						     target_component, cmd, 0, param1, 0, 0, 0, 0, 0, 0);
		push(l, msg);
	}
	void arm_command(bool arm, db_mav *from = nullptr)
	{
		command(MAV_CMD_COMPONENT_ARM_DISARM, arm ? 1.0f : 0.0f, DB_MAV_SYSID, DB_MAV_COMPID_CONTROL,
			from);
	}
	void depth_target(float z_m, uint16_t mask = kOnlyZ, uint8_t target_system = DB_MAV_SYSID)
	{
		db_mav_tick(&vision_, t_);
		mavlink_message_t msg;
		mavlink_msg_set_position_target_local_ned_pack_status(
			vision_.sysid, vision_.compid, db_mav_tx(&vision_), &msg, (uint32_t)(t_ / 1000),
			target_system, DB_MAV_COMPID_CONTROL, MAV_FRAME_LOCAL_NED, mask, 0, 0, z_m, 0, 0, 0, 0,
			0, 0, 0, 0);
		push(vision_, msg);
	}
	void manual(int16_t x, uint8_t target = DB_MAV_SYSID, int16_t r = 0)
	{
		db_mav_tick(&vision_, t_);
		mavlink_message_t msg;
		mavlink_msg_manual_control_pack_status(vision_.sysid, vision_.compid, db_mav_tx(&vision_),
						       &msg, target, x, 0, 500, r, 0, 0, 0, 0, 0, 0, 0, 0, 0,
						       0, 0);
		push(vision_, msg);
	}
	void vision_heartbeat()
	{
		db_mav_tick(&vision_, t_);
		uint8_t buf[MAVLINK_MAX_PACKET_LEN];
		uint16_t n = db_mav_heartbeat(&vision_, MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID,
					      0, 0, MAV_STATE_ACTIVE, buf);
		ASSERT_EQ(hal_fake_link_push(fake_, buf, n), 0);
	}

	// ---- what came out -------------------------------------------------------------------------

	std::vector<mavlink_message_t> of(uint32_t msgid) const
	{
		std::vector<mavlink_message_t> v;
		for (const mavlink_message_t &m : out_)
			if (m.msgid == msgid)
				v.push_back(m);
		return v;
	}
	std::vector<mavlink_command_ack_t> acks() const
	{
		std::vector<mavlink_command_ack_t> v;
		for (const mavlink_message_t &m : of(MAVLINK_MSG_ID_COMMAND_ACK)) {
			mavlink_command_ack_t a;
			mavlink_msg_command_ack_decode(&m, &a);
			v.push_back(a);
		}
		return v;
	}
	std::vector<std::string> statustexts(uint8_t severity) const
	{
		std::vector<std::string> v;
		for (const mavlink_message_t &m : of(MAVLINK_MSG_ID_STATUSTEXT)) {
			mavlink_statustext_t st;
			mavlink_msg_statustext_decode(&m, &st);
			if (st.severity != severity)
				continue;
			v.push_back(std::string(st.text, strnlen(st.text, sizeof st.text)));
		}
		return v;
	}
	int console_lines_with(const std::string &what) const
	{
		int n = 0;
		for (unsigned i = 0; i < fake_->console_out_count; i++)
			if (std::string(fake_->console_out[i]).find(what) != std::string::npos)
				n++;
		return n;
	}
	std::string console() const
	{
		std::string s;
		for (unsigned i = 0; i < fake_->console_out_count; i++)
			s += std::string("  | ") + fake_->console_out[i] + "\n";
		return s;
	}
	static std::string result_name(uint8_t r)
	{
		switch (r) {
		case MAV_RESULT_ACCEPTED: return "ACCEPTED";
		case MAV_RESULT_TEMPORARILY_REJECTED: return "TEMPORARILY_REJECTED";
		case MAV_RESULT_DENIED: return "DENIED";
		case MAV_RESULT_UNSUPPORTED: return "UNSUPPORTED";
		case MAV_RESULT_FAILED: return "FAILED";
		default: return std::to_string(r);
		}
	}
	// Expect exactly one COMMAND_ACK in out_ since the last clear, for command with result.
	void expect_one_ack(uint16_t command, uint8_t result)
	{
		std::vector<mavlink_command_ack_t> a = acks();
		ASSERT_EQ(a.size(), 1u) << "COMMAND_ACKs sent";
		EXPECT_EQ(a[0].command, command);
		EXPECT_EQ(a[0].result, result) << "expected " << result_name(result) << ", got "
					       << result_name(a[0].result);
		EXPECT_EQ(a[0].target_system, DB_MAV_SYSID) << "ack goes back to the sender";
		EXPECT_EQ(a[0].target_component, DB_MAV_COMPID_VISION) << "ack goes back to the sender";
	}

	// Sensors ready at depth_m, then arm; asserts it was accepted.
	void arm_at(double depth_m)
	{
		imu_ready();
		depth_ready(depth_m);
		run(5);
		out_.clear();
		arm_command(true);
		run(1);
		ASSERT_EQ(c_.mode, CONTROL_MODE_IDLE) << "arming failed; console:\n" << console();
		expect_one_ack(MAV_CMD_COMPONENT_ARM_DISARM, MAV_RESULT_ACCEPTED);
		out_.clear();
	}

	hal_board board_{};
	bool opened_ = false;
	hal_fake *fake_ = nullptr;
	control_config cfg_{};
	db_robot robot_{};
	control c_{};
	db_mav vision_{};
	db_mav *monitor_ = nullptr;
	uint64_t t_ = 0;
	uint64_t step_us_ = 0; // run()'s time between ticks; 0: one period (a loop that keeps time)
	unsigned tick_ = 0;
	double depth_pa_ = 0;
	bool live_imu_ = true, live_depth_ = true, live_hull_ = true; // false: the sample stops changing
	std::vector<mavlink_message_t> out_;
	unsigned sent_ = 0;
};

TEST_F(Control, InitDisarmsAndNeedsKeyOrAllowUnsigned)
{
	EXPECT_EQ(c_.mode, CONTROL_MODE_BOOT) << "BOOT until the sensors read";
	for (unsigned l = 0; l < DB_LEGS; l++)
		EXPECT_FALSE(fake_->motor_enabled[l]) << db_leg_name(l);
	control other;
	control_config strict = cfg_;
	strict.allow_unsigned = false;
	EXPECT_EQ(control_init(&other, &robot_, &strict, &board_, nullptr, kT0_us), -EINVAL)
		<< "no key without allow_unsigned";
}

TEST_F(Control, ArmRefusedUntilImuAndDepthReady)
{
	run(10);
	arm_command(true);
	run(5);
	expect_one_ack(MAV_CMD_COMPONENT_ARM_DISARM, MAV_RESULT_TEMPORARILY_REJECTED);
	EXPECT_EQ(c_.mode, CONTROL_MODE_BOOT);
	EXPECT_EQ(c_.count.commands_refused, 1u);
	EXPECT_EQ(statustexts(MAV_SEVERITY_WARNING).size(), 1u) << "a STATUSTEXT says why";
	EXPECT_EQ(console_lines_with("arm refused"), 1) << "console:\n" << console();
	for (unsigned l = 0; l < DB_LEGS; l++) {
		EXPECT_FALSE(fake_->motor_enabled[l]) << db_leg_name(l);
		EXPECT_EQ(fake_->motor_cmds[l], 0u) << db_leg_name(l);
	}

	// The IMU alone is not enough.
	imu_ready();
	run(5);
	out_.clear();
	arm_command(true);
	run(5);
	expect_one_ack(MAV_CMD_COMPONENT_ARM_DISARM, MAV_RESULT_TEMPORARILY_REJECTED);
	EXPECT_EQ(c_.mode, CONTROL_MODE_BOOT);

	// IMU and depth: DISARMED by itself, then arming is accepted.
	depth_ready(0.0);
	run(5);
	out_.clear();
	arm_command(true);
	run(5);
	expect_one_ack(MAV_CMD_COMPONENT_ARM_DISARM, MAV_RESULT_ACCEPTED);
	EXPECT_EQ(c_.mode, CONTROL_MODE_IDLE);
	for (unsigned l = 0; l < DB_LEGS; l++)
		EXPECT_TRUE(fake_->motor_enabled[l]) << db_leg_name(l) << " not enabled after arming";
	EXPECT_EQ(console_lines_with("mode IDLE"), 1) << "console:\n" << console();
}

TEST_F(Control, ArmRefusedWithDepthButNoImu)
{
	depth_ready(0.5);
	run(5);
	arm_command(true);
	run(2);
	expect_one_ack(MAV_CMD_COMPONENT_ARM_DISARM, MAV_RESULT_TEMPORARILY_REJECTED);
	EXPECT_EQ(c_.mode, CONTROL_MODE_BOOT);
}

TEST_F(Control, ArmedLegsEnabledAndCommandedEveryTick)
{
	imu_ready();
	depth_ready(0.0);
	run(100);
	for (unsigned l = 0; l < DB_LEGS; l++)
		EXPECT_EQ(fake_->motor_cmds[l], 0u) << db_leg_name(l) << " commanded while disarmed";
	arm_command(true);
	run(1);
	ASSERT_EQ(c_.mode, CONTROL_MODE_IDLE);
	unsigned before[DB_LEGS];
	for (unsigned l = 0; l < DB_LEGS; l++)
		before[l] = fake_->motor_cmds[l];
	const int kTicks = 250;
	manual(1000); // swim forward, so the legs move: IDLE -> SWIM
	for (int k = 0; k < kTicks; k++) {
		run(1);
		for (unsigned l = 0; l < DB_LEGS; l++) {
			ASSERT_EQ(fake_->motor_cmds[l], before[l] + k + 1) << db_leg_name(l) << " tick " << k;
			const hal_motor_cmd &m = fake_->motor_cmd[l];
			ASSERT_TRUE(std::isfinite(m.angle_rad)) << db_leg_name(l) << " tick " << k;
			ASSERT_LE(std::fabs(m.angle_rad - c_.legs[l].angle_rad), cfg_.gait.leg.correction_max_rad + 1e-9)
				<< db_leg_name(l) << " tick " << k << ": the setpoint follows the gait within the PD correction";
			ASSERT_LE(m.torque_limit_n_m, robot_.motor_max_torque_n_m) << db_leg_name(l);
			ASSERT_GT(m.torque_limit_n_m, 0) << db_leg_name(l);
			ASSERT_LE(std::fabs(m.velocity_ff_rad_s), robot_.motor_max_speed_rad_s) << db_leg_name(l);
		}
	}
	EXPECT_GT(std::fabs(fake_->motor_cmd[DB_LEG_ML].velocity_ff_rad_s) +
			  std::fabs(fake_->motor_cmd[DB_LEG_ML].angle_rad),
		  0.01)
		<< "the legs should be swimming";
	EXPECT_EQ(c_.count.motor_errors, 0u);

	// Disarm: legs off and no longer commanded.
	out_.clear();
	arm_command(false);
	run(1);
	expect_one_ack(MAV_CMD_COMPONENT_ARM_DISARM, MAV_RESULT_ACCEPTED);
	EXPECT_EQ(c_.mode, CONTROL_MODE_DISARMED);
	unsigned after[DB_LEGS];
	for (unsigned l = 0; l < DB_LEGS; l++) {
		EXPECT_FALSE(fake_->motor_enabled[l]) << db_leg_name(l);
		after[l] = fake_->motor_cmds[l];
	}
	run(50);
	for (unsigned l = 0; l < DB_LEGS; l++)
		EXPECT_EQ(fake_->motor_cmds[l], after[l]) << db_leg_name(l) << " commanded after disarm";
}

TEST_F(Control, DepthTargetDrivesHeave)
{
	arm_at(0.0); // at the surface: pressure = surface_pressure_pa
	EXPECT_NEAR(c_.depth_m, 0.0, 1e-9);
	depth_target(2.0f);
	run(200);
	EXPECT_EQ(c_.depth_target_m, 2.0);
	EXPECT_LT(c_.eff.heave, -0.5) << "2 m below: heave should push down (negative), got "
				      << c_.eff.heave;
	EXPECT_GE(c_.eff.heave, -1.0) << "heave is a fraction of full thrust";
	EXPECT_EQ(console_lines_with("depth target 2.00 m"), 1) << "console:\n" << console();

	depth_ready(3.0); // now 1 m too deep
	run(1000);
	EXPECT_NEAR(c_.depth_m, 3.0, 1e-9);
	EXPECT_GT(c_.eff.heave, 0.5) << "at 3 m with target 2: heave should push up, got " << c_.eff.heave;
	EXPECT_LE(c_.eff.heave, 1.0);

	depth_ready(2.0); // on target, depth rate settled
	run(1000);
	EXPECT_NEAR(c_.eff.heave, 0.0, 0.05) << "on target";
}

TEST_F(Control, DepthTargetClampedAndFiltered)
{
	arm_at(0.0);
	depth_target(50.0f);
	run(2);
	EXPECT_EQ(c_.depth_target_m, cfg_.max_depth_m) << "clamped to max_depth_m";
	depth_target(-3.0f);
	run(2);
	EXPECT_EQ(c_.depth_target_m, 0.0) << "no target above the surface";
	depth_target(1.5f);
	run(2);
	depth_target(4.0f, kOnlyZ | POSITION_TARGET_TYPEMASK_Z_IGNORE);
	run(2);
	EXPECT_EQ(c_.depth_target_m, 1.5) << "z ignored by the type mask";
	depth_target(4.0f, kOnlyZ, 7);
	run(2);
	EXPECT_EQ(c_.depth_target_m, 1.5) << "for another system";
	depth_target(NAN);
	run(2);
	EXPECT_EQ(c_.depth_target_m, 1.5) << "NaN ignored";
}

// The autopilot runs at [loop] autopilot_hz (the IMU's rate) and its efforts hold in between,
// so the gait re-aims its legs only when they change; the gait and the legs run every tick.
TEST_F(Control, AutopilotRunsAtItsRateAndHoldsInBetween)
{
	const uint32_t every = (uint32_t)std::lround(cfg_.rate_hz / cfg_.autopilot_hz);
	ASSERT_GT(every, 1u) << "control.ini: autopilot_hz below rate_hz";
	EXPECT_DOUBLE_EQ(c_.autopilot_dt_s, every * 1e-6 * (double)c_.period_us);
	arm_at(0.0);
	depth_target(0.3f); // unsaturated: kp * 0.3 m < 1
	run(5);
	int changes = 0;
	int legs_moved = 0;
	double last = c_.eff.heave, last_angle = c_.legs[0].angle_rad;
	uint64_t last_change = c_.count.ticks;
	for (int k = 0; k < 200; k++) {
		run(1);
		if (c_.eff.heave != last) {
			if (changes++) {
				EXPECT_EQ(c_.count.ticks - last_change, every) << "heave changed off the autopilot's period";
			}
			last_change = c_.count.ticks;
			last = c_.eff.heave;
		}
		legs_moved += c_.legs[0].angle_rad != last_angle;
		last_angle = c_.legs[0].angle_rad;
	}
	EXPECT_GE(changes, 200 / (int)every - 1) << "the depth PID integrates 0.3 m of error: heave moves every run";
	EXPECT_GT(legs_moved, 190) << "the gait runs every tick";
}

// A sample is taken once: the same sequence number again is the same sample (hal_imu.h).
TEST_F(Control, ImuSampleTakenOncePerSequenceNumber)
{
	live_imu_ = false;
	imu_ready(0.0);
	depth_ready(1.0);
	fake_->imu.seq = 7;
	run(1);
	EXPECT_NEAR(c_.roll_rad, 0.0, 1e-12);
	imu_ready(0.3); // a changed quaternion under the same seq: not a new sample
	run(1);
	EXPECT_NEAR(c_.roll_rad, 0.0, 1e-12) << "the sample of seq 7 was already taken";
	fake_->imu.seq = 8;
	fake_->imu.gyro_rad_s[0] = 1e-4;
	run(1);
	EXPECT_NEAR(c_.roll_rad, 0.3, 1e-9) << "seq 8 is a new sample";
	EXPECT_TRUE(c_.imu_ok);
}

TEST_F(Control, LateTicksMoveTheGaitByTheTimeThatPassed)
{
	// A loop that misses every other period (an overloaded CPU, as under emulation) must swim at
	// the gait's frequency in real time, not at half of it; one long stall makes up for at most
	// CONTROL_MAX_TICK_PERIODS periods.
	arm_at(0.0);
	depth_target(2.0f);
	run_s(2.0); // SWIM, the oscillator at its frequency
	ASSERT_EQ(c_.mode, CONTROL_MODE_SWIM);
	auto advance = [&](int ticks, uint64_t step_us) {
		double before = c_.gait.phase_rad;
		t_ += step_us - c_.period_us; // every tick of these comes step_us after the one before
		step_us_ = step_us;
		run(ticks);
		step_us_ = 0;
		t_ -= step_us - c_.period_us; // and the next one on time
		return std::fmod(c_.gait.phase_rad - before + 2 * M_PI, 2 * M_PI); // advances < 2 pi here
	};
	const double f = c_.gait.frequency_hz;
	ASSERT_GT(f, 1.0);
	const double on_time = advance(100, 1000); // 100 ms in 100 ticks
	EXPECT_NEAR(on_time, 2 * M_PI * f * 0.1, 1e-6);
	const double late = advance(50, 2000);     // 100 ms in 50 ticks
	EXPECT_NEAR(late, on_time, 1e-3) << "half the ticks, the same 100 ms of gait";
	EXPECT_NEAR(c_.tick_dt_s, 2e-3, 1e-12);
	// Jitter: late by 0.2 ms, then early by as much (the loop sleeps to fixed deadlines and wakes
	// at the measured time).  The gait keeps real time, not 1.1 times it.
	double jitter = 0;
	for (int k = 0; k < 50; k++)
		jitter += advance(1, 1200) + advance(1, 800);
	EXPECT_NEAR(jitter, on_time, 1e-3) << "100 ms of jittery ticks, 100 ms of gait";
	const double stall = advance(1, 50000);    // one tick after a 50 ms stall
	EXPECT_NEAR(stall, 2 * M_PI * f * CONTROL_MAX_TICK_PERIODS * 1e-3, 1e-3);
	EXPECT_NEAR(c_.tick_dt_s, CONTROL_MAX_TICK_PERIODS * 1e-3, 1e-12);
	run(1);
	EXPECT_EQ(c_.tick_dt_s, 1e-3) << "on time again: one period, bit for bit";
}

TEST_F(Control, GpsFixGoesOutAndItsGainAndLossAreSaid)
{
	imu_ready();
	depth_ready(0.0);
	fake_->gps_rc = -ENODEV; // no GPS fitted: nothing said, nothing sent
	run_s(2.0);
	EXPECT_TRUE(of(MAVLINK_MSG_ID_GPS_RAW_INT).empty());
	EXPECT_EQ(console_lines_with("gps:"), 0) << console();
	fake_->gps_rc = -EIO; // fitted, but gpsd is not answering from the start: said
	run_s(2.0);
	EXPECT_EQ(console_lines_with("gps: receiver lost"), 1) << console();

	fake_->gps_rc = 0;
	fake_->gps = hal_gps_fix{HAL_GPS_FIX_3D, 45.5048, -73.5772, 0.2, 0.9, 0};
	out_.clear();
	run_s(2.0);
	auto fixes = of(MAVLINK_MSG_ID_GPS_RAW_INT);
	ASSERT_GE(fixes.size(), 1u);
	ASSERT_LE(fixes.size(), 3u) << "gps_hz 1";
	mavlink_gps_raw_int_t g;
	mavlink_msg_gps_raw_int_decode(&fixes.back(), &g);
	EXPECT_EQ(g.fix_type, GPS_FIX_TYPE_3D_FIX);
	EXPECT_EQ(g.lat, 455048000);
	EXPECT_EQ(g.lon, -735772000);
	EXPECT_EQ(g.alt, 200);
	EXPECT_EQ(g.eph, 90);
	EXPECT_EQ(console_lines_with("gps: 3D fix 45.50480 -73.57720"), 1) << console();

	fake_->gps.fix = HAL_GPS_NO_FIX; // dived
	out_.clear();
	run_s(2.0);
	mavlink_msg_gps_raw_int_decode(&of(MAVLINK_MSG_ID_GPS_RAW_INT).back(), &g);
	EXPECT_EQ(g.fix_type, GPS_FIX_TYPE_NO_FIX);
	EXPECT_EQ(g.lat, 0);
	EXPECT_EQ(console_lines_with("gps: no fix"), 1) << console();

	fake_->gps_rc = -EIO; // gpsd or the receiver gone
	out_.clear();
	run_s(2.0);
	mavlink_msg_gps_raw_int_decode(&of(MAVLINK_MSG_ID_GPS_RAW_INT).back(), &g);
	EXPECT_EQ(g.fix_type, GPS_FIX_TYPE_NO_GPS);
	EXPECT_EQ(console_lines_with("gps: receiver lost"), 2) << console();

	fake_->gps = hal_gps_fix{HAL_GPS_FIX_2D, 95.0, 0, 0, 1, 0}; // an impossible latitude is no fix
	fake_->gps_rc = 0;
	run_s(2.0);
	EXPECT_EQ(console_lines_with("gps: no fix"), 2) << console();
	EXPECT_EQ(console_lines_with("fix 95"), 0) << console();
}

TEST_F(Control, ManualControlSurgeTimesOut)
{
	arm_at(1.0);
	manual(800);
	run(1);
	EXPECT_DOUBLE_EQ(c_.surge_cmd, 0.8) << "x 800 / 1000";
	const uint64_t received = t_ - c_.period_us;
	run_s(0.45 - 0.001);
	EXPECT_DOUBLE_EQ(c_.surge_cmd, 0.8) << "0.45 s after the command (timeout "
					    << cfg_.command_timeout_s << " s)";
	bool throttle_80 = false;
	for (const mavlink_message_t &m : of(MAVLINK_MSG_ID_VFR_HUD))
		throttle_80 |= decode<mavlink_vfr_hud_t>(m, mavlink_msg_vfr_hud_decode).throttle == 80;
	EXPECT_TRUE(throttle_80) << "VFR_HUD throttle reports the surge command in %";
	run_s(0.1);
	EXPECT_EQ(c_.surge_cmd, 0.0) << "0.55 s after the command, timeout " << cfg_.command_timeout_s
				     << " s; now " << (t_ - received) << " us after";

	// A refresh before the timeout keeps it going.
	manual(-1500); // clamped to -1
	run(1);
	EXPECT_EQ(c_.surge_cmd, -1.0);
	run_s(0.4);
	manual(-1500);
	run_s(0.4);
	EXPECT_EQ(c_.surge_cmd, -1.0) << "refreshed 0.4 s ago";
	run_s(0.2);
	EXPECT_EQ(c_.surge_cmd, 0.0);

	manual(800, 9); // for another system
	run(2);
	EXPECT_EQ(c_.surge_cmd, 0.0);
}

// A turn the robot does not keep up with (the fake IMU holds the heading at 0): the heading target
// leads by at most yaw_lead_max_deg, not by rate x time, so the robot stops turning as soon as it
// is told; and turning at the commanded rate is not braked by the damping.
TEST_F(Control, ACommandedTurnLeadsTheHeadingByABoundedAngleAndIsNotBraked)
{
	arm_at(1.0);
	depth_target(1.0f); // swimming
	for (int k = 0; k < 5; k++) { // 2 s of full right turn, refreshed before the command timeout
		manual(0, DB_MAV_SYSID, 1000);
		run_s(0.4);
	}
	ASSERT_EQ(c_.mode, CONTROL_MODE_SWIM);
	const double lead = c_.yaw_target_rad - c_.yaw_rad;
	EXPECT_NEAR(cfg_.yaw_lead_max_rad, 20 * M_PI / 180, 1e-12) << "config/control.ini's yaw_lead_max_deg";
	EXPECT_NEAR(lead, cfg_.yaw_lead_max_rad, 1e-6) << "0.6 rad/s for 2 s would be 1.2 rad ahead";
	// Not yet turning: the damping on the rate error pushes toward the commanded rate.
	const double kp = cfg_.yaw_pid.kp, kd = cfg_.yaw_pid.kd, w = cfg_.yaw_rate_max_rad_s;
	EXPECT_NEAR(c_.eff.yaw, std::min(1.0, kp * lead + c_.yaw_pid.integral + kd * w), 1e-3); // the integral moves after the output
	// Turning right at the commanded rate: not braked (the old damping, -kd x rate, took kd x w off).
	fake_->imu.gyro_rad_s[2] = w;
	manual(0, DB_MAV_SYSID, 1000);
	run(20);
	const double at_rate = c_.eff.yaw;
	EXPECT_NEAR(at_rate, kp * (c_.yaw_target_rad - c_.yaw_rad) + c_.yaw_pid.integral, 1e-3);
	EXPECT_GT(at_rate, 0.1) << "still turning right";
	// Told to stop while still spinning: the unwanted rate is braked at once.
	manual(0, DB_MAV_SYSID, 0);
	run(20);
	EXPECT_NEAR(c_.eff.yaw, at_rate - kd * w, 0.01) << "braking the unwanted rate";
	fake_->imu.gyro_rad_s[2] = 0;
}

TEST_F(Control, VisionHeartbeatLossHoversThenSurfaces)
{
	arm_at(2.0);
	vision_heartbeat();
	depth_target(2.0f);
	run(1);
	const uint64_t last_heartbeat = t_ - c_.period_us;
	ASSERT_EQ(c_.mode, CONTROL_MODE_SWIM);
	ASSERT_EQ(c_.depth_target_m, 2.0);
	EXPECT_TRUE(c_.vision_seen);
	const double timeout_s = cfg_.failsafe.vision_timeout_s, surface_s = cfg_.failsafe.vision_surface_s;
	run_s(timeout_s - 0.1);
	EXPECT_EQ(c_.mode, CONTROL_MODE_SWIM) << "still within vision_timeout_s";
	EXPECT_EQ(console_lines_with("failsafe"), 0) << "console:\n" << console();
	run_s(0.2);
	EXPECT_EQ(c_.mode, CONTROL_MODE_HOVER) << "no vision heartbeat for " << (t_ - last_heartbeat) * 1e-6
					       << " s (timeout " << timeout_s << " s): hover";
	EXPECT_EQ(c_.depth_target_m, 2.0) << "hover holds the depth";
	EXPECT_TRUE(c_.fsr.raised & (1u << FS_VISION_LOST));
	EXPECT_EQ(console_lines_with("failsafe vision_lost: hover"), 1) << "console:\n" << console();
	run_s(surface_s - 0.2);
	EXPECT_EQ(c_.mode, CONTROL_MODE_HOVER) << "the second timeout has not passed";
	run_s(0.2);
	EXPECT_EQ(c_.mode, CONTROL_MODE_SURFACE) << "vision_surface_s later: surface";
	EXPECT_EQ(c_.depth_target_m, 0.0);
	EXPECT_EQ(console_lines_with("failsafe vision_lost_long: surface"), 1) << "console:\n" << console();
	std::vector<std::string> crit = statustexts(MAV_SEVERITY_CRITICAL);
	ASSERT_FALSE(crit.empty()) << "the surfacing failsafe is a CRITICAL STATUSTEXT";
	run(500);
	EXPECT_LE(c_.eff.heave, 1.0);
	EXPECT_GT(c_.eff.heave, 0.0) << "at 2 m with target 0: heave up, got " << c_.eff.heave;
	// Deeper targets are refused while it surfaces.
	depth_target(3.0f);
	run(2);
	EXPECT_EQ(c_.depth_target_m, 0.0);
	run_s(2.0);
	EXPECT_EQ(console_lines_with("failsafe vision_lost_long"), 1) << "reported once, not every tick";
}

TEST_F(Control, VisionHeartbeatsKeepTheDive)
{
	arm_at(2.0);
	vision_heartbeat();
	depth_target(2.0f);
	for (int s = 0; s < 6; s++) {
		run_s(1.0);
		vision_heartbeat();
	}
	run(1);
	EXPECT_EQ(c_.depth_target_m, 2.0);
	EXPECT_EQ(c_.mode, CONTROL_MODE_SWIM);
	EXPECT_EQ(c_.fsr.raised, 0u);
	EXPECT_EQ(console_lines_with("failsafe"), 0) << "console:\n" << console();
}

TEST_F(Control, TelemetryAtConfiguredRates)
{
	// No sensors yet: heartbeats only.
	run(2000);
	EXPECT_EQ(of(MAVLINK_MSG_ID_HEARTBEAT).size(), 2u) << "1 Hz over 2 s";
	EXPECT_EQ(of(MAVLINK_MSG_ID_ATTITUDE).size(), 0u) << "no attitude without an IMU sample";
	EXPECT_EQ(of(MAVLINK_MSG_ID_VFR_HUD).size(), 0u) << "no depth without a depth sample";

	imu_ready(0.3);
	depth_ready(1.5);
	run(10);
	out_.clear();
	unsigned sent_before = sent_;
	run(2000); // 2 s
	size_t hb = of(MAVLINK_MSG_ID_HEARTBEAT).size(), att = of(MAVLINK_MSG_ID_ATTITUDE).size(),
	       hud = of(MAVLINK_MSG_ID_VFR_HUD).size(), press = of(MAVLINK_MSG_ID_SCALED_PRESSURE).size();
	EXPECT_NEAR((double)hb, 2 * cfg_.heartbeat_hz, 1) << "heartbeats in 2 s";
	EXPECT_NEAR((double)att, 2 * cfg_.attitude_hz, 1) << "ATTITUDE in 2 s";
	EXPECT_NEAR((double)hud, 2 * cfg_.depth_hz, 1) << "VFR_HUD in 2 s";
	EXPECT_NEAR((double)press, 2 * cfg_.depth_hz, 1) << "SCALED_PRESSURE in 2 s";
	EXPECT_EQ(out_.size(), sent_ - sent_before)
		<< "every datagram sent is one signed message the vision link accepts";
	EXPECT_EQ(vision_.stats.rx_bad_crc + vision_.stats.rx_bad_signature + vision_.stats.rx_unsigned +
			  vision_.stats.rx_replay + vision_.stats.rx_truncated,
		  0u);

	ASSERT_FALSE(of(MAVLINK_MSG_ID_HEARTBEAT).empty());
	mavlink_heartbeat_t h;
	mavlink_msg_heartbeat_decode(&of(MAVLINK_MSG_ID_HEARTBEAT)[0], &h);
	EXPECT_EQ(h.type, MAV_TYPE_SUBMARINE);
	EXPECT_EQ(h.custom_mode, (uint32_t)CONTROL_MODE_DISARMED);
	EXPECT_EQ(h.base_mode & MAV_MODE_FLAG_SAFETY_ARMED, 0) << "disarmed";
	EXPECT_EQ(h.system_status, MAV_STATE_STANDBY);
	EXPECT_EQ(of(MAVLINK_MSG_ID_HEARTBEAT)[0].compid, DB_MAV_COMPID_CONTROL);
	const struct db_mav_peer *p = db_mav_peer(&vision_, DB_MAV_SYSID, DB_MAV_COMPID_CONTROL);
	ASSERT_NE(p, nullptr) << "the vision link sees the control stack as a peer";
	EXPECT_EQ(p->type, MAV_TYPE_SUBMARINE);

	ASSERT_FALSE(of(MAVLINK_MSG_ID_ATTITUDE).empty());
	EXPECT_NEAR(decode<mavlink_attitude_t>(of(MAVLINK_MSG_ID_ATTITUDE).back(), mavlink_msg_attitude_decode).roll,
		    0.3, 1e-5)
		<< "roll from the IMU quaternion";
	ASSERT_FALSE(of(MAVLINK_MSG_ID_VFR_HUD).empty());
	EXPECT_NEAR(decode<mavlink_vfr_hud_t>(of(MAVLINK_MSG_ID_VFR_HUD).back(), mavlink_msg_vfr_hud_decode).alt,
		    -1.5, 1e-4)
		<< "VFR_HUD alt is minus the depth";
	ASSERT_FALSE(of(MAVLINK_MSG_ID_SCALED_PRESSURE).empty());
	EXPECT_NEAR(decode<mavlink_scaled_pressure_t>(of(MAVLINK_MSG_ID_SCALED_PRESSURE).back(),
						      mavlink_msg_scaled_pressure_decode)
			    .press_abs,
		    pressure_at(1.5) / 100.0, 0.01)
		<< "hPa";

	// Armed: the heartbeat says so.
	arm_command(true);
	run(1000);
	bool armed = false;
	for (const mavlink_message_t &m : of(MAVLINK_MSG_ID_HEARTBEAT)) {
		mavlink_msg_heartbeat_decode(&m, &h);
		armed |= (h.base_mode & MAV_MODE_FLAG_SAFETY_ARMED) && h.custom_mode == CONTROL_MODE_IDLE &&
			 h.system_status == MAV_STATE_ACTIVE;
	}
	EXPECT_TRUE(armed) << "no armed HEARTBEAT after arming";
}

TEST_F(Control, UnsignedOrWronglySignedCommandsIgnored)
{
	imu_ready();
	depth_ready(0.0);
	run(5);
	db_mav dev, wrong;
	const uint8_t other_key[DB_MAV_KEY_BYTES] = {9, 9, 9};
	ASSERT_EQ(db_mav_init(&dev, DB_MAV_SYSID, DB_MAV_COMPID_VISION, 0, nullptr, true, kT0_us), 0);
	ASSERT_EQ(db_mav_init(&wrong, DB_MAV_SYSID, DB_MAV_COMPID_VISION, 2, other_key, false, kT0_us), 0);
	arm_command(true, &dev);
	arm_command(true, &wrong);
	run(5);
	EXPECT_EQ(c_.mode, CONTROL_MODE_DISARMED) << "armed by an unauthenticated command";
	EXPECT_TRUE(acks().empty()) << "no ACK to unauthenticated commands";
	EXPECT_EQ(c_.mav.stats.rx_unsigned, 1u);
	EXPECT_EQ(c_.mav.stats.rx_bad_signature, 1u);
}

TEST_F(Control, AllowUnsignedConfigAcceptsUnsignedLink)
{
	control_config dev_cfg = cfg_; // a copy, with the development switch
	dev_cfg.allow_unsigned = true;
	control dev_control;
	ASSERT_EQ(control_init(&dev_control, &robot_, &dev_cfg, &board_, nullptr, kT0_us), 0);
	db_mav dev, dev_monitor;
	ASSERT_EQ(db_mav_init(&dev, DB_MAV_SYSID, DB_MAV_COMPID_VISION, 0, nullptr, true, kT0_us), 0);
	ASSERT_EQ(db_mav_init(&dev_monitor, DB_MAV_SYSID, DB_MAV_COMPID_VISION, 0, nullptr, true, kT0_us), 0);
	monitor_ = &dev_monitor;
	imu_ready();
	depth_ready(0.0);
	for (int i = 0; i < 5; i++) {
		ASSERT_EQ(hal_clock_sleep_until(&board_.clock, t_), 0);
		fake_->depth.seq++;
		control_tick(&dev_control, t_);
		t_ += dev_control.period_us;
	}
	arm_command(true, &dev);
	ASSERT_EQ(hal_clock_sleep_until(&board_.clock, t_), 0);
	control_tick(&dev_control, t_);
	drain();
	EXPECT_EQ(dev_control.mode, CONTROL_MODE_IDLE);
	expect_one_ack(MAV_CMD_COMPONENT_ARM_DISARM, MAV_RESULT_ACCEPTED);
}

TEST_F(Control, GroundStationAcceptedOtherSystemsIgnored)
{
	imu_ready();
	depth_ready(0.0);
	run(5);
	// Addressed to another system: ignored, no ACK.
	arm_command(false);
	run(1);
	out_.clear();
	command(MAV_CMD_COMPONENT_ARM_DISARM, 1.0f, 7, DB_MAV_COMPID_CONTROL);
	command(MAV_CMD_COMPONENT_ARM_DISARM, 1.0f, DB_MAV_SYSID, 99);
	run(2);
	EXPECT_TRUE(acks().empty()) << "commands for others are not acknowledged";
	EXPECT_EQ(c_.mode, CONTROL_MODE_DISARMED);
	// An unknown command for us: UNSUPPORTED.
	command(MAV_CMD_NAV_TAKEOFF, 0);
	run(2);
	expect_one_ack(MAV_CMD_NAV_TAKEOFF, MAV_RESULT_UNSUPPORTED);
	// The ground station (sysid 255) may arm.
	db_mav gcs;
	ASSERT_EQ(db_mav_init(&gcs, DB_MAV_SYSID_GCS, MAV_COMP_ID_MISSIONPLANNER, 3, kKey, false, kT0_us), 0);
	arm_command(true, &gcs);
	run(2);
	EXPECT_EQ(c_.mode, CONTROL_MODE_IDLE) << "GCS arm command";
	// A foreign system may not.
	db_mav foreign;
	ASSERT_EQ(db_mav_init(&foreign, 42, 1, 4, kKey, false, kT0_us), 0);
	arm_command(false, &foreign);
	run(2);
	EXPECT_EQ(c_.mode, CONTROL_MODE_IDLE) << "disarmed by system 42";
	EXPECT_EQ(c_.mav.stats.rx_foreign, 1u);
}

TEST_F(Control, SensorErrorsCounted)
{
	fake_->imu_rc = -EIO;
	fake_->depth_rc = -EIO;
	run(10);
	EXPECT_EQ(c_.count.imu_errors, 10u);
	EXPECT_EQ(c_.count.depth_errors, 10u);
	EXPECT_FALSE(c_.imu_valid);
	EXPECT_FALSE(c_.depth_valid);
	fake_->imu_rc = -EAGAIN; // "no sample yet" is not an error
	fake_->depth_rc = -EAGAIN;
	run(10);
	EXPECT_EQ(c_.count.imu_errors, 10u);
	EXPECT_EQ(c_.count.depth_errors, 10u);
}

// ---- modes and failsafes on the fake HAL ------------------------------------------------------

// A dive in progress: armed, swimming at 2 m with the vision stack alive.
#define DIVING()                                                                                           \
	do {                                                                                               \
		arm_at(2.0);                                                                               \
		vision_heartbeat();                                                                        \
		depth_target(2.0f);                                                                        \
		run(10);                                                                                   \
		ASSERT_EQ(c_.mode, CONTROL_MODE_SWIM) << console();                                        \
		out_.clear();                                                                              \
	} while (0)

TEST_F(Control, ModeRequestsFollowTheTableAndRefusalsSayWhy)
{
	imu_ready();
	depth_ready(0.5);
	run(5);
	ASSERT_EQ(c_.mode, CONTROL_MODE_DISARMED);
	out_.clear();
	// DISARMED -> SWIM: arm first.
	command(MAV_CMD_DO_SET_MODE, (float)MAV_MODE_FLAG_CUSTOM_MODE_ENABLED);
	run(1);
	out_.clear();
	{
		db_mav_tick(&vision_, t_);
		mavlink_message_t msg;
		mavlink_msg_command_long_pack_status(vision_.sysid, vision_.compid, db_mav_tx(&vision_), &msg,
						     DB_MAV_SYSID, DB_MAV_COMPID_CONTROL, MAV_CMD_DO_SET_MODE, 0,
						     (float)MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, (float)CONTROL_MODE_SWIM,
						     0, 0, 0, 0, 0);
		push(vision_, msg);
	}
	run(1);
	expect_one_ack(MAV_CMD_DO_SET_MODE, MAV_RESULT_DENIED);
	ASSERT_EQ(statustexts(MAV_SEVERITY_WARNING).size(), 1u);
	EXPECT_NE(statustexts(MAV_SEVERITY_WARNING)[0].find("ARM first"), std::string::npos)
		<< statustexts(MAV_SEVERITY_WARNING)[0];
	// Armed: IDLE -> HOVER -> SWIM -> SURFACE -> IDLE, each acknowledged.
	out_.clear();
	arm_command(true);
	run(1);
	for (control_mode m : {CONTROL_MODE_HOVER, CONTROL_MODE_SWIM, CONTROL_MODE_SURFACE, CONTROL_MODE_IDLE}) {
		out_.clear();
		const char *why = nullptr;
		const std::string line = std::string("mode ") + mode_name(m) + " (command)";
		int before = console_lines_with(line);
		ASSERT_EQ(control_request_mode(&c_, m, &why), 0) << mode_name(m) << ": " << (why ? why : "");
		EXPECT_EQ(c_.mode, m);
		EXPECT_EQ(console_lines_with(line), before + 1) << console();
	}
	const char *why = nullptr;
	ASSERT_EQ(control_request_mode(&c_, CONTROL_MODE_WALK, &why), 0) << (why ? why : "");
	run(10);
	EXPECT_EQ(gait_current(&c_.gait) == GAIT_WALK || c_.gait.pending == GAIT_WALK, true)
		<< "WALK runs the walking gait (after zeroing)";
	ASSERT_EQ(control_request_mode(&c_, CONTROL_MODE_IDLE, &why), 0);
	EXPECT_EQ(control_request_mode(&c_, CONTROL_MODE_BOOT, &why), -EPERM);
	EXPECT_EQ(control_request_mode(&c_, CONTROL_MODE_IDLE, &why), -EPERM) << "already there";
	// SURFACE gives the depth target 0.
	depth_target(1.5f);
	run(2);
	ASSERT_EQ(control_request_mode(&c_, CONTROL_MODE_SURFACE, &why), 0);
	EXPECT_EQ(c_.depth_target_m, 0.0);
}

TEST_F(Control, LeakSurfacesWithinATickAndLatches)
{
	DIVING();
	fake_->gpio[HAL_GPIO_LEAK] = 1;
	run(1);
	EXPECT_EQ(c_.mode, CONTROL_MODE_SURFACE) << "leak: surface at once";
	EXPECT_EQ(c_.depth_target_m, 0.0);
	EXPECT_EQ(console_lines_with("failsafe leak: surface"), 1) << console();
	fake_->gpio[HAL_GPIO_LEAK] = 0;
	run_alive(3);
	EXPECT_EQ(c_.mode, CONTROL_MODE_SURFACE) << "latched";
	const char *why = nullptr;
	EXPECT_EQ(control_request_mode(&c_, CONTROL_MODE_SWIM, &why), -EPERM);
	EXPECT_NE(std::string(why).find("failsafe"), std::string::npos) << why;
	// Disarmed and re-armed without a leak: clear again.
	arm_command(false);
	run(2);
	ASSERT_EQ(c_.mode, CONTROL_MODE_DISARMED);
	arm_command(true);
	run(2);
	EXPECT_EQ(c_.mode, CONTROL_MODE_IDLE) << console();
	EXPECT_FALSE(c_.fsr.raised & (1u << FS_LEAK));
}

TEST_F(Control, KillSwitchStopsAllMotorsAndDoesNotSurface)
{
	DIVING();
	fake_->gpio[HAL_GPIO_KILL] = 1;
	run(1);
	EXPECT_EQ(c_.mode, CONTROL_MODE_FAULT);
	for (unsigned l = 0; l < DB_LEGS; l++)
		EXPECT_FALSE(fake_->motor_enabled[l]) << db_leg_name(l) << " still powered after the kill switch";
	unsigned cmds = fake_->motor_cmds[0];
	run(100);
	EXPECT_EQ(fake_->motor_cmds[0], cmds) << "no leg commands in FAULT";
	arm_command(true);
	run(1);
	EXPECT_EQ(c_.mode, CONTROL_MODE_FAULT) << "a FAULT is left only by DISARM";
}

TEST_F(Control, FailedDriveStopsItsLegAndSurfacesOnTheRest)
{
	DIVING();
	fake_->motor_ideal = false;
	fake_->motor[DB_LEG_MR].status = HAL_MOTOR_FAULT;
	run_s(0.04);
	EXPECT_EQ(c_.mode, CONTROL_MODE_SWIM) << "within drive_timeout_s";
	run_s(0.02);
	EXPECT_EQ(c_.mode, CONTROL_MODE_SURFACE);
	EXPECT_EQ(c_.legs_stopped, 1u << DB_LEG_MR);
	EXPECT_FALSE(fake_->motor_enabled[DB_LEG_MR]);
	EXPECT_TRUE(fake_->motor_enabled[DB_LEG_FL]) << "the other legs keep swimming";
	unsigned mr = fake_->motor_cmds[DB_LEG_MR], fl = fake_->motor_cmds[DB_LEG_FL];
	run(50);
	EXPECT_EQ(fake_->motor_cmds[DB_LEG_MR], mr) << "the stopped leg gets no commands";
	EXPECT_EQ(fake_->motor_cmds[DB_LEG_FL], fl + 50);
	EXPECT_EQ(console_lines_with("leg MR stopped"), 1) << console();
	// Two more: more than max_failed_drives, so all stop.
	fake_->motor[DB_LEG_FL].status = HAL_MOTOR_FAULT;
	fake_->motor[DB_LEG_HL].status = HAL_MOTOR_FAULT;
	run_s(0.1);
	EXPECT_EQ(c_.mode, CONTROL_MODE_FAULT);
}

TEST_F(Control, ImuNanOrFrozenSurfacesWithoutAttitudeHold)
{
	DIVING();
	fake_->imu.gyro_rad_s[1] = NAN;
	run_s(0.09);
	EXPECT_EQ(c_.mode, CONTROL_MODE_SWIM) << "within imu_timeout_s";
	run_s(0.02);
	EXPECT_EQ(c_.mode, CONTROL_MODE_SURFACE);
	EXPECT_TRUE(c_.open_loop_attitude);
	EXPECT_GT(c_.count.imu_rejected, 0u);
	fake_->imu.gyro_rad_s[1] = 0;
	run_alive(3);
	EXPECT_FALSE(c_.fsr.raised & (1u << FS_IMU)) << "a good IMU clears it after clear_s";
	// Frozen: seq advancing, values bit-identical.
	arm_command(false);
	run(1);
	DIVING();
	live_imu_ = false;
	fake_->imu_rc = 0;
	for (int i = 0; i < 120; i++) {
		fake_->imu.seq++;
		run(1);
	}
	EXPECT_EQ(c_.mode, CONTROL_MODE_SURFACE) << "a hung IMU filter repeating itself";
}

TEST_F(Control, DepthSensorStuckOrOutOfRangeSurfacesOpenLoop)
{
	DIVING();
	live_depth_ = false; // bit-identical readings with a fresh seq
	vision_heartbeat();
	for (int i = 0; i < 1900; i++) {
		if (i == 1000)
			vision_heartbeat();
		fake_->depth.seq++;
		run(1);
	}
	EXPECT_EQ(c_.mode, CONTROL_MODE_SWIM) << "within depth_stuck_s";
	for (int i = 0; i < 200; i++) {
		fake_->depth.seq++;
		run(1);
	}
	EXPECT_EQ(c_.mode, CONTROL_MODE_SURFACE);
	EXPECT_TRUE(c_.open_loop_depth);
	EXPECT_NEAR(c_.eff.heave, cfg_.open_loop_heave, 1e-9) << "a fixed up effort";
	// Out of range is rejected at once.
	arm_command(false);
	run(1);
	live_depth_ = true;
	DIVING();
	depth_pa_ = 4e6;
	run_s(0.6);
	EXPECT_EQ(c_.mode, CONTROL_MODE_SURFACE);
	EXPECT_GT(c_.count.depth_rejected, 0u);
}

TEST_F(Control, BatteryLowSurfacesCriticalDisarmsAtTheSurface)
{
	DIVING();
	// The failsafes judge the voltage low-passed over 1 s: from 16.4 V a step to 13.9 V is below
	// 14.0 V after ln(2.5 / 0.1) = 3.2 s, and low for battery_low_s (5 s) at 8.2 s.
	fake_->power.battery_v = 13.9;
	run_alive(0.5);
	EXPECT_GT(c_.battery_v, 14.0) << "a momentary sag is not a low battery";
	run_alive(7.4);
	EXPECT_EQ(c_.mode, CONTROL_MODE_SWIM) << "within battery_low_s of the filtered voltage crossing";
	run_alive(0.6);
	EXPECT_EQ(c_.mode, CONTROL_MODE_SURFACE);
	EXPECT_TRUE(c_.fsr.raised & (1u << FS_BATTERY_LOW));
	// 13.0 V: below 13.2 V after about 1.5 s, critical 2 s later.
	fake_->power.battery_v = 13.0;
	run_alive(3.8);
	EXPECT_TRUE(c_.fsr.raised & (1u << FS_BATTERY_CRITICAL));
	EXPECT_EQ(c_.mode, CONTROL_MODE_SURFACE) << "not yet at the surface";
	depth_ready(0.1);
	run_alive(2.5);
	EXPECT_EQ(c_.mode, CONTROL_MODE_DISARMED) << "surfaced on a critical battery: disarm";
	arm_command(true);
	run(2);
	EXPECT_EQ(c_.mode, CONTROL_MODE_DISARMED) << "arming refused on a critical battery";
}

TEST_F(Control, DepthLimitTemperatureAndAttitudeSurface)
{
	DIVING();
	depth_ready(cfg_.failsafe.depth_limit_m + 0.5);
	run(2);
	EXPECT_EQ(c_.mode, CONTROL_MODE_SURFACE);
	EXPECT_TRUE(c_.fsr.raised & (1u << FS_DEPTH_LIMIT));
	arm_command(false);
	run(1);
	depth_ready(2.0);
	DIVING();
	fake_->motor_ideal = false;
	for (unsigned l = 0; l < DB_LEGS; l++)
		fake_->motor[l].status = HAL_MOTOR_ENABLED;
	fake_->motor[DB_LEG_HL].temperature_c = cfg_.failsafe.temp_limit_c + 1;
	run(2);
	EXPECT_EQ(c_.mode, CONTROL_MODE_SURFACE);
	EXPECT_TRUE(c_.fsr.raised & (1u << FS_TEMPERATURE));
	fake_->motor[DB_LEG_HL].temperature_c = 30;
	arm_command(false);
	run(1);
	DIVING();
	imu_ready(1.4); // rolled 80 degrees
	run_s(cfg_.failsafe.attitude_s - 0.1);
	vision_heartbeat();
	EXPECT_EQ(c_.mode, CONTROL_MODE_SWIM) << "within attitude_s";
	run_s(0.2);
	EXPECT_EQ(c_.mode, CONTROL_MODE_SURFACE) << "capsized: surface";
}

// The hull's own air: a pressure above [water] surface_pressure_pa + hull_pressure_rise_pa, or an
// air temperature above hull_temp_limit_c, held for its delay, surfaces the robot.  The time
// bound is the delay plus one tick after the first sample over the limit is read.
TEST_F(Control, HullPressureSurfacesWithinItsTimeBound)
{
	const double limit_pa = cfg_.surface_pressure_pa + cfg_.hull_pressure_rise_pa;
	EXPECT_EQ(cfg_.failsafe.hull_pressure_max_pa, limit_pa) << "derived from [water] at load";
	EXPECT_EQ(cfg_.hull_pressure_rise_pa, 15000) << "config/control.ini's default (docs/control.md)";
	DIVING();
	fake_->hull.pressure_pa = limit_pa - 200;
	run_alive(2.0);
	EXPECT_EQ(c_.mode, CONTROL_MODE_SWIM) << "below the limit: warm air, not a leak";
	// The next hull sample reads over the limit (samples arrive every 100 ticks).
	fake_->hull.pressure_pa = limit_pa + 200;
	for (int i = 0; i < 100 && c_.hull_pressure_pa != fake_->hull.pressure_pa; i++)
		run(1);
	ASSERT_EQ(c_.hull_pressure_pa, fake_->hull.pressure_pa) << "the new sample was read";
	const uint64_t over_us = t_ - c_.period_us; // the tick that read it
	run_s(cfg_.failsafe.hull_pressure_s - 0.002);
	EXPECT_EQ(c_.mode, CONTROL_MODE_SWIM) << "within hull_pressure_s";
	EXPECT_FALSE(c_.fsr.raised & (1u << FS_HULL_PRESSURE));
	run(3);
	EXPECT_EQ(c_.mode, CONTROL_MODE_SURFACE) << "hull_pressure_s + 1 tick after " << over_us;
	EXPECT_TRUE(c_.fsr.raised & (1u << FS_HULL_PRESSURE));
	EXPECT_EQ(console_lines_with("failsafe hull_pressure: surface"), 1) << console();
	EXPECT_FALSE(c_.fsr.raised & (1u << FS_HULL_TEMP)) << "the air is 25 C";
	// Disarmed at the surface with the pressure still high: arming is refused.
	arm_command(false);
	run(2);
	arm_command(true);
	run(2);
	EXPECT_EQ(c_.mode, CONTROL_MODE_DISARMED) << console();
	EXPECT_GE(console_lines_with("hull pressure high"), 1) << console();
}

TEST_F(Control, HullTemperatureSurfacesWithinItsTimeBound)
{
	DIVING();
	fake_->motor_ideal = false;
	for (unsigned l = 0; l < DB_LEGS; l++) {
		fake_->motor[l].status = HAL_MOTOR_ENABLED;
		fake_->motor[l].temperature_c = 40;
	}
	fake_->hull.temperature_c = cfg_.failsafe.hull_temp_limit_c - 0.5;
	run_alive(2.0);
	EXPECT_EQ(c_.mode, CONTROL_MODE_SWIM);
	fake_->hull.temperature_c = cfg_.failsafe.hull_temp_limit_c + 0.5;
	for (int i = 0; i < 100 && c_.hull_temp_c != fake_->hull.temperature_c; i++)
		run(1);
	ASSERT_EQ(c_.hull_temp_c, fake_->hull.temperature_c) << "the new sample was read";
	run_s(cfg_.failsafe.hull_temp_s - 0.002);
	EXPECT_EQ(c_.mode, CONTROL_MODE_SWIM) << "within hull_temp_s";
	run(3);
	EXPECT_EQ(c_.mode, CONTROL_MODE_SURFACE);
	EXPECT_TRUE(c_.fsr.raised & (1u << FS_HULL_TEMP));
	EXPECT_FALSE(c_.fsr.raised & (1u << FS_TEMPERATURE)) << "the drives are at 40 C";
	EXPECT_EQ(console_lines_with("failsafe hull_temp: surface"), 1) << console();
	// The drives' own failsafe is unchanged: a winding over temp_limit_c, 1 tick.
	fake_->hull.temperature_c = 30;
	fake_->motor[DB_LEG_FR].temperature_c = cfg_.failsafe.temp_limit_c + 1;
	run(2);
	EXPECT_TRUE(c_.fsr.raised & (1u << FS_TEMPERATURE));
}

// A breach deep down takes the air past the barometer's ceiling within a sample: a saturated
// reading is "at least the ceiling" and surfaces the robot, it is not garbage to be dropped
// (the review found it dropped, leaving only a warning).
TEST_F(Control, HullPressurePastTheSensorCeilingSurfaces)
{
	DIVING();
	fake_->hull.pressure_pa = 150000; // over HULL_MAX_PA (130 kPa): saturated
	run_alive(cfg_.failsafe.hull_pressure_s + 0.3);
	EXPECT_EQ(c_.mode, CONTROL_MODE_SURFACE) << console();
	EXPECT_TRUE(c_.fsr.raised & (1u << FS_HULL_PRESSURE));
	EXPECT_GT(c_.hull_pressure_pa, cfg_.failsafe.hull_pressure_max_pa) << "kept, clamped to the ceiling";
	EXPECT_GE(c_.count.hull_saturated, 10u);
	EXPECT_EQ(c_.count.hull_rejected, 0u);
}

// A leak input that cannot be read is taken as water after LEAK_UNREADABLE_TICKS (100 ms); one
// that is not wired (-ENODEV) reads dry; an unreadable kill switch keeps its last value.
TEST_F(Control, UnreadableLeakInputSurfacesUnwiredReadsDry)
{
	DIVING();
	fake_->gpio_rc[HAL_GPIO_LEAK] = -ENODEV;
	fake_->gpio_rc[HAL_GPIO_KILL] = -EIO;
	run_alive(1.0);
	EXPECT_EQ(c_.mode, CONTROL_MODE_SWIM) << "not wired: no leak; kill unreadable: unchanged";
	EXPECT_FALSE(c_.kill);
	EXPECT_GE(c_.count.gpio_errors, 1000u) << "the kill input's failed reads";
	fake_->gpio_rc[HAL_GPIO_LEAK] = -EIO;
	run(98);
	EXPECT_EQ(c_.mode, CONTROL_MODE_SWIM) << "a read error or two is not water";
	run(5);
	EXPECT_EQ(c_.mode, CONTROL_MODE_SURFACE) << "100 failed reads in a row: taken as a leak";
	EXPECT_TRUE(c_.fsr.raised & (1u << FS_LEAK));
}

TEST_F(Control, HullSensorBadOrStaleIsCountedAndWarnedNotActedOn)
{
	DIVING();
	// NaN and out-of-range samples: counted once per sample, the last valid one kept.
	fake_->hull.pressure_pa = NAN;
	const uint64_t before = c_.count.hull_rejected;
	run_alive(0.5);
	EXPECT_GE(c_.count.hull_rejected - before, 4u);
	EXPECT_LE(c_.count.hull_rejected - before, 6u) << "one per new sample, not per tick";
	EXPECT_FALSE(c_.hull_ok);
	EXPECT_EQ(c_.hull_pressure_pa, 101325.0) << "the last valid sample stays";
	fake_->hull.pressure_pa = 2000; // below any barometer's range: garbage, not a vacuum
	run_alive(0.8);
	EXPECT_TRUE(c_.fsr.raised & (1u << FS_HULL_SENSOR)) << "invalid for hull_timeout_s: warn";
	EXPECT_EQ(c_.mode, CONTROL_MODE_SWIM) << "a warning changes nothing";
	EXPECT_EQ(console_lines_with("failsafe hull_sensor: warn"), 1) << console();
	// A good sample again: ok, and the warning clears after clear_s.
	fake_->hull.pressure_pa = 101325;
	run_alive(cfg_.failsafe.clear_s + 0.3);
	EXPECT_TRUE(c_.hull_ok);
	EXPECT_FALSE(c_.fsr.raised & (1u << FS_HULL_SENSOR));
	// A stale sensor (seq stops) warns hull_timeout_s after its last new sample.
	live_hull_ = false;
	run_alive(cfg_.failsafe.hull_timeout_s - 0.2);
	EXPECT_FALSE(c_.fsr.raised & (1u << FS_HULL_SENSOR)) << "within hull_timeout_s";
	run_alive(0.4);
	EXPECT_FALSE(c_.hull_ok);
	EXPECT_TRUE(c_.fsr.raised & (1u << FS_HULL_SENSOR)) << "stale";
	EXPECT_EQ(c_.mode, CONTROL_MODE_SWIM);
	// Bus errors are counted per read.
	fake_->hull_rc = -EIO;
	run(10);
	EXPECT_EQ(c_.count.hull_errors, 10u);
}

TEST_F(Control, GroundStationSilenceOnlyWarns)
{
	DIVING();
	db_mav gcs;
	ASSERT_EQ(db_mav_init(&gcs, DB_MAV_SYSID_GCS, MAV_COMP_ID_MISSIONPLANNER, 3, kKey, false, kT0_us), 0);
	db_mav_tick(&gcs, t_);
	uint8_t buf[MAVLINK_MAX_PACKET_LEN];
	uint16_t n = db_mav_heartbeat(&gcs, MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, 0, 0, MAV_STATE_ACTIVE, buf);
	ASSERT_EQ(hal_fake_link_push(fake_, buf, n), 0);
	for (int s = 0; s < 6; s++) {
		run_s(1);
		vision_heartbeat();
	}
	EXPECT_TRUE(c_.fsr.raised & (1u << FS_GCS_LOST));
	EXPECT_EQ(c_.mode, CONTROL_MODE_SWIM) << "a silent ground station is only a warning";
	EXPECT_EQ(console_lines_with("failsafe gcs_lost: warn"), 1) << console();
}

TEST_F(Control, OperatorTextFromVisionReachesConsoleOledAndStatustext)
{
	imu_ready();
	depth_ready(0.5);
	run(5);
	out_.clear();
	db_mav_tick(&vision_, t_);
	mavlink_message_t msg;
	char text[50] = "FORWARD 3";
	mavlink_msg_divebuddy_operator_text_pack_status(vision_.sysid, vision_.compid, db_mav_tx(&vision_), &msg,
						       DB_MAV_SYSID, DB_MAV_COMPID_CONTROL, DIVEBUDDY_OPERATOR_TOKEN, text);
	push(vision_, msg);
	std::memset(text, 0, sizeof text);
	std::strcpy(text, "DIVE TO 3 M? YES/NO");
	mavlink_msg_divebuddy_operator_text_pack_status(vision_.sysid, vision_.compid, db_mav_tx(&vision_), &msg,
						       DB_MAV_SYSID, DB_MAV_COMPID_CONTROL, DIVEBUDDY_OPERATOR_PROMPT, text);
	push(vision_, msg);
	unsigned frames = fake_->frames;
	run_s(0.5);
	EXPECT_EQ(console_lines_with("TOKEN"), 1) << console();
	EXPECT_EQ(console_lines_with("DIVE TO 3 M? YES/NO"), 1) << console();
	bool mirrored = false;
	for (const std::string &st : statustexts(MAV_SEVERITY_NOTICE))
		mirrored |= st == "DIVE TO 3 M? YES/NO";
	EXPECT_TRUE(mirrored) << "the prompt is mirrored as a NOTICE STATUSTEXT";
	EXPECT_GT(fake_->frames, frames) << "the OLED was redrawn";
	int lit = 0;
	for (uint8_t b : fake_->fb)
		lit += __builtin_popcount(b);
	EXPECT_GT(lit, 200) << "header, token and prompt are drawn";
	{
		char path[] = "/tmp/divebuddy-oled-XXXXXX";
		int fd = mkstemp(path);
		ASSERT_GE(fd, 0);
		close(fd);
		EXPECT_EQ(hal_fake_display_save_png(fake_, path), 0);
		FILE *f = std::fopen(path, "rb");
		unsigned char sig[8] = {0};
		ASSERT_NE(f, nullptr);
		EXPECT_EQ(std::fread(sig, 1, 8, f), 8u);
		std::fclose(f);
		EXPECT_EQ(sig[1], 'P');
		EXPECT_EQ(sig[2], 'N');
		unlink(path);
	}
	// Addressed elsewhere: ignored.
	mavlink_msg_divebuddy_operator_text_pack_status(vision_.sysid, vision_.compid, db_mav_tx(&vision_), &msg, 9,
						       DB_MAV_COMPID_CONTROL, DIVEBUDDY_OPERATOR_INFO, text);
	push(vision_, msg);
	run(2);
	EXPECT_EQ(console_lines_with("DIVE TO 3 M? YES/NO"), 1);
}

TEST_F(Control, LoopStatsInTelemetryAndSustainedOverrunsSurface)
{
	imu_ready();
	depth_ready(0.5);
	run_s(1.5);
	std::vector<mavlink_message_t> st = of(MAVLINK_MSG_ID_DIVEBUDDY_LOOP_STATS);
	ASSERT_GE(st.size(), 12u) << "one entry per job at loop_stats_hz";
	std::set<std::string> names;
	for (const mavlink_message_t &m : st) {
		mavlink_divebuddy_loop_stats_t l = decode<mavlink_divebuddy_loop_stats_t>(m, mavlink_msg_divebuddy_loop_stats_decode);
		names.insert(std::string(l.name, strnlen(l.name, sizeof l.name)));
		EXPECT_GT(l.budget_ns, 0u);
		EXPECT_GT(l.count, 0u) << l.name;
	}
	for (const char *j : {"sensors", "link_rx", "safety", "gait", "legs", "heartbeat"})
		EXPECT_TRUE(names.count(j)) << "no stats for job " << j;

	// The loop's overrun detector raises the overrun failsafe: open-loop surfacing.
	static rt_loop loop;
	rt_loop_init(&loop, 1000, t_, 50, 1000000);
	c_.loop = &loop;
	arm_at(2.0);
	vision_heartbeat();
	depth_target(2.0f);
	run(10);
	ASSERT_EQ(c_.mode, CONTROL_MODE_SWIM);
	loop.overrun.alarm = true;
	run(1);
	EXPECT_EQ(c_.mode, CONTROL_MODE_SURFACE);
	EXPECT_TRUE(c_.open_loop_depth);
	c_.loop = nullptr;
}

TEST_F(Control, OutOfRangeModeNumbersAreRefusedNotConverted)
{
	arm_at(0.5);
	for (float p2 : {1e30f, -1.0f, NAN, 7.5e9f, 300.0f}) {
		out_.clear();
		db_mav_tick(&vision_, t_);
		mavlink_message_t msg;
		mavlink_msg_command_long_pack_status(vision_.sysid, vision_.compid, db_mav_tx(&vision_), &msg,
						     DB_MAV_SYSID, DB_MAV_COMPID_CONTROL, MAV_CMD_DO_SET_MODE, 0,
						     (float)MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, p2, 0, 0, 0, 0, 0);
		push(vision_, msg);
		run(1);
		expect_one_ack(MAV_CMD_DO_SET_MODE, MAV_RESULT_DENIED);
		EXPECT_EQ(c_.mode, CONTROL_MODE_IDLE) << "param2 " << p2;
	}
	out_.clear();
	db_mav_tick(&vision_, t_);
	mavlink_message_t msg;
	mavlink_msg_command_long_pack_status(vision_.sysid, vision_.compid, db_mav_tx(&vision_), &msg, DB_MAV_SYSID,
					     DB_MAV_COMPID_CONTROL, MAV_CMD_DO_SET_MODE, 0, 1e38f,
					     (float)CONTROL_MODE_HOVER, 0, 0, 0, 0, 0);
	push(vision_, msg);
	run(1);
	expect_one_ack(MAV_CMD_DO_SET_MODE, MAV_RESULT_DENIED);
	EXPECT_EQ(c_.mode, CONTROL_MODE_IDLE) << "a flag word of 1e38";
}

} // namespace
