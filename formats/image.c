/* image.c - elm_image_decode: PNG and JPEG only (by magic bytes), decoded
 * with libpng / libjpeg (imgdec.c; OpenImageIO was used before and costs
 * 0.3-0.8 s to load). A PNG's declared size is checked here already, from
 * its IHDR chunk, so a decompression bomb is refused before any decoder
 * allocates anything.
 *
 * The decoder only ever sees pixels: the metadata elm has no use for
 * (JPEG APP1..APP15 but APP14, comments; PNG ancillary chunks but tRNS)
 * is cut from a copy first: less code to trust (OpenImageIO 2.4, the
 * decoder before, parsed it with bugs of its own: a JPEG ICC profile whose 'mluc' record points past the
 * profile makes decode_icc_profile read out of bounds: found by
 * tests/fuzz/fuzz_image, regression tests/fuzz/regress/image/). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "internal.h"
#include "imgdec.h"
#include "meta.h"

static const unsigned char png_magic[8] = { 0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n' };

static uint32_t be32(const unsigned char *p)
{
    return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | (uint32_t)p[3];
}

/* CRC-32 as PNG uses it; the table is built per call (2048 steps), so
 * concurrent decodes share no state. */
static uint32_t crc32_png(const unsigned char *p, size_t n)
{
    uint32_t table[256];
    for (uint32_t i = 0; i < 256; i++) {
        uint32_t c = i;
        for (int k = 0; k < 8; k++)
            c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
        table[i] = c;
    }
    uint32_t crc = 0xffffffffu;
    for (size_t i = 0; i < n; i++)
        crc = table[(crc ^ p[i]) & 0xff] ^ (crc >> 8);
    return ~crc;
}

uint64_t elm_texture_cost(uint32_t width, uint32_t height)
{
    /* 4 bytes of RGBA8 kept in the scene + 4 in OpenGL + a third of that
     * for the mipmap chain: 28/3 per texel, rounded up */
    uint64_t texels = (uint64_t)width * height;
    return (texels * 28 + 2) / 3;
}

uint64_t elm_texture_decode_cost(uint32_t width, uint32_t height, unsigned channels, unsigned sample_bytes)
{
    /* the decoder's copy at its bit depth (1, 2 and 4-bit samples are
     * unpacked to bytes), the channels at 8 bits, then RGBA8 */
    uint64_t texels = (uint64_t)width * height;
    return texels * ((uint64_t)channels * sample_bytes + channels + 4);
}

/* The header's size against the limits, before any pixel is decoded: what
 * the texture costs once loaded (elm_texture_cost) against the texture
 * budget, and what decoding it takes at its channel count and bit depth
 * against the memory budget. A 31 KB 1-bit greyscale PNG declaring
 * 16000x16000 (1 GB as RGBA, 3.4 GB at its peak once in OpenGL with
 * mipmaps) passed the old check of 4 bytes per texel: tests/cli/bombs.sh. */
static int image_within_budget(uint32_t w, uint32_t h, unsigned channels, unsigned sample_bytes, const elm_limits *l,
                               elm_error *err)
{
    uint64_t cost = elm_texture_cost(w, h), decode = elm_texture_decode_cost(w, h, channels, sample_bytes);
    if (cost > l->max_texture_bytes) {
        elm_errorf(err, ELM_ERR_LIMIT, "image is %ux%u: it would cost %llu bytes (RGBA and its OpenGL copy with mipmaps, "
                   "28/3 bytes per texel), over the texture budget of %llu bytes (--limit texture-bytes)", w, h,
                   (unsigned long long)cost, (unsigned long long)l->max_texture_bytes);
        return 0;
    }
    if (decode > l->max_memory_bytes) {
        elm_errorf(err, ELM_ERR_LIMIT, "image is %ux%u, %u channel%s of %u bit%s: decoding it takes %llu bytes, over the "
                   "%llu bytes left of the memory budget (--limit memory-bytes)", w, h, channels, channels == 1 ? "" : "s",
                   8 * sample_bytes, sample_bytes == 1 ? "s or fewer" : "s", (unsigned long long)decode,
                   (unsigned long long)l->max_memory_bytes);
        return 0;
    }
    return 1;
}

