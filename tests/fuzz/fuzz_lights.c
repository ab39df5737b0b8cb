/*
 * fuzz_lights.c - the light definition parser (elm_lights_file_apply) on a
 * small scene, then what elm-bake does next with its result: the scene
 * still validates (or the file was refused), and every light's bake
 * parameters resolve or fail cleanly.
 *
 * The scene: a 2x2 plane and three lights, "Key" (spot), "Lamp" (point)
 * and "Sun" (directional), so entries can both override and add.
 * Next to the light file, in the fuzzer's own folder: the textures
 * "c.png" (4x4 grey, also for cube faces) and "r.png" (4x2, no cube
 * face), so "texture" entries load (tests/fuzz/lights.dict names them);
 * the loader reads nothing outside the light file's folder.
 */
#define FUZZ_NAME "lights"
#include <math.h>

#include "../../formats/formats.h"
#include "fuzz.h"

static char in_path[600];

static void write_png(const char *name, uint32_t w, uint32_t h)
{
    char path[700];
    uint8_t px[16];
    for (int i = 0; i < 16; i++)
        px[i] = (uint8_t)(i * 17);
    fuzz_path(path, sizeof path, name);
    int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
    elm_error err = { 0 };
    FUZZ_ASSERT(fd >= 0);
    elm_gray_png_desc gd = { .pixels = px, .width = w, .height = h };
    FUZZ_ASSERT(elm_gray_png_write_fd(fd, &gd, &err) == ELM_OK);
    close(fd);
}

static void log_fn(void *user, int level, const char *msg)
{
    (void)user;
    FUZZ_ASSERT(level >= 0 && level <= 3);
    FUZZ_ASSERT(strlen(msg) < 4096);
}

static elm_light *add_light(elm_scene *s, elm_light_type type, const char *name,
                            double x, double y, double z)
{
    elm_light *l = &s->lights[s->light_count++];
    memset(l, 0, sizeof *l);
    l->name = elm_scene_strdup(name);
    FUZZ_ASSERT(l->name != NULL);
    l->type = type;
    l->color[0] = l->color[1] = l->color[2] = 1;
    l->intensity = 10;
    l->position[0] = x; l->position[1] = y; l->position[2] = z;
    l->direction[1] = -1;          /* looking down */
    l->up[2] = -1;
    l->outer_cone = 0.6f;
    l->inner_cone = 0.3f;
    return l;
}

