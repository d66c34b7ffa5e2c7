/* SPDX-License-Identifier: Apache-2.0 */
/*
 * Operator feedback: what the diver and the operator are told, in three places at once.
 *   - the serial console: one line per event (operator_console_line);
 *   - the OLED on the robot's back: a status header and the last few events, the token stream,
 *     the program and a confirmation prompt (operator_render, at most at the redraw rate);
 *   - STATUSTEXT to any ground station: the caller sends the text of the event it got back.
 * Events come from the control stack itself (mode, failsafe, refusals: kind OPERATOR_INFO with a
 * severity) and from the vision stack (DIVEBUDDY_OPERATOR_TEXT: token acknowledgements, the
 * program, prompts; severity from operator_kind_severity).
 *
 * Real time: everything here is bounded and allocation-free; state is the fixed arrays of struct
 * operator_feed.  Only operator_event (on an event), operator_console_line (on an event) and
 * operator_render (at the redraw rate) format text; operator_status and operator_render_due are a
 * few compares and are fine on every tick.
 *
 * OLED layout (21 columns x 8 rows of the 5x7 font, oled.h):
 *   row 0     status header, inverse video: mode, depth, battery, "FS" while in failsafe,
 *             e.g. "DISARMED  0.0m 87% FS"
 *   rows 1-7  bottom up: the prompt (inverse, up to 2 rows), then the token stream ("> " and its
 *             tail), then the program ("P " and up to 2 rows), then the newest events filling
 *             the rows left, newest lowest, each up to 2 rows (word-wrapped; "!" in front of
 *             WARNING and worse).  An event that no longer fits scrolls off the top.
 */
#ifndef FW_OPERATOR_H
#define FW_OPERATOR_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hal_console.h"
#include "hal_display.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Longest event text: that of STATUSTEXT and DIVEBUDDY_OPERATOR_TEXT (char[50]). */
#define OPERATOR_TEXT_MAX 50
/* Events kept for the OLED (more than it can show: 7 rows below the header). */
#define OPERATOR_LOG_LINES 7
/* The token stream kept for the OLED; the oldest whole tokens are dropped past this. */
#define OPERATOR_TOKENS_MAX 63
/* Mode name in the header. */
#define OPERATOR_MODE_MAX 8 /* "DISARMED" */
/* tunable: default OLED redraw rate; an SSD1306 over 400 kHz I2C takes ~25 ms per frame. */
#define OPERATOR_REDRAW_HZ_DEFAULT 5.0

/* What an event is.  Values are those of DIVEBUDDY_OPERATOR_KIND (checked in operator.c). */
enum operator_kind {
	/* a plain event line (the control stack's own: mode, failsafe, refusals) */
	OPERATOR_INFO = 0,
	/* a RoboChat token was read and accepted: appended to the token stream */
	OPERATOR_TOKEN = 1,
	/* the program as parsed so far: replaces the program line */
	OPERATOR_PROGRAM = 2,
	/* asks the diver to confirm: shown until CLEAR or an empty PROMPT */
	OPERATOR_PROMPT = 3,
	/* empties events, tokens, program and prompt; its text, if any, is the first new line */
	OPERATOR_CLEAR = 4,
	OPERATOR_KIND_COUNT
};

/* Severities are MAV_SEVERITY_* (= syslog levels): 0 emergency .. 4 warning .. 6 info, 7 debug. */
#define OPERATOR_SEV_WARNING 4
#define OPERATOR_SEV_NOTICE 5
#define OPERATOR_SEV_INFO 6

/* One event.  text: printable ASCII only (anything else became '?'), NUL-terminated. */
struct operator_line {
	uint64_t time_us;
	enum operator_kind kind;
	uint8_t severity;
	char text[OPERATOR_TEXT_MAX + 1];
};

/* The feed: all state, fixed size (about 1 KiB); the caller owns it.  Read-only outside here. */
struct operator_feed {
	uint64_t redraw_period_us;
	uint64_t last_render_us;
	bool rendered_once;
	bool dirty; /* something shown changed since the last redraw */
	/* events for the OLED: a ring, oldest at log_head */
	struct operator_line log[OPERATOR_LOG_LINES];
	unsigned log_head, log_count;
	struct operator_line last; /* the latest event, as returned by operator_event */
	char tokens[OPERATOR_TOKENS_MAX + 1];
	char program[OPERATOR_TEXT_MAX + 1];
	char prompt[OPERATOR_TEXT_MAX + 1];
	/* header, as shown: depth in decimetres and battery in percent, so a change is a change
	 * of what the display shows */
	char mode[OPERATOR_MODE_MAX + 1];
	bool depth_valid;
	int32_t depth_dm;
	int battery_pct; /* -1 unknown */
	bool failsafe;
	/* counters */
	uint64_t events;
	uint64_t bad_kind; /* events refused for a kind out of range (from the wire) */
};

