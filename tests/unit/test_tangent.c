/* test_tangent.c - tangents: elm_tangents_generate (core/tangent.c, the
 * MikkTSpace rules) against analytic surfaces, and the glTF loader's
 * TANGENT, normalTexture, occlusionTexture and metallic-roughness reading
 * on generated files and on the third-party scenes:
 *   - a quad whose UV axes are known: T = dP/du, w = +1 when
 *     cross(N, T) = -dP/dv (glTF's v runs down the image: the image lies
 *     upright on the surface); a mirrored image gives w = -1; a rotated
 *     UV frame rotates T;
 *   - a UV sphere (u = longitude): T is the unit dP/du, the direction of
 *     growing longitude (east), away from the poles;
 *   - degenerate UVs and missing texcoords: a stable unit tangent
 *     orthogonal to N, w = +1, all counted as fallbacks;
 *   - welded vertices (same position, normal, uv) get one tangent;
 *   - files: TANGENT read, normalized, w made exact; bad TANGENT (w, zero
 *     xyz, wrong type), metallicFactor, roughnessFactor, occlusion strength
 *     out of range: clear errors naming the element; skipped normal
 *     textures load no tangents;
 *   - ../shared/scenes: every primitive whose material has a normal
 *     texture carries unit tangents orthogonal to its normals (generated
 *     for Box With Spaces and ToyCar, from the file for TwoSidedPlane and
 *     LightsPunctualLamp, whose exporter's MikkTSpace tangents the
 *     generator must reproduce). */
#include <png.h>
#include <stdint.h>
#include <unistd.h>

#include "check.h"
#include "testscene.h"
#include "../../formats/formats.h"

static double dot3f(const float *a, const double *b)
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* a quad in the xy plane, normal +z, uv = M * (x, y) + (0.5, 0.5) */
static elm_primitive *quad(elm_scene *s, const double M[4])
{
    elm_primitive *p = ts_add_mesh(s, 4, 6, -1);
    const float v[12] = { -1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0 };
    memcpy(p->positions, v, sizeof v);
    p->texcoords[0] = calloc(8, sizeof(float));
    for (int i = 0; i < 4; i++) {
        p->normals[3 * i + 2] = 1;
        p->texcoords[0][2 * i] = (float)(M[0] * v[3 * i] + M[1] * v[3 * i + 1] + 0.5);
        p->texcoords[0][2 * i + 1] = (float)(M[2] * v[3 * i] + M[3] * v[3 * i + 1] + 0.5);
    }
    const uint32_t idx[6] = { 0, 1, 2, 0, 2, 3 };
    memcpy(p->indices, idx, sizeof idx);
    ts_bounds(p);
    return p;
}

