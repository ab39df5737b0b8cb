/*
 * exr.c - ELM files as OpenEXR, through the OpenEXR 3.1 core C API.
 *
 * Writing: one scanline part, R G B HALF (or FLOAT) and A FLOAT, the
 * metadata of meta.c as typed attributes. The core API serialises writes
 * per context, but its encode pipelines are meant to run on separate
 * threads against one context (openexr_encode.h: "meant to be used by
 * separate threads, which can all be accessing the same context
 * concurrently"). So chunks are compressed in parallel: each worker owns
 * an exr_encode_pipeline_t, runs exr_encoding_run on the chunks it takes
 * with the pipeline's write_fn replaced by one that keeps the compressed
 * bytes (and yield_until_ready_fn cleared, the default one insists on
 * file order), and the calling thread then writes the chunks in file order
 * with exr_write_scanline_chunk. Chunk compression is a pure function of
 * the chunk, so the bytes do not depend on the thread count.
 *
 * All I/O goes through the initializer's read_fn / write_fn: pread/pwrite
 * on a file descriptor, or a memory buffer for descriptors that cannot
 * seek (pipes) and for elm_exr_write_mem. An error handler is installed
 * on every context (the default one prints to stderr).
 */
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <pthread.h>
#include <stdatomic.h>
#include <float.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <openexr.h>

#include "../core/internal.h"
#include "exrzip.h"
#include "half.h"
#include "meta.h"

/*
 * Default compression, chosen by measurement: ZIP (16-line blocks) for
 * "exr" (RGB half), PIZ for "exr-float". The first measurement, with
 * OpenEXR's ZIP codec (zlib level 4): maps baked by
 * elm-bake from samples/room.gltf (spot 1024^2 and 2048^2, point-light
 * cube 1024 x 6144) as exr-float, then encoded to memory (best of 3,
 * 1 thread / 2 threads, 2-core Xeon VM shared with other jobs: noisy):
 *
 *   format     compr   spot 1024^2               spot 2048^2               cube 1024x6144
 *   exr        NONE     26 /  12 ms 10.0 MiB     120 /  82 ms 40.0 MiB     161 /  96 ms 60.1 MiB
 *   (RGB half, RLE      44 /  27 ms  7.0 MiB     225 / 115 ms 26.2 MiB     254 / 145 ms 36.4 MiB
 *    A float)  ZIPS    180 / 123 ms  5.4 MiB     598 / 310 ms 18.2 MiB     615 / 303 ms  7.0 MiB
 *              ZIP     178 / 108 ms  4.3 MiB     734 / 390 ms 14.6 MiB     501 / 260 ms  3.9 MiB
 *              PIZ     191 / 109 ms  5.6 MiB     595 / 316 ms 19.5 MiB     387 / 194 ms 12.0 MiB
 *   exr-float  NONE     22 /  12 ms 16.0 MiB      79 /  57 ms 64.0 MiB     109 /  82 ms 96.1 MiB
 *              RLE      31 /  20 ms 13.6 MiB     168 / 103 ms 54.3 MiB     252 / 153 ms 86.7 MiB
 *              ZIPS    238 / 133 ms 13.0 MiB    1223 / 617 ms 49.5 MiB    1263 / 660 ms 61.3 MiB
 *              ZIP     354 / 181 ms 11.8 MiB    1478 / 763 ms 45.8 MiB    1876 / 977 ms 55.3 MiB
 *              PIZ     410 / 227 ms 10.8 MiB    1165 / 615 ms 38.2 MiB    1916 /1050 ms 48.8 MiB
 * For exr, ZIP is 23-67 % smaller than PIZ at 0.9-1.3x its time; for
 * exr-float (whose float RGB carries rendering noise in its low bits) PIZ
 * is 8-17 % smaller than ZIP at about the same time. A synthetic
 * ray-traced map (floor, spheres, boxes, sky) agreed for exr (ZIP 29-37 %
 * smaller than PIZ). zlib level (synthetic exr 2048^2, ZIP, 1 thread):
 * 1: 365 ms 8.9 MiB, 4: 490 ms 8.2 MiB, 6: 741 ms 7.9 MiB, 9: 3540 ms
 * 7.7 MiB. All five are lossless. PXR24 (rounds FLOAT to 24 bits),
 * B44/B44A and DWAA/DWAB are lossy and refused: the shadow channel must
 * stay exact. Two threads encode 1.6-2x faster than one: the chunks are
 * compressed in parallel.
 *
 * With ZIP chunks through libdeflate (exrzip.c), ZIP against PIZ for
 * exr-float: elm-speed compressions MAP 3 2 (2 threads, medians of 3,
 * encode / decode wall ms, size; load average 8-9, so the times are
 * inflated alike), maps with their incident layer:
 *
 *   map                          ZIP                      PIZ
 *   spot 2048^2 exr-float        2665 /  612  70.4 MiB    3761 / 2616  57.5 MiB
 *   cube 1024x6144 exr-float     1302 /  426  10.5 MiB    1459 /  990  26.0 MiB
 *   cube 1024x6144 exr            704 /  235   4.4 MiB    1108 /  702  12.6 MiB
 *
 * but a whole 4096^2 spot bake (tests/bench_ab.sh, medians of 5,
 * interleaved, load 8) wrote 656 ms per Mtexel with ZIP against 592 with
 * PIZ, in a file 35 % larger (295 against 218 MB): exr-float keeps PIZ.
 */
#define ELM_EXR_DEFAULT_COMPRESSION EXR_COMPRESSION_ZIP
#define ELM_EXR_FLOAT_DEFAULT_COMPRESSION EXR_COMPRESSION_PIZ
/* zlib level for ZIP/ZIPS: fixed so the bytes never depend on a library
 * default (overridable at build time for measurements only). */
#ifndef ELM_EXR_ZIP_LEVEL
#define ELM_EXR_ZIP_LEVEL 4
#endif

int elm_exr_default_compression(elm_out_format format)
{
    return format == ELM_FORMAT_EXR_FLOAT ? (int)ELM_EXR_FLOAT_DEFAULT_COMPRESSION
                                          : (int)ELM_EXR_DEFAULT_COMPRESSION;
}

/* ------------------------------------------------------------ errors */

typedef struct exr_state {
    pthread_mutex_t lock;
    char msg[256];
    int have_msg;
    int io_errno;           /* errno of the first failed read/write */
    /* sink / source */
    int fd;
    int64_t base;           /* file offset of byte 0 of the EXR */
    int mem;                /* 1: write into buf */
    uint8_t *buf;
    size_t size, cap;
    uint64_t file_size;     /* reading */
    const uint8_t *rbuf;    /* reading from memory (elm_exr_image_decode) */
} exr_state;

/* The error handler has no user pointer of its own and exr_get_user_data
 * may take the context's lock that the library holds while it reports, so
 * the state of the operation in progress is found through the thread. */
static _Thread_local exr_state *tls_state;

/* ZIP chunks: elm's own codec (exrzip.c, libdeflate) for writing and
 * reading, or with ELM_EXR_ZIP=openexr OpenEXR's (zlib level
 * ELM_EXR_ZIP_LEVEL) for both: for measurements and for the tests that
 * compare the two. Read once. */
static atomic_int zip_mode = -1;

void elm_exr_zip_own_set(int own)
{
    atomic_store(&zip_mode, own ? 1 : 0);
}

static int zip_own(void)
{
    atomic_int *const mode = &zip_mode;
    int m = atomic_load(mode);
    if (m < 0) {
        const char *e = getenv("ELM_EXR_ZIP");
        m = !(e && strcmp(e, "openexr") == 0);
        atomic_store(mode, m);
    }
    return m;
}
static _Thread_local elm_zip *tls_zip;     /* the encode worker's codec */

/* The last message OpenEXR reported on this thread: a decode worker keeps
 * the one of its own failing chunk (other workers' chunks may fail too,
 * in any order). */
static _Thread_local char tls_chunk_msg[256];

static void on_exr_error(exr_const_context_t ctxt, exr_result_t code, const char *msg)
{
    (void)ctxt;
    snprintf(tls_chunk_msg, sizeof tls_chunk_msg, "%s", msg ? msg : exr_get_default_error_message(code));
    exr_state *s = tls_state;
    if (!s)
        return;
    pthread_mutex_lock(&s->lock);
    if (!s->have_msg) {
        snprintf(s->msg, sizeof s->msg, "%s", msg ? msg : exr_get_default_error_message(code));
        s->have_msg = 1;
    }
    pthread_mutex_unlock(&s->lock);
}

static void state_init(exr_state *s)
{
    memset(s, 0, sizeof *s);
    pthread_mutex_init(&s->lock, NULL);
    s->fd = -1;
}

static void state_fini(exr_state *s)
{
    pthread_mutex_destroy(&s->lock);
}

static const char *state_msg(exr_state *s, exr_result_t rv)
{
    if (s->have_msg)
        return s->msg;
    return exr_get_default_error_message(rv);
}

/* ------------------------------------------------------------ I/O */

static int64_t sink_write(exr_const_context_t ctxt, void *user, const void *buffer,
                          uint64_t sz, uint64_t offset, exr_stream_error_func_ptr_t error_cb)
{
    (void)ctxt;
    (void)error_cb;
    exr_state *s = user;
    if (sz > (uint64_t)INT64_MAX || offset > (uint64_t)INT64_MAX - sz) {
        s->io_errno = EFBIG;
        return -1;
    }
    if (s->mem) {
        uint64_t end = offset + sz;
        if (end > SIZE_MAX) {
            s->io_errno = ENOMEM;
            return -1;
        }
        if (end > s->cap) {
            size_t cap = s->cap ? s->cap : 65536;
            while (cap < end)
                cap = cap > SIZE_MAX / 2 ? (size_t)end : cap * 2;
            uint8_t *nb = realloc(s->buf, cap);
            if (!nb) {
                s->io_errno = ENOMEM;
                return -1;
            }
            s->buf = nb;
            s->cap = cap;
        }
        if (offset > s->size)
            memset(s->buf + s->size, 0, (size_t)(offset - s->size));
        memcpy(s->buf + offset, buffer, (size_t)sz);
        if (end > s->size)
            s->size = (size_t)end;
        return (int64_t)sz;
    }
    const uint8_t *p = buffer;
    uint64_t done = 0;
    while (done < sz) {
        size_t want = (size_t)(sz - done > (1u << 30) ? (1u << 30) : sz - done);
        ssize_t n = pwrite(s->fd, p + done, want, (off_t)(s->base + (int64_t)(offset + done)));
        if (n < 0) {
            if (errno == EINTR)
                continue;
            if (!s->io_errno)
                s->io_errno = errno;
            return -1;
        }
        if (n == 0) {
            if (!s->io_errno)
                s->io_errno = ENOSPC;
            return -1;
        }
        done += (uint64_t)n;
    }
    if (offset + sz > s->size)
        s->size = (size_t)(offset + sz);
    return (int64_t)sz;
}

