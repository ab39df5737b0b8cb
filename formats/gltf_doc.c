/* gltf_doc.c - the glTF JSON document: the GLB container, the JSON parse,
 * typed property readers, and the checks of asset, extensions, buffers,
 * bufferViews, accessors and meshes. Nothing here reads buffer bytes. */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gltf_internal.h"

#define TRY(x) do { elm_status st_ = (x); if (st_ != ELM_OK) return st_; } while (0)

/* Bound on JSON values: a glTF document has a few per node/accessor; the
 * tree costs ~100 bytes per value. */
#define GLTF_MAX_JSON_VALUES ((size_t)1 << 23)
/* Largest integer a JSON number may give us (beyond, doubles skip values). */
#define GLTF_MAX_UINT 9007199254740992.0   /* 2^53 */
#define GLTF_MAX_UINT_BIG 9223372036854775808.0   /* 2^63: counts, offsets */

/* ------------------------------------------------------------ readers */

static const char *got(const json_value *v, char *buf, size_t size)
{
    char q[200];
    switch (v ? v->type : JSON_INVALID) {
    case JSON_NUMBER: snprintf(buf, size, "%.17g", v->number); break;
    case JSON_STRING: snprintf(buf, size, "the string '%s'", elm_gltf_quote(v->str, v->str_len, q, sizeof q)); break;
    case JSON_BOOL: snprintf(buf, size, "%s", v->boolean ? "true" : "false"); break;
    case JSON_NULL: snprintf(buf, size, "null"); break;
    case JSON_ARRAY: snprintf(buf, size, "an array"); break;
    case JSON_OBJECT: snprintf(buf, size, "an object"); break;
    default: snprintf(buf, size, "nothing"); break;
    }
    return buf;
}

/* "<elem>: <key>" or "<key>:" for top-level properties. */
#define WHERE(elem, key) (elem) ? (elem) : (key), (elem) ? ": " : "", (elem) ? (key) : ""

/* What container accepts: an object (array 0) or an array of at least
 * min_len elements (array 1). */
typedef struct container_rule {
    int required;               /* nonzero: absent is an error */
    int array;
    size_t min_len;
} container_rule;

/* *out NULL when absent and not required. */
static elm_status container(gltf_ctx *c, const json_value *obj, const char *key, const char *elem, container_rule rule,
                            const json_value **out)
{
    const int required = rule.required, array = rule.array;
    const size_t min_len = rule.min_len;
    const json_value *v = elm_json_get(obj, key);
    *out = NULL;
    char g[256];
    if (!v) {
        if (required)
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s%s%s is required", WHERE(elem, key));
        return ELM_OK;
    }
    if (array ? !elm_json_is_array(v) : !elm_json_is_object(v))
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s%s%s must be an %s (got %s)",
                         WHERE(elem, key), array ? "array" : "object", got(v, g, sizeof g));
    if (array && v->count < min_len)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s%s%s must have at least %zu element%s",
                         WHERE(elem, key), min_len, min_len == 1 ? "" : "s");
    *out = v;
    return ELM_OK;
}

elm_status elm_gltf_obj(gltf_ctx *c, const json_value *obj, const char *key, const char *elem,
                    int required, const json_value **out)
{
    return container(c, obj, key, elem, (container_rule){ .required = required }, out);
}

elm_status elm_gltf_arr(gltf_ctx *c, const json_value *obj, const char *key, const char *elem,
                    int required, size_t min_len, const json_value **out)
{
    return container(c, obj, key, elem, (container_rule){ .required = required, .array = 1, .min_len = min_len }, out);
}

static int as_uint(const json_value *v, double limit, uint64_t *out)
{
    if (!elm_json_is_number(v) || v->number != floor(v->number) || v->number < 0 || v->number > limit)
        return 0;
    *out = (uint64_t)v->number;
    return 1;
}

elm_status elm_gltf_uint(gltf_ctx *c, const json_value *obj, const char *key, const char *elem, gltf_uint_rule rule,
                         uint64_t *out, int *present)
{
    const int required = rule.required;
    const uint64_t min = rule.min, max = rule.max ? rule.max : UINT64_MAX, dflt = rule.dflt;
    const json_value *v = elm_json_get(obj, key);
    char g[256];
    if (present)
        *present = 0;
    if (!v) {
        if (required)
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s%s%s is required", WHERE(elem, key));
        *out = dflt;
        return ELM_OK;
    }
    uint64_t u;
    if (!as_uint(v, GLTF_MAX_UINT_BIG, &u)) {
        if (elm_json_is_number(v) && v->number == floor(v->number) && v->number > 0)
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s%s%s %s is too large",
                             WHERE(elem, key), got(v, g, sizeof g));
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s%s%s must be a non-negative integer (got %s)",
                         WHERE(elem, key), got(v, g, sizeof g));
    }
    if (u < min && max == UINT64_MAX)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s%s%s must be at least %llu (got %llu)",
                         WHERE(elem, key), (unsigned long long)min, (unsigned long long)u);
    if (u < min || u > max)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s%s%s %llu is out of range [%llu, %llu]",
                         WHERE(elem, key), (unsigned long long)u, (unsigned long long)min,
                         (unsigned long long)max);
    *out = u;
    if (present)
        *present = 1;
    return ELM_OK;
}

elm_status elm_gltf_index(gltf_ctx *c, const json_value *obj, const char *key, const char *elem, gltf_index_rule rule,
                          int64_t *out)
{
    const uint32_t n = rule.count;
    const char *what = rule.what;
    uint64_t u;
    int present;
    *out = -1;
    TRY(elm_gltf_uint(c, obj, key, elem, (gltf_uint_rule){ .required = rule.required }, &u, &present));
    if (!present)
        return ELM_OK;
    if (u >= n)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s%s%s %llu is out of range (%u %s)",
                         WHERE(elem, key), (unsigned long long)u, n, what);
    *out = (int64_t)u;
    return ELM_OK;
}

elm_status elm_gltf_index_value(gltf_ctx *c, const json_value *v, const char *elem, const char *key, size_t pos,
                                gltf_index_rule rule, uint32_t *out)
{
    const uint32_t n = rule.count;
    const char *what = rule.what;
    uint64_t u;
    char g[256];
    if (!as_uint(v, GLTF_MAX_UINT, &u))
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: %s[%zu] must be a non-negative integer (got %s)",
                         elem, key, pos, got(v, g, sizeof g));
    if (u >= n)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: %s[%zu] = %llu is out of range (%u %s)",
                         elem, key, pos, (unsigned long long)u, n, what);
    *out = (uint32_t)u;
    return ELM_OK;
}

