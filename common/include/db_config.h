/* SPDX-License-Identifier: Apache-2.0 */
/*
 * Table-driven INI loading on top of libinih.
 *
 * A program describes every key it accepts in a const table (section, name, type, where it goes
 * in the output struct, valid range, default).  db_config_load() parses the file with libinih and
 * rejects, with file, line and key in the message, anything the table does not allow: an unknown
 * key, a duplicate, a value that is not a number or out of range, a missing required key, and
 * lines libinih would misread (longer than 199 characters, a NUL byte, an indented setting,
 * which libinih would take as a continuation of the previous value).  On
 * error the output struct may be partly written; the caller must not use it.
 */
#ifndef DB_CONFIG_H
#define DB_CONFIG_H

#include <stdbool.h>
#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

enum db_config_type {
	DB_CONFIG_DOUBLE,  /* double; [min, max] */
	DB_CONFIG_INT,     /* int; [min, max] */
	DB_CONFIG_BOOL,    /* bool: true/false/yes/no/on/off/1/0 */
	DB_CONFIG_STRING,  /* char[count], NUL-terminated; longer values are an error */
	DB_CONFIG_DOUBLES, /* double[count], whitespace-separated, exactly count values; [min, max] each */
	DB_CONFIG_INTS,    /* int[count], as DOUBLES */
};

struct db_config_key {
	const char *section;
	const char *name;
	enum db_config_type type;
	size_t offset;      /* offsetof() into the output struct */
	unsigned count;     /* STRING: buffer size; DOUBLES/INTS: element count; else 0 */
	double min, max;    /* inclusive range for numbers */
	const char *dflt;   /* NULL: the key is required; else the text used when it is absent */
	const char *help;   /* units and meaning, quoted in error messages */
};

/* Error text buffer size that always holds a complete message. */
#define DB_CONFIG_ERR_LEN 512

/*
 * Load path into out according to keys[0..nkeys).  Returns 0, -ENOENT when the file cannot be
 * opened, or -EINVAL when it is invalid; err (DB_CONFIG_ERR_LEN bytes) then holds one line
 * "path:line: [section] key: what is wrong (what is expected)".
 */
int db_config_load(const char *path, const struct db_config_key *keys, size_t nkeys, void *out,
		   char *err);

/*
 * A hook for keys the table does not hold, such as list entries that may repeat (a scenario's
 * "fault = ..." lines).  Called with the key's line number; returns 1 when it took the key, 0 when
 * the key is unknown to it too (the loader reports "unknown key"), or -1 with why (whylen bytes)
 * saying what is wrong with the value.
 */
typedef int (*db_config_extra_fn)(void *user, const char *section, const char *name, const char *value,
				  int line, char *why, size_t whylen);
/* As db_config_load, offering keys the table does not hold to extra(user, ...) first. */
int db_config_load_ext(const char *path, const struct db_config_key *keys, size_t nkeys, void *out,
		       db_config_extra_fn extra, void *user, char *err);
/*
 * As db_config_load_ext, and when lines is not NULL (nkeys ints) lines[i] is the line keys[i] was
 * set on, 0 when it took its default: for messages about values found wrong after loading.
 */
int db_config_load_lines(const char *path, const struct db_config_key *keys, size_t nkeys, void *out,
			 db_config_extra_fn extra, void *user, int *lines, char *err);
/* Parse one value as the loader would (used for defaults and by command-line overrides). */
int db_config_parse_value(const struct db_config_key *key, const char *text, void *out, char *why,
			  size_t whylen);

#ifdef __cplusplus
}
#endif
#endif
