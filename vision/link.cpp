// SPDX-License-Identifier: Apache-2.0
#include "link.h"

#include <algorithm>
#include <arpa/inet.h>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

namespace db::vision {

static_assert((int)SayKind::Info == DIVEBUDDY_OPERATOR_INFO && (int)SayKind::Token == DIVEBUDDY_OPERATOR_TOKEN &&
		      (int)SayKind::Program == DIVEBUDDY_OPERATOR_PROGRAM &&
		      (int)SayKind::Prompt == DIVEBUDDY_OPERATOR_PROMPT && (int)SayKind::Clear == DIVEBUDDY_OPERATOR_CLEAR,
	      "SayKind = DIVEBUDDY_OPERATOR_KIND");
static_assert(kSayTextMax == MAVLINK_MSG_DIVEBUDDY_OPERATOR_TEXT_FIELD_TEXT_LEN, "say text = the field");

Link::~Link()
{
	if (fd_ >= 0)
		close(fd_);
}

bool Link::open(uint16_t listen_port, bool loopback_only, const uint8_t *key, bool allow_unsigned,
		uint64_t unix_time_us, std::string &err)
{
	if (db_mav_init(&mav_, DB_MAV_SYSID, DB_MAV_COMPID_VISION, 1, key, allow_unsigned, unix_time_us)) {
		err = "MAVLink: no signing key and unsigned not allowed";
		return false;
	}
	fd_ = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
	sockaddr_in in{};
	in.sin_family = AF_INET;
	in.sin_addr.s_addr = htonl(loopback_only ? INADDR_LOOPBACK : INADDR_ANY);
	in.sin_port = htons(listen_port);
	socklen_t len = sizeof in;
	if (fd_ < 0 || bind(fd_, (sockaddr *)&in, sizeof in) || getsockname(fd_, (sockaddr *)&in, &len)) {
		err = std::string("UDP port ") + std::to_string(listen_port) + ": " + std::strerror(errno);
		return false;
	}
	port_ = ntohs(in.sin_port);
	return true;
}

void Link::set_target(uint32_t host, uint16_t port)
{
	target_host_ = host;
	target_port_ = port;
}

bool link_parse_failsafe(const std::string &text, std::string &name, std::string &action)
{
	static const char kPrefix[] = "failsafe ";
	static const char *const kActions[] = {"warn", "neutral", "hover", "surface", "surface open-loop",
					       "stop all", "kill"};
	const size_t pre = sizeof kPrefix - 1;
	if (text.compare(0, pre, kPrefix) != 0)
		return false;
	const size_t colon = text.find(": ", pre);
	if (colon == std::string::npos || colon == pre)
		return false;
	// The failsafe table's names: lower case, digits and '_' (failsafe_table in failsafe.c).
	for (size_t i = pre; i < colon; i++) {
		const char ch = text[i];
		if (!((ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9') || ch == '_'))
			return false;
	}
	const std::string act = text.substr(colon + 2);
	for (const char *a : kActions)
		if (act == a) {
			name = text.substr(pre, colon - pre);
			action = act;
			return true;
		}
	return false;
}

void Link::on_message(void *user, const mavlink_message_t *msg)
{
	auto *self = static_cast<Link *>(user);
	if (msg->compid != DB_MAV_COMPID_CONTROL)
		return;
	RobotView &r = self->robot_;
	switch (msg->msgid) {
	case MAVLINK_MSG_ID_HEARTBEAT:
		r.heard = true;
		r.armed = mavlink_msg_heartbeat_get_base_mode(msg) & MAV_MODE_FLAG_SAFETY_ARMED;
		r.mode = (int)mavlink_msg_heartbeat_get_custom_mode(msg);
		r.heartbeats++;
		break;
	case MAVLINK_MSG_ID_VFR_HUD: {
		mavlink_vfr_hud_t hud;
		mavlink_msg_vfr_hud_decode(msg, &hud);
		// ArduSub convention: alt = -depth.  A reading that is not finite or not a depth a robot
		// can be at (above 5 m in the air, below 1000 m) is not one: the last good one stays.
		if (std::isfinite(hud.alt) && -hud.alt > -5 && -hud.alt < 1000) {
			r.have_depth = true;
			r.depth_m = -hud.alt;
		}
		r.have_heading = true;
		r.heading_deg = hud.heading;
		break;
	}
	case MAVLINK_MSG_ID_COMMAND_ACK:
		if (mavlink_msg_command_ack_get_command(msg) == MAV_CMD_COMPONENT_ARM_DISARM) {
			r.arm_ack = mavlink_msg_command_ack_get_result(msg);
			r.arm_acks++;
		}
		break;
	case MAVLINK_MSG_ID_GPS_RAW_INT: {
		mavlink_gps_raw_int_t g;
		mavlink_msg_gps_raw_int_decode(msg, &g);
		r.gps_seq++;
		r.gps_fix_type = g.fix_type;
		if (g.fix_type >= GPS_FIX_TYPE_2D_FIX) {
			r.lat_deg = g.lat * 1e-7;
			r.lon_deg = g.lon * 1e-7;
			r.gps_alt_m = g.alt * 1e-3;
		}
		break;
	}
	case MAVLINK_MSG_ID_STATUSTEXT: {
		mavlink_statustext_t st;
		mavlink_msg_statustext_decode(msg, &st); // text is not NUL-terminated when full
		r.statustext.assign(st.text, strnlen(st.text, sizeof st.text));
		r.statustext_severity = st.severity;
		r.statustext_seq++;
		std::string name, action;
		if (link_parse_failsafe(r.statustext, name, action)) {
			r.failsafe_name = name;
			r.failsafe_action = action;
			r.failsafe_seq++;
			auto &act = r.failsafes_active;
			const bool holds = action != "warn" && action != "neutral";
			if (holds && std::find(act.begin(), act.end(), name) == act.end() && act.size() < 32)
				act.push_back(name);
		} else if (r.statustext.rfind("failsafe ", 0) == 0 && r.statustext.size() > 17 &&
			   r.statustext.compare(r.statustext.size() - 8, 8, " cleared") == 0) {
			const std::string name = r.statustext.substr(9, r.statustext.size() - 17);
			auto &act = r.failsafes_active;
			act.erase(std::remove(act.begin(), act.end(), name), act.end());
		}
		break;
	}
	default:
		break;
	}
}

bool Link::receive(int timeout_ms, uint64_t now_us)
{
	pollfd p{fd_, POLLIN, 0};
	if (poll(&p, 1, timeout_ms) <= 0)
		return false;
	uint8_t buf[2048];
	ssize_t n = recv(fd_, buf, sizeof buf, 0);
	if (n <= 0)
		return false;
	db_mav_parse(&mav_, buf, (size_t)n, now_us, on_message, this);
	return true;
}

bool Link::send(const mavlink_message_t &msg)
{
	uint8_t buf[MAVLINK_MAX_PACKET_LEN];
	uint16_t len = db_mav_serialize(&mav_, &msg, buf);
	sockaddr_in to{};
	to.sin_family = AF_INET;
	to.sin_addr.s_addr = htonl(target_host_);
	to.sin_port = htons(target_port_);
	if (sendto(fd_, buf, len, 0, (sockaddr *)&to, sizeof to) != len)
		return false;
	sent_++;
	return true;
}

bool Link::send_heartbeat()
{
	mavlink_message_t msg;
	mavlink_msg_heartbeat_pack_status(mav_.sysid, mav_.compid, db_mav_tx(&mav_), &msg,
					  MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID, 0, 0, MAV_STATE_ACTIVE);
	return send(msg);
}

bool Link::send_arm(bool arm)
{
	mavlink_message_t msg;
	mavlink_msg_command_long_pack_status(mav_.sysid, mav_.compid, db_mav_tx(&mav_), &msg, DB_MAV_SYSID,
					     DB_MAV_COMPID_CONTROL, MAV_CMD_COMPONENT_ARM_DISARM, 0,
					     arm ? 1.0f : 0.0f, 0, 0, 0, 0, 0, 0);
	return send(msg);
}

bool Link::send_mode(int mode)
{
	mavlink_message_t msg;
	mavlink_msg_command_long_pack_status(mav_.sysid, mav_.compid, db_mav_tx(&mav_), &msg, DB_MAV_SYSID,
					     DB_MAV_COMPID_CONTROL, MAV_CMD_DO_SET_MODE, 0,
					     (float)MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, (float)mode, 0, 0, 0, 0, 0);
	return send(msg);
}

bool Link::send_depth_target(double depth_m, uint64_t now_us)
{
	// Depth only: every other field of the setpoint is marked ignored.
	const uint16_t mask = POSITION_TARGET_TYPEMASK_X_IGNORE | POSITION_TARGET_TYPEMASK_Y_IGNORE |
			      POSITION_TARGET_TYPEMASK_VX_IGNORE | POSITION_TARGET_TYPEMASK_VY_IGNORE |
			      POSITION_TARGET_TYPEMASK_VZ_IGNORE | POSITION_TARGET_TYPEMASK_AX_IGNORE |
			      POSITION_TARGET_TYPEMASK_AY_IGNORE | POSITION_TARGET_TYPEMASK_AZ_IGNORE |
			      POSITION_TARGET_TYPEMASK_YAW_IGNORE | POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE;
	mavlink_message_t msg;
	mavlink_msg_set_position_target_local_ned_pack_status(
		mav_.sysid, mav_.compid, db_mav_tx(&mav_), &msg, (uint32_t)(now_us / 1000), DB_MAV_SYSID,
		DB_MAV_COMPID_CONTROL, MAV_FRAME_LOCAL_NED, mask, 0, 0, (float)depth_m, 0, 0, 0, 0, 0, 0, 0, 0);
	return send(msg);
}

bool Link::send_surge(double surge)
{
	mavlink_message_t msg;
	// MANUAL_CONTROL: x is surge in [-1000, 1000]; z 500 is ArduSub's neutral heave.
	mavlink_manual_control_t mc{};
	mc.target = DB_MAV_SYSID;
	mc.x = (int16_t)std::lround(surge * 1000);
	mc.z = 500;
	mavlink_msg_manual_control_encode_status(mav_.sysid, mav_.compid, db_mav_tx(&mav_), &msg, &mc);
	return send(msg);
}

bool Link::send_motion(double surge, double yaw_rate)
{
	// NaN would be undefined in lround: it counts as no motion.
	auto scaled = [](double v) {
		return (int16_t)(std::isfinite(v) ? std::lround(std::clamp(v, -1.0, 1.0) * 1000) : 0);
	};
	mavlink_message_t msg;
	mavlink_manual_control_t mc{};
	mc.target = DB_MAV_SYSID;
	mc.x = scaled(surge);
	mc.r = scaled(yaw_rate);
	mc.z = 500; // ArduSub's neutral heave, as send_surge
	mavlink_msg_manual_control_encode_status(mav_.sysid, mav_.compid, db_mav_tx(&mav_), &msg, &mc);
	return send(msg);
}

bool Link::send_operator_text(SayKind kind, const std::string &text)
{
	// The generated packer copies the whole field: give it all 50 bytes.
	char t[MAVLINK_MSG_DIVEBUDDY_OPERATOR_TEXT_FIELD_TEXT_LEN] = {0};
	std::memcpy(t, text.data(), std::min(text.size(), sizeof t));
	mavlink_message_t msg;
	mavlink_msg_divebuddy_operator_text_pack_status(mav_.sysid, mav_.compid, db_mav_tx(&mav_), &msg, DB_MAV_SYSID,
							DB_MAV_COMPID_CONTROL, (uint8_t)kind, t);
	return send(msg);
}

} // namespace db::vision
