/*
 * fuzz_apply.c - elm-apply's whole read path from one input: a scene, its
 * buffer, a light definition file and up to four ELM maps, then what
 * elm-apply does with them (cli/elm-apply.c): the scene loads, the light
 * file applies to it, the scene is validated and held to the run's memory
 * budget with its OpenGL copies (elm_memory_scene), every map reads within
 * what the scene and the maps before it left of that budget, each map is matched with a light of the scene by
 * name and type, and the maps that match are composited into a 16x12 image
 * from the scene's first camera (or a fixed eye), on the CPU and llvmpipe.
 *
 * The input is a container of parts separated by the 8 bytes "\n%%elm%\n":
 *   part 0  the scene (scene.glb if it starts with "glTF", else scene.gltf)
 *   part 1  a.bin, the file an external buffer may name (may be empty)
 *   part 2  the light definition file (lights.json; empty: none)
 *   part 3+ ELM maps (map0.elm .. map3.elm; more parts are ignored)
 * Seeds (tests/fuzz/corpus/apply/) are elm's own scene, light file and
 * maps put together by tests/fuzz/apply-seeds.sh.
 *
 * Checks, beyond no crash and no sanitizer report: every refusal carries a
 * message, a map that reads is one elm_final_pass_render accepts (it must
 * not answer ELM_ERR_INVALID_ARGUMENT), and the image is finite.
 */
#define FUZZ_NAME "apply"
#include <math.h>

#include "../../formats/formats.h"
#include "fuzz.h"

#define SEP "\n%%elm%\n"
#define SEP_LEN 8
#define MAX_MAPS 4
#define IMG_W 16
#define IMG_H 12

static void log_fn(void *user, int level, const char *msg)
{
    (void)user;
    FUZZ_ASSERT(level >= 0 && level <= 3);
    FUZZ_ASSERT(strlen(msg) < 8192);
}

static const uint8_t *find_sep(const uint8_t *p, const uint8_t *end)
{
    while (end - p >= SEP_LEN) {
        const uint8_t *q = memchr(p, SEP[0], (size_t)(end - p - SEP_LEN + 1));
        if (!q)
            return NULL;
        if (memcmp(q, SEP, SEP_LEN) == 0)
            return q;
        p = q + 1;
    }
    return NULL;
}

static elm_context *ctx;
static int ctx_failed;

