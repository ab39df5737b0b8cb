/* params.c - from a light and the user's bake desc to the exact frustum,
 * clip planes and bias the generation pass will use. */
#include <math.h>
#include <string.h>

#include "internal.h"

#define DEFAULT_RESOLUTION 1024u
#define MAX_RESOLUTION 16384u
/* A spot wider than this (half angle) is baked as a cube: a single
 * perspective map degenerates towards 180 degrees. */
#define MAX_SPOT_HALF_ANGLE (60.0 * M_PI / 180.0)

/* Distance from point p to the box [lo, hi]. */
static double box_distance(const double p[3], const double lo[3], const double hi[3])
{
    double s = 0.0;
    for (int k = 0; k < 3; k++) {
        double d = p[k] < lo[k] ? lo[k] - p[k] : (p[k] > hi[k] ? p[k] - hi[k] : 0.0);
        s += d * d;
    }
    return sqrt(s);
}

static double box_far_distance(const double p[3], const double lo[3], const double hi[3])
{
    double s = 0.0;
    for (int k = 0; k < 3; k++) {
        double d = fmax(fabs(p[k] - lo[k]), fabs(p[k] - hi[k]));
        s += d * d;
    }
    return sqrt(s);
}

/* Iterates the world boxes of every drawable primitive. */
typedef void (*box_fn)(void *user, const double lo[3], const double hi[3]);

static void for_each_box(const elm_scene *s, box_fn fn, void *user)
{
    for (uint32_t i = 0; i < s->instance_count; i++) {
        const elm_mesh *m = &s->meshes[s->instances[i].mesh];
        for (uint32_t p = 0; p < m->primitive_count; p++) {
            const elm_primitive *pr = &m->primitives[p];
            if (!pr->index_count)
                continue;
            double lo[3] = { INFINITY, INFINITY, INFINITY }, hi[3] = { -INFINITY, -INFINITY, -INFINITY };
            elm_box_transform(s->instances[i].world, pr->bounds_min, pr->bounds_max, lo, hi);
            fn(user, lo, hi);
        }
    }
}

typedef struct dist_acc {
    double pos[3];
    double dmin, dmax;
    int any;
} dist_acc;

static void dist_box(void *user, const double lo[3], const double hi[3])
{
    dist_acc *a = user;
    double dn = box_distance(a->pos, lo, hi), df = box_far_distance(a->pos, lo, hi);
    if (dn < a->dmin) a->dmin = dn;
    if (df > a->dmax) a->dmax = df;
    a->any = 1;
}

typedef struct ortho_acc {
    const double *view;     /* rotation only (eye at origin) */
    double lo[3], hi[3];
    int any;
} ortho_acc;

static void ortho_box(void *user, const double lo[3], const double hi[3])
{
    ortho_acc *a = user;
    for (int c = 0; c < 8; c++) {
        double p[3] = { (c & 1) ? hi[0] : lo[0], (c & 2) ? hi[1] : lo[1], (c & 4) ? hi[2] : lo[2] };
        double q[3];
        elm_mat4_transform_point(a->view, p, q);
        for (int k = 0; k < 3; k++) {
            if (q[k] < a->lo[k]) a->lo[k] = q[k];
            if (q[k] > a->hi[k]) a->hi[k] = q[k];
        }
    }
    a->any = 1;
}

static int is_set(double v, int flag)
{
    return flag || v > 0.0;
}

