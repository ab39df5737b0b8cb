/* paper.c - the pipeline exactly as Brabec & Seidel describe it (GAME-ON
 * 2000), on OpenGL's fixed function: a compatibility-profile OSMesa
 * context drawing into its own 8-bit RGBA framebuffer with a 24-bit depth
 * buffer, maps of at most 1024^2. elm's own pipeline (bake.c, apply.c)
 * lifts each of these limits; this file exists so that the gain can be
 * measured on the same scenes (elm-bake/elm-apply --pipeline paper).
 *
 * Generation pass (one pass per map, one per face of a point light's cube;
 * a second draw for alpha-masked primitives):
 *   - per-vertex GL lighting of light 0: ambient + diffuse, the glTF light
 *     mapped as closely as GL allows (see paper_light below and
 *     elm-bake(1), PIPELINES); GL colours are radiance times a scale
 *     (elm_paper_bake_info.gl_scale, recorded in the map's metadata);
 *   - texture unit 0: the base-colour texture, GL_MODULATE;
 *   - texture unit 1: the shadow channel. Mesa's fixed-function fog never
 *     writes alpha, so the paper's other route: a 1D ramp texture (256
 *     texels, alpha i/255) indexed by an eye-linear texgen plane holding
 *     f = (far - biasz - z) / (far - near) in texel units; the texture
 *     environment (GL_COMBINE) passes the lit RGB and replaces alpha;
 *   - optional: the paper's specular trick, light 1 at the camera with GL
 *     specular only, moved along the camera's direction to the light's
 *     distance (its attenuation approximation).
 * Final pass (1 + one pass per map, per cube face):
 *   - pass 0: depth (+ the base and emissive terms), polygon offset so
 *     the map passes' GL_LEQUAL is robust;
 *   - per map: unit 0 = the map, eye-linear texgen (identity planes) and
 *     texture matrix = Bias * Lproj * Lview * Cview^-1; unit 1 = the ramp
 *     for the camera-side z (texture matrix = ramp row of Lview *
 *     Cview^-1); GL_ADD_SIGNED computes f_r - A + 0.5 and the alpha test
 *     (>= 0.5) is the paper's conditional; user clip planes keep the
 *     lookup inside the map's frustum; maps add up by blending
 *     (GL_CONSTANT_COLOR, GL_ONE: the constant rescales each map's 8-bit
 *     texture to the frame's scale).
 *   - masks (optional): two more passes per map face into a cleared
 *     colour buffer, depth kept: "covered" then "lit".
 */
#define GL_GLEXT_PROTOTYPES 1
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "context.h"
#include "gpu.h"

#define RAMP_TEXELS 256

struct elm_paper {
    elm_log log;
    elm_glctx *gl;              /* context.c: compatibility profile */
    unsigned char *buf;         /* the 8-bit RGBA framebuffer's colour */
    elm_gpu_scene gpu;
    GLuint ramp;
};

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* Each call leaves whatever context was current before (e.g. elm's own, in
 * a program that runs both pipelines) current again (elm_glctx_save). */

