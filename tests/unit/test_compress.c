/* test_compress.c - compressed geometry: EXT_meshopt_compression (files
 * written here with meshoptimizer's own encoders, every mode and filter,
 * compared with the data encoded) and KHR_draco_mesh_compression (the
 * third-party Draco scenes against their uncompressed versions), and the
 * hostile cases of both: truncated and corrupt data, counts that lie,
 * gigantic declared sizes. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <meshoptimizer.h>

#include "../../core/elm.h"
#include "../../formats/formats.h"
#include "check.h"

static char tmpdir[256];

static const char *P(const char *name)
{
    static char buf[4][512];
    static int k;
    k = (k + 1) % 4;
    snprintf(buf[k], sizeof buf[k], "%s/%s", tmpdir, name);
    return buf[k];
}

static void write_file(const char *name, const void *data, size_t n)
{
    FILE *f = fopen(P(name), "wb");
    CHECK(f != NULL);
    if (!f)
        return;
    CHECK(fwrite(data, 1, n, f) == n);
    CHECK(fclose(f) == 0);
}

static elm_status load(const char *path, const elm_limits *lim, elm_scene **out, elm_error *err)
{
    elm_gltf_desc d;
    memset(&d, 0, sizeof d);
    d.path = path;
    if (lim)
        d.limits = *lim;
    return elm_gltf_load(&d, out, err);
}

static elm_scene *load_ok(const char *path)
{
    elm_scene *s = NULL;
    elm_error err = { 0 };
    elm_status st = load(path, NULL, &s, &err);
    CHECK_MSG(st == ELM_OK && s, "%s: status %d: %s", path, st, err.message);
    return st == ELM_OK ? s : NULL;
}

/* The load fails with st, a message starting with the path and holding a and b. */
static void expect_fail(const char *path, const elm_limits *lim, elm_status st, const char *a, const char *b)
{
    elm_scene *s = NULL;
    elm_error err = { 0 };
    elm_status got = load(path, lim, &s, &err);
    CHECK_MSG(got == st, "%s: expected status %d, got %d: %s", path, st, got, err.message);
    CHECK(s == NULL);
    if (s)
        elm_scene_destroy(s);
    CHECK_MSG(strncmp(err.message, path, strlen(path)) == 0, "message does not start with the path: %s", err.message);
    CHECK_MSG(strstr(err.message, a) != NULL, "message lacks \"%s\": %s", a, err.message);
    CHECK_MSG(!b || strstr(err.message, b) != NULL, "message lacks \"%s\": %s", b, err.message);
}

/* ------------------------------------------------------------ meshopt */

#define GRID 17                         /* vertices per side */
#define NV (GRID * GRID)
#define NT (2 * (GRID - 1) * (GRID - 1))

static float pos[NV * 3], nrm[NV * 4], uv[NV * 2];
static uint32_t idx[NT * 3];

static void make_mesh(void)
{
    for (int j = 0; j < GRID; j++)
        for (int i = 0; i < GRID; i++) {
            int v = j * GRID + i;
            float x = (float)i / (GRID - 1) * 2 - 1, z = (float)j / (GRID - 1) * 2 - 1;
            float y = 0.25f * expf(-3 * (x * x + z * z));
            pos[3 * v] = x; pos[3 * v + 1] = y; pos[3 * v + 2] = z;
            /* the analytic normal of the bump */
            float dx = -6 * x * y, dz = -6 * z * y, l = sqrtf(dx * dx + 1 + dz * dz);
            nrm[4 * v] = -dx / l; nrm[4 * v + 1] = 1 / l; nrm[4 * v + 2] = -dz / l; nrm[4 * v + 3] = 0;
            uv[2 * v] = (float)i / (GRID - 1) * 3.0f; uv[2 * v + 1] = (float)j / (GRID - 1) * 0.001f + 0.5f;
        }
    int t = 0;
    for (int j = 0; j + 1 < GRID; j++)
        for (int i = 0; i + 1 < GRID; i++) {
            uint32_t a = (uint32_t)(j * GRID + i), b = a + 1, c = a + GRID, d = c + 1;
            idx[t++] = a; idx[t++] = c; idx[t++] = b;
            idx[t++] = b; idx[t++] = c; idx[t++] = d;
        }
}