elm_status elm_bake_params_resolve(const elm_scene *scene, const elm_light *light,
                                   const elm_bake_desc *desc, const elm_log *log,
                                   elm_bake_params *out)
{
    static const elm_bake_desc zero;
    if (!desc)
        desc = &zero;
    memset(out, 0, sizeof *out);
    if (!scene || !light || light->type < ELM_LIGHT_POINT || light->type > ELM_LIGHT_DIRECTIONAL) {
        elm_logf(log, 0, "light has no valid type");
        return ELM_ERR_INVALID_ARGUMENT;
    }
    const char *name = light->name ? light->name : "";

    out->resolution = desc->resolution ? desc->resolution : DEFAULT_RESOLUTION;
    if (out->resolution > MAX_RESOLUTION) {
        elm_logf(log, 0, "light \"%s\": resolution %u exceeds the maximum %u", name,
                 out->resolution, MAX_RESOLUTION);
        return ELM_ERR_INVALID_ARGUMENT;
    }
    out->near_plane = desc->near_plane;
    out->far_plane = desc->far_plane;
    /* 3.4e38: the planes become float uniforms and clip-space values */
    if (out->near_plane < 0 || out->far_plane < 0 || !(out->near_plane <= 3.4e38) || !(out->far_plane <= 3.4e38) ||
        (out->near_plane > 0 && out->far_plane > 0 && out->near_plane >= out->far_plane)) {
        elm_logf(log, 0, "light \"%s\": need 0 < near < far (near %g, far %g)", name,
                 out->near_plane, out->far_plane);
        return ELM_ERR_INVALID_ARGUMENT;
    }
    out->bias_constant = is_set(desc->bias_constant, desc->set_bias_constant) ? desc->bias_constant : 0.5;
    out->bias_slope = is_set(desc->bias_slope, desc->set_bias_slope) ? desc->bias_slope : 1.0;
    out->bias_absolute = is_set(desc->bias_absolute, desc->set_bias_absolute) ? desc->bias_absolute : 0.0;
    if (!(out->bias_constant >= 0 && out->bias_slope >= 0 && out->bias_absolute >= 0) ||
        !isfinite(out->bias_constant + out->bias_slope + out->bias_absolute)) {
        elm_logf(log, 0, "light \"%s\": bias values must be finite and >= 0", name);
        return ELM_ERR_INVALID_ARGUMENT;
    }
    memcpy(out->ambient, desc->ambient, sizeof out->ambient);
    out->depth_bits = desc->depth_bits ? desc->depth_bits : 32;
    out->no_incident = desc->no_incident;
    if (out->depth_bits != 8 && out->depth_bits != 16 && out->depth_bits != 32) {
        elm_logf(log, 0, "light \"%s\": depth bits must be 8, 16 or 32", name);
        return ELM_ERR_INVALID_ARGUMENT;
    }

    double bmin[3], bmax[3];
    int has_geometry = elm_scene_bounds(scene, bmin, bmax);

    if (light->type == ELM_LIGHT_DIRECTIONAL) {
        out->layout = ELM_LAYOUT_SINGLE;
        out->orthographic = 1;
        double origin[3] = { 0, 0, 0 }, rot[16];
        elm_mat4_look_dir(origin, light->direction, light->up, rot);
        ortho_acc a = { rot, { INFINITY, INFINITY, INFINITY }, { -INFINITY, -INFINITY, -INFINITY }, 0 };
        for_each_box(scene, ortho_box, &a);
        if (!a.any) {
            for (int k = 0; k < 3; k++) { a.lo[k] = -1; a.hi[k] = 1; }
        }
        /* Centre the map on the scene's projection; put the eye just in
         * front of the nearest geometry so that z starts near zero. */
        double cx = 0.5 * (a.lo[0] + a.hi[0]), cy = 0.5 * (a.lo[1] + a.hi[1]);
        double hx = 0.5 * (a.hi[0] - a.lo[0]), hy = 0.5 * (a.hi[1] - a.lo[1]);
        double depth = a.hi[2] - a.lo[2];
        double ext = fmax(fmax(hx, hy), fmax(depth, 1e-6));
        double margin = 1e-3 * ext;
        hx += margin; hy += margin;
        double eye_z = a.hi[2] + margin;      /* in rotated space; view looks down -z */
        /* eye in world = R^T (cx, cy, eye_z) */
        double eye[3];
        for (int k = 0; k < 3; k++)
            eye[k] = rot[k * 4 + 0] * cx + rot[k * 4 + 1] * cy + rot[k * 4 + 2] * eye_z;
        elm_mat4_look_dir(eye, light->direction, light->up, out->view);
        out->ortho_half[0] = hx;
        out->ortho_half[1] = hy;
        out->clip_near = out->near_plane > 0 ? out->near_plane : 0.0;
        out->clip_far = out->far_plane > 0 ? out->far_plane : (eye_z - a.lo[2]) + margin;
        if (out->clip_far <= out->clip_near)
            out->clip_far = out->clip_near + 1.0;
        elm_mat4_ortho(-hx, hx, -hy, hy, out->clip_near, out->clip_far, out->proj);
        return ELM_OK;
    }

    int cube = light->type == ELM_LIGHT_POINT || light->outer_cone > MAX_SPOT_HALF_ANGLE;
    if (light->type == ELM_LIGHT_SPOT && cube)
        elm_logf(log, 2, "light \"%s\": spot cone half angle %.1f deg > %.0f deg, baked as a cube map",
                 name, light->outer_cone * 180.0 / M_PI, MAX_SPOT_HALF_ANGLE * 180.0 / M_PI);
    out->layout = cube ? ELM_LAYOUT_CUBE : ELM_LAYOUT_SINGLE;
    out->fov = cube ? M_PI / 2 : 2.0 * light->outer_cone;
    elm_mat4_look_dir(light->position, light->direction, light->up, out->view);

    /* Conservative clip planes from the primitives' world boxes: eye-plane
     * depth z = distance * cos(angle off axis), and the widest angle is the
     * frustum's corner. */
    dist_acc a = { { light->position[0], light->position[1], light->position[2] }, INFINITY, 0.0, 0 };
    for_each_box(scene, dist_box, &a);
    if (!has_geometry || !a.any) {
        a.dmin = 0.1;
        a.dmax = 1.0;
    }
    double t = tan(out->fov / 2.0);
    double cos_corner = 1.0 / sqrt(1.0 + 2.0 * t * t);
    double far_c = a.dmax * 1.001 + 1e-9;
    if (light->range > 0 && light->range < far_c)
        far_c = light->range;   /* nothing beyond range receives this light */
    double near_c = a.dmin * cos_corner * 0.99;
    if (near_c < far_c * 1e-6)
        near_c = far_c * 1e-6;
    out->clip_near = out->near_plane > 0 ? out->near_plane : near_c;
    out->clip_far = out->far_plane > 0 ? out->far_plane : far_c;
    if (out->clip_far <= out->clip_near)
        out->clip_far = out->clip_near * 2.0;
    elm_mat4_perspective(out->fov, 1.0, out->clip_near, out->clip_far, out->proj);
    return ELM_OK;
}

