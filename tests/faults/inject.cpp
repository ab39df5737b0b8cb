/*
 * inject.cpp - a fault injector for the tests (LD_PRELOAD), written for elm.
 *
 * It counts calls of one kind and makes exactly one of them fail, so that a
 * driver (tests/faults/run.sh) can walk every failure point of a run:
 *
 *   ELM_FAULT=KIND:N:WHAT   fail the Nth counted call of KIND (N >= 1) with
 *                           WHAT; N = 0 only counts. KIND and WHAT:
 *       alloc   malloc calloc realloc aligned_alloc posix_memalign memalign
 *               strdup strndup realpath, operator new/new[] (throws
 *               std::bad_alloc; nothrow forms return NULL). WHAT: ENOMEM
 *       write   write pwrite pwrite64 writev: an errno name (ENOSPC, EIO,
 *               EINTR, EFBIG, ...) or "short" (half the bytes, at least 1)
 *       read    read pread pread64: an errno name or "short"
 *       open    open open64 openat openat64 dup pipe, dlopen of a file (then
 *               dlerror names some other cause: the loader's own text):
 *               an errno name (EMFILE, ENFILE, ENOMEM, EACCES, ...)
 *       fsync   fsync fdatasync: an errno name
 *       link    rename renameat linkat link: an errno name
 *       dlopen  dlopen of a file: returns NULL with errno set (dlerror()
 *               unchanged): an errno name
 *     KIND:every:EINTR  every other counted call of KIND fails with EINTR
 *                       (a correct caller retries and gets through).
 *   ELM_FAULT_SCOPE=LIST    count only calls made from these objects, a
 *                           comma-separated list of substrings of the
 *                           object's path; "exe" is the main program.
 *                           Unset: every caller.
 *   ELM_FAULT_NO_TMPFILE=1  open/openat with O_TMPFILE fail with EOPNOTSUPP
 *                           (a file system without it), uncounted.
 *   ELM_FAULT_MIN_SIZE=BYTES  count only allocations of at least BYTES.
 *   ELM_FAULT_LOG=FILE      at exit, appends "KIND COUNT" and, when a fault
 *                           was injected, "injected KIND N in OBJECT
 *                           (SYMBOL)" to FILE.
 *
 * Only the callers' own calls are seen: glibc's internal calls (fopen's
 * open, stdio's write) bypass the PLT and are not counted.
 *
 * Built three ways (Makefile):
 *   libelm-inject.so  (default) LD_PRELOAD: every object's calls are seen,
 *                     ELM_FAULT_SCOPE picks the callers. An LD_PRELOAD
 *                     allocator cannot run with AddressSanitizer's runtime
 *                     (ahead of it: SIGSEGV in its start-up; behind it: no
 *                     call reaches the injector), so under ASan:
 *   inject-wrap.o     -DELM_INJECT_WRAP, linked into the ASan build's
 *                     elm-bake and elm-apply with -Wl,--wrap=malloc,... (the
 *                     list is INJECT_WRAP_SYMS in the Makefile): the calls of
 *                     the program's own objects (scope "exe") reach
 *                     __wrap_X here, which calls __real_X, i.e. ASan's
 *                     interceptor. The __wrap_ symbols are exported so that
 *                     elm-oiio.so (linked with the same --wrap list) binds
 *                     to them too (scope "elm-oiio").
 *   inject-pass.o     -DELM_INJECT_WRAP -DELM_INJECT_PASSTHRU: the __wrap_
 *                     symbols for elm-oiio.so when the program that loads it
 *                     has none (the ASan build's unit tests): straight to
 *                     __real_X, nothing counted or failed.
 * Third-party libraries (tinygltf, OpenEXR, libpng, Mesa) are only reached
 * by the LD_PRELOAD build.
 */
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <link.h>
#include <malloc.h>
#include <atomic>
#include <new>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <pthread.h>
#include <stdint.h>
#include <sys/types.h>
#include <sys/uio.h>
#include <unistd.h>

