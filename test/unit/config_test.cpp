// SPDX-License-Identifier: Apache-2.0
//
// The table-driven INI loader (common/config.c) and the robot description on top of it
// (common/robot.c): every value type, defaults, each error path with its errno, line and key, and
// the real config/aqua.ini plus broken copies of it.  Fixtures are written to a per-test directory
// under /tmp; run from the repository root (config/aqua.ini).
#include <gtest/gtest.h>

#include <cerrno>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <unistd.h>

#include "db_config.h"
#include "db_robot.h"

namespace {

// A directory under /tmp that lives as long as the test, with every file written into it.
class TempDir {
public:
	TempDir()
	{
		char tmpl[] = "/tmp/db_config_test.XXXXXX";
		const char *d = mkdtemp(tmpl);
		if (d)
			dir_ = d;
	}
	~TempDir()
	{
		for (const std::string &f : files_)
			unlink(f.c_str());
		if (!dir_.empty())
			rmdir(dir_.c_str());
	}
	TempDir(const TempDir &) = delete;
	TempDir &operator=(const TempDir &) = delete;

	bool ok() const { return !dir_.empty(); }
	std::string write(const std::string &name, const std::string &text)
	{
		std::string path = dir_ + "/" + name;
		std::ofstream(path, std::ios::binary) << text;
		files_.insert(path);
		return path;
	}
	std::string path(const std::string &name) const { return dir_ + "/" + name; }

private:
	std::string dir_;
	std::set<std::string> files_;
};

std::string read_all(const char *path)
{
	std::ifstream in(path, std::ios::binary);
	std::stringstream ss;
	ss << in.rdbuf();
	return ss.str();
}

bool contains(const std::string &s, const std::string &what)
{
	return s.find(what) != std::string::npos;
}

// ---- db_config_load on a table of every type ----------------------------------------------------

struct Out {
	double d;
	int i;
	bool b;
	char s[8];
	double v[3];
	int iv[2];
	// keys with defaults
	double d_dflt;
	int i_dflt;
	bool b_dflt;
	char s_dflt[16];
	double v_dflt[2];
};

#define OFF(f) offsetof(Out, f)
const db_config_key kKeys[] = {
	{"num", "d", DB_CONFIG_DOUBLE, OFF(d), 0, -10, 10, nullptr, "a double, m"},
	{"num", "i", DB_CONFIG_INT, OFF(i), 0, 0, 100, nullptr, "an int, 0..100"},
	{"flag", "b", DB_CONFIG_BOOL, OFF(b), 0, 0, 0, nullptr, "a bool"},
	{"text", "s", DB_CONFIG_STRING, OFF(s), sizeof(Out::s), 0, 0, nullptr, "short text"},
	{"num", "v", DB_CONFIG_DOUBLES, OFF(v), 3, -5, 5, nullptr, "three doubles"},
	{"num", "iv", DB_CONFIG_INTS, OFF(iv), 2, 0, 10, nullptr, "two ints"},
	{"num", "d_dflt", DB_CONFIG_DOUBLE, OFF(d_dflt), 0, 0, 10, "2.5", "defaulted double"},
	{"num", "i_dflt", DB_CONFIG_INT, OFF(i_dflt), 0, 0, 10, "7", "defaulted int"},
	{"flag", "b_dflt", DB_CONFIG_BOOL, OFF(b_dflt), 0, 0, 0, "yes", "defaulted bool"},
	{"text", "s_dflt", DB_CONFIG_STRING, OFF(s_dflt), sizeof(Out::s_dflt), 0, 0, "fallback",
	 "defaulted text"},
	{"num", "v_dflt", DB_CONFIG_DOUBLES, OFF(v_dflt), 2, -1, 1, "0.5 -0.5", "defaulted doubles"},
};
#undef OFF
constexpr size_t kNKeys = sizeof kKeys / sizeof kKeys[0];

// Lines 1..10; the required keys only, so every defaulted key takes its default.
const char kValid[] = "; comment line 1\n"       // 1
		      "[num]\n"                  // 2
		      "d = -3.25   ; inline\n"   // 3
		      "i = 42\n"                 // 4
		      "v = 1.5 -2 4e-1\n"        // 5
		      "iv = 3, 9\n"              // 6
		      "[flag]\n"                 // 7
		      "b = On\n"                 // 8
		      "[text]\n"                 // 9
		      "s = hello\n";             // 10

class ConfigLoad : public ::testing::Test {
protected:
	void SetUp() override { ASSERT_TRUE(tmp_.ok()) << "mkdtemp failed: " << strerror(errno); }

