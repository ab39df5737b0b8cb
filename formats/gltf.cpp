// gltf.cpp - elm_gltf_load and the tinygltf shim (C++ only here).
//
// The document has been parsed and checked by gltf_doc.c before tinygltf
// sees it; tinygltf then parses the same text and loads the buffers: base64
// data: URIs, the GLB BIN chunk, and external files, which it may only read
// through the callbacks below. They serve exactly the files the checked
// buffers name, once each, through gltf_io.c's confined reader; every other
// path "does not exist" (so tinygltf never opens an image, a directory, a
// FIFO or anything outside the asset folder; images are read and decoded
// by gltf_scene.c only when a material uses them). Every exception stops
// here.
#include <tiny_gltf.h>

#include <cstdio>
#include <cstring>
#include <memory>
#include <new>
#include <string>
#include <vector>

#include <unistd.h>

#include "gltf_internal.h"

namespace {

struct Served {
    std::string tiny_path;    // the path tinygltf will ask for
    uint32_t buffer;
    bool done;
};

}  // namespace

struct gltf_tiny {
    tinygltf::Model model;
    gltf_ctx *c = nullptr;
    std::vector<Served> files;
};

namespace {

// tinygltf 2.7.0 decodes URIs with dlib::urldecode ('+' is a space, "%xy"
// with non-hex digits decodes as 0) and joins them to the base dir with
// JoinPath; the served paths must compare equal to what it builds.
std::string tiny_urldecode(const std::string &s)
{
    auto hex = [](unsigned char ch) -> unsigned char {
        if (ch >= '0' && ch <= '9') return static_cast<unsigned char>(ch - '0');
        if (ch >= 'a' && ch <= 'f') return static_cast<unsigned char>(ch - 'a' + 10);
        if (ch >= 'A' && ch <= 'F') return static_cast<unsigned char>(ch - 'A' + 10);
        return 0;
    };
    std::string r;
    for (std::string::size_type i = 0; i < s.size(); ++i) {
        if (s[i] == '+') {
            r += ' ';
        } else if (s[i] == '%' && s.size() > i + 2) {
            unsigned char hi = hex(static_cast<unsigned char>(s[i + 1]));
            unsigned char lo = hex(static_cast<unsigned char>(s[i + 2]));
            r += static_cast<char>((hi << 4) | lo);
            i += 2;
        } else {
            r += s[i];
        }
    }
    return r;
}

std::string tiny_join(const std::string &a, const std::string &b)
{
    if (a.empty())
        return b;
    return a.back() == '/' ? a + b : a + "/" + b;
}

Served *find_unserved(gltf_tiny *t, const std::string &path)
{
    for (auto &f : t->files)
        if (!f.done && f.tiny_path == path)
            return &f;
    return nullptr;
}

bool fs_exists(const std::string &path, void *user)
{
    return find_unserved(static_cast<gltf_tiny *>(user), path) != nullptr;
}

std::string fs_expand(const std::string &path, void *)
{
    return path;    // no expansion of any kind
}

bool fs_read(std::vector<unsigned char> *out, std::string *err, const std::string &path, void *user)
{
    gltf_tiny *t = static_cast<gltf_tiny *>(user);
    gltf_ctx *c = t->c;
    Served *f = find_unserved(t, path);
    if (!f) {
        if (err)
            *err += "refused by elm";
        return false;
    }
    f->done = true;
    if (c->io_status != ELM_OK)
        return false;
    const gltf_buffer *b = &c->buffers[f->buffer];
    char elem[48], q[256];
    std::snprintf(elem, sizeof elem, "buffers[%u]", f->buffer);
    elm_gltf_quote(b->uri, std::strlen(b->uri), q, sizeof q);
    int fd = -1;
    uint64_t size = 0;
    elm_status st = elm_gltf_open_asset(c, b->rel, elem, q, &fd, &size);
    if (st == ELM_OK && size != b->byte_length) {
        ::close(fd);
        st = elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: '%s' has %llu bytes, byteLength says %llu", elem, q,
                       static_cast<unsigned long long>(size), static_cast<unsigned long long>(b->byte_length));
    }
    if (st == ELM_OK) {
        try {
            out->resize(static_cast<size_t>(size));
        } catch (...) {
            ::close(fd);
            c->io_status = elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory for %llu bytes", elem,
                                     static_cast<unsigned long long>(size));
            return false;
        }
        st = elm_gltf_read_asset(c, fd, out->data(), size, elem, q);
    }
    if (st != ELM_OK) {
        c->io_status = st;
        if (err)
            *err += "read failed";
        return false;
    }
    return true;
}