/* The compressed streams, one after the other (each 4-aligned), in bin. */
static uint8_t bin[1 << 17];
static size_t bin_n;
static struct { size_t off, len; } seg[5];

static void put(int k, const uint8_t *d, size_t n)
{
    seg[k].off = bin_n;
    seg[k].len = n;
    memcpy(bin + bin_n, d, n);
    bin_n += (n + 3) & ~(size_t)3;
}

static void encode_all(void)
{
    static uint8_t tmp[1 << 16], filt[NV * 8];
    size_t n;
    bin_n = 0;
    n = meshopt_encodeVertexBuffer(tmp, sizeof tmp, pos, NV, 12);
    put(0, tmp, n);
    meshopt_encodeFilterOct(filt, NV, 4, 8, nrm);
    n = meshopt_encodeVertexBuffer(tmp, sizeof tmp, filt, NV, 4);
    put(1, tmp, n);
    meshopt_encodeFilterExp(filt, NV, 8, 15, uv);
    n = meshopt_encodeVertexBuffer(tmp, sizeof tmp, filt, NV, 8);
    put(2, tmp, n);
    n = meshopt_encodeIndexBuffer(tmp, sizeof tmp, idx, NT * 3);
    put(3, tmp, n);
    n = meshopt_encodeIndexSequence(tmp, sizeof tmp, idx, NT * 3);
    put(4, tmp, n);
}

/* Knobs for the hostile variants (0: as encoded). */
typedef struct variant {
    long len_delta[5];        /* added to a stream's byteLength */
    long count_delta;         /* added to the positions' count */
    const char *mode3;        /* mode of the index stream */
    int stride0;              /* byteStride of the positions (0: 12) */
    const char *fallback_ext; /* the fallback buffer's extensions object */
    const char *fallback_len; /* the fallback buffer's byteLength (NULL: 65536) */
    const char *view0;        /* replaces bufferViews[0] entirely */
} variant;