	// Write text as a file and load it with kKeys.
	int load(const std::string &text, Out *out = nullptr)
	{
		path_ = tmp_.write("test.ini", text);
		Out local;
		memset(&local, 0x5a, sizeof local);
		memset(err_, 0, sizeof err_);
		return db_config_load(path_.c_str(), kKeys, kNKeys, out ? out : &local, err_);
	}

	// Replace the line of kValid that starts with `start` by `line` (without newline).
	static std::string with_line(const std::string &start, const std::string &line)
	{
		std::string text = kValid;
		size_t at = text.find("\n" + start);
		EXPECT_NE(at, std::string::npos) << "fixture has no line starting with " << start;
		size_t end = text.find('\n', at + 1);
		return text.substr(0, at + 1) + line + text.substr(end);
	}

	// Expect -EINVAL and a message "path:line: [section] key: ..." mentioning `why`.
	void expect_error(int rc, int line, const std::string &section, const std::string &key,
			  const std::string &why)
	{
		EXPECT_EQ(rc, -EINVAL) << "expected -EINVAL (" << -EINVAL << "), got " << rc
				       << "; err: " << err_;
		std::string want = path_ + ":" + std::to_string(line) + ": [" + section + "] " + key + ": ";
		std::string got = err_;
		EXPECT_EQ(got.substr(0, want.size()), want) << "expected the message to start with '"
							    << want << "', got '" << got << "'";
		EXPECT_TRUE(contains(got, why))
			<< "expected the message to mention '" << why << "', got '" << got << "'";
		EXPECT_EQ(got.find('\n'), std::string::npos) << "message is one line: '" << got << "'";
	}

