/* ref.c - the reference renderer: the final pass's quantity by ray casting
 * with Embree (see ref.h for the exact model). Nothing here comes from the
 * GL passes: the light model, the texture lookup, the material rules and
 * the visibility are written out again, in double precision except for the
 * triangles Embree holds (float, relative to the scene's centre).
 *
 * One Embree triangle geometry per (instance, primitive), flattened into
 * world space minus the centre. One context filter function applies the
 * glTF material rules to every candidate hit (one-sided culling, alpha
 * MASK holes) and, for shadow rays, skips the receiver's own triangle.
 */
#include <embree3/rtcore.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "../core/internal.h"
#include "ref.h"

/* Embree's packet accessors are C++ only; the layouts are documented. */
#define RAYN_DIR(r, N, i, k) (((const float *)(r))[(4 + (k)) * (N) + (i)])
#define HITN_U(h, N, i) (((const float *)(h))[3 * (N) + (i)])
#define HITN_V(h, N, i) (((const float *)(h))[4 * (N) + (i)])
#define HITN_PRIM(h, N, i) (((const unsigned *)(h))[5 * (N) + (i)])
#define HITN_GEOM(h, N, i) (((const unsigned *)(h))[6 * (N) + (i)])

typedef struct rgeom {
    const elm_primitive *prim;
    double wmat[9];             /* the world matrix's 3x3, row major (tangents) */
    const elm_material *mat;
    const float *verts;         /* Embree's vertex buffer: world - centre */
    const uint32_t *idx;
    double nmat[9];             /* normal matrix, row major */
    double sign;                /* +1, or -1 under a mirroring world matrix */
    int one_sided, alpha_test;
    float cutoff;
} rgeom;

struct elm_ref {
    const elm_scene *scene;
    elm_log log;
    int threads;
    RTCDevice device;
    RTCScene rtc;
    rgeom *geoms;
    uint32_t geom_count;
    double centre[3];
    double radius;
    double offset;              /* ELM_REF_NORMAL_OFFSET * radius */
};

typedef struct rctx {
    struct RTCIntersectContext ctx;     /* first: Embree hands it back */
    const elm_ref *ref;
    int shadow;
    unsigned skip_geom, skip_prim;
} rctx;

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* ------------------------------------------------------------ textures */

static float srgb_lut[256];
static pthread_once_t srgb_once = PTHREAD_ONCE_INIT;

static void srgb_init(void)
{
    for (int i = 0; i < 256; i++) {
        double c = i / 255.0;
        srgb_lut[i] = (float)(c <= 0.04045 ? c / 12.92 : pow((c + 0.055) / 1.055, 2.4));
    }
}

/* Integer texel coordinate under a GL wrap mode. */
static int wrap_coord(int i, int n, elm_wrap w)
{
    if (w == ELM_WRAP_CLAMP)
        return i < 0 ? 0 : i >= n ? n - 1 : i;
    if (w == ELM_WRAP_MIRROR) {
        int period = 2 * n;
        int m = i % period;
        if (m < 0)
            m += period;
        return m < n ? m : period - 1 - m;
    }
    int m = i % n;
    return m < 0 ? m + n : m;
}

/* RGB sRGB-decoded (colours), or linear (data: normals, metallic-roughness,
 * occlusion); A linear */
static void texel(const elm_image *im, int x, int y, int linear, double out[4])
{
    if (im->hdr) {              /* linear floats (an EXR light texture) */
        const float *f = im->hdr + ((size_t)y * im->width + (size_t)x) * 4;
        for (int k = 0; k < 4; k++)
            out[k] = f[k];
        return;
    }
    const uint8_t *p = im->pixels + ((size_t)y * im->width + (size_t)x) * 4;
    for (int k = 0; k < 3; k++)
        out[k] = linear ? p[k] / 255.0 : srgb_lut[p[k]];
    out[3] = p[3] / 255.0;
}

/* Level-0 lookup at (already transformed) uv: bilinear between texel
 * centres, or nearest when the sampler magnifies with NEAREST. */
static void sample_image(const elm_image *im, const elm_texture *t, double u, double v, int linear, double out[4])
{
    int W = (int)im->width, H = (int)im->height;
    if (W <= 0 || H <= 0 || !im->pixels || !isfinite(u) || !isfinite(v)) {
        out[0] = out[1] = out[2] = out[3] = 1.0;
        return;
    }
    /* keep uv bounded before the float-to-int conversion */
    if (t->wrap_s != ELM_WRAP_CLAMP)
        u -= 2.0 * floor(u / 2.0);
    if (t->wrap_t != ELM_WRAP_CLAMP)
        v -= 2.0 * floor(v / 2.0);
    u = fmax(-2.0, fmin(3.0, u));
    v = fmax(-2.0, fmin(3.0, v));
    double x = u * W, y = v * H;
    if (t->mag_filter == ELM_FILTER_NEAREST) {
        int ix = wrap_coord((int)floor(x), W, t->wrap_s), iy = wrap_coord((int)floor(y), H, t->wrap_t);
        texel(im, ix, iy, linear, out);
        return;
    }
    x -= 0.5;
    y -= 0.5;
    double fx = floor(x), fy = floor(y);
    double ax = x - fx, ay = y - fy;
    int x0 = (int)fx, y0 = (int)fy;
    int xa = wrap_coord(x0, W, t->wrap_s), xb = wrap_coord(x0 + 1, W, t->wrap_s);
    int ya = wrap_coord(y0, H, t->wrap_t), yb = wrap_coord(y0 + 1, H, t->wrap_t);
    double c00[4], c10[4], c01[4], c11[4];
    texel(im, xa, ya, linear, c00);
    texel(im, xb, ya, linear, c10);
    texel(im, xa, yb, linear, c01);
    texel(im, xb, yb, linear, c11);
    for (int k = 0; k < 4; k++)
        out[k] = (1 - ay) * ((1 - ax) * c00[k] + ax * c10[k]) + ay * ((1 - ax) * c01[k] + ax * c11[k]);
}

static void sample(const elm_scene *s, int32_t tex, double u, double v, int linear, double out[4])
{
    sample_image(&s->images[s->textures[tex].image], &s->textures[tex], u, v, linear, out);
}

static void sample_ref(const elm_scene *s, const elm_texture_ref *tr, double u, double v, int linear,
                       double out[4])
{
    if (tr->texture < 0 || (uint32_t)tr->texture >= s->texture_count) {
        out[0] = out[1] = out[2] = out[3] = 1.0;
        return;
    }
    const float *m = tr->transform;
    double tu = m[0] * u + m[2] * v + m[4], tv = m[1] * u + m[3] * v + m[5];
    sample(s, tr->texture, tu, tv, linear, out);
}

