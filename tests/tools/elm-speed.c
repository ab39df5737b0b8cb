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
 * Output: one "key value" line per figure. */
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "../../formats/formats.h"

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

int main(int argc, char **argv)
{
    if (argc >= 2 && strcmp(argv[1], "memcpy") == 0)
        return do_memcpy();
    if (argc >= 3 && strcmp(argv[1], "exr") == 0)
        return do_exr(argv[2], argc > 3 ? atoi(argv[3]) > 0 ? atoi(argv[3]) : 5 : 5);
    if (argc >= 3 && strcmp(argv[1], "compressions") == 0)
        return do_compressions(argv[2], argc > 3 && atoi(argv[3]) > 0 ? atoi(argv[3]) : 5,
                               argc > 4 && atoi(argv[4]) > 0 ? atoi(argv[4]) : 2);
    fprintf(stderr, "usage: elm-speed memcpy | elm-speed exr MAP [RUNS] | elm-speed compressions MAP [RUNS] [THREADS]\n");
    return 2;
}
