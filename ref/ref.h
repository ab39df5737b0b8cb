/*
 * ref.h - libelmref: the independent ground truth of elm, and the error
 * metrics that compare elm's final pass against it.
 *
 * The reference renderer computes the very quantity elm-apply produces -
 * direct lighting with hard shadows, in glTF photometric units (cd/m^2), at
 * the camera's pixel centres - by ray casting with Embree instead of
 * rasterising light maps. Its shading and visibility code shares nothing
 * with the GL passes of libelm: only the scene model (elm.h), the matrix
 * helpers and elm_camera_matrices for the camera.
 *
 * Per pixel (row 0 = the top of the image, ray through the pixel centre):
 *   primary ray: from the eye (perspective) or the image plane (ortho),
 *     between the projection's near and far planes; nearest hit that
 *     survives the glTF material rules:
 *       - a triangle that is not doubleSided exists only for rays that
 *         meet its front face (counter-clockwise, or clockwise under a
 *         mirroring world matrix, as glTF says);
 *       - alphaMode MASK: a hit where baseColorFactor.a * texture.a *
 *         COLOR_0.a < alphaCutoff is a hole; BLEND is treated as MASK at
 *         0.5 (elm's rule: hard shadows have no partial coverage).
 *   receiver: position from the barycentrics on the triangle Embree holds;
 *     geometric normal facing the side the ray came from; shading normal
 *     = interpolated NORMAL under the instance's normal matrix (reversed
 *     with the geometric one on the back of a doubleSided triangle);
 *     albedo = baseColorFactor * sRGB-decoded baseColorTexture * COLOR_0,
 *     texture sampled bilinearly (nearest when magFilter is NEAREST) at
 *     level 0 with the sampler's wrap modes and KHR_texture_transform.
 *   per light:
 *     coverage: the point receives light geometrically, i.e. it is inside
 *       a spot's outer cone and nearer than the light's range (directional
 *       lights cover everything); otherwise the mask is ELM_MASK_UNCOVERED
 *       and the light adds nothing;
 *     facing: a receiver whose geometric normal faces away from the light
 *       is shadowed (by its own surface);
 *     shadow ray: one ray towards the light (see ELM_REF_* below for the
 *       offsets), under the same material rules seen from the light (a
 *       one-sided triangle blocks light only when its front faces the
 *       light, as the light's rasteriser in elm-bake culls it);
 *     radiance of a lit receiver:
 *       albedo / pi * color * intensity * max(0, Ns.L) * window * spot,
 *       window = max(min(1 - (d/range)^4, 1), 0) / d^2 (1/d^2 without a
 *       range; 1 for directional, intensity in lux), spot = the glTF
 *       falloff clamp((cos - cos_outer) / max(1e-3, cos_inner -
 *       cos_outer), 0, 1)^2 (written out again here, not taken from
 *       core/light.c, so that the unit test holds one against the other).
 *   plus the emissive term (emissiveFactor * sRGB emissiveTexture) and the
 *   optional base term (ambient * albedo, or albedo), as elm-apply.
 * Background pixels are 0 in all four channels; A = 1 on geometry.
 *
 * Precision: the geometry is given to Embree in single precision relative
 * to the centre of the scene's bounds (computed in double), so a scene far
 * from the origin is as exact as one at the origin; positions and
 * directions are otherwise double.
 */
#ifndef ELM_REF_H
#define ELM_REF_H

#include "../core/elm.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Shadow-ray offsets, relative to the scene's radius R (the largest
 * distance of a vertex from the centre of the bounds): the origin moves
 * ELM_REF_NORMAL_OFFSET * R along the geometric normal, towards the light,
 * and the ray ignores the receiver's own triangle. For a 10 m room that is
 * 0.1 mm, about 100 float ulps of the coordinates: far above Embree's own
 * error, far below a pixel. The ray stops ELM_REF_LIGHT_GAP * d short of a
 * point or spot light at distance d. */
#define ELM_REF_NORMAL_OFFSET 1e-5
#define ELM_REF_LIGHT_GAP 1e-6

/* "Embree 3.13.5": the ray-tracing library and version, for -V. */
const char *elm_ref_backend(void);

typedef struct elm_ref_desc {
    int threads;            /* BVH build and render threads; 0 = elm_default_threads() */
    elm_log log;
} elm_ref_desc;

/* The scene's acceleration structure. Holds pointers into the scene: keep
 * the scene alive (and unchanged) until elm_ref_destroy. */
typedef struct elm_ref elm_ref;

/* Builds the BVH. ELM_ERR_INVALID_SCENE (message to the log) when a vertex
 * is not finite; ELM_ERR_OUT_OF_MEMORY; ELM_ERR_UNSUPPORTED when Embree
 * cannot start. out_build_seconds may be NULL. */
elm_status elm_ref_create(const elm_scene *scene, const elm_ref_desc *desc, elm_ref **out_ref,
                          double *out_build_seconds);
void elm_ref_destroy(elm_ref *ref);