elm_status elm_gltf_num(gltf_ctx *c, const json_value *obj, const char *key, const char *elem, gltf_num_rule rule,
                        double *out, int *present)
{
    static const double lo[] = { -INFINITY, 0, 0, -FLT_MAX }, hi[] = { INFINITY, 1, INFINITY, FLT_MAX };
    const double min = lo[rule.range], max = hi[rule.range], dflt = rule.dflt;
    const json_value *v = elm_json_get(obj, key);
    char g[256];
    if (present)
        *present = 0;
    if (!v) {
        *out = dflt;
        return ELM_OK;
    }
    if (!elm_json_is_number(v))
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s%s%s must be a number (got %s)",
                         WHERE(elem, key), got(v, g, sizeof g));
    if (!(v->number >= min && v->number <= max))
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s%s%s = %.17g is out of range [%g, %g]",
                         WHERE(elem, key), v->number, min, max);
    *out = v->number;
    if (present)
        *present = 1;
    return ELM_OK;
}

elm_status elm_gltf_nums(gltf_ctx *c, const json_value *obj, const char *key, const char *elem,
                     size_t n, double *out, int *present)
{
    const json_value *v = elm_json_get(obj, key);
    if (present)
        *present = 0;
    if (!v)
        return ELM_OK;
    if (!elm_json_is_array(v) || v->count != n)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s%s%s must be an array of %zu numbers",
                         WHERE(elem, key), n);
    size_t i = 0;
    for (const json_value *e = v->child; e; e = e->next, i++) {
        if (!elm_json_is_number(e))
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s%s%s must be an array of %zu numbers",
                             WHERE(elem, key), n);
        out[i] = e->number;
    }
    if (present)
        *present = 1;
    return ELM_OK;
}

elm_status elm_gltf_str(gltf_ctx *c, const json_value *obj, const char *key, const char *elem,
                    int required, const char **out, size_t *out_len)
{
    const json_value *v = elm_json_get(obj, key);
    char g[256];
    if (!v) {
        if (required)
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s%s%s is required", WHERE(elem, key));
        return ELM_OK;
    }
    if (!elm_json_is_string(v))
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s%s%s must be a string (got %s)",
                         WHERE(elem, key), got(v, g, sizeof g));
    *out = v->str;
    if (out_len)
        *out_len = v->str_len;
    return ELM_OK;
}

elm_status elm_gltf_bool(gltf_ctx *c, const json_value *obj, const char *key, const char *elem,
                     int dflt, int *out)
{
    const json_value *v = elm_json_get(obj, key);
    char g[256];
    if (!v) {
        *out = dflt;
        return ELM_OK;
    }
    if (!elm_json_is_bool(v))
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s%s%s must be a boolean (got %s)",
                         WHERE(elem, key), got(v, g, sizeof g));
    *out = v->boolean;
    return ELM_OK;
}

const json_value *elm_gltf_top(gltf_ctx *c, const char *key)
{
    return elm_json_get(c->top, key);
}

/* ------------------------------------------------------------ container */

static uint32_t le32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

elm_status elm_gltf_stream_head(const void *head, size_t n, int at_end, const elm_limits *limits, uint64_t *out_total,
                                elm_error *err)
{
    const uint8_t *b = head;
    elm_limits l = limits ? *limits : (elm_limits){ 0 };
    elm_limits_resolve(&l);
    *out_total = 0;
    if (n >= 4 && memcmp(b, "glTF", 4) == 0) {
        if (n < 12) {
            elm_errorf(err, ELM_ERR_PARSE, "GLB header: file too short (%zu bytes)", n);
            return ELM_ERR_PARSE;
        }
        uint32_t version = le32(b + 4), length = le32(b + 8);
        if (version != 2) {
            elm_errorf(err, ELM_ERR_UNSUPPORTED, "GLB header: version %u is not supported (glTF 2.0 GLB is version 2)", version);
            return ELM_ERR_UNSUPPORTED;
        }
        if (length < 20) {
            elm_errorf(err, ELM_ERR_PARSE, "GLB header: length %u is too short for a JSON chunk", length);
            return ELM_ERR_PARSE;
        }
        if (length > l.max_file_bytes) {
            elm_errorf(err, ELM_ERR_LIMIT, "GLB header: length %u is over the limit of %llu bytes", length,
                       (unsigned long long)l.max_file_bytes);
            return ELM_ERR_LIMIT;
        }
        *out_total = length;
        return ELM_OK;
    }
    /* JSON text: white space (and a UTF-8 byte order mark), then '{' */
    size_t i = n >= 3 && memcmp(b, "\xef\xbb\xbf", 3) == 0 ? 3 : 0;
    while (i < n && (b[i] == ' ' || b[i] == '\t' || b[i] == '\n' || b[i] == '\r'))
        i++;
    if (i < n && b[i] != '{') {
        elm_errorf(err, ELM_ERR_PARSE, "not glTF: neither a GLB (magic 'glTF') nor JSON (byte %zu is 0x%02x, not '{')", i, b[i]);
        return ELM_ERR_PARSE;
    }
    if (i == n && at_end) {
        elm_errorf(err, ELM_ERR_PARSE, "empty input (no glTF JSON or GLB)");
        return ELM_ERR_PARSE;
    }
    return ELM_OK;
}

/* Splits a GLB into its JSON and BIN chunks, checking every length before
 * tinygltf sees the bytes (it reads up to 8 bytes past a short BIN chunk). */
