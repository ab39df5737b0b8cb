/* common.c - diagnostics, exit codes, signals and parsers of the elm commands. */
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "../formats/formats.h"
#include "common.h"

const char *cli_prog = "elm";
int cli_verbosity = 1;
int cli_progress = 0;
static int progress_shown;

/* The code point of the UTF-8 sequence at p (n bytes left), its length in
 * *len; -1 (and *len 1) for a byte that starts no valid sequence
 * (overlong forms, surrogates and values over U+10FFFF are invalid). */
static long utf8_next(const unsigned char *p, size_t n, size_t *len)
{
    *len = 1;
    unsigned c = p[0];
    if (c < 0x80)
        return (long)c;
    size_t k = c >= 0xc2 && c <= 0xdf ? 2 : c >= 0xe0 && c <= 0xef ? 3 : c >= 0xf0 && c <= 0xf4 ? 4 : 0;
    if (!k || n < k)
        return -1;
    long cp = (long)(c & (0x7f >> k));
    for (size_t i = 1; i < k; i++) {
        if ((p[i] & 0xc0) != 0x80)
            return -1;
        cp = (cp << 6) | (p[i] & 0x3f);
    }
    if ((k == 3 && cp < 0x800) || (k == 4 && (cp < 0x10000 || cp > 0x10ffff)) || (cp >= 0xd800 && cp <= 0xdfff))
        return -1;
    *len = k;
    return cp;
}

/* Code points that act on a terminal or mislead a reader: C0 and C1
 * controls, DEL, the line and paragraph separators and the bidirectional
 * controls (which reorder what is shown). */
static int hostile_cp(long cp)
{
    return cp < 0x20 || (cp >= 0x7f && cp <= 0x9f) || cp == 0x061c || cp == 0x200e || cp == 0x200f ||
           (cp >= 0x2028 && cp <= 0x202e) || (cp >= 0x2066 && cp <= 0x2069);
}

int cli_escape(FILE *f, const char *s, size_t n, cli_esc mode)
{
    const unsigned char *p = (const unsigned char *)s;
    int ok = 1;
    for (size_t i = 0; i < n;) {
        size_t len;
        long cp = utf8_next(p + i, n - i, &len);
        if (mode == CLI_ESC_MAKE) {
            /* make cannot name a file with a control byte in it at all */
            if (cp >= 0 && (cp < 0x20 || cp == 0x7f)) {
                ok = 0;
                fputc('?', f);
            } else if (p[i] == '$') {
                fputs("$$", f);
            } else {
                if (p[i] == ' ' || p[i] == '\t' || p[i] == '#' || p[i] == ':' ||
                    (p[i] == '\\' && i + 1 < n && strchr(" #:", p[i + 1])))
                    fputc('\\', f);
                fwrite(p + i, 1, len, f);
            }
        } else if (mode == CLI_ESC_JSON) {
            if (cp < 0)
                fputs("\\ufffd", f);  /* JSON text is UTF-8: the byte cannot stay */
            else if (cp == '"' || cp == '\\')
                fprintf(f, "\\%c", (int)cp);
            else if (cp == '\n')
                fputs("\\n", f);
            else if (cp == '\t')
                fputs("\\t", f);
            else if (hostile_cp(cp))
                fprintf(f, "\\u%04lx", cp);
            else
                fwrite(p + i, 1, len, f);
        } else {
            if (cp < 0)
                fprintf(f, "\\x%02x", p[i]);
            else if (cp == '\n')
                fputs("\\n", f);
            else if (cp == '\t')
                fputs("\\t", f);
            else if (cp < 0x80 && hostile_cp(cp))
                fprintf(f, "\\x%02lx", cp);
            else if (hostile_cp(cp))
                fprintf(f, "\\u%04lx", cp);
            else
                fwrite(p + i, 1, len, f);
        }
        i += len;
    }
    return ok;
}

static void vmsg(const char *fmt, va_list ap)
{
    if (progress_shown)
        cli_progress_done();
    /* The message holds names and texts from the input files and from
     * libraries: every byte goes through cli_escape. */
    char buf[4096];
    va_list aq;
    va_copy(aq, ap);
    int n = vsnprintf(buf, sizeof buf, fmt, ap);
    char *text = buf;
    if (n >= (int)sizeof buf) {
        char *big = malloc((size_t)n + 1);
        if (big && vsnprintf(big, (size_t)n + 1, fmt, aq) == n)
            text = big;
        else
            free(big);
    }
    va_end(aq);
    if (n < 0) {
        buf[0] = '\0';
        n = 0;
    }
    size_t len = text == buf && (size_t)n >= sizeof buf ? sizeof buf - 1 : (size_t)n;
    fprintf(stderr, "%s: ", cli_prog);
    cli_escape(stderr, text, len, CLI_ESC_TEXT);
    fputc('\n', stderr);
    if (text != buf)
        free(text);
}

void cli_start(const char *prog)
{
    cli_prog = prog;
    /* Line-buffered stderr: a message leaves in one write(2), not one per
     * escaped piece (unbuffered stderr made a -v run about 1000 system
     * calls), and lines of concurrent runs sharing a log do not interleave
     * inside a line. Progress lines flush themselves. */
    static char buf[8192];
    setvbuf(stderr, buf, _IOLBF, sizeof buf);
}

