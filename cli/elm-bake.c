/* elm-bake - bake extended light maps from a glTF 2.0 scene.
 *
 *   scene file --(formats/gltf)--> elm_scene --(--lights FILE)--> lights
 *   per light: elm_bake_params_resolve -> elm_bake_run -> elm_map
 *              -> elm_map_write_fd into a temp file beside the target
 *   all lights baked: rename every temp over its target.
 */
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

#include "../formats/formats.h"
#include "common.h"
#include "progress.h"
#include "report.h"
#include "plan.h"

#define MAX_SELECT 256
#define MAX_FORWARD 256     /* --plan: words repeated by every job */

static void usage(FILE *f)
{
    fprintf(f,
        "usage: elm-bake [-qvV] [-o OUT] [--lights FILE] [--light NAME]... [--scene N]\n"
        "                [--size N] [--format FMT] [--compression C[:LEVEL]] [--bias C[,S[,A]]]\n"
        "                [--near Z] [--far Z]\n"
        "                [--ambient R,G,B] [--no-incident] [-j N] [--list-lights] [--[no-]progress]\n"
        "                [-M DEPFILE] [--asset-root DIR] [--limit NAME=N]...\n"
        "                [--report FILE] [--plan FILE.ninja] [--force]\n"
        "                [--pipeline elm|paper] [--paper-specular X,Y,Z[,N]]\n"
        "                [--camera NAME|INDEX|all | --eye X,Y,Z --target X,Y,Z [--up X,Y,Z] [--fov DEG]]\n"
        "                [--specular gltf|paper] [--environment FILE [--environment-scale S]] SCENE\n"
        "\n"
        "Bakes one extended light map (RGB light channel, A shadow channel) per light\n"
        "of a glTF 2.0 scene (.gltf, .glb, or - for a .glb on standard input).\n"
        "\n"
        "  -o, --output OUT     directory (one file per light), a file (one light),\n"
        "                       or - for standard output (one light)\n"
        "      --lights FILE    JSON light definitions: add lights or override by name\n"
        "      --light NAME     bake only this light (repeatable)\n"
        "      --scene N        bake glTF scene N instead of the default scene\n"
        "      --size N         map edge in texels (cube maps: per face); default 1024\n"
        "      --format FMT     exr (RGB half, A float; default), exr-float, png8, png16\n"
        "      --compression C[:LEVEL]  EXR maps: none, rle, zips, zip or piz (default: zip\n"
        "                       for exr, piz for exr-float); LEVEL 1..9 for zip(s), default 4\n"
        "      --bias C[,S[,A]] bias: constant and slope in texels, absolute in metres\n"
        "                       (default 0.5,1,0)\n"
        "      --near Z, --far Z  fix the depth range (default: fitted to what the light sees)\n"
        "      --ambient R,G,B  ambient radiance factor times albedo (default 0,0,0)\n"
        "      --no-incident    EXR: leave out the incident-light layer (written by\n"
        "                       default; PNG never has it)\n"
        "  -j, --threads N      threads for rendering and compression\n"
        "      --list-lights    print the lights and their bake parameters as JSON lines\n"
        "      --force          rebake outputs that are up to date (same elm:inputDigest)\n"
        "  -M, --depfile FILE   write a make/ninja depfile listing every file read\n"
        "      --plan FILE      write the jobs (one per light) as a ninja file;\n"
        "                       bake nothing\n"
        "      --report FILE    write a JSON summary (per light: stages, seconds, texels,\n"
        "                       outputs, digests); - for standard output\n"
        "      --asset-root DIR folder for external URIs when SCENE is - (stdin)\n"
        "      --limit NAME=N   override a resource limit (see LIMITS in elm-bake(1))\n"
        "      --pipeline P     elm (default) or paper: the paper's fixed-function GL,\n"
        "                       8-bit framebuffer, maps <= 1024 (see PIPELINES)\n"
        "      --paper-specular X,Y,Z[,N]  paper: its specular trick, a second light at\n"
        "                       the camera X,Y,Z with GL_SHININESS N (default 32)\n"
        "      --gl API         OpenGL back end: osmesa, egl or auto (default: $ELM_GL,\n"
        "                       else auto: OSMesa, EGL where OSMesa has no context)\n"
        "      --camera C       camera-aware bake for glTF camera C (name, index in\n"
        "                       cameras[], or 'all'): glTF BRDF with specular for that\n"
        "                       camera, layers diffuse.* and specular.*; several\n"
        "                       cameras: files LIGHT.CAMERA.exr\n"
        "      --eye, --target, --up, --fov  an explicit camera instead, as elm-apply's\n"
        "      --specular M     gltf (default: glTF 2.0 metallic-roughness) or paper (its\n"
        "                       trick: Blinn-Phong of a second light at the camera)\n"
        "      --environment FILE  camera-aware bakes: add the reflection of this\n"
        "                       environment (equirectangular EXR or PNG, or six cube\n"
        "                       faces FILE with %%s = px nx py ny pz nz) to the light\n"
        "                       channel, layer reflection.*\n"
        "      --environment-scale S  multiply the environment's pixels by S (default 1;\n"
        "                       a 16-bit PNG holds values 0..1)\n"
        "      --progress, --no-progress  progress on stderr (default: when a terminal)\n"
        "  -q, --quiet          errors only;  -v, --verbose: per-stage times\n"
        "  -h, --help           this help;    -V, --version: version\n");
}

typedef struct job {
    elm_light *light;
    const cli_view *view;      /* camera-aware: the camera, else NULL */
    elm_light_def def;         /* bake desc + format after all overrides */
    elm_bake_params params;
    char path[4096];
    elm_atomic *out;
    int fd;
    /* for --report */
    elm_bake_stats stats;
    double t_write;
    uint32_t width, height;
    double near_plane, far_plane;
    uint64_t covered, drawn, culled;
    int skip;                  /* the output is up to date: not rebaked */
    char digest[17];
} job;

/* A light's texture file names (elm_light.cookie_name) as elm:cookie
 * records them: ", " between the faces of a cube. */
static const char *cookie_names(const elm_light *l, char *out, size_t size)
{
    size_t o = 0;
    out[0] = 0;
    for (const char *n = l->cookie_name; n && *n; n += strlen(n) + 1) {
        int w = snprintf(out + o, size - o, "%s%s", o ? ", " : "", n);
        if (w < 0 || (size_t)w >= size - o)
            break;              /* cut: what fits stays */
        o += (size_t)w;
    }
    return out;
}

/* The texture files of the light file's lights, for the depfile. */
static void cookie_deps(const elm_scene *s, const char *lights_file, cli_paths *deps)
{
    const char *slash = strrchr(lights_file, '/');
    int dl = slash ? (int)(slash - lights_file) + 1 : 0;
    for (uint32_t i = 0; i < s->light_count; i++)
        for (const char *n = s->lights[i].cookie_name; n && *n; n += strlen(n) + 1) {
            char path[8192];
            snprintf(path, sizeof path, "%.*s%s", dl, lights_file, n);
            cli_paths_add_real(deps, path);
        }
}

static const char *type_name(elm_light_type t)
{
    return elm_light_type_name(t);
}

static const char *format_ext(elm_out_format f)
{
    return (f == ELM_FORMAT_PNG8 || f == ELM_FORMAT_PNG16) ? ".png" : ".exr";
}

static int parse_format(const char *s, elm_out_format *out)
{
    static const struct { const char *name; elm_out_format f; } tab[] = {
        { "exr", ELM_FORMAT_EXR }, { "exr-float", ELM_FORMAT_EXR_FLOAT },
        { "png8", ELM_FORMAT_PNG8 }, { "png16", ELM_FORMAT_PNG16 },
    };
    for (size_t i = 0; i < sizeof tab / sizeof tab[0]; i++)
        if (strcmp(s, tab[i].name) == 0) {
            *out = tab[i].f;
            return 1;
        }
    return 0;
}

