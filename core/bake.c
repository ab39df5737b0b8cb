/* bake.c - the generation pass: the scene rendered from the light into a
 * float light channel and a linear depth, encoded as the paper's fog factor.
 *
 * Per light: for each face (1, or 6 for a cube) and each tile of the map
 * (maps larger than the FBO are rendered in tiles by narrowing the
 * projection, so any resolution up to 16384 works with one reusable FBO),
 * draw every primitive whose world box touches the tile's frustum. The
 * fragment shader writes one RGBA32F target: RGB = the light channel's
 * radiance, A = z + bias (z = eye-plane distance, bias per texel), with a
 * reversed-Z float depth buffer for visibility. Tiles are read back
 * straight into the map. Near/far are then fitted to the covered texels on
 * the CPU (near = the smallest z + bias: any receiver nearer than that has
 * f > 1 and is lit anyway) and A is encoded as
 *   f = (far - bias - z) / (far - near).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "context.h"
#include "gpu.h"

#define TILE_MAX 2048
#define EMPTY_FLOAT (-1.0f)

/* Shader variants, chosen per draw; each compiled when first used. A
 * view-independent (Lambert) bake uses only VAR_TEX, VAR_MASK,
 * VAR_DIRECTIONAL and the cookie bits (the light's elm_cookie_type times
 * VAR_COOKIE: bits 3-4), unchanged; camera-aware bakes add VAR_VIEW and,
 * per material, the texture bits. */
enum { VAR_TEX = 1, VAR_MASK = 2, VAR_DIRECTIONAL = 4, VAR_COOKIE = 8, VAR_VIEW = 32, VAR_MR = 64, VAR_NRM = 128,
       VAR_OCC = 256, VAR_COUNT = 512 };

/* The view-independent part of the last camera-aware bake (shared with
 * elm_context_share_views): for the same scene, light and parameters but
 * another camera only the view pass runs. Per texel, in the order the
 * tiles were read back (GL rows, before the flip): the G-buffer (4 x RGBA)
 * and the incident layer. */
typedef struct view_cache {
    int valid;
    const elm_scene *scene;
    elm_light light;
    elm_bake_params params;     /* camera zeroed */
    size_t texels;
    float *g[4], *incident;
    uint8_t *tile_drawn;        /* per face and tile */
    uint64_t triangles_drawn, triangles_culled;
    char camera[ELM_CAMERA_NAME_MAX];   /* the camera that rendered it */
} view_cache;

#define VIEW_CACHE_MAX ((size_t)1 << 30)   /* bytes: larger maps render it per camera */

static void view_cache_release(view_cache *v)
{
    for (int k = 0; k < 4; k++)
        elm_big_free(v->g[k]);
    elm_big_free(v->incident);
    free(v->tile_drawn);
    memset(v, 0, sizeof *v);
}

typedef struct program {
    GLuint id;
    GLint u_mvp, u_mv, u_nmat, u_light_rgb, u_ambient, u_spot_dir, u_spot_scale, u_spot_offset,
        u_spot, u_range, u_base_color, u_tex, u_uvxf, u_texcoord, u_cutoff, u_wscale, u_wconst,
        u_bias_c, u_bias_s, u_bias_a, u_cookie, u_cookie_cube, u_cookie_xf, u_cookie_k, u_cookie_scale;
    /* VAR_VIEW */
    GLint u_cam, u_model, u_metallic, u_roughness, u_mr_tex, u_mr_uvxf, u_mr_texcoord, u_nrm_tex, u_nrm_uvxf,
        u_nrm_texcoord, u_nrm_scale, u_occ_tex, u_occ_uvxf, u_occ_texcoord, u_occ_strength;
} program;

struct elm_context {
    elm_log log;
    elm_progress progress;
    elm_glctx *gl;              /* context.c */
    elm_gpu_scene gpu;          /* the uploaded scene */
    GLuint fbo, color_tex, incident_tex, depth_rb;
    /* camera-aware bakes only: the light-space G-buffer (attachments 2-5
     * of fbo) and the view pass's framebuffer (light, diffuse, specular,
     * and reflection, attachment 3, for bakes with an environment: created
     * by the first such bake) */
    GLuint gbuf_tex[4], view_fbo, view_tex[4];
    int fbo_size;
    program programs[VAR_COUNT];
    /* the view pass: [directional + 2 * environment] */
    GLuint view_prog[4];
    GLuint view_vao;            /* its full-screen triangle (no attributes) */
    GLint vu_cam[4], vu_model[4], vu_ambient[4];
    /* with an environment: the reflection's space and the light's cone and
     * range (the reflection is zero where the light does not see) */
    GLint vu_env_xf[4], vu_env_nxf[4], vu_env_rot[4], vu_env_eye[4], vu_env_maxlod[4], vu_spot_dir[4],
        vu_spot_scale[4], vu_spot_offset[4], vu_spot[4], vu_range[4];
    int share_views;            /* elm_context_share_views */
    view_cache vc;
};

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

elm_status elm_context_create(const elm_context_desc *desc, elm_context **out_ctx)
{
    static const elm_context_desc zero;
    if (!desc)
        desc = &zero;
    *out_ctx = NULL;
    elm_context *c = calloc(1, sizeof *c);
    if (!c)
        return ELM_ERR_OUT_OF_MEMORY;
    c->log = desc->log;
    c->progress = desc->progress;
    elm_status st = elm_glctx_create(desc->gl, ELM_GLCTX_CORE45, desc->threads, &c->log, &c->gl);
    if (st != ELM_OK) {
        free(c);
        return st;
    }
    elm_logf(&c->log, 3, "GL: %s, %s, %s", elm_glctx_describe(c->gl), (const char *)elm_gl.GetString(GL_RENDERER),
             (const char *)elm_gl.GetString(GL_VERSION));
    *out_ctx = c;
    return ELM_OK;
}

void elm_context_destroy(elm_context *c)
{
    if (!c)
        return;
    elm_glctx_make_current(c->gl);
    elm_gpu_scene_release(&c->gpu);
    for (int i = 0; i < VAR_COUNT; i++)
        if (c->programs[i].id)
            elm_gl.DeleteProgram(c->programs[i].id);
    if (c->fbo) {
        elm_gl.DeleteFramebuffers(1, &c->fbo);
        elm_gl.DeleteTextures(1, &c->color_tex);
        elm_gl.DeleteTextures(1, &c->incident_tex);
        elm_gl.DeleteRenderbuffers(1, &c->depth_rb);
        if (c->gbuf_tex[0])
            elm_gl.DeleteTextures(4, c->gbuf_tex);
    }
    if (c->view_fbo) {
        elm_gl.DeleteFramebuffers(1, &c->view_fbo);
        elm_gl.DeleteTextures(c->view_tex[3] ? 4 : 3, c->view_tex);
    }
    for (int k = 0; k < 4; k++)
        if (c->view_prog[k])
            elm_gl.DeleteProgram(c->view_prog[k]);
    if (c->view_vao)
        elm_gl.DeleteVertexArrays(1, &c->view_vao);
    view_cache_release(&c->vc);
    elm_glctx_destroy(c->gl);
    free(c);
}

/* ------------------------------------------------------------ upload */

