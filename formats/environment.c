/* environment.c - elm_environment_load: the environment of elm-bake
 * --environment, one equirectangular image or six cube faces (EXR or
 * PNG, elm_image_decode_float), resampled to a cube with its mip chain. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "formats.h"
#include "gltf_internal.h"
#include "meta.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#define ENV_MAX_FACE 2048

static const char *const FACE_NAMES[6] = { "px", "nx", "py", "ny", "pz", "nz" };

/* One file, decoded; *digest takes its bytes. */
static elm_status load_one(const char *path, const elm_image_budget *b, uint32_t *w, uint32_t *h, float **px,
                           elm_error *err)
{
    const elm_limits *lim = b->lim;
    uint64_t *used = b->used, *digest = b->digest;
    elm_error msg = { 0 };
    char *bytes = NULL;
    size_t size = 0;
    elm_status st = elm_file_read(path, lim->max_file_bytes, 0, &bytes, &size, &msg);
    if (st != ELM_OK) {
        elm_errorf(err, st, "%s", msg.message);
        return st;
    }
    *digest = elm_gltf_fnv1a(*digest, bytes, size);
    elm_limits l = *lim;
    l.max_texture_bytes = lim->max_texture_bytes > *used ? lim->max_texture_bytes - *used : 1;
    l.max_memory_bytes = lim->max_memory_bytes > *used ? lim->max_memory_bytes - *used : 1;
    st = elm_image_decode_float(bytes, size, &l, w, h, px, &msg);
    free(bytes);
    if (st != ELM_OK) {
        elm_errorf(err, st, "%s: %s", path, msg.message);
        return st;
    }
    *used += elm_texture_float_cost(*w, *h);
    return ELM_OK;
}

/* Bilinear lookup of an equirectangular image (u wraps, v clamps). */
static void equirect_sample(const float *px, uint32_t w, uint32_t h, const double d[3], float out[3])
{
    double r = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    double u = 0.5 + atan2(d[0], -d[2]) / (2.0 * M_PI);
    double v = 0.5 - asin(fmax(-1.0, fmin(1.0, d[1] / r))) / M_PI;
    double x = u * w - 0.5, y = v * h - 0.5;
    double fx = floor(x), fy = floor(y);
    double ax = x - fx, ay = y - fy;
    long x0 = (long)fx, y0 = (long)fy;
    for (int k = 0; k < 3; k++)
        out[k] = 0.0f;
    for (int j = 0; j < 2; j++)
        for (int i = 0; i < 2; i++) {
            long xi = ((x0 + i) % (long)w + (long)w) % (long)w;
            long yi = y0 + j < 0 ? 0 : y0 + j >= (long)h ? (long)h - 1 : y0 + j;
            double wt = (i ? ax : 1.0 - ax) * (j ? ay : 1.0 - ay);
            const float *t = px + ((size_t)yi * w + (size_t)xi) * 4;
            for (int k = 0; k < 3; k++)
                out[k] += (float)(wt * t[k]);
        }
}

/* The direction of face f's texel centre (s, t in -1..1), GL's table. */
static void face_dir(int f, double sc, double tc, double d[3])
{
    switch (f) {
    case 0: d[0] = 1; d[1] = -tc; d[2] = -sc; break;
    case 1: d[0] = -1; d[1] = -tc; d[2] = sc; break;
    case 2: d[0] = sc; d[1] = 1; d[2] = tc; break;
    case 3: d[0] = sc; d[1] = -1; d[2] = -tc; break;
    case 4: d[0] = sc; d[1] = -tc; d[2] = 1; break;
    default: d[0] = -sc; d[1] = -tc; d[2] = -1; break;
    }
}

