/* apply.c - the final pass: the scene seen from a camera, lit by ELMs.
 *
 * How: a G-buffer pass on the GPU (OSMesa), then the map lookups (GPU or CPU).
 *   1. The scene is rasterised from the camera, tile by tile (at most
 *      TILE_MAX^2 pixels per tile, the projection narrowed to the tile, as
 *      bake.c does), into four RGBA32F targets with a reversed-Z float
 *      depth buffer: the surface position relative to the camera's eye
 *      (world axes), the albedo (baseColorFactor * sRGB baseColorTexture *
 *      COLOR_0; textures at level 0, as elm-ref samples them: on the sample
 *      room mipmaps put 0.75% of the pixels more than 0.05 off the
 *      reference, level 0 0.04%, the isotropic LOD blurring edges at
 *      grazing angles), the emissive term and the geometric normal. MASK holes,
 *      doubleSided culling and mirrored instances follow the bake exactly,
 *      so the camera sees the surfaces the light saw.
 *   2. Each tile is shaded on the GPU (shade.c: the lookups in a fragment
 *      shader reading the G-buffer and the maps as float textures, the
 *      paper's way, in float; the default on a hardware GL), or read back
 *      and shaded on the CPU in double precision (ELM_SHADE_EXACT; the
 *      default on llvmpipe, where it is faster, and whenever the GPU path
 *      cannot: see elm_shade_mode): world position = eye + relative
 *      position, then for every map the projective lookup, the depth
 *      encoding f_r = (far - z) / (far - near) and the comparison f_r >= A
 *      (see elm.h for the exact rules). Both paths follow the same rules
 *      line by line; test_stress holds them to each other.
 *
 * Why the exact path stays: C gives double precision for the transforms,
 * GL's cube-face selection written out where it can be read, seamless PCF
 * across cube faces, no texture-size limit (a float cube map of 16384^2
 * per face is 6 GiB, past llvmpipe's 2 GiB per texture), and the per-pixel
 * ambiguity of --edges exact. Only the receiver's position is float in
 * both (relative to the eye, so its error scales with the distance to the
 * camera, not with the scene's offset from the origin).
 *
 * PCF compares every tap against the receiver's own plane (the G-buffer
 * normal) intersected with that tap's texel ray: a flat receiver then
 * passes every tap it should at any radius with the bake's bias, instead
 * of acne growing with the radius. NEAREST is the paper's test verbatim:
 * the receiver's own depth against its nearest texel.
 */
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "apply.h"
#include "context.h"

#define TILE_MAX 1024
#define SHADE_BAND 64           /* rows the exact path reads back and shades at a time */
#define ATTACHMENTS 4           /* the G-buffer of every render */
#define PBR_ATTACHMENTS 6       /* with the glTF material (see fs_src) */

/* G-buffer variants; VAR_PBR and its texture bits only when a map asks the
 * camera for the glTF BRDF (map_ref.brdf), so Lambert renders draw what
 * they always drew. */
enum { VAR_TEX = 1, VAR_MASK = 2, VAR_ETEX = 4, VAR_PBR = 8, VAR_MR = 16, VAR_NRM = 32, VAR_OCC = 64,
       VAR_COUNT = 128 };

typedef struct fp_program {
    GLuint id;
    GLint u_mvp, u_mrel, u_nmat, u_base_color, u_tex, u_uvxf, u_texcoord, u_emissive, u_etex, u_euvxf,
        u_etexcoord, u_cutoff;
    /* VAR_PBR */
    GLint u_metallic, u_roughness, u_nrm_scale, u_occ_strength, u_mirror, u_mr_tex, u_mr_uvxf, u_mr_texcoord,
        u_nrm_tex, u_nrm_uvxf, u_nrm_texcoord, u_occ_tex, u_occ_uvxf, u_occ_texcoord;
} fp_program;

struct elm_final_pass {
    elm_log log;
    const elm_scene *scene;
    elm_gpu_scene gpu;          /* its own upload: base colour and emissive */
    fp_program programs[VAR_COUNT];
    GLuint fbo, color[PBR_ATTACHMENTS], depth_rb;   /* color[4..5]: on first use */
    int fbo_w, fbo_h;
    float *tile[PBR_ATTACHMENTS];   /* the exact path's host copy of a band of rows */
    size_t tile_cap;            /* texels each of them holds (or NULL) */
    int pbr;                    /* this render fills the material targets */
    /* What the pass derived from the maps of its last render, kept for the
     * next camera (see map_slot) */
    struct map_slot *slots;
    uint32_t slot_count;
    shade_gpu *shade;           /* the GPU shading passes (shade.c), on first use */
    int shade_failed;           /* they did not compile: exact from then on */
    char exact_why[160];        /* why the last render shaded exactly: said once */
};

/* One map of the last render: the integer-map depth step (a scan of every
 * texel) and the map's textures, reused by the next render that passes
 * the same map (same address, pixel buffers, size, matrices and sampled
 * texels; see elm_final_pass_render in elm.h). */
typedef struct map_slot {
    const elm_map *map;
    uint64_t key;
    double step;
    int uploaded;               /* 1: tex holds the layers; -1: GL refused */
    int too_big;                /* 0 unknown, 1 values past float sums, -1 fine */
    GLuint tex[MAP_LAYERS];
} map_slot;

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* ------------------------------------------------------------ camera */

elm_status elm_camera_matrices(const elm_camera *cam, uint32_t width, uint32_t height,
                               double out_view[16], double out_proj[16], int *out_adjusted)
{
    if (out_adjusted)
        *out_adjusted = 0;
    if (!cam || !width || !height)
        return ELM_ERR_INVALID_ARGUMENT;
    double view[16];
    if (!elm_mat4_invert(cam->world, view))
        return ELM_ERR_INVALID_ARGUMENT;
    double aspect = (double)width / (double)height;
    /* What rounding the height to whole pixels can explain is no mismatch. */
    double slack = 0.5 / (double)height * aspect + 1e-12;
    int adjusted = 0;
    if (cam->orthographic) {
        double xm = cam->xmag, ym = cam->ymag;
        if (!(xm != 0 && ym != 0 && cam->zfar > cam->znear))
            return ELM_ERR_INVALID_ARGUMENT;
        if (fabs(fabs(xm / ym) - aspect) > slack) {
            xm = copysign(fabs(ym) * aspect, xm);
            adjusted = 1;
        }
        elm_mat4_ortho(-xm, xm, -ym, ym, cam->znear, cam->zfar, out_proj);
    } else {
        if (!(cam->yfov > 0 && cam->yfov < M_PI && cam->znear > 0))
            return ELM_ERR_INVALID_ARGUMENT;
        if (cam->aspect > 0 && fabs(cam->aspect - aspect) > slack)
            adjusted = 1;
        elm_mat4_perspective(cam->yfov, aspect, cam->znear, cam->zfar > cam->znear ? cam->zfar : 0.0,
                             out_proj);
    }
    memcpy(out_view, view, sizeof view);
    if (out_adjusted)
        *out_adjusted = adjusted;
    return ELM_OK;
}

/* ------------------------------------------------------------ upload */

elm_status elm_final_pass_create(elm_context *ctx, const elm_scene *scene, const elm_log *log,
                                 elm_final_pass **out_pass)
{
    *out_pass = NULL;
    if (!ctx || !scene)
        return ELM_ERR_INVALID_ARGUMENT;
    elm_final_pass *p = calloc(1, sizeof *p);
    if (!p)
        return ELM_ERR_OUT_OF_MEMORY;
    if (log)
        p->log = *log;
    if (!elm_glctx_current()) {
        elm_logf(&p->log, 0, "final pass: no current OpenGL context (create one with elm_context_create)");
        free(p);
        return ELM_ERR_GL;
    }
    p->scene = scene;
    elm_status st = elm_gpu_scene_upload(&p->gpu, scene, ELM_GPU_BASE_COLOR | ELM_GPU_EMISSIVE | ELM_GPU_LEVEL0, &p->log);
    if (st != ELM_OK) {
        elm_final_pass_destroy(p);
        return st;
    }
    *out_pass = p;
    return ELM_OK;
}

void elm_final_pass_destroy(elm_final_pass *p)
{
    if (!p)
        return;
    elm_gpu_scene_release(&p->gpu);
    for (int i = 0; i < VAR_COUNT; i++)
        if (p->programs[i].id)
            elm_gl.DeleteProgram(p->programs[i].id);
    if (p->fbo) {
        elm_gl.DeleteFramebuffers(1, &p->fbo);
        elm_gl.DeleteTextures(p->color[ATTACHMENTS] ? PBR_ATTACHMENTS : ATTACHMENTS, p->color);
        elm_gl.DeleteRenderbuffers(1, &p->depth_rb);
    }
    for (int i = 0; i < PBR_ATTACHMENTS; i++)
        free(p->tile[i]);
    for (uint32_t i = 0; i < p->slot_count; i++)
        elm_gl.DeleteTextures(MAP_LAYERS, p->slots[i].tex);
    free(p->slots);
    elm_shade_gpu_destroy(p->shade);
    free(p);
}

/* ------------------------------------------------------------ shaders */

static const char *vs_src =
    "layout(location = 0) in vec3 a_pos;\n"
    "layout(location = 1) in vec3 a_normal;\n"
    "layout(location = 2) in vec2 a_uv0;\n"
    "layout(location = 3) in vec2 a_uv1;\n"
    "layout(location = 4) in vec4 a_color;\n"
    "#if HAS_NRM\n"
    "layout(location = 5) in vec4 a_tangent;\n"
    "out vec4 v_tangent;\n"
    "#endif\n"
    "uniform mat4 u_mvp;\n"
    "uniform mat4 u_mrel;        // model -> world minus the camera's eye\n"
    "uniform mat3 u_nmat;        // model -> world, for normals\n"
    "out vec3 v_rel;\n"
    "out vec3 v_normal;\n"
    "out vec2 v_uv0;\n"
    "out vec2 v_uv1;\n"
    "out vec4 v_color;\n"
    "void main() {\n"
    "    v_rel = (u_mrel * vec4(a_pos, 1.0)).xyz;\n"
    "    v_normal = u_nmat * a_normal;\n"
    "    v_uv0 = a_uv0; v_uv1 = a_uv1; v_color = a_color;\n"
    "#if HAS_NRM\n"
    "    v_tangent = vec4(mat3(u_mrel) * a_tangent.xyz, a_tangent.w);\n"
    "#endif\n"
    "    gl_Position = u_mvp * vec4(a_pos, 1.0);\n"
    "}\n";