	TempDir tmp_;
	std::string path_;
	char err_[DB_CONFIG_ERR_LEN];
};

TEST_F(ConfigLoad, ValidFileLoadsEveryTypeAndAppliesDefaults)
{
	Out o;
	memset(&o, 0x5a, sizeof o);
	int rc = load(kValid, &o);
	ASSERT_EQ(rc, 0) << "expected 0, got " << rc << ": " << err_;
	EXPECT_EQ(err_[0], '\0') << "err should be empty on success, got '" << err_ << "'";
	EXPECT_EQ(o.d, -3.25) << "double";
	EXPECT_EQ(o.i, 42) << "int";
	EXPECT_TRUE(o.b) << "bool 'On' should be true";
	EXPECT_STREQ(o.s, "hello") << "string";
	EXPECT_EQ(o.v[0], 1.5) << "doubles[0]";
	EXPECT_EQ(o.v[1], -2.0) << "doubles[1]";
	EXPECT_EQ(o.v[2], 0.4) << "doubles[2]";
	EXPECT_EQ(o.iv[0], 3) << "ints[0] (comma-separated)";
	EXPECT_EQ(o.iv[1], 9) << "ints[1]";
	// defaults
	EXPECT_EQ(o.d_dflt, 2.5) << "default double";
	EXPECT_EQ(o.i_dflt, 7) << "default int";
	EXPECT_TRUE(o.b_dflt) << "default bool 'yes'";
	EXPECT_STREQ(o.s_dflt, "fallback") << "default string";
	EXPECT_EQ(o.v_dflt[0], 0.5) << "default doubles[0]";
	EXPECT_EQ(o.v_dflt[1], -0.5) << "default doubles[1]";
}

TEST_F(ConfigLoad, GivenValueOverridesDefault)
{
	Out o;
	std::string text = std::string(kValid) + "[num]\nd_dflt = 9\ni_dflt = 0\n[flag]\nb_dflt = no\n"
						 "[text]\ns_dflt = given\n";
	int rc = load(text, &o);
	ASSERT_EQ(rc, 0) << "expected 0, got " << rc << ": " << err_;
	EXPECT_EQ(o.d_dflt, 9.0);
	EXPECT_EQ(o.i_dflt, 0);
	EXPECT_FALSE(o.b_dflt) << "'no' should be false";
	EXPECT_STREQ(o.s_dflt, "given");
}

TEST_F(ConfigLoad, RangeBoundsAreInclusiveAndStringMayFillBuffer)
{
	Out o;
	std::string text = with_line("d =", "d = 10");
	text = text.replace(text.find("i = 42"), 6, "i = 0");
	text = text.replace(text.find("s = hello"), 9, "s = 1234567"); // 7 chars + NUL = sizeof s
	int rc = load(text, &o);
	ASSERT_EQ(rc, 0) << "expected 0, got " << rc << ": " << err_;
	EXPECT_EQ(o.d, 10.0);
	EXPECT_EQ(o.i, 0);
	EXPECT_STREQ(o.s, "1234567");
}

TEST(ConfigParseValue, BooleanSpellings)
{
	const db_config_key k = {"s", "b", DB_CONFIG_BOOL, 0, 0, 0, 0, nullptr, nullptr};
	char why[128];
	const struct {
		const char *text;
		bool want;
	} cases[] = {{"true", true}, {"TRUE", true}, {"yes", true}, {"on", true}, {"1", true},
		     {"false", false}, {"No", false}, {"off", false}, {"0", false}};
	for (const auto &c : cases) {
		bool v = !c.want;
		int rc = db_config_parse_value(&k, c.text, &v, why, sizeof why);
		EXPECT_EQ(rc, 0) << "'" << c.text << "': expected 0, got " << rc << ": " << why;
		EXPECT_EQ(v, c.want) << "'" << c.text << "'";
	}
	bool v = false;
	int rc = db_config_parse_value(&k, "maybe", &v, why, sizeof why);
	EXPECT_EQ(rc, -EINVAL) << "'maybe': expected -EINVAL, got " << rc;
	EXPECT_TRUE(contains(why, "maybe")) << "why: " << why;
}

TEST(ConfigParseValue, NumbersRejectJunkNonFiniteAndOutOfRange)
{
	const db_config_key kd = {"s", "d", DB_CONFIG_DOUBLE, 0, 0, -1, 1, nullptr, nullptr};
	const db_config_key ki = {"s", "i", DB_CONFIG_INT, 0, 0, -1, 1, nullptr, nullptr};
	char why[128];
	double d = 0;
	int i = 0;
	for (const char *bad : {"", "abc", "1.0x", "nan", "inf", "1e999", "0.5 0.5"}) {
		int rc = db_config_parse_value(&kd, bad, &d, why, sizeof why);
		EXPECT_EQ(rc, -EINVAL) << "double '" << bad << "': expected -EINVAL, got " << rc;
	}
	for (const char *bad : {"", "1.5", "x", "99999999999"}) {
		int rc = db_config_parse_value(&ki, bad, &i, why, sizeof why);
		EXPECT_EQ(rc, -EINVAL) << "int '" << bad << "': expected -EINVAL, got " << rc;
	}
	int rc = db_config_parse_value(&kd, "1.0001", &d, why, sizeof why);
	EXPECT_EQ(rc, -ERANGE) << "double out of range: expected -ERANGE, got " << rc;
	EXPECT_TRUE(contains(why, "out of range")) << "why: " << why;
	rc = db_config_parse_value(&ki, "-2", &i, why, sizeof why);
	EXPECT_EQ(rc, -ERANGE) << "int out of range: expected -ERANGE, got " << rc;
	rc = db_config_parse_value(&kd, "-0.75", &d, why, sizeof why);
	EXPECT_EQ(rc, 0) << why;
	EXPECT_EQ(d, -0.75);
}

TEST_F(ConfigLoad, UnknownKey)
{
	std::string text = with_line("i =", "i = 42\nspeed = 3"); // "speed" on line 5
	expect_error(load(text), 5, "num", "speed", "unknown key");
}

TEST_F(ConfigLoad, KeyInWrongSectionIsUnknown)
{
	std::string text = std::string(kValid) + "d = 1\n"; // line 11, in [text]
	expect_error(load(text), 11, "text", "d", "unknown key");
}

TEST_F(ConfigLoad, DuplicateKeyNamesBothLines)
{
	std::string text = std::string(kValid) + "[num]\ni = 43\n"; // second i on line 12
	int rc = load(text);
	expect_error(rc, 12, "num", "i", "duplicate key");
	EXPECT_TRUE(contains(err_, "line 4")) << "expected the first line (4) in: " << err_;
}

TEST_F(ConfigLoad, NonNumber)
{
	expect_error(load(with_line("d =", "d = fast")), 3, "num", "d", "'fast' is not a number");
	EXPECT_TRUE(contains(err_, "(a double, m)")) << "expected the key's help in: " << err_;
	expect_error(load(with_line("i =", "i = 4.5")), 4, "num", "i", "not an integer");
	expect_error(load(with_line("v =", "v = 1 x 3")), 5, "num", "v", "value 2 'x'");
	expect_error(load(with_line("b =", "b = perhaps")), 8, "flag", "b", "not a boolean");
}

TEST_F(ConfigLoad, OutOfRange)
{
	expect_error(load(with_line("d =", "d = 10.5")), 3, "num", "d", "out of range [-10, 10]");
	expect_error(load(with_line("i =", "i = 101")), 4, "num", "i", "out of range");
	expect_error(load(with_line("v =", "v = 1 2 6")), 5, "num", "v", "value 3 (6) is out of range");
	expect_error(load(with_line("iv =", "iv = -1 2")), 6, "num", "iv", "value 1 (-1) is out of range");
}

TEST_F(ConfigLoad, WrongCountInList)
{
	expect_error(load(with_line("v =", "v = 1 2")), 5, "num", "v", "2 values given, 3 expected");
	expect_error(load(with_line("v =", "v = 1 2 3 4")), 5, "num", "v", "more than 3 values");
	expect_error(load(with_line("iv =", "iv = 1")), 6, "num", "iv", "1 value given, 2 expected");
}

TEST_F(ConfigLoad, TooLongString)
{
	expect_error(load(with_line("s =", "s = 12345678")), 10, "text", "s",
		     "longer than 7 characters");
}

TEST_F(ConfigLoad, MissingRequiredKey)
{
	std::string text = kValid;
	text.erase(text.find("i = 42\n"), 7); // now 9 lines
	int rc = load(text);
	EXPECT_EQ(rc, -EINVAL) << "expected -EINVAL, got " << rc << ": " << err_;
	std::string got = err_;
	EXPECT_EQ(got.rfind(path_ + ":", 0), 0u) << "expected the path first, got: " << got;
	EXPECT_TRUE(contains(got, "[num] i: missing required key"))
		<< "expected '[num] i: missing required key' in: " << got;
	EXPECT_TRUE(contains(got, "(an int, 0..100)")) << "expected the key's help in: " << got;
}

TEST_F(ConfigLoad, SyntaxError)
{
	std::string text = with_line("i =", "i = 42\nthis line has no equals sign"); // line 5
	int rc = load(text);
	EXPECT_EQ(rc, -EINVAL) << "expected -EINVAL, got " << rc << ": " << err_;
	std::string want = path_ + ":5: syntax error";
	EXPECT_EQ(std::string(err_).substr(0, want.size()), want)
		<< "expected '" << want << "...', got '" << err_ << "'";

	rc = load(std::string(kValid) + "[broken\n"); // unterminated section header, line 11
	EXPECT_EQ(rc, -EINVAL) << "expected -EINVAL, got " << rc << ": " << err_;
	want = path_ + ":11: syntax error";
	EXPECT_EQ(std::string(err_).substr(0, want.size()), want)
		<< "expected '" << want << "...', got '" << err_ << "'";
}

TEST_F(ConfigLoad, MissingFileIsENOENT)
{
	Out o;
	std::string path = tmp_.path("does-not-exist.ini");
	int rc = db_config_load(path.c_str(), kKeys, kNKeys, &o, err_);
	EXPECT_EQ(rc, -ENOENT) << "expected -ENOENT (" << -ENOENT << "), got " << rc;
	EXPECT_TRUE(contains(err_, path)) << "expected the path in: " << err_;
}

// The loader reports the first problem in the file ("the first error is the one to fix first",
// common/config.c fail()).
TEST_F(ConfigLoad, FirstErrorInFileIsReported)
{
	std::string text = with_line("d =", "d = fast\ni = 200"); // errors on lines 3 and 4
	expect_error(load(text), 3, "num", "d", "not a number");

	// A syntax error on line 3 and an unknown key on line 6: line 3 is the first.
	text = "[num]\nd = 1\nno equals sign here\ni = 4\nv = 1 2 3\nbogus = 1\n";
	int rc = load(text);
	EXPECT_EQ(rc, -EINVAL) << "expected -EINVAL, got " << rc;
	std::string want = path_ + ":3: ";
	EXPECT_EQ(std::string(err_).substr(0, want.size()), want)
		<< "expected the first error (line 3) to be reported, got '" << err_ << "'";
}

// libinih reads at most INI_MAX_LINE (200) bytes per call; a longer line must not turn into
// phantom lines that shift every later line number or parse a comment's tail as a key.
TEST_F(ConfigLoad, LongCommentLineIsIgnoredAndLineNumbersStayRight)
{
	std::string comment = "; " + std::string(300, 'x') + " = 1\n";
	std::string text = comment + std::string(kValid).substr(std::string(kValid).find('\n') + 1);
	Out o;
	int rc = load(text, &o);
	EXPECT_EQ(rc, 0) << "a 300-character comment line should be ignored; got " << rc << ": " << err_;

	text = comment + "[num]\nbogus = 1\n"; // the unknown key is on line 3
	expect_error(load(text), 3, "num", "bogus", "unknown key");
}

// libinih's buffer holds 199 characters: a setting of exactly 199 fits, 200 does not.
TEST_F(ConfigLoad, LineOfExactly199CharactersIsAccepted)
{
	std::string pad = "s = hello";
	std::string line = pad + std::string(199 - pad.size() - 2, ' ') + ";x"; // 199 characters
	ASSERT_EQ(line.size(), 199u);
	Out o;
	int rc = load(with_line("s =", line), &o);
	EXPECT_EQ(rc, 0) << "a 199-character line must load; got " << rc << ": " << err_;
	EXPECT_STREQ(o.s, "hello");

	std::string longer = line + "x"; // 200: one too many (a setting, not a comment)
	rc = load(with_line("s =", longer));
	EXPECT_EQ(rc, -EINVAL) << err_;
	EXPECT_TRUE(contains(err_, path_ + ":10: line longer than 199 characters")) << err_;
}

// A NUL byte would end the line early for libinih: an error of its own at its line, and the
// line after it is still read as a line (the old reader took it for the rest of a long line).
TEST_F(ConfigLoad, NulByteIsReportedAtItsLineWithoutSwallowingTheNext)
{
	std::string text = std::string("[num]\nd = 1\0junk\n", 17) + "i = 4\n";
	ASSERT_EQ(text.size(), 23u);
	int rc = load(text);
	EXPECT_EQ(rc, -EINVAL) << err_;
	EXPECT_TRUE(contains(err_, path_ + ":2: NUL byte")) << err_;

	// The NUL in a comment: still reported, and line numbers after it stay right.
	text = std::string("; a\0b\n", 6) + "[num]\nbogus = 1\n";
	rc = load(text);
	EXPECT_TRUE(contains(err_, path_ + ":1: NUL byte")) << err_;
}

// libinih takes an indented line as the continuation of the previous value: refused, by name.
TEST_F(ConfigLoad, IndentedSettingIsRefusedIndentedCommentIsNot)
{
	std::string text = with_line("i =", "i = 42\n   bogus = 1");
	int rc = load(text);
	EXPECT_EQ(rc, -EINVAL) << err_;
	EXPECT_TRUE(contains(err_, path_ + ":5: indented line: settings must start at the beginning of the line"))
		<< err_;
	Out o;
	rc = load(with_line("i =", "i = 42\n\t; an indented comment\n   \n"), &o);
	EXPECT_EQ(rc, 0) << err_;
	EXPECT_EQ(o.i, 42);
}

// Every shipped configuration still loads as far as indentation goes: none relies on it.
TEST(ConfigShipped, NoShippedIniIsIndented)
{
	FILE *p = popen("find config -name '*.ini'", "r");
	ASSERT_NE(p, nullptr);
	char path[512];
	int files = 0;
	while (fgets(path, sizeof path, p)) {
		path[strcspn(path, "\n")] = '\0';
		files++;
		std::istringstream in(read_all(path));
		int n = 0;
		for (std::string line; std::getline(in, line);) {
			n++;
			size_t at = line.find_first_not_of(" \t");
			if (at != 0 && at != std::string::npos && line[at] != ';' && line[at] != '#' && line[at] != '\r')
				ADD_FAILURE() << path << ":" << n << " is indented: '" << line << "'";
		}
	}
	pclose(p);
	EXPECT_GT(files, 5) << "run from the repository root";
}

// A long reason from the list-key hook reaches the message whole.
int long_why(void *, const char *, const char *name, const char *, int, char *why, size_t whylen)
{
	if (strcmp(name, "item"))
		return 0;
	std::string w = "bad item (one of " + std::string(300, 'a') + " THE-END)";
	snprintf(why, whylen, "%s", w.c_str());
	return -1;
}

TEST_F(ConfigLoad, LongListKeyMessageIsNotCut)
{
	path_ = tmp_.write("list.ini", std::string(kValid) + "item = 3\n");
	Out o;
	int rc = db_config_load_ext(path_.c_str(), kKeys, kNKeys, &o, long_why, nullptr, err_);
	EXPECT_EQ(rc, -EINVAL);
	EXPECT_TRUE(contains(err_, path_ + ":11: [text] item: bad item")) << err_;
	EXPECT_TRUE(contains(err_, "THE-END)")) << "cut short (" << strlen(err_) << " characters): " << err_;
}

// db_config_load_lines says where each key was set, 0 for a default.
TEST_F(ConfigLoad, LinesTellWhereEachKeyWasSet)
{
	path_ = tmp_.write("lines.ini", kValid);
	Out o;
	int lines[kNKeys];
	memset(lines, 0x5a, sizeof lines);
	ASSERT_EQ(db_config_load_lines(path_.c_str(), kKeys, kNKeys, &o, nullptr, nullptr, lines, err_), 0) << err_;
	const int want[kNKeys] = {3, 4, 8, 10, 5, 6, 0, 0, 0, 0, 0};
	for (size_t i = 0; i < kNKeys; i++)
		EXPECT_EQ(lines[i], want[i]) << "[" << kKeys[i].section << "] " << kKeys[i].name;
	EXPECT_EQ(db_config_load_lines(path_.c_str(), kKeys, kNKeys, &o, nullptr, nullptr, nullptr, err_), 0)
		<< "lines may be NULL";
}

// ---- the robot description ------------------------------------------------------------------

const char kAqua[] = "config/aqua.ini";

TEST(RobotLoad, AquaIniLoadsPlausibleValues)
{
	db_robot r;
	char err[DB_ROBOT_ERR_LEN] = "";
	int rc = db_robot_load(kAqua, &r, err);
	ASSERT_EQ(rc, 0) << "expected 0, got " << rc << ": " << err;
	EXPECT_STREQ(r.name, "aqua");
	EXPECT_GE(r.mass_kg, 16.0) << "mass " << r.mass_kg << " kg outside the published 16-18 kg";
	EXPECT_LE(r.mass_kg, 18.0) << "mass " << r.mass_kg << " kg outside the published 16-18 kg";
	EXPECT_GT(r.buoyancy_ratio, 0.9) << "buoyancy ratio " << r.buoyancy_ratio;
	EXPECT_LT(r.buoyancy_ratio, 1.1) << "buoyancy ratio " << r.buoyancy_ratio;
	EXPECT_GT(r.size_m[0], r.size_m[1]) << "the hull is longer than wide";
	EXPECT_GT(r.size_m[1], r.size_m[2]) << "the hull is wider than high";
	std::set<int> ids;
	for (unsigned i = 0; i < DB_LEGS; i++) {
		EXPECT_GE(r.can_node_id[i], 1) << db_leg_name(i);
		EXPECT_LE(r.can_node_id[i], 127) << db_leg_name(i);
		ids.insert(r.can_node_id[i]);
		// Left legs have y > 0, right legs y < 0; mirror images of each other.
		EXPECT_EQ(r.hip_m[i][1] > 0 ? 1 : -1, db_leg_side(i))
			<< db_leg_name(i) << " hip y " << r.hip_m[i][1] << " on the wrong side";
		if (i < 3) {
			EXPECT_EQ(r.hip_m[i][0], r.hip_m[i + 3][0]) << db_leg_name(i) << " vs " << db_leg_name(i + 3);
			EXPECT_EQ(r.hip_m[i][1], -r.hip_m[i + 3][1]) << db_leg_name(i) << " vs " << db_leg_name(i + 3);
		}
	}
	EXPECT_EQ(ids.size(), 6u) << "expected 6 distinct CAN node ids";
	// Front, middle, hind in that order along x.
	EXPECT_GT(r.hip_m[DB_LEG_FL][0], r.hip_m[DB_LEG_ML][0]);
	EXPECT_GT(r.hip_m[DB_LEG_ML][0], r.hip_m[DB_LEG_HL][0]);
	EXPECT_GT(r.motor_max_speed_rad_s, 0.0);
	EXPECT_GT(r.imu_rate_hz, 0.0);
}

TEST(RobotLoad, LegNamesAndSides)
{
	const char *names[] = {"FL", "ML", "HL", "FR", "MR", "HR"};
	for (unsigned i = 0; i < DB_LEGS; i++) {
		EXPECT_STREQ(db_leg_name(i), names[i]) << "leg " << i;
		EXPECT_EQ(db_leg_side(i), i < 3 ? 1 : -1) << "leg " << i;
	}
	EXPECT_STREQ(db_leg_name(DB_LEGS), "?");
}

class RobotBroken : public ::testing::Test {
protected:
	void SetUp() override
	{
		ASSERT_TRUE(tmp_.ok()) << "mkdtemp failed: " << strerror(errno);
		aqua_ = read_all(kAqua);
		ASSERT_FALSE(aqua_.empty()) << "cannot read " << kAqua << " (run from the repo root)";
	}

