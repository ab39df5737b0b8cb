/* test_ref.c - the reference renderer (ref/ref.c) against analytic scenes.
 *
 * The reference is the ground truth of elm's benchmark, so it is held to
 * closed forms here, not to elm:
 *   - a sphere over a plane with a point light: the shadow on the plane is
 *     the conic of points whose segment to the light meets the sphere;
 *     compared per pixel (outside a 1-pixel band, and the sphere mesh's
 *     own polygon error);
 *   - each shading term: Lambert (point, directional), the inverse square
 *     law, the spot falloff and its cone, the range window, base colour
 *     textures (sRGB decode, bilinear, wrap modes, KHR_texture_transform,
 *     nearest), vertex colours, emissive, alpha MASK holes in the image
 *     and in the shadow, one-sided and doubleSided rules, mirrored
 *     instances, and the metrics of ref/metrics.c on hand-made masks.
 * Cameras are orthographic and look straight down (-Y) so that pixel
 * (i, j) sees the floor point x = -h + (i + 0.5) 2h / W,
 * z = -h + (j + 0.5) 2h / H. */
#include <stdint.h>

#include "check.h"
#include "testscene.h"
#include "../../ref/ref.h"

#define IMG 128

typedef struct view {
    double view[16], proj[16];
    double h;                   /* half extent of the ortho window */
} view;

static void top_view(view *v, double cx, double cz, double h, double height)
{
    const double eye[3] = { cx, height, cz }, dir[3] = { 0, -1, 0 }, up[3] = { 0, 0, -1 };
    elm_mat4_look_dir(eye, dir, up, v->view);
    elm_mat4_ortho(-h, h, -h, h, 0.01, 2 * height, v->proj);
    v->h = h;
}

static void pixel_xz(const view *v, double cx, double cz, int i, int j, double *x, double *z)
{
    *x = cx - v->h + (i + 0.5) * 2 * v->h / IMG;
    *z = cz - v->h + (j + 0.5) * 2 * v->h / IMG;
}

typedef struct out {
    float px[IMG * IMG * 4];
    uint8_t m[4][IMG * IMG];
} out;

static elm_status render(const elm_scene *s, const view *v, uint32_t nl, out *o)
{
    elm_ref *r = NULL;
    elm_status st = elm_ref_create(s, &(elm_ref_desc){ 2, { NULL, NULL } }, &r, NULL);
    if (st != ELM_OK)
        return st;
    const elm_light *lights[4];
    for (uint32_t i = 0; i < nl; i++)
        lights[i] = &s->lights[i];
    elm_ref_render_desc d;
    memset(&d, 0, sizeof d);
    d.width = d.height = IMG;
    memcpy(d.view, v->view, sizeof d.view);
    memcpy(d.proj, v->proj, sizeof d.proj);
    d.lights = lights;
    d.light_count = nl;
    uint8_t *masks[4] = { o->m[0], o->m[1], o->m[2], o->m[3] };
    st = elm_ref_render(r, &d, NULL, NULL, o->px, masks, NULL);
    elm_ref_destroy(r);
    return st;
}

static double dot(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

/* A quad c + a u + b v, |a|, |b| <= 1, CCW seen from u x v. */
static elm_primitive *add_quad(elm_scene *s, const double c[3], const double u[3], const double v[3], int32_t mat)
{
    elm_primitive *p = ts_add_mesh(s, 4, 6, mat);
    const double ab[4][2] = { { -1, -1 }, { 1, -1 }, { 1, 1 }, { -1, 1 } };
    double n[3] = { u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0] };
    double nl = sqrt(dot(n, n));
    for (int i = 0; i < 4; i++)
        for (int k = 0; k < 3; k++) {
            p->positions[3 * i + k] = (float)(c[k] + ab[i][0] * u[k] + ab[i][1] * v[k]);
            p->normals[3 * i + k] = (float)(n[k] / nl);
        }
    const uint32_t idx[6] = { 0, 1, 2, 0, 2, 3 };
    memcpy(p->indices, idx, sizeof idx);
    p->texcoords[0] = malloc(8 * sizeof(float));
    const float uv[8] = { 0, 0, 1, 0, 1, 1, 0, 1 };
    memcpy(p->texcoords[0], uv, sizeof uv);
    ts_bounds(p);
    return p;
}

/* floor y = 0, half size h, facing +Y (u = +x, v = -z gives +Y) */
static elm_primitive *add_floor(elm_scene *s, double h, int32_t mat)
{
    const double c[3] = { 0, 0, 0 }, u[3] = { h, 0, 0 }, v[3] = { 0, 0, -h };
    return add_quad(s, c, u, v, mat);
}

