/* test_core.c - matrices, the depth encoding, the glTF spot and range
 * formulas (against values worked out by hand from the KHR_lights_punctual
 * reference), bake parameter resolution and the cube-face convention
 * (against the OpenGL spec's cube-map selection table, re-implemented
 * here). */
#include "check.h"
#include "testscene.h"

static void test_matrices(void)
{
    double t[3] = { 1, -2, 3 }, q[4] = { 0, sin(M_PI / 6), 0, cos(M_PI / 6) }, s[3] = { 2, 3, 4 };
    double m[16], inv[16], id[16];
    elm_mat4_from_trs(t, q, s, m);
    /* rotation of 60 degrees about +Y maps +X to (cos60, 0, -sin60) */
    double p[3] = { 1, 0, 0 }, r[3];
    elm_mat4_transform_point(m, p, r);
    CHECK_NEAR(r[0], 1 + 2 * cos(M_PI / 3), 1e-12);
    CHECK_NEAR(r[1], -2, 1e-12);
    CHECK_NEAR(r[2], 3 - 2 * sin(M_PI / 3), 1e-12);
    CHECK(elm_mat4_invert(m, inv));
    elm_mat4_mul(m, inv, id);
    double err = 0;
    for (int i = 0; i < 16; i++)
        err = fmax(err, fabs(id[i] - ((i % 5) == 0 ? 1.0 : 0.0)));
    CHECK(err < 1e-12);
    double z[16] = { 0 };
    CHECK(!elm_mat4_invert(z, inv));

    /* look_dir: the eye maps to the origin, dir to -Z, up stays up */
    double eye[3] = { 5, 1, -2 }, dir[3] = { 0, 0, 1 }, up[3] = { 0, 1, 0 }, v[16];
    elm_mat4_look_dir(eye, dir, up, v);
    elm_mat4_transform_point(v, eye, r);
    CHECK_NEAR(fabs(r[0]) + fabs(r[1]) + fabs(r[2]), 0, 1e-12);
    double ahead[3] = { 5, 1, 1 };
    elm_mat4_transform_point(v, ahead, r);
    CHECK_NEAR(r[2], -3, 1e-12);
    double above[3] = { 5, 2, -2 };
    elm_mat4_transform_point(v, above, r);
    CHECK_NEAR(r[1], 1, 1e-12);

    /* perspective: near -> -1, far -> +1 in NDC */
    double pr[16], a[3] = { 0, 0, -0.5 }, b[3] = { 0, 0, -100 };
    elm_mat4_perspective(M_PI / 2, 1, 0.5, 100, pr);
    elm_mat4_transform_point(pr, a, r);
    CHECK_NEAR(r[2], -1, 1e-12);
    elm_mat4_transform_point(pr, b, r);
    CHECK_NEAR(r[2], 1, 1e-12);
    double o[16], c[3] = { 1, 2, -3 };
    elm_mat4_ortho(-2, 2, -4, 4, 1, 5, o);
    elm_mat4_transform_point(o, c, r);
    CHECK_NEAR(r[0], 0.5, 1e-12);
    CHECK_NEAR(r[1], 0.5, 1e-12);
    CHECK_NEAR(r[2], 0.0, 1e-12);
}

