/* shade.c - the final pass's map lookups in a fragment shader (the
 * paper's way): elm_apply_desc.shade = ELM_SHADE_GPU (the default on a
 * hardware GL; on llvmpipe the exact path measured faster, see elm.h).
 *
 * The G-buffer apply.c rendered stays on the GPU; per tile a base pass
 * writes base + emissive into an RGBA32F target, then one full-screen pass
 * per map adds that map's contribution (additive blending) and writes its
 * mask byte into an R8UI target, read back only when masks are asked for.
 * Each map's layers are float textures of its texel grid (a cube map as
 * its six faces stacked, as elm_map holds it), fetched texel by texel.
 *
 * The shader is apply.c's exact path (lookup_single, lookup_cube, tap,
 * finish, mask_value; see elm.h for the rules) transcribed to GLSL in
 * float: the same taps and weights, the same receiver-plane depth per tap
 * (the affine ray form of plane_depth_fast), the same N.L facing rule, the
 * same receiver tolerance, the same incident-layer shading (glTF maps: the
 * same elm_brdf_gltf, VAR_BRDF). Where float
 * and double part (results/gpu-shade.md, test_stress's "GPU shade" row):
 * a receiver within float rounding of a tie (f_r = A, a tap on a texel or
 * frustum boundary, lit * 255 at k + 1/2), and the sums in float. The
 * receiver's position is the camera-relative float of the G-buffer in both.
 * The ambiguity list of --edges exact needs per-pixel double information:
 * apply.c shades on the CPU whenever edges are asked for. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "apply.h"

enum { UNIT_GBUF = 0, UNIT_LAYER = 4, UNIT_PBR = UNIT_LAYER + MAP_LAYERS };

typedef struct map_prog {
    GLuint id;
    GLint u_v3, u_veye, u_nmat, u_proj, u_ortho, u_w, u_h, u_farp, u_range, u_inv_range, u_empty, u_quant,
        u_light_range, u_texel, u_bias, u_ambient, u_oc, u_dc;
    GLint u_lpos, u_ldir, u_cam_ortho, u_cam_back;     /* VAR_BRDF */
} map_prog;

/* Map programs are compiled per variant (on first use): cube or single,
 * nearest or PCF of a radius, with or without the incident layer; the
 * constants let the compiler unroll the taps and drop the other paths. */
enum { VAR_CUBE = 1, VAR_NEAREST = 2, VAR_INC = 4, VAR_BRDF = 8, VARIANTS = 16 };

struct shade_gpu {
    GLuint base_prog;
    GLint u_base, u_base_ambient;
    map_prog map[VARIANTS][ELM_PCF_MAX_RADIUS + 1];
    GLuint vao, fbo, acc_tex, mask_tex;
    int fbo_w, fbo_h;
    float *acc;
    uint8_t *mask;
};

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static const char *vs_src =
    "void main() {\n"
    "    // one triangle over the whole viewport\n"
    "    gl_Position = vec4(float((gl_VertexID & 1) * 4 - 1), float((gl_VertexID >> 1) * 4 - 1), 0.0, 1.0);\n"
    "}\n";

/* The G-buffer (apply.c): rel. position | albedo, ns.x | emissive, ns.y |
 * geometric normal, ns.z. */