static elm_status paper_create(const elm_context_desc *desc, elm_paper **out)
{
    static const elm_context_desc zero;
    if (!desc)
        desc = &zero;
    *out = NULL;
    elm_paper *p = calloc(1, sizeof *p);
    if (!p)
        return ELM_ERR_OUT_OF_MEMORY;
    p->log = desc->log;
    elm_status st = elm_glctx_create(desc->gl, ELM_GLCTX_COMPAT, desc->threads, &p->log, &p->gl);
    if (st == ELM_OK)
        st = elm_glctx_framebuffer(p->gl, 2, 2, &p->buf);
    if (st != ELM_OK) {
        elm_glctx_destroy(p->gl);
        free(p);
        return st;
    }
    GLint bits[2] = { 0, 0 };
    glGetIntegerv(GL_ALPHA_BITS, &bits[0]);
    glGetIntegerv(GL_DEPTH_BITS, &bits[1]);
    elm_logf(&p->log, 3, "GL (paper pipeline): %s, %s, %s; RGBA8 framebuffer, %d alpha bits, %d depth bits",
             elm_glctx_describe(p->gl), (const char *)glGetString(GL_RENDERER), (const char *)glGetString(GL_VERSION),
             bits[0], bits[1]);
    /* The ramp: alpha = i/255 at texel i. */
    unsigned char ramp[RAMP_TEXELS];
    for (int i = 0; i < RAMP_TEXELS; i++)
        ramp[i] = (unsigned char)i;
    glGenTextures(1, &p->ramp);
    glBindTexture(GL_TEXTURE_1D, p->ramp);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTexImage1D(GL_TEXTURE_1D, 0, GL_ALPHA8, RAMP_TEXELS, 0, GL_ALPHA, GL_UNSIGNED_BYTE, ramp);
    glTexParameteri(GL_TEXTURE_1D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_1D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_1D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    *out = p;
    return ELM_OK;
}

elm_status elm_paper_create(const elm_context_desc *desc, elm_paper **out)
{
    elm_glctx_saved sc;
    elm_glctx_save(&sc);
    elm_status st = paper_create(desc, out);
    if (*out)
        elm_glctx_restore(&sc, (*out)->gl);
    return st;
}

void elm_paper_destroy(elm_paper *p)
{
    if (!p)
        return;
    elm_glctx_saved sc;
    elm_glctx_save(&sc);
    if (elm_glctx_make_current(p->gl)) {
        elm_gpu_scene_release(&p->gpu);
        glDeleteTextures(1, &p->ramp);
    }
    elm_glctx_destroy(p->gl);
    elm_glctx_restore(&sc, p->gl);
    free(p);
}

/* Binds the 8-bit framebuffer at w x h (GL's rows bottom up). */
static elm_status framebuffer(elm_paper *p, uint32_t w, uint32_t h)
{
    elm_status st = elm_glctx_framebuffer(p->gl, w, h, &p->buf);
    if (st != ELM_OK)
        return st;
    glViewport(0, 0, (GLsizei)w, (GLsizei)h);
    return ELM_OK;
}

static elm_status upload(elm_paper *p, const elm_scene *s)
{
    if (p->gpu.scene == s)
        return ELM_OK;
    elm_gpu_scene_release(&p->gpu);
    elm_status st = elm_gpu_scene_upload(&p->gpu, s, ELM_GPU_BASE_COLOR, &p->log);
    if (st == ELM_OK)
        p->gpu.scene = s;
    return st;
}

/* ------------------------------------------------------------ light mapping */

/* The GL spot exponent e whose cos^e is closest (least squares over the
 * cone, uniform in angle) to glTF's smooth falloff between the inner and
 * outer cone; GL_SPOT_CUTOFF is the outer cone. */
double elm_paper_spot_exponent(double inner, double outer)
{
    if (!(outer > inner))
        return 0.0;
    double best_e = 0.0, best = INFINITY;
    for (int k = 0; k <= 1280; k++) {
        double e = k * 0.1, err = 0.0;
        for (int i = 0; i < 64; i++) {
            double a = (i + 0.5) / 64.0 * outer;
            double d = pow(cos(a), e) - elm_spot_falloff(cos(a), inner, outer);
            err += d * d;
        }
        if (err < best) {
            best = err;
            best_e = e;
        }
    }
    return best_e;
}

static void set_light(GLenum id, const float rgb[3], int which /* 0 diffuse, 1 specular */)
{
    const float zero[4] = { 0, 0, 0, 1 };
    float c[4] = { rgb[0], rgb[1], rgb[2], 1 };
    glLightfv(id, GL_AMBIENT, zero);
    glLightfv(id, GL_DIFFUSE, which == 0 ? c : zero);
    glLightfv(id, GL_SPECULAR, which == 1 ? c : zero);
}

/* Light 0 in the current face's eye space (modelview = identity). */
static void paper_light(const elm_light *l, const double face_view[16], double spot_exp)
{
    glMatrixMode(GL_MODELVIEW);
    glLoadIdentity();
    glEnable(GL_LIGHT0);
    if (l->type == ELM_LIGHT_DIRECTIONAL) {
        const float pos[4] = { 0, 0, 1, 0 };     /* the light looks down -Z */
        glLightfv(GL_LIGHT0, GL_POSITION, pos);
        glLightf(GL_LIGHT0, GL_SPOT_CUTOFF, 180.0f);
        glLightf(GL_LIGHT0, GL_CONSTANT_ATTENUATION, 1.0f);
        glLightf(GL_LIGHT0, GL_LINEAR_ATTENUATION, 0.0f);
        glLightf(GL_LIGHT0, GL_QUADRATIC_ATTENUATION, 0.0f);
        return;
    }
    const float pos[4] = { 0, 0, 0, 1 };
    glLightfv(GL_LIGHT0, GL_POSITION, pos);
    /* glTF's 1/d^2 exactly; the range window has no GL counterpart. */
    glLightf(GL_LIGHT0, GL_CONSTANT_ATTENUATION, 0.0f);
    glLightf(GL_LIGHT0, GL_LINEAR_ATTENUATION, 0.0f);
    glLightf(GL_LIGHT0, GL_QUADRATIC_ATTENUATION, 1.0f);
    if (l->type == ELM_LIGHT_SPOT) {
        float dir[3];
        for (int r = 0; r < 3; r++)
            dir[r] = (float)(face_view[r] * l->direction[0] + face_view[4 + r] * l->direction[1] +
                             face_view[8 + r] * l->direction[2]);
        glLightfv(GL_LIGHT0, GL_SPOT_DIRECTION, dir);
        glLightf(GL_LIGHT0, GL_SPOT_CUTOFF, (float)fmin(90.0, l->outer_cone * 180.0 / M_PI));
        glLightf(GL_LIGHT0, GL_SPOT_EXPONENT, (float)spot_exp);
    } else {
        glLightf(GL_LIGHT0, GL_SPOT_CUTOFF, 180.0f);
    }
}

/* The largest GL colour any vertex can get (d clamped to near): the
 * framebuffer's maximum is at most that (interpolation and GL_MODULATE
 * with textures <= 1 never exceed it). */
static double radiance_bound(const elm_scene *s, const elm_light *l, const elm_bake_params *bp,
                             double nearp, double spot_exp, const float ambient[3])
{
    double lmax = fmax(l->color[0], fmax(l->color[1], l->color[2])) * l->intensity / M_PI;
    double amax = fmax(ambient[0], fmax(ambient[1], ambient[2]));
    double best = 0.0;
    for (uint32_t i = 0; i < s->instance_count; i++) {
        const elm_instance *in = &s->instances[i];
        const elm_mesh *m = &s->meshes[in->mesh];
        double mv[16];
        elm_mat4_mul(bp->view, in->world, mv);
        for (uint32_t k = 0; k < m->primitive_count; k++) {
            const elm_primitive *pr = &m->primitives[k];
            double fac = 1.0;
            if (pr->material >= 0) {
                const float *bc = s->materials[pr->material].base_color;
                fac = fmax(bc[0], fmax(bc[1], bc[2]));
            }
            for (uint32_t v = 0; v < pr->vertex_count; v++) {
                double e[3];
                double pos[3] = { pr->positions[3 * v], pr->positions[3 * v + 1], pr->positions[3 * v + 2] };
                elm_mat4_transform_point(mv, pos, e);
                double vc = 1.0;
                if (pr->colors)
                    vc = fmax(pr->colors[4 * v], fmax(pr->colors[4 * v + 1], pr->colors[4 * v + 2]));
                double att = 1.0;
                if (l->type != ELM_LIGHT_DIRECTIONAL) {
                    double d = sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
                    if (d < nearp)
                        d = nearp;
                    att = 1.0 / (d * d);
                    if (l->type == ELM_LIGHT_SPOT && bp->layout != ELM_LAYOUT_CUBE) {
                        double c = -e[2] / d;      /* the spot axis is the view's -Z */
                        att *= c > 0 ? pow(c, spot_exp) : 0.0;
                    }
                }
                double val = fac * vc * (lmax * att + amax);
                if (val > best)
                    best = val;
            }
        }
    }
    return best;
}

/* Draws every primitive with the GL state set by the caller; `extra` is
 * called per primitive to set per-material state (colours, textures). */
typedef void (*prim_fn)(void *user, const elm_material *mat, const elm_primitive *pr, int has_tex);

/* One pass over the scene, as draw_scene takes it (zeroed: every
 * primitive, untextured, no colours, no callback). */
typedef struct scene_pass {
    int mode;                   /* 0 all primitives, 1 opaque only, 2 masked only */
    int texture_unit0;          /* the base colour texture on unit 0 */
    int use_colors;             /* COLOR_0 as the vertex colour */
    prim_fn fn;                 /* NULL or called per primitive, with user */
    void *user;
} scene_pass;

static uint64_t draw_scene(elm_paper *p, const elm_scene *s, const double view[16], const scene_pass *sp)
{
    const int mode = sp->mode, texture_unit0 = sp->texture_unit0, use_colors = sp->use_colors;
    const prim_fn fn = sp->fn;
    void *user = sp->user;
    uint64_t tris = 0;
    glEnableClientState(GL_VERTEX_ARRAY);
    glEnableClientState(GL_NORMAL_ARRAY);
    for (uint32_t i = 0; i < s->instance_count; i++) {
        const elm_instance *inst = &s->instances[i];
        const elm_mesh *mesh = &s->meshes[inst->mesh];
        double mv[16];
        elm_mat4_mul(view, inst->world, mv);
        glMatrixMode(GL_MODELVIEW);
        glLoadMatrixd(mv);
        float nm[9];
        int sign = elm_normal_matrix(mv, nm);
        glFrontFace(sign < 0 ? GL_CW : GL_CCW);
        for (uint32_t k = 0; k < mesh->primitive_count; k++) {
            const elm_primitive *pr = &mesh->primitives[k];
            const elm_gpu_prim *g = &p->gpu.prims[inst->mesh][k];
            if (!g->index_count)
                continue;
            const elm_material *mat = pr->material >= 0 ? &s->materials[pr->material] : elm_material_default();
            int masked = mat->alpha_mode != ELM_ALPHA_OPAQUE;
            if ((mode == 1 && masked) || (mode == 2 && !masked))
                continue;
            if (mat->double_sided) {
                glDisable(GL_CULL_FACE);
            } else {
                glEnable(GL_CULL_FACE);
                glCullFace(GL_BACK);
            }
            glLightModeli(GL_LIGHT_MODEL_TWO_SIDE, mat->double_sided ? GL_TRUE : GL_FALSE);
            int tex = mat->base_color_texture.texture;
            uint32_t set = mat->base_color_texture.texcoord;
            int has_tex = texture_unit0 && tex >= 0 && p->gpu.textures[tex] && set < 2 && pr->texcoords[set];
            elm_gl.BindBuffer(GL_ARRAY_BUFFER, g->vbo[0]);
            glVertexPointer(3, GL_FLOAT, 0, NULL);
            elm_gl.BindBuffer(GL_ARRAY_BUFFER, g->vbo[1]);
            glNormalPointer(GL_FLOAT, 0, NULL);
            if (use_colors && pr->colors) {
                glEnableClientState(GL_COLOR_ARRAY);
                elm_gl.BindBuffer(GL_ARRAY_BUFFER, g->vbo[4]);
                glColorPointer(4, GL_FLOAT, 0, NULL);
            } else {
                glDisableClientState(GL_COLOR_ARRAY);
            }
            glClientActiveTexture(GL_TEXTURE0);
            glActiveTexture(GL_TEXTURE0);
            if (has_tex) {
                glEnableClientState(GL_TEXTURE_COORD_ARRAY);
                elm_gl.BindBuffer(GL_ARRAY_BUFFER, g->vbo[2 + set]);
                glTexCoordPointer(2, GL_FLOAT, 0, NULL);
                glEnable(GL_TEXTURE_2D);
                glBindTexture(GL_TEXTURE_2D, p->gpu.textures[tex]);
                const float *t = mat->base_color_texture.transform;
                double tm[16] = { t[0], t[1], 0, 0, t[2], t[3], 0, 0, 0, 0, 1, 0, t[4], t[5], 0, 1 };
                glMatrixMode(GL_TEXTURE);
                glLoadMatrixd(tm);
                glMatrixMode(GL_MODELVIEW);
            } else if (texture_unit0) {
                glDisableClientState(GL_TEXTURE_COORD_ARRAY);
                glDisable(GL_TEXTURE_2D);
            }
            if (fn)
                fn(user, mat, pr, has_tex);
            elm_gl.BindBuffer(GL_ARRAY_BUFFER, 0);
            elm_gl.BindBuffer(GL_ELEMENT_ARRAY_BUFFER, g->ebo);
            glDrawElements(GL_TRIANGLES, (GLsizei)g->index_count, GL_UNSIGNED_INT, NULL);
            elm_gl.BindBuffer(GL_ELEMENT_ARRAY_BUFFER, 0);
            tris += g->index_count / 3;
        }
    }
    glDisableClientState(GL_COLOR_ARRAY);
    glDisableClientState(GL_TEXTURE_COORD_ARRAY);
    glDisableClientState(GL_NORMAL_ARRAY);
    glDisableClientState(GL_VERTEX_ARRAY);
    return tris;
}

/* ------------------------------------------------------------ generation pass */

typedef struct bake_state {
    const elm_light *light;
    float light_rgb[3];     /* colour * intensity * scale / pi */
    float ambient[3];       /* ambient * scale */
    float spec_rgb[3];
    int specular;
} bake_state;

static void bake_prim(void *user, const elm_material *mat, const elm_primitive *pr, int has_tex)
{
    const bake_state *b = user;
    /* The material factor goes into the light (so GL_COLOR_MATERIAL can
     * carry COLOR_0): diffuse = light * factor * vertex colour. */
    float d[3], a[4];
    for (int k = 0; k < 3; k++) {
        d[k] = b->light_rgb[k] * mat->base_color[k];
        a[k] = b->ambient[k] * mat->base_color[k];
    }
    a[3] = 1.0f;
    set_light(GL_LIGHT0, d, 0);
    glLightModelfv(GL_LIGHT_MODEL_AMBIENT, a);
    if (!pr->colors)
        glColor4f(1, 1, 1, mat->base_color[3]);
    if (mat->alpha_mode != ELM_ALPHA_OPAQUE)
        glAlphaFunc(GL_GEQUAL, mat->alpha_mode == ELM_ALPHA_MASK ? mat->alpha_cutoff : 0.5f);
    (void)has_tex;
}

/* Unit 1's eye-linear plane: s = (f * 255 + 0.5) / 256 (the ramp's texel
 * centres hold i / 255), f = (far - bias - z) / (far - near), z = -z_eye. */
static void ramp_plane(double nearp, double farp, double bias, double out[4])
{
    double k = 255.0 / 256.0 / (farp - nearp);
    out[0] = 0;
    out[1] = 0;
    out[2] = k;                                 /* f = (far - bias + z_eye) / (far - near) */
    out[3] = k * (farp - bias) + 0.5 / 256.0;
}

/* GL_COMBINE on the active unit: RGB = rgb_src; alpha = the texture's, or
 * with add_signed the shadow test's f_r + (1 - A_previous) - 0.5, which is
 * >= 0.5 iff f_r >= A. */
static void tex_combine(GLint rgb_src, int add_signed)
{
    glTexEnvi(GL_TEXTURE_ENV, GL_TEXTURE_ENV_MODE, GL_COMBINE);
    glTexEnvi(GL_TEXTURE_ENV, GL_COMBINE_RGB, GL_REPLACE);
    glTexEnvi(GL_TEXTURE_ENV, GL_SOURCE0_RGB, rgb_src);
    glTexEnvi(GL_TEXTURE_ENV, GL_OPERAND0_RGB, GL_SRC_COLOR);
    glTexEnvi(GL_TEXTURE_ENV, GL_COMBINE_ALPHA, add_signed ? GL_ADD_SIGNED : GL_REPLACE);
    glTexEnvi(GL_TEXTURE_ENV, GL_SOURCE0_ALPHA, GL_TEXTURE);
    glTexEnvi(GL_TEXTURE_ENV, GL_OPERAND0_ALPHA, GL_SRC_ALPHA);
    if (add_signed) {
        glTexEnvi(GL_TEXTURE_ENV, GL_SOURCE1_ALPHA, GL_PREVIOUS);
        glTexEnvi(GL_TEXTURE_ENV, GL_OPERAND1_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
    }
}

static void ramp_unit_bake(elm_paper *p, const double plane[4])
{
    glActiveTexture(GL_TEXTURE1);
    glEnable(GL_TEXTURE_1D);
    glBindTexture(GL_TEXTURE_1D, p->ramp);
    glMatrixMode(GL_TEXTURE);
    glLoadIdentity();
    glMatrixMode(GL_MODELVIEW);
    glLoadIdentity();
    glTexGeni(GL_S, GL_TEXTURE_GEN_MODE, GL_EYE_LINEAR);
    glTexGendv(GL_S, GL_EYE_PLANE, plane);
    glEnable(GL_TEXTURE_GEN_S);
    tex_combine(GL_PREVIOUS, 0);
    glActiveTexture(GL_TEXTURE0);
}

static void reset_units(void)
{
    for (int u = 3; u >= 0; u--) {
        glActiveTexture(GL_TEXTURE0 + (GLenum)u);
        glDisable(GL_TEXTURE_1D);
        glDisable(GL_TEXTURE_2D);
        glDisable(GL_TEXTURE_GEN_S);
        glDisable(GL_TEXTURE_GEN_T);
        glDisable(GL_TEXTURE_GEN_R);
        glDisable(GL_TEXTURE_GEN_Q);
        glTexEnvi(GL_TEXTURE_ENV, GL_TEXTURE_ENV_MODE, GL_MODULATE);
        glMatrixMode(GL_TEXTURE);
        glLoadIdentity();
    }
    glMatrixMode(GL_MODELVIEW);
    for (int i = 0; i < 6; i++)
        glDisable(GL_CLIP_PLANE0 + (GLenum)i);
    glDisable(GL_ALPHA_TEST);
    glDisable(GL_BLEND);
    glDisable(GL_LIGHTING);
    glDisable(GL_COLOR_SUM);
    glDisable(GL_POLYGON_OFFSET_FILL);
    glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
    glDepthMask(GL_TRUE);
}

static elm_status paper_bake(elm_paper *p, const elm_scene *scene, const elm_light *light,
                             const elm_bake_params *params, const elm_paper_bake_options *opt,
                             elm_paper_bake_info *info, elm_map **out_map)
{
    static const elm_paper_bake_options no_opt;
    if (!opt)
        opt = &no_opt;
    *out_map = NULL;
    elm_paper_bake_info inf;
    memset(&inf, 0, sizeof inf);
    uint32_t res = params->resolution;
    if (res < 1 || res > ELM_PAPER_MAX_RESOLUTION) {
        elm_logf(&p->log, 0, "light \"%s\": the paper's pipeline renders maps of at most %u^2 "
                 "(asked for %u^2)", light->name, ELM_PAPER_MAX_RESOLUTION, res);
        return ELM_ERR_INVALID_ARGUMENT;
    }
    elm_status rc = framebuffer(p, res, res);
    if (rc != ELM_OK)
        return rc;
    double t0 = now();
    if ((rc = upload(p, scene)) != ELM_OK)
        return rc;
    inf.upload = now() - t0;

    /* The ramp spans the light view's near and far clipping planes (the
     * paper's fog start and end); the fitted near of a light inside the
     * scene is ~0, which a 24-bit depth buffer cannot resolve, so it is
     * raised to far / 1000 unless the user gave --near. */
    double farp = params->far_plane > 0 ? params->far_plane : params->clip_far;
    double nearp = params->near_plane > 0 ? params->near_plane : params->clip_near;
    if (params->orthographic) {
        if (!(params->near_plane > 0))
            nearp = params->clip_near;
    } else if (!(params->near_plane > 0) && nearp < farp * 1e-3) {
        nearp = farp * 1e-3;
    }
    if (!(farp > nearp)) {
        elm_logf(&p->log, 0, "light \"%s\": near %g must be below far %g", light->name, nearp, farp);
        return ELM_ERR_INVALID_ARGUMENT;
    }
    double step = (farp - nearp) / 255.0;
    double bias = params->bias_constant * step + params->bias_absolute;
    double spot_exp = light->type == ELM_LIGHT_SPOT ? elm_paper_spot_exponent(light->inner_cone, light->outer_cone) : 0.0;
    double bound = radiance_bound(scene, light, params, nearp, spot_exp, params->ambient);
    double scale = opt->gl_scale > 0 ? opt->gl_scale : (bound > 0 && isfinite(bound) ? 1.0 / bound : 1.0);
    inf.gl_scale = scale;
    inf.bias = bias;
    inf.near_plane = nearp;
    inf.far_plane = farp;
    inf.spot_exponent = spot_exp;
    inf.spot_cutoff_deg = light->type == ELM_LIGHT_SPOT ? fmin(90.0, light->outer_cone * 180.0 / M_PI) : 180.0;

    int faces = params->layout == ELM_LAYOUT_CUBE ? 6 : 1;
    elm_map *map = calloc(1, sizeof *map);
    float *depth = malloc((size_t)res * res * sizeof(float));
    if (!map || !depth) {
        free(map);
        free(depth);
        return ELM_ERR_OUT_OF_MEMORY;
    }
    map->layout = params->layout;
    map->width = res;
    map->height = res * (uint32_t)faces;
    size_t texels = (size_t)map->width * map->height;
    map->pixels = malloc(texels * 4 * sizeof(float));
    if (!map->pixels) {
        elm_map_destroy(map);
        free(depth);
        elm_logf(&p->log, 0, "out of memory for a %ux%u map", map->width, map->height);
        return ELM_ERR_OUT_OF_MEMORY;
    }
    double proj[16];
    if (params->orthographic)
        elm_mat4_ortho(-params->ortho_half[0], params->ortho_half[0], -params->ortho_half[1],
                       params->ortho_half[1], nearp, farp, proj);
    else
        elm_mat4_perspective(params->fov, 1.0, nearp, farp, proj);

    bake_state b;
    memset(&b, 0, sizeof b);
    b.light = light;
    for (int k = 0; k < 3; k++) {
        b.light_rgb[k] = (float)(light->color[k] * light->intensity * scale / M_PI);
        b.ambient[k] = (float)(params->ambient[k] * scale);
    }
    double t1 = now();
    for (int face = 0; face < faces; face++) {
        double fv[16];
        if (faces == 6)
            elm_cube_face_view(params, face, fv);
        else
            memcpy(fv, params->view, sizeof fv);
        reset_units();
        glClearColor(0, 0, 0, 0);
        glClearDepth(1.0);
        glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
        glEnable(GL_DEPTH_TEST);
        glDepthFunc(GL_LESS);
        glMatrixMode(GL_PROJECTION);
        glLoadMatrixd(proj);
        glEnable(GL_LIGHTING);
        glEnable(GL_NORMALIZE);
        glLightModeli(GL_LIGHT_MODEL_LOCAL_VIEWER, GL_TRUE);
        glEnable(GL_COLOR_MATERIAL);
        glColorMaterial(GL_FRONT_AND_BACK, GL_AMBIENT_AND_DIFFUSE);
        const float black[4] = { 0, 0, 0, 1 };
        glMaterialfv(GL_FRONT_AND_BACK, GL_EMISSION, black);
        glShadeModel(GL_SMOOTH);
        paper_light(light, fv, spot_exp);
        if (opt->specular) {
            /* The paper's trick: a second light at the camera, specular
             * only; moved along the camera's direction so that its distance
             * to the scene's centre is the light's (the attenuation
             * approximation), and a point light (no spot cone). */
            double bmin[3], bmax[3], c[3] = { 0, 0, 0 };
            if (elm_scene_bounds(scene, bmin, bmax))
                for (int k = 0; k < 3; k++)
                    c[k] = 0.5 * (bmin[k] + bmax[k]);
            double dc[3], dl = 0, dcl = 0, sp[3];
            for (int k = 0; k < 3; k++) {
                dc[k] = opt->eye[k] - c[k];
                dcl += dc[k] * dc[k];
                dl += (light->position[k] - c[k]) * (light->position[k] - c[k]);
            }
            dcl = sqrt(dcl);
            dl = sqrt(dl);
            for (int k = 0; k < 3; k++)
                sp[k] = light->type == ELM_LIGHT_DIRECTIONAL || !(dcl > 0) ? opt->eye[k] : c[k] + dc[k] / dcl * dl;
            double e[3];
            elm_mat4_transform_point(fv, sp, e);
            float pos[4] = { (float)e[0], (float)e[1], (float)e[2], 1 };
            glMatrixMode(GL_MODELVIEW);
            glLoadIdentity();
            glEnable(GL_LIGHT1);
            glLightfv(GL_LIGHT1, GL_POSITION, pos);
            glLightf(GL_LIGHT1, GL_SPOT_CUTOFF, 180.0f);
            int dirl = light->type == ELM_LIGHT_DIRECTIONAL;
            glLightf(GL_LIGHT1, GL_CONSTANT_ATTENUATION, dirl ? 1.0f : 0.0f);
            glLightf(GL_LIGHT1, GL_LINEAR_ATTENUATION, 0.0f);
            glLightf(GL_LIGHT1, GL_QUADRATIC_ATTENUATION, dirl ? 0.0f : 1.0f);
            double n = opt->shininess > 0 ? opt->shininess : 32.0;
            /* Energy-normalised Blinn-Phong, a dielectric's F0 = 0.04. */
            double ks = 0.04 * (n + 8.0) / (8.0 * M_PI);
            float srgb[3];
            for (int k = 0; k < 3; k++)
                srgb[k] = (float)(light->color[k] * light->intensity * scale * ks);
            set_light(GL_LIGHT1, srgb, 1);
            const float white[4] = { 1, 1, 1, 1 };
            glMaterialfv(GL_FRONT_AND_BACK, GL_SPECULAR, white);
            glMaterialf(GL_FRONT_AND_BACK, GL_SHININESS, (float)fmin(128.0, n));
            glLightModeli(GL_LIGHT_MODEL_COLOR_CONTROL, GL_SEPARATE_SPECULAR_COLOR);
        } else {
            glDisable(GL_LIGHT1);
            glMaterialfv(GL_FRONT_AND_BACK, GL_SPECULAR, black);
            glLightModeli(GL_LIGHT_MODEL_COLOR_CONTROL, GL_SINGLE_COLOR);
        }
        double plane[4];
        ramp_plane(nearp, farp, bias, plane);
        glActiveTexture(GL_TEXTURE0);
        glTexEnvi(GL_TEXTURE_ENV, GL_TEXTURE_ENV_MODE, GL_MODULATE);
        ramp_unit_bake(p, plane);
        /* Opaque primitives in one pass. */
        map->triangles_drawn += draw_scene(p, scene, fv, &(scene_pass){ .mode = 1, .texture_unit0 = 1, .use_colors = 1,
                                                                        .fn = bake_prim, .user = &b });
        inf.passes++;
        /* Masked ones: the alpha test needs the material's alpha, which the
         * ramp replaces, so first colour + depth with unit 1 off, then the
         * ramp's alpha where the depth is that surface's. */
        int any_masked = 0;
        for (uint32_t m = 0; m < scene->material_count; m++)
            any_masked |= scene->materials[m].alpha_mode != ELM_ALPHA_OPAQUE;
        if (any_masked) {
            glActiveTexture(GL_TEXTURE1);
            glDisable(GL_TEXTURE_1D);
            glActiveTexture(GL_TEXTURE0);
            glEnable(GL_ALPHA_TEST);
            glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_FALSE);
            draw_scene(p, scene, fv,
                       &(scene_pass){ .mode = 2, .texture_unit0 = 1, .use_colors = 1, .fn = bake_prim, .user = &b });
            glDisable(GL_ALPHA_TEST);
            ramp_unit_bake(p, plane);
            glColorMask(GL_FALSE, GL_FALSE, GL_FALSE, GL_TRUE);
            glDepthFunc(GL_EQUAL);
            glDepthMask(GL_FALSE);
            glDisable(GL_LIGHTING);
            draw_scene(p, scene, fv, &(scene_pass){ .mode = 2 });
            inf.passes++;
        }
        elm_glctx_finish(p->gl);
        /* Read back: GL rows bottom up. */
        glPixelStorei(GL_PACK_ALIGNMENT, 1);
        glReadPixels(0, 0, (GLsizei)res, (GLsizei)res, GL_DEPTH_COMPONENT, GL_FLOAT, depth);
        GLenum e = glGetError();
        if (e != GL_NO_ERROR) {
            elm_logf(&p->log, 0, "GL error 0x%x while rendering (paper pipeline)", e);
            elm_map_destroy(map);
            free(depth);
            return ELM_ERR_GL;
        }
        for (uint32_t y = 0; y < res; y++) {
            /* single maps top row first; cube faces in GL's order */
            uint32_t dy = faces == 1 ? res - 1 - y : y;
            float *dst = map->pixels + (((size_t)face * res + dy) * res) * 4;
            const unsigned char *src = p->buf + (size_t)y * res * 4;
            const float *dz = depth + (size_t)y * res;
            for (uint32_t x = 0; x < res; x++) {
                const unsigned char *s = src + 4 * x;
                if (s[0] == 255 || s[1] == 255 || s[2] == 255)
                    inf.saturated_texels++;
                for (int k = 0; k < 3; k++)
                    dst[4 * x + k] = (float)(s[k] / 255.0 / scale);
                if (dz[x] < 1.0f) {
                    dst[4 * x + 3] = (float)(s[3] / 255.0);
                    map->covered_texels++;
                } else {
                    dst[4 * x + 3] = -1.0f;
                }
            }
        }
    }
    free(depth);
    reset_units();
    inf.render = now() - t1;
    map->near_plane = nearp;
    map->far_plane = farp;
    map->bias_constant = 0.0;
    map->bias_slope = 0.0;
    map->bias_absolute = bias;
    map->empty_value = -1.0f;
    memcpy(map->view, params->view, sizeof map->view);
    memcpy(map->proj, proj, sizeof map->proj);
    if (inf.saturated_texels)
        elm_logf(&p->log, 1, "light \"%s\": %llu texels saturated the 8-bit light channel (GL scale %g)",
                 light->name, (unsigned long long)inf.saturated_texels, scale);
    if (info)
        *info = inf;
    *out_map = map;
    return ELM_OK;
}

/* ------------------------------------------------------------ final pass */

typedef struct map_gl {
    GLuint tex[6];
    int faces;
    double max_rgb;             /* the map's largest RGB: texture 255 */
} map_gl;

/* Uploads one face: RGB quantised to 8 bits at 255 / max, A to 8 bits
 * (empty texels 0, the far plane, as the paper's cleared alpha). Rows go
 * bottom up (texel row 0 = NDC y -1). */
static void upload_face(const elm_map *m, int face, double k, unsigned char *tmp, GLuint *tex)
{
    uint32_t res = m->width;
    for (uint32_t y = 0; y < res; y++) {
        uint32_t sy = m->layout == ELM_LAYOUT_CUBE ? y : res - 1 - y;
        const float *src = m->pixels + (((size_t)face * res + sy) * res) * 4;
        unsigned char *dst = tmp + (size_t)y * res * 4;
        for (uint32_t x = 0; x < res; x++) {
            for (int c = 0; c < 3; c++) {
                double v = src[4 * x + c] * k;
                dst[4 * x + c] = (unsigned char)(v > 0 ? (v < 1 ? lrint(v * 255.0) : 255) : 0);
            }
            double a = src[4 * x + 3];
            dst[4 * x + 3] = (unsigned char)(a > 0 ? (a < 1 ? lrint(a * 255.0) : 255) : 0);
        }
    }
    glGenTextures(1, tex);
    glBindTexture(GL_TEXTURE_2D, *tex);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, (GLsizei)res, (GLsizei)res, 0, GL_RGBA, GL_UNSIGNED_BYTE, tmp);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
}

