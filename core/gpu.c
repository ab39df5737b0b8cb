/* gpu.c - the GL side both passes share (see gpu.h). */
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gpu.h"

static GLint gl_wrap(elm_wrap w)
{
    return w == ELM_WRAP_CLAMP ? GL_CLAMP_TO_EDGE : w == ELM_WRAP_MIRROR ? GL_MIRRORED_REPEAT : GL_REPEAT;
}

static GLint gl_filter(elm_filter f, int min)
{
    switch (f) {
    case ELM_FILTER_NEAREST: return GL_NEAREST;
    case ELM_FILTER_LINEAR: return GL_LINEAR;
    case ELM_FILTER_NEAREST_MIPMAP_NEAREST: return GL_NEAREST_MIPMAP_NEAREST;
    case ELM_FILTER_LINEAR_MIPMAP_NEAREST: return GL_LINEAR_MIPMAP_NEAREST;
    case ELM_FILTER_NEAREST_MIPMAP_LINEAR: return GL_NEAREST_MIPMAP_LINEAR;
    case ELM_FILTER_LINEAR_MIPMAP_LINEAR: return GL_LINEAR_MIPMAP_LINEAR;
    default: return min ? GL_LINEAR_MIPMAP_LINEAR : GL_LINEAR;
    }
}

static int texture_used(const elm_scene *s, uint32_t t, int uses)
{
    for (uint32_t i = 0; i < s->material_count; i++)
        if (((uses & ELM_GPU_BASE_COLOR) && s->materials[i].base_color_texture.texture == (int32_t)t) ||
            ((uses & ELM_GPU_EMISSIVE) && s->materials[i].emissive_texture.texture == (int32_t)t))
            return 1;
    return 0;
}

void elm_gpu_scene_release(elm_gpu_scene *g)
{
    if (g->prims) {
        for (uint32_t m = 0; m < g->mesh_count; m++) {
            if (!g->prims[m])
                continue;
            for (uint32_t p = 0; p < g->prim_counts[m]; p++) {
                elm_gpu_prim *gp = &g->prims[m][p];
                if (!gp->vao)
                    continue;
                elm_gl.DeleteVertexArrays(1, &gp->vao);
                if (gp->tangent_vbo)
                    elm_gl.DeleteBuffers(1, &gp->tangent_vbo);
                elm_gl.DeleteBuffers(5, gp->vbo);
                elm_gl.DeleteBuffers(1, &gp->ebo);
            }
            free(g->prims[m]);
        }
    }
    free(g->prims);
    free(g->prim_counts);
    if (g->textures)
        elm_gl.DeleteTextures((GLsizei)g->texture_count, g->textures);
    free(g->textures);
    if (g->linear_textures)
        elm_gl.DeleteTextures((GLsizei)g->texture_count, g->linear_textures);
    free(g->linear_textures);
    memset(g, 0, sizeof *g);
}

/* sRGB code -> linear value, and the linear thresholds between codes:
 * code k+1 begins where the encoded value reaches k + 0.5, so a linear
 * value v encodes to the number of thresholds at or below it (rounding
 * to nearest in the encoded domain, as GL's sRGB writes do). */
static float srgb_lut[256], srgb_edge[255];

static double srgb_decode(double c)
{
    return c <= 0.04045 ? c / 12.92 : pow((c + 0.055) / 1.055, 2.4);
}

static void srgb_tables_once(void)
{
    for (int k = 0; k < 255; k++)
        srgb_edge[k] = (float)srgb_decode((k + 0.5) / 255.0);
    for (int k = 0; k < 256; k++)
        srgb_lut[k] = (float)srgb_decode(k / 255.0);
}

static void srgb_tables(void)
{
    static pthread_once_t once = PTHREAD_ONCE_INIT;
    pthread_once(&once, srgb_tables_once);
}

static uint8_t srgb_encode8(float v)
{
    /* srgb_tables() has run (elm_gpu_mip_down runs it) */
    int lo = 0, hi = 255;  /* the answer: number of edges <= v */
    while (lo < hi) {
        int mid = (lo + hi) / 2;
        if (srgb_edge[mid] <= v)
            lo = mid + 1;
        else
            hi = mid;
    }
    return (uint8_t)lo;
}

