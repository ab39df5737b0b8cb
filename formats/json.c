/* json.c - a strict, non-recursive JSON (RFC 8259) parser; see json.h. */
#include "json.h"

#include <locale.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define NONE ((size_t)-1)

/* Parent/sibling links by index while the value array may still move;
 * turned into pointers once parsing is done. */
typedef struct link {
    size_t first, last, next;
} link;

typedef struct frame {
    size_t node;              /* index of the open array/object */
} frame;

typedef struct parser {
    const char *text;
    size_t len, pos;
    uint32_t max_depth;
    size_t max_values;

    json_value *values;
    link *links;
    size_t count, cap;

    char *arena;              /* decoded strings; len + 1 bytes always suffice */
    size_t arena_used;

    frame *stack;
    size_t depth, stack_cap;

    const json_value **scratch;   /* for the duplicate-key check */
    size_t scratch_cap;

    size_t err_offset;
    elm_error *err;
} parser;

__attribute__((format(printf, 4, 5)))
static elm_status fail(parser *p, elm_status st, size_t offset, const char *fmt, ...)
{
    p->err_offset = offset;
    va_list ap;
    va_start(ap, fmt);
    elm_verrorf(p->err, st, fmt, ap);
    va_end(ap);
    return st;
}

/* Describes the byte at offset for "expected X, found Y" messages. */
static void describe(const parser *p, size_t at, char *buf, size_t size)
{
    if (at >= p->len) {
        snprintf(buf, size, "end of input");
        return;
    }
    unsigned char c = (unsigned char)p->text[at];
    if (c >= 0x21 && c < 0x7f)
        snprintf(buf, size, "'%c'", c);
    else
        snprintf(buf, size, "byte 0x%02x", c);
}

static void skip_ws(parser *p)
{
    while (p->pos < p->len) {
        char c = p->text[p->pos];
        if (c != ' ' && c != '\t' && c != '\n' && c != '\r')
            break;
        p->pos++;
    }
}

static elm_status new_value(parser *p, json_type type, size_t offset, size_t *out_index)
{
    if (p->max_values && p->count >= p->max_values)
        return fail(p, ELM_ERR_LIMIT, offset, "more than %zu JSON values", p->max_values);
    if (p->count == p->cap) {
        size_t cap = p->cap ? p->cap * 2 : 64;
        json_value *v = realloc(p->values, cap * sizeof *v);
        if (!v)
            return fail(p, ELM_ERR_OUT_OF_MEMORY, offset, "out of memory");
        p->values = v;
        link *l = realloc(p->links, cap * sizeof *l);
        if (!l)
            return fail(p, ELM_ERR_OUT_OF_MEMORY, offset, "out of memory");
        p->links = l;
        p->cap = cap;
    }
    size_t i = p->count++;
    memset(&p->values[i], 0, sizeof p->values[i]);
    p->values[i].type = type;
    p->values[i].offset = offset;
    p->links[i].first = p->links[i].last = p->links[i].next = NONE;
    /* Link it into the open container, if any. */
    if (p->depth) {
        size_t parent = p->stack[p->depth - 1].node;
        link *pl = &p->links[parent];
        if (pl->first == NONE)
            pl->first = i;
        else
            p->links[pl->last].next = i;
        pl->last = i;
        p->values[parent].count++;
    }
    *out_index = i;
    return ELM_OK;
}

static int hex4(const char *s, unsigned *out)
{
    unsigned v = 0;
    for (int k = 0; k < 4; k++) {
        char c = s[k];
        v <<= 4;
        if (c >= '0' && c <= '9')
            v |= (unsigned)(c - '0');
        else if (c >= 'a' && c <= 'f')
            v |= (unsigned)(c - 'a' + 10);
        else if (c >= 'A' && c <= 'F')
            v |= (unsigned)(c - 'A' + 10);
        else
            return 0;
    }
    *out = v;
    return 1;
}

