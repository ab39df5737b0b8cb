/* elm-pareto - the time-against-error benchmark of elm (make bench).
 *
 * For one scene, camera and each chosen light:
 *   1. the reference (libelmref, Embree): BVH build and render times
 *      (medians of --runs), its image and masks for that light alone;
 *   2. for every bake setting (resolution, depth encoding, bias): the bake
 *      (elm_bake_run: render + readback + encode) and the file write
 *      (elm_map_write_fd, the format elm-bake writes), each a median; the
 *      file's size; the map read back with elm_map_read, so that PNG8 and
 *      PNG16 carry their real quantisation;
 *   3. for every filter (nearest, pcf:R): elm_final_pass_render's time
 *      (median; the per-camera cost: the final pass's scene upload is
 *      done once, like the bake's), then every metric of elm_compare
 *      against the reference.
 * One CSV row per point, appended to --csv; points on the Pareto front of
 * each (time, error) pair are flagged. The sweep is a star around the
 * defaults (1024, exr, bias 0.5,1,0, pcf:0) plus the encodings at the
 * largest resolution of the sweep and the bias options; every bake is
 * applied with every filter.
 *
 * Same process, same machine, same run: all ratios are fair. This is a
 * test tool, not an installed program; its options are in usage().
 */
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "../../ref/ref.h"
#include "../../formats/formats.h"

#define MAX_LIST 32

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp_d);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static void quiet_log(void *user, int level, const char *msg)
{
    (void)user;
    if (level <= 0)
        fprintf(stderr, "elm-pareto: %s\n", msg);
}

static void usage(void)
{
    fprintf(stderr,
        "usage: elm-pareto [--lights FILE] [--light NAME]... [--camera C | --eye X,Y,Z --target X,Y,Z\n"
        "                  [--up X,Y,Z] [--fov DEG]] [--size WxH] [--res 256,512,...]\n"
        "                  [--formats png8,png16,exr,exr-float] [--format-res N]\n"
        "                  [--biases C:S:A,...] [--filters nearest,pcf0,pcf1,...] [--runs N]\n"
        "                  [--tag NAME] [--csv FILE] [--tmp DIR] [-j N] [--builtin spot|sun|plane:DEG]\n"
        "                  [--paper 256,512,1024|none] [--paper-biases STEPS,...] [--near Z] [--far Z]\n"
        "                  SCENE|-\n"
        "--paper: the paper's pipeline (elm_paper_bake + elm_paper_apply) at these map\n"
        "sizes, as format and filter \"paper\", bias in 8-bit depth steps (default 1.5).\n");
}

/* ------------------------------------------------------------ builtin scenes */

static elm_primitive *add_mesh(elm_scene *s, uint32_t nv, uint32_t ni, int32_t material)
{
    s->meshes = realloc(s->meshes, (s->mesh_count + 1) * sizeof *s->meshes);
    elm_mesh *m = &s->meshes[s->mesh_count];
    m->name = elm_scene_strdup("mesh");
    m->primitive_count = 1;
    m->primitives = calloc(1, sizeof *m->primitives);
    elm_primitive *p = m->primitives;
    p->vertex_count = nv;
    p->positions = calloc(3 * (size_t)nv, sizeof(float));
    p->normals = calloc(3 * (size_t)nv, sizeof(float));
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

static void bounds(elm_primitive *p)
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

static int32_t add_material(elm_scene *s, float r, float g, float b, int double_sided)
{
    s->materials = realloc(s->materials, (s->material_count + 1) * sizeof *s->materials);
    elm_material *m = &s->materials[s->material_count];
    *m = *elm_material_default();  /* glTF's defaults: no textures (-1), identity transforms */
    m->name = elm_scene_strdup("bench");
    m->base_color[0] = r; m->base_color[1] = g; m->base_color[2] = b; m->base_color[3] = 1;
    m->base_color_texture.texture = -1;
    m->emissive_texture.texture = -1;
    m->alpha_cutoff = 0.5f;
    m->double_sided = double_sided;
    return (int32_t)s->material_count++;
}

/* Axis-aligned box with outward faces. */
static void add_box(elm_scene *s, const double lo[3], const double hi[3], int32_t mat)
{
    elm_primitive *p = add_mesh(s, 24, 36, mat);
    static const int faces[6][4][3] = {
        { { 1, 0, 0 }, { 1, 1, 0 }, { 1, 1, 1 }, { 1, 0, 1 } }, { { 0, 0, 1 }, { 0, 1, 1 }, { 0, 1, 0 }, { 0, 0, 0 } },
        { { 0, 1, 0 }, { 0, 1, 1 }, { 1, 1, 1 }, { 1, 1, 0 } }, { { 0, 0, 1 }, { 0, 0, 0 }, { 1, 0, 0 }, { 1, 0, 1 } },
        { { 0, 0, 1 }, { 1, 0, 1 }, { 1, 1, 1 }, { 0, 1, 1 } }, { { 1, 0, 0 }, { 0, 0, 0 }, { 0, 1, 0 }, { 1, 1, 0 } },
    };
    static const float normals[6][3] = { { 1, 0, 0 }, { -1, 0, 0 }, { 0, 1, 0 }, { 0, -1, 0 }, { 0, 0, 1 }, { 0, 0, -1 } };
    for (int f = 0; f < 6; f++) {
        for (int c = 0; c < 4; c++)
            for (int k = 0; k < 3; k++) {
                p->positions[3 * (4 * f + c) + k] = (float)(faces[f][c][k] ? hi[k] : lo[k]);
                p->normals[3 * (4 * f + c) + k] = normals[f][k];
            }
        const uint32_t b = (uint32_t)(4 * f);
        const uint32_t idx[6] = { b, b + 1, b + 2, b, b + 2, b + 3 };
        memcpy(p->indices + 6 * f, idx, sizeof idx);
    }
    bounds(p);
}

static void add_sphere(elm_scene *s, const double c[3], double r, int seg, int rings, int32_t mat)
{
    uint32_t nv = (uint32_t)((seg + 1) * (rings + 1)), ni = (uint32_t)(seg * rings * 6);
    elm_primitive *p = add_mesh(s, nv, ni, mat);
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
            p->indices[k++] = a; p->indices[k++] = b; p->indices[k++] = a + 1;
            p->indices[k++] = a + 1; p->indices[k++] = b; p->indices[k++] = b + 1;
        }
    bounds(p);
}