/* One mip level from the one above, as GL's generated mipmaps are made
 * (a bilinear blit of level n-1 onto level n, texel centres matched, in
 * linear space for sRGB colour): for even sizes exactly the 2x2 box. On
 * the CPU, because llvmpipe's glGenerateMipmap first compiles a blit
 * shader (about 0.08 s of LLVM, the whole upload of a small textured
 * scene). */
/* The two source texels (clamped to the edge) and the weight of the
 * second that a bilinear tap at destination texel d samples, the
 * centres of n destination texels spread over m source ones. */
static void mip_tap(int d, int n, int m, int *i0, int *i1, float *f)
{
    float s = ((float)d + 0.5f) * (float)m / (float)n - 0.5f;
    int a = (int)floorf(s);
    *f = s - (float)a;
    *i0 = a < 0 ? 0 : a > m - 1 ? m - 1 : a;
    *i1 = a + 1 < 0 ? 0 : a + 1 > m - 1 ? m - 1 : a + 1;
}

void elm_gpu_mip_down(const uint8_t *src, int sw, int sh, uint8_t *dst, int dw, int dh, int srgb)
{
    if (srgb)
        srgb_tables();
    for (int y = 0; y < dh; y++) {
        int y0, y1, x0, x1;
        float fy, fx;
        mip_tap(y, dh, sh, &y0, &y1, &fy);
        const uint8_t *r0 = src + (size_t)y0 * (size_t)sw * 4, *r1 = src + (size_t)y1 * (size_t)sw * 4;
        uint8_t *o = dst + (size_t)y * (size_t)dw * 4;
        for (int x = 0; x < dw; x++) {
            mip_tap(x, dw, sw, &x0, &x1, &fx);
            const float w00 = (1 - fx) * (1 - fy), w10 = fx * (1 - fy), w01 = (1 - fx) * fy, w11 = fx * fy;
            const uint8_t *a = r0 + x0 * 4, *b = r0 + x1 * 4, *c = r1 + x0 * 4, *d = r1 + x1 * 4;
            for (int k = 0; k < 4; k++) {
                if (srgb && k < 3) {
                    float v = w00 * srgb_lut[a[k]] + w10 * srgb_lut[b[k]] + w01 * srgb_lut[c[k]] + w11 * srgb_lut[d[k]];
                    o[x * 4 + k] = srgb_encode8(v);
                } else {
                    float v = w00 * a[k] + w10 * b[k] + w01 * c[k] + w11 * d[k];
                    o[x * 4 + k] = (uint8_t)(v + 0.5f);
                }
            }
        }
    }
}

/* Levels 1.. of an RGBA8 image, uploaded to the bound texture. Returns 0
 * when memory ran out (the caller falls back to glGenerateMipmap). */
static int upload_mips(const uint8_t *pixels, int w, int h, int srgb)
{
    int dw0 = w > 1 ? w / 2 : 1, dh0 = h > 1 ? h / 2 : 1;
    uint8_t *a = malloc((size_t)dw0 * (size_t)dh0 * 4), *b = malloc((size_t)dw0 * (size_t)dh0 * 4);
    if (!a || !b) {
        free(a);
        free(b);
        return 0;
    }
    const uint8_t *src = pixels;
    int level = 0;
    while (w > 1 || h > 1) {
        int dw = w > 1 ? w / 2 : 1, dh = h > 1 ? h / 2 : 1;
        uint8_t *dst = src == a ? b : a;
        elm_gpu_mip_down(src, w, h, dst, dw, dh, srgb);
        elm_gl.TexImage2D(GL_TEXTURE_2D, ++level, srgb ? GL_SRGB8_ALPHA8 : GL_RGBA8, dw, dh, 0, GL_RGBA,
                          GL_UNSIGNED_BYTE, dst);
        src = dst;
        w = dw;
        h = dh;
    }
    elm_gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAX_LEVEL, level);
    free(a);
    free(b);
    return 1;
}