static void test_quads(void)
{
    static const struct { double M[4]; double t[3]; float w; } cases[] = {
        { { 1, 0, 0, -1 }, { 1, 0, 0 }, 1 },       /* u = x, v = -y: the image upright on the quad */
        { { 1, 0, 0, 1 }, { 1, 0, 0 }, -1 },       /* v = y: mirrored */
        { { -1, 0, 0, 1 }, { -1, 0, 0 }, 1 },      /* u and v mirrored: turned by 180 degrees */
        { { -1, 0, 0, -1 }, { -1, 0, 0 }, -1 },    /* u mirrored */
        { { 0.5, 0, 0, 2 }, { 1, 0, 0 }, -1 },     /* scaled: direction only */
        { { 0, 1, 1, 0 }, { 0, 1, 0 }, 1 },        /* u = y, v = x: upright, turned by 90 degrees */
        { { 0, 1, -1, 0 }, { 0, 1, 0 }, -1 },
        { { 0.6, 0.8, 0.8, -0.6 }, { 0.6, 0.8, 0 }, 1 },
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        elm_scene *s;
        elm_scene_create(&s);
        elm_primitive *p = quad(s, cases[c].M);
        uint32_t fell = 99;
        CHECK(elm_tangents_generate(p, 0, &fell) == ELM_OK && p->tangents && fell == 0);
        /* dP/du = M^-1's first column, normalized */
        const double *M = cases[c].M;
        double det = M[0] * M[3] - M[1] * M[2], dpdu[3] = { M[3] / det, -M[2] / det, 0 };
        double l = sqrt(dpdu[0] * dpdu[0] + dpdu[1] * dpdu[1]);
        for (int i = 0; i < 4; i++) {
            const float *t = p->tangents + 4 * i;
            CHECK_MSG(fabs(dot3f(t, cases[c].t) - 1) < 1e-6 && fabs(t[0] * dpdu[0] + t[1] * dpdu[1] - l) < 1e-5 * l,
                      "case %zu vertex %d: T = (%g, %g, %g), expected (%g, %g, %g)", c, i, t[0], t[1], t[2],
                      cases[c].t[0], cases[c].t[1], cases[c].t[2]);
            CHECK_MSG(t[3] == cases[c].w, "case %zu vertex %d: w = %g, expected %g", c, i, t[3], cases[c].w);
        }
        CHECK(elm_scene_validate(s, NULL) == ELM_OK);
        /* texcoord set 1 absent: stable fallbacks, orthogonal to N */
        CHECK(elm_tangents_generate(p, 1, &fell) == ELM_OK && fell == 4);
        for (int i = 0; i < 4; i++)
            CHECK(p->tangents[4 * i] == 1 && p->tangents[4 * i + 1] == 0 && p->tangents[4 * i + 2] == 0 &&
                  p->tangents[4 * i + 3] == 1);
        CHECK(elm_tangents_generate(p, 2, NULL) == ELM_ERR_INVALID_ARGUMENT);
        elm_scene_destroy(s);
    }
    {   /* all uv equal: degenerate, fallback; N along x takes the y axis */
        elm_scene *s;
        elm_scene_create(&s);
        const double M[4] = { 0, 0, 0, 0 };
        elm_primitive *p = quad(s, M);
        for (int i = 0; i < 4; i++) {
            p->normals[3 * i] = 1;
            p->normals[3 * i + 2] = 0;
        }
        uint32_t fell = 0;
        CHECK(elm_tangents_generate(p, 0, &fell) == ELM_OK && fell == 4);
        for (int i = 0; i < 4; i++)
            CHECK(p->tangents[4 * i + 1] == 1 && p->tangents[4 * i] == 0 && p->tangents[4 * i + 3] == 1);
        p->indices[5] = 4;      /* out of range */
        CHECK(elm_tangents_generate(p, 0, NULL) == ELM_ERR_INVALID_ARGUMENT);
        p->indices[5] = 3;
        elm_scene_destroy(s);
    }
}

/* a roof: two triangles, unshared vertices, the ridge's two copies of each
 * vertex identical (position, normal, uv): welded, one tangent each */
static void test_weld(void)
{
    elm_scene *s;
    elm_scene_create(&s);
    elm_primitive *p = ts_add_mesh(s, 6, 6, -1);
    const float v[18] = { 0, 0, 0, 1, 0, 0, 1, 1, 0.5f,   0, 0, 0, 1, 1, 0.5f, 0, 1, 0.5f };
    const float uv[12] = { 0, 0, 1, 0, 1, 1,   0, 0, 1, 1, 0, 1 };
    memcpy(p->positions, v, sizeof v);
    p->texcoords[0] = malloc(sizeof uv);
    memcpy(p->texcoords[0], uv, sizeof uv);
    for (int i = 0; i < 6; i++) {
        double n[3] = { 0, -0.5, 1 };
        double l = sqrt(1.25);
        for (int k = 0; k < 3; k++)
            p->normals[3 * i + k] = (float)(n[k] / l);
        p->indices[i] = (uint32_t)i;
    }
    CHECK(elm_tangents_generate(p, 0, NULL) == ELM_OK);
    CHECK(memcmp(p->tangents + 0, p->tangents + 12, 16) == 0);      /* vertex 0 = vertex 3 */
    CHECK(memcmp(p->tangents + 8, p->tangents + 16, 16) == 0);      /* vertex 2 = vertex 4 */
    for (int i = 0; i < 6; i++)
        CHECK_NEAR(p->tangents[4 * i], 1.0, 1e-6);      /* dP/du = +x, orthogonal to N already */
    elm_scene_destroy(s);
}

