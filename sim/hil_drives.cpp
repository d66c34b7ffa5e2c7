// SPDX-License-Identifier: Apache-2.0
#include "hil_drives.h"

#include <csignal>
#include <cstdio>
#include <ctime>
#include <memory>
#include <sstream>
#include <vector>

#include "../hal/linux/can_socketcan.h"
#include "../hal/linux/canopen_master.h"
#include "cia402_drive.h"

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
	unsigned leg;
	bool done = false;
};
} // namespace

int hil_emulate_drives(const std::string &iface, double seconds, const std::string &faults, bool quiet)
{
	std::vector<ScriptedFault> script;
	std::istringstream fs(faults);
	for (std::string item; std::getline(fs, item, ',');) {
		std::istringstream is(item);
		ScriptedFault f;
		if (!(is >> f.t_s >> f.kind >> f.leg) || f.leg >= CANOPEN_MAX_NODES ||
		    (f.kind != "heartbeat_stop" && f.kind != "fault" && f.kind != "silent")) {
			std::fprintf(stderr, "divebuddy-sim: --drive-faults '%s': expected 'T KIND LEG' items, KIND "
					     "heartbeat_stop | fault | silent, LEG 0..5\n", item.c_str());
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
	for (unsigned i = 0; i < mc.n_nodes; i++)
		if (can_socketcan_open(&can[i], iface.c_str(), (int64_t)t0, 0, err)) {
			std::fprintf(stderr, "divebuddy-sim: %s\n", err);
			for (unsigned k = 0; k < i; k++)
				can_socketcan_close(&can[k]);
			return 1;
		}
	std::vector<std::unique_ptr<Cia402Drive>> drives;
	for (unsigned i = 0; i < mc.n_nodes; i++) {
		Cia402Drive::Params p;
		p.node_id = mc.node_id[i];
		p.device_name = "divebuddy-sim leg drive " + std::to_string(i);
		p.gear_ratio = mc.gear_ratio;
		p.encoder_counts_per_rev = mc.encoder_counts_per_rev;
		p.direction = mc.direction[i];
		drives.emplace_back(new Cia402Drive(&can[i].port, p));
	}
	std::signal(SIGINT, on_signal);
	std::signal(SIGTERM, on_signal);
	uint64_t now = 0;
	for (auto &d : drives)
		d->power_on(now);
	if (!quiet)
		std::printf("divebuddy-sim: %zu CiA 402 drives on %s (node ids %u..%u)\n", drives.size(), iface.c_str(),
			    mc.node_id[0], mc.node_id[mc.n_nodes - 1]);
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
				if (f.kind == "heartbeat_stop")
					drives[f.leg]->set_heartbeat_stopped(true);
				else if (f.kind == "silent")
					drives[f.leg]->set_silent(true);
				else
					drives[f.leg]->inject_fault(0x2310); // continuous over-current
				if (!quiet)
					std::printf("divebuddy-sim: %.3f s: drive %u %s\n", now * 1e-6, f.leg, f.kind.c_str());
				std::fflush(stdout);
			}
		for (auto &d : drives)
			d->process(now);
	}
	drives.clear();
	for (unsigned i = 0; i < mc.n_nodes; i++)
		can_socketcan_close(&can[i]);
	return 0;
}

} // namespace db::sim
