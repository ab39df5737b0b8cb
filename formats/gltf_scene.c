/* gltf_scene.c - builds the elm_scene from the checked glTF document and
 * its loaded buffers: node graph, instances, meshes, materials, textures,
 * images, lights, cameras; and the C entry of the loader. */
#include <float.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "gltf_internal.h"

/* Deepest JSON nesting handed to tinygltf, whatever the limits say. */
#define GLTF_MAX_JSON_DEPTH 1024

#define TRY(x) do { elm_status st_ = (x); if (st_ != ELM_OK) return st_; } while (0)

typedef struct build {
    gltf_ctx *c;
    elm_scene *s;
    uint32_t *order;          /* nodes of the scene, depth first */
    uint32_t order_count;
    double *world;            /* 16 per node, valid for nodes in order */
    int64_t *mat_map;         /* glTF material -> scene material, -1 unused */
    uint64_t tex_bytes;       /* the textures' cost so far (elm_texture_cost) */
} build;

/* s, or "<prefix><i><suffix>" when s is absent or empty. */
static char *dup_or(const char *s, const char *prefix, uint32_t i, const char *suffix)
{
    if (s && *s)
        return elm_scene_strdup(s);
    char buf[64];
    snprintf(buf, sizeof buf, "%s%u%s", prefix, i, suffix);
    return elm_scene_strdup(buf);
}

/* The name of one instanced copy of node n: names are for messages only,
 * so a long one is cut to 255 bytes (at a UTF-8 boundary), not copied
 * whole per instance (a 20 KB name on 100,000 instances took 2 GB). */
#define INSTANCE_NAME_MAX 255

static char *dup_instance_name(const char *s, uint32_t n)
{
    if (!s || !*s)
        return dup_or(s, "nodes[", n, "]");
    size_t len = strlen(s);
    if (len <= INSTANCE_NAME_MAX)
        return elm_scene_strdup(s);
    len = INSTANCE_NAME_MAX;
    while (len > 0 && ((unsigned char)s[len] & 0xC0) == 0x80)
        len--;
    char *r = malloc(len + 1);
    if (r) {
        memcpy(r, s, len);
        r[len] = 0;
    }
    return r;
}

/* ------------------------------------------------------------ node graph */

static elm_status walk(build *b, const gltf_scene_def *sd)
{
    gltf_ctx *c = b->c;
    uint32_t *stack = malloc((c->node_count ? c->node_count : 1) * sizeof *stack);
    b->order = malloc((c->node_count ? c->node_count : 1) * sizeof *b->order);
    b->world = malloc((c->node_count ? c->node_count : 1) * 16 * sizeof *b->world);
    if (!stack || !b->order || !b->world) {
        free(stack);
        return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "nodes: out of memory");
    }
    /* The graph is a forest (one parent per node, no cycles) and the scene's
     * nodes are distinct roots, so each node is pushed at most once. */
    uint32_t top = 0;
    for (uint32_t k = sd->node_count; k-- > 0;)
        stack[top++] = sd->nodes[k];
    while (top) {
        uint32_t n = stack[--top];
        const gltf_node *nd = &c->nodes[n];
        double *w = b->world + 16 * (size_t)n;
        if (nd->parent >= 0)
            elm_mat4_mul(b->world + 16 * (size_t)nd->parent, nd->local, w);
        else
            memcpy(w, nd->local, 16 * sizeof *w);
        for (int k = 0; k < 16; k++)
            if (!isfinite(w[k])) {
                free(stack);
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "nodes[%u]: the world transform is not finite", n);
            }
        b->order[b->order_count++] = n;
        for (uint32_t k = nd->child_count; k-- > 0;)
            stack[top++] = nd->children[k];
    }
    free(stack);
    /* Finite in 32-bit float too, as the GPU will use it: beyond that the
     * clip-plane arithmetic of elm_bake_params_resolve overflows (a parent
     * scaled by 1e200 gave infinite planes, and exit 4 after rendering:
     * tests/cli/hostile.sh overflowing-world-matrix). */
    for (uint32_t k = 0; k < b->order_count; k++) {
        const double *w = b->world + 16 * (size_t)b->order[k];
        for (int e = 0; e < 16; e++)
            if (!(fabs(w[e]) <= FLT_MAX))
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "nodes[%u]: the world transform is not finite in 32-bit float "
                                 "(an element is beyond +-3.4e38)", b->order[k]);
    }
    return ELM_OK;
}

/* ------------------------------------------------------------ images, textures */

/* Parses "data:[<media type>][;params];base64,<payload>". */
static elm_status data_uri_bytes(gltf_ctx *c, const gltf_image *im, const char *elem,
                                 uint8_t **out, size_t *out_size)
{
    const char *comma = memchr(im->uri, ',', im->uri_len);
    if (!comma || comma - im->uri < 12 || memcmp(comma - 7, ";base64", 7) != 0)
        return elm_gltf_fail(c, ELM_ERR_UNSUPPORTED, "%s: only base64 data: URIs are supported", elem);
    size_t off = (size_t)(comma + 1 - im->uri);
    int bad = 0;
    *out = elm_gltf_base64_decode(comma + 1, im->uri_len - off, out_size, &bad);
    if (!*out)
        return bad ? elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: the data URI is not valid base64", elem)
                   : elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", elem);
    return ELM_OK;
}

