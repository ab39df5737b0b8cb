/* gltf_objects.c - the glTF document's materials, textures, samplers,
 * images, cameras, lights, skins, nodes and scenes: read and checked into
 * plain structs (gltf_internal.h) before any buffer is loaded. */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gltf_internal.h"

#define TRY(x) do { elm_status st_ = (x); if (st_ != ELM_OK) return st_; } while (0)

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* ------------------------------------------------------------ materials */

static void identity2x3(float t[6])
{
    t[0] = 1; t[1] = 0; t[2] = 0; t[3] = 1; t[4] = 0; t[5] = 0;
}

/* textureInfo at parent[key] (elem names parent). */
static elm_status load_texinfo(gltf_ctx *c, const json_value *parent, const char *key,
                               const char *elem, elm_texture_ref *out)
{
    const json_value *ti, *ext, *tt;
    char e[192], e2[256];
    int64_t index;
    uint64_t texcoord;
    out->texture = -1;
    out->texcoord = 0;
    identity2x3(out->transform);
    TRY(elm_gltf_obj(c, parent, key, elem, 0, &ti));
    if (!ti)
        return ELM_OK;
    snprintf(e, sizeof e, "%s.%s", elem, key);
    TRY(elm_gltf_index(c, ti, "index", e,
                       (gltf_index_rule){ .required = 1, .count = c->texture_count, .what = "textures" }, &index));
    TRY(elm_gltf_uint(c, ti, "texCoord", e, (gltf_uint_rule){ 0 }, &texcoord, NULL));
    TRY(elm_gltf_obj(c, ti, "extensions", e, 0, &ext));
    tt = NULL;
    if (ext) {
        snprintf(e2, sizeof e2, "%s.extensions", e);
        TRY(elm_gltf_obj(c, ext, "KHR_texture_transform", e2, 0, &tt));
    }
    if (tt) {
        double off[2] = { 0, 0 }, scale[2] = { 1, 1 }, rot = 0;
        int has_tc;
        uint64_t tc;
        snprintf(e2, sizeof e2, "%s.extensions.KHR_texture_transform", e);
        TRY(elm_gltf_nums(c, tt, "offset", e2, 2, off, NULL));
        TRY(elm_gltf_nums(c, tt, "scale", e2, 2, scale, NULL));
        TRY(elm_gltf_num(c, tt, "rotation", e2, (gltf_num_rule){ 0 }, &rot, NULL));
        TRY(elm_gltf_uint(c, tt, "texCoord", e2, (gltf_uint_rule){ 0 }, &tc, &has_tc));
        if (has_tc)
            texcoord = tc;
        /* uv' = T * R * S * uv (the extension's reference): R rotates the
         * UVs counter-clockwise by rot with v pointing down. */
        double cr = cos(rot), sr = sin(rot);
        double m[6] = { cr * scale[0], -sr * scale[0], sr * scale[1], cr * scale[1], off[0], off[1] };
        for (int k = 0; k < 6; k++) {
            out->transform[k] = (float)m[k];
            if (!isfinite(out->transform[k]))
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: the transform is not finite", e2);
        }
    }
    if (texcoord > 1)
        return elm_gltf_fail(c, ELM_ERR_UNSUPPORTED, "%s: texCoord %llu (TEXCOORD_%llu) is not supported (elm reads TEXCOORD_0 and TEXCOORD_1)",
                         e, (unsigned long long)texcoord, (unsigned long long)texcoord);
    out->texture = (int32_t)index;
    out->texcoord = (uint32_t)texcoord;
    return ELM_OK;
}

