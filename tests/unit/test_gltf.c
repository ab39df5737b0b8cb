/* test_gltf.c - the glTF loader through the formats API: the third-party
 * scenes of ../shared/scenes (good and deliberately broken ones), and
 * hostile files generated here, at test time, into a mkdtemp folder. */
#ifndef _GNU_SOURCE
#define _GNU_SOURCE
#endif
#include <errno.h>
#include <ftw.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "../../formats/formats.h"
#include "../../formats/oiio.h"
#include "check.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* ------------------------------------------------------------ helpers */

static char notes[16384];
static int note_count[4];

static void log_fn(void *user, int level, const char *msg)
{
    (void)user;
    if (level >= 0 && level < 4)
        note_count[level]++;
    size_t n = strlen(notes);
    if (n + strlen(msg) + 2 < sizeof notes) {
        strcat(notes, msg);
        strcat(notes, "\n");
    }
}

static void reset_notes(void)
{
    notes[0] = 0;
    memset(note_count, 0, sizeof note_count);
}

static elm_status load_ex(const char *path, int scene_index, const elm_limits *lim, elm_scene **out,
                          elm_error *err)
{
    elm_gltf_desc d;
    memset(&d, 0, sizeof d);
    d.path = path;
    d.scene_index = scene_index;
    d.set_scene_index = scene_index >= 0;
    if (lim)
        d.limits = *lim;
    d.log.fn = log_fn;
    reset_notes();
    return elm_gltf_load(&d, out, err);
}

static elm_scene *load_ok(const char *path, int scene_index)
{
    elm_scene *s = NULL;
    elm_error err = { 0 };
    elm_status st = load_ex(path, scene_index, NULL, &s, &err);
    CHECK_MSG(st == ELM_OK && s, "%s: status %d: %s", path, st, err.message);
    return st == ELM_OK ? s : NULL;
}

/* The load fails with status st and a message holding every substring
 * (NULL-terminated list) and starting with the path. */
static void expect_fail_v(const char *path, const elm_limits *lim, elm_status st, const char *const *subs)
{
    elm_scene *s = (elm_scene *)1;
    elm_error err = { 0 };
    elm_status got = load_ex(path, -1, lim, &s, &err);
    CHECK_MSG(got == st, "%s: expected status %d (%s), got %d (%s): %s", path, st, elm_status_string(st), got,
              elm_status_string(got), err.message);
    CHECK_MSG(s == NULL, "%s: out_scene not NULL on failure", path);
    if (got == ELM_OK && s && s != (elm_scene *)1)
        elm_scene_destroy(s);
    CHECK_MSG(strncmp(err.message, path, strlen(path)) == 0, "%s: message does not start with the path: %s", path, err.message);
    for (int i = 0; subs[i]; i++)
        CHECK_MSG(strstr(err.message, subs[i]) != NULL, "%s: message lacks \"%s\": %s", path, subs[i], err.message);
}

#define EXPECT_FAIL(path, st, ...) do { const char *const subs_[] = { __VA_ARGS__, NULL }; \
    expect_fail_v((path), NULL, (st), subs_); } while (0)
#define EXPECT_FAIL_LIM(path, lim, st, ...) do { const char *const subs_[] = { __VA_ARGS__, NULL }; \
    expect_fail_v((path), (lim), (st), subs_); } while (0)

static double det3(const double *m)
{
    return m[0] * (m[5] * m[10] - m[9] * m[6]) - m[4] * (m[1] * m[10] - m[9] * m[2]) +
           m[8] * (m[1] * m[6] - m[5] * m[2]);
}

static int has_position(const elm_scene *s, float x, float y, float z)
{
    for (uint32_t m = 0; m < s->mesh_count; m++)
        for (uint32_t p = 0; p < s->meshes[m].primitive_count; p++) {
            const elm_primitive *pr = &s->meshes[m].primitives[p];
            for (uint32_t v = 0; v < pr->vertex_count; v++)
                if (fabsf(pr->positions[3 * v] - x) < 1e-6f && fabsf(pr->positions[3 * v + 1] - y) < 1e-6f &&
                    fabsf(pr->positions[3 * v + 2] - z) < 1e-6f)
                    return 1;
        }
    return 0;
}

static const elm_material *material_named(const elm_scene *s, const char *name)
{
    for (uint32_t i = 0; i < s->material_count; i++)
        if (strcmp(s->materials[i].name, name) == 0)
            return &s->materials[i];
    return NULL;
}

static const elm_light *light_named(const elm_scene *s, const char *name)
{
    for (uint32_t i = 0; i < s->light_count; i++)
        if (strcmp(s->lights[i].name, name) == 0)
            return &s->lights[i];
    return NULL;
}

static int all_normals_unit(const elm_scene *s)
{
    for (uint32_t m = 0; m < s->mesh_count; m++)
        for (uint32_t p = 0; p < s->meshes[m].primitive_count; p++) {
            const elm_primitive *pr = &s->meshes[m].primitives[p];
            for (uint32_t v = 0; v < pr->vertex_count; v++) {
                const float *n = pr->normals + 3 * v;
                if (fabs(sqrt((double)n[0] * n[0] + (double)n[1] * n[1] + (double)n[2] * n[2]) - 1.0) > 1e-5)
                    return 0;
            }
        }
    return 1;
}

static void on_alarm(int sig)
{
    (void)sig;
    static const char msg[] = "test_gltf: FAIL: timed out (a load blocked or looped)\n";
    ssize_t r = write(2, msg, sizeof msg - 1);
    (void)r;
    _exit(2);
}

/* ------------------------------------------------------------ third-party scenes */

static const struct { const char *path; uint64_t tris; } good_files[] = {
    { "AlphaBlendModeTest/glTF-Binary/AlphaBlendModeTest.glb", 61 },
    { "Box/glTF-Binary/Box.glb", 12 },
    { "Box/glTF-Embedded/Box.gltf", 12 },
    { "Box/glTF/Box.gltf", 12 },
    { "BoxTextured/glTF-Binary/BoxTextured.glb", 12 },
    { "BoxTextured/glTF/BoxTextured.gltf", 12 },
    { "Box_With_Spaces/glTF/Box With Spaces.gltf", 12 },
    { "Duck/glTF-Binary/Duck.glb", 4212 },
    { "Duck/glTF-Quantized/Duck.gltf", 4212 },
    { "Duck/glTF-Draco/Duck.gltf", 4212 },
    { "Box/glTF-Draco/Box.gltf", 12 },
    { "assimp-testmodels/glTF2/draco/2CylinderEngine.gltf", 110336 },
    { "CesiumMilkTruck/glTF-Binary/CesiumMilkTruck.glb", 3624 },
    { "LightsPunctualLamp/glTF/LightsPunctualLamp.gltf", 6000 },
    { "Cameras/glTF/Cameras.gltf", 2 },
    { "TextureCoordinateTest/glTF-Binary/TextureCoordinateTest.glb", 10 },
    { "TextureCoordinateTest/glTF/TextureCoordinateTest.gltf", 10 },
    { "MultiUVTest/glTF-Binary/MultiUVTest.glb", 12 },
    { "NegativeScaleTest/glTF-Binary/NegativeScaleTest.glb", 7724 },
    { "SimpleSparseAccessor/glTF/SimpleSparseAccessor.gltf", 12 },
    { "TriangleWithoutIndices/glTF/TriangleWithoutIndices.gltf", 1 },
    { "TextureTransformTest/glTF/TextureTransformTest.gltf", 24 },
    { "OrientationTest/glTF-Binary/OrientationTest.glb", 524 },
    { "MultipleScenes/glTF/MultipleScenes.gltf", 2 },
    { "SimpleInstancing/glTF-Binary/SimpleInstancing.glb", 1500 },
    { "MeshPrimitiveModes/glTF/MeshPrimitiveModes.gltf", 16 },
    { "VertexColorTest/glTF-Binary/VertexColorTest.glb", 36 },
    { "TwoSidedPlane/glTF/TwoSidedPlane.gltf", 2 },
    { "ToyCar/glTF/ToyCar.gltf", 108936 },
    { "MetalRoughSpheresNoTextures/glTF-Binary/MetalRoughSpheresNoTextures.glb", 1040409 },
    /* assimp-testmodels that are valid (or harmlessly off-spec) */
    { "assimp-testmodels/glTF2/BoxBadNormals-glTF-Binary/BoxBadNormals.glb", 12 },
    { "assimp-testmodels/glTF2/BoxTexcoords-glTF/boxTexcoords.gltf", 12 },
    { "assimp-testmodels/glTF2/TestNoRootNode/SceneWithoutNodes.gltf", 0 },
    { "assimp-testmodels/glTF2/cameras/Cameras.gltf", 2 },
    { "assimp-testmodels/glTF2/issue_3269/texcoord_crash.gltf", 10 },
    { "assimp-testmodels/glTF2/simple_skin/simple_skin.gltf", 8 },
    { "assimp-testmodels/glTF2/textureTransform/TextureTransformTest.gltf", 24 },
    /* a wrong type where elm does not look: the scene name */
    { "assimp-testmodels/glTF2/wrongTypes/badString.gltf", 12 },
};

static const struct { const char *path; elm_status st; const char *sub1, *sub2; } bad_files[] = {
    /* normalTexture without an index (and a string scale): elm reads normal textures */
    { "assimp-testmodels/glTF2/wrongTypes/badNumber.gltf", ELM_ERR_INVALID_SCENE, "materials[0].normalTexture", "index is required" },
    { "UnlitTest/glTF-Binary/UnlitTest.glb", ELM_ERR_UNSUPPORTED, "extensionsRequired", "KHR_materials_unlit" },
    { "assimp-testmodels/glTF2/BoxWithInfinites-glTF-Binary/BoxWithInfinites.glb", ELM_ERR_INVALID_SCENE, "accessors[", "non-finite" },
    { "assimp-testmodels/glTF2/IncorrectVertexArrays/Cube.gltf", ELM_ERR_INVALID_SCENE, "bufferViews[2]", "exceeds buffers[0]" },
    { "assimp-testmodels/glTF2/IndexOutOfRange/AllIndicesOutOfRange.gltf", ELM_ERR_INVALID_SCENE, "accessors[0]: index 65535", ">= vertex count 24" },
    { "assimp-testmodels/glTF2/IndexOutOfRange/IndexOutOfRange.gltf", ELM_ERR_INVALID_SCENE, "accessors[0]: index 255", ">= vertex count 24" },
    { "assimp-testmodels/glTF2/MissingBin/BoxTextured.gltf", ELM_ERR_IO, "buffers[0]", "BoxTextured0.bin" },
    { "assimp-testmodels/glTF2/RecursiveNodes/RecursiveNodes.gltf", ELM_ERR_INVALID_SCENE, "nodes[", "cycle" },
    { "assimp-testmodels/glTF2/SchemaFailures/sceneWrongType.gltf", ELM_ERR_INVALID_SCENE, "scene", "non-negative integer" },
    { "assimp-testmodels/glTF2/TestNoRootNode/NoScene.gltf", ELM_ERR_INVALID_SCENE, "scene", "no scene" },
    { "assimp-testmodels/glTF2/wrongTypes/badArray.gltf", ELM_ERR_INVALID_SCENE, "meshes[0]", "primitives must be an array" },
    { "assimp-testmodels/glTF2/wrongTypes/badExtension.gltf", ELM_ERR_INVALID_SCENE, "baseColorTexture", "KHR_texture_transform must be an object" },
    { "assimp-testmodels/glTF2/wrongTypes/badObject.gltf", ELM_ERR_INVALID_SCENE, "materials[0]", "pbrMetallicRoughness must be an object" },
    { "assimp-testmodels/glTF2/wrongTypes/badUint.gltf", ELM_ERR_INVALID_SCENE, "baseColorTexture", "index must be a non-negative integer (got -1)" },
};

static const uint64_t primitive_mode_tris[16] = { 0, 0, 0, 0, 2, 2, 2, 0, 0, 0, 0, 2, 2, 2, 2, 2 };

static const char *scenes_dir;
static int listed_files, walked_files, walk_crashes;

