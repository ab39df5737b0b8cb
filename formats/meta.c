/*
 * meta.c - the metadata of an ELM file, shared by the EXR and PNG writers
 * so they cannot drift, and parsed back for elm_map_read.
 *
 * The ELM file format (version 1: elm:format = 1) is documented in
 * man/elm.5: channels, layouts, the OpenEXR and PNG encodings, every key
 * below with its type, the input digest and what readers require. A
 * change here is a change of that page (and, if incompatible, of
 * ELM_FORMAT_VERSION).
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "meta.h"

static const char DEPTH_ENCODING[] =
    "linear-fog: A = (far - bias - z) / (far - near), z = eye-plane distance (cube: of the face)";
static const char UNITS[] = "radiance, cd/m^2 per glTF photometric units";
static const char COLOR_SPACE[] = "linear sRGB/Rec.709 primaries";
static const char INCIDENT[] =
    "incident.RGB = colour * intensity * spot / pi; Lambert: RGB = albedo * (max(0, N.L) * "
    "F(d) * incident + ambient), F = glTF range window / d^2 (elm:range, 0 = infinite; "
    "directional: F = 1)";

/* elm:model, by elm_shading_model */
static const char *const MODELS[3] = { "lambert", "gltf-metallic-roughness", "paper-blinn-phong" };

int elm_model_from_name(const char *name)
{
    for (int k = 0; name && k < 3; k++)
        if (strcmp(name, MODELS[k]) == 0)
            return k;
    return -1;
}

uint64_t elm_meta_pixel_bytes(uint32_t width, uint32_t height)
{
    uint64_t n = (uint64_t)width * (uint64_t)height;
    if (width && n / width != height)
        return 0;
    if (n > UINT64_MAX / 16)
        return 0;
    return n * 16;
}

double elm_srgb_oetf(double c)
{
    if (!(c > 0.0))
        return 0.0;
    if (c >= 1.0)
        return 1.0;
    if (c <= 0.0031308)
        return 12.92 * c;
    return 1.055 * pow(c, 1.0 / 2.4) - 0.055;
}

double elm_srgb_eotf(double v)
{
    if (!(v > 0.0))
        return 0.0;
    if (v >= 1.0)
        return 1.0;
    if (v <= 0.04045)
        return v / 12.92;
    return pow((v + 0.055) / 1.055, 2.4);
}