static elm_status load_materials(gltf_ctx *c)
{
    const json_value *arr = elm_gltf_top(c, "materials");
    if (!c->material_count)
        return ELM_OK;
    c->materials = calloc(c->material_count, sizeof *c->materials);
    if (!c->materials)
        return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "materials: out of memory");
    uint32_t i = 0;
    char elem[64], e2[128];
    for (const json_value *o = arr->child; o; o = o->next, i++) {
        elm_material *m = &c->materials[i];
        const json_value *pbr, *ext, *es;
        const char *mode = NULL;
        size_t ml = 0;
        double base[4] = { 1, 1, 1, 1 }, emis[3] = { 0, 0, 0 }, cutoff, strength = 1;
        snprintf(elem, sizeof elem, "materials[%u]", i);
        m->name = "";
        TRY(elm_gltf_str(c, o, "name", elem, 0, &m->name, NULL));
        TRY(elm_gltf_obj(c, o, "pbrMetallicRoughness", elem, 0, &pbr));
        snprintf(e2, sizeof e2, "%s.pbrMetallicRoughness", elem);
        m->base_color_texture.texture = -1;
        identity2x3(m->base_color_texture.transform);
        m->metallic = 1;
        m->roughness = 1;
        m->normal_scale = 1;
        m->occlusion_strength = 1;
        m->metallic_roughness_texture.texture = -1;
        m->normal_texture.texture = -1;
        m->occlusion_texture.texture = -1;
        identity2x3(m->metallic_roughness_texture.transform);
        identity2x3(m->normal_texture.transform);
        identity2x3(m->occlusion_texture.transform);
        if (pbr) {
            double metal = 1, rough = 1;
            TRY(elm_gltf_nums(c, pbr, "baseColorFactor", e2, 4, base, NULL));
            TRY(load_texinfo(c, pbr, "baseColorTexture", e2, &m->base_color_texture));
            TRY(elm_gltf_num(c, pbr, "metallicFactor", e2, (gltf_num_rule){ .range = GLTF_RANGE_UNIT, .dflt = 1 },
                             &metal, NULL));
            TRY(elm_gltf_num(c, pbr, "roughnessFactor", e2, (gltf_num_rule){ .range = GLTF_RANGE_UNIT, .dflt = 1 },
                             &rough, NULL));
            TRY(load_texinfo(c, pbr, "metallicRoughnessTexture", e2, &m->metallic_roughness_texture));
            m->metallic = (float)metal;
            m->roughness = (float)rough;
        }
        TRY(elm_gltf_nums(c, o, "emissiveFactor", elem, 3, emis, NULL));
        TRY(load_texinfo(c, o, "emissiveTexture", elem, &m->emissive_texture));
        TRY(load_texinfo(c, o, "normalTexture", elem, &m->normal_texture));
        TRY(load_texinfo(c, o, "occlusionTexture", elem, &m->occlusion_texture));
        {
            /* normalTextureInfo.scale, occlusionTextureInfo.strength */
            const json_value *nt, *ot;
            double scale = 1, occl = 1;
            TRY(elm_gltf_obj(c, o, "normalTexture", elem, 0, &nt));
            if (nt) {
                snprintf(e2, sizeof e2, "%s.normalTexture", elem);
                TRY(elm_gltf_num(c, nt, "scale", e2, (gltf_num_rule){ .range = GLTF_RANGE_FLOAT, .dflt = 1 }, &scale,
                                 NULL));
            }
            TRY(elm_gltf_obj(c, o, "occlusionTexture", elem, 0, &ot));
            if (ot) {
                snprintf(e2, sizeof e2, "%s.occlusionTexture", elem);
                TRY(elm_gltf_num(c, ot, "strength", e2, (gltf_num_rule){ .range = GLTF_RANGE_UNIT, .dflt = 1 }, &occl,
                                 NULL));
            }
            m->normal_scale = (float)scale;
            m->occlusion_strength = (float)occl;
        }
        TRY(elm_gltf_str(c, o, "alphaMode", elem, 0, &mode, &ml));
        m->alpha_mode = ELM_ALPHA_OPAQUE;
        if (mode) {
            if (strcmp(mode, "MASK") == 0)
                m->alpha_mode = ELM_ALPHA_MASK;
            else if (strcmp(mode, "BLEND") == 0)
                m->alpha_mode = ELM_ALPHA_BLEND;
            else if (strcmp(mode, "OPAQUE") != 0)
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: alphaMode must be OPAQUE, MASK or BLEND", elem);
        }
        TRY(elm_gltf_num(c, o, "alphaCutoff", elem, (gltf_num_rule){ .range = GLTF_RANGE_NONNEG, .dflt = 0.5 }, &cutoff,
                         NULL));
        TRY(elm_gltf_bool(c, o, "doubleSided", elem, 0, &m->double_sided));
        TRY(elm_gltf_obj(c, o, "extensions", elem, 0, &ext));
        if (ext) {
            snprintf(e2, sizeof e2, "%s.extensions", elem);
            TRY(elm_gltf_obj(c, ext, "KHR_materials_emissive_strength", e2, 0, &es));
            if (es) {
                snprintf(e2, sizeof e2, "%s.extensions.KHR_materials_emissive_strength", elem);
                TRY(elm_gltf_num(c, es, "emissiveStrength", e2,
                                 (gltf_num_rule){ .range = GLTF_RANGE_NONNEG, .dflt = 1 }, &strength, NULL));
            }
        }
        for (int k = 0; k < 4; k++) {
            if (base[k] < 0)
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: baseColorFactor[%d] = %g is negative", elem, k, base[k]);
            m->base_color[k] = (float)base[k];
        }
        for (int k = 0; k < 3; k++) {
            if (emis[k] < 0)
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: emissiveFactor[%d] = %g is negative", elem, k, emis[k]);
            m->emissive[k] = (float)(emis[k] * strength);
            if (!isfinite(m->emissive[k]))
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: emissiveFactor * emissiveStrength is not finite", elem);
        }
        m->alpha_cutoff = (float)cutoff;
        if (!isfinite(m->alpha_cutoff) || !isfinite(m->base_color[0] + m->base_color[1] + m->base_color[2] + m->base_color[3]))
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: a factor is out of float range", elem);
    }
    return ELM_OK;
}

