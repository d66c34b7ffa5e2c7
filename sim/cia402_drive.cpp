// SPDX-License-Identifier: Apache-2.0
// CiA 402 drive emulator (see cia402_drive.h).
#include "cia402_drive.h"

#include <cmath>
#include <cstring>
#include <map>

namespace db::sim {
namespace {

constexpr uint32_t kAbortToggle = 0x05030000, kAbortCommand = 0x05040001, kAbortReadOnly = 0x06010002,
		   kAbortNoObject = 0x06020000, kAbortNoMap = 0x06040041, kAbortMapLength = 0x06040042,
		   kAbortLength = 0x06070010, kAbortNoSub = 0x06090011, kAbortRange = 0x06090030,
		   kAbortState = 0x08000022;
constexpr uint16_t kEmcyPdoLength = 0x8210, kEmcyPdoLengthExceeded = 0x8220, kEmcyOverTemp = 0x4310;
constexpr unsigned kRxPerProcess = 256;     // bounded work per call
constexpr uint64_t kQuickStopUs = 10000;    // tunable: time the emulated ramp takes to stop the leg

uint32_t key(uint16_t index, uint8_t sub) { return uint32_t(index) << 8 | sub; }

struct Entry {
	uint8_t size = 4; // bytes; 0 = string (visible string, 0x1008)
	bool writable = false;
	bool mappable = false;
	bool is_signed = false;
	uint32_t value = 0;
};

} // namespace

const char *to_string(Cia402Drive::State s)
{
	switch (s) {
	case Cia402Drive::State::NotReady: return "not ready to switch on";
	case Cia402Drive::State::SwitchOnDisabled: return "switch on disabled";
	case Cia402Drive::State::ReadyToSwitchOn: return "ready to switch on";
	case Cia402Drive::State::SwitchedOn: return "switched on";
	case Cia402Drive::State::OperationEnabled: return "operation enabled";
	case Cia402Drive::State::QuickStopActive: return "quick stop active";
	case Cia402Drive::State::FaultReactionActive: return "fault reaction active";
	case Cia402Drive::State::Fault: return "fault";
	}
	return "?";
}

struct Cia402Drive::Impl {
	db_can_port *port;
	Params p;
	std::map<uint32_t, Entry> od;
	Counters cnt;
	uint8_t nmt = 0; // 0 = not powered / initialising
	State state = State::NotReady;
	uint16_t last_cw = 0;
	uint64_t now_us = 0, next_hb_us = 0, state_since_us = 0;
	// synchronous RPDOs wait for the next SYNC
	bool rpdo_pending[2] = {false, false};
	uint8_t rpdo_data[2][8] = {};
	unsigned tpdo_sync_count[2] = {0, 0};
	// event-driven TPDOs (types 0, 254, 255): what each sent last, to send again on a change
	bool tpdo_sent_once[2] = {false, false};
	uint8_t tpdo_last[2][8] = {};
	unsigned tpdo_last_len[2] = {0, 0};
	// SDO segmented upload
	bool seg_active = false;
	std::string seg_data;
	size_t seg_offset = 0;
	uint8_t seg_toggle = 0;
	// leg
	int64_t pos_counts = 0; // unwrapped
	double vel_counts_s = 0;
	LegPhysical phys;
	DriveSetpoint sp;
	// faults
	bool hb_stopped = false, silent = false;
	unsigned corrupt_left = 0, oor_left = 0;
	bool corrupt_length_only = false;
	uint32_t rng = 0x9E3779B9u;

	Impl(db_can_port *port_, Params params) : port(port_), p(std::move(params)) { reset_node(); }

	double counts_per_rad() const { return p.encoder_counts_per_rev * p.gear_ratio / (2 * M_PI); }

	uint32_t next_rand()
	{
		rng ^= rng << 13;
		rng ^= rng >> 17;
		rng ^= rng << 5;
		return rng;
	}

	void add(uint16_t index, uint8_t sub, uint8_t size, bool writable, bool mappable, uint32_t value,
		 bool is_signed = false)
	{
		od[key(index, sub)] = Entry{size, writable, mappable, is_signed, value};
	}

