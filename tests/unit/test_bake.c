/* test_bake.c - the generation pass against analytic expectations: a spot
 * and a point light over a plane with a sphere. The shadow channel must
 * equal the analytic eye-plane depth at texel centres to float precision,
 * the light channel the analytic radiance to 0.5% on lit texels. */
#include "check.h"
#include "testscene.h"

#define ALBEDO 0.8

/* World ray through the centre of texel (i, j) (top row first) of a map of
 * edge res, face 'face' (-1 = single map). */
static void texel_ray(const elm_bake_params *p, int face, int i, int j, double dir[3])
{
    double view[16];
    if (face >= 0)
        elm_cube_face_view(p, face, view);
    else
        memcpy(view, p->view, sizeof view);
    double t = tan(p->fov / 2);
    double x = (2.0 * (i + 0.5) / p->resolution - 1.0) * t;
    /* single maps: top row first; cube faces: row 0 is GL's t = 0 */
    double y = (face >= 0 ? 2.0 * (j + 0.5) / p->resolution - 1.0 : 1.0 - 2.0 * (j + 0.5) / p->resolution) * t;
    double e[3] = { x, y, -1.0 };
    /* world = R^T e (rows of R are view[c*4+r]) */
    for (int k = 0; k < 3; k++)
        dir[k] = view[k * 4 + 0] * e[0] + view[k * 4 + 1] * e[1] + view[k * 4 + 2] * e[2];
}

typedef struct stats {
    int plane_texels, lit_checked, sphere_texels;
    double max_depth_rel, max_rad_rel;
} stats;

/* Checks one map (or one cube face) against the plane y = 0 and the
 * sphere (centre c, radius r). */
static void check_face(const elm_map *map, const elm_bake_params *p, const elm_light *l, int face,
                       const double c[3], double r, stats *st)
{
    int res = (int)p->resolution;
    int row0 = face < 0 ? 0 : face * res;
    double range = map->far_plane - map->near_plane;
    for (int j = 0; j < res; j++)
        for (int i = 0; i < res; i++) {
            const float *px = map->pixels + ((size_t)(row0 + j) * res + i) * 4;
            double d[3];
            texel_ray(p, face, i, j, d);
            /* eye-plane distance along the ray per unit of parameter s:
             * e = (x, y, -1) means z = s. */
            const double *o = l->position;
            /* sphere hit? (with a margin for tessellation) */
            double oc[3] = { o[0] - c[0], o[1] - c[1], o[2] - c[2] };
            double a = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            double b = 2 * (oc[0] * d[0] + oc[1] * d[1] + oc[2] * d[2]);
            double cc = oc[0] * oc[0] + oc[1] * oc[1] + oc[2] * oc[2];
            double disc_in = b * b - 4 * a * (cc - (r * 1.02) * (r * 1.02));
            double disc_out = b * b - 4 * a * (cc - (r * 0.98) * (r * 0.98));
            if (disc_out > 0 && (-b - sqrt(disc_out)) > 0) {
                st->sphere_texels++;
                continue;
            }
            if (disc_in > 0 && (-b - sqrt(disc_in)) > 0)
                continue;           /* silhouette band */
            if (!(d[1] < 0))
                continue;           /* looks up: sees nothing */
            double s = -o[1] / d[1];
            double hit[3] = { o[0] + s * d[0], 0.0, o[2] + s * d[2] };
            if (fabs(hit[0]) > 9.9 || fabs(hit[2]) > 9.9)
                continue;           /* beyond the plane's edge */
            /* skip the texels along the sphere's shadow edge: texel rays
             * are exact, but the map is sampled at texel centres only */
            st->plane_texels++;
            double z = s;
            double z_map = map->far_plane - px[3] * range;
            double rel = fabs(z_map - z) / z;
            if (rel > st->max_depth_rel)
                st->max_depth_rel = rel;
            /* analytic radiance */
            double L[3] = { o[0] - hit[0], o[1] - hit[1], o[2] - hit[2] };
            double dist = sqrt(L[0] * L[0] + L[1] * L[1] + L[2] * L[2]);
            double ndl = L[1] / dist;
            double cosang = -(l->direction[0] * L[0] + l->direction[1] * L[1] + l->direction[2] * L[2]) / dist;
            double spot = l->type == ELM_LIGHT_SPOT ? elm_spot_falloff(cosang, l->inner_cone, l->outer_cone) : 1.0;
            double rad = ALBEDO / M_PI * l->intensity * ndl * spot * elm_range_attenuation(dist, l->range);
            if (rad > 1e-3 * l->intensity / (dist * dist)) {
                /* lit and not in the spot's soft rim where 0.5% of a tiny value is below float noise */
                double e = fabs(px[0] - rad) / rad;
                if (e > st->max_rad_rel)
                    st->max_rad_rel = e;
                st->lit_checked++;
            }
        }
}

