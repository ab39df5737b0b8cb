/*
 * oiio.h - the OpenImageIO shim, loaded on first use.
 *
 * Linking OpenImageIO pulls in ~260 shared libraries and costs 0.4-0.9 s at
 * start-up (../shared/notes/dependencies.md). A bake of an untextured scene
 * to EXR needs none of it, so the C++ shim (oiio_*.cpp) is built as its own
 * shared object, elm-oiio.so, and dlopen'ed by elm_oiio() the first time a
 * PNG map is read (PNGs are written by png.c, textures decoded by
 * imgdec.c; its decode stays for tests/unit/test_imgdec.c's comparison).
 *
 * Every function of the shim is extern "C", catches every exception and
 * returns an elm_status (as int) with a message in err.
 */
#ifndef ELM_OIIO_H
#define ELM_OIIO_H

#include "../core/elm.h"

#ifdef __cplusplus
extern "C" {
#endif

/* What elm_oiio_decode decodes: size bytes at data, refused over max_dim
 * pixels per side or max_bytes of RGBA8. */
typedef struct elm_oiio_decode_desc {
    const void *data;
    size_t size;
    uint32_t max_dim;
    uint64_t max_bytes;
} elm_oiio_decode_desc;

/* What elm_oiio_png_read returns: the size, the bit depth (8 or 16), 4
 * uint16 per texel, and the text chunks, keys and values one malloc'ed
 * block each ("k1\0k2\0..."), text_count of them. */
typedef struct elm_oiio_png {
    uint32_t width, height;
    int bits;
    uint16_t *pixels;
    char *keys, *values;
    size_t text_count;
} elm_oiio_png;

/* X(return, name, params): the functions the shim exports, as elm_oiio_<name>. */
#define ELM_OIIO_FUNCS(X)                                                          \
    /* Decode PNG/JPEG bytes to RGBA8, top row first; checks dims first. */        \
    X(int, decode, (const elm_oiio_decode_desc *desc, uint32_t *out_w,             \
                    uint32_t *out_h, uint8_t **out_pixels, elm_error *err))        \
    /* Read a PNG file: 4 uint16 per texel (always widened to 16 bit), top row */  \
    /* first, and its text chunks; bounded by max_dim. out's pointers are      */  \
    /* malloc'ed (NULL on failure).                                            */  \
    X(int, png_read, (const char *path, uint32_t max_dim, elm_oiio_png *out,       \
                      elm_error *err))

typedef struct elm_oiio_api {
#define ELM_OIIO_MEMBER(ret, name, params) ret (*name) params;
    ELM_OIIO_FUNCS(ELM_OIIO_MEMBER)
#undef ELM_OIIO_MEMBER
} elm_oiio_api;

/* Declarations of the shim's exports (implemented in oiio_*.cpp). */
#define ELM_OIIO_DECL(ret, name, params) ret elm_oiio_##name params;
ELM_OIIO_FUNCS(ELM_OIIO_DECL)
#undef ELM_OIIO_DECL

/* Loads elm-oiio.so once (thread-unsafe; call from the main thread) and
 * returns the table, or NULL with a message in err. Search order:
 * $ELM_OIIO_PATH, the directory of the running executable, then
 * ELM_LIBDIR (set at build time, e.g. /usr/local/lib/elm). */
const elm_oiio_api *elm_oiio(elm_error *err);

/* dlopen's (RTLD_NOW | RTLD_LOCAL) the plugin FILE from $ENV_VAR (may be
 * NULL), the running executable's directory, its ../ and ../lib/elm/, then
 * ELM_LIBDIR. NULL with dlerror's reason in err when none loads. */
void *elm_plugin_open(const char *file, const char *env_var, elm_error *err);

#ifdef __cplusplus
}
#endif
#endif
