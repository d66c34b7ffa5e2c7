// SPDX-License-Identifier: Apache-2.0
//
// RoboChat tokens from markers: which printed card means which token (config/tokens.ini), and
// the debouncer that turns a frame-by-frame view of the cards into a stream of accepted tokens.
//
// A diver shows one card at a time and holds it up for a moment.  The debouncer accepts a token
// once it has been the frame's token for `stable_frames` frames in a row, and not again until it
// has left the view for `gone_frames` frames or another token has been accepted: a card held up
// for ten seconds is one token, the same card shown twice is two.  When several mapped markers are
// in one frame the one of highest quality is the frame's token (a card behind the diver's hand
// does not outvote the one held up).
#ifndef DB_VISION_TOKENS_H
#define DB_VISION_TOKENS_H

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace db::vision {

// The marker families the vision stack reads.
enum class MarkerFamily { Aruco, AprilTag, Fourier };
const char *to_string(MarkerFamily f);

struct MarkerKey {
	MarkerFamily family;
	int id;
	bool operator<(const MarkerKey &o) const { return family != o.family ? family < o.family : id < o.id; }
};

// Marker id -> token.  The file: one section per family, [aruco], [apriltag] or [fourier], and
// `ID = TOKEN` lines; a token is an upper-case name (A-Z, 0-9, _, at most 31 characters, not
// starting with a digit unless it is a single digit: RoboChat's digits are tokens 0..9).  Every
// problem is an error naming file, line and what was expected: an unknown section, a bad id, a
// bad name, an id given twice in a family.
class TokenMap {
public:
	// Load path; false with err = "FILE:LINE: ..." on any problem (the map is then unchanged).
	bool load(const std::string &path, std::string &err);
	// Parse text as the file named `name` would be.
	bool parse(const std::string &text, const std::string &name, std::string &err);
	// The token of a marker; nullptr when it is not mapped.
	const std::string *find(MarkerFamily family, int id) const;
	size_t size() const { return map_.size(); }
	// Every marker of a token (the card generator prints these), in family and id order.
	std::vector<MarkerKey> markers_of(const std::string &token) const;
	const std::map<MarkerKey, std::string> &entries() const { return map_; }

private:
	std::map<MarkerKey, std::string> map_;
};

// One mapped marker seen in a frame.
struct TokenSighting {
	std::string token;
	double quality = 1; // the detection's confidence in [0, 1]; the best one is the frame's
};

struct TokenDebounceParams {
	unsigned stable_frames = 5; // tunable: frames in a row before a token counts (1/3 s at 15 fps)
	unsigned gone_frames = 5;   // tunable: frames without it before the same card counts again
};

class TokenDebouncer {
public:
	explicit TokenDebouncer(const TokenDebounceParams &p = {});
	// One frame's sightings (any order, possibly none).  Returns the token accepted in this frame,
	// or "" when none was.
	std::string update(const std::vector<TokenSighting> &seen);
	// Forget everything (the dialog was reset).
	void reset();
	const std::string &last_accepted() const { return last_; }

private:
	TokenDebounceParams p_;
	std::string candidate_, last_;
	unsigned run_ = 0;            // frames in a row the candidate has been the frame's token
	unsigned last_absent_ = 0;    // frames in a row without the last accepted token
	bool last_can_repeat_ = false; // it has left the view long enough to count again
};

} // namespace db::vision

#endif
