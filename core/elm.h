/*
 * elm.h - libelm, the rendering core of elm (Extended Light Maps).
 *
 * An extended light map (ELM; Brabec & Seidel, "Extended Light Maps", GAME-ON
 * 2000) is one RGBA image per light, rendered from the light:
 *   RGB  the light channel: the radiance (cd/m^2, linear, glTF photometric
 *        units) of the frontmost surface as the light sees it, lit by that
 *        light alone (ambient + Lambert diffuse with textures);
 *   A    the shadow channel: that surface's light-space depth z, encoded as
 *        the paper's linear fog factor  f = (far - bias - z) / (far - near).
 * A point is lit by the light iff its own f (computed without bias) is not
 * smaller than the stored f.
 *
 * What this library does: it holds a scene in memory (meshes, instances,
 * materials, textures, lights: elm_scene), resolves the bake parameters of a
 * light (elm_bake_params_resolve), and renders the generation pass with
 * OSMesa into float buffers (elm_bake_run), producing elm_map.
 * What it does not do: it reads and writes no files, parses no argv, prints
 * nothing and never exits. File formats live in formats/, the CLI in cli/.
 * Diagnostics go to the optional log callback of each desc.
 *
 * Conventions (stated once, valid everywhere):
 *   - Coordinates: glTF's right-handed, +Y up, metres. Matrices are column
 *     major (m[col*4 + row]), double precision, as in glTF.
 *   - Lights and cameras look down their local -Z.
 *   - Pixel buffers are row-major, top row first (the image as it is seen),
 *     tightly packed, 4 floats per pixel (R, G, B, A), unless stated.
 *   - Ownership: every *_create / *_load has a *_destroy that accepts NULL.
 *     Arrays are pointer + *_count. Out-parameters are out_* and come last.
 *   - Every enum keeps 0 for "default"/"invalid", so a zeroed desc means
 *     "use defaults".
 *   - Option structs (*_desc, *_options), one rule: a zeroed field is the
 *     default (0, NULL, the enum's 0); where zero is a real value, a flag
 *     or bitmask says whether the field is given (so zero still means
 *     "the default"). Calls that would take 8 or more positional
 *     arguments take such a struct, filled with designated initialisers.
 *   - threads, everywhere it appears (descs, elm_map_set_read_threads,
 *     elm_job_desc, elm_ref_desc): 0 = elm_default_threads(), the
 *     processors online, at most 8 (what the programs use without -j);
 *     1 = the calling thread alone; N = at most N. The results never
 *     depend on it.
 *
 * Example: a complete program that loads a scene (formats.h), bakes its
 * first light and prints what the map holds. This text is the test:
 * tests/cli/install.sh compiles it from the installed header and runs it.
 * Build: cc -o first-light first-light.c $(pkg-config --cflags --libs --static elm)
 *     #include <stdio.h>
 *     #include <elm/formats.h>
 *
 *     int main(int argc, char **argv)
 *     {
 *         elm_error err = { 0 };
 *         elm_gltf_desc gd = { .path = argv[1] };
 *         elm_scene *scene;
 *         if (argc != 2 || elm_gltf_load(&gd, &scene, &err) != ELM_OK)
 *             return fprintf(stderr, "%s\n", argc != 2 ? "usage: first-light SCENE" : err.message), 1;
 *         elm_context *ctx = NULL;
 *         elm_bake_params p;
 *         elm_map *map = NULL;
 *         elm_status st = scene->light_count ? ELM_OK : ELM_ERR_NOT_FOUND;
 *         if (st == ELM_OK)
 *             st = elm_context_create(&(elm_context_desc){ .threads = 2 }, &ctx);
 *         if (st == ELM_OK)
 *             st = elm_bake_params_resolve(scene, &scene->lights[0], NULL, NULL, &p);
 *         if (st == ELM_OK)
 *             st = elm_bake_run(ctx, scene, &scene->lights[0], &p, NULL, NULL, &map);
 *         if (st == ELM_OK)
 *             printf("%s: %ux%u, %llu texels covered, near %.6g far %.6g\n", scene->lights[0].name,
 *                    map->width, map->height, (unsigned long long)map->covered_texels,
 *                    map->near_plane, map->far_plane);
 *         else
 *             fprintf(stderr, "%s: %s\n", argv[1], elm_status_string(st));
 *         elm_map_destroy(map);
 *         elm_context_destroy(ctx);
 *         elm_scene_destroy(scene);
 *         return st != ELM_OK;
 *     }
 */
#ifndef ELM_H
#define ELM_H

#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define ELM_VERSION_STRING "0.1.0"
/* The sources this library was built from: 12 hexadecimal digits of a
 * SHA-256 over them (core/, formats/, cli/), so two builds of the same
 * sources agree and any change to them gives another id. elm-bake
 * records it in elm:software ("elm-bake 0.1.0 (build 0123456789ab)"), so
 * that a map another build baked is not taken as up to date. */
const char *elm_build_id(void);
/* Version of the ELM file format (metadata key elm:format). */
#define ELM_FORMAT_VERSION 1

/* ---------------------------------------------------------------- status */
/* One list, so codes and messages cannot drift. */
#define ELM_STATUS_LIST(X)                                              \
    X(ELM_OK, "ok")                                                     \
    X(ELM_ERR_INVALID_ARGUMENT, "invalid argument")                     \
    X(ELM_ERR_OUT_OF_MEMORY, "out of memory")                           \
    X(ELM_ERR_IO, "input/output error")                                 \
    X(ELM_ERR_PARSE, "malformed input")                                 \
    X(ELM_ERR_INVALID_SCENE, "invalid scene")                           \
    X(ELM_ERR_UNSUPPORTED, "unsupported feature")                       \
    X(ELM_ERR_LIMIT, "resource limit exceeded")                         \
    X(ELM_ERR_NOT_FOUND, "not found")                                   \
    X(ELM_ERR_GL, "OpenGL/OSMesa failure")                              \
    X(ELM_ERR_INTERRUPTED, "interrupted")

typedef enum elm_status {
#define ELM_X_ENUM(name, msg) name,
    ELM_STATUS_LIST(ELM_X_ENUM)
#undef ELM_X_ENUM
    ELM_STATUS_COUNT
} elm_status;

/* Static string for a status; never NULL. */
const char *elm_status_string(elm_status status);

/* What threads = 0 means everywhere: the processors online (1 when that
 * is unknown), at most 8. */
#define ELM_DEFAULT_THREADS_MAX 8
int elm_default_threads(void);
/* threads > 0 ? threads : elm_default_threads(). */
int elm_threads_resolve(int threads);

/* Log callback: level 0 = error, 1 = warning, 2 = note, 3 = verbose. */
typedef void (*elm_log_fn)(void *user, int level, const char *message);

