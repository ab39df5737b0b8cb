/* context.c - the GL context room (context.h): OSMesa and EGL contexts,
 * current-context bookkeeping, the entry point loader gl.c uses, and the
 * environment llvmpipe reads when its screen is created. */
#define EGL_NO_X11 1
#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "context.h"
#include "gl.h"

struct elm_glctx {
    elm_gl_api api;
    elm_glctx_profile profile;
    elm_log log;
    /* OSMesa: its context and the buffer it draws into (a 2x2 dummy until
     * elm_glctx_framebuffer binds a larger one) */
    OSMesaContext osmesa;
    unsigned char *buf;
    size_t buf_size;
    uint32_t w, h;
    /* EGL */
    EGLContext egl;
    int egl_device;                 /* the device platform, not surfaceless */
    EGLConfig pb_config;            /* compatibility: its pbuffer's configuration */
    EGLSurface pbuffer;             /* compatibility: the framebuffer, as OSMesa's */
};

static _Thread_local elm_glctx *current;
static elm_gl_api loaded_api;       /* the back end elm_gl was last loaded for */

const char *elm_gl_api_name(elm_gl_api api)
{
    switch (api) {
    case ELM_GL_OSMESA: return "osmesa";
    case ELM_GL_EGL: return "egl";
    default: return "auto";
    }
}

elm_status elm_gl_api_parse(const char *name, elm_gl_api *out)
{
    static const elm_gl_api all[] = { ELM_GL_AUTO, ELM_GL_OSMESA, ELM_GL_EGL };
    for (size_t i = 0; name && i < sizeof all / sizeof all[0]; i++)
        if (strcmp(name, elm_gl_api_name(all[i])) == 0) {
            *out = all[i];
            return ELM_OK;
        }
    return ELM_ERR_INVALID_ARGUMENT;
}

void elm_osmesa_env(int threads)
{
    char buf[16];
    snprintf(buf, sizeof buf, "%d", elm_threads_resolve(threads));
    setenv("LP_NUM_THREADS", buf, 0);
    setenv("MESA_SHADER_CACHE_DISABLE", "true", 0);
}

/* ------------------------------------------------------------ EGL display */
/* One display for the process, initialised by the first EGL context and
 * kept until the process exits: terminating it with the last context and
 * initialising it again for the next costs the driver's load (about 0.1 s)
 * each time, and Mesa 22.3 leaks a little on every such cycle (seen by
 * LeakSanitizer in tests/unit/test_context.c). */
static pthread_mutex_t egl_lock = PTHREAD_MUTEX_INITIALIZER;
static EGLDisplay egl_dpy = EGL_NO_DISPLAY;
static int egl_is_device, egl_no_config;
static EGLConfig egl_config;

static int has_ext(const char *list, const char *name)
{
    size_t n = strlen(name);
    for (const char *p = list; p && (p = strstr(p, name)) != NULL; p += n)
        if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == 0))
            return 1;
    return 0;
}

static EGLDisplay egl_open(const elm_log *log, int *is_device)
{
    const char *cext = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    PFNEGLGETPLATFORMDISPLAYEXTPROC get_display =
        (PFNEGLGETPLATFORMDISPLAYEXTPROC)eglGetProcAddress("eglGetPlatformDisplayEXT");
    if (!cext || !get_display) {
        elm_logf(log, 0, "EGL: no client extensions (EGL_EXT_platform_base)");
        return EGL_NO_DISPLAY;
    }
    *is_device = 0;
    if (has_ext(cext, "EGL_MESA_platform_surfaceless")) {
        EGLDisplay d = get_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, NULL);
        if (d != EGL_NO_DISPLAY)
            return d;
    }
    PFNEGLQUERYDEVICESEXTPROC query_devices = (PFNEGLQUERYDEVICESEXTPROC)eglGetProcAddress("eglQueryDevicesEXT");
    if (has_ext(cext, "EGL_EXT_platform_device") && query_devices) {
        EGLDeviceEXT dev[8];
        EGLint n = 0;
        if (query_devices(8, dev, &n) && n > 0) {
            *is_device = 1;
            return get_display(EGL_PLATFORM_DEVICE_EXT, dev[0], NULL);
        }
    }
    elm_logf(log, 0, "EGL: neither EGL_MESA_platform_surfaceless nor an EGL_EXT_platform_device device");
    return EGL_NO_DISPLAY;
}

