/* gl.h - the OpenGL 4.5 core entry points libelm uses, fetched through
 * the current back end's OSMesaGetProcAddress or eglGetProcAddress
 * (libOSMesa does not export ~169 core functions and neither returns NULL
 * for unknown names, so every name here is one that exists in GL 4.5
 * core). Use as elm_gl.Viewport(...). */
#ifndef ELM_GL_H
#define ELM_GL_H

#include <GL/osmesa.h>
#include <GL/glext.h>

#define ELM_GL_FUNCS(X)                                                              \
    X(void, ActiveTexture, (GLenum))                                                 \
    X(void, AttachShader, (GLuint, GLuint))                                          \
    X(void, BindBuffer, (GLenum, GLuint))                                            \
    X(void, BindFramebuffer, (GLenum, GLuint))                                       \
    X(void, BindRenderbuffer, (GLenum, GLuint))                                      \
    X(void, BindTexture, (GLenum, GLuint))                                           \
    X(void, BindVertexArray, (GLuint))                                               \
    X(void, BlendFunc, (GLenum, GLenum))                                             \
    X(void, BufferData, (GLenum, GLsizeiptr, const void *, GLenum))                  \
    X(GLenum, CheckFramebufferStatus, (GLenum))                                      \
    X(void, ClearBufferfv, (GLenum, GLint, const GLfloat *))                         \
    X(void, ClipControl, (GLenum, GLenum))                                           \
    X(void, CompileShader, (GLuint))                                                 \
    X(GLuint, CreateProgram, (void))                                                 \
    X(GLuint, CreateShader, (GLenum))                                                \
    X(void, CullFace, (GLenum))                                                      \
    X(void, DeleteBuffers, (GLsizei, const GLuint *))                                \
    X(void, DeleteFramebuffers, (GLsizei, const GLuint *))                           \
    X(void, DeleteProgram, (GLuint))                                                 \
    X(void, DeleteRenderbuffers, (GLsizei, const GLuint *))                          \
    X(void, DeleteShader, (GLuint))                                                  \
    X(void, DeleteTextures, (GLsizei, const GLuint *))                               \
    X(void, DeleteVertexArrays, (GLsizei, const GLuint *))                           \
    X(void, DepthFunc, (GLenum))                                                     \
    X(void, DepthMask, (GLboolean))                                                  \
    X(void, Disable, (GLenum))                                                       \
    X(void, DisableVertexAttribArray, (GLuint))                                      \
    X(void, DrawArrays, (GLenum, GLint, GLsizei))                                    \
    X(void, DrawBuffers, (GLsizei, const GLenum *))                                  \
    X(void, DrawElements, (GLenum, GLsizei, GLenum, const void *))                   \
    X(void, Enable, (GLenum))                                                        \
    X(void, EnableVertexAttribArray, (GLuint))                                       \
    X(void, Finish, (void))                                                          \
    X(void, FramebufferRenderbuffer, (GLenum, GLenum, GLenum, GLuint))               \
    X(void, FramebufferTexture2D, (GLenum, GLenum, GLenum, GLuint, GLint))           \
    X(void, FrontFace, (GLenum))                                                     \
    X(void, GenBuffers, (GLsizei, GLuint *))                                         \
    X(void, GenerateMipmap, (GLenum))                                                \
    X(void, GenFramebuffers, (GLsizei, GLuint *))                                    \
    X(void, GenRenderbuffers, (GLsizei, GLuint *))                                   \
    X(void, GenTextures, (GLsizei, GLuint *))                                        \
    X(void, GenVertexArrays, (GLsizei, GLuint *))                                    \
    X(GLenum, GetError, (void))                                                      \
    X(void, GetIntegerv, (GLenum, GLint *))                                          \
    X(void, GetProgramInfoLog, (GLuint, GLsizei, GLsizei *, GLchar *))               \
    X(void, GetProgramiv, (GLuint, GLenum, GLint *))                                 \
    X(void, GetShaderInfoLog, (GLuint, GLsizei, GLsizei *, GLchar *))                \
    X(void, GetShaderiv, (GLuint, GLenum, GLint *))                                  \
    X(const GLubyte *, GetString, (GLenum))                                          \
    X(void, GetTexImage, (GLenum, GLint, GLenum, GLenum, void *))                    \
    X(GLint, GetUniformLocation, (GLuint, const GLchar *))                           \
    X(void, LinkProgram, (GLuint))                                                   \
    X(void, PixelStorei, (GLenum, GLint))                                            \
    X(void, ReadBuffer, (GLenum))                                                    \
    X(void, ReadPixels, (GLint, GLint, GLsizei, GLsizei, GLenum, GLenum, void *))    \
    X(void, RenderbufferStorage, (GLenum, GLenum, GLsizei, GLsizei))                 \
    X(void, ShaderSource, (GLuint, GLsizei, const GLchar *const *, const GLint *))   \
    X(void, TexImage2D, (GLenum, GLint, GLint, GLsizei, GLsizei, GLint, GLenum,      \
                         GLenum, const void *))                                      \
    X(void, TexSubImage2D, (GLenum, GLint, GLint, GLint, GLsizei, GLsizei, GLenum,   \
                            GLenum, const void *))                                   \
    X(void, TexParameteri, (GLenum, GLenum, GLint))                                  \
    X(void, Uniform1f, (GLint, GLfloat))                                             \
    X(void, Uniform1i, (GLint, GLint))                                               \
    X(void, Uniform2fv, (GLint, GLsizei, const GLfloat *))                           \
    X(void, Uniform3fv, (GLint, GLsizei, const GLfloat *))                           \
    X(void, Uniform4fv, (GLint, GLsizei, const GLfloat *))                           \
    X(void, UniformMatrix3fv, (GLint, GLsizei, GLboolean, const GLfloat *))          \
    X(void, UniformMatrix4fv, (GLint, GLsizei, GLboolean, const GLfloat *))          \
    X(void, UseProgram, (GLuint))                                                    \
    X(void, VertexAttrib4f, (GLuint, GLfloat, GLfloat, GLfloat, GLfloat))            \
    X(void, VertexAttribPointer, (GLuint, GLint, GLenum, GLboolean, GLsizei,         \
                                  const void *))                                     \
    X(void, Viewport, (GLint, GLint, GLsizei, GLsizei))

typedef struct elm_gl_table {
#define ELM_GL_MEMBER(ret, name, params) ret (APIENTRY *name) params;
    ELM_GL_FUNCS(ELM_GL_MEMBER)
#undef ELM_GL_MEMBER
} elm_gl_table;

extern elm_gl_table elm_gl;

/* Fills elm_gl for the current context (context.c calls it when a context
 * of another back end than the last load's becomes current). */
void elm_gl_load(void);
/* Before a context is created (context.c, either back end): llvmpipe's
 * thread count (threads, 0 = 2) and no Mesa shader cache behind the user's
 * back, each only when the user has not set it. */
void elm_osmesa_env(int threads);

#endif
