/* SPDX-License-Identifier: Apache-2.0 */
#include "db_config.h"

#include <errno.h>
#include <ini.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

/* tunable: the most keys one table may hold (a compile-time bound keeps the loader allocation-free). */
#define DB_CONFIG_MAX_KEYS 256

struct loader {
	const char *path;
	FILE *fp;
	int line;              /* line just read, for the handler's messages */
	const struct db_config_key *keys;
	size_t nkeys;
	void *out;
	db_config_extra_fn extra;
	void *extra_user;
	int seen_line[DB_CONFIG_MAX_KEYS];
	char *err;
	bool failed;
	int fail_line;
};

static void fail_text(struct loader *l, int line, const char *text)
{
	if (l->failed)
		return; /* the first error is the one to fix first */
	l->failed = true;
	l->fail_line = line;
	snprintf(l->err, DB_CONFIG_ERR_LEN, "%s:%d: %s", l->path, line, text);
}

/*
 * libinih as packaged by Debian passes no line number to the handler, so the reader counts them.
 * It also catches what libinih would misread:
 *  - a line longer than its buffer (num - 1 characters): the rest would be read as a line of
 *    its own; a long comment is harmless, a long setting would be cut;
 *  - a NUL byte: the line would end there, silently;
 *  - an indented setting: libinih takes it as the continuation of the previous value.
 * Such a line reaches libinih empty, after the error is recorded.
 */
static char *reader(char *str, int num, void *stream)
{
	struct loader *l = stream;
	int c, n = 0;
	bool nul = false, too_long = false;
	while ((c = fgetc(l->fp)) != EOF && c != '\n') {
		if (c == '\0')
			nul = true;
		if (n < num - 1)
			str[n++] = (char)c;
		else
			too_long = true;
	}
	if (c == EOF && n == 0 && !too_long)
		return NULL;
	str[n] = '\0';
	l->line++;
	const char *p = str + strspn(str, " \t");
	const bool comment = *p == ';' || *p == '#';
	char why[96] = "";
	if (nul)
		snprintf(why, sizeof why, "NUL byte in the line (not a text file?)");
	else if (too_long && !comment)
		snprintf(why, sizeof why, "line longer than %d characters", num - 1);
	else if (p != str && *p && *p != '\r' && !comment)
		snprintf(why, sizeof why, "indented line: settings must start at the beginning of the line");
	if (why[0]) {
		fail_text(l, l->line, why);
		str[0] = '\0';
	}
	return str;
}

static bool parse_double(const char *text, double *v)
{
	char *end;
	errno = 0;
	*v = strtod(text, &end);
	return end != text && errno == 0 && isfinite(*v) && (*end == '\0');
}

static bool parse_int(const char *text, int *v)
{
	char *end;
	errno = 0;
	long x = strtol(text, &end, 10); /* base 10: a leading 0 is not octal here */
	if (end == text || errno || *end || x < INT32_MIN || x > INT32_MAX)
		return false;
	*v = (int)x;
	return true;
}

int db_config_parse_value(const struct db_config_key *k, const char *text, void *out, char *why,
			  size_t whylen)
{
	char *dst = (char *)out + k->offset;
	switch (k->type) {
	case DB_CONFIG_DOUBLE: {
		double v;
		if (!parse_double(text, &v)) {
			snprintf(why, whylen, "'%s' is not a number", text);
			return -EINVAL;
		}
		if (v < k->min || v > k->max) {
			snprintf(why, whylen, "%g is out of range [%g, %g]", v, k->min, k->max);
			return -ERANGE;
		}
		memcpy(dst, &v, sizeof v);
		return 0;
	}
	case DB_CONFIG_INT: {
		int v;
		if (!parse_int(text, &v)) {
			snprintf(why, whylen, "'%s' is not an integer", text);
			return -EINVAL;
		}
		if (v < k->min || v > k->max) {
			snprintf(why, whylen, "%d is out of range [%g, %g]", v, k->min, k->max);
			return -ERANGE;
		}
		memcpy(dst, &v, sizeof v);
		return 0;
	}
	case DB_CONFIG_BOOL: {
		static const char *yes[] = {"true", "yes", "on", "1"}, *no[] = {"false", "no", "off", "0"};
		for (size_t i = 0; i < 4; i++) {
			if (!strcasecmp(text, yes[i]) || !strcasecmp(text, no[i])) {
				bool v = !strcasecmp(text, yes[i]);
				memcpy(dst, &v, sizeof v);
				return 0;
			}
		}
		snprintf(why, whylen, "'%s' is not a boolean (true/false)", text);
		return -EINVAL;
	}
	case DB_CONFIG_STRING:
		if (strlen(text) >= k->count) {
			snprintf(why, whylen, "value is longer than %u characters", k->count - 1);
			return -EINVAL;
		}
		memcpy(dst, text, strlen(text) + 1);
		return 0;
	case DB_CONFIG_DOUBLES:
	case DB_CONFIG_INTS: {
		char buf[512];
		if (strlen(text) >= sizeof buf) {
			snprintf(why, whylen, "value is too long");
			return -EINVAL;
		}
		strcpy(buf, text);
		unsigned n = 0;
		char *save = NULL;
		for (char *tok = strtok_r(buf, " \t,", &save); tok; tok = strtok_r(NULL, " \t,", &save)) {
			if (n == k->count) {
				snprintf(why, whylen, "more than %u values", k->count);
				return -EINVAL;
			}
			double v;
			int iv = 0;
			bool ok = k->type == DB_CONFIG_DOUBLES ? parse_double(tok, &v)
							       : (parse_int(tok, &iv) && ((v = iv), true));
			if (!ok) {
				snprintf(why, whylen, "value %u '%s' is not a%s", n + 1, tok,
					 k->type == DB_CONFIG_DOUBLES ? " number" : "n integer");
				return -EINVAL;
			}
			if (v < k->min || v > k->max) {
				snprintf(why, whylen, "value %u (%g) is out of range [%g, %g]", n + 1, v,
					 k->min, k->max);
				return -ERANGE;
			}
			if (k->type == DB_CONFIG_DOUBLES)
				memcpy(dst + n * sizeof(double), &v, sizeof v);
			else
				memcpy(dst + n * sizeof(int), &iv, sizeof iv);
			n++;
		}
		if (n != k->count) {
			snprintf(why, whylen, "%u value%s given, %u expected", n, n == 1 ? "" : "s",
				 k->count);
			return -EINVAL;
		}
		return 0;
	}
	}
	snprintf(why, whylen, "internal: unknown key type");
	return -EINVAL;
}