/* Length of the valid UTF-8 sequence at s (n bytes available), or 0. */
static size_t utf8_sequence(const unsigned char *s, size_t n)
{
    unsigned char c = s[0];
    size_t k;
    unsigned char lo = 0x80, hi = 0xBF;
    if (c < 0x80)
        return 1;
    if (c >= 0xC2 && c <= 0xDF)
        k = 2;
    else if (c >= 0xE0 && c <= 0xEF) {
        k = 3;
        if (c == 0xE0)
            lo = 0xA0;          /* overlong */
        else if (c == 0xED)
            hi = 0x9F;          /* UTF-16 surrogates */
    } else if (c >= 0xF0 && c <= 0xF4) {
        k = 4;
        if (c == 0xF0)
            lo = 0x90;          /* overlong */
        else if (c == 0xF4)
            hi = 0x8F;          /* above U+10FFFF */
    } else
        return 0;
    if (n < k)
        return 0;
    if (s[1] < lo || s[1] > hi)
        return 0;
    for (size_t j = 2; j < k; j++)
        if (s[j] < 0x80 || s[j] > 0xBF)
            return 0;
    return k;
}

static size_t utf8_encode(unsigned cp, char *out)
{
    if (cp < 0x80) {
        out[0] = (char)cp;
        return 1;
    }
    if (cp < 0x800) {
        out[0] = (char)(0xC0 | (cp >> 6));
        out[1] = (char)(0x80 | (cp & 0x3F));
        return 2;
    }
    if (cp < 0x10000) {
        out[0] = (char)(0xE0 | (cp >> 12));
        out[1] = (char)(0x80 | ((cp >> 6) & 0x3F));
        out[2] = (char)(0x80 | (cp & 0x3F));
        return 3;
    }
    out[0] = (char)(0xF0 | (cp >> 18));
    out[1] = (char)(0x80 | ((cp >> 12) & 0x3F));
    out[2] = (char)(0x80 | ((cp >> 6) & 0x3F));
    out[3] = (char)(0x80 | (cp & 0x3F));
    return 4;
}

/* Parses the string whose opening quote is at p->pos into the arena. The
 * decoded form (plus its NUL) is never longer than the quoted source, so
 * the arena of len + 1 bytes cannot overflow. */
static elm_status parse_string(parser *p, const char **out_str, size_t *out_len)
{
    const char *t = p->text;
    size_t start = p->pos, i = p->pos + 1;
    char *dst = p->arena + p->arena_used;
    size_t n = 0;
    for (;;) {
        if (i >= p->len)
            return fail(p, ELM_ERR_PARSE, start, "unterminated string");
        unsigned char c = (unsigned char)t[i];
        if (c == '"') {
            i++;
            break;
        }
        if (c < 0x20)
            return fail(p, ELM_ERR_PARSE, i, "control character 0x%02x in a string (must be escaped)", c);
        if (c == '\\') {
            if (i + 1 >= p->len)
                return fail(p, ELM_ERR_PARSE, start, "unterminated string");
            char e = t[i + 1];
            char simple = 0;
            switch (e) {
            case '"': simple = '"'; break;
            case '\\': simple = '\\'; break;
            case '/': simple = '/'; break;
            case 'b': simple = '\b'; break;
            case 'f': simple = '\f'; break;
            case 'n': simple = '\n'; break;
            case 'r': simple = '\r'; break;
            case 't': simple = '\t'; break;
            case 'u': break;
            default: {
                char d[32];
                describe(p, i + 1, d, sizeof d);
                return fail(p, ELM_ERR_PARSE, i, "invalid escape: backslash followed by %s", d);
            }
            }
            if (simple) {
                dst[n++] = simple;
                i += 2;
                continue;
            }
            unsigned cp, lo;
            if (i + 6 > p->len || !hex4(t + i + 2, &cp))
                return fail(p, ELM_ERR_PARSE, i, "invalid \\u escape (needs 4 hex digits)");
            size_t esc = i;
            i += 6;
            if (cp >= 0xDC00 && cp <= 0xDFFF)
                return fail(p, ELM_ERR_PARSE, esc, "invalid \\u escape: lone low surrogate \\u%04X", cp);
            if (cp >= 0xD800 && cp <= 0xDBFF) {
                if (i + 6 > p->len || t[i] != '\\' || t[i + 1] != 'u' || !hex4(t + i + 2, &lo) ||
                    lo < 0xDC00 || lo > 0xDFFF)
                    return fail(p, ELM_ERR_PARSE, esc,
                                "invalid \\u escape: high surrogate \\u%04X not followed by a low surrogate", cp);
                cp = 0x10000 + ((cp - 0xD800) << 10) + (lo - 0xDC00);
                i += 6;
            }
            n += utf8_encode(cp, dst + n);
            continue;
        }
        if (c < 0x80) {
            dst[n++] = (char)c;
            i++;
            continue;
        }
        size_t k = utf8_sequence((const unsigned char *)t + i, p->len - i);
        if (!k)
            return fail(p, ELM_ERR_PARSE, i, "invalid UTF-8 in a string");
        memcpy(dst + n, t + i, k);
        n += k;
        i += k;
    }
    dst[n] = '\0';
    p->arena_used += n + 1;
    p->pos = i;
    *out_str = dst;
    *out_len = n;
    return ELM_OK;
}