/* Rows (right, up, back) of each GL cube face in the light's frame, from the
 * cube-map selection table of the GL spec: for major axis +X the face's
 * s axis is -z and t axis is -y, etc. */
static const double face_rows[6][9] = {
    { 0, 0, -1,  0, -1, 0,  -1, 0, 0 },    /* +X: s=-z t=-y, looks +x */
    { 0, 0, 1,   0, -1, 0,  1, 0, 0 },     /* -X: s=+z t=-y, looks -x */
    { 1, 0, 0,   0, 0, 1,   0, -1, 0 },    /* +Y: s=+x t=+z, looks +y */
    { 1, 0, 0,   0, 0, -1,  0, 1, 0 },     /* -Y: s=+x t=-z, looks -y */
    { 1, 0, 0,   0, -1, 0,  0, 0, -1 },    /* +Z: s=+x t=-y, looks +z */
    { -1, 0, 0,  0, -1, 0,  0, 0, 1 },     /* -Z: s=-x t=-y, looks -z */
};

void elm_cube_face_view(const elm_bake_params *params, int face, double out_view[16])
{
    double r[16];
    elm_mat4_identity(r);
    for (int row = 0; row < 3; row++)
        for (int c = 0; c < 3; c++)
            r[c * 4 + row] = face_rows[face][row * 3 + c];
    elm_mat4_mul(r, params->view, out_view);
}
