// SPDX-License-Identifier: Apache-2.0
//
// Operator feedback (firmware/operator.c): the OLED layout read back as text (every cell matched
// against the font, inverse video told apart), the event log, token stream, program and prompt,
// the redraw rate, the console line and its bounds; a rendered screen through the fake display to
// a PNG; and the vision side: the mission step `say` and the DIVEBUDDY_OPERATOR_TEXT it sends,
// signed, parsed back by a control-side link.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <netinet/in.h>
#include <poll.h>
#include <string>
#include <sys/socket.h>
#include <unistd.h>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "../../firmware/oled.h"
#include "../../firmware/operator.h"
#include "../../vision/link.h"
#include "../../vision/mission.h"
#include "db_mav.h"
#include "hal.h"
#include "hal_fake.h"
#include "test_proc.h"

namespace {

// One OLED row read back: its text (trailing blanks cut) and whether it is inverse video.
struct ScreenRow {
	std::string text;
	bool inverse = false;
};

// Read the frame back as text by matching each 6-byte cell against the font ('#' = no match).
std::vector<ScreenRow> read_screen(const uint8_t *fb)
{
	std::vector<ScreenRow> rows(OLED_ROWS);
	for (int r = 0; r < OLED_ROWS; r++) {
		const uint8_t *page = fb + r * HAL_DISPLAY_WIDTH;
		// Inverse rows have the free last 2 px lit.
		rows[r].inverse = page[HAL_DISPLAY_WIDTH - 1] == 0xff;
		uint8_t x = rows[r].inverse ? 0xff : 0;
		std::string s;
		for (int c = 0; c < OLED_COLS; c++) {
			const uint8_t *cell = page + c * OLED_CELL_W;
			char ch = '#';
			for (int g = OLED_FONT_FIRST; g <= OLED_FONT_LAST; g++) {
				bool same = (cell[5] ^ x) == 0;
				for (int i = 0; i < OLED_GLYPH_W && same; i++)
					same = (cell[i] ^ x) == oled_font5x7[g - OLED_FONT_FIRST][i];
				if (same) {
					ch = (char)g;
					break;
				}
			}
			s += ch;
		}
		s.erase(s.find_last_not_of(' ') + 1);
		rows[r].text = s;
	}
	return rows;
}

std::string dump(const std::vector<ScreenRow> &rows)
{
	std::string s = "  +---------------------+\n";
	for (const auto &r : rows)
		s += "  |" + r.text + std::string(OLED_COLS - r.text.size(), ' ') + "|" + (r.inverse ? " (inverse)" : "") + "\n";
	return s + "  +---------------------+\n";
}

class Operator : public ::testing::Test {
protected:
	void SetUp() override { operator_init(&o_, 5); }
	std::vector<ScreenRow> screen()
	{
		operator_render(&o_, fb_);
		return read_screen(fb_);
	}
	const operator_line *info(const char *text, uint8_t sev = OPERATOR_SEV_INFO)
	{
		return operator_event(&o_, OPERATOR_INFO, sev, text, t_us_ += 1000);
	}
	const operator_line *ev(operator_kind k, const char *text)
	{
		return operator_event(&o_, k, operator_kind_severity(k), text, t_us_ += 1000);
	}
	operator_feed o_{};
	uint8_t fb_[HAL_DISPLAY_FB_BYTES];
	uint64_t t_us_ = 0;
};

TEST_F(Operator, HeaderShowsModeDepthBatteryAndFailsafeInInverse)
{
	auto s = screen();
	EXPECT_EQ(s[0].text, "-           -m --%") << dump(s);
	EXPECT_TRUE(s[0].inverse);
	for (int r = 1; r < OLED_ROWS; r++) {
		EXPECT_EQ(s[r].text, "") << dump(s);
		EXPECT_FALSE(s[r].inverse);
	}
	operator_status(&o_, "SWIM", 2.43, 0.874, false);
	s = screen();
	EXPECT_EQ(s[0].text, "SWIM      2.4m 87%") << dump(s);
	operator_status(&o_, "DISARMED", 12.345, 1.5, true);
	s = screen();
	EXPECT_EQ(s[0].text, "DISARMED 12.3m 100 FS") << dump(s);
	EXPECT_EQ(s[0].text.size(), (size_t)OLED_COLS);
	operator_status(&o_, "SURFACING_TOO_LONG", 250, 0.05, false);
	s = screen();
	EXPECT_EQ(s[0].text, "SURFACIN 99.9m  5%") << "cut, clamped: " << dump(s);
	operator_status(&o_, "SWIM", -0.04, NAN, false);
	s = screen();
	EXPECT_EQ(s[0].text, "SWIM      0.0m --%") << dump(s);
	operator_status(&o_, "SWIM", -0.3, -1, false);
	s = screen();
	EXPECT_EQ(s[0].text, "SWIM     -0.3m --%") << dump(s);
}

TEST_F(Operator, ShowsTheLastEventsNewestAtTheBottom)
{
	char t[32];
	for (int i = 0; i < 10; i++) {
		std::snprintf(t, sizeof t, "event %d", i);
		ASSERT_NE(info(t), nullptr);
	}
	auto s = screen();
	for (int r = 1; r < OLED_ROWS; r++)
		EXPECT_EQ(s[r].text, "event " + std::to_string(r + 2)) << dump(s);
	EXPECT_EQ(o_.events, 10u);
}

TEST_F(Operator, LongEventsWrapAtAWordAndWarningsAreMarked)
{
	info("mode SWIM: armed");
	info("failsafe: vision link lost, surfacing", OPERATOR_SEV_WARNING);
	auto s = screen();
	EXPECT_EQ(s[1].text, "mode SWIM: armed") << "events start under the header: " << dump(s);
	EXPECT_EQ(s[2].text, "!failsafe: vision") << dump(s);
	EXPECT_EQ(s[3].text, "link lost, surfacing") << dump(s);
	EXPECT_EQ(s[4].text, "") << dump(s);
	// A text without spaces is cut mid-word; past two rows it is cut off.
	info("0123456789012345678901234567890123456789012345678");
	s = screen();
	EXPECT_EQ(s[4].text, "012345678901234567890") << dump(s);
	EXPECT_EQ(s[5].text, "123456789012345678901") << dump(s);
	EXPECT_EQ(s[6].text, "") << dump(s);
}

TEST_F(Operator, OldEventsScrollOffTheTop)
{
	info("first event that is long enough to wrap");
	for (int i = 0; i < 6; i++)
		info("x");
	auto s = screen();
	EXPECT_EQ(s[1].text, "long enough to wrap") << "its tail stays, like a terminal: " << dump(s);
	EXPECT_EQ(s[7].text, "x");
}

TEST_F(Operator, PromptStaysProminentUntilAnsweredOrCleared)
{
	info("program ready");
	const operator_line *l = ev(OPERATOR_PROMPT, "DIVE TO 3 M AND SWIM 10 S? YES/NO");
	ASSERT_NE(l, nullptr);
	EXPECT_EQ(l->severity, OPERATOR_SEV_NOTICE);
	for (int i = 0; i < 8; i++)
		info("noise");
	auto s = screen();
	EXPECT_EQ(s[6].text, "DIVE TO 3 M AND SWIM") << dump(s);
	EXPECT_EQ(s[7].text, "10 S? YES/NO") << dump(s);
	EXPECT_TRUE(s[6].inverse && s[7].inverse) << dump(s);
	EXPECT_EQ(s[5].text, "noise") << dump(s);
	EXPECT_FALSE(s[5].inverse);

	EXPECT_EQ(ev(OPERATOR_PROMPT, ""), nullptr) << "an empty prompt only takes it down";
	s = screen();
	EXPECT_EQ(s[7].text, "noise") << dump(s);
	EXPECT_FALSE(s[7].inverse);

	ev(OPERATOR_PROMPT, "SURE?");
	ev(OPERATOR_CLEAR, "");
	s = screen();
	for (int r = 1; r < OLED_ROWS; r++)
		EXPECT_EQ(s[r].text, "") << dump(s);
	EXPECT_TRUE(s[0].inverse) << "the header stays";
}

TEST_F(Operator, TokensFormAStreamAboveThePromptAndProgramAboveThem)
{
	info("hello");
	for (const char *t : {"START", "FORWARD", "3"})
		ASSERT_NE(ev(OPERATOR_TOKEN, t), nullptr);
	ev(OPERATOR_PROGRAM, "FORWARD 3 S");
	auto s = screen();
	EXPECT_EQ(s[1].text, "hello") << dump(s);
	EXPECT_EQ(s[6].text, "P FORWARD 3 S") << dump(s);
	EXPECT_EQ(s[7].text, "> START FORWARD 3") << dump(s);

	ev(OPERATOR_PROMPT, "GO? YES/NO");
	s = screen();
	EXPECT_EQ(s[1].text, "hello") << dump(s);
	EXPECT_EQ(s[5].text, "P FORWARD 3 S") << dump(s);
	EXPECT_EQ(s[6].text, "> START FORWARD 3") << dump(s);
	EXPECT_EQ(s[7].text, "GO? YES/NO") << dump(s);

	// The stream shows its tail; the oldest tokens go first when the buffer is full.
	for (int i = 0; i < 20; i++)
		ev(OPERATOR_TOKEN, "LEFT");
	ev(OPERATOR_TOKEN, "END");
	s = screen();
	EXPECT_EQ(s[6].text, "> LEFT LEFT LEFT END") << dump(s);
	EXPECT_LE(std::strlen(o_.tokens), (size_t)OPERATOR_TOKENS_MAX);
	EXPECT_EQ(std::string(o_.tokens).substr(0, 5), "LEFT ") << o_.tokens;

	ev(OPERATOR_CLEAR, "new program");
	s = screen();
	EXPECT_EQ(s[1].text, "new program") << dump(s);
	for (int r = 2; r < OLED_ROWS; r++)
		EXPECT_EQ(s[r].text, "") << dump(s);
}

TEST_F(Operator, EventTextIsBoundedAndOneLine)
{
	const operator_line *l = info("two\nlines\tand \x80 more");
	ASSERT_NE(l, nullptr);
	EXPECT_STREQ(l->text, "two?lines?and ? more");
	// A MAVLink char[50] field without a NUL: exactly 50 bytes read.
	char field[64];
	std::memset(field, 'Z', sizeof field);
	l = ev(OPERATOR_INFO, field);
	ASSERT_NE(l, nullptr);
	EXPECT_EQ(std::strlen(l->text), (size_t)OPERATOR_TEXT_MAX);
	EXPECT_EQ(info(""), nullptr) << "nothing to tell";
	EXPECT_EQ(info(nullptr), nullptr);
	uint64_t before = o_.events;
	EXPECT_EQ(operator_event(&o_, (operator_kind)9, 6, "bad", 0), nullptr);
	EXPECT_EQ(o_.bad_kind, 1u);
	EXPECT_EQ(o_.events, before) << "a refused event changes nothing";
}

TEST_F(Operator, ConsoleLineHasTimeTagAndText)
{
	char buf[HAL_CONSOLE_LINE_MAX + 1];
	const operator_line *l =
		operator_event(&o_, OPERATOR_INFO, OPERATOR_SEV_WARNING, "failsafe: vision link lost, surfacing", 12345678);
	ASSERT_NE(l, nullptr);
	size_t n = operator_console_line(l, buf, sizeof buf);
	EXPECT_STREQ(buf, "   12.345 WARN    failsafe: vision link lost, surfacing");
	EXPECT_EQ(n, std::strlen(buf));

	l = operator_event(&o_, OPERATOR_TOKEN, 6, "FORWARD", 3000000);
	operator_console_line(l, buf, sizeof buf);
	EXPECT_STREQ(buf, "    3.000 TOKEN   FORWARD");
	l = operator_event(&o_, OPERATOR_PROMPT, operator_kind_severity(OPERATOR_PROMPT), "GO? YES/NO", 4500000);
	operator_console_line(l, buf, sizeof buf);
	EXPECT_STREQ(buf, "    4.500 PROMPT  GO? YES/NO");
	l = operator_event(&o_, OPERATOR_INFO, 6, "mode SWIM: armed", 0);
	operator_console_line(l, buf, sizeof buf);
	EXPECT_STREQ(buf, "    0.000 INFO    mode SWIM: armed");

	// The longest line there can be: still within the console's.
	std::string big(80, 'x');
	l = operator_event(&o_, OPERATOR_PROGRAM, 6, big.c_str(), UINT64_MAX);
	char wide[512];
	n = operator_console_line(l, wide, sizeof wide);
	EXPECT_LE(n, (size_t)HAL_CONSOLE_LINE_MAX) << wide;
	EXPECT_EQ(n, std::strlen(wide));
	EXPECT_EQ(std::string(wide).find('\n'), std::string::npos);
	// A short buffer is cut, NUL-terminated.
	char small[8];
	n = operator_console_line(l, small, sizeof small);
	EXPECT_EQ(n, 7u);
	EXPECT_EQ(std::strlen(small), 7u);
}

TEST_F(Operator, RedrawAtMostAtTheRateAndOnlyWhenSomethingChanged)
{
	// 5 Hz: 200 ms between redraws.
	EXPECT_TRUE(operator_render_due(&o_, 1000)) << "the first frame";
	EXPECT_FALSE(operator_render_due(&o_, 2000)) << "nothing changed";
	info("a");
	EXPECT_FALSE(operator_render_due(&o_, 100000)) << "too soon";
	EXPECT_TRUE(operator_render_due(&o_, 201000));
	EXPECT_FALSE(operator_render_due(&o_, 600000)) << "nothing changed since";

	// The header marks a change only for what it shows.
	operator_status(&o_, "SWIM", 1.0, 0.5, false);
	EXPECT_TRUE(operator_render_due(&o_, 800000));
	operator_status(&o_, "SWIM", 1.02, 0.501, false);
	EXPECT_FALSE(operator_render_due(&o_, 1200000)) << "same 0.1 m and 1 %";
	operator_status(&o_, "SWIM", 1.1, 0.501, false);
	EXPECT_TRUE(operator_render_due(&o_, 1200000));

	// A dropped frame is made good at the next slot.
	operator_invalidate(&o_);
	EXPECT_FALSE(operator_render_due(&o_, 1300000));
	EXPECT_TRUE(operator_render_due(&o_, 1400000));

	operator_feed dflt;
	operator_init(&dflt, 0);
	EXPECT_EQ(dflt.redraw_period_us, (uint64_t)(1e6 / OPERATOR_REDRAW_HZ_DEFAULT));
}

TEST_F(Operator, KindSeverityMapping)
{
	EXPECT_EQ(operator_kind_severity(OPERATOR_INFO), OPERATOR_SEV_INFO);
	EXPECT_EQ(operator_kind_severity(OPERATOR_TOKEN), OPERATOR_SEV_INFO);
	EXPECT_EQ(operator_kind_severity(OPERATOR_PROGRAM), OPERATOR_SEV_INFO);
	EXPECT_EQ(operator_kind_severity(OPERATOR_PROMPT), OPERATOR_SEV_NOTICE);
	EXPECT_EQ(operator_kind_severity(OPERATOR_CLEAR), OPERATOR_SEV_INFO);
	const operator_line *l = operator_event(&o_, OPERATOR_INFO, 200, "odd severity", 0);
	ASSERT_NE(l, nullptr);
	EXPECT_EQ(l->severity, 7) << "clamped to DEBUG";
}

TEST_F(Operator, RenderedScreenThroughTheFakeDisplayToPng)
{
	operator_status(&o_, "SWIM", 2.4, 0.87, true);
	info("mode SWIM: armed");
	info("failsafe: vision link lost, surfacing", OPERATOR_SEV_WARNING);
	ev(OPERATOR_TOKEN, "START");
	ev(OPERATOR_TOKEN, "FORWARD");
	ev(OPERATOR_PROGRAM, "FORWARD 3 S");
	ev(OPERATOR_PROMPT, "GO? YES/NO");

	const hal_board_config bc = {"fake", nullptr, nullptr};
	hal_board board;
	char err[512] = "";
	ASSERT_EQ(hal_board_open(&bc, &board, err), 0) << err;
	hal_fake *f = hal_fake_of(&board);
	ASSERT_TRUE(operator_render_due(&o_, 0));
	operator_render(&o_, fb_);
	ASSERT_EQ(hal_display_present(&board.display, fb_), 0);
	auto s = read_screen(f->fb);
	EXPECT_EQ(s[0].text, "SWIM      2.4m 87% FS") << dump(s);
	EXPECT_EQ(s[7].text, "GO? YES/NO") << dump(s);

	dbtest::TempDir t;
	std::string png = t.file("operator.png");
	ASSERT_EQ(hal_fake_display_save_png(f, png.c_str()), 0);
	cv::Mat img = cv::imread(png, cv::IMREAD_GRAYSCALE);
	ASSERT_EQ(img.cols, 512);
	ASSERT_EQ(img.rows, 256);
	int bad = 0;
	for (int y = 0; y < img.rows; y++)
		for (int x = 0; x < img.cols; x++)
			bad += img.at<uint8_t>(y, x) != (hal_fb_get(fb_, x / 4, y / 4) ? 255 : 0);
	EXPECT_EQ(bad, 0);
	if (const char *keep = std::getenv("DIVEBUDDY_KEEP_PNG")) { // to look at it: a path
		EXPECT_EQ(hal_fake_display_save_png(f, keep), 0);
	}
	hal_board_close(&board);
}

// ---- vision: the mission step `say` ---------------------------------------------------------

std::string write_mission(const dbtest::TempDir &t, const std::string &body)
{
	std::string p = t.file("m.mission");
	std::ofstream(p) << body;
	return p;
}

TEST(OperatorMission, SayLinesParseIntoKindAndText)
{
	dbtest::TempDir t;
	std::string p = write_mission(t, "# a mission that talks\n"
					 "say info   hello   diver   # the comment is not said\n"
					 "arm\n"
					 "say token FORWARD\n"
					 "say program FORWARD 3 S\n"
					 "say prompt GO? YES/NO\n"
					 "say prompt\n"
					 "say clear\n"
					 "disarm\n");
	std::vector<db::vision::MissionStep> steps;
	std::string err;
	ASSERT_TRUE(db::vision::mission_load(p, steps, err)) << err;
	ASSERT_EQ(steps.size(), 8u);
	using db::vision::SayKind;
	using db::vision::StepKind;
	EXPECT_EQ(steps[0].kind, StepKind::Say);
	EXPECT_EQ(steps[0].say_kind, SayKind::Info);
	EXPECT_EQ(steps[0].say_text, "hello diver");
	EXPECT_EQ(steps[0].line, 2);
	EXPECT_EQ(steps[2].say_kind, SayKind::Token);
	EXPECT_EQ(steps[3].say_text, "FORWARD 3 S");
	EXPECT_EQ(steps[4].say_kind, SayKind::Prompt);
	EXPECT_EQ(steps[4].say_text, "GO? YES/NO");
	EXPECT_EQ(steps[5].say_text, "");
	EXPECT_EQ(steps[6].say_kind, SayKind::Clear);

	// The runner says it once and goes on to the next step at once.
	db::vision::MissionRunner run(steps);
	db::vision::RobotView robot;
	db::vision::MissionOutput out;
	run.step(0.0, robot, out);
	EXPECT_TRUE(out.send_say);
	EXPECT_EQ(out.say_kind, SayKind::Info);
	EXPECT_EQ(out.say_text, "hello diver");
	EXPECT_EQ(run.index(), 1u);
	run.step(0.1, robot, out);
	EXPECT_FALSE(out.send_say) << "said once";
	EXPECT_TRUE(out.send_arm);
}

TEST(OperatorMission, ProgramStepWaitsForTheDiversProgramToEndOrTimesOut)
{
	dbtest::TempDir t;
	std::string p = write_mission(t, "program 30\nprogram 5\n");
	std::vector<db::vision::MissionStep> steps;
	std::string err;
	ASSERT_TRUE(db::vision::mission_load(p, steps, err)) << err;
	ASSERT_EQ(steps.size(), 2u);
	EXPECT_EQ(steps[0].kind, db::vision::StepKind::Program);
	db::vision::MissionRunner run(steps);
	db::vision::RobotView robot;
	robot.programs_ended = 3; // programs before the step do not count
	db::vision::MissionOutput out;
	for (double t_s = 0; t_s < 20; t_s += 0.5) {
		run.step(t_s, robot, out);
		EXPECT_EQ(out.surge, 0.0);
	}
	EXPECT_EQ(run.index(), 0u) << "still waiting";
	robot.programs_ended = 4;
	run.step(20.5, robot, out);
	EXPECT_EQ(run.index(), 1u);
	// The second waits 5 s and fails, saying why.
	for (double t_s = 21; t_s < 27 && !run.finished(); t_s += 0.5)
		run.step(t_s, robot, out);
	EXPECT_TRUE(run.finished());
	EXPECT_EQ(run.status(), 1);
	EXPECT_NE(run.message().find("no program from the diver"), std::string::npos) << run.message();
	// Bad timeouts name the line.
	p = write_mission(t, "arm\nprogram\n");
	EXPECT_FALSE(db::vision::mission_load(p, steps, err));
	EXPECT_NE(err.find(":2:"), std::string::npos) << err;
}

TEST(OperatorMission, BadSayLinesNameTheLine)
{
	struct Case {
		const char *body, *want;
	} cases[] = {
		{"arm\nwait 1\nsay shout hello\n", ":3: unknown say kind 'shout'"},
		{"say\n", ":1: missing kind"},
		{"arm\nsay info\n", ":2: say info needs a text"},
		{"say token\n", ":1: say token needs a text"},
		{"say info 0123456789 0123456789 0123456789 0123456789 0123456789\n", ":1: say text is 54 characters"},
		{"say info caf\xc3\xa9\n", ":1: say text must be printable ASCII"},
		{"say INFO x\n", ":1: unknown say kind 'INFO'"},
	};
	for (const auto &c : cases) {
		dbtest::TempDir t;
		std::string p = write_mission(t, c.body), err;
		std::vector<db::vision::MissionStep> steps;
		EXPECT_FALSE(db::vision::mission_load(p, steps, err)) << c.body;
		EXPECT_NE(err.find(p + c.want), std::string::npos) << "got: " << err << "\nwanted: " << c.want;
	}
}

void collect(void *user, const mavlink_message_t *msg)
{
	static_cast<std::vector<mavlink_message_t> *>(user)->push_back(*msg);
}

// What the link believes of the control stack's telemetry: a depth that is not one is not taken,
// and a failsafe is active from its line until it is said to be cleared.
TEST(OperatorMission, LinkTakesOnlyPlausibleDepthsAndTracksActiveFailsafes)
{
	const uint8_t key[DB_MAV_KEY_BYTES] = {7};
	const uint64_t t0 = 1700000000ull * 1000000ull;
	db_mav control;
	ASSERT_EQ(db_mav_init(&control, DB_MAV_SYSID, DB_MAV_COMPID_CONTROL, 0, key, false, t0), 0);
	db::vision::Link link;
	std::string err;
	ASSERT_TRUE(link.open(0, true, key, false, t0, err)) << err;
	int fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
	ASSERT_GE(fd, 0);
	sockaddr_in to{};
	to.sin_family = AF_INET;
	to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
	to.sin_port = htons(link.port());
	auto deliver = [&](mavlink_message_t &msg) {
		uint8_t buf[MAVLINK_MAX_PACKET_LEN];
		uint16_t n = db_mav_serialize(&control, &msg, buf);
		ASSERT_EQ(sendto(fd, buf, n, 0, (sockaddr *)&to, sizeof to), (ssize_t)n);
		ASSERT_TRUE(link.receive(2000, t0));
	};
	auto depth = [&](float alt) {
		mavlink_message_t msg;
		mavlink_msg_vfr_hud_pack_status(DB_MAV_SYSID, DB_MAV_COMPID_CONTROL, db_mav_tx(&control), &msg, 0, 0, 90, 0,
						alt, 0);
		deliver(msg);
	};
	auto say = [&](const char *text) {
		mavlink_message_t msg;
		mavlink_msg_statustext_pack_status(DB_MAV_SYSID, DB_MAV_COMPID_CONTROL, db_mav_tx(&control), &msg,
						   MAV_SEVERITY_WARNING, text, 0, 0);
		deliver(msg);
	};
	const db::vision::RobotView &r = link.robot();
	depth(-2.5f);
	EXPECT_TRUE(r.have_depth);
	EXPECT_FLOAT_EQ(r.depth_m, 2.5);
	for (float bad : {INFINITY, -INFINITY, NAN, -1e6f, 20.0f})
		depth(bad);
	EXPECT_FLOAT_EQ(r.depth_m, 2.5) << "the last good reading stays";
	say("failsafe leak: surface");
	say("failsafe pilot_input: neutral"); // routine: does not hold the robot
	say("failsafe leak: program stopped"); // the vision stack's own line, mirrored: not one
	ASSERT_EQ(r.failsafes_active.size(), 1u);
	EXPECT_EQ(r.failsafes_active[0], "leak");
	say("failsafe leak: surface"); // said again: still one
	EXPECT_EQ(r.failsafes_active.size(), 1u);
	say("failsafe leak cleared");
	EXPECT_TRUE(r.failsafes_active.empty());
	close(fd);
}

TEST(OperatorMission, LinkSendsSignedOperatorText)
{
	const uint8_t key[DB_MAV_KEY_BYTES] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16,
					       17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32};
	const uint64_t t0 = 1700000000ull * 1000000ull;
	// The control stack's end: a UDP socket and a signed link that refuses unsigned frames.
	int fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
	ASSERT_GE(fd, 0);
	sockaddr_in in{};
	in.sin_family = AF_INET;
	in.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
	socklen_t len = sizeof in;
	ASSERT_EQ(bind(fd, (sockaddr *)&in, sizeof in), 0);
	ASSERT_EQ(getsockname(fd, (sockaddr *)&in, &len), 0);
	db_mav control;
	ASSERT_EQ(db_mav_init(&control, DB_MAV_SYSID, DB_MAV_COMPID_CONTROL, 0, key, false, t0), 0);