#ifdef ELM_INJECT_WRAP
// the program's own call of X is linked to __wrap_X; __real_X is X itself
#define DEF(name) __wrap_##name
#define REAL(name) (&__real_##name)
#define REAL_DECL(name) decltype(::name) __real_##name;
extern "C" {
REAL_DECL(malloc) REAL_DECL(calloc) REAL_DECL(realloc) REAL_DECL(aligned_alloc) REAL_DECL(memalign)
REAL_DECL(posix_memalign) REAL_DECL(realpath) REAL_DECL(write) REAL_DECL(pwrite) REAL_DECL(writev)
REAL_DECL(read) REAL_DECL(pread) REAL_DECL(open) REAL_DECL(open64) REAL_DECL(openat) REAL_DECL(openat64)
REAL_DECL(dup) REAL_DECL(pipe) REAL_DECL(dlopen) REAL_DECL(fsync) REAL_DECL(fdatasync) REAL_DECL(rename)
REAL_DECL(renameat) REAL_DECL(linkat) REAL_DECL(link)
void *__real__Znwm(size_t);
void *__real__Znam(size_t);
void *__real__ZnwmRKSt9nothrow_t(size_t, const std::nothrow_t &) noexcept;
void *__real__ZnamRKSt9nothrow_t(size_t, const std::nothrow_t &) noexcept;
}
#else
#define DEF(name) name
#define REAL(name) ((decltype(&::name))next(#name))
#endif

