/*
 * formats.h - file formats of elm: glTF scenes, light definition files, ELM
 * output (EXR, PNG), texture decoding and atomic output files.
 *
 * This layer turns files into core's in-memory types (elm.h) and back. It
 * never prints and never exits: errors are returned as elm_status with a
 * message written into a caller-provided buffer (err), always of
 * the form "FILE: ELEMENT: problem" where that makes sense, e.g.
 *   "scene.gltf: accessors[3]: byteOffset + count*stride exceeds bufferViews[1]"
 * The CLI prefixes the program name.
 */
#ifndef ELM_FORMATS_H
#define ELM_FORMATS_H

#include "../core/elm.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ------------------------------------------------------------ limits */
/* Resource limits for untrusted input. Zero fields mean the default. */
typedef struct elm_limits {
    uint64_t max_file_bytes;       /* default 1 GiB: any one file read */
    uint32_t max_json_depth;       /* default 64 */
    uint64_t max_vertices;         /* default 64 Mi, whole scene */
    uint64_t max_indices;          /* default 256 Mi, whole scene */
    uint32_t max_texture_dim;      /* default 16384 */
    uint64_t max_texture_bytes;    /* default 2 GiB, whole scene: what the
                                      textures cost (elm_texture_cost) */
    /* default 4 GiB: the glTF loader's account of a scene's host memory,
     * checked before each allocation it covers: the main file, every
     * buffer (byteLength), the geometry elm builds (per vertex 24 bytes,
     * + 8 per TEXCOORD_n, + 16 for COLOR_0; 4 per index), at most 440
     * bytes per mesh instance and the textures at what they cost
     * (elm_texture_cost: RGBA and the GL copy with mipmaps), checked with
     * what decoding each takes (elm_texture_decode_cost) before it is
     * decoded. The GL copies of the geometry are not in it; elm-bake holds each map
     * to it separately and elm_map_read bounds the maps it reads by it
     * (elm-bake(1), LIMITS). */
    uint64_t max_memory_bytes;
    uint64_t max_instances;        /* default 1 Mi: placed meshes, whole scene
                                      (EXT_mesh_gpu_instancing included) */
} elm_limits;

/* Fills zero fields of *limits with the defaults. */
void elm_limits_resolve(elm_limits *limits);

/* What a run takes beside a constant process base, for a --limit
 * memory-bytes that holds peak RSS (elm-bake(1), elm-apply(1) LIMITS):
 * elm's own copies and what OSMesa's llvmpipe allocates for them, per unit
 * measured over generated scenes of growing size (tests/faults/memscene.py,
 * tests/cli/memory.sh) and rounded up:
 *   scene   per byte of vertex and index data elm holds: 2 (bake) or 3
 *           (apply): elm's arrays, llvmpipe's buffer copies and the file's
 *           buffers while loading; per triangle drawn (over all
 *           instances) ELM_MEM_TRIANGLE: llvmpipe's set-up and binned
 *           triangles (measured up to 293 a triangle at 125k triangles,
 *           190 at 2M, every triangle covering pixels); per texel of a
 *           loaded image ELM_MEM_TEXEL (measured 7.9, 11.3 with mipmaps);
 *           per instance ELM_MEM_INSTANCE
 *   bake    a map of res^2 per face: 32 * faces * res^2 + 40 * tile^2
 *           (tile = min(res, 2048), the render tile): elm's RGBA32F map
 *           and incident layer, the two RGBA32F render targets and the
 *           depth buffer (measured 64 a texel for a single map, 206 per
 *           res^2 for a cube); without the incident layer 12 bytes a texel
 *           less. Camera-aware (ELM_MEM_VIEW): 24 more a texel (diffuse
 *           and specular) and 112 more per tile texel (the light-space
 *           G-buffer's four and the view pass's three RGBA32F targets);
 *           with the view-independent part kept for the next camera
 *           (ELM_MEM_SHARED) 76 more a texel. With an environment
 *           (ELM_MEM_REFLECTION) 12 more a texel and 16 a tile texel, and
 *           its cube ELM_MEM_ENV_TEXEL per cube texel (elm's RGB32F levels
 *           and OpenGL's copy). Maps are baked one at a time.
 *   apply   32 per map texel, all maps held together (measured 28); 64 per
 *           pixel of the largest image (measured 27 to 100), and 1 per
 *           pixel for each mask written
 * The process base (the programs, Mesa, LLVM and its shader compiles,
 * measured 57 to 90 MB for elm-bake, 83 to 175 MB for elm-apply) is not
 * counted: ELM_MEM_BASE_MIB bounds it. All results saturate. */
