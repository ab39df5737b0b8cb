/* test_accuracy.c - elm's final pass against the ray-cast reference where
 * users look: terminators of smooth curved surfaces and textured surfaces,
 * with default bake and apply settings (1024 maps, EXR with the incident
 * layer, pcf:0).
 *
 * Per case: every light baked with elm_bake_run (zero desc = defaults),
 * the camera image made by elm_apply_run, the reference by elm_ref_render,
 * then:
 *   over_abs    % of all pixels where some RGB channel is more than 0.05
 *               (linear, absolute) off the reference;
 *   over10_out  % of the lit pixels outside the 1-pixel edge band (as
 *               elm_compare: reference luminance >= 1% of its mean, and no
 *               8-neighbour in another reference state for any light) whose
 *               luminance is more than 10% off;
 *   rmse_out    elm_compare's relative RMSE of luminance outside the band.
 * Each case also runs with the incident layer ignored (the paper's RGB
 * path, elm_apply_desc.no_incident) and prints both, so the table shows
 * what the layer buys; the thresholds are asserted on the default path.
 * ACC_DUMP=DIR writes DIR/<case>-elm.exr, -paper.exr and -ref.exr. */
#include <fcntl.h>
#include <stdint.h>
#include <time.h>
#include <unistd.h>

#include "check.h"
#include "testscene.h"
#include "../../ref/ref.h"
#include "../../formats/formats.h"

#define MAX_LIGHTS 4

static elm_context *ctx;

typedef struct scores {
    double over_abs, over10_out, rmse_out;
    uint64_t lit_out, false_shadow, false_lit;
} scores;

typedef struct view {
    uint32_t w, h;
    double view[16], proj[16];
} view;

static double lum(const float *p)
{
    return 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2];
}

static void dump(const char *name, const char *suffix, const view *v, const float *px)
{
    const char *dir = getenv("ACC_DUMP");
    if (!dir)
        return;
    char path[4096];
    elm_error err = { 0 };
    snprintf(path, sizeof path, "%s/%s-%s.exr", dir, name, suffix);
    int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0)
        return;
    elm_frame_desc fd_desc;
    memset(&fd_desc, 0, sizeof fd_desc);
    fd_desc.format = ELM_FRAME_EXR;
    fd_desc.width = v->w;
    fd_desc.height = v->h;
    fd_desc.pixels = px;
    if (elm_frame_write_fd(fd, &fd_desc, &err) != ELM_OK)
        fprintf(stderr, "ACC_DUMP %s: %s\n", path, err.message);
    close(fd);
}

/* The scores of elm's image e (masks em) against the reference r (masks rm,
 * hit). */
static void score(const view *v, uint32_t nl, const float *e, const float *r, uint8_t *const *em,
                  uint8_t *const *rm, const uint8_t *hit, scores *out)
{
    size_t N = (size_t)v->w * v->h;
    uint64_t over = 0, lit = 0, bad = 0;
    double sum = 0;
    uint64_t pos = 0;
    for (size_t i = 0; i < N; i++)
        if (hit[i] && lum(r + 4 * i) > 0) {
            sum += lum(r + 4 * i);
            pos++;
        }
    double floor_y = pos ? 0.01 * sum / (double)pos : 0;
    for (uint32_t y = 0; y < v->h; y++)
        for (uint32_t x = 0; x < v->w; x++) {
            size_t i = (size_t)y * v->w + x;
            double d = 0;
            for (int k = 0; k < 3; k++)
                d = fmax(d, fabs((double)e[4 * i + k] - r[4 * i + k]));
            if (d > 0.05)
                over++;
            if (!hit[i] || !(e[4 * i + 3] > 0.5f) || !(lum(r + 4 * i) >= floor_y) || !(lum(r + 4 * i) > 0))
                continue;
            int band = 0;
            for (int dy = -1; dy <= 1 && !band; dy++)
                for (int dx = -1; dx <= 1 && !band; dx++) {
                    int xx = (int)x + dx, yy = (int)y + dy;
                    if (xx < 0 || yy < 0 || xx >= (int)v->w || yy >= (int)v->h) {
                        band = 1;
                        break;
                    }
                    size_t j = (size_t)yy * v->w + (size_t)xx;
                    if (!hit[j])
                        band = 1;
                    for (uint32_t l = 0; l < nl && !band; l++)
                        if (rm[l][j] != rm[l][i])
                            band = 1;
                }
            if (band)
                continue;
            lit++;
            double yr = lum(r + 4 * i), ye = lum(e + 4 * i);
            if (fabs(ye - yr) > 0.1 * yr) {
                bad++;
                if (getenv("ACC_BAD"))
                    printf("    bad %u,%u ref %.4g elm %.4g masks ref %u elm %u\n", x, y, yr, ye, rm[0][i], em[0][i]);
            }
        }
    out->over_abs = 100.0 * (double)over / (double)N;
    out->over10_out = lit ? 100.0 * (double)bad / (double)lit : 0;
    out->lit_out = lit;
    elm_compare_desc cd;
    memset(&cd, 0, sizeof cd);
    cd.width = v->w;
    cd.height = v->h;
    cd.ref_pixels = r;
    cd.elm_pixels = e;
    cd.ref_masks = (const uint8_t *const *)rm;
    cd.elm_masks = (const uint8_t *const *)em;
    cd.mask_count = nl;
    elm_radiance_metrics rad;
    elm_mask_metrics mm[MAX_LIGHTS];
    out->rmse_out = 1e9;
    out->false_shadow = out->false_lit = 0;
    if (elm_compare(&cd, mm, &rad) == ELM_OK) {
        out->rmse_out = 100.0 * rad.rel_rmse_out;
        for (uint32_t l = 0; l < nl; l++) {
            out->false_shadow += mm[l].false_shadow;
            out->false_lit += mm[l].false_lit;
        }
    }
}

