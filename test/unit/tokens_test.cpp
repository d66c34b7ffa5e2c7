// SPDX-License-Identifier: Apache-2.0
// The token map (config/tokens.ini) and the debouncer that turns frames of card sightings into
// accepted RoboChat tokens (vision/tokens.h).
#include <gtest/gtest.h>

#include "../../vision/tokens.h"

using db::vision::MarkerFamily;
using db::vision::TokenDebouncer;
using db::vision::TokenMap;
using db::vision::TokenSighting;

TEST(TokenMap, ShippedFileLoadsWithTheCoreVocabularyInEveryFamily)
{
	TokenMap m;
	std::string err;
	ASSERT_TRUE(m.load("config/tokens.ini", err)) << err;
	for (MarkerFamily f : {MarkerFamily::Aruco, MarkerFamily::AprilTag, MarkerFamily::Fourier}) {
		for (int d = 0; d <= 9; d++) {
			const std::string *t = m.find(f, d);
			ASSERT_NE(t, nullptr) << to_string(f) << " " << d;
			EXPECT_EQ(*t, std::to_string(d)) << "the digits are ids 0..9";
		}
		int execute = 0, reset = 0;
		for (const auto &e : m.entries())
			if (e.first.family == f) {
				execute += e.second == "EXECUTE";
				reset += e.second == "RESET";
			}
		EXPECT_EQ(execute, 1) << to_string(f);
		EXPECT_EQ(reset, 1) << to_string(f);
	}
	for (int simple : {16, 17, 28, 34, 37}) // the codes the world draws by accident
		EXPECT_EQ(m.find(MarkerFamily::Aruco, simple), nullptr) << "unmapped ids are not tokens: " << simple;
	EXPECT_EQ(m.markers_of("EXECUTE").size(), 3u) << "one card per family";
}

TEST(TokenMap, EveryProblemNamesFileLineAndWhatWasExpected)
{
	struct Case {
		const char *text, *expect;
	} cases[] = {
		{"7 = FORWARD\n", "t.ini:1: '7 = FORWARD' before any section"},
		{"[qr]\n", "t.ini:1: unknown section [qr]"},
		{"[aruco]\nFORWARD\n", "t.ini:2: expected 'ID = TOKEN'"},
		{"[aruco]\nx = FORWARD\n", "t.ini:2: marker id 'x'"},
		{"[aruco]\n-1 = FORWARD\n", "marker id '-1'"},
		{"[fourier]\n256 = FORWARD\n", "expected an integer in [0, 255]"},
		{"[aruco]\n1 = forward\n", "t.ini:2: token 'forward'"},
		{"[aruco]\n1 = 12\n", "token '12'"},
		{"[aruco]\n1 =\n", "token ''"},
		{"[aruco]\n1 = A\n; ok\n1 = B\n", "t.ini:4: aruco marker 1 is given twice (it was A)"},
	};
	for (const auto &c : cases) {
		TokenMap m;
		std::string err;
		ASSERT_TRUE(m.parse("[apriltag]\n3 = UP\n", "good", err)) << err;
		EXPECT_FALSE(m.parse(c.text, "t.ini", err)) << c.text;
		EXPECT_NE(err.find(c.expect), std::string::npos) << c.text << "\ngot: " << err;
		ASSERT_NE(m.find(MarkerFamily::AprilTag, 3), nullptr) << "a bad file leaves the map as it was";
	}
	TokenMap m;
	std::string err;
	EXPECT_FALSE(m.load("/nonexistent/tokens.ini", err));
	EXPECT_NE(err.find("/nonexistent/tokens.ini: cannot read"), std::string::npos) << err;
	EXPECT_TRUE(m.parse("[aruco]\n0 = 0  ; a digit\n1 = _X # comment\n", "t", err)) << err;
	EXPECT_EQ(*m.find(MarkerFamily::Aruco, 1), "_X");
}

namespace {
std::vector<TokenSighting> see(std::initializer_list<std::pair<const char *, double>> s)
{
	std::vector<TokenSighting> v;
	for (const auto &p : s)
		v.push_back({p.first, p.second});
	return v;
}
// Feed frames; return the tokens accepted, in order.
std::vector<std::string> feed(TokenDebouncer &d, const std::vector<std::vector<TokenSighting>> &frames)
{
	std::vector<std::string> out;
	for (const auto &f : frames) {
		std::string t = d.update(f);
		if (!t.empty())
			out.push_back(t);
	}
	return out;
}
std::vector<std::vector<TokenSighting>> repeat(std::vector<TokenSighting> f, int n)
{
	return std::vector<std::vector<TokenSighting>>(n, f);
}
} // namespace

TEST(TokenDebouncer, ACardHeldUpIsOneTokenOnceStableForNFrames)
{
	TokenDebouncer d({5, 5});
	for (int i = 0; i < 4; i++)
		EXPECT_EQ(d.update(see({{"FORWARD", 0.9}})), "") << "frame " << i << ": not yet stable";
	EXPECT_EQ(d.update(see({{"FORWARD", 0.9}})), "FORWARD") << "the fifth frame in a row";
	EXPECT_TRUE(feed(d, repeat(see({{"FORWARD", 0.9}}), 300)).empty()) << "held up for 20 s: still one token";
}

TEST(TokenDebouncer, TheSameCardAgainCountsOnlyAfterItLeftTheView)
{
	TokenDebouncer d({3, 5});
	auto up = repeat(see({{"3", 1}}), 4), gone_short = repeat({}, 2), gone_long = repeat({}, 6);
	EXPECT_EQ(feed(d, up), (std::vector<std::string>{"3"}));
	EXPECT_TRUE(feed(d, gone_short).empty());
	EXPECT_TRUE(feed(d, up).empty()) << "a two-frame dropout is the same showing, not a second one";
	EXPECT_TRUE(feed(d, gone_long).empty());
	EXPECT_EQ(feed(d, up), (std::vector<std::string>{"3"})) << "shown again after it left: \"33\"";
}

TEST(TokenDebouncer, AnotherTokenInBetweenLetsTheFirstCountAgain)
{
	TokenDebouncer d({3, 50});
	std::vector<std::vector<TokenSighting>> frames;
	for (auto &f : repeat(see({{"1", 1}}), 3))
		frames.push_back(f);
	for (auto &f : repeat(see({{"PLUS", 1}}), 3))
		frames.push_back(f);
	for (auto &f : repeat(see({{"1", 1}}), 3))
		frames.push_back(f);
	EXPECT_EQ(feed(d, frames), (std::vector<std::string>{"1", "PLUS", "1"}));
}

TEST(TokenDebouncer, TheBestCardOfAFrameIsItsTokenAndFlickerNeverAccepts)
{
	TokenDebouncer d({4, 4});
	// A half-hidden card behind the one held up: the held-up one wins every frame.
	EXPECT_EQ(feed(d, repeat(see({{"STOP", 0.2}, {"UP", 0.95}}), 6)), (std::vector<std::string>{"UP"}));
	d.reset();
	// Two cards alternating frame by frame never settle.
	std::vector<std::vector<TokenSighting>> flicker;
	for (int i = 0; i < 40; i++)
		flicker.push_back(see({{i % 2 ? "LESS" : "GREATER", 0.8}}));
	EXPECT_TRUE(feed(d, flicker).empty());
	// Nothing and empty names are no token.
	EXPECT_TRUE(feed(d, repeat(see({{"", 1}}), 10)).empty());
	EXPECT_EQ(d.last_accepted(), "");
}
