/*
 * frame.c - camera images (elm-apply's output) and 8-bit gray masks.
 *
 * EXR: one scanline part, R G B A FLOAT (linear radiance, A = coverage),
 *   ZIP, with the camera as the standard attributes worldToCamera and
 *   worldToNDC (m44f, elm's column-major arrays in order: a reader using
 *   Imath's row-vector convention sees the same transform, see meta.c) and
 *   chromaticities, plus elm:camera, elm:units, elm:software. Chunks are
 *   compressed in parallel (each worker owns an encode pipeline, the
 *   compressed bytes are kept and written in file order by the calling
 *   thread), into memory, then written to the descriptor in order, so any
 *   descriptor works and the bytes never depend on the thread count.
 * PNG: written here with zlib (no OpenImageIO needed): RGB 8 or 16 bit
 *   with an sRGB chunk, v = round(oetf(clamp(c * 2^EV, 0, 1)) * max)
 *   (NaN -> 0), opaque; masks as 8-bit grayscale. Rows are filtered with
 *   the usual minimum-sum-of-absolute-differences heuristic, zlib level
 *   fixed: the bytes are a function of the pixels and the text.
 * Neither writer stores a time stamp.
 */
#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <openexr.h>
#include <zlib.h>

#include "meta.h"

#define FRAME_ZIP_LEVEL 4
#define FRAME_PNG_LEVEL 6
#define IDAT_MAX (256u * 1024u)

/* ------------------------------------------------------------ EXR */

typedef struct fx_state {
    pthread_mutex_t lock;
    char msg[256];
    int have_msg;
    int oom;
    uint8_t *buf;
    size_t size, cap;
} fx_state;

static _Thread_local fx_state *fx_tls;

static void fx_on_error(exr_const_context_t ctxt, exr_result_t code, const char *msg)
{
    (void)ctxt;
    fx_state *s = fx_tls;
    if (!s)
        return;
    pthread_mutex_lock(&s->lock);
    if (!s->have_msg) {
        snprintf(s->msg, sizeof s->msg, "%s", msg ? msg : exr_get_default_error_message(code));
        s->have_msg = 1;
    }
    pthread_mutex_unlock(&s->lock);
}

static const char *fx_msg(fx_state *s, exr_result_t rv)
{
    return s->have_msg ? s->msg : exr_get_default_error_message(rv);
}

static int64_t fx_write(exr_const_context_t ctxt, void *user, const void *buffer, uint64_t sz,
                        uint64_t offset, exr_stream_error_func_ptr_t error_cb)
{
    (void)ctxt;
    (void)error_cb;
    fx_state *s = user;
    if (offset > SIZE_MAX - sz) {
        s->oom = 1;
        return -1;
    }
    size_t end = (size_t)(offset + sz);
    if (end > s->cap) {
        size_t cap = s->cap ? s->cap : 65536;
        while (cap < end)
            cap = cap > SIZE_MAX / 2 ? end : cap * 2;
        uint8_t *nb = realloc(s->buf, cap);
        if (!nb) {
            s->oom = 1;
            return -1;
        }
        s->buf = nb;
        s->cap = cap;
    }
    if (offset > s->size)
        memset(s->buf + s->size, 0, (size_t)offset - s->size);
    memcpy(s->buf + offset, buffer, (size_t)sz);
    if (end > s->size)
        s->size = end;
    return (int64_t)sz;
}

typedef struct fx_chunk {
    void *data;
    uint64_t size;
    int32_t start_y;
} fx_chunk;

typedef struct fx_job {
    exr_const_context_t ctx;
    const float *pixels;
    uint32_t width;
    int chunk_count;
    const exr_chunk_info_t *cinfo;
    fx_chunk *out;
    atomic_int next, failed;
    fx_state *state;
    exr_result_t rv;
} fx_job;