/* "plane:DEG": the stress suite's acne case (tests/unit/test_stress.c): a
 * 4 m square of two triangles, nothing on it, lit by a spot 5 m from its
 * centre at DEG degrees off the normal (cone 0.4 / 0.5 rad). Every shadowed
 * pixel is acne. */
static elm_scene *builtin_plane(double deg)
{
    elm_scene *s;
    if (elm_scene_create(&s) != ELM_OK)
        return NULL;
    elm_primitive *p = add_mesh(s, 4, 6, add_material(s, 0.8f, 0.8f, 0.8f, 0));
    const float q[4][3] = { { -2, 0, 2 }, { 2, 0, 2 }, { 2, 0, -2 }, { -2, 0, -2 } };
    for (int i = 0; i < 4; i++)
        for (int k = 0; k < 3; k++) {
            p->positions[3 * i + k] = q[i][k];
            p->normals[3 * i + k] = k == 1 ? 1.0f : 0.0f;
        }
    const uint32_t idx[6] = { 0, 1, 2, 0, 2, 3 };
    memcpy(p->indices, idx, sizeof idx);
    bounds(p);
    s->lights = calloc(1, sizeof *s->lights);
    elm_light *l = &s->lights[0];
    s->light_count = 1;
    l->name = elm_scene_strdup("Spot");
    l->type = ELM_LIGHT_SPOT;
    l->color[0] = l->color[1] = l->color[2] = 1;
    l->intensity = 40;
    l->inner_cone = 0.4f;
    l->outer_cone = 0.5f;
    double th = deg * M_PI / 180;
    l->position[0] = 5 * sin(th); l->position[1] = 5 * cos(th); l->position[2] = 0;
    double n = 0;
    for (int k = 0; k < 3; k++) { l->direction[k] = -l->position[k]; n += l->direction[k] * l->direction[k]; }
    for (int k = 0; k < 3; k++) l->direction[k] /= sqrt(n);
    double a[3] = { 0, 0, 1 };
    double dd = a[0] * l->direction[0] + a[1] * l->direction[1] + a[2] * l->direction[2], un = 0;
    for (int k = 0; k < 3; k++) { l->up[k] = a[k] - dd * l->direction[k]; un += l->up[k] * l->up[k]; }
    for (int k = 0; k < 3; k++) l->up[k] /= sqrt(un);
    snprintf(s->digest, sizeof s->digest, "%016x", 0x91a4e);
    return s;
}

/* "stage": a 10 m floor, a box resting on it (contact shadows), a sphere
 * on a pedestal (a curved shadow and a terminator), a thin wall 2 cm
 * thick, and a 1 cm pole; lit by a spot (type spot) or the sun. */