static void upload_texture(const elm_scene *s, uint32_t t, GLuint *out, GLint internal_format, int level0)
{
    const elm_texture *tx = &s->textures[t];
    const elm_image *im = &s->images[tx->image];
    elm_gl.GenTextures(1, out);
    elm_gl.BindTexture(GL_TEXTURE_2D, *out);
    /* Rows top first: glTF's uv (0,0) is the image's top-left, which is
     * where GL's t = 0 lands; no flip. Base colour and emissive are both
     * sRGB-encoded: GL decodes before filtering. */
    elm_gl.TexImage2D(GL_TEXTURE_2D, 0, internal_format, (GLsizei)im->width, (GLsizei)im->height, 0, GL_RGBA,
                      GL_UNSIGNED_BYTE, im->pixels);
    GLint minf = gl_filter(tx->min_filter, 1);
    if (minf != GL_NEAREST && minf != GL_LINEAR) {
        /* A pass that samples level 0 only (textureLod 0: GL then uses the
         * magnification filter whatever the min filter) needs no chain;
         * GL_TEXTURE_MAX_LEVEL 0 keeps the texture complete. */
        if (level0)
            elm_gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAX_LEVEL, 0);
        else if (!upload_mips(im->pixels, (int)im->width, (int)im->height, internal_format == GL_SRGB8_ALPHA8))
            elm_gl.GenerateMipmap(GL_TEXTURE_2D);
    }
    elm_gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, minf);
    elm_gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, gl_filter(tx->mag_filter, 0));
    elm_gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, gl_wrap(tx->wrap_s));
    elm_gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, gl_wrap(tx->wrap_t));
}

static void upload_primitive(const elm_primitive *pr, elm_gpu_prim *gp)
{
    gp->index_count = pr->index_count;
    if (!pr->index_count)
        return;
    elm_gl.GenVertexArrays(1, &gp->vao);
    elm_gl.BindVertexArray(gp->vao);
    elm_gl.GenBuffers(5, gp->vbo);
    const float *arrays[5] = { pr->positions, pr->normals, pr->texcoords[0], pr->texcoords[1], pr->colors };
    const int comps[5] = { 3, 3, 2, 2, 4 };
    for (int a = 0; a < 5; a++) {
        if (!arrays[a]) {
            elm_gl.DisableVertexAttribArray((GLuint)a);
            continue;
        }
        elm_gl.BindBuffer(GL_ARRAY_BUFFER, gp->vbo[a]);
        elm_gl.BufferData(GL_ARRAY_BUFFER, (GLsizeiptr)pr->vertex_count * comps[a] * (GLsizeiptr)sizeof(float),
                          arrays[a], GL_STATIC_DRAW);
        elm_gl.VertexAttribPointer((GLuint)a, comps[a], GL_FLOAT, GL_FALSE, 0, NULL);
        elm_gl.EnableVertexAttribArray((GLuint)a);
    }
    elm_gl.GenBuffers(1, &gp->ebo);
    elm_gl.BindBuffer(GL_ELEMENT_ARRAY_BUFFER, gp->ebo);
    elm_gl.BufferData(GL_ELEMENT_ARRAY_BUFFER, (GLsizeiptr)pr->index_count * (GLsizeiptr)sizeof(uint32_t),
                      pr->indices, GL_STATIC_DRAW);
    elm_gl.BindVertexArray(0);
}

