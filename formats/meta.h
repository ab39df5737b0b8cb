/*
 * meta.h - private to formats/: the ELM file metadata (meta.c) and the
 * format back ends that share it (exr.c, png.c), called by mapio.c.
 *
 * The metadata of an ELM is one ordered list of typed entries, built once
 * from (elm_map, elm_write_desc) by elm_meta_build. The EXR writer stores
 * each entry as a typed attribute; the PNG writer stores the same keys as
 * tEXt chunks, their values printed by elm_meta_value_text. Reading goes
 * the other way through text: both readers hand (key, text) pairs to
 * elm_meta_parse, which fills the elm_map fields (doubles round-trip
 * bit-exactly through "%.17g" and strtod). The format itself is documented
 * in elm(5), man/elm.5.
 */
#ifndef ELM_FORMATS_META_H
#define ELM_FORMATS_META_H

#include <stddef.h>
#include <stdint.h>

#include "formats.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum elm_meta_type {
    ELM_META_INT = 1,
    ELM_META_FLOAT,
    ELM_META_DOUBLE,
    ELM_META_STRING,
    ELM_META_M44D,          /* 16 doubles in elm's column-major order */
    ELM_META_M44F,          /* 16 floats in elm's column-major order */
    ELM_META_CHROMATICITIES, /* 8 floats: rx ry gx gy bx by wx wy */
    ELM_META_V3D            /* 3 doubles (m[0..2]) */
} elm_meta_type;

/* Entry flags. */
#define ELM_META_EXR_ONLY 1u   /* standard EXR attribute, not written to PNG */
#define ELM_META_PNG_ONLY 2u   /* describes the PNG quantisation */

typedef struct elm_meta_entry {
    const char *key;
    elm_meta_type type;
    unsigned flags;
    int32_t i;
    float f;
    double d;
    const char *s;          /* static or points into the map/desc: never freed */
    double m[16];           /* M44D/M44F (as doubles); CHROMATICITIES in m[0..7] */
} elm_meta_entry;

#define ELM_META_MAX 48

typedef struct elm_meta {
    size_t count;
    elm_meta_entry e[ELM_META_MAX];
    char env_digest[17];    /* elm:environmentDigest's text */
} elm_meta;

/* PNG quantisation parameters resolved by the writer (ignored for EXR). */
typedef struct elm_meta_png {
    double rgb_scale;       /* > 0 */
    int depth_bits;         /* 8 or 16 */
} elm_meta_png;

/* Builds the metadata list for writing map with desc. png is required
 * for the PNG formats and ignored otherwise. */
elm_status elm_meta_build(const elm_map *map, const elm_write_desc *desc,
                          const elm_meta_png *png, elm_meta *out,
                          elm_error *err);

/* Text form of an entry's value, as stored in PNG tEXt chunks and as the
 * EXR reader hands attributes to elm_meta_parse: integers in decimal,
 * floats "%.9g", doubles "%.17g", matrices 16 numbers separated by single
 * spaces in elm's column-major order, strings as they are. Returns the
 * length, or -1 when buf is too small. */
int elm_meta_value_text(const elm_meta_entry *e, char *buf, size_t buf_size);

/* What elm_meta_parse recovers besides the elm_map fields. */
/* elm:incidentRule of glTF-model maps (elm(5)): 2 = the incident layer is
 * the light arriving alone, as for Lambert maps; maps without the key (rule
 * 1: it also carried the diffuse lobe's weight) are refused. */
#define ELM_INCIDENT_RULE 2

typedef struct elm_meta_info {
    int format_version;
    char light_name[256];
    char light_type[64];
    char digest[128];
    /* PNG only (require_png): */
    double rgb_scale;
    int depth_bits;
} elm_meta_info;

/* A map file's metadata as count key/value text pairs. */
typedef struct elm_meta_parse_desc {
    const char *path;               /* names the file in messages */
    const char *const *keys;
    const char *const *values;
    size_t count;
    int require_png;                /* nonzero: the PNG keys (elm:rgbScale,
                                       elm:rgbTransfer, elm:depthBits) are
                                       required too */
} elm_meta_parse_desc;

/* Parses the elm: keys of desc (other keys are ignored) into map->layout,
 * near/far, bias, view/proj, empty_value, and info. Checks that the layout
 * agrees with map->width/height, which must be set. A missing or
 * unparsable required key is ELM_ERR_PARSE with "PATH: metadata KEY
 * missing" / "PATH: metadata KEY: cannot parse 'V'". */
elm_status elm_meta_parse(const elm_meta_parse_desc *desc, elm_map *map, elm_meta_info *info, elm_error *err);

/* Bytes of a map's pixel buffer (width*height*16), 0 on overflow. */
uint64_t elm_meta_pixel_bytes(uint32_t width, uint32_t height);

/* ---- back ends (exr.c, png.c), called by mapio.c after validation ---- */

/* Writes an EXR. fd: a regular file (written with pwrite from its current
 * offset) or anything else (encoded into memory, then written in order). */
elm_status elm_exr_write_fd(int fd, const elm_map *map, const elm_write_desc *desc,
                            const elm_meta *meta, elm_error *err);
/* The output format (EXR or EXR_FLOAT, by the R channel), elm:inputDigest
 * and elm:software of the EXR at fd, from its header alone (peek.c);
 * *out_layers: the ELM_LAYER_* bits of the layers it has. */