static elm_status split_glb(gltf_ctx *c)
{
    const uint8_t *f = c->file;
    uint64_t size = c->file_size;
    if (size < 12)
        return elm_gltf_fail(c, ELM_ERR_PARSE, "GLB header: file too short (%llu bytes)", (unsigned long long)size);
    uint32_t version = le32(f + 4), length = le32(f + 8);
    if (version != 2)
        return elm_gltf_fail(c, ELM_ERR_UNSUPPORTED, "GLB header: version %u is not supported (glTF 2.0 GLB is version 2)", version);
    if (length > size)
        return elm_gltf_fail(c, ELM_ERR_PARSE, "GLB header: length %u exceeds the file size %llu (truncated file?)",
                         length, (unsigned long long)size);
    if (length < size)
        elm_gltf_log(c, 1, "GLB header: length %u is less than the file size %llu; ignoring the trailing bytes",
                 length, (unsigned long long)size);
    if (length < 20)
        return elm_gltf_fail(c, ELM_ERR_PARSE, "GLB: no JSON chunk (length %u)", length);
    uint32_t jlen = le32(f + 12), jtype = le32(f + 16);
    if (jtype != 0x4E4F534Au)
        return elm_gltf_fail(c, ELM_ERR_PARSE, "GLB: the first chunk is not JSON (type 0x%08x)", jtype);
    if (jlen == 0 || (uint64_t)jlen > (uint64_t)length - 20)
        return elm_gltf_fail(c, ELM_ERR_PARSE, "GLB: JSON chunk length %u does not fit the file (length %u)", jlen, length);
    c->json = (const char *)f + 20;
    c->json_len = jlen;
    uint64_t off = 20 + (uint64_t)jlen;
    if (off < length) {
        if (jlen % 4)
            return elm_gltf_fail(c, ELM_ERR_PARSE, "GLB: JSON chunk length %u is not a multiple of 4", jlen);
        if (off + 8 > length)
            return elm_gltf_fail(c, ELM_ERR_PARSE, "GLB: truncated chunk header at byte %llu", (unsigned long long)off);
        uint32_t blen = le32(f + off), btype = le32(f + off + 4);
        if (btype != 0x004E4942u)
            return elm_gltf_fail(c, ELM_ERR_UNSUPPORTED, "GLB: second chunk has type 0x%08x, not BIN (not supported)", btype);
        if ((uint64_t)blen > (uint64_t)length - off - 8)
            return elm_gltf_fail(c, ELM_ERR_PARSE, "GLB: BIN chunk length %u exceeds the file (%llu bytes left)",
                             blen, (unsigned long long)((uint64_t)length - off - 8));
        if (blen < 4 || blen % 4)
            return elm_gltf_fail(c, ELM_ERR_PARSE, "GLB: BIN chunk length %u is not a positive multiple of 4", blen);
        c->bin = f + off + 8;
        c->bin_len = blen;
        /* tinygltf is handed exactly `length` bytes (see gltf.cpp) */
        c->file_size = length;
    } else {
        c->file_size = length;
    }
    return ELM_OK;
}

/* ------------------------------------------------------------ asset, extensions */

static int parse_version(const char *s, size_t n, unsigned long *major, unsigned long *minor)
{
    size_t i = 0;
    unsigned long a = 0, b = 0;
    size_t da = 0, db = 0;
    while (i < n && s[i] >= '0' && s[i] <= '9' && da < 9) { a = a * 10 + (unsigned long)(s[i] - '0'); i++; da++; }
    if (!da || i >= n || s[i] != '.')
        return 0;
    i++;
    while (i < n && s[i] >= '0' && s[i] <= '9' && db < 9) { b = b * 10 + (unsigned long)(s[i] - '0'); i++; db++; }
    if (!db || i != n)
        return 0;
    *major = a;
    *minor = b;
    return 1;
}

static elm_status check_asset(gltf_ctx *c)
{
    const json_value *asset;
    const char *ver = NULL, *minv = NULL;
    size_t vl = 0, ml = 0;
    char q[256];
    TRY(elm_gltf_obj(c, c->top, "asset", NULL, 1, &asset));
    TRY(elm_gltf_str(c, asset, "version", "asset", 1, &ver, &vl));
    TRY(elm_gltf_str(c, asset, "minVersion", "asset", 0, &minv, &ml));
    unsigned long major, minor;
    if (!parse_version(ver, vl, &major, &minor))
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "asset: version '%s' is not of the form MAJOR.MINOR",
                         elm_gltf_quote(ver, vl, q, sizeof q));
    if (major != 2)
        return elm_gltf_fail(c, ELM_ERR_UNSUPPORTED, "asset: version %s is not supported (elm reads glTF 2.0)",
                         elm_gltf_quote(ver, vl, q, sizeof q));
    if (minv) {
        unsigned long mj, mn;
        if (!parse_version(minv, ml, &mj, &mn))
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "asset: minVersion '%s' is not of the form MAJOR.MINOR",
                             elm_gltf_quote(minv, ml, q, sizeof q));
        if (mj != 2 || mn > 0)
            return elm_gltf_fail(c, ELM_ERR_UNSUPPORTED, "asset: minVersion %s is newer than 2.0 (not supported)",
                             elm_gltf_quote(minv, ml, q, sizeof q));
    }
    return ELM_OK;
}

static const char *const supported_ext[] = {
    "KHR_texture_transform", "KHR_materials_emissive_strength", "KHR_lights_punctual",
    "EXT_mesh_gpu_instancing", "KHR_mesh_quantization", "EXT_meshopt_compression",
    "KHR_draco_mesh_compression", NULL
};

static int ext_supported(const char *name)
{
    for (int i = 0; supported_ext[i]; i++)
        if (strcmp(name, supported_ext[i]) == 0)
            return 1;
    return 0;
}

static const char *ext_reason(const char *name)
{
    if (strcmp(name, "KHR_meshopt_compression") == 0)
        return " (elm decodes EXT_meshopt_compression, not its KHR successor)";
    if (strcmp(name, "KHR_materials_unlit") == 0)
        return " (elm lights every surface; unlit shading cannot be honoured)";
    if (strcmp(name, "KHR_texture_basisu") == 0 || strcmp(name, "EXT_texture_webp") == 0 ||
        strcmp(name, "MSFT_texture_dds") == 0 || strcmp(name, "EXT_texture_avif") == 0)
        return " (elm decodes PNG and JPEG textures only)";
    return "";
}

int elm_gltf_ext_declared(gltf_ctx *c, const char *name)
{
    const char *keys[2] = { "extensionsUsed", "extensionsRequired" };
    for (int k = 0; k < 2; k++) {
        const json_value *a = elm_json_get(c->top, keys[k]);
        if (!elm_json_is_array(a))
            continue;
        for (const json_value *e = a->child; e; e = e->next)
            if (elm_json_is_string(e) && strcmp(e->str, name) == 0)
                return 1;
    }
    return 0;
}

static elm_status check_extensions(gltf_ctx *c)
{
    const json_value *req, *used, *ext;
    char q[256];
    TRY(elm_gltf_arr(c, c->top, "extensionsRequired", NULL, 0, 0, &req));
    TRY(elm_gltf_arr(c, c->top, "extensionsUsed", NULL, 0, 0, &used));
    TRY(elm_gltf_obj(c, c->top, "extensions", NULL, 0, &ext));
    size_t i = 0;
    for (const json_value *e = req ? req->child : NULL; e; e = e->next, i++) {
        if (!elm_json_is_string(e) || strlen(e->str) != e->str_len)
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "extensionsRequired[%zu] must be a string", i);
        if (!ext_supported(e->str))
            return elm_gltf_fail(c, ELM_ERR_UNSUPPORTED, "extensionsRequired: %s is not supported by elm%s",
                             elm_gltf_quote(e->str, e->str_len, q, sizeof q), ext_reason(e->str));
    }
    i = 0;
    for (const json_value *e = used ? used->child : NULL; e; e = e->next, i++) {
        if (!elm_json_is_string(e))
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "extensionsUsed[%zu] must be a string", i);
        if (!ext_supported(e->str))
            elm_gltf_log(c, 2, "extension %s is used but not required: ignored",
                     elm_gltf_quote(e->str, e->str_len, q, sizeof q));
    }
    c->quantization = elm_gltf_ext_declared(c, "KHR_mesh_quantization");
    return ELM_OK;
}

