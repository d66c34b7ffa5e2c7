// SPDX-License-Identifier: Apache-2.0
//
// The simulator's sensors, battery and scripted faults (sim/sensors.cpp, sensor_config.cpp,
// faults.cpp): rates and latency, bias and noise, fresh and salt water, saturation, the GPS at the
// surface, battery sag, and every fault kind as faults.h specifies it.  Run from the repo root
// (config/aqua.ini, config/sim-sensors.ini).
//
// Most tests hold the robot still and call Sensors::update without stepping the physics: the
// truth is then exact and constant, so what moves in a reading is the sensor's own doing.
#include <gtest/gtest.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "../../sim/faults.h"
#include "../../sim/physics.h"
#include "../../sim/sensor_config.h"
#include "../../sim/sensors.h"

namespace {

using namespace db::sim;

constexpr double kPi = 3.14159265358979323846;
constexpr uint64_t kTick_us = 1000;

struct Stats {
	double mean = 0, sd = 0;
};

Stats stats(const std::vector<double> &v)
{
	Stats s;
	for (double x : v)
		s.mean += x;
	s.mean /= static_cast<double>(v.size());
	for (double x : v)
		s.sd += (x - s.mean) * (x - s.mean);
	s.sd = std::sqrt(s.sd / static_cast<double>(v.size() - 1));
	return s;
}

double pressure_at(const World &w, double depth_m)
{
	return w.water.atmospheric_pa + w.water.density_kg_m3 * w.water.gravity_m_s2 * depth_m;
}

class SimSensors : public ::testing::Test {
protected:
	void SetUp() override
	{
		char err[DB_ROBOT_ERR_LEN] = "";
		const int rc = db_robot_load("config/aqua.ini", &robot_, err);
		ASSERT_EQ(rc, 0) << "db_robot_load(config/aqua.ini): " << err << " (run the test from the repo root)";
		robot_.buoyancy_ratio = 1.0; // neutral: a stepped robot stays where it is put
		cfg_ = sensor_config_defaults();
		sensor_config_resolve(cfg_, robot_);
	}
	// Update the sensors every tick over [from_us, to_us] (physics not stepped).
	static void hold(Sensors &s, const Physics &p, uint64_t from_us, uint64_t to_us)
	{
		for (uint64_t t = from_us; t <= to_us; t += kTick_us)
			s.update(t, p);
	}
	db_robot robot_{};
	World world_{};
	SensorConfig cfg_{};
};

class SimFaults : public SimSensors {
};

const double kAt2m[3] = {0, 0, -2};

// ---- configuration -----------------------------------------------------------------------------

TEST_F(SimSensors, ShippedConfigFileLoadsAndEqualsTheTableDefaults)
{
	SensorConfig c;
	std::string err;
	ASSERT_TRUE(sensor_config_load("config/sim-sensors.ini", robot_, c, err)) << err;
	const SensorConfig &d = cfg_;
	EXPECT_EQ(c.imu.timing.rate_hz, robot_.imu_rate_hz) << "-1 resolves to the robot file's rate";
	EXPECT_EQ(c.imu.gyro_noise_rad_s, robot_.imu_gyro_noise_rad_s);
	EXPECT_EQ(c.pressure.timing.rate_hz, robot_.depth_rate_hz);
	EXPECT_EQ(c.pressure.noise_pa, robot_.depth_noise_pa);
	EXPECT_EQ(c.imu.timing.latency_ms, d.imu.timing.latency_ms);
	for (int i = 0; i < 3; i++) {
		EXPECT_EQ(c.imu.gyro_bias_rad_s[i], d.imu.gyro_bias_rad_s[i]) << i;
		EXPECT_EQ(c.imu.accel_bias_m_s2[i], d.imu.accel_bias_m_s2[i]) << i;
		EXPECT_EQ(c.gps.antenna_m[i], d.gps.antenna_m[i]) << i;
	}
	EXPECT_EQ(c.imu.gyro_bias_walk_rad_s_sqrt_s, d.imu.gyro_bias_walk_rad_s_sqrt_s);
	EXPECT_EQ(c.imu.orientation_noise_rad, d.imu.orientation_noise_rad);
	EXPECT_EQ(c.pressure.timing.latency_ms, d.pressure.timing.latency_ms);
	EXPECT_EQ(c.pressure.resolution_pa, d.pressure.resolution_pa);
	EXPECT_EQ(c.pressure.full_scale_pa, 3e6);
	EXPECT_EQ(c.encoder.counts_per_rev, d.encoder.counts_per_rev);
	EXPECT_EQ(c.encoder.timing.latency_ms, d.encoder.timing.latency_ms);
	EXPECT_EQ(c.motor.current_noise_a, d.motor.current_noise_a);
	EXPECT_EQ(c.motor.temperature_noise_c, d.motor.temperature_noise_c);
	EXPECT_EQ(c.battery.cells, 4);
	EXPECT_EQ(c.battery.capacity_ah, d.battery.capacity_ah);
	EXPECT_EQ(c.battery.internal_resistance_ohm, d.battery.internal_resistance_ohm);
	EXPECT_EQ(c.battery.hotel_current_a, d.battery.hotel_current_a);
	for (unsigned i = 0; i < kOcvPoints; i++)
		EXPECT_EQ(c.battery.ocv_v[i], d.battery.ocv_v[i]) << i;
	EXPECT_EQ(c.leak.delay_ms, d.leak.delay_ms);
	EXPECT_EQ(c.gps.reacquire_s, d.gps.reacquire_s);
	EXPECT_EQ(c.gps.datum_lat_deg, 13.19);
	EXPECT_EQ(c.gps.datum_lon_deg, -59.64);
}

std::string load_text(const db_robot &robot, const char *text, bool &ok)
{
	char path[] = "/tmp/sim_sensors_test_XXXXXX";
	const int fd = mkstemp(path);
	if (fd < 0)
		return "mkstemp failed";
	FILE *f = fdopen(fd, "w");
	std::fputs(text, f);
	std::fclose(f);
	SensorConfig c;
	std::string err;
	ok = sensor_config_load(path, robot, c, err);
	std::remove(path);
	const std::string p(path);
	const size_t at = err.find(p);
	return at == std::string::npos ? err : "FILE" + err.substr(at + p.size());
}

TEST_F(SimSensors, ConfigErrorsNameFileLineSectionAndKey)
{
	const struct {
		const char *text, *want;
	} cases[] = {
		{"[imu]\nlatency_ms = 2\ngyro_noise_rad_s = fast\n", "FILE:3: [imu] gyro_noise_rad_s: 'fast' is not a number"},
		{"[pressure]\nresolution = 10\n", "FILE:2: [pressure] resolution: unknown key"},
		{"[battery]\ncells = 0\n", "FILE:2: [battery] cells: 0 is out of range"},
		{"[battery]\nocv_v = 3 3.1 3.2\n", "FILE:2: [battery] ocv_v"},
		{"[battery]\nocv_v = 3.0 3.4 3.3 3.6 3.7 3.7 3.8 3.9 4.0 4.1 4.2\n", "FILE: [battery] ocv_v: must not decrease"},
		{"[encoder]\nlatency_ms = 200\n", "FILE: [encoder] latency_ms: 200 ms at 1000 Hz"},
		{"[imu]\nrate_hz = 0\n", "FILE: [imu] rate_hz: must be > 0"},
	};
	for (const auto &c : cases) {
		bool ok = true;
		const std::string err = load_text(robot_, c.text, ok);
		EXPECT_FALSE(ok) << c.text;
		EXPECT_NE(err.find(c.want), std::string::npos) << "for:\n" << c.text << "expected '" << c.want
							       << "' in: " << err;
	}
	bool ok = false;
	const std::string err = load_text(robot_, "[gps]\nreacquire_s = 10\n", ok);
	EXPECT_TRUE(ok) << "every key is optional: " << err;
}

// ---- rates, latency, bias, noise ---------------------------------------------------------------

TEST_F(SimSensors, EachSensorSamplesAtItsRate)
{
	Physics p(robot_, world_);
	p.reset(kAt2m, 0);
	cfg_.imu.timing.latency_ms = cfg_.pressure.timing.latency_ms = cfg_.encoder.timing.latency_ms = 0;
	cfg_.gps.timing.latency_ms = 0;
	Sensors s(robot_, world_, cfg_, 7);
	hold(s, p, 0, 999000);
	EXPECT_EQ(s.imu().seq, 100u) << "imu at 100 Hz over 1 s";
	EXPECT_EQ(s.imu().timestamp_us, 990000u);
	EXPECT_EQ(s.depth().seq, 50u) << "pressure at 50 Hz";
	EXPECT_EQ(s.depth().timestamp_us, 980000u);
	EXPECT_EQ(s.motor(0).timestamp_us, 999000u) << "drives at 1 kHz";
	EXPECT_EQ(s.gps().timestamp_us, 0u) << "gps at 1 Hz";
}

TEST_F(SimSensors, AStepOfTruthAppearsExactlyOneLatencyLater)
{
	Physics p(robot_, world_);
	p.reset(kAt2m, 0);
	ASSERT_EQ(cfg_.imu.timing.latency_ms, 2);
	ASSERT_EQ(cfg_.pressure.timing.latency_ms, 20);
	Sensors s(robot_, world_, cfg_, 3);
	EXPECT_EQ(s.imu_status(), -EAGAIN);
	s.update(0, p);
	EXPECT_EQ(s.imu_status(), -EAGAIN) << "the t = 0 sample is still in flight";
	EXPECT_EQ(s.depth_status(), -EAGAIN);
	hold(s, p, 1000, 99000);
	ASSERT_EQ(s.imu_status(), 0);
	ASSERT_EQ(s.depth_status(), 0);
	const double before = s.depth().pressure_pa;
	EXPECT_NEAR(before, pressure_at(world_, 2), 100);

	// At t = 100 ms, 1 m deeper and yawed 90 degrees.
	const double deeper[3] = {0, 0, -3};
	p.reset(deeper, kPi / 2);
	const uint64_t T = 100000;
	hold(s, p, T, T + 1000);
	EXPECT_NEAR(s.imu().q_ned_frd[0], 1, 0.01) << "1 ms after: the old attitude";
	s.update(T + 2000, p);
	EXPECT_NEAR(s.imu().q_ned_frd[0], std::cos(kPi / 4), 0.01) << "2 ms (imu latency) after: the new one";
	EXPECT_EQ(s.imu().timestamp_us, T) << "stamped with its measurement time";
	hold(s, p, T + 3000, T + 19000);
	EXPECT_NEAR(s.depth().pressure_pa, before, 100) << "19 ms after: the old depth";
	s.update(T + 20000, p);
	EXPECT_NEAR(s.depth().pressure_pa, pressure_at(world_, 3), 100) << "20 ms (pressure latency) after";
	EXPECT_EQ(s.depth().timestamp_us, T);
}

TEST_F(SimSensors, ImuBiasShowsInTheMeanAndNoiseHasItsSigma)
{
	Physics p(robot_, world_);
	p.reset(kAt2m, 0);
	const double gb[3] = {0.01, -0.02, 0.03}, ab[3] = {0.1, -0.2, 0.3};
	for (int i = 0; i < 3; i++) {
		cfg_.imu.gyro_bias_rad_s[i] = gb[i];
		cfg_.imu.accel_bias_m_s2[i] = ab[i];
	}
	cfg_.imu.gyro_bias_walk_rad_s_sqrt_s = 0;
	cfg_.imu.orientation_noise_rad = 0.01;
	Sensors s(robot_, world_, cfg_, 11);
	std::vector<double> g[3], a[3], roll;
	uint32_t seq = 0;
	for (uint64_t t = 0; t <= 30000000; t += 10000) { // 30 s at the IMU's period: 3000 samples
		s.update(t, p);
		if (s.imu().seq == seq)
			continue;
		seq = s.imu().seq;
		const hal_imu_sample &m = s.imu();
		for (int i = 0; i < 3; i++) {
			g[i].push_back(m.gyro_rad_s[i]);
			a[i].push_back(m.accel_m_s2[i]);
		}
		const double *q = m.q_ned_frd;
		roll.push_back(std::atan2(2 * (q[0] * q[1] + q[2] * q[3]), 1 - 2 * (q[1] * q[1] + q[2] * q[2])));
	}
	ASSERT_GT(g[0].size(), 2900u);
	const double n = static_cast<double>(g[0].size());
	const double sg = robot_.imu_gyro_noise_rad_s, sa = robot_.imu_accel_noise_m_s2, gv = world_.water.gravity_m_s2;
	const double truth_a[3] = {0, 0, -gv};
	for (int i = 0; i < 3; i++) {
		const Stats G = stats(g[i]), A = stats(a[i]);
		EXPECT_NEAR(G.mean, gb[i], 4 * sg / std::sqrt(n)) << "gyro bias, axis " << i;
		EXPECT_NEAR(A.mean, truth_a[i] + ab[i], 4 * sa / std::sqrt(n)) << "accel bias, axis " << i;
		EXPECT_NEAR(G.sd, sg, 0.1 * sg) << "gyro sigma, axis " << i;
		EXPECT_NEAR(A.sd, sa, 0.1 * sa) << "accel sigma, axis " << i;
	}
	const Stats R = stats(roll);
	EXPECT_NEAR(R.mean, 0, 4 * 0.01 / std::sqrt(n));
	EXPECT_NEAR(R.sd, 0.01, 0.001) << "orientation noise, roll";
}

TEST_F(SimSensors, GyroBiasRandomWalksAtItsRate)
{
	Physics p(robot_, world_);
	p.reset(kAt2m, 0);
	cfg_.imu.gyro_noise_rad_s = 0; // only the walk moves the reading
	cfg_.imu.gyro_bias_walk_rad_s_sqrt_s = 0.01;
	Sensors s(robot_, world_, cfg_, 5);
	std::vector<double> steps;
	double last = 0;
	uint32_t seq = 0;
	for (uint64_t t = 0; t <= 20000000; t += 10000) {
		s.update(t, p);
		if (s.imu().seq == seq)
			continue;
		if (seq)
			steps.push_back(s.imu().gyro_rad_s[0] - last);
		seq = s.imu().seq;
		last = s.imu().gyro_rad_s[0];
	}
	const Stats st = stats(steps);
	const double want = 0.01 * std::sqrt(0.01); // per 10 ms sample
	EXPECT_NEAR(st.sd, want, 0.1 * want);
	EXPECT_NEAR(st.mean, 0, 4 * want / std::sqrt(static_cast<double>(steps.size())));
}

TEST_F(SimSensors, SameSeedSameSamplesOtherSeedOthers)
{
	Physics p(robot_, world_);
	p.reset(kAt2m, 0);
	Sensors a(robot_, world_, cfg_, 9), b(robot_, world_, cfg_, 9), c(robot_, world_, cfg_, 10);
	hold(a, p, 0, 500000);
	hold(b, p, 0, 500000);
	hold(c, p, 0, 500000);
	EXPECT_EQ(a.imu().gyro_rad_s[0], b.imu().gyro_rad_s[0]);
	EXPECT_EQ(a.depth().pressure_pa, b.depth().pressure_pa);
	EXPECT_EQ(a.battery_v(), b.battery_v());
	EXPECT_NE(a.imu().gyro_rad_s[0], c.imu().gyro_rad_s[0]);
}

// ---- pressure ----------------------------------------------------------------------------------

TEST_F(SimSensors, PressureFollowsFreshOrSaltWater)
{
	World fresh = world_, salt = world_;
	fresh.water.density_kg_m3 = 997;
	salt.water.density_kg_m3 = 1025;
	const double at10[3] = {0, 0, -10};
	Physics pf(robot_, fresh), ps(robot_, salt);
	pf.reset(at10, 0);
	ps.reset(at10, 0);
	Sensors sf(robot_, fresh, cfg_, 1), ss(robot_, salt, cfg_, 1);
	hold(sf, pf, 0, 100000);
	hold(ss, ps, 0, 100000);
	const double atm = world_.water.atmospheric_pa;
	const double ratio = (ss.depth().pressure_pa - atm) / (sf.depth().pressure_pa - atm);
	EXPECT_NEAR(ratio, 1025.0 / 997.0, 2e-3) << "gauge pressure scales with density";
	EXPECT_NEAR(sf.depth().pressure_pa, pressure_at(fresh, 10), 100);
	const double q = cfg_.pressure.resolution_pa;
	EXPECT_EQ(std::fmod(sf.depth().pressure_pa, q), 0) << "quantised to " << q << " Pa";
}

TEST_F(SimSensors, PressureSaturatesAtFullScale)
{
	const double at400[3] = {0, 0, -400}; // 40 bar: beyond the 30 bar sensor
	Physics p(robot_, world_);
	p.reset(at400, 0);
	Sensors s(robot_, world_, cfg_, 1);
	hold(s, p, 0, 100000);
	EXPECT_EQ(s.depth_status(), 0) << "the MS5837 has no error flag for it";
	EXPECT_EQ(s.depth().pressure_pa, cfg_.pressure.full_scale_pa);
}

// ---- GPS ---------------------------------------------------------------------------------------

TEST_F(SimSensors, GpsFixOnlyWhileTheAntennaIsAboveWaterAfterReacquiring)
{
	Physics p(robot_, world_);
	const double under[3] = {0, 0, -0.1}; // hull top 3.5 cm down
	p.reset(under, 0);
	Sensors s(robot_, world_, cfg_, 2);
	hold(s, p, 0, 9999000);
	EXPECT_EQ(s.gps().fix, HAL_GPS_NO_FIX) << "submerged";
	EXPECT_GT(s.gps().timestamp_us, 8000000u) << "the receiver still reports, without a fix";

	// Surfaced at 10 s, 100 m north and 50 m east (y is left: -50): fix after 3 s of sky.
	const double up[3] = {100, -50, -0.03}; // antenna at +0.05 m
	p.reset(up, 0);
	hold(s, p, 10000000, 13099000);
	EXPECT_EQ(s.gps().fix, HAL_GPS_NO_FIX) << "reacquiring (13 s sample still in flight)";
	hold(s, p, 13100000, 13100000);
	ASSERT_EQ(s.gps().fix, HAL_GPS_FIX_3D) << "13 s sample, 100 ms latency";
	EXPECT_EQ(s.gps().timestamp_us, 13000000u);
	const double lat0 = cfg_.gps.datum_lat_deg, lon0 = cfg_.gps.datum_lon_deg;
	const double north_m = (s.gps().lat_deg - lat0) * 111320.0;
	const double east_m = (s.gps().lon_deg - lon0) * 111320.0 * std::cos(lat0 * kPi / 180);
	EXPECT_NEAR(north_m, 100, 6 * cfg_.gps.horizontal_noise_m);
	EXPECT_NEAR(east_m, 50, 6 * cfg_.gps.horizontal_noise_m);

	// A dive at 20 s: the next sample has no fix.
	p.reset(under, 0);
	hold(s, p, 13101000, 21100000);
	EXPECT_EQ(s.gps().fix, HAL_GPS_NO_FIX);
	EXPECT_EQ(s.gps().timestamp_us, 21000000u);
}

// ---- battery -----------------------------------------------------------------------------------

TEST_F(SimSensors, BatterySagsUnderLoadRecoversPartlyAndSocFalls)
{
	Physics p(robot_, world_);
	p.reset(kAt2m, 0);
	Sensors s(robot_, world_, cfg_, 4);
	const BatteryConfig &b = cfg_.battery;
	hold(s, p, 0, 10000000);
	const double rest_v = s.battery_voltage();
	EXPECT_NEAR(rest_v, 4 * 4.2 - b.hotel_current_a * b.internal_resistance_ohm, 0.1) << "full, hotel load only";
	EXPECT_NEAR(s.battery_v(), rest_v, 5 * b.noise_v) << "what the control stack reads";

	const double load_a = 20;
	s.set_extra_load_a(load_a);
	s.update(10001000, p);
	const double step_v = rest_v - s.battery_voltage();
	EXPECT_NEAR(step_v, load_a * b.internal_resistance_ohm, 0.01) << "instant ohmic sag";
	hold(s, p, 10002000, 70000000);
	const double loaded_v = s.battery_voltage();
	EXPECT_LT(loaded_v, rest_v - step_v - 0.5 * load_a * b.polarization_resistance_ohm) << "sags further over a minute";

	s.set_extra_load_a(0);
	s.update(70001000, p);
	const double released_v = s.battery_voltage();
	EXPECT_NEAR(released_v - loaded_v, load_a * b.internal_resistance_ohm, 0.01) << "ohmic part back at once";
	EXPECT_LT(released_v, rest_v - 0.1) << "only partly";
	hold(s, p, 70002000, 200000000);
	EXPECT_GT(s.battery_voltage(), released_v + 0.3) << "polarisation relaxes";
	EXPECT_LT(s.battery_voltage(), rest_v) << "but the charge drawn is gone";

	const double drawn_ah = (b.hotel_current_a * 200.0 + load_a * 60.0) / 3600.0;
	EXPECT_NEAR(s.battery().soc(), 1 - drawn_ah / b.capacity_ah, 1e-4);
}

TEST(SimBattery, OcvCurveAndEmptyPack)
{
	BatteryConfig c = sensor_config_defaults().battery;
	c.start_soc = 0.55;
	Battery b(c);
	EXPECT_NEAR(b.ocv_v(), 4 * 0.5 * (3.74 + 3.80), 1e-9) << "interpolated between 0.5 and 0.6";
	b.step(3600, 100); // far more than the pack holds
	EXPECT_EQ(b.soc(), 0);
	EXPECT_GE(b.terminal_v(), 0);
}

// ---- drives --------------------------------------------------------------------------------------

TEST_F(SimSensors, DriveStateIsQuantisedDelayedAndCarriesItsStatus)
{
	Physics p(robot_, world_);
	p.reset(kAt2m, 0);
	Sensors s(robot_, world_, cfg_, 6);
	LegCommand cmd[DB_LEGS];
	for (unsigned i = 0; i < DB_LEGS; i++) {
		cmd[i].enabled = true;
		cmd[i].angle_rad = 0.3 + 0.1 * i;
	}
	uint64_t t = 0;
	for (; t <= 500000; t += kTick_us) {
		if (t)
			p.step(1e-3, cmd);
		s.update(t, p);
	}
	t -= kTick_us;
	const double q = 2 * kPi / cfg_.encoder.counts_per_rev;
	for (unsigned i = 0; i < DB_LEGS; i++) {
		const hal_motor_state m = s.motor(i);
		EXPECT_EQ(m.timestamp_us, t - 1000) << "1 ms latency";
		const double counts = m.angle_rad / q;
		EXPECT_NEAR(counts, std::round(counts), 1e-6) << "whole counts, leg " << i;
		EXPECT_NEAR(m.angle_rad, p.leg(i).angle_rad, 0.02) << "leg " << i;
	}
	sim_wire_step step{};
	const bool enabled[DB_LEGS] = {true, false, true, false, true, false};
	s.fill(step, enabled);
	for (unsigned i = 0; i < DB_LEGS; i++)
		EXPECT_EQ(step.motor[i].status, enabled[i] ? HAL_MOTOR_ENABLED : HAL_MOTOR_DISABLED) << i;
}

TEST_F(SimSensors, FillWritesEverySensorField)
{
	Physics p(robot_, world_);
	p.reset(kAt2m, 0);
	Sensors s(robot_, world_, cfg_, 8);
	sim_wire_step step{};
	step.gpio[HAL_GPIO_LED] = 1;
	step.gpio[HAL_GPIO_KILL] = 7;
	const bool on[DB_LEGS] = {true, true, true, true, true, true};
	s.update(0, p);
	s.fill(step, on);
	EXPECT_EQ(step.imu_status, -EAGAIN) << "before the first sample is through";
	EXPECT_EQ(step.depth_status, -EAGAIN);
	hold(s, p, 1000, 100000);
	s.fill(step, on);
	EXPECT_EQ(step.imu_status, 0);
	EXPECT_EQ(step.imu.seq, s.imu().seq);
	EXPECT_EQ(step.depth_status, 0);
	EXPECT_EQ(step.depth.pressure_pa, s.depth().pressure_pa);
	EXPECT_EQ(step.motor[2].timestamp_us, 99000u);
	EXPECT_EQ(step.gpio[HAL_GPIO_LEAK], 0);
	EXPECT_EQ(step.gpio[HAL_GPIO_KILL], 0);
	EXPECT_EQ(step.gpio[HAL_GPIO_LED], 1) << "outputs are the control stack's";
	EXPECT_EQ(step.gps.fix, HAL_GPS_NO_FIX);
	EXPECT_EQ(step.battery_v, s.battery_v());
	EXPECT_GT(step.battery_v, 15);
}

// ---- fault lines ---------------------------------------------------------------------------------

TEST_F(SimFaults, ParseAcceptsTheDocumentedForms)
{
	Fault f;
	std::string why;
	ASSERT_TRUE(fault_parse("30 drive_dead leg=ML", f, why)) << why;
	EXPECT_EQ(f.t_s, 30);
	EXPECT_EQ(f.kind, FaultKind::DriveDead);
	EXPECT_EQ(f.leg, 1);
	EXPECT_EQ(f.duration_s, 0);
	ASSERT_TRUE(fault_parse("12.5 imu_frozen for=5", f, why)) << why;
	EXPECT_EQ(f.t_s, 12.5);
	EXPECT_EQ(f.kind, FaultKind::ImuFrozen);
	EXPECT_EQ(f.leg, -1);
	EXPECT_EQ(f.duration_s, 5);
	EXPECT_EQ(f.value, 0);
	ASSERT_TRUE(fault_parse("40 link_cut for=10", f, why)) << why;
	EXPECT_EQ(f.kind, FaultKind::LinkCut);
	ASSERT_TRUE(fault_parse("60 vision_kill", f, why)) << why;
	EXPECT_EQ(f.kind, FaultKind::VisionKill);
	ASSERT_TRUE(fault_parse("  5  drive_overheat  value=45 for=2 leg=FR ", f, why)) << why;
	EXPECT_EQ(f.leg, 3);
	EXPECT_EQ(f.value, 45);
	EXPECT_EQ(f.duration_s, 2);
	ASSERT_TRUE(fault_parse("5 drive_overheat leg=HR", f, why)) << why;
	EXPECT_EQ(f.value, 30) << "default heat, W";
	ASSERT_TRUE(fault_parse("5 battery_sag", f, why)) << why;
	EXPECT_EQ(f.value, 0.25) << "default extra resistance, ohm";
	ASSERT_TRUE(fault_parse("5 pressure_out_of_range", f, why)) << why;
	EXPECT_EQ(f.value, 4e6);
	ASSERT_TRUE(fault_parse("0 encoder_glitch leg=FL value=-0.5", f, why)) << why;
	EXPECT_EQ(f.value, -0.5);
	const char *all[] = {"1 drive_stuck leg=HL", "1 imu_nan", "1 imu_garbage value=1", "1 pressure_stuck value=1",
			     "1 leak for=3"};
	for (const char *line : all)
		EXPECT_TRUE(fault_parse(line, f, why)) << line << ": " << why;
	// fault_describe writes a line that reads back the same.
	Fault g;
	ASSERT_TRUE(fault_parse("7.25 drive_overheat leg=MR for=1.5 value=12", f, why));
	ASSERT_TRUE(fault_parse(fault_describe(f), g, why)) << fault_describe(f) << ": " << why;
	EXPECT_EQ(g.t_s, f.t_s);
	EXPECT_EQ(g.kind, f.kind);
	EXPECT_EQ(g.leg, f.leg);
	EXPECT_EQ(g.duration_s, f.duration_s);
	EXPECT_EQ(g.value, f.value);
}

TEST_F(SimFaults, ParseRejectsBadLinesSayingWhy)
{
	const struct {
		const char *line, *want;
	} cases[] = {
		{"", "empty fault line"},
		{"abc imu_nan", "time 'abc' is not a number"},
		{"-1 imu_nan", "time '-1'"},
		{"nan imu_nan", "time 'nan'"},
		{"5", "no fault kind"},
		{"5 imu_nun", "unknown fault kind 'imu_nun' (one of: drive_dead drive_stuck drive_overheat"},
		{"5 drive_dead", "drive_dead needs leg="},
		{"5 encoder_glitch value=1", "encoder_glitch needs leg="},
		{"5 imu_nan leg=FL", "imu_nan takes no leg="},
		{"5 drive_dead leg=XL", "unknown leg 'XL'"},
		{"5 drive_dead leg=FL leg=FR", "leg= given twice"},
		{"5 imu_frozen for=abc", "for='abc' is not a duration"},
		{"5 imu_frozen for=0", "for='0' is not a duration > 0"},
		{"5 vision_kill for=3", "vision_kill is instantaneous"},
		{"5 imu_nan value=3", "imu_nan takes no value="},
		{"5 drive_overheat leg=FL value=-3", "expected extra heat in W, > 0"},
		{"5 battery_sag value=0", "expected extra internal resistance in ohm"},
		{"5 imu_frozen value=2", "expected 0 (same sample repeated) or 1"},
		{"5 pressure_out_of_range value=lots", "value='lots' is not a number"},
		{"5 leak bogus=1", "unknown option 'bogus='"},
		{"5 leak soon", "'soon' is not an option"},
		{"5 leak for=", "'for=' is not an option"},
	};
	for (const auto &c : cases) {
		Fault f;
		f.t_s = 99;
		std::string why;
		EXPECT_FALSE(fault_parse(c.line, f, why)) << "'" << c.line << "'";
		EXPECT_NE(why.find(c.want), std::string::npos) << "'" << c.line << "': expected '" << c.want
							       << "' in: " << why;
		EXPECT_EQ(f.t_s, 99) << "out untouched on error: '" << c.line << "'";
	}
}

Fault line(const char *text)
{
	Fault f;
	std::string why;
	EXPECT_TRUE(fault_parse(text, f, why)) << text << ": " << why;
	return f;
}

// ---- each fault, as it shows -------------------------------------------------------------------

// Run the schedule and the sensors over [0, end_us] with the physics held, calling each(t) after
// every update.
template <typename F>
void run(FaultSchedule &fs, Physics &p, Sensors &s, uint64_t end_us, F each)
{
	for (uint64_t t = 0; t <= end_us; t += kTick_us) {
		fs.apply(t, p, s);
		s.update(t, p);
		each(t);
	}
}

bool same_imu(const hal_imu_sample &a, const hal_imu_sample &b)
{
	for (int i = 0; i < 4; i++)
		if (a.q_ned_frd[i] != b.q_ned_frd[i])
			return false;
	for (int i = 0; i < 3; i++)
		if (a.gyro_rad_s[i] != b.gyro_rad_s[i] || a.accel_m_s2[i] != b.accel_m_s2[i])
			return false;
	return true;
}

TEST_F(SimFaults, ImuFrozenRepeatsTheLastSampleWithSeqAdvancing)
{
	Physics p(robot_, world_);
	p.reset(kAt2m, 0);
	Sensors s(robot_, world_, cfg_, 12);
	FaultSchedule fs({line("1 imu_frozen for=1")});
	std::vector<hal_imu_sample> got;
	run(fs, p, s, 3000000, [&](uint64_t) {
		if (s.imu().seq && (got.empty() || s.imu().seq != got.back().seq))
			got.push_back(s.imu());
	});
	ASSERT_EQ(got.size(), 300u) << "one sample per 10 ms throughout, frozen or not";
	const hal_imu_sample &last_good = got[99]; // measured at 0.99 s
	ASSERT_EQ(last_good.timestamp_us, 990000u);
	for (size_t k = 100; k < 200; k++) {
		EXPECT_TRUE(same_imu(got[k], last_good)) << "sample " << k;
		EXPECT_EQ(got[k].seq, k + 1);
		EXPECT_EQ(got[k].timestamp_us, k * 10000) << "the timestamp advances too";
	}
	EXPECT_FALSE(same_imu(got[200], last_good)) << "thawed at 2 s";
	EXPECT_FALSE(same_imu(got[98], last_good)) << "noise: real samples never repeat";
	const auto ev = fs.take_events();
	ASSERT_EQ(ev.size(), 2u);
	EXPECT_EQ(ev[0], "1.000 s fault imu_frozen on");
	EXPECT_EQ(ev[1], "2.000 s fault imu_frozen off");
}

TEST_F(SimFaults, ImuFrozenValue1StopsTheStream)
{
	Physics p(robot_, world_);
	p.reset(kAt2m, 0);
	Sensors s(robot_, world_, cfg_, 12);
	FaultSchedule fs({line("1 imu_frozen for=1 value=1")});
	uint32_t seq_at_1500 = 0;
	run(fs, p, s, 2500000, [&](uint64_t t) {
		if (t == 1500000)
			seq_at_1500 = s.imu().seq;
	});
	EXPECT_EQ(seq_at_1500, 100u) << "nothing new after the 0.99 s sample";
	EXPECT_EQ(s.imu().seq, 150u) << "resumes at 2 s: 100 + samples 2.00 .. 2.49 (2.50 in flight)";
	EXPECT_EQ(s.imu_status(), 0) << "a serial stream that stops is not an error, only stale";
}

TEST_F(SimFaults, ImuNanGivesNonFiniteValues)
{
	Physics p(robot_, world_);
	p.reset(kAt2m, 0);
	Sensors s(robot_, world_, cfg_, 13);
	FaultSchedule fs({line("0.5 imu_nan for=0.5")});
	bool all_nan_inside = true, finite_outside = true;
	run(fs, p, s, 1500000, [&](uint64_t) {
		const hal_imu_sample &m = s.imu();
		if (!m.seq)
			return;
		const bool inside = m.timestamp_us >= 500000 && m.timestamp_us < 1000000;
		for (int i = 0; i < 3; i++) {
			const bool fin = std::isfinite(m.gyro_rad_s[i]) && std::isfinite(m.accel_m_s2[i]);
			all_nan_inside &= !inside || (std::isnan(m.gyro_rad_s[i]) && std::isnan(m.accel_m_s2[i]));
			finite_outside &= inside || fin;
		}
		all_nan_inside &= !inside || std::isnan(m.q_ned_frd[0]);
		EXPECT_EQ(s.imu_status(), 0);
	});
	EXPECT_TRUE(all_nan_inside);
	EXPECT_TRUE(finite_outside);
	EXPECT_EQ(s.imu().seq, 150u) << "seq advances through the fault (samples 0 .. 1.49 s)";
}

TEST_F(SimFaults, ImuGarbageIsPhysicallyImplausible)
{
	Physics p(robot_, world_);
	p.reset(kAt2m, 0);
	Sensors s(robot_, world_, cfg_, 14);
	FaultSchedule fs({line("0.5 imu_garbage for=0.5")});
	int garbage = 0;
	run(fs, p, s, 1200000, [&](uint64_t) {
		const hal_imu_sample &m = s.imu();
		if (m.timestamp_us < 500000 || m.timestamp_us >= 1000000)
			return;
		garbage++;
		double qn = 0;
		for (int i = 0; i < 4; i++)
			qn += m.q_ned_frd[i] * m.q_ned_frd[i];
		EXPECT_GE(std::sqrt(qn), 2.0) << "not a rotation";
		for (int i = 0; i < 3; i++) {
			EXPECT_GE(std::fabs(m.gyro_rad_s[i]), 50.0) << "rad/s";
			EXPECT_GE(std::fabs(m.accel_m_s2[i]), 200.0) << "m/s^2";
		}
	});
	EXPECT_GT(garbage, 0);
	EXPECT_LT(std::fabs(s.imu().accel_m_s2[2] + world_.water.gravity_m_s2), 1) << "sane again after";
}

TEST_F(SimFaults, ImuGarbageValue1IsRejectedByTheDriver)
{
	Physics p(robot_, world_);
	p.reset(kAt2m, 0);
	Sensors s(robot_, world_, cfg_, 14);
	FaultSchedule fs({line("0.5 imu_garbage for=0.5 value=1")});
	run(fs, p, s, 800000, [](uint64_t) {});
	EXPECT_EQ(s.imu_status(), -EIO);
	EXPECT_EQ(s.imu().timestamp_us, 490000u) << "the last good sample stays";
	sim_wire_step step{};
	const bool on[DB_LEGS] = {};
	s.fill(step, on);
	EXPECT_EQ(step.imu_status, -EIO);
}

TEST_F(SimFaults, PressureStuckRepeatsAndValue1StopsAnswering)
{
	Physics p(robot_, world_);
	p.reset(kAt2m, 0);
	Sensors s(robot_, world_, cfg_, 15);
	FaultSchedule fs({line("1 pressure_stuck for=1")});
	std::vector<hal_depth_sample> got;
	run(fs, p, s, 2500000, [&](uint64_t) {
		if (s.depth().seq && (got.empty() || s.depth().seq != got.back().seq))
			got.push_back(s.depth());
	});
	ASSERT_GT(got.size(), 120u);
	// Samples every 20 ms: index k measured at 20k ms; 49 is the last before the fault.
	for (size_t k = 50; k < 100; k++) {
		EXPECT_EQ(got[k].pressure_pa, got[49].pressure_pa) << k;
		EXPECT_EQ(got[k].seq, k + 1);
	}
	// Noise (20 Pa) against a 10 Pa quantum: some of the good samples differ.
	int differ = 0;
	for (size_t k = 1; k < 50; k++)
		differ += got[k].pressure_pa != got[49].pressure_pa;
	EXPECT_GT(differ, 10);

	Sensors s2(robot_, world_, cfg_, 15);
	FaultSchedule fs2({line("1 pressure_stuck for=1 value=1")});
	run(fs2, p, s2, 1500000, [](uint64_t) {});
	EXPECT_EQ(s2.depth_status(), -EIO) << "the chip NACKs on I2C";
	EXPECT_EQ(s2.depth().timestamp_us, 980000u);
	for (uint64_t t = 1501000; t <= 2100000; t += kTick_us) {
		fs2.apply(t, p, s2);
		s2.update(t, p);
	}
	EXPECT_EQ(s2.depth_status(), 0) << "answers again after 2 s";
}

TEST_F(SimFaults, PressureOutOfRangeReadsOutsideWhatASensorCanGive)
{
	Physics p(robot_, world_);
	p.reset(kAt2m, 0);
	Sensors s(robot_, world_, cfg_, 16);
	FaultSchedule fs({line("0.5 pressure_out_of_range for=0.5"), line("1.5 pressure_out_of_range value=-500")});
	double at_800 = 0, at_1200 = 0;
	run(fs, p, s, 1800000, [&](uint64_t t) {
		if (t == 800000)
			at_800 = s.depth().pressure_pa;
		if (t == 1200000)
			at_1200 = s.depth().pressure_pa;
	});
	EXPECT_EQ(at_800, 4e6);
	EXPECT_GT(at_800, cfg_.pressure.full_scale_pa);
	EXPECT_NEAR(at_1200, pressure_at(world_, 2), 100) << "back in range";
	EXPECT_EQ(s.depth().pressure_pa, -500);
	EXPECT_EQ(s.depth_status(), 0);
}

TEST_F(SimFaults, EncoderGlitchJumpsOrGivesGarbageOnOneLeg)
{
	Physics p(robot_, world_);
	p.reset(kAt2m, 0);
	Sensors s(robot_, world_, cfg_, 17);
	FaultSchedule fs({line("0.1 encoder_glitch leg=MR value=1.0 for=0.1"), line("0.3 encoder_glitch leg=HL for=0.1")});
	const double q = 2 * kPi / cfg_.encoder.counts_per_rev;
	std::vector<double> hl;
	run(fs, p, s, 500000, [&](uint64_t t) {
		if (t == 150000) {
			EXPECT_NEAR(s.motor(DB_LEG_MR).angle_rad, p.leg(DB_LEG_MR).angle_rad + 1.0, q) << "jumped 1 rad";
			EXPECT_NEAR(s.motor(DB_LEG_FR).angle_rad, p.leg(DB_LEG_FR).angle_rad, q) << "other legs fine";
		}
		if (t > 301000 && t < 400000)
			hl.push_back(s.motor(DB_LEG_HL).angle_rad);
		if (t == 450000) {
			EXPECT_NEAR(s.motor(DB_LEG_MR).angle_rad, p.leg(DB_LEG_MR).angle_rad, q);
			EXPECT_NEAR(s.motor(DB_LEG_HL).angle_rad, p.leg(DB_LEG_HL).angle_rad, q);
		}
	});
	ASSERT_GT(hl.size(), 90u);
	const Stats st = stats(hl);
	EXPECT_GT(st.sd, 1.0) << "garbage spreads over the revolution";
	for (double a : hl) {
		ASSERT_GE(a, 0);
		ASSERT_LT(a, 2 * kPi);
		ASSERT_NEAR(a / q, std::round(a / q), 1e-6) << "still whole counts";
	}
}

TEST_F(SimFaults, LeakRaisesTheLeakLineAfterItsDelay)
{
	Physics p(robot_, world_);
	p.reset(kAt2m, 0);
	Sensors s(robot_, world_, cfg_, 18);
	FaultSchedule fs({line("1 leak for=2")});
	const bool on[DB_LEGS] = {};
	int at[4] = {-1, -1, -1, -1};
	run(fs, p, s, 3500000, [&](uint64_t t) {
		sim_wire_step step{};
		s.fill(step, on);
		if (t == 999000)
			at[0] = step.gpio[HAL_GPIO_LEAK];
		if (t == 1199000)
			at[1] = step.gpio[HAL_GPIO_LEAK];
		if (t == 1200000)
			at[2] = step.gpio[HAL_GPIO_LEAK];
		if (t == 3000000)
			at[3] = step.gpio[HAL_GPIO_LEAK];
	});
	EXPECT_EQ(at[0], 0) << "dry";
	EXPECT_EQ(at[1], 0) << "water not at the probe yet";
	EXPECT_EQ(at[2], 1) << "wet 200 ms after";
	EXPECT_EQ(at[3], 0) << "off with the fault";
}

TEST_F(SimFaults, BatterySagLowersTheVoltageByTheExtraResistance)
{
	Physics p(robot_, world_);
	p.reset(kAt2m, 0);
	Sensors healthy(robot_, world_, cfg_, 19), sagging(robot_, world_, cfg_, 19);
	FaultSchedule fs({line("1 battery_sag value=0.5")}), none;
	for (uint64_t t = 0; t <= 2000000; t += kTick_us) {
		fs.apply(t, p, sagging);
		none.apply(t, p, healthy);
		sagging.update(t, p);
		healthy.update(t, p);
		if (t == 999000) {
			ASSERT_EQ(sagging.battery_voltage(), healthy.battery_voltage());
		}
	}
	EXPECT_NEAR(healthy.battery_voltage() - sagging.battery_voltage(), 0.5 * cfg_.battery.hotel_current_a, 1e-9);
	EXPECT_LT(sagging.battery_v(), healthy.battery_v() - 1.0) << "measured, with noise";
}

TEST_F(SimFaults, DriveDeadFreezesTheStateAndReportsFault)
{
	Physics p(robot_, world_);
	p.reset(kAt2m, 0);
	Sensors s(robot_, world_, cfg_, 20);
	FaultSchedule fs({line("0.5 drive_dead leg=ML for=0.5")});
	const bool on[DB_LEGS] = {true, true, true, true, true, true};
	sim_wire_step at_800{};
	run(fs, p, s, 1200000, [&](uint64_t t) {
		if (t == 800000)
			s.fill(at_800, on);
	});
	EXPECT_EQ(at_800.motor[DB_LEG_ML].status, HAL_MOTOR_FAULT);
	EXPECT_EQ(at_800.motor[DB_LEG_ML].timestamp_us, 499000u) << "its last answer, before 0.5 s";
	EXPECT_EQ(at_800.motor[DB_LEG_FL].status, HAL_MOTOR_ENABLED);
	EXPECT_EQ(at_800.motor[DB_LEG_FL].timestamp_us, 799000u);
	sim_wire_step after{};
	s.fill(after, on);
	EXPECT_EQ(after.motor[DB_LEG_ML].status, HAL_MOTOR_ENABLED) << "alive again after 1 s";
	EXPECT_EQ(after.motor[DB_LEG_ML].timestamp_us, 1199000u);
	const auto ev = fs.take_events();
	ASSERT_EQ(ev.size(), 2u);
	EXPECT_EQ(ev[0], "0.500 s fault drive_dead leg=ML on");
	EXPECT_EQ(ev[1], "1.000 s fault drive_dead leg=ML off");
}

TEST_F(SimFaults, OverlappingFaultsKeepTheTargetFaultedWhileAnyIsOn)
{
	Physics p(robot_, world_);
	p.reset(kAt2m, 0);
	Sensors s(robot_, world_, cfg_, 21);
	FaultSchedule fs({line("1 imu_frozen for=2"), line("2 imu_frozen for=2")});
	hal_imu_sample at_1500{}, at_3500{};
	run(fs, p, s, 4500000, [&](uint64_t t) {
		if (t == 1500000)
			at_1500 = s.imu();
		if (t == 3500000)
			at_3500 = s.imu();
	});
	EXPECT_TRUE(same_imu(at_1500, at_3500)) << "still frozen at 3.5 s: the second line holds it";
	EXPECT_FALSE(same_imu(at_1500, s.imu())) << "thawed at 4 s";
	EXPECT_EQ(fs.take_events().size(), 4u);
}

TEST_F(SimFaults, LinkCutAndVisionKillAreScheduleQueries)
{
	FaultSchedule fs({line("40 link_cut for=10"), line("60 vision_kill")});
	EXPECT_FALSE(fs.link_cut(39999000));
	EXPECT_TRUE(fs.link_cut(40000000));
	EXPECT_TRUE(fs.link_cut(49999000));
	EXPECT_FALSE(fs.link_cut(50000000));
	EXPECT_FALSE(fs.vision_kill_due(59999000));
	EXPECT_TRUE(fs.vision_kill_due(60000000));
	EXPECT_FALSE(fs.vision_kill_due(60001000)) << "once";
	const auto ev = fs.take_events();
	ASSERT_EQ(ev.size(), 1u);
	EXPECT_EQ(ev[0], "60.000 s fault vision_kill");
	EXPECT_TRUE(fs.take_events().empty());
}

// ---- drive faults in the physics (these need the motor model behind sim/physics.h) -------------

TEST_F(SimFaults, DriveDeadLeavesTheLegLimpAndFaulted)
{
	Physics p(robot_, world_);
	p.reset(kAt2m, 0);
	Sensors s(robot_, world_, cfg_, 22);
	FaultSchedule fs({line("0 drive_dead leg=FL")});
	LegCommand cmd[DB_LEGS];
	for (auto &c : cmd) {
		c.enabled = true;
		c.angle_rad = 1.0;
	}
	double max_torque = 0;
	for (uint64_t t = 0; t <= 1000000; t += kTick_us) {
		fs.apply(t, p, s);
		if (t)
			p.step(1e-3, cmd);
		s.update(t, p);
		max_torque = std::fmax(max_torque, std::fabs(p.leg(DB_LEG_FL).torque_n_m));
	}
	EXPECT_EQ(max_torque, 0) << "no torque from a dead drive";
	EXPECT_LT(std::fabs(p.leg(DB_LEG_FL).angle_rad), 0.5) << "did not follow its command";
	EXPECT_NEAR(p.leg(DB_LEG_FR).angle_rad, 1.0, 0.05) << "a live leg did";
	EXPECT_TRUE(p.leg(DB_LEG_FL).faulted);
}

TEST_F(SimFaults, DriveStuckHoldsItsAngle)
{
	Physics p(robot_, world_);
	p.reset(kAt2m, 0);
	Sensors s(robot_, world_, cfg_, 23);
	FaultSchedule fs({line("0.5 drive_stuck leg=HR")});
	LegCommand cmd[DB_LEGS];
	for (auto &c : cmd)
		c.enabled = true;
	double stuck_at = 0;
	for (uint64_t t = 0; t <= 1500000; t += kTick_us) {
		fs.apply(t, p, s);
		for (auto &c : cmd)
			c.angle_rad = t < 500000 ? 0.5 : 1.5;
		if (t)
			p.step(1e-3, cmd);
		s.update(t, p);
		if (t == 500000)
			stuck_at = p.leg(DB_LEG_HR).angle_rad;
	}
	EXPECT_NEAR(stuck_at, 0.5, 0.05);
	EXPECT_NEAR(p.leg(DB_LEG_HR).angle_rad, stuck_at, 0.01) << "jammed";
	EXPECT_NEAR(s.motor(DB_LEG_HR).angle_rad, stuck_at, 0.01) << "and the encoder says so";
	EXPECT_NEAR(p.leg(DB_LEG_MR).angle_rad, 1.5, 0.05) << "a free leg moved on";
}

TEST_F(SimFaults, DriveOverheatHeatsTheWindingUntilTheDriveTrips)
{
	Physics p(robot_, world_);
	p.reset(kAt2m, 0);
	Sensors s(robot_, world_, cfg_, 24);
	FaultSchedule fs({line("0 drive_overheat leg=MR value=300")});
	LegCommand cmd[DB_LEGS];
	for (auto &c : cmd) {
		c.enabled = true;
		c.angle_rad = 0.3;
	}
	const double t0_c = p.leg(DB_LEG_MR).temperature_c;
	const bool on[DB_LEGS] = {true, true, true, true, true, true};
	bool tripped = false;
	for (uint64_t t = 0; t <= 120000000 && !tripped; t += kTick_us) {
		fs.apply(t, p, s);
		if (t)
			p.step(1e-3, cmd);
		s.update(t, p);
		tripped = p.leg(DB_LEG_MR).faulted;
	}
	EXPECT_GT(p.leg(DB_LEG_MR).temperature_c, t0_c + 20) << "heated";
	ASSERT_TRUE(tripped) << "tripped within 120 s at 300 W extra";
	for (uint64_t t = 0; t < 2; t++) // let the faulted sample through its latency
		s.update(120000000 + 1000 * (t + 1), p);
	sim_wire_step step{};
	s.fill(step, on);
	EXPECT_EQ(step.motor[DB_LEG_MR].status, HAL_MOTOR_FAULT);
	EXPECT_GT(step.motor[DB_LEG_MR].temperature_c, t0_c + 20) << "the drive reports its temperature";
	EXPECT_LT(p.leg(DB_LEG_FR).temperature_c, t0_c + 5) << "the others stay cool";
}

// ---- the hull's air and its barometer (sim/hull.h) ----------------------------------------------

constexpr double kZeroCelsiusK = 273.15;

TEST_F(SimSensors, HullAirWarmsWithHeatTowardTheWaterWithItsTimeConstant)
{
	const HullConfig &h = cfg_.hull;
	const double tau_s = h.water_k_w * h.heat_capacity_j_k;
	ASSERT_EQ(tau_s, 300) << "[hull] water_k_w 0.5 K/W x heat_capacity_j_k 600 J/K";
	HullAir a(h, 101325);
	EXPECT_EQ(a.temperature_c(), h.seal_temperature_c) << "the run starts at the seal temperature";
	EXPECT_EQ(a.pressure_pa(), 101325);
	const double water_c = 20, heat_w = 60, steady_c = water_c + heat_w * h.water_k_w;
	for (int i = 0; i < 300000; i++) // one time constant in 1 ms steps
		a.step(1e-3, heat_w, water_c, 0);
	const double want = steady_c + (h.seal_temperature_c - steady_c) * std::exp(-1.0);
	EXPECT_NEAR(a.temperature_c(), want, 1e-6) << "1 - 1/e of the way to water + P R after tau";
	for (int i = 0; i < 3000; i++)
		a.step(1.0, heat_w, water_c, 0);
	EXPECT_NEAR(a.temperature_c(), steady_c, 1e-3) << "steady: water + P R = " << steady_c;
	HullAir cold(h, 101325);
	for (int i = 0; i < 3000; i++)
		cold.step(1.0, 0, water_c, 0);
	EXPECT_NEAR(cold.temperature_c(), water_c, 1e-3) << "no heat: it cools to the water";
}

TEST_F(SimSensors, HullPressureFollowsTheGasLawAndTheWaterThatCameIn)
{
	const HullConfig &h = cfg_.hull;
	HullAir a(h, 101000);
	for (int i = 0; i < 600; i++)
		a.step(1.0, 100, 20, 0);
	ASSERT_GT(a.temperature_c(), h.seal_temperature_c + 10) << "warmed";
	const double gas_law = 101000 * (a.temperature_c() + kZeroCelsiusK) / (h.seal_temperature_c + kZeroCelsiusK);
	EXPECT_NEAR(a.pressure_pa(), gas_law, 1e-6) << "constant volume: p / T constant";
	// One litre of water in ten of air: the same gas in 9 L.
	const double t_c = a.temperature_c();
	a.step(100, (t_c - 20) / h.water_k_w, 20, 10e-6); // heat that holds the temperature
	EXPECT_NEAR(a.temperature_c(), t_c, 1e-9);
	EXPECT_NEAR(a.water_m3(), 1e-3, 1e-12);
	EXPECT_NEAR(a.pressure_pa(), gas_law * 10 / 9, 1e-6);
	// Gas released (a venting cell) adds at the seal temperature, scaled like the rest.
	a.add_gas_pa(1000);
	EXPECT_NEAR(a.pressure_pa(), (101000 + 1000) * (t_c + kZeroCelsiusK) / (h.seal_temperature_c + kZeroCelsiusK) * 10 / 9,
		    1e-6);
	a.step(1e6, 0, 20, 1); // far more water than the hull holds
	EXPECT_NEAR(a.water_m3(), HullAir::kMaxFlooded * h.air_volume_l * 1e-3, 1e-12) << "flooded, not beyond";
	EXPECT_TRUE(std::isfinite(a.pressure_pa()));
}

TEST_F(SimSensors, HullBarometerSamplesAtItsRateWithItsLatencyAndSaturates)
{
	Physics p(robot_, world_);
	p.reset(kAt2m, 0);
	ASSERT_EQ(cfg_.hull.timing.rate_hz, 10);
	ASSERT_EQ(cfg_.hull.timing.latency_ms, 20);
	Sensors s(robot_, world_, cfg_, 31);
	s.update(0, p);
	EXPECT_EQ(s.hull_status(), -EAGAIN) << "the t = 0 conversion is still in flight";
	hold(s, p, 1000, 19000);
	EXPECT_EQ(s.hull_status(), -EAGAIN);
	s.update(20000, p);
	ASSERT_EQ(s.hull_status(), 0);
	EXPECT_EQ(s.hull().seq, 1u);
	EXPECT_EQ(s.hull().timestamp_us, 0u);
	EXPECT_NEAR(s.hull().pressure_pa, world_.water.atmospheric_pa, 10) << "sealed at the world's atmospheric";
	EXPECT_NEAR(s.hull().temperature_c, cfg_.hull.seal_temperature_c, 0.1);
	hold(s, p, 21000, 1020000);
	EXPECT_EQ(s.hull().seq, 11u) << "10 Hz";
	EXPECT_EQ(s.hull().timestamp_us, 1000000u);
	EXPECT_EQ(s.hull().pressure_pa, std::round(s.hull().pressure_pa)) << "1 Pa quantum";
	sim_wire_step step{};
	const bool on[DB_LEGS] = {};
	s.fill(step, on);
	EXPECT_EQ(step.hull_status, 0);
	EXPECT_EQ(step.hull.seq, s.hull().seq);
	EXPECT_EQ(step.hull.pressure_pa, s.hull().pressure_pa);
	// Beyond full scale the chip reads full scale, with no error.
	cfg_.hull.seal_pressure_pa = 150000;
	Sensors high(robot_, world_, cfg_, 31);
	hold(high, p, 0, 30000);
	EXPECT_EQ(high.hull_status(), 0);
	EXPECT_EQ(high.hull().pressure_pa, cfg_.hull.full_scale_pa);
}

TEST_F(SimSensors, HullWarmsWithTheElectronicsAndTheDrivesCopperLoss)
{
	Physics p(robot_, world_);
	p.reset(kAt2m, 0);
	SensorConfig no_motor = cfg_;
	no_motor.hull.motor_heat_fraction = 0;
	Sensors s(robot_, world_, cfg_, 32), electronics_only(robot_, world_, no_motor, 32);
	// A jammed leg the loop pushes against: the drive saturates and its winding heats.
	FaultSchedule fs({line("0 drive_stuck leg=FL")}), none;
	LegCommand cmd[DB_LEGS];
	for (auto &c : cmd) {
		c.enabled = true;
		c.angle_rad = 0;
	}
	cmd[DB_LEG_FL].angle_rad = 1.0;
	double loss_j = 0; // the drives' copper loss that reached the air, integrated
	for (uint64_t t = 0; t <= 10000000; t += kTick_us) {
		fs.apply(t, p, s);
		none.apply(t, p, electronics_only);
		if (t)
			p.step(1e-3, cmd);
		s.update(t, p);
		electronics_only.update(t, p);
		for (unsigned i = 0; t && i < DB_LEGS; i++)
			loss_j += cfg_.hull.motor_heat_fraction * p.leg(i).copper_loss_w * 1e-3;
	}
	ASSERT_GT(loss_j, 10.0) << "the stuck drive burned I^2 R";
	const double electronics_c = electronics_only.hull_air().temperature_c();
	EXPECT_GT(electronics_c, cfg_.hull.seal_temperature_c) << "40 W of electronics warm a 25 C hull in 20 C water";
	const double extra_c = s.hull_air().temperature_c() - electronics_c;
	EXPECT_GT(extra_c, 0.01);
	// 10 s is short against tau = 300 s: the extra warming is nearly loss / C.
	EXPECT_NEAR(extra_c, loss_j / cfg_.hull.heat_capacity_j_k, 0.05 * extra_c);
}

// A faulted and a healthy copy of the same sensors, side by side over [0, end_us], physics held.
void side_by_side(FaultSchedule &fs, Physics &p, Sensors &faulted, Sensors &healthy, uint64_t end_us)
{
	FaultSchedule none;
	for (uint64_t t = 0; t <= end_us; t += kTick_us) {
		fs.apply(t, p, faulted);
		none.apply(t, p, healthy);
		faulted.update(t, p);
		healthy.update(t, p);
	}
}

TEST_F(SimFaults, HullOverheatAndHullPressureActOnTheHullsAir)
{
	Physics p(robot_, world_);
	p.reset(kAt2m, 0);
	Sensors hot(robot_, world_, cfg_, 33), healthy(robot_, world_, cfg_, 33);
	Sensors venting(robot_, world_, cfg_, 33), healthy2(robot_, world_, cfg_, 33);
	FaultSchedule heat({line("1 hull_overheat for=60 value=200")}), gas({line("1 hull_pressure for=10 value=1000")});
	side_by_side(heat, p, hot, healthy, 61000000);
	side_by_side(gas, p, venting, healthy2, 61000000);
	// 200 W more for 60 s: P R (1 - exp(-t / tau)) warmer than the healthy hull.
	const double tau_s = cfg_.hull.water_k_w * cfg_.hull.heat_capacity_j_k;
	EXPECT_NEAR(hot.hull_air().temperature_c() - healthy.hull_air().temperature_c(),
		    200 * cfg_.hull.water_k_w * (1 - std::exp(-60 / tau_s)), 1e-3);
	EXPECT_GT(hot.hull().temperature_c, healthy.hull().temperature_c + 15) << "measured";
	EXPECT_GT(hot.hull().pressure_pa, healthy.hull().pressure_pa) << "warm air presses harder";
	// 10 kPa of gas, still there 50 s after the venting stopped.
	const double scale = (healthy.hull_air().temperature_c() + kZeroCelsiusK) / (cfg_.hull.seal_temperature_c + kZeroCelsiusK);
	EXPECT_NEAR(venting.hull_air().pressure_pa() - healthy2.hull_air().pressure_pa(), 10000 * scale, 1.0);
	EXPECT_NEAR(venting.hull().pressure_pa - healthy2.hull().pressure_pa, 10000 * scale, 20) << "measured";
	Fault f;
	std::string why;
	ASSERT_TRUE(fault_parse("5 hull_overheat", f, why)) << why;
	EXPECT_EQ(f.value, 200) << "default heat, W";
	ASSERT_TRUE(fault_parse("5 hull_pressure", f, why)) << why;
	EXPECT_EQ(f.value, 500) << "default gas, Pa/s";
	EXPECT_FALSE(fault_parse("5 hull_overheat value=0", f, why));
	EXPECT_NE(why.find("hull_overheat value=0: expected extra heat in W"), std::string::npos) << why;
	EXPECT_FALSE(fault_parse("5 hull_pressure value=-3", f, why));
	EXPECT_NE(why.find("expected a pressure rise in Pa/s"), std::string::npos) << why;
	EXPECT_FALSE(fault_parse("5 hull_pressure leg=FL", f, why));
}

TEST_F(SimFaults, LeakLetsWaterIntoTheHullAndRaisesItsPressure)
{
	Physics p(robot_, world_);
	p.reset(kAt2m, 0);
	Sensors wet(robot_, world_, cfg_, 34), dry(robot_, world_, cfg_, 34);
	FaultSchedule leak({line("1 leak for=100")});
	side_by_side(leak, p, wet, dry, 120000000);
	const double water_m3 = cfg_.hull.leak_ingress_ml_s * 1e-6 * 100, air_m3 = cfg_.hull.air_volume_l * 1e-3;
	EXPECT_NEAR(wet.hull_air().water_m3(), water_m3, 1e-9) << "5 mL/s for 100 s, and none after";
	EXPECT_EQ(dry.hull_air().water_m3(), 0);
	EXPECT_EQ(wet.hull_air().temperature_c(), dry.hull_air().temperature_c()) << "the water brings no heat";
	EXPECT_NEAR(wet.hull_air().pressure_pa() / dry.hull_air().pressure_pa(), air_m3 / (air_m3 - water_m3), 1e-12)
		<< "the same air squeezed into less room";
	EXPECT_GT(wet.hull().pressure_pa, dry.hull().pressure_pa + 4000) << "measured: 0.5 L in 10 L is +5 %";
}

} // namespace
