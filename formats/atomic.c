/*
 * atomic.c - output files that appear whole or not at all.
 *
 * elm_atomic_open is meant to be called BEFORE the expensive work, so that
 * an unwritable directory fails fast. Where the file system allows it
 * (Linux O_TMPFILE: ext4, xfs, btrfs, tmpfs, ...) the data goes into an
 * unnamed file in the destination's directory: nothing of it can outlive
 * the process, whatever kills it. Elsewhere it goes into a named temp
 * ".<name>.XXXXXX.tmp" beside the target (O_EXCL, mode 0666 less the
 * umask), which a SIGKILL or a crash leaves behind (elm-bake(1), FILES).
 *
 * elm_atomic_commit_all makes several outputs appear together: first every
 * file is synced and, when unnamed, linked under a temp name
 * (linkat of /proc/self/fd/N, else AT_EMPTY_PATH); any failure there
 * removes those names and changes no target. Then each temp is renamed
 * over its target (rename(2) replaces a symlink there rather than
 * following it) and each directory synced. elm_atomic_abort closes the
 * file and removes its name if it has one.
 *
 * Every temp name lives in a registry until commit or abort so that
 * elm_atomic_cleanup_all, called from a signal handler, can unlink them
 * with nothing but unlink(2) and atomic loads. The registry is a chain of
 * blocks of slots that grows (malloc, outside any handler) and never
 * shrinks; a block is complete before it is linked in. A slot is claimed
 * and released with compare-and-swap; its path is complete before the slot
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

#define ATOMIC_BLOCK 32
#define ATOMIC_PATH_MAX 4096

enum { SLOT_FREE = 0, SLOT_CLAIMED = 1, SLOT_ACTIVE = 2 };

typedef struct slot {
    atomic_int state;
    char path[ATOMIC_PATH_MAX];
} slot;

typedef struct block {
    slot slots[ATOMIC_BLOCK];
    struct block *_Atomic next;
} block;

static block first_block;
static atomic_int use_tmpfile = 1;

struct elm_atomic {
    int fd;
    slot *slot;             /* the registered temp name, or NULL */
    int anonymous;          /* O_TMPFILE: no name until commit */
    char *final_path;
    char *dir_path;
    char *tmp_path;         /* the name to give the data at commit */
};

static slot *slot_claim(const char *path)
{
    size_t len = strlen(path);
    if (len >= ATOMIC_PATH_MAX)
        return NULL;
    for (block *b = &first_block;;) {
        for (int i = 0; i < ATOMIC_BLOCK; i++) {
            int expect = SLOT_FREE;
            if (atomic_compare_exchange_strong(&b->slots[i].state, &expect, SLOT_CLAIMED)) {
                memcpy(b->slots[i].path, path, len + 1);
                atomic_store(&b->slots[i].state, SLOT_ACTIVE);
                return &b->slots[i];
            }
        }
        block *next = atomic_load(&b->next);
        if (!next) {
            /* all full: add a block (zeroed: every slot FREE) */
            block *nb = calloc(1, sizeof *nb);
            if (!nb)
                return NULL;
            block *expect = NULL;
            if (!atomic_compare_exchange_strong(&b->next, &expect, nb)) {
                free(nb);       /* another thread linked one first */
                next = expect;
            } else {
                next = nb;
            }
        }
        b = next;
    }
}

static void slot_release(slot *s)
{
    if (!s)
        return;
    atomic_store(&s->state, SLOT_CLAIMED);
    s->path[0] = '\0';
    atomic_store(&s->state, SLOT_FREE);
}

void elm_atomic_cleanup_all(void)
{
    /* async-signal-safe: atomic loads (lock-free for int and pointers)
     * and unlink(2) */
    int saved = errno;
    for (block *b = &first_block; b; b = atomic_load(&b->next))
        for (int i = 0; i < ATOMIC_BLOCK; i++)
            if (atomic_load(&b->slots[i].state) == SLOT_ACTIVE)
                unlink(b->slots[i].path);
    errno = saved;
}

void elm_atomic_use_tmpfile(int on)
{
    atomic_store(&use_tmpfile, on != 0);
}

