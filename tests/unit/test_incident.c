/* test_incident.c - the incident layer of an ELM through the file formats:
 * written into EXR (half and float) and read back exactly (float) or to
 * half precision, with elm:ambient* and elm:range; absent from PNG; a map
 * without it reads back without it; a file whose layer does not fit the
 * memory limit beside RGBA reads back as a plain map. */
#include <fcntl.h>
#include <unistd.h>

#include "check.h"
#include "../../formats/formats.h"

static elm_map *make_map(uint32_t w, uint32_t h, int with_layer)
{
    elm_map *m = calloc(1, sizeof *m);
    m->layout = ELM_LAYOUT_SINGLE;
    m->width = w;
    m->height = h;
    m->pixels = malloc((size_t)w * h * 16);
    if (with_layer)
        m->incident = malloc((size_t)w * h * 12);
    for (size_t i = 0; i < (size_t)w * h; i++) {
        for (int k = 0; k < 3; k++) {
            m->pixels[4 * i + (size_t)k] = (float)(0.01 * (double)(i % 97) + k);
            if (with_layer)
                m->incident[3 * i + (size_t)k] = (float)(1.0 / 3.0 + 0.125 * (double)(i % 13) + 10 * k);
        }
        m->pixels[4 * i + 3] = (float)((double)i / (double)(w * h));
    }
    elm_mat4_identity(m->view);
    elm_mat4_perspective(1.0, 1.0, 0.5, 20.0, m->proj);
    m->near_plane = 0.5;
    m->far_plane = 20.0;
    m->bias_constant = 0.5;
    m->bias_slope = 1.0;
    m->empty_value = -1.0f;
    m->ambient[0] = 0.25f;
    m->ambient[1] = 0.5f;
    m->ambient[2] = 0.75f;
    m->light_range = 12.0;
    return m;
}

static elm_map *roundtrip(const elm_map *m, elm_out_format f, const char *path, const elm_limits *lim)
{
    elm_write_desc wd = { .format = f, .threads = 1, .light_type = "spot", .light_name = "L", .digest = "0123456789abcdef",
                          .software = "test" };
    elm_error err = { 0 };
    int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    CHECK(fd >= 0);
    elm_status st = elm_map_write_fd(fd, m, &wd, &err);
    CHECK_MSG(st == ELM_OK, "write: %s", err.message);
    close(fd);
    elm_map *r = NULL;
    st = elm_map_read(path, lim, &r, NULL, &err);
    CHECK_MSG(st == ELM_OK, "read: %s", err.message);
    return r;
}

int main(void)
{
    char dir[] = "/tmp/elm-incident.XXXXXX", path[256];
    CHECK(mkdtemp(dir) != NULL);
    const uint32_t W = 37, H = 37;   /* single maps are square (elm(5)) */
    elm_map *m = make_map(W, H, 1);

    snprintf(path, sizeof path, "%s/f.exr", dir);
    elm_map *r = roundtrip(m, ELM_FORMAT_EXR_FLOAT, path, NULL);
    if (r) {
        CHECK(r->incident != NULL);
        int same = r->incident && memcmp(r->incident, m->incident, (size_t)W * H * 12) == 0;
        CHECK_MSG(same, "exr-float: the layer reads back bit-exactly");
        CHECK(memcmp(r->pixels, m->pixels, (size_t)W * H * 16) == 0);
        CHECK(r->ambient[0] == 0.25f && r->ambient[1] == 0.5f && r->ambient[2] == 0.75f);
        CHECK(r->light_range == 12.0);
    }
    elm_map_destroy(r);

    snprintf(path, sizeof path, "%s/h.exr", dir);
    r = roundtrip(m, ELM_FORMAT_EXR, path, NULL);
    if (r && r->incident) {
        double worst = 0;
        for (size_t i = 0; i < (size_t)W * H * 3; i++)
            worst = fmax(worst, fabs(r->incident[i] - m->incident[i]) / fabs(m->incident[i]));
        CHECK_MSG(worst <= 1.0 / 2048, "exr (half): relative error %g > 2^-11", worst);
    } else {
        CHECK_MSG(0, "exr (half): the layer is missing");
    }
    /* 16 bytes of RGBA a texel fit, 28 do not: the layer is dropped */
    elm_limits lim;
    memset(&lim, 0, sizeof lim);
    elm_limits_resolve(&lim);
    lim.max_memory_bytes = (uint64_t)W * H * 20;
    elm_map_destroy(r);
    r = roundtrip(m, ELM_FORMAT_EXR, path, &lim);
    CHECK(r && r->incident == NULL && r->pixels);
    elm_map_destroy(r);

    snprintf(path, sizeof path, "%s/p.png", dir);
    r = roundtrip(m, ELM_FORMAT_PNG16, path, NULL);
    CHECK(r && r->incident == NULL);
    elm_map_destroy(r);

    /* a map without the layer writes and reads back without it */
    elm_map *plain = make_map(W, H, 0);
    snprintf(path, sizeof path, "%s/plain.exr", dir);
    r = roundtrip(plain, ELM_FORMAT_EXR, path, NULL);
    CHECK(r && r->incident == NULL && r->ambient[0] == 0 && r->light_range == 0);
    elm_map_destroy(r);
    elm_map_destroy(plain);
    elm_map_destroy(m);

    const char *names[] = { "f.exr", "h.exr", "p.png", "plain.exr" };
    for (size_t i = 0; i < 4; i++) {
        snprintf(path, sizeof path, "%s/%s", dir, names[i]);
        unlink(path);
    }
    rmdir(dir);
    return check_summary("test_incident");
}
