/* test_viewdep.c - camera-aware (view-dependent) bakes against closed forms:
 * a spot light over a plane seen by a camera. The specular layer's peak
 * lies at the mirror point of the light in the plane (the point where the
 * halfway vector is the normal), its values are glTF 2.0 Appendix B's BRDF
 * computed here by hand (GGX D, height-correlated Smith V, Schlick F),
 * Fresnel at normal incidence is F0 = mix(0.04, base, metallic), RGB is
 * diffuse + specular, the shadow channel is the view-independent bake's,
 * and the final pass puts the highlight at the mirror point too. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../../core/elm.h"
#include "check.h"
#include "testscene.h"

#define RES 256

static const double LIGHT[3] = { -1.0, 3.0, 0.0 };

/* glTF Appendix B at a point of the plane y = 0 (normal +Y), for the spot
 * of the scene (inside its inner cone: falloff 1), intensity I. */
static void brdf_closed_form(const double p[3], const double cam[3], const float base[3], double metal, double rough,
                             double I, double out_spec[3], double out_diff[3])
{
    double l[3], v[3], h[3], dl = 0, dv = 0, hh = 0;
    for (int k = 0; k < 3; k++) {
        l[k] = LIGHT[k] - p[k];
        v[k] = cam[k] - p[k];
        dl += l[k] * l[k];
        dv += v[k] * v[k];
    }
    double d = sqrt(dl);
    dv = sqrt(dv);
    for (int k = 0; k < 3; k++) {
        l[k] /= d;
        v[k] /= dv;
        h[k] = l[k] + v[k];
        hh += h[k] * h[k];
    }
    hh = sqrt(hh);
    for (int k = 0; k < 3; k++)
        h[k] /= hh;
    double nl = l[1], nv = v[1], nh = h[1], vh = v[0] * h[0] + v[1] * h[1] + v[2] * h[2];
    double a = rough * rough, a2 = a * a;
    double D = a2 / (M_PI * pow(nh * nh * (a2 - 1) + 1, 2));
    double V = 0.5 / (nl * sqrt(nv * nv * (1 - a2) + a2) + nv * sqrt(nl * nl * (1 - a2) + a2));
    double E = I * nl / (d * d);
    double fw = pow(1 - vh, 5);
    for (int c = 0; c < 3; c++) {
        double f0 = 0.04 * (1 - metal) + base[c] * metal;
        double F = f0 + (1 - f0) * fw;
        out_spec[c] = F * D * V * E;
        out_diff[c] = (1 - metal) * (1 - (0.04 + 0.96 * fw)) * base[c] / M_PI * E;
    }
}

/* Where the ray of NDC (x, y) of proj * view meets the plane y = 0. */
static int plane_hit(const double proj[16], const double view[16], double x, double y, double out[3])
{
    double pv[16], inv[16];
    elm_mat4_mul(proj, view, pv);
    if (!elm_mat4_invert(pv, inv))
        return 0;
    double a[3], b[3];
    for (int e = 0; e < 2; e++) {
        double q[4], z = e ? 1.0 : -1.0;
        for (int r = 0; r < 4; r++)
            q[r] = inv[r] * x + inv[4 + r] * y + inv[8 + r] * z + inv[12 + r];
        for (int k = 0; k < 3; k++)
            (e ? b : a)[k] = q[k] / q[3];
    }
    double t = a[1] / (a[1] - b[1]);
    for (int k = 0; k < 3; k++)
        out[k] = a[k] + t * (b[k] - a[k]);
    return 1;
}

/* The world point of the plane y = 0 that texel (i, j) of a single map sees. */
static int texel_point(const elm_map *m, double i, double j, double out[3])
{
    return plane_hit(m->proj, m->view, 2.0 * (i + 0.5) / m->width - 1.0, 1.0 - 2.0 * (j + 0.5) / m->height, out);
}

static elm_scene *plane_scene(const float base[3], float metal, float rough)
{
    elm_scene *s;
    if (elm_scene_create(&s) != ELM_OK)
        return NULL;
    uint32_t m = ts_add_material(s, base[0], base[1], base[2]);
    s->materials[m].metallic = metal;
    s->materials[m].roughness = rough;
    s->materials[m].metallic_roughness_texture.texture = -1;
    s->materials[m].normal_texture.texture = -1;
    s->materials[m].occlusion_texture.texture = -1;
    s->materials[m].normal_scale = 1;
    s->materials[m].occlusion_strength = 1;
    ts_plane_y(s, 0.0, 6.0, (int32_t)m);
    elm_light *l = ts_add_light(s, ELM_LIGHT_SPOT, "Spot");
    memcpy(l->position, LIGHT, sizeof l->position);
    l->direction[0] = 0; l->direction[1] = -1; l->direction[2] = 0;
    l->up[0] = 0; l->up[1] = 0; l->up[2] = -1;
    l->intensity = 50;
    l->inner_cone = (float)(50 * M_PI / 180);
    l->outer_cone = (float)(55 * M_PI / 180);
    return s;
}