static int listed(const char *rel)
{
    for (size_t i = 0; i < sizeof good_files / sizeof good_files[0]; i++)
        if (strcmp(rel, good_files[i].path) == 0)
            return 1;
    for (size_t i = 0; i < sizeof bad_files / sizeof bad_files[0]; i++)
        if (strcmp(rel, bad_files[i].path) == 0)
            return 1;
    if (strstr(rel, "Mesh_PrimitiveMode/Mesh_PrimitiveMode_"))
        return 1;
    return 0;
}

/* Every .gltf/.glb under the scenes folder loads or fails with a message,
 * and is covered by one of the lists above. */
static int walk_one(const char *path, const struct stat *st, int flag, struct FTW *ftw)
{
    (void)st;
    (void)ftw;
    if (flag != FTW_F)
        return 0;
    size_t n = strlen(path);
    if (!(n > 5 && strcmp(path + n - 5, ".gltf") == 0) && !(n > 4 && strcmp(path + n - 4, ".glb") == 0))
        return 0;
    walked_files++;
    const char *rel = path + strlen(scenes_dir) + 1;
    CHECK_MSG(listed(rel), "%s is not covered by test_gltf's lists", rel);
    elm_scene *s = NULL;
    elm_error err = { 0 };
    elm_status got = load_ex(path, -1, NULL, &s, &err);
    if (got == ELM_OK) {
        CHECK(s != NULL);
        elm_error msg = { 0 };
        CHECK_MSG(elm_scene_validate(s, &msg) == ELM_OK, "%s: %s", rel, msg.message);
        CHECK(strlen(s->digest) == 16);
        elm_scene_destroy(s);
    } else {
        CHECK_MSG(s == NULL && err.message[0], "%s: failure %d without a message", rel, got);
        if (got <= ELM_OK || got >= ELM_STATUS_COUNT)
            walk_crashes++;
    }
    return 0;
}

static void test_scenes(const char *dir)
{
    char path[4096];
    for (size_t i = 0; i < sizeof good_files / sizeof good_files[0]; i++) {
        snprintf(path, sizeof path, "%s/%s", dir, good_files[i].path);
        elm_scene *s = load_ok(path, -1);
        if (!s)
            continue;
        listed_files++;
        CHECK_MSG(elm_scene_triangle_count(s) == good_files[i].tris, "%s: %llu triangles, expected %llu",
                  good_files[i].path, (unsigned long long)elm_scene_triangle_count(s),
                  (unsigned long long)good_files[i].tris);
        elm_error msg = { 0 };
        CHECK_MSG(elm_scene_validate(s, &msg) == ELM_OK, "%s: %s", good_files[i].path, msg.message);
        CHECK_MSG(all_normals_unit(s), "%s: a normal is not unit length", good_files[i].path);
        elm_scene_destroy(s);
    }
    for (size_t i = 0; i < sizeof bad_files / sizeof bad_files[0]; i++) {
        snprintf(path, sizeof path, "%s/%s", dir, bad_files[i].path);
        EXPECT_FAIL(path, bad_files[i].st, bad_files[i].sub1, bad_files[i].sub2);
    }
    for (int i = 0; i < 16; i++) {
        snprintf(path, sizeof path, "%s/assimp-testmodels/glTF2/glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_%02d.gltf", dir, i);
        elm_scene *s = load_ok(path, -1);
        if (!s)
            continue;
        CHECK_MSG(elm_scene_triangle_count(s) == primitive_mode_tris[i], "Mesh_PrimitiveMode_%02d: %llu triangles", i,
                  (unsigned long long)elm_scene_triangle_count(s));
        if (primitive_mode_tris[i] == 0)
            CHECK_MSG(note_count[2] >= 1 && strstr(notes, "skipped"), "Mesh_PrimitiveMode_%02d: no note for the skipped mode", i);
        elm_scene_destroy(s);
    }

    /* MultipleScenes: `scene` is 1 (2 triangles); scene 0 has 1. */
    snprintf(path, sizeof path, "%s/MultipleScenes/glTF/MultipleScenes.gltf", dir);
    elm_scene *s1 = load_ok(path, -1), *s0 = load_ok(path, 0), *s1b = load_ok(path, 1);
    if (s1 && s0 && s1b) {
        CHECK(elm_scene_triangle_count(s1) == 2);
        CHECK(elm_scene_triangle_count(s0) == 1);
        CHECK(elm_scene_triangle_count(s1b) == 2);
        CHECK(strcmp(s1->digest, s1b->digest) == 0);
        CHECK(strcmp(s1->digest, s0->digest) != 0);
    }
    elm_scene_destroy(s0);
    elm_scene_destroy(s1);
    elm_scene_destroy(s1b);
    {
        elm_scene *s = (elm_scene *)1;
        elm_error err = { 0 };
        CHECK(load_ex(path, 2, NULL, &s, &err) == ELM_ERR_NOT_FOUND && s == NULL);
        CHECK(strstr(err.message, "scenes[2]") != NULL);
    }

    /* SimpleInstancing: 125 instances of one 12-triangle mesh. */
    snprintf(path, sizeof path, "%s/SimpleInstancing/glTF-Binary/SimpleInstancing.glb", dir);
    elm_scene *s = load_ok(path, -1);
    if (s) {
        CHECK(elm_scene_triangle_count(s) == 1500);
        CHECK(s->instance_count == 125 && s->mesh_count == 1);
        int distinct = 0;
        for (uint32_t i = 1; i < s->instance_count; i++)
            if (memcmp(s->instances[i].world, s->instances[0].world, sizeof s->instances[0].world) != 0)
                distinct++;
        CHECK(distinct == 124);
        elm_scene_destroy(s);
    }

    /* MeshPrimitiveModes: 16 triangles, the four point/line modes noted. */
    snprintf(path, sizeof path, "%s/MeshPrimitiveModes/glTF/MeshPrimitiveModes.gltf", dir);
    s = load_ok(path, -1);
    if (s) {
        CHECK(elm_scene_triangle_count(s) == 16);
        CHECK(strstr(notes, "POINTS skipped") && strstr(notes, "LINES skipped") &&
              strstr(notes, "LINE_LOOP skipped") && strstr(notes, "LINE_STRIP skipped"));
        elm_scene_destroy(s);
    }

    /* NegativeScaleTest: mirrored instances keep their negative determinant. */
    snprintf(path, sizeof path, "%s/NegativeScaleTest/glTF-Binary/NegativeScaleTest.glb", dir);
    s = load_ok(path, -1);
    if (s) {
        int neg = 0;
        for (uint32_t i = 0; i < s->instance_count; i++)
            if (det3(s->instances[i].world) < 0)
                neg++;
        CHECK_MSG(neg >= 4, "NegativeScaleTest: %d instances with a negative determinant", neg);
        elm_scene_destroy(s);
    }

    /* LightsPunctualLamp: five point lights (KHR_lights_punctual). */
    snprintf(path, sizeof path, "%s/LightsPunctualLamp/glTF/LightsPunctualLamp.gltf", dir);
    s = load_ok(path, -1);
    if (s) {
        CHECK(s->light_count == 5);
        static const struct { const char *name; float intensity; } want[] = {
            { "Point", 15 }, { "Point.002", 1.5f }, { "Point.003", 80 }, { "Point.001", 80 }, { "Point.004", 180 }
        };
        for (int i = 0; i < 5; i++) {
            const elm_light *l = light_named(s, want[i].name);
            CHECK_MSG(l != NULL, "no light %s", want[i].name);
            if (!l)
                continue;
            CHECK(l->type == ELM_LIGHT_POINT);
            CHECK_NEAR(l->intensity, want[i].intensity, 1e-6);
            CHECK(l->range == 0);
        }
        const elm_light *l = light_named(s, "Point.002");
        if (l) {
            CHECK(l->color[0] == 1 && l->color[1] == 1 && l->color[2] == 1);
            CHECK_NEAR(l->position[0], 0.1754562258720398, 1e-9);
            CHECK_NEAR(l->position[1], -0.7642198801040649, 1e-9);
            /* the node turns local -Z to world -Y */
            CHECK_NEAR(l->direction[1], -1.0, 1e-6);
        }
        l = light_named(s, "Point");
        if (l)
            CHECK_NEAR(l->color[1], 0.6318749785423279, 1e-6);
        elm_scene_destroy(s);
    }

    /* Cameras: one perspective, one orthographic. */
    snprintf(path, sizeof path, "%s/Cameras/glTF/Cameras.gltf", dir);
    s = load_ok(path, -1);
    if (s) {
        CHECK(s->camera_count == 2);
        if (s->camera_count == 2) {
            const elm_camera *p = &s->cameras[0], *o = &s->cameras[1];
            CHECK(!p->orthographic && o->orthographic);
            CHECK_NEAR(p->yfov, 0.7, 1e-12);
            CHECK_NEAR(p->aspect, 1.0, 1e-12);
            CHECK_NEAR(p->znear, 0.01, 1e-12);
            CHECK_NEAR(p->zfar, 100, 1e-12);
            CHECK_NEAR(o->xmag, 1.0, 1e-12);
            CHECK_NEAR(o->ymag, 1.0, 1e-12);
            CHECK_NEAR(p->world[12], 0.5, 1e-12);
            CHECK_NEAR(p->world[14], 3.0, 1e-12);
            CHECK(p->name && o->name && strcmp(p->name, o->name) != 0);
        }
        elm_scene_destroy(s);
    }

    /* SimpleSparseAccessor: vertices 8, 10, 12 displaced by the sparse values. */
    snprintf(path, sizeof path, "%s/SimpleSparseAccessor/glTF/SimpleSparseAccessor.gltf", dir);
    s = load_ok(path, -1);
    if (s) {
        CHECK(has_position(s, 1, 2, 0) && has_position(s, 3, 3, 0) && has_position(s, 5, 4, 0));
        CHECK(!has_position(s, 1, 1, 0) && !has_position(s, 3, 1, 0) && !has_position(s, 5, 1, 0));
        CHECK(has_position(s, 0, 1, 0) && has_position(s, 6, 0, 0));
        elm_scene_destroy(s);
    }

    /* VertexColorTest: COLOR_0 arrives as RGBA in [0, 1]. */
    snprintf(path, sizeof path, "%s/VertexColorTest/glTF-Binary/VertexColorTest.glb", dir);
    s = load_ok(path, -1);
    if (s) {
        int colored = 0, in_range = 1;
        for (uint32_t m = 0; m < s->mesh_count; m++)
            for (uint32_t p = 0; p < s->meshes[m].primitive_count; p++) {
                const elm_primitive *pr = &s->meshes[m].primitives[p];
                if (!pr->colors)
                    continue;
                colored++;
                for (uint32_t k = 0; k < 4 * pr->vertex_count; k++)
                    if (!(pr->colors[k] >= 0 && pr->colors[k] <= 1))
                        in_range = 0;
            }
        CHECK(colored >= 1 && in_range);
        elm_scene_destroy(s);
    }

    /* TextureTransformTest: offset, rotation, scale as T * R * S. */
    snprintf(path, sizeof path, "%s/TextureTransformTest/glTF/TextureTransformTest.gltf", dir);
    s = load_ok(path, -1);
    if (s) {
        const elm_material *m = material_named(s, "Offset U");
        CHECK(m && m->base_color_texture.texture >= 0);
        if (m) {
            CHECK_NEAR(m->base_color_texture.transform[4], 0.5, 1e-6);
            CHECK_NEAR(m->base_color_texture.transform[0], 1.0, 1e-6);
        }
        m = material_named(s, "Rotation");
        if (m) {
            double r = 0.39269908169872414;
            CHECK_NEAR(m->base_color_texture.transform[0], cos(r), 1e-6);
            CHECK_NEAR(m->base_color_texture.transform[1], -sin(r), 1e-6);
            CHECK_NEAR(m->base_color_texture.transform[2], sin(r), 1e-6);
            CHECK_NEAR(m->base_color_texture.transform[3], cos(r), 1e-6);
        }
        m = material_named(s, "All");
        CHECK(m != NULL);
        if (m) {
            CHECK_NEAR(m->base_color_texture.transform[0], cos(0.3) * 1.5, 1e-6);
            CHECK_NEAR(m->base_color_texture.transform[2], sin(0.3) * 1.5, 1e-6);
            CHECK_NEAR(m->base_color_texture.transform[4], -0.2, 1e-6);
            CHECK_NEAR(m->base_color_texture.transform[5], -0.1, 1e-6);
        }
        m = material_named(s, "Correct");
        if (m)
            CHECK(m->base_color_texture.transform[0] == 1 && m->base_color_texture.transform[4] == 0);
        CHECK(s->texture_count >= 1 && s->textures[0].wrap_s == ELM_WRAP_CLAMP &&
              s->textures[0].min_filter == ELM_FILTER_LINEAR);
        elm_scene_destroy(s);
    }

    /* Box With Spaces: percent-encoded URIs ("Box%20With%20Spaces.bin"). */
    snprintf(path, sizeof path, "%s/Box_With_Spaces/glTF/Box With Spaces.gltf", dir);
    s = load_ok(path, -1);
    if (s) {
        CHECK(s->image_count >= 1 && s->images[0].width > 0 && s->images[0].pixels);
        elm_scene_destroy(s);
    }

    /* BoxTextured: a decoded texture, the same digest twice. */
    snprintf(path, sizeof path, "%s/BoxTextured/glTF-Binary/BoxTextured.glb", dir);
    s = load_ok(path, -1);
    elm_scene *s2 = load_ok(path, -1);
    if (s && s2) {
        CHECK(s->image_count == 1 && s->images[0].width == 256 && s->images[0].height == 256);
        CHECK(strcmp(s->digest, s2->digest) == 0);
        for (int k = 0; k < 16; k++)
            CHECK((s->digest[k] >= '0' && s->digest[k] <= '9') || (s->digest[k] >= 'a' && s->digest[k] <= 'f'));
    }
    elm_scene_destroy(s);
    elm_scene_destroy(s2);

    /* BoxBadNormals: non-unit normals are normalized. */
    snprintf(path, sizeof path, "%s/assimp-testmodels/glTF2/BoxBadNormals-glTF-Binary/BoxBadNormals.glb", dir);
    s = load_ok(path, -1);
    if (s) {
        CHECK(all_normals_unit(s));
        elm_scene_destroy(s);
    }

    nftw(dir, walk_one, 16, FTW_PHYS);
    CHECK(walked_files >= 60);
    CHECK(walk_crashes == 0);
}