/* Row r (0..3) of m as a plane. */
static void mat_row(const double m[16], int r, double out[4])
{
    for (int c = 0; c < 4; c++)
        out[c] = m[c * 4 + r];
}

/* The map's frustum as up to 4 clip planes in camera eye space (the
 * caller has modelview = identity): plane_light * (Lview * Cview^-1). */
static int frustum_planes(const elm_map *m, const double lc[16], double out[4][4])
{
    double lp[4][4];
    int n = 4;
    if (m->proj[15] == 1.0 && m->proj[11] == 0.0) {     /* orthographic */
        double hx = 1.0 / m->proj[0], hy = 1.0 / m->proj[5];
        double cx = -m->proj[12] * hx, cy = -m->proj[13] * hy;
        double pl[4][4] = { { -1, 0, 0, cx + hx }, { 1, 0, 0, hx - cx }, { 0, -1, 0, cy + hy }, { 0, 1, 0, hy - cy } };
        memcpy(lp, pl, sizeof lp);
    } else {
        double tx = 1.0 / m->proj[0], ty = 1.0 / m->proj[5];
        double pl[4][4] = { { -1, 0, -tx, 0 }, { 1, 0, -tx, 0 }, { 0, -1, -ty, 0 }, { 0, 1, -ty, 0 } };
        memcpy(lp, pl, sizeof lp);
    }
    for (int i = 0; i < n; i++)
        for (int c = 0; c < 4; c++)
            out[i][c] = lp[i][0] * lc[c * 4 + 0] + lp[i][1] * lc[c * 4 + 1] + lp[i][2] * lc[c * 4 + 2] +
                        lp[i][3] * lc[c * 4 + 3];
    return n;
}