static int64_t source_read(exr_const_context_t ctxt, void *user, void *buffer, uint64_t sz,
                           uint64_t offset, exr_stream_error_func_ptr_t error_cb)
{
    (void)ctxt;
    (void)error_cb;
    exr_state *s = user;
    if (offset >= s->file_size)
        return 0;
    if (sz > s->file_size - offset)
        sz = s->file_size - offset;
    if (s->rbuf) {
        memcpy(buffer, s->rbuf + offset, (size_t)sz);
        return (int64_t)sz;
    }
    uint8_t *p = buffer;
    uint64_t done = 0;
    while (done < sz) {
        size_t want = (size_t)(sz - done > (1u << 30) ? (1u << 30) : sz - done);
        ssize_t n = pread(s->fd, p + done, want, (off_t)(offset + done));
        if (n < 0) {
            if (errno == EINTR)
                continue;
            if (!s->io_errno)
                s->io_errno = errno;
            return -1;
        }
        if (n == 0)
            break;
        done += (uint64_t)n;
    }
    return (int64_t)done;
}

static int64_t source_size(exr_const_context_t ctxt, void *user)
{
    (void)ctxt;
    return (int64_t)((exr_state *)user)->file_size;
}

int elm_write_all(int fd, const void *buf, size_t size)
{
    const uint8_t *p = buf;
    while (size) {
        ssize_t n = write(fd, p, size > (1u << 30) ? (1u << 30) : size);
        if (n < 0) {
            if (errno == EINTR)
                continue;
            return errno;
        }
        if (n == 0)
            return ENOSPC;
        p += n;
        size -= (size_t)n;
    }
    return 0;
}

/* ------------------------------------------------------------ half */

/* float -> half: half.c (elm_float_to_half, saturating; elm_floats_to_half
 * eight at a time where the CPU has F16C). */

uint64_t elm_map_half_saturated(const elm_map *map, float *out_max)
{
    uint64_t n = 0;
    float mx = 0.0f;
    const size_t texels = map && map->pixels ? (size_t)map->width * map->height : 0;
    for (size_t i = 0; i < texels; i++) {
        const float *p = map->pixels + 4 * i;
        int clipped = 0;
        for (int c = 0; c < 3; c++) {
            float a = fabsf(p[c]);
            if (a >= 65520.0f && a <= FLT_MAX) {    /* elm_float_to_half saturates it */
                clipped = 1;
                if (a > mx)
                    mx = a;
            }
        }
        n += (uint64_t)clipped;
    }
    if (out_max)
        *out_max = mx;
    return n;
}

/* ------------------------------------------------------------ writing */

/* The optional layers of an elm_map (3 floats a texel each, NULL when
 * absent): channels PREFIX R, G, B, components 4 + 3 L + c of
 * channel_index. The writer, the reader, the uniform-chunk reuse and the
 * decoders all go through this table; bit L of elm_map_peek's mask. */
#define LAYER_COUNT 4
static const struct {
    const char *prefix;
    size_t offset;          /* of the plane pointer in elm_map */
} LAYERS[LAYER_COUNT] = {
    { "incident.", offsetof(elm_map, incident) },
    { "diffuse.", offsetof(elm_map, diffuse) },
    { "specular.", offsetof(elm_map, specular) },
    { "reflection.", offsetof(elm_map, reflection) },
};
#define KEY_WORDS (4 + 3 * LAYER_COUNT)
_Static_assert(LAYER_COUNT == sizeof ((elm_exr_image *)0)->layer / sizeof(const float *),
               "elm_exr_image.layer follows LAYERS");

static float **layer_slot(elm_map *m, int l)
{
    return (float **)(void *)((char *)m + LAYERS[l].offset);
}

static const float *layer_plane(const elm_map *m, int l)
{
    return *layer_slot((elm_map *)m, l);
}

typedef struct encode_job encode_job;

typedef struct chunk_out {
    void *data;             /* a compressed chunk waiting for its turn, or NULL */
    uint64_t size;
    int32_t start_y;
    int ready;              /* data waits (under write_lock) */
    /* while the chunk is encoded: its job and index, and the key of a
     * uniform chunk whose bytes are to be kept (else NULL) */
    encode_job *job;
    int index;
    const uint32_t *uniform_key;
} chunk_out;

struct encode_job {
    exr_const_context_t ctx;
    /* Chunks reach the file in order as they are compressed (the EXR
     * writer takes them in order): the one that is next is written from
     * the worker's buffer at once, with every later one already waiting;
     * others wait as copies. So only a few compressed chunks are ever
     * held, not the whole file. */
    exr_context_t wctx;
    pthread_mutex_t write_lock;
    int next_write;         /* under write_lock */
    int write_failed;       /* a write failed (rv says why) */
    const elm_exr_image *img;
    int zip;                /* ZIP/ZIPS through exrzip.c */
    int lines_per_chunk;
    int chunk_count;
    const exr_chunk_info_t *cinfo;
    chunk_out *out;
    atomic_int next;
    atomic_int failed;
    exr_state *state;
    exr_result_t rv;        /* first failure (under state->lock) */
    int oom;
    atomic_int done;        /* chunks compressed */
    pthread_t caller;       /* reports progress; the workers do not */
    elm_progress progress;
    /* A chunk whose texels are all one value (an empty face or border)
     * compresses to bytes that depend on that value and its height only:
     * the first one's bytes are kept (under state->lock) and copied for
     * the others, which are then not compressed again. */
    uint32_t uniform_texel[KEY_WORDS];  /* RGBA, then each layer's RGB (0 without) */
    int uniform_height;
    void *uniform_data;
    uint64_t uniform_size;
};

/* 1 when every texel of the chunk holds the same RGBA (and the same RGB
 * in each layer present, lrows[L] non-NULL); key receives those words
 * (0 for absent layers). */
static int chunk_uniform(const float *rows, const float *const lrows[LAYER_COUNT], size_t texels,
                         uint32_t key[KEY_WORDS])
{
    memset(key, 0, KEY_WORDS * sizeof *key);
    memcpy(key, rows, 4 * sizeof *key);
    const uint32_t *p = (const uint32_t *)(const void *)rows;
    for (size_t k = 1; k < texels; k++)
        if (p[4 * k] != key[0] || p[4 * k + 1] != key[1] || p[4 * k + 2] != key[2] || p[4 * k + 3] != key[3])
            return 0;
    for (int l = 0; l < LAYER_COUNT; l++) {
        if (!lrows[l])
            continue;
        uint32_t *kl = key + 4 + 3 * l;
        memcpy(kl, lrows[l], 3 * sizeof *key);
        const uint32_t *q = (const uint32_t *)(const void *)lrows[l];
        for (size_t k = 1; k < texels; k++)
            if (q[3 * k] != kl[0] || q[3 * k + 1] != kl[1] || q[3 * k + 2] != kl[2])
                return 0;
    }
    return 1;
}

/* The kept bytes of a uniform chunk like this one (set once, then never
 * changed or freed before the job ends), or NULL. */
static const void *reuse_uniform(encode_job *job, const uint32_t key[KEY_WORDS], int height, uint64_t *size)
{
    const void *data = NULL;
    pthread_mutex_lock(&job->state->lock);
    if (job->uniform_data && job->uniform_height == height &&
        memcmp(job->uniform_texel, key, sizeof job->uniform_texel) == 0) {
        data = job->uniform_data;
        *size = job->uniform_size;
    }
    pthread_mutex_unlock(&job->state->lock);
    return data;
}

static void keep_uniform(encode_job *job, const uint32_t key[KEY_WORDS], int height, const void *data,
                         uint64_t size)
{
    pthread_mutex_lock(&job->state->lock);
    if (!job->uniform_data) {
        job->uniform_data = malloc((size_t)size);
        if (job->uniform_data) {
            memcpy(job->uniform_data, data, (size_t)size);
            memcpy(job->uniform_texel, key, sizeof job->uniform_texel);
            job->uniform_height = height;
            job->uniform_size = size;
        }
    }
    pthread_mutex_unlock(&job->state->lock);
}

/* Chunk i is compressed: data (size bytes) is valid for this call, and
 * may be out[i].data itself. Written at once when i is the next chunk
 * (then the waiting ones after it), else kept until its turn. */
static exr_result_t emit_chunk(encode_job *job, int i, const void *data, uint64_t size)
{
    exr_result_t rv = EXR_ERR_SUCCESS;
    chunk_out *o = &job->out[i];
    pthread_mutex_lock(&job->write_lock);
    if (i != job->next_write) {
        if (data != o->data) {
            o->data = malloc((size_t)size);
            if (o->data) {
                memcpy(o->data, data, (size_t)size);
                o->size = size;
            }
        }
        if (o->data)
            o->ready = 1;
        else
            rv = EXR_ERR_OUT_OF_MEMORY;
    } else {
        rv = exr_write_scanline_chunk(job->wctx, 0, o->start_y, data, size);
        if (data == o->data) {
            free(o->data);
            o->data = NULL;
        }
        job->next_write++;
        while (rv == EXR_ERR_SUCCESS && job->next_write < job->chunk_count && job->out[job->next_write].ready) {
            chunk_out *w = &job->out[job->next_write];
            rv = exr_write_scanline_chunk(job->wctx, 0, w->start_y, w->data, w->size);
            free(w->data);
            w->data = NULL;
            w->ready = 0;
            job->next_write++;
        }
        if (rv != EXR_ERR_SUCCESS)
            job->write_failed = 1;
    }
    pthread_mutex_unlock(&job->write_lock);
    return rv;
}