/* The image as a scene image (decode = 1), or only read so that its file
 * is hashed and reported as a dependency now, in the order a full load
 * reads it (decode = 0: the bytes are kept for a later use that decodes). */
static elm_status use_image(build *b, uint32_t ii, int decode, uint32_t *out)
{
    gltf_ctx *c = b->c;
    gltf_image *im = &c->images[ii];
    if (im->scene_image >= 0) {
        *out = (uint32_t)im->scene_image;
        return ELM_OK;
    }
    if (!decode && im->read)
        return ELM_OK;
    char elem[64], q[256], where[400];
    snprintf(elem, sizeof elem, "images[%u]", ii);
    const uint8_t *bytes = NULL;
    uint8_t *owned = NULL;
    size_t size = 0;
    if (im->view >= 0) {
        const gltf_view *v = &c->views[im->view];
        const uint8_t *d = c->buffers[v->buffer].data;
        if (!d)
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: buffer data is not loaded", elem);
        bytes = d + v->offset;
        size = (size_t)v->length;
        snprintf(where, sizeof where, "%s (bufferViews[%lld])", elem, (long long)im->view);
    } else if (im->uri_len >= 5 && memcmp(im->uri, "data:", 5) == 0) {
        snprintf(where, sizeof where, "%s (data: URI)", elem);
        TRY(data_uri_bytes(c, im, where, &owned, &size));
        bytes = owned;
    } else if (im->stash) {
        elm_gltf_quote(im->uri, im->uri_len, q, sizeof q);
        snprintf(where, sizeof where, "%s (uri '%s')", elem, q);
        owned = im->stash;
        size = im->stash_size;
        im->stash = NULL;
        bytes = owned;
    } else {
        int fd;
        uint64_t fsize;
        elm_gltf_quote(im->uri, im->uri_len, q, sizeof q);
        snprintf(where, sizeof where, "%s (uri '%s')", elem, q);
        TRY(elm_gltf_open_asset(c, im->rel, elem, q, &fd, &fsize));
        owned = malloc(fsize ? (size_t)fsize : 1);
        if (!owned) {
            close(fd);
            return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", where);
        }
        elm_status st = elm_gltf_read_asset(c, fd, owned, fsize, elem, q);
        if (st != ELM_OK) {
            free(owned);
            return st;
        }
        bytes = owned;
        size = (size_t)fsize;
    }
    im->read = 1;
    if (!decode) {
        if (im->view < 0 && !(im->uri_len >= 5 && memcmp(im->uri, "data:", 5) == 0)) {
            im->stash = owned;      /* a file: keep its bytes */
            im->stash_size = size;
        } else {
            free(owned);
        }
        return ELM_OK;
    }
    elm_limits l = c->lim;
    if (b->tex_bytes >= c->lim.max_texture_bytes) {
        free(owned);
        return elm_gltf_fail(c, ELM_ERR_LIMIT, "%s: the textures exceed the limit of %llu decoded bytes",
                         where, (unsigned long long)c->lim.max_texture_bytes);
    }
    l.max_texture_bytes = c->lim.max_texture_bytes - b->tex_bytes;
    /* ... and within what is left of the memory budget: the texture's cost
     * (elm_texture_cost) once loaded, and what decoding it takes */
    uint64_t mem_left = c->lim.max_memory_bytes > c->mem_bytes ? c->lim.max_memory_bytes - c->mem_bytes : 0;
    int by_memory = mem_left < l.max_texture_bytes;
    if (by_memory)
        l.max_texture_bytes = mem_left ? mem_left : 1;
    l.max_memory_bytes = mem_left ? mem_left : 1;
    elm_error derr = { 0 };
    elm_image img;
    memset(&img, 0, sizeof img);
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    elm_status st = elm_image_decode(bytes, size, &l, &img, &derr);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    c->decode_seconds += (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
    free(owned);
    if (st == ELM_ERR_LIMIT && by_memory)
        return elm_gltf_fail(c, st, "%s: decoding it would take the scene over the memory budget of %llu bytes (%s)", where,
                         (unsigned long long)c->lim.max_memory_bytes, derr.message);
    if (st != ELM_OK)
        return elm_gltf_fail(c, st, "%s: %s", where, derr.message);
    elm_scene *s = b->s;
    s->images[s->image_count] = img;
    b->tex_bytes += elm_texture_cost(img.width, img.height);
    c->mem_bytes += elm_texture_cost(img.width, img.height);
    im->scene_image = s->image_count;
    *out = s->image_count++;
    return ELM_OK;
}

static elm_status use_texture(build *b, int32_t ti, int decode, int32_t *out)
{
    gltf_ctx *c = b->c;
    gltf_texture *t = &c->textures[ti];
    if (t->scene_texture >= 0) {
        *out = (int32_t)t->scene_texture;
        return ELM_OK;
    }
    if (t->source < 0)
        return elm_gltf_fail(c, ELM_ERR_UNSUPPORTED, "textures[%d]: has no source image (elm reads PNG and JPEG images only)", ti);
    uint32_t img;
    TRY(use_image(b, (uint32_t)t->source, decode, &img));
    if (!decode)
        return ELM_OK;      /* *out stays -1 */
    elm_scene *s = b->s;
    elm_texture *st = &s->textures[s->texture_count];
    memset(st, 0, sizeof *st);
    if (t->sampler >= 0)
        *st = c->samplers[t->sampler];
    else {
        st->wrap_s = st->wrap_t = ELM_WRAP_REPEAT;
        st->mag_filter = st->min_filter = ELM_FILTER_DEFAULT;
    }
    st->image = img;
    t->scene_texture = s->texture_count;
    *out = (int32_t)s->texture_count++;
    return ELM_OK;
}

static elm_status use_material(build *b, int32_t mi, int32_t *out)
{
    if (mi < 0) {
        *out = -1;
        return ELM_OK;
    }
    if (b->mat_map[mi] >= 0) {
        *out = (int32_t)b->mat_map[mi];
        return ELM_OK;
    }
    elm_scene *s = b->s;
    elm_material *m = &s->materials[s->material_count];
    *m = b->c->materials[mi];
    m->name = NULL;
    m->base_color_texture.texture = -1;
    m->emissive_texture.texture = -1;
    m->metallic_roughness_texture.texture = -1;
    m->normal_texture.texture = -1;
    m->occlusion_texture.texture = -1;
    b->mat_map[mi] = s->material_count++;
    m->name = elm_scene_strdup(b->c->materials[mi].name);
    if (!m->name)
        return elm_gltf_fail(b->c, ELM_ERR_OUT_OF_MEMORY, "materials[%d]: out of memory", mi);
    const elm_material *src = &b->c->materials[mi];
    unsigned skip = b->c->desc->skip_textures;
    if (src->base_color_texture.texture >= 0)
        TRY(use_texture(b, src->base_color_texture.texture, !(skip & ELM_GLTF_SKIP_BASE_COLOR),
                        &m->base_color_texture.texture));
    if (src->emissive_texture.texture >= 0)
        TRY(use_texture(b, src->emissive_texture.texture, !(skip & ELM_GLTF_SKIP_EMISSIVE),
                        &m->emissive_texture.texture));
    if (src->metallic_roughness_texture.texture >= 0)
        TRY(use_texture(b, src->metallic_roughness_texture.texture, !(skip & ELM_GLTF_SKIP_METALLIC_ROUGHNESS),
                        &m->metallic_roughness_texture.texture));
    if (src->normal_texture.texture >= 0)
        TRY(use_texture(b, src->normal_texture.texture, !(skip & ELM_GLTF_SKIP_NORMAL),
                        &m->normal_texture.texture));
    if (src->occlusion_texture.texture >= 0)
        TRY(use_texture(b, src->occlusion_texture.texture, !(skip & ELM_GLTF_SKIP_OCCLUSION),
                        &m->occlusion_texture.texture));
    *out = (int32_t)b->mat_map[mi];
    return ELM_OK;
}

/* ------------------------------------------------------------ meshes */

static const char *mode_name(int mode)
{
    static const char *const n[] = { "POINTS", "LINES", "LINE_LOOP", "LINE_STRIP", "TRIANGLES", "TRIANGLE_STRIP", "TRIANGLE_FAN" };
    return mode >= 0 && mode <= 6 ? n[mode] : "?";
}

/* Triangles mesh m would draw (0: nothing to instance). */
static uint64_t mesh_indices(gltf_ctx *c, uint32_t m, uint64_t *out_vertices)
{
    uint64_t vi = 0, ii = 0;
    for (uint32_t p = 0; p < c->meshes[m].prim_count; p++) {
        uint64_t v, i;
        elm_gltf_primitive_size(c, &c->meshes[m].prims[p], &v, &i);
        vi += v;
        ii += i;
    }
    if (out_vertices)
        *out_vertices = vi;
    return ii;
}

/* a + b, saturating */
static uint64_t sat_add(uint64_t a, uint64_t b)
{
    return a > UINT64_MAX - b ? UINT64_MAX : a + b;
}

/* a * b, saturating */
static uint64_t sat_mul(uint64_t a, uint64_t b)
{
    return b && a > UINT64_MAX / b ? UINT64_MAX : a * b;
}

/* Whether primitive gp will carry tangents: its material has a normal
 * texture that is decoded (TANGENT read, or generated). */
static int wants_tangents(gltf_ctx *c, const gltf_prim *gp)
{
    return gp->material >= 0 && c->materials[gp->material].normal_texture.texture >= 0 &&
           !(c->desc->skip_textures & ELM_GLTF_SKIP_NORMAL);
}

/* The host memory mesh m's primitives will take, for the memory budget:
 * positions and normals (24 bytes per vertex), 8 per TEXCOORD_n, 16 for
 * COLOR_0, 16 for tangents, 4 per index. */
static uint64_t mesh_bytes(gltf_ctx *c, uint32_t m)
{
    uint64_t bytes = 0;
    for (uint32_t p = 0; p < c->meshes[m].prim_count; p++) {
        const gltf_prim *gp = &c->meshes[m].prims[p];
        uint64_t v, i;
        elm_gltf_primitive_size(c, gp, &v, &i);
        if (!i)
            continue;
        uint64_t per = 24 + (gp->texcoord[0] >= 0 ? 8 : 0) + (gp->texcoord[1] >= 0 ? 8 : 0) + (gp->color >= 0 ? 16 : 0) +
                       (wants_tangents(c, gp) ? 16 : 0);
        bytes = sat_add(bytes, sat_add(sat_mul(v, per), sat_mul(i, 4)));
    }
    return bytes;
}

/* Bytes of zeros accessor a makes elm build when it has no bufferView
 * (its elements that no sparse value gives); 0 for accessors with data. */
static uint64_t implied_bytes(gltf_ctx *c, int64_t a)
{
    if (a < 0 || (uint64_t)a >= c->accessor_count || c->accessors[a].view >= 0 || c->accessors[a].draco)
        return 0;
    const gltf_accessor *ac = &c->accessors[a];
    return sat_mul(ac->count > ac->sparse_count ? ac->count - ac->sparse_count : 0, ac->elem_size);
}

static uint64_t mesh_implied_bytes(gltf_ctx *c, uint32_t m)
{
    uint64_t bytes = 0;
    for (uint32_t p = 0; p < c->meshes[m].prim_count; p++) {
        const gltf_prim *gp = &c->meshes[m].prims[p];
        uint64_t v, i;
        elm_gltf_primitive_size(c, gp, &v, &i);
        uint64_t n = gp->indices >= 0 ? c->accessors[gp->indices].count : gp->vertex_count;
        if (!i || gp->vertex_count > c->lim.max_vertices || n > c->lim.max_indices)
            continue;           /* refused by elm_gltf_build_primitive before it allocates */
        const int64_t used[7] = { gp->position, gp->normal, gp->texcoord[0], gp->texcoord[1], gp->color, gp->indices,
                                  wants_tangents(c, gp) && gp->normal >= 0 ? gp->tangent : -1 };
        for (int k = 0; k < 7; k++)
            bytes = sat_add(bytes, implied_bytes(c, used[k]));
    }
    return bytes;
}

/* Zeros that accessors without a bufferView may imply, beyond the bytes
 * the file and its buffers hold: a small file must not make elm build
 * gigabytes of zeros (60 million bufferless vertices in a 1 KB file took
 * 2.9 GB and 16 s before this rule: tests/cli/hostile.sh). */
#define IMPLIED_ALLOWANCE ((uint64_t)16 << 20)

/* Budget bytes per mesh instance, at most: the elm_instance, the
 * instancing attributes read for it (TRANSLATION, ROTATION, SCALE: 10
 * floats) and its copy of the node's name. */
#define INSTANCE_BYTES (sizeof(elm_instance) + 40 + INSTANCE_NAME_MAX + 1)

static elm_status build_mesh(build *b, uint32_t m)
{
    gltf_ctx *c = b->c;
    gltf_mesh *gm = &c->meshes[m];
    elm_scene *s = b->s;
    elm_mesh *em = &s->meshes[s->mesh_count];
    memset(em, 0, sizeof *em);
    gm->scene_mesh = s->mesh_count++;
    char elem[96];
    snprintf(elem, sizeof elem, "meshes[%u]", m);
    em->name = elm_scene_strdup(gm->name);
    em->primitives = calloc(gm->prim_count, sizeof *em->primitives);
    if (!em->name || !em->primitives)
        return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", elem);
    for (uint32_t p = 0; p < gm->prim_count; p++) {
        const gltf_prim *gp = &gm->prims[p];
        snprintf(elem, sizeof elem, "meshes[%u].primitives[%u]", m, p);
        uint64_t v, i;
        elm_gltf_primitive_size(c, gp, &v, &i);
        if (i == 0)
            continue;           /* noted by note_skipped */
        elm_primitive *ep = &em->primitives[em->primitive_count];
        int tangents = wants_tangents(c, gp);
        TRY(elm_gltf_build_primitive(c, gp, elem, tangents, ep));
        em->primitive_count++;
        int32_t mat = -1;
        TRY(use_material(b, gp->material, &mat));
        ep->material = mat;
        if (gp->material >= 0) {
            const elm_material *gmat = &c->materials[gp->material];
            const elm_material *smat = &s->materials[mat];
            /* base colour and emissive as written; the BRDF's textures
             * when they are decoded */
            const elm_texture_ref *refs[5] = { &gmat->base_color_texture, &gmat->emissive_texture,
                                               &smat->metallic_roughness_texture, &smat->normal_texture,
                                               &smat->occlusion_texture };
            for (int k = 0; k < 5; k++) {
                uint32_t tc = refs[k]->texcoord;
                if (refs[k]->texture < 0 || ep->texcoords[tc])
                    continue;
                elm_gltf_log(c, 1, "%s: materials[%d] reads TEXCOORD_%u, which the primitive lacks; using (0, 0)",
                         elem, gp->material, tc);
                ep->texcoords[tc] = calloc((size_t)ep->vertex_count * 2 + 2, sizeof(float));
                if (!ep->texcoords[tc])
                    return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", elem);
            }
        }
        if (tangents && !ep->tangents) {
            /* glTF 3.7.2.1: no TANGENT (or no NORMAL, whose flat normals
             * make the file's tangents void): MikkTSpace's rules */
            uint32_t fell = 0;
            if (elm_tangents_generate(ep, s->materials[mat].normal_texture.texcoord, &fell) != ELM_OK)
                return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", elem);
            elm_gltf_log(c, 3, "%s: tangents generated for the normal texture (%u of %u vertices without UV information)",
                     elem, fell, ep->vertex_count);
        }
    }
    return ELM_OK;
}

/* Notes the primitives of mesh m that elm does not draw. */
static void note_skipped(gltf_ctx *c, uint32_t m)
{
    for (uint32_t p = 0; p < c->meshes[m].prim_count; p++) {
        const gltf_prim *gp = &c->meshes[m].prims[p];
        uint64_t v, i;
        elm_gltf_primitive_size(c, gp, &v, &i);
        if (gp->mode < 4)
            elm_gltf_log(c, 2, "meshes[%u].primitives[%u]: mode %s skipped (elm bakes triangles only)",
                     m, p, mode_name(gp->mode));
        else if (gp->position < 0)
            elm_gltf_log(c, 1, "meshes[%u] (\"%s\").primitives[%u]: no POSITION attribute: skipped (glTF does "
                     "not render such a primitive)", m, c->meshes[m].name ? c->meshes[m].name : "", p);
        else if (i == 0)
            elm_gltf_log(c, 1, "meshes[%u].primitives[%u]: %s without a complete triangle skipped",
                     m, p, mode_name(gp->mode));
    }
}

/* ------------------------------------------------------------ instances, lights, cameras */

static elm_status add_instances(build *b, uint32_t n)
{
    gltf_ctx *c = b->c;
    const gltf_node *nd = &c->nodes[n];
    elm_scene *s = b->s;
    const double *w = b->world + 16 * (size_t)n;
    uint32_t mesh = (uint32_t)c->meshes[nd->mesh].scene_mesh;
    if (!nd->instanced) {
        elm_instance *in = &s->instances[s->instance_count];
        in->mesh = mesh;
        memcpy(in->world, w, sizeof in->world);
        in->node_name = dup_or(nd->name, "nodes[", n, "]");
        s->instance_count++;
        if (!in->node_name)
            return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "nodes[%u]: out of memory", n);
        return ELM_OK;
    }
    uint64_t cnt = nd->inst_count;
    float *t = NULL, *r = NULL, *sc = NULL;
    char what[96];
    elm_status st = ELM_OK;
    snprintf(what, sizeof what, "EXT_mesh_gpu_instancing of nodes[%u]", n);
    if (nd->inst_t >= 0 && (t = malloc((size_t)cnt * 3 * sizeof *t)) == NULL) st = ELM_ERR_OUT_OF_MEMORY;
    if (nd->inst_r >= 0 && (r = malloc((size_t)cnt * 4 * sizeof *r)) == NULL) st = ELM_ERR_OUT_OF_MEMORY;
    if (nd->inst_s >= 0 && (sc = malloc((size_t)cnt * 3 * sizeof *sc)) == NULL) st = ELM_ERR_OUT_OF_MEMORY;
    if (st != ELM_OK)
        st = elm_gltf_fail(c, st, "nodes[%u]: out of memory", n);
    if (st == ELM_OK && t) st = elm_gltf_read_floats(c, (uint32_t)nd->inst_t, t, what);
    if (st == ELM_OK && r) st = elm_gltf_read_floats(c, (uint32_t)nd->inst_r, r, what);
    if (st == ELM_OK && sc) st = elm_gltf_read_floats(c, (uint32_t)nd->inst_s, sc, what);
    for (uint64_t k = 0; st == ELM_OK && k < cnt; k++) {
        double tt[3] = { 0, 0, 0 }, rr[4] = { 0, 0, 0, 1 }, ss[3] = { 1, 1, 1 }, m[16];
        for (int j = 0; j < 3; j++) {
            if (t) tt[j] = t[3 * k + j];
            if (sc) ss[j] = sc[3 * k + j];
        }
        if (r)
            for (int j = 0; j < 4; j++)
                rr[j] = r[4 * k + j];
        if (!(rr[0] * rr[0] + rr[1] * rr[1] + rr[2] * rr[2] + rr[3] * rr[3] > 1e-12)) {
            st = elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "accessors[%lld]: ROTATION of instance %llu is not a unit quaternion (%s)",
                           (long long)nd->inst_r, (unsigned long long)k, what);
            break;
        }
        elm_mat4_from_trs(tt, rr, ss, m);
        elm_instance *in = &s->instances[s->instance_count];
        elm_mat4_mul(w, m, in->world);
        in->mesh = mesh;
        in->node_name = dup_instance_name(nd->name, n);
        s->instance_count++;
        if (!in->node_name) {
            st = elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "nodes[%u]: out of memory", n);
            break;
        }
        for (int j = 0; j < 16; j++)
            if (!isfinite(in->world[j])) {
                st = elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "nodes[%u]: the world transform of instance %llu is not finite",
                               n, (unsigned long long)k);
                break;
            }
    }
    free(t);
    free(r);
    free(sc);
    return st;
}