void elm_ref_sample_texture(const elm_scene *scene, const elm_texture_ref *tr, const float uv[2],
                            float out_rgba[4])
{
    pthread_once(&srgb_once, srgb_init);
    double c[4];
    sample_ref(scene, tr, uv[0], uv[1], 0, c);
    for (int k = 0; k < 4; k++)
        out_rgba[k] = (float)c[k];
}

/* Attributes of a hit: interpolated with the barycentrics (u, v). */
static void interp(const float *a, int comps, const uint32_t *tri, double u, double v, double *out)
{
    double w0 = 1.0 - u - v;
    for (int k = 0; k < comps; k++)
        out[k] = w0 * a[tri[0] * comps + k] + u * a[tri[1] * comps + k] + v * a[tri[2] * comps + k];
}

/* base colour RGBA at a hit (factor * texture * COLOR_0) */
static void base_color(const elm_scene *s, const rgeom *g, const uint32_t *tri, double u, double v,
                       double out[4])
{
    const elm_material *m = g->mat;
    for (int k = 0; k < 4; k++)
        out[k] = m->base_color[k];
    const elm_texture_ref *tr = &m->base_color_texture;
    if (tr->texture >= 0 && tr->texcoord < 2 && g->prim->texcoords[tr->texcoord]) {
        double uv[2], c[4];
        interp(g->prim->texcoords[tr->texcoord], 2, tri, u, v, uv);
        sample_ref(s, tr, uv[0], uv[1], 0, c);
        for (int k = 0; k < 4; k++)
            out[k] *= c[k];
    }
    if (g->prim->colors) {
        double c[4];
        interp(g->prim->colors, 4, tri, u, v, c);
        for (int k = 0; k < 4; k++)
            out[k] *= c[k];
    }
}

/* A hit as the material lookups take it: triangle tri of g, at the
 * barycentrics (u, v). */
typedef struct tri_point {
    const elm_scene *s;
    const rgeom *g;
    const uint32_t *tri;
    double u, v;
} tri_point;

/* Texture tr of a hit, at its texcoord set: 1 and out when there is one,
 * else 0 (out untouched). */
static int hit_texture(const tri_point *p, const elm_texture_ref *tr, int linear, double out[4])
{
    const elm_scene *s = p->s;
    const rgeom *g = p->g;
    const uint32_t *tri = p->tri;
    double u = p->u, v = p->v;
    if (tr->texture < 0 || tr->texcoord > 1 || !g->prim->texcoords[tr->texcoord])
        return 0;
    double uv[2];
    interp(g->prim->texcoords[tr->texcoord], 2, tri, u, v, uv);
    sample_ref(s, tr, uv[0], uv[1], linear, out);
    return 1;
}

/* The glTF material at a hit (ELM_REF_BRDF_GLTF, see ref.h): the shading
 * normal n (in: the interpolated one, facing the camera's side; out: with
 * the normal texture), metallic, roughness and the ambient occlusion. */
static void gltf_material(const tri_point *p, double back, double n[3], double *metal, double *rough, double *ao)
{
    const rgeom *g = p->g;
    const uint32_t *tri = p->tri;
    double u = p->u, v = p->v;
    const elm_material *m = g->mat;
    double c[4];
    *metal = m->metallic;
    *rough = m->roughness;
    if (hit_texture(p, &m->metallic_roughness_texture, 1, c)) {
        *metal *= c[2];
        *rough *= c[1];
    }
    *ao = 1.0;
    if (hit_texture(p, &m->occlusion_texture, 1, c))
        *ao = 1.0 + m->occlusion_strength * (c[0] - 1.0);
    if (!g->prim->tangents || !hit_texture(p, &m->normal_texture, 1, c))
        return;
    double tl[4], t[3], b[3], n0[3] = { back * n[0], back * n[1], back * n[2] };
    interp(g->prim->tangents, 4, tri, u, v, tl);
    for (int k = 0; k < 3; k++)
        t[k] = g->wmat[3 * k] * tl[0] + g->wmat[3 * k + 1] * tl[1] + g->wmat[3 * k + 2] * tl[2];
    double d = elm_dot3(t, n0);
    for (int k = 0; k < 3; k++)
        t[k] -= d * n0[k];
    if (!elm_normalize3(t))
        return;
    /* a mirroring instance turns the frame's handedness with it */
    double w = (tl[3] < 0 ? -1.0 : 1.0) * g->sign;
    elm_cross3(n0, t, b);
    double x = (2.0 * c[0] - 1.0) * m->normal_scale, y = (2.0 * c[1] - 1.0) * m->normal_scale, z = 2.0 * c[2] - 1.0;
    double nm[3];
    for (int k = 0; k < 3; k++)
        nm[k] = back * (t[k] * x + w * b[k] * y + n0[k] * z);
    if (elm_normalize3(nm))
        memcpy(n, nm, sizeof nm);
}

/* ------------------------------------------------------------ lights */

int elm_ref_light_at(const elm_light *l, const double p[3], double rgb[3], double dir[3], double *dist)
{
    double f = l->intensity;
    if (l->type == ELM_LIGHT_DIRECTIONAL) {
        for (int k = 0; k < 3; k++)
            dir[k] = -l->direction[k];
        *dist = INFINITY;
    } else {
        double L[3] = { l->position[0] - p[0], l->position[1] - p[1], l->position[2] - p[2] };
        double d = sqrt(elm_dot3(L, L));
        *dist = d;
        if (!(d > 0) || !isfinite(d))
            return 0;
        for (int k = 0; k < 3; k++)
            dir[k] = L[k] / d;
        if (l->range > 0) {
            if (!(d < l->range))
                return 0;
            double r = d / l->range, r4 = r * r * r * r;
            f *= (r4 < 1.0 ? 1.0 - r4 : 0.0);
        }
        f /= d * d;
        if (l->type == ELM_LIGHT_SPOT) {
            double cos_o = cos(l->outer_cone), cos_i = cos(l->inner_cone);
            double c = -elm_dot3(l->direction, dir);
            if (!(c > cos_o))
                return 0;
            double a = (c - cos_o) / fmax(1e-3, cos_i - cos_o);
            a = a > 1.0 ? 1.0 : a;
            f *= a * a;
        }
    }
    for (int k = 0; k < 3; k++)
        rgb[k] = l->color[k] * f;
    return 1;
}

