/* gltf_io.c - the glTF loader's file access, confined to the asset's
 * folder; URI decoding; digest; base64; message helpers. */
#include <ctype.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "gltf_internal.h"

/* Every external file is capped by limits.max_file_bytes; all of them
 * together by this many times that (a file listing the same 1 GiB .bin a
 * thousand times must not make us read a terabyte). */
#define GLTF_TOTAL_FACTOR 4

elm_status elm_gltf_fail(gltf_ctx *c, elm_status st, const char *fmt, ...)
{
    if (c->err) {
        char *m = c->err->message;
        int n = snprintf(m, sizeof c->err->message, "%s: ", c->path);
        if (n < 0)
            n = 0;
        if ((size_t)n < sizeof c->err->message) {
            va_list ap;
            va_start(ap, fmt);
            vsnprintf(m + n, sizeof c->err->message - (size_t)n, fmt, ap);
            va_end(ap);
        }
        c->err->status = st;
    }
    return st;
}

void elm_gltf_log(gltf_ctx *c, int level, const char *fmt, ...)
{
    if (!c->log || !c->log->fn)
        return;
    char msg[1024];
    int n = snprintf(msg, sizeof msg, "%s: ", c->path);
    if (n < 0)
        n = 0;
    if ((size_t)n < sizeof msg) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(msg + n, sizeof msg - (size_t)n, fmt, ap);
        va_end(ap);
    }
    c->log->fn(c->log->user, level, msg);
}

uint64_t elm_gltf_fnv1a(uint64_t h, const void *data, size_t size)
{
    const unsigned char *p = data;
    for (size_t i = 0; i < size; i++) {
        h ^= p[i];
        h *= 0x100000001b3ULL;
    }
    return h;
}

static const char *file_kind(mode_t m)
{
    if (S_ISDIR(m)) return "a directory";
    if (S_ISFIFO(m)) return "a FIFO";
    if (S_ISCHR(m)) return "a character device";
    if (S_ISBLK(m)) return "a block device";
    if (S_ISSOCK(m)) return "a socket";
    return "not a regular file";
}

/* Opens path for reading without ever blocking (O_NONBLOCK: a FIFO opens
 * at once and is then refused by fstat) and checks it is the regular file
 * stat saw. On failure returns -1 with errno, or -2 with *kind set. */
static int open_regular(const char *path, int nofollow, struct stat *st, const char **kind)
{
    struct stat pre;
    if (stat(path, &pre) != 0)
        return -1;
    if (!S_ISREG(pre.st_mode)) {
        *kind = file_kind(pre.st_mode);
        return -2;
    }
    int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY | (nofollow ? O_NOFOLLOW : 0));
    if (fd < 0)
        return -1;
    if (fstat(fd, st) != 0) {
        int e = errno;
        close(fd);
        errno = e;
        return -1;
    }
    if (!S_ISREG(st->st_mode) || st->st_dev != pre.st_dev || st->st_ino != pre.st_ino) {
        close(fd);
        *kind = S_ISREG(st->st_mode) ? "replaced while being opened" : file_kind(st->st_mode);
        return -2;
    }
    return fd;
}

/* Reads exactly size bytes. Returns 0, or an errno value (EIO for a file
 * that shrank). */
static int read_all(int fd, unsigned char *dst, uint64_t size)
{
    uint64_t got = 0;
    while (got < size) {
        uint64_t want = size - got;
        if (want > ((uint64_t)1 << 30))
            want = (uint64_t)1 << 30;
        ssize_t n = read(fd, dst + got, (size_t)want);
        if (n < 0) {
            if (errno == EINTR)
                continue;
            return errno ? errno : EIO;
        }
        if (n == 0)
            return EIO;
        got += (uint64_t)n;
    }
    return 0;
}

static void report_file(gltf_ctx *c, const char *real)
{
    if (c->desc && c->desc->file_fn)
        c->desc->file_fn(c->desc->file_user, real);
}