/* Sets units 0 and 1 and the clip planes for one map face. Modelview must
 * be identity (texgen planes and clip planes in camera eye space). */
static void map_face_state(elm_paper *p, const elm_map *m, GLuint tex, const double face_view[16],
                           const double cam_inv[16], const double face_proj[16], int constant_rgb)
{
    double lc[16], t0[16], bias[16];
    elm_mat4_mul(face_view, cam_inv, lc);
    elm_mat4_identity(bias);
    bias[0] = bias[5] = bias[10] = 0.5;
    bias[12] = bias[13] = bias[14] = 0.5;
    double pl[16];
    elm_mat4_mul(face_proj, lc, pl);
    elm_mat4_mul(bias, pl, t0);
    static const double planes[4][4] = { { 1, 0, 0, 0 }, { 0, 1, 0, 0 }, { 0, 0, 1, 0 }, { 0, 0, 0, 1 } };
    static const GLenum coords[4] = { GL_S, GL_T, GL_R, GL_Q };
    static const GLenum gens[4] = { GL_TEXTURE_GEN_S, GL_TEXTURE_GEN_T, GL_TEXTURE_GEN_R, GL_TEXTURE_GEN_Q };
    glMatrixMode(GL_MODELVIEW);
    glLoadIdentity();
    /* unit 0: the map, projected */
    glActiveTexture(GL_TEXTURE0);
    glEnable(GL_TEXTURE_2D);
    glBindTexture(GL_TEXTURE_2D, tex);
    for (int i = 0; i < 4; i++) {
        glTexGeni(coords[i], GL_TEXTURE_GEN_MODE, GL_EYE_LINEAR);
        glTexGendv(coords[i], GL_EYE_PLANE, planes[i]);
        glEnable(gens[i]);
    }
    glMatrixMode(GL_TEXTURE);
    glLoadMatrixd(t0);
    tex_combine(constant_rgb ? GL_CONSTANT : GL_TEXTURE, 0);
    /* unit 1: the ramp for the camera-side z, unbiased */
    glActiveTexture(GL_TEXTURE1);
    glEnable(GL_TEXTURE_1D);
    glBindTexture(GL_TEXTURE_1D, p->ramp);
    for (int i = 0; i < 4; i++) {
        glTexGeni(coords[i], GL_TEXTURE_GEN_MODE, GL_EYE_LINEAR);
        glTexGendv(coords[i], GL_EYE_PLANE, planes[i]);
        glEnable(gens[i]);
    }
    double rp[4], zrow[4], t1[16];
    ramp_plane(m->near_plane, m->far_plane, 0.0, rp);
    mat_row(lc, 2, zrow);
    memset(t1, 0, sizeof t1);
    for (int c = 0; c < 4; c++) {
        t1[c * 4 + 0] = rp[2] * zrow[c] + (c == 3 ? rp[3] : 0.0);
        t1[c * 4 + 3] = c == 3 ? 1.0 : 0.0;
    }
    glMatrixMode(GL_TEXTURE);
    glLoadMatrixd(t1);
    tex_combine(GL_PREVIOUS, 1);
    glActiveTexture(GL_TEXTURE0);
    glMatrixMode(GL_MODELVIEW);
    glLoadIdentity();
    double cp[4][4];
    int n = frustum_planes(m, lc, cp);
    for (int i = 0; i < n; i++) {
        glClipPlane(GL_CLIP_PLANE0 + (GLenum)i, cp[i]);
        glEnable(GL_CLIP_PLANE0 + (GLenum)i);
    }
}

