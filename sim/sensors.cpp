// SPDX-License-Identifier: Apache-2.0
//
// Simulated sensors.  The physics works in x forward, y left, z up (body and world); the IMU
// reports FRD/NED, which is the same frames turned 180 degrees about x: a vector (x, y, z) becomes
// (x, -y, -z) and an orientation (w, x, y, z) becomes (w, x, -y, -z).
//
// Draw order within one update (each only when its sigma is not zero or its fault needs it):
//   IMU:      gyro xyz, accel xyz, orientation xyz, gyro bias walk xyz, garbage (2 uniforms
//             per value: sign, magnitude; gyro, accel, quaternion)
//   pressure: pressure, temperature
//   drives:   per leg in order FL..HR: angle, velocity, current, temperature, glitch (1 uniform)
//   battery:  voltage
//   GPS:      north, east, up (only for a sample with a fix)
// and from the hull's own generator: pressure, temperature.
#include "sensors.h"

#include <cassert>
#include <cerrno>
#include <cmath>
#include <string>

namespace db::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kMetresPerDegLat = 111320.0; // spherical Earth, adequate over a dive site

uint64_t period_us(double rate_hz) { return static_cast<uint64_t>(std::llround(1e6 / rate_hz)); }
uint64_t latency_us(const SensorTiming &t) { return static_cast<uint64_t>(std::llround(t.latency_ms * 1e3)); }

// tunable: what sets the hull's generator apart from the other sensors' ("hull").
constexpr uint64_t kHullSeedMix = 0x68756c6cull;

double gauss_from(std::mt19937_64 &rng, double sigma)
{
	// normal_distribution requires sigma > 0; a noiseless sensor draws nothing.
	if (!(sigma > 0))
		return 0.0;
	std::normal_distribution<double> n(0.0, sigma);
	return n(rng);
}

SensorConfig resolved(SensorConfig c, const db_robot &robot)
{
	sensor_config_resolve(c, robot);
	std::string err;
	const bool ok = sensor_config_check(c, err);
	assert(ok && "Sensors given a config that fails sensor_config_check");
	(void)ok;
	return c;
}

// Body -> world rotation of v by q (w x y z, unit).
void rotate(const double q[4], const double v[3], double out[3])
{
	const double w = q[0], x = q[1], y = q[2], z = q[3];
	const double r[3][3] = {{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
				{2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
				{2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}};
	for (int i = 0; i < 3; i++)
		out[i] = r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2];
}

void move_time(uint64_t t_us, uint64_t period, uint64_t &next_us)
{
	// Keep the sensor's own cadence; skip samples a caller stepped past rather than burst.
	while (next_us <= t_us)
		next_us += period;
}

} // namespace

// ---- battery ---------------------------------------------------------------------------------

Battery::Battery(const BatteryConfig &c) : c_(c), soc_(c.start_soc) {}

void Battery::step(double dt_s, double current_a)
{
	current_a_ = current_a > 0 ? current_a : 0;
	if (!(dt_s > 0))
		return;
	soc_ -= current_a_ * dt_s / (c_.capacity_ah * 3600.0);
	if (soc_ < 0)
		soc_ = 0;
	// The RC pair, exact for a current constant over the step.
	pol_v_ += (current_a_ * c_.polarization_resistance_ohm - pol_v_) * (1 - std::exp(-dt_s / c_.polarization_time_s));
}

double Battery::ocv_v() const
{
	const double x = (soc_ < 0 ? 0 : soc_ > 1 ? 1 : soc_) * (kOcvPoints - 1);
	const unsigned i = x >= kOcvPoints - 1 ? kOcvPoints - 2 : static_cast<unsigned>(x);
	const double f = x - i;
	return c_.cells * (c_.ocv_v[i] + f * (c_.ocv_v[i + 1] - c_.ocv_v[i]));
}

double Battery::terminal_v() const
{
	const double v = ocv_v() - current_a_ * (c_.internal_resistance_ohm + extra_ohm_) - pol_v_;
	return v > 0 ? v : 0;
}

// ---- sensors ---------------------------------------------------------------------------------

Sensors::Sensors(const db_robot &robot, const World &world, uint64_t seed)
	: Sensors(robot, world, sensor_config_ideal(), seed)
{
}