static exr_result_t fx_keep(exr_encode_pipeline_t *pipe)
{
    fx_chunk *o = pipe->encoding_user_data;
    if (!pipe->compressed_buffer || !pipe->compressed_bytes)
        return EXR_ERR_INVALID_ARGUMENT;
    o->data = malloc((size_t)pipe->compressed_bytes);
    if (!o->data)
        return EXR_ERR_OUT_OF_MEMORY;
    memcpy(o->data, pipe->compressed_buffer, (size_t)pipe->compressed_bytes);
    o->size = pipe->compressed_bytes;
    return EXR_ERR_SUCCESS;
}

static void fx_fail(fx_job *job, exr_result_t rv)
{
    pthread_mutex_lock(&job->state->lock);
    if (job->rv == EXR_ERR_SUCCESS)
        job->rv = rv;
    pthread_mutex_unlock(&job->state->lock);
    atomic_store(&job->failed, 1);
}

static int fx_channel(const char *name)
{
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

static void *fx_worker(void *arg)
{
    fx_job *job = arg;
    fx_tls = job->state;
    exr_encode_pipeline_t pipe;
    memset(&pipe, 0, sizeof pipe);
    int started = 0;
    for (;;) {
        if (atomic_load(&job->failed))
            break;
        int i = atomic_fetch_add(&job->next, 1);
        if (i >= job->chunk_count)
            break;
        const exr_chunk_info_t *ci = &job->cinfo[i];
        exr_result_t rv = started ? exr_encoding_update(job->ctx, 0, ci, &pipe)
                                  : exr_encoding_initialize(job->ctx, 0, ci, &pipe);
        if (rv != EXR_ERR_SUCCESS) {
            fx_fail(job, rv);
            break;
        }
        const float *rows = job->pixels + (size_t)ci->start_y * job->width * 4;
        int bad = 0;
        for (int c = 0; c < pipe.channel_count; c++) {
            exr_coding_channel_info_t *ch = &pipe.channels[c];
            int k = fx_channel(ch->channel_name);
            if (k < 0) {
                bad = 1;
                break;
            }
            ch->encode_from_ptr = (const uint8_t *)(rows + k);
            ch->user_data_type = EXR_PIXEL_FLOAT;
            ch->user_bytes_per_element = 4;
            ch->user_pixel_stride = 16;
            ch->user_line_stride = (int32_t)(job->width * 16);
        }
        if (bad) {
            fx_fail(job, EXR_ERR_INVALID_ARGUMENT);
            break;
        }
        if (!started) {
            started = 1;
            rv = exr_encoding_choose_default_routines(job->ctx, 0, &pipe);
            if (rv != EXR_ERR_SUCCESS) {
                fx_fail(job, rv);
                break;
            }
            pipe.yield_until_ready_fn = NULL;
            pipe.write_fn = fx_keep;
        }
        pipe.encoding_user_data = &job->out[i];
        job->out[i].start_y = ci->start_y;
        rv = exr_encoding_run(job->ctx, 0, &pipe);
        if (rv != EXR_ERR_SUCCESS) {
            fx_fail(job, rv);
            break;
        }
    }
    if (started || pipe.channels)
        exr_encoding_destroy(job->ctx, &pipe);
    return NULL;
}

static elm_status fx_err(fx_state *s, exr_result_t rv, const char *what, char *err, size_t err_size)
{
    if (s->oom || rv == EXR_ERR_OUT_OF_MEMORY) {
        snprintf(err, err_size, "EXR: %s: out of memory", what);
        return ELM_ERR_OUT_OF_MEMORY;
    }
    snprintf(err, err_size, "EXR: %s: %s", what, fx_msg(s, rv));
    return ELM_ERR_IO;
}

static elm_status frame_exr(int fd, const elm_frame_desc *d, char *err, size_t err_size)
{
    fx_state s;
    memset(&s, 0, sizeof s);
    pthread_mutex_init(&s.lock, NULL);
    fx_tls = &s;
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = fx_on_error;
    init.user_data = &s;
    init.write_fn = fx_write;
    init.zip_level = FRAME_ZIP_LEVEL;
    exr_context_t ctx = NULL;
    exr_chunk_info_t *cinfo = NULL;
    fx_chunk *out = NULL;
    pthread_t *tids = NULL;
    int chunk_count = 0, part = 0;
    elm_status st = ELM_OK;
    exr_result_t rv = exr_start_write(&ctx, "frame.exr", EXR_WRITE_FILE_DIRECTLY, &init);
    if (rv != EXR_ERR_SUCCESS) {
        ctx = NULL;
        st = fx_err(&s, rv, "cannot start writing", err, err_size);
        goto out;
    }
    if ((rv = exr_add_part(ctx, NULL, EXR_STORAGE_SCANLINE, &part)) != EXR_ERR_SUCCESS ||
        (rv = exr_initialize_required_attr_simple(ctx, part, (int32_t)d->width, (int32_t)d->height,
                                                  EXR_COMPRESSION_ZIP)) != EXR_ERR_SUCCESS ||
        (rv = exr_set_zip_compression_level(ctx, part, FRAME_ZIP_LEVEL)) != EXR_ERR_SUCCESS) {
        st = fx_err(&s, rv, "cannot define the image", err, err_size);
        goto out;
    }
    static const char *const names[4] = { "R", "G", "B", "A" };
    for (int c = 0; c < 4; c++) {
        rv = exr_add_channel(ctx, part, names[c], EXR_PIXEL_FLOAT,
                             c < 3 ? EXR_PERCEPTUALLY_LOGARITHMIC : EXR_PERCEPTUALLY_LINEAR, 1, 1);
        if (rv != EXR_ERR_SUCCESS) {
            st = fx_err(&s, rv, "cannot add a channel", err, err_size);
            goto out;
        }
    }
    {
        exr_attr_m44f_t m;
        if (d->world_to_camera) {
            for (int k = 0; k < 16; k++)
                m.m[k] = (float)d->world_to_camera[k];
            rv = exr_attr_set_m44f(ctx, part, "worldToCamera", &m);
        }
        if (rv == EXR_ERR_SUCCESS && d->world_to_ndc) {
            for (int k = 0; k < 16; k++)
                m.m[k] = (float)d->world_to_ndc[k];
            rv = exr_attr_set_m44f(ctx, part, "worldToNDC", &m);
        }
        exr_attr_chromaticities_t ch = { 0.64f, 0.33f, 0.30f, 0.60f, 0.15f, 0.06f, 0.3127f, 0.3290f };
        if (rv == EXR_ERR_SUCCESS)
            rv = exr_attr_set_chromaticities(ctx, part, "chromaticities", &ch);
        if (rv == EXR_ERR_SUCCESS && d->camera_name)
            rv = exr_attr_set_string(ctx, part, "elm:camera", d->camera_name);
        if (rv == EXR_ERR_SUCCESS)
            rv = exr_attr_set_string(ctx, part, "elm:units",
                                     "radiance, cd/m^2 per glTF photometric units; A = coverage");
        if (rv == EXR_ERR_SUCCESS && d->software)
            rv = exr_attr_set_string(ctx, part, "elm:software", d->software);
        if (rv != EXR_ERR_SUCCESS) {
            st = fx_err(&s, rv, "cannot set an attribute", err, err_size);
            goto out;
        }
    }
    if ((rv = exr_write_header(ctx)) != EXR_ERR_SUCCESS) {
        st = fx_err(&s, rv, "cannot write the header", err, err_size);
        goto out;
    }
    int32_t lpc = 0;
    if ((rv = exr_get_chunk_count(ctx, part, &chunk_count)) != EXR_ERR_SUCCESS ||
        (rv = exr_get_scanlines_per_chunk(ctx, part, &lpc)) != EXR_ERR_SUCCESS || chunk_count <= 0 ||
        lpc <= 0) {
        st = fx_err(&s, rv ? rv : EXR_ERR_UNKNOWN, "cannot count chunks", err, err_size);
        goto out;
    }
    cinfo = calloc((size_t)chunk_count, sizeof *cinfo);
    out = calloc((size_t)chunk_count, sizeof *out);
    if (!cinfo || !out) {
        s.oom = 1;
        st = fx_err(&s, EXR_ERR_OUT_OF_MEMORY, "chunks", err, err_size);
        goto out;
    }
    for (int i = 0; i < chunk_count; i++)
        if ((rv = exr_write_scanline_chunk_info(ctx, part, i * lpc, &cinfo[i])) != EXR_ERR_SUCCESS) {
            st = fx_err(&s, rv, "cannot prepare a chunk", err, err_size);
            goto out;
        }
    {
        fx_job job;
        memset(&job, 0, sizeof job);
        job.ctx = ctx;
        job.pixels = d->pixels;
        job.width = d->width;
        job.chunk_count = chunk_count;
        job.cinfo = cinfo;
        job.out = out;
        atomic_init(&job.next, 0);
        atomic_init(&job.failed, 0);
        job.state = &s;
        int threads = d->threads > 0 ? d->threads : 1;
        if (threads > 64)
            threads = 64;
        if (threads > chunk_count)
            threads = chunk_count;
        int started = 0;
        if (threads > 1 && (tids = calloc((size_t)threads - 1, sizeof *tids)) != NULL)
            for (; started < threads - 1; started++)
                if (pthread_create(&tids[started], NULL, fx_worker, &job) != 0)
                    break;
        fx_worker(&job);
        for (int t = 0; t < started; t++)
            pthread_join(tids[t], NULL);
        fx_tls = &s;
        if (atomic_load(&job.failed)) {
            st = fx_err(&s, job.rv, "cannot compress a chunk", err, err_size);
            goto out;
        }
    }
    for (int i = 0; i < chunk_count; i++) {
        rv = exr_write_scanline_chunk(ctx, part, out[i].start_y, out[i].data, out[i].size);
        free(out[i].data);
        out[i].data = NULL;
        if (rv != EXR_ERR_SUCCESS) {
            st = fx_err(&s, rv, "cannot write a chunk", err, err_size);
            goto out;
        }
    }
out:
    if (ctx) {
        rv = exr_finish(&ctx);
        if (st == ELM_OK && (rv != EXR_ERR_SUCCESS || s.oom))
            st = fx_err(&s, rv, "cannot finish the file", err, err_size);
    }
    if (out)
        for (int i = 0; i < chunk_count; i++)
            free(out[i].data);
    free(out);
    free(cinfo);
    free(tids);
    fx_tls = NULL;
    if (st == ELM_OK) {
        int e = elm_write_all(fd, s.buf, s.size);
        if (e) {
            snprintf(err, err_size, "cannot write EXR: %s", strerror(e));
            st = ELM_ERR_IO;
        }
    }
    free(s.buf);
    pthread_mutex_destroy(&s.lock);
    return st;
}

/* ------------------------------------------------------------ PNG */

typedef struct png_out {
    int fd;
    int error;              /* errno of the first failure */
    uint8_t *chunk;         /* IDAT being filled: 8 header bytes + data */
    size_t fill;
} png_out;

static void put32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v >> 24);
    p[1] = (uint8_t)(v >> 16);
    p[2] = (uint8_t)(v >> 8);
    p[3] = (uint8_t)v;
}

