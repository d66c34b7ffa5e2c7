// SPDX-License-Identifier: Apache-2.0
//
// Every program rejects unknown flags and bad values with a usage line and exit code 2, and
// explains a bad configuration with file, line and key.
#include <cstring>
#include <fstream>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <thread>

#include "db_frame_ring.h"
#include "test_proc.h"

namespace {

using dbtest::bin;
using dbtest::run;

struct Case {
	std::vector<std::string> args;
	const char *expect_in_stderr;
};

void expect_usage_error(const Case &c)
{
	auto r = run(c.args);
	std::string cmd;
	for (const auto &a : c.args)
		cmd += a + " ";
	EXPECT_EQ(r.status, 2) << cmd << "\nstderr: " << r.err;
	EXPECT_NE(r.err.find(c.expect_in_stderr), std::string::npos)
		<< cmd << "\nexpected '" << c.expect_in_stderr << "' in stderr, got: " << r.err;
}

TEST(Cli, HelpExitsZeroAndDocumentsFlags)
{
	for (const char *p : {"divebuddy-control", "divebuddy-sim", "divebuddy-vision", "divebuddy-keygen",
			      "divebuddy-drives", "divebuddy-cmd", "divebuddy-tags"}) {
		auto r = run({bin(p), "--help"});
		EXPECT_EQ(r.status, 0) << p;
		EXPECT_NE(r.out.find("usage: "), std::string::npos) << p << " --help printed: " << r.out;
	}
}

TEST(Cli, UnknownFlagsAndBadValuesExitTwoWithUsage)
{
	const std::string sc = "config/scenarios/first-dive.ini";
	const Case cases[] = {
		{{bin("divebuddy-control"), "--bogus"}, "usage:"},
		{{bin("divebuddy-control"), "stray"}, "usage:"},
		{{bin("divebuddy-control"), "--config"}, "needs a value"},
		{{bin("divebuddy-control"), "--backend", "warp", "--allow-unsigned"}, "unknown HAL backend"},
		{{bin("divebuddy-sim"), "--bogus"}, "usage:"},
		{{bin("divebuddy-sim")}, "--scenario FILE is required"},
		{{bin("divebuddy-sim"), "--scenario", sc, "--speed", "fast"}, "--speed"},
		{{bin("divebuddy-sim"), "--scenario", sc, "--speed", "-1"}, "--speed"},
		{{bin("divebuddy-sim"), "--scenario", sc, "--seed", "1.5"}, "--seed"},
		{{bin("divebuddy-vision"), "--bogus"}, "usage:"},
		{{bin("divebuddy-vision"), "--mission", "config/missions/first-dive.mission"}, "exactly one of"},
		{{bin("divebuddy-vision"), "--mission", "x", "--target", "nohost", "--allow-unsigned"}, "--target"},
		{{bin("divebuddy-vision"), "--port", "99999"}, "--port"},
		{{bin("divebuddy-vision"), "--period", "5"}, "--period"},
		{{bin("divebuddy-sim"), "--scenario", sc, "-qZ"}, "unknown option '-Z'"},
		{{bin("divebuddy-sim"), "--scenario", sc, "-qs"}, "option '-s' needs a value"},
		{{bin("divebuddy-sim"), "--scenario", sc, "-s", "/tmp/" + std::string(200, 's')}, "--socket"},
		{{bin("divebuddy-sim"), "--scenario", sc, "--run-dir", "/tmp/" + std::string(120, 'r')}, "--socket"},
		{{bin("divebuddy-sim"), "--scenario", "config/scenarios/pool-diver.ini", "--record", "--no-camera"},
		 "--no-camera turns it off"},
		{{bin("divebuddy-framegrab"), "--ring", "/x", "-Q"}, "unknown option '-Q'"},
		{{bin("divebuddy-keygen")}, "usage:"},
		{{bin("divebuddy-keygen"), "--bogus"}, "usage:"},
		{{bin("divebuddy-drives")}, "--can IFACE is required"},
		{{bin("divebuddy-drives"), "--can", "vcan0", "--hold", "-1"}, "--hold"},
		{{bin("divebuddy-drives"), "--can", "vcan0", "--pdo-timeout-ms", "0"}, "--pdo-timeout-ms"},
		{{bin("divebuddy-drives"), "--can", "vcan0", "--nodes", "11,11"}, "--nodes '11,11'"},
		{{bin("divebuddy-drives"), "--can", "vcan0", "--nodes", "0"}, "--nodes '0'"},
		{{bin("divebuddy-drives"), "--can", "vcan0", "--nodes", "128"}, "--nodes '128'"},
		{{bin("divebuddy-drives"), "--can", "vcan0", "--nodes", "11,"}, "--nodes '11,'"},
		{{bin("divebuddy-drives"), "--can", "vcan0", "--nodes", "1,2,3,4,5,6,7"}, "--nodes"},
		{{bin("divebuddy-cmd")}, "--key FILE is required"},
		// A bad step is refused before anything is sent, even after good ones.
		{{bin("divebuddy-cmd"), "--key", "/nonexistent", "arm", "surge", "2"}, "surge '2'"},
		{{bin("divebuddy-cmd"), "--key", "/nonexistent", "wait", "-1"}, "wait '-1'"},
		{{bin("divebuddy-cmd"), "--key", "/nonexistent", "fly"}, "bad step 'fly'"},
		{{bin("divebuddy-sim"), "--emulate-drives", "vcan0", "--drive-faults", "1 melt 2"}, "--drive-faults"},
		{{bin("divebuddy-sim"), "--emulate-drives", "vcan0", "--drive-faults", "1 corrupt"}, "--drive-faults '1 corrupt'"},
		{{bin("divebuddy-sim"), "--emulate-drives", "vcan0", "--drive-faults", "1 garbage 2 3"}, "--drive-faults '1 garbage 2 3'"},
		{{bin("divebuddy-sim"), "--emulate-drives", "vcan0", "--drive-faults", "-1 fault 2"}, "--drive-faults '-1 fault 2'"},
		{{bin("divebuddy-sim"), "--scenario", "config/scenarios/fault-leak.ini", "--emulate-devices", "/tmp"}, "[faults] are played"},
		{{bin("divebuddy-sim"), "--emulate-drives", "vcan0", "--for", "-3"}, "--for"},
	};
	for (const auto &c : cases)
		expect_usage_error(c);
}

// A copy of a config file with one line replaced (or removed when with is empty).
std::string edited(const dbtest::TempDir &t, const std::string &src, const std::string &line_start,
		   const std::string &with)
{
	std::string text = dbtest::slurp(src), out;
	std::istringstream in(text);
	std::string line;
	bool found = false;
	while (std::getline(in, line)) {
		if (!found && line.rfind(line_start, 0) == 0) {
			found = true;
			if (!with.empty())
				out += with + "\n";
			continue;
		}
		out += line + "\n";
	}
	EXPECT_TRUE(found) << line_start << " not in " << src;
	std::string path = t.file("edited.ini");
	std::ofstream(path) << out;
	return path;
}

TEST(Cli, BadRobotDescriptionNamesFileLineAndKey)
{
	dbtest::TempDir t;
	auto path = edited(t, "config/aqua.ini", "mass_kg", "mass_kg = heavy");
	auto r = run({bin("divebuddy-control"), "--robot", path, "--allow-unsigned"});
	EXPECT_EQ(r.status, 2) << r.err;
	EXPECT_NE(r.err.find(path + ":18: [body] mass_kg: 'heavy' is not a number"), std::string::npos) << r.err;

	path = edited(t, "config/aqua.ini", "drag_coefficient = 0.9", "");
	r = run({bin("divebuddy-sim"), "--robot", path, "--scenario", "config/scenarios/first-dive.ini"});
	EXPECT_EQ(r.status, 2) << r.err;
	EXPECT_NE(r.err.find("[body] drag_coefficient: missing required key"), std::string::npos) << r.err;

	path = edited(t, "config/control.ini", "kp = ", "kp = 1e9");
	r = run({bin("divebuddy-control"), "--config", path, "--allow-unsigned"});
	EXPECT_EQ(r.status, 2) << r.err;
	EXPECT_NE(r.err.find("[depth] kp: 1e+09 is out of range"), std::string::npos) << r.err;

	r = run({bin("divebuddy-sim"), "--scenario", "/nonexistent.ini"});
	EXPECT_EQ(r.status, 2);
	EXPECT_NE(r.err.find("/nonexistent.ini: cannot open"), std::string::npos) << r.err;
}

TEST(Cli, SigningKeyIsRequiredAndMustBePrivate)
{
	dbtest::TempDir t;
	auto r = run({bin("divebuddy-control")});
	EXPECT_EQ(r.status, 2);
	EXPECT_NE(r.err.find("no MAVLink signing key"), std::string::npos) << r.err;

	std::string key = t.file("k");
	ASSERT_EQ(run({bin("divebuddy-keygen"), key}).status, 0);
	struct stat st;
	ASSERT_EQ(stat(key.c_str(), &st), 0);
	EXPECT_EQ(st.st_mode & 0777, 0600u);
	EXPECT_EQ(run({bin("divebuddy-keygen"), key}).status, 1) << "overwrote an existing key";

	chmod(key.c_str(), 0644);
	r = run({bin("divebuddy-control"), "--key", key, "--backend", "fake"});
	EXPECT_EQ(r.status, 2);
	EXPECT_NE(r.err.find("chmod 600"), std::string::npos) << r.err;
}

TEST(Cli, BadMissionFileNamesLine)
{
	dbtest::TempDir t;
	std::string m = t.file("bad.mission");
	std::ofstream(m) << "arm\ndepth 2.0 0.2\n";
	auto r = run({bin("divebuddy-vision"), "--mission", m, "--target", "127.0.0.1:14550", "--allow-unsigned"});
	EXPECT_EQ(r.status, 2);
	EXPECT_NE(r.err.find(m + ":2: missing values"), std::string::npos) << r.err;
}

// divebuddy-framegrab against a ring it must not trust (a width its row buffer once could not
// hold), and one still being built (it waits for it, as for a ring not there yet).
TEST(Cli, FramegrabRefusesABadRingAndWaitsForAHalfBuiltOne)
{
	const std::string name = "/divebuddy-test-fg-" + std::to_string(getpid());
	db_frame_ring w;
	char err[DB_FRAME_RING_ERR_LEN];
	ASSERT_EQ(db_frame_ring_create(&w, name.c_str(), 64, 32, err), 0) << err;
	w.h->width = 100000;
	w.h->stride = 300000;
	auto r = run({bin("divebuddy-framegrab"), "--ring", name, "--wait", "0.3", "--out", "/tmp"});
	EXPECT_EQ(r.status, 1) << "must refuse, not crash: " << r.err;
	EXPECT_NE(r.err.find("width 100000"), std::string::npos) << r.err;

	// Half-built: no magic yet.  It is finished (and a frame written) while framegrab waits.
	w.h->width = 64;
	w.h->stride = 64 * 3;
	w.h->magic = 0;
	dbtest::TempDir t;
	pid_t g = dbtest::start({bin("divebuddy-framegrab"), "--ring", name, "--wait", "10", "--out", t.path},
				t.file("out"), t.file("err"));
	ASSERT_GT(g, 0);
	std::this_thread::sleep_for(std::chrono::milliseconds(400));
	w.h->magic = DB_FRAME_RING_MAGIC;
	std::memset(db_frame_ring_begin(&w, 1), 0x40, 64 * 3 * 32);
	db_frame_ring_commit(&w, 1, 0);
	EXPECT_EQ(dbtest::wait_exit(g), 0) << dbtest::slurp(t.file("err"));
	EXPECT_NE(dbtest::slurp(t.file("out")).find("frame 1 t 0.000 s 64x32 checksum ok"), std::string::npos)
		<< dbtest::slurp(t.file("out")) << dbtest::slurp(t.file("err"));
	EXPECT_EQ(dbtest::slurp(t.file("frame-000001.ppm")).size(), 13u + 64u * 32u * 3u);
	db_frame_ring_close(&w);
}

} // namespace