static void test_formulas(void)
{
    /* range window, not squared: max(min(1 - (d/r)^4, 1), 0) / d^2 */
    CHECK_NEAR(elm_range_attenuation(2.0, 0.0), 0.25, 1e-15);
    CHECK_NEAR(elm_range_attenuation(2.0, 4.0), (1 - 1.0 / 16) / 4, 1e-15);  /* 0.234375 */
    CHECK_NEAR(elm_range_attenuation(4.0, 4.0), 0.0, 1e-15);
    CHECK_NEAR(elm_range_attenuation(5.0, 4.0), 0.0, 1e-15);
    CHECK_NEAR(elm_range_attenuation(0.0, 0.0), 0.0, 0);   /* no division by zero */
    /* spot: inner 0, outer pi/4: scale = 1/(1 - cos45) = 3.41421356,
     * offset = -cos45 * scale = -2.41421356 */
    CHECK_NEAR(elm_spot_falloff(1.0, 0, M_PI / 4), 1.0, 1e-12);
    CHECK_NEAR(elm_spot_falloff(cos(M_PI / 4), 0, M_PI / 4), 0.0, 1e-12);
    CHECK_NEAR(elm_spot_falloff(cos(M_PI / 2), 0, M_PI / 4), 0.0, 1e-12);
    /* at 30 degrees: a = 0.8660254 * 3.41421356 - 2.41421356 = 0.54258212, a^2 = 0.29439535 */
    CHECK_NEAR(elm_spot_falloff(cos(M_PI / 6), 0, M_PI / 4), 0.29439535, 1e-7);
    /* inner == outer (Blender's exporter): the 0.001 guard; a hard edge */
    CHECK_NEAR(elm_spot_falloff(cos(0.29), 0.3, 0.3), 1.0, 1e-12);
    CHECK_NEAR(elm_spot_falloff(cos(0.31), 0.3, 0.3), 0.0, 1e-12);
    CHECK(isfinite(elm_spot_falloff(cos(0.3), 0.3, 0.3)));
    /* the paper's encoding */
    CHECK_NEAR(elm_depth_encode(2.0, 1.0, 5.0, 0.0), 0.75, 1e-15);
    CHECK_NEAR(elm_depth_encode(1.0, 1.0, 5.0, 0.0), 1.0, 1e-15);
    CHECK_NEAR(elm_depth_encode(5.0, 1.0, 5.0, 0.0), 0.0, 1e-15);
    CHECK_NEAR(elm_depth_encode(2.0, 1.0, 5.0, 0.4), 0.65, 1e-15);
    CHECK(strcmp(elm_status_string(ELM_OK), "ok") == 0);
    CHECK(strcmp(elm_status_string((elm_status)999), "unknown status") == 0);
}

/* OpenGL 4.5 spec, table 8.19: major axis -> (face, sc, tc, ma). */
static int gl_cube_select(const double d[3], double *s, double *t)
{
    double ax = fabs(d[0]), ay = fabs(d[1]), az = fabs(d[2]);
    int face;
    double sc, tc, ma;
    if (ax >= ay && ax >= az) {
        face = d[0] > 0 ? 0 : 1; ma = ax;
        sc = d[0] > 0 ? -d[2] : d[2]; tc = -d[1];
    } else if (ay >= az) {
        face = d[1] > 0 ? 2 : 3; ma = ay;
        sc = d[0]; tc = d[1] > 0 ? d[2] : -d[2];
    } else {
        face = d[2] > 0 ? 4 : 5; ma = az;
        sc = d[2] > 0 ? d[0] : -d[0]; tc = -d[1];
    }
    *s = 0.5 * (sc / ma + 1);
    *t = 0.5 * (tc / ma + 1);
    return face;
}