/* ------------------------------------------------------------ generated files */

static char tmpdir[256];
static char *pool[4096];
static int pool_n;

__attribute__((format(printf, 1, 2)))
static char *S(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    char *p = NULL;
    if (vasprintf(&p, fmt, ap) < 0)
        p = NULL;
    va_end(ap);
    if (p && pool_n < 4096)
        pool[pool_n++] = p;
    return p ? p : (char *)"";
}

static void pool_free(void)
{
    while (pool_n)
        free(pool[--pool_n]);
}

static void write_bytes(const char *name, const void *data, size_t len)
{
    char path[512];
    snprintf(path, sizeof path, "%s/%s", tmpdir, name);
    FILE *f = fopen(path, "wb");
    CHECK_MSG(f != NULL, "cannot write %s", path);
    if (!f)
        return;
    CHECK(fwrite(data, 1, len, f) == len);
    fclose(f);
}

static const char *P(const char *name)
{
    return S("%s/%s", tmpdir, name);
}

static const char *write_text(const char *name, const char *text)
{
    write_bytes(name, text, strlen(text));
    return P(name);
}

/* The standard buffer "tri.bin" (60 bytes): 3 positions, 3 u16 indices,
 * a sparse index (u16) and a sparse value (vec3). */
static void make_bin(uint8_t *b, float nan_at, uint16_t sparse_index)
{
    float pos[9] = { 0, 0, 0, 1, 0, 0, 0, 1, 0 };
    if (nan_at >= 0)
        pos[(int)nan_at] = NAN;
    uint16_t idx[4] = { 0, 1, 2, 0 };
    float val[3] = { 5, 6, 7 };
    memset(b, 0, 60);
    memcpy(b, pos, 36);
    memcpy(b + 36, idx, 8);
    memcpy(b + 44, &sparse_index, 2);
    memcpy(b + 48, val, 12);
}

#define ASSET "\"asset\":{\"version\":\"2.0\"}"
#define D_SCENE "\"scene\":0,\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0}]"
#define D_MESH "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0},\"indices\":1}]}]"
#define D_ACC "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\"}," \
              "{\"bufferView\":1,\"componentType\":5123,\"count\":3,\"type\":\"SCALAR\"}]"
#define D_VIEWS "\"bufferViews\":[{\"buffer\":0,\"byteLength\":36},{\"buffer\":0,\"byteOffset\":36,\"byteLength\":6}," \
                "{\"buffer\":0,\"byteOffset\":44,\"byteLength\":2},{\"buffer\":0,\"byteOffset\":48,\"byteLength\":12}]"

static const char *buf_uri(const char *uri)
{
    return S("\"buffers\":[{\"byteLength\":60,\"uri\":\"%s\"}]", uri);
}

/* A glTF document from its parts (NULL: the default part). */
static const char *doc(const char *scene, const char *mesh, const char *acc, const char *views,
                       const char *buffers, const char *extra)
{
    return S("{" ASSET ",%s,%s,%s,%s,%s%s%s}", scene ? scene : D_SCENE, mesh ? mesh : D_MESH,
             acc ? acc : D_ACC, views ? views : D_VIEWS, buffers ? buffers : buf_uri("tri.bin"),
             extra ? "," : "", extra ? extra : "");
}

/* CRC-32 (PNG, zlib polynomial), written here. */
static uint32_t crc32_update(uint32_t crc, const uint8_t *p, size_t n)
{
    static uint32_t table[256];
    static int ready;
    if (!ready) {
        for (uint32_t i = 0; i < 256; i++) {
            uint32_t c = i;
            for (int k = 0; k < 8; k++)
                c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
            table[i] = c;
        }
        ready = 1;
    }
    crc = ~crc;
    for (size_t i = 0; i < n; i++)
        crc = table[(crc ^ p[i]) & 0xff] ^ (crc >> 8);
    return ~crc;
}

static void be32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v >> 24); p[1] = (uint8_t)(v >> 16); p[2] = (uint8_t)(v >> 8); p[3] = (uint8_t)v;
}

static size_t png_chunk(uint8_t *out, const char *type, const uint8_t *data, uint32_t len)
{
    be32(out, len);
    memcpy(out + 4, type, 4);
    if (len)
        memcpy(out + 8, data, len);
    be32(out + 8 + len, crc32_update(0, out + 4, 4 + (size_t)len));
    return 12 + (size_t)len;
}

/* A PNG whose IDAT holds raw (already filtered) scanlines in one stored
 * deflate block. Returns the size; out must hold raw_len + 128 bytes. */
static size_t make_png(uint8_t *out, uint32_t w, uint32_t h, int depth, int color, const uint8_t *raw, uint16_t raw_len)
{
    static const uint8_t sig[8] = { 0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n' };
    size_t o = 0;
    memcpy(out, sig, 8);
    o = 8;
    uint8_t ihdr[13];
    be32(ihdr, w);
    be32(ihdr + 4, h);
    ihdr[8] = (uint8_t)depth; ihdr[9] = (uint8_t)color; ihdr[10] = 0; ihdr[11] = 0; ihdr[12] = 0;
    o += png_chunk(out + o, "IHDR", ihdr, 13);
    uint8_t z[70000];
    size_t zn = 0;
    z[zn++] = 0x78; z[zn++] = 0x01;
    z[zn++] = 0x01;                       /* final, stored */
    z[zn++] = (uint8_t)raw_len; z[zn++] = (uint8_t)(raw_len >> 8);
    z[zn++] = (uint8_t)~raw_len; z[zn++] = (uint8_t)(~raw_len >> 8);
    memcpy(z + zn, raw, raw_len);
    zn += raw_len;
    uint32_t a = 1, b = 0;
    for (size_t i = 0; i < raw_len; i++) {
        a = (a + raw[i]) % 65521;
        b = (b + a) % 65521;
    }
    be32(z + zn, (b << 16) | a);
    zn += 4;
    o += png_chunk(out + o, "IDAT", z, (uint32_t)zn);
    o += png_chunk(out + o, "IEND", NULL, 0);
    return o;
}

/* A 2x2 RGBA8 PNG: red, green / blue, half-transparent (200, 100, 50, 128). */
static size_t png_2x2(uint8_t *out)
{
    static const uint8_t raw[18] = { 0, 255, 0, 0, 255, 0, 255, 0, 255,
                                     0, 0, 0, 255, 255, 200, 100, 50, 128 };
    return make_png(out, 2, 2, 8, 6, raw, sizeof raw);
}

static void le32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); p[2] = (uint8_t)(v >> 16); p[3] = (uint8_t)(v >> 24);
}

/* A GLB of json and bin (bin may be NULL). out must hold enough. */
static size_t make_glb(uint8_t *out, const char *json, const uint8_t *bin, size_t bin_len)
{
    size_t jl = strlen(json), jp = (jl + 3) / 4 * 4, bp = (bin_len + 3) / 4 * 4;
    size_t total = 12 + 8 + jp + (bin ? 8 + bp : 0);
    memcpy(out, "glTF", 4);
    le32(out + 4, 2);
    le32(out + 8, (uint32_t)total);
    le32(out + 12, (uint32_t)jp);
    le32(out + 16, 0x4E4F534A);
    memcpy(out + 20, json, jl);
    memset(out + 20 + jl, ' ', jp - jl);
    if (bin) {
        uint8_t *c = out + 20 + jp;
        le32(c, (uint32_t)bp);
        le32(c + 4, 0x004E4942);
        memcpy(c + 8, bin, bin_len);
        memset(c + 8 + bin_len, 0, bp - bin_len);
    }
    return total;
}

