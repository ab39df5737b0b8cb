/* internal.h - what core/ files share and the public header does not show. */
#ifndef ELM_INTERNAL_H
#define ELM_INTERNAL_H
#include "elm.h"

/* Grows out_min/out_max by the eight corners of the local box under m. */
void elm_box_transform(const double m[16], const float bmin[3], const float bmax[3],
                       double out_min[3], double out_max[3]);

/* Writes printf-style text to the log at level (0 error .. 3 verbose). */
void elm_logf(const elm_log *log, int level, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* Runs fn(arg) on threads threads at once (at most ELM_PARALLEL_MAX; the
 * calling thread is one of them) and returns when all have returned;
 * fewer start if the system refuses threads. fn must take its units of
 * work from arg itself (an atomic counter), so that the result does not
 * depend on how many ran. Returns the number that ran (parallel.c). */
#define ELM_PARALLEL_MAX 256
int elm_parallel_run(int threads, void *(*fn)(void *), void *arg);

/* Large buffers (mem.c): 4 MiB or more are mapped 2 MiB-aligned with
 * MADV_HUGEPAGE and the last few freed are reused; smaller ones are malloc'ed.
 * Uninitialised, like malloc. elm_big_free also frees malloc'ed blocks;
 * elm_big_trim unmaps the kept spares. elm_big_calloc: zeroed, like calloc
 * (a fresh mapping is zero already; only a reused one is cleared). */
void *elm_big_alloc(size_t bytes);
void *elm_big_calloc(size_t count, size_t size);
void elm_big_free(void *p);
void elm_big_trim(void);

/* Small double 3-vector helpers. elm_normalize3 returns 0 (v unchanged)
 * for a zero or non-finite length. */
#include <math.h>
static inline double elm_dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static inline void elm_cross3(const double a[3], const double b[3], double out[3])
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

static inline int elm_normalize3(double v[3])
{
    double l = sqrt(elm_dot3(v, v));
    if (!(l > 0) || !isfinite(l))
        return 0;
    v[0] /= l;
    v[1] /= l;
    v[2] /= l;
    return 1;
}

#endif
