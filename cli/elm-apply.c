/* elm-apply - the final pass: camera images lit by extended light maps.
 *
 *   scene file --(formats/gltf)--> elm_scene (+ --lights FILE)
 *   every ELM  --(elm_map_read: bounded, metadata required)--> elm_map,
 *              checked against the scene (light, input digest)
 *   per camera: elm_camera_matrices -> elm_final_pass_render -> image
 *              (+ one mask per map) -> temp files beside the targets
 *   all cameras rendered: rename every temp over its target.
 */
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

#include "../core/edges.h"
#include "../formats/formats.h"
#include "../formats/oiio.h"
#include "common.h"
#include "progress.h"
#include "report.h"

#define MAX_MAPS 1024

static void usage(FILE *f)
{
    fprintf(f,
        "usage: elm-apply [-qvV] -o OUT [--camera NAME|INDEX|all] [--size WxH]\n"
        "                 [--eye X,Y,Z --target X,Y,Z [--up X,Y,Z] [--fov DEG]]\n"
        "                 [--base none|ambient:R,G,B|unlit] [--filter nearest|pcf[:R]]\n"
        "                 [--exposure EV] [--bits 8|16] [--masks DIR] [--edges map|exact]\n"
        "                 [--strict] [--no-incident] [--allow-other-camera]\n"
        "                 [--lights FILE] [--scene N] [-M DEPFILE] [-j N] [--[no-]progress]\n"
        "                 [--format exr|png] [--compression C[:LEVEL]] [--asset-root DIR]\n"
        "                 [--report FILE]\n"
        "                 [--pipeline elm|paper] [--shade gpu|exact]\n"
        "                 SCENE ELM...\n"
        "\n"
        "Renders the scene from a camera and lights it with extended light maps\n"
        "(the paper's final pass): every ELM is projected onto what the camera\n"
        "sees, tested against its shadow channel and added where lit.\n"
        "\n"
        "  -o, --output OUT     .exr (linear float RGBA) or .png (sRGB), or - for\n"
        "                       standard output (one camera; EXR unless --format png)\n"
        "      --format F       exr or png: the format of -o - (else the extension's)\n"
        "      --compression C[:LEVEL]  EXR images: none, rle, zips, zip (default) or\n"
        "                       piz; LEVEL 1..9 for zip(s), default 4\n"
        "      --camera C       glTF camera by name or by index in cameras[] (default:\n"
        "                       the lowest index placed), or 'all': OUT-<camera>.ext each\n"
        "      --eye, --target, --up, --fov  an explicit perspective camera instead\n"
        "                       (--fov: vertical, degrees, default 50)\n"
        "      --size WxH       image size (default 1024 wide, height from the\n"
        "                       camera's aspect ratio, else 768); --size W keeps the aspect\n"
        "      --base B         none (default: all light from the ELMs), ambient:R,G,B\n"
        "                       (ambient times albedo) or unlit (the albedo)\n"
        "      --filter F       nearest (one comparison) or pcf:R (default pcf:0, 2x2)\n"
        "      --exposure EV    PNG: scale by 2^EV before sRGB (default 0)\n"
        "      --bits N         PNG bits per channel, 8 (default) or 16\n"
        "      --masks DIR      write DIR/<light>.png per map: 255 lit, 0 shadowed,\n"
        "                       128 not covered\n"
        "      --edges E        map (default: every mask from the maps) or exact: the\n"
        "                       pixels the maps cannot decide get elm-ref's shadow ray\n"
        "                       (loads elm-edges.so, Embree)\n"
        "      --shade S        gpu (default where the maps fit as textures): the lookups\n"
        "                       in a fragment shader, in float; or exact: on the CPU in\n"
        "                       double precision (always with --edges exact)\n"
        "      --strict         a map that does not match the scene is an error\n"
        "      --no-incident    light with the maps' RGB even where they carry the\n"
        "                       incident layer (default: albedo and N.L of the camera)\n"
        "      --allow-other-camera  apply view-dependent maps (elm-bake --camera) from\n"
        "                       a camera they were not baked for (default: refused)\n"
        "      --limit NAME=N   override a resource limit (see LIMITS in elm-bake(1))\n"
        "      --pipeline P     elm (default) or paper: the paper's fixed-function final\n"
        "                       pass (8-bit framebuffer, alpha test, maps <= 1024)\n"
        "      --gl API         OpenGL back end: osmesa, egl or auto (default: $ELM_GL,\n"
        "                       else auto: OSMesa, EGL where OSMesa has no context)\n"
        "      --lights FILE    the light definitions the maps were baked with\n"
        "      --scene N        glTF scene N instead of the default scene\n"
        "                       (SCENE -: a .glb on standard input)\n"
        "      --asset-root DIR folder for external URIs when SCENE is - (stdin)\n"
        "  -M, --depfile FILE   write a make/ninja depfile listing every file read\n"
        "      --report FILE    write a JSON summary (per camera: stages, seconds,\n"
        "                       pixels, outputs, digests); - for standard output\n"
        "  -j, --threads N      threads for the lookups, map decoding and compression\n"
        "      --progress, --no-progress  progress on stderr (default: when a terminal)\n"
        "  -q, --quiet          errors only;  -v, --verbose: per-stage times\n"
        "  -h, --help           this help;    -V, --version: version\n");
}

typedef struct input_map {
    const char *path;
    elm_map *map;
    char light[64], type[64], digest[64];
    char mask_base[128];        /* sanitized, unique */
    int matches;                /* its input digest matches the scene */
} input_map;

typedef struct view_job {
    cli_view cam;               /* name (for messages and files), size, matrices, source */
    char path[4096];
    elm_atomic *out;
    int fd;
    char (*mask_paths)[4096];   /* per map */
    elm_atomic **mask_out;
    int *mask_fd;
    /* for --report */
    elm_apply_stats stats;
    double t_write;
} view_job;

/* Does the map's elm:inputDigest come from this scene? Recomputes
 * elm-bake's digest for the light of that name under the bake settings
 * the map records or implies (elm_digest_check): its resolution and bias;
 * near and far as fitted (0) or as recorded; ambient 0 or from the lights
 * file; depth bits 32, 16 or 8. im->map may be a header without pixels
 * (elm_map_read_header). Returns 1 on a match; 0 after the warning on a
 * mismatch; -1 after the error (--strict: EXIT_INPUT). */
static int check_digest(const elm_scene *s, const elm_light_def *defs, const input_map *im, int strict)
{
    const char *why = NULL;
    if (elm_digest_check(s, defs, im->map, im->light, im->type, im->digest, &why) >= 0)
        return 1;
    if (strict) {
        cli_error("%s: light \"%s\": %s", im->path, im->light, why);
        return -1;
    }
    cli_warn("warning: %s: light \"%s\": %s (--strict makes this an error)", im->path, im->light, why);
    return 0;
}

/* What elm_map_read(_header) said of a map's light, into im. */
static void input_map_info(input_map *im, const elm_map_info *info)
{
    memcpy(im->light, info->light_name, sizeof im->light);
    memcpy(im->type, info->light_type, sizeof im->type);
    memcpy(im->digest, info->digest, sizeof im->digest);
}

typedef struct report_times {
    double start_up, load, maps, context, upload, cameras, total;
} report_times;

/* What --report describes. */
typedef struct report_desc {
    const elm_scene *scene;
    const char *scene_path;
    const input_map *maps;
    int nmaps;
    const input_map *unread;    /* out of every camera's reach: header only */
    int nunread;
    const view_job *views;
    int nviews;
    int masks;                  /* --masks: each camera wrote one mask per map */
    report_times t;
} report_desc;

