/*
 * fuzz.h - what elm's fuzz targets share.
 *
 * Each target (tests/fuzz/fuzz_*.c) defines LLVMFuzzerTestOneInput and
 * includes this header. Built with clang -fsanitize=fuzzer (`make fuzz`,
 * which defines ELM_LIBFUZZER) it is a libFuzzer binary; built with the
 * normal compiler (`make test`: build/tests/test_fuzz_*) this header adds a
 * replay main() that runs every file of the target's committed corpus
 * (tests/fuzz/corpus/<target>, tests/fuzz/regress/<target>) and of any
 * directories or files given on the command line, each under a 20 s alarm,
 * and prints "<name>: N passed, 0 failed". A crash, a sanitizer report, an
 * abort() from a harness check or a hang kills the run; the last
 * "replay: FILE" line of its output names the input.
 *
 * Targets that need files (the loaders take paths) write them into one
 * private temporary directory, made on first use (mode 0700, in /dev/shm
 * when available) and removed at exit.
 */
#ifndef ELM_FUZZ_H
#define ELM_FUZZ_H

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* A harness invariant: abort (a crash to libFuzzer and to the replay). */
#define FUZZ_ASSERT(cond)                                                              \
    do {                                                                               \
        if (!(cond)) {                                                                 \
            fprintf(stderr, "%s:%d: harness check failed: %s\n", __FILE__, __LINE__, #cond); \
            abort();                                                                   \
        }                                                                              \
    } while (0)

static char fuzz_dir_[256];

static void fuzz_rm_rf_(const char *path)
{
    struct stat st;
    if (lstat(path, &st) != 0)
        return;
    if (S_ISDIR(st.st_mode)) {
        DIR *d = opendir(path);
        if (d) {
            struct dirent *e;
            while ((e = readdir(d)) != NULL) {
                if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0)
                    continue;
                char sub[1024];
                snprintf(sub, sizeof sub, "%s/%s", path, e->d_name);
                fuzz_rm_rf_(sub);
            }
            closedir(d);
        }
        rmdir(path);
    } else {
        unlink(path);
    }
}

static void fuzz_cleanup_(void)
{
    if (fuzz_dir_[0])
        fuzz_rm_rf_(fuzz_dir_);
}

/* The private temporary directory (created once). */
__attribute__((unused)) static const char *fuzz_dir(void)
{
    if (fuzz_dir_[0])
        return fuzz_dir_;
    const char *base = getenv("TMPDIR");
    struct stat st;
    if (!base || !*base)
        base = (stat("/dev/shm", &st) == 0 && S_ISDIR(st.st_mode) && access("/dev/shm", W_OK) == 0) ? "/dev/shm" : "/tmp";
    snprintf(fuzz_dir_, sizeof fuzz_dir_, "%s/elm-fuzz.XXXXXX", base);
    if (!mkdtemp(fuzz_dir_)) {
        perror("mkdtemp");
        abort();
    }
    atexit(fuzz_cleanup_);
    return fuzz_dir_;
}

/* "<dir>/<name>" in a static buffer per call site's choice (out). */
__attribute__((unused)) static const char *fuzz_path(char *out, size_t size, const char *name)
{
    snprintf(out, size, "%s/%s", fuzz_dir(), name);
    return out;
}

/* Writes data to path (replacing it). Aborts on failure: that is the
 * harness's environment failing, not the code under test. */
__attribute__((unused)) static void fuzz_write(const char *path, const void *data, size_t size)
{
    int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
    if (fd < 0) {
        perror(path);
        abort();
    }
    const uint8_t *p = data;
    while (size) {
        ssize_t n = write(fd, p, size);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0) {
            perror(path);
            abort();
        }
        p += n;
        size -= (size_t)n;
    }
    close(fd);
}

#ifndef ELM_LIBFUZZER
/* ---------------------------------------------------------------- replay */

#ifndef FUZZ_NAME
#error "define FUZZ_NAME (the target's name, e.g. \"gltf\") before including fuzz.h"
#endif

/* Optional per-target hook, run after the committed corpus: more seeds
 * read in place (e.g. the third-party scenes, which are never copied into
 * the project). */
#ifndef FUZZ_REPLAY_EXTRA
#define FUZZ_REPLAY_EXTRA() ((void)0)
#endif

static int replay_runs_;
static const char *replay_current_;

static void replay_alarm_(int sig)
{
    (void)sig;
    static const char msg[] = "replay: input timed out (20 s)\n";
    ssize_t r = write(2, msg, sizeof msg - 1);
    (void)r;
    _exit(124);
}

