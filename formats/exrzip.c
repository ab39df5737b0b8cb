/*
 * exrzip.c - the ZIP chunks of EXR maps through libdeflate.
 *
 * ZIP is the default compression of "exr" maps. zlib (which OpenEXR's own
 * ZIP codec calls) was 35 % of a two-light bake's CPU samples and 26 % of
 * applying its maps (perf, 1024 cube maps with incident layers).
 * libdeflate compresses such chunks about 3x faster than zlib at level 4,
 * 5 % smaller, and inflates them 3-5x faster (elm-speed compressions;
 * the measurement is in exr.c). A chunk is the OpenEXR format's: the
 * packed bytes split into the even-indexed then the odd-indexed ones,
 * each byte replaced by its difference to the previous one plus 128, and
 * that compressed as one zlib stream; any ZIP reader reads it.
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <libdeflate.h>

#include "exrzip.h"

struct elm_zip {
    struct libdeflate_compressor *c;
    struct libdeflate_decompressor *d;
    uint8_t *tmp, *out;
    size_t tmp_cap, out_cap;
};

elm_zip *elm_zip_new(void)
{
    return calloc(1, sizeof(elm_zip));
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
    if (!z->c && !(z->c = libdeflate_alloc_compressor(ELM_EXR_DEFLATE_LEVEL)))
        return 0;
    size_t bound = libdeflate_zlib_compress_bound(z->c, n);
    if (!grow(&z->tmp, &z->tmp_cap, n) || !grow(&z->out, &z->out_cap, bound > n ? bound : n))
        return 0;
    /* even bytes, then odd ones; then deltas (in place, from the end) */
    uint8_t *t1 = z->tmp, *t2 = z->tmp + (n + 1) / 2;
    size_t i = 0;
    for (; i + 1 < n; i += 2) {
        *t1++ = s[i];
        *t2++ = s[i + 1];
    }
    if (i < n)
        *t1 = s[i];
    for (size_t k = n; k-- > 1;)
        z->tmp[k] = (uint8_t)(z->tmp[k] - z->tmp[k - 1] + 128u);
    size_t got = n ? libdeflate_zlib_compress(z->c, z->tmp, n, z->out, z->out_cap) : 0;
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
    uint8_t *t = z->tmp, *d = dst;
    for (size_t k = 1; k < n; k++)
        t[k] = (uint8_t)(t[k - 1] + t[k] - 128u);
    const uint8_t *t1 = t, *t2 = t + (n + 1) / 2;
    size_t i = 0;
    for (; i + 1 < n; i += 2) {
        d[i] = *t1++;
        d[i + 1] = *t2++;
    }
    if (i < n)
        d[i] = *t1;
    return 0;
}
