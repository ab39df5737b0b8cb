/* gpu.h - what both GL passes (bake.c: the light's view, apply.c: the
 * camera's) share: the scene uploaded to GL, shader programs, culling and
 * the normal matrix. Private to core/. */
#ifndef ELM_GPU_H
#define ELM_GPU_H

#include "gl.h"
#include "internal.h"

typedef struct elm_gpu_prim {
    GLuint vao, vbo[5], ebo;    /* attributes 0..4: position, normal, uv0, uv1, colour */
    uint32_t index_count;       /* 0: nothing to draw (no VAO) */
    GLuint tangent_vbo;         /* attribute 5 (elm_gpu_scene_upload_extras), or 0 */
} elm_gpu_prim;

/* Which textures a pass samples; ELM_GPU_LEVEL0: it samples them at
 * level 0 only (textureLod 0), so no mip chain is built. */
enum { ELM_GPU_BASE_COLOR = 1, ELM_GPU_EMISSIVE = 2, ELM_GPU_LEVEL0 = 4 };

/* A scene's geometry and textures in the current GL context. Counts are
 * copied, so release never reads the (possibly freed) scene. */
typedef struct elm_gpu_scene {
    const elm_scene *scene;     /* identity of what was uploaded */
    uint32_t mesh_count, texture_count;
    uint32_t *prim_counts;      /* per mesh */
    elm_gpu_prim **prims;       /* per mesh, per primitive */
    GLuint *textures;           /* per scene texture; 0 = not uploaded */
    /* elm_gpu_scene_upload_extras: the metallicRoughness, normal and
     * occlusion textures (linear RGBA8) per scene texture, or NULL */
    GLuint *linear_textures;
    int level0;                 /* uploaded with ELM_GPU_LEVEL0 (extras too) */
} elm_gpu_scene;

/* Uploads every primitive and the textures `uses` (ELM_GPU_*) needs, as
 * sRGB with mipmaps (built on the CPU) when the sampler asks for them
 * and the pass samples more than level 0. g must be zeroed or
 * released. On failure everything is released again. */
elm_status elm_gpu_scene_upload(elm_gpu_scene *g, const elm_scene *s, int uses, const elm_log *log);
void elm_gpu_scene_release(elm_gpu_scene *g);
/* What only camera-aware bakes sample, added to an uploaded scene once:
 * TANGENTs (attribute 5) and the metallicRoughness, normal and occlusion
 * textures, linear (they are not colours). No-op when already there. */
elm_status elm_gpu_scene_upload_extras(elm_gpu_scene *g, const elm_scene *s, const elm_log *log);

/* One mip level (dw x dh, RGBA8) from the level above (sw x sh), as GL's
 * glGenerateMipmap makes it: a bilinear blit with texel centres matched
 * (the 2x2 box for even sizes), in linear space when srgb (RGB only). */
void elm_gpu_mip_down(const uint8_t *src, int sw, int sh, uint8_t *dst, int dw, int dh, int srgb);

/* Compiles and links "#version 450 core" + defines + each source. Returns
 * 0 after logging the compiler's message (`what` names the pass). */
GLuint elm_gl_program(const elm_log *log, const char *what, const char *defines, const char *vs,
                      const char *fs);

/* Conservative culling: is the local box entirely outside one plane of
 * mvp's clip volume (zero-to-one clip depth)? */
int elm_box_outside(const double mvp[16], const float bmin[3], const float bmax[3]);

/* Inverse transpose of m's upper 3x3, column major for GL (a singular m
 * gives the cofactors: only directions matter). Returns the sign of the
 * determinant (-1 for mirroring transforms: the winding flips). */
int elm_normal_matrix(const double m[16], float out[9]);

/* KHR_texture_transform's 2x3 (elm_texture_ref.transform) as a GL mat3. */
void elm_uv_matrix(const float t[6], float out[9]);

void elm_to_float(const double *d, float *f, int n);

/* A program's uniforms for the metallicRoughness, normal and occlusion
 * textures (k = 0, 1, 2 in each array). */
typedef struct elm_gl_pbr_slots {
    GLint tex[3], uvxf[3], texcoord[3];
} elm_gl_pbr_slots;
/* Binds texture k of mat (from textures: elm_gpu_scene.linear_textures)
 * to unit first_unit + k for each bit 1 << k set in on, with its UV
 * transform and texcoord set; unit 0 is active after (gl.c). */
void elm_gl_bind_pbr_textures(const elm_material *mat, const GLuint *textures, const elm_gl_pbr_slots *slots,
                              unsigned on, int first_unit);

#endif
