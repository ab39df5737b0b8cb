/* test_job.c - the elm_job layer (formats/job.h) on samples/room.gltf:
 * errors name their file, file names follow elm-bake's rule, maps written
 * by a job read back as belonging to it (and not to a changed scene), the
 * memory limit holds before rendering, failed writes leave nothing, and
 * the final pass through a job gives light only where the maps do. */
#include <dirent.h>
#include <stdint.h>
#include <stdlib.h>
#include <unistd.h>

#include "../../formats/job.h"
#include "check.h"

#define SCENE "samples/room.gltf"

static char tmp[64];

static void write_text(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    if (!f) { CHECK_MSG(0, "cannot write %s", path); return; }
    fputs(text, f);
    fclose(f);
}

static int dir_entries(const char *path)
{
    DIR *d = opendir(path);
    if (!d)
        return -1;
    int n = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL)
        n += strcmp(e->d_name, ".") != 0 && strcmp(e->d_name, "..") != 0;
    closedir(d);
    return n;
}

static void test_errors(void)
{
    elm_error err = { 0 };
    elm_job *job = (elm_job *)&job;
    elm_job_desc d = { .scene_path = "samples/no-such.gltf" };
    CHECK(elm_job_open(&d, &job, &err) == ELM_ERR_IO);
    CHECK(job == NULL);
    CHECK_MSG(strstr(err.message, "no-such.gltf") != NULL, "%s", err.message);
    CHECK(elm_job_open(NULL, &job, &err) == ELM_ERR_INVALID_ARGUMENT);
    CHECK(elm_job_open(&d, NULL, NULL) == ELM_ERR_INVALID_ARGUMENT);

    char lf[128];
    snprintf(lf, sizeof lf, "%s/bad.json", tmp);
    write_text(lf, "{ \"lights\": [ { \"name\": \"Spot\", \"intensty\": 3 } ] }\n");
    elm_job_desc d2 = { .scene_path = SCENE, .lights_path = lf };
    CHECK(elm_job_open(&d2, &job, &err) == ELM_ERR_INVALID_SCENE);
    CHECK_MSG(strstr(err.message, "bad.json:1:") && strstr(err.message, "intensty"), "%s", err.message);

    /* impossible bake settings name the light */
    elm_job_desc d3 = { .scene_path = SCENE, .bake = { .near_plane = 5, .far_plane = 1 } };
    CHECK(elm_job_open(&d3, &job, &err) == ELM_ERR_INVALID_ARGUMENT);
    CHECK_MSG(strstr(err.message, "light \"") != NULL, "%s", err.message);
    elm_job_close(NULL);
}

static void test_names(void)
{
    char a[128];
    elm_file_name_safe("a/b c", a, sizeof a);
    CHECK(strcmp(a, "a_b_c") == 0);
    elm_file_name_safe(".hidden", a, sizeof a);
    CHECK(strcmp(a, "_hidden") == 0);
    elm_file_name_safe("", a, sizeof a);
    CHECK(strcmp(a, "light") == 0);
    elm_file_name_safe("abcdef", a, 4);
    CHECK(strcmp(a, "abc") == 0);
    CHECK(strcmp(elm_light_type_name(ELM_LIGHT_SPOT), "spot") == 0);
    CHECK(strcmp(elm_light_type_name((elm_light_type)42), "none") == 0);

    /* lights whose names clash once made safe, case-insensitively */
    char lf[128];
    elm_error err = { 0 };
    snprintf(lf, sizeof lf, "%s/names.json", tmp);
    write_text(lf, "{ \"lights\": [\n"
                   " { \"name\": \"a/b\", \"type\": \"point\", \"position\": [0, 1, 0] },\n"
                   " { \"name\": \"a_b\", \"type\": \"point\", \"position\": [0, 1, 0] },\n"
                   " { \"name\": \"A?B\", \"type\": \"point\", \"position\": [0, 1, 0],\n"
                   "   \"bake\": { \"format\": \"png8\" } } ] }\n");
    elm_job_desc d = { .scene_path = SCENE, .lights_path = lf };
    elm_job *job = NULL;
    CHECK_MSG(elm_job_open(&d, &job, &err) == ELM_OK, "%s", err.message);
    if (!job)
        return;
    CHECK(elm_job_light_count(job) == 5);
    int i1 = elm_job_find_light(job, "a/b"), i2 = elm_job_find_light(job, "a_b"), i3 = elm_job_find_light(job, "A?B");
    CHECK(i1 >= 0 && i2 >= 0 && i3 >= 0);
    CHECK(elm_job_find_light(job, "nope") == -1);
    if (i1 >= 0 && i2 >= 0 && i3 >= 0) {
        CHECK_MSG(strcmp(elm_job_file_name(job, (uint32_t)i1), "a_b.exr") == 0, "%s", elm_job_file_name(job, (uint32_t)i1));
        CHECK_MSG(strcmp(elm_job_file_name(job, (uint32_t)i2), "a_b-2.exr") == 0, "%s", elm_job_file_name(job, (uint32_t)i2));
        /* another extension, still a clash case-insensitively? no: A_B.png differs from a_b.exr */
        CHECK_MSG(strcmp(elm_job_file_name(job, (uint32_t)i3), "A_B.png") == 0, "%s", elm_job_file_name(job, (uint32_t)i3));
        CHECK(elm_job_format(job, (uint32_t)i3) == ELM_FORMAT_PNG8);
        CHECK(elm_job_params(job, (uint32_t)i3)->depth_bits == 8);
    }
    CHECK(elm_job_file_name(job, 99) == NULL && elm_job_params(job, 99) == NULL && elm_job_digest(job, 99) == NULL);
    elm_job_close(job);
}

