// SPDX-License-Identifier: Apache-2.0
//
// The vision stack's MAVLink link to the control stack: a UDP socket, db_mav framing and signing,
// what the telemetry says about the robot, and the commands a mission sends.
#ifndef DB_VISION_LINK_H
#define DB_VISION_LINK_H

#include <cstdint>
#include <string>

#include "db_mav.h"
#include "mission.h"

namespace db::vision {

// A control-stack STATUSTEXT "failsafe NAME: ACTION" (firmware/control.c announce_failsafes): true
// with the failsafe's name ("leak") and action ("surface"), which is one of failsafe_action_name's
// (warn, neutral, hover, surface, surface open-loop, stop all, kill).  Anything else is false:
// "failsafe leak cleared", and an operator line the vision stack sent that only looks like one
// ("failsafe leak: program stopped") and comes back mirrored as STATUSTEXT.
bool link_parse_failsafe(const std::string &text, std::string &name, std::string &action);

class Link {
public:
	Link() = default;
	~Link();
	Link(const Link &) = delete;
	Link &operator=(const Link &) = delete;

	// Bind 127.0.0.1 or INADDR_ANY:listen_port (0 = any free port) and set up signing (key NULL:
	// unsigned, development only).
	bool open(uint16_t listen_port, bool loopback_only, const uint8_t *key, bool allow_unsigned,
		  uint64_t unix_time_us, std::string &err);
	void set_target(uint32_t ipv4_host_order, uint16_t port);
	uint16_t port() const { return port_; }
	int fd() const { return fd_; }

	// Receive one datagram if one is waiting (or wait up to timeout_ms); false if none came.
	bool receive(int timeout_ms, uint64_t now_us);
	// Sends; each is one datagram.  Returns false if it could not be sent.
	bool send_heartbeat();
	bool send_arm(bool arm);
	// COMMAND_LONG DO_SET_MODE with the custom mode (DIVEBUDDY_MODE).
	bool send_mode(int mode);
	bool send_depth_target(double depth_m, uint64_t now_us);
	bool send_surge(double surge);
	// MANUAL_CONTROL with surge (x, fraction of full thrust, -1..1) and yaw rate (r, fraction of
	// the control stack's yaw_rate_max_rad_s, -1..1, positive = to the right); values beyond are
	// clamped.  The control stack zeroes both after [link] command_timeout_s without one.
	bool send_motion(double surge, double yaw_rate);
	// DIVEBUDDY_OPERATOR_TEXT to the control stack (kind: DIVEBUDDY_OPERATOR_KIND); text is cut at
	// 50 characters (the field is not NUL-terminated when full).
	bool send_operator_text(SayKind kind, const std::string &text);

	void tick(uint64_t now_us) { db_mav_tick(&mav_, now_us); }
	RobotView &robot() { return robot_; }
	const db_mav_stats &stats() const { return mav_.stats; }
	uint32_t sent() const { return sent_; }
	void reset_sent() { sent_ = 0; }

private:
	static void on_message(void *user, const mavlink_message_t *msg);
	bool send(const mavlink_message_t &msg);
	int fd_ = -1;
	uint16_t port_ = 0;
	uint32_t target_host_ = 0;
	uint16_t target_port_ = 0;
	db_mav mav_{};
	RobotView robot_{};
	uint32_t sent_ = 0;
};

} // namespace db::vision
#endif