static const char *fs_src =
    "uniform sampler2D u_gpos, u_galb, u_gemi, u_gnrm;\n"
    "layout(location = 0) out vec4 o_color;\n"
    "layout(location = 1) out uint o_mask;\n"
    "#if BASE_PASS\n"
    "uniform int u_base;\n"
    "uniform vec3 u_base_ambient;\n"
    "void main() {\n"
    "    ivec2 p = ivec2(gl_FragCoord.xy);\n"
    "    o_mask = 128u;\n"
    "    if (!(texelFetch(u_gpos, p, 0).a > 0.5)) { o_color = vec4(0.0); return; }\n"
    "    vec3 a = texelFetch(u_galb, p, 0).rgb;\n"
    "    vec3 acc = u_base == 1 ? u_base_ambient * a : u_base == 2 ? a : vec3(0.0);\n"
    "    o_color = vec4(acc + texelFetch(u_gemi, p, 0).rgb, 1.0);\n"
    "}\n"
    "#else\n"
    "uniform sampler2D u_map;       // LAYER_MAIN: RGB light channel, A shadow channel\n"
    "uniform sampler2D u_inc;       // LAYER_INCIDENT (USE_INC)\n"
    "uniform mat3 u_v3;             // world-to-light rotation part\n"
    "uniform vec3 u_veye;           // the camera's eye in the light's frame\n"
    "uniform mat3 u_nmat;           // world-to-light normal matrix\n"
    "uniform mat4 u_proj;\n"
    "uniform int u_ortho, u_w, u_h;\n"
    "// CUBE, NEAREST, RADIUS, USE_INC: the variant (shade.c)\n"
    "uniform float u_farp, u_range, u_inv_range, u_empty, u_quant, u_light_range;\n"
    "uniform vec3 u_texel;          // x, y: texel footprint per unit of depth\n"
    "uniform vec3 u_bias;           // constant, slope, absolute\n"
    "uniform vec3 u_ambient;\n"
    "uniform vec3 u_oc[3], u_dc[3]; // texel ray: o = oc0 + x oc1 + y oc2, d = dc0 + ...\n"
    "#if BRDF\n"
    "// glTF maps: the camera's material (apply.c's targets 4, 5: normal-mapped\n"
    "// shading normal, metallic | roughness, occlusion) and elm_brdf_gltf\n"
    "uniform sampler2D u_gpbr0, u_gpbr1;\n"
    "uniform vec3 u_lpos;           // the light relative to the camera's eye (world axes)\n"
    "uniform vec3 u_ldir;           // towards the light (orthographic maps)\n"
    "uniform int u_cam_ortho;\n"
    "uniform vec3 u_cam_back;       // V of an orthographic camera\n"
    "const float PI = 3.14159265358979;\n"
    "// returns false where elm_brdf_gltf returns 0\n"
    "bool brdf_gltf(vec3 n, vec3 v, vec3 l, vec3 c, float metal, float rough, out vec3 fd, out vec3 fs) {\n"
    "    fd = vec3(0.0); fs = vec3(0.0);\n"
    "    float nl = dot(n, l);\n"
    "    if (!(nl > 0.0)) return false;\n"
    "    float nv = clamp(dot(n, v), 0.0, 1.0);\n"
    "    nl = min(nl, 1.0);\n"
    "    vec3 h = l + v;\n"
    "    float hl = length(h);\n"
    "    if (!(hl > 0.0)) return false;\n"
    "    h /= hl;\n"
    "    float nh = clamp(dot(n, h), 0.0, 1.0), vh = min(abs(dot(v, h)), 1.0);\n"
    "    metal = clamp(metal, 0.0, 1.0); rough = clamp(rough, 0.0, 1.0);\n"
    "    float a = max(rough * rough, 0.001), a2 = a * a;\n"
    "    float gv = nl * sqrt(nv * nv * (1.0 - a2) + a2), gl = nv * sqrt(nl * nl * (1.0 - a2) + a2);\n"
    "    float vis = gv + gl > 0.0 ? 0.5 / (gv + gl) : 0.0;\n"
    "    float t = nh * nh * (a2 - 1.0) + 1.0;\n"
    "    float spec = vis * (a2 / (PI * t * t));\n"
    "    float w = 1.0 - vh, w5 = w * w * w * w * w, f_diel = 0.04 + 0.96 * w5;\n"
    "    fd = (1.0 - metal) * (1.0 - f_diel) * c / PI;\n"
    "    fs = (1.0 - metal) * f_diel * spec + metal * spec * (c + (1.0 - c) * w5);\n"
    "    return true;\n"
    "}\n"
    "#endif\n"
    "const vec3 CA[6] = vec3[6](vec3(1, 0, 0), vec3(-1, 0, 0), vec3(0, 1, 0), vec3(0, -1, 0), vec3(0, 0, 1),\n"
    "                           vec3(0, 0, -1));\n"
    "const vec3 CS[6] = vec3[6](vec3(0, 0, -1), vec3(0, 0, 1), vec3(1, 0, 0), vec3(1, 0, 0), vec3(1, 0, 0),\n"
    "                           vec3(-1, 0, 0));\n"
    "const vec3 CT[6] = vec3[6](vec3(0, -1, 0), vec3(0, -1, 0), vec3(0, 0, 1), vec3(0, 0, -1), vec3(0, -1, 0),\n"
    "                           vec3(0, -1, 0));\n"
    "struct Acc { float w_all, w_pass, w_rgb, w_inc; vec3 rgb, inc; };\n"
    "struct Hit { bool covered, has_ndl; float lit, seen, ndl; vec3 rgb, inc; };\n"
    "bool finite(float v) { return !isinf(v) && !isnan(v); }\n"
    "void tap(ivec2 t, float z, float tol, float w, inout Acc a) {\n"
    "    vec4 tx = texelFetch(u_map, t, 0);\n"
    "    a.w_all += w;\n"
    "    if (tx.a == u_empty) { a.w_pass += w; return; }\n"
    "    if ((u_farp - z) * u_inv_range < tx.a) return;\n"
    "    a.w_pass += w;\n"
    "    if (USE_INC != 0) {            // every passing texel that saw geometry\n"
    "        a.w_inc += w;\n"
    "        a.inc += w * texelFetch(u_inc, t, 0).rgb;\n"
    "    }\n"
    "    if ((u_farp - tx.a * u_range) - z > tol) return;   // saw another surface\n"
    "    a.w_rgb += w;\n"
    "    a.rgb += w * tx.rgb;\n"
    "}\n"
    "void finish(Acc a, inout Hit h) {\n"
    "    h.covered = true;\n"
    "    h.lit = a.w_all > 0.0 ? a.w_pass / a.w_all : 0.0;\n"
    "    h.rgb = a.w_rgb > 0.0 ? a.rgb * (h.lit / a.w_rgb) : vec3(0.0);\n"
    "    h.inc = a.w_inc > 0.0 ? a.inc * (h.lit / a.w_inc) : vec3(0.0);\n"
    "    h.seen = a.w_inc > 0.0 ? h.lit : 0.0;\n"
    "}\n"
    "float facing(vec3 pl, vec3 n, out float tan_theta) {\n"
    "    vec3 L = u_ortho != 0 ? vec3(0.0, 0.0, 1.0) : -pl;\n"
    "    float nn = sqrt(dot(n, n) * dot(L, L));\n"
    "    float c = nn > 0.0 ? dot(n, L) / nn : 1.0;\n"
    "    tan_theta = c > 0.0 ? sqrt(max(0.0, 1.0 - c * c)) / c : 10.0;\n"
    "    return c;\n"
    "}\n"
    "float tolerance(float w, float tan_theta, float z) {\n"
    "    if (!(tan_theta < 10.0)) tan_theta = 10.0;\n"
    "    return 2.0 * ((u_bias.x + 1.0) * w + u_bias.y * 1.41421356 * w * tan_theta + u_bias.z) +\n"
    "           2.0 * u_quant + 1e-5 * abs(z);\n"
    "}\n"
    "int cube_face(vec3 d, out float ma, out float sc, out float tc) {\n"
    "    vec3 a = abs(d);\n"
    "    int f = a.x >= a.y && a.x >= a.z ? (d.x >= 0.0 ? 0 : 1) : a.y >= a.z ? (d.y >= 0.0 ? 2 : 3)\n"
    "                                                                        : (d.z >= 0.0 ? 4 : 5);\n"
    "    ma = dot(d, CA[f]);\n"
    "    sc = dot(d, CS[f]) / ma;\n"
    "    tc = dot(d, CT[f]) / ma;\n"
    "    return f;\n"
    "}\n"
    "ivec2 cube_texel(int f, float sc, float tc) {\n"
    "    int i = clamp(int(floor((sc + 1.0) * 0.5 * float(u_w))), 0, u_w - 1);\n"
    "    int j = clamp(int(floor((tc + 1.0) * 0.5 * float(u_w))), 0, u_w - 1);\n"
    "    return ivec2(i, f * u_w + j);\n"
    "}\n"
    "float weight(int l, int n, float a) { return l == 0 ? 1.0 - a : l == n - 1 ? a : 1.0; }\n"
    "Hit lookup(vec3 pl, bool has_n, vec3 nl, vec3 sl, float c) {\n"
    "    Hit h = Hit(false, false, 0.0, 0.0, 0.0, vec3(0.0), vec3(0.0));\n"
    "    Acc a = Acc(0.0, 0.0, 0.0, 0.0, vec3(0.0), vec3(0.0));\n"
    "    float tan_theta = 10.0, z, tol, uu, vv;\n"
    "    int f = 0;\n"
    "    float x = 0.0, y = 0.0;\n"
    "    if (CUBE == 0) {\n"
    "        vec4 clip = u_proj * vec4(pl, 1.0);\n"
    "        if (!(clip.w > 0.0)) return h;                       // behind the light\n"
    "        x = clip.x / clip.w; y = clip.y / clip.w;\n"
    "        if (!(abs(x) <= 1.0 && abs(y) <= 1.0)) return h;     // outside the frustum\n"
    "        z = -pl.z;\n"
    "        if (has_n && (h.ndl = facing(pl, sl, tan_theta)) <= 0.0) { h.covered = true; return h; }\n"
    "        tol = tolerance(clip.w * max(u_texel.x, u_texel.y), tan_theta, z);\n"
    "        uu = (x + 1.0) * 0.5 * float(u_w); vv = (1.0 - y) * 0.5 * float(u_h);\n"
    "    } else {\n"
    "        float sc, tc;\n"
    "        f = cube_face(pl, z, sc, tc);\n"
    "        if (!(z > 0.0) || !finite(sc) || !finite(tc)) return h;   // at the light itself\n"
    "        if (has_n && (h.ndl = facing(pl, sl, tan_theta)) <= 0.0) { h.covered = true; return h; }\n"
    "        tol = tolerance(z * u_texel.x, tan_theta, z);\n"
    "        uu = (sc + 1.0) * 0.5 * float(u_w); vv = (tc + 1.0) * 0.5 * float(u_w);\n"
    "    }\n"
    "    h.has_ndl = has_n;\n"
    "    if (NEAREST != 0) {\n"
    "        int i = clamp(int(floor(uu)), 0, u_w - 1), j = clamp(int(floor(vv)), 0, u_h - 1);\n"
    "        tap(CUBE != 0 ? ivec2(i, f * u_w + j) : ivec2(i, j), z, tol, 1.0, a);\n"
    "        finish(a, h);\n"
    "        return h;\n"
    "    }\n"
    "    uu -= 0.5; vv -= 0.5;\n"
    "    float fu = floor(uu), fv = floor(vv), ax = uu - fu, ay = vv - fv;\n"
    "    int n = 2 * RADIUS + 2, i0 = int(fu) - RADIUS, j0 = int(fv) - RADIUS;\n"
    "    // receiver plane against the texel rays (single maps: affine forms)\n"
    "    vec3 pa = vec3(0.0), pb = vec3(0.0);\n"
    "    float eps = 0.0;\n"
    "    if (CUBE == 0 && has_n) {\n"
    "        pa = vec3(dot(nl, u_oc[0]), dot(nl, u_oc[1]), dot(nl, u_oc[2]));\n"
    "        pb = vec3(dot(nl, u_dc[0]), dot(nl, u_dc[1]), dot(nl, u_dc[2]));\n"
    "        vec3 d = u_dc[0] + x * u_dc[1] + y * u_dc[2];\n"
    "        eps = 1e-6 * sqrt(dot(d, d) * dot(nl, nl));\n"
    "    }\n"
    "    for (int l = 0; l < n; l++) {\n"
    "        float wy = weight(l, n, ay);\n"
    "        if (wy <= 0.0) continue;\n"
    "        int j = j0 + l;\n"
    "        for (int k = 0; k < n; k++) {\n"
    "            float wx = weight(k, n, ax);\n"
    "            if (wx <= 0.0) continue;\n"
    "            int i = i0 + k;\n"
    "            if (CUBE == 0) {\n"
    "                int ic = clamp(i, 0, u_w - 1), jc = clamp(j, 0, u_h - 1);\n"
    "                float zt = z;\n"
    "                if (has_n) {\n"
    "                    float xt = 2.0 * (float(ic) + 0.5) / float(u_w) - 1.0;\n"
    "                    float yt = 1.0 - 2.0 * (float(jc) + 0.5) / float(u_h);\n"
    "                    vec3 q = vec3(1.0, xt, yt);\n"
    "                    float den = dot(pb, q);\n"
    "                    if (abs(den) > eps) {\n"
    "                        float t = (c - dot(pa, q)) / den;\n"
    "                        float oz = u_oc[0].z + xt * u_oc[1].z + yt * u_oc[2].z;\n"
    "                        float dz = u_dc[0].z + xt * u_dc[1].z + yt * u_dc[2].z;\n"
    "                        float zp = -(oz + t * dz);\n"
    "                        if (finite(zp) && zp < z) zt = zp;\n"
    "                    }\n"
    "                }\n"
    "                tap(ivec2(ic, jc), zt, tol, wx * wy, a);\n"
    "            } else {\n"
    "                float st = 2.0 * (float(i) + 0.5) / float(u_w) - 1.0;\n"
    "                float tt = 2.0 * (float(j) + 0.5) / float(u_w) - 1.0;\n"
    "                // beyond the face's edge the ray continues into the next face\n"
    "                vec3 d = CA[f] + st * CS[f] + tt * CT[f];\n"
    "                int tf = f;\n"
    "                ivec2 t;\n"
    "                if (i >= 0 && i < u_w && j >= 0 && j < u_w) {\n"
    "                    t = ivec2(i, f * u_w + j);\n"
    "                } else {\n"
    "                    float m2, s2, t2;\n"
    "                    tf = cube_face(d, m2, s2, t2);\n"
    "                    t = cube_texel(tf, s2, t2);\n"
    "                }\n"
    "                float zt = dot(pl, CA[tf]);\n"
    "                if (has_n) {\n"
    "                    float den = dot(nl, d);\n"
    "                    if (abs(den) > 1e-6 * sqrt(dot(d, d) * dot(nl, nl))) {\n"
    "                        float sp = c / den, zp = sp * dot(d, CA[tf]);\n"
    "                        if (sp > 0.0 && finite(zp) && zp < zt) zt = zp;\n"
    "                    }\n"
    "                }\n"
    "                tap(t, zt, tol, wx * wy, a);\n"
    "            }\n"
    "        }\n"
    "    }\n"
    "    finish(a, h);\n"
    "    return h;\n"
    "}\n"
    "uint mask_value(Hit h) {\n"
    "    if (!h.covered) return 128u;\n"
    "    if (NEAREST != 0 || h.lit >= 1.0) return h.lit > 0.0 ? 255u : 0u;\n"
    "    if (h.lit <= 0.0) return 0u;\n"
    "    int v = clamp(int(roundEven(255.0 * h.lit)), 1, 254);\n"
    "    if (v == 128) v = h.lit < 128.0 / 255.0 ? 127 : 129;\n"
    "    return uint(v);\n"
    "}\n"
    "float range_attenuation(float d, float range) {\n"
    "    float d2 = d * d;\n"
    "    if (!(d2 > 0.0)) return 0.0;\n"
    "    if (range <= 0.0) return 1.0 / d2;\n"
    "    float r = d / range;\n"
    "    return clamp(1.0 - r * r * r * r, 0.0, 1.0) / d2;\n"
    "}\n"
    "void main() {\n"
    "    ivec2 p = ivec2(gl_FragCoord.xy);\n"
    "    vec4 pos = texelFetch(u_gpos, p, 0);\n"
    "    if (!(pos.a > 0.5)) { o_color = vec4(0.0); o_mask = 128u; return; }\n"
    "    vec4 alb = texelFetch(u_galb, p, 0), emi = texelFetch(u_gemi, p, 0), nrm = texelFetch(u_gnrm, p, 0);\n"
    "    // the geometric normal of the side the camera sees, the shading\n"
    "    // normal turned to the same side (the shadow test's); away: the\n"
    "    // lighting's normal (glTF: reversed on a back face by its winding,\n"
    "    // pos.a 2) is -sw\n"
    "    vec3 nw = nrm.xyz, sw = vec3(alb.a, emi.a, nrm.a);\n"
    "    bool have_n = dot(nw, nw) > 0.25;\n"
    "    if (have_n && dot(nw, pos.xyz) > 0.0) nw = -nw;\n"
    "    bool have_s = have_n && dot(sw, sw) > 0.25;\n"
    "    bool flip_s = have_s && dot(sw, nw) < 0.0;\n"
    "    bool away = have_s && flip_s != (pos.a > 1.5);\n"
    "    if (flip_s) sw = -sw;\n"
    "    vec3 pl = u_v3 * pos.xyz + u_veye;\n"
    "    vec3 nl = u_nmat * nw, sl = have_s ? u_nmat * sw : nl;\n"
    "    Hit h = lookup(pl, have_n, nl, sl, dot(nl, pl));\n"
    "    vec3 contrib = h.rgb;\n"
    "#if BRDF\n"
    "    if (USE_INC != 0 && h.has_ndl) {\n"
    "        vec4 m0 = texelFetch(u_gpbr0, p, 0), m1 = texelFetch(u_gpbr1, p, 0);\n"
    "        vec3 nm = flip_s != away ? -m0.xyz : m0.xyz;\n"
    "        if (!(have_s && dot(nm, nm) > 0.25)) nm = have_s ? (away ? -sw : sw) : nw;\n"
    "        nm = normalize(nm);\n"
    "        vec3 v = u_cam_ortho != 0 ? u_cam_back : -pos.xyz;\n"
    "        vec3 l = u_ortho != 0 ? u_ldir : u_lpos - pos.xyz;\n"
    "        float fall = u_ortho != 0 ? 1.0 : range_attenuation(length(pl), u_light_range);\n"
    "        vec3 fd, fs;\n"
    "        contrib = alb.rgb * u_ambient * (m1.y * h.seen);\n"
    "        if (dot(v, v) > 0.0 && dot(l, l) > 0.0 &&\n"
    "            brdf_gltf(nm, normalize(v), normalize(l), alb.rgb, m0.w, m1.x, fd, fs)) {\n"
    "            float ndl = dot(nm, normalize(l));\n"
    "            contrib += PI * (fd + fs) * (ndl * fall) * h.inc;\n"
    "        }\n"
    "    }\n"
    "#else\n"
    "    if (USE_INC != 0 && h.has_ndl) {\n"
    "        float fall = u_ortho != 0 ? 1.0 : range_attenuation(length(pl), u_light_range);\n"
    "        contrib = alb.rgb * ((away ? 0.0 : h.ndl) * fall) * h.inc + alb.rgb * u_ambient * h.seen;\n"
    "    }\n"
    "#endif\n"
    "    o_color = vec4(contrib, 0.0);\n"
    "    o_mask = mask_value(h);\n"
    "}\n"
    "#endif\n";

