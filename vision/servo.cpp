// SPDX-License-Identifier: Apache-2.0
//
// The visual servo (vision/servo.h, docs/servo.md).
#include "servo.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace db::vision {

const char *to_string(ServoState s)
{
	switch (s) {
	case ServoState::Idle: return "idle";
	case ServoState::Tracking: return "tracking";
	case ServoState::Holding: return "holding";
	case ServoState::Searching: return "searching";
	case ServoState::GaveUp: return "gave up";
	}
	return "?";
}

namespace {

// Errors inside the band count as zero; outside, the band is taken off (no step at its edge).
double dead_band(double e, double band)
{
	if (std::fabs(e) <= band)
		return 0;
	return e > 0 ? e - band : e + band;
}

// One step of a first-order low-pass with time constant tau over dt.
double low_pass(double y, double x, double dt, double tau)
{
	if (tau <= 0 || dt <= 0)
		return dt <= 0 && tau > 0 ? y : x;
	return y + dt / (tau + dt) * (x - y);
}

} // namespace

// error: what the output should drive to zero, + = push the output +; meas: the measured
// quantity whose rate of change is the error's (derivative on measurement).
double Servo::Axis::update(const PidParams &p, double error, double meas, double dt, double lo, double hi)
{
	const double e = dead_band(error, p.dead_band);
	const double rate = have_last && dt > 0 ? (meas - last_meas) / dt : 0;
	last_meas = meas;
	have_last = true;
	const double pd = p.kp * e + p.kd * rate;
	if (dt > 0 && p.ki != 0) {
		const double next = std::clamp(integral + p.ki * e * dt, -p.i_max, p.i_max);
		// Anti-windup: no integrating further into a saturated output.
		const double u = pd + next;
		const bool wind_up = (u > hi && e > 0) || (u < lo && e < 0);
		if (!wind_up)
			integral = next;
	}
	out = std::clamp(pd + integral, lo, hi);
	return out;
}

Servo::Servo(const ServoParams &p) : p_(p) {}

void Servo::start(double t_s)
{
	yaw_.clear();
	depth_.clear();
	range_.clear();
	have_meas_ = have_size_ = told_lost_ = false;
	reports_.clear();
	fx_ = fy_ = fs_ = 0;
	out_ = ServoOutput{};
	state_ = ServoState::Tracking;
	out_.state = state_;
	last_meas_t_ = last_seen_t_ = lost_since_ = t_s;
}

void Servo::stop()
{
	state_ = ServoState::Idle;
	out_ = ServoOutput{};
}

void Servo::enter(ServoState s, double t_s)
{
	(void)t_s;
	if (s == state_)
		return;
	const ServoState was = state_;
	state_ = s;
	switch (s) {
	case ServoState::Tracking:
		if (told_lost_)
			reports_.push_back("FOLLOW: diver in view again");
		told_lost_ = false;
		break;
	case ServoState::Holding: // the first hold is told once it lasts (step())
		if (was == ServoState::Searching)
			reports_.push_back("FOLLOW: search over, holding");
		break;
	case ServoState::Searching:
		// Whatever the integrals learned belongs to a diver who is not where they were.
		yaw_.clear();
		depth_.clear();
		range_.clear();
		if (!told_lost_)
			reports_.push_back("FOLLOW: diver lost, holding");
		told_lost_ = true;
		reports_.push_back(fx_ < 0 ? "FOLLOW: searching left" : "FOLLOW: searching right");
		break;
	case ServoState::GaveUp: // the executive says it (follow_lost_s); nothing twice on the OLED
	case ServoState::Idle: break;
	}
}