static elm_scene *make_scene(double c[3], double r)
{
    elm_scene *s;
    elm_scene_create(&s);
    int32_t m = (int32_t)ts_add_material(s, ALBEDO, ALBEDO, ALBEDO);
    ts_plane_y(s, 0.0, 10.0, m);
    ts_sphere(s, c, r, 96, 48, m);
    return s;
}

static void test_spot(elm_context *ctx)
{
    double c[3] = { 0.5, 1.0, 0.0 }, r = 0.5;
    elm_scene *s = make_scene(c, r);
    elm_light *l = ts_add_light(s, ELM_LIGHT_SPOT, "spot");
    l->position[0] = 0; l->position[1] = 4; l->position[2] = 0;
    /* tilted, so that the plane's depth varies across the map */
    double dl = sqrt(0.4 * 0.4 + 1 + 0.1 * 0.1);
    l->direction[0] = 0.4 / dl; l->direction[1] = -1 / dl; l->direction[2] = 0.1 / dl;
    double up[3] = { 0, 0, -1 }, k = up[0] * l->direction[0] + up[1] * l->direction[1] + up[2] * l->direction[2];
    double ul = 0;
    for (int i = 0; i < 3; i++) { up[i] -= k * l->direction[i]; ul += up[i] * up[i]; }
    for (int i = 0; i < 3; i++) l->up[i] = up[i] / sqrt(ul);
    l->intensity = 100;
    l->inner_cone = (float)(20 * M_PI / 180);
    l->outer_cone = (float)(40 * M_PI / 180);
    l->range = 12;
    elm_error msg = { 0 };
    CHECK_MSG(elm_scene_validate(s, &msg) == ELM_OK, "%s", msg.message);
    elm_bake_desc d = { 0 };
    d.resolution = 512;
    d.set_bias_constant = d.set_bias_slope = 1;    /* bias 0: pure depth */
    elm_bake_params p;
    CHECK(elm_bake_params_resolve(s, l, &d, NULL, &p) == ELM_OK);
    CHECK(p.layout == ELM_LAYOUT_SINGLE);
    elm_map *map = NULL;
    CHECK(elm_bake_run(ctx, s, l, &p, NULL, NULL, &map) == ELM_OK);
    if (map) {
        stats st = { 0 };
        check_face(map, &p, l, -1, c, r, &st);
        fprintf(stderr, "spot: %d plane texels, max depth rel error %.3g; %d lit, max radiance rel error %.3g; %d sphere texels\n",
               st.plane_texels, st.max_depth_rel, st.lit_checked, st.max_rad_rel, st.sphere_texels);
        CHECK(st.plane_texels > 100000);
        CHECK(st.sphere_texels > 1000);
        CHECK(st.max_depth_rel < 2e-6);
        CHECK(st.lit_checked > 50000);
        CHECK(st.max_rad_rel < 0.005);
        /* fitted near/far: the plane's nearest point is straight below */
        CHECK(map->near_plane > 2.0 && map->near_plane < 4.0);
        CHECK(map->far_plane > 4.0 && map->far_plane < 12.0);
        /* texels covered: the whole square sees the plane */
        CHECK(map->covered_texels == (uint64_t)512 * 512);
    }
    elm_map_destroy(map);

    /* Default bias: everything the plane stores stays lit against its own
     * depth (stored f <= f of the surface itself), and the bias is small. */
    elm_bake_params pd;
    CHECK(elm_bake_params_resolve(s, l, NULL, NULL, &pd) == ELM_OK);
    pd.resolution = 512;
    CHECK(elm_bake_run(ctx, s, l, &pd, NULL, NULL, &map) == ELM_OK);
    if (map) {
        double range = map->far_plane - map->near_plane;
        int bad = 0, n = 0;
        double max_bias_texels = 0;
        for (int j = 0; j < 512; j += 3)
            for (int i = 0; i < 512; i += 3) {
                double dir[3];
                texel_ray(&pd, -1, i, j, dir);
                if (dir[1] >= 0)
                    continue;
                double sp = -l->position[1] / dir[1];
                double hx = l->position[0] + sp * dir[0], hz = l->position[2] + sp * dir[2];
                double dx = hx - c[0], dz = hz - c[2];
                if (dx * dx + dz * dz < 4.0)
                    continue;       /* near the sphere and its shadow */
                float f = map->pixels[((size_t)j * 512 + i) * 4 + 3];
                double z_stored = map->far_plane - f * range;
                double w = 2 * sp * tan(pd.fov / 2) / 512;
                n++;
                if (z_stored < sp) bad++;
                if ((z_stored - sp) / w > max_bias_texels) max_bias_texels = (z_stored - sp) / w;
            }
        fprintf(stderr, "spot default bias: %d of %d plane texels below their own depth, max bias %.2f texels\n", bad, n,
               max_bias_texels);
        CHECK(n > 5000);
        CHECK(bad == 0);
        CHECK(max_bias_texels < 4.0);
    }
    elm_map_destroy(map);
    elm_scene_destroy(s);
}