static void set_units(GLuint prog, int with_layers)
{
    static const char *const gnames[4] = { "u_gpos", "u_galb", "u_gemi", "u_gnrm" };
    elm_gl.UseProgram(prog);
    for (int i = 0; i < 4; i++)
        elm_gl.Uniform1i(elm_gl.GetUniformLocation(prog, gnames[i]), UNIT_GBUF + i);
    elm_gl.Uniform1i(elm_gl.GetUniformLocation(prog, "u_gpbr0"), UNIT_PBR);      /* -1 without BRDF: ignored */
    elm_gl.Uniform1i(elm_gl.GetUniformLocation(prog, "u_gpbr1"), UNIT_PBR + 1);
    if (with_layers) {
        elm_gl.Uniform1i(elm_gl.GetUniformLocation(prog, "u_map"), UNIT_LAYER + LAYER_MAIN);
        elm_gl.Uniform1i(elm_gl.GetUniformLocation(prog, "u_inc"), UNIT_LAYER + LAYER_INCIDENT);
    }
}

elm_status elm_shade_gpu_create(const elm_log *log, shade_gpu **out)
{
    *out = NULL;
    shade_gpu *s = calloc(1, sizeof *s);
    if (!s)
        return ELM_ERR_OUT_OF_MEMORY;
    s->base_prog = elm_gl_program(log, "final-pass shading (base)", "#define BASE_PASS 1\n", vs_src, fs_src);
    if (!s->base_prog) {
        elm_shade_gpu_destroy(s);
        return ELM_ERR_GL;
    }
    set_units(s->base_prog, 0);
    s->u_base = elm_gl.GetUniformLocation(s->base_prog, "u_base");
    s->u_base_ambient = elm_gl.GetUniformLocation(s->base_prog, "u_base_ambient");
    elm_gl.UseProgram(0);
    elm_gl.GenVertexArrays(1, &s->vao);
    *out = s;
    return ELM_OK;
}

