/* test_imgdec.c - the libpng/libjpeg texture decoder (formats/imgdec.c,
 * through elm_image_decode) against an independent decoder, OpenImageIO
 * (elm-oiio.so's decode, which elm used before): the same RGBA8 bytes for
 * every PNG colour type and bit depth (1..16, palette, tRNS, Adam7) and
 * JPEG kind (grey, 4:2:0, 4:4:4, progressive, Adobe CMYK) written here
 * with libpng/libjpeg, for the fuzz corpus images and for every PNG/JPEG
 * of the third-party scenes. Plus the refusals: size limits, damaged data,
 * nothing printed. */
#include <ftw.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <jpeglib.h>
#include <png.h>

#include "../../formats/formats.h"
#include "../../formats/imgdec.h"
#include "../../formats/oiio.h"
#include "check.h"

static const elm_oiio_api *oiio;
static int compared;

typedef struct membuf { uint8_t *p; size_t n, cap; } membuf;

static void mb_write(png_structp png, png_bytep d, size_t n)
{
    membuf *m = png_get_io_ptr(png);
    if (m->n + n > m->cap) {
        m->cap = (m->n + n) * 2;
        m->p = realloc(m->p, m->cap);
    }
    memcpy(m->p + m->n, d, n);
    m->n += n;
}
static void mb_flush(png_structp png) { (void)png; }

static void compare(const char *what, const void *data, size_t size)
{
    elm_image img;
    elm_error err = { 0 };
    elm_status st = elm_image_decode(data, size, NULL, &img, &err);
    uint32_t w = 0, h = 0;
    uint8_t *px = NULL;
    elm_error oerr = { 0 };
    int ost = oiio->decode(&(elm_oiio_decode_desc){ .data = data, .size = size, .max_dim = 16384,
                                                    .max_bytes = (uint64_t)1 << 32 },
                           &w, &h, &px, &oerr);
    CHECK_MSG(st == ELM_OK && ost == ELM_OK, "%s: elm %d (%s), OpenImageIO %d (%s)", what, st, err.message, ost, oerr.message);
    if (st == ELM_OK && ost == ELM_OK) {
        int same = img.width == w && img.height == h && memcmp(img.pixels, px, (size_t)w * h * 4) == 0;
        size_t diff = 0;
        if (!same && img.width == w && img.height == h)
            while (diff < (size_t)w * h * 4 && img.pixels[diff] == px[diff])
                diff++;
        CHECK_MSG(same, "%s: %ux%u vs OpenImageIO %ux%u, first differing byte %zu (%d vs %d)", what, img.width,
                  img.height, w, h, diff, same || img.width != w ? -1 : img.pixels[diff], same || img.width != w ? -1 : px[diff]);
        compared++;
    }
    if (st == ELM_OK)
        free(img.pixels);
    free(px);
}

/* A PNG of w x h with colour type ct and depth bits whose samples run
 * through every value (16-bit: all 65536), optional tRNS, Adam7. */
static void png_case(int ct, int depth, int trns, int interlace)
{
    int ch = ct == PNG_COLOR_TYPE_GRAY ? 1 : ct == PNG_COLOR_TYPE_GRAY_ALPHA ? 2 : ct == PNG_COLOR_TYPE_RGB ? 3
           : ct == PNG_COLOR_TYPE_RGBA ? 4 : 1;
    uint32_t w = 256, h = depth == 16 ? 256 / (uint32_t)ch + 1 : 37;
    membuf m = { NULL, 0, 0 };
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, NULL, NULL, NULL);
    png_infop info = png_create_info_struct(png);
    if (setjmp(png_jmpbuf(png))) {
        CHECK_MSG(0, "libpng could not write the test image %d/%d", ct, depth);
        return;
    }
    png_set_write_fn(png, &m, mb_write, mb_flush);
    png_set_IHDR(png, info, w, h, depth, ct, interlace ? PNG_INTERLACE_ADAM7 : PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    if (ct == PNG_COLOR_TYPE_PALETTE) {
        png_color pal[256];
        png_byte ta[256];
        for (int i = 0; i < 256; i++) {
            pal[i].red = (png_byte)(i * 7);
            pal[i].green = (png_byte)(255 - i);
            pal[i].blue = (png_byte)(i * 13 + 5);
            ta[i] = (png_byte)(i * 3);
        }
        png_set_PLTE(png, info, pal, 1 << depth);
        if (trns)
            png_set_tRNS(png, info, ta, (1 << depth) > 200 ? 200 : 1 << depth, NULL);
    } else if (trns) {
        png_color_16 t = { 0, 3, 1, 2, 1 };
        png_set_tRNS(png, info, NULL, 0, &t);
    }
    png_write_info(png, info);
    size_t rowbytes = png_get_rowbytes(png, info);
    png_bytep row = malloc(rowbytes);
    png_set_interlace_handling(png);
    png_bytep *rows = malloc(sizeof *rows * h);
    for (uint32_t y = 0; y < h; y++) {
        rows[y] = malloc(rowbytes);
        for (size_t i = 0; i < rowbytes; i++)
            rows[y][i] = (png_byte)((y * rowbytes + i) * (depth == 16 ? 1 : 151) + (depth == 16 ? 0 : y));
        if (depth == 16)   /* big-endian samples y*... : every 16-bit value once */
            for (size_t i = 0; i + 1 < rowbytes; i += 2) {
                unsigned v = (unsigned)((y * rowbytes + i) / 2) & 0xffff;
                rows[y][i] = (png_byte)(v >> 8);
                rows[y][i + 1] = (png_byte)v;
            }
    }
    png_write_image(png, rows);
    png_write_end(png, NULL);
    png_destroy_write_struct(&png, &info);
    for (uint32_t y = 0; y < h; y++)
        free(rows[y]);
    free(rows);
    free(row);
    char what[96];
    snprintf(what, sizeof what, "PNG type %d depth %d%s%s", ct, depth, trns ? " tRNS" : "", interlace ? " Adam7" : "");
    compare(what, m.p, m.n);
    free(m.p);
}