int cli_stdout_done(void)
{
    /* stdio reports a failed write (a full disk, a closed descriptor)
     * only here: at the flush and the close */
    int bad = fflush(stdout) != 0 || ferror(stdout);
    int e = errno;
    if (fclose(stdout) != 0 && !bad) {
        bad = 1;
        e = errno;
    }
    if (!bad)
        return EXIT_OK;
    cli_error("standard output: %s", strerror(e ? e : EIO));
    return EXIT_OUTPUT;
}

unsigned cli_error_count;

void cli_fail(elm_status st, unsigned before, const char *what)
{
    if (cli_error_count == before)
        cli_error("%s: %s", what, elm_status_string(st));
}

int cli_exit(int rc)
{
    if (rc != EXIT_OK && !cli_error_count)
        cli_error("failed (exit %d) without a more precise message", rc);
    return rc;
}

void cli_error(const char *fmt, ...)
{
    cli_error_count++;
    va_list ap;
    va_start(ap, fmt);
    vmsg(fmt, ap);
    va_end(ap);
}

void cli_warn(const char *fmt, ...)
{
    if (cli_verbosity < 1)
        return;
    va_list ap;
    va_start(ap, fmt);
    vmsg(fmt, ap);
    va_end(ap);
}

void cli_info(const char *fmt, ...)
{
    if (cli_verbosity < 2)
        return;
    va_list ap;
    va_start(ap, fmt);
    vmsg(fmt, ap);
    va_end(ap);
}

static void log_fn(void *user, int level, const char *message)
{
    (void)user;
    if (level == 0)
        cli_error("%s", message);
    else if (level == 1)
        cli_warn("warning: %s", message);
    else if (level == 2)
        cli_warn("note: %s", message);
    else
        cli_info("%s", message);
}

elm_log cli_log(void)
{
    elm_log l = { log_fn, NULL };
    return l;
}

int cli_exit_for(elm_status st)
{
    switch (st) {
    case ELM_OK: return EXIT_OK;
    case ELM_ERR_IO:
    case ELM_ERR_PARSE:
    case ELM_ERR_INVALID_SCENE:
    case ELM_ERR_UNSUPPORTED:
    case ELM_ERR_NOT_FOUND:
    case ELM_ERR_INVALID_ARGUMENT: return EXIT_INPUT;
    case ELM_ERR_LIMIT:
    case ELM_ERR_OUT_OF_MEMORY: return EXIT_LIMIT;
    case ELM_ERR_GL: return EXIT_RENDER;
    default: return EXIT_FAILURE_OTHER;
    }
}

static void on_signal(int sig)
{
    elm_atomic_cleanup_all();
    signal(sig, SIG_DFL);
    raise(sig);
}

/* A crash (in practice: a library that aborts or dereferences NULL when
 * an allocation fails, e.g. LLVM's "out of memory" handler or a
 * std::bad_alloc that escapes a noexcept function): named temps are
 * removed, one line says so, and the process dies by the same signal.
 * async-signal-safe: write(2), unlink(2), raise(3). */
static void on_crash(int sig)
{
    elm_atomic_cleanup_all();
    char msg[200];
    size_t n = 0;
    const char *parts[] = { cli_prog, ": fatal: ",
                            sig == SIGABRT ? "aborted" : sig == SIGSEGV ? "segmentation fault"
                            : sig == SIGBUS ? "bus error" : sig == SIGFPE ? "arithmetic exception"
                            : "illegal instruction",
                            " (inside a library; out of memory?): no output was written\n" };
    for (size_t i = 0; i < sizeof parts / sizeof parts[0]; i++)
        for (const char *p = parts[i]; *p && n < sizeof msg; p++)
            msg[n++] = *p;
    (void)!write(2, msg, n);
    signal(sig, SIG_DFL);
    raise(sig);
}

void cli_install_signals(void)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    const int sigs[] = { SIGINT, SIGTERM, SIGHUP, SIGQUIT };
    for (size_t i = 0; i < sizeof sigs / sizeof sigs[0]; i++)
        sigaction(sigs[i], &sa, NULL);
#ifndef __SANITIZE_ADDRESS__
    /* (under AddressSanitizer its own report is worth more) */
    sa.sa_handler = on_crash;
    sa.sa_flags = SA_RESETHAND;
    const int crashes[] = { SIGABRT, SIGSEGV, SIGBUS, SIGFPE, SIGILL };
    for (size_t i = 0; i < sizeof crashes / sizeof crashes[0]; i++)
        sigaction(crashes[i], &sa, NULL);
#endif
    /* A closed pipe is an error we report, not a silent death; so is a
     * file-size limit (ulimit -f): write then fails with EFBIG and the
     * temp file is removed like on any other write error. */
    signal(SIGPIPE, SIG_IGN);
    signal(SIGXFSZ, SIG_IGN);
}

