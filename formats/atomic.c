/*
 * atomic.c - output files that appear whole or not at all.
 *
 * elm_atomic_open creates ".<name>.XXXXXX.tmp" next to the final path
 * (same directory, so the rename cannot cross file systems) with O_EXCL
 * and mode 0666 less the umask, like any new file; it is meant to be
 * called BEFORE the expensive work so that an unwritable directory fails
 * fast. elm_atomic_commit fsyncs and closes the temp (each checked),
 * renames it over the final path (rename(2) replaces a symlink there
 * rather than following it) and fsyncs the directory. elm_atomic_abort
 * closes and unlinks it.
 *
 * Every temp path lives in a fixed static table until commit or abort so
 * that elm_atomic_cleanup_all, called from a signal handler, can unlink
 * them with nothing but unlink(2) and atomic loads. A slot is claimed and
 * released with compare-and-swap; its path is complete before the slot
 * turns ACTIVE and the slot stops being ACTIVE before its path changes.
 */
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "formats.h"

#define ATOMIC_SLOTS 64
#define ATOMIC_PATH_MAX 4096

enum { SLOT_FREE = 0, SLOT_CLAIMED = 1, SLOT_ACTIVE = 2 };

static atomic_int slot_state[ATOMIC_SLOTS];
static char slot_path[ATOMIC_SLOTS][ATOMIC_PATH_MAX];

struct elm_atomic {
    int fd;
    int slot;
    char *final_path;
    char *dir_path;
};

static int slot_claim(const char *path)
{
    size_t len = strlen(path);
    if (len >= ATOMIC_PATH_MAX)
        return -1;
    for (int i = 0; i < ATOMIC_SLOTS; i++) {
        int expect = SLOT_FREE;
        if (atomic_compare_exchange_strong(&slot_state[i], &expect, SLOT_CLAIMED)) {
            memcpy(slot_path[i], path, len + 1);
            atomic_store(&slot_state[i], SLOT_ACTIVE);
            return i;
        }
    }
    return -1;
}

static void slot_release(int i)
{
    if (i < 0 || i >= ATOMIC_SLOTS)
        return;
    atomic_store(&slot_state[i], SLOT_CLAIMED);
    slot_path[i][0] = '\0';
    atomic_store(&slot_state[i], SLOT_FREE);
}

void elm_atomic_cleanup_all(void)
{
    /* async-signal-safe: atomic loads (lock-free for int) and unlink(2) */
    int saved = errno;
    for (int i = 0; i < ATOMIC_SLOTS; i++)
        if (atomic_load(&slot_state[i]) == SLOT_ACTIVE)
            unlink(slot_path[i]);
    errno = saved;
}

static uint64_t random_bits(void)
{
    uint64_t r = 0;
    if (getrandom(&r, sizeof r, GRND_NONBLOCK) != (ssize_t)sizeof r) {
        static atomic_uint_fast64_t counter;
        struct timespec ts;
        clock_gettime(CLOCK_MONOTONIC, &ts);
        r = ((uint64_t)ts.tv_nsec << 20) ^ (uint64_t)ts.tv_sec ^ ((uint64_t)getpid() << 40) ^
            (atomic_fetch_add(&counter, 1) * 0x9e3779b97f4a7c15ull);
    }
    return r;
}

static void set_errf(char *err, size_t err_size, const char *path, const char *what, int e)
{
    if (err && err_size)
        snprintf(err, err_size, "%s: %s: %s", path, what, strerror(e));
}