static const char *fs_src =
    "in vec3 v_rel;\n"
    "in vec3 v_normal;\n"
    "in vec2 v_uv0;\n"
    "in vec2 v_uv1;\n"
    "in vec4 v_color;\n"
    "uniform vec4 u_base_color;\n"
    "uniform sampler2D u_tex;\n"
    "uniform mat3 u_uvxf;\n"
    "uniform int u_texcoord;\n"
    "uniform vec3 u_emissive;\n"
    "uniform sampler2D u_etex;\n"
    "uniform mat3 u_euvxf;\n"
    "uniform int u_etexcoord;\n"
    "uniform float u_cutoff;\n"
    "layout(location = 0) out vec4 o_pos;\n"
    "layout(location = 1) out vec4 o_albedo;\n"
    "layout(location = 2) out vec4 o_emissive;\n"
    "layout(location = 3) out vec4 o_normal;\n"
    "#if PBR\n"
    "// the glTF material, as elm-ref's gltf_material reads it\n"
    "uniform float u_metallic, u_roughness, u_nrm_scale, u_occ_strength;\n"
    "uniform float u_mirror;     // -1 under a mirroring world matrix\n"
    "uniform sampler2D u_mr_tex, u_nrm_tex, u_occ_tex;\n"
    "uniform mat3 u_mr_uvxf, u_nrm_uvxf, u_occ_uvxf;\n"
    "uniform int u_mr_texcoord, u_nrm_texcoord, u_occ_texcoord;\n"
    "#if HAS_NRM\n"
    "in vec4 v_tangent;\n"
    "#endif\n"
    "layout(location = 4) out vec4 o_pbr0;   // normal-mapped shading normal, metallic\n"
    "layout(location = 5) out vec4 o_pbr1;   // roughness, occlusion\n"
    "vec2 uv_of(int tc, mat3 xf) { return (xf * vec3(tc == 1 ? v_uv1 : v_uv0, 1.0)).xy; }\n"
    "#endif\n"
    "void main() {\n"
    "    // derivatives before any discard; textures at level 0, as elm-ref\n"
    "    vec3 n = cross(dFdx(v_rel), dFdy(v_rel));\n"
    "    float nl = length(n);\n"
    "    vec4 base = u_base_color * v_color;\n"
    "#if HAS_TEX\n"
    "    vec2 uv = u_texcoord == 1 ? v_uv1 : v_uv0;\n"
    "    base *= textureLod(u_tex, (u_uvxf * vec3(uv, 1.0)).xy, 0.0);\n"
    "#endif\n"
    "    vec3 e = u_emissive;\n"
    "#if HAS_ETEX\n"
    "    vec2 euv = u_etexcoord == 1 ? v_uv1 : v_uv0;\n"
    "    e *= textureLod(u_etex, (u_euvxf * vec3(euv, 1.0)).xy, 0.0).rgb;\n"
    "#endif\n"
    "#if HAS_MASK\n"
    "    if (base.a < u_cutoff) discard;\n"
    "#endif\n"
    "    float sl = length(v_normal);\n"
    "    vec3 ns = sl > 0.0 ? v_normal / sl : vec3(0.0);\n"
    "    // pos | albedo, ns.x | emissive, ns.y | geometric normal, ns.z\n"
    "    o_pos = vec4(v_rel, gl_FrontFacing ? 1.0 : 2.0);   // w: covered; 2 = the back face (glTF winding)\n"
    "    o_albedo = vec4(base.rgb, ns.x);\n"
    "    o_emissive = vec4(e, ns.y);\n"
    "    o_normal = vec4(nl > 0.0 ? n / nl : vec3(0.0), ns.z);\n"
    "#if PBR\n"
    "    float metal = u_metallic, rough = u_roughness, occ = 1.0;\n"
    "#if HAS_MR\n"
    "    { vec4 mr = textureLod(u_mr_tex, uv_of(u_mr_texcoord, u_mr_uvxf), 0.0); metal *= mr.b; rough *= mr.g; }\n"
    "#endif\n"
    "#if HAS_OCC\n"
    "    occ = 1.0 + u_occ_strength * (textureLod(u_occ_tex, uv_of(u_occ_texcoord, u_occ_uvxf), 0.0).r - 1.0);\n"
    "#endif\n"
    "    vec3 nm = ns;\n"
    "#if HAS_NRM\n"
    "    // tangent frame: the tangent made orthogonal to the normal, the\n"
    "    // bitangent their cross product times w (and the mirror sign)\n"
    "    vec3 t = v_tangent.xyz - dot(v_tangent.xyz, ns) * ns;\n"
    "    if (sl > 0.0 && dot(t, t) > 0.0) {\n"
    "        t = normalize(t);\n"
    "        vec3 b = cross(ns, t) * ((v_tangent.w < 0.0 ? -1.0 : 1.0) * u_mirror);\n"
    "        vec3 c = textureLod(u_nrm_tex, uv_of(u_nrm_texcoord, u_nrm_uvxf), 0.0).xyz * 2.0 - 1.0;\n"
    "        vec3 m = t * (c.x * u_nrm_scale) + b * (c.y * u_nrm_scale) + ns * c.z;\n"
    "        if (dot(m, m) > 0.0) nm = normalize(m);\n"
    "    }\n"
    "#endif\n"
    "    o_pbr0 = vec4(nm, metal);\n"
    "    o_pbr1 = vec4(rough, occ, 0.0, 1.0);\n"
    "#endif\n"
    "}\n";

static fp_program *get_program(elm_final_pass *p, int variant)
{
    fp_program *pr = &p->programs[variant];
    if (pr->id)
        return pr;
    char defines[224];
    snprintf(defines, sizeof defines, "#define HAS_TEX %d\n#define HAS_MASK %d\n#define HAS_ETEX %d\n#define PBR %d\n"
             "#define HAS_MR %d\n#define HAS_NRM %d\n#define HAS_OCC %d\n", !!(variant & VAR_TEX),
             !!(variant & VAR_MASK), !!(variant & VAR_ETEX), !!(variant & VAR_PBR), !!(variant & VAR_MR),
             !!(variant & VAR_NRM), !!(variant & VAR_OCC));
    GLuint id = elm_gl_program(&p->log, "final-pass", defines, vs_src, fs_src);
    if (!id)
        return NULL;
    pr->id = id;
#define LOC(name) pr->name = elm_gl.GetUniformLocation(id, #name)
    LOC(u_mvp); LOC(u_mrel); LOC(u_nmat); LOC(u_base_color); LOC(u_tex); LOC(u_uvxf); LOC(u_texcoord);
    LOC(u_emissive); LOC(u_etex); LOC(u_euvxf); LOC(u_etexcoord); LOC(u_cutoff);
    LOC(u_metallic); LOC(u_roughness); LOC(u_nrm_scale); LOC(u_occ_strength); LOC(u_mirror); LOC(u_mr_tex);
    LOC(u_mr_uvxf); LOC(u_mr_texcoord); LOC(u_nrm_tex); LOC(u_nrm_uvxf); LOC(u_nrm_texcoord); LOC(u_occ_tex);
    LOC(u_occ_uvxf); LOC(u_occ_texcoord);
#undef LOC
    return pr;
}

/* ------------------------------------------------------------ FBO */

static elm_status ensure_fbo(elm_final_pass *p, int w, int h)
{
    if (p->fbo && p->fbo_w >= w && p->fbo_h >= h)
        return ELM_OK;
    if (p->fbo) {
        elm_gl.DeleteFramebuffers(1, &p->fbo);
        elm_gl.DeleteTextures(p->color[ATTACHMENTS] ? PBR_ATTACHMENTS : ATTACHMENTS, p->color);
        memset(p->color, 0, sizeof p->color);
        elm_gl.DeleteRenderbuffers(1, &p->depth_rb);
        p->fbo = 0;
    }
    if (w < p->fbo_w)
        w = p->fbo_w;
    if (h < p->fbo_h)
        h = p->fbo_h;
    p->fbo_w = p->fbo_h = 0;
    elm_gl.GenFramebuffers(1, &p->fbo);
    elm_gl.BindFramebuffer(GL_FRAMEBUFFER, p->fbo);
    elm_gl.GenTextures(ATTACHMENTS, p->color);
    GLenum bufs[ATTACHMENTS];
    for (int i = 0; i < ATTACHMENTS; i++) {
        elm_gl.BindTexture(GL_TEXTURE_2D, p->color[i]);
        elm_gl.TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, w, h, 0, GL_RGBA, GL_FLOAT, NULL);
        elm_gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
        elm_gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
        bufs[i] = GL_COLOR_ATTACHMENT0 + (GLenum)i;
        elm_gl.FramebufferTexture2D(GL_FRAMEBUFFER, bufs[i], GL_TEXTURE_2D, p->color[i], 0);
    }
    elm_gl.GenRenderbuffers(1, &p->depth_rb);
    elm_gl.BindRenderbuffer(GL_RENDERBUFFER, p->depth_rb);
    elm_gl.RenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT32F, w, h);
    elm_gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, p->depth_rb);
    elm_gl.DrawBuffers(ATTACHMENTS, bufs);
    GLenum st = elm_gl.CheckFramebufferStatus(GL_FRAMEBUFFER);
    if (st != GL_FRAMEBUFFER_COMPLETE || elm_gl.GetError() != GL_NO_ERROR) {
        elm_logf(&p->log, 0, "cannot create a %dx%d float G-buffer (status 0x%x)", w, h, st);
        return ELM_ERR_GL;
    }
    p->fbo_w = w;
    p->fbo_h = h;
    return ELM_OK;
}

/* The exact path's host buffers for natt attachments of w x rows texels
 * (kept, grown when a band needs more). */
static elm_status ensure_tile_buffers(elm_final_pass *p, int natt, int w, int rows)
{
    size_t need = (size_t)w * (size_t)rows;
    if (need > p->tile_cap) {
        for (int i = 0; i < PBR_ATTACHMENTS; i++) {
            free(p->tile[i]);
            p->tile[i] = NULL;
        }
        p->tile_cap = need;
    }
    for (int i = 0; i < natt; i++)
        if (!p->tile[i] && !(p->tile[i] = malloc(p->tile_cap * 4 * sizeof(float)))) {
            elm_logf(&p->log, 0, "out of memory for a %dx%d G-buffer band", w, rows);
            return ELM_ERR_OUT_OF_MEMORY;
        }
    return ELM_OK;
}

/* The material targets (attachments 4 and 5), added to the G-buffer
 * when a render first needs them. */
static elm_status ensure_pbr_targets(elm_final_pass *p)
{
    if (p->color[ATTACHMENTS])
        return ELM_OK;
    elm_gl.BindFramebuffer(GL_FRAMEBUFFER, p->fbo);
    elm_gl.GenTextures(PBR_ATTACHMENTS - ATTACHMENTS, p->color + ATTACHMENTS);
    for (int i = ATTACHMENTS; i < PBR_ATTACHMENTS; i++) {
        elm_gl.BindTexture(GL_TEXTURE_2D, p->color[i]);
        elm_gl.TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, p->fbo_w, p->fbo_h, 0, GL_RGBA, GL_FLOAT, NULL);
        elm_gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
        elm_gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
        elm_gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0 + (GLenum)i, GL_TEXTURE_2D, p->color[i], 0);
    }
    GLenum st = elm_gl.CheckFramebufferStatus(GL_FRAMEBUFFER);
    if (st != GL_FRAMEBUFFER_COMPLETE || elm_gl.GetError() != GL_NO_ERROR) {
        elm_logf(&p->log, 0, "cannot add the material targets to the %dx%d G-buffer (status 0x%x)", p->fbo_w,
                 p->fbo_h, st);
        return ELM_ERR_GL;
    }
    return ELM_OK;
}

/* ------------------------------------------------------------ draw */

static double det3(const double m[16])
{
    return m[0] * (m[5] * m[10] - m[9] * m[6]) - m[4] * (m[1] * m[10] - m[9] * m[2]) +
           m[8] * (m[1] * m[6] - m[5] * m[2]);
}

/* The metallicRoughness, normal and occlusion textures a draw can sample
 * (VAR_MR, VAR_NRM, VAR_OCC), as bake.c's view_bits. */
static int pbr_bits(const elm_final_pass *p, const elm_primitive *pr, const elm_material *mat)
{
    const elm_texture_ref *refs[3] = { &mat->metallic_roughness_texture, &mat->normal_texture,
                                       &mat->occlusion_texture };
    const int bits[3] = { VAR_MR, VAR_NRM, VAR_OCC };
    int v = 0;
    for (int k = 0; k < 3; k++) {
        int t = refs[k]->texture;
        if (t >= 0 && p->gpu.linear_textures && p->gpu.linear_textures[t] && refs[k]->texcoord < 2 &&
            pr->texcoords[refs[k]->texcoord] && (k != 1 || pr->tangents))
            v |= bits[k];
    }
    return v;
}

/* The material uniforms of a VAR_PBR draw; its textures on units 2..4. */
static void pbr_uniforms(const elm_final_pass *p, const fp_program *prog, const elm_material *mat, int variant,
                         int mirrored_world)
{
    elm_gl.Uniform1f(prog->u_metallic, mat->metallic);
    elm_gl.Uniform1f(prog->u_roughness, mat->roughness);
    elm_gl.Uniform1f(prog->u_nrm_scale, mat->normal_scale);
    elm_gl.Uniform1f(prog->u_occ_strength, mat->occlusion_strength);
    elm_gl.Uniform1f(prog->u_mirror, mirrored_world ? -1.0f : 1.0f);
    const elm_gl_pbr_slots slots = { { prog->u_mr_tex, prog->u_nrm_tex, prog->u_occ_tex },
                                     { prog->u_mr_uvxf, prog->u_nrm_uvxf, prog->u_occ_uvxf },
                                     { prog->u_mr_texcoord, prog->u_nrm_texcoord, prog->u_occ_texcoord } };
    elm_gl_bind_pbr_textures(mat, p->gpu.linear_textures, &slots,
                             (variant & VAR_MR ? 1u : 0) | (variant & VAR_NRM ? 2u : 0) | (variant & VAR_OCC ? 4u : 0), 2);
}

