/* elm-speed - micro-benchmarks for tests/bench_speed.sh.
 *
 *   elm-speed memcpy
 *       the machine's memcpy rate on 256 MiB already faulted in: GB/s and
 *       ms per million RGBA32F texels (16 bytes), the yardstick of readback.
 *   elm-speed exr MAP [RUNS]
 *       MAP (any ELM elm-bake wrote) encoded as exr and exr-float with 1
 *       and 2 threads, and each decoded with 1 and 2 threads: medians of
 *       RUNS (default 5) of wall and CPU time, and the 2-thread speed-ups.
 *       The files go to $TMPDIR (default /tmp) and are removed.
 *   elm-speed compressions MAP [RUNS] [THREADS]
 *       MAP encoded as exr and exr-float with each lossless EXR compression
 *       (NONE RLE ZIPS ZIP PIZ) on THREADS threads (default 2), then
 *       decoded: medians of RUNS of wall time and the file's size; the
 *       measurement behind the default compressions (formats/exr.c).
 *   elm-speed onepass SCENE LIGHTS OUT.exr WxH LIGHT...
 *       the bake and the final pass in one process through libelm's job
 *       API (job.h), nothing written but the image: LIGHT... of SCENE
 *       with the light file LIGHTS baked into memory (elm_job_bake, the
 *       maps elm-bake would write), then the scene's first camera at WxH
 *       lit by them (elm_job_apply_camera, as elm-apply), written to
 *       OUT.exr; the seconds of each step (wall).
 * Output: one "key value" line per figure. */
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "../../formats/formats.h"
#include "../../formats/job.h"

