/* oiio_load.c - dlopen elm-oiio.so on first use (see oiio.h for why), and
 * the search for such a plugin (elm_plugin_open, also for elm-edges.so). */
#include <dlfcn.h>
#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "oiio.h"

#ifndef ELM_LIBDIR
#define ELM_LIBDIR "/usr/local/lib/elm"
#endif

static elm_oiio_api api;
static int loaded;

/* Why the first candidate that exists failed to load (the loader's text,
 * or the errno of a file that could not be opened): a later candidate
 * that simply is not there must not hide it. */
static char first_error[512];

static void *try_open(const char *path)
{
    errno = 0;
    void *h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (h) {
        /* A plugin talks to the program through structs of this build: one
         * of another build (an older install found first) is refused, by
         * its elm_build_id (a digest of the sources; a plugin's own copy,
         * since dlsym on the handle does not see the program's). */
        const char *(*build)(void) = NULL;
        *(void **)(&build) = dlsym(h, "elm_build_id");
        const char *theirs = build ? build() : NULL;
        if (theirs && strcmp(theirs, elm_build_id()) == 0)
            return h;
        if (!first_error[0])
            snprintf(first_error, sizeof first_error,
                     "%s is from another build of elm (build %s; this program is build %s): install the plugin "
                     "with the program that loads it", path, theirs ? theirs : "unknown", elm_build_id());
        dlclose(h);
        return NULL;
    }
    int e = errno;
    const char *why = dlerror();
    if (first_error[0])
        return NULL;
    struct stat sb;
    if (stat(path, &sb) == 0) {
        if (e && e != ENOENT)
            snprintf(first_error, sizeof first_error, "%s: %s", path, strerror(e));
        else
            snprintf(first_error, sizeof first_error, "%s", why ? why : path);
    } else if (errno != ENOENT) {
        snprintf(first_error, sizeof first_error, "%s: %s", path, strerror(errno));
    }
    return NULL;
}

void *elm_plugin_open(const char *file, const char *env_var, elm_error *err)
{
    void *h = NULL;
    char path[PATH_MAX + 32];
    const char *env = env_var ? getenv(env_var) : NULL;
    if (env && *env)
        h = try_open(env);
    if (!h) {
        char exe[PATH_MAX];
        ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
        if (n > 0) {
            exe[n] = '\0';
            char *slash = strrchr(exe, '/');
            if (slash) {
                *slash = '\0';
                snprintf(path, sizeof path, "%s/%s", exe, file);
                h = try_open(path);
                if (!h) {
                    /* build tree: build/tests/x -> build/FILE */
                    snprintf(path, sizeof path, "%s/../%s", exe, file);
                    h = try_open(path);
                }
                if (!h) {
                    snprintf(path, sizeof path, "%s/../lib/elm/%s", exe, file);
                    h = try_open(path);
                }
            }
        }
    }
    if (!h) {
        snprintf(path, sizeof path, "%s/%s", ELM_LIBDIR, file);
        h = try_open(path);
    }
    if (!h) {
        if (first_error[0])
            elm_errorf(err, ELM_ERR_UNSUPPORTED, "%s", first_error);
        else
            elm_errorf(err, ELM_ERR_UNSUPPORTED, "not found (beside the program, in ../lib/elm, in %s, or %s)", ELM_LIBDIR,
                       env_var ? env_var : "its variable");
        first_error[0] = '\0';
    }
    return h;
}

const elm_oiio_api *elm_oiio(elm_error *err)
{
    if (loaded)
        return &api;
    elm_error why = { 0 };
    void *h = elm_plugin_open("elm-oiio.so", "ELM_OIIO_PATH", &why);
    if (!h) {
        elm_errorf(err, ELM_ERR_UNSUPPORTED, "cannot load elm-oiio.so (OpenImageIO support): %s", why.message);
        return NULL;
    }
#define ELM_OIIO_RESOLVE(ret, name, params)                                       \
    *(void **)(&api.name) = dlsym(h, "elm_oiio_" #name);                          \
    if (!api.name) {                                                              \
        elm_errorf(err, ELM_ERR_UNSUPPORTED, "elm-oiio.so lacks elm_oiio_%s", #name);          \
        dlclose(h);                                                               \
        return NULL;                                                              \
    }
    ELM_OIIO_FUNCS(ELM_OIIO_RESOLVE)
#undef ELM_OIIO_RESOLVE
    loaded = 1;
    return &api;
}
