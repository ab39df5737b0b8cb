/* lights.c - light definition files: read, parse, validate, merge into a
 * scene (elm_lights_file_apply, formats.h).
 *
 * The file format is documented in man/elm.5, LIGHT DEFINITION FILES:
 * every key, type, range and default checked below is stated there.
 */
#include <errno.h>
#include <fcntl.h>
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "internal.h"
#include "meta.h"
#include "json.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* A light file is small; these bound the memory a hostile one can make us
 * spend (~120 B a JSON value, ~1 KiB a light entry) far below what
 * max_file_bytes alone would allow. Both are ELM_ERR_LIMIT. */
#define MAX_JSON_VALUES ((size_t)1 << 21)
#define MAX_LIGHT_ENTRIES ((size_t)1 << 16)
#define MAX_RESOLUTION 16384
#define PARALLEL_EPS 1e-6

typedef struct ctx {
    const char *path;
    const char *text;
    size_t len;
    elm_error *err;
    char elem[192];           /* `lights[3] "Key"`, `defaults`: for value errors */
} ctx;

typedef struct num_field {
    int has;
    double v;
    size_t off;
} num_field;

typedef struct vec_field {
    int has;
    double v[3];
    size_t off;
} vec_field;

typedef struct bake_spec {
    num_field resolution, near_plane, far_plane;
    num_field bias_constant, bias_slope, bias_absolute;
    vec_field ambient;
    int has_format;
    elm_out_format format;
    size_t format_off;
} bake_spec;

typedef struct entry {
    const json_value *obj;
    const char *name;          /* in the JSON doc */
    size_t name_off;
    char elem[192];
    int64_t scene_index;       /* -1: a new light */
    int has_type;
    elm_light_type type;
    size_t type_off;
    vec_field color;
    num_field intensity;
    int range_state;           /* 0 absent, 1 number, 2 null */
    double range;
    size_t range_off;
    int has_spot;
    size_t spot_off;
    num_field inner, outer;
    vec_field position, direction, target, up;
    bake_spec bake;
    /* the projected texture: state 0 absent, 1 given, 2 null */
    int tex_state;
    const json_value *tex;     /* a string, or an array of 6 strings */
    vec_field tex_scale;       /* a number is stored in v[0..2] */
    num_field tex_extent[2];
    size_t tex_extent_off;
    elm_light light;           /* resolved */
    elm_image cookie[6];       /* decoded by load_cookies, moved to the scene on commit */
    char *cookie_name;
} entry;

/* ------------------------------------------------------------ messages */

__attribute__((format(printf, 4, 5)))
static elm_status errf(ctx *c, elm_status st, size_t offset, const char *fmt, ...)
{
    if (!c->err)
        return st;
    int line, col;
    elm_text_position(c->text, c->len, offset, &line, &col);
    char *m = c->err->message;
    int n = snprintf(m, sizeof c->err->message, "%s:%d:%d: ", c->path, line, col);
    if (n >= 0 && (size_t)n < sizeof c->err->message) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(m + n, sizeof c->err->message - (size_t)n, fmt, ap);
        va_end(ap);
    }
    c->err->status = st;
    return st;
}


/* Copies a name or key for a message: at most 64 bytes (not cutting a
 * UTF-8 sequence), control characters and quotes shown as '?' so a file
 * cannot put terminal escapes into our diagnostics. */
static void display(const char *s, size_t n, char *out, size_t size)
{
    size_t k = 0, limit = size - 4;
    if (limit > 64)
        limit = 64;
    for (size_t i = 0; i < n && k < limit; i++) {
        unsigned char ch = (unsigned char)s[i];
        if (ch >= 0x80 && ch < 0xC0 && k == 0)
            continue;
        out[k++] = (ch < 0x20 || ch == 0x7f || ch == '"') ? '?' : (char)ch;
    }
    if (k < n) {
        /* drop a cut UTF-8 sequence, then mark the cut */
        while (k && ((unsigned char)out[k - 1] & 0xC0) == 0x80)
            k--;
        if (k && (unsigned char)out[k - 1] >= 0xC0)
            k--;
        out[k++] = '.';
        out[k++] = '.';
        out[k++] = '.';
    }
    out[k] = '\0';
}

static const char *type_phrase(const json_value *v)
{
    switch (v ? v->type : JSON_INVALID) {
    case JSON_NULL: return "null";
    case JSON_BOOL: return "a boolean";
    case JSON_NUMBER: return "a number";
    case JSON_STRING: return "a string";
    case JSON_ARRAY: return "an array";
    case JSON_OBJECT: return "an object";
    default: return "nothing";
    }
}

/* The number at offset as the file writes it (at most 32 characters). */
typedef struct numtxt {
    char s[40];
} numtxt;

static numtxt num_at(const ctx *c, size_t off)
{
    numtxt t;
    size_t k = 0;
    while (off + k < c->len && k < 32 && c->text[off + k] && strchr("+-.0123456789eE", c->text[off + k]))
        k++;
    memcpy(t.s, c->text + off, k);
    if (k == 32) {
        memcpy(t.s + k, "...", 3);
        k += 3;
    }
    t.s[k] = '\0';
    return t;
}

/* ------------------------------------------------------------ vectors */

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void cross3(const double a[3], const double b[3], double out[3])
{
    double x = a[1] * b[2] - a[2] * b[1];
    double y = a[2] * b[0] - a[0] * b[2];
    double z = a[0] * b[1] - a[1] * b[0];
    out[0] = x;
    out[1] = y;
    out[2] = z;
}

/* Unit vector along v, scaled first so huge or tiny components neither
 * overflow nor underflow. Returns 0 for zero or non-finite vectors. */
static int normalize3(const double v[3], double out[3])
{
    double m = fmax(fabs(v[0]), fmax(fabs(v[1]), fabs(v[2])));
    if (!(m > 0) || !isfinite(m) || !isfinite(v[0] + v[1] + v[2]))
        return 0;
    double a[3] = { v[0] / m, v[1] / m, v[2] / m };
    double l = sqrt(dot3(a, a));
    out[0] = a[0] / l;
    out[1] = a[1] / l;
    out[2] = a[2] / l;
    return 1;
}

/* Both unit. */
static int parallel3(const double d[3], const double u[3])
{
    double c[3];
    cross3(d, u, c);
    return sqrt(dot3(c, c)) < PARALLEL_EPS;
}

/* u (unit, not parallel to the unit d) made orthogonal to d, normalized. */
static void orthogonalize(const double d[3], const double u[3], double out[3])
{
    double k = dot3(u, d);
    double v[3] = { u[0] - k * d[0], u[1] - k * d[1], u[2] - k * d[2] };
    if (!normalize3(v, out)) {
        out[0] = u[0];
        out[1] = u[1];
        out[2] = u[2];
    }
}

static void default_up(const double d[3], double out[3])
{
    static const double y[3] = { 0, 1, 0 }, z[3] = { 0, 0, 1 };
    orthogonalize(d, parallel3(d, y) ? z : y, out);
}

/* Finite and representable as a float (the elm_light fields are floats). */
static int float_ok(double v)
{
    return isfinite(v) && fabs(v) <= FLT_MAX;
}

/* ------------------------------------------------------------ field readers */

static elm_status check_keys(ctx *c, const json_value *obj, const char *where,
                             const char *const *allowed)
{
    for (const json_value *m = obj->child; m; m = m->next) {
        int ok = 0;
        for (const char *const *a = allowed; *a && !ok; a++)
            ok = strlen(*a) == m->key_len && memcmp(*a, m->key, m->key_len) == 0;
        if (!ok) {
            char k[80];
            display(m->key, m->key_len, k, sizeof k);
            return errf(c, ELM_ERR_INVALID_SCENE, m->key_offset, "%s: unknown key \"%s\"", where, k);
        }
    }
    return ELM_OK;
}

