/*
 * png.c - the one PNG writer (ELM maps, elm-apply's and elm-ref's camera
 * images, their masks), with libpng, and ELM files as 8- or 16-bit RGBA
 * PNG: written here, read through the OpenImageIO shim (elm-oiio.so,
 * loaded on first use by elm_oiio()).
 *
 * The writer's chunks, for every PNG elm writes: IHDR; for sRGB images
 * gAMA, sRGB (absolute colorimetric) and cHRM; oFFs (0, 0); one tEXt per
 * text entry (for sRGB images "oiio:ColorSpace" "sRGB" first); IDAT
 * chunks of 8 KiB; IEND. zlib level 4, libpng's adaptive filters: the
 * bytes are a function of the pixels and the text. This is the layout the
 * OpenImageIO writer that wrote ELM PNGs before produced, call for call,
 * so ELM PNGs did not change when it became the only writer.
 *
 * The quantisation (documented in elm(5), man/elm.5):
 *   RGB  v = round(oetf(clamp(c * scale, 0, 1)) * (2^bits - 1))
 *   A    q = round(clamp(f, 0, 1) * (2^bits - 1)); empty texels -> 0
 * NaN is mapped to 0 before any conversion to an integer. Decoding is the
 * exact inverse: c = eotf(v / (2^bits - 1)) / scale, f = q / (2^bits - 1).
 */
#include <errno.h>
#include <math.h>
#include <png.h>
#include <pthread.h>
#include <setjmp.h>
#include <zlib.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../core/internal.h"
#include "meta.h"
#include "oiio.h"

/* zlib level of every PNG elm writes, fixed (never a library default).
 * Measured on a rendered-looking 2048^2 map (2 cores): level 6 (libpng's
 * default) PNG16 2.4 s / 12.7 MiB, PNG8 0.83 s / 1.65 MiB; level 4 PNG16
 * 1.05 s / 13.1 MiB, PNG8 0.41 s / 1.85 MiB; level 1 0.78 s / 14.0 MiB.
 * Level 4 is the knee. */
#ifndef ELM_PNG_ZLIB_LEVEL
#define ELM_PNG_ZLIB_LEVEL 4
#endif

/* The PNG is encoded into memory and written to the descriptor once
 * complete: a failure (out of memory) leaves nothing half-written on a
 * pipe. */
typedef struct png_sink {
    uint8_t *buf;
    size_t size, cap;
    int oom;
    jmp_buf jmp;
} png_sink;

static void sink_write(png_structp png, png_bytep data, size_t length)
{
    png_sink *s = png_get_io_ptr(png);
    if (length > SIZE_MAX - s->size) {
        s->oom = 1;
        png_error(png, "out of memory");
    }
    if (s->size + length > s->cap) {
        size_t cap = s->cap ? s->cap : 65536;
        while (cap < s->size + length)
            cap = cap > SIZE_MAX / 2 ? s->size + length : cap * 2;
        uint8_t *nb = realloc(s->buf, cap);
        if (!nb) {
            s->oom = 1;
            png_error(png, "out of memory");
        }
        s->buf = nb;
        s->cap = cap;
    }
    memcpy(s->buf + s->size, data, length);
    s->size += length;
}

static void sink_flush(png_structp png)
{
    (void)png;
}

static void on_png_error(png_structp png, png_const_charp msg)
{
    png_sink *s = png_get_error_ptr(png);
    if (msg && strstr(msg, "memory"))
        s->oom = 1;
    longjmp(s->jmp, 1);
}

static void on_png_warning(png_structp png, png_const_charp msg)
{
    (void)png;
    (void)msg;
}

