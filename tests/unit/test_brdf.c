/* test_brdf.c - the glTF metallic-roughness BRDF of core/brdf.c against
 * closed forms and numerical integrals:
 *   - Fresnel: at normal incidence the specular weight is F0 (0.04 for a
 *     dielectric, the base colour for a metal); at grazing incidence it
 *     tends to 1 and the dielectric's diffuse to 0;
 *   - D is a normalised distribution: int D(h) (N.H) dw_h = 1;
 *   - the white furnace: the directional albedo of the specular lobe with
 *     F = 1, E(v) = int D Vis (N.L) dw_l, is <= 1 for every roughness and
 *     view angle, ~1 for smooth surfaces away from grazing, and at
 *     roughness 1 (alpha = 1: D = 1/pi, Vis = 0.5 / (N.L + N.V)) equals
 *     the closed form 1 - mu ln((1 + mu) / mu), mu = N.V (the known energy
 *     loss of single-scattering GGX: 69% at normal incidence); computed by
 *     two independent quadratures (over l on the sphere, and over h with
 *     GGX's own change of variables), which must agree;
 *   - reciprocity f(v, l) = f(l, v), and the split diffuse + specular. */
#include <math.h>

#include "check.h"
#include "../../core/elm.h"

static void unit(double v[3])
{
    double l = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    v[0] /= l; v[1] /= l; v[2] /= l;
}

static const double N[3] = { 0, 0, 1 };

/* direction at polar angle t (from +Z), azimuth p */
static void dir(double t, double p, double out[3])
{
    out[0] = sin(t) * cos(p);
    out[1] = sin(t) * sin(p);
    out[2] = cos(t);
}

/* specular with F = 1: metallic 1, base colour 1 */
static double lobe(const double v[3], const double l[3], double roughness)
{
    double d[3], s[3];
    elm_brdf_gltf(N, v, l, &(elm_brdf_material){ .base_color = { 1, 1, 1 }, .metallic = 1.0, .roughness = roughness },
                  d, s);
    return s[0];
}

/* E(v) by a midpoint rule over l in (cos theta, phi): cos theta uniform. */
static double albedo_sphere(double theta_v, double roughness, int nt, int np)
{
    double v[3], l[3], sum = 0;
    dir(theta_v, 0, v);
    for (int i = 0; i < nt; i++) {
        double mu = (i + 0.5) / nt;
        for (int j = 0; j < np; j++) {
            double p = 2 * M_PI * (j + 0.5) / np;
            dir(acos(mu), p, l);
            sum += lobe(v, l, roughness) * mu;
        }
    }
    return sum * 2 * M_PI / ((double)nt * np);
}

/* E(v) over the half vector: GGX's CDF maps u in [0,1) to tan^2(theta_h) =
 * alpha^2 u / (1 - u), with D (N.H) dw_h = du dphi / (2 pi); dw_l =
 * 4 (V.H) dw_h. */
static double albedo_half(double theta_v, double roughness, int nu, int np)
{
    double a = roughness * roughness;
    double v[3], h[3], l[3], sum = 0;
    dir(theta_v, 0, v);
    for (int i = 0; i < nu; i++) {
        double u = (i + 0.5) / nu;
        double th = atan(a * sqrt(u / (1 - u)));
        for (int j = 0; j < np; j++) {
            double p = 2 * M_PI * (j + 0.5) / np;
            dir(th, p, h);
            double vh = v[0] * h[0] + v[1] * h[1] + v[2] * h[2];
            if (vh <= 0)
                continue;
            for (int k = 0; k < 3; k++)
                l[k] = 2 * vh * h[k] - v[k];
            double nl = l[2], nh = h[2];
            if (nl <= 0)
                continue;
            /* f N.L dw_l / (D N.H dw_h) = Vis (N.L) 4 (V.H) / (N.H) */
            sum += elm_brdf_smith_vis(nl, v[2], a) * nl * 4 * vh / nh;
        }
    }
    return sum / ((double)nu * np);
}

