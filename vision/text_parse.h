// SPDX-License-Identifier: Apache-2.0
//
// Small text-field helpers for the vision stack's own file formats (ground truth, tracker models,
// study configurations): one number per field, fields split on one separator.
#ifndef DB_VISION_TEXT_PARSE_H
#define DB_VISION_TEXT_PARSE_H

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

namespace db::vision {

// The whole of s as a finite number (no trailing text, no overflow, not inf or NaN).
inline bool text_number(const std::string &s, double &out)
{
	if (s.empty())
		return false;
	char *end = nullptr;
	errno = 0;
	const double v = std::strtod(s.c_str(), &end);
	if (errno || *end || !std::isfinite(v))
		return false;
	out = v;
	return true;
}

// s cut at every sep; empty fields kept ("a,,b" gives three), so "" gives one empty field.
inline std::vector<std::string> text_split(const std::string &s, char sep)
{
	std::vector<std::string> out;
	std::string cur;
	for (char c : s) {
		if (c == sep) {
			out.push_back(cur);
			cur.clear();
		} else {
			cur += c;
		}
	}
	out.push_back(cur);
	return out;
}

} // namespace db::vision

#endif // DB_VISION_TEXT_PARSE_H
