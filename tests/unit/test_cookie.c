/* test_cookie.c - projected light textures ("cookies", elm.h
 * elm_cookie_type): a single white texel of a generated cookie lands where
 * the projection says, for a spot (over its cone), a directional light
 * (over its extent), a point light's cube face and an equirectangular
 * image, over a 4 x 4 m plane at y = 0:
 *   - the reference lookup (elm_ref_cookie) is 1 at the texel centre's
 *     analytic world position and 0 at its neighbours';
 *   - in the baked map, the ratio of the cookie light's RGB to the same
 *     light's without a cookie equals the reference lookup at every
 *     texel's point on the plane (the shader against the definition), and
 *     its centroid is the analytic position (spot, directional, cube);
 *   - in the image elm_apply_run makes from a camera looking straight
 *     down, the ratio's centroid is the analytic position too;
 *   - a white cookie changes nothing: the map is identical to the
 *     cookie-less one, bit for bit. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <fcntl.h>
#include <unistd.h>

#include "../../core/elm.h"
#include "../../ref/ref.h"
#include "../../formats/formats.h"
#include "check.h"
#include "testscene.h"

#define RES 64
#define IMG 128

/* An RGBA8 image of w x h, black, white at texel (x, y) (x < 0: all white). */
static uint32_t add_image(elm_scene *s, uint32_t w, uint32_t h, int x, int y)
{
    s->images = realloc(s->images, (s->image_count + 1) * sizeof *s->images);
    elm_image *im = &s->images[s->image_count];
    im->hdr = NULL;          /* not an EXR light texture */
    im->width = w;
    im->height = h;
    im->pixels = calloc((size_t)w * h, 4);
    for (uint32_t j = 0; j < h; j++)
        for (uint32_t i = 0; i < w; i++) {
            uint8_t *p = im->pixels + ((size_t)j * w + i) * 4;
            p[3] = 255;
            if (x < 0 || ((int)i == x && (int)j == y))
                p[0] = p[1] = p[2] = 255;
        }
    return s->image_count++;
}

static elm_scene *plane_scene(void)
{
    elm_scene *s = NULL;
    elm_scene_create(&s);
    uint32_t m = ts_add_material(s, 1, 1, 1);
    elm_primitive *p = ts_add_mesh(s, 4, 6, (int32_t)m);
    static const float v[12] = { -2, 0, -2, -2, 0, 2, 2, 0, 2, 2, 0, -2 };
    static const uint32_t idx[6] = { 0, 1, 2, 0, 2, 3 };
    memcpy(p->positions, v, sizeof v);
    memcpy(p->indices, idx, sizeof idx);
    for (int i = 0; i < 4; i++)
        p->normals[3 * i + 1] = 1;
    ts_bounds(p);
    return s;
}

static elm_light make_light(elm_light_type type, double px, double py, double pz, const double dir[3],
                            const double up[3])
{
    elm_light l;
    memset(&l, 0, sizeof l);
    l.name = "L";
    l.type = type;
    l.position[0] = px; l.position[1] = py; l.position[2] = pz;
    memcpy(l.direction, dir, sizeof l.direction);
    memcpy(l.up, up, sizeof l.up);
    l.color[0] = l.color[1] = l.color[2] = 1;
    l.intensity = 10;
    l.inner_cone = 0.45f;
    l.outer_cone = 0.5f;
    l.cookie_scale[0] = l.cookie_scale[1] = l.cookie_scale[2] = 1;
    return l;
}

static elm_map *bake(elm_context *ctx, elm_scene *s, const elm_light *l, elm_bake_params *p)
{
    elm_bake_desc d;
    memset(&d, 0, sizeof d);
    d.resolution = RES;
    elm_map *map = NULL;
    CHECK(elm_bake_params_resolve(s, l, &d, NULL, p) == ELM_OK);
    CHECK(elm_bake_run(ctx, s, l, p, NULL, NULL, &map) == ELM_OK);
    return map;
}