/* Walks the PNG's chunks: lengths inside the data, CRCs right, IHDR first,
 * IDAT present, IEND reached. libpng reports what it finds wrong through a
 * handler that also prints to stderr; a library must not, so truncated and
 * damaged files are refused here, before the decoder sees them. */
static int png_structure(const unsigned char *b, size_t size, uint64_t *out_idat_bytes, elm_error *err)
{
    size_t off = 8;
    int idat = 0, first = 1;
    *out_idat_bytes = 0;
    while (off < size) {
        if (size - off < 12) {
            elm_errorf(err, ELM_ERR_PARSE, "corrupt PNG: truncated chunk header at byte %zu", off);
            return 0;
        }
        uint32_t len = be32(b + off);
        const unsigned char *type = b + off + 4;
        char tn[5];
        for (int k = 0; k < 4; k++)
            tn[k] = (type[k] >= 0x20 && type[k] < 0x7f) ? (char)type[k] : '?';
        tn[4] = 0;
        if (len > 0x7fffffffu || (uint64_t)len > size - off - 12) {
            elm_errorf(err, ELM_ERR_PARSE, "corrupt PNG: chunk '%s' at byte %zu (length %u) runs past the end of the data (truncated file?)",
                       tn, off, len);
            return 0;
        }
        if (crc32_png(type, (size_t)len + 4) != be32(b + off + 8 + len)) {
            elm_errorf(err, ELM_ERR_PARSE, "corrupt PNG: chunk '%s' at byte %zu fails its CRC check", tn, off);
            return 0;
        }
        if (first && memcmp(type, "IHDR", 4) != 0) {
            elm_errorf(err, ELM_ERR_PARSE, "corrupt PNG: the first chunk is '%s', not IHDR", tn);
            return 0;
        }
        first = 0;
        if (memcmp(type, "IDAT", 4) == 0) {
            idat = 1;
            *out_idat_bytes += len;
        }
        if (memcmp(type, "IEND", 4) == 0) {
            if (!idat) {
                elm_errorf(err, ELM_ERR_PARSE, "corrupt PNG: no image data (IDAT)");
                return 0;
            }
            return 1;
        }
        off += 12 + (size_t)len;
    }
    elm_errorf(err, ELM_ERR_PARSE, "corrupt PNG: no IEND chunk (truncated file?)");
    return 0;
}

/* A copy of a PNG whose chunk structure png_structure has checked, with
 * the critical chunks and tRNS only (up to IEND). NULL: out of memory. */
static unsigned char *png_pixels_only(const unsigned char *b, size_t size, size_t *out_size)
{
    unsigned char *o = malloc(size);
    if (!o)
        return NULL;
    memcpy(o, b, 8);
    size_t off = 8, n = 8;
    while (off + 12 <= size) {
        size_t len = be32(b + off);
        const unsigned char *type = b + off + 4;
        int critical = type[0] >= 'A' && type[0] <= 'Z';
        if (critical || memcmp(type, "tRNS", 4) == 0) {
            memcpy(o + n, b + off, 12 + len);
            n += 12 + len;
        }
        if (memcmp(type, "IEND", 4) == 0)
            break;
        off += 12 + len;
    }
    *out_size = n;
    return o;
}

/* A copy of a JPEG without the header segments that only carry metadata:
 * APP1..APP13 and APP15 (Exif, ICC profiles, XMP, Photoshop/IPTC, ...) and
 * comments. APP0 (JFIF) and APP14 (Adobe: the colour transform) stay;
 * from the first SOS on, the bytes are copied unchanged.
 *
 * The frame header (SOF) is checked on the way, before any decoder runs:
 * baseline, extended and progressive Huffman coding only (what web
 * viewers read; lossless, hierarchical and arithmetic-coded JPEGs are
 * refused), the size within the limits, and enough entropy-coded data for
 * it: every 8x8 block of a scan costs at least one bit, so a file of N
 * bytes after its first SOS cannot hold more than 8N blocks of any
 * component. libjpeg allocates a progressive image's whole coefficient
 * buffer when decoding starts, so without this a 286-byte progressive
 * JPEG declaring 64737x8627 made it allocate 1 GB (tests/fuzz/fuzz_image;
 * regression tests/fuzz/regress/image/). Returns NULL with *st and err
 * set on refusal. */
