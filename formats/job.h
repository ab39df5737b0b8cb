/*
 * job.h - the whole elm job in a few calls: what elm-bake and elm-apply do,
 * for programs that link libelm (installed as <elm/job.h>; documented in
 * elm(3), the file formats in elm(5)).
 *
 * An elm_job holds one glTF scene, loaded and validated with the same
 * hardening and resource limits as elm-bake, its lights merged with an
 * optional light definition file, and the resolved bake parameters, output
 * format, output file name and input digest of every light. From it:
 * bake a light into memory or into a file (atomically), read a map back
 * and check that it belongs to the scene, render a camera lit by maps.
 * A light baked through a job with default settings is, byte for byte,
 * the file elm-bake writes for it with the same scene, light file and
 * options.
 *
 * Baking every light of a scene into a directory takes a loop of three
 * calls: samples/bake-all.c, and the example of elm(3); the final pass:
 * samples/apply-camera.c. tests/cli/install.sh builds them against the
 * installed library and compares their maps with elm-bake's (cmp) and
 * their image with elm-apply's (idiff).
 *
 * Errors: every function that can fail returns an elm_status and writes
 * "FILE: ELEMENT: problem" (or "light \"NAME\": problem") into its elm_error
 * *err (elm.h); err may be NULL. A job is used by one thread at a time (it owns an OSMesa
 * context, made on the first bake or apply, current on that thread).
 */
#ifndef ELM_JOB_H
#define ELM_JOB_H

#include "formats.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct elm_job_desc {
    const char *scene_path;     /* .gltf or .glb; required */
    const char *lights_path;    /* light definition file (elm(5)), or NULL */
    int scene_index;            /* the glTF scene to use, when set_scene_index */
    int set_scene_index;        /* 0: the file's default scene */
    elm_limits limits;          /* zero fields: the defaults (elm-bake(1), LIMITS) */
    /* Settings over the light file's, as elm-bake's options: a nonzero
     * resolution, near or far, a set_bias_* flag, a nonzero ambient. */
    elm_bake_desc bake;
    elm_out_format format;      /* 0: the light file's per light, else EXR */
    int threads;                /* 0: elm_default_threads(), the processors online, at most 8 */
    int compression;            /* EXR maps: 0 = the format's default, else 1 + EXR_COMPRESSION_*
                                   (elm_write_desc.compression) */
    int zip_level;              /* EXR ZIP/ZIPS: zlib level 1..9; 0 = 4 */
    const char *software;       /* the maps' software tag; NULL: "elm-bake VERSION" */
    elm_log log;                /* notes and warnings of the loaders; NULL fn: silent */
} elm_job_desc;

typedef struct elm_job elm_job;

/* Loads desc->scene_path, applies desc->lights_path, validates the result
 * and resolves every light's bake parameters. Codes as elm_gltf_load and
 * elm_lights_file_apply; ELM_ERR_INVALID_ARGUMENT for impossible bake
 * settings (the message names the light). A scene without lights is not
 * an error (elm_job_light_count is then 0). */
elm_status elm_job_open(const elm_job_desc *desc, elm_job **out_job, elm_error *err);
/* Frees the job, its scene and its GL context. NULL is fine. */
void elm_job_close(elm_job *job);

/* The scene, after the light file (read only: the job's parameters were
 * resolved from it). */
const elm_scene *elm_job_scene(const elm_job *job);
uint32_t elm_job_light_count(const elm_job *job);
/* Index of the light called name, or -1. */
int elm_job_find_light(const elm_job *job, const char *name);

/* For light i (< elm_job_light_count; NULL or 0 otherwise): */
const elm_bake_params *elm_job_params(const elm_job *job, uint32_t i);
elm_out_format elm_job_format(const elm_job *job, uint32_t i);
/* The file name elm-bake -o DIR gives the light: the name made
 * file-name safe (elm_file_name_safe), "-2", "-3", ... where two lights
 * would clash case-insensitively, then ".exr" or ".png". */
const char *elm_job_file_name(const elm_job *job, uint32_t i);
/* The input digest the light's map records (elm:inputDigest, elm(5)). */
const char *elm_job_digest(const elm_job *job, uint32_t i);