typedef struct elm_log {
    elm_log_fn fn;     /* NULL: silent */
    void *user;
} elm_log;

/* One error channel, one rule. Every function of libelm that can fail
 * returns an elm_status and leaves the words for that failure (a message
 * naming the file and the element) in the caller's elm_error:
 *   - the functions of formats.h and job.h and elm_scene_validate take
 *     it as an argument, elm_error *err (NULL: silent), just before the
 *     out-parameters;
 *   - the passes of this header that take an elm_log (in their desc or as
 *     an argument: elm_context_create, elm_bake_params_resolve,
 *     elm_bake_run, elm_final_pass_create, elm_apply_run, elm_ref_create)
 *     send notes (levels 1-3) and the error (level 0) to that log, and
 *     elm_error_log makes the log that keeps the level-0 message in an
 *     elm_error while it passes everything on: the caller then holds the
 *     same elm_error as from a loader.
 * On ELM_OK the elm_error is left as it was or cleared; zero it
 * (elm_error err = { 0 }) before a call whose message is wanted. */
#define ELM_ERROR_MAX 1024
typedef struct elm_error {
    elm_status status;            /* the status returned with message
                                     (elm_error_log leaves it as it was: the
                                     caller has the status the pass returned) */
    char message[ELM_ERROR_MAX];  /* "" when none */
} elm_error;

/* Prints fmt into e->message, sets e->status = status and returns status,
 * so that a failure reads  return elm_errorf(err, ELM_ERR_PARSE, "%s: ...", path).
 * e may be NULL (then only status is returned). */
