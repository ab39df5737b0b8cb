/* test_stress.c - the numerical-stability stress suite: elm (bake + apply
 * through libelm, default settings unless a case says otherwise) against
 * the ray-cast reference (libelmref) or against itself under a transform.
 * Every case states its expectation, asserts it, and adds a row to the
 * table printed at the end (and written as markdown to $ELM_STRESS_TABLE
 * when set; results/stress.md is that file).
 *
 * Scenes are small and maps 256..1024 so that the whole suite runs in a
 * few seconds. Cameras are orthographic and look straight down unless a
 * case needs otherwise. "false shadow" = the reference lit, elm shadowed
 * (elm mask < 128); "false lit" the reverse. */
#include <stdarg.h>
#include <stdint.h>
#include <time.h>

#include "check.h"
#include "testscene.h"
#include "../../core/edges.h"
#include "../../ref/ref.h"

#define IMG 128
#define MAXROWS 64

typedef struct trow { char name[96], expect[128], got[160]; int ok; } trow;
static trow table[MAXROWS];
static int nrows;
static elm_context *ctx;

static void report(int ok, const char *name, const char *expect, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
static void report(int ok, const char *name, const char *expect, const char *fmt, ...)
{
    CHECK_MSG(ok, "%s: expected %s", name, expect);
    if (nrows >= MAXROWS)
        return;
    trow *r = &table[nrows++];
    snprintf(r->name, sizeof r->name, "%s", name);
    snprintf(r->expect, sizeof r->expect, "%s", expect);
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(r->got, sizeof r->got, fmt, ap);
    va_end(ap);
    r->ok = ok;
}

typedef struct cam { double view[16], proj[16]; } cam;

static void cam_top(cam *c, double cx, double cz, double h, double y)
{
    const double eye[3] = { cx, y, cz }, dir[3] = { 0, -1, 0 }, up[3] = { 0, 0, -1 };
    elm_mat4_look_dir(eye, dir, up, c->view);
    elm_mat4_ortho(-h, h, -h, h, 0.01 * y, 2 * y, c->proj);
}

typedef struct result {
    float elm[IMG * IMG * 4], ref[IMG * IMG * 4], xelm[IMG * IMG * 4];
    uint8_t em[IMG * IMG], rm[IMG * IMG], xm[IMG * IMG];    /* xm: --edges exact */
    float cpu[IMG * IMG * 4];   /* the same apply shaded by the exact (CPU) path */
    uint8_t cm[IMG * IMG];
    double pos[IMG * IMG * 3];
    uint8_t hit[IMG * IMG];
    int nan;
    elm_status bake_st, apply_st, ref_st;
} result;

/* Every case also runs elm-apply --edges exact (the same map, filter and
 * camera) and compares its mask with the reference's, edge band included. */
static struct { int cases, diff_cases; uint64_t diff, base_diff, recv, ambiguous, rays; char worst[96]; } X;

/* Every case's apply runs on both shading paths (elm_shade_mode): the GPU
 * path (float, the default) above and the exact path (double, CPU); G
 * counts where they part. */
static struct {
    int cases, failed;
    uint64_t px, bytes_diff, off_by_one, lit_flip, cover_diff;
    double rel_max, dim_max;    /* see compare_paths */
    uint64_t rel_big;           /* channels off by more than 1e-4 relative */
} G;

static void compare_paths(const result *r)
{
    G.cases++;
    for (size_t i = 0; i < (size_t)IMG * IMG; i++) {
        uint8_t a = r->em[i], b = r->cm[i];
        G.px++;
        if (a == b)
            continue;
        G.bytes_diff++;
        if ((a == ELM_MASK_UNCOVERED) != (b == ELM_MASK_UNCOVERED))
            G.cover_diff++;
        else if ((a > 128) != (b > 128))
            G.lit_flip++;
        else if (abs((int)a - (int)b) <= 1 || (a == 127 && b == 129) || (a == 129 && b == 127))
            G.off_by_one++;
    }
    /* radiance: relative to the pixel where it is at least 1% of the
     * image's brightest (dimmer: N.L near 0, where float's N.L loses
     * relative precision), else relative to that brightest */
    double top = 0;
    for (size_t i = 0; i < (size_t)IMG * IMG * 4; i++)
        if (i % 4 != 3)
            top = fmax(top, fabs((double)r->cpu[i]));
    for (size_t i = 0; i < (size_t)IMG * IMG * 4; i++) {
        double a = r->elm[i], b = r->cpu[i], d = fabs(a - b), m = fmax(fabs(a), fabs(b));
        if (!(d > 0))
            continue;
        double rel = m >= 0.01 * top ? d / m : d / top;
        if (m >= 0.01 * top)
            G.rel_max = fmax(G.rel_max, rel);
        else
            G.dim_max = fmax(G.dim_max, rel);
        G.rel_big += rel > 1e-4;
    }
}

/* Bakes scene->lights[0] with desc, applies it with filter (and with
 * --edges exact into xm), renders the reference; everything into r. */
static void run_case(const elm_scene *s, const elm_bake_desc *desc, const cam *c, elm_shadow_filter filter,
                     result *r)
{
    memset(r, 0, sizeof *r);
    const elm_light *l = &s->lights[0];
    elm_bake_params p;
    elm_map *map = NULL;
    r->bake_st = elm_bake_params_resolve(s, l, desc, NULL, &p);
    elm_context_upload(ctx, s);
    if (r->bake_st == ELM_OK)
        r->bake_st = elm_bake_run(ctx, s, l, &p, NULL, NULL, &map);
    if (r->bake_st == ELM_OK) {
        elm_apply_desc d;
        memset(&d, 0, sizeof d);
        d.width = d.height = IMG;
        memcpy(d.view, c->view, sizeof d.view);
        memcpy(d.proj, c->proj, sizeof d.proj);
        d.filter = filter;
        d.pcf_radius = 1;
        d.threads = 2;
        const elm_map *mp[1] = { map };
        uint8_t *mm[1] = { r->em };
        d.shade = ELM_SHADE_GPU;
        d.maps = mp;
        d.map_count = 1;
        r->apply_st = elm_apply_run(ctx, s, &d, NULL, NULL, r->elm, mm);
        d.shade = ELM_SHADE_EXACT;
        uint8_t *cm[1] = { r->cm };
        d.maps = mp;
        d.map_count = 1;
        if (r->apply_st == ELM_OK && elm_apply_run(ctx, s, &d, NULL, NULL, r->cpu, cm) == ELM_OK)
            compare_paths(r);
        else
            G.failed++;
        d.shade = ELM_SHADE_DEFAULT;
        const elm_edges_api *api = elm_edges_entry();
        elm_edges *e = NULL;
        if (api->create(s, &l, 1, 2, NULL, &e, NULL) == ELM_OK) {
            d.edges = api->resolver(e);
            uint8_t *xm[1] = { r->xm };
            elm_apply_stats st;
            d.maps = mp;
            d.map_count = 1;
            if (elm_apply_run(ctx, s, &d, NULL, &st, r->xelm, xm) == ELM_OK) {
                X.cases++;
                X.ambiguous += st.edge_pixels;
                X.rays += st.edge_rays;
            } else {
                memset(r->xm, ELM_MASK_UNCOVERED, sizeof r->xm);
                X.diff_cases++;
            }
            api->destroy(e);
        }
    }
    elm_map_destroy(map);
    elm_ref *ref = NULL;
    r->ref_st = elm_ref_create(s, &(elm_ref_desc){ 2, { NULL, NULL } }, &ref, NULL);
    if (r->ref_st == ELM_OK) {
        elm_ref_render_desc rd;
        memset(&rd, 0, sizeof rd);
        rd.width = rd.height = IMG;
        memcpy(rd.view, c->view, sizeof rd.view);
        memcpy(rd.proj, c->proj, sizeof rd.proj);
        rd.lights = &l;
        rd.light_count = 1;
        uint8_t *mm[1] = { r->rm };
        elm_ref_surface surf = { r->pos, NULL, r->hit, NULL, NULL };
        r->ref_st = elm_ref_render(ref, &rd, NULL, NULL, r->ref, mm, &surf);
    }
    elm_ref_destroy(ref);
    if (r->apply_st == ELM_OK && r->ref_st == ELM_OK) {
        uint64_t n = 0;
        for (size_t i = 0; i < (size_t)IMG * IMG; i++) {
            if (r->rm[i] == ELM_MASK_UNCOVERED || r->xm[i] == ELM_MASK_UNCOVERED)
                continue;
            X.recv++;
            n += (r->xm[i] > 128) != (r->rm[i] == ELM_MASK_LIT);
            if (r->em[i] != ELM_MASK_UNCOVERED)
                X.base_diff += (r->em[i] > 128) != (r->rm[i] == ELM_MASK_LIT);
        }
        X.diff += n;
        if (n && !X.worst[0])
            snprintf(X.worst, sizeof X.worst, "case %d: %llu px", X.cases, (unsigned long long)n);
    }
    for (size_t i = 0; i < (size_t)IMG * IMG * 4; i++)
        if (!isfinite(r->elm[i]) || !isfinite(r->ref[i]))
            r->nan = 1;
}

/* false shadow / false lit over pixels both cover */
static void count(const result *r, int *fs, int *fl, int *recv)
{
    *fs = *fl = *recv = 0;
    for (size_t i = 0; i < (size_t)IMG * IMG; i++) {
        if (r->rm[i] == ELM_MASK_UNCOVERED || r->em[i] == ELM_MASK_UNCOVERED || !(r->elm[4 * i + 3] > 0.5f))
            continue;
        (*recv)++;
        int el = r->em[i] > 128, rl = r->rm[i] == ELM_MASK_LIT;
        if (rl && !el) (*fs)++;
        if (!rl && el) (*fl)++;
    }
}

/* false lit outside the reference's 1-pixel edge band */
static int false_lit_out(const result *r)
{
    int n = 0;
    for (int j = 0; j < IMG; j++)
        for (int i = 0; i < IMG; i++) {
            size_t k = (size_t)j * IMG + i;
            if (r->rm[k] != ELM_MASK_SHADOWED || r->em[k] == ELM_MASK_UNCOVERED || r->em[k] <= 128)
                continue;
            int band = 0;
            for (int dj = -1; dj <= 1; dj++)
                for (int di = -1; di <= 1; di++) {
                    int ii = i + di, jj = j + dj;
                    if (ii >= 0 && jj >= 0 && ii < IMG && jj < IMG && r->rm[(size_t)jj * IMG + ii] != r->rm[k])
                        band = 1;
                }
            n += !band;
        }
    return n;
}

static int mask_diff(const uint8_t *a, const uint8_t *b)
{
    int n = 0;
    for (size_t i = 0; i < (size_t)IMG * IMG; i++) {
        int sa = a[i] == ELM_MASK_UNCOVERED ? 2 : a[i] > 128, sb = b[i] == ELM_MASK_UNCOVERED ? 2 : b[i] > 128;
        n += sa != sb;
    }
    return n;
}

/* ------------------------------------------------------------ scenes */

static void quad(elm_scene *s, const double c[3], const double u[3], const double v[3], int32_t mat)
{
    elm_primitive *p = ts_add_mesh(s, 4, 6, mat);
    const double ab[4][2] = { { -1, -1 }, { 1, -1 }, { 1, 1 }, { -1, 1 } };
    double n[3] = { u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0] };
    double nl = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (int i = 0; i < 4; i++)
        for (int k = 0; k < 3; k++) {
            p->positions[3 * i + k] = (float)(c[k] + ab[i][0] * u[k] + ab[i][1] * v[k]);
            p->normals[3 * i + k] = (float)(n[k] / nl);
        }
    const uint32_t idx[6] = { 0, 1, 2, 0, 2, 3 };
    memcpy(p->indices, idx, sizeof idx);
    ts_bounds(p);
}