bool fs_write(std::string *err, const std::string &, const std::vector<unsigned char> &, void *)
{
    if (err)
        *err += "writing is disabled";
    return false;
}

// elm decodes images itself, from the bytes it reads (gltf_scene.c).
bool image_loader(tinygltf::Image *, const int, std::string *, std::string *, int, int,
                  const unsigned char *, int, void *)
{
    return true;
}

std::string one_line(const std::string &s)
{
    std::string r;
    for (char ch : s) {
        if (ch == '\n' || ch == '\r') {
            if (!r.empty() && r.back() != ' ')
                r += "; ";
        } else {
            r += ch;
        }
    }
    while (!r.empty() && (r.back() == ' ' || r.back() == ';'))
        r.pop_back();
    if (r.size() > 400)
        r.resize(400);
    return r;
}

// JSON string literal of s (n bytes; our parser checked its UTF-8).
void json_quote(std::string &out, const char *s, size_t n)
{
    out += '"';
    for (size_t i = 0; i < n; i++) {
        unsigned char ch = static_cast<unsigned char>(s[i]);
        if (ch == '"' || ch == '\\') {
            out += '\\';
            out += static_cast<char>(ch);
        } else if (ch < 0x20) {
            char u[8];
            std::snprintf(u, sizeof u, "\\u%04x", ch);
            out += u;
        } else {
            out += static_cast<char>(ch);
        }
    }
    out += '"';
}

// tinygltf 2.7.0 cannot load a buffer without uri outside a GLB's first
// one (an EXT_meshopt_compression fallback buffer), would read a
// fallback's file, and refuses indices accessors without a bufferView (a
// KHR_draco_mesh_compression primitive's). For a file with either,
// tinygltf gets a document of the buffers alone: the fallbacks and the GLB
// BIN chunk as one-byte placeholders, the others as written (gltf_doc.c
// checked them all).
bool compressed(const gltf_ctx *c)
{
    for (uint32_t i = 0; i < c->buffer_count; i++)
        if (c->buffers[i].kind == GLTF_BUFFER_FALLBACK)
            return true;
    for (uint32_t m = 0; m < c->mesh_count; m++)
        for (uint32_t p = 0; p < c->meshes[m].prim_count; p++)
            if (c->meshes[m].prims[p].draco_view >= 0)
                return true;
    return false;
}

std::string buffers_only(const gltf_ctx *c)
{
    std::string j = "{\"asset\":{\"version\":\"2.0\"},\"buffers\":[";
    for (uint32_t i = 0; i < c->buffer_count; i++) {
        const gltf_buffer *b = &c->buffers[i];
        if (i)
            j += ',';
        if (b->kind == GLTF_BUFFER_FALLBACK || b->kind == GLTF_BUFFER_GLB) {
            j += "{\"byteLength\":1,\"uri\":\"data:application/octet-stream;base64,AA==\"}";
            continue;
        }
        j += "{\"byteLength\":" + std::to_string(b->byte_length) + ",\"uri\":";
        json_quote(j, b->uri, std::strlen(b->uri));
        j += '}';
    }
    return j + "]}";
}