static unsigned char *jpeg_pixels_only(const unsigned char *b, size_t size, const elm_limits *l, size_t *out_size,
                                       elm_status *st, elm_error *err)
{
    *st = ELM_ERR_PARSE;
    unsigned char *o = malloc(size);
    if (!o) {
        *st = ELM_ERR_OUT_OF_MEMORY;
        elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "out of memory");
        return NULL;
    }
    memcpy(o, b, 2);
    size_t p = 2, n = 2;
    uint32_t w = 0, h = 0;
    uint64_t min_blocks = 0;
    int frame = 0;
    for (;;) {
        if (p >= size || b[p] != 0xff) {
            elm_errorf(err, ELM_ERR_PARSE, "corrupt JPEG: %s at byte %zu", p >= size ? "the data ends before the image" : "no marker", p);
            goto fail;
        }
        while (p + 1 < size && b[p + 1] == 0xff)
            p++;                /* fill bytes */
        if (p + 1 >= size) {
            elm_errorf(err, ELM_ERR_PARSE, "corrupt JPEG: the data ends before the image");
            goto fail;
        }
        unsigned m = b[p + 1];
        if (m == 0xd8 || m == 0xd9 || m == 0x00) {
            elm_errorf(err, ELM_ERR_PARSE, "corrupt JPEG: marker %02x before the image data (byte %zu)", m, p);
            goto fail;
        }
        if ((m >= 0xd0 && m <= 0xd7) || m == 0x01) {
            memcpy(o + n, b + p, 2);
            n += 2;
            p += 2;
            continue;
        }
        if (p + 4 > size) {
            elm_errorf(err, ELM_ERR_PARSE, "corrupt JPEG: truncated segment at byte %zu", p);
            goto fail;
        }
        size_t len = (size_t)b[p + 2] << 8 | b[p + 3];
        if (len < 2 || (m != 0xda && len > size - p - 2)) {
            elm_errorf(err, ELM_ERR_PARSE, "corrupt JPEG: segment %02x at byte %zu runs past the end of the data", m, p);
            goto fail;
        }
        if (m >= 0xc0 && m <= 0xcf && m != 0xc4 && m != 0xc8 && m != 0xcc) {     /* SOFn */
            if (m != 0xc0 && m != 0xc1 && m != 0xc2) {
                elm_errorf(err, ELM_ERR_UNSUPPORTED, "unsupported JPEG coding (SOF%u: %s); elm decodes baseline and progressive JPEG",
                           m - 0xc0, m == 0xc3 || m == 0xc7 || m == 0xcb || m == 0xcf ? "lossless"
                                   : m >= 0xc9 ? "arithmetic coding" : "hierarchical");
                *st = ELM_ERR_UNSUPPORTED;
                goto fail;
            }
            const unsigned char *f = b + p + 4;
            unsigned nc = len >= 8 ? f[5] : 0;
            if (frame || len < 8 || nc < 1 || nc > 4 || len != 8 + 3 * (size_t)nc) {
                elm_errorf(err, ELM_ERR_PARSE, "corrupt JPEG: %s at byte %zu", frame ? "a second frame header" : "invalid frame header", p);
                goto fail;
            }
            frame = 1;
            h = (uint32_t)f[1] << 8 | f[2];
            w = (uint32_t)f[3] << 8 | f[4];
            if (!w || !h) {
                elm_errorf(err, ELM_ERR_PARSE, "corrupt JPEG: size %ux%u%s", w, h, h ? "" : " (a height given later, by DNL, is not supported)");
                goto fail;
            }
            if (w > l->max_texture_dim || h > l->max_texture_dim) {
                elm_errorf(err, ELM_ERR_LIMIT, "image is %ux%u, over the limit of %u pixels per side", w, h, l->max_texture_dim);
                *st = ELM_ERR_LIMIT;
                goto fail;
            }
            if (!image_within_budget(w, h, nc, 1, l, err)) {
                *st = ELM_ERR_LIMIT;
                goto fail;
            }
            unsigned hmax = 1, vmax = 1;
            for (unsigned k = 0; k < nc; k++) {
                unsigned hs = f[7 + 3 * k] >> 4, vs = f[7 + 3 * k] & 15;
                if (hs < 1 || hs > 4 || vs < 1 || vs > 4) {
                    elm_errorf(err, ELM_ERR_PARSE, "corrupt JPEG: component %u has sampling %ux%u", k, hs, vs);
                    goto fail;
                }
                hmax = hs > hmax ? hs : hmax;
                vmax = vs > vmax ? vs : vmax;
            }
            for (unsigned k = 0; k < nc; k++) {
                unsigned hs = f[7 + 3 * k] >> 4, vs = f[7 + 3 * k] & 15;
                uint64_t cw = ((uint64_t)w * hs + hmax - 1) / hmax, ch = ((uint64_t)h * vs + vmax - 1) / vmax;
                uint64_t blocks = ((cw + 7) / 8) * ((ch + 7) / 8);
                if (k == 0 || blocks < min_blocks)
                    min_blocks = blocks;
            }
        }
        if (m == 0xda) {        /* start of scan: the rest is image data */
            if (!frame) {
                elm_errorf(err, ELM_ERR_PARSE, "corrupt JPEG: image data before the frame header");
                goto fail;
            }
            if ((uint64_t)(size - p) * 8 < min_blocks) {
                elm_errorf(err, ELM_ERR_PARSE, "corrupt JPEG: %ux%u needs at least %llu bytes of image data, the file has %zu "
                           "(truncated file?)", w, h, (unsigned long long)((min_blocks + 7) / 8), size - p);
                goto fail;
            }
            memcpy(o + n, b + p, size - p);
            n += size - p;
            break;
        }
        int metadata = (m >= 0xe1 && m <= 0xef && m != 0xee) || m == 0xfe;
        if (!metadata) {
            memcpy(o + n, b + p, 2 + len);
            n += 2 + len;
        }
        p += 2 + len;
    }
    *out_size = n;
    *st = ELM_OK;
    return o;
