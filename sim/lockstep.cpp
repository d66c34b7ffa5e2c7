// SPDX-License-Identifier: Apache-2.0
#include "lockstep.h"

#include <arpa/inet.h>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

namespace db::sim {

namespace {
// tunable: how long a client may take to answer one step before the run is declared broken.
constexpr double kStepTimeoutS = 10.0;
// tunable: datagrams handed to the control stack per tick (the rest wait: a bounded link).
constexpr size_t kMaxDatagramsPerStep = 16;

// tunable: connections that have not said HELLO yet, waited on at once (the oldest goes first).
constexpr size_t kMaxPendingHellos = 8;

std::string sys_err(const char *what)
{
	return std::string(what) + ": " + std::strerror(errno);
}

double mono_s()
{
	timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}
} // namespace

Lockstep::~Lockstep()
{
	for (int fd : {control_fd_, vision_fd_, listen_fd_, relay_fd_})
		if (fd >= 0)
			close(fd);
	if (!path_.empty())
		unlink(path_.c_str());
}

size_t Lockstep::max_socket_path() { return sizeof(sockaddr_un::sun_path) - 1; }

bool Lockstep::open(const std::string &socket_path, uint64_t seed, uint32_t vision_period_us,
		    std::string &err)
{
	seed_ = seed;
	vision_period_us_ = vision_period_us;
	sockaddr_un sa{};
	sa.sun_family = AF_UNIX;
	if (socket_path.size() >= sizeof sa.sun_path) {
		err = "socket path too long (at most " + std::to_string(max_socket_path()) + " characters): " + socket_path;
		return false;
	}
	std::strcpy(sa.sun_path, socket_path.c_str());
	listen_fd_ = socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
	if (listen_fd_ < 0)
		return err = sys_err("socket"), false;
	unlink(socket_path.c_str());
	if (bind(listen_fd_, (sockaddr *)&sa, sizeof sa) || listen(listen_fd_, 4)) {
		err = sys_err(("bind " + socket_path).c_str());
		return false;
	}
	path_ = socket_path;

	relay_fd_ = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
	sockaddr_in in{};
	in.sin_family = AF_INET;
	in.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
	socklen_t len = sizeof in;
	if (relay_fd_ < 0 || bind(relay_fd_, (sockaddr *)&in, sizeof in) ||
	    getsockname(relay_fd_, (sockaddr *)&in, &len))
		return err = sys_err("relay socket"), false;
	relay_port_ = ntohs(in.sin_port);
	return true;
}

bool Lockstep::recv_msg(int fd, double timeout_s, std::string &err)
{
	pollfd p{fd, POLLIN, 0};
	for (;;) {
		int r = poll(&p, 1, (int)(timeout_s * 1000));
		if (r < 0 && errno == EINTR)
			continue;
		if (r == 0) {
			err = "client did not answer within " + std::to_string(timeout_s) + " s";
			return false;
		}
		break;
	}
	len_ = recv(fd, buf_.data(), buf_.size(), 0);
	if (len_ <= 0) {
		err = len_ == 0 ? "client closed the connection" : sys_err("recv");
		return false;
	}
	return true;
}

bool Lockstep::send_msg(int fd, const void *buf, size_t len, std::string &err)
{
	if (send(fd, buf, len, MSG_NOSIGNAL) != (ssize_t)len)
		return err = sys_err("send to client"), false;
	return true;
}

// A connection said something: its HELLO, for a role asked for and free, gets a WELCOME and the
// role; anything else is refused (closed).
void Lockstep::take_hello(int fd, bool control, bool vision)
{
	len_ = recv(fd, buf_.data(), buf_.size(), MSG_DONTWAIT);
	if (len_ <= 0 || sim_wire_check(buf_.data(), len_, SIM_WIRE_HELLO, sizeof(sim_wire_hello))) {
		close(fd); // a stranger or a broken client
		return;
	}
	sim_wire_hello hello;
	std::memcpy(&hello, buf_.data(), sizeof hello);
	int *slot = hello.role == SIM_WIRE_ROLE_CONTROL && control  ? &control_fd_
		    : hello.role == SIM_WIRE_ROLE_VISION && vision ? &vision_fd_
								    : nullptr;
	if (!slot || *slot >= 0) {
		close(fd); // a role not asked for (--no-vision), or taken already
		return;
	}
	sim_wire_welcome w{};
	sim_wire_init(&w.h, SIM_WIRE_WELCOME, sizeof w);
	w.seed = seed_;
	w.tick_us = SIM_WIRE_TICK_US;
	w.vision_period_us = vision_period_us_;
	w.relay_port = relay_port_;
	std::snprintf(w.frame_ring, sizeof w.frame_ring, "%s", frame_ring_.c_str());
	std::string ignored;
	if (!send_msg(fd, &w, sizeof w, ignored)) {
		close(fd);
		return;
	}
	*slot = fd;
	if (hello.role == SIM_WIRE_ROLE_VISION)
		vision_udp_port_ = hello.udp_port;
}

bool Lockstep::accept(bool control, bool vision, double timeout_s, const AcceptAbort &abort, std::string &err)
{
	const double deadline = mono_s() + timeout_s;
	std::vector<int> pending; // connected, no HELLO yet
	auto give_up = [&](const std::string &why) {
		for (int fd : pending)
			close(fd);
		err = why;
		return false;
	};
	while ((control && control_fd_ < 0) || (vision && vision_fd_ < 0)) {
		std::string why;
		if (abort && abort(why))
			return give_up(why);
		const double left_s = deadline - mono_s();
		if (left_s <= 0)
			return give_up(std::string("no ") + (control && control_fd_ < 0 ? "control stack" : "vision stack") +
				       " connected within " + std::to_string((int)std::lround(timeout_s)) + " s");
		std::vector<pollfd> p{{listen_fd_, POLLIN, 0}};
		for (int fd : pending)
			p.push_back({fd, POLLIN, 0});
		const int r = poll(p.data(), p.size(), (int)std::ceil(std::min(left_s, kAcceptPollS) * 1000));
		if (r < 0 && errno != EINTR)
			return give_up(sys_err("poll"));
		if (r <= 0)
			continue; // a signal or a slice gone: look at abort and the deadline again
		for (size_t i = p.size(); i-- > 1;)
			if (p[i].revents) {
				const int fd = pending[i - 1];
				pending.erase(pending.begin() + (long)(i - 1));
				take_hello(fd, control, vision);
			}
		if (p[0].revents & POLLIN) {
			const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
			if (fd >= 0) {
				if (pending.size() == kMaxPendingHellos) {
					close(pending.front());
					pending.erase(pending.begin());
				}
				pending.push_back(fd);
			}
		}
	}
	for (int fd : pending)
		close(fd);
	return true;
}

void Lockstep::drop_queued_for_cut()
{
	dropped_by_cut_ += to_control_.size() + to_vision_.size();
	to_control_.clear();
	to_vision_.clear();
}

bool Lockstep::control_exchange(sim_wire_step &step, ActResult &out, std::string &err)
{
	// A cut passes nothing, also what was on its way when it came.
	if (link_cut_)
		drop_queued_for_cut();
	// STEP: the fixed part, then the datagrams that reached the robot.
	size_t off = sizeof step;
	uint32_t records = 0;
	while (!to_control_.empty() && records < kMaxDatagramsPerStep) {
		const auto &d = to_control_.front();
		sim_wire_record_header rh{SIM_WIRE_REC_DATAGRAM, (uint16_t)d.size()};
		if (off + sizeof rh + d.size() > buf_.size())
			break;
		std::memcpy(buf_.data() + off, &rh, sizeof rh);
		std::memcpy(buf_.data() + off + sizeof rh, d.data(), d.size());
		off += sizeof rh + d.size();
		records++;
		relayed_to_control_++;
		to_control_.pop_front();
	}
	step.records = records;
	sim_wire_init(&step.h, SIM_WIRE_STEP, (uint32_t)off);
	std::memcpy(buf_.data(), &step, sizeof step);
	if (!send_msg(control_fd_, buf_.data(), off, err) || !recv_msg(control_fd_, kStepTimeoutS, err))
		return err = "control stack: " + err, false;
	if (sim_wire_check(buf_.data(), len_, SIM_WIRE_ACT, sizeof(sim_wire_act)))
		return err = "control stack: malformed ACT message", false;
	std::memcpy(&out.act, buf_.data(), sizeof out.act);
	out.console.clear();
	out.datagrams = 0;
	off = sizeof out.act;
	const bool to_vision = vision_fd_ >= 0 && vision_relay_;
	for (uint32_t i = 0; i < out.act.records; i++) {
		sim_wire_record_header rh;
		if (off + sizeof rh > (size_t)len_)
			return err = "control stack: truncated ACT record", false;
		std::memcpy(&rh, buf_.data() + off, sizeof rh);
		off += sizeof rh;
		if (off + rh.length > (size_t)len_)
			return err = "control stack: truncated ACT record", false;
		const uint8_t *p = buf_.data() + off;
		if (rh.kind == SIM_WIRE_REC_CONSOLE) {
			out.console.emplace_back((const char *)p, rh.length);
		} else if (rh.kind == SIM_WIRE_REC_DATAGRAM && to_vision && link_cut_) {
			dropped_by_cut_++;
		} else if (rh.kind == SIM_WIRE_REC_DATAGRAM && to_vision) {
			// Held until the next VSTEP: sent then, the receiver's buffer is known to be empty
			// (the vision stack read all the last one announced), so none is lost unseen.
			if (to_vision_.size() == kMaxVisionDatagramsPerStep) {
				to_vision_.pop_front();
				dropped_to_vision_++;
			}
			to_vision_.emplace_back(p, p + rh.length);
			out.datagrams++;
		}
		off += rh.length;
	}
	return true;
}

void Lockstep::drop_vision()
{
	if (vision_fd_ >= 0)
		close(vision_fd_);
	vision_fd_ = -1;
	to_vision_.clear();
	// Datagrams it sent and the relay has not read yet would otherwise arrive out of the count.
	uint8_t dg[HAL_LINK_MTU];
	while (recv(relay_fd_, dg, sizeof dg, MSG_DONTWAIT) > 0)
		;
}

void Lockstep::stop_vision_relay()
{
	vision_relay_ = false;
	to_vision_.clear();
}

bool Lockstep::vision_exchange(uint64_t t_us, uint64_t frame, VisionResult &out, std::string &err)
{
	if (link_cut_)
		drop_queued_for_cut();
	sockaddr_in to{};
	to.sin_family = AF_INET;
	to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
	to.sin_port = htons(vision_udp_port_);
	uint32_t sent = 0;
	for (; !to_vision_.empty() && sent < kMaxVisionDatagramsPerStep; to_vision_.pop_front()) {
		const auto &d = to_vision_.front();
		// Loopback UDP to a bound socket with room: sendto queues it in the receiver or fails.
		if (sendto(relay_fd_, d.data(), d.size(), 0, (sockaddr *)&to, sizeof to) == (ssize_t)d.size()) {
			sent++;
			relayed_to_vision_++;
		} else {
			dropped_to_vision_++;
		}
	}
	sim_wire_vstep v{};
	sim_wire_init(&v.h, SIM_WIRE_VSTEP, sizeof v);
	v.time_us = t_us;
	v.frame = frame;
	v.frame_t_us = frame ? t_us : 0;
	v.datagrams_sent = sent;
	if (!send_msg(vision_fd_, &v, sizeof v, err) || !recv_msg(vision_fd_, kStepTimeoutS, err))
		return err = "vision stack: " + err, false;
	if (sim_wire_check(buf_.data(), len_, SIM_WIRE_VDONE, sizeof(sim_wire_vdone)))
		return err = "vision stack: malformed VDONE message", false;
	sim_wire_vdone d;
	std::memcpy(&d, buf_.data(), sizeof d);
	// Take exactly the datagrams the vision stack says it sent: then their arrival at the
	// control stack does not depend on how the OS scheduled the two processes.
	for (uint32_t i = 0; i < d.datagrams_sent; i++) {
		pollfd p{relay_fd_, POLLIN, 0};
		if (poll(&p, 1, (int)(kStepTimeoutS * 1000)) <= 0)
			return err = "vision stack: announced datagrams did not arrive", false;
		uint8_t dg[HAL_LINK_MTU];
		ssize_t n = recv(relay_fd_, dg, sizeof dg, 0);
		if (n > 0 && link_cut_)
			dropped_by_cut_++;
		else if (n > 0)
			to_control_.emplace_back(dg, dg + n);
	}
	out.finished = d.finished != 0;
	out.exit_status = d.exit_status;
	out.frame = d.frame;
	out.frame_checksum = d.frame_checksum;
	return true;
}

void Lockstep::end(int reason)
{
	sim_wire_end e{};
	sim_wire_init(&e.h, SIM_WIRE_END, sizeof e);
	e.reason = reason;
	std::string ignored;
	for (int fd : {control_fd_, vision_fd_})
		if (fd >= 0)
			send_msg(fd, &e, sizeof e, ignored);
}

} // namespace db::sim