static const map_prog *map_program(shade_gpu *s, int variant, int radius, const elm_log *log)
{
    map_prog *m = &s->map[variant][variant & VAR_NEAREST ? 0 : radius];
    if (m->id)
        return m;
    char defines[192];
    snprintf(defines, sizeof defines, "#define BASE_PASS 0\n#define CUBE %d\n#define NEAREST %d\n#define USE_INC %d\n"
             "#define RADIUS %d\n#define BRDF %d\n", !!(variant & VAR_CUBE), !!(variant & VAR_NEAREST),
             !!(variant & VAR_INC), radius, !!(variant & VAR_BRDF));
    m->id = elm_gl_program(log, "final-pass shading", defines, vs_src, fs_src);
    if (!m->id)
        return NULL;
    set_units(m->id, 1);
#define LOC(name) m->name = elm_gl.GetUniformLocation(m->id, #name)
    LOC(u_v3); LOC(u_veye); LOC(u_nmat); LOC(u_proj); LOC(u_ortho); LOC(u_w); LOC(u_h); LOC(u_farp);
    LOC(u_range); LOC(u_inv_range); LOC(u_empty); LOC(u_quant); LOC(u_light_range); LOC(u_texel); LOC(u_bias);
    LOC(u_ambient); LOC(u_oc); LOC(u_dc);
    LOC(u_lpos); LOC(u_ldir); LOC(u_cam_ortho); LOC(u_cam_back);
#undef LOC
    return m;
}