elm_status elm_errorf(elm_error *e, elm_status status, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
/* elm_errorf with a va_list. */
elm_status elm_verrorf(elm_error *e, elm_status status, const char *fmt, va_list ap)
    __attribute__((format(printf, 3, 0)));
/* e's message, "" for NULL. */
const char *elm_error_message(const elm_error *e);
/* Back to no error: status ELM_OK, message "" (NULL e: nothing). */
void elm_error_clear(elm_error *e);

typedef struct elm_error_log {
    elm_log next;      /* may be silent */
    elm_error *err;    /* may be NULL */
} elm_error_log;
/* The elm_log of c (which must outlive its use): level-0 messages are kept
 * in c->err, every message goes on to c->next. */
elm_log elm_error_log_log(elm_error_log *c);

/* Progress callback: done of total units of work (tiles of a face, EXR
 * chunks, ...) are finished; called on the caller's thread, done rising
 * to total. For meters: never needed for correctness. */
typedef void (*elm_progress_fn)(void *user, uint64_t done, uint64_t total);

typedef struct elm_progress {
    elm_progress_fn fn;  /* NULL: none */
    void *user;
} elm_progress;

/* ----------------------------------------------------------------- scene */

typedef enum elm_alpha_mode {
    ELM_ALPHA_OPAQUE = 0,
    ELM_ALPHA_MASK = 1,
    ELM_ALPHA_BLEND = 2
} elm_alpha_mode;

typedef enum elm_wrap {
    ELM_WRAP_REPEAT = 0,
    ELM_WRAP_CLAMP = 1,
    ELM_WRAP_MIRROR = 2
} elm_wrap;

typedef enum elm_filter {
    ELM_FILTER_DEFAULT = 0, /* linear, with mipmaps for minification */
    ELM_FILTER_NEAREST = 1,
    ELM_FILTER_LINEAR = 2,
    ELM_FILTER_NEAREST_MIPMAP_NEAREST = 3,
    ELM_FILTER_LINEAR_MIPMAP_NEAREST = 4,
    ELM_FILTER_NEAREST_MIPMAP_LINEAR = 5,
    ELM_FILTER_LINEAR_MIPMAP_LINEAR = 6
} elm_filter;

/* A decoded image: RGBA8, top row first, width*4 bytes per row. The colour
 * space is decided by the use (base colour and emissive are sRGB). */
typedef struct elm_image {
    uint32_t width, height;
    uint8_t *pixels;        /* owned by the scene */
    /* A light texture given as OpenEXR (elm(5)): its linear RGBA floats,
     * width*height*4, top row first, which the bake and elm-ref sample
     * instead of pixels (then its sRGB encoding, clamped to 0..1, for
     * code that reads 8 bits); NULL for every other image (code that
     * builds images must set it). Owned by the scene. */
    float *hdr;
} elm_image;

/* A texture: an image plus sampler state. */
typedef struct elm_texture {
    uint32_t image;         /* index into scene->images */
    elm_wrap wrap_s, wrap_t;
    elm_filter mag_filter, min_filter;
} elm_texture;

/* A texture reference of a material. */
typedef struct elm_texture_ref {
    int32_t texture;        /* index into scene->textures, -1 = none */
    uint32_t texcoord;      /* 0 = TEXCOORD_0, 1 = TEXCOORD_1 */
    /* KHR_texture_transform as a 2x3 affine matrix, column major:
     * uv' = [m0 m2 m4; m1 m3 m5] * (u, v, 1). Identity when absent. */
    float transform[6];
} elm_texture_ref;

typedef struct elm_material {
    const char *name;       /* may be "" */
    float base_color[4];    /* linear RGBA factor */
    elm_texture_ref base_color_texture;
    float emissive[3];      /* linear, already times emissive_strength */
    elm_texture_ref emissive_texture;
    elm_alpha_mode alpha_mode;
    float alpha_cutoff;     /* MASK only */
    int double_sided;
    /* glTF metallic-roughness (Appendix B). Used by camera-aware bakes and
     * elm-ref; view-independent bakes are Lambert on base colour only.
     * The loader fills glTF's defaults (1, 1); a zeroed material is a
     * dielectric mirror, which only the specular terms see. */
    float metallic, roughness;              /* factors, 0..1 */
    elm_texture_ref metallic_roughness_texture; /* linear; G = roughness, B = metallic */
    elm_texture_ref normal_texture;         /* tangent space, linear */
    float normal_scale;                     /* glTF normalTexture.scale (default 1) */
    elm_texture_ref occlusion_texture;      /* R; scales the ambient term only */
    float occlusion_strength;               /* glTF occlusionTexture.strength (default 1) */
} elm_material;

/* One triangle list. Vertex attributes are in the mesh's local space. */
typedef struct elm_primitive {
    uint32_t vertex_count;
    float *positions;       /* 3 * vertex_count */
    float *normals;         /* 3 * vertex_count; never NULL (flat if absent) */
    float *texcoords[2];    /* 2 * vertex_count each, or NULL */
    float *colors;          /* 4 * vertex_count linear RGBA, or NULL */
    float *tangents;        /* 4 * vertex_count (xyz unit, w = +-1 bitangent
                               sign, glTF TANGENT), or NULL: from the file,
                               or generated by MikkTSpace's rules where a
                               normal texture needs them */
    uint32_t index_count;   /* multiple of 3 */
    uint32_t *indices;      /* all < vertex_count */
    int32_t material;       /* index into scene->materials, -1 = default */
    float bounds_min[3], bounds_max[3];   /* local AABB of the positions */
} elm_primitive;

typedef struct elm_mesh {
    const char *name;
    uint32_t primitive_count;
    elm_primitive *primitives;
} elm_mesh;

/* One placed copy of a mesh (glTF node with a mesh, or one
 * EXT_mesh_gpu_instancing instance). */
typedef struct elm_instance {
    uint32_t mesh;          /* index into scene->meshes */
    double world[16];       /* local-to-world, column major */
    const char *node_name;
} elm_instance;

typedef enum elm_light_type {
    ELM_LIGHT_NONE = 0,
    ELM_LIGHT_POINT = 1,
    ELM_LIGHT_SPOT = 2,
    ELM_LIGHT_DIRECTIONAL = 3
} elm_light_type;

/* A light's projected texture ("cookie", the paper's spotlight texture):
 * its linear RGB times cookie_scale multiplies the light's colour per
 * direction (elm(5), LIGHT DEFINITION FILES, "texture", has the exact
 * projections; the reference lookup is elm_ref_cookie in ref/ref.h).
 * In the light's frame (x right, y up, the light looks down -z):
 *   PROJECT, spot: s = 0.5 + 0.5 x / (-z tan(outer_cone)), t = 0.5 - 0.5 y /
 *     (-z tan(outer_cone)) (the image's square holds the outer cone's
 *     circle inscribed; 0 where -z <= 0), clamped to the edge texels;
 *   PROJECT, directional: x, y relative to the light's position,
 *     s = 0.5 + x / cookie_extent[0], t = 0.5 - y / cookie_extent[1],
 *     repeating;
 *   CUBE (point): GL's cube-map face selection on (x, y, z), images 0..5
 *     = +X -X +Y -Y +Z -Z, each face clamped at its own edges;
 *   EQUIRECT (point): s = 0.5 + atan2(x, -z) / (2 pi) repeating,
 *     t = 0.5 - asin(y / |p|) / pi clamped (the image's centre is the
 *     light's direction, its top row straight up).
 * (s, t) are texture coordinates with t = 0 at the image's top row;
 * lookups are bilinear between texel centres on level 0 (no mipmaps),
 * sRGB-decoded (the images are RGBA8; alpha is ignored). */
typedef enum elm_cookie_type {
    ELM_COOKIE_NONE = 0,
    ELM_COOKIE_PROJECT = 1,     /* spot: over the cone; directional: over cookie_extent */
    ELM_COOKIE_CUBE = 2,        /* point: six images */
    ELM_COOKIE_EQUIRECT = 3     /* point: one equirectangular image */
} elm_cookie_type;

/* A light in world space. Units are glTF's KHR_lights_punctual units:
 * point and spot intensity in candela, directional in lux. */
typedef struct elm_light {
    const char *name;       /* unique within the scene, never NULL */
    elm_light_type type;
    double position[3];     /* world; unused for directional */
    double direction[3];    /* world, unit: where the light points */
    double up[3];           /* world, unit, orthogonal to direction */
    float color[3];         /* linear RGB */
    float intensity;
    float range;            /* 0 = infinite */
    float inner_cone, outer_cone;    /* radians, spot only */
    /* The projected texture (see elm_cookie_type); a zeroed light has
     * none. The images belong to the scene (scene->images). */
    elm_cookie_type cookie;
    uint32_t cookie_images[6];  /* indices into scene->images; CUBE: all
                                   six (square, one size), else [0] */
    float cookie_scale[3];      /* linear factor on the texels (the light
                                   file's default: 1) */
    double cookie_extent[2];    /* PROJECT on a directional light: metres
                                   along right and up */
    const char *cookie_name;    /* the file name(s) as the light file gives
                                   them, each ending in '\0', then one more
                                   '\0' ("a.png\0\0"; a cube: six names):
                                   owned by the scene; NULL when none */
    uint64_t cookie_digest;     /* FNV-1a 64 of the image files' bytes;
                                   part of the input digest */
} elm_light;

typedef struct elm_camera {
    const char *name;
    int orthographic;
    double yfov, aspect;    /* aspect 0 = unspecified */
    double xmag, ymag;
    double znear, zfar;     /* zfar 0 = infinite */
    double world[16];       /* camera-to-world */
    uint32_t source;        /* index in the glTF file's cameras[] array that
                               this placement (node) uses; 0 elsewhere */
} elm_camera;

/* The in-memory scene. Plain data: formats/ fills it, core reads it.
 * All strings and arrays are owned by the scene and freed by
 * elm_scene_destroy; allocate them with malloc (or elm_scene_strdup). */
typedef struct elm_scene {
    uint32_t image_count;     elm_image *images;
    uint32_t texture_count;   elm_texture *textures;
    uint32_t material_count;  elm_material *materials;
    uint32_t mesh_count;      elm_mesh *meshes;
    uint32_t instance_count;  elm_instance *instances;
    uint32_t light_count;     elm_light *lights;
    uint32_t camera_count;    elm_camera *cameras;
    /* Digest of the inputs (file bytes, scene index, ...) that produced the
     * scene, 16 lowercase hex digits; filled by the loader. */
    char digest[17];
} elm_scene;

/* glTF's default material (for primitives whose material is -1). */
const elm_material *elm_material_default(void);

/* New empty scene (all counts 0). ELM_ERR_OUT_OF_MEMORY on failure. */
elm_status elm_scene_create(elm_scene **out_scene);
/* Frees the scene and everything it owns. NULL is fine. */
void elm_scene_destroy(elm_scene *scene);
/* malloc'ed copy of s (NULL -> ""), or NULL when out of memory. */
char *elm_scene_strdup(const char *s);

/* Checks the scene's invariants (indices in range, finite numbers, unit
 * directions, ...). On failure writes a message naming the element into
 * err (NULL: silent) and returns ELM_ERR_INVALID_SCENE. */
elm_status elm_scene_validate(const elm_scene *scene, elm_error *err);

/* World-space bounds of the whole scene (all instances). Returns 0 when the
 * scene has no geometry. */
int elm_scene_bounds(const elm_scene *scene, double out_min[3], double out_max[3]);

/* Total triangle count over all instances. */
uint64_t elm_scene_triangle_count(const elm_scene *scene);

/* ------------------------------------------------------------ environment */
/* The environment of a camera-aware bake's reflections (elm-bake
 * --environment): a cube map of linear RGB radiance in world axes, GL's
 * cube-map convention (faces 0 +X, 1 -X, 2 +Y, 3 -Y, 4 +Z, 5 -Z; (sc, tc)
 * per face as elm_cookie_type's CUBE; row 0 of a face is t = 0, the top of
 * the image a file gives), with a box-prefiltered mip chain: level l has
 * faces of s_l = max(1, size >> l) texels, each texel the mean of the 2x2
 * texels of level l - 1 it covers (the last row or column of an odd size
 * is repeated). A lookup of direction R at roughness r reads level
 *   lod = r * (levels - 1)
 * trilinearly (bilinear within one face, edges clamped, no filtering
 * across faces; linear between floor(lod) and the next level). */
#define ELM_ENV_MAX_LEVELS 16
typedef struct elm_environment {
    uint32_t size;                      /* face edge of level 0 */
    uint32_t levels;                    /* 1 + floor(log2(size)) */
    float *level[ELM_ENV_MAX_LEVELS];   /* 6 faces of s_l^2 RGB floats, face k at k s_l^2 3 */
    char name[256];                     /* the file name(s) as given */
    uint64_t digest;                    /* FNV-1a 64 of the files' bytes and the scale */
} elm_environment;

/* Fills levels 1.. from level 0 (env->size, env->level[0] set; levels
 * allocated here). ELM_ERR_OUT_OF_MEMORY on failure. */
elm_status elm_environment_prefilter(elm_environment *env);
/* Frees the levels and env itself. NULL is fine. */
void elm_environment_destroy(elm_environment *env);
/* The mip level a roughness reads: roughness (clamped to 0..1) * (levels - 1). */
double elm_environment_lod(const elm_environment *env, double roughness);

/* --------------------------------------------------------- bake parameters */

/* Per-light bake settings as the user gives them. Zero = default. */
typedef struct elm_bake_desc {
    uint32_t resolution;    /* map edge in texels (cube: per face); 0 = 1024 */
    double near_plane;      /* 0 = fitted to the visible geometry */
    double far_plane;       /* 0 = fitted to the visible geometry */
    /* Bias, in units of the texel footprint at the receiver's depth
     * (w = 2 z tan(fov/2) / res for perspective, extent / res for ortho):
     *   bias(z, theta) = w * (bias_constant + bias_slope * tan(theta))
     *                    + bias_absolute + quantisation step (integer maps)
     * Negative values = use default; 0 is a real value. */
    double bias_constant;   /* default 0.5 */
    double bias_slope;      /* default 1.0 */
    double bias_absolute;   /* metres; default 0 */
    float ambient[3];       /* ambient radiance factor times albedo; default 0 */
    /* Bits of depth the output keeps (8, 16 for PNG; 32 for float).
     * Used for the quantisation term of the bias. 0 = 32. */
    uint32_t depth_bits;
    int set_bias_constant, set_bias_slope, set_bias_absolute; /* nonzero: use the value even if 0 */
    /* Nonzero: do not render the incident-light layer (elm_map.incident);
     * formats that cannot store it (PNG) need not pay for it. */
    int no_incident;
} elm_bake_desc;

/* The camera of a camera-aware (view-dependent) bake. A zeroed one (model
 * ELM_MODEL_LAMBERT) is today's view-independent bake: ambient + Lambert
 * diffuse on base colour. */
typedef enum elm_shading_model {
    ELM_MODEL_LAMBERT = 0,      /* view-independent (the default) */
    ELM_MODEL_GLTF = 1,         /* glTF 2.0 Appendix B metallic-roughness
                                   BRDF for the camera at position */
    ELM_MODEL_PAPER = 2         /* the paper's trick: Lambert + Blinn-Phong
                                   (halfway vector) of a second light at the
                                   camera, shininess from roughness */
} elm_shading_model;

#define ELM_CAMERA_NAME_MAX 128

typedef struct elm_view_camera {
    elm_shading_model model;
    double position[3];         /* world: where the specular is seen from */
    double view[16], proj[16];  /* the camera's (recorded, not rendered with) */
    char name[ELM_CAMERA_NAME_MAX];     /* "" for an explicit --eye camera */
} elm_view_camera;

typedef enum elm_map_layout {
    ELM_LAYOUT_NONE = 0,
    ELM_LAYOUT_SINGLE = 1,  /* one width x height image (spot, directional) */
    ELM_LAYOUT_CUBE = 2     /* six faces, see elm_map */
} elm_map_layout;

/* Resolved bake parameters: what elm_bake_run will do. */
typedef struct elm_bake_params {
    elm_map_layout layout;
    uint32_t resolution;
    int orthographic;
    double fov;             /* perspective full angle (radians); cube: pi/2 */
    double ortho_half[2];   /* orthographic half extents (x, y), metres */
    double near_plane, far_plane;   /* user values, 0 = fit */
    double clip_near, clip_far;     /* GL clip planes used for rendering */
    double bias_constant, bias_slope, bias_absolute;
    float ambient[3];
    uint32_t depth_bits;
    int no_incident;        /* as elm_bake_desc */
    /* Camera-aware bakes: set by the caller after elm_bake_params_resolve
     * (zero: view-independent). Not ELM_MODEL_LAMBERT: the map gets the
     * diffuse and specular layers (elm_map.diffuse, .specular). */
    elm_view_camera camera;
    /* Camera-aware bakes only: the environment whose reflection the map
     * carries (elm_map.reflection), or NULL. environment_world: compute the
     * reflection vectors in world space instead of the camera's eye space
     * (the paper's setup); for the unit test that compares the two. */
    const elm_environment *environment;
    int environment_world;
    /* World-to-light view matrix (for cubes: of the light's frame; faces
     * derive from it, see elm_cube_face_view) and projection. */
    double view[16];
    double proj[16];
} elm_bake_params;

/* Resolves defaults: map type, frustum, clip planes from the scene bounds,
 * bias defaults. desc may be NULL (all defaults). Fails with
 * ELM_ERR_INVALID_ARGUMENT (message to log) for impossible values
 * (resolution > 16384, near >= far, ...). */
elm_status elm_bake_params_resolve(const elm_scene *scene, const elm_light *light,
                                   const elm_bake_desc *desc, const elm_log *log,
                                   elm_bake_params *out_params);

/* The six cube faces follow OpenGL's cube-map convention, in the light's
 * frame (columns of the light's world matrix: right, up, back):
 * 0 +X, 1 -X, 2 +Y, 3 -Y, 4 +Z, 5 -Z. Writes the world-to-face view matrix. */
void elm_cube_face_view(const elm_bake_params *params, int face, double out_view[16]);

/* ------------------------------------------------------------ the bake */

typedef struct elm_map {
    elm_map_layout layout;
    uint32_t width, height;     /* SINGLE: res x res; CUBE: res x 6*res,
                                   faces stacked top to bottom, 0..5 */
    float *pixels;              /* width*height*4. SINGLE: top row first.
                                   CUBE: each face in GL cube-map memory
                                   order, row 0 = t of 0 (for the four side
                                   faces: the light frame's +Y at the top).
                                   RGB light
                                   channel (cd/m^2 or W/m^2/sr for lux),
                                   A = encoded depth f */
    double near_plane, far_plane;  /* the encoding's near and far */
    double bias_constant, bias_slope, bias_absolute;
    double view[16], proj[16];  /* world-to-light (cubes: the light's frame)
                                   and the projection with the encoding's
                                   near/far (cubes: of one 90-degree face) */
    float empty_value;          /* A of texels that see no geometry */
    /* The incident-light layer, or NULL (maps from PNG files, maps baked
     * with no_incident, maps of older writers): width*height*3 floats, the
     * texels in the order of pixels: the light leaving the light towards
     * the texel's direction, per unit albedo, N.L and distance falloff:
     *   incident = colour * intensity * spot * cookie / pi   (directional: lux / pi;
 *   cookie: the light's projected texture, 1 without one)
     * at every texel that sees geometry (0 elsewhere). For a Lambert
     * surface at distance d from the light
     *   RGB = albedo * (max(0, N.L) * F(d) * incident + ambient),
     *   F(d) = elm_range_attenuation(d, light_range) (directional: 1),
     * exactly, so a reader with its own albedo, shading normal and position
     * (the camera's) rebuilds RGB at its own resolution: see the final
     * pass. It depends on the direction alone: not on the material (it is
     * continuous across material and texture edges), not on the depth (a
     * texel that saw a surface behind the receiver has the receiver's
     * value). */
    float *incident;
    /* View-dependent maps (camera.model != ELM_MODEL_LAMBERT): the light
     * channel split as RGB = diffuse + specular, width*height*3 floats
     * each in the order of pixels, else NULL. diffuse: ambient * albedo *
     * occlusion + the BRDF's diffuse lobe; specular: its specular lobe for
     * camera.position. The incident layer is the same as in a Lambert
     * map (view- and material-independent): the final pass evaluates
     * the whole glTF BRDF from it with the camera's own material
     * (ELM_MODEL_GLTF), or adds the specular layer (ELM_MODEL_PAPER). */
    float *diffuse, *specular;
    /* Maps baked with an environment: the reflection of the environment at
     * the texel's surface for the camera (width*height*3 floats, in the
     * order of pixels), else NULL; RGB = diffuse + specular + reflection.
     *   reflection = F(N.V) * occlusion * env(R, lod(roughness)),
     *   F(c) = F0 + (1 - F0)(1 - c)^5, F0 = mix(0.04, baseColor, metallic),
     *   R = 2 (N.V) N - V, V towards the camera, N the shading normal;
     * 0 where N.V <= 0. environment_name/digest: elm:environment and
     * elm:environmentDigest. */
    float *reflection;
    char environment_name[256];
    uint64_t environment_digest;
    elm_view_camera camera;     /* the bake's camera (zero: Lambert) */
    float ambient[3];           /* the bake's ambient factor (elm_bake_desc) */
    double light_range;         /* F's range (point, spot); 0 = infinite */
    uint64_t covered_texels;    /* texels that see geometry */
    uint64_t triangles_drawn, triangles_culled;
} elm_map;

void elm_map_destroy(elm_map *map);

/* Stage timings of one bake, seconds. setup: the map's and the
 * framebuffer's allocation (render includes the shaders' compilation). */
typedef struct elm_bake_stats {
    double upload, render, readback, encode;
    double setup;
    /* camera-aware bakes with elm_context_share_views: 1 when the
     * view-independent part (light-space G-buffer, shadow channel,
     * incident layer) was that of the previous bake of the same light,
     * rendered for the camera shared_from; only the view pass ran */
    int shared;
    char shared_from[ELM_CAMERA_NAME_MAX];
} elm_bake_stats;

/* The OpenGL back end of a context. ELM_GL_AUTO: $ELM_GL when set (osmesa,
 * egl or auto), else OSMesa, and EGL where OSMesa cannot create a context.
 * Both render with the same Mesa driver here (llvmpipe) and give the same
 * maps and images; EGL (a surfaceless or device display, no window system)
 * is the one that reaches a GPU's driver and outlives OSMesa (gone from
 * Mesa 25.1). */
typedef enum elm_gl_api { ELM_GL_AUTO = 0, ELM_GL_OSMESA = 1, ELM_GL_EGL = 2 } elm_gl_api;
/* "auto", "osmesa", "egl". */
const char *elm_gl_api_name(elm_gl_api api);
/* Parses one of those names; ELM_ERR_INVALID_ARGUMENT otherwise. */
elm_status elm_gl_api_parse(const char *name, elm_gl_api *out);

typedef struct elm_context_desc {
    elm_log log;
    int threads;            /* llvmpipe threads; 0 = elm_default_threads() */
    elm_progress progress;  /* elm_bake_run: per tile of each face */
    elm_gl_api gl;          /* back end; 0 = auto */
} elm_context_desc;

typedef struct elm_context elm_context;

/* Creates a GL 4.5 core context (desc->gl's back end) and makes it
 * current. One per thread. */
elm_status elm_context_create(const elm_context_desc *desc, elm_context **out_ctx);
void elm_context_destroy(elm_context *ctx);

/* Uploads the scene's geometry and textures, replacing what was uploaded
 * before; NULL releases them. elm_bake_run uploads a scene it has not seen
 * (by pointer), so call this explicitly whenever a scene was freed and
 * another may have been allocated at the same address. */
elm_status elm_context_upload(elm_context *ctx, const elm_scene *scene);
/* Camera-aware bakes of one light for several cameras, one after the
 * other: on (nonzero), the context keeps the view-independent part of the
 * last camera-aware bake (its light-space G-buffer, shadow channel and
 * incident layer; 76 bytes a texel, maps of at most 2^30 / 76 texels) and
 * the next bake of the same scene, light and parameters for another
 * camera runs only the view pass (elm_bake_stats.shared). The maps are
 * byte-identical either way. Off (the default) releases it. */
void elm_context_share_views(elm_context *ctx, int on);

/* Bakes one light. The map is allocated here; free it with elm_map_destroy.
 * stats may be NULL. Interruption: if *cancel becomes nonzero (checked
 * between draws) returns ELM_ERR_INTERRUPTED. */
elm_status elm_bake_run(elm_context *ctx, const elm_scene *scene, const elm_light *light,
                        const elm_bake_params *params, volatile int *cancel,
                        elm_bake_stats *stats, elm_map **out_map);

/* --------------------------------------------------------- light formulas */
/* The glTF reference formulas, exposed for tests and for elm-apply. */

/* Range window: max(min(1 - (d/range)^4, 1), 0) / d^2; range 0 = infinite
 * (1 / d^2). */
double elm_range_attenuation(double distance, double range);
/* Spot falloff for cos_angle = dot(spotDir, -L). */
double elm_spot_falloff(double cos_angle, double inner_cone, double outer_cone);
/* The shadow channel encoding: (far - bias - z) / (far - near). */
double elm_depth_encode(double z, double near_plane, double far_plane, double bias);

/* --------------------------------------------------------- the material */
/* A point's glTF metallic-roughness material, as elm_brdf_gltf takes it. */
typedef struct elm_brdf_material {
    double base_color[3];       /* c: linear RGB */
    double metallic, roughness; /* clamped to 0..1 by the BRDF */
} elm_brdf_material;

/* The glTF 2.0 metallic-roughness BRDF (the specification's Appendix B),
 * f = mix(dielectric, metal, metallic) with
 *   alpha = roughness^2 (roughness clamped to 0..1, alpha to at least
 *           ELM_BRDF_MIN_ALPHA so that a mirror's highlight stays finite),
 *   H = normalize(L + V), w = (1 - |V.H|)^5,
 *   D   = alpha^2 / (pi ((N.H)^2 (alpha^2 - 1) + 1)^2)           (GGX),
 *   Vis = 0.5 / (N.L sqrt((N.V)^2 (1 - alpha^2) + alpha^2)
 *              + N.V sqrt((N.L)^2 (1 - alpha^2) + alpha^2))
 *         (the height-correlated Smith form, not Appendix B's separable
 *         G1 G1 / (4 N.L N.V), which is a few % away at grazing angles),
 *   dielectric = (1 - F) c / pi + F Vis D, F = 0.04 + 0.96 w (ior 1.5),
 *   metal      = Vis D (c + (1 - c) w),
 * c = mat->base_color (linear RGB). elm_brdf_gltf writes f split into
 *   out_diffuse  = (1 - metallic) (1 - F) c / pi,
 *   out_specular = (1 - metallic) F Vis D + metallic Vis D (c + (1 - c) w)
 * (1/sr, RGB; their sum is f). n, v (towards the eye), l (towards the
 * light) are unit vectors. The radiance of a point lit by one light is
 * (out_diffuse + out_specular) * color * intensity * spot * window * N.L.
 * N.V is clamped to 0..1. Returns 0, with both parts 0, when N.L <= 0
 * (or v = -l), else 1. */
#define ELM_BRDF_MIN_ALPHA 1e-3
int elm_brdf_gltf(const double n[3], const double v[3], const double l[3], const elm_brdf_material *mat,
                  double out_diffuse[3], double out_specular[3]);
/* The two factors of the specular lobe, as elm_brdf_gltf uses them (no
 * clamping here): GGX D(N.H) and the height-correlated Smith Vis. */
double elm_brdf_ggx_d(double n_dot_h, double alpha);
double elm_brdf_smith_vis(double n_dot_l, double n_dot_v, double alpha);

/* Tangents for prim's normal texture, by MikkTSpace's rules (core/tangent.c
 * has them): per-triangle dP/du from the UV derivatives of
 * texcoords[texcoord], accumulated per vertex over the corners of every
 * vertex sharing position, normal and uv (weighted by the corner angle,
 * separately per orientation), made orthogonal to the normal and unit;
 * w = +1 when cross(N, T) points along -dP/dv, else -1: glTF's bitangent
 * cross(normal, tangent.xyz) * w points up the image (v runs down it), as
 * the normal texture's green axis and exporters' MikkTSpace tangents do
 * (tests/unit/test_tangent.c compares with the files'). Vertices without UV information
 * (degenerate UVs, no texcoords[texcoord]) get a stable tangent orthogonal
 * to N with w = +1; *out_fallback (may be NULL) counts them. Replaces
 * prim->tangents (malloc'ed, owned by the primitive). ELM_ERR_INVALID_ARGUMENT
 * for a primitive without positions/normals or with an index out of range,
 * ELM_ERR_OUT_OF_MEMORY (prim unchanged). */
elm_status elm_tangents_generate(elm_primitive *prim, uint32_t texcoord, uint32_t *out_fallback);

/* ------------------------------------------------------- the final pass */
/* The paper's final pass: the scene rendered from a camera, every ELM
 * projected onto what the camera sees. For each pixel and each map:
 *   p_light = map->view * p_world;
 *   single map: clip = map->proj * p_light; the map covers the pixel iff
 *     clip.w > 0 and |x|, |y| <= 1 (NDC); z = -p_light.z; texel row 0 is
 *     NDC y = +1;
 *   cube map: face by GL's cube-map selection on p_light (largest |coord|,
 *     ties to x, then y), z = that largest |coord|; always covered;
 *   f_r = (far - z) / (far - near), unbiased and unclamped; the pixel is lit
 *     by a texel iff f_r >= A (texels holding map->empty_value always
 *     pass); with PCF each tap compares the depth where the receiver's
 *     plane meets that tap's texel ray (never deeper than the receiver);
 *   a receiver whose shading normal, turned to the side the camera sees,
 *     faces away from the light (N.L <= 0) is shadowed whatever A says;
 *   lit pixels receive the light channel of the passing texels that saw
 *     the receiver's own surface (stored depth within a small tolerance
 *     behind it: bias, texel footprint, integer-map step; so no colour
 *     bleeds across depth discontinuities): the nearest texel's RGB
 *     (ELM_SHADOW_NEAREST) or, with PCF, their bilinear-weighted RGB
 *     times the weighted fraction of passing taps. A lit receiver that no
 *     texel saw gets no light channel;
 *   maps with an incident layer (elm_map.incident; unless no_incident):
 *     lit pixels receive instead albedo * (max(0, Ns.L) * F(d) * incident
 *     + ambient * s), with albedo, Ns and d from the camera's G-buffer
 *     (Ns as glTF prescribes: reversed on a double-sided triangle's back
 *     face by its winding, else as interpolated; where it points away
 *     from the side the camera sees, Ns.L counts as 0),
 *     incident weighted like RGB but over every passing texel that saw
 *     geometry (whatever its depth: the layer depends on the direction
 *     only), s the lit fraction when some texel contributed, else 0;
 *     maps of ELM_MODEL_GLTF: instead pi * (f_d + f_s) * max(0, Nm.L) *
 *     F(d) * incident + ambient * albedo * occlusion * s, f_d, f_s of
 *     elm_brdf_gltf for the camera's eye, the G-buffer's material
 *     (metallic, roughness, occlusion, the normal-mapped Nm) and the
 *     light's direction (both paths; the GPU's in float);
 *     ELM_MODEL_PAPER: + the specular layer, weighted like RGB.
 * Every map adds its contribution; on top of the base term and the
 * emissive term (emissive factor * sRGB-decoded emissiveTexture).
 * Background pixels (no geometry) are 0 in all four channels. */

typedef enum elm_apply_base {
    ELM_BASE_NONE = 0,      /* default: all light from the ELMs (paper, Figure 1) */
    ELM_BASE_AMBIENT = 1,   /* + ambient * albedo */
    ELM_BASE_UNLIT = 2      /* + albedo: the unlit textures (paper, Figure 2 centre) */
} elm_apply_base;

typedef enum elm_shadow_filter {
    ELM_SHADOW_DEFAULT = 0, /* = ELM_SHADOW_PCF with radius 0 (bilinear 2x2) */
    ELM_SHADOW_NEAREST = 1, /* the paper's single comparison, nearest texel */
    ELM_SHADOW_PCF = 2      /* percentage-closer filtering of radius pcf_radius */
} elm_shadow_filter;

/* Where the per-pixel lookups run. Both follow the rules above; the GPU
 * path (the paper's way: a fragment shader with the maps as float
 * textures) computes in float, the exact path on the CPU in double. They
 * differ only where float rounding decides a tie (a receiver's depth
 * within rounding of the stored one, a lookup on a texel or frustum
 * boundary, a PCF fraction at k + 1/2 of 1/255) and by float sums
 * (results/gpu-shade.md has the measured counts). */
typedef enum elm_shade_mode {
    ELM_SHADE_DEFAULT = 0,  /* GPU where it can and is faster, else exact:
                               on a CPU rasteriser (llvmpipe, softpipe:
                               the shader measured slower than the C code
                               there), with desc.edges
                               (the ambiguous pixels need the exact path),
                               maps larger than GL's largest texture (a cube
                               is one W x 6W texture), a projection with no
                               affine texel ray, or no texture memory left */
    ELM_SHADE_GPU = 1,      /* GPU, or ELM_ERR_UNSUPPORTED where it cannot */
    ELM_SHADE_EXACT = 2     /* CPU, double precision: the reference */
} elm_shade_mode;

#define ELM_PCF_MAX_RADIUS 16
#define ELM_APPLY_MAX_SIZE 16384

/* Mask bytes (elm_apply_run's out_masks): */
#define ELM_MASK_SHADOWED 0     /* every tap failed the shadow test */
#define ELM_MASK_LIT 255        /* every tap passed */
#define ELM_MASK_UNCOVERED 128  /* outside the map's frustum, or no geometry */
/* PCF: partly lit pixels hold round(255 * lit fraction), with 128 written
 * as 127 or 129 (whichever side the fraction is on). */

/* Exact shadow edges (elm-apply --edges exact). libelm holds no ray
 * tracer: the caller brings one (cli/edges.c: elm-ref's Embree code in
 * elm-edges.so). With elm_apply_desc.edges set, the final pass collects,
 * per map, the covered pixels whose shadow test is ambiguous (see
 * "Ambiguity" in core/apply.c and man/elm-apply.1), calls resolve once per
 * map with their indices (row * width + column, top row first, ascending)
 * and replaces their mask byte and light contribution by the answers:
 * ELM_MASK_LIT (the light channel of the texels that saw the receiver, at
 * full weight), ELM_MASK_SHADOWED (no light), or ELM_MASK_UNCOVERED (no
 * answer: the map's result stays). *out_rays: rays the resolver cast. A
 * status other than ELM_OK aborts the render with that status. */
struct elm_apply_desc;
typedef struct elm_edge_resolver {
    elm_status (*resolve)(void *user, const struct elm_apply_desc *desc, uint32_t map, const uint32_t *pixels,
                          size_t count, uint8_t *out_masks, uint64_t *out_rays);
    void *user;
} elm_edge_resolver;

typedef struct elm_apply_desc {
    const elm_map *const *maps; /* map_count maps lighting the image (may be 0) */
    uint32_t map_count;
    uint32_t width, height;     /* image size, 1..ELM_APPLY_MAX_SIZE */
    double view[16];            /* world-to-camera (the camera looks down -Z) */
    double proj[16];            /* OpenGL projection (clip z in [-w, w]);
                                   an infinite far plane is fine */
    elm_apply_base base;
    float ambient[3];           /* ELM_BASE_AMBIENT: factor times albedo */
    elm_shadow_filter filter;
    uint32_t pcf_radius;        /* ELM_SHADOW_PCF: r, 0..ELM_PCF_MAX_RADIUS:
                                   (2r+2)^2 taps, bilinear weights summing
                                   to (2r+1)^2 (r = 0: classic 2x2) */
    int threads;                /* CPU threads of the map lookups; 0 = elm_default_threads() */
    int no_incident;            /* nonzero: ignore the maps' incident layers
                                   (RGB only, as the paper) */
    elm_log log;
    const elm_edge_resolver *edges;     /* NULL: masks from the maps alone */
    elm_progress progress;      /* per image tile rendered and shaded */
    elm_shade_mode shade;       /* 0 = GPU where it can and is faster, else exact */
} elm_apply_desc;

/* 0 when a light at light_pos (world) with a range (> 0) cannot light
 * anything a camera (view, proj, as elm_apply_desc's) sees, because the
 * sphere of its range lies wholly outside the camera's frustum; else 1.
 * Directional lights, lights without a range and maps with an ambient term
 * (added wherever the map sees) always give 1. elm_final_pass_render
 * leaves such maps out; elm-apply does not even read them. */
int elm_light_reaches_view(const double light_pos[3], double range, int directional, const double ambient[3],
                           const double view[16], const double proj[16]);

typedef struct elm_apply_stats {
    double upload, render, readback, shade;     /* seconds; upload: what the
                                   pass derives from the maps when it has not
                                   kept it from the last render (the depth-step
                                   scan; GPU shading: their textures;
                                   elm_apply_run: and the scene) */
    double setup;                               /* the G-buffer's allocation (a
                                   render at a size the pass has not had) */
    uint64_t triangles_drawn, triangles_culled;
    uint64_t covered_pixels;                    /* pixels showing geometry */
    uint64_t edge_pixels, edge_rays, edge_changed;  /* desc.edges: ambiguous
                                   (pixel, map) pairs resolved, rays cast,
                                   masks the answer changed (lit <-> not) */
    double edges;                               /* seconds in the resolver */
    uint32_t maps_skipped;                      /* maps left out: their light reaches
                                                   nothing the camera sees (no masks
                                                   or edges asked for) */
    elm_shade_mode shade_path;                  /* the path that shaded:
                                                   ELM_SHADE_GPU or _EXACT */
} elm_apply_stats;

/* View and projection of a scene camera for an image of width x height:
 * view = inverse(camera->world), an OpenGL projection ([-1, 1] clip z;
 * zfar 0 = an infinite far plane). If the camera has an aspect ratio (perspective
 * aspectRatio, orthographic xmag/ymag) that differs from width/height, the
 * vertical extent (yfov, ymag) is kept and the horizontal one follows the
 * image; *out_adjusted (may be NULL) is then 1, else 0.
 * ELM_ERR_INVALID_ARGUMENT if the camera's world matrix is singular or a
 * size is 0. */
elm_status elm_camera_matrices(const elm_camera *camera, uint32_t width, uint32_t height,
                               double out_view[16], double out_proj[16], int *out_adjusted);

/* The GL state of the final pass for one scene: its own copy of the
 * geometry and the base-colour and emissive textures, uploaded into the
 * OpenGL context that elm_context_create made current on this thread.
 * Create once, render any number of cameras. */
typedef struct elm_final_pass elm_final_pass;

elm_status elm_final_pass_create(elm_context *ctx, const elm_scene *scene, const elm_log *log,
                                 elm_final_pass **out_pass);
void elm_final_pass_destroy(elm_final_pass *pass);

/* Renders one camera image lit by desc->maps[0..map_count-1]. The pass keeps
 * what it derives from the maps (their float textures, the depth step of
 * integer maps) for the next render with the same maps, recognised by the
 * elm_map's address, its pixel buffers' addresses, size, matrices and a
 * sample of its texels: a map edited in place between two renders of one
 * pass must get new pixel buffers (or a new pass).
 * out_pixels: width*height*4 floats (caller's), RGBA, top row first,
 *   linear radiance (cd/m^2); A = 1 where there is geometry, else 0.
 * out_masks: NULL, or map_count pointers (each may be NULL) to
 *   width*height bytes, top row first: the shadow test's result per map
 *   (ELM_MASK_*).
 * Maps must be valid (as elm_map_read returns them: layout matching the
 * size, far > near, finite matrices); ELM_ERR_INVALID_ARGUMENT otherwise,
 * with a message naming maps[i]. cancel as for elm_bake_run. */
elm_status elm_final_pass_render(elm_final_pass *pass, const elm_apply_desc *desc, volatile int *cancel,
                                 elm_apply_stats *stats, float *out_pixels, uint8_t *const *out_masks);

/* elm_final_pass_create + _render + _destroy. */
elm_status elm_apply_run(elm_context *ctx, const elm_scene *scene, const elm_apply_desc *desc,
                         volatile int *cancel, elm_apply_stats *stats, float *out_pixels,
                         uint8_t *const *out_masks);

/* ------------------------------------------------ the paper's own pipeline */
/* The pipeline as Brabec & Seidel describe it, for comparison with elm's
 * (elm-bake/elm-apply --pipeline paper; core/paper.c has the details): a
 * compatibility-profile OSMesa context, per-vertex fixed-function lighting
 * (ambient + diffuse), GL_MODULATE texturing, an 8-bit RGBA framebuffer,
 * the shadow channel by a 1D ramp texture through eye-linear texgen, maps
 * of at most ELM_PAPER_MAX_RESOLUTION^2, and the final pass by projective
 * texturing, the ramp for the camera-side z, an alpha test and additive
 * blending. The maps it makes and reads are ordinary elm_maps. */
#define ELM_PAPER_MAX_RESOLUTION 1024
/* Default biasz of elm-bake --pipeline paper, in 8-bit depth steps
 * (far - near) / 255 (measured: results/paper.md). */
#define ELM_PAPER_DEFAULT_BIAS 1.5

typedef struct elm_paper elm_paper;

typedef struct elm_paper_bake_options {
    double gl_scale;        /* GL colour = radiance * gl_scale; 0 = automatic
                               (1 / the largest per-vertex radiance) */
    int specular;           /* the paper's specular trick: a second light at */
    double eye[3];          /* the camera position eye (world) */
    double shininess;       /* GL_SHININESS; 0 = 32 */
} elm_paper_bake_options;

typedef struct elm_paper_bake_info {
    double gl_scale;        /* the scale used */
    double bias;            /* biasz, metres: bias_constant 8-bit steps of
                               (far - near) / 255 + bias_absolute */
    double near_plane, far_plane;   /* the ramp's (= the projection's) */
    double spot_exponent, spot_cutoff_deg;
    uint32_t passes;        /* generation passes (faces, masked draws) */
    uint64_t saturated_texels;      /* texels at 255 in R, G or B */
    double upload, render;  /* seconds */
} elm_paper_bake_info;

typedef struct elm_paper_apply_info {
    uint32_t passes;        /* 1 (depth + base) + one per map (cube: 6) */
    uint32_t mask_passes;   /* 2 per map face, only for the masks */
    double frame_scale;     /* framebuffer value = radiance * frame_scale */
    uint64_t triangles_drawn, covered_pixels;
    double upload, render;
} elm_paper_apply_info;

elm_status elm_paper_create(const elm_context_desc *desc, elm_paper **out);
void elm_paper_destroy(elm_paper *p);
/* Bakes one light with params as elm_bake_params_resolve gave them
 * (resolution <= 1024, else ELM_ERR_INVALID_ARGUMENT). bias_slope is not
 * used: the ramp has no slope term. A light with a cookie is refused
 * (ELM_ERR_UNSUPPORTED): fixed-function GL has no per-pixel light colour. opt and info may be NULL. */
elm_status elm_paper_bake(elm_paper *p, const elm_scene *scene, const elm_light *light,
                          const elm_bake_params *params, const elm_paper_bake_options *opt,
                          elm_paper_bake_info *info, elm_map **out_map);
/* The final pass for maps of at most 1024^2 (any pipeline's). Uses
 * desc's maps, size, view, proj, base and ambient; filter is always the
 * paper's single nearest comparison. Outputs as elm_final_pass_render. */
elm_status elm_paper_apply(elm_paper *p, const elm_scene *scene, const elm_apply_desc *desc,
                           elm_paper_apply_info *info, float *out_pixels, uint8_t *const *out_masks);
/* GL_SPOT_EXPONENT for a glTF cone: least squares of cos^e against
 * elm_spot_falloff over [0, outer], e in 0..128 by 0.1. */
double elm_paper_spot_exponent(double inner_cone, double outer_cone);

/* ---------------------------------------------------------------- math */
/* Small column-major double 4x4 helpers, exposed for the formats and tests. */
void elm_mat4_identity(double out[16]);
void elm_mat4_mul(const double a[16], const double b[16], double out[16]);
/* Returns 0 when singular (out untouched). */
int elm_mat4_invert(const double m[16], double out[16]);
void elm_mat4_transform_point(const double m[16], const double p[3], double out[3]);
/* Builds the world matrix of translation, rotation quaternion (x,y,z,w), scale. */
void elm_mat4_from_trs(const double t[3], const double q[4], const double s[3], double out[16]);
/* Right-handed look-at: eye looking along dir (unit), with up hint. */
void elm_mat4_look_dir(const double eye[3], const double dir[3], const double up[3], double out[16]);
void elm_mat4_perspective(double fovy, double aspect, double znear, double zfar, double out[16]);
void elm_mat4_ortho(double l, double r, double b, double t, double n, double f, double out[16]);

#ifdef __cplusplus
}
#endif
#endif