#define ELM_MEM_GEOMETRY_BAKE 2
#define ELM_MEM_GEOMETRY_APPLY 3
#define ELM_MEM_TRIANGLE 320
#define ELM_MEM_TEXEL 13
#define ELM_MEM_INSTANCE 256
#define ELM_MEM_MAP_FACE 32
#define ELM_MEM_MAP_TARGETS 40
#define ELM_MEM_VIEW_FACE 24
#define ELM_MEM_VIEW_TARGETS 112
#define ELM_MEM_SHARED_FACE 76
#define ELM_MEM_ENV_TEXEL 32
#define ELM_MEM_APPLY_TEXEL 32
#define ELM_MEM_APPLY_PIXEL 64
#define ELM_MEM_BASE_MIB 256
/* Bytes of vertex and index data the scene's primitives hold. */
uint64_t elm_scene_geometry_bytes(const elm_scene *scene);
/* The scene with its OpenGL copies; for_apply selects elm-apply's factor. */
uint64_t elm_memory_scene(const elm_scene *scene, int for_apply);
/* One map being baked (maps are baked one after another); layers: the
 * ELM_MEM_* bits of what it holds beside RGBA. */
#define ELM_MEM_INCIDENT 1u     /* the incident layer */
#define ELM_MEM_VIEW 2u         /* camera-aware: diffuse, specular, G-buffer */
#define ELM_MEM_SHARED 4u       /* camera-aware, the view cache kept */
#define ELM_MEM_REFLECTION 8u   /* camera-aware with an environment */
uint64_t elm_memory_bake_map(uint32_t res, unsigned faces, unsigned layers);
/* An environment's cube of size^2 a face, with its levels and OpenGL's copy. */
uint64_t elm_memory_environment(uint32_t size);
/* One map as elm-apply reads and samples it (map->width * map->height texels). */
uint64_t elm_memory_apply_map(uint32_t width, uint32_t height);
/* One image of elm-apply with its render targets and masks. */
uint64_t elm_memory_apply_image(uint32_t width, uint32_t height, unsigned masks);

/* Scans JSON text and returns the maximum nesting depth of arrays/objects
 * (strings and escapes honoured), stopping early once max_depth is
 * exceeded (then returns max_depth + 1). Never recurses. */
uint32_t elm_json_depth(const char *text, size_t len, uint32_t max_depth);

/* Line (1-based) and column (1-based) of byte offset `offset` in text. */
void elm_text_position(const char *text, size_t len, size_t offset, int *out_line, int *out_col);

/* ------------------------------------------------------------ glTF */
typedef struct elm_gltf_desc {
    const char *path;          /* .gltf or .glb */
    int scene_index;           /* the glTF scene to load, when set_scene_index */
    elm_limits limits;
    elm_log log;               /* notes: skipped POINTS/LINES, ignored extensions */
    double *out_decode_seconds; /* optional: receives the time spent decoding
                                   textures (part of the load) */
    /* Optional: the main file's bytes (e.g. read from stdin); path then
     * only names it in messages and no main file is opened. */
    const void *data;
    size_t data_size;
    /* Optional: the folder external URIs resolve in (and are confined to).
     * Default: the main file's folder; with data and no asset_root,
     * external URIs are refused. */
    const char *asset_root;
    /* Optional: called with the real path of every file read (main file,
     * buffers, images), e.g. for a depfile. */
    void (*file_fn)(void *user, const char *path);
    void *file_user;
    /* Optional: textures not to decode, ELM_GLTF_SKIP_* bits (0: decode
     * all). A skipped slot of a material has no texture (-1); the image
     * files are still read, so the digest and file_fn see the same files. */
    unsigned skip_textures;
    int set_scene_index;       /* 0: the default scene (`scene`, else 0) */
} elm_gltf_desc;
#define ELM_GLTF_SKIP_BASE_COLOR 1u
#define ELM_GLTF_SKIP_EMISSIVE 2u
#define ELM_GLTF_SKIP_METALLIC_ROUGHNESS 4u
/* A skipped normal texture also skips the primitives' tangents (TANGENT
 * is then neither read nor generated: elm_primitive.tangents stays NULL). */