/* The cube face a direction selects, as GL does (the largest |coordinate|,
 * ties to x then y), and its (u, v) in 0..1 from GL's table of (sc, tc):
 * +X (-z, -y), -X (z, -y), +Y (x, z), -Y (x, -z), +Z (x, -y), -Z (-x, -y).
 * -1 for the zero direction. Light textures and environments share it. */
static int cube_face_uv(const double d[3], double *u, double *v)
{
    double ax = fabs(d[0]), ay = fabs(d[1]), az = fabs(d[2]), ma, sc, tc;
    int f;
    if (ax >= ay && ax >= az) {
        f = d[0] >= 0 ? 0 : 1;
        ma = ax;
        sc = d[0] >= 0 ? -d[2] : d[2];
        tc = -d[1];
    } else if (ay >= az) {
        f = d[1] >= 0 ? 2 : 3;
        ma = ay;
        sc = d[0];
        tc = d[1] >= 0 ? d[2] : -d[2];
    } else {
        f = d[2] >= 0 ? 4 : 5;
        ma = az;
        sc = d[2] >= 0 ? d[0] : -d[0];
        tc = -d[1];
    }
    if (!(ma > 0))
        return -1;
    *u = 0.5 * (sc / ma + 1.0);
    *v = 0.5 * (tc / ma + 1.0);
    return f;
}

/* The projected texture, from its definition in elm.h (elm_cookie_type);
 * the GLSL of bake.c is the other implementation. */
void elm_ref_cookie(const elm_scene *s, const elm_light *l, const double p[3], double out_rgb[3])
{
    out_rgb[0] = out_rgb[1] = out_rgb[2] = 1.0;
    if (!l->cookie)
        return;
    pthread_once(&srgb_once, srgb_init);
    double frame[16], c[3];
    elm_mat4_look_dir(l->position, l->direction, l->up, frame);
    elm_mat4_transform_point(frame, p, c);
    elm_texture t = { 0, ELM_WRAP_CLAMP, ELM_WRAP_CLAMP, ELM_FILTER_LINEAR, ELM_FILTER_LINEAR };
    uint32_t image = l->cookie_images[0];
    double u, v;
    if (l->cookie == ELM_COOKIE_PROJECT && l->type == ELM_LIGHT_DIRECTIONAL) {
        u = 0.5 + c[0] / l->cookie_extent[0];
        v = 0.5 - c[1] / l->cookie_extent[1];
        t.wrap_s = t.wrap_t = ELM_WRAP_REPEAT;
    } else if (l->cookie == ELM_COOKIE_PROJECT) {
        double k = 1.0 / tan(l->outer_cone);
        if (!(-c[2] > 0)) {
            out_rgb[0] = out_rgb[1] = out_rgb[2] = 0.0;
            return;
        }
        u = 0.5 + 0.5 * c[0] * k / -c[2];
        v = 0.5 - 0.5 * c[1] * k / -c[2];
    } else if (l->cookie == ELM_COOKIE_CUBE) {
        int f = cube_face_uv(c, &u, &v);
        if (f < 0)
            return;
        image = l->cookie_images[f];
    } else {
        double r = sqrt(elm_dot3(c, c));
        if (!(r > 0))
            return;
        u = 0.5 + atan2(c[0], -c[2]) / (2.0 * M_PI);
        v = 0.5 - asin(fmax(-1.0, fmin(1.0, c[1] / r))) / M_PI;
        t.wrap_s = ELM_WRAP_REPEAT;
    }
    double rgba[4];
    sample_image(&s->images[image], &t, u, v, 0, rgba);
    for (int k = 0; k < 3; k++)
        out_rgb[k] = rgba[k] * l->cookie_scale[k];
}

/* One level's bilinear texel of face f at (u, v) in 0..1, edges clamped. */
static void env_bilinear(const elm_environment *env, uint32_t level, int f, double u, double v, double out[3])
{
    uint32_t sz = env->size >> level ? env->size >> level : 1;
    const float *face = env->level[level] + (size_t)f * sz * sz * 3;
    double x = u * sz - 0.5, y = v * sz - 0.5;
    double fx = floor(x), fy = floor(y), ax = x - fx, ay = y - fy;
    long x0 = (long)fx, y0 = (long)fy;
    out[0] = out[1] = out[2] = 0.0;
    for (int j = 0; j < 2; j++)
        for (int i = 0; i < 2; i++) {
            long xi = x0 + i, yi = y0 + j;
            xi = xi < 0 ? 0 : xi >= (long)sz ? (long)sz - 1 : xi;
            yi = yi < 0 ? 0 : yi >= (long)sz ? (long)sz - 1 : yi;
            double w = (i ? ax : 1.0 - ax) * (j ? ay : 1.0 - ay);
            const float *t = face + ((size_t)yi * sz + (size_t)xi) * 3;
            for (int k = 0; k < 3; k++)
                out[k] += w * t[k];
        }
}

void elm_ref_environment(const elm_environment *env, const double d[3], double lod, double out_rgb[3])
{
    out_rgb[0] = out_rgb[1] = out_rgb[2] = 0.0;
    double u, v;
    int f = cube_face_uv(d, &u, &v);
    if (f < 0)
        return;
    double top = (double)(env->levels - 1);
    lod = lod > 0 ? (lod < top ? lod : top) : 0.0;
    uint32_t l0 = (uint32_t)floor(lod);
    double a = lod - l0;
    env_bilinear(env, l0, f, u, v, out_rgb);
    if (a > 0 && l0 + 1 < env->levels) {
        double hi[3];
        env_bilinear(env, l0 + 1, f, u, v, hi);
        for (int k = 0; k < 3; k++)
            out_rgb[k] = (1.0 - a) * out_rgb[k] + a * hi[k];
    }
}

void elm_ref_reflection(const elm_environment *env, const double n[3], const double v[3], const elm_brdf_material *mat,
                        double occlusion, double out_rgb[3])
{
    const double *base = mat->base_color;
    const double metallic = mat->metallic, roughness = mat->roughness;
    out_rgb[0] = out_rgb[1] = out_rgb[2] = 0.0;
    double c = elm_dot3(n, v);
    if (!(c > 0))
        return;
    if (c > 1)
        c = 1;
    double r[3];
    for (int k = 0; k < 3; k++)
        r[k] = 2.0 * c * n[k] - v[k];
    double m = metallic < 0 ? 0 : metallic > 1 ? 1 : metallic;
    double e[3];
    elm_ref_environment(env, r, elm_environment_lod(env, roughness), e);
    double w = pow(1.0 - c, 5.0);
    for (int k = 0; k < 3; k++) {
        double f0 = 0.04 * (1.0 - m) + base[k] * m;
        out_rgb[k] = (f0 + (1.0 - f0) * w) * occlusion * e[k];
    }
}

