/*
 * frame.c - camera images (elm-apply's output) and 8-bit gray masks.
 *
 * EXR: through exr.c's writer, the one ELM maps use: one scanline part,
 *   R G B A FLOAT (linear radiance, A = coverage), ZIP, with the camera as
 *   the standard attributes worldToCamera and worldToNDC (m44f, elm's
 *   column-major arrays in order: a reader using Imath's row-vector
 *   convention sees the same transform, see meta.c) and chromaticities,
 *   plus elm:camera, elm:units, elm:software. The bytes never depend on
 *   the thread count.
 * PNG: through png.c's writer, the one ELM maps use (no OpenImageIO
 *   needed): RGB 8 or 16 bit, sRGB, v = round(oetf(clamp(c * 2^EV, 0, 1))
 *   * max) (NaN -> 0), opaque; masks as 8-bit grayscale.
 * Neither writer stores a time stamp.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <openexr.h>

#include "meta.h"


/* ------------------------------------------------------------ EXR */

static elm_status frame_exr(int fd, const elm_frame_desc *d, elm_error *err)
{
    elm_meta meta;
    memset(&meta, 0, sizeof meta);
    elm_meta_entry *e = meta.e;
    if (d->world_to_camera) {
        e->key = "worldToCamera";
        e->type = ELM_META_M44F;
        memcpy(e->m, d->world_to_camera, sizeof e->m);
        e++;
    }
    if (d->world_to_ndc) {
        e->key = "worldToNDC";
        e->type = ELM_META_M44F;
        memcpy(e->m, d->world_to_ndc, sizeof e->m);
        e++;
    }
    static const double rec709[8] = { 0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290 };
    e->key = "chromaticities";
    e->type = ELM_META_CHROMATICITIES;
    memcpy(e->m, rec709, sizeof rec709);
    e++;
    if (d->camera_name) {
        e->key = "elm:camera";
        e->type = ELM_META_STRING;
        e->s = d->camera_name;
        e++;
    }
    e->key = "elm:units";
    e->type = ELM_META_STRING;
    e->s = "radiance, cd/m^2 per glTF photometric units; A = coverage";
    e++;
    if (d->software) {
        e->key = "elm:software";
        e->type = ELM_META_STRING;
        e->s = d->software;
        e++;
    }
    meta.count = (size_t)(e - meta.e);
    elm_exr_image img = {
        .width = d->width,
        .height = d->height,
        .pixels = d->pixels,
        .compression = d->compression ? d->compression - 1 : EXR_COMPRESSION_ZIP,
        .zip_level = d->zip_level,
        .threads = d->threads,
        .meta = &meta,
    };
    return elm_exr_write_image(fd, &img, err);
}

/* ------------------------------------------------------------ PNG */

typedef struct frame_rows {
    const elm_frame_desc *d;
    double scale;
    int bits;
} frame_rows;

static void frame_row(void *user, uint32_t y, uint8_t *buf)
{
    const frame_rows *fr = user;
    const float *src = fr->d->pixels + (size_t)y * fr->d->width * 4;
    const uint32_t maxv = fr->bits == 16 ? 65535u : 255u;
    for (uint32_t x = 0; x < fr->d->width; x++)
        for (int c = 0; c < 3; c++)
            elm_png_put_sample(buf, (size_t)x * 3 + (size_t)c, fr->bits,
                               elm_srgb_quantise((double)src[4 * x + (uint32_t)c] * fr->scale, maxv));
}

static void fmt_matrix(const double *m, char *buf, size_t size)
{
    size_t used = 0;
    buf[0] = '\0';
    for (int k = 0; k < 16 && used < size; k++) {
        int n = snprintf(buf + used, size - used, k ? " %.17g" : "%.17g", m[k]);
        if (n < 0)
            break;
        used += (size_t)n;
    }
}

static elm_status frame_png(int fd, const elm_frame_desc *d, int bits, elm_error *err)
{
    frame_rows fr = { d, pow(2.0, d->exposure), bits };
    if (!isfinite(fr.scale)) {
        elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "PNG: exposure %g is out of range", d->exposure);
        return ELM_ERR_INVALID_ARGUMENT;
    }
    char wtc[512], wtn[512], ev[64];
    const char *keys[6], *values[6];
    size_t n = 0;
    if (d->software) { keys[n] = "Software"; values[n++] = d->software; }
    if (d->camera_name) { keys[n] = "elm:camera"; values[n++] = d->camera_name; }
    if (d->world_to_camera) {
        fmt_matrix(d->world_to_camera, wtc, sizeof wtc);
        keys[n] = "elm:worldToCamera"; values[n++] = wtc;
    }
    if (d->world_to_ndc) {
        fmt_matrix(d->world_to_ndc, wtn, sizeof wtn);
        keys[n] = "elm:worldToNDC"; values[n++] = wtn;
    }
    snprintf(ev, sizeof ev, "%.17g", d->exposure);
    keys[n] = "elm:exposure"; values[n++] = ev;
    elm_png_image img = { d->width, d->height, bits, 3, 1, frame_row, &fr, keys, values, n };
    return elm_png_write_image(fd, &img, err);
}

elm_status elm_frame_write_fd(int fd, const elm_frame_desc *desc, elm_error *err)
{
    elm_error_clear(err);
    if (fd < 0 || !desc || !desc->pixels || !desc->width || !desc->height ||
        desc->width > 0x7fffffffu / 16 || desc->height > 0x7fffffffu) {
        elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "elm_frame_write_fd: invalid arguments");
        return ELM_ERR_INVALID_ARGUMENT;
    }
    switch (desc->format) {
    case ELM_FRAME_DEFAULT:
    case ELM_FRAME_EXR:
        return frame_exr(fd, desc, err);
    case ELM_FRAME_PNG8:
        return frame_png(fd, desc, 8, err);
    case ELM_FRAME_PNG16:
        return frame_png(fd, desc, 16, err);
    default:
        elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "unknown image format %d", (int)desc->format);
        return ELM_ERR_INVALID_ARGUMENT;
    }
}

typedef struct gray_rows {
    const uint8_t *px;
    uint32_t w;
} gray_rows;

static void gray_row(void *user, uint32_t y, uint8_t *buf)
{
    const gray_rows *g = user;
    memcpy(buf, g->px + (size_t)y * g->w, g->w);
}

elm_status elm_gray_png_write_fd(int fd, const elm_gray_png_desc *desc, elm_error *err)
{
    elm_error_clear(err);
    if (fd < 0 || !desc || !desc->pixels || !desc->width || !desc->height || desc->width > 0x7fffffffu ||
        desc->height > 0x7fffffffu || (desc->text_count && (!desc->keys || !desc->values))) {
        elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "elm_gray_png_write_fd: invalid arguments");
        return ELM_ERR_INVALID_ARGUMENT;
    }
    gray_rows g = { desc->pixels, desc->width };
    elm_png_image img = { desc->width, desc->height, 8, 1, 0, gray_row, &g, desc->keys, desc->values,
                          desc->text_count };
    return elm_png_write_image(fd, &img, err);
}