static const char *format_name(elm_out_format f)
{
    switch (f) {
    case ELM_FORMAT_EXR_FLOAT: return "exr-float";
    case ELM_FORMAT_PNG8: return "png8";
    case ELM_FORMAT_PNG16: return "png16";
    default: return "exr";
    }
}

static uint32_t depth_bits(elm_out_format f)
{
    return f == ELM_FORMAT_PNG8 ? 8 : f == ELM_FORMAT_PNG16 ? 16 : 32;
}

static double job_texels(const job *j)
{
    double r = j->params.resolution;
    return r * r * (j->params.layout == ELM_LAYOUT_CUBE ? 6.0 : 1.0);
}

typedef struct report_times {
    double load, decode, upload, total;
} report_times;

/* --report: the run as JSON (see elm-bake(1), REPORT). */
static int write_report(cli_report *r, const elm_scene *s, const job *jobs, int njobs, const char *scene_path,
                        const report_times *t)
{
    const double t_load = t->load, t_decode = t->decode, t_upload = t->upload, t_total = t->total;
    cli_json j;
    memset(&j, 0, sizeof j);
    cli_json_object(&j, NULL);
    cli_json_str(&j, "tool", "elm-bake");
    cli_json_str(&j, "version", ELM_VERSION_STRING);
    cli_json_uint(&j, "elmFormat", ELM_FORMAT_VERSION);
    cli_json_object(&j, "scene");
    cli_json_str(&j, "path", scene_path);
    cli_json_str(&j, "digest", s->digest);
    cli_json_uint(&j, "triangles", elm_scene_triangle_count(s));
    cli_json_uint(&j, "instances", s->instance_count);
    cli_json_uint(&j, "textures", s->texture_count);
    cli_json_uint(&j, "lights", s->light_count);
    cli_json_end(&j);
    cli_json_object(&j, "seconds");
    cli_json_seconds(&j, "load", t_load);
    cli_json_seconds(&j, "textureDecode", t_decode);
    cli_json_seconds(&j, "upload", t_upload);
    cli_json_seconds(&j, "total", t_total);
    cli_json_end(&j);
    cli_json_array(&j, "lights");
    for (int i = 0; i < njobs; i++) {
        const job *b = &jobs[i];
        const elm_bake_params *p = &b->params;
        cli_json_object(&j, NULL);
        cli_json_str(&j, "name", b->light->name);
        cli_json_str(&j, "type", type_name(b->light->type));
        cli_json_str(&j, "layout", p->layout == ELM_LAYOUT_CUBE ? "cube" : "single");
        cli_json_uint(&j, "resolution", p->resolution);
        cli_json_uint(&j, "width", b->width);
        cli_json_uint(&j, "height", b->height);
        cli_json_str(&j, "format", format_name(b->def.format));
        cli_json_num(&j, "near", b->near_plane);
        cli_json_num(&j, "far", b->far_plane);
        cli_json_uint(&j, "texels", (uint64_t)b->width * b->height);
        cli_json_uint(&j, "texelsCovered", b->covered);
        cli_json_uint(&j, "trianglesDrawn", b->drawn);
        cli_json_uint(&j, "trianglesCulled", b->culled);
        cli_json_object(&j, "seconds");
        cli_json_seconds(&j, "upload", b->stats.upload);
        cli_json_seconds(&j, "setup", b->stats.setup);
        cli_json_seconds(&j, "render", b->stats.render);
        cli_json_seconds(&j, "readback", b->stats.readback);
        cli_json_seconds(&j, "encode", b->stats.encode);
        cli_json_seconds(&j, "write", b->t_write);
        cli_json_end(&j);
        int is_stdout = strcmp(b->path, "<stdout>") == 0;
        cli_json_str(&j, "output", is_stdout ? "-" : b->path);
        cli_json_str(&j, "inputDigest", b->digest);
        char fd[17] = "";
        if (!is_stdout)
            cli_file_digest(b->path, fd);
        cli_json_str(&j, "outputDigest", fd[0] ? fd : NULL);
        cli_json_end(&j);
    }
    cli_json_end(&j);
    /* lights of the scene that --light left out */
    cli_json_array(&j, "skipped");
    for (uint32_t k = 0; k < s->light_count; k++) {
        int baked = 0;
        for (int i = 0; i < njobs && !baked; i++)
            baked = jobs[i].light == &s->lights[k];
        if (!baked)
            cli_json_str(&j, NULL, s->lights[k].name);
    }
    cli_json_end(&j);
    cli_json_end(&j);
    int ok = cli_report_commit(r, &j);
    cli_json_free(&j);
    return ok;
}

static void print_light_json(const job *j)
{
    const elm_light *l = j->light;
    const elm_bake_params *p = &j->params;
    printf("{\"name\":\"");
    cli_escape(stdout, l->name, strlen(l->name), CLI_ESC_JSON);
    printf("\",\"type\":\"%s\",\"color\":[%.9g,%.9g,%.9g],\"intensity\":%.9g,\"range\":", type_name(l->type),
           l->color[0], l->color[1], l->color[2], l->intensity);
    if (l->range > 0) printf("%.9g", l->range); else printf("null");
    printf(",\"position\":[%.17g,%.17g,%.17g],\"direction\":[%.17g,%.17g,%.17g]", l->position[0],
           l->position[1], l->position[2], l->direction[0], l->direction[1], l->direction[2]);
    if (l->type == ELM_LIGHT_SPOT)
        printf(",\"spot\":{\"innerConeAngle\":%.9g,\"outerConeAngle\":%.9g}", l->inner_cone, l->outer_cone);
    printf(",\"bake\":{\"layout\":\"%s\",\"resolution\":%u,\"near\":", p->layout == ELM_LAYOUT_CUBE ? "cube" : "single",
           p->resolution);
    if (p->near_plane > 0) printf("%.17g", p->near_plane); else printf("\"fit\"");
    printf(",\"far\":");
    if (p->far_plane > 0) printf("%.17g", p->far_plane); else printf("\"fit\"");
    printf(",\"bias\":{\"constant\":%.9g,\"slope\":%.9g,\"absolute\":%.9g},\"ambient\":[%.9g,%.9g,%.9g],"
           "\"format\":\"%s\",\"output\":\"",
           p->bias_constant, p->bias_slope, p->bias_absolute, p->ambient[0], p->ambient[1], p->ambient[2],
           format_name(j->def.format));
    cli_escape(stdout, j->path, strlen(j->path), CLI_ESC_JSON);
    printf("\"}}\n");
}


