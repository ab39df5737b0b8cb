/*
 * job.c - the elm_job convenience layer (job.h): scene + light file +
 * parameters + bake + write + read + apply, with elm-bake's and
 * elm-apply's defaults, on top of the existing formats/ and core/ calls.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <unistd.h>

#include "gltf_internal.h"
#include "internal.h"
#include "job.h"

#define FNV_INIT 0xcbf29ce484222325ull

typedef struct job_light {
    elm_light_def def;          /* bake desc + format after all overrides */
    elm_bake_params params;
    char file_name[160];
    char digest[17];
} job_light;

struct elm_job {
    elm_scene *scene;
    elm_light_def *defs;        /* the light file's, or NULL */
    job_light *lights;
    elm_limits limits;          /* resolved */
    elm_limits user_limits;     /* as given: elm_job_read_map's defaults */
    int threads;
    int compression, zip_level; /* elm_job_desc's */
    char software[128];
    elm_error_log capture;      /* forwards to the user's log, keeps the last error */
    elm_log log;                /* capture's */
    elm_error last_error;
    elm_context *ctx;
    elm_final_pass *pass;
};


/* A failed core call: its own log message if it left one. */
static elm_status fail_core(elm_job *j, elm_error *err, elm_status st, const char *what)
{
    if (j->last_error.message[0])
        return elm_errorf(err, st, "%s: %s", what, j->last_error.message);
    return elm_errorf(err, st, "%s: %s", what, elm_status_string(st));
}

const char *elm_light_type_name(elm_light_type t)
{
    return t == ELM_LIGHT_POINT ? "point" : t == ELM_LIGHT_SPOT ? "spot" : t == ELM_LIGHT_DIRECTIONAL ? "directional" : "none";
}

void elm_file_name_safe(const char *name, char *out, size_t out_size)
{
    if (!out || !out_size)
        return;
    size_t k = 0;
    for (const char *p = name ? name : ""; *p && k + 1 < out_size && k < 100; p++) {
        char c = *p;
        int ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                 c == '-' || c == '_' || (c == '.' && k > 0);
        out[k++] = ok ? c : '_';
    }
    out[k] = '\0';
    if (!k)
        snprintf(out, out_size, "light");
}

void elm_digest_compute(const elm_scene *s, const elm_light *l, const elm_bake_params *p, char out[17])
{
    uint64_t h = elm_gltf_fnv1a(FNV_INIT, s->digest, strlen(s->digest));
    h = elm_gltf_fnv1a(h, l->name, strlen(l->name));
    h = elm_gltf_fnv1a(h, &l->type, sizeof l->type);
    h = elm_gltf_fnv1a(h, l->position, sizeof l->position);
    h = elm_gltf_fnv1a(h, l->direction, sizeof l->direction);
    h = elm_gltf_fnv1a(h, l->up, sizeof l->up);
    h = elm_gltf_fnv1a(h, l->color, sizeof l->color);
    h = elm_gltf_fnv1a(h, &l->intensity, sizeof l->intensity);
    h = elm_gltf_fnv1a(h, &l->range, sizeof l->range);
    h = elm_gltf_fnv1a(h, &l->inner_cone, sizeof l->inner_cone);
    h = elm_gltf_fnv1a(h, &l->outer_cone, sizeof l->outer_cone);
    if (l->cookie) {    /* only then: the digests of lights without one stay what they were */
        h = elm_gltf_fnv1a(h, &l->cookie, sizeof l->cookie);
        h = elm_gltf_fnv1a(h, &l->cookie_digest, sizeof l->cookie_digest);
        h = elm_gltf_fnv1a(h, l->cookie_scale, sizeof l->cookie_scale);
        h = elm_gltf_fnv1a(h, l->cookie_extent, sizeof l->cookie_extent);
    }
    h = elm_gltf_fnv1a(h, &p->resolution, sizeof p->resolution);
    h = elm_gltf_fnv1a(h, &p->near_plane, sizeof p->near_plane);
    h = elm_gltf_fnv1a(h, &p->far_plane, sizeof p->far_plane);
    h = elm_gltf_fnv1a(h, &p->bias_constant, sizeof p->bias_constant);
    h = elm_gltf_fnv1a(h, &p->bias_slope, sizeof p->bias_slope);
    h = elm_gltf_fnv1a(h, &p->bias_absolute, sizeof p->bias_absolute);
    h = elm_gltf_fnv1a(h, p->ambient, sizeof p->ambient);
    h = elm_gltf_fnv1a(h, &p->depth_bits, sizeof p->depth_bits);
    if (p->camera.model != ELM_MODEL_LAMBERT) {     /* view-independent digests stay as they were */
        h = elm_gltf_fnv1a(h, &p->camera.model, sizeof p->camera.model);
        h = elm_gltf_fnv1a(h, p->camera.position, sizeof p->camera.position);
        /* glTF maps whose incident layer no longer carries the diffuse
         * lobe's weight (elm(5)): older ones are out of date */
        const int incident_unweighted = 2;
        if (p->camera.model == ELM_MODEL_GLTF)
            h = elm_gltf_fnv1a(h, &incident_unweighted, sizeof incident_unweighted);
        if (p->environment)     /* only then: digests without one stay as they were */
            h = elm_gltf_fnv1a(h, &p->environment->digest, sizeof p->environment->digest);
    }
    snprintf(out, 17, "%016llx", (unsigned long long)h);
}

