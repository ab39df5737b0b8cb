/* gl.c - the GL entry point table, filled through the current back end's
 * GetProcAddress (context.c), and the texture bindings both passes share
 * (gpu.h). */
#include "context.h"
#include "gl.h"
#include "gpu.h"

elm_gl_table elm_gl;

void elm_gl_load(void)
{
#define ELM_GL_LOAD(ret, name, params) \
    *(void **)(&elm_gl.name) = elm_glctx_proc("gl" #name);
    ELM_GL_FUNCS(ELM_GL_LOAD)
#undef ELM_GL_LOAD
}

void elm_gl_bind_pbr_textures(const elm_material *mat, const GLuint *textures, const elm_gl_pbr_slots *slots,
                              unsigned on, int first_unit)
{
    const elm_texture_ref *refs[3] = { &mat->metallic_roughness_texture, &mat->normal_texture,
                                       &mat->occlusion_texture };
    for (int k = 0; k < 3; k++) {
        if (!(on & (1u << k)))
            continue;
        float m[9];
        elm_uv_matrix(refs[k]->transform, m);
        elm_gl.UniformMatrix3fv(slots->uvxf[k], 1, GL_FALSE, m);
        elm_gl.Uniform1i(slots->texcoord[k], (GLint)refs[k]->texcoord);
        elm_gl.ActiveTexture(GL_TEXTURE0 + (GLenum)(first_unit + k));
        elm_gl.BindTexture(GL_TEXTURE_2D, textures[refs[k]->texture]);
        elm_gl.Uniform1i(slots->tex[k], first_unit + k);
    }
    elm_gl.ActiveTexture(GL_TEXTURE0);
}