/* --report: the run as JSON (see elm-apply(1), --report). */
static int write_report(cli_report *r, const report_desc *d)
{
    const elm_scene *s = d->scene;
    const char *scene_path = d->scene_path;
    const input_map *maps = d->maps;
    const view_job *views = d->views;
    const int nmaps = d->nmaps, nviews = d->nviews, masks = d->masks;
    const report_times *t = &d->t;
    cli_json j;
    memset(&j, 0, sizeof j);
    cli_json_object(&j, NULL);
    cli_json_str(&j, "tool", "elm-apply");
    cli_json_str(&j, "version", ELM_VERSION_STRING);
    cli_json_object(&j, "scene");
    cli_json_str(&j, "path", scene_path);
    cli_json_str(&j, "digest", s->digest);
    cli_json_uint(&j, "triangles", elm_scene_triangle_count(s));
    cli_json_uint(&j, "cameras", s->camera_count);
    cli_json_uint(&j, "lights", s->light_count);
    cli_json_end(&j);
    cli_json_object(&j, "seconds");
    cli_json_seconds(&j, "startUp", t->start_up);
    cli_json_seconds(&j, "load", t->load);
    cli_json_seconds(&j, "maps", t->maps);
    cli_json_seconds(&j, "context", t->context);
    cli_json_seconds(&j, "upload", t->upload);
    cli_json_seconds(&j, "cameras", t->cameras);
    cli_json_seconds(&j, "total", t->total);
    cli_json_end(&j);
    cli_json_array(&j, "maps");
    for (int i = 0; i < nmaps + d->nunread; i++) {
        const input_map *im = i < nmaps ? &maps[i] : &d->unread[i - nmaps];
        char fd[17];
        cli_json_object(&j, NULL);
        cli_json_str(&j, "path", im->path);
        cli_json_bool(&j, "read", i < nmaps);
        cli_json_str(&j, "light", im->light);
        cli_json_str(&j, "type", im->type);
        cli_json_str(&j, "layout", im->map->layout == ELM_LAYOUT_CUBE ? "cube" : "single");
        cli_json_uint(&j, "width", im->map->width);
        cli_json_uint(&j, "height", im->map->height);
        cli_json_str(&j, "inputDigest", im->digest);
        cli_json_bool(&j, "matchesScene", im->matches);
        cli_file_digest(im->path, fd);
        cli_json_str(&j, "fileDigest", fd[0] ? fd : NULL);
        cli_json_end(&j);
    }
    cli_json_end(&j);
    cli_json_array(&j, "cameras");
    for (int v = 0; v < nviews; v++) {
        const view_job *vj = &views[v];
        const elm_apply_stats *as = &vj->stats;
        char fd[17] = "";
        cli_json_object(&j, NULL);
        cli_json_str(&j, "name", vj->cam.name);
        if (vj->cam.source >= 0)
            cli_json_uint(&j, "cameraIndex", (uint64_t)vj->cam.source);
        else
            cli_json_str(&j, "cameraIndex", NULL);
        cli_json_uint(&j, "width", vj->cam.width);
        cli_json_uint(&j, "height", vj->cam.height);
        cli_json_uint(&j, "pixels", (uint64_t)vj->cam.width * vj->cam.height);
        cli_json_uint(&j, "pixelsCovered", as->covered_pixels);
        cli_json_uint(&j, "mapsSkipped", as->maps_skipped);
        cli_json_uint(&j, "trianglesDrawn", as->triangles_drawn);
        cli_json_uint(&j, "trianglesCulled", as->triangles_culled);
        cli_json_str(&j, "shading", as->shade_path == ELM_SHADE_GPU ? "gpu" : "exact");
        cli_json_object(&j, "seconds");
        cli_json_seconds(&j, "textures", as->upload);
        cli_json_seconds(&j, "framebuffer", as->setup);
        cli_json_seconds(&j, "render", as->render);
        cli_json_seconds(&j, "readback", as->readback);
        cli_json_seconds(&j, "shade", as->shade);
        cli_json_seconds(&j, "write", vj->t_write);
        cli_json_end(&j);
        int is_stdout = vj->fd == 1 && strcmp(vj->path, "<stdout>") == 0;
        cli_json_str(&j, "output", is_stdout ? "-" : vj->path);
        if (!is_stdout)
            cli_file_digest(vj->path, fd);
        cli_json_str(&j, "outputDigest", fd[0] ? fd : NULL);
        cli_json_array(&j, "masks");
        for (int i = 0; i < nmaps && masks; i++) {
            cli_json_object(&j, NULL);
            cli_json_str(&j, "light", maps[i].light);
            cli_json_str(&j, "path", vj->mask_paths[i]);
            cli_file_digest(vj->mask_paths[i], fd);
            cli_json_str(&j, "digest", fd[0] ? fd : NULL);
            cli_json_end(&j);
        }
        cli_json_end(&j);
        cli_json_end(&j);
    }
    cli_json_end(&j);
    cli_json_end(&j);
    int ok = cli_report_commit(r, &j);
    cli_json_free(&j);
    return ok;
}

/* path with "-suffix" inserted before the extension. */
/* --edges exact: elm-edges.so, loaded on first use (it links Embree). */
static const elm_edges_api *load_edges(elm_error *err)
{
    elm_error why = { 0 };
    void *h = elm_plugin_open("elm-edges.so", "ELM_EDGES_PATH", &why);
    if (!h) {
        elm_errorf(err, ELM_ERR_UNSUPPORTED, "--edges exact: cannot load elm-edges.so (the Embree ray caster): %s", why.message);
        return NULL;
    }
    const elm_edges_api *(*entry)(void);
    *(void **)(&entry) = dlsym(h, "elm_edges_entry");
    const elm_edges_api *api = entry ? entry() : NULL;
    if (!api || api->abi != ELM_EDGES_ABI) {
        elm_errorf(err, ELM_ERR_UNSUPPORTED, "--edges exact: elm-edges.so is not this elm-apply's (no elm_edges_entry of ABI %d)",
                   ELM_EDGES_ABI);
        return NULL;
    }
    return api;
}

static void insert_suffix(const char *path, const char *suffix, char *out, size_t size)
{
    const char *slash = strrchr(path, '/');
    const char *leaf = slash ? slash + 1 : path;
    const char *dot = strrchr(leaf, '.');
    if (!dot || dot == leaf)
        snprintf(out, size, "%s-%s", path, suffix);
    else
        snprintf(out, size, "%.*s-%s%s", (int)(dot - path), path, suffix, dot);
}

/* Is the map for this view? View-independent maps are for every view; a
 * view-dependent one (elm-bake --camera) for the camera at its
 * elm:cameraPosition. */
static int map_for_view(const elm_map *m, const view_job *v)
{
    if (m->camera.model == ELM_MODEL_LAMBERT)
        return 1;
    double d = 0, n = 0;
    for (int k = 0; k < 3; k++) {
        d += (m->camera.position[k] - v->cam.position[k]) * (m->camera.position[k] - v->cam.position[k]);
        n += v->cam.position[k] * v->cam.position[k];
    }
    return sqrt(d) <= 1e-6 * (1.0 + sqrt(n));
}

static void describe_camera(const elm_map *m, char *out, size_t size)
{
    snprintf(out, size, "\"%s\" at (%.6g, %.6g, %.6g)", m->camera.name[0] ? m->camera.name : "eye",
             m->camera.position[0], m->camera.position[1], m->camera.position[2]);
}

/* Refuses (EXIT_INPUT, after a message naming the map, its camera and the
 * apply's) a view-dependent map that no view is for, unless allowed. */