/* The shading model of elm_ref_render. */
typedef enum elm_ref_brdf {
    ELM_REF_BRDF_LAMBERT = 0,   /* default: albedo / pi, the shading normal (above) */
    /* The glTF 2.0 metallic-roughness material (elm_brdf_gltf, core/brdf.c:
     * Appendix B, height-correlated Smith), for the camera's eye:
     *   V = the unit direction from the hit back along the primary ray;
     *   metallic = factor * B, roughness = factor * G of the
     *     metallicRoughnessTexture (linear, bilinear like the base colour);
     *   N = the shading normal, or with a normalTexture
     *     normalize(T x + B y + N z), (x, y, z) = (2 rgb - 1) * (scale,
     *     scale, 1) (linear texel), T = the interpolated TANGENT under the
     *     instance's matrix made orthogonal to N, B = cross(N, T) w; on
     *     the back of a doubleSided triangle T, B and N are all reversed;
     *   radiance per lit light: (diffuse + specular) * color * intensity *
     *     window * spot * max(0, N.L);
     *   occlusionTexture (R, linear) scales the ambient base term only:
     *     ambient * albedo * (1 + strength (R - 1)).
     * Shadows and masks are those of the Lambert model (the geometric
     * normal decides facing). */
    ELM_REF_BRDF_GLTF = 1
} elm_ref_brdf;

typedef struct elm_ref_render_desc {
    uint32_t width, height;     /* 1..ELM_APPLY_MAX_SIZE */
    double view[16];            /* world-to-camera */
    double proj[16];            /* OpenGL projection, as elm_apply_desc */
    const elm_light *const *lights;
    uint32_t light_count;
    elm_apply_base base;
    float ambient[3];           /* ELM_BASE_AMBIENT */
    int threads;                /* 0: the desc of elm_ref_create */
    elm_ref_brdf brdf;          /* 0: Lambert */
    /* ELM_REF_BRDF_GLTF only: the environment reflected as the maps carry it
     * (elm_map.reflection), or NULL. Added once per light for which the
     * point is lit (mask ELM_MASK_LIT): as in the maps, a reflection is only
     * where the light sees the surface, and each map carries it. */
    const elm_environment *environment;
} elm_ref_render_desc;

typedef struct elm_ref_stats {
    double render;              /* seconds */
    uint64_t primary_rays, shadow_rays, covered_pixels;
} elm_ref_stats;

/* Optional per-pixel surface data of a render (each array may be NULL):
 * world position (3 doubles), geometric normal facing the camera (3
 * floats), camera depth along the view axis; 0 / NaN-free zeros on
 * background pixels, where hit is 0. */
typedef struct elm_ref_surface {
    double *position;           /* width*height*3 */
    float *normal;              /* width*height*3 */
    uint8_t *hit;               /* width*height: 1 geometry, 0 background */
    /* width*height*3 floats each: the light terms split as the maps carry
     * them (sums over the lights; ELM_REF_BRDF_LAMBERT: all diffuse); the
     * image's RGB = diffuse + specular + emissive + base. */
    float *diffuse, *specular;
} elm_ref_surface;

/* Renders one camera image. out_pixels: width*height*4 floats, RGBA, top
 * row first, linear cd/m^2, A = 1 on geometry. out_masks: NULL or
 * light_count pointers (each may be NULL) to width*height bytes: 255 lit,
 * 0 shadowed (or facing away), 128 not covered or background. surface may
 * be NULL. cancel: checked between rows. */
elm_status elm_ref_render(elm_ref *ref, const elm_ref_render_desc *desc, volatile int *cancel,
                          elm_ref_stats *stats, float *out_pixels, uint8_t *const *out_masks,
                          const elm_ref_surface *surface);

/* The reference's masks at chosen pixels only: for each pixels[q] (an
 * index row * width + column, top row first) writes to out_masks[l][q]
 * (light_count pointers, each NULL or to count bytes) exactly the byte
 * elm_ref_render writes to out_masks[l] at that pixel for the same desc:
 * the same primary ray, material rules, coverage, facing and shadow ray,
 * by the same code (elm-apply --edges exact). An index outside the image
 * gets ELM_MASK_UNCOVERED. stats: primary_rays = count, shadow_rays,
 * covered_pixels (primary hits). cancel: checked between chunks. */
elm_status elm_ref_masks_at(elm_ref *ref, const elm_ref_render_desc *desc, const uint32_t *pixels,
                            size_t count, volatile int *cancel, elm_ref_stats *stats,
                            uint8_t *const *out_masks);

/* The texture lookup of the reference, exposed for its unit test: RGBA of
 * texture ref tr at uv (before the transform), RGB sRGB-decoded, A linear.
 * Writes (1,1,1,1) when tr has no texture. */
void elm_ref_sample_texture(const elm_scene *scene, const elm_texture_ref *tr, const float uv[2],
                            float out_rgba[4]);