static elm_status draw_scene(elm_final_pass *p, const double view[16], const double proj[16],
                             const double eye[3], volatile int *cancel, elm_apply_stats *st)
{
    const elm_scene *s = p->scene;
    const elm_material *def = elm_material_default();
    double vp[16], to_rel[16];
    elm_mat4_mul(proj, view, vp);
    elm_mat4_identity(to_rel);
    to_rel[12] = -eye[0];
    to_rel[13] = -eye[1];
    to_rel[14] = -eye[2];
    for (uint32_t i = 0; i < s->instance_count; i++) {
        if (cancel && *cancel)
            return ELM_ERR_INTERRUPTED;
        const elm_instance *inst = &s->instances[i];
        const elm_mesh *mesh = &s->meshes[inst->mesh];
        double mvp[16], mrel[16], mv[16];
        elm_mat4_mul(vp, inst->world, mvp);
        elm_mat4_mul(to_rel, inst->world, mrel);
        elm_mat4_mul(view, inst->world, mv);
        float fmvp[16], fmrel[16], fnmat[9];
        elm_to_float(mvp, fmvp, 16);
        elm_to_float(mrel, fmrel, 16);
        elm_normal_matrix(inst->world, fnmat);
        /* A mirroring transform (instance or camera) flips the winding. */
        int mirrored = (det3(mv) < 0) != (proj[0] * proj[5] < 0);
        int mirrored_world = det3(inst->world) < 0;
        for (uint32_t k = 0; k < mesh->primitive_count; k++) {
            const elm_primitive *pr = &mesh->primitives[k];
            const elm_gpu_prim *g = &p->gpu.prims[inst->mesh][k];
            if (!g->index_count)
                continue;
            if (elm_box_outside(mvp, pr->bounds_min, pr->bounds_max)) {
                st->triangles_culled += pr->index_count / 3;
                continue;
            }
            const elm_material *mat = pr->material >= 0 ? &s->materials[pr->material] : def;
            int tex = mat->base_color_texture.texture;
            int has_tex = tex >= 0 && p->gpu.textures[tex] && pr->texcoords[mat->base_color_texture.texcoord];
            int etex = mat->emissive_texture.texture;
            int has_etex = etex >= 0 && p->gpu.textures[etex] && pr->texcoords[mat->emissive_texture.texcoord];
            /* BLEND like the bake: a surface where alpha >= cutoff (0.5). */
            int mask = mat->alpha_mode != ELM_ALPHA_OPAQUE;
            int variant = (has_tex ? VAR_TEX : 0) | (mask ? VAR_MASK : 0) | (has_etex ? VAR_ETEX : 0);
            if (p->pbr)
                variant |= VAR_PBR | pbr_bits(p, pr, mat);
            fp_program *prog = get_program(p, variant);
            if (!prog)
                return ELM_ERR_GL;
            elm_gl.UseProgram(prog->id);
            elm_gl.UniformMatrix4fv(prog->u_mvp, 1, GL_FALSE, fmvp);
            elm_gl.UniformMatrix4fv(prog->u_mrel, 1, GL_FALSE, fmrel);
            elm_gl.UniformMatrix3fv(prog->u_nmat, 1, GL_FALSE, fnmat);
            elm_gl.Uniform4fv(prog->u_base_color, 1, mat->base_color);
            elm_gl.Uniform3fv(prog->u_emissive, 1, mat->emissive);
            elm_gl.Uniform1f(prog->u_cutoff, mat->alpha_mode == ELM_ALPHA_MASK ? mat->alpha_cutoff : 0.5f);
            float uvxf[9];
            if (has_tex) {
                elm_uv_matrix(mat->base_color_texture.transform, uvxf);
                elm_gl.UniformMatrix3fv(prog->u_uvxf, 1, GL_FALSE, uvxf);
                elm_gl.Uniform1i(prog->u_texcoord, (GLint)mat->base_color_texture.texcoord);
                elm_gl.ActiveTexture(GL_TEXTURE0);
                elm_gl.BindTexture(GL_TEXTURE_2D, p->gpu.textures[tex]);
                elm_gl.Uniform1i(prog->u_tex, 0);
            }
            if (has_etex) {
                elm_uv_matrix(mat->emissive_texture.transform, uvxf);
                elm_gl.UniformMatrix3fv(prog->u_euvxf, 1, GL_FALSE, uvxf);
                elm_gl.Uniform1i(prog->u_etexcoord, (GLint)mat->emissive_texture.texcoord);
                elm_gl.ActiveTexture(GL_TEXTURE1);
                elm_gl.BindTexture(GL_TEXTURE_2D, p->gpu.textures[etex]);
                elm_gl.Uniform1i(prog->u_etex, 1);
                elm_gl.ActiveTexture(GL_TEXTURE0);
            }
            if (variant & VAR_PBR)
                pbr_uniforms(p, prog, mat, variant, mirrored_world);
            if (mat->double_sided) {
                elm_gl.Disable(GL_CULL_FACE);
            } else {
                elm_gl.Enable(GL_CULL_FACE);
                elm_gl.CullFace(GL_BACK);
            }
            elm_gl.FrontFace(mirrored ? GL_CW : GL_CCW);
            elm_gl.BindVertexArray(g->vao);
            if (!pr->colors)
                elm_gl.VertexAttrib4f(4, 1, 1, 1, 1);
            elm_gl.DrawElements(GL_TRIANGLES, (GLsizei)g->index_count, GL_UNSIGNED_INT, NULL);
            st->triangles_drawn += g->index_count / 3;
        }
    }
    elm_gl.BindVertexArray(0);
    return ELM_OK;
}

/* ------------------------------------------------------------ map lookups */

/* GL's cube-map faces: major axis A, s axis S, t axis T (in the light's
 * frame), so that direction = ma * (A + sc * S + tc * T) with sc, tc in
 * [-1, 1]; the same table as params.c's face rows (right = S, up = T,
 * back = -A). */
static const double CUBE_A[6][3] = { { 1, 0, 0 }, { -1, 0, 0 }, { 0, 1, 0 }, { 0, -1, 0 }, { 0, 0, 1 }, { 0, 0, -1 } };
static const double CUBE_S[6][3] = { { 0, 0, -1 }, { 0, 0, 1 }, { 1, 0, 0 }, { 1, 0, 0 }, { 1, 0, 0 }, { -1, 0, 0 } };
static const double CUBE_T[6][3] = { { 0, -1, 0 }, { 0, -1, 0 }, { 0, 0, 1 }, { 0, 0, -1 }, { 0, -1, 0 }, { 0, -1, 0 } };

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* GL's face selection: the largest |coordinate| (ties to x, then y).
 * Writes the face's eye-plane distance ma and sc, tc in [-1, 1]. */
static int cube_face(const double d[3], double *ma, double *sc, double *tc)
{
    double ax = fabs(d[0]), ay = fabs(d[1]), az = fabs(d[2]);
    int f;
    if (ax >= ay && ax >= az)
        f = d[0] >= 0 ? 0 : 1;
    else if (ay >= az)
        f = d[1] >= 0 ? 2 : 3;
    else
        f = d[2] >= 0 ? 4 : 5;
    double m = dot3(d, CUBE_A[f]);
    *ma = m;
    *sc = dot3(d, CUBE_S[f]) / m;
    *tc = dot3(d, CUBE_T[f]) / m;
    return f;
}


typedef struct hit {
    double rgb[3];
    double inc[3];              /* incident layer, weighted as rgb (if any) */
    double spec[3];             /* specular layer, weighted as rgb (if any) */
    double full_spec[3];        /* the specular layer at lit = 1 (with has_full) */
    double refl[3];             /* reflection layer, weighted as rgb (if any) */
    double full_refl[3];        /* the reflection layer at lit = 1 (with has_full) */
    double lit;                 /* lit fraction */
    double seen;                /* lit fraction that has a light channel */
    double ndl;                 /* N.L of the shading normal (if has_ndl) */
    int has_ndl;
    int covered;
    int ambiguous;              /* see "Ambiguity" below */
    int has_full;               /* full: the light channel at lit = 1 */
    double full[3];
    int has_full_inc;           /* full_inc: the incident layer at lit = 1 */
    double full_inc[3];
} hit;

static int clampi(int v, int lo, int hi)
{
    return v < lo ? lo : v > hi ? hi : v;
}

/* The receiver, in the light's frame. */
typedef struct recv {
    double pl[3];               /* position */
    const double *nl;           /* geometric normal facing the camera, or NULL */
    const double *sl;           /* shading normal on the same side (or nl) */
    double c;                   /* nl . pl: the receiver's plane */
    double tol;                 /* see receiver_tolerance */
} recv;

/* A passing texel whose stored surface lies more than tol behind the
 * receiver saw something else (the floor past a sphere's rim, say): it
 * says the receiver is lit but not how bright, so its colour is not used.
 * tol is twice the largest bias the bake can have stored there, plus two
 * depth steps of an integer map:
 *   2 * ((c + 1) w + s sqrt(2) w tan(theta) + a) + 2 quant + 1e-5 z,
 * w = texel footprint at the receiver, theta its angle to the light
 * (tan clamped at 10, about 84 degrees). */
static double receiver_tolerance(const map_ref *r, double w, double tan_theta, double z)
{
    if (!(tan_theta < 10.0))
        tan_theta = 10.0;
    return 2.0 * ((r->bias_c + 1.0) * w + r->bias_s * M_SQRT2 * w * tan_theta + r->bias_a) +
           2.0 * r->quant + 1e-5 * fabs(z);
}


/* cos of the angle between the receiver's normal and the direction to
 * the light; <= 0: the camera sees the side facing away from the light. */
static double facing(const map_ref *r, const double pl[3], const double nl[3], double *tan_theta)
{
    double L[3] = { -pl[0], -pl[1], -pl[2] };
    if (r->ortho) {
        L[0] = L[1] = 0.0;
        L[2] = 1.0;
    }
    double nn = sqrt(dot3(nl, nl) * dot3(L, L));
    double c = nn > 0 ? dot3(nl, L) / nn : 1.0;
    *tan_theta = c > 0 ? sqrt(fmax(0.0, 1.0 - c * c)) / c : 10.0;
    return c;
}

/* One tap of a weighted (PCF) lookup. w_near, w_empty: see "Ambiguity". */
typedef struct acc {
    double w_all, w_pass, w_rgb, rgb[3];
    double w_near, w_empty;
    double w_inc, inc[3];       /* the incident layer's (if any) */
    double spec[3];             /* the specular layer's, over the texels of rgb */
    double refl[3];             /* the reflection layer's, likewise */
} acc;

static void tap(const map_ref *r, const float *t, double z, double tol, double w, acc *a)
{
    a->w_all += w;
    if (t[3] == r->empty) {
        a->w_pass += w;         /* shadows nothing, adds no colour */
        a->w_empty += w;
        return;
    }
    double fr = (r->farp - z) * r->inv_range;
    double zb = r->farp - (double)t[3] * r->range;    /* stored z + bias */
    if (fr < (double)t[3]) {
        if (z - zb <= tol)
            a->w_near += w;     /* the occluder lies within tol in front */
        return;
    }
    a->w_pass += w;
    /* The incident layer depends on the texel's direction only: every
     * passing texel that saw geometry is a sample of it, whatever its
     * depth (at a terminator the receiver's own surface is seen at a
     * grazing angle, its texels carry a large bias or lie past the rim). */
    if (r->inc) {
        const float *e = r->inc + (size_t)(t - r->px) / 4 * 3;
        a->w_inc += w;
        a->inc[0] += w * e[0];
        a->inc[1] += w * e[1];
        a->inc[2] += w * e[2];
    }
    if (zb - z > tol) {
        a->w_near += w;
        return;                 /* lit, but the texel saw another surface */
    }
    a->w_rgb += w;
    a->rgb[0] += w * t[0];
    a->rgb[1] += w * t[1];
    a->rgb[2] += w * t[2];
    if (r->spec) {              /* view-dependent: of the receiver's own surface, like rgb */
        const float *e = r->spec + (size_t)(t - r->px) / 4 * 3;
        for (int k = 0; k < 3; k++)
            a->spec[k] += w * e[k];
    }
    if (r->refl) {              /* like the specular layer */
        const float *e = r->refl + (size_t)(t - r->px) / 4 * 3;
        for (int k = 0; k < 3; k++)
            a->refl[k] += w * e[k];
    }
}

static void finish(const acc *a, hit *out)
{
    out->covered = 1;
    out->lit = a->w_all > 0 ? a->w_pass / a->w_all : 0.0;
    double k = a->w_rgb > 0 ? out->lit / a->w_rgb : 0.0;
    double ki = a->w_inc > 0 ? out->lit / a->w_inc : 0.0;
    out->seen = a->w_inc > 0 ? out->lit : 0.0;
    for (int c = 0; c < 3; c++) {
        out->rgb[c] = a->rgb[c] * k;
        out->spec[c] = a->spec[c] * k;
        out->full_spec[c] = a->w_rgb > 0 ? a->spec[c] / a->w_rgb : 0.0;
        out->refl[c] = a->refl[c] * k;
        out->full_refl[c] = a->w_rgb > 0 ? a->refl[c] / a->w_rgb : 0.0;
        out->full[c] = a->w_rgb > 0 ? a->rgb[c] / a->w_rgb : 0.0;
        out->inc[c] = a->inc[c] * ki;
        out->full_inc[c] = a->w_inc > 0 ? a->inc[c] / a->w_inc : 0.0;
    }
    out->has_full = a->w_rgb > 0;
    out->has_full_inc = a->w_inc > 0;
    out->ambiguous = (a->w_pass > 0 && a->w_pass < a->w_all) || a->w_near > 0 ||
                     (a->w_empty > 0 && a->w_empty < a->w_all);
}