/* ------------------------------------------------------------ build */

const char *elm_ref_backend(void)
{
    return "Embree " RTC_VERSION_STRING;
}

static void on_error(void *user, enum RTCError code, const char *msg)
{
    elm_ref *r = user;
    elm_logf(&r->log, 0, "Embree: error %d: %s", (int)code, msg ? msg : "");
}

/* The context filter: the material rules for every candidate hit. */
static void hit_filter(const struct RTCFilterFunctionNArguments *a)
{
    const rctx *c = (const rctx *)a->context;
    const elm_ref *r = c->ref;
    for (unsigned i = 0; i < a->N; i++) {
        if (a->valid[i] != -1)
            continue;
        unsigned gid = HITN_GEOM(a->hit, a->N, i), pid = HITN_PRIM(a->hit, a->N, i);
        if (gid >= r->geom_count) {
            a->valid[i] = 0;
            continue;
        }
        if (c->shadow && gid == c->skip_geom && pid == c->skip_prim) {
            a->valid[i] = 0;
            continue;
        }
        const rgeom *g = &r->geoms[gid];
        if (!g->one_sided && !g->alpha_test)
            continue;
        const uint32_t *tri = g->idx + 3 * (size_t)pid;
        if (g->one_sided) {
            const float *v0 = g->verts + 3 * (size_t)tri[0], *v1 = g->verts + 3 * (size_t)tri[1],
                        *v2 = g->verts + 3 * (size_t)tri[2];
            double e1[3] = { (double)v1[0] - v0[0], (double)v1[1] - v0[1], (double)v1[2] - v0[2] };
            double e2[3] = { (double)v2[0] - v0[0], (double)v2[1] - v0[1], (double)v2[2] - v0[2] };
            double n[3], d[3] = { RAYN_DIR(a->ray, a->N, i, 0), RAYN_DIR(a->ray, a->N, i, 1),
                                  RAYN_DIR(a->ray, a->N, i, 2) };
            elm_cross3(e1, e2, n);
            double s = g->sign * elm_dot3(n, d);
            /* primary: the ray must meet the front (s < 0); shadow: the
             * light, ahead along the ray, must see the front (s > 0) */
            if (c->shadow ? !(s > 0) : !(s < 0)) {
                a->valid[i] = 0;
                continue;
            }
        }
        if (g->alpha_test) {
            double bc[4];
            base_color(r->scene, g, tri, HITN_U(a->hit, a->N, i), HITN_V(a->hit, a->N, i), bc);
            if (bc[3] < g->cutoff)
                a->valid[i] = 0;
        }
    }
}

static int finite_f(const float *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return 0;
    return 1;
}