static int all_finite(const double *v, int n)
{
    for (int i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return 0;
    return 1;
}

static elm_meta_entry *add(elm_meta *m, const char *key, elm_meta_type type, unsigned flags)
{
    /* ELM_META_MAX is larger than the fixed list below. */
    elm_meta_entry *e = &m->e[m->count++];
    memset(e, 0, sizeof *e);
    e->key = key;
    e->type = type;
    e->flags = flags;
    return e;
}

static void add_int(elm_meta *m, const char *key, int32_t v, unsigned flags)
{
    add(m, key, ELM_META_INT, flags)->i = v;
}

static void add_double(elm_meta *m, const char *key, double v, unsigned flags)
{
    add(m, key, ELM_META_DOUBLE, flags)->d = v;
}

static void add_string(elm_meta *m, const char *key, const char *s, unsigned flags)
{
    add(m, key, ELM_META_STRING, flags)->s = s ? s : "";
}

static void add_matrix(elm_meta *m, const char *key, elm_meta_type type, const double v[16],
                       unsigned flags)
{
    memcpy(add(m, key, type, flags)->m, v, 16 * sizeof(double));
}

static void mat4_mul(const double a[16], const double b[16], double out[16])
{
    /* column major: out = a * b */
    for (int c = 0; c < 4; c++)
        for (int r = 0; r < 4; r++) {
            double s = 0.0;
            for (int k = 0; k < 4; k++)
                s += a[k * 4 + r] * b[c * 4 + k];
            out[c * 4 + r] = s;
        }
}

elm_status elm_meta_build(const elm_map *map, const elm_write_desc *desc,
                          const elm_meta_png *png, elm_meta *out,
                          elm_error *err)
{
    int is_png = desc->format == ELM_FORMAT_PNG8 || desc->format == ELM_FORMAT_PNG16;
    const char *layout = map->layout == ELM_LAYOUT_CUBE ? "cube" : "single";

    if (!all_finite(map->view, 16) || !all_finite(map->proj, 16)) {
        elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "map: view or projection matrix is not finite");
        return ELM_ERR_INVALID_ARGUMENT;
    }
    if (!isfinite(map->near_plane) || !isfinite(map->far_plane) ||
        !(map->far_plane > map->near_plane)) {
        elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "map: invalid depth range near %.17g, far %.17g",
                   map->near_plane, map->far_plane);
        return ELM_ERR_INVALID_ARGUMENT;
    }
    if (!isfinite(map->bias_constant) || !isfinite(map->bias_slope) ||
        !isfinite(map->bias_absolute)) {
        elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "map: bias is not finite");
        return ELM_ERR_INVALID_ARGUMENT;
    }
    if (is_png && (!png || !(png->rgb_scale > 0.0) || !isfinite(png->rgb_scale) ||
                   (png->depth_bits != 8 && png->depth_bits != 16))) {
        elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "PNG: invalid quantisation parameters");
        return ELM_ERR_INVALID_ARGUMENT;
    }

    out->count = 0;
    add_int(out, "elm:format", ELM_FORMAT_VERSION, 0);
    add_string(out, "elm:lightName", desc->light_name, 0);
    add_string(out, "elm:lightType", desc->light_type, 0);
    add_string(out, "elm:layout", layout, 0);
    add_matrix(out, "elm:view", ELM_META_M44D, map->view, 0);
    add_matrix(out, "elm:proj", ELM_META_M44D, map->proj, 0);
    if (map->layout != ELM_LAYOUT_CUBE) {
        double pv[16];
        mat4_mul(map->proj, map->view, pv);
        add_matrix(out, "worldToCamera", ELM_META_M44F, map->view, ELM_META_EXR_ONLY);
        add_matrix(out, "worldToNDC", ELM_META_M44F, pv, ELM_META_EXR_ONLY);
    }
    add_double(out, "elm:near", map->near_plane, 0);
    add_double(out, "elm:far", map->far_plane, 0);
    add_double(out, "elm:biasConstant", map->bias_constant, 0);
    add_double(out, "elm:biasSlope", map->bias_slope, 0);
    add_double(out, "elm:biasAbsolute", map->bias_absolute, 0);
    add_string(out, "elm:depthEncoding", DEPTH_ENCODING, 0);
    add(out, "elm:emptyValue", ELM_META_FLOAT, 0)->f = map->empty_value;
    add_string(out, "elm:units", UNITS, 0);
    add_string(out, "elm:colorSpace", COLOR_SPACE, 0);
    add_string(out, "elm:inputDigest", desc->digest, 0);
    add_string(out, "elm:software", desc->software, 0);
    {
        int model = map->camera.model >= 0 && map->camera.model <= ELM_MODEL_PAPER ? (int)map->camera.model : 0;
        add_string(out, "elm:model", MODELS[model], 0);
        add_int(out, "elm:viewDependent", model != ELM_MODEL_LAMBERT, 0);
        if (model == ELM_MODEL_GLTF)    /* elm(5): what the incident layer holds */
            add_int(out, "elm:incidentRule", ELM_INCIDENT_RULE, 0);
        if (model != ELM_MODEL_LAMBERT) {
            if (!all_finite(map->camera.position, 3) || !all_finite(map->camera.view, 16) ||
                !all_finite(map->camera.proj, 16)) {
                elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "map: the camera is not finite");
                return ELM_ERR_INVALID_ARGUMENT;
            }
            add_string(out, "elm:cameraName", map->camera.name, 0);
            memcpy(add(out, "elm:cameraPosition", ELM_META_V3D, 0)->m, map->camera.position, 3 * sizeof(double));
            add_matrix(out, "elm:cameraView", ELM_META_M44D, map->camera.view, 0);
            add_matrix(out, "elm:cameraProj", ELM_META_M44D, map->camera.proj, 0);
        }
    }
    if (desc->pipeline) {
        add_string(out, "elm:pipeline", desc->pipeline, 0);
        add_double(out, "elm:glScale", desc->gl_scale, 0);
    }
    if (map->environment_digest) {
        snprintf(out->env_digest, sizeof out->env_digest, "%016llx", (unsigned long long)map->environment_digest);
        add_string(out, "elm:environment", map->environment_name, 0);
        add_string(out, "elm:environmentDigest", out->env_digest, 0);
    }
    if (desc->cookie) {
        add_string(out, "elm:cookie", desc->cookie, 0);
        add_string(out, "elm:cookieDigest", desc->cookie_digest ? desc->cookie_digest : "", 0);
    }
    if (map->incident && !is_png) {
        add_string(out, "elm:incident", INCIDENT, ELM_META_EXR_ONLY);
        add_double(out, "elm:ambientR", map->ambient[0], ELM_META_EXR_ONLY);
        add_double(out, "elm:ambientG", map->ambient[1], ELM_META_EXR_ONLY);
        add_double(out, "elm:ambientB", map->ambient[2], ELM_META_EXR_ONLY);
        add_double(out, "elm:range", map->light_range, ELM_META_EXR_ONLY);
    }
    {
        static const double rec709[8] = {0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290};
        elm_meta_entry *e = add(out, "chromaticities", ELM_META_CHROMATICITIES, ELM_META_EXR_ONLY);
        memcpy(e->m, rec709, sizeof rec709);
    }
    if (is_png) {
        add_string(out, "elm:rgbTransfer", "sRGB", ELM_META_PNG_ONLY);
        add_double(out, "elm:rgbScale", png->rgb_scale, ELM_META_PNG_ONLY);
        add_int(out, "elm:depthBits", png->depth_bits, ELM_META_PNG_ONLY);
    }
    return ELM_OK;
}

