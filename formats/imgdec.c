/* imgdec.c - PNG and JPEG bytes to RGBA8 with libpng and libjpeg(-turbo)
 * directly: both load in milliseconds, where OpenImageIO's 261 libraries
 * cost 0.3-0.8 s per process (../shared/notes/dependencies.md).
 *
 * elm_image_decode (image.c) checks the header, the chunk or segment
 * structure and the size limits first and hands over a copy without
 * metadata; this file decodes that copy. The pixels are what OpenImageIO
 * 2.4 gives for the same bytes (tests/unit/test_imgdec.c compares the
 * two on every test image): no gamma or colour management, palette and
 * tRNS expanded, 1/2/4-bit grey scaled to 8 bits, 16-bit samples rounded
 * to 8, unassociated alpha, Adobe CMYK JPEGs as R = C*K (inverted
 * storage), grey as R = G = B.
 *
 * Errors: both libraries report through a handler that longjmps back here
 * with the message kept (nothing is printed); warnings are ignored (as
 * OpenImageIO does). Memory: libpng's chunk and size limits, libjpeg's
 * max_memory_to_use, both from the limits. */
#include <setjmp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <jpeglib.h>
#include <png.h>

#include "formats.h"
#include "imgdec.h"

/* ------------------------------------------------------------ common */

static void gray_alpha_to_rgba(const uint8_t *s, int nch, size_t n, uint8_t *d)
{
    for (size_t i = 0; i < n; i++, s += nch, d += 4) {
        switch (nch) {
        case 1: d[0] = d[1] = d[2] = s[0]; d[3] = 255; break;
        case 2: d[0] = d[1] = d[2] = s[0]; d[3] = s[1]; break;
        case 3: d[0] = s[0]; d[1] = s[1]; d[2] = s[2]; d[3] = 255; break;
        default: d[0] = s[0]; d[1] = s[1]; d[2] = s[2]; d[3] = s[3]; break;
        }
    }
}

static int check_size(uint32_t w, uint32_t h, uint32_t max_dim, uint64_t max_bytes, elm_error *err)
{
    if (w > max_dim || h > max_dim) {
        elm_errorf(err, ELM_ERR_LIMIT, "image is %ux%u, over the limit of %u pixels per side", w, h, max_dim);
        return 0;
    }
    if ((uint64_t)w * h * 4 > max_bytes) {
        elm_errorf(err, ELM_ERR_LIMIT, "image is %ux%u (%llu bytes decoded), over the texture budget of %llu bytes", w, h,
                   (unsigned long long)((uint64_t)w * h * 4), (unsigned long long)max_bytes);
        return 0;
    }
    return 1;
}

/* ------------------------------------------------------------ PNG */

typedef struct png_src {
    const uint8_t *data;
    size_t size, pos;
    jmp_buf jmp;
    char msg[200];
} png_src;

static void png_on_error(png_structp png, png_const_charp msg)
{
    png_src *s = png_get_error_ptr(png);
    snprintf(s->msg, sizeof s->msg, "%s", msg ? msg : "corrupt data");
    longjmp(s->jmp, 1);
}

static void png_on_warning(png_structp png, png_const_charp msg)
{
    (void)png;
    (void)msg;
}

static void png_on_read(png_structp png, png_bytep out, size_t n)
{
    png_src *s = png_get_io_ptr(png);
    if (n > s->size - s->pos)
        png_error(png, "the data ends inside a chunk");
    memcpy(out, s->data + s->pos, n);
    s->pos += n;
}