#define ELM_GLTF_SKIP_NORMAL 8u
#define ELM_GLTF_SKIP_OCCLUSION 16u
/* The textures only the glTF BRDF samples (view-dependent shading). */
#define ELM_GLTF_SKIP_PBR (ELM_GLTF_SKIP_METALLIC_ROUGHNESS | ELM_GLTF_SKIP_NORMAL | ELM_GLTF_SKIP_OCCLUSION)

/* Loads and validates a glTF 2.0 file into a new elm_scene (triangles only,
 * in local space per mesh; instances with world matrices; lights from
 * KHR_lights_punctual; cameras). Every external URI is resolved inside the
 * asset's folder only. On failure *out_scene is NULL and err holds
 * "FILE: ELEMENT: problem". Codes: ELM_ERR_IO (missing/unreadable file),
 * ELM_ERR_PARSE (malformed JSON/GLB), ELM_ERR_INVALID_SCENE (validation),
 * ELM_ERR_UNSUPPORTED (extensionsRequired elm cannot honour),
 * ELM_ERR_LIMIT (a resource limit). */
elm_status elm_gltf_load(const elm_gltf_desc *desc, elm_scene **out_scene,
                         elm_error *err);

/* The first n bytes of a glTF main file read from a stream (at_end: the
 * stream ended there): refuses, with a message, what cannot be glTF - a GLB
 * header of another version, a declared length under 20 or over
 * limits->max_file_bytes, anything but white space before JSON's '{' - so
 * that a reader can stop as soon as the input is known bad. *out_total:
 * the GLB's declared length (read that many bytes, no more), 0 for JSON. */
elm_status elm_gltf_stream_head(const void *head, size_t n, int at_end, const elm_limits *limits, uint64_t *out_total,
                                elm_error *err);

/* ------------------------------------------------------------ textures */
/* Decodes an encoded PNG or JPEG held in memory into RGBA8 (top row first).
 * Other formats are refused (by magic bytes). Dimensions are checked against
 * the limits BEFORE pixels are decoded. The image's pixels are malloc'ed. */
elm_status elm_image_decode(const void *data, size_t size, const elm_limits *limits,
                            elm_image *out_image, elm_error *err);

/* What elm_image_decode checks against the limits, from the PNG IHDR or the
 * JPEG frame header before decoding: elm_texture_cost (RGBA8 kept in the
 * scene + its OpenGL copy with mipmaps, 28/3 bytes per texel) against
 * max_texture_bytes, and elm_texture_decode_cost (at most what decoding
 * allocates: the decoder's copy at its channel count and bit depth, the
 * channels at 8 bits, RGBA8) against max_memory_bytes. */
uint64_t elm_texture_cost(uint32_t width, uint32_t height);
uint64_t elm_texture_decode_cost(uint32_t width, uint32_t height, unsigned channels, unsigned sample_bytes);

/* Decodes an image held in memory into linear RGBA floats (top row first,
 * *out_rgba malloc'ed, width*height*4): OpenEXR (one scanline part,
 * channels R, G, B as HALF or FLOAT, A when present, else 1; no non-finite
 * pixel) or PNG (any PNG elm_image_decode takes, after the same structure
 * checks; each sample / (2^bits - 1), no transfer function: a 16-bit PNG
 * holds linear values in 0..1, which a caller scales). Sizes are checked
 * before decoding: max_texture_dim per side and elm_texture_float_cost
 * against max_texture_bytes and max_memory_bytes. Messages have no file
 * name. Used for the environment of elm-bake --environment and for light
 * textures given as EXR. */
elm_status elm_image_decode_float(const void *data, size_t size, const elm_limits *limits, uint32_t *out_w,
                                  uint32_t *out_h, float **out_rgba, elm_error *err);
/* A float image's cost: RGBA float kept (16 bytes a texel) + its OpenGL
 * RGB32F copy with mipmaps (16 a texel, rounded up). */
uint64_t elm_texture_float_cost(uint32_t width, uint32_t height);