static elm_scene *make_scene(void)
{
    elm_scene *s = NULL;
    FUZZ_ASSERT(elm_scene_create(&s) == ELM_OK);
    s->meshes = calloc(1, sizeof *s->meshes);
    s->instances = calloc(1, sizeof *s->instances);
    s->lights = calloc(3, sizeof *s->lights);
    FUZZ_ASSERT(s->meshes && s->instances && s->lights);
    elm_mesh *m = &s->meshes[0];
    s->mesh_count = 1;
    m->name = elm_scene_strdup("plane");
    m->primitive_count = 1;
    m->primitives = calloc(1, sizeof *m->primitives);
    FUZZ_ASSERT(m->name && m->primitives);
    elm_primitive *p = m->primitives;
    static const float v[12] = { -1, 0, -1, -1, 0, 1, 1, 0, 1, 1, 0, -1 };
    static const uint32_t idx[6] = { 0, 1, 2, 0, 2, 3 };
    p->vertex_count = 4;
    p->positions = malloc(sizeof v);
    p->normals = calloc(12, sizeof(float));
    p->index_count = 6;
    p->indices = malloc(sizeof idx);
    FUZZ_ASSERT(p->positions && p->normals && p->indices);
    memcpy(p->positions, v, sizeof v);
    memcpy(p->indices, idx, sizeof idx);
    for (int i = 0; i < 4; i++)
        p->normals[3 * i + 1] = 1;
    p->material = -1;
    p->bounds_min[0] = -1; p->bounds_min[1] = 0; p->bounds_min[2] = -1;
    p->bounds_max[0] = 1; p->bounds_max[1] = 0; p->bounds_max[2] = 1;
    s->instance_count = 1;
    s->instances[0].mesh = 0;
    elm_mat4_identity(s->instances[0].world);
    s->instances[0].node_name = elm_scene_strdup("node");
    add_light(s, ELM_LIGHT_SPOT, "Key", 0, 3, 0);
    add_light(s, ELM_LIGHT_POINT, "Lamp", 0.5, 1, 0.5);
    add_light(s, ELM_LIGHT_DIRECTIONAL, "Sun", 0, 0, 0);
    return s;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (!in_path[0]) {
        fuzz_path(in_path, sizeof in_path, "lights.json");
        write_png("c.png", 4, 4);
        write_png("r.png", 4, 2);
    }
    fuzz_write(in_path, data, size);
    elm_scene *s = make_scene();
    elm_error msg = { 0 };
    FUZZ_ASSERT(elm_scene_validate(s, &msg) == ELM_OK);
    elm_limits lim;
    memset(&lim, 0, sizeof lim);
    lim.max_file_bytes = 1 << 20;
    elm_light_def *defs = NULL;
    elm_error err = { 0 };
    err.message[0] = 0;
    uint32_t before = s->light_count;
    elm_status st = elm_lights_file_apply(in_path, &lim, s, (size & 1) ? NULL : &defs, &err);
    if (st != ELM_OK) {
        FUZZ_ASSERT(defs == NULL);
        FUZZ_ASSERT(err.message[0] != 0);
        FUZZ_ASSERT(strncmp(err.message, in_path, strlen(in_path)) == 0);
        FUZZ_ASSERT(s->light_count == before);                 /* nothing half-applied */
        FUZZ_ASSERT(elm_scene_validate(s, &msg) == ELM_OK);
    } else {
        FUZZ_ASSERT(s->light_count >= before);
        FUZZ_ASSERT(elm_scene_validate(s, &msg) == ELM_OK);
        elm_log log = { log_fn, NULL };
        for (uint32_t i = 0; i < s->light_count; i++) {
            const elm_light *l = &s->lights[i];
            FUZZ_ASSERT(l->name != NULL);
            FUZZ_ASSERT(!l->cookie || l->cookie_name != NULL);
            for (uint32_t k = 0; k < i; k++)
                FUZZ_ASSERT(strcmp(l->name, s->lights[k].name) != 0);
            elm_bake_desc d;
            memset(&d, 0, sizeof d);
            if (defs) {
                FUZZ_ASSERT(defs[i].light.name == l->name);
                FUZZ_ASSERT(defs[i].format >= ELM_FORMAT_DEFAULT && defs[i].format <= ELM_FORMAT_PNG16);
                d = defs[i].bake;
                FUZZ_ASSERT(d.resolution <= 16384);
            }
            if (d.resolution > 64)
                d.resolution = 64;      /* resolving only: the size does not matter */
            elm_bake_params bp;
            if (elm_bake_params_resolve(s, l, &d, &log, &bp) == ELM_OK) {
                FUZZ_ASSERT(bp.resolution >= 1 && bp.resolution <= 16384);
                FUZZ_ASSERT(bp.layout == ELM_LAYOUT_SINGLE || bp.layout == ELM_LAYOUT_CUBE);
                /* orthographic (directional) maps may start at the eye */
                int finite = isfinite(bp.clip_near) && isfinite(bp.clip_far) &&
                             (bp.orthographic ? bp.clip_near >= 0 : bp.clip_near > 0) && bp.clip_far > bp.clip_near;
                for (int k = 0; k < 16; k++)
                    finite = finite && isfinite(bp.view[k]) && isfinite(bp.proj[k]);
                /* a light far out, or near/far planes that large, used to
                 * resolve to infinite planes (fixed in formats/lights.c:
                 * coordinates and planes within float range; regression
                 * tests/fuzz/regress/lights/spot-at-1e308.json) */
                if (!finite) {
                    fprintf(stderr, "light %u \"%s\": non-finite bake parameters: clip %g..%g\n", i, l->name,
                            bp.clip_near, bp.clip_far);
                    FUZZ_ASSERT(0);
                }
            }
        }
    }
    free(defs);
    elm_scene_destroy(s);
    return 0;
}
