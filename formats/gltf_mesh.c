/* gltf_mesh.c - accessor data (decoding, normalization, sparse, finite
 * checks) and triangle primitives (modes, indices, normals, bounds).
 * Every range was checked by gltf_doc.c; the reads here stay inside the
 * bufferView ranges it accepted. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gltf_internal.h"

#define TRY(x) do { elm_status st_ = (x); if (st_ != ELM_OK) return st_; } while (0)

/* Little-endian reads, whatever the host. */
static uint32_t rd_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static uint16_t rd_u16(const uint8_t *p)
{
    return (uint16_t)(p[0] | p[1] << 8);
}

static float rd_component(const uint8_t *p, uint32_t ctype, int normalized)
{
    switch (ctype) {
    case GLTF_BYTE: {
        int v = (int8_t)p[0];
        return normalized ? fmaxf((float)v / 127.0f, -1.0f) : (float)v;
    }
    case GLTF_UNSIGNED_BYTE:
        return normalized ? (float)p[0] / 255.0f : (float)p[0];
    case GLTF_SHORT: {
        int v = (int16_t)rd_u16(p);
        return normalized ? fmaxf((float)v / 32767.0f, -1.0f) : (float)v;
    }
    case GLTF_UNSIGNED_SHORT: {
        unsigned v = rd_u16(p);
        return normalized ? (float)v / 65535.0f : (float)v;
    }
    case GLTF_UNSIGNED_INT:
        return (float)rd_u32(p);
    case GLTF_FLOAT: {
        uint32_t u = rd_u32(p);
        float f;
        memcpy(&f, &u, sizeof f);
        return f;
    }
    default:
        return 0.0f;
    }
}

static uint32_t rd_index(const uint8_t *p, uint32_t ctype)
{
    switch (ctype) {
    case GLTF_UNSIGNED_BYTE: return p[0];
    case GLTF_UNSIGNED_SHORT: return rd_u16(p);
    default: return rd_u32(p);
    }
}

/* Start of bufferView v's bytes. */
static const uint8_t *view_data(gltf_ctx *c, uint32_t v)
{
    const gltf_view *bv = &c->views[v];
    if (bv->decoded)            /* EXT_meshopt_compression */
        return bv->decoded;
    const uint8_t *d = c->buffers[bv->buffer].data;
    return d ? d + bv->offset : NULL;
}

/* Start of accessor a's first element: Draco-decoded bytes, else its
 * bufferView's (NULL: not loaded). */
static const uint8_t *accessor_data(gltf_ctx *c, const gltf_accessor *a)
{
    if (a->decoded)             /* KHR_draco_mesh_compression */
        return a->decoded;
    const uint8_t *d = view_data(c, (uint32_t)a->view);
    return d ? d + a->offset : NULL;
}

/* One element (ncomp components) at p into out. */
static void rd_element(const gltf_accessor *a, const uint8_t *p, float *out)
{
    uint32_t rows = a->ncomp / a->columns;
    uint64_t col_bytes = a->columns > 1 ? a->elem_size / a->columns : 0;
    for (uint32_t col = 0; col < a->columns; col++)
        for (uint32_t r = 0; r < rows; r++)
            out[col * rows + r] = rd_component(p + col * col_bytes + r * a->csize, a->ctype, a->normalized);
}

/* Applies the sparse substitution of accessor ai to out (count*ncomp
 * values, or count uints when uints is set). */
static elm_status apply_sparse(gltf_ctx *c, uint32_t ai, float *out, uint32_t *uints, const char *what)
{
    const gltf_accessor *a = &c->accessors[ai];
    const uint8_t *ib = view_data(c, a->sparse_idx_view), *vb = view_data(c, a->sparse_val_view);
    if (!ib || !vb)
        return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "accessors[%u]: sparse data is not loaded", ai);
    ib += a->sparse_idx_offset;
    vb += a->sparse_val_offset;
    uint32_t isize = a->sparse_idx_ctype == GLTF_UNSIGNED_BYTE ? 1 : a->sparse_idx_ctype == GLTF_UNSIGNED_SHORT ? 2 : 4;
    uint64_t prev = 0;
    for (uint64_t j = 0; j < a->sparse_count; j++) {
        uint64_t idx = rd_index(ib + j * isize, a->sparse_idx_ctype);
        if (idx >= a->count)
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "accessors[%u]: sparse.indices[%llu] = %llu is out of range (count %llu; %s)",
                             ai, (unsigned long long)j, (unsigned long long)idx, (unsigned long long)a->count, what);
        if (j > 0 && idx <= prev)
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "accessors[%u]: sparse.indices must be strictly increasing (element %llu: %llu after %llu)",
                             ai, (unsigned long long)j, (unsigned long long)idx, (unsigned long long)prev);
        prev = idx;
        const uint8_t *p = vb + j * a->elem_size;
        if (uints)
            uints[idx] = rd_index(p, a->ctype);
        else
            rd_element(a, p, out + idx * a->ncomp);
    }
    return ELM_OK;
}

