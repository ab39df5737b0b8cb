/* edges.h - exact shadow edges for the final pass (elm-apply --edges
 * exact): an elm_edge_resolver (elm.h) that answers the ambiguous pixels
 * with elm-ref's own primary and shadow rays (elm_ref_masks_at), so the
 * masks equal elm-ref's there by construction.
 *
 * Built into elm-edges.so (loaded by elm-apply only when the option is
 * used, so that elm-apply's start-up does not pay for Embree) and into
 * libelmref.a (for the tests). The .so's one entry point is
 * elm_edges_entry, returning the table below. */
#ifndef ELM_EDGES_H
#define ELM_EDGES_H

#include "elm.h"

#ifdef __cplusplus
extern "C" {
#endif

#define ELM_EDGES_ABI 1

typedef struct elm_edges elm_edges;

typedef struct elm_edges_api {
    int abi;                    /* ELM_EDGES_ABI */
    /* Builds elm-ref's BVH of scene (kept alive by the caller until
     * destroy); lights[m] is the light of map m (map_count of them, each
     * non-NULL). threads 0 = elm_default_threads(). out_build_seconds may be NULL.
     * Errors as elm_ref_create. */
    elm_status (*create)(const elm_scene *scene, const elm_light *const *lights, uint32_t map_count,
                         int threads, const elm_log *log, elm_edges **out, double *out_build_seconds);
    /* The resolver to put in elm_apply_desc.edges (valid until destroy). */
    const elm_edge_resolver *(*resolver)(elm_edges *edges);
    void (*destroy)(elm_edges *edges);
    const char *(*backend)(void);   /* "Embree 3.13.5" */
} elm_edges_api;

const elm_edges_api *elm_edges_entry(void);

#ifdef __cplusplus
}
#endif
#endif
