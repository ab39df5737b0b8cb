/* test_speed.c - what the speed work must not change: large buffers
 * (core/mem.c: mapped, reused, and malloc'ed ones freed alike) and EXR
 * maps decoded on several threads (the same pixels and the same error as
 * on one, for every format and compression, for damaged files too), and
 * elm's own ZIP codec (formats/exrzip.c) against OpenEXR's: either writes
 * files the other reads to the same floats, NaN payloads included. */
#include <fcntl.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "../../core/internal.h"
#include "../../formats/exrzip.h"
#include "../../formats/formats.h"
#include "../../formats/meta.h"
#include "check.h"

static char dir[] = "/tmp/elm-speed-XXXXXX";

static void test_big_alloc(void)
{
    /* mapped (>= 4 MiB), written end to end, freed, reused */
    size_t n = (size_t)9 << 20;
    unsigned char *a = elm_big_alloc(n);
    CHECK(a != NULL);
    if (!a)
        return;
    memset(a, 0x5a, n);
    CHECK(a[0] == 0x5a && a[n - 1] == 0x5a);
    elm_big_free(a);
    unsigned char *b = elm_big_alloc(n - 4096);
    CHECK_MSG(b == a, "the freed mapping is reused (%p, %p)", (void *)a, (void *)b);
    unsigned char *c = elm_big_alloc(n);    /* the spare is taken: a new one */
    CHECK(c != NULL && c != b);
    if (c)
        memset(c, 1, n);
    elm_big_free(b);
    elm_big_free(c);
    /* far smaller than the spare: not handed a 9 MiB block */
    unsigned char *d = elm_big_alloc((size_t)4 << 20);
    CHECK(d != NULL && d != a && d != c);
    elm_big_free(d);
    /* small ones and plain malloc'ed ones go through free() */
    void *e = elm_big_alloc(100), *f = malloc(1000);
    CHECK(e != NULL && f != NULL);
    elm_big_free(e);
    elm_big_free(f);
    elm_big_free(NULL);
    elm_big_trim();

    /* a map's planes (RGBA, then a layer 3/4 its size) freed together are
     * both kept, and the next map of that size gets both back; calloc
     * clears a reused block */
    size_t px = (size_t)16 << 20, inc = px / 4 * 3;
    unsigned char *p1 = elm_big_alloc(px), *i1 = elm_big_calloc(inc, 1);
    CHECK(p1 != NULL && i1 != NULL);
    if (!p1 || !i1)
        return;
    CHECK_MSG(i1[0] == 0 && i1[inc / 2] == 0 && i1[inc - 1] == 0, "a fresh calloc'ed block is zero");
    memset(p1, 7, px);
    memset(i1, 9, inc);
    elm_big_free(p1);
    elm_big_free(i1);
    unsigned char *p2 = elm_big_alloc(px), *i2 = elm_big_calloc(inc, 1);
    CHECK_MSG(p2 == p1, "the RGBA plane's block is reused (%p, %p)", (void *)p1, (void *)p2);
    CHECK_MSG(i2 == i1, "the layer's block is reused too (%p, %p)", (void *)i1, (void *)i2);
    if (i2) {
        size_t nonzero = 0;
        for (size_t k = 0; k < inc; k++)
            nonzero += i2[k] != 0;
        CHECK_MSG(nonzero == 0, "a reused calloc'ed block is cleared (%zu bytes not)", nonzero);
    }
    CHECK(elm_big_calloc(SIZE_MAX / 2, 4) == NULL);
    elm_big_free(p2);
    elm_big_free(i2);
    elm_big_trim();
}

static elm_map *make_map(uint32_t w, uint32_t h)
{
    elm_map *m = calloc(1, sizeof *m);
    m->layout = ELM_LAYOUT_SINGLE;
    m->width = w;
    m->height = h;
    m->pixels = malloc((size_t)w * h * 16);
    m->near_plane = 0.5;
    m->far_plane = 20.0;
    m->bias_constant = 0.5;
    m->bias_slope = 1.0;
    m->empty_value = -1.0f;
    for (int i = 0; i < 16; i++)
        m->view[i] = m->proj[i] = (i % 5 == 0);
    uint32_t seed = 12345;
    for (size_t i = 0; i < (size_t)w * h * 4; i++) {
        seed = seed * 1664525u + 1013904223u;
        m->pixels[i] = (i % 4 == 3) ? (float)(seed >> 8) / 16777216.0f : (float)(seed >> 16) / 4096.0f;
    }
    return m;
}

