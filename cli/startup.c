/* startup.c - what a command does before anything else: the huge-page
 * re-exec, and the clock -v accounts the whole run with.
 *
 * Page faults cost about 10 us each on the VMs elm runs on, and most of a
 * bake's come from memory llvmpipe allocates (framebuffers, vertex and
 * bin buffers) through malloc, which elm cannot mark for huge pages.
 * glibc can (the tunable glibc.malloc.hugetlb=1: malloc then advises
 * MADV_HUGEPAGE on what it maps), but only read at process start. So a
 * command whose work will be large re-executes itself once with the
 * tunable added: measured on the sample room (two 1024^2 maps) 1770 ->
 * 1420 ms CPU and 16.6k -> 6.4k page faults, for about 70 ms CPU of the
 * second exec. Not done when the tunable is already set, when THP is not
 * in "madvise" mode, for small jobs (below min_texels), for commands
 * that render nothing (--help, --version, --list-lights), or with
 * ELM_HUGEPAGES=0. The outputs do not depend on it.
 *
 * The shader cache: llvmpipe compiles every shader with LLVM when a
 * command runs (about half of a small bake's CPU time). Mesa can keep the
 * compiled code on disk; elm keeps it in a directory of its own,
 * $ELM_SHADER_CACHE, else $XDG_CACHE_HOME/elm, else ~/.cache/elm (at most
 * 64 MB): measured on a Box bake at 256^2, 330 -> 170-220 ms CPU once
 * warm, byte-identical maps. ELM_SHADER_CACHE=0 turns it off; a user who
 * set MESA_SHADER_CACHE_DISABLE or MESA_SHADER_CACHE_DIR decides alone
 * (the tests set MESA_SHADER_CACHE_DISABLE=true: they write nothing
 * outside their temp folder). */
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "common.h"

#define TUNABLE "glibc.malloc.hugetlb=1"

static int thp_madvise(void)
{
    FILE *f = fopen("/sys/kernel/mm/transparent_hugepage/enabled", "r");
    if (!f)
        return 0;
    char buf[128] = "";
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = 0;
    return strstr(buf, "[madvise]") != NULL;
}

/* Texels of the largest --size given (N or WxH), 0 when none. */
static unsigned long long size_arg(int argc, char **argv)
{
    unsigned long long best = 0;
    for (int i = 1; i < argc; i++) {
        const char *v = NULL;
        if (strcmp(argv[i], "--size") == 0 && i + 1 < argc)
            v = argv[i + 1];
        else if (strncmp(argv[i], "--size=", 7) == 0)
            v = argv[i] + 7;
        if (!v)
            continue;
        char *end;
        unsigned long long w = strtoull(v, &end, 10), h = w;
        if (*end == 'x')
            h = strtoull(end + 1, NULL, 10);
        if (w * h > best)
            best = w * h;
    }
    return best;
}

static int renders_nothing(int argc, char **argv)
{
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "--") == 0)
            break;
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0 || strcmp(a, "--version") == 0 ||
            strcmp(a, "-V") == 0 || strcmp(a, "--list-lights") == 0)
            return 1;
    }
    return 0;
}

static void shader_cache(void)
{
    if (getenv("MESA_SHADER_CACHE_DISABLE") || getenv("MESA_SHADER_CACHE_DIR"))
        return;
    const char *e = getenv("ELM_SHADER_CACHE");
    if (e && (strcmp(e, "0") == 0 || strcmp(e, "off") == 0))
        return;     /* the library's default: no disk cache */
    char dir[PATH_MAX];
    const char *xdg = getenv("XDG_CACHE_HOME"), *home = getenv("HOME");
    if (e && *e) {
        snprintf(dir, sizeof dir, "%s", e);
    } else if (xdg && xdg[0] == '/') {
        snprintf(dir, sizeof dir, "%s/elm", xdg);
        mkdir(xdg, 0700);
    } else if (home && home[0] == '/') {
        snprintf(dir, sizeof dir, "%s/.cache", home);
        mkdir(dir, 0700);
        snprintf(dir, sizeof dir, "%s/.cache/elm", home);
    } else {
        return;
    }
    struct stat sb;
    if (mkdir(dir, 0700) != 0 && (stat(dir, &sb) != 0 || !S_ISDIR(sb.st_mode)))
        return;     /* nowhere to keep it: no cache */
    setenv("MESA_SHADER_CACHE_DIR", dir, 1);
    setenv("MESA_SHADER_CACHE_DISABLE", "false", 1);
    setenv("MESA_SHADER_CACHE_MAX_SIZE", "64M", 0);
}

void cli_startup(int argc, char **argv, unsigned long long min_texels, unsigned long long default_texels)
{
    shader_cache();
    const char *off = getenv("ELM_HUGEPAGES");
    const char *tun = getenv("GLIBC_TUNABLES");
    if ((off && strcmp(off, "0") == 0) || (tun && strstr(tun, "glibc.malloc.hugetlb")) || renders_nothing(argc, argv))
        return;
    unsigned long long texels = size_arg(argc, argv);
    if ((texels ? texels : default_texels) < min_texels || !thp_madvise())
        return;
    char buf[1024];
    if (tun && *tun)
        snprintf(buf, sizeof buf, "%s:%s", tun, TUNABLE);
    else
        snprintf(buf, sizeof buf, "%s", TUNABLE);
    if (setenv("GLIBC_TUNABLES", buf, 1) != 0)
        return;
    /* the real path, so that the process keeps its name (ps, top, perf) */
    char exe[PATH_MAX];
    ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
    if (n > 0 && (size_t)n < sizeof exe - 1) {
        exe[n] = 0;
        execv(exe, argv);
    }
    execv("/proc/self/exe", argv);
    /* could not: go on without */
    if (tun)
        setenv("GLIBC_TUNABLES", tun, 1);
    else
        unsetenv("GLIBC_TUNABLES");
}

double cli_since_start(void)
{
    /* field 22 of /proc/self/stat: start time in clock ticks after boot */
    FILE *f = fopen("/proc/self/stat", "r");
    if (!f)
        return 0.0;
    char buf[1024];
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = 0;
    const char *p = strrchr(buf, ')');
    if (!p)
        return 0.0;
    unsigned long long start = 0;
    int field = 2;
    for (; *p && field < 22; p++)
        if (*p == ' ')
            field++;
    if (field != 22 || sscanf(p, "%llu", &start) != 1)
        return 0.0;
    struct timespec ts;
    clock_gettime(CLOCK_BOOTTIME, &ts);
    double up = (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
    double t = up - (double)start / (double)sysconf(_SC_CLK_TCK);
    return t > 0 ? t : 0.0;
}

void cli_time_line(double before_main, double t_main, const cli_stage *stages, int n)
{
    double main_s = cli_now() - t_main, other = main_s;
    char buf[1024];
    int len = snprintf(buf, sizeof buf, "time: %.3f s in all = start-up %.3f s (exec to main)", before_main + main_s,
                       before_main);
    for (int i = 0; i < n && len > 0 && (size_t)len < sizeof buf; i++) {
        len += snprintf(buf + len, sizeof buf - (size_t)len, " + %s %.3f s", stages[i].name, stages[i].seconds);
        other -= stages[i].seconds;
    }
    cli_info("%s + other %.3f s", buf, other);
}