	uint32_t get(uint16_t index, uint8_t sub = 0) const
	{
		auto it = od.find(key(index, sub));
		return it == od.end() ? 0 : it->second.value;
	}
	void set(uint16_t index, uint8_t sub, uint32_t v) { od[key(index, sub)].value = v; }

	void reset_comm()
	{
		uint8_t id = p.node_id;
		add(0x1000, 0, 4, false, false, p.device_type);
		add(0x1001, 0, 1, false, false, 0);
		// CiA 301 has these where the device consumes SYNC and produces EMCY; here they say the
		// predefined connection set, and stay so (read-only)
		add(0x1005, 0, 4, false, false, 0x080);
		add(0x1008, 0, 0, false, false, 0);
		add(0x1014, 0, 4, false, false, 0x080u + id);
		add(0x1017, 0, 2, true, false, 0);
		add(0x1018, 0, 1, false, false, 1);
		add(0x1018, 1, 4, false, false, 0); // vendor id: none registered
		for (unsigned k = 0; k < 2; k++) {
			// RPDOs: 1 enabled by default (controlword), 2 off; TPDOs: 1 statusword, 2 off
			uint16_t rc = uint16_t(0x1400 + k), rm = uint16_t(0x1600 + k);
			uint16_t tc = uint16_t(0x1800 + k), tm = uint16_t(0x1A00 + k);
			add(rc, 0, 1, false, false, 2);
			add(rc, 1, 4, true, false, (k ? 0x80000000u : 0) | ((k ? 0x300u : 0x200u) + id));
			add(rc, 2, 1, true, false, 255);
			add(tc, 0, 1, false, false, 2);
			add(tc, 1, 4, true, false, (k ? 0x80000000u : 0) | ((k ? 0x280u : 0x180u) + id));
			add(tc, 2, 1, true, false, 255);
			add(rm, 0, 1, true, false, k ? 0 : 1);
			add(tm, 0, 1, true, false, k ? 0 : 1);
			for (uint8_t s = 1; s <= 8; s++) {
				add(rm, s, 4, true, false, (!k && s == 1) ? 0x60400010u : 0);
				add(tm, s, 4, true, false, (!k && s == 1) ? 0x60410010u : 0);
			}
		}
	}

	void reset_node()
	{
		od.clear();
		reset_comm();
		add(0x603F, 0, 2, false, false, 0);
		add(0x6040, 0, 2, true, true, 0);
		add(0x6041, 0, 2, false, true, 0);
		add(0x605A, 0, 2, true, false, 2, true);
		add(0x6060, 0, 1, true, false, 0, true);
		add(0x6061, 0, 1, false, true, 0, true);
		add(0x6064, 0, 4, false, true, 0, true);
		add(0x606C, 0, 4, false, true, 0, true);
		add(0x6072, 0, 2, true, true, 1000);
		add(0x6075, 0, 4, false, false, p.rated_current_ma);
		add(0x6076, 0, 4, false, false, p.rated_torque_mnm);
		add(0x6077, 0, 2, false, true, 0, true);
		add(0x6078, 0, 2, false, true, 0, true);
		add(0x607A, 0, 4, true, true, 0, true);
		add(0x60B1, 0, 4, true, true, 0, true);
		add(0x60C2, 0, 1, false, false, 2);
		add(0x60C2, 1, 1, true, false, 1);
		add(0x60C2, 2, 1, true, false, uint8_t(-3), true);
		add(0x6502, 0, 4, false, false, 0x00000080); // supported drive modes: CSP only (CiA 402 bit 7)
		add(0x2010, 0, 2, false, true, 250, true);
		state = State::NotReady;
		last_cw = 0;
		rpdo_pending[0] = rpdo_pending[1] = false;
		seg_active = false;
	}

