/* gl.c - the GL entry point table, filled through the current back end's
 * GetProcAddress (context.c). */
#include "context.h"
#include "gl.h"

elm_gl_table elm_gl;

void elm_gl_load(void)
{
#define ELM_GL_LOAD(ret, name, params) \
    *(void **)(&elm_gl.name) = elm_glctx_proc("gl" #name);
    ELM_GL_FUNCS(ELM_GL_LOAD)
#undef ELM_GL_LOAD
}
