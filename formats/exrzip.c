/*
 * exrzip.c - the ZIP chunks of EXR maps through libdeflate.
 *
 * ZIP is the default compression of EXR maps. zlib (which OpenEXR's own
 * ZIP codec calls) was 35 % of a two-light bake's CPU samples and 26 % of
 * applying its maps (perf, 1024 cube maps with incident layers).
 * libdeflate compresses such chunks about 3x faster than zlib at level 4,
 * 4 % smaller, and inflates them 3-5x faster (single-thread runs over the
 * 16-line chunks of a cube map; exr.c has elm-speed compressions). A chunk
 * is the OpenEXR format's: the packed bytes split into the even-indexed
 * then the odd-indexed ones, each byte replaced by its difference to the
 * previous one plus 128, and that compressed as one zlib stream; any ZIP
 * reader reads it.
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <libdeflate.h>
#ifdef __SSE2__
#include <emmintrin.h>
#endif

#include "exrzip.h"

/* The byte split and the deltas, sixteen bytes at a time with SSE2 (the
 * x86-64 baseline; the scalar loops finish and stand in elsewhere): they
 * measured 7 % (compress) and 10 % (decompress) of the samples as scalar
 * byte loops, the inflate itself 4 %. */

/* even-indexed bytes of S to E, odd ones to O (N bytes in all) */
static void split(const uint8_t *s, size_t n, uint8_t *e, uint8_t *o)
{
    size_t i = 0;
#ifdef __SSE2__
    const __m128i lo = _mm_set1_epi16(0xff);
    for (; i + 32 <= n; i += 32) {
        __m128i a = _mm_loadu_si128((const __m128i *)(const void *)(s + i));
        __m128i b = _mm_loadu_si128((const __m128i *)(const void *)(s + i + 16));
        _mm_storeu_si128((__m128i *)(void *)(e + i / 2), _mm_packus_epi16(_mm_and_si128(a, lo), _mm_and_si128(b, lo)));
        _mm_storeu_si128((__m128i *)(void *)(o + i / 2), _mm_packus_epi16(_mm_srli_epi16(a, 8), _mm_srli_epi16(b, 8)));
    }
#endif
    for (; i + 1 < n; i += 2) {
        e[i / 2] = s[i];
        o[i / 2] = s[i + 1];
    }
    if (i < n)
        e[i / 2] = s[i];
}

/* D[2i] = E[i], D[2i+1] = O[i] (N bytes in all) */
static void merge(const uint8_t *e, const uint8_t *o, size_t n, uint8_t *d)
{
    size_t i = 0;
#ifdef __SSE2__
    for (; i + 32 <= n; i += 32) {
        __m128i a = _mm_loadu_si128((const __m128i *)(const void *)(e + i / 2));
        __m128i b = _mm_loadu_si128((const __m128i *)(const void *)(o + i / 2));
        _mm_storeu_si128((__m128i *)(void *)(d + i), _mm_unpacklo_epi8(a, b));
        _mm_storeu_si128((__m128i *)(void *)(d + i + 16), _mm_unpackhi_epi8(a, b));
    }
#endif
    for (; i + 1 < n; i += 2) {
        d[i] = e[i / 2];
        d[i + 1] = o[i / 2];
    }
    if (i < n)
        d[i] = e[i / 2];
}

/* OUT[k] = T[k] - T[k-1] + 128 (k >= 1), OUT[0] = T[0] */
static void delta(const uint8_t *t, size_t n, uint8_t *out)
{
    if (!n)
        return;
    out[0] = t[0];
    size_t k = 1;
#ifdef __SSE2__
    const __m128i bias = _mm_set1_epi8((char)0x80);
    for (; k + 16 <= n; k += 16) {
        __m128i cur = _mm_loadu_si128((const __m128i *)(const void *)(t + k));
        __m128i prev = _mm_loadu_si128((const __m128i *)(const void *)(t + k - 1));
        _mm_storeu_si128((__m128i *)(void *)(out + k), _mm_add_epi8(_mm_sub_epi8(cur, prev), bias));
    }
#endif
    for (; k < n; k++)
        out[k] = (uint8_t)(t[k] - t[k - 1] + 128u);
}