/* ------------------------------------------------------------ textures, samplers, images */

static elm_status load_textures(gltf_ctx *c)
{
    const json_value *arr = elm_gltf_top(c, "textures");
    if (!c->texture_count)
        return ELM_OK;
    c->textures = calloc(c->texture_count, sizeof *c->textures);
    if (!c->textures)
        return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "textures: out of memory");
    uint32_t i = 0;
    char elem[64];
    for (const json_value *o = arr->child; o; o = o->next, i++) {
        gltf_texture *t = &c->textures[i];
        snprintf(elem, sizeof elem, "textures[%u]", i);
        t->scene_texture = -1;
        TRY(elm_gltf_index(c, o, "source", elem, (gltf_index_rule){ .count = c->image_count, .what = "images" },
                           &t->source));
        TRY(elm_gltf_index(c, o, "sampler", elem, (gltf_index_rule){ .count = c->sampler_count, .what = "samplers" },
                           &t->sampler));
    }
    return ELM_OK;
}

static elm_status load_samplers(gltf_ctx *c)
{
    const json_value *arr = elm_gltf_top(c, "samplers");
    if (!c->sampler_count)
        return ELM_OK;
    c->samplers = calloc(c->sampler_count, sizeof *c->samplers);
    if (!c->samplers)
        return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "samplers: out of memory");
    uint32_t i = 0;
    char elem[64];
    for (const json_value *o = arr->child; o; o = o->next, i++) {
        elm_texture *s = &c->samplers[i];
        uint64_t mag, min, ws, wt;
        int has_mag, has_min;
        snprintf(elem, sizeof elem, "samplers[%u]", i);
        TRY(elm_gltf_uint(c, o, "magFilter", elem, (gltf_uint_rule){ 0 }, &mag, &has_mag));
        TRY(elm_gltf_uint(c, o, "minFilter", elem, (gltf_uint_rule){ 0 }, &min, &has_min));
        TRY(elm_gltf_uint(c, o, "wrapS", elem, (gltf_uint_rule){ .dflt = 10497 }, &ws, NULL));
        TRY(elm_gltf_uint(c, o, "wrapT", elem, (gltf_uint_rule){ .dflt = 10497 }, &wt, NULL));
        s->mag_filter = ELM_FILTER_DEFAULT;
        if (has_mag) {
            if (mag == 9728) s->mag_filter = ELM_FILTER_NEAREST;
            else if (mag == 9729) s->mag_filter = ELM_FILTER_LINEAR;
            else return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: magFilter %llu must be 9728 or 9729", elem, (unsigned long long)mag);
        }
        s->min_filter = ELM_FILTER_DEFAULT;
        if (has_min) {
            if (min == 9728) s->min_filter = ELM_FILTER_NEAREST;
            else if (min == 9729) s->min_filter = ELM_FILTER_LINEAR;
            else if (min >= 9984 && min <= 9987) s->min_filter = (elm_filter)(ELM_FILTER_NEAREST_MIPMAP_NEAREST + (min - 9984));
            else return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: minFilter %llu must be 9728, 9729 or 9984..9987", elem, (unsigned long long)min);
        }
        uint64_t w[2] = { ws, wt };
        elm_wrap *out[2] = { &s->wrap_s, &s->wrap_t };
        for (int k = 0; k < 2; k++) {
            if (w[k] == 10497) *out[k] = ELM_WRAP_REPEAT;
            else if (w[k] == 33071) *out[k] = ELM_WRAP_CLAMP;
            else if (w[k] == 33648) *out[k] = ELM_WRAP_MIRROR;
            else return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: %s %llu must be 10497, 33071 or 33648",
                                  elem, k ? "wrapT" : "wrapS", (unsigned long long)w[k]);
        }
    }
    return ELM_OK;
}

/* tinygltf decodes these image data: URIs itself and fails the whole load
 * on a bad payload, so they are checked for every image. */
static int tiny_image_data_uri(const char *uri, size_t len, size_t *payload)
{
    static const char *const p[] = { "data:image/jpeg;base64,", "data:image/png;base64,",
                                     "data:image/bmp;base64,", "data:image/gif;base64,",
                                     "data:application/octet-stream;base64,", "data:text/plain;base64,",
                                     "data:application/gltf-buffer;base64,", NULL };
    for (int i = 0; p[i]; i++) {
        size_t n = strlen(p[i]);
        if (len >= n && memcmp(uri, p[i], n) == 0) {
            *payload = n;
            return 1;
        }
    }
    return 0;
}