elm_status tiny_load(gltf_ctx *c)
{
    std::unique_ptr<gltf_tiny> t(new gltf_tiny);
    t->c = c;
    for (uint32_t i = 0; i < c->buffer_count; i++)
        if (c->buffers[i].kind == GLTF_BUFFER_FILE) {
            if (!c->root)   /* main file from memory without an asset root */
                return elm_gltf_fail(c, ELM_ERR_IO, "buffers[%u]: external URI '%s' needs an asset folder (input read "
                                 "from memory or stdin: give one with --asset-root)", i, c->buffers[i].uri);
            t->files.push_back(Served{ tiny_join(c->root, tiny_urldecode(c->buffers[i].uri)), i, false });
        }
    const char *root = c->root ? c->root : "";

    tinygltf::TinyGLTF loader;
    tinygltf::FsCallbacks fs;
    fs.FileExists = fs_exists;
    fs.ExpandFilePath = fs_expand;
    fs.ReadWholeFile = fs_read;
    fs.WriteWholeFile = fs_write;
    fs.user_data = t.get();
    loader.SetFsCallbacks(fs);
    loader.SetImageLoader(image_loader, nullptr);

    std::string err, warn;
    bool ok;
    const bool only_buffers = compressed(c);
    if (only_buffers) {
        const std::string j = buffers_only(c);
        ok = loader.LoadASCIIFromString(&t->model, &err, &warn, j.c_str(), static_cast<unsigned int>(j.size()), root);
    } else if (c->glb)
        ok = loader.LoadBinaryFromMemory(&t->model, &err, &warn, c->file,
                                         static_cast<unsigned int>(c->file_size), root);
    else
        ok = loader.LoadASCIIFromString(&t->model, &err, &warn, c->json,
                                        static_cast<unsigned int>(c->json_len), root);
    if (c->io_status != ELM_OK)
        return c->io_status;
    if (!ok)
        return elm_gltf_fail(c, ELM_ERR_PARSE, "tinygltf: %s", one_line(err.empty() ? "load failed" : err).c_str());
    if (t->model.buffers.size() != c->buffer_count)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "buffers: tinygltf loaded %zu buffers, the file declares %u",
                         t->model.buffers.size(), c->buffer_count);
    for (uint32_t i = 0; i < c->buffer_count; i++) {
        if (only_buffers && c->buffers[i].kind == GLTF_BUFFER_FALLBACK)
            continue;           // data stays NULL
        if (only_buffers && c->buffers[i].kind == GLTF_BUFFER_GLB) {
            c->buffers[i].data = c->bin;      // byte_length <= bin_len (gltf_doc.c)
            continue;
        }
        const std::vector<unsigned char> &d = t->model.buffers[i].data;
        if (d.size() != c->buffers[i].byte_length)
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "buffers[%u]: tinygltf loaded %zu bytes, byteLength is %llu",
                             i, d.size(), static_cast<unsigned long long>(c->buffers[i].byte_length));
        c->buffers[i].data = d.data();
    }
    c->tiny = t.release();
    return ELM_OK;
}

}  // namespace

extern "C" elm_status elm_gltf_tiny_load(gltf_ctx *c)
{
    try {
        return tiny_load(c);
    } catch (const std::bad_alloc &) {
        return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "tinygltf: out of memory");
    } catch (const std::exception &e) {
        return elm_gltf_fail(c, ELM_ERR_PARSE, "tinygltf: %s", e.what());
    } catch (...) {
        return elm_gltf_fail(c, ELM_ERR_PARSE, "tinygltf: unknown exception");
    }
}

extern "C" void elm_gltf_tiny_free(gltf_ctx *c)
{
    try {
        delete c->tiny;
    } catch (...) {
    }
    c->tiny = nullptr;
}

extern "C" elm_status elm_gltf_load(const elm_gltf_desc *desc, elm_scene **out_scene, elm_error *err)
{
    try {
        return elm_gltf_load_impl(desc, out_scene, err);
    } catch (...) {
        elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "%s: internal error", desc && desc->path ? desc->path : "glTF");
        return ELM_ERR_OUT_OF_MEMORY;
    }
}