elm_status elm_context_upload(elm_context *c, const elm_scene *s)
{
    elm_gpu_scene_release(&c->gpu);
    view_cache_release(&c->vc);
    if (!s)
        return ELM_OK;
    /* A bake samples base colour only: emissive light is not in an ELM. */
    return elm_gpu_scene_upload(&c->gpu, s, ELM_GPU_BASE_COLOR, &c->log);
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
    "out vec3 v_tangent, v_bitangent;\n"
    "#endif\n"
    "uniform mat4 u_mvp;\n"
    "uniform mat4 u_mv;\n"
    "uniform mat3 u_nmat;\n"
    "out vec3 v_eye;\n"
    "out vec3 v_normal;\n"
    "out vec2 v_uv0;\n"
    "out vec2 v_uv1;\n"
    "out vec4 v_color;\n"
    "void main() {\n"
    "    v_eye = (u_mv * vec4(a_pos, 1.0)).xyz;\n"
    "    v_normal = u_nmat * a_normal;\n"
    "    v_uv0 = a_uv0; v_uv1 = a_uv1; v_color = a_color;\n"
    "#if HAS_NRM\n"
    "    v_tangent = mat3(u_mv) * a_tangent.xyz;\n"
    "    v_bitangent = mat3(u_mv) * (cross(a_normal, a_tangent.xyz) * a_tangent.w);\n"
    "#endif\n"
    "    gl_Position = u_mvp * vec4(a_pos, 1.0);\n"
    "}\n";

static const char *fs_src =
    "in vec3 v_eye;\n"
    "in vec3 v_normal;\n"
    "in vec2 v_uv0;\n"
    "in vec2 v_uv1;\n"
    "in vec4 v_color;\n"
    "uniform vec3 u_light_rgb;   // colour * intensity\n"
    "uniform vec3 u_ambient;\n"
    "uniform vec3 u_spot_dir;    // eye space, unit\n"
    "uniform float u_spot_scale, u_spot_offset;\n"
    "uniform int u_spot;\n"
    "uniform float u_range;      // 0 = infinite\n"
    "uniform vec4 u_base_color;\n"
    "uniform sampler2D u_tex;\n"
    "uniform mat3 u_uvxf;\n"
    "uniform int u_texcoord;\n"
    "uniform float u_cutoff;\n"
    "uniform float u_wscale, u_wconst;   // texel footprint w = wscale*z + wconst\n"
    "uniform float u_bias_c, u_bias_s, u_bias_a;\n"
    "layout(location = 0) out vec4 o_light;   // radiance, z + bias\n"
    "layout(location = 1) out vec4 o_incident; // light per unit albedo and N.L\n"
    "const float PI = 3.14159265358979;\n"
    "#if COOKIE\n"
    "// The light's projected texture, as elm.h's elm_cookie_type defines it.\n"
    "uniform sampler2D u_cookie;\n"
    "uniform samplerCube u_cookie_cube;\n"
    "uniform mat4 u_cookie_xf;   // this pass's eye space to the light's frame\n"
    "uniform vec2 u_cookie_k;    // spot: 1 / tan(outer); directional: 1 / extent\n"
    "uniform vec3 u_cookie_scale;\n"
    "vec3 cookie_rgb() {\n"
    "    vec3 c = (u_cookie_xf * vec4(v_eye, 1.0)).xyz;\n"
    "#if COOKIE == 1 && DIRECTIONAL\n"
    "    return texture(u_cookie, vec2(0.5 + c.x * u_cookie_k.x, 0.5 - c.y * u_cookie_k.y)).rgb * u_cookie_scale;\n"
    "#elif COOKIE == 1\n"
    "    if (!(-c.z > 0.0)) return vec3(0.0);\n"
    "    return texture(u_cookie, 0.5 + 0.5 * vec2(c.x, -c.y) * u_cookie_k / -c.z).rgb * u_cookie_scale;\n"
    "#elif COOKIE == 2\n"
    "    return texture(u_cookie_cube, c).rgb * u_cookie_scale;\n"
    "#else\n"
    "    float t = 0.5 - asin(clamp(c.y / length(c), -1.0, 1.0)) / PI;\n"
    "    return texture(u_cookie, vec2(0.5 + atan(c.x, -c.z) / (2.0 * PI), t)).rgb * u_cookie_scale;\n"
    "#endif\n"
    "}\n"
    "#endif\n"
    "#if VIEW\n"
    "uniform vec3 u_cam;          // the camera, this face's eye space\n"
    "uniform int u_model;         // 1 glTF metallic-roughness, 2 the paper's Blinn-Phong\n"
    "uniform float u_metallic, u_roughness;\n"
    "uniform sampler2D u_mr_tex, u_nrm_tex, u_occ_tex;\n"
    "uniform mat3 u_mr_uvxf, u_nrm_uvxf, u_occ_uvxf;\n"
    "uniform int u_mr_texcoord, u_nrm_texcoord, u_occ_texcoord;\n"
    "uniform float u_nrm_scale, u_occ_strength;\n"
    "#if HAS_NRM\n"
    "in vec3 v_tangent, v_bitangent;\n"
    "#endif\n"
    "layout(location = 2) out vec4 o_g0;   // eye-space position, z + bias\n"
    "layout(location = 3) out vec4 o_g1;   // shading normal, metallic\n"
    "layout(location = 4) out vec4 o_g2;   // base colour, roughness (clear: -1, no geometry)\n"
    "layout(location = 5) out vec4 o_g3;   // the light arriving (E), occlusion\n"
    "vec2 uv_of(int tc, mat3 xf) { return (xf * vec3(tc == 1 ? v_uv1 : v_uv0, 1.0)).xy; }\n"
    "#endif\n"
    "void main() {\n"
    "    vec3 light_rgb = u_light_rgb;   // the light's colour arriving here: every term uses it\n"
    "#if COOKIE\n"
    "    light_rgb *= cookie_rgb();\n"
    "#endif\n"
    "    vec4 base = u_base_color * v_color;\n"
    "#if HAS_TEX\n"
    "    vec2 uv = u_texcoord == 1 ? v_uv1 : v_uv0;\n"
    "    base *= texture(u_tex, (u_uvxf * vec3(uv, 1.0)).xy);\n"
    "#endif\n"
    "#if HAS_MASK\n"
    "    if (base.a < u_cutoff) discard;\n"
    "#endif\n"
    "    vec3 n = normalize(v_normal);\n"
    "    if (!gl_FrontFacing) n = -n;\n"
    "#if DIRECTIONAL\n"
    "    float ndl = max(dot(n, vec3(0.0, 0.0, 1.0)), 0.0);\n"
    "    vec3 incident = light_rgb / PI;\n"
    "    vec3 radiance = base.rgb * incident * ndl;\n"
    "#else\n"
    "    float d = length(v_eye);\n"
    "    vec3 l = -v_eye / d;\n"
    "    float ndl = max(dot(n, l), 0.0);\n"
    "    float att;\n"
    "    if (u_range > 0.0) { float r = d / u_range; r *= r; att = clamp(1.0 - r * r, 0.0, 1.0) / (d * d); }\n"
    "    else att = 1.0 / (d * d);\n"
    "    float spot = 1.0;\n"
    "    if (u_spot != 0) { float a = clamp(dot(u_spot_dir, -l) * u_spot_scale + u_spot_offset, 0.0, 1.0); spot = a * a; }\n"
    "    vec3 incident = light_rgb / PI * spot;\n"
    "    vec3 radiance = base.rgb * incident * (ndl * att);\n"
    "#endif\n"
    "    radiance += u_ambient * base.rgb;\n"
    "#if VIEW\n"
    "#if DIRECTIONAL\n"
    "    vec3 lv = vec3(0.0, 0.0, 1.0), e_rgb = light_rgb;\n"
    "#else\n"
    "    vec3 lv = l, e_rgb = light_rgb * (spot * att);\n"
    "#endif\n"
    "    vec3 ns = n;\n"
    "#if HAS_NRM\n"
    "    {\n"
    "        vec3 tn = texture(u_nrm_tex, uv_of(u_nrm_texcoord, u_nrm_uvxf)).xyz * 2.0 - 1.0;\n"
    "        tn.xy *= u_nrm_scale;\n"
    "        vec3 T = v_tangent, B = v_bitangent;\n"
    "        if (!gl_FrontFacing) { T = -T; B = -B; }\n"
    "        vec3 m = T * tn.x + B * tn.y + n * tn.z;\n"
    "        if (dot(m, m) > 0.0) ns = normalize(m);\n"
    "    }\n"
    "#endif\n"
    "    float metal = u_metallic, rough = u_roughness, occ = 1.0;\n"
    "#if HAS_MR\n"
    "    { vec4 mr = texture(u_mr_tex, uv_of(u_mr_texcoord, u_mr_uvxf)); rough *= mr.g; metal *= mr.b; }\n"
    "#endif\n"
    "#if HAS_OCC\n"
    "    occ = 1.0 + u_occ_strength * (texture(u_occ_tex, uv_of(u_occ_texcoord, u_occ_uvxf)).r - 1.0);\n"
    "#endif\n"
    "    metal = clamp(metal, 0.0, 1.0); rough = clamp(rough, 0.0, 1.0);\n"
    "    // the light-space G-buffer: view_fs shades it for each camera\n"
    "    o_g1 = vec4(ns, metal);\n"
    "    o_g2 = vec4(base.rgb, rough);\n"
    "    o_g3 = vec4(e_rgb, occ);\n"
    "    radiance = vec3(0.0);\n"
    "#endif\n"
    "    float z = -v_eye.z;\n"
    "    float w = u_wscale * z + u_wconst;\n"
    "    float slope = abs(dFdx(z)) + abs(dFdy(z));\n"
    "    float bias = u_bias_c * w + u_bias_s * min(slope, 1000.0 * w) + u_bias_a;\n"
    "    o_light = vec4(radiance, z + bias);\n"
    "    o_incident = vec4(incident, 1.0);\n"
    "#if VIEW\n"
    "    o_g0 = vec4(v_eye, z + bias);\n"
    "#endif\n"
    "}\n";

/* The view-dependent part of a camera-aware bake, one full-screen pass per
 * tile and camera over the light-space G-buffer fs_src wrote (units 0-3):
 * the BRDF for the camera at u_cam, RGB = diffuse + specular (+ reflection
 * with an environment, ENV), A = z + bias as stored. The shadow channel and the incident layer do not depend on
 * the camera: with several cameras they, and the G-buffer, are rendered
 * once per light (elm_context_share_views). */
static const char *view_vs_src =
    "void main() {\n"
    "    gl_Position = vec4(float((gl_VertexID & 1) * 4 - 1), float((gl_VertexID >> 1) * 4 - 1), 0.0, 1.0);\n"
    "}\n";

static const char *view_fs_src =
    "uniform sampler2D u_g0, u_g1, u_g2, u_g3;\n"
    "uniform vec3 u_cam;          // the camera, this face's eye space\n"
    "uniform int u_model;         // 1 glTF metallic-roughness, 2 the paper's Blinn-Phong\n"
    "uniform vec3 u_ambient;\n"
    "layout(location = 0) out vec4 o_light;\n"
    "layout(location = 1) out vec4 o_diffuse;\n"
    "layout(location = 2) out vec4 o_specular;\n"
    "#if ENV\n"
    "// The reflection of the environment, F(N.V) occ env(R, lod), in the paper's setup: the\n"
    "// G-buffer's light-space position and normal taken to the camera's eye space by\n"
    "// u_env_xf = Cview Lview^-1 (the paper's matrix trick applied to the G-buffer), the\n"
    "// camera at its origin, R back to the environment's world axes by u_env_rot = Cview^-1.\n"
    "// (For the unit test, u_env_xf = Lview^-1: world space, u_env_rot = I, u_env_eye the camera.)\n"
    "uniform mat4 u_env_xf;\n"
    "uniform mat3 u_env_nxf;      // its normal matrix\n"
    "uniform mat3 u_env_rot;\n"
    "uniform vec3 u_env_eye;\n"
    "uniform float u_env_maxlod;  // levels - 1\n"
    "uniform samplerCube u_env;   // world axes, box-prefiltered levels\n"
    "uniform vec3 u_spot_dir;     // as fs_src: where the light does not see, no reflection\n"
    "uniform float u_spot_scale, u_spot_offset;\n"
    "uniform int u_spot;\n"
    "uniform float u_range;\n"
    "layout(location = 3) out vec4 o_reflection;\n"
    "#endif\n"
    "const float PI = 3.14159265358979;\n"
    "void main() {\n"
    "    ivec2 p = ivec2(gl_FragCoord.xy);\n"
    "    vec4 g0 = texelFetch(u_g0, p, 0), g1 = texelFetch(u_g1, p, 0), g2 = texelFetch(u_g2, p, 0),\n"
    "         g3 = texelFetch(u_g3, p, 0);\n"
    "#if ENV\n"
    "    o_reflection = vec4(0.0);\n"
    "#endif\n"
    "    if (g2.a < 0.0) { o_light = vec4(0.0, 0.0, 0.0, g0.a); o_diffuse = vec4(0.0); o_specular = vec4(0.0); return; }\n"
    "    vec3 v_eye = g0.xyz, ns = g1.xyz, base = g2.rgb, e_rgb = g3.rgb;\n"
    "    float metal = g1.a, rough = g2.a, occ = g3.a;\n"
    "#if DIRECTIONAL\n"
    "    vec3 lv = vec3(0.0, 0.0, 1.0);\n"
    "#else\n"
    "    vec3 lv = -v_eye / length(v_eye);\n"
    "#endif\n"
    "    vec3 v = normalize(u_cam - v_eye);\n"
    "    float nl = max(dot(ns, lv), 0.0), nv = dot(ns, v);\n"
    "    vec3 h = lv + v;\n"
    "    float hh = dot(h, h);\n"
    "    h = hh > 1e-12 ? h * inversesqrt(hh) : ns;   // light and camera opposite: no highlight\n"
    "    float nh = max(dot(ns, h), 0.0), vh = dot(v, h);\n"
    "    vh = vh >= 0.0 ? min(vh, 1.0) : 0.0;   // (NaN -> 0)\n"
    "    vec3 diff, spec = vec3(0.0);\n"
    "    float a = max(rough * rough, 0.001), a2 = a * a;   // as elm-ref: alpha >= 0.001\n"
    "    if (u_model == 2) {\n"
    "        // the paper: Lambert + energy-normalised Blinn-Phong, F0 0.04\n"
    "        float sh = clamp(2.0 / a2 - 2.0, 1.0, 1e4);\n"
    "        diff = base / PI * e_rgb * nl;\n"
    "        if (nl > 0.0) spec = e_rgb * (0.04 * (sh + 8.0) / (8.0 * PI) * pow(nh, sh));\n"
    "    } else {\n"
    "        // glTF 2.0 Appendix B: mix(dielectric, metal, metallic)\n"
    "        float fw = pow(1.0 - vh, 5.0);\n"
    "        vec3 F = mix(vec3(0.04), base, metal);\n"
    "        F += (1.0 - F) * fw;\n"
    "        float kd = (1.0 - metal) * (1.0 - (0.04 + 0.96 * fw));\n"
    "        float dd = nh * nh * (a2 - 1.0) + 1.0;\n"
    "        float D = a2 / (PI * dd * dd);\n"
    "        float nvc = max(nv, 0.0);\n"
    "        float den = nl * sqrt(nvc * nvc * (1.0 - a2) + a2) + nvc * sqrt(nl * nl * (1.0 - a2) + a2);\n"
    "        float vis = den > 0.0 ? 0.5 / den : 0.0;\n"
    "        diff = kd * base / PI * e_rgb * nl;\n"
    "        if (nl > 0.0 && nv > 0.0) spec = F * (D * vis) * e_rgb * nl;\n"
    "    }\n"
    "    diff += u_ambient * base * occ;\n"
    "    vec3 refl = vec3(0.0);\n"
    "#if ENV\n"
    "    {\n"
    "        vec3 pc = (u_env_xf * vec4(v_eye, 1.0)).xyz;\n"
    "        vec3 nc = normalize(u_env_nxf * ns);\n"
    "        vec3 vc = normalize(u_env_eye - pc);\n"
    "        float c = dot(nc, vc);\n"
    "        if (c > 0.0) {\n"
    "            vec3 r = 2.0 * c * nc - vc;\n"
    "            vec3 F0 = mix(vec3(0.04), base, metal);\n"
    "            vec3 F = F0 + (1.0 - F0) * pow(1.0 - min(c, 1.0), 5.0);\n"
    "            refl = F * occ * textureLod(u_env, u_env_rot * r, rough * u_env_maxlod).rgb;\n"
    "        }\n"
    "#if !DIRECTIONAL\n"
    "        float d = length(v_eye);\n"
    "        float att;\n"
    "        if (u_range > 0.0) { float q = d / u_range; q *= q; att = clamp(1.0 - q * q, 0.0, 1.0) / (d * d); }\n"
    "        else att = 1.0 / (d * d);\n"
    "        float spot = 1.0;\n"
    "        if (u_spot != 0) { float s = clamp(dot(u_spot_dir, v_eye / d) * u_spot_scale + u_spot_offset, 0.0, 1.0); spot = s * s; }\n"
    "        if (!(spot > 0.0 && att > 0.0)) refl = vec3(0.0);   // outside the cone or the range: unseen\n"
    "#endif\n"
    "        o_reflection = vec4(refl, 1.0);\n"
    "    }\n"
    "#endif\n"
    "    o_light = vec4(diff + spec + refl, g0.a);\n"
    "    o_diffuse = vec4(diff, 1.0);\n"
    "    o_specular = vec4(spec, 1.0);\n"
    "}\n";

static program *get_program(elm_context *c, int variant)
{
    program *p = &c->programs[variant];
    if (p->id)
        return p;
    char defines[288];
    snprintf(defines, sizeof defines, "#define HAS_TEX %d\n#define HAS_MASK %d\n#define DIRECTIONAL %d\n#define COOKIE %d\n%s",
             !!(variant & VAR_TEX), !!(variant & VAR_MASK), !!(variant & VAR_DIRECTIONAL), (variant / VAR_COOKIE) & 3,
             variant < VAR_VIEW ? "#define VIEW 0\n#define HAS_NRM 0\n" : "");
    if (variant >= VAR_VIEW)
        snprintf(defines + strlen(defines), sizeof defines - strlen(defines),
                 "#define VIEW 1\n#define HAS_MR %d\n#define HAS_NRM %d\n#define HAS_OCC %d\n", !!(variant & VAR_MR),
                 !!(variant & VAR_NRM), !!(variant & VAR_OCC));
    GLuint id = elm_gl_program(&c->log, "bake", defines, vs_src, fs_src);
    if (!id)
        return NULL;
    p->id = id;
    elm_logf(&c->log, 3, "bake: shader variant %s%s%s%s%s%s compiled (used from now on by the draws that need it)",
             variant & VAR_VIEW ? (variant & VAR_DIRECTIONAL ? "camera-aware directional" : "camera-aware")
                                : (variant & VAR_DIRECTIONAL ? "Lambert directional" : "Lambert"),
             variant & VAR_TEX ? " +base colour texture" : "", variant & VAR_MASK ? " +alpha mask" : "",
             variant & VAR_MR ? " +metallicRoughness texture" : "", variant & VAR_NRM ? " +normal map" : "",
             variant & VAR_OCC ? " +occlusion texture" : "");
#define LOC(name) p->name = elm_gl.GetUniformLocation(id, #name)
    LOC(u_mvp); LOC(u_mv); LOC(u_nmat); LOC(u_light_rgb); LOC(u_ambient); LOC(u_spot_dir);
    LOC(u_spot_scale); LOC(u_spot_offset); LOC(u_spot); LOC(u_range); LOC(u_base_color);
    LOC(u_tex); LOC(u_uvxf); LOC(u_texcoord); LOC(u_cutoff); LOC(u_wscale); LOC(u_wconst);
    LOC(u_bias_c); LOC(u_bias_s); LOC(u_bias_a); LOC(u_cookie); LOC(u_cookie_cube); LOC(u_cookie_xf);
    LOC(u_cookie_k); LOC(u_cookie_scale);
    LOC(u_cam); LOC(u_model); LOC(u_metallic); LOC(u_roughness); LOC(u_mr_tex); LOC(u_mr_uvxf); LOC(u_mr_texcoord);
    LOC(u_nrm_tex); LOC(u_nrm_uvxf); LOC(u_nrm_texcoord); LOC(u_nrm_scale); LOC(u_occ_tex); LOC(u_occ_uvxf);
    LOC(u_occ_texcoord); LOC(u_occ_strength);
#undef LOC
    return p;
}

/* ------------------------------------------------------------ FBO */

static GLuint float_target(int size)
{
    GLuint t;
    elm_gl.GenTextures(1, &t);
    elm_gl.BindTexture(GL_TEXTURE_2D, t);
    elm_gl.TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, size, size, 0, GL_RGBA, GL_FLOAT, NULL);
    elm_gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    elm_gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    return t;
}

