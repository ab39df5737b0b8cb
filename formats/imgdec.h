/* imgdec.h - PNG/JPEG bytes to RGBA8 (top row first) with libpng and
 * libjpeg directly (imgdec.c); the caller (image.c) checks the structure
 * and the limits first. *out_pixels is malloc'ed. */
#ifndef ELM_IMGDEC_H
#define ELM_IMGDEC_H

#include <stddef.h>
#include <stdint.h>

#include "../core/elm.h"

elm_status elm_imgdec_decode(const void *data, size_t size, uint32_t max_dim, uint64_t max_bytes, uint32_t *out_w,
                             uint32_t *out_h, uint8_t **out_pixels, elm_error *err);

/* A PNG as linear RGBA floats (sample / (2^bits - 1)), for elm_image_decode_float. */
elm_status elm_imgdec_png_float(const void *data, size_t size, uint32_t max_dim, uint64_t max_bytes, uint32_t *out_w,
                                uint32_t *out_h, float **out_rgba, elm_error *err);

#endif
