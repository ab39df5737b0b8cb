/* scene.c - the in-memory scene: ownership, invariants, bounds. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "internal.h"

elm_status elm_scene_create(elm_scene **out_scene)
{
    *out_scene = calloc(1, sizeof **out_scene);
    return *out_scene ? ELM_OK : ELM_ERR_OUT_OF_MEMORY;
}

char *elm_scene_strdup(const char *s)
{
    if (!s)
        s = "";
    size_t n = strlen(s) + 1;
    char *d = malloc(n);
    if (d)
        memcpy(d, s, n);
    return d;
}

void elm_scene_destroy(elm_scene *scene)
{
    if (!scene)
        return;
    for (uint32_t i = 0; i < scene->image_count; i++) {
        free(scene->images[i].pixels);
        free(scene->images[i].hdr);
    }
    free(scene->images);
    free(scene->textures);
    for (uint32_t i = 0; i < scene->material_count; i++)
        free((char *)scene->materials[i].name);
    free(scene->materials);
    for (uint32_t i = 0; i < scene->mesh_count; i++) {
        elm_mesh *m = &scene->meshes[i];
        for (uint32_t p = 0; p < m->primitive_count; p++) {
            elm_primitive *pr = &m->primitives[p];
            free(pr->positions);
            free(pr->normals);
            free(pr->texcoords[0]);
            free(pr->texcoords[1]);
            free(pr->colors);
            free(pr->tangents);
            free(pr->indices);
        }
        free(m->primitives);
        free((char *)m->name);
    }
    free(scene->meshes);
    for (uint32_t i = 0; i < scene->instance_count; i++)
        free((char *)scene->instances[i].node_name);
    free(scene->instances);
    for (uint32_t i = 0; i < scene->light_count; i++) {
        free((char *)scene->lights[i].name);
        free((char *)scene->lights[i].cookie_name);
    }
    free(scene->lights);
    for (uint32_t i = 0; i < scene->camera_count; i++)
        free((char *)scene->cameras[i].name);
    free(scene->cameras);
    free(scene);
}

__attribute__((format(printf, 2, 3)))
static int fail(elm_error *err, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    elm_verrorf(err, ELM_ERR_INVALID_SCENE, fmt, ap);
    va_end(ap);
    return ELM_ERR_INVALID_SCENE;
}

static int finite_n(const float *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return 0;
    return 1;
}

static int finite_nd(const double *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return 0;
    return 1;
}

static double len3(const double *v)
{
    return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

elm_status elm_scene_validate(const elm_scene *s, elm_error *err)
{
    if (!s)
        return ELM_ERR_INVALID_ARGUMENT;
    for (uint32_t i = 0; i < s->texture_count; i++)
        if (s->textures[i].image >= s->image_count)
            return fail(err, "textures[%u]: image %u out of range", i, s->textures[i].image);
    for (uint32_t i = 0; i < s->image_count; i++)
        if (!s->images[i].pixels || !s->images[i].width || !s->images[i].height)
            return fail(err, "images[%u]: empty image", i);
    for (uint32_t i = 0; i < s->material_count; i++) {
        const elm_material *m = &s->materials[i];
        const elm_texture_ref *refs[5] = { &m->base_color_texture, &m->emissive_texture, &m->metallic_roughness_texture,
                                           &m->normal_texture, &m->occlusion_texture };
        static const char *const ref_names[5] = { "baseColorTexture", "emissiveTexture", "metallicRoughnessTexture",
                                                  "normalTexture", "occlusionTexture" };
        for (int k = 0; k < 5; k++) {
            if (refs[k]->texture >= 0 && (uint32_t)refs[k]->texture >= s->texture_count)
                return fail(err, "materials[%u]: %s: texture %d out of range (%u textures)", i, ref_names[k],
                            refs[k]->texture, s->texture_count);
            if (refs[k]->texcoord > 1)
                return fail(err, "materials[%u]: %s: texCoord %u unsupported", i, ref_names[k], refs[k]->texcoord);
            if (!finite_n(refs[k]->transform, 6))
                return fail(err, "materials[%u]: %s: non-finite texture transform", i, ref_names[k]);
        }
        if (!finite_n(m->base_color, 4) || !finite_n(m->emissive, 3) || !isfinite(m->alpha_cutoff) ||
            !isfinite(m->normal_scale))
            return fail(err, "materials[%u]: non-finite factor", i);
        if (!(m->metallic >= 0 && m->metallic <= 1) || !(m->roughness >= 0 && m->roughness <= 1) ||
            !(m->occlusion_strength >= 0 && m->occlusion_strength <= 1))
            return fail(err, "materials[%u]: metallic %g, roughness %g and occlusion strength %g must be in [0, 1]", i,
                        m->metallic, m->roughness, m->occlusion_strength);
    }
    for (uint32_t i = 0; i < s->mesh_count; i++) {
        const elm_mesh *m = &s->meshes[i];
        for (uint32_t p = 0; p < m->primitive_count; p++) {
            const elm_primitive *pr = &m->primitives[p];
            if (pr->index_count % 3)
                return fail(err, "meshes[%u].primitives[%u]: index count %u not a multiple of 3", i, p, pr->index_count);
            if (pr->vertex_count && (!pr->positions || !pr->normals))
                return fail(err, "meshes[%u].primitives[%u]: missing positions or normals", i, p);
            if (pr->material >= 0 && (uint32_t)pr->material >= s->material_count)
                return fail(err, "meshes[%u].primitives[%u]: material %d out of range", i, p, pr->material);
            for (uint32_t k = 0; k < pr->index_count; k++)
                if (pr->indices[k] >= pr->vertex_count)
                    return fail(err, "meshes[%u].primitives[%u]: index %u >= vertex count %u", i, p, pr->indices[k], pr->vertex_count);
            if (!finite_n(pr->positions, 3 * (size_t)pr->vertex_count) ||
                !finite_n(pr->normals, 3 * (size_t)pr->vertex_count))
                return fail(err, "meshes[%u].primitives[%u]: non-finite position or normal", i, p);
            if (pr->tangents)
                for (uint32_t v = 0; v < pr->vertex_count; v++) {
                    const float *t = pr->tangents + 4 * (size_t)v;
                    double l = sqrt((double)t[0] * t[0] + (double)t[1] * t[1] + (double)t[2] * t[2]);
                    if (!finite_n(t, 4) || !(fabs(l - 1.0) <= 1e-3) || (t[3] != 1.0f && t[3] != -1.0f))
                        return fail(err, "meshes[%u].primitives[%u]: tangent %u is not a unit xyz with w = +-1",
                                    i, p, v);
                }
        }
    }
    for (uint32_t i = 0; i < s->instance_count; i++) {
        if (s->instances[i].mesh >= s->mesh_count)
            return fail(err, "instances[%u]: mesh %u out of range", i, s->instances[i].mesh);
        if (!finite_nd(s->instances[i].world, 16))
            return fail(err, "instances[%u] (node \"%s\"): non-finite matrix", i,
                        s->instances[i].node_name ? s->instances[i].node_name : "");
    }
    for (uint32_t i = 0; i < s->light_count; i++) {
        const elm_light *l = &s->lights[i];
        const char *n = l->name ? l->name : "";
        if (l->type < ELM_LIGHT_POINT || l->type > ELM_LIGHT_DIRECTIONAL)
            return fail(err, "light \"%s\": unknown type", n);
        if (!finite_nd(l->position, 3) || !finite_nd(l->direction, 3) || !finite_nd(l->up, 3) ||
            !finite_n(l->color, 3) || !isfinite(l->intensity) || !isfinite(l->range))
            return fail(err, "light \"%s\": non-finite value", n);
        if (fabs(len3(l->direction) - 1.0) > 1e-6 || fabs(len3(l->up) - 1.0) > 1e-6)
            return fail(err, "light \"%s\": direction and up must be unit vectors", n);
        double d = l->direction[0] * l->up[0] + l->direction[1] * l->up[1] + l->direction[2] * l->up[2];
        if (fabs(d) > 1e-6)
            return fail(err, "light \"%s\": up is not orthogonal to direction", n);
        if (l->intensity < 0 || l->range < 0 || l->color[0] < 0 || l->color[1] < 0 || l->color[2] < 0)
            return fail(err, "light \"%s\": negative intensity, colour or range", n);
        if (l->type == ELM_LIGHT_SPOT &&
            !(l->outer_cone > 0 && l->outer_cone <= M_PI / 2 + 1e-6 && l->inner_cone >= 0 && l->inner_cone <= l->outer_cone))
            return fail(err, "light \"%s\": spot cone angles must satisfy 0 <= inner <= outer <= pi/2, outer > 0", n);
        if (l->cookie != ELM_COOKIE_NONE) {
            int faces = l->cookie == ELM_COOKIE_CUBE ? 6 : 1;
            if (l->cookie > ELM_COOKIE_EQUIRECT ||
                (l->cookie == ELM_COOKIE_PROJECT) != (l->type != ELM_LIGHT_POINT))
                return fail(err, "light \"%s\": texture kind %d does not fit a %s light", n, (int)l->cookie,
                            l->type == ELM_LIGHT_POINT ? "point" : "spot or directional");
            for (int k = 0; k < faces; k++) {
                if (l->cookie_images[k] >= s->image_count)
                    return fail(err, "light \"%s\": texture image %u out of range", n, l->cookie_images[k]);
                const elm_image *a = &s->images[l->cookie_images[k]], *b = &s->images[l->cookie_images[0]];
                if (faces == 6 && (a->width != a->height || a->width != b->width))
                    return fail(err, "light \"%s\": cube texture faces must be square and of one size", n);
            }
            if (!finite_n(l->cookie_scale, 3) || l->cookie_scale[0] < 0 || l->cookie_scale[1] < 0 || l->cookie_scale[2] < 0)
                return fail(err, "light \"%s\": texture scale must be finite and >= 0", n);
            if (l->type == ELM_LIGHT_DIRECTIONAL && !(l->cookie_extent[0] > 0 && l->cookie_extent[1] > 0 &&
                                                      finite_nd(l->cookie_extent, 2)))
                return fail(err, "light \"%s\": texture extent must be finite and > 0", n);
        }
        for (uint32_t j = 0; j < i; j++)
            if (strcmp(n, s->lights[j].name ? s->lights[j].name : "") == 0)
                return fail(err, "light \"%s\": name not unique", n);
    }
    return ELM_OK;
}

void elm_box_transform(const double m[16], const float bmin[3], const float bmax[3],
                       double out_min[3], double out_max[3])
{
    for (int c = 0; c < 8; c++) {
        double p[3] = { (c & 1) ? bmax[0] : bmin[0], (c & 2) ? bmax[1] : bmin[1], (c & 4) ? bmax[2] : bmin[2] };
        double w[3];
        elm_mat4_transform_point(m, p, w);
        for (int k = 0; k < 3; k++) {
            if (w[k] < out_min[k]) out_min[k] = w[k];
            if (w[k] > out_max[k]) out_max[k] = w[k];
        }
    }
}

int elm_scene_bounds(const elm_scene *s, double out_min[3], double out_max[3])
{
    int any = 0;
    for (int k = 0; k < 3; k++) {
        out_min[k] = INFINITY;
        out_max[k] = -INFINITY;
    }
    for (uint32_t i = 0; i < s->instance_count; i++) {
        const elm_mesh *m = &s->meshes[s->instances[i].mesh];
        for (uint32_t p = 0; p < m->primitive_count; p++) {
            const elm_primitive *pr = &m->primitives[p];
            if (!pr->index_count)
                continue;
            elm_box_transform(s->instances[i].world, pr->bounds_min, pr->bounds_max, out_min, out_max);
            any = 1;
        }
    }
    if (!any)
        for (int k = 0; k < 3; k++)
            out_min[k] = out_max[k] = 0.0;
    return any;
}

uint64_t elm_scene_triangle_count(const elm_scene *s)
{
    uint64_t n = 0;
    for (uint32_t i = 0; i < s->instance_count; i++) {
        const elm_mesh *m = &s->meshes[s->instances[i].mesh];
        for (uint32_t p = 0; p < m->primitive_count; p++)
            n += m->primitives[p].index_count / 3;
    }
    return n;
}

const elm_material *elm_material_default(void)
{
    /* glTF 2.0, 3.9.6: the default material is opaque white, metallic and
     * rough factors 1, no textures, single-sided. */
    static const elm_material def = {
        .name = "",
        .base_color = { 1, 1, 1, 1 },
        .base_color_texture = { -1, 0, { 1, 0, 0, 1, 0, 0 } },
        .emissive_texture = { -1, 0, { 1, 0, 0, 1, 0, 0 } },
        .alpha_mode = ELM_ALPHA_OPAQUE,
        .alpha_cutoff = 0.5f,
        .metallic = 1,
        .roughness = 1,
        .metallic_roughness_texture = { -1, 0, { 1, 0, 0, 1, 0, 0 } },
        .normal_texture = { -1, 0, { 1, 0, 0, 1, 0, 0 } },
        .normal_scale = 1,
        .occlusion_texture = { -1, 0, { 1, 0, 0, 1, 0, 0 } },
        .occlusion_strength = 1,
    };
    return &def;
}
