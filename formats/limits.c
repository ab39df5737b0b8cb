/* limits.c - resource limits for untrusted input, and two JSON text scans
 * that must run before any parser sees the bytes. */
#include "formats.h"

void elm_limits_resolve(elm_limits *l)
{
    if (!l->max_file_bytes) l->max_file_bytes = (uint64_t)1 << 30;
    if (!l->max_json_depth) l->max_json_depth = 64;
    if (!l->max_vertices) l->max_vertices = (uint64_t)64 << 20;
    if (!l->max_indices) l->max_indices = (uint64_t)256 << 20;
    if (!l->max_texture_dim) l->max_texture_dim = 16384;
    if (!l->max_texture_bytes) l->max_texture_bytes = (uint64_t)2 << 30;
    if (!l->max_memory_bytes) l->max_memory_bytes = (uint64_t)4 << 30;
    if (!l->max_instances) l->max_instances = (uint64_t)1 << 20;
}

uint32_t elm_json_depth(const char *text, size_t len, uint32_t max_depth)
{
    uint32_t depth = 0, deepest = 0;
    int in_string = 0;
    for (size_t i = 0; i < len; i++) {
        char c = text[i];
        if (in_string) {
            if (c == '\\')
                i++;            /* skip the escaped character */
            else if (c == '"')
                in_string = 0;
            continue;
        }
        if (c == '"') {
            in_string = 1;
        } else if (c == '[' || c == '{') {
            if (++depth > deepest) {
                deepest = depth;
                if (deepest > max_depth)
                    return max_depth + 1;
            }
        } else if (c == ']' || c == '}') {
            if (depth)
                depth--;
        }
    }
    return deepest;
}

void elm_text_position(const char *text, size_t len, size_t offset, int *out_line, int *out_col)
{
    int line = 1, col = 1;
    if (offset > len)
        offset = len;
    for (size_t i = 0; i < offset; i++) {
        if (text[i] == '\n') {
            line++;
            col = 1;
        } else if (((unsigned char)text[i] & 0xC0) != 0x80) {
            col++;              /* count UTF-8 characters, not bytes */
        }
    }
    *out_line = line;
    *out_col = col;
}