static int check_map_cameras(const input_map *maps, int nmaps, const view_job *views, int nviews, int allow,
                             int no_incident)
{
    for (int i = 0; i < nmaps; i++) {
        const elm_map *m = maps[i].map;
        int used = 0;
        for (int v = 0; v < nviews && !used; v++)
            used = map_for_view(m, &views[v]);
        if (used || !nviews)
            continue;
        char mc[256];
        describe_camera(m, mc, sizeof mc);
        if (allow) {
            int own = m->camera.model == ELM_MODEL_GLTF && m->incident && !no_incident;
            cli_warn("warning: %s: view-dependent map for camera %s applied from %s%s: %s (--allow-other-camera)",
                     maps[i].path, mc, nviews > 1 ? "other cameras, e.g. " : "", views[0].cam.name,
                     own ? "the glTF BRDF is evaluated from its incident layer for this camera" :
                           "its specular is that camera's");
            continue;
        }
        cli_error("%s: a view-dependent map for camera %s; this apply's camera%s \"%s\" at (%.6g, %.6g, %.6g)%s: "
                  "its specular would be wrong (bake it for this camera with elm-bake --camera, or "
                  "--allow-other-camera)", maps[i].path, mc, nviews > 1 ? "s are" : " is", views[0].cam.name,
                  views[0].cam.position[0], views[0].cam.position[1], views[0].cam.position[2],
                  nviews > 1 ? " and the others" : "");
        return EXIT_INPUT;
    }
    return EXIT_OK;
}