static void test_sphere(void)
{
    elm_scene *s;
    elm_scene_create(&s);
    const double c[3] = { 0, 0, 0 };
    int seg = 192, rings = 96;
    ts_sphere(s, c, 1.0, seg, rings, -1);
    elm_primitive *p = &s->meshes[0].primitives[0];
    p->texcoords[0] = malloc(2 * p->vertex_count * sizeof(float));
    uint32_t k = 0;
    for (int j = 0; j <= rings; j++)
        for (int i = 0; i <= seg; i++, k++) {
            p->texcoords[0][2 * k] = (float)i / seg;        /* u: longitude */
            p->texcoords[0][2 * k + 1] = (float)j / rings;  /* v: from the north pole down */
        }
    uint32_t fell = 99;
    /* only a pole vertex whose every triangle has no area falls back (one
     * per pole at most: the others take their ring's chord) */
    CHECK_MSG(elm_tangents_generate(p, 0, &fell) == ELM_OK && fell <= 2, "%u fallbacks", fell);
    double worst = 1, worst_mid = 1, worst_orth = 0;
    int wrong_w = 0;
    k = 0;
    for (int j = 0; j <= rings; j++)
        for (int i = 0; i <= seg; i++, k++) {
            double th = M_PI * j / rings, ph = 2 * M_PI * i / seg;
            if (j == 0 || j == rings)
                continue;       /* poles: longitude has no direction */
            /* position (sin th cos ph, cos th, -sin th sin ph): dP/dph */
            double east[3] = { -sin(ph), 0, -cos(ph) };
            const float *t = p->tangents + 4 * k;
            double d = dot3f(t, east);
            double nd[3] = { p->normals[3 * k], p->normals[3 * k + 1], p->normals[3 * k + 2] };
            if (d < worst)
                worst = d;
            if (th > M_PI / 6 && th < 5 * M_PI / 6 && d < worst_mid)
                worst_mid = d;
            if (fabs(dot3f(t, nd)) > worst_orth)
                worst_orth = fabs(dot3f(t, nd));
            /* cross(N, T) w must point along -dP/dv (north: up the image) */
            double south[3] = { -cos(th) * cos(ph), sin(th), cos(th) * sin(ph) };
            double b[3] = { nd[1] * t[2] - nd[2] * t[1], nd[2] * t[0] - nd[0] * t[2], nd[0] * t[1] - nd[1] * t[0] };
            double bs = (b[0] * south[0] + b[1] * south[1] + b[2] * south[2]) * t[3];
            wrong_w += !(bs > 0.99);
        }
    /* the mesh's tangents are its chords' dP/du, off the smooth sphere's
     * by a fraction of the segment angle (1.9 degrees; measured: 0.9 at
     * worst, cos = 0.99987) */
    CHECK_MSG(worst > 0.9995, "sphere: the worst tangent is %.6f off the longitude direction", worst);
    CHECK_MSG(worst_mid > 0.9998, "sphere: the worst tangent between 30 and 150 degrees is %.6f off", worst_mid);
    CHECK_MSG(worst_orth < 1e-6, "sphere: tangent . normal up to %g", worst_orth);
    CHECK_MSG(wrong_w == 0, "sphere: %d vertices with the wrong bitangent sign", wrong_w);
    elm_scene_destroy(s);
}

/* ---------------------------------------------------------- files */

static char dir[256];