	// ---- sending ---------------------------------------------------------------------------
	void send(uint32_t id, uint8_t dlc, const uint8_t *data)
	{
		if (silent)
			return;
		db_can_frame f{};
		f.id = id;
		f.dlc = dlc;
		if (dlc)
			std::memcpy(f.data, data, dlc);
		if (corrupt_left) {
			corrupt_left--;
			uint32_t r = next_rand();
			if ((r & 1) || !f.dlc || corrupt_length_only)
				f.dlc = uint8_t((f.dlc + 1 + (r >> 1) % 8) % 9);
			else
				f.data[(r >> 1) % f.dlc] ^= uint8_t(1u << ((r >> 8) & 7));
		}
		if (db_can_send(port, &f) == 0)
			cnt.tx_frames++;
		else
			cnt.tx_errors++;
	}

	void emcy(uint16_t code)
	{
		uint8_t reg = 0;
		if (code) {
			reg = 0x01; // generic
			switch (code >> 12) {
			case 2: reg |= 0x02; break;
			case 3: reg |= 0x04; break;
			case 4: reg |= 0x08; break;
			case 8: reg |= 0x10; break;
			default: break;
			}
		}
		set(0x1001, 0, reg);
		uint8_t d[8] = {uint8_t(code), uint8_t(code >> 8), reg, 0, 0, 0, 0, 0};
		send(0x080u + p.node_id, 8, d);
		cnt.emcys_sent++;
	}

	void bootup()
	{
		uint8_t d = 0;
		nmt = 0x7F;
		send(0x700u + p.node_id, 1, &d);
		next_hb_us = now_us;
	}

	// ---- CiA 402 ---------------------------------------------------------------------------
	uint16_t statusword() const
	{
		uint16_t sw = 0;
		switch (state) {
		case State::NotReady: sw = 0x0000; break;
		case State::SwitchOnDisabled: sw = 0x0040; break;
		case State::ReadyToSwitchOn: sw = 0x0031; break;
		case State::SwitchedOn: sw = 0x0033; break;
		case State::OperationEnabled: sw = 0x1037; break; // bit 12: following the target (CSP)
		case State::QuickStopActive: sw = 0x0017; break;
		case State::FaultReactionActive: sw = 0x000F; break;
		case State::Fault: sw = 0x0008; break;
		}
		return uint16_t(sw | 0x0200); // remote
	}

	void go(State s)
	{
		if (s == state)
			return;
		if (s == State::OperationEnabled || s == State::QuickStopActive) {
			sp.target_counts = int32_t(uint32_t(uint64_t(pos_counts))); // no jump on enable
			set(0x607A, 0, uint32_t(sp.target_counts));
		}
		state = s;
		state_since_us = now_us;
		cnt.state_changes++;
		set(0x6041, 0, statusword());
	}

	void fault(uint16_t code)
	{
		if (state == State::Fault || state == State::FaultReactionActive)
			return;
		set(0x603F, 0, code);
		go(State::FaultReactionActive);
		emcy(code);
	}

	void controlword(uint16_t cw)
	{
		bool reset_edge = (cw & 0x80) && !(last_cw & 0x80);
		last_cw = cw;
		set(0x6040, 0, cw);
		bool shutdown = (cw & 0x87) == 0x06, switch_on = (cw & 0x8F) == 0x07,
		     enable_op = (cw & 0x8F) == 0x0F, disable_voltage = (cw & 0x82) == 0x00,
		     quick_stop = (cw & 0x86) == 0x02;
		switch (state) {
		case State::Fault:
			if (reset_edge) {
				set(0x603F, 0, 0);
				emcy(0x0000); // error reset
				go(State::SwitchOnDisabled);
			}
			return;
		case State::FaultReactionActive:
		case State::NotReady: return;
		case State::SwitchOnDisabled:
			if (shutdown)
				go(State::ReadyToSwitchOn);
			return;
		case State::ReadyToSwitchOn:
			if (switch_on)
				go(State::SwitchedOn);
			else if (enable_op)
				go(State::OperationEnabled); // transitions 3 + 4
			else if (disable_voltage || quick_stop)
				go(State::SwitchOnDisabled);
			return;
		case State::SwitchedOn:
			if (enable_op)
				go(State::OperationEnabled);
			else if (shutdown)
				go(State::ReadyToSwitchOn);
			else if (disable_voltage || quick_stop)
				go(State::SwitchOnDisabled);
			return;
		case State::OperationEnabled:
			if (switch_on)
				go(State::SwitchedOn); // disable operation
			else if (shutdown)
				go(State::ReadyToSwitchOn);
			else if (disable_voltage)
				go(State::SwitchOnDisabled);
			else if (quick_stop)
				go(State::QuickStopActive);
			return;
		case State::QuickStopActive: {
			int16_t opt = int16_t(get(0x605A));
			if (disable_voltage)
				go(State::SwitchOnDisabled);
			else if (enable_op && opt >= 5 && opt <= 8)
				go(State::OperationEnabled);
			return;
		}
		}
	}

