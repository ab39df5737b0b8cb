/* imgdec.h - PNG/JPEG bytes to RGBA8 (top row first) with libpng and
 * libjpeg directly (imgdec.c); the caller (image.c) checks the structure
 * and the limits first. *out_pixels is malloc'ed. */
#ifndef ELM_IMGDEC_H
#define ELM_IMGDEC_H

#include <stddef.h>
#include <stdint.h>

#include "../core/elm.h"

/* The encoded image and what decoding it may take. */
typedef struct elm_imgdec_desc {
    const void *data;
    size_t size;
    uint32_t max_dim;       /* pixels per side; 0 = elm_limits' max_texture_dim default */
    uint64_t max_bytes;     /* of the decoded image; 0 = elm_limits' max_texture_bytes default */
} elm_imgdec_desc;

elm_status elm_imgdec_decode(const elm_imgdec_desc *d, uint32_t *out_w, uint32_t *out_h, uint8_t **out_pixels,
                             elm_error *err);

/* A PNG as linear RGBA floats (sample / (2^bits - 1)), for elm_image_decode_float. */
elm_status elm_imgdec_png_float(const elm_imgdec_desc *d, uint32_t *out_w, uint32_t *out_h, float **out_rgba,
                                elm_error *err);

#endif