/* Where map texel (col, row) of face f sees the plane y = 0; 0 if it misses. */
static int texel_point(const elm_map *m, const elm_bake_params *p, int f, int col, int row, double out[3])
{
    double view[16], pv[16], inv[16];
    if (m->layout == ELM_LAYOUT_CUBE)
        elm_cube_face_view(p, f, view);
    else
        memcpy(view, m->view, sizeof view);
    elm_mat4_mul(m->proj, view, pv);
    if (!elm_mat4_invert(pv, inv))
        return 0;
    double x = 2.0 * (col + 0.5) / RES - 1.0;
    double y = m->layout == ELM_LAYOUT_CUBE ? 2.0 * (row + 0.5) / RES - 1.0 : 1.0 - 2.0 * (row + 0.5) / RES;
    double a[3], b[3];
    for (int e = 0; e < 2; e++) {
        double z = e ? 1.0 : -1.0, h[4];
        for (int r = 0; r < 4; r++)
            h[r] = inv[r] * x + inv[4 + r] * y + inv[8 + r] * z + inv[12 + r];
        double *o = e ? b : a;
        for (int k = 0; k < 3; k++)
            o[k] = h[k] / h[3];
    }
    if (!(fabs(b[1] - a[1]) > 1e-12))
        return 0;
    double t = -a[1] / (b[1] - a[1]);
    for (int k = 0; k < 3; k++)
        out[k] = a[k] + t * (b[k] - a[k]);
    return fabs(out[0]) < 2 && fabs(out[2]) < 2;
}

/* The map check: ratio = reference lookup at every texel; centroid. */
static void check_map(const char *what, elm_context *ctx, elm_scene *s, elm_light *l, const double want[3],
                      int centroid, double texel_m)
{
    elm_light plain = *l;
    plain.cookie = ELM_COOKIE_NONE;
    elm_bake_params p, pp;
    elm_map *m = bake(ctx, s, l, &p), *m0 = bake(ctx, s, &plain, &pp);
    if (!m || !m0) {
        elm_map_destroy(m);
        elm_map_destroy(m0);
        return;
    }
    double worst = 0, sw = 0, sx = 0, sz = 0;
    uint64_t n = 0;
    int faces = m->layout == ELM_LAYOUT_CUBE ? 6 : 1;
    for (int f = 0; f < faces; f++)
        for (int row = 0; row < RES; row++)
            for (int col = 0; col < RES; col++) {
                size_t i = ((size_t)f * RES + (size_t)row) * RES + (size_t)col;
                double q[3], ck[3];
                float base = m0->pixels[4 * i];
                if (!(base > 1e-6f) || !texel_point(m, &p, f, col, row, q))
                    continue;
                double ratio = m->pixels[4 * i] / base;
                elm_ref_cookie(s, l, q, ck);
                double d = fabs(ratio - ck[0]);
                worst = d > worst ? d : worst;
                sw += ratio;
                sx += ratio * q[0];
                sz += ratio * q[2];
                n++;
            }
    printf("%s: %llu texels on the plane, max |shader - elm_ref_cookie| %.4f", what, (unsigned long long)n, worst);
    CHECK_MSG(n > 1000, "%s: %llu texels", what, (unsigned long long)n);
    CHECK_MSG(worst < 0.02, "%s: the baked cookie differs from the definition by %.4f", what, worst);
    if (centroid && sw > 0) {
        double cx = sx / sw, cz = sz / sw;
        printf(", centroid (%.4f, %.4f), analytic (%.4f, %.4f)", cx, cz, want[0], want[2]);
        CHECK_MSG(fabs(cx - want[0]) < 0.1 * texel_m && fabs(cz - want[2]) < 0.1 * texel_m,
                  "%s: the lit texel's centre is at (%.4f, %.4f), not (%.4f, %.4f)", what, cx, cz, want[0], want[2]);
    }
    printf("\n");
    if (centroid) {
        /* the final pass, from straight above (orthographic, 4 x 4 m) */
        elm_apply_desc d;
        memset(&d, 0, sizeof d);
        d.width = d.height = IMG;
        double eye[3] = { 0, 5, 0 }, down[3] = { 0, -1, 0 }, up[3] = { 0, 0, -1 };
        elm_mat4_look_dir(eye, down, up, d.view);
        elm_mat4_ortho(-2, 2, -2, 2, 0.1, 10, d.proj);
        d.threads = 2;
        float *a = malloc(sizeof(float) * 4 * IMG * IMG), *a0 = malloc(sizeof(float) * 4 * IMG * IMG);
        const elm_map *one = m, *zero = m0;
        d.maps = &one;
        d.map_count = 1;
        CHECK(elm_apply_run(ctx, s, &d, NULL, NULL, a, NULL) == ELM_OK);
        d.maps = &zero;
        d.map_count = 1;
        CHECK(elm_apply_run(ctx, s, &d, NULL, NULL, a0, NULL) == ELM_OK);
        sw = sx = sz = 0;
        for (int y = 0; y < IMG; y++)
            for (int x = 0; x < IMG; x++) {
                size_t i = (size_t)y * IMG + (size_t)x;
                if (!(a0[4 * i] > 1e-6f))
                    continue;
                double r = a[4 * i] / a0[4 * i];
                sw += r;
                sx += r * (-2.0 + 4.0 * (x + 0.5) / IMG);
                sz += r * (-2.0 + 4.0 * (y + 0.5) / IMG);
            }
        double cx = sw > 0 ? sx / sw : NAN, cz = sw > 0 ? sz / sw : NAN;
        printf("%s, applied: centroid (%.4f, %.4f)\n", what, cx, cz);
        CHECK_MSG(fabs(cx - want[0]) < 0.1 * texel_m && fabs(cz - want[2]) < 0.1 * texel_m,
                  "%s: in the applied image the lit texel's centre is at (%.4f, %.4f), not (%.4f, %.4f)", what, cx,
                  cz, want[0], want[2]);
        free(a);
        free(a0);
    }
    elm_map_destroy(m);
    elm_map_destroy(m0);
}

