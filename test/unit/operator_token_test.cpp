// SPDX-License-Identifier: Apache-2.0
//
// The control stack's side of the token acknowledgement: what it does with the
// DIVEBUDDY_OPERATOR_TEXT lines the vision stack sends (kind TOKEN for each accepted card).  A good
// token reaches the console, the OLED's token stream and STATUSTEXT; anything malformed (bytes
// that are not printable ASCII, UTF-8, garbage after the NUL, a payload longer than the message,
// an empty or badly spaced token, a kind out of range) is refused, counted by kind, reported at
// most once per 5 s, and never stops the loop.  operator_wire_check on its own, then the whole
// path: signed frames through the fake HAL link into control_tick.  Run from the repository root.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "../../firmware/control.h"
#include "../../firmware/control_config.h"
#include "../../firmware/operator.h"
#include "db_mav.h"
#include "db_robot.h"
#include "hal.h"
#include "hal_fake.h"

namespace {

// ---- operator_wire_check --------------------------------------------------------------------------

struct WireCase {
	unsigned kind;
	std::string field; // padded with zeros to OPERATOR_TEXT_MAX
	operator_wire_verdict want;
	const char *what;
};

operator_wire_verdict check(unsigned kind, const std::string &text)
{
	char field[OPERATOR_TEXT_MAX] = {0};
	std::memcpy(field, text.data(), std::min(text.size(), sizeof field));
	return operator_wire_check(kind, field, sizeof field);
}

TEST(OperatorWire, GoodLinesPassAndEveryMalformedOneIsNamed)
{
	const WireCase cases[] = {
		{OPERATOR_TOKEN, "PLUS", OPERATOR_WIRE_OK, "a token"},
		{OPERATOR_TOKEN, "7", OPERATOR_WIRE_OK, "a digit"},
		{OPERATOR_TOKEN, "FORWARD 3", OPERATOR_WIRE_OK, "a mission's token with its parameter"},
		{OPERATOR_TOKEN, std::string(OPERATOR_TEXT_MAX, 'Q'), OPERATOR_WIRE_OK, "full field, no NUL"},
		{OPERATOR_INFO, "hello diver", OPERATOR_WIRE_OK, "info"},
		{OPERATOR_PROMPT, "", OPERATOR_WIRE_OK, "an empty prompt takes the prompt down"},
		{OPERATOR_CLEAR, "", OPERATOR_WIRE_OK, "clear without a first line"},
		{OPERATOR_TOKEN, "", OPERATOR_WIRE_EMPTY, "empty token"},
		{OPERATOR_INFO, "", OPERATOR_WIRE_EMPTY, "empty info"},
		{OPERATOR_PROGRAM, "", OPERATOR_WIRE_EMPTY, "empty program"},
		{OPERATOR_TOKEN, "CAF\xc3\x89", OPERATOR_WIRE_BAD_TEXT, "UTF-8"},
		{OPERATOR_TOKEN, "\xff\xfe", OPERATOR_WIRE_BAD_TEXT, "not UTF-8 at all"},
		{OPERATOR_TOKEN, "PL\x80US", OPERATOR_WIRE_BAD_TEXT, "a lone continuation byte"},
		{OPERATOR_TOKEN, "PLUS\n", OPERATOR_WIRE_BAD_TEXT, "a newline (a second console line)"},
		{OPERATOR_INFO, "a\tb", OPERATOR_WIRE_BAD_TEXT, "a tab"},
		{OPERATOR_TOKEN, "PLUS\x7f", OPERATOR_WIRE_BAD_TEXT, "DEL"},
		{OPERATOR_TOKEN, std::string("PLUS\0XY", 7), OPERATOR_WIRE_BAD_TEXT, "garbage after the NUL"},
		{OPERATOR_PROMPT, std::string("\0\x01", 2), OPERATOR_WIRE_BAD_TEXT, "garbage behind an empty prompt"},
		{OPERATOR_TOKEN, " PLUS", OPERATOR_WIRE_BAD_TOKEN, "leading space"},
		{OPERATOR_TOKEN, "PLUS ", OPERATOR_WIRE_BAD_TOKEN, "trailing space"},
		{OPERATOR_TOKEN, "PLUS  MINUS", OPERATOR_WIRE_BAD_TOKEN, "doubled space"},
		{OPERATOR_TOKEN, " ", OPERATOR_WIRE_BAD_TOKEN, "only a space"},
		{OPERATOR_INFO, " spaced  out ", OPERATOR_WIRE_OK, "spaces are fine outside tokens"},
		{OPERATOR_KIND_COUNT, "PLUS", OPERATOR_WIRE_BAD_KIND, "kind 5"},
		{255, "PLUS", OPERATOR_WIRE_BAD_KIND, "kind 255"},
	};
	for (const WireCase &c : cases)
		EXPECT_EQ(check(c.kind, c.field), c.want)
			<< c.what << ": expected '" << operator_wire_verdict_name(c.want) << "', got '"
			<< operator_wire_verdict_name(check(c.kind, c.field)) << "'";
	EXPECT_STREQ(operator_wire_verdict_name(OPERATOR_WIRE_BAD_LENGTH), "bad length");
	EXPECT_STREQ(operator_wire_verdict_name((operator_wire_verdict)99), "?");
	// Bounded by field_len: a field that is all text is read to its end and no further.
	const char exact[4] = {'P', 'L', 'U', 'S'};
	EXPECT_EQ(operator_wire_check(OPERATOR_TOKEN, exact, sizeof exact), OPERATOR_WIRE_OK);
	EXPECT_EQ(operator_wire_check(OPERATOR_TOKEN, exact, 0), OPERATOR_WIRE_EMPTY);
}

// ---- the control stack ----------------------------------------------------------------------------

constexpr uint64_t kT0_us = 1700000000ull * 1000000ull;
const uint8_t kKey[DB_MAV_KEY_BYTES] = {9, 8, 7, 6, 5, 4, 3, 2, 1, 0, 11, 12, 13, 14, 15, 16,
					17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32};

void collect(void *user, const mavlink_message_t *msg)
{
	static_cast<std::vector<mavlink_message_t> *>(user)->push_back(*msg);
}

class OperatorToken : public ::testing::Test {
protected:
	void SetUp() override
	{
		const hal_board_config bc = {"fake", nullptr, nullptr};
		char err[512] = "";
		ASSERT_EQ(hal_board_open(&bc, &board_, err), 0) << err;
		opened_ = true;
		fake_ = hal_fake_of(&board_);
		ASSERT_NE(fake_, nullptr);
		ASSERT_EQ(control_config_load("config/control.ini", &cfg_, err), 0) << "run from the repo root: " << err;
		ASSERT_EQ(db_robot_load("config/aqua.ini", &robot_, err), 0) << err;
		ASSERT_EQ(control_init(&c_, &robot_, &cfg_, &board_, kKey, kT0_us), 0);
		ASSERT_EQ(db_mav_init(&vision_, DB_MAV_SYSID, DB_MAV_COMPID_VISION, 1, kKey, false, kT0_us), 0);
	}
	void TearDown() override
	{
		if (opened_)
			hal_board_close(&board_);
	}