/* A camera-aware bake's targets, when first needed: the G-buffer as
 * attachments 2-5 of the current FBO, and the view pass's framebuffer. */
static elm_status ensure_view_targets(elm_context *c)
{
    if (c->gbuf_tex[0])
        return ELM_OK;
    for (int k = 0; k < 4; k++) {
        c->gbuf_tex[k] = float_target(c->fbo_size);
        elm_gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT2 + (GLenum)k, GL_TEXTURE_2D, c->gbuf_tex[k], 0);
    }
    GLenum st = elm_gl.CheckFramebufferStatus(GL_FRAMEBUFFER);
    elm_gl.GenFramebuffers(1, &c->view_fbo);
    elm_gl.BindFramebuffer(GL_FRAMEBUFFER, c->view_fbo);
    const GLenum bufs[3] = { GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, GL_COLOR_ATTACHMENT2 };
    for (int k = 0; k < 3; k++) {
        c->view_tex[k] = float_target(c->fbo_size);
        elm_gl.FramebufferTexture2D(GL_FRAMEBUFFER, bufs[k], GL_TEXTURE_2D, c->view_tex[k], 0);
    }
    elm_gl.DrawBuffers(3, bufs);
    GLenum st2 = elm_gl.CheckFramebufferStatus(GL_FRAMEBUFFER);
    if (!c->view_vao)
        elm_gl.GenVertexArrays(1, &c->view_vao);
    elm_gl.BindFramebuffer(GL_FRAMEBUFFER, c->fbo);
    if (st != GL_FRAMEBUFFER_COMPLETE || st2 != GL_FRAMEBUFFER_COMPLETE || elm_gl.GetError() != GL_NO_ERROR) {
        elm_logf(&c->log, 0, "cannot add the camera-aware targets to the framebuffer");
        return ELM_ERR_GL;
    }
    return ELM_OK;
}

