// SPDX-License-Identifier: Apache-2.0
//
// The vision stack's side of the simulator's lockstep (hal_sim_wire.h): simulated time comes in
// VSTEPs, and every datagram crossing between the stacks is counted, so runs are deterministic.
#ifndef DB_VISION_LOCKSTEP_CLIENT_H
#define DB_VISION_LOCKSTEP_CLIENT_H

#include <cstdint>
#include <string>

#include "db_frame_ring.h"

namespace db::vision {

class LockstepClient {
public:
	~LockstepClient();
	// Connect, say HELLO with our UDP port, read WELCOME.
	bool connect(const std::string &path, uint16_t udp_port, std::string &err);
	// Wait for the next VSTEP.  false with ended() when the simulation is over.  frame: a new
	// camera frame (see frame()), 0 = none this step.
	bool next(uint64_t &time_us, uint32_t &datagrams, uint64_t &frame, std::string &err);
	// The pixels of frame in the simulator's ring (BGR24, info says the size), stable until
	// done(); nullptr if there is no camera or the frame is not there.
	const uint8_t *frame(uint64_t frame, db_frame_info &info) const;
	bool has_camera() const { return ring_.base != nullptr; }
	// Answer the VSTEP at time_us; seen/seen_checksum: the frame looked at and its checksum as
	// read (0, 0: none), which the simulator checks against what it rendered.
	bool done(uint64_t time_us, uint32_t sent, bool finished, int exit_status, uint64_t seen,
		  uint64_t seen_checksum, std::string &err);
	bool ended() const { return ended_; }
	uint16_t relay_port() const { return relay_port_; }
	uint32_t period_us() const { return period_us_; }

private:
	int fd_ = -1;
	bool ended_ = false;
	uint16_t relay_port_ = 0;
	uint32_t period_us_ = 0;
	db_frame_ring ring_ DB_FRAME_RING_CLOSED;
};

} // namespace db::vision
#endif