static void jpeg_case(int comps, J_COLOR_SPACE cs, int h_samp, int progressive)
{
    struct jpeg_compress_struct c;
    struct jpeg_error_mgr e;
    c.err = jpeg_std_error(&e);
    jpeg_create_compress(&c);
    unsigned char *out = NULL;
    unsigned long n = 0;
    jpeg_mem_dest(&c, &out, &n);
    c.image_width = 83;
    c.image_height = 61;
    c.input_components = comps;
    c.in_color_space = cs;
    jpeg_set_defaults(&c);
    if (cs == JCS_CMYK)
        jpeg_set_colorspace(&c, JCS_YCCK);
    jpeg_set_quality(&c, 80, TRUE);
    c.comp_info[0].h_samp_factor = h_samp;
    c.comp_info[0].v_samp_factor = h_samp;
    if (progressive)
        jpeg_simple_progression(&c);
    jpeg_start_compress(&c, TRUE);
    unsigned char *row = malloc((size_t)c.image_width * comps);
    while (c.next_scanline < c.image_height) {
        for (unsigned x = 0; x < c.image_width * (unsigned)comps; x++)
            row[x] = (unsigned char)(x * 5 + c.next_scanline * 3 + (x % (unsigned)comps) * 70);
        JSAMPROW r = row;
        jpeg_write_scanlines(&c, &r, 1);
    }
    jpeg_finish_compress(&c);
    jpeg_destroy_compress(&c);
    free(row);
    char what[96];
    snprintf(what, sizeof what, "JPEG %d components, sampling %d%s", comps, h_samp, progressive ? ", progressive" : "");
    compare(what, out, n);
    free(out);
}

static int visit(const char *path, const struct stat *sb, int type, struct FTW *ftw)
{
    (void)ftw;
    if (type != FTW_F)
        return 0;
    const char *dot = strrchr(path, '.');
    if (!dot || (strcasecmp(dot, ".png") && strcasecmp(dot, ".jpg") && strcasecmp(dot, ".jpeg")))
        return 0;
    if (sb->st_size > (64 << 20))
        return 0;
    FILE *f = fopen(path, "rb");
    if (!f)
        return 0;
    uint8_t *b = malloc((size_t)sb->st_size + 1);
    size_t n = fread(b, 1, (size_t)sb->st_size, f);
    fclose(f);
    elm_image img;
    elm_error err = { 0 };
    /* compare only what elm accepts (some scene files are other formats
     * with a .png name, or 16-bit ELM maps) */
    if (elm_image_decode(b, n, NULL, &img, &err) == ELM_OK) {
        free(img.pixels);
        compare(path, b, n);
    }
    free(b);
    return 0;
}