elm_status elm_gpu_scene_upload(elm_gpu_scene *g, const elm_scene *s, int uses, const elm_log *log)
{
    memset(g, 0, sizeof *g);
    g->prims = calloc(s->mesh_count ? s->mesh_count : 1, sizeof *g->prims);
    g->prim_counts = calloc(s->mesh_count ? s->mesh_count : 1, sizeof *g->prim_counts);
    g->textures = calloc(s->texture_count ? s->texture_count : 1, sizeof *g->textures);
    if (!g->prims || !g->prim_counts || !g->textures) {
        elm_gpu_scene_release(g);
        return ELM_ERR_OUT_OF_MEMORY;
    }
    g->mesh_count = s->mesh_count;
    g->texture_count = s->texture_count;
    elm_gl.PixelStorei(GL_UNPACK_ALIGNMENT, 1);
    for (uint32_t t = 0; t < s->texture_count; t++) {
        if (!texture_used(s, t, uses))
            continue;
        /* Two glTF textures of one image with the same sampler settings
         * share one GL texture: uploaded and mipmapped once. (Deleting
         * the array later deletes the name once; GL ignores the repeat.) */
        const elm_texture *a = &s->textures[t];
        for (uint32_t k = 0; k < t && !g->textures[t]; k++) {
            const elm_texture *b = &s->textures[k];
            if (g->textures[k] && b->image == a->image && b->min_filter == a->min_filter &&
                b->mag_filter == a->mag_filter && b->wrap_s == a->wrap_s && b->wrap_t == a->wrap_t)
                g->textures[t] = g->textures[k];
        }
        if (!g->textures[t])
            upload_texture(s, t, &g->textures[t], GL_SRGB8_ALPHA8, (uses & ELM_GPU_LEVEL0) != 0);
    }
    for (uint32_t m = 0; m < s->mesh_count; m++) {
        const elm_mesh *mesh = &s->meshes[m];
        g->prims[m] = calloc(mesh->primitive_count ? mesh->primitive_count : 1, sizeof(elm_gpu_prim));
        if (!g->prims[m]) {
            elm_gpu_scene_release(g);
            return ELM_ERR_OUT_OF_MEMORY;
        }
        g->prim_counts[m] = mesh->primitive_count;
        for (uint32_t p = 0; p < mesh->primitive_count; p++)
            upload_primitive(&mesh->primitives[p], &g->prims[m][p]);
    }
    GLenum e = elm_gl.GetError();
    if (e != GL_NO_ERROR) {
        elm_logf(log, 0, "GL error 0x%x while uploading the scene (out of memory?)", e);
        elm_gpu_scene_release(g);
        return ELM_ERR_GL;
    }
    g->scene = s;
    g->level0 = (uses & ELM_GPU_LEVEL0) != 0;
    return ELM_OK;
}

elm_status elm_gpu_scene_upload_extras(elm_gpu_scene *g, const elm_scene *s, const elm_log *log)
{
    if (g->linear_textures)
        return ELM_OK;
    g->linear_textures = calloc(s->texture_count ? s->texture_count : 1, sizeof *g->linear_textures);
    if (!g->linear_textures)
        return ELM_ERR_OUT_OF_MEMORY;
    elm_gl.PixelStorei(GL_UNPACK_ALIGNMENT, 1);
    uint32_t ntex = 0, ntan = 0, nprim = 0;
    for (uint32_t i = 0; i < s->material_count; i++) {
        const elm_material *m = &s->materials[i];
        const int32_t refs[3] = { m->metallic_roughness_texture.texture, m->normal_texture.texture,
                                  m->occlusion_texture.texture };
        for (int k = 0; k < 3; k++)
            if (refs[k] >= 0 && (uint32_t)refs[k] < s->texture_count && !g->linear_textures[refs[k]]) {
                upload_texture(s, (uint32_t)refs[k], &g->linear_textures[refs[k]], GL_RGBA8, g->level0);
                ntex++;
            }
    }
    for (uint32_t m = 0; m < s->mesh_count && m < g->mesh_count; m++)
        for (uint32_t p = 0; p < s->meshes[m].primitive_count && p < g->prim_counts[m]; p++) {
            const elm_primitive *pr = &s->meshes[m].primitives[p];
            elm_gpu_prim *gp = &g->prims[m][p];
            nprim += gp->vao != 0;
            if (!gp->vao || !pr->tangents || gp->tangent_vbo)
                continue;
            ntan++;
            elm_gl.BindVertexArray(gp->vao);
            elm_gl.GenBuffers(1, &gp->tangent_vbo);
            elm_gl.BindBuffer(GL_ARRAY_BUFFER, gp->tangent_vbo);
            elm_gl.BufferData(GL_ARRAY_BUFFER, (GLsizeiptr)pr->vertex_count * 4 * (GLsizeiptr)sizeof(float),
                              pr->tangents, GL_STATIC_DRAW);
            elm_gl.VertexAttribPointer(5, 4, GL_FLOAT, GL_FALSE, 0, NULL);
            elm_gl.EnableVertexAttribArray(5);
            elm_gl.BindVertexArray(0);
        }
    GLenum e = elm_gl.GetError();
    if (e != GL_NO_ERROR) {
        elm_logf(log, 0, "GL error 0x%x while uploading tangents and material textures (out of memory?)", e);
        return ELM_ERR_GL;
    }
    elm_logf(log, 3, "camera-aware bakes: uploaded %u metallicRoughness/normal/occlusion texture%s and the "
             "TANGENTs of %u of %u primitives (once; view-independent bakes upload neither)", ntex, ntex == 1 ? "" : "s",
             ntan, nprim);
    return ELM_OK;
}