static int is_digit(const parser *p, size_t i)
{
    return i < p->len && p->text[i] >= '0' && p->text[i] <= '9';
}

/* Checks the RFC 8259 number grammar strictly, then converts with strtod
 * (on a copy, with the locale's decimal point, so LC_NUMERIC cannot bite). */
static elm_status parse_number(parser *p, double *out)
{
    size_t start = p->pos, i = p->pos;
    if (i < p->len && p->text[i] == '-')
        i++;
    if (!is_digit(p, i))
        return fail(p, ELM_ERR_PARSE, start, "invalid number (a digit must follow '-')");
    if (p->text[i] == '0') {
        i++;
        if (is_digit(p, i))
            return fail(p, ELM_ERR_PARSE, start, "invalid number (leading zeros are not allowed)");
    } else {
        while (is_digit(p, i))
            i++;
    }
    size_t dot = NONE;
    if (i < p->len && p->text[i] == '.') {
        dot = i - start;
        i++;
        if (!is_digit(p, i))
            return fail(p, ELM_ERR_PARSE, start, "invalid number (a digit must follow '.')");
        while (is_digit(p, i))
            i++;
    }
    if (i < p->len && (p->text[i] == 'e' || p->text[i] == 'E')) {
        i++;
        if (i < p->len && (p->text[i] == '+' || p->text[i] == '-'))
            i++;
        if (!is_digit(p, i))
            return fail(p, ELM_ERR_PARSE, start, "invalid number (a digit must follow the exponent)");
        while (is_digit(p, i))
            i++;
    }
    size_t n = i - start;
    const char *dp = localeconv()->decimal_point;
    size_t dpn = (dp && *dp) ? strlen(dp) : 1;
    char small[128], *buf = small;
    if (n + dpn + 1 > sizeof small) {
        buf = malloc(n + dpn + 1);
        if (!buf)
            return fail(p, ELM_ERR_OUT_OF_MEMORY, start, "out of memory");
    }
    if (dot == NONE) {
        memcpy(buf, p->text + start, n);
        buf[n] = '\0';
    } else {
        memcpy(buf, p->text + start, dot);
        memcpy(buf + dot, (dp && *dp) ? dp : ".", dpn);
        memcpy(buf + dot + dpn, p->text + start + dot + 1, n - dot - 1);
        buf[n - 1 + dpn] = '\0';
    }
    double v = strtod(buf, NULL);
    if (buf != small)
        free(buf);
    if (!isfinite(v))
        return fail(p, ELM_ERR_PARSE, start, "number %.*s is out of range", (int)(n > 40 ? 40 : n),
                    p->text + start);
    p->pos = i;
    *out = v;
    return ELM_OK;
}