/* write_fn of the pipeline: the compressed chunk, in the pipeline's (or
 * the worker's codec's) buffer. */
static exr_result_t keep_chunk(exr_encode_pipeline_t *pipe)
{
    chunk_out *o = pipe->encoding_user_data;
    const void *src = pipe->compressed_buffer;
    uint64_t n = pipe->compressed_bytes;
    if (!src || n == 0)
        return EXR_ERR_INVALID_ARGUMENT;
    if (o->uniform_key)
        keep_uniform(o->job, o->uniform_key, o->job->cinfo[o->index].height, src, n);
    return emit_chunk(o->job, o->index, src, n);
}

/* R, G, B, A: 0..3; layer L's R, G, B: 4 + 3 L + 0..2; else -1. */
static int channel_index(const char *name)
{
    for (int l = 0; name && l < LAYER_COUNT; l++) {
        size_t n = strlen(LAYERS[l].prefix);
        if (strncmp(name, LAYERS[l].prefix, n) == 0) {
            int k = channel_index(name + n);
            return k >= 0 && k < 3 ? 4 + 3 * l + k : -1;
        }
    }
    if (!name || !name[0] || name[1])
        return -1;
    switch (name[0]) {
    case 'R': return 0;
    case 'G': return 1;
    case 'B': return 2;
    case 'A': return 3;
    default: return -1;
    }
}

static void job_fail(encode_job *job, exr_result_t rv)
{
    pthread_mutex_lock(&job->state->lock);
    if (job->rv == EXR_ERR_SUCCESS)
        job->rv = rv;
    pthread_mutex_unlock(&job->state->lock);
    atomic_store(&job->failed, 1);
}

/* compress_fn of a ZIP/ZIPS part: exrzip.c; the buffer stays the worker's
 * (cleared from the pipeline before OpenEXR could free it). */
static exr_result_t zip_compress_chunk(exr_encode_pipeline_t *pipe)
{
    const void *out = NULL;
    size_t n = elm_zip_compress(tls_zip, pipe->packed_buffer, (size_t)pipe->packed_bytes, &out);
    if (!n)
        return EXR_ERR_OUT_OF_MEMORY;
    pipe->compressed_buffer = (void *)(uintptr_t)out;
    pipe->compressed_bytes = n;
    pipe->compressed_alloc_size = 0;
    return EXR_ERR_SUCCESS;
}

static void *encode_worker(void *arg)
{
    encode_job *job = arg;
    tls_state = job->state;
    const elm_exr_image *img = job->img;
    const size_t w = img->width;
    exr_encode_pipeline_t pipe;
    memset(&pipe, 0, sizeof pipe);
    int started = 0;
    uint16_t *staging = NULL;
    /* half staging, converted as contiguous runs of floats: the chunk's
     * RGBA as 4 halves a texel (A unused: it is written as float), then
     * each layer present, 3 a texel, in table order (slot[L]: where layer
     * L starts, in halves) */
    const size_t chunk_texels = w * (size_t)job->lines_per_chunk;
    size_t sc = 4 * chunk_texels, slot[LAYER_COUNT];
    for (int l = 0; l < LAYER_COUNT; l++) {
        slot[l] = sc;
        sc += img->layer[l] ? 3 * chunk_texels : 0;
    }
    if (img->half) {
        staging = malloc(sc * sizeof(uint16_t));
        if (!staging) {
            job_fail(job, EXR_ERR_OUT_OF_MEMORY);
            return NULL;
        }
    }
    tls_zip = job->zip ? elm_zip_new(img->zip_level) : NULL;
    if (job->zip && !tls_zip) {
        free(staging);
        job_fail(job, EXR_ERR_OUT_OF_MEMORY);
        return NULL;
    }
    for (;;) {
        if (atomic_load(&job->failed))
            break;
        int i = atomic_fetch_add(&job->next, 1);
        if (i >= job->chunk_count)
            break;
        const exr_chunk_info_t *ci = &job->cinfo[i];
        const float *rows = img->pixels + (size_t)ci->start_y * w * 4;
        const float *lrows[LAYER_COUNT];
        for (int l = 0; l < LAYER_COUNT; l++)
            lrows[l] = img->layer[l] ? img->layer[l] + (size_t)ci->start_y * w * 3 : NULL;
        uint32_t key[KEY_WORDS];
        int uniform = chunk_uniform(rows, lrows, w * (size_t)ci->height, key);
        chunk_out *o = &job->out[i];
        o->start_y = ci->start_y;
        o->job = job;
        o->index = i;
        o->uniform_key = uniform ? key : NULL;
        uint64_t kept_size = 0;
        const void *kept = uniform ? reuse_uniform(job, key, ci->height, &kept_size) : NULL;
        if (kept) {
            exr_result_t wr = emit_chunk(job, i, kept, kept_size);
            if (wr != EXR_ERR_SUCCESS) {
                job_fail(job, wr);
                break;
            }
            int d = atomic_fetch_add(&job->done, 1) + 1;
            if (job->progress.fn && pthread_equal(pthread_self(), job->caller))
                job->progress.fn(job->progress.user, (uint64_t)d, (uint64_t)job->chunk_count);
            continue;
        }
        exr_result_t rv = started ? exr_encoding_update(job->ctx, 0, ci, &pipe)
                                  : exr_encoding_initialize(job->ctx, 0, ci, &pipe);
        if (rv != EXR_ERR_SUCCESS) {
            job_fail(job, rv);
            break;
        }
        if (img->half) {
            size_t n = w * (size_t)ci->height;
            elm_floats_to_half(rows, staging, 4 * n);
            for (int l = 0; l < LAYER_COUNT; l++)
                if (lrows[l])
                    elm_floats_to_half(lrows[l], staging + slot[l], 3 * n);
        }
        for (int c = 0; c < pipe.channel_count; c++) {
            exr_coding_channel_info_t *ch = &pipe.channels[c];
            int comp = channel_index(ch->channel_name);
            int l = comp > 3 ? (comp - 4) / 3 : -1, lc = comp > 3 ? (comp - 4) % 3 : 0;
            if (comp < 0 || (l >= 0 && !lrows[l])) {
                job_fail(job, EXR_ERR_INVALID_ARGUMENT);
                goto done;
            }
            if (comp != 3 && img->half) {
                size_t per = l >= 0 ? 3 : 4;    /* halves a texel */
                ch->encode_from_ptr = (const uint8_t *)(staging + (l >= 0 ? slot[l] + (size_t)lc : (size_t)comp));
                ch->user_data_type = EXR_PIXEL_HALF;
                ch->user_bytes_per_element = 2;
                ch->user_pixel_stride = (int32_t)(per * 2);
                ch->user_line_stride = (int32_t)(w * per * 2);
            } else if (l >= 0) {
                ch->encode_from_ptr = (const uint8_t *)(lrows[l] + lc);
                ch->user_data_type = EXR_PIXEL_FLOAT;
                ch->user_bytes_per_element = 4;
                ch->user_pixel_stride = 3 * 4;
                ch->user_line_stride = (int32_t)(w * 3 * 4);
            } else {
                ch->encode_from_ptr = (const uint8_t *)(rows + comp);
                ch->user_data_type = EXR_PIXEL_FLOAT;
                ch->user_bytes_per_element = 4;
                ch->user_pixel_stride = 4 * 4;
                ch->user_line_stride = (int32_t)(w * 4 * 4);
            }
        }
        if (!started) {
            rv = exr_encoding_choose_default_routines(job->ctx, 0, &pipe);
            if (rv != EXR_ERR_SUCCESS) {
                job_fail(job, rv);
                break;
            }
            pipe.yield_until_ready_fn = NULL;
            pipe.write_fn = keep_chunk;
            if (job->zip)
                pipe.compress_fn = zip_compress_chunk;
            started = 1;
        }
        pipe.encoding_user_data = &job->out[i];
        rv = exr_encoding_run(job->ctx, 0, &pipe);
        if (job->zip)
            pipe.compressed_buffer = NULL;     /* tls_zip's */
        if (rv != EXR_ERR_SUCCESS) {
            job_fail(job, rv);
            break;
        }
        o->uniform_key = NULL;
        int d = atomic_fetch_add(&job->done, 1) + 1;
        if (job->progress.fn && pthread_equal(pthread_self(), job->caller))
            job->progress.fn(job->progress.user, (uint64_t)d, (uint64_t)job->chunk_count);
    }
done:
    if (job->zip)
        pipe.compressed_buffer = NULL;
    if (started || pipe.channels)
        exr_encoding_destroy(job->ctx, &pipe);
    free(staging);
    elm_zip_free(tls_zip);
    tls_zip = NULL;
    return NULL;
}

int elm_exr_compression_from_name(const char *name)
{
    static const struct { const char *name; int c; } known[] = {
        { "none", EXR_COMPRESSION_NONE }, { "rle", EXR_COMPRESSION_RLE }, { "zips", EXR_COMPRESSION_ZIPS },
        { "zip", EXR_COMPRESSION_ZIP }, { "piz", EXR_COMPRESSION_PIZ },
    };
    for (size_t k = 0; name && k < sizeof known / sizeof known[0]; k++)
        if (strcmp(name, known[k].name) == 0)
            return 1 + known[k].c;
    return 0;
}

static const char *compression_name(int c)
{
    static const char *const names[] = {"NONE", "RLE", "ZIPS", "ZIP", "PIZ", "PXR24",
                                        "B44", "B44A", "DWAA", "DWAB"};
    return c >= 0 && c < (int)(sizeof names / sizeof names[0]) ? names[c] : "unknown";
}

