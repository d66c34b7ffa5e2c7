/* SPDX-License-Identifier: Apache-2.0 */
#include "operator.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "divebuddy/mavlink.h"
#include "oled.h"

/* The wire's enums are ours: a DIVEBUDDY_OPERATOR_TEXT kind and a MAV_SEVERITY pass unchanged. */
#define SAME(a, b) ((int)(a) == (int)(b))
_Static_assert(SAME(OPERATOR_INFO, DIVEBUDDY_OPERATOR_INFO) &&
		   SAME(OPERATOR_TOKEN, DIVEBUDDY_OPERATOR_TOKEN) &&
		   SAME(OPERATOR_PROGRAM, DIVEBUDDY_OPERATOR_PROGRAM) &&
		   SAME(OPERATOR_PROMPT, DIVEBUDDY_OPERATOR_PROMPT) &&
		   SAME(OPERATOR_CLEAR, DIVEBUDDY_OPERATOR_CLEAR),
	       "enum operator_kind = DIVEBUDDY_OPERATOR_KIND");
_Static_assert(OPERATOR_SEV_WARNING == MAV_SEVERITY_WARNING &&
		   OPERATOR_SEV_NOTICE == MAV_SEVERITY_NOTICE &&
		   OPERATOR_SEV_INFO == MAV_SEVERITY_INFO,
	       "severities are MAV_SEVERITY");
_Static_assert(OPERATOR_TEXT_MAX == MAVLINK_MSG_STATUSTEXT_FIELD_TEXT_LEN &&
		   OPERATOR_TEXT_MAX == MAVLINK_MSG_DIVEBUDDY_OPERATOR_TEXT_FIELD_TEXT_LEN,
	       "event text = STATUSTEXT text = DIVEBUDDY_OPERATOR_TEXT text");

#define SEV_DEBUG 7
#define TOKEN_PREFIX "> "
#define PROGRAM_PREFIX "P "
#define WARN_PREFIX "!"
/* Most rows one event (or the prompt, or the program) takes on the OLED. */
#define ROWS_PER_ITEM 2

void operator_init(struct operator_feed *o, double redraw_hz)
{
	memset(o, 0, sizeof *o);
	if (!(redraw_hz > 0))
		redraw_hz = OPERATOR_REDRAW_HZ_DEFAULT;
	o->redraw_period_us = (uint64_t)llround(1e6 / redraw_hz);
	strcpy(o->mode, "-");
	o->battery_pct = -1;
	o->dirty = true;
}

static void copy_text(char dst[OPERATOR_TEXT_MAX + 1], const char *src)
{
	size_t n = src ? strnlen(src, OPERATOR_TEXT_MAX) : 0;
	for (size_t i = 0; i < n; i++) {
		unsigned char ch = (unsigned char)src[i];
		dst[i] = ch >= 0x20 && ch < 0x7f ? (char)ch : '?';
	}
	dst[n] = '\0';
}

/* Append a token, dropping the oldest whole tokens while the stream would overflow. */
static void tokens_append(char tokens[OPERATOR_TOKENS_MAX + 1], const char *tok)
{
	size_t n = strlen(tok), cur = strlen(tokens);
	while (cur && cur + 1 + n > OPERATOR_TOKENS_MAX) {
		char *sp = strchr(tokens, ' ');
		if (!sp) {
			cur = 0;
			break;
		}
		cur -= (size_t)(sp + 1 - tokens);
		memmove(tokens, sp + 1, cur + 1);
	}
	if (cur)
		tokens[cur++] = ' ';
	memcpy(tokens + cur, tok, n + 1); /* n <= OPERATOR_TEXT_MAX < OPERATOR_TOKENS_MAX */
}

