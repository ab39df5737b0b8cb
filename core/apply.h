/* apply.h - what the final pass's two shading paths share (apply.c: the
 * exact CPU path in double precision, shade.c: the GL fragment-shader
 * path in float). Private to core/. */
#ifndef ELM_APPLY_H
#define ELM_APPLY_H

#include "gpu.h"

/* One map as the lookups see it (prepare_map in apply.c fills it). */
typedef struct map_ref {
    const float *px;
    const float *inc;           /* the incident layer (3 floats a texel), or NULL */
    const float *spec;          /* the specular layer (paper-blinn-phong maps), or NULL */
    const float *refl;          /* the reflection layer (maps baked with an environment, with the
                                   incident layer), or NULL: added as sampled */
    int brdf;                   /* a glTF metallic-roughness map with the incident
                                   layer: the camera evaluates the BRDF itself */
    double light_pos[3];        /* world: the light (the view's origin) */
    double light_dir[3];        /* world, unit: towards the light (orthographic maps) */
    double ambient[3];          /* the bake's ambient factor (with inc) */
    double light_range;         /* the layer's range window, 0 = infinite */
    int cube, ortho;
    int w, h;                   /* single: map size; cube: face edge (w = h) */
    double view[16], proj[16], inv_proj[16];
    double nmat[9];             /* world-to-light normal matrix, row major */
    double farp, range, inv_range;
    double texel[2];            /* single: texel footprint per unit of clip w
                                   (x, y); cube: per unit of face depth */
    double bias_c, bias_s, bias_a;
    double quant;               /* depth step of an integer (PNG) map, else 0 */
    float empty;
    /* single maps whose inverse projection is affine in NDC x, y (every
     * perspective or orthographic matrix elm writes): the texel ray at
     * NDC (x, y) is o = oc0 + x oc1 + y oc2, direction d = dc0 + x dc1 + y dc2 */
    int affine;
    double oc[3][3], dc[3][3];
} map_ref;

typedef struct cfg {
    int nearest;
    int radius;
} cfg;

/* The GPU shading path (shade.c). The layers of a map, each one float
 * texture of the map's texel grid: adding a layer is one more entry here,
 * in map_layer (shade.c) and in the shader's tap(). */
enum { LAYER_MAIN = 0,          /* RGBA: light channel + shadow channel */
       LAYER_INCIDENT = 1,      /* RGB: elm_map.incident */
       MAP_LAYERS = 2 };

typedef struct shade_gpu shade_gpu;

/* The per-tile inputs of the shading passes. */
typedef struct shade_tile_in {
    const map_ref *refs;        /* map_count maps */
    const GLuint *tex;          /* their layers, MAP_LAYERS per map (elm_shade_gpu_upload) */
    uint32_t map_count;
    const elm_apply_desc *desc;
    cfg cf;
    double eye[3];
    int x0, y0, w, h;           /* the tile in GL (bottom-up) pixels */
    const GLuint *gbuf;         /* the G-buffer's 4 textures (see apply.c), 6 with pbr */
    int pbr;                    /* gbuf[4], gbuf[5]: the glTF material (map_ref.brdf) */
    int cam_ortho;              /* an orthographic camera: V = cam_back */
    double cam_back[3];
    float *out;                 /* desc's image, top row first */
    uint8_t *const *masks;      /* NULL or per map (each may be NULL) */
} shade_tile_in;

/* Why a map cannot be shaded on the GPU (NULL: it can): a projection the
 * shader has no affine form for, or a texture larger than GL allows. */
const char *elm_shade_gpu_unsupported(const map_ref *r, int max_texture);

elm_status elm_shade_gpu_create(const elm_log *log, shade_gpu **out);
void elm_shade_gpu_destroy(shade_gpu *s);
/* Uploads the layers of refs[i] as float textures into tex[i*MAP_LAYERS..]
 * (0 where a map has no such layer). ELM_ERR_GL when GL refuses (out of
 * texture memory): the caller may fall back to the exact path. */
elm_status elm_shade_gpu_upload(const map_ref *r, GLuint tex[MAP_LAYERS], const elm_log *log);
/* Shades one tile: base and emissive, then one additive pass per map;
 * writes the tile's pixels (and masks) into the image. covered: pixels
 * with geometry. *seconds_shade, *seconds_readback accumulate. */
elm_status elm_shade_gpu_tile(shade_gpu *s, const shade_tile_in *in, uint64_t *covered, double *seconds_shade,
                              double *seconds_readback, const elm_log *log);

#endif