static void png_chunk(png_out *o, const char type[4], const uint8_t *data, size_t len)
{
    if (o->error)
        return;
    uint8_t head[8], tail[4];
    put32(head, (uint32_t)len);
    memcpy(head + 4, type, 4);
    uLong crc = crc32(0L, head + 4, 4);
    if (len)
        crc = crc32(crc, data, (uInt)len);
    put32(tail, (uint32_t)crc);
    int e = elm_write_all(o->fd, head, 8);
    if (!e && len)
        e = elm_write_all(o->fd, data, len);
    if (!e)
        e = elm_write_all(o->fd, tail, 4);
    if (e)
        o->error = e;
}

static int is_ascii(const char *s)
{
    for (; *s; s++)
        if ((unsigned char)*s >= 0x80)
            return 0;
    return 1;
}

static void png_text(png_out *o, const char *key, const char *value)
{
    size_t kl = strlen(key), vl = strlen(value);
    if (!kl || kl > 79)
        return;
    int latin = is_ascii(value);
    size_t len = kl + 1 + (latin ? 0 : 4) + vl;
    uint8_t *b = malloc(len);
    if (!b) {
        o->error = ENOMEM;
        return;
    }
    memcpy(b, key, kl);
    b[kl] = 0;
    size_t at = kl + 1;
    if (!latin) {
        /* iTXt: uncompressed, no language, no translated keyword */
        b[at++] = 0;
        b[at++] = 0;
        b[at++] = 0;
        b[at++] = 0;
    }
    memcpy(b + at, value, vl);
    png_chunk(o, latin ? "tEXt" : "iTXt", b, len);
    free(b);
}

