/*
 * json.h - a small strict JSON (RFC 8259) parser, private to formats/.
 *
 * elm_json_parse builds a read-only tree in two malloc'ed blocks (a value array
 * and a string arena) owned by a json_doc. The parser never recurses: it
 * keeps an explicit stack bounded by max_depth. It refuses everything RFC
 * 8259 does not allow: leading zeros, "+1", ".5", "1.", hex, NaN/Infinity,
 * comments, trailing commas, control characters in strings, invalid UTF-8
 * (overlong forms, surrogates, > U+10FFFF), lone \u surrogates, NUL bytes
 * anywhere in the text, anything after the top-level value (whitespace
 * aside). It also refuses what a light file never means: duplicate keys in
 * one object and numbers that overflow a double (1e999). A UTF-8 byte order
 * mark at the very start is skipped.
 *
 * Every value records the byte offset where it starts (and, for object
 * members, where its key starts) so callers can report line:column with
 * elm_text_position.
 */
#ifndef ELM_JSON_H
#define ELM_JSON_H

#include <stddef.h>
#include <stdint.h>

#include "../core/elm.h"

typedef enum json_type {
    JSON_INVALID = 0,
    JSON_NULL = 1,
    JSON_BOOL = 2,
    JSON_NUMBER = 3,
    JSON_STRING = 4,
    JSON_ARRAY = 5,
    JSON_OBJECT = 6
} json_type;

typedef struct json_value json_value;

struct json_value {
    json_type type;
    int boolean;              /* JSON_BOOL: 0 or 1 */
    double number;            /* JSON_NUMBER: always finite */
    const char *str;          /* JSON_STRING: UTF-8, NUL-terminated (may hold
                                 an inner NUL from \u0000: compare str_len) */
    size_t str_len;
    const char *key;          /* member of an object: its key; else NULL */
    size_t key_len;
    size_t key_offset;        /* byte offset of the key's opening quote */
    size_t offset;            /* byte offset of the value's first byte */
    size_t count;             /* JSON_ARRAY / JSON_OBJECT: number of children */
    const json_value *child;  /* first child (NULL when empty) */
    const json_value *next;   /* next sibling in the parent (NULL: last) */
};

typedef struct json_doc {
    const json_value *root;   /* NULL after a failed parse */
    json_value *values;       /* owned */
    char *strings;            /* owned */
} json_doc;

/* Parses text[0..len). max_depth bounds the nesting of arrays/objects (a
 * top-level scalar is depth 0, "[]" is depth 1); max_values bounds the
 * number of values (0 = no bound). On success fills *out_doc (free with
 * elm_json_free). On failure *out_doc is empty, *out_err_offset is the byte
 * offset of the problem and err holds the problem without a position (e.g.
 * "expected ',' or '}' after an object member"). Returns ELM_ERR_PARSE for
 * bad text, ELM_ERR_LIMIT when max_depth or max_values is exceeded,
 * ELM_ERR_OUT_OF_MEMORY. */
elm_status elm_json_parse(const char *text, size_t len, uint32_t max_depth, size_t max_values,
                      json_doc *out_doc, size_t *out_err_offset, elm_error *err);

/* Frees what elm_json_parse allocated; an empty or zeroed doc is fine. */
void elm_json_free(json_doc *doc);

/* Member of an object by key (exact, byte-wise), or NULL (also when obj is
 * not an object). Linear in the object's size. */
const json_value *elm_json_get(const json_value *obj, const char *key);

/* Number of elements of an array (0 for anything else). */
size_t elm_json_array_len(const json_value *arr);

/* Element i of an array, or NULL. Linear in i: iterate child/next instead
 * when walking a whole array. */
const json_value *elm_json_array_at(const json_value *arr, size_t i);

/* Type queries; NULL is none of them. */
int elm_json_is_null(const json_value *v);
int elm_json_is_bool(const json_value *v);
int elm_json_is_number(const json_value *v);
int elm_json_is_string(const json_value *v);
int elm_json_is_array(const json_value *v);
int elm_json_is_object(const json_value *v);

/* The number (0 when v is not a number). */
double elm_json_number(const json_value *v);
/* The string (NULL when v is not a string). */
const char *elm_json_string(const json_value *v);

/* "null", "boolean", "number", "string", "array", "object" ("nothing" for
 * NULL): for messages such as "intensity must be a number, not a string". */
const char *elm_json_type_name(const json_value *v);

#endif
