/* SPDX-License-Identifier: Apache-2.0 */
#include "modes.h"

#include <stddef.h>
#include <strings.h>

#include "db_mav.h"

/* The numbers are protocol: the dialect's DIVEBUDDY_MODE says them to every other program. */
#define SAME(m) ((int)CONTROL_MODE_##m == (int)DIVEBUDDY_MODE_##m)
_Static_assert(SAME(BOOT) && SAME(DISARMED) && SAME(IDLE) && SAME(SWIM) && SAME(HOVER) && SAME(SURFACE) && SAME(WALK) && SAME(FAULT),
	       "modes.h and common/mav/divebuddy.xml DIVEBUDDY_MODE disagree");
#undef SAME

static const char *const names[CONTROL_MODE_COUNT] = {
	"BOOT", "DISARMED", "IDLE", "SWIM", "HOVER", "SURFACE", "WALK", "FAULT",
};

const char *mode_name(enum control_mode m)
{
	return (unsigned)m < CONTROL_MODE_COUNT ? names[m] : "?";
}

bool mode_parse(const char *text, enum control_mode *out)
{
	for (unsigned i = 0; i < CONTROL_MODE_COUNT; i++)
		if (!strcasecmp(text, names[i])) {
			*out = (enum control_mode)i;
			return true;
		}
	return false;
}

bool mode_armed(enum control_mode m)
{
	return m >= CONTROL_MODE_IDLE && m <= CONTROL_MODE_WALK;
}

/* The transition table: allowed[from][to]. */
#define B CONTROL_MODE_BOOT
#define D CONTROL_MODE_DISARMED
#define I CONTROL_MODE_IDLE
#define S CONTROL_MODE_SWIM
#define H CONTROL_MODE_HOVER
#define U CONTROL_MODE_SURFACE
#define W CONTROL_MODE_WALK
#define F CONTROL_MODE_FAULT
static const bool allowed[CONTROL_MODE_COUNT][CONTROL_MODE_COUNT] = {
	/*            B  D  I  S  H  U  W  F */
	[B] = {[D] = 1, [F] = 1},
	[D] = {[I] = 1, [F] = 1},
	[I] = {[D] = 1, [S] = 1, [H] = 1, [U] = 1, [W] = 1, [F] = 1},
	[S] = {[D] = 1, [I] = 1, [H] = 1, [U] = 1, [W] = 1, [F] = 1},
	[H] = {[D] = 1, [I] = 1, [S] = 1, [U] = 1, [W] = 1, [F] = 1},
	[U] = {[D] = 1, [I] = 1, [S] = 1, [H] = 1, [W] = 1, [F] = 1},
	[W] = {[D] = 1, [I] = 1, [S] = 1, [H] = 1, [U] = 1, [F] = 1},
	[F] = {[D] = 1},
};

bool mode_transition_allowed(enum control_mode from, enum control_mode to, const char **why)
{
	const char *w = NULL;
	bool ok = (unsigned)from < CONTROL_MODE_COUNT && (unsigned)to < CONTROL_MODE_COUNT && from != to &&
		  allowed[from][to];
	if (!ok) {
		if ((unsigned)from >= CONTROL_MODE_COUNT || (unsigned)to >= CONTROL_MODE_COUNT)
			w = "unknown mode";
		else if (from == to)
			w = "already in that mode";
		else if (from == CONTROL_MODE_BOOT)
			w = "still booting: waiting for IMU and depth";
		else if (from == CONTROL_MODE_FAULT)
			w = "fault latched: DISARM to clear it";
		else if (from == CONTROL_MODE_DISARMED)
			w = "disarmed: ARM first";
		else if (to == CONTROL_MODE_BOOT)
			w = "BOOT is entered only at start";
		else
			w = "transition not allowed";
	}
	if (why)
		*why = w;
	return ok;
}