int cli_parse_uint(const char *s, unsigned long max, unsigned long *out)
{
    if (!s || !*s || *s == '-' || *s == '+')
        return 0;
    char *end;
    errno = 0;
    unsigned long v = strtoul(s, &end, 10);
    if (errno || *end || v > max)
        return 0;
    *out = v;
    return 1;
}

int cli_parse_double(const char *s, double *out)
{
    if (!s || !*s)
        return 0;
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (errno || *end || !isfinite(v))
        return 0;
    *out = v;
    return 1;
}

int cli_parse_doubles(const char *s, double *out, int n)
{
    char buf[256];
    if (!s || strlen(s) >= sizeof buf)
        return 0;
    strcpy(buf, s);
    int k = 0;
    char *save = NULL;
    for (char *tok = strtok_r(buf, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
        if (k >= n || !cli_parse_double(tok, &out[k]))
            return 0;
        k++;
    }
    /* "1,,2" or a trailing comma: strtok would hide them */
    size_t commas = 0;
    for (const char *p = s; *p; p++)
        commas += *p == ',';
    return (int)commas == k - 1 ? k : 0;
}

double cli_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

uint64_t cli_fnv(uint64_t h, const void *data, size_t n)
{
    const unsigned char *p = data;
    for (size_t i = 0; i < n; i++) {
        h ^= p[i];
        h *= 0x100000001b3ull;
    }
    return h;
}

void cli_sanitize(const char *name, char *out, size_t out_size)
{
    elm_file_name_safe(name, out, out_size);
}

void cli_progress_line(const char *fmt, ...)
{
    if (!cli_progress || cli_verbosity < 1)
        return;
    char buf[256];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    if (cli_progress == 2) {    /* not a terminal: plain lines, no escapes */
        fprintf(stderr, "%s: ", cli_prog);
        cli_escape(stderr, buf, strlen(buf), CLI_ESC_TEXT);
        fputc('\n', stderr);
        return;
    }
    fputs("\r\033[K", stderr);
    cli_escape(stderr, buf, strlen(buf), CLI_ESC_TEXT);
    fflush(stderr);
    progress_shown = 1;
}

void cli_progress_done(void)
{
    if (progress_shown) {
        fprintf(stderr, "\r\033[K");
        fflush(stderr);
        progress_shown = 0;
    }
}

int cli_paths_add(cli_paths *l, const char *path)
{
    for (size_t i = 0; i < l->count; i++)
        if (strcmp(l->items[i], path) == 0)
            return 1;
    if (l->count == l->cap) {
        size_t cap = l->cap ? 2 * l->cap : 16;
        char **n = realloc(l->items, cap * sizeof *n);
        if (!n) {
            l->failed = 1;
            return 0;
        }
        l->items = n;
        l->cap = cap;
    }
    size_t len = strlen(path) + 1;
    char *d = malloc(len);
    if (!d) {
        l->failed = 1;
        return 0;
    }
    memcpy(d, path, len);
    l->items[l->count++] = d;
    return 1;
}

void cli_paths_add_real(cli_paths *l, const char *path)
{
    char *real = realpath(path, NULL);
    if (real) {
        cli_paths_add(l, real);
        free(real);
    }
}

void cli_paths_free(cli_paths *l)
{
    for (size_t i = 0; i < l->count; i++)
        free(l->items[i]);
    free(l->items);
    l->items = NULL;
    l->count = l->cap = 0;
    l->failed = 0;
}

void cli_paths_collect(void *user, const char *path)
{
    cli_paths_add(user, path);
}

/* One name of a depfile; 0 (after a message) when make cannot spell it. */
static int dep_name(FILE *f, const char *depfile, const char *p)
{
    if (cli_escape(f, p, strlen(p), CLI_ESC_MAKE))
        return 1;
    cli_error("%s: cannot name %s in a depfile: make has no spelling for a control character", depfile, p);
    return 0;
}

int cli_depfile_commit(const char *path, const cli_paths *targets, const cli_paths *deps)
{
    elm_atomic *a = NULL;
    elm_error err = { 0 };
    if (!cli_depfile_write(path, targets, deps, &a))
        return 0;
    if (elm_atomic_commit_all(&a, 1, &err) != ELM_OK) {
        cli_error("%s", err.message);
        return 0;
    }
    return 1;
}

int cli_depfile_write(const char *path, const cli_paths *targets, const cli_paths *deps, elm_atomic **out)
{
    elm_error err = { 0 };
    elm_atomic *a = NULL;
    int fd = -1;
    *out = NULL;
    if (targets->failed || deps->failed) {
        cli_error("%s: out of memory for the depfile's list of files", path);
        return 0;
    }
    if (elm_atomic_open(path, &a, &fd, &err) != ELM_OK) {
        cli_error("%s", err.message);
        return 0;
    }
    /* The atomic owns fd; write through a dup so fclose does not close it. */
    int fd2 = dup(fd);
    FILE *f = fd2 >= 0 ? fdopen(fd2, "w") : NULL;
    if (!f) {
        cli_error("%s: %s", path, strerror(errno));
        if (fd2 >= 0)
            close(fd2);
        elm_atomic_abort(a);
        return 0;
    }
    int ok = 1;
    for (size_t i = 0; i < targets->count && ok; i++) {
        if (i)
            fputc(' ', f);
        ok = dep_name(f, path, targets->items[i]);
    }
    fputc(':', f);
    for (size_t i = 0; i < deps->count && ok; i++) {
        fputs(" \\\n ", f);
        ok = dep_name(f, path, deps->items[i]);
    }
    fputc('\n', f);
    /* A phony target per prerequisite (like gcc -MP): a deleted or renamed
     * input then makes make rebuild instead of failing. */
    for (size_t i = 0; i < deps->count && ok; i++) {
        fputc('\n', f);
        ok = dep_name(f, path, deps->items[i]);
        fputs(":\n", f);
    }
    int e = ferror(f) ? errno : 0;
    if (fclose(f) != 0 && !e)
        e = errno;
    if (!ok || e) {
        if (ok)
            cli_error("%s: write error: %s", path, strerror(e ? e : EIO));
        elm_atomic_abort(a);
        return 0;
    }
    *out = a;
    return 1;
}

int cli_read_fd(int fd, uint64_t max, void **out, size_t *out_size)
{
    size_t cap = 1 << 16, n = 0;
    unsigned char *buf = malloc(cap);
    if (!buf)
        return 0;
    for (;;) {
        if (n == cap) {
            if ((uint64_t)cap >= max + 1) {
                free(buf);
                errno = EFBIG;
                return 0;
            }
            size_t ncap = cap * 2;
            unsigned char *nb = realloc(buf, ncap);
            if (!nb) {
                free(buf);
                errno = ENOMEM;
                return 0;
            }
            buf = nb;
            cap = ncap;
        }
        ssize_t r = read(fd, buf + n, cap - n);
        if (r < 0) {
            if (errno == EINTR)
                continue;
            int e = errno;
            free(buf);
            errno = e;
            return 0;
        }
        if (r == 0)
            break;
        n += (size_t)r;
        if ((uint64_t)n > max) {
            free(buf);
            errno = EFBIG;
            return 0;
        }
    }
    *out = buf;
    *out_size = n;
    return 1;
}

void cli_map_digest(const elm_scene *s, const elm_light *l, const elm_bake_params *p, char out[17])
{
    /* elm-bake records this in elm:inputDigest; elm-apply recomputes it. */
    elm_digest_compute(s, l, p, out);
}

int cli_parse_limit(const char *arg, elm_limits *l)
{
    const char *eq = strchr(arg, '=');
    if (!eq || eq == arg) {
        cli_error("--limit: need NAME=VALUE, not '%s'", arg);
        return 0;
    }
    size_t n = (size_t)(eq - arg);
    char num[64];
    snprintf(num, sizeof num, "%s", eq + 1);
    size_t len = strlen(num);
    unsigned shift = 0;
    if (len > 1) {
        const char *units = "KMGT";
        const char *u = strchr(units, num[len - 1]);
        if (u && num[len - 1]) {
            shift = 10u * (unsigned)(u - units + 1);
            num[len - 1] = '\0';
        }
    }
    unsigned long v;
    if (!cli_parse_uint(num, ULONG_MAX >> shift, &v) || v == 0) {
        cli_error("--limit: '%s' is not a positive integer (with an optional K, M, G or T)", eq + 1);
        return 0;
    }
    uint64_t value = (uint64_t)v << shift;
    static const struct { const char *name; int kind; } names[] = {
        { "file-bytes", 0 }, { "json-depth", 1 }, { "vertices", 2 }, { "indices", 3 },
        { "instances", 4 }, { "texture-dim", 5 }, { "texture-bytes", 6 }, { "memory-bytes", 7 },
    };
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        if (strlen(names[i].name) != n || strncmp(names[i].name, arg, n) != 0)
            continue;
        if ((names[i].kind == 1 || names[i].kind == 5) && value > UINT32_MAX) {
            cli_error("--limit: %.*s %llu is too large", (int)n, arg, (unsigned long long)value);
            return 0;
        }
        switch (names[i].kind) {
        case 0: l->max_file_bytes = value; break;
        case 1: l->max_json_depth = (uint32_t)value; break;
        case 2: l->max_vertices = value; break;
        case 3: l->max_indices = value; break;
        case 4: l->max_instances = value; break;
        case 5: l->max_texture_dim = (uint32_t)value; break;
        case 6: l->max_texture_bytes = value; break;
        default: l->max_memory_bytes = value; break;
        }
        return 1;
    }
    cli_error("--limit: unknown limit '%.*s' (file-bytes, json-depth, vertices, indices, instances, "
              "texture-dim, texture-bytes, memory-bytes)", (int)n, arg);
    return 0;
}