static void test_bake_read_apply(void)
{
    elm_error err = { 0 };
    elm_job_desc d = { .scene_path = SCENE, .bake = { .resolution = 64 }, .threads = 1 };
    elm_job *job = NULL;
    CHECK_MSG(elm_job_open(&d, &job, &err) == ELM_OK, "%s", err.message);
    if (!job)
        return;
    int spot = elm_job_find_light(job, "Spot"), bulb = elm_job_find_light(job, "Bulb");
    CHECK(spot >= 0 && bulb >= 0);
    if (spot < 0 || bulb < 0) {
        elm_job_close(job);
        return;
    }
    CHECK(elm_job_params(job, (uint32_t)spot)->resolution == 64);
    CHECK(elm_job_params(job, (uint32_t)bulb)->layout == ELM_LAYOUT_CUBE);
    CHECK(strcmp(elm_job_file_name(job, (uint32_t)spot), "Spot.exr") == 0);
    char dg[17];
    elm_digest_compute(elm_job_scene(job), &elm_job_scene(job)->lights[spot], elm_job_params(job, (uint32_t)spot), dg);
    CHECK(strcmp(dg, elm_job_digest(job, (uint32_t)spot)) == 0 && strlen(dg) == 16);

    char paths[2][256];
    int idx[2] = { spot, bulb };
    for (int k = 0; k < 2; k++) {
        snprintf(paths[k], sizeof paths[k], "%s/%s", tmp, elm_job_file_name(job, (uint32_t)idx[k]));
        CHECK_MSG(elm_job_bake_file(job, (uint32_t)idx[k], paths[k], &err) == ELM_OK, "%s", err.message);
    }
    elm_map *maps[2] = { NULL, NULL };
    for (int k = 0; k < 2; k++) {
        int li = -2;
        CHECK_MSG(elm_job_read_map(job, paths[k], &maps[k], &li, &err) == ELM_OK, "%s", err.message);
        CHECK_MSG(li == idx[k], "%s: light %d, expected %d (%s)", paths[k], li, idx[k], err.message);
    }
    if (maps[0])
        CHECK(maps[0]->width == 64 && maps[0]->height == 64 && maps[0]->layout == ELM_LAYOUT_SINGLE);
    if (maps[1])
        CHECK(maps[1]->width == 64 && maps[1]->height == 6 * 64);

    /* a changed light: the map no longer belongs */
    char lf[128];
    snprintf(lf, sizeof lf, "%s/brighter.json", tmp);
    write_text(lf, "{ \"lights\": [ { \"name\": \"Spot\", \"intensity\": 1234 } ] }\n");
    elm_job_desc d2 = { .scene_path = SCENE, .lights_path = lf };
    elm_job *job2 = NULL;
    CHECK_MSG(elm_job_open(&d2, &job2, &err) == ELM_OK, "%s", err.message);
    if (job2) {
        elm_map *m = NULL;
        int li = 7;
        CHECK(elm_job_read_map(job2, paths[0], &m, &li, &err) == ELM_OK);
        CHECK_MSG(li == -1 && strstr(err.message, "elm:inputDigest does not match"), "%d %s", li, err.message);
        CHECK(m != NULL);
        elm_map_destroy(m);
        elm_job_close(job2);
    }

    /* the memory limit, before anything renders */
    elm_job_desc d3 = { .scene_path = SCENE, .bake = { .resolution = 4096 }, .limits = { .max_memory_bytes = 1 << 26 } };
    elm_job *job3 = NULL;
    CHECK_MSG(elm_job_open(&d3, &job3, &err) == ELM_OK, "%s", err.message);
    if (job3) {
        elm_map *m = (elm_map *)&m;
        CHECK(elm_job_bake(job3, 0, NULL, &m, &err) == ELM_ERR_LIMIT);
        CHECK(m == NULL);
        CHECK_MSG(strstr(err.message, "over the memory limit") != NULL, "%s", err.message);
        elm_job_close(job3);
    }

    /* a write into a missing directory fails and leaves nothing */
    char bad[256];
    snprintf(bad, sizeof bad, "%s/missing/x.exr", tmp);
    int before = dir_entries(tmp);
    CHECK(elm_job_bake_file(job, (uint32_t)spot, bad, &err) == ELM_ERR_IO);
    CHECK_MSG(strstr(err.message, "missing") != NULL, "%s", err.message);
    CHECK(dir_entries(tmp) == before);

    /* the final pass through the job: camera 0 */
    uint32_t h = 0;
    CHECK(elm_job_apply_camera(job, &(elm_job_camera_desc){ .width = 96 }, NULL, &h, &err) == ELM_OK);
    CHECK(h >= 1 && h <= 96 * 4);
    CHECK(elm_job_apply_camera(job, &(elm_job_camera_desc){ .camera = 99, .width = 96 }, NULL, &h, &err) ==
          ELM_ERR_INVALID_ARGUMENT);
    CHECK(elm_job_apply_camera(job, NULL, NULL, &h, &err) == ELM_ERR_INVALID_ARGUMENT);
    float *none = calloc((size_t)96 * h * 4, sizeof *none), *lit = calloc((size_t)96 * h * 4, sizeof *lit);
    if (none && lit && maps[0] && maps[1]) {
        const elm_map *mp[2] = { maps[0], maps[1] };
        CHECK_MSG(elm_job_apply_camera(job, &(elm_job_camera_desc){ .width = 96, .height = h }, none, NULL, &err) == ELM_OK, "%s", err.message);
        elm_job_camera_desc lit_desc = { .width = 96, .height = h, .maps = mp, .map_count = 2 };
        CHECK_MSG(elm_job_apply_camera(job, &lit_desc, lit, NULL, &err) == ELM_OK, "%s", err.message);
        size_t geometry = 0, lit_px = 0, rgb_without_maps = 0;
        for (size_t i = 0; i < (size_t)96 * h; i++) {
            geometry += none[4 * i + 3] == 1.0f;
            rgb_without_maps += none[4 * i] != 0 || none[4 * i + 1] != 0 || none[4 * i + 2] != 0;
            lit_px += lit[4 * i] > 0 || lit[4 * i + 1] > 0 || lit[4 * i + 2] > 0;
        }
        /* the room fills the camera's view; with no maps (base none) there
         * is no light at all, with both maps most of the room is lit */
        CHECK_MSG(geometry > (size_t)96 * h / 2, "%zu of %zu pixels show geometry", geometry, (size_t)96 * h);
        CHECK(rgb_without_maps == 0);
        CHECK_MSG(lit_px > geometry / 2 && lit_px <= geometry, "%zu lit of %zu", lit_px, geometry);
    }
    free(none);
    free(lit);
    elm_map_destroy(maps[0]);
    elm_map_destroy(maps[1]);
    for (int k = 0; k < 2; k++)
        unlink(paths[k]);
    elm_job_close(job);
}

int main(void)
{
    snprintf(tmp, sizeof tmp, "/tmp/elm-test-job.XXXXXX");
    if (!mkdtemp(tmp)) {
        perror("mkdtemp");
        return 1;
    }
    test_errors();
    test_names();
    test_bake_read_apply();
    char p[160];
    const char *files[] = { "bad.json", "names.json", "brighter.json" };
    for (size_t i = 0; i < sizeof files / sizeof files[0]; i++) {
        snprintf(p, sizeof p, "%s/%s", tmp, files[i]);
        unlink(p);
    }
    CHECK_MSG(rmdir(tmp) == 0, "%s: left files behind", tmp);
    return check_summary("test_job");
}
