/* bare-osmesa - the cheapest process that renders anything with OSMesa: a
 * GL 4.5 core context on llvmpipe, one clear of a 256x256 float FBO, one
 * readback, exit. tests/bench.sh uses it as the floor a small bake is
 * measured against (a bake cannot start faster than this). */
#include <GL/osmesa.h>
#include <stdio.h>
#include <stdlib.h>

typedef void (*gen_fn)(GLsizei, GLuint *);
typedef void (*bind_fn)(GLenum, GLuint);
typedef void (*tex2d_fn)(GLenum, GLenum, GLenum, GLuint, GLint);

int main(void)
{
    const int attribs[] = {
        OSMESA_FORMAT, OSMESA_RGBA, OSMESA_DEPTH_BITS, 0, OSMESA_STENCIL_BITS, 0,
        OSMESA_ACCUM_BITS, 0, OSMESA_PROFILE, OSMESA_CORE_PROFILE,
        OSMESA_CONTEXT_MAJOR_VERSION, 4, OSMESA_CONTEXT_MINOR_VERSION, 5, 0
    };
    static unsigned char dummy[16];
    OSMesaContext c = OSMesaCreateContextAttribs(attribs, NULL);
    if (!c || !OSMesaMakeCurrent(c, dummy, GL_UNSIGNED_BYTE, 2, 2)) {
        fprintf(stderr, "bare-osmesa: no OpenGL 4.5 core context\n");
        return 1;
    }
    gen_fn gen_fb = (gen_fn)OSMesaGetProcAddress("glGenFramebuffers");
    bind_fn bind_fb = (bind_fn)OSMesaGetProcAddress("glBindFramebuffer");
    tex2d_fn fb_tex = (tex2d_fn)OSMesaGetProcAddress("glFramebufferTexture2D");
    GLuint fbo, tex;
    gen_fb(1, &fbo);
    bind_fb(GL_FRAMEBUFFER, fbo);
    glGenTextures(1, &tex);
    glBindTexture(GL_TEXTURE_2D, tex);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, 256, 256, 0, GL_RGBA, GL_FLOAT, NULL);
    fb_tex(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, tex, 0);
    glViewport(0, 0, 256, 256);
    glClearColor(0.25f, 0.5f, 0.75f, 1.0f);
    glClear(GL_COLOR_BUFFER_BIT);
    float *px = malloc(256 * 256 * 4 * sizeof(float));
    if (!px)
        return 1;
    glReadPixels(0, 0, 256, 256, GL_RGBA, GL_FLOAT, px);
    int ok = px[0] == 0.25f && px[4 * 256 * 256 - 1] == 1.0f && glGetError() == GL_NO_ERROR;
    free(px);
    OSMesaMakeCurrent(NULL, NULL, 0, 0, 0);
    OSMesaDestroyContext(c);
    if (!ok) {
        fprintf(stderr, "bare-osmesa: the readback is wrong\n");
        return 1;
    }
    return 0;
}
