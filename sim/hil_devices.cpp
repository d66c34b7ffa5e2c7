// SPDX-License-Identifier: Apache-2.0
#include "hil_devices.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstring>
#include <fcntl.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>
#include <cstdio>
#include <ctime>
#include <memory>
#include <random>
#include <sstream>
#include <vector>

#include "../hal/linux/can_socketcan.h"
#include "../hal/linux/canopen_master.h"
#include "cia402_drive.h"
#include "i2c_host.h"
#include "mip_imu.h"
#include "nmea_gps.h"
#include "ms5837_emu.h"
#include "oled_png.h"
#include "ssd1306_emu.h"
#include "../hal/linux/depth_ms5837.h"
#include "../hal/linux/display_ssd1306.h"
#include "physics.h"
#include "sensors.h"
#include "truth_log.h"

namespace db::sim {

namespace {
volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

uint64_t mono_us()
{
	timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

struct ScriptedFault {
	double t_s;
	std::string kind;
	unsigned leg = 0;
	bool done = false;
};
} // namespace

namespace {
// A pty whose other end is reachable at link (a symlink to /dev/pts/N), raw, non-blocking.
bool make_pty(const std::string &link, int &master, std::string &err)
{
	int slave = -1;
	char name[128];
	if (openpty(&master, &slave, name, nullptr, nullptr)) {
		err = "openpty: " + std::string(std::strerror(errno));
		return false;
	}
	termios t;
	tcgetattr(master, &t);
	cfmakeraw(&t);
	tcsetattr(master, TCSANOW, &t);
	fcntl(master, F_SETFL, fcntl(master, F_GETFL) | O_NONBLOCK);
	close(slave); // the control stack opens it by name; the master stays readable meanwhile
	unlink(link.c_str());
	if (symlink(name, link.c_str())) {
		err = "symlink " + link + ": " + std::strerror(errno);
		return false;
	}
	return true;
}
} // namespace

// A burst of bad frames from one drive: short enough (at 250 Hz SYNC a drive sends about 500
// frames a second) that the master's PDO and heartbeat supervision need not trip, so what is
// tested is that each is rejected and counted while the loop goes on.
constexpr unsigned kCorruptFrames = 6, kGarbageFrames = 64;

int hil_emulate(const HilEmulation &o)
{
	const std::string &iface = o.can_iface, &faults = o.drive_faults;
	const double seconds = o.seconds;
	const bool quiet = o.quiet;
	std::vector<ScriptedFault> script;
	std::istringstream fs(faults);
	for (std::string item; std::getline(fs, item, ',');) {
		std::istringstream is(item);
		ScriptedFault f;
		bool drive_kind = false;
		std::string extra;
		if (is >> f.t_s >> f.kind) {
			drive_kind = f.kind == "heartbeat_stop" || f.kind == "fault" || f.kind == "silent" ||
				     f.kind == "corrupt" || f.kind == "out_of_range" || f.kind == "garbage";
			if (drive_kind && !(is >> f.leg))
				f.leg = CANOPEN_MAX_NODES; /* refused below */
		}
		bool ok = !is.fail() && !(is >> extra) && f.t_s >= 0 && f.t_s <= 86400 &&
			  ((drive_kind && f.leg < CANOPEN_MAX_NODES) || f.kind == "imu_garbage" || f.kind == "imu_stall" ||
			   f.kind == "imu_resume" || f.kind == "gps_lost" || f.kind == "gps_resume");
		if (!ok) {
			std::fprintf(stderr, "divebuddy-sim: --drive-faults '%s': expected 'T KIND [LEG]' items: KIND "
					     "heartbeat_stop | fault | silent | corrupt | out_of_range | garbage with LEG "
					     "0..5, or imu_garbage | imu_stall | imu_resume | gps_lost | gps_resume\n",
				     item.c_str());
			return 2;
		}
		script.push_back(f);
	}
	const uint64_t t0 = mono_us();
	// The master's defaults are the robot's wiring (node ids 11..16 in leg order, gearing).
	canopen_master_config mc;
	canopen_master_config_default(&mc);
	// A socket per drive, as each drive is its own node: every raw socket on the interface gets
	// every frame the others send (the kernel's loopback), never its own.
	static can_socketcan can[CANOPEN_MAX_NODES];
	char err[CAN_SOCKETCAN_ERR_LEN];
	const unsigned n_drives = iface.empty() ? 0 : mc.n_nodes;
	for (unsigned i = 0; i < n_drives; i++)
		if (can_socketcan_open(&can[i], iface.c_str(), (int64_t)t0, 0, err)) {
			std::fprintf(stderr, "divebuddy-sim: %s\n", err);
			for (unsigned k = 0; k < i; k++)
				can_socketcan_close(&can[k]);
			return 1;
		}
	// The physics, with a scenario: the robot where the scenario starts it, the simulated
	// sensors, the truth log.
	std::unique_ptr<Physics> phys;
	std::unique_ptr<Sensors> sensors;
	struct FileCloser {
		void operator()(FILE *f) const { std::fclose(f); }
	};
	std::unique_ptr<FILE, FileCloser> truth_file;
	uint64_t truth_period_us = 0, phys_us = 0, max_lag_us = 0;
	uint32_t last_sync[CANOPEN_MAX_NODES] = {};
	uint64_t sync_phys_us[CANOPEN_MAX_NODES] = {};
	constexpr uint64_t kTickUs = 1000;
	constexpr unsigned kMaxStepsPerPass = 20;
	if (o.scenario) {
		const Scenario &sc = *o.scenario;
		if (!sc.faults.empty()) {
			std::fprintf(stderr, "divebuddy-sim: %s: [faults] are played by the lockstep simulator; the "
					     "hardware emulation scripts its faults on the buses (--drive-faults)\n",
				     sc.path.c_str());
			return 2;
		}
		phys.reset(new Physics(*o.robot, sc.world));
		double q[4];
		scenario_start_quat(sc, q);
		phys->reset_pose(sc.start_pos_m, q);
		sensors.reset(new Sensors(*o.robot, sc.world, *o.sensor_config, (uint64_t)sc.seed));
		sensors->update(0, *phys);
		std::string path = o.run_dir + "/truth.csv";
		truth_file.reset(std::fopen(path.c_str(), "w"));
		if (!truth_file) {
			std::fprintf(stderr, "divebuddy-sim: %s: %s\n", path.c_str(), std::strerror(errno));
			return 1;
		}
		truth_log_header(truth_file.get());
		truth_period_us = (uint64_t)std::llround(1e6 / sc.truth_rate_hz);
	}
	std::vector<std::unique_ptr<Cia402Drive>> drives;
	for (unsigned i = 0; i < n_drives; i++) {
		Cia402Drive::Params p;
		p.node_id = mc.node_id[i];
		p.device_name = "divebuddy-sim leg drive " + std::to_string(i);
		p.gear_ratio = mc.gear_ratio;
		p.encoder_counts_per_rev = mc.encoder_counts_per_rev;
		p.direction = mc.direction[i];
		if (phys) // the leg as the physics has it at this SYNC; its setpoint is read each step
			p.physics = [&phys, i](const DriveSetpoint &, uint64_t) {
				LegState l = phys->leg(i);
				LegPhysical out;
				out.angle_rad = l.angle_rad;
				out.velocity_rad_s = l.velocity_rad_s;
				out.current_a = l.current_a;
				out.temperature_c = l.temperature_c;
				return out;
			};
		drives.emplace_back(new Cia402Drive(&can[i].port, p));
	}
	// The serial and I2C devices.
	int imu_fd = -1, console_fd = -1, gps_fd = -1;
	std::unique_ptr<MipImuEmulator> imu;
	std::unique_ptr<NmeaGpsEmulator> gps;
	NmeaGpsTruth gps_truth; // at the surface in Montreal; with a scenario, the simulated GPS's
	Ms5837Emulator depth;
	Ssd1306Emulator oled;
	I2cHost i2c;
	MipImuTruth imu_truth; // level, at rest: the defaults
	depth.set(101325.0 + 997.0 * 9.80665 * o.depth_m, 18.0);
	if (!o.device_dir.empty()) {
		std::string e;
		if (!make_pty(o.device_dir + "/imu", imu_fd, e) || !make_pty(o.device_dir + "/console", console_fd, e) ||
		    !make_pty(o.device_dir + "/gps", gps_fd, e)) {
			std::fprintf(stderr, "divebuddy-sim: %s\n", e.c_str());
			return 1;
		}
		imu.reset(new MipImuEmulator(imu_fd));
		gps.reset(new NmeaGpsEmulator(gps_fd));
		i2c.attach(MS5837_ADDR, depth.bus());
		i2c.attach(SSD1306_ADDR, oled.bus());
		if (!i2c.start(o.device_dir + "/i2c.sock", e)) {
			std::fprintf(stderr, "divebuddy-sim: %s\n", e.c_str());
			return 1;
		}
	}
	std::string console_line;
	int rc = 0;
	std::mt19937 rng(7);
	uint64_t next_noise_us = 0;
	std::signal(SIGINT, on_signal);
	std::signal(SIGTERM, on_signal);
	uint64_t now = 0;
	for (auto &d : drives)
		d->power_on(now);
	if (!quiet && n_drives)
		std::printf("divebuddy-sim: %zu CiA 402 drives on %s (node ids %u..%u)\n", drives.size(), iface.c_str(),
			    mc.node_id[0], mc.node_id[mc.n_nodes - 1]);
	if (!quiet && imu)
		std::printf("divebuddy-sim: devices in %s: imu, console, gps (NMEA) (ptys), i2c.sock (MS5837 0x76, "
			    "SSD1306 0x3c)\n",
			    o.device_dir.c_str());
	std::fflush(stdout);
	timespec next;
	clock_gettime(CLOCK_MONOTONIC, &next);
	while (!g_stop && (seconds <= 0 || now < (uint64_t)(seconds * 1e6))) {
		next.tv_nsec += 1000000;
		if (next.tv_nsec >= 1000000000) {
			next.tv_nsec -= 1000000000;
			next.tv_sec++;
		}
		while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr) == EINTR && !g_stop)
			;
		now = mono_us() - t0;
		for (auto &f : script)
			if (!f.done && now >= (uint64_t)(f.t_s * 1e6)) {
				f.done = true;
				if (f.kind.compare(0, 4, "gps_") == 0) {
					if (!gps)
						continue;
					gps->set_silent(f.kind == "gps_lost"); // the receiver stops talking to gpsd
					if (!quiet)
						std::printf("divebuddy-sim: %.3f s: %s\n", now * 1e-6, f.kind.c_str());
				} else if (f.kind.compare(0, 4, "imu_") == 0) {
					if (!imu)
						continue; // no IMU emulated (--emulate-devices not given)
					if (f.kind == "imu_garbage")
						imu->inject_garbage(4096, 99);
					else
						imu->set_stalled(f.kind == "imu_stall");
					if (!quiet)
						std::printf("divebuddy-sim: %.3f s: %s\n", now * 1e-6, f.kind.c_str());
				} else if (f.leg < drives.size()) {
					Cia402Drive &d = *drives[f.leg];
					if (f.kind == "heartbeat_stop")
						d.set_heartbeat_stopped(true);
					else if (f.kind == "silent")
						d.set_silent(true);
					else if (f.kind == "corrupt") // a wrong length in each
						d.corrupt_next_frames(kCorruptFrames, true);
					else if (f.kind == "out_of_range") // impossible speed, current, temperature
						d.out_of_range_next_tpdos(kCorruptFrames);
					else if (f.kind == "garbage") // unused identifiers, random lengths and data
						d.send_garbage(kGarbageFrames, 1000 + f.leg, true);
					else
						d.inject_fault(0x2310); // continuous over-current
					if (!quiet)
						std::printf("divebuddy-sim: %.3f s: drive %u %s\n", now * 1e-6, f.leg, f.kind.c_str());
				}
				std::fflush(stdout);
			}
		for (auto &d : drives)
			d->process(now);
		if (phys) {
			// The legs as their drives command them, then the physics up to now: at most
			// kMaxStepsPerPass steps a pass, so that the buses stay served; a machine too slow
			// for real time runs the physics slower than the wall clock, and the summary says by
			// how much (max lag).
			// Each drive's position loop between SYNCs, as a CSP drive's interpolator does: the
			// setpoint of the last SYNC carried on by the velocity offset for at most one
			// interpolation period (0x60C2).  Held as a step instead, the servo fights the
			// feed-forward and the flippers lose a third of their stroke.
			double interp_s[DB_LEGS] = {};
			for (unsigned i = 0; i < drives.size() && i < DB_LEGS; i++) {
				if (drives[i]->counters().syncs != last_sync[i]) { // a SYNC came: on the physics' clock, now
					last_sync[i] = drives[i]->counters().syncs;
					sync_phys_us[i] = phys_us;
				}
				uint32_t units = 0, index = uint8_t(-3); // 0x60C2: units x 10^index s
				drives[i]->read_object(0x60C2, 1, units);
				drives[i]->read_object(0x60C2, 2, index);
				interp_s[i] = units * std::pow(10.0, (int8_t)index);
			}
			LegCommand legs[DB_LEGS];
			for (unsigned steps = 0; phys_us + kTickUs <= now && steps < kMaxStepsPerPass; steps++) {
				for (unsigned i = 0; i < drives.size() && i < DB_LEGS; i++) {
					const DriveSetpoint sp = drives[i]->setpoint();
					const double ahead_s = std::min((double)(phys_us - sync_phys_us[i]) * 1e-6, interp_s[i]);
					legs[i].enabled = sp.enabled;
					legs[i].angle_rad = sp.angle_rad + (sp.enabled ? sp.velocity_ff_rad_s * ahead_s : 0);
					legs[i].velocity_ff_rad_s = sp.velocity_ff_rad_s;
					legs[i].torque_limit_n_m = sp.torque_limit_n_m;
				}
				phys->set_supply_voltage(sensors->battery_voltage());
				phys->step(kTickUs * 1e-6, legs);
				phys_us += kTickUs;
				sensors->update(phys_us, *phys);
				if (phys_us % truth_period_us == 0)
					truth_log_row(truth_file.get(), phys_us, *phys, *sensors);
				if (!quiet && phys_us % 1000000 == 0) {
					BodyState b = phys->body();
					std::printf("[sim]     %7.2f s  depth %5.2f m  x %6.2f m  y %6.2f m  speed %4.2f m/s  "
						    "lag %.0f ms\n", phys_us * 1e-6, -b.pos_m[2], b.pos_m[0], b.pos_m[1],
						    std::hypot(b.vel_m_s[0], b.vel_m_s[1]), (now - phys_us) * 1e-3);
				}
			}
			max_lag_us = std::max(max_lag_us, now - phys_us);
			if (imu && sensors->imu_ready()) {
				const hal_imu_sample &m = sensors->imu();
				for (int k = 0; k < 4; k++)
					imu_truth.q_ned_frd[k] = m.q_ned_frd[k];
				for (int k = 0; k < 3; k++) {
					imu_truth.gyro_rad_s[k] = m.gyro_rad_s[k];
					imu_truth.accel_m_s2[k] = m.accel_m_s2[k];
				}
			}
			if (sensors->depth_ready())
				depth.set(sensors->depth().pressure_pa, sensors->depth().temperature_c);
			const hal_gps_fix &g = sensors->gps(); // a fix only with the antenna out of the water
			gps_truth.sky = g.fix != HAL_GPS_NO_FIX;
			if (gps_truth.sky) {
				gps_truth.lat_deg = g.lat_deg;
				gps_truth.lon_deg = g.lon_deg;
				gps_truth.alt_m = g.alt_m;
				gps_truth.hdop = g.hdop;
			}
			if (imu)
				imu->poll(now, imu_truth);
		} else if (imu) {
			// A live sensor's noise (the control stack takes bit-identical readings for a hung
			// sensor): gyro 1 mrad/s, accelerometer 0.01 m/s^2, pressure 20 Pa (the MS5837
			// resolves 10 Pa at OSR 4096), drawn anew at each of their samples.
			if (now >= next_noise_us) {
				next_noise_us = now + 10000;
				std::normal_distribution<double> n(0.0, 1.0);
				for (int k = 0; k < 3; k++) {
					imu_truth.gyro_rad_s[k] = 1e-3 * n(rng);
					imu_truth.accel_m_s2[k] = (k == 2 ? -9.80665 : 0.0) + 0.01 * n(rng);
				}
				depth.set(101325.0 + 997.0 * 9.80665 * o.depth_m + 20.0 * n(rng), 18.0);
			}
			imu->poll(now, imu_truth);
		}
		if (gps)
			gps->poll(now, gps_truth);
		// The operator console: what the control stack writes, a line at a time.
		char buf[256];
		ssize_t r;
		while (console_fd >= 0 && (r = ::read(console_fd, buf, sizeof buf)) > 0)
			for (ssize_t k = 0; k < r; k++) {
				if (buf[k] == '\n' || buf[k] == '\r') {
					if (!console_line.empty())
						std::printf("[control] %7.2f s  %s\n", now * 1e-6, console_line.c_str());
					console_line.clear();
				} else if (console_line.size() < 200) {
					console_line += buf[k];
				}
			}
		std::fflush(stdout);
	}
	if (phys) {
		BodyState b = phys->body();
		std::printf("divebuddy-sim: physics %.3f s simulated in %.3f s, max lag %.0f ms, final depth %.2f m, "
			    "truth log %s/truth.csv\n", phys_us * 1e-6, now * 1e-6, max_lag_us * 1e-3, -b.pos_m[2],
			    o.run_dir.c_str());
		if (std::fflush(truth_file.get()) || std::ferror(truth_file.get())) {
			std::fprintf(stderr, "divebuddy-sim: %s/truth.csv: write failed\n", o.run_dir.c_str());
			rc = 1;
		}
	}
	if (imu) {
		uint8_t fb[HAL_DISPLAY_FB_BYTES];
		oled.ram(fb);
		std::string e;
		if (!oled_save_png(fb, o.device_dir + "/oled.png", e))
			std::fprintf(stderr, "divebuddy-sim: %s\n", e.c_str());
		std::printf("divebuddy-sim: imu packets %llu, gps sentences %llu, oled data bytes %llu, i2c transactions "
			    "%llu\n", (unsigned long long)imu->stats().packets_sent, (unsigned long long)gps->sentences(),
			    (unsigned long long)oled.data_bytes(), (unsigned long long)i2c.transactions());
		i2c.stop();
		close(imu_fd);
		close(console_fd);
		close(gps_fd);
	}
	drives.clear();
	for (unsigned i = 0; i < n_drives; i++)
		can_socketcan_close(&can[i]);
	return rc;
}

} // namespace db::sim
