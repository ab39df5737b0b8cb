/*
 * fuzz_elm.c - the ELM header peek (elm_map_peek, which elm-apply and
 * elm-bake run on every map first), the header reader (elm_map_read_header,
 * elm-apply's maps out of reach) and the ELM reader (elm_map_read) on EXR
 * and PNG bytes, as elm-apply uses them: the peek's strings end in NUL; a
 * map that reads back must be one elm-apply can use
 * as is (formats.h, elm.h elm_final_pass_render): layout matching the
 * size, finite matrices, near < far, NUL-terminated names; every pixel is
 * read, so ASan sees any short allocation.
 */
#define FUZZ_NAME "elm"
#include <math.h>

#include "../../formats/formats.h"
#include "fuzz.h"

static char in_path[600];
static volatile double sink;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (!in_path[0])
        fuzz_path(in_path, sizeof in_path, "map.elm");
    fuzz_write(in_path, data, size);
    elm_map_peek_info pk;
    memset(&pk, 0x55, sizeof pk);
    if (elm_map_peek(in_path, &pk) == ELM_OK) {
        FUZZ_ASSERT(memchr(pk.digest, 0, sizeof pk.digest) && memchr(pk.software, 0, sizeof pk.software));
        FUZZ_ASSERT(pk.have_reach == 0 || pk.have_reach == 1);
        double v = pk.light_range + pk.ambient[0] + pk.ambient[1] + pk.ambient[2];
        for (int k = 0; k < 16 && pk.have_reach; k++)
            v += pk.view[k];
        sink = v;
    }
    elm_limits lim;
    memset(&lim, 0, sizeof lim);
    lim.max_file_bytes = 4 << 20;
    lim.max_texture_dim = 512;
    lim.max_memory_bytes = 64 << 20;
    elm_map *map = NULL, *hdr = NULL;
    elm_error err = { 0 };
    elm_map_info mi, hi;
    /* the header alone (elm-apply's maps out of reach): a map without
     * pixels, refused with the file's name */
    memset(&hi, 0x55, sizeof hi);
    elm_status hst = elm_map_read_header(in_path, &lim, &hdr, &hi, &err);
    if (hst != ELM_OK) {
        FUZZ_ASSERT(hdr == NULL && err.message[0] != 0);
        FUZZ_ASSERT(strncmp(err.message, in_path, strlen(in_path)) == 0);
    } else {
        FUZZ_ASSERT(hdr != NULL && hdr->pixels == NULL && hdr->incident == NULL);
        FUZZ_ASSERT(memchr(hi.light_name, 0, sizeof hi.light_name) && memchr(hi.digest, 0, sizeof hi.digest));
    }
    memset(&mi, 0x55, sizeof mi);
    err.message[0] = 0;
    elm_status st = elm_map_read(in_path, &lim, &map, &mi, &err);
    /* a map read whole (an EXR) has a header read alone, the same */
    if (st == ELM_OK && hst != ELM_ERR_UNSUPPORTED) {
        FUZZ_ASSERT(hst == ELM_OK && hdr->width == map->width && hdr->height == map->height &&
                    hdr->layout == map->layout);
        FUZZ_ASSERT(memcmp(hdr->view, map->view, sizeof hdr->view) == 0 &&
                    memcmp(&hdr->near_plane, &map->near_plane, sizeof hdr->near_plane) == 0 &&
                    memcmp(&hdr->far_plane, &map->far_plane, sizeof hdr->far_plane) == 0 &&
                    memcmp(&hdr->bias_constant, &map->bias_constant, sizeof hdr->bias_constant) == 0);
        FUZZ_ASSERT(strcmp(hi.light_name, mi.light_name) == 0 && strcmp(hi.digest, mi.digest) == 0);
    }
    elm_map_destroy(hdr);
    if (st != ELM_OK) {
        FUZZ_ASSERT(map == NULL);
        FUZZ_ASSERT(err.message[0] != 0);
        FUZZ_ASSERT(strncmp(err.message, in_path, strlen(in_path)) == 0);
        return 0;
    }
    FUZZ_ASSERT(map != NULL && map->pixels != NULL);
    FUZZ_ASSERT(memchr(mi.light_name, 0, sizeof mi.light_name) && memchr(mi.light_type, 0, sizeof mi.light_type) &&
                memchr(mi.digest, 0, sizeof mi.digest));
    FUZZ_ASSERT(map->width >= 1 && map->width <= 512);
    if (map->layout == ELM_LAYOUT_SINGLE)
        FUZZ_ASSERT(map->height == map->width);
    else
        FUZZ_ASSERT(map->layout == ELM_LAYOUT_CUBE && map->height == 6 * map->width);
    FUZZ_ASSERT(isfinite(map->near_plane) && isfinite(map->far_plane) && map->far_plane > map->near_plane);
    for (int k = 0; k < 16; k++)
        FUZZ_ASSERT(isfinite(map->view[k]) && isfinite(map->proj[k]));
    double s = 0;
    for (size_t i = 0; i < (size_t)map->width * map->height * 4; i++)
        s += map->pixels[i];
    sink = s;
    elm_map_destroy(map);
    return 0;
}
