/* exrzip.h - EXR ZIP/ZIPS chunks through libdeflate (exrzip.c). */
#ifndef ELM_EXRZIP_H
#define ELM_EXRZIP_H
#include <stddef.h>

/* The libdeflate level elm writes ZIP chunks with (fixed, so the bytes
 * never depend on a library default). */
#ifndef ELM_EXR_DEFLATE_LEVEL
#define ELM_EXR_DEFLATE_LEVEL 4
#endif

/* exr.c: 1 (the default): the EXR writer and reader use this codec for
 * ZIP/ZIPS (the reader decodes NONE, ZIP and ZIPS chunks itself); 0:
 * OpenEXR's pipeline and zlib, as ELM_EXR_ZIP=openexr does (tests). */
void elm_exr_zip_own_set(int own);

typedef struct elm_zip elm_zip;

/* One per thread; level: the libdeflate level chunks are written with
 * (1..9; 0: ELM_EXR_DEFLATE_LEVEL). NULL: out of memory. */
elm_zip *elm_zip_new(int level);
void elm_zip_free(elm_zip *z);

/* An EXR ZIP/ZIPS chunk of the N bytes at SRC (OpenEXR's packed scanline
 * data): the bytes split into even and odd halves, delta-coded, then a
 * zlib stream. Returns its size, *out pointing into Z (valid until the
 * next call); when that is no smaller than N the chunk is stored as it
 * is (the EXR rule): N, *out a copy of SRC. 0: out of memory. */
size_t elm_zip_compress(elm_zip *z, const void *src, size_t n, const void **out);

/* Undoes it: PACKED bytes at SRC into exactly N bytes at DST (PACKED == N:
 * stored, copied). 0; -1: corrupt (the stream does not inflate to exactly
 * N bytes); -2: out of memory. */
int elm_zip_decompress(elm_zip *z, const void *src, size_t packed, void *dst, size_t n);

/* exr.c: 1 (the default): the EXR writer and reader use this codec for
 * ZIP/ZIPS (the reader decodes NONE, ZIP and ZIPS chunks itself); 0:
 * OpenEXR's pipeline and zlib, as ELM_EXR_ZIP=openexr does (tests). */
void elm_exr_zip_own_set(int own);
#endif
