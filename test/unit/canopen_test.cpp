// SPDX-License-Identifier: Apache-2.0
// The CANopen master (hal/linux/canopen_master.c) and six CiA 402 drive emulators
// (sim/cia402_drive.cpp) on the in-memory CAN bus (hal/fake/can_mem.c), stepped 1 ms at a time:
// boot and PDO set-up by SDO, enable, CSP round trip, heartbeat loss, EMCY + fault reset, quick
// stop, bus-off, error passive, malformed frames, fuzz; and the hal_motor ops on top.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "../../hal/fake/can_mem.h"
#include "../../hal/linux/can_socketcan.h"
#include "../../hal/linux/canopen_master.h"
#include "../../hal/linux/motor_canopen.h"
#include "../../sim/cia402_drive.h"

using db::sim::Cia402Drive;

namespace {

constexpr uint64_t kTickUs = 1000; // the control loop's period

struct Rig {
	std::unique_ptr<can_mem_bus> bus{new can_mem_bus};
	db_can_port *mport = nullptr;
	canopen_master_config cfg{};
	canopen_master master{};
	hal_motor motor{};
	std::vector<db_can_port *> dports;
	std::vector<std::unique_ptr<Cia402Drive>> drives;
	uint64_t now = 0;
	uint64_t ticks = 0;

	explicit Rig(std::function<void(canopen_master_config &, std::vector<Cia402Drive::Params> &)> tweak = {})
	{
		can_mem_bus_init(bus.get(), 1234);
		mport = can_mem_port_open(bus.get());
		canopen_master_config_default(&cfg);
		std::vector<Cia402Drive::Params> params(CANOPEN_MAX_NODES);
		for (unsigned i = 0; i < CANOPEN_MAX_NODES; i++) {
			params[i].node_id = cfg.node_id[i];
			params[i].device_name = "emulated leg drive " + std::to_string(i);
		}
		if (tweak)
			tweak(cfg, params);
		char err[256] = "";
		int rc = canopen_master_init(&master, &cfg, mport, err);
		EXPECT_EQ(rc, 0) << err;
		motor_canopen_open(&motor, &master);
		for (unsigned i = 0; i < cfg.n_nodes; i++) {
			dports.push_back(can_mem_port_open(bus.get()));
			drives.emplace_back(new Cia402Drive(dports.back(), params[i]));
		}
	}

	void power_on()
	{
		for (auto &d : drives)
			d->power_on(now);
		canopen_master_start(&master, now);
	}

	void tick()
	{
		now += kTickUs;
		ticks++;
		can_mem_set_time(bus.get(), now);
		canopen_master_process(&master, now);
		for (auto &d : drives)
			d->process(now);
	}

	// Ticks until pred() holds; returns how many it took, or max_ticks + 1.
	uint64_t run_until(const std::function<bool()> &pred, uint64_t max_ticks)
	{
		for (uint64_t k = 0; k <= max_ticks; k++) {
			if (pred())
				return k;
			tick();
		}
		return max_ticks + 1;
	}
	void run(uint64_t n)
	{
		for (uint64_t k = 0; k < n; k++)
			tick();
	}

	hal_motor_state read(unsigned leg)
	{
		hal_motor_state st{};
		int rc = hal_motor_read(&motor, leg, &st);
		EXPECT_EQ(rc, 0) << "leg " << leg;
		return st;
	}
	bool all_status(hal_motor_status s)
	{
		for (unsigned i = 0; i < cfg.n_nodes; i++) {
			hal_motor_state st{};
			if (hal_motor_read(&motor, i, &st) || st.status != s)
				return false;
		}
		return true;
	}
	void enable_all()
	{
		for (unsigned i = 0; i < cfg.n_nodes; i++)
			EXPECT_EQ(hal_motor_enable(&motor, i), 0) << "leg " << i;
	}
	// Boot, configure and enable everything; fails the test if it takes too long.
	void bring_up()
	{
		power_on();
		ASSERT_LE(run_until([&] { return canopen_master_all_ready(&master); }, 500), 500u)
			<< "not all drives configured";
		enable_all();
		ASSERT_LE(run_until([&] { return all_status(HAL_MOTOR_ENABLED); }, 100), 100u) << "not all enabled";
	}
	uint32_t sync_period_ticks() const { return cfg.sync_period_us / kTickUs; }
};

hal_motor_cmd cmd(double angle, double vel = 0, double torque = 5)
{
	hal_motor_cmd c{};
	c.angle_rad = angle;
	c.velocity_ff_rad_s = vel;
	c.torque_limit_n_m = torque;
	return c;
}

} // namespace

// ---- wire-level figures --------------------------------------------------------------------

TEST(CanFrameBits, WorstCaseAndExactStuffing)
{
	EXPECT_EQ(db_can_frame_bits(false, 0, false), 47u);
	EXPECT_EQ(db_can_frame_bits(false, 8, false), 111u);
	EXPECT_EQ(db_can_frame_bits(false, 0, true), 55u);
	EXPECT_EQ(db_can_frame_bits(false, 1, true), 65u);
	EXPECT_EQ(db_can_frame_bits(false, 4, true), 95u);
	EXPECT_EQ(db_can_frame_bits(false, 6, true), 115u);
	EXPECT_EQ(db_can_frame_bits(false, 8, true), 135u);
	// exact length lies between the nominal and the worst case; all-zero data stuffs heavily
	db_can_frame zeros{};
	zeros.id = 0x000;
	zeros.dlc = 8;
	unsigned z = can_mem_frame_bits(&zeros);
	EXPECT_GT(z, 111u);
	EXPECT_LE(z, 135u);
	db_can_frame alt{};
	alt.id = 0x555;
	alt.dlc = 8;
	std::memset(alt.data, 0x55, 8);
	EXPECT_LT(can_mem_frame_bits(&alt), z) << "alternating bits need fewer stuff bits than zeros";
}