void Servo::measure(const ServoMeasurement &m, double t_s)
{
	if (state_ == ServoState::Idle)
		return;
	const double dt = have_meas_ ? std::min(std::max(0.0, t_s - last_meas_t_), p_.stale_s) : 0;
	const bool usable = m.found && m.width > 0 && m.height > 0 && std::isfinite(m.x_px) && std::isfinite(m.y_px);
	if (!usable) {
		if (state_ == ServoState::Tracking) {
			lost_since_ = t_s;
			enter(ServoState::Holding, t_s);
			out_ = ServoOutput{};
		}
		last_meas_t_ = t_s;
		return;
	}
	// Offsets from the optical centre as fractions of the half-size, + = right / below.
	const double ex = (m.x_px - (m.width - 1) / 2.0) / (m.width / 2.0);
	const double ey = (m.y_px - (m.height - 1) / 2.0) / (m.height / 2.0);
	const bool sized = m.size_px > 0 && std::isfinite(m.size_px);
	const double s = sized ? m.size_px / m.height : 0;
	const bool fresh = !have_meas_ || state_ == ServoState::Searching || state_ == ServoState::GaveUp;
	if (fresh) {
		fx_ = ex, fy_ = ey, fs_ = s;
	} else {
		fx_ = low_pass(fx_, ex, dt, p_.x_tau_s);
		fy_ = low_pass(fy_, ey, dt, p_.y_tau_s);
		fs_ = sized && have_size_ ? low_pass(fs_, s, dt, p_.size_tau_s) : s;
	}
	have_size_ = sized;
	have_meas_ = true;
	enter(ServoState::Tracking, t_s);
	const double pid_dt = fresh ? 0 : dt;
	ServoOutput o;
	o.state = ServoState::Tracking;
	o.yaw_rate = yaw_.update(p_.yaw, fx_, fx_, pid_dt, -p_.yaw.out_max, p_.yaw.out_max);
	o.depth_rate_m_s = depth_.update(p_.depth, fy_, fy_, pid_dt, -p_.depth.out_max, p_.depth.out_max);
	// Turn first: a target off to the side gets less surge, none at turn_cut; turn_cut_power > 1
	// keeps more of it while the target is only a little off-centre (the diver's own turns).
	const double off = p_.turn_cut > 0 ? std::min(1.0, std::fabs(fx_) / p_.turn_cut) : 0.0;
	const double cut = std::clamp(1 - std::pow(off, std::max(p_.turn_cut_power, 1e-3)), 0.0, 1.0);
	if (sized && p_.desired_size > 0) {
		const double er = (p_.desired_size - fs_) / p_.desired_size;
		double u = range_.update(p_.range, er, -fs_ / p_.desired_size, pid_dt, p_.min_surge, p_.range.out_max);
		// Feed-forward: a target smaller than desired (past the dead band) gets at least far_surge.
		if (p_.far_surge > 0 && er > p_.range.dead_band)
			u = std::max(u, std::min(p_.far_surge, p_.range.out_max));
		o.surge = cut * u;
	} else {
		range_.clear();
		o.surge = cut * p_.cruise_surge;
	}
	out_ = o;
	last_meas_t_ = last_seen_t_ = t_s;
}

ServoOutput Servo::step(double t_s)
{
	if (state_ == ServoState::Idle)
		return ServoOutput{};
	if (state_ == ServoState::Tracking && t_s - last_meas_t_ > p_.stale_s) {
		lost_since_ = last_seen_t_;
		enter(ServoState::Holding, t_s);
	}
	if (state_ != ServoState::Tracking) {
		const double lost = t_s - lost_since_;
		ServoState s = ServoState::Holding;
		if (lost >= p_.give_up_s)
			s = ServoState::GaveUp;
		else if (lost >= p_.hold_s && lost < p_.hold_s + p_.search_s)
			s = ServoState::Searching;
		else if (lost >= p_.hold_s + p_.search_s)
			s = ServoState::Holding;
		// Never back from a search to the first hold, nor from giving up.
		if (!(state_ == ServoState::GaveUp) && !(state_ == ServoState::Searching && s == ServoState::Holding && lost < p_.hold_s))
			enter(s, t_s);
		if (state_ == ServoState::Holding && !told_lost_ && lost >= p_.report_lost_s) {
			reports_.push_back("FOLLOW: diver lost, holding");
			told_lost_ = true;
		}
		out_ = ServoOutput{};
		out_.state = state_;
		if (state_ == ServoState::Searching)
			out_.yaw_rate = (fx_ < 0 ? -1 : 1) * std::min(std::fabs(p_.search_yaw), 1.0);
	}
	return out_;
}

bool Servo::take_report(std::string &line)
{
	if (reports_.empty())
		return false;
	line = reports_.front();
	reports_.erase(reports_.begin());
	return true;
}

} // namespace db::vision
