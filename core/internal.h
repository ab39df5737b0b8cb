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

/* Large buffers (mem.c): 4 MiB or more are mapped 2 MiB-aligned with
 * MADV_HUGEPAGE and the last one freed is reused; smaller ones are malloc'ed.
 * Uninitialised, like malloc. elm_big_free also frees malloc'ed blocks;
 * elm_big_trim unmaps the kept spare. */
void *elm_big_alloc(size_t bytes);
void elm_big_free(void *p);
void elm_big_trim(void);

#endif