static int cmp_key(const void *a, const void *b)
{
    const json_value *x = *(const json_value *const *)a, *y = *(const json_value *const *)b;
    size_t n = x->key_len < y->key_len ? x->key_len : y->key_len;
    int c = memcmp(x->key, y->key, n);
    if (c)
        return c;
    if (x->key_len != y->key_len)
        return x->key_len < y->key_len ? -1 : 1;
    return x->key_offset < y->key_offset ? -1 : x->key_offset > y->key_offset;
}

/* Duplicate keys, found by sorting (no quadratic blow-up on huge objects);
 * reports the first repeated key in text order. */
static elm_status check_duplicates(parser *p, size_t obj)
{
    size_t n = p->values[obj].count;
    if (n < 2)
        return ELM_OK;
    if (n > p->scratch_cap) {
        const json_value **s = realloc(p->scratch, n * sizeof *s);
        if (!s)
            return fail(p, ELM_ERR_OUT_OF_MEMORY, p->values[obj].offset, "out of memory");
        p->scratch = s;
        p->scratch_cap = n;
    }
    size_t k = 0;
    for (size_t c = p->links[obj].first; c != NONE; c = p->links[c].next)
        p->scratch[k++] = &p->values[c];
    qsort(p->scratch, n, sizeof *p->scratch, cmp_key);
    const json_value *dup = NULL;
    for (size_t j = 1; j < n; j++) {
        const json_value *a = p->scratch[j - 1], *b = p->scratch[j];
        if (a->key_len == b->key_len && memcmp(a->key, b->key, a->key_len) == 0 &&
            (!dup || b->key_offset < dup->key_offset))
            dup = b;
    }
    if (dup)
        return fail(p, ELM_ERR_PARSE, dup->key_offset, "duplicate key \"%.*s\"",
                    (int)(dup->key_len > 64 ? 64 : dup->key_len), dup->key);
    return ELM_OK;
}

/* Parses "key" : at p->pos (after whitespace), leaving pos at the value. */
static elm_status parse_key(parser *p, const char **key, size_t *key_len, size_t *key_offset)
{
    skip_ws(p);
    if (p->pos >= p->len || p->text[p->pos] != '"') {
        char d[32];
        describe(p, p->pos, d, sizeof d);
        int trailing = p->pos < p->len && p->text[p->pos] == '}';
        return fail(p, ELM_ERR_PARSE, p->pos, "expected a string key, found %s%s", d,
                    trailing ? " (trailing commas are not allowed)" : "");
    }
    *key_offset = p->pos;
    elm_status st = parse_string(p, key, key_len);
    if (st != ELM_OK)
        return st;
    skip_ws(p);
    if (p->pos >= p->len || p->text[p->pos] != ':') {
        char d[32];
        describe(p, p->pos, d, sizeof d);
        return fail(p, ELM_ERR_PARSE, p->pos, "expected ':' after the key, found %s", d);
    }
    p->pos++;
    return ELM_OK;
}

static elm_status push(parser *p, size_t node)
{
    if (p->depth == p->stack_cap) {
        size_t cap = p->stack_cap ? p->stack_cap * 2 : 16;
        frame *s = realloc(p->stack, cap * sizeof *s);
        if (!s)
            return fail(p, ELM_ERR_OUT_OF_MEMORY, p->pos, "out of memory");
        p->stack = s;
        p->stack_cap = cap;
    }
    p->stack[p->depth++].node = node;
    return ELM_OK;
}