static elm_map *bake(elm_context *ctx, elm_scene *s, const double cam[3], elm_shading_model model)
{
    elm_bake_desc d = { 0 };
    d.resolution = RES;
    elm_bake_params p;
    if (elm_bake_params_resolve(s, &s->lights[0], &d, NULL, &p) != ELM_OK)
        return NULL;
    p.camera.model = model;
    if (cam)
        memcpy(p.camera.position, cam, sizeof p.camera.position);
    elm_map *m = NULL;
    elm_context_upload(ctx, s);
    if (elm_bake_run(ctx, s, &s->lights[0], &p, NULL, NULL, &m) != ELM_OK)
        return NULL;
    return m;
}

/* The texel of the largest specular (channel c). */
static size_t spec_peak(const elm_map *m, int c)
{
    size_t best = 0, n = (size_t)m->width * m->height;
    for (size_t k = 1; k < n; k++)
        if (m->specular[3 * k + c] > m->specular[3 * best + c])
            best = k;
    return best;
}

int main(void)
{
    elm_context *ctx = NULL;
    CHECK(elm_context_create(&(elm_context_desc){ .threads = 2 }, &ctx) == ELM_OK);
    if (!ctx)
        return check_summary("test_viewdep");

    /* ---- a dielectric (black base: specular only), roughness 0.3 ---- */
    const double cam[3] = { 2.0, 2.0, 0.0 };
    const double mirror[3] = { (LIGHT[0] * cam[1] + cam[0] * LIGHT[1]) / (LIGHT[1] + cam[1]), 0.0, 0.0 };
    {
        const float base[3] = { 0.5f, 0.5f, 0.5f };
        elm_scene *s = plane_scene(base, 0.0f, 0.3f);
        elm_map *lam = bake(ctx, s, NULL, ELM_MODEL_LAMBERT);
        elm_map *m = bake(ctx, s, cam, ELM_MODEL_GLTF);
        CHECK(lam && m);
        if (lam && m) {
            CHECK(!lam->diffuse && !lam->specular && lam->camera.model == ELM_MODEL_LAMBERT);
            CHECK(m->diffuse && m->specular && m->camera.model == ELM_MODEL_GLTF);
            size_t n = (size_t)m->width * m->height, alpha_diff = 0, sum_bad = 0;
            double worst_spec = 0, worst_diff = 0;
            for (size_t k = 0; k < n; k++) {
                alpha_diff += m->pixels[4 * k + 3] != lam->pixels[4 * k + 3];
                for (int c = 0; c < 3; c++)
                    sum_bad += fabsf(m->pixels[4 * k + c] - (m->diffuse[3 * k + c] + m->specular[3 * k + c])) >
                               1e-6f * (1 + m->pixels[4 * k + c]);
            }
            CHECK_MSG(alpha_diff == 0, "the shadow channel differs from the view-independent bake's in %zu texels",
                      alpha_diff);
            CHECK_MSG(sum_bad == 0, "RGB != diffuse + specular in %zu values", sum_bad);
            /* the peak at the mirror point */
            size_t pk = spec_peak(m, 0);
            double pw[3];
            CHECK(texel_point(m, (double)(pk % m->width), (double)(pk / m->width), pw));
            double foot = 2.0 * 3.0 * tan(55 * M_PI / 180) / RES;      /* texel footprint at the plane */
            double dist = hypot(pw[0] - mirror[0], pw[2] - mirror[2]);
            CHECK_MSG(dist <= 1.5 * foot, "specular peak at (%.4f, %.4f), mirror point (%.4f, 0): %.4f m off (texel %.4f m)",
                      pw[0], pw[2], mirror[0], dist, foot);
            /* values against the closed form, at the texels' own points
             * (every 7th texel of the lit plane, inside the inner cone) */
            for (size_t k = 0; k < n; k += 7) {
                double p[3], sp[3], df[3];
                if (!texel_point(m, (double)(k % m->width), (double)(k / m->width), p))
                    continue;
                double dx = p[0] - LIGHT[0], dz = p[2] - LIGHT[2];
                if (atan2(hypot(dx, dz), LIGHT[1]) > 48 * M_PI / 180)
                    continue;
                brdf_closed_form(p, cam, base, 0.0, 0.3, 50.0, sp, df);
                double es = fabs(m->specular[3 * k] - sp[0]) / (sp[0] + 1e-3 * m->specular[3 * pk]);
                double ed = fabs(m->diffuse[3 * k] - df[0]) / df[0];
                if (es > worst_spec) worst_spec = es;
                if (ed > worst_diff) worst_diff = ed;
            }
            CHECK_MSG(worst_spec < 2e-3, "specular vs glTF Appendix B by hand: worst relative error %.3g", worst_spec);
            CHECK_MSG(worst_diff < 2e-3, "diffuse vs (1-m)(1-F_d) base/pi E: worst relative error %.3g", worst_diff);
            {
                double sp[3], df[3], p[3];
                texel_point(m, (double)(pk % m->width), (double)(pk / m->width), p);
                brdf_closed_form(p, cam, base, 0.0, 0.3, 50.0, sp, df);
                printf("peak specular %.6g at (%.4f, %.4f) (mirror point x = %.4f), closed form there %.6g\n",
                       (double)m->specular[3 * pk], p[0], p[2], mirror[0], sp[0]);
                CHECK_NEAR(m->specular[3 * pk], sp[0], 2e-3 * sp[0]);
            }

            /* the final pass from the same camera: the highlight at the mirror point */
            elm_apply_desc ad;
            memset(&ad, 0, sizeof ad);
            ad.width = ad.height = 256;
            double dir[3] = { mirror[0] - cam[0], -cam[1], 0 }, dl = hypot(dir[0], dir[1]);
            dir[0] /= dl;
            dir[1] /= dl;
            const double up[3] = { 0, 1, 0 };
            elm_mat4_look_dir(cam, dir, up, ad.view);
            elm_mat4_perspective(50 * M_PI / 180, 1.0, 0.1, 100.0, ad.proj);
            ad.threads = 2;
            float *img = malloc(256 * 256 * 4 * sizeof(float)), *img_l = malloc(256 * 256 * 4 * sizeof(float));
            const elm_map *mp[1] = { m }, *ml[1] = { lam };
            ad.maps = mp;
            ad.map_count = 1;
            CHECK(elm_apply_run(ctx, s, &ad, NULL, NULL, img, NULL) == ELM_OK);
            ad.maps = ml;
            ad.map_count = 1;
            CHECK(elm_apply_run(ctx, s, &ad, NULL, NULL, img_l, NULL) == ELM_OK);
            /* the specular part of the image: camera-aware minus about
             * its diffuse part (0.96 = 1 - F_d at normal incidence of the
             * Lambert image's) */
            size_t best = 0;
            double bv = -1;
            for (size_t k = 0; k < 256 * 256; k++) {
                double v = img[4 * k] - 0.96 * img_l[4 * k];
                if (v > bv) {
                    bv = v;
                    best = k;
                }
            }
            /* the pixel's ray onto the plane */
            double hp[3] = { 0, 0, 0 };
            CHECK(plane_hit(ad.proj, ad.view, 2.0 * ((double)(best % 256) + 0.5) / 256 - 1,
                            1 - 2.0 * ((double)(best / 256) + 0.5) / 256, hp));
            double hx = hp[0], hz = hp[2];
            printf("applied highlight at (%.4f, %.4f), mirror point (%.4f, 0)\n", hx, hz, mirror[0]);
            CHECK_MSG(hypot(hx - mirror[0], hz) <= 2.0 * foot, "applied highlight %.4f m from the mirror point",
                      hypot(hx - mirror[0], hz));
            free(img);
            free(img_l);
        }
        elm_map_destroy(lam);
        elm_map_destroy(m);
        elm_scene_destroy(s);
    }

    /* ---- Fresnel at normal incidence: light and camera on the normal ---- */
    {
        const float base[3] = { 0.9f, 0.5f, 0.2f };
        const double above[3] = { 0.0, 2.0, 0.0 };
        double light_above[3] = { 0.0, 3.0, 0.0 };
        for (int metal = 0; metal <= 1; metal++) {
            elm_scene *s = plane_scene(base, (float)metal, 0.5f);
            memcpy(s->lights[0].position, light_above, sizeof light_above);
            elm_map *m = bake(ctx, s, above, ELM_MODEL_GLTF);
            CHECK(m != NULL);
            if (!m) {
                elm_scene_destroy(s);
                continue;
            }
            /* the texels around the centre see (0, 0, 0) within a texel:
             * N.V, N.L, N.H ~ 1, so D = 1/(pi a^2), V = 1/(4 NL NV) ~ 1/4 */
            size_t c = (size_t)(RES / 2) * RES + RES / 2;
            double p[3];
            texel_point(m, RES / 2, RES / 2, p);
            double a2 = pow(0.25, 2), d2 = 9 + p[0] * p[0] + p[2] * p[2];
            double spec0 = 1.0 / (M_PI * a2) * 0.25 * 50.0 / d2;
            for (int k = 0; k < 3; k++) {
                double f0 = metal ? base[k] : 0.04;
                CHECK_MSG(fabs(m->specular[3 * c + k] / spec0 - f0) < 5e-3 * f0 + 1e-4,
                          "metallic %d, channel %d: F at normal incidence %.5f, F0 %.5f", metal, k,
                          m->specular[3 * c + k] / spec0, f0);
            }
            if (metal)
                CHECK_MSG(m->diffuse[3 * c] == 0.0f, "a metal has no diffuse lobe (%g)", m->diffuse[3 * c]);
            elm_map_destroy(m);
            elm_scene_destroy(s);
        }
    }

    /* ---- a camera behind the light, on its line to the plane's origin:
     * V = L there (V.H rounds above 1), every value stays finite ---- */
    {
        const float base[3] = { 0.5f, 0.5f, 0.5f };
        const double behind[3] = { LIGHT[0] * 1.5, LIGHT[1] * 1.5, LIGHT[2] * 1.5 };
        elm_scene *s = plane_scene(base, 0.0f, 0.5f);
        elm_map *m = bake(ctx, s, behind, ELM_MODEL_GLTF);
        CHECK(m && m->specular);
        size_t bad = 0;
        for (size_t k = 0; m && k < (size_t)m->width * m->height; k++)
            for (int c = 0; c < 3; c++)
                bad += !isfinite(m->pixels[4 * k + c]) || !isfinite(m->specular[3 * k + c]) ||
                       !isfinite(m->diffuse[3 * k + c]) || (m->incident && !isfinite(m->incident[3 * k + c]));
        CHECK_MSG(bad == 0, "camera behind the light: %zu non-finite values", bad);
        elm_map_destroy(m);
        elm_scene_destroy(s);
    }

    /* ---- the paper's trick: Blinn-Phong of a light at the camera ---- */
    {
        const float base[3] = { 0.5f, 0.5f, 0.5f };
        elm_scene *s = plane_scene(base, 0.0f, 0.3f);
        elm_map *m = bake(ctx, s, cam, ELM_MODEL_PAPER);
        CHECK(m && m->specular);
        if (m && m->specular) {
            size_t pk = spec_peak(m, 0);
            double pw[3];
            texel_point(m, (double)(pk % m->width), (double)(pk / m->width), pw);
            double foot = 2.0 * 3.0 * tan(55 * M_PI / 180) / RES;
            CHECK_MSG(hypot(pw[0] - mirror[0], pw[2]) <= 1.5 * foot, "paper: peak %.4f m off the mirror point",
                      hypot(pw[0] - mirror[0], pw[2]));
            /* n = 2 / alpha^2 - 2, value 0.04 (n + 8) / (8 pi) N.H^n * I / d^2 */
            double n = 2.0 / pow(0.09, 2) - 2.0, d2 = 0;
            for (int k = 0; k < 3; k++)
                d2 += (LIGHT[k] - pw[k]) * (LIGHT[k] - pw[k]);
            double l[3], v[3], h[3], hl = 0, ll = sqrt(d2), vl = 0;
            for (int k = 0; k < 3; k++) {
                l[k] = (LIGHT[k] - pw[k]) / ll;
                v[k] = cam[k] - pw[k];
                vl += v[k] * v[k];
            }
            vl = sqrt(vl);
            for (int k = 0; k < 3; k++) {
                h[k] = l[k] + v[k] / vl;
                hl += h[k] * h[k];
            }
            double want = 50.0 / d2 * 0.04 * (n + 8) / (8 * M_PI) * pow(h[1] / sqrt(hl), n);
            CHECK_MSG(fabs(m->specular[3 * pk] - want) < 5e-3 * want, "paper: peak %.6g, closed form %.6g",
                      (double)m->specular[3 * pk], want);
        }
        elm_map_destroy(m);
        elm_scene_destroy(s);
    }
    elm_context_destroy(ctx);
    return check_summary("test_viewdep");
}