elm_status elm_png_write_image(int fd, const elm_png_image *img, elm_error *err)
{
    const int color_type = img->channels == 1 ? PNG_COLOR_TYPE_GRAY
                           : img->channels == 3 ? PNG_COLOR_TYPE_RGB : PNG_COLOR_TYPE_RGB_ALPHA;
    const size_t rowbytes = (size_t)img->width * (size_t)img->channels * (size_t)(img->bits / 8);
    png_sink sink;
    memset(&sink, 0, sizeof sink);
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &sink, on_png_error, on_png_warning);
    png_infop info = png ? png_create_info_struct(png) : NULL;
    const size_t ntext = img->text_count + (img->srgb ? 1 : 0);
    png_text *volatile text = calloc(ntext ? ntext : 1, sizeof *text);
    uint8_t *volatile row = malloc(rowbytes ? rowbytes : 1);
    png_structp volatile vpng = png;
    png_infop volatile vinfo = info;
    if (!png || !info || !text || !row) {
        elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "PNG: out of memory");
        png_destroy_write_struct(&png, info ? &info : NULL);
        free(text);
        free(row);
        return ELM_ERR_OUT_OF_MEMORY;
    }
    elm_status st = ELM_OK;
    if (setjmp(sink.jmp)) {
        if (sink.oom) {
            elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "PNG: out of memory");
            st = ELM_ERR_OUT_OF_MEMORY;
        } else {
            elm_errorf(err, ELM_ERR_IO, "PNG: libpng refused the image");
            st = ELM_ERR_IO;
        }
        goto done;
    }
    png_set_write_fn(png, &sink, sink_write, sink_flush);
    png_set_compression_level(png, ELM_PNG_ZLIB_LEVEL);
    png_set_compression_strategy(png, Z_DEFAULT_STRATEGY);
    png_set_IHDR(png, info, img->width, img->height, img->bits, color_type, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_set_oFFs(png, info, 0, 0, PNG_OFFSET_PIXEL);
    size_t nt = 0;
    if (img->srgb) {
        png_set_sRGB_gAMA_and_cHRM(png, info, PNG_sRGB_INTENT_ABSOLUTE);
        text[nt].compression = PNG_TEXT_COMPRESSION_NONE;
        text[nt].key = (png_charp)"oiio:ColorSpace";
        text[nt].text = (png_charp)"sRGB";
        nt++;
    }
    for (size_t k = 0; k < img->text_count; k++) {
        if (!img->keys[k] || !img->values[k])
            continue;
        text[nt].compression = PNG_TEXT_COMPRESSION_NONE;
        text[nt].key = (png_charp)img->keys[k];
        text[nt].text = (png_charp)img->values[k];
        nt++;
    }
    if (nt)
        png_set_text(png, info, text, (int)nt);
    png_write_info(png, info);
    for (uint32_t y = 0; y < img->height; y++) {
        img->get_row(img->user, y, row);
        png_write_row(png, row);
    }
    png_write_end(png, NULL);
    int e = elm_write_all(fd, sink.buf, sink.size);
    if (e) {
        elm_errorf(err, e == ENOMEM ? ELM_ERR_OUT_OF_MEMORY : ELM_ERR_IO, "cannot write PNG: %s", strerror(e));
        st = e == ENOMEM ? ELM_ERR_OUT_OF_MEMORY : ELM_ERR_IO;
    }
done:
    png = vpng;
    info = vinfo;
    png_destroy_write_struct(&png, &info);
    free(sink.buf);
    free(text);
    free(row);
    return st;
}

static uint32_t quantise(double v, uint32_t maxv)
{
    /* v is known to be in [0, 1) here */
    return (uint32_t)(v * (double)maxv + 0.5);
}

uint32_t elm_srgb_quantise(double x, uint32_t maxv)
{
    if (!(x > 0.0))             /* NaN, negative, zero */
        return 0;
    if (!(x < 1.0))             /* also +Inf */
        return maxv;
    return quantise(elm_srgb_oetf(x), maxv);
}

void elm_png_put_sample(uint8_t *row, size_t i, int bits, uint32_t q)
{
    if (bits == 16) {
        row[2 * i] = (uint8_t)(q >> 8);
        row[2 * i + 1] = (uint8_t)q;
    } else {
        row[i] = (uint8_t)q;
    }
}

static uint32_t encode_rgb(float c, double scale, uint32_t maxv)
{
    if (!(c > 0.0f))            /* NaN, negative, zero */
        return 0;
    return elm_srgb_quantise((double)c * scale, maxv);
}