static void nearest_texel(const map_ref *r, const float *t, double z, double tol, hit *out)
{
    acc a = { 0 };
    tap(r, t, z, tol, 1.0, &a);
    finish(&a, out);
}

static void unproject(const double m[16], double x, double y, double z, double out[3])
{
    double q[4];
    for (int r = 0; r < 4; r++)
        q[r] = m[r] * x + m[4 + r] * y + m[8 + r] * z + m[12 + r];
    for (int k = 0; k < 3; k++)
        out[k] = q[k] / q[3];
}

/* Eye-plane depth where the ray of texel (i, j) of a single map meets the
 * receiver's plane, never more than the receiver's own depth z (so a
 * concave corner does not shadow itself); z when the ray grazes it. */
static double plane_depth_single(const map_ref *r, int i, int j, const recv *rv, double z)
{
    double xt = 2.0 * (i + 0.5) / r->w - 1.0, yt = 1.0 - 2.0 * (j + 0.5) / r->h;
    double o[3], e[3], d[3];
    unproject(r->inv_proj, xt, yt, -1.0, o);
    unproject(r->inv_proj, xt, yt, 1.0, e);
    for (int k = 0; k < 3; k++)
        d[k] = e[k] - o[k];
    double den = dot3(rv->nl, d);
    if (!(fabs(den) > 1e-6 * sqrt(dot3(d, d) * dot3(rv->nl, rv->nl))))
        return z;
    double t = (rv->c - dot3(rv->nl, o)) / den;
    double zt = -(o[2] + t * d[2]);
    return isfinite(zt) && zt < z ? zt : z;
}

/* The camera sees the side of the receiver that faces away from the light:
 * in shadow, whatever the map says (a thin double-sided surface seen from
 * below does not get the light of its top side). */
static void backside(hit *out)
{
    out->covered = 1;
    out->lit = 0;
}

/* plane_depth_single with the ray's affine form: the receiver-plane terms
 * are set up once per lookup, then each tap costs a few multiply-adds. */
typedef struct plane_fast {
    double a[3], b[3], oz[3], dz[3];   /* nl.o, nl.d, o.z, d.z as affine forms */
    double eps;
} plane_fast;

static void plane_fast_init(const map_ref *r, const recv *rv, double x, double y, plane_fast *pf)
{
    for (int k = 0; k < 3; k++) {
        pf->a[k] = dot3(rv->nl, r->oc[k]);
        pf->b[k] = dot3(rv->nl, r->dc[k]);
        pf->oz[k] = r->oc[k][2];
        pf->dz[k] = r->dc[k][2];
    }
    double d[3];
    for (int q = 0; q < 3; q++)
        d[q] = r->dc[0][q] + x * r->dc[1][q] + y * r->dc[2][q];
    pf->eps = 1e-6 * sqrt(dot3(d, d) * dot3(rv->nl, rv->nl));
}

static double plane_depth_fast(const map_ref *r, const plane_fast *pf, int i, int j, double c, double z)
{
    double x = 2.0 * (i + 0.5) / r->w - 1.0, y = 1.0 - 2.0 * (j + 0.5) / r->h;
    double den = pf->b[0] + x * pf->b[1] + y * pf->b[2];
    if (!(fabs(den) > pf->eps))
        return z;
    double t = (c - (pf->a[0] + x * pf->a[1] + y * pf->a[2])) / den;
    double zt = -((pf->oz[0] + x * pf->oz[1] + y * pf->oz[2]) + t * (pf->dz[0] + x * pf->dz[1] + y * pf->dz[2]));
    return isfinite(zt) && zt < z ? zt : z;
}

static void lookup_single(const map_ref *r, const recv *rv, const cfg *cf, hit *out)
{
    const double *P = r->proj, *pl = rv->pl;
    double cx = P[0] * pl[0] + P[4] * pl[1] + P[8] * pl[2] + P[12];
    double cy = P[1] * pl[0] + P[5] * pl[1] + P[9] * pl[2] + P[13];
    double cw = P[3] * pl[0] + P[7] * pl[1] + P[11] * pl[2] + P[15];
    memset(out, 0, sizeof *out);
    if (!(cw > 0))
        return;                 /* behind the light */
    double x = cx / cw, y = cy / cw;
    if (!(fabs(x) <= 1.0 && fabs(y) <= 1.0))
        return;                 /* outside the frustum */
    double z = -pl[2];
    double tan_theta = 10.0;
    if (rv->nl && (out->ndl = facing(r, pl, rv->sl, &tan_theta)) <= 0.0) {
        backside(out);
        return;
    }
    out->has_ndl = rv->nl != NULL;
    double tol = receiver_tolerance(r, cw * fmax(r->texel[0], r->texel[1]), tan_theta, z);
    double u = (x + 1.0) * 0.5 * r->w, v = (1.0 - y) * 0.5 * r->h;
    if (cf->nearest) {
        int i = clampi((int)floor(u), 0, r->w - 1), j = clampi((int)floor(v), 0, r->h - 1);
        nearest_texel(r, r->px + ((size_t)j * r->w + i) * 4, z, tol, out);
        return;
    }
    double uu = u - 0.5, vv = v - 0.5, fu = floor(uu), fv = floor(vv);
    double ax = uu - fu, ay = vv - fv;
    int R = cf->radius, n = 2 * R + 2;
    int i0 = (int)fu - R, j0 = (int)fv - R;
    acc a = { 0 };
    plane_fast pf;
    int fast = rv->nl && r->affine;
    if (fast)
        plane_fast_init(r, rv, x, y, &pf);
    for (int l = 0; l < n; l++) {
        double wy = l == 0 ? 1.0 - ay : l == n - 1 ? ay : 1.0;
        if (wy <= 0)
            continue;
        int j = clampi(j0 + l, 0, r->h - 1);
        for (int k = 0; k < n; k++) {
            double wx = k == 0 ? 1.0 - ax : k == n - 1 ? ax : 1.0;
            if (wx <= 0)
                continue;
            int i = clampi(i0 + k, 0, r->w - 1);
            double zt = fast ? plane_depth_fast(r, &pf, i, j, rv->c, z)
                             : rv->nl ? plane_depth_single(r, i, j, rv, z) : z;
            tap(r, r->px + ((size_t)j * r->w + i) * 4, zt, tol, wx * wy, &a);
        }
    }
    finish(&a, out);
}

static const float *cube_texel(const map_ref *r, int face, double sc, double tc)
{
    int res = r->w;
    int i = clampi((int)floor((sc + 1.0) * 0.5 * res), 0, res - 1);
    int j = clampi((int)floor((tc + 1.0) * 0.5 * res), 0, res - 1);
    return r->px + (((size_t)face * res + j) * res + i) * 4;
}

static void lookup_cube(const map_ref *r, const recv *rv, const cfg *cf, hit *out)
{
    const double *pl = rv->pl;
    double ma, sc, tc;
    int f = cube_face(pl, &ma, &sc, &tc);
    memset(out, 0, sizeof *out);
    if (!(ma > 0) || !isfinite(sc) || !isfinite(tc))
        return;                 /* at the light itself */
    double tan_theta = 10.0;
    if (rv->nl && (out->ndl = facing(r, pl, rv->sl, &tan_theta)) <= 0.0) {
        backside(out);
        return;
    }
    out->has_ndl = rv->nl != NULL;
    double tol = receiver_tolerance(r, ma * r->texel[0], tan_theta, ma);
    int res = r->w;
    if (cf->nearest) {
        nearest_texel(r, cube_texel(r, f, sc, tc), ma, tol, out);
        return;
    }
    double uu = (sc + 1.0) * 0.5 * res - 0.5, vv = (tc + 1.0) * 0.5 * res - 0.5;
    double fu = floor(uu), fv = floor(vv), ax = uu - fu, ay = vv - fv;
    int R = cf->radius, n = 2 * R + 2;
    int i0 = (int)fu - R, j0 = (int)fv - R;
    acc a = { 0 };
    for (int l = 0; l < n; l++) {
        double wy = l == 0 ? 1.0 - ay : l == n - 1 ? ay : 1.0;
        if (wy <= 0)
            continue;
        int j = j0 + l;
        double tt = 2.0 * (j + 0.5) / res - 1.0;
        for (int k = 0; k < n; k++) {
            double wx = k == 0 ? 1.0 - ax : k == n - 1 ? ax : 1.0;
            if (wx <= 0)
                continue;
            int i = i0 + k;
            double st = 2.0 * (i + 0.5) / res - 1.0;
            /* the tap's texel ray; beyond the face's edge it continues
             * into the neighbouring face (seamless filtering) */
            double d[3];
            for (int q = 0; q < 3; q++)
                d[q] = CUBE_A[f][q] + st * CUBE_S[f][q] + tt * CUBE_T[f][q];
            const float *t;
            int tf = f;
            if (i >= 0 && i < res && j >= 0 && j < res) {
                t = r->px + (((size_t)f * res + j) * res + i) * 4;
            } else {
                double m2, s2, t2;
                tf = cube_face(d, &m2, &s2, &t2);
                t = cube_texel(r, tf, s2, t2);
            }
            /* the receiver's depth in the tap's face; with a normal, where
             * its plane meets the tap's ray (never deeper than itself) */
            double zt = dot3(pl, CUBE_A[tf]);
            if (rv->nl) {
                double den = dot3(rv->nl, d);
                if (fabs(den) > 1e-6 * sqrt(dot3(d, d) * dot3(rv->nl, rv->nl))) {
                    double sp = rv->c / den;
                    double zp = sp * dot3(d, CUBE_A[tf]);
                    if (sp > 0 && isfinite(zp) && zp < zt)
                        zt = zp;
                }
            }
            tap(r, t, zt, tol, wx * wy, &a);
        }
    }
    finish(&a, out);
}

/* ------------------------------------------------------------ edges */
/* Ambiguity (elm-apply --edges exact). A lookup is ambiguous, and its
 * pixel gets elm-ref's ray-cast answer, when the maps cannot tell:
 *   - the taps disagree (some pass, some fail), or empty and non-empty
 *     texels meet in its footprint (the light's view of a silhouette);
 *   - a failing tap's occluder lies within tol (receiver_tolerance: twice
 *     the largest bias, plus the quantisation) in front of the receiver
 *     (contact shadows, self-shadowing), or a passing tap saw a surface
 *     more than tol behind the receiver (the receiver is not in the map
 *     there: its own silhouette as the light sees it);
 *   - any of the above EDGE_REACH texels beyond the filter's footprint
 *     (an edge just outside it, which the bias or a sub-texel gap hides);
 *   - the geometric normal (elm-ref's facing test) and the shading normal
 *     (the lookup's) disagree about facing the light, or there is no
 *     normal; or the geometric normal of the pixel or of a neighbour is
 *     within ELM_EDGE_GRAZING (cosine) of perpendicular to the light, or a
 *     neighbour faces the other way (edge_terminator);
 *   - the pixel lies on a silhouette or crease as the camera sees it (a
 *     neighbour without geometry, off this pixel's plane or with another
 *     normal, or beyond the tile), where the rasteriser and elm-ref's
 *     primary ray may see different surfaces.
 * Outside that set every tap agrees with a margin: a lit receiver is the
 * surface every tap's texel saw (within tol), so no occluder lies between
 * it and the light along those texel rays; a shadowed one is behind an
 * occluder that every tap saw more than tol in front of it; no edge,
 * terminator or grazing light is near. The ray cast can then only disagree
 * through geometry thinner than a texel between the texel rays, which no
 * sampled map sees. Measured (test_edges, test_stress): 0 such pixels on
 * every stress case (all filters) and on ToyCar; ELM_EDGE_GRAZING 0.1 left
 * 14 on ToyCar (a grazed bumpy surface whose bumps hide in the bias), 0.15
 * none, 0.2 is the margin. The ray's origin and offset are elm-ref's
 * (ref/ref.h): its own primary hit, ELM_REF_NORMAL_OFFSET * R along the
 * geometric normal, its own triangle skipped. */