static void fail(struct loader *l, int line, const char *section, const char *name, const char *why,
		 const char *help)
{
	if (l->failed)
		return;
	l->failed = true;
	l->fail_line = line;
	/* One snprintf into err: the message is cut only if the whole of it exceeds DB_CONFIG_ERR_LEN. */
	snprintf(l->err, DB_CONFIG_ERR_LEN, "%s:%d: [%s] %s: %s%s%s%s", l->path, line, section, name, why,
		 help ? " (" : "", help ? help : "", help ? ")" : "");
}

static int handler(void *user, const char *section, const char *name, const char *value)
{
	struct loader *l = user;
	if (!name) /* a section header alone: libinih with INI_CALL_HANDLER_ON_NEW_SECTION */
		return 1;
	for (size_t i = 0; i < l->nkeys; i++) {
		const struct db_config_key *k = &l->keys[i];
		if (strcmp(k->section, section) || strcmp(k->name, name))
			continue;
		if (l->seen_line[i]) {
			char why[96];
			snprintf(why, sizeof why, "duplicate key (first set on line %d)", l->seen_line[i]);
			fail(l, l->line, section, name, why, NULL);
			return 1;
		}
		l->seen_line[i] = l->line;
		char why[160];
		if (db_config_parse_value(k, value, l->out, why, sizeof why))
			fail(l, l->line, section, name, why, k->help);
		return 1;
	}
	if (l->extra) {
		char why[DB_CONFIG_ERR_LEN] = "";
		int rc = l->extra(l->extra_user, section, name, value, l->line, why, sizeof why);
		if (rc > 0)
			return 1;
		if (rc < 0) {
			fail(l, l->line, section, name, why, NULL);
			return 1;
		}
	}
	fail(l, l->line, section, name, "unknown key (misspelt, or in the wrong section?)", NULL);
	return 1;
}

int db_config_load(const char *path, const struct db_config_key *keys, size_t nkeys, void *out,
		   char *err)
{
	return db_config_load_ext(path, keys, nkeys, out, NULL, NULL, err);
}

int db_config_load_ext(const char *path, const struct db_config_key *keys, size_t nkeys, void *out,
		       db_config_extra_fn extra, void *user, char *err)
{
	return db_config_load_lines(path, keys, nkeys, out, extra, user, NULL, err);
}

int db_config_load_lines(const char *path, const struct db_config_key *keys, size_t nkeys, void *out,
			 db_config_extra_fn extra, void *user, int *lines, char *err)
{
	struct loader l = {.path = path, .keys = keys, .nkeys = nkeys, .out = out, .extra = extra,
			   .extra_user = user, .err = err};
	err[0] = '\0';
	if (nkeys > DB_CONFIG_MAX_KEYS) {
		snprintf(err, DB_CONFIG_ERR_LEN, "%s: internal: key table too large", path);
		return -EINVAL;
	}
	l.fp = fopen(path, "r");
	if (!l.fp) {
		snprintf(err, DB_CONFIG_ERR_LEN, "%s: cannot open: %s", path, strerror(errno));
		return -ENOENT;
	}
	int rc = ini_parse_stream(reader, &l, handler, &l);
	fclose(l.fp);
	if (rc > 0 && (!l.failed || rc < l.fail_line)) {
		snprintf(err, DB_CONFIG_ERR_LEN,
			 "%s:%d: syntax error (expected '[section]' or 'key = value')", path, rc);
		return -EINVAL;
	}
	if (l.failed)
		return -EINVAL;
	if (lines)
		for (size_t i = 0; i < nkeys; i++)
			lines[i] = l.seen_line[i];
	for (size_t i = 0; i < nkeys; i++) {
		if (l.seen_line[i])
			continue;
		const struct db_config_key *k = &keys[i];
		if (!k->dflt) {
			snprintf(err, DB_CONFIG_ERR_LEN, "%s:%d: [%s] %s: missing required key%s%s%s",
				 path, l.line, k->section, k->name, k->help ? " (" : "",
				 k->help ? k->help : "", k->help ? ")" : "");
			return -EINVAL;
		}
		char why[160];
		if (db_config_parse_value(k, k->dflt, out, why, sizeof why)) {
			snprintf(err, DB_CONFIG_ERR_LEN, "%s: [%s] %s: internal: bad default: %s", path,
				 k->section, k->name, why);
			return -EINVAL;
		}
	}
	return 0;
}