int cli_frame_format(const char *out, int bits, int have_bits, elm_frame_format *out_fmt)
{
    const char *slash = strrchr(out, '/');
    const char *leaf = slash ? slash + 1 : out;
    const char *ext = strrchr(leaf, '.');
    if (ext && strcasecmp(ext, ".exr") == 0)
        *out_fmt = ELM_FRAME_EXR;
    else if (ext && strcasecmp(ext, ".png") == 0)
        *out_fmt = bits == 16 ? ELM_FRAME_PNG16 : ELM_FRAME_PNG8;
    else {
        cli_error("-o %s: cannot tell the format: name a .exr or .png file", out);
        return 0;
    }
    if (*out_fmt == ELM_FRAME_EXR && have_bits) {
        cli_error("--bits applies to PNG output only (EXR is 32-bit float)");
        return 0;
    }
    return 1;
}

int cli_view_check(const cli_view_check_desc *d, double dir[3])
{
    const int have_eye = d->have_eye, have_target = d->have_target, have_up = d->have_up, have_fov = d->have_fov,
              have_camera = d->have_camera;
    const double *eye = d->eye, *target = d->target, *up = d->up;
    if (have_eye != have_target) {
        cli_error("--eye and --target go together");
        return 0;
    }
    if ((have_up || have_fov) && !have_eye) {
        cli_error("--up and --fov need --eye and --target");
        return 0;
    }
    if (have_eye && have_camera) {
        cli_error("--camera and --eye/--target exclude each other");
        return 0;
    }
    for (int k = 0; k < 3; k++)
        dir[k] = target[k] - eye[k];
    if (!have_eye)
        return 1;
    double dl = sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
    double ul = sqrt(up[0] * up[0] + up[1] * up[1] + up[2] * up[2]);
    if (!(dl > 0)) {
        cli_error("--eye and --target are the same point");
        return 0;
    }
    double cr[3] = { dir[1] * up[2] - dir[2] * up[1], dir[2] * up[0] - dir[0] * up[2], dir[0] * up[1] - dir[1] * up[0] };
    if (!(ul > 0) || !(sqrt(cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]) > 1e-9 * dl * ul)) {
        cli_error("--up is zero or parallel to the view direction");
        return 0;
    }
    for (int k = 0; k < 3; k++)
        dir[k] /= dl;
    return 1;
}