static elm_status get_number(ctx *c, const json_value *obj, const char *key, const char *field,
                             num_field *out)
{
    const json_value *v = elm_json_get(obj, key);
    if (!v)
        return ELM_OK;
    if (!elm_json_is_number(v))
        return errf(c, ELM_ERR_INVALID_SCENE, v->offset, "%s: %s must be a number, not %s", c->elem,
                    field, type_phrase(v));
    out->has = 1;
    out->v = v->number;
    out->off = v->offset;
    return ELM_OK;
}

static elm_status get_vec3(ctx *c, const json_value *obj, const char *key, const char *field,
                           vec_field *out)
{
    const json_value *v = elm_json_get(obj, key);
    if (!v)
        return ELM_OK;
    int ok = elm_json_is_array(v) && v->count == 3;
    for (const json_value *e = ok ? v->child : NULL; e; e = e->next)
        ok = ok && elm_json_is_number(e);
    if (!ok)
        return errf(c, ELM_ERR_INVALID_SCENE, v->offset, "%s: %s must be an array of 3 numbers, not %s%s",
                    c->elem, field, type_phrase(v),
                    elm_json_is_array(v) ? (v->count == 3 ? " holding a non-number" : " of another length") : "");
    size_t k = 0;
    for (const json_value *e = v->child; e; e = e->next)
        out->v[k++] = e->number;
    out->has = 1;
    out->off = v->offset;
    return ELM_OK;
}

static const json_value *get_object(ctx *c, const json_value *obj, const char *key, const char *field,
                                    elm_status *st)
{
    const json_value *v = elm_json_get(obj, key);
    *st = ELM_OK;
    if (v && !elm_json_is_object(v)) {
        *st = errf(c, ELM_ERR_INVALID_SCENE, v->offset, "%s: %s must be an object, not %s", c->elem, field,
                   type_phrase(v));
        return NULL;
    }
    return v;
}

static int color_ok(const double v[3])
{
    for (int k = 0; k < 3; k++)
        if (!float_ok(v[k]) || v[k] < 0)
            return 0;
    return 1;
}

/* ------------------------------------------------------------ bake */

static const char *const bake_keys[] = { "resolution", "near", "far", "bias", "ambient", "format", NULL };
static const char *const bias_keys[] = { "constant", "slope", "absolute", NULL };

static const struct {
    const char *name;
    elm_out_format format;
    uint32_t depth_bits;
} formats[] = {
    { "exr", ELM_FORMAT_EXR, 32 },
    { "exr-float", ELM_FORMAT_EXR_FLOAT, 32 },
    { "png8", ELM_FORMAT_PNG8, 8 },
    { "png16", ELM_FORMAT_PNG16, 16 },
};

/* where: the bake object's path for unknown keys ("lights[0].bake"). */
static elm_status parse_bake(ctx *c, const json_value *b, const char *where, bake_spec *out)
{
    elm_status st;
    char path[96];
    if ((st = check_keys(c, b, where, bake_keys)) != ELM_OK)
        return st;

    if ((st = get_number(c, b, "resolution", "bake.resolution", &out->resolution)) != ELM_OK)
        return st;
    if (out->resolution.has) {
        double r = out->resolution.v;
        if (!(r >= 1 && r <= MAX_RESOLUTION) || r != floor(r))
            return errf(c, ELM_ERR_INVALID_SCENE, out->resolution.off,
                        "%s: bake.resolution must be an integer in [1, %d], not %s", c->elem, MAX_RESOLUTION,
                        num_at(c, out->resolution.off).s);
    }
    if ((st = get_number(c, b, "near", "bake.near", &out->near_plane)) != ELM_OK)
        return st;
    if (out->near_plane.has && !(out->near_plane.v > 0))
        return errf(c, ELM_ERR_INVALID_SCENE, out->near_plane.off, "%s: bake.near must be > 0, not %s",
                    c->elem, num_at(c, out->near_plane.off).s);
    if (out->near_plane.has && !(out->near_plane.v <= FLT_MAX))   /* else the clip planes overflow */
        return errf(c, ELM_ERR_INVALID_SCENE, out->near_plane.off, "%s: bake.near must be at most 3.4e38 (32-bit float range), not %s",
                    c->elem, num_at(c, out->near_plane.off).s);
    if ((st = get_number(c, b, "far", "bake.far", &out->far_plane)) != ELM_OK)
        return st;
    if (out->far_plane.has && !(out->far_plane.v > 0))
        return errf(c, ELM_ERR_INVALID_SCENE, out->far_plane.off, "%s: bake.far must be > 0, not %s",
                    c->elem, num_at(c, out->far_plane.off).s);
    if (out->far_plane.has && !(out->far_plane.v <= FLT_MAX))   /* else the clip planes overflow */
        return errf(c, ELM_ERR_INVALID_SCENE, out->far_plane.off, "%s: bake.far must be at most 3.4e38 (32-bit float range), not %s",
                    c->elem, num_at(c, out->far_plane.off).s);
    if (out->near_plane.has && out->far_plane.has && !(out->far_plane.v > out->near_plane.v))
        return errf(c, ELM_ERR_INVALID_SCENE, out->far_plane.off,
                    "%s: bake.far (%s) must be greater than bake.near (%s)", c->elem,
                    num_at(c, out->far_plane.off).s, num_at(c, out->near_plane.off).s);

    const json_value *bias = get_object(c, b, "bias", "bake.bias", &st);
    if (st != ELM_OK)
        return st;
    if (bias) {
        snprintf(path, sizeof path, "%s.bias", where);
        if ((st = check_keys(c, bias, path, bias_keys)) != ELM_OK)
            return st;
        num_field *f[3] = { &out->bias_constant, &out->bias_slope, &out->bias_absolute };
        static const char *const names[3] = { "bake.bias.constant", "bake.bias.slope", "bake.bias.absolute" };
        for (int k = 0; k < 3; k++) {
            if ((st = get_number(c, bias, bias_keys[k], names[k], f[k])) != ELM_OK)
                return st;
            if (f[k]->has && !(f[k]->v >= 0))
                return errf(c, ELM_ERR_INVALID_SCENE, f[k]->off, "%s: %s must be >= 0, not %s", c->elem,
                            names[k], num_at(c, f[k]->off).s);
        }
    }

    if ((st = get_vec3(c, b, "ambient", "bake.ambient", &out->ambient)) != ELM_OK)
        return st;
    if (out->ambient.has && !color_ok(out->ambient.v))
        return errf(c, ELM_ERR_INVALID_SCENE, out->ambient.off,
                    "%s: bake.ambient must be 3 finite numbers >= 0", c->elem);

    const json_value *fmt = elm_json_get(b, "format");
    if (fmt) {
        if (!elm_json_is_string(fmt))
            return errf(c, ELM_ERR_INVALID_SCENE, fmt->offset, "%s: bake.format must be a string, not %s",
                        c->elem, type_phrase(fmt));
        size_t k;
        for (k = 0; k < sizeof formats / sizeof formats[0]; k++)
            if (strlen(formats[k].name) == fmt->str_len && memcmp(formats[k].name, fmt->str, fmt->str_len) == 0)
                break;
        if (k == sizeof formats / sizeof formats[0]) {
            char d[80];
            display(fmt->str, fmt->str_len, d, sizeof d);
            return errf(c, ELM_ERR_INVALID_SCENE, fmt->offset,
                        "%s: bake.format \"%s\" is not one of \"exr\", \"exr-float\", \"png8\", \"png16\"",
                        c->elem, d);
        }
        out->has_format = 1;
        out->format = formats[k].format;
        out->format_off = fmt->offset;
    }
    return ELM_OK;
}