/* Loads the environment of elm-bake --environment: spec is one file (an
 * equirectangular EXR or PNG, any size, resampled to a cube of edge
 * the largest power of two <= width / 4, at most 2048, bilinearly at each
 * texel's centre direction, u = 0.5 + atan2(x, -z) / (2 pi),
 * v = 0.5 - asin(y) / pi as elm_cookie_type's EQUIRECT), or, when spec
 * contains "%s", six square cube faces of one size: the files with %s
 * replaced by px, nx, py, ny, pz, nz (+X, -X, +Y, -Y, +Z, -Z, GL's
 * convention, world axes, each image's top row at t = 0). Pixels are
 * linear radiance times scale (elm_image_decode_float). The result has
 * its mip chain (elm_environment_prefilter), its name (spec) and digest.
 * Errors: "FILE: problem". */
elm_status elm_environment_load(const char *spec, double scale, const elm_limits *limits, elm_environment **out,
                                elm_error *err);

/* ------------------------------------------------------------ light files */
typedef enum elm_out_format {
    ELM_FORMAT_DEFAULT = 0,    /* by extension, else EXR */
    ELM_FORMAT_EXR = 1,        /* RGB HALF, A FLOAT */
    ELM_FORMAT_EXR_FLOAT = 2,  /* RGB FLOAT, A FLOAT */
    ELM_FORMAT_PNG8 = 3,
    ELM_FORMAT_PNG16 = 4
} elm_out_format;

/* One entry of a light definition file, after parsing. */
typedef struct elm_light_def {
    elm_light light;           /* name always set; other fields valid per has_* */
    int overrides;             /* nonzero: the name matched a scene light */
    elm_bake_desc bake;        /* per-light bake parameters (zero = default) */
    elm_out_format format;     /* per-light output format */
} elm_light_def;

/* Parses a light definition file (JSON, documented in elm(5)) and
 * applies it to scene->lights: entries whose name matches a scene light
 * override the given fields, others are added (type then required).
 * out_defs (may be NULL) receives one malloc'ed array entry per scene light
 * after the merge, in scene->lights order, carrying the bake parameters and
 * format ("defaults.bake" for lights the file does not mention); free with
 * free(). out_defs[i].light.name points at the scene's own string.
 * Errors name the file, line and column: "lights.json:12:7: ...". */
elm_status elm_lights_file_apply(const char *path, const elm_limits *limits,
                                 elm_scene *scene, elm_light_def **out_defs,
                                 elm_error *err);

/* ------------------------------------------------------------ ELM output */
/* The EXR compressions elm writes, by the name oiiotool and exrheader use
 * in lower case: "none", "rle", "zips", "zip", "piz" (the lossless ones)
 * -> 1 + EXR_COMPRESSION_*, the value of elm_write_desc.compression; 0
 * for any other name. */
int elm_exr_compression_from_name(const char *name);

typedef struct elm_write_desc {
    elm_out_format format;     /* EXR, EXR_FLOAT, PNG8, PNG16 */
    int threads;               /* EXR chunk compression threads; 0 = elm_default_threads() */
    int compression;           /* EXR: 0 = default (measured choice), else
                                  1 + EXR_COMPRESSION_* (NONE, RLE, ZIPS,
                                  ZIP or PIZ: the lossless ones) */
    int zip_level;             /* EXR ZIP/ZIPS: zlib level 1..9; 0 = 4 */
    double rgb_scale;          /* PNG: value = transfer(min(rgb*scale,1));
                                  0 = 1 / max(RGB) of the map (1 if black) */
    const char *light_type;    /* "point", "spot", "directional" */
    const char *light_name;
    const char *digest;        /* input digest (hex) */
    const char *software;      /* e.g. "elm-bake 0.1.0" */
    elm_progress progress;     /* EXR: per chunk compressed; PNG: at the end */
    /* NULL: elm's pipeline (nothing written). Else elm:pipeline (e.g.
     * "paper") and elm:glScale = gl_scale (GL colour = radiance * scale). */
    const char *pipeline;
    double gl_scale;
    /* NULL: the light has no projected texture (nothing written). Else
     * elm:cookie = its file name(s) (elm_light.cookie_name, ", " between
     * the six of a cube) and
     * elm:cookieDigest = cookie_digest (16 hex digits of elm_light's). */
    const char *cookie;
    const char *cookie_digest;
} elm_write_desc;

/* Texels whose R, G or B the "exr" format (RGB half) saturates to 65504: finite
 * values of 65520 or more in magnitude; *out_max (optional): the largest. */
uint64_t elm_map_half_saturated(const elm_map *map, float *out_max);

/* Writes the map to an already open file descriptor (the CLI handles temp
 * files and renames). Returns ELM_ERR_IO with err set on any write failure.
 * The output is a pure function of (map, desc): no timestamps. */