/* Row filters 0..4 of PNG; bpp = bytes per complete pixel. */
static uint8_t paeth(int a, int b, int c)
{
    int p = a + b - c, pa = abs(p - a), pb = abs(p - b), pc = abs(p - c);
    return (uint8_t)(pa <= pb && pa <= pc ? a : pb <= pc ? b : c);
}

static void filter_row(int type, const uint8_t *cur, const uint8_t *prev, size_t n, size_t bpp, uint8_t *out)
{
    for (size_t i = 0; i < n; i++) {
        int a = i >= bpp ? cur[i - bpp] : 0, b = prev ? prev[i] : 0, c = (prev && i >= bpp) ? prev[i - bpp] : 0;
        int v = cur[i];
        switch (type) {
        case 1: v -= a; break;
        case 2: v -= b; break;
        case 3: v -= (a + b) / 2; break;
        case 4: v -= paeth(a, b, c); break;
        default: break;
        }
        out[i] = (uint8_t)v;
    }
}

static uint64_t filter_cost(const uint8_t *f, size_t n)
{
    uint64_t s = 0;
    for (size_t i = 0; i < n; i++)
        s += f[i] < 128 ? f[i] : 256 - f[i];
    return s;
}

static void idat_flush(png_out *o)
{
    if (o->fill) {
        png_chunk(o, "IDAT", o->chunk, o->fill);
        o->fill = 0;
    }
}

