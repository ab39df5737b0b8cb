/* test_ref_brdf.c - elm-ref's glTF material (ELM_REF_BRDF_GLTF) against
 * closed forms computed here by hand, not by core/brdf.c:
 *   - highlight: a point light over a plane seen by a perspective camera.
 *     The mirror point M is where the segment from the light to the eye
 *     reflected in the plane meets it; there H = N, so D = 1 / (pi alpha^2)
 *     (its maximum), N.L = N.V = V.H = cos(theta), and the radiance is
 *       I / d^2 cos(theta) [ (1 - F) c / pi + F / (pi alpha^2) * Vis ],
 *       F = 0.04 + 0.96 (1 - cos)^5, Vis = 1 / (4 cos sqrt(cos^2 (1 -
 *       alpha^2) + alpha^2))
 *     (metal: F = c + (1 - c)(1 - cos)^5, no diffuse). The camera looks at
 *     M through the centre of an odd-sized image, so M is the centre
 *     pixel's value, and for a sharp lobe the brightest specular pixel;
 *   - normal texture: a plane whose constant tangent-space normal tilts
 *     the shading normal by a known angle shades, at the same point, like
 *     a plane tilted by that angle (diffuse and specular, under a spot
 *     light), with normalTexture.scale applied to x and y;
 *   - occlusion scales only the ambient base term; metallicRoughness
 *     texture channels (B metal, G rough) multiply the factors;
 *   - Lambert (the default) is unchanged: albedo / pi, all of it in the
 *     diffuse layer. */
#include <stdint.h>

#include "check.h"
#include "testscene.h"
#include "../../ref/ref.h"

#define N_IMG 201

static uint32_t add_texture(elm_scene *s, const uint8_t rgba[4])
{
    s->images = realloc(s->images, (s->image_count + 1) * sizeof *s->images);
    elm_image *im = &s->images[s->image_count];
    im->hdr = NULL;          /* not an EXR light texture */
    im->width = im->height = 1;
    im->pixels = malloc(4);
    memcpy(im->pixels, rgba, 4);
    s->textures = realloc(s->textures, (s->texture_count + 1) * sizeof *s->textures);
    elm_texture *t = &s->textures[s->texture_count];
    memset(t, 0, sizeof *t);
    t->image = s->image_count++;
    return s->texture_count++;
}

/* the plane y = 0 (half size h), uv = ((x + h) / 2h, (z + h) / 2h):
 * T = +x, and tangents by elm_tangents_generate */
static elm_primitive *floor_plane(elm_scene *s, double h, int32_t mat)
{
    ts_plane_y(s, 0.0, h, mat);
    elm_primitive *p = &s->meshes[s->mesh_count - 1].primitives[0];
    p->texcoords[0] = malloc(8 * sizeof(float));
    for (int i = 0; i < 4; i++) {
        p->texcoords[0][2 * i] = (float)((p->positions[3 * i] + h) / (2 * h));
        p->texcoords[0][2 * i + 1] = (float)((p->positions[3 * i + 2] + h) / (2 * h));
    }
    CHECK(elm_tangents_generate(p, 0, NULL) == ELM_OK);
    return p;
}

typedef struct shot {
    float px[N_IMG * N_IMG * 4];
    float diffuse[N_IMG * N_IMG * 3], specular[N_IMG * N_IMG * 3];
} shot;

/* renders from eye towards target (the centre pixel), vertical fov */
static elm_status render(const elm_scene *s, const double eye[3], const double target[3], double fov,
                         elm_ref_brdf brdf, elm_apply_base base, const float ambient[3], shot *o)
{
    elm_ref *r = NULL;
    elm_status st = elm_ref_create(s, &(elm_ref_desc){ 2, { NULL, NULL } }, &r, NULL);
    if (st != ELM_OK)
        return st;
    const elm_light *lights[4];
    for (uint32_t i = 0; i < s->light_count; i++)
        lights[i] = &s->lights[i];
    elm_ref_render_desc d;
    memset(&d, 0, sizeof d);
    d.width = d.height = N_IMG;
    double dir[3] = { target[0] - eye[0], target[1] - eye[1], target[2] - eye[2] };
    double l = sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
    for (int k = 0; k < 3; k++)
        dir[k] /= l;
    const double up[3] = { 0, 1, 0 };
    elm_mat4_look_dir(eye, dir, up, d.view);
    elm_mat4_perspective(fov, 1.0, 0.05, 0.0, d.proj);
    d.lights = lights;
    d.light_count = s->light_count;
    d.brdf = brdf;
    d.base = base;
    if (ambient)
        memcpy(d.ambient, ambient, sizeof d.ambient);
    elm_ref_surface surf = { NULL, NULL, NULL, o->diffuse, o->specular };
    st = elm_ref_render(r, &d, NULL, NULL, o->px, NULL, &surf);
    elm_ref_destroy(r);
    return st;
}

