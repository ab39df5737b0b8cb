/* apply-camera - the final pass through libelm (elm(3)): renders the first
 * camera of a glTF scene lit by ELM files into an EXR (linear cd/m^2),
 * as elm-apply -o OUT.exr SCENE MAP... does. Each map is checked against
 * the scene (its input digest); one that does not belong is refused.
 *
 * Build against an installed elm (the library is static, hence --static):
 *     cc -o apply-camera apply-camera.c $(pkg-config --cflags --libs --static elm)
 * Run:
 *     ./apply-camera room.gltf frame.exr out/Spot.exr out/Bulb.exr
 */
#include <stdio.h>
#include <stdlib.h>
#include <elm/job.h>

#define WIDTH 1024

int main(int argc, char **argv)
{
    elm_error err = { 0 };
    elm_job *job;
    if (argc < 4)
        return fprintf(stderr, "usage: apply-camera SCENE OUT.exr MAP...\n"), 2;
    elm_job_desc desc = { .scene_path = argv[1] };
    if (elm_job_open(&desc, &job, &err) != ELM_OK)
        return fprintf(stderr, "apply-camera: %s\n", err.message), 1;
    uint32_t count = (uint32_t)(argc - 3), height = 0;
    elm_map **maps = calloc(count, sizeof *maps);
    float *pixels = NULL;
    int rc = !maps || !elm_job_scene(job)->camera_count;
    if (rc)
        fprintf(stderr, "apply-camera: %s\n", maps ? "the scene has no camera" : "out of memory");
    for (uint32_t i = 0; i < count && !rc; i++) {
        int light = -1;
        rc = elm_job_read_map(job, argv[3 + i], &maps[i], &light, &err) != ELM_OK || light < 0;
        if (rc)
            fprintf(stderr, "apply-camera: %s\n", err.message);
    }
    if (!rc) {
        elm_job_camera_desc cd = { .camera = 0, .width = WIDTH, .maps = (const elm_map *const *)maps,
                                   .map_count = count };
        elm_job_apply_camera(job, &cd, NULL, &height, NULL);
        cd.height = height;
        pixels = malloc((size_t)WIDTH * height * 4 * sizeof *pixels);
        rc = !pixels || elm_job_apply_camera(job, &cd, pixels, NULL, &err) != ELM_OK;
        if (rc)
            fprintf(stderr, "apply-camera: %s\n", pixels ? err.message : "out of memory");
    }
    if (!rc) {
        elm_frame_desc fd = { .format = ELM_FRAME_EXR, .width = WIDTH, .height = height, .pixels = pixels,
                              .camera_name = elm_job_scene(job)->cameras[0].name };
        rc = elm_frame_write_file(argv[2], &fd, &err) != ELM_OK;
        if (rc)
            fprintf(stderr, "apply-camera: %s\n", err.message);
    }
    for (uint32_t i = 0; maps && i < count; i++)
        elm_map_destroy(maps[i]);
    free(maps);
    free(pixels);
    elm_job_close(job);
    return rc;
}