/* The light model of the reference (for one light, no shadow): the
 * irradiance factor color * intensity * window * spot at world point p
 * towards the light, and the unit direction to the light. Returns 0 when
 * the light does not cover p (outside the cone or the range). */
int elm_ref_light_at(const elm_light *light, const double p[3], double out_rgb[3], double out_dir[3],
                     double *out_distance);

/* The reference's projected-texture lookup (elm.h, elm_cookie_type): the
 * linear RGB factor, cookie_scale included, that light's texture puts on
 * its colour at world point p; (1, 1, 1) when the light has none. */
void elm_ref_cookie(const elm_scene *scene, const elm_light *light, const double p[3], double out_rgb[3]);

/* The reference's environment lookup, from elm.h's definition
 * (elm_environment): direction dir (world, any length) at level lod, GL's
 * face selection and (sc, tc) table, bilinear in a face with clamped
 * edges, linear between levels. */
void elm_ref_environment(const elm_environment *env, const double dir[3], double lod, double out_rgb[3]);
/* The reflection term of elm_map.reflection at a point: normal n and view
 * v (unit, v towards the camera), the material (base colour, metallic,
 * roughness), occlusion. */
void elm_ref_reflection(const elm_environment *env, const double n[3], const double v[3], const elm_brdf_material *mat,
                        double occlusion, double out_rgb[3]);

/* -------------------------------------------------------------- metrics */
/* Comparison of an elm-apply result (image + one mask per light) with the
 * reference's for the same camera and lights.
 *
 * Per light, over "receivers": pixels where both images show geometry and
 * both masks cover the pixel (neither is 128). An elm mask value v counts
 * as lit when v > 128 (PCF: more than half the taps pass).
 *   false_lit:    reference shadowed, elm lit (light leaks, peter-panning)
 *   false_shadow: reference lit, elm shadowed (acne, shadows too large)
 * "outside the band": excluding reference pixels within 1 pixel (8
 * neighbours) of a reference pixel in another state (lit / shadowed /
 * uncovered or background): shadow edges, terminators and silhouettes.
 *   acne: false_shadow pixels with no reference-shadowed pixel within
 *     ELM_ACNE_RADIUS pixels: self-shadowing of surfaces that face the
 *     light (a reference-lit receiver always faces it), away from any
 *     real shadow.
 *   peter-panning: for false_lit pixels outside the band, their distance
 *     (pixels, 8-connected chamfer) to the nearest reference-lit
 *     receiver: how deep elm's light reaches into the true shadow; the
 *     99th percentile, also in light-map texels when texel_per_pixel is
 *     given.
 * Radiance (luminance Y = 0.2126 R + 0.7152 G + 0.0722 B of the whole
 * image, all lights): over "lit pixels": both show geometry and the
 * reference Y >= 1% of the mean reference Y over pixels where it is
 * positive; rel_rmse = sqrt(sum (Y_elm - Y_ref)^2 / sum Y_ref^2), rel_p99 =
 * the 99th percentile of |Y_elm - Y_ref| / Y_ref; both also outside the
 * band (pixels outside the band of every light). */
#define ELM_ACNE_RADIUS 3

typedef struct elm_compare_desc {
    uint32_t width, height;
    const float *ref_pixels, *elm_pixels;       /* RGBA, as elm_ref_render */
    const uint8_t *const *ref_masks, *const *elm_masks;   /* mask_count each */
    uint32_t mask_count;
    const float *texel_per_pixel;   /* optional, per pixel per mask:
                                       mask_count * width*height, light-map
                                       texels per camera pixel */
} elm_compare_desc;

typedef struct elm_mask_metrics {
    uint64_t receivers, receivers_out;          /* all; outside the band */
    uint64_t false_lit, false_shadow;           /* all receivers */
    uint64_t false_lit_out, false_shadow_out;   /* outside the band */
    uint64_t acne;
    uint64_t coverage_lost;     /* reference covered, elm uncovered (geometry in both) */
    uint64_t geometry_mismatch; /* geometry in one image only */
    double mismatch_pct, mismatch_out_pct;      /* (fl + fs) / receivers * 100 */
    double false_lit_pct, false_shadow_pct, false_lit_out_pct, false_shadow_out_pct, acne_pct;
    double peter_pan_px, peter_pan_texels;      /* 99th percentile, 0 if none */
} elm_mask_metrics;

typedef struct elm_radiance_metrics {
    uint64_t lit_pixels, lit_pixels_out;
    double rel_rmse, rel_p99, rel_rmse_out, rel_p99_out;
    int has_nan;                /* a NaN or Inf in either image */
} elm_radiance_metrics;

/* out_masks: mask_count entries (may be NULL). Returns
 * ELM_ERR_INVALID_ARGUMENT for a bad desc, ELM_ERR_OUT_OF_MEMORY. */
elm_status elm_compare(const elm_compare_desc *desc, elm_mask_metrics *out_masks,
                       elm_radiance_metrics *out_radiance);

#ifdef __cplusplus
}
#endif
#endif
