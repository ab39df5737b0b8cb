/* bake-all - bakes every light of a glTF scene into DIR, one EXR (or, as
 * the light file says, PNG) per light, named as elm-bake -o DIR names them
 * and byte for byte the same files. A program that uses libelm (elm(3)).
 *
 * Build against an installed elm (the library is static, hence --static):
 *     cc -o bake-all bake-all.c $(pkg-config --cflags --libs --static elm)
 * Run:
 *     ./bake-all room.gltf out [lights.json]
 */
#include <stdio.h>
#include <elm/job.h>

int main(int argc, char **argv)
{
    elm_error err = { 0 };
    char path[4096];
    elm_job *job;
    if (argc < 3 || argc > 4)
        return fprintf(stderr, "usage: bake-all SCENE DIR [LIGHTS]\n"), 2;
    elm_job_desc desc = { .scene_path = argv[1], .lights_path = argc > 3 ? argv[3] : NULL };
    if (elm_job_open(&desc, &job, &err) != ELM_OK)
        return fprintf(stderr, "bake-all: %s\n", err.message), 1;
    int rc = elm_job_light_count(job) ? 0 : fprintf(stderr, "bake-all: %s: no lights\n", argv[1]) > 0;
    for (uint32_t i = 0; i < elm_job_light_count(job) && !rc; i++) {
        snprintf(path, sizeof path, "%s/%s", argv[2], elm_job_file_name(job, i));
        rc = elm_job_bake_file(job, i, path, &err) != ELM_OK;
        if (rc)
            fprintf(stderr, "bake-all: %s\n", err.message);
        else
            printf("%s\n", path);
    }
    elm_job_close(job);
    return rc;
}
