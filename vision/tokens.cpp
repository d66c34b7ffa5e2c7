// SPDX-License-Identifier: Apache-2.0
#include "tokens.h"

#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

namespace db::vision {

const char *to_string(MarkerFamily f)
{
	switch (f) {
	case MarkerFamily::Aruco: return "aruco";
	case MarkerFamily::AprilTag: return "apriltag";
	case MarkerFamily::Fourier: return "fourier";
	}
	return "?";
}

namespace {

std::string trim(const std::string &s)
{
	size_t a = s.find_first_not_of(" \t\r"), b = s.find_last_not_of(" \t\r");
	return a == std::string::npos ? "" : s.substr(a, b - a + 1);
}

bool valid_token(const std::string &t)
{
	if (t.empty() || t.size() > 31)
		return false;
	if (std::isdigit((unsigned char)t[0]) && t.size() > 1)
		return false; // a digit is a token on its own; a name starts with a letter or _
	for (char c : t)
		if (!(std::isupper((unsigned char)c) || std::isdigit((unsigned char)c) || c == '_'))
			return false;
	return true;
}

} // namespace

bool TokenMap::load(const std::string &path, std::string &err)
{
	std::ifstream f(path);
	if (!f) {
		err = path + ": cannot read: " + std::strerror(errno);
		return false;
	}
	std::stringstream ss;
	ss << f.rdbuf();
	return parse(ss.str(), path, err);
}

bool TokenMap::parse(const std::string &text, const std::string &name, std::string &err)
{
	std::map<MarkerKey, std::string> out;
	std::istringstream in(text);
	std::string line;
	bool have_family = false;
	MarkerFamily family = MarkerFamily::Aruco;
	for (int n = 1; std::getline(in, line); n++) {
		const std::string where = name + ":" + std::to_string(n) + ": ";
		size_t c = line.find_first_of(";#");
		std::string s = trim(c == std::string::npos ? line : line.substr(0, c));
		if (s.empty())
			continue;
		if (s.front() == '[') {
			if (s == "[aruco]")
				family = MarkerFamily::Aruco;
			else if (s == "[apriltag]")
				family = MarkerFamily::AprilTag;
			else if (s == "[fourier]")
				family = MarkerFamily::Fourier;
			else {
				err = where + "unknown section " + s + ": expected [aruco], [apriltag] or [fourier]";
				return false;
			}
			have_family = true;
			continue;
		}
		size_t eq = s.find('=');
		if (eq == std::string::npos) {
			err = where + "expected 'ID = TOKEN', got '" + s + "'";
			return false;
		}
		if (!have_family) {
			err = where + "'" + s + "' before any section: put it under [aruco], [apriltag] or [fourier]";
			return false;
		}
		std::string id_s = trim(s.substr(0, eq)), token = trim(s.substr(eq + 1));
		char *end = nullptr;
		errno = 0;
		long id = std::strtol(id_s.c_str(), &end, 10);
		const long max_id = family == MarkerFamily::Fourier ? 255 : 65535;
		if (id_s.empty() || *end || errno || id < 0 || id > max_id) {
			err = where + "marker id '" + id_s + "': expected an integer in [0, " + std::to_string(max_id) + "]";
			return false;
		}
		if (!valid_token(token)) {
			err = where + "token '" + token + "': expected an upper-case name (A-Z, 0-9, _; at most 31 characters) "
			      "or a single digit";
			return false;
		}
		MarkerKey k{family, (int)id};
		if (out.count(k)) {
			err = where + std::string(to_string(family)) + " marker " + id_s + " is given twice (it was " + out[k] + ")";
			return false;
		}
		out[k] = token;
	}
	map_.swap(out);
	return true;
}

const std::string *TokenMap::find(MarkerFamily family, int id) const
{
	auto it = map_.find(MarkerKey{family, id});
	return it == map_.end() ? nullptr : &it->second;
}

std::vector<MarkerKey> TokenMap::markers_of(const std::string &token) const
{
	std::vector<MarkerKey> out;
	for (const auto &e : map_)
		if (e.second == token)
			out.push_back(e.first);
	return out;
}

TokenDebouncer::TokenDebouncer(const TokenDebounceParams &p) : p_(p)
{
	if (p_.stable_frames < 1)
		p_.stable_frames = 1;
	if (p_.gone_frames < 1)
		p_.gone_frames = 1;
}

void TokenDebouncer::reset()
{
	candidate_.clear();
	last_.clear();
	run_ = last_absent_ = 0;
	last_can_repeat_ = false;
}

std::string TokenDebouncer::update(const std::vector<TokenSighting> &seen)
{
	const TokenSighting *best = nullptr;
	for (const auto &s : seen)
		if (!s.token.empty() && (!best || s.quality > best->quality))
			best = &s;
	const std::string frame = best ? best->token : std::string();
	bool last_seen = false;
	for (const auto &s : seen)
		last_seen = last_seen || (!last_.empty() && s.token == last_);
	if (!last_.empty()) {
		last_absent_ = last_seen ? 0 : last_absent_ + 1;
		if (last_absent_ >= p_.gone_frames)
			last_can_repeat_ = true;
	}
	if (frame.empty()) {
		candidate_.clear();
		run_ = 0;
		return "";
	}
	if (frame == candidate_)
		run_++;
	else {
		candidate_ = frame;
		run_ = 1;
	}
	if (run_ != p_.stable_frames)
		return ""; // not yet, or counted already while it stays up
	if (frame == last_ && !last_can_repeat_)
		return ""; // the same card still up, or back too soon
	last_ = frame;
	last_absent_ = 0;
	last_can_repeat_ = false;
	return frame;
}

} // namespace db::vision