#define CENTRE ((N_IMG / 2) * N_IMG + N_IMG / 2)

static void test_highlight(void)
{
    static shot o;
    const double eye[3] = { -1.5, 2.0, 0.4 }, L[3] = { 1.2, 3.0, -0.3 };
    const double I = 40.0;
    /* the mirror point: eye reflected to (ex, -ey, ez), segment to L */
    double t = L[1] / (L[1] + eye[1]);
    double M[3] = { L[0] + t * (eye[0] - L[0]), 0.0, L[2] + t * (eye[2] - L[2]) };
    double dl = sqrt((L[0] - M[0]) * (L[0] - M[0]) + L[1] * L[1] + (L[2] - M[2]) * (L[2] - M[2]));
    double de = sqrt((eye[0] - M[0]) * (eye[0] - M[0]) + eye[1] * eye[1] + (eye[2] - M[2]) * (eye[2] - M[2]));
    double cl = L[1] / dl, ce = eye[1] / de;
    CHECK_NEAR(cl, ce, 1e-12);          /* the mirror condition */
    const double rough[] = { 0.1, 0.3, 0.6 };
    for (int metal = 0; metal <= 1; metal++)
        for (int ri = 0; ri < 3; ri++) {
            elm_scene *s;
            elm_scene_create(&s);
            const float c[3] = { 0.8f, 0.5f, 0.2f };
            int32_t m = (int32_t)ts_add_material(s, c[0], c[1], c[2]);
            s->materials[m].metallic = (float)metal;
            s->materials[m].roughness = (float)rough[ri];
            floor_plane(s, 20.0, m);
            elm_light *lt = ts_add_light(s, ELM_LIGHT_POINT, "bulb");
            memcpy(lt->position, L, sizeof L);
            lt->intensity = (float)I;
            CHECK(render(s, eye, M, 0.3, ELM_REF_BRDF_GLTF, ELM_BASE_NONE, NULL, &o) == ELM_OK);
            /* by hand */
            double a = rough[ri] * rough[ri], a2 = a * a, cs = cl;
            double D = 1.0 / (M_PI * a2);
            double Vis = 1.0 / (4.0 * cs * sqrt(cs * cs * (1 - a2) + a2));
            double w5 = pow(1 - cs, 5);
            double E = I / (dl * dl) * cs;
            for (int k = 0; k < 3; k++) {
                double F = metal ? c[k] + (1 - c[k]) * w5 : 0.04 + 0.96 * w5;
                double spec = F * D * Vis * E, diff = metal ? 0 : (1 - F) * c[k] / M_PI * E;
                CHECK_MSG(fabs(o.specular[3 * CENTRE + k] - spec) <= 2e-4 * spec,
                          "metal %d roughness %g channel %d: specular %.7g, closed form %.7g", metal, rough[ri], k,
                          o.specular[3 * CENTRE + k], spec);
                CHECK_MSG(fabs(o.diffuse[3 * CENTRE + k] - diff) <= 2e-4 * diff + 1e-12,
                          "metal %d roughness %g channel %d: diffuse %.7g, closed form %.7g", metal, rough[ri], k,
                          o.diffuse[3 * CENTRE + k], diff);
                CHECK_NEAR(o.px[4 * CENTRE + k], spec + diff, 2e-4 * (spec + diff));
            }
            /* the highlight: the brightest specular pixel is M's */
            int best = 0;
            for (int q = 0; q < N_IMG * N_IMG; q++)
                if (o.specular[3 * q + 1] > o.specular[3 * best + 1])
                    best = q;
            int bx = best % N_IMG - N_IMG / 2, by = best / N_IMG - N_IMG / 2;
            /* (a wider lobe moves with N.L and 1/d^2: roughness 0.3 peaks
             * 3 px from M in this view) */
            if (rough[ri] <= 0.1)
                CHECK_MSG(abs(bx) <= 1 && abs(by) <= 1, "metal %d roughness %g: the highlight peaks at (%+d, %+d) px from M",
                          metal, rough[ri], bx, by);
            elm_scene_destroy(s);
        }
}