elm_status elm_ref_create(const elm_scene *s, const elm_ref_desc *desc, elm_ref **out, double *out_build)
{
    static const elm_ref_desc zero;
    if (!desc)
        desc = &zero;
    *out = NULL;
    double t0 = now();
    if (out_build)
        *out_build = 0;
    if (!s)
        return ELM_ERR_INVALID_ARGUMENT;
    pthread_once(&srgb_once, srgb_init);
    elm_ref *r = calloc(1, sizeof *r);
    if (!r)
        return ELM_ERR_OUT_OF_MEMORY;
    r->scene = s;
    r->log = desc->log;
    r->threads = elm_threads_resolve(desc->threads);
    if (r->threads > 256)
        r->threads = 256;

    /* Centre and radius from the vertices, in double. */
    double bmin[3], bmax[3];
    elm_scene_bounds(s, bmin, bmax);
    for (int k = 0; k < 3; k++)
        r->centre[k] = 0.5 * (bmin[k] + bmax[k]);
    uint32_t count = 0;
    for (uint32_t i = 0; i < s->instance_count; i++) {
        const elm_instance *in = &s->instances[i];
        if (in->mesh >= s->mesh_count) {
            elm_logf(&r->log, 0, "instance %u: mesh index out of range", i);
            free(r);
            return ELM_ERR_INVALID_SCENE;
        }
        for (int k = 0; k < 16; k++)
            if (!isfinite(in->world[k])) {
                elm_logf(&r->log, 0, "instance %u (\"%s\"): the world matrix is not finite", i,
                         in->node_name ? in->node_name : "");
                free(r);
                return ELM_ERR_INVALID_SCENE;
            }
        const elm_mesh *m = &s->meshes[in->mesh];
        for (uint32_t p = 0; p < m->primitive_count; p++) {
            const elm_primitive *pr = &m->primitives[p];
            if (pr->index_count < 3)
                continue;
            if (!finite_f(pr->positions, 3 * (size_t)pr->vertex_count)) {
                elm_logf(&r->log, 0, "mesh \"%s\" primitive %u: a vertex position is not finite",
                         m->name ? m->name : "", p);
                free(r);
                return ELM_ERR_INVALID_SCENE;
            }
            count++;
        }
    }
    r->geoms = calloc(count ? count : 1, sizeof *r->geoms);
    if (!r->geoms) {
        free(r);
        return ELM_ERR_OUT_OF_MEMORY;
    }
    char cfg[64];
    snprintf(cfg, sizeof cfg, "threads=%d", r->threads);
    r->device = rtcNewDevice(cfg);
    if (!r->device) {
        elm_logf(&r->log, 0, "Embree: cannot create a device (%s)", cfg);
        free(r->geoms);
        free(r);
        return ELM_ERR_UNSUPPORTED;
    }
    rtcSetDeviceErrorFunction(r->device, on_error, r);
    if (!rtcGetDeviceProperty(r->device, RTC_DEVICE_PROPERTY_FILTER_FUNCTION_SUPPORTED)) {
        elm_logf(&r->log, 0, "Embree was built without filter functions: the reference needs them");
        elm_ref_destroy(r);
        return ELM_ERR_UNSUPPORTED;
    }
    r->rtc = rtcNewScene(r->device);
    rtcSetSceneFlags(r->rtc, RTC_SCENE_FLAG_ROBUST | RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION);
    rtcSetSceneBuildQuality(r->rtc, RTC_BUILD_QUALITY_HIGH);

    double radius = 0.0;
    for (uint32_t i = 0; i < s->instance_count; i++) {
        const elm_instance *in = &s->instances[i];
        const double *W = in->world;
        /* normal matrix = inverse transpose of the 3x3 = cofactors / det */
        double a = W[0], b = W[4], c = W[8], d = W[1], e = W[5], f = W[9], g = W[2], h = W[6], k9 = W[10];
        double cof[9] = { e * k9 - f * h, -(d * k9 - f * g), d * h - e * g,
                          -(b * k9 - c * h), a * k9 - c * g, -(a * h - b * g),
                          b * f - c * e, -(a * f - c * d), a * e - b * d };
        double det = a * cof[0] + b * cof[1] + c * cof[2];
        const elm_mesh *m = &s->meshes[in->mesh];
        for (uint32_t p = 0; p < m->primitive_count; p++) {
            const elm_primitive *pr = &m->primitives[p];
            if (pr->index_count < 3)
                continue;
            rgeom *rg = &r->geoms[r->geom_count];
            rg->prim = pr;
            rg->mat = pr->material >= 0 && (uint32_t)pr->material < s->material_count
                          ? &s->materials[pr->material] : elm_material_default();
            for (int q = 0; q < 9; q++)
                rg->nmat[q] = det != 0 ? cof[q] / det : 0.0;
            for (int row = 0; row < 3; row++)
                for (int col = 0; col < 3; col++)
                    rg->wmat[3 * row + col] = W[4 * col + row];
            rg->sign = det < 0 ? -1.0 : 1.0;
            rg->one_sided = !rg->mat->double_sided;
            rg->alpha_test = rg->mat->alpha_mode != ELM_ALPHA_OPAQUE;
            rg->cutoff = rg->mat->alpha_mode == ELM_ALPHA_MASK ? rg->mat->alpha_cutoff : 0.5f;
            RTCGeometry geo = rtcNewGeometry(r->device, RTC_GEOMETRY_TYPE_TRIANGLE);
            uint32_t ntri = pr->index_count / 3;
            float *vb = rtcSetNewGeometryBuffer(geo, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                3 * sizeof(float), pr->vertex_count);
            uint32_t *ib = rtcSetNewGeometryBuffer(geo, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                   3 * sizeof(uint32_t), ntri);
            if (!vb || !ib) {
                rtcReleaseGeometry(geo);
                elm_ref_destroy(r);
                return ELM_ERR_OUT_OF_MEMORY;
            }
            for (uint32_t v = 0; v < pr->vertex_count; v++) {
                const float *lp = pr->positions + 3 * (size_t)v;
                double q[3], wp[3] = { lp[0], lp[1], lp[2] };
                elm_mat4_transform_point(W, wp, q);
                double rel2 = 0.0;
                for (int k = 0; k < 3; k++) {
                    double rel = q[k] - r->centre[k];
                    vb[3 * (size_t)v + k] = (float)rel;
                    rel2 += rel * rel;
                }
                if (rel2 > radius * radius)
                    radius = sqrt(rel2);
            }
            for (uint32_t t = 0; t < ntri; t++)
                for (int k = 0; k < 3; k++) {
                    uint32_t ix = pr->indices[3 * (size_t)t + k];
                    ib[3 * (size_t)t + k] = ix < pr->vertex_count ? ix : 0;
                }
            rg->verts = vb;
            rg->idx = ib;
            rtcCommitGeometry(geo);
            rtcAttachGeometryByID(r->rtc, geo, r->geom_count);
            rtcReleaseGeometry(geo);
            r->geom_count++;
        }
    }
    if (!isfinite(radius)) {
        elm_logf(&r->log, 0, "the scene's extent is not finite");
        elm_ref_destroy(r);
        return ELM_ERR_INVALID_SCENE;
    }
    r->radius = radius > 0 ? radius : 1.0;
    r->offset = ELM_REF_NORMAL_OFFSET * r->radius;
    rtcCommitScene(r->rtc);
    if (rtcGetDeviceError(r->device) != RTC_ERROR_NONE) {
        elm_ref_destroy(r);
        return ELM_ERR_OUT_OF_MEMORY;
    }
    elm_logf(&r->log, 3, "reference: %u geometries, centre (%g, %g, %g), radius %g, shadow offset %g",
             r->geom_count, r->centre[0], r->centre[1], r->centre[2], r->radius, r->offset);
    if (out_build)
        *out_build = now() - t0;
    *out = r;
    return ELM_OK;
}

void elm_ref_destroy(elm_ref *r)
{
    if (!r)
        return;
    if (r->rtc)
        rtcReleaseScene(r->rtc);
    if (r->device)
        rtcReleaseDevice(r->device);
    free(r->geoms);
    free(r);
}

/* ------------------------------------------------------------ render */

typedef struct camera_rays {
    double inv_view[16];
    int ortho;
    double p0, p5, p8, p9, p12, p13;   /* projection terms */
    double znear, zfar;                 /* view-space clip distances */
} camera_rays;

/* The primary ray of pixel (i, j) in world coordinates (dir unnormalised,
 * with view-space depth t along it) and its [tnear, tfar]. */
static void primary_ray(const camera_rays *c, uint32_t W, uint32_t H, uint32_t i, uint32_t j, double org[3],
                        double dir[3])
{
    double x = 2.0 * (i + 0.5) / W - 1.0, y = 1.0 - 2.0 * (j + 0.5) / H;
    double ov[3], dv[3];
    if (c->ortho) {
        ov[0] = (x - c->p12) / c->p0;
        ov[1] = (y - c->p13) / c->p5;
        ov[2] = 0.0;
        dv[0] = dv[1] = 0.0;
        dv[2] = -1.0;
    } else {
        ov[0] = ov[1] = ov[2] = 0.0;
        dv[0] = (x + c->p8) / c->p0;
        dv[1] = (y + c->p9) / c->p5;
        dv[2] = -1.0;
    }
    const double *M = c->inv_view;
    for (int k = 0; k < 3; k++) {
        org[k] = M[k] * ov[0] + M[4 + k] * ov[1] + M[8 + k] * ov[2] + M[12 + k];
        dir[k] = M[k] * dv[0] + M[4 + k] * dv[1] + M[8 + k] * dv[2];
    }
}

/* What the primary ray of a pixel found. */
typedef struct surf_hit {
    unsigned geom, prim;
    const rgeom *g;
    const uint32_t *tri;
    double u, v;
    double dir[3];              /* the primary ray's direction (world) */
    double pl[3];               /* the hit, relative to the centre */
    double ng[3];               /* geometric normal facing the camera */
    int ok_ng;                  /* ng is a unit vector (the triangle has an area) */
    double back;                /* -1: the camera sees the triangle's back */
} surf_hit;

/* Casts the primary ray of pixel (i, j): 1 and *h on geometry, 0 on the
 * background. */