static void floor_plane(elm_scene *s, double h, int32_t m)
{
    const double c[3] = { 0, 0, 0 }, u[3] = { h, 0, 0 }, v[3] = { 0, 0, -h };
    quad(s, c, u, v, m);
}


static void aim(elm_light *l, const double pos[3], const double target[3])
{
    double d[3], n = 0;
    for (int k = 0; k < 3; k++) { l->position[k] = pos[k]; d[k] = target[k] - pos[k]; n += d[k] * d[k]; }
    n = sqrt(n);
    for (int k = 0; k < 3; k++) l->direction[k] = d[k] / n;
    double a[3] = { 0, 1, 0 };
    if (fabs(l->direction[1]) > 0.9) { a[0] = 1; a[1] = 0; }
    double dd = a[0] * l->direction[0] + a[1] * l->direction[1] + a[2] * l->direction[2], un = 0;
    for (int k = 0; k < 3; k++) { l->up[k] = a[k] - dd * l->direction[k]; un += l->up[k] * l->up[k]; }
    for (int k = 0; k < 3; k++) l->up[k] /= sqrt(un);
}

/* ------------------------------------------------------------ cases */

static result R;

static void acne_cases(void)
{
    const double angles[6] = { 0, 30, 60, 80, 85, 89 };
    const double ratios[4] = { 0, 10, 1e3, 1e5 };     /* 0: fitted (the default) */
    int worst_fs = 0, worst_near = 0, total_recv = 0, nan = 0;
    char worst_where[64] = "";
    for (int ai = 0; ai < 6; ai++)
        for (int ri = 0; ri < 4; ri++) {
            elm_scene *s;
            elm_scene_create(&s);
            floor_plane(s, 2.0, (int32_t)ts_add_material(s, 0.8f, 0.8f, 0.8f));
            elm_light *l = ts_add_light(s, ELM_LIGHT_SPOT, "spot");
            double th = angles[ai] * M_PI / 180, D = 5;
            const double pos[3] = { D * sin(th), D * cos(th), 0 }, tgt[3] = { 0, 0, 0 };
            aim(l, pos, tgt);
            l->outer_cone = 0.5f;
            l->inner_cone = 0.4f;
            elm_bake_desc d;
            memset(&d, 0, sizeof d);
            d.resolution = 512;
            if (ratios[ri] > 0) {
                d.far_plane = 2 * (D + 2.9);
                d.near_plane = d.far_plane / ratios[ri];
            }
            cam c;
            cam_top(&c, 0, 0, 2.0, 10);
            run_case(s, &d, &c, ELM_SHADOW_DEFAULT, &R);
            int fs, fl, recv;
            count(&R, &fs, &fl, &recv);
            total_recv += recv;
            nan |= R.nan;
            if (fs > worst_fs) {
                worst_fs = fs;
                snprintf(worst_where, sizeof worst_where, "%g deg, f/n %g", angles[ai], ratios[ri]);
            }
            run_case(s, &d, &c, ELM_SHADOW_NEAREST, &R);
            count(&R, &fs, &fl, &recv);
            if (fs > worst_near)
                worst_near = fs;
            elm_scene_destroy(s);
        }
    report(worst_fs == 0 && !nan && total_recv > 10000,
           "acne: unoccluded plane, 0/30/60/80/85/89 deg x f/n fitted/10/1e3/1e5 (24 bakes, 512^2, pcf:1)",
           "0 false-shadow pixels", "%d false-shadow pixels (worst: %s) over %d receivers", worst_fs,
           worst_where[0] ? worst_where : "none", total_recv);
    report(worst_near == 0, "acne, same 24 bakes, --filter nearest (the paper's test)", "0 false-shadow pixels",
           "worst case %d false-shadow pixels", worst_near);
}