/* ------------------------------------------------------------ sphere */

static void test_sphere_shadow(void)
{
    elm_scene *s;
    elm_scene_create(&s);
    int32_t m = (int32_t)ts_add_material(s, 0.8f, 0.8f, 0.8f);
    add_floor(s, 4.0, m);
    const double sc[3] = { 0.3, 1.0, -0.2 }, sr = 0.5;
    ts_sphere(s, sc, sr, 256, 128, m);
    elm_light *l = ts_add_light(s, ELM_LIGHT_POINT, "bulb");
    l->position[0] = -0.6; l->position[1] = 3.0; l->position[2] = 0.4;
    l->intensity = 10;
    view v;
    top_view(&v, 0, 0, 3.0, 10.0);
    static out o;
    CHECK(render(s, &v, 1, &o) == ELM_OK);
    /* analytic: for floor pixels not covered by the sphere in the view */
    static uint8_t want[IMG * IMG];
    int floor_px = 0, shadow_px = 0, bad = 0, bad_out = 0, rad_bad = 0;
    for (int j = 0; j < IMG; j++)
        for (int i = 0; i < IMG; i++) {
            double x, z;
            pixel_xz(&v, 0, 0, i, j, &x, &z);
            size_t o_ = (size_t)j * IMG + i;
            double dx = x - sc[0], dz = z - sc[2];
            if (dx * dx + dz * dz <= sr * sr * 1.0001) {
                want[o_] = 1;   /* the sphere itself */
                continue;
            }
            double p[3] = { x, 0, z };
            double L[3] = { l->position[0] - x, l->position[1], l->position[2] - z };
            double oc[3] = { p[0] - sc[0], p[1] - sc[1], p[2] - sc[2] };
            double a = dot(L, L), b = 2 * dot(oc, L), c = dot(oc, oc) - sr * sr;
            double disc = b * b - 4 * a * c;
            int shadow = 0;
            if (disc > 0) {
                double t1 = (-b - sqrt(disc)) / (2 * a), t2 = (-b + sqrt(disc)) / (2 * a);
                shadow = (t1 > 0 && t1 < 1) || (t2 > 0 && t2 < 1);
            }
            want[o_] = shadow ? 2 : 3;
        }
    for (int j = 0; j < IMG; j++)
        for (int i = 0; i < IMG; i++) {
            size_t o_ = (size_t)j * IMG + i;
            if (want[o_] < 2)
                continue;
            floor_px++;
            int shadow = want[o_] == 2;
            shadow_px += shadow;
            int got_shadow = o.m[0][o_] == ELM_MASK_SHADOWED;
            int band = 0;
            for (int dj = -1; dj <= 1; dj++)
                for (int di = -1; di <= 1; di++) {
                    int ii = i + di, jj = j + dj;
                    if (ii >= 0 && jj >= 0 && ii < IMG && jj < IMG && want[(size_t)jj * IMG + ii] != want[o_])
                        band = 1;
                }
            if (got_shadow != shadow) {
                bad++;
                bad_out += !band;
            }
            if (!shadow && !band) {
                double x, z;
                pixel_xz(&v, 0, 0, i, j, &x, &z);
                double L[3] = { l->position[0] - x, l->position[1], l->position[2] - z };
                double d = sqrt(dot(L, L));
                double rad = 0.8 / M_PI * 10 * (L[1] / d) / (d * d);
                if (fabs(o.px[4 * o_] - rad) > 1e-5 * rad)
                    rad_bad++;
            }
        }
    CHECK_MSG(shadow_px > 200, "the shadow covers %d pixels", shadow_px);
    CHECK_MSG(bad_out == 0, "%d of %d floor pixels disagree with the analytic conic outside the band", bad_out,
              floor_px);
    CHECK_MSG(bad <= floor_px / 100, "%d mismatches including the band", bad);
    CHECK_MSG(rad_bad == 0, "%d lit floor pixels off the inverse-square Lambert value by > 1e-5", rad_bad);
    printf("sphere over plane: %d floor pixels, %d in the shadow, %d mismatched (%d outside the band)\n",
           floor_px, shadow_px, bad, bad_out);
    elm_scene_destroy(s);
}

/* ------------------------------------------------------------ light terms */