elm_status elm_map_write_fd(int fd, const elm_map *map, const elm_write_desc *desc,
                            elm_error *err);

/* What elm_map_read tells besides the map: its metadata's light and
 * digest ("" when absent; at most 63 bytes, never cutting a UTF-8
 * sequence). */
typedef struct elm_map_info {
    char light_name[64];        /* elm:lightName */
    char light_type[64];        /* elm:lightType */
    char digest[64];            /* elm:inputDigest */
} elm_map_info;

/* Reads an ELM back (EXR or PNG, by magic bytes) with its metadata: the
 * inverse of elm_map_write_fd, bounded by limits (NULL: the defaults).
 * Used by tests and by elm-apply. out_info may be NULL. A map that is not
 * finite (see elm_map_is_finite) is refused with ELM_ERR_PARSE, naming the
 * layer and the texel. */
elm_status elm_map_read(const char *path, const elm_limits *limits, elm_map **out_map,
                        elm_map_info *out_info, elm_error *err);
/* elm_map_read without decoding a pixel: the same checks of the file and
 * its header (limits included, the memory limit for the map's size as if
 * it were read) and the same metadata in the map (layout, size, near/far,
 * bias, view/proj, camera, environment digest: all elm_digest_check uses)
 * and in *out_info, but the map's pixels and layers are NULL and its
 * values are not checked (elm_map_is_finite). An EXR only: a PNG map is
 * ELM_ERR_UNSUPPORTED (its text comes with its pixels: read it with
 * elm_map_read). elm-apply checks the maps it does not read with it. */
elm_status elm_map_read_header(const char *path, const elm_limits *limits, elm_map **out_map,
                               elm_map_info *out_info, elm_error *err);
/* What the ELM at path was baked from, from its header alone: the format
 * (EXR vs EXR_FLOAT by the R channel, PNG8/PNG16 by bit depth),
 * elm:inputDigest and elm:software ("" when absent), and which optional
 * layers the map has (*out_layers: ELM_LAYER_* bits; PNG maps have none).
 * ELM_ERR_IO: no such file; ELM_ERR_PARSE: not an EXR/PNG (or not a
 * regular file). */
#define ELM_LAYER_INCIDENT 1    /* incident.R/G/B: elm_map.incident */
#define ELM_LAYER_DIFFUSE 2     /* diffuse.R/G/B: elm_map.diffuse */
#define ELM_LAYER_SPECULAR 4    /* specular.R/G/B: elm_map.specular */
#define ELM_LAYER_REFLECTION 8  /* reflection.R/G/B: elm_map.reflection */
/* 1 when every value of every layer (RGB, incident, diffuse, specular,
 * reflection) is finite and every A finite or the map's empty_value (what
 * the final pass accepts), else 0; then *out_layer (optional) names the
 * first layer found not finite ("RGB", "A", "incident", "diffuse",
 * "specular", "reflection") and *out_x, *out_y (optional) its texel (x
 * right, y down from the map's first row). */
int elm_map_is_finite(const elm_map *map, const char **out_layer, uint32_t *out_x, uint32_t *out_y);
/* What an existing ELM's header says, no pixel decoded (elm-bake's
 * up-to-date check; elm-apply learns before loading the scene whether a
 * map needs the whole glTF material). */
typedef struct elm_map_peek_info {
    elm_out_format format;     /* EXR, EXR_FLOAT, PNG8, PNG16 (0: neither) */
    char digest[64];           /* elm:inputDigest ("" when absent) */
    char software[64];         /* elm:software ("" when absent) */
    int layers;                /* EXR: ELM_LAYER_* present */
    elm_shading_model model;   /* elm:model (absent or unknown: lambert) */
    /* EXR: what says whether the light can reach a camera (elm-apply):
     * have_reach is 1 when elm:view was read; then light_range (elm:range,
     * 0 when absent: no range), ambient (elm:ambientR/G/B, 0 when absent)
     * and directional (elm:lightType "directional") */
    int have_reach;
    double view[16];
    double light_range, ambient[3];
    int directional;
} elm_map_peek_info;
elm_status elm_map_peek(const char *path, elm_map_peek_info *info);
/* Threads elm_map_read decodes an EXR's chunks on (process-wide; 0, the
 * initial value: elm_default_threads()). The pixels do not depend on it. */
void elm_map_set_read_threads(int threads);