/* a 1 m box on an 8 m floor, a spot (or the sun) at 45 degrees, all moved
 * by (T, 0, -T) and scaled by k */
static elm_scene *box_scene(double T, double k, int sun)
{
    elm_scene *s;
    elm_scene_create(&s);
    int32_t m = (int32_t)ts_add_material(s, 0.8f, 0.8f, 0.8f);
    floor_plane(s, 4.0, m);
    const double lo[3] = { -0.5, 0, -0.5 }, hi[3] = { 0.5, 1, 0.5 };
    ts_box(s, lo, hi, m);
    for (uint32_t i = 0; i < s->instance_count; i++) {
        double *w = s->instances[i].world;
        w[0] = w[5] = w[10] = k;
        w[12] = T;
        w[14] = -T;
    }
    elm_light *l = ts_add_light(s, sun ? ELM_LIGHT_DIRECTIONAL : ELM_LIGHT_SPOT, "key");
    const double pos[3] = { -3 * k + T, 3 * k, 1.5 * k - T }, tgt[3] = { 0.5 * k + T, 0, -0.5 * k - T };
    aim(l, pos, tgt);
    l->outer_cone = 0.7f;
    l->inner_cone = 0.6f;
    return s;
}

static void offset_cases(void)
{
    static uint8_t base_e[2][IMG * IMG], base_r[2][IMG * IMG];
    const double T[4] = { 0, 1e4, 1e5, 1e6 };
    for (int sun = 0; sun < 2; sun++)
        for (int ti = 0; ti < 4; ti++) {
            elm_scene *s = box_scene(T[ti], 1.0, sun);
            elm_bake_desc d;
            memset(&d, 0, sizeof d);
            d.resolution = 1024;
            cam c;
            cam_top(&c, 0.5 + T[ti], -0.5 - T[ti], 3.0, 10);
            run_case(s, &d, &c, ELM_SHADOW_DEFAULT, &R);
            elm_scene_destroy(s);
            if (ti == 0) {
                memcpy(base_e[sun], R.em, sizeof R.em);
                memcpy(base_r[sun], R.rm, sizeof R.rm);
                continue;
            }
            int de = mask_diff(base_e[sun], R.em), dr = mask_diff(base_r[sun], R.rm);
            char name[96];
            snprintf(name, sizeof name, "precision: %s scene translated by %g m", sun ? "sun" : "spot", T[ti]);
            report(de <= 8 && dr <= 4 && !R.nan && R.bake_st == ELM_OK, name,
                   "elm masks within 8 px (0.05%), reference within 4 px of T = 0",
                   "elm %d px differ, reference %d px", de, dr);
        }
}