static void release_fbo(shade_gpu *s)
{
    if (s->fbo) {
        elm_gl.DeleteFramebuffers(1, &s->fbo);
        elm_gl.DeleteTextures(1, &s->acc_tex);
        elm_gl.DeleteTextures(1, &s->mask_tex);
    }
    s->fbo = s->acc_tex = s->mask_tex = 0;
    s->fbo_w = s->fbo_h = 0;
    free(s->acc);
    free(s->mask);
    s->acc = NULL;
    s->mask = NULL;
}

void elm_shade_gpu_destroy(shade_gpu *s)
{
    if (!s)
        return;
    release_fbo(s);
    if (s->base_prog)
        elm_gl.DeleteProgram(s->base_prog);
    for (int v = 0; v < VARIANTS; v++)
        for (int r = 0; r <= ELM_PCF_MAX_RADIUS; r++)
            if (s->map[v][r].id)
                elm_gl.DeleteProgram(s->map[v][r].id);
    if (s->vao)
        elm_gl.DeleteVertexArrays(1, &s->vao);
    free(s);
}

static GLuint target(GLenum internal, int w, int h)
{
    GLuint t;
    elm_gl.GenTextures(1, &t);
    elm_gl.BindTexture(GL_TEXTURE_2D, t);
    elm_gl.TexImage2D(GL_TEXTURE_2D, 0, (GLint)internal, w, h, 0,
                      internal == GL_R8UI ? GL_RED_INTEGER : GL_RGBA, internal == GL_R8UI ? GL_UNSIGNED_BYTE : GL_FLOAT,
                      NULL);
    elm_gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    elm_gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    return t;
}

