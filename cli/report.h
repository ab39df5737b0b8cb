/* report.h - --report FILE: a JSON summary of a run (elm-bake, elm-apply).
 *
 * A small JSON writer into memory (strings escaped: quote, backslash,
 * control characters as \u00XX; bytes >= 0x80 are passed through, so
 * UTF-8 stays UTF-8 and invalid UTF-8 is replaced by U+FFFD), and the
 * atomic write of the result: the report appears whole or not at all. */
#ifndef ELM_CLI_REPORT_H
#define ELM_CLI_REPORT_H

#include <stddef.h>
#include <stdint.h>

#include "../formats/formats.h"

#define CLI_JSON_DEPTH 16

typedef struct cli_json {
    char *buf;
    size_t len, cap;
    int oom;
    int depth;
    int count[CLI_JSON_DEPTH];  /* members so far at each level */
    char close[CLI_JSON_DEPTH]; /* '}' or ']' of each level */
} cli_json;

/* Containers; key may be NULL inside an array (or at the top). */
void cli_json_object(cli_json *j, const char *key);
void cli_json_array(cli_json *j, const char *key);
void cli_json_end(cli_json *j);          /* closes the innermost one */
void cli_json_str(cli_json *j, const char *key, const char *value);  /* NULL: null */
void cli_json_num(cli_json *j, const char *key, double value);       /* non-finite: null */
/* Seconds, to the microsecond. */
void cli_json_seconds(cli_json *j, const char *key, double seconds);
void cli_json_uint(cli_json *j, const char *key, uint64_t value);
void cli_json_bool(cli_json *j, const char *key, int value);
void cli_json_free(cli_json *j);
/* Raw text into the buffer (for other text formats: --plan). */
void cli_buf_put(cli_json *j, const char *s, size_t n);
void cli_buf_puts(cli_json *j, const char *s);

/* The report's output, opened before any work so that an unwritable
 * path fails first. path "-": standard output. 0 after a message. */
typedef struct cli_report {
    const char *path;
    elm_atomic *out;
    int fd;
} cli_report;
int cli_report_open(cli_report *r, const char *path);
/* Writes j (plus a newline) and commits; 0 after a message. */
int cli_report_commit(cli_report *r, cli_json *j);
/* Removes the temp file of an unfinished report. */
void cli_report_abort(cli_report *r);

/* 16 hex digits: FNV-1a 64 of the file's bytes, or "" when it cannot be
 * read. */
void cli_file_digest(const char *path, char out[17]);

#endif