/* Writes a whole PNG of h rows of rowbytes bytes each, produced row by row
 * by get_row (into buf). */
typedef void (*row_fn)(void *user, uint32_t y, uint8_t *buf);

static elm_status png_write(int fd, uint32_t w, uint32_t h, int bits, int color_type, int channels,
                            row_fn get_row, void *user, int srgb, const char *const *keys,
                            const char *const *values, size_t text_count, char *err, size_t err_size)
{
    size_t bpp = (size_t)channels * (size_t)(bits / 8);
    size_t rowbytes = (size_t)w * bpp;
    png_out o = { fd, 0, NULL, 0 };
    uint8_t *cur = malloc(rowbytes), *prev = malloc(rowbytes), *cand = malloc(rowbytes + 1),
            *best = malloc(rowbytes + 1);
    o.chunk = malloc(IDAT_MAX);
    z_stream z;
    memset(&z, 0, sizeof z);
    int zok = 0;
    elm_status st = ELM_OK;
    if (!cur || !prev || !cand || !best || !o.chunk) {
        snprintf(err, err_size, "PNG: out of memory");
        st = ELM_ERR_OUT_OF_MEMORY;
        goto done;
    }
    if (deflateInit2(&z, FRAME_PNG_LEVEL, Z_DEFLATED, 15, 8, Z_DEFAULT_STRATEGY) != Z_OK) {
        snprintf(err, err_size, "PNG: zlib initialisation failed");
        st = ELM_ERR_OUT_OF_MEMORY;
        goto done;
    }
    zok = 1;
    static const uint8_t sig[8] = { 0x89, 'P', 'N', 'G', 0x0d, 0x0a, 0x1a, 0x0a };
    int e = elm_write_all(fd, sig, sizeof sig);
    if (e)
        o.error = e;
    uint8_t ihdr[13];
    put32(ihdr, w);
    put32(ihdr + 4, h);
    ihdr[8] = (uint8_t)bits;
    ihdr[9] = (uint8_t)color_type;
    ihdr[10] = ihdr[11] = ihdr[12] = 0;
    png_chunk(&o, "IHDR", ihdr, sizeof ihdr);
    if (srgb) {
        const uint8_t intent = 0;   /* perceptual */
        png_chunk(&o, "sRGB", &intent, 1);
    }
    for (size_t k = 0; k < text_count; k++)
        if (keys[k] && values[k])
            png_text(&o, keys[k], values[k]);
    for (uint32_t y = 0; y < h && !o.error; y++) {
        get_row(user, y, cur);
        uint64_t best_cost = UINT64_MAX;
        for (int t = 0; t < 5; t++) {
            cand[0] = (uint8_t)t;
            filter_row(t, cur, y ? prev : NULL, rowbytes, bpp, cand + 1);
            uint64_t c = filter_cost(cand + 1, rowbytes);
            if (c < best_cost) {
                best_cost = c;
                memcpy(best, cand, rowbytes + 1);
            }
        }
        z.next_in = best;
        z.avail_in = (uInt)(rowbytes + 1);
        int flush = y + 1 == h ? Z_FINISH : Z_NO_FLUSH;
        for (;;) {
            z.next_out = o.chunk + o.fill;
            z.avail_out = (uInt)(IDAT_MAX - o.fill);
            int zr = deflate(&z, flush);
            o.fill = IDAT_MAX - z.avail_out;
            if (zr == Z_STREAM_ERROR) {
                snprintf(err, err_size, "PNG: zlib error");
                st = ELM_ERR_IO;
                goto done;
            }
            if (o.fill == IDAT_MAX)
                idat_flush(&o);
            if (flush == Z_FINISH ? zr == Z_STREAM_END : (z.avail_in == 0 && z.avail_out != 0))
                break;
        }
        uint8_t *t = prev;
        prev = cur;
        cur = t;
    }
    idat_flush(&o);
    png_chunk(&o, "IEND", NULL, 0);
    if (o.error) {
        snprintf(err, err_size, "cannot write PNG: %s", strerror(o.error));
        st = o.error == ENOMEM ? ELM_ERR_OUT_OF_MEMORY : ELM_ERR_IO;
    }
done:
    if (zok)
        deflateEnd(&z);
    free(cur);
    free(prev);
    free(cand);
    free(best);
    free(o.chunk);
    return st;
}

