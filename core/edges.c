/* edges.c - the exact-edges resolver: elm-ref's rays at the pixels the
 * final pass could not decide (see edges.h, and "Ambiguity" in apply.c). */
#include <stdlib.h>
#include <string.h>

#include "edges.h"
#include "../ref/ref.h"

struct elm_edges {
    elm_ref *ref;
    const elm_light **lights;
    uint32_t map_count;
    elm_edge_resolver resolver;
};

static elm_status resolve(void *user, const elm_apply_desc *d, uint32_t map, const uint32_t *pixels, size_t count,
                          uint8_t *out, uint64_t *out_rays)
{
    elm_edges *e = user;
    *out_rays = 0;
    if (map >= e->map_count)
        return ELM_ERR_INVALID_ARGUMENT;
    elm_ref_render_desc rd;
    memset(&rd, 0, sizeof rd);
    rd.width = d->width;
    rd.height = d->height;
    memcpy(rd.view, d->view, sizeof rd.view);
    memcpy(rd.proj, d->proj, sizeof rd.proj);
    rd.lights = &e->lights[map];
    rd.light_count = 1;
    rd.threads = d->threads;
    elm_ref_stats st;
    uint8_t *masks[1] = { out };
    elm_status rc = elm_ref_masks_at(e->ref, &rd, pixels, count, NULL, &st, masks);
    *out_rays = st.primary_rays + st.shadow_rays;
    return rc;
}

static void destroy(elm_edges *e)
{
    if (!e)
        return;
    elm_ref_destroy(e->ref);
    free(e->lights);
    free(e);
}

static elm_status create(const elm_scene *scene, const elm_light *const *lights, uint32_t map_count, int threads,
                         const elm_log *log, elm_edges **out, double *out_build)
{
    *out = NULL;
    if (!scene || (map_count && !lights))
        return ELM_ERR_INVALID_ARGUMENT;
    for (uint32_t m = 0; m < map_count; m++)
        if (!lights[m])
            return ELM_ERR_INVALID_ARGUMENT;
    elm_edges *e = calloc(1, sizeof *e);
    if (!e || !(e->lights = calloc(map_count ? map_count : 1, sizeof *e->lights))) {
        free(e);
        return ELM_ERR_OUT_OF_MEMORY;
    }
    memcpy(e->lights, lights, map_count * sizeof *lights);
    e->map_count = map_count;
    elm_ref_desc rd = { .threads = threads };
    if (log)
        rd.log = *log;
    elm_status rc = elm_ref_create(scene, &rd, &e->ref, out_build);
    if (rc != ELM_OK) {
        destroy(e);
        return rc;
    }
    e->resolver.resolve = resolve;
    e->resolver.user = e;
    *out = e;
    return ELM_OK;
}

static const elm_edge_resolver *resolver(elm_edges *e)
{
    return e ? &e->resolver : NULL;
}

const elm_edges_api *elm_edges_entry(void)
{
    static const elm_edges_api api = { ELM_EDGES_ABI, create, resolver, destroy, elm_ref_backend };
    return &api;
}
