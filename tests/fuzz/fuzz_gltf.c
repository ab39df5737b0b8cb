/*
 * fuzz_gltf.c - the glTF loader and validator (elm_gltf_load) on .gltf and
 * .glb bytes (the loader tells them apart by the "glTF" magic).
 *
 * The input becomes <tmp>/asset/in.gltf; the asset folder also holds files
 * its URIs may name (see gltf.dict): a.bin (a 60-byte buffer: 3 positions,
 * 3 u16 indices, a sparse index and value, like test_gltf's tri.bin), t.png
 * (2x2 RGBA), a directory d, a FIFO p, and s.bin, a symlink to a file
 * outside the asset folder. Limits are small (1 MiB files, 256 Ki vertices,
 * 1 Mi indices, 1024^2 and 4 MiB of textures, a 64 MiB memory budget, 4096
 * instances) so that inputs declaring large sizes hit them quickly; the
 * code paths are those of the defaults.
 *
 * A loaded scene is then checked against what elm_gltf_load promises
 * (formats.h, elm.h): it validates, every index is below its primitive's
 * vertex count, every number is finite, textures and images refer to what
 * exists, and the bake parameters of each light resolve or fail cleanly.
 * Every array is read end to end, so ASan sees any short allocation.
 * Every file the loader reports reading (desc.file_fn) must lie in the
 * asset folder, and the same bytes loaded from memory (as from stdin, with
 * the folder as asset_root) must give the same verdict and scene digest.
 */
#define FUZZ_NAME "gltf"
/* The replay also runs elm's own sample and every .gltf/.glb of the
 * third-party scenes (their bytes only: external files are not beside the
 * copy, so those loads stop at the first missing buffer or image). */
#ifndef ELM_LIBFUZZER
#define FUZZ_REPLAY_EXTRA() replay_extra()
static void replay_extra(void);
#endif
#include <math.h>

#include "../../formats/formats.h"
#include "fuzz.h"

static char asset_dir[512], in_path[600];

/* The first float of secret.bin, outside the asset folder: no loaded
 * position may hold it. */
#define SECRET_VALUE 1234567.125f

/* One stored-deflate PNG (2x2 RGBA8), built here. */
static uint32_t crc32_png(uint32_t crc, const uint8_t *p, size_t n)
{
    crc = ~crc;
    for (size_t i = 0; i < n; i++) {
        crc ^= p[i];
        for (int k = 0; k < 8; k++)
            crc = (crc & 1) ? 0xEDB88320u ^ (crc >> 1) : crc >> 1;
    }
    return ~crc;
}

static void put_be32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v >> 24); p[1] = (uint8_t)(v >> 16); p[2] = (uint8_t)(v >> 8); p[3] = (uint8_t)v;
}

static size_t chunk(uint8_t *out, const char *type, const uint8_t *data, uint32_t len)
{
    put_be32(out, len);
    memcpy(out + 4, type, 4);
    if (len)
        memcpy(out + 8, data, len);
    put_be32(out + 8 + len, crc32_png(0, out + 4, 4 + (size_t)len));
    return 12 + (size_t)len;
}

static size_t tiny_png(uint8_t *out)
{
    static const uint8_t raw[18] = { 0, 255, 0, 0, 255, 0, 255, 0, 255,
                                     0, 0, 0, 255, 255, 200, 100, 50, 128 };
    static const uint8_t ihdr[13] = { 0, 0, 0, 2, 0, 0, 0, 2, 8, 6, 0, 0, 0 };
    uint8_t z[64];
    size_t zn = 0;
    z[zn++] = 0x78; z[zn++] = 0x01; z[zn++] = 0x01;
    z[zn++] = sizeof raw; z[zn++] = 0; z[zn++] = (uint8_t)~sizeof raw; z[zn++] = 0xff;
    memcpy(z + zn, raw, sizeof raw);
    zn += sizeof raw;
    uint32_t a = 1, b = 0;
    for (size_t i = 0; i < sizeof raw; i++) {
        a = (a + raw[i]) % 65521;
        b = (b + a) % 65521;
    }
    put_be32(z + zn, (b << 16) | a);
    zn += 4;
    size_t o = 0;
    memcpy(out, "\x89PNG\r\n\x1a\n", 8);
    o = 8;
    o += chunk(out + o, "IHDR", ihdr, 13);
    o += chunk(out + o, "IDAT", z, (uint32_t)zn);
    o += chunk(out + o, "IEND", NULL, 0);
    return o;
}

