/* test_context.c - the GL back ends (core/context.c) in one process: elm's
 * context and the paper pipeline's on different back ends at once, each
 * bake after the other's still giving the bytes a lone context gives (the
 * entry point table is reloaded when the back end of the current context
 * changes); the choice by desc->gl and $ELM_GL; bad values refused. On
 * samples/room.gltf (run from the repository root). */
#include <stdlib.h>
#include <string.h>

#include "../../core/elm.h"
#include "../../formats/formats.h"
#include "check.h"

static elm_scene *scene;
static elm_bake_params params;

/* bakes the scene's first light with a fresh context of api (no context
 * left afterwards); NULL when the context cannot be made */
static elm_map *bake_alone(elm_gl_api api)
{
    elm_context *c = NULL;
    elm_map *m = NULL;
    if (elm_context_create(&(elm_context_desc){ .gl = api }, &c) != ELM_OK)
        return NULL;
    CHECK(elm_bake_run(c, scene, &scene->lights[0], &params, NULL, NULL, &m) == ELM_OK);
    elm_context_destroy(c);
    return m;
}

static int same(const elm_map *a, const elm_map *b)
{
    return a && b && a->width == b->width && a->height == b->height &&
           memcmp(a->pixels, b->pixels, (size_t)a->width * a->height * 4 * sizeof(float)) == 0;
}

/* elm on core_api and the paper on paper_api, interleaved */
static void mixed(elm_gl_api core_api, elm_gl_api paper_api, const elm_map *ref, elm_map **paper_out)
{
    elm_context *c = NULL;
    elm_paper *p = NULL;
    elm_map *m1 = NULL, *m2 = NULL, *pm = NULL;
    CHECK(elm_context_create(&(elm_context_desc){ .gl = core_api }, &c) == ELM_OK);
    CHECK(elm_paper_create(&(elm_context_desc){ .gl = paper_api }, &p) == ELM_OK);
    if (!c || !p)
        goto done;
    CHECK(elm_bake_run(c, scene, &scene->lights[0], &params, NULL, NULL, &m1) == ELM_OK);
    CHECK(elm_paper_bake(p, scene, &scene->lights[0], &params, NULL, NULL, &pm) == ELM_OK);
    CHECK(elm_bake_run(c, scene, &scene->lights[0], &params, NULL, NULL, &m2) == ELM_OK);
    CHECK_MSG(same(m1, ref), "elm %s beside paper %s: first bake differs from a lone context's",
              elm_gl_api_name(core_api), elm_gl_api_name(paper_api));
    CHECK_MSG(same(m2, ref), "elm %s beside paper %s: bake after the paper's differs",
              elm_gl_api_name(core_api), elm_gl_api_name(paper_api));
    CHECK(pm && pm->covered_texels > 0);
    *paper_out = pm;
    pm = NULL;
done:
    elm_map_destroy(m1);
    elm_map_destroy(m2);
    elm_map_destroy(pm);
    elm_paper_destroy(p);
    elm_context_destroy(c);
}

int main(void)
{
    elm_error err = { 0 };
    elm_gltf_desc gd = { .path = "samples/room.gltf" };
    if (elm_gltf_load(&gd, &scene, &err) != ELM_OK) {
        fprintf(stderr, "test_context: %s\n", err.message);
        return 1;
    }
    CHECK(scene->light_count > 0);
    CHECK(elm_bake_params_resolve(scene, &scene->lights[0], &(elm_bake_desc){ .resolution = 128 }, NULL, &params) ==
          ELM_OK);

    /* names */
    elm_gl_api a = ELM_GL_AUTO;
    CHECK(elm_gl_api_parse("egl", &a) == ELM_OK && a == ELM_GL_EGL);
    CHECK(elm_gl_api_parse("osmesa", &a) == ELM_OK && a == ELM_GL_OSMESA);
    CHECK(elm_gl_api_parse("auto", &a) == ELM_OK && a == ELM_GL_AUTO);
    CHECK(elm_gl_api_parse("EGL", &a) == ELM_ERR_INVALID_ARGUMENT);
    CHECK(elm_gl_api_parse(NULL, &a) == ELM_ERR_INVALID_ARGUMENT);
    CHECK(strcmp(elm_gl_api_name(ELM_GL_EGL), "egl") == 0);

    /* bad choices */
    elm_context *c = NULL;
    CHECK(elm_context_create(&(elm_context_desc){ .gl = (elm_gl_api)7 }, &c) == ELM_ERR_INVALID_ARGUMENT && !c);
    setenv("ELM_GL", "glide", 1);
    CHECK(elm_context_create(NULL, &c) == ELM_ERR_INVALID_ARGUMENT && !c);
    elm_paper *p = NULL;
    CHECK(elm_paper_create(NULL, &p) == ELM_ERR_INVALID_ARGUMENT && !p);
    /* an explicit back end does not read ELM_GL */
    CHECK(elm_context_create(&(elm_context_desc){ .gl = ELM_GL_OSMESA }, &c) == ELM_OK);
    elm_context_destroy(c);
    unsetenv("ELM_GL");

    elm_map *ref = bake_alone(ELM_GL_OSMESA);
    CHECK(ref && ref->covered_texels > 0);
    elm_map *egl = bake_alone(ELM_GL_EGL);
    if (!egl) {
        fprintf(stderr, "SKIPPED: EGL cannot make an OpenGL context here: the mixed cases did not run\n");
        if (getenv("CI"))
            CHECK_MSG(0, "EGL is required in CI");
    } else {
        CHECK_MSG(same(egl, ref), "EGL's map differs from OSMesa's");
        /* ELM_GL=egl picks EGL for a desc of 0: the same bytes */
        setenv("ELM_GL", "egl", 1);
        elm_map *env = bake_alone(ELM_GL_AUTO);
        unsetenv("ELM_GL");
        CHECK_MSG(same(env, ref), "ELM_GL=egl: no map or a different one");
        elm_map_destroy(env);
        elm_map *p_oe = NULL, *p_eo = NULL, *p_ee = NULL;
        mixed(ELM_GL_OSMESA, ELM_GL_EGL, ref, &p_oe);
        mixed(ELM_GL_EGL, ELM_GL_OSMESA, ref, &p_eo);
        mixed(ELM_GL_EGL, ELM_GL_EGL, ref, &p_ee);
        CHECK_MSG(same(p_oe, p_eo), "the paper's map: EGL's differs from OSMesa's");
        CHECK_MSG(same(p_ee, p_eo), "the paper's map beside an EGL context differs");
        elm_map_destroy(p_oe);
        elm_map_destroy(p_eo);
        elm_map_destroy(p_ee);
    }
    elm_map_destroy(egl);
    elm_map_destroy(ref);
    elm_scene_destroy(scene);
    return check_summary("test_context");
}
