/* brdf.c - the glTF 2.0 metallic-roughness BRDF (specification, Appendix
 * B), written from the specification's formulas: GGX (Trowbridge-Reitz)
 * distribution, the height-correlated Smith visibility, Schlick's Fresnel,
 * the dielectric and metal mix. The reference renderer (ref.c) shades with
 * it; the GL shaders are to be held to it by tests. Double precision. */
#include <math.h>

#include "internal.h"

double elm_brdf_ggx_d(double n_dot_h, double alpha)
{
    double a2 = alpha * alpha;
    double t = n_dot_h * n_dot_h * (a2 - 1.0) + 1.0;
    return a2 / (M_PI * t * t);
}

double elm_brdf_smith_vis(double n_dot_l, double n_dot_v, double alpha)
{
    double a2 = alpha * alpha;
    double gv = n_dot_l * sqrt(n_dot_v * n_dot_v * (1.0 - a2) + a2);
    double gl = n_dot_v * sqrt(n_dot_l * n_dot_l * (1.0 - a2) + a2);
    double s = gv + gl;
    return s > 0.0 ? 0.5 / s : 0.0;
}

int elm_brdf_gltf(const double n[3], const double v[3], const double l[3], const elm_brdf_material *mat,
                  double out_diffuse[3], double out_specular[3])
{
    const double *base_color = mat->base_color;
    double metallic = mat->metallic, roughness = mat->roughness;
    for (int k = 0; k < 3; k++)
        out_diffuse[k] = out_specular[k] = 0.0;
    double nl = elm_dot3(n, l);
    if (!(nl > 0.0))
        return 0;
    double nv = elm_dot3(n, v);
    nv = nv > 0.0 ? (nv < 1.0 ? nv : 1.0) : 0.0;
    nl = nl < 1.0 ? nl : 1.0;
    double h[3] = { l[0] + v[0], l[1] + v[1], l[2] + v[2] };
    double hl = sqrt(elm_dot3(h, h));
    if (!(hl > 0.0) || !isfinite(hl))
        return 0;               /* v = -l: no half vector, no specular */
    for (int k = 0; k < 3; k++)
        h[k] /= hl;
    double nh = elm_dot3(n, h), vh = fabs(elm_dot3(v, h));
    nh = nh > 0.0 ? (nh < 1.0 ? nh : 1.0) : 0.0;
    vh = vh < 1.0 ? vh : 1.0;
    metallic = metallic > 0.0 ? (metallic < 1.0 ? metallic : 1.0) : 0.0;
    roughness = roughness > 0.0 ? (roughness < 1.0 ? roughness : 1.0) : 0.0;
    double alpha = roughness * roughness;
    if (!(alpha >= ELM_BRDF_MIN_ALPHA))
        alpha = ELM_BRDF_MIN_ALPHA;
    double spec = elm_brdf_smith_vis(nl, nv, alpha) * elm_brdf_ggx_d(nh, alpha);
    double w = 1.0 - vh, w5 = w * w * w * w * w;
    double f_diel = 0.04 + 0.96 * w5;   /* Schlick, F0 = 0.04 (ior 1.5) */
    for (int k = 0; k < 3; k++) {
        double c = base_color[k];
        /* dielectric = (1 - F) * c / pi + F * spec; metal = spec * (c + (1 - c) w^5) */
        out_diffuse[k] = (1.0 - metallic) * (1.0 - f_diel) * c / M_PI;
        out_specular[k] = (1.0 - metallic) * f_diel * spec + metallic * spec * (c + (1.0 - c) * w5);
    }
    return 1;
}