#define ELM_EDGE_GRAZING 0.2     /* cos: about 78 degrees from the normal */
#define EDGE_REACH 1            /* texels beyond the filter's own footprint */
#define EDGE_OFF_PLANE 0.25     /* |n . d| / |d| of a neighbour: about 14 degrees */
#define EDGE_CREASE 0.9         /* normals' cosine: about 25 degrees */

typedef struct edge_rec {
    uint32_t pixel, map;
    float old[3];               /* the light contribution the lookup gave */
    float full[3];              /* the light channel at lit = 1 */
    uint8_t old_mask;
} edge_rec;

typedef struct edge_list {
    pthread_mutex_t lock;
    edge_rec *recs;
    size_t count, cap;
    int oom;
} edge_list;

static void edge_append(edge_list *l, const edge_rec *r, size_t n)
{
    if (!n)
        return;
    pthread_mutex_lock(&l->lock);
    if (l->count + n > l->cap && !l->oom) {
        size_t cap = l->cap ? l->cap : 4096;
        while (cap < l->count + n)
            cap *= 2;
        edge_rec *g = realloc(l->recs, cap * sizeof *g);
        if (g) {
            l->recs = g;
            l->cap = cap;
        } else {
            l->oom = 1;
        }
    }
    if (!l->oom) {
        memcpy(l->recs + l->count, r, n * sizeof *r);
        l->count += n;
    }
    pthread_mutex_unlock(&l->lock);
}

/* ------------------------------------------------------------ shading */

typedef struct shade_job {
    const map_ref *maps;
    uint32_t map_count;
    const elm_apply_desc *desc;
    cfg cf;
    double eye[3];
    int pbr;                    /* tile[4], tile[5] hold the glTF material */
    int cam_ortho;              /* an orthographic camera: V = cam_back */
    double cam_back[3];         /* world, unit: the camera's +Z (towards it) */
    int x0, y0, w, h;           /* tile, GL (bottom-up) pixel coordinates */
    int stride;                 /* tile buffer row length (pixels) */
    float *const *tile;
    float *out;
    uint8_t *const *masks;
    atomic_int next_row;
    atomic_ullong covered;
    volatile int *cancel;
    edge_list *edges;           /* desc->edges: the ambiguous lookups */
} shade_job;

static uint8_t mask_value(const hit *h, int nearest)
{
    if (!h->covered)
        return ELM_MASK_UNCOVERED;
    if (nearest || h->lit >= 1.0)
        return h->lit > 0 ? ELM_MASK_LIT : ELM_MASK_SHADOWED;
    if (h->lit <= 0.0)
        return ELM_MASK_SHADOWED;
    int v = (int)lrint(255.0 * h->lit);
    v = v < 1 ? 1 : v > 254 ? 254 : v;
    if (v == ELM_MASK_UNCOVERED)
        v = h->lit < 128.0 / 255.0 ? 127 : 129;
    return (uint8_t)v;
}

/* --edges: 1 when pixel (x, y) of the tile lies on a silhouette or a
 * crease as the camera sees it (see "Ambiguity"). nw: its geometric
 * normal, or NULL. */
static int edge_silhouette(const shade_job *jb, int x, int y, const double *nw)
{
    if (!nw)
        return 1;
    const float *p = jb->tile[0] + ((size_t)y * jb->stride + x) * 4;
    for (int dy = -1; dy <= 1; dy++)
        for (int dx = -1; dx <= 1; dx++) {
            if (!dx && !dy)
                continue;
            int gx = jb->x0 + x + dx, gy = jb->y0 + y + dy;
            if (gx < 0 || gy < 0 || gx >= (int)jb->desc->width || gy >= (int)jb->desc->height)
                continue;       /* beyond the image: no neighbour */
            if (x + dx < 0 || y + dy < 0 || x + dx >= jb->w || y + dy >= jb->h)
                return 1;       /* in another tile: unknown */
            size_t q = ((size_t)(y + dy) * jb->stride + (x + dx)) * 4;
            const float *pn = jb->tile[0] + q, *nn = jb->tile[3] + q;
            if (!(pn[3] > 0.5f))
                return 1;
            double dv[3] = { (double)pn[0] - p[0], (double)pn[1] - p[1], (double)pn[2] - p[2] };
            double nb[3] = { nn[0], nn[1], nn[2] };
            double off = dot3(nw, dv), len2 = dot3(dv, dv), c = dot3(nw, nb), nb2 = dot3(nb, nb);
            if (off * off > EDGE_OFF_PLANE * EDGE_OFF_PLANE * len2 || !(c * c >= EDGE_CREASE * EDGE_CREASE * nb2))
                return 1;       /* off the plane, or a crease (either side) */
        }
    return 0;
}

/* --edges: 1 when a neighbour of tile pixel (x, y) faces light map r on
 * the other side than cos_g, the pixel's own facing, or grazes it (the
 * terminator as the geometric normals draw it, and grazing light: the
 * rasteriser and elm-ref's primary ray may pick either triangle there,
 * and the bias hides bumps that shadow a grazed surface). Towards the
 * light as seen from the pixel's own position pl. */
static int edge_terminator(const shade_job *jb, const map_ref *r, int x, int y, const double pl[3], double cos_g)
{
    double L[3] = { -pl[0], -pl[1], -pl[2] }, Lw[3];
    if (r->ortho) {
        L[0] = L[1] = 0.0;
        L[2] = 1.0;
    }
    for (int k = 0; k < 3; k++)
        Lw[k] = r->nmat[k] * L[0] + r->nmat[3 + k] * L[1] + r->nmat[6 + k] * L[2];
    for (int dy = -1; dy <= 1; dy++)
        for (int dx = -1; dx <= 1; dx++) {
            if ((!dx && !dy) || x + dx < 0 || y + dy < 0 || x + dx >= jb->w || y + dy >= jb->h)
                continue;       /* beyond the tile: edge_silhouette's */
            size_t q = ((size_t)(y + dy) * jb->stride + (x + dx)) * 4;
            const float *pn = jb->tile[0] + q, *nn = jb->tile[3] + q;
            if (!(pn[3] > 0.5f))
                continue;
            double n[3] = { nn[0], nn[1], nn[2] };
            if (n[0] * pn[0] + n[1] * pn[1] + n[2] * pn[2] > 0)
                for (int k = 0; k < 3; k++)
                    n[k] = -n[k];
            double c = dot3(n, Lw), len = sqrt(dot3(n, n) * dot3(Lw, Lw));
            if ((c > 0) != (cos_g > 0) || fabs(c) < ELM_EDGE_GRAZING * len)
                return 1;
        }
    return 0;
}

static void lookup(const map_ref *r, const recv *rv, const cfg *cf, hit *h)
{
    if (r->cube)
        lookup_cube(r, rv, cf, h);
    else
        lookup_single(r, rv, cf, h);
}

#define EDGE_PENDING 128

/* --edges: after a covered lookup h of map m at pixel o, adds the facing
 * and silhouette rules to h->ambiguous and queues an ambiguous lookup,
 * with the light channel it would have at lit = 1 (from a lookup 2 texels
 * wider when no tap saw the receiver). */
/* contrib: what the lookup added to the pixel; inc_k (non-NULL when the
 * pixel was lit through the incident layer): what multiplies the incident
 * light per channel (albedo * N.L * falloff, or the glTF BRDF's), and
 * amb_k the ambient term at lit = 1, so the lit answer is rebuilt the
 * same way. */
/* One covered lookup as edge_note takes it. */
typedef struct edge_lookup {
    const map_ref *r;           /* the map (index m) */
    uint32_t m;
    const recv *rv;             /* the receiver in the map's frame */
    const hit *h;               /* what the lookup found */
    int x, y, sil;              /* the pixel (row-local x), on a silhouette */
    size_t o;                   /* the pixel's index in the image */
    const double *contrib;      /* 3: what the map added */
    const double *inc_k, *amb_k;  /* 3 each: the incident path's weights (inc_k NULL: RGB path) */
} edge_lookup;

static void edge_note(shade_job *jb, const edge_lookup *lk, edge_rec *pend, size_t *np)
{
    const map_ref *r = lk->r;
    const recv *rv = lk->rv;
    const hit *h = lk->h;
    const int x = lk->x, y = lk->y, sil = lk->sil;
    const double *contrib = lk->contrib, *inc_k = lk->inc_k, *amb_k = lk->amb_k;
    const size_t o = lk->o;
    const uint32_t m = lk->m;
    int amb = h->ambiguous || sil || !rv->nl;
    if (!amb) {
        double t;
        double cg = facing(r, rv->pl, rv->nl, &t), cs = facing(r, rv->pl, rv->sl, &t);
        amb = (cg > 0) != (cs > 0) || fabs(cg) < ELM_EDGE_GRAZING || edge_terminator(jb, r, x, y, rv->pl, cg);
    }
    if (!amb) {
        hit wide;
        cfg cf = { 0, jb->cf.radius + EDGE_REACH };
        lookup(r, rv, &cf, &wide);
        amb = wide.ambiguous;
    }
    if (!amb)
        return;
    edge_rec *e = &pend[(*np)++];
    e->pixel = (uint32_t)o;
    e->map = m;
    e->old_mask = mask_value(h, jb->cf.nearest);
    hit wide = *h;
    if (inc_k ? !h->has_full_inc : !h->has_full) {
        cfg cf = { 0, jb->cf.radius + 2 };
        lookup(r, rv, &cf, &wide);
    }
    for (int k = 0; k < 3; k++) {
        e->old[k] = (float)contrib[k];
        if (inc_k)
            e->full[k] = wide.has_full_inc ? (float)(inc_k[k] * wide.full_inc[k] + amb_k[k] +
                                                     wide.full_spec[k] + wide.full_refl[k]) : 0.0f;
        else
            e->full[k] = wide.has_full ? (float)wide.full[k] : 0.0f;
    }
    if (*np == EDGE_PENDING) {
        edge_append(jb->edges, pend, *np);
        *np = 0;
    }
}

