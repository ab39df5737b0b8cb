/*
 * internal.h - private to formats/: the small helpers its files share
 * (implemented in limits.c); errors go through elm.h's elm_errorf.
 */
#ifndef ELM_FORMATS_INTERNAL_H
#define ELM_FORMATS_INTERNAL_H

#include <stddef.h>

#include "formats.h"

#ifdef __cplusplus
extern "C" {
#endif

/* *limits (NULL: all defaults) with its zero fields resolved. */
elm_limits elm_limits_or_defaults(const elm_limits *limits);

#ifdef __cplusplus
}
#endif
#endif