static elm_status load_images(gltf_ctx *c)
{
    const json_value *arr = elm_gltf_top(c, "images");
    if (!c->image_count)
        return ELM_OK;
    c->images = calloc(c->image_count, sizeof *c->images);
    if (!c->images)
        return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "images: out of memory");
    uint32_t i = 0;
    char elem[64], q[256];
    for (const json_value *o = arr->child; o; o = o->next, i++) {
        gltf_image *im = &c->images[i];
        const char *mime = NULL;
        snprintf(elem, sizeof elem, "images[%u]", i);
        im->scene_image = -1;
        TRY(elm_gltf_str(c, o, "uri", elem, 0, &im->uri, &im->uri_len));
        TRY(elm_gltf_index(c, o, "bufferView", elem, (gltf_index_rule){ .count = c->view_count, .what = "bufferViews" },
                           &im->view));
        TRY(elm_gltf_str(c, o, "mimeType", elem, 0, &mime, NULL));
        if (!im->uri == (im->view < 0))
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: exactly one of uri and bufferView must be given", elem);
        if (!im->uri)
            continue;
        size_t pl;
        if (im->uri_len >= 5 && memcmp(im->uri, "data:", 5) == 0) {
            if (tiny_image_data_uri(im->uri, im->uri_len, &pl)) {
                const char *s = im->uri + pl;
                size_t n = im->uri_len - pl;
                while (n && s[n - 1] == '=')
                    n--;
                int ok = n > 1 && n % 4 != 1;
                for (size_t k = 0; ok && k < n; k++) {
                    unsigned char ch = (unsigned char)s[k];
                    ok = (ch >= 'A' && ch <= 'Z') || (ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9') || ch == '+' || ch == '/';
                }
                if (!ok)
                    return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: the data URI is empty or not valid base64", elem);
            }
            continue;
        }
        const char *why = NULL;
        im->rel = elm_gltf_uri_to_rel(im->uri, im->uri_len, &why);
        if (!im->rel)
            return elm_gltf_fail(c, strcmp(why, "out of memory") ? ELM_ERR_INVALID_SCENE : ELM_ERR_OUT_OF_MEMORY,
                             "%s: uri '%s' %s", elem, elm_gltf_quote(im->uri, im->uri_len, q, sizeof q), why);
    }
    return ELM_OK;
}

/* ------------------------------------------------------------ cameras, lights */

static elm_status load_cameras(gltf_ctx *c)
{
    const json_value *arr = elm_gltf_top(c, "cameras");
    if (!c->camera_count)
        return ELM_OK;
    c->cameras = calloc(c->camera_count, sizeof *c->cameras);
    if (!c->cameras)
        return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "cameras: out of memory");
    uint32_t i = 0;
    char elem[64], e2[96];
    for (const json_value *o = arr->child; o; o = o->next, i++) {
        gltf_camera *cam = &c->cameras[i];
        const char *type = NULL;
        const json_value *p;
        snprintf(elem, sizeof elem, "cameras[%u]", i);
        TRY(elm_gltf_str(c, o, "name", elem, 0, &cam->name, NULL));
        TRY(elm_gltf_str(c, o, "type", elem, 1, &type, NULL));
        if (strcmp(type, "perspective") == 0) {
            int has;
            TRY(elm_gltf_obj(c, o, "perspective", elem, 1, &p));
            snprintf(e2, sizeof e2, "%s.perspective", elem);
            if (!elm_json_get(p, "yfov") || !elm_json_get(p, "znear"))
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: yfov and znear are required", e2);
            TRY(elm_gltf_num(c, p, "yfov", e2, (gltf_num_rule){ 0 }, &cam->yfov, NULL));
            TRY(elm_gltf_num(c, p, "znear", e2, (gltf_num_rule){ 0 }, &cam->znear, NULL));
            TRY(elm_gltf_num(c, p, "zfar", e2, (gltf_num_rule){ 0 }, &cam->zfar, &has));
            TRY(elm_gltf_num(c, p, "aspectRatio", e2, (gltf_num_rule){ 0 }, &cam->aspect, NULL));
            if (!(cam->yfov > 0 && cam->yfov < M_PI))
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: yfov %g must be in (0, pi)", e2, cam->yfov);
            if (!(cam->znear > 0))
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: znear %g must be > 0", e2, cam->znear);
            if (has && !(cam->zfar > cam->znear))
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: zfar %g must be greater than znear %g", e2, cam->zfar, cam->znear);
            if (cam->aspect < 0 || (elm_json_get(p, "aspectRatio") && cam->aspect == 0))
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: aspectRatio %g must be > 0", e2, cam->aspect);
        } else if (strcmp(type, "orthographic") == 0) {
            cam->orthographic = 1;
            TRY(elm_gltf_obj(c, o, "orthographic", elem, 1, &p));
            snprintf(e2, sizeof e2, "%s.orthographic", elem);
            if (!elm_json_get(p, "xmag") || !elm_json_get(p, "ymag") || !elm_json_get(p, "znear") || !elm_json_get(p, "zfar"))
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: xmag, ymag, znear and zfar are required", e2);
            TRY(elm_gltf_num(c, p, "xmag", e2, (gltf_num_rule){ 0 }, &cam->xmag, NULL));
            TRY(elm_gltf_num(c, p, "ymag", e2, (gltf_num_rule){ 0 }, &cam->ymag, NULL));
            TRY(elm_gltf_num(c, p, "znear", e2, (gltf_num_rule){ 0 }, &cam->znear, NULL));
            TRY(elm_gltf_num(c, p, "zfar", e2, (gltf_num_rule){ 0 }, &cam->zfar, NULL));
            if (cam->xmag == 0 || cam->ymag == 0)
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: xmag and ymag must not be zero", e2);
            if (!(cam->znear >= 0) || !(cam->zfar > cam->znear))
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: need 0 <= znear < zfar (got %g, %g)", e2, cam->znear, cam->zfar);
        } else {
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: type must be \"perspective\" or \"orthographic\"", elem);
        }
    }
    return ELM_OK;
}