static void shade_row(shade_job *jb, int y)
{
    edge_rec pend[EDGE_PENDING];
    size_t npend = 0;
    const elm_apply_desc *d = jb->desc;
    const uint32_t W = d->width, H = d->height;
    int gy = jb->y0 + y;
    size_t out_row = (size_t)(H - 1 - (uint32_t)gy);
    const float *pos = jb->tile[0] + (size_t)y * jb->stride * 4;
    const float *alb = jb->tile[1] + (size_t)y * jb->stride * 4;
    const float *emi = jb->tile[2] + (size_t)y * jb->stride * 4;
    const float *nrm = jb->tile[3] + (size_t)y * jb->stride * 4;
    const float *pbr0 = jb->pbr ? jb->tile[4] + (size_t)y * jb->stride * 4 : NULL;
    const float *pbr1 = jb->pbr ? jb->tile[5] + (size_t)y * jb->stride * 4 : NULL;
    unsigned long long covered = 0;
    for (int x = 0; x < jb->w; x++) {
        size_t o = out_row * W + (size_t)(jb->x0 + x);
        float *dst = jb->out + o * 4;
        if (!(pos[4 * x + 3] > 0.5f)) {
            dst[0] = dst[1] = dst[2] = dst[3] = 0.0f;
            if (jb->masks)
                for (uint32_t m = 0; m < jb->map_count; m++)
                    if (jb->masks[m])
                        jb->masks[m][o] = ELM_MASK_UNCOVERED;
            continue;
        }
        covered++;
        double pw[3], nw[3], sw[3] = { alb[4 * x + 3], emi[4 * x + 3], nrm[4 * x + 3] };
        for (int k = 0; k < 3; k++) {
            pw[k] = jb->eye[k] + (double)pos[4 * x + k];
            nw[k] = nrm[4 * x + k];
        }
        int have_n = dot3(nw, nw) > 0.25;
        /* the geometric normal of the side the camera sees, and the
         * shading normal turned to the same side (sw): the side the
         * shadow test looks from. The lighting takes the shading normal
         * as glTF says: reversed where the camera sees a triangle's back
         * face by its winding (double-sided materials; pos.w 2), else as
         * interpolated (elm-ref likewise). The two differ (away: the
         * lighting normal is -sw) only where a mesh's normals oppose its
         * winding. */
        if (have_n && nw[0] * pos[4 * x] + nw[1] * pos[4 * x + 1] + nw[2] * pos[4 * x + 2] > 0)
            for (int k = 0; k < 3; k++)
                nw[k] = -nw[k];
        int have_s = have_n && dot3(sw, sw) > 0.25;
        int flip_s = have_s && dot3(sw, nw) < 0;
        const int away = have_s && flip_s != (pos[4 * x + 3] > 1.5f);
        if (flip_s)
            for (int k = 0; k < 3; k++)
                sw[k] = -sw[k];
        /* the glTF material (maps with brdf): the normal-mapped shading
         * normal, turned as sw (and reversed when away), metallic,
         * roughness, occlusion; V */
        double nm[3] = { 0, 0, 0 }, metal = 1, rough = 1, occ = 1, vw[3] = { 0, 0, 0 };
        int have_brdf = 0;
        if (pbr0 && have_n) {
            for (int k = 0; k < 3; k++)
                nm[k] = flip_s != away ? -(double)pbr0[4 * x + k] : (double)pbr0[4 * x + k];
            if (!(have_s && dot3(nm, nm) > 0.25))
                for (int k = 0; k < 3; k++)
                    nm[k] = have_s ? (away ? -sw[k] : sw[k]) : nw[k];
            elm_normalize3(nm);
            metal = pbr0[4 * x + 3];
            rough = pbr1[4 * x];
            occ = pbr1[4 * x + 1];
            if (jb->cam_ortho) {
                memcpy(vw, jb->cam_back, sizeof vw);
            } else {
                for (int k = 0; k < 3; k++)
                    vw[k] = -(double)pos[4 * x + k];
            }
            have_brdf = elm_normalize3(vw);
        }
        int sil = jb->edges ? edge_silhouette(jb, x, y, have_n ? nw : NULL) : 0;
        double acc_rgb[3] = { 0, 0, 0 };
        for (int k = 0; k < 3; k++) {
            double a = alb[4 * x + k];
            if (d->base == ELM_BASE_AMBIENT)
                acc_rgb[k] += d->ambient[k] * a;
            else if (d->base == ELM_BASE_UNLIT)
                acc_rgb[k] += a;
            acc_rgb[k] += emi[4 * x + k];
        }
        for (uint32_t m = 0; m < jb->map_count; m++) {
            const map_ref *r = &jb->maps[m];
            const double *V = r->view;
            recv rv;
            double nl[3], sl[3];
            for (int k = 0; k < 3; k++)
                rv.pl[k] = V[k] * pw[0] + V[4 + k] * pw[1] + V[8 + k] * pw[2] + V[12 + k];
            rv.nl = rv.sl = NULL;
            rv.c = 0;
            if (have_n) {
                for (int k = 0; k < 3; k++) {
                    nl[k] = r->nmat[3 * k] * nw[0] + r->nmat[3 * k + 1] * nw[1] + r->nmat[3 * k + 2] * nw[2];
                    sl[k] = r->nmat[3 * k] * sw[0] + r->nmat[3 * k + 1] * sw[1] + r->nmat[3 * k + 2] * sw[2];
                }
                rv.nl = nl;
                rv.sl = have_s ? sl : nl;
                rv.c = dot3(nl, rv.pl);
            }
            hit h;
            if (r->cube)
                lookup_cube(r, &rv, &jb->cf, &h);
            else
                lookup_single(r, &rv, &jb->cf, &h);
            double contrib[3], inc_k[3], amb_k[3] = { 0, 0, 0 };
            int use_inc = r->inc && h.has_ndl && !d->no_incident;
            if (use_inc && r->brdf && have_brdf) {
                /* a glTF map: the whole BRDF of glTF 2.0 Appendix B
                 * (elm_brdf_gltf) with the camera's material, normal and
                 * eye, lit by the incident layer from the map's light */
                double fall = r->ortho ? 1.0 : elm_range_attenuation(sqrt(dot3(rv.pl, rv.pl)), r->light_range);
                double lw[3], fd[3], fs[3], alb3[3] = { alb[4 * x], alb[4 * x + 1], alb[4 * x + 2] };
                if (r->ortho)
                    memcpy(lw, r->light_dir, sizeof lw);
                else
                    for (int k = 0; k < 3; k++)
                        lw[k] = r->light_pos[k] - pw[k];
                double ndl = elm_normalize3(lw) ? dot3(nm, lw) : 0.0;
                if (!elm_brdf_gltf(nm, vw, lw,
                                   &(elm_brdf_material){ .base_color = { alb3[0], alb3[1], alb3[2] },
                                                         .metallic = metal, .roughness = rough },
                                   fd, fs))
                    ndl = 0.0;
                for (int k = 0; k < 3; k++) {
                    inc_k[k] = ndl > 0 ? M_PI * (fd[k] + fs[k]) * ndl * fall : 0.0;
                    amb_k[k] = alb3[k] * r->ambient[k] * occ;
                    contrib[k] = inc_k[k] * h.inc[k] + amb_k[k] * h.seen + h.refl[k];   /* the environment's, as sampled */
                }
            } else if (use_inc) {
                /* the map's incident layer: the camera's own albedo and
                 * shading normal (Lambert), so neither the texture nor
                 * N.L is resampled at the map's resolution */
                double fall = r->ortho ? 1.0 : elm_range_attenuation(sqrt(dot3(rv.pl, rv.pl)), r->light_range);
                const double ndl = away ? 0.0 : h.ndl;  /* away: the light is behind the normal */
                for (int k = 0; k < 3; k++) {
                    inc_k[k] = alb[4 * x + k] * ndl * fall;
                    amb_k[k] = alb[4 * x + k] * r->ambient[k];
                    contrib[k] = inc_k[k] * h.inc[k] + alb[4 * x + k] * r->ambient[k] * h.seen + h.spec[k] + h.refl[k];
                }
            } else {
                for (int k = 0; k < 3; k++)
                    contrib[k] = h.rgb[k];
            }
            for (int k = 0; k < 3; k++)
                acc_rgb[k] += contrib[k];
            if (jb->masks && jb->masks[m])
                jb->masks[m][o] = mask_value(&h, jb->cf.nearest);
            if (jb->edges && h.covered)
                edge_note(jb, &(edge_lookup){ .r = r, .m = m, .rv = &rv, .h = &h, .x = x, .y = y, .sil = sil, .o = o,
                                              .contrib = contrib, .inc_k = use_inc ? inc_k : NULL, .amb_k = amb_k },
                          pend, &npend);
        }
        dst[0] = (float)acc_rgb[0];
        dst[1] = (float)acc_rgb[1];
        dst[2] = (float)acc_rgb[2];
        dst[3] = 1.0f;
    }
    if (jb->edges)
        edge_append(jb->edges, pend, npend);
    atomic_fetch_add(&jb->covered, covered);
}

static void *shade_worker(void *arg)
{
    shade_job *jb = arg;
    for (;;) {
        if (jb->cancel && *jb->cancel)
            break;
        int y = atomic_fetch_add(&jb->next_row, 1);
        if (y >= jb->h)
            break;
        shade_row(jb, y);
    }
    return NULL;
}

static void shade_tile(shade_job *jb, int threads)
{
    atomic_init(&jb->next_row, 0);
    if (threads > jb->h)
        threads = jb->h;
    elm_parallel_run(threads < 65 ? threads : 65, shade_worker, jb);
}

/* ------------------------------------------------------------ render */

static int edge_cmp(const void *a, const void *b)
{
    const edge_rec *x = a, *y = b;
    if (x->map != y->map)
        return x->map < y->map ? -1 : 1;
    return x->pixel < y->pixel ? -1 : x->pixel > y->pixel;
}

/* --edges: the resolver's answers for the queued lookups, map by map,
 * into the masks and the image. */
static elm_status resolve_edges(edge_list *l, const elm_apply_desc *d, const elm_log *log, uint32_t map_count,
                                float *out, uint8_t *const *masks, elm_apply_stats *st)
{
    if (l->oom) {
        elm_logf(log, 0, "out of memory for the list of ambiguous pixels");
        return ELM_ERR_OUT_OF_MEMORY;
    }
    qsort(l->recs, l->count, sizeof *l->recs, edge_cmp);
    uint32_t *px = malloc((l->count ? l->count : 1) * sizeof *px);
    uint8_t *ans = malloc(l->count ? l->count : 1);
    if (!px || !ans) {
        free(px);
        free(ans);
        elm_logf(log, 0, "out of memory for the list of ambiguous pixels");
        return ELM_ERR_OUT_OF_MEMORY;
    }
    elm_status rc = ELM_OK;
    double t0 = now();
    for (size_t i = 0; i < l->count && rc == ELM_OK;) {
        uint32_t m = l->recs[i].map;
        size_t j = i;
        for (; j < l->count && l->recs[j].map == m; j++)
            px[j - i] = l->recs[j].pixel;
        uint64_t rays = 0;
        memset(ans, ELM_MASK_UNCOVERED, j - i);
        if (m < map_count)
            rc = d->edges->resolve(d->edges->user, d, m, px, j - i, ans, &rays);
        st->edge_rays += rays;
        for (size_t q = i; q < j && rc == ELM_OK; q++) {
            const edge_rec *e = &l->recs[q];
            uint8_t a = ans[q - i];
            if (a != ELM_MASK_LIT && a != ELM_MASK_SHADOWED)
                continue;       /* no answer: the map's result stays */
            st->edge_pixels++;
            st->edge_changed += (a == ELM_MASK_LIT) != (e->old_mask > 128 && e->old_mask != ELM_MASK_UNCOVERED);
            float *dst = out + 4 * (size_t)e->pixel;
            for (int k = 0; k < 3; k++)
                dst[k] += (a == ELM_MASK_LIT ? e->full[k] : 0.0f) - e->old[k];
            if (masks && masks[m])
                masks[m][e->pixel] = a;
        }
        i = j;
    }
    st->edges += now() - t0;
    free(px);
    free(ans);
    return rc;
}