	void step_state()
	{
		if (state == State::NotReady)
			go(State::SwitchOnDisabled); // self-test passed
		else if (state == State::FaultReactionActive)
			go(State::Fault); // the power stage is off
		else if (state == State::QuickStopActive && now_us - state_since_us >= kQuickStopUs) {
			int16_t opt = int16_t(get(0x605A));
			if (opt >= 1 && opt <= 4)
				go(State::SwitchOnDisabled);
		}
	}

	// ---- PDOs ------------------------------------------------------------------------------
	void apply_rpdo(unsigned k, const uint8_t *data)
	{
		unsigned n = get(uint16_t(0x1600 + k)), off = 0;
		for (unsigned s = 1; s <= n && s <= 8; s++) {
			uint32_t m = get(uint16_t(0x1600 + k), uint8_t(s));
			unsigned bytes = (m & 0xFF) / 8;
			uint32_t v = 0;
			for (unsigned b = 0; b < bytes; b++)
				v |= uint32_t(data[off + b]) << (8 * b);
			off += bytes;
			uint16_t index = uint16_t(m >> 16);
			uint8_t sub = uint8_t(m >> 8);
			if (index == 0x6040)
				controlword(uint16_t(v));
			else
				set(index, sub, v);
		}
		cnt.rpdos_applied++;
	}

	unsigned map_bytes(uint16_t map) const
	{
		unsigned n = get(map), bytes = 0;
		for (unsigned s = 1; s <= n && s <= 8; s++)
			bytes += (get(map, uint8_t(s)) & 0xFF) / 8;
		return bytes;
	}

	void on_rpdo(unsigned k, const db_can_frame &f)
	{
		if (!(nmt == 0x05))
			return;
		unsigned need = map_bytes(uint16_t(0x1600 + k));
		if (f.dlc != need) {
			cnt.rx_bad_length++;
			emcy(f.dlc < need ? kEmcyPdoLength : kEmcyPdoLengthExceeded);
			return;
		}
		uint32_t type = get(uint16_t(0x1400 + k), 2);
		if (type <= 240) {
			std::memcpy(rpdo_data[k], f.data, 8);
			rpdo_pending[k] = true;
		} else {
			apply_rpdo(k, f.data);
		}
	}

	// The TPDO's data as its map has it now; its length in bytes.
	unsigned tpdo_payload(unsigned k, uint8_t *d)
	{
		uint16_t map = uint16_t(0x1A00 + k);
		std::memset(d, 0, 8);
		unsigned n = get(map), off = 0;
		for (unsigned s = 1; s <= n && s <= 8; s++) {
			uint32_t m = get(map, uint8_t(s));
			unsigned bytes = (m & 0xFF) / 8;
			uint16_t index = uint16_t(m >> 16);
			uint32_t v = get(index, uint8_t(m >> 8));
			if (oor_left) {
				if (index == 0x606C)
					v = 0x7FFFFFFF;
				else if (index == 0x2010 || index == 0x6078 || index == 0x6077)
					v = 0x7FFF;
			}
			for (unsigned b = 0; b < bytes && off + b < 8; b++)
				d[off + b] = uint8_t(v >> (8 * b));
			off += bytes;
		}
		return off > 8 ? 8 : off;
	}

