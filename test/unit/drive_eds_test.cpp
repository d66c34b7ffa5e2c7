// SPDX-License-Identifier: Apache-2.0
// config/divebuddy-drive.eds is the drive emulator's electronic data sheet (CiA 306): what a
// third-party CANopen master loads to drive sim/cia402_drive.cpp (test/hil/canopen_interop.sh has
// the Python canopen package do so).  Here the two are held to each other over SDO on the
// in-memory bus: the same objects and sub-indices, nothing more on either side; each with the
// EDS's size, default value and access; PDO-mappable exactly where the EDS says, into a TPDO, and
// into an RPDO only where also writable.
#include <gtest/gtest.h>

#include <cstdint>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "../../hal/fake/can_mem.h"
#include "../../sim/cia402_drive.h"

using db::sim::Cia402Drive;

namespace {

constexpr uint8_t kNode = 11;
constexpr uint32_t kAbortReadOnly = 0x06010002, kAbortNoObject = 0x06020000, kAbortNoSub = 0x06090011,
		   kAbortLength = 0x06070010, kAbortNoMap = 0x06040041;

using Section = std::map<std::string, std::string>;

// The EDS as INI: section name -> key -> value; ';' starts a comment line.
std::map<std::string, Section> read_ini(const std::string &path)
{
	std::map<std::string, Section> ini;
	std::ifstream in(path);
	std::string line, sec;
	auto trim = [](std::string s) {
		size_t a = s.find_first_not_of(" \t\r"), b = s.find_last_not_of(" \t\r");
		return a == std::string::npos ? std::string() : s.substr(a, b - a + 1);
	};
	while (std::getline(in, line)) {
		line = trim(line);
		if (line.empty() || line[0] == ';')
			continue;
		if (line[0] == '[') {
			sec = line.substr(1, line.find(']') - 1);
			ini[sec];
		} else if (size_t eq = line.find('='); eq != std::string::npos) {
			ini[sec][trim(line.substr(0, eq))] = trim(line.substr(eq + 1));
		}
	}
	return ini;
}

struct EdsEntry {
	uint16_t index;
	uint8_t sub;
	unsigned data_type;
	std::string access, default_value;
	bool mappable;
	unsigned bytes() const // 0: a string
	{
		switch (data_type) {
		case 0x2: case 0x5: return 1;
		case 0x3: case 0x6: return 2;
		case 0x4: case 0x7: return 4;
		default: return 0;
		}
	}
	bool is_signed() const { return data_type >= 0x2 && data_type <= 0x4; }
	// The default as the wire has it: $NODEID added, signed values in two's complement.
	uint32_t default_raw() const
	{
		std::string v = default_value;
		int64_t add = 0;
		if (size_t p = v.find("$NODEID"); p != std::string::npos) {
			v.erase(p, 7);
			if (!v.empty() && v[0] == '+')
				v.erase(0, 1);
			if (!v.empty() && v.back() == '+')
				v.pop_back();
			add = kNode;
		}
		int64_t x = std::stoll(v, nullptr, 0) + add;
		uint32_t mask = bytes() == 4 ? 0xFFFFFFFFu : (1u << (8 * bytes())) - 1;
		return uint32_t(x) & mask;
	}
	std::string where() const
	{
		char b[16];
		std::snprintf(b, sizeof b, "0x%04X:%02X", index, sub);
		return b;
	}
};

std::vector<EdsEntry> eds_entries(const std::map<std::string, Section> &ini)
{
	std::vector<EdsEntry> out;
	auto entry = [&](const Section &s, uint16_t index, uint8_t sub) {
		EdsEntry e{index, sub, unsigned(std::stoul(s.at("DataType"), nullptr, 0)), s.at("AccessType"),
			   s.count("DefaultValue") ? s.at("DefaultValue") : "", std::stoul(s.at("PDOMapping"), nullptr, 0) != 0};
		out.push_back(e);
	};
	for (const auto &[name, s] : ini) {
		if (name.size() != 4 || name.find_first_not_of("0123456789ABCDEFabcdef") != std::string::npos)
			continue;
		uint16_t index = uint16_t(std::stoul(name, nullptr, 16));
		unsigned type = unsigned(std::stoul(s.at("ObjectType"), nullptr, 0));
		if (type == 0x7) {
			entry(s, index, 0);
			continue;
		}
		unsigned n = unsigned(std::stoul(s.at("SubNumber"), nullptr, 0));
		unsigned found = 0;
		for (const auto &[sname, ss] : ini)
			if (sname.size() > 7 && sname.compare(0, 4, name) == 0 && (sname[4] == 's' || sname[4] == 'S') &&
			    sname.compare(5, 2, "ub") == 0) {
				entry(ss, index, uint8_t(std::stoul(sname.substr(7), nullptr, 16)));
				found++;
			}
		EXPECT_EQ(found, n) << "[" << name << "] SubNumber";
	}
	return out;
}

// A drive on its own in-memory bus and an SDO client for it.
struct Bench {
	std::unique_ptr<can_mem_bus> bus{new can_mem_bus};
	db_can_port *cp, *dp;
	std::unique_ptr<Cia402Drive> drive;
	uint64_t now = 0;

