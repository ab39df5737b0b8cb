/* bare-egl - bare-osmesa's twin on EGL: a surfaceless EGL display, a GL 4.5
 * core context current without a surface, one clear of a 256x256 float
 * FBO, one readback, exit. tests/bench_speed.sh measures it beside
 * bare-osmesa: the floor of a bake through --gl egl. */
#define EGL_NO_X11 1
#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GL/gl.h>
#include <GL/glext.h>
#include <stdio.h>
#include <stdlib.h>

typedef void (*gen_fn)(GLsizei, GLuint *);
typedef void (*bind_fn)(GLenum, GLuint);
typedef void (*tex2d_fn)(GLenum, GLenum, GLenum, GLuint, GLint);
typedef void (*teximage_fn)(GLenum, GLint, GLint, GLsizei, GLsizei, GLint, GLenum, GLenum, const void *);
typedef void (*viewport_fn)(GLint, GLint, GLsizei, GLsizei);
typedef void (*clearcolor_fn)(GLfloat, GLfloat, GLfloat, GLfloat);
typedef void (*clear_fn)(GLbitfield);
typedef void (*readpixels_fn)(GLint, GLint, GLsizei, GLsizei, GLenum, GLenum, void *);
typedef GLenum (*geterror_fn)(void);

int main(void)
{
    PFNEGLGETPLATFORMDISPLAYEXTPROC get_display =
        (PFNEGLGETPLATFORMDISPLAYEXTPROC)eglGetProcAddress("eglGetPlatformDisplayEXT");
    EGLDisplay d = get_display ? get_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, NULL) : EGL_NO_DISPLAY;
    EGLint major, minor;
    const EGLint attribs[] = { EGL_CONTEXT_MAJOR_VERSION, 4, EGL_CONTEXT_MINOR_VERSION, 5,
                               EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE };
    EGLContext c = EGL_NO_CONTEXT;
    if (d != EGL_NO_DISPLAY && eglInitialize(d, &major, &minor) && eglBindAPI(EGL_OPENGL_API))
        c = eglCreateContext(d, EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT, attribs);
    if (c == EGL_NO_CONTEXT || !eglMakeCurrent(d, EGL_NO_SURFACE, EGL_NO_SURFACE, c)) {
        fprintf(stderr, "bare-egl: no OpenGL 4.5 core context\n");
        return 1;
    }
#define GET(type, name) type name = (type)eglGetProcAddress("gl" #name)
    GET(gen_fn, GenFramebuffers);
    GET(bind_fn, BindFramebuffer);
    GET(tex2d_fn, FramebufferTexture2D);
    GET(gen_fn, GenTextures);
    GET(bind_fn, BindTexture);
    GET(teximage_fn, TexImage2D);
    GET(viewport_fn, Viewport);
    GET(clearcolor_fn, ClearColor);
    GET(clear_fn, Clear);
    GET(readpixels_fn, ReadPixels);
    GET(geterror_fn, GetError);
    GLuint fbo, tex;
    GenFramebuffers(1, &fbo);
    BindFramebuffer(GL_FRAMEBUFFER, fbo);
    GenTextures(1, &tex);
    BindTexture(GL_TEXTURE_2D, tex);
    TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, 256, 256, 0, GL_RGBA, GL_FLOAT, NULL);
    FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, tex, 0);
    Viewport(0, 0, 256, 256);
    ClearColor(0.25f, 0.5f, 0.75f, 1.0f);
    Clear(GL_COLOR_BUFFER_BIT);
    float *px = malloc(256 * 256 * 4 * sizeof(float));
    if (!px)
        return 1;
    ReadPixels(0, 0, 256, 256, GL_RGBA, GL_FLOAT, px);
    int ok = px[0] == 0.25f && px[4 * 256 * 256 - 1] == 1.0f && GetError() == GL_NO_ERROR;
    free(px);
    eglMakeCurrent(d, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglDestroyContext(d, c);
    eglTerminate(d);
    if (!ok) {
        fprintf(stderr, "bare-egl: the readback is wrong\n");
        return 1;
    }
    return 0;
}