static void test_light_formulas(void)
{
    elm_light l;
    memset(&l, 0, sizeof l);
    l.type = ELM_LIGHT_SPOT;
    l.color[0] = l.color[1] = l.color[2] = 1;
    l.intensity = 3;
    l.inner_cone = 0.2f;
    l.outer_cone = 0.5f;
    l.range = 7;
    l.direction[1] = -1;
    l.up[2] = -1;
    l.position[1] = 5;
    int mism = 0;
    for (int i = 0; i < 200; i++) {
        double p[3] = { -4 + 0.04 * i, (i % 7) * 0.3, 0.5 - 0.01 * i }, rgb[3], dir[3], d;
        int cov = elm_ref_light_at(&l, p, rgb, dir, &d);
        double L[3] = { l.position[0] - p[0], l.position[1] - p[1], l.position[2] - p[2] };
        double dist = sqrt(dot(L, L));
        double cosang = L[1] / dist;
        double want = 3 * elm_range_attenuation(dist, l.range) * elm_spot_falloff(cosang, l.inner_cone, l.outer_cone);
        int want_cov = cosang > cos(l.outer_cone) && dist < l.range;
        if (cov != want_cov || (cov && fabs(rgb[0] - want) > 1e-12 * fmax(1, want)) || (!cov && want != 0))
            mism++;
    }
    CHECK_MSG(mism == 0, "%d points where the reference's spot/range model differs from core/light.c", mism);
    /* hand values: on the axis at distance 2, range 7: 3 (1 - (2/7)^4) / 2^2 */
    double p[3] = { 0, 3, 0 }, rgb[3], dir[3], d;
    CHECK(elm_ref_light_at(&l, p, rgb, dir, &d) == 1);
    CHECK_NEAR(rgb[0], 3 * (1 - pow(2.0 / 7, 4)) / 4, 1e-12);
    CHECK_NEAR(dir[1], 1.0, 1e-15);
    CHECK_NEAR(d, 2.0, 1e-15);
    /* halfway between the cone angles (in cosine): falloff 1/4 */
    double ang = acos(0.5 * (cos((double)l.inner_cone) + cos((double)l.outer_cone)));
    double q[3] = { 2 * sin(ang), 5 - 2 * cos(ang), 0 };
    CHECK(elm_ref_light_at(&l, q, rgb, dir, &d) == 1);
    CHECK_NEAR(rgb[0], 3 * 0.25 * (1 - pow(2.0 / 7, 4)) / 4, 1e-9);
    /* outside the cone, out of range, at the light: not covered */
    double r1[3] = { 3, 4, 0 }, r2[3] = { 0, -2.5, 0 }, r3[3] = { 0, 5, 0 };
    CHECK(elm_ref_light_at(&l, r1, rgb, dir, &d) == 0);
    CHECK(elm_ref_light_at(&l, r2, rgb, dir, &d) == 0);
    CHECK(elm_ref_light_at(&l, r3, rgb, dir, &d) == 0);
    l.type = ELM_LIGHT_DIRECTIONAL;
    l.direction[0] = 0.6; l.direction[1] = -0.8; l.direction[2] = 0;
    CHECK(elm_ref_light_at(&l, r2, rgb, dir, &d) == 1);
    CHECK_NEAR(rgb[0], 3.0, 0);
    CHECK_NEAR(dir[0], -0.6, 1e-15);
    CHECK(isinf(d));
}

/* Lambert and the light types, rendered: each lit floor pixel against the
 * closed form; spot cone and range as coverage (128) in the mask. */