static int name_taken(const elm_scene *s, const char *name)
{
    for (uint32_t i = 0; i < s->light_count; i++)
        if (s->lights[i].name && strcmp(s->lights[i].name, name) == 0)
            return 1;
    return 0;
}

static char *unique_light_name(const elm_scene *s, const char *base)
{
    if (!name_taken(s, base))
        return elm_scene_strdup(base);
    size_t n = strlen(base) + 24;
    char *buf = malloc(n);
    if (!buf)
        return NULL;
    for (unsigned long k = 1;; k++) {
        snprintf(buf, n, "%s.%lu", base, k);
        if (!name_taken(s, buf))
            return buf;
    }
}

static elm_status add_light(build *b, uint32_t n)
{
    gltf_ctx *c = b->c;
    const gltf_node *nd = &c->nodes[n];
    const gltf_light *gl = &c->lights[nd->light];
    const double *w = b->world + 16 * (size_t)n;
    elm_scene *s = b->s;
    elm_light *l = &s->lights[s->light_count];
    memset(l, 0, sizeof *l);
    l->type = gl->type;
    for (int k = 0; k < 3; k++) {
        l->position[k] = w[12 + k];
        l->direction[k] = -w[8 + k];      /* local -Z */
        l->up[k] = w[4 + k];              /* local +Y */
        l->color[k] = gl->color[k];
    }
    double dl = sqrt(l->direction[0] * l->direction[0] + l->direction[1] * l->direction[1] + l->direction[2] * l->direction[2]);
    if (!(dl > 1e-12) || !isfinite(dl))
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "nodes[%u]: the light's direction is degenerate (zero scale along Z?)", n);
    for (int k = 0; k < 3; k++)
        l->direction[k] /= dl;
    double d = l->up[0] * l->direction[0] + l->up[1] * l->direction[1] + l->up[2] * l->direction[2];
    for (int k = 0; k < 3; k++)
        l->up[k] -= d * l->direction[k];
    double ul = sqrt(l->up[0] * l->up[0] + l->up[1] * l->up[1] + l->up[2] * l->up[2]);
    if (!(ul > 1e-12) || !isfinite(ul))
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "nodes[%u]: the light's up vector is degenerate (zero scale along Y, or Y parallel to Z)", n);
    for (int k = 0; k < 3; k++)
        l->up[k] /= ul;
    /* one Gram-Schmidt pass more keeps dot(up, direction) at rounding level */
    d = l->up[0] * l->direction[0] + l->up[1] * l->direction[1] + l->up[2] * l->direction[2];
    for (int k = 0; k < 3; k++)
        l->up[k] -= d * l->direction[k];
    ul = sqrt(l->up[0] * l->up[0] + l->up[1] * l->up[1] + l->up[2] * l->up[2]);
    for (int k = 0; k < 3; k++)
        l->up[k] /= ul;
    l->intensity = gl->intensity;
    l->range = gl->range;
    if (gl->type == ELM_LIGHT_SPOT) {
        l->inner_cone = gl->inner;
        l->outer_cone = gl->outer;
    }
    char base[64];
    const char *name = gl->name && *gl->name ? gl->name : nd->name && *nd->name ? nd->name : NULL;
    if (!name) {
        snprintf(base, sizeof base, "light%lld", (long long)nd->light);
        name = base;
    }
    l->name = unique_light_name(s, name);
    s->light_count++;
    if (!l->name)
        return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "nodes[%u]: out of memory", n);
    return ELM_OK;
}