static uint32_t encode_depth(float f, float empty, uint32_t maxv)
{
    if (f == empty || (isnan(f) && isnan(empty)))
        return 0;
    if (!(f > 0.0f))            /* NaN, negative, zero */
        return 0;
    if (!(f < 1.0f))
        return maxv;
    return quantise((double)f, maxv);
}

/* 1 / the largest finite R, G or B of the map; 1 for a black map. */
static double auto_scale(const elm_map *map)
{
    size_t n = (size_t)map->width * map->height;
    float mx = 0.0f;
    for (size_t i = 0; i < n; i++)
        for (int c = 0; c < 3; c++) {
            float v = map->pixels[i * 4 + (size_t)c];
            if (v > mx && isfinite(v))
                mx = v;
        }
    if (!(mx > 0.0f))
        return 1.0;
    double s = 1.0 / (double)mx;
    return isfinite(s) ? s : 1.0;
}

typedef struct map_rows {
    const elm_map *map;
    double rgb_scale;
    int bits;
} map_rows;

/* Row y of an ELM PNG: RGBA, 8 or 16 bits, big-endian. */
static void map_row(void *user, uint32_t y, uint8_t *row)
{
    const map_rows *mr = user;
    const uint32_t maxv = (1u << mr->bits) - 1u;
    const float *src = mr->map->pixels + (size_t)y * mr->map->width * 4;
    for (uint32_t x = 0; x < mr->map->width; x++) {
        uint32_t q[4];
        for (int c = 0; c < 3; c++)
            q[c] = encode_rgb(src[x * 4 + (uint32_t)c], mr->rgb_scale, maxv);
        q[3] = encode_depth(src[x * 4 + 3], mr->map->empty_value, maxv);
        for (int c = 0; c < 4; c++)
            elm_png_put_sample(row, (size_t)x * 4 + (size_t)c, mr->bits, q[c]);
    }
}

elm_status elm_png_write_fd(int fd, const elm_map *map, const elm_write_desc *desc,
                            elm_error *err)
{
    elm_meta_png png;
    png.depth_bits = desc->format == ELM_FORMAT_PNG16 ? 16 : 8;
    if (!(desc->rgb_scale >= 0.0) || !isfinite(desc->rgb_scale)) {
        elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "PNG: invalid rgb scale %g", desc->rgb_scale);
        return ELM_ERR_INVALID_ARGUMENT;
    }
    png.rgb_scale = desc->rgb_scale > 0.0 ? desc->rgb_scale : auto_scale(map);

    elm_meta meta;
    elm_status st = elm_meta_build(map, desc, &png, &meta, err);
    if (st != ELM_OK)
        return st;

    /* Text chunks: every entry not specific to EXR, in list order. */
    const char *keys[ELM_META_MAX];
    const char *values[ELM_META_MAX];
    char *owned[ELM_META_MAX];
    size_t nt = 0;
    for (size_t k = 0; k < meta.count; k++) {
        const elm_meta_entry *e = &meta.e[k];
        if (e->flags & ELM_META_EXR_ONLY)
            continue;
        owned[nt] = NULL;
        if (e->type == ELM_META_STRING) {
            values[nt] = e->s;
        } else {
            char *buf = malloc(1024);
            if (!buf || elm_meta_value_text(e, buf, 1024) < 0) {
                free(buf);
                for (size_t j = 0; j < nt; j++)
                    free(owned[j]);
                elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "PNG: cannot format metadata %s", e->key);
                return ELM_ERR_OUT_OF_MEMORY;
            }
            values[nt] = owned[nt] = buf;
        }
        keys[nt] = e->key;
        nt++;
    }

    map_rows mr = { map, png.rgb_scale, png.depth_bits };
    elm_png_image img = { map->width, map->height, png.depth_bits, 4, 1, map_row, &mr, keys, values, nt };
    st = elm_png_write_image(fd, &img, err);
    for (size_t j = 0; j < nt; j++)
        free(owned[j]);
    return st;
}

static uint32_t be32(const uint8_t *p)
{
    return ((uint32_t)p[0] << 24) | ((uint32_t)p[1] << 16) | ((uint32_t)p[2] << 8) | p[3];
}