/* The main file given in memory (stdin): no folder of its own. */
static elm_status read_main_memory(gltf_ctx *c)
{
    const elm_gltf_desc *d = c->desc;
    if ((uint64_t)d->data_size > c->lim.max_file_bytes)
        return elm_gltf_fail(c, ELM_ERR_LIMIT, "input of %zu bytes exceeds the limit of %llu bytes", d->data_size,
                         (unsigned long long)c->lim.max_file_bytes);
    if ((uint64_t)d->data_size > UINT32_MAX - 1)
        return elm_gltf_fail(c, ELM_ERR_LIMIT, "input of %zu bytes exceeds 4 GiB (glTF/tinygltf limit)", d->data_size);
    c->file = malloc(d->data_size + 1);
    if (!c->file)
        return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "out of memory reading %zu bytes", d->data_size);
    memcpy(c->file, d->data, d->data_size);
    c->file[d->data_size] = 0;
    c->file_size = d->data_size;
    c->digest = elm_gltf_fnv1a(c->digest, c->file, d->data_size);
    return ELM_OK;
}

elm_status elm_gltf_read_main(gltf_ctx *c)
{
    if (c->desc && c->desc->data) {
        elm_status ms = read_main_memory(c);
        if (ms != ELM_OK || !c->desc->asset_root)
            return ms;          /* no asset folder: external URIs refused */
        c->root = realpath(c->desc->asset_root, NULL);
        if (!c->root)
            return elm_gltf_fail(c, ELM_ERR_IO, "asset root %s: %s", c->desc->asset_root, strerror(errno));
        return ELM_OK;
    }
    struct stat st;
    const char *kind = NULL;
    int fd = open_regular(c->path, 0, &st, &kind);
    if (fd == -2)
        return elm_gltf_fail(c, ELM_ERR_IO, "cannot read: %s", kind);
    if (fd < 0)
        return elm_gltf_fail(c, ELM_ERR_IO, "cannot open: %s", strerror(errno));
    if (st.st_size < 0 || (uint64_t)st.st_size > c->lim.max_file_bytes) {
        close(fd);
        return elm_gltf_fail(c, ELM_ERR_LIMIT, "file size %lld exceeds the limit of %llu bytes",
                         (long long)st.st_size, (unsigned long long)c->lim.max_file_bytes);
    }
    if ((uint64_t)st.st_size > UINT32_MAX - 1) {
        close(fd);
        return elm_gltf_fail(c, ELM_ERR_LIMIT, "file size %lld exceeds 4 GiB (glTF/tinygltf limit)",
                         (long long)st.st_size);
    }
    size_t size = (size_t)st.st_size;
    c->file = malloc(size + 1);
    if (!c->file) {
        close(fd);
        return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "out of memory reading %zu bytes", size);
    }
    int e = read_all(fd, c->file, size);
    close(fd);
    if (e)
        return elm_gltf_fail(c, ELM_ERR_IO, "read error: %s", e == EIO ? "file changed while reading" : strerror(e));
    c->file[size] = 0;
    c->file_size = size;
    c->digest = elm_gltf_fnv1a(c->digest, c->file, size);
    char *main_real = realpath(c->path, NULL);
    if (main_real) {
        report_file(c, main_real);
        free(main_real);
    }
    if (c->desc && c->desc->asset_root) {
        c->root = realpath(c->desc->asset_root, NULL);
        if (!c->root)
            return elm_gltf_fail(c, ELM_ERR_IO, "asset root %s: %s", c->desc->asset_root, strerror(errno));
        return ELM_OK;
    }

    /* The asset folder: realpath of the directory of the path as given. */
    size_t n = strlen(c->path);
    char *dir = malloc(n + 2);
    if (!dir)
        return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "out of memory");
    memcpy(dir, c->path, n + 1);
    char *slash = strrchr(dir, '/');
    if (!slash)
        strcpy(dir, ".");
    else if (slash == dir)
        dir[1] = 0;
    else
        *slash = 0;
    c->root = realpath(dir, NULL);
    free(dir);
    if (!c->root)
        return elm_gltf_fail(c, ELM_ERR_IO, "cannot resolve the asset folder: %s", strerror(errno));
    return ELM_OK;
}