	db::vision::Link link;
	std::string err;
	ASSERT_TRUE(link.open(0, true, key, false, t0, err)) << err;
	link.set_target(INADDR_LOOPBACK, ntohs(in.sin_port));
	std::string full(50, 'Q');
	ASSERT_TRUE(link.send_operator_text(db::vision::SayKind::Prompt, "GO? YES/NO"));
	ASSERT_TRUE(link.send_operator_text(db::vision::SayKind::Token, full + "cut"));

	std::vector<mavlink_message_t> got;
	for (int i = 0; i < 2; i++) {
		pollfd p{fd, POLLIN, 0};
		ASSERT_EQ(poll(&p, 1, 2000), 1) << "datagram " << i;
		uint8_t buf[512];
		ssize_t n = recv(fd, buf, sizeof buf, 0);
		ASSERT_GT(n, 0);
		db_mav_parse(&control, buf, (size_t)n, 0, collect, &got);
	}
	close(fd);
	ASSERT_EQ(got.size(), 2u) << "accepted by a signed link: rx_messages " << control.stats.rx_messages;
	mavlink_divebuddy_operator_text_t m;
	mavlink_msg_divebuddy_operator_text_decode(&got[0], &m);
	EXPECT_EQ(got[0].msgid, (uint32_t)MAVLINK_MSG_ID_DIVEBUDDY_OPERATOR_TEXT);
	EXPECT_EQ(got[0].compid, DB_MAV_COMPID_VISION);
	EXPECT_EQ(m.target_system, DB_MAV_SYSID);
	EXPECT_EQ(m.target_component, DB_MAV_COMPID_CONTROL);
	EXPECT_EQ(m.kind, DIVEBUDDY_OPERATOR_PROMPT);
	EXPECT_EQ(std::string(m.text, strnlen(m.text, sizeof m.text)), "GO? YES/NO");
	mavlink_msg_divebuddy_operator_text_decode(&got[1], &m);
	EXPECT_EQ(m.kind, DIVEBUDDY_OPERATOR_TOKEN);
	EXPECT_EQ(std::string(m.text, sizeof m.text), full) << "cut at 50, no NUL";
	// ... which operator_event takes as it is.
	operator_feed o;
	operator_init(&o, 5);
	const operator_line *l = operator_event(&o, (operator_kind)m.kind, 6, m.text, 0);
	ASSERT_NE(l, nullptr);
	EXPECT_EQ(std::string(l->text), full);
}

} // namespace