static void scale_cases(void)
{
    static uint8_t base[IMG * IMG];
    const double K[3] = { 1, 1e-3, 1e3 };
    for (int ki = 0; ki < 3; ki++) {
        elm_scene *s = box_scene(0, K[ki], 0);
        elm_bake_desc d;
        memset(&d, 0, sizeof d);
        d.resolution = 1024;
        cam c;
        cam_top(&c, 0.5 * K[ki], -0.5 * K[ki], 3.0 * K[ki], 10 * K[ki]);
        run_case(s, &d, &c, ELM_SHADOW_DEFAULT, &R);
        elm_scene_destroy(s);
        if (ki == 0) {
            memcpy(base, R.em, sizeof base);
            continue;
        }
        int de = mask_diff(base, R.em), fs, fl, recv;
        count(&R, &fs, &fl, &recv);
        char name[96];
        snprintf(name, sizeof name, "scale: the box scene at %s scale (x%g)", K[ki] < 1 ? "millimetre" : "kilometre",
                 K[ki]);
        report(de <= 8 && !R.nan, name, "masks within 8 px of the metre-scale scene",
               "%d px differ; %d false-shadow, %d false-lit of %d receivers", de, fs, fl, recv);
    }
}

static void thin_wall_cases(void)
{
    for (int kind = 0; kind < 2; kind++) {
        elm_scene *s;
        elm_scene_create(&s);
        int32_t m = (int32_t)ts_add_material(s, 0.8f, 0.8f, 0.8f);
        floor_plane(s, 4.0, m);
        if (kind == 0) {
            const double lo[3] = { -1.5, 0.02, -0.0005 }, hi[3] = { 1.5, 1.2, 0.0005 };   /* 1 mm box wall */
            ts_box(s, lo, hi, m);
        } else {
            int32_t ds = (int32_t)ts_add_material(s, 0.8f, 0.8f, 0.8f);
            s->materials[ds].double_sided = 1;
            const double c[3] = { 0, 0.61, 0 }, u[3] = { 1.5, 0, 0 }, v[3] = { 0, 0.59, 0 };   /* zero thickness */
            quad(s, c, u, v, ds);
        }
        elm_light *l = ts_add_light(s, ELM_LIGHT_SPOT, "key");
        const double pos[3] = { 0, 2.5, 2.5 }, tgt[3] = { 0, 0, -1.0 };
        aim(l, pos, tgt);
        l->outer_cone = 0.75f;
        l->inner_cone = 0.7f;
        elm_bake_desc d;
        memset(&d, 0, sizeof d);
        d.resolution = 512;
        cam c;
        cam_top(&c, 0, -1.5, 2.0, 10);
        run_case(s, &d, &c, ELM_SHADOW_DEFAULT, &R);
        int fs, fl, recv;
        count(&R, &fs, &fl, &recv);
        int flo = false_lit_out(&R), shadow = 0;
        for (size_t i = 0; i < (size_t)IMG * IMG; i++)
            shadow += R.rm[i] == ELM_MASK_SHADOWED;
        report(flo == 0 && shadow > 1000 && !R.nan,
               kind ? "thin wall: a zero-thickness doubleSided quad, 20 cm above the floor"
                    : "thin wall: a 1 mm thick box wall, 2 cm above the floor",
               "0 false-lit (leaking) pixels outside the 1-px edge band",
               "%d outside the band (%d in all) of %d shadowed pixels", flo, fl, shadow);
        elm_scene_destroy(s);
    }
}

