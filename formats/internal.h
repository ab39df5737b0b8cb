/*
 * internal.h - private to formats/: the small helpers its files share
 * (implemented in limits.c).
 */
#ifndef ELM_FORMATS_INTERNAL_H
#define ELM_FORMATS_INTERNAL_H

#include <stddef.h>

#include "formats.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Prints fmt into err (when err and err_size are nonzero) and returns st:
 * return elm_errf(err, err_size, ELM_ERR_PARSE, "%s: ...", path). */
elm_status elm_errf(char *err, size_t err_size, elm_status st, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

/* *limits (NULL: all defaults) with its zero fields resolved. */
elm_limits elm_limits_or_defaults(const elm_limits *limits);

#ifdef __cplusplus
}
#endif
#endif