static elm_status add_camera(build *b, uint32_t n)
{
    gltf_ctx *c = b->c;
    const gltf_node *nd = &c->nodes[n];
    const gltf_camera *gc = &c->cameras[nd->camera];
    elm_scene *s = b->s;
    elm_camera *cam = &s->cameras[s->camera_count];
    memset(cam, 0, sizeof *cam);
    cam->orthographic = gc->orthographic;
    cam->yfov = gc->yfov;
    cam->aspect = gc->aspect;
    cam->xmag = gc->xmag;
    cam->ymag = gc->ymag;
    cam->znear = gc->znear;
    cam->zfar = gc->zfar;
    cam->source = (uint32_t)nd->camera;
    memcpy(cam->world, b->world + 16 * (size_t)n, sizeof cam->world);
    const char *name = gc->name && *gc->name ? gc->name : nd->name;
    cam->name = dup_or(name, "camera", (uint32_t)nd->camera, "");
    s->camera_count++;
    if (!cam->name)
        return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "nodes[%u]: out of memory", n);
    return ELM_OK;
}

/* ------------------------------------------------------------ the scene */

static elm_status build_scene(build *b, int scene_index)
{
    gltf_ctx *c = b->c;
    elm_scene *s = b->s;
    if (scene_index < 0)
        return ELM_OK;
    TRY(walk(b, &c->scenes[scene_index]));

    /* Counts, limits (before any geometry is allocated). */
    uint64_t verts = 0, idx = 0, drawn = 0, instances = 0, geometry = 0, implied = 0;
    uint32_t lights = 0, cameras = 0, meshes = 0;
    uint8_t *mesh_seen = calloc(c->mesh_count ? c->mesh_count : 1, 1);
    if (!mesh_seen)
        return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "meshes: out of memory");
    for (uint32_t k = 0; k < b->order_count; k++) {
        const gltf_node *nd = &c->nodes[b->order[k]];
        if (nd->light >= 0) lights++;
        if (nd->camera >= 0) cameras++;
        if (nd->mesh < 0)
            continue;
        uint64_t mv, mi = mesh_indices(c, (uint32_t)nd->mesh, &mv);
        if (!mesh_seen[nd->mesh]) {
            mesh_seen[nd->mesh] = 1;
            note_skipped(c, (uint32_t)nd->mesh);
            if (mi) {
                meshes++;
                verts += mv;
                idx += mi;
                geometry = sat_add(geometry, mesh_bytes(c, (uint32_t)nd->mesh));
                implied = sat_add(implied, mesh_implied_bytes(c, (uint32_t)nd->mesh));
            }
        }
        if (!mi)
            continue;
        if (nd->instanced)
            implied = sat_add(implied, sat_add(implied_bytes(c, nd->inst_t),
                                               sat_add(implied_bytes(c, nd->inst_r), implied_bytes(c, nd->inst_s))));
        uint64_t ni = nd->instanced ? nd->inst_count : 1;
        instances += ni;
        if (ni > UINT64_MAX / mi || drawn > UINT64_MAX - ni * mi)
            drawn = UINT64_MAX;
        else
            drawn += ni * mi;
    }
    free(mesh_seen);
    if (verts > c->lim.max_vertices)
        return elm_gltf_fail(c, ELM_ERR_LIMIT, "meshes: the scene has %llu vertices, over the limit of %llu",
                         (unsigned long long)verts, (unsigned long long)c->lim.max_vertices);
    if (idx > c->lim.max_indices)
        return elm_gltf_fail(c, ELM_ERR_LIMIT, "meshes: the scene has %llu indices, over the limit of %llu",
                         (unsigned long long)idx, (unsigned long long)c->lim.max_indices);
    if (drawn > c->lim.max_indices || instances > UINT32_MAX)
        return elm_gltf_fail(c, ELM_ERR_LIMIT, "nodes: the %llu instances draw %llu indices, over the limit of %llu",
                         (unsigned long long)instances, (unsigned long long)drawn, (unsigned long long)c->lim.max_indices);
    if (implied > sat_add(c->mem_bytes, IMPLIED_ALLOWANCE))
        return elm_gltf_fail(c, ELM_ERR_LIMIT, "accessors: accessors without a bufferView imply %llu bytes of zeros, more than "
                         "the %llu bytes of data the file holds (plus %llu)", (unsigned long long)implied,
                         (unsigned long long)c->mem_bytes, (unsigned long long)IMPLIED_ALLOWANCE);
    if (instances > c->lim.max_instances)
        return elm_gltf_fail(c, ELM_ERR_LIMIT, "nodes: the scene places %llu mesh instances, over the limit of %llu",
                         (unsigned long long)instances, (unsigned long long)c->lim.max_instances);
    /* The memory budget, before the geometry and instances are allocated
     * (a 1 KB file declaring 40 million bufferless instances took 7 GB and
     * a minute before this check: tests/cli/hostile.sh instances-40m). */
    uint64_t mem = sat_add(c->mem_bytes, sat_add(geometry, sat_mul(instances, INSTANCE_BYTES)));
    if (mem > c->lim.max_memory_bytes)
        return elm_gltf_fail(c, ELM_ERR_LIMIT, "meshes: %llu bytes of geometry and %llu instances bring the scene to %llu bytes, "
                         "over the memory budget of %llu", (unsigned long long)geometry, (unsigned long long)instances,
                         (unsigned long long)mem, (unsigned long long)c->lim.max_memory_bytes);
    c->mem_bytes = mem;

    s->meshes = calloc(meshes ? meshes : 1, sizeof *s->meshes);
    s->instances = calloc(instances ? instances : 1, sizeof *s->instances);
    s->lights = calloc(lights ? lights : 1, sizeof *s->lights);
    s->cameras = calloc(cameras ? cameras : 1, sizeof *s->cameras);
    s->materials = calloc(c->material_count ? c->material_count : 1, sizeof *s->materials);
    s->textures = calloc(c->texture_count ? c->texture_count : 1, sizeof *s->textures);
    s->images = calloc(c->image_count ? c->image_count : 1, sizeof *s->images);
    b->mat_map = malloc((c->material_count ? c->material_count : 1) * sizeof *b->mat_map);
    if (!s->meshes || !s->instances || !s->lights || !s->cameras || !s->materials || !s->textures ||
        !s->images || !b->mat_map)
        return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "out of memory");
    for (uint32_t k = 0; k < c->material_count; k++)
        b->mat_map[k] = -1;

    for (uint32_t k = 0; k < b->order_count; k++) {
        uint32_t n = b->order[k];
        const gltf_node *nd = &c->nodes[n];
        if (nd->mesh >= 0 && mesh_indices(c, (uint32_t)nd->mesh, NULL)) {
            if (c->meshes[nd->mesh].scene_mesh < 0)
                TRY(build_mesh(b, (uint32_t)nd->mesh));
            TRY(add_instances(b, n));
        } else if (nd->mesh >= 0 && nd->instanced) {
            elm_gltf_log(c, 3, "nodes[%u]: instanced mesh draws no triangles", n);
        }
        if (nd->light >= 0)
            TRY(add_light(b, n));
        if (nd->camera >= 0)
            TRY(add_camera(b, n));
    }
    return ELM_OK;
}