static void test_point(elm_context *ctx)
{
    double c[3] = { 0.0, 1.0, 0.7 }, r = 0.5;
    elm_scene *s = make_scene(c, r);
    elm_light *l = ts_add_light(s, ELM_LIGHT_POINT, "point");
    l->position[0] = 0.3; l->position[1] = 3; l->position[2] = -0.2;
    l->intensity = 50;
    l->color[1] = 0.5f;
    elm_bake_desc d = { 0 };
    d.resolution = 256;
    d.set_bias_constant = d.set_bias_slope = 1;
    elm_bake_params p;
    CHECK(elm_bake_params_resolve(s, l, &d, NULL, &p) == ELM_OK);
    CHECK(p.layout == ELM_LAYOUT_CUBE);
    elm_map *map = NULL;
    CHECK(elm_context_upload(ctx, s) == ELM_OK);
    CHECK(elm_bake_run(ctx, s, l, &p, NULL, NULL, &map) == ELM_OK);
    if (map) {
        CHECK(map->width == 256 && map->height == 6 * 256);
        stats st = { 0 };
        for (int f = 0; f < 6; f++)
            check_face(map, &p, l, f, c, r, &st);
        fprintf(stderr, "point: %d plane texels, max depth rel error %.3g; %d lit, max radiance rel error %.3g; %d sphere texels\n",
               st.plane_texels, st.max_depth_rel, st.lit_checked, st.max_rad_rel, st.sphere_texels);
        CHECK(st.plane_texels > 2 * 256 * 256);
        CHECK(st.sphere_texels > 500);
        CHECK(st.max_depth_rel < 2e-6);
        CHECK(st.max_rad_rel < 0.005);
        /* green is half of red everywhere */
        int ok = 1;
        for (size_t i = 0; i < (size_t)256 * 256 * 6; i++) {
            const float *px = map->pixels + 4 * i;
            if (px[0] > 1e-3f && fabsf(px[1] - 0.5f * px[0]) > 1e-5f * px[0]) ok = 0;
        }
        CHECK(ok);
        /* the +Y face sees nothing (the plane is below, the sphere beside) */
        size_t empty = 0;
        for (size_t i = (size_t)2 * 256 * 256; i < (size_t)3 * 256 * 256; i++)
            if (map->pixels[4 * i + 3] == map->empty_value) empty++;
        CHECK(empty > (size_t)256 * 256 * 9 / 10);
    }
    elm_map_destroy(map);
    elm_scene_destroy(s);
}

