// oiio_decode.cpp - elm_oiio_decode: PNG/JPEG bytes in memory to RGBA8,
// through OpenImageIO (part of elm-oiio.so, see oiio.h).
//
// The reader is chosen by the magic bytes (PNG or JPEG only: no other OIIO
// reader ever sees the bytes), the header's dimensions are checked against
// the limits before any pixel is decoded, and every exception stops here.
#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <new>
#include <string>

#include "oiio.h"

namespace {

__attribute__((format(printf, 3, 4)))
int fail(int st, elm_error *err, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    elm_verrorf(err, (elm_status)st, fmt, ap);
    va_end(ap);
    return st;
}

std::string first_line(std::string s)
{
    size_t nl = s.find('\n');
    if (nl != std::string::npos)
        s.resize(nl);
    if (s.size() > 300)
        s.resize(300);
    return s;
}

int decode(const elm_oiio_decode_desc *desc, uint32_t *out_w, uint32_t *out_h, uint8_t **out_pixels, elm_error *err)
{
    const void *data = desc->data;
    const size_t size = desc->size;
    const uint32_t max_dim = desc->max_dim;
    const uint64_t max_bytes = desc->max_bytes;
    const unsigned char *b = static_cast<const unsigned char *>(data);
    static const unsigned char png_magic[8] = { 0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n' };
    const char *format;
    if (size >= 8 && std::memcmp(b, png_magic, 8) == 0)
        format = "png";
    else if (size >= 3 && b[0] == 0xff && b[1] == 0xd8 && b[2] == 0xff)
        format = "jpeg";
    else
        return fail(ELM_ERR_UNSUPPORTED, err, "not a PNG or JPEG image");

    OIIO::Filesystem::IOMemReader proxy(data, size);
    OIIO::Filesystem::IOProxy *proxy_ptr = &proxy;
    OIIO::ImageSpec config;
    config.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxy_ptr);
    config.attribute("oiio:UnassociatedAlpha", 1);
    auto in = OIIO::ImageInput::create(format, false, &config, &proxy);
    if (!in)
        return fail(ELM_ERR_UNSUPPORTED, err, "OpenImageIO has no %s reader",
                    format);
    if (!in->supports("ioproxy"))
        return fail(ELM_ERR_UNSUPPORTED, err, "the OpenImageIO %s reader cannot read from memory", format);
    OIIO::ImageSpec spec;
    if (!in->open(std::string("memory.") + format, spec, config)) {
        std::string e = first_line(in->geterror());
        return fail(ELM_ERR_PARSE, err, "cannot decode the image: %s", e.empty() ? "corrupt data" : e.c_str());
    }
    char msg[256];
    if (spec.width <= 0 || spec.height <= 0 || spec.depth > 1 || spec.nchannels <= 0) {
        in->close();
        return fail(ELM_ERR_PARSE, err, "the image header is invalid");
    }
    if ((uint64_t)spec.width > max_dim || (uint64_t)spec.height > max_dim) {
        in->close();
        std::snprintf(msg, sizeof msg, "%dx%d", spec.width, spec.height);
        elm_errorf(err, ELM_ERR_LIMIT, "image is %s, over the limit of %u pixels per side", msg, max_dim);
        return ELM_ERR_LIMIT;
    }
    uint64_t bytes = (uint64_t)spec.width * (uint64_t)spec.height * 4;
    if (bytes > max_bytes) {
        in->close();
        elm_errorf(err, ELM_ERR_LIMIT, "image is %dx%d (%llu bytes decoded), over the texture budget of %llu bytes",
                      spec.width, spec.height, (unsigned long long)bytes, (unsigned long long)max_bytes);
        return ELM_ERR_LIMIT;
    }
    int nch = spec.nchannels > 4 ? 4 : spec.nchannels;
    size_t w = (size_t)spec.width, h = (size_t)spec.height;
    std::unique_ptr<unsigned char[]> tmp(new unsigned char[w * h * (size_t)nch]);
    if (!in->read_image(0, 0, 0, nch, OIIO::TypeDesc::UINT8, tmp.get())) {
        std::string e = first_line(in->geterror());
        in->close();
        return fail(ELM_ERR_PARSE, err, "cannot decode the image: %s", e.empty() ? "corrupt data" : e.c_str());
    }
    in->close();
    uint8_t *px = static_cast<uint8_t *>(std::malloc(w * h * 4));
    if (!px)
        return fail(ELM_ERR_OUT_OF_MEMORY, err, "out of memory decoding an image");
    const unsigned char *s = tmp.get();
    for (size_t i = 0; i < w * h; i++, s += nch) {
        uint8_t *d = px + 4 * i;
        switch (nch) {
        case 1: d[0] = d[1] = d[2] = s[0]; d[3] = 255; break;
        case 2: d[0] = d[1] = d[2] = s[0]; d[3] = s[1]; break;
        case 3: d[0] = s[0]; d[1] = s[1]; d[2] = s[2]; d[3] = 255; break;
        default: d[0] = s[0]; d[1] = s[1]; d[2] = s[2]; d[3] = s[3]; break;
        }
    }
    *out_w = (uint32_t)w;
    *out_h = (uint32_t)h;
    *out_pixels = px;
    return ELM_OK;
}

}  // namespace

extern "C" int elm_oiio_decode(const elm_oiio_decode_desc *desc, uint32_t *out_w, uint32_t *out_h, uint8_t **out_pixels,
                               elm_error *err)
{
    if (out_pixels)
        *out_pixels = nullptr;
    if (out_w)
        *out_w = 0;
    if (out_h)
        *out_h = 0;
    if (!desc || !desc->data || !out_w || !out_h || !out_pixels)
        return fail(ELM_ERR_INVALID_ARGUMENT, err, "elm_oiio_decode: invalid argument");
    try {
        return decode(desc, out_w, out_h, out_pixels, err);
    } catch (const std::bad_alloc &) {
        return fail(ELM_ERR_OUT_OF_MEMORY, err, "out of memory decoding an image");
    } catch (const std::exception &e) {
        return fail(ELM_ERR_PARSE, err, "cannot decode the image: %s", e.what());
    } catch (...) {
        return fail(ELM_ERR_PARSE, err, "cannot decode the image");
    }
}