typedef struct base_state {
    elm_apply_base base;
    float ambient[3];
    double scale;
} base_state;

static void base_prim(void *user, const elm_material *mat, const elm_primitive *pr, int has_tex)
{
    const base_state *b = user;
    float c[4] = { 0, 0, 0, 1 };
    for (int k = 0; k < 3; k++) {
        double f = b->base == ELM_BASE_UNLIT ? 1.0 : b->base == ELM_BASE_AMBIENT ? b->ambient[k] : 0.0;
        c[k] = (float)(f * mat->base_color[k] * b->scale);
    }
    glColor4fv(c);
    glSecondaryColor3f((float)(mat->emissive[0] * b->scale), (float)(mat->emissive[1] * b->scale),
                       (float)(mat->emissive[2] * b->scale));
    if (mat->alpha_mode != ELM_ALPHA_OPAQUE) {
        glEnable(GL_ALPHA_TEST);
        glAlphaFunc(GL_GEQUAL, mat->alpha_mode == ELM_ALPHA_MASK ? mat->alpha_cutoff : 0.5f);
    } else {
        glDisable(GL_ALPHA_TEST);
    }
    (void)pr;
    (void)has_tex;
}

/* The passes of one map (one per face), as draw_map takes them. */
typedef struct map_pass {
    const elm_map *m;
    const map_gl *g;            /* its textures */
    const double *view, *cam_inv;  /* 16 each: the camera's view and its inverse */
    int constant_rgb;           /* 1: unit 0 gives the texture environment's colour, not the map's RGB (masks) */
    uint64_t *tris;             /* += triangles drawn */
    uint32_t *passes;           /* += passes */
} map_pass;

