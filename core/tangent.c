/* tangent.c - per-vertex tangents by MikkTSpace's rules (Morten Mikkelsen,
 * "Simulation of Wrinkled Surfaces Revisited", 2008), for normal textures
 * of primitives that have no TANGENT (glTF 2.0, 3.7.2.1: "client
 * implementations SHOULD calculate tangents using default MikkTSpace
 * algorithms"). Written from the description, not from mikktspace.c:
 *   - each triangle's tangent is dP/du from its UV derivatives:
 *     T = (e1 dv2 - e2 dv1) / det, B = dP/dv = (e2 du1 - e1 du2) / det,
 *     det = du1 dv2 - du2 dv1 (e1, e2 the edges from corner 0);
 *   - per corner, T is projected into the plane of the vertex normal,
 *     normalized, and weighted by the triangle's angle at that corner;
 *   - corners are accumulated over all vertices that share position,
 *     normal and uv (MikkTSpace welds such vertices), separately for the
 *     two orientations (the sign of -B against cross(N, T)), so that
 *     mirrored UV islands do not cancel;
 *   - glTF's v runs down the image, and the bitangent cross(N, T) w
 *     points up it (the normal texture's green axis; the MikkTSpace
 *     tangents that exporters write, e.g. Blender's, which runs MikkTSpace
 *     on v up): w = +1 when cross(N, T) points along -dP/dv;
 *   - a vertex takes the orientation most of its corners' angle has
 *     (a vertex that carries both would need splitting, which an indexed
 *     primitive cannot express: the minority's corners are shaded with
 *     the majority's sign), w = that sign, and T is made orthogonal to N
 *     (Gram-Schmidt) and unit;
 *   - triangles with degenerate UVs (det ~ 0) or no area contribute
 *     nothing; a vertex left without any tangent gets a stable one: the
 *     x axis (the y axis when N is within 26 degrees of x) made orthogonal
 *     to N, w = +1. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "internal.h"

/* v minus its component along unit n, normalized; 0 when nothing is left */
static int orthogonal(double v[3], const double n[3])
{
    double d = elm_dot3(v, n);
    for (int k = 0; k < 3; k++)
        v[k] -= d * n[k];
    return elm_normalize3(v);
}

/* The welding key of vertex v: position, normal, uv (0 when absent). */
static void vkey(const elm_primitive *p, const float *uv, uint32_t v, float key[8])
{
    for (int k = 0; k < 3; k++) {
        key[k] = p->positions[3 * (size_t)v + k] + 0.0f;    /* -0 welds with +0 */
        key[3 + k] = p->normals[3 * (size_t)v + k] + 0.0f;
    }
    key[6] = uv ? uv[2 * (size_t)v] + 0.0f : 0.0f;
    key[7] = uv ? uv[2 * (size_t)v + 1] + 0.0f : 0.0f;
}

static uint64_t khash(const float key[8])
{
    uint64_t h = 0xcbf29ce484222325ULL;
    const unsigned char *b = (const unsigned char *)key;
    for (size_t i = 0; i < 8 * sizeof(float); i++)
        h = (h ^ b[i]) * 0x100000001b3ULL;
    return h;
}

/* group[v]: the index of v's welded group (the first vertex with its key).
 * Returns 0 when out of memory. */
static int weld(const elm_primitive *p, const float *uv, uint32_t *group)
{
    uint32_t nv = p->vertex_count;
    size_t cap = 16;
    while (cap < 2 * (size_t)nv)
        cap *= 2;
    uint32_t *slot = malloc(cap * sizeof *slot);
    if (!slot)
        return 0;
    memset(slot, 0xff, cap * sizeof *slot);
    for (uint32_t v = 0; v < nv; v++) {
        float key[8], other[8];
        vkey(p, uv, v, key);
        size_t h = (size_t)khash(key) & (cap - 1);
        for (;;) {
            if (slot[h] == UINT32_MAX) {
                slot[h] = v;
                group[v] = v;
                break;
            }
            vkey(p, uv, slot[h], other);
            if (memcmp(key, other, sizeof key) == 0) {
                group[v] = slot[h];
                break;
            }
            h = (h + 1) & (cap - 1);
        }
    }
    free(slot);
    return 1;
}

static void fallback(const double n[3], float out[4])
{
    double t[3] = { 1, 0, 0 };
    if (fabs(n[0]) > 0.9) {
        t[0] = 0;
        t[1] = 1;
    }
    if (!orthogonal(t, n)) {
        t[0] = 1;
        t[1] = t[2] = 0;
    }
    for (int k = 0; k < 3; k++)
        out[k] = (float)t[k];
    out[3] = 1.0f;
}

static void vnormal(const elm_primitive *p, uint32_t v, double n[3])
{
    for (int k = 0; k < 3; k++)
        n[k] = p->normals[3 * (size_t)v + k];
    if (!elm_normalize3(n)) {
        n[0] = n[1] = 0;
        n[2] = 1;
    }
}