TEST(CanopenBudget, DefaultFitsSeventyPercentAndOneKilohertzDoesNot)
{
	canopen_master_config cfg;
	canopen_master_config_default(&cfg);
	double load = canopen_bus_load_worst(&cfg);
	EXPECT_NEAR(load, 0.605, 0.002);
	EXPECT_LE(load, 0.70);
	cfg.sync_period_us = 1000;
	EXPECT_GT(canopen_bus_load_worst(&cfg), 2.0) << "6 drives x 1 kHz cannot fit classic CAN";
	can_mem_bus bus;
	can_mem_bus_init(&bus, 1);
	canopen_master m;
	char err[256] = "";
	EXPECT_EQ(canopen_master_init(&m, &cfg, can_mem_port_open(&bus), err), -EINVAL);
	EXPECT_NE(std::string(err).find("bus load"), std::string::npos) << err;
}

TEST(CanopenDecode, StatuswordAndEmcyClasses)
{
	EXPECT_EQ(cia402_decode(0x0240), CIA402_SWITCH_ON_DISABLED);
	EXPECT_EQ(cia402_decode(0x0231), CIA402_READY_TO_SWITCH_ON);
	EXPECT_EQ(cia402_decode(0x0233), CIA402_SWITCHED_ON);
	EXPECT_EQ(cia402_decode(0x1237), CIA402_OPERATION_ENABLED);
	EXPECT_EQ(cia402_decode(0x0217), CIA402_QUICK_STOP_ACTIVE);
	EXPECT_EQ(cia402_decode(0x020F), CIA402_FAULT_REACTION_ACTIVE);
	EXPECT_EQ(cia402_decode(0x0208), CIA402_FAULT);
	EXPECT_STREQ(canopen_emcy_class(0x2310), "current");
	EXPECT_STREQ(canopen_emcy_class(0x4310), "temperature");
	EXPECT_STREQ(canopen_emcy_class(0x8130), "communication");
	EXPECT_STREQ(canopen_emcy_class(0x8210), "protocol");
	EXPECT_STREQ(canopen_emcy_class(0xFF01), "device specific");
	EXPECT_STREQ(canopen_emcy_class(0x0000), "error reset");
}

// ---- boot, configuration, enable ------------------------------------------------------------

TEST(Canopen, BootConfiguresPdosBySdoAndEnablesAllSix)
{
	Rig r;
	r.power_on();
	uint64_t cfg_ticks = r.run_until([&] { return canopen_master_all_ready(&r.master); }, 500);
	ASSERT_LE(cfg_ticks, 500u) << "start-up did not finish";
	for (unsigned i = 0; i < 6; i++) {
		const canopen_node &n = r.master.node[i];
		EXPECT_EQ(n.phase, CANOPEN_PHASE_READY);
		EXPECT_EQ(std::string(n.device_name), "emulated leg drive " + std::to_string(i)) << "segmented upload";
		EXPECT_EQ(n.device_type & 0xFFFF, 402u);
		EXPECT_EQ(n.rated_torque_mnm, 100u);
		Cia402Drive &d = *r.drives[i];
		EXPECT_EQ(d.nmt_state(), 0x05);
		EXPECT_EQ(d.mode_display(), 8) << "CSP";
		uint32_t v = 0;
		ASSERT_TRUE(d.read_object(0x1600, 1, v));
		EXPECT_EQ(v, 0x607A0020u);
		ASSERT_TRUE(d.read_object(0x1601, 1, v));
		EXPECT_EQ(v, 0x60400010u);
		ASSERT_TRUE(d.read_object(0x1A00, 0, v));
		EXPECT_EQ(v, 3u);
		ASSERT_TRUE(d.read_object(0x1A00, 3, v));
		EXPECT_EQ(v, 0x60780010u);
		ASSERT_TRUE(d.read_object(0x1A01, 2, v));
		EXPECT_EQ(v, 0x20100010u);
		ASSERT_TRUE(d.read_object(0x1800, 1, v));
		EXPECT_EQ(v, 0x180u + n.id) << "TPDO1 enabled on its default id";
		ASSERT_TRUE(d.read_object(0x1017, 0, v));
		EXPECT_EQ(v, CANOPEN_HEARTBEAT_MS);
		ASSERT_TRUE(d.read_object(0x60C2, 1, v));
		EXPECT_EQ(v, 4u) << "interpolation period = SYNC period";
		EXPECT_EQ(d.state(), Cia402Drive::State::ReadyToSwitchOn) << "disabled = Shutdown: power stage off";
	}
	EXPECT_EQ(r.master.stats.sdo_timeouts, 0u);
	EXPECT_EQ(r.master.stats.sdo_aborts_rx, 0u);
	EXPECT_TRUE(r.all_status(HAL_MOTOR_DISABLED));
	r.enable_all();
	uint64_t en_ticks = r.run_until([&] { return r.all_status(HAL_MOTOR_ENABLED); }, 200);
	uint64_t en_syncs = en_ticks / r.sync_period_ticks();
	EXPECT_LE(en_syncs, 6u) << "Shutdown, Switch On, Enable Operation: one SYNC each, plus latency";
	for (auto &d : r.drives)
		EXPECT_EQ(d->state(), Cia402Drive::State::OperationEnabled);
	std::printf("[ boot    ] configured in %llu ms, enabled in %llu SYNC cycles\n",
		    (unsigned long long)cfg_ticks, (unsigned long long)en_syncs);
}

