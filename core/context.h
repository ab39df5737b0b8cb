/* context.h - the GL context room: one OpenGL context per elm_context or
 * elm_paper, from one of two back ends chosen at run time:
 *   OSMesa  Mesa's off-screen library (llvmpipe; removed from Mesa 25.1);
 *   EGL     a display without a window system (EGL_MESA_platform_surfaceless,
 *           else the first EGL_EXT_platform_device device), the same calls
 *           that reach a GPU's EGL driver.
 * Profiles: GL 4.5 core (elm's passes, which draw into their own FBOs) or
 * compatibility (the paper pipeline's fixed function, which draws into an
 * 8-bit RGBA + 24-bit depth framebuffer that elm_glctx_framebuffer binds:
 * OSMesa's own buffer, or a pbuffer of the same formats under EGL). Before
 * the first context the
 * environment gets llvmpipe's thread count and no Mesa shader cache behind
 * the user's back (elm_osmesa_env), for both back ends. Internal to core/. */
#ifndef ELM_CONTEXT_H
#define ELM_CONTEXT_H

#include "internal.h"

typedef struct elm_glctx elm_glctx;

typedef enum elm_glctx_profile { ELM_GLCTX_CORE45 = 0, ELM_GLCTX_COMPAT = 1 } elm_glctx_profile;

/* Creates a context and makes it current (elm_gl loaded for it). api
 * ELM_GL_AUTO: $ELM_GL if set (osmesa, egl or auto), else OSMesa and, when
 * it cannot create the context, EGL. Errors go to log; ELM_ERR_GL when no
 * back end can, ELM_ERR_INVALID_ARGUMENT for a bad $ELM_GL. */
elm_status elm_glctx_create(elm_gl_api api, elm_glctx_profile profile, int threads, const elm_log *log,
                            elm_glctx **out);
/* Makes c current on this thread again (and reloads elm_gl when the back end
 * of the last load differs); nonzero on success. Current already: no call. */
int elm_glctx_make_current(elm_glctx *c);
/* Releases c (current or not); what was current before stays so unless it
 * was c. NULL is a no-op. Call with c current to free its GL objects first. */
void elm_glctx_destroy(elm_glctx *c);
elm_gl_api elm_glctx_api(const elm_glctx *c);
/* "OSMesa" or "EGL (surfaceless)" / "EGL (device)". */
const char *elm_glctx_describe(const elm_glctx *c);
/* The elm context current on this thread, or NULL. */
elm_glctx *elm_glctx_current(void);

/* Compatibility profile: binds a w x h RGBA8 colour + 24-bit depth
 * framebuffer (viewport untouched); *pixels receives where its colour rows
 * (bottom up, 4 bytes per pixel, no padding) can be read after
 * elm_glctx_finish. The buffer is reused while it is large enough. */
elm_status elm_glctx_framebuffer(elm_glctx *c, uint32_t w, uint32_t h, unsigned char **pixels);
/* glFinish; under EGL also the colour read back into the buffer above. */
void elm_glctx_finish(elm_glctx *c);

/* What is current on this thread (an elm context, or one of another
 * OSMesa user), put back by elm_glctx_restore. */
typedef struct elm_glctx_saved {
    elm_glctx *elm;
    void *osmesa, *buf;
    int w, h, format;
} elm_glctx_saved;
void elm_glctx_save(elm_glctx_saved *s);
/* Makes s's context current again unless it is except (being destroyed). */
void elm_glctx_restore(const elm_glctx_saved *s, const elm_glctx *except);

/* For gl.c: the current back end's entry point for name. */
void *elm_glctx_proc(const char *name);

#endif