	void send_tpdo(unsigned k)
	{
		uint32_t cob = get(uint16_t(0x1800 + k), 1);
		if (cob & 0x80000000u)
			return;
		uint8_t d[8];
		unsigned len = tpdo_payload(k, d);
		send(cob & 0x7FF, uint8_t(len), d);
		std::memcpy(tpdo_last[k], d, 8);
		tpdo_last_len[k] = len;
		tpdo_sent_once[k] = true;
		cnt.tpdos_sent++;
	}

	// An event-driven TPDO goes out when its data differs from what it sent last (CiA 402: the
	// statusword's and the actual values' changes are the events), and once on entering
	// Operational.  No inhibit time: the caller's rate bounds it (process(): once a tick).
	void send_tpdo_if_changed(unsigned k)
	{
		if (get(uint16_t(0x1800 + k), 1) & 0x80000000u)
			return;
		uint8_t d[8];
		unsigned len = tpdo_payload(k, d);
		if (!tpdo_sent_once[k] || len != tpdo_last_len[k] || std::memcmp(d, tpdo_last[k], 8) != 0)
			send_tpdo(k);
	}

	void update_leg()
	{
		double cpr = counts_per_rad();
		bool on = state == State::OperationEnabled || state == State::QuickStopActive;
		if (state == State::OperationEnabled)
			sp.target_counts = int32_t(get(0x607A));
		int32_t actual32 = int32_t(uint32_t(uint64_t(pos_counts)));
		double actual_angle = double(pos_counts - p.zero_offset_counts) * p.direction / cpr;
		sp.enabled = on;
		int32_t delta = int32_t(uint32_t(sp.target_counts) - uint32_t(actual32));
		sp.angle_rad = actual_angle + double(delta) * p.direction / cpr;
		sp.velocity_ff_rad_s = state == State::OperationEnabled ? double(int32_t(get(0x60B1))) * p.direction / cpr : 0;
		sp.torque_limit_n_m = get(0x6072) * 1e-3 * p.rated_torque_mnm * 1e-3 * p.gear_ratio;
		if (p.physics) {
			phys = p.physics(sp, now_us);
			int64_t c = std::llround(phys.angle_rad * cpr * p.direction) + p.zero_offset_counts;
			pos_counts = c;
			vel_counts_s = phys.velocity_rad_s * cpr * p.direction;
		} else {
			// ideal: the leg is where it was told, moving as fast as the feed-forward says
			if (on)
				pos_counts += delta;
			vel_counts_s = on ? double(int32_t(get(0x60B1))) : 0.0;
			phys.angle_rad = double(pos_counts - p.zero_offset_counts) * p.direction / cpr;
			phys.velocity_rad_s = vel_counts_s * p.direction / cpr;
		}
		set(0x6064, 0, uint32_t(uint64_t(pos_counts)));
		set(0x606C, 0, uint32_t(int32_t(std::lround(std::fmax(-2e9, std::fmin(2e9, vel_counts_s))))));
		double cur_pm = phys.current_a / (p.rated_current_ma * 1e-3) * 1000.0 * p.direction;
		set(0x6078, 0, uint16_t(int16_t(std::lround(std::fmax(-32000, std::fmin(32000, cur_pm))))));
		set(0x6077, 0, get(0x6078));
		set(0x2010, 0, uint16_t(int16_t(std::lround(std::fmax(-3000, std::fmin(3000, phys.temperature_c * 10))))));
		if (phys.temperature_c > p.max_temperature_c)
			fault(kEmcyOverTemp);
	}

	void on_sync()
	{
		cnt.syncs++;
		if (nmt != 0x05)
			return;
		for (unsigned k = 0; k < 2; k++)
			if (rpdo_pending[k]) {
				rpdo_pending[k] = false;
				apply_rpdo(k, rpdo_data[k]);
			}
		step_state();
		update_leg();
		set(0x6041, 0, statusword());
		for (unsigned k = 0; k < 2; k++) {
			uint32_t type = get(uint16_t(0x1800 + k), 2);
			if (type == 0)
				send_tpdo_if_changed(k); // acyclic synchronous
			if (type == 0 || type > 240)
				continue;
			if (++tpdo_sync_count[k] >= type) {
				tpdo_sync_count[k] = 0;
				send_tpdo(k);
			}
		}
		if (oor_left)
			oor_left--;
	}

