/* test_mapio.c - ELM files: EXR/PNG round trips, metadata, determinism,
 * independent readers (exrheader, oiiotool), I/O failures, hostile input. */
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <openexr.h>

#include "../../formats/formats.h"
#include "../../formats/meta.h"
#include "check.h"

static char tmpdir[256];

static const char *tpath(const char *name)
{
    static char buf[8][512];
    static int k;
    k = (k + 1) % 8;
    snprintf(buf[k], sizeof buf[k], "%s/%s", tmpdir, name);
    return buf[k];
}

static void fill_matrices(elm_map *m)
{
    /* A look-at-like view with values that are not exact in float. */
    double v[16] = {0.7071067811865476, -0.40824829046386296, 0.5773502691896257, 0,
                    0, 0.8164965809277259, 0.5773502691896258, 0,
                    -0.7071067811865475, -0.408248290463863, 0.5773502691896257, 0,
                    1.2345678901234567, -2.718281828459045, -17.320508075688775, 1};
    double p[16] = {1.7320508075688774, 0, 0, 0,
                    0, 1.7320508075688774, 0, 0,
                    0, 0, -1.0002000200020003, -1,
                    0, 0, -0.20002000200020003, 0};
    memcpy(m->view, v, sizeof v);
    memcpy(m->proj, p, sizeof p);
}

/* A synthetic map with known values: radiances from 0 through tiny
 * (half subnormal) to large (above the half range), depths in [0, 1],
 * and empty texels. */
static elm_map *make_map(elm_map_layout layout, uint32_t w, uint32_t h)
{
    elm_map *m = calloc(1, sizeof *m);
    m->layout = layout;
    m->width = w;
    m->height = h;
    m->pixels = malloc((size_t)w * h * 16);
    m->near_plane = 0.123456789012345678;
    m->far_plane = 987.65432101234567;
    m->bias_constant = 0.5;
    m->bias_slope = 1.0000000000000002;
    m->bias_absolute = 1e-7;
    m->empty_value = -1.0f;
    fill_matrices(m);
    for (uint32_t y = 0; y < h; y++)
        for (uint32_t x = 0; x < w; x++) {
            float *p = m->pixels + ((size_t)y * w + x) * 4;
            float s = (float)(x + 1) / (float)w, t = (float)(y + 1) / (float)h;
            p[0] = s * t * 3.75f;
            p[1] = powf(10.0f, -7.0f + 11.0f * s);     /* 1e-7 .. 1e4 */
            p[2] = (x % 7 == 0) ? 0.0f : 0.25f + t;
            p[3] = 0.1f + 0.8f * s * (1.0f - 0.5f * t) + 1e-7f * (float)(x ^ y);
            if ((x + 3 * y) % 11 == 0) {           /* empty texel */
                p[0] = p[1] = p[2] = 0.0f;
                p[3] = m->empty_value;
            }
        }
    /* special texels */
    float *p0 = m->pixels;
    p0[0] = 70000.0f;   /* above the half range: saturates */
    p0[1] = 65504.0f;
    p0[2] = 3e-6f;      /* half subnormal */
    p0[3] = 0.0f;
    if (w * h > 1) {
        float *p1 = m->pixels + 4;
        p1[0] = 1.0f;
        p1[1] = 1.0f;
        p1[2] = 1.0f;
        p1[3] = 1.0f;
    }
    return m;
}

static elm_write_desc make_desc(elm_out_format f)
{
    elm_write_desc d;
    memset(&d, 0, sizeof d);
    d.format = f;
    d.threads = 1;
    d.light_type = "spot";
    d.light_name = "Key light \xc3\xa9";
    d.digest = "0123456789abcdef";
    d.software = "elm-test 0.1.0";
    return d;
}

static elm_status write_file(const char *path, const elm_map *m, const elm_write_desc *d,
                             elm_error *err)
{
    int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0) {
        elm_errorf(err, ELM_ERR_IO, "open %s: %s", path, strerror(errno));
        return ELM_ERR_IO;
    }
    elm_status st = elm_map_write_fd(fd, m, d, err);
    close(fd);
    return st;
}

static unsigned char *slurp(const char *path, size_t *size)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    unsigned char *b = malloc((size_t)n + 1);
    if (fread(b, 1, (size_t)n, f) != (size_t)n) {
        free(b);
        fclose(f);
        return NULL;
    }
    fclose(f);
    *size = (size_t)n;
    return b;
}

static void spit(const char *path, const void *data, size_t size)
{
    FILE *f = fopen(path, "wb");
    fwrite(data, 1, size, f);
    fclose(f);
}

static int same_files(const char *a, const char *b)
{
    size_t na = 0, nb = 0;
    unsigned char *x = slurp(a, &na), *y = slurp(b, &nb);
    int same = x && y && na == nb && memcmp(x, y, na) == 0;
    free(x);
    free(y);
    return same;
}

static void check_meta(const elm_map *a, const elm_map *b, const char *name, const char *type,
                       const char *digest, const char *what)
{
    CHECK_MSG(b->layout == a->layout, "%s layout", what);
    CHECK_MSG(b->width == a->width && b->height == a->height, "%s dims %ux%u", what,
              (unsigned)b->width, (unsigned)b->height);
    CHECK_MSG(memcmp(&a->near_plane, &b->near_plane, sizeof(double)) == 0, "%s near %.17g", what,
              b->near_plane);
    CHECK_MSG(memcmp(&a->far_plane, &b->far_plane, sizeof(double)) == 0, "%s far", what);
    CHECK_MSG(memcmp(&a->bias_constant, &b->bias_constant, sizeof(double)) == 0, "%s biasC", what);
    CHECK_MSG(memcmp(&a->bias_slope, &b->bias_slope, sizeof(double)) == 0, "%s biasS", what);
    CHECK_MSG(memcmp(&a->bias_absolute, &b->bias_absolute, sizeof(double)) == 0, "%s biasA", what);
    CHECK_MSG(memcmp(a->view, b->view, sizeof a->view) == 0, "%s view", what);
    CHECK_MSG(memcmp(a->proj, b->proj, sizeof a->proj) == 0, "%s proj", what);
    CHECK_MSG(a->empty_value == b->empty_value, "%s empty %g", what, (double)b->empty_value);
    CHECK_MSG(strcmp(name, "Key light \xc3\xa9") == 0, "%s name '%s'", what, name);
    CHECK_MSG(strcmp(type, "spot") == 0, "%s type '%s'", what, type);
    CHECK_MSG(strcmp(digest, "0123456789abcdef") == 0, "%s digest '%s'", what, digest);
}

/* The half a float must become, computed independently of exr.c's bit
 * manipulation: round to nearest even on the half grid (spacing 2^-24
 * below 2^-14, else 2^(exponent - 10)), finite overflow saturating. */
static float expect_half(float v)
{
    if (!isfinite(v))
        return v;
    double a = fabs((double)v), q;
    if (a >= 65520.0)
        return copysignf(65504.0f, v);
    if (a < ldexp(1.0, -14)) {
        q = nearbyint(a * ldexp(1.0, 24)) * ldexp(1.0, -24);
    } else {
        int e;
        frexp(a, &e);                   /* a = m 2^e, m in [0.5, 1) */
        double ulp = ldexp(1.0, e - 11);
        q = nearbyint(a / ulp) * ulp;
    }
    return copysignf((float)q, v);
}