/* elm_ref_cookie: 1 at the texel centre, 0 at the neighbours' (offset by
 * one texel's step in world space, du and dv). */
static void check_ref(const char *what, const elm_scene *s, const elm_light *l, const double p[3], const double du[3],
                      const double dv[3])
{
    double c[3];
    elm_ref_cookie(s, l, p, c);
    CHECK_MSG(fabs(c[0] - 1) < 1e-6 && fabs(c[1] - 1) < 1e-6 && fabs(c[2] - 1) < 1e-6,
              "%s: elm_ref_cookie at the texel centre is %g", what, c[0]);
    for (int k = 0; k < 4; k++) {
        double sg = k & 1 ? -1 : 1, q[3];
        for (int j = 0; j < 3; j++)
            q[j] = p[j] + sg * (k < 2 ? du[j] : dv[j]);
        elm_ref_cookie(s, l, q, c);
        CHECK_MSG(fabs(c[0]) < 1e-6, "%s: elm_ref_cookie one texel off (%d) is %g", what, k, c[0]);
    }
}

static void write_text(const char *dir, const char *name, const char *text)
{
    char path[512];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "w");
    if (f) {
        fputs(text, f);
        fclose(f);
    }
}

/* Light files applied one after another: a texture added, replaced,
 * kept, dropped by null and by a new type; the images stay the scene's
 * and every name string is freed once (run under ASan: make asan). */
