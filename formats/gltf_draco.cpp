// gltf_draco.cpp - KHR_draco_mesh_compression: the primitive extension's
// checks (document time) and the decoding of a primitive's Draco data with
// Debian's libdraco (C++ only here; every exception stops here).
//
// A decoded attribute or index accessor gets its bytes as an uncompressed
// one would hold them (count elements of its componentType and type,
// tightly packed, in gltf_accessor.decoded), so gltf_mesh.c reads them
// through the same code as any accessor. What the glTF declares (the
// accessors' counts) is checked against the limits and the memory budget
// before anything is decoded; what Draco decoded must then match it.
#include <draco/compression/decode.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <new>

#include "gltf_internal.h"

#define TRY(x) do { elm_status st_ = (x); if (st_ != ELM_OK) return st_; } while (0)

namespace {

// The accessor a semantic of the primitive's attributes names (checked by
// gltf_doc.c), or -1.
int64_t attribute_accessor(const gltf_prim *p, const json_value *sem)
{
    for (const json_value *v = p->attrs->child; v; v = v->next)
        if (v->key_len == sem->key_len && std::memcmp(v->key, sem->key, sem->key_len) == 0)
            return static_cast<int64_t>(v->number);
    return -1;
}

}  // namespace

extern "C" elm_status elm_gltf_draco_prim(gltf_ctx *c, const json_value *ext, const char *elem, gltf_prim *p)
{
    char e[192], q[200];
    std::snprintf(e, sizeof e, "%s.extensions.KHR_draco_mesh_compression", elem);
    const json_value *attrs;
    gltf_index_rule view_rule = {};         // C++17: no designated initialisers
    view_rule.required = 1;
    view_rule.count = c->view_count;
    view_rule.what = "bufferViews";
    TRY(elm_gltf_index(c, ext, "bufferView", e, view_rule, &p->draco_view));
    TRY(elm_gltf_obj(c, ext, "attributes", e, 1, &attrs));
    if (p->mode < 4)
        return ELM_OK;          // points and lines: skipped, never decoded
    if (p->mode != 4)
        return elm_gltf_fail(c, ELM_ERR_UNSUPPORTED, "%s: primitive mode %d (elm decodes Draco triangle lists, mode 4)",
                         e, p->mode);
    if (p->indices < 0)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: the primitive has no indices accessor (a Draco mesh's faces)", e);
    for (const json_value *v = attrs->child; v; v = v->next) {
        elm_gltf_quote(v->key, v->key_len, q, sizeof q);
        if (v->type != JSON_NUMBER || v->number != static_cast<double>(static_cast<uint32_t>(v->number)))
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: attributes.%s must be a Draco attribute id (an integer in [0, 2^32))",
                             e, q);
        int64_t ai = attribute_accessor(p, v);
        if (ai < 0)
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: attributes.%s is not an attribute of the primitive", e, q);
        const gltf_accessor *a = &c->accessors[ai];
        if (a->columns > 1 || a->sparse_count)
            return elm_gltf_fail(c, ELM_ERR_UNSUPPORTED, "%s: attributes.%s: accessors[%lld] is %s (elm decodes Draco into "
                             "plain SCALAR and VEC accessors)", e, q, static_cast<long long>(ai),
                             a->sparse_count ? "sparse" : a->type);
    }
    const gltf_accessor *ia = &c->accessors[p->indices];
    if (ia->sparse_count)
        return elm_gltf_fail(c, ELM_ERR_UNSUPPORTED, "%s: the indices accessor is sparse", e);
    if (ia->count % 3)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: the indices accessor's count %llu is not a multiple of 3 (Draco faces)",
                         e, static_cast<unsigned long long>(ia->count));
    p->draco_attrs = attrs;
    for (const json_value *v = attrs->child; v; v = v->next)
        c->accessors[attribute_accessor(p, v)].draco = 1;
    c->accessors[p->indices].draco = 1;
    return ELM_OK;
}