static void test_shading_rendered(void)
{
    elm_scene *s;
    elm_scene_create(&s);
    int32_t m = (int32_t)ts_add_material(s, 0.5f, 0.25f, 1.0f);
    add_floor(s, 4.0, m);
    elm_light *sp = ts_add_light(s, ELM_LIGHT_SPOT, "spot");
    sp->position[0] = 0.5; sp->position[1] = 2; sp->position[2] = 0;
    sp->direction[0] = 0; sp->direction[1] = -1; sp->direction[2] = 0;
    sp->up[0] = 0; sp->up[1] = 0; sp->up[2] = -1;
    sp->inner_cone = 0.3f; sp->outer_cone = 0.6f;
    sp->intensity = 5; sp->color[1] = 0.5f;
    elm_light *pt = ts_add_light(s, ELM_LIGHT_POINT, "ranged");
    pt->position[0] = -1; pt->position[1] = 1; pt->position[2] = 1;
    pt->range = 2.0f; pt->intensity = 2;
    elm_light *dl = ts_add_light(s, ELM_LIGHT_DIRECTIONAL, "sun");
    dl->direction[0] = 0.6; dl->direction[1] = -0.8; dl->direction[2] = 0;
    dl->up[0] = 0.8; dl->up[1] = 0.6; dl->up[2] = 0;
    dl->intensity = 4;
    view v;
    top_view(&v, 0, 0, 3.0, 10.0);
    static out o;
    CHECK(render(s, &v, 3, &o) == ELM_OK);
    int bad = 0, cov_bad = 0, spot_cov = 0, range_cov = 0;
    for (int j = 0; j < IMG; j++)
        for (int i = 0; i < IMG; i++) {
            double x, z;
            pixel_xz(&v, 0, 0, i, j, &x, &z);
            size_t k = (size_t)j * IMG + i;
            const double alb[3] = { 0.5, 0.25, 1.0 };
            double want[3] = { 0, 0, 0 };
            /* spot */
            double L[3] = { 0.5 - x, 2, -z }, d = sqrt(dot(L, L));
            double cs = L[1] / d;
            int sc = cs > cos(0.6);
            spot_cov += sc;
            double a = fmin(1, fmax(0, (cs - cos(0.6)) / (cos(0.3) - cos(0.6))));
            for (int c = 0; c < 3; c++)
                want[c] += sc ? alb[c] / M_PI * 5 * s->lights[0].color[c] * cs / (d * d) * a * a : 0;
            if ((o.m[0][k] == ELM_MASK_UNCOVERED) == sc)
                cov_bad++;
            /* ranged point */
            double P[3] = { -1 - x, 1, 1 - z }, e = sqrt(dot(P, P));
            int rc = e < 2.0;
            range_cov += rc;
            double r4 = pow(e / 2.0, 4);
            for (int c = 0; c < 3; c++)
                want[c] += rc ? alb[c] / M_PI * 2 * (P[1] / e) * (1 - r4) / (e * e) : 0;
            if ((o.m[1][k] == ELM_MASK_UNCOVERED) == rc)
                cov_bad++;
            /* sun: cos = 0.8 everywhere */
            for (int c = 0; c < 3; c++)
                want[c] += alb[c] / M_PI * 4 * 0.8;
            if (o.m[2][k] != ELM_MASK_LIT)
                cov_bad++;
            for (int c = 0; c < 3; c++)
                if (fabs(o.px[4 * k + c] - want[c]) > 1e-5 * fmax(want[c], 1e-3))
                    bad++;
        }
    CHECK_MSG(bad == 0, "%d pixel channels off the closed form (Lambert, spot, range, directional)", bad);
    CHECK_MSG(cov_bad == 0, "%d mask values disagree with the cone/range coverage", cov_bad);
    CHECK(spot_cov > 100 && spot_cov < IMG * IMG);
    CHECK(range_cov > 100 && range_cov < IMG * IMG);
    elm_scene_destroy(s);
}

/* ------------------------------------------------------------ textures */

static uint32_t add_texture(elm_scene *s, uint32_t w, uint32_t h, const uint8_t *rgba, elm_wrap ws, elm_wrap wt,
                            elm_filter mag)
{
    s->images = realloc(s->images, (s->image_count + 1) * sizeof *s->images);
    elm_image *im = &s->images[s->image_count];
    im->hdr = NULL;          /* not an EXR light texture */
    im->width = w;
    im->height = h;
    im->pixels = malloc((size_t)w * h * 4);
    memcpy(im->pixels, rgba, (size_t)w * h * 4);
    s->textures = realloc(s->textures, (s->texture_count + 1) * sizeof *s->textures);
    elm_texture *t = &s->textures[s->texture_count];
    t->image = s->image_count++;
    t->wrap_s = ws;
    t->wrap_t = wt;
    t->mag_filter = mag;
    t->min_filter = ELM_FILTER_DEFAULT;
    return s->texture_count++;
}

static double srgb(int v)
{
    double c = v / 255.0;
    return c <= 0.04045 ? c / 12.92 : pow((c + 0.055) / 1.055, 2.4);
}