/* Defaults first, then the light's own values, field by field. */
static void bake_merge(const bake_spec *d, const bake_spec *l, bake_spec *out)
{
    *out = *d;
    if (!l)
        return;
    num_field *o[6] = { &out->resolution, &out->near_plane, &out->far_plane, &out->bias_constant,
                        &out->bias_slope, &out->bias_absolute };
    const num_field *s[6] = { &l->resolution, &l->near_plane, &l->far_plane, &l->bias_constant,
                              &l->bias_slope, &l->bias_absolute };
    for (int k = 0; k < 6; k++)
        if (s[k]->has)
            *o[k] = *s[k];
    if (l->ambient.has)
        out->ambient = l->ambient;
    if (l->has_format) {
        out->has_format = 1;
        out->format = l->format;
        out->format_off = l->format_off;
    }
}

static void bake_to_desc(const bake_spec *b, elm_bake_desc *desc, elm_out_format *format)
{
    memset(desc, 0, sizeof *desc);
    if (b->resolution.has)
        desc->resolution = (uint32_t)b->resolution.v;
    if (b->near_plane.has)
        desc->near_plane = b->near_plane.v;
    if (b->far_plane.has)
        desc->far_plane = b->far_plane.v;
    if (b->bias_constant.has) {
        desc->bias_constant = b->bias_constant.v;
        desc->set_bias_constant = 1;
    }
    if (b->bias_slope.has) {
        desc->bias_slope = b->bias_slope.v;
        desc->set_bias_slope = 1;
    }
    if (b->bias_absolute.has) {
        desc->bias_absolute = b->bias_absolute.v;
        desc->set_bias_absolute = 1;
    }
    if (b->ambient.has)
        for (int k = 0; k < 3; k++)
            desc->ambient[k] = (float)b->ambient.v[k];
    *format = ELM_FORMAT_DEFAULT;
    if (b->has_format) {
        *format = b->format;
        for (size_t k = 0; k < sizeof formats / sizeof formats[0]; k++)
            if (formats[k].format == b->format)
                desc->depth_bits = formats[k].depth_bits;
    }
}

/* ------------------------------------------------------------ one light entry */

static const char *const light_keys[] = { "name", "type", "color", "intensity", "range", "spot", "position",
                                          "direction", "target", "up", "bake", "texture", "textureScale",
                                          "textureExtent", NULL };
static const char *const spot_keys[] = { "innerConeAngle", "outerConeAngle", NULL };

static const char *type_name(elm_light_type t)
{
    switch (t) {
    case ELM_LIGHT_POINT: return "point";
    case ELM_LIGHT_SPOT: return "spot";
    case ELM_LIGHT_DIRECTIONAL: return "directional";
    default: return "unknown";
    }
}

/* "texture", "textureScale", "textureExtent" of one entry, on their own
 * (the files are read by load_cookies once the whole file is valid). */
static elm_status parse_texture(ctx *c, const json_value *obj, entry *e)
{
    const json_value *t = elm_json_get(obj, "texture");
    if (t && elm_json_is_null(t)) {
        e->tex_state = 2;
    } else if (t) {
        int ok = elm_json_is_string(t) || (elm_json_is_array(t) && t->count == 6);
        for (const json_value *m = elm_json_is_array(t) ? t->child : NULL; m; m = m->next)
            ok = ok && elm_json_is_string(m);
        if (!ok)
            return errf(c, ELM_ERR_INVALID_SCENE, t->offset,
                        "%s: texture must be a file name, an array of 6 file names (a point light's cube: +X, -X, "
                        "+Y, -Y, +Z, -Z) or null, not %s%s", c->elem, type_phrase(t),
                        elm_json_is_array(t) ? (t->count == 6 ? " holding a non-string" : " of another length") : "");
        e->tex_state = 1;
        e->tex = t;
    }
    const json_value *sc = elm_json_get(obj, "textureScale");
    if (sc && elm_json_is_number(sc)) {
        e->tex_scale.has = 1;
        e->tex_scale.off = sc->offset;
        e->tex_scale.v[0] = e->tex_scale.v[1] = e->tex_scale.v[2] = sc->number;
    } else if (sc) {
        elm_status st = get_vec3(c, obj, "textureScale", "textureScale", &e->tex_scale);
        if (st != ELM_OK)
            return st;
    }
    if (e->tex_scale.has && !color_ok(e->tex_scale.v))
        return errf(c, ELM_ERR_INVALID_SCENE, e->tex_scale.off,
                    "%s: textureScale must be a number or 3 numbers, finite and >= 0", c->elem);
    const json_value *ex = elm_json_get(obj, "textureExtent");
    if (ex) {
        int ok = elm_json_is_array(ex) && ex->count == 2;
        for (const json_value *m = ok ? ex->child : NULL; m; m = m->next)
            ok = ok && elm_json_is_number(m) && m->number > 0 && float_ok(m->number);
        if (!ok)
            return errf(c, ELM_ERR_INVALID_SCENE, ex->offset,
                        "%s: textureExtent must be [width, height]: 2 finite numbers > 0 (metres)", c->elem);
        e->tex_extent[0].has = e->tex_extent[1].has = 1;
        e->tex_extent[0].v = ex->child->number;
        e->tex_extent[1].v = ex->child->next->number;
        e->tex_extent_off = ex->offset;
    }
    return ELM_OK;
}

/* Reads and checks every member of lights[i] on its own; what depends on
 * the scene or on other members is checked in resolve(). */
