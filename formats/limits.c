/* limits.c - resource limits for untrusted input, two JSON text scans
 * that must run before any parser sees the bytes, and internal.h's
 * helper. */
#include <stdarg.h>
#include <stdio.h>

#include "internal.h"

elm_limits elm_limits_or_defaults(const elm_limits *limits)
{
    elm_limits l = { 0 };
    if (limits)
        l = *limits;
    elm_limits_resolve(&l);
    return l;
}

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

static uint64_t sat_add(uint64_t a, uint64_t b)
{
    return a > UINT64_MAX - b ? UINT64_MAX : a + b;
}

static uint64_t sat_mul(uint64_t a, uint64_t b)
{
    return b && a > UINT64_MAX / b ? UINT64_MAX : a * b;
}

uint64_t elm_scene_geometry_bytes(const elm_scene *s)
{
    uint64_t bytes = 0;
    for (uint32_t m = 0; m < s->mesh_count; m++)
        for (uint32_t p = 0; p < s->meshes[m].primitive_count; p++) {
            const elm_primitive *pr = &s->meshes[m].primitives[p];
            uint64_t per = (pr->positions ? 12 : 0) + (pr->normals ? 12 : 0) + (pr->texcoords[0] ? 8 : 0) +
                           (pr->texcoords[1] ? 8 : 0) + (pr->colors ? 16 : 0) + (pr->tangents ? 16 : 0);
            bytes = sat_add(bytes, sat_add(sat_mul(pr->vertex_count, per), sat_mul(pr->index_count, 4)));
        }
    return bytes;
}

uint64_t elm_memory_scene(const elm_scene *s, int for_apply)
{
    uint64_t need = sat_mul(elm_scene_geometry_bytes(s), for_apply ? ELM_MEM_GEOMETRY_APPLY : ELM_MEM_GEOMETRY_BAKE);
    need = sat_add(need, sat_mul(elm_scene_triangle_count(s), ELM_MEM_TRIANGLE));
    for (uint32_t i = 0; i < s->image_count; i++)
        if (s->images[i].pixels)
            need = sat_add(need, sat_mul((uint64_t)s->images[i].width * s->images[i].height, ELM_MEM_TEXEL));
    return sat_add(need, sat_mul(s->instance_count, ELM_MEM_INSTANCE));
}

uint64_t elm_memory_bake_map(uint32_t res, unsigned faces, unsigned layers)
{
    uint64_t texels = (uint64_t)res * res;
    uint64_t tile = res < 2048u ? res : 2048u;      /* core/bake.c's TILE_MAX */
    uint64_t per_face = ELM_MEM_MAP_FACE - 12, targets = ELM_MEM_MAP_TARGETS;
    if (layers & ELM_MEM_INCIDENT)
        per_face += 12;
    if (layers & ELM_MEM_VIEW) {
        per_face += ELM_MEM_VIEW_FACE;
        targets += ELM_MEM_VIEW_TARGETS;
    }
    if (layers & ELM_MEM_REFLECTION) {
        per_face += 12;
        targets += 16;
    }
    if (layers & ELM_MEM_SHARED)
        per_face += ELM_MEM_SHARED_FACE;
    return sat_add(sat_mul(texels, per_face * faces), sat_mul(tile * tile, targets));
}

uint64_t elm_memory_environment(uint32_t size)
{
    return sat_mul((uint64_t)size * size * 6u, ELM_MEM_ENV_TEXEL);
}

uint64_t elm_memory_apply_map(uint32_t width, uint32_t height)
{
    return sat_mul((uint64_t)width * height, ELM_MEM_APPLY_TEXEL);
}

uint64_t elm_memory_apply_image(uint32_t width, uint32_t height, unsigned masks)
{
    return sat_mul((uint64_t)width * height, ELM_MEM_APPLY_PIXEL + (uint64_t)masks);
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