static void test_threaded_read(void)
{
    elm_map *m = make_map(301, 301);    /* square (elm(5)), not a multiple of any chunk height */
    static const elm_out_format fmts[] = { ELM_FORMAT_EXR, ELM_FORMAT_EXR_FLOAT };
    /* default, NONE, RLE, ZIPS, ZIP, PIZ */
    static const int comps[] = { 0, 1, 2, 3, 4, 5 };
    char path[512];
    elm_error err = { 0 };
    snprintf(path, sizeof path, "%s/m.exr", dir);
    for (int f = 0; f < 2; f++)
        for (size_t c = 0; c < sizeof comps / sizeof comps[0]; c++) {
            elm_write_desc d = { .format = fmts[f], .threads = 2, .compression = comps[c], .light_type = "spot", .light_name = "Key",
                                 .digest = "0123456789abcdef", .software = "test" };
            int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
            elm_status st = elm_map_write_fd(fd, m, &d, &err);
            close(fd);
            CHECK_MSG(st == ELM_OK, "write %d/%d: %s", f, comps[c], err.message);
            elm_map *one = NULL;
            elm_map_set_read_threads(1);
            st = elm_map_read(path, NULL, &one, NULL, &err);
            CHECK_MSG(st == ELM_OK, "read 1 thread: %s", err.message);
            for (int t = 2; t <= 5; t += 3) {
                elm_map *many = NULL;
                elm_map_set_read_threads(t);
                st = elm_map_read(path, NULL, &many, NULL, &err);
                CHECK_MSG(st == ELM_OK && one && many && many->width == one->width && many->height == one->height &&
                              memcmp(many->pixels, one->pixels, (size_t)one->width * one->height * 16) == 0,
                          "format %d compression %d: %d threads decode differently (%s)", f, comps[c], t, err.message);
                elm_map_destroy(many);
            }
            elm_map_destroy(one);
        }
    /* a file cut short: the same refusal, naming the same scanline */
    struct stat sb;
    stat(path, &sb);
    char cut[512];
    snprintf(cut, sizeof cut, "%s/cut.exr", dir);
    FILE *in = fopen(path, "rb"), *out = fopen(cut, "wb");
    size_t keep = (size_t)sb.st_size * 2 / 3;
    char *buf = malloc(keep);
    if (fread(buf, 1, keep, in) == keep)
        fwrite(buf, 1, keep, out);
    fclose(in);
    fclose(out);
    free(buf);
    elm_error e2 = { 0 };
    elm_error e1 = { 0 };
    elm_map *x = NULL;
    elm_map_set_read_threads(1);
    elm_status s1 = elm_map_read(cut, NULL, &x, NULL, &e1);
    elm_map_destroy(x);
    x = NULL;
    elm_map_set_read_threads(4);
    elm_status s2 = elm_map_read(cut, NULL, &x, NULL, &e2);
    elm_map_destroy(x);
    CHECK_MSG(s1 != ELM_OK && s1 == s2 && strstr(e1.message, "scanline") && strcmp(e1.message, e2.message) == 0,
              "truncated: 1 thread %d '%s', 4 threads %d '%s'", s1, e1.message, s2, e2.message);
    elm_map_set_read_threads(1);
    unlink(cut);
    unlink(path);
    elm_map_destroy(m);
}

/* Chunks of one value (empty rows) are compressed once and copied: the
 * file reads back exactly and is the same for any thread count. */