	// ---- SDO server ------------------------------------------------------------------------
	void sdo_reply(const uint8_t *d) { send(0x580u + p.node_id, 8, d); }

	void sdo_abort(uint16_t index, uint8_t sub, uint32_t code)
	{
		uint8_t d[8] = {0x80, uint8_t(index), uint8_t(index >> 8), sub,
				uint8_t(code), uint8_t(code >> 8), uint8_t(code >> 16), uint8_t(code >> 24)};
		sdo_reply(d);
		cnt.sdo_aborts_sent++;
		seg_active = false;
	}

	bool pdo_valid(uint16_t comm) const { return !(get(comm, 1) & 0x80000000u); }

	// 0 or an abort code
	uint32_t write_object(uint16_t index, uint8_t sub, uint32_t v, unsigned size)
	{
		auto it = od.find(key(index, sub));
		if (it == od.end())
			return od.count(key(index, 0)) ? kAbortNoSub : kAbortNoObject;
		Entry &e = it->second;
		if (!e.writable)
			return kAbortReadOnly;
		if (size && e.size && size != e.size)
			return kAbortLength;
		bool rmap = index >= 0x1600 && index <= 0x1601, tmap = index >= 0x1A00 && index <= 0x1A01;
		if (rmap || tmap) {
			uint16_t comm = uint16_t(index - 0x200); // 0x1600 -> 0x1400, 0x1A00 -> 0x1800
			if (pdo_valid(comm))
				return kAbortState;
			if (sub == 0) {
				if (v > 8)
					return kAbortRange;
				unsigned bits = 0;
				for (unsigned s = 1; s <= v; s++)
					bits += get(index, uint8_t(s)) & 0xFF;
				if (bits > 64)
					return kAbortMapLength;
			} else {
				if (get(index, 0) != 0)
					return kAbortState;
				auto target = od.find(key(uint16_t(v >> 16), uint8_t(v >> 8)));
				if (target == od.end() || !target->second.mappable || (v & 0xFF) != target->second.size * 8u)
					return kAbortNoMap;
				if (rmap && !target->second.writable)
					return kAbortNoMap; // an RPDO can only carry what may be written
			}
		}
		if ((index >= 0x1400 && index <= 0x1401) || (index >= 0x1800 && index <= 0x1801)) {
			if (sub == 1 && pdo_valid(index) && !(v & 0x80000000u) && (v & 0x7FF) != (get(index, 1) & 0x7FF))
				return kAbortRange; // change the id only while the PDO is off
			if (sub == 1 && (v & 0x20000000u))
				return kAbortRange; // no 29-bit PDOs
		}
		if (index == 0x6060 && int8_t(v) != 8)
			return kAbortRange; // CSP only
		if (index == 0x605A && (int16_t(v) < 0 || int16_t(v) > 8))
			return kAbortRange;
		if (index == 0x6040) {
			controlword(uint16_t(v));
			return 0;
		}
		e.value = e.size == 1 ? (v & 0xFF) : e.size == 2 ? (v & 0xFFFF) : v;
		if (index == 0x6060)
			set(0x6061, 0, e.value);
		if (index == 0x1017)
			next_hb_us = now_us;
		return 0;
	}