/* Every top-level array elm reads must hold objects. */
static elm_status check_top_arrays(gltf_ctx *c)
{
    static const char *const keys[] = {
        "buffers", "bufferViews", "accessors", "meshes", "nodes", "materials", "textures",
        "images", "samplers", "cameras", "scenes", "skins", NULL
    };
    uint32_t *counts[] = {
        &c->buffer_count, &c->view_count, &c->accessor_count, &c->mesh_count, &c->node_count,
        &c->material_count, &c->texture_count, &c->image_count, &c->sampler_count,
        &c->camera_count, &c->scene_count, &c->skin_count
    };
    char g[256];
    for (int k = 0; keys[k]; k++) {
        const json_value *a;
        TRY(elm_gltf_arr(c, c->top, keys[k], NULL, 0, 0, &a));
        *counts[k] = 0;
        if (!a)
            continue;
        if (a->count > UINT32_MAX / 2)
            return elm_gltf_fail(c, ELM_ERR_LIMIT, "%s: too many elements", keys[k]);
        size_t i = 0;
        for (const json_value *e = a->child; e; e = e->next, i++)
            if (!elm_json_is_object(e))
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s[%zu]: must be an object (got %s)",
                                 keys[k], i, got(e, g, sizeof g));
        *counts[k] = (uint32_t)a->count;
    }
    /* KHR_lights_punctual.lights */
    const json_value *ext = elm_json_get(c->top, "extensions"), *lp, *lights;
    TRY(elm_gltf_obj(c, ext, "KHR_lights_punctual", "extensions", 0, &lp));
    c->light_count = 0;
    if (lp) {
        TRY(elm_gltf_arr(c, lp, "lights", "extensions.KHR_lights_punctual", 0, 0, &lights));
        if (lights) {
            size_t i = 0;
            for (const json_value *e = lights->child; e; e = e->next, i++)
                if (!elm_json_is_object(e))
                    return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "KHR_lights_punctual.lights[%zu]: must be an object (got %s)",
                                     i, got(e, g, sizeof g));
            if (lights->count > UINT32_MAX / 2)
                return elm_gltf_fail(c, ELM_ERR_LIMIT, "KHR_lights_punctual.lights: too many elements");
            c->light_count = (uint32_t)lights->count;
        }
    }
    return ELM_OK;
}

/* ------------------------------------------------------------ buffers */

/* tinygltf's IsDataURI: the only data: URIs it decodes. */
static const char *const data_prefixes[] = {
    "data:application/octet-stream;base64,", "data:image/jpeg;base64,", "data:image/png;base64,",
    "data:image/bmp;base64,", "data:image/gif;base64,", "data:text/plain;base64,",
    "data:application/gltf-buffer;base64,", NULL
};

static size_t data_prefix(const char *uri, size_t len)
{
    for (int i = 0; data_prefixes[i]; i++) {
        size_t n = strlen(data_prefixes[i]);
        if (len >= n && memcmp(uri, data_prefixes[i], n) == 0)
            return n;
    }
    return 0;
}

/* Decoded size of a base64 payload, or -1 when it is not valid base64. */
static int64_t base64_size(const char *s, size_t len)
{
    size_t pad = 0;
    while (len > 0 && s[len - 1] == '=' && pad < 2) {
        len--;
        pad++;
    }
    for (size_t i = 0; i < len; i++) {
        unsigned char ch = (unsigned char)s[i];
        if (!((ch >= 'A' && ch <= 'Z') || (ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9') || ch == '+' || ch == '/'))
            return -1;
    }
    if (len % 4 == 1)
        return -1;
    return (int64_t)(len / 4 * 3 + (len % 4 ? len % 4 - 1 : 0));
}

/* Whether buffers[i] is an EXT_meshopt_compression fallback buffer, which
 * elm never loads: one marked "fallback": true, or one without a uri (that
 * is not the GLB BIN chunk) in a file that declares the extension. */
static elm_status meshopt_fallback(gltf_ctx *c, const json_value *o, const char *elem, int has_uri,
                                   uint32_t i, int *out)
{
    const json_value *ext, *mo = NULL;
    char e[128];
    *out = 0;
    TRY(elm_gltf_obj(c, o, "extensions", elem, 0, &ext));
    snprintf(e, sizeof e, "%s.extensions", elem);
    if (ext)
        TRY(elm_gltf_obj(c, ext, "EXT_meshopt_compression", e, 0, &mo));
    snprintf(e, sizeof e, "%s.extensions.EXT_meshopt_compression", elem);
    if (mo)
        TRY(elm_gltf_bool(c, mo, "fallback", e, 0, out));
    if (!*out && !has_uri && !(c->glb && i == 0) && elm_gltf_ext_declared(c, "EXT_meshopt_compression"))
        *out = 1;
    return ELM_OK;
}

static elm_status load_buffers(gltf_ctx *c)
{
    const json_value *arr = elm_gltf_top(c, "buffers");
    if (!c->buffer_count)
        return ELM_OK;
    c->buffers = calloc(c->buffer_count, sizeof *c->buffers);
    if (!c->buffers)
        return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "buffers: out of memory");
    uint64_t external = 0;
    uint32_t i = 0;
    char elem[64], q[256];
    for (const json_value *o = arr->child; o; o = o->next, i++) {
        gltf_buffer *b = &c->buffers[i];
        snprintf(elem, sizeof elem, "buffers[%u]", i);
        const char *uri = NULL;
        size_t ul = 0;
        TRY(elm_gltf_uint(c, o, "byteLength", elem, (gltf_uint_rule){ .required = 1, .min = 1 }, &b->byte_length,
                          NULL));
        TRY(elm_gltf_str(c, o, "uri", elem, 0, &uri, &ul));
        int fallback;
        TRY(meshopt_fallback(c, o, elem, uri != NULL, i, &fallback));
        if (fallback) {
            b->kind = GLTF_BUFFER_FALLBACK;   /* never loaded: no size limit, no memory */
            continue;
        }
        if (b->byte_length > c->lim.max_file_bytes)
            return elm_gltf_fail(c, ELM_ERR_LIMIT, "%s: byteLength %llu exceeds the file size limit of %llu bytes",
                             elem, (unsigned long long)b->byte_length, (unsigned long long)c->lim.max_file_bytes);
        b->uri = uri;
        if (!uri) {
            if (!c->glb || i != 0)
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: uri is required (only buffers[0] of a .glb refers to the BIN chunk)", elem);
            if (!c->bin)
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: refers to the BIN chunk, but the GLB has none", elem);
            if (b->byte_length > c->bin_len)
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: byteLength %llu exceeds the BIN chunk (%llu bytes)",
                                 elem, (unsigned long long)b->byte_length, (unsigned long long)c->bin_len);
            b->kind = GLTF_BUFFER_GLB;
        } else if (ul >= 5 && memcmp(uri, "data:", 5) == 0) {
            size_t pl = data_prefix(uri, ul);
            if (!pl)
                return elm_gltf_fail(c, ELM_ERR_UNSUPPORTED, "%s: unsupported data URI '%s' (expected base64 with media type application/octet-stream or application/gltf-buffer)",
                                 elem, elm_gltf_quote(uri, ul > 48 ? 48 : ul, q, sizeof q));
            int64_t n = base64_size(uri + pl, ul - pl);
            if (n < 0)
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: data URI is not valid base64", elem);
            if ((uint64_t)n != b->byte_length)
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: data URI holds %lld bytes, byteLength says %llu",
                                 elem, (long long)n, (unsigned long long)b->byte_length);
            b->kind = GLTF_BUFFER_DATA;
        } else {
            const char *why = NULL;
            b->rel = elm_gltf_uri_to_rel(uri, ul, &why);
            if (!b->rel)
                return elm_gltf_fail(c, strcmp(why, "out of memory") ? ELM_ERR_INVALID_SCENE : ELM_ERR_OUT_OF_MEMORY,
                                 "%s: uri '%s' %s", elem, elm_gltf_quote(uri, ul, q, sizeof q), why);
            b->kind = GLTF_BUFFER_FILE;
            external += b->byte_length;
        }
    }
    uint64_t cap = c->lim.max_file_bytes * 4;
    if (cap / 4 != c->lim.max_file_bytes)
        cap = UINT64_MAX;
    if (external > cap)
        return elm_gltf_fail(c, ELM_ERR_LIMIT, "buffers: external buffers total %llu bytes, over the limit of %llu",
                         (unsigned long long)external, (unsigned long long)cap);
    /* The memory budget: the file and every buffer as loaded (each buffer
     * is at most max_file_bytes, and there are fewer than 2^32: no overflow). */
    uint64_t mem = c->file_size;
    for (uint32_t k = 0; k < c->buffer_count; k++)
        if (c->buffers[k].kind != GLTF_BUFFER_FALLBACK)
            mem += c->buffers[k].byte_length;
    if (mem > c->lim.max_memory_bytes)
        return elm_gltf_fail(c, ELM_ERR_LIMIT, "buffers: the file and its buffers take %llu bytes, over the memory budget of %llu",
                         (unsigned long long)mem, (unsigned long long)c->lim.max_memory_bytes);
    c->mem_bytes = mem;
    return ELM_OK;
}