	Bench()
	{
		can_mem_bus_init(bus.get(), 5);
		cp = can_mem_port_open(bus.get());
		dp = can_mem_port_open(bus.get());
		Cia402Drive::Params p; // its defaults are the EDS's (0x1008, 0x6075, 0x6076)
		p.node_id = kNode;
		drive.reset(new Cia402Drive(dp, p));
		drive->power_on(now);
		flush();
	}
	void flush()
	{
		db_can_frame f;
		while (db_can_recv(cp, &f) == 0) {
		}
	}
	db_can_frame ask(const uint8_t (&req)[8])
	{
		db_can_frame q{};
		q.id = 0x600 + kNode;
		q.dlc = 8;
		std::copy(req, req + 8, q.data);
		EXPECT_EQ(db_can_send(cp, &q), 0);
		now += 1000;
		can_mem_set_time(bus.get(), now);
		drive->process(now);
		db_can_frame a{};
		EXPECT_EQ(db_can_recv(cp, &a), 0) << "no SDO answer";
		EXPECT_EQ(a.id, 0x580u + kNode);
		flush(); // e.g. an event TPDO
		return a;
	}
	static uint32_t u32(const uint8_t *p) { return p[0] | p[1] << 8 | p[2] << 16 | uint32_t(p[3]) << 24; }
	// 0 or the abort code; the value and its size in bytes (0 for a segmented one, read whole
	// into text).
	uint32_t upload(uint16_t index, uint8_t sub, uint32_t &value, unsigned &size, std::string &text)
	{
		db_can_frame a = ask({0x40, uint8_t(index), uint8_t(index >> 8), sub, 0, 0, 0, 0});
		if (a.data[0] == 0x80)
			return u32(&a.data[4]);
		if ((a.data[0] & 0xE3) == 0x43) {
			size = 4 - ((a.data[0] >> 2) & 3);
			value = u32(&a.data[4]);
			return 0;
		}
		EXPECT_EQ(a.data[0], 0x41) << "segmented upload, size indicated";
		size = 0;
		text.clear();
		for (uint8_t t = 0;; t ^= 0x10) {
			db_can_frame s = ask({uint8_t(0x60 | t), 0, 0, 0, 0, 0, 0, 0});
			if (s.data[0] == 0x80)
				return u32(&s.data[4]);
			text.append(reinterpret_cast<const char *>(&s.data[1]), 7 - ((s.data[0] >> 1) & 7));
			if (s.data[0] & 1)
				return 0;
		}
	}
	uint32_t download(uint16_t index, uint8_t sub, uint32_t v, unsigned size)
	{
		db_can_frame a = ask({uint8_t(0x23 | (4 - size) << 2), uint8_t(index), uint8_t(index >> 8), sub, uint8_t(v),
				      uint8_t(v >> 8), uint8_t(v >> 16), uint8_t(v >> 24)});
		if (a.data[0] == 0x80)
			return u32(&a.data[4]);
		EXPECT_EQ(a.data[0], 0x60);
		return 0;
	}
};

class DriveEds : public ::testing::Test {
protected:
	void SetUp() override
	{
		ini = read_ini("config/divebuddy-drive.eds");
		ASSERT_TRUE(ini.count("DeviceInfo")) << "config/divebuddy-drive.eds not found or empty (run from the repository root)";
		entries = eds_entries(ini);
		ASSERT_GT(entries.size(), 50u);
	}
	std::map<std::string, Section> ini;
	std::vector<EdsEntry> entries;
};

} // namespace

