/* test_edges.c - elm-apply --edges exact against the reference on a real
 * third-party scene (ToyCar, its 109k triangles under the benchmark's two
 * lights, two of its cameras), plus the resolver contract of the final
 * pass: no answer keeps the map's mask and light, an error aborts.
 * (The stress suite, test_stress.c, checks every one of its cases too.) */
#include "check.h"
#include "testscene.h"
#include "../../core/edges.h"
#include "../../ref/ref.h"
#include "../../formats/formats.h"

static elm_context *ctx;

/* receivers (both masks covered) whose lit state differs */
static uint64_t mask_diff(const uint8_t *elm, const uint8_t *ref, size_t n, uint64_t *recv)
{
    uint64_t d = 0;
    *recv = 0;
    for (size_t i = 0; i < n; i++) {
        if (elm[i] == ELM_MASK_UNCOVERED || ref[i] == ELM_MASK_UNCOVERED)
            continue;
        (*recv)++;
        d += (elm[i] > 128) != (ref[i] == ELM_MASK_LIT);
    }
    return d;
}

static void toycar(void)
{
    const char *dir = check_scenes_dir();
    if (!dir)
        return;
    char path[4200];
    snprintf(path, sizeof path, "%s/ToyCar/glTF/ToyCar.gltf", dir);
    elm_gltf_desc gd;
    memset(&gd, 0, sizeof gd);
    gd.path = path;
    elm_limits_resolve(&gd.limits);
    elm_scene *s = NULL;
    elm_error err = { 0 };
    CHECK_MSG(elm_gltf_load(&gd, &s, &err) == ELM_OK, "ToyCar: %s", err.message);
    if (!s)
        return;
    elm_light_def *defs = NULL;
    CHECK_MSG(elm_lights_file_apply("tests/bench/toycar-lights.json", &gd.limits, s, &defs, &err) == ELM_OK,
              "lights: %s", err.message);
    free(defs);
    CHECK(s->light_count == 2 && s->camera_count >= 2);
    if (s->light_count != 2 || s->camera_count < 2) {
        elm_scene_destroy(s);
        return;
    }
    elm_map *maps[2] = { NULL, NULL };
    const elm_light *lights[2] = { &s->lights[0], &s->lights[1] };
    elm_context_upload(ctx, s);
    for (int m = 0; m < 2; m++) {
        elm_bake_params p;
        CHECK(elm_bake_params_resolve(s, lights[m], NULL, NULL, &p) == ELM_OK);
        CHECK(elm_bake_run(ctx, s, lights[m], &p, NULL, NULL, &maps[m]) == ELM_OK);
    }
    const elm_edges_api *api = elm_edges_entry();
    elm_edges *e = NULL;
    CHECK(api->abi == ELM_EDGES_ABI && api->create(s, lights, 2, 2, NULL, &e, NULL) == ELM_OK);
    elm_ref *ref = NULL;
    CHECK(elm_ref_create(s, &(elm_ref_desc){ 2, { NULL, NULL } }, &ref, NULL) == ELM_OK);
    enum { W = 400, H = 300 };
    static float img[W * H * 4], ximg[W * H * 4], rimg[W * H * 4];
    static uint8_t em[2][W * H], xm[2][W * H], rm[2][W * H];
    for (uint32_t cam = 0; cam < 2 && maps[0] && maps[1] && e && ref; cam++) {
        elm_apply_desc d;
        memset(&d, 0, sizeof d);
        d.width = W;
        d.height = H;
        CHECK(elm_camera_matrices(&s->cameras[cam * 3], W, H, d.view, d.proj, NULL) == ELM_OK);
        d.threads = 2;
        const elm_map *mp[2] = { maps[0], maps[1] };
        uint8_t *mm[2] = { em[0], em[1] }, *xmm[2] = { xm[0], xm[1] }, *rmm[2] = { rm[0], rm[1] };
        elm_apply_stats st0, st;
        d.maps = mp;
        d.map_count = 2;
        CHECK(elm_apply_run(ctx, s, &d, NULL, &st0, img, mm) == ELM_OK);
        d.edges = api->resolver(e);
        d.maps = mp;
        d.map_count = 2;
        CHECK(elm_apply_run(ctx, s, &d, NULL, &st, ximg, xmm) == ELM_OK);
        elm_ref_render_desc rd;
        memset(&rd, 0, sizeof rd);
        rd.width = W;
        rd.height = H;
        memcpy(rd.view, d.view, sizeof rd.view);
        memcpy(rd.proj, d.proj, sizeof rd.proj);
        rd.lights = lights;
        rd.light_count = 2;
        CHECK(elm_ref_render(ref, &rd, NULL, NULL, rimg, rmm, NULL) == ELM_OK);
        for (int m = 0; m < 2; m++) {
            uint64_t recv, recv0;
            uint64_t dx = mask_diff(xm[m], rm[m], (size_t)W * H, &recv);
            uint64_t d0 = mask_diff(em[m], rm[m], (size_t)W * H, &recv0);
            printf("ToyCar camera %u, light %s: --edges exact %llu of %llu receivers differ from elm-ref "
                   "(default: %llu of %llu)\n", cam * 3, lights[m]->name, (unsigned long long)dx,
                   (unsigned long long)recv, (unsigned long long)d0, (unsigned long long)recv0);
            for (size_t i = 0, k = 0; i < (size_t)W * H && k < 20 && getenv("EDGES_DEBUG"); i++)
                if (xm[m][i] != ELM_MASK_UNCOVERED && rm[m][i] != ELM_MASK_UNCOVERED &&
                    (xm[m][i] > 128) != (rm[m][i] == ELM_MASK_LIT) && ++k)
                    printf("  (%zu,%zu) default %d exact %d ref %d\n", i % W, i / W, em[m][i], xm[m][i], rm[m][i]);
            CHECK_MSG(dx == 0, "ToyCar camera %u light %s: %llu mask pixels differ", cam * 3, lights[m]->name,
                      (unsigned long long)dx);
            CHECK(recv > 20000 && d0 > 0);      /* a real comparison, and one the default fails */
        }
        printf("ToyCar camera %u: %llu ambiguous lookups of %llu, %llu rays, %llu changed\n", cam * 3,
               (unsigned long long)st.edge_pixels, (unsigned long long)(2 * st.covered_pixels),
               (unsigned long long)st.edge_rays, (unsigned long long)st.edge_changed);
        CHECK(st.edge_pixels > 0 && st.edge_pixels < st.covered_pixels && st.edge_rays >= st.edge_pixels);
        CHECK(st0.edge_pixels == 0 && st0.edge_rays == 0);
    }
    elm_ref_destroy(ref);
    api->destroy(e);
    elm_map_destroy(maps[0]);
    elm_map_destroy(maps[1]);
    elm_scene_destroy(s);
}

