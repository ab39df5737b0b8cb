/* test_json.c - the strict JSON parser of formats/ (json.h). */
#include <stdint.h>

#include "../../formats/formats.h"
#include "../../formats/json.h"
#include "check.h"

static elm_status parse_n(const char *text, size_t len, uint32_t depth, json_doc *doc, size_t *off, elm_error *msg)
{
    return elm_json_parse(text, len, depth, 0, doc, off, msg);
}

static elm_status parse(const char *text, json_doc *doc, size_t *off, elm_error *msg)
{
    return parse_n(text, strlen(text), 64, doc, off, msg);
}

/* Expects a failure with status st at byte offset want_off whose message
 * contains part. */
static void bad_n(int line, const char *text, size_t len, elm_status st, size_t want_off, const char *part)
{
    json_doc doc;
    size_t off = 12345;
    elm_error msg = { 0 };
    elm_status got = parse_n(text, len, 64, &doc, &off, &msg);
    CHECK_MSG(got == st, "line %d: status %d (%s), want %d; msg \"%s\"", line, got, elm_status_string(got), st,
              msg.message);
    CHECK_MSG(off == want_off, "line %d: offset %zu, want %zu (msg \"%s\")", line, off, want_off, msg.message);
    CHECK_MSG(strstr(msg.message, part) != NULL, "line %d: message \"%s\" lacks \"%s\"", line, msg.message, part);
    CHECK(doc.root == NULL && doc.values == NULL && doc.strings == NULL);
    elm_json_free(&doc);
}
#define BAD(text, st, off, part) bad_n(__LINE__, text, strlen(text), st, off, part)

static void test_values(void)
{
    json_doc doc;
    size_t off;
    elm_error msg = { 0 };
    const char *t = "{\"a\": [1, -2.5e3, 0, -0, 1E+2, 0.125e-1], \"b\": {\"c\": true, \"d\": false, \"e\": null},"
                    " \"s\": \"x\\\"\\\\\\/\\b\\f\\n\\r\\t\\u00e9\\u20AC\\uD83D\\uDE00\", \"\": 1}";
    CHECK(parse(t, &doc, &off, &msg) == ELM_OK);
    const json_value *r = doc.root;
    CHECK(elm_json_is_object(r) && r->count == 4 && r->offset == 0);
    const json_value *a = elm_json_get(r, "a");
    CHECK(elm_json_is_array(a) && elm_json_array_len(a) == 6);
    CHECK(a->key_offset == 1 && a->offset == 6);
    CHECK(elm_json_number(elm_json_array_at(a, 0)) == 1);
    CHECK(elm_json_number(elm_json_array_at(a, 1)) == -2500);
    CHECK(elm_json_number(elm_json_array_at(a, 2)) == 0);
    CHECK(elm_json_number(elm_json_array_at(a, 3)) == 0 && signbit(elm_json_number(elm_json_array_at(a, 3))));
    CHECK(elm_json_number(elm_json_array_at(a, 4)) == 100);
    CHECK(elm_json_number(elm_json_array_at(a, 5)) == 0.0125);
    CHECK(elm_json_array_at(a, 6) == NULL);
    CHECK(elm_json_array_at(a, 1)->offset == 10);
    const json_value *b = elm_json_get(r, "b");
    CHECK(elm_json_is_object(b) && elm_json_array_len(b) == 0);
    CHECK(elm_json_is_bool(elm_json_get(b, "c")) && elm_json_get(b, "c")->boolean == 1);
    CHECK(elm_json_is_bool(elm_json_get(b, "d")) && elm_json_get(b, "d")->boolean == 0);
    CHECK(elm_json_is_null(elm_json_get(b, "e")));
    CHECK(elm_json_get(b, "f") == NULL && elm_json_get(a, "c") == NULL && elm_json_get(NULL, "c") == NULL);
    const json_value *s = elm_json_get(r, "s");
    const char want[] = "x\"\\/\b\f\n\r\t\xc3\xa9\xe2\x82\xac\xf0\x9f\x98\x80";
    CHECK(elm_json_is_string(s) && s->str_len == sizeof want - 1 && memcmp(elm_json_string(s), want, sizeof want) == 0);
    CHECK(elm_json_number(elm_json_get(r, "")) == 1);
    CHECK(elm_json_string(a) == NULL && elm_json_number(s) == 0);
    CHECK(strcmp(elm_json_type_name(s), "string") == 0 && strcmp(elm_json_type_name(NULL), "nothing") == 0);
    /* iteration by child/next */
    double sum = 0;
    size_t n = 0;
    for (const json_value *e = a->child; e; e = e->next, n++)
        sum += e->number;
    CHECK(n == 6 && fabs(sum - (1 - 2500 + 0 + 0 + 100 + 0.0125)) < 1e-9);
    elm_json_free(&doc);
    elm_json_free(&doc);          /* twice is fine */

    /* top-level scalars, whitespace, BOM */
    CHECK(parse(" \t\r\n 42 \n", &doc, &off, &msg) == ELM_OK && elm_json_number(doc.root) == 42);
    elm_json_free(&doc);
    CHECK(parse("\xEF\xBB\xBF\"bom\"", &doc, &off, &msg) == ELM_OK && strcmp(elm_json_string(doc.root), "bom") == 0);
    elm_json_free(&doc);
    CHECK(parse("[]", &doc, &off, &msg) == ELM_OK && elm_json_array_len(doc.root) == 0 && !doc.root->child);
    elm_json_free(&doc);
    /* \u0000 is legal JSON: kept, with its length */
    CHECK(parse("\"a\\u0000b\"", &doc, &off, &msg) == ELM_OK && doc.root->str_len == 3 &&
          memcmp(doc.root->str, "a\0b", 4) == 0);
    elm_json_free(&doc);
    /* raw multi-byte UTF-8 passes through */
    CHECK(parse("[\"\xc3\xa9\xe2\x82\xac\xf0\x9f\x98\x80\"]", &doc, &off, &msg) == ELM_OK &&
          strcmp(elm_json_string(doc.root->child), "\xc3\xa9\xe2\x82\xac\xf0\x9f\x98\x80") == 0);
    elm_json_free(&doc);
    /* numbers: tiny values underflow quietly, big ones do not overflow */
    CHECK(parse("[1e-400, 1.7976931348623157e308, -1e308]", &doc, &off, &msg) == ELM_OK &&
          elm_json_number(doc.root->child) == 0 && isfinite(elm_json_number(elm_json_array_at(doc.root, 1))));
    elm_json_free(&doc);
    /* a long number (heap copy path) */
    {
        char big[400];
        memset(big, '1', sizeof big);
        big[0] = '0';
        big[1] = '.';
        big[sizeof big - 1] = '\0';
        CHECK(parse(big, &doc, &off, &msg) == ELM_OK && fabs(elm_json_number(doc.root) - 0.111111111111) < 1e-9);
        elm_json_free(&doc);
    }
}