static elm_status parse_entry(ctx *c, const json_value *obj, size_t i, entry *e)
{
    elm_status st;
    char where[32];
    snprintf(where, sizeof where, "lights[%zu]", i);
    snprintf(c->elem, sizeof c->elem, "%s", where);
    e->obj = obj;
    e->scene_index = -1;
    if (!elm_json_is_object(obj))
        return errf(c, ELM_ERR_INVALID_SCENE, obj->offset, "%s: must be an object, not %s", where,
                    type_phrase(obj));
    if ((st = check_keys(c, obj, where, light_keys)) != ELM_OK)
        return st;

    const json_value *name = elm_json_get(obj, "name");
    if (!name)
        return errf(c, ELM_ERR_INVALID_SCENE, obj->offset, "%s: name is required", where);
    if (!elm_json_is_string(name))
        return errf(c, ELM_ERR_INVALID_SCENE, name->offset, "%s: name must be a string, not %s", where,
                    type_phrase(name));
    if (name->str_len == 0)
        return errf(c, ELM_ERR_INVALID_SCENE, name->offset, "%s: name must not be empty", where);
    if (strlen(name->str) != name->str_len)
        return errf(c, ELM_ERR_INVALID_SCENE, name->offset, "%s: name must not contain \\u0000", where);
    e->name = name->str;
    e->name_off = name->offset;
    char shown[80];
    display(name->str, name->str_len, shown, sizeof shown);
    snprintf(c->elem, sizeof c->elem, "%s \"%s\"", where, shown);
    memcpy(e->elem, c->elem, sizeof e->elem);

    const json_value *type = elm_json_get(obj, "type");
    if (type) {
        if (!elm_json_is_string(type))
            return errf(c, ELM_ERR_INVALID_SCENE, type->offset, "%s: type must be a string, not %s", c->elem,
                        type_phrase(type));
        static const elm_light_type types[3] = { ELM_LIGHT_POINT, ELM_LIGHT_SPOT, ELM_LIGHT_DIRECTIONAL };
        for (int k = 0; k < 3 && !e->has_type; k++)
            if (strcmp(type->str, type_name(types[k])) == 0 && strlen(type_name(types[k])) == type->str_len) {
                e->has_type = 1;
                e->type = types[k];
            }
        if (!e->has_type) {
            char d[80];
            display(type->str, type->str_len, d, sizeof d);
            return errf(c, ELM_ERR_INVALID_SCENE, type->offset,
                        "%s: type \"%s\" is not one of \"point\", \"spot\", \"directional\"", c->elem, d);
        }
        e->type_off = type->offset;
    }

    if ((st = get_vec3(c, obj, "color", "color", &e->color)) != ELM_OK)
        return st;
    if (e->color.has && !color_ok(e->color.v))
        return errf(c, ELM_ERR_INVALID_SCENE, e->color.off, "%s: color must be 3 finite numbers >= 0", c->elem);

    if ((st = get_number(c, obj, "intensity", "intensity", &e->intensity)) != ELM_OK)
        return st;
    if (e->intensity.has && !(float_ok(e->intensity.v) && e->intensity.v >= 0))
        return errf(c, ELM_ERR_INVALID_SCENE, e->intensity.off,
                    "%s: intensity must be a finite number >= 0, not %s", c->elem,
                    num_at(c, e->intensity.off).s);

    const json_value *range = elm_json_get(obj, "range");
    if (range) {
        e->range_off = range->offset;
        if (elm_json_is_null(range)) {
            e->range_state = 2;
        } else if (elm_json_is_number(range)) {
            if (!(float_ok(range->number) && (float)range->number > 0))
                return errf(c, ELM_ERR_INVALID_SCENE, range->offset,
                            "%s: range must be > 0 (or null for infinite), not %s", c->elem,
                            num_at(c, range->offset).s);
            e->range_state = 1;
            e->range = range->number;
        } else {
            return errf(c, ELM_ERR_INVALID_SCENE, range->offset, "%s: range must be a number or null, not %s",
                        c->elem, type_phrase(range));
        }
    }

    const json_value *spot = get_object(c, obj, "spot", "spot", &st);
    if (st != ELM_OK)
        return st;
    if (spot) {
        char path[48];
        snprintf(path, sizeof path, "%s.spot", where);
        if ((st = check_keys(c, spot, path, spot_keys)) != ELM_OK)
            return st;
        e->has_spot = 1;
        e->spot_off = spot->offset;
        if ((st = get_number(c, spot, "outerConeAngle", "spot.outerConeAngle", &e->outer)) != ELM_OK)
            return st;
        if (e->outer.has && !(e->outer.v > 0 && (float)e->outer.v > 0 && e->outer.v <= M_PI / 2))
            return errf(c, ELM_ERR_INVALID_SCENE, e->outer.off,
                        "%s: spot.outerConeAngle must be in (0, pi/2], not %s", c->elem,
                        num_at(c, e->outer.off).s);
        if ((st = get_number(c, spot, "innerConeAngle", "spot.innerConeAngle", &e->inner)) != ELM_OK)
            return st;
        if (e->inner.has && !(e->inner.v >= 0 && e->inner.v <= M_PI / 2))
            return errf(c, ELM_ERR_INVALID_SCENE, e->inner.off,
                        "%s: spot.innerConeAngle must be in [0, outerConeAngle], not %s", c->elem,
                        num_at(c, e->inner.off).s);
    }

    if ((st = get_vec3(c, obj, "position", "position", &e->position)) != ELM_OK)
        return st;
    /* Beyond float range nothing can be rendered, and the clip-plane
     * arithmetic of elm_bake_params_resolve overflows to infinite planes
     * (found by tests/fuzz/fuzz_lights: a spot at z = -1e308). */
    if (e->position.has && !(float_ok(e->position.v[0]) && float_ok(e->position.v[1]) && float_ok(e->position.v[2])))
        return errf(c, ELM_ERR_INVALID_SCENE, e->position.off,
                    "%s: position must hold numbers within +-3.4e38 (32-bit float range)", c->elem);
    if ((st = get_vec3(c, obj, "direction", "direction", &e->direction)) != ELM_OK)
        return st;
    if (e->direction.has) {
        double u[3];
        if (!normalize3(e->direction.v, u))
            return errf(c, ELM_ERR_INVALID_SCENE, e->direction.off, "%s: direction must not be zero-length",
                        c->elem);
    }
    if ((st = get_vec3(c, obj, "target", "target", &e->target)) != ELM_OK)
        return st;
    if (e->target.has && !(float_ok(e->target.v[0]) && float_ok(e->target.v[1]) && float_ok(e->target.v[2])))
        return errf(c, ELM_ERR_INVALID_SCENE, e->target.off,
                    "%s: target must hold numbers within +-3.4e38 (32-bit float range)", c->elem);
    if (e->target.has && e->direction.has) {
        const json_value *t = elm_json_get(obj, "target"), *d = elm_json_get(obj, "direction");
        const json_value *later = t->offset > d->offset ? t : d;
        return errf(c, ELM_ERR_INVALID_SCENE, later->key_offset, "%s: give direction or target, not both",
                    c->elem);
    }
    if ((st = get_vec3(c, obj, "up", "up", &e->up)) != ELM_OK)
        return st;
    if (e->up.has) {
        double u[3];
        if (!normalize3(e->up.v, u))
            return errf(c, ELM_ERR_INVALID_SCENE, e->up.off, "%s: up must not be zero-length", c->elem);
    }

    if ((st = parse_texture(c, obj, e)) != ELM_OK)
        return st;

    const json_value *bake = get_object(c, obj, "bake", "bake", &st);
    if (st != ELM_OK)
        return st;
    if (bake) {
        char path[48];
        snprintf(path, sizeof path, "%s.bake", where);
        if ((st = parse_bake(c, bake, path, &e->bake)) != ELM_OK)
            return st;
    }
    return ELM_OK;
}

/* Builds the final light of an entry from the scene light it overrides (or
 * from glTF's defaults) and checks what depends on more than one member. */