/* The accessor's elements (with its sparse substitution) into out (count *
 * ncomp floats) or, when uints is set, count uints; zeros without a view. */
static elm_status read_accessor(gltf_ctx *c, uint32_t ai, float *out, uint32_t *uints, const char *what)
{
    const gltf_accessor *a = &c->accessors[ai];
    if (a->view >= 0 || a->decoded) {
        const uint8_t *base = accessor_data(c, a);
        if (!base)
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "accessors[%u]: buffer data is not loaded", ai);
        if (uints)
            for (uint64_t e = 0; e < a->count; e++)
                uints[e] = rd_index(base + e * a->stride, a->ctype);
        else
            for (uint64_t e = 0; e < a->count; e++)
                rd_element(a, base + e * a->stride, out + e * a->ncomp);
    } else if (uints) {
        memset(uints, 0, a->count * sizeof *uints);
    } else {
        memset(out, 0, a->count * a->ncomp * sizeof *out);
    }
    if (a->sparse_count)
        TRY(apply_sparse(c, ai, out, uints, what));
    return ELM_OK;
}

elm_status elm_gltf_read_floats(gltf_ctx *c, uint32_t ai, float *out, const char *what)
{
    const gltf_accessor *a = &c->accessors[ai];
    TRY(read_accessor(c, ai, out, NULL, what));
    uint64_t n = a->count * a->ncomp;
    for (uint64_t k = 0; k < n; k++)
        if (!isfinite(out[k]))
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "accessors[%u]: element %llu has a non-finite value (%s)",
                             ai, (unsigned long long)(k / a->ncomp), what);
    return ELM_OK;
}

elm_status elm_gltf_read_uints(gltf_ctx *c, uint32_t ai, uint32_t *out, const char *what)
{
    return read_accessor(c, ai, NULL, out, what);
}

/* ------------------------------------------------------------ primitives */

uint64_t elm_gltf_mode_triangles(int mode, uint64_t n)
{
    switch (mode) {
    case 4: return n / 3;
    case 5: case 6: return n >= 3 ? n - 2 : 0;
    default: return 0;
    }
}

elm_status elm_gltf_primitive_size(gltf_ctx *c, const gltf_prim *p, uint64_t *out_vertices,
                               uint64_t *out_indices)
{
    *out_vertices = *out_indices = 0;
    if (p->mode < 4 || p->position < 0)
        return ELM_OK;
    uint64_t n = p->indices >= 0 ? c->accessors[p->indices].count : p->vertex_count;
    uint64_t tris = elm_gltf_mode_triangles(p->mode, n);
    *out_indices = tris * 3;
    *out_vertices = p->normal >= 0 ? p->vertex_count : tris * 3;
    return ELM_OK;
}

static void *alloc_array(uint64_t n, size_t elem)
{
    if (n == 0)
        n = 1;
    if (n > SIZE_MAX / elem)
        return NULL;
    return malloc((size_t)n * elem);
}

/* Face normal of triangle (a, b, c) in doubles; (0, 0, 1) when degenerate. */
static void face_normal(const float *pos, uint32_t a, uint32_t b, uint32_t cc, double n[3])
{
    double e1[3], e2[3];
    for (int k = 0; k < 3; k++) {
        e1[k] = (double)pos[3 * b + k] - pos[3 * a + k];
        e2[k] = (double)pos[3 * cc + k] - pos[3 * a + k];
    }
    n[0] = e1[1] * e2[2] - e1[2] * e2[1];
    n[1] = e1[2] * e2[0] - e1[0] * e2[2];
    n[2] = e1[0] * e2[1] - e1[1] * e2[0];
}

static int normalize3(double n[3])
{
    double l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    if (!(l > 0) || !isfinite(l))
        return 0;
    n[0] /= l; n[1] /= l; n[2] /= l;
    return 1;
}