/* The view pass's program for v = directional + 2 * (with an environment). */
static GLuint view_program(elm_context *c, int v)
{
    if (c->view_prog[v])
        return c->view_prog[v];
    char defines[64];
    snprintf(defines, sizeof defines, "#define DIRECTIONAL %d\n#define ENV %d\n", v & 1, v >> 1);
    GLuint id = elm_gl_program(&c->log, "bake (view pass)", defines, view_vs_src, view_fs_src);
    if (!id)
        return 0;
    elm_gl.UseProgram(id);
    static const char *const names[4] = { "u_g0", "u_g1", "u_g2", "u_g3" };
    for (int k = 0; k < 4; k++)
        elm_gl.Uniform1i(elm_gl.GetUniformLocation(id, names[k]), k);
    elm_gl.Uniform1i(elm_gl.GetUniformLocation(id, "u_env"), 6);     /* env_upload's unit (ENV only) */
#define VLOC(field, name) c->field[v] = elm_gl.GetUniformLocation(id, name)
    VLOC(vu_cam, "u_cam"); VLOC(vu_model, "u_model"); VLOC(vu_ambient, "u_ambient");
    VLOC(vu_env_xf, "u_env_xf"); VLOC(vu_env_nxf, "u_env_nxf"); VLOC(vu_env_rot, "u_env_rot");
    VLOC(vu_env_eye, "u_env_eye"); VLOC(vu_env_maxlod, "u_env_maxlod"); VLOC(vu_spot_dir, "u_spot_dir");
    VLOC(vu_spot_scale, "u_spot_scale"); VLOC(vu_spot_offset, "u_spot_offset"); VLOC(vu_spot, "u_spot");
    VLOC(vu_range, "u_range");
#undef VLOC
    c->view_prog[v] = id;
    if (v >> 1)
        elm_logf(&c->log, 3, "bake: view pass with the environment's reflection compiled");
    return id;
}

/* Attachment 3 (reflection) of the view pass's framebuffer, for bakes with
 * an environment, when first needed. */
static elm_status ensure_refl_target(elm_context *c)
{
    if (c->view_tex[3])
        return ELM_OK;
    elm_gl.BindFramebuffer(GL_FRAMEBUFFER, c->view_fbo);
    c->view_tex[3] = float_target(c->fbo_size);
    elm_gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT3, GL_TEXTURE_2D, c->view_tex[3], 0);
    GLenum st = elm_gl.CheckFramebufferStatus(GL_FRAMEBUFFER);
    elm_gl.BindFramebuffer(GL_FRAMEBUFFER, c->fbo);
    if (st != GL_FRAMEBUFFER_COMPLETE || elm_gl.GetError() != GL_NO_ERROR) {
        elm_logf(&c->log, 0, "cannot add the reflection target to the framebuffer");
        return ELM_ERR_GL;
    }
    return ELM_OK;
}

/* The environment as a cube map on unit 6: RGB32F, its box-prefiltered
 * levels as they are (elm_environment), trilinear, edges clamped per face. */
static GLuint env_upload(const elm_environment *env)
{
    GLuint t = 0;
    elm_gl.GenTextures(1, &t);
    elm_gl.ActiveTexture(GL_TEXTURE6);
    elm_gl.BindTexture(GL_TEXTURE_CUBE_MAP, t);
    elm_gl.PixelStorei(GL_UNPACK_ALIGNMENT, 4);
    for (uint32_t l = 0; l < env->levels; l++) {
        uint32_t s = env->size >> l ? env->size >> l : 1;
        for (int f = 0; f < 6; f++)
            elm_gl.TexImage2D((GLenum)(GL_TEXTURE_CUBE_MAP_POSITIVE_X + f), (GLint)l, GL_RGB32F, (GLsizei)s, (GLsizei)s,
                              0, GL_RGB, GL_FLOAT, env->level[l] + (size_t)f * s * s * 3);
    }
    elm_gl.TexParameteri(GL_TEXTURE_CUBE_MAP, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    elm_gl.TexParameteri(GL_TEXTURE_CUBE_MAP, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    elm_gl.TexParameteri(GL_TEXTURE_CUBE_MAP, GL_TEXTURE_WRAP_R, GL_CLAMP_TO_EDGE);
    elm_gl.TexParameteri(GL_TEXTURE_CUBE_MAP, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR);
    elm_gl.TexParameteri(GL_TEXTURE_CUBE_MAP, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    elm_gl.TexParameteri(GL_TEXTURE_CUBE_MAP, GL_TEXTURE_BASE_LEVEL, 0);
    elm_gl.TexParameteri(GL_TEXTURE_CUBE_MAP, GL_TEXTURE_MAX_LEVEL, (GLint)env->levels - 1);
    elm_gl.Disable(GL_TEXTURE_CUBE_MAP_SEAMLESS);
    elm_gl.ActiveTexture(GL_TEXTURE0);
    return t;
}

void elm_context_share_views(elm_context *c, int on)
{
    if (!c)
        return;
    c->share_views = on;
    if (!on)
        view_cache_release(&c->vc);
}

static elm_status ensure_fbo(elm_context *c, int size)
{
    if (c->fbo && c->fbo_size >= size)
        return ELM_OK;
    if (c->fbo) {
        elm_gl.DeleteFramebuffers(1, &c->fbo);
        elm_gl.DeleteTextures(1, &c->color_tex);
        elm_gl.DeleteTextures(1, &c->incident_tex);
        elm_gl.DeleteRenderbuffers(1, &c->depth_rb);
        if (c->gbuf_tex[0])
            elm_gl.DeleteTextures(4, c->gbuf_tex);
        memset(c->gbuf_tex, 0, sizeof c->gbuf_tex);
        if (c->view_fbo) {
            elm_gl.DeleteFramebuffers(1, &c->view_fbo);
            elm_gl.DeleteTextures(c->view_tex[3] ? 4 : 3, c->view_tex);
        }
        c->view_fbo = 0;
        memset(c->view_tex, 0, sizeof c->view_tex);
        c->fbo = 0;
    }
    elm_gl.GenFramebuffers(1, &c->fbo);
    elm_gl.BindFramebuffer(GL_FRAMEBUFFER, c->fbo);
    elm_gl.GenTextures(1, &c->color_tex);
    elm_gl.BindTexture(GL_TEXTURE_2D, c->color_tex);
    elm_gl.TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, size, size, 0, GL_RGBA, GL_FLOAT, NULL);
    elm_gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    elm_gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    elm_gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, c->color_tex, 0);
    elm_gl.GenTextures(1, &c->incident_tex);
    elm_gl.BindTexture(GL_TEXTURE_2D, c->incident_tex);
    elm_gl.TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, size, size, 0, GL_RGBA, GL_FLOAT, NULL);
    elm_gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    elm_gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    elm_gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT1, GL_TEXTURE_2D, c->incident_tex, 0);
    elm_gl.GenRenderbuffers(1, &c->depth_rb);
    elm_gl.BindRenderbuffer(GL_RENDERBUFFER, c->depth_rb);
    elm_gl.RenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT32F, size, size);
    elm_gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, c->depth_rb);
    const GLenum bufs[2] = { GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1 };
    elm_gl.DrawBuffers(2, bufs);
    GLenum st = elm_gl.CheckFramebufferStatus(GL_FRAMEBUFFER);
    if (st != GL_FRAMEBUFFER_COMPLETE || elm_gl.GetError() != GL_NO_ERROR) {
        elm_logf(&c->log, 0, "cannot create a %dx%d float framebuffer (status 0x%x)", size, size, st);
        return ELM_ERR_GL;
    }
    c->fbo_size = size;
    return ELM_OK;
}

/* ------------------------------------------------------------ draw */

typedef struct pass {
    const elm_scene *scene;
    const elm_light *light;
    const elm_bake_params *params;
    double view[16];        /* world to this face */
    double proj[16];        /* reversed-Z, zero-to-one, narrowed to the tile */
    double wscale, wconst;
    float spot_dir[3];
    float cookie_xf[16];    /* eye space of this face to the light's frame */
    float cookie_k[2];
    float cam[3];           /* camera-aware: the camera in this face's eye space */
    /* with an environment: this face's eye space to the reflection's (the
     * camera's eye space, or world with environment_world), its normal
     * matrix, the reflection's space to world axes, the camera there */
    float env_xf[16], env_nxf[9], env_rot[9], env_eye[3], env_maxlod;
} pass;

/* A camera-aware draw's material uniforms and textures (units 1..3); returns
 * the VAR_MR/NRM/OCC bits the draw can use. */