typedef struct frame_rows {
    const elm_frame_desc *d;
    double scale;
    int bits;
} frame_rows;

static void frame_row(void *user, uint32_t y, uint8_t *buf)
{
    const frame_rows *fr = user;
    const float *src = fr->d->pixels + (size_t)y * fr->d->width * 4;
    const double maxv = fr->bits == 16 ? 65535.0 : 255.0;
    for (uint32_t x = 0; x < fr->d->width; x++)
        for (int c = 0; c < 3; c++) {
            double v = (double)src[4 * x + (uint32_t)c] * fr->scale;
            uint32_t q;
            if (!(v > 0.0))
                q = 0;
            else if (!(v < 1.0))
                q = (uint32_t)maxv;
            else
                q = (uint32_t)(elm_srgb_oetf(v) * maxv + 0.5);
            if (fr->bits == 16) {
                buf[(3 * x + (uint32_t)c) * 2] = (uint8_t)(q >> 8);
                buf[(3 * x + (uint32_t)c) * 2 + 1] = (uint8_t)q;
            } else {
                buf[3 * x + (uint32_t)c] = (uint8_t)q;
            }
        }
}

static void fmt_matrix(const double *m, char *buf, size_t size)
{
    size_t used = 0;
    buf[0] = '\0';
    for (int k = 0; k < 16 && used < size; k++) {
        int n = snprintf(buf + used, size - used, k ? " %.17g" : "%.17g", m[k]);
        if (n < 0)
            break;
        used += (size_t)n;
    }
}