int elm_digest_check(const elm_scene *s, const elm_light_def *defs, const elm_map *map,
                     const char *light_name, const char *light_type, const char *digest,
                     const char **why)
{
    const char *scratch;
    if (!why)
        why = &scratch;
    const elm_light *l = NULL;
    uint32_t li = 0;
    for (uint32_t k = 0; k < s->light_count; k++)
        if (strcmp(s->lights[k].name, light_name) == 0) {
            l = &s->lights[k];
            li = k;
        }
    if (!l) {
        *why = "its light is not in the scene";
        return -1;
    }
    if (strcmp(elm_light_type_name(l->type), light_type) != 0) {
        *why = "the scene's light of that name has another type";
        return -1;
    }
    if ((l->type == ELM_LIGHT_POINT) != (map->layout == ELM_LAYOUT_CUBE) && l->type != ELM_LIGHT_SPOT) {
        *why = "the map's layout does not fit the light's type";
        return -1;
    }
    elm_bake_params p;
    memset(&p, 0, sizeof p);
    p.resolution = map->width;
    p.bias_constant = map->bias_constant;
    p.bias_slope = map->bias_slope;
    p.bias_absolute = map->bias_absolute;
    p.camera = map->camera;
    elm_environment env_id;     /* only its digest counts */
    memset(&env_id, 0, sizeof env_id);
    env_id.digest = map->environment_digest;
    if (map->environment_digest)
        p.environment = &env_id;
    const double nears[2] = { 0.0, map->near_plane }, fars[2] = { 0.0, map->far_plane };
    const uint32_t bits[3] = { 32, 16, 8 };
    for (int a = 0; a < (defs ? 2 : 1); a++) {
        if (a)
            memcpy(p.ambient, defs[li].bake.ambient, sizeof p.ambient);
        else
            memset(p.ambient, 0, sizeof p.ambient);
        for (int n = 0; n < 2; n++)
            for (int f = 0; f < 2; f++)
                for (int b = 0; b < 3; b++) {
                    p.near_plane = nears[n];
                    p.far_plane = fars[f];
                    p.depth_bits = bits[b];
                    char d[17];
                    elm_digest_compute(s, l, &p, d);
                    if (strcmp(d, digest) == 0)
                        return (int)li;
                }
    }
    *why = "elm:inputDigest does not match: the scene, the light or its bake settings "
           "changed since the bake (or it was baked with --ambient)";
    return -1;
}

static elm_status write_atomic(const char *path, const elm_map *map, const elm_write_desc *wd,
                               const elm_frame_desc *fd_desc, elm_error *err)
{
    elm_atomic *a = NULL;
    int fd = -1;
    elm_status st = elm_atomic_open(path, &a, &fd, err);
    if (st != ELM_OK)
        return st;
    elm_error msg = { 0 };
    st = map ? elm_map_write_fd(fd, map, wd, &msg) : elm_frame_write_fd(fd, fd_desc, &msg);
    if (st != ELM_OK) {
        elm_atomic_abort(a);
        return elm_errorf(err, st, "%s: %s", path, msg.message[0] ? msg.message : elm_status_string(st));
    }
    return elm_atomic_commit(a, err);
}

elm_status elm_map_write_file(const char *path, const elm_map *map, const elm_write_desc *desc,
                              elm_error *err)
{
    if (!path || !map || !desc)
        return elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "elm_map_write_file: invalid arguments");
    return write_atomic(path, map, desc, NULL, err);
}

elm_status elm_frame_write_file(const char *path, const elm_frame_desc *desc, elm_error *err)
{
    if (!path || !desc)
        return elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "elm_frame_write_file: invalid arguments");
    return write_atomic(path, NULL, NULL, desc, err);
}

/* ------------------------------------------------------------ the job */