/* Locked. */
static int egl_acquire(const elm_log *log)
{
    if (egl_dpy != EGL_NO_DISPLAY)
        return 1;
    EGLDisplay d = egl_open(log, &egl_is_device);
    EGLint major = 0, minor = 0;
    if (d == EGL_NO_DISPLAY)
        return 0;
    if (!eglInitialize(d, &major, &minor)) {
        elm_logf(log, 0, "EGL: eglInitialize failed (0x%x)", (unsigned)eglGetError());
        return 0;
    }
    const char *ext = eglQueryString(d, EGL_EXTENSIONS);
    if ((major < 1 || (major == 1 && minor < 5)) && !has_ext(ext, "EGL_KHR_create_context")) {
        elm_logf(log, 0, "EGL %d.%d: no EGL_KHR_create_context (OpenGL versions and profiles)", major, minor);
        eglTerminate(d);
        return 0;
    }
    if (!has_ext(ext, "EGL_KHR_surfaceless_context")) {
        elm_logf(log, 0, "EGL: no EGL_KHR_surfaceless_context (a context without a surface)");
        eglTerminate(d);
        return 0;
    }
    egl_no_config = has_ext(ext, "EGL_KHR_no_config_context");
    if (!egl_no_config) {
        const EGLint want[] = { EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE };
        EGLint n = 0;
        if (!eglChooseConfig(d, want, &egl_config, 1, &n) || n < 1) {
            elm_logf(log, 0, "EGL: no configuration renders OpenGL");
            eglTerminate(d);
            return 0;
        }
    }
    egl_dpy = d;
    return 1;
}

/* Locked. The compatibility profile draws into a pbuffer with OSMesa's
 * formats (RGBA8, 24-bit depth, no stencil): a window-system framebuffer
 * like OSMesa's, which Mesa rasterises the other way up from an FBO, so
 * that both back ends cover the same pixels on shared edges. */
static EGLConfig pbuffer_config(const elm_log *log)
{
    const EGLint want[] = { EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT,
                            EGL_RED_SIZE, 8, EGL_GREEN_SIZE, 8, EGL_BLUE_SIZE, 8, EGL_ALPHA_SIZE, 8,
                            EGL_DEPTH_SIZE, 24, EGL_NONE };
    EGLConfig cfg[64];
    EGLint n = 0;
    if (eglChooseConfig(egl_dpy, want, cfg, 64, &n))
        for (EGLint i = 0; i < n; i++) {
            EGLint r = 0, g = 0, b = 0, a = 0, d = 0, st = 0;
            eglGetConfigAttrib(egl_dpy, cfg[i], EGL_RED_SIZE, &r);
            eglGetConfigAttrib(egl_dpy, cfg[i], EGL_GREEN_SIZE, &g);
            eglGetConfigAttrib(egl_dpy, cfg[i], EGL_BLUE_SIZE, &b);
            eglGetConfigAttrib(egl_dpy, cfg[i], EGL_ALPHA_SIZE, &a);
            eglGetConfigAttrib(egl_dpy, cfg[i], EGL_DEPTH_SIZE, &d);
            eglGetConfigAttrib(egl_dpy, cfg[i], EGL_STENCIL_SIZE, &st);
            if (r == 8 && g == 8 && b == 8 && a == 8 && d == 24 && st == 0)
                return cfg[i];
        }
    elm_logf(log, 0, "EGL: no RGBA8 + 24-bit depth pbuffer configuration (paper pipeline)");
    return NULL;
}