static elm_status load_views(gltf_ctx *c)
{
    const json_value *arr = elm_gltf_top(c, "bufferViews");
    if (!c->view_count)
        return ELM_OK;
    c->views = calloc(c->view_count, sizeof *c->views);
    if (!c->views)
        return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "bufferViews: out of memory");
    uint32_t i = 0;
    char elem[64];
    for (const json_value *o = arr->child; o; o = o->next, i++) {
        gltf_view *v = &c->views[i];
        snprintf(elem, sizeof elem, "bufferViews[%u]", i);
        int64_t buf;
        uint64_t stride;
        int has_stride;
        TRY(elm_gltf_index(c, o, "buffer", elem,
                           (gltf_index_rule){ .required = 1, .count = c->buffer_count, .what = "buffers" }, &buf));
        TRY(elm_gltf_uint(c, o, "byteOffset", elem, (gltf_uint_rule){ 0 }, &v->offset, NULL));
        TRY(elm_gltf_uint(c, o, "byteLength", elem, (gltf_uint_rule){ .required = 1, .min = 1 }, &v->length, NULL));
        TRY(elm_gltf_uint(c, o, "byteStride", elem, (gltf_uint_rule){ 0 }, &stride, &has_stride));
        if (has_stride && (stride < 4 || stride > 252 || stride % 4))
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: byteStride %llu must be a multiple of 4 in [4, 252]",
                             elem, (unsigned long long)stride);
        v->buffer = (uint32_t)buf;
        v->stride = (uint32_t)stride;
        const gltf_buffer *b = &c->buffers[v->buffer];
        uint64_t end;
        if (__builtin_add_overflow(v->offset, v->length, &end) || end > b->byte_length)
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: byteOffset %llu + byteLength %llu exceeds buffers[%u] (byteLength %llu)",
                             elem, (unsigned long long)v->offset, (unsigned long long)v->length, v->buffer,
                             (unsigned long long)b->byte_length);
        const json_value *ext, *mo = NULL;
        TRY(elm_gltf_obj(c, o, "extensions", elem, 0, &ext));
        if (ext) {
            char e2[96];
            snprintf(e2, sizeof e2, "%s.extensions", elem);
            TRY(elm_gltf_obj(c, ext, "EXT_meshopt_compression", e2, 0, &mo));
        }
        if (mo)
            TRY(elm_gltf_meshopt_view(c, mo, elem, v));
        else if (b->kind == GLTF_BUFFER_FALLBACK)
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: buffers[%u] is an EXT_meshopt_compression fallback buffer "
                             "(not loaded), but the bufferView is not compressed", elem, v->buffer);
    }
    return ELM_OK;
}

/* ------------------------------------------------------------ accessors */

static uint32_t component_size(uint64_t ct)
{
    switch (ct) {
    case GLTF_BYTE: case GLTF_UNSIGNED_BYTE: return 1;
    case GLTF_SHORT: case GLTF_UNSIGNED_SHORT: return 2;
    case GLTF_UNSIGNED_INT: case GLTF_FLOAT: return 4;
    default: return 0;
    }
}

static const char *component_name(uint32_t ct)
{
    switch (ct) {
    case GLTF_BYTE: return "BYTE";
    case GLTF_UNSIGNED_BYTE: return "UNSIGNED_BYTE";
    case GLTF_SHORT: return "SHORT";
    case GLTF_UNSIGNED_SHORT: return "UNSIGNED_SHORT";
    case GLTF_UNSIGNED_INT: return "UNSIGNED_INT";
    case GLTF_FLOAT: return "FLOAT";
    default: return "?";
    }
}

static const struct { const char *name; uint32_t ncomp, columns; } accessor_types[] = {
    { "SCALAR", 1, 1 }, { "VEC2", 2, 1 }, { "VEC3", 3, 1 }, { "VEC4", 4, 1 },
    { "MAT2", 4, 2 }, { "MAT3", 9, 3 }, { "MAT4", 16, 4 }, { NULL, 0, 0 }
};