int elm_atomic_is_anonymous(const elm_atomic *a)
{
    return a && a->anonymous;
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

static void set_errf(elm_error *err, const char *path, const char *what, int e)
{
    elm_errorf(err, e == ENOMEM ? ELM_ERR_OUT_OF_MEMORY : ELM_ERR_IO, "%s: %s: %s", path, what, strerror(e));
}

/* A fresh ".<base>.XXXXXX.tmp" beside the target into a->tmp_path. */
static void temp_name(elm_atomic *a)
{
    static const char alphabet[] = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789";
    const char *slash = strrchr(a->final_path, '/');
    const char *base = slash ? slash + 1 : a->final_path;
    size_t dir_len = slash ? (size_t)(slash - a->final_path) : 0;
    /* the base cut so the name fits NAME_MAX */
    size_t base_len = strlen(base);
    if (base_len > 200)
        base_len = 200;
    uint64_t r = random_bits();
    char suffix[7];
    for (int k = 0; k < 6; k++) {
        suffix[k] = alphabet[r % 62];
        r /= 62;
    }
    suffix[6] = '\0';
    size_t size = dir_len + base_len + 16;
    if (slash)
        snprintf(a->tmp_path, size, "%.*s/.%.*s.%s.tmp", (int)dir_len, a->final_path, (int)base_len, base, suffix);
    else
        snprintf(a->tmp_path, size, ".%.*s.%s.tmp", (int)base_len, base, suffix);
}

static void atomic_free(elm_atomic *a)
{
    slot_release(a->slot);
    free(a->final_path);
    free(a->dir_path);
    free(a->tmp_path);
    free(a);
}

/* Gives the data a->tmp_path (registered first, so that no signal can leave
 * an unregistered name behind): the named temp of the fallback at open,
 * the link of the unnamed file at commit. Returns 0 or an errno value. */
static int make_name(elm_atomic *a)
{
    int e = 0;
    for (int attempt = 0; attempt < 100; attempt++) {
        temp_name(a);
        a->slot = slot_claim(a->tmp_path);
        if (!a->slot)
            return strlen(a->tmp_path) >= ATOMIC_PATH_MAX ? ENAMETOOLONG : ENOMEM;
        if (a->anonymous) {
            char proc[64];
            snprintf(proc, sizeof proc, "/proc/self/fd/%d", a->fd);
            if (linkat(AT_FDCWD, proc, AT_FDCWD, a->tmp_path, AT_SYMLINK_FOLLOW) == 0)
                return 0;
            e = errno;
            /* no /proc: linkat with AT_EMPTY_PATH (needs CAP_DAC_READ_SEARCH) */
            if (e == ENOENT && linkat(a->fd, "", AT_FDCWD, a->tmp_path, AT_EMPTY_PATH) == 0)
                return 0;
            if (e == ENOENT)
                e = errno;
        } else {
            a->fd = open(a->tmp_path, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC | O_NOFOLLOW | O_NOCTTY, 0666);
            if (a->fd >= 0)
                return 0;
            e = errno;
        }
        slot_release(a->slot);
        a->slot = NULL;
        if (e != EEXIST)
            return e;
    }
    return e;
}

elm_status elm_atomic_open(const char *final_path, elm_atomic **out, int *out_fd,
                           elm_error *err)
{
    if (out)
        *out = NULL;
    if (out_fd)
        *out_fd = -1;
    if (!final_path || !out || !out_fd || !final_path[0]) {
        elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "elm_atomic_open: empty output path");
        return ELM_ERR_INVALID_ARGUMENT;
    }
    if (strcmp(final_path, "-") == 0) {
        elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "-: standard output is not a file (handled by the caller)");
        return ELM_ERR_INVALID_ARGUMENT;
    }
    size_t len = strlen(final_path);
    if (final_path[len - 1] == '/') {
        elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "%s: names a directory, not a file", final_path);
        return ELM_ERR_INVALID_ARGUMENT;
    }
    /* What is there now (through a symlink, which the rename replaces):
     * a directory, or a device, FIFO or socket, which a rename would
     * silently replace by a regular file. */
    struct stat sb;
    if (stat(final_path, &sb) == 0 && !S_ISREG(sb.st_mode)) {
        elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, S_ISDIR(sb.st_mode) ? "%s: is a directory"
                   : "%s: is a device, FIFO or socket, not a regular file: elm replaces outputs "
                   "by renaming, so it writes regular files only", final_path);
        return ELM_ERR_INVALID_ARGUMENT;
    }
    if (len + 16 > ATOMIC_PATH_MAX) {
        elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "%s: path too long", final_path);
        return ELM_ERR_INVALID_ARGUMENT;
    }

    const char *slash = strrchr(final_path, '/');
    size_t dir_len = slash ? (size_t)(slash - final_path) : 0;
    elm_atomic *a = calloc(1, sizeof *a);
    char *dir = malloc(dir_len + 2);
    char *fin = strdup(final_path);
    char *tmp = malloc(len + 16);
    if (!a || !dir || !fin || !tmp) {
        free(a);
        free(dir);
        free(fin);
        free(tmp);
        elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", final_path);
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
    a->final_path = fin;
    a->dir_path = dir;
    a->tmp_path = tmp;

    int e = 0;
#ifdef O_TMPFILE
    if (atomic_load(&use_tmpfile)) {
        a->fd = open(dir, O_TMPFILE | O_WRONLY | O_CLOEXEC, 0666);
        if (a->fd >= 0)
            a->anonymous = 1;
        else
            e = errno;
        /* not supported here (file system, kernel): the named temp */
        if (e == EOPNOTSUPP || e == EISDIR || e == EINVAL)
            e = 0;
    }
#endif
    if (a->fd < 0 && !e)
        e = make_name(a);
    if (a->fd < 0) {
        if (e == ENOMEM && err)
            elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", final_path);
        else if ((e == EMFILE || e == ENFILE) && err)
            elm_errorf(err, ELM_ERR_LIMIT, "%s: cannot create a temporary file in the output directory: %s (every "
                       "output holds a descriptor until the run ends: raise ulimit -n)", final_path, strerror(e));
        else
            set_errf(err, final_path, "cannot create a temporary file in the output directory", e);
        atomic_free(a);
        return e == EMFILE || e == ENFILE ? ELM_ERR_LIMIT : e == ENOMEM ? ELM_ERR_OUT_OF_MEMORY : ELM_ERR_IO;
    }
    *out = a;
    *out_fd = a->fd;
    return ELM_OK;
}