static int view_bits(const elm_context *c, const elm_primitive *pr, const elm_material *mat)
{
    const elm_texture_ref *refs[3] = { &mat->metallic_roughness_texture, &mat->normal_texture,
                                       &mat->occlusion_texture };
    const int bits[3] = { VAR_MR, VAR_NRM, VAR_OCC };
    int v = 0;
    for (int k = 0; k < 3; k++) {
        int t = refs[k]->texture;
        if (t >= 0 && c->gpu.linear_textures && c->gpu.linear_textures[t] && refs[k]->texcoord < 2 &&
            pr->texcoords[refs[k]->texcoord] && (k != 1 || pr->tangents))
            v |= bits[k];
    }
    return v;
}

static void view_uniforms(const elm_context *c, const program *prog, const pass *ps, const elm_material *mat, int bits)
{
    elm_gl.Uniform3fv(prog->u_cam, 1, ps->cam);
    elm_gl.Uniform1i(prog->u_model, ps->params->camera.model == ELM_MODEL_PAPER ? 2 : 1);
    elm_gl.Uniform1f(prog->u_metallic, mat->metallic);
    elm_gl.Uniform1f(prog->u_roughness, mat->roughness);
    elm_gl.Uniform1f(prog->u_nrm_scale, mat->normal_scale);
    elm_gl.Uniform1f(prog->u_occ_strength, mat->occlusion_strength);
    const elm_gl_pbr_slots slots = { { prog->u_mr_tex, prog->u_nrm_tex, prog->u_occ_tex },
                                     { prog->u_mr_uvxf, prog->u_nrm_uvxf, prog->u_occ_uvxf },
                                     { prog->u_mr_texcoord, prog->u_nrm_texcoord, prog->u_occ_texcoord } };
    elm_gl_bind_pbr_textures(mat, c->gpu.linear_textures, &slots,
                             (bits & VAR_MR ? 1u : 0) | (bits & VAR_NRM ? 2u : 0) | (bits & VAR_OCC ? 4u : 0), 1);
}

static elm_status draw_scene(elm_context *c, const pass *ps, volatile int *cancel, elm_map *map)
{
    const elm_scene *s = ps->scene;
    const elm_light *l = ps->light;
    int directional = l->type == ELM_LIGHT_DIRECTIONAL;
    for (uint32_t i = 0; i < s->instance_count; i++) {
        if (cancel && *cancel)
            return ELM_ERR_INTERRUPTED;
        const elm_instance *inst = &s->instances[i];
        const elm_mesh *mesh = &s->meshes[inst->mesh];
        double mv[16], mvp[16];
        elm_mat4_mul(ps->view, inst->world, mv);
        elm_mat4_mul(ps->proj, mv, mvp);
        float fmv[16], fmvp[16], nmat[9];
        elm_to_float(mv, fmv, 16);
        elm_to_float(mvp, fmvp, 16);
        int sign = elm_normal_matrix(mv, nmat);
        for (uint32_t p = 0; p < mesh->primitive_count; p++) {
            const elm_primitive *pr = &mesh->primitives[p];
            const elm_gpu_prim *g = &c->gpu.prims[inst->mesh][p];
            if (!g->index_count)
                continue;
            if (elm_box_outside(mvp, pr->bounds_min, pr->bounds_max)) {
                map->triangles_culled += pr->index_count / 3;
                continue;
            }
            const elm_material *def = elm_material_default();
            const elm_material *mat = pr->material >= 0 ? &s->materials[pr->material] : def;
            int tex = mat->base_color_texture.texture;
            int has_tex = tex >= 0 && c->gpu.textures[tex] &&
                          pr->texcoords[mat->base_color_texture.texcoord] != NULL;
            /* BLEND is baked like MASK at its cutoff: a surface casts a
             * shadow and receives light where alpha >= cutoff (0.5). */
            int mask = mat->alpha_mode != ELM_ALPHA_OPAQUE;
            int variant = (has_tex ? VAR_TEX : 0) | (mask ? VAR_MASK : 0) | (directional ? VAR_DIRECTIONAL : 0) |
                          (int)l->cookie * VAR_COOKIE;
            int vbits = ps->params->camera.model != ELM_MODEL_LAMBERT ? VAR_VIEW | view_bits(c, pr, mat) : 0;
            variant |= vbits;
            program *prog = get_program(c, variant);
            if (!prog)
                return ELM_ERR_GL;
            elm_gl.UseProgram(prog->id);
            elm_gl.UniformMatrix4fv(prog->u_mvp, 1, GL_FALSE, fmvp);
            elm_gl.UniformMatrix4fv(prog->u_mv, 1, GL_FALSE, fmv);
            elm_gl.UniformMatrix3fv(prog->u_nmat, 1, GL_FALSE, nmat);
            float rgb[3] = { l->color[0] * l->intensity, l->color[1] * l->intensity, l->color[2] * l->intensity };
            elm_gl.Uniform3fv(prog->u_light_rgb, 1, rgb);
            elm_gl.Uniform3fv(prog->u_ambient, 1, ps->params->ambient);
            elm_gl.Uniform3fv(prog->u_spot_dir, 1, ps->spot_dir);
            double co = cos(l->outer_cone), ci = cos(l->inner_cone);
            double sc = 1.0 / fmax(0.001, ci - co);
            elm_gl.Uniform1f(prog->u_spot_scale, (float)sc);
            elm_gl.Uniform1f(prog->u_spot_offset, (float)(-co * sc));
            elm_gl.Uniform1i(prog->u_spot, l->type == ELM_LIGHT_SPOT);
            elm_gl.Uniform1f(prog->u_range, l->range);
            elm_gl.Uniform4fv(prog->u_base_color, 1, mat->base_color);
            elm_gl.Uniform1f(prog->u_cutoff, mat->alpha_mode == ELM_ALPHA_MASK ? mat->alpha_cutoff : 0.5f);
            elm_gl.Uniform1f(prog->u_wscale, (float)ps->wscale);
            elm_gl.Uniform1f(prog->u_wconst, (float)ps->wconst);
            elm_gl.Uniform1f(prog->u_bias_c, (float)ps->params->bias_constant);
            elm_gl.Uniform1f(prog->u_bias_s, (float)ps->params->bias_slope);
            elm_gl.Uniform1f(prog->u_bias_a, (float)ps->params->bias_absolute);
            if (l->cookie) {
                elm_gl.UniformMatrix4fv(prog->u_cookie_xf, 1, GL_FALSE, ps->cookie_xf);
                elm_gl.Uniform1i(prog->u_cookie, 4);
                elm_gl.Uniform1i(prog->u_cookie_cube, 5);
                elm_gl.Uniform3fv(prog->u_cookie_scale, 1, l->cookie_scale);
                elm_gl.Uniform2fv(prog->u_cookie_k, 1, ps->cookie_k);
            }
            if (vbits)
                view_uniforms(c, prog, ps, mat, vbits);
            if (has_tex) {
                float uvxf[9];
                elm_uv_matrix(mat->base_color_texture.transform, uvxf);
                elm_gl.UniformMatrix3fv(prog->u_uvxf, 1, GL_FALSE, uvxf);
                elm_gl.Uniform1i(prog->u_texcoord, (GLint)mat->base_color_texture.texcoord);
                elm_gl.ActiveTexture(GL_TEXTURE0);
                elm_gl.BindTexture(GL_TEXTURE_2D, c->gpu.textures[tex]);
                elm_gl.Uniform1i(prog->u_tex, 0);
            }
            if (mat->double_sided) {
                elm_gl.Disable(GL_CULL_FACE);
            } else {
                elm_gl.Enable(GL_CULL_FACE);
                elm_gl.CullFace(GL_BACK);
            }
            /* A mirroring transform flips the winding of every triangle. */
            elm_gl.FrontFace(sign < 0 ? GL_CW : GL_CCW);
            elm_gl.BindVertexArray(g->vao);
            if (!pr->colors)
                elm_gl.VertexAttrib4f(4, 1, 1, 1, 1);
            elm_gl.DrawElements(GL_TRIANGLES, (GLsizei)g->index_count, GL_UNSIGNED_INT, NULL);
            map->triangles_drawn += g->index_count / 3;
        }
    }
    elm_gl.BindVertexArray(0);
    return ELM_OK;
}

/* The light's projected texture on unit 4 (2D) or 5 (cube; units 1-3 are a
 * camera-aware draw's material textures), sRGB, level 0
 * only, with elm_cookie_type's edge rules; 0 when the light has none. */