int cli_view_option(int c, const char *arg, cli_view_opts *v, int *ok)
{
    double v3[3];
    switch (c) {
    case CLI_OPT_CAMERA:
        if (v->ncameras == CLI_MAX_CAMERAS) {
            cli_error("--camera: at most %d (--camera all renders every camera)", CLI_MAX_CAMERAS);
            *ok = 0;
            return 1;
        }
        v->cameras[v->ncameras++] = arg;
        v->camera = arg;
        return 1;
    case CLI_OPT_EYE:
    case CLI_OPT_TARGET:
    case CLI_OPT_UP:
        if (cli_parse_doubles(arg, v3, 3) != 3) {
            cli_error("--%s: need X,Y,Z, not '%s'", c == CLI_OPT_EYE ? "eye" : c == CLI_OPT_TARGET ? "target" : "up",
                      arg);
            *ok = 0;
            return 1;
        }
        memcpy(c == CLI_OPT_EYE ? v->eye : c == CLI_OPT_TARGET ? v->target : v->up, v3, sizeof v3);
        if (c == CLI_OPT_EYE) v->have_eye = 1; else if (c == CLI_OPT_TARGET) v->have_target = 1; else v->have_up = 1;
        return 1;
    case CLI_OPT_FOV:
        if (!cli_parse_double(arg, &v->fov_deg) || !(v->fov_deg > 0 && v->fov_deg < 180)) {
            cli_error("--fov: need degrees in (0, 180), not '%s'", arg);
            *ok = 0;
        }
        v->have_fov = 1;
        return 1;
    default:
        return 0;
    }
}

int cli_view_opts_check(cli_view_opts *v)
{
    return cli_view_check(&(cli_view_check_desc){ .have_eye = v->have_eye, .have_target = v->have_target,
                                                  .have_up = v->have_up, .have_fov = v->have_fov,
                                                  .have_camera = v->camera != NULL, .eye = v->eye,
                                                  .target = v->target, .up = v->up },
                          v->dir);
}

int cli_view_all(const cli_view_opts *v)
{
    for (int k = 0; k < v->ncameras; k++)
        if (strcmp(v->cameras[k], "all") == 0)
            return 1;
    return 0;
}

int cli_view_multi(const cli_view_opts *v)
{
    if (cli_view_all(v))
        return 1;
    for (int k = 1; k < v->ncameras; k++)
        if (strcmp(v->cameras[k], v->cameras[0]) != 0)
            return 1;
    return 0;
}