static double srgb_q(double c, double scale, double maxv)
{
    if (!(c > 0))
        return 0;
    double x = c * scale;
    if (x >= 1)
        return maxv;
    return floor(elm_srgb_oetf(x) * maxv + 0.5);
}

static void roundtrip(elm_map_layout layout, uint32_t w, uint32_t h, elm_out_format f,
                      const char *fname)
{
    elm_error err = { 0 };
    elm_map *m = make_map(layout, w, h);
    elm_write_desc d = make_desc(f);
    const char *path = tpath(fname);
    elm_status st = write_file(path, m, &d, &err);
    CHECK_MSG(st == ELM_OK, "write %s: %s", fname, err.message);
    elm_map *r = NULL;
    elm_map_info mi = { "", "", "" };
    const char *name = mi.light_name, *type = mi.light_type, *digest = mi.digest;
    st = elm_map_read(path, NULL, &r, &mi, &err);
    CHECK_MSG(st == ELM_OK && r, "read %s: %s", fname, err.message);
    if (st != ELM_OK || !r) {
        elm_map_destroy(m);
        return;
    }
    check_meta(m, r, name, type, digest, fname);
    size_t n = (size_t)w * h, bad_rgb = 0, bad_a = 0;
    double scale = 0;
    if (f == ELM_FORMAT_PNG8 || f == ELM_FORMAT_PNG16) {
        float mx = 0;
        for (size_t i = 0; i < n; i++)
            for (int c = 0; c < 3; c++)
                if (m->pixels[i * 4 + c] > mx)
                    mx = m->pixels[i * 4 + c];
        scale = 1.0 / mx;
    }
    for (size_t i = 0; i < n; i++) {
        const float *a = m->pixels + i * 4, *b = r->pixels + i * 4;
        if (f == ELM_FORMAT_EXR_FLOAT) {
            if (memcmp(a, b, 16) != 0)
                bad_rgb++;
        } else if (f == ELM_FORMAT_EXR) {
            for (int c = 0; c < 3; c++)
                if (b[c] != expect_half(a[c]))
                    bad_rgb++;
            if (memcmp(&a[3], &b[3], 4) != 0)
                bad_a++;
        } else {
            double maxv = f == ELM_FORMAT_PNG16 ? 65535.0 : 255.0;
            for (int c = 0; c < 3; c++) {
                /* decoding inverts exactly: re-encoding gives the same code */
                if (srgb_q(b[c], scale, maxv) != srgb_q(a[c], scale, maxv))
                    bad_rgb++;
            }
            double fa = a[3] == m->empty_value ? 0.0 : fmin(fmax(a[3], 0.0), 1.0);
            if (fabs(b[3] - fa) > 0.5 / maxv + 1e-7)
                bad_a++;
        }
    }
    CHECK_MSG(bad_rgb == 0, "%s: %zu RGB values off", fname, bad_rgb);
    CHECK_MSG(bad_a == 0, "%s: %zu A values off", fname, bad_a);
    if (f == ELM_FORMAT_EXR) {
        CHECK_MSG(r->pixels[0] == 65504.0f, "%s: 70000 saturates to 65504, got %g", fname,
                  (double)r->pixels[0]);
        CHECK(r->pixels[1] == 65504.0f);
    }
    elm_map_destroy(r);
    elm_map_destroy(m);
}

static void test_half_conversion(void)
{
    /* exr.c's float->half against a reference, through a FLOAT->HALF
     * write and read of many values (a 128 x 128 map). */
    uint32_t w = 128, h = 128;
    elm_map *m = make_map(ELM_LAYOUT_SINGLE, w, h);
    uint32_t seed = 12345;
    for (size_t i = 0; i < (size_t)w * h; i++)
        for (int c = 0; c < 3; c++) {
            seed = seed * 1664525u + 1013904223u;
            /* exponents over the whole half range, both signs, and ties */
            uint32_t bits = (seed & 0x807fffffu) | ((uint32_t)(100 + (seed >> 8) % 45) << 23);
            if (c == 1)
                bits &= ~0x0fffu, bits |= 0x1000u;          /* exact tie */
            float v;
            memcpy(&v, &bits, 4);
            m->pixels[i * 4 + c] = v;
        }
    elm_write_desc d = make_desc(ELM_FORMAT_EXR);
    d.compression = 1 + EXR_COMPRESSION_NONE;
    elm_error err = { 0 };
    const char *path = tpath("half.exr");
    CHECK_MSG(write_file(path, m, &d, &err) == ELM_OK, "%s", err.message);
    elm_map *r = NULL;
    CHECK_MSG(elm_map_read(path, NULL, &r, NULL, &err) == ELM_OK, "%s",
              err.message);
    size_t bad = 0;
    for (size_t i = 0; r && i < (size_t)w * h; i++)
        for (int c = 0; c < 3; c++) {
            float a = m->pixels[i * 4 + c], b = r->pixels[i * 4 + c];
            float e = expect_half(a);
            if (memcmp(&b, &e, 4) != 0 && !(b == 0 && e == 0)) {
                if (bad < 5)
                    fprintf(stderr, "half(%a) = %a, expected %a\n", (double)a, (double)b,
                            (double)e);
                bad++;
            }
        }
    CHECK_MSG(bad == 0, "%zu float->half conversions differ from the reference", bad);
    elm_map_destroy(r);
    elm_map_destroy(m);
}

static void test_determinism(void)
{
    elm_error err = { 0 };
    elm_map *m = make_map(ELM_LAYOUT_SINGLE, 257, 257);   /* partial last chunk */
    static const int comps[] = {EXR_COMPRESSION_NONE, EXR_COMPRESSION_RLE, EXR_COMPRESSION_ZIPS,
                                EXR_COMPRESSION_ZIP, EXR_COMPRESSION_PIZ, -1};
    for (int k = 0; k < 6; k++)
        for (int f = ELM_FORMAT_EXR; f <= ELM_FORMAT_EXR_FLOAT; f++) {
            elm_write_desc d = make_desc((elm_out_format)f);
            d.compression = comps[k] < 0 ? 0 : comps[k] + 1;
            d.threads = 1;
            CHECK_MSG(write_file(tpath("det1.exr"), m, &d, &err) == ELM_OK, "%s", err.message);
            d.threads = 4;
            CHECK_MSG(write_file(tpath("det4.exr"), m, &d, &err) == ELM_OK, "%s", err.message);
            d.threads = 3;
            CHECK_MSG(write_file(tpath("det3.exr"), m, &d, &err) == ELM_OK, "%s", err.message);
            CHECK_MSG(same_files(tpath("det1.exr"), tpath("det4.exr")) &&
                          same_files(tpath("det1.exr"), tpath("det3.exr")),
                      "compression %d format %d: bytes depend on the thread count", comps[k], f);
            elm_map *r = NULL;
            CHECK_MSG(elm_map_read(tpath("det4.exr"), NULL, &r, NULL, &err) == ELM_OK, "compression %d: %s", comps[k], err.message);
            if (r) {
                size_t bad = 0;
                for (size_t i = 0; i < (size_t)m->width * m->height; i++)
                    if (memcmp(&m->pixels[i * 4 + 3], &r->pixels[i * 4 + 3], 4) != 0)
                        bad++;
                CHECK_MSG(bad == 0, "compression %d: A not exact (%zu)", comps[k], bad);
            }
            elm_map_destroy(r);
        }
    /* Refused compressions (lossy for A). */
    static const int lossy[] = {EXR_COMPRESSION_PXR24, EXR_COMPRESSION_B44, EXR_COMPRESSION_B44A,
                                EXR_COMPRESSION_DWAA, EXR_COMPRESSION_DWAB};
    for (int k = 0; k < 5; k++) {
        elm_write_desc d = make_desc(ELM_FORMAT_EXR);
        d.compression = lossy[k] + 1;
        CHECK(write_file(tpath("lossy.exr"), m, &d, &err) == ELM_ERR_UNSUPPORTED);
    }
    /* Two PNG writes are identical too. */
    elm_write_desc d = make_desc(ELM_FORMAT_PNG16);
    if (write_file(tpath("det1.png"), m, &d, &err) == ELM_OK) {
        CHECK_MSG(write_file(tpath("det2.png"), m, &d, &err) == ELM_OK, "%s", err.message);
        CHECK(same_files(tpath("det1.png"), tpath("det2.png")));
    }
    elm_map_destroy(m);
}

