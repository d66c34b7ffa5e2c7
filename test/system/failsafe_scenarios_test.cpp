// SPDX-License-Identifier: Apache-2.0
//
// Every failsafe as a simulation: each config/scenarios/fault-*.ini scripts a fault in the first
// dive and says, in [expect], which failsafe the control stack must announce, by when, and how
// soon the robot must be at the surface.  divebuddy-sim checks those against ground truth and
// the control stack's console; this test runs them all and asserts the checks ran and passed.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <dirent.h>
#include <string>
#include <vector>

#include "test_proc.h"

namespace {

std::vector<std::string> fault_scenarios()
{
	std::vector<std::string> out;
	if (DIR *d = opendir("config/scenarios")) {
		while (dirent *e = readdir(d)) {
			std::string f = e->d_name;
			if (f.rfind("fault-", 0) == 0 && f.size() > 4 && f.substr(f.size() - 4) == ".ini")
				out.push_back("config/scenarios/" + f);
		}
		closedir(d);
	}
	std::sort(out.begin(), out.end());
	return out;
}

class FailsafeScenario : public ::testing::TestWithParam<std::string> {};

TEST_P(FailsafeScenario, ActsWithinItsTimeBound)
{
	dbtest::TempDir dir;
	dbtest::Result r = dbtest::run({dbtest::bin("divebuddy-sim"), "--launch", "--scenario", GetParam(), "--quiet",
					"--run-dir", dir.path});
	EXPECT_EQ(r.status, 0) << GetParam() << "\n" << r.out << r.err;
	EXPECT_EQ(r.out.find("FAILED"), std::string::npos) << r.out;
	std::string ev = dbtest::slurp(dir.file("events.log"));
	if (dbtest::slurp(GetParam()).find("[faults]") != std::string::npos) {
		EXPECT_NE(ev.find(" fault "), std::string::npos) << "the fault was never switched on:\n" << ev;
	}
	std::string png = dbtest::slurp(dir.file("oled.png"));
	EXPECT_EQ(png.substr(1, 3), "PNG") << "the simulator saves the operator's OLED as the run left it";
	// The control stack's black box holds the failsafe, the mode changes and the snapshots.
	dbtest::Result bb = dbtest::run({dbtest::bin("divebuddy-blackbox"), dir.file("blackbox.dbb"), "--summary",
					 "--csv", dir.file("bb.csv")});
	EXPECT_EQ(bb.status, 0) << bb.out << bb.err;
	if (GetParam().find("fault-sensors") == std::string::npos) {
		// The summary line reads "records: N  MODE n  COMMAND n  FAILSAFE n ...".
		size_t at = bb.out.find("FAILSAFE ");
		long failsafes = at == std::string::npos ? -1 : std::atol(bb.out.c_str() + at + 9);
		EXPECT_GE(failsafes, 1) << "the failsafe must be in the black box:\n" << bb.out;
	}
	EXPECT_GT(dbtest::slurp(dir.file("bb.csv")).size(), 10000u) << "50 Hz snapshots for the whole run";
	bool judged = r.out.find("check control says") != std::string::npos ||
		      r.out.find("check surfaced within") != std::string::npos;
	if (GetParam().find("fault-sensors") == std::string::npos) { // that one is a catalogue, disarmed
		EXPECT_TRUE(judged) << "a failsafe scenario must assert the action and its time bound:\n" << r.out;
	}
}

std::string name_of(const ::testing::TestParamInfo<std::string> &p)
{
	std::string n = p.param.substr(p.param.rfind('/') + 1);
	n = n.substr(0, n.size() - 4);
	for (char &c : n)
		if (!isalnum((unsigned char)c))
			c = '_';
	return n;
}

INSTANTIATE_TEST_SUITE_P(AllFaults, FailsafeScenario, ::testing::ValuesIn(fault_scenarios()), name_of);

TEST(FailsafeScenarios, EveryFailsafeTheSimulatorCanCauseHasOne)
{
	std::vector<std::string> s = fault_scenarios();
	for (const char *want : {"fault-vision-kill", "fault-link-cut", "fault-leak", "fault-drive-dead", "fault-imu",
				 "fault-depth-sensor", "fault-battery", "fault-overheat", "fault-kill",
				 "fault-depth-limit", "fault-capsize", "fault-overrun", "fault-pilot-input",
				 "fault-drives-lost", "fault-gcs-lost", "fault-hull-pressure", "fault-hull-temp"}) {
		bool found = false;
		for (const std::string &f : s)
			found |= f.find(std::string(want) + ".ini") != std::string::npos;
		EXPECT_TRUE(found) << want << ".ini missing";
	}
}

} // namespace