/* a + b * c + d without wrapping; 0 on overflow. */
static int span(uint64_t a, uint64_t b, uint64_t cnt, uint64_t d, uint64_t *out)
{
    uint64_t m, s;
    if (__builtin_mul_overflow(b, cnt, &m) || __builtin_add_overflow(a, m, &s) ||
        __builtin_add_overflow(s, d, out))
        return 0;
    return 1;
}

static elm_status load_sparse(gltf_ctx *c, const json_value *sp, const char *elem, gltf_accessor *a)
{
    char e2[96];
    const json_value *idx, *val;
    int64_t view;
    uint64_t ct, end;
    snprintf(e2, sizeof e2, "%s.sparse", elem);
    TRY(elm_gltf_uint(c, sp, "count", e2, (gltf_uint_rule){ .required = 1, .min = 1 }, &a->sparse_count, NULL));
    if (a->sparse_count > a->count)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: count %llu exceeds the accessor's count %llu",
                         e2, (unsigned long long)a->sparse_count, (unsigned long long)a->count);
    TRY(elm_gltf_obj(c, sp, "indices", e2, 1, &idx));
    TRY(elm_gltf_obj(c, sp, "values", e2, 1, &val));
    snprintf(e2, sizeof e2, "%s.sparse.indices", elem);
    TRY(elm_gltf_index(c, idx, "bufferView", e2,
                       (gltf_index_rule){ .required = 1, .count = c->view_count, .what = "bufferViews" }, &view));
    TRY(elm_gltf_uint(c, idx, "byteOffset", e2, (gltf_uint_rule){ 0 }, &a->sparse_idx_offset, NULL));
    TRY(elm_gltf_uint(c, idx, "componentType", e2, (gltf_uint_rule){ .required = 1 }, &ct, NULL));
    if (ct != GLTF_UNSIGNED_BYTE && ct != GLTF_UNSIGNED_SHORT && ct != GLTF_UNSIGNED_INT)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: componentType %llu must be 5121, 5123 or 5125",
                         e2, (unsigned long long)ct);
    a->sparse_idx_view = (uint32_t)view;
    a->sparse_idx_ctype = (uint32_t)ct;
    const gltf_view *v = &c->views[view];
    if (!span(a->sparse_idx_offset, component_size(ct), a->sparse_count, 0, &end) || end > v->length)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: byteOffset %llu + count %llu * %u bytes exceeds bufferViews[%lld] (byteLength %llu)",
                         e2, (unsigned long long)a->sparse_idx_offset, (unsigned long long)a->sparse_count,
                         component_size(ct), (long long)view, (unsigned long long)v->length);
    snprintf(e2, sizeof e2, "%s.sparse.values", elem);
    TRY(elm_gltf_index(c, val, "bufferView", e2,
                       (gltf_index_rule){ .required = 1, .count = c->view_count, .what = "bufferViews" }, &view));
    TRY(elm_gltf_uint(c, val, "byteOffset", e2, (gltf_uint_rule){ 0 }, &a->sparse_val_offset, NULL));
    a->sparse_val_view = (uint32_t)view;
    v = &c->views[view];
    if (!span(a->sparse_val_offset, a->elem_size, a->sparse_count, 0, &end) || end > v->length)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: byteOffset %llu + count %llu * %llu bytes exceeds bufferViews[%lld] (byteLength %llu)",
                         e2, (unsigned long long)a->sparse_val_offset, (unsigned long long)a->sparse_count,
                         (unsigned long long)a->elem_size, (long long)view, (unsigned long long)v->length);
    return ELM_OK;
}

static elm_status load_accessors(gltf_ctx *c)
{
    const json_value *arr = elm_gltf_top(c, "accessors");
    if (!c->accessor_count)
        return ELM_OK;
    c->accessors = calloc(c->accessor_count, sizeof *c->accessors);
    if (!c->accessors)
        return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "accessors: out of memory");
    uint32_t i = 0;
    char elem[64], q[256];
    for (const json_value *o = arr->child; o; o = o->next, i++) {
        gltf_accessor *a = &c->accessors[i];
        snprintf(elem, sizeof elem, "accessors[%u]", i);
        uint64_t ct;
        const char *type = NULL;
        size_t tl = 0;
        const json_value *sp;
        TRY(elm_gltf_index(c, o, "bufferView", elem, (gltf_index_rule){ .count = c->view_count, .what = "bufferViews" },
                           &a->view));
        TRY(elm_gltf_uint(c, o, "byteOffset", elem, (gltf_uint_rule){ 0 }, &a->offset, NULL));
        TRY(elm_gltf_uint(c, o, "componentType", elem, (gltf_uint_rule){ .required = 1 }, &ct, NULL));
        a->csize = component_size(ct);
        if (!a->csize)
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: componentType %llu is not a glTF 2.0 component type (5120, 5121, 5122, 5123, 5125, 5126)",
                             elem, (unsigned long long)ct);
        a->ctype = (uint32_t)ct;
        TRY(elm_gltf_bool(c, o, "normalized", elem, 0, &a->normalized));
        if (a->normalized && (ct == GLTF_FLOAT || ct == GLTF_UNSIGNED_INT))
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: normalized must not be true for %s", elem, component_name(a->ctype));
        TRY(elm_gltf_uint(c, o, "count", elem, (gltf_uint_rule){ .required = 1, .min = 1 }, &a->count, NULL));
        TRY(elm_gltf_str(c, o, "type", elem, 1, &type, &tl));
        for (int k = 0; accessor_types[k].name; k++)
            if (strcmp(type, accessor_types[k].name) == 0 && strlen(type) == tl) {
                a->type = accessor_types[k].name;
                a->ncomp = accessor_types[k].ncomp;
                a->columns = accessor_types[k].columns;
            }
        if (!a->type)
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: type '%s' is not one of SCALAR, VEC2, VEC3, VEC4, MAT2, MAT3, MAT4",
                             elem, elm_gltf_quote(type, tl, q, sizeof q));
        /* Matrix columns start on 4-byte boundaries. */
        uint64_t rows = a->ncomp / a->columns;
        uint64_t col = rows * a->csize;
        if (a->columns > 1)
            col = (col + 3) / 4 * 4;
        a->elem_size = col * a->columns;
        if (a->view >= 0) {
            const gltf_view *v = &c->views[a->view];
            a->stride = v->stride ? v->stride : a->elem_size;
            if (v->stride && (v->stride < a->elem_size || v->stride % a->csize))
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: byteStride %u of bufferViews[%lld] does not fit elements of %llu bytes (%s %s)",
                                 elem, v->stride, (long long)a->view, (unsigned long long)a->elem_size,
                                 a->type, component_name(a->ctype));
            uint64_t end;
            if (!span(a->offset, a->stride, a->count - 1, a->elem_size, &end))
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: count %llu * byteStride %llu overflows (bufferViews[%lld] has byteLength %llu)",
                                 elem, (unsigned long long)a->count, (unsigned long long)a->stride,
                                 (long long)a->view, (unsigned long long)v->length);
            if (end > v->length)
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: byteOffset %llu + count %llu * byteStride %llu exceeds bufferViews[%lld] (byteLength %llu)",
                                 elem, (unsigned long long)a->offset, (unsigned long long)a->count,
                                 (unsigned long long)a->stride, (long long)a->view, (unsigned long long)v->length);
        }
        TRY(elm_gltf_obj(c, o, "sparse", elem, 0, &sp));
        if (sp)
            TRY(load_sparse(c, sp, elem, a));
    }
    return ELM_OK;
}