elm_status elm_gltf_scene_build(gltf_ctx *c, int scene_index, elm_scene *scene)
{
    build b;
    memset(&b, 0, sizeof b);
    b.c = c;
    b.s = scene;
    elm_status st = build_scene(&b, scene_index);
    free(b.order);
    free(b.world);
    free(b.mat_map);
    return st;
}

/* ------------------------------------------------------------ entry */

static elm_status pick_scene(gltf_ctx *c, int requested, int *out)
{
    if (requested >= 0) {
        if ((uint32_t)requested >= c->scene_count)
            return elm_gltf_fail(c, ELM_ERR_NOT_FOUND, "scenes[%d]: no such scene (the file has %u)", requested, c->scene_count);
        *out = requested;
        return ELM_OK;
    }
    if (c->default_scene >= 0) {
        *out = (int)c->default_scene;
        return ELM_OK;
    }
    if (c->scene_count) {
        elm_gltf_log(c, 2, "no default scene (`scene`): using scenes[0]");
        *out = 0;
        return ELM_OK;
    }
    if (c->node_count)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "scenes: no scene (the file has %u nodes but no scenes)", c->node_count);
    elm_gltf_log(c, 2, "the file has no scenes and no nodes: the scene is empty");
    *out = -1;
    return ELM_OK;
}