static uint32_t crc_table[256];
static pthread_once_t crc_once = PTHREAD_ONCE_INIT;

static void crc_init(void)
{
    for (uint32_t n = 0; n < 256; n++) {
        uint32_t c = n;
        for (int k = 0; k < 8; k++)
            c = (c & 1u) ? 0xedb88320u ^ (c >> 1) : c >> 1;
        crc_table[n] = c;
    }
}

static uint32_t crc_update(uint32_t crc, const uint8_t *p, size_t n)
{
    for (size_t i = 0; i < n; i++)
        crc = crc_table[(crc ^ p[i]) & 0xffu] ^ (crc >> 8);
    return crc;
}
/* pread of n bytes at off, retried after EINTR and short reads: the count
 * read (less than n only at the end of the file), or -1 with errno. */
static ssize_t pread_all(int fd, void *buf, size_t n, off_t off)
{
    size_t done = 0;
    while (done < n) {
        ssize_t r = pread(fd, (uint8_t *)buf + done, n - done, off + (off_t)done);
        if (r < 0 && errno == EINTR)
            continue;
        if (r < 0)
            return -1;
        if (r == 0)
            break;
        done += (size_t)r;
    }
    return (ssize_t)done;
}


/* Walks the chunk structure (lengths, CRCs, IHDR first, IDAT, IEND) before
 * libpng sees the file: libpng reports a truncated or corrupt file on
 * stderr by itself, and a clear message here is better anyway. */
static elm_status png_check_chunks(int fd, uint64_t file_size, const char *path, uint64_t *out_idat_bytes,
                                   elm_error *err)
{
    pthread_once(&crc_once, crc_init);
    uint64_t off = 8;
    int first = 1, idat = 0;
    *out_idat_bytes = 0;
    uint8_t buf[65536];
    for (;;) {
        uint8_t hdr[8];
        if (off + 12 > file_size || pread_all(fd, hdr, 8, (off_t)off) != 8) {
            elm_errorf(err, ELM_ERR_PARSE, "%s: truncated PNG (no IEND chunk)", path);
            return ELM_ERR_PARSE;
        }
        uint32_t len = be32(hdr);
        char type[5] = {(char)hdr[4], (char)hdr[5], (char)hdr[6], (char)hdr[7], 0};
        for (int k = 0; k < 4; k++)
            if (!((type[k] >= 'A' && type[k] <= 'Z') || (type[k] >= 'a' && type[k] <= 'z'))) {
                elm_errorf(err, ELM_ERR_PARSE, "%s: corrupt PNG: bad chunk type at offset %llu", path,
                           (unsigned long long)off);
                return ELM_ERR_PARSE;
            }
        if (len > 0x7fffffffu || off + 12 + len > file_size) {
            elm_errorf(err, ELM_ERR_PARSE, "%s: truncated PNG (chunk %s at offset %llu)", path, type,
                       (unsigned long long)off);
            return ELM_ERR_PARSE;
        }
        if (first && strcmp(type, "IHDR") != 0) {
            elm_errorf(err, ELM_ERR_PARSE, "%s: corrupt PNG: IHDR is not the first chunk", path);
            return ELM_ERR_PARSE;
        }
        first = 0;
        uint32_t crc = crc_update(0xffffffffu, hdr + 4, 4);
        uint64_t pos = off + 8, end = off + 8 + len;
        while (pos < end) {
            size_t want = end - pos > sizeof buf ? sizeof buf : (size_t)(end - pos);
            ssize_t n = pread_all(fd, buf, want, (off_t)pos);
            if (n <= 0) {
                elm_errorf(err, ELM_ERR_IO, "%s: %s", path, n < 0 ? strerror(errno) : "short read");
                return ELM_ERR_IO;
            }
            crc = crc_update(crc, buf, (size_t)n);
            pos += (uint64_t)n;
        }
        uint8_t crcb[4];
        if (pread_all(fd, crcb, 4, (off_t)end) != 4) {
            elm_errorf(err, ELM_ERR_PARSE, "%s: truncated PNG", path);
            return ELM_ERR_PARSE;
        }
        if ((crc ^ 0xffffffffu) != be32(crcb)) {
            elm_errorf(err, ELM_ERR_PARSE, "%s: corrupt PNG: CRC error in chunk %s at offset %llu",
                       path, type, (unsigned long long)off);
            return ELM_ERR_PARSE;
        }
        if (strcmp(type, "IDAT") == 0) {
            idat = 1;
            *out_idat_bytes += len;
        }
        if (strcmp(type, "IEND") == 0)
            break;
        off = end + 4;
    }
    if (!idat) {
        elm_errorf(err, ELM_ERR_PARSE, "%s: corrupt PNG: no image data", path);
        return ELM_ERR_PARSE;
    }
    return ELM_OK;
}