static void check_files(void)
{
    char dir[] = "/tmp/elm-cookie.XXXXXX", path[512];
    elm_error err = { 0 };
    if (!mkdtemp(dir)) {
        CHECK(0);
        return;
    }
    uint8_t px[16] = { 0, 255, 0, 255, 255, 0, 255, 0, 0, 255, 0, 255, 255, 0, 255, 0 };
    static const char *const names[2] = { "a.png", "b.png" };
    for (int k = 0; k < 2; k++) {
        snprintf(path, sizeof path, "%s/%s", dir, names[k]);
        int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0600);
        elm_gray_png_desc gd = { .pixels = px, .width = 4, .height = 4u >> k };
        CHECK(fd >= 0 && elm_gray_png_write_fd(fd, &gd, &err) == ELM_OK);
        close(fd);
    }
    elm_scene *s = plane_scene();
    static const struct {
        const char *json;
        elm_cookie_type kind;
        const char *name;       /* first name of cookie_name */
        uint32_t images;        /* scene->image_count after */
    } steps[] = {
        { "{\"lights\": [{\"name\": \"K\", \"type\": \"spot\", \"position\": [0, 2, 0], \"direction\": [0, -1, 0], "
          "\"texture\": \"a.png\", \"textureScale\": 2}]}", ELM_COOKIE_PROJECT, "a.png", 1 },
        { "{\"lights\": [{\"name\": \"K\", \"intensity\": 5}]}", ELM_COOKIE_PROJECT, "a.png", 1 },
        { "{\"lights\": [{\"name\": \"K\", \"texture\": \"b.png\"}]}", ELM_COOKIE_PROJECT, "b.png", 2 },
        { "{\"lights\": [{\"name\": \"K\", \"type\": \"point\", \"texture\": [\"a.png\", \"a.png\", \"a.png\", "
          "\"a.png\", \"a.png\", \"a.png\"]}]}", ELM_COOKIE_CUBE, "a.png", 8 },
        { "{\"lights\": [{\"name\": \"K\", \"type\": \"spot\", \"direction\": [0, -1, 0]}]}", ELM_COOKIE_NONE, NULL, 8 },
        { "{\"lights\": [{\"name\": \"K\", \"texture\": \"b.png\"}]}", ELM_COOKIE_PROJECT, "b.png", 9 },
        { "{\"lights\": [{\"name\": \"K\", \"texture\": null}]}", ELM_COOKIE_NONE, NULL, 9 },
        /* refused: nothing changes */
        { "{\"lights\": [{\"name\": \"K\", \"texture\": \"a.png\"}, {\"name\": \"J\", \"type\": \"point\", "
          "\"position\": [0, 1, 0], \"texture\": \"c.png\"}]}", ELM_COOKIE_NONE, NULL, 9 },
    };
    for (size_t i = 0; i < sizeof steps / sizeof steps[0]; i++) {
        write_text(dir, "l.json", steps[i].json);
        snprintf(path, sizeof path, "%s/l.json", dir);
        elm_status st = elm_lights_file_apply(path, NULL, s, NULL, &err);
        int last = i + 1 == sizeof steps / sizeof steps[0];
        CHECK_MSG(last ? st == ELM_ERR_IO && strstr(err.message, "lights[1] \"J\": texture 'c.png': cannot open")
                       : st == ELM_OK, "step %zu: %s", i, err.message);
        const elm_light *l = &s->lights[0];
        CHECK_MSG(l->cookie == steps[i].kind, "step %zu: kind %d", i, (int)l->cookie);
        CHECK_MSG(steps[i].name ? l->cookie_name && strcmp(l->cookie_name, steps[i].name) == 0 : !l->cookie_name,
                  "step %zu: name", i);
        CHECK_MSG(s->image_count == steps[i].images, "step %zu: %u images", i, s->image_count);
        CHECK(l->cookie != ELM_COOKIE_PROJECT || l->cookie_scale[0] == (i < 2 ? 2.0f : 1.0f));
        elm_error msg = { 0 };
        CHECK_MSG(elm_scene_validate(s, &msg) == ELM_OK, "step %zu: %s", i, msg.message);
    }
    elm_scene_destroy(s);
    static const char *const files[3] = { "a.png", "b.png", "l.json" };
    for (int k = 0; k < 3; k++) {
        snprintf(path, sizeof path, "%s/%s", dir, files[k]);
        unlink(path);
    }
    rmdir(dir);
}