TEST(Canopen, CspSetpointsReachTheDrivesAndPositionsComeBack)
{
	Rig r([](canopen_master_config &c, std::vector<Cia402Drive::Params> &p) {
		for (unsigned i = 3; i < 6; i++) { // right side mounted mirrored, with a zero offset
			c.direction[i] = -1;
			p[i].direction = -1;
			c.zero_offset_counts[i] = p[i].zero_offset_counts = 12345 * int32_t(i);
		}
	});
	r.bring_up();
	const double cpr = r.master.counts_per_rad;
	EXPECT_NEAR(cpr, 4096 * 100 / (2 * M_PI), 1e-6);
	for (unsigned i = 0; i < 6; i++) {
		hal_motor_cmd c = cmd(0.2 + 0.1 * i, 0.5, 4.0);
		ASSERT_EQ(hal_motor_command(&r.motor, i, &c), 0);
	}
	r.run(4 * r.sync_period_ticks());
	for (unsigned i = 0; i < 6; i++) {
		db::sim::DriveSetpoint sp = r.drives[i]->setpoint();
		EXPECT_TRUE(sp.enabled);
		EXPECT_NEAR(sp.angle_rad, 0.2 + 0.1 * i, 1.0 / cpr) << "leg " << i;
		EXPECT_NEAR(sp.velocity_ff_rad_s, 0.5, 1.0 / cpr);
		EXPECT_NEAR(sp.torque_limit_n_m, 4.0, 0.011) << "per mille of rated torque";
		hal_motor_state st = r.read(i);
		EXPECT_EQ(st.status, HAL_MOTOR_ENABLED);
		EXPECT_NEAR(st.angle_rad, 0.2 + 0.1 * i, 1.0 / cpr) << "leg " << i;
		EXPECT_NEAR(st.velocity_rad_s, 0.5, 1.0 / cpr);
		EXPECT_NEAR(st.temperature_c, 25.0, 0.05);
		EXPECT_GT(st.timestamp_us, r.now - 2 * r.cfg.sync_period_us);
		EXPECT_EQ(st.timestamp_us, r.master.sync_us) << "leg " << i << ": stamped with the SYNC it answers";
		EXPECT_EQ(st.timestamp_us % r.cfg.sync_period_us, 0u) << "the SYNCs of this rig fall on whole periods";
	}
	// on the wire: counts = angle * cpr * direction + offset
	uint32_t raw = 0;
	ASSERT_TRUE(r.drives[4]->read_object(0x607A, 0, raw));
	EXPECT_EQ(int32_t(raw), int32_t(std::llround(-(0.2 + 0.4) * cpr)) + 12345 * 4);
}

TEST(Canopen, CurrentAndTemperatureFromThePhysicsCallback)
{
	Rig r([](canopen_master_config &, std::vector<Cia402Drive::Params> &p) {
		p[2].physics = [](const db::sim::DriveSetpoint &sp, uint64_t) {
			db::sim::LegPhysical l;
			l.angle_rad = sp.enabled ? sp.angle_rad - 0.01 : 0.0; // a small following error
			l.velocity_rad_s = -1.5;
			l.current_a = 2.5;
			l.temperature_c = 41.3;
			return l;
		};
	});
	r.bring_up();
	hal_motor_cmd c = cmd(1.0);
	ASSERT_EQ(hal_motor_command(&r.motor, 2, &c), 0);
	r.run(4 * r.sync_period_ticks());
	hal_motor_state st = r.read(2);
	EXPECT_NEAR(st.angle_rad, 0.99, 1e-4);
	EXPECT_NEAR(st.velocity_rad_s, -1.5, 1e-4);
	EXPECT_NEAR(st.current_a, 2.5, 0.01);
	EXPECT_NEAR(st.temperature_c, 41.3, 0.05);
}

TEST(Canopen, PositionUnwrapsAcrossTheInt32Boundary)
{
	Rig r([](canopen_master_config &c, std::vector<Cia402Drive::Params> &p) {
		c.zero_offset_counts[0] = p[0].zero_offset_counts = INT32_MAX - 1000;
	});
	r.bring_up();
	double last = r.read(0).angle_rad;
	EXPECT_NEAR(last, 0.0, 1e-9);
	for (int k = 1; k <= 40; k++) { // 0 .. 2 rad = 130 000 counts: past INT32_MAX
		hal_motor_cmd c = cmd(0.05 * k);
		ASSERT_EQ(hal_motor_command(&r.motor, 0, &c), 0);
		r.run(r.sync_period_ticks());
	}
	r.run(3 * r.sync_period_ticks());
	EXPECT_NEAR(r.read(0).angle_rad, 2.0, 1e-4);
	EXPECT_EQ(r.master.stats.rx_out_of_range, 0u);
}

TEST(Canopen, MeasuredBusLoadStaysUnderSeventyPercent)
{
	Rig r;
	r.bring_up();
	uint64_t bits0 = r.bus->bits, t0 = r.now;
	for (int k = 0; k < 2000; k++) { // 2 s of swimming
		double t = k * 1e-3;
		for (unsigned i = 0; i < 6; i++) {
			hal_motor_cmd c = cmd(0.6 * std::cos(2 * M_PI * 2 * t + i), -0.6 * 2 * M_PI * 2 * std::sin(2 * M_PI * 2 * t + i));
			ASSERT_EQ(hal_motor_command(&r.motor, i, &c), 0);
		}
		r.tick();
	}
	double load = double(r.bus->bits - bits0) / (double(r.now - t0) * 1e-6 * r.cfg.bitrate_bps);
	std::printf("[ busload ] measured %.3f of 1 Mbit/s (worst case computed %.3f)\n", load,
		    canopen_bus_load_worst(&r.cfg));
	EXPECT_LE(load, 0.70);
	EXPECT_LE(load, canopen_bus_load_worst(&r.cfg));
	EXPECT_GT(load, 0.45) << "every PDO should be on the wire";
}

// ---- faults --------------------------------------------------------------------------------