namespace {

// n values of ncomp components of att, converted as OutT, into out.
template <typename OutT>
bool convert(const draco::PointAttribute *att, uint32_t n, int ncomp, uint8_t *out)
{
    OutT tmp[4];
    for (uint32_t i = 0; i < n; i++) {
        if (!att->ConvertValue<OutT>(att->mapped_index(draco::PointIndex(i)), static_cast<int8_t>(ncomp), tmp))
            return false;
        std::memcpy(out + static_cast<size_t>(i) * ncomp * sizeof(OutT), tmp, ncomp * sizeof(OutT));
    }
    return true;
}

bool convert_any(const draco::PointAttribute *att, const gltf_accessor *a, uint32_t n, uint8_t *out)
{
    int k = static_cast<int>(a->ncomp);
    switch (a->ctype) {
    case GLTF_BYTE: return convert<int8_t>(att, n, k, out);
    case GLTF_UNSIGNED_BYTE: return convert<uint8_t>(att, n, k, out);
    case GLTF_SHORT: return convert<int16_t>(att, n, k, out);
    case GLTF_UNSIGNED_SHORT: return convert<uint16_t>(att, n, k, out);
    case GLTF_UNSIGNED_INT: return convert<uint32_t>(att, n, k, out);
    default: return convert<float>(att, n, k, out);
    }
}

// Frees what a failed decode attached, so that nothing half-decoded stays.
void drop(gltf_ctx *c, const gltf_prim *p)
{
    for (const json_value *v = p->draco_attrs->child; v; v = v->next) {
        gltf_accessor *a = &c->accessors[attribute_accessor(p, v)];
        std::free(a->decoded);
        a->decoded = nullptr;
    }
    std::free(c->accessors[p->indices].decoded);
    c->accessors[p->indices].decoded = nullptr;
}

uint8_t *alloc_decoded(gltf_ctx *c, gltf_accessor *a)
{
    a->decoded = static_cast<uint8_t *>(std::malloc(static_cast<size_t>(a->count * a->elem_size)));
    a->stride = a->elem_size;
    return a->decoded;
}

elm_status decode(gltf_ctx *c, const gltf_prim *p, const char *e)
{
    const gltf_view *v = &c->views[p->draco_view];
    const uint8_t *src = v->decoded ? v->decoded : c->buffers[v->buffer].data;
    if (!src)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: bufferViews[%lld] is not loaded", e,
                         static_cast<long long>(p->draco_view));
    if (!v->decoded)
        src += v->offset;
    gltf_accessor *ia = &c->accessors[p->indices];
    const uint64_t nv = p->vertex_count, ni = ia->count;

    // What the accessors declare, against the memory budget: the decoded
    // accessors, and about as much again for Draco's own mesh.
    uint64_t bytes = ni * ia->elem_size + ni * 4;
    for (const json_value *s = p->draco_attrs->child; s; s = s->next)
        bytes += 2 * nv * c->accessors[attribute_accessor(p, s)].elem_size;
    if (c->mem_bytes > c->lim.max_memory_bytes || bytes > c->lim.max_memory_bytes - c->mem_bytes)
        return elm_gltf_fail(c, ELM_ERR_LIMIT, "%s: decoding %llu vertices and %llu indices needs about %llu bytes, over the "
                         "memory budget of %llu bytes", e, static_cast<unsigned long long>(nv),
                         static_cast<unsigned long long>(ni), static_cast<unsigned long long>(bytes),
                         static_cast<unsigned long long>(c->lim.max_memory_bytes));