static elm_status frame_png(int fd, const elm_frame_desc *d, int bits, char *err, size_t err_size)
{
    frame_rows fr = { d, pow(2.0, d->exposure), bits };
    if (!isfinite(fr.scale)) {
        snprintf(err, err_size, "PNG: exposure %g is out of range", d->exposure);
        return ELM_ERR_INVALID_ARGUMENT;
    }
    char wtc[512], wtn[512], ev[64];
    const char *keys[6], *values[6];
    size_t n = 0;
    if (d->software) { keys[n] = "Software"; values[n++] = d->software; }
    if (d->camera_name) { keys[n] = "elm:camera"; values[n++] = d->camera_name; }
    if (d->world_to_camera) {
        fmt_matrix(d->world_to_camera, wtc, sizeof wtc);
        keys[n] = "elm:worldToCamera"; values[n++] = wtc;
    }
    if (d->world_to_ndc) {
        fmt_matrix(d->world_to_ndc, wtn, sizeof wtn);
        keys[n] = "elm:worldToNDC"; values[n++] = wtn;
    }
    snprintf(ev, sizeof ev, "%.17g", d->exposure);
    keys[n] = "elm:exposure"; values[n++] = ev;
    return png_write(fd, d->width, d->height, bits, 2, 3, frame_row, &fr, 1, keys, values, n, err, err_size);
}

elm_status elm_frame_write_fd(int fd, const elm_frame_desc *desc, char *err, size_t err_size)
{
    char scratch[8];
    if (!err || !err_size) {
        err = scratch;
        err_size = sizeof scratch;
    }
    err[0] = '\0';
    if (fd < 0 || !desc || !desc->pixels || !desc->width || !desc->height ||
        desc->width > 0x7fffffffu / 16 || desc->height > 0x7fffffffu) {
        snprintf(err, err_size, "elm_frame_write_fd: invalid arguments");
        return ELM_ERR_INVALID_ARGUMENT;
    }
    switch (desc->format) {
    case ELM_FRAME_DEFAULT:
    case ELM_FRAME_EXR:
        return frame_exr(fd, desc, err, err_size);
    case ELM_FRAME_PNG8:
        return frame_png(fd, desc, 8, err, err_size);
    case ELM_FRAME_PNG16:
        return frame_png(fd, desc, 16, err, err_size);
    default:
        snprintf(err, err_size, "unknown image format %d", (int)desc->format);
        return ELM_ERR_INVALID_ARGUMENT;
    }
}

typedef struct gray_rows {
    const uint8_t *px;
    uint32_t w;
} gray_rows;

static void gray_row(void *user, uint32_t y, uint8_t *buf)
{
    const gray_rows *g = user;
    memcpy(buf, g->px + (size_t)y * g->w, g->w);
}

elm_status elm_gray_png_write_fd(int fd, const uint8_t *pixels, uint32_t width, uint32_t height,
                                 const char *const *keys, const char *const *values, size_t text_count,
                                 char *err, size_t err_size)
{
    char scratch[8];
    if (!err || !err_size) {
        err = scratch;
        err_size = sizeof scratch;
    }
    err[0] = '\0';
    if (fd < 0 || !pixels || !width || !height || width > 0x7fffffffu || height > 0x7fffffffu ||
        (text_count && (!keys || !values))) {
        snprintf(err, err_size, "elm_gray_png_write_fd: invalid arguments");
        return ELM_ERR_INVALID_ARGUMENT;
    }
    gray_rows g = { pixels, width };
    return png_write(fd, width, height, 8, 0, 1, gray_row, &g, 0, keys, values, text_count, err, err_size);
}