static elm_status load_lights(gltf_ctx *c)
{
    if (!c->light_count)
        return ELM_OK;
    const json_value *arr = elm_json_get(elm_json_get(elm_json_get(c->top, "extensions"), "KHR_lights_punctual"), "lights");
    c->lights = calloc(c->light_count, sizeof *c->lights);
    if (!c->lights)
        return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "KHR_lights_punctual: out of memory");
    uint32_t i = 0;
    char elem[64], e2[96];
    for (const json_value *o = arr->child; o; o = o->next, i++) {
        gltf_light *l = &c->lights[i];
        const char *type = NULL;
        double color[3] = { 1, 1, 1 }, intensity, range, inner = 0, outer = M_PI / 4;
        int has_range;
        snprintf(elem, sizeof elem, "KHR_lights_punctual.lights[%u]", i);
        TRY(elm_gltf_str(c, o, "name", elem, 0, &l->name, NULL));
        TRY(elm_gltf_str(c, o, "type", elem, 1, &type, NULL));
        TRY(elm_gltf_nums(c, o, "color", elem, 3, color, NULL));
        TRY(elm_gltf_num(c, o, "intensity", elem, (gltf_num_rule){ .range = GLTF_RANGE_NONNEG, .dflt = 1 }, &intensity,
                         NULL));
        TRY(elm_gltf_num(c, o, "range", elem, (gltf_num_rule){ 0 }, &range, &has_range));
        if (has_range && !(range > 0))
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: range %g must be > 0", elem, range);
        for (int k = 0; k < 3; k++)
            if (color[k] < 0)
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: color[%d] = %g is negative", elem, k, color[k]);
        if (strcmp(type, "point") == 0) {
            l->type = ELM_LIGHT_POINT;
        } else if (strcmp(type, "directional") == 0) {
            l->type = ELM_LIGHT_DIRECTIONAL;
        } else if (strcmp(type, "spot") == 0) {
            const json_value *spot;
            l->type = ELM_LIGHT_SPOT;
            TRY(elm_gltf_obj(c, o, "spot", elem, 1, &spot));
            snprintf(e2, sizeof e2, "%s.spot", elem);
            TRY(elm_gltf_num(c, spot, "innerConeAngle", e2, (gltf_num_rule){ 0 }, &inner, NULL));
            TRY(elm_gltf_num(c, spot, "outerConeAngle", e2, (gltf_num_rule){ .dflt = M_PI / 4 }, &outer, NULL));
            if (!(outer > 0 && outer <= M_PI / 2))
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: outerConeAngle %g must be in (0, pi/2]", e2, outer);
            if (!(inner >= 0 && inner <= outer))
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: innerConeAngle %g must be in [0, outerConeAngle %g]", e2, inner, outer);
        } else {
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: type must be \"point\", \"spot\" or \"directional\"", elem);
        }
        for (int k = 0; k < 3; k++)
            l->color[k] = (float)color[k];
        l->intensity = (float)intensity;
        l->range = has_range ? (float)range : 0.0f;
        l->inner = (float)inner;
        l->outer = (float)outer;
        if (l->outer > (float)(M_PI / 2))
            l->outer = (float)(M_PI / 2);   /* float rounding of pi/2 */
        if (!isfinite(l->intensity) || !isfinite(l->range) || !isfinite(l->color[0] + l->color[1] + l->color[2]))
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: a value is out of float range", elem);
    }
    return ELM_OK;
}

/* ------------------------------------------------------------ skins */