static int primary_hit(const elm_ref *r, const camera_rays *cam, uint32_t W, uint32_t H, uint32_t i, uint32_t j,
                       surf_hit *h)
{
    double org[3];
    primary_ray(cam, W, H, i, j, org, h->dir);
    const double *dir = h->dir;
    rctx c;
    rtcInitIntersectContext(&c.ctx);
    c.ctx.filter = hit_filter;
    c.ref = r;
    c.shadow = 0;
    c.skip_geom = c.skip_prim = RTC_INVALID_GEOMETRY_ID;
    struct RTCRayHit rh;
    memset(&rh, 0, sizeof rh);
    rh.ray.org_x = (float)(org[0] - r->centre[0]);
    rh.ray.org_y = (float)(org[1] - r->centre[1]);
    rh.ray.org_z = (float)(org[2] - r->centre[2]);
    rh.ray.dir_x = (float)dir[0];
    rh.ray.dir_y = (float)dir[1];
    rh.ray.dir_z = (float)dir[2];
    rh.ray.tnear = (float)cam->znear;
    rh.ray.tfar = isfinite(cam->zfar) ? (float)cam->zfar : INFINITY;
    rh.ray.mask = 0xFFFFFFFFu;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(r->rtc, &c.ctx, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID || rh.hit.geomID >= r->geom_count)
        return 0;
    h->geom = rh.hit.geomID;
    h->prim = rh.hit.primID;
    h->g = &r->geoms[rh.hit.geomID];
    h->tri = h->g->idx + 3 * (size_t)rh.hit.primID;
    h->u = rh.hit.u;
    h->v = rh.hit.v;
    /* the hit on the very triangle Embree holds, in double */
    const float *v0 = h->g->verts + 3 * (size_t)h->tri[0], *v1 = h->g->verts + 3 * (size_t)h->tri[1],
                *v2 = h->g->verts + 3 * (size_t)h->tri[2];
    double e1[3], e2[3];
    for (int k = 0; k < 3; k++) {
        e1[k] = (double)v1[k] - v0[k];
        e2[k] = (double)v2[k] - v0[k];
        h->pl[k] = v0[k] + h->u * e1[k] + h->v * e2[k];
    }
    elm_cross3(e1, e2, h->ng);
    for (int k = 0; k < 3; k++)
        h->ng[k] *= h->g->sign;
    h->ok_ng = elm_normalize3(h->ng);
    h->back = elm_dot3(h->ng, dir) > 0 ? -1.0 : 1.0;    /* the camera sees the back */
    for (int k = 0; k < 3; k++)
        h->ng[k] *= h->back;
    return 1;
}

/* The visibility of light L at a primary hit (see ref.h): the mask byte,
 * and for a covered point the light's irradiance factor E and direction
 * ldir. One shadow ray (counted in *rays) when the point is covered and
 * faces the light: from the hit moved r->offset along ng, skipping the
 * hit's own triangle, to ELM_REF_LIGHT_GAP short of a positional light. */
static uint8_t light_mask(const elm_ref *r, const surf_hit *h, const elm_light *L, double E[3], double ldir[3],
                          uint64_t *rays)
{
    double pw[3] = { h->pl[0] + r->centre[0], h->pl[1] + r->centre[1], h->pl[2] + r->centre[2] };
    double dist;
    if (!elm_ref_light_at(L, pw, E, ldir, &dist))
        return ELM_MASK_UNCOVERED;
    if (L->cookie) {    /* the light's colour arriving at pw: every term uses E */
        double ck[3];
        elm_ref_cookie(r->scene, L, pw, ck);
        for (int k = 0; k < 3; k++)
            E[k] *= ck[k];
    }
    if (!h->ok_ng || !(elm_dot3(h->ng, ldir) > 0))
        return ELM_MASK_SHADOWED;       /* faces away from the light */
    rctx sc;
    rtcInitIntersectContext(&sc.ctx);
    sc.ctx.filter = hit_filter;
    sc.ref = r;
    sc.shadow = 1;
    sc.skip_geom = h->geom;
    sc.skip_prim = h->prim;
    struct RTCRay ray;
    memset(&ray, 0, sizeof ray);
    double so[3];
    for (int k = 0; k < 3; k++)
        so[k] = h->pl[k] + r->offset * h->ng[k];
    ray.org_x = (float)so[0];
    ray.org_y = (float)so[1];
    ray.org_z = (float)so[2];
    ray.dir_x = (float)ldir[0];
    ray.dir_y = (float)ldir[1];
    ray.dir_z = (float)ldir[2];
    ray.tnear = 0.0f;
    if (isfinite(dist)) {
        double lp[3] = { L->position[0] - r->centre[0], L->position[1] - r->centre[1],
                         L->position[2] - r->centre[2] };
        double dd[3] = { lp[0] - so[0], lp[1] - so[1], lp[2] - so[2] };
        ray.tfar = (float)(sqrt(elm_dot3(dd, dd)) * (1.0 - ELM_REF_LIGHT_GAP));
    } else {
        ray.tfar = INFINITY;
    }
    ray.mask = 0xFFFFFFFFu;
    rtcOccluded1(r->rtc, &sc.ctx, &ray);
    (*rays)++;
    return ray.tfar < 0 || ray.tfar == -INFINITY ? ELM_MASK_SHADOWED : ELM_MASK_LIT;
}

typedef struct render_job {
    const elm_ref *ref;
    const elm_ref_render_desc *d;
    camera_rays cam;
    float *pixels;
    uint8_t *const *masks;
    const elm_ref_surface *surf;
    const uint32_t *list;       /* elm_ref_masks_at: the pixels */
    size_t list_count;
    atomic_int next_row;
    atomic_ullong shadow_rays, covered;
    volatile int *cancel;
} render_job;