/* The composite, as elm-apply does it, with the maps that matched. */
static elm_status composite(const elm_scene *scene, const elm_map *const *maps, uint32_t n)
{
    if (!ctx && !ctx_failed) {
        elm_context_desc cd;
        memset(&cd, 0, sizeof cd);
        if (elm_context_create(&cd, &ctx) != ELM_OK)
            ctx_failed = 1;         /* no OpenGL here: the read path alone */
    }
    if (!ctx)
        return ELM_ERR_UNSUPPORTED;
    elm_apply_desc d;
    memset(&d, 0, sizeof d);
    d.width = IMG_W;
    d.height = IMG_H;
    d.base = ELM_BASE_AMBIENT;
    d.ambient[0] = d.ambient[1] = d.ambient[2] = 0.1f;
    d.filter = ELM_SHADOW_PCF;
    d.pcf_radius = 1;
    d.threads = 1;
    d.log.fn = log_fn;
    int have_cam = 0;
    if (scene->camera_count)
        have_cam = elm_camera_matrices(&scene->cameras[0], IMG_W, IMG_H, d.view, d.proj, NULL) == ELM_OK;
    if (!have_cam) {
        static const double eye[3] = { 0, 3, 4 }, dir[3] = { 0, -0.6, -0.8 }, up[3] = { 0, 1, 0 };
        elm_mat4_look_dir(eye, dir, up, d.view);
        elm_mat4_perspective(0.8, (double)IMG_W / IMG_H, 0.05, 0.0, d.proj);
    }
    static float px[IMG_W * IMG_H * 4];
    static uint8_t mask_bytes[MAX_MAPS][IMG_W * IMG_H];
    uint8_t *masks[MAX_MAPS];
    for (uint32_t i = 0; i < MAX_MAPS; i++)
        masks[i] = mask_bytes[i];
    elm_apply_stats stats;
    d.maps = maps;
    d.map_count = n;
    elm_status st = elm_apply_run(ctx, scene, &d, NULL, &stats, px, masks);
    FUZZ_ASSERT(st != ELM_ERR_INVALID_ARGUMENT);
    if (st != ELM_OK)
        return st;
    for (size_t i = 0; i < sizeof px / sizeof px[0]; i++)
        FUZZ_ASSERT(isfinite(px[i]));
    return ELM_OK;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const uint8_t *part[3 + MAX_MAPS];
    size_t len[3 + MAX_MAPS];
    int parts = 0;
    const uint8_t *p = data, *end = data + size;
    while (parts < 3 + MAX_MAPS) {
        const uint8_t *q = find_sep(p, end);
        part[parts] = p;
        len[parts] = (size_t)((q ? q : end) - p);
        parts++;
        if (!q)
            break;
        p = q + SEP_LEN;
    }
    if (parts < 1)
        return 0;

    char scene_path[600], bin_path[600], lights_path[600], map_path[MAX_MAPS][600];
    int glb = len[0] >= 4 && memcmp(part[0], "glTF", 4) == 0;
    fuzz_path(scene_path, sizeof scene_path, glb ? "scene.glb" : "scene.gltf");
    unlink(fuzz_path(bin_path, sizeof bin_path, glb ? "scene.gltf" : "scene.glb"));
    fuzz_write(scene_path, part[0], len[0]);
    fuzz_path(bin_path, sizeof bin_path, "a.bin");
    fuzz_write(bin_path, parts > 1 ? part[1] : (const uint8_t *)"", parts > 1 ? len[1] : 0);
    fuzz_path(lights_path, sizeof lights_path, "lights.json");

    /* elm-apply's limits, scaled down: small enough that a bomb is a finding */
    elm_limits lim;
    memset(&lim, 0, sizeof lim);
    lim.max_file_bytes = 4 << 20;
    lim.max_texture_dim = 512;
    lim.max_texture_bytes = 16 << 20;
    lim.max_memory_bytes = 64 << 20;
    lim.max_vertices = 1 << 16;
    lim.max_indices = 1 << 18;
    lim.max_instances = 1 << 12;

    elm_gltf_desc gd;
    memset(&gd, 0, sizeof gd);
    gd.path = scene_path;
    gd.limits = lim;
    gd.log.fn = log_fn;
    elm_scene *scene = NULL;
    elm_error err = { 0 };
    elm_status st = elm_gltf_load(&gd, &scene, &err);
    if (st != ELM_OK) {
        FUZZ_ASSERT(scene == NULL && err.message[0]);
        return 0;
    }
    FUZZ_ASSERT(scene != NULL);
    elm_light_def *defs = NULL;
    if (parts > 2 && len[2]) {
        fuzz_write(lights_path, part[2], len[2]);
        err.message[0] = 0;
        st = elm_lights_file_apply(lights_path, &lim, scene, &defs, &err);
        if (st != ELM_OK) {
            FUZZ_ASSERT(err.message[0]);
            elm_scene_destroy(scene);
            return 0;
        }
    }

    /* elm-apply refuses a scene the light file made invalid */
    err.message[0] = 0;
    if (elm_scene_validate(scene, &err) != ELM_OK) {
        FUZZ_ASSERT(err.message[0]);
        free(defs);
        elm_scene_destroy(scene);
        return 0;
    }
    /* the run's budget (elm-apply with --limit memory-bytes): the scene
     * with its OpenGL copies, then the maps as they are read */
    uint64_t run_need = elm_memory_scene(scene, 1);
    FUZZ_ASSERT(run_need >= elm_scene_geometry_bytes(scene));
    if (run_need > lim.max_memory_bytes) {
        free(defs);
        elm_scene_destroy(scene);
        return 0;
    }

    /* the maps, within one budget for all of them, as elm-apply reads them */
    elm_map *maps[MAX_MAPS] = { NULL };
    const elm_map *use[MAX_MAPS];
    uint32_t nuse = 0, nmaps = 0, nread = 0;
    uint64_t held = run_need;
    for (int i = 3; i < parts; i++, nmaps++) {
        elm_map_info mi;
        snprintf(map_path[nmaps], sizeof map_path[nmaps], "%s/map%u.elm", fuzz_dir(), nmaps);
        fuzz_write(map_path[nmaps], part[i], len[i]);
        elm_limits ml = lim;
        ml.max_memory_bytes = lim.max_memory_bytes > held ? lim.max_memory_bytes - held : 1;
        err.message[0] = 0;
        st = elm_map_read(map_path[nmaps], &ml, &maps[nmaps], &mi, &err);
        if (st != ELM_OK) {
            FUZZ_ASSERT(maps[nmaps] == NULL && err.message[0]);
            FUZZ_ASSERT(strncmp(err.message, map_path[nmaps], strlen(map_path[nmaps])) == 0);
            break;              /* elm-apply stops at the first bad map */
        }
        elm_map *m = maps[nmaps];
        nread++;
        FUZZ_ASSERT(memchr(mi.light_name, 0, sizeof mi.light_name) && memchr(mi.light_type, 0, sizeof mi.light_type) &&
                    memchr(mi.digest, 0, sizeof mi.digest));
        FUZZ_ASSERT(m->layout == ELM_LAYOUT_SINGLE ? m->height == m->width : m->height == 6 * m->width);
        FUZZ_ASSERT(m->far_plane > m->near_plane && m->near_plane >= 0 && !isnan(m->empty_value));
        held += (uint64_t)m->width * m->height * 16;
        FUZZ_ASSERT(held <= lim.max_memory_bytes);
        run_need += elm_memory_apply_map(m->width, m->height);
        if (run_need > lim.max_memory_bytes)
            break;              /* refused: over the run's budget */
        /* matched with the scene's light of that name and type */
        for (uint32_t k = 0; k < scene->light_count; k++) {
            const elm_light *l = &scene->lights[k];
            const char *tn = l->type == ELM_LIGHT_POINT ? "point" : l->type == ELM_LIGHT_SPOT ? "spot" : "directional";
            if (l->name && strcmp(l->name, mi.light_name) == 0 && strcmp(tn, mi.light_type) == 0) {
                use[nuse++] = m;
                break;
            }
        }
    }
    elm_status cst = nuse ? composite(scene, use, nuse) : ELM_OK;
    if (getenv("ELM_FUZZ_VERBOSE"))     /* to check what the seeds reach */
        fprintf(stderr, "fuzz_apply: %d parts, %u lights, %u maps read, %u matched, composite %s%s%s\n", parts,
                scene->light_count, nread, nuse, nuse ? elm_status_string(cst) : "not run", err.message[0] ? "; " : "", err.message);
    for (uint32_t i = 0; i < MAX_MAPS; i++)
        elm_map_destroy(maps[i]);
    free(defs);
    elm_scene_destroy(scene);
    return 0;
}