static elm_scene *builtin_stage(const char *kind)
{
    elm_scene *s;
    if (elm_scene_create(&s) != ELM_OK)
        return NULL;
    int32_t grey = add_material(s, 0.7f, 0.7f, 0.7f, 0), red = add_material(s, 0.8f, 0.3f, 0.2f, 0);
    int32_t blue = add_material(s, 0.3f, 0.4f, 0.8f, 0), white = add_material(s, 0.9f, 0.9f, 0.9f, 0);
    const double flo[3] = { -5, -0.1, -5 }, fhi[3] = { 5, 0, 5 };
    add_box(s, flo, fhi, grey);
    const double blo[3] = { -1.6, 0, -0.8 }, bhi[3] = { -0.6, 1.0, 0.2 };
    add_box(s, blo, bhi, red);
    const double plo[3] = { 0.8, 0, -0.4 }, phi[3] = { 1.2, 0.6, 0.0 };
    add_box(s, plo, phi, white);
    const double sc[3] = { 1.0, 1.1, -0.2 };
    add_sphere(s, sc, 0.5, 96, 48, blue);
    const double wlo[3] = { -0.3, 0, -2.0 }, whi[3] = { 0.3, 1.5, -1.98 };
    add_box(s, wlo, whi, white);
    const double polo[3] = { 0.2, 0, 1.0 }, pohi[3] = { 0.21, 1.2, 1.01 };
    add_box(s, polo, pohi, white);
    s->lights = calloc(1, sizeof *s->lights);
    elm_light *l = &s->lights[0];
    s->light_count = 1;
    l->color[0] = l->color[1] = l->color[2] = 1;
    if (strcmp(kind, "sun") == 0) {
        l->name = elm_scene_strdup("Sun");
        l->type = ELM_LIGHT_DIRECTIONAL;
        double d[3] = { 0.45, -0.75, 0.5 };
        double n = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        for (int k = 0; k < 3; k++) l->direction[k] = d[k] / n;
        l->intensity = 3;
    } else {
        l->name = elm_scene_strdup("Key");
        l->type = ELM_LIGHT_SPOT;
        l->position[0] = -2.5; l->position[1] = 4.0; l->position[2] = 2.5;
        double t[3] = { 0.2, 0, -0.6 }, d[3];
        for (int k = 0; k < 3; k++) d[k] = t[k] - l->position[k];
        double n = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        for (int k = 0; k < 3; k++) l->direction[k] = d[k] / n;
        l->inner_cone = 0.45f;
        l->outer_cone = 0.6f;
        l->intensity = 40;
    }
    /* up: any unit vector orthogonal to the direction */
    double a[3] = { 0, 1, 0 };
    if (fabs(l->direction[1]) > 0.9) { a[0] = 1; a[1] = 0; }
    double dd = a[0] * l->direction[0] + a[1] * l->direction[1] + a[2] * l->direction[2], un = 0;
    for (int k = 0; k < 3; k++) { l->up[k] = a[k] - dd * l->direction[k]; un += l->up[k] * l->up[k]; }
    for (int k = 0; k < 3; k++) l->up[k] /= sqrt(un);
    snprintf(s->digest, sizeof s->digest, "%016x", 0x57a6e);
    return s;
}

/* ------------------------------------------------------------ the sweep */

typedef struct bias { double c, s, a; } bias;
typedef struct bake_pt { uint32_t res; elm_out_format fmt; bias b; int paper; } bake_pt;
typedef struct filt { elm_shadow_filter f; uint32_t r; } filt;

typedef struct row {
    bake_pt bp;
    filt fl;
    int is_default;
    double bake_s, write_s, read_s, apply_s;
    unsigned long long bytes;
    elm_mask_metrics mm;
    elm_radiance_metrics rm;
    int pf[4];
} row;

static const char *fmt_name(elm_out_format f)
{
    if ((int)f < 0)
        return "paper";
    return f == ELM_FORMAT_PNG8 ? "png8" : f == ELM_FORMAT_PNG16 ? "png16" : f == ELM_FORMAT_EXR_FLOAT ? "exr-float" : "exr";
}

static int parse_fmt(const char *s, elm_out_format *f)
{
    if (!strcmp(s, "png8")) *f = ELM_FORMAT_PNG8;
    else if (!strcmp(s, "png16")) *f = ELM_FORMAT_PNG16;
    else if (!strcmp(s, "exr")) *f = ELM_FORMAT_EXR;
    else if (!strcmp(s, "exr-float")) *f = ELM_FORMAT_EXR_FLOAT;
    else return 0;
    return 1;
}

static int split(char *s, char **out, int max)
{
    int n = 0;
    for (char *t = strtok(s, ","); t && n < max; t = strtok(NULL, ","))
        out[n++] = t;
    return n;
}

static void filt_name(const filt *f, char *buf, size_t n)
{
    if ((int)f->f < 0)
        snprintf(buf, n, "paper");
    else if (f->f == ELM_SHADOW_NEAREST)
        snprintf(buf, n, "nearest");
    else
        snprintf(buf, n, "pcf%u", f->r);
}

/* Marks the points no other point beats in both time and error. */
static void pareto(row *rows, int n, int which, double (*t)(const row *), double (*e)(const row *))
{
    for (int i = 0; i < n; i++) {
        int dominated = 0;
        for (int j = 0; j < n && !dominated; j++) {
            if (j == i)
                continue;
            double ti = t(&rows[i]), tj = t(&rows[j]), ei = e(&rows[i]), ej = e(&rows[j]);
            dominated = tj <= ti && ej <= ei && (tj < ti || ej < ei);
        }
        rows[i].pf[which] = !dominated;
    }
}

static double t_total(const row *r) { return r->bake_s + r->write_s + r->read_s + r->apply_s; }
static double t_apply(const row *r) { return r->apply_s; }
static double e_mask(const row *r) { return r->mm.mismatch_out_pct; }
static double e_rad(const row *r) { return r->rm.rel_rmse; }

