/*
 * half.c - float -> half for the EXR writer.
 *
 * The writer converts every RGB (and layer) value of a half map: 37.7
 * million values for two 1024 cube maps with their incident layers. The
 * scalar conversion measured 9 % of such a bake's samples (perf), so CPUs
 * with F16C (x86-64 since 2012) convert eight values per instruction
 * (vcvtps2ph, round to nearest even). Its results equal the scalar
 * function's for every float except finite values >= 65520 in magnitude,
 * which it turns into Inf where elm saturates to 65504: a block of eight
 * with such a value is converted by the scalar function instead.
 * The reader's half -> float (elm_halfs_to_float, for the ZIP chunks it
 * decodes itself: exrzip.c) is exact either way; blocks holding Inf or NaN
 * take the scalar path, whose NaN keeps its payload bits as OpenEXR's does.
 * tests/unit/test_half.c compares the paths on every half and on 1/256 of
 * the float bit patterns (every one was compared once when written).
 */
#include <stdlib.h>
#include <string.h>

#include "half.h"

uint16_t elm_float_to_half(float f)
{
    uint32_t x;
    memcpy(&x, &f, 4);
    uint32_t sign = (x >> 16) & 0x8000u;
    uint32_t ax = x & 0x7fffffffu;
    if (ax >= 0x7f800000u) {
        if (ax == 0x7f800000u)
            return (uint16_t)(sign | 0x7c00u);
        return (uint16_t)(sign | 0x7e00u | ((ax >> 13) & 0x3ffu));
    }
    if (ax >= 0x477ff000u)          /* >= 65520: would round to Inf */
        return (uint16_t)(sign | 0x7bffu);
    if (ax < 0x38800000u) {         /* below 2^-14: subnormal or zero */
        if (ax < 0x33000000u)       /* below 2^-25: zero */
            return (uint16_t)sign;
        uint32_t e = ax >> 23;
        uint32_t m = (ax & 0x7fffffu) | 0x800000u;
        uint32_t shift = 126u - e;  /* 14 .. 24 */
        uint32_t h = m >> shift;
        uint32_t rem = m & ((1u << shift) - 1u);
        uint32_t half = 1u << (shift - 1u);
        if (rem > half || (rem == half && (h & 1u)))
            h++;
        return (uint16_t)(sign | h);
    }
    uint32_t h = (ax - 0x38000000u) >> 13;
    uint32_t rem = ax & 0x1fffu;
    if (rem > 0x1000u || (rem == 0x1000u && (h & 1u)))
        h++;
    return (uint16_t)(sign | h);
}

float elm_half_to_float(uint16_t h)
{
    uint32_t sign = (uint32_t)(h & 0x8000u) << 16, e = (h >> 10) & 0x1fu, m = h & 0x3ffu, x;
    if (e == 0) {
        if (m == 0) {
            x = sign;
        } else {            /* subnormal: m 2^-24, normalised */
            e = 113;
            while (!(m & 0x400u)) {
                m <<= 1;
                e--;
            }
            x = sign | (e << 23) | ((m & 0x3ffu) << 13);
        }
    } else if (e == 31) {
        x = sign | 0x7f800000u | (m << 13);
    } else {
        x = sign | ((e + 112u) << 23) | (m << 13);
    }
    float f;
    memcpy(&f, &x, 4);
    return f;
}

static void scalar_back_n(const uint16_t *src, float *dst, size_t n)
{
    for (size_t i = 0; i < n; i++)
        dst[i] = elm_half_to_float(src[i]);
}

static void scalar_n(const float *src, uint16_t *dst, size_t n)
{
    for (size_t i = 0; i < n; i++)
        dst[i] = elm_float_to_half(src[i]);
}

#if (defined(__x86_64__) || defined(__i386__)) && defined(__GNUC__)
#include <cpuid.h>
#include <immintrin.h>
#define HAVE_F16C_PATH 1

__attribute__((target("avx,f16c")))
static void f16c_n(const float *src, uint16_t *dst, size_t n)
{
    const __m256 absmask = _mm256_castsi256_ps(_mm256_set1_epi32(0x7fffffff));
    const __m256 big = _mm256_set1_ps(65520.0f);
    size_t i = 0;
    for (; i + 8 <= n; i += 8) {
        __m256 v = _mm256_loadu_ps(src + i);
        /* NaN compares false; Inf is >= 65520 too, and F16C gets it
         * right, but one compare is cheaper than two: rare lanes */
        __m256 over = _mm256_cmp_ps(_mm256_and_ps(v, absmask), big, _CMP_GE_OQ);
        if (_mm256_movemask_ps(over)) {
            scalar_n(src + i, dst + i, 8);
            continue;
        }
        __m128i h = _mm256_cvtps_ph(v, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
        _mm_storeu_si128((__m128i *)(void *)(dst + i), h);
    }
    scalar_n(src + i, dst + i, n - i);
}

__attribute__((target("avx,f16c")))
static void f16c_back_n(const uint16_t *src, float *dst, size_t n)
{
    const __m128i expo = _mm_set1_epi16(0x7c00);
    size_t i = 0;
    for (; i + 8 <= n; i += 8) {
        __m128i h = _mm_loadu_si128((const __m128i *)(const void *)(src + i));
        if (_mm_movemask_epi8(_mm_cmpeq_epi16(_mm_and_si128(h, expo), expo))) {
            scalar_back_n(src + i, dst + i, 8);
            continue;
        }
        _mm256_storeu_ps(dst + i, _mm256_cvtph_ps(h));
    }
    scalar_back_n(src + i, dst + i, n - i);
}
#endif

static int simd = -1;   /* -1: not decided yet */

#ifdef HAVE_F16C_PATH
/* CPUID leaf 1: AVX (ECX 28) and F16C (ECX 29), and the OS saving the YMM
 * registers (OSXSAVE, ECX 27, then XCR0 bits 1 and 2). Read directly:
 * clang 14's __builtin_cpu_supports knows no "f16c". */
static int cpu_has_f16c(void)
{
    unsigned a, b, c, d;
    if (!__get_cpuid(1, &a, &b, &c, &d))
        return 0;
    const unsigned need = (1u << 27) | (1u << 28) | (1u << 29);
    if ((c & need) != need)
        return 0;
    unsigned lo, hi;
    __asm__ volatile("xgetbv" : "=a"(lo), "=d"(hi) : "c"(0));
    (void)hi;
    return (lo & 6u) == 6u;
}
#endif

int elm_half_simd(void)
{
    int s = __atomic_load_n(&simd, __ATOMIC_RELAXED);
    if (s < 0) {
        s = 0;
#ifdef HAVE_F16C_PATH
        const char *e = getenv("ELM_HALF_SIMD");
        s = !(e && strcmp(e, "0") == 0) && cpu_has_f16c();
#endif
        __atomic_store_n(&simd, s, __ATOMIC_RELAXED);
    }
    return s;
}

void elm_halfs_to_float(const uint16_t *src, float *dst, size_t n)
{
#ifdef HAVE_F16C_PATH
    if (elm_half_simd()) {
        f16c_back_n(src, dst, n);
        return;
    }
#endif
    scalar_back_n(src, dst, n);
}

void elm_floats_to_half(const float *src, uint16_t *dst, size_t n)
{
#ifdef HAVE_F16C_PATH
    if (elm_half_simd()) {
        f16c_n(src, dst, n);
        return;
    }
#endif
    scalar_n(src, dst, n);
}