/* TANGENT as glTF requires it: xyz a unit vector (normalized here, as
 * NORMAL is; a zero one is refused), w = +-1 (within TANGENT_W_TOL, then
 * made exact). The values are finite already (elm_gltf_read_floats). */
#define TANGENT_W_TOL 1e-3

static elm_status check_tangents(gltf_ctx *c, const gltf_prim *p, const char *elem, uint64_t nv, float *tan)
{
    for (uint64_t v = 0; v < nv; v++) {
        float *t = tan + 4 * v;
        double x[3] = { t[0], t[1], t[2] };
        if (!normalize3(x))
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: TANGENT (accessors[%lld]) element %llu has a zero xyz (%g, %g, %g)",
                             elem, (long long)p->tangent, (unsigned long long)v, t[0], t[1], t[2]);
        if (!(fabs(fabs(t[3]) - 1.0) <= TANGENT_W_TOL))
            return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "%s: TANGENT (accessors[%lld]) element %llu has w = %g (glTF requires 1 or -1)",
                             elem, (long long)p->tangent, (unsigned long long)v, t[3]);
        for (int k = 0; k < 3; k++)
            t[k] = (float)x[k];
        t[3] = t[3] < 0 ? -1.0f : 1.0f;
    }
    return ELM_OK;
}

/* Scratch arrays of one primitive build, freed in one place. */
typedef struct prim_tmp {
    uint32_t *src;      /* indices as written (or 0..n-1) */
    uint32_t *tri;      /* triangle list into the source vertices */
    float *pos, *nrm, *uv[2], *col, *tan;
} prim_tmp;

static void tmp_free(prim_tmp *t)
{
    free(t->src);
    free(t->tri);
    free(t->pos);
    free(t->nrm);
    free(t->uv[0]);
    free(t->uv[1]);
    free(t->col);
    free(t->tan);
}