namespace {

enum Kind { K_ALLOC, K_WRITE, K_READ, K_OPEN, K_FSYNC, K_LINK, K_DLOPEN, K_COUNT };
const char *const kind_names[K_COUNT] = { "alloc", "write", "read", "open", "fsync", "link", "dlopen" };

struct Config {
    int ready;                  // 0 before init, 1 after
    int kind;                   // the kind to fail, -1 none
    long target;                // N, 0 = count only, -1 = every other
    int err;                    // errno to set; 0 with is_short
    int is_short;
    char scope[512];
    char log[1024];
    size_t min_size;
};

Config cfg = { 0, -1, 0, 0, 0, "", "", 0 };
__thread size_t alloc_size;  // the size of the allocation being decided
std::atomic<long> counts[K_COUNT];
std::atomic<int> injected;
void *injected_caller;
long injected_n;
__thread int busy;              // inside the injector: do not count

int resolving;                  // looking up the real allocator

#ifndef ELM_INJECT_WRAP
// A small arena for the allocations dlsym may make before the real
// allocator is known; never handed back.
alignas(16) char arena[1 << 20];
size_t arena_used;

typedef void *(*malloc_fn)(size_t);
typedef void *(*calloc_fn)(size_t, size_t);
typedef void *(*realloc_fn)(void *, size_t);
typedef void (*free_fn)(void *);
malloc_fn real_malloc;
calloc_fn real_calloc;
realloc_fn real_realloc;
free_fn real_free;
#endif

const struct { const char *name; int value; } errnos[] = {
    { "ENOMEM", ENOMEM }, { "ENOSPC", ENOSPC }, { "EIO", EIO }, { "EINTR", EINTR },
    { "EFBIG", EFBIG }, { "EMFILE", EMFILE }, { "ENFILE", ENFILE }, { "EACCES", EACCES },
    { "EDQUOT", EDQUOT }, { "EAGAIN", EAGAIN }, { "EROFS", EROFS }, { "EPERM", EPERM },
    { "EXDEV", EXDEV }, { "ENOENT", ENOENT }, { "EBADF", EBADF },
};

#ifndef ELM_INJECT_WRAP
void *arena_alloc(size_t n)
{
    n = (n + 15) & ~(size_t)15;
    if (arena_used + n > sizeof arena)
        return NULL;
    void *p = arena + arena_used;
    arena_used += n;
    return p;
}

int in_arena(const void *p)
{
    return (const char *)p >= arena && (const char *)p < arena + sizeof arena;
}

void resolve(void)
{
    // retried until all four are known: under AddressSanitizer the first
    // calls come from its own start-up, before RTLD_NEXT can find them
    if ((real_malloc && real_calloc && real_realloc && real_free) || resolving)
        return;
    resolving = 1;
    real_calloc = (calloc_fn)dlsym(RTLD_NEXT, "calloc");
    real_realloc = (realloc_fn)dlsym(RTLD_NEXT, "realloc");
    real_free = (free_fn)dlsym(RTLD_NEXT, "free");
    real_malloc = (malloc_fn)dlsym(RTLD_NEXT, "malloc");
    resolving = 0;
}
#endif

void parse_config(void)
{
    // getenv does not allocate
    const char *spec = getenv("ELM_FAULT");
    const char *scope = getenv("ELM_FAULT_SCOPE");
    const char *log = getenv("ELM_FAULT_LOG");
    if (scope)
        snprintf(cfg.scope, sizeof cfg.scope, "%s", scope);
    if (log)
        snprintf(cfg.log, sizeof cfg.log, "%s", log);
    const char *min = getenv("ELM_FAULT_MIN_SIZE");
    if (min)
        cfg.min_size = (size_t)strtoull(min, NULL, 10);
    if (spec) {
        char buf[128];
        snprintf(buf, sizeof buf, "%s", spec);
        char *a = buf, *b = strchr(a, ':'), *c = b ? strchr(b + 1, ':') : NULL;
        if (b)
            *b++ = '\0';
        if (c)
            *c++ = '\0';
        for (int k = 0; k < K_COUNT; k++)
            if (strcmp(a, kind_names[k]) == 0)
                cfg.kind = k;
        if (b && strcmp(b, "every") == 0)
            cfg.target = -1;
        else if (b)
            cfg.target = strtol(b, NULL, 10);
        if (c && strcmp(c, "short") == 0)
            cfg.is_short = 1;
        else if (c)
            for (size_t i = 0; i < sizeof errnos / sizeof errnos[0]; i++)
                if (strcmp(c, errnos[i].name) == 0)
                    cfg.err = errnos[i].value;
        if (cfg.kind < 0 || (!cfg.err && !cfg.is_short)) {
            static const char msg[] = "inject: bad ELM_FAULT (KIND:N:WHAT)\n";
            (void)!::write(2, msg, sizeof msg - 1);
            _exit(125);
        }
    }
    cfg.ready = 1;
}

// Is the caller at address ret in scope? The loaded objects' address
// ranges are cached (dladdr would search the symbol tables on every call)
// and rebuilt when an address falls outside all of them (a new dlopen).
struct Range {
    uintptr_t lo, hi;
    int in;                     // the object is in scope
};
Range ranges[1024];
int nranges;
pthread_mutex_t ranges_lock = PTHREAD_MUTEX_INITIALIZER;

int object_in_scope(const char *name, int exe)
{
    char list[512];
    snprintf(list, sizeof list, "%s", cfg.scope);
    char *save = NULL;
    for (char *tok = strtok_r(list, ",", &save); tok; tok = strtok_r(NULL, ",", &save))
        if (strcmp(tok, "exe") == 0 ? exe : (!exe && strstr(name, tok) != NULL))
            return 1;
    return 0;
}

int add_object(struct dl_phdr_info *info, size_t, void *)
{
    if (nranges >= (int)(sizeof ranges / sizeof ranges[0]))
        return 1;
    uintptr_t lo = UINTPTR_MAX, hi = 0;
    for (int i = 0; i < info->dlpi_phnum; i++) {
        const ElfW(Phdr) *ph = &info->dlpi_phdr[i];
        if (ph->p_type != PT_LOAD)
            continue;
        uintptr_t a = info->dlpi_addr + ph->p_vaddr;
        if (a < lo)
            lo = a;
        if (a + ph->p_memsz > hi)
            hi = a + ph->p_memsz;
    }
    if (lo >= hi)
        return 0;
    // the first object is the main program
    int exe = nranges == 0;
    ranges[nranges].lo = lo;
    ranges[nranges].hi = hi;
    ranges[nranges].in = object_in_scope(info->dlpi_name ? info->dlpi_name : "", exe);
    nranges++;
    return 0;
}

int in_scope(void *ret)
{
    if (!cfg.scope[0])
        return 1;
    uintptr_t a = (uintptr_t)ret;
    pthread_mutex_lock(&ranges_lock);
    int found = -1;
    for (int pass = 0; pass < 2 && found < 0; pass++) {
        for (int i = 0; i < nranges && found < 0; i++)
            if (a >= ranges[i].lo && a < ranges[i].hi)
                found = ranges[i].in;
        if (found < 0 && pass == 0) {
            nranges = 0;
            dl_iterate_phdr(add_object, NULL);
        }
    }
    pthread_mutex_unlock(&ranges_lock);
    return found > 0;
}

// Should this call (kind, from ret) fail? Sets errno when it should.
int should_fail(int kind, void *ret)
{
#ifdef ELM_INJECT_PASSTHRU
    (void)kind, (void)ret;
    return 0;
#endif
    if (busy || resolving)
        return 0;
    if (!cfg.ready) {
        busy = 1;
        parse_config();
        busy = 0;
    }
    if (cfg.kind != kind && cfg.target == 0 && !cfg.log[0])
        return 0;
    if (kind == K_ALLOC && alloc_size < cfg.min_size)
        return 0;
    busy = 1;
    int counted = in_scope(ret);
    busy = 0;
    if (!counted)
        return 0;
    long n = counts[kind].fetch_add(1) + 1;
    if (cfg.kind != kind)
        return 0;
    if (cfg.target == -1) {
        if (n % 2 == 1) {
            errno = EINTR;
            return 1;
        }
        return 0;
    }
    if (n != cfg.target)
        return 0;
    int expect = 0;
    if (!injected.compare_exchange_strong(expect, 1))
        return 0;
    injected_caller = ret;
    injected_n = n;
    errno = cfg.err ? cfg.err : errno;
    return 1;
}

#ifndef ELM_INJECT_WRAP
void *next(const char *name)
{
    busy++;
    void *f = dlsym(RTLD_NEXT, name);
    busy--;
    return f;
}
#endif

struct Reporter {
    ~Reporter()
    {
#ifdef ELM_INJECT_PASSTHRU
        return;
#endif
        if (!cfg.ready) {       // a run without a counted call
            busy = 1;
            parse_config();
        }
        if (!cfg.log[0])
            return;
        busy = 1;
        int fd = ::open(cfg.log, O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
        if (fd < 0)
            return;
        char line[1024];
        for (int k = 0; k < K_COUNT; k++) {
            int n = snprintf(line, sizeof line, "%s %ld\n", kind_names[k], counts[k].load());
            (void)!::write(fd, line, (size_t)n);
        }
        if (injected.load()) {
            Dl_info info;
            memset(&info, 0, sizeof info);
            const char *obj = "?", *sym = "?";
            if (dladdr(injected_caller, &info)) {
                if (info.dli_fname && info.dli_fname[0])
                    obj = info.dli_fname;
                if (info.dli_sname)
                    sym = info.dli_sname;
            }
            uintptr_t off = (uintptr_t)injected_caller - (uintptr_t)info.dli_fbase;
            int n = snprintf(line, sizeof line, "injected %s %ld in %s+0x%lx (%s)\n", kind_names[cfg.kind],
                             injected_n, obj, (unsigned long)off, sym);
            (void)!::write(fd, line, (size_t)n);
        }
        ::close(fd);
    }
};
Reporter reporter;

} // namespace

#define RET __builtin_return_address(0)

extern "C" {

#ifdef ELM_INJECT_WRAP
// free is not wrapped: every block comes from the real allocator
void *__wrap_malloc(size_t n)
{
    alloc_size = n;
    if (should_fail(K_ALLOC, RET))
        return NULL;
    return __real_malloc(n);
}

void *__wrap_calloc(size_t a, size_t b)
{
    alloc_size = a * b;
    if (should_fail(K_ALLOC, RET))
        return NULL;
    return __real_calloc(a, b);
}

void *__wrap_realloc(void *p, size_t n)
{
    alloc_size = n;
    if (should_fail(K_ALLOC, RET))
        return NULL;
    return __real_realloc(p, n);
}
#else
void *malloc(size_t n)
{
    resolve();
    malloc_fn f = real_malloc;
    if (!f)
        return arena_alloc(n);
    alloc_size = n;
    if (should_fail(K_ALLOC, RET))
        return NULL;
    return f(n);
}

void *calloc(size_t a, size_t b)
{
    resolve();
    calloc_fn f = real_calloc;
    if (!f) {
        void *p = arena_alloc(a * b);
        if (p)
            memset(p, 0, a * b);
        return p;
    }
    alloc_size = a * b;
    if (should_fail(K_ALLOC, RET))
        return NULL;
    return f(a, b);
}

void *realloc(void *p, size_t n)
{
    resolve();
    if (in_arena(p)) {
        void *q = malloc(n);
        if (q)
            memcpy(q, p, n);   // the arena is larger than anything put in it
        return q;
    }
    alloc_size = n;
    realloc_fn f = real_realloc;
    if (!f)
        return NULL;
    if (should_fail(K_ALLOC, RET))
        return NULL;
    return f(p, n);
}

void free(void *p)
{
    resolve();
    if (!p || in_arena(p) || !real_free)
        return;
    real_free(p);
}
#endif

void *DEF(aligned_alloc)(size_t al, size_t n)
{
    static auto f = REAL(aligned_alloc);
    alloc_size = n;
    if (should_fail(K_ALLOC, RET))
        return NULL;
    return f(al, n);
}

void *DEF(memalign)(size_t al, size_t n)
{
    static auto f = REAL(memalign);
    alloc_size = n;
    if (should_fail(K_ALLOC, RET))
        return NULL;
    return f(al, n);
}

int DEF(posix_memalign)(void **out, size_t al, size_t n)
{
    static auto f = REAL(posix_memalign);
    alloc_size = n;
    if (should_fail(K_ALLOC, RET))
        return ENOMEM;
    return f(out, al, n);
}

char *DEF(strdup)(const char *s)
{
    alloc_size = strlen(s) + 1;
    if (should_fail(K_ALLOC, RET))
        return NULL;
    size_t n = strlen(s) + 1;
    busy++;
    char *d = (char *)malloc(n);
    busy--;
    if (d)
        memcpy(d, s, n);
    return d;
}

char *DEF(strndup)(const char *s, size_t max)
{
    alloc_size = strnlen(s, max) + 1;
    if (should_fail(K_ALLOC, RET))
        return NULL;
    size_t n = strnlen(s, max);
    busy++;
    char *d = (char *)malloc(n + 1);
    busy--;
    if (d) {
        memcpy(d, s, n);
        d[n] = '\0';
    }
    return d;
}

char *DEF(realpath)(const char *path, char *resolved)
{
    static auto f = REAL(realpath);
    alloc_size = PATH_MAX;
    if (!resolved && should_fail(K_ALLOC, RET))
        return NULL;
    busy++;
    char *r = f(path, resolved);
    busy--;
    return r;
}

/* ---- writes and reads ---- */
static ssize_t short_len(size_t n)
{
    return n > 1 ? (ssize_t)(n / 2) : (ssize_t)n;
}

ssize_t DEF(write)(int fd, const void *buf, size_t n)
{
    static auto f = REAL(write);
    if (should_fail(K_WRITE, RET)) {
        if (!cfg.is_short || cfg.target == -1)
            return -1;
        return f(fd, buf, (size_t)short_len(n));
    }
    return f(fd, buf, n);
}

ssize_t DEF(pwrite)(int fd, const void *buf, size_t n, off_t off)
{
    static auto f = REAL(pwrite);
    if (should_fail(K_WRITE, RET)) {
        if (!cfg.is_short || cfg.target == -1)
            return -1;
        return f(fd, buf, (size_t)short_len(n), off);
    }
    return f(fd, buf, n, off);
}

ssize_t DEF(pwrite64)(int fd, const void *buf, size_t n, off_t off)
{
    return pwrite(fd, buf, n, off);
}

ssize_t DEF(writev)(int fd, const struct iovec *iov, int cnt)
{
    static auto f = REAL(writev);
    if (should_fail(K_WRITE, RET)) {
        if (!cfg.is_short || cfg.target == -1 || cnt < 1)
            return -1;
        return f(fd, iov, 1) > 0 ? (ssize_t)iov[0].iov_len : -1;
    }
    return f(fd, iov, cnt);
}

ssize_t DEF(read)(int fd, void *buf, size_t n)
{
    static auto f = REAL(read);
    if (should_fail(K_READ, RET)) {
        if (!cfg.is_short || cfg.target == -1)
            return -1;
        return f(fd, buf, (size_t)short_len(n));
    }
    return f(fd, buf, n);
}

ssize_t DEF(pread)(int fd, void *buf, size_t n, off_t off)
{
    static auto f = REAL(pread);
    if (should_fail(K_READ, RET)) {
        if (!cfg.is_short || cfg.target == -1)
            return -1;
        return f(fd, buf, (size_t)short_len(n), off);
    }
    return f(fd, buf, n, off);
}

ssize_t DEF(pread64)(int fd, void *buf, size_t n, off_t off)
{
    return pread(fd, buf, n, off);
}

/* ---- descriptors ---- */
static int no_tmpfile(int flags)
{
    static int on = -1;
    if (on < 0) {
        const char *v = getenv("ELM_FAULT_NO_TMPFILE");
        on = v && *v == '1';
    }
    if (!on || (flags & O_TMPFILE) != O_TMPFILE)
        return 0;
    errno = EOPNOTSUPP;
    return 1;
}

int DEF(open)(const char *path, int flags, ...)
{
    static auto f = REAL(open);
    mode_t mode = 0;
    if (flags & (O_CREAT | O_TMPFILE)) {
        va_list ap;
        va_start(ap, flags);
        mode = (mode_t)va_arg(ap, int);
        va_end(ap);
    }
    if (no_tmpfile(flags))
        return -1;
    if (should_fail(K_OPEN, RET))
        return -1;
    return f(path, flags, mode);
}

int DEF(open64)(const char *path, int flags, ...)
{
    mode_t mode = 0;
    if (flags & (O_CREAT | O_TMPFILE)) {
        va_list ap;
        va_start(ap, flags);
        mode = (mode_t)va_arg(ap, int);
        va_end(ap);
    }
    static auto f = REAL(open64);
    if (should_fail(K_OPEN, RET))
        return -1;
    return f(path, flags, mode);
}

int DEF(openat)(int dir, const char *path, int flags, ...)
{
    static auto f = REAL(openat);
    mode_t mode = 0;
    if (flags & (O_CREAT | O_TMPFILE)) {
        va_list ap;
        va_start(ap, flags);
        mode = (mode_t)va_arg(ap, int);
        va_end(ap);
    }
    if (no_tmpfile(flags))
        return -1;
    if (should_fail(K_OPEN, RET))
        return -1;
    return f(dir, path, flags, mode);
}

int DEF(openat64)(int dir, const char *path, int flags, ...)
{
    static auto f = REAL(openat64);
    mode_t mode = 0;
    if (flags & (O_CREAT | O_TMPFILE)) {
        va_list ap;
        va_start(ap, flags);
        mode = (mode_t)va_arg(ap, int);
        va_end(ap);
    }
    if (should_fail(K_OPEN, RET))
        return -1;
    return f(dir, path, flags, mode);
}

int DEF(dup)(int fd)
{
    static auto f = REAL(dup);
    if (should_fail(K_OPEN, RET))
        return -1;
    return f(fd);
}

int DEF(pipe)(int fds[2])
{
    static auto f = REAL(pipe);
    if (should_fail(K_OPEN, RET))
        return -1;
    return f(fds);
}

void *DEF(dlopen)(const char *file, int mode)
{
    static auto f = REAL(dlopen);
    // dlopen(NULL) and RTLD_NOLOAD look-ups open nothing
    if (file && !(mode & RTLD_NOLOAD) && should_fail(K_DLOPEN, RET)) {
        return NULL;    // errno set; dlerror() has nothing new
    }
    busy++;
    void *h = f(file, mode);
    busy--;
    return h;
}

int DEF(fsync)(int fd)
{
    static auto f = REAL(fsync);
    if (should_fail(K_FSYNC, RET))
        return -1;
    return f(fd);
}

int DEF(fdatasync)(int fd)
{
    static auto f = REAL(fdatasync);
    if (should_fail(K_FSYNC, RET))
        return -1;
    return f(fd);
}

int DEF(rename)(const char *a, const char *b)
{
    static auto f = REAL(rename);
    if (should_fail(K_LINK, RET))
        return -1;
    return f(a, b);
}

int DEF(renameat)(int da, const char *a, int db, const char *b)
{
    static auto f = REAL(renameat);
    if (should_fail(K_LINK, RET))
        return -1;
    return f(da, a, db, b);
}

int DEF(linkat)(int da, const char *a, int db, const char *b, int flags)
{
    static auto f = REAL(linkat);
    if (should_fail(K_LINK, RET))
        return -1;
    return f(da, a, db, b, flags);
}

int DEF(link)(const char *a, const char *b)
{
    static auto f = REAL(link);
    if (should_fail(K_LINK, RET))
        return -1;
    return f(a, b);
}

} // extern "C"

/* ---- C++ allocation ---- */
#ifdef ELM_INJECT_WRAP
// operator new of the program's own code (the mangled names), to the real
// operator new (ASan pairs it with operator delete, which is not wrapped)
extern "C" {
void *__wrap__Znwm(size_t n)
{
    alloc_size = n;
    if (should_fail(K_ALLOC, RET))
        throw std::bad_alloc();
    return __real__Znwm(n);
}

void *__wrap__Znam(size_t n)
{
    alloc_size = n;
    if (should_fail(K_ALLOC, RET))
        throw std::bad_alloc();
    return __real__Znam(n);
}

void *__wrap__ZnwmRKSt9nothrow_t(size_t n, const std::nothrow_t &t) noexcept
{
    alloc_size = n;
    if (should_fail(K_ALLOC, RET))
        return NULL;
    return __real__ZnwmRKSt9nothrow_t(n, t);
}

void *__wrap__ZnamRKSt9nothrow_t(size_t n, const std::nothrow_t &t) noexcept
{
    alloc_size = n;
    if (should_fail(K_ALLOC, RET))
        return NULL;
    return __real__ZnamRKSt9nothrow_t(n, t);
}
}
#else
void *operator new(size_t n)
{
    alloc_size = n;
    if (should_fail(K_ALLOC, RET))
        throw std::bad_alloc();
    busy++;
    void *p = malloc(n ? n : 1);
    busy--;
    if (!p)
        throw std::bad_alloc();
    return p;
}

void *operator new[](size_t n)
{
    alloc_size = n;
    if (should_fail(K_ALLOC, RET))
        throw std::bad_alloc();
    busy++;
    void *p = malloc(n ? n : 1);
    busy--;
    if (!p)
        throw std::bad_alloc();
    return p;
}

void *operator new(size_t n, const std::nothrow_t &) noexcept
{
    alloc_size = n;
    if (should_fail(K_ALLOC, RET))
        return NULL;
    busy++;
    void *p = malloc(n ? n : 1);
    busy--;
    return p;
}

void *operator new[](size_t n, const std::nothrow_t &) noexcept
{
    alloc_size = n;
    if (should_fail(K_ALLOC, RET))
        return NULL;
    busy++;
    void *p = malloc(n ? n : 1);
    busy--;
    return p;
}

void operator delete(void *p) noexcept { free(p); }
void operator delete[](void *p) noexcept { free(p); }
void operator delete(void *p, size_t) noexcept { free(p); }
void operator delete[](void *p, size_t) noexcept { free(p); }
#endif