int main(int argc, char **argv)
{
    const char *lights_file = NULL, *camera_sel = NULL, *tag = NULL, *csv_path = NULL, *tmp = "/tmp", *builtin = NULL;
    const char *select[MAX_LIST];
    int nselect = 0, runs = 3, threads = 2, have_eye = 0;
    double eye[3] = { 0 }, target[3] = { 0 }, up[3] = { 0, 1, 0 }, fov = 50;
    uint32_t W = 640, H = 0, format_res = 0;
    char res_s[256] = "256,512,1024,2048,4096,8192", fmt_s[128] = "png8,png16,exr,exr-float";
    char bias_s[256] = "0:0:0,0.25:0.5:0,0.5:1:0,1:2:0,2:4:0,0.5:0:0,0:1:0", filt_s[128] = "nearest,pcf0,pcf1,pcf2,pcf4";
    enum { O_LIGHTS = 256, O_LIGHT, O_CAMERA, O_EYE, O_TARGET, O_UP, O_FOV, O_SIZE, O_RES, O_FORMATS, O_FRES,
           O_BIASES, O_FILTERS, O_RUNS, O_TAG, O_CSV, O_TMP, O_BUILTIN, O_PAPER, O_PAPER_BIASES, O_NEAR, O_FAR };
    char paper_s[128] = "256,512,1024", paper_bias_s[128] = "";
    double fix_near = 0, fix_far = 0;
    snprintf(paper_bias_s, sizeof paper_bias_s, "%g", ELM_PAPER_DEFAULT_BIAS);
    static const struct option opts[] = {
        { "lights", 1, NULL, O_LIGHTS }, { "light", 1, NULL, O_LIGHT }, { "camera", 1, NULL, O_CAMERA },
        { "eye", 1, NULL, O_EYE }, { "target", 1, NULL, O_TARGET }, { "up", 1, NULL, O_UP },
        { "fov", 1, NULL, O_FOV }, { "size", 1, NULL, O_SIZE }, { "res", 1, NULL, O_RES },
        { "formats", 1, NULL, O_FORMATS }, { "format-res", 1, NULL, O_FRES }, { "biases", 1, NULL, O_BIASES },
        { "filters", 1, NULL, O_FILTERS }, { "runs", 1, NULL, O_RUNS }, { "tag", 1, NULL, O_TAG },
        { "csv", 1, NULL, O_CSV }, { "tmp", 1, NULL, O_TMP }, { "builtin", 1, NULL, O_BUILTIN },
        { "paper", 1, NULL, O_PAPER }, { "paper-biases", 1, NULL, O_PAPER_BIASES },
        { "near", 1, NULL, O_NEAR }, { "far", 1, NULL, O_FAR },
        { NULL, 0, NULL, 0 }
    };
    int c;
    while ((c = getopt_long(argc, argv, "j:", opts, NULL)) != -1) {
        switch (c) {
        case O_LIGHTS: lights_file = optarg; break;
        case O_LIGHT: if (nselect < MAX_LIST) select[nselect++] = optarg; break;
        case O_CAMERA: camera_sel = optarg; break;
        case O_EYE: have_eye = sscanf(optarg, "%lf,%lf,%lf", &eye[0], &eye[1], &eye[2]) == 3; break;
        case O_TARGET: sscanf(optarg, "%lf,%lf,%lf", &target[0], &target[1], &target[2]); break;
        case O_UP: sscanf(optarg, "%lf,%lf,%lf", &up[0], &up[1], &up[2]); break;
        case O_FOV: fov = atof(optarg); break;
        case O_SIZE: if (sscanf(optarg, "%ux%u", &W, &H) < 1) { usage(); return 2; } break;
        case O_RES: snprintf(res_s, sizeof res_s, "%s", optarg); break;
        case O_FORMATS: snprintf(fmt_s, sizeof fmt_s, "%s", optarg); break;
        case O_FRES: format_res = (uint32_t)atoi(optarg); break;
        case O_BIASES: snprintf(bias_s, sizeof bias_s, "%s", optarg); break;
        case O_FILTERS: snprintf(filt_s, sizeof filt_s, "%s", optarg); break;
        case O_RUNS: runs = atoi(optarg); break;
        case O_TAG: tag = optarg; break;
        case O_CSV: csv_path = optarg; break;
        case O_TMP: tmp = optarg; break;
        case O_BUILTIN: builtin = optarg; break;
        case O_PAPER: snprintf(paper_s, sizeof paper_s, "%s", optarg); break;
        case O_PAPER_BIASES: snprintf(paper_bias_s, sizeof paper_bias_s, "%s", optarg); break;
        case O_NEAR: fix_near = atof(optarg); break;
        case O_FAR: fix_far = atof(optarg); break;
        case 'j': threads = atoi(optarg); break;
        default: usage(); return 2;
        }
    }
    if (runs < 1 || runs > 99 || threads < 1 || (!builtin && optind != argc - 1)) {
        usage();
        return 2;
    }
    const elm_log log = { quiet_log, NULL };
    elm_scene *scene = NULL;
    elm_error err = { 0 };
    elm_limits limits = { 0 };
    elm_limits_resolve(&limits);
    if (builtin) {
        scene = strncmp(builtin, "plane:", 6) == 0 ? builtin_plane(atof(builtin + 6)) : builtin_stage(builtin);
    } else {
        elm_gltf_desc gd;
        memset(&gd, 0, sizeof gd);
        gd.path = argv[optind];
        gd.limits = limits;
        gd.log = log;
        if (elm_gltf_load(&gd, &scene, &err) != ELM_OK) {
            fprintf(stderr, "elm-pareto: %s\n", err.message);
            return 3;
        }
        if (lights_file && elm_lights_file_apply(lights_file, &limits, scene, NULL, &err) != ELM_OK) {
            fprintf(stderr, "elm-pareto: %s\n", err.message);
            return 3;
        }
    }
    if (!scene || elm_scene_validate(scene, &err) != ELM_OK) {
        fprintf(stderr, "elm-pareto: invalid scene: %s\n", err.message);
        return 3;
    }
    if (!tag)
        tag = builtin ? builtin : argv[optind];

    /* camera */
    double view[16], proj[16];
    if (have_eye) {
        double d[3] = { target[0] - eye[0], target[1] - eye[1], target[2] - eye[2] };
        double n = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        for (int k = 0; k < 3; k++) d[k] /= n;
        if (!H) H = (uint32_t)lrint(W * 0.75);
        elm_mat4_look_dir(eye, d, up, view);
        double lo[3], hi[3], dn = 0;
        elm_scene_bounds(scene, lo, hi);
        for (int k = 0; k < 3; k++) {
            double e = eye[k] < lo[k] ? lo[k] - eye[k] : eye[k] > hi[k] ? eye[k] - hi[k] : 0;
            dn += e * e;
        }
        double znear = fmax(0.9 * sqrt(dn), 1e-4 * (hi[0] - lo[0] + hi[1] - lo[1] + hi[2] - lo[2]));
        elm_mat4_perspective(fov * M_PI / 180, (double)W / H, znear, 0.0, proj);
    } else {
        if (!scene->camera_count) {
            fprintf(stderr, "elm-pareto: no camera: give --eye/--target\n");
            return 2;
        }
        uint32_t ci = 0;
        for (uint32_t k = 0; camera_sel && k < scene->camera_count; k++)
            if (!strcmp(scene->cameras[k].name, camera_sel))
                ci = k;
        const elm_camera *cam = &scene->cameras[ci];
        if (!H) H = cam->aspect > 0 ? (uint32_t)lrint(W / cam->aspect) : (uint32_t)lrint(W * 0.75);
        if (elm_camera_matrices(cam, W, H, view, proj, NULL) != ELM_OK) {
            fprintf(stderr, "elm-pareto: bad camera\n");
            return 3;
        }
    }

    /* the sweep */
    char *tok[MAX_LIST];
    uint32_t resl[MAX_LIST];
    int nres = 0, nfmt = 0, nbias = 0, nfilt = 0;
    elm_out_format fmts[MAX_LIST];
    bias biases[MAX_LIST];
    filt filts[MAX_LIST];
    int n = split(res_s, tok, MAX_LIST);
    for (int i = 0; i < n; i++) if (atoi(tok[i]) > 0) resl[nres++] = (uint32_t)atoi(tok[i]);   /* "none": no elm points */
    n = split(fmt_s, tok, MAX_LIST);
    for (int i = 0; i < n; i++) if (parse_fmt(tok[i], &fmts[nfmt])) nfmt++;
    n = split(bias_s, tok, MAX_LIST);
    for (int i = 0; i < n; i++)
        if (sscanf(tok[i], "%lf:%lf:%lf", &biases[nbias].c, &biases[nbias].s, &biases[nbias].a) == 3) nbias++;
    n = split(filt_s, tok, MAX_LIST);
    for (int i = 0; i < n; i++) {
        if (!strcmp(tok[i], "nearest")) filts[nfilt++] = (filt){ ELM_SHADOW_NEAREST, 0 };
        else if (!strncmp(tok[i], "pcf", 3)) filts[nfilt++] = (filt){ ELM_SHADOW_PCF, (uint32_t)atoi(tok[i] + 3) };
    }
    /* the paper's pipeline: resolutions x biases (8-bit steps) */
    uint32_t paper_res[MAX_LIST];
    double paper_b[MAX_LIST];
    int npres = 0, npb = 0;
    if (strcmp(paper_s, "none") != 0) {
        n = split(paper_s, tok, MAX_LIST);
        for (int i = 0; i < n; i++) paper_res[npres++] = (uint32_t)atoi(tok[i]);
        n = split(paper_bias_s, tok, MAX_LIST);
        for (int i = 0; i < n; i++) paper_b[npb++] = atof(tok[i]);
    }
    const bias defb = { 0.5, 1.0, 0.0 };
    uint32_t maxres = 0;
    for (int i = 0; i < nres; i++) if (resl[i] > maxres) maxres = resl[i];
    if (!format_res) format_res = maxres;

    FILE *csv = csv_path ? fopen(csv_path, "a") : stdout;
    if (!csv) {
        fprintf(stderr, "elm-pareto: %s: %s\n", csv_path, strerror(errno));
        return 4;
    }
    elm_context *ctx = NULL;
    if (elm_context_create(&(elm_context_desc){ log, threads > 2 ? 2 : threads, { NULL, NULL }, ELM_GL_AUTO }, &ctx) != ELM_OK)
        return 5;
    elm_final_pass *pass = NULL;
    if (elm_context_upload(ctx, scene) != ELM_OK || elm_final_pass_create(ctx, scene, &log, &pass) != ELM_OK)
        return 5;
    elm_paper *pctx = NULL;
    if (npres && elm_paper_create(&(elm_context_desc){ .log = log, .threads = threads > 2 ? 2 : threads }, &pctx) != ELM_OK)
        return 5;
    const size_t npx = (size_t)W * H;
    float *ref_px = malloc(npx * 4 * sizeof(float)), *elm_px = malloc(npx * 4 * sizeof(float));
    float *tpp = malloc(npx * sizeof(float));
    uint8_t *ref_m = malloc(npx), *elm_m = malloc(npx);
    double *pos = malloc(npx * 3 * sizeof(double));
    uint8_t *hit = malloc(npx);
    if (!ref_px || !elm_px || !tpp || !ref_m || !elm_m || !pos || !hit)
        return 1;

    for (uint32_t li = 0; li < scene->light_count; li++) {
        const elm_light *L = &scene->lights[li];
        int take = !nselect;
        for (int i = 0; i < nselect; i++) take |= !strcmp(select[i], L->name);
        if (!take)
            continue;
        const char *type = L->type == ELM_LIGHT_SPOT ? "spot" : L->type == ELM_LIGHT_POINT ? "point" : "directional";
        /* warm-up (shader compilation, first-touch allocations): untimed */
        {
            elm_bake_desc wd0;
            memset(&wd0, 0, sizeof wd0);
            wd0.resolution = 128;
            elm_bake_params wp;
            elm_map *wm = NULL;
            if (elm_bake_params_resolve(scene, L, &wd0, &log, &wp) == ELM_OK &&
                elm_bake_run(ctx, scene, L, &wp, NULL, NULL, &wm) == ELM_OK) {
                for (int fi = 0; fi < nfilt; fi++) {
                    elm_apply_desc ad;
                    memset(&ad, 0, sizeof ad);
                    ad.width = W;
                    ad.height = H;
                    memcpy(ad.view, view, sizeof view);
                    memcpy(ad.proj, proj, sizeof proj);
                    ad.filter = filts[fi].f;
                    ad.pcf_radius = filts[fi].r;
                    ad.threads = threads;
                    const elm_map *mp[1] = { wm };
                    ad.maps = mp;
                    ad.map_count = 1;
                    elm_final_pass_render(pass, &ad, NULL, NULL, elm_px, NULL);
                }
            }
            elm_map_destroy(wm);
        }
        /* the reference: medians of build and render */
        double tb[99], tr[99];
        for (int r = 0; r < runs; r++) {
            elm_ref *ref = NULL;
            if (elm_ref_create(scene, &(elm_ref_desc){ threads, log }, &ref, &tb[r]) != ELM_OK)
                return 5;
            elm_ref_render_desc rd;
            memset(&rd, 0, sizeof rd);
            rd.width = W;
            rd.height = H;
            memcpy(rd.view, view, sizeof view);
            memcpy(rd.proj, proj, sizeof proj);
            rd.lights = &L;
            rd.light_count = 1;
            rd.threads = threads;
            elm_ref_stats rs;
            uint8_t *mm[1] = { ref_m };
            elm_ref_surface surf = { pos, NULL, hit, NULL, NULL };
            if (elm_ref_render(ref, &rd, NULL, &rs, ref_px, mm, &surf) != ELM_OK)
                return 5;
            tr[r] = rs.render;
            elm_ref_destroy(ref);
        }
        double ref_build = median(tb, runs), ref_render = median(tr, runs);
        fprintf(stderr, "elm-pareto: %s/%s (%s): reference %ux%u: build %.4f s, render %.4f s\n", tag, L->name, type,
                W, H, ref_build, ref_render);

        /* bake points: the star */
        bake_pt bps[4 * MAX_LIST + MAX_LIST * MAX_LIST];
        int nbp = 0;
        for (int i = 0; i < nres; i++) bps[nbp++] = (bake_pt){ resl[i], ELM_FORMAT_EXR, defb, 0 };
        for (int i = 0; i < nfmt; i++) {
            if (fmts[i] != ELM_FORMAT_EXR) bps[nbp++] = (bake_pt){ 1024, fmts[i], defb, 0 };
            if (format_res != 1024) bps[nbp++] = (bake_pt){ format_res, fmts[i], defb, 0 };
        }
        for (int i = 0; i < nbias; i++)
            if (biases[i].c != defb.c || biases[i].s != defb.s || biases[i].a != defb.a)
                bps[nbp++] = (bake_pt){ 1024, ELM_FORMAT_EXR, biases[i], 0 };
        for (int i = 0; i < npres; i++)
            for (int k = 0; k < npb; k++)
                bps[nbp++] = (bake_pt){ paper_res[i], (elm_out_format)-1, { paper_b[k], 0, 0 }, 1 };
        /* dedupe */
        int m = 0;
        for (int i = 0; i < nbp; i++) {
            int dup = 0;
            for (int j = 0; j < m && !dup; j++)
                dup = bps[j].res == bps[i].res && bps[j].fmt == bps[i].fmt && bps[j].paper == bps[i].paper && bps[j].b.c == bps[i].b.c &&
                      bps[j].b.s == bps[i].b.s && bps[j].b.a == bps[i].b.a;
            if (!dup) bps[m++] = bps[i];
        }
        nbp = m;
        row *rows = calloc((size_t)nbp * (size_t)(nfilt > 0 ? nfilt : 1), sizeof *rows);
        int nrows = 0;
        for (int bi = 0; bi < nbp; bi++) {
            bake_pt *bp = &bps[bi];
            elm_bake_desc bd;
            memset(&bd, 0, sizeof bd);
            bd.resolution = bp->res;
            bd.bias_constant = bp->b.c; bd.set_bias_constant = 1;
            bd.bias_slope = bp->b.s; bd.set_bias_slope = 1;
            bd.bias_absolute = bp->b.a; bd.set_bias_absolute = 1;
            bd.depth_bits = bp->fmt == ELM_FORMAT_PNG8 ? 8 : bp->fmt == ELM_FORMAT_PNG16 ? 16 : 32;
            bd.near_plane = fix_near;
            bd.far_plane = fix_far;
            /* the paper's maps are stored as EXR holding their 8-bit values */
            elm_out_format wfmt = bp->paper ? ELM_FORMAT_EXR : bp->fmt;
            elm_bake_params params;
            if (elm_bake_params_resolve(scene, L, &bd, &log, &params) != ELM_OK)
                continue;
            if (params.layout == ELM_LAYOUT_CUBE && bp->res > 4096) {
                fprintf(stderr, "elm-pareto: %s/%s: skipping a %u^2 x 6 cube (%.1f GiB of floats)\n", tag, L->name,
                        bp->res, 6.0 * bp->res * bp->res * 16 / (1 << 30));
                continue;
            }
            char path[4096];
            snprintf(path, sizeof path, "%s/elm-pareto-%d.%s", tmp, (int)getpid(),
                     wfmt == ELM_FORMAT_PNG8 || wfmt == ELM_FORMAT_PNG16 ? "png" : "exr");
            double tbk[99], twr[99], trd[99];
            unsigned long long bytes = 0;
            elm_map *map = NULL;
            int failed = 0;
            for (int r = 0; r < runs && !failed; r++) {
                elm_map *bm = NULL;
                elm_bake_stats bs;
                double t0 = now();
                elm_paper_bake_info pbi;
                if (bp->paper ? elm_paper_bake(pctx, scene, L, &params, NULL, &pbi, &bm) != ELM_OK
                              : elm_bake_run(ctx, scene, L, &params, NULL, &bs, &bm) != ELM_OK) {
                    failed = 1;
                    break;
                }
                tbk[r] = now() - t0;
                int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
                elm_write_desc wd = { .format = wfmt, .threads = threads, .light_type = type, .light_name = L->name,
                                      .digest = scene->digest, .software = "elm-pareto",
                                      .pipeline = bp->paper ? "paper" : NULL, .gl_scale = bp->paper ? pbi.gl_scale : 0.0 };
                t0 = now();
                if (fd < 0 || elm_map_write_fd(fd, bm, &wd, &err) != ELM_OK) {
                    fprintf(stderr, "elm-pareto: write: %s\n", err.message);
                    failed = 1;
                }
                if (fd >= 0) close(fd);
                twr[r] = now() - t0;
                elm_map_destroy(bm);
                struct stat sb;
                if (stat(path, &sb) == 0) bytes = (unsigned long long)sb.st_size;
                elm_map_destroy(map);
                map = NULL;
                t0 = now();
                if (!failed && elm_map_read(path, &limits, &map, NULL, &err) != ELM_OK) {
                    fprintf(stderr, "elm-pareto: read: %s\n", err.message);
                    failed = 1;
                }
                trd[r] = now() - t0;
            }
            unlink(path);
            if (failed) {
                elm_map_destroy(map);
                continue;
            }
            double bake_s = median(tbk, runs), write_s = median(twr, runs), read_s = median(trd, runs);
            /* texels per camera pixel at every receiver */
            double cam_fy = proj[5];
            int cam_ortho = proj[15] != 0;
            for (size_t i = 0; i < npx; i++) {
                tpp[i] = 0;
                if (!hit[i])
                    continue;
                const double *p = pos + 3 * i;
                double q[3], c2[3];
                elm_mat4_transform_point(map->view, p, q);
                elm_mat4_transform_point(view, p, c2);
                double texel;
                if (map->layout == ELM_LAYOUT_CUBE)
                    texel = 2.0 * fmax(fabs(q[0]), fmax(fabs(q[1]), fabs(q[2]))) / map->width;
                else if (map->proj[15] != 0)
                    texel = 2.0 / (map->proj[0] * map->width);
                else
                    texel = 2.0 * fabs(q[2]) / (map->proj[5] * map->width);
                double pixel = cam_ortho ? 2.0 / (cam_fy * H) : 2.0 * fabs(c2[2]) / (cam_fy * H);
                tpp[i] = texel > 0 ? (float)(pixel / texel) : 0;
            }
            const filt paper_filt = { (elm_shadow_filter)-1, 0 };
            for (int fi = 0; fi < (bp->paper ? 1 : nfilt); fi++) {
                row *rw = &rows[nrows];
                rw->bp = *bp;
                rw->fl = bp->paper ? paper_filt : filts[fi];
                rw->is_default = !bp->paper && bp->res == 1024 && bp->fmt == ELM_FORMAT_EXR && bp->b.c == defb.c &&
                                 bp->b.s == defb.s && bp->b.a == defb.a && filts[fi].f == ELM_SHADOW_PCF &&
                                 filts[fi].r == 0;
                elm_apply_desc ad;
                memset(&ad, 0, sizeof ad);
                ad.width = W;
                ad.height = H;
                memcpy(ad.view, view, sizeof view);
                memcpy(ad.proj, proj, sizeof proj);
                ad.filter = filts[fi].f;
                ad.pcf_radius = filts[fi].r;
                ad.threads = threads;
                ad.log = log;
                double ta[99];
                const elm_map *mp[1] = { map };
                uint8_t *em[1] = { elm_m };
                int bad = 0;
                for (int r = 0; r < runs; r++) {
                    double t0 = now();
                    ad.maps = mp;
                    ad.map_count = 1;
                    if (bp->paper ? elm_paper_apply(pctx, scene, &ad, NULL, elm_px, em) != ELM_OK
                                  : elm_final_pass_render(pass, &ad, NULL, NULL, elm_px, em) != ELM_OK) {
                        bad = 1;
                        break;
                    }
                    ta[r] = now() - t0;
                }
                if (bad)
                    continue;
                rw->apply_s = median(ta, runs);
                rw->bake_s = bake_s;
                rw->write_s = write_s;
                rw->read_s = read_s;
                rw->bytes = bytes;
                const uint8_t *R[1] = { ref_m }, *E[1] = { elm_m };
                elm_compare_desc cd = { W, H, ref_px, elm_px, R, E, 1, tpp };
                elm_compare(&cd, &rw->mm, &rw->rm);
                nrows++;
                char fname[32];
                filt_name(&rw->fl, fname, sizeof fname);
                fprintf(stderr, "elm-pareto: %s/%s %5u %-9s bias %g,%g,%g %-7s bake %.3f+%.3f s apply %.4f s: "
                        "mask %.3f%% (out %.3f%%) relRMSE %.4f%s\n", tag, L->name, bp->res, fmt_name(bp->fmt),
                        bp->b.c, bp->b.s, bp->b.a, fname, bake_s, write_s, rw->apply_s, rw->mm.mismatch_pct,
                        rw->mm.mismatch_out_pct, rw->rm.rel_rmse, rw->is_default ? "  (default)" : "");
            }
            elm_map_destroy(map);
        }
        pareto(rows, nrows, 0, t_total, e_mask);
        pareto(rows, nrows, 1, t_apply, e_mask);
        pareto(rows, nrows, 2, t_total, e_rad);
        pareto(rows, nrows, 3, t_apply, e_rad);
        for (int i = 0; i < nrows; i++) {
            row *rw = &rows[i];
            char fname[32];
            filt_name(&rw->fl, fname, sizeof fname);
            fprintf(csv, "%s,%s,%s,%ux%u,%u,%s,%g,%g,%g,%s,%d,%.5f,%.5f,%.5f,%llu,%.5f,%.5f,%.5f,%llu,%.4f,%.4f,"
                    "%.4f,%.4f,%.4f,%.4f,%.4f,%llu,%.2f,%.2f,%.5f,%.5f,%.5f,%.5f,%d,%d,%d,%d,%d\n",
                    tag, L->name, type, W, H, rw->bp.res, fmt_name(rw->bp.fmt), rw->bp.b.c, rw->bp.b.s, rw->bp.b.a,
                    fname, rw->is_default, rw->bake_s, rw->write_s, rw->read_s, rw->bytes, rw->apply_s, ref_build,
                    ref_render, (unsigned long long)rw->mm.receivers, rw->mm.mismatch_pct, rw->mm.mismatch_out_pct,
                    rw->mm.false_lit_pct, rw->mm.false_shadow_pct, rw->mm.false_lit_out_pct,
                    rw->mm.false_shadow_out_pct, rw->mm.acne_pct, (unsigned long long)rw->mm.coverage_lost,
                    isfinite(rw->mm.peter_pan_px) ? rw->mm.peter_pan_px : -1,
                    isfinite(rw->mm.peter_pan_texels) ? rw->mm.peter_pan_texels : -1, rw->rm.rel_rmse,
                    rw->rm.rel_p99, rw->rm.rel_rmse_out, rw->rm.rel_p99_out, rw->rm.has_nan, rw->pf[0], rw->pf[1],
                    rw->pf[2], rw->pf[3]);
        }
        fflush(csv);
        free(rows);
    }
    if (csv != stdout)
        fclose(csv);
    free(ref_px); free(elm_px); free(tpp); free(ref_m); free(elm_m); free(pos); free(hit);
    elm_final_pass_destroy(pass);
    elm_paper_destroy(pctx);
    elm_context_destroy(ctx);
    elm_scene_destroy(scene);
    return 0;
}
