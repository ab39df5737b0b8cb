/* report.c - the JSON summary of --report (see report.h). */
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "common.h"
#include "report.h"

void cli_buf_put(cli_json *j, const char *s, size_t n)
{
    if (j->oom)
        return;
    if (j->len + n + 1 > j->cap) {
        size_t cap = j->cap ? j->cap : 1024;
        while (cap < j->len + n + 1)
            cap *= 2;
        char *b = realloc(j->buf, cap);
        if (!b) {
            j->oom = 1;
            return;
        }
        j->buf = b;
        j->cap = cap;
    }
    memcpy(j->buf + j->len, s, n);
    j->len += n;
    j->buf[j->len] = '\0';
}

void cli_buf_puts(cli_json *j, const char *s)
{
    cli_buf_put(j, s, strlen(s));
}

/* Length of the valid UTF-8 sequence at p (1..4), or 0. */
static size_t utf8_len(const unsigned char *p)
{
    unsigned c = p[0];
    size_t n = c < 0xC2 ? 0 : c < 0xE0 ? 2 : c < 0xF0 ? 3 : c < 0xF5 ? 4 : 0;
    for (size_t k = 1; k < n; k++)
        if ((p[k] & 0xC0) != 0x80)
            return 0;
    if ((c == 0xE0 && p[1] < 0xA0) || (c == 0xED && p[1] >= 0xA0) || (c == 0xF0 && p[1] < 0x90) ||
        (c == 0xF4 && p[1] >= 0x90))
        return 0;       /* overlong, surrogate, above U+10FFFF */
    return n;
}

static void quoted(cli_json *j, const char *s)
{
    cli_buf_put(j, "\"", 1);
    for (const unsigned char *p = (const unsigned char *)s; *p;) {
        char esc[8];
        if (*p == '"' || *p == '\\') {
            esc[0] = '\\';
            esc[1] = (char)*p;
            cli_buf_put(j, esc, 2);
            p++;
        } else if (*p < 0x20 || *p == 0x7F) {
            snprintf(esc, sizeof esc, "\\u%04x", *p);
            cli_buf_puts(j, esc);
            p++;
        } else if (*p < 0x80) {
            cli_buf_put(j, (const char *)p, 1);
            p++;
        } else {
            size_t n = utf8_len(p);
            if (n) {
                cli_buf_put(j, (const char *)p, n);
                p += n;
            } else {
                cli_buf_puts(j, "\\ufffd");
                p++;
            }
        }
    }
    cli_buf_put(j, "\"", 1);
}

/* The separator and key of the next member. */
static void member(cli_json *j, const char *key)
{
    if (j->count[j->depth]++)
        cli_buf_put(j, ",", 1);
    if (j->depth) {
        cli_buf_put(j, "\n", 1);
        for (int i = 0; i < j->depth; i++)
            cli_buf_put(j, "  ", 2);
    }
    if (key) {
        quoted(j, key);
        cli_buf_put(j, ": ", 2);
    }
}

static void open_(cli_json *j, const char *key, const char *brace)
{
    member(j, key);
    cli_buf_puts(j, brace);
    if (j->depth + 1 < CLI_JSON_DEPTH) {
        j->depth++;
        j->count[j->depth] = 0;
        j->close[j->depth] = brace[0] == '{' ? '}' : ']';
    } else {
        j->oom = 1;     /* deeper than any report goes: a bug */
    }
}

void cli_json_object(cli_json *j, const char *key) { open_(j, key, "{"); }
void cli_json_array(cli_json *j, const char *key) { open_(j, key, "["); }

void cli_json_end(cli_json *j)
{
    if (j->depth <= 0) {
        j->oom = 1;
        return;
    }
    int had = j->count[j->depth];
    char close = j->close[j->depth];
    j->depth--;
    if (had) {
        cli_buf_put(j, "\n", 1);
        for (int i = 0; i < j->depth; i++)
            cli_buf_put(j, "  ", 2);
    }
    cli_buf_put(j, &close, 1);
}

void cli_json_str(cli_json *j, const char *key, const char *value)
{
    member(j, key);
    if (value)
        quoted(j, value);
    else
        cli_buf_puts(j, "null");
}

void cli_json_num(cli_json *j, const char *key, double value)
{
    member(j, key);
    char b[40];
    if (isfinite(value))
        snprintf(b, sizeof b, "%.17g", value);
    else
        snprintf(b, sizeof b, "null");
    cli_buf_puts(j, b);
}

void cli_json_seconds(cli_json *j, const char *key, double seconds)
{
    member(j, key);
    char b[40];
    snprintf(b, sizeof b, "%.6f", isfinite(seconds) && seconds > 0 ? seconds : 0.0);
    cli_buf_puts(j, b);
}

void cli_json_uint(cli_json *j, const char *key, uint64_t value)
{
    member(j, key);
    char b[32];
    snprintf(b, sizeof b, "%llu", (unsigned long long)value);
    cli_buf_puts(j, b);
}

void cli_json_bool(cli_json *j, const char *key, int value)
{
    member(j, key);
    cli_buf_puts(j, value ? "true" : "false");
}

void cli_json_free(cli_json *j)
{
    free(j->buf);
    memset(j, 0, sizeof *j);
}

int cli_report_open(cli_report *r, const char *path)
{
    elm_error err = { 0 };
    r->path = path;
    r->out = NULL;
    r->fd = -1;
    if (strcmp(path, "-") == 0) {
        r->fd = 1;
        return 1;
    }
    if (elm_atomic_open(path, &r->out, &r->fd, &err) != ELM_OK) {
        cli_error("%s", err.message);
        return 0;
    }
    return 1;
}

int cli_report_commit(cli_report *r, cli_json *j)
{
    elm_error err = { 0 };
    cli_buf_put(j, "\n", 1);
    if (j->oom || j->depth) {
        cli_error("%s: out of memory for the report", r->path);
        cli_report_abort(r);
        return 0;
    }
    for (size_t off = 0; off < j->len;) {
        ssize_t n = write(r->fd, j->buf + off, j->len - off);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0) {
            cli_error("%s: write error: %s", strcmp(r->path, "-") ? r->path : "<stdout>", strerror(n < 0 ? errno : EIO));
            cli_report_abort(r);
            return 0;
        }
        off += (size_t)n;
    }
    if (!r->out)
        return 1;
    elm_atomic *a = r->out;
    r->out = NULL;
    if (elm_atomic_commit(a, &err) != ELM_OK) {
        cli_error("%s", err.message);
        return 0;
    }
    return 1;
}

void cli_report_abort(cli_report *r)
{
    elm_atomic_abort(r->out);
    r->out = NULL;
}

void cli_file_digest(const char *path, char out[17])
{
    out[0] = '\0';
    int fd = open(path, O_RDONLY | O_CLOEXEC);
    if (fd < 0)
        return;
    uint64_t h = CLI_FNV_INIT;
    char buf[1 << 16];
    ssize_t n;
    while ((n = read(fd, buf, sizeof buf)) != 0) {
        if (n < 0) {
            if (errno == EINTR)
                continue;
            close(fd);
            return;
        }
        h = cli_fnv(h, buf, (size_t)n);
    }
    close(fd);
    snprintf(out, 17, "%016llx", (unsigned long long)h);
}