	// Replace the first occurrence of `from` in aqua.ini by `to`, load the copy.
	int load_with(const std::string &from, const std::string &to)
	{
		std::string text = aqua_;
		size_t at = text.find(from);
		EXPECT_NE(at, std::string::npos) << "aqua.ini has no '" << from << "'";
		if (at != std::string::npos)
			text.replace(at, from.size(), to);
		path_ = tmp_.write("aqua-broken.ini", text);
		memset(err_, 0, sizeof err_);
		return db_robot_load(path_.c_str(), &robot_, err_);
	}

	// 1-based line of the first line of aqua.ini that starts with `start`.
	int line_of(const std::string &start) const
	{
		std::istringstream in(aqua_);
		std::string l;
		for (int n = 1; std::getline(in, l); n++)
			if (l.rfind(start, 0) == 0)
				return n;
		return -1;
	}

	TempDir tmp_;
	std::string aqua_, path_;
	db_robot robot_;
	char err_[DB_ROBOT_ERR_LEN];
};

TEST_F(RobotBroken, BadLegOrder)
{
	int rc = load_with("order = FL ML HL FR MR HR", "order = FR MR HR FL ML HL");
	EXPECT_EQ(rc, -EINVAL) << "expected -EINVAL, got " << rc;
	std::string got = err_;
	EXPECT_EQ(got.rfind(path_ + ":", 0), 0u) << "expected the file first, got: " << got;
	EXPECT_TRUE(contains(got, "[legs] order")) << "expected the key in: " << got;
	EXPECT_TRUE(contains(got, "FR MR HR FL ML HL")) << "expected the bad value in: " << got;
}

TEST_F(RobotBroken, DuplicateNodeId)
{
	int rc = load_with("can_node_id = 11 12 13 14 15 16", "can_node_id = 11 12 13 14 15 11");
	EXPECT_EQ(rc, -EINVAL) << "expected -EINVAL, got " << rc;
	std::string got = err_;
	EXPECT_EQ(got.rfind(path_ + ":", 0), 0u) << "expected the file first, got: " << got;
	EXPECT_TRUE(contains(got, "[legs] can_node_id")) << "expected the key in: " << got;
	EXPECT_TRUE(contains(got, "FL") && contains(got, "HR") && contains(got, "11"))
		<< "expected both legs (FL, HR) and the id 11 in: " << got;
}

TEST_F(RobotBroken, RemovedKey)
{
	std::string line = aqua_.substr(aqua_.find("mass_kg ="));
	line = line.substr(0, line.find('\n') + 1);
	int rc = load_with(line, "");
	EXPECT_EQ(rc, -EINVAL) << "expected -EINVAL, got " << rc;
	std::string got = err_;
	EXPECT_EQ(got.rfind(path_ + ":", 0), 0u) << "expected the file first, got: " << got;
	EXPECT_TRUE(contains(got, "[body] mass_kg: missing required key"))
		<< "expected the key in: " << got;
}

TEST_F(RobotBroken, OutOfRangeValueNamesItsLine)
{
	int line = line_of("mass_kg");
	ASSERT_GT(line, 0);
	int rc = load_with("mass_kg = 17.0", "mass_kg = 500");
	EXPECT_EQ(rc, -EINVAL) << "expected -EINVAL, got " << rc;
	std::string want = path_ + ":" + std::to_string(line) + ": [body] mass_kg: ";
	EXPECT_EQ(std::string(err_).substr(0, want.size()), want)
		<< "expected '" << want << "...', got '" << err_ << "'";
	EXPECT_TRUE(contains(err_, "out of range")) << err_;
}

TEST_F(RobotBroken, NodeIdOutOfRangeAndWrongCount)
{
	int rc = load_with("can_node_id = 11 12 13 14 15 16", "can_node_id = 11 12 13 14 15 128");
	EXPECT_EQ(rc, -EINVAL) << "expected -EINVAL, got " << rc;
	EXPECT_TRUE(contains(err_, "[legs] can_node_id") && contains(err_, "value 6 (128)")) << err_;

	rc = load_with("hip_z_m = 0.0 0.0 0.0 0.0 0.0 0.0", "hip_z_m = 0.0 0.0 0.0");
	EXPECT_EQ(rc, -EINVAL) << "expected -EINVAL, got " << rc;
	EXPECT_TRUE(contains(err_, "[legs] hip_z_m") && contains(err_, "3 values given, 6 expected"))
		<< err_;
}

TEST(RobotLoad, MissingFileIsENOENT)
{
	db_robot r;
	char err[DB_ROBOT_ERR_LEN];
	int rc = db_robot_load("/nonexistent/aqua.ini", &r, err);
	EXPECT_EQ(rc, -ENOENT) << "expected -ENOENT, got " << rc << ": " << err;
}

} // namespace