static int egl_create(elm_glctx *c)
{
    pthread_mutex_lock(&egl_lock);
    int ok = egl_acquire(&c->log);
    if (ok && !eglBindAPI(EGL_OPENGL_API)) {
        elm_logf(&c->log, 0, "EGL: the driver has no desktop OpenGL (eglBindAPI)");
        ok = 0;
    }
    if (ok) {
        const EGLint core[] = { EGL_CONTEXT_MAJOR_VERSION, 4, EGL_CONTEXT_MINOR_VERSION, 5,
                                EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE };
        const EGLint compat[] = { EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_COMPATIBILITY_PROFILE_BIT,
                                  EGL_NONE };
        EGLConfig cfg = egl_no_config ? EGL_NO_CONFIG_KHR : egl_config;
        if (c->profile == ELM_GLCTX_COMPAT && !(cfg = c->pb_config = pbuffer_config(&c->log))) {
            ok = 0;
        } else {
            c->egl = eglCreateContext(egl_dpy, cfg, EGL_NO_CONTEXT, c->profile == ELM_GLCTX_CORE45 ? core : compat);
            if (c->egl == EGL_NO_CONTEXT) {
                elm_logf(&c->log, 0, "EGL: cannot create an OpenGL %s context (0x%x)",
                         c->profile == ELM_GLCTX_CORE45 ? "4.5 core" : "compatibility-profile",
                         (unsigned)eglGetError());
                ok = 0;
            }
        }
    }
    c->egl_device = egl_is_device;
    pthread_mutex_unlock(&egl_lock);
    return ok;
}

/* ------------------------------------------------------------ OSMesa */
/* 1, 0 (no context) or -1 (out of memory) */
static int osmesa_create(elm_glctx *c)
{
    const int core[] = {
        OSMESA_FORMAT, OSMESA_RGBA, OSMESA_DEPTH_BITS, 0, OSMESA_STENCIL_BITS, 0,
        OSMESA_ACCUM_BITS, 0, OSMESA_PROFILE, OSMESA_CORE_PROFILE,
        OSMESA_CONTEXT_MAJOR_VERSION, 4, OSMESA_CONTEXT_MINOR_VERSION, 5, 0
    };
    const int compat[] = {
        OSMESA_FORMAT, OSMESA_RGBA, OSMESA_DEPTH_BITS, 24, OSMESA_STENCIL_BITS, 0,
        OSMESA_ACCUM_BITS, 0, OSMESA_PROFILE, OSMESA_COMPAT_PROFILE, 0
    };
    if (c->profile == ELM_GLCTX_CORE45) {
        c->osmesa = OSMesaCreateContextAttribs(core, NULL);
    } else {
        c->osmesa = OSMesaCreateContextAttribs(compat, NULL);
        if (!c->osmesa)
            c->osmesa = OSMesaCreateContextExt(OSMESA_RGBA, 24, 0, 0, NULL);
    }
    if (!c->osmesa) {
        elm_logf(&c->log, 0, "OSMesa: cannot create an OpenGL %s context",
                 c->profile == ELM_GLCTX_CORE45 ? "4.5 core" : "compatibility-profile");
        return 0;
    }
    c->buf_size = 16;
    c->buf = malloc(c->buf_size);
    c->w = c->h = 2;
    if (!c->buf) {
        elm_logf(&c->log, 0, "OSMesa: out of memory");
        OSMesaDestroyContext(c->osmesa);
        c->osmesa = NULL;
        return -1;
    }
    return 1;
}