static int tool_missing(const char *tool)
{
    char cmd[256];
    snprintf(cmd, sizeof cmd, "command -v %s >/dev/null 2>&1", tool);
    if (system(cmd) == 0)
        return 0;
    fprintf(stderr, "SKIPPED: %s not installed: independent-reader checks did not run\n", tool);
    if (getenv("CI")) {
        check_failed++;
        fprintf(stderr, "FAIL: %s is required in CI\n", tool);
    }
    return 1;
}

static char *run_capture(const char *cmd)
{
    FILE *p = popen(cmd, "r");
    if (!p)
        return strdup("");
    size_t cap = 1 << 16, len = 0;
    char *buf = malloc(cap);
    size_t n;
    while ((n = fread(buf + len, 1, cap - len - 1, p)) > 0) {
        len += n;
        if (cap - len < 1024)
            buf = realloc(buf, cap *= 2);
    }
    buf[len] = '\0';
    pclose(p);
    return buf;
}

static void test_independent_readers(void)
{
    char cmd[1024];
    elm_error err = { 0 };
    if (!tool_missing("exrheader")) {
        elm_map *m = make_map(ELM_LAYOUT_SINGLE, 32, 32);
        elm_write_desc d = make_desc(ELM_FORMAT_EXR);
        CHECK_MSG(write_file(tpath("ind.exr"), m, &d, &err) == ELM_OK, "%s", err.message);
        snprintf(cmd, sizeof cmd, "exrheader '%s' 2>&1", tpath("ind.exr"));
        char *out = run_capture(cmd);
        CHECK_MSG(out && strstr(out, "elm:lightName"), "exrheader: no elm:lightName:\n%s", out ? out : "");
        CHECK_MSG(out && strstr(out, "worldToCamera"), "exrheader: no worldToCamera");
        CHECK_MSG(out && strstr(out, "worldToNDC"), "exrheader: no worldToNDC");
        CHECK_MSG(out && strstr(out, "elm:view (type m44d)"), "exrheader: elm:view not m44d");
        CHECK_MSG(out && strstr(out, "A, 32-bit floating-point"), "exrheader: A not FLOAT");
        CHECK_MSG(out && strstr(out, "R, 16-bit floating-point"), "exrheader: R not HALF");
        CHECK_MSG(out && strstr(out, "chromaticities"), "exrheader: no chromaticities");
        CHECK_MSG(out && strstr(out, "zip, multi-scanline blocks"), "exrheader: default not ZIP");
        /* OpenEXR's row-vector convention: the view's translation is in the
         * last row of worldToCamera as exrheader prints it. */
        CHECK_MSG(out && strstr(out, "1.23457 -2.71828 -17.3205 1)"),
                  "exrheader: translation not in the last row:\n%s", out);
        free(out);
        /* EXR_FLOAT: R FLOAT; cube: no worldToCamera */
        d.format = ELM_FORMAT_EXR_FLOAT;
        CHECK_MSG(write_file(tpath("indf.exr"), m, &d, &err) == ELM_OK, "%s", err.message);
        snprintf(cmd, sizeof cmd, "exrheader '%s' 2>&1", tpath("indf.exr"));
        out = run_capture(cmd);
        CHECK_MSG(out && strstr(out, "R, 32-bit floating-point"), "exrheader: R not FLOAT");
        CHECK_MSG(out && strstr(out, "compression (type compression): piz"),
                  "exrheader: exr-float default not PIZ");
        free(out);
        elm_map_destroy(m);
        m = make_map(ELM_LAYOUT_CUBE, 8, 48);
        d.format = ELM_FORMAT_EXR;
        CHECK_MSG(write_file(tpath("indc.exr"), m, &d, &err) == ELM_OK, "%s", err.message);
        snprintf(cmd, sizeof cmd, "exrheader '%s' 2>&1", tpath("indc.exr"));
        out = run_capture(cmd);
        CHECK_MSG(out && strstr(out, "\"cube\"") && !strstr(out, "worldToCamera"),
                  "exrheader cube:\n%s", out);
        free(out);
        elm_map_destroy(m);
    }
    if (!tool_missing("oiiotool")) {
        /* 4 x 4 PNG16 with rgb_scale 1: texel (1, 0) has colour 1.0 and
         * alpha 0.25, which must stay unpremultiplied. */
        elm_map *m = make_map(ELM_LAYOUT_SINGLE, 4, 4);
        for (int i = 0; i < 16; i++) {
            float *p = m->pixels + i * 4;
            p[0] = p[1] = p[2] = 0.5f;
            p[3] = 0.5f;
        }
        float *t = m->pixels + 4;
        t[0] = t[1] = t[2] = 1.0f;
        t[3] = 0.25f;
        elm_write_desc d = make_desc(ELM_FORMAT_PNG16);
        d.rgb_scale = 1.0;
        elm_status st = write_file(tpath("ind.png"), m, &d, &err);
        CHECK_MSG(st == ELM_OK, "%s", err.message);
        snprintf(cmd, sizeof cmd, "oiiotool --info -v '%s' 2>&1", tpath("ind.png"));
        char *out = run_capture(cmd);
        CHECK_MSG(out && strstr(out, "elm:format: \"1\""), "oiiotool: no elm:format:\n%s", out ? out : "");
        CHECK_MSG(out && strstr(out, "elm:lightName:"), "oiiotool: no elm:lightName");
        CHECK_MSG(out && strstr(out, "elm:rgbScale: \"1\""), "oiiotool: no elm:rgbScale");
        CHECK_MSG(out && strstr(out, "elm:depthBits: \"16\""), "oiiotool: no elm:depthBits");
        CHECK_MSG(out && strstr(out, "elm:view:"), "oiiotool: no elm:view");
        CHECK_MSG(out && strstr(out, "4 x    4, 4 channel, uint16 png"), "oiiotool: not RGBA16");
        free(out);
        snprintf(cmd, sizeof cmd,
                 "oiiotool --iconfig oiio:UnassociatedAlpha 1 --dumpdata '%s' 2>&1",
                 tpath("ind.png"));
        out = run_capture(cmd);
        CHECK_MSG(out && strstr(out, "Pixel (1, 0): 65535 65535 65535 16384 "),
                  "oiiotool --dumpdata: texel (1,0) is not (1, 1, 1, 0.25) unpremultiplied:\n%s",
                  out);
        free(out);
        /* and through our reader */
        elm_map *r = NULL;
        CHECK_MSG(elm_map_read(tpath("ind.png"), NULL, &r, NULL, &err) ==
                      ELM_OK, "%s", err.message);
        if (r) {
            CHECK_NEAR(r->pixels[4], 1.0, 0);
            CHECK_NEAR(r->pixels[7], 0.25, 0.5 / 65535);
            CHECK_NEAR(r->pixels[0], 0.5, 1e-4);
        }
        elm_map_destroy(r);
        elm_map_destroy(m);
    }
}