/* ------------------------------------------------------------ meshes */

static int ct_in(uint32_t ct, int normalized, const char *spec)
{
    /* spec: list of "f", "b", "B", "s", "S", "bn", "Bn", "sn", "Sn" tokens
     * separated by spaces: f float; b/B (u)byte; s/S (u)short; n normalized */
    char tok[4];
    const char *p = spec;
    while (*p) {
        size_t n = 0;
        while (*p && *p != ' ' && n < 3)
            tok[n++] = *p++;
        tok[n] = 0;
        while (*p == ' ')
            p++;
        int want_norm = (n == 2 && tok[1] == 'n');
        uint32_t want = tok[0] == 'f' ? GLTF_FLOAT : tok[0] == 'b' ? GLTF_BYTE : tok[0] == 'B' ? GLTF_UNSIGNED_BYTE
                      : tok[0] == 's' ? GLTF_SHORT : tok[0] == 'S' ? GLTF_UNSIGNED_SHORT : 0;
        if (ct == want && (want == GLTF_FLOAT || want_norm == !!normalized))
            return 1;
    }
    return 0;
}

static elm_status check_attribute(gltf_ctx *c, const char *elem, const char *sem, uint32_t ai,
                                  const char *const *types, const char *core, const char *quant)
{
    const gltf_accessor *a = &c->accessors[ai];
    int type_ok = 0;
    for (int k = 0; types[k]; k++)
        if (strcmp(a->type, types[k]) == 0)
            type_ok = 1;
    if (!type_ok)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: %s uses accessors[%u] of type %s (expected %s%s)",
                         elem, sem, ai, a->type, types[0], types[1] ? " or VEC4" : "");
    if (ct_in(a->ctype, a->normalized, core))
        return ELM_OK;
    if (quant && ct_in(a->ctype, a->normalized, quant)) {
        if (c->quantization)
            return ELM_OK;
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: %s uses accessors[%u] with componentType %s%s, which needs KHR_mesh_quantization",
                         elem, sem, ai, component_name(a->ctype), a->normalized ? " (normalized)" : "");
    }
    return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: %s uses accessors[%u] with componentType %s%s, which glTF does not allow there",
                     elem, sem, ai, component_name(a->ctype), a->normalized ? " (normalized)" : "");
}

static elm_status load_primitive(gltf_ctx *c, const json_value *o, const char *elem, gltf_prim *p)
{
    const json_value *attrs;
    uint64_t mode;
    int64_t mat;
    char q[256];
    TRY(elm_gltf_obj(c, o, "attributes", elem, 1, &attrs));
    TRY(elm_gltf_uint(c, o, "mode", elem, (gltf_uint_rule){ .dflt = 4 }, &mode, NULL));
    if (mode > 6)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: mode %llu is not a glTF primitive mode (0..6)", elem,
                         (unsigned long long)mode);
    p->mode = (int)mode;
    TRY(elm_gltf_index(c, o, "indices", elem, (gltf_index_rule){ .count = c->accessor_count, .what = "accessors" },
                       &p->indices));
    TRY(elm_gltf_index(c, o, "material", elem, (gltf_index_rule){ .count = c->material_count, .what = "materials" },
                       &mat));
    p->material = (int32_t)mat;
    p->position = p->normal = p->texcoord[0] = p->texcoord[1] = p->color = -1;
    p->tangent = -1;
    const char *first = NULL;
    uint64_t count = 0;
    size_t k = 0;
    char e2[160];
    snprintf(e2, sizeof e2, "%s.attributes", elem);
    for (const json_value *v = attrs->child; v; v = v->next, k++) {
        uint64_t u;
        char key[200], g[256];
        elm_gltf_quote(v->key, v->key_len, key, sizeof key);
        if (!as_uint(v, GLTF_MAX_UINT, &u))
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: %s must be an accessor index (got %s)",
                             e2, key, got(v, g, sizeof g));
        if (u >= c->accessor_count)
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: %s = %llu is out of range (%u accessors)",
                             e2, key, (unsigned long long)u, c->accessor_count);
        uint32_t ai = (uint32_t)u;
        const gltf_accessor *a = &c->accessors[ai];
        if (!first) {
            first = v->key;
            count = a->count;
        } else if (a->count != count) {
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: %s (accessors[%u]) has count %llu, but %s has %llu (all attributes must have the same count)",
                             e2, key, ai, (unsigned long long)a->count, elm_gltf_quote(first, strlen(first), q, sizeof q),
                             (unsigned long long)count);
        }
        if (strcmp(v->key, "POSITION") == 0) p->position = ai;
        else if (strcmp(v->key, "NORMAL") == 0) p->normal = ai;
        else if (strcmp(v->key, "TEXCOORD_0") == 0) p->texcoord[0] = ai;
        else if (strcmp(v->key, "TEXCOORD_1") == 0) p->texcoord[1] = ai;
        else if (strcmp(v->key, "COLOR_0") == 0) p->color = ai;
        else if (strcmp(v->key, "TANGENT") == 0) p->tangent = ai;
    }
    p->vertex_count = count;
    p->attrs = attrs;
    p->draco_view = -1;
    const json_value *ext, *draco = NULL;
    TRY(elm_gltf_obj(c, o, "extensions", elem, 0, &ext));
    snprintf(e2, sizeof e2, "%s.extensions", elem);
    if (ext)
        TRY(elm_gltf_obj(c, ext, "KHR_draco_mesh_compression", e2, 0, &draco));
    if (draco)
        TRY(elm_gltf_draco_prim(c, draco, elem, p));
    if (p->indices >= 0) {
        const gltf_accessor *a = &c->accessors[p->indices];
        if (strcmp(a->type, "SCALAR") != 0 || a->normalized ||
            (a->ctype != GLTF_UNSIGNED_BYTE && a->ctype != GLTF_UNSIGNED_SHORT && a->ctype != GLTF_UNSIGNED_INT))
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: indices accessors[%lld] must be SCALAR UNSIGNED_BYTE/SHORT/INT, not normalized (got %s %s)",
                             elem, (long long)p->indices, a->type, component_name(a->ctype));
        if (a->view < 0 && p->draco_view < 0)
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: indices accessors[%lld] has no bufferView", elem, (long long)p->indices);
    }
    if (p->mode < 4)
        return ELM_OK;          /* points and lines: skipped later */
    if (p->position < 0)
        return ELM_OK;          /* not rendered (glTF 3.7.2.1): skipped later, with a warning */
    static const char *const vec3[] = { "VEC3", NULL }, *const vec2[] = { "VEC2", NULL },
                             *const vec34[] = { "VEC3", "VEC4", NULL };
    TRY(check_attribute(c, elem, "POSITION", (uint32_t)p->position, vec3, "f", "b bn B Bn s sn S Sn"));
    if (p->normal >= 0)
        TRY(check_attribute(c, elem, "NORMAL", (uint32_t)p->normal, vec3, "f", "bn sn"));
    for (int t = 0; t < 2; t++)
        if (p->texcoord[t] >= 0)
            TRY(check_attribute(c, elem, t ? "TEXCOORD_1" : "TEXCOORD_0", (uint32_t)p->texcoord[t], vec2,
                                "f Bn Sn", "b bn s sn B S"));
    if (p->color >= 0)
        TRY(check_attribute(c, elem, "COLOR_0", (uint32_t)p->color, vec34, "f Bn Sn", NULL));
    static const char *const vec4[] = { "VEC4", NULL };
    if (p->tangent >= 0)
        TRY(check_attribute(c, elem, "TANGENT", (uint32_t)p->tangent, vec4, "f", "bn sn"));
    return ELM_OK;
}