TEST_F(DriveEds, ListsExactlyTheEmulatorsObjects)
{
	Bench b;
	std::set<std::pair<uint16_t, uint8_t>> in_eds, in_drive;
	for (const auto &e : entries)
		in_eds.insert({e.index, e.sub});
	for (unsigned index = 0x1000; index <= 0x9FFF; index++)
		for (unsigned sub = 0; sub < 32; sub++) {
			uint32_t v;
			if (b.drive->read_object(uint16_t(index), uint8_t(sub), v))
				in_drive.insert({uint16_t(index), uint8_t(sub)});
		}
	for (const auto &k : in_drive)
		EXPECT_TRUE(in_eds.count(k)) << "the emulator has " << EdsEntry{k.first, k.second, 0, "", "", false}.where()
					     << ", the EDS does not";
	for (const auto &k : in_eds)
		EXPECT_TRUE(in_drive.count(k)) << "the EDS lists " << EdsEntry{k.first, k.second, 0, "", "", false}.where()
					       << ", the emulator has no such object";
	// The object lists name every object section, once.
	std::set<uint16_t> listed;
	for (const char *list : {"MandatoryObjects", "OptionalObjects", "ManufacturerObjects"}) {
		const Section &s = ini[list];
		unsigned n = unsigned(std::stoul(s.at("SupportedObjects"), nullptr, 0));
		for (unsigned i = 1; i <= n; i++) {
			auto it = s.find(std::to_string(i));
			if (it == s.end()) {
				ADD_FAILURE() << "[" << list << "] SupportedObjects=" << n << " but no " << i << "=";
				continue;
			}
			EXPECT_TRUE(listed.insert(uint16_t(std::stoul(it->second, nullptr, 0))).second)
				<< it->second << " listed twice";
		}
	}
	std::set<uint16_t> indices;
	for (const auto &e : entries)
		indices.insert(e.index);
	EXPECT_EQ(listed, indices) << "[MandatoryObjects]/[OptionalObjects]/[ManufacturerObjects] vs the object sections";
	EXPECT_EQ(ini["DeviceInfo"]["NrOfRXPDO"], "2");
	EXPECT_EQ(ini["DeviceInfo"]["NrOfTXPDO"], "2");
}