static elm_status ensure_fbo(shade_gpu *s, int w, int h, const elm_log *log)
{
    if (s->fbo && s->fbo_w >= w && s->fbo_h >= h)
        return ELM_OK;
    release_fbo(s);
    s->acc = malloc((size_t)w * h * 4 * sizeof(float));
    s->mask = malloc((size_t)w * h);
    if (!s->acc || !s->mask) {
        elm_logf(log, 0, "out of memory for a %dx%d shading tile", w, h);
        return ELM_ERR_OUT_OF_MEMORY;
    }
    elm_gl.GenFramebuffers(1, &s->fbo);
    elm_gl.BindFramebuffer(GL_FRAMEBUFFER, s->fbo);
    s->acc_tex = target(GL_RGBA32F, w, h);
    s->mask_tex = target(GL_R8UI, w, h);
    elm_gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, s->acc_tex, 0);
    elm_gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT1, GL_TEXTURE_2D, s->mask_tex, 0);
    const GLenum bufs[2] = { GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1 };
    elm_gl.DrawBuffers(2, bufs);
    GLenum st = elm_gl.CheckFramebufferStatus(GL_FRAMEBUFFER);
    if (st != GL_FRAMEBUFFER_COMPLETE || elm_gl.GetError() != GL_NO_ERROR) {
        elm_logf(log, 0, "cannot create a %dx%d shading target (status 0x%x)", w, h, st);
        release_fbo(s);
        return ELM_ERR_GL;
    }
    s->fbo_w = w;
    s->fbo_h = h;
    return ELM_OK;
}

/* ------------------------------------------------------------ maps */

/* The data and GL formats of layer k of map r (NULL data: no such layer). */
static const float *map_layer(const map_ref *r, int k, GLenum *internal, GLenum *format)
{
    switch (k) {
    case LAYER_MAIN:
        *internal = GL_RGBA32F;
        *format = GL_RGBA;
        return r->px;
    case LAYER_INCIDENT:
        *internal = GL_RGB32F;
        *format = GL_RGB;
        return r->inc;
    default:
        return NULL;
    }
}

const char *elm_shade_gpu_unsupported(const map_ref *r, int max_texture)
{
    if (!r->cube && !r->affine)
        return "its projection has no affine texel-ray form";
    if (r->spec)
        return "it has a specular layer (a paper-blinn-phong map), which only the exact path adds";
    if (r->refl)
        return "it has a reflection layer (a map baked with an environment), which only the exact path adds";
    int64_t rows = r->cube ? 6 * (int64_t)r->w : r->h;
    if (r->w > max_texture || rows > max_texture)
        return "it is larger than the largest OpenGL texture";
    return NULL;
}