/* contact shadow of the 1 m box on the floor: how far from the box's
 * footprint elm's light still reaches into the true shadow, in texels */
static void contact_cases(void)
{
    const uint32_t res[2] = { 256, 1024 };
    for (int ri = 0; ri < 2; ri++) {
        elm_scene *s = box_scene(0, 1.0, 0);
        elm_bake_desc d;
        memset(&d, 0, sizeof d);
        d.resolution = res[ri];
        elm_bake_params p;
        elm_bake_params_resolve(s, &s->lights[0], &d, NULL, &p);
        cam c;
        cam_top(&c, 0.9, -0.9, 0.6, 10);        /* the box's far corner and its shadow */
        run_case(s, &d, &c, ELM_SHADOW_DEFAULT, &R);
        double worst = 0, worst_m = 0;
        int fl_px = 0;
        for (size_t i = 0; i < (size_t)IMG * IMG; i++) {
            if (!R.hit[i] || R.rm[i] != ELM_MASK_SHADOWED || R.em[i] <= 128 || R.em[i] == ELM_MASK_UNCOVERED)
                continue;
            const double *q = R.pos + 3 * i;
            if (q[1] > 1e-6)
                continue;           /* the floor only */
            double dx = fmax(0, fmax(-0.5 - q[0], q[0] - 0.5)), dz = fmax(0, fmax(-0.5 - q[2], q[2] - 0.5));
            double dist = sqrt(dx * dx + dz * dz);
            double L[3] = { q[0] - s->lights[0].position[0], q[1] - s->lights[0].position[1],
                            q[2] - s->lights[0].position[2] };
            double z = fabs(L[0] * s->lights[0].direction[0] + L[1] * s->lights[0].direction[1] +
                            L[2] * s->lights[0].direction[2]);
            double texel = 2 * z * tan(p.fov / 2) / p.resolution;
            if (dist > 10 * texel)
                continue;           /* a far shadow edge's staircase, not the contact */
            fl_px++;
            if (dist / texel > worst) {
                worst = dist / texel;
                worst_m = dist;
            }
        }
        char name[96];
        snprintf(name, sizeof name, "contact shadow: 1 m box on the floor, spot at 45 deg, %u^2 map", res[ri]);
        report(worst <= 2.0 && !R.nan, name, "elm's shadow starts within 2 texels of the contact edge (false-lit floor pixels within 10 texels of the box)",
               "%d such pixels, the farthest %.2f texels (%.1f mm) from the box", fl_px, worst,
               worst_m * 1e3);
        elm_scene_destroy(s);
    }
}