/* elm:model's value -> elm_shading_model, or -1 when unknown. */
int elm_model_from_name(const char *name);
elm_status elm_exr_peek(int fd, uint64_t file_size, elm_map_peek_info *info);
/* The one EXR writer (exr.c), for ELM maps and camera images alike: one
 * scanline part, R G B (HALF when half, else FLOAT) and A FLOAT, then each
 * layer present as PREFIX.R/G/B ("incident.", "diffuse.", "specular."),
 * perceptually logarithmic RGB; the entries of meta (not ELM_META_PNG_ONLY)
 * as typed attributes. Chunks are compressed on threads (0 or 1: the
 * calling thread alone); the bytes never depend on the thread count. */
typedef struct elm_exr_image {
    uint32_t width, height;
    const float *pixels;        /* RGBA, 4 floats a texel, top row first */
    const float *layer[4];      /* incident, diffuse, specular, reflection: 3 floats a texel, or NULL */
    int half;                   /* RGB as HALF */
    int compression;            /* exr_compression_t: NONE, RLE, ZIPS, ZIP or PIZ */
    int zip_level;              /* ZIP/ZIPS: zlib level 1..9; 0: 4 */
    int threads;
    elm_progress progress;      /* chunks compressed, on the calling thread */
    const elm_meta *meta;       /* or NULL */
} elm_exr_image;

/* Writes img to fd: a regular file (pwrite from its current offset) or
 * anything else (encoded into memory, then written in order). */
elm_status elm_exr_write_image(int fd, const elm_exr_image *img, elm_error *err);

/* Encodes an EXR into a malloc'ed buffer. */
elm_status elm_exr_write_mem(const elm_map *map, const elm_write_desc *desc,
                             const elm_meta *meta, void **out_data, size_t *out_size,
                             elm_error *err);
/* Reads the EXR at fd (a regular file of file_size bytes; path for
 * messages), bounded by limits (resolved). Fills a new map and info. */
elm_status elm_exr_read(int fd, uint64_t file_size, const char *path,
                        const elm_limits *limits, elm_map **out_map,
                        elm_meta_info *info, elm_error *err);
/* elm_exr_read without the pixels: the same header checks and limits
 * (the memory limit included: the map's size as if it were read), then a
 * map whose pixels and layers are NULL (elm_map_read_header). */
elm_status elm_exr_read_header(int fd, uint64_t file_size, const char *path, const elm_limits *limits,
                               elm_map **out_map, elm_meta_info *info, elm_error *err);

/* Default EXR compression (an exr_compression_t value) of a format (EXR or
 * EXR_FLOAT), chosen by measurement (see exr.c): ZIP, resp. PIZ. */
int elm_exr_default_compression(elm_out_format format);
/* A whole regular file of at most max_bytes (lights.c), NUL-terminated;
 * nofollow: refuse a symbolic link. Errors "PATH: problem". */
elm_status elm_file_read(const char *path, uint64_t max_bytes, int nofollow, char **out, size_t *out_len,
                         elm_error *err);
/* What the image files of one load share (environment.c, lights.c): the
 * limits (resolved), the cost of the images so far (added to) and the
 * FNV-1a digest of their bytes (updated). */
typedef struct elm_image_budget {
    const elm_limits *lim;
    uint64_t *used;
    uint64_t *digest;
} elm_image_budget;
elm_status elm_exr_image_decode(const void *data, size_t size, const elm_limits *limits, uint32_t *out_w,
                                uint32_t *out_h, float **out_rgba, elm_error *err);

elm_status elm_png_write_fd(int fd, const elm_map *map, const elm_write_desc *desc,
                            elm_error *err);

/* ---- the one PNG writer (png.c): ELM maps, camera images and masks ---- */

/* Fills row y (top row first) of an elm_png_image: width * channels
 * samples of bits/8 bytes each, 16-bit samples big-endian (PNG order). */
typedef void (*elm_png_row_fn)(void *user, uint32_t y, uint8_t *row);

typedef struct elm_png_image {
    uint32_t width, height;
    int bits;                   /* 8 or 16 */
    int channels;               /* 1 gray, 3 RGB, 4 RGBA (unassociated alpha) */
    int srgb;                   /* 1: gAMA, sRGB and cHRM chunks, text oiio:ColorSpace sRGB */
    elm_png_row_fn get_row;
    void *user;
    const char *const *keys;    /* text_count tEXt chunks, in order, the bytes as given (UTF-8) */
    const char *const *values;
    size_t text_count;
} elm_png_image;

/* round(oetf(x) * maxv), x clamped to [0, 1], NaN -> 0: an sRGB sample. */
uint32_t elm_srgb_quantise(double x, uint32_t maxv);
/* Stores sample i of a row: one byte (bits 8) or two, big-endian (16). */
void elm_png_put_sample(uint8_t *row, size_t i, int bits, uint32_t q);

/* Writes img to fd, in order (any descriptor). The bytes are a function of
 * the pixels and the text: zlib level, filters and chunk layout fixed. */
elm_status elm_png_write_image(int fd, const elm_png_image *img, elm_error *err);
/* Reads the PNG at fd/path (a regular file of file_size bytes): its IHDR
 * is checked against limits and its chunk structure (lengths, CRCs) before
 * anything decodes a pixel. */
elm_status elm_png_read(int fd, uint64_t file_size, const char *path,
                        const elm_limits *limits, elm_map **out_map,
                        elm_meta_info *info, elm_error *err);

/* Writes all of buf to fd in order (write(2), EINTR retried). 0 or errno. */
int elm_write_all(int fd, const void *buf, size_t size);

/* The sRGB transfer functions (IEC 61966-2-1), on [0, 1]. */
double elm_srgb_oetf(double linear);
double elm_srgb_eotf(double encoded);

#ifdef __cplusplus
}
#endif
#endif