static elm_status set_attributes(exr_context_t ctx, const elm_meta *meta, exr_state *s,
                                 elm_error *err)
{
    for (size_t k = 0; k < meta->count; k++) {
        const elm_meta_entry *e = &meta->e[k];
        exr_result_t rv = EXR_ERR_SUCCESS;
        if (e->flags & ELM_META_PNG_ONLY)
            continue;
        switch (e->type) {
        case ELM_META_INT:
            rv = exr_attr_set_int(ctx, 0, e->key, e->i);
            break;
        case ELM_META_FLOAT:
            rv = exr_attr_set_float(ctx, 0, e->key, e->f);
            break;
        case ELM_META_DOUBLE:
            rv = exr_attr_set_double(ctx, 0, e->key, e->d);
            break;
        case ELM_META_STRING:
            rv = exr_attr_set_string(ctx, 0, e->key, e->s);
            break;
        case ELM_META_M44D: {
            exr_attr_m44d_t m;
            memcpy(m.m, e->m, sizeof m.m);
            rv = exr_attr_set_m44d(ctx, 0, e->key, &m);
            break;
        }
        case ELM_META_M44F: {
            exr_attr_m44f_t m;
            for (int j = 0; j < 16; j++)
                m.m[j] = (float)e->m[j];
            rv = exr_attr_set_m44f(ctx, 0, e->key, &m);
            break;
        }
        case ELM_META_V3D: {
            exr_attr_v3d_t v = { .x = e->m[0], .y = e->m[1], .z = e->m[2] };
            rv = exr_attr_set_v3d(ctx, 0, e->key, &v);
            break;
        }
        case ELM_META_CHROMATICITIES: {
            exr_attr_chromaticities_t c;
            c.red_x = (float)e->m[0];
            c.red_y = (float)e->m[1];
            c.green_x = (float)e->m[2];
            c.green_y = (float)e->m[3];
            c.blue_x = (float)e->m[4];
            c.blue_y = (float)e->m[5];
            c.white_x = (float)e->m[6];
            c.white_y = (float)e->m[7];
            rv = exr_attr_set_chromaticities(ctx, 0, e->key, &c);
            break;
        }
        }
        if (rv != EXR_ERR_SUCCESS) {
            elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "EXR: cannot set attribute %s: %s", e->key,
                       state_msg(s, rv));
            return ELM_ERR_INVALID_ARGUMENT;
        }
    }
    return ELM_OK;
}

static elm_status io_or(exr_state *s, exr_result_t rv, const char *what, elm_error *err)
{
    if (s->io_errno) {
        elm_errorf(err, ELM_ERR_IO, "cannot write EXR: %s", strerror(s->io_errno));
        return ELM_ERR_IO;
    }
    elm_errorf(err, rv == EXR_ERR_OUT_OF_MEMORY ? ELM_ERR_OUT_OF_MEMORY : ELM_ERR_IO, "EXR: %s: %s", what, state_msg(s, rv));
    return rv == EXR_ERR_OUT_OF_MEMORY ? ELM_ERR_OUT_OF_MEMORY : ELM_ERR_IO;
}

/* Encodes img through s's sink. */
static elm_status exr_encode(exr_state *s, const elm_exr_image *img, elm_error *err)
{
    const int comp = img->compression;
    switch (comp) {
    case EXR_COMPRESSION_NONE:
    case EXR_COMPRESSION_RLE:
    case EXR_COMPRESSION_ZIPS:
    case EXR_COMPRESSION_ZIP:
    case EXR_COMPRESSION_PIZ:
        break;
    default:
        elm_errorf(err, ELM_ERR_UNSUPPORTED,
                   "EXR compression %s (%d) is not allowed: the ELM shadow channel must stay "
                   "exact (use NONE, RLE, ZIPS, ZIP or PIZ)",
                   compression_name(comp), comp);
        return ELM_ERR_UNSUPPORTED;
    }
    if (img->zip_level < 0 || img->zip_level > 9) {
        return elm_errorf(err, ELM_ERR_INVALID_ARGUMENT, "EXR: zip level %d is out of range (1 to 9; 0: the default, 4)",
                          img->zip_level);
    }
    if (img->width > INT_MAX / 16 || img->height > INT_MAX) {
        elm_errorf(err, ELM_ERR_LIMIT, "EXR: image %ux%u is too large", (unsigned)img->width,
                   (unsigned)img->height);
        return ELM_ERR_LIMIT;
    }
    const int half = img->half;

    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = on_exr_error;
    init.user_data = s;
    init.write_fn = sink_write;
    init.zip_level = ELM_EXR_ZIP_LEVEL;

    exr_context_t ctx = NULL;
    elm_status st = ELM_OK;
    exr_chunk_info_t *cinfo = NULL;
    chunk_out *out = NULL;
    int chunk_count = 0;
    exr_result_t rv;
    tls_state = s;

    rv = exr_start_write(&ctx, "elm.exr", EXR_WRITE_FILE_DIRECTLY, &init);
    if (rv != EXR_ERR_SUCCESS) {
        st = io_or(s, rv, "cannot start writing", err);
        ctx = NULL;
        goto out;
    }
    int part = 0;
    if ((rv = exr_add_part(ctx, NULL, EXR_STORAGE_SCANLINE, &part)) != EXR_ERR_SUCCESS ||
        (rv = exr_initialize_required_attr_simple(ctx, part, (int32_t)img->width,
                                                  (int32_t)img->height,
                                                  (exr_compression_t)comp)) != EXR_ERR_SUCCESS) {
        st = io_or(s, rv, "cannot define the image", err);
        goto out;
    }
    {
        static const char *const names[4] = {"R", "G", "B", "A"};
        for (int c = 0; c < 4; c++) {
            exr_pixel_type_t t = (c < 3 && half) ? EXR_PIXEL_HALF : EXR_PIXEL_FLOAT;
            /* percept: RGB perceptually logarithmic, A (depth) linear */
            int r = exr_add_channel(ctx, part, names[c], t,
                                    c < 3 ? EXR_PERCEPTUALLY_LOGARITHMIC : EXR_PERCEPTUALLY_LINEAR,
                                    1, 1);
            if (r != EXR_ERR_SUCCESS) {
                st = io_or(s, r, "cannot add a channel", err);
                goto out;
            }
        }
        for (int c = 0; c < 3 * LAYER_COUNT; c++) {
            if (!img->layer[c / 3])
                continue;
            char lname[32];
            snprintf(lname, sizeof lname, "%s%c", LAYERS[c / 3].prefix, "RGB"[c % 3]);
            int r = exr_add_channel(ctx, part, lname, half ? EXR_PIXEL_HALF : EXR_PIXEL_FLOAT,
                                    EXR_PERCEPTUALLY_LOGARITHMIC, 1, 1);
            if (r != EXR_ERR_SUCCESS) {
                st = io_or(s, r, "cannot add a channel", err);
                goto out;
            }
        }
    }
    if (comp == EXR_COMPRESSION_ZIP || comp == EXR_COMPRESSION_ZIPS) {
        rv = exr_set_zip_compression_level(ctx, part, img->zip_level > 0 ? img->zip_level : ELM_EXR_ZIP_LEVEL);
        if (rv != EXR_ERR_SUCCESS) {
            st = io_or(s, rv, "cannot set the zip level", err);
            goto out;
        }
    }
    if (img->meta && (st = set_attributes(ctx, img->meta, s, err)) != ELM_OK)
        goto out;
    if ((rv = exr_write_header(ctx)) != EXR_ERR_SUCCESS) {
        st = io_or(s, rv, "cannot write the header", err);
        goto out;
    }

    int32_t lpc = 1;
    if ((rv = exr_get_chunk_count(ctx, part, &chunk_count)) != EXR_ERR_SUCCESS ||
        (rv = exr_get_scanlines_per_chunk(ctx, part, &lpc)) != EXR_ERR_SUCCESS ||
        chunk_count <= 0 || lpc <= 0) {
        st = io_or(s, rv ? rv : EXR_ERR_UNKNOWN, "cannot count chunks", err);
        goto out;
    }
    cinfo = calloc((size_t)chunk_count, sizeof *cinfo);
    out = calloc((size_t)chunk_count, sizeof *out);
    if (!cinfo || !out) {
        elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "EXR: out of memory");
        st = ELM_ERR_OUT_OF_MEMORY;
        goto out;
    }
    for (int i = 0; i < chunk_count; i++) {
        rv = exr_write_scanline_chunk_info(ctx, part, i * lpc, &cinfo[i]);
        if (rv != EXR_ERR_SUCCESS) {
            st = io_or(s, rv, "cannot prepare a chunk", err);
            goto out;
        }
    }

    {
        encode_job job;
        memset(&job, 0, sizeof job);
        job.ctx = ctx;
        job.wctx = ctx;
        pthread_mutex_init(&job.write_lock, NULL);
        job.img = img;
        job.zip = (comp == EXR_COMPRESSION_ZIP || comp == EXR_COMPRESSION_ZIPS) && zip_own();
        job.lines_per_chunk = lpc;
        job.chunk_count = chunk_count;
        job.cinfo = cinfo;
        job.out = out;
        atomic_init(&job.next, 0);
        atomic_init(&job.failed, 0);
        atomic_init(&job.done, 0);
        job.caller = pthread_self();
        job.progress = img->progress;
        job.state = s;
        job.rv = EXR_ERR_SUCCESS;

        int threads = elm_threads_resolve(img->threads);
        if (threads > 256)
            threads = 256;
        if (threads > chunk_count)
            threads = chunk_count;
        elm_parallel_run(threads, encode_worker, &job);
        free(job.uniform_data);
        pthread_mutex_destroy(&job.write_lock);
        tls_state = s;
        if (atomic_load(&job.failed) || job.next_write != chunk_count) {
            st = io_or(s, job.rv ? job.rv : EXR_ERR_UNKNOWN,
                       job.write_failed ? "cannot write a chunk" : "cannot compress a chunk", err);
            goto out;
        }
        if (job.progress.fn)
            job.progress.fn(job.progress.user, (uint64_t)chunk_count, (uint64_t)chunk_count);
    }