static GLuint cookie_upload(const elm_scene *s, const elm_light *l)
{
    if (!l->cookie)
        return 0;
    GLuint t = 0;
    GLenum target = l->cookie == ELM_COOKIE_CUBE ? GL_TEXTURE_CUBE_MAP : GL_TEXTURE_2D;
    elm_gl.GenTextures(1, &t);
    elm_gl.ActiveTexture(l->cookie == ELM_COOKIE_CUBE ? GL_TEXTURE5 : GL_TEXTURE4);
    elm_gl.BindTexture(target, t);
    elm_gl.PixelStorei(GL_UNPACK_ALIGNMENT, 4);
    for (int k = 0; k < (l->cookie == ELM_COOKIE_CUBE ? 6 : 1); k++) {
        const elm_image *im = &s->images[l->cookie_images[k]];     /* rows top first: t = 0 */
        GLenum face = target == GL_TEXTURE_2D ? GL_TEXTURE_2D : (GLenum)(GL_TEXTURE_CUBE_MAP_POSITIVE_X + k);
        if (im->hdr)        /* an EXR texture: linear floats as they are */
            elm_gl.TexImage2D(face, 0, GL_RGBA32F, (GLsizei)im->width, (GLsizei)im->height, 0, GL_RGBA, GL_FLOAT,
                              im->hdr);
        else
            elm_gl.TexImage2D(face, 0, GL_SRGB8_ALPHA8, (GLsizei)im->width, (GLsizei)im->height, 0, GL_RGBA,
                              GL_UNSIGNED_BYTE, im->pixels);
    }
    GLint ws = l->type == ELM_LIGHT_SPOT || l->cookie == ELM_COOKIE_CUBE ? GL_CLAMP_TO_EDGE : GL_REPEAT;
    GLint wt = l->type == ELM_LIGHT_DIRECTIONAL ? GL_REPEAT : GL_CLAMP_TO_EDGE;
    elm_gl.TexParameteri(target, GL_TEXTURE_WRAP_S, ws);
    elm_gl.TexParameteri(target, GL_TEXTURE_WRAP_T, wt);
    elm_gl.TexParameteri(target, GL_TEXTURE_WRAP_R, GL_CLAMP_TO_EDGE);
    elm_gl.TexParameteri(target, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    elm_gl.TexParameteri(target, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    elm_gl.TexParameteri(target, GL_TEXTURE_MAX_LEVEL, 0);
    elm_gl.Disable(GL_TEXTURE_CUBE_MAP_SEAMLESS);  /* each face filtered on its own (GL's default) */
    elm_gl.ActiveTexture(GL_TEXTURE0);
    return t;
}

/* Reversed-Z projection with GL_ZERO_TO_ONE depth: near -> 1, far -> 0. */
static void reversed_proj(const elm_bake_params *p, double out[16])
{
    double n = p->clip_near, f = p->clip_far;
    memset(out, 0, 16 * sizeof out[0]);
    if (p->orthographic) {
        out[0] = 1.0 / p->ortho_half[0];
        out[5] = 1.0 / p->ortho_half[1];
        out[10] = 1.0 / (f - n);
        out[14] = f / (f - n);
        out[15] = 1.0;
    } else {
        double t = 1.0 / tan(p->fov / 2.0);
        out[0] = t;
        out[5] = t;
        out[10] = n / (f - n);
        out[14] = n * f / (f - n);
        out[11] = -1.0;
    }
}

/* One tile of a camera-aware bake: the light-space G-buffer rendered (and
 * kept when keep) or taken from the view cache (hit), then the view pass
 * for the camera into the map's RGBA, diffuse, specular (and reflection).
 * tix: the tile's index within its face. */
/* One tile of a camera-aware bake, as view_tile takes it. */
typedef struct view_tile_job {
    elm_map *map;
    float *const *planes;       /* the layers' planes (4) */
    int hit, keep;              /* the view cache holds this light / is to keep it */
    int face, tix, ntiles;      /* the face, the tile's index in it, tiles per side */
    int x0, y0, w, h;           /* the tile's texels */
    volatile int *cancel;
    elm_bake_stats *st;
} view_tile_job;

static elm_status view_tile(elm_context *c, const pass *ps, const view_tile_job *job)
{
    elm_map *map = job->map;
    float *const *planes = job->planes;
    const int hit = job->hit, keep = job->keep, face = job->face, tix = job->tix, ntiles = job->ntiles;
    const int x0 = job->x0, y0 = job->y0, w = job->w, h = job->h;
    volatile int *cancel = job->cancel;
    elm_bake_stats *st = job->st;
    const uint32_t res = ps->params->resolution;
    view_cache *vc = &c->vc;
    const size_t off = ((size_t)face * res + (size_t)y0) * res + (size_t)x0;
    const size_t ti = (size_t)face * (size_t)ntiles * (size_t)ntiles + (size_t)tix;
    float *dst = map->pixels + off * 4;
    const float clear_light[4] = { 0, 0, 0, -1 }, zero4[4] = { 0, 0, 0, 0 }, zero = 0.0f;
    double t1 = now();
    int drawn_tile;
    elm_gl.BindFramebuffer(GL_FRAMEBUFFER, c->fbo);
    elm_gl.Viewport(0, 0, w, h);
    if (hit) {
        drawn_tile = vc->tile_drawn[ti];
        if (drawn_tile) {
            elm_gl.PixelStorei(GL_UNPACK_ALIGNMENT, 4);
            elm_gl.PixelStorei(GL_UNPACK_ROW_LENGTH, (GLint)res);
            for (int k = 0; k < 4; k++) {
                elm_gl.BindTexture(GL_TEXTURE_2D, c->gbuf_tex[k]);
                elm_gl.TexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, w, h, GL_RGBA, GL_FLOAT, vc->g[k] + off * 4);
            }
            elm_gl.PixelStorei(GL_UNPACK_ROW_LENGTH, 0);
        }
    } else {
        elm_gl.ClearBufferfv(GL_COLOR, 0, clear_light);
        if (planes[0])
            elm_gl.ClearBufferfv(GL_COLOR, 1, zero4);
        for (int k = 0; k < 4; k++)   /* g0.a: A of an empty texel; g2.a < 0: no geometry */
            elm_gl.ClearBufferfv(GL_COLOR, 2 + k, k == 0 || k == 2 ? clear_light : zero4);
        elm_gl.ClearBufferfv(GL_DEPTH, 0, &zero);
        uint64_t drawn = map->triangles_drawn;
        elm_status rc = draw_scene(c, ps, cancel, map);
        if (rc != ELM_OK)
            return rc;
        drawn_tile = map->triangles_drawn != drawn;
        if (drawn_tile) {
            elm_gl.Finish();
            double t2 = now();
            st->render += t2 - t1;
            t1 = t2;
            elm_gl.PixelStorei(GL_PACK_ALIGNMENT, 4);
            elm_gl.PixelStorei(GL_PACK_ROW_LENGTH, (GLint)res);
            if (planes[0]) {
                elm_gl.ReadBuffer(GL_COLOR_ATTACHMENT1);
                elm_gl.ReadPixels(0, 0, w, h, GL_RGB, GL_FLOAT, planes[0] + off * 3);
            }
            for (int k = 0; keep && k < 4; k++) {
                elm_gl.ReadBuffer(GL_COLOR_ATTACHMENT2 + (GLenum)k);
                elm_gl.ReadPixels(0, 0, w, h, GL_RGBA, GL_FLOAT, vc->g[k] + off * 4);
            }
            elm_gl.PixelStorei(GL_PACK_ROW_LENGTH, 0);
            st->readback += now() - t1;
            t1 = now();
        }
        if (keep)
            vc->tile_drawn[ti] = (uint8_t)drawn_tile;
    }
    if (!drawn_tile) {
        /* nothing in this tile's frustum: it stays clear */
        for (int y = 0; y < h; y++) {
            float *row = dst + (size_t)y * res * 4;
            for (int x = 0; x < w; x++)
                memcpy(row + 4 * x, clear_light, sizeof clear_light);
        }
        st->render += now() - t1;
        return ELM_OK;
    }
    /* the view pass */
    const elm_light *l = ps->light;
    const int env = planes[3] != NULL;
    const int v = (l->type == ELM_LIGHT_DIRECTIONAL) + 2 * env;
    elm_gl.BindFramebuffer(GL_FRAMEBUFFER, c->view_fbo);
    {
        const GLenum bufs[4] = { GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, GL_COLOR_ATTACHMENT2,
                                 GL_COLOR_ATTACHMENT3 };
        elm_gl.DrawBuffers(env ? 4 : 3, bufs);
    }
    elm_gl.Viewport(0, 0, w, h);
    elm_gl.Disable(GL_DEPTH_TEST);
    elm_gl.Disable(GL_CULL_FACE);
    elm_gl.UseProgram(c->view_prog[v]);
    elm_gl.Uniform3fv(c->vu_cam[v], 1, ps->cam);
    elm_gl.Uniform1i(c->vu_model[v], ps->params->camera.model == ELM_MODEL_PAPER ? 2 : 1);
    elm_gl.Uniform3fv(c->vu_ambient[v], 1, ps->params->ambient);
    if (env) {
        elm_gl.UniformMatrix4fv(c->vu_env_xf[v], 1, GL_FALSE, ps->env_xf);
        elm_gl.UniformMatrix3fv(c->vu_env_nxf[v], 1, GL_FALSE, ps->env_nxf);
        elm_gl.UniformMatrix3fv(c->vu_env_rot[v], 1, GL_FALSE, ps->env_rot);
        elm_gl.Uniform3fv(c->vu_env_eye[v], 1, ps->env_eye);
        elm_gl.Uniform1f(c->vu_env_maxlod[v], ps->env_maxlod);
        double co = cos(l->outer_cone), ci = cos(l->inner_cone);
        double sc = 1.0 / fmax(0.001, ci - co);     /* as draw_scene */
        elm_gl.Uniform3fv(c->vu_spot_dir[v], 1, ps->spot_dir);
        elm_gl.Uniform1f(c->vu_spot_scale[v], (float)sc);
        elm_gl.Uniform1f(c->vu_spot_offset[v], (float)(-co * sc));
        elm_gl.Uniform1i(c->vu_spot[v], l->type == ELM_LIGHT_SPOT);
        elm_gl.Uniform1f(c->vu_range[v], l->range);
    }
    for (int k = 0; k < 4; k++) {
        elm_gl.ActiveTexture(GL_TEXTURE0 + (GLenum)k);
        elm_gl.BindTexture(GL_TEXTURE_2D, c->gbuf_tex[k]);
    }
    elm_gl.BindVertexArray(c->view_vao);
    elm_gl.DrawArrays(GL_TRIANGLES, 0, 3);
    elm_gl.BindVertexArray(0);
    for (int k = 3; k >= 0; k--) {
        elm_gl.ActiveTexture(GL_TEXTURE0 + (GLenum)k);
        elm_gl.BindTexture(GL_TEXTURE_2D, 0);
    }
    elm_gl.Finish();
    double t2 = now();
    st->render += t2 - t1;
    elm_gl.PixelStorei(GL_PACK_ALIGNMENT, 4);
    elm_gl.PixelStorei(GL_PACK_ROW_LENGTH, (GLint)res);
    elm_gl.ReadBuffer(GL_COLOR_ATTACHMENT0);
    elm_gl.ReadPixels(0, 0, w, h, GL_RGBA, GL_FLOAT, dst);
    elm_gl.ReadBuffer(GL_COLOR_ATTACHMENT1);
    elm_gl.ReadPixels(0, 0, w, h, GL_RGB, GL_FLOAT, planes[1] + off * 3);
    elm_gl.ReadBuffer(GL_COLOR_ATTACHMENT2);
    elm_gl.ReadPixels(0, 0, w, h, GL_RGB, GL_FLOAT, planes[2] + off * 3);
    if (env) {
        elm_gl.ReadBuffer(GL_COLOR_ATTACHMENT3);
        elm_gl.ReadPixels(0, 0, w, h, GL_RGB, GL_FLOAT, planes[3] + off * 3);
    }
    elm_gl.PixelStorei(GL_PACK_ROW_LENGTH, 0);
    elm_gl.BindFramebuffer(GL_FRAMEBUFFER, c->fbo);
    elm_gl.Enable(GL_DEPTH_TEST);
    elm_gl.DepthFunc(GL_GREATER);
    GLenum e = elm_gl.GetError();
    if (e != GL_NO_ERROR) {
        elm_logf(&c->log, 0, "GL error 0x%x while rendering", e);
        return ELM_ERR_GL;
    }
    st->readback += now() - t2;
    return ELM_OK;
}

elm_status elm_bake_run(elm_context *c, const elm_scene *scene, const elm_light *light,
                        const elm_bake_params *params, volatile int *cancel,
                        elm_bake_stats *stats, elm_map **out_map)
{
    *out_map = NULL;
    elm_bake_stats st;
    memset(&st, 0, sizeof st);
    elm_status rc;
    if (c->gpu.scene != scene) {
        double t0 = now();
        rc = elm_context_upload(c, scene);
        if (rc != ELM_OK)
            return rc;
        st.upload = now() - t0;
    }

    double t_setup = now();
    uint32_t res = params->resolution;
    int faces = params->layout == ELM_LAYOUT_CUBE ? 6 : 1;
    GLuint cookie_tex = 0, env_tex = 0;
    elm_map *map = calloc(1, sizeof *map);
    if (!map)
        return ELM_ERR_OUT_OF_MEMORY;
    map->layout = params->layout;
    map->width = res;
    map->height = res * (uint32_t)faces;
    size_t texels = (size_t)map->width * map->height;
    map->pixels = elm_big_alloc(texels * 4 * sizeof(float));
    if (!params->no_incident)
        map->incident = elm_big_calloc(texels * 3, sizeof(float));    /* tiles with nothing drawn stay 0 */
    const int view = params->camera.model != ELM_MODEL_LAMBERT;
    if (view) {
        map->camera = params->camera;
        map->diffuse = elm_big_calloc(texels * 3, sizeof(float));
        map->specular = elm_big_calloc(texels * 3, sizeof(float));
    }
    /* the environment's reflection: view-dependent, so the view pass's */
    const elm_environment *env = view ? params->environment : NULL;
    if (env) {
        map->reflection = elm_big_calloc(texels * 3, sizeof(float));
        snprintf(map->environment_name, sizeof map->environment_name, "%s", env->name);
        map->environment_digest = env->digest;
    }
    float *const planes[4] = { map->incident, map->diffuse, map->specular, map->reflection };   /* 3 floats a texel */
    /* Camera-aware: the view-independent part (the G-buffer, the shadow
     * channel in it, the incident layer) from the last bake of the same
     * light when shared (hit), or rendered and kept for the next camera. */
    view_cache *vc = &c->vc;
    int hit = 0, keep = 0;
    elm_bake_params key;
    if (view) {
        key = *params;
        memset(&key.camera, 0, sizeof key.camera);
        /* nor on the environment: the view pass adds its reflection */
        key.environment = NULL;
        key.environment_world = 0;
        hit = c->share_views && vc->valid && vc->scene == scene && vc->texels == texels &&
              memcmp(&vc->light, light, sizeof *light) == 0 && memcmp(&vc->params, &key, sizeof key) == 0;
        if (!hit && c->share_views) {
            view_cache_release(vc);
            size_t ntiles_all = (size_t)faces * (((size_t)res + TILE_MAX - 1) / TILE_MAX) *
                                (((size_t)res + TILE_MAX - 1) / TILE_MAX);
            if (texels <= VIEW_CACHE_MAX / (16 * 4 + 12)) {
                keep = 1;
                for (int k = 0; k < 4; k++)
                    keep &= (vc->g[k] = elm_big_alloc(texels * 4 * sizeof(float))) != NULL;
                if (map->incident)
                    keep &= (vc->incident = elm_big_alloc(texels * 3 * sizeof(float))) != NULL;
                keep &= (vc->tile_drawn = calloc(ntiles_all, 1)) != NULL;
                if (!keep)
                    view_cache_release(vc);
            }
        }
    }
    if (!map->pixels || (!params->no_incident && !map->incident) || (view && (!map->diffuse || !map->specular)) ||
        (env && !map->reflection)) {
        elm_logf(&c->log, 0, "out of memory for a %ux%u map", map->width, map->height);
        elm_map_destroy(map);
        return ELM_ERR_OUT_OF_MEMORY;
    }
    int tile = res < TILE_MAX ? (int)res : TILE_MAX;
    rc = ensure_fbo(c, tile);
    if (rc == ELM_OK && view) {
        elm_gl.BindFramebuffer(GL_FRAMEBUFFER, c->fbo);
        rc = ensure_view_targets(c);
        if (rc == ELM_OK && env)
            rc = ensure_refl_target(c);
        if (rc == ELM_OK && !view_program(c, (light->type == ELM_LIGHT_DIRECTIONAL) + 2 * (env != NULL)))
            rc = ELM_ERR_GL;
        if (rc == ELM_OK)
            rc = elm_gpu_scene_upload_extras(&c->gpu, scene, &c->log);
    }
    if (rc != ELM_OK)
        goto fail;
    cookie_tex = cookie_upload(scene, light);
    if (env)
        env_tex = env_upload(env);
    st.setup = now() - t_setup;

    elm_gl.BindFramebuffer(GL_FRAMEBUFFER, c->fbo);
    {
        /* without the layer, the shader's second output goes nowhere */
        const GLenum bufs[6] = { GL_COLOR_ATTACHMENT0, map->incident ? GL_COLOR_ATTACHMENT1 : GL_NONE,
                                 GL_COLOR_ATTACHMENT2, GL_COLOR_ATTACHMENT3, GL_COLOR_ATTACHMENT4,
                                 GL_COLOR_ATTACHMENT5 };
        elm_gl.DrawBuffers(view ? 6 : 2, bufs);
    }
    elm_gl.ClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE);
    elm_gl.Enable(GL_DEPTH_TEST);
    elm_gl.DepthFunc(GL_GREATER);
    elm_gl.DepthMask(GL_TRUE);

    pass ps;
    ps.scene = scene;
    ps.light = light;
    ps.params = params;
    double base_proj[16];
    reversed_proj(params, base_proj);
    if (params->orthographic) {
        ps.wscale = 0.0;
        ps.wconst = 2.0 * fmax(params->ortho_half[0], params->ortho_half[1]) / res;
    } else {
        ps.wscale = 2.0 * tan(params->fov / 2.0) / res;
        ps.wconst = 0.0;
    }
    int ntiles = (int)((res + (uint32_t)tile - 1) / (uint32_t)tile);
    uint64_t units = (uint64_t)faces * (uint64_t)ntiles * (uint64_t)ntiles, units_done = 0;
    for (int face = 0; face < faces; face++) {
        if (faces == 6)
            elm_cube_face_view(params, face, ps.view);
        else
            memcpy(ps.view, params->view, sizeof ps.view);
        /* Spot direction in this face's eye space. */
        double dir_w[3] = { light->direction[0], light->direction[1], light->direction[2] };
        for (int r = 0; r < 3; r++)
            ps.spot_dir[r] = (float)(ps.view[r] * dir_w[0] + ps.view[4 + r] * dir_w[1] + ps.view[8 + r] * dir_w[2]);
        if (light->cookie) {
            double frame[16], inv[16], xf[16];
            elm_mat4_look_dir(light->position, light->direction, light->up, frame);
            elm_mat4_invert(ps.view, inv);
            elm_mat4_mul(frame, inv, xf);
            elm_to_float(xf, ps.cookie_xf, 16);
            double k = light->type == ELM_LIGHT_SPOT ? 1.0 / tan(light->outer_cone) : 0.0;
            ps.cookie_k[0] = (float)(light->type == ELM_LIGHT_DIRECTIONAL ? 1.0 / light->cookie_extent[0] : k);
            ps.cookie_k[1] = (float)(light->type == ELM_LIGHT_DIRECTIONAL ? 1.0 / light->cookie_extent[1] : k);
        }
        double cam_e[3];
        elm_mat4_transform_point(ps.view, params->camera.position, cam_e);
        elm_to_float(cam_e, ps.cam, 3);
        if (env) {
            /* the reflection's space: the camera's eye space (the paper's
             * Viewing = Cview; this face's eye space to it by Cview Lview^-1,
             * the camera at its origin, Cview^-1 back to the environment's
             * world axes), or world for the comparison test */
            double linv[16], xf[16], rot[16];
            elm_mat4_invert(ps.view, linv);
            if (params->environment_world) {
                memcpy(xf, linv, sizeof xf);
                elm_mat4_identity(rot);
                elm_to_float(params->camera.position, ps.env_eye, 3);
            } else {
                elm_mat4_mul(params->camera.view, linv, xf);
                elm_mat4_invert(params->camera.view, rot);
                ps.env_eye[0] = ps.env_eye[1] = ps.env_eye[2] = 0.0f;
            }
            elm_to_float(xf, ps.env_xf, 16);
            elm_normal_matrix(xf, ps.env_nxf);
            for (int col = 0; col < 3; col++)
                for (int row = 0; row < 3; row++)
                    ps.env_rot[3 * col + row] = (float)rot[4 * col + row];
            ps.env_maxlod = (float)(env->levels - 1);
        }
        for (int ty = 0; ty < ntiles; ty++)
            for (int tx = 0; tx < ntiles; tx++) {
                /* Tile in texels (GL bottom-up y), and its NDC window. */
                int x0 = tx * tile, y0 = ty * tile;
                int w = (int)res - x0 < tile ? (int)res - x0 : tile;
                int h = (int)res - y0 < tile ? (int)res - y0 : tile;
                double nx0 = 2.0 * x0 / res - 1.0, nx1 = 2.0 * (x0 + w) / res - 1.0;
                double ny0 = 2.0 * y0 / res - 1.0, ny1 = 2.0 * (y0 + h) / res - 1.0;
                double narrow[16];
                elm_mat4_identity(narrow);
                narrow[0] = 2.0 / (nx1 - nx0);
                narrow[12] = -(nx1 + nx0) / (nx1 - nx0);
                narrow[5] = 2.0 / (ny1 - ny0);
                narrow[13] = -(ny1 + ny0) / (ny1 - ny0);
                elm_mat4_mul(narrow, base_proj, ps.proj);

                if (view) {
                    rc = view_tile(c, &ps, &(view_tile_job){ .map = map, .planes = planes, .hit = hit, .keep = keep,
                                                             .face = face, .tix = ty * ntiles + tx, .ntiles = ntiles,
                                                             .x0 = x0, .y0 = y0, .w = w, .h = h, .cancel = cancel,
                                                             .st = &st });
                    if (rc != ELM_OK)
                        goto fail;
                    if (c->progress.fn)
                        c->progress.fn(c->progress.user, ++units_done, units);
                    continue;
                }
                double t1 = now();
                elm_gl.Viewport(0, 0, w, h);
                const float clear_light[4] = { 0, 0, 0, -1 }, zero = 0.0f;   /* A < 0: empty */
                elm_gl.ClearBufferfv(GL_COLOR, 0, clear_light);
                for (int k = 0; k < 3; k++)
                    if (planes[k]) {
                        const float zero4[4] = { 0, 0, 0, 0 };
                        elm_gl.ClearBufferfv(GL_COLOR, 1 + k, zero4);
                    }
                elm_gl.ClearBufferfv(GL_DEPTH, 0, &zero);
                uint64_t drawn = map->triangles_drawn;
                rc = draw_scene(c, &ps, cancel, map);
                if (rc != ELM_OK)
                    goto fail;
                float *dst = map->pixels + (((size_t)face * res + (size_t)y0) * res + (size_t)x0) * 4;
                if (map->triangles_drawn == drawn) {
                    /* Nothing in this tile's frustum: it stays clear, and
                     * is filled here without rendering or reading back. */
                    for (int y = 0; y < h; y++) {
                        float *row = dst + (size_t)y * res * 4;
                        for (int x = 0; x < w; x++)
                            memcpy(row + 4 * x, clear_light, sizeof clear_light);
                    }
                    st.render += now() - t1;
                    continue;
                }
                elm_gl.Finish();
                double t2 = now();
                st.render += t2 - t1;
                /* Straight into the map, in GL's bottom-up row order: the
                 * face's rows res-1-y for single maps are flipped once at
                 * the end. */
                elm_gl.PixelStorei(GL_PACK_ALIGNMENT, 4);
                elm_gl.PixelStorei(GL_PACK_ROW_LENGTH, (GLint)res);
                elm_gl.ReadBuffer(GL_COLOR_ATTACHMENT0);
                elm_gl.ReadPixels(0, 0, w, h, GL_RGBA, GL_FLOAT, dst);
                for (int k = 0; k < 3; k++)
                    if (planes[k]) {
                        elm_gl.ReadBuffer(GL_COLOR_ATTACHMENT1 + (GLenum)k);
                        elm_gl.ReadPixels(0, 0, w, h, GL_RGB, GL_FLOAT,
                                          planes[k] + (((size_t)face * res + (size_t)y0) * res + (size_t)x0) * 3);
                    }
                elm_gl.PixelStorei(GL_PACK_ROW_LENGTH, 0);
                GLenum e = elm_gl.GetError();
                if (e != GL_NO_ERROR) {
                    elm_logf(&c->log, 0, "GL error 0x%x while rendering", e);
                    rc = ELM_ERR_GL;
                    goto fail;
                }
                st.readback += now() - t2;
                if (c->progress.fn)
                    c->progress.fn(c->progress.user, ++units_done, units);
            }
    }

    if (view && hit) {
        if (map->incident)
            memcpy(map->incident, vc->incident, texels * 3 * sizeof(float));
        map->triangles_drawn = vc->triangles_drawn;
        map->triangles_culled = vc->triangles_culled;
        st.shared = 1;
        snprintf(st.shared_from, sizeof st.shared_from, "%s", vc->camera);
    } else if (view && keep) {
        if (map->incident)
            memcpy(vc->incident, map->incident, texels * 3 * sizeof(float));
        vc->scene = scene;
        vc->light = *light;
        vc->params = key;
        vc->texels = texels;
        vc->triangles_drawn = map->triangles_drawn;
        vc->triangles_culled = map->triangles_culled;
        snprintf(vc->camera, sizeof vc->camera, "%s", params->camera.name);
        vc->valid = 1;
    }
    /* A single map is stored top row first (the light's up is up in the
     * image); cube faces stay in GL's cube-map memory order (row 0 is
     * t = 0), which puts the light frame's +Y at the top of the four side
     * faces and lets a reader upload a face to a cube map as is. */
    double t3 = now();
    if (faces == 1) {
        size_t row_bytes = (size_t)res * 4 * sizeof(float);
        float *tmp = malloc(row_bytes);
        if (!tmp) {
            rc = ELM_ERR_OUT_OF_MEMORY;
            goto fail;
        }
        for (uint32_t y = 0; y < res / 2; y++) {
            float *a = map->pixels + (size_t)y * res * 4, *b = map->pixels + (size_t)(res - 1 - y) * res * 4;
            memcpy(tmp, a, row_bytes);
            memcpy(a, b, row_bytes);
            memcpy(b, tmp, row_bytes);
        }
        for (int p = 0; p < 4; p++)
            for (uint32_t y = 0; planes[p] && y < res / 2; y++) {
                float *a = planes[p] + (size_t)y * res * 3;
                float *b = planes[p] + (size_t)(res - 1 - y) * res * 3;
                for (size_t k = 0; k < (size_t)res * 3; k++) {
                    float t = a[k];
                    a[k] = b[k];
                    b[k] = t;
                }
            }
        free(tmp);
    }
    /* Fit near/far to what the light sees, then encode A. */
    double zmin = INFINITY, zbmax = -INFINITY;
    uint64_t covered = 0;
    for (size_t i = 0; i < texels; i++) {
        float zb = map->pixels[4 * i + 3];
        if (zb < 0.0f)
            continue;
        covered++;
        if (zb < zmin) zmin = zb;
        if (zb > zbmax) zbmax = zb;
    }
    double nearp = params->near_plane > 0 ? params->near_plane : (covered ? zmin : params->clip_near);
    double farp = params->far_plane > 0 ? params->far_plane : (covered ? zbmax : params->clip_far);
    if (!(farp > nearp))
        farp = nearp + fmax(1e-6, 1e-6 * fabs(nearp));
    /* Integer maps round to the nearest step: one more step of bias keeps
     * lit texels lit, and far grows by it so f stays >= 0. */
    double quant = 0.0;
    if (params->depth_bits < 32) {
        double steps = (double)((1u << params->depth_bits) - 1u);
        quant = (farp - nearp) / (steps - 1.0);
        if (params->far_plane <= 0)
            farp += quant;
    }
    double inv = 1.0 / (farp - nearp);
    for (size_t i = 0; i < texels; i++) {
        float *px = map->pixels + 4 * i;
        if (px[3] < 0.0f) {
            px[3] = EMPTY_FLOAT;
            continue;
        }
        px[3] = (float)((farp - (px[3] + quant)) * inv);
    }
    map->covered_texels = covered;
    map->near_plane = nearp;
    map->far_plane = farp;
    map->bias_constant = params->bias_constant;
    map->bias_slope = params->bias_slope;
    map->bias_absolute = params->bias_absolute;
    map->empty_value = EMPTY_FLOAT;
    memcpy(map->ambient, params->ambient, sizeof map->ambient);
    map->light_range = light->type == ELM_LIGHT_DIRECTIONAL ? 0.0 : light->range;
    memcpy(map->view, params->view, sizeof map->view);
    if (params->orthographic)
        elm_mat4_ortho(-params->ortho_half[0], params->ortho_half[0], -params->ortho_half[1],
                       params->ortho_half[1], nearp, farp, map->proj);
    else
        elm_mat4_perspective(params->fov, 1.0, nearp, farp, map->proj);
    st.encode = now() - t3;
    if (stats)
        *stats = st;
    *out_map = map;
    map = NULL;
    rc = ELM_OK;
fail:
    elm_map_destroy(map);
    if (cookie_tex)
        elm_gl.DeleteTextures(1, &cookie_tex);
    if (env_tex)
        elm_gl.DeleteTextures(1, &env_tex);
    return rc;
}

void elm_map_destroy(elm_map *map)
{
    if (!map)
        return;
    elm_big_free(map->pixels);
    elm_big_free(map->incident);
    elm_big_free(map->diffuse);
    elm_big_free(map->specular);
    elm_big_free(map->reflection);
    free(map);
}