fail:
    free(o);
    return NULL;
}

/* What the bytes look like, for the refusal message. */
static const char *sniff(const unsigned char *b, size_t n)
{
    if (n >= 6 && (memcmp(b, "GIF87a", 6) == 0 || memcmp(b, "GIF89a", 6) == 0)) return "a GIF image";
    if (n >= 2 && b[0] == 'B' && b[1] == 'M') return "a BMP image";
    if (n >= 12 && memcmp(b, "RIFF", 4) == 0 && memcmp(b + 8, "WEBP", 4) == 0) return "a WebP image";
    if (n >= 12 && memcmp(b, "\xabKTX 20\xbb", 8) == 0) return "a KTX2 texture";
    if (n >= 4 && memcmp(b, "DDS ", 4) == 0) return "a DDS texture";
    if (n >= 4 && memcmp(b, "8BPS", 4) == 0) return "a Photoshop file";
    if (n >= 4 && (memcmp(b, "II*", 3) == 0 || memcmp(b, "MM\0*", 4) == 0)) return "a TIFF image";
    if (n >= 4 && memcmp(b, "\x76\x2f\x31\x01", 4) == 0) return "an OpenEXR image";
    if (n >= 10 && memcmp(b, "#?RADIANCE", 10) == 0) return "a Radiance HDR image";
    if (n == 0) return "empty";
    return NULL;
}

/* The PNG's header, chunk structure and size against the limits, before
 * any decoder sees it (elm_image_decode, elm_image_decode_float). */