static void test_errors(void)
{
    BAD("", ELM_ERR_PARSE, 0, "empty");
    BAD("  \n ", ELM_ERR_PARSE, 4, "empty");
    BAD("{\"a\": 1 \"b\": 2}", ELM_ERR_PARSE, 8, "expected ',' or '}'");
    BAD("[1 2]", ELM_ERR_PARSE, 3, "expected ',' or ']'");
    BAD("[1,]", ELM_ERR_PARSE, 3, "trailing commas");
    BAD("{\"a\":1,}", ELM_ERR_PARSE, 7, "trailing commas");
    BAD("{\"a\" 1}", ELM_ERR_PARSE, 5, "expected ':'");
    BAD("{a: 1}", ELM_ERR_PARSE, 1, "expected a string key");
    BAD("{\"a\": 1, \"b\": 2, \"a\": 3}", ELM_ERR_PARSE, 17, "duplicate key \"a\"");
    BAD("{\"x\": {\"k\": 1, \"k\": 2}}", ELM_ERR_PARSE, 15, "duplicate key \"k\"");
    BAD("{} x", ELM_ERR_PARSE, 3, "trailing characters");
    BAD("[] []", ELM_ERR_PARSE, 3, "trailing characters");
    BAD("[1] // c", ELM_ERR_PARSE, 4, "trailing");
    BAD("[/* c */ 1]", ELM_ERR_PARSE, 1, "comments");
    BAD("['a']", ELM_ERR_PARSE, 1, "double quotes");
    BAD("[01]", ELM_ERR_PARSE, 1, "leading zeros");
    BAD("[-01]", ELM_ERR_PARSE, 1, "leading zeros");
    BAD("[+1]", ELM_ERR_PARSE, 1, "expected a JSON value, found '+'");
    BAD("[.5]", ELM_ERR_PARSE, 1, "found '.'");
    BAD("[1.]", ELM_ERR_PARSE, 1, "digit must follow '.'");
    BAD("[1e]", ELM_ERR_PARSE, 1, "exponent");
    BAD("[1e+]", ELM_ERR_PARSE, 1, "exponent");
    BAD("[-]", ELM_ERR_PARSE, 1, "digit must follow '-'");
    BAD("[0x10]", ELM_ERR_PARSE, 2, "expected ',' or ']'");
    BAD("[NaN]", ELM_ERR_PARSE, 1, "found 'N'");
    BAD("[Infinity]", ELM_ERR_PARSE, 1, "found 'I'");
    BAD("[1e999]", ELM_ERR_PARSE, 1, "number 1e999 is out of range");
    BAD("[-1e999]", ELM_ERR_PARSE, 1, "out of range");
    BAD("[tru]", ELM_ERR_PARSE, 1, "expected a JSON value");
    BAD("[truex]", ELM_ERR_PARSE, 5, "expected ',' or ']'");
    BAD("[nul", ELM_ERR_PARSE, 1, "expected a JSON value");
    BAD("[1", ELM_ERR_PARSE, 2, "found end of input");
    BAD("{\"a\":", ELM_ERR_PARSE, 5, "found end of input");
    BAD("\"abc", ELM_ERR_PARSE, 0, "unterminated string");
    BAD("\"abc\\", ELM_ERR_PARSE, 0, "unterminated string");
    BAD("[\"a\tb\"]", ELM_ERR_PARSE, 3, "control character 0x09");
    BAD("[\"a\nb\"]", ELM_ERR_PARSE, 3, "control character 0x0a");
    BAD("[\"\\x\"]", ELM_ERR_PARSE, 2, "invalid escape");
    BAD("[\"\\u12G4\"]", ELM_ERR_PARSE, 2, "invalid \\u escape");
    BAD("[\"\\u12\"]", ELM_ERR_PARSE, 2, "invalid \\u escape");
    BAD("[\"ab\\uD800\"]", ELM_ERR_PARSE, 4, "high surrogate");
    BAD("[\"\\uD800\\u0041\"]", ELM_ERR_PARSE, 2, "high surrogate");
    BAD("[\"\\uD800\\uD800\"]", ELM_ERR_PARSE, 2, "high surrogate");
    BAD("[\"\\uDC00\"]", ELM_ERR_PARSE, 2, "lone low surrogate");
    BAD("[\"a\xC3\x28\"]", ELM_ERR_PARSE, 3, "invalid UTF-8");
    BAD("[\"\xC0\xAF\"]", ELM_ERR_PARSE, 2, "invalid UTF-8");          /* overlong '/' */
    BAD("[\"\xE0\x80\xAF\"]", ELM_ERR_PARSE, 2, "invalid UTF-8");      /* overlong */
    BAD("[\"\xED\xA0\x80\"]", ELM_ERR_PARSE, 2, "invalid UTF-8");      /* encoded surrogate */
    BAD("[\"\xF4\x90\x80\x80\"]", ELM_ERR_PARSE, 2, "invalid UTF-8");  /* > U+10FFFF */
    BAD("[\"\xF0\x9F\x98\"]", ELM_ERR_PARSE, 2, "invalid UTF-8");      /* truncated */
    BAD("[\"\x80\"]", ELM_ERR_PARSE, 2, "invalid UTF-8");              /* lone continuation */
    BAD("[\xff]", ELM_ERR_PARSE, 1, "found byte 0xff");
    BAD("\xEF\xBB\xBF", ELM_ERR_PARSE, 3, "empty");
    bad_n(__LINE__, "[1, \0 2]", 8, ELM_ERR_PARSE, 4, "NUL byte");
    bad_n(__LINE__, "[\"a\0\"]", 6, ELM_ERR_PARSE, 3, "NUL byte");
}

