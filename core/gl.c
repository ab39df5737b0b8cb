/* gl.c - OSMesa context and the GL entry point table. */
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
