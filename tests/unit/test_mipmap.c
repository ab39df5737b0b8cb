/* test_mipmap.c - the mip levels elm builds on the CPU (core/gpu.c,
 * instead of glGenerateMipmap, whose blit shader costs llvmpipe a compile)
 * against GL's own, made in the same context, for sRGB colour and linear
 * textures of even and odd sizes: every value within one 8-bit step of
 * GL's, and for even sizes the nearest code to the exact 2x2 box average
 * (in linear light for sRGB). */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "../../core/elm.h"
#include "../../core/gpu.h"
#include "check.h"

static uint32_t rng = 12345;
static uint8_t next8(void)
{
    rng = rng * 1664525u + 1013904223u;
    return (uint8_t)(rng >> 24);
}

/* w x h RGBA8: a smooth gradient with noise and hard edges, so averages
 * land everywhere between codes */
static uint8_t *pattern(int w, int h)
{
    uint8_t *p = malloc((size_t)w * (size_t)h * 4);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            uint8_t *o = p + ((size_t)y * (size_t)w + (size_t)x) * 4;
            o[0] = (uint8_t)((x * 255) / (w > 1 ? w - 1 : 1));
            o[1] = next8();
            o[2] = ((x / 3 + y / 2) & 1) ? 250 : 3;
            o[3] = (uint8_t)((y * 255) / (h > 1 ? h - 1 : 1) ^ (next8() & 7));
        }
    return p;
}

static double srgb_dec(double c)
{
    return c <= 0.04045 ? c / 12.92 : pow((c + 0.055) / 1.055, 2.4);
}
static double srgb_enc(double v)
{
    return v <= 0.0031308 ? v * 12.92 : 1.055 * pow(v, 1 / 2.4) - 0.055;
}

/* the 2x2 box of an even-sized level in double precision, rounded once */
static int box_exact(const uint8_t *src, int sw, const uint8_t *got, int dw, int dh, int srgb)
{
    int bad = 0;
    for (int y = 0; y < dh; y++)
        for (int x = 0; x < dw; x++)
            for (int k = 0; k < 4; k++) {
                const uint8_t *a = src + ((size_t)(2 * y) * (size_t)sw + (size_t)(2 * x)) * 4 + k;
                const uint8_t q[4] = { a[0], a[4], a[(size_t)sw * 4], a[(size_t)sw * 4 + 4] };
                double v = 0;
                for (int i = 0; i < 4; i++)
                    v += (srgb && k < 3 ? srgb_dec(q[i] / 255.0) : q[i] / 255.0) / 4;
                double e = (srgb && k < 3 ? srgb_enc(v) : v) * 255.0;
                double d = fabs(got[((size_t)y * (size_t)dw + (size_t)x) * 4 + k] - e);
                bad += d > 0.5 + 1e-3;  /* the nearest code (ties either way) */
            }
    return bad;
}

/* GL's chain level by level: elm's level n from GL's level n-1 against
 * GL's level n (within one step: llvmpipe filters with 8-bit weights and
 * rounds between its two lerps); and, for even sizes, elm's level against
 * the exact box of its source (the nearest code) */
static void compare(int w, int h, int srgb)
{
    const char *kind = srgb ? "sRGB" : "linear";
    uint8_t *src = pattern(w, h);
    GLuint tex;
    elm_gl.GenTextures(1, &tex);
    elm_gl.BindTexture(GL_TEXTURE_2D, tex);
    elm_gl.PixelStorei(GL_UNPACK_ALIGNMENT, 1);
    elm_gl.PixelStorei(GL_PACK_ALIGNMENT, 1);
    elm_gl.TexImage2D(GL_TEXTURE_2D, 0, srgb ? GL_SRGB8_ALPHA8 : GL_RGBA8, w, h, 0, GL_RGBA, GL_UNSIGNED_BYTE, src);
    elm_gl.GenerateMipmap(GL_TEXTURE_2D);
    /* level 0 reads back as uploaded (GetTexImage does not convert sRGB) */
    uint8_t *gl = malloc((size_t)w * (size_t)h * 4);
    elm_gl.GetTexImage(GL_TEXTURE_2D, 0, GL_RGBA, GL_UNSIGNED_BYTE, gl);
    CHECK_MSG(memcmp(gl, src, (size_t)w * (size_t)h * 4) == 0, "%dx%d level 0 read back differs", w, h);
    size_t values = 0, differ = 0;
    int worst = 0, level = 0, inexact = 0;
    while (w > 1 || h > 1) {
        int dw = w > 1 ? w / 2 : 1, dh = h > 1 ? h / 2 : 1;
        uint8_t *cpu = malloc((size_t)dw * (size_t)dh * 4);
        elm_gpu_mip_down(src, w, h, cpu, dw, dh, srgb);
        if (w % 2 == 0 && h % 2 == 0)
            inexact += box_exact(src, w, cpu, dw, dh, srgb);
        elm_gl.GetTexImage(GL_TEXTURE_2D, ++level, GL_RGBA, GL_UNSIGNED_BYTE, gl);
        for (size_t i = 0; i < (size_t)dw * (size_t)dh * 4; i++) {
            int d = abs((int)cpu[i] - (int)gl[i]);
            differ += d != 0;
            worst = d > worst ? d : worst;
        }
        values += (size_t)dw * (size_t)dh * 4;
        memcpy(src, gl, (size_t)dw * (size_t)dh * 4);  /* the next level from GL's own */
        free(cpu);
        w = dw;
        h = dh;
    }
    CHECK_MSG(worst <= 1, "%s: a value %d steps off GL's", kind, worst);
    CHECK_MSG(inexact == 0, "%s: %d values are not the nearest code to the exact box", kind, inexact);
    CHECK(level > 0);
    printf("test_mipmap: %s: %d levels, %zu of %zu values one step off GL's\n", kind, level, differ, values);
    CHECK(elm_gl.GetError() == GL_NO_ERROR);
    elm_gl.DeleteTextures(1, &tex);
    free(gl);
    free(src);
}

int main(void)
{
    elm_context *ctx = NULL;
    if (elm_context_create(&(elm_context_desc){ 0 }, &ctx) != ELM_OK) {
        fprintf(stderr, "test_mipmap: no GL context\n");
        return 1;
    }
    int sizes[][2] = { { 256, 256 }, { 64, 16 }, { 37, 20 }, { 1, 9 }, { 101, 3 } };
    for (size_t i = 0; i < sizeof sizes / sizeof sizes[0]; i++)
        for (int srgb = 0; srgb < 2; srgb++)
            compare(sizes[i][0], sizes[i][1], srgb);
    elm_context_destroy(ctx);
    return check_summary("test_mipmap");
}