int elm_meta_value_text(const elm_meta_entry *e, char *buf, size_t size)
{
    size_t used = 0;
    int n = 0;
    switch (e->type) {
    case ELM_META_INT:
        n = snprintf(buf, size, "%d", (int)e->i);
        break;
    case ELM_META_FLOAT:
        n = snprintf(buf, size, "%.9g", (double)e->f);
        break;
    case ELM_META_DOUBLE:
        n = snprintf(buf, size, "%.17g", e->d);
        break;
    case ELM_META_STRING:
        n = snprintf(buf, size, "%s", e->s);
        break;
    case ELM_META_M44D:
    case ELM_META_M44F:
    case ELM_META_V3D:
    case ELM_META_CHROMATICITIES: {
        int count = e->type == ELM_META_CHROMATICITIES ? 8 : e->type == ELM_META_V3D ? 3 : 16;
        for (int k = 0; k < count; k++) {
            if (used >= size)
                return -1;
            if (e->type == ELM_META_M44D || e->type == ELM_META_V3D)
                n = snprintf(buf + used, size - used, k ? " %.17g" : "%.17g", e->m[k]);
            else
                n = snprintf(buf + used, size - used, k ? " %.9g" : "%.9g", (double)(float)e->m[k]);
            if (n < 0 || (size_t)n >= size - used)
                return -1;
            used += (size_t)n;
        }
        return (int)used;
    }
    default:
        return -1;
    }
    if (n < 0 || (size_t)n >= size)
        return -1;
    return n;
}

/* ------------------------------------------------------------ parsing */

static const char *find(const char *const *keys, const char *const *values, size_t count,
                        const char *key)
{
    /* The last one wins, like a later attribute overriding an earlier. */
    const char *v = NULL;
    for (size_t i = 0; i < count; i++)
        if (keys[i] && strcmp(keys[i], key) == 0)
            v = values[i] ? values[i] : "";
    return v;
}

static int parse_double_at(const char **p, double *out)
{
    const char *s = *p;
    while (*s == ' ' || *s == '\t')
        s++;
    if (!*s)
        return 0;
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (end == s)
        return 0;
    /* ERANGE on underflow still yields the nearest value (denormal or 0),
     * which is what was written; overflow would only come from a foreign
     * writer and is caught by the finiteness checks of the caller. */
    *out = v;
    *p = end;
    return 1;
}

static int at_end(const char *s)
{
    while (*s == ' ' || *s == '\t' || *s == '\n' || *s == '\r')
        s++;
    return *s == '\0';
}

static elm_status missing(const char *path, const char *key, elm_error *err)
{
    elm_errorf(err, ELM_ERR_PARSE, "%s: metadata %s missing", path, key);
    return ELM_ERR_PARSE;
}

static elm_status bad(const char *path, const char *key, const char *value, elm_error *err)
{
    elm_errorf(err, ELM_ERR_PARSE, "%s: metadata %s: cannot parse '%.64s'", path, key, value);
    return ELM_ERR_PARSE;
}

