/*
 * gltf_internal.h - what the glTF loader's files share (private to formats/).
 *
 * The loader is split by what each part trusts:
 *   gltf_io.c     file access confined to the asset's folder, URI decoding,
 *                 the digest, base64, error/log helpers;
 *   gltf_doc.c    the JSON document (GLB container, parse, asset,
 *                 extensions, buffers, bufferViews, accessors, meshes) and
 *   gltf_objects.c (materials, textures, samplers, images, cameras, lights,
 *                 skins, nodes, scenes): every property elm reads is checked
 *                 for type, range and cross-references, before any buffer
 *                 byte is touched;
 *   gltf_mesh.c   accessor data: range checks, decoding, sparse, triangle
 *                 lists, normals, bounds;
 *   gltf_scene.c  the elm_scene: node graph, instances, materials, textures,
 *                 images, lights, cameras;
 *   gltf.cpp      the C++ side: elm_gltf_load and the tinygltf shim that
 *                 loads the buffers through confined callbacks.
 * The JSON is parsed by formats/json.c (strict, non-recursive); tinygltf
 * parses the same text again and provides the buffer bytes (data: URIs,
 * the GLB BIN chunk, external .bin files read through gltf_io.c).
 */
#ifndef ELM_GLTF_INTERNAL_H
#define ELM_GLTF_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include "formats.h"
#include "json.h"