static const char *write_meshopt(const char *name, const variant *w)
{
    static char json[8192];
    char views[4096], v0[512];
    const long stride0 = w->stride0 ? w->stride0 : 12;
    snprintf(v0, sizeof v0,
             "{\"buffer\":1,\"byteOffset\":0,\"byteLength\":%ld,\"byteStride\":%ld,"
             "\"extensions\":{\"EXT_meshopt_compression\":{\"buffer\":0,\"byteOffset\":%zu,\"byteLength\":%ld,"
             "\"byteStride\":%ld,\"mode\":\"ATTRIBUTES\",\"count\":%ld}}}",
             (NV + w->count_delta) * stride0, stride0, seg[0].off, (long)seg[0].len + w->len_delta[0], stride0,
             (long)NV + w->count_delta);
    snprintf(views, sizeof views,
             "%s,"
             "{\"buffer\":1,\"byteOffset\":8192,\"byteLength\":%d,\"byteStride\":4,"
             "\"extensions\":{\"EXT_meshopt_compression\":{\"buffer\":0,\"byteOffset\":%zu,\"byteLength\":%ld,"
             "\"byteStride\":4,\"mode\":\"ATTRIBUTES\",\"filter\":\"OCTAHEDRAL\",\"count\":%d}}},"
             "{\"buffer\":1,\"byteOffset\":12288,\"byteLength\":%d,\"byteStride\":8,"
             "\"extensions\":{\"EXT_meshopt_compression\":{\"buffer\":0,\"byteOffset\":%zu,\"byteLength\":%ld,"
             "\"byteStride\":8,\"mode\":\"ATTRIBUTES\",\"filter\":\"EXPONENTIAL\",\"count\":%d}}},"
             "{\"buffer\":1,\"byteOffset\":16384,\"byteLength\":%d,"
             "\"extensions\":{\"EXT_meshopt_compression\":{\"buffer\":0,\"byteOffset\":%zu,\"byteLength\":%ld,"
             "\"byteStride\":4,\"mode\":\"%s\",\"count\":%d}}},"
             "{\"buffer\":1,\"byteOffset\":32768,\"byteLength\":%d,"
             "\"extensions\":{\"EXT_meshopt_compression\":{\"buffer\":0,\"byteOffset\":%zu,\"byteLength\":%ld,"
             "\"byteStride\":4,\"mode\":\"INDICES\",\"count\":%d}}}",
             w->view0 ? w->view0 : v0,
             NV * 4, seg[1].off, (long)seg[1].len + w->len_delta[1], NV,
             NV * 8, seg[2].off, (long)seg[2].len + w->len_delta[2], NV,
             NT * 12, seg[3].off, (long)seg[3].len + w->len_delta[3], w->mode3 ? w->mode3 : "TRIANGLES", NT * 3,
             NT * 12, seg[4].off, (long)seg[4].len + w->len_delta[4], NT * 3);
    char bin_name[64];
    snprintf(bin_name, sizeof bin_name, "%s.bin", name);
    snprintf(json, sizeof json,
             "{\"asset\":{\"version\":\"2.0\"},"
             "\"extensionsUsed\":[\"EXT_meshopt_compression\",\"KHR_mesh_quantization\"],"
             "\"extensionsRequired\":[\"EXT_meshopt_compression\",\"KHR_mesh_quantization\"],"
             "\"buffers\":[{\"uri\":\"%s\",\"byteLength\":%zu},{\"byteLength\":%s%s}],"
             "\"bufferViews\":[%s],"
             "\"accessors\":["
             "{\"bufferView\":0,\"componentType\":5126,\"count\":%d,\"type\":\"VEC3\"},"
             "{\"bufferView\":1,\"componentType\":5120,\"normalized\":true,\"count\":%d,\"type\":\"VEC3\"},"
             "{\"bufferView\":2,\"componentType\":5126,\"count\":%d,\"type\":\"VEC2\"},"
             "{\"bufferView\":3,\"componentType\":5125,\"count\":%d,\"type\":\"SCALAR\"},"
             "{\"bufferView\":4,\"componentType\":5125,\"count\":%d,\"type\":\"SCALAR\"}],"
             "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0,\"NORMAL\":1,\"TEXCOORD_0\":2},\"indices\":3},"
             "{\"attributes\":{\"POSITION\":0,\"NORMAL\":1},\"indices\":4}]}],"
             "\"nodes\":[{\"mesh\":0}],\"scenes\":[{\"nodes\":[0]}],\"scene\":0}",
             bin_name, bin_n, w->fallback_len ? w->fallback_len : "65536",
             w->fallback_ext ? w->fallback_ext : ",\"extensions\":{\"EXT_meshopt_compression\":{\"fallback\":true}}",
             views, NV, NV, NV, NT * 3, NT * 3);
    write_file(bin_name, bin, bin_n);
    char gltf[64];
    snprintf(gltf, sizeof gltf, "%s.gltf", name);
    write_file(gltf, json, strlen(json));
    return P(gltf);
}

/* Triangle t of the primitive equals triangle t written, up to rotation
 * (the TRIANGLES codec may rotate a triangle's indices, keeping its winding). */
static int same_triangles(const elm_primitive *p, int exact)
{
    if (p->index_count != NT * 3)
        return 0;
    for (int t = 0; t < NT; t++) {
        const uint32_t *a = p->indices + 3 * t, *b = idx + 3 * t;
        int ok = 0;
        for (int r = 0; r < (exact ? 1 : 3); r++)
            if (a[0] == b[r] && a[1] == b[(r + 1) % 3] && a[2] == b[(r + 2) % 3])
                ok = 1;
        if (!ok)
            return 0;
    }
    return 1;
}