static elm_status load_skins(gltf_ctx *c)
{
    const json_value *arr = elm_gltf_top(c, "skins");
    uint32_t i = 0;
    char elem[64];
    for (const json_value *o = arr ? arr->child : NULL; o; o = o->next, i++) {
        const json_value *joints;
        int64_t ibm, skel;
        snprintf(elem, sizeof elem, "skins[%u]", i);
        TRY(elm_gltf_arr(c, o, "joints", elem, 1, 1, &joints));
        size_t k = 0;
        for (const json_value *j = joints->child; j; j = j->next, k++) {
            uint32_t n;
            TRY(elm_gltf_index_value(c, j, elem, "joints", k,
                                     (gltf_index_rule){ .count = c->node_count, .what = "nodes" }, &n));
        }
        TRY(elm_gltf_index(c, o, "inverseBindMatrices", elem,
                           (gltf_index_rule){ .count = c->accessor_count, .what = "accessors" }, &ibm));
        TRY(elm_gltf_index(c, o, "skeleton", elem, (gltf_index_rule){ .count = c->node_count, .what = "nodes" },
                           &skel));
    }
    return ELM_OK;
}

/* ------------------------------------------------------------ nodes, scenes */

static elm_status load_instancing(gltf_ctx *c, const json_value *ext, const char *elem, gltf_node *n)
{
    const json_value *attrs;
    char e2[128];
    snprintf(e2, sizeof e2, "%s.extensions.EXT_mesh_gpu_instancing", elem);
    TRY(elm_gltf_obj(c, ext, "attributes", e2, 1, &attrs));
    snprintf(e2, sizeof e2, "%s.extensions.EXT_mesh_gpu_instancing.attributes", elem);
    TRY(elm_gltf_index(c, attrs, "TRANSLATION", e2,
                       (gltf_index_rule){ .count = c->accessor_count, .what = "accessors" }, &n->inst_t));
    TRY(elm_gltf_index(c, attrs, "ROTATION", e2, (gltf_index_rule){ .count = c->accessor_count, .what = "accessors" },
                       &n->inst_r));
    TRY(elm_gltf_index(c, attrs, "SCALE", e2, (gltf_index_rule){ .count = c->accessor_count, .what = "accessors" },
                       &n->inst_s));
    int64_t idx[3] = { n->inst_t, n->inst_r, n->inst_s };
    const char *names[3] = { "TRANSLATION", "ROTATION", "SCALE" };
    uint64_t count = 0;
    for (int k = 0; k < 3; k++) {
        if (idx[k] < 0)
            continue;
        const gltf_accessor *a = &c->accessors[idx[k]];
        int ok;
        if (k == 1)
            ok = strcmp(a->type, "VEC4") == 0 &&
                 (a->ctype == GLTF_FLOAT || (a->normalized && (a->ctype == GLTF_BYTE || a->ctype == GLTF_SHORT)));
        else
            ok = strcmp(a->type, "VEC3") == 0 && a->ctype == GLTF_FLOAT;
        if (!ok)
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: %s accessors[%lld] has the wrong type (%s, componentType %u)",
                             e2, names[k], (long long)idx[k], a->type, a->ctype);
        if (count && a->count != count)
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: %s has count %llu, the other attributes %llu",
                             e2, names[k], (unsigned long long)a->count, (unsigned long long)count);
        count = a->count;
    }
    if (!count)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: needs at least one of TRANSLATION, ROTATION, SCALE", e2);
    n->instanced = 1;
    n->inst_count = count;
    return ELM_OK;
}


/* A node's matrix, translation, rotation and scale as node_transform_check
 * takes them. */
typedef struct node_trs {
    const double *m, *t;        /* 16, 3 */
    double *r;                  /* 4, normalised in place */
    const double *s;            /* 3 */
    int has_m, has_t, has_r, has_s;     /* the node gives it */
} node_trs;

/* A node's matrix / translation / rotation / scale, as glTF means them
 * (32-bit floats; rotation a unit quaternion). Refused, with the node and
 * the value named: a number beyond the float range (+-3.4e38: it cannot be
 * meant, and a 1e39 quaternion component used to be normalised silently,
 * turning a light somewhere else), and a rotation too short to have a
 * direction. Rotations within 1e-3 of unit length (what exporters write
 * with 4 to 7 digits) are normalised silently, others with a warning. */