/* Bakes every light of s with defaults, applies with and without the
 * incident layer, renders the reference; scores both. */
static int run(const char *name, const elm_scene *s, const view *v, scores *with, scores *paper)
{
    uint32_t nl = s->light_count < MAX_LIGHTS ? s->light_count : MAX_LIGHTS;
    size_t N = (size_t)v->w * v->h;
    float *e = malloc(N * 16), *p = malloc(N * 16), *r = malloc(N * 16);
    uint8_t *em[MAX_LIGHTS], *rm[MAX_LIGHTS], *hit = malloc(N);
    elm_map *maps[MAX_LIGHTS] = { 0 };
    const elm_light *lights[MAX_LIGHTS];
    int ok = e && p && r && hit;
    for (uint32_t l = 0; l < nl; l++) {
        em[l] = malloc(N);
        rm[l] = malloc(N);
        ok = ok && em[l] && rm[l];
        lights[l] = &s->lights[l];
    }
    double t0 = (double)clock() / CLOCKS_PER_SEC;
    elm_context_upload(ctx, s);
    for (uint32_t l = 0; l < nl && ok; l++) {
        elm_bake_params bp;
        ok = elm_bake_params_resolve(s, &s->lights[l], NULL, NULL, &bp) == ELM_OK &&
             elm_bake_run(ctx, s, &s->lights[l], &bp, NULL, NULL, &maps[l]) == ELM_OK;
        ok = ok && maps[l]->incident != NULL;
    }
    elm_apply_desc d;
    memset(&d, 0, sizeof d);
    d.width = v->w;
    d.height = v->h;
    memcpy(d.view, v->view, sizeof d.view);
    memcpy(d.proj, v->proj, sizeof d.proj);
    d.threads = 2;
    const elm_map *mp[MAX_LIGHTS];
    for (uint32_t l = 0; l < nl; l++)
        mp[l] = maps[l];
    d.maps = mp;
    d.map_count = nl;
    ok = ok && elm_apply_run(ctx, s, &d, NULL, NULL, e, em) == ELM_OK;
    d.no_incident = 1;
    d.maps = mp;
    d.map_count = nl;
    ok = ok && elm_apply_run(ctx, s, &d, NULL, NULL, p, NULL) == ELM_OK;
    elm_ref *ref = NULL;
    ok = ok && elm_ref_create(s, &(elm_ref_desc){ 2, { NULL, NULL } }, &ref, NULL) == ELM_OK;
    if (ok) {
        elm_ref_render_desc rd;
        memset(&rd, 0, sizeof rd);
        rd.width = v->w;
        rd.height = v->h;
        memcpy(rd.view, v->view, sizeof rd.view);
        memcpy(rd.proj, v->proj, sizeof rd.proj);
        rd.lights = lights;
        rd.light_count = nl;
        elm_ref_surface surf = { NULL, NULL, hit, NULL, NULL };
        ok = elm_ref_render(ref, &rd, NULL, NULL, r, rm, &surf) == ELM_OK;
    }
    elm_ref_destroy(ref);
    if (ok) {
        score(v, nl, e, r, em, rm, hit, with);
        /* the paper's path uses the same masks: only the radiance differs */
        score(v, nl, p, r, em, rm, hit, paper);
        dump(name, "elm", v, e);
        dump(name, "paper", v, p);
        dump(name, "ref", v, r);
        printf("  %-22s %4ux%-4u  >0.05 abs %7.4f%% (paper %7.4f%%)  >10%% out %7.4f%% (paper %7.4f%%)  "
               "rmse out %6.3f%% (paper %6.3f%%)  [%llu lit out, masks: %llu false shadow, %llu false lit; "
               "%.1f s cpu]\n",
               name, v->w, v->h, with->over_abs, paper->over_abs, with->over10_out, paper->over10_out,
               with->rmse_out, paper->rmse_out, (unsigned long long)with->lit_out,
               (unsigned long long)with->false_shadow, (unsigned long long)with->false_lit,
               (double)clock() / CLOCKS_PER_SEC - t0);
    }
    CHECK_MSG(ok, "%s: bake, apply or reference failed", name);
    for (uint32_t l = 0; l < nl; l++) {
        elm_map_destroy(maps[l]);
        free(em[l]);
        free(rm[l]);
    }
    free(e);
    free(p);
    free(r);
    free(hit);
    return ok;
}