const struct operator_line *operator_event(struct operator_feed *o, enum operator_kind kind,
					   uint8_t severity, const char *text, uint64_t now_us)
{
	if ((unsigned)kind >= OPERATOR_KIND_COUNT) {
		o->bad_kind++;
		return NULL;
	}
	struct operator_line l = {.time_us = now_us,
				  .kind = kind,
				  .severity = severity > SEV_DEBUG ? SEV_DEBUG : severity};
	copy_text(l.text, text);
	o->events++;
	o->dirty = true;
	switch (kind) {
	case OPERATOR_CLEAR:
		/* then its text, if any, is the first line of the fresh screen */
		o->log_count = 0;
		o->log_head = 0;
		o->tokens[0] = o->program[0] = o->prompt[0] = '\0';
		if (!l.text[0])
			return NULL;
		/* fall through */
	case OPERATOR_INFO: {
		unsigned slot = (o->log_head + o->log_count) % OPERATOR_LOG_LINES;
		if (o->log_count == OPERATOR_LOG_LINES)
			o->log_head = (o->log_head + 1) % OPERATOR_LOG_LINES;
		else
			o->log_count++;
		o->log[slot] = l;
		break;
	}
	case OPERATOR_TOKEN:
		if (l.text[0])
			tokens_append(o->tokens, l.text);
		break;
	case OPERATOR_PROGRAM:
		memcpy(o->program, l.text, sizeof o->program);
		break;
	case OPERATOR_PROMPT:
		memcpy(o->prompt, l.text, sizeof o->prompt);
		break;
	default:
		break;
	}
	if (!l.text[0])
		return NULL;
	o->last = l;
	return &o->last;
}

uint8_t operator_kind_severity(enum operator_kind kind)
{
	return kind == OPERATOR_PROMPT ? OPERATOR_SEV_NOTICE : OPERATOR_SEV_INFO;
}

void operator_status(struct operator_feed *o, const char *mode, double depth_m, double battery_frac,
		     bool failsafe)
{
	bool depth_valid = isfinite(depth_m);
	int32_t dm = 0;
	if (depth_valid) {
		double d = depth_m * 10;
		d = fmax(-99, fmin(999, d)); /* the header's range: -9.9 .. 99.9 m */
		dm = (int32_t)lround(d);
	}
	int pct = -1;
	if (battery_frac >= 0) /* false for NaN */
		pct = (int)lround((battery_frac > 1 ? 1 : battery_frac) * 100);
	if (!mode)
		mode = "-";
	if (depth_valid != o->depth_valid || dm != o->depth_dm || pct != o->battery_pct ||
	    failsafe != o->failsafe || strncmp(mode, o->mode, OPERATOR_MODE_MAX) != 0) {
		o->depth_valid = depth_valid;
		o->depth_dm = dm;
		o->battery_pct = pct;
		o->failsafe = failsafe;
		size_t n = strnlen(mode, OPERATOR_MODE_MAX);
		memcpy(o->mode, mode, n);
		o->mode[n] = '\0';
		o->dirty = true;
	}
}

bool operator_render_due(struct operator_feed *o, uint64_t now_us)
{
	if (!o->dirty)
		return false;
	if (o->rendered_once && now_us - o->last_render_us < o->redraw_period_us)
		return false;
	o->rendered_once = true;
	o->last_render_us = now_us;
	o->dirty = false;
	return true;
}

void operator_invalidate(struct operator_feed *o)
{
	o->dirty = true;
}

/* ---- lines from the wire ------------------------------------------------------------------- */