TEST(Canopen, HeartbeatLossDetectedWithinItsTimeout)
{
	Rig r;
	r.bring_up();
	r.drives[2]->set_heartbeat_stopped(true);
	uint64_t t_stop = r.now;
	uint64_t k = r.run_until([&] { return r.master.node[2].hb_lost; }, 400);
	ASSERT_LE(k, 400u) << "heartbeat loss never detected";
	uint64_t detect_us = r.now - t_stop;
	EXPECT_LE(detect_us, uint64_t(CANOPEN_HEARTBEAT_TIMEOUT_MS) * 1000 + 2 * kTickUs) << "timeout + receive latency";
	EXPECT_GE(detect_us, uint64_t(CANOPEN_HEARTBEAT_TIMEOUT_MS - CANOPEN_HEARTBEAT_MS) * 1000);
	EXPECT_EQ(r.read(2).status, HAL_MOTOR_FAULT);
	hal_motor_cmd c = cmd(0.1);
	EXPECT_EQ(hal_motor_command(&r.motor, 2, &c), -EPERM);
	EXPECT_EQ(hal_motor_enable(&r.motor, 2), -EIO) << "no answer: cannot enable";
	for (unsigned i : {0u, 1u, 3u, 4u, 5u})
		EXPECT_EQ(r.read(i).status, HAL_MOTOR_ENABLED) << "leg " << i;
	EXPECT_EQ(r.master.stats.heartbeat_losses, 1u);
	// it comes back: disable + enable clears the latched fault
	r.drives[2]->set_heartbeat_stopped(false);
	r.run(2 * CANOPEN_HEARTBEAT_MS);
	EXPECT_EQ(r.read(2).status, HAL_MOTOR_FAULT) << "latched until enabled again";
	EXPECT_EQ(hal_motor_disable(&r.motor, 2), 0);
	EXPECT_EQ(hal_motor_enable(&r.motor, 2), 0);
	EXPECT_LE(r.run_until([&] { return r.read(2).status == HAL_MOTOR_ENABLED; }, 100), 100u);
}

TEST(Canopen, SilentDriveIsLostByPdoTimeout)
{
	Rig r;
	r.bring_up();
	r.drives[5]->set_silent(true);
	uint64_t k = r.run_until([&] { return r.read(5).status == HAL_MOTOR_FAULT; }, 200);
	EXPECT_LE(k * kTickUs, r.cfg.pdo_timeout_us + 2 * r.cfg.sync_period_us);
	EXPECT_EQ(r.master.stats.pdo_timeouts, 1u);
}

TEST(Canopen, EmcyAndFaultReportedThenClearedByFaultReset)
{
	Rig r;
	r.bring_up();
	r.drives[1]->inject_fault(0x2310); // continuous over-current
	ASSERT_LE(r.run_until([&] { return r.read(1).status == HAL_MOTOR_FAULT; }, 3 * r.sync_period_ticks()),
		  3 * r.sync_period_ticks());
	const canopen_node &n = r.master.node[1];
	EXPECT_EQ(n.emcy_count, 1u);
	EXPECT_EQ(n.emcy_code, 0x2310);
	EXPECT_EQ(n.emcy_register & 0x03, 0x03) << "generic + current bits";
	EXPECT_STREQ(canopen_emcy_class(n.emcy_code), "current");
	EXPECT_EQ(n.state, CIA402_FAULT);
	EXPECT_FALSE(r.drives[1]->setpoint().enabled);
	hal_motor_cmd c = cmd(0.0);
	EXPECT_EQ(hal_motor_command(&r.motor, 1, &c), -EPERM);
	r.run(20);
	EXPECT_EQ(r.read(1).status, HAL_MOTOR_FAULT) << "no reset without enable";
	EXPECT_EQ(hal_motor_disable(&r.motor, 1), 0);
	EXPECT_EQ(hal_motor_enable(&r.motor, 1), 0);
	ASSERT_LE(r.run_until([&] { return r.read(1).status == HAL_MOTOR_ENABLED; }, 100), 100u);
	EXPECT_EQ(r.drives[1]->state(), Cia402Drive::State::OperationEnabled);
	EXPECT_EQ(n.emcy_count, 2u) << "the drive's error-reset EMCY";
	EXPECT_EQ(n.emcy_code, 0x0000);
}

TEST(Canopen, OverTemperatureTripsTheDriveWithAnEmcy)
{
	double temp = 60;
	Rig r([&](canopen_master_config &, std::vector<Cia402Drive::Params> &p) {
		p[0].physics = [&temp](const db::sim::DriveSetpoint &sp, uint64_t) {
			db::sim::LegPhysical l;
			l.angle_rad = sp.angle_rad;
			l.temperature_c = temp;
			return l;
		};
	});
	r.bring_up();
	temp = 130;
	ASSERT_LE(r.run_until([&] { return r.read(0).status == HAL_MOTOR_FAULT; }, 20), 20u);
	EXPECT_EQ(r.master.node[0].emcy_code, 0x4310);
}

TEST(Canopen, QuickStopEndsSwitchOnDisabledAndCanBeReenabled)
{
	Rig r;
	r.bring_up();
	ASSERT_EQ(canopen_master_quick_stop(&r.master, 0), 0);
	bool saw_qsa = false;
	uint64_t k = r.run_until(
		[&] {
			saw_qsa |= r.drives[0]->state() == Cia402Drive::State::QuickStopActive;
			return r.drives[0]->state() == Cia402Drive::State::SwitchOnDisabled;
		},
		100);
	EXPECT_LE(k, 100u);
	EXPECT_TRUE(saw_qsa);
	r.run(2 * r.sync_period_ticks());
	EXPECT_EQ(r.read(0).status, HAL_MOTOR_DISABLED);
	hal_motor_cmd c = cmd(0.3);
	EXPECT_EQ(hal_motor_command(&r.motor, 0, &c), -EPERM);
	EXPECT_EQ(r.read(1).status, HAL_MOTOR_ENABLED);
	EXPECT_EQ(hal_motor_enable(&r.motor, 0), 0);
	EXPECT_LE(r.run_until([&] { return r.read(0).status == HAL_MOTOR_ENABLED; }, 100), 100u);
}