static elm_status build(gltf_ctx *c, const gltf_prim *p, const char *elem, int tangents, elm_primitive *out,
                        prim_tmp *t)
{
    uint64_t nv = p->vertex_count;
    uint64_t n = p->indices >= 0 ? c->accessors[p->indices].count : nv;
    uint64_t ntri = elm_gltf_mode_triangles(p->mode, n);
    char what[192];
    /* what is read, before anything is allocated (gltf_scene.c checked
     * what the scene will hold) */
    if (nv > UINT32_MAX || ntri * 3 > UINT32_MAX || nv > c->lim.max_vertices || n > c->lim.max_indices)
        return elm_gltf_fail(c, ELM_ERR_LIMIT, "%s: %llu vertices / %llu indices exceed the limits (%llu / %llu)", elem,
                         (unsigned long long)nv, (unsigned long long)n, (unsigned long long)c->lim.max_vertices,
                         (unsigned long long)c->lim.max_indices);
    TRY(elm_gltf_draco_decode(c, p, elem));
    if (p->mode == 4 && n % 3)
        elm_gltf_log(c, 1, "%s: TRIANGLES with %llu %s (not a multiple of 3): the last %llu ignored", elem,
                 (unsigned long long)n, p->indices >= 0 ? "indices" : "vertices", (unsigned long long)(n % 3));

    /* 1. the element list, checked against the vertex count */
    t->src = alloc_array(n, sizeof *t->src);
    if (!t->src)
        return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", elem);
    if (p->indices >= 0) {
        snprintf(what, sizeof what, "indices of %s", elem);
        TRY(elm_gltf_read_uints(c, (uint32_t)p->indices, t->src, what));
        for (uint64_t k = 0; k < n; k++)
            if (t->src[k] >= nv)
                return elm_gltf_fail(c, ELM_ERR_INVALID_SCENE, "accessors[%lld]: index %u (element %llu) >= vertex count %llu (indices of %s)",
                                 (long long)p->indices, t->src[k], (unsigned long long)k, (unsigned long long)nv, elem);
    } else {
        for (uint64_t k = 0; k < n; k++)
            t->src[k] = (uint32_t)k;
    }

    /* 2. triangle list, per the glTF spec's vertex order */
    t->tri = alloc_array(ntri * 3, sizeof *t->tri);
    if (!t->tri)
        return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", elem);
    for (uint64_t i = 0; i < ntri; i++) {
        uint32_t *o = t->tri + 3 * i;
        if (p->mode == 4) {
            o[0] = t->src[3 * i]; o[1] = t->src[3 * i + 1]; o[2] = t->src[3 * i + 2];
        } else if (p->mode == 5) {
            /* p_i = {v_i, v_{i+(1+i%2)}, v_{i+(2-i%2)}} */
            o[0] = t->src[i];
            o[1] = t->src[i + 1 + (i % 2)];
            o[2] = t->src[i + 2 - (i % 2)];
        } else {
            /* p_i = {v_{i+1}, v_{i+2}, v_0} */
            o[0] = t->src[i + 1]; o[1] = t->src[i + 2]; o[2] = t->src[0];
        }
    }

    /* 3. attributes */
    t->pos = alloc_array(nv * 3, sizeof(float));
    if (!t->pos)
        return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", elem);
    snprintf(what, sizeof what, "POSITION of %s", elem);
    TRY(elm_gltf_read_floats(c, (uint32_t)p->position, t->pos, what));
    if (p->normal >= 0) {
        t->nrm = alloc_array(nv * 3, sizeof(float));
        if (!t->nrm)
            return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", elem);
        snprintf(what, sizeof what, "NORMAL of %s", elem);
        TRY(elm_gltf_read_floats(c, (uint32_t)p->normal, t->nrm, what));
    }
    for (int k = 0; k < 2; k++) {
        if (p->texcoord[k] < 0)
            continue;
        t->uv[k] = alloc_array(nv * 2, sizeof(float));
        if (!t->uv[k])
            return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", elem);
        snprintf(what, sizeof what, "TEXCOORD_%d of %s", k, elem);
        TRY(elm_gltf_read_floats(c, (uint32_t)p->texcoord[k], t->uv[k], what));
    }
    if (p->color >= 0) {
        const gltf_accessor *a = &c->accessors[p->color];
        t->col = alloc_array(nv * 4, sizeof(float));
        if (!t->col)
            return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", elem);
        snprintf(what, sizeof what, "COLOR_0 of %s", elem);
        TRY(elm_gltf_read_floats(c, (uint32_t)p->color, t->col, what));
        if (a->ncomp == 3)      /* expand RGB in place, back to front: alpha 1 */
            for (uint64_t v = nv; v-- > 0;) {
                float r = t->col[3 * v], g = t->col[3 * v + 1], b = t->col[3 * v + 2];
                t->col[4 * v] = r; t->col[4 * v + 1] = g; t->col[4 * v + 2] = b; t->col[4 * v + 3] = 1.0f;
            }
    }

    if (tangents && p->tangent >= 0 && p->normal >= 0) {
        t->tan = alloc_array(nv * 4, sizeof(float));
        if (!t->tan)
            return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", elem);
        snprintf(what, sizeof what, "TANGENT of %s", elem);
        TRY(elm_gltf_read_floats(c, (uint32_t)p->tangent, t->tan, what));
        TRY(check_tangents(c, p, elem, nv, t->tan));
    }

    /* 4. the output arrays */
    out->material = p->material;
    if (p->normal >= 0) {
        /* Indexed as written; normals normalized, zero ones replaced by the
         * (area-weighted) normal of the faces that use the vertex. */
        out->vertex_count = (uint32_t)nv;
        out->index_count = (uint32_t)(ntri * 3);
        out->positions = t->pos; t->pos = NULL;
        out->normals = t->nrm; t->nrm = NULL;
        out->texcoords[0] = t->uv[0]; t->uv[0] = NULL;
        out->texcoords[1] = t->uv[1]; t->uv[1] = NULL;
        out->colors = t->col; t->col = NULL;
        out->tangents = t->tan; t->tan = NULL;
        out->indices = t->tri; t->tri = NULL;
        double *acc = NULL;
        uint64_t zero = 0;
        for (uint64_t v = 0; v < nv; v++) {
            double nn[3] = { out->normals[3 * v], out->normals[3 * v + 1], out->normals[3 * v + 2] };
            if (normalize3(nn)) {
                for (int k = 0; k < 3; k++)
                    out->normals[3 * v + k] = (float)nn[k];
            } else {
                out->normals[3 * v] = out->normals[3 * v + 1] = out->normals[3 * v + 2] = 0.0f;
                zero++;
            }
        }
        if (zero) {
            acc = calloc((size_t)nv * 3, sizeof *acc);
            if (!acc)
                return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", elem);
            for (uint64_t i = 0; i < ntri; i++) {
                const uint32_t *tv = out->indices + 3 * i;
                double fn[3];
                face_normal(out->positions, tv[0], tv[1], tv[2], fn);
                for (int j = 0; j < 3; j++)
                    if (out->normals[3 * tv[j]] == 0 && out->normals[3 * tv[j] + 1] == 0 && out->normals[3 * tv[j] + 2] == 0)
                        for (int k = 0; k < 3; k++)
                            acc[3 * tv[j] + k] += fn[k];
            }
            for (uint64_t v = 0; v < nv; v++) {
                if (out->normals[3 * v] != 0 || out->normals[3 * v + 1] != 0 || out->normals[3 * v + 2] != 0)
                    continue;
                double nn[3] = { acc[3 * v], acc[3 * v + 1], acc[3 * v + 2] };
                if (!normalize3(nn)) {
                    nn[0] = 0; nn[1] = 0; nn[2] = 1;
                }
                for (int k = 0; k < 3; k++)
                    out->normals[3 * v + k] = (float)nn[k];
            }
            free(acc);
            elm_gltf_log(c, 3, "%s: %llu zero-length normals replaced by face normals", elem, (unsigned long long)zero);
        }
    } else {
        /* No NORMAL: flat shading; each triangle gets its own three vertices. */
        uint64_t onv = ntri * 3;
        out->vertex_count = (uint32_t)onv;
        out->index_count = (uint32_t)onv;
        out->positions = alloc_array(onv * 3, sizeof(float));
        out->normals = alloc_array(onv * 3, sizeof(float));
        out->indices = alloc_array(onv, sizeof(uint32_t));
        for (int k = 0; k < 2; k++)
            if (t->uv[k])
                out->texcoords[k] = alloc_array(onv * 2, sizeof(float));
        if (t->col)
            out->colors = alloc_array(onv * 4, sizeof(float));
        if (!out->positions || !out->normals || !out->indices || (t->uv[0] && !out->texcoords[0]) ||
            (t->uv[1] && !out->texcoords[1]) || (t->col && !out->colors))
            return elm_gltf_fail(c, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", elem);
        for (uint64_t i = 0; i < ntri; i++) {
            const uint32_t *tv = t->tri + 3 * i;
            double fn[3];
            face_normal(t->pos, tv[0], tv[1], tv[2], fn);
            if (!normalize3(fn)) {
                fn[0] = 0; fn[1] = 0; fn[2] = 1;
            }
            for (int j = 0; j < 3; j++) {
                uint64_t o = 3 * i + j, s = tv[j];
                out->indices[o] = (uint32_t)o;
                for (int k = 0; k < 3; k++) {
                    out->positions[3 * o + k] = t->pos[3 * s + k];
                    out->normals[3 * o + k] = (float)fn[k];
                }
                for (int u = 0; u < 2; u++)
                    if (t->uv[u]) {
                        out->texcoords[u][2 * o] = t->uv[u][2 * s];
                        out->texcoords[u][2 * o + 1] = t->uv[u][2 * s + 1];
                    }
                if (t->col)
                    for (int k = 0; k < 4; k++)
                        out->colors[4 * o + k] = t->col[4 * s + k];
            }
        }
    }

    /* 5. local bounds */
    for (int k = 0; k < 3; k++) {
        out->bounds_min[k] = INFINITY;
        out->bounds_max[k] = -INFINITY;
    }
    for (uint64_t v = 0; v < out->vertex_count; v++)
        for (int k = 0; k < 3; k++) {
            float x = out->positions[3 * v + k];
            if (x < out->bounds_min[k]) out->bounds_min[k] = x;
            if (x > out->bounds_max[k]) out->bounds_max[k] = x;
        }
    if (!out->vertex_count)
        for (int k = 0; k < 3; k++)
            out->bounds_min[k] = out->bounds_max[k] = 0.0f;
    return ELM_OK;
}

elm_status elm_gltf_build_primitive(gltf_ctx *c, const gltf_prim *p, const char *elem, int tangents,
                                elm_primitive *out)
{
    prim_tmp t;
    memset(&t, 0, sizeof t);
    memset(out, 0, sizeof *out);
    elm_status st = build(c, p, elem, tangents, out, &t);
    tmp_free(&t);
    if (st != ELM_OK) {
        free(out->positions);
        free(out->normals);
        free(out->texcoords[0]);
        free(out->texcoords[1]);
        free(out->colors);
        free(out->tangents);
        free(out->indices);
        memset(out, 0, sizeof *out);
    }
    return st;
}
