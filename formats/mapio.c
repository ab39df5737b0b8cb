/*
 * mapio.c - elm_map_write_fd, elm_map_read and elm_map_read_header:
 * validation and dispatch to the EXR (exr.c) and PNG (png.c) back ends.
 * The format is documented in elm(5), man/elm.5.
 */
#include <errno.h>
#include <math.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "internal.h"
#include "meta.h"

static const uint8_t EXR_MAGIC[4] = {0x76, 0x2f, 0x31, 0x01};
static const uint8_t PNG_MAGIC[8] = {0x89, 'P', 'N', 'G', 0x0d, 0x0a, 0x1a, 0x0a};

static void set_err(elm_error *err, elm_status st, const char *msg)
{
    elm_errorf(err, st, "%s", msg);
}

elm_status elm_map_write_fd(int fd, const elm_map *map, const elm_write_desc *desc,
                            elm_error *err)
{
    elm_error_clear(err);
    if (fd < 0 || !map || !desc || !map->pixels || !map->width || !map->height) {
        set_err(err, ELM_ERR_INVALID_ARGUMENT, "elm_map_write_fd: invalid arguments");
        return ELM_ERR_INVALID_ARGUMENT;
    }
    if (map->layout != ELM_LAYOUT_SINGLE && map->layout != ELM_LAYOUT_CUBE) {
        set_err(err, ELM_ERR_INVALID_ARGUMENT, "map: unknown layout");
        return ELM_ERR_INVALID_ARGUMENT;
    }
    if (map->layout == ELM_LAYOUT_SINGLE && map->width != map->height) {
        elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "map: a single map must be square, not %ux%u",
                   (unsigned)map->width, (unsigned)map->height);
        return ELM_ERR_INVALID_ARGUMENT;
    }
    if (map->layout == ELM_LAYOUT_CUBE && (uint64_t)map->width * 6 != map->height) {
        elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "map: a cube map must be W x 6W, not %ux%u",
                   (unsigned)map->width, (unsigned)map->height);
        return ELM_ERR_INVALID_ARGUMENT;
    }
    uint64_t bytes = elm_meta_pixel_bytes(map->width, map->height);
    if (!bytes || bytes > SIZE_MAX) {
        set_err(err, ELM_ERR_LIMIT, "map: too large");
        return ELM_ERR_LIMIT;
    }
    switch (desc->format) {
    case ELM_FORMAT_DEFAULT:
    case ELM_FORMAT_EXR:
    case ELM_FORMAT_EXR_FLOAT: {
        elm_meta meta;
        elm_status st = elm_meta_build(map, desc, NULL, &meta, err);
        if (st != ELM_OK)
            return st;
        return elm_exr_write_fd(fd, map, desc, &meta, err);
    }
    case ELM_FORMAT_PNG8:
    case ELM_FORMAT_PNG16:
        return elm_png_write_fd(fd, map, desc, err);
    default:
        elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "unknown output format %d", (int)desc->format);
        return ELM_ERR_INVALID_ARGUMENT;
    }
}

static int layer_finite(const float *v, size_t texels, size_t stride, size_t *at)
{
    if (!v)
        return 1;
    for (size_t i = 0; i < texels; i++)
        for (size_t k = 0; k < 3; k++)
            if (!isfinite(v[i * stride + k])) {
                *at = i;
                return 0;
            }
    return 1;
}

int elm_map_is_finite(const elm_map *m, const char **out_layer, uint32_t *out_x, uint32_t *out_y)
{
    if (!m || !m->pixels || !m->width)
        return 0;
    size_t n = (size_t)m->width * m->height, at = 0;
    const char *layer = NULL;
    if (!layer_finite(m->pixels, n, 4, &at))
        layer = "RGB";
    else {
        for (size_t i = 0; i < n && !layer; i++) {
            float a = m->pixels[4 * i + 3];
            if (!isfinite(a) && a != m->empty_value && !(isnan(a) && isnan(m->empty_value))) {
                layer = "A";
                at = i;
            }
        }
    }
    if (!layer && !layer_finite(m->incident, n, 3, &at))
        layer = "incident";
    if (!layer && !layer_finite(m->diffuse, n, 3, &at))
        layer = "diffuse";
    if (!layer && !layer_finite(m->specular, n, 3, &at))
        layer = "specular";
    if (!layer && !layer_finite(m->reflection, n, 3, &at))
        layer = "reflection";
    if (!layer)
        return 1;
    if (out_layer)
        *out_layer = layer;
    if (out_x)
        *out_x = (uint32_t)(at % m->width);
    if (out_y)
        *out_y = (uint32_t)(at / m->width);
    return 0;
}

/* Copies at most 63 bytes (the API's 64-byte buffers), never cutting a
 * UTF-8 sequence in half. */
static void copy_out(char *dst, const char *src)
{
    if (!dst)
        return;
    size_t n = strlen(src);
    if (n > 63) {
        n = 63;
        while (n > 0 && ((unsigned char)src[n] & 0xC0) == 0x80)
            n--;
    }
    memcpy(dst, src, n);
    dst[n] = '\0';
}

