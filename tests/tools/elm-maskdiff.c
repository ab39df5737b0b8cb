/* elm-maskdiff A.png B.png - compares two shadow masks (elm-apply --masks,
 * elm-ref --masks): prints the number of pixels that both cover (neither
 * is 128) whose lit state differs (A: > 128 lit; B likewise), then the
 * number of such common pixels. Exit 0, or 1 when a file cannot be read or
 * the sizes differ. For tests/cli/edges.sh and tests/bench_edges.sh. */
#include <stdio.h>
#include <stdlib.h>

#include "../../formats/oiio.h"

static uint8_t *read_mask(const elm_oiio_api *api, const char *path, uint32_t *w, uint32_t *h)
{
    elm_error err = { 0 };
    elm_oiio_png r = { 0 };
    if (api->png_read(path, 16384, &r, &err) != 0) {
        fprintf(stderr, "elm-maskdiff: %s: %s\n", path, err.message);
        return NULL;
    }
    free(r.keys);
    free(r.values);
    *w = r.width;
    *h = r.height;
    uint16_t *px = r.pixels;
    size_t count = (size_t)*w * *h;
    uint8_t *m = malloc(count ? count : 1);
    for (size_t i = 0; m && i < count; i++)
        m[i] = (uint8_t)(px[4 * i] / 257);
    free(px);
    return m;
}

int main(int argc, char **argv)
{
    if (argc != 3) {
        fprintf(stderr, "usage: elm-maskdiff A.png B.png\n");
        return 2;
    }
    elm_error err = { 0 };
    const elm_oiio_api *api = elm_oiio(&err);
    if (!api) {
        fprintf(stderr, "elm-maskdiff: %s\n", err.message);
        return 1;
    }
    uint32_t wa, ha, wb, hb;
    uint8_t *a = read_mask(api, argv[1], &wa, &ha), *b = a ? read_mask(api, argv[2], &wb, &hb) : NULL;
    if (!a || !b || wa != wb || ha != hb) {
        if (a && b)
            fprintf(stderr, "elm-maskdiff: %ux%u and %ux%u differ in size\n", wa, ha, wb, hb);
        free(a);
        free(b);
        return 1;
    }
    unsigned long long diff = 0, common = 0;
    for (size_t i = 0; i < (size_t)wa * ha; i++) {
        if (a[i] == 128 || b[i] == 128)
            continue;
        common++;
        diff += (a[i] > 128) != (b[i] > 128);
    }
    printf("%llu %llu\n", diff, common);
    free(a);
    free(b);
    return 0;
}