TEST(Canopen, BusOffDetectedAndRecoveredByRestart)
{
	Rig r;
	r.bring_up();
	can_mem_set_state(r.mport, DB_CAN_STATE_BUS_OFF);
	r.tick();
	EXPECT_EQ(r.master.stats.bus_off_events, 1u);
	EXPECT_EQ(r.master.bus, DB_CAN_STATE_BUS_OFF);
	EXPECT_TRUE(r.all_status(HAL_MOTOR_FAULT));
	uint32_t syncs = r.master.stats.sync_sent;
	hal_motor_cmd c = cmd(0.0);
	EXPECT_EQ(hal_motor_command(&r.motor, 0, &c), -EPERM);
	EXPECT_EQ(hal_motor_enable(&r.motor, 0), -EIO);
	r.run(r.cfg.bus_off_restart_us / kTickUs - 2);
	EXPECT_EQ(r.master.bus, DB_CAN_STATE_BUS_OFF) << "waits before restarting";
	EXPECT_EQ(r.master.stats.sync_sent, syncs) << "nothing sent while bus-off";
	EXPECT_LE(r.run_until([&] { return r.master.bus != DB_CAN_STATE_BUS_OFF; }, 4), 4u);
	EXPECT_EQ(r.master.stats.bus_restarts, 1u);
	r.run(3 * r.sync_period_ticks());
	r.enable_all();
	EXPECT_LE(r.run_until([&] { return r.all_status(HAL_MOTOR_ENABLED); }, 100), 100u);
}

TEST(Canopen, BusOffOnAnInterfaceThatCannotRestartWaitsForTheKernel)
{
	Rig r;
	r.bring_up();
	can_mem_port *mp = can_mem_port_of(r.mport);
	mp->restart_supported = false; // like vcan, or restart-ms set
	mp->state_supported = false;
	can_mem_set_state(r.mport, DB_CAN_STATE_BUS_OFF);
	r.run(300);
	EXPECT_EQ(r.master.bus, DB_CAN_STATE_BUS_OFF);
	can_mem_set_state(r.mport, DB_CAN_STATE_ACTIVE); // the kernel's restart-ms: RESTARTED frame
	r.run(3 * r.sync_period_ticks());
	EXPECT_EQ(r.master.bus, DB_CAN_STATE_ACTIVE);
	r.enable_all();
	EXPECT_LE(r.run_until([&] { return r.all_status(HAL_MOTOR_ENABLED); }, 100), 100u);
}

TEST(Canopen, ErrorPassiveIsCountedAndTrafficGoesOn)
{
	Rig r;
	r.bring_up();
	can_mem_set_state(r.mport, DB_CAN_STATE_PASSIVE);
	r.run(20);
	EXPECT_EQ(r.master.stats.error_passive_events, 1u);
	EXPECT_EQ(r.master.bus, DB_CAN_STATE_PASSIVE);
	EXPECT_TRUE(r.all_status(HAL_MOTOR_ENABLED));
	can_mem_set_state(r.mport, DB_CAN_STATE_ACTIVE);
	r.run(5);
	EXPECT_EQ(r.master.bus, DB_CAN_STATE_ACTIVE);
}

// ---- bad input -----------------------------------------------------------------------------

TEST(Canopen, MalformedFramesAreCountedNotFatal)
{
	Rig r;
	r.bring_up();
	canopen_master_stats s0 = r.master.stats;
	auto inject = [&](uint32_t id, uint8_t dlc, std::initializer_list<uint8_t> data, uint8_t flags = 0) {
		db_can_frame f{};
		f.id = id;
		f.dlc = dlc;
		f.flags = flags;
		unsigned k = 0;
		for (uint8_t b : data)
			f.data[k++] = b;
		ASSERT_EQ(can_mem_inject(r.mport, &f), 0);
	};
	inject(0x180 + 11, 3, {1, 2, 3});          // TPDO1 too short
	inject(0x280 + 12, 8, {});                 // TPDO2 too long
	inject(0x080 + 13, 2, {0x10, 0x23});       // EMCY too short
	inject(0x700 + 14, 0, {});                 // heartbeat without state
	inject(0x700 + 14, 1, {0x33});             // heartbeat with an impossible state
	inject(0x123, 8, {});                      // unknown id
	inject(0x180 + 99, 8, {});                 // a node we do not drive
	inject(0x580 + 15, 8, {0x60, 0, 0x10, 0}); // SDO answer nobody asked for
	inject(0x18FF0000, 8, {}, DB_CAN_FLAG_EXT);
	inject(0x180 + 11, 8, {}, DB_CAN_FLAG_RTR);
	inject(0x180 + 16, 8, {0x55, 0x00}); // statusword that is no CiA 402 state
	r.tick();
	const canopen_master_stats &s = r.master.stats;
	EXPECT_EQ(s.rx_bad_length - s0.rx_bad_length, 4u);
	EXPECT_EQ(s.rx_out_of_range - s0.rx_out_of_range, 1u);
	EXPECT_EQ(s.rx_unknown_id - s0.rx_unknown_id, 2u);
	EXPECT_EQ(s.sdo_unexpected - s0.sdo_unexpected, 1u);
	EXPECT_EQ(s.rx_ext - s0.rx_ext, 1u);
	EXPECT_EQ(s.rx_rtr - s0.rx_rtr, 1u);
	EXPECT_EQ(s.bad_statusword - s0.bad_statusword, 1u);
	r.run(10);
	EXPECT_TRUE(r.all_status(HAL_MOTOR_ENABLED)) << "bad frames are ignored";
}

TEST(Canopen, OutOfRangeValuesFromADriveAreRejected)
{
	Rig r;
	r.bring_up();
	uint32_t oor0 = r.master.stats.rx_out_of_range;
	r.drives[3]->out_of_range_next_tpdos(3);
	r.run(4 * r.sync_period_ticks());
	EXPECT_GE(r.master.stats.rx_out_of_range - oor0, 6u) << "TPDO1 (current) and TPDO2 (velocity, temperature)";
	hal_motor_state st = r.read(3);
	EXPECT_NEAR(st.temperature_c, 25.0, 0.05) << "the impossible 3276.7 C never reaches the loop";
	EXPECT_LT(std::fabs(st.current_a), 1.0);
	EXPECT_EQ(st.status, HAL_MOTOR_ENABLED);
}