/* Directional light: orthographic map fitted to the scene. */
static void test_directional(elm_context *ctx)
{
    double c[3] = { 0.0, 1.0, 0.0 }, r = 0.5;
    elm_scene *s = make_scene(c, r);
    elm_light *l = ts_add_light(s, ELM_LIGHT_DIRECTIONAL, "sun");
    double dl = sqrt(0.3 * 0.3 + 1 + 0.2 * 0.2);
    l->direction[0] = 0.3 / dl; l->direction[1] = -1 / dl; l->direction[2] = 0.2 / dl;
    double up[3] = { 0, 0, -1 }, k = up[2] * l->direction[2], ul = 0;
    for (int i = 0; i < 3; i++) { up[i] -= k * l->direction[i]; ul += up[i] * up[i]; }
    for (int i = 0; i < 3; i++) l->up[i] = up[i] / sqrt(ul);
    l->intensity = 3.0f;   /* lux */
    elm_bake_desc d = { 0 };
    d.resolution = 384;
    d.set_bias_constant = d.set_bias_slope = 1;
    elm_bake_params p;
    CHECK(elm_bake_params_resolve(s, l, &d, NULL, &p) == ELM_OK);
    CHECK(p.orthographic && p.layout == ELM_LAYOUT_SINGLE);
    elm_map *map = NULL;
    CHECK(elm_context_upload(ctx, s) == ELM_OK);
    CHECK(elm_bake_run(ctx, s, l, &p, NULL, NULL, &map) == ELM_OK);
    if (map) {
        double inv[16];
        elm_mat4_invert(p.view, inv);
        double eye[3] = { inv[12], inv[13], inv[14] };
        double right[3] = { p.view[0], p.view[4], p.view[8] }, upv[3] = { p.view[1], p.view[5], p.view[9] };
        double range = map->far_plane - map->near_plane, max_rel = 0, max_rad = 0;
        int n = 0, edge_hits = 0;
        for (int j = 0; j < 384; j++)
            for (int i = 0; i < 384; i++) {
                double x = (2.0 * (i + 0.5) / 384 - 1.0) * p.ortho_half[0];
                double y = (1.0 - 2.0 * (j + 0.5) / 384) * p.ortho_half[1];
                double o[3];
                for (int a = 0; a < 3; a++) o[a] = eye[a] + x * right[a] + y * upv[a];
                /* skip rays near the sphere */
                double oc[3] = { o[0] - c[0], o[1] - c[1], o[2] - c[2] };
                double b = oc[0] * l->direction[0] + oc[1] * l->direction[1] + oc[2] * l->direction[2];
                double cc = oc[0] * oc[0] + oc[1] * oc[1] + oc[2] * oc[2] - (r * 1.05) * (r * 1.05);
                if (b * b - cc > 0)
                    continue;
                double sp = -o[1] / l->direction[1];
                double hx = o[0] + sp * l->direction[0], hz = o[2] + sp * l->direction[2];
                if (fabs(hx) > 9.95 || fabs(hz) > 9.95) {
                    edge_hits++;
                    continue;
                }
                const float *px = map->pixels + ((size_t)j * 384 + i) * 4;
                double zm = map->far_plane - px[3] * range;
                max_rel = fmax(max_rel, fabs(zm - sp) / map->far_plane);
                double rad = ALBEDO / M_PI * 3.0 * (-l->direction[1]);
                max_rad = fmax(max_rad, fabs(px[0] - rad) / rad);
                n++;
            }
        fprintf(stderr, "directional: %d plane texels, max depth error / far %.3g, radiance %.3g\n", n, max_rel, max_rad);
        CHECK(n > 100000);
        CHECK(max_rel < 2e-6);
        CHECK(max_rad < 1e-4);
        /* fitted: the map's edges touch the plane's corners (edge texels exist) */
        CHECK(edge_hits > 0);
    }
    elm_map_destroy(map);
    elm_scene_destroy(s);
}

/* A map larger than one tile (2048) is rendered in tiles; the seams must
 * not show: depth equals the analytic value everywhere. */