int main(int argc, char **argv)
{
    cli_start("elm-bake");
    cli_startup(argc, argv, 1024ull * 1024, 1024ull * 1024);
    double t_main = cli_now(), t_before_main = cli_since_start();
    double t_context = 0.0, t_upload = 0.0, t_lights = 0.0, t_commit = 0.0;
    const char *out = NULL, *lights_file = NULL, *depfile = NULL, *asset_root = NULL, *report_path = NULL, *plan_path = NULL;
    cli_report report = { NULL, NULL, -1 };
    const char *select[MAX_SELECT];
    int nselect = 0, scene_index = -1, list = 0, threads = 0, force = 0;
    int progress = -1;          /* --progress 1, --no-progress 0 */
    /* command-line bake settings: they override the lights file */
    elm_bake_desc cl = { 0 };
    elm_out_format cl_format = ELM_FORMAT_DEFAULT;
    int cl_ambient = 0, no_incident = 0;
    enum { O_LIGHTS = 256, O_LIGHT, O_SCENE, O_SIZE, O_FORMAT, O_BIAS, O_NEAR, O_FAR, O_AMBIENT,
           O_LIST, O_PROGRESS, O_NO_PROGRESS, O_ASSET_ROOT, O_LIMIT, O_REPORT, O_PLAN, O_PIPELINE,
           O_PAPER_SPECULAR, O_NO_INCIDENT, O_FORCE, O_GL, O_SPECULAR, O_ENVIRONMENT, O_ENVIRONMENT_SCALE,
           O_COMPRESSION };
    int compression = 0, zip_level = 0;     /* --compression: elm_write_desc's */
    const char *env_path = NULL;
    double env_scale = 1.0;
    int have_env_scale = 0;
    elm_environment *env = NULL;
    cli_view_opts vo = CLI_VIEW_OPTS_INIT;
    elm_shading_model model = ELM_MODEL_GLTF;
    int have_specular = 0;
    cli_view *views = NULL;
    int nviews = 0, share_fits = 1;
    /* --plan: the options that shape the maps, as given, for every job */
    static const struct { int c; const char *name; } forward_names[] = {
        { O_LIGHTS, "--lights" }, { O_SCENE, "--scene" }, { O_SIZE, "--size" }, { O_BIAS, "--bias" },
        { O_NEAR, "--near" }, { O_FAR, "--far" }, { O_AMBIENT, "--ambient" }, { 'j', "--threads" },
        { O_ASSET_ROOT, "--asset-root" }, { O_LIMIT, "--limit" }, { O_PIPELINE, "--pipeline" },
        { O_PAPER_SPECULAR, "--paper-specular" }, { O_NO_INCIDENT, "--no-incident" }, { O_GL, "--gl" },
        { O_COMPRESSION, "--compression" },
    };
    const char *forward[MAX_FORWARD];
    int nforward = 0;
    int paper = 0;
    const char *gl_arg = NULL;     /* --gl */
    elm_gl_api gl = ELM_GL_AUTO;
    elm_paper_bake_options popt = { 0 };
    static const struct option opts[] = {
        { "output", required_argument, NULL, 'o' }, { "lights", required_argument, NULL, O_LIGHTS },
        { "light", required_argument, NULL, O_LIGHT }, { "scene", required_argument, NULL, O_SCENE },
        { "size", required_argument, NULL, O_SIZE }, { "format", required_argument, NULL, O_FORMAT },
        { "bias", required_argument, NULL, O_BIAS }, { "near", required_argument, NULL, O_NEAR },
        { "far", required_argument, NULL, O_FAR }, { "ambient", required_argument, NULL, O_AMBIENT },
        { "threads", required_argument, NULL, 'j' }, { "list-lights", no_argument, NULL, O_LIST },
        { "progress", no_argument, NULL, O_PROGRESS }, { "no-progress", no_argument, NULL, O_NO_PROGRESS },
        { "limit", required_argument, NULL, O_LIMIT }, { "report", required_argument, NULL, O_REPORT },
        { "plan", required_argument, NULL, O_PLAN },
        { "pipeline", required_argument, NULL, O_PIPELINE },
        { "gl", required_argument, NULL, O_GL },
        { "paper-specular", required_argument, NULL, O_PAPER_SPECULAR },
        { "no-incident", no_argument, NULL, O_NO_INCIDENT },
        { "force", no_argument, NULL, O_FORCE }, { "specular", required_argument, NULL, O_SPECULAR },
        { "environment", required_argument, NULL, O_ENVIRONMENT },
        { "environment-scale", required_argument, NULL, O_ENVIRONMENT_SCALE },
        { "compression", required_argument, NULL, O_COMPRESSION },
        CLI_VIEW_LONGOPTS,
        { "depfile", required_argument, NULL, 'M' }, { "asset-root", required_argument, NULL, O_ASSET_ROOT },
        { "quiet", no_argument, NULL, 'q' }, { "verbose", no_argument, NULL, 'v' },
        { "help", no_argument, NULL, 'h' }, { "version", no_argument, NULL, 'V' },
        { NULL, 0, NULL, 0 }
    };
    int c;
    unsigned long u;
    double v[3];
    elm_limits limits = { 0 };
    while ((c = getopt_long(argc, argv, "o:j:M:qvhV", opts, NULL)) != -1) {
        for (size_t k = 0; k < sizeof forward_names / sizeof forward_names[0]; k++)
            if (forward_names[k].c == c) {
                if (nforward + 2 > MAX_FORWARD) {
                    cli_error("too many options");
                    return EXIT_USAGE;
                }
                forward[nforward++] = forward_names[k].name;
                if (optarg)     /* options without an argument forward their name alone */
                    forward[nforward++] = optarg;
            }
        int view_ok = 1;
        if (cli_view_option(c, optarg, &vo, &view_ok)) {
            if (!view_ok)
                return EXIT_USAGE;
            continue;
        }
        switch (c) {
        case 'o': out = optarg; break;
        case O_SPECULAR:
            if (strcmp(optarg, "gltf") != 0 && strcmp(optarg, "paper") != 0) {
                cli_error("--specular: need gltf or paper, not '%s'", optarg);
                return EXIT_USAGE;
            }
            model = optarg[0] == 'g' ? ELM_MODEL_GLTF : ELM_MODEL_PAPER;
            have_specular = 1;
            break;
        case O_ENVIRONMENT: env_path = optarg; break;
        case O_ENVIRONMENT_SCALE:
            if (!cli_parse_env_scale(optarg, &env_scale))
                return EXIT_USAGE;
            have_env_scale = 1;
            break;
        case O_LIGHTS: lights_file = optarg; break;
        case O_LIGHT:
            if (nselect >= MAX_SELECT) { cli_error("too many --light options (max %d)", MAX_SELECT); return EXIT_USAGE; }
            select[nselect++] = optarg;
            break;
        case O_SCENE:
            if (!cli_parse_scene(optarg, &scene_index))
                return EXIT_USAGE;
            break;
        case O_SIZE:
            if (!cli_parse_uint(optarg, 16384, &u) || u < 1) { cli_error("--size: need an integer in 1..16384, not '%s'", optarg); return EXIT_USAGE; }
            cl.resolution = (uint32_t)u;
            break;
        case O_FORMAT:
            if (!parse_format(optarg, &cl_format)) { cli_error("--format: unknown format '%s' (exr, exr-float, png8, png16)", optarg); return EXIT_USAGE; }
            break;
        case O_COMPRESSION:
            if (!cli_parse_compression(optarg, &compression, &zip_level))
                return EXIT_USAGE;
            break;
        case O_BIAS: {
            int n = cli_parse_doubles(optarg, v, 3);
            if (!n || v[0] < 0 || (n > 1 && v[1] < 0) || (n > 2 && v[2] < 0)) {
                cli_error("--bias: need C[,S[,A]] with non-negative numbers, not '%s'", optarg);
                return EXIT_USAGE;
            }
            cl.bias_constant = v[0]; cl.set_bias_constant = 1;
            if (n > 1) { cl.bias_slope = v[1]; cl.set_bias_slope = 1; }
            if (n > 2) { cl.bias_absolute = v[2]; cl.set_bias_absolute = 1; }
            break;
        }
        case O_NEAR:
            if (!cli_parse_double(optarg, &cl.near_plane) || cl.near_plane <= 0) { cli_error("--near: need a positive number, not '%s'", optarg); return EXIT_USAGE; }
            break;
        case O_FAR:
            if (!cli_parse_double(optarg, &cl.far_plane) || cl.far_plane <= 0) { cli_error("--far: need a positive number, not '%s'", optarg); return EXIT_USAGE; }
            break;
        case O_AMBIENT:
            if (cli_parse_doubles(optarg, v, 3) != 3 || v[0] < 0 || v[1] < 0 || v[2] < 0) { cli_error("--ambient: need R,G,B >= 0, not '%s'", optarg); return EXIT_USAGE; }
            for (int k = 0; k < 3; k++) cl.ambient[k] = (float)v[k];
            cl_ambient = 1;
            break;
        case 'j':
            if (!cli_parse_threads(optarg, 64, &threads))
                return EXIT_USAGE;
            break;
        case O_LIST: list = 1; break;
        case O_FORCE: force = 1; break;
        case 'M': depfile = optarg; break;
        case O_REPORT: report_path = optarg; break;
        case O_PLAN: plan_path = optarg; break;
        case O_ASSET_ROOT: asset_root = optarg; break;
        case O_LIMIT:
            if (!cli_parse_limit(optarg, &limits))
                return EXIT_USAGE;
            break;
        case O_PIPELINE:
            if (!cli_parse_pipeline(optarg, &paper))
                return EXIT_USAGE;
            break;
        case O_GL: gl_arg = optarg; break;
        case O_PAPER_SPECULAR: {
            double sv[4];
            int n = cli_parse_doubles(optarg, sv, 4);
            if (n < 3 || (n == 4 && !(sv[3] > 0 && sv[3] <= 128))) {
                cli_error("--paper-specular: need X,Y,Z[,SHININESS in (0,128]], not '%s'", optarg);
                return EXIT_USAGE;
            }
            popt.specular = 1;
            memcpy(popt.eye, sv, sizeof popt.eye);
            popt.shininess = n == 4 ? sv[3] : 32.0;
            break;
        }
        case O_NO_INCIDENT: no_incident = 1; break;
        case O_PROGRESS: progress = 1; break;
        case O_NO_PROGRESS: progress = 0; break;
        case 'q': cli_verbosity = 0; break;
        case 'v': cli_verbosity = 2; break;
        case 'h': usage(stdout); return cli_stdout_done();
        case 'V': printf("elm-bake %s (build %s, ELM format %d)\n", ELM_VERSION_STRING, elm_build_id(), ELM_FORMAT_VERSION); return cli_stdout_done();
        default: usage(stderr); return EXIT_USAGE;
        }
    }
    if (!cli_parse_gl(gl_arg, &gl))
        return EXIT_USAGE;
    if (optind != argc - 1) {
        cli_error(optind >= argc ? "no scene file given" : "one scene file only (got %d)", argc - optind);
        usage(stderr);
        return EXIT_USAGE;
    }
    if (!out && !list) {
        cli_error("no output given: use -o DIR or -o FILE");
        return EXIT_USAGE;
    }
    if (cl.near_plane > 0 && cl.far_plane > 0 && cl.near_plane >= cl.far_plane) {
        cli_error("--near %g must be smaller than --far %g", cl.near_plane, cl.far_plane);
        return EXIT_USAGE;
    }
    if (compression && (cl_format == ELM_FORMAT_PNG8 || cl_format == ELM_FORMAT_PNG16)) {
        cli_error("--compression: only EXR maps are compressed this way, not --format %s",
                  cl_format == ELM_FORMAT_PNG8 ? "png8" : "png16");
        return EXIT_USAGE;
    }
    if (paper && cl.resolution > ELM_PAPER_MAX_RESOLUTION) {
        cli_error("--size %u: the paper's pipeline renders maps of at most %u^2 (its 8-bit "
                  "framebuffer); use --pipeline elm for larger maps", cl.resolution, ELM_PAPER_MAX_RESOLUTION);
        return EXIT_USAGE;
    }
    if (popt.specular && !paper) {
        cli_error("--paper-specular needs --pipeline paper");
        return EXIT_USAGE;
    }
    if (!cli_view_opts_check(&vo))
        return EXIT_USAGE;
    const int camera_aware = vo.camera || vo.have_eye;
    if (have_specular && !camera_aware) {
        cli_error("--specular needs a camera (--camera or --eye/--target): view-independent maps are Lambert");
        return EXIT_USAGE;
    }
    if ((env_path || have_env_scale) && !camera_aware) {
        cli_error("--environment%s needs a camera (--camera or --eye/--target): the reflection is seen from one "
                  "point of view", env_path ? "" : "-scale");
        return EXIT_USAGE;
    }
    if (camera_aware && (paper || plan_path)) {
        cli_error("--camera/--eye: %s", paper ? "the paper's pipeline has its own trick, --paper-specular"
                                             : "camera-aware bakes cannot be planned (--plan) yet");
        return EXIT_USAGE;
    }
    cli_progress = cli_progress_mode(progress);
    threads = elm_threads_resolve(threads);
    const char *scene_path = argv[optind];
    int from_stdin = strcmp(scene_path, "-") == 0;
    int to_stdout = out && strcmp(out, "-") == 0;
    if (to_stdout && !list && !cli_stdout_ok())
        return EXIT_USAGE;
    if (report_path && strcmp(report_path, "-") == 0 && (to_stdout || list)) {
        cli_error("--report -: standard output already takes the %s: give a file", list ? "light list" : "map");
        return EXIT_USAGE;
    }
    if (plan_path && (list || to_stdout || from_stdin || depfile || report_path)) {
        cli_error("--plan: %s", list ? "and --list-lights exclude each other"
                                : to_stdout ? "the jobs need output files: use -o DIR"
                                : from_stdin ? "the jobs need a scene file, not standard input"
                                : "-M and --report belong to the jobs the plan runs");
        return EXIT_USAGE;
    }
    if (to_stdout && depfile) {
        cli_error("-M: standard output cannot be a make target: use -o FILE or -o DIR");
        return EXIT_USAGE;
    }
    cli_install_signals();
    elm_log log = cli_log();

    /* ---- load ---- */
    double t_load = cli_now();
    double t_decode = 0.0;
    /* A bake samples base colour only (view-independent: Lambert, none of
     * the glTF BRDF's textures; camera-aware: those too); --list-lights
     * samples nothing. */
    elm_gltf_desc gd = { .path = scene_path, .scene_index = scene_index, .set_scene_index = scene_index >= 0,
                         .log = log, .out_decode_seconds = &t_decode, .asset_root = asset_root,
                         .skip_textures = ELM_GLTF_SKIP_EMISSIVE | (camera_aware && !list ? 0u : ELM_GLTF_SKIP_PBR) |
                                          (list ? ELM_GLTF_SKIP_BASE_COLOR : 0u) };
    /* --limit memory-bytes as the user gave it: then the whole run is held
     * to it (elm_memory_*), not only each part */
    const uint64_t user_memory = limits.max_memory_bytes;
    elm_limits_resolve(&limits);
    gd.limits = limits;
    cli_paths deps = { NULL, 0, 0, 0 }, targets = { NULL, 0, 0, 0 };
    gd.file_fn = cli_paths_collect;
    gd.file_user = &deps;
    elm_scene *scene = NULL;
    elm_error err = { 0 };
    elm_status st;
    int lrc = cli_scene_load(&gd, &scene);
    if (lrc != EXIT_OK) {
        cli_paths_free(&deps);
        return lrc;
    }
    if (from_stdin)
        scene_path = "<stdin>";
    elm_light_def *defs = NULL;
    if (lights_file)
        cli_paths_add_real(&deps, lights_file);
    int frc = cli_scene_finish(scene, scene_path, lights_file, &limits, &defs);
    if (frc != EXIT_OK) {
        free(defs);
        elm_scene_destroy(scene);
        cli_paths_free(&deps);
        return frc;
    }
    if (lights_file)
        cookie_deps(scene, lights_file, &deps);
    if (env_path && !list) {
        st = elm_environment_load(env_path, env_scale, &limits, &env, &err);
        if (st != ELM_OK) {
            cli_error("--environment: %s", err.message[0] ? err.message : elm_status_string(st));
            free(defs);
            elm_scene_destroy(scene);
            cli_paths_free(&deps);
            return cli_exit_for(st);
        }
        const char *pct = strstr(env_path, "%s");
        static const char *const faces[6] = { "px", "nx", "py", "ny", "pz", "nz" };
        for (int f = 0; f < (pct ? 6 : 1); f++) {
            char path[4096];
            if (pct)
                snprintf(path, sizeof path, "%.*s%s%s", (int)(pct - env_path), env_path, faces[f], pct + 2);
            else
                snprintf(path, sizeof path, "%s", env_path);
            cli_paths_add_real(&deps, path);
        }
        cli_info("environment %s: cube %u^2, %u levels", env_path, env->size, env->levels);
    }
    t_load = cli_now() - t_load;
    cli_info("load: %.3f s, of which texture decode %.3f s (%llu triangles, %u lights, %u textures)", t_load, t_decode,
             (unsigned long long)elm_scene_triangle_count(scene), scene->light_count, scene->texture_count);

    int rc = EXIT_OK;
    job *jobs = NULL;
    int njobs = 0;
    elm_context *ctx = NULL;
    elm_paper *pctx = NULL;

    if (!scene->light_count) {
        cli_error("%s: the scene has no lights (KHR_lights_punctual); give some with --lights FILE", scene_path);
        rc = EXIT_INPUT;
        goto done;
    }
    for (int i = 0; i < nselect; i++) {
        int found = 0;
        for (uint32_t k = 0; k < scene->light_count; k++)
            found |= strcmp(scene->lights[k].name, select[i]) == 0;
        if (!found) {
            char names[512] = "";
            for (uint32_t k = 0; k < scene->light_count && strlen(names) < 400; k++) {
                strcat(names, k ? ", " : "");
                strncat(names, scene->lights[k].name, 60);
            }
            cli_error("%s: no light named \"%s\" (lights: %s)", scene_path, select[i], names);
            rc = EXIT_INPUT;
            goto done;
        }
    }

    /* ---- cameras (camera-aware bakes) ---- */
    if (camera_aware && !list) {
        views = calloc(scene->camera_count + 1, sizeof *views);
        nviews = views ? cli_views_resolve(scene, scene_path, &vo, 0, 0, views) : -1;
        if (!views) {
            cli_error("out of memory");
            rc = EXIT_LIMIT;
            goto done;
        }
        if (nviews < 0) {
            rc = EXIT_INPUT;
            goto done;
        }
        /* The specular is for a point of view: an orthographic camera has
         * none (skipped by --camera all, refused when chosen). */
        int kept = 0;
        for (int w = 0; w < nviews; w++) {
            if (!views[w].orthographic) {
                views[kept++] = views[w];
                continue;
            }
            if (!cli_view_all(&vo)) {
                cli_error("%s: camera \"%s\" is orthographic: a camera-aware bake needs a perspective camera (its "
                          "position is where the specular is seen from)", scene_path, views[w].name);
                rc = EXIT_INPUT;
                goto done;
            }
            cli_warn("note: %s: camera \"%s\" is orthographic: --camera all bakes no maps for it", scene_path,
                     views[w].name);
        }
        nviews = kept;
        if (!nviews) {
            cli_error("%s: no perspective camera to bake for", scene_path);
            rc = EXIT_INPUT;
            goto done;
        }
    }

    /* ---- jobs: which lights (times which cameras), with which settings, to which files ---- */
    jobs = calloc((size_t)scene->light_count * (size_t)(nviews ? nviews : 1), sizeof *jobs);
    if (!jobs) {
        cli_error("out of memory");
        rc = EXIT_LIMIT;
        goto done;
    }
    for (uint32_t k = 0; k < scene->light_count; k++) {
        int take = nselect == 0;
        for (int i = 0; i < nselect; i++)
            take |= strcmp(scene->lights[k].name, select[i]) == 0;
        if (!take)
            continue;
        for (int vi = 0; vi < (nviews ? nviews : 1); vi++) {
            job *j = &jobs[njobs++];
            j->light = &scene->lights[k];
            j->view = nviews ? &views[vi] : NULL;
            j->fd = -1;
            if (defs)
                j->def = defs[k];
            elm_bake_desc *d = &j->def.bake;
            if (cl.resolution) d->resolution = cl.resolution;
            if (cl.near_plane > 0) d->near_plane = cl.near_plane;
            if (cl.far_plane > 0) d->far_plane = cl.far_plane;
            if (cl.set_bias_constant) { d->bias_constant = cl.bias_constant; d->set_bias_constant = 1; }
            if (cl.set_bias_slope) { d->bias_slope = cl.bias_slope; d->set_bias_slope = 1; }
            if (cl.set_bias_absolute) { d->bias_absolute = cl.bias_absolute; d->set_bias_absolute = 1; }
            if (cl_ambient) memcpy(d->ambient, cl.ambient, sizeof d->ambient);
            if (cl_format) j->def.format = cl_format;
        }
    }

    /* Output paths. A directory (existing, or spelled with a trailing
     * slash) gets one file per light; anything else is one file. */
    struct stat sb;
    int out_is_dir = 0;
    if (to_stdout) {
        if (njobs != 1) {
            cli_error("-o -: %d lights to bake: standard output takes one (choose it with --light)", njobs);
            rc = EXIT_USAGE;
            goto done;
        }
        snprintf(jobs[0].path, sizeof jobs[0].path, "<stdout>");
    } else if (out) {
        size_t ol = strlen(out);
        const char *leaf = strrchr(out, '/');
        leaf = leaf ? leaf + 1 : out;
        const char *ext = strrchr(leaf, '.');
        /* A directory: one that exists, a trailing slash, or a name without
         * an extension (then created). */
        out_is_dir = (stat(out, &sb) == 0 && S_ISDIR(sb.st_mode)) || (ol && out[ol - 1] == '/') ||
                     !ext || ext == leaf;
        if (!out_is_dir) {
            if (njobs != 1) {
                cli_error("-o %s: %d lights to bake: give a directory, or choose one with --light", out, njobs);
                rc = EXIT_USAGE;
                goto done;
            }
            elm_out_format by_ext = ELM_FORMAT_DEFAULT;
            if (strcasecmp(ext, ".exr") == 0)
                by_ext = ELM_FORMAT_EXR;
            else if (strcasecmp(ext, ".png") == 0)
                by_ext = ELM_FORMAT_PNG16;
            else {
                cli_error("-o %s: cannot tell the format: name a .exr or .png file, or a directory", out);
                rc = EXIT_USAGE;
                goto done;
            }
            elm_out_format f = jobs[0].def.format;
            if (f && (f == ELM_FORMAT_PNG8 || f == ELM_FORMAT_PNG16) != (by_ext == ELM_FORMAT_PNG16)) {
                cli_error("-o %s: the extension contradicts the format %s", out, format_name(f));
                rc = EXIT_USAGE;
                goto done;
            }
            if (!f)
                jobs[0].def.format = by_ext;
            snprintf(jobs[0].path, sizeof jobs[0].path, "%s", out);
        } else {
            if (stat(out, &sb) != 0 && mkdir(out, 0777) != 0 && errno != EEXIST) {
                cli_error("%s: cannot create the output directory: %s", out, strerror(errno));
                rc = EXIT_OUTPUT;
                goto done;
            }
            for (int i = 0; i < njobs; i++) {
                job *j = &jobs[i];
                if (!j->def.format)
                    j->def.format = ELM_FORMAT_EXR;
                char base[256], cand[300];
                cli_sanitize(j->light->name, base, sizeof base);
                if (j->view && nviews > 1) {   /* LIGHT.CAMERA.exr */
                    char cam[128];
                    cli_sanitize(j->view->name, cam, sizeof cam);
                    snprintf(base + strlen(base), sizeof base - strlen(base), ".%s", cam);
                }
                /* unique, case-insensitively (for case-folding file systems) */
                for (int n = 1;; n++) {
                    if (n == 1) snprintf(cand, sizeof cand, "%s%s", base, format_ext(j->def.format));
                    else snprintf(cand, sizeof cand, "%s-%d%s", base, n, format_ext(j->def.format));
                    int clash = 0;
                    for (int k = 0; k < i && !clash; k++) {
                        const char *other = strrchr(jobs[k].path, '/');
                        clash = strcasecmp(other ? other + 1 : jobs[k].path, cand) == 0;
                    }
                    if (!clash)
                        break;
                }
                size_t len = strlen(out);
                snprintf(j->path, sizeof j->path, "%s%s%s", out, (len && out[len - 1] == '/') ? "" : "/", cand);
            }
        }
    }
    for (int i = 0; i < njobs; i++) {
        job *j = &jobs[i];
        if (!j->def.format)
            j->def.format = ELM_FORMAT_EXR;
        j->def.bake.depth_bits = depth_bits(j->def.format);
        if (paper && !j->def.bake.set_bias_constant) {
            j->def.bake.bias_constant = ELM_PAPER_DEFAULT_BIAS;
            j->def.bake.set_bias_constant = 1;
        }
        elm_status ps = elm_bake_params_resolve(scene, j->light, &j->def.bake, &log, &j->params);
        if (ps != ELM_OK) {
            rc = EXIT_INPUT;
            goto done;
        }
        if (j->view) {
            elm_view_camera *vc = &j->params.camera;
            vc->model = model;
            memcpy(vc->position, j->view->position, sizeof vc->position);
            memcpy(vc->view, j->view->view, sizeof vc->view);
            memcpy(vc->proj, j->view->proj, sizeof vc->proj);
            snprintf(vc->name, sizeof vc->name, "%s", j->view->source < 0 ? "" : j->view->name);
            j->params.environment = env;
        }
        /* The map is one float RGBA buffer: hold it to the memory budget
         * before rendering anything. */
        uint64_t r = j->params.resolution;
        if (paper && j->light->cookie) {
            char names[2048];
            cli_error("light \"%s\": its texture (%s) is not supported by --pipeline paper (fixed-function GL "
                      "has no per-pixel light colour); bake it with --pipeline elm", j->light->name,
                      cookie_names(j->light, names, sizeof names));
            rc = EXIT_INPUT;
            goto done;
        }
        if (paper && r > ELM_PAPER_MAX_RESOLUTION) {
            cli_error("light \"%s\": resolution %llu: the paper's pipeline renders maps of at most %u^2",
                      j->light->name, (unsigned long long)r, ELM_PAPER_MAX_RESOLUTION);
            rc = EXIT_INPUT;
            goto done;
        }
        uint64_t map_bytes = r * r * 16u * (j->params.layout == ELM_LAYOUT_CUBE ? 6u : 1u);
        if (j->view)        /* the diffuse and specular layers: 24 bytes a texel more */
            map_bytes = map_bytes / 4 * (env ? 13 : 10);   /* the reflection layer: 12 more */
        if (map_bytes > limits.max_memory_bytes) {
            cli_error("light \"%s\": a %llu^2%s map needs %llu bytes, over the memory limit of %llu "
                      "(--limit memory-bytes=N)", j->light->name, (unsigned long long)r,
                      j->params.layout == ELM_LAYOUT_CUBE ? " x 6 cube" : "", (unsigned long long)map_bytes,
                      (unsigned long long)limits.max_memory_bytes);
            rc = EXIT_LIMIT;
            goto done;
        }
        /* The incident layer (12 more bytes a texel): EXR only, and only
         * when it fits the budget too. */
        uint64_t with_inc = map_bytes + map_bytes / (j->view ? (env ? 13 : 10) : 4) * 3;
        if (j->def.format == ELM_FORMAT_PNG8 || j->def.format == ELM_FORMAT_PNG16 || no_incident) {
            j->params.no_incident = 1;
        } else if (with_inc > limits.max_memory_bytes) {
            j->params.no_incident = 1;
            cli_warn("light \"%s\": the map is written without its incident layer: RGBA and the layers "
                     "need %llu bytes, over the memory limit of %llu", j->light->name,
                     (unsigned long long)with_inc, (unsigned long long)limits.max_memory_bytes);
        }
        /* A budget the user set holds the whole run: the scene with its
         * OpenGL copies and this map with its render targets (maps are
         * baked one at a time), elm-bake(1) LIMITS. */
        if (user_memory) {
            unsigned faces = j->params.layout == ELM_LAYOUT_CUBE ? 6u : 1u;
            uint64_t scene_need = elm_memory_scene(scene, 0);
            if (env && j->view)     /* the environment's cube: elm's levels and OpenGL's */
                scene_need += elm_memory_environment(env->size);
            unsigned view = j->view ? ELM_MEM_VIEW | (env ? ELM_MEM_REFLECTION : 0u) : 0u;
            uint64_t need = scene_need + elm_memory_bake_map((uint32_t)r, faces,
                                                             view | (j->params.no_incident ? 0u : ELM_MEM_INCIDENT));
            uint64_t least = scene_need + elm_memory_bake_map((uint32_t)r, faces, view);
            /* sharing a light's view-independent part between cameras keeps
             * more (elm_context_share_views) */
            if (j->view && scene_need + elm_memory_bake_map((uint32_t)r, faces, view | ELM_MEM_SHARED |
                                                            (j->params.no_incident ? 0u : ELM_MEM_INCIDENT)) > user_memory)
                share_fits = 0;
            if (need > user_memory && least <= user_memory) {
                j->params.no_incident = 1;
                cli_warn("light \"%s\": the map is written without its incident layer: with it the run needs "
                         "%llu bytes, over the memory budget of %llu (--limit memory-bytes)", j->light->name,
                         (unsigned long long)need, (unsigned long long)user_memory);
            } else if (need > user_memory) {
                cli_error("light \"%s\": the scene (%llu bytes with its OpenGL copies) and a %llu^2%s map (%llu "
                          "bytes with its render targets%s) need %llu bytes, over the memory budget of %llu "
                          "(--limit memory-bytes; elm-bake(1) LIMITS)", j->light->name, (unsigned long long)scene_need,
                          (unsigned long long)r, faces > 1 ? " x 6 cube" : "", (unsigned long long)(least - scene_need),
                          j->params.no_incident ? "" : ", without its incident layer", (unsigned long long)least,
                          (unsigned long long)user_memory);
                rc = EXIT_LIMIT;
                goto done;
            }
        }
    }
    if (plan_path) {
        cli_plan_job *pj = calloc((size_t)njobs, sizeof *pj);
        char *exe = realpath("/proc/self/exe", NULL);
        const char *implicit[1] = { lights_file };
        if (!pj) {
            cli_error("out of memory");
            rc = EXIT_LIMIT;
        } else {
            for (int i = 0; i < njobs; i++) {
                pj[i].light = jobs[i].light->name;
                pj[i].output = jobs[i].path;
                pj[i].format = format_name(jobs[i].def.format);
            }
            if (!cli_plan_write(&(cli_plan_desc){ .path = plan_path, .exe = exe ? exe : argv[0], .args = forward,
                                                  .nargs = nforward, .scene = scene_path, .implicit = implicit,
                                                  .nimplicit = lights_file ? 1 : 0, .jobs = pj, .njobs = njobs }))
                rc = EXIT_OUTPUT;
            else
                cli_info("wrote %s: %d job%s", plan_path, njobs, njobs == 1 ? "" : "s");
        }
        free(pj);
        free(exe);
        goto done;
    }
    if (list) {
        for (int i = 0; i < njobs; i++)
            print_light_json(&jobs[i]);
        if (fflush(stdout) != 0 || ferror(stdout)) {
            cli_error("stdout: %s", strerror(errno));
            rc = EXIT_OUTPUT;
        }
        goto done;
    }

    /* An output whose header records this bake's input digest, format and
     * software version is up to date: left alone (unless --force). */
    int todo = njobs;
    char software[64];
    snprintf(software, sizeof software, "elm-bake %s (build %s)", ELM_VERSION_STRING, elm_build_id());
    for (int i = 0; i < njobs; i++) {
        job *j = &jobs[i];
        cli_map_digest(scene, j->light, &j->params, j->digest);
        if (force || to_stdout || paper)    /* a paper map's digest needs its bias: known after the bake */
            continue;
        elm_map_peek_info have;
        int png = j->def.format == ELM_FORMAT_PNG8 || j->def.format == ELM_FORMAT_PNG16;
        int want_layers = (j->params.no_incident ? 0 : ELM_LAYER_INCIDENT) |
                          (j->view && !png ? ELM_LAYER_DIFFUSE | ELM_LAYER_SPECULAR : 0) |
                          (j->view && env && !png ? ELM_LAYER_REFLECTION : 0);
        if (elm_map_peek(j->path, &have) != ELM_OK)
            continue;
        const char *why = strcmp(have.digest, j->digest) != 0 ? "its elm:inputDigest differs"
                          : have.format != j->def.format    ? "its format differs"
                          : have.layers != want_layers ? "its layers (incident, diffuse, specular, reflection) differ"
                          : strcmp(have.software, software) != 0 ? "another elm-bake version or build wrote it"
                                                              : NULL;
        if (why) {
            if (cli_verbosity >= 2)
                cli_info("light \"%s\": %s exists but %s: rebaking", j->light->name, j->path, why);
            continue;
        }
        j->skip = 1;
        todo--;
        if (cli_verbosity >= 2)
            cli_info("light \"%s\": %s is up to date (elm:inputDigest %s): not rebaked (--force rebakes)",
                     j->light->name, j->path, j->digest);
        cli_paths_add(&targets, j->path);
    }
    if (!todo) {
        if (depfile && !cli_depfile_commit(depfile, &targets, &deps))
            rc = EXIT_OUTPUT;
        goto done;
    }

    /* Temp files first: an unwritable output fails before any rendering. */
    if (report_path && !cli_report_open(&report, report_path)) {
        rc = EXIT_OUTPUT;
        goto done;
    }
    for (int i = 0; i < njobs && !to_stdout; i++) {
        if (jobs[i].skip)
            continue;
        st = elm_atomic_open(jobs[i].path, &jobs[i].out, &jobs[i].fd, &err);
        if (st != ELM_OK) {
            cli_error("%s", err.message);
            rc = st == ELM_ERR_LIMIT || st == ELM_ERR_OUT_OF_MEMORY ? EXIT_LIMIT : EXIT_OUTPUT;
            goto done;
        }
    }

    elm_context_desc cd = { .log = log, .threads = threads > 2 ? 2 : threads, .progress = cli_meter_progress(), .gl = gl };
    unsigned errs = cli_error_count;
    t_context = cli_now();
    st = paper ? elm_paper_create(&cd, &pctx) : elm_context_create(&cd, &ctx);
    t_context = cli_now() - t_context;
    if (st != ELM_OK) {
        cli_fail(st, errs, "cannot create the OpenGL context");
        rc = st == ELM_ERR_OUT_OF_MEMORY ? EXIT_LIMIT : EXIT_RENDER;
        goto done;
    }
    cli_info("context: %.3f s", t_context);
    t_upload = cli_now();
    errs = cli_error_count;
    st = paper ? ELM_OK : elm_context_upload(ctx, scene);
    if (st != ELM_OK) {
        cli_fail(st, errs, "cannot upload the scene to OpenGL");
        rc = cli_exit_for(st);
        goto done;
    }
    t_upload = cli_now() - t_upload;
    cli_info("upload: %.3f s", t_upload);
    /* Several cameras: each light's view-independent part is rendered once
     * (the jobs of a light are consecutive) and only the view pass per camera */
    const char *share_env = getenv("ELM_SHARE_VIEWS");
    if (ctx && nviews > 1 && !(share_env && strcmp(share_env, "0") == 0)) {
        if (share_fits)
            elm_context_share_views(ctx, 1);
        else
            cli_info("%d cameras: each light's view-independent part is rendered per camera (keeping it for the next "
                     "camera would pass the memory budget)", nviews);
    }
    int nshared = 0;
    uint64_t shared_tris = 0;

    /* Progress: each light weighs its texels, half render, half write (measured: about equal). */
    double total_texels = 0.0;
    for (int i = 0; i < njobs; i++)
        if (!jobs[i].skip)
            total_texels += job_texels(&jobs[i]);
    cli_meter_begin(total_texels);
    t_lights = cli_now();
    for (int i = 0; i < njobs; i++) {
        job *j = &jobs[i];
        if (j->skip)
            continue;
        const elm_bake_params *p = &j->params;
        double t_light = cli_now();
        cli_meter_step(0.5 * job_texels(j), "[%d/%d] light \"%s\" (%s, %u^2%s): render", i + 1, njobs, j->light->name,
                       type_name(j->light->type), p->resolution, p->layout == ELM_LAYOUT_CUBE ? " x 6" : "");
        elm_bake_stats bs;
        elm_map *map = NULL;
        elm_paper_bake_info pinfo = { 0 };
        if (paper) {
            memset(&bs, 0, sizeof bs);
            double t_call = cli_now();
            st = elm_paper_bake(pctx, scene, j->light, p, &popt, &pinfo, &map);
            bs.upload = pinfo.upload;   /* the first light's: the paper uploads as it bakes */
            bs.render = pinfo.render;   /* readback included */
            bs.setup = cli_now() - t_call - pinfo.upload - pinfo.render;  /* framebuffer and the rest */
            if (st == ELM_OK)
                cli_info("light \"%s\" (paper pipeline): GL scale %.6g, bias %.6g m, ramp near %.6g far %.6g, "
                         "spot exponent %.1f cutoff %.1f deg, %u pass%s",
                         j->light->name, pinfo.gl_scale, pinfo.bias, pinfo.near_plane, pinfo.far_plane,
                         pinfo.spot_exponent, pinfo.spot_cutoff_deg, pinfo.passes, pinfo.passes == 1 ? "" : "es");
        } else {
            st = elm_bake_run(ctx, scene, j->light, p, NULL, &bs, &map);
        }
        if (st != ELM_OK) {
            cli_error("light \"%s\": bake failed: %s", j->light->name, elm_status_string(st));
            rc = cli_exit_for(st);
            goto done;
        }
        char *digest = j->digest;
        elm_bake_params dp = j->params;
        if (paper) {    /* the map records the paper's bias in metres: digest what elm-apply sees */
            dp.bias_constant = map->bias_constant;
            dp.bias_slope = map->bias_slope;
            dp.bias_absolute = map->bias_absolute;
        }
        cli_map_digest(scene, j->light, &dp, digest);
        elm_write_desc wd = { .format = j->def.format, .threads = threads, .compression = compression,
                              .zip_level = zip_level, .light_type = type_name(j->light->type),
                              .light_name = j->light->name, .digest = digest, .software = software,
                              .progress = cli_meter_progress() };
        if (paper) {
            wd.pipeline = popt.specular ? "paper+specular" : "paper";
            wd.gl_scale = pinfo.gl_scale;
        }
        char cookie_digest[17], cookie[2048];
        if (j->light->cookie) {
            snprintf(cookie_digest, sizeof cookie_digest, "%016llx", (unsigned long long)j->light->cookie_digest);
            wd.cookie = cookie_names(j->light, cookie, sizeof cookie);
            wd.cookie_digest = cookie_digest;
        }
        cli_meter_step(0.5 * job_texels(j), "[%d/%d] light \"%s\": write %s", i + 1, njobs, j->light->name,
                       j->path);
        double t_write = cli_now();
        st = elm_map_write_fd(to_stdout ? 1 : j->fd, map, &wd, &err);
        t_write = cli_now() - t_write;
        j->stats = bs;
        j->t_write = t_write;
        j->width = map->width;
        j->height = map->height;
        j->near_plane = map->near_plane;
        j->far_plane = map->far_plane;
        j->covered = map->covered_texels;
        j->drawn = map->triangles_drawn;
        j->culled = map->triangles_culled;
        if (st != ELM_OK) {
            cli_error("%s: %s", j->path, err.message);
            elm_map_destroy(map);
            rc = EXIT_OUTPUT;
            goto done;
        }
        if (j->view)
            cli_info("light \"%s\": view-dependent (%s) for camera \"%s\" at (%.6g, %.6g, %.6g): layers diffuse, "
                     "specular%s%s", j->light->name, model == ELM_MODEL_PAPER ? "the paper's Blinn-Phong" : "glTF BRDF",
                     j->view->name, j->view->position[0], j->view->position[1], j->view->position[2],
                     env ? ", reflection" : "", j->params.no_incident ? "" : ", incident");
        if (j->view && bs.shared) {
            nshared++;
            shared_tris += map->triangles_drawn;
            cli_info("light \"%s\", camera \"%s\": shadow channel, incident layer and light-space G-buffer shared "
                     "from camera \"%s\" (geometry pass skipped: %llu triangles not drawn again); view pass only",
                     j->light->name, j->view->name, bs.shared_from, (unsigned long long)map->triangles_drawn);
        }
        if (!map->covered_texels)
            cli_warn("warning: light \"%s\" sees no geometry: its map is empty", j->light->name);
        if (j->def.format == ELM_FORMAT_EXR || j->def.format == ELM_FORMAT_DEFAULT) {
            float mx = 0.0f;
            uint64_t clipped = elm_map_half_saturated(map, &mx), texels = (uint64_t)map->width * map->height;
            if (clipped)
                cli_warn("warning: %s: light \"%s\": %llu of %llu texels (%.3g%%) have radiance above half float's "
                         "65504 (up to %.6g) and are clipped to 65504; bake with --format exr-float to keep them",
                         j->path, j->light->name, (unsigned long long)clipped, (unsigned long long)texels,
                         100.0 * (double)clipped / (double)texels, (double)mx);
        }
        elm_map_destroy(map);
        /* other: the digest, the saturation scan, the map's release, -v */
        t_light = cli_now() - t_light;
        cli_info("light \"%s\" (%s, %ux%u): %.3f s = upload %.3f s + setup %.3f s + render %.3f s + readback %.3f s"
                 " + encode %.3f s + write %.3f s + other %.3f s; near %.6g far %.6g; %llu of %llu texels covered;"
                 " %llu triangles drawn, %llu culled",
                 j->light->name, type_name(j->light->type), j->width, j->height, t_light, bs.upload, bs.setup,
                 bs.render, bs.readback, bs.encode, t_write,
                 t_light - bs.upload - bs.setup - bs.render - bs.readback - bs.encode - t_write, j->near_plane,
                 j->far_plane,
                 (unsigned long long)j->covered, (unsigned long long)j->width * j->height,
                 (unsigned long long)j->drawn, (unsigned long long)j->culled);
    }
    cli_meter_end();
    if (nviews > 1)
        cli_info("%d cameras: %d of the maps shared their light's view-independent part (shadow channel, incident "
                 "layer, light-space G-buffer) with the map before them; %llu triangle draws skipped", nviews, nshared,
                 (unsigned long long)shared_tris);
    t_lights = cli_now() - t_lights;
    t_commit = cli_now();
    /* Everything baked: make the outputs (and the depfile) appear, all
     * together; then the report, which describes them. */
    if (!to_stdout) {
        elm_atomic **outs = calloc((size_t)njobs + 1, sizeof *outs);
        size_t nout = 0;
        if (!outs) {
            cli_error("out of memory");
            rc = EXIT_LIMIT;
            goto done;
        }
        for (int i = 0; i < njobs; i++)
            if (!jobs[i].skip)      /* skipped ones are targets already */
                cli_paths_add(&targets, jobs[i].path);
        if (report_path && strcmp(report_path, "-") != 0)
            cli_paths_add(&targets, report_path);
        for (int i = 0; i < njobs; i++)
            if (!jobs[i].skip) {
                outs[nout++] = jobs[i].out;
                jobs[i].out = NULL;
            }
        if (depfile && !cli_depfile_write(depfile, &targets, &deps, &outs[nout])) {
            for (size_t k = 0; k < nout; k++)
                elm_atomic_abort(outs[k]);
            free(outs);
            rc = targets.failed || deps.failed ? EXIT_LIMIT : EXIT_OUTPUT;
            goto done;
        }
        if (depfile)
            nout++;
        st = elm_atomic_commit_all(outs, nout, &err);
        free(outs);
        if (st != ELM_OK) {
            cli_error("%s", err.message);
            rc = st == ELM_ERR_OUT_OF_MEMORY ? EXIT_LIMIT : EXIT_OUTPUT;
            goto done;
        }
        for (int i = 0; i < njobs; i++)
            if (!jobs[i].skip && cli_verbosity >= 2)
                cli_info("wrote %s", jobs[i].path);
    }
    if (report_path) {
        if (!write_report(&report, scene, jobs, njobs, scene_path,
                          &(report_times){ .load = t_load, .decode = t_decode, .upload = t_upload,
                                           .total = cli_now() - t_main }))
            rc = EXIT_OUTPUT;
    }
    t_commit = cli_now() - t_commit;

done:
    cli_progress_done();
    cli_report_abort(&report);
    double t_exit = cli_now();
    for (int i = 0; i < njobs; i++)
        elm_atomic_abort(jobs[i].out);
    elm_context_destroy(ctx);
    elm_paper_destroy(pctx);
    cli_paths_free(&deps);
    cli_paths_free(&targets);
    free(jobs);
    free(views);
    free(defs);
    elm_environment_destroy(env);
    elm_scene_destroy(scene);
    if (cli_verbosity >= 2 && rc == EXIT_OK && !list) {
        const cli_stage stages[] = { { "load", t_load }, { "context", t_context }, { "upload", t_upload },
                                     { "lights", t_lights }, { "commit", t_commit }, { "exit", cli_now() - t_exit } };
        cli_time_line(t_before_main, t_main, stages, (int)(sizeof stages / sizeof stages[0]));
    }
    return cli_exit(rc);
}