static void replay_file_(const char *path)
{
    int fd = open(path, O_RDONLY | O_CLOEXEC | O_NONBLOCK);
    if (fd < 0) {
        fprintf(stderr, "replay: cannot open %s: %s\n", path, strerror(errno));
        exit(2);
    }
    struct stat st;
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        close(fd);
        return;
    }
    size_t size = (size_t)st.st_size;
    uint8_t *buf = malloc(size ? size : 1);
    FUZZ_ASSERT(buf != NULL);
    size_t got = 0;
    while (got < size) {
        ssize_t n = read(fd, buf + got, size - got);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0)
            break;
        got += (size_t)n;
    }
    close(fd);
    printf("replay: %s (%zu bytes)\n", path, got);
    fflush(stdout);
    replay_current_ = path;
    alarm(20);
    LLVMFuzzerTestOneInput(buf, got);
    alarm(0);
    free(buf);
    replay_runs_++;
}

static int replay_cmp_(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

/* Runs a file, or every regular file of a directory tree (sorted). */
__attribute__((unused)) static void replay_path_(const char *path, int must_exist)
{
    struct stat st;
    if (stat(path, &st) != 0) {
        if (must_exist) {
            fprintf(stderr, "replay: %s: %s\n", path, strerror(errno));
            exit(2);
        }
        return;
    }
    if (!S_ISDIR(st.st_mode)) {
        replay_file_(path);
        return;
    }
    DIR *d = opendir(path);
    if (!d)
        return;
    char **names = NULL;
    size_t n = 0, cap = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        if (e->d_name[0] == '.')
            continue;
        if (n == cap) {
            cap = cap ? cap * 2 : 64;
            names = realloc(names, cap * sizeof *names);
            FUZZ_ASSERT(names != NULL);
        }
        names[n++] = strdup(e->d_name);
    }
    closedir(d);
    if (n)
        qsort(names, n, sizeof *names, replay_cmp_);
    for (size_t i = 0; i < n; i++) {
        char sub[4096];
        snprintf(sub, sizeof sub, "%s/%s", path, names[i]);
        replay_path_(sub, 0);
        free(names[i]);
    }
    free(names);
}

/* Runs every regular file under dir whose name ends in one of the
 * NULL-terminated exts (case-insensitive), at most max_size bytes, in
 * sorted order. A missing dir is skipped. */
__attribute__((unused)) static void replay_tree_(const char *dir, const char *const *exts, off_t max_size)
{
    struct stat st;
    if (stat(dir, &st) != 0 || !S_ISDIR(st.st_mode))
        return;
    DIR *d = opendir(dir);
    if (!d)
        return;
    char **names = NULL;
    size_t n = 0, cap = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        if (e->d_name[0] == '.')
            continue;
        if (n == cap) {
            cap = cap ? cap * 2 : 64;
            names = realloc(names, cap * sizeof *names);
            FUZZ_ASSERT(names != NULL);
        }
        names[n++] = strdup(e->d_name);
    }
    closedir(d);
    if (n)
        qsort(names, n, sizeof *names, replay_cmp_);
    for (size_t i = 0; i < n; i++) {
        char sub[4096];
        snprintf(sub, sizeof sub, "%s/%s", dir, names[i]);
        free(names[i]);
        if (lstat(sub, &st) != 0)
            continue;
        if (S_ISDIR(st.st_mode)) {
            replay_tree_(sub, exts, max_size);
            continue;
        }
        if (!S_ISREG(st.st_mode) || st.st_size > max_size)
            continue;
        size_t sl = strlen(sub);
        for (const char *const *x = exts; *x; x++) {
            size_t xl = strlen(*x);
            if (sl > xl && strcasecmp(sub + sl - xl, *x) == 0) {
                replay_file_(sub);
                break;
            }
        }
    }
    free(names);
}

/* The third-party scenes (../shared/scenes or $ELM_SHARED/scenes). */
__attribute__((unused)) static const char *replay_scenes_dir_(char *buf, size_t size)
{
    const char *shared = getenv("ELM_SHARED");
    snprintf(buf, size, "%s/scenes", shared && *shared ? shared : "../shared");
    return buf;
}

int main(int argc, char **argv)
{
    signal(SIGALRM, replay_alarm_);
    if (argc > 1) {
        for (int i = 1; i < argc; i++)
            replay_path_(argv[i], 1);
    } else {
        replay_path_("tests/fuzz/corpus/" FUZZ_NAME, 0);
        replay_path_("tests/fuzz/regress/" FUZZ_NAME, 0);
        FUZZ_REPLAY_EXTRA();
    }
    printf("test_fuzz_" FUZZ_NAME ": %d passed, 0 failed\n", replay_runs_);
    return 0;
}
#endif /* !ELM_LIBFUZZER */
#endif