TEST_F(DriveEds, SizesDefaultsAndAccessMatchOverSdo)
{
	Bench b;
	for (const auto &e : entries) {
		SCOPED_TRACE(e.where());
		uint32_t v = 0;
		unsigned size = 0;
		std::string text;
		ASSERT_EQ(b.upload(e.index, e.sub, v, size, text), 0u) << "upload aborted";
		EXPECT_EQ(size, e.bytes()) << "size on the wire vs the EDS's DataType 0x" << std::hex << e.data_type;
		if (e.bytes()) {
			EXPECT_EQ(v, e.default_raw()) << "value after power-on vs DefaultValue " << e.default_value;
		} else {
			EXPECT_EQ(text, e.default_value);
		}
		if (!e.bytes())
			continue; // the one string, 0x1008, is const: no expedited write applies
		// Writing the default back: read-only objects refuse it as such; writable ones never so
		// (they may refuse it for the state they are in: a mapping while its PDO is on, 0x6060's
		// 0 where only CSP is taken).
		uint32_t code = b.download(e.index, e.sub, e.default_raw(), e.bytes());
		bool ro = e.access == "ro" || e.access == "const";
		if (ro) {
			EXPECT_EQ(code, kAbortReadOnly) << e.access << ": expected a read-only abort";
			continue;
		}
		EXPECT_TRUE(code != kAbortReadOnly && code != kAbortNoObject && code != kAbortNoSub && code != kAbortLength)
			<< e.access << ": abort 0x" << std::hex << code;
		if (e.bytes() < 4) {
			EXPECT_EQ(b.download(e.index, e.sub, 0, 4), kAbortLength)
				<< "a 4-byte write to a " << e.bytes() << "-byte object";
		}
	}
}

TEST_F(DriveEds, PdoMappableWhereTheEdsSays)
{
	Bench b;
	// TPDO2 and RPDO2 are off after power-on (COB-ID bit 31) with empty maps (sub-index 0 = 0):
	// their first entry takes each object in turn.
	for (const auto &e : entries) {
		if (!e.bytes())
			continue;
		SCOPED_TRACE(e.where());
		uint32_t m = uint32_t(e.index) << 16 | uint32_t(e.sub) << 8 | 8 * e.bytes();
		uint32_t t = b.download(0x1A01, 1, m, 4);
		EXPECT_EQ(t, e.mappable ? 0u : kAbortNoMap) << "into TPDO2: abort 0x" << std::hex << t;
		uint32_t r = b.download(0x1601, 1, m, 4);
		bool rx = e.mappable && e.access != "ro" && e.access != "const";
		EXPECT_EQ(r, rx ? 0u : kAbortNoMap) << "into RPDO2: abort 0x" << std::hex << r;
	}
}

TEST_F(DriveEds, EventTpdosGoOutWhenTheirDataChanges)
{
	// The defaults: TPDO1 on, type 255, the statusword.  A master that keeps them sees each
	// change of state, and the state once on entering Operational, without any SYNC.
	Bench b;
	std::vector<db_can_frame> seen;
	auto step = [&] {
		b.now += 1000;
		can_mem_set_time(b.bus.get(), b.now);
		b.drive->process(b.now);
		db_can_frame f;
		while (db_can_recv(b.cp, &f) == 0)
			if (f.id == 0x180u + kNode)
				seen.push_back(f);
	};
	db_can_frame start{};
	start.id = 0x000;
	start.dlc = 2;
	start.data[0] = 0x01;
	start.data[1] = kNode;
	ASSERT_EQ(db_can_send(b.cp, &start), 0);
	for (int i = 0; i < 5; i++)
		step();
	ASSERT_EQ(seen.size(), 1u) << "once on entering Operational, then nothing while nothing changes";
	EXPECT_EQ(seen[0].dlc, 2);
	EXPECT_EQ(seen[0].data[0] | seen[0].data[1] << 8, 0x0240) << "Switch on disabled";
	// Shutdown by SDO: Ready to switch on, one TPDO1 (b.ask drops what follows the answer, so
	// read the change off the drive's counters instead)
	uint32_t sent = b.drive->counters().tpdos_sent;
	EXPECT_EQ(b.download(0x6040, 0, 0x0006, 2), 0u);
	EXPECT_EQ(b.drive->counters().tpdos_sent, sent + 1) << "the statusword's change sent at once";
	for (int i = 0; i < 5; i++)
		step();
	EXPECT_EQ(b.drive->counters().tpdos_sent, sent + 1) << "and only once";
	EXPECT_EQ(b.drive->statusword(), 0x0231);
}
