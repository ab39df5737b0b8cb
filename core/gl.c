/* gl.c - OSMesa context and the GL entry point table. */
#include <stdio.h>
#include <stdlib.h>

#include "gl.h"

elm_gl_table elm_gl;

void elm_gl_load(void)
{
#define ELM_GL_LOAD(ret, name, params) \
    *(void **)(&elm_gl.name) = (void *)OSMesaGetProcAddress("gl" #name);
    ELM_GL_FUNCS(ELM_GL_LOAD)
#undef ELM_GL_LOAD
}

void elm_osmesa_env(int threads)
{
    char buf[16];
    snprintf(buf, sizeof buf, "%d", threads > 0 ? threads : 2);
    setenv("LP_NUM_THREADS", buf, 0);
    setenv("MESA_SHADER_CACHE_DISABLE", "true", 0);
}
