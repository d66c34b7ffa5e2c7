// SPDX-License-Identifier: Apache-2.0
//
// printf into a std::string, for the vision stack's report lines (decisions, the user study, plot
// labels).  The result is cut at 1023 characters: these are lines for people, never data.
#ifndef DB_VISION_STRFMT_H
#define DB_VISION_STRFMT_H

#include <cstdarg>
#include <cstdio>
#include <string>

namespace db::vision {

inline std::string strfmt(const char *f, ...) __attribute__((format(printf, 1, 2)));
inline std::string strfmt(const char *f, ...)
{
	char b[1024];
	va_list ap;
	va_start(ap, f);
	std::vsnprintf(b, sizeof b, f, ap);
	va_end(ap);
	return b;
}

} // namespace db::vision

#endif