Sensors::Sensors(const db_robot &robot, const World &world, const SensorConfig &config, uint64_t seed)
	: robot_(robot), c_(resolved(config, robot)), water_(world.water), rng_(seed), battery_(c_.battery),
	  hull_air_(c_.hull, c_.hull.seal_pressure_pa < 0 ? world.water.atmospheric_pa : c_.hull.seal_pressure_pa),
	  hull_rng_(seed ^ kHullSeedMix),
	  imu_period_us_(period_us(c_.imu.timing.rate_hz)), depth_period_us_(period_us(c_.pressure.timing.rate_hz)),
	  motor_period_us_(period_us(c_.encoder.timing.rate_hz)),
	  battery_period_us_(period_us(c_.battery.timing.rate_hz)), gps_period_us_(period_us(c_.gps.timing.rate_hz)),
	  imu_latency_us_(latency_us(c_.imu.timing)), depth_latency_us_(latency_us(c_.pressure.timing)),
	  motor_latency_us_(latency_us(c_.encoder.timing)), battery_latency_us_(latency_us(c_.battery.timing)),
	  gps_latency_us_(latency_us(c_.gps.timing)), hull_period_us_(period_us(c_.hull.timing.rate_hz)),
	  hull_latency_us_(latency_us(c_.hull.timing))
{
	for (int i = 0; i < 3; i++)
		gyro_bias_rad_s_[i] = c_.imu.gyro_bias_rad_s[i];
	battery_.step(0, c_.battery.hotel_current_a);
	battery_meas_v_ = battery_.terminal_v(); // the ADC read something before the simulation began
}

double Sensors::gauss(double sigma) { return gauss_from(rng_, sigma); }

double Sensors::uniform() { return static_cast<double>(rng_() >> 11) * 0x1.0p-53; }

int Sensors::imu_status() const { return imu_status_; }

hal_motor_state Sensors::motor(unsigned leg) const
{
	hal_motor_state m = motor_[leg];
	if (drive_dead_[leg])
		m.status = HAL_MOTOR_FAULT;
	return m;
}
int Sensors::depth_status() const { return depth_status_; }

void Sensors::set_fault(FaultKind kind, bool active, int leg, double value)
{
	const bool leg_ok = leg >= 0 && leg < static_cast<int>(DB_LEGS);
	switch (kind) {
	case FaultKind::DriveDead:
		if (leg_ok)
			drive_dead_[leg] = active;
		break;
	case FaultKind::EncoderGlitch:
		if (leg_ok) {
			encoder_glitch_[leg] = active;
			encoder_glitch_rad_[leg] = value;
		}
		break;
	case FaultKind::ImuFrozen:
		imu_frozen_ = active;
		imu_frozen_value_ = value;
		break;
	case FaultKind::ImuNan: imu_nan_ = active; break;
	case FaultKind::ImuGarbage:
		imu_garbage_ = active;
		imu_garbage_value_ = value;
		break;
	case FaultKind::PressureStuck:
		depth_stuck_ = active;
		depth_stuck_value_ = value;
		break;
	case FaultKind::PressureOutOfRange:
		depth_oor_ = active;
		depth_oor_pa_ = value;
		break;
	case FaultKind::Leak:
		leak_on_ = active;
		if (!active)
			leak_since_us_ = kNever;
		break;
	case FaultKind::BatterySag: battery_.set_extra_resistance_ohm(active ? value : 0); break;
	case FaultKind::KillSwitch: kill_on_ = active; break;
	case FaultKind::HullOverheat: hull_extra_heat_w_ = active ? value : 0; break;
	case FaultKind::HullPressure: hull_gas_pa_s_ = active ? value : 0; break;
	case FaultKind::Capsize:
	case FaultKind::ControlStall: break;
	case FaultKind::DriveStuck:
	case FaultKind::DriveOverheat:
	case FaultKind::LinkCut:
	case FaultKind::VisionKill: break;
	}
}