/* A perspective camera looking at the scene's centre from direction dir
 * (world, need not be unit), framing its bounding sphere. */
static void fit_view(const elm_scene *s, const double dir[3], double fov_deg, uint32_t w, uint32_t h, view *v)
{
    double mn[3], mx[3], c[3], rad = 0;
    elm_scene_bounds(s, mn, mx);
    if (v->w == 1) {            /* the caller's box instead */
        memcpy(mn, v->view, sizeof mn);
        memcpy(mx, v->view + 3, sizeof mx);
    }
    for (int k = 0; k < 3; k++) {
        c[k] = 0.5 * (mn[k] + mx[k]);
        rad += 0.25 * (mx[k] - mn[k]) * (mx[k] - mn[k]);
    }
    rad = sqrt(rad);
    double n = sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
    /* the bounding sphere a little inside the image's height */
    double fov = fov_deg * M_PI / 180.0, dist = rad / sin(fov / 2) * 0.8;
    double eye[3], fwd[3], up[3] = { 0, 1, 0 };
    for (int k = 0; k < 3; k++) {
        eye[k] = c[k] + dir[k] / n * dist;
        fwd[k] = -dir[k] / n;
    }
    v->w = w;
    v->h = h;
    elm_mat4_look_dir(eye, fwd, up, v->view);
    elm_mat4_perspective(fov, (double)w / h, 0.05 * dist, 3 * dist, v->proj);
}

/* The light's up: a unit vector orthogonal to its direction. */
static void set_up(elm_light *l)
{
    double a[3] = { 0, 1, 0 };
    if (fabs(l->direction[1]) > 0.9) { a[0] = 1; a[1] = 0; }
    double d = a[0] * l->direction[0] + a[1] * l->direction[1] + a[2] * l->direction[2], un = 0;
    for (int k = 0; k < 3; k++) {
        l->up[k] = a[k] - d * l->direction[k];
        un += l->up[k] * l->up[k];
    }
    for (int k = 0; k < 3; k++)
        l->up[k] /= sqrt(un);
}

/* A spot light from direction dir at 3 bounding radii, cone just wider than
 * the scene, about 1 cd/m^2 on a white surface facing it. */
static void add_spot(elm_scene *s, const double dir[3])
{
    double mn[3], mx[3], c[3], rad = 0;
    elm_scene_bounds(s, mn, mx);
    for (int k = 0; k < 3; k++) {
        c[k] = 0.5 * (mn[k] + mx[k]);
        rad += 0.25 * (mx[k] - mn[k]) * (mx[k] - mn[k]);
    }
    rad = sqrt(rad);
    double n = sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]), dist = 3 * rad;
    elm_light *l = ts_add_light(s, ELM_LIGHT_SPOT, "AccSpot");
    for (int k = 0; k < 3; k++) {
        l->position[k] = c[k] + dir[k] / n * dist;
        l->direction[k] = -dir[k] / n;
    }
    set_up(l);
    l->outer_cone = (float)(1.3 * asin(1.0 / 3.0));
    l->inner_cone = 0.6f * l->outer_cone;
    l->intensity = (float)(M_PI * dist * dist);
}

static void add_sun(elm_scene *s, const double dir[3])
{
    elm_light *l = ts_add_light(s, ELM_LIGHT_DIRECTIONAL, "AccSun");
    double n = sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
    for (int k = 0; k < 3; k++)
        l->direction[k] = dir[k] / n;
    set_up(l);
    l->intensity = (float)M_PI;
}

static elm_scene *load(const char *path)
{
    elm_gltf_desc gd;
    memset(&gd, 0, sizeof gd);
    gd.path = path;
    elm_scene *s = NULL;
    elm_error err = { 0 };
    if (elm_gltf_load(&gd, &s, &err) != ELM_OK) {
        fprintf(stderr, "%s\n", err.message);
        CHECK_MSG(0, "cannot load %s", path);
        return NULL;
    }
    return s;
}