static void test_uris(void)
{
    uint8_t bin[60];
    make_bin(bin, -1, 1);
    write_bytes("tri.bin", bin, 60);
    char outside[300];
    snprintf(outside, sizeof outside, "%s_outside", tmpdir);
    mkdir(outside, 0755);
    FILE *f = fopen(S("%s/tri.bin", outside), "wb");
    if (f) {
        fwrite(bin, 1, 60, f);
        fclose(f);
    }

    /* the reference file loads */
    elm_scene *s = load_ok(write_text("ok.gltf", doc(NULL, NULL, NULL, NULL, NULL, NULL)), -1);
    if (s) {
        CHECK(elm_scene_triangle_count(s) == 1);
        CHECK(s->meshes[0].primitives[0].vertex_count == 3);     /* flat normals: de-indexed */
        CHECK(s->meshes[0].primitives[0].normals[2] == 1.0f);
        CHECK(s->instances[0].node_name && strcmp(s->instances[0].node_name, "nodes[0]") == 0);
        elm_scene_destroy(s);
    }
    /* the same, percent-encoded and with "./" */
    s = load_ok(write_text("ok2.gltf", doc(NULL, NULL, NULL, NULL, buf_uri("./tr%69.bin"), NULL)), -1);
    elm_scene_destroy(s);

    EXPECT_FAIL(write_text("u1.gltf", doc(NULL, NULL, NULL, NULL, buf_uri(S("../%s_outside/tri.bin", strrchr(tmpdir, '/') + 1)), NULL)),
                ELM_ERR_INVALID_SCENE, "buffers[0]: uri", "'..'");
    EXPECT_FAIL(write_text("u2.gltf", doc(NULL, NULL, NULL, NULL, buf_uri("%2e%2e/tri.bin"), NULL)),
                ELM_ERR_INVALID_SCENE, "buffers[0]", "'..'");
    EXPECT_FAIL(write_text("u3.gltf", doc(NULL, NULL, NULL, NULL, buf_uri(S("%s/tri.bin", outside)), NULL)),
                ELM_ERR_INVALID_SCENE, "buffers[0]", "absolute");
    EXPECT_FAIL(write_text("u3b.gltf", doc(NULL, NULL, NULL, NULL, buf_uri("%2fetc/passwd"), NULL)),
                ELM_ERR_INVALID_SCENE, "buffers[0]", "absolute");
    EXPECT_FAIL(write_text("u4.gltf", doc(NULL, NULL, NULL, NULL, buf_uri("file:///etc/passwd"), NULL)),
                ELM_ERR_INVALID_SCENE, "buffers[0]", "scheme");
    CHECK(symlink(S("%s/tri.bin", outside), S("%s/link.bin", tmpdir)) == 0);
    EXPECT_FAIL(write_text("u5.gltf", doc(NULL, NULL, NULL, NULL, buf_uri("link.bin"), NULL)),
                ELM_ERR_IO, "buffers[0]", "outside the asset folder");
    mkdir(S("%s/sub", tmpdir), 0755);
    EXPECT_FAIL(write_text("u6.gltf", doc(NULL, NULL, NULL, NULL, buf_uri("sub"), NULL)),
                ELM_ERR_IO, "buffers[0]", "is a directory");
    EXPECT_FAIL(write_text("u6b.gltf", doc(NULL, NULL, NULL, NULL, buf_uri("sub/"), NULL)),
                ELM_ERR_INVALID_SCENE, "buffers[0]", "names a directory");
    EXPECT_FAIL(write_text("u7.gltf", doc(NULL, NULL, NULL, NULL, buf_uri("."), NULL)),
                ELM_ERR_INVALID_SCENE, "buffers[0]", "names a directory");
    EXPECT_FAIL(write_text("u8.gltf", doc(NULL, NULL, NULL, NULL, buf_uri(".."), NULL)),
                ELM_ERR_INVALID_SCENE, "buffers[0]", "'..'");
    EXPECT_FAIL(write_text("u9.gltf", doc(NULL, NULL, NULL, NULL, buf_uri(""), NULL)),
                ELM_ERR_INVALID_SCENE, "buffers[0]", "empty");
    EXPECT_FAIL(write_text("u10.gltf", doc(NULL, NULL, NULL, NULL, buf_uri("tri.bin%00.png"), NULL)),
                ELM_ERR_INVALID_SCENE, "buffers[0]", "%00");
    EXPECT_FAIL(write_text("u10b.gltf", doc(NULL, NULL, NULL, NULL, buf_uri("%00"), NULL)),
                ELM_ERR_INVALID_SCENE, "buffers[0]", "%00");
    EXPECT_FAIL(write_text("u10c.gltf", doc(NULL, NULL, NULL, NULL, buf_uri("tri.bin\\u0000x"), NULL)),
                ELM_ERR_INVALID_SCENE, "buffers[0]", "NUL");
    EXPECT_FAIL(write_text("u11.gltf", doc(NULL, NULL, NULL, NULL, buf_uri("tri%zz.bin"), NULL)),
                ELM_ERR_INVALID_SCENE, "buffers[0]", "percent-escape");
    CHECK(mkfifo(S("%s/fifo.bin", tmpdir), 0644) == 0);
    EXPECT_FAIL(write_text("u12.gltf", doc(NULL, NULL, NULL, NULL, buf_uri("fifo.bin"), NULL)),
                ELM_ERR_IO, "buffers[0]", "FIFO");
    EXPECT_FAIL(P("fifo.bin"), ELM_ERR_IO, "FIFO");
    EXPECT_FAIL("/dev/zero", ELM_ERR_IO, "character device");
    CHECK(symlink("/dev/zero", S("%s/zero.bin", tmpdir)) == 0);
    EXPECT_FAIL(write_text("u13.gltf", doc(NULL, NULL, NULL, NULL, buf_uri("zero.bin"), NULL)),
                ELM_ERR_IO, "buffers[0]", "outside the asset folder");
    EXPECT_FAIL(P("sub"), ELM_ERR_IO, "directory");
    EXPECT_FAIL(P("no-such.gltf"), ELM_ERR_IO, "cannot open");
    EXPECT_FAIL(write_text("u13b.gltf", doc(NULL, NULL, NULL, NULL, buf_uri("$(touch pwned)"), NULL)),
                ELM_ERR_IO, "buffers[0]", "cannot open '$(touch pwned)'");
    CHECK(access(S("%s/pwned", tmpdir), F_OK) != 0 && access("pwned", F_OK) != 0);
    EXPECT_FAIL(write_text("u14.gltf", doc(NULL, NULL, NULL, NULL, buf_uri("missing.bin"), NULL)),
                ELM_ERR_IO, "buffers[0]", "missing.bin");
    /* wrong size on disk */
    EXPECT_FAIL(write_text("u15.gltf", doc(NULL, NULL, NULL, NULL, "\"buffers\":[{\"byteLength\":64,\"uri\":\"tri.bin\"}]", NULL)),
                ELM_ERR_INVALID_SCENE, "buffers[0]", "byteLength says 64");
    /* data: URIs */
    EXPECT_FAIL(write_text("u16.gltf", doc(NULL, NULL, NULL, NULL, "\"buffers\":[{\"byteLength\":60,\"uri\":\"data:application/octet-stream;base64,AAAA\"}]", NULL)),
                ELM_ERR_INVALID_SCENE, "buffers[0]", "data URI holds 3 bytes");
    EXPECT_FAIL(write_text("u17.gltf", doc(NULL, NULL, NULL, NULL, "\"buffers\":[{\"byteLength\":3,\"uri\":\"data:text/html,abc\"}]", NULL)),
                ELM_ERR_UNSUPPORTED, "buffers[0]", "data URI");
    /* only the file's own folder is searched (no fallback to the CWD) */
    char cwd[1024];
    if (getcwd(cwd, sizeof cwd)) {
        mkdir(S("%s/deep", tmpdir), 0755);
        write_text("deep/only-in-parent.gltf", doc(NULL, NULL, NULL, NULL, NULL, NULL));
        if (chdir(tmpdir) == 0) {
            EXPECT_FAIL(P("deep/only-in-parent.gltf"), ELM_ERR_IO, "buffers[0]", "tri.bin");
            CHECK(chdir(cwd) == 0);
        }
    }
    /* tinygltf must never see other files: a used image of another name */
    unlink(S("%s/tri.bin", outside));
    rmdir(outside);
}

