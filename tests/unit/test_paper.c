/* test_paper.c - the paper's pipeline (core/paper.c) against closed forms:
 * a plane under the sun (per-vertex lighting is exact there: N.L is
 * constant), its 8-bit light and shadow channels, a box's shadow in the
 * final pass, the spot exponent fit, the pass counts and the size limit. */
#include "check.h"
#include "testscene.h"

static double fit_error(double e, double inner, double outer)
{
    double err = 0;
    for (int i = 0; i < 200; i++) {
        double a = (i + 0.5) / 200.0 * outer;
        double d = pow(cos(a), e) - elm_spot_falloff(cos(a), inner, outer);
        err += d * d;
    }
    return err;
}

int main(void)
{
    /* the spot exponent: 0 for a hard cone, a local least-squares optimum */
    CHECK_NEAR(elm_paper_spot_exponent(0.5, 0.5), 0.0, 0.0);
    double e = elm_paper_spot_exponent(0.45, 0.7);
    CHECK_MSG(e > 1 && e < 20, "exponent %g", e);
    CHECK(fit_error(e, 0.45, 0.7) <= fit_error(e - 0.5, 0.45, 0.7));
    CHECK(fit_error(e, 0.45, 0.7) <= fit_error(e + 0.5, 0.45, 0.7));

    /* a 4 m plane, albedo 0.5, a 0.6 m box on it, the sun straight down */
    elm_scene *s;
    CHECK(elm_scene_create(&s) == ELM_OK);
    int32_t grey = (int32_t)ts_add_material(s, 0.5f, 0.5f, 0.5f);
    ts_plane_y(s, 0.0, 2.0, grey);
    const double lo[3] = { -0.3, 0.0, -0.3 }, hi[3] = { 0.3, 0.6, 0.3 };
    ts_box(s, lo, hi, grey);
    elm_light *sun = ts_add_light(s, ELM_LIGHT_DIRECTIONAL, "sun");
    sun->intensity = 3.0f;
    sun->direction[0] = 0; sun->direction[1] = -1; sun->direction[2] = 0;
    sun->up[0] = 0; sun->up[1] = 0; sun->up[2] = -1;

    elm_paper *p = NULL;
    CHECK(elm_paper_create(NULL, &p) == ELM_OK);
    if (!p)
        return check_summary("test_paper");
    elm_bake_desc d;
    memset(&d, 0, sizeof d);
    d.resolution = 1025;
    elm_bake_params bp;
    CHECK(elm_bake_params_resolve(s, sun, &d, NULL, &bp) == ELM_OK);
    elm_map *map = NULL;
    CHECK(elm_paper_bake(p, s, sun, &bp, NULL, NULL, &map) == ELM_ERR_INVALID_ARGUMENT);
    CHECK(map == NULL);

    d.resolution = 128;
    d.bias_constant = 1.5;
    d.set_bias_constant = 1;
    CHECK(elm_bake_params_resolve(s, sun, &d, NULL, &bp) == ELM_OK);
    elm_paper_bake_info bi;
    CHECK(elm_paper_bake(p, s, sun, &bp, NULL, &bi, &map) == ELM_OK);
    if (!map)
        return check_summary("test_paper");
    CHECK(bi.passes == 1);
    CHECK(map->bias_slope == 0 && map->bias_constant == 0);
    CHECK_NEAR(map->bias_absolute, 1.5 * (map->far_plane - map->near_plane) / 255.0, 1e-12);
    /* every texel sees the plane or the box top (both N.L = 1): radiance
     * 0.5 / pi * 3 exactly up to the 8-bit step; A = f up to a step */
    const double want = 0.5 / M_PI * 3.0, step = 1.0 / 255.0;
    CHECK_NEAR(bi.gl_scale, 1.0 / want, 1e-6 / want);
    double worst_rgb = 0, worst_a = 0;
    size_t covered = 0;
    for (uint32_t y = 0; y < map->height; y++)
        for (uint32_t x = 0; x < map->width; x++) {
            const float *px = map->pixels + 4 * ((size_t)y * map->width + x);
            if (px[3] < 0)
                continue;
            covered++;
            worst_rgb = fmax(worst_rgb, fabs(px[0] - want) / want);
            /* the light's eye: the texel's world point, then its depth */
            double ndc[2] = { (x + 0.5) / map->width * 2 - 1, 1 - (y + 0.5) / map->height * 2 };
            double hx = 1.0 / map->proj[0], hy = 1.0 / map->proj[5];
            double cx = -map->proj[12] * hx, cy = -map->proj[13] * hy;
            double ex = cx + ndc[0] * hx, ey = cy + ndc[1] * hy;
            double inv[16];
            elm_mat4_invert(map->view, inv);
            /* world x, z of the eye ray; y from the scene */
            double pe[3] = { ex, ey, 0 }, w[3];
            elm_mat4_transform_point(inv, pe, w);
            int on_box = fabs(w[0]) < 0.3 - 0.02 && fabs(w[2]) < 0.3 - 0.02;
            int off_box = fabs(w[0]) > 0.3 + 0.02 || fabs(w[2]) > 0.3 + 0.02;
            if (!on_box && !off_box)
                continue;
            double z = w[1] - (on_box ? 0.6 : 0.0);     /* eye-plane distance */
            double f = (map->far_plane - map->bias_absolute - z) / (map->far_plane - map->near_plane);
            worst_a = fmax(worst_a, fabs(px[3] - f));
        }
    CHECK_MSG(covered == (size_t)map->width * map->height, "%zu of %u covered", covered, map->width * map->height);
    CHECK_MSG(worst_rgb <= step, "light channel off by %g (relative)", worst_rgb);
    /* measured 0.66 steps: rounding to 8 bits plus llvmpipe's fixed-point
     * filtering of the 8-bit ramp; within one step (the default bias 1.5) */
    CHECK_MSG(worst_a <= step, "shadow channel off by %g", worst_a);

    /* the final pass from above: lit plane, the box's shadow beside it is
     * none (sun straight down: only under the box); the box top lit */
    elm_apply_desc ad;
    memset(&ad, 0, sizeof ad);
    ad.width = ad.height = 64;
    const double eye[3] = { 0, 5, 0 }, dir[3] = { 0, -1, 0 }, up[3] = { 0, 0, -1 };
    elm_mat4_look_dir(eye, dir, up, ad.view);
    elm_mat4_ortho(-2, 2, -2, 2, 0.1, 10, ad.proj);
    float *img = malloc(64 * 64 * 4 * sizeof(float));
    uint8_t *mask = malloc(64 * 64);
    uint8_t *masks[1] = { mask };
    const elm_map *maps[1] = { map };
    elm_paper_apply_info ai;
    ad.maps = maps;
    ad.map_count = 1;
    CHECK(elm_paper_apply(p, s, &ad, &ai, img, masks) == ELM_OK);
    CHECK(ai.passes == 2);
    CHECK(ai.mask_passes == 2);
    int lit = 0, bad = 0;
    for (int i = 0; i < 64 * 64; i++) {
        lit += mask[i] == ELM_MASK_LIT;
        if (mask[i] != ELM_MASK_LIT || fabs(img[4 * i] - want) > 2 * step * want + 1e-6 || img[4 * i + 3] != 1.0f)
            bad++;
    }
    CHECK_MSG(bad == 0, "%d of 4096 pixels not lit at %g", bad, want);
    CHECK(lit == 64 * 64);
    elm_map_destroy(map);
    map = NULL;

    /* the sun at 45 degrees: the box casts a shadow on the plane, which
     * the final pass must find (0.6 m box: shadow 0.6 m long, +x side) */
    const double r2 = sqrt(0.5);
    sun->direction[0] = r2; sun->direction[1] = -r2; sun->direction[2] = 0;
    sun->up[0] = r2; sun->up[1] = r2; sun->up[2] = 0;
    CHECK(elm_bake_params_resolve(s, sun, &d, NULL, &bp) == ELM_OK);
    CHECK(elm_paper_bake(p, s, sun, &bp, NULL, &bi, &map) == ELM_OK);
    maps[0] = map;
    ad.maps = maps;
    ad.map_count = 1;
    CHECK(elm_paper_apply(p, s, &ad, &ai, img, masks) == ELM_OK);
    /* pixel (x, y) of the top view sees world x = -2 + (x + 0.5) / 16,
     * z = -2 + (y + 0.5) / 16 */
    int in_shadow = 0, shadow_px = 0, out_lit = 0, out_px = 0;
    for (int y = 0; y < 64; y++)
        for (int x = 0; x < 64; x++) {
            double wx = -2 + (x + 0.5) / 16, wz = -2 + (y + 0.5) / 16;
            int shadow = wx > 0.3 + 0.05 && wx < 0.9 - 0.05 && fabs(wz) < 0.3 - 0.05;
            int clear = (wx > 0.9 + 0.1 || wx < -0.3 - 0.1 || fabs(wz) > 0.3 + 0.1);
            if (shadow) { shadow_px++; in_shadow += mask[y * 64 + x] == ELM_MASK_SHADOWED; }
            if (clear) { out_px++; out_lit += mask[y * 64 + x] == ELM_MASK_LIT; }
        }
    CHECK_MSG(shadow_px > 50 && in_shadow == shadow_px, "%d of %d shadow pixels shadowed", in_shadow, shadow_px);
    CHECK_MSG(out_lit == out_px, "%d of %d clear pixels lit", out_lit, out_px);
    elm_map_destroy(map);
    map = NULL;

    /* a point light: six faces, six passes; the final pass 1 + 6 */
    elm_light *bulb = ts_add_light(s, ELM_LIGHT_POINT, "bulb");
    bulb->intensity = 10;
    bulb->position[1] = 2.0;
    memset(&d, 0, sizeof d);
    d.resolution = 64;
    CHECK(elm_bake_params_resolve(s, bulb, &d, NULL, &bp) == ELM_OK);
    CHECK(elm_paper_bake(p, s, bulb, &bp, NULL, &bi, &map) == ELM_OK);
    CHECK(bi.passes == 6);
    CHECK(map && map->layout == ELM_LAYOUT_CUBE && map->height == 6 * map->width);
    maps[0] = map;
    ad.maps = maps;
    ad.map_count = 1;
    CHECK(elm_paper_apply(p, s, &ad, &ai, img, NULL) == ELM_OK);
    CHECK(ai.passes == 7);
    /* straight below the bulb (image centre, the box top at 1.4 m):
     * 0.5 / pi * 10 / 1.4^2 per vertex of the box top, whose corners are
     * at sqrt(1.4^2 + 0.18) m with N.L = 1.4 / d: the Gouraud value */
    double dc = sqrt(1.4 * 1.4 + 0.18), gouraud = 0.5 / M_PI * 10 * (1.4 / dc) / (dc * dc);
    float c = img[4 * (32 * 64 + 32)];
    CHECK_MSG(fabs(c - gouraud) < 0.03 * gouraud, "centre %g, per-vertex %g", c, gouraud);
    elm_map_destroy(map);
    free(img);
    free(mask);
    elm_paper_destroy(p);
    elm_scene_destroy(s);
    return check_summary("test_paper");
}