static void test_uniform_chunks(void)
{
    elm_map *m = make_map(300, 300);   /* single maps are square (elm(5)) */
    for (uint32_t y = 0; y < 300; y++)
        if (y < 70 || (y >= 130 && y < 250) || y == 299)
            for (uint32_t x = 0; x < 300; x++) {
                float *p = m->pixels + ((size_t)y * 300 + x) * 4;
                p[0] = p[1] = p[2] = 0.0f;
                p[3] = y >= 200 ? 0.25f : -1.0f;    /* two uniform values */
            }
    static const int comps[] = { 0, 2, 3, 4, 5 };
    char path[512];
    elm_error err = { 0 };
    snprintf(path, sizeof path, "%s/u.exr", dir);
    for (int f = 0; f < 2; f++)
        for (size_t c = 0; c < sizeof comps / sizeof comps[0]; c++) {
            void *bytes[2] = { NULL, NULL };
            size_t sizes[2] = { 0, 0 };
            for (int k = 0; k < 2; k++) {
                elm_write_desc d = { .format = f ? ELM_FORMAT_EXR_FLOAT : ELM_FORMAT_EXR, .threads = k ? 3 : 1,
                                     .compression = comps[c], .light_type = "spot", .light_name = "K",
                                     .digest = "0123456789abcdef", .software = "test" };
                int fd = open(path, O_RDWR | O_CREAT | O_TRUNC, 0644);
                CHECK(elm_map_write_fd(fd, m, &d, &err) == ELM_OK);
                struct stat sb;
                fstat(fd, &sb);
                sizes[k] = (size_t)sb.st_size;
                bytes[k] = malloc(sizes[k]);
                CHECK(pread(fd, bytes[k], sizes[k], 0) == (ssize_t)sizes[k]);
                close(fd);
            }
            CHECK_MSG(sizes[0] == sizes[1] && memcmp(bytes[0], bytes[1], sizes[0]) == 0,
                      "format %d compression %d: 1 and 3 threads write different files", f, comps[c]);
            free(bytes[0]);
            free(bytes[1]);
            if (f) {
                elm_map *back = NULL;
                CHECK(elm_map_read(path, NULL, &back, NULL, &err) == ELM_OK);
                CHECK_MSG(back && memcmp(back->pixels, m->pixels, (size_t)300 * 300 * 16) == 0,
                          "compression %d: the float map does not read back exactly", comps[c]);
                elm_map_destroy(back);
            }
        }
    unlink(path);
    elm_map_destroy(m);
}

/* elm's ZIP codec and reader (exrzip.c, exr.c's fast_chunk) against
 * OpenEXR's pipeline: every writer/reader pairing gives the same floats,
 * bit for bit, with special values and a layer; float maps read back as
 * written; damaged files are refused alike. */
/* The EXR reader below elm_map_read's finiteness rule: the codec
 * pairings must carry NaN, infinities and their payloads exactly. */
static elm_status read_codec(const char *path, elm_map **out, elm_error *err)
{
    *out = NULL;
    int fd = open(path, O_RDONLY);
    struct stat sb;
    if (fd < 0 || fstat(fd, &sb) != 0) {
        elm_errorf(err, ELM_ERR_IO, "%s: cannot open", path);
        if (fd >= 0)
            close(fd);
        return ELM_ERR_IO;
    }
    elm_limits lim;
    memset(&lim, 0, sizeof lim);
    elm_limits_resolve(&lim);
    elm_meta_info info;
    memset(&info, 0, sizeof info);
    elm_status st = elm_exr_read(fd, (uint64_t)sb.st_size, path, &lim, out, &info, err);
    close(fd);
    return st;
}