static void test_fresnel(void)
{
    const double c[3] = { 0.9, 0.5, 0.1 };
    for (int r = 1; r <= 10; r++) {
        double rough = r / 10.0, a = rough * rough;
        double d[3], s[3];
        double peak = elm_brdf_ggx_d(1, a) * elm_brdf_smith_vis(1, 1, a);
        CHECK_NEAR(peak, 1.0 / (M_PI * a * a) * 0.25, 1e-12 * peak);
        CHECK(elm_brdf_gltf(N, N, N, &(elm_brdf_material){ .base_color = { c[0], c[1], c[2] }, .roughness = rough },
                            d, s) == 1);
        for (int k = 0; k < 3; k++) {
            CHECK_NEAR(s[k] / peak, 0.04, 1e-12);           /* F0 of ior 1.5 */
            CHECK_NEAR(d[k], 0.96 * c[k] / M_PI, 1e-12);
        }
        elm_brdf_gltf(N, N, N,
                      &(elm_brdf_material){ .base_color = { c[0], c[1], c[2] }, .metallic = 1.0, .roughness = rough },
                      d, s);
        for (int k = 0; k < 3; k++) {
            CHECK_NEAR(s[k] / peak, c[k], 1e-12);          /* F0 = base colour */
            CHECK(d[k] == 0.0);
        }
        /* half metal: the mix of the two */
        elm_brdf_gltf(N, N, N,
                      &(elm_brdf_material){ .base_color = { c[0], c[1], c[2] }, .metallic = 0.5, .roughness = rough },
                      d, s);
        CHECK_NEAR(s[1] / peak, 0.5 * 0.04 + 0.5 * c[1], 1e-12);
    }
    /* grazing: v and l mirrored about N, so H = N and V.H = cos(theta) -> 0 */
    double prev = 0;
    for (int i = 0; i < 5; i++) {
        double t = M_PI / 2 - pow(10, -i - 1);      /* 0.1 .. 1e-5 rad from the horizon */
        double v[3], l[3], d[3], s[3];
        dir(t, 0, v);
        dir(t, M_PI, l);
        double a = 0.25;
        double lobe_df = elm_brdf_ggx_d(1, a) * elm_brdf_smith_vis(cos(t), cos(t), a);
        elm_brdf_gltf(N, v, l, &(elm_brdf_material){ .base_color = { c[0], c[1], c[2] }, .roughness = 0.5 }, d, s);
        double F = s[0] / lobe_df;
        CHECK_NEAR(F, 0.04 + 0.96 * pow(1 - cos(t), 5), 1e-9);
        CHECK(F > prev);
        prev = F;
        CHECK_NEAR(d[0] / (c[0] / M_PI), 1 - F, 1e-9);
        elm_brdf_gltf(N, v, l,
                      &(elm_brdf_material){ .base_color = { c[0], c[1], c[2] }, .metallic = 1.0, .roughness = 0.5 },
                      d, s);
        CHECK_NEAR(s[2] / lobe_df, c[2] + (1 - c[2]) * pow(1 - cos(t), 5), 1e-9);
    }
    CHECK_MSG(prev > 0.9995, "F at 1e-5 rad from grazing = %g", prev);
    /* below the horizon: nothing */
    {
        double v[3], l[3], d[3], s[3];
        dir(0.3, 0, v);
        dir(1.7, 1, l);
        CHECK(elm_brdf_gltf(N, v, l,
                            &(elm_brdf_material){ .base_color = { c[0], c[1], c[2] }, .metallic = 0.3,
                                                  .roughness = 0.5 },
                            d, s) == 0 && d[0] == 0 && s[0] == 0);
    }
}

static void test_normalised_d(void)
{
    /* int D(h) cos(theta_h) dw_h = 1, quadrature in theta_h, fine near 0 */
    const double rough[] = { 0.1, 0.3, 0.6, 1.0 };
    for (int r = 0; r < 4; r++) {
        double a = rough[r] * rough[r], sum = 0;
        int n = 200000;
        for (int i = 0; i < n; i++) {
            /* theta = (pi/2) x^3 puts the points where the lobe is */
            double x = (i + 0.5) / n, t = M_PI / 2 * x * x * x, dt = M_PI / 2 * 3 * x * x / n;
            sum += elm_brdf_ggx_d(cos(t), a) * cos(t) * sin(t) * 2 * M_PI * dt;
        }
        CHECK_NEAR(sum, 1.0, 2e-4);
    }
}