static uint32_t format_depth_bits(elm_out_format f)
{
    return f == ELM_FORMAT_PNG8 ? 8 : f == ELM_FORMAT_PNG16 ? 16 : 32;
}

/* elm-bake's order: the light file's settings, then the options. */
static void merge_settings(elm_light_def *def, const elm_job_desc *d)
{
    const elm_bake_desc *cl = &d->bake;
    elm_bake_desc *b = &def->bake;
    if (cl->resolution) b->resolution = cl->resolution;
    if (cl->near_plane > 0) b->near_plane = cl->near_plane;
    if (cl->far_plane > 0) b->far_plane = cl->far_plane;
    if (cl->set_bias_constant) { b->bias_constant = cl->bias_constant; b->set_bias_constant = 1; }
    if (cl->set_bias_slope) { b->bias_slope = cl->bias_slope; b->set_bias_slope = 1; }
    if (cl->set_bias_absolute) { b->bias_absolute = cl->bias_absolute; b->set_bias_absolute = 1; }
    if (cl->ambient[0] != 0 || cl->ambient[1] != 0 || cl->ambient[2] != 0)
        memcpy(b->ambient, cl->ambient, sizeof b->ambient);
    if (d->format) def->format = d->format;
    if (!def->format) def->format = ELM_FORMAT_EXR;
    b->depth_bits = format_depth_bits(def->format);
}

static void unique_file_name(const elm_job *j, uint32_t i)
{
    job_light *jl = &j->lights[i];
    const char *ext = (jl->def.format == ELM_FORMAT_PNG8 || jl->def.format == ELM_FORMAT_PNG16) ? ".png" : ".exr";
    char base[128];
    elm_file_name_safe(j->scene->lights[i].name, base, sizeof base);
    for (int n = 1;; n++) {
        if (n == 1)
            snprintf(jl->file_name, sizeof jl->file_name, "%s%s", base, ext);
        else
            snprintf(jl->file_name, sizeof jl->file_name, "%s-%d%s", base, n, ext);
        int clash = 0;
        for (uint32_t k = 0; k < i && !clash; k++)
            clash = strcasecmp(j->lights[k].file_name, jl->file_name) == 0;
        if (!clash)
            return;
    }
}

elm_status elm_job_open(const elm_job_desc *desc, elm_job **out_job, elm_error *err)
{
    elm_error_clear(err);
    if (!out_job)
        return elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "elm_job_open: invalid arguments");
    *out_job = NULL;
    if (!desc || !desc->scene_path)
        return elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "elm_job_open: no scene path");
    elm_job *j = calloc(1, sizeof *j);
    if (!j)
        return elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "out of memory");
    j->capture = (elm_error_log){ .next = desc->log, .err = &j->last_error };
    j->log = elm_error_log_log(&j->capture);
    j->user_limits = desc->limits;
    j->limits = desc->limits;
    elm_limits_resolve(&j->limits);
    j->threads = elm_threads_resolve(desc->threads);
    j->compression = desc->compression;
    j->zip_level = desc->zip_level;
    if (desc->software)
        snprintf(j->software, sizeof j->software, "%s", desc->software);
    else
        snprintf(j->software, sizeof j->software, "elm-bake %s (build %s)", ELM_VERSION_STRING, elm_build_id());

    elm_gltf_desc gd;
    memset(&gd, 0, sizeof gd);
    gd.path = desc->scene_path;
    gd.scene_index = desc->scene_index;
    gd.set_scene_index = desc->set_scene_index;
    gd.limits = j->limits;
    gd.log = desc->log;
    elm_status st = elm_gltf_load(&gd, &j->scene, err);
    if (st == ELM_OK && desc->lights_path)
        st = elm_lights_file_apply(desc->lights_path, &j->limits, j->scene, &j->defs, err);
    if (st == ELM_OK) {
        elm_error msg = { 0 };
        st = elm_scene_validate(j->scene, &msg);
        if (st != ELM_OK)
            elm_errorf(err, st, "%s: %s", desc->scene_path, msg.message);
    }
    if (st == ELM_OK && j->scene->light_count) {
        j->lights = calloc(j->scene->light_count, sizeof *j->lights);
        if (!j->lights)
            st = elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "out of memory");
    }
    for (uint32_t i = 0; st == ELM_OK && i < j->scene->light_count; i++) {
        job_light *jl = &j->lights[i];
        const elm_light *l = &j->scene->lights[i];
        if (j->defs)
            jl->def = j->defs[i];
        jl->def.light = *l;
        merge_settings(&jl->def, desc);
        elm_error_clear(&j->last_error);
        st = elm_bake_params_resolve(j->scene, l, &jl->def.bake, &j->log, &jl->params);
        if (st != ELM_OK) {
            char what[160];
            snprintf(what, sizeof what, "light \"%.100s\"", l->name);
            fail_core(j, err, st, what);
            break;
        }
        unique_file_name(j, i);
        elm_digest_compute(j->scene, l, &jl->params, jl->digest);
    }
    if (st != ELM_OK) {
        elm_job_close(j);
        return st;
    }
    *out_job = j;
    return ELM_OK;
}