TEST(Canopen, SdoToggleErrorIsAbortedCountedAndRetried)
{
	// One node, played by hand on the bus, to put a toggle error into a segmented upload.
	std::unique_ptr<can_mem_bus> bus(new can_mem_bus);
	can_mem_bus_init(bus.get(), 7);
	db_can_port *mp = can_mem_port_open(bus.get()), *np = can_mem_port_open(bus.get());
	canopen_master_config cfg;
	canopen_master_config_default(&cfg);
	cfg.n_nodes = 1;
	canopen_master m;
	char err[256];
	ASSERT_EQ(canopen_master_init(&m, &cfg, mp, err), 0) << err;
	uint64_t now = 0;
	canopen_master_start(&m, now);
	auto node_send = [&](uint32_t id, uint8_t dlc, std::vector<uint8_t> d) {
		db_can_frame f{};
		f.id = id;
		f.dlc = dlc;
		std::copy(d.begin(), d.end(), f.data);
		ASSERT_EQ(db_can_send(np, &f), 0);
	};
	auto master_sent = [&](db_can_frame &out) {
		now += 1000;
		can_mem_set_time(bus.get(), now);
		canopen_master_process(&m, now);
		bool got = false;
		db_can_frame f;
		while (db_can_recv(np, &f) == 0)
			if (f.id == 0x600u + 11) {
				out = f;
				got = true;
			}
		return got;
	};
	db_can_frame req{};
	node_send(0x700 + 11, 1, {0x00}); // boot-up
	ASSERT_TRUE(master_sent(req));
	EXPECT_EQ(req.data[0], 0x40); // upload 0x1000
	node_send(0x580 + 11, 8, {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00});
	ASSERT_TRUE(master_sent(req));
	node_send(0x580 + 11, 8, {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00});
	ASSERT_TRUE(master_sent(req));
	EXPECT_EQ(req.data[0], 0x40);
	EXPECT_EQ(req.data[1] | req.data[2] << 8, 0x1008);
	node_send(0x580 + 11, 8, {0x41, 0x08, 0x10, 0x00, 10, 0, 0, 0}); // segmented, 10 bytes
	ASSERT_TRUE(master_sent(req));
	EXPECT_EQ(req.data[0], 0x60) << "first segment request, toggle 0";
	node_send(0x580 + 11, 8, {0x10, 'a', 'b', 'c', 'd', 'e', 'f', 'g'}); // toggle 1: wrong
	ASSERT_TRUE(master_sent(req));
	EXPECT_EQ(m.stats.sdo_toggle_errors, 1u);
	// the abort went out first, then the retried upload: both to 0x600 + id
	db_can_frame f;
	(void)f;
	EXPECT_EQ(req.data[0], 0x40) << "the upload is retried";
	EXPECT_EQ(req.data[1] | req.data[2] << 8, 0x1008);
	node_send(0x580 + 11, 8, {0x41, 0x08, 0x10, 0x00, 10, 0, 0, 0});
	ASSERT_TRUE(master_sent(req));
	node_send(0x580 + 11, 8, {0x00, 'a', 'b', 'c', 'd', 'e', 'f', 'g'});
	ASSERT_TRUE(master_sent(req));
	EXPECT_EQ(req.data[0], 0x70) << "toggle 1";
	node_send(0x580 + 11, 8, {uint8_t(0x10 | (4 << 1) | 1), 'h', 'i', 'j', 0, 0, 0, 0}); // last, 3 bytes
	ASSERT_TRUE(master_sent(req));
	EXPECT_STREQ(m.node[0].device_name, "abcdefghij");
	EXPECT_EQ(req.data[0], 0x2B) << "next step: write 0x1017 (2 bytes)";
	// and a timeout: no answer for sdo_timeout -> abort + retry, counted
	for (int k = 0; k < 60; k++)
		(void)master_sent(req);
	EXPECT_EQ(m.stats.sdo_timeouts, 1u);
	EXPECT_EQ(req.data[0], 0x2B);
}

TEST(Canopen, EmulatorAbortsBadSdoRequests)
{
	std::unique_ptr<can_mem_bus> bus(new can_mem_bus);
	can_mem_bus_init(bus.get(), 9);
	db_can_port *cp = can_mem_port_open(bus.get()), *dp = can_mem_port_open(bus.get());
	Cia402Drive d(dp, Cia402Drive::Params{});
	d.power_on(0);
	db_can_frame f;
	while (db_can_recv(cp, &f) == 0) {
	}
	auto ask = [&](std::vector<uint8_t> req) {
		db_can_frame q{};
		q.id = 0x600 + 11;
		q.dlc = 8;
		std::copy(req.begin(), req.end(), q.data);
		EXPECT_EQ(db_can_send(cp, &q), 0);
		d.process(1000);
		db_can_frame a{};
		EXPECT_EQ(db_can_recv(cp, &a), 0);
		return a;
	};
	auto abort_code = [](const db_can_frame &a) {
		return uint32_t(a.data[4]) | uint32_t(a.data[5]) << 8 | uint32_t(a.data[6]) << 16 | uint32_t(a.data[7]) << 24;
	};
	db_can_frame a = ask({0x40, 0x34, 0x12, 0});
	EXPECT_EQ(a.data[0], 0x80);
	EXPECT_EQ(abort_code(a), 0x06020000u) << "no object";
	a = ask({0x2B, 0x41, 0x60, 0, 1, 0});
	EXPECT_EQ(abort_code(a), 0x06010002u) << "statusword is read-only";
	a = ask({0x2F, 0x60, 0x60, 0, 3});
	EXPECT_EQ(abort_code(a), 0x06090030u) << "only CSP";
	a = ask({0x23, 0x00, 0x16, 1, 0x20, 0, 0x7A, 0x60});
	EXPECT_EQ(abort_code(a), 0x08000022u) << "mapping a PDO that is on";
	a = ask({0x40, 0x08, 0x10, 0});
	EXPECT_EQ(a.data[0], 0x41) << "device name: segmented";
	a = ask({0x70});
	EXPECT_EQ(a.data[0], 0x80);
	EXPECT_EQ(abort_code(a), 0x05030000u) << "toggle bit not alternated";
}