static void test_cube_faces(void)
{
    elm_scene *sc;
    elm_scene_create(&sc);
    ts_plane_y(sc, 0, 5, -1);
    elm_light *l = ts_add_light(sc, ELM_LIGHT_POINT, "p");
    l->position[0] = 1; l->position[1] = 2; l->position[2] = 3;
    /* an arbitrary orientation: the faces live in the light's frame */
    double a = 0.4;
    l->direction[0] = sin(a); l->direction[1] = 0; l->direction[2] = -cos(a);
    l->up[0] = 0; l->up[1] = 1; l->up[2] = 0;
    elm_bake_params p;
    CHECK(elm_bake_params_resolve(sc, l, NULL, NULL, &p) == ELM_OK);
    CHECK(p.layout == ELM_LAYOUT_CUBE);
    CHECK_NEAR(p.fov, M_PI / 2, 1e-15);
    int bad = 0;
    unsigned seed = 12345;
    for (int k = 0; k < 2000; k++) {
        double d[3];
        for (int i = 0; i < 3; i++) {
            seed = seed * 1103515245u + 12345u;
            d[i] = ((seed >> 8) & 0xFFFF) / 32768.0 - 1.0;
        }
        /* world point along light-frame direction d */
        double wp[3];
        double right[3] = { p.view[0], p.view[4], p.view[8] };
        double upv[3] = { p.view[1], p.view[5], p.view[9] };
        double back[3] = { p.view[2], p.view[6], p.view[10] };
        for (int i = 0; i < 3; i++)
            wp[i] = l->position[i] + d[0] * right[i] + d[1] * upv[i] + d[2] * back[i];
        double s, t;
        int face = gl_cube_select(d, &s, &t);
        double fv[16], e[3], ndc[3];
        elm_cube_face_view(&p, face, fv);
        elm_mat4_transform_point(fv, wp, e);
        elm_mat4_transform_point(p.proj, e, ndc);
        double ma = fmax(fabs(d[0]), fmax(fabs(d[1]), fabs(d[2])));
        if (fabs(0.5 * (ndc[0] + 1) - s) > 1e-9 || fabs(0.5 * (ndc[1] + 1) - t) > 1e-9 ||
            fabs(-e[2] - ma) > 1e-9)
            bad++;
    }
    CHECK_MSG(bad == 0, "%d of 2000 directions disagree with the GL cube-map table", bad);
    /* each face view is a proper rotation (no mirroring) */
    for (int f = 0; f < 6; f++) {
        double fv[16];
        elm_cube_face_view(&p, f, fv);
        double det = fv[0] * (fv[5] * fv[10] - fv[9] * fv[6]) - fv[4] * (fv[1] * fv[10] - fv[9] * fv[2]) +
                     fv[8] * (fv[1] * fv[6] - fv[5] * fv[2]);
        CHECK_NEAR(det, 1.0, 1e-12);
    }
    elm_scene_destroy(sc);
}

static void test_params(void)
{
    elm_scene *sc;
    elm_scene_create(&sc);
    ts_plane_y(sc, 0, 5, -1);
    elm_light *l = ts_add_light(sc, ELM_LIGHT_SPOT, "s");
    l->position[1] = 3;
    l->direction[1] = -1; l->direction[2] = 0;
    l->up[1] = 0; l->up[2] = -1;
    l->outer_cone = 0.5f;
    elm_bake_params p;
    CHECK(elm_bake_params_resolve(sc, l, NULL, NULL, &p) == ELM_OK);
    CHECK(p.layout == ELM_LAYOUT_SINGLE);
    CHECK(p.resolution == 1024);
    CHECK_NEAR(p.fov, 1.0, 1e-6);
    CHECK_NEAR(p.bias_constant, 0.5, 0);
    CHECK_NEAR(p.bias_slope, 1.0, 0);
    CHECK(p.clip_near > 0 && p.clip_near <= 3.0 && p.clip_far >= 3.0);
    /* explicit zero bias is a value, not "default" */
    elm_bake_desc d = { 0 };
    d.set_bias_constant = 1;
    CHECK(elm_bake_params_resolve(sc, l, &d, NULL, &p) == ELM_OK);
    CHECK_NEAR(p.bias_constant, 0.0, 0);
    d.resolution = 16385;
    CHECK(elm_bake_params_resolve(sc, l, &d, NULL, &p) == ELM_ERR_INVALID_ARGUMENT);
    d.resolution = 0;
    d.near_plane = 5; d.far_plane = 2;
    CHECK(elm_bake_params_resolve(sc, l, &d, NULL, &p) == ELM_ERR_INVALID_ARGUMENT);
    d.near_plane = 0; d.far_plane = 0;
    d.depth_bits = 12;
    CHECK(elm_bake_params_resolve(sc, l, &d, NULL, &p) == ELM_ERR_INVALID_ARGUMENT);
    /* a wide spot becomes a cube */
    l->outer_cone = 1.2f;
    CHECK(elm_bake_params_resolve(sc, l, NULL, NULL, &p) == ELM_OK);
    CHECK(p.layout == ELM_LAYOUT_CUBE);
    /* range clips the far plane */
    l->outer_cone = 0.5f;
    l->range = 3.5f;
    CHECK(elm_bake_params_resolve(sc, l, NULL, NULL, &p) == ELM_OK);
    CHECK_NEAR(p.clip_far, 3.5, 1e-6);
    /* validation */
    elm_error msg = { 0 };
    CHECK(elm_scene_validate(sc, &msg) == ELM_OK);
    l->direction[1] = -2;
    CHECK(elm_scene_validate(sc, &msg) == ELM_ERR_INVALID_SCENE);
    CHECK(strstr(msg.message, "light \"s\"") != NULL);
    l->direction[1] = -1;
    sc->meshes[0].primitives[0].indices[2] = 99;
    CHECK(elm_scene_validate(sc, &msg) == ELM_ERR_INVALID_SCENE);
    CHECK(strstr(msg.message, "meshes[0].primitives[0]: index 99 >= vertex count 4") != NULL);
    sc->meshes[0].primitives[0].indices[2] = 2;
    sc->meshes[0].primitives[0].positions[4] = NAN;
    CHECK(elm_scene_validate(sc, &msg) == ELM_ERR_INVALID_SCENE);
    CHECK(strstr(msg.message, "non-finite") != NULL);
    elm_scene_destroy(sc);
}