static void test_texture_sampling(void)
{
    elm_scene *s;
    elm_scene_create(&s);
    /* 2x2: (0,0) 255 red, (1,0) 128 green, (0,1) 0 blue/alpha 0, (1,1) 64 grey */
    const uint8_t px[16] = { 255, 0, 0, 255, 0, 128, 0, 255, 0, 0, 0, 0, 64, 64, 64, 128 };
    uint32_t rep = add_texture(s, 2, 2, px, ELM_WRAP_REPEAT, ELM_WRAP_REPEAT, ELM_FILTER_LINEAR);
    uint32_t clp = add_texture(s, 2, 2, px, ELM_WRAP_CLAMP, ELM_WRAP_CLAMP, ELM_FILTER_LINEAR);
    uint32_t mir = add_texture(s, 2, 2, px, ELM_WRAP_MIRROR, ELM_WRAP_MIRROR, ELM_FILTER_LINEAR);
    uint32_t nea = add_texture(s, 2, 2, px, ELM_WRAP_REPEAT, ELM_WRAP_REPEAT, ELM_FILTER_NEAREST);
    elm_texture_ref tr = { (int32_t)rep, 0, { 1, 0, 0, 1, 0, 0 } };
    float c[4];
    /* texel centres: exact sRGB decode, alpha linear */
    elm_ref_sample_texture(s, &tr, (const float[2]){ 0.25f, 0.25f }, c);
    CHECK_NEAR(c[0], 1.0, 1e-6);
    CHECK_NEAR(c[3], 1.0, 1e-6);
    elm_ref_sample_texture(s, &tr, (const float[2]){ 0.75f, 0.25f }, c);
    CHECK_NEAR(c[1], srgb(128), 1e-6);
    elm_ref_sample_texture(s, &tr, (const float[2]){ 0.75f, 0.75f }, c);
    CHECK_NEAR(c[0], srgb(64), 1e-6);
    CHECK_NEAR(c[3], 128 / 255.0, 1e-6);
    /* between the top texels: the mean of the decoded (linear) values */
    elm_ref_sample_texture(s, &tr, (const float[2]){ 0.5f, 0.25f }, c);
    CHECK_NEAR(c[0], 0.5, 1e-6);
    CHECK_NEAR(c[1], 0.5 * srgb(128), 1e-6);
    /* the centre: all four */
    elm_ref_sample_texture(s, &tr, (const float[2]){ 0.5f, 0.5f }, c);
    CHECK_NEAR(c[0], 0.25 * (1 + srgb(64)), 1e-6);
    CHECK_NEAR(c[3], 0.25 * (1 + 1 + 0 + 128 / 255.0), 1e-6);
    /* repeat: u = 0 is halfway between texel 1 (wrapped) and texel 0 */
    elm_ref_sample_texture(s, &tr, (const float[2]){ 0.0f, 0.25f }, c);
    CHECK_NEAR(c[0], 0.5, 1e-6);
    elm_ref_sample_texture(s, &tr, (const float[2]){ 1.25f, -0.75f }, c);
    CHECK_NEAR(c[0], 1.0, 1e-6);
    /* clamp: u = 0 is texel 0 alone */
    tr.texture = (int32_t)clp;
    elm_ref_sample_texture(s, &tr, (const float[2]){ 0.0f, 0.25f }, c);
    CHECK_NEAR(c[0], 1.0, 1e-6);
    elm_ref_sample_texture(s, &tr, (const float[2]){ 7.0f, 0.25f }, c);
    CHECK_NEAR(c[1], srgb(128), 1e-6);
    /* mirror: u = 1.25 reads 0.75 */
    tr.texture = (int32_t)mir;
    elm_ref_sample_texture(s, &tr, (const float[2]){ 1.25f, 0.25f }, c);
    CHECK_NEAR(c[1], srgb(128), 1e-6);
    elm_ref_sample_texture(s, &tr, (const float[2]){ -0.25f, 0.25f }, c);
    CHECK_NEAR(c[0], 1.0, 1e-6);
    /* nearest */
    tr.texture = (int32_t)nea;
    elm_ref_sample_texture(s, &tr, (const float[2]){ 0.49f, 0.1f }, c);
    CHECK_NEAR(c[0], 1.0, 1e-6);
    elm_ref_sample_texture(s, &tr, (const float[2]){ 0.51f, 0.1f }, c);
    CHECK_NEAR(c[1], srgb(128), 1e-6);
    /* KHR_texture_transform: offset (0.5, 0) moves texel 1 to u = 0.25 */
    tr.texture = (int32_t)rep;
    float t2[6] = { 1, 0, 0, 1, 0.5f, 0 };
    memcpy(tr.transform, t2, sizeof t2);
    elm_ref_sample_texture(s, &tr, (const float[2]){ 0.25f, 0.25f }, c);
    CHECK_NEAR(c[1], srgb(128), 1e-6);
    /* scale 2: u = 0.125 -> 0.25 */
    float t3[6] = { 2, 0, 0, 2, 0, 0 };
    memcpy(tr.transform, t3, sizeof t3);
    elm_ref_sample_texture(s, &tr, (const float[2]){ 0.375f, 0.125f }, c);
    CHECK_NEAR(c[1], srgb(128), 1e-6);
    /* no texture: white */
    tr.texture = -1;
    elm_ref_sample_texture(s, &tr, (const float[2]){ 0.3f, 0.3f }, c);
    CHECK(c[0] == 1 && c[3] == 1);
    elm_scene_destroy(s);
}