static const char *b64(const uint8_t *p, size_t n)
{
    static char out[8192];
    static const char al[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    size_t o = 0;
    for (size_t i = 0; i < n; i += 3) {
        uint32_t v = (uint32_t)p[i] << 16 | (i + 1 < n ? (uint32_t)p[i + 1] << 8 : 0) | (i + 2 < n ? p[i + 2] : 0);
        out[o++] = al[v >> 18 & 63];
        out[o++] = al[v >> 12 & 63];
        out[o++] = i + 1 < n ? al[v >> 6 & 63] : '=';
        out[o++] = i + 2 < n ? al[v & 63] : '=';
    }
    out[o] = 0;
    return out;
}

/* A quad (POSITION, NORMAL, TEXCOORD_0, TANGENT with w, indices) whose
 * material has a normal texture (a 1x1 PNG); mat_extra is JSON inside the
 * material, tan_type the TANGENT accessor's type. Returns the path. */
static const char *write_quad(const char *name, float w, const float *t0, const char *mat_extra,
                              const char *tan_type, int with_tangent)
{
    uint8_t bin[4 * (12 + 12 + 8 + 16) + 12];
    float pos[12] = { -1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0 }, nrm[12], uv[8] = { 0, 1, 1, 1, 1, 0, 0, 0 }, tan[16];
    for (int i = 0; i < 4; i++) {
        nrm[3 * i] = 0; nrm[3 * i + 1] = 0; nrm[3 * i + 2] = 1;
        tan[4 * i] = 2; tan[4 * i + 1] = 0; tan[4 * i + 2] = 0; tan[4 * i + 3] = w;
    }
    if (t0)
        memcpy(tan, t0, 4 * sizeof(float));
    uint16_t idx[6] = { 0, 1, 2, 0, 2, 3 };
    memcpy(bin, pos, 48);
    memcpy(bin + 48, nrm, 48);
    memcpy(bin + 96, uv, 32);
    memcpy(bin + 128, tan, 64);
    memcpy(bin + 192, idx, 12);
    uint8_t px[4] = { 128, 128, 255, 255 };
    png_image im;
    memset(&im, 0, sizeof im);
    im.version = PNG_IMAGE_VERSION;
    im.width = im.height = 1;
    im.format = PNG_FORMAT_RGBA;
    static uint8_t png[1024];
    png_alloc_size_t png_n = sizeof png;
    CHECK(png_image_write_to_memory(&im, png, &png_n, 0, px, 0, NULL));
    static char json[32768], pngb64[2048];
    snprintf(pngb64, sizeof pngb64, "%s", b64(png, png_n));
    snprintf(json, sizeof json,
             "{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0}],"
             "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0,\"NORMAL\":1,\"TEXCOORD_0\":2%s},"
             "\"indices\":4,\"material\":0}]}],"
             "\"materials\":[{\"normalTexture\":{\"index\":0,\"scale\":0.5}%s}],"
             "\"textures\":[{\"source\":0}],\"images\":[{\"uri\":\"data:image/png;base64,%s\"}],"
             "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":4,\"type\":\"VEC3\",\"min\":[-1,-1,0],\"max\":[1,1,0]},"
             "{\"bufferView\":0,\"byteOffset\":48,\"componentType\":5126,\"count\":4,\"type\":\"VEC3\"},"
             "{\"bufferView\":0,\"byteOffset\":96,\"componentType\":5126,\"count\":4,\"type\":\"VEC2\"},"
             "{\"bufferView\":0,\"byteOffset\":128,\"componentType\":5126,\"count\":4,\"type\":\"%s\"},"
             "{\"bufferView\":1,\"componentType\":5123,\"count\":6,\"type\":\"SCALAR\"}],"
             "\"bufferViews\":[{\"buffer\":0,\"byteLength\":192},{\"buffer\":0,\"byteOffset\":192,\"byteLength\":12}],"
             "\"buffers\":[{\"byteLength\":204,\"uri\":\"data:application/octet-stream;base64,%s\"}]}",
             with_tangent ? ",\"TANGENT\":3" : "", mat_extra, pngb64, tan_type, b64(bin, 204));
    static char path[512];
    snprintf(path, sizeof path, "%s/%s.gltf", dir, name);
    FILE *f = fopen(path, "w");
    fputs(json, f);
    fclose(f);
    return path;
}

static elm_status load(const char *path, unsigned skip, elm_scene **s, elm_error *err)
{
    elm_gltf_desc d;
    memset(&d, 0, sizeof d);
    d.path = path;
    d.skip_textures = skip;
    *s = NULL;
    return elm_gltf_load(&d, s, err);
}

static void expect_error(const char *path, elm_status want, const char *sub)
{
    elm_scene *s;
    elm_error err = { 0 };
    elm_status st = load(path, 0, &s, &err);
    CHECK_MSG(st == want && !s && strstr(err.message, sub), "%s: status %d, message \"%s\" (wanted \"%s\")", path, st, err.message, sub);
    elm_scene_destroy(s);
}

static void test_files(void)
{
    elm_error err = { 0 };
    elm_scene *s;
    /* TANGENT read: xyz normalized (2, 0, 0) -> (1, 0, 0), w kept */
    const char *p = write_quad("tan", -1, NULL, ",\"occlusionTexture\":{\"index\":0,\"strength\":0.25},"
                               "\"pbrMetallicRoughness\":{\"metallicFactor\":0.3,\"roughnessFactor\":0.7,"
                               "\"metallicRoughnessTexture\":{\"index\":0,\"texCoord\":0,"
                               "\"extensions\":{\"KHR_texture_transform\":{\"scale\":[2,3]}}}}", "VEC4", 1);
    CHECK_MSG(load(p, 0, &s, &err) == ELM_OK, "%s", err.message);
    if (s) {
        const elm_material *m = &s->materials[0];
        const elm_primitive *pr = &s->meshes[0].primitives[0];
        CHECK(m->normal_texture.texture >= 0 && m->occlusion_texture.texture >= 0 &&
              m->metallic_roughness_texture.texture >= 0);
        CHECK_NEAR(m->normal_scale, 0.5, 0);
        CHECK_NEAR(m->occlusion_strength, 0.25, 0);
        CHECK_NEAR(m->metallic, 0.3, 1e-7);
        CHECK_NEAR(m->roughness, 0.7, 1e-7);
        CHECK_NEAR(m->metallic_roughness_texture.transform[0], 2, 0);
        CHECK_NEAR(m->metallic_roughness_texture.transform[3], 3, 0);
        CHECK(pr->tangents && pr->tangents[0] == 1 && pr->tangents[1] == 0 && pr->tangents[3] == -1);
        CHECK(elm_scene_validate(s, NULL) == ELM_OK);
        elm_scene_destroy(s);
    }
    /* skipped: no textures, no tangents */
    CHECK(load(p, ELM_GLTF_SKIP_PBR, &s, &err) == ELM_OK);
    if (s) {
        const elm_material *m = &s->materials[0];
        CHECK(m->normal_texture.texture == -1 && m->occlusion_texture.texture == -1 &&
              m->metallic_roughness_texture.texture == -1 && s->texture_count == 0 && s->image_count == 0);
        CHECK(s->meshes[0].primitives[0].tangents == NULL);
        CHECK_NEAR(m->metallic, 0.3, 1e-7);     /* the factors are kept */
        elm_scene_destroy(s);
    }
    /* no TANGENT: generated; uv v runs down the image (glTF), u along +x */
    p = write_quad("gen", 1, NULL, "", "VEC4", 0);
    CHECK(load(p, 0, &s, &err) == ELM_OK);
    if (s) {
        const elm_primitive *pr = &s->meshes[0].primitives[0];
        CHECK(pr->tangents != NULL);
        for (int i = 0; pr->tangents && i < 4; i++)
            CHECK(fabs(pr->tangents[4 * i] - 1) < 1e-6 && pr->tangents[4 * i + 3] == 1);
        elm_scene_destroy(s);
    }
    /* the defaults: metallic = roughness = 1, strength 1, scale 1 */
    p = write_quad("dflt", 1, NULL, ",\"pbrMetallicRoughness\":{}", "VEC4", 1);
    CHECK(load(p, 0, &s, &err) == ELM_OK);
    if (s) {
        CHECK(s->materials[0].metallic == 1 && s->materials[0].roughness == 1 && s->materials[0].occlusion_strength == 1);
        elm_scene_destroy(s);
    }
    /* bad input */
    expect_error(write_quad("w", 0.5f, NULL, "", "VEC4", 1), ELM_ERR_INVALID_SCENE,
                 "meshes[0].primitives[0]: TANGENT (accessors[3]) element 0 has w = 0.5 (glTF requires 1 or -1)");
    const float zero[4] = { 0, 0, 0, 1 };
    expect_error(write_quad("zero", 1, zero, "", "VEC4", 1), ELM_ERR_INVALID_SCENE,
                 "TANGENT (accessors[3]) element 0 has a zero xyz");
    expect_error(write_quad("vec3", 1, NULL, "", "VEC3", 1), ELM_ERR_INVALID_SCENE,
                 "meshes[0].primitives[0]: TANGENT uses accessors[3] of type VEC3 (expected VEC4)");
    const float nan4[4] = { NAN, 0, 0, 1 };
    expect_error(write_quad("nan", 1, nan4, "", "VEC4", 1), ELM_ERR_INVALID_SCENE, "TANGENT of meshes[0].primitives[0]");
    expect_error(write_quad("metal", 1, NULL, ",\"pbrMetallicRoughness\":{\"metallicFactor\":1.5}", "VEC4", 1),
                 ELM_ERR_INVALID_SCENE, "materials[0].pbrMetallicRoughness: metallicFactor = 1.5 is out of range [0, 1]");
    expect_error(write_quad("rough", 1, NULL, ",\"pbrMetallicRoughness\":{\"roughnessFactor\":-0.1}", "VEC4", 1),
                 ELM_ERR_INVALID_SCENE, "materials[0].pbrMetallicRoughness: roughnessFactor = -0.10000000000000001 is out of range");
    expect_error(write_quad("occl", 1, NULL, ",\"occlusionTexture\":{\"index\":0,\"strength\":2}", "VEC4", 1),
                 ELM_ERR_INVALID_SCENE, "materials[0].occlusionTexture: strength = 2 is out of range [0, 1]");
    expect_error(write_quad("mrt", 1, NULL, ",\"pbrMetallicRoughness\":{\"metallicRoughnessTexture\":{\"index\":7}}", "VEC4", 1),
                 ELM_ERR_INVALID_SCENE, "materials[0].pbrMetallicRoughness.metallicRoughnessTexture: index");
}

/* Third-party scenes: the tangents of every primitive with a normal
 * texture; file tangents compared with the generator's. */
static void test_scenes(const char *sd)
{
    static const struct { const char *path; int from_file; } files[] = {
        { "Box_With_Spaces/glTF/Box With Spaces.gltf", 0 },
        { "ToyCar/glTF/ToyCar.gltf", 0 },
        /* its file's w is the opposite of MikkTSpace's everywhere: its image
         * lies mirrored on the plane's front, and the exporter did not flip
         * the sign (the sample viewer's derivative path ignores mirroring
         * too); the other two files agree with the generator */
        { "TwoSidedPlane/glTF/TwoSidedPlane.gltf", 2 },
        { "LightsPunctualLamp/glTF/LightsPunctualLamp.gltf", 1 },
        { "AlphaBlendModeTest/glTF-Binary/AlphaBlendModeTest.glb", 1 },
    };
    for (size_t f = 0; f < sizeof files / sizeof files[0]; f++) {
        char path[4096];
        elm_error err = { 0 };
        snprintf(path, sizeof path, "%s/%s", sd, files[f].path);
        elm_scene *s;
        CHECK_MSG(load(path, 0, &s, &err) == ELM_OK, "%s", err.message);
        if (!s)
            continue;
        uint64_t verts = 0, agree = 0, same_w = 0;
        double worst_len = 0, worst_orth = 0;
        int prims = 0;
        for (uint32_t m = 0; m < s->mesh_count; m++)
            for (uint32_t q = 0; q < s->meshes[m].primitive_count; q++) {
                elm_primitive *pr = &s->meshes[m].primitives[q];
                const elm_material *mat = pr->material >= 0 ? &s->materials[pr->material] : elm_material_default();
                CHECK_MSG((mat->normal_texture.texture >= 0) == (pr->tangents != NULL),
                          "%s: meshes[%u].primitives[%u]: tangents %s, normal texture %d", files[f].path, m, q,
                          pr->tangents ? "present" : "absent", mat->normal_texture.texture);
                if (!pr->tangents)
                    continue;
                prims++;
                float *file = NULL;
                if (files[f].from_file) {
                    file = pr->tangents;
                    pr->tangents = NULL;
                    CHECK(elm_tangents_generate(pr, mat->normal_texture.texcoord, NULL) == ELM_OK);
                }
                for (uint32_t v = 0; v < pr->vertex_count; v++) {
                    const float *t = pr->tangents + 4 * v;
                    double n[3] = { pr->normals[3 * v], pr->normals[3 * v + 1], pr->normals[3 * v + 2] };
                    double len = sqrt((double)t[0] * t[0] + (double)t[1] * t[1] + (double)t[2] * t[2]);
                    worst_len = fmax(worst_len, fabs(len - 1));
                    worst_orth = fmax(worst_orth, fabs(dot3f(t, n)));
                    if (file) {
                        const float *u = file + 4 * v;
                        double tt[3] = { t[0], t[1], t[2] };
                        agree += dot3f(u, tt) > 0.99;
                        same_w += u[3] == t[3];
                    }
                    verts++;
                }
                free(file);
            }
        CHECK_MSG(prims > 0, "%s: no primitive with a normal texture", files[f].path);
        CHECK_MSG(worst_len < 1e-5 && worst_orth < 1e-5, "%s: tangents off unit by %g, off orthogonal by %g",
                  files[f].path, worst_len, worst_orth);
        if (files[f].from_file) {
            double pa = 100.0 * agree / (double)(verts ? verts : 1), pw = 100.0 * same_w / (double)(verts ? verts : 1);
            printf("%s: %d primitives, %llu vertices: generated tangents within 8 degrees of the file's at %.2f%%, same w at %.2f%%\n",
                   files[f].path, prims, (unsigned long long)verts, pa, pw);
            CHECK_MSG(pa > 95 && (files[f].from_file == 2 ? pw == 0 : pw > 99),
                      "%s: generator agrees with the file's tangents at %.2f%% (w %.2f%%)", files[f].path, pa, pw);
        } else {
            printf("%s: %d primitives, %llu vertices with generated tangents\n", files[f].path, prims,
                   (unsigned long long)verts);
        }
        elm_scene_destroy(s);
    }
}

int main(void)
{
    test_quads();
    test_weld();
    test_sphere();
    snprintf(dir, sizeof dir, "/tmp/elm-tangent-XXXXXX");
    if (mkdtemp(dir)) {
        test_files();
        char cmd[300];
        snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
        if (system(cmd) != 0)
            fprintf(stderr, "could not remove %s\n", dir);
    }
    const char *sd = check_scenes_dir();
    if (sd)
        test_scenes(sd);
    return check_summary("test_tangent");
}