static elm_status png_decode(const elm_imgdec_desc *desc, uint32_t *out_w, uint32_t *out_h, uint8_t **out_pixels,
                             float **out_float, elm_error *err)
{
    const void *data = desc->data;
    size_t size = desc->size;
    uint32_t max_dim = desc->max_dim;
    uint64_t max_bytes = desc->max_bytes;
    png_src src;
    memset(&src, 0, sizeof src);
    src.data = data;
    src.size = size;
    png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &src, png_on_error, png_on_warning);
    png_infop info = png ? png_create_info_struct(png) : NULL;
    if (!info) {
        png_destroy_read_struct(&png, NULL, NULL);
        elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "out of memory decoding an image");
        return ELM_ERR_OUT_OF_MEMORY;
    }
    /* volatile: assigned after setjmp, read after longjmp */
    uint8_t *volatile rows_buf = NULL;
    png_bytep *volatile rows = NULL;
    uint8_t *volatile px = NULL;
    volatile elm_status st = ELM_ERR_PARSE;
    if (setjmp(src.jmp)) {
        elm_errorf(err, ELM_ERR_PARSE, "cannot decode the image: %s", src.msg);
        goto out;
    }
    png_set_read_fn(png, &src, png_on_read);
    png_set_user_limits(png, max_dim, max_dim);
    png_set_chunk_malloc_max(png, (png_alloc_size_t)(max_bytes < ((uint64_t)1 << 31) ? max_bytes : (uint64_t)1 << 31) + 65536);
    png_read_info(png, info);
    uint32_t w = png_get_image_width(png, info), h = png_get_image_height(png, info);
    int depth = png_get_bit_depth(png, info), ct = png_get_color_type(png, info);
    if (!check_size(w, h, max_dim, max_bytes, err)) {
        st = ELM_ERR_LIMIT;
        goto out;
    }
    if (ct == PNG_COLOR_TYPE_PALETTE)
        png_set_palette_to_rgb(png);
    if (ct == PNG_COLOR_TYPE_GRAY && depth < 8)
        png_set_expand_gray_1_2_4_to_8(png);
    if (png_get_valid(png, info, PNG_INFO_tRNS))
        png_set_tRNS_to_alpha(png);
    png_set_interlace_handling(png);
    png_read_update_info(png, info);
    int nch = png_get_channels(png, info);
    int bytes_per = png_get_bit_depth(png, info) == 16 ? 2 : 1;
    size_t rowbytes = png_get_rowbytes(png, info);
    if (nch < 1 || nch > 4 || rowbytes != (size_t)w * (size_t)nch * (size_t)bytes_per) {
        elm_errorf(err, ELM_ERR_PARSE, "cannot decode the image: unexpected PNG layout");
        goto out;
    }
    rows_buf = malloc(rowbytes * h);
    rows = malloc(sizeof *rows * h);
    px = malloc((size_t)w * h * 4);
    if (!rows_buf || !rows || !px) {
        elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "out of memory decoding an image");
        st = ELM_ERR_OUT_OF_MEMORY;
        goto out;
    }
    for (uint32_t y = 0; y < h; y++)
        rows[y] = rows_buf + rowbytes * y;
    png_read_image(png, rows);
    png_read_end(png, NULL);
    if (out_float) {
        /* linear RGBA floats: sample / (2^bits - 1), grey to R = G = B */
        float *fp = malloc((size_t)w * h * 4 * sizeof(float));
        if (!fp) {
            elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "out of memory decoding an image");
            st = ELM_ERR_OUT_OF_MEMORY;
            goto out;
        }
        const uint8_t *b = rows_buf;
        for (size_t i = 0; i < (size_t)w * h; i++) {
            float v[4];
            for (int c = 0; c < nch; c++) {
                size_t q = i * (size_t)nch + (size_t)c;
                v[c] = bytes_per == 2 ? (float)((unsigned)b[2 * q] << 8 | b[2 * q + 1]) / 65535.0f : b[q] / 255.0f;
            }
            float *d = fp + 4 * i;
            if (nch <= 2) {
                d[0] = d[1] = d[2] = v[0];
                d[3] = nch == 2 ? v[1] : 1.0f;
            } else {
                d[0] = v[0]; d[1] = v[1]; d[2] = v[2];
                d[3] = nch == 4 ? v[3] : 1.0f;
            }
        }
        *out_w = w;
        *out_h = h;
        *out_float = fp;
        st = ELM_OK;
        goto out;
    }
    if (bytes_per == 2) {
        /* big-endian 16-bit samples to 8 bits, rounded (v * 255 / 65535) */
        size_t n = (size_t)w * h * (size_t)nch;
        uint8_t *b = rows_buf;
        for (size_t i = 0; i < n; i++) {
            unsigned v = (unsigned)b[2 * i] << 8 | b[2 * i + 1];
            b[i] = (uint8_t)((v * 255u + 32767u) / 65535u);
        }
    }
    gray_alpha_to_rgba(rows_buf, nch, (size_t)w * h, px);
    *out_w = w;
    *out_h = h;
    *out_pixels = px;
    px = NULL;
    st = ELM_OK;
out:
    png_destroy_read_struct(&png, &info, NULL);
    free(rows_buf);
    free(rows);
    free(px);
    return st;
}

/* ------------------------------------------------------------ JPEG */

typedef struct jpeg_err {
    struct jpeg_error_mgr pub;
    jmp_buf jmp;
    char msg[JMSG_LENGTH_MAX];
} jpeg_err;

static void jpeg_on_error(j_common_ptr ci)
{
    jpeg_err *e = (jpeg_err *)ci->err;
    e->pub.format_message(ci, e->msg);
    longjmp(e->jmp, 1);
}

static void jpeg_on_message(j_common_ptr ci, int level)
{
    (void)ci;
    (void)level;    /* warnings and trace messages: not printed */
}

static void jpeg_on_output(j_common_ptr ci)
{
    (void)ci;
}