	void on_sdo(const db_can_frame &f)
	{
		if (nmt != 0x7F && nmt != 0x05)
			return; // stopped: SDO is off
		if (f.dlc != 8) {
			cnt.rx_bad_length++;
			return;
		}
		cnt.sdo_requests++;
		const uint8_t *d = f.data;
		uint16_t index = uint16_t(d[1] | d[2] << 8);
		uint8_t sub = d[3];
		unsigned ccs = d[0] >> 5;
		if (d[0] == 0x80) { // abort from the client
			seg_active = false;
			return;
		}
		switch (ccs) {
		case 1: { // initiate download
			if (!(d[0] & 0x02))
				return sdo_abort(index, sub, kAbortCommand); // segmented download: not supported
			unsigned size = (d[0] & 0x01) ? 4u - ((d[0] >> 2) & 3u) : 0u;
			uint32_t v = uint32_t(d[4]) | uint32_t(d[5]) << 8 | uint32_t(d[6]) << 16 | uint32_t(d[7]) << 24;
			if (uint32_t code = write_object(index, sub, v, size))
				return sdo_abort(index, sub, code);
			uint8_t r[8] = {0x60, d[1], d[2], sub, 0, 0, 0, 0};
			return sdo_reply(r);
		}
		case 2: { // initiate upload
			auto it = od.find(key(index, sub));
			if (it == od.end())
				return sdo_abort(index, sub, od.count(key(index, 0)) ? kAbortNoSub : kAbortNoObject);
			if (it->second.size == 0) {
				seg_data = p.device_name;
				if (seg_data.size() <= 4) {
					uint8_t r[8] = {uint8_t(0x43 | ((4 - seg_data.size()) << 2)), d[1], d[2], sub, 0, 0, 0, 0};
					std::memcpy(&r[4], seg_data.data(), seg_data.size());
					return sdo_reply(r);
				}
				seg_active = true;
				seg_offset = 0;
				seg_toggle = 0;
				uint32_t n = uint32_t(seg_data.size());
				uint8_t r[8] = {0x41, d[1], d[2], sub, uint8_t(n), uint8_t(n >> 8), uint8_t(n >> 16), uint8_t(n >> 24)};
				return sdo_reply(r);
			}
			unsigned size = it->second.size;
			uint32_t v = it->second.value;
			uint8_t r[8] = {uint8_t(0x43 | ((4 - size) << 2)), d[1], d[2], sub,
					uint8_t(v), uint8_t(v >> 8), uint8_t(v >> 16), uint8_t(v >> 24)};
			for (unsigned b = size; b < 4; b++)
				r[4 + b] = 0;
			return sdo_reply(r);
		}
		case 3: { // upload segment
			if (!seg_active)
				return sdo_abort(index, sub, kAbortCommand);
			uint8_t t = (d[0] >> 4) & 1;
			if (t != seg_toggle)
				return sdo_abort(0x1008, 0, kAbortToggle);
			size_t left = seg_data.size() - seg_offset, n = left > 7 ? 7 : left;
			bool last = left <= 7;
			uint8_t r[8] = {uint8_t(t << 4 | (7 - n) << 1 | (last ? 1 : 0))};
			std::memcpy(&r[1], seg_data.data() + seg_offset, n);
			seg_offset += n;
			seg_toggle ^= 1;
			if (last)
				seg_active = false;
			return sdo_reply(r);
		}
		default:
			return sdo_abort(index, sub, kAbortCommand);
		}
	}

	// ---- NMT -------------------------------------------------------------------------------
	void on_nmt(const db_can_frame &f)
	{
		if (f.dlc != 2) {
			cnt.rx_bad_length++;
			return;
		}
		if (f.data[1] != 0 && f.data[1] != p.node_id)
			return;
		cnt.nmt_commands++;
		switch (f.data[0]) {
		case 0x01:
			if (nmt != 0x05)
				tpdo_sent_once[0] = tpdo_sent_once[1] = false; // event TPDOs: once on entering
			nmt = 0x05;
			break;
		case 0x02: nmt = 0x04; break;
		case 0x80: nmt = 0x7F; break;
		case 0x81: reset_node(); bootup(); break;
		case 0x82: reset_comm(); bootup(); break;
		default: cnt.rx_ignored++; break;
		}
	}