static elm_status resolve(ctx *c, entry *e, const elm_light *base, const bake_spec *defaults)
{
    elm_light *l = &e->light;
    snprintf(c->elem, sizeof c->elem, "%s", e->elem);
    if (base) {
        *l = *base;
    } else {
        memset(l, 0, sizeof *l);
        l->name = NULL;        /* set on commit */
        l->color[0] = l->color[1] = l->color[2] = 1.0f;
        l->intensity = 1.0f;
        l->range = 0.0f;
        l->inner_cone = 0.0f;
        l->outer_cone = (float)(M_PI / 4);
        l->direction[2] = -1.0;
        l->up[1] = 1.0;
        if (!e->has_type)
            return errf(c, ELM_ERR_INVALID_SCENE, e->obj->offset,
                        "%s: type is required for a new light (no scene light has this name)", c->elem);
    }
    elm_light_type old_type = base ? base->type : ELM_LIGHT_NONE;
    /* The scene light's texture stays unless "texture" is given (a new one
     * or null) or the type changes (a texture means another projection
     * for another type): then textureScale and textureExtent are this
     * entry's too. */
    int keep_cookie = base && base->cookie && !e->tex_state && !(e->has_type && e->type != old_type);
    if (!keep_cookie) {
        l->cookie = ELM_COOKIE_NONE;
        memset(l->cookie_images, 0, sizeof l->cookie_images);
        memset(l->cookie_scale, 0, sizeof l->cookie_scale);
        memset(l->cookie_extent, 0, sizeof l->cookie_extent);
        l->cookie_name = NULL;
        l->cookie_digest = 0;
    }
    if (e->has_type) {
        l->type = e->type;
        if (e->type == ELM_LIGHT_SPOT && old_type != ELM_LIGHT_SPOT) {
            /* the cone of a light that was no spot means nothing */
            l->inner_cone = 0.0f;
            l->outer_cone = (float)(M_PI / 4);
        }
    }
    const char *tn = type_name(l->type);

    /* placement: position */
    int position_known = e->position.has || (base && old_type != ELM_LIGHT_DIRECTIONAL);
    if (e->position.has)
        memcpy(l->position, e->position.v, sizeof l->position);
    if (l->type != ELM_LIGHT_DIRECTIONAL && !position_known) {
        if (base)
            return errf(c, ELM_ERR_INVALID_SCENE, e->type_off,
                        "%s: position is required: the scene light was directional and has none", c->elem);
        return errf(c, ELM_ERR_INVALID_SCENE, e->obj->offset, "%s: position is required for a new %s light",
                    c->elem, tn);
    }

    /* direction */
    int direction_changed = 0;
    if (e->direction.has) {
        normalize3(e->direction.v, l->direction);   /* non-zero: checked in parse_entry */
        direction_changed = 1;
    } else if (e->target.has) {
        if (!position_known)
            return errf(c, ELM_ERR_INVALID_SCENE, e->target.off,
                        "%s: target needs a position (none given, and the light has none)", c->elem);
        double d[3] = { e->target.v[0] - l->position[0], e->target.v[1] - l->position[1],
                        e->target.v[2] - l->position[2] };
        if (d[0] == 0 && d[1] == 0 && d[2] == 0)
            return errf(c, ELM_ERR_INVALID_SCENE, e->target.off, "%s: target equals position", c->elem);
        if (!normalize3(d, l->direction))
            return errf(c, ELM_ERR_INVALID_SCENE, e->target.off, "%s: target - position is not finite",
                        c->elem);
        direction_changed = 1;
    } else if (!base && l->type != ELM_LIGHT_POINT) {
        return errf(c, ELM_ERR_INVALID_SCENE, e->obj->offset,
                    "%s: direction or target is required for a new %s light", c->elem, tn);
    }

    /* up */
    if (e->up.has) {
        double u[3];
        normalize3(e->up.v, u);
        if (parallel3(l->direction, u))
            return errf(c, ELM_ERR_INVALID_SCENE, e->up.off, "%s: up is parallel to direction", c->elem);
        orthogonalize(l->direction, u, l->up);
    } else if (direction_changed || !base) {
        double u[3];
        if (base && normalize3(base->up, u) && !parallel3(l->direction, u))
            orthogonalize(l->direction, u, l->up);
        else
            default_up(l->direction, l->up);
    }

    /* photometry */
    if (e->color.has)
        for (int k = 0; k < 3; k++)
            l->color[k] = (float)e->color.v[k];
    if (e->intensity.has)
        l->intensity = (float)e->intensity.v;
    if (e->range_state == 1) {
        if (l->type == ELM_LIGHT_DIRECTIONAL)
            return errf(c, ELM_ERR_INVALID_SCENE, e->range_off,
                        "%s: range is not allowed for a directional light", c->elem);
        l->range = (float)e->range;
    } else if (e->range_state == 2) {
        l->range = 0.0f;
    }
    if (e->has_spot) {
        if (l->type != ELM_LIGHT_SPOT)
            return errf(c, ELM_ERR_INVALID_SCENE, e->spot_off,
                        "%s: spot is only allowed for spot lights (this is a %s light)", c->elem, tn);
        if (e->outer.has)
            l->outer_cone = (float)e->outer.v;
        if (e->inner.has)
            l->inner_cone = (float)e->inner.v;
        if (!(l->inner_cone <= l->outer_cone))
            return errf(c, ELM_ERR_INVALID_SCENE, e->inner.has ? e->inner.off : e->outer.off,
                        "%s: spot.innerConeAngle (%g) must not exceed spot.outerConeAngle (%g)", c->elem,
                        (double)l->inner_cone, (double)l->outer_cone);
    }

    /* the projected texture */
    int has_cookie = keep_cookie || e->tex_state == 1;
    if (e->tex_state == 1) {
        if (elm_json_is_array(e->tex) && l->type != ELM_LIGHT_POINT)
            return errf(c, ELM_ERR_INVALID_SCENE, e->tex->offset,
                        "%s: texture: six images (a cube) are for point lights only; a %s light takes one image",
                        c->elem, tn);
        l->cookie = l->type != ELM_LIGHT_POINT ? ELM_COOKIE_PROJECT
                    : elm_json_is_array(e->tex) ? ELM_COOKIE_CUBE : ELM_COOKIE_EQUIRECT;
        l->cookie_scale[0] = l->cookie_scale[1] = l->cookie_scale[2] = 1.0f;
    }
    if (!has_cookie && (e->tex_scale.has || e->tex_extent[0].has))
        return errf(c, ELM_ERR_INVALID_SCENE, e->tex_scale.has ? e->tex_scale.off : e->tex_extent_off,
                    "%s: %s needs a texture (this light has none)", c->elem,
                    e->tex_scale.has ? "textureScale" : "textureExtent");
    if (e->tex_scale.has)
        for (int k = 0; k < 3; k++)
            l->cookie_scale[k] = (float)e->tex_scale.v[k];
    if (e->tex_extent[0].has && l->type != ELM_LIGHT_DIRECTIONAL)
        return errf(c, ELM_ERR_INVALID_SCENE, e->tex_extent_off,
                    "%s: textureExtent is for directional lights only (a %s light's texture covers %s)", c->elem, tn,
                    l->type == ELM_LIGHT_SPOT ? "its cone" : "all directions");
    if (e->tex_extent[0].has) {
        l->cookie_extent[0] = e->tex_extent[0].v;
        l->cookie_extent[1] = e->tex_extent[1].v;
    }
    if (has_cookie && l->type == ELM_LIGHT_DIRECTIONAL && !(l->cookie_extent[0] > 0 && l->cookie_extent[1] > 0))
        return errf(c, ELM_ERR_INVALID_SCENE, e->tex_state == 1 ? e->tex->offset : e->obj->offset,
                    "%s: a directional light's texture needs textureExtent [width, height] in metres", c->elem);

    /* bake: near/far may now come from two places */
    bake_spec m;
    bake_merge(defaults, &e->bake, &m);
    if (m.near_plane.has && m.far_plane.has && (e->bake.near_plane.has || e->bake.far_plane.has) &&
        !(m.far_plane.v > m.near_plane.v))
        return errf(c, ELM_ERR_INVALID_SCENE, e->bake.far_plane.has ? m.far_plane.off : m.near_plane.off,
                    "%s: bake.far (%s) must be greater than bake.near (%s; one of them from defaults.bake)",
                    c->elem, num_at(c, m.far_plane.off).s, num_at(c, m.near_plane.off).s);
    return ELM_OK;
}

/* ------------------------------------------------------------ the file */