static elm_status jpeg_decode(const elm_imgdec_desc *desc, uint32_t *out_w, uint32_t *out_h, uint8_t **out_pixels,
                              elm_error *err)
{
    const void *data = desc->data;
    size_t size = desc->size;
    uint32_t max_dim = desc->max_dim;
    uint64_t max_bytes = desc->max_bytes;
    struct jpeg_decompress_struct ci;
    jpeg_err je;
    memset(&ci, 0, sizeof ci);
    ci.err = jpeg_std_error(&je.pub);
    je.pub.error_exit = jpeg_on_error;
    je.pub.emit_message = jpeg_on_message;
    je.pub.output_message = jpeg_on_output;
    je.msg[0] = 0;
    uint8_t *volatile buf = NULL;
    uint8_t *volatile px = NULL;
    volatile elm_status st = ELM_ERR_PARSE;
    volatile int created = 0;
    if (setjmp(je.jmp)) {
        elm_errorf(err, ELM_ERR_PARSE, "cannot decode the image: %s", je.msg[0] ? je.msg : "corrupt data");
        goto out;
    }
    jpeg_create_decompress(&ci);
    created = 1;
    /* the whole-image buffers of a progressive JPEG, the line buffers: a
     * few bytes per decoded texel at most; the caller checked the size */
    ci.mem->max_memory_to_use = (long)(max_bytes < ((uint64_t)1 << 40) ? max_bytes * 4 + (64u << 20) : (uint64_t)1 << 42);
    jpeg_mem_src(&ci, data, (unsigned long)size);
    if (jpeg_read_header(&ci, TRUE) != JPEG_HEADER_OK) {
        elm_errorf(err, ELM_ERR_PARSE, "cannot decode the image: no JPEG image");
        goto out;
    }
    if (!check_size(ci.image_width, ci.image_height, max_dim, max_bytes, err)) {
        st = ELM_ERR_LIMIT;
        goto out;
    }
    int cmyk = ci.jpeg_color_space == JCS_CMYK || ci.jpeg_color_space == JCS_YCCK;
    if (cmyk)
        ci.out_color_space = JCS_CMYK;
    else if (ci.num_components == 1)
        ci.out_color_space = JCS_GRAYSCALE;
    else
        ci.out_color_space = JCS_RGB;
    jpeg_start_decompress(&ci);
    uint32_t w = ci.output_width, h = ci.output_height;
    int nch = ci.output_components;
    if ((cmyk && nch != 4) || (!cmyk && nch != 1 && nch != 3)) {
        elm_errorf(err, ELM_ERR_PARSE, "cannot decode the image: unexpected JPEG layout (%d components)", nch);
        goto out;
    }
    size_t row = (size_t)w * (size_t)nch;
    buf = malloc(row * h);
    px = malloc((size_t)w * h * 4);
    if (!buf || !px) {
        elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "out of memory decoding an image");
        st = ELM_ERR_OUT_OF_MEMORY;
        goto out;
    }
    while (ci.output_scanline < h) {
        JSAMPROW r = buf + row * ci.output_scanline;
        jpeg_read_scanlines(&ci, &r, 1);
    }
    jpeg_finish_decompress(&ci);
    if (cmyk) {
        /* as OpenImageIO: the inverted CMYK of Adobe files, R = C * K, in float */
        size_t n = (size_t)w * h;
        uint8_t *s = buf, *d = buf;
        for (size_t i = 0; i < n; i++, s += 4, d += 3) {
            float k = (float)s[3] * (1.0f / 255.0f);
            for (int c = 0; c < 3; c++) {
                float v = (float)s[c] * (1.0f / 255.0f) * k * 255.0f + 0.5f;
                d[c] = (uint8_t)(v < 0.0f ? 0.0f : v > 255.0f ? 255.0f : v);
            }
        }
        nch = 3;
    }
    gray_alpha_to_rgba(buf, nch, (size_t)w * h, px);
    *out_w = w;
    *out_h = h;
    *out_pixels = px;
    px = NULL;
    st = ELM_OK;
out:
    if (created)
        jpeg_destroy_decompress(&ci);
    free(buf);
    free(px);
    return st;
}

/* ------------------------------------------------------------ entry */

/* d with its zero bounds resolved. */
static elm_imgdec_desc resolve(const elm_imgdec_desc *d)
{
    elm_imgdec_desc r = *d;
    elm_limits l = { 0 };
    elm_limits_resolve(&l);
    if (!r.max_dim)
        r.max_dim = l.max_texture_dim;
    if (!r.max_bytes)
        r.max_bytes = l.max_texture_bytes;
    return r;
}

elm_status elm_imgdec_decode(const elm_imgdec_desc *d, uint32_t *out_w, uint32_t *out_h, uint8_t **out_pixels,
                             elm_error *err)
{
    elm_error_clear(err);
    *out_w = *out_h = 0;
    *out_pixels = NULL;
    const elm_imgdec_desc r = resolve(d);
    const uint8_t *b = r.data;
    static const uint8_t png_sig[8] = { 0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n' };
    if (r.size >= 8 && memcmp(b, png_sig, 8) == 0)
        return png_decode(&r, out_w, out_h, out_pixels, NULL, err);
    if (r.size >= 3 && b[0] == 0xff && b[1] == 0xd8 && b[2] == 0xff)
        return jpeg_decode(&r, out_w, out_h, out_pixels, err);
    elm_errorf(err, ELM_ERR_UNSUPPORTED, "not a PNG or JPEG image");
    return ELM_ERR_UNSUPPORTED;
}

elm_status elm_imgdec_png_float(const elm_imgdec_desc *d, uint32_t *out_w, uint32_t *out_h, float **out_rgba,
                                elm_error *err)
{
    uint8_t *unused = NULL;
    const elm_imgdec_desc r = resolve(d);
    return png_decode(&r, out_w, out_h, &unused, out_rgba, err);
}