void elm_job_close(elm_job *job)
{
    if (!job)
        return;
    elm_final_pass_destroy(job->pass);
    elm_context_destroy(job->ctx);
    free(job->lights);
    free(job->defs);
    elm_scene_destroy(job->scene);
    free(job);
}

const elm_scene *elm_job_scene(const elm_job *job)
{
    return job ? job->scene : NULL;
}

uint32_t elm_job_light_count(const elm_job *job)
{
    return job ? job->scene->light_count : 0;
}

int elm_job_find_light(const elm_job *job, const char *name)
{
    for (uint32_t i = 0; job && name && i < job->scene->light_count; i++)
        if (strcmp(job->scene->lights[i].name, name) == 0)
            return (int)i;
    return -1;
}

static const job_light *light_at(const elm_job *job, uint32_t i)
{
    return job && i < job->scene->light_count ? &job->lights[i] : NULL;
}

const elm_bake_params *elm_job_params(const elm_job *job, uint32_t i)
{
    const job_light *jl = light_at(job, i);
    return jl ? &jl->params : NULL;
}

elm_out_format elm_job_format(const elm_job *job, uint32_t i)
{
    const job_light *jl = light_at(job, i);
    return jl ? jl->def.format : ELM_FORMAT_DEFAULT;
}

const char *elm_job_file_name(const elm_job *job, uint32_t i)
{
    const job_light *jl = light_at(job, i);
    return jl ? jl->file_name : NULL;
}

const char *elm_job_digest(const elm_job *job, uint32_t i)
{
    const job_light *jl = light_at(job, i);
    return jl ? jl->digest : NULL;
}

static elm_status need_context(elm_job *j, elm_error *err)
{
    if (j->ctx)
        return ELM_OK;
    elm_context_desc cd = { .log = j->log, .threads = j->threads > 2 ? 2 : j->threads };
    elm_error_clear(&j->last_error);
    elm_status st = elm_context_create(&cd, &j->ctx);
    if (st != ELM_OK) {
        elm_context_destroy(j->ctx);
        j->ctx = NULL;
        return fail_core(j, err, st, "OpenGL context");
    }
    return ELM_OK;
}

elm_status elm_job_bake(elm_job *job, uint32_t i, volatile int *cancel, elm_map **out_map,
                        elm_error *err)
{
    elm_error_clear(err);
    if (out_map)
        *out_map = NULL;
    const job_light *jl = light_at(job, i);
    if (!jl || !out_map)
        return elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "elm_job_bake: invalid arguments");
    const elm_light *l = &job->scene->lights[i];
    const elm_bake_params *p = &jl->params;
    uint64_t r = p->resolution;
    uint64_t bytes = r * r * 16u * (p->layout == ELM_LAYOUT_CUBE ? 6u : 1u);
    if (bytes > job->limits.max_memory_bytes)
        return elm_errorf(err, ELM_ERR_LIMIT,
                          "light \"%s\": a %llu^2%s map needs %llu bytes, over the memory limit of %llu", l->name,
                          (unsigned long long)r, p->layout == ELM_LAYOUT_CUBE ? " x 6 cube" : "",
                          (unsigned long long)bytes, (unsigned long long)job->limits.max_memory_bytes);
    elm_status st = need_context(job, err);
    if (st != ELM_OK)
        return st;
    elm_error_clear(&job->last_error);
    st = elm_bake_run(job->ctx, job->scene, l, p, cancel, NULL, out_map);
    if (st != ELM_OK) {
        char what[160];
        snprintf(what, sizeof what, "light \"%.100s\": bake failed", l->name);
        return fail_core(job, err, st, what);
    }
    return ELM_OK;
}

elm_status elm_job_write(const elm_job *job, uint32_t i, const elm_map *map, const char *path,
                         elm_error *err)
{
    const job_light *jl = light_at(job, i);
    if (!jl || !map || !path)
        return elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "elm_job_write: invalid arguments");
    const elm_light *l = &job->scene->lights[i];
    elm_write_desc wd = { .format = jl->def.format, .threads = job->threads, .compression = job->compression,
                          .zip_level = job->zip_level, .light_type = elm_light_type_name(l->type),
                          .light_name = l->name, .digest = jl->digest, .software = job->software };
    return elm_map_write_file(path, map, &wd, err);
}