void elm_atomic_abort(elm_atomic *a)
{
    if (!a)
        return;
    if (a->fd >= 0)
        close(a->fd);
    if (a->slot)
        unlink(a->slot->path);
    atomic_free(a);
}

elm_status elm_atomic_commit_all(elm_atomic **list, size_t count, elm_error *err)
{
    for (size_t i = 0; i < count; i++)
        if (!list[i]) {
            elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "elm_atomic_commit: no file");
            for (size_t k = 0; k < count; k++) {
                elm_atomic_abort(list[k]);
                list[k] = NULL;
            }
            return ELM_ERR_INVALID_ARGUMENT;
        }
    /* 1: every file written, durable and named; nothing replaced yet */
    const char *what = NULL;
    int e = 0;
    size_t bad = 0;
    for (size_t i = 0; i < count && !what; i++) {
        elm_atomic *a = list[i];
        bad = i;
        if (fsync(a->fd) != 0) {
            e = errno;
            what = "cannot write (fsync)";
        } else if (a->anonymous && (e = make_name(a)) != 0) {
            what = e == ENOMEM ? "out of memory" : "cannot link the temporary file into the output directory";
        } else {
            int fd = a->fd;
            a->fd = -1;
            if (close(fd) != 0) {
                e = errno;
                what = "cannot write (close)";
            }
        }
    }
    if (what) {
        set_errf(err, list[bad]->final_path, what, e);
        for (size_t k = 0; k < count; k++) {
            elm_atomic_abort(list[k]);
            list[k] = NULL;
        }
        return e == ENOMEM ? ELM_ERR_OUT_OF_MEMORY : ELM_ERR_IO;
    }
    /* 2: the renames, then the directories (a rename is durable once its
     * directory is). A rename that fails here leaves the targets before it
     * replaced: the message names the one that failed. */
    elm_status st = ELM_OK;
    for (size_t i = 0; i < count; i++) {
        elm_atomic *a = list[i];
        if (st == ELM_OK && rename(a->slot->path, a->final_path) != 0) {
            set_errf(err, a->final_path, "cannot rename the temporary file into place", errno);
            st = ELM_ERR_IO;
        }
        if (st != ELM_OK) {
            elm_atomic_abort(a);
            list[i] = NULL;
        }
    }
    for (size_t i = 0; i < count && st == ELM_OK; i++) {
        int seen = 0;
        for (size_t k = 0; k < i && !seen; k++)
            seen = strcmp(list[k]->dir_path, list[i]->dir_path) == 0;
        if (seen)
            continue;
        int dfd = open(list[i]->dir_path, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
        if (dfd >= 0) {
            if (fsync(dfd) != 0 && errno != EINVAL && errno != EROFS) {
                set_errf(err, list[i]->final_path, "cannot sync the directory", errno);
                st = ELM_ERR_IO;
            }
            close(dfd);
        }
    }
    for (size_t i = 0; i < count; i++) {
        if (list[i])
            atomic_free(list[i]);
        list[i] = NULL;
    }
    return st;
}

elm_status elm_atomic_commit(elm_atomic *a, elm_error *err)
{
    if (!a) {
        elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "elm_atomic_commit: no file");
        return ELM_ERR_INVALID_ARGUMENT;
    }
    return elm_atomic_commit_all(&a, 1, err);
}