enum operator_wire_verdict operator_wire_check(unsigned kind, const char *field, size_t field_len)
{
	if (kind >= OPERATOR_KIND_COUNT)
		return OPERATOR_WIRE_BAD_KIND;
	size_t n = 0;
	while (n < field_len && field[n]) {
		unsigned char ch = (unsigned char)field[n];
		if (ch < 0x20 || ch >= 0x7f)
			return OPERATOR_WIRE_BAD_TEXT;
		n++;
	}
	/* MAVLink pads a char field with zeros: bytes after the NUL mean a sender that is not ours,
	 * or a corrupted buffer behind a valid CRC. */
	for (size_t i = n; i < field_len; i++)
		if (field[i])
			return OPERATOR_WIRE_BAD_TEXT;
	if (!n && (kind == OPERATOR_INFO || kind == OPERATOR_TOKEN || kind == OPERATOR_PROGRAM))
		return OPERATOR_WIRE_EMPTY;
	if (kind == OPERATOR_TOKEN) {
		if (field[0] == ' ' || field[n - 1] == ' ')
			return OPERATOR_WIRE_BAD_TOKEN;
		for (size_t i = 1; i < n; i++)
			if (field[i] == ' ' && field[i - 1] == ' ')
				return OPERATOR_WIRE_BAD_TOKEN;
	}
	return OPERATOR_WIRE_OK;
}

const char *operator_wire_verdict_name(enum operator_wire_verdict v)
{
	static const char *const names[OPERATOR_WIRE_VERDICTS] = {
	    [OPERATOR_WIRE_OK] = "ok",		   [OPERATOR_WIRE_BAD_LENGTH] = "bad length",
	    [OPERATOR_WIRE_BAD_KIND] = "bad kind", [OPERATOR_WIRE_BAD_TEXT] = "bad text",
	    [OPERATOR_WIRE_EMPTY] = "empty",	   [OPERATOR_WIRE_BAD_TOKEN] = "bad token"};
	return (unsigned)v < OPERATOR_WIRE_VERDICTS ? names[v] : "?";
}

/* ---- layout -------------------------------------------------------------------------------- */

/*
 * Break s into at most max_rows rows of OLED_COLS, at the last space of a row when there is one
 * in its second half (else mid-word); what does not fit is cut.  Returns the rows used.
 */
static int wrap(const char *s, char out[][OLED_COLS + 1], int max_rows)
{
	int n = 0;
	while (*s && n < max_rows) {
		size_t take = strlen(s);
		if (take > OLED_COLS) {
			take = OLED_COLS;
			for (size_t i = OLED_COLS; i > OLED_COLS / 2; i--)
				if (s[i] == ' ') {
					take = i;
					break;
				}
		}
		memcpy(out[n], s, take);
		out[n][take] = '\0';
		n++;
		s += take;
		while (*s == ' ')
			s++;
	}
	return n;
}

/* Draw rows bottom-up ending at *bottom (never above row 1, the header's); the last rows of the
 * item are kept when it does not fit. */
static void put_rows(uint8_t *fb, int *bottom, char rows[][OLED_COLS + 1], int n, bool inverse)
{
	for (int r = n - 1; r >= 0 && *bottom >= 1; r--, (*bottom)--) {
		oled_text(fb, 0, *bottom, rows[r]);
		if (inverse)
			oled_invert_row(fb, *bottom);
	}
}

/* "DISARMED 12.4m 87% FS": mode 8, depth 5 (-9.9..99.9 m), battery 3 ("100" when full), flag. */
static void render_header(const struct operator_feed *o, uint8_t *fb)
{
	/* sized for any int, though depth_dm and battery_pct are clamped to fit the header */
	char depth[32] = "-m", batt[16] = "--%";
	if (o->depth_valid) {
		int32_t a = o->depth_dm < 0 ? -o->depth_dm : o->depth_dm;
		snprintf(depth, sizeof depth, "%s%d.%dm", o->depth_dm < 0 ? "-" : "", (int)(a / 10),
			 (int)(a % 10));
	}
	if (o->battery_pct >= 100)
		strcpy(batt, "100");
	else if (o->battery_pct >= 0)
		snprintf(batt, sizeof batt, "%2d%%", o->battery_pct);
	char h[96];
	snprintf(h, sizeof h, "%-*s %5s %3s%s", OPERATOR_MODE_MAX, o->mode, depth, batt,
		 o->failsafe ? " FS" : "");
	oled_text(fb, 0, 0, h);
	oled_invert_row(fb, 0);
}