static elm_status run(parser *p)
{
    elm_status st;
    const char *key = NULL;
    size_t key_len = 0, key_offset = 0;
    int have_key = 0;

    skip_ws(p);
    if (p->pos >= p->len)
        return fail(p, ELM_ERR_PARSE, p->pos, "no JSON value (the input is empty)");

    for (;;) {
        /* A value is expected at p->pos. */
        skip_ws(p);
        size_t at = p->pos, idx;
        char c = at < p->len ? p->text[at] : '\0';
        int container = 0;
        if (c == '{' || c == '[') {
            if (p->depth >= p->max_depth)
                return fail(p, ELM_ERR_LIMIT, at, "nesting deeper than %u levels", p->max_depth);
            if ((st = new_value(p, c == '{' ? JSON_OBJECT : JSON_ARRAY, at, &idx)) != ELM_OK)
                return st;
            container = 1;
        } else if (c == '"') {
            const char *s;
            size_t n;
            if ((st = new_value(p, JSON_STRING, at, &idx)) != ELM_OK)
                return st;
            if ((st = parse_string(p, &s, &n)) != ELM_OK)
                return st;
            p->values[idx].str = s;
            p->values[idx].str_len = n;
        } else if (c == '-' || (c >= '0' && c <= '9')) {
            double v = 0;
            if ((st = new_value(p, JSON_NUMBER, at, &idx)) != ELM_OK)
                return st;
            if ((st = parse_number(p, &v)) != ELM_OK)
                return st;
            p->values[idx].number = v;
        } else if (at + 4 <= p->len && memcmp(p->text + at, "true", 4) == 0) {
            if ((st = new_value(p, JSON_BOOL, at, &idx)) != ELM_OK)
                return st;
            p->values[idx].boolean = 1;
            p->pos += 4;
        } else if (at + 5 <= p->len && memcmp(p->text + at, "false", 5) == 0) {
            if ((st = new_value(p, JSON_BOOL, at, &idx)) != ELM_OK)
                return st;
            p->pos += 5;
        } else if (at + 4 <= p->len && memcmp(p->text + at, "null", 4) == 0) {
            if ((st = new_value(p, JSON_NULL, at, &idx)) != ELM_OK)
                return st;
            p->pos += 4;
        } else {
            char d[32];
            describe(p, at, d, sizeof d);
            const char *hint = "";
            if (c == ']' || c == '}')
                hint = " (trailing commas are not allowed)";
            else if (c == '/')
                hint = " (comments are not allowed in JSON)";
            else if (c == '\'')
                hint = " (strings take double quotes)";
            return fail(p, ELM_ERR_PARSE, at, "expected a JSON value, found %s%s", d, hint);
        }
        if (have_key) {
            p->values[idx].key = key;
            p->values[idx].key_len = key_len;
            p->values[idx].key_offset = key_offset;
            have_key = 0;
        }
        if (container) {
            p->pos++;
            if ((st = push(p, idx)) != ELM_OK)
                return st;
            skip_ws(p);
            char close = c == '{' ? '}' : ']';
            if (p->pos < p->len && p->text[p->pos] == close) {
                p->pos++;
                p->depth--;
            } else {
                if (c == '{') {
                    if ((st = parse_key(p, &key, &key_len, &key_offset)) != ELM_OK)
                        return st;
                    have_key = 1;
                }
                continue;       /* parse the first element */
            }
        }
        /* A value is complete: continue or close the open containers. */
        for (;;) {
            if (!p->depth) {
                skip_ws(p);
                if (p->pos < p->len) {
                    char d[32];
                    describe(p, p->pos, d, sizeof d);
                    return fail(p, ELM_ERR_PARSE, p->pos, "trailing characters after the JSON value: %s", d);
                }
                return ELM_OK;
            }
            size_t top = p->stack[p->depth - 1].node;
            int is_obj = p->values[top].type == JSON_OBJECT;
            skip_ws(p);
            char d = p->pos < p->len ? p->text[p->pos] : '\0';
            if (p->pos < p->len && d == ',') {
                p->pos++;
                if (is_obj) {
                    if ((st = parse_key(p, &key, &key_len, &key_offset)) != ELM_OK)
                        return st;
                    have_key = 1;
                }
                break;          /* parse the next element */
            }
            if (p->pos < p->len && d == (is_obj ? '}' : ']')) {
                p->pos++;
                p->depth--;
                if (is_obj && (st = check_duplicates(p, top)) != ELM_OK)
                    return st;
                continue;
            }
            char what[32];
            describe(p, p->pos, what, sizeof what);
            if (is_obj)
                return fail(p, ELM_ERR_PARSE, p->pos, "expected ',' or '}' after an object member, found %s",
                            what);
            return fail(p, ELM_ERR_PARSE, p->pos, "expected ',' or ']' after an array element, found %s", what);
        }
    }
}