/* in place: T[k] = T[k-1] + T[k] - 128 (k >= 1), a running sum */
static void undelta(uint8_t *t, size_t n)
{
    size_t k = 1;
#ifdef __SSE2__
    const __m128i bias = _mm_set1_epi8((char)0x80);
    __m128i run = _mm_set1_epi8(n ? (char)t[0] : 0);     /* the last value, in every byte */
    for (; k + 16 <= n; k += 16) {
        __m128i v = _mm_sub_epi8(_mm_loadu_si128((const __m128i *)(const void *)(t + k)), bias);
        v = _mm_add_epi8(v, _mm_slli_si128(v, 1));
        v = _mm_add_epi8(v, _mm_slli_si128(v, 2));
        v = _mm_add_epi8(v, _mm_slli_si128(v, 4));
        v = _mm_add_epi8(v, _mm_slli_si128(v, 8));
        v = _mm_add_epi8(v, run);
        _mm_storeu_si128((__m128i *)(void *)(t + k), v);
        run = _mm_set1_epi8((char)t[k + 15]);
    }
#endif
    for (; k < n; k++)
        t[k] = (uint8_t)(t[k - 1] + t[k] - 128u);
}

struct elm_zip {
    struct libdeflate_compressor *c;
    struct libdeflate_decompressor *d;
    uint8_t *tmp, *tmp2, *out;
    int level;
    size_t tmp_cap, tmp2_cap, out_cap;
};

elm_zip *elm_zip_new(int level)
{
    elm_zip *z = calloc(1, sizeof(elm_zip));
    if (z)
        z->level = level > 0 ? level : ELM_EXR_DEFLATE_LEVEL;
    return z;
}

void elm_zip_free(elm_zip *z)
{
    if (!z)
        return;
    if (z->c)
        libdeflate_free_compressor(z->c);
    if (z->d)
        libdeflate_free_decompressor(z->d);
    free(z->tmp);
    free(z->tmp2);
    free(z->out);
    free(z);
}

static int grow(uint8_t **buf, size_t *cap, size_t n)
{
    if (*cap >= n)
        return 1;
    uint8_t *p = realloc(*buf, n ? n : 1);
    if (!p)
        return 0;
    *buf = p;
    *cap = n;
    return 1;
}

size_t elm_zip_compress(elm_zip *z, const void *src, size_t n, const void **out)
{
    const uint8_t *s = src;
    if (!z->c && !(z->c = libdeflate_alloc_compressor(z->level)))
        return 0;
    size_t bound = libdeflate_zlib_compress_bound(z->c, n);
    if (!grow(&z->tmp, &z->tmp_cap, n) || !grow(&z->tmp2, &z->tmp2_cap, n) ||
        !grow(&z->out, &z->out_cap, bound > n ? bound : n))
        return 0;
    /* even bytes, then odd ones; then deltas */
    split(s, n, z->tmp, z->tmp + (n + 1) / 2);
    delta(z->tmp, n, z->tmp2);
    size_t got = n ? libdeflate_zlib_compress(z->c, z->tmp2, n, z->out, z->out_cap) : 0;
    if (got == 0 || got >= n) {
        memcpy(z->out, s, n);
        got = n;
    }
    *out = z->out;
    return got;
}

int elm_zip_decompress(elm_zip *z, const void *src, size_t packed, void *dst, size_t n)
{
    if (packed == n) {
        memcpy(dst, src, n);
        return 0;
    }
    if (packed > n + n / 2 + 1024)     /* no zlib stream of N bytes is that long */
        return -1;
    if (!z->d && !(z->d = libdeflate_alloc_decompressor()))
        return -2;
    if (!grow(&z->tmp, &z->tmp_cap, n))
        return -2;
    /* exactly N bytes, or the chunk is corrupt */
    if (libdeflate_zlib_decompress(z->d, src, packed, z->tmp, n, NULL) != LIBDEFLATE_SUCCESS)
        return -1;
    undelta(z->tmp, n);
    merge(z->tmp, z->tmp + (n + 1) / 2, n, dst);
    return 0;
}