void operator_render(const struct operator_feed *o, uint8_t fb[HAL_DISPLAY_FB_BYTES])
{
	char rows[ROWS_PER_ITEM][OLED_COLS + 1];
	char buf[OPERATOR_TOKENS_MAX + 8];
	int bottom = OLED_ROWS - 1;

	oled_clear(fb);
	render_header(o, fb);
	if (o->prompt[0])
		put_rows(fb, &bottom, rows, wrap(o->prompt, rows, ROWS_PER_ITEM), true);
	if (o->tokens[0]) {
		/* the tail, from a token's start: the newest tokens are what the diver checks */
		const size_t room = OLED_COLS - strlen(TOKEN_PREFIX);
		size_t n = strlen(o->tokens);
		const char *p = o->tokens + (n > room ? n - room : 0);
		if (p > o->tokens && p[-1] != ' ' && strchr(p, ' '))
			p = strchr(p, ' ') + 1;
		snprintf(rows[0], sizeof rows[0], "%s%s", TOKEN_PREFIX, p);
		put_rows(fb, &bottom, rows, 1, false);
	}
	if (o->program[0]) {
		snprintf(buf, sizeof buf, "%s%s", PROGRAM_PREFIX, o->program);
		put_rows(fb, &bottom, rows, wrap(buf, rows, ROWS_PER_ITEM), false);
	}
	/* Events in rows 1..bottom: from the top while they fit, then scrolling (newest lowest). */
	char ev[OLED_ROWS][OLED_COLS + 1];
	int first = bottom; /* ev[first..bottom-1] are the rows shown, in order */
	for (unsigned i = o->log_count; i-- > 0 && first > 0;) {
		const struct operator_line *l = &o->log[(o->log_head + i) % OPERATOR_LOG_LINES];
		snprintf(buf, sizeof buf, "%s%s",
			 l->severity <= OPERATOR_SEV_WARNING ? WARN_PREFIX : "", l->text);
		int n = wrap(buf, rows, ROWS_PER_ITEM);
		for (int r = n - 1; r >= 0 && first > 0; r--)
			memcpy(ev[--first], rows[r], sizeof rows[r]);
	}
	for (int k = first; k < bottom; k++)
		oled_text(fb, 0, 1 + k - first, ev[k]);
}

/* ---- console ------------------------------------------------------------------------------- */

size_t operator_console_line(const struct operator_line *l, char *buf, size_t cap)
{
	static const char *const sev_tag[SEV_DEBUG + 1] = {"EMERG", "ALERT",  "CRIT", "ERROR",
							   "WARN",  "NOTICE", "INFO", "DEBUG"};
	static const char *const kind_tag[OPERATOR_KIND_COUNT] = {[OPERATOR_TOKEN] = "TOKEN",
								  [OPERATOR_PROGRAM] = "PROGRAM",
								  [OPERATOR_PROMPT] = "PROMPT",
								  [OPERATOR_CLEAR] = "CLEAR"};
	if (!cap)
		return 0;
	if (cap > HAL_CONSOLE_LINE_MAX + 1)
		cap = HAL_CONSOLE_LINE_MAX + 1;
	const char *tag = "?";
	if (l->kind == OPERATOR_INFO)
		tag = sev_tag[l->severity > SEV_DEBUG ? SEV_DEBUG : l->severity];
	else if ((unsigned)l->kind < OPERATOR_KIND_COUNT)
		tag = kind_tag[l->kind];
	int n = snprintf(
	    buf, cap, "%5llu.%03llu %-7s %.*s", (unsigned long long)(l->time_us / 1000000),
	    (unsigned long long)(l->time_us / 1000 % 1000), tag, OPERATOR_TEXT_MAX, l->text);
	if (n < 0) {
		buf[0] = '\0';
		return 0;
	}
	return (size_t)n < cap ? (size_t)n : cap - 1;
}