/* elm_map_read, or with header_only elm_map_read_header: one path for
 * both, so that a header is checked the same way whether or not its
 * pixels follow. */
static elm_status map_read(const char *path, const elm_limits *limits, int header_only, elm_map **out_map,
                           elm_map_info *out_info, elm_error *err)
{
    char *out_light_name = out_info ? out_info->light_name : NULL;
    char *out_light_type = out_info ? out_info->light_type : NULL;
    char *out_digest = out_info ? out_info->digest : NULL;
    elm_error_clear(err);
    if (out_map)
        *out_map = NULL;
    if (!path || !out_map) {
        set_err(err, ELM_ERR_INVALID_ARGUMENT, header_only ? "elm_map_read_header: invalid arguments" :
                                                             "elm_map_read: invalid arguments");
        return ELM_ERR_INVALID_ARGUMENT;
    }
    elm_limits lim = elm_limits_or_defaults(limits);

    /* O_NONBLOCK: opening a FIFO must not wait for a writer. */
    int fd = open(path, O_RDONLY | O_CLOEXEC | O_NOCTTY | O_NONBLOCK);
    if (fd < 0) {
        elm_errorf(err, ELM_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
        return ELM_ERR_IO;
    }
    struct stat sb;
    if (fstat(fd, &sb) != 0) {
        elm_errorf(err, ELM_ERR_IO, "%s: %s", path, strerror(errno));
        close(fd);
        return ELM_ERR_IO;
    }
    if (!S_ISREG(sb.st_mode)) {
        elm_errorf(err, ELM_ERR_IO, "%s: not a regular file", path);
        close(fd);
        return ELM_ERR_IO;
    }
    uint64_t size = (uint64_t)sb.st_size;
    if (size > lim.max_file_bytes) {
        elm_errorf(err, ELM_ERR_LIMIT, "%s: %llu bytes, over the limit of %llu", path,
                   (unsigned long long)size, (unsigned long long)lim.max_file_bytes);
        close(fd);
        return ELM_ERR_LIMIT;
    }
    uint8_t magic[8] = {0};
    ssize_t got = 0;
    while (got < (ssize_t)sizeof magic) {    /* EINTR and short reads retried */
        ssize_t r = pread(fd, magic + got, sizeof magic - (size_t)got, got);
        if (r < 0 && errno == EINTR)
            continue;
        if (r <= 0) {
            if (r < 0)
                got = -1;
            break;
        }
        got += r;
    }
    if (got < 0) {
        elm_errorf(err, ELM_ERR_IO, "%s: %s", path, strerror(errno));
        close(fd);
        return ELM_ERR_IO;
    }

    elm_meta_info info;
    memset(&info, 0, sizeof info);
    elm_status st;
    if (got >= 4 && memcmp(magic, EXR_MAGIC, 4) == 0) {
        st = header_only ? elm_exr_read_header(fd, size, path, &lim, out_map, &info, err) :
                           elm_exr_read(fd, size, path, &lim, out_map, &info, err);
    } else if (got == 8 && memcmp(magic, PNG_MAGIC, 8) == 0 && header_only) {
        /* a PNG's text chunks come from the decoder, with the pixels */
        elm_errorf(err, ELM_ERR_UNSUPPORTED, "%s: a PNG map's header is not read without its pixels", path);
        st = ELM_ERR_UNSUPPORTED;
    } else if (got == 8 && memcmp(magic, PNG_MAGIC, 8) == 0) {
        st = elm_png_read(fd, size, path, &lim, out_map, &info, err);
    } else {
        elm_errorf(err, ELM_ERR_PARSE, "%s: not an ELM file (neither OpenEXR nor PNG)", path);
        st = ELM_ERR_PARSE;
    }
    close(fd);
    if (st != ELM_OK)
        return st;
    const char *layer = NULL;
    uint32_t x = 0, y = 0;
    if (!header_only && !elm_map_is_finite(*out_map, &layer, &x, &y)) {
        elm_errorf(err, ELM_ERR_PARSE, "%s: the map holds non-finite values (layer %s, texel %u,%u)", path, layer, x, y);
        elm_map_destroy(*out_map);
        *out_map = NULL;
        return ELM_ERR_PARSE;
    }
    copy_out(out_light_name, info.light_name);
    copy_out(out_light_type, info.light_type);
    copy_out(out_digest, info.digest);
    return ELM_OK;
}

elm_status elm_map_read(const char *path, const elm_limits *limits, elm_map **out_map,
                        elm_map_info *out_info, elm_error *err)
{
    return map_read(path, limits, 0, out_map, out_info, err);
}

elm_status elm_map_read_header(const char *path, const elm_limits *limits, elm_map **out_map,
                               elm_map_info *out_info, elm_error *err)
{
    return map_read(path, limits, 1, out_map, out_info, err);
}