	void run(int ticks)
	{
		for (int i = 0; i < ticks; i++) {
			ASSERT_EQ(hal_clock_sleep_until(&board_.clock, t_), 0);
			control_tick(&c_, t_);
			t_ += c_.period_us;
			for (unsigned k = 0; k < fake_->link_out_count; k++)
				db_mav_parse(&vision_, fake_->link_out[k], fake_->link_out_len[k], t_, collect, &out_);
			fake_->link_out_count = 0;
		}
	}

	// A signed DIVEBUDDY_OPERATOR_TEXT with exactly this payload (len bytes; MAVLink 2 still trims
	// trailing zeros, as any sender's would).
	void push_payload(const uint8_t *payload, uint8_t len)
	{
		db_mav_tick(&vision_, t_);
		mavlink_message_t msg{};
		std::memcpy(_MAV_PAYLOAD_NON_CONST(&msg), payload, len);
		msg.msgid = MAVLINK_MSG_ID_DIVEBUDDY_OPERATOR_TEXT;
		mavlink_finalize_message_buffer(&msg, vision_.sysid, vision_.compid, db_mav_tx(&vision_),
						MAVLINK_MSG_ID_DIVEBUDDY_OPERATOR_TEXT_MIN_LEN, len,
						MAVLINK_MSG_ID_DIVEBUDDY_OPERATOR_TEXT_CRC);
		uint8_t buf[MAVLINK_MAX_PACKET_LEN];
		uint16_t n = db_mav_serialize(&vision_, &msg, buf);
		ASSERT_EQ(hal_fake_link_push(fake_, buf, n), 0) << "fake link_in full";
	}
	// The wire layout: target_system, target_component, kind, text[50].
	void push_text(uint8_t kind, const std::string &text, uint8_t target_system = DB_MAV_SYSID)
	{
		uint8_t p[MAVLINK_MSG_ID_DIVEBUDDY_OPERATOR_TEXT_LEN] = {target_system, DB_MAV_COMPID_CONTROL, kind};
		std::memcpy(p + 3, text.data(), std::min(text.size(), sizeof p - 3));
		push_payload(p, sizeof p);
	}