elm_status elm_shade_gpu_upload(const map_ref *r, GLuint tex[MAP_LAYERS], const elm_log *log)
{
    int rows = r->cube ? 6 * r->w : r->h;
    while (elm_gl.GetError() != GL_NO_ERROR)
        ;
    elm_gl.PixelStorei(GL_UNPACK_ALIGNMENT, 4);
    for (int k = 0; k < MAP_LAYERS; k++) {
        GLenum internal, format;
        const float *data = map_layer(r, k, &internal, &format);
        tex[k] = 0;
        if (!data)
            continue;
        elm_gl.GenTextures(1, &tex[k]);
        elm_gl.BindTexture(GL_TEXTURE_2D, tex[k]);
        elm_gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
        elm_gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
        elm_gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAX_LEVEL, 0);
        elm_gl.TexImage2D(GL_TEXTURE_2D, 0, (GLint)internal, r->w, rows, 0, format, GL_FLOAT, data);
        GLenum e = elm_gl.GetError();
        if (e != GL_NO_ERROR) {
            elm_logf(log, 3, "final pass: OpenGL refuses a %dx%d float texture (0x%x)", r->w, rows, e);
            elm_gl.DeleteTextures(k + 1, tex);
            memset(tex, 0, MAP_LAYERS * sizeof *tex);
            return ELM_ERR_GL;
        }
    }
    elm_gl.BindTexture(GL_TEXTURE_2D, 0);
    return ELM_OK;
}

/* ------------------------------------------------------------ passes */

static void set_map_uniforms(const map_prog *m, const map_ref *r, const GLuint *tex, const shade_tile_in *in)
{
    const double *V = r->view;
    float v3[9], veye[3], nmat[9], proj[16];
    for (int c = 0; c < 3; c++)
        for (int q = 0; q < 3; q++)
            v3[c * 3 + q] = (float)V[c * 4 + q];
    for (int q = 0; q < 3; q++)
        veye[q] = (float)(V[q] * in->eye[0] + V[4 + q] * in->eye[1] + V[8 + q] * in->eye[2] + V[12 + q]);
    elm_to_float(r->nmat, nmat, 9);
    elm_to_float(r->proj, proj, 16);
    float oc[9], dc[9];
    for (int k = 0; k < 3; k++)
        for (int q = 0; q < 3; q++) {
            oc[3 * k + q] = (float)r->oc[k][q];
            dc[3 * k + q] = (float)r->dc[k][q];
        }
    const float texel[3] = { (float)r->texel[0], (float)r->texel[1], 0 };
    const float bias[3] = { (float)r->bias_c, (float)r->bias_s, (float)r->bias_a };
    const float amb[3] = { (float)r->ambient[0], (float)r->ambient[1], (float)r->ambient[2] };
    elm_gl.UniformMatrix3fv(m->u_v3, 1, GL_FALSE, v3);
    elm_gl.Uniform3fv(m->u_veye, 1, veye);
    elm_gl.UniformMatrix3fv(m->u_nmat, 1, GL_TRUE, nmat);    /* row major */
    elm_gl.UniformMatrix4fv(m->u_proj, 1, GL_FALSE, proj);
    elm_gl.Uniform1i(m->u_ortho, r->ortho);
    elm_gl.Uniform1i(m->u_w, r->w);
    elm_gl.Uniform1i(m->u_h, r->h);
    elm_gl.Uniform1f(m->u_farp, (float)r->farp);
    elm_gl.Uniform1f(m->u_range, (float)r->range);
    elm_gl.Uniform1f(m->u_inv_range, (float)r->inv_range);
    elm_gl.Uniform1f(m->u_empty, r->empty);
    elm_gl.Uniform1f(m->u_quant, (float)r->quant);
    elm_gl.Uniform1f(m->u_light_range, (float)r->light_range);
    elm_gl.Uniform3fv(m->u_texel, 1, texel);
    elm_gl.Uniform3fv(m->u_bias, 1, bias);
    elm_gl.Uniform3fv(m->u_ambient, 1, amb);
    elm_gl.Uniform3fv(m->u_oc, 3, oc);
    elm_gl.Uniform3fv(m->u_dc, 3, dc);
    if (m->u_lpos >= 0) {
        const float lpos[3] = { (float)(r->light_pos[0] - in->eye[0]), (float)(r->light_pos[1] - in->eye[1]),
                                (float)(r->light_pos[2] - in->eye[2]) };
        const float ldir[3] = { (float)r->light_dir[0], (float)r->light_dir[1], (float)r->light_dir[2] };
        const float back[3] = { (float)in->cam_back[0], (float)in->cam_back[1], (float)in->cam_back[2] };
        elm_gl.Uniform3fv(m->u_lpos, 1, lpos);
        elm_gl.Uniform3fv(m->u_ldir, 1, ldir);
        elm_gl.Uniform1i(m->u_cam_ortho, in->cam_ortho);
        elm_gl.Uniform3fv(m->u_cam_back, 1, back);
    }
    for (int k = 0; k < MAP_LAYERS; k++) {
        elm_gl.ActiveTexture(GL_TEXTURE0 + UNIT_LAYER + (GLenum)k);
        elm_gl.BindTexture(GL_TEXTURE_2D, tex[k]);
    }
}