static elm_status png_precheck(const unsigned char *b, size_t size, const elm_limits *lim, elm_error *err)
{
    const elm_limits l = *lim;
    {
        /* IHDR: length 13, "IHDR", width, height (big endian) */
        if (size < 8 + 8 + 13 || be32(b + 8) != 13 || memcmp(b + 12, "IHDR", 4) != 0) {
            elm_errorf(err, ELM_ERR_PARSE, "corrupt PNG: no IHDR chunk");
            return ELM_ERR_PARSE;
        }
        uint32_t w = be32(b + 16), h = be32(b + 20);
        if (w == 0 || h == 0 || w > 0x7fffffffu || h > 0x7fffffffu) {
            elm_errorf(err, ELM_ERR_PARSE, "corrupt PNG: invalid size %ux%u", w, h);
            return ELM_ERR_PARSE;
        }
        if (w > l.max_texture_dim || h > l.max_texture_dim) {
            elm_errorf(err, ELM_ERR_LIMIT, "image is %ux%u, over the limit of %u pixels per side", w, h, l.max_texture_dim);
            return ELM_ERR_LIMIT;
        }
        /* channels as the decoder delivers them: a palette (3) may
         * become RGBA through tRNS, so it counts as 4 */
        static const unsigned decoded_channels[7] = { 1, 0, 3, 4, 2, 0, 4 };
        unsigned ct = b[25] < 7 ? b[25] : 6;
        if (!image_within_budget(w, h, decoded_channels[ct] ? decoded_channels[ct] : 4, b[24] > 8 ? 2 : 1, &l, err))
            return ELM_ERR_LIMIT;
    }
    {
        elm_error perr = { 0 };
        uint64_t idat_bytes = 0;
        if (!png_structure(b, size, &idat_bytes, &perr)) {
            elm_errorf(err, ELM_ERR_PARSE, "%s", perr.message);
            return ELM_ERR_PARSE;
        }
        /* Deflate turns one byte into at most 1032 (a 2-bit length/distance
         * pair per 258 bytes), so image data too short for the declared
         * size is a truncated or forged file: refused before the decoder
         * allocates the whole image (a 100-byte stream declaring 16384^2
         * would otherwise cost a 1 GiB allocation before libpng notices). */
        static const unsigned channels[7] = { 1, 0, 3, 1, 2, 0, 4 };
        unsigned ct = b[25], depth = b[24];
        uint32_t w = be32(b + 16), h = be32(b + 20);
        if (ct < 7 && channels[ct] && depth && depth <= 16) {
            uint64_t raw_min = (uint64_t)w * h * channels[ct] * depth / 8;
            uint64_t raw_max = (idat_bytes + 16) * 1032;
            if (raw_min > raw_max) {
                elm_errorf(err, ELM_ERR_PARSE, "corrupt PNG: %ux%u needs at least %llu bytes of pixel data, more than its "
                           "%llu bytes of compressed image data can hold (truncated file?)", w, h,
                           (unsigned long long)raw_min, (unsigned long long)idat_bytes);
                return ELM_ERR_PARSE;
            }
        }
    }
    return ELM_OK;
}

elm_status elm_image_decode(const void *data, size_t size, const elm_limits *limits,
                            elm_image *out_image, elm_error *err)
{
    elm_error_clear(err);
    if (!out_image || (!data && size)) {
        elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "elm_image_decode: invalid argument");
        return ELM_ERR_INVALID_ARGUMENT;
    }
    memset(out_image, 0, sizeof *out_image);
    elm_limits l = elm_limits_or_defaults(limits);

    const unsigned char *b = data;
    int png = size >= 8 && memcmp(b, png_magic, 8) == 0;
    int jpeg = size >= 3 && b[0] == 0xff && b[1] == 0xd8 && b[2] == 0xff;
    if (!png && !jpeg) {
        const char *what = sniff(b, size);
        if (err) {
            if (what)
                elm_errorf(err, ELM_ERR_UNSUPPORTED, "not a PNG or JPEG image (%s); elm decodes PNG and JPEG only", what);
            else
                elm_errorf(err, ELM_ERR_UNSUPPORTED, "not a PNG or JPEG image (the data starts with %02x %02x %02x %02x)",
                           size > 0 ? b[0] : 0, size > 1 ? b[1] : 0, size > 2 ? b[2] : 0, size > 3 ? b[3] : 0);
        }
        return ELM_ERR_UNSUPPORTED;
    }
    if (png) {
        elm_status pst = png_precheck(b, size, &l, err);
        if (pst != ELM_OK)
            return pst;
    }
    size_t clean_size = 0;
    elm_status cst = ELM_ERR_OUT_OF_MEMORY;
    elm_error jerr = { .message = "out of memory" };
    unsigned char *clean = png ? png_pixels_only(b, size, &clean_size)
                               : jpeg_pixels_only(b, size, &l, &clean_size, &cst, &jerr);
    if (!clean) {
        elm_errorf(err, cst, "%s", jerr.message);
        return cst;
    }
    uint32_t w = 0, h = 0;
    uint8_t *px = NULL;
    int st = elm_imgdec_decode(&(elm_imgdec_desc){ .data = clean, .size = clean_size,
                                                  .max_dim = l.max_texture_dim, .max_bytes = l.max_texture_bytes },
                               &w, &h, &px, err);
    free(clean);
    if (st != ELM_OK) {
        if (st <= ELM_OK || st >= ELM_STATUS_COUNT)
            st = ELM_ERR_PARSE;
        return (elm_status)st;
    }
    if (!px || !w || !h) {
        elm_errorf(err, ELM_ERR_PARSE, "the decoder returned an empty image");
        return ELM_ERR_PARSE;
    }
    out_image->width = w;
    out_image->height = h;
    out_image->pixels = px;
    return ELM_OK;
}

