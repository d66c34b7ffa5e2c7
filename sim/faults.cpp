// SPDX-License-Identifier: Apache-2.0
#include "faults.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <utility>

#include "sensors.h"

namespace db::sim {

namespace {

struct KindInfo {
	FaultKind kind;
	const char *name;
	bool leg;          // needs leg=
	bool value;        // accepts value=
	double dflt;
};

const KindInfo kinds[kFaultKinds] = {
	{FaultKind::DriveDead, "drive_dead", true, false, 0},
	{FaultKind::DriveStuck, "drive_stuck", true, false, 0},
	{FaultKind::DriveOverheat, "drive_overheat", true, true, 30},
	{FaultKind::EncoderGlitch, "encoder_glitch", true, true, 0},
	{FaultKind::ImuFrozen, "imu_frozen", false, true, 0},
	{FaultKind::ImuNan, "imu_nan", false, false, 0},
	{FaultKind::ImuGarbage, "imu_garbage", false, true, 0},
	{FaultKind::PressureStuck, "pressure_stuck", false, true, 0},
	{FaultKind::PressureOutOfRange, "pressure_out_of_range", false, true, 4e6},
	{FaultKind::Leak, "leak", false, false, 0},
	{FaultKind::BatterySag, "battery_sag", false, true, 0.25},
	{FaultKind::LinkCut, "link_cut", false, false, 0},
	{FaultKind::VisionKill, "vision_kill", false, false, 0},
	{FaultKind::KillSwitch, "kill_switch", false, false, 0},
	{FaultKind::Capsize, "capsize", false, true, 20},
	{FaultKind::ControlStall, "control_stall", false, true, 5},
	{FaultKind::HullOverheat, "hull_overheat", false, true, 200},
	{FaultKind::HullPressure, "hull_pressure", false, true, 500},
};

const KindInfo &info(FaultKind k) { return kinds[static_cast<unsigned>(k)]; }

std::string kind_list()
{
	std::string s;
	for (const KindInfo &k : kinds)
		s += (s.empty() ? "" : " ") + std::string(k.name);
	return s;
}

bool parse_number(const std::string &text, double &out)
{
	if (text.empty())
		return false;
	char *end;
	errno = 0;
	out = std::strtod(text.c_str(), &end);
	return *end == '\0' && errno == 0 && std::isfinite(out);
}

// Bounds on what a line may say: the longest run a scenario allows ([scenario] max_time_s), and
// for each value a range wide enough for any test and small enough that nothing downstream
// (microsecond times, the drive and sensor models) overflows or goes non-finite.
constexpr double kMaxTimeS = 86400;
constexpr double kMaxHeatW = 10000;            // drive_overheat
constexpr double kMaxSagOhm = 100;             // battery_sag
constexpr double kMaxGlitchRad = 1000;         // encoder_glitch offset, either sign
constexpr double kMaxPressurePa = 1e9;         // pressure_out_of_range, either sign
constexpr double kMaxGasPaS = 1e5;             // hull_pressure: a bar a second is an explosion

std::string num(double v)
{
	char buf[32];
	std::snprintf(buf, sizeof buf, "%g", v);
	return buf;
}

uint64_t to_us(double t_s) { return static_cast<uint64_t>(std::llround(t_s * 1e6)); }

bool is_drive(FaultKind k)
{
	return k == FaultKind::DriveDead || k == FaultKind::DriveStuck || k == FaultKind::DriveOverheat;
}

} // namespace

const char *fault_kind_name(FaultKind k)
{
	const unsigned i = static_cast<unsigned>(k);
	return i < kFaultKinds ? kinds[i].name : "?";
}

double fault_default_value(FaultKind k) { return info(k).dflt; }
bool fault_kind_takes_leg(FaultKind k) { return info(k).leg; }

bool fault_parse(const std::string &text, Fault &out, std::string &why)
{
	std::istringstream in(text);
	std::string word;
	Fault f;
	if (!(in >> word)) {
		why = "empty fault line (expected '<t_s> <kind> [leg=FL|ML|HL|FR|MR|HR] [for=<s>] [value=<v>]')";
		return false;
	}
	if (!parse_number(word, f.t_s) || f.t_s < 0 || f.t_s > kMaxTimeS) {
		why = "time '" + word + "' is not a number of seconds in [0, " + num(kMaxTimeS) +
		      "] (a line is '<t_s> <kind> [options]')";
		return false;
	}
	if (!(in >> word)) {
		why = "no fault kind after the time (one of: " + kind_list() + ")";
		return false;
	}
	const KindInfo *ki = nullptr;
	for (const KindInfo &k : kinds)
		if (word == k.name)
			ki = &k;
	if (!ki) {
		why = "unknown fault kind '" + word + "' (one of: " + kind_list() + ")";
		return false;
	}
	f.kind = ki->kind;
	f.value = ki->dflt;
	bool have_leg = false, have_for = false, have_value = false;
	while (in >> word) {
		const size_t eq = word.find('=');
		const std::string key = word.substr(0, eq), val = eq == std::string::npos ? "" : word.substr(eq + 1);
		if (eq == std::string::npos || val.empty()) {
			why = "'" + word + "' is not an option (leg=FL|ML|HL|FR|MR|HR, for=<s>, value=<v>)";
			return false;
		}
		if (key == "leg") {
			if (have_leg) {
				why = "leg= given twice";
				return false;
			}
			if (!ki->leg) {
				why = std::string(ki->name) + " takes no leg= (only the drive_* and encoder_glitch faults do)";
				return false;
			}
			f.leg = -1;
			for (unsigned i = 0; i < DB_LEGS; i++)
				if (val == db_leg_name(i))
					f.leg = static_cast<int>(i);
			if (f.leg < 0) {
				why = "unknown leg '" + val + "' (one of FL ML HL FR MR HR)";
				return false;
			}
			have_leg = true;
		} else if (key == "for") {
			if (have_for) {
				why = "for= given twice";
				return false;
			}
			if (ki->kind == FaultKind::VisionKill) {
				why = "vision_kill is instantaneous and takes no for=";
				return false;
			}
			if (!parse_number(val, f.duration_s) || !(f.duration_s > 0) || f.duration_s > kMaxTimeS) {
				why = "for='" + val + "' is not a duration > 0 s and <= " + num(kMaxTimeS) +
				      " s (leave for= out for until the end)";
				return false;
			}
			have_for = true;
		} else if (key == "value") {
			if (have_value) {
				why = "value= given twice";
				return false;
			}
			if (!ki->value) {
				why = std::string(ki->name) + " takes no value=";
				return false;
			}
			if (!parse_number(val, f.value)) {
				why = "value='" + val + "' is not a number";
				return false;
			}
			const FaultKind k = ki->kind;
			if (k == FaultKind::DriveOverheat && !(f.value > 0 && f.value <= kMaxHeatW)) {
				why = "drive_overheat value=" + val + ": expected extra heat in W, > 0 and <= " + num(kMaxHeatW);
				return false;
			}
			if (k == FaultKind::HullOverheat && !(f.value > 0 && f.value <= kMaxHeatW)) {
				why = "hull_overheat value=" + val + ": expected extra heat in W, > 0 and <= " + num(kMaxHeatW);
				return false;
			}
			if (k == FaultKind::HullPressure && !(f.value > 0 && f.value <= kMaxGasPaS)) {
				why = "hull_pressure value=" + val + ": expected a pressure rise in Pa/s, > 0 and <= " +
				      num(kMaxGasPaS);
				return false;
			}
			if (k == FaultKind::BatterySag && !(f.value > 0 && f.value <= kMaxSagOhm)) {
				why = "battery_sag value=" + val + ": expected extra internal resistance in ohm, > 0 and <= " +
				      num(kMaxSagOhm);
				return false;
			}
			if (k == FaultKind::Capsize && !(std::fabs(f.value) <= 1000)) {
				why = "capsize value=" + val + ": expected a roll torque in N*m within +/-1000";
				return false;
			}
			if (k == FaultKind::ControlStall && !(f.value >= 2 && f.value <= 1000 && f.value == std::floor(f.value))) {
				why = "control_stall value=" + val + ": expected whole ms in [2, 1000] between exchanges";
				return false;
			}
			if (k == FaultKind::EncoderGlitch && std::fabs(f.value) > kMaxGlitchRad) {
				why = "encoder_glitch value=" + val + ": expected an offset in rad within +/-" + num(kMaxGlitchRad);
				return false;
			}
			if (k == FaultKind::PressureOutOfRange && std::fabs(f.value) > kMaxPressurePa) {
				why = "pressure_out_of_range value=" + val + ": expected Pa within +/-" + num(kMaxPressurePa);
				return false;
			}
			if ((k == FaultKind::ImuFrozen || k == FaultKind::PressureStuck) && f.value != 0 && f.value != 1) {
				why = std::string(ki->name) + " value=" + val +
				      ": expected 0 (same sample repeated) or 1 (no new samples)";
				return false;
			}
			if (k == FaultKind::ImuGarbage && f.value != 0 && f.value != 1) {
				why = "imu_garbage value=" + val +
				      ": expected 0 (implausible values, valid packets) or 1 (packets the driver rejects)";
				return false;
			}
			have_value = true;
		} else {
			why = "unknown option '" + key + "=' (leg=, for=, value=)";
			return false;
		}
	}
	if (ki->leg && !have_leg) {
		why = std::string(ki->name) + " needs leg=FL|ML|HL|FR|MR|HR";
		return false;
	}
	out = f;
	return true;
}

std::string fault_describe(const Fault &f)
{
	char buf[64];
	std::snprintf(buf, sizeof buf, "%.10g %s", f.t_s, fault_kind_name(f.kind));
	std::string s = buf;
	if (f.leg >= 0)
		s += std::string(" leg=") + db_leg_name(static_cast<unsigned>(f.leg));
	if (f.duration_s > 0) {
		std::snprintf(buf, sizeof buf, " for=%.10g", f.duration_s);
		s += buf;
	}
	if (info(f.kind).value) {
		std::snprintf(buf, sizeof buf, " value=%.10g", f.value);
		s += buf;
	}
	return s;
}

namespace {

// "12.500 s fault drive_overheat leg=FL value=45 on": the value only when not the default.
std::string event_text(uint64_t t_us, const Fault &f, const char *what)
{
	char buf[64];
	std::snprintf(buf, sizeof buf, "%.3f s fault %s", t_us * 1e-6, fault_kind_name(f.kind));
	std::string s = buf;
	if (f.leg >= 0)
		s += std::string(" leg=") + db_leg_name(static_cast<unsigned>(f.leg));
	if (info(f.kind).value && f.value != info(f.kind).dflt) {
		std::snprintf(buf, sizeof buf, " value=%.6g", f.value);
		s += buf;
	}
	if (*what)
		s += std::string(" ") + what;
	return s;
}

} // namespace

FaultSchedule::FaultSchedule(std::vector<Fault> faults)
	: faults_(std::move(faults)), on_(faults_.size(), false), kill_done_(faults_.size(), false)
{
}

bool FaultSchedule::active(const Fault &f, uint64_t t_us) const
{
	if (t_us < to_us(f.t_s))
		return false;
	return f.duration_s <= 0 || t_us < to_us(f.t_s + f.duration_s);
}

void FaultSchedule::apply(uint64_t t_us, Physics &p, Sensors &s)
{
	// 1. Each line's own transitions, for the log.
	for (size_t i = 0; i < faults_.size(); i++) {
		const Fault &f = faults_[i];
		if (f.kind == FaultKind::VisionKill)
			continue; // reported by vision_kill_due, when the main loop acts on it
		const bool a = active(f, t_us);
		if (a != on_[i]) {
			on_[i] = a;
			events_.push_back(event_text(t_us, f, a ? "on" : "off"));
		}
	}
	// 2. Each target's resulting state: on while any line for it is on (the first such line's
	//    value).  Drives and sensors are told only of changes.
	bool want_on[kFaultKinds][DB_LEGS + 1] = {};
	double want_value[kFaultKinds][DB_LEGS + 1] = {};
	for (size_t i = 0; i < faults_.size(); i++) {
		const Fault &f = faults_[i];
		const unsigned k = static_cast<unsigned>(f.kind), t = f.leg >= 0 ? static_cast<unsigned>(f.leg) : DB_LEGS;
		if (on_[i] && !want_on[k][t]) {
			want_on[k][t] = true;
			want_value[k][t] = f.value;
		}
	}
	for (unsigned k = 0; k < kFaultKinds; k++) {
		const FaultKind kind = static_cast<FaultKind>(k);
		if (kind == FaultKind::LinkCut || kind == FaultKind::VisionKill || kind == FaultKind::ControlStall)
			continue;
		for (unsigned t = 0; t <= DB_LEGS; t++)
			if (want_on[k][t] != target_on_[k][t] || want_value[k][t] != target_value_[k][t]) {
				target_on_[k][t] = want_on[k][t];
				target_value_[k][t] = want_value[k][t];
				if (kind == FaultKind::Capsize) {
					const double tq[3] = {want_on[k][t] ? want_value[k][t] : 0, 0, 0};
					p.set_external_torque(tq);
				} else if (!is_drive(kind)) {
					s.set_fault(kind, want_on[k][t], t < DB_LEGS ? static_cast<int>(t) : -1,
						    want_value[k][t]);
				}
			}
	}
	for (unsigned leg = 0; leg < DB_LEGS; leg++) {
		DriveFault d = DriveFault::None;
		double v = 0;
		if (target_on_[static_cast<unsigned>(FaultKind::DriveDead)][leg]) {
			d = DriveFault::Dead;
		} else if (target_on_[static_cast<unsigned>(FaultKind::DriveStuck)][leg]) {
			d = DriveFault::Stuck;
		} else if (target_on_[static_cast<unsigned>(FaultKind::DriveOverheat)][leg]) {
			d = DriveFault::Overheat;
			v = target_value_[static_cast<unsigned>(FaultKind::DriveOverheat)][leg];
		}
		if (d != drive_[leg] || v != drive_value_[leg]) {
			drive_[leg] = d;
			drive_value_[leg] = v;
			p.set_drive_fault(leg, d, v);
			s.set_fault(FaultKind::DriveDead, d == DriveFault::Dead, static_cast<int>(leg), 0);
		}
	}
}

unsigned FaultSchedule::control_stall_ms(uint64_t t_us) const
{
	for (const Fault &f : faults_)
		if (f.kind == FaultKind::ControlStall && active(f, t_us))
			return f.value >= 1 ? (unsigned)std::lround(f.value) : 1;
	return 0;
}

bool FaultSchedule::link_cut(uint64_t t_us) const
{
	for (const Fault &f : faults_)
		if (f.kind == FaultKind::LinkCut && active(f, t_us))
			return true;
	return false;
}

bool FaultSchedule::vision_kill_due(uint64_t t_us)
{
	bool due = false;
	for (size_t i = 0; i < faults_.size(); i++)
		if (faults_[i].kind == FaultKind::VisionKill && !kill_done_[i] && t_us >= to_us(faults_[i].t_s)) {
			kill_done_[i] = true;
			due = true;
			events_.push_back(event_text(t_us, faults_[i], ""));
		}
	return due;
}

std::vector<std::string> FaultSchedule::take_events()
{
	std::vector<std::string> e;
	e.swap(events_);
	return e;
}

} // namespace db::sim
