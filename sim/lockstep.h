// SPDX-License-Identifier: Apache-2.0
//
// The simulator's side of the lockstep protocol (hal_sim_wire.h): the listening socket, the
// control and vision connections, and the MAVLink relay that plays the robot's internal network
// between them, deterministically.
#ifndef DB_SIM_LOCKSTEP_H
#define DB_SIM_LOCKSTEP_H

#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include "hal_link.h"
#include "hal_sim_wire.h"

namespace db::sim {

struct ActResult {
	sim_wire_act act{};                   // the fixed part
	std::vector<std::string> console;     // lines the control stack wrote
	unsigned datagrams = 0;               // relayed on to the vision stack
};

struct VisionResult {
	bool finished = false;
	int exit_status = 0;
	uint64_t frame = 0;          // the frame the vision stack says it looked at
	uint64_t frame_checksum = 0; // and the checksum of the pixels it read
};

class Lockstep {
public:
	Lockstep() = default;
	~Lockstep();
	Lockstep(const Lockstep &) = delete;
	Lockstep &operator=(const Lockstep &) = delete;

	// Listen on socket_path (replacing a stale socket) and open the relay's UDP port.
	bool open(const std::string &socket_path, uint64_t seed, uint32_t vision_period_us, std::string &err);
	// The camera's frame ring, named to the vision stack in WELCOME (call before accept).
	void set_frame_ring(const std::string &name) { frame_ring_ = name; }
	// Wait for the clients wanted (HELLO/WELCOME), at most timeout_s.
	bool accept(bool control, bool vision, double timeout_s, std::string &err);
	bool has_control() const { return control_fd_ >= 0; }
	bool has_vision() const { return vision_fd_ >= 0; }

	// Send STEP (sensors at its time + queued datagrams) and wait for the control's ACT.
	bool control_exchange(sim_wire_step &step, ActResult &out, std::string &err);
	// Send VSTEP at t_us (naming a new frame, 0 = none) and wait for VDONE, then take exactly the
	// datagrams it announces.
	bool vision_exchange(uint64_t t_us, uint64_t frame, VisionResult &out, std::string &err);
	// A cut link between the stacks (a fault): datagrams either way are dropped and counted, and
	// the count handshake still runs, so a cut is as deterministic as the link.
	void set_link_cut(bool cut) { link_cut_ = cut; }
	bool link_cut() const { return link_cut_; }
	// The vision process is gone (killed by a fault): forget its connection, go on without it.
	void drop_vision();
	uint64_t dropped_by_cut() const { return dropped_by_cut_; }
	// Tell every client the simulation is over.
	void end(int reason);

	uint16_t relay_port() const { return relay_port_; }
	uint64_t relayed_to_control() const { return relayed_to_control_; }
	uint64_t relayed_to_vision() const { return relayed_to_vision_; }

private:
	bool recv_msg(int fd, double timeout_s, std::string &err);
	bool send_msg(int fd, const void *buf, size_t len, std::string &err);

	std::string path_;
	int listen_fd_ = -1, control_fd_ = -1, vision_fd_ = -1, relay_fd_ = -1;
	uint16_t relay_port_ = 0, vision_udp_port_ = 0;
	uint64_t seed_ = 0;
	uint32_t vision_period_us_ = 0;
	std::string frame_ring_;
	bool link_cut_ = false;
	uint64_t dropped_by_cut_ = 0;
	std::deque<std::vector<uint8_t>> to_control_;
	uint32_t sent_to_vision_ = 0;
	uint64_t relayed_to_control_ = 0, relayed_to_vision_ = 0;
	std::vector<uint8_t> buf_ = std::vector<uint8_t>(SIM_WIRE_MAX_MSG);
	long len_ = 0;
};

} // namespace db::sim
#endif