/* ---- the resolver contract, on a sphere over a plane ---- */

typedef struct fake { elm_status rc; uint8_t answer; size_t calls, pixels, bad; } fake;

static elm_status fake_resolve(void *user, const elm_apply_desc *d, uint32_t map, const uint32_t *px, size_t n,
                               uint8_t *out, uint64_t *rays)
{
    fake *f = user;
    f->calls++;
    f->pixels += n;
    for (size_t i = 0; i < n; i++) {
        f->bad += !(px[i] < d->width * d->height && (i == 0 || px[i] > px[i - 1]) && map == 0);
        out[i] = f->answer;
    }
    *rays = n;
    return f->rc;
}

static void contract(void)
{
    elm_scene *s;
    elm_scene_create(&s);
    int32_t m = (int32_t)ts_add_material(s, 0.8f, 0.8f, 0.8f);
    ts_plane_y(s, 0.0, 2.0, m);
    const double c[3] = { 0, 0.6, 0 };
    ts_sphere(s, c, 0.4, 32, 16, m);
    elm_light *l = ts_add_light(s, ELM_LIGHT_POINT, "bulb");
    l->position[1] = 2.0;
    l->position[0] = 0.5;
    elm_bake_params p;
    elm_map *map = NULL;
    CHECK(elm_bake_params_resolve(s, l, NULL, NULL, &p) == ELM_OK);
    elm_context_upload(ctx, s);
    CHECK(elm_bake_run(ctx, s, l, &p, NULL, NULL, &map) == ELM_OK);
    if (!map) {
        elm_scene_destroy(s);
        return;
    }
    enum { N = 96 };
    static float a[N * N * 4], b[N * N * 4];
    static uint8_t ma[N * N], mb[N * N];
    elm_apply_desc d;
    memset(&d, 0, sizeof d);
    d.width = d.height = N;
    d.shade = ELM_SHADE_EXACT;  /* a resolver always shades on the exact path: like with like */
    const double eye[3] = { 0, 5, 0.01 }, dir[3] = { 0, -1, 0 }, up[3] = { 0, 0, -1 };
    elm_mat4_look_dir(eye, dir, up, d.view);
    elm_mat4_perspective(0.8, 1.0, 0.1, 20, d.proj);
    const elm_map *mp[1] = { map };
    uint8_t *pa[1] = { ma }, *pb[1] = { mb };
    d.maps = mp;
    d.map_count = 1;
    CHECK(elm_apply_run(ctx, s, &d, NULL, NULL, a, pa) == ELM_OK);
    /* no answer: everything as without the resolver */
    fake f = { ELM_OK, ELM_MASK_UNCOVERED, 0, 0, 0 };
    elm_edge_resolver r = { fake_resolve, &f };
    d.edges = &r;
    elm_apply_stats st;
    d.maps = mp;
    d.map_count = 1;
    CHECK(elm_apply_run(ctx, s, &d, NULL, &st, b, pb) == ELM_OK);
    CHECK(f.calls == 1 && f.pixels > 50 && f.bad == 0 && st.edge_pixels == 0 && st.edge_rays == f.pixels);
    CHECK(memcmp(ma, mb, sizeof ma) == 0 && memcmp(a, b, sizeof a) == 0);
    /* "all shadowed": the ambiguous pixels lose this light, nothing else changes */
    f = (fake){ ELM_OK, ELM_MASK_SHADOWED, 0, 0, 0 };
    d.maps = mp;
    d.map_count = 1;
    CHECK(elm_apply_run(ctx, s, &d, NULL, &st, b, pb) == ELM_OK);
    size_t changed = 0, bad = 0;
    for (size_t i = 0; i < (size_t)N * N; i++) {
        if (ma[i] == mb[i]) {
            bad += a[4 * i] != b[4 * i];
            continue;
        }
        changed++;
        bad += mb[i] != ELM_MASK_SHADOWED || fabsf(b[4 * i]) > 1e-6f;
    }
    CHECK(st.edge_pixels == f.pixels && changed > 0 && changed <= f.pixels && bad == 0);
    /* an error aborts the render with that status */
    f = (fake){ ELM_ERR_INTERRUPTED, ELM_MASK_LIT, 0, 0, 0 };
    d.maps = mp;
    d.map_count = 1;
    CHECK(elm_apply_run(ctx, s, &d, NULL, NULL, b, pb) == ELM_ERR_INTERRUPTED);
    elm_map_destroy(map);
    elm_scene_destroy(s);
}

int main(void)
{
    if (elm_context_create(&(elm_context_desc){ .threads = 2 }, &ctx) != ELM_OK) {
        CHECK_MSG(0, "no GL context");
        return check_summary("test_edges");
    }
    contract();
    toycar();
    elm_context_destroy(ctx);
    return check_summary("test_edges");
}
