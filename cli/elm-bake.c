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
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

#include "../formats/formats.h"
#include "common.h"

#define MAX_SELECT 256

static void usage(FILE *f)
{
    fprintf(f,
        "usage: elm-bake [-qvV] [-o OUT] [--lights FILE] [--light NAME]... [--scene N]\n"
        "                [--size N] [--format FMT] [--bias C[,S[,A]]] [--near Z] [--far Z]\n"
        "                [--ambient R,G,B] [-j N] [--list-lights] [--[no-]progress]\n"
        "                [-M DEPFILE] [--asset-root DIR] [--limit NAME=N]... SCENE\n"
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
        "      --bias C[,S[,A]] bias: constant and slope in texels, absolute in metres\n"
        "                       (default 0.5,1,0)\n"
        "      --near Z, --far Z  fix the depth range (default: fitted to what the light sees)\n"
        "      --ambient R,G,B  ambient radiance factor times albedo (default 0,0,0)\n"
        "  -j, --threads N      threads for rendering and compression\n"
        "      --list-lights    print the lights and their bake parameters as JSON lines\n"
        "  -M, --depfile FILE   write a make/ninja depfile listing every file read\n"
        "      --asset-root DIR folder for external URIs when SCENE is - (stdin)\n"
        "      --limit NAME=N   override a resource limit (see LIMITS in elm-bake(1))\n"
        "      --progress, --no-progress  progress on stderr (default: when a terminal)\n"
        "  -q, --quiet          errors only;  -v, --verbose: per-stage times\n"
        "  -h, --help           this help;    -V, --version: version\n");
}

typedef struct job {
    elm_light *light;
    elm_light_def def;         /* bake desc + format after all overrides */
    elm_bake_params params;
    char path[4096];
    elm_atomic *out;
    int fd;
} job;