int cli_views_resolve(const elm_scene *scene, const char *scene_path, const cli_view_opts *v, uint32_t size_w,
                      uint32_t size_h, cli_view *out)
{
    int n = 0;
    if (v->have_eye) {
        cli_view *vj = &out[n++];
        memset(vj, 0, sizeof *vj);
        vj->name = "eye";
        vj->source = -1;
        vj->width = size_w ? size_w : 1024;
        vj->height = size_h ? size_h : (size_w ? (uint32_t)lrint(size_w * 0.75) : 768);
        if (!vj->height)
            vj->height = 1;
        elm_mat4_look_dir(v->eye, v->dir, v->up, vj->view);
        elm_mat4_perspective(v->fov_deg * M_PI / 180.0, (double)vj->width / vj->height,
                             cli_explicit_near(scene, v->eye), 0.0, vj->proj);
        memcpy(vj->position, v->eye, sizeof vj->position);
        return n;
    }
    /* the cameras, each once: all in scene order, else in the order given
     * (none given: cli_camera_find's default) */
    uint32_t *pick = calloc(scene->camera_count + 1, sizeof *pick);
    uint32_t npick = 0;
    if (!pick) {
        cli_error("out of memory");
        return -1;
    }
    if (cli_view_all(v) && scene->camera_count) {
        for (uint32_t k = 0; k < scene->camera_count; k++)
            pick[npick++] = k;
    } else {
        for (int q = 0; q < (v->ncameras ? v->ncameras : 1); q++) {
            if (v->ncameras && strcmp(v->cameras[q], "all") == 0)
                continue;
            int found = cli_camera_find(scene, scene_path, v->ncameras ? v->cameras[q] : NULL);
            if (found < 0) {
                free(pick);
                return -1;
            }
            uint32_t k = 0;
            while (k < npick && pick[k] != (uint32_t)found)
                k++;
            if (k == npick)
                pick[npick++] = (uint32_t)found;
        }
    }
    for (uint32_t q = 0; q < npick; q++) {
        const elm_camera *cam = &scene->cameras[pick[q]];
        cli_view *vj = &out[n++];
        memset(vj, 0, sizeof *vj);
        vj->name = cam->name;
        vj->source = cam->source;
        double aspect = cam->orthographic ? fabs(cam->xmag / cam->ymag) : cam->aspect;
        vj->width = size_w ? size_w : 1024;
        if (size_h)
            vj->height = size_h;
        else if (aspect > 0)
            vj->height = (uint32_t)fmax(1.0, fmin((double)ELM_APPLY_MAX_SIZE, floor(vj->width / aspect + 0.5)));
        else
            vj->height = size_w ? (uint32_t)fmax(1.0, floor(size_w * 0.75 + 0.5)) : 768;
        int adjusted = 0;
        if (elm_camera_matrices(cam, vj->width, vj->height, vj->view, vj->proj, &adjusted) != ELM_OK) {
            cli_error("%s: camera \"%s\": invalid (singular transform or projection)", scene_path, cam->name);
            free(pick);
            return -1;
        }
        for (int r = 0; r < 3; r++)
            vj->position[r] = cam->world[12 + r];
        vj->orthographic = cam->orthographic;
        if (adjusted)
            cli_warn("note: camera \"%s\": the image's aspect %ux%u differs from the camera's %.6g: "
                     "kept the vertical %s, the horizontal one follows the image",
                     cam->name, vj->width, vj->height, aspect, cam->orthographic ? "ymag" : "field of view");
    }
    free(pick);
    return n;
}

int cli_parse_size(const char *s, uint32_t *w, uint32_t *h)
{
    char buf[64];
    if (strlen(s) >= sizeof buf)
        return 0;
    strcpy(buf, s);
    char *x = strchr(buf, 'x');
    if (!x)
        x = strchr(buf, 'X');
    unsigned long a, b = 0;
    if (x) {
        *x = '\0';
        if (!cli_parse_uint(x + 1, ELM_APPLY_MAX_SIZE, &b) || b < 1)
            return 0;
    }
    if (!cli_parse_uint(buf, ELM_APPLY_MAX_SIZE, &a) || a < 1)
        return 0;
    *w = (uint32_t)a;
    *h = (uint32_t)b;
    return 1;
}

int cli_parse_base(const char *s, elm_apply_base *base, float ambient[3])
{
    double v[3];
    if (strcmp(s, "none") == 0) {
        *base = ELM_BASE_NONE;
    } else if (strcmp(s, "unlit") == 0) {
        *base = ELM_BASE_UNLIT;
    } else if (strncmp(s, "ambient:", 8) == 0 && cli_parse_doubles(s + 8, v, 3) == 3 && v[0] >= 0 && v[1] >= 0 &&
               v[2] >= 0) {
        *base = ELM_BASE_AMBIENT;
        for (int k = 0; k < 3; k++)
            ambient[k] = (float)v[k];
    } else {
        cli_error("--base: need none, unlit or ambient:R,G,B (R, G, B >= 0), not '%s'", s);
        return 0;
    }
    return 1;
}

double cli_explicit_near(const elm_scene *s, const double eye[3])
{
    double lo[3], hi[3];
    if (!elm_scene_bounds(s, lo, hi))
        return 0.01;
    double dn = 0.0, df = 0.0;
    for (int k = 0; k < 3; k++) {
        double d = eye[k] < lo[k] ? lo[k] - eye[k] : eye[k] > hi[k] ? eye[k] - hi[k] : 0.0;
        dn += d * d;
        double e = fmax(fabs(eye[k] - lo[k]), fabs(eye[k] - hi[k]));
        df += e * e;
    }
    dn = sqrt(dn);
    df = sqrt(df);
    double n = fmax(0.9 * dn, 1e-5 * df);
    return n > 0 ? n : 1e-3;
}