static elm_status node_transform_check(gltf_ctx *c, const gltf_node *n, const char *elem, const node_trs *x)
{
    const double *m = x->m, *t = x->t, *s = x->s;
    double *r = x->r;
    const int has_m = x->has_m, has_t = x->has_t, has_r = x->has_r, has_s = x->has_s;
    char q[200], who[260];
    if (n->name)
        snprintf(who, sizeof who, "%s ('%s')", elem, elm_gltf_quote(n->name, strlen(n->name), q, sizeof q));
    else
        snprintf(who, sizeof who, "%s", elem);
    const struct { const char *key; const double *v; int n, has; } f[4] = {
        { "matrix", m, 16, has_m }, { "translation", t, 3, has_t }, { "rotation", r, 4, has_r }, { "scale", s, 3, has_s },
    };
    for (int k = 0; k < 4; k++)
        for (int e = 0; f[k].has && e < f[k].n; e++)
            if (!(fabs(f[k].v[e]) <= FLT_MAX))
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: %s[%d] = %g is beyond the 32-bit float range of glTF "
                                 "(+-3.4e38)", who, f[k].key, e, f[k].v[e]);
    if (!has_r || has_m)
        return ELM_OK;
    double len = sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + r[3] * r[3]);
    if (!(len >= 1e-6))
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: rotation [%g, %g, %g, %g] is not a unit quaternion (length %g: "
                         "no rotation can be meant)", who, r[0], r[1], r[2], r[3], len);
    if (fabs(len - 1) > 1e-3)
        elm_gltf_log(c, 1, "%s: rotation [%g, %g, %g, %g] has length %g, not 1: normalised", who, r[0], r[1], r[2], r[3], len);
    for (int e = 0; e < 4; e++)
        r[e] /= len;
    return ELM_OK;
}

static elm_status load_nodes(gltf_ctx *c)
{
    const json_value *arr = elm_gltf_top(c, "nodes");
    if (!c->node_count)
        return ELM_OK;
    c->nodes = calloc(c->node_count, sizeof *c->nodes);
    if (!c->nodes)
        return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "nodes: out of memory");
    for (uint32_t i = 0; i < c->node_count; i++)
        c->nodes[i].parent = -1;
    uint32_t i = 0;
    char elem[64], e2[128];
    for (const json_value *o = arr->child; o; o = o->next, i++) {
        gltf_node *n = &c->nodes[i];
        const json_value *children, *ext;
        snprintf(elem, sizeof elem, "nodes[%u]", i);
        n->inst_t = n->inst_r = n->inst_s = -1;
        TRY(elm_gltf_str(c, o, "name", elem, 0, &n->name, NULL));
        TRY(elm_gltf_index(c, o, "mesh", elem, (gltf_index_rule){ .count = c->mesh_count, .what = "meshes" },
                           &n->mesh));
        TRY(elm_gltf_index(c, o, "camera", elem, (gltf_index_rule){ .count = c->camera_count, .what = "cameras" },
                           &n->camera));
        TRY(elm_gltf_index(c, o, "skin", elem, (gltf_index_rule){ .count = c->skin_count, .what = "skins" }, &n->skin));
        double m[16], t[3] = { 0, 0, 0 }, r[4] = { 0, 0, 0, 1 }, s[3] = { 1, 1, 1 };
        int has_m, has_t, has_r, has_s;
        TRY(elm_gltf_nums(c, o, "matrix", elem, 16, m, &has_m));
        TRY(elm_gltf_nums(c, o, "translation", elem, 3, t, &has_t));
        TRY(elm_gltf_nums(c, o, "rotation", elem, 4, r, &has_r));
        TRY(elm_gltf_nums(c, o, "scale", elem, 3, s, &has_s));
        TRY(node_transform_check(c, n, elem, &(node_trs){ .m = m, .t = t, .r = r, .s = s, .has_m = has_m,
                                                          .has_t = has_t, .has_r = has_r, .has_s = has_s }));
        if (has_m) {
            if (has_t || has_r || has_s)
                elm_gltf_log(c, 1, "%s: both matrix and translation/rotation/scale given; using matrix", elem);
            if (fabs(m[3]) > 1e-9 || fabs(m[7]) > 1e-9 || fabs(m[11]) > 1e-9 || fabs(m[15] - 1) > 1e-9)
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: matrix is not affine (last row must be 0, 0, 0, 1)", elem);
            memcpy(n->local, m, sizeof m);
            n->local[3] = n->local[7] = n->local[11] = 0;
            n->local[15] = 1;
        } else {
            elm_mat4_from_trs(t, r, s, n->local);
        }
        for (int k = 0; k < 16; k++)
            if (!isfinite(n->local[k]))
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: the local transform is not finite", elem);
        TRY(elm_gltf_arr(c, o, "children", elem, 0, 0, &children));
        if (children && children->count) {
            n->children = malloc(children->count * sizeof *n->children);
            if (!n->children)
                return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", elem);
            size_t k = 0;
            for (const json_value *ch = children->child; ch; ch = ch->next, k++) {
                uint32_t ci;
                TRY(elm_gltf_index_value(c, ch, elem, "children", k,
                                         (gltf_index_rule){ .count = c->node_count, .what = "nodes" }, &ci));
                if (ci == i)
                    return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: is its own child (a cycle in the node hierarchy)", elem);
                if (c->nodes[ci].parent >= 0)
                    return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "nodes[%u]: has two parents (nodes[%lld] and nodes[%u])",
                                     ci, (long long)c->nodes[ci].parent, i);
                c->nodes[ci].parent = i;
                n->children[k] = ci;
            }
            n->child_count = (uint32_t)children->count;
        }
        TRY(elm_gltf_obj(c, o, "extensions", elem, 0, &ext));
        if (ext) {
            const json_value *lp, *inst;
            snprintf(e2, sizeof e2, "%s.extensions", elem);
            TRY(elm_gltf_obj(c, ext, "KHR_lights_punctual", e2, 0, &lp));
            n->light = -1;
            if (lp) {
                snprintf(e2, sizeof e2, "%s.extensions.KHR_lights_punctual", elem);
                TRY(elm_gltf_index(c, lp, "light", e2,
                                   (gltf_index_rule){ .required = 1, .count = c->light_count, .what = "lights" },
                                   &n->light));
            }
            snprintf(e2, sizeof e2, "%s.extensions", elem);
            TRY(elm_gltf_obj(c, ext, "EXT_mesh_gpu_instancing", e2, 0, &inst));
            if (inst)
                TRY(load_instancing(c, inst, elem, n));
        } else {
            n->light = -1;
        }
    }
    /* Cycles: every node reached from a root is fine; walk up from each
     * node, marking (1 = on the current walk, 2 = known to end at a root). */
    uint8_t *state = calloc(c->node_count, 1);
    if (!state)
        return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "nodes: out of memory");
    for (uint32_t s = 0; s < c->node_count; s++) {
        int64_t k = s;
        while (k >= 0 && state[k] == 0) {
            state[k] = 1;
            k = c->nodes[k].parent;
        }
        if (k >= 0 && state[k] == 1) {
            free(state);
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "nodes[%lld]: is part of a cycle in the node hierarchy", (long long)k);
        }
        for (k = s; k >= 0 && state[k] == 1; k = c->nodes[k].parent)
            state[k] = 2;
    }
    free(state);
    return ELM_OK;
}

