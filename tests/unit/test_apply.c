/* test_apply.c - the final pass end to end against analytic expectations.
 *
 * Scenes are built in memory, baked with elm_bake_run (2048^2, default
 * bias) and applied at 512^2 through elm_apply_run. Every camera pixel is
 * also ray-traced analytically (planes and an exact sphere): the receiver,
 * whether the light reaches it, and its radiance
 *   L = albedo / pi * I * color * max(0, N.L) * spot * window / d^2.
 * Masks must agree with the analytic shadow on all but 0.5% of receiver
 * pixels outside a 1-pixel band along shadow edges; radiance within 1% on
 * lit receivers. Also: linearity in the maps, the ELM file formats (EXR,
 * PNG16, PNG8: the paper's 8-bit limitation, measured), base modes,
 * emissive, MASK holes, mirrored instances, camera aspect rules. */
#include <stdint.h>
#include <time.h>
#include <unistd.h>
#include <fcntl.h>

#include "check.h"
#include "testscene.h"
#include "../../formats/formats.h"

#define ALBEDO 0.8
#define RES 2048
#define IMG 512

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* ------------------------------------------------------------ geometry */

static double dot(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

static void normalize(double v[3])
{
    double l = sqrt(dot(v, v));
    for (int k = 0; k < 3; k++) v[k] /= l;
}

/* A rectangle c + a u + b v (|a| <= hu, |b| <= hv; u, v unit), facing n. */
typedef struct rect { double c[3], u[3], v[3], n[3], hu, hv; } rect;

typedef struct world {
    int nrect;
    rect r[8];
    double sc[3], sr;           /* the sphere */
} world;

/* Adds the rectangle as a two-triangle mesh, CCW seen from n. */
static void add_rect(elm_scene *s, world *w, const double c[3], const double u[3], double hu,
                     const double v[3], double hv, int32_t material)
{
    rect *r = &w->r[w->nrect++];
    memcpy(r->c, c, sizeof r->c);
    memcpy(r->u, u, sizeof r->u);
    memcpy(r->v, v, sizeof r->v);
    r->hu = hu;
    r->hv = hv;
    r->n[0] = u[1] * v[2] - u[2] * v[1];
    r->n[1] = u[2] * v[0] - u[0] * v[2];
    r->n[2] = u[0] * v[1] - u[1] * v[0];
    elm_primitive *p = ts_add_mesh(s, 4, 6, material);
    const double ab[4][2] = { { -1, -1 }, { 1, -1 }, { 1, 1 }, { -1, 1 } };
    for (int i = 0; i < 4; i++)
        for (int k = 0; k < 3; k++) {
            p->positions[3 * i + k] = (float)(c[k] + ab[i][0] * hu * u[k] + ab[i][1] * hv * v[k]);
            p->normals[3 * i + k] = (float)r->n[k];
        }
    const uint32_t idx[6] = { 0, 1, 2, 0, 2, 3 };
    memcpy(p->indices, idx, sizeof idx);
    ts_bounds(p);
}

/* Nearest hit along o + t d, t > tmin: returns 0 none, 2 the sphere, 3 + i
 * rectangle i (front side only when front_only: the renderer culls back
 * faces). */
static int trace(const world *w, const double o[3], const double d[3], double tmin, int front_only,
                 double *out_t, double n[3])
{
    int what = 0;
    double best = INFINITY;
    for (int i = 0; i < w->nrect; i++) {
        const rect *r = &w->r[i];
        double den = dot(r->n, d);
        if (front_only ? !(den < 0) : den == 0)
            continue;
        double oc[3] = { r->c[0] - o[0], r->c[1] - o[1], r->c[2] - o[2] };
        double t = dot(r->n, oc) / den;
        if (!(t > tmin && t < best))
            continue;
        double p[3] = { o[0] + t * d[0] - r->c[0], o[1] + t * d[1] - r->c[1], o[2] + t * d[2] - r->c[2] };
        if (fabs(dot(p, r->u)) > r->hu || fabs(dot(p, r->v)) > r->hv)
            continue;
        best = t;
        what = 3 + i;           /* one id per rectangle: corners are edges */
        memcpy(n, r->n, 3 * sizeof(double));
    }
    if (w->sr > 0) {
        double oc[3] = { o[0] - w->sc[0], o[1] - w->sc[1], o[2] - w->sc[2] };
        double a = dot(d, d), b = 2 * dot(oc, d), cc = dot(oc, oc) - w->sr * w->sr;
        double disc = b * b - 4 * a * cc;
        if (disc > 0) {
            double t = (-b - sqrt(disc)) / (2 * a);
            if (t > tmin && t < best) {
                best = t;
                what = 2;
                for (int k = 0; k < 3; k++)
                    n[k] = (o[k] + t * d[k] - w->sc[k]) / w->sr;
            }
        }
    }
    *out_t = best;
    return what;
}

/* ------------------------------------------------------------ analytic image */

enum { ST_NONE = 0, ST_LIT = 1, ST_SHADOW = 2, ST_SKIP = 3 };

typedef struct truth {
    uint8_t *state;             /* ST_* per pixel */
    double *rad;                /* analytic radiance (R channel, white light * color[0]) */
    double *ndl, *ndv, *spot;
    uint8_t *what;
} truth;

typedef struct camera {
    double eye[3], target[3], yfov;
    double view[16], proj[16], cam_to_world[16];
} camera;

static void camera_setup(camera *c, uint32_t w, uint32_t h)
{
    double dir[3] = { c->target[0] - c->eye[0], c->target[1] - c->eye[1], c->target[2] - c->eye[2] };
    normalize(dir);
    const double up[3] = { 0, 1, 0 };
    elm_mat4_look_dir(c->eye, dir, up, c->view);
    elm_mat4_invert(c->view, c->cam_to_world);
    elm_mat4_perspective(c->yfov, (double)w / h, 0.05, 0.0, c->proj);
}

static void pixel_ray(const camera *c, uint32_t w, uint32_t h, uint32_t i, uint32_t j, double d[3])
{
    double t = tan(c->yfov / 2), a = (double)w / h;
    double e[3] = { (2.0 * (i + 0.5) / w - 1.0) * t * a, (1.0 - 2.0 * (j + 0.5) / h) * t, -1.0 };
    for (int k = 0; k < 3; k++)
        d[k] = c->cam_to_world[k] * e[0] + c->cam_to_world[4 + k] * e[1] + c->cam_to_world[8 + k] * e[2];
}

/* cone_limit: receivers whose direction from the light is more than this
 * angle off the spot axis are ST_SKIP (the square frustum's corners). */
static truth analytic(const world *w, const camera *c, const elm_light *l, double cone_limit)
{
    truth tr;
    tr.state = calloc((size_t)IMG * IMG, 1);
    tr.rad = calloc((size_t)IMG * IMG, sizeof(double));
    tr.ndl = calloc((size_t)IMG * IMG, sizeof(double));
    tr.what = calloc((size_t)IMG * IMG, 1);
    tr.ndv = calloc((size_t)IMG * IMG, sizeof(double));
    tr.spot = calloc((size_t)IMG * IMG, sizeof(double));
    for (uint32_t j = 0; j < IMG; j++)
        for (uint32_t i = 0; i < IMG; i++) {
            size_t o = (size_t)j * IMG + i;
            double d[3], n[3], t;
            pixel_ray(c, IMG, IMG, i, j, d);
            int what = trace(w, c->eye, d, 1e-9, 1, &t, n);
            if (!what)
                continue;
            tr.what[o] = (uint8_t)what;
            tr.ndv[o] = -dot(n, d) / sqrt(dot(d, d));
            double p[3] = { c->eye[0] + t * d[0], c->eye[1] + t * d[1], c->eye[2] + t * d[2] };
            double L[3] = { l->position[0] - p[0], l->position[1] - p[1], l->position[2] - p[2] };
            double dist = sqrt(dot(L, L));
            double ln[3] = { L[0] / dist, L[1] / dist, L[2] / dist };
            double ndl = dot(n, ln);
            double spot = 1.0;
            if (l->type == ELM_LIGHT_SPOT) {
                double cosang = -dot(l->direction, ln);
                if (acos(fmin(1.0, cosang)) > cone_limit) {
                    tr.state[o] = ST_SKIP;
                    continue;
                }
                spot = elm_spot_falloff(cosang, l->inner_cone, l->outer_cone);
            }
            int lit = ndl > 0;
            if (lit) {
                double t2, n2[3];
                /* occluders between the receiver and the light */
                int hit = trace(w, p, L, 1e-7, 0, &t2, n2);
                if (hit && t2 < 1.0 - 1e-7)
                    lit = 0;
            }
            tr.state[o] = lit ? ST_LIT : ST_SHADOW;
            tr.ndl[o] = ndl;
            tr.spot[o] = spot;
            tr.rad[o] = lit ? ALBEDO / M_PI * l->intensity * l->color[0] * ndl * spot *
                                  elm_range_attenuation(dist, l->range)
                            : 0.0;
        }
    return tr;
}

static void truth_free(truth *t)
{
    free(t->state);
    free(t->rad);
    free(t->ndl);
    free(t->what);
    free(t->ndv);
    free(t->spot);
}

/* Pixels next to a different analytic state (lit / shadowed / nothing):
 * the 1-pixel band along shadow edges. */
static int in_band(const truth *t, uint32_t i, uint32_t j)
{
    uint8_t s = t->state[(size_t)j * IMG + i];
    for (int dj = -1; dj <= 1; dj++)
        for (int di = -1; di <= 1; di++) {
            int x = (int)i + di, y = (int)j + dj;
            if (x < 0 || y < 0 || x >= IMG || y >= IMG)
                continue;
            uint8_t o = t->state[(size_t)y * IMG + x];
            if (o != s)
                return 1;
        }
    return 0;
}

/* Pixels next to another object or state: geometric edges as well, where
 * the tessellated sphere and the exact one differ. */
static int in_edge_band(const truth *t, uint32_t i, uint32_t j)
{
    size_t o0 = (size_t)j * IMG + i;
    for (int dj = -1; dj <= 1; dj++)
        for (int di = -1; di <= 1; di++) {
            int x = (int)i + di, y = (int)j + dj;
            if (x < 0 || y < 0 || x >= IMG || y >= IMG)
                continue;
            size_t o = (size_t)y * IMG + x;
            if (t->state[o] != t->state[o0] || t->what[o] != t->what[o0])
                return 1;
        }
    return 0;
}

typedef struct score {
    int receivers, compared, mismatch, lit_checked;
    double mismatch_frac, max_rad_err, mean_rad_err;
} score;

/* Compares a mask (nearest or PCF thresholded at 50%) and the R channel. */
static score compare(const truth *t, const uint8_t *mask, const float *img)
{
    score sc = { 0, 0, 0, 0, 0, 0, 0 };
    double sum = 0;
    for (uint32_t j = 0; j < IMG; j++)
        for (uint32_t i = 0; i < IMG; i++) {
            size_t o = (size_t)j * IMG + i;
            uint8_t s = t->state[o];
            if (s != ST_LIT && s != ST_SHADOW)
                continue;
            sc.receivers++;
            if (in_band(t, i, j))
                continue;
            sc.compared++;
            int m_lit = mask[o] > 128, m_shadow = mask[o] < 128;
            if ((s == ST_LIT && !m_lit) || (s == ST_SHADOW && !m_shadow))
                sc.mismatch++;
            /* Radiance on lit receivers: lit (analytically and by the
             * mask: not a PCF penumbra), off every edge, not grazing the
             * light (N.L >= 0.3: the light's texels stretch by 1/N.L) nor
             * the camera, and inside the spot's falloff (where its
             * relative slope is finite). */
            if (s == ST_LIT && mask[o] == ELM_MASK_LIT && t->ndl[o] >= 0.3 && t->ndv[o] >= 0.2 &&
                t->spot[o] > 0.05 &&
                t->rad[o] > 0 && !in_edge_band(t, i, j)) {
                double e = fabs(img[4 * o] - t->rad[o]) / t->rad[o];
                if (e > sc.max_rad_err) sc.max_rad_err = e;
                sum += e;
                sc.lit_checked++;
            }
        }
    sc.mismatch_frac = sc.receivers ? (double)sc.mismatch / sc.receivers : 1.0;
    sc.mean_rad_err = sc.lit_checked ? sum / sc.lit_checked : 0;
    return sc;
}

static void print_score(const char *what, const score *s)
{
    fprintf(stderr, "%-28s %6d receivers, %6d outside the edge band, %5d mismatches (%.3f%%); "
            "%6d lit checked: radiance error max %.3g%% mean %.3g%%\n",
            what, s->receivers, s->compared, s->mismatch, 100 * s->mismatch_frac, s->lit_checked,
            100 * s->max_rad_err, 100 * s->mean_rad_err);
}

static elm_apply_desc apply_desc(const camera *c, elm_shadow_filter f, uint32_t radius)
{
    elm_apply_desc d;
    memset(&d, 0, sizeof d);
    d.width = d.height = IMG;
    memcpy(d.view, c->view, sizeof d.view);
    memcpy(d.proj, c->proj, sizeof d.proj);
    d.filter = f;
    d.pcf_radius = radius;
    d.threads = 2;
    return d;
}

/* Bakes, applies with NEAREST and PCF 1, scores both. */
static void run_case(elm_context *ctx, const char *name, elm_scene *s, const world *w, elm_light *l,
                     const camera *c, double cone_limit, elm_map **out_map)
{
    elm_bake_desc bd = { 0 };
    bd.resolution = RES;
    elm_bake_params p;
    CHECK(elm_bake_params_resolve(s, l, &bd, NULL, &p) == ELM_OK);
    elm_map *map = NULL;
    double t0 = now();
    CHECK(elm_context_upload(ctx, s) == ELM_OK);
    CHECK(elm_bake_run(ctx, s, l, &p, NULL, NULL, &map) == ELM_OK);
    double t_bake = now() - t0;
    if (!map)
        return;
    truth tr = analytic(w, c, l, cone_limit);
    float *img = malloc((size_t)IMG * IMG * 4 * sizeof(float));
    uint8_t *mask = malloc((size_t)IMG * IMG);
    uint8_t *masks[1] = { mask };
    const elm_map *maps[1] = { map };
    for (int pass = 0; pass < 3; pass++) {
        elm_apply_desc d = apply_desc(c, pass ? ELM_SHADOW_PCF : ELM_SHADOW_NEAREST, (uint32_t)pass - 1);
        elm_apply_stats st;
        t0 = now();
        d.maps = maps;
        d.map_count = 1;
        CHECK(elm_apply_run(ctx, s, &d, NULL, &st, img, masks) == ELM_OK);
        double t_apply = now() - t0;
        score sc = compare(&tr, mask, img);
        char what[96];
        snprintf(what, sizeof what, "%s %s:", name, pass == 0 ? "nearest" : pass == 1 ? "pcf:0" : "pcf:1");
        print_score(what, &sc);
        fprintf(stderr, "%-28s bake %u^2%s %.2f s, apply %d^2 %.3f s (render %.3f, readback %.3f, shade %.3f)\n",
                "", RES, map->layout == ELM_LAYOUT_CUBE ? " x 6" : "", t_bake, IMG, t_apply, st.render,
                st.readback, st.shade);
        CHECK(sc.receivers > IMG * IMG / 4);
        CHECK(sc.lit_checked > IMG * IMG / 8);
        CHECK_MSG(sc.mismatch_frac <= 0.005, "%s: mask mismatch %.3f%%", what, 100 * sc.mismatch_frac);
        /* NEAREST hands the receiver its nearest texel's radiance: an
         * O(texel) resampling error (measured up to ~3% on the sphere at
         * N.L = 0.3 with 2048^2); the bilinear paths are O(texel^2). */
        double tol = pass == 0 ? 0.05 : 0.01;
        CHECK_MSG(sc.max_rad_err <= tol, "%s: radiance error %.3f%%", what, 100 * sc.max_rad_err);
        CHECK(sc.mean_rad_err <= 0.002);
        /* shadowed pixels exist and are black; background is 0, A = 0 */
        int shadows = 0, dark = 1, bg_ok = 1, cast = 0;
        for (size_t o = 0; o < (size_t)IMG * IMG; o++) {
            if (tr.state[o] == ST_SHADOW && !in_band(&tr, (uint32_t)(o % IMG), (uint32_t)(o / IMG))) {
                shadows++;
                /* cast on a plane that faces the light: found by depth */
                if (tr.what[o] >= 3 && tr.ndl[o] > 0 && mask[o] == ELM_MASK_SHADOWED)
                    cast++;
                if (mask[o] == 0 && img[4 * o] != 0.0f) dark = 0;
            }
            if (tr.state[o] == ST_NONE && !in_band(&tr, (uint32_t)(o % IMG), (uint32_t)(o / IMG)) &&
                (img[4 * o] != 0 || img[4 * o + 3] != 0 || mask[o] != ELM_MASK_UNCOVERED))
                bg_ok = 0;
        }
        CHECK(shadows > 1000);
        CHECK(cast > 1000);
        CHECK(dark);
        CHECK(bg_ok);
    }
    free(img);
    free(mask);
    truth_free(&tr);
    *out_map = map;
}

/* Sphere over a plane, point light: a cube map. */
static elm_scene *sphere_scene(world *w)
{
    elm_scene *s;
    elm_scene_create(&s);
    memset(w, 0, sizeof *w);
    int32_t m = (int32_t)ts_add_material(s, ALBEDO, ALBEDO, ALBEDO);
    const double c[3] = { 0, 0, 0 }, u[3] = { 1, 0, 0 }, v[3] = { 0, 0, -1 };
    add_rect(s, w, c, u, 10, v, 10, m);
    w->sc[0] = 0.2; w->sc[1] = 1.0; w->sc[2] = 0.3; w->sr = 0.5;
    ts_sphere(s, w->sc, w->sr, 160, 80, m);
    return s;
}

static void test_point_cube(elm_context *ctx)
{
    world w;
    elm_scene *s = sphere_scene(&w);
    elm_light *l = ts_add_light(s, ELM_LIGHT_POINT, "bulb");
    l->position[0] = -0.4; l->position[1] = 3.0; l->position[2] = -0.3;
    l->intensity = 50;
    l->range = 20;
    camera c = { { 0.5, 3.5, 5.0 }, { 0.2, 0.3, 0.0 }, 50 * M_PI / 180, { 0 }, { 0 }, { 0 } };
    camera_setup(&c, IMG, IMG);
    elm_map *map = NULL;
    run_case(ctx, "point light, cube map", s, &w, l, &c, M_PI, &map);
    CHECK(map && map->layout == ELM_LAYOUT_CUBE);
    elm_map_destroy(map);
    elm_scene_destroy(s);
}

/* A closed box room (seen from inside) with a sphere and a plaque; spot
 * light. */
static elm_scene *room_scene(world *w)
{
    elm_scene *s;
    elm_scene_create(&s);
    memset(w, 0, sizeof *w);
    int32_t m = (int32_t)ts_add_material(s, ALBEDO, ALBEDO, ALBEDO);
    const double X[3] = { 1, 0, 0 }, Y[3] = { 0, 1, 0 }, Z[3] = { 0, 0, 1 };
    const double nX[3] = { -1, 0, 0 }, nY[3] = { 0, -1, 0 }, nZ[3] = { 0, 0, -1 };
    const double floor_c[3] = { 0, 0, 0 }, ceil_c[3] = { 0, 3, 0 };
    const double back_c[3] = { 0, 1.5, -3 }, front_c[3] = { 0, 1.5, 3 };
    const double left_c[3] = { -3, 1.5, 0 }, right_c[3] = { 3, 1.5, 0 };
    add_rect(s, w, floor_c, X, 3, nZ, 3, m);     /* normal +Y */
    add_rect(s, w, ceil_c, X, 3, Z, 3, m);       /* normal -Y */
    add_rect(s, w, back_c, X, 3, Y, 1.5, m);     /* normal +Z */
    add_rect(s, w, front_c, nX, 3, Y, 1.5, m);   /* normal -Z */
    add_rect(s, w, left_c, nZ, 3, Y, 1.5, m);    /* normal +X */
    add_rect(s, w, right_c, Z, 3, Y, 1.5, m);    /* normal -X */
    /* a thin plaque 15 cm above the floor: a shadow only depth precision
     * can resolve */
    const double plaque_c[3] = { -1.3, 0.15, -1.0 };
    add_rect(s, w, plaque_c, X, 0.4, nZ, 0.4, m);
    w->sc[0] = 0.3; w->sc[1] = 0.56; w->sc[2] = -0.4; w->sr = 0.55;   /* 1 cm above the floor */
    ts_sphere(s, w->sc, w->sr, 160, 80, m);
    (void)nY;
    return s;
}

static void aim(elm_light *l, const double dir[3])
{
    double d[3] = { dir[0], dir[1], dir[2] };
    normalize(d);
    memcpy(l->direction, d, sizeof d);
    double up[3] = { 0, 0, -1 };
    double k = dot(up, d);
    for (int i = 0; i < 3; i++) up[i] -= k * d[i];
    normalize(up);
    memcpy(l->up, up, sizeof up);
}

static elm_light *room_spot(elm_scene *s)
{
    elm_light *l = ts_add_light(s, ELM_LIGHT_SPOT, "spot");
    l->position[0] = -0.5; l->position[1] = 2.9; l->position[2] = 0.6;
    const double dir[3] = { 0.3, -1.0, -0.35 };
    aim(l, dir);
    l->intensity = 80;
    l->inner_cone = (float)(30 * M_PI / 180);
    l->outer_cone = (float)(50 * M_PI / 180);
    return l;
}

static void room_camera(camera *c)
{
    camera cc = { { 1.2, 2.3, 2.8 }, { -0.2, 0.4, -1.5 }, 60 * M_PI / 180, { 0 }, { 0 }, { 0 } };
    *c = cc;
    camera_setup(c, IMG, IMG);
}

static void test_room_spot(elm_context *ctx)
{
    world w;
    elm_scene *s = room_scene(&w);
    elm_light *l = room_spot(s);
    camera c;
    room_camera(&c);
    elm_map *map = NULL;
    run_case(ctx, "spot light, box room", s, &w, l, &c, l->outer_cone - 0.02, &map);
    CHECK(map && map->layout == ELM_LAYOUT_SINGLE);
    elm_map_destroy(map);
    elm_scene_destroy(s);
}

/* apply(A, B) = apply(A) + apply(B), and the masks of each map do not
 * depend on the others. */
static void test_linearity(elm_context *ctx)
{
    world w;
    elm_scene *s = room_scene(&w);
    room_spot(s);
    elm_light *b = ts_add_light(s, ELM_LIGHT_POINT, "bulb");
    b->position[0] = 1.5; b->position[1] = 2.2; b->position[2] = 1.0;
    b->intensity = 20;
    b->color[2] = 0.6f;
    camera c;
    room_camera(&c);
    elm_map *maps[2] = { NULL, NULL };
    CHECK(elm_context_upload(ctx, s) == ELM_OK);
    for (int i = 0; i < 2; i++) {
        elm_bake_desc bd = { 0 };
        bd.resolution = 512;
        elm_bake_params p;
        CHECK(elm_bake_params_resolve(s, &s->lights[i], &bd, NULL, &p) == ELM_OK);
        CHECK(elm_bake_run(ctx, s, &s->lights[i], &p, NULL, NULL, &maps[i]) == ELM_OK);
    }
    if (!maps[0] || !maps[1])
        return;
    size_t n = (size_t)IMG * IMG;
    float *ab = malloc(n * 16), *a = malloc(n * 16), *bb = malloc(n * 16);
    uint8_t *mab[2] = { malloc(n), malloc(n) }, *ma[1] = { malloc(n) }, *mb[1] = { malloc(n) };
    elm_apply_desc d = apply_desc(&c, ELM_SHADOW_DEFAULT, 0);
    const elm_map *both[2] = { maps[0], maps[1] };
    d.maps = both;
    d.map_count = 2;
    CHECK(elm_apply_run(ctx, s, &d, NULL, NULL, ab, mab) == ELM_OK);
    d.maps = both;
    d.map_count = 1;
    CHECK(elm_apply_run(ctx, s, &d, NULL, NULL, a, ma) == ELM_OK);
    d.maps = both + 1;
    d.map_count = 1;
    CHECK(elm_apply_run(ctx, s, &d, NULL, NULL, bb, mb) == ELM_OK);
    double max_rel = 0;
    int masks_same = 1, nonzero = 0;
    for (size_t i = 0; i < n; i++) {
        for (int k = 0; k < 4; k++) {
            double sum = k == 3 ? a[4 * i + 3] : (double)a[4 * i + k] + bb[4 * i + k];
            double e = fabs(ab[4 * i + k] - sum) / fmax(fabs(sum), 1e-30);
            if (sum != 0 || ab[4 * i + k] != 0)
                max_rel = fmax(max_rel, e);
            if (k < 3 && a[4 * i + k] > 0 && bb[4 * i + k] > 0) nonzero++;
        }
        if (mab[0][i] != ma[0][i] || mab[1][i] != mb[0][i]) masks_same = 0;
    }
    fprintf(stderr, "linearity: max |apply(A,B) - (apply(A) + apply(B))| / value = %.3g over %d channels lit by both\n",
            max_rel, nonzero);
    CHECK(nonzero > 10000);
    CHECK(max_rel <= 2.5e-7);   /* two float roundings of the sum */
    CHECK(masks_same);
    free(ab); free(a); free(bb);
    free(mab[0]); free(mab[1]); free(ma[0]); free(mb[0]);
    elm_map_destroy(maps[0]);
    elm_map_destroy(maps[1]);
    elm_scene_destroy(s);
}

/* The same light baked for EXR, PNG16 and PNG8, written, read back and
 * applied: how the error grows as depth precision shrinks. The depth range
 * is fixed at 0.5..40 m, as a larger scene would have it, so that 8 bits
 * (a 16 cm step) show: the sphere's shadow loses its part within a step
 * or two of the floor (the bias of one quantisation step that keeps lit
 * surfaces lit), or, without that bias, lit surfaces shadow themselves. */
static void test_formats(elm_context *ctx)
{
    world w;
    elm_scene *s = room_scene(&w);
    elm_light *l = room_spot(s);
    camera c;
    room_camera(&c);
    truth tr = analytic(&w, &c, l, l->outer_cone - 0.02);
    const struct { const char *name; elm_out_format f; uint32_t bits; } fmts[4] = {
        { "exr", ELM_FORMAT_EXR, 32 },
        { "png16", ELM_FORMAT_PNG16, 16 },
        { "png8", ELM_FORMAT_PNG8, 8 },
        { "png8 of the float bake", ELM_FORMAT_PNG8, 32 },
    };
    double mism[4] = { 0 }, rad[4] = { 0 };
    size_t n = (size_t)IMG * IMG;
    float *img = malloc(n * 16);
    uint8_t *mask = malloc(n), *masks[1] = { mask };
    char dir[] = "/tmp/elm-test-apply.XXXXXX";
    CHECK(mkdtemp(dir) != NULL);
    CHECK(elm_context_upload(ctx, s) == ELM_OK);
    fprintf(stderr, "ELM formats (spot light, box room, map 1024^2, image %d^2):\n", IMG);
    for (int i = 0; i < 4; i++) {
        elm_bake_desc bd = { 0 };
        bd.resolution = 1024;
        bd.depth_bits = fmts[i].bits;
        /* the depth range of a 40 m scene: 8 bits then step 16 cm */
        bd.near_plane = 0.5;
        bd.far_plane = 40.0;
        elm_bake_params p;
        elm_map *map = NULL, *back = NULL;
        CHECK(elm_bake_params_resolve(s, l, &bd, NULL, &p) == ELM_OK);
        CHECK(elm_bake_run(ctx, s, l, &p, NULL, NULL, &map) == ELM_OK);
        if (!map)
            continue;
        char path[128];
        elm_error err = { 0 };
        snprintf(path, sizeof path, "%s/%d.elm", dir, i);
        int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        elm_write_desc wd = { .format = fmts[i].f, .threads = 2, .light_type = "spot", .light_name = "spot",
                              .digest = "0000000000000000", .software = "test" };
        CHECK(fd >= 0 && elm_map_write_fd(fd, map, &wd, &err) == ELM_OK);
        if (fd >= 0)
            close(fd);
        elm_status rs = elm_map_read(path, NULL, &back, NULL, &err);
        CHECK_MSG(rs == ELM_OK, "%s", err.message);
        if (back) {
            const elm_map *maps[1] = { back };
            /* the shadow test as the paper does it; radiance bilinear */
            elm_apply_desc d = apply_desc(&c, ELM_SHADOW_NEAREST, 0);
            d.maps = maps;
            d.map_count = 1;
            CHECK(elm_apply_run(ctx, s, &d, NULL, NULL, img, masks) == ELM_OK);
            score sc = compare(&tr, mask, img);
            d = apply_desc(&c, ELM_SHADOW_PCF, 0);
            d.maps = maps;
            d.map_count = 1;
            CHECK(elm_apply_run(ctx, s, &d, NULL, NULL, img, masks) == ELM_OK);
            score sr = compare(&tr, mask, img);
            mism[i] = sc.mismatch_frac;
            rad[i] = sr.mean_rad_err;
            fprintf(stderr, "  %-22s depth step %8.3g m (far - near %.3g m): mask mismatch %.3f%% (nearest); "
                    "radiance error mean %.3g%%, max %.3g%% (pcf:0)\n",
                    fmts[i].name,
                    fmts[i].f == ELM_FORMAT_EXR ? 0.0
                        : (back->far_plane - back->near_plane) / (fmts[i].f == ELM_FORMAT_PNG16 ? 65535.0 : 255.0),
                    back->far_plane - back->near_plane, 100 * sc.mismatch_frac, 100 * sr.mean_rad_err,
                    100 * sr.max_rad_err);
        }
        unlink(path);
        elm_map_destroy(map);
        elm_map_destroy(back);
    }
    rmdir(dir);
    /* EXR best, PNG8 worst (in shadows; EXR's half RGB and PNG16's
     * 16-bit sRGB are both far below the resampling error) */
    CHECK(mism[0] <= mism[1] && mism[1] <= mism[2]);
    CHECK(mism[0] < mism[2] && mism[2] < mism[3]);
    CHECK(rad[0] < rad[2] && rad[1] < rad[2]);
    CHECK(mism[0] <= 0.005);
    free(img);
    free(mask);
    truth_free(&tr);
    elm_scene_destroy(s);
}

/* The same scene, light and camera 10 km from the origin: the masks and
 * the image must not change (the final pass keeps positions relative to
 * the eye and transforms them in double precision). */
static void test_far_from_origin(elm_context *ctx)
{
    const double off[3] = { 1e4, 0, -1e4 };
    size_t n = (size_t)IMG * IMG;
    uint8_t *mask[2] = { malloc(n), malloc(n) };
    float *img[2] = { malloc(n * 16), malloc(n * 16) };
    for (int pass = 0; pass < 2; pass++) {
        world w;
        elm_scene *s = sphere_scene(&w);
        for (uint32_t i = 0; i < s->instance_count; i++)
            for (int k = 0; k < 3; k++)
                s->instances[i].world[12 + k] += pass * off[k];
        elm_light *l = ts_add_light(s, ELM_LIGHT_POINT, "bulb");
        l->position[0] = -0.4 + pass * off[0]; l->position[1] = 3.0; l->position[2] = -0.3 + pass * off[2];
        l->intensity = 50;
        camera c = { { 0.5 + pass * off[0], 3.5, 5.0 + pass * off[2] }, { 0.2 + pass * off[0], 0.3, pass * off[2] },
                     50 * M_PI / 180, { 0 }, { 0 }, { 0 } };
        camera_setup(&c, IMG, IMG);
        elm_bake_desc bd = { 0 };
        bd.resolution = 512;
        elm_bake_params p;
        elm_map *map = NULL;
        CHECK(elm_bake_params_resolve(s, l, &bd, NULL, &p) == ELM_OK);
        CHECK(elm_context_upload(ctx, s) == ELM_OK);
        CHECK(elm_bake_run(ctx, s, l, &p, NULL, NULL, &map) == ELM_OK);
        if (map) {
            const elm_map *maps[1] = { map };
            uint8_t *masks[1] = { mask[pass] };
            elm_apply_desc d = apply_desc(&c, ELM_SHADOW_NEAREST, 0);
            d.maps = maps;
            d.map_count = 1;
            CHECK(elm_apply_run(ctx, s, &d, NULL, NULL, img[pass], masks) == ELM_OK);
        }
        elm_map_destroy(map);
        elm_scene_destroy(s);
    }
    size_t diff = 0, lit = 0;
    double max_rel = 0;
    for (size_t i = 0; i < n; i++) {
        diff += mask[0][i] != mask[1][i];
        if (mask[0][i] == ELM_MASK_LIT && mask[1][i] == ELM_MASK_LIT && img[0][4 * i] > 0) {
            lit++;
            max_rel = fmax(max_rel, fabs(img[1][4 * i] - img[0][4 * i]) / img[0][4 * i]);
        }
    }
    fprintf(stderr, "10 km from the origin: %zu of %zu mask pixels differ; radiance on %zu lit pixels within %.3g\n",
            diff, n, lit, max_rel);
    CHECK(lit > n / 4);
    CHECK(diff <= n / 1000);
    CHECK(max_rel < 1e-3);
    for (int k = 0; k < 2; k++) {
        free(mask[k]);
        free(img[k]);
    }
}

/* Base modes, emissive, MASK holes, mirrored instances, no maps. */
static void test_base_modes(elm_context *ctx)
{
    elm_scene *s;
    elm_scene_create(&s);
    int32_t red = (int32_t)ts_add_material(s, 0.6f, 0.2f, 0.1f);
    int32_t hole = (int32_t)ts_add_material(s, 0, 0, 1);
    int32_t glow = (int32_t)ts_add_material(s, 0.5f, 0.5f, 0.5f);
    s->materials[hole].base_color[3] = 0.2f;
    s->materials[hole].alpha_mode = ELM_ALPHA_MASK;
    s->materials[glow].emissive[0] = 3.0f;
    s->materials[glow].emissive[1] = 2.0f;
    s->materials[glow].emissive[2] = 1.0f;
    ts_plane_y(s, 0.0, 1.0, red);          /* |x|, |z| < 1 */
    s->instances[0].world[0] = -1.0;       /* mirrored: still faces up */
    ts_plane_y(s, 0.5, 2.0, hole);         /* a hole covering everything */
    ts_plane_y(s, 0.01, 0.25, glow);       /* a small emissive tile */
    camera c = { { 0, 5, 0.001 }, { 0, 0, 0 }, 40 * M_PI / 180, { 0 }, { 0 }, { 0 } };
    camera_setup(&c, 64, 64);
    elm_apply_desc d;
    memset(&d, 0, sizeof d);
    d.width = d.height = 64;
    memcpy(d.view, c.view, sizeof d.view);
    memcpy(d.proj, c.proj, sizeof d.proj);
    float *img = malloc(64 * 64 * 16);
    const float *centre = img + (32 * 64 + 32) * 4, *side = img + (32 * 64 + 20) * 4, *corner = img;
    for (int mode = 0; mode < 3; mode++) {
        d.base = (elm_apply_base)mode;
        d.ambient[0] = d.ambient[1] = d.ambient[2] = 0.5f;
        d.maps = NULL;
        d.map_count = 0;
        CHECK(elm_apply_run(ctx, s, &d, NULL, NULL, img, NULL) == ELM_OK);
        /* the emissive tile always shows: emissive (+ base of its albedo) */
        double eb = mode == 1 ? 0.25 : mode == 2 ? 0.5 : 0.0;
        CHECK_NEAR(centre[0], 3.0 + eb, 1e-5);
        CHECK_NEAR(centre[2], 1.0 + eb, 1e-5);
        double k = mode == 1 ? 0.5 : mode == 2 ? 1.0 : 0.0;
        CHECK_NEAR(side[0], 0.6 * k, 1e-6);   /* the mirrored red plane, through the hole */
        CHECK_NEAR(side[1], 0.2 * k, 1e-6);
        CHECK_NEAR(side[3], 1.0, 0);
        CHECK_NEAR(corner[3], 0.0, 0);        /* background */
        CHECK_NEAR(corner[0], 0.0, 0);
    }
    free(img);
    elm_scene_destroy(s);
}

static void test_camera_matrices(void)
{
    elm_camera cam;
    memset(&cam, 0, sizeof cam);
    cam.yfov = 0.8;
    cam.aspect = 1.5;
    cam.znear = 0.1;
    elm_mat4_identity(cam.world);
    cam.world[12] = 1; cam.world[13] = 2; cam.world[14] = 3;
    double v[16], p[16];
    int adj = -1;
    CHECK(elm_camera_matrices(&cam, 1024, 683, v, p, &adj) == ELM_OK);
    CHECK(adj == 0);                       /* 1024/683: rounding, no mismatch */
    CHECK_NEAR(v[12], -1, 1e-12);
    CHECK_NEAR(p[5], 1 / tan(0.4), 1e-12);
    CHECK_NEAR(p[0], p[5] * 683 / 1024, 1e-12);
    CHECK_NEAR(p[10], -1, 0);              /* infinite far */
    CHECK(elm_camera_matrices(&cam, 512, 512, v, p, &adj) == ELM_OK);
    CHECK(adj == 1);
    CHECK_NEAR(p[0], p[5], 1e-12);         /* yfov kept, x follows the image */
    cam.orthographic = 1;
    cam.xmag = 2; cam.ymag = 1; cam.zfar = 10;
    CHECK(elm_camera_matrices(&cam, 200, 100, v, p, &adj) == ELM_OK && adj == 0);
    CHECK_NEAR(p[0], 0.5, 1e-12);
    CHECK(elm_camera_matrices(&cam, 100, 100, v, p, &adj) == ELM_OK && adj == 1);
    CHECK_NEAR(p[0], 1.0, 1e-12);
    memset(cam.world, 0, sizeof cam.world);
    CHECK(elm_camera_matrices(&cam, 100, 100, v, p, &adj) == ELM_ERR_INVALID_ARGUMENT);
}

/* Invalid maps are refused with a message naming them. */
static void test_bad_maps(elm_context *ctx)
{
    elm_scene *s;
    elm_scene_create(&s);
    ts_plane_y(s, 0.0, 1.0, -1);
    float px[4 * 4 * 4] = { 0 };
    elm_map m;
    memset(&m, 0, sizeof m);
    m.layout = ELM_LAYOUT_CUBE;
    m.width = 4; m.height = 4;
    m.pixels = px;
    m.near_plane = 1; m.far_plane = 2;
    elm_mat4_identity(m.view);
    elm_mat4_perspective(1, 1, 1, 2, m.proj);
    const elm_map *maps[1] = { &m };
    camera c = { { 0, 5, 0.001 }, { 0, 0, 0 }, 0.7, { 0 }, { 0 }, { 0 } };
    camera_setup(&c, 8, 8);
    elm_apply_desc d;
    memset(&d, 0, sizeof d);
    d.width = d.height = 8;
    memcpy(d.view, c.view, sizeof d.view);
    memcpy(d.proj, c.proj, sizeof d.proj);
    float img[8 * 8 * 4];
    d.maps = maps;
    d.map_count = 1;
    CHECK(elm_apply_run(ctx, s, &d, NULL, NULL, img, NULL) == ELM_ERR_INVALID_ARGUMENT);
    m.layout = ELM_LAYOUT_SINGLE;
    m.far_plane = 0.5;
    d.maps = maps;
    d.map_count = 1;
    CHECK(elm_apply_run(ctx, s, &d, NULL, NULL, img, NULL) == ELM_ERR_INVALID_ARGUMENT);
    m.far_plane = 2;
    d.maps = maps;
    d.map_count = 1;
    CHECK(elm_apply_run(ctx, s, &d, NULL, NULL, img, NULL) == ELM_OK);
    d.width = 0;
    d.maps = maps;
    d.map_count = 1;
    CHECK(elm_apply_run(ctx, s, &d, NULL, NULL, img, NULL) == ELM_ERR_INVALID_ARGUMENT);
    elm_scene_destroy(s);
}

int main(void)
{
    elm_context *ctx = NULL;
    CHECK(elm_context_create(NULL, &ctx) == ELM_OK);
    test_camera_matrices();
    if (ctx) {
        double t0 = now();
        test_point_cube(ctx);
        test_room_spot(ctx);
        test_linearity(ctx);
        test_formats(ctx);
        test_far_from_origin(ctx);
        test_base_modes(ctx);
        test_bad_maps(ctx);
        fprintf(stderr, "test_apply: %.1f s\n", now() - t0);
    }
    elm_context_destroy(ctx);
    return check_summary("test_apply");
}