/* a quad through the origin with normal n (unit), half size h */
static void tilted_plane(elm_scene *s, const double n[3], double h, int32_t mat)
{
    double a[3] = { 0, 0, 1 }, b[3];
    double d = a[0] * n[0] + a[1] * n[1] + a[2] * n[2];
    for (int k = 0; k < 3; k++)
        a[k] -= d * n[k];
    double l = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    for (int k = 0; k < 3; k++)
        a[k] /= l;
    b[0] = n[1] * a[2] - n[2] * a[1];       /* b = n x a */
    b[1] = n[2] * a[0] - n[0] * a[2];
    b[2] = n[0] * a[1] - n[1] * a[0];
    elm_primitive *p = ts_add_mesh(s, 4, 6, mat);
    const double st[4][2] = { { -1, -1 }, { -1, 1 }, { 1, 1 }, { 1, -1 } };
    for (int i = 0; i < 4; i++)
        for (int k = 0; k < 3; k++) {
            p->positions[3 * i + k] = (float)(h * (st[i][0] * b[k] + st[i][1] * a[k]));
            p->normals[3 * i + k] = (float)n[k];
        }
    /* (0, 1, 2): edges 2h a and 2h (a + b), a x b = n: CCW seen from n */
    const uint32_t idx[6] = { 0, 1, 2, 0, 2, 3 };
    memcpy(p->indices, idx, sizeof idx);
    ts_bounds(p);
}

static void test_normal_map(void)
{
    static shot a, b;
    const double eye[3] = { 0.3, 1.6, 1.9 }, origin[3] = { 0, 0, 0 };
    const double beta[] = { 0.2, 0.5, -0.35 };
    const float scales[] = { 1.0f, 0.6f, 1.0f };
    for (int i = 0; i < 3; i++) {
        /* the texel: tangent-space (sin beta, 0, cos beta), quantised to 8 bits */
        uint8_t px[4] = { (uint8_t)lrint((sin(beta[i]) + 1) / 2 * 255), 128,
                          (uint8_t)lrint((cos(beta[i]) + 1) / 2 * 255), 255 };
        double x = (2.0 * px[0] / 255 - 1) * scales[i], y = (2.0 * px[1] / 255 - 1) * scales[i], z = 2.0 * px[2] / 255 - 1;
        /* world: T = +x, B = cross(N, T) w = (y x x) = -z (w = +1), N = +y */
        double n[3] = { x, z, -y };
        double nl = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        for (int k = 0; k < 3; k++)
            n[k] /= nl;
        elm_scene *sa, *sb;
        elm_scene_create(&sa);
        elm_scene_create(&sb);
        elm_scene *both[2] = { sa, sb };
        for (int q = 0; q < 2; q++) {
            elm_scene *s = both[q];
            int32_t m = (int32_t)ts_add_material(s, 0.7f, 0.6f, 0.5f);
            s->materials[m].metallic = 0.0f;
            s->materials[m].roughness = 0.35f;
            if (q == 0) {
                s->materials[m].normal_texture.texture = (int32_t)add_texture(s, px);
                s->materials[m].normal_scale = scales[i];
                floor_plane(s, 5.0, m);
            } else {
                tilted_plane(s, n, 5.0, m);
            }
            elm_light *lt = ts_add_light(s, ELM_LIGHT_SPOT, "spot");
            const double lp[3] = { -0.8, 2.5, 0.6 };
            double ld[3] = { -lp[0], -lp[1], -lp[2] };
            double l = sqrt(ld[0] * ld[0] + ld[1] * ld[1] + ld[2] * ld[2]);
            for (int k = 0; k < 3; k++) {
                lt->position[k] = lp[k];
                lt->direction[k] = ld[k] / l;
            }
            double ux = lt->direction[0];       /* up = x made orthogonal to the direction */
            for (int k = 0; k < 3; k++)
                lt->up[k] = (k == 0) - ux * lt->direction[k];
            double ul = sqrt(lt->up[0] * lt->up[0] + lt->up[1] * lt->up[1] + lt->up[2] * lt->up[2]);
            for (int k = 0; k < 3; k++)
                lt->up[k] /= ul;
            lt->intensity = 25;
            lt->inner_cone = 0.2f;
            lt->outer_cone = 0.6f;
            elm_error msg = { 0 };
            CHECK_MSG(elm_scene_validate(s, &msg) == ELM_OK, "%s", msg.message);
        }
        CHECK(render(sa, eye, origin, 0.5, ELM_REF_BRDF_GLTF, ELM_BASE_NONE, NULL, &a) == ELM_OK);
        CHECK(render(sb, eye, origin, 0.5, ELM_REF_BRDF_GLTF, ELM_BASE_NONE, NULL, &b) == ELM_OK);
        for (int k = 0; k < 3; k++) {
            double da = a.diffuse[3 * CENTRE + k], db = b.diffuse[3 * CENTRE + k];
            double pa = a.specular[3 * CENTRE + k], pb = b.specular[3 * CENTRE + k];
            CHECK_MSG(db > 0 && fabs(da - db) <= 1e-4 * db, "tilt %g: diffuse %.7g (normal map) vs %.7g (tilted plane)",
                      beta[i], da, db);
            CHECK_MSG(pb > 0 && fabs(pa - pb) <= 1e-4 * pb, "tilt %g: specular %.7g (normal map) vs %.7g (tilted plane)",
                      beta[i], pa, pb);
        }
        /* and not like the flat plane (the tilt is visible) */
        sa->materials[0].normal_texture.texture = -1;
        CHECK(render(sa, eye, origin, 0.5, ELM_REF_BRDF_GLTF, ELM_BASE_NONE, NULL, &a) == ELM_OK);
        CHECK_MSG(fabs(a.px[4 * CENTRE + 1] - b.px[4 * CENTRE + 1]) > 0.02 * b.px[4 * CENTRE + 1],
                  "tilt %g: the flat plane shades like the tilted one", beta[i]);
        elm_scene_destroy(sa);
        elm_scene_destroy(sb);
    }
}