/* ------------------------------------------------------------ the room */
static void release_current(elm_glctx *c)
{
    if (c->api == ELM_GL_OSMESA)
        OSMesaMakeCurrent(NULL, NULL, 0, 0, 0);
    else
        eglMakeCurrent(egl_dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    current = NULL;
}

/* Before a context of api becomes current: the other back end's context
 * is released. Both reach Mesa's one dispatch, and EGL would take making
 * its context current again for a no-op if it were never told that an
 * OSMesa one had come in between (the draws would go to the OSMesa one). */
static void leave_other(elm_gl_api api)
{
    if (current && current->api != api)
        release_current(current);
}

/* c has just been made current */
static void now_current(elm_glctx *c)
{
    current = c;
    if (loaded_api != c->api) {
        elm_gl_load();
        loaded_api = c->api;
    }
}

static int bind(elm_glctx *c)
{
    int ok;
    leave_other(c->api);
    if (c->api == ELM_GL_OSMESA)
        ok = OSMesaMakeCurrent(c->osmesa, c->buf, GL_UNSIGNED_BYTE, (GLsizei)c->w, (GLsizei)c->h);
    else
        ok = eglMakeCurrent(egl_dpy, c->pbuffer, c->pbuffer, c->egl);
    if (!ok)
        return 0;
    now_current(c);
    return 1;
}

int elm_glctx_make_current(elm_glctx *c)
{
    return c && (current == c || bind(c));
}

void *elm_glctx_proc(const char *name)
{
    if (current && current->api == ELM_GL_EGL)
        return (void *)eglGetProcAddress(name);
    return (void *)OSMesaGetProcAddress(name);
}

static void glctx_free(elm_glctx *c)
{
    if (c->osmesa)
        OSMesaDestroyContext(c->osmesa);
    if (c->egl != EGL_NO_CONTEXT && c->egl) {
        pthread_mutex_lock(&egl_lock);
        eglDestroyContext(egl_dpy, c->egl);
        if (c->pbuffer != EGL_NO_SURFACE)
            eglDestroySurface(egl_dpy, c->pbuffer);
        pthread_mutex_unlock(&egl_lock);
    }
    free(c->buf);
    free(c);
}

static elm_status try_create(elm_gl_api api, elm_glctx_profile profile, const elm_log *log, elm_glctx **out)
{
    elm_glctx *c = calloc(1, sizeof *c);
    if (!c)
        return ELM_ERR_OUT_OF_MEMORY;
    c->api = api;
    c->profile = profile;
    c->log = *log;
    c->egl = EGL_NO_CONTEXT;
    c->pbuffer = EGL_NO_SURFACE;
    int made = api == ELM_GL_OSMESA ? osmesa_create(c) : egl_create(c);
    if (made <= 0) {
        glctx_free(c);
        return made < 0 ? ELM_ERR_OUT_OF_MEMORY : ELM_ERR_GL;
    }
    elm_glctx *before = current;
    if (!bind(c)) {
        elm_logf(log, 0, "%s: cannot make the context current", api == ELM_GL_OSMESA ? "OSMesa" : "EGL");
        if (before)
            elm_glctx_make_current(before);
        glctx_free(c);
        return ELM_ERR_GL;
    }
    *out = c;
    return ELM_OK;
}

elm_status elm_glctx_create(elm_gl_api api, elm_glctx_profile profile, int threads, const elm_log *log,
                            elm_glctx **out)
{
    static const elm_log quiet;
    if (!log)
        log = &quiet;
    *out = NULL;
    if (api == ELM_GL_AUTO) {
        const char *env = getenv("ELM_GL");
        if (env && *env && elm_gl_api_parse(env, &api) != ELM_OK) {
            elm_logf(log, 0, "ELM_GL=%s: not osmesa, egl or auto", env);
            return ELM_ERR_INVALID_ARGUMENT;
        }
    }
    if (api != ELM_GL_AUTO && api != ELM_GL_OSMESA && api != ELM_GL_EGL) {
        elm_logf(log, 0, "unknown OpenGL back end %d", (int)api);
        return ELM_ERR_INVALID_ARGUMENT;
    }
    elm_osmesa_env(threads);       /* read when llvmpipe's screen is created */
    if (api != ELM_GL_AUTO)
        return try_create(api, profile, log, out);
    /* auto: OSMesa, else EGL; the first one's messages are notes only */
    elm_log note = *log;
    elm_status st = try_create(ELM_GL_OSMESA, profile, &(elm_log){ NULL, NULL }, out);
    if (st == ELM_OK || st == ELM_ERR_OUT_OF_MEMORY)
        return st;
    elm_logf(&note, 3, "OSMesa: no context; trying EGL");
    st = try_create(ELM_GL_EGL, profile, log, out);
    if (st == ELM_ERR_GL)
        elm_logf(log, 0, "no OpenGL back end: OSMesa cannot create a context either");
    return st;
}

void elm_glctx_destroy(elm_glctx *c)
{
    if (!c)
        return;
    if (current == c)
        release_current(c);
    glctx_free(c);
}

elm_gl_api elm_glctx_api(const elm_glctx *c)
{
    return c->api;
}

const char *elm_glctx_describe(const elm_glctx *c)
{
    if (c->api == ELM_GL_OSMESA)
        return "OSMesa";
    return c->egl_device ? "EGL (device)" : "EGL (surfaceless)";
}

elm_glctx *elm_glctx_current(void)
{
    return current;
}

/* ------------------------------------------------------------ framebuffer */
elm_status elm_glctx_framebuffer(elm_glctx *c, uint32_t w, uint32_t h, unsigned char **pixels)
{
    size_t need = (size_t)w * h * 4;
    if (need > c->buf_size) {
        unsigned char *nb = realloc(c->buf, need);
        if (!nb) {
            elm_logf(&c->log, 0, "out of memory for a %ux%u framebuffer", w, h);
            return ELM_ERR_OUT_OF_MEMORY;
        }
        c->buf = nb;
        c->buf_size = need;
    }
    *pixels = c->buf;
    leave_other(c->api);
    if (c->api == ELM_GL_OSMESA) {
        if (!OSMesaMakeCurrent(c->osmesa, c->buf, GL_UNSIGNED_BYTE, (GLsizei)w, (GLsizei)h)) {
            elm_logf(&c->log, 0, "OSMesa: cannot bind a %ux%u framebuffer", w, h);
            return ELM_ERR_GL;
        }
        c->w = w;
        c->h = h;
        now_current(c);
        return ELM_OK;
    }
    if (c->pbuffer != EGL_NO_SURFACE && c->w == w && c->h == h)
        return elm_glctx_make_current(c) ? ELM_OK : ELM_ERR_GL;
    const EGLint size[] = { EGL_WIDTH, (EGLint)w, EGL_HEIGHT, (EGLint)h, EGL_NONE };
    EGLSurface pb = eglCreatePbufferSurface(egl_dpy, c->pb_config, size);
    if (pb == EGL_NO_SURFACE) {
        elm_logf(&c->log, 0, "EGL: cannot create a %ux%u pbuffer (0x%x)", w, h, (unsigned)eglGetError());
        return ELM_ERR_GL;
    }
    if (!eglMakeCurrent(egl_dpy, pb, pb, c->egl)) {
        elm_logf(&c->log, 0, "EGL: cannot make the context current on a %ux%u pbuffer", w, h);
        eglDestroySurface(egl_dpy, pb);
        if (current == c)
            bind(c);
        return ELM_ERR_GL;
    }
    if (c->pbuffer != EGL_NO_SURFACE)
        eglDestroySurface(egl_dpy, c->pbuffer);
    c->pbuffer = pb;
    c->w = w;
    c->h = h;
    now_current(c);
    return ELM_OK;
}

void elm_glctx_finish(elm_glctx *c)
{
    elm_gl.Finish();
    if (c->api != ELM_GL_EGL || c->pbuffer == EGL_NO_SURFACE)
        return;
    GLint align = 4, row = 0;
    elm_gl.GetIntegerv(GL_PACK_ALIGNMENT, &align);
    elm_gl.GetIntegerv(GL_PACK_ROW_LENGTH, &row);
    elm_gl.PixelStorei(GL_PACK_ALIGNMENT, 1);
    elm_gl.PixelStorei(GL_PACK_ROW_LENGTH, 0);
    elm_gl.ReadPixels(0, 0, (GLsizei)c->w, (GLsizei)c->h, GL_RGBA, GL_UNSIGNED_BYTE, c->buf);
    elm_gl.PixelStorei(GL_PACK_ALIGNMENT, align);
    elm_gl.PixelStorei(GL_PACK_ROW_LENGTH, row);
}

/* ------------------------------------------------------------ save/restore */
void elm_glctx_save(elm_glctx_saved *s)
{
    memset(s, 0, sizeof *s);
    s->elm = current;
    if (current)
        return;
    /* another OSMesa user's context (a program that renders too) */
    OSMesaContext o = OSMesaGetCurrentContext();
    GLint w = 0, h = 0, format = 0;
    void *buf = NULL;
    if (o && OSMesaGetColorBuffer(o, &w, &h, &format, &buf)) {
        s->osmesa = o;
        s->buf = buf;
        s->w = w;
        s->h = h;
        s->format = format;
    }
}

void elm_glctx_restore(const elm_glctx_saved *s, const elm_glctx *except)
{
    if (s->elm && s->elm != except) {
        elm_glctx_make_current(s->elm);
    } else if (s->osmesa) {
        leave_other(ELM_GL_OSMESA);
        OSMesaMakeCurrent((OSMesaContext)s->osmesa, s->buf, GL_UNSIGNED_BYTE, s->w, s->h);
        current = NULL;
        loaded_api = ELM_GL_AUTO;   /* elm_gl reloads on the next bind */
    }
}