/* A textured floor, vertex colours and emissive, rendered: the floor's
 * uv (0,0) is its corner (-h, 0, +h), u along +x and v along -z, so each
 * texel of a 2x2 nearest texture is one quadrant of the image. */
static void test_texture_rendered(void)
{
    elm_scene *s;
    elm_scene_create(&s);
    const uint8_t px[16] = { 255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 255, 255, 255, 255, 255 };
    uint32_t t = add_texture(s, 2, 2, px, ELM_WRAP_REPEAT, ELM_WRAP_REPEAT, ELM_FILTER_NEAREST);
    int32_t m = (int32_t)ts_add_material(s, 1, 1, 1);
    s->materials[m].base_color_texture.texture = (int32_t)t;
    s->materials[m].base_color_texture.transform[0] = 1;
    s->materials[m].base_color_texture.transform[3] = 1;
    s->materials[m].emissive[2] = 0.25f;
    elm_primitive *p = add_floor(s, 2.0, m);
    p->colors = malloc(16 * sizeof(float));
    for (int i = 0; i < 16; i++)
        p->colors[i] = (i % 4 == 0) ? 0.5f : 1.0f;    /* R halved */
    elm_light *l = ts_add_light(s, ELM_LIGHT_DIRECTIONAL, "sun");
    l->direction[0] = 0; l->direction[1] = -1; l->direction[2] = 0;
    l->up[0] = 0; l->up[1] = 0; l->up[2] = -1;
    l->intensity = (float)M_PI;     /* radiance = albedo */
    view v;
    top_view(&v, 0, 0, 2.0, 10.0);
    static out o;
    CHECK(render(s, &v, 1, &o) == ELM_OK);
    /* floor corners: vertex 0 (-2, 0, +2) has uv (0,0): top-left of the
     * texture is at +z (the image's bottom-left) */
    size_t bl = (size_t)(IMG - 10) * IMG + 10, br = (size_t)(IMG - 10) * IMG + IMG - 10;
    size_t tl = (size_t)10 * IMG + 10, trp = (size_t)10 * IMG + IMG - 10;
    CHECK_NEAR(o.px[4 * bl + 0], 0.5, 1e-5);      /* red texel, R halved */
    CHECK_NEAR(o.px[4 * bl + 2], 0.25, 1e-5);     /* emissive */
    CHECK_NEAR(o.px[4 * br + 1], 1.0, 1e-5);      /* green */
    CHECK_NEAR(o.px[4 * tl + 2], 1.25, 1e-5);     /* blue + emissive */
    CHECK_NEAR(o.px[4 * trp + 0], 0.5, 1e-5);     /* white, R halved */
    CHECK_NEAR(o.px[4 * trp + 1], 1.0, 1e-5);
    elm_scene_destroy(s);
}

/* ------------------------------------------------------------ materials */

/* An occluder quad over the floor, under a light straight above: its
 * material decides what the camera (also above) sees and what it shadows. */
static void occluder_case(int double_sided, int facing_up, elm_alpha_mode mode, float alpha, int mirrored,
                          int *out_seen, int *out_shadow)
{
    elm_scene *s;
    elm_scene_create(&s);
    int32_t mf = (int32_t)ts_add_material(s, 1, 1, 1);
    int32_t mo = (int32_t)ts_add_material(s, 0.2f, 0.9f, 0.2f);
    s->materials[mo].double_sided = double_sided;
    s->materials[mo].alpha_mode = mode;
    s->materials[mo].base_color[3] = alpha;
    add_floor(s, 3.0, mf);
    const double c[3] = { 0, 1, 0 }, u[3] = { 0.5, 0, 0 }, vu[3] = { 0, 0, -0.5 }, vd[3] = { 0, 0, 0.5 };
    add_quad(s, c, u, facing_up ? vu : vd, mo);
    if (mirrored) {
        /* x mirrored: the winding flips, glTF keeps the face's side */
        s->instances[1].world[0] = -1;
    }
    elm_light *l = ts_add_light(s, ELM_LIGHT_POINT, "bulb");
    l->position[1] = 4;
    view v;
    top_view(&v, 0, 0, 2.0, 10.0);
    static out o;
    CHECK(render(s, &v, 1, &o) == ELM_OK);
    size_t centre = (size_t)(IMG / 2) * IMG + IMG / 2;
    /* the occluder is green: the floor is white */
    *out_seen = o.px[4 * centre + 0] < 0.5f * o.px[4 * centre + 1];
    *out_shadow = o.m[0][centre] == ELM_MASK_SHADOWED;
    elm_scene_destroy(s);
}