void Sensors::sample_imu(uint64_t t_us, const Physics &p)
{
	const BodyState b = p.body();
	double f[3];
	p.specific_force_body(f);
	const double sg = c_.imu.gyro_noise_rad_s, sa = c_.imu.accel_noise_m_s2;
	hal_imu_sample m{};
	m.gyro_rad_s[0] = b.omega_body_rad_s[0] + gyro_bias_rad_s_[0] + gauss(sg);
	m.gyro_rad_s[1] = -b.omega_body_rad_s[1] + gyro_bias_rad_s_[1] + gauss(sg);
	m.gyro_rad_s[2] = -b.omega_body_rad_s[2] + gyro_bias_rad_s_[2] + gauss(sg);
	m.accel_m_s2[0] = f[0] + c_.imu.accel_bias_m_s2[0] + gauss(sa);
	m.accel_m_s2[1] = -f[1] + c_.imu.accel_bias_m_s2[1] + gauss(sa);
	m.accel_m_s2[2] = -f[2] + c_.imu.accel_bias_m_s2[2] + gauss(sa);
	const double *q = b.quat_wxyz;
	double qf[4] = {q[0], q[1], -q[2], -q[3]};
	const double so = c_.imu.orientation_noise_rad;
	if (so > 0) {
		// A small body-frame rotation: q * (1, d/2).
		const double d[3] = {0.5 * gauss(so), 0.5 * gauss(so), 0.5 * gauss(so)};
		const double r[4] = {qf[0] - qf[1] * d[0] - qf[2] * d[1] - qf[3] * d[2],
				     qf[1] + qf[0] * d[0] + qf[2] * d[2] - qf[3] * d[1],
				     qf[2] + qf[0] * d[1] + qf[3] * d[0] - qf[1] * d[2],
				     qf[3] + qf[0] * d[2] + qf[1] * d[1] - qf[2] * d[0]};
		for (int i = 0; i < 4; i++)
			qf[i] = r[i];
	}
	const double qn = std::sqrt(qf[0] * qf[0] + qf[1] * qf[1] + qf[2] * qf[2] + qf[3] * qf[3]);
	for (int i = 0; i < 4; i++)
		m.q_ned_frd[i] = qf[i] / qn;
	const double walk = c_.imu.gyro_bias_walk_rad_s_sqrt_s;
	if (walk > 0)
		for (int i = 0; i < 3; i++)
			gyro_bias_rad_s_[i] += gauss(walk * std::sqrt(imu_period_us_ * 1e-6));
	m.timestamp_us = t_us;

	int status = 0;
	if (imu_nan_) {
		const double nan = std::nan("");
		for (int i = 0; i < 4; i++)
			m.q_ned_frd[i] = nan;
		for (int i = 0; i < 3; i++)
			m.gyro_rad_s[i] = m.accel_m_s2[i] = nan;
	} else if (imu_garbage_) {
		auto wild = [this](double lo, double hi) {
			const double s = uniform() < 0.5 ? -1 : 1;
			return s * (lo + (hi - lo) * uniform());
		};
		for (int i = 0; i < 3; i++)
			m.gyro_rad_s[i] = wild(50, 100);
		for (int i = 0; i < 3; i++)
			m.accel_m_s2[i] = wild(200, 400);
		for (int i = 0; i < 4; i++)
			m.q_ned_frd[i] = wild(1, 2); // norm >= 2: never a rotation
		if (imu_garbage_value_ == 1)
			status = -EIO;
	} else if (imu_frozen_) {
		if (imu_frozen_value_ == 1)
			return; // the stream stopped: nothing new arrives
		const uint64_t ts = m.timestamp_us;
		m = imu_good_;
		m.timestamp_us = ts;
	} else {
		imu_good_ = m;
	}
	if (status == 0)
		m.seq = ++imu_seq_;
	imu_ring_.push(t_us + imu_latency_us_, {m, status});
}

void Sensors::sample_depth(uint64_t t_us, const Physics &p)
{
	const BodyState b = p.body();
	const double *q = b.quat_wxyz;
	const double *r = robot_.depth_sensor_m;
	// z row of the body -> world rotation matrix of q
	const double rz[3] = {2 * (q[1] * q[3] - q[0] * q[2]), 2 * (q[2] * q[3] + q[0] * q[1]),
			      1 - 2 * (q[1] * q[1] + q[2] * q[2])};
	const double port_z_m = b.pos_m[2] + rz[0] * r[0] + rz[1] * r[1] + rz[2] * r[2];
	const double depth_m = port_z_m < 0 ? -port_z_m : 0.0;
	double pa = water_.atmospheric_pa + water_.density_kg_m3 * water_.gravity_m_s2 * depth_m +
		    c_.pressure.bias_pa + gauss(c_.pressure.noise_pa);
	if (c_.pressure.resolution_pa > 0)
		pa = std::round(pa / c_.pressure.resolution_pa) * c_.pressure.resolution_pa;
	// The MS5837's ADC saturates: beyond 30 bar it reads full scale, with no error flag.
	pa = pa < 0 ? 0 : pa > c_.pressure.full_scale_pa ? c_.pressure.full_scale_pa : pa;
	hal_depth_sample m{};
	m.pressure_pa = pa;
	m.temperature_c = water_.temperature_c + gauss(c_.pressure.temperature_noise_c);
	m.timestamp_us = t_us;
	int status = 0;
	if (depth_oor_) {
		m.pressure_pa = depth_oor_pa_;
	} else if (depth_stuck_) {
		if (depth_stuck_value_ == 1)
			status = -EIO; // the chip stopped answering on I2C
		else {
			m = depth_good_;
			m.timestamp_us = t_us;
		}
	} else {
		depth_good_ = m;
	}
	if (status == 0)
		m.seq = ++depth_seq_;
	depth_ring_.push(t_us + depth_latency_us_, {m, status});
}