elm_status elm_file_read(const char *path, uint64_t max_bytes, int nofollow, char **out, size_t *out_len,
                         elm_error *err)
{
    *out = NULL;
    *out_len = 0;
    /* O_NONBLOCK: opening a FIFO must not wait for a writer. */
    int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY | (nofollow ? O_NOFOLLOW : 0));
    if (fd < 0)
        return elm_errorf(err, ELM_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
    struct stat st;
    if (fstat(fd, &st) != 0) {
        int e = errno;
        close(fd);
        return elm_errorf(err, ELM_ERR_IO, "%s: cannot stat: %s", path, strerror(e));
    }
    if (!S_ISREG(st.st_mode)) {
        close(fd);
        return elm_errorf(err, ELM_ERR_IO, "%s: %s", path,
                         S_ISDIR(st.st_mode) ? "is a directory" : "not a regular file");
    }
    if (st.st_size < 0 || (uint64_t)st.st_size > max_bytes || (uint64_t)st.st_size >= SIZE_MAX) {
        close(fd);
        return elm_errorf(err, ELM_ERR_LIMIT, "%s: %lld bytes, more than the limit of %llu", path,
                         (long long)st.st_size, (unsigned long long)max_bytes);
    }
    size_t size = (size_t)st.st_size, n = 0;
    char *buf = malloc(size + 1);
    if (!buf) {
        close(fd);
        return elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", path);
    }
    while (n < size) {
        ssize_t r = read(fd, buf + n, size - n);
        if (r < 0 && errno == EINTR)
            continue;
        if (r < 0) {
            int e = errno;
            free(buf);
            close(fd);
            return elm_errorf(err, ELM_ERR_IO, "%s: read error: %s", path, strerror(e));
        }
        if (r == 0)
            break;              /* shrank while we read: take what is there */
        n += (size_t)r;
    }
    close(fd);
    buf[n] = '\0';
    *out = buf;
    *out_len = n;
    return ELM_OK;
}

/* ------------------------------------------------------------ textures */

/* Why a texture path may not be used, or NULL: it must name a file inside
 * the light file's folder, as the glTF loader's URIs must stay inside the
 * asset's (gltf_io.c), but it is a path, not a URI: no schemes, no
 * percent-escapes. Symbolic links leading out are caught by load_cookie. */
static const char *cookie_path_problem(const char *s, size_t n)
{
    if (n == 0)
        return "is empty";
    if (memchr(s, 0, n))
        return "contains \\u0000";
    if (s[0] == '/')
        return "is an absolute path (texture paths are relative to the light file's folder)";
    const char *seg = s, *last = s;
    for (;;) {
        const char *end = strchr(seg, '/');
        size_t sl = end ? (size_t)(end - seg) : strlen(seg);
        if (sl == 2 && seg[0] == '.' && seg[1] == '.')
            return "contains a '..' segment (texture paths must stay inside the light file's folder)";
        last = seg;
        if (!end)
            break;
        seg = end + 1;
    }
    if (last[0] == 0 || (last[0] == '.' && last[1] == 0))
        return "names a directory, not a file";
    return NULL;
}

static uint64_t fnv1a(uint64_t h, const void *data, size_t n)
{
    const unsigned char *p = data;
    for (size_t i = 0; i < n; i++)
        h = (h ^ p[i]) * 0x100000001b3ULL;
    return h;
}

/* Reads and decodes one texture file (string v, `what` is "texture" or
 * "texture[k]") of entry e into *out, inside the folder dir (a realpath),
 * within what is left of the texture and memory budgets (b->used: the cost
 * of the textures so far, elm_texture_cost). */
static elm_status load_cookie(ctx *c, entry *e, const json_value *v, const char *what, const char *dir,
                              const elm_image_budget *b, elm_image *out)
{
    const elm_limits *lim = b->lim;
    uint64_t *used = b->used, *digest = b->digest;
    char shown[80];
    elm_error msg = { 0 };
    display(v->str, v->str_len, shown, sizeof shown);
    const char *why = cookie_path_problem(v->str, v->str_len);
    if (why)
        return errf(c, ELM_ERR_INVALID_SCENE, v->offset, "%s: %s '%s' %s", e->elem, what, shown, why);
    size_t dl = strlen(dir);
    char *full = malloc(dl + v->str_len + 2);
    if (!full)
        return errf(c, ELM_ERR_OUT_OF_MEMORY, v->offset, "%s: %s: out of memory", e->elem, what);
    snprintf(full, dl + v->str_len + 2, "%s/%s", dir, v->str);
    char *real = realpath(full, NULL);
    int e_no = errno;
    free(full);
    if (!real)
        return errf(c, ELM_ERR_IO, v->offset, "%s: %s '%s': cannot open: %s", e->elem, what, shown, strerror(e_no));
    int root = dl == 1 && dir[0] == '/';
    if (!root && !(strncmp(real, dir, dl) == 0 && real[dl] == '/')) {
        display(real, strlen(real), msg.message, 80);
        free(real);
        return errf(c, ELM_ERR_INVALID_SCENE, v->offset, "%s: %s '%s' resolves to %s, outside the light file's folder",
                    e->elem, what, shown, msg.message);
    }
    char *bytes = NULL;
    size_t size = 0;
    elm_status st = elm_file_read(real, lim->max_file_bytes, 1, &bytes, &size, &msg);
    free(real);
    if (st != ELM_OK)
        return errf(c, st, v->offset, "%s: %s '%s': %s", e->elem, what, shown, msg.message);
    *digest = fnv1a(*digest, bytes, size);
    /* the same budgets as a glTF's textures: what the images cost once
     * loaded against max_texture_bytes, and against what is left of
     * max_memory_bytes with what decoding takes (image.c) */
    elm_limits l = *lim;
    uint64_t tex_left = lim->max_texture_bytes > *used ? lim->max_texture_bytes - *used : 0;
    uint64_t mem_left = lim->max_memory_bytes > *used ? lim->max_memory_bytes - *used : 0;
    l.max_texture_bytes = (tex_left < mem_left ? tex_left : mem_left) ? (tex_left < mem_left ? tex_left : mem_left) : 1;
    l.max_memory_bytes = mem_left ? mem_left : 1;
    int exr = size >= 4 && memcmp(bytes, "\x76\x2f\x31\x01", 4) == 0;
    if (exr) {
        /* OpenEXR: linear floats (HDR), through the same decoder and
         * limits as an environment (elm_image_decode_float); pixels
         * gets its sRGB 8-bit encoding for code that reads 8 bits */
        memset(out, 0, sizeof *out);
        st = elm_image_decode_float(bytes, size, &l, &out->width, &out->height, &out->hdr, &msg);
        if (st == ELM_OK && !(out->pixels = malloc((size_t)out->width * out->height * 4))) {
            free(out->hdr);
            out->hdr = NULL;
            elm_errorf(&msg, ELM_ERR_OUT_OF_MEMORY, "out of memory");
            st = ELM_ERR_OUT_OF_MEMORY;
        }
        if (st == ELM_OK)
            for (size_t i = 0; i < (size_t)out->width * out->height * 4; i++) {
                double f = out->hdr[i] < 0 ? 0 : out->hdr[i] > 1 ? 1 : out->hdr[i];
                if (i % 4 != 3)
                    f = f <= 0.0031308 ? 12.92 * f : 1.055 * pow(f, 1 / 2.4) - 0.055;
                out->pixels[i] = (uint8_t)(f * 255.0 + 0.5);
            }
    } else {
        st = elm_image_decode(bytes, size, &l, out, &msg);
    }
    free(bytes);
    if (st != ELM_OK)
        return errf(c, st, v->offset, "%s: %s '%s': %s%s", e->elem, what, shown, msg.message,
                    st == ELM_ERR_LIMIT && *used ? " (the scene's textures and the light textures before this one "
                                                   "count too)" : "");
    *used += exr ? elm_texture_float_cost(out->width, out->height) : elm_texture_cost(out->width, out->height);
    return ELM_OK;
}

/* Reads every texture the file names, after the file itself was found
 * valid; decoded images stay in the entries until the commit. */