/* Bakes light i into a new map (free with elm_map_destroy). The map must
 * fit the memory limit (ELM_ERR_LIMIT, checked before rendering). cancel
 * as for elm_bake_run; may be NULL. */
elm_status elm_job_bake(elm_job *job, uint32_t i, volatile int *cancel, elm_map **out_map,
                        elm_error *err);
/* Writes a map of light i to path in the light's format with its
 * metadata, atomically (elm_map_write_file). */
elm_status elm_job_write(const elm_job *job, uint32_t i, const elm_map *map, const char *path,
                         elm_error *err);
/* elm_job_bake + elm_job_write + elm_map_destroy. */
elm_status elm_job_bake_file(elm_job *job, uint32_t i, const char *path, elm_error *err);

/* Reads an ELM as elm-apply does (limits: the job's, with 8 GiB for the
 * file and memory unless the job set them; non-finite values refused)
 * and finds its light: *out_light (may be NULL) is the scene light's
 * index when the map's elm:inputDigest matches the scene (elm_digest_check),
 * else -1 and the reason is in err (the map is returned all the same:
 * elm-apply warns, or fails with --strict). */
elm_status elm_job_read_map(const elm_job *job, const char *path, elm_map **out_map, int *out_light,
                            elm_error *err);

/* What elm_job_apply_camera renders. */
typedef struct elm_job_camera_desc {
    uint32_t camera;            /* index in the scene's cameras[] (0: the first) */
    uint32_t width;             /* 0: 1024 */
    uint32_t height;            /* 0: from the camera's aspect ratio, as elm-apply's --size W */
    const elm_map *const *maps; /* map_count maps lighting the image */
    uint32_t map_count;
    const elm_apply_desc *apply;    /* NULL: the defaults; else its base, filter,
                                       threads, shading (its size and matrices
                                       are ignored) */
} elm_job_camera_desc;

/* Renders desc's camera lit by its maps into out_pixels (width*height*4
 * floats, RGBA, linear cd/m^2, top row first), as elm-apply does. The
 * height used is returned in *out_height (may be NULL); out_pixels NULL:
 * only that. */
elm_status elm_job_apply_camera(elm_job *job, const elm_job_camera_desc *desc, float *out_pixels,
                                uint32_t *out_height, elm_error *err);

/* ---- also usable without a job ---- */

/* The digest elm-bake records in elm:inputDigest and elm-apply checks:
 * 16 lowercase hex digits of FNV-1a 64 over the scene's digest (its input
 * files), the light (name, type, position, direction, up, colour,
 * intensity, range, cones; for a light with a projected texture also its
 * kind, its files' digest, scale and extent) and the bake parameters (resolution, the
 * user's near and far, bias, ambient, depth bits), in memory order. */
void elm_digest_compute(const elm_scene *scene, const elm_light *light, const elm_bake_params *params,
                        char out[17]);

/* Does a map read with light name, type and digest (elm_map_read's
 * outputs) come from scene? Recomputes the digest for the scene light of
 * that name under the settings the map records or implies, as elm-apply:
 * its resolution and bias, near/far fitted or as recorded, ambient 0 or
 * defs' (elm_lights_file_apply's out_defs, may be NULL), depth bits 32, 16
 * or 8. Returns the light's index, or -1 with a reason in *why (static). */
int elm_digest_check(const elm_scene *scene, const elm_light_def *defs, const elm_map *map,
                     const char *light_name, const char *light_type, const char *digest,
                     const char **why);

/* "point", "spot", "directional" (as the maps record it), else "none". */
const char *elm_light_type_name(elm_light_type type);

/* name made safe as a file name: [A-Za-z0-9._-] kept, other bytes '_', no
 * leading '.', at most 100 bytes (and out_size - 1), "light" if empty. */
void elm_file_name_safe(const char *name, char *out, size_t out_size);

/* elm_map_write_fd into path, atomically (a temp file beside it, renamed
 * over it when complete; removed on failure). */
elm_status elm_map_write_file(const char *path, const elm_map *map, const elm_write_desc *desc,
                              elm_error *err);
/* elm_frame_write_fd into path, atomically. */
elm_status elm_frame_write_file(const char *path, const elm_frame_desc *desc, elm_error *err);

#ifdef __cplusplus
}
#endif
#endif
