/* gltf_meshopt.c - EXT_meshopt_compression: the bufferView extension's
 * checks (at document time, before any byte is read) and the decoding of
 * compressed bufferViews with Debian's libmeshoptimizer (after the buffers
 * are loaded). A decoded bufferView holds exactly the bytes an uncompressed
 * one would: the accessors read it through the same range checks. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <meshoptimizer.h>

#include "gltf_internal.h"

#define TRY(x) do { elm_status st_ = (x); if (st_ != ELM_OK) return st_; } while (0)

static int pick(const char *s, size_t n, const char *const *names)
{
    for (int i = 0; names[i]; i++)
        if (strlen(names[i]) == n && memcmp(s, names[i], n) == 0)
            return i;
    return -1;
}

elm_status elm_gltf_meshopt_view(gltf_ctx *c, const json_value *ext, const char *elem, gltf_view *v)
{
    static const char *const modes[] = { "ATTRIBUTES", "TRIANGLES", "INDICES", NULL };
    static const char *const filters[] = { "NONE", "OCTAHEDRAL", "QUATERNION", "EXPONENTIAL", NULL };
    char e[96], q[256];
    snprintf(e, sizeof e, "%s.extensions.EXT_meshopt_compression", elem);
    int64_t buf;
    uint64_t stride, end;
    const char *s = NULL;
    size_t sl = 0;
    TRY(elm_gltf_index(c, ext, "buffer", e,
                       (gltf_index_rule){ .required = 1, .count = c->buffer_count, .what = "buffers" }, &buf));
    TRY(elm_gltf_uint(c, ext, "byteOffset", e, (gltf_uint_rule){ 0 }, &v->mo_offset, NULL));
    TRY(elm_gltf_uint(c, ext, "byteLength", e, (gltf_uint_rule){ .required = 1, .min = 1 }, &v->mo_length, NULL));
    TRY(elm_gltf_uint(c, ext, "byteStride", e, (gltf_uint_rule){ .required = 1, .min = 1, .max = 256 }, &stride, NULL));
    TRY(elm_gltf_uint(c, ext, "count", e, (gltf_uint_rule){ .required = 1, .min = 1 }, &v->mo_count, NULL));
    TRY(elm_gltf_str(c, ext, "mode", e, 1, &s, &sl));
    int mode = pick(s, sl, modes);
    if (mode < 0)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: mode '%s' is not ATTRIBUTES, TRIANGLES or INDICES",
                         e, elm_gltf_quote(s, sl, q, sizeof q));
    int filter = 0;
    s = NULL;
    TRY(elm_gltf_str(c, ext, "filter", e, 0, &s, &sl));
    if (s && (filter = pick(s, sl, filters)) < 0)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: filter '%s' is not NONE, OCTAHEDRAL, QUATERNION or EXPONENTIAL",
                         e, elm_gltf_quote(s, sl, q, sizeof q));
    v->mo_mode = mode + 1;
    v->mo_filter = filter;
    v->mo_buffer = (uint32_t)buf;
    v->mo_stride = (uint32_t)stride;

    /* the extension's rules (the meshopt decoders assert them) */
    if (v->mo_mode == GLTF_MO_ATTRIBUTES && stride % 4)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: byteStride %llu of ATTRIBUTES must be a multiple of 4",
                         e, (unsigned long long)stride);
    if (v->mo_mode != GLTF_MO_ATTRIBUTES && stride != 2 && stride != 4)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: byteStride %llu of %s must be 2 or 4",
                         e, (unsigned long long)stride, modes[mode]);
    if (v->mo_mode == GLTF_MO_TRIANGLES && v->mo_count % 3)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: count %llu of TRIANGLES is not a multiple of 3",
                         e, (unsigned long long)v->mo_count);
    if (filter && v->mo_mode != GLTF_MO_ATTRIBUTES)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: filter %s needs mode ATTRIBUTES (not %s)",
                         e, filters[filter], modes[mode]);
    if ((filter == GLTF_MO_OCTAHEDRAL && stride != 4 && stride != 8) ||
        (filter == GLTF_MO_QUATERNION && stride != 8))
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: byteStride %llu does not suit filter %s (%s)",
                         e, (unsigned long long)stride, filters[filter],
                         filter == GLTF_MO_OCTAHEDRAL ? "4 or 8" : "8");
    if (v->stride && v->stride != stride)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: byteStride %llu differs from the bufferView's byteStride %u",
                         e, (unsigned long long)stride, v->stride);
    /* the decoded size is the bufferView's: count * byteStride = byteLength */
    if (__builtin_mul_overflow(v->mo_count, stride, &end) || end != v->length)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: count %llu * byteStride %llu is not the bufferView's byteLength %llu",
                         e, (unsigned long long)v->mo_count, (unsigned long long)stride,
                         (unsigned long long)v->length);
    const gltf_buffer *b = &c->buffers[v->mo_buffer];
    if (b->kind == GLTF_BUFFER_FALLBACK)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: buffers[%u] is a fallback buffer (it holds no compressed data)",
                         e, v->mo_buffer);
    if (__builtin_add_overflow(v->mo_offset, v->mo_length, &end) || end > b->byte_length)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: byteOffset %llu + byteLength %llu exceeds buffers[%u] (byteLength %llu)",
                         e, (unsigned long long)v->mo_offset, (unsigned long long)v->mo_length, v->mo_buffer,
                         (unsigned long long)b->byte_length);
    /* the decoded bytes join the memory budget before anything is read */
    if (c->mem_bytes > c->lim.max_memory_bytes || v->length > c->lim.max_memory_bytes - c->mem_bytes)
        return elm_gltf_fail(c, ELM_ERR_LIMIT, "%s: %llu decoded bytes would take the scene over the memory budget of %llu bytes",
                         e, (unsigned long long)v->length, (unsigned long long)c->lim.max_memory_bytes);
    c->mem_bytes += v->length;
    return ELM_OK;
}