static double wall(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double cpu(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static int do_memcpy(void)
{
    size_t n = (size_t)256 << 20;
    char *a = malloc(n), *b = malloc(n);
    if (!a || !b)
        return 1;
    memset(a, 1, n);
    memset(b, 2, n);
    double t[5];
    for (int r = 0; r < 5; r++) {
        double t0 = wall();
        memcpy(b, a, n);
        t[r] = wall() - t0;
        a[r] = b[n - 1 - (size_t)r];
    }
    double m = median(t, 5);
    printf("memcpy_gb_s %.2f\n", (double)n / m / 1e9);
    printf("memcpy_ms_per_mtexel %.3f\n", m * 1e3 / ((double)n / 16.0 / 1e6));
    free(a);
    free(b);
    return 0;
}

static int do_exr(const char *path, int runs)
{
    elm_error err = { 0 };
    elm_map *map = NULL;
    elm_map_info mi = { "", "", "" };
    const char *name = mi.light_name, *type = mi.light_type, *digest = mi.digest;
    if (elm_map_read(path, NULL, &map, &mi, &err) != ELM_OK) {
        fprintf(stderr, "elm-speed: %s\n", err.message);
        return 1;
    }
    double mtexels = (double)map->width * map->height / 1e6;
    printf("map %ux%u %.2f Mtexels\n", map->width, map->height, mtexels);
    const char *tmpdir = getenv("TMPDIR");
    char tmp[4096];
    snprintf(tmp, sizeof tmp, "%s/elm-speed-%ld.exr", tmpdir && *tmpdir ? tmpdir : "/tmp", (long)getpid());
    static const struct { elm_out_format f; const char *name; } fmts[] = {
        { ELM_FORMAT_EXR, "exr" }, { ELM_FORMAT_EXR_FLOAT, "exr-float" }
    };
    double *tw = malloc(sizeof(double) * (size_t)runs), *tc = malloc(sizeof(double) * (size_t)runs);
    int rc = 0;
    for (size_t f = 0; f < 2 && !rc; f++) {
        double enc[3] = { 0 }, dec[3] = { 0 };
        for (int threads = 1; threads <= 2 && !rc; threads++) {
            elm_write_desc wd = { .format = fmts[f].f, .threads = threads, .light_type = type, .light_name = name, .digest = digest, .software = "elm-speed" };
            for (int r = 0; r < runs && !rc; r++) {
                int fd = open(tmp, O_RDWR | O_CREAT | O_TRUNC, 0600);
                double w0 = wall(), c0 = cpu();
                if (fd < 0 || elm_map_write_fd(fd, map, &wd, &err) != ELM_OK) {
                    fprintf(stderr, "elm-speed: cannot write %s: %s\n", tmp, err.message);
                    rc = 1;
                }
                tw[r] = wall() - w0;
                tc[r] = cpu() - c0;
                if (fd >= 0)
                    close(fd);
            }
            if (rc)
                break;
            enc[threads] = median(tw, runs);
            printf("encode_%s_threads%d_wall_s %.4f\nencode_%s_threads%d_cpu_s %.4f\n", fmts[f].name, threads,
                   enc[threads], fmts[f].name, threads, median(tc, runs));
            elm_map_set_read_threads(threads);
            for (int r = 0; r < runs && !rc; r++) {
                elm_map *back = NULL;
                double w0 = wall(), c0 = cpu();
                if (elm_map_read(tmp, NULL, &back, NULL, &err) != ELM_OK) {
                    fprintf(stderr, "elm-speed: cannot read back %s: %s\n", tmp, err.message);
                    rc = 1;
                }
                tw[r] = wall() - w0;
                tc[r] = cpu() - c0;
                elm_map_destroy(back);
            }
            if (rc)
                break;
            dec[threads] = median(tw, runs);
            printf("decode_%s_threads%d_wall_s %.4f\ndecode_%s_threads%d_cpu_s %.4f\n", fmts[f].name, threads,
                   dec[threads], fmts[f].name, threads, median(tc, runs));
        }
        if (!rc) {
            printf("encode_%s_speedup_2_threads %.2f\n", fmts[f].name, enc[1] / enc[2]);
            printf("decode_%s_speedup_2_threads %.2f\n", fmts[f].name, dec[1] / dec[2]);
            printf("encode_%s_ms_per_mtexel_2_threads %.2f\n", fmts[f].name, enc[2] * 1e3 / mtexels);
        }
    }
    unlink(tmp);
    free(tw);
    free(tc);
    elm_map_destroy(map);
    return rc;
}

static int do_compressions(const char *path, int runs, int threads)
{
    elm_error err = { 0 };
    elm_map *map = NULL;
    elm_map_info info;
    if (elm_map_read(path, NULL, &map, &info, &err) != ELM_OK) {
        fprintf(stderr, "elm-speed: %s\n", err.message);
        return 1;
    }
    double mtexels = (double)map->width * map->height / 1e6;
    printf("map %ux%u %.2f Mtexels, %d threads\n", map->width, map->height, mtexels, threads);
    const char *tmpdir = getenv("TMPDIR");
    char tmp[4096];
    snprintf(tmp, sizeof tmp, "%s/elm-speed-%ld.exr", tmpdir && *tmpdir ? tmpdir : "/tmp", (long)getpid());
    static const struct { elm_out_format f; const char *name; } fmts[] = {
        { ELM_FORMAT_EXR, "exr" }, { ELM_FORMAT_EXR_FLOAT, "exr-float" }
    };
    static const char *const cnames[] = { "NONE", "RLE", "ZIPS", "ZIP", "PIZ" };
    double *tw = malloc(sizeof(double) * (size_t)runs), *td = malloc(sizeof(double) * (size_t)runs);
    int rc = 0;
    elm_map_set_read_threads(threads);
    for (size_t f = 0; f < 2 && !rc; f++)
        for (int c = 0; c < 5 && !rc; c++) {
            elm_write_desc wd = { .format = fmts[f].f, .threads = threads, .compression = c + 1, .light_type = info.light_type,
                                  .light_name = info.light_name, .digest = info.digest, .software = "elm-speed" };
            off_t size = 0;
            for (int r = 0; r < runs && !rc; r++) {
                unlink(tmp);
                int fd = open(tmp, O_RDWR | O_CREAT | O_TRUNC, 0600);
                double w0 = wall();
                if (fd < 0 || elm_map_write_fd(fd, map, &wd, &err) != ELM_OK) {
                    fprintf(stderr, "elm-speed: cannot write %s: %s\n", tmp, err.message);
                    rc = 1;
                }
                tw[r] = wall() - w0;
                if (fd >= 0) {
                    size = lseek(fd, 0, SEEK_END);
                    close(fd);
                }
                elm_map *back = NULL;
                w0 = wall();
                if (!rc && elm_map_read(tmp, NULL, &back, NULL, &err) != ELM_OK) {
                    fprintf(stderr, "elm-speed: cannot read back %s: %s\n", tmp, err.message);
                    rc = 1;
                }
                td[r] = wall() - w0;
                elm_map_destroy(back);
            }
            if (!rc)
                printf("%-9s %-4s encode %7.1f ms (%5.1f ms/Mtexel)  decode %7.1f ms (%5.1f ms/Mtexel)  %8.2f MiB\n",
                       fmts[f].name, cnames[c], 1e3 * median(tw, runs), 1e3 * median(tw, runs) / mtexels,
                       1e3 * median(td, runs), 1e3 * median(td, runs) / mtexels, (double)size / 1048576.0);
        }
    unlink(tmp);
    free(tw);
    free(td);
    elm_map_destroy(map);
    return rc;
}

static int do_onepass(const char *scene, const char *lights, const char *out, const char *size, int nl,
                      char **names)
{
    double t0 = wall();
    unsigned w = 0, h = 0;
    if (sscanf(size, "%ux%u", &w, &h) != 2 || !w || !h || w > 16384 || h > 16384)
        return fprintf(stderr, "elm-speed onepass: size %s: need WxH\n", size), 2;
    elm_error err = { 0 };
    elm_job *job = NULL;
    elm_job_desc desc = { .scene_path = scene, .lights_path = lights };
    if (elm_job_open(&desc, &job, &err) != ELM_OK)
        return fprintf(stderr, "elm-speed onepass: %s\n", err.message), 1;
    double t_open = wall() - t0, t_bake = 0.0, t_apply = 0.0, t_write = 0.0;
    elm_map **maps = calloc((size_t)nl, sizeof *maps);
    float *px = malloc((size_t)w * h * 4 * sizeof *px);
    int rc = !maps || !px || !elm_job_scene(job)->camera_count;
    if (rc)
        fprintf(stderr, "elm-speed onepass: %s\n", maps && px ? "the scene has no camera" : "out of memory");
    for (int i = 0; i < nl && !rc; i++) {
        int li = elm_job_find_light(job, names[i]);
        double t = wall();
        rc = li < 0 || elm_job_bake(job, (uint32_t)li, NULL, &maps[i], &err) != ELM_OK;
        t_bake += wall() - t;
        if (rc)
            fprintf(stderr, "elm-speed onepass: light %s: %s\n", names[i], li < 0 ? "not in the scene" : err.message);
    }
    if (!rc) {
        elm_job_camera_desc cd = { .camera = 0, .width = w, .height = h, .maps = (const elm_map *const *)maps,
                                   .map_count = (uint32_t)nl };
        double t = wall();
        rc = elm_job_apply_camera(job, &cd, px, NULL, &err) != ELM_OK;
        t_apply = wall() - t;
        if (rc)
            fprintf(stderr, "elm-speed onepass: %s\n", err.message);
    }
    if (!rc) {
        elm_frame_desc fd = { .format = ELM_FRAME_EXR, .width = w, .height = h, .pixels = px,
                              .camera_name = elm_job_scene(job)->cameras[0].name };
        double t = wall();
        rc = elm_frame_write_file(out, &fd, &err) != ELM_OK;
        t_write = wall() - t;
        if (rc)
            fprintf(stderr, "elm-speed onepass: %s\n", err.message);
    }
    for (int i = 0; maps && i < nl; i++)
        elm_map_destroy(maps[i]);
    free(maps);
    free(px);
    elm_job_close(job);
    if (!rc)
        printf("open_s %.4f\nbake_s %.4f\napply_s %.4f\nwrite_s %.4f\nmain_s %.4f\n", t_open, t_bake, t_apply,
               t_write, wall() - t0);
    return rc;
}

int main(int argc, char **argv)
{
    if (argc >= 6 && strcmp(argv[1], "onepass") == 0)
        return do_onepass(argv[2], argv[3], argv[4], argv[5], argc - 6, argv + 6);
    if (argc >= 2 && strcmp(argv[1], "memcpy") == 0)
        return do_memcpy();
    if (argc >= 3 && strcmp(argv[1], "exr") == 0)
        return do_exr(argv[2], argc > 3 ? atoi(argv[3]) > 0 ? atoi(argv[3]) : 5 : 5);
    if (argc >= 3 && strcmp(argv[1], "compressions") == 0)
        return do_compressions(argv[2], argc > 3 && atoi(argv[3]) > 0 ? atoi(argv[3]) : 5,
                               argc > 4 && atoi(argv[4]) > 0 ? atoi(argv[4]) : 2);
    fprintf(stderr, "usage: elm-speed memcpy | elm-speed exr MAP [RUNS] | elm-speed compressions MAP [RUNS] [THREADS]\n"
                    "       elm-speed onepass SCENE LIGHTS OUT.exr WxH LIGHT...\n");
    return 2;
}