static void test_structure(void)
{
    uint8_t bin[60];
    make_bin(bin, -1, 1);
    write_bytes("tri.bin", bin, 60);

    /* JSON */
    EXPECT_FAIL(write_text("j1.gltf", "{\"asset\":{\"version\":\"2.0\"},\n  \"nodes\": [}"), ELM_ERR_PARSE, "line 2", "malformed JSON");
    EXPECT_FAIL(write_text("j2.gltf", "{\"asset\":{\"version\":\"2.0\"},\"asset\":{\"version\":\"2.0\"}}"), ELM_ERR_PARSE, "malformed JSON");
    EXPECT_FAIL(write_text("j3.gltf", "[1, 2]"), ELM_ERR_PARSE, "JSON object");
    {
        size_t n = 20000;
        char *deep = malloc(2 * n + 200);
        int o = sprintf(deep, "{" ASSET ",\"extras\":");
        for (size_t i = 0; i < n; i++) deep[o++] = '[';
        for (size_t i = 0; i < n; i++) deep[o++] = ']';
        strcpy(deep + o, "}");
        EXPECT_FAIL(write_text("j4.gltf", deep), ELM_ERR_LIMIT, "nesting");
        free(deep);
    }
    /* asset.version */
    EXPECT_FAIL(write_text("v1.gltf", "{\"asset\":{\"version\":\"1.0\"}}"), ELM_ERR_UNSUPPORTED, "asset: version 1.0");
    EXPECT_FAIL(write_text("v2.gltf", "{\"asset\":{\"version\":\"2.1\",\"minVersion\":\"2.1\"}}"), ELM_ERR_UNSUPPORTED, "minVersion 2.1");
    EXPECT_FAIL(write_text("v3.gltf", "{\"asset\":{\"version\":2}}"), ELM_ERR_INVALID_SCENE, "version must be a string");
    EXPECT_FAIL(write_text("v4.gltf", "{\"scenes\":[]}"), ELM_ERR_INVALID_SCENE, "asset is required");
    elm_scene *s = load_ok(write_text("v5.gltf", "{\"asset\":{\"version\":\"2.1\"}}"), -1);
    if (s) {
        CHECK(s->instance_count == 0);
        elm_scene_destroy(s);
    }
    /* extensions */
    EXPECT_FAIL(write_text("e1.gltf", S("{" ASSET ",\"extensionsUsed\":[\"KHR_meshopt_compression\"],\"extensionsRequired\":[\"KHR_meshopt_compression\"]}")),
                ELM_ERR_UNSUPPORTED, "KHR_meshopt_compression");
    EXPECT_FAIL(write_text("e2.gltf", S("{" ASSET ",\"extensionsRequired\":[\"KHR_texture_basisu\"]}")),
                ELM_ERR_UNSUPPORTED, "KHR_texture_basisu");
    s = load_ok(write_text("e3.gltf", doc(NULL, NULL, NULL, NULL, NULL,
                                         "\"extensionsUsed\":[\"KHR_materials_unlit\",\"KHR_texture_transform\"],"
                                         "\"extensionsRequired\":[\"KHR_texture_transform\"]")), -1);
    if (s) {
        CHECK(strstr(notes, "KHR_materials_unlit is used but not required: ignored") != NULL);
        CHECK(strstr(notes, "KHR_texture_transform is used") == NULL);
        elm_scene_destroy(s);
    }
    /* scenes */
    EXPECT_FAIL(write_text("s1.gltf", "{" ASSET ",\"nodes\":[{}]}"), ELM_ERR_INVALID_SCENE, "no scene");
    s = load_ok(write_text("s2.gltf", doc("\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0}]", NULL, NULL, NULL, NULL, NULL)), -1);
    if (s) {
        CHECK(strstr(notes, "using scenes[0]") != NULL);
        elm_scene_destroy(s);
    }
    EXPECT_FAIL(write_text("s3.gltf", doc("\"scene\":1,\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0}]", NULL, NULL, NULL, NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "scene 1 is out of range");
    /* nodes */
    EXPECT_FAIL(write_text("n1.gltf", doc("\"scene\":0,\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"children\":[1]},{\"children\":[2]},{\"children\":[1]}]", NULL, NULL, NULL, NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "nodes[1]", "two parents");
    EXPECT_FAIL(write_text("n2.gltf", doc("\"scene\":0,\"scenes\":[{\"nodes\":[]}],\"nodes\":[{\"children\":[1]},{\"children\":[0]}]", NULL, NULL, NULL, NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "cycle");
    EXPECT_FAIL(write_text("n3.gltf", doc("\"scene\":0,\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"children\":[0]}]", NULL, NULL, NULL, NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "nodes[0]", "own child");
    EXPECT_FAIL(write_text("n4.gltf", doc("\"scene\":0,\"scenes\":[{\"nodes\":[1]}],\"nodes\":[{\"children\":[1]},{\"mesh\":0}]", NULL, NULL, NULL, NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "scenes[0]", "not a root node");
    EXPECT_FAIL(write_text("n5.gltf", doc("\"scene\":0,\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":3}]", NULL, NULL, NULL, NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "nodes[0]: mesh 3 is out of range");
    EXPECT_FAIL(write_text("n6.gltf", doc("\"scene\":0,\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0,\"rotation\":[0,0,0,0]}]", NULL, NULL, NULL, NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "nodes[0]", "quaternion");
    EXPECT_FAIL(write_text("n8.gltf", doc("\"scene\":0,\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"children\":[1],\"scale\":[1e20,1,1]},{\"mesh\":0,\"scale\":[1e20,1,1]}]", NULL, NULL, NULL, NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "nodes[1]", "world transform is not finite");
    EXPECT_FAIL(write_text("n9.gltf", doc("\"scene\":0,\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0,\"matrix\":[1,0,0,0,0,1,0,0,0,0,1,0,0,0]}]", NULL, NULL, NULL, NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "nodes[0]", "matrix must be an array of 16 numbers");
    /* hierarchy: TRS under a matrix parent, negative scale kept */
    s = load_ok(write_text("n10.gltf", doc("\"scene\":0,\"scenes\":[{\"nodes\":[0]}],\"nodes\":["
                                           "{\"children\":[1],\"matrix\":[2,0,0,0, 0,2,0,0, 0,0,2,0, 1,2,3,1]},"
                                           "{\"mesh\":0,\"translation\":[1,0,0],\"scale\":[-1,1,1],\"rotation\":[0,0,0.7071067811865476,0.7071067811865476]}]",
                                           NULL, NULL, NULL, NULL, NULL)), -1);
    if (s) {
        const double *w = s->instances[0].world;
        CHECK_NEAR(w[12], 3, 1e-12);     /* 2*1 + 1 */
        CHECK_NEAR(w[13], 2, 1e-12);
        CHECK_NEAR(w[14], 3, 1e-12);
        CHECK(det3(w) < 0);
        CHECK_NEAR(det3(w), -8, 1e-9);
        elm_scene_destroy(s);
    }

    /* buffers, views, accessors */
    EXPECT_FAIL(write_text("a1.gltf", doc(NULL, NULL, "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":4,\"type\":\"VEC3\"},"
                                          "{\"bufferView\":1,\"componentType\":5123,\"count\":3,\"type\":\"SCALAR\"}]", NULL, NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "accessors[0]: byteOffset 0 + count 4 * byteStride 12 exceeds bufferViews[0] (byteLength 36)");
    EXPECT_FAIL(write_text("a2.gltf", doc(NULL, NULL, "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":4611686018427387904,\"type\":\"VEC3\"},"
                                          "{\"bufferView\":1,\"componentType\":5123,\"count\":3,\"type\":\"SCALAR\"}]", NULL, NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "accessors[0]", "overflows");
    EXPECT_FAIL(write_text("a3.gltf", doc(NULL, NULL, "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":18446744073709551615,\"type\":\"VEC3\"},"
                                          "{\"bufferView\":1,\"componentType\":5123,\"count\":3,\"type\":\"SCALAR\"}]", NULL, NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "accessors[0]", "count");
    EXPECT_FAIL(write_text("a4.gltf", doc(NULL, NULL, NULL, "\"bufferViews\":[{\"buffer\":0,\"byteLength\":36,\"byteStride\":6},{\"buffer\":0,\"byteOffset\":36,\"byteLength\":6}]", NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "bufferViews[0]: byteStride 6");
    EXPECT_FAIL(write_text("a5.gltf", doc(NULL, NULL, NULL, "\"bufferViews\":[{\"buffer\":0,\"byteLength\":36,\"byteStride\":8},{\"buffer\":0,\"byteOffset\":36,\"byteLength\":6}]", NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "accessors[0]: byteStride 8");
    EXPECT_FAIL(write_text("a6.gltf", doc(NULL, NULL, NULL, "\"bufferViews\":[{\"buffer\":0,\"byteLength\":36,\"byteOffset\":-4},{\"buffer\":0,\"byteOffset\":36,\"byteLength\":6}]", NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "bufferViews[0]: byteOffset must be a non-negative integer (got -4)");
    EXPECT_FAIL(write_text("a7.gltf", doc(NULL, NULL, NULL, "\"bufferViews\":[{\"buffer\":0,\"byteLength\":36,\"byteOffset\":30},{\"buffer\":0,\"byteOffset\":36,\"byteLength\":6}]", NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "bufferViews[0]", "exceeds buffers[0] (byteLength 60)");
    EXPECT_FAIL(write_text("a7b.gltf", doc(NULL, NULL, NULL, "\"bufferViews\":[{\"buffer\":0,\"byteLength\":9223372036854775808,\"byteOffset\":9223372036854775808},{\"buffer\":0,\"byteOffset\":36,\"byteLength\":6}]", NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "bufferViews[0]", "exceeds buffers[0]");
    /* a huge accessor without bufferView (zeros) is refused before allocation */
    EXPECT_FAIL(write_text("a7c.gltf", doc(NULL, "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0},\"indices\":1}]}]",
                                           "\"accessors\":[{\"componentType\":5126,\"count\":8589934592,\"type\":\"VEC3\"},"
                                           "{\"bufferView\":1,\"componentType\":5123,\"count\":3,\"type\":\"SCALAR\"}]", NULL, NULL, NULL)),
                ELM_ERR_LIMIT, "meshes[0].primitives[0]", "exceed the limits");
    EXPECT_FAIL(write_text("a8.gltf", doc(NULL, NULL, "\"accessors\":[{\"bufferView\":0,\"componentType\":5124,\"count\":3,\"type\":\"VEC3\"}]", NULL, NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "accessors[0]", "componentType 5124");
    EXPECT_FAIL(write_text("a9.gltf", doc(NULL, NULL, "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC7\"}]", NULL, NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "accessors[0]", "type 'VEC7'");
    EXPECT_FAIL(write_text("a10.gltf", doc(NULL, NULL, "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":0,\"type\":\"VEC3\"}]", NULL, NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "accessors[0]: count must be at least 1");
    EXPECT_FAIL(write_text("a11.gltf", doc(NULL, NULL, "\"accessors\":[{\"bufferView\":9,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\"}]", NULL, NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "accessors[0]: bufferView 9 is out of range");
    EXPECT_FAIL(write_text("a12.gltf", doc(NULL, NULL, "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\",\"normalized\":true}]", NULL, NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "accessors[0]", "normalized");
    /* sparse */
    const char *sparse_acc = "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\","
                             "\"sparse\":{\"count\":1,\"indices\":{\"bufferView\":2,\"componentType\":5123},\"values\":{\"bufferView\":3}}},"
                             "{\"bufferView\":1,\"componentType\":5123,\"count\":3,\"type\":\"SCALAR\"}]";
    s = load_ok(write_text("sp1.gltf", doc(NULL, NULL, sparse_acc, NULL, NULL, NULL)), -1);
    if (s) {
        CHECK(has_position(s, 5, 6, 7) && !has_position(s, 1, 0, 0));
        elm_scene_destroy(s);
    }
    uint8_t bin7[60];
    make_bin(bin7, -1, 7);
    write_bytes("tri7.bin", bin7, 60);
    EXPECT_FAIL(write_text("sp2.gltf", doc(NULL, NULL, sparse_acc, NULL, buf_uri("tri7.bin"), NULL)),
                ELM_ERR_INVALID_SCENE, "accessors[0]: sparse.indices[0] = 7 is out of range (count 3");
    EXPECT_FAIL(write_text("sp3.gltf", doc(NULL, NULL,
                "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\","
                "\"sparse\":{\"count\":2,\"indices\":{\"bufferView\":2,\"componentType\":5123},\"values\":{\"bufferView\":3}}}]", NULL, NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "accessors[0].sparse.indices", "exceeds bufferViews[2]");
    EXPECT_FAIL(write_text("sp4.gltf", doc(NULL, NULL,
                "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\","
                "\"sparse\":{\"count\":4,\"indices\":{\"bufferView\":2,\"componentType\":5123},\"values\":{\"bufferView\":3}}}]", NULL, NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "accessors[0].sparse", "exceeds the accessor's count");
    /* NaN positions */
    uint8_t binnan[60];
    make_bin(binnan, 4, 1);
    write_bytes("nan.bin", binnan, 60);
    EXPECT_FAIL(write_text("f1.gltf", doc(NULL, NULL, NULL, NULL, buf_uri("nan.bin"), NULL)),
                ELM_ERR_INVALID_SCENE, "accessors[0]: element 1 has a non-finite value (POSITION of meshes[0].primitives[0])");
    /* primitives */
    EXPECT_FAIL(write_text("p1.gltf", doc(NULL, "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0},\"mode\":7}]}]", NULL, NULL, NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "meshes[0].primitives[0]: mode 7");
    {   /* no POSITION: glTF does not render it; skipped with a warning naming it */
        elm_scene *ps = load_ok(write_text("p2.gltf", doc(NULL, "\"meshes\":[{\"name\":\"m\\u001b[31m\",\"primitives\":[{\"attributes\":{\"POSITION\":0}},"
                                                          "{\"attributes\":{\"NORMAL\":0}}]}]", NULL, NULL, NULL, NULL)), -1);
        CHECK(ps && ps->mesh_count == 1 && ps->meshes[0].primitive_count == 1);
        CHECK_MSG(strstr(notes, "meshes[0] (\"m\x1b[31m\").primitives[1]: no POSITION attribute: skipped") &&
                  note_count[1] == 1, "%s", notes);
        elm_scene_destroy(ps);
    }
    EXPECT_FAIL(write_text("p3.gltf", doc(NULL, "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0,\"TEXCOORD_0\":2}}]}]",
                                          "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\"},"
                                          "{\"bufferView\":1,\"componentType\":5123,\"count\":3,\"type\":\"SCALAR\"},"
                                          "{\"bufferView\":0,\"componentType\":5126,\"count\":4,\"type\":\"VEC2\"}]", NULL, NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "TEXCOORD_0", "same count");
    EXPECT_FAIL(write_text("p4.gltf", doc(NULL, "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":1}}]}]", NULL, NULL, NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "POSITION uses accessors[1] of type SCALAR");
    EXPECT_FAIL(write_text("p5.gltf", doc(NULL, "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0},\"indices\":0}]}]", NULL, NULL, NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "indices accessors[0] must be SCALAR");
    EXPECT_FAIL(write_text("p6.gltf", doc(NULL, "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0},\"material\":0}]}]", NULL, NULL, NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "material 0 is out of range");
    EXPECT_FAIL(write_text("p7.gltf", doc(NULL, "\"meshes\":[{\"primitives\":[]}]", NULL, NULL, NULL, NULL)),
                ELM_ERR_INVALID_SCENE, "meshes[0]: primitives must have at least 1");
}

/* Builds a primitive over float vertices given in a data: URI buffer. */
static const char *b64(const uint8_t *p, size_t n)
{
    static const char tb[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    char *out = malloc(n / 3 * 4 + 8);
    size_t o = 0;
    for (size_t i = 0; i < n; i += 3) {
        uint32_t v = (uint32_t)p[i] << 16 | (i + 1 < n ? (uint32_t)p[i + 1] << 8 : 0) | (i + 2 < n ? p[i + 2] : 0);
        out[o++] = tb[v >> 18 & 63];
        out[o++] = tb[v >> 12 & 63];
        out[o++] = i + 1 < n ? tb[v >> 6 & 63] : '=';
        out[o++] = i + 2 < n ? tb[v & 63] : '=';
    }
    out[o] = 0;
    if (pool_n < 4096)
        pool[pool_n++] = out;
    return out;
}

static void test_geometry(void)
{
    /* strip and fan over the unit square: all faces must point to +Z */
    float sq_strip[12] = { 0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0 };
    float sq_fan[12] = { 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0 };
    for (int mode = 5; mode <= 6; mode++) {
        const char *data = b64((const uint8_t *)(mode == 5 ? sq_strip : sq_fan), 48);
        const char *j = doc(NULL, S("\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0},\"mode\":%d}]}]", mode),
                            "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":4,\"type\":\"VEC3\"}]",
                            "\"bufferViews\":[{\"buffer\":0,\"byteLength\":48}]",
                            S("\"buffers\":[{\"byteLength\":48,\"uri\":\"data:application/octet-stream;base64,%s\"}]", data), NULL);
        elm_scene *s = load_ok(write_text(mode == 5 ? "strip.gltf" : "fan.gltf", j), -1);
        if (!s)
            continue;
        const elm_primitive *p = &s->meshes[0].primitives[0];
        CHECK(p->index_count == 6 && p->vertex_count == 6);
        for (uint32_t v = 0; v < p->vertex_count; v++)
            CHECK_MSG(p->normals[3 * v + 2] == 1.0f, "mode %d: vertex %u normal z = %g", mode, v, p->normals[3 * v + 2]);
        CHECK(p->bounds_min[0] == 0 && p->bounds_max[0] == 1 && p->bounds_max[1] == 1 && p->bounds_max[2] == 0);
        elm_scene_destroy(s);
    }
    /* indexed strip: the second triangle is (v1, v3, v2) */
    {
        uint8_t buf[56];
        uint16_t idx[4] = { 0, 1, 2, 3 };
        memcpy(buf, sq_strip, 48);
        memcpy(buf + 48, idx, 8);
        float nrm[12] = { 0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 0 };   /* the last one zero-length */
        uint8_t buf2[104];
        memcpy(buf2, buf, 56);
        memcpy(buf2 + 56, nrm, 48);
        const char *j = doc(NULL, "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0,\"NORMAL\":2},\"indices\":1,\"mode\":5}]}]",
                            "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":4,\"type\":\"VEC3\"},"
                            "{\"bufferView\":1,\"componentType\":5123,\"count\":4,\"type\":\"SCALAR\"},"
                            "{\"bufferView\":2,\"componentType\":5126,\"count\":4,\"type\":\"VEC3\"}]",
                            "\"bufferViews\":[{\"buffer\":0,\"byteLength\":48},{\"buffer\":0,\"byteOffset\":48,\"byteLength\":8},"
                            "{\"buffer\":0,\"byteOffset\":56,\"byteLength\":48}]",
                            S("\"buffers\":[{\"byteLength\":104,\"uri\":\"data:application/gltf-buffer;base64,%s\"}]", b64(buf2, 104)), NULL);
        elm_scene *s = load_ok(write_text("strip2.gltf", j), -1);
        if (s) {
            const elm_primitive *p = &s->meshes[0].primitives[0];
            CHECK(p->vertex_count == 4 && p->index_count == 6);
            CHECK(p->indices[0] == 0 && p->indices[1] == 1 && p->indices[2] == 2);
            CHECK(p->indices[3] == 1 && p->indices[4] == 3 && p->indices[5] == 2);
            CHECK(p->normals[9] == 0 && p->normals[10] == 0 && p->normals[11] == 1);   /* replaced */
            elm_scene_destroy(s);
        }
    }
    /* quantized positions, normalized colors (vec3), normalized texcoords */
    {
        uint8_t buf[64];
        memset(buf, 0, sizeof buf);
        int16_t qpos[12] = { 0, 0, 0, 0, 32767, 0, 0, 0, -32768, 32767, 0, 0 };   /* stride 8 */
        memcpy(buf, qpos, 24);
        uint8_t col[12] = { 255, 0, 0, 0, 0, 255, 0, 0, 51, 102, 153, 0 };         /* stride 4 */
        memcpy(buf + 24, col, 12);
        int16_t uv[6] = { -32768, 32767, 0, 16384, 32767, 0 };
        memcpy(buf + 36, uv, 12);
        const char *j = doc(NULL, "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0,\"COLOR_0\":1,\"TEXCOORD_0\":2}}]}]",
                            "\"accessors\":[{\"bufferView\":0,\"componentType\":5122,\"normalized\":true,\"count\":3,\"type\":\"VEC3\"},"
                            "{\"bufferView\":1,\"componentType\":5121,\"normalized\":true,\"count\":3,\"type\":\"VEC3\"},"
                            "{\"bufferView\":2,\"componentType\":5122,\"normalized\":true,\"count\":3,\"type\":\"VEC2\"}]",
                            "\"bufferViews\":[{\"buffer\":0,\"byteLength\":24,\"byteStride\":8},{\"buffer\":0,\"byteOffset\":24,\"byteLength\":12,\"byteStride\":4},"
                            "{\"buffer\":0,\"byteOffset\":36,\"byteLength\":12}]",
                            S("\"buffers\":[{\"byteLength\":64,\"uri\":\"data:application/octet-stream;base64,%s\"}],"
                              "\"extensionsUsed\":[\"KHR_mesh_quantization\"],\"extensionsRequired\":[\"KHR_mesh_quantization\"]", b64(buf, 64)), NULL);
        elm_scene *s = load_ok(write_text("quant.gltf", j), -1);
        if (s) {
            const elm_primitive *p = &s->meshes[0].primitives[0];
            CHECK(p->vertex_count == 3 && p->colors && p->texcoords[0]);
            CHECK(p->positions[3] == 1.0f && p->positions[4] == 0 && p->positions[6] == -1.0f && p->positions[7] == 1.0f);
            CHECK(p->colors[0] == 1.0f && p->colors[3] == 1.0f && p->colors[7] == 1.0f);
            CHECK_NEAR(p->colors[8], 0.2, 1e-6);
            CHECK_NEAR(p->colors[10], 0.6, 1e-6);
            CHECK(p->texcoords[0][0] == -1.0f && p->texcoords[0][1] == 1.0f);
            CHECK_NEAR(p->texcoords[0][3], 16384.0 / 32767.0, 1e-6);
            elm_scene_destroy(s);
        }
        /* without KHR_mesh_quantization the same positions are refused */
        const char *j2 = doc(NULL, "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0}}]}]",
                             "\"accessors\":[{\"bufferView\":0,\"componentType\":5122,\"normalized\":true,\"count\":3,\"type\":\"VEC3\"}]",
                             "\"bufferViews\":[{\"buffer\":0,\"byteLength\":24,\"byteStride\":8}]",
                             S("\"buffers\":[{\"byteLength\":64,\"uri\":\"data:application/octet-stream;base64,%s\"}]", b64(buf, 64)), NULL);
        EXPECT_FAIL(write_text("quant2.gltf", j2), ELM_ERR_INVALID_SCENE, "POSITION", "KHR_mesh_quantization");
    }
    /* limits: vertices and indices before allocation */
    {
        elm_limits lim;
        memset(&lim, 0, sizeof lim);
        lim.max_vertices = 2;
        uint8_t bin[60];
        make_bin(bin, -1, 1);
        write_bytes("tri.bin", bin, 60);
        const char *path = write_text("lim.gltf", doc(NULL, NULL, NULL, NULL, NULL, NULL));
        EXPECT_FAIL_LIM(path, &lim, ELM_ERR_LIMIT, "3 vertices, over the limit of 2");
        memset(&lim, 0, sizeof lim);
        lim.max_indices = 2;
        EXPECT_FAIL_LIM(path, &lim, ELM_ERR_LIMIT, "indices, over the limit of 2");
        memset(&lim, 0, sizeof lim);
        lim.max_file_bytes = 100;
        EXPECT_FAIL_LIM(path, &lim, ELM_ERR_LIMIT, "exceeds the limit of 100 bytes");
    }
    /* EXT_mesh_gpu_instancing: world = node * instance TRS */
    {
        float tr[9] = { 10, 0, 0, 20, 0, 0, 30, 0, 0 };
        float sc[9] = { 1, 1, 1, 2, 2, 2, 1, 1, 1 };
        uint8_t buf[132];
        make_bin(buf, -1, 1);
        memcpy(buf + 60, tr, 36);
        memcpy(buf + 96, sc, 36);
        const char *j = doc("\"scene\":0,\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0,\"name\":\"grid\",\"translation\":[0,1,0],"
                            "\"extensions\":{\"EXT_mesh_gpu_instancing\":{\"attributes\":{\"TRANSLATION\":2,\"SCALE\":3}}}}]",
                            NULL,
                            "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\"},"
                            "{\"bufferView\":1,\"componentType\":5123,\"count\":3,\"type\":\"SCALAR\"},"
                            "{\"bufferView\":2,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\"},"
                            "{\"bufferView\":3,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\"}]",
                            "\"bufferViews\":[{\"buffer\":0,\"byteLength\":36},{\"buffer\":0,\"byteOffset\":36,\"byteLength\":6},"
                            "{\"buffer\":0,\"byteOffset\":60,\"byteLength\":36},{\"buffer\":0,\"byteOffset\":96,\"byteLength\":36}]",
                            S("\"buffers\":[{\"byteLength\":132,\"uri\":\"data:application/octet-stream;base64,%s\"}]", b64(buf, 132)),
                            "\"extensionsUsed\":[\"EXT_mesh_gpu_instancing\"]");
        elm_scene *s = load_ok(write_text("inst.gltf", j), -1);
        if (s) {
            CHECK(s->instance_count == 3 && s->mesh_count == 1);
            CHECK(elm_scene_triangle_count(s) == 3);
            if (s->instance_count == 3) {
                CHECK_NEAR(s->instances[1].world[12], 20, 1e-12);
                CHECK_NEAR(s->instances[1].world[13], 1, 1e-12);
                CHECK_NEAR(s->instances[1].world[0], 2, 1e-12);
                CHECK(strcmp(s->instances[2].node_name, "grid") == 0);
            }
            elm_scene_destroy(s);
        }
    }
}

static void test_lights(void)
{
    uint8_t bin[60];
    make_bin(bin, -1, 1);
    write_bytes("tri.bin", bin, 60);
#define LIGHTS(lights, nodes) doc(S("\"scene\":0,\"scenes\":[{\"nodes\":[0,1,2]}],\"nodes\":[{\"mesh\":0},%s]", nodes), NULL, NULL, NULL, NULL, \
                                  S("\"extensionsUsed\":[\"KHR_lights_punctual\"],\"extensions\":{\"KHR_lights_punctual\":{\"lights\":[%s]}}", lights))
    const char *two = "{\"extensions\":{\"KHR_lights_punctual\":{\"light\":0}},\"name\":\"n1\",\"translation\":[1,2,3],\"scale\":[5,5,5]},"
                      "{\"extensions\":{\"KHR_lights_punctual\":{\"light\":1}},\"rotation\":[-0.7071067811865476,0,0,0.7071067811865476]}";
    elm_scene *s = load_ok(write_text("l1.gltf", LIGHTS("{\"type\":\"spot\",\"name\":\"L\",\"intensity\":7,\"spot\":{\"innerConeAngle\":0.5,\"outerConeAngle\":0.5}},"
                                                        "{\"type\":\"directional\",\"name\":\"L\",\"color\":[1,0.5,0.25],\"range\":3}", two)), -1);
    if (s) {
        CHECK(s->light_count == 2);
        const elm_light *a = light_named(s, "L"), *b = light_named(s, "L.1");
        CHECK(a && b);
        if (a && b) {
            CHECK(a->type == ELM_LIGHT_SPOT && b->type == ELM_LIGHT_DIRECTIONAL);
            CHECK(a->intensity == 7);          /* node scale 5 changes nothing */
            CHECK(a->range == 0);
            CHECK_NEAR(a->inner_cone, 0.5, 1e-7);
            CHECK_NEAR(a->outer_cone, 0.5, 1e-7);
            CHECK_NEAR(a->position[0], 1, 1e-12);
            CHECK_NEAR(a->position[2], 3, 1e-12);
            CHECK_NEAR(a->direction[2], -1, 1e-12);
            CHECK_NEAR(a->up[1], 1, 1e-12);
            /* rotated -90 degrees about X: -Z turns to -Y, +Y to -Z */
            CHECK_NEAR(b->direction[1], -1, 1e-9);
            CHECK_NEAR(b->up[2], -1, 1e-9);
            CHECK(b->color[1] == 0.5f && b->range == 3);
        }
        elm_scene_destroy(s);
    }
    /* names: the light's, else the node's, else light<i> */
    s = load_ok(write_text("l2.gltf", LIGHTS("{\"type\":\"point\"},{\"type\":\"point\"}", two)), -1);
    if (s) {
        CHECK(light_named(s, "n1") && light_named(s, "light1"));
        elm_scene_destroy(s);
    }
    const char *one = "{\"extensions\":{\"KHR_lights_punctual\":{\"light\":0}}},{}";
    EXPECT_FAIL(write_text("l3.gltf", LIGHTS("{\"type\":\"spot\",\"spot\":{\"outerConeAngle\":1.6}}", one)),
                ELM_ERR_INVALID_SCENE, "lights[0].spot: outerConeAngle");
    EXPECT_FAIL(write_text("l4.gltf", LIGHTS("{\"type\":\"spot\",\"spot\":{\"innerConeAngle\":0.9,\"outerConeAngle\":0.8}}", one)),
                ELM_ERR_INVALID_SCENE, "innerConeAngle");
    EXPECT_FAIL(write_text("l5.gltf", LIGHTS("{\"type\":\"point\",\"intensity\":-1}", one)),
                ELM_ERR_INVALID_SCENE, "lights[0]: intensity");
    EXPECT_FAIL(write_text("l6.gltf", LIGHTS("{\"type\":\"point\",\"range\":0}", one)),
                ELM_ERR_INVALID_SCENE, "lights[0]: range 0 must be > 0");
    EXPECT_FAIL(write_text("l7.gltf", LIGHTS("{\"type\":\"area\"}", one)),
                ELM_ERR_INVALID_SCENE, "lights[0]: type");
    EXPECT_FAIL(write_text("l8.gltf", LIGHTS("{\"type\":\"spot\"}", one)),
                ELM_ERR_INVALID_SCENE, "lights[0]: spot is required");
    EXPECT_FAIL(write_text("l9.gltf", LIGHTS("{\"type\":\"point\"}", "{\"extensions\":{\"KHR_lights_punctual\":{\"light\":4}}},{}")),
                ELM_ERR_INVALID_SCENE, "nodes[1].extensions.KHR_lights_punctual: light 4 is out of range");
    EXPECT_FAIL(write_text("l10.gltf", LIGHTS("{\"type\":\"point\"}", "{\"extensions\":{\"KHR_lights_punctual\":{\"light\":0}},\"scale\":[1,1,0]},{}")),
                ELM_ERR_INVALID_SCENE, "nodes[1]", "direction is degenerate");
    /* cameras */
    const char *cam_nodes = "{\"camera\":0,\"name\":\"eye\"},{\"camera\":1}";
#define CAMS(cams) doc(S("\"scene\":0,\"scenes\":[{\"nodes\":[0,1,2]}],\"nodes\":[{\"mesh\":0},%s]", cam_nodes), NULL, NULL, NULL, NULL, \
                       S("\"cameras\":[%s]", cams))
    s = load_ok(write_text("c1.gltf", CAMS("{\"type\":\"perspective\",\"perspective\":{\"yfov\":1,\"znear\":0.1}},"
                                            "{\"type\":\"orthographic\",\"name\":\"top\",\"orthographic\":{\"xmag\":2,\"ymag\":3,\"znear\":0,\"zfar\":9}}")), -1);
    if (s) {
        CHECK(s->camera_count == 2);
        CHECK(strcmp(s->cameras[0].name, "eye") == 0 && strcmp(s->cameras[1].name, "top") == 0);
        CHECK(s->cameras[0].aspect == 0 && s->cameras[0].zfar == 0 && s->cameras[0].yfov == 1);
        CHECK(s->cameras[1].orthographic && s->cameras[1].ymag == 3 && s->cameras[1].zfar == 9);
        elm_scene_destroy(s);
    }
    EXPECT_FAIL(write_text("c2.gltf", CAMS("{\"type\":\"perspective\",\"perspective\":{\"yfov\":0,\"znear\":0.1}},{\"type\":\"perspective\",\"perspective\":{\"yfov\":1,\"znear\":0.1}}")),
                ELM_ERR_INVALID_SCENE, "cameras[0].perspective: yfov");
    EXPECT_FAIL(write_text("c3.gltf", CAMS("{\"type\":\"fisheye\"},{}")), ELM_ERR_INVALID_SCENE, "cameras[0]: type");
}

static void test_textures(void)
{
    uint8_t bin[60];
    make_bin(bin, -1, 1);
    write_bytes("tri.bin", bin, 60);
    uint8_t png[512];
    size_t pn = png_2x2(png);
    write_bytes("ok.png", png, pn);

    /* elm_image_decode directly: RGBA, top row first, alpha not premultiplied */
    elm_image img;
    elm_error err = { 0 };
    elm_status st = elm_image_decode(png, pn, NULL, &img, &err);
    CHECK_MSG(st == ELM_OK, "decode: %s", err.message);
    if (st == ELM_OK) {
        CHECK(img.width == 2 && img.height == 2);
        CHECK(img.pixels[0] == 255 && img.pixels[1] == 0 && img.pixels[3] == 255);     /* red, top left */
        CHECK(img.pixels[5] == 255);                                                 /* green */
        CHECK(img.pixels[8] == 0 && img.pixels[10] == 255);                          /* blue, bottom left */
        CHECK(img.pixels[12] == 200 && img.pixels[13] == 100 && img.pixels[14] == 50 && img.pixels[15] == 128);
        free(img.pixels);
    }
    /* 16-bit gray to 8-bit RGB, alpha 255; 1x2, top row first */
    {
        static const uint8_t raw[6] = { 0, 0xff, 0xff, 0, 0x80, 0x80 };
        uint8_t g16[256];
        size_t gn = make_png(g16, 1, 2, 16, 0, raw, sizeof raw);
        st = elm_image_decode(g16, gn, NULL, &img, &err);
        CHECK_MSG(st == ELM_OK, "decode gray16: %s", err.message);
        if (st == ELM_OK) {
            CHECK(img.width == 1 && img.height == 2);
            CHECK(img.pixels[0] == 255 && img.pixels[1] == 255 && img.pixels[2] == 255 && img.pixels[3] == 255);
            CHECK(img.pixels[4] == 128 && img.pixels[6] == 128 && img.pixels[7] == 255);
            free(img.pixels);
        }
    }
    /* gigantic declared size: refused at the dimension check, both here and
     * in the OpenImageIO shim itself */
    {
        static const uint8_t raw[5] = { 0, 1, 2, 3, 4 };
        uint8_t big[256];
        size_t bn = make_png(big, 65535, 65535, 8, 6, raw, sizeof raw);
        st = elm_image_decode(big, bn, NULL, &img, &err);
        CHECK_MSG(st == ELM_ERR_LIMIT && strstr(err.message, "65535x65535"), "big: %d %s", st, err.message);
        const elm_oiio_api *api = elm_oiio(&err);
        CHECK_MSG(api != NULL, "elm-oiio.so: %s", err.message);
        if (api) {
            uint32_t w = 1, h = 1;
            uint8_t *px = (uint8_t *)1;
            int r = api->decode(&(elm_oiio_decode_desc){ .data = big, .size = bn, .max_dim = 16384,
                                                         .max_bytes = (uint64_t)1 << 30 },
                                &w, &h, &px, &err);
            CHECK_MSG(r == ELM_ERR_LIMIT && strstr(err.message, "65535x65535") && px == NULL, "oiio big: %d %s", r, err.message);
            r = api->decode(&(elm_oiio_decode_desc){ .data = png, .size = pn, .max_dim = 1, .max_bytes = (uint64_t)1 << 30 },
                            &w, &h, &px, &err);
            CHECK_MSG(r == ELM_ERR_LIMIT && px == NULL, "oiio max_dim 1: %d %s", r, err.message);
            r = api->decode(&(elm_oiio_decode_desc){ .data = png, .size = pn, .max_dim = 16, .max_bytes = 8 },
                            &w, &h, &px, &err);
            CHECK_MSG(r == ELM_ERR_LIMIT && px == NULL, "oiio max_bytes 8: %d %s", r, err.message);
            r = api->decode(&(elm_oiio_decode_desc){ .data = "GIF89a....", .size = 10, .max_dim = 16, .max_bytes = 8 },
                            &w, &h, &px, &err);
            CHECK(r == ELM_ERR_UNSUPPORTED && px == NULL);
            r = api->decode(&(elm_oiio_decode_desc){ .data = png, .size = pn, .max_dim = 16, .max_bytes = 1 << 20 },
                            &w, &h, &px, &err);
            CHECK_MSG(r == ELM_OK && px && w == 2 && h == 2 && px[15] == 128, "oiio 2x2: %d %s", r, err.message);
            free(px == (uint8_t *)1 ? NULL : px);
        }
        write_bytes("big.png", big, bn);
    }
    /* truncated or damaged PNGs are refused before libpng sees them */
    st = elm_image_decode(png, 50, NULL, &img, &err);
    CHECK_MSG(st == ELM_ERR_PARSE && strstr(err.message, "truncated"), "truncated: %d %s", st, err.message);
    {
        uint8_t dam[512];
        memcpy(dam, png, pn);
        dam[45] ^= 0x55;                       /* inside IDAT */
        st = elm_image_decode(dam, pn, NULL, &img, &err);
        CHECK_MSG(st == ELM_ERR_PARSE && strstr(err.message, "CRC"), "damaged: %d %s", st, err.message);
        st = elm_image_decode(dam, 33, NULL, &img, &err);
        CHECK(st == ELM_ERR_PARSE);
    }
    st = elm_image_decode("GIF89a\1\0\1\0", 10, NULL, &img, &err);
    CHECK(st == ELM_ERR_UNSUPPORTED && strstr(err.message, "GIF"));
    st = elm_image_decode("hello world", 11, NULL, &img, &err);
    CHECK(st == ELM_ERR_UNSUPPORTED && strstr(err.message, "not a PNG or JPEG"));

    /* through a material */
#define TEXDOC(images, extra_mat) doc(NULL, "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0},\"indices\":1,\"material\":0}]}]", NULL, NULL, NULL, \
        S("\"materials\":[{\"name\":\"m\",\"pbrMetallicRoughness\":{\"baseColorTexture\":{\"index\":0}}%s}],\"textures\":[{\"source\":0}],\"images\":[%s]", extra_mat, images))
    elm_scene *s = load_ok(write_text("t1.gltf", TEXDOC("{\"uri\":\"ok.png\"}", "")), -1);
    if (s) {
        CHECK(s->image_count == 1 && s->texture_count == 1 && s->images[0].width == 2);
        CHECK(s->textures[0].wrap_s == ELM_WRAP_REPEAT && s->textures[0].mag_filter == ELM_FILTER_DEFAULT);
        CHECK(s->meshes[0].primitives[0].texcoords[0] != NULL);   /* supplied as zeros, with a warning */
        CHECK(strstr(notes, "TEXCOORD_0") != NULL);
        elm_scene_destroy(s);
    }
    EXPECT_FAIL(write_text("t2.gltf", TEXDOC("{\"uri\":\"big.png\"}", "")), ELM_ERR_LIMIT, "images[0] (uri 'big.png')", "65535x65535");
    write_text("hello.png", "hello world, I am not an image");
    EXPECT_FAIL(write_text("t3.gltf", TEXDOC("{\"uri\":\"hello.png\"}", "")), ELM_ERR_UNSUPPORTED, "images[0] (uri 'hello.png')", "not a PNG or JPEG");
    EXPECT_FAIL(write_text("t4.gltf", TEXDOC("{\"uri\":\"missing.png\"}", "")), ELM_ERR_IO, "images[0]", "missing.png");
    EXPECT_FAIL(write_text("t5.gltf", TEXDOC("{\"uri\":\"../ok.png\"}", "")), ELM_ERR_INVALID_SCENE, "images[0]", "'..'");
    EXPECT_FAIL(write_text("t5b.gltf", TEXDOC("{\"uri\":\"fifo.bin\"}", "")), ELM_ERR_IO, "images[0]", "FIFO");
    EXPECT_FAIL(write_text("t6.gltf", TEXDOC("{\"uri\":\"ok.png\",\"bufferView\":0}", "")), ELM_ERR_INVALID_SCENE, "images[0]", "exactly one");
    EXPECT_FAIL(write_text("t7.gltf", TEXDOC("{\"uri\":\"data:image/png;base64,\"}", "")), ELM_ERR_INVALID_SCENE, "images[0]", "data URI");
    EXPECT_FAIL(write_text("t8.gltf", TEXDOC(S("{\"uri\":\"data:image/gif;base64,%s\"}", b64((const uint8_t *)"GIF89a\1\0\1\0", 10)), "")),
                ELM_ERR_UNSUPPORTED, "images[0]", "GIF");
    s = load_ok(write_text("t9.gltf", TEXDOC(S("{\"uri\":\"data:image/png;base64,%s\"}", b64(png, pn)), "")), -1);
    if (s) {
        CHECK(s->image_count == 1 && s->images[0].pixels[15] == 128);
        elm_scene_destroy(s);
    }
    /* an unused missing image is fine; a used one is an error */
    s = load_ok(write_text("t10.gltf", doc(NULL, NULL, NULL, NULL, NULL, "\"images\":[{\"uri\":\"missing.png\"}]")), -1);
    if (s) {
        CHECK(s->image_count == 0);
        elm_scene_destroy(s);
    }
    EXPECT_FAIL(write_text("t11.gltf", TEXDOC("{\"uri\":\"ok.png\"}", ",\"emissiveTexture\":{\"index\":3}")), ELM_ERR_INVALID_SCENE,
                "materials[0].emissiveTexture: index 3 is out of range");
    EXPECT_FAIL(write_text("t12.gltf", TEXDOC("{\"uri\":\"ok.png\"}", ",\"emissiveTexture\":{\"index\":0,\"texCoord\":2}")), ELM_ERR_UNSUPPORTED,
                "TEXCOORD_2");
    EXPECT_FAIL(write_text("t13.gltf", doc(NULL, "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0},\"indices\":1,\"material\":0}]}]", NULL, NULL, NULL,
                                           "\"materials\":[{\"pbrMetallicRoughness\":{\"baseColorTexture\":{\"index\":0}}}],\"textures\":[{}]")),
                ELM_ERR_UNSUPPORTED, "textures[0]", "no source");
    {
        elm_limits lim;
        memset(&lim, 0, sizeof lim);
        lim.max_texture_dim = 1;
        EXPECT_FAIL_LIM(P("t1.gltf"), &lim, ELM_ERR_LIMIT, "images[0]", "over the limit of 1 pixels");
        memset(&lim, 0, sizeof lim);
        lim.max_texture_bytes = 15;
        EXPECT_FAIL_LIM(P("t1.gltf"), &lim, ELM_ERR_LIMIT, "images[0]", "texture budget");
    }
    /* materials: factors, emissive strength, alpha, texture transform, sampler */
    s = load_ok(write_text("t14.gltf", doc(NULL, "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0,\"TEXCOORD_0\":2},\"indices\":1,\"material\":1}]}]",
        "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\"},"
        "{\"bufferView\":1,\"componentType\":5123,\"count\":3,\"type\":\"SCALAR\"},"
        "{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC2\",\"byteOffset\":0}]",
        "\"bufferViews\":[{\"buffer\":0,\"byteLength\":36,\"byteStride\":12},{\"buffer\":0,\"byteOffset\":36,\"byteLength\":6}]", NULL,
        "\"materials\":[{\"name\":\"unused\"},{\"name\":\"m\",\"alphaMode\":\"MASK\",\"doubleSided\":true,\"emissiveFactor\":[1,0.5,0],"
        "\"extensions\":{\"KHR_materials_emissive_strength\":{\"emissiveStrength\":4}},"
        "\"pbrMetallicRoughness\":{\"baseColorFactor\":[0.5,0.25,1,0.75],\"baseColorTexture\":{\"index\":0,"
        "\"extensions\":{\"KHR_texture_transform\":{\"offset\":[0.5,0.25],\"scale\":[2,3],\"rotation\":1.5707963267948966,\"texCoord\":1}}}},"
        "\"emissiveTexture\":{\"index\":0}}],"
        "\"textures\":[{\"source\":0,\"sampler\":0}],\"images\":[{\"uri\":\"ok.png\"}],"
        "\"samplers\":[{\"wrapS\":33071,\"wrapT\":33648,\"magFilter\":9728,\"minFilter\":9987}]")), -1);
    if (s) {
        CHECK(s->material_count == 1 && s->texture_count == 1 && s->image_count == 1);
        const elm_material *m = s->material_count ? &s->materials[0] : NULL;
        if (m) {
            CHECK(strcmp(m->name, "m") == 0);
            CHECK(m->alpha_mode == ELM_ALPHA_MASK && m->alpha_cutoff == 0.5f && m->double_sided);
            CHECK(m->emissive[0] == 4 && m->emissive[1] == 2 && m->emissive[2] == 0);
            CHECK(m->base_color[1] == 0.25f && m->base_color[3] == 0.75f);
            CHECK(m->base_color_texture.texture == 0 && m->base_color_texture.texcoord == 1);
            CHECK(m->emissive_texture.texture == 0 && m->emissive_texture.texcoord == 0);
            /* T * R(90 deg) * S(2, 3): u' = 3 v + 0.5, v' = -2 u + 0.25 */
            CHECK_NEAR(m->base_color_texture.transform[0], 0, 1e-6);
            CHECK_NEAR(m->base_color_texture.transform[1], -2, 1e-6);
            CHECK_NEAR(m->base_color_texture.transform[2], 3, 1e-6);
            CHECK_NEAR(m->base_color_texture.transform[3], 0, 1e-6);
            CHECK_NEAR(m->base_color_texture.transform[4], 0.5, 1e-6);
            CHECK_NEAR(m->base_color_texture.transform[5], 0.25, 1e-6);
            CHECK(m->emissive_texture.transform[0] == 1 && m->emissive_texture.transform[4] == 0);
        }
        CHECK(s->texture_count && s->textures[0].wrap_s == ELM_WRAP_CLAMP && s->textures[0].wrap_t == ELM_WRAP_MIRROR &&
              s->textures[0].mag_filter == ELM_FILTER_NEAREST && s->textures[0].min_filter == ELM_FILTER_LINEAR_MIPMAP_LINEAR);
        CHECK(s->meshes[0].primitives[0].material == 0);
        CHECK(s->meshes[0].primitives[0].texcoords[1] != NULL);   /* TEXCOORD_1 missing: zeros */
        elm_scene_destroy(s);
    }
    EXPECT_FAIL(write_text("t15.gltf", doc(NULL, NULL, NULL, NULL, NULL, "\"samplers\":[{\"wrapS\":1}]")),
                ELM_ERR_INVALID_SCENE, "samplers[0]: wrapS 1");
    EXPECT_FAIL(write_text("t16.gltf", doc(NULL, NULL, NULL, NULL, NULL, "\"materials\":[{\"alphaMode\":\"CUTOUT\"}]")),
                ELM_ERR_INVALID_SCENE, "materials[0]: alphaMode");
    EXPECT_FAIL(write_text("t17.gltf", doc(NULL, NULL, NULL, NULL, NULL, "\"materials\":[{\"emissiveFactor\":[1,1]}]")),
                ELM_ERR_INVALID_SCENE, "materials[0]: emissiveFactor must be an array of 3 numbers");
}

static void test_glb(void)
{
    uint8_t png[512];
    size_t pn = png_2x2(png);
    uint8_t bin[600];
    make_bin(bin, -1, 1);
    memcpy(bin + 60, png, pn);
    const char *json = S("{" ASSET "," D_SCENE ",\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0},\"indices\":1,\"material\":0}]}]," D_ACC ","
                         "\"bufferViews\":[{\"buffer\":0,\"byteLength\":36},{\"buffer\":0,\"byteOffset\":36,\"byteLength\":6},"
                         "{\"buffer\":0,\"byteOffset\":60,\"byteLength\":%zu}],\"buffers\":[{\"byteLength\":%zu}],"
                         "\"materials\":[{\"emissiveTexture\":{\"index\":0}}],\"textures\":[{\"source\":0}],"
                         "\"images\":[{\"bufferView\":2,\"mimeType\":\"image/png\"}]}", pn, 60 + pn);
    uint8_t *glb = malloc(8192);
    size_t n = make_glb(glb, json, bin, 60 + pn);
    write_bytes("ok.glb", glb, n);
    elm_scene *s = load_ok(P("ok.glb"), -1);
    if (s) {
        CHECK(elm_scene_triangle_count(s) == 1 && s->image_count == 1 && s->images[0].width == 2);
        CHECK(s->materials[0].emissive_texture.texture == 0);
        elm_scene_destroy(s);
    }
    /* truncated */
    write_bytes("trunc.glb", glb, n - 10);
    EXPECT_FAIL(P("trunc.glb"), ELM_ERR_PARSE, "GLB header: length");
    /* BIN chunk length beyond the file (tinygltf would read past the end) */
    uint8_t *bad = malloc(8192);
    memcpy(bad, glb, n);
    size_t jp = (strlen(json) + 3) / 4 * 4;
    le32(bad + 20 + jp, (uint32_t)(n - 20 - jp));
    write_bytes("binlen.glb", bad, n);
    EXPECT_FAIL(P("binlen.glb"), ELM_ERR_PARSE, "BIN chunk length");
    /* first chunk not JSON */
    memcpy(bad, glb, n);
    le32(bad + 16, 0x004E4942);
    write_bytes("nojson.glb", bad, n);
    EXPECT_FAIL(P("nojson.glb"), ELM_ERR_PARSE, "first chunk is not JSON");
    /* JSON chunk longer than the file */
    memcpy(bad, glb, n);
    le32(bad + 12, 0x7ffffff0);
    write_bytes("jsonlen.glb", bad, n);
    EXPECT_FAIL(P("jsonlen.glb"), ELM_ERR_PARSE, "JSON chunk length");
    /* version 1 */
    memcpy(bad, glb, n);
    le32(bad + 4, 1);
    write_bytes("v1.glb", bad, n);
    EXPECT_FAIL(P("v1.glb"), ELM_ERR_UNSUPPORTED, "GLB header: version 1");
    /* a 0-length buffer (aborts tinygltf 2.7.0) */
    const char *json0 = "{" ASSET ",\"buffers\":[{\"byteLength\":0}]}";
    n = make_glb(glb, json0, bin, 60);
    write_bytes("zero.glb", glb, n);
    EXPECT_FAIL(P("zero.glb"), ELM_ERR_INVALID_SCENE, "buffers[0]: byteLength must be at least 1");
    /* a buffer larger than the BIN chunk */
    const char *json1 = "{" ASSET ",\"buffers\":[{\"byteLength\":64}]}";
    n = make_glb(glb, json1, bin, 60);
    write_bytes("short.glb", glb, n);
    EXPECT_FAIL(P("short.glb"), ELM_ERR_INVALID_SCENE, "buffers[0]: byteLength 64 exceeds the BIN chunk");
    /* no BIN chunk, buffer without uri */
    n = make_glb(glb, json1, NULL, 0);
    write_bytes("nobin.glb", glb, n);
    EXPECT_FAIL(P("nobin.glb"), ELM_ERR_INVALID_SCENE, "buffers[0]", "BIN chunk");
    /* an image bufferView beyond its buffer is refused before tinygltf */
    const char *json2 = "{" ASSET ",\"bufferViews\":[{\"buffer\":0,\"byteOffset\":40,\"byteLength\":4000}],\"buffers\":[{\"byteLength\":60}],"
                        "\"images\":[{\"bufferView\":0,\"mimeType\":\"image/png\"}]}";
    n = make_glb(glb, json2, bin, 60);
    write_bytes("imgview.glb", glb, n);
    EXPECT_FAIL(P("imgview.glb"), ELM_ERR_INVALID_SCENE, "bufferViews[0]", "exceeds buffers[0]");
    /* a tiny file */
    write_bytes("tiny.glb", "glTF\2\0\0\0", 8);
    EXPECT_FAIL(P("tiny.glb"), ELM_ERR_PARSE, "GLB header");
    free(bad);
    free(glb);
}

static int rm_one(const char *path, const struct stat *st, int flag, struct FTW *ftw)
{
    (void)st;
    (void)flag;
    (void)ftw;
    remove(path);
    return 0;
}

int main(void)
{
    signal(SIGALRM, on_alarm);
    alarm(600);
    snprintf(tmpdir, sizeof tmpdir, "%s/elm-gltf-XXXXXX", getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp");
    if (!mkdtemp(tmpdir)) {
        perror("mkdtemp");
        return 1;
    }
    test_uris();
    test_structure();
    test_geometry();
    test_lights();
    test_textures();
    test_glb();
    nftw(tmpdir, rm_one, 16, FTW_DEPTH | FTW_PHYS);
    pool_free();

    scenes_dir = check_scenes_dir();
    if (scenes_dir)
        test_scenes(scenes_dir);
    return check_summary("test_gltf");
}