static void test_meshopt(void)
{
    make_mesh();
    encode_all();
    variant w0;
    memset(&w0, 0, sizeof w0);
    elm_scene *s = load_ok(write_meshopt("mo", &w0));
    if (s) {
        CHECK(s->mesh_count == 1 && s->meshes[0].primitive_count == 2);
        const elm_primitive *p = &s->meshes[0].primitives[0], *q = &s->meshes[0].primitives[1];
        CHECK(p->vertex_count == NV && q->vertex_count == NV);
        /* ATTRIBUTES: lossless, in order */
        CHECK(memcmp(p->positions, pos, sizeof pos) == 0);
        CHECK(memcmp(q->positions, pos, sizeof pos) == 0);
        /* TRIANGLES: the same triangles; INDICES: the same indices */
        CHECK(same_triangles(p, 0));
        CHECK(same_triangles(q, 1));
        /* OCTAHEDRAL, 8 bits: within 0.02 of the analytic normal */
        double worst = 0, worst_uv = 0;
        for (int v = 0; v < NV; v++) {
            for (int k = 0; k < 3; k++)
                worst = fmax(worst, fabs(p->normals[3 * v + k] - nrm[4 * v + k]));
            /* EXPONENTIAL, 15-bit mantissa, one exponent per element:
             * 2^-14 of the element's largest component */
            double big = fmax(fabs(uv[2 * v]), fabs(uv[2 * v + 1]));
            for (int k = 0; k < 2; k++)
                worst_uv = fmax(worst_uv, fabs(p->texcoords[0][2 * v + k] - uv[2 * v + k]) / big);
        }
        CHECK_MSG(worst < 0.02, "octahedral normals off by %g", worst);
        CHECK_MSG(worst_uv <= 1.0 / 16384, "exponential texcoords off by %g (relative)", worst_uv);
        CHECK_MSG(worst_uv > 0, "the exponential filter changed nothing (was it applied?)");
        elm_scene_destroy(s);
    }

    /* without a uri, the fallback buffer needs no "fallback": true when the
     * extension is declared */
    variant w = w0;
    w.fallback_ext = "";
    s = load_ok(write_meshopt("mo-plain-fallback", &w));
    elm_scene_destroy(s);
    /* ... and its declared size is never allocated */
    w = w0;
    w.fallback_len = "4611686018427387904";
    s = load_ok(write_meshopt("mo-huge-fallback", &w));
    elm_scene_destroy(s);

    /* truncated streams, for each mode */
    for (int k = 0; k < 5; k++) {
        char name[32];
        snprintf(name, sizeof name, "mo-trunc%d", k);
        w = w0;
        w.len_delta[k] = -8;
        char elem[32];
        snprintf(elem, sizeof elem, "bufferViews[%d]", k);
        expect_fail(write_meshopt(name, &w), NULL, ELM_ERR_INVALID_SCENE, elem, "corrupt or truncated");
    }
    /* a corrupt header byte */
    uint8_t save = bin[seg[0].off];
    bin[seg[0].off] = 0x55;
    expect_fail(write_meshopt("mo-header", &w0), NULL, ELM_ERR_INVALID_SCENE, "bufferViews[0]", "meshoptimizer error");
    bin[seg[0].off] = save;
    /* a compressed range beyond its buffer */
    w = w0;
    w.len_delta[2] = 100000;
    expect_fail(write_meshopt("mo-range", &w), NULL, ELM_ERR_INVALID_SCENE, "bufferViews[2].extensions.EXT_meshopt_compression",
                "exceeds buffers[0]");
    /* a count that lies: more elements than were encoded (the bufferView
     * and the accessor agree with it) */
    w = w0;
    w.count_delta = 64;
    expect_fail(write_meshopt("mo-count", &w), NULL, ELM_ERR_INVALID_SCENE, "bufferViews[0]", "corrupt or truncated");
    /* count * byteStride != the bufferView's byteLength */
    w = w0;
    w.view0 = "{\"buffer\":1,\"byteLength\":100,\"extensions\":{\"EXT_meshopt_compression\":{\"buffer\":0,"
              "\"byteLength\":10,\"byteStride\":12,\"mode\":\"ATTRIBUTES\",\"count\":9}}}";
    expect_fail(write_meshopt("mo-size", &w), NULL, ELM_ERR_INVALID_SCENE, "bufferViews[0]", "is not the bufferView's byteLength 100");
    /* the extension's rules */
    w = w0;
    w.stride0 = 14;
    expect_fail(write_meshopt("mo-stride", &w), NULL, ELM_ERR_INVALID_SCENE, "bufferViews[0]", "multiple of 4");
    w = w0;
    w.mode3 = "STRIPS";
    expect_fail(write_meshopt("mo-mode", &w), NULL, ELM_ERR_INVALID_SCENE, "bufferViews[3]", "mode 'STRIPS'");
    w = w0;
    w.view0 = "{\"buffer\":1,\"byteLength\":12,\"extensions\":{\"EXT_meshopt_compression\":{\"buffer\":0,"
              "\"byteLength\":10,\"byteStride\":12,\"mode\":\"ATTRIBUTES\",\"filter\":\"QUATERNION\",\"count\":1}}}";
    expect_fail(write_meshopt("mo-filter", &w), NULL, ELM_ERR_INVALID_SCENE, "bufferViews[0]", "filter QUATERNION");
    w = w0;
    w.view0 = "{\"buffer\":1,\"byteLength\":12,\"extensions\":{\"EXT_meshopt_compression\":{\"buffer\":1,"
              "\"byteLength\":10,\"byteStride\":12,\"mode\":\"ATTRIBUTES\",\"count\":1}}}";
    expect_fail(write_meshopt("mo-from-fallback", &w), NULL, ELM_ERR_INVALID_SCENE, "bufferViews[0]", "fallback buffer");
    /* a plain bufferView of the fallback buffer */
    w = w0;
    w.view0 = "{\"buffer\":1,\"byteLength\":3468}";
    expect_fail(write_meshopt("mo-plain", &w), NULL, ELM_ERR_INVALID_SCENE, "bufferViews[0]", "not compressed");
    /* gigantic declared sizes: refused by the memory budget before anything
     * is allocated */
    w = w0;
    w.fallback_len = "4611686018427387904";
    w.view0 = "{\"buffer\":1,\"byteLength\":1200000000000,\"byteStride\":12,\"extensions\":{\"EXT_meshopt_compression\":{\"buffer\":0,"
              "\"byteLength\":100,\"byteStride\":12,\"mode\":\"ATTRIBUTES\",\"count\":100000000000}}}";
    expect_fail(write_meshopt("mo-giant", &w), NULL, ELM_ERR_LIMIT, "bufferViews[0]", "memory budget");
    elm_limits lim;
    memset(&lim, 0, sizeof lim);
    lim.max_memory_bytes = 16384;
    expect_fail(write_meshopt("mo-budget", &w0), &lim, ELM_ERR_LIMIT, "EXT_meshopt_compression", "memory budget");
}

