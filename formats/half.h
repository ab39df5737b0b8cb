/* half.h - float <-> IEEE half conversions for the EXR writer and reader. */
#ifndef ELM_HALF_H
#define ELM_HALF_H
#include <stddef.h>
#include <stdint.h>

/* float -> half, round to nearest even; finite values too large for a half
 * saturate to +-65504 instead of becoming infinite; Inf stays Inf, NaN
 * stays NaN (quiet, the top ten bits of its payload kept). */
uint16_t elm_float_to_half(float f);

/* dst[i] = elm_float_to_half(src[i]) for i < n, with the CPU's F16C
 * instructions where it has them (same bits: tests/unit/test_half.c). */
void elm_floats_to_half(const float *src, uint16_t *dst, size_t n);

/* half -> float, exact; Inf stays Inf, a NaN keeps its payload (shifted
 * into the float's top mantissa bits, as OpenEXR does). */
float elm_half_to_float(uint16_t h);

/* dst[i] = elm_half_to_float(src[i]) for i < n, F16C where the CPU has it
 * (blocks of eight holding Inf or NaN go through the scalar function). */
void elm_halfs_to_float(const uint16_t *src, float *dst, size_t n);

/* 1 when elm_floats_to_half uses F16C on this CPU (for tests, -v). */
int elm_half_simd(void);

/* ELM_HALF_SIMD=0 in the environment turns the F16C path off (for
 * measurements); read once. */
#endif
