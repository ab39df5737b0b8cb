/*
 * fuzz_image.c - texture decoding through elm's image path
 * (elm_image_decode: magic-byte check, PNG structure and IHDR checks, then
 * the OpenImageIO shim) with the limits on: 1024 texels per side and
 * 1 MiB decoded. A decoded image must respect both, be RGBA8 with every
 * byte readable, and a refusal must say why. The same bytes then go
 * through elm_image_decode_float (the environment of elm-bake
 * --environment and EXR light textures: OpenEXR or PNG to linear floats),
 * whose result must be finite, within the same limits at its float cost.
 */
#define FUZZ_NAME "image"
/* The replay also decodes elm's sample texture and every PNG and JPEG of
 * the third-party scenes (up to 1 MiB each), read in place. */
#ifndef ELM_LIBFUZZER
#define FUZZ_REPLAY_EXTRA() replay_extra()
static void replay_extra(void);
#endif
#include <math.h>

#include "../../formats/formats.h"
#include "fuzz.h"

static volatile unsigned sink;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    elm_limits lim;
    memset(&lim, 0, sizeof lim);
    lim.max_texture_dim = 1024;
    lim.max_texture_bytes = 1 << 20;
    elm_image im;
    elm_error err = { 0 };
    err.message[0] = 0;
    {
        float *fp = NULL;
        uint32_t fw = 0, fh = 0;
        elm_status fst = elm_image_decode_float(size ? data : NULL, size, &lim, &fw, &fh, &fp, &err);
        if (fst != ELM_OK) {
            FUZZ_ASSERT(fp == NULL);
            FUZZ_ASSERT(err.message[0] != 0);
        } else {
            FUZZ_ASSERT(fp != NULL && fw >= 1 && fh >= 1 && fw <= 1024 && fh <= 1024);
            FUZZ_ASSERT(elm_texture_float_cost(fw, fh) <= lim.max_texture_bytes);
            for (size_t i = 0; i < (size_t)fw * fh * 4; i++)
                FUZZ_ASSERT(isfinite(fp[i]));
            free(fp);
        }
        err.message[0] = 0;
    }
    elm_status st = elm_image_decode(size ? data : NULL, size, &lim, &im, &err);
    if (st != ELM_OK) {
        FUZZ_ASSERT(im.pixels == NULL);
        FUZZ_ASSERT(err.message[0] != 0);
        return 0;
    }
    FUZZ_ASSERT(im.pixels != NULL);
    FUZZ_ASSERT(im.width >= 1 && im.height >= 1 && im.width <= 1024 && im.height <= 1024);
    FUZZ_ASSERT((uint64_t)im.width * im.height * 4 <= lim.max_texture_bytes);
    unsigned s = 0;
    for (size_t i = 0; i < (size_t)im.width * im.height * 4; i++)
        s += im.pixels[i];
    sink = s;
    free(im.pixels);
    return 0;
}

#ifndef ELM_LIBFUZZER
static void replay_extra(void)
{
    static const char *const exts[] = { ".png", ".jpg", ".jpeg", ".exr", NULL };
    char buf[1024];
    replay_tree_("samples", exts, 1 << 20);
    replay_tree_(replay_scenes_dir_(buf, sizeof buf), exts, 1 << 20);
}
#endif