elm_status elm_gltf_load_impl(const elm_gltf_desc *desc, elm_scene **out_scene, elm_error *err)
{
    elm_error_clear(err);
    if (out_scene)
        *out_scene = NULL;
    if (!desc || !desc->path || !out_scene) {
        elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "elm_gltf_load: invalid argument");
        return ELM_ERR_INVALID_ARGUMENT;
    }
    gltf_ctx c;
    memset(&c, 0, sizeof c);
    c.path = desc->path;
    c.lim = desc->limits;
    elm_limits_resolve(&c.lim);
    /* tinygltf converts extras/extensions recursively: whatever the caller
     * allows, keep its stack safe. */
    if (c.lim.max_json_depth > GLTF_MAX_JSON_DEPTH)
        c.lim.max_json_depth = GLTF_MAX_JSON_DEPTH;
    c.log = &desc->log;
    c.desc = desc;
    c.err = err;
    c.digest = GLTF_FNV_OFFSET;
    c.default_scene = -1;

    elm_scene *scene = NULL;
    int scene_index = -1;
    elm_status st = elm_gltf_read_main(&c);
    if (st == ELM_OK)
        st = elm_gltf_doc_load(&c);
    if (st == ELM_OK)
        st = pick_scene(&c, desc->set_scene_index ? desc->scene_index : -1, &scene_index);
    if (st == ELM_OK)
        st = elm_gltf_tiny_load(&c);
    if (st == ELM_OK)
        st = elm_gltf_meshopt_decode(&c);
    if (st == ELM_OK && elm_scene_create(&scene) != ELM_OK)
        st = elm_gltf_fail(&c, ELM_ERR_OUT_OF_MEMORY, "out of memory");
    if (st == ELM_OK)
        st = elm_gltf_scene_build(&c, scene_index, scene);
    if (st == ELM_OK) {
        elm_error msg = { 0 };
        st = elm_scene_validate(scene, &msg);
        if (st != ELM_OK)
            elm_gltf_fail(&c, st, "%s", msg.message);
    }
    if (st == ELM_OK) {
        if (c.skin_count)
            elm_gltf_log(&c, 2, "skins are ignored: skinned meshes are drawn unposed");
        if (elm_json_is_array(elm_json_get(c.top, "animations")))
            elm_gltf_log(&c, 2, "animations are ignored: the scene is baked in its static pose");
        char idx[32];
        int n = snprintf(idx, sizeof idx, "scene=%d", scene_index);
        c.digest = elm_gltf_fnv1a(c.digest, idx, (size_t)n);
        snprintf(scene->digest, sizeof scene->digest, "%016" PRIx64, c.digest);
    }
    if (desc->out_decode_seconds)
        *desc->out_decode_seconds = c.decode_seconds;
    elm_gltf_tiny_free(&c);
    elm_gltf_doc_free(&c);
    free(c.file);
    free(c.root);
    if (st != ELM_OK) {
        elm_scene_destroy(scene);
        return st;
    }
    *out_scene = scene;
    return ELM_OK;
}