static void test_io_failures(void)
{
    elm_error err = { 0 };
    elm_map *m = make_map(ELM_LAYOUT_SINGLE, 64, 64);
    elm_write_desc d = make_desc(ELM_FORMAT_EXR);

    /* /dev/full: a device, written through the in-memory encoder. */
    int fd = open("/dev/full", O_WRONLY);
    if (fd >= 0) {
        elm_status st = elm_map_write_fd(fd, m, &d, &err);
        CHECK_MSG(st == ELM_ERR_IO && strstr(err.message, "No space left"), "/dev/full EXR: %d %s", st,
                  err.message);
        d.format = ELM_FORMAT_PNG8;
        st = elm_map_write_fd(fd, m, &d, &err);
        CHECK_MSG(st == ELM_ERR_IO && strstr(err.message, "No space left"), "/dev/full PNG: %d %s", st,
                  err.message);
        d.format = ELM_FORMAT_EXR;
        close(fd);
    } else {
        fprintf(stderr, "SKIPPED: /dev/full not available\n");
    }

    /* A regular file that cannot be written: pwrite fails (EBADF). */
    spit(tpath("ro.exr"), "x", 1);
    fd = open(tpath("ro.exr"), O_RDONLY);
    elm_status st = elm_map_write_fd(fd, m, &d, &err);
    CHECK_MSG(st == ELM_ERR_IO, "read-only fd: %d %s", st, err.message);
    close(fd);

    /* A full disk on a regular file: RLIMIT_FSIZE makes write return EFBIG
     * (SIGXFSZ ignored), in a child so the limit cannot leak. */
    pid_t pid = fork();
    if (pid == 0) {
        signal(SIGXFSZ, SIG_IGN);
        struct rlimit rl = {2000, 2000};
        setrlimit(RLIMIT_FSIZE, &rl);
        int f2 = open(tpath("fsize.exr"), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        elm_error e2 = { 0 };
        elm_status s2 = elm_map_write_fd(f2, m, &d, &e2);
        _exit(s2 == ELM_ERR_IO && strstr(e2.message, "too large") ? 0 : 1);
    }
    int status = 0;
    waitpid(pid, &status, 0);
    CHECK_MSG(WIFEXITED(status) && WEXITSTATUS(status) == 0, "RLIMIT_FSIZE write not ELM_ERR_IO");

    /* A pipe (not seekable): the same bytes as a file. */
    int p[2];
    if (pipe(p) == 0) {
        pid = fork();
        if (pid == 0) {
            close(p[0]);
            elm_error e2;
            _exit(elm_map_write_fd(p[1], m, &d, &e2) == ELM_OK ? 0 : 1);
        }
        close(p[1]);
        FILE *f = fopen(tpath("pipe.exr"), "wb");
        char buf[65536];
        ssize_t n;
        while ((n = read(p[0], buf, sizeof buf)) > 0)
            fwrite(buf, 1, (size_t)n, f);
        fclose(f);
        close(p[0]);
        waitpid(pid, &status, 0);
        CHECK(WIFEXITED(status) && WEXITSTATUS(status) == 0);
        CHECK_MSG(write_file(tpath("file.exr"), m, &d, &err) == ELM_OK, "%s", err.message);
        CHECK_MSG(same_files(tpath("pipe.exr"), tpath("file.exr")), "pipe and file bytes differ");
    }

    /* Writing at an offset of a regular file: the EXR starts there and the
     * offset ends after it. */
    fd = open(tpath("offset.bin"), O_RDWR | O_CREAT | O_TRUNC, 0644);
    CHECK(write(fd, "HEAD", 4) == 4);
    CHECK(elm_map_write_fd(fd, m, &d, &err) == ELM_OK);
    off_t end = lseek(fd, 0, SEEK_CUR);
    close(fd);
    size_t a = 0, b = 0;
    unsigned char *x = slurp(tpath("offset.bin"), &a), *y = slurp(tpath("file.exr"), &b);
    CHECK_MSG(x && y && a == b + 4 && memcmp(x + 4, y, b) == 0 && end == (off_t)a,
              "offset write: %zu vs %zu + 4, end %lld", a, b, (long long)end);
    free(x);
    free(y);

    /* Invalid maps and descs. */
    elm_map bad = *m;
    bad.layout = ELM_LAYOUT_CUBE;     /* 64 x 64 is not W x 6W */
    fd = open(tpath("bad.exr"), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    CHECK(elm_map_write_fd(fd, &bad, &d, &err) == ELM_ERR_INVALID_ARGUMENT);
    bad = *m;
    bad.far_plane = bad.near_plane;
    CHECK(elm_map_write_fd(fd, &bad, &d, &err) == ELM_ERR_INVALID_ARGUMENT);
    bad = *m;
    bad.view[3] = NAN;
    CHECK(elm_map_write_fd(fd, &bad, &d, &err) == ELM_ERR_INVALID_ARGUMENT);
    elm_write_desc bd = d;
    bd.format = (elm_out_format)99;
    CHECK(elm_map_write_fd(fd, m, &bd, &err) == ELM_ERR_INVALID_ARGUMENT);
    bd = make_desc(ELM_FORMAT_PNG8);
    bd.rgb_scale = -1;
    CHECK(elm_map_write_fd(fd, m, &bd, &err) == ELM_ERR_INVALID_ARGUMENT);
    CHECK(elm_map_write_fd(fd, NULL, &d, &err) == ELM_ERR_INVALID_ARGUMENT);
    close(fd);
    elm_map_destroy(m);
}

/* ---- hand-made EXR headers ---- */

typedef struct bytes {
    unsigned char b[4096];
    size_t n;
} bytes;

static void put(bytes *o, const void *p, size_t n)
{
    memcpy(o->b + o->n, p, n);
    o->n += n;
}
static void put_i32(bytes *o, int32_t v)
{
    unsigned char c[4] = {(unsigned char)v, (unsigned char)(v >> 8), (unsigned char)(v >> 16),
                          (unsigned char)(v >> 24)};
    put(o, c, 4);
}
static void put_f32(bytes *o, float f)
{
    int32_t v;
    memcpy(&v, &f, 4);
    put_i32(o, v);
}
static void attr(bytes *o, const char *name, const char *type, int32_t size)
{
    put(o, name, strlen(name) + 1);
    put(o, type, strlen(type) + 1);
    put_i32(o, size);
}

/* A scanline EXR header with channels A, B, G, R (FLOAT), no compression
 * and the given data window; followed by `tail` zero bytes. */
static void craft_exr(const char *path, int32_t x1, int32_t y1, size_t tail)
{
    bytes o = {{0}, 0};
    const unsigned char magic[4] = {0x76, 0x2f, 0x31, 0x01};
    put(&o, magic, 4);
    put_i32(&o, 2);
    attr(&o, "channels", "chlist", 4 * 18 + 1);
    const char *names[4] = {"A", "B", "G", "R"};
    for (int c = 0; c < 4; c++) {
        put(&o, names[c], 2);
        put_i32(&o, 2);        /* FLOAT */
        put_i32(&o, 0);        /* pLinear + reserved */
        put_i32(&o, 1);
        put_i32(&o, 1);
    }
    put(&o, "", 1);
    attr(&o, "compression", "compression", 1);
    put(&o, "", 1);            /* NONE */
    attr(&o, "dataWindow", "box2i", 16);
    put_i32(&o, 0);
    put_i32(&o, 0);
    put_i32(&o, x1);
    put_i32(&o, y1);
    attr(&o, "displayWindow", "box2i", 16);
    put_i32(&o, 0);
    put_i32(&o, 0);
    put_i32(&o, x1);
    put_i32(&o, y1);
    attr(&o, "lineOrder", "lineOrder", 1);
    put(&o, "", 1);
    attr(&o, "pixelAspectRatio", "float", 4);
    put_f32(&o, 1.0f);
    attr(&o, "screenWindowCenter", "v2f", 8);
    put_f32(&o, 0.0f);
    put_f32(&o, 0.0f);
    attr(&o, "screenWindowWidth", "float", 4);
    put_f32(&o, 1.0f);
    put(&o, "", 1);            /* end of header */
    FILE *f = fopen(path, "wb");
    fwrite(o.b, 1, o.n, f);
    for (size_t i = 0; i < tail; i++)
        fputc(0, f);
    fclose(f);
}

static void expect_read_error(const char *path, elm_status want1, elm_status want2,
                              const char *needle, const char *what)
{
    elm_error err = { 0 };
    elm_map *r = (elm_map *)1;
    elm_status st = elm_map_read(path, NULL, &r, NULL, &err);
    CHECK_MSG((st == want1 || st == want2) && r == NULL, "%s: status %d (%s)", what, st, err.message);
    CHECK_MSG(strstr(err.message, path) != NULL, "%s: message does not name the file: %s", what, err.message);
    if (needle)
        CHECK_MSG(strstr(err.message, needle) != NULL, "%s: message '%s' lacks '%s'", what, err.message, needle);
    if (st == ELM_OK)
        elm_map_destroy(r);
}

/* Matrices that pass every structural test but that the final pass
 * cannot invert: entries so small (1e-305) that Gauss-Jordan finds no
 * pivot above 1e-300 (found by fuzz_apply: such a map read, then
 * elm_final_pass_render refused it). The reader refuses them, naming the
 * key, in the full read and the header read alike. */
static void test_tiny_matrices(void)
{
    elm_error err = { 0 };
    elm_write_desc d = make_desc(ELM_FORMAT_EXR);
    for (int which = 0; which < 2; which++) {
        elm_map *m = make_map(ELM_LAYOUT_SINGLE, 8, 8);
        if (!m)
            return;
        if (which == 0) {       /* a perspective elm:proj of tiny focal terms */
            m->proj[0] = m->proj[5] = 1e-305;
            m->proj[10] = -1e-305;
        } else {                /* an affine elm:view: determinant 1e-290, a pivot of 1e-320 */
            for (int c = 0; c < 3; c++)
                for (int r = 0; r < 3; r++)
                    m->view[c * 4 + r] = (c == r) ? (c == 2 ? 1e-320 : 1e15) : 0.0;
        }
        const char *path = tpath(which ? "tinyview.exr" : "tinyproj.exr");
        elm_status st = write_file(path, m, &d, &err);
        elm_map_destroy(m);
        if (st != ELM_OK) {     /* the writer refused it: nothing to read */
            CHECK_MSG(err.message[0] != 0, "tiny matrix %d: the writer refused it without a message", which);
            continue;
        }
        expect_read_error(path, ELM_ERR_PARSE, ELM_ERR_PARSE, which ? "elm:view" : "elm:proj is not invertible",
                          which ? "elm:view with a tiny 3x3" : "elm:proj with tiny entries");
        elm_map *h = (elm_map *)1;
        st = elm_map_read_header(path, NULL, &h, NULL, &err);
        CHECK_MSG(st == ELM_ERR_PARSE && h == NULL, "tiny matrix %d: the header read gives %d", which, st);
        if (st == ELM_OK)
            elm_map_destroy(h);
    }
}

static void test_hostile(void)
{
    elm_error err = { 0 };
    elm_map *m = make_map(ELM_LAYOUT_SINGLE, 64, 64);
    elm_write_desc d = make_desc(ELM_FORMAT_EXR);
    CHECK_MSG(write_file(tpath("good.exr"), m, &d, &err) == ELM_OK, "%s", err.message);
    size_t n = 0;
    unsigned char *good = slurp(tpath("good.exr"), &n);

    /* Truncated anywhere: header, offset table, chunks. */
    size_t cuts[] = {3, 8, 40, 300, n / 4, n / 2, n - 100, n - 1};
    for (size_t k = 0; good && k < sizeof cuts / sizeof cuts[0]; k++) {
        spit(tpath("trunc.exr"), good, cuts[k]);
        char what[64];
        snprintf(what, sizeof what, "EXR truncated to %zu bytes", cuts[k]);
        expect_read_error(tpath("trunc.exr"), ELM_ERR_PARSE, ELM_ERR_IO, NULL, what);
    }
    /* Corrupt chunk bytes (not the header): never a crash. */
    if (good && n > 2000) {
        unsigned char *c = malloc(n);
        memcpy(c, good, n);
        for (size_t i = n - 1500; i < n; i += 7)
            c[i] ^= 0x5a;
        spit(tpath("corrupt.exr"), c, n);
        elm_map *r = NULL;
        elm_status st = elm_map_read(tpath("corrupt.exr"), NULL, &r, NULL, &err);
        CHECK_MSG(st == ELM_OK || st == ELM_ERR_PARSE, "corrupt chunks: %d %s", st, err.message);
        elm_map_destroy(r);
        /* a corrupt offset table */
        memcpy(c, good, n);
        spit(tpath("corrupt.exr"), c, n);
        free(c);
    }
    free(good);

    /* Hand-made headers with huge data windows. */
    craft_exr(tpath("huge.exr"), 999999999, 999999999, 64);
    expect_read_error(tpath("huge.exr"), ELM_ERR_LIMIT, ELM_ERR_PARSE, NULL, "EXR 1e9 x 1e9");
    craft_exr(tpath("wide.exr"), 20000, 9, 64);
    expect_read_error(tpath("wide.exr"), ELM_ERR_LIMIT, ELM_ERR_LIMIT, "exceeds the limit",
                      "EXR 20001 x 10");
    craft_exr(tpath("max.exr"), 0x7ffffffe, 0x7ffffffe, 16);
    expect_read_error(tpath("max.exr"), ELM_ERR_LIMIT, ELM_ERR_PARSE, NULL, "EXR INT_MAX");
    /* Within the dimension limits but over a byte cap. */
    craft_exr(tpath("bytes.exr"), 4095, 4095, 64);
    {
        elm_limits lim;
        memset(&lim, 0, sizeof lim);
        lim.max_memory_bytes = 1 << 20;   /* maps are bounded by the memory budget */
        elm_map *r = NULL;
        elm_status st = elm_map_read(tpath("bytes.exr"), &lim, &r, NULL, &err);
        CHECK_MSG(st == ELM_ERR_LIMIT && !r, "byte cap: %d %s", st, err.message);
        lim.max_memory_bytes = 0;
        lim.max_file_bytes = 100;
        st = elm_map_read(tpath("good.exr"), &lim, &r, NULL, &err);
        CHECK_MSG(st == ELM_ERR_LIMIT && !r, "file cap: %d %s", st, err.message);
    }
    /* A well-formed 4x4 header with no pixel data at all. */
    craft_exr(tpath("nodata.exr"), 3, 3, 0);
    expect_read_error(tpath("nodata.exr"), ELM_ERR_PARSE, ELM_ERR_IO, NULL, "EXR without data");
    craft_exr(tpath("nodata.exr"), 3, 3, 4 * 8);
    expect_read_error(tpath("nodata.exr"), ELM_ERR_PARSE, ELM_ERR_IO, NULL,
                      "EXR with a zero offset table");

    /* EXR without elm metadata, and with one required key missing. */
    {
        elm_meta meta;
        CHECK(elm_meta_build(m, &d, NULL, &meta, &err) == ELM_OK);
        for (int pass = 0; pass < 3; pass++) {
            static const char *const drop[3] = {"elm:near", "elm:format", "elm:view"};
            elm_meta cut = meta;
            cut.count = 0;
            for (size_t i = 0; i < meta.count; i++)
                if (strcmp(meta.e[i].key, drop[pass]) != 0)
                    cut.e[cut.count++] = meta.e[i];
            void *data = NULL;
            size_t size = 0;
            CHECK(elm_exr_write_mem(m, &d, &cut, &data, &size, &err) == ELM_OK);
            spit(tpath("nometa.exr"), data, size);
            free(data);
            char needle[64];
            snprintf(needle, sizeof needle, "metadata %s missing", drop[pass]);
            expect_read_error(tpath("nometa.exr"), ELM_ERR_PARSE, ELM_ERR_PARSE, needle,
                              drop[pass]);
        }
        /* an unparsable value */
        elm_meta bad = meta;
        for (size_t i = 0; i < bad.count; i++)
            if (strcmp(bad.e[i].key, "elm:far") == 0) {
                bad.e[i].type = ELM_META_STRING;
                bad.e[i].s = "far away";
            }
        void *data = NULL;
        size_t size = 0;
        CHECK(elm_exr_write_mem(m, &d, &bad, &data, &size, &err) == ELM_OK);
        spit(tpath("badmeta.exr"), data, size);
        free(data);
        expect_read_error(tpath("badmeta.exr"), ELM_ERR_PARSE, ELM_ERR_PARSE,
                          "metadata elm:far: cannot parse", "elm:far a string");
        /* a newer format version */
        bad = meta;
        bad.e[0].i = ELM_FORMAT_VERSION + 1;
        CHECK(elm_exr_write_mem(m, &d, &bad, &data, &size, &err) == ELM_OK);
        spit(tpath("newer.exr"), data, size);
        free(data);
        expect_read_error(tpath("newer.exr"), ELM_ERR_UNSUPPORTED, ELM_ERR_UNSUPPORTED, "newer",
                          "elm:format 2");
    }

    /* Not an ELM at all. */
    spit(tpath("garbage.bin"), "GIF89a not an image at all", 26);
    expect_read_error(tpath("garbage.bin"), ELM_ERR_PARSE, ELM_ERR_PARSE, "not an ELM",
                      "garbage");
    spit(tpath("empty.exr"), "", 0);
    expect_read_error(tpath("empty.exr"), ELM_ERR_PARSE, ELM_ERR_PARSE, NULL, "empty file");
    expect_read_error(tpath("does-not-exist.exr"), ELM_ERR_IO, ELM_ERR_IO, "No such file",
                      "missing file");
    expect_read_error(tmpdir, ELM_ERR_IO, ELM_ERR_IO, "not a regular file", "a directory");
    if (mkfifo(tpath("fifo.exr"), 0600) == 0)
        expect_read_error(tpath("fifo.exr"), ELM_ERR_IO, ELM_ERR_IO, "not a regular file",
                          "a FIFO");

    /* PNGs: valid images that are not ELMs, and broken ones. */
    if (!tool_missing("oiiotool")) {
        char cmd[1024];
        snprintf(cmd, sizeof cmd,
                 "oiiotool --pattern constant:color=1,0,0,1 8x8 4 -d uint8 -o '%s' >/dev/null 2>&1"
                 " && oiiotool --pattern constant:color=1,0,0 8x8 3 -d uint8 -o '%s' >/dev/null 2>&1"
                 " && oiiotool --pattern constant:color=1,0,0,1 8x8 4 -d half -o '%s' >/dev/null 2>&1",
                 tpath("plain.png"), tpath("rgb.png"), tpath("plain.exr"));
        CHECK(system(cmd) == 0);
        expect_read_error(tpath("plain.png"), ELM_ERR_PARSE, ELM_ERR_PARSE,
                          "metadata elm:format missing", "PNG without elm metadata");
        expect_read_error(tpath("rgb.png"), ELM_ERR_PARSE, ELM_ERR_PARSE, "expected 8- or 16-bit RGBA",
                          "RGB PNG");
        expect_read_error(tpath("plain.exr"), ELM_ERR_PARSE, ELM_ERR_PARSE,
                          "metadata elm:format missing", "EXR without elm metadata");
        /* a truncated ELM PNG */
        elm_write_desc pd = make_desc(ELM_FORMAT_PNG8);
        CHECK_MSG(write_file(tpath("good.png"), m, &pd, &err) == ELM_OK, "%s", err.message);
        size_t pn = 0;
        unsigned char *pg = slurp(tpath("good.png"), &pn);
        if (pg) {
            size_t pcuts[] = {8, 20, 33, pn / 2, pn - 13};
            for (size_t k = 0; k < sizeof pcuts / sizeof pcuts[0]; k++) {
                spit(tpath("trunc.png"), pg, pcuts[k]);
                char what[64];
                snprintf(what, sizeof what, "PNG truncated to %zu", pcuts[k]);
                expect_read_error(tpath("trunc.png"), ELM_ERR_PARSE, ELM_ERR_PARSE, NULL, what);
            }
            /* one flipped bit: a CRC error, reported before libpng runs */
            unsigned char *c = malloc(pn);
            memcpy(c, pg, pn);
            c[pn / 2] ^= 0x10;
            spit(tpath("crc.png"), c, pn);
            free(c);
            expect_read_error(tpath("crc.png"), ELM_ERR_PARSE, ELM_ERR_PARSE, "CRC error",
                              "PNG with a flipped bit");
            /* a huge declared IHDR (no pixel data follows) */
            unsigned char hdr[64];
            memcpy(hdr, pg, 33);
            hdr[16] = 0; hdr[17] = 0; hdr[18] = 0xff; hdr[19] = 0xff;   /* 65535 wide */
            hdr[20] = 0; hdr[21] = 0; hdr[22] = 0xff; hdr[23] = 0xff;
            spit(tpath("huge.png"), hdr, 33);
            expect_read_error(tpath("huge.png"), ELM_ERR_LIMIT, ELM_ERR_LIMIT, "exceeds the limit",
                              "PNG 65535^2");
            free(pg);
        }
    }
    elm_map_destroy(m);
}

static void test_meta_text(void)
{
    /* The text forms are what PNG stores: doubles survive "%.17g". */
    elm_map *m = make_map(ELM_LAYOUT_CUBE, 4, 24);
    elm_write_desc d = make_desc(ELM_FORMAT_PNG16);
    elm_meta_png png = {0.123456789012345678, 16};
    elm_meta meta;
    elm_error err = { 0 };
    CHECK(elm_meta_build(m, &d, &png, &meta, &err) == ELM_OK);
    int have_wtc = 0, have_scale = 0;
    for (size_t i = 0; i < meta.count; i++) {
        if (strcmp(meta.e[i].key, "worldToCamera") == 0)
            have_wtc = 1;
        if (strcmp(meta.e[i].key, "elm:rgbScale") == 0)
            have_scale = 1;
    }
    CHECK_MSG(!have_wtc, "cube maps carry no worldToCamera");
    CHECK(have_scale);
    CHECK(strcmp(meta.e[0].key, "elm:format") == 0);
    char buf[1024];
    elm_meta_entry e;
    memset(&e, 0, sizeof e);
    e.type = ELM_META_DOUBLE;
    e.d = 0.1;
    CHECK(elm_meta_value_text(&e, buf, sizeof buf) > 0 && strcmp(buf, "0.10000000000000001") == 0);
    e.type = ELM_META_M44D;
    memcpy(e.m, m->view, sizeof e.m);
    char small[10];
    CHECK(elm_meta_value_text(&e, small, sizeof small) == -1);
    CHECK(elm_meta_value_text(&e, buf, sizeof buf) > 0);
    double back[16];
    char *p = buf;
    for (int k = 0; k < 16; k++)
        back[k] = strtod(p, &p);
    CHECK(memcmp(back, m->view, sizeof back) == 0);
    CHECK_NEAR(elm_srgb_eotf(elm_srgb_oetf(0.2)), 0.2, 1e-12);
    CHECK_NEAR(elm_srgb_oetf(0.0031308), 0.04045, 1e-6);
    CHECK(elm_srgb_oetf(NAN) == 0.0 && elm_srgb_oetf(2.0) == 1.0);
    elm_map_destroy(m);
}

static void test_png_sanitize(void)
{
    /* NaN/Inf/negative radiance and depth never reach an integer
     * conversion; they come back as 0 or full scale. */
    elm_map *m = make_map(ELM_LAYOUT_SINGLE, 8, 8);       /* row 0: */
    float vals[8][4] = {{NAN, -1.0f, INFINITY, NAN},   {2.0f, 0.5f, 0.0f, INFINITY},
                        {-INFINITY, 1e-30f, 1.0f, -5.0f}, {0.0f, 0.0f, 0.0f, -1.0f},
                        {1.0f, 1.0f, 1.0f, 0.5f},       {0.25f, 0.25f, 0.25f, 1.5f},
                        {1e30f, 0.0f, 0.0f, 0.0f},      {0.5f, 0.5f, 0.5f, 0.999999f}};
    memcpy(m->pixels, vals, sizeof vals);
    elm_write_desc d = make_desc(ELM_FORMAT_PNG8);
    d.rgb_scale = 1.0;
    elm_error err = { 0 };
    elm_status st = write_file(tpath("nan.png"), m, &d, &err);
    CHECK_MSG(st == ELM_OK, "%s", err.message);
    elm_map *r = NULL;
    if (st == ELM_OK &&
        elm_map_read(tpath("nan.png"), NULL, &r, NULL, &err) == ELM_OK) {
        const float *q = r->pixels;
        CHECK(q[0] == 0 && q[1] == 0 && q[2] == 1.0f && q[3] == 0);
        CHECK(q[4] == 1.0f && q[7] == 1.0f);
        CHECK(q[8] == 0 && q[10] == 1.0f && q[11] == 0);
        CHECK(q[15] == 0);                      /* empty texel */
        CHECK(q[23] == 1.0f);                   /* A 1.5 clamps */
        CHECK(q[24] == 1.0f);                   /* 1e30 clamps */
        for (int i = 0; i < 32; i++)
            CHECK(isfinite(q[i]));
    } else {
        CHECK_MSG(0, "read nan.png: %s", err.message);
    }
    elm_map_destroy(r);
    /* auto scale: 1 / max finite RGB (1e30 here) */
    d.rgb_scale = 0;
    CHECK(write_file(tpath("auto.png"), m, &d, &err) == ELM_OK);
    r = NULL;
    CHECK(elm_map_read(tpath("auto.png"), NULL, &r, NULL, &err) == ELM_OK);
    if (r)
        CHECK_NEAR(r->pixels[24], 1e30, 1e24);
    elm_map_destroy(r);
    /* a black map: scale 1 */
    memset(m->pixels, 0, (size_t)m->width * m->height * 16);
    CHECK(write_file(tpath("black.png"), m, &d, &err) == ELM_OK);
    CHECK(elm_map_read(tpath("black.png"), NULL, &r, NULL, &err) == ELM_OK);
    if (r)
        CHECK(r->pixels[0] == 0.0f);
    elm_map_destroy(r);
    elm_map_destroy(m);
}

static int oiio_available(void)
{
    elm_error err = { 0 };
    elm_map *m = make_map(ELM_LAYOUT_SINGLE, 2, 2);
    elm_write_desc d = make_desc(ELM_FORMAT_PNG8);
    /* PNGs are written with libpng, read through elm-oiio.so */
    elm_status st = write_file(tpath("probe.png"), m, &d, &err);
    elm_map_destroy(m);
    CHECK_MSG(st == ELM_OK, "PNG write: %s", err.message);
    elm_map *r = NULL;
    if (st == ELM_OK)
        st = elm_map_read(tpath("probe.png"), NULL, &r, NULL, &err);
    elm_map_destroy(r);
    if (st == ELM_OK)
        return 1;
    fprintf(stderr, "SKIPPED: PNG tests: %s\n", err.message);
    if (getenv("CI")) {
        check_failed++;
        fprintf(stderr, "FAIL: elm-oiio.so is required in CI\n");
    }
    return 0;
}

/* elm_map_read_header: the metadata elm_map_read gives, no pixels; the
 * same refusals of a bad file or header, and of one over the limits. */
static void test_read_header(int png)
{
    elm_error err = { 0 };
    elm_map *m = make_map(ELM_LAYOUT_CUBE, 16, 96);
    m->camera.model = ELM_MODEL_GLTF;
    m->camera.position[0] = 1.5;
    m->camera.position[2] = -2.25;
    snprintf(m->camera.name, sizeof m->camera.name, "Cam");
    m->environment_digest = 0x123456789abcdef0ull;
    elm_write_desc d = make_desc(ELM_FORMAT_EXR);
    CHECK_MSG(write_file(tpath("hdr.exr"), m, &d, &err) == ELM_OK, "%s", err.message);
    elm_map *h = NULL, *r = NULL;
    elm_map_info hi, ri;
    CHECK_MSG(elm_map_read_header(tpath("hdr.exr"), NULL, &h, &hi, &err) == ELM_OK, "header: %s", err.message);
    CHECK_MSG(elm_map_read(tpath("hdr.exr"), NULL, &r, &ri, &err) == ELM_OK, "read: %s", err.message);
    if (h && r) {
        CHECK(h->pixels == NULL && h->incident == NULL && h->diffuse == NULL && h->specular == NULL &&
              h->reflection == NULL);
        check_meta(m, h, hi.light_name, hi.light_type, hi.digest, "header");
        CHECK(h->camera.model == ELM_MODEL_GLTF && h->camera.position[0] == 1.5 && h->camera.position[2] == -2.25);
        CHECK(strcmp(h->camera.name, "Cam") == 0);
        CHECK(h->environment_digest == 0x123456789abcdef0ull);
        /* what elm_digest_check uses is the full read's */
        CHECK(h->camera.model == r->camera.model && memcmp(h->camera.position, r->camera.position,
                                                           sizeof h->camera.position) == 0);
        CHECK(h->environment_digest == r->environment_digest);
        CHECK(strcmp(hi.light_name, ri.light_name) == 0 && strcmp(hi.light_type, ri.light_type) == 0 &&
              strcmp(hi.digest, ri.digest) == 0);
    }
    elm_map_destroy(h);
    elm_map_destroy(r);
    /* over the texture size and memory limits: refused as by the read */
    elm_limits small = { 0 };
    small.max_texture_dim = 8;
    h = (elm_map *)1;
    CHECK(elm_map_read_header(tpath("hdr.exr"), &small, &h, NULL, &err) == ELM_ERR_LIMIT && h == NULL);
    CHECK_MSG(strstr(err.message, "exceeds the limit") != NULL, "%s", err.message);
    memset(&small, 0, sizeof small);
    small.max_memory_bytes = 16 * 96 * 16 - 1;
    CHECK(elm_map_read_header(tpath("hdr.exr"), &small, &h, NULL, &err) == ELM_ERR_LIMIT && h == NULL);
    CHECK(elm_map_read(tpath("hdr.exr"), &small, &h, NULL, &err) == ELM_ERR_LIMIT && h == NULL);
    small.max_memory_bytes = 16 * 96 * 16;
    CHECK(elm_map_read_header(tpath("hdr.exr"), &small, &h, NULL, &err) == ELM_OK && h && !h->pixels);
    elm_map_destroy(h);
    /* cut inside the header: an error naming the file; cut in the pixel
     * data: the header is whole (nothing decoded), the read refuses it */
    size_t n = 0;
    unsigned char *good = slurp(tpath("hdr.exr"), &n);
    if (good) {
        spit(tpath("hdr-cut.exr"), good, 300);
        h = (elm_map *)1;
        elm_status st = elm_map_read_header(tpath("hdr-cut.exr"), NULL, &h, NULL, &err);
        CHECK_MSG((st == ELM_ERR_PARSE || st == ELM_ERR_IO) && h == NULL, "cut header: %d", st);
        CHECK_MSG(strstr(err.message, tpath("hdr-cut.exr")) != NULL, "%s", err.message);
        spit(tpath("hdr-tail.exr"), good, n - 100);
        CHECK_MSG(elm_map_read_header(tpath("hdr-tail.exr"), NULL, &h, NULL, &err) == ELM_OK, "%s", err.message);
        elm_map_destroy(h);
        expect_read_error(tpath("hdr-tail.exr"), ELM_ERR_PARSE, ELM_ERR_IO, NULL, "pixels cut, read");
        free(good);
    }
    /* not an ELM at all */
    spit(tpath("hdr-junk.exr"), "\x76\x2f\x31\x01junk", 8);
    h = (elm_map *)1;
    CHECK(elm_map_read_header(tpath("hdr-junk.exr"), NULL, &h, NULL, &err) != ELM_OK && h == NULL);
    CHECK(elm_map_read_header(tpath("no-such.exr"), NULL, &h, NULL, &err) == ELM_ERR_IO && h == NULL);
    /* PNG: no header without the pixels */
    if (png) {
        elm_map *s = make_map(ELM_LAYOUT_SINGLE, 8, 8);
        elm_write_desc pd = make_desc(ELM_FORMAT_PNG8);
        CHECK_MSG(write_file(tpath("hdr.png"), s, &pd, &err) == ELM_OK, "%s", err.message);
        CHECK(elm_map_read_header(tpath("hdr.png"), NULL, &h, NULL, &err) == ELM_ERR_UNSUPPORTED && h == NULL);
        elm_map_destroy(s);
    }
    elm_map_destroy(m);
}

int main(void)
{
    (void)check_scenes_dir;     /* check.h's helper; this test needs no scenes */
    snprintf(tmpdir, sizeof tmpdir, "%s/elm-test-mapio-XXXXXX",
             getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp");
    if (!mkdtemp(tmpdir)) {
        perror("mkdtemp");
        return 1;
    }
    int png = oiio_available();

    roundtrip(ELM_LAYOUT_SINGLE, 64, 64, ELM_FORMAT_EXR, "rt.exr");
    roundtrip(ELM_LAYOUT_SINGLE, 64, 64, ELM_FORMAT_EXR_FLOAT, "rtf.exr");
    roundtrip(ELM_LAYOUT_CUBE, 16, 96, ELM_FORMAT_EXR, "rtc.exr");
    roundtrip(ELM_LAYOUT_CUBE, 16, 96, ELM_FORMAT_EXR_FLOAT, "rtcf.exr");
    roundtrip(ELM_LAYOUT_SINGLE, 1, 1, ELM_FORMAT_EXR, "one.exr");
    if (png) {
        roundtrip(ELM_LAYOUT_SINGLE, 64, 64, ELM_FORMAT_PNG8, "rt8.png");
        roundtrip(ELM_LAYOUT_SINGLE, 64, 64, ELM_FORMAT_PNG16, "rt16.png");
        roundtrip(ELM_LAYOUT_CUBE, 16, 96, ELM_FORMAT_PNG8, "rtc8.png");
        roundtrip(ELM_LAYOUT_CUBE, 16, 96, ELM_FORMAT_PNG16, "rtc16.png");
        test_png_sanitize();
    }
    test_half_conversion();
    test_tiny_matrices();
    test_meta_text();
    test_determinism();
    test_independent_readers();
    test_io_failures();
    test_hostile();
    test_read_header(png);

    char cmd[600];
    if (getenv("ELM_KEEP_TMP"))         /* for debugging: keep the files */
        return check_summary("test_mapio");
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmpdir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", tmpdir);
    return check_summary("test_mapio");
}