static void test_textures_and_lambert(void)
{
    static shot o, o2;
    const double eye[3] = { 0.0, 2.0, 1.0 }, origin[3] = { 0, 0, 0 };
    elm_scene *s;
    elm_scene_create(&s);
    int32_t m = (int32_t)ts_add_material(s, 0.6f, 0.6f, 0.6f);
    floor_plane(s, 5.0, m);
    elm_light *lt = ts_add_light(s, ELM_LIGHT_DIRECTIONAL, "sun");
    lt->direction[0] = 0; lt->direction[1] = -1; lt->direction[2] = 0;
    lt->up[0] = 0; lt->up[1] = 0; lt->up[2] = -1;
    lt->intensity = 3;
    const float amb[3] = { 0.5f, 0.5f, 0.5f };
    /* Lambert: albedo / pi * E * N.L, all diffuse; occlusion ignored */
    const uint8_t occl[4] = { 64, 255, 255, 255 };
    s->materials[m].occlusion_texture.texture = (int32_t)add_texture(s, occl);
    s->materials[m].occlusion_strength = 0.5f;
    CHECK(render(s, eye, origin, 0.5, ELM_REF_BRDF_LAMBERT, ELM_BASE_AMBIENT, amb, &o) == ELM_OK);
    CHECK_NEAR(o.diffuse[3 * CENTRE], 0.6 / M_PI * 3, 1e-6);
    CHECK(o.specular[3 * CENTRE] == 0);
    CHECK_NEAR(o.px[4 * CENTRE], 0.6 / M_PI * 3 + 0.5 * 0.6, 1e-6);
    /* glTF: the ambient term scaled by 1 + 0.5 (64/255 - 1); the light's is not */
    CHECK(render(s, eye, origin, 0.5, ELM_REF_BRDF_GLTF, ELM_BASE_AMBIENT, amb, &o) == ELM_OK);
    double ao = 1 + 0.5 * (64.0 / 255 - 1);
    CHECK_NEAR(o.px[4 * CENTRE] - o.diffuse[3 * CENTRE] - o.specular[3 * CENTRE], 0.5 * 0.6 * ao, 1e-6);
    CHECK(render(s, eye, origin, 0.5, ELM_REF_BRDF_GLTF, ELM_BASE_NONE, NULL, &o2) == ELM_OK);
    CHECK_NEAR(o.diffuse[3 * CENTRE], o2.diffuse[3 * CENTRE], 1e-7);
    /* metallicRoughness texture: B (metal) and G (rough) times the factors */
    s->materials[m].metallic = 1.0f;
    s->materials[m].roughness = 1.0f;
    const uint8_t mr[4] = { 0, 102, 0, 255 };      /* metal 0, rough 0.4 */
    s->materials[m].metallic_roughness_texture.texture = (int32_t)add_texture(s, mr);
    CHECK(render(s, eye, origin, 0.5, ELM_REF_BRDF_GLTF, ELM_BASE_NONE, NULL, &o) == ELM_OK);
    s->materials[m].metallic_roughness_texture.texture = -1;
    s->materials[m].metallic = 0.0f;
    s->materials[m].roughness = 0.4f;
    CHECK(render(s, eye, origin, 0.5, ELM_REF_BRDF_GLTF, ELM_BASE_NONE, NULL, &o2) == ELM_OK);
    for (int q = 0; q < N_IMG * N_IMG; q += 97) {
        CHECK_NEAR(o.specular[3 * q], o2.specular[3 * q], 1e-6 * (1 + o2.specular[3 * q]));
        CHECK_NEAR(o.diffuse[3 * q], o2.diffuse[3 * q], 1e-6);
    }
    CHECK(o2.specular[3 * CENTRE] > 0 && o2.diffuse[3 * CENTRE] > 0);
    elm_scene_destroy(s);
}

int main(void)
{
    test_highlight();
    test_normal_map();
    test_textures_and_lambert();
    return check_summary("test_ref_brdf");
}