static void shade_pixel(render_job *jb, uint32_t i, uint32_t j, uint64_t *shadow_rays, uint64_t *covered)
{
    const elm_ref *r = jb->ref;
    const elm_scene *s = r->scene;
    const elm_ref_render_desc *d = jb->d;
    size_t o = (size_t)j * d->width + i;
    float *dst = jb->pixels + 4 * o;
    surf_hit hit;
    if (!primary_hit(r, &jb->cam, d->width, d->height, i, j, &hit)) {
        dst[0] = dst[1] = dst[2] = dst[3] = 0.0f;
        for (uint32_t l = 0; l < d->light_count; l++)
            if (jb->masks && jb->masks[l])
                jb->masks[l][o] = ELM_MASK_UNCOVERED;
        if (jb->surf) {
            if (jb->surf->hit) jb->surf->hit[o] = 0;
            if (jb->surf->position) memset(jb->surf->position + 3 * o, 0, 3 * sizeof(double));
            if (jb->surf->normal) memset(jb->surf->normal + 3 * o, 0, 3 * sizeof(float));
            if (jb->surf->diffuse) memset(jb->surf->diffuse + 3 * o, 0, 3 * sizeof(float));
            if (jb->surf->specular) memset(jb->surf->specular + 3 * o, 0, 3 * sizeof(float));
        }
        return;
    }
    (*covered)++;
    const rgeom *g = hit.g;
    const uint32_t *tri = hit.tri;
    double u = hit.u, v = hit.v;
    double ns[3];
    {
        double nl[3];
        interp(g->prim->normals, 3, tri, u, v, nl);
        for (int k = 0; k < 3; k++)
            ns[k] = hit.back * (g->nmat[3 * k] * nl[0] + g->nmat[3 * k + 1] * nl[1] + g->nmat[3 * k + 2] * nl[2]);
        if (!elm_normalize3(ns))
            memcpy(ns, hit.ng, sizeof ns);
    }
    double pw[3] = { hit.pl[0] + r->centre[0], hit.pl[1] + r->centre[1], hit.pl[2] + r->centre[2] };
    double albedo[4];
    base_color(s, g, tri, u, v, albedo);
    double rgb[3] = { 0, 0, 0 }, diffuse[3] = { 0, 0, 0 }, specular[3] = { 0, 0, 0 };
    int gltf = d->brdf == ELM_REF_BRDF_GLTF;
    double metal = 0, rough = 1, ao = 1, eye[3] = { -hit.dir[0], -hit.dir[1], -hit.dir[2] };
    if (gltf) {
        gltf_material(&(tri_point){ .s = s, .g = g, .tri = tri, .u = u, .v = v }, hit.back, ns, &metal, &rough, &ao);
        if (!elm_normalize3(eye))
            gltf = 0;
    }
    const elm_brdf_material pbr = { .base_color = { albedo[0], albedo[1], albedo[2] }, .metallic = metal,
                                    .roughness = rough };
    const elm_material *m = g->mat;
    double em[4] = { 1, 1, 1, 1 };
    const elm_texture_ref *et = &m->emissive_texture;
    if (et->texture >= 0 && et->texcoord < 2 && g->prim->texcoords[et->texcoord]) {
        double uv[2];
        interp(g->prim->texcoords[et->texcoord], 2, tri, u, v, uv);
        sample_ref(s, et, uv[0], uv[1], 0, em);
    }
    for (int k = 0; k < 3; k++) {
        rgb[k] += m->emissive[k] * em[k];
        if (d->base == ELM_BASE_AMBIENT)
            rgb[k] += d->ambient[k] * albedo[k] * ao;
        else if (d->base == ELM_BASE_UNLIT)
            rgb[k] += albedo[k];
    }

    for (uint32_t li = 0; li < d->light_count; li++) {
        double E[3], ldir[3];
        uint8_t mask = light_mask(r, &hit, d->lights[li], E, ldir, shadow_rays);
        if (mask == ELM_MASK_LIT) {
            double ndl = elm_dot3(ns, ldir);
            if (gltf) {
                double fd[3], fs[3];
                if (elm_brdf_gltf(ns, eye, ldir, &pbr, fd, fs))
                    for (int k = 0; k < 3; k++) {
                        double td = fd[k] * E[k] * ndl, ts = fs[k] * E[k] * ndl;
                        diffuse[k] += td;
                        specular[k] += ts;
                        rgb[k] += td + ts;
                    }
            } else if (ndl > 0) {
                for (int k = 0; k < 3; k++) {
                    double td = albedo[k] / M_PI * E[k] * ndl;
                    diffuse[k] += td;
                    rgb[k] += td;
                }
            }
        }
        if (mask == ELM_MASK_LIT && gltf && d->environment) {
            double refl[3];
            elm_ref_reflection(d->environment, ns, eye, &pbr, ao, refl);
            for (int k = 0; k < 3; k++)
                rgb[k] += refl[k];
        }
        if (jb->masks && jb->masks[li])
            jb->masks[li][o] = mask;
    }
    for (int k = 0; k < 3; k++)
        dst[k] = isfinite(rgb[k]) ? (float)rgb[k] : 0.0f;
    dst[3] = 1.0f;
    if (jb->surf && jb->surf->diffuse)
        for (int k = 0; k < 3; k++)
            jb->surf->diffuse[3 * o + k] = isfinite(diffuse[k]) ? (float)diffuse[k] : 0.0f;
    if (jb->surf && jb->surf->specular)
        for (int k = 0; k < 3; k++)
            jb->surf->specular[3 * o + k] = isfinite(specular[k]) ? (float)specular[k] : 0.0f;
    if (jb->surf) {
        if (jb->surf->hit) jb->surf->hit[o] = 1;
        if (jb->surf->position) memcpy(jb->surf->position + 3 * o, pw, sizeof pw);
        if (jb->surf->normal)
            for (int k = 0; k < 3; k++)
                jb->surf->normal[3 * o + k] = (float)hit.ng[k];
    }
}

static void *render_worker(void *arg)
{
    render_job *jb = arg;
    uint64_t rays = 0, cov = 0;
    for (;;) {
        if (jb->cancel && *jb->cancel)
            break;
        int y = atomic_fetch_add(&jb->next_row, 1);
        if (y >= (int)jb->d->height)
            break;
        for (uint32_t x = 0; x < jb->d->width; x++)
            shade_pixel(jb, x, (uint32_t)y, &rays, &cov);
    }
    atomic_fetch_add(&jb->shadow_rays, rays);
    atomic_fetch_add(&jb->covered, cov);
    return NULL;
}

/* elm_ref_masks_at: the list in chunks of LIST_CHUNK pixels. */
#define LIST_CHUNK 256

static void *list_worker(void *arg)
{
    render_job *jb = arg;
    const elm_ref_render_desc *d = jb->d;
    uint64_t rays = 0, cov = 0;
    for (;;) {
        if (jb->cancel && *jb->cancel)
            break;
        size_t c0 = (size_t)atomic_fetch_add(&jb->next_row, 1) * LIST_CHUNK;
        if (c0 >= jb->list_count)
            break;
        size_t c1 = c0 + LIST_CHUNK < jb->list_count ? c0 + LIST_CHUNK : jb->list_count;
        for (size_t q = c0; q < c1; q++) {
            uint32_t o = jb->list[q];
            surf_hit hit;
            int on = o < (uint64_t)d->width * d->height &&
                     primary_hit(jb->ref, &jb->cam, d->width, d->height, o % d->width, o / d->width, &hit);
            cov += on;
            for (uint32_t li = 0; li < d->light_count; li++) {
                double E[3], ldir[3];
                uint8_t m = on ? light_mask(jb->ref, &hit, d->lights[li], E, ldir, &rays) : ELM_MASK_UNCOVERED;
                if (jb->masks[li])
                    jb->masks[li][q] = m;
            }
        }
    }
    atomic_fetch_add(&jb->shadow_rays, rays);
    atomic_fetch_add(&jb->covered, cov);
    return NULL;
}