static void test_limits(void)
{
    json_doc doc;
    size_t off;
    elm_error msg = { 0 };
    /* depth 64 is fine, 65 is not: reported at the 65th bracket */
    char t[20000 * 2 + 1];
    for (int d = 63; d <= 65; d++) {
        memset(t, '[', (size_t)d);
        memset(t + d, ']', (size_t)d);
        t[2 * d] = '\0';
        elm_status st = parse(t, &doc, &off, &msg);
        if (d <= 64)
            CHECK(st == ELM_OK);
        else
            CHECK(st == ELM_ERR_LIMIT && off == 64 && strstr(msg.message, "nesting deeper than 64") != NULL);
        elm_json_free(&doc);
    }
    /* 20000 deep: no recursion, so no stack overflow even when allowed */
    memset(t, '[', 20000);
    memset(t + 20000, ']', 20000);
    t[40000] = '\0';
    CHECK(parse(t, &doc, &off, &msg) == ELM_ERR_LIMIT && off == 64);
    elm_json_free(&doc);
    CHECK(parse_n(t, 40000, 100000, &doc, &off, &msg) == ELM_OK);
    {
        const json_value *v = doc.root;
        int depth = 0;
        while (v && v->child) {
            v = v->child;
            depth++;
        }
        CHECK(depth == 19999 && v->count == 0);
    }
    elm_json_free(&doc);
    /* unbalanced deep input */
    CHECK(parse_n(t, 20000, 100000, &doc, &off, &msg) == ELM_ERR_PARSE && off == 20000);
    elm_json_free(&doc);
    /* max_values */
    CHECK(elm_json_parse("[1,2,3]", 7, 64, 4, &doc, &off, &msg) == ELM_OK);
    elm_json_free(&doc);
    CHECK(elm_json_parse("[1,2,3,4]", 9, 64, 4, &doc, &off, &msg) == ELM_ERR_LIMIT && off == 7);
    elm_json_free(&doc);
    /* depth 0: scalars only */
    CHECK(parse_n("1", 1, 0, &doc, &off, &msg) == ELM_OK);
    elm_json_free(&doc);
    CHECK(parse_n("[]", 2, 0, &doc, &off, &msg) == ELM_ERR_LIMIT);
    elm_json_free(&doc);
    /* a big object: duplicate found by sorting, reported at its first repeat */
    {
        size_t cap = 20000 * 16;
        char *big = malloc(cap);
        size_t n = 0;
        big[n++] = '{';
        for (int i = 0; i < 20000; i++)
            n += (size_t)snprintf(big + n, cap - n, "%s\"k%d\":%d", i ? "," : "", i, i);
        big[n++] = '}';
        CHECK(parse_n(big, n, 64, &doc, &off, &msg) == ELM_OK && doc.root->count == 20000);
        CHECK(elm_json_number(elm_json_get(doc.root, "k19999")) == 19999);
        elm_json_free(&doc);
        size_t at = n - 1;
        n = at + (size_t)snprintf(big + at, cap - at, ",\"k5\":0,\"k7\":1}");
        CHECK(parse_n(big, n, 64, &doc, &off, &msg) == ELM_ERR_PARSE && off == at + 1 &&
              strstr(msg.message, "\"k5\"") != NULL);
        elm_json_free(&doc);
        free(big);
    }
    /* bad arguments; err may be NULL */
    CHECK(elm_json_parse(NULL, 3, 64, 0, &doc, &off, &msg) == ELM_ERR_INVALID_ARGUMENT);
    CHECK(elm_json_parse("[", 1, 64, 0, &doc, &off, NULL) == ELM_ERR_PARSE);
    elm_error_clear(&msg);
    CHECK(elm_json_parse("[", 1, 64, 0, &doc, &off, &msg) == ELM_ERR_PARSE && msg.status == ELM_ERR_PARSE && msg.message[0]);
    CHECK(elm_json_parse("[", 1, 64, 0, &doc, NULL, &msg) == ELM_ERR_PARSE && strlen(msg.message) > 4);
    elm_json_free(NULL);
}

/* The text positions the lights file reports are elm_text_position's. */
static void test_positions(void)
{
    json_doc doc;
    size_t off;
    elm_error msg = { 0 };
    const char *t = "{\n  \"a\": 1,\n    \"b\" 2\n}";
    CHECK(parse(t, &doc, &off, &msg) == ELM_ERR_PARSE);
    int line, col;
    elm_text_position(t, strlen(t), off, &line, &col);
    CHECK_MSG(line == 3 && col == 9, "%d:%d", line, col);
}

int main(void)
{
    (void)check_scenes_dir;
    test_values();
    test_errors();
    test_limits();
    test_positions();
    return check_summary("test_json");
}