static void test_materials(void)
{
    int seen, shadow;
    occluder_case(0, 1, ELM_ALPHA_OPAQUE, 1, 0, &seen, &shadow);
    CHECK_MSG(seen && !shadow, "one-sided, facing camera and light: seen %d, lit", seen);
    occluder_case(0, 0, ELM_ALPHA_OPAQUE, 1, 0, &seen, &shadow);
    CHECK_MSG(!seen && shadow == 0, "one-sided, facing away: invisible, and casts no shadow (seen %d shadow %d)",
              seen, shadow);
    occluder_case(1, 0, ELM_ALPHA_OPAQUE, 1, 0, &seen, &shadow);
    CHECK_MSG(seen, "doubleSided facing away: seen");
    /* the camera then sees the occluder itself, lit from its back face */
    occluder_case(0, 1, ELM_ALPHA_OPAQUE, 1, 1, &seen, &shadow);
    CHECK_MSG(seen, "a mirrored instance keeps its front face (glTF winding rule)");
    occluder_case(1, 1, ELM_ALPHA_MASK, 0.3f, 0, &seen, &shadow);
    CHECK_MSG(!seen && !shadow, "MASK below the cutoff: a hole for the camera and the light (seen %d shadow %d)",
              seen, shadow);
    occluder_case(1, 1, ELM_ALPHA_MASK, 0.7f, 0, &seen, &shadow);
    CHECK_MSG(seen, "MASK above the cutoff: opaque");
    occluder_case(1, 1, ELM_ALPHA_BLEND, 0.4f, 0, &seen, &shadow);
    CHECK_MSG(!seen && !shadow, "BLEND below 0.5: treated as MASK 0.5, a hole");

    /* the shadow of a MASK occluder keeps its holes: a half-transparent
     * 2x1 nearest texture leaves half the occluder's shadow */
    elm_scene *s;
    elm_scene_create(&s);
    int32_t mf = (int32_t)ts_add_material(s, 1, 1, 1);
    int32_t mo = (int32_t)ts_add_material(s, 1, 1, 1);
    const uint8_t px[8] = { 255, 255, 255, 0, 255, 255, 255, 255 };
    uint32_t t = add_texture(s, 2, 1, px, ELM_WRAP_CLAMP, ELM_WRAP_CLAMP, ELM_FILTER_NEAREST);
    s->materials[mo].base_color_texture.texture = (int32_t)t;
    s->materials[mo].base_color_texture.transform[0] = 1;
    s->materials[mo].base_color_texture.transform[3] = 1;
    s->materials[mo].alpha_mode = ELM_ALPHA_MASK;
    s->materials[mo].double_sided = 1;
    add_floor(s, 3.0, mf);
    const double c[3] = { 0, 1, 0 }, u[3] = { 0.5, 0, 0 }, vv[3] = { 0, 0, -0.5 };
    add_quad(s, c, u, vv, mo);
    elm_light *l = ts_add_light(s, ELM_LIGHT_DIRECTIONAL, "sun");
    l->direction[0] = 0; l->direction[1] = -1; l->direction[2] = 0;
    l->up[0] = 0; l->up[1] = 0; l->up[2] = -1;
    view v;
    /* a camera between the occluder and the floor sees the shadow */
    const double eye[3] = { 0, 0.5, 0 }, dir[3] = { 0, -1, 0 }, up[3] = { 0, 0, -1 };
    elm_mat4_look_dir(eye, dir, up, v.view);
    elm_mat4_ortho(-2, 2, -2, 2, 0.01, 5, v.proj);
    v.h = 2;
    static out o;
    CHECK(render(s, &v, 1, &o) == ELM_OK);
    int left = 0, right = 0;
    for (int j = 0; j < IMG; j++)
        for (int i = 0; i < IMG; i++) {
            double x = -2 + (i + 0.5) * 4.0 / IMG, z = -2 + (j + 0.5) * 4.0 / IMG;
            if (fabs(z) > 0.45 || fabs(x) > 0.45 || fabs(x) < 0.05)
                continue;
            int sh = o.m[0][(size_t)j * IMG + i] == ELM_MASK_SHADOWED;
            if (x < 0) left += sh; else right += sh;
        }
    CHECK_MSG(left == 0 && right > 300, "MASK texture holes in the shadow: left (alpha 0) %d, right (alpha 1) %d",
              left, right);
    elm_scene_destroy(s);
}

/* ------------------------------------------------------------ robustness */