static int hexval(int ch)
{
    if (ch >= '0' && ch <= '9') return ch - '0';
    if (ch >= 'a' && ch <= 'f') return ch - 'a' + 10;
    if (ch >= 'A' && ch <= 'F') return ch - 'A' + 10;
    return -1;
}

char *elm_gltf_uri_to_rel(const char *uri, size_t len, const char **why)
{
    if (len == 0) {
        *why = "is empty (names the asset folder itself)";
        return NULL;
    }
    if (memchr(uri, 0, len)) {
        *why = "contains a NUL character";
        return NULL;
    }
    if (isalpha((unsigned char)uri[0])) {
        size_t i = 1;
        while (i < len && (isalnum((unsigned char)uri[i]) || uri[i] == '+' || uri[i] == '-' || uri[i] == '.'))
            i++;
        if (i < len && uri[i] == ':') {
            *why = "has a URI scheme (only relative paths and data: URIs are allowed)";
            return NULL;
        }
    }
    char *out = malloc(len + 1);
    if (!out) {
        *why = "out of memory";
        return NULL;
    }
    size_t o = 0;
    for (size_t i = 0; i < len; i++) {
        if (uri[i] == '%') {
            if (i + 2 >= len) {          /* fewer than two characters follow */
                free(out);
                *why = "has a malformed percent-escape";
                return NULL;
            }
            int h = hexval((unsigned char)uri[i + 1]), l = hexval((unsigned char)uri[i + 2]);
            if (h < 0 || l < 0) {
                free(out);
                *why = "has a malformed percent-escape";
                return NULL;
            }
            int v = h * 16 + l;
            if (v == 0) {
                free(out);
                *why = "contains %00";
                return NULL;
            }
            out[o++] = (char)v;
            i += 2;
        } else {
            out[o++] = uri[i];
        }
    }
    out[o] = 0;
    if (out[0] == '/') {
        free(out);
        *why = "is an absolute path (paths must be relative to the asset folder)";
        return NULL;
    }
    /* Segments: no "..", and the last one must name a file. */
    const char *seg = out;
    const char *last = out;
    for (;;) {
        const char *end = strchr(seg, '/');
        size_t sl = end ? (size_t)(end - seg) : strlen(seg);
        if (sl == 2 && seg[0] == '.' && seg[1] == '.') {
            free(out);
            *why = "contains a '..' segment (paths must stay inside the asset folder)";
            return NULL;
        }
        last = seg;
        if (!end)
            break;
        seg = end + 1;
    }
    if (last[0] == 0 || (last[0] == '.' && last[1] == 0)) {
        free(out);
        *why = "names a directory, not a file";
        return NULL;
    }
    return out;
}