static void degenerate_cases(void)
{
    /* degenerate and near-coincident triangles */
    {
        elm_scene *s;
        elm_scene_create(&s);
        int32_t m = (int32_t)ts_add_material(s, 0.8f, 0.8f, 0.8f);
        floor_plane(s, 2.0, m);
        const double c[3] = { 0, 1e-6, 0 }, u[3] = { 1.5, 0, 0 }, v[3] = { 0, 0, -1.5 };
        quad(s, c, u, v, m);        /* a second floor 1 um above the first */
        elm_primitive *p = ts_add_mesh(s, 4, 12, m);
        const float pv[12] = { 0, 0.5f, 0, 0, 0.5f, 0, 1, 0.5f, 0, 2, 0.5f, 0 };   /* repeated, collinear */
        memcpy(p->positions, pv, sizeof pv);
        for (int i = 0; i < 4; i++) p->normals[3 * i + 1] = 1;
        const uint32_t idx[12] = { 0, 1, 2, 0, 2, 3, 1, 1, 1, 3, 3, 0 };
        memcpy(p->indices, idx, sizeof idx);
        ts_bounds(p);
        elm_light *l = ts_add_light(s, ELM_LIGHT_SPOT, "key");
        const double pos[3] = { 1, 3, 1 }, tgt[3] = { 0, 0, 0 };
        aim(l, pos, tgt);
        elm_bake_desc d;
        memset(&d, 0, sizeof d);
        d.resolution = 512;
        cam c2;
        cam_top(&c2, 0, 0, 2.0, 10);
        run_case(s, &d, &c2, ELM_SHADOW_DEFAULT, &R);
        int fs, fl, recv;
        count(&R, &fs, &fl, &recv);
        report(R.bake_st == ELM_OK && R.apply_st == ELM_OK && !R.nan && fs == 0,
               "degenerate: zero-area and collinear triangles, two floors 1 um apart",
               "a correct image: no NaN, 0 false-shadow pixels", "status %s/%s, NaN %d, %d false-shadow, %d false-lit",
               elm_status_string(R.bake_st), elm_status_string(R.apply_st), R.nan, fs, fl);
        elm_scene_destroy(s);
    }
    /* a light inside a closed box */
    for (int ds = 0; ds < 2; ds++) {
        elm_scene *s;
        elm_scene_create(&s);
        int32_t m = (int32_t)ts_add_material(s, 0.8f, 0.8f, 0.8f);
        floor_plane(s, 4.0, m);
        int32_t bm = (int32_t)ts_add_material(s, 0.8f, 0.8f, 0.8f);
        s->materials[bm].double_sided = ds;
        const double lo[3] = { -0.5, 0.1, -0.5 }, hi[3] = { 0.5, 1.1, 0.5 };
        ts_box(s, lo, hi, bm);
        elm_light *l = ts_add_light(s, ELM_LIGHT_POINT, "bulb");
        l->position[0] = 0; l->position[1] = 0.6; l->position[2] = 0;
        elm_bake_desc d;
        memset(&d, 0, sizeof d);
        d.resolution = 256;
        cam c;
        cam_top(&c, 0, 0, 3.0, 10);
        run_case(s, &d, &c, ELM_SHADOW_DEFAULT, &R);
        int elm_lit = 0, ref_lit = 0, fs, fl, recv;
        for (size_t i = 0; i < (size_t)IMG * IMG; i++) {
            elm_lit += R.em[i] > 128 && R.em[i] != ELM_MASK_UNCOVERED;
            ref_lit += R.rm[i] == ELM_MASK_LIT;
        }
        count(&R, &fs, &fl, &recv);
        if (ds)
            report(elm_lit == 0 && ref_lit == 0 && !R.nan,
                   "light inside a closed doubleSided box (point light, cube map)",
                   "nothing outside is lit (elm and reference)", "%d lit pixels (elm), %d (reference)", elm_lit,
                   ref_lit);
        else
            report(fs + fl <= recv / 200 && !R.nan,
                   "light inside a closed one-sided box (outward faces)",
                   "as glTF: back faces do not exist, the light gets out; elm = reference within 0.5%",
                   "%d lit pixels (elm), %d (reference); %d mismatched of %d", elm_lit, ref_lit, fs + fl, recv);
        elm_scene_destroy(s);
    }
    /* the camera at the light's position, looking where it looks */
    {
        elm_scene *s = box_scene(0, 1.0, 0);
        elm_light *l = &s->lights[0];
        cam c;
        const double up[3] = { l->up[0], l->up[1], l->up[2] };
        elm_mat4_look_dir(l->position, l->direction, up, c.view);
        elm_mat4_perspective(2 * l->outer_cone * 0.9, 1.0, 0.05, 0.0, c.proj);
        elm_bake_desc d;
        memset(&d, 0, sizeof d);
        d.resolution = 512;
        run_case(s, &d, &c, ELM_SHADOW_DEFAULT, &R);
        int fs, fl, recv, shadowed = 0;
        count(&R, &fs, &fl, &recv);
        for (size_t i = 0; i < (size_t)IMG * IMG; i++)
            shadowed += R.em[i] < 128;
        report(R.apply_st == ELM_OK && !R.nan && fs <= recv / 1000 && recv > 5000,
               "camera at the light's position (it sees only what the light sees)",
               "no NaN; false shadow only at silhouettes, <= 0.1% of receivers", "%d false-shadow, %d elm-shadowed pixels of %d receivers", fs,
               shadowed, recv);
        elm_scene_destroy(s);
    }
    /* grazing: the sun exactly in the floor's plane; a bulb on the floor */
    for (int g = 0; g < 2; g++) {
        elm_scene *s;
        elm_scene_create(&s);
        floor_plane(s, 2.0, (int32_t)ts_add_material(s, 0.8f, 0.8f, 0.8f));
        elm_light *l = ts_add_light(s, g ? ELM_LIGHT_POINT : ELM_LIGHT_DIRECTIONAL, "graze");
        if (g) {
            l->position[0] = 0.3; l->position[1] = 0; l->position[2] = 0.2;
        } else {
            l->direction[0] = 1; l->direction[1] = 0; l->direction[2] = 0;
            l->up[0] = 0; l->up[1] = 1; l->up[2] = 0;
        }
        elm_bake_desc d;
        memset(&d, 0, sizeof d);
        d.resolution = 256;
        cam c;
        cam_top(&c, 0, 0, 2.0, 10);
        run_case(s, &d, &c, ELM_SHADOW_DEFAULT, &R);
        double maxe = 0, maxr = 0;
        for (size_t i = 0; i < (size_t)IMG * IMG; i++) {
            maxe = fmax(maxe, R.elm[4 * i]);
            maxr = fmax(maxr, R.ref[4 * i]);
        }
        int ok = !R.nan && R.ref_st == ELM_OK && (R.bake_st != ELM_OK || (R.apply_st == ELM_OK && maxe <= 1e-6));
        report(ok && maxr == 0,
               g ? "grazing: a point light lying on the floor" : "grazing: the sun exactly in the floor's plane",
               "a correct image (N.L = 0: no light) or a clear error; never NaN",
               "bake %s, apply %s; max radiance elm %g, reference %g; NaN %d", elm_status_string(R.bake_st),
               elm_status_string(R.apply_st), maxe, maxr, R.nan);
        elm_scene_destroy(s);
    }
    /* a NaN vertex: a clear error before any rendering */
    {
        elm_scene *s;
        elm_scene_create(&s);
        floor_plane(s, 1.0, -1);
        s->meshes[0].primitives[0].positions[4] = NAN;
        ts_add_light(s, ELM_LIGHT_POINT, "bulb")->position[1] = 1;
        elm_error msg = { 0 };
        elm_status v = elm_scene_validate(s, &msg);
        elm_ref *r = NULL;
        elm_status rs = elm_ref_create(s, NULL, &r, NULL);
        elm_ref_destroy(r);
        report(v == ELM_ERR_INVALID_SCENE && rs == ELM_ERR_INVALID_SCENE && msg.message[0],
               "a NaN vertex position", "a clear error from validation and from the reference",
               "validate: %s (\"%.80s\"); reference: %s", elm_status_string(v), msg.message, elm_status_string(rs));
        elm_scene_destroy(s);
    }
}