out:
    if (ctx) {
        rv = exr_finish(&ctx);
        if (st == ELM_OK && (rv != EXR_ERR_SUCCESS || s->io_errno))
            st = io_or(s, rv, "cannot finish the file", err);
    }
    if (out)
        for (int i = 0; i < chunk_count; i++)
            free(out[i].data);
    free(out);
    free(cinfo);
    tls_state = NULL;
    return st;
}

/* The EXR image of an ELM: its RGBA and layers, RGB as HALF ("exr") or
 * FLOAT ("exr-float"), the metadata as attributes. */
static elm_exr_image map_image(const elm_map *map, const elm_write_desc *desc, const elm_meta *meta)
{
    elm_exr_image img = {
        .width = map->width,
        .height = map->height,
        .pixels = map->pixels,
        .half = desc->format != ELM_FORMAT_EXR_FLOAT,
        .compression = desc->compression ? desc->compression - 1 : elm_exr_default_compression(desc->format),
        .zip_level = desc->zip_level,
        .threads = desc->threads,
        .progress = desc->progress,
        .meta = meta,
    };
    for (int l = 0; l < LAYER_COUNT; l++)
        img.layer[l] = layer_plane(map, l);
    return img;
}

static elm_status image_write_mem(const elm_exr_image *img, void **out_data, size_t *out_size,
                                  elm_error *err)
{
    exr_state s;
    state_init(&s);
    s.mem = 1;
    elm_status st = exr_encode(&s, img, err);
    state_fini(&s);
    if (st != ELM_OK) {
        free(s.buf);
        *out_data = NULL;
        *out_size = 0;
        return st;
    }
    *out_data = s.buf;
    *out_size = s.size;
    return ELM_OK;
}

elm_status elm_exr_write_mem(const elm_map *map, const elm_write_desc *desc,
                             const elm_meta *meta, void **out_data, size_t *out_size,
                             elm_error *err)
{
    elm_exr_image img = map_image(map, desc, meta);
    return image_write_mem(&img, out_data, out_size, err);
}

elm_status elm_exr_write_image(int fd, const elm_exr_image *img, elm_error *err)
{
    struct stat sb;
    int flags = fcntl(fd, F_GETFL);
    if (flags < 0 || fstat(fd, &sb) != 0) {
        elm_errorf(err, ELM_ERR_IO, "cannot write EXR: %s", strerror(errno));
        return ELM_ERR_IO;
    }
    off_t base = S_ISREG(sb.st_mode) && !(flags & O_APPEND) ? lseek(fd, 0, SEEK_CUR) : -1;
    if (base < 0) {
        /* Pipes, terminals, devices, append-only files: the core library
         * seeks back to write the chunk table, so encode in memory. */
        void *data;
        size_t size;
        elm_status st = image_write_mem(img, &data, &size, err);
        if (st != ELM_OK)
            return st;
        int e = elm_write_all(fd, data, size);
        free(data);
        if (e) {
            elm_errorf(err, ELM_ERR_IO, "cannot write EXR: %s", strerror(e));
            return ELM_ERR_IO;
        }
        return ELM_OK;
    }
    exr_state s;
    state_init(&s);
    s.fd = fd;
    s.base = (int64_t)base;
    elm_status st = exr_encode(&s, img, err);
    if (st == ELM_OK) {
        /* Leave the offset after the file, as sequential writes would
         * (s.size: the largest end offset written). */
        (void)lseek(fd, base + (off_t)s.size, SEEK_SET);
    }
    state_fini(&s);
    return st;
}

elm_status elm_exr_write_fd(int fd, const elm_map *map, const elm_write_desc *desc,
                            const elm_meta *meta, elm_error *err)
{
    elm_exr_image img = map_image(map, desc, meta);
    return elm_exr_write_image(fd, &img, err);
}

/* ------------------------------------------------------------ reading */

static char *attr_text(const exr_attribute_t *a)
{
    char buf[1024];
    int n = -1;
    switch (a->type) {
    case EXR_ATTR_INT:
        n = snprintf(buf, sizeof buf, "%d", (int)a->i);
        break;
    case EXR_ATTR_FLOAT:
        n = snprintf(buf, sizeof buf, "%.9g", (double)a->f);
        break;
    case EXR_ATTR_DOUBLE:
        n = snprintf(buf, sizeof buf, "%.17g", a->d);
        break;
    case EXR_ATTR_STRING: {
        if (!a->string || a->string->length < 0)
            return NULL;
        size_t len = (size_t)a->string->length;
        char *s = malloc(len + 1);
        if (!s)
            return NULL;
        if (len)
            memcpy(s, a->string->str, len);
        s[len] = '\0';
        return s;
    }
    case EXR_ATTR_V3D:
        n = snprintf(buf, sizeof buf, "%.17g %.17g %.17g", a->v3d->x, a->v3d->y, a->v3d->z);
        break;
    case EXR_ATTR_M44D:
    case EXR_ATTR_M44F: {
        size_t used = 0;
        for (int k = 0; k < 16; k++) {
            double v = a->type == EXR_ATTR_M44D ? a->m44d->m[k] : (double)a->m44f->m[k];
            int m = snprintf(buf + used, sizeof buf - used,
                             a->type == EXR_ATTR_M44D ? (k ? " %.17g" : "%.17g")
                                                      : (k ? " %.9g" : "%.9g"),
                             v);
            if (m < 0 || (size_t)m >= sizeof buf - used)
                return NULL;
            used += (size_t)m;
        }
        n = (int)used;
        break;
    }
    default:
        /* A type elm does not write: present, but never parses. */
        n = snprintf(buf, sizeof buf, "<EXR attribute of type %s>",
                     a->type_name ? a->type_name : "?");
        break;
    }
    if (n < 0 || (size_t)n >= sizeof buf)
        return NULL;
    return strdup(buf);
}

/* ------------------------------------------------------------ reading */

#define ELM_EXR_MAX_READ_THREADS 64
static atomic_int read_threads = 0;     /* 0: elm_default_threads() */

void elm_map_set_read_threads(int threads)
{
    atomic_store(&read_threads, threads < 1 ? 0 : threads > ELM_EXR_MAX_READ_THREADS ? ELM_EXR_MAX_READ_THREADS : threads);
}

/* Chunks decoded in parallel: each worker owns a decode pipeline and takes
 * the next chunk index; the pixels do not depend on the thread count. On
 * a bad chunk the lowest failing index is kept (workers finish the chunks
 * below it), so the message is the same for any thread count. */
typedef struct decode_job {
    exr_context_t ctx;
    exr_state *state;
    elm_map *map;
    uint32_t w;
    int64_t h64;
    int min_y, lpc;
    int32_t chunks;
    atomic_int next;
    int32_t fail_chunk;     /* under state->lock; INT32_MAX: none */
    exr_result_t rv;
    /* own: NONE/ZIP/ZIPS chunks read with exr_read_chunk, inflated by
     * exrzip.c and converted here (fast_chunk), instead of OpenEXR's
     * decode pipeline; the pixels are the same (test_speed) */
    int own;
    uint64_t file_size;
    const exr_attr_chlist_t *chl;
    uint64_t line_bytes;    /* one scanline of all channels, as stored */
    char fail_msg[256];     /* fail_chunk's own message (under state->lock) */
} decode_job;

/* A decode worker's buffers for fast_chunk. */
typedef struct decode_bufs {
    elm_zip *zip;
    uint8_t *packed, *raw;
    size_t packed_cap, raw_cap;
    uint16_t *h;            /* one channel's line of halves */
    float *f;               /* ... as floats */
} decode_bufs;

static int grow_buf(uint8_t **b, size_t *cap, uint64_t n)
{
    if (*cap >= n)
        return 1;
    if (n > SIZE_MAX)
        return 0;
    uint8_t *p = realloc(*b, (size_t)n ? (size_t)n : 1);
    if (!p)
        return 0;
    *b = p;
    *cap = (size_t)n;
    return 1;
}

/* One chunk the own way: its bytes as stored (after inflating), scanline
 * by scanline, each channel of the list in turn, little-endian. */
static exr_result_t fast_chunk(decode_job *job, const exr_chunk_info_t *ci, decode_bufs *b)
{
    const uint64_t n = job->line_bytes * (uint64_t)ci->height;
    if (ci->unpacked_size != n || ci->packed_size == 0 || ci->packed_size > job->file_size)
        return EXR_ERR_CORRUPT_CHUNK;
    if (!grow_buf(&b->packed, &b->packed_cap, ci->packed_size))
        return EXR_ERR_OUT_OF_MEMORY;
    exr_result_t rv = exr_read_chunk(job->ctx, 0, ci, b->packed);
    if (rv != EXR_ERR_SUCCESS)
        return rv;
    const uint8_t *raw = b->packed;
    if (ci->packed_size != n) {
        if (!grow_buf(&b->raw, &b->raw_cap, n))
            return EXR_ERR_OUT_OF_MEMORY;
        int r = elm_zip_decompress(b->zip, b->packed, (size_t)ci->packed_size, b->raw, (size_t)n);
        if (r == -2)
            return EXR_ERR_OUT_OF_MEMORY;
        if (r != 0)
            return EXR_ERR_CORRUPT_CHUNK;
        raw = b->raw;
    }
    const size_t w = job->w;
    for (int32_t yy = 0; yy < ci->height; yy++) {
        const uint8_t *p = raw + (size_t)yy * job->line_bytes;
        size_t row = (size_t)(ci->start_y - job->min_y + yy) * w;
        for (int c = 0; c < job->chl->num_channels; c++) {
            const exr_attr_chlist_entry_t *e = &job->chl->entries[c];
            size_t bpe = e->pixel_type == EXR_PIXEL_HALF ? 2 : 4;
            int k = channel_index(e->name.str);
            int l = k > 3 ? (k - 4) / 3 : -1;
            float *plane = l >= 0 ? *layer_slot(job->map, l) : job->map->pixels;
            if (k >= 0 && plane && e->pixel_type != EXR_PIXEL_UINT) {
                size_t stride = l >= 0 ? 3 : 4;
                float *dst = plane + row * stride + (size_t)(l >= 0 ? (k - 4) % 3 : k);
                const float *src = b->f;
                if (e->pixel_type == EXR_PIXEL_HALF) {
                    memcpy(b->h, p, w * 2);
                    elm_halfs_to_float(b->h, b->f, w);
                } else {
                    memcpy(b->f, p, w * 4);
                }
                for (size_t x = 0; x < w; x++)
                    dst[x * stride] = src[x];
            }
            p += bpe * w;
        }
    }
    return EXR_ERR_SUCCESS;
}