static elm_status get_double(const char *path, const char *const *keys,
                             const char *const *values, size_t count, const char *key,
                             double *out, elm_error *err)
{
    const char *v = find(keys, values, count, key);
    if (!v)
        return missing(path, key, err);
    const char *p = v;
    if (!parse_double_at(&p, out) || !at_end(p) || !isfinite(*out))
        return bad(path, key, v, err);
    return ELM_OK;
}

static elm_status get_int(const char *path, const char *const *keys,
                          const char *const *values, size_t count, const char *key,
                          int *out, elm_error *err)
{
    const char *v = find(keys, values, count, key);
    if (!v)
        return missing(path, key, err);
    char *end;
    errno = 0;
    long n = strtol(v, &end, 10);
    if (end == v || !at_end(end) || errno == ERANGE || n < -2147483647L - 1 || n > 2147483647L)
        return bad(path, key, v, err);
    *out = (int)n;
    return ELM_OK;
}

static elm_status get_vector(const elm_meta_parse_desc *desc, const char *key, double *out, int n, elm_error *err)
{
    const char *path = desc->path;
    const char *v = find(desc->keys, desc->values, desc->count, key);
    if (!v)
        return missing(path, key, err);
    const char *p = v;
    for (int k = 0; k < n; k++)
        if (!parse_double_at(&p, &out[k]) || !isfinite(out[k]))
            return bad(path, key, v, err);
    if (!at_end(p))
        return bad(path, key, v, err);
    return ELM_OK;
}

static void copy_string(char *dst, size_t size, const char *src)
{
    snprintf(dst, size, "%s", src ? src : "");
}