#ifdef __cplusplus
extern "C" {
#endif

/* glTF numeric constants. */
enum {
    GLTF_BYTE = 5120, GLTF_UNSIGNED_BYTE = 5121, GLTF_SHORT = 5122,
    GLTF_UNSIGNED_SHORT = 5123, GLTF_UNSIGNED_INT = 5125, GLTF_FLOAT = 5126
};

typedef enum gltf_buffer_kind {
    GLTF_BUFFER_GLB = 1,      /* the GLB BIN chunk */
    GLTF_BUFFER_DATA = 2,     /* base64 data: URI */
    GLTF_BUFFER_FILE = 3,     /* external file */
    GLTF_BUFFER_FALLBACK = 4  /* EXT_meshopt_compression fallback: never loaded
                                 (data stays NULL) */
} gltf_buffer_kind;

typedef struct gltf_buffer {
    uint64_t byte_length;
    gltf_buffer_kind kind;
    const char *uri;          /* as written (points into the JSON doc); NULL: none */
    char *rel;                /* FILE: decoded path relative to the asset folder */
    const uint8_t *data;      /* byte_length bytes once loaded (owned by the shim) */
} gltf_buffer;

typedef struct gltf_view {
    uint32_t buffer;
    uint64_t offset, length;
    uint32_t stride;          /* 0: tightly packed */
    /* EXT_meshopt_compression (mo_mode != 0): the length bytes are decoded
     * from mo_length bytes at mo_offset of buffers[mo_buffer] (gltf_meshopt.c) */
    int mo_mode;              /* 0 none, GLTF_MO_ATTRIBUTES .. GLTF_MO_INDICES */
    int mo_filter;            /* GLTF_MO_NONE .. GLTF_MO_EXPONENTIAL */
    uint32_t mo_buffer, mo_stride;
    uint64_t mo_offset, mo_length, mo_count;
    uint8_t *decoded;         /* length bytes once decoded (owned), else NULL */
} gltf_view;

enum { GLTF_MO_ATTRIBUTES = 1, GLTF_MO_TRIANGLES = 2, GLTF_MO_INDICES = 3 };
enum { GLTF_MO_NONE = 0, GLTF_MO_OCTAHEDRAL = 1, GLTF_MO_QUATERNION = 2, GLTF_MO_EXPONENTIAL = 3 };

typedef struct gltf_accessor {
    int64_t view;             /* -1: no bufferView (zeros) */
    uint64_t offset;
    uint32_t ctype;           /* component type */
    uint32_t csize;           /* bytes per component */
    uint32_t ncomp;           /* components per element (1..16) */
    uint32_t columns;         /* matrix columns (1 for scalars/vectors) */
    const char *type;         /* "SCALAR", "VEC3", ... */
    int normalized;
    uint64_t count;
    uint64_t elem_size;       /* bytes of one element (matrix columns padded) */
    uint64_t stride;          /* bytes between elements in the bufferView */
    uint64_t sparse_count;    /* 0: not sparse */
    uint32_t sparse_idx_view, sparse_idx_ctype;
    uint64_t sparse_idx_offset;
    uint32_t sparse_val_view;
    uint64_t sparse_val_offset;
    uint8_t *decoded;         /* KHR_draco_mesh_compression: count * elem_size
                                 bytes, tightly packed, replacing the bufferView
                                 (owned; gltf_draco.cpp), else NULL */
    int draco;                /* decoded from a Draco primitive (no zeros) */
} gltf_accessor;

/* One mesh primitive, checked. Accessor indices are -1 when absent. */
typedef struct gltf_prim {
    int mode;                 /* 0..6 */
    int64_t indices, position, normal, texcoord[2], color;
    int64_t tangent;          /* TANGENT, -1 when absent */
    int32_t material;
    uint64_t vertex_count;    /* the attributes' common count (0: none) */
    int64_t draco_view;       /* KHR_draco_mesh_compression bufferView, -1: none */
    const json_value *draco_attrs;  /* its attributes (semantic -> Draco id) */
    const json_value *attrs;  /* the primitive's attributes (semantic -> accessor) */
} gltf_prim;

typedef struct gltf_mesh {
    const char *name;         /* points into the JSON doc ("" when absent) */
    uint32_t prim_count;
    gltf_prim *prims;
    int64_t scene_mesh;       /* index in scene->meshes once built, else -1 */
} gltf_mesh;

typedef struct gltf_node {
    const char *name;         /* NULL when absent */
    int64_t mesh, camera, light, skin;
    int64_t parent;           /* -1: root */
    double local[16];
    uint32_t child_count;
    uint32_t *children;
    /* EXT_mesh_gpu_instancing: accessor indices (-1 absent), common count */
    int instanced;
    int64_t inst_t, inst_r, inst_s;
    uint64_t inst_count;
} gltf_node;

typedef struct gltf_image {
    const char *uri;          /* NULL: from a bufferView */
    size_t uri_len;
    char *rel;                /* file URIs: decoded relative path */
    int64_t view;
    int64_t scene_image;      /* index in scene->images once decoded, else -1 */
    uint8_t *stash;           /* a file's bytes read (and hashed) but not decoded */
    size_t stash_size;
    int read;                 /* the bytes have been read (stashed or decoded) */
} gltf_image;

typedef struct gltf_texture {
    int64_t source, sampler;
    int64_t scene_texture;    /* index in scene->textures, else -1 */
} gltf_texture;

typedef struct gltf_light {
    const char *name;         /* NULL when absent */
    elm_light_type type;
    float color[3], intensity, range, inner, outer;
} gltf_light;

typedef struct gltf_camera {
    const char *name;         /* NULL when absent */
    int orthographic;
    double yfov, aspect, xmag, ymag, znear, zfar;
} gltf_camera;

typedef struct gltf_scene_def {
    uint32_t node_count;
    uint32_t *nodes;
} gltf_scene_def;

typedef struct gltf_tiny gltf_tiny;   /* the shim's tinygltf model */

typedef struct gltf_ctx {
    const char *path;         /* the main file as given: prefix of every message */
    elm_limits lim;
    const elm_log *log;
    elm_error *err;

    char *root;               /* realpath of the asset folder */
    uint64_t digest;          /* FNV-1a state */
    uint64_t external_bytes;  /* bytes read from external files so far */
    uint64_t mem_bytes;       /* the memory budget's account so far
                                 (limits.max_memory_bytes) */

    uint8_t *file;            /* the main file */
    size_t file_size;
    int glb;
    const char *json;         /* JSON text (inside file) */
    size_t json_len;
    const uint8_t *bin;       /* GLB BIN chunk payload, or NULL */
    uint64_t bin_len;

    json_doc doc;
    const json_value *top;    /* the root object */

    int quantization;         /* KHR_mesh_quantization declared */
    double decode_seconds;    /* time spent in elm_image_decode */
    const elm_gltf_desc *desc; /* data/asset_root/file_fn of the caller */

    uint32_t buffer_count;
    gltf_buffer *buffers;
    uint32_t view_count;
    gltf_view *views;
    uint32_t accessor_count;
    gltf_accessor *accessors;

    /* array lengths, for reference checks */
    uint32_t mesh_count, node_count, material_count, texture_count, image_count,
             sampler_count, camera_count, scene_count, light_count, skin_count;

    gltf_mesh *meshes;
    gltf_node *nodes;
    elm_material *materials;  /* names point into the JSON doc */
    gltf_texture *textures;
    elm_texture *samplers;    /* wrap/filter only (image unused) */
    gltf_image *images;
    gltf_camera *cameras;
    gltf_light *lights;
    gltf_scene_def *scenes;
    int64_t default_scene;    /* `scene`, -1 when absent */

    gltf_tiny *tiny;

    /* an error met inside a tinygltf callback (its message is in err),
     * reported instead of tinygltf's */
    elm_status io_status;
} gltf_ctx;

/* ------------------------------------------------------------ gltf_io.c */

/* Writes "<path>: <formatted>" into c->err and returns st. */
elm_status elm_gltf_fail(gltf_ctx *c, elm_status st, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
/* Log at level (0 error .. 3 verbose), prefixed with the path. */
void elm_gltf_log(gltf_ctx *c, int level, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* FNV-1a 64. */
#define GLTF_FNV_OFFSET 0xcbf29ce484222325ULL
uint64_t elm_gltf_fnv1a(uint64_t h, const void *data, size_t size);

/* Reads the main file (regular file only, capped, never blocks). Sets
 * c->file/c->file_size and c->root. */
elm_status elm_gltf_read_main(gltf_ctx *c);

/* Checks a URI that names a file and decodes it (RFC 3986 percent
 * escapes) into a path relative to the asset folder. On failure returns
 * NULL and points *why at a static explanation. */
char *elm_gltf_uri_to_rel(const char *uri, size_t uri_len, const char **why);

/* Opens rel inside the asset folder (realpath confined, regular file only,
 * capped, non-blocking). elem names the referencing element for messages.
 * On success *out_fd is open for reading *out_size bytes. */
elm_status elm_gltf_open_asset(gltf_ctx *c, const char *rel, const char *elem,
                           const char *uri, int *out_fd, uint64_t *out_size);
/* Reads exactly size bytes of fd into dst, folds them into the digest and
 * closes fd. */
elm_status elm_gltf_read_asset(gltf_ctx *c, int fd, void *dst, uint64_t size,
                           const char *elem, const char *uri);

/* Decodes standard base64 (padding optional, no whitespace). Returns a
 * malloc'ed buffer or NULL (bad input / out of memory: *bad tells). */
uint8_t *elm_gltf_base64_decode(const char *s, size_t len, size_t *out_size, int *bad);

/* ----------------------------------------------------------- gltf_doc.c */

/* Typed property readers. Each returns ELM_OK, or ELM_ERR_INVALID_SCENE with
 * "<elem>: <key> must be ..." in c->err. Absent optional properties leave
 * the default and set *present = 0 (present may be NULL). */
elm_status elm_gltf_obj(gltf_ctx *c, const json_value *obj, const char *key, const char *elem,
                    int required, const json_value **out);
elm_status elm_gltf_arr(gltf_ctx *c, const json_value *obj, const char *key, const char *elem,
                    int required, size_t min_len, const json_value **out);
/* What an integer property may be; zero fields are the defaults. */
typedef struct gltf_uint_rule {
    int required;               /* nonzero: absent is an error */
    uint64_t min;               /* inclusive */
    uint64_t max;               /* inclusive; 0 = no bound (UINT64_MAX) */
    uint64_t dflt;              /* when absent */
} gltf_uint_rule;
elm_status elm_gltf_uint(gltf_ctx *c, const json_value *obj, const char *key, const char *elem, gltf_uint_rule rule,
                         uint64_t *out, int *present);
/* An index into an array of count elements named what ("accessors"). */
typedef struct gltf_index_rule {
    int required;               /* nonzero: absent is an error (elm_gltf_index) */
    uint32_t count;
    const char *what;
} gltf_index_rule;
/* *out = -1 when absent. */
elm_status elm_gltf_index(gltf_ctx *c, const json_value *obj, const char *key, const char *elem, gltf_index_rule rule,
                          int64_t *out);
/* The intervals numbers are checked against (inclusive): */
typedef enum gltf_range {
    GLTF_RANGE_ANY = 0,         /* [-inf, inf]: any number */
    GLTF_RANGE_UNIT,            /* [0, 1] */
    GLTF_RANGE_NONNEG,          /* [0, inf] */
    GLTF_RANGE_FLOAT            /* [-FLT_MAX, FLT_MAX]: finite as a float */
} gltf_range;
typedef struct gltf_num_rule {
    gltf_range range;
    double dflt;                /* when absent */
} gltf_num_rule;
elm_status elm_gltf_num(gltf_ctx *c, const json_value *obj, const char *key, const char *elem, gltf_num_rule rule,
                        double *out, int *present);
/* An array of exactly n numbers. */
elm_status elm_gltf_nums(gltf_ctx *c, const json_value *obj, const char *key, const char *elem,
                     size_t n, double *out, int *present);
elm_status elm_gltf_str(gltf_ctx *c, const json_value *obj, const char *key, const char *elem,
                    int required, const char **out, size_t *out_len);
elm_status elm_gltf_bool(gltf_ctx *c, const json_value *obj, const char *key, const char *elem,
                     int dflt, int *out);
/* An array element as an index (for scene.nodes, node.children). */
elm_status elm_gltf_index_value(gltf_ctx *c, const json_value *v, const char *elem, const char *key, size_t pos,
                                gltf_index_rule rule, uint32_t *out);

/* The top-level property key (NULL when absent); elm_gltf_doc_load has
 * checked the arrays elm reads to hold objects only. */
const json_value *elm_gltf_top(gltf_ctx *c, const char *key);

/* Parses the JSON (GLB container included) and checks the document:
 * asset, extensions, array shapes, buffers, bufferViews, accessors and the
 * structure of every mesh primitive. No buffer byte is read here. */
elm_status elm_gltf_doc_load(gltf_ctx *c);
/* Frees what elm_gltf_doc_load allocated. */
void elm_gltf_doc_free(gltf_ctx *c);
/* gltf_objects.c: materials .. scenes (called by elm_gltf_doc_load). */
elm_status elm_gltf_doc_objects(gltf_ctx *c);

/* Whether extension name is in extensionsUsed or extensionsRequired. */
int elm_gltf_ext_declared(gltf_ctx *c, const char *name);

/* Quotes s for a message: control bytes escaped, long strings cut. */
const char *elm_gltf_quote(const char *s, size_t n, char *buf, size_t size);

/* ---------------------------------------------------------- gltf_mesh.c */

/* Triangles that mode (4, 5 or 6; else 0) makes of n vertices or indices. */
uint64_t elm_gltf_mode_triangles(int mode, uint64_t n);

/* Decodes accessor a into count*ncomp floats (normalized ints per the
 * spec, sparse applied, non-finite values refused). what names the use
 * for messages ("POSITION of meshes[0].primitives[1]"). */
elm_status elm_gltf_read_floats(gltf_ctx *c, uint32_t a, float *out, const char *what);
/* Decodes a SCALAR unsigned-integer accessor into uint32 values. */
elm_status elm_gltf_read_uints(gltf_ctx *c, uint32_t a, uint32_t *out, const char *what);

/* Builds one elm_primitive from a triangle-mode primitive. elem is
 * "meshes[m].primitives[p]". tangents: nonzero to read TANGENT (checked:
 * finite, xyz not zero (normalized), w = +-1), when present and the
 * primitive has NORMAL (glTF: without normals, tangents are ignored). */
elm_status elm_gltf_build_primitive(gltf_ctx *c, const gltf_prim *p, const char *elem,
                                int tangents, elm_primitive *out);

/* Vertices and indices primitive p will occupy (0 for non-triangle modes),
 * for the limits check before anything is allocated. */
elm_status elm_gltf_primitive_size(gltf_ctx *c, const gltf_prim *p, uint64_t *out_vertices,
                               uint64_t *out_indices);

/* ------------------------------------------- gltf_meshopt.c, gltf_draco.cpp */

/* Checks the EXT_meshopt_compression object ext of bufferViews[i] (already
 * read into *v) and fills v->mo_*. */
elm_status elm_gltf_meshopt_view(gltf_ctx *c, const json_value *ext, const char *elem, gltf_view *v);
/* Decodes every compressed bufferView (after elm_gltf_tiny_load). */
elm_status elm_gltf_meshopt_decode(gltf_ctx *c);
/* Checks the KHR_draco_mesh_compression object ext of primitive p (its
 * accessors already checked) and fills p->draco_*. */
elm_status elm_gltf_draco_prim(gltf_ctx *c, const json_value *ext, const char *elem, gltf_prim *p);
/* Decodes primitive p's Draco bufferView into its accessors' decoded bytes
 * (nothing to do when p has no Draco extension or was decoded before). */
elm_status elm_gltf_draco_decode(gltf_ctx *c, const gltf_prim *p, const char *elem);

/* ---------------------------------------------------------- gltf_scene.c */

/* Builds the scene from the checked document and the loaded buffers. */
elm_status elm_gltf_scene_build(gltf_ctx *c, int scene_index, elm_scene *scene);

/* --------------------------------------------------------------- gltf.cpp */

/* Runs tinygltf on the document (with the confined callbacks), then points
 * c->buffers[i].data at the loaded bytes. */
elm_status elm_gltf_tiny_load(gltf_ctx *c);
void elm_gltf_tiny_free(gltf_ctx *c);

/* The C entry (gltf_scene.c); elm_gltf_load wraps it. */
elm_status elm_gltf_load_impl(const elm_gltf_desc *desc, elm_scene **out_scene, elm_error *err);

#ifdef __cplusplus
}
#endif
#endif