elm_status elm_png_read(int fd, uint64_t file_size, const char *path,
                        const elm_limits *limits, elm_map **out_map,
                        elm_meta_info *info, elm_error *err)
{
    *out_map = NULL;
    /* The IHDR, checked before anything decodes a pixel. */
    uint8_t head[33];
    ssize_t got = file_size >= sizeof head ? pread_all(fd, head, sizeof head, 0) : 0;
    if (got != (ssize_t)sizeof head || be32(head + 8) != 13 || memcmp(head + 12, "IHDR", 4) != 0) {
        elm_errorf(err, ELM_ERR_PARSE, "%s: truncated or invalid PNG (no IHDR)", path);
        return ELM_ERR_PARSE;
    }
    uint32_t w = be32(head + 16), h = be32(head + 20);
    int depth = head[24], ctype = head[25];
    if (w == 0 || h == 0 || w > 0x7fffffffu || h > 0x7fffffffu) {
        elm_errorf(err, ELM_ERR_PARSE, "%s: invalid PNG size %ux%u", path, (unsigned)w, (unsigned)h);
        return ELM_ERR_PARSE;
    }
    const uint64_t max_w = limits->max_texture_dim;
    const uint64_t max_h = (uint64_t)limits->max_texture_dim * 6;
    uint64_t bytes = elm_meta_pixel_bytes(w, h);
    if (w > max_w || h > max_h) {
        elm_errorf(err, ELM_ERR_LIMIT, "%s: image %ux%u exceeds the limit %llux%llu", path,
                   (unsigned)w, (unsigned)h, (unsigned long long)max_w, (unsigned long long)max_h);
        return ELM_ERR_LIMIT;
    }
    /* What reading it costs at its peak, from the IHDR, against the memory
     * budget: the float map (16 bytes per texel, elm_meta_pixel_bytes) and
     * the decoder's 16-bit RGBA copy (8) it is converted from; before the
     * copy exists, the decoder's own buffers (at most 8 + 8) are no more. */
    uint64_t cost = bytes / 2 * 3;
    if (!bytes || cost > limits->max_memory_bytes || bytes > SIZE_MAX) {
        elm_errorf(err, ELM_ERR_LIMIT, "%s: map %ux%u needs %llu bytes to read (%llu for the map, 24 bytes per texel in all), "
                   "over the memory limit of %llu", path, (unsigned)w, (unsigned)h, (unsigned long long)cost,
                   (unsigned long long)bytes, (unsigned long long)limits->max_memory_bytes);
        return ELM_ERR_LIMIT;
    }
    if (ctype != 6 || (depth != 8 && depth != 16)) {
        elm_errorf(err, ELM_ERR_PARSE,
                   "%s: not an ELM PNG: expected 8- or 16-bit RGBA, found colour type %d at %d bits",
                   path, ctype, depth);
        return ELM_ERR_PARSE;
    }

    uint64_t idat_bytes = 0;
    elm_status cst = png_check_chunks(fd, file_size, path, &idat_bytes, err);
    if (cst != ELM_OK)
        return cst;
    /* Deflate expands a byte at most 1032 times: image data too short for
     * the declared size is refused before the decoder allocates the image
     * (a 318 KB PNG declaring 16384^2 cost 2.5 GB and 21 s before libpng
     * found it truncated: tests/cli/bombs.sh map-bomb). */
    uint64_t raw = (uint64_t)h * (1 + (uint64_t)w * 4 * (uint64_t)(depth / 8));
    if (raw > (idat_bytes + 16) * 1032) {
        elm_errorf(err, ELM_ERR_PARSE, "%s: corrupt PNG: %ux%u needs %llu bytes of pixel data, more than its %llu bytes of "
                   "compressed image data can hold (truncated file?)", path, (unsigned)w, (unsigned)h,
                   (unsigned long long)raw, (unsigned long long)idat_bytes);
        return ELM_ERR_PARSE;
    }

    elm_error oerr = { 0 };
    const elm_oiio_api *api = elm_oiio(&oerr);
    if (!api) {
        elm_errorf(err, ELM_ERR_UNSUPPORTED, "%s: cannot read PNG: %s", path, oerr.message);
        return ELM_ERR_UNSUPPORTED;
    }
    elm_oiio_png r = { 0 };
    int rc = api->png_read(path, w > h ? w : h, &r, &oerr);
    const uint32_t rw = r.width, rh = r.height;
    const int bits = r.bits;
    uint16_t *px = r.pixels;
    char *kblock = r.keys, *vblock = r.values;
    const size_t nt = r.text_count;
    if (rc != ELM_OK) {
        elm_errorf(err, (elm_status)rc, "%s: %s", path, oerr.message);
        return (elm_status)rc;
    }

    elm_status st = ELM_OK;
    const char **keys = NULL, **values = NULL;
    elm_map *map = NULL;
    float *lut = NULL;
    if (rw != w || rh != h || bits != depth) {
        elm_errorf(err, ELM_ERR_IO, "%s: the PNG changed while it was read", path);
        st = ELM_ERR_IO;
        goto out;
    }
    keys = calloc(nt + 1, sizeof *keys);
    values = calloc(nt + 1, sizeof *values);
    map = calloc(1, sizeof *map);
    if (map)
        map->pixels = elm_big_alloc((size_t)bytes);
    if (!keys || !values || !map || !map->pixels) {
        elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", path);
        st = ELM_ERR_OUT_OF_MEMORY;
        goto out;
    }
    {
        const char *k = kblock, *v = vblock;
        for (size_t i = 0; i < nt; i++) {
            keys[i] = k;
            values[i] = v;
            k += strlen(k) + 1;
            v += strlen(v) + 1;
        }
    }
    map->width = w;
    map->height = h;
    st = elm_meta_parse(&(elm_meta_parse_desc){ .path = path, .keys = keys, .values = values, .count = nt,
                                                .require_png = 1 },
                        map, info, err);
    if (st != ELM_OK)
        goto out;
    if (info->depth_bits != depth) {
        elm_errorf(err, ELM_ERR_PARSE, "%s: metadata elm:depthBits %d disagrees with the %d-bit PNG",
                   path, info->depth_bits, depth);
        st = ELM_ERR_PARSE;
        goto out;
    }

    {
        const uint32_t maxv = (1u << depth) - 1u;
        lut = malloc(((size_t)maxv + 1) * sizeof *lut);
        if (!lut) {
            elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", path);
            st = ELM_ERR_OUT_OF_MEMORY;
            goto out;
        }
        for (uint32_t q = 0; q <= maxv; q++)
            lut[q] = (float)(elm_srgb_eotf((double)q / maxv) / info->rgb_scale);
        const size_t n = (size_t)w * h;
        for (size_t i = 0; i < n; i++) {
            for (int c = 0; c < 4; c++) {
                uint32_t v = px[i * 4 + (size_t)c];
                /* 8-bit samples come widened to 16 bits (v * 257) */
                uint32_t q = depth == 16 ? v : (v * 255u + 32767u) / 65535u;
                map->pixels[i * 4 + (size_t)c] =
                    c < 3 ? lut[q] : (float)((double)q / (double)maxv);
            }
        }
    }

out:
    free(lut);
    free(keys);
    free(values);
    free(kblock);
    free(vblock);
    free(px);
    if (st != ELM_OK && map) {
        elm_big_free(map->pixels);
        free(map);
        map = NULL;
    }
    *out_map = map;
    return st;
}