static void setup(void)
{
    if (asset_dir[0])
        return;
    char p[700];
    fuzz_path(asset_dir, sizeof asset_dir, "asset");
    FUZZ_ASSERT(mkdir(asset_dir, 0700) == 0);
    snprintf(in_path, sizeof in_path, "%s/in.gltf", asset_dir);

    float pos[9] = { 0, 0, 0, 1, 0, 0, 0, 1, 0 };
    uint16_t idx[4] = { 0, 1, 2, 0 };
    uint16_t sparse_index = 1;
    float val[3] = { 5, 6, 7 };
    uint8_t bin[60];
    memset(bin, 0, sizeof bin);
    memcpy(bin, pos, 36);
    memcpy(bin + 36, idx, 8);
    memcpy(bin + 44, &sparse_index, 2);
    memcpy(bin + 48, val, 12);
    snprintf(p, sizeof p, "%s/a.bin", asset_dir);
    fuzz_write(p, bin, sizeof bin);

    uint8_t png[128];
    size_t n = tiny_png(png);
    snprintf(p, sizeof p, "%s/t.png", asset_dir);
    fuzz_write(p, png, n);

    snprintf(p, sizeof p, "%s/d", asset_dir);
    FUZZ_ASSERT(mkdir(p, 0700) == 0);
    snprintf(p, sizeof p, "%s/p", asset_dir);
    FUZZ_ASSERT(mkfifo(p, 0600) == 0);
    /* outside the asset folder: must never be read */
    char secret[600];
    fuzz_path(secret, sizeof secret, "secret.bin");
    float canary = SECRET_VALUE;
    memcpy(bin, &canary, 4);
    fuzz_write(secret, bin, sizeof bin);
    snprintf(p, sizeof p, "%s/s.bin", asset_dir);
    FUZZ_ASSERT(symlink("../secret.bin", p) == 0);
}

static void log_fn(void *user, int level, const char *msg)
{
    (void)user;
    FUZZ_ASSERT(level >= 0 && level <= 3);
    FUZZ_ASSERT(strlen(msg) < 4096);
}

static volatile double sink;

static void check_floats(const float *v, uint64_t n)
{
    double s = 0;
    for (uint64_t i = 0; i < n; i++) {
        FUZZ_ASSERT(isfinite(v[i]));
        s += v[i];
    }
    sink = s;
}

static void check_scene(const elm_scene *s)
{
    elm_error msg = { 0 };
    FUZZ_ASSERT(elm_scene_validate(s, &msg) == ELM_OK);
    for (uint32_t i = 0; i < s->image_count; i++) {
        const elm_image *im = &s->images[i];
        FUZZ_ASSERT(im->width && im->height && im->pixels);
        FUZZ_ASSERT(im->width <= 1024 && im->height <= 1024);
        unsigned sum = 0;
        for (size_t k = 0; k < (size_t)im->width * im->height * 4; k++)
            sum += im->pixels[k];
        sink = sum;
    }
    for (uint32_t i = 0; i < s->texture_count; i++)
        FUZZ_ASSERT(s->textures[i].image < s->image_count);
    for (uint32_t i = 0; i < s->material_count; i++) {
        const elm_material *m = &s->materials[i];
        FUZZ_ASSERT(m->name != NULL);
        FUZZ_ASSERT(m->base_color_texture.texture < (int32_t)s->texture_count);
        FUZZ_ASSERT(m->emissive_texture.texture < (int32_t)s->texture_count);
        FUZZ_ASSERT(m->base_color_texture.texcoord < 2 && m->emissive_texture.texcoord < 2);
        check_floats(m->base_color, 4);
        check_floats(m->emissive, 3);
        check_floats(m->base_color_texture.transform, 6);
    }
    for (uint32_t i = 0; i < s->mesh_count; i++) {
        const elm_mesh *m = &s->meshes[i];
        FUZZ_ASSERT(m->name != NULL);
        for (uint32_t p = 0; p < m->primitive_count; p++) {
            const elm_primitive *pr = &m->primitives[p];
            FUZZ_ASSERT(pr->positions && pr->normals && pr->indices);
            FUZZ_ASSERT(pr->index_count % 3 == 0);
            FUZZ_ASSERT(pr->material < (int32_t)s->material_count);
            check_floats(pr->positions, 3 * (uint64_t)pr->vertex_count);
            for (uint64_t k = 0; k < 3 * (uint64_t)pr->vertex_count; k++)
                FUZZ_ASSERT(pr->positions[k] != SECRET_VALUE);
            check_floats(pr->normals, 3 * (uint64_t)pr->vertex_count);
            for (int t = 0; t < 2; t++)
                if (pr->texcoords[t])
                    check_floats(pr->texcoords[t], 2 * (uint64_t)pr->vertex_count);
            if (pr->colors)
                check_floats(pr->colors, 4 * (uint64_t)pr->vertex_count);
            for (uint32_t k = 0; k < pr->index_count; k++)
                FUZZ_ASSERT(pr->indices[k] < pr->vertex_count);
            check_floats(pr->bounds_min, 3);
            check_floats(pr->bounds_max, 3);
        }
    }
    FUZZ_ASSERT(s->instance_count <= 4096);             /* limits.max_instances */
    for (uint32_t i = 0; i < s->instance_count; i++) {
        FUZZ_ASSERT(s->instances[i].mesh < s->mesh_count);
        for (int k = 0; k < 16; k++)
            FUZZ_ASSERT(isfinite(s->instances[i].world[k]));
    }
    for (uint32_t i = 0; i < s->camera_count; i++)
        FUZZ_ASSERT(s->cameras[i].name != NULL);
    double lo[3], hi[3];
    elm_scene_bounds(s, lo, hi);
    sink = (double)elm_scene_triangle_count(s);
    elm_log log = { log_fn, NULL };
    for (uint32_t i = 0; i < s->light_count; i++) {
        const elm_light *l = &s->lights[i];
        FUZZ_ASSERT(l->name != NULL);
        for (uint32_t k = 0; k < i; k++)
            FUZZ_ASSERT(strcmp(l->name, s->lights[k].name) != 0);
        elm_bake_desc d;
        memset(&d, 0, sizeof d);
        d.resolution = 64;
        elm_bake_params bp;
        elm_bake_params_resolve(s, l, &d, &log, &bp);
    }
}

