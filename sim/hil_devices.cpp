// SPDX-License-Identifier: Apache-2.0
#include "hil_devices.h"

#include <cerrno>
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
#include "ms5837_emu.h"
#include "oled_png.h"
#include "ssd1306_emu.h"
#include "../hal/linux/depth_ms5837.h"
#include "../hal/linux/display_ssd1306.h"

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
		if (is >> f.t_s >> f.kind) {
			drive_kind = f.kind == "heartbeat_stop" || f.kind == "fault" || f.kind == "silent";
			if (drive_kind && !(is >> f.leg))
				f.leg = CANOPEN_MAX_NODES; /* refused below */
		}
		bool ok = !is.fail() && ((drive_kind && f.leg < CANOPEN_MAX_NODES) || f.kind == "imu_garbage" ||
					 f.kind == "imu_stall" || f.kind == "imu_resume");
		if (!ok) {
			std::fprintf(stderr, "divebuddy-sim: --drive-faults '%s': expected 'T KIND [LEG]' items: KIND "
					     "heartbeat_stop | fault | silent with LEG 0..5, or imu_garbage | imu_stall | "
					     "imu_resume\n", item.c_str());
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
	std::vector<std::unique_ptr<Cia402Drive>> drives;
	for (unsigned i = 0; i < n_drives; i++) {
		Cia402Drive::Params p;
		p.node_id = mc.node_id[i];
		p.device_name = "divebuddy-sim leg drive " + std::to_string(i);
		p.gear_ratio = mc.gear_ratio;
		p.encoder_counts_per_rev = mc.encoder_counts_per_rev;
		p.direction = mc.direction[i];
		drives.emplace_back(new Cia402Drive(&can[i].port, p));
	}
	// The serial and I2C devices.
	int imu_fd = -1, console_fd = -1;
	std::unique_ptr<MipImuEmulator> imu;
	Ms5837Emulator depth;
	Ssd1306Emulator oled;
	I2cHost i2c;
	MipImuTruth truth; // level, at rest: the defaults
	depth.set(101325.0 + 997.0 * 9.80665 * o.depth_m, 18.0);
	if (!o.device_dir.empty()) {
		std::string e;
		if (!make_pty(o.device_dir + "/imu", imu_fd, e) || !make_pty(o.device_dir + "/console", console_fd, e)) {
			std::fprintf(stderr, "divebuddy-sim: %s\n", e.c_str());
			return 1;
		}
		imu.reset(new MipImuEmulator(imu_fd));
		i2c.attach(MS5837_ADDR, depth.bus());
		i2c.attach(SSD1306_ADDR, oled.bus());
		if (!i2c.start(o.device_dir + "/i2c.sock", e)) {
			std::fprintf(stderr, "divebuddy-sim: %s\n", e.c_str());
			return 1;
		}
	}
	std::string console_line;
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
		std::printf("divebuddy-sim: devices in %s: imu, console (ptys), i2c.sock (MS5837 0x76, SSD1306 0x3c)\n",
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
				if (f.kind.compare(0, 4, "imu_") == 0) {
					if (!imu)
						continue; // no IMU emulated (--emulate-devices not given)
					if (f.kind == "imu_garbage")
						imu->inject_garbage(4096, 99);
					else
						imu->set_stalled(f.kind == "imu_stall");
					if (!quiet)
						std::printf("divebuddy-sim: %.3f s: %s\n", now * 1e-6, f.kind.c_str());
				} else if (f.leg < drives.size()) {
					if (f.kind == "heartbeat_stop")
						drives[f.leg]->set_heartbeat_stopped(true);
					else if (f.kind == "silent")
						drives[f.leg]->set_silent(true);
					else
						drives[f.leg]->inject_fault(0x2310); // continuous over-current
					if (!quiet)
						std::printf("divebuddy-sim: %.3f s: drive %u %s\n", now * 1e-6, f.leg, f.kind.c_str());
				}
				std::fflush(stdout);
			}
		for (auto &d : drives)
			d->process(now);
		if (imu) {
			// A live sensor's noise (the control stack takes bit-identical readings for a hung
			// sensor): gyro 1 mrad/s, accelerometer 0.01 m/s^2, pressure 20 Pa (the MS5837
			// resolves 10 Pa at OSR 4096), drawn anew at each of their samples.
			if (now >= next_noise_us) {
				next_noise_us = now + 10000;
				std::normal_distribution<double> n(0.0, 1.0);
				for (int k = 0; k < 3; k++) {
					truth.gyro_rad_s[k] = 1e-3 * n(rng);
					truth.accel_m_s2[k] = (k == 2 ? -9.80665 : 0.0) + 0.01 * n(rng);
				}
				depth.set(101325.0 + 997.0 * 9.80665 * o.depth_m + 20.0 * n(rng), 18.0);
			}
			imu->poll(now, truth);
		}
		// The operator console: what the control stack writes, a line at a time.
		char buf[256];
		ssize_t r;
		while (console_fd >= 0 && (r = ::read(console_fd, buf, sizeof buf)) > 0)
			for (ssize_t k = 0; k < r; k++) {
				if (buf[k] == '\n' || buf[k] == '\r') {
					if (!console_line.empty())
						std::printf("[control] %s\n", console_line.c_str());
					console_line.clear();
				} else if (console_line.size() < 200) {
					console_line += buf[k];
				}
			}
		std::fflush(stdout);
	}
	if (imu) {
		uint8_t fb[HAL_DISPLAY_FB_BYTES];
		oled.ram(fb);
		std::string e;
		if (!oled_save_png(fb, o.device_dir + "/oled.png", e))
			std::fprintf(stderr, "divebuddy-sim: %s\n", e.c_str());
		std::printf("divebuddy-sim: imu packets %llu, oled data bytes %llu, i2c transactions %llu\n",
			    (unsigned long long)imu->stats().packets_sent, (unsigned long long)oled.data_bytes(),
			    (unsigned long long)i2c.transactions());
		i2c.stop();
		close(imu_fd);
		close(console_fd);
	}
	drives.clear();
	for (unsigned i = 0; i < n_drives; i++)
		can_socketcan_close(&can[i]);
	return 0;
}

} // namespace db::sim