static void test_own_codec(void)
{
    elm_map *m = make_map(257, 257);
    size_t n = (size_t)257 * 257;
    m->incident = malloc(n * 12);
    for (size_t i = 0; i < n * 3; i++)
        m->incident[i] = (float)((i * 2654435761u) % 100000u) / 997.0f;
    const uint32_t special[] = { 0x7fc00000u, 0xffa00001u, 0x7f800000u, 0xff800000u, 0x80000000u,
                                 0x00000001u, 0x33800000u, 0x477ff000u, 0x7f7fffffu, 0x38800000u };
    for (size_t k = 0; k < sizeof special / sizeof special[0]; k++) {
        memcpy(&m->pixels[4 * (100 + k) + k % 3], &special[k], 4);
        memcpy(&m->incident[3 * (200 + k) + k % 3], &special[k], 4);
    }
    static const int comps[] = { 0, 1, 3, 4 };     /* default (ZIP), NONE, ZIPS, ZIP */
    char path[512];
    elm_error err = { 0 };
    snprintf(path, sizeof path, "%s/own.exr", dir);
    for (int f = 0; f < 2; f++)
        for (size_t c = 0; c < sizeof comps / sizeof comps[0]; c++) {
            elm_map *ref = NULL;
            for (int wown = 0; wown < 2; wown++) {
                elm_exr_zip_own_set(wown);
                elm_write_desc d = { .format = f ? ELM_FORMAT_EXR_FLOAT : ELM_FORMAT_EXR, .threads = 2,
                                     .compression = comps[c], .light_type = "spot", .light_name = "K",
                                     .digest = "0123456789abcdef", .software = "test" };
                int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
                CHECK(elm_map_write_fd(fd, m, &d, &err) == ELM_OK);
                close(fd);
                for (int rown = 0; rown < 2; rown++) {
                    elm_exr_zip_own_set(rown);
                    elm_map_set_read_threads(rown ? 2 : 1);
                    elm_map *back = NULL;
                    elm_status st = read_codec(path, &back, &err);
                    CHECK_MSG(st == ELM_OK && back && back->incident, "format %d compression %d writer %s reader %s: %s",
                              f, comps[c], wown ? "own" : "openexr", rown ? "own" : "openexr", err.message);
                    if (st != ELM_OK || !back || !back->incident) {
                        elm_map_destroy(back);
                        continue;
                    }
                    if (f)
                        CHECK_MSG(memcmp(back->pixels, m->pixels, n * 16) == 0 && memcmp(back->incident, m->incident, n * 12) == 0,
                                  "compression %d writer %d reader %d: the float map does not read back exactly", comps[c], wown, rown);
                    if (!ref) {
                        ref = back;
                        continue;
                    }
                    CHECK_MSG(memcmp(back->pixels, ref->pixels, n * 16) == 0 && memcmp(back->incident, ref->incident, n * 12) == 0,
                              "format %d compression %d: writer %s / reader %s reads other floats than OpenEXR's pair",
                              f, comps[c], wown ? "own" : "openexr", rown ? "own" : "openexr");
                    elm_map_destroy(back);
                }
            }
            elm_map_destroy(ref);
        }
    /* damaged ZIP files: cut short, and a flipped byte inside the chunk
     * data; refused (no crash), with the same message on 1 and 4 threads */
    elm_exr_zip_own_set(1);
    elm_write_desc d = { .format = ELM_FORMAT_EXR, .threads = 1, .light_type = "spot", .light_name = "K",
                         .digest = "0123456789abcdef", .software = "test" };
    int fd = open(path, O_RDWR | O_CREAT | O_TRUNC, 0644);
    CHECK(elm_map_write_fd(fd, m, &d, &err) == ELM_OK);
    {   /* elm_map_read itself refuses these values, naming the first */
        elm_map *x = NULL;
        elm_error e = { 0 };
        CHECK(elm_map_read(path, NULL, &x, NULL, &e) == ELM_ERR_PARSE && !x &&
              strstr(e.message, "the map holds non-finite values (layer RGB, texel 100,0)"));
    }
    struct stat sb;
    fstat(fd, &sb);
    size_t size = (size_t)sb.st_size;
    unsigned char *bytes = malloc(size);
    CHECK(pread(fd, bytes, size, 0) == (ssize_t)size);
    close(fd);
    for (int k = 0; k < 2; k++) {
        char bad[512];
        snprintf(bad, sizeof bad, "%s/bad.exr", dir);
        FILE *out = fopen(bad, "wb");
        if (k == 0) {
            fwrite(bytes, 1, size * 3 / 4, out);
        } else {
            unsigned char *c2 = malloc(size);
            memcpy(c2, bytes, size);
            for (size_t i = size / 2; i < size / 2 + 64; i++)
                c2[i] ^= 0x5a;
            fwrite(c2, 1, size, out);
            free(c2);
        }
        fclose(out);
        elm_error e4 = { 0 };
        elm_error e1 = { 0 };
        elm_map *x = NULL;
        elm_map_set_read_threads(1);
        elm_status s1 = elm_map_read(bad, NULL, &x, NULL, &e1);
        elm_map_destroy(x);
        x = NULL;
        elm_map_set_read_threads(4);
        elm_status s4 = elm_map_read(bad, NULL, &x, NULL, &e4);
        elm_map_destroy(x);
        CHECK_MSG(s1 == ELM_ERR_PARSE && s4 == s1 && strstr(e1.message, "scanline") && strcmp(e1.message, e4.message) == 0,
                  "%s ZIP file: 1 thread %d '%s', 4 threads %d '%s'", k ? "corrupt" : "truncated", s1, e1.message, s4, e4.message);
        unlink(bad);
    }
    free(bytes);
    elm_map_set_read_threads(1);
    unlink(path);
    elm_map_destroy(m);
}

int main(void)
{
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return 1;
    }
    test_big_alloc();
    test_threaded_read();
    test_uniform_chunks();
    test_own_codec();
    rmdir(dir);
    return check_summary("test_speed");
}
