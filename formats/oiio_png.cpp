// oiio_png.cpp - the PNG half of the OpenImageIO shim (elm-oiio.so):
// read an ELM PNG, for formats/png.c (which writes them itself, with
// libpng).
//
// Alpha is the ELM's depth, never a coverage: "oiio:UnassociatedAlpha" = 1
// is set on read, so OIIO does not premultiply RGB. The PNG reader is
// named explicitly ("png"), never chosen from a file name. Every
// exception is caught: nothing escapes into C.
#include <climits>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <memory>
#include <string>
#include <vector>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include "oiio.h"

namespace {

void set_err(elm_error *err, elm_status st, const std::string &msg)
{
    elm_errorf(err, st, "%s", msg.c_str());
}

std::string oiio_error(const std::string &what, const std::string &detail)
{
    std::string d = detail.empty() ? OIIO::geterror() : detail;
    while (!d.empty() && (d.back() == '\n' || d.back() == ' '))
        d.pop_back();
    return d.empty() ? what : what + ": " + d;
}

}  // namespace

extern "C" int elm_oiio_png_read(const char *path, uint32_t max_dim, elm_oiio_png *out, elm_error *err)
{
    if (out)
        *out = elm_oiio_png{};
    uint16_t *pix = nullptr;
    char *kb = nullptr, *vb = nullptr;
    try {
        if (!path || !out) {
            set_err(err, ELM_ERR_INVALID_ARGUMENT, "PNG read: invalid arguments");
            return ELM_ERR_INVALID_ARGUMENT;
        }
        OIIO::ImageSpec config;
        config.attribute("oiio:UnassociatedAlpha", 1);
        std::unique_ptr<OIIO::ImageInput> in = OIIO::ImageInput::create("png");
        if (!in) {
            set_err(err, ELM_ERR_UNSUPPORTED, oiio_error("PNG read: no PNG reader", ""));
            return ELM_ERR_UNSUPPORTED;
        }
        OIIO::ImageSpec spec;
        if (!in->open(path, spec, config)) {
            set_err(err, ELM_ERR_PARSE, oiio_error("not a readable PNG", in->geterror()));
            return ELM_ERR_PARSE;
        }
        // Dimensions before any pixel is decoded.
        if (spec.width <= 0 || spec.height <= 0 || spec.depth != 1 || spec.nchannels < 1 ||
            spec.nchannels > 4) {
            set_err(err, ELM_ERR_PARSE, "PNG read: unsupported image layout");
            in->close();
            return ELM_ERR_PARSE;
        }
        if ((uint64_t)spec.width > max_dim || (uint64_t)spec.height > max_dim) {
            set_err(err, ELM_ERR_LIMIT, 
                    "PNG " + std::to_string(spec.width) + "x" + std::to_string(spec.height) +
                        " exceeds the limit of " + std::to_string(max_dim));
            in->close();
            return ELM_ERR_LIMIT;
        }
        const int nch = spec.nchannels;
        int bits = spec.get_int_attribute("oiio:BitsPerSample", (int)spec.format.size() * 8);
        bits = bits > 8 ? 16 : 8;
        const size_t n = (size_t)spec.width * (size_t)spec.height;
        std::vector<uint16_t> raw(n * (size_t)nch);
        if (!in->read_image(0, 0, 0, nch, OIIO::TypeDesc::UINT16, raw.data())) {
            set_err(err, ELM_ERR_PARSE, oiio_error("corrupt PNG", in->geterror()));
            in->close();
            return ELM_ERR_PARSE;
        }
        in->close();

        pix = static_cast<uint16_t *>(std::malloc(n * 4 * sizeof(uint16_t)));
        if (!pix)
            throw std::bad_alloc();
        for (size_t i = 0; i < n; i++) {
            const uint16_t *s = &raw[i * (size_t)nch];
            uint16_t *d = pix + i * 4;
            switch (nch) {
            case 1: d[0] = d[1] = d[2] = s[0]; d[3] = 65535; break;
            case 2: d[0] = d[1] = d[2] = s[0]; d[3] = s[1]; break;
            case 3: d[0] = s[0]; d[1] = s[1]; d[2] = s[2]; d[3] = 65535; break;
            default: d[0] = s[0]; d[1] = s[1]; d[2] = s[2]; d[3] = s[3]; break;
            }
        }

        std::string keys, values;
        size_t count = 0;
        for (const OIIO::ParamValue &p : spec.extra_attribs) {
            if (p.type() != OIIO::TypeDesc::STRING || p.nvalues() != 1)
                continue;
            const std::string name = p.name().string();
            const std::string value = p.get_string(0);
            if (name.find('\0') != std::string::npos || value.find('\0') != std::string::npos)
                continue;
            keys.append(name).push_back('\0');
            values.append(value).push_back('\0');
            count++;
        }
        kb = static_cast<char *>(std::malloc(keys.size() + 1));
        vb = static_cast<char *>(std::malloc(values.size() + 1));
        if (!kb || !vb)
            throw std::bad_alloc();
        std::memcpy(kb, keys.data(), keys.size());
        std::memcpy(vb, values.data(), values.size());
        kb[keys.size()] = vb[values.size()] = '\0';

        out->width = (uint32_t)spec.width;
        out->height = (uint32_t)spec.height;
        out->bits = bits;
        out->pixels = pix;
        out->keys = kb;
        out->values = vb;
        out->text_count = count;
        return ELM_OK;
    } catch (const std::bad_alloc &) {
        std::free(pix);
        std::free(kb);
        std::free(vb);
        set_err(err, ELM_ERR_OUT_OF_MEMORY, "PNG read: out of memory");
        return ELM_ERR_OUT_OF_MEMORY;
    } catch (const std::exception &e) {
        std::free(pix);
        std::free(kb);
        std::free(vb);
        set_err(err, ELM_ERR_PARSE, std::string("PNG read: ") + e.what());
        return ELM_ERR_PARSE;
    } catch (...) {
        std::free(pix);
        std::free(kb);
        std::free(vb);
        set_err(err, ELM_ERR_PARSE, "PNG read: unknown exception");
        return ELM_ERR_PARSE;
    }
}