elm_status elm_json_parse(const char *text, size_t len, uint32_t max_depth, size_t max_values,
                      json_doc *out_doc, size_t *out_err_offset, elm_error *err)
{
    parser p;
    memset(&p, 0, sizeof p);
    p.text = text;
    p.len = len;
    p.max_depth = max_depth;
    p.max_values = max_values;
    p.err = err;
    elm_error_clear(err);
    if (out_doc)
        memset(out_doc, 0, sizeof *out_doc);
    if (out_err_offset)
        *out_err_offset = 0;
    if (!out_doc || (!text && len))
        return ELM_ERR_INVALID_ARGUMENT;

    elm_status st;
    const char *nul = len ? memchr(text, '\0', len) : NULL;
    if (nul) {
        st = fail(&p, ELM_ERR_PARSE, (size_t)(nul - text), "NUL byte in the text");
        goto out;
    }
    if (len >= 3 && memcmp(text, "\xEF\xBB\xBF", 3) == 0)
        p.pos = 3;
    p.arena = malloc(len + 1);
    if (!p.arena) {
        st = fail(&p, ELM_ERR_OUT_OF_MEMORY, 0, "out of memory");
        goto out;
    }
    st = run(&p);
    if (st == ELM_OK) {
        for (size_t i = 0; i < p.count; i++) {
            p.values[i].child = p.links[i].first == NONE ? NULL : &p.values[p.links[i].first];
            p.values[i].next = p.links[i].next == NONE ? NULL : &p.values[p.links[i].next];
        }
        out_doc->values = p.values;
        out_doc->strings = p.arena;
        out_doc->root = &p.values[0];
        p.values = NULL;
        p.arena = NULL;
    }
out:
    if (st != ELM_OK && out_err_offset)
        *out_err_offset = p.err_offset;
    free(p.values);
    free(p.links);
    free(p.arena);
    free(p.stack);
    free(p.scratch);
    return st;
}

void elm_json_free(json_doc *doc)
{
    if (!doc)
        return;
    free(doc->values);
    free(doc->strings);
    memset(doc, 0, sizeof *doc);
}

const json_value *elm_json_get(const json_value *obj, const char *key)
{
    if (!obj || obj->type != JSON_OBJECT || !key)
        return NULL;
    size_t n = strlen(key);
    for (const json_value *c = obj->child; c; c = c->next)
        if (c->key_len == n && memcmp(c->key, key, n) == 0)
            return c;
    return NULL;
}

size_t elm_json_array_len(const json_value *arr)
{
    return arr && arr->type == JSON_ARRAY ? arr->count : 0;
}

const json_value *elm_json_array_at(const json_value *arr, size_t i)
{
    if (!arr || arr->type != JSON_ARRAY || i >= arr->count)
        return NULL;
    const json_value *c = arr->child;
    while (i-- && c)
        c = c->next;
    return c;
}

int elm_json_is_null(const json_value *v) { return v && v->type == JSON_NULL; }
int elm_json_is_bool(const json_value *v) { return v && v->type == JSON_BOOL; }
int elm_json_is_number(const json_value *v) { return v && v->type == JSON_NUMBER; }
int elm_json_is_string(const json_value *v) { return v && v->type == JSON_STRING; }
int elm_json_is_array(const json_value *v) { return v && v->type == JSON_ARRAY; }
int elm_json_is_object(const json_value *v) { return v && v->type == JSON_OBJECT; }

double elm_json_number(const json_value *v)
{
    return elm_json_is_number(v) ? v->number : 0.0;
}

const char *elm_json_string(const json_value *v)
{
    return elm_json_is_string(v) ? v->str : NULL;
}

const char *elm_json_type_name(const json_value *v)
{
    if (!v)
        return "nothing";
    switch (v->type) {
    case JSON_NULL: return "null";
    case JSON_BOOL: return "boolean";
    case JSON_NUMBER: return "number";
    case JSON_STRING: return "string";
    case JSON_ARRAY: return "array";
    case JSON_OBJECT: return "object";
    default: return "nothing";
    }
}