static void test_tiles(elm_context *ctx)
{
    double c[3] = { 0.5, 1.0, 0.0 }, r = 0.5;
    elm_scene *s = make_scene(c, r);
    elm_light *l = ts_add_light(s, ELM_LIGHT_SPOT, "spot");
    l->position[1] = 4;
    double dl = sqrt(1.04);
    l->direction[0] = 0.2 / dl; l->direction[1] = -1 / dl; l->direction[2] = 0;
    l->up[1] = 0; l->up[2] = -1;
    l->intensity = 100;
    l->outer_cone = 0.6f;
    elm_bake_desc d = { 0 };
    d.resolution = 2500;
    d.set_bias_constant = d.set_bias_slope = 1;
    elm_bake_params p;
    CHECK(elm_bake_params_resolve(s, l, &d, NULL, &p) == ELM_OK);
    elm_map *map = NULL;
    CHECK(elm_context_upload(ctx, s) == ELM_OK);
    CHECK(elm_bake_run(ctx, s, l, &p, NULL, NULL, &map) == ELM_OK);
    if (map) {
        stats st = { 0 };
        check_face(map, &p, l, -1, c, r, &st);
        fprintf(stderr, "tiles 2500^2: %d plane texels, max depth rel error %.3g, radiance %.3g\n", st.plane_texels,
                st.max_depth_rel, st.max_rad_rel);
        CHECK(st.plane_texels > 5000000);
        CHECK(st.max_depth_rel < 2e-6);
        CHECK(st.max_rad_rel < 0.005);
    }
    elm_map_destroy(map);
    elm_scene_destroy(s);
}

/* alphaMode MASK below the cutoff: the surface neither receives light nor
 * casts a shadow. A mirrored (negative scale) single-sided plane still
 * faces the light. Geometry behind the light is culled. */
static void test_mask_mirror_cull(elm_context *ctx)
{
    elm_scene *s;
    elm_scene_create(&s);
    int32_t m = (int32_t)ts_add_material(s, ALBEDO, ALBEDO, ALBEDO);
    int32_t hole = (int32_t)ts_add_material(s, 1, 0, 0);
    s->materials[hole].base_color[3] = 0.3f;
    s->materials[hole].alpha_mode = ELM_ALPHA_MASK;
    s->materials[hole].alpha_cutoff = 0.5f;
    ts_plane_y(s, 0.0, 10.0, m);
    ts_plane_y(s, 1.0, 10.0, hole);        /* covers everything, but is a hole */
    ts_plane_y(s, 5.0, 1.0, m);            /* behind the light: culled */
    s->instances[0].world[0] = -1.0;       /* mirror the receiver in x */
    elm_light *l = ts_add_light(s, ELM_LIGHT_SPOT, "spot");
    l->position[1] = 3;
    l->direction[1] = -1; l->direction[2] = 0;
    l->up[1] = 0; l->up[2] = -1;
    l->intensity = 10;
    elm_bake_desc d = { 0 };
    d.resolution = 64;
    elm_bake_params p;
    CHECK(elm_bake_params_resolve(s, l, &d, NULL, &p) == ELM_OK);
    elm_map *map = NULL;
    CHECK(elm_context_upload(ctx, s) == ELM_OK);
    CHECK(elm_bake_run(ctx, s, l, &p, NULL, NULL, &map) == ELM_OK);
    if (map) {
        /* every texel sees the floor at y = 0, at depth 3, lit white */
        int ok_depth = 1, ok_rgb = 1;
        double range = map->far_plane - map->near_plane;
        for (int i = 0; i < 64 * 64; i++) {
            const float *px = map->pixels + 4 * i;
            double z = map->far_plane - px[3] * range;
            if (!(z > 3.0 - 1e-4 && z < 3.2)) ok_depth = 0;
            if (!(fabsf(px[0] - px[1]) <= 1e-6f * px[0])) ok_rgb = 0;   /* not red */
        }
        CHECK(map->pixels[(32 * 64 + 32) * 4] > 0.1f);   /* the mirrored floor is lit */
        CHECK_MSG(ok_depth, "the masked plane or the culled one shows in the shadow channel");
        CHECK_MSG(ok_rgb, "the masked (red) plane shows in the light channel, or the mirrored floor is culled");
        CHECK(map->triangles_culled == 2);
        CHECK(map->triangles_drawn == 4);
    }
    elm_map_destroy(map);
    elm_scene_destroy(s);
}

