// elm-compare - elm_compare (ref/metrics.c) on files, for the CLI tests:
//   elm-compare REF.exr ELM.exr [REFMASK.png ELMMASK.png]...
// Reads two camera images (any format OpenImageIO reads; RGBA linear, as
// elm-ref and elm-apply write EXR) and pairs of masks (8-bit gray, one pair
// per light), and prints one line per metric as NAME VALUE:
//   mask<i>_mismatch_pct, mask<i>_mismatch_out_pct, mask<i>_false_lit_pct,
//   mask<i>_false_shadow_pct, mask<i>_acne_pct, mask<i>_receivers,
//   rel_rmse, rel_p99, rel_rmse_out, lit_pixels.
// Exit 0, or 1 with a message for unreadable or mismatched inputs.
// A test tool, not an installed program.
#include <OpenImageIO/imageio.h>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

extern "C" {
#include "../../ref/ref.h"
}

using namespace OIIO;

static bool read_image(const char *path, int want_ch, std::vector<float> *px, std::vector<uint8_t> *bytes,
                       int *w, int *h)
{
    auto in = ImageInput::open(path);
    if (!in) {
        std::fprintf(stderr, "elm-compare: %s: %s\n", path, OIIO::geterror().c_str());
        return false;
    }
    const ImageSpec &spec = in->spec();
    *w = spec.width;
    *h = spec.height;
    size_t n = (size_t)spec.width * spec.height;
    bool ok;
    if (px) {
        if (spec.nchannels < want_ch) {
            std::fprintf(stderr, "elm-compare: %s: %d channels, need %d\n", path, spec.nchannels, want_ch);
            return false;
        }
        px->resize(n * want_ch);
        ok = in->read_image(0, 0, 0, want_ch, TypeDesc::FLOAT, px->data());
    } else {
        bytes->resize(n);
        ok = in->read_image(0, 0, 0, 1, TypeDesc::UINT8, bytes->data());
    }
    if (!ok)
        std::fprintf(stderr, "elm-compare: %s: %s\n", path, in->geterror().c_str());
    return ok;
}

int main(int argc, char **argv)
{
    if (argc < 3 || (argc - 3) % 2) {
        std::fprintf(stderr, "usage: elm-compare REF.exr ELM.exr [REFMASK.png ELMMASK.png]...\n");
        return 1;
    }
    std::vector<float> ref, elm;
    int w, h, w2, h2;
    if (!read_image(argv[1], 4, &ref, nullptr, &w, &h) || !read_image(argv[2], 4, &elm, nullptr, &w2, &h2))
        return 1;
    if (w != w2 || h != h2) {
        std::fprintf(stderr, "elm-compare: sizes differ: %dx%d and %dx%d\n", w, h, w2, h2);
        return 1;
    }
    int nm = (argc - 3) / 2;
    std::vector<std::vector<uint8_t>> rm(nm), em(nm);
    std::vector<const uint8_t *> rp(nm), ep(nm);
    for (int i = 0; i < nm; i++) {
        int mw, mh, mw2, mh2;
        if (!read_image(argv[3 + 2 * i], 1, nullptr, &rm[i], &mw, &mh) ||
            !read_image(argv[4 + 2 * i], 1, nullptr, &em[i], &mw2, &mh2))
            return 1;
        if (mw != w || mh != h || mw2 != w || mh2 != h) {
            std::fprintf(stderr, "elm-compare: mask %d is not %dx%d\n", i, w, h);
            return 1;
        }
        rp[i] = rm[i].data();
        ep[i] = em[i].data();
    }
    elm_compare_desc cd = { (uint32_t)w, (uint32_t)h, ref.data(), elm.data(), rp.data(), ep.data(),
                            (uint32_t)nm, nullptr };
    std::vector<elm_mask_metrics> mm(nm ? nm : 1);
    elm_radiance_metrics rad;
    if (elm_compare(&cd, mm.data(), &rad) != ELM_OK) {
        std::fprintf(stderr, "elm-compare: comparison failed\n");
        return 1;
    }
    for (int i = 0; i < nm; i++) {
        const elm_mask_metrics &m = mm[i];
        std::printf("mask%d_mismatch_pct %.4f\nmask%d_mismatch_out_pct %.4f\nmask%d_false_lit_pct %.4f\n"
                    "mask%d_false_shadow_pct %.4f\nmask%d_acne_pct %.4f\nmask%d_receivers %llu\n",
                    i, m.mismatch_pct, i, m.mismatch_out_pct, i, m.false_lit_pct, i, m.false_shadow_pct, i,
                    m.acne_pct, i, (unsigned long long)m.receivers);
    }
    std::printf("rel_rmse %.5f\nrel_p99 %.5f\nrel_rmse_out %.5f\nlit_pixels %llu\nnan %d\n", rad.rel_rmse,
                rad.rel_p99, rad.rel_rmse_out, (unsigned long long)rad.lit_pixels, rad.has_nan);
    return 0;
}