int main(void)
{
    elm_error err = { 0 };
    oiio = elm_oiio(&err);
    CHECK_MSG(oiio != NULL, "elm-oiio.so: %s", err.message);
    if (!oiio)
        return check_summary("test_imgdec");
    static const int depths_gray[] = { 1, 2, 4, 8, 16 };
    for (int i = 0; i < 5; i++)
        for (int t = 0; t < 2; t++)
            png_case(PNG_COLOR_TYPE_GRAY, depths_gray[i], t, i == 2);
    for (int d = 8; d <= 16; d += 8) {
        png_case(PNG_COLOR_TYPE_GRAY_ALPHA, d, 0, 0);
        png_case(PNG_COLOR_TYPE_RGB, d, 0, 0);
        png_case(PNG_COLOR_TYPE_RGB, d, 1, 1);
        png_case(PNG_COLOR_TYPE_RGBA, d, 0, d == 8);
    }
    for (int d = 1; d <= 8; d *= 2)
        for (int t = 0; t < 2; t++)
            png_case(PNG_COLOR_TYPE_PALETTE, d, t, d == 4);
    jpeg_case(1, JCS_GRAYSCALE, 1, 0);
    jpeg_case(3, JCS_RGB, 2, 0);
    jpeg_case(3, JCS_RGB, 1, 0);
    jpeg_case(3, JCS_RGB, 2, 1);
    jpeg_case(4, JCS_CMYK, 1, 0);
    nftw("tests/fuzz/corpus/image", visit, 16, FTW_PHYS);
    const char *scenes = check_scenes_dir();
    if (scenes)
        nftw(scenes, visit, 16, FTW_PHYS);
    printf("test_imgdec: %d images compared with OpenImageIO\n", compared);
    CHECK(compared > 40);

    /* refusals straight from the decoder (elm_image_decode refuses most of
     * these before it runs): short data, damaged pixel data, the limits */
    uint32_t w = 1, h = 1;
    uint8_t *px = NULL;
    static const uint8_t junk[] = { 0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n', 0, 0, 0, 13, 'I', 'H', 'D', 'R' };
    elm_status st = elm_imgdec_decode(&(elm_imgdec_desc){ .data = junk, .size = sizeof junk,
                                                         .max_dim = 16, .max_bytes = 1 << 20 },
                                      &w, &h, &px, &err);
    CHECK_MSG(st == ELM_ERR_PARSE && px == NULL && w == 0 && strstr(err.message, "cannot decode"), "junk PNG: %d %s", st, err.message);
    st = elm_imgdec_decode(&(elm_imgdec_desc){ .data = "GIF89a", .size = 6, .max_dim = 16, .max_bytes = 1 << 20 },
                           &w, &h, &px, &err);
    CHECK(st == ELM_ERR_UNSUPPORTED && px == NULL);
    {
        membuf m = { NULL, 0, 0 };
        png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, NULL, NULL, NULL);
        png_infop info = png_create_info_struct(png);
        png_set_write_fn(png, &m, mb_write, mb_flush);
        png_set_IHDR(png, info, 64, 64, 8, PNG_COLOR_TYPE_RGB, 0, 0, 0);
        png_write_info(png, info);
        uint8_t row[64 * 3] = { 0 };
        for (int y = 0; y < 64; y++)
            png_write_row(png, row);
        png_write_end(png, NULL);
        png_destroy_write_struct(&png, &info);
        st = elm_imgdec_decode(&(elm_imgdec_desc){ .data = m.p, .size = m.n, .max_dim = 63, .max_bytes = 1 << 20 },
                               &w, &h, &px, &err);
        CHECK_MSG(st != ELM_OK && px == NULL, "max_dim 63: %d %s", st, err.message);
        st = elm_imgdec_decode(&(elm_imgdec_desc){ .data = m.p, .size = m.n,
                                                  .max_dim = 64, .max_bytes = 64 * 64 * 4 - 1 },
                               &w, &h, &px, &err);
        CHECK_MSG(st == ELM_ERR_LIMIT && px == NULL && strstr(err.message, "budget"), "max_bytes: %d %s", st, err.message);
        /* damaged compressed data (the CRC no longer matters to the decoder) */
        for (size_t i = 45; i < m.n - 20; i++)
            m.p[i] ^= 0x5a;
        st = elm_imgdec_decode(&(elm_imgdec_desc){ .data = m.p, .size = m.n, .max_dim = 64, .max_bytes = 1 << 20 },
                               &w, &h, &px, &err);
        CHECK_MSG(st == ELM_ERR_PARSE && px == NULL, "damaged PNG: %d %s", st, err.message);
        st = elm_imgdec_decode(&(elm_imgdec_desc){ .data = m.p, .size = 60, .max_dim = 64, .max_bytes = 1 << 20 },
                               &w, &h, &px, &err);
        CHECK_MSG(st == ELM_ERR_PARSE && px == NULL, "short PNG: %d %s", st, err.message);
        free(m.p);
    }
    {
        static const uint8_t soi_only[] = { 0xff, 0xd8, 0xff, 0xd9 };
        st = elm_imgdec_decode(&(elm_imgdec_desc){ .data = soi_only, .size = sizeof soi_only,
                                                  .max_dim = 64, .max_bytes = 1 << 20 },
                               &w, &h, &px, &err);
        CHECK_MSG(st == ELM_ERR_PARSE && px == NULL, "empty JPEG: %d %s", st, err.message);
    }
    return check_summary("test_imgdec");
}