static exr_result_t decode_chunk(decode_job *job, int32_t i, exr_decode_pipeline_t *pipe, int *started,
                                 decode_bufs *bufs)
{
    exr_chunk_info_t ci;
    int y = job->min_y + i * job->lpc;
    exr_result_t rv = exr_read_scanline_chunk_info(job->ctx, 0, y, &ci);
    if (rv == EXR_ERR_SUCCESS &&
        (ci.start_y != y || ci.height <= 0 || ci.width != (int32_t)job->w ||
         (int64_t)ci.start_y - job->min_y + ci.height > job->h64))
        rv = EXR_ERR_CORRUPT_CHUNK;
    if (rv == EXR_ERR_SUCCESS && job->own)
        return fast_chunk(job, &ci, bufs);
    if (rv == EXR_ERR_SUCCESS)
        rv = *started || pipe->channels ? exr_decoding_update(job->ctx, 0, &ci, pipe)
                                        : exr_decoding_initialize(job->ctx, 0, &ci, pipe);
    if (rv != EXR_ERR_SUCCESS)
        return rv;
    uint8_t *rows = (uint8_t *)(job->map->pixels + (size_t)(ci.start_y - job->min_y) * job->w * 4);
    uint8_t *lrows[LAYER_COUNT];
    for (int l = 0; l < LAYER_COUNT; l++) {
        float *pl = layer_plane(job->map, l) ? *layer_slot(job->map, l) : NULL;
        lrows[l] = pl ? (uint8_t *)(pl + (size_t)(ci.start_y - job->min_y) * job->w * 3) : NULL;
    }
    for (int c = 0; c < pipe->channel_count; c++) {
        exr_coding_channel_info_t *ch = &pipe->channels[c];
        int k = channel_index(ch->channel_name);
        int l = k > 3 ? (k - 4) / 3 : -1;
        if (k < 0 || (l >= 0 && !lrows[l])) {
            ch->decode_to_ptr = NULL;
            continue;
        }
        int n = k > 3 ? 3 : 4;
        ch->decode_to_ptr = l >= 0 ? lrows[l] + (size_t)((k - 4) % 3) * 4 : rows + (size_t)k * 4;
        ch->user_data_type = EXR_PIXEL_FLOAT;
        ch->user_bytes_per_element = 4;
        ch->user_pixel_stride = 4 * n;
        ch->user_line_stride = (int32_t)(job->w * 4 * (size_t)n);
    }
    if (!*started) {
        rv = exr_decoding_choose_default_routines(job->ctx, 0, pipe);
        *started = 1;
    }
    if (rv == EXR_ERR_SUCCESS)
        rv = exr_decoding_run(job->ctx, 0, pipe);
    return rv;
}

static void *decode_worker(void *arg)
{
    decode_job *job = arg;
    tls_state = job->state;
    exr_decode_pipeline_t pipe;
    memset(&pipe, 0, sizeof pipe);
    int started = 0;
    decode_bufs bufs;
    memset(&bufs, 0, sizeof bufs);
    if (job->own) {
        bufs.zip = elm_zip_new(0);
        bufs.h = malloc((size_t)job->w * sizeof *bufs.h);
        bufs.f = malloc((size_t)job->w * sizeof *bufs.f);
    }
    for (;;) {
        int32_t i = atomic_fetch_add(&job->next, 1);
        if (i >= job->chunks)
            break;
        pthread_mutex_lock(&job->state->lock);
        int beyond = i > job->fail_chunk;
        pthread_mutex_unlock(&job->state->lock);
        if (beyond)
            break;
        tls_chunk_msg[0] = 0;
        exr_result_t rv = job->own && (!bufs.zip || !bufs.h || !bufs.f)
                              ? EXR_ERR_OUT_OF_MEMORY : decode_chunk(job, i, &pipe, &started, &bufs);
        if (rv != EXR_ERR_SUCCESS) {
            pthread_mutex_lock(&job->state->lock);
            if (i < job->fail_chunk) {
                job->fail_chunk = i;
                job->rv = rv;
                snprintf(job->fail_msg, sizeof job->fail_msg, "%s",
                         tls_chunk_msg[0] ? tls_chunk_msg : exr_get_default_error_message(rv));
            }
            pthread_mutex_unlock(&job->state->lock);
            break;
        }
    }
    if (started || pipe.channels)
        exr_decoding_destroy(job->ctx, &pipe);
    elm_zip_free(bufs.zip);
    free(bufs.packed);
    free(bufs.raw);
    free(bufs.h);
    free(bufs.f);
    return NULL;
}

/* elm_exr_read, or with header_only elm_exr_read_header: the same checks
 * of the header and its limits, then either the pixels or nothing more. */