static void draw_map(elm_paper *p, const elm_scene *s, const map_pass *job)
{
    const elm_map *m = job->m;
    const map_gl *g = job->g;
    const double *view = job->view, *cam_inv = job->cam_inv;
    const int constant_rgb = job->constant_rgb;
    uint64_t *tris = job->tris;
    uint32_t *passes = job->passes;
    for (int f = 0; f < g->faces; f++) {
        double fv[16];
        if (g->faces == 6) {
            elm_bake_params bp;
            memset(&bp, 0, sizeof bp);
            memcpy(bp.view, m->view, sizeof bp.view);
            elm_cube_face_view(&bp, f, fv);
        } else {
            memcpy(fv, m->view, sizeof fv);
        }
        map_face_state(p, m, g->tex[f], fv, cam_inv, m->proj, constant_rgb);
        glColor4f(1, 1, 1, 1);
        *tris += draw_scene(p, s, view, &(scene_pass){ .mode = 0 });
        (*passes)++;
    }
}

static elm_status paper_apply(elm_paper *p, const elm_scene *scene, const elm_apply_desc *desc,
                              elm_paper_apply_info *info, float *out_pixels, uint8_t *const *out_masks)
{
    const elm_map *const *maps = desc->maps;
    const uint32_t map_count = desc->map_count;
    elm_paper_apply_info inf;
    memset(&inf, 0, sizeof inf);
    uint32_t w = desc->width, h = desc->height;
    if (w < 1 || h < 1 || w > ELM_APPLY_MAX_SIZE || h > ELM_APPLY_MAX_SIZE) {
        elm_logf(&p->log, 0, "image size %ux%u outside 1..%u", w, h, ELM_APPLY_MAX_SIZE);
        return ELM_ERR_INVALID_ARGUMENT;
    }
    double cam_inv[16];
    if (!elm_mat4_invert(desc->view, cam_inv)) {
        elm_logf(&p->log, 0, "the camera's view matrix is singular");
        return ELM_ERR_INVALID_ARGUMENT;
    }
    for (uint32_t i = 0; i < map_count; i++) {
        const elm_map *m = maps[i];
        uint32_t faces = m->layout == ELM_LAYOUT_CUBE ? 6 : 1;
        if (!m->pixels || !m->width || m->height != m->width * faces || !(m->far_plane > m->near_plane)) {
            elm_logf(&p->log, 0, "maps[%u]: not a valid map", i);
            return ELM_ERR_INVALID_ARGUMENT;
        }
        if (m->width > ELM_PAPER_MAX_RESOLUTION) {
            elm_logf(&p->log, 0, "maps[%u]: %u^2 is larger than the paper's pipeline takes (%u^2): "
                     "bake it with --size %u or less, or apply it with --pipeline elm",
                     i, m->width, ELM_PAPER_MAX_RESOLUTION, ELM_PAPER_MAX_RESOLUTION);
            return ELM_ERR_INVALID_ARGUMENT;
        }
    }
    elm_status rc = framebuffer(p, w, h);
    if (rc != ELM_OK)
        return rc;
    double t0 = now();
    if ((rc = upload(p, scene)) != ELM_OK)
        return rc;
    map_gl *mg = calloc(map_count ? map_count : 1, sizeof *mg);
    float *depth = malloc((size_t)w * h * sizeof(float));
    unsigned char *tmp = NULL;
    size_t tmp_size = 0;
    for (uint32_t i = 0; i < map_count && mg; i++)
        if ((size_t)maps[i]->width * maps[i]->width * 4 > tmp_size)
            tmp_size = (size_t)maps[i]->width * maps[i]->width * 4;
    tmp = malloc(tmp_size ? tmp_size : 1);
    if (!mg || !depth || !tmp) {
        free(mg);
        free(depth);
        free(tmp);
        return ELM_ERR_OUT_OF_MEMORY;
    }
    /* The frame's scale: the sum of what can add up in one pixel fits in
     * [0, 1]. */
    double total = 0.0;
    for (uint32_t i = 0; i < map_count; i++) {
        const elm_map *m = maps[i];
        size_t n = (size_t)m->width * m->height;
        double mx = 0.0;
        for (size_t t = 0; t < n; t++)
            for (int c = 0; c < 3; c++)
                if (m->pixels[4 * t + c] > mx)
                    mx = m->pixels[4 * t + c];
        mg[i].max_rgb = mx;
        mg[i].faces = m->layout == ELM_LAYOUT_CUBE ? 6 : 1;
        total += mx;
        double k = mx > 0 ? 1.0 / mx : 1.0;
        for (int f = 0; f < mg[i].faces; f++)
            upload_face(m, f, k, tmp, &mg[i].tex[f]);
    }
    double extra = 0.0;
    for (uint32_t m = 0; m < scene->material_count; m++) {
        const elm_material *mt = &scene->materials[m];
        double b = 0.0, e = fmax(mt->emissive[0], fmax(mt->emissive[1], mt->emissive[2]));
        for (int k = 0; k < 3; k++) {
            double f = desc->base == ELM_BASE_UNLIT ? 1.0 : desc->base == ELM_BASE_AMBIENT ? desc->ambient[k] : 0.0;
            b = fmax(b, f * mt->base_color[k]);
        }
        extra = fmax(extra, b + e);
    }
    if (desc->base == ELM_BASE_UNLIT)
        extra = fmax(extra, 1.0);
    total += extra;
    double scale = total > 0 ? 1.0 / total : 1.0;
    inf.frame_scale = scale;
    inf.upload = now() - t0;

    double t1 = now();
    reset_units();
    glClearColor(0, 0, 0, 0);
    glClearDepth(1.0);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    glMatrixMode(GL_PROJECTION);
    glLoadMatrixd(desc->proj);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    /* pass 0: depth, base and emissive terms */
    base_state bs = { desc->base, { desc->ambient[0], desc->ambient[1], desc->ambient[2] }, scale };
    glEnable(GL_COLOR_SUM);
    glEnable(GL_POLYGON_OFFSET_FILL);
    glPolygonOffset(1.0f, 1.0f);
    glActiveTexture(GL_TEXTURE0);
    glTexEnvi(GL_TEXTURE_ENV, GL_TEXTURE_ENV_MODE, GL_MODULATE);
    inf.triangles_drawn += draw_scene(p, scene, desc->view, &(scene_pass){ .texture_unit0 = desc->base != ELM_BASE_NONE,
                                                                           .fn = base_prim, .user = &bs });
    inf.passes = 1;
    reset_units();
    /* one pass per map (per face): shadow test by alpha test, added by blending */
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LEQUAL);
    glDepthMask(GL_FALSE);
    glEnable(GL_ALPHA_TEST);
    glAlphaFunc(GL_GEQUAL, 0.5f);
    glEnable(GL_BLEND);
    glBlendFunc(GL_CONSTANT_COLOR, GL_ONE);
    glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_FALSE);
    for (uint32_t i = 0; i < map_count; i++) {
        double c = mg[i].max_rgb * scale;
        glBlendColor((float)c, (float)c, (float)c, 1.0f);
        draw_map(p, scene, &(map_pass){ .m = maps[i], .g = &mg[i], .view = desc->view, .cam_inv = cam_inv,
                                        .tris = &inf.triangles_drawn, .passes = &inf.passes });
    }
    elm_glctx_finish(p->gl);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadPixels(0, 0, (GLsizei)w, (GLsizei)h, GL_DEPTH_COMPONENT, GL_FLOAT, depth);
    for (uint32_t y = 0; y < h; y++) {
        const unsigned char *src = p->buf + (size_t)y * w * 4;
        const float *dz = depth + (size_t)y * w;
        float *dst = out_pixels + (size_t)(h - 1 - y) * w * 4;
        for (uint32_t x = 0; x < w; x++) {
            int geo = dz[x] < 1.0f;
            for (int k = 0; k < 3; k++)
                dst[4 * x + k] = geo ? (float)(src[4 * x + k] / 255.0 / scale) : 0.0f;
            dst[4 * x + 3] = geo ? 1.0f : 0.0f;
            inf.covered_pixels += (uint64_t)geo;
        }
    }
    inf.render = now() - t1;
    /* masks: per map, "covered" (G) then "lit" (R), depth kept */
    for (uint32_t i = 0; out_masks && i < map_count; i++) {
        if (!out_masks[i])
            continue;
        reset_units();
        glClearColor(0, 0, 0, 0);
        glClear(GL_COLOR_BUFFER_BIT);
        glEnable(GL_DEPTH_TEST);
        glDepthFunc(GL_LEQUAL);
        glDepthMask(GL_FALSE);
        glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_FALSE);
        const float green[4] = { 0, 1, 0, 1 }, yellow[4] = { 1, 1, 0, 1 };
        glActiveTexture(GL_TEXTURE0);
        glTexEnvfv(GL_TEXTURE_ENV, GL_TEXTURE_ENV_COLOR, green);
        uint64_t dummy = 0;
        uint32_t mp = 0;
        const map_pass pass = { .m = maps[i], .g = &mg[i], .view = desc->view, .cam_inv = cam_inv, .constant_rgb = 1,
                                .tris = &dummy, .passes = &mp };
        draw_map(p, scene, &pass);
        glEnable(GL_ALPHA_TEST);
        glAlphaFunc(GL_GEQUAL, 0.5f);
        glActiveTexture(GL_TEXTURE0);
        glTexEnvfv(GL_TEXTURE_ENV, GL_TEXTURE_ENV_COLOR, yellow);
        draw_map(p, scene, &pass);
        inf.mask_passes += mp;
        elm_glctx_finish(p->gl);
        for (uint32_t y = 0; y < h; y++) {
            const unsigned char *src = p->buf + (size_t)y * w * 4;
            const float *dz = depth + (size_t)y * w;
            uint8_t *dst = out_masks[i] + (size_t)(h - 1 - y) * w;
            for (uint32_t x = 0; x < w; x++)
                dst[x] = dz[x] < 1.0f && src[4 * x + 1] > 127 ? (src[4 * x] > 127 ? ELM_MASK_LIT : ELM_MASK_SHADOWED)
                                                             : ELM_MASK_UNCOVERED;
        }
    }
    reset_units();
    GLenum e = glGetError();
    for (uint32_t i = 0; i < map_count; i++)
        glDeleteTextures(mg[i].faces, mg[i].tex);
    free(mg);
    free(depth);
    free(tmp);
    if (e != GL_NO_ERROR) {
        elm_logf(&p->log, 0, "GL error 0x%x in the final pass (paper pipeline)", e);
        return ELM_ERR_GL;
    }
    if (info)
        *info = inf;
    return ELM_OK;
}