void Sensors::sample_motors(uint64_t t_us, const Physics &p)
{
	const double cpr = c_.encoder.counts_per_rev;
	const double rad_per_count = cpr > 0 ? 2 * kPi / cpr : 0;
	for (unsigned i = 0; i < DB_LEGS; i++) {
		const LegState l = p.leg(i);
		hal_motor_state m{};
		double angle = l.angle_rad + gauss(c_.encoder.noise_counts) * rad_per_count;
		if (rad_per_count > 0)
			angle = std::round(angle / rad_per_count) * rad_per_count;
		m.velocity_rad_s = l.velocity_rad_s + gauss(c_.encoder.velocity_noise_rad_s);
		m.current_a = l.current_a + gauss(c_.motor.current_noise_a);
		m.temperature_c = l.temperature_c + gauss(c_.motor.temperature_noise_c);
		if (encoder_glitch_[i]) {
			if (encoder_glitch_rad_[i] != 0) {
				angle += encoder_glitch_rad_[i];
			} else {
				// Garbage: any count of one revolution (a corrupted absolute word).
				const double counts = cpr > 0 ? cpr : 16384;
				angle = std::floor(uniform() * counts) * (2 * kPi / counts);
			}
		}
		m.angle_rad = angle;
		m.status = l.faulted ? HAL_MOTOR_FAULT : HAL_MOTOR_ENABLED;
		m.timestamp_us = t_us;
		if (!drive_dead_[i]) // a dead drive answers nothing: its last state stays
			motor_ring_[i].push(t_us + motor_latency_us_, m);
	}
}

void Sensors::sample_gps(uint64_t t_us, const Physics &p)
{
	hal_gps_fix g{};
	g.timestamp_us = t_us;
	g.hdop = 99.99; // NMEA's "no fix"
	if (gps_above_since_us_ != kNever &&
	    t_us - gps_above_since_us_ >= static_cast<uint64_t>(std::llround(c_.gps.reacquire_s * 1e6))) {
		const BodyState b = p.body();
		double a[3];
		rotate(b.quat_wxyz, c_.gps.antenna_m, a);
		const double north_m = b.pos_m[0] + a[0] + gauss(c_.gps.horizontal_noise_m);
		const double east_m = -(b.pos_m[1] + a[1]) + gauss(c_.gps.horizontal_noise_m);
		const double up_m = b.pos_m[2] + a[2] + gauss(c_.gps.vertical_noise_m);
		const double lat0 = c_.gps.datum_lat_deg;
		g.fix = HAL_GPS_FIX_3D;
		g.lat_deg = lat0 + north_m / kMetresPerDegLat;
		g.lon_deg = c_.gps.datum_lon_deg + east_m / (kMetresPerDegLat * std::cos(lat0 * kPi / 180));
		g.alt_m = up_m;
		g.hdop = c_.gps.hdop;
	}
	gps_ring_.push(t_us + gps_latency_us_, g);
}

void Sensors::sample_hull(uint64_t t_us)
{
	const HullConfig &h = c_.hull;
	double pa = hull_air_.pressure_pa() + gauss_from(hull_rng_, h.noise_pa);
	if (h.resolution_pa > 0)
		pa = std::round(pa / h.resolution_pa) * h.resolution_pa;
	hal_hull_sample m{};
	m.pressure_pa = pa < 0 ? 0 : pa > h.full_scale_pa ? h.full_scale_pa : pa;
	m.temperature_c = hull_air_.temperature_c() + gauss_from(hull_rng_, h.temperature_noise_c);
	m.timestamp_us = t_us;
	m.seq = ++hull_seq_;
	hull_ring_.push(t_us + hull_latency_us_, m);
}