static GLuint compile(const elm_log *log, const char *what, GLenum type, const char *defines, const char *src)
{
    GLuint sh = elm_gl.CreateShader(type);
    const char *parts[3] = { "#version 450 core\n", defines, src };
    elm_gl.ShaderSource(sh, 3, parts, NULL);
    elm_gl.CompileShader(sh);
    GLint ok = 0;
    elm_gl.GetShaderiv(sh, GL_COMPILE_STATUS, &ok);
    if (!ok) {
        char msg[2048] = "";
        elm_gl.GetShaderInfoLog(sh, sizeof msg, NULL, msg);
        elm_logf(log, 0, "internal error: %s shader does not compile: %s", what, msg);
        elm_gl.DeleteShader(sh);
        return 0;
    }
    return sh;
}

GLuint elm_gl_program(const elm_log *log, const char *what, const char *defines, const char *vs_src,
                      const char *fs_src)
{
    GLuint vs = compile(log, what, GL_VERTEX_SHADER, defines, vs_src);
    GLuint fs = vs ? compile(log, what, GL_FRAGMENT_SHADER, defines, fs_src) : 0;
    if (!vs || !fs) {
        if (vs)
            elm_gl.DeleteShader(vs);
        return 0;
    }
    GLuint id = elm_gl.CreateProgram();
    elm_gl.AttachShader(id, vs);
    elm_gl.AttachShader(id, fs);
    elm_gl.LinkProgram(id);
    elm_gl.DeleteShader(vs);
    elm_gl.DeleteShader(fs);
    GLint ok = 0;
    elm_gl.GetProgramiv(id, GL_LINK_STATUS, &ok);
    if (!ok) {
        char msg[2048] = "";
        elm_gl.GetProgramInfoLog(id, sizeof msg, NULL, msg);
        elm_logf(log, 0, "internal error: %s shader does not link: %s", what, msg);
        elm_gl.DeleteProgram(id);
        return 0;
    }
    return id;
}

int elm_box_outside(const double mvp[16], const float bmin[3], const float bmax[3])
{
    int out_mask = 0x3F;
    for (int c = 0; c < 8; c++) {
        double p[3] = { (c & 1) ? bmax[0] : bmin[0], (c & 2) ? bmax[1] : bmin[1], (c & 4) ? bmax[2] : bmin[2] };
        double q[4];
        for (int r = 0; r < 4; r++)
            q[r] = mvp[r] * p[0] + mvp[4 + r] * p[1] + mvp[8 + r] * p[2] + mvp[12 + r];
        int m = 0;
        if (q[0] > q[3]) m |= 1;
        if (q[0] < -q[3]) m |= 2;
        if (q[1] > q[3]) m |= 4;
        if (q[1] < -q[3]) m |= 8;
        if (q[2] > q[3]) m |= 16;
        if (q[2] < 0.0) m |= 32;
        out_mask &= m;
        if (!out_mask)
            return 0;
    }
    return 1;
}

int elm_normal_matrix(const double m[16], float out[9])
{
    double a = m[0], b = m[4], c = m[8], d = m[1], e = m[5], f = m[9], g = m[2], h = m[6], i = m[10];
    double A = e * i - f * h, B = -(d * i - f * g), C = d * h - e * g;
    double D = -(b * i - c * h), E = a * i - c * g, F = -(a * h - b * g);
    double G = b * f - c * e, H = -(a * f - c * d), I = a * e - b * d;
    double det = a * A + b * B + c * C;
    double k = det != 0.0 ? 1.0 / det : 1.0;
    /* inverse transpose = cofactor matrix / det; A..I are the cofactors
     * of rows 0..2, so column 0 is (A, D, G). */
    const double r[9] = { A * k, D * k, G * k, B * k, E * k, H * k, C * k, F * k, I * k };
    for (int q = 0; q < 9; q++)
        out[q] = (float)r[q];
    return det < 0 ? -1 : 1;
}

void elm_uv_matrix(const float t[6], float out[9])
{
    const float m[9] = { t[0], t[1], 0, t[2], t[3], 0, t[4], t[5], 1 };
    memcpy(out, m, sizeof m);
}

void elm_to_float(const double *d, float *f, int n)
{
    for (int i = 0; i < n; i++)
        f[i] = (float)d[i];
}