/* elm_error_log: the last level-0 message in the elm_error, cut to
 * ELM_ERROR_MAX; every message forwarded; elm_errorf sets status and
 * message and returns the status, NULL silent; threads = 0 resolved the
 * same way. */
typedef struct seen {
    int count, levels;
    char last[64];
} seen;

static void count_fn(void *user, int level, const char *message)
{
    seen *s = user;
    s->count++;
    s->levels |= 1 << level;
    snprintf(s->last, sizeof s->last, "%s", message);
}

static void test_error_log(void)
{
    elm_error err = { .message = "x" };
    seen s = { 0, 0, "" };
    elm_error_log c = { .next = { count_fn, &s }, .err = &err };
    elm_log l = elm_error_log_log(&c);
    l.fn(l.user, 2, "a note");
    CHECK(strcmp(err.message, "x") == 0);
    l.fn(l.user, 0, "first");
    l.fn(l.user, 1, "a warning");
    CHECK(strcmp(err.message, "first") == 0);
    char longer[ELM_ERROR_MAX + 40];
    memset(longer, 'e', sizeof longer - 1);
    longer[sizeof longer - 1] = '\0';
    l.fn(l.user, 0, longer);
    CHECK(strlen(err.message) == ELM_ERROR_MAX - 1 && err.message[0] == 'e');   /* cut to the buffer + NUL */
    CHECK(s.count == 4 && s.levels == 7 && strlen(s.last) == sizeof s.last - 1);
    elm_error_log quiet = { .err = &err };
    l = elm_error_log_log(&quiet);
    l.fn(l.user, 0, "alone");
    CHECK(strcmp(err.message, "alone") == 0 && elm_errorf(&err, ELM_ERR_PARSE, "%s:%d", "f", 3) == ELM_ERR_PARSE &&
          err.status == ELM_ERR_PARSE && strcmp(err.message, "f:3") == 0 &&
          elm_errorf(NULL, ELM_ERR_IO, "silent") == ELM_ERR_IO);
    CHECK(elm_default_threads() >= 1 && elm_default_threads() <= ELM_DEFAULT_THREADS_MAX);
    CHECK(elm_threads_resolve(0) == elm_default_threads() && elm_threads_resolve(-3) == elm_default_threads());
    CHECK(elm_threads_resolve(5) == 5);
}

int main(void)
{
    test_error_log();
    test_matrices();
    test_formulas();
    test_cube_faces();
    test_params();
    return check_summary("test_core");
}