elm_status elm_meta_parse(const elm_meta_parse_desc *desc, elm_map *map, elm_meta_info *info, elm_error *err)
{
    const char *path = desc->path;
    const char *const *keys = desc->keys, *const *values = desc->values;
    size_t count = desc->count;
    int require_png = desc->require_png;
    elm_status st;
    memset(info, 0, sizeof *info);

    st = get_int(path, keys, values, count, "elm:format", &info->format_version, err);
    if (st != ELM_OK) {
        if (!find(keys, values, count, "elm:format"))
            elm_errorf(err, st, "%s: not an ELM file (metadata elm:format missing)", path);
        return st;
    }
    if (info->format_version < 1) {
        elm_errorf(err, ELM_ERR_PARSE, "%s: metadata elm:format: invalid version %d", path,
                   info->format_version);
        return ELM_ERR_PARSE;
    }
    if (info->format_version > ELM_FORMAT_VERSION) {
        elm_errorf(err, ELM_ERR_UNSUPPORTED, "%s: ELM format version %d is newer than this reader's (%d)",
                   path, info->format_version, ELM_FORMAT_VERSION);
        return ELM_ERR_UNSUPPORTED;
    }

    const char *layout = find(keys, values, count, "elm:layout");
    if (!layout)
        return missing(path, "elm:layout", err);
    if (strcmp(layout, "single") == 0) {
        map->layout = ELM_LAYOUT_SINGLE;
    } else if (strcmp(layout, "cube") == 0) {
        map->layout = ELM_LAYOUT_CUBE;
        if ((uint64_t)map->width * 6 != map->height) {
            elm_errorf(err, ELM_ERR_PARSE, "%s: layout cube needs height = 6 * width, image is %ux%u",
                       path, (unsigned)map->width, (unsigned)map->height);
            return ELM_ERR_PARSE;
        }
    } else {
        return bad(path, "elm:layout", layout, err);
    }

    if ((st = get_vector(desc, "elm:view", map->view, 16, err)) ||
        (st = get_vector(desc, "elm:proj", map->proj, 16, err)) ||
        (st = get_double(path, keys, values, count, "elm:near", &map->near_plane, err)) ||
        (st = get_double(path, keys, values, count, "elm:far", &map->far_plane, err)) ||
        (st = get_double(path, keys, values, count, "elm:biasConstant", &map->bias_constant,
                         err)) ||
        (st = get_double(path, keys, values, count, "elm:biasSlope", &map->bias_slope,
                         err)) ||
        (st = get_double(path, keys, values, count, "elm:biasAbsolute", &map->bias_absolute,
                         err)))
        return st;
    /* A perspective projection (spot, point: the last row 0 0 -1 0) needs a
     * positive near plane; an orthographic one (directional) may start at
     * the eye (0), never behind it. */
    /* elm:proj as elm-bake writes it (elm_mat4_perspective, elm_mat4_ortho):
     * a symmetric perspective projection or an orthographic one, with no
     * entry beyond 1e15 (elm:view likewise). Anything else is not a light's
     * projection, and its products overflow in the final pass. */
    {
        const double *P = map->proj;
        int ok = 1;
        for (int k = 0; k < 16; k++)
            ok &= fabs(P[k]) <= 1e15 && fabs(map->view[k]) <= 1e15;
        static const int zero[] = { 1, 2, 3, 4, 6, 7, 8, 9 };
        for (size_t k = 0; k < sizeof zero / sizeof zero[0]; k++)
            ok &= P[zero[k]] == 0.0;
        ok &= P[0] != 0.0 && P[5] != 0.0 && P[10] != 0.0;
        int persp = P[11] == -1.0 && P[15] == 0.0 && P[12] == 0.0 && P[13] == 0.0;
        int ortho = P[11] == 0.0 && P[15] == 1.0;
        if (!ok || !(persp || ortho)) {
            elm_errorf(err, ELM_ERR_PARSE, "%s: metadata %s is not a light's projection and view (a symmetric perspective "
                       "or an orthographic elm:proj, entries within 1e15)", path, ok ? "elm:proj" : "elm:proj/elm:view");
            return ELM_ERR_PARSE;
        }
        /* and invertible as the final pass inverts it (elm_mat4_invert:
         * entries as small as 1e-305 are not 0 but leave no pivot; found
         * by fuzz_apply) */
        double inv[16];
        if (!elm_mat4_invert(P, inv)) {
            elm_errorf(err, ELM_ERR_PARSE, "%s: metadata elm:proj is not invertible (a pivot below 1e-300)", path);
            return ELM_ERR_PARSE;
        }
        /* elm:view is a light's frame: affine (last row 0 0 0 1) with an
         * invertible 3x3 (the final pass needs its normal matrix; a
         * singular one reached elm_final_pass_render, found by fuzz_apply) */
        const double *V = map->view;
        double det = V[0] * (V[5] * V[10] - V[9] * V[6]) - V[4] * (V[1] * V[10] - V[9] * V[2]) +
                     V[8] * (V[1] * V[6] - V[5] * V[2]);
        if (V[3] != 0.0 || V[7] != 0.0 || V[11] != 0.0 || V[15] != 1.0 || !(fabs(det) > 1e-300) ||
            !elm_mat4_invert(V, inv)) {
            elm_errorf(err, ELM_ERR_PARSE, "%s: metadata elm:view is not a light's view (an affine matrix, last row 0 0 0 1, "
                       "whose 3x3 part is invertible: determinant %.3g)", path, det);
            return ELM_ERR_PARSE;
        }
    }
    int perspective = map->proj[15] == 0.0;
    if (map->near_plane < 0 || (perspective && !(map->near_plane > 0))) {
        elm_errorf(err, ELM_ERR_PARSE, "%s: metadata elm:near (%.17g) must be %s", path, map->near_plane,
                   perspective ? "positive (a perspective elm:proj)" : "0 or positive");
        return ELM_ERR_PARSE;
    }
    if (map->layout == ELM_LAYOUT_SINGLE && map->width != map->height) {
        elm_errorf(err, ELM_ERR_PARSE, "%s: metadata elm:layout single: the image must be square, not %ux%u", path,
                   (unsigned)map->width, (unsigned)map->height);
        return ELM_ERR_PARSE;
    }
    if (!(map->far_plane > map->near_plane)) {
        elm_errorf(err, ELM_ERR_PARSE, "%s: metadata elm:far (%.17g) is not beyond elm:near (%.17g)",
                   path, map->far_plane, map->near_plane);
        return ELM_ERR_PARSE;
    }
    {
        /* A float: any value including -inf is legal for "no geometry";
         * NaN is not (no depth comparison is true for it). */
        const char *v = find(keys, values, count, "elm:emptyValue");
        if (!v)
            return missing(path, "elm:emptyValue", err);
        const char *p = v;
        double d;
        if (!parse_double_at(&p, &d) || !at_end(p) || isnan(d))
            return bad(path, "elm:emptyValue", v, err);
        map->empty_value = (float)d;
    }

    /* The ambient factor of the incident layer: optional, 0 if absent. */
    static const char *const amb_keys[3] = {"elm:ambientR", "elm:ambientG", "elm:ambientB"};
    for (int k = 0; k < 3; k++) {
        double a = 0.0;
        if (find(keys, values, count, amb_keys[k]) &&
            (st = get_double(path, keys, values, count, amb_keys[k], &a, err)))
            return st;
        map->ambient[k] = (float)a;
    }
    map->light_range = 0.0;
    if (find(keys, values, count, "elm:range") &&
        (st = get_double(path, keys, values, count, "elm:range", &map->light_range, err)))
        return st;
    if (map->light_range < 0)
        return bad(path, "elm:range", find(keys, values, count, "elm:range"), err);

    /* The shading model (absent: lambert, as every map before it) and,
     * for a view-dependent map, its camera. */
    memset(&map->camera, 0, sizeof map->camera);
    const char *model = find(keys, values, count, "elm:model");
    if (model) {
        int m = elm_model_from_name(model);
        if (m < 0) {
            elm_errorf(err, ELM_ERR_UNSUPPORTED, "%s: metadata elm:model: unknown model '%.64s' (lambert, "
                       "gltf-metallic-roughness, paper-blinn-phong)", path, model);
            return ELM_ERR_UNSUPPORTED;
        }
        map->camera.model = (elm_shading_model)m;
    }
    if (map->camera.model != ELM_MODEL_LAMBERT) {
        if ((st = get_vector(desc, "elm:cameraPosition", map->camera.position, 3, err)) ||
            (st = get_vector(desc, "elm:cameraView", map->camera.view, 16, err)) ||
            (st = get_vector(desc, "elm:cameraProj", map->camera.proj, 16, err)))
            return st;
        copy_string(map->camera.name, sizeof map->camera.name, find(keys, values, count, "elm:cameraName"));
    }
    if (map->camera.model == ELM_MODEL_GLTF) {
        /* glTF maps of elm-bake before rule 2 weighted their incident
         * layer by the diffuse lobe, which elm-apply now applies itself */
        int rule = 0;
        if (find(keys, values, count, "elm:incidentRule") &&
            (st = get_int(path, keys, values, count, "elm:incidentRule", &rule, err)))
            return st;
        if (rule != ELM_INCIDENT_RULE) {
            elm_errorf(err, ELM_ERR_UNSUPPORTED, "%s: metadata elm:incidentRule: %d, this reader knows rule %d (a glTF map of an "
                       "older elm-bake, whose incident layer carried the diffuse weight): bake it again", path, rule,
                       ELM_INCIDENT_RULE);
            return ELM_ERR_UNSUPPORTED;
        }
    }

    /* The environment whose reflection the map carries (absent: none). */
    map->environment_name[0] = 0;
    map->environment_digest = 0;
    {
        const char *ed = find(keys, values, count, "elm:environmentDigest");
        if (ed) {
            char *end = NULL;
            unsigned long long v = strtoull(ed, &end, 16);
            if (strlen(ed) != 16 || !end || *end || !v)
                return bad(path, "elm:environmentDigest", ed, err);
            map->environment_digest = v;
            copy_string(map->environment_name, sizeof map->environment_name,
                        find(keys, values, count, "elm:environment"));
        }
    }
    copy_string(info->light_name, sizeof info->light_name,
                find(keys, values, count, "elm:lightName"));
    copy_string(info->light_type, sizeof info->light_type,
                find(keys, values, count, "elm:lightType"));
    copy_string(info->digest, sizeof info->digest, find(keys, values, count, "elm:inputDigest"));

    if (require_png) {
        const char *tr = find(keys, values, count, "elm:rgbTransfer");
        if (!tr)
            return missing(path, "elm:rgbTransfer", err);
        if (strcmp(tr, "sRGB") != 0) {
            elm_errorf(err, ELM_ERR_UNSUPPORTED, "%s: metadata elm:rgbTransfer: unsupported '%.64s'", path, tr);
            return ELM_ERR_UNSUPPORTED;
        }
        if ((st = get_double(path, keys, values, count, "elm:rgbScale", &info->rgb_scale,
                             err)))
            return st;
        if (!(info->rgb_scale > 0.0))
            return bad(path, "elm:rgbScale", find(keys, values, count, "elm:rgbScale"),
                       err);
        if ((st = get_int(path, keys, values, count, "elm:depthBits", &info->depth_bits,
                          err)))
            return st;
        if (info->depth_bits != 8 && info->depth_bits != 16)
            return bad(path, "elm:depthBits", find(keys, values, count, "elm:depthBits"),
                       err);
    }
    return ELM_OK;
}