elm_status elm_gltf_open_asset(gltf_ctx *c, const char *rel, const char *elem,
                           const char *uri, int *out_fd, uint64_t *out_size)
{
    *out_fd = -1;
    if (!c->root)
        return elm_gltf_fail(c, ELM_ERR_IO, "%s: external URI '%s' needs an asset folder (input read from memory or stdin: "
                         "give one with --asset-root)", elem, uri);
    size_t rl = strlen(c->root), pl = strlen(rel);
    char *full = malloc(rl + pl + 2);
    if (!full)
        return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", elem);
    int root_is_slash = (rl == 1 && c->root[0] == '/');
    memcpy(full, c->root, rl);
    size_t o = rl;
    if (!root_is_slash)
        full[o++] = '/';
    memcpy(full + o, rel, pl + 1);
    char *real = realpath(full, NULL);
    free(full);
    if (!real)
        return elm_gltf_fail(c, ELM_ERR_IO, "%s: cannot open '%s': %s", elem, uri, strerror(errno));
    int inside = root_is_slash ||
                 (strncmp(real, c->root, rl) == 0 && real[rl] == '/');
    if (!inside) {
        elm_status st = elm_gltf_fail(c, ELM_ERR_IO, "%s: '%s' resolves to %s, outside the asset folder %s",
                                  elem, uri, real, c->root);
        free(real);
        return st;
    }
    struct stat st;
    const char *kind = NULL;
    int fd = open_regular(real, 1, &st, &kind);
    if (fd >= 0)
        report_file(c, real);
    free(real);
    if (fd == -2)
        return elm_gltf_fail(c, ELM_ERR_IO, "%s: '%s' is %s", elem, uri, kind);
    if (fd < 0)
        return elm_gltf_fail(c, ELM_ERR_IO, "%s: cannot open '%s': %s", elem, uri, strerror(errno));
    uint64_t size = (uint64_t)st.st_size;
    if (st.st_size < 0 || size > c->lim.max_file_bytes) {
        close(fd);
        return elm_gltf_fail(c, ELM_ERR_LIMIT, "%s: '%s' is %lld bytes, over the limit of %llu",
                         elem, uri, (long long)st.st_size, (unsigned long long)c->lim.max_file_bytes);
    }
    uint64_t total_cap = c->lim.max_file_bytes * GLTF_TOTAL_FACTOR;
    if (total_cap / GLTF_TOTAL_FACTOR != c->lim.max_file_bytes)
        total_cap = UINT64_MAX;
    if (size > total_cap - c->external_bytes) {
        close(fd);
        return elm_gltf_fail(c, ELM_ERR_LIMIT, "%s: reading '%s' would bring the external files to more than %llu bytes",
                         elem, uri, (unsigned long long)total_cap);
    }
    c->external_bytes += size;
    *out_fd = fd;
    *out_size = size;
    return ELM_OK;
}

elm_status elm_gltf_read_asset(gltf_ctx *c, int fd, void *dst, uint64_t size,
                           const char *elem, const char *uri)
{
    int e = read_all(fd, dst, size);
    close(fd);
    if (e)
        return elm_gltf_fail(c, ELM_ERR_IO, "%s: read error on '%s': %s", elem, uri,
                         e == EIO ? "file changed while reading" : strerror(e));
    c->digest = elm_gltf_fnv1a(c->digest, dst, (size_t)size);
    return ELM_OK;
}

static int b64val(int ch)
{
    if (ch >= 'A' && ch <= 'Z') return ch - 'A';
    if (ch >= 'a' && ch <= 'z') return ch - 'a' + 26;
    if (ch >= '0' && ch <= '9') return ch - '0' + 52;
    if (ch == '+') return 62;
    if (ch == '/') return 63;
    return -1;
}

uint8_t *elm_gltf_base64_decode(const char *s, size_t len, size_t *out_size, int *bad)
{
    *bad = 0;
    while (len > 0 && s[len - 1] == '=')
        len--;
    if (len % 4 == 1) {
        *bad = 1;
        return NULL;
    }
    size_t n = len / 4 * 3 + (len % 4 ? len % 4 - 1 : 0);
    uint8_t *out = malloc(n ? n : 1);
    if (!out)
        return NULL;
    size_t o = 0;
    uint32_t acc = 0;
    int bits = 0;
    for (size_t i = 0; i < len; i++) {
        int v = b64val((unsigned char)s[i]);
        if (v < 0) {
            free(out);
            *bad = 1;
            return NULL;
        }
        acc = (acc << 6) | (uint32_t)v;
        bits += 6;
        if (bits >= 8) {
            bits -= 8;
            out[o++] = (uint8_t)(acc >> bits);
            acc &= (1u << bits) - 1;
        }
    }
    *out_size = o;
    return out;
}

const char *elm_gltf_quote(const char *s, size_t n, char *buf, size_t size)
{
    size_t o = 0;
    if (!size)
        return "";
    for (size_t i = 0; i < n && o + 8 < size; i++) {
        unsigned char ch = (unsigned char)s[i];
        if (o + 12 >= size || i >= 160) {
            memcpy(buf + o, "...", 3);
            o += 3;
            break;
        }
        if (ch < 0x20 || ch == 0x7f || ch == '\\' || ch == '\'') {
            o += (size_t)snprintf(buf + o, size - o, "\\x%02x", ch);
        } else {
            buf[o++] = (char)ch;
        }
    }
    buf[o] = 0;
    return buf;
}