static elm_status load_cookies(ctx *c, entry *ents, size_t n, const elm_scene *scene, const elm_limits *lim)
{
    char *dir = NULL;
    uint64_t used = 0;
    for (uint32_t i = 0; i < scene->image_count; i++)
        used += elm_texture_cost(scene->images[i].width, scene->images[i].height);
    elm_status st = ELM_OK;
    for (size_t i = 0; i < n && st == ELM_OK; i++) {
        entry *e = &ents[i];
        if (e->tex_state != 1)
            continue;
        if (!dir) {
            size_t pl = strlen(c->path);
            char *d = malloc(pl + 2);
            if (!d)
                return elm_errorf(c->err, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", c->path);
            memcpy(d, c->path, pl + 1);
            char *slash = strrchr(d, '/');
            if (!slash)
                strcpy(d, ".");
            else
                slash[slash == d] = 0;
            dir = realpath(d, NULL);
            int e_no = errno;
            free(d);
            if (!dir)
                return elm_errorf(c->err, ELM_ERR_IO, "%s: cannot resolve the light file's folder: %s",
                                 c->path, strerror(e_no));
        }
        int faces = elm_json_is_array(e->tex) ? 6 : 1;
        uint64_t digest = 0xcbf29ce484222325ull;
        size_t name_len = 1;
        const json_value *v = faces == 6 ? e->tex->child : e->tex;
        for (int k = 0; k < faces && st == ELM_OK; k++, v = v->next) {
            char what[16];
            snprintf(what, sizeof what, faces == 6 ? "texture[%d]" : "texture", k);
            st = load_cookie(c, e, v, what, dir, &(elm_image_budget){ .lim = lim, .used = &used, .digest = &digest },
                             &e->cookie[k]);
            name_len += v->str_len + 1;
            if (st == ELM_OK && faces == 6 && (e->cookie[k].width != e->cookie[k].height ||
                                               e->cookie[k].width != e->cookie[0].width)) {
                char shown[80];
                display(v->str, v->str_len, shown, sizeof shown);
                st = errf(c, ELM_ERR_INVALID_SCENE, v->offset,
                          "%s: %s '%s' is %ux%u: the six cube faces must be square and of one size (texture[0] is "
                          "%ux%u)", e->elem, what, shown, e->cookie[k].width, e->cookie[k].height,
                          e->cookie[0].width, e->cookie[0].height);
            }
        }
        if (st != ELM_OK)
            break;
        e->light.cookie_digest = digest;
        e->cookie_name = malloc(name_len);
        if (!e->cookie_name) {
            st = elm_errorf(c->err, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", c->path);
            break;
        }
        size_t o = 0;           /* the names, each NUL-terminated, then a NUL */
        v = faces == 6 ? e->tex->child : e->tex;
        for (int k = 0; k < faces; k++, v = v->next) {
            memcpy(e->cookie_name + o, v->str, v->str_len + 1);
            o += v->str_len + 1;
        }
        e->cookie_name[o] = 0;
    }
    free(dir);
    return st;
}

static int cmp_scene_light(const void *a, const void *b, const elm_light *lights)
{
    uint32_t x = *(const uint32_t *)a, y = *(const uint32_t *)b;
    const char *nx = lights[x].name ? lights[x].name : "", *ny = lights[y].name ? lights[y].name : "";
    int c = strcmp(nx, ny);
    return c ? c : (x < y ? -1 : x > y);
}

/* qsort has no context argument; sorting runs on index arrays through
 * these two small merge sorts instead of a global. */
static void sort_scene(uint32_t *idx, uint32_t *tmp, size_t n, const elm_light *lights)
{
    if (n < 2)
        return;
    size_t h = n / 2;
    sort_scene(idx, tmp, h, lights);
    sort_scene(idx + h, tmp, n - h, lights);
    size_t i = 0, j = h, k = 0;
    while (i < h && j < n)
        tmp[k++] = cmp_scene_light(&idx[i], &idx[j], lights) <= 0 ? idx[i++] : idx[j++];
    while (i < h)
        tmp[k++] = idx[i++];
    while (j < n)
        tmp[k++] = idx[j++];
    memcpy(idx, tmp, n * sizeof *idx);
}

static void sort_entries(size_t *idx, size_t *tmp, size_t n, const entry *ents)
{
    if (n < 2)
        return;
    size_t h = n / 2;
    sort_entries(idx, tmp, h, ents);
    sort_entries(idx + h, tmp, n - h, ents);
    size_t i = 0, j = h, k = 0;
    while (i < h && j < n) {
        int c = strcmp(ents[idx[i]].name, ents[idx[j]].name);
        tmp[k++] = (c < 0 || (c == 0 && idx[i] < idx[j])) ? idx[i++] : idx[j++];
    }
    while (i < h)
        tmp[k++] = idx[i++];
    while (j < n)
        tmp[k++] = idx[j++];
    memcpy(idx, tmp, n * sizeof *idx);
}

/* First scene light (lowest index) with this name, or -1. */
static int64_t find_scene_light(const uint32_t *sorted, size_t n, const elm_light *lights, const char *name)
{
    size_t lo = 0, hi = n;
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        const char *m = lights[sorted[mid]].name ? lights[sorted[mid]].name : "";
        if (strcmp(m, name) < 0)
            lo = mid + 1;
        else
            hi = mid;
    }
    if (lo < n && strcmp(lights[sorted[lo]].name ? lights[sorted[lo]].name : "", name) == 0)
        return sorted[lo];
    return -1;
}

static const char *const root_keys[] = { "defaults", "lights", NULL };
static const char *const defaults_keys[] = { "bake", NULL };

elm_status elm_lights_file_apply(const char *path, const elm_limits *limits, elm_scene *scene,
                                 elm_light_def **out_defs, elm_error *err)
{
    if (out_defs)
        *out_defs = NULL;
    elm_error_clear(err);
    if (!path || !scene || (scene->light_count && !scene->lights))
        return elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "%s: invalid argument",
                         path ? path : "(null)");

    elm_limits lim = elm_limits_or_defaults(limits);

    char *text = NULL;
    size_t len = 0;
    elm_status st = elm_file_read(path, lim.max_file_bytes, 0, &text, &len, err);
    if (st != ELM_OK)
        return st;

    ctx c;
    memset(&c, 0, sizeof c);
    c.path = path;
    c.text = text;
    c.len = len;
    c.err = err;

    json_doc doc;
    memset(&doc, 0, sizeof doc);
    entry *ents = NULL;
    uint32_t *sorted = NULL, *utmp = NULL;
    size_t *eidx = NULL, *etmp = NULL;
    elm_light *lights = NULL;
    elm_light_def *defs = NULL;
    size_t n_ents = 0, n_new = 0, total = 0, names_made = 0;

    {
        size_t off = 0;
        elm_error msg = { 0 };
        st = elm_json_parse(text, len, lim.max_json_depth, MAX_JSON_VALUES, &doc, &off, &msg);
        if (st != ELM_OK) {
            errf(&c, st, off, "%s", msg.message);
            goto out;
        }
    }

    const json_value *root = doc.root;
    if (!elm_json_is_object(root)) {
        st = errf(&c, ELM_ERR_INVALID_SCENE, root->offset, "the top level must be an object, not %s",
                  type_phrase(root));
        goto out;
    }
    if ((st = check_keys(&c, root, "top level", root_keys)) != ELM_OK)
        goto out;

    bake_spec defaults;
    memset(&defaults, 0, sizeof defaults);
    snprintf(c.elem, sizeof c.elem, "defaults");
    const json_value *dv = elm_json_get(root, "defaults");
    if (dv) {
        if (!elm_json_is_object(dv)) {
            st = errf(&c, ELM_ERR_INVALID_SCENE, dv->offset, "defaults must be an object, not %s",
                      type_phrase(dv));
            goto out;
        }
        if ((st = check_keys(&c, dv, "defaults", defaults_keys)) != ELM_OK)
            goto out;
        const json_value *db = get_object(&c, dv, "bake", "bake", &st);
        if (st != ELM_OK)
            goto out;
        if (db && (st = parse_bake(&c, db, "defaults.bake", &defaults)) != ELM_OK)
            goto out;
    }

    const json_value *lv = elm_json_get(root, "lights");
    if (lv && !elm_json_is_array(lv)) {
        st = errf(&c, ELM_ERR_INVALID_SCENE, lv->offset, "lights must be an array, not %s", type_phrase(lv));
        goto out;
    }
    n_ents = lv ? lv->count : 0;
    if (n_ents > MAX_LIGHT_ENTRIES) {
        st = errf(&c, ELM_ERR_LIMIT, lv->offset, "lights: more than %zu entries", MAX_LIGHT_ENTRIES);
        goto out;
    }
    if (n_ents) {
        ents = calloc(n_ents, sizeof *ents);
        eidx = malloc(n_ents * sizeof *eidx);
        etmp = malloc(n_ents * sizeof *etmp);
        if (!ents || !eidx || !etmp) {
            st = elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", path);
            goto out;
        }
    }
    {
        size_t i = 0;
        for (const json_value *v = lv ? lv->child : NULL; v; v = v->next, i++)
            if ((st = parse_entry(&c, v, i, &ents[i])) != ELM_OK)
                goto out;
    }

    /* names: unique within the file (the later one is reported) */
    for (size_t i = 0; i < n_ents; i++)
        eidx[i] = i;
    sort_entries(eidx, etmp, n_ents, ents);
    {
        /* sorted by (name, index): every later member of a run of equal
         * names is a repeat; report the one that comes first in the file */
        size_t worst = SIZE_MAX, first = 0;
        for (size_t k = 1; k < n_ents; k++)
            if (strcmp(ents[eidx[k - 1]].name, ents[eidx[k]].name) == 0 && eidx[k] < worst)
                worst = eidx[k];
        if (worst != SIZE_MAX) {
            for (size_t k = 0; k < worst; k++)
                if (strcmp(ents[k].name, ents[worst].name) == 0) {
                    first = k;
                    break;
                }
            st = errf(&c, ELM_ERR_INVALID_SCENE, ents[worst].name_off,
                      "%s: name already used by lights[%zu]", ents[worst].elem, first);
            goto out;
        }
    }

    /* match against the scene's lights */
    if (scene->light_count) {
        sorted = malloc(scene->light_count * sizeof *sorted);
        utmp = malloc(scene->light_count * sizeof *utmp);
        if (!sorted || !utmp) {
            st = elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", path);
            goto out;
        }
        for (uint32_t i = 0; i < scene->light_count; i++)
            sorted[i] = i;
        sort_scene(sorted, utmp, scene->light_count, scene->lights);
    }
    for (size_t i = 0; i < n_ents; i++) {
        entry *e = &ents[i];
        e->scene_index = find_scene_light(sorted, scene->light_count, scene->lights, e->name);
        if (e->scene_index < 0)
            n_new++;
        if ((st = resolve(&c, e, e->scene_index >= 0 ? &scene->lights[e->scene_index] : NULL, &defaults)) !=
            ELM_OK)
            goto out;
    }

    if ((st = load_cookies(&c, ents, n_ents, scene, &lim)) != ELM_OK)
        goto out;
    /* the textures' slots in scene->images, made now (count unchanged) */
    {
        size_t n_img = 0;
        for (size_t i = 0; i < n_ents; i++)
            if (ents[i].cookie_name) {
                int faces = ents[i].light.cookie == ELM_COOKIE_CUBE ? 6 : 1;
                for (int k = 0; k < faces; k++)
                    ents[i].light.cookie_images[k] = scene->image_count + (uint32_t)n_img++;
                ents[i].light.cookie_name = ents[i].cookie_name;
            }
        if (n_img) {
            if ((uint64_t)scene->image_count + n_img > UINT32_MAX) {
                st = elm_errorf(err, ELM_ERR_LIMIT, "%s: too many images", path);
                goto out;
            }
            elm_image *im = realloc(scene->images, (scene->image_count + n_img) * sizeof *im);
            if (!im) {
                st = elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", path);
                goto out;
            }
            scene->images = im;
        }
    }

    /* everything is valid: build the new arrays, then swap them in */
    total = (size_t)scene->light_count + n_new;
    if (total > UINT32_MAX || total > SIZE_MAX / sizeof(elm_light_def)) {
        st = elm_errorf(err, ELM_ERR_LIMIT, "%s: too many lights", path);
        goto out;
    }
    if (total) {
        lights = malloc(total * sizeof *lights);
        if (!lights || (out_defs && !(defs = calloc(total, sizeof *defs)))) {
            st = elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", path);
            goto out;
        }
        if (scene->light_count)     /* scene->lights may be NULL */
            memcpy(lights, scene->lights, scene->light_count * sizeof *lights);
        size_t k = scene->light_count;
        for (size_t i = 0; i < n_ents; i++) {
            entry *e = &ents[i];
            if (e->scene_index >= 0) {
                lights[e->scene_index] = e->light;
                continue;
            }
            lights[k] = e->light;
            lights[k].name = elm_scene_strdup(e->name);
            if (!lights[k].name) {
                st = elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", path);
                goto out;
            }
            names_made++;
            k++;
        }
        if (defs) {
            for (size_t j = 0; j < total; j++) {
                bake_spec m;
                bake_merge(&defaults, NULL, &m);
                defs[j].light = lights[j];
                bake_to_desc(&m, &defs[j].bake, &defs[j].format);
            }
            k = scene->light_count;
            for (size_t i = 0; i < n_ents; i++) {
                entry *e = &ents[i];
                size_t j = e->scene_index >= 0 ? (size_t)e->scene_index : k++;
                bake_spec m;
                bake_merge(&defaults, &e->bake, &m);
                bake_to_desc(&m, &defs[j].bake, &defs[j].format);
                defs[j].overrides = e->scene_index >= 0;
            }
        }
    }
    for (size_t i = 0; i < n_ents; i++) {
        entry *e = &ents[i];
        if (e->scene_index >= 0 && scene->lights[e->scene_index].cookie_name != e->light.cookie_name)
            free((char *)scene->lights[e->scene_index].cookie_name);     /* replaced or dropped */
        if (e->cookie_name) {
            int faces = e->light.cookie == ELM_COOKIE_CUBE ? 6 : 1;
            for (int k = 0; k < faces; k++) {
                scene->images[scene->image_count++] = e->cookie[k];
                e->cookie[k].pixels = NULL;
                e->cookie[k].hdr = NULL;
            }
            e->cookie_name = NULL;      /* the scene's now */
        }
    }
    free(scene->lights);
    scene->lights = lights;
    scene->light_count = (uint32_t)total;
    lights = NULL;
    names_made = 0;
    if (out_defs) {
        *out_defs = defs;
        defs = NULL;
    }
    st = ELM_OK;

out:
    if (lights) {
        for (size_t j = scene->light_count; j < scene->light_count + names_made; j++)
            free((char *)lights[j].name);
        free(lights);
    }
    free(defs);
    free(sorted);
    free(utmp);
    free(eidx);
    free(etmp);
    for (size_t i = 0; ents && i < n_ents; i++) {
        for (int k = 0; k < 6; k++) {
            free(ents[i].cookie[k].pixels);
            free(ents[i].cookie[k].hdr);
        }
        free(ents[i].cookie_name);
    }
    free(ents);
    elm_json_free(&doc);
    free(text);
    return st;
}