int cli_ensure_dir(const char *path)
{
    struct stat sb;
    if (stat(path, &sb) == 0)
        return S_ISDIR(sb.st_mode) ? 0 : ENOTDIR;
    return mkdir(path, 0777) == 0 || errno == EEXIST ? 0 : errno;
}

int cli_camera_find(const elm_scene *s, const char *scene_path, const char *sel)
{
    if (!s->camera_count) {
        cli_error("%s: the scene has no cameras: give one with --eye X,Y,Z --target X,Y,Z", scene_path);
        return -1;
    }
    int found = -1;
    unsigned long want = 0;
    if (sel) {
        for (uint32_t k = 0; k < s->camera_count && found < 0; k++)
            if (strcmp(s->cameras[k].name, sel) == 0)
                found = (int)k;
        if (found >= 0)
            return found;
        if (!cli_parse_uint(sel, UINT32_MAX, &want))
            want = ULONG_MAX;
    }
    /* By index: the first placement of cameras[want]; by default: the
     * lowest index placed (its first placement). */
    for (uint32_t k = 0; k < s->camera_count; k++) {
        uint32_t src = s->cameras[k].source;
        if (sel) {
            if (src == want)
                return (int)k;
        } else if (found < 0 || src < s->cameras[found].source) {
            found = (int)k;
        }
    }
    if (found >= 0)
        return found;
    char names[512] = "";
    for (uint32_t k = 0; k < s->camera_count && strlen(names) < 400; k++) {
        char one[96];
        snprintf(one, sizeof one, "%s%.60s (cameras[%u])", k ? ", " : "", s->cameras[k].name,
                 s->cameras[k].source);
        strncat(names, one, sizeof names - strlen(names) - 1);
    }
    if (want != ULONG_MAX)
        cli_error("%s: no camera named \"%s\", and no node of the scene places cameras[%lu] (cameras: %s)",
                  scene_path, sel, want, names);
    else
        cli_error("%s: no camera named \"%s\" (cameras: %s; or a cameras[] index)", scene_path, sel, names);
    return -1;
}

int cli_stdout_ok(void)
{
    if (isatty(1)) {
        cli_error("refusing to write an image to a terminal (-o -): redirect standard output");
        return 0;
    }
    return 1;
}

/* The scene from standard input, its head checked first
 * (elm_gltf_stream_head): a GLB is read up to its declared length and no
 * further; reading stops as soon as the input is known not to be glTF (1 GiB
 * of zeros used to be read in full before the magic was looked at). */
static elm_status read_scene_stdin(const elm_limits *limits, void **out, size_t *out_size, elm_error *err)
{
    unsigned char head[64];
    size_t n = 0;
    int eof = 0;
    while (n < 12 && !eof) {
        ssize_t r = read(0, head + n, 12 - n);
        if (r < 0 && errno == EINTR)
            continue;
        if (r < 0) {
            elm_errorf(err, ELM_ERR_IO, "%s", strerror(errno));
            return ELM_ERR_IO;
        }
        eof = r == 0;
        n += (size_t)r;
    }
    uint64_t total = 0;
    elm_status st = elm_gltf_stream_head(head, n, eof, limits, &total, err);
    if (st != ELM_OK)
        return st;
    if (total) {                /* GLB: exactly its declared length */
        unsigned char *all = malloc((size_t)total);
        if (!all) {
            elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "out of memory for the GLB's %llu bytes", (unsigned long long)total);
            return ELM_ERR_OUT_OF_MEMORY;
        }
        memcpy(all, head, n);
        while (n < total && !eof) {
            ssize_t r = read(0, all + n, (size_t)(total - n));
            if (r < 0 && errno == EINTR)
                continue;
            if (r < 0) {
                elm_errorf(err, ELM_ERR_IO, "%s", strerror(errno));
                free(all);
                return ELM_ERR_IO;
            }
            eof = r == 0;
            n += (size_t)r;
        }
        *out = all;
        *out_size = n;          /* short: the loader reports the truncation */
        return ELM_OK;
    }
    void *rest = NULL;
    size_t rn = 0;
    if (!eof && !cli_read_fd(0, limits->max_file_bytes - n, &rest, &rn)) {
        int e = errno;
        elm_errorf(err, e == EFBIG ? ELM_ERR_LIMIT : ELM_ERR_IO, "%s", e == EFBIG ? "more than the input size limit" : strerror(e));
        return e == EFBIG ? ELM_ERR_LIMIT : ELM_ERR_IO;
    }
    unsigned char *all = malloc(n + rn + 1);
    if (!all) {
        free(rest);
        elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "out of memory");
        return ELM_ERR_OUT_OF_MEMORY;
    }
    memcpy(all, head, n);
    if (rn)
        memcpy(all + n, rest, rn);
    free(rest);
    *out = all;
    *out_size = n + rn;
    return ELM_OK;
}