/* Every file the loader reads (desc.file_fn) must lie in the asset folder. */
static char real_asset[4096];

static void file_fn(void *user, const char *path)
{
    (void)user;
    size_t n = strlen(real_asset);
    FUZZ_ASSERT(strncmp(path, real_asset, n) == 0 && path[n] == '/');
    FUZZ_ASSERT(strstr(path, "secret") == NULL);
}

static elm_status load(elm_gltf_desc *d, const char *what, char *digest_out)
{
    elm_scene *scene = NULL;
    elm_error err = { 0 };
    err.message[0] = 0;
    elm_status st = elm_gltf_load(d, &scene, &err);
    if (st == ELM_OK) {
        FUZZ_ASSERT(scene != NULL);
        check_scene(scene);
        if (digest_out)
            memcpy(digest_out, scene->digest, sizeof scene->digest);
        elm_scene_destroy(scene);
    } else {
        FUZZ_ASSERT(scene == NULL);
        if (!err.message[0] || strncmp(err.message, d->path, strlen(d->path)) != 0) {   /* every failure says why, naming the file */
            fprintf(stderr, "%s load: status %d, message '%s'\n", what, (int)st, err.message);
            FUZZ_ASSERT(0);
        }
    }
    return st;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    setup();
    if (!real_asset[0])
        FUZZ_ASSERT(realpath(asset_dir, real_asset) != NULL);
    fuzz_write(in_path, data, size);
    elm_gltf_desc d;
    memset(&d, 0, sizeof d);
    d.path = in_path;
    d.limits.max_file_bytes = 1 << 20;
    d.limits.max_json_depth = 64;
    d.limits.max_vertices = 1 << 18;
    d.limits.max_indices = 1 << 20;
    d.limits.max_texture_dim = 1024;
    d.limits.max_texture_bytes = 4 << 20;
    d.limits.max_memory_bytes = 64 << 20;
    d.limits.max_instances = 4096;
    d.log.fn = log_fn;
    d.file_fn = file_fn;
    char dig_file[17] = "", dig_mem[17] = "";
    elm_status st = load(&d, "file", dig_file);

    /* the same bytes from memory (as from stdin) with the folder as the
     * asset root: the same verdict and the same scene digest */
    d.data = size ? data : (const void *)"";
    d.data_size = size;
    d.asset_root = asset_dir;
    elm_status st2 = load(&d, "memory", dig_mem);
    if (st2 != st || strcmp(dig_file, dig_mem) != 0) {
        fprintf(stderr, "file load: status %d digest %s; memory load: status %d digest %s\n", (int)st, dig_file,
                (int)st2, dig_mem);
        FUZZ_ASSERT(0);
    }

    /* another scene of the file, to walk pick_scene's other branch */
    if (size && (data[0] & 1)) {
        d.scene_index = 1;
        d.set_scene_index = 1;
        load(&d, "scene 1", NULL);
    }
    return 0;
}

#ifndef ELM_LIBFUZZER
static void replay_extra(void)
{
    static const char *const exts[] = { ".gltf", ".glb", NULL };
    char buf[1024];
    replay_tree_("samples", exts, 1 << 20);
    replay_tree_(replay_scenes_dir_(buf, sizeof buf), exts, 1 << 20);
}
#endif