static const char *type_name(elm_light_type t)
{
    return t == ELM_LIGHT_POINT ? "point" : t == ELM_LIGHT_SPOT ? "spot" : t == ELM_LIGHT_DIRECTIONAL ? "directional" : "none";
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
    cli_prog = "elm-bake";
    const char *out = NULL, *lights_file = NULL, *depfile = NULL, *asset_root = NULL;
    const char *select[MAX_SELECT];
    int nselect = 0, scene_index = -1, list = 0, threads = 0;
    int progress = isatty(2);
    /* command-line bake settings: they override the lights file */
    elm_bake_desc cl = { 0 };
    elm_out_format cl_format = ELM_FORMAT_DEFAULT;
    int cl_ambient = 0;
    enum { O_LIGHTS = 256, O_LIGHT, O_SCENE, O_SIZE, O_FORMAT, O_BIAS, O_NEAR, O_FAR, O_AMBIENT,
           O_LIST, O_PROGRESS, O_NO_PROGRESS, O_ASSET_ROOT, O_LIMIT };
    static const struct option opts[] = {
        { "output", required_argument, NULL, 'o' }, { "lights", required_argument, NULL, O_LIGHTS },
        { "light", required_argument, NULL, O_LIGHT }, { "scene", required_argument, NULL, O_SCENE },
        { "size", required_argument, NULL, O_SIZE }, { "format", required_argument, NULL, O_FORMAT },
        { "bias", required_argument, NULL, O_BIAS }, { "near", required_argument, NULL, O_NEAR },
        { "far", required_argument, NULL, O_FAR }, { "ambient", required_argument, NULL, O_AMBIENT },
        { "threads", required_argument, NULL, 'j' }, { "list-lights", no_argument, NULL, O_LIST },
        { "progress", no_argument, NULL, O_PROGRESS }, { "no-progress", no_argument, NULL, O_NO_PROGRESS },
        { "limit", required_argument, NULL, O_LIMIT },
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
        switch (c) {
        case 'o': out = optarg; break;
        case O_LIGHTS: lights_file = optarg; break;
        case O_LIGHT:
            if (nselect >= MAX_SELECT) { cli_error("too many --light options (max %d)", MAX_SELECT); return EXIT_USAGE; }
            select[nselect++] = optarg;
            break;
        case O_SCENE:
            if (!cli_parse_uint(optarg, 1u << 30, &u)) { cli_error("--scene: not a scene index: '%s'", optarg); return EXIT_USAGE; }
            scene_index = (int)u;
            break;
        case O_SIZE:
            if (!cli_parse_uint(optarg, 16384, &u) || u < 1) { cli_error("--size: need an integer in 1..16384, not '%s'", optarg); return EXIT_USAGE; }
            cl.resolution = (uint32_t)u;
            break;
        case O_FORMAT:
            if (!parse_format(optarg, &cl_format)) { cli_error("--format: unknown format '%s' (exr, exr-float, png8, png16)", optarg); return EXIT_USAGE; }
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
            if (!cli_parse_uint(optarg, 64, &u) || u < 1) { cli_error("-j: need a thread count in 1..64, not '%s'", optarg); return EXIT_USAGE; }
            threads = (int)u;
            break;
        case O_LIST: list = 1; break;
        case 'M': depfile = optarg; break;
        case O_ASSET_ROOT: asset_root = optarg; break;
        case O_LIMIT:
            if (!cli_parse_limit(optarg, &limits))
                return EXIT_USAGE;
            break;
        case O_PROGRESS: progress = 1; break;
        case O_NO_PROGRESS: progress = 0; break;
        case 'q': cli_verbosity = 0; break;
        case 'v': cli_verbosity = 2; break;
        case 'h': usage(stdout); return cli_stdout_done();
        case 'V': printf("elm-bake %s (ELM format %d)\n", ELM_VERSION_STRING, ELM_FORMAT_VERSION); return cli_stdout_done();
        default: usage(stderr); return EXIT_USAGE;
        }
    }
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
    cli_progress = progress;
    if (threads <= 0) {
        long n = sysconf(_SC_NPROCESSORS_ONLN);
        threads = n < 1 ? 1 : n > 8 ? 8 : (int)n;
    }
    const char *scene_path = argv[optind];
    int from_stdin = strcmp(scene_path, "-") == 0;
    int to_stdout = out && strcmp(out, "-") == 0;
    if (from_stdin && isatty(0)) {
        cli_error("refusing to read a binary scene from a terminal (SCENE is -)");
        return EXIT_USAGE;
    }
    if (to_stdout && !list && isatty(1)) {
        cli_error("refusing to write an image to a terminal (-o -): redirect standard output");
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
    elm_gltf_desc gd = { scene_path, scene_index, { 0 }, log, &t_decode, NULL, 0, asset_root, NULL, NULL };
    elm_limits_resolve(&limits);
    gd.limits = limits;
    cli_paths deps = { NULL, 0, 0, 0 }, targets = { NULL, 0, 0, 0 };
    gd.file_fn = cli_paths_collect;
    gd.file_user = &deps;
    void *stdin_data = NULL;
    if (from_stdin) {
        size_t n = 0;
        if (!cli_read_fd(0, limits.max_file_bytes, &stdin_data, &n)) {
            int e = errno;
            cli_error("<stdin>: %s", e == EFBIG ? "more than the input size limit" : strerror(e));
            return e == EFBIG ? EXIT_LIMIT : EXIT_INPUT;
        }
        gd.path = "<stdin>";
        gd.data = stdin_data;
        gd.data_size = n;
    }
    elm_scene *scene = NULL;
    char err[1024] = "";
    elm_status st = elm_gltf_load(&gd, &scene, err, sizeof err);
    free(stdin_data);
    if (st != ELM_OK) {
        cli_error("%s", err[0] ? err : elm_status_string(st));
        cli_paths_free(&deps);
        return cli_exit_for(st);
    }
    if (from_stdin)
        scene_path = "<stdin>";
    elm_light_def *defs = NULL;
    if (lights_file) {
        char *real = realpath(lights_file, NULL);
        if (real) {
            cli_paths_add(&deps, real);
            free(real);
        }
        st = elm_lights_file_apply(lights_file, &limits, scene, &defs, err, sizeof err);
        if (st != ELM_OK) {
            cli_error("%s", err[0] ? err : elm_status_string(st));
            elm_scene_destroy(scene);
            cli_paths_free(&deps);
            return cli_exit_for(st);
        }
    }
    st = elm_scene_validate(scene, err, sizeof err);
    if (st != ELM_OK) {
        cli_error("%s: %s", scene_path, err);
        free(defs);
        elm_scene_destroy(scene);
        cli_paths_free(&deps);
        return EXIT_INPUT;
    }
    t_load = cli_now() - t_load;
    cli_info("load: %.3f s, of which texture decode %.3f s (%llu triangles, %u lights, %u textures)", t_load, t_decode,
             (unsigned long long)elm_scene_triangle_count(scene), scene->light_count, scene->texture_count);

    int rc = EXIT_OK;
    job *jobs = NULL;
    int njobs = 0;
    elm_context *ctx = NULL;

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

    /* ---- jobs: which lights, with which settings, to which files ---- */
    jobs = calloc(scene->light_count, sizeof *jobs);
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
        job *j = &jobs[njobs++];
        j->light = &scene->lights[k];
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
                char base[128], cand[160];
                cli_sanitize(j->light->name, base, sizeof base);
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
        elm_status ps = elm_bake_params_resolve(scene, j->light, &j->def.bake, &log, &j->params);
        if (ps != ELM_OK) {
            rc = EXIT_INPUT;
            goto done;
        }
        /* The map is one float RGBA buffer: hold it to the memory budget
         * before rendering anything. */
        uint64_t r = j->params.resolution;
        uint64_t map_bytes = r * r * 16u * (j->params.layout == ELM_LAYOUT_CUBE ? 6u : 1u);
        if (map_bytes > limits.max_memory_bytes) {
            cli_error("light \"%s\": a %llu^2%s map needs %llu bytes, over the memory limit of %llu "
                      "(--limit memory-bytes=N)", j->light->name, (unsigned long long)r,
                      j->params.layout == ELM_LAYOUT_CUBE ? " x 6 cube" : "", (unsigned long long)map_bytes,
                      (unsigned long long)limits.max_memory_bytes);
            rc = EXIT_LIMIT;
            goto done;
        }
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

    /* Temp files first: an unwritable output fails before any rendering. */
    for (int i = 0; i < njobs && !to_stdout; i++) {
        st = elm_atomic_open(jobs[i].path, &jobs[i].out, &jobs[i].fd, err, sizeof err);
        if (st != ELM_OK) {
            cli_error("%s", err);
            rc = st == ELM_ERR_LIMIT || st == ELM_ERR_OUT_OF_MEMORY ? EXIT_LIMIT : EXIT_OUTPUT;
            goto done;
        }
    }

    elm_context_desc cd = { log, threads > 2 ? 2 : threads };
    unsigned errs = cli_error_count;
    st = elm_context_create(&cd, &ctx);
    if (st != ELM_OK) {
        cli_fail(st, errs, "cannot create the OpenGL context (OSMesa)");
        rc = st == ELM_ERR_OUT_OF_MEMORY ? EXIT_LIMIT : EXIT_RENDER;
        goto done;
    }
    double t_upload = cli_now();
    errs = cli_error_count;
    st = elm_context_upload(ctx, scene);
    if (st != ELM_OK) {
        cli_fail(st, errs, "cannot upload the scene to OpenGL");
        rc = cli_exit_for(st);
        goto done;
    }
    t_upload = cli_now() - t_upload;
    cli_info("upload: %.3f s", t_upload);

    for (int i = 0; i < njobs; i++) {
        job *j = &jobs[i];
        const elm_bake_params *p = &j->params;
        cli_progress_line("[%d/%d] %s (%s, %u^2%s)", i + 1, njobs, j->light->name, type_name(j->light->type),
                          p->resolution, p->layout == ELM_LAYOUT_CUBE ? " x 6" : "");
        elm_bake_stats bs;
        elm_map *map = NULL;
        st = elm_bake_run(ctx, scene, j->light, p, NULL, &bs, &map);
        if (st != ELM_OK) {
            cli_error("light \"%s\": bake failed: %s", j->light->name, elm_status_string(st));
            rc = cli_exit_for(st);
            goto done;
        }
        char digest[17];
        cli_map_digest(scene, j->light, &j->params, digest);
        char software[64];
        snprintf(software, sizeof software, "elm-bake %s", ELM_VERSION_STRING);
        elm_write_desc wd = { j->def.format, threads, 0, 0.0, type_name(j->light->type), j->light->name, digest, software };
        double t_write = cli_now();
        st = elm_map_write_fd(to_stdout ? 1 : j->fd, map, &wd, err, sizeof err);
        t_write = cli_now() - t_write;
        if (st != ELM_OK) {
            cli_error("%s: %s", j->path, err);
            elm_map_destroy(map);
            rc = EXIT_OUTPUT;
            goto done;
        }
        cli_info("light \"%s\" (%s, %ux%u): render %.3f s, readback %.3f s, encode %.3f s, write %.3f s; "
                 "near %.6g far %.6g; %llu of %llu texels covered; %llu triangles drawn, %llu culled",
                 j->light->name, type_name(j->light->type), map->width, map->height, bs.render, bs.readback,
                 bs.encode, t_write, map->near_plane, map->far_plane, (unsigned long long)map->covered_texels,
                 (unsigned long long)map->width * map->height, (unsigned long long)map->triangles_drawn,
                 (unsigned long long)map->triangles_culled);
        if (!map->covered_texels)
            cli_warn("warning: light \"%s\" sees no geometry: its map is empty", j->light->name);
        elm_map_destroy(map);
    }
    cli_progress_done();
    /* Everything baked: make the outputs (and the depfile) appear, all
     * together. */
    if (!to_stdout) {
        elm_atomic **outs = calloc((size_t)njobs + 1, sizeof *outs);
        if (!outs) {
            cli_error("out of memory");
            rc = EXIT_LIMIT;
            goto done;
        }
        for (int i = 0; i < njobs; i++)
            cli_paths_add(&targets, jobs[i].path);
        if (depfile && !cli_depfile_write(depfile, &targets, &deps, &outs[njobs])) {
            free(outs);
            rc = targets.failed || deps.failed ? EXIT_LIMIT : EXIT_OUTPUT;
            goto done;
        }
        for (int i = 0; i < njobs; i++) {
            outs[i] = jobs[i].out;
            jobs[i].out = NULL;
        }
        st = elm_atomic_commit_all(outs, (size_t)njobs + (depfile ? 1 : 0), err, sizeof err);
        free(outs);
        if (st != ELM_OK) {
            cli_error("%s", err);
            rc = st == ELM_ERR_OUT_OF_MEMORY ? EXIT_LIMIT : EXIT_OUTPUT;
            goto done;
        }
        for (int i = 0; i < njobs; i++)
            cli_info("wrote %s", jobs[i].path);
    }

done:
    cli_progress_done();
    for (int i = 0; i < njobs; i++)
        elm_atomic_abort(jobs[i].out);
    elm_context_destroy(ctx);
    cli_paths_free(&deps);
    cli_paths_free(&targets);
    free(jobs);
    free(defs);
    elm_scene_destroy(scene);
    return cli_exit(rc);
}