int main(void)
{
    double t0 = (double)clock() / CLOCKS_PER_SEC;
    if (elm_context_create(&(elm_context_desc){ .threads = 2 }, &ctx) != ELM_OK) {
        CHECK_MSG(0, "no GL context");
        return check_summary("test_stress");
    }
    acne_cases();
    offset_cases();
    scale_cases();
    thin_wall_cases();
    contact_cases();
    degenerate_cases();
    report(X.diff == 0 && X.diff_cases == 0 && X.cases >= 40 && X.recv > 100000 && X.base_diff > 100,
           "--edges exact on every case above (the same maps, filters and cameras)",
           "0 mask pixels differ from the reference, edge band included",
           "%llu differ (%s; default: %llu) of %llu receivers in %d cases (%d failed); %llu ambiguous lookups, "
           "%llu rays", (unsigned long long)X.diff, X.worst[0] ? X.worst : "none", (unsigned long long)X.base_diff,
           (unsigned long long)X.recv, X.cases,
           X.diff_cases, (unsigned long long)X.ambiguous, (unsigned long long)X.rays);
    printf("GPU vs exact shade: %d cases (%d failed), %llu pixels: %llu mask bytes differ (%llu by one PCF step, "
           "%llu lit state, %llu coverage); radiance max rel %.3g (dim pixels: of the brightest %.3g), %llu channels > 1e-4\n",
           G.cases, G.failed, (unsigned long long)G.px, (unsigned long long)G.bytes_diff,
           (unsigned long long)G.off_by_one, (unsigned long long)G.lit_flip, (unsigned long long)G.cover_diff,
           G.rel_max, G.dim_max, (unsigned long long)G.rel_big);
    /* Where float and double part (see core/shade.c): a PCF fraction at
     * k + 1/2 of 1/255 (the bilinear weights come from a float texel
     * coordinate, about res * 2^-24 off: one mask step), the same weights
     * in a partly lit pixel's radiance (relative error up to about that
     * over the lit fraction), float sums and N.L. A lit state or the
     * coverage would need a depth within rounding of the stored one. */
    report(G.cases >= 60 && !G.failed && !G.lit_flip && !G.cover_diff && G.bytes_diff == G.off_by_one &&
               G.bytes_diff * 10000 <= G.px && G.rel_max <= 2e-3 && G.dim_max <= 1e-4,
           "GPU shade (float) against exact shade (double) on every case above",
           "the same lit state and coverage everywhere; mask bytes one PCF step apart on <= 0.01%; radiance "
           "within 0.2% (dim pixels: 1e-4 of the brightest)",
           "%llu of %llu mask bytes differ, all by one step; %llu lit, %llu coverage; radiance max %.2g (dim %.2g), "
           "%d cases", (unsigned long long)G.bytes_diff, (unsigned long long)G.px, (unsigned long long)G.lit_flip,
           (unsigned long long)G.cover_diff, G.rel_max, G.dim_max, G.cases);
    elm_context_destroy(ctx);
    const char *path = getenv("ELM_STRESS_TABLE");
    FILE *f = path ? fopen(path, "w") : NULL;
    printf("| case | expected | result | |\n|---|---|---|---|\n");
    if (f)
        fprintf(f, "| case | expected | result | |\n|---|---|---|---|\n");
    for (int i = 0; i < nrows; i++) {
        printf("| %s | %s | %s | %s |\n", table[i].name, table[i].expect, table[i].got, table[i].ok ? "pass" : "FAIL");
        if (f)
            fprintf(f, "| %s | %s | %s | %s |\n", table[i].name, table[i].expect, table[i].got,
                    table[i].ok ? "pass" : "FAIL");
    }
    if (f)
        fclose(f);
    printf("CPU time %.1f s\n", (double)clock() / CLOCKS_PER_SEC - t0);
    return check_summary("test_stress");
}