/* Acne with the default bias: a plane lit at 0..89 degrees from the
 * normal. Receivers are the plane points a 4x finer, unbiased bake sees
 * (so they lie between the coarse map's texel centres); each must be lit
 * by the coarse map's nearest texel. Float depth and PNG16/PNG8
 * quantisation (depth_bits) are covered. */
static void test_acne(elm_context *ctx)
{
    static const double angles[] = { 0, 30, 60, 80, 85, 89 };
    static const uint32_t bits[] = { 32, 16, 8 };
    for (size_t a = 0; a < sizeof angles / sizeof angles[0]; a++)
        for (size_t b = 0; b < sizeof bits / sizeof bits[0]; b++) {
            elm_scene *s;
            elm_scene_create(&s);
            ts_plane_y(s, 0.0, 50.0, (int32_t)ts_add_material(s, ALBEDO, ALBEDO, ALBEDO));
            elm_light *l = ts_add_light(s, ELM_LIGHT_SPOT, "spot");
            double th = angles[a] * M_PI / 180;
            l->position[0] = 5 * sin(th); l->position[1] = 5 * cos(th); l->position[2] = 0;
            l->direction[0] = -sin(th); l->direction[1] = -cos(th); l->direction[2] = 0;
            l->up[0] = 0; l->up[1] = 0; l->up[2] = -1;
            l->outer_cone = (float)(20 * M_PI / 180);
            CHECK(elm_context_upload(ctx, s) == ELM_OK);
            elm_bake_desc d1 = { 0 }, d4 = { 0 };
            d1.resolution = 128;
            d1.depth_bits = bits[b];
            d4.resolution = 512;
            d4.set_bias_constant = d4.set_bias_slope = 1;
            elm_bake_params p1, p4;
            CHECK(elm_bake_params_resolve(s, l, &d1, NULL, &p1) == ELM_OK);
            CHECK(elm_bake_params_resolve(s, l, &d4, NULL, &p4) == ELM_OK);
            elm_map *m1 = NULL, *m4 = NULL;
            CHECK(elm_bake_run(ctx, s, l, &p1, NULL, NULL, &m1) == ELM_OK);
            CHECK(elm_bake_run(ctx, s, l, &p4, NULL, NULL, &m4) == ELM_OK);
            if (m1 && m4) {
                double r1 = m1->far_plane - m1->near_plane, r4 = m4->far_plane - m4->near_plane;
                double steps = bits[b] < 32 ? (double)((1u << bits[b]) - 1u) : 0;
                int n = 0, shadowed = 0;
                for (int j = 0; j < 512; j++)
                    for (int i = 0; i < 512; i++) {
                        float a4 = m4->pixels[((size_t)j * 512 + i) * 4 + 3];
                        if (a4 == m4->empty_value)
                            continue;
                        double z = m4->far_plane - a4 * r4;
                        double stored = m1->pixels[((size_t)(j / 4) * 128 + (size_t)(i / 4)) * 4 + 3];
                        if (stored == m1->empty_value)
                            continue;
                        if (steps > 0)      /* what the integer file holds */
                            stored = floor(fmin(fmax(stored, 0.0), 1.0) * steps + 0.5) / steps;
                        double fr = (m1->far_plane - z) / r1;
                        n++;
                        if (fr < stored)
                            shadowed++;
                    }
                fprintf(stderr, "acne: %2.0f deg, %2u-bit depth: %d of %d receivers falsely shadowed\n", angles[a],
                        bits[b], shadowed, n);
                CHECK(n > 1000);
                CHECK_MSG(shadowed == 0, "%g degrees, %u bits: %d of %d receivers falsely shadowed", angles[a],
                          bits[b], shadowed, n);
            }
            elm_map_destroy(m1);
            elm_map_destroy(m4);
            elm_scene_destroy(s);
        }
}

int main(void)
{
    elm_context *ctx = NULL;
    CHECK(elm_context_create(NULL, &ctx) == ELM_OK);
    if (ctx) {
        test_spot(ctx);
        test_point(ctx);
        test_directional(ctx);
        test_tiles(ctx);
        test_mask_mirror_cull(ctx);
        test_acne(ctx);
    }
    elm_context_destroy(ctx);
    return check_summary("test_bake");
}