int main(int argc, char **argv)
{
    cli_start("elm-apply");
    cli_startup(argc, argv, 512ull * 512, 1024ull * 1024);
    /* -v's time line: every stage of the run, from exec to exit */
    double t_main = cli_now(), t_before_main = cli_since_start();
    double t_load = 0.0, t_maps = 0.0, t_setup = 0.0, t_context = 0.0, t_upload = 0.0, t_cameras = 0.0;
    double t_commit = 0.0;
    const char *out = NULL, *masks_dir = NULL, *lights_file = NULL, *depfile = NULL;
    const char *format_sel = NULL, *asset_root = NULL, *report_path = NULL;
    cli_report report = { NULL, NULL, -1 };
    int scene_index = -1, threads = 0, strict = 0, bits = 8, have_bits = 0, have_exposure = 0, exact_edges = 0;
    cli_view_opts vo = CLI_VIEW_OPTS_INIT;
    double exposure = 0.0;
    uint32_t size_w = 0, size_h = 0;
    elm_apply_base base = ELM_BASE_NONE;
    float ambient[3] = { 0, 0, 0 };
    elm_shadow_filter filter = ELM_SHADOW_PCF;
    uint32_t radius = 0;
    int progress = -1, no_incident = 0; /* --progress 1, --no-progress 0 */
    enum { O_SIZE = 256, O_BASE, O_FILTER, O_EXPOSURE, O_BITS,
           O_MASKS, O_STRICT, O_LIGHTS, O_SCENE, O_PROGRESS, O_NO_PROGRESS, O_LIMIT, O_EDGES, O_FORMAT, O_ASSET_ROOT,
           O_REPORT, O_PIPELINE, O_NO_INCIDENT, O_GL, O_ALLOW_OTHER_CAMERA, O_SHADE, O_COMPRESSION };
    int compression = 0, zip_level = 0;     /* --compression: elm_frame_desc's */
    int allow_other_camera = 0;
    int paper = 0, have_filter = 0;
    const char *gl_arg = NULL;     /* --gl */
    elm_gl_api gl = ELM_GL_AUTO;
    elm_shade_mode shade = ELM_SHADE_DEFAULT;
    static const struct option opts[] = {
        { "output", required_argument, NULL, 'o' }, CLI_VIEW_LONGOPTS,
        { "size", required_argument, NULL, O_SIZE }, { "base", required_argument, NULL, O_BASE },
        { "filter", required_argument, NULL, O_FILTER }, { "exposure", required_argument, NULL, O_EXPOSURE },
        { "bits", required_argument, NULL, O_BITS }, { "masks", required_argument, NULL, O_MASKS },
        { "limit", required_argument, NULL, O_LIMIT }, { "edges", required_argument, NULL, O_EDGES },
        { "format", required_argument, NULL, O_FORMAT }, { "asset-root", required_argument, NULL, O_ASSET_ROOT },
        { "report", required_argument, NULL, O_REPORT },
        { "pipeline", required_argument, NULL, O_PIPELINE },
        { "gl", required_argument, NULL, O_GL },
        { "no-incident", no_argument, NULL, O_NO_INCIDENT },
        { "allow-other-camera", no_argument, NULL, O_ALLOW_OTHER_CAMERA },
        { "shade", required_argument, NULL, O_SHADE },
        { "compression", required_argument, NULL, O_COMPRESSION },
        { "strict", no_argument, NULL, O_STRICT }, { "lights", required_argument, NULL, O_LIGHTS },
        { "scene", required_argument, NULL, O_SCENE }, { "depfile", required_argument, NULL, 'M' },
        { "threads", required_argument, NULL, 'j' }, { "progress", no_argument, NULL, O_PROGRESS },
        { "no-progress", no_argument, NULL, O_NO_PROGRESS }, { "quiet", no_argument, NULL, 'q' },
        { "verbose", no_argument, NULL, 'v' }, { "help", no_argument, NULL, 'h' },
        { "version", no_argument, NULL, 'V' }, { NULL, 0, NULL, 0 }
    };
    int c;
    elm_limits limits = { 0 };
    unsigned long u;
    while ((c = getopt_long(argc, argv, "o:j:M:qvhV", opts, NULL)) != -1) {
        int view_ok = 1;
        if (cli_view_option(c, optarg, &vo, &view_ok)) {
            if (!view_ok)
                return EXIT_USAGE;
            continue;
        }
        switch (c) {
        case 'o': out = optarg; break;
        case O_SIZE:
            if (!cli_parse_size(optarg, &size_w, &size_h)) {
                cli_error("--size: need WxH or W with 1..%d each, not '%s'", ELM_APPLY_MAX_SIZE, optarg);
                return EXIT_USAGE;
            }
            break;
        case O_BASE:
            if (!cli_parse_base(optarg, &base, ambient))
                return EXIT_USAGE;
            break;
        case O_FILTER:
            have_filter = 1;
            if (strcmp(optarg, "nearest") == 0) {
                filter = ELM_SHADOW_NEAREST;
            } else if (strcmp(optarg, "pcf") == 0) {
                filter = ELM_SHADOW_PCF;
                radius = 0;
            } else if (strncmp(optarg, "pcf:", 4) == 0 && cli_parse_uint(optarg + 4, ELM_PCF_MAX_RADIUS, &u)) {
                filter = ELM_SHADOW_PCF;
                radius = (uint32_t)u;
            } else {
                cli_error("--filter: need nearest, pcf or pcf:R with R in 0..%d, not '%s'", ELM_PCF_MAX_RADIUS, optarg);
                return EXIT_USAGE;
            }
            break;
        case O_EXPOSURE:
            if (!cli_parse_exposure(optarg, &exposure))
                return EXIT_USAGE;
            have_exposure = 1;
            break;
        case O_BITS:
            if (!cli_parse_bits(optarg, &bits))
                return EXIT_USAGE;
            have_bits = 1;
            break;
        case O_MASKS: masks_dir = optarg; break;
        case O_EDGES:
            if (strcmp(optarg, "map") == 0 || strcmp(optarg, "exact") == 0) {
                exact_edges = optarg[0] == 'e';
            } else {
                cli_error("--edges: need map or exact, not '%s'", optarg);
                return EXIT_USAGE;
            }
            break;
        case O_SHADE:
            if (strcmp(optarg, "gpu") == 0 || strcmp(optarg, "exact") == 0) {
                shade = optarg[0] == 'g' ? ELM_SHADE_GPU : ELM_SHADE_EXACT;
            } else {
                cli_error("--shade: need gpu or exact, not '%s'", optarg);
                return EXIT_USAGE;
            }
            break;
        case O_COMPRESSION:
            if (!cli_parse_compression(optarg, &compression, &zip_level))
                return EXIT_USAGE;
            break;
        case O_FORMAT:
            if (strcmp(optarg, "exr") != 0 && strcmp(optarg, "png") != 0) {
                cli_error("--format: need exr or png, not '%s'", optarg);
                return EXIT_USAGE;
            }
            format_sel = optarg;
            break;
        case O_ASSET_ROOT: asset_root = optarg; break;
        case O_REPORT: report_path = optarg; break;
        case O_PIPELINE:
            if (!cli_parse_pipeline(optarg, &paper))
                return EXIT_USAGE;
            break;
        case O_GL: gl_arg = optarg; break;
        case O_STRICT: strict = 1; break;
        case O_LIMIT:
            if (!cli_parse_limit(optarg, &limits))
                return EXIT_USAGE;
            break;
        case O_LIGHTS: lights_file = optarg; break;
        case O_SCENE:
            if (!cli_parse_scene(optarg, &scene_index))
                return EXIT_USAGE;
            break;
        case 'M': depfile = optarg; break;
        case 'j':
            if (!cli_parse_threads(optarg, 64, &threads))
                return EXIT_USAGE;
            break;
        case O_PROGRESS: progress = 1; break;
        case O_NO_PROGRESS: progress = 0; break;
        case 'q': cli_verbosity = 0; break;
        case 'v': cli_verbosity = 2; break;
        case O_NO_INCIDENT: no_incident = 1; break;
        case O_ALLOW_OTHER_CAMERA: allow_other_camera = 1; break;
        case 'h': usage(stdout); return cli_stdout_done();
        case 'V': printf("elm-apply %s (build %s, ELM format %d)\n", ELM_VERSION_STRING, elm_build_id(), ELM_FORMAT_VERSION); return cli_stdout_done();
        default: usage(stderr); return EXIT_USAGE;
        }
    }
    if (!cli_parse_gl(gl_arg, &gl))
        return EXIT_USAGE;
    if (optind >= argc) {
        cli_error("no scene file given");
        usage(stderr);
        return EXIT_USAGE;
    }
    if (argc - optind < 2) {
        cli_error("no ELM given: name one or more maps after the scene");
        return EXIT_USAGE;
    }
    if (argc - optind - 1 > MAX_MAPS) {
        cli_error("too many maps (%d, at most %d)", argc - optind - 1, MAX_MAPS);
        return EXIT_USAGE;
    }
    if (!out) {
        cli_error("no output given: use -o FILE.exr or -o FILE.png");
        return EXIT_USAGE;
    }
    elm_frame_format fmt;
    const int to_stdout = strcmp(out, "-") == 0;
    /* -o -: the format from --format (default EXR), written as if to a
     * file of that extension; a file name: its extension, which --format
     * must agree with. */
    if (!cli_frame_format(to_stdout ? (format_sel && strcmp(format_sel, "png") == 0 ? "-.png" : "-.exr") : out,
                          bits, have_bits, &fmt))
        return EXIT_USAGE;
    if (format_sel && !to_stdout && (fmt == ELM_FRAME_EXR) != (strcmp(format_sel, "exr") == 0)) {
        cli_error("-o %s: the extension contradicts --format %s", out, format_sel);
        return EXIT_USAGE;
    }
    if (to_stdout && (!cli_stdout_ok() || cli_view_multi(&vo))) {
        if (cli_view_multi(&vo))
            cli_error("-o -: standard output takes one image: --camera %s needs -o FILE",
                      cli_view_all(&vo) ? "all" : "(several)");
        return EXIT_USAGE;
    }
    if (to_stdout && report_path && strcmp(report_path, "-") == 0) {
        cli_error("--report -: standard output already takes the image: give a file");
        return EXIT_USAGE;
    }
    if (to_stdout && depfile) {
        cli_error("-M: standard output cannot be a make target: use -o FILE");
        return EXIT_USAGE;
    }
    if (!cli_view_opts_check(&vo))
        return EXIT_USAGE;
    if (shade == ELM_SHADE_GPU && exact_edges) {
        cli_error("--shade gpu: --edges exact shades on the CPU (its ambiguous pixels come from the exact path)");
        return EXIT_USAGE;
    }
    if (paper && have_filter)
        cli_warn("note: --pipeline paper makes the paper's single comparison (nearest texel); --filter is ignored");
    cli_progress = cli_progress_mode(progress);
    threads = elm_threads_resolve(threads);
    elm_map_set_read_threads(threads);
    const char *scene_path = argv[optind];
    const int nargs = argc - optind - 1;   /* maps given */
    int nmaps = nargs;                      /* maps read (below) */
    cli_install_signals();
    elm_log log = cli_log();
    if (have_exposure && fmt == ELM_FRAME_EXR)
        cli_warn("note: --exposure affects PNG output only; the EXR holds radiance as computed");
    if (compression && fmt != ELM_FRAME_EXR) {
        cli_error("--compression: only EXR images are compressed this way, not PNG");
        return EXIT_USAGE;
    }

    /* ---- load ---- */
    t_load = cli_now();
    elm_gltf_desc gd;
    memset(&gd, 0, sizeof gd);
    gd.path = scene_path;
    gd.scene_index = scene_index;
    gd.set_scene_index = scene_index >= 0;
    gd.log = log;
    gd.asset_root = asset_root;
    /* The final pass samples base colour and emissive; the glTF BRDF of
     * camera-aware maps also metallicRoughness, normal and occlusion. The
     * maps' headers say whether one is such a map (glTF model with the
     * incident layer), so the scene is loaded once with what they need; a
     * scene from standard input (read once) has them all. Should a map
     * read below turn out to need them after all, the scene is loaded
     * again (the check after the maps). */
    /* each map's header, peeked once (before the scene: its textures; with
     * the views: its reach); peek_ok[i] 0 when unread or unreadable */
    elm_map_peek_info *peeks = calloc(nargs ? (size_t)nargs : 1, sizeof *peeks);
    unsigned char *peek_ok = calloc(nargs ? (size_t)nargs : 1, 1);
    int peek_pbr = 0;
    for (int a = 0; a < nargs && peeks && peek_ok; a++) {
        peek_ok[a] = elm_map_peek(argv[optind + 1 + a], &peeks[a]) == ELM_OK;
        peek_pbr |= peek_ok[a] && !no_incident && peeks[a].model == ELM_MODEL_GLTF &&
                    (peeks[a].layers & ELM_LAYER_INCIDENT);
    }
    gd.skip_textures = strcmp(scene_path, "-") == 0 || peek_pbr ? 0u : ELM_GLTF_SKIP_PBR;
    elm_limits user_limits = limits;    /* before defaults: what --limit set */
    elm_limits_resolve(&limits);
    gd.limits = limits;
    cli_paths deps = { NULL, 0, 0, 0 }, targets = { NULL, 0, 0, 0 };
    gd.file_fn = cli_paths_collect;
    gd.file_user = &deps;
    elm_scene *scene = NULL;
    elm_error err = { 0 };
    int rc = EXIT_OK;
    elm_light_def *defs = NULL;
    input_map *maps = NULL;
    input_map *unread = NULL;   /* the maps whose pixels are not read: their headers */
    int nunread = 0;
    view_job *views = NULL;
    int nviews = 0, all_cameras = 0;
    elm_context *ctx = NULL;
    elm_paper *pctx = NULL;
    elm_final_pass *pass = NULL;
    const elm_edges_api *edges_api = NULL;
    elm_edges *edges = NULL;
    const elm_light **edge_lights = NULL;
    float *image = NULL;
    uint8_t **mask_px = NULL;
    elm_status st;
    rc = cli_scene_load(&gd, &scene);
    if (rc != EXIT_OK) {
        cli_paths_free(&deps);
        free(peeks);
        free(peek_ok);
        return rc;
    }
    scene_path = gd.path;
    if (lights_file)
        cli_paths_add_real(&deps, lights_file);
    if ((rc = cli_scene_finish(scene, scene_path, lights_file, &limits, &defs)) != EXIT_OK)
        goto done;
    t_load = cli_now() - t_load;
    cli_info("load: %.3f s (%llu triangles, %u cameras, %u lights)", t_load,
             (unsigned long long)elm_scene_triangle_count(scene), scene->camera_count, scene->light_count);

    /* ---- cameras ----
     * Once, before the maps: the views depend on the scene and the options
     * alone, and the maps' reach is tested against them. */
    double t_views = cli_now();
    views = calloc(scene->camera_count + 1, sizeof *views);
    if (!views) {
        cli_error("out of memory");
        rc = EXIT_LIMIT;
        goto done;
    }
    {
        all_cameras = cli_view_multi(&vo) && scene->camera_count;
        cli_view *cv = calloc(scene->camera_count + 1, sizeof *cv);
        int oom = !cv;
        nviews = cv ? cli_views_resolve(scene, scene_path, &vo, size_w, size_h, cv) : -1;
        for (int k = 0; k < nviews; k++)
            views[k].cam = cv[k];
        if (oom)
            cli_error("out of memory");
        free(cv);
        if (nviews < 0) {
            nviews = 0;
            rc = oom ? EXIT_LIMIT : EXIT_INPUT;
            goto done;
        }
    }
    t_views = cli_now() - t_views;

    /* ---- the maps: untrusted input ---- */
    t_maps = cli_now();
    maps = calloc((size_t)nargs, sizeof *maps);
    unread = calloc((size_t)nargs, sizeof *unread);
    if (!maps || !unread) {
        cli_error("out of memory");
        rc = EXIT_LIMIT;
        goto done;
    }
    /* Maps may be larger than any texture: a 16384^2 single map is 4 GiB
     * of float RGBA, a cube of 8192 per face 6 GiB. */
    elm_limits map_limits = user_limits;
    if (!map_limits.max_file_bytes)
        map_limits.max_file_bytes = (uint64_t)8 << 30;
    if (!map_limits.max_memory_bytes)
        map_limits.max_memory_bytes = (uint64_t)8 << 30;
    elm_limits_resolve(&map_limits);
    /* The maps together: each is read within what the ones before it left
     * of the memory budget (16 bytes per texel each, elm_meta_pixel_bytes). */
    uint64_t map_budget = map_limits.max_memory_bytes;
    /* A budget the user set holds the whole run (elm-apply(1) LIMITS):
     * the scene with its OpenGL copies, then the maps, then the image. */
    const uint64_t user_memory = user_limits.max_memory_bytes;
    const uint64_t scene_need = user_memory ? elm_memory_scene(scene, 1) : 0;
    uint64_t run_need = scene_need;
    if (user_memory) {
        if (scene_need > user_memory) {
            cli_error("%s: the scene needs %llu bytes with its OpenGL copies, over the memory budget of %llu "
                      "(--limit memory-bytes; elm-apply(1) LIMITS)", scene_path, (unsigned long long)scene_need,
                      (unsigned long long)user_memory);
            rc = EXIT_LIMIT;
            goto done;
        }
        map_budget = user_memory - scene_need;
    }
    uint64_t maps_held = 0;
    /* A map whose light's range reaches nothing any of the cameras sees
     * adds nothing to any image (elm_light_reaches_view): its pixels are
     * not read, only its header, which is checked against the scene as a
     * read map is (not with masks or exact edges, which want every map,
     * nor with the paper's pipeline, whose GL lights have no range
     * window). */
    const int reach_test = !masks_dir && !exact_edges && !paper;
    int nskip = 0;
    nmaps = 0;
    for (int a = 0; a < nargs; a++) {
        const char *path = argv[optind + 1 + a];
        const elm_map_peek_info *pk = peek_ok && peek_ok[a] ? &peeks[a] : NULL;
        double vinv[16];
        int any = 1;
        if (reach_test && nviews > 0 && pk && pk->have_reach && elm_mat4_invert(pk->view, vinv)) {
            any = 0;
            for (int v = 0; v < nviews && !any; v++)
                any = elm_light_reaches_view(vinv + 12, pk->light_range, pk->directional, pk->ambient,
                                             views[v].cam.view, views[v].cam.proj);
        }
        if (!any) {
            /* its header, as the read below checks it (within the whole
             * budget: it holds none); one that cannot be read so (not an
             * EXR after all) is read as before */
            elm_map *hm = NULL;
            elm_map_info hi;
            map_limits.max_memory_bytes = map_budget;
            st = elm_map_read_header(path, &map_limits, &hm, &hi, &err);
            if (st != ELM_OK && st != ELM_ERR_UNSUPPORTED) {
                cli_error("%s", err.message[0] ? err.message : elm_status_string(st));
                rc = cli_exit_for(st);
                goto done;
            }
            if (st == ELM_OK) {
                cli_info("%s: its light's range (%g from %g, %g, %g) reaches nothing the camera%s see%s: not read "
                         "(it adds nothing)", path, pk->light_range, vinv[12], vinv[13], vinv[14],
                         nviews > 1 ? "s" : "", nviews > 1 ? "" : "s");
                input_map *um = &unread[nunread++];
                um->path = path;
                um->map = hm;
                input_map_info(um, &hi);
                int m = check_digest(scene, defs, um, strict);
                um->matches = m > 0;
                if (m < 0) {
                    rc = EXIT_INPUT;
                    goto done;
                }
                /* a view-dependent map for none of the cameras is refused
                 * as when it is read (with --allow-other-camera it would
                 * be applied, but adds nothing: no warning) */
                if (!allow_other_camera && (rc = check_map_cameras(um, 1, views, nviews, 0, no_incident)) != EXIT_OK)
                    goto done;
                cli_paths_add_real(&deps, path);
                nskip++;
                continue;
            }
        }
        const int i = nmaps++;
        input_map *im = &maps[i];
        im->path = path;
        cli_progress_line("[%d/%d] reading %s", a + 1, nargs, im->path);
        map_limits.max_memory_bytes = map_budget > maps_held ? map_budget - maps_held : 1;
        elm_map_info mi;
        st = elm_map_read(im->path, &map_limits, &im->map, &mi, &err);
        if (st == ELM_OK)
            input_map_info(im, &mi);
        if (st == ELM_ERR_LIMIT && maps_held)
            cli_error("%s (the maps before it hold %llu bytes of the memory budget of %llu)", err.message[0] ? err.message : "limit",
                      (unsigned long long)maps_held, (unsigned long long)map_budget);
        else if (st == ELM_OK)
            maps_held += (uint64_t)im->map->width * im->map->height * 16;
        if (st == ELM_OK && user_memory) {
            run_need += elm_memory_apply_map(im->map->width, im->map->height);
            if (run_need > user_memory) {
                cli_error("%s: the scene and the maps up to this one need %llu bytes with their OpenGL copies, over "
                          "the memory budget of %llu (--limit memory-bytes; elm-apply(1) LIMITS)", im->path,
                          (unsigned long long)run_need, (unsigned long long)user_memory);
                rc = EXIT_LIMIT;
                goto done;
            }
        }
        if (st != ELM_OK) {
            if (!(st == ELM_ERR_LIMIT && maps_held))
                cli_error("%s", err.message[0] ? err.message : elm_status_string(st));
            rc = cli_exit_for(st);
            goto done;
        }
        cli_paths_add_real(&deps, im->path);
        const int m = check_digest(scene, defs, im, strict);
        if (m < 0) {
            rc = EXIT_INPUT;
            goto done;
        }
        if (m > 0) {
            im->matches = 1;
            cli_info("%s: light \"%s\" (%s, %ux%u): input digest matches the scene", im->path, im->light,
                     im->type, im->map->width, im->map->height);
        }
        /* mask file base name: the light, unique case-insensitively */
        char b[128];
        cli_sanitize(im->light, b, sizeof b);
        for (int n = 1;; n++) {
            if (n == 1) snprintf(im->mask_base, sizeof im->mask_base, "%.100s", b);
            else snprintf(im->mask_base, sizeof im->mask_base, "%.100s-%d", b, n);
            int clash = 0;
            for (int k = 0; k < i && !clash; k++)
                clash = strcasecmp(maps[k].mask_base, im->mask_base) == 0;
            if (!clash)
                break;
        }
    }
    cli_progress_done();
    t_maps = cli_now() - t_maps;
    if (nskip)
        cli_info("read %d map%s: %.3f s (%d of %d not read: out of every camera's reach)", nmaps, nmaps == 1 ? "" : "s",
                 t_maps, nskip, nargs);
    else
        cli_info("read %d map%s: %.3f s", nmaps, nmaps == 1 ? "" : "s", t_maps);

    /* glTF maps with the incident layer: the camera evaluates the BRDF
     * with the scene's whole material, so its textures are loaded now */
    int need_pbr = 0;
    for (int i = 0; i < nmaps && !no_incident; i++)
        need_pbr |= maps[i].map->camera.model == ELM_MODEL_GLTF && maps[i].map->incident != NULL;
    if (need_pbr && gd.skip_textures) {
        double t_reload = cli_now();
        elm_gltf_desc gd2 = gd;
        gd2.skip_textures = 0;
        elm_scene *s2 = NULL;
        elm_light_def *defs2 = NULL;
        rc = cli_scene_load(&gd2, &s2);
        if (rc != EXIT_OK)
            goto done;
        rc = cli_scene_finish(s2, scene_path, lights_file, &limits, &defs2);
        if (rc == EXIT_OK && strcmp(s2->digest, scene->digest) != 0) {
            cli_error("%s: the file changed while it was read", scene_path);
            rc = cli_exit_for(ELM_ERR_INVALID_SCENE);
        }
        if (rc != EXIT_OK) {
            free(defs2);
            elm_scene_destroy(s2);
            goto done;
        }
        /* the views (resolved from the first load, the same cameras) name
         * the cameras of the scene kept */
        for (int vi = 0; vi < nviews; vi++)
            for (uint32_t k = 0; k < scene->camera_count && k < s2->camera_count; k++)
                if (views[vi].cam.name == scene->cameras[k].name) {
                    views[vi].cam.name = s2->cameras[k].name;
                    break;
                }
        free(defs);
        defs = defs2;
        elm_scene_destroy(scene);
        scene = s2;
        t_reload = cli_now() - t_reload;
        t_load += t_reload;
        cli_info("load: %.3f s more for the metallicRoughness, normal and occlusion textures (glTF maps: the camera "
                 "evaluates the BRDF)", t_reload);
    }

    t_setup = cli_now();     /* -v's setup: this and the views' resolution (t_views) */
    rc = check_map_cameras(maps, nmaps, views, nviews, allow_other_camera, no_incident);
    if (rc != EXIT_OK)
        goto done;

    /* the largest image (views are rendered one at a time) */
    for (int vi = 0; vi < nviews && user_memory; vi++) {
        uint64_t need = run_need + elm_memory_apply_image(views[vi].cam.width, views[vi].cam.height,
                                                           masks_dir ? (unsigned)nmaps : 0u);
        if (need > user_memory) {
            cli_error("view \"%s\": a %ux%u image%s with the scene and the maps needs %llu bytes, over the memory "
                      "budget of %llu (--limit memory-bytes; elm-apply(1) LIMITS)", views[vi].cam.name, views[vi].cam.width,
                      views[vi].cam.height, masks_dir ? " and its masks" : "", (unsigned long long)need,
                      (unsigned long long)user_memory);
            rc = EXIT_LIMIT;
            goto done;
        }
    }

    /* ---- output names; temp files before any rendering ---- */
    if (report_path && !cli_report_open(&report, report_path)) {
        rc = EXIT_OUTPUT;
        goto done;
    }
    if (masks_dir) {
        int e = cli_ensure_dir(masks_dir);
        if (e) {
            cli_error("%s: cannot create the mask directory: %s", masks_dir, strerror(e));
            rc = EXIT_OUTPUT;
            goto done;
        }
    }
    for (int vi = 0; vi < nviews; vi++) {
        view_job *vj = &views[vi];
        vj->fd = -1;
        char cam[128];
        cli_sanitize(vj->cam.name, cam, sizeof cam);
        if (all_cameras) {
            /* unique per camera, case-insensitively */
            char uniq[128];
            for (int n = 1;; n++) {
                if (n == 1) snprintf(uniq, sizeof uniq, "%.100s", cam);
                else snprintf(uniq, sizeof uniq, "%.100s-%d", cam, n);
                insert_suffix(out, uniq, vj->path, sizeof vj->path);
                int clash = 0;
                for (int k = 0; k < vi && !clash; k++)
                    clash = strcasecmp(views[k].path, vj->path) == 0;
                if (!clash)
                    break;
            }
            snprintf(cam, sizeof cam, "%s", uniq);
        } else {
            snprintf(vj->path, sizeof vj->path, "%s", to_stdout ? "<stdout>" : out);
        }
        if (to_stdout) {
            vj->fd = 1;
        } else {
            st = elm_atomic_open(vj->path, &vj->out, &vj->fd, &err);
            if (st != ELM_OK) {
                cli_error("%s", err.message);
                rc = st == ELM_ERR_LIMIT || st == ELM_ERR_OUT_OF_MEMORY ? EXIT_LIMIT : EXIT_OUTPUT;
                goto done;
            }
            cli_paths_add(&targets, vj->path);
        }
        if (masks_dir) {
            vj->mask_paths = calloc((size_t)nmaps, sizeof *vj->mask_paths);
            vj->mask_out = calloc((size_t)nmaps, sizeof *vj->mask_out);
            vj->mask_fd = calloc((size_t)nmaps, sizeof *vj->mask_fd);
            if (!vj->mask_paths || !vj->mask_out || !vj->mask_fd) {
                cli_error("out of memory");
                rc = EXIT_LIMIT;
                goto done;
            }
            size_t dl = strlen(masks_dir);
            for (int i = 0; i < nmaps; i++) {
                vj->mask_fd[i] = -1;
                const char *sep = dl && masks_dir[dl - 1] == '/' ? "" : "/";
                if (all_cameras)
                    snprintf(vj->mask_paths[i], sizeof vj->mask_paths[i], "%s%s%s-%s.png", masks_dir, sep,
                             maps[i].mask_base, cam);
                else
                    snprintf(vj->mask_paths[i], sizeof vj->mask_paths[i], "%s%s%s.png", masks_dir, sep,
                             maps[i].mask_base);
                st = elm_atomic_open(vj->mask_paths[i], &vj->mask_out[i], &vj->mask_fd[i], &err);
                if (st != ELM_OK) {
                    cli_error("%s", err.message);
                    rc = st == ELM_ERR_LIMIT || st == ELM_ERR_OUT_OF_MEMORY ? EXIT_LIMIT : EXIT_OUTPUT;
                    goto done;
                }
                cli_paths_add(&targets, vj->mask_paths[i]);
            }
        }
    }

    /* ---- exact edges: elm-ref's rays towards each map's light ---- */
    if (exact_edges) {
        edge_lights = calloc((size_t)nmaps, sizeof *edge_lights);
        if (!edge_lights) {
            cli_error("out of memory");
            rc = EXIT_LIMIT;
            goto done;
        }
        for (int i = 0; i < nmaps; i++) {
            for (uint32_t k = 0; k < scene->light_count && !edge_lights[i]; k++)
                if (strcmp(scene->lights[k].name, maps[i].light) == 0)
                    edge_lights[i] = &scene->lights[k];
            if (!edge_lights[i]) {
                cli_error("%s: light \"%s\" is not in the scene: --edges exact casts its rays towards the scene's "
                          "lights", maps[i].path, maps[i].light);
                rc = EXIT_INPUT;
                goto done;
            }
        }
        edges_api = load_edges(&err);
        if (!edges_api) {
            cli_error("%s", err.message);
            rc = EXIT_FAILURE_OTHER;
            goto done;
        }
        double t_bvh = 0;
        st = edges_api->create(scene, edge_lights, (uint32_t)nmaps, threads, &log, &edges, &t_bvh);
        if (st != ELM_OK) {
            cli_error("--edges exact: %s: the ray caster (%s) cannot hold the scene: %s", scene_path,
                      edges_api->backend(), elm_status_string(st));
            rc = cli_exit_for(st);
            goto done;
        }
        cli_info("edges: %s BVH built in %.3f s", edges_api->backend(), t_bvh);
    }

    /* ---- render ---- */
    t_setup = cli_now() - t_setup + t_views;
    elm_context_desc cd = { .log = log, .threads = threads > 2 ? 2 : threads, .gl = gl };
    unsigned errs = cli_error_count;
    t_context = cli_now();
    st = paper ? elm_paper_create(&cd, &pctx) : elm_context_create(&cd, &ctx);
    t_context = cli_now() - t_context;
    if (st != ELM_OK) {
        cli_fail(st, errs, "cannot create the OpenGL context");
        rc = st == ELM_ERR_OUT_OF_MEMORY ? EXIT_LIMIT : EXIT_RENDER;
        goto done;
    }
    t_upload = cli_now();
    errs = cli_error_count;
    st = paper ? ELM_OK : elm_final_pass_create(ctx, scene, &log, &pass);
    if (st != ELM_OK) {
        cli_fail(st, errs, "cannot upload the scene to OpenGL");
        rc = cli_exit_for(st);
        goto done;
    }
    t_upload = cli_now() - t_upload;
    cli_info("upload: %.3f s", t_upload);
    const elm_map **mp = calloc(nmaps ? (size_t)nmaps : 1, sizeof *mp);
    uint8_t **mpx = calloc(nmaps ? (size_t)nmaps : 1, sizeof *mpx);
    mask_px = calloc(nmaps ? (size_t)nmaps : 1, sizeof *mask_px);
    if (!mp || !mask_px || !mpx) {
        free(mp);
        free(mpx);
        cli_error("out of memory");
        rc = EXIT_LIMIT;
        goto done;
    }
    char software[64];
    snprintf(software, sizeof software, "elm-apply %s (build %s)", ELM_VERSION_STRING, elm_build_id());
    /* Progress: each camera weighs its pixels, 90% render, 10% write. */
    double total_px = 0.0;
    for (int vi = 0; vi < nviews; vi++)
        total_px += (double)views[vi].cam.width * views[vi].cam.height;
    cli_meter_begin(total_px);
    t_cameras = cli_now();
    for (int vi = 0; vi < nviews && rc == EXIT_OK; vi++) {
        double t_view = cli_now();
        view_job *vj = &views[vi];
        size_t npx = (size_t)vj->cam.width * vj->cam.height;
        free(image);
        image = malloc(npx * 4 * sizeof(float));
        int oom = !image;
        for (int i = 0; i < nmaps; i++) {
            free(mask_px[i]);
            mask_px[i] = masks_dir ? malloc(npx) : NULL;
            oom |= masks_dir && !mask_px[i];
        }
        if (oom) {
            cli_error("out of memory for a %ux%u image", vj->cam.width, vj->cam.height);
            rc = EXIT_LIMIT;
            break;
        }
        /* the maps for this camera: view-independent ones and those baked
         * for it (all of them with --allow-other-camera) */
        int nused = 0;
        for (int i = 0; i < nmaps; i++)
            if (allow_other_camera || map_for_view(maps[i].map, vj)) {
                mp[nused] = maps[i].map;
                mpx[nused++] = mask_px[i];
            } else if (mask_px[i]) {
                memset(mask_px[i], ELM_MASK_UNCOVERED, npx);     /* not applied from this camera */
            }
        if (nused < nmaps && edges) {   /* the resolver numbers the maps as given */
            cli_error("--edges exact: camera \"%s\" takes %d of the %d maps (view-dependent maps of other cameras): "
                      "apply each camera with its own maps", vj->cam.name, nused, nmaps);
            rc = EXIT_USAGE;
            break;
        }
        if (nused < nmaps)
            cli_info("camera \"%s\": %d of %d maps are for it (the others are view-dependent maps of other "
                     "cameras)", vj->cam.name, nused, nmaps);
        cli_meter_step(0.9 * (double)npx, "[%d/%d] camera \"%s\" (%ux%u, %d map%s): render", vi + 1, nviews,
                       vj->cam.name, vj->cam.width, vj->cam.height, nused, nused == 1 ? "" : "s");
        elm_apply_desc ad;
        memset(&ad, 0, sizeof ad);
        ad.width = vj->cam.width;
        ad.height = vj->cam.height;
        memcpy(ad.view, vj->cam.view, sizeof ad.view);
        memcpy(ad.proj, vj->cam.proj, sizeof ad.proj);
        ad.base = base;
        memcpy(ad.ambient, ambient, sizeof ad.ambient);
        ad.filter = filter;
        ad.pcf_radius = radius;
        ad.no_incident = no_incident;
        ad.shade = shade;
        ad.threads = threads;
        ad.log = log;
        ad.edges = edges ? edges_api->resolver(edges) : NULL;
        ad.progress = cli_meter_progress();
        elm_apply_stats as;
        if (paper) {
            elm_paper_apply_info pi;
            memset(&as, 0, sizeof as);
            ad.maps = mp;
            ad.map_count = (uint32_t)nused;
            double t_paper = cli_now();
            st = elm_paper_apply(pctx, scene, &ad, &pi, image, masks_dir ? mpx : NULL);
            /* -v's camera line: its upload, and all the rest as the render
             * (the framebuffer, the passes, the masks' passes) */
            as.upload = pi.upload;
            as.render = cli_now() - t_paper - pi.upload;
            as.covered_pixels = pi.covered_pixels;
            as.triangles_drawn = pi.triangles_drawn;
            if (st == ELM_OK)
                cli_info("camera \"%s\" (paper pipeline): %u passes (+%u for masks), frame scale %.6g, "
                         "render %.3f s", vj->cam.name, pi.passes, pi.mask_passes, pi.frame_scale, pi.render);
        } else {
            ad.maps = mp;
            ad.map_count = (uint32_t)nused;
            st = elm_final_pass_render(pass, &ad, NULL, &as, image, masks_dir ? mpx : NULL);
        }
        if (st != ELM_OK) {
            cli_error("camera \"%s\": rendering failed: %s", vj->cam.name, elm_status_string(st));
            rc = st == ELM_ERR_INVALID_ARGUMENT ? EXIT_INPUT : cli_exit_for(st);
            break;
        }
        double wtc[16], wtn[16];
        memcpy(wtc, vj->cam.view, sizeof wtc);
        elm_mat4_mul(vj->cam.proj, vj->cam.view, wtn);
        elm_frame_desc fd = { .format = fmt, .width = vj->cam.width, .height = vj->cam.height, .pixels = image,
                              .exposure = exposure, .world_to_camera = wtc, .world_to_ndc = wtn,
                              .camera_name = vo.have_eye ? NULL : vj->cam.name, .software = software,
                              .threads = threads, .compression = compression, .zip_level = zip_level };
        cli_meter_step(0.1 * (double)npx, "[%d/%d] camera \"%s\": write %s", vi + 1, nviews, vj->cam.name, vj->path);
        double t_write = cli_now();
        st = elm_frame_write_fd(vj->fd, &fd, &err);
        if (st != ELM_OK) {
            cli_error("%s: %s", vj->path, err.message);
            rc = EXIT_OUTPUT;
            break;
        }
        for (int i = 0; i < nmaps && masks_dir; i++) {
            const char *keys[4] = { "Software", "elm:lightName", "elm:camera", "elm:maskValues" };
            const char *vals[4] = { software, maps[i].light, vj->cam.name,
                                    "255 lit, 0 shadowed, 128 not covered by the map or no geometry; "
                                    "PCF: round(255 * lit fraction), 128 written as 127 or 129" };
            elm_gray_png_desc mask_desc = { .pixels = mask_px[i], .width = vj->cam.width,
                                            .height = vj->cam.height, .keys = keys, .values = vals,
                                            .text_count = 4 };
            st = elm_gray_png_write_fd(vj->mask_fd[i], &mask_desc, &err);
            if (st != ELM_OK) {
                cli_error("%s: %s", vj->mask_paths[i], err.message);
                rc = EXIT_OUTPUT;
                break;
            }
        }
        t_write = cli_now() - t_write;
        vj->stats = as;
        vj->t_write = t_write;
        t_view = cli_now() - t_view;
        cli_info("camera \"%s\" (%ux%u, %d map%s): %.3f s = map setup %.3f s + framebuffer %.3f s + render %.3f s + "
                 "readback %.3f s + shade %.3f s (%s) + write %.3f s + other %.3f s; "
                 "%llu of %zu pixels show geometry; %llu triangles drawn, %llu culled",
                 vj->cam.name, vj->cam.width, vj->cam.height, nmaps, nmaps == 1 ? "" : "s", t_view, as.upload, as.setup,
                 as.render, as.readback, as.shade, as.shade_path == ELM_SHADE_GPU ? "gpu" : "exact", t_write,
                 t_view - as.upload - as.setup - as.render - as.readback - as.shade - t_write,
                 (unsigned long long)as.covered_pixels, npx, (unsigned long long)as.triangles_drawn,
                 (unsigned long long)as.triangles_culled);
        if (as.maps_skipped)
            cli_info("camera \"%s\": %u of %d maps left out: their lights' range reaches nothing the camera sees "
                     "(they add nothing there)", vj->cam.name, as.maps_skipped, nused);
        if (edges)
            cli_info("camera \"%s\": edges: %llu ambiguous lookups resolved with %llu rays in %.3f s, %llu changed",
                     vj->cam.name, (unsigned long long)as.edge_pixels, (unsigned long long)as.edge_rays, as.edges,
                     (unsigned long long)as.edge_changed);
    }
    free(mp);
    free(mpx);
    cli_meter_end();
    t_cameras = cli_now() - t_cameras;
    if (rc != EXIT_OK)
        goto done;
    t_commit = cli_now();
    /* Everything rendered: make the outputs (masks and depfile too) appear,
     * all together; then the report, which describes them. */
    if (report_path && strcmp(report_path, "-") != 0)
        cli_paths_add(&targets, report_path);
    {
        size_t nout = (size_t)nviews * (size_t)(1 + (masks_dir ? nmaps : 0)), k = 0;
        elm_atomic **outs = calloc(nout + 1, sizeof *outs);
        if (!outs) {
            cli_error("out of memory");
            rc = EXIT_LIMIT;
            goto done;
        }
        if (depfile && !cli_depfile_write(depfile, &targets, &deps, &outs[nout])) {
            free(outs);
            rc = targets.failed || deps.failed ? EXIT_LIMIT : EXIT_OUTPUT;
            goto done;
        }
        for (int vi = 0; vi < nviews; vi++) {
            view_job *vj = &views[vi];
            if (vj->out)        /* NULL: standard output */
                outs[k++] = vj->out;
            vj->out = NULL;
            for (int i = 0; i < nmaps && masks_dir; i++) {
                outs[k++] = vj->mask_out[i];
                vj->mask_out[i] = NULL;
            }
        }
        if (depfile)
            outs[k++] = outs[nout];
        st = elm_atomic_commit_all(outs, k, &err);
        free(outs);
        if (st != ELM_OK) {
            cli_error("%s", err.message);
            rc = st == ELM_ERR_OUT_OF_MEMORY ? EXIT_LIMIT : EXIT_OUTPUT;
            goto done;
        }
        for (int vi = 0; vi < nviews && !to_stdout; vi++)
            cli_info("wrote %s", views[vi].path);
    }
    if (rc == EXIT_OK && report_path) {
        const report_desc rd = { .scene = scene, .scene_path = scene_path, .maps = maps, .nmaps = nmaps, .unread = unread,
                                 .nunread = nunread, .views = views,
                                 .nviews = nviews, .masks = masks_dir != NULL,
                                 .t = { .start_up = t_before_main, .load = t_load, .maps = t_maps,
                                        .context = t_context, .upload = t_upload, .cameras = t_cameras,
                                        .total = cli_now() - t_main } };
        if (!write_report(&report, &rd))
            rc = EXIT_OUTPUT;
    }
    t_commit = cli_now() - t_commit;

done:;
    double t_exit = cli_now();
    free(peeks);
    free(peek_ok);
    cli_progress_done();
    cli_report_abort(&report);
    if (views)
        for (int vi = 0; vi < nviews; vi++) {
            elm_atomic_abort(views[vi].out);
            if (views[vi].mask_out)
                for (int i = 0; i < nmaps; i++)
                    elm_atomic_abort(views[vi].mask_out[i]);
            free(views[vi].mask_paths);
            free(views[vi].mask_out);
            free(views[vi].mask_fd);
        }
    free(views);
    if (mask_px)
        for (int i = 0; i < nmaps; i++)
            free(mask_px[i]);
    free(mask_px);
    free(image);
    elm_final_pass_destroy(pass);
    if (edges)
        edges_api->destroy(edges);
    free(edge_lights);
    elm_context_destroy(ctx);
    elm_paper_destroy(pctx);
    if (maps)
        for (int i = 0; i < nmaps; i++)
            elm_map_destroy(maps[i].map);
    free(maps);
    for (int i = 0; i < nunread; i++)
        elm_map_destroy(unread[i].map);
    free(unread);
    free(defs);
    cli_paths_free(&deps);
    cli_paths_free(&targets);
    elm_scene_destroy(scene);
    if (cli_verbosity >= 2 && rc == EXIT_OK) {
        const cli_stage stages[] = { { "load", t_load }, { "maps", t_maps }, { "setup", t_setup },
                                     { "context", t_context }, { "upload", t_upload }, { "cameras", t_cameras },
                                     { "commit", t_commit }, { "exit", cli_now() - t_exit } };
        cli_time_line(t_before_main, t_main, stages, (int)(sizeof stages / sizeof stages[0]));
    }
    return cli_exit(rc);
}