uint64_t elm_texture_float_cost(uint32_t width, uint32_t height)
{
    uint64_t texels = (uint64_t)width * height;
    return texels * 16 + (texels * 16 * 4 + 2) / 3;
}

elm_status elm_image_decode_float(const void *data, size_t size, const elm_limits *limits, uint32_t *out_w,
                                  uint32_t *out_h, float **out_rgba, elm_error *err)
{
    elm_error_clear(err);
    *out_rgba = NULL;
    *out_w = *out_h = 0;
    elm_limits l;
    if (limits)
        l = *limits;
    else
        memset(&l, 0, sizeof l);
    elm_limits_resolve(&l);
    const unsigned char *b = data;
    if (!data && size) {
        elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "elm_image_decode_float: invalid argument");
        return ELM_ERR_INVALID_ARGUMENT;
    }
    if (size >= 4 && memcmp(b, "\x76\x2f\x31\x01", 4) == 0)
        return elm_exr_image_decode(data, size, &l, out_w, out_h, out_rgba, err);
    if (!(size >= 8 && memcmp(b, png_magic, 8) == 0)) {
        const char *what = size >= 3 && b[0] == 0xff && b[1] == 0xd8 && b[2] == 0xff ? "a JPEG image" : sniff(b, size);
        if (what)
            elm_errorf(err, ELM_ERR_UNSUPPORTED, "not an OpenEXR or PNG image (%s); an HDR image must be EXR or PNG", what);
        else
            elm_errorf(err, ELM_ERR_UNSUPPORTED, "not an OpenEXR or PNG image (the data starts with %02x %02x %02x %02x)",
                       size > 0 ? b[0] : 0, size > 1 ? b[1] : 0, size > 2 ? b[2] : 0, size > 3 ? b[3] : 0);
        return ELM_ERR_UNSUPPORTED;
    }
    elm_status st = png_precheck(b, size, &l, err);
    if (st != ELM_OK)
        return st;
    uint32_t w = be32(b + 16), h = be32(b + 20);
    uint64_t cost = elm_texture_float_cost(w, h);
    if (cost > l.max_texture_bytes || cost > l.max_memory_bytes) {
        int tex = cost > l.max_texture_bytes;
        elm_errorf(err, ELM_ERR_LIMIT, "image is %ux%u: as float RGBA with its OpenGL copy it needs %llu bytes, over the "
                   "%s of %llu bytes (--limit %s)", w, h, (unsigned long long)cost,
                   tex ? "texture budget" : "memory budget", (unsigned long long)(tex ? l.max_texture_bytes :
                   l.max_memory_bytes), tex ? "texture-bytes" : "memory-bytes");
        return ELM_ERR_LIMIT;
    }
    size_t clean_size = 0;
    unsigned char *clean = png_pixels_only(b, size, &clean_size);
    if (!clean) {
        elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "out of memory");
        return ELM_ERR_OUT_OF_MEMORY;
    }
    int dst = elm_imgdec_png_float(&(elm_imgdec_desc){ .data = clean, .size = clean_size,
                                                      .max_dim = l.max_texture_dim, .max_bytes = l.max_texture_bytes },
                                   out_w, out_h, out_rgba, err);
    free(clean);
    if (dst != ELM_OK) {
        free(*out_rgba);
        *out_rgba = NULL;
        return dst <= ELM_OK || dst >= ELM_STATUS_COUNT ? ELM_ERR_PARSE : (elm_status)dst;
    }
    return ELM_OK;
}