/* ------------------------------------------------------------ Draco */

static void bounds(const elm_scene *s, double lo[3], double hi[3])
{
    for (int k = 0; k < 3; k++) {
        lo[k] = INFINITY;
        hi[k] = -INFINITY;
    }
    for (uint32_t m = 0; m < s->mesh_count; m++)
        for (uint32_t p = 0; p < s->meshes[m].primitive_count; p++) {
            const elm_primitive *pr = &s->meshes[m].primitives[p];
            for (int k = 0; k < 3; k++) {
                lo[k] = fmin(lo[k], pr->bounds_min[k]);
                hi[k] = fmax(hi[k], pr->bounds_max[k]);
            }
        }
}

static int copy_file(const char *from, const char *to_name, const char *find, const char *repl)
{
    FILE *f = fopen(from, "rb");
    if (!f)
        return 0;
    static char buf[1 << 20];
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = 0;
    if (find) {
        char *at = strstr(buf, find);
        if (!at)
            return 0;
        static char out[1 << 20];
        size_t pre = (size_t)(at - buf);
        memcpy(out, buf, pre);
        strcpy(out + pre, repl);
        strcat(out, at + strlen(find));
        write_file(to_name, out, strlen(out));
    } else {
        write_file(to_name, buf, n);
    }
    return 1;
}