int cli_scene_load(elm_gltf_desc *gd, elm_scene **out_scene)
{
    *out_scene = NULL;
    void *stdin_data = NULL;
    if (strcmp(gd->path, "-") == 0) {
        if (isatty(0)) {
            cli_error("refusing to read a binary scene from a terminal (SCENE is -)");
            return EXIT_USAGE;
        }
        size_t n = 0;
        elm_error herr = { 0 };
        elm_limits limits = gd->limits;
        elm_limits_resolve(&limits);
        elm_status hst = read_scene_stdin(&limits, &stdin_data, &n, &herr);
        if (hst != ELM_OK) {
            cli_error("<stdin>: %s", herr.message);
            return cli_exit_for(hst);
        }
        gd->path = "<stdin>";
        gd->data = stdin_data;
        gd->data_size = n;
    }
    elm_error err = { 0 };
    elm_status st = elm_gltf_load(gd, out_scene, &err);
    free(stdin_data);
    gd->data = NULL;
    gd->data_size = 0;
    if (st != ELM_OK) {
        cli_error("%s", err.message[0] ? err.message : elm_status_string(st));
        return cli_exit_for(st);
    }
    return EXIT_OK;
}

int cli_scene_finish(elm_scene *scene, const char *scene_path, const char *lights_file, const elm_limits *limits,
                     elm_light_def **out_defs)
{
    elm_error err = { 0 };
    elm_status st;
    if (lights_file) {
        st = elm_lights_file_apply(lights_file, limits, scene, out_defs, &err);
        if (st != ELM_OK) {
            cli_error("%s", err.message[0] ? err.message : elm_status_string(st));
            return cli_exit_for(st);
        }
    }
    st = elm_scene_validate(scene, &err);
    if (st != ELM_OK) {
        cli_error("%s: %s", scene_path, err.message);
        return EXIT_INPUT;
    }
    return EXIT_OK;
}

int cli_parse_pipeline(const char *arg, int *out_paper)
{
    if (strcmp(arg, "elm") == 0 || strcmp(arg, "paper") == 0) {
        *out_paper = arg[0] == 'p';
        return 1;
    }
    cli_error("--pipeline: unknown pipeline '%s' (elm, paper)", arg);
    return 0;
}

int cli_parse_scene(const char *arg, int *out_scene)
{
    unsigned long u;
    if (!cli_parse_uint(arg, 1u << 30, &u)) {
        cli_error("--scene: not a scene index: '%s'", arg);
        return 0;
    }
    *out_scene = (int)u;
    return 1;
}

int cli_parse_threads(const char *arg, unsigned max, int *out_threads)
{
    unsigned long u;
    if (!cli_parse_uint(arg, max, &u) || u < 1) {
        cli_error("-j: need a thread count in 1..%u, not '%s'", max, arg);
        return 0;
    }
    *out_threads = (int)u;
    return 1;
}

int cli_parse_exposure(const char *arg, double *out_ev)
{
    double ev;
    if (!cli_parse_double(arg, &ev) || fabs(ev) > 100) {
        cli_error("--exposure: need a number of stops in -100..100, not '%s'", arg);
        return 0;
    }
    *out_ev = ev;
    return 1;
}

int cli_parse_env_scale(const char *arg, double *out_scale)
{
    double v;
    if (!cli_parse_double(arg, &v) || v < 0) {
        cli_error("--environment-scale: need a finite number >= 0, not '%s'", arg);
        return 0;
    }
    *out_scale = v;
    return 1;
}

int cli_parse_compression(const char *arg, int *out_compression, int *out_zip_level)
{
    char name[16];
    const char *colon = strchr(arg, ':');
    size_t n = colon ? (size_t)(colon - arg) : strlen(arg);
    int comp = 0, level = 0;
    if (n < sizeof name) {
        memcpy(name, arg, n);
        name[n] = 0;
        comp = elm_exr_compression_from_name(name);
    }
    if (!comp) {
        cli_error("--compression: unknown EXR compression '%.*s' (none, rle, zips, zip, piz: the lossless ones)",
                  (int)n, arg);
        return 0;
    }
    if (colon) {
        unsigned long u;
        if (comp != elm_exr_compression_from_name("zip") && comp != elm_exr_compression_from_name("zips")) {
            cli_error("--compression: '%s': only zip and zips take a level", arg);
            return 0;
        }
        if (!cli_parse_uint(colon + 1, 9, &u) || u < 1) {
            cli_error("--compression: '%s': the zip level is 1 to 9", arg);
            return 0;
        }
        level = (int)u;
    }
    *out_compression = comp;
    *out_zip_level = level;
    return 1;
}

int cli_parse_bits(const char *arg, int *out_bits)
{
    unsigned long u;
    if (!cli_parse_uint(arg, 16, &u) || (u != 8 && u != 16)) {
        cli_error("--bits: need 8 or 16, not '%s'", arg);
        return 0;
    }
    *out_bits = (int)u;
    return 1;
}

int cli_parse_gl(const char *arg, elm_gl_api *out)
{
    const char *v = arg ? arg : getenv("ELM_GL");
    *out = ELM_GL_AUTO;
    if (!v || (!arg && !*v) || elm_gl_api_parse(v, out) == ELM_OK)
        return 1;
    cli_error("%s: unknown OpenGL back end '%s' (osmesa, egl, auto)", arg ? "--gl" : "ELM_GL", v);
    return 0;
}