static elm_status load_scenes(gltf_ctx *c)
{
    const json_value *arr = elm_gltf_top(c, "scenes");
    if (elm_json_get(c->top, "scene") && !c->scene_count)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "scene: names a default scene, but the file has no scenes (no scene to load)");
    TRY(elm_gltf_index(c, c->top, "scene", NULL, (gltf_index_rule){ .count = c->scene_count, .what = "scenes" },
                       &c->default_scene));
    if (!c->scene_count)
        return ELM_OK;
    c->scenes = calloc(c->scene_count, sizeof *c->scenes);
    uint8_t *seen = calloc(c->node_count ? c->node_count : 1, 1);
    if (!c->scenes || !seen) {
        free(seen);
        return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "scenes: out of memory");
    }
    uint32_t i = 0;
    char elem[64];
    elm_status st = ELM_OK;
    for (const json_value *o = arr->child; o && st == ELM_OK; o = o->next, i++) {
        gltf_scene_def *s = &c->scenes[i];
        const json_value *nodes;
        snprintf(elem, sizeof elem, "scenes[%u]", i);
        st = elm_gltf_arr(c, o, "nodes", elem, 0, 0, &nodes);
        if (st != ELM_OK || !nodes || !nodes->count)
            continue;
        s->nodes = malloc(nodes->count * sizeof *s->nodes);
        if (!s->nodes) {
            st = elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", elem);
            break;
        }
        memset(seen, 0, c->node_count);
        size_t k = 0;
        for (const json_value *e = nodes->child; e; e = e->next, k++) {
            uint32_t ni;
            st = elm_gltf_index_value(c, e, elem, "nodes", k,
                                      (gltf_index_rule){ .count = c->node_count, .what = "nodes" }, &ni);
            if (st != ELM_OK)
                break;
            if (seen[ni]) {
                st = elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: nodes lists nodes[%u] twice", elem, ni);
                break;
            }
            seen[ni] = 1;
            if (c->nodes[ni].parent >= 0) {
                st = elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: nodes[%u] is not a root node (it is a child of nodes[%lld])",
                               elem, ni, (long long)c->nodes[ni].parent);
                break;
            }
            s->nodes[k] = ni;
        }
        s->node_count = (uint32_t)k;
    }
    free(seen);
    return st;
}

elm_status elm_gltf_doc_objects(gltf_ctx *c)
{
    TRY(load_materials(c));
    TRY(load_samplers(c));
    TRY(load_textures(c));
    TRY(load_images(c));
    TRY(load_cameras(c));
    TRY(load_lights(c));
    TRY(load_skins(c));
    TRY(load_nodes(c));
    TRY(load_scenes(c));
    return ELM_OK;
}