int main(void)
{
    check_files();
    elm_scene *s = plane_scene();
    uint32_t dot = add_image(s, 8, 8, 5, 2), white = add_image(s, 8, 8, -1, 0), black = add_image(s, 8, 8, 8, 8);
    uint32_t equi = add_image(s, 16, 8, 11, 6);
    elm_context *ctx = NULL;
    CHECK(elm_context_create(&(elm_context_desc){ .threads = 2 }, &ctx) == ELM_OK);
    if (!ctx)
        return check_summary("test_cookie");
    static const double down[3] = { 0, -1, 0 }, north[3] = { 0, 0, -1 }, up[3] = { 0, 1, 0 };

    /* spot at 2 m, pointing down, up = -z: texel (5, 2) of 8 at
     * x = (5.5/8 - 0.5) * 2 * 2 tan(0.5), z = -(0.5 - 2.5/8) * 2 * 2 tan(0.5) */
    elm_light spot = make_light(ELM_LIGHT_SPOT, 0, 2, 0, down, north);
    spot.cookie = ELM_COOKIE_PROJECT;
    spot.cookie_images[0] = dot;
    double w = 4 * tan(0.5);                /* the cone's square on the plane */
    double ps[3] = { (5.5 / 8 - 0.5) * w, 0, -(0.5 - 2.5 / 8) * w };
    double du[3] = { w / 8, 0, 0 }, dv[3] = { 0, 0, w / 8 };
    check_ref("spot", s, &spot, ps, du, dv);
    check_map("spot", ctx, s, &spot, ps, 1, w / 8);
    {
        /* behind the light: nothing */
        double q[3] = { 0, 3, 0 }, c[3];
        elm_ref_cookie(s, &spot, q, c);
        CHECK(c[0] == 0);
    }

    /* directional, extent 3 x 3 m centred on (0, 5, 0): texel (5, 2) at
     * x = (5.5/8 - 0.5) * 3, z = -(0.5 - 2.5/8) * 3; it repeats every 3 m */
    elm_light sun = make_light(ELM_LIGHT_DIRECTIONAL, 0, 5, 0, down, north);
    sun.cookie = ELM_COOKIE_PROJECT;
    sun.cookie_images[0] = dot;
    sun.cookie_extent[0] = sun.cookie_extent[1] = 3;
    double pd[3] = { (5.5 / 8 - 0.5) * 3, 0, -(0.5 - 2.5 / 8) * 3 };
    double dd[3] = { 3.0 / 8, 0, 0 }, de[3] = { 0, 0, 3.0 / 8 };
    check_ref("directional", s, &sun, pd, dd, de);
    double pr[3] = { pd[0] - 3, 0, pd[2] + 6 };
    check_ref("directional, repeated", s, &sun, pr, dd, de);
    check_map("directional", ctx, s, &sun, pd, 1, 3.0 / 8);

    /* point light at 2 m, frame = world: the -Y face (3) has the white
     * texel (5, 2): sc = x, tc = -z over ma = 2: x = (2 * 5.5/8 - 1) * 2,
     * z = -(2 * 2.5/8 - 1) * 2 */
    elm_light bulb = make_light(ELM_LIGHT_POINT, 0, 2, 0, north, up);
    bulb.cookie = ELM_COOKIE_CUBE;
    for (int f = 0; f < 6; f++)
        bulb.cookie_images[f] = f == 3 ? dot : black;
    double pc[3] = { (2 * 5.5 / 8 - 1) * 2, 0, -(2 * 2.5 / 8 - 1) * 2 };
    double dc[3] = { 0.5, 0, 0 }, dz[3] = { 0, 0, 0.5 };
    check_ref("cube", s, &bulb, pc, dc, dz);
    check_map("cube", ctx, s, &bulb, pc, 1, 0.5);

    /* equirectangular 16 x 8: texel (11, 6) is longitude (11.5/16 - 0.5) * 2 pi
     * (towards +x from the light's -z), latitude (0.5 - 6.5/8) * pi */
    elm_light eq = bulb;
    eq.cookie = ELM_COOKIE_EQUIRECT;
    eq.cookie_images[0] = equi;
    double lon = (11.5 / 16 - 0.5) * 2 * M_PI, lat = (0.5 - 6.5 / 8) * M_PI;
    double dir[3] = { cos(lat) * sin(lon), sin(lat), -cos(lat) * cos(lon) }, t = 2 / -dir[1];
    double pe[3] = { t * dir[0], 0, t * dir[2] };
    {
        double c[3];
        elm_ref_cookie(s, &eq, pe, c);
        CHECK_MSG(fabs(c[0] - 1) < 1e-6, "equirect: elm_ref_cookie at the texel centre is %g", c[0]);
        /* one texel west and east (longitude +-22.5 degrees) */
        for (int k = -1; k <= 1; k += 2) {
            double l2 = lon + k * M_PI / 8, d2[3] = { cos(lat) * sin(l2), sin(lat), -cos(lat) * cos(l2) };
            double q[3] = { t * d2[0], 0, t * d2[2] };
            elm_ref_cookie(s, &eq, q, c);
            CHECK_MSG(fabs(c[0]) < 1e-6, "equirect: one texel off (%d): %g", k, c[0]);
        }
    }
    check_map("equirect", ctx, s, &eq, pe, 0, 0);

    /* a white cookie (texels 255 = 1.0 after sRGB decoding) is the light
     * without one, bit for bit */
    elm_light ws = spot, wp = spot;
    ws.cookie_images[0] = white;
    wp.cookie = ELM_COOKIE_NONE;
    elm_bake_params p1, p2;
    elm_map *m1 = bake(ctx, s, &ws, &p1), *m2 = bake(ctx, s, &wp, &p2);
    if (m1 && m2) {
        size_t n = (size_t)m1->width * m1->height;
        CHECK_MSG(memcmp(m1->pixels, m2->pixels, n * 16) == 0, "white cookie: RGBA differs");
        CHECK_MSG(memcmp(m1->incident, m2->incident, n * 12) == 0, "white cookie: the incident layer differs");
    }
    elm_map_destroy(m1);
    elm_map_destroy(m2);
    /* textureScale multiplies */
    ws.cookie_scale[0] = 0.5f;
    ws.cookie_scale[1] = 2.0f;
    double c[3];
    elm_ref_cookie(s, &ws, ps, c);
    CHECK(c[0] == 0.5 && c[1] == 2.0 && c[2] == 1.0);

    elm_error msg = { 0 };
    s->lights = calloc(1, sizeof *s->lights);
    s->lights[0] = bulb;
    s->lights[0].name = elm_scene_strdup("L");
    s->light_count = 1;
    CHECK(elm_scene_validate(s, &msg) == ELM_OK);
    s->lights[0].cookie_images[2] = equi;       /* a 16 x 8 face */
    CHECK(elm_scene_validate(s, &msg) == ELM_ERR_INVALID_SCENE && strstr(msg.message, "square"));
    s->lights[0].cookie = ELM_COOKIE_PROJECT;   /* a point light has no cone */
    CHECK(elm_scene_validate(s, &msg) == ELM_ERR_INVALID_SCENE);
    s->lights[0].cookie = ELM_COOKIE_EQUIRECT;
    s->lights[0].cookie_images[0] = 99;
    CHECK(elm_scene_validate(s, &msg) == ELM_ERR_INVALID_SCENE && strstr(msg.message, "out of range"));
    s->lights[0].cookie = ELM_COOKIE_NONE;

    elm_context_destroy(ctx);
    elm_scene_destroy(s);
    return check_summary("test_cookie");
}