elm_status elm_environment_load(const char *spec, double scale, const elm_limits *limits, elm_environment **out,
                                elm_error *err)
{
    *out = NULL;
    elm_limits lim = limits ? *limits : (elm_limits){ 0 };
    elm_limits_resolve(&lim);
    if (!(scale >= 0) || !isfinite(scale)) {
        elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "%s: the environment scale must be finite and >= 0", spec);
        return ELM_ERR_INVALID_ARGUMENT;
    }
    elm_environment *env = calloc(1, sizeof *env);
    if (!env) {
        elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", spec);
        return ELM_ERR_OUT_OF_MEMORY;
    }
    snprintf(env->name, sizeof env->name, "%s", spec);
    uint64_t digest = 0xcbf29ce484222325ull, used = 0;
    elm_status st = ELM_OK;
    const char *pct = strstr(spec, "%s");
    if (pct && strstr(pct + 2, "%s")) {
        elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "%s: a cube's file pattern has one %%s (replaced by px, nx, py, ny, pz, nz)", spec);
        st = ELM_ERR_INVALID_ARGUMENT;
        goto fail;
    }
    if (pct) {
        uint32_t size = 0;
        for (int f = 0; f < 6 && st == ELM_OK; f++) {
            char path[4096];
            int n = snprintf(path, sizeof path, "%.*s%s%s", (int)(pct - spec), spec, FACE_NAMES[f], pct + 2);
            if (n < 0 || (size_t)n >= sizeof path) {
                elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "%s: file name too long", spec);
                st = ELM_ERR_INVALID_ARGUMENT;
                break;
            }
            uint32_t w = 0, h = 0;
            float *px = NULL;
            st = load_one(path, &(elm_image_budget){ .lim = &lim, .used = &used, .digest = &digest }, &w, &h, &px, err);
            if (st != ELM_OK)
                break;
            if (w != h || (f && w != size)) {
                elm_errorf(err, ELM_ERR_INVALID_SCENE, "%s: the face is %ux%u: the six cube faces must be square and of one size%s",
                           path, w, h, f ? " (as the first face)" : "");
                free(px);
                st = ELM_ERR_INVALID_SCENE;
                break;
            }
            if (!f) {
                size = w;
                env->size = size;
                env->level[0] = malloc((size_t)size * size * 18 * sizeof(float));
                if (!env->level[0]) {
                    free(px);
                    elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", spec);
                    st = ELM_ERR_OUT_OF_MEMORY;
                    break;
                }
            }
            float *dst = env->level[0] + (size_t)f * size * size * 3;
            for (size_t i = 0; i < (size_t)size * size; i++)
                for (int k = 0; k < 3; k++)
                    dst[3 * i + k] = (float)(px[4 * i + k] * scale);
            free(px);
        }
        if (st != ELM_OK)
            goto fail;
    } else {
        uint32_t w = 0, h = 0;
        float *px = NULL;
        st = load_one(spec, &(elm_image_budget){ .lim = &lim, .used = &used, .digest = &digest }, &w, &h, &px, err);
        if (st != ELM_OK)
            goto fail;
        uint32_t size = 1;
        while (size * 2 <= w / 4 && size * 2 <= ENV_MAX_FACE)
            size *= 2;
        env->size = size;
        env->level[0] = malloc((size_t)size * size * 18 * sizeof(float));
        if (!env->level[0]) {
            free(px);
            elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", spec);
            st = ELM_ERR_OUT_OF_MEMORY;
            goto fail;
        }
        for (int f = 0; f < 6; f++)
            for (uint32_t y = 0; y < size; y++)
                for (uint32_t x = 0; x < size; x++) {
                    double d[3];
                    face_dir(f, 2.0 * (x + 0.5) / size - 1.0, 2.0 * (y + 0.5) / size - 1.0, d);
                    float rgb[3];
                    equirect_sample(px, w, h, d, rgb);
                    float *t = env->level[0] + (((size_t)f * size + y) * size + x) * 3;
                    for (int k = 0; k < 3; k++)
                        t[k] = (float)(rgb[k] * scale);
                }
        free(px);
    }
    digest = elm_gltf_fnv1a(digest, &scale, sizeof scale);
    env->digest = digest;
    st = elm_environment_prefilter(env);
    if (st != ELM_OK) {
        elm_errorf(err, st, "%s: out of memory", spec);
        goto fail;
    }
    *out = env;
    return ELM_OK;
fail:
    elm_environment_destroy(env);
    return st;
}