    draco::DecoderBuffer buf;
    buf.Init(reinterpret_cast<const char *>(src), static_cast<size_t>(v->length));
    draco::Decoder dec;
    auto res = dec.DecodeMeshFromBuffer(&buf);
    if (!res.ok())
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: bufferViews[%lld] does not decode as a Draco mesh (Draco: %s)", e,
                         static_cast<long long>(p->draco_view), res.status().error_msg());
    std::unique_ptr<draco::Mesh> mesh = std::move(res).value();
    if (!mesh)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: bufferViews[%lld] does not decode as a Draco mesh", e,
                         static_cast<long long>(p->draco_view));
    if (mesh->num_points() != nv || static_cast<uint64_t>(mesh->num_faces()) * 3 != ni)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: the Draco data holds %u points and %u faces, the accessors declare "
                         "%llu vertices and %llu indices", e, mesh->num_points(), mesh->num_faces(),
                         static_cast<unsigned long long>(nv), static_cast<unsigned long long>(ni));
    c->mem_bytes += bytes;

    char q[200];
    for (const json_value *s = p->draco_attrs->child; s; s = s->next) {
        elm_gltf_quote(s->key, s->key_len, q, sizeof q);
        int64_t ai = attribute_accessor(p, s);
        gltf_accessor *a = &c->accessors[ai];
        const draco::PointAttribute *att = mesh->GetAttributeByUniqueId(static_cast<uint32_t>(s->number));
        if (!att)
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: attributes.%s: the Draco data has no attribute %u", e, q,
                             static_cast<uint32_t>(s->number));
        if (att->num_components() != a->ncomp)
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: attributes.%s: Draco attribute %u has %d components, "
                             "accessors[%lld] is %s", e, q, static_cast<uint32_t>(s->number), att->num_components(),
                             static_cast<long long>(ai), a->type);
        if (att->is_mapping_identity() ? att->size() < nv : att->indices_map_size() < nv)
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: attributes.%s: Draco attribute %u maps fewer than %llu points",
                             e, q, static_cast<uint32_t>(s->number), static_cast<unsigned long long>(nv));
        std::free(a->decoded);
        if (!alloc_decoded(c, a))
            return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", e);
        if (!convert_any(att, a, static_cast<uint32_t>(nv), a->decoded))
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: attributes.%s: Draco attribute %u does not convert to "
                             "accessors[%lld]'s componentType %u", e, q, static_cast<uint32_t>(s->number),
                             static_cast<long long>(ai), a->ctype);
    }
    std::free(ia->decoded);
    if (!alloc_decoded(c, ia))
        return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", e);
    const uint32_t isize = ia->csize;
    const uint64_t imax = isize == 1 ? 0xff : isize == 2 ? 0xffff : 0xffffffffu;
    for (uint32_t f = 0; f < mesh->num_faces(); f++) {
        const draco::Mesh::Face &face = mesh->face(draco::FaceIndex(f));
        for (int k = 0; k < 3; k++) {
            uint32_t x = face[k].value();
            if (x >= nv || x > imax)
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: Draco face %u has point %u (%llu points; the indices "
                                 "accessor holds %u-byte values)", e, f, x, static_cast<unsigned long long>(nv), isize);
            uint8_t *o = ia->decoded + (static_cast<size_t>(f) * 3 + k) * isize;
            for (uint32_t b = 0; b < isize; b++)
                o[b] = static_cast<uint8_t>(x >> (8 * b));
        }
    }
    return ELM_OK;
}

}  // namespace

extern "C" elm_status elm_gltf_draco_decode(gltf_ctx *c, const gltf_prim *p, const char *elem)
{
    if (p->draco_view < 0 || !p->draco_attrs || c->accessors[p->indices].decoded)
        return ELM_OK;
    char e[192];
    std::snprintf(e, sizeof e, "%s.extensions.KHR_draco_mesh_compression", elem);
    elm_status st;
    try {
        st = decode(c, p, e);
    } catch (const std::bad_alloc &) {
        st = elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory while decoding the Draco data", e);
    } catch (...) {
        st = elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: the Draco decoder failed", e);
    }
    if (st != ELM_OK)
        drop(c, p);
    return st;
}