/* Tile rows (GL, bottom-up) into the image (top row first). */
static void put_rows(const shade_tile_in *in, const void *src, size_t texel, void *dst)
{
    const uint32_t W = in->desc->width, H = in->desc->height;
    for (int y = 0; y < in->h; y++) {
        size_t row = (size_t)(H - 1 - (uint32_t)(in->y0 + y));
        memcpy((char *)dst + (row * W + (size_t)in->x0) * texel, (const char *)src + (size_t)y * in->w * texel,
               (size_t)in->w * texel);
    }
}

elm_status elm_shade_gpu_tile(shade_gpu *s, const shade_tile_in *in, uint64_t *covered, double *seconds_shade,
                              double *seconds_readback, const elm_log *log)
{
    const map_ref *refs = in->refs;
    const GLuint *tex = in->tex;
    const uint32_t map_count = in->map_count;
    elm_status rc = ensure_fbo(s, in->w, in->h, log);
    if (rc != ELM_OK)
        return rc;
    double t0 = now(), tr = 0.0;
    elm_gl.BindFramebuffer(GL_FRAMEBUFFER, s->fbo);
    elm_gl.Viewport(0, 0, in->w, in->h);
    elm_gl.Disable(GL_DEPTH_TEST);
    elm_gl.Disable(GL_CULL_FACE);
    const float zero4[4] = { 0, 0, 0, 0 };
    elm_gl.ClearBufferfv(GL_COLOR, 0, zero4);
    elm_gl.Enable(GL_BLEND);
    elm_gl.BlendFunc(GL_ONE, GL_ONE);   /* integer targets (the mask) never blend */
    for (int i = 0; i < 4; i++) {
        elm_gl.ActiveTexture(GL_TEXTURE0 + UNIT_GBUF + (GLenum)i);
        elm_gl.BindTexture(GL_TEXTURE_2D, in->gbuf[i]);
    }
    for (int i = 0; i < 2 && in->pbr; i++) {
        elm_gl.ActiveTexture(GL_TEXTURE0 + UNIT_PBR + (GLenum)i);
        elm_gl.BindTexture(GL_TEXTURE_2D, in->gbuf[4 + i]);
    }
    elm_gl.BindVertexArray(s->vao);
    const elm_apply_desc *d = in->desc;
    elm_gl.UseProgram(s->base_prog);
    elm_gl.Uniform1i(s->u_base, (GLint)d->base);
    elm_gl.Uniform3fv(s->u_base_ambient, 1, d->ambient);
    elm_gl.DrawArrays(GL_TRIANGLES, 0, 3);
    for (uint32_t m = 0; m < map_count; m++) {
        const GLuint *mt = tex + (size_t)m * MAP_LAYERS;
        int use_inc = mt[LAYER_INCIDENT] && !d->no_incident;
        int variant = (refs[m].cube ? VAR_CUBE : 0) | (in->cf.nearest ? VAR_NEAREST : 0) | (use_inc ? VAR_INC : 0) |
                      (use_inc && refs[m].brdf && in->pbr ? VAR_BRDF : 0);
        const map_prog *mp = map_program(s, variant, in->cf.radius, log);
        if (!mp) {
            rc = ELM_ERR_GL;
            break;
        }
        elm_gl.UseProgram(mp->id);
        set_map_uniforms(mp, &refs[m], mt, in);
        elm_gl.DrawArrays(GL_TRIANGLES, 0, 3);
        if (in->masks && in->masks[m]) {
            double t1 = now();
            elm_gl.ReadBuffer(GL_COLOR_ATTACHMENT1);
            elm_gl.PixelStorei(GL_PACK_ALIGNMENT, 1);
            elm_gl.ReadPixels(0, 0, in->w, in->h, GL_RED_INTEGER, GL_UNSIGNED_BYTE, s->mask);
            put_rows(in, s->mask, 1, in->masks[m]);
            tr += now() - t1;
        }
    }
    elm_gl.Finish();
    if (rc == ELM_OK) {
        double t1 = now();
        elm_gl.ReadBuffer(GL_COLOR_ATTACHMENT0);
        elm_gl.PixelStorei(GL_PACK_ALIGNMENT, 4);
        elm_gl.ReadPixels(0, 0, in->w, in->h, GL_RGBA, GL_FLOAT, s->acc);
        put_rows(in, s->acc, 4 * sizeof(float), in->out);
        uint64_t n = 0;
        for (size_t i = 0; i < (size_t)in->w * in->h; i++)
            n += s->acc[4 * i + 3] > 0.5f;
        *covered += n;
        tr += now() - t1;
    }
    elm_gl.Disable(GL_BLEND);
    elm_gl.BindVertexArray(0);
    elm_gl.UseProgram(0);
    for (int i = 0; i < UNIT_PBR + 2; i++) {
        elm_gl.ActiveTexture(GL_TEXTURE0 + (GLenum)i);
        elm_gl.BindTexture(GL_TEXTURE_2D, 0);
    }
    elm_gl.ActiveTexture(GL_TEXTURE0);
    GLenum e = elm_gl.GetError();
    if (rc == ELM_OK && e != GL_NO_ERROR) {
        elm_logf(log, 0, "GL error 0x%x while shading the camera image", e);
        rc = ELM_ERR_GL;
    }
    if (rc != ELM_OK)
        return rc;
    *seconds_shade += now() - t0 - tr;
    *seconds_readback += tr;
    return ELM_OK;
}