elm_status elm_job_bake_file(elm_job *job, uint32_t i, const char *path, elm_error *err)
{
    if (!path)
        return elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "elm_job_bake_file: no path");
    elm_map *map = NULL;
    elm_status st = elm_job_bake(job, i, NULL, &map, err);
    if (st == ELM_OK)
        st = elm_job_write(job, i, map, path, err);
    elm_map_destroy(map);
    return st;
}

elm_status elm_job_read_map(const elm_job *job, const char *path, elm_map **out_map, int *out_light,
                            elm_error *err)
{
    elm_error_clear(err);
    if (out_light)
        *out_light = -1;
    if (out_map)
        *out_map = NULL;
    if (!job || !path || !out_map)
        return elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "elm_job_read_map: invalid arguments");
    /* as elm-apply: maps may be larger than any texture */
    elm_limits lim = job->user_limits;
    if (!lim.max_file_bytes)
        lim.max_file_bytes = (uint64_t)8 << 30;
    if (!lim.max_memory_bytes)
        lim.max_memory_bytes = (uint64_t)8 << 30;
    elm_limits_resolve(&lim);
    elm_map_info mi;
    elm_map *map = NULL;
    elm_status st = elm_map_read(path, &lim, &map, &mi, err);
    if (st != ELM_OK)
        return st;
    const char *why = NULL;
    int li = elm_digest_check(job->scene, job->defs, map, mi.light_name, mi.light_type, mi.digest, &why);
    if (li < 0)
        elm_errorf(err, ELM_OK, "%s: light \"%s\": %s", path, mi.light_name, why);
    if (out_light)
        *out_light = li;
    *out_map = map;
    return ELM_OK;
}

elm_status elm_job_apply_camera(elm_job *job, const elm_job_camera_desc *cd, float *out_pixels,
                                uint32_t *out_height, elm_error *err)
{
    elm_error_clear(err);
    if (!cd)
        return elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "elm_job_apply_camera: invalid arguments");
    const uint32_t camera = cd->camera, count = cd->map_count;
    uint32_t width = cd->width, height = cd->height;
    const elm_map *const *maps = cd->maps;
    const elm_apply_desc *desc = cd->apply;
    if (!job || camera >= job->scene->camera_count || (count && !maps) || width > ELM_APPLY_MAX_SIZE ||
        height > ELM_APPLY_MAX_SIZE)
        return elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "elm_job_apply_camera: invalid arguments");
    const elm_camera *cam = &job->scene->cameras[camera];
    if (!width)
        width = 1024;
    if (!height) {
        /* elm-apply's rule for --size W */
        double aspect = cam->orthographic ? fabs(cam->xmag / cam->ymag) : cam->aspect;
        if (aspect > 0)
            height = (uint32_t)fmax(1.0, fmin((double)ELM_APPLY_MAX_SIZE, floor(width / aspect + 0.5)));
        else
            height = (uint32_t)fmax(1.0, floor(width * 0.75 + 0.5));
    }
    if (out_height)
        *out_height = height;
    if (!out_pixels)
        return ELM_OK;
    elm_apply_desc ad;
    if (desc)
        ad = *desc;
    else
        memset(&ad, 0, sizeof ad);
    ad.width = width;
    ad.height = height;
    if (!ad.threads)
        ad.threads = job->threads;
    if (!ad.log.fn)
        ad.log = job->log;
    if (elm_camera_matrices(cam, width, height, ad.view, ad.proj, NULL) != ELM_OK)
        return elm_errorf(err, ELM_ERR_INVALID_SCENE, "camera \"%s\": invalid (singular transform or projection)",
                          cam->name);
    elm_status st = need_context(job, err);
    if (st != ELM_OK)
        return st;
    elm_error_clear(&job->last_error);
    if (!job->pass) {
        st = elm_final_pass_create(job->ctx, job->scene, &job->log, &job->pass);
        if (st != ELM_OK)
            return fail_core(job, err, st, "final pass");
    }
    ad.maps = maps;
    ad.map_count = count;
    st = elm_final_pass_render(job->pass, &ad, NULL, NULL, out_pixels, NULL);
    if (st != ELM_OK) {
        char what[160];
        snprintf(what, sizeof what, "camera \"%.100s\"", cam->name);
        return fail_core(job, err, st, what);
    }
    return ELM_OK;
}
