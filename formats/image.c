/* image.c - elm_image_decode: PNG and JPEG only (by magic bytes), decoded
 * by the OpenImageIO shim (elm-oiio.so, loaded on first use). A PNG's
 * declared size is checked here already, from its IHDR chunk, so a
 * decompression bomb is refused without loading OpenImageIO at all. */
#include <stdio.h>
#include <string.h>

#include "formats.h"
#include "oiio.h"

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

/* Walks the PNG's chunks: lengths inside the data, CRCs right, IHDR first,
 * IDAT present, IEND reached. libpng reports what it finds wrong through a
 * handler that also prints to stderr; a library must not, so truncated and
 * damaged files are refused here, before the decoder sees them. */
static int png_structure(const unsigned char *b, size_t size, char *err, size_t err_size)
{
    size_t off = 8;
    int idat = 0, first = 1;
    while (off < size) {
        if (size - off < 12) {
            snprintf(err, err_size, "corrupt PNG: truncated chunk header at byte %zu", off);
            return 0;
        }
        uint32_t len = be32(b + off);
        const unsigned char *type = b + off + 4;
        char tn[5];
        for (int k = 0; k < 4; k++)
            tn[k] = (type[k] >= 0x20 && type[k] < 0x7f) ? (char)type[k] : '?';
        tn[4] = 0;
        if (len > 0x7fffffffu || (uint64_t)len > size - off - 12) {
            snprintf(err, err_size, "corrupt PNG: chunk '%s' at byte %zu (length %u) runs past the end of the data (truncated file?)",
                     tn, off, len);
            return 0;
        }
        if (crc32_png(type, (size_t)len + 4) != be32(b + off + 8 + len)) {
            snprintf(err, err_size, "corrupt PNG: chunk '%s' at byte %zu fails its CRC check", tn, off);
            return 0;
        }
        if (first && memcmp(type, "IHDR", 4) != 0) {
            snprintf(err, err_size, "corrupt PNG: the first chunk is '%s', not IHDR", tn);
            return 0;
        }
        first = 0;
        if (memcmp(type, "IDAT", 4) == 0)
            idat = 1;
        if (memcmp(type, "IEND", 4) == 0) {
            if (!idat) {
                snprintf(err, err_size, "corrupt PNG: no image data (IDAT)");
                return 0;
            }
            return 1;
        }
        off += 12 + (size_t)len;
    }
    snprintf(err, err_size, "corrupt PNG: no IEND chunk (truncated file?)");
    return 0;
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

elm_status elm_image_decode(const void *data, size_t size, const elm_limits *limits,
                            elm_image *out_image, char *err, size_t err_size)
{
    if (err && err_size)
        err[0] = 0;
    if (!out_image || (!data && size)) {
        if (err && err_size)
            snprintf(err, err_size, "elm_image_decode: invalid argument");
        return ELM_ERR_INVALID_ARGUMENT;
    }
    memset(out_image, 0, sizeof *out_image);
    elm_limits l;
    if (limits)
        l = *limits;
    else
        memset(&l, 0, sizeof l);
    elm_limits_resolve(&l);

    const unsigned char *b = data;
    int png = size >= 8 && memcmp(b, png_magic, 8) == 0;
    int jpeg = size >= 3 && b[0] == 0xff && b[1] == 0xd8 && b[2] == 0xff;
    if (!png && !jpeg) {
        const char *what = sniff(b, size);
        if (err && err_size) {
            if (what)
                snprintf(err, err_size, "not a PNG or JPEG image (%s); elm decodes PNG and JPEG only", what);
            else
                snprintf(err, err_size, "not a PNG or JPEG image (the data starts with %02x %02x %02x %02x)",
                         size > 0 ? b[0] : 0, size > 1 ? b[1] : 0, size > 2 ? b[2] : 0, size > 3 ? b[3] : 0);
        }
        return ELM_ERR_UNSUPPORTED;
    }
    if (png) {
        /* IHDR: length 13, "IHDR", width, height (big endian) */
        if (size < 8 + 8 + 13 || be32(b + 8) != 13 || memcmp(b + 12, "IHDR", 4) != 0) {
            if (err && err_size)
                snprintf(err, err_size, "corrupt PNG: no IHDR chunk");
            return ELM_ERR_PARSE;
        }
        uint32_t w = be32(b + 16), h = be32(b + 20);
        if (w == 0 || h == 0 || w > 0x7fffffffu || h > 0x7fffffffu) {
            if (err && err_size)
                snprintf(err, err_size, "corrupt PNG: invalid size %ux%u", w, h);
            return ELM_ERR_PARSE;
        }
        if (w > l.max_texture_dim || h > l.max_texture_dim) {
            if (err && err_size)
                snprintf(err, err_size, "image is %ux%u, over the limit of %u pixels per side", w, h, l.max_texture_dim);
            return ELM_ERR_LIMIT;
        }
        if ((uint64_t)w * h * 4 > l.max_texture_bytes) {
            if (err && err_size)
                snprintf(err, err_size, "image is %ux%u (%llu bytes decoded), over the texture budget of %llu bytes",
                         w, h, (unsigned long long)((uint64_t)w * h * 4), (unsigned long long)l.max_texture_bytes);
            return ELM_ERR_LIMIT;
        }
    }
    if (png) {
        char perr[256];
        if (!png_structure(b, size, perr, sizeof perr)) {
            if (err && err_size)
                snprintf(err, err_size, "%s", perr);
            return ELM_ERR_PARSE;
        }
    }
    char why[512] = "";
    const elm_oiio_api *api = elm_oiio(why, sizeof why);
    if (!api) {
        if (err && err_size)
            snprintf(err, err_size, "cannot decode textures: %s", why);
        return ELM_ERR_UNSUPPORTED;
    }
    uint32_t w = 0, h = 0;
    uint8_t *px = NULL;
    int st = api->decode(data, size, l.max_texture_dim, l.max_texture_bytes, &w, &h, &px, err, err_size);
    if (st != ELM_OK) {
        if (st <= ELM_OK || st >= ELM_STATUS_COUNT)
            st = ELM_ERR_PARSE;
        return (elm_status)st;
    }
    if (!px || !w || !h) {
        if (err && err_size)
            snprintf(err, err_size, "the decoder returned an empty image");
        return ELM_ERR_PARSE;
    }
    out_image->width = w;
    out_image->height = h;
    out_image->pixels = px;
    return ELM_OK;
}
