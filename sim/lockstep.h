// SPDX-License-Identifier: Apache-2.0
//
// The simulator's side of the lockstep protocol (hal_sim_wire.h): the listening socket, the
// control and vision connections, and the MAVLink relay that plays the robot's internal network
// between them, deterministically.
#ifndef DB_SIM_LOCKSTEP_H
#define DB_SIM_LOCKSTEP_H

#include <cstdint>
#include <deque>
#include <functional>
#include <string>
#include <vector>

#include "hal_link.h"
#include "hal_sim_wire.h"

namespace db::sim {

struct ActResult {
	sim_wire_act act{};                   // the fixed part
	std::vector<std::string> console;     // lines the control stack wrote
	unsigned datagrams = 0;               // queued for the vision stack (sent at its next VSTEP)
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

	// The longest socket path open() takes (AF_UNIX's sun_path, less its NUL).
	static size_t max_socket_path();
	// Listen on socket_path (replacing a stale socket) and open the relay's UDP port.
	bool open(const std::string &socket_path, uint64_t seed, uint32_t vision_period_us, std::string &err);
	// The camera's frame ring, named to the vision stack in WELCOME (call before accept).
	void set_frame_ring(const std::string &name) { frame_ring_ = name; }
	// Called every kAcceptPollS or sooner while accept() waits: true to give up, with why (a
	// signal, a child that exited).
	using AcceptAbort = std::function<bool(std::string &why)>;
	// Wait for the clients wanted (HELLO/WELCOME) until timeout_s from now: one fixed deadline,
	// however many strangers connect.  Connections that have not said HELLO yet are waited on
	// together, so a silent one delays nobody; a HELLO for a role not asked for (or taken) is
	// refused.  false with err on timeout, on abort (err = its why) or a socket error.
	bool accept(bool control, bool vision, double timeout_s, const AcceptAbort &abort, std::string &err);
	bool has_control() const { return control_fd_ >= 0; }
	bool has_vision() const { return vision_fd_ >= 0; }

	// Send STEP (sensors at its time + queued datagrams) and wait for the control's ACT; the
	// datagrams it carries for the vision stack are queued for the next VSTEP.
	bool control_exchange(sim_wire_step &step, ActResult &out, std::string &err);
	// Send the datagrams queued for the vision stack (at most kMaxVisionDatagramsPerStep: the
	// receiver's socket buffer always has room for them, so none is lost unseen), then VSTEP at
	// t_us (naming a new frame, 0 = none, and the count sent), wait for VDONE, then take exactly
	// the datagrams it announces.
	bool vision_exchange(uint64_t t_us, uint64_t frame, VisionResult &out, std::string &err);
	// A cut link between the stacks (a fault): datagrams either way are dropped and counted, also
	// those queued before the cut, and the count handshake still runs, so a cut is as
	// deterministic as the link.
	void set_link_cut(bool cut) { link_cut_ = cut; }
	bool link_cut() const { return link_cut_; }
	// The vision process is gone (killed by a fault): forget its connection, go on without it.
	void drop_vision();
	// The vision mission is over (the stack gets no more VSTEPs): relay nothing more to it.
	void stop_vision_relay();
	uint64_t dropped_by_cut() const { return dropped_by_cut_; }
	// Datagrams for the vision stack dropped because more came between two VSTEPs than one VSTEP
	// may carry (the oldest go first, as on a congested link).
	uint64_t dropped_to_vision() const { return dropped_to_vision_; }
	// Tell every client the simulation is over.
	void end(int reason);

	uint16_t relay_port() const { return relay_port_; }
	// tunable: datagrams one VSTEP may announce; also the bound of the queue for the vision stack.
	// 64 small datagrams take well under the default 208 KiB receive buffer of a UDP socket.
	static constexpr size_t kMaxVisionDatagramsPerStep = 64;
	// tunable: how often accept() looks at its abort hook, s.
	static constexpr double kAcceptPollS = 0.1;
	uint64_t relayed_to_control() const { return relayed_to_control_; }
	// A datagram from a simulated station on the robot's network (a ground station), for the
	// control stack's next STEP.  Not subject to the vision link's cuts.
	void inject_to_control(const uint8_t *p, size_t n) { to_control_.emplace_back(p, p + n); }
	uint64_t relayed_to_vision() const { return relayed_to_vision_; }

private:
	bool recv_msg(int fd, double timeout_s, std::string &err);
	bool send_msg(int fd, const void *buf, size_t len, std::string &err);
	void take_hello(int fd, bool control, bool vision);
	void drop_queued_for_cut();

	std::string path_;
	int listen_fd_ = -1, control_fd_ = -1, vision_fd_ = -1, relay_fd_ = -1;
	uint16_t relay_port_ = 0, vision_udp_port_ = 0;
	uint64_t seed_ = 0;
	uint32_t vision_period_us_ = 0;
	std::string frame_ring_;
	bool link_cut_ = false;
	uint64_t dropped_by_cut_ = 0;
	bool vision_relay_ = true;
	uint64_t dropped_to_vision_ = 0;
	std::deque<std::vector<uint8_t>> to_control_;
	std::deque<std::vector<uint8_t>> to_vision_; // at most kMaxVisionDatagramsPerStep
	uint64_t relayed_to_control_ = 0, relayed_to_vision_ = 0;
	std::vector<uint8_t> buf_ = std::vector<uint8_t>(SIM_WIRE_MAX_MSG);
	long len_ = 0;
};

} // namespace db::sim
#endif