static void test_draco(void)
{
    const char *dir = check_scenes_dir();
    if (!dir)
        return;
    char a[4200], b[4200];
    snprintf(a, sizeof a, "%s/Duck/glTF-Draco/Duck.gltf", dir);
    snprintf(b, sizeof b, "%s/Duck/glTF-Binary/Duck.glb", dir);
    elm_scene *d = load_ok(a), *u = load_ok(b);
    if (d && u) {
        CHECK(elm_scene_triangle_count(d) == elm_scene_triangle_count(u));
        double dl[3], dh[3], ul[3], uh[3];
        bounds(d, dl, dh);
        bounds(u, ul, uh);
        /* 11-bit positions (Draco's default): within 1/2000 of the extent */
        for (int k = 0; k < 3; k++) {
            double tol = (uh[k] - ul[k]) / 2000;
            CHECK_NEAR(dl[k], ul[k], tol);
            CHECK_NEAR(dh[k], uh[k], tol);
        }
        const elm_primitive *p = &d->meshes[0].primitives[0];
        CHECK(p->normals && p->texcoords[0] && p->vertex_count == 2399);
        int unit = 1;
        for (uint32_t v = 0; p->normals && v < p->vertex_count; v++) {
            const float *n = p->normals + 3 * v;
            if (fabs(sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]) - 1) > 1e-4)
                unit = 0;
        }
        CHECK(unit);
    }
    elm_scene_destroy(d);
    elm_scene_destroy(u);

    /* hostile copies of Box/glTF-Draco (Box.bin: 120 bytes of Draco data) */
    snprintf(a, sizeof a, "%s/Box/glTF-Draco/Box.bin", dir);
    snprintf(b, sizeof b, "%s/Box/glTF-Draco/Box.gltf", dir);
    FILE *f = fopen(a, "rb");
    static uint8_t drc[4096];
    size_t n = f ? fread(drc, 1, sizeof drc, f) : 0;
    if (f)
        fclose(f);
    CHECK(n > 0);
    write_file("Box.bin", drc, n);
    CHECK(copy_file(b, "box.gltf", NULL, NULL));
    elm_scene *s = load_ok(P("box.gltf"));
    CHECK(s && elm_scene_triangle_count(s) == 12);
    elm_scene_destroy(s);
    /* a count that lies */
    CHECK(copy_file(b, "box-count.gltf", "\"count\": 36", "\"count\": 39"));
    expect_fail(P("box-count.gltf"), NULL, ELM_ERR_INVALID_SCENE, "meshes[0].primitives[0].extensions.KHR_draco_mesh_compression",
                "the accessors declare 24 vertices and 39 indices");
    /* an attribute id the data lacks */
    CHECK(copy_file(b, "box-id.gltf", "\"POSITION\": 1", "\"POSITION\": 7"));
    expect_fail(P("box-id.gltf"), NULL, ELM_ERR_INVALID_SCENE, "meshes[0].primitives[0]", "no attribute 7");
    /* truncated and corrupt data, at every length and at a few bytes */
    int failed_clean = 1;
    for (size_t cut = 0; cut < 118; cut += 3) {
        char repl[64];
        snprintf(repl, sizeof repl, "\"byteLength\": %zu", cut ? cut : 1);
        if (!copy_file(b, "box-cut.gltf", "\"byteLength\": 118", repl))
            failed_clean = 0;
        elm_scene *t = NULL;
        elm_error err = { 0 };
        elm_status st = load(P("box-cut.gltf"), NULL, &t, &err);
        if (st == ELM_OK)
            elm_scene_destroy(t);
        if (st != ELM_ERR_INVALID_SCENE || !strstr(err.message, "meshes[0].primitives[0]")) {
            failed_clean = 0;
            fprintf(stderr, "cut %zu: status %d: %s\n", cut, st, err.message);
        }
    }
    CHECK(failed_clean);
    write_file("Box.bin", drc, n);
}

int main(void)
{
    snprintf(tmpdir, sizeof tmpdir, "%s/elm-compress.XXXXXX", getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp");
    if (!mkdtemp(tmpdir)) {
        perror("mkdtemp");
        return 1;
    }
    test_meshopt();
    test_draco();
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmpdir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", tmpdir);
    return check_summary("test_compress");
}