TEST(Canopen, CorruptedFramesFromADriveDoNotCrashAndTheLegRecovers)
{
	Rig r;
	r.bring_up();
	canopen_master_stats s0 = r.master.stats;
	r.drives[4]->corrupt_next_frames(30);
	r.run(30 * r.sync_period_ticks());
	uint32_t bad = (r.master.stats.rx_bad_length - s0.rx_bad_length) +
		       (r.master.stats.rx_out_of_range - s0.rx_out_of_range) +
		       (r.master.stats.bad_statusword - s0.bad_statusword) + (r.master.stats.rx_unknown_id - s0.rx_unknown_id);
	EXPECT_GE(bad, 10u);
	(void)hal_motor_disable(&r.motor, 4);
	r.run(2 * CANOPEN_HEARTBEAT_MS);
	EXPECT_EQ(hal_motor_enable(&r.motor, 4), 0);
	EXPECT_LE(r.run_until([&] { return r.read(4).status == HAL_MOTOR_ENABLED; }, 200), 200u);
}

TEST(Canopen, FuzzRandomFramesAtMasterAndDrives)
{
	Rig r;
	r.bring_up();
	std::mt19937 rng(42);
	canopen_master_stats s0 = r.master.stats;
	uint32_t drive_rx0 = r.drives[0]->counters().rx_frames;
	for (int k = 0; k < 3000; k++) {
		for (int j = 0; j < 4; j++) {
			db_can_frame f{};
			uint32_t x = rng();
			// half the time an id from the CANopen function codes of our nodes, else anything
			f.id = (x & 1) ? ((x >> 1) & 0x780) + 11 + (x >> 12) % 6 : (x >> 1) & 0x7FF;
			f.dlc = uint8_t((x >> 16) % 9);
			f.flags = uint8_t((x >> 24) % 16 == 0 ? DB_CAN_FLAG_RTR : 0);
			for (auto &b : f.data)
				b = uint8_t(rng());
			(void)can_mem_inject(r.mport, &f);
			if (f.id != 0x000) // not NMT: the drives must stay up for the recovery check below
				(void)can_mem_inject(r.dports[rng() % 6], &f);
		}
		r.tick();
	}
	EXPECT_GT(r.master.stats.rx_frames, s0.rx_frames + 12000);
	uint32_t counted = (r.master.stats.rx_bad_length - s0.rx_bad_length) +
			   (r.master.stats.rx_unknown_id - s0.rx_unknown_id) +
			   (r.master.stats.rx_out_of_range - s0.rx_out_of_range) + (r.master.stats.rx_rtr - s0.rx_rtr);
	EXPECT_GT(counted, 1000u);
	EXPECT_GT(r.drives[0]->counters().rx_frames, drive_rx0 + 1000);
	// once the noise stops, everything comes back to Operation Enabled
	r.run(1500);
	ASSERT_LE(r.run_until([&] { return canopen_master_all_ready(&r.master); }, 2000), 2000u);
	for (unsigned i = 0; i < 6; i++) {
		(void)hal_motor_disable(&r.motor, i);
	}
	r.run(10);
	r.enable_all();
	EXPECT_LE(r.run_until([&] { return r.all_status(HAL_MOTOR_ENABLED); }, 200), 200u);
}

TEST(Canopen, RandomDropsAndCorruptionOnTheWireKeepTheLoopAlive)
{
	Rig r;
	r.bring_up();
	can_mem_set_fault_rates(r.bus.get(), 5, 5); // 0.5 % each
	for (int k = 0; k < 3000; k++) {
		for (unsigned i = 0; i < 6; i++) {
			hal_motor_cmd c = cmd(0.3 * std::sin(k * 1e-3 * 2 * M_PI));
			(void)hal_motor_command(&r.motor, i, &c);
		}
		r.tick();
	}
	EXPECT_GT(r.bus->dropped, 10u);
	EXPECT_GT(r.bus->corrupted, 10u);
	EXPECT_EQ(r.master.stats.bus_off_events, 0u);
}

// ---- hal_motor contract ----------------------------------------------------------------------

// Review findings, each a regression test: the receive stamps of the port run on another
// clock than the loop (SocketCAN's come from the wall clock), so a clock step must not change
// what the supervision decides.
TEST(Canopen, PortClockStepsDoNotDisableOrTripPdoSupervision)
{
	for (int64_t skew_us : {3600LL * 1000000, -300000LL}) {
		Rig r;
		r.bring_up();
		// Every frame from now on carries a stamp skew_us off the loop's clock.
		auto skewed_tick = [&] {
			r.now += kTickUs;
			can_mem_set_time(r.bus.get(), (uint64_t)((int64_t)r.now + skew_us));
			canopen_master_process(&r.master, r.now);
			for (auto &d : r.drives)
				d->process(r.now);
		};
		for (int k = 0; k < 100; k++)
			skewed_tick();
		EXPECT_TRUE(r.all_status(HAL_MOTOR_ENABLED)) << "skew " << skew_us << " us: no leg may fault";
		EXPECT_EQ(r.master.stats.pdo_timeouts, 0u);
		r.drives[2]->set_silent(true);
		for (int k = 0; k < 60; k++)
			skewed_tick();
		EXPECT_EQ(r.master.stats.pdo_timeouts, 1u) << "skew " << skew_us << " us: a silent drive is still lost by PDO timeout";
		EXPECT_EQ(r.read(2).status, HAL_MOTOR_FAULT);
	}
}