void Sensors::update(uint64_t t_us, const Physics &p)
{
	const double dt_s = started_ && t_us > last_t_us_ ? (t_us - last_t_us_) * 1e-6 : 0.0;
	started_ = true;
	last_t_us_ = t_us;

	// Continuous state, every call: the battery, the hull's air, the leak probe, the GPS
	// antenna's wetting.
	double load_a = c_.battery.hotel_current_a + extra_load_a_;
	double hull_heat_w = c_.hull.electronics_heat_w + hull_extra_heat_w_;
	for (unsigned i = 0; i < DB_LEGS; i++) {
		const LegState l = p.leg(i);
		load_a += l.supply_current_a;
		hull_heat_w += c_.hull.motor_heat_fraction * l.copper_loss_w;
	}
	battery_.step(dt_s, load_a);
	hull_air_.step(dt_s, hull_heat_w, water_.temperature_c, leak_on_ ? c_.hull.leak_ingress_ml_s * 1e-6 : 0.0);
	hull_air_.add_gas_pa(hull_gas_pa_s_ * dt_s);
	if (leak_on_ && leak_since_us_ == kNever)
		leak_since_us_ = t_us;
	leak_wet_ = leak_on_ && t_us - leak_since_us_ >= static_cast<uint64_t>(std::llround(c_.leak.delay_ms * 1e3));
	{
		const BodyState b = p.body();
		double a[3];
		rotate(b.quat_wxyz, c_.gps.antenna_m, a);
		if (b.pos_m[2] + a[2] <= 0)
			gps_above_since_us_ = kNever; // radio does not cross water: the lock is lost
		else if (gps_above_since_us_ == kNever)
			gps_above_since_us_ = t_us;
	}

	// Samples due, in the fixed draw order.
	if (t_us >= next_imu_us_) {
		sample_imu(t_us, p);
		move_time(t_us, imu_period_us_, next_imu_us_);
	}
	if (t_us >= next_depth_us_) {
		sample_depth(t_us, p);
		move_time(t_us, depth_period_us_, next_depth_us_);
	}
	if (t_us >= next_motor_us_) {
		sample_motors(t_us, p);
		move_time(t_us, motor_period_us_, next_motor_us_);
	}
	if (t_us >= next_battery_us_) {
		battery_ring_.push(t_us + battery_latency_us_, battery_.terminal_v() + gauss(c_.battery.noise_v));
		move_time(t_us, battery_period_us_, next_battery_us_);
	}
	if (t_us >= next_gps_us_) {
		sample_gps(t_us, p);
		move_time(t_us, gps_period_us_, next_gps_us_);
	}
	if (t_us >= next_hull_us_) {
		sample_hull(t_us);
		move_time(t_us, hull_period_us_, next_hull_us_);
	}

	// What has waited out its latency.
	ImuSample is;
	if (imu_ring_.pop_visible(t_us, is)) {
		imu_status_ = is.status;
		if (is.status == 0)
			imu_ = is.s; // a rejected packet leaves the last good sample
	}
	DepthSample ds;
	if (depth_ring_.pop_visible(t_us, ds)) {
		depth_status_ = ds.status;
		if (ds.status == 0)
			depth_ = ds.s;
	}
	for (unsigned i = 0; i < DB_LEGS; i++)
		motor_ring_[i].pop_visible(t_us, motor_[i]);
	battery_ring_.pop_visible(t_us, battery_meas_v_);
	gps_ring_.pop_visible(t_us, gps_);
	if (hull_ring_.pop_visible(t_us, hull_))
		hull_status_ = 0;
}

void Sensors::fill(sim_wire_step &step, const bool drive_enabled[DB_LEGS]) const
{
	step.imu = imu_;
	step.imu_status = imu_status_;
	step.depth = depth_;
	step.depth_status = depth_status_;
	for (unsigned i = 0; i < DB_LEGS; i++) {
		step.motor[i] = motor_[i];
		if (drive_dead_[i] || motor_[i].status == HAL_MOTOR_FAULT)
			step.motor[i].status = HAL_MOTOR_FAULT;
		else
			step.motor[i].status = drive_enabled[i] ? HAL_MOTOR_ENABLED : HAL_MOTOR_DISABLED;
	}
	step.gpio[HAL_GPIO_LEAK] = leak_wet_ ? 1 : 0;
	step.gpio[HAL_GPIO_KILL] = kill_on_ ? 1 : 0;
	step.gps = gps_;
	step.battery_v = battery_meas_v_;
	step.hull = hull_;
	step.hull_status = hull_status_;
}

} // namespace db::sim