elm_status elm_tangents_generate(elm_primitive *prim, uint32_t texcoord, uint32_t *out_fallback)
{
    if (out_fallback)
        *out_fallback = 0;
    if (!prim || texcoord > 1 || (prim->vertex_count && (!prim->positions || !prim->normals)) ||
        prim->index_count % 3 || (prim->index_count && !prim->indices))
        return ELM_ERR_INVALID_ARGUMENT;
    uint32_t nv = prim->vertex_count;
    for (uint32_t i = 0; i < prim->index_count; i++)
        if (prim->indices[i] >= nv)
            return ELM_ERR_INVALID_ARGUMENT;
    const float *uv = prim->texcoords[texcoord];
    size_t n = nv ? nv : 1;
    float *out = malloc(n * 4 * sizeof *out);
    uint32_t *group = malloc(n * sizeof *group);
    double *acc = calloc(n * 6, sizeof *acc);       /* per group: T of orientation +, T of - */
    double *vote = calloc(n * 2, sizeof *vote);     /* per vertex: angle of corners +, - */
    if (!out || !group || !acc || !vote || !weld(prim, uv, group)) {
        free(out);
        free(group);
        free(acc);
        free(vote);
        return ELM_ERR_OUT_OF_MEMORY;
    }
    for (uint32_t t = 0; uv && t + 2 < prim->index_count + 0u; t += 3) {
        const uint32_t *tri = prim->indices + t;
        double P[3][3], U[3][2];
        for (int c = 0; c < 3; c++) {
            for (int k = 0; k < 3; k++)
                P[c][k] = prim->positions[3 * (size_t)tri[c] + k];
            U[c][0] = uv[2 * (size_t)tri[c]];
            U[c][1] = uv[2 * (size_t)tri[c] + 1];
        }
        double e1[3], e2[3];
        for (int k = 0; k < 3; k++) {
            e1[k] = P[1][k] - P[0][k];
            e2[k] = P[2][k] - P[0][k];
        }
        double du1 = U[1][0] - U[0][0], dv1 = U[1][1] - U[0][1];
        double du2 = U[2][0] - U[0][0], dv2 = U[2][1] - U[0][1];
        double det = du1 * dv2 - du2 * dv1;
        double scale = fabs(du1 * dv2) + fabs(du2 * dv1);
        if (!(fabs(det) > 1e-9 * scale) || !isfinite(det))
            continue;           /* degenerate in uv: no information */
        double T[3], B[3];
        for (int k = 0; k < 3; k++) {
            T[k] = (e1[k] * dv2 - e2[k] * dv1) / det;
            B[k] = (e2[k] * du1 - e1[k] * du2) / det;
        }
        for (int c = 0; c < 3; c++) {
            /* the triangle's angle at corner c */
            double a[3], b[3];
            for (int k = 0; k < 3; k++) {
                a[k] = P[(c + 1) % 3][k] - P[c][k];
                b[k] = P[(c + 2) % 3][k] - P[c][k];
            }
            if (!elm_normalize3(a) || !elm_normalize3(b))
                continue;       /* no area */
            double cs = elm_dot3(a, b);
            double angle = acos(cs < -1 ? -1 : cs > 1 ? 1 : cs);
            if (!(angle > 0))
                continue;
            uint32_t v = tri[c];
            double nrm[3], tc[3] = { T[0], T[1], T[2] }, nt[3];
            vnormal(prim, v, nrm);
            if (!orthogonal(tc, nrm))
                continue;
            elm_cross3(nrm, tc, nt);
            int neg = elm_dot3(nt, B) > 0;      /* cross(N, T) down the image: mirrored */
            double *g = acc + 6 * (size_t)group[v] + 3 * neg;
            for (int k = 0; k < 3; k++)
                g[k] += angle * tc[k];
            vote[2 * (size_t)v + neg] += angle;
        }
    }
    uint32_t fell = 0;
    for (uint32_t v = 0; v < nv; v++) {
        double nrm[3];
        vnormal(prim, v, nrm);
        int neg = vote[2 * (size_t)v + 1] > vote[2 * (size_t)v];
        const double *g = acc + 6 * (size_t)group[v] + 3 * neg;
        double t[3] = { g[0], g[1], g[2] };
        if (!(vote[2 * (size_t)v] + vote[2 * (size_t)v + 1] > 0)) {
            /* no corner of its own: what its welded group found */
            neg = !(g[0] || g[1] || g[2]);
            g = acc + 6 * (size_t)group[v] + 3 * neg;
            t[0] = g[0]; t[1] = g[1]; t[2] = g[2];
        }
        if (!orthogonal(t, nrm)) {
            fallback(nrm, out + 4 * (size_t)v);
            fell++;
            continue;
        }
        for (int k = 0; k < 3; k++)
            out[4 * (size_t)v + k] = (float)t[k];
        out[4 * (size_t)v + 3] = neg ? -1.0f : 1.0f;
    }
    free(group);
    free(acc);
    free(vote);
    free(prim->tangents);
    prim->tangents = out;
    if (out_fallback)
        *out_fallback = fell;
    return ELM_OK;
}