static int finite_d(const double *v, int n)
{
    for (int i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return 0;
    return 1;
}

/* The checks of a render desc, and its camera's rays. */
static elm_status render_setup(const elm_ref *r, const elm_ref_render_desc *d, camera_rays *c)
{
    if (d->width < 1 || d->height < 1 || d->width > ELM_APPLY_MAX_SIZE || d->height > ELM_APPLY_MAX_SIZE) {
        elm_logf(&r->log, 0, "image size %ux%u: need 1..%d each", d->width, d->height, ELM_APPLY_MAX_SIZE);
        return ELM_ERR_INVALID_ARGUMENT;
    }
    if ((unsigned)d->base > ELM_BASE_UNLIT) {
        elm_logf(&r->log, 0, "unknown base mode");
        return ELM_ERR_INVALID_ARGUMENT;
    }
    if ((unsigned)d->brdf > ELM_REF_BRDF_GLTF) {
        elm_logf(&r->log, 0, "unknown BRDF");
        return ELM_ERR_INVALID_ARGUMENT;
    }
    for (uint32_t l = 0; l < d->light_count; l++) {
        const elm_light *L = d->lights[l];
        if (!L || L->type < ELM_LIGHT_POINT || L->type > ELM_LIGHT_DIRECTIONAL ||
            !finite_d(L->position, 3) || !finite_d(L->direction, 3) || !isfinite(L->intensity) ||
            !isfinite(L->range) || !isfinite(L->outer_cone) || !isfinite(L->inner_cone)) {
            elm_logf(&r->log, 0, "lights[%u]: not a valid light", l);
            return ELM_ERR_INVALID_ARGUMENT;
        }
    }
    const double *P = d->proj;
    if (!finite_d(d->view, 16) || !finite_d(P, 16) || !elm_mat4_invert(d->view, c->inv_view) ||
        P[0] == 0 || P[5] == 0) {
        elm_logf(&r->log, 0, "camera: view or projection matrix is not finite or not invertible");
        return ELM_ERR_INVALID_ARGUMENT;
    }
    c->p0 = P[0];
    c->p5 = P[5];
    c->p8 = P[8];
    c->p9 = P[9];
    c->p12 = P[12];
    c->p13 = P[13];
    if (P[15] != 0.0 && P[11] == 0.0) {
        c->ortho = 1;
        c->znear = (-1.0 - P[14]) / P[10];
        c->zfar = (1.0 - P[14]) / P[10];
        c->znear = -c->znear;
        c->zfar = -c->zfar;
    } else {
        c->ortho = 0;
        c->znear = P[14] / (P[10] - 1.0);
        c->zfar = fabs(P[10] + 1.0) < 1e-12 ? INFINITY : P[14] / (P[10] + 1.0);
    }
    if (!(c->znear >= 0) || !(c->zfar > c->znear)) {
        elm_logf(&r->log, 0, "camera: the projection's near/far (%g, %g) are not 0 <= near < far", c->znear,
                 c->zfar);
        return ELM_ERR_INVALID_ARGUMENT;
    }
    return ELM_OK;
}

/* Runs worker on threads (d->threads, else the ref's) threads. */
static void run_workers(render_job *jb, void *(*worker)(void *), size_t units)
{
    atomic_init(&jb->next_row, 0);
    atomic_init(&jb->shadow_rays, 0);
    atomic_init(&jb->covered, 0);
    int threads = jb->d->threads > 0 ? jb->d->threads : jb->ref->threads;
    if ((size_t)threads > units)
        threads = units ? (int)units : 1;
    elm_parallel_run(threads, worker, jb);
}

elm_status elm_ref_render(elm_ref *r, const elm_ref_render_desc *d, volatile int *cancel, elm_ref_stats *stats,
                          float *out_pixels, uint8_t *const *out_masks, const elm_ref_surface *surf)
{
    if (stats)
        memset(stats, 0, sizeof *stats);
    if (!r || !d || !out_pixels || (d->light_count && !d->lights))
        return ELM_ERR_INVALID_ARGUMENT;
    render_job jb;
    memset(&jb, 0, sizeof jb);
    elm_status st = render_setup(r, d, &jb.cam);
    if (st != ELM_OK)
        return st;
    jb.ref = r;
    jb.d = d;
    jb.pixels = out_pixels;
    jb.masks = out_masks;
    jb.surf = surf;
    jb.cancel = cancel;
    double t0 = now();
    run_workers(&jb, render_worker, d->height);
    if (stats) {
        stats->render = now() - t0;
        stats->primary_rays = (uint64_t)d->width * d->height;
        stats->shadow_rays = atomic_load(&jb.shadow_rays);
        stats->covered_pixels = atomic_load(&jb.covered);
    }
    if (cancel && *cancel)
        return ELM_ERR_INTERRUPTED;
    return ELM_OK;
}

elm_status elm_ref_masks_at(elm_ref *r, const elm_ref_render_desc *d, const uint32_t *pixels, size_t count,
                            volatile int *cancel, elm_ref_stats *stats, uint8_t *const *out_masks)
{
    if (stats)
        memset(stats, 0, sizeof *stats);
    if (!r || !d || !out_masks || (count && !pixels) || (d->light_count && !d->lights))
        return ELM_ERR_INVALID_ARGUMENT;
    render_job jb;
    memset(&jb, 0, sizeof jb);
    elm_status st = render_setup(r, d, &jb.cam);
    if (st != ELM_OK)
        return st;
    jb.ref = r;
    jb.d = d;
    jb.masks = out_masks;
    jb.list = pixels;
    jb.list_count = count;
    jb.cancel = cancel;
    double t0 = now();
    run_workers(&jb, list_worker, (count + LIST_CHUNK - 1) / LIST_CHUNK);
    if (stats) {
        stats->render = now() - t0;
        stats->primary_rays = count;
        stats->shadow_rays = atomic_load(&jb.shadow_rays);
        stats->covered_pixels = atomic_load(&jb.covered);
    }
    if (cancel && *cancel)
        return ELM_ERR_INTERRUPTED;
    return ELM_OK;
}