elm_status elm_atomic_open(const char *final_path, elm_atomic **out, int *out_fd,
                           char *err, size_t err_size)
{
    if (out)
        *out = NULL;
    if (out_fd)
        *out_fd = -1;
    if (!final_path || !out || !out_fd || !final_path[0]) {
        if (err && err_size)
            snprintf(err, err_size, "elm_atomic_open: empty output path");
        return ELM_ERR_INVALID_ARGUMENT;
    }
    if (strcmp(final_path, "-") == 0) {
        if (err && err_size)
            snprintf(err, err_size, "-: standard output is not a file (handled by the caller)");
        return ELM_ERR_INVALID_ARGUMENT;
    }
    size_t len = strlen(final_path);
    if (final_path[len - 1] == '/') {
        if (err && err_size)
            snprintf(err, err_size, "%s: names a directory, not a file", final_path);
        return ELM_ERR_INVALID_ARGUMENT;
    }
    struct stat sb;
    if (stat(final_path, &sb) == 0 && S_ISDIR(sb.st_mode)) {
        if (err && err_size)
            snprintf(err, err_size, "%s: is a directory", final_path);
        return ELM_ERR_INVALID_ARGUMENT;
    }

    const char *slash = strrchr(final_path, '/');
    const char *base = slash ? slash + 1 : final_path;
    size_t dir_len = slash ? (size_t)(slash - final_path) : 0;
    elm_atomic *a = calloc(1, sizeof *a);
    char *dir = malloc(dir_len + 2);
    char *fin = strdup(final_path);
    /* ".<base>.XXXXXX.tmp", the base cut so the name fits NAME_MAX */
    size_t base_len = strlen(base);
    if (base_len > 200)
        base_len = 200;
    size_t tmp_size = dir_len + 1 + 1 + base_len + 1 + 6 + 4 + 1;
    char *tmp = malloc(tmp_size);
    if (!a || !dir || !fin || !tmp) {
        free(a);
        free(dir);
        free(fin);
        free(tmp);
        if (err && err_size)
            snprintf(err, err_size, "%s: out of memory", final_path);
        return ELM_ERR_OUT_OF_MEMORY;
    }
    if (slash) {
        if (dir_len == 0) {
            strcpy(dir, "/");
        } else {
            memcpy(dir, final_path, dir_len);
            dir[dir_len] = '\0';
        }
    } else {
        strcpy(dir, ".");
    }
    a->fd = -1;
    a->slot = -1;
    a->final_path = fin;
    a->dir_path = dir;
    if (tmp_size > ATOMIC_PATH_MAX) {
        if (err && err_size)
            snprintf(err, err_size, "%s: path too long", final_path);
        free(tmp);
        free(dir);
        free(fin);
        free(a);
        return ELM_ERR_INVALID_ARGUMENT;
    }

    static const char alphabet[] = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789";
    int fd = -1, e = 0;
    for (int attempt = 0; attempt < 100; attempt++) {
        uint64_t r = random_bits();
        char suffix[7];
        for (int k = 0; k < 6; k++) {
            suffix[k] = alphabet[r % 62];
            r /= 62;
        }
        suffix[6] = '\0';
        if (slash)
            snprintf(tmp, tmp_size, "%.*s/.%.*s.%s.tmp", (int)dir_len, final_path,
                     (int)base_len, base, suffix);
        else
            snprintf(tmp, tmp_size, ".%.*s.%s.tmp", (int)base_len, base, suffix);
        /* Claim the table slot first: no window in which a signal could
         * leave an unregistered temp behind. */
        a->slot = slot_claim(tmp);
        if (a->slot < 0) {
            e = EMFILE;
            break;
        }
        fd = open(tmp, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC | O_NOFOLLOW | O_NOCTTY, 0666);
        if (fd >= 0)
            break;
        e = errno;
        slot_release(a->slot);
        a->slot = -1;
        if (e != EEXIST)
            break;
    }
    if (fd < 0) {
        if (a->slot < 0 && e == EMFILE && err && err_size)
            snprintf(err, err_size, "%s: too many output files open at once", final_path);
        else if (a->slot >= 0 || e != EMFILE)
            set_errf(err, err_size, final_path, "cannot create a temporary file in the output directory", e);
        free(tmp);
        free(dir);
        free(fin);
        free(a);
        return e == EMFILE ? ELM_ERR_LIMIT : ELM_ERR_IO;
    }
    free(tmp);
    a->fd = fd;
    *out = a;
    *out_fd = fd;
    return ELM_OK;
}

static void atomic_free(elm_atomic *a)
{
    slot_release(a->slot);
    free(a->final_path);
    free(a->dir_path);
    free(a);
}

void elm_atomic_abort(elm_atomic *a)
{
    if (!a)
        return;
    if (a->fd >= 0)
        close(a->fd);
    if (a->slot >= 0)
        unlink(slot_path[a->slot]);
    atomic_free(a);
}

elm_status elm_atomic_commit(elm_atomic *a, char *err, size_t err_size)
{
    if (!a) {
        if (err && err_size)
            snprintf(err, err_size, "elm_atomic_commit: no file");
        return ELM_ERR_INVALID_ARGUMENT;
    }
    const char *tmp = slot_path[a->slot];
    int e = 0;
    const char *what = NULL;
    if (fsync(a->fd) != 0) {
        e = errno;
        what = "cannot write (fsync)";
    }
    if (close(a->fd) != 0 && !what) {
        e = errno;
        what = "cannot write (close)";
    }
    a->fd = -1;
    if (!what && rename(tmp, a->final_path) != 0) {
        e = errno;
        what = "cannot rename the temporary file into place";
    }
    if (what) {
        set_errf(err, err_size, a->final_path, what, e);
        unlink(tmp);
        atomic_free(a);
        return ELM_ERR_IO;
    }
    /* The rename is durable once the directory is. */
    int dfd = open(a->dir_path, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    elm_status st = ELM_OK;
    if (dfd >= 0) {
        if (fsync(dfd) != 0 && errno != EINVAL && errno != EROFS) {
            set_errf(err, err_size, a->final_path, "cannot sync the directory", errno);
            st = ELM_ERR_IO;
        }
        close(dfd);
    }
    atomic_free(a);
    return st;
}