/* ------------------------------------------------------------ entry points */
elm_status elm_paper_bake(elm_paper *p, const elm_scene *scene, const elm_light *light,
                          const elm_bake_params *params, const elm_paper_bake_options *opt,
                          elm_paper_bake_info *info, elm_map **out_map)
{
    if (light && light->cookie) {
        *out_map = NULL;
        elm_logf(&p->log, 0, "light \"%s\": the paper's pipeline has no projected textures (cookies)",
                 light->name ? light->name : "");
        return ELM_ERR_UNSUPPORTED;
    }
    elm_glctx_saved sc;
    elm_glctx_save(&sc);
    elm_status st = paper_bake(p, scene, light, params, opt, info, out_map);
    elm_glctx_restore(&sc, p->gl);
    return st;
}

elm_status elm_paper_apply(elm_paper *p, const elm_scene *scene, const elm_apply_desc *desc,
                           elm_paper_apply_info *info, float *out_pixels, uint8_t *const *out_masks)
{
    if (!desc)
        return ELM_ERR_INVALID_ARGUMENT;
    elm_glctx_saved sc;
    elm_glctx_save(&sc);
    elm_status st = paper_apply(p, scene, desc, info, out_pixels, out_masks);
    elm_glctx_restore(&sc, p->gl);
    return st;
}