static elm_status load_meshes(gltf_ctx *c)
{
    const json_value *arr = elm_gltf_top(c, "meshes");
    if (!c->mesh_count)
        return ELM_OK;
    c->meshes = calloc(c->mesh_count, sizeof *c->meshes);
    if (!c->meshes)
        return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "meshes: out of memory");
    uint32_t m = 0;
    char elem[96];
    for (const json_value *o = arr->child; o; o = o->next, m++) {
        gltf_mesh *mesh = &c->meshes[m];
        const json_value *prims;
        mesh->scene_mesh = -1;
        mesh->name = "";
        snprintf(elem, sizeof elem, "meshes[%u]", m);
        TRY(elm_gltf_str(c, o, "name", elem, 0, &mesh->name, NULL));
        TRY(elm_gltf_arr(c, o, "primitives", elem, 1, 1, &prims));
        if (prims->count > UINT32_MAX / 2)
            return elm_gltf_fail(c, ELM_ERR_LIMIT, "%s: too many primitives", elem);
        mesh->prims = calloc(prims->count, sizeof *mesh->prims);
        if (!mesh->prims)
            return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", elem);
        mesh->prim_count = (uint32_t)prims->count;
        uint32_t p = 0;
        for (const json_value *po = prims->child; po; po = po->next, p++) {
            snprintf(elem, sizeof elem, "meshes[%u].primitives[%u]", m, p);
            if (!elm_json_is_object(po))
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: must be an object", elem);
            TRY(load_primitive(c, po, elem, &mesh->prims[p]));
        }
    }
    return ELM_OK;
}

/* ------------------------------------------------------------ entry */

elm_status elm_gltf_doc_load(gltf_ctx *c)
{
    c->glb = c->file_size >= 4 && memcmp(c->file, "glTF", 4) == 0;
    if (c->glb) {
        TRY(split_glb(c));
    } else {
        c->json = (const char *)c->file;
        c->json_len = c->file_size;
    }
    /* GLB JSON chunks are padded with spaces; tolerate NUL padding too. */
    size_t jl = c->json_len;
    while (c->glb && jl > 0 && c->json[jl - 1] == 0)
        jl--;
    if (elm_json_depth(c->json, jl, c->lim.max_json_depth) > c->lim.max_json_depth)
        return elm_gltf_fail(c, ELM_ERR_LIMIT, "JSON nesting is deeper than %u levels", c->lim.max_json_depth);
    elm_error perr = { 0 };
    size_t off = 0;
    elm_status st = elm_json_parse(c->json, jl, c->lim.max_json_depth, GLTF_MAX_JSON_VALUES, &c->doc,
                               &off, &perr);
    if (st == ELM_ERR_PARSE) {
        int line, col;
        elm_text_position(c->json, jl, off, &line, &col);
        return elm_gltf_fail(c, st, "%sline %d, column %d: malformed JSON: %s", c->glb ? "JSON chunk, " : "",
                         line, col, perr.message);
    }
    if (st != ELM_OK)
        return elm_gltf_fail(c, st, "JSON: %s", perr.message);
    c->top = c->doc.root;
    if (!elm_json_is_object(c->top))
        return elm_gltf_fail(c, ELM_ERR_PARSE, "the top level of a glTF file must be a JSON object");
    TRY(check_asset(c));
    TRY(check_extensions(c));
    TRY(check_top_arrays(c));
    TRY(load_buffers(c));
    TRY(load_views(c));
    TRY(load_accessors(c));
    TRY(load_meshes(c));
    TRY(elm_gltf_doc_objects(c));
    return ELM_OK;
}

void elm_gltf_doc_free(gltf_ctx *c)
{
    for (uint32_t i = 0; c->buffers && i < c->buffer_count; i++)
        free(c->buffers[i].rel);
    free(c->buffers);
    for (uint32_t i = 0; c->views && i < c->view_count; i++)
        free(c->views[i].decoded);
    free(c->views);
    for (uint32_t i = 0; c->accessors && i < c->accessor_count; i++)
        free(c->accessors[i].decoded);
    free(c->accessors);
    for (uint32_t i = 0; c->meshes && i < c->mesh_count; i++)
        free(c->meshes[i].prims);
    free(c->meshes);
    for (uint32_t i = 0; c->nodes && i < c->node_count; i++)
        free(c->nodes[i].children);
    free(c->nodes);
    free(c->materials);
    free(c->textures);
    free(c->samplers);
    for (uint32_t i = 0; c->images && i < c->image_count; i++) {
        free(c->images[i].rel);
        free(c->images[i].stash);
    }
    free(c->images);
    free(c->cameras);
    free(c->lights);
    for (uint32_t i = 0; c->scenes && i < c->scene_count; i++)
        free(c->scenes[i].nodes);
    free(c->scenes);
    elm_json_free(&c->doc);
}
