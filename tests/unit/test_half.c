/* test_half.c - formats/half.c: the EXR writer's float -> half conversion.
 * The F16C path (elm_floats_to_half) must give the scalar function's bits
 * for every float (the maps stay byte-identical to the scalar writer's),
 * and the scalar function must agree with the compiler's own _Float16
 * conversion (IEEE round to nearest even) wherever elm does not saturate,
 * and with values worked out by hand. The reader's half -> float, both
 * paths, on every half. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "../../formats/half.h"

static float from_bits(uint32_t x)
{
    float f;
    memcpy(&f, &x, 4);
    return f;
}

static void test_known(void)
{
    static const struct { uint32_t f; uint16_t h; } cases[] = {
        { 0x00000000u, 0x0000 },    /* +0 */
        { 0x80000000u, 0x8000 },    /* -0 */
        { 0x3f800000u, 0x3c00 },    /* 1 */
        { 0xc0000000u, 0xc000 },    /* -2 */
        { 0x3eaaaaabu, 0x3555 },    /* 1/3: 0x3555 (0.33325) */
        { 0x477fe000u, 0x7bff },    /* 65504, the largest half */
        { 0x477ff000u, 0x7bff },    /* 65520 would round to Inf: saturated */
        { 0x7f7fffffu, 0x7bff },    /* FLT_MAX: saturated */
        { 0xff7fffffu, 0xfbff },    /* -FLT_MAX */
        { 0x7f800000u, 0x7c00 },    /* +Inf */
        { 0xff800000u, 0xfc00 },    /* -Inf */
        { 0x7fc00000u, 0x7e00 },    /* quiet NaN */
        { 0x7f800001u, 0x7e00 },    /* signalling NaN, low payload: quiet */
        { 0x7fa00000u, 0x7f00 },    /* NaN payload's top bits kept */
        { 0x38800000u, 0x0400 },    /* 2^-14, the smallest normal half */
        { 0x33800000u, 0x0001 },    /* 2^-24, the smallest subnormal */
        { 0x33000000u, 0x0000 },    /* 2^-25: tie, to even (0) */
        { 0x33c00000u, 0x0002 },    /* 1.5 * 2^-24: tie, to even (2) */
        { 0x3f801000u, 0x3c00 },    /* 1 + 2^-11: tie, to even */
        { 0x3f803000u, 0x3c02 },    /* 1 + 3 * 2^-11: tie, to even */
        { 0x3f801001u, 0x3c01 },    /* just above the tie */
    };
    size_t n = sizeof cases / sizeof cases[0];
    float src[32];
    uint16_t dst[32];
    for (size_t i = 0; i < n; i++) {
        src[i] = from_bits(cases[i].f);
        uint16_t h = elm_float_to_half(src[i]);
        CHECK_MSG(h == cases[i].h, "scalar: %08x -> %04x, expected %04x", cases[i].f, h, cases[i].h);
    }
    /* the same through the vector path: the first 16 (two blocks of
     * eight, one with saturated values), the rest as the scalar tail */
    elm_floats_to_half(src, dst, n);
    for (size_t i = 0; i < n; i++)
        CHECK_MSG(dst[i] == cases[i].h, "vector: %08x -> %04x, expected %04x", cases[i].f, dst[i], cases[i].h);
}

/* 256 blocks of 65536 bit patterns STEP apart (odd, so the walk wraps
 * through every exponent and low mantissa bit; 1/256 of all floats),
 * through both paths and _Float16 */
static void test_sweep(void)
{
    enum { N = 1 << 16 };
    static float src[N];
    static uint16_t dst[N];
    const uint32_t step = 255u;
    uint64_t mism = 0, ref_mism = 0, checked = 0;
    uint32_t x = 0;
    for (int block = 0; block < 256; block++) {
        for (int k = 0; k < N; k++, x += step)
            memcpy(&src[k], &x, 4);
        elm_floats_to_half(src, dst, N);
        for (int k = 0; k < N; k++) {
            uint16_t s = elm_float_to_half(src[k]);
            mism += s != dst[k];
#ifdef __FLT16_MAX__
            uint32_t b;
            memcpy(&b, &src[k], 4);
            uint32_t ax = b & 0x7fffffffu;
            if (ax < 0x477ff000u) {     /* below 65520: no saturation (and no NaN) */
                _Float16 r = (_Float16)src[k];
                uint16_t rb;
                memcpy(&rb, &r, 2);
                ref_mism += rb != s;
            }
#endif
            checked++;
        }
    }
    CHECK_MSG(mism == 0, "F16C path and scalar differ on %llu of %llu floats", (unsigned long long)mism,
              (unsigned long long)checked);
    CHECK_MSG(ref_mism == 0, "scalar and _Float16 differ on %llu of %llu floats", (unsigned long long)ref_mism,
              (unsigned long long)checked);
    printf("test_half: %llu floats compared, F16C path %s\n", (unsigned long long)checked,
           elm_half_simd() ? "used" : "not available (scalar only)");
}

/* every half through both half -> float paths: exact (_Float16's value),
 * NaN payloads kept as OpenEXR keeps them */
static void test_back(void)
{
    static uint16_t h[65536];
    static float f[65536];
    for (uint32_t i = 0; i < 65536; i++)
        h[i] = (uint16_t)i;
    elm_halfs_to_float(h, f, 65536);
    uint32_t mism = 0, wrong = 0;
    for (uint32_t i = 0; i < 65536; i++) {
        float s = elm_half_to_float(h[i]);
        uint32_t a, b;
        memcpy(&a, &s, 4);
        memcpy(&b, &f[i], 4);
        mism += a != b;
        uint32_t expect;
        if ((i & 0x7c00u) == 0x7c00u) {
            expect = ((i & 0x8000u) << 16) | 0x7f800000u | ((i & 0x3ffu) << 13);
        } else {
#ifdef __FLT16_MAX__
            _Float16 x;
            memcpy(&x, &h[i], 2);
            float r = (float)x;
            memcpy(&expect, &r, 4);
#else
            expect = a;
#endif
        }
        wrong += a != expect;
        /* and back: every finite half is a float that converts to itself */
        if ((i & 0x7c00u) != 0x7c00u)
            wrong += elm_float_to_half(s) != h[i];
    }
    CHECK_MSG(mism == 0, "half -> float: the F16C path and the scalar one differ on %u halves", mism);
    CHECK_MSG(wrong == 0, "half -> float: %u halves convert wrongly", wrong);
}

int main(void)
{
    test_known();
    test_back();
    test_sweep();
    return check_summary("test_half");
}