	int console_lines_with(const std::string &what) const
	{
		int n = 0;
		for (unsigned i = 0; i < fake_->console_out_count; i++)
			n += std::string(fake_->console_out[i]).find(what) != std::string::npos;
		return n;
	}
	std::string console() const
	{
		std::string s;
		for (unsigned i = 0; i < fake_->console_out_count; i++)
			s += std::string("  | ") + fake_->console_out[i] + "\n";
		return s;
	}
	std::vector<std::string> statustexts() const
	{
		std::vector<std::string> v;
		for (const mavlink_message_t &m : out_)
			if (m.msgid == MAVLINK_MSG_ID_STATUSTEXT) {
				mavlink_statustext_t st;
				mavlink_msg_statustext_decode(&m, &st);
				v.emplace_back(st.text, strnlen(st.text, sizeof st.text));
			}
		return v;
	}
	uint64_t refused() const
	{
		uint64_t n = 0;
		for (unsigned i = OPERATOR_WIRE_OK + 1; i < OPERATOR_WIRE_VERDICTS; i++)
			n += c_.count.operator_wire[i];
		return n;
	}
	void clear_console() { fake_->console_out_count = 0; }

	hal_board board_{};
	bool opened_ = false;
	hal_fake *fake_ = nullptr;
	control_config cfg_{};
	db_robot robot_{};
	control c_{};
	db_mav vision_{};
	uint64_t t_ = 0;
	std::vector<mavlink_message_t> out_;
};

TEST_F(OperatorToken, AGoodTokenIsAcknowledgedOnConsoleOledAndStatustext)
{
	run(5);
	clear_console();
	unsigned frames = fake_->frames;
	push_text(OPERATOR_TOKEN, "PLUS");
	run(300); // past one OLED redraw period (5 Hz)
	EXPECT_EQ(console_lines_with("TOKEN   PLUS"), 1) << console();
	EXPECT_STREQ(c_.op.tokens, "PLUS") << "the OLED's token stream";
	EXPECT_GT(fake_->frames, frames) << "the OLED was redrawn";
	bool mirrored = false;
	for (const std::string &s : statustexts())
		mirrored |= s == "PLUS";
	EXPECT_TRUE(mirrored);
	EXPECT_EQ(c_.count.operator_wire[OPERATOR_WIRE_OK], 1u);
	EXPECT_EQ(refused(), 0u);

	push_text(OPERATOR_TOKEN, "MINUS");
	run(2);
	EXPECT_STREQ(c_.op.tokens, "PLUS MINUS");
	EXPECT_EQ(console_lines_with("TOKEN   MINUS"), 1) << console();
}

TEST_F(OperatorToken, MalformedLinesAreRefusedCountedByKindAndNeverShown)
{
	run(5);
	clear_console();
	push_text(OPERATOR_TOKEN, "CAF\xc3\x89");                 // UTF-8
	push_text(OPERATOR_TOKEN, "\xff\xfe\xfd");                // not UTF-8
	push_text(OPERATOR_TOKEN, "PL\nUS");                      // a control byte
	push_text(OPERATOR_TOKEN, std::string("OK\0junk", 7));    // garbage after the NUL
	push_text(OPERATOR_TOKEN, "");                            // nothing to acknowledge
	push_text(OPERATOR_TOKEN, "PLUS ");                       // breaks the token stream
	push_text(9, "PLUS");                                     // no such kind
	{
		// Longer than the message: another dialect's (or a forged) DIVEBUDDY_OPERATOR_TEXT.
		uint8_t p[64] = {DB_MAV_SYSID, DB_MAV_COMPID_CONTROL, OPERATOR_TOKEN, 'P', 'L', 'U', 'S'};
		std::memset(p + MAVLINK_MSG_ID_DIVEBUDDY_OPERATOR_TEXT_LEN, 'X', sizeof p - MAVLINK_MSG_ID_DIVEBUDDY_OPERATOR_TEXT_LEN);
		push_payload(p, sizeof p);
	}
	{
		// Two bytes: the kind and the text are missing (the decoder fills zeros: an empty INFO).
		uint8_t p[2] = {DB_MAV_SYSID, DB_MAV_COMPID_CONTROL};
		push_payload(p, sizeof p);
	}
	run(3);
	EXPECT_EQ(c_.count.operator_wire[OPERATOR_WIRE_BAD_TEXT], 4u);
	EXPECT_EQ(c_.count.operator_wire[OPERATOR_WIRE_EMPTY], 2u);
	EXPECT_EQ(c_.count.operator_wire[OPERATOR_WIRE_BAD_TOKEN], 1u);
	EXPECT_EQ(c_.count.operator_wire[OPERATOR_WIRE_BAD_KIND], 1u);
	EXPECT_EQ(c_.count.operator_wire[OPERATOR_WIRE_BAD_LENGTH], 1u);
	EXPECT_EQ(c_.count.operator_wire[OPERATOR_WIRE_OK], 0u);
	EXPECT_EQ(c_.mav.stats.rx_bad_crc, 0u) << "the frames themselves were sound: refused by content";
	EXPECT_STREQ(c_.op.tokens, "") << "nothing reached the OLED's token stream";
	EXPECT_EQ(console_lines_with("TOKEN"), 0) << console();
	// One warning for the lot, not one per line.
	EXPECT_EQ(console_lines_with("vision text refused: bad text (1)"), 1) << console();
	EXPECT_EQ(console_lines_with("vision text refused"), 1) << console();

	// Addressed to another system: not ours to refuse or show.
	push_text(OPERATOR_TOKEN, "\xff", 9);
	run(2);
	EXPECT_EQ(refused(), 9u);

	// The next report comes after 5 s, with the running count; a good token still gets through.
	run(5000);
	push_text(OPERATOR_TOKEN, "\x01");
	push_text(OPERATOR_TOKEN, "YES");
	run(2);
	EXPECT_EQ(console_lines_with("vision text refused: bad text (10)"), 1) << console();
	EXPECT_EQ(console_lines_with("TOKEN   YES"), 1) << console();
	EXPECT_STREQ(c_.op.tokens, "YES");
}

TEST_F(OperatorToken, AFloodOfBadTokensIsBoundedPerTickAndTheLoopGoesOn)
{
	run(5);
	clear_console();
	const uint64_t ticks0 = c_.count.ticks;
	// More than the fake link queues at once: push, tick, push again.
	int pushed = 0;
	for (int round = 0; round < 20; round++) {
		for (int i = 0; i < 30; i++, pushed++)
			push_text(OPERATOR_TOKEN, std::string("\xc3\xa9") + std::to_string(i));
		run(2); // at most 16 datagrams a tick: two ticks take them all
	}
	run(10);
	EXPECT_EQ(c_.count.operator_wire[OPERATOR_WIRE_BAD_TEXT], (uint64_t)pushed);
	EXPECT_EQ(c_.count.ticks - ticks0, 50u) << "every tick ran";
	EXPECT_EQ(console_lines_with("vision text refused"), 1) << "reported once, not " << pushed << " times:\n" << console();
	push_text(OPERATOR_TOKEN, "EXECUTE");
	run(1);
	EXPECT_EQ(console_lines_with("TOKEN   EXECUTE"), 1) << console();
}

} // namespace