static elm_status exr_read(int fd, uint64_t file_size, const char *path, const elm_limits *limits,
                           int header_only, elm_map **out_map, elm_meta_info *info, elm_error *err)
{
    exr_state s;
    state_init(&s);
    s.fd = fd;
    s.file_size = file_size;
    tls_state = &s;

    const uint64_t max_w = limits->max_texture_dim;
    const uint64_t max_h = (uint64_t)limits->max_texture_dim * 6;
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = on_exr_error;
    init.user_data = &s;
    init.read_fn = source_read;
    init.size_fn = source_size;
    /* The library's own bounds (checked while the header is parsed) are a
     * backstop at 4x elm's; elm's exact ones follow with a clear message. */
    init.max_image_width = max_w * 4 > INT_MAX ? INT_MAX : (int)(max_w * 4);
    init.max_image_height = max_h * 4 > INT_MAX ? INT_MAX : (int)(max_h * 4);
    init.max_tile_width = init.max_image_width;
    init.max_tile_height = init.max_image_height;
    init.flags = EXR_CONTEXT_FLAG_DISABLE_CHUNK_RECONSTRUCTION;

    exr_context_t ctx = NULL;
    elm_map *map = NULL;
    char **keys = NULL, **values = NULL;
    int32_t nattr = 0;
    elm_status st = ELM_OK;

    exr_result_t rv = exr_start_read(&ctx, path, &init);
    if (rv != EXR_ERR_SUCCESS) {
        if (s.io_errno) {
            elm_errorf(err, ELM_ERR_IO, "%s: %s", path, strerror(s.io_errno));
            st = ELM_ERR_IO;
        } else {
            elm_errorf(err, ELM_ERR_PARSE, "%s: invalid EXR: %s", path, state_msg(&s, rv));
            st = ELM_ERR_PARSE;
        }
        ctx = NULL;
        goto out;
    }
    int parts = 0;
    exr_storage_t storage = EXR_STORAGE_LAST_TYPE;
    if (exr_get_count(ctx, &parts) != EXR_ERR_SUCCESS || parts != 1 ||
        exr_get_storage(ctx, 0, &storage) != EXR_ERR_SUCCESS ||
        storage != EXR_STORAGE_SCANLINE) {
        elm_errorf(err, ELM_ERR_PARSE, "%s: not an ELM: expected one scanline image part", path);
        st = ELM_ERR_PARSE;
        goto out;
    }
    exr_attr_box2i_t dw;
    if ((rv = exr_get_data_window(ctx, 0, &dw)) != EXR_ERR_SUCCESS) {
        elm_errorf(err, ELM_ERR_PARSE, "%s: invalid EXR: %s", path, state_msg(&s, rv));
        st = ELM_ERR_PARSE;
        goto out;
    }
    int64_t w64 = (int64_t)dw.max.x - dw.min.x + 1;
    int64_t h64 = (int64_t)dw.max.y - dw.min.y + 1;
    if (w64 <= 0 || h64 <= 0) {
        elm_errorf(err, ELM_ERR_PARSE, "%s: invalid EXR: empty data window", path);
        st = ELM_ERR_PARSE;
        goto out;
    }
    if ((uint64_t)w64 > max_w || (uint64_t)h64 > max_h) {
        elm_errorf(err, ELM_ERR_LIMIT, "%s: image %lldx%lld exceeds the limit %llux%llu", path,
                   (long long)w64, (long long)h64, (unsigned long long)max_w,
                   (unsigned long long)max_h);
        st = ELM_ERR_LIMIT;
        goto out;
    }
    uint32_t w = (uint32_t)w64, h = (uint32_t)h64;
    uint64_t bytes = elm_meta_pixel_bytes(w, h);
    /* A map is one allocation of the apply: bounded by the memory budget
     * (4 GiB by default: a 16384^2 single map or a 4096^2 cube). */
    if (!bytes || bytes > limits->max_memory_bytes || bytes > SIZE_MAX) {
        elm_errorf(err, ELM_ERR_LIMIT, "%s: map %ux%u needs %llu bytes, over the memory limit of %llu", path,
                   (unsigned)w, (unsigned)h, (unsigned long long)bytes,
                   (unsigned long long)limits->max_memory_bytes);
        st = ELM_ERR_LIMIT;
        goto out;
    }

    const exr_attr_chlist_t *chl = NULL;
    if ((rv = exr_get_channels(ctx, 0, &chl)) != EXR_ERR_SUCCESS || !chl) {
        elm_errorf(err, ELM_ERR_PARSE, "%s: invalid EXR: no channel list", path);
        st = ELM_ERR_PARSE;
        goto out;
    }
    int have[KEY_WORDS] = {0};
    for (int c = 0; c < chl->num_channels; c++) {
        const exr_attr_chlist_entry_t *e = &chl->entries[c];
        int k = channel_index(e->name.str);
        if (k < 0)
            continue;
        if (e->pixel_type != EXR_PIXEL_HALF && e->pixel_type != EXR_PIXEL_FLOAT) {
            elm_errorf(err, ELM_ERR_PARSE, "%s: channel %s: unsupported pixel type (UINT)", path,
                       e->name.str);
            st = ELM_ERR_PARSE;
            goto out;
        }
        if (e->x_sampling != 1 || e->y_sampling != 1) {
            elm_errorf(err, ELM_ERR_PARSE, "%s: channel %s: subsampled channels are not supported",
                       path, e->name.str);
            st = ELM_ERR_PARSE;
            goto out;
        }
        have[k] = 1;
    }
    for (int k = 0; k < 4; k++)
        if (!have[k]) {
            elm_errorf(err, ELM_ERR_PARSE, "%s: not an ELM: channel %c missing", path, "RGBA"[k]);
            st = ELM_ERR_PARSE;
            goto out;
        }

    /* A layer is read when all three of its channels are there (a file
     * with only some of them is still a valid map without it), and when
     * it fits the memory budget beside RGBA and the layers before it
     * (else the map is read without it: RGB alone is a complete light
     * channel). */
    int with_layer[LAYER_COUNT];
    uint64_t held = bytes;
    for (int l = 0; l < LAYER_COUNT; l++) {
        with_layer[l] = have[4 + 3 * l] && have[5 + 3 * l] && have[6 + 3 * l] &&
                        bytes / 4 * 3 <= limits->max_memory_bytes - held && held + bytes / 4 * 3 <= SIZE_MAX;
        if (with_layer[l])
            held += bytes / 4 * 3;
    }
    map = calloc(1, sizeof *map);
    if (!map) {
        elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", path);
        st = ELM_ERR_OUT_OF_MEMORY;
        goto out;
    }
    map->width = w;
    map->height = h;

    /* Metadata: every elm: attribute as text, in file order. */
    if ((rv = exr_get_attribute_count(ctx, 0, &nattr)) != EXR_ERR_SUCCESS || nattr < 0)
        nattr = 0;
    keys = calloc((size_t)nattr + 1, sizeof *keys);
    values = calloc((size_t)nattr + 1, sizeof *values);
    if (!keys || !values) {
        elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory", path);
        st = ELM_ERR_OUT_OF_MEMORY;
        goto out;
    }
    size_t n = 0;
    for (int32_t i = 0; i < nattr; i++) {
        const exr_attribute_t *a = NULL;
        if (exr_get_attribute_by_index(ctx, 0, EXR_ATTR_LIST_FILE_ORDER, i, &a) !=
                EXR_ERR_SUCCESS || !a || !a->name || strncmp(a->name, "elm:", 4) != 0)
            continue;
        keys[n] = strdup(a->name);
        values[n] = attr_text(a);
        if (!keys[n] || !values[n]) {
            free(keys[n]);
            free(values[n]);
            keys[n] = values[n] = NULL;
            elm_errorf(err, ELM_ERR_PARSE, "%s: attribute %s: out of memory or too long", path,
                       a->name);
            st = ELM_ERR_PARSE;
            goto out;
        }
        n++;
    }
    st = elm_meta_parse(&(elm_meta_parse_desc){ .path = path, .keys = (const char *const *)keys,
                                                .values = (const char *const *)values, .count = n },
                        map, info, err);
    if (st != ELM_OK)
        goto out;

    int32_t chunks = 0, lpc = 0;
    if ((rv = exr_get_chunk_count(ctx, 0, &chunks)) != EXR_ERR_SUCCESS ||
        (rv = exr_get_scanlines_per_chunk(ctx, 0, &lpc)) != EXR_ERR_SUCCESS || lpc <= 0 ||
        chunks != (int32_t)((h64 + lpc - 1) / lpc)) {
        elm_errorf(err, ELM_ERR_PARSE, "%s: invalid EXR: bad chunk layout", path);
        st = ELM_ERR_PARSE;
        goto out;
    }
    if (header_only)
        goto out;       /* a map without pixels: the header was all */

    /* Pixels only once the header is known to be an ELM's: a small file
     * declaring a large image is refused before anything is decoded. */
    map->pixels = elm_big_alloc((size_t)bytes);
    int layers_ok = 1;
    for (int l = 0; l < LAYER_COUNT && map->pixels; l++)
        if (with_layer[l] && !(*layer_slot(map, l) = elm_big_alloc((size_t)(bytes / 4 * 3))))
            layers_ok = 0;
    if (!map->pixels || !layers_ok) {
        elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "%s: out of memory for %ux%u pixels", path, (unsigned)w,
                   (unsigned)h);
        st = ELM_ERR_OUT_OF_MEMORY;
        goto out;
    }

    {
        /* The chunk table is read once here; then the chunks are decoded on
         * up to elm_map_read_threads threads (decode_worker). */
        exr_chunk_info_t ci0;
        rv = exr_read_scanline_chunk_info(ctx, 0, dw.min.y, &ci0);
        decode_job job = { .ctx = ctx, .state = &s, .map = map, .w = w, .h64 = h64, .min_y = dw.min.y, .lpc = lpc,
                           .chunks = chunks, .fail_chunk = INT32_MAX, .rv = EXR_ERR_SUCCESS, .file_size = file_size,
                           .chl = chl };
        exr_compression_t comp = EXR_COMPRESSION_LAST_TYPE;
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
        job.own = zip_own() && exr_get_compression(ctx, 0, &comp) == EXR_ERR_SUCCESS &&
                  (comp == EXR_COMPRESSION_NONE || comp == EXR_COMPRESSION_ZIP || comp == EXR_COMPRESSION_ZIPS);
#endif
        for (int c = 0; job.own && c < chl->num_channels; c++) {
            const exr_attr_chlist_entry_t *e = &chl->entries[c];
            if (e->x_sampling != 1 || e->y_sampling != 1)
                job.own = 0;    /* OpenEXR's pipeline knows subsampled lines */
            job.line_bytes += (uint64_t)w * (e->pixel_type == EXR_PIXEL_HALF ? 2 : 4);
        }
        if (rv != EXR_ERR_SUCCESS) {
            job.fail_chunk = 0;
            job.rv = rv;
        } else {
            int threads = elm_threads_resolve(atomic_load(&read_threads));
            if (threads > chunks)
                threads = chunks;
            elm_parallel_run(threads, decode_worker, &job);
            tls_state = &s;
        }
        if (job.fail_chunk != INT32_MAX) {
            elm_errorf(err, s.io_errno ? ELM_ERR_IO : ELM_ERR_PARSE, "%s: corrupt or truncated EXR at scanline %d: %s", path,
                       dw.min.y + job.fail_chunk * lpc, job.fail_msg[0] ? job.fail_msg : state_msg(&s, job.rv));
            st = s.io_errno ? ELM_ERR_IO : ELM_ERR_PARSE;
            goto out;
        }
    }


out:
    if (ctx)
        exr_finish(&ctx);
    if (keys)
        for (int32_t i = 0; i <= nattr; i++)
            free(keys[i]);
    if (values)
        for (int32_t i = 0; i <= nattr; i++)
            free(values[i]);
    free(keys);
    free(values);
    if (st != ELM_OK && map) {
        elm_big_free(map->pixels);
        for (int l = 0; l < LAYER_COUNT; l++)
            elm_big_free(*layer_slot(map, l));
        free(map);
        map = NULL;
    }
    tls_state = NULL;
    state_fini(&s);
    *out_map = map;
    return st;
}

elm_status elm_exr_read(int fd, uint64_t file_size, const char *path,
                        const elm_limits *limits, elm_map **out_map,
                        elm_meta_info *info, elm_error *err)
{
    return exr_read(fd, file_size, path, limits, 0, out_map, info, err);
}

elm_status elm_exr_read_header(int fd, uint64_t file_size, const char *path, const elm_limits *limits,
                               elm_map **out_map, elm_meta_info *info, elm_error *err)
{
    return exr_read(fd, file_size, path, limits, 1, out_map, info, err);
}

/* ------------------------------------------------------------ peek */

static void copy_attr_string(exr_context_t ctx, const char *name, char *out, size_t out_size)
{
    const exr_attribute_t *a = NULL;
    out[0] = 0;
    if (exr_get_attribute_by_name(ctx, 0, name, &a) == EXR_ERR_SUCCESS && a && a->type == EXR_ATTR_STRING &&
        a->string && a->string->str) {
        size_t n = (size_t)a->string->length < out_size - 1 ? (size_t)a->string->length : out_size - 1;
        memcpy(out, a->string->str, n);
        out[n] = 0;
    }
}