/* ------------------------------------------------------------ atomic output */
/* An output file that appears atomically. The data goes into an unnamed
 * file in the destination's directory (O_TMPFILE) where the file system
 * allows it, else into a named temp ".<name>.XXXXXX.tmp" there; commit
 * renames it over the target, abort removes it. Named temps are registered
 * in a process-wide table (it grows: no limit but memory and descriptors)
 * that elm_atomic_cleanup_all() (async-signal-safe) unlinks, for signal
 * handlers. An existing target that is a directory, a device, a FIFO or a
 * socket is refused (ELM_ERR_INVALID_ARGUMENT): it is never replaced. */
typedef struct elm_atomic elm_atomic;

elm_status elm_atomic_open(const char *final_path, elm_atomic **out, int *out_fd,
                           elm_error *err);
/* fsync, rename over final_path, fsync the directory. Frees a. */
elm_status elm_atomic_commit(elm_atomic *a, elm_error *err);
/* Commits count files together and frees them all (list[i] set to NULL):
 * every one is synced and named first; a failure there replaces no target.
 * Only a failure of a rename itself (the last step) leaves the targets
 * before it replaced. */
elm_status elm_atomic_commit_all(elm_atomic **list, size_t count, elm_error *err);
/* Closes and unlinks the temp. Frees a. NULL is fine. */
void elm_atomic_abort(elm_atomic *a);
/* Unlinks every registered temp; async-signal-safe. */
void elm_atomic_cleanup_all(void);
/* 0: never use O_TMPFILE (named temps only), for tests; default 1. */
void elm_atomic_use_tmpfile(int on);
/* 1 while a's data is in an unnamed (O_TMPFILE) file. */
int elm_atomic_is_anonymous(const elm_atomic *a);

/* ------------------------------------------------------------ camera images */
/* elm-apply's outputs (frame.c), through the writers of ELM maps (exr.c,
 * png.c). Neither needs OpenImageIO. */
typedef enum elm_frame_format {
    ELM_FRAME_DEFAULT = 0,     /* EXR */
    ELM_FRAME_EXR = 1,         /* R, G, B, A FLOAT, linear, ZIP; A = coverage */
    ELM_FRAME_PNG8 = 2,        /* RGB 8-bit sRGB, opaque */
    ELM_FRAME_PNG16 = 3        /* RGB 16-bit sRGB, opaque */
} elm_frame_format;

typedef struct elm_frame_desc {
    elm_frame_format format;
    uint32_t width, height;
    const float *pixels;       /* RGBA linear radiance, top row first */
    double exposure;           /* PNG only: values times 2^exposure before
                                  v = round(oetf(clamp(c, 0, 1)) * max) */
    const double *world_to_camera;  /* 16 (column major) or NULL: EXR
                                       worldToCamera, PNG text elm:worldToCamera */
    const double *world_to_ndc;     /* 16 or NULL: worldToNDC (proj * view) */
    const char *camera_name;   /* or NULL: elm:camera */
    const char *software;      /* or NULL: elm:software / Software */
    int threads;               /* EXR chunk compression threads; 0 = elm_default_threads() */
    int compression;           /* EXR: 0 = ZIP, else 1 + EXR_COMPRESSION_* (as elm_write_desc) */
    int zip_level;             /* EXR ZIP/ZIPS: zlib level 1..9; 0 = 4 */
} elm_frame_desc;

/* Writes a camera image to an open descriptor (any kind: an EXR goes to a
 * regular file in place, elsewhere through memory). No time stamps: the bytes are a function of
 * desc, whatever the thread count. */
elm_status elm_frame_write_fd(int fd, const elm_frame_desc *desc, elm_error *err);

/* An 8-bit grayscale image (elm-apply's and elm-ref's masks). */
typedef struct elm_gray_png_desc {
    const uint8_t *pixels;     /* width * height bytes, top row first */
    uint32_t width, height;
    const char *const *keys;   /* text_count tEXt key/value pairs, the text */
    const char *const *values; /* as given (UTF-8); may be NULL when 0 */
    size_t text_count;
} elm_gray_png_desc;

/* Writes desc's image as a PNG, through the writer of ELM PNGs (the
 * chunks elm(5) lists, without the sRGB ones). */
elm_status elm_gray_png_write_fd(int fd, const elm_gray_png_desc *desc, elm_error *err);

#ifdef __cplusplus
}
#endif
#endif