static void test_robustness(void)
{
    /* offset far from the origin: the same masks */
    static out a, b;
    for (int pass = 0; pass < 2; pass++) {
        double T = pass ? 1e6 : 0;
        elm_scene *s;
        elm_scene_create(&s);
        int32_t m = (int32_t)ts_add_material(s, 1, 1, 1);
        add_floor(s, 3.0, m);
        const double sc[3] = { 0, 0.8, 0 };
        ts_sphere(s, sc, 0.4, 64, 32, m);
        for (uint32_t i = 0; i < s->instance_count; i++) {
            s->instances[i].world[12] = T;
            s->instances[i].world[14] = -T;
        }
        elm_light *l = ts_add_light(s, ELM_LIGHT_POINT, "bulb");
        l->position[0] = 0.7 + T; l->position[1] = 2.5; l->position[2] = -T;
        view v;
        top_view(&v, T, -T, 2.0, 10.0);
        CHECK(render(s, &v, 1, pass ? &b : &a) == ELM_OK);
        elm_scene_destroy(s);
    }
    int diff = 0;
    for (size_t i = 0; i < (size_t)IMG * IMG; i++)
        diff += a.m[0][i] != b.m[0][i];
    CHECK_MSG(diff <= 2, "translated by 1e6 m: %d mask pixels differ", diff);

    /* a NaN vertex is a clear error */
    elm_scene *s;
    elm_scene_create(&s);
    elm_primitive *p = add_floor(s, 1.0, -1);
    p->positions[4] = NAN;
    elm_ref *r = NULL;
    CHECK(elm_ref_create(s, NULL, &r, NULL) == ELM_ERR_INVALID_SCENE);
    CHECK(r == NULL);
    elm_scene_destroy(s);
    /* an empty scene renders black, all masks 128 */
    elm_scene_create(&s);
    elm_light *l = ts_add_light(s, ELM_LIGHT_POINT, "bulb");
    (void)l;
    view v;
    top_view(&v, 0, 0, 1.0, 5.0);
    static out o;
    CHECK(render(s, &v, 1, &o) == ELM_OK);
    CHECK(o.px[0] == 0 && o.px[3] == 0 && o.m[0][0] == ELM_MASK_UNCOVERED);
    elm_scene_destroy(s);
}

/* ------------------------------------------------------------ metrics */

static void test_metrics(void)
{
    enum { W = 20, H = 10 };
    static float rp[W * H * 4], ep[W * H * 4];
    static uint8_t rm[W * H], em[W * H];
    for (int j = 0; j < H; j++)
        for (int i = 0; i < W; i++) {
            size_t k = (size_t)j * W + i;
            rp[4 * k + 3] = ep[4 * k + 3] = 1;
            rp[4 * k] = rp[4 * k + 1] = rp[4 * k + 2] = 1;
            ep[4 * k] = ep[4 * k + 1] = ep[4 * k + 2] = 1;
            rm[k] = i < 10 ? ELM_MASK_LIT : ELM_MASK_SHADOWED;
            em[k] = rm[k];
        }
    /* elm: the shadow starts 3 pixels late (peter-panning), one acne pixel */
    for (int j = 0; j < H; j++)
        for (int i = 10; i < 13; i++)
            em[(size_t)j * W + i] = 200;
    em[2 * W + 2] = 40;
    ep[4 * (5 * W + 5)] = ep[4 * (5 * W + 5) + 1] = ep[4 * (5 * W + 5) + 2] = 1.5f;
    const uint8_t *R[1] = { rm }, *E[1] = { em };
    elm_compare_desc d = { W, H, rp, ep, R, E, 1, NULL };
    elm_mask_metrics mm;
    elm_radiance_metrics rr;
    CHECK(elm_compare(&d, &mm, &rr) == ELM_OK);
    CHECK(mm.receivers == W * H);
    CHECK(mm.false_lit == 30);
    CHECK(mm.false_lit_out == 20);          /* column 10 is in the band */
    CHECK(mm.false_shadow == 1 && mm.acne == 1);
    CHECK_NEAR(mm.peter_pan_px, 3.0, 1e-6);
    CHECK(rr.lit_pixels == W * H);
    CHECK_NEAR(rr.rel_p99, 0.0, 1e-9);
    CHECK_NEAR(rr.rel_rmse, sqrt(0.25 / (W * H)), 1e-6);
    CHECK(!rr.has_nan);
}

int main(void)
{
    test_light_formulas();
    test_texture_sampling();
    test_sphere_shadow();
    test_shading_rendered();
    test_texture_rendered();
    test_materials();
    test_robustness();
    test_metrics();
    return check_summary("test_ref");
}
