// SPDX-License-Identifier: Apache-2.0
#include "lockstep_client.h"

#include <cerrno>
#include <cstring>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include "hal_sim_wire.h"

namespace db::vision {

LockstepClient::~LockstepClient()
{
	if (fd_ >= 0)
		close(fd_);
	if (ring_.base)
		db_frame_ring_close(&ring_);
}

bool LockstepClient::connect(const std::string &path, uint16_t udp_port, std::string &err)
{
	sockaddr_un sa{};
	sa.sun_family = AF_UNIX;
	if (path.size() >= sizeof sa.sun_path)
		return err = "socket path too long", false;
	std::strcpy(sa.sun_path, path.c_str());
	fd_ = socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
	if (fd_ < 0 || ::connect(fd_, (sockaddr *)&sa, sizeof sa)) {
		err = "cannot connect to the simulator at " + path + ": " + std::strerror(errno);
		return false;
	}
	sim_wire_hello h{};
	sim_wire_init(&h.h, SIM_WIRE_HELLO, sizeof h);
	h.role = SIM_WIRE_ROLE_VISION;
	h.pid = (uint32_t)getpid();
	h.udp_port = udp_port;
	sim_wire_welcome w;
	if (send(fd_, &h, sizeof h, MSG_NOSIGNAL) != sizeof h) {
		err = std::string("simulator handshake: ") + std::strerror(errno);
		return false;
	}
	long n;
	do
		n = recv(fd_, &w, sizeof w, 0);
	while (n < 0 && errno == EINTR);
	if (n < 0) {
		err = std::string("simulator handshake: recv: ") + std::strerror(errno);
		return false;
	}
	if (n == 0) {
		err = "simulator handshake: the simulator closed the connection (is this role expected? "
		      "divebuddy-sim --no-vision refuses a vision stack)";
		return false;
	}
	if (sim_wire_check(&w, n, SIM_WIRE_WELCOME, sizeof w)) {
		err = "simulator handshake: no valid WELCOME";
		return false;
	}
	relay_port_ = w.relay_port;
	period_us_ = w.vision_period_us;
	w.frame_ring[sizeof w.frame_ring - 1] = '\0';
	if (w.frame_ring[0]) {
		char e[DB_FRAME_RING_ERR_LEN];
		if (db_frame_ring_open(&ring_, w.frame_ring, e)) {
			err = std::string("camera: ") + e;
			return false;
		}
	}
	return true;
}

bool LockstepClient::next(uint64_t &time_us, uint32_t &datagrams, uint64_t &frame, std::string &err)
{
	uint8_t buf[SIM_WIRE_MAX_MSG];
	long n;
	do
		n = recv(fd_, buf, sizeof buf, 0);
	while (n < 0 && errno == EINTR);
	if (n < 0) {
		err = std::string("simulator connection: recv: ") + std::strerror(errno);
		return false;
	}
	if (n == 0 || (n >= (long)sizeof(sim_wire_header) &&
		       reinterpret_cast<sim_wire_header *>(buf)->type == SIM_WIRE_END)) {
		ended_ = true;
		return false;
	}
	if (sim_wire_check(buf, n, SIM_WIRE_VSTEP, sizeof(sim_wire_vstep))) {
		err = "simulator sent a malformed step";
		return false;
	}
	sim_wire_vstep v;
	std::memcpy(&v, buf, sizeof v);
	time_us = v.time_us;
	datagrams = v.datagrams_sent;
	frame = v.frame;
	return true;
}

const uint8_t *LockstepClient::frame(uint64_t frame, db_frame_info &info) const
{
	return ring_.base ? db_frame_ring_peek(&ring_, frame, &info) : nullptr;
}

bool LockstepClient::done(uint64_t time_us, uint32_t sent, bool finished, int exit_status, uint64_t seen,
			  uint64_t seen_checksum, std::string &err)
{
	sim_wire_vdone d{};
	sim_wire_init(&d.h, SIM_WIRE_VDONE, sizeof d);
	d.time_us = time_us;
	d.datagrams_sent = sent;
	d.finished = finished;
	d.exit_status = exit_status;
	d.frame = seen;
	d.frame_checksum = seen_checksum;
	if (send(fd_, &d, sizeof d, MSG_NOSIGNAL) != sizeof d) {
		err = std::string("simulator: ") + std::strerror(errno);
		return false;
	}
	return true;
}

} // namespace db::vision