	void on_frame(const db_can_frame &f)
	{
		cnt.rx_frames++;
		if (f.flags & (DB_CAN_FLAG_ERR | DB_CAN_FLAG_EXT | DB_CAN_FLAG_RTR) || f.dlc > 8) {
			cnt.rx_ignored++;
			return;
		}
		if (f.id == 0x000)
			return on_nmt(f);
		if (nmt == 0)
			return; // not powered
		if (f.id == 0x080) {
			if (f.dlc > 1) {
				cnt.rx_bad_length++;
				return;
			}
			return on_sync();
		}
		if (nmt == 0x04)
			return;
		if (f.id == 0x600u + p.node_id)
			return on_sdo(f);
		for (unsigned k = 0; k < 2; k++) {
			uint32_t cob = get(uint16_t(0x1400 + k), 1);
			if (!(cob & 0x80000000u) && f.id == (cob & 0x7FF))
				return on_rpdo(k, f);
		}
		cnt.rx_ignored++;
	}

	void process(uint64_t t)
	{
		now_us = t;
		if (nmt == 0)
			return;
		db_can_frame f;
		for (unsigned k = 0; k < kRxPerProcess && db_can_recv(port, &f) == 0; k++)
			on_frame(f);
		// states that move on their own are reported at the next SYNC, as a real drive's would be
		if (state == State::NotReady || state == State::FaultReactionActive)
			step_state();
		if (nmt == 0x05)
			for (unsigned k = 0; k < 2; k++)
				if (get(uint16_t(0x1800 + k), 2) >= 254)
					send_tpdo_if_changed(k);
		uint32_t hb = get(0x1017);
		if (hb && !hb_stopped && now_us >= next_hb_us) {
			send(0x700u + p.node_id, 1, &nmt);
			next_hb_us = now_us + uint64_t(hb) * 1000;
		}
	}
};

Cia402Drive::Cia402Drive(db_can_port *port, Params params) : impl_(new Impl(port, std::move(params))) {}
Cia402Drive::~Cia402Drive() = default;

void Cia402Drive::power_on(uint64_t now_us)
{
	impl_->now_us = now_us;
	impl_->reset_node();
	impl_->pos_counts = impl_->p.zero_offset_counts;
	impl_->bootup();
}

void Cia402Drive::process(uint64_t now_us) { impl_->process(now_us); }
DriveSetpoint Cia402Drive::setpoint() const { return impl_->sp; }
Cia402Drive::State Cia402Drive::state() const { return impl_->state; }
uint8_t Cia402Drive::nmt_state() const { return impl_->nmt; }
uint16_t Cia402Drive::statusword() const { return impl_->statusword(); }
int8_t Cia402Drive::mode_display() const { return int8_t(impl_->get(0x6061)); }
const Cia402Drive::Counters &Cia402Drive::counters() const { return impl_->cnt; }

bool Cia402Drive::read_object(uint16_t index, uint8_t sub, uint32_t &value) const
{
	auto it = impl_->od.find(key(index, sub));
	if (it == impl_->od.end())
		return false;
	value = it->second.value;
	return true;
}

void Cia402Drive::set_heartbeat_stopped(bool stopped) { impl_->hb_stopped = stopped; }
void Cia402Drive::set_silent(bool silent) { impl_->silent = silent; }
void Cia402Drive::inject_fault(uint16_t emcy_code) { impl_->fault(emcy_code); }
void Cia402Drive::corrupt_next_frames(unsigned n, bool length_only)
{
	impl_->corrupt_left = n;
	impl_->corrupt_length_only = length_only;
}
void Cia402Drive::out_of_range_next_tpdos(unsigned n) { impl_->oor_left = n; }

void Cia402Drive::send_garbage(unsigned n, uint32_t seed, bool unused_ids_only)
{
	impl_->rng = seed ? seed : 1;
	for (unsigned i = 0; i < n; i++) {
		uint32_t r = impl_->next_rand();
		uint8_t d[8];
		for (auto &b : d)
			b = uint8_t(impl_->next_rand());
		uint32_t id = r & 0x7FF;
		if (unused_ids_only) { // 127 + 128 + 128 free identifiers, drawn evenly
			uint32_t k = id % 383;
			id = k < 127 ? 0x101 + k : k < 255 ? 0x680 + (k - 127) : 0x780 + (k - 255);
		}
		impl_->send(id, uint8_t((r >> 11) % 9), d);
	}
}

} // namespace db::sim