int main(void)
{
    setenv("LP_NUM_THREADS", "2", 0);
    if (elm_context_create(&(elm_context_desc){ .threads = 2 }, &ctx) != ELM_OK) {
        CHECK_MSG(0, "no GL context");
        return check_summary("test_accuracy");
    }
    printf("test_accuracy: elm (defaults) against elm-ref; 'paper' = the maps' RGB alone\n");
    scores w, p;

    /* 1. The sample room at 1024x683 from its camera: the sphere's
     * terminators (spot and bulb), the checker floor. */
    elm_scene *s = load("samples/room.gltf");
    if (s) {
        view v = { 1024, 683, { 0 }, { 0 } };
        CHECK(s->camera_count > 0 &&
              elm_camera_matrices(&s->cameras[0], v.w, v.h, v.view, v.proj, NULL) == ELM_OK);
        if (run("room", s, &v, &w, &p)) {
            CHECK_MSG(w.over_abs < 0.05, "room: %.4f%% of the pixels more than 0.05 off (goal < 0.05%%)",
                      w.over_abs);
            CHECK_MSG(w.over_abs < 0.5 * p.over_abs, "room: the incident layer should halve the error");
        }
        elm_scene_destroy(s);
    }

    /* 2. A smooth sphere (128 x 64, as the room's) on a floor under a spot
     * low enough that most of the terminator is in view. */
    if (elm_scene_create(&s) == ELM_OK) {
        const double c[3] = { 0, 1, 0 };
        ts_plane_y(s, 0.0, 4.0, -1);
        ts_sphere(s, c, 1.0, 128, 64, -1);
        elm_light *l = ts_add_light(s, ELM_LIGHT_SPOT, "Spot");
        l->position[0] = -3; l->position[1] = 3.5; l->position[2] = 1;
        double dl[3] = { 3, -2.5, -1 }, n = sqrt(9 + 6.25 + 1);
        for (int k = 0; k < 3; k++)
            l->direction[k] = dl[k] / n;
        set_up(l);
        l->intensity = 60;
        l->outer_cone = 0.7f;
        l->inner_cone = 0.45f;
        view v = { 1, 1, { -1.2, -0.2, -1.2, 1.2, 2.2, 1.2 }, { 0 } };
        const double dir[3] = { 2, 0.8, 2 };
        fit_view(s, dir, 40, 640, 480, &v);
        if (run("sphere-spot", s, &v, &w, &p))
            CHECK_MSG(w.over10_out < 0.1, "sphere: %.4f%% of the lit pixels outside the edge band more "
                      "than 10%% off (goal < 0.1%%)", w.over10_out);
        elm_scene_destroy(s);
    }

    /* 3. Textured glTF models of the Khronos samples. */
    const char *dir = check_scenes_dir();
    if (dir) {
        char path[4200];
        struct { const char *file, *name; int sun; double ldir[3], cdir[3]; } cases[] = {
            { "BoxTextured/glTF-Binary/BoxTextured.glb", "BoxTextured-sun", 1, { -0.4, -1, -0.3 }, { 1, 0.8, 1.4 } },
            { "CesiumMilkTruck/glTF-Binary/CesiumMilkTruck.glb", "CesiumMilkTruck-sun", 1, { -0.3, -1, -0.5 }, { 1.2, 0.7, 1 } },
            { "Duck/glTF-Binary/Duck.glb", "Duck-spot", 0, { 0.6, 1, 0.9 }, { 1, 0.6, 1.2 } },
        };
        for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
            snprintf(path, sizeof path, "%s/%s", dir, cases[i].file);
            if (!(s = load(path)))
                continue;
            s->light_count = 0;
            if (cases[i].sun)
                add_sun(s, cases[i].ldir);
            else
                add_spot(s, cases[i].ldir);
            view v = { 0, 0, { 0 }, { 0 } };
            fit_view(s, cases[i].cdir, 40, 640, 480, &v);
            if (run(cases[i].name, s, &v, &w, &p)) {
                CHECK_MSG(w.rmse_out <= 1.0, "%s: relative RMSE outside the edge band %.3f%% (goal <= 1%%)",
                          cases[i].name, w.rmse_out);
                if (!cases[i].sun)
                    CHECK_MSG(w.over10_out < 0.1, "%s: %.4f%% of the lit pixels outside the band more than "
                              "10%% off (goal < 0.1%%)", cases[i].name, w.over10_out);
            }
            elm_scene_destroy(s);
        }
    }
    elm_context_destroy(ctx);
    return check_summary("test_accuracy");
}