/* Empty feed; mode "-", depth and battery unknown.  redraw_hz <= 0 or NaN: the default. */
void operator_init(struct operator_feed *o, double redraw_hz);

/*
 * Record an event at now_us.  text: at most OPERATOR_TEXT_MAX bytes are read, so a MAVLink char[50]
 * field that is not NUL-terminated when full may be passed as it is; non-printable bytes (and
 * newlines) become '?', so an event is always one console line.
 * Returns the event as recorded (&o->last, valid until the next call): print it with
 * operator_console_line and mirror line->text as STATUSTEXT with line->severity.  NULL when there
 * is nothing to tell (empty text, e.g. an empty PROMPT that only takes the prompt down: the OLED
 * still changes) or the kind is out of range (counted in bad_kind; nothing changes).
 */
const struct operator_line *operator_event(struct operator_feed *o, enum operator_kind kind,
					   uint8_t severity, const char *text, uint64_t now_us);

/* The STATUSTEXT severity of a line from the vision stack (which sends no severity): PROMPT is a
 * NOTICE (the diver must answer), everything else INFO. */
uint8_t operator_kind_severity(enum operator_kind kind);

/*
 * The header: mode name (cut at OPERATOR_MODE_MAX), depth in m (NaN: unknown), battery as a
 * fraction 0..1 (negative or NaN: unknown), failsafe flag.  Cheap (compares of what is shown);
 * call it every tick or at the redraw rate.  Marks the display dirty only when what it shows
 * changes (depth to 0.1 m, battery to 1 %).
 */
void operator_status(struct operator_feed *o, const char *mode, double depth_m, double battery_frac,
		     bool failsafe);

/*
 * True when the OLED should be redrawn now: something changed and the last redraw is at least
 * the redraw period ago (or there was none).  When it returns true it takes the redraw slot (the
 * caller must then render and present); a frame the display then drops (-EBUSY) is made good by
 * operator_invalidate.
 */
bool operator_render_due(struct operator_feed *o, uint64_t now_us);
void operator_invalidate(struct operator_feed *o);

/*
 * Lines from the vision stack (DIVEBUDDY_OPERATOR_TEXT: the camera pipeline's accepted tokens,
 * the mission's say) are checked before anything is shown: the vision stack may be broken or
 * not ours, and the diver must never see a garbled acknowledgement.  What a line can be refused
 * for, OPERATOR_WIRE_OK when it is fine.
 */
enum operator_wire_verdict {
	OPERATOR_WIRE_OK = 0,
	OPERATOR_WIRE_BAD_LENGTH, /* payload longer than the message (another dialect); the caller
	                             checks this one, it has the frame */
	OPERATOR_WIRE_BAD_KIND,   /* kind not a DIVEBUDDY_OPERATOR_KIND */
	OPERATOR_WIRE_BAD_TEXT,   /* a byte that is not printable ASCII before the end of the text
	                             (control bytes, DEL, anything >= 0x80: UTF-8 or garbage), or a
	                             non-zero byte after its terminating NUL */
	OPERATOR_WIRE_EMPTY,      /* INFO, TOKEN or PROGRAM without text: nothing to acknowledge */
	OPERATOR_WIRE_BAD_TOKEN,  /* TOKEN text with a leading, trailing or doubled space: the
	                             token stream is split at single spaces */
	OPERATOR_WIRE_VERDICTS
};

/*
 * Check a line from the wire: kind as received, field the text field of field_len bytes
 * (OPERATOR_TEXT_MAX for DIVEBUDDY_OPERATOR_TEXT: NUL-terminated, or not when full).  Pure,
 * bounded by field_len; allocation-free.
 */
enum operator_wire_verdict operator_wire_check(unsigned kind, const char *field, size_t field_len);
/* "bad length", "bad kind", "bad text", "empty", "bad token"; "ok" and "?" otherwise. */
const char *operator_wire_verdict_name(enum operator_wire_verdict v);

/* Lay out the whole frame (HAL_DISPLAY_FB_BYTES, overwritten).  Pure: reads o, writes fb. */
void operator_render(const struct operator_feed *o, uint8_t fb[HAL_DISPLAY_FB_BYTES]);

/*
 * The console line of an event:
 *     "   12.345 WARN    failsafe: vision link lost, surfacing"
 * seconds since boot (ms), a tag (the severity for INFO: EMERG ALERT CRIT ERROR WARN NOTICE INFO
 * DEBUG; else TOKEN PROGRAM PROMPT CLEAR), the text.  At most cap-1 and never more than
 * HAL_CONSOLE_LINE_MAX characters (at most 83 in practice), NUL-terminated; no newline.
 * Returns the length written.
 */
size_t operator_console_line(const struct operator_line *l, char *buf, size_t cap);

#ifdef __cplusplus
}
#endif
#endif