// A drive that stays faulted gets a few reset edges, each held until a statusword sampled after
// it came back, not a train of them at the loop rate (which took the bus to 0.76).
TEST(Canopen, FaultResetIsAHandshakeNotAFlood)
{
	Rig r;
	r.bring_up();
	for (int k = 0; k < 20; k++) {
		r.drives[0]->inject_fault(0x2310);
		r.tick();
	}
	ASSERT_EQ(hal_motor_enable(&r.motor, 0), 0);
	uint64_t bits0 = r.bus->bits;
	uint32_t tx0 = r.master.stats.tx_frames;
	for (int k = 0; k < 1000; k++) { // one second, the fault never clearing
		r.drives[0]->inject_fault(0x2310);
		r.tick();
	}
	uint32_t tx = r.master.stats.tx_frames - tx0;
	EXPECT_LT(tx, 1900u) << "the master's frames in 1 s (1810 with no fault at all)";
	EXPECT_LT((double)(r.bus->bits - bits0) / 1e6, 0.6) << "bus load";
	EXPECT_EQ(r.master.stats.fault_reset_failures, 1u) << "gave up after " << CANOPEN_FAULT_RESET_TRIES << " edges";
	EXPECT_EQ(r.read(0).status, HAL_MOTOR_FAULT) << "the fault stays reported";
	// A fault that clears on the first edge: one reset, and the leg is enabled again.
	r.drives[1]->inject_fault(0x2310);
	r.run(10);
	ASSERT_EQ(hal_motor_enable(&r.motor, 1), 0);
	EXPECT_LE(r.run_until([&] { return r.read(1).status == HAL_MOTOR_ENABLED; }, 60), 60u);
}

// After a fault latches, what RPDO1 carries is where the leg is, never an older target (the walk
// turns legs full circles: the position at enable may be turns away).
TEST(Canopen, TargetAfterAFaultLatchIsWhereTheLegIs)
{
	Rig r;
	r.bring_up();
	for (int k = 0; k < 3000; k++) { // three turns forward
		const hal_motor_cmd c = cmd(3 * 2 * M_PI * k / 3000.0);
		ASSERT_EQ(hal_motor_command(&r.motor, 0, &c), 0);
		r.tick();
	}
	ASSERT_GT(r.read(0).angle_rad, 18.0);
	r.drives[0]->set_heartbeat_stopped(true);
	ASSERT_LE(r.run_until([&] { return r.read(0).status == HAL_MOTOR_FAULT; }, 300), 300u);
	r.run(4 * r.sync_period_ticks());
	const double at = r.read(0).angle_rad; // where it stopped
	uint32_t target = 0;
	ASSERT_TRUE(r.drives[0]->read_object(0x607A, 0, target));
	EXPECT_NEAR(canopen_counts_to_rad(&r.master, 0, (int32_t)target), at, 0.01)
		<< "the drive's target after the latch";
}

TEST(MotorCanopen, ContractBeforeAndAfterBoot)
{
	Rig r;
	hal_motor_state st{};
	EXPECT_EQ(hal_motor_read(&r.motor, 0, &st), -EAGAIN) << "no sample before boot";
	EXPECT_EQ(hal_motor_read(&r.motor, 6, &st), -EINVAL);
	EXPECT_EQ(hal_motor_enable(&r.motor, 6), -EINVAL);
	EXPECT_EQ(hal_motor_disable(&r.motor, 6), -EINVAL);
	EXPECT_EQ(hal_motor_enable(&r.motor, 0), -EIO) << "not up yet";
	hal_motor_cmd c = cmd(0.1);
	EXPECT_EQ(hal_motor_command(&r.motor, 0, &c), -EPERM);
	r.bring_up();
	c.angle_rad = NAN;
	EXPECT_EQ(hal_motor_command(&r.motor, 0, &c), -EINVAL);
	c = cmd(0.1, INFINITY);
	EXPECT_EQ(hal_motor_command(&r.motor, 0, &c), -EINVAL);
	c = cmd(0.1, 0, -1);
	EXPECT_EQ(hal_motor_command(&r.motor, 0, &c), -EINVAL);
	c = cmd(0.1);
	EXPECT_EQ(hal_motor_command(&r.motor, 7, &c), -EINVAL);
	EXPECT_EQ(hal_motor_command(&r.motor, 0, &c), 0);
	EXPECT_EQ(hal_motor_disable(&r.motor, 0), 0);
	EXPECT_EQ(hal_motor_command(&r.motor, 0, &c), -EPERM);
	EXPECT_LE(r.run_until([&] { return r.read(0).status == HAL_MOTOR_DISABLED; }, 50), 50u);
	EXPECT_EQ(r.drives[0]->state(), Cia402Drive::State::ReadyToSwitchOn) << "Shutdown: power stage off";
	EXPECT_FALSE(r.drives[0]->setpoint().enabled);
}

// ---- SocketCAN on this host -------------------------------------------------------------------

TEST(CanSocketcan, OpenFailsClearlyWithoutKernelCan)
{
	can_socketcan c;
	char err[CAN_SOCKETCAN_ERR_LEN] = "";
	int rc = can_socketcan_open(&c, "vcan0", 0, 1 << 16, err);
	if (rc == 0) {
		can_socketcan_close(&c);
		GTEST_SKIP() << "this kernel has vcan0: the HIL suite covers it";
	}
	EXPECT_TRUE(rc == -EAFNOSUPPORT || rc == -ENODEV) << rc << ": " << err;
	if (rc == -EAFNOSUPPORT) {
		EXPECT_NE(std::string(err).find("no CAN in this kernel"), std::string::npos) << err;
	}
	EXPECT_EQ(can_socketcan_open(&c, "a-name-far-too-long-for-ifnamsiz", 0, 0, err), -EINVAL);
}
