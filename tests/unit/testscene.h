/* testscene.h - analytic test scenes built in memory through the public
 * API: planes, UV spheres and boxes with known geometry. */
#ifndef ELM_TESTSCENE_H
#define ELM_TESTSCENE_H
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../../core/elm.h"

__attribute__((unused)) static uint32_t ts_add_material(elm_scene *s, float r, float g, float b)
{
    s->materials = realloc(s->materials, (s->material_count + 1) * sizeof *s->materials);
    elm_material *m = &s->materials[s->material_count];
    *m = *elm_material_default();  /* glTF's defaults: no textures (-1), identity transforms */
    m->name = elm_scene_strdup("test");
    m->base_color[0] = r; m->base_color[1] = g; m->base_color[2] = b; m->base_color[3] = 1;
    m->base_color_texture.texture = -1;
    m->emissive_texture.texture = -1;
    m->alpha_cutoff = 0.5f;
    return s->material_count++;
}

/* Adds a mesh with one primitive of nv vertices / ni indices (allocated,
 * to be filled by the caller) and one instance with world = identity. */
__attribute__((unused)) static elm_primitive *ts_add_mesh(elm_scene *s, uint32_t nv, uint32_t ni, int32_t material)
{
    s->meshes = realloc(s->meshes, (s->mesh_count + 1) * sizeof *s->meshes);
    elm_mesh *m = &s->meshes[s->mesh_count];
    m->name = elm_scene_strdup("mesh");
    m->primitive_count = 1;
    m->primitives = calloc(1, sizeof *m->primitives);
    elm_primitive *p = m->primitives;
    p->vertex_count = nv;
    p->positions = calloc(3 * nv, sizeof(float));
    p->normals = calloc(3 * nv, sizeof(float));
    p->index_count = ni;
    p->indices = calloc(ni, sizeof(uint32_t));
    p->material = material;
    s->instances = realloc(s->instances, (s->instance_count + 1) * sizeof *s->instances);
    elm_instance *in = &s->instances[s->instance_count++];
    in->mesh = s->mesh_count++;
    elm_mat4_identity(in->world);
    in->node_name = elm_scene_strdup("node");
    return p;
}

__attribute__((unused)) static void ts_bounds(elm_primitive *p)
{
    for (int k = 0; k < 3; k++) {
        p->bounds_min[k] = INFINITY;
        p->bounds_max[k] = -INFINITY;
    }
    for (uint32_t i = 0; i < p->vertex_count; i++)
        for (int k = 0; k < 3; k++) {
            float v = p->positions[3 * i + k];
            if (v < p->bounds_min[k]) p->bounds_min[k] = v;
            if (v > p->bounds_max[k]) p->bounds_max[k] = v;
        }
}

/* Horizontal square at height y, half size h, normal +Y (CCW from above). */
__attribute__((unused)) static void ts_plane_y(elm_scene *s, double y, double h, int32_t material)
{
    elm_primitive *p = ts_add_mesh(s, 4, 6, material);
    const float v[12] = { -h, y, -h,  -h, y, h,  h, y, h,  h, y, -h };
    memcpy(p->positions, v, sizeof v);
    for (int i = 0; i < 4; i++) p->normals[3 * i + 1] = 1;
    const uint32_t idx[6] = { 0, 1, 2, 0, 2, 3 };
    memcpy(p->indices, idx, sizeof idx);
    ts_bounds(p);
}

/* UV sphere with smooth normals. */
__attribute__((unused)) static void ts_sphere(elm_scene *s, const double c[3], double r, int seg, int rings, int32_t material)
{
    uint32_t nv = (uint32_t)((seg + 1) * (rings + 1));
    uint32_t ni = (uint32_t)(seg * rings * 6);
    elm_primitive *p = ts_add_mesh(s, nv, ni, material);
    uint32_t k = 0;
    for (int j = 0; j <= rings; j++) {
        double th = M_PI * j / rings;
        for (int i = 0; i <= seg; i++, k++) {
            double ph = 2 * M_PI * i / seg;
            double n[3] = { sin(th) * cos(ph), cos(th), -sin(th) * sin(ph) };
            for (int a = 0; a < 3; a++) {
                p->normals[3 * k + a] = (float)n[a];
                p->positions[3 * k + a] = (float)(c[a] + r * n[a]);
            }
        }
    }
    k = 0;
    for (int j = 0; j < rings; j++)
        for (int i = 0; i < seg; i++) {
            uint32_t a = (uint32_t)(j * (seg + 1) + i), b = a + (uint32_t)seg + 1;
            /* CCW seen from outside */
            p->indices[k++] = a; p->indices[k++] = b; p->indices[k++] = a + 1;
            p->indices[k++] = a + 1; p->indices[k++] = b; p->indices[k++] = b + 1;
        }
    ts_bounds(p);
}

/* Axis-aligned box lo..hi with outward faces (4 vertices per face). */
__attribute__((unused)) static void ts_box(elm_scene *s, const double lo[3], const double hi[3], int32_t mat)
{
    elm_primitive *p = ts_add_mesh(s, 24, 36, mat);
    static const int f4[6][4][3] = {
        { { 1, 0, 0 }, { 1, 1, 0 }, { 1, 1, 1 }, { 1, 0, 1 } }, { { 0, 0, 1 }, { 0, 1, 1 }, { 0, 1, 0 }, { 0, 0, 0 } },
        { { 0, 1, 0 }, { 0, 1, 1 }, { 1, 1, 1 }, { 1, 1, 0 } }, { { 0, 0, 1 }, { 0, 0, 0 }, { 1, 0, 0 }, { 1, 0, 1 } },
        { { 0, 0, 1 }, { 1, 0, 1 }, { 1, 1, 1 }, { 0, 1, 1 } }, { { 1, 0, 0 }, { 0, 0, 0 }, { 0, 1, 0 }, { 1, 1, 0 } },
    };
    static const float nn[6][3] = { { 1, 0, 0 }, { -1, 0, 0 }, { 0, 1, 0 }, { 0, -1, 0 }, { 0, 0, 1 }, { 0, 0, -1 } };
    for (int f = 0; f < 6; f++) {
        for (int c = 0; c < 4; c++)
            for (int k = 0; k < 3; k++) {
                p->positions[3 * (4 * f + c) + k] = (float)(f4[f][c][k] ? hi[k] : lo[k]);
                p->normals[3 * (4 * f + c) + k] = nn[f][k];
            }
        uint32_t b = (uint32_t)(4 * f);
        const uint32_t idx[6] = { b, b + 1, b + 2, b, b + 2, b + 3 };
        memcpy(p->indices + 6 * f, idx, sizeof idx);
    }
    ts_bounds(p);
}

__attribute__((unused)) static elm_light *ts_add_light(elm_scene *s, elm_light_type type, const char *name)
{
    s->lights = realloc(s->lights, (s->light_count + 1) * sizeof *s->lights);
    elm_light *l = &s->lights[s->light_count++];
    memset(l, 0, sizeof *l);
    l->name = elm_scene_strdup(name);
    l->type = type;
    l->color[0] = l->color[1] = l->color[2] = 1;
    l->intensity = 1;
    l->direction[2] = -1;
    l->up[1] = 1;
    l->outer_cone = (float)(M_PI / 4);
    return l;
}
#endif