static elm_status decode_view(gltf_ctx *c, uint32_t i)
{
    gltf_view *v = &c->views[i];
    const uint8_t *src = c->buffers[v->mo_buffer].data;
    if (!src)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "bufferViews[%u]: EXT_meshopt_compression: buffers[%u] is not loaded",
                         i, v->mo_buffer);
    src += v->mo_offset;
    v->decoded = malloc((size_t)v->length);
    if (!v->decoded)
        return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "bufferViews[%u]: out of memory for %llu decoded bytes",
                         i, (unsigned long long)v->length);
    size_t n = (size_t)v->mo_count, len = (size_t)v->mo_length, stride = v->mo_stride;
    int rc;
    if (v->mo_mode == GLTF_MO_ATTRIBUTES)
        rc = meshopt_decodeVertexBuffer(v->decoded, n, stride, src, len);
    else if (v->mo_mode == GLTF_MO_TRIANGLES)
        rc = meshopt_decodeIndexBuffer(v->decoded, n, stride, src, len);
    else
        rc = meshopt_decodeIndexSequence(v->decoded, n, stride, src, len);
    if (rc != 0) {
        free(v->decoded);
        v->decoded = NULL;
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "bufferViews[%u]: EXT_meshopt_compression: the %llu compressed bytes "
                         "do not decode as %llu %s of %u bytes (meshoptimizer error %d: corrupt or truncated data)",
                         i, (unsigned long long)v->mo_length, (unsigned long long)v->mo_count,
                         v->mo_mode == GLTF_MO_ATTRIBUTES ? "elements" : "indices", v->mo_stride, rc);
    }
    if (v->mo_filter == GLTF_MO_OCTAHEDRAL)
        meshopt_decodeFilterOct(v->decoded, n, stride);
    else if (v->mo_filter == GLTF_MO_QUATERNION)
        meshopt_decodeFilterQuat(v->decoded, n, stride);
    else if (v->mo_filter == GLTF_MO_EXPONENTIAL)
        meshopt_decodeFilterExp(v->decoded, n, stride);
    return ELM_OK;
}

elm_status elm_gltf_meshopt_decode(gltf_ctx *c)
{
    for (uint32_t i = 0; i < c->view_count; i++)
        if (c->views[i].mo_mode && !c->views[i].decoded)
            TRY(decode_view(c, i));
    return ELM_OK;
}