elm_status elm_exr_peek(int fd, uint64_t file_size, elm_map_peek_info *info)
{
    exr_state s;
    state_init(&s);
    s.fd = fd;
    s.file_size = file_size;
    tls_state = &s;
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = on_exr_error;
    init.user_data = &s;
    init.read_fn = source_read;
    init.size_fn = source_size;
    init.flags = EXR_CONTEXT_FLAG_DISABLE_CHUNK_RECONSTRUCTION;
    exr_context_t ctx = NULL;
    elm_status st = ELM_ERR_PARSE;
    const exr_attr_chlist_t *chl = NULL;
    if (exr_start_read(&ctx, "peek", &init) == EXR_ERR_SUCCESS && exr_get_channels(ctx, 0, &chl) == EXR_ERR_SUCCESS &&
        chl) {
        info->format = ELM_FORMAT_DEFAULT;
        for (int c = 0; c < chl->num_channels; c++) {
            if (chl->entries[c].name.length == 1 && chl->entries[c].name.str[0] == 'R')
                info->format = chl->entries[c].pixel_type == EXR_PIXEL_FLOAT ? ELM_FORMAT_EXR_FLOAT : ELM_FORMAT_EXR;
            if (channel_index(chl->entries[c].name.str) >= 4 && (channel_index(chl->entries[c].name.str) - 4) % 3 == 0)
                info->layers |= 1 << ((channel_index(chl->entries[c].name.str) - 4) / 3);
        }
        char model[48], type[32];
        exr_attr_m44d_t v;
        if (exr_attr_get_m44d(ctx, 0, "elm:view", &v) == EXR_ERR_SUCCESS) {
            memcpy(info->view, v.m, sizeof info->view);
            info->have_reach = 1;
        }
        static const char *const amb[3] = { "elm:ambientR", "elm:ambientG", "elm:ambientB" };
        for (int k = 0; k < 3; k++)
            if (exr_attr_get_double(ctx, 0, amb[k], &info->ambient[k]) != EXR_ERR_SUCCESS)
                info->ambient[k] = 0;
        if (exr_attr_get_double(ctx, 0, "elm:range", &info->light_range) != EXR_ERR_SUCCESS)
            info->light_range = 0;
        copy_attr_string(ctx, "elm:lightType", type, sizeof type);
        info->directional = strcmp(type, "directional") == 0;
        copy_attr_string(ctx, "elm:inputDigest", info->digest, sizeof info->digest);
        copy_attr_string(ctx, "elm:software", info->software, sizeof info->software);
        copy_attr_string(ctx, "elm:model", model, sizeof model);
        int m = elm_model_from_name(model);
        info->model = m > 0 ? (elm_shading_model)m : ELM_MODEL_LAMBERT;
        st = ELM_OK;
    }
    if (ctx)
        exr_finish(&ctx);
    tls_state = NULL;
    state_fini(&s);
    return st;
}

/* ------------------------------------------------------------ images */

/* An OpenEXR image (not an ELM) held in memory, as linear RGBA floats
 * (top row first): one scanline part, channels R, G and B (HALF or FLOAT,
 * not subsampled), A when present (else 1); other channels are ignored. The
 * data window's size is checked against the limits before any pixel is
 * decoded: max_texture_dim per side, elm_texture_float_cost against
 * max_texture_bytes. Messages have no file name (the caller adds it). */
elm_status elm_exr_image_decode(const void *data, size_t size, const elm_limits *limits, uint32_t *out_w,
                                uint32_t *out_h, float **out_rgba, elm_error *err)
{
    *out_rgba = NULL;
    *out_w = *out_h = 0;
    exr_state s;
    state_init(&s);
    s.rbuf = data;
    s.file_size = size;
    tls_state = &s;
    const uint64_t max_dim = limits->max_texture_dim;
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = on_exr_error;
    init.user_data = &s;
    init.read_fn = source_read;
    init.size_fn = source_size;
    init.max_image_width = max_dim * 4 > INT_MAX ? INT_MAX : (int)(max_dim * 4);
    init.max_image_height = init.max_image_width;
    init.max_tile_width = init.max_image_width;
    init.max_tile_height = init.max_image_height;
    init.flags = EXR_CONTEXT_FLAG_DISABLE_CHUNK_RECONSTRUCTION;
    exr_context_t ctx = NULL;
    elm_map fake;
    memset(&fake, 0, sizeof fake);
    elm_status st = ELM_ERR_PARSE;
    exr_result_t rv = exr_start_read(&ctx, "image", &init);
    if (rv != EXR_ERR_SUCCESS) {
        elm_errorf(err, ELM_ERR_PARSE, "invalid EXR: %s", state_msg(&s, rv));
        ctx = NULL;
        goto out;
    }
    int parts = 0;
    exr_storage_t storage = EXR_STORAGE_LAST_TYPE;
    if (exr_get_count(ctx, &parts) != EXR_ERR_SUCCESS || parts != 1 ||
        exr_get_storage(ctx, 0, &storage) != EXR_ERR_SUCCESS || storage != EXR_STORAGE_SCANLINE) {
        elm_errorf(err, ELM_ERR_UNSUPPORTED, "unsupported EXR: elm reads one scanline image part (not tiled, deep or multi-part)");
        st = ELM_ERR_UNSUPPORTED;
        goto out;
    }
    exr_attr_box2i_t dw;
    if ((rv = exr_get_data_window(ctx, 0, &dw)) != EXR_ERR_SUCCESS) {
        elm_errorf(err, ELM_ERR_PARSE, "invalid EXR: %s", state_msg(&s, rv));
        goto out;
    }
    int64_t w64 = (int64_t)dw.max.x - dw.min.x + 1, h64 = (int64_t)dw.max.y - dw.min.y + 1;
    if (w64 <= 0 || h64 <= 0) {
        elm_errorf(err, ELM_ERR_PARSE, "invalid EXR: empty data window");
        goto out;
    }
    if ((uint64_t)w64 > max_dim || (uint64_t)h64 > max_dim) {
        elm_errorf(err, ELM_ERR_LIMIT, "image is %lldx%lld, over the limit of %llu pixels per side", (long long)w64,
                   (long long)h64, (unsigned long long)max_dim);
        st = ELM_ERR_LIMIT;
        goto out;
    }
    uint32_t w = (uint32_t)w64, h = (uint32_t)h64;
    uint64_t cost = elm_texture_float_cost(w, h);
    if (cost > limits->max_texture_bytes || cost > limits->max_memory_bytes) {
        int tex = cost > limits->max_texture_bytes;
        elm_errorf(err, ELM_ERR_LIMIT, "image is %ux%u: as float RGBA with its OpenGL copy it needs %llu bytes, over the "
                   "%s of %llu bytes (--limit %s)", w, h, (unsigned long long)cost,
                   tex ? "texture budget" : "memory budget", (unsigned long long)(tex ? limits->max_texture_bytes :
                   limits->max_memory_bytes), tex ? "texture-bytes" : "memory-bytes");
        st = ELM_ERR_LIMIT;
        goto out;
    }
    const exr_attr_chlist_t *chl = NULL;
    if ((rv = exr_get_channels(ctx, 0, &chl)) != EXR_ERR_SUCCESS || !chl) {
        elm_errorf(err, ELM_ERR_PARSE, "invalid EXR: no channel list");
        goto out;
    }
    int have[4] = { 0, 0, 0, 0 };
    for (int c = 0; c < chl->num_channels; c++) {
        const exr_attr_chlist_entry_t *e = &chl->entries[c];
        int k = channel_index(e->name.str);
        if (k < 0 || k > 3)
            continue;
        if (e->pixel_type != EXR_PIXEL_HALF && e->pixel_type != EXR_PIXEL_FLOAT) {
            elm_errorf(err, ELM_ERR_PARSE, "channel %s: unsupported pixel type (UINT): colours must be HALF or FLOAT",
                       e->name.str);
            goto out;
        }
        if (e->x_sampling != 1 || e->y_sampling != 1) {
            elm_errorf(err, ELM_ERR_PARSE, "channel %s: subsampled channels are not supported", e->name.str);
            goto out;
        }
        have[k] = 1;
    }
    for (int k = 0; k < 3; k++)
        if (!have[k]) {
            elm_errorf(err, ELM_ERR_PARSE, "channel %c missing: elm reads RGB images", "RGB"[k]);
            goto out;
        }
    fake.width = w;
    fake.height = h;
    fake.pixels = malloc((size_t)w * h * 4 * sizeof(float));
    if (!fake.pixels) {
        elm_errorf(err, ELM_ERR_OUT_OF_MEMORY, "out of memory for %ux%u pixels", w, h);
        st = ELM_ERR_OUT_OF_MEMORY;
        goto out;
    }
    for (size_t i = 0; i < (size_t)w * h; i++) {
        fake.pixels[4 * i] = fake.pixels[4 * i + 1] = fake.pixels[4 * i + 2] = 0.0f;
        fake.pixels[4 * i + 3] = 1.0f;
    }
    int32_t chunks = 0, lpc = 0;
    if ((rv = exr_get_chunk_count(ctx, 0, &chunks)) != EXR_ERR_SUCCESS ||
        (rv = exr_get_scanlines_per_chunk(ctx, 0, &lpc)) != EXR_ERR_SUCCESS || lpc <= 0 ||
        chunks != (int32_t)((h64 + lpc - 1) / lpc)) {
        elm_errorf(err, ELM_ERR_PARSE, "invalid EXR: bad chunk layout");
        goto out;
    }
    {
        exr_chunk_info_t ci0;
        rv = exr_read_scanline_chunk_info(ctx, 0, dw.min.y, &ci0);
        decode_job job = { .ctx = ctx, .state = &s, .map = &fake, .w = w, .h64 = h64, .min_y = dw.min.y, .lpc = lpc,
                           .chunks = chunks, .fail_chunk = INT32_MAX, .rv = EXR_ERR_SUCCESS };   /* own = 0: OpenEXR decodes */
        if (rv != EXR_ERR_SUCCESS) {
            job.fail_chunk = 0;
            job.rv = rv;
        } else {
            decode_worker(&job);
            tls_state = &s;
        }
        if (job.fail_chunk != INT32_MAX) {
            elm_errorf(err, ELM_ERR_PARSE, "corrupt or truncated EXR at scanline %d: %s", dw.min.y + job.fail_chunk * lpc,
                       job.fail_msg[0] ? job.fail_msg : state_msg(&s, job.rv));
            goto out;
        }
    }
    for (size_t i = 0; i < (size_t)w * h * 4; i++)
        if (!isfinite(fake.pixels[i])) {
            elm_errorf(err, ELM_ERR_PARSE, "pixel (%zu, %zu) is not finite (NaN or infinite)", i / 4 % w, i / 4 / w);
            goto out;
        }
    *out_w = w;
    *out_h = h;
    *out_rgba = fake.pixels;
    fake.pixels = NULL;
    st = ELM_OK;
out:
    if (ctx)
        exr_finish(&ctx);
    free(fake.pixels);
    tls_state = NULL;
    state_fini(&s);
    return st;
}