static void test_furnace(void)
{
    /* alpha = 1: the closed form, and both quadratures on it */
    const double tv[] = { 0.0, 0.5, 1.0, 1.3 };
    for (int i = 0; i < 4; i++) {
        double mu = cos(tv[i]);
        double exact = 1 - mu * log((1 + mu) / mu);
        double es = albedo_sphere(tv[i], 1.0, 800, 400), eh = albedo_half(tv[i], 1.0, 800, 400);
        CHECK_NEAR(es, exact, 2e-3);
        CHECK_NEAR(eh, exact, 2e-3);
    }
    CHECK_NEAR(1 - log(2.0), 0.3069, 1e-4);     /* 69% lost at normal incidence */
    /* every roughness, every angle: E <= 1; smooth: E ~ 1 */
    const double rough[] = { 0.05, 0.1, 0.2, 0.4, 0.6, 0.8, 1.0 };
    for (int r = 0; r < 7; r++)
        for (int t = 0; t < 6; t++) {
            double th = t * 0.25;       /* 0 .. 1.25 rad (72 deg) */
            double eh = albedo_half(th, rough[r], 1000, 256);
            CHECK_MSG(eh <= 1.0 + 1e-3, "roughness %g, theta_v %g: E = %.5f > 1", rough[r], th, eh);
            if (rough[r] >= 0.4) {      /* the sphere quadrature resolves the lobe */
                double es = albedo_sphere(th, rough[r], 1000, 512);
                CHECK_MSG(fabs(es - eh) < 5e-3, "roughness %g, theta_v %g: %.5f vs %.5f", rough[r], th, es, eh);
            }
            if (rough[r] <= 0.1)
                CHECK_MSG(eh > 0.99, "roughness %g, theta_v %g: E = %.5f, expected ~1", rough[r], th, eh);
            if (rough[r] == 1.0 && t == 0)
                CHECK_NEAR(eh, 1 - log(2.0), 2e-3);
        }
    /* E falls with roughness at normal incidence (more energy lost) */
    double prev = 2;
    for (int r = 0; r < 7; r++) {
        double eh = albedo_half(0.0, rough[r], 1000, 64);
        CHECK_MSG(eh < prev + 1e-6, "roughness %g: E = %.5f not below %.5f", rough[r], eh, prev);
        prev = eh;
    }
    /* the whole white dielectric (diffuse + specular) conserves energy too */
    for (int r = 2; r < 7; r++) {
        double v[3], l[3], d[3], s[3], sum = 0;
        dir(0.6, 0, v);
        int nt = 600, np = 300;
        for (int i = 0; i < nt; i++)
            for (int j = 0; j < np; j++) {
                double mu = (i + 0.5) / nt;
                dir(acos(mu), 2 * M_PI * (j + 0.5) / np, l);
                elm_brdf_gltf(N, v, l, &(elm_brdf_material){ .base_color = { 1, 1, 1 }, .roughness = rough[r] }, d, s);
                sum += (d[0] + s[0]) * mu;
            }
        sum *= 2 * M_PI / ((double)nt * np);
        CHECK_MSG(sum <= 1.0 && sum > 0.9, "roughness %g: white dielectric albedo %.5f", rough[r], sum);
    }
}

static void test_reciprocity(void)
{
    const double c[3] = { 0.8, 0.3, 0.6 };
    for (int i = 0; i < 50; i++) {
        double v[3] = { sin(i * 1.3), cos(i * 0.7), 0.2 + fabs(sin(i * 2.1)) };
        double l[3] = { cos(i * 1.9), sin(i * 0.4), 0.1 + fabs(cos(i * 0.9)) };
        unit(v);
        unit(l);
        double d1[3], s1[3], d2[3], s2[3];
        double rough = 0.05 + 0.9 * (i % 10) / 9.0, metal = (i % 3) / 2.0;
        const elm_brdf_material m = { .base_color = { c[0], c[1], c[2] }, .metallic = metal, .roughness = rough };
        elm_brdf_gltf(N, v, l, &m, d1, s1);
        elm_brdf_gltf(N, l, v, &m, d2, s2);
        for (int k = 0; k < 3; k++) {
            CHECK_NEAR(s1[k], s2[k], 1e-12 * (1 + s1[k]));
            CHECK_NEAR(d1[k], d2[k], 1e-12);
            CHECK(d1[k] >= 0 && s1[k] >= 0 && isfinite(s1[k]));
        }
    }
    /* roughness 0 stays finite (alpha clamped to ELM_BRDF_MIN_ALPHA) */
    double d[3], s[3];
    elm_brdf_gltf(N, N, N, &(elm_brdf_material){ .base_color = { c[0], c[1], c[2] } }, d, s);
    CHECK(isfinite(s[0]) && s[0] > 0);
    CHECK_NEAR(s[0], 0.04 * 0.25 / (M_PI * ELM_BRDF_MIN_ALPHA * ELM_BRDF_MIN_ALPHA), 1e-6 * s[0]);
}

int main(void)
{
    test_fresnel();
    test_normalised_d();
    test_furnace();
    test_reciprocity();
    return check_summary("test_brdf");
}