static int finite_n(const double *v, int n)
{
    for (int i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return 0;
    return 1;
}

/* A map read back from an integer (PNG) file holds A = q / (2^bits - 1)
 * exactly (as float): returns that step (1/255 or 1/65535), else 0. Only
 * texels strictly between 0 and 1 count; one misfit settles it. */
static double integer_step(const elm_map *m)
{
    static const double steps[2] = { 255.0, 65535.0 };
    size_t n = (size_t)m->width * m->height;
    for (int s = 0; s < 2; s++) {
        size_t seen = 0, k;
        for (k = 0; k < n; k++) {
            float a = m->pixels[4 * k + 3];
            if (a == m->empty_value || !(a > 0.0f && a < 1.0f))
                continue;
            double q = rint((double)a * steps[s]);
            if ((float)(q / steps[s]) != a)
                break;
            seen++;
        }
        if (k == n && seen)
            return 1.0 / steps[s];
    }
    return 0.0;
}

static elm_status prepare_map(const elm_log *log, uint32_t index, const elm_map *m, double step, map_ref *r)
{
    memset(r, 0, sizeof *r);
    if (!m || !m->pixels || !m->width || !m->height) {
        elm_logf(log, 0, "maps[%u]: no pixels", index);
        return ELM_ERR_INVALID_ARGUMENT;
    }
    if (m->layout == ELM_LAYOUT_CUBE) {
        if ((uint64_t)m->width * 6 != m->height) {
            elm_logf(log, 0, "maps[%u]: a cube map must be W x 6W, not %ux%u", index, m->width, m->height);
            return ELM_ERR_INVALID_ARGUMENT;
        }
        r->cube = 1;
    } else if (m->layout != ELM_LAYOUT_SINGLE) {
        elm_logf(log, 0, "maps[%u]: unknown layout", index);
        return ELM_ERR_INVALID_ARGUMENT;
    }
    if (m->width > (1u << 20) || m->height > (1u << 23)) {
        elm_logf(log, 0, "maps[%u]: %ux%u is too large", index, m->width, m->height);
        return ELM_ERR_INVALID_ARGUMENT;
    }
    if (!finite_n(m->view, 16) || !finite_n(m->proj, 16) || !isfinite(m->near_plane) ||
        !isfinite(m->far_plane) || !(m->far_plane > m->near_plane)) {
        elm_logf(log, 0, "maps[%u]: invalid matrices or depth range", index);
        return ELM_ERR_INVALID_ARGUMENT;
    }
    r->px = m->pixels;
    r->inc = m->incident;
    /* glTF maps with the incident layer: the camera evaluates the whole
     * BRDF with its own material (shade_row), so their specular layer is
     * not looked up; the paper's model adds its layer as sampled. Only
     * the incident path uses either: RGB holds both lobes. */
    r->brdf = m->incident && m->camera.model == ELM_MODEL_GLTF;
    r->spec = m->incident && m->camera.model == ELM_MODEL_PAPER ? m->specular : NULL;
    r->refl = m->incident ? m->reflection : NULL;  /* every incident path adds it as sampled: RGB holds it */
    r->light_range = isfinite(m->light_range) && m->light_range > 0 ? m->light_range : 0.0;
    for (int k = 0; k < 3; k++)
        r->ambient[k] = isfinite(m->ambient[k]) ? m->ambient[k] : 0.0;
    r->w = (int)m->width;
    r->h = r->cube ? (int)m->width : (int)m->height;
    memcpy(r->view, m->view, sizeof r->view);
    memcpy(r->proj, m->proj, sizeof r->proj);
    if (!r->cube && !elm_mat4_invert(m->proj, r->inv_proj)) {
        elm_logf(log, 0, "maps[%u]: the projection matrix is singular", index);
        return ELM_ERR_INVALID_ARGUMENT;
    }
    /* normal matrix: inverse transpose of the view's 3x3 = cofactors / det */
    const double *v = m->view;
    double a = v[0], b = v[4], c = v[8], d = v[1], e = v[5], f = v[9], g = v[2], h = v[6], i = v[10];
    double A = e * i - f * h, B = -(d * i - f * g), C = d * h - e * g;
    double D = -(b * i - c * h), E = a * i - c * g, F = -(a * h - b * g);
    double G = b * f - c * e, Hc = -(a * f - c * d), I = a * e - b * d;
    double det = a * A + b * B + c * C;
    if (!(fabs(det) > 1e-300)) {
        elm_logf(log, 0, "maps[%u]: the view matrix is singular", index);
        return ELM_ERR_INVALID_ARGUMENT;
    }
    /* row-major: n_light[row] = sum_col nmat[row*3+col] * n_world[col];
     * the inverse transpose's (row, col) is cofactor(row, col) / det */
    const double cof[9] = { A, B, C, D, E, F, G, Hc, I };
    for (int k = 0; k < 9; k++)
        r->nmat[k] = cof[k] / det;
    /* the light in world space: the view's origin, and (orthographic maps)
     * the direction of the light frame's +Z */
    double vinv[16];
    if (!elm_mat4_invert(m->view, vinv)) {
        elm_logf(log, 0, "maps[%u]: the view matrix is singular", index);
        return ELM_ERR_INVALID_ARGUMENT;
    }
    double dl = sqrt(vinv[8] * vinv[8] + vinv[9] * vinv[9] + vinv[10] * vinv[10]);
    for (int k = 0; k < 3; k++) {
        r->light_pos[k] = vinv[12 + k];
        r->light_dir[k] = dl > 0 ? vinv[8 + k] / dl : 0.0;
    }
    r->farp = m->far_plane;
    r->range = m->far_plane - m->near_plane;
    r->inv_range = 1.0 / r->range;
    r->empty = m->empty_value;
    r->bias_c = fmax(0.0, m->bias_constant);
    r->bias_s = fmax(0.0, m->bias_slope);
    r->bias_a = fmax(0.0, m->bias_absolute);
    if (r->cube) {
        r->texel[0] = r->texel[1] = 2.0 / r->w;
    } else {
        /* orthographic: clip w does not depend on z */
        r->ortho = m->proj[3] == 0 && m->proj[7] == 0 && m->proj[11] == 0;
        r->texel[0] = 2.0 / (r->w * fmax(fabs(m->proj[0]), 1e-300));
        r->texel[1] = 2.0 / (r->h * fmax(fabs(m->proj[5]), 1e-300));
    }
    r->quant = step * r->range;
    if (!r->cube) {
        const double *iv = r->inv_proj;
        double wo = iv[15] - iv[11], we = iv[15] + iv[11];
        if (iv[3] == 0 && iv[7] == 0 && fabs(wo) > 1e-300 && fabs(we) > 1e-300) {
            r->affine = 1;
            for (int q = 0; q < 3; q++) {
                double c0 = iv[q], c1 = iv[4 + q], c2 = iv[8 + q], c3 = iv[12 + q];
                r->oc[0][q] = (c3 - c2) / wo;
                r->oc[1][q] = c0 / wo;
                r->oc[2][q] = c1 / wo;
                r->dc[0][q] = (c3 + c2) / we - r->oc[0][q];
                r->dc[1][q] = c0 / we - r->oc[1][q];
                r->dc[2][q] = c1 / we - r->oc[2][q];
            }
        }
    }
    return ELM_OK;
}

/* The identity of a map for map_slot: its addresses, size, matrices and
 * 1024 texels spread over it (and 256 of its incident layer), FNV-1a. */
static uint64_t map_key(const elm_map *m)
{
    uint64_t h = 1469598103934665603ull;
#define MIX(ptr, bytes)                                                        \
    do {                                                                       \
        const unsigned char *b_ = (const unsigned char *)(ptr);                \
        for (size_t q_ = 0; q_ < (size_t)(bytes); q_++)                        \
            h = (h ^ b_[q_]) * 1099511628211ull;                               \
    } while (0)
    const void *ptrs[3] = { m, m->pixels, m->incident };
    MIX(ptrs, sizeof ptrs);
    MIX(&m->layout, sizeof m->layout);
    MIX(&m->width, sizeof m->width);
    MIX(&m->height, sizeof m->height);
    MIX(&m->near_plane, sizeof m->near_plane);
    MIX(&m->far_plane, sizeof m->far_plane);
    MIX(m->view, sizeof m->view);
    MIX(m->proj, sizeof m->proj);
    MIX(&m->empty_value, sizeof m->empty_value);
    size_t n = (size_t)m->width * m->height;
    for (size_t k = 0; k < 1024; k++)
        MIX(m->pixels + 4 * (k * (n - 1) / 1023), 4 * sizeof(float));
    for (size_t k = 0; m->incident && k < 256; k++)
        MIX(m->incident + 3 * (k * (n - 1) / 255), 3 * sizeof(float));
#undef MIX
    return h;
}

/* The slots of this render's maps: those of the last render reused where
 * the map is the same, the rest released. */
static elm_status update_slots(elm_final_pass *p, const elm_map *const *maps, uint32_t n)
{
    map_slot *ns = calloc(n ? n : 1, sizeof *ns);
    if (!ns)
        return ELM_ERR_OUT_OF_MEMORY;
    for (uint32_t m = 0; m < n; m++) {
        uint64_t key = map_key(maps[m]);
        uint32_t k = 0;
        for (; k < p->slot_count; k++)
            if (p->slots[k].map == maps[m] && p->slots[k].key == key)
                break;
        if (k < p->slot_count) {
            ns[m] = p->slots[k];
            p->slots[k].map = NULL;     /* taken */
            memset(p->slots[k].tex, 0, sizeof p->slots[k].tex);
        } else {
            ns[m].map = maps[m];
            ns[m].key = key;
            ns[m].step = integer_step(maps[m]);
        }
    }
    for (uint32_t k = 0; k < p->slot_count; k++)
        elm_gl.DeleteTextures(MAP_LAYERS, p->slots[k].tex);
    free(p->slots);
    p->slots = ns;
    p->slot_count = n;
    return ELM_OK;
}

/* 1 when a light channel or incident value is so large (> 1e30) that
 * float sums of the PCF taps could overflow, where double sums do not. */
static int past_float(const elm_map *m)
{
    size_t n = (size_t)m->width * m->height;
    for (size_t k = 0; k < n; k++)
        for (int c = 0; c < 3; c++)
            if (fabsf(m->pixels[4 * k + c]) > 1e30f || (m->incident && fabsf(m->incident[3 * k + c]) > 1e30f))
                return 1;
    return 0;
}

/* Whether this render shades on the GPU: 1 yes, 0 exact path, or an error
 * (desc->shade = ELM_SHADE_GPU and the GPU cannot). Uploads the maps. */
static int choose_gpu(elm_final_pass *p, const map_ref *refs, uint32_t map_count, const elm_apply_desc *desc,
                      const elm_log *log, elm_status *rc)
{
    *rc = ELM_OK;
    if (desc->shade == ELM_SHADE_EXACT)
        return 0;
    char why[160] = "";
    const char *gl = (const char *)elm_gl.GetString(GL_RENDERER);
    if (desc->edges)
        snprintf(why, sizeof why, "the ambiguous pixels of exact edges come from the exact path");
    else if (desc->shade == ELM_SHADE_DEFAULT && gl && (strstr(gl, "llvmpipe") || strstr(gl, "softpipe")))
        /* a CPU rasteriser: the shader runs on the same CPUs, slower than
         * the C code (results/gpu-shade.md), and pays texture copies */
        snprintf(why, sizeof why, "%.40s rasterises on the CPU, where the exact path is faster (--shade gpu forces "
                 "the shader)", gl);
    GLint max_tex = 0;
    elm_gl.GetIntegerv(GL_MAX_TEXTURE_SIZE, &max_tex);
    for (uint32_t m = 0; m < map_count && !why[0]; m++) {
        const char *w = elm_shade_gpu_unsupported(&refs[m], max_tex);
        map_slot *sl = &p->slots[m];
        if (!w && !sl->too_big)
            sl->too_big = past_float(sl->map) ? 1 : -1;
        if (!w && sl->too_big > 0)
            w = "it holds values past 1e30, where float sums could overflow";
        if (w)
            snprintf(why, sizeof why, "maps[%u]: %s", m, w);
    }
    if (!why[0] && !p->shade && !p->shade_failed) {
        elm_status st = elm_shade_gpu_create(log, &p->shade);
        if (st == ELM_ERR_OUT_OF_MEMORY) {
            *rc = st;
            return 0;
        }
        p->shade_failed = st != ELM_OK;
    }
    if (!why[0] && !p->shade)
        snprintf(why, sizeof why, "the shading programs do not compile");
    for (uint32_t m = 0; m < map_count && !why[0]; m++) {
        map_slot *sl = &p->slots[m];
        if (!sl->uploaded)
            sl->uploaded = elm_shade_gpu_upload(&refs[m], sl->tex, log) == ELM_OK ? 1 : -1;
        if (sl->uploaded < 0)
            snprintf(why, sizeof why, "maps[%u]: OpenGL has no room for its float textures", m);
    }
    if (!why[0])
        return 1;
    if (desc->shade == ELM_SHADE_GPU) {
        elm_logf(log, 0, "final pass: cannot shade on the GPU: %s", why);
        *rc = ELM_ERR_UNSUPPORTED;
    } else if (strcmp(why, p->exact_why) != 0) {   /* once per pass, not per camera */
        elm_logf(log, 3, "final pass: exact (CPU) shading: %s", why);
        snprintf(p->exact_why, sizeof p->exact_why, "%s", why);
    }
    return 0;
}

/* The sphere of the range against the planes of proj * view (Gribb and
 * Hartmann; a degenerate one, the far plane of an infinite projection, is
 * passed over). Beyond its range a light adds exactly nothing (the range
 * window is 0 there, and with it the light channel, incident, specular and
 * reflection layers). Conservative: a sphere near a frustum corner may
 * pass. */
int elm_light_reaches_view(const double light_pos[3], double range, int directional, const double ambient[3],
                           const double view[16], const double proj[16])
{
    if (directional || !(range > 0) || !isfinite(range) || ambient[0] != 0 || ambient[1] != 0 || ambient[2] != 0)
        return 1;
    double c[16];
    elm_mat4_mul(proj, view, c);
    for (int k = 0; k < 6; k++) {
        /* row 3 +- row k/2 of the column-major clip matrix */
        const int row = k / 2;
        const double sgn = k % 2 ? -1.0 : 1.0;
        double pl[4];
        for (int j = 0; j < 4; j++)
            pl[j] = c[j * 4 + 3] + sgn * c[j * 4 + row];
        double n = sqrt(pl[0] * pl[0] + pl[1] * pl[1] + pl[2] * pl[2]);
        if (!(n > 1e-12) || !isfinite(n))
            continue;
        double d = (pl[0] * light_pos[0] + pl[1] * light_pos[1] + pl[2] * light_pos[2] + pl[3]) / n;
        if (d < -range)
            return 0;
    }
    return 1;
}

static int light_reaches(const map_ref *r, const double view[16], const double proj[16])
{
    return elm_light_reaches_view(r->light_pos, r->light_range, r->ortho, r->ambient, view, proj);
}

elm_status elm_final_pass_render(elm_final_pass *p, const elm_apply_desc *desc, volatile int *cancel,
                                 elm_apply_stats *stats, float *out_pixels, uint8_t *const *out_masks)
{
    elm_apply_stats st;
    memset(&st, 0, sizeof st);
    if (stats)
        *stats = st;
    if (!p || !desc || !out_pixels || (desc->map_count && !desc->maps))
        return ELM_ERR_INVALID_ARGUMENT;
    const elm_map *const *maps = desc->maps;
    uint32_t map_count = desc->map_count;
    const elm_log *log = desc->log.fn ? &desc->log : &p->log;
    if (desc->width < 1 || desc->height < 1 || desc->width > ELM_APPLY_MAX_SIZE ||
        desc->height > ELM_APPLY_MAX_SIZE) {
        elm_logf(log, 0, "image size %ux%u: need 1..%d each", desc->width, desc->height, ELM_APPLY_MAX_SIZE);
        return ELM_ERR_INVALID_ARGUMENT;
    }
    if (desc->filter == ELM_SHADOW_PCF && desc->pcf_radius > ELM_PCF_MAX_RADIUS) {
        elm_logf(log, 0, "PCF radius %u exceeds %d", desc->pcf_radius, ELM_PCF_MAX_RADIUS);
        return ELM_ERR_INVALID_ARGUMENT;
    }
    if ((unsigned)desc->filter > ELM_SHADOW_PCF || (unsigned)desc->base > ELM_BASE_UNLIT ||
        (unsigned)desc->shade > ELM_SHADE_EXACT) {
        elm_logf(log, 0, "unknown filter, base or shading mode");
        return ELM_ERR_INVALID_ARGUMENT;
    }
    double inv_view[16];
    if (!finite_n(desc->view, 16) || !finite_n(desc->proj, 16) || !elm_mat4_invert(desc->view, inv_view)) {
        elm_logf(log, 0, "camera: view or projection matrix is not finite or not invertible");
        return ELM_ERR_INVALID_ARGUMENT;
    }
    map_ref *refs = calloc(map_count ? map_count : 1, sizeof *refs);
    GLuint *tex = calloc(map_count ? map_count : 1, MAP_LAYERS * sizeof *tex);
    if (!refs || !tex) {
        free(refs);
        free(tex);
        return ELM_ERR_OUT_OF_MEMORY;
    }
    elm_status rc = ELM_OK;
    for (uint32_t m = 0; m < map_count && rc == ELM_OK; m++)
        rc = prepare_map(log, m, maps[m], 0.0, &refs[m]);
    /* Maps whose light reaches nothing this camera sees add nothing: left
     * out (not when masks or the edge resolver want every map). */
    const elm_map **reach = NULL;
    if (rc == ELM_OK && !out_masks && !desc->edges && map_count &&
        (reach = malloc(map_count * sizeof *reach)) != NULL) {
        uint32_t n = 0;
        for (uint32_t m = 0; m < map_count; m++) {
            if (!light_reaches(&refs[m], desc->view, desc->proj)) {
                elm_logf(log, 2, "map %u (light at %.6g, %.6g, %.6g, range %.6g): its light reaches nothing "
                         "the camera sees: left out", m, refs[m].light_pos[0], refs[m].light_pos[1],
                         refs[m].light_pos[2], refs[m].light_range);
                continue;
            }
            reach[n] = maps[m];
            refs[n] = refs[m];
            n++;
        }
        st.maps_skipped = map_count - n;
        maps = reach;
        map_count = n;
    }
    double t_maps = now();
    if (rc == ELM_OK)
        rc = update_slots(p, maps, map_count);
    int gpu = 0;
    if (rc == ELM_OK) {
        for (uint32_t m = 0; m < map_count; m++)
            refs[m].quant = p->slots[m].step * refs[m].range;
        gpu = choose_gpu(p, refs, map_count, desc, log, &rc);
    }
    /* what the pass derives from the maps (the depth-step scan, their
     * textures), when not kept from the last render */
    st.upload = now() - t_maps;
    if (rc != ELM_OK) {
        free(refs);
        free(reach);
        free(tex);
        return rc;
    }
    for (uint32_t m = 0; m < map_count && gpu; m++)
        memcpy(tex + (size_t)m * MAP_LAYERS, p->slots[m].tex, sizeof p->slots[m].tex);
    st.shade_path = gpu ? ELM_SHADE_GPU : ELM_SHADE_EXACT;
    double eye[3] = { inv_view[12], inv_view[13], inv_view[14] };
    /* glTF maps with the incident layer need the camera's material: the
     * G-buffer's targets 4 and 5 */
    p->pbr = 0;
    for (uint32_t m = 0; m < map_count && !desc->no_incident; m++)
        p->pbr |= refs[m].brdf;
    if (p->pbr)
        rc = elm_gpu_scene_upload_extras(&p->gpu, p->scene, log);
    if (rc != ELM_OK) {
        free(refs);
        free(reach);
        free(tex);
        return rc;
    }
    const int natt = p->pbr ? PBR_ATTACHMENTS : ATTACHMENTS;

    /* Reversed-Z with zero-to-one clip depth: z' = (w - z) / 2 maps the
     * near plane to 1 and the far plane (or infinity) to 0. */
    double rproj[16];
    memcpy(rproj, desc->proj, sizeof rproj);
    for (int c = 0; c < 4; c++)
        rproj[c * 4 + 2] = 0.5 * (desc->proj[c * 4 + 3] - desc->proj[c * 4 + 2]);

    int W = (int)desc->width, H = (int)desc->height;
    int tw = W < TILE_MAX ? W : TILE_MAX, th = H < TILE_MAX ? H : TILE_MAX;
    double t_setup = now();
    rc = ensure_fbo(p, tw, th);
    if (rc == ELM_OK && p->pbr)
        rc = ensure_pbr_targets(p);
    st.setup = now() - t_setup;
    if (rc != ELM_OK) {
        free(refs);
        free(reach);
        free(tex);
        return rc;
    }
    elm_gl.ClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE);
    elm_gl.Disable(GL_SCISSOR_TEST);

    shade_job jb;
    memset(&jb, 0, sizeof jb);
    jb.maps = refs;
    jb.map_count = map_count;
    jb.desc = desc;
    jb.cf.nearest = desc->filter == ELM_SHADOW_NEAREST;
    /* Default pcf:0 (2x2): the Pareto sweep (results/) found it dominates
     * radius 1 everywhere: the same mask error, 20-50% less radiance error
     * (radius 1 also blurs the light channel), and faster. */
    jb.cf.radius = desc->filter == ELM_SHADOW_PCF ? (int)desc->pcf_radius : 0;
    memcpy(jb.eye, eye, sizeof jb.eye);
    jb.pbr = p->pbr;
    jb.cam_ortho = desc->proj[3] == 0 && desc->proj[7] == 0 && desc->proj[11] == 0;
    for (int k = 0; k < 3; k++)
        jb.cam_back[k] = inv_view[8 + k];
    elm_normalize3(jb.cam_back);
    jb.stride = 0;
    jb.tile = p->tile;
    jb.out = out_pixels;
    jb.masks = out_masks;
    jb.cancel = cancel;
    atomic_init(&jb.covered, 0);
    uint64_t gpu_covered = 0;
    int threads = elm_threads_resolve(desc->threads);
    if (threads > 64)
        threads = 64;

    edge_list edges;
    memset(&edges, 0, sizeof edges);
    if (desc->edges) {
        pthread_mutex_init(&edges.lock, NULL);
        jb.edges = &edges;
    }

    uint64_t units = (uint64_t)((H + th - 1) / th) * (uint64_t)((W + tw - 1) / tw), units_done = 0;
    for (int y0 = 0; y0 < H && rc == ELM_OK; y0 += th)
        for (int x0 = 0; x0 < W && rc == ELM_OK; x0 += tw) {
            int w = W - x0 < tw ? W - x0 : tw, h = H - y0 < th ? H - y0 : th;
            double nx0 = 2.0 * x0 / W - 1.0, nx1 = 2.0 * (x0 + w) / W - 1.0;
            double ny0 = 2.0 * y0 / H - 1.0, ny1 = 2.0 * (y0 + h) / H - 1.0;
            double narrow[16], tproj[16];
            elm_mat4_identity(narrow);
            narrow[0] = 2.0 / (nx1 - nx0);
            narrow[12] = -(nx1 + nx0) / (nx1 - nx0);
            narrow[5] = 2.0 / (ny1 - ny0);
            narrow[13] = -(ny1 + ny0) / (ny1 - ny0);
            elm_mat4_mul(narrow, rproj, tproj);

            double t0 = now();
            elm_gl.BindFramebuffer(GL_FRAMEBUFFER, p->fbo);
            elm_gl.Disable(GL_BLEND);
            elm_gl.Enable(GL_DEPTH_TEST);
            elm_gl.DepthFunc(GL_GREATER);
            elm_gl.DepthMask(GL_TRUE);
            elm_gl.Viewport(0, 0, w, h);
            const float zero4[4] = { 0, 0, 0, 0 }, zero = 0.0f;
            const GLenum bufs[PBR_ATTACHMENTS] = { GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, GL_COLOR_ATTACHMENT2,
                                                   GL_COLOR_ATTACHMENT3, GL_COLOR_ATTACHMENT4, GL_COLOR_ATTACHMENT5 };
            elm_gl.DrawBuffers(natt, bufs);
            for (int a = 0; a < natt; a++)
                elm_gl.ClearBufferfv(GL_COLOR, a, zero4);
            elm_gl.ClearBufferfv(GL_DEPTH, 0, &zero);
            rc = draw_scene(p, desc->view, tproj, eye, cancel, &st);
            if (rc != ELM_OK)
                break;
            elm_gl.Finish();
            double t1 = now();
            st.render += t1 - t0;
            if (gpu) {
                shade_tile_in in = { .refs = refs, .tex = tex, .map_count = map_count, .desc = desc, .cf = jb.cf,
                                     .eye = { eye[0], eye[1], eye[2] }, .x0 = x0, .y0 = y0, .w = w, .h = h,
                                     .gbuf = p->color, .pbr = p->pbr, .cam_ortho = jb.cam_ortho,
                                     .cam_back = { jb.cam_back[0], jb.cam_back[1], jb.cam_back[2] },
                                     .out = out_pixels, .masks = out_masks };
                rc = elm_shade_gpu_tile(p->shade, &in, &gpu_covered, &st.shade, &st.readback, log);
                if (rc != ELM_OK)
                    break;
            } else {
                /* Read back and shade a band of rows at a time: the host
                 * copy stays small and warm (fresh pages cost more than
                 * the copy here). Exact edges look at the neighbours of
                 * a pixel within its tile: there the band is the tile. */
                const int band = desc->edges || h < SHADE_BAND ? h : SHADE_BAND;
                rc = ensure_tile_buffers(p, natt, w, band);
                if (rc != ELM_OK)
                    break;
                elm_gl.PixelStorei(GL_PACK_ALIGNMENT, 4);
                jb.x0 = x0;
                jb.w = w;
                jb.stride = w;
                for (int r0 = 0; r0 < h && rc == ELM_OK; r0 += band) {
                    const int bh = h - r0 < band ? h - r0 : band;
                    double t2 = now();
                    for (int a = 0; a < natt; a++) {
                        elm_gl.ReadBuffer(GL_COLOR_ATTACHMENT0 + (GLenum)a);
                        elm_gl.ReadPixels(0, r0, w, bh, GL_RGBA, GL_FLOAT, p->tile[a]);
                    }
                    GLenum e = elm_gl.GetError();
                    if (e != GL_NO_ERROR) {
                        elm_logf(log, 0, "GL error 0x%x while rendering the camera image", e);
                        rc = ELM_ERR_GL;
                        break;
                    }
                    double t3 = now();
                    st.readback += t3 - t2;
                    jb.y0 = y0 + r0;
                    jb.h = bh;
                    shade_tile(&jb, threads);
                    st.shade += now() - t3;
                }
                if (rc != ELM_OK)
                    break;
            }
            if (desc->progress.fn)
                desc->progress.fn(desc->progress.user, ++units_done, units);
            if (cancel && *cancel)
                rc = ELM_ERR_INTERRUPTED;
        }
    st.covered_pixels = atomic_load(&jb.covered) + gpu_covered;
    if (desc->edges) {
        if (rc == ELM_OK)
            rc = resolve_edges(&edges, desc, log, map_count, out_pixels, out_masks, &st);
        pthread_mutex_destroy(&edges.lock);
        free(edges.recs);
    }
    free(refs);
    free(reach);
    free(tex);
    if (stats)
        *stats = st;
    return rc;
}

elm_status elm_apply_run(elm_context *ctx, const elm_scene *scene, const elm_apply_desc *desc,
                         volatile int *cancel, elm_apply_stats *stats, float *out_pixels,
                         uint8_t *const *out_masks)
{
    if (!desc)
        return ELM_ERR_INVALID_ARGUMENT;
    double t0 = now();
    elm_final_pass *p = NULL;
    elm_status rc = elm_final_pass_create(ctx, scene, &desc->log, &p);
    if (rc != ELM_OK)
        return rc;
    double upload = now() - t0;
    rc = elm_final_pass_render(p, desc, cancel, stats, out_pixels, out_masks);
    if (stats)
        stats->upload += upload;
    elm_final_pass_destroy(p);
    return rc;
}
