/* elm-ref - the reference renderer: what elm-apply computes, by ray casting.
 *
 *   scene file --(formats/gltf)--> elm_scene (+ --lights FILE)
 *   lights: every scene light, or those named by --light
 *   camera: as elm-apply (--camera, --eye/--target/--up/--fov, --size)
 *   elm_ref_create (Embree BVH) -> elm_ref_render -> image + one mask per
 *   light -> temp files beside the targets -> renamed when all is written.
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

#include "../ref/ref.h"
#include "../formats/formats.h"
#include "common.h"

#define MAX_SELECT 256
#define DEFAULT_WIDTH 1024

static void usage(FILE *f)
{
    fprintf(f,
        "usage: elm-ref [-qvV] -o OUT [--camera NAME|INDEX] [--size WxH]\n"
        "               [--eye X,Y,Z --target X,Y,Z [--up X,Y,Z] [--fov DEG]]\n"
        "               [--base none|ambient:R,G,B|unlit] [--exposure EV] [--bits 8|16]\n"
        "               [--masks DIR] [--lights FILE] [--light NAME]... [--scene N]\n"
        "               [--brdf lambert|gltf] [--environment FILE [--environment-scale S]]\n"
        "               [--layers] [-j N] SCENE\n"
        "\n"
        "Renders the reference for elm-apply: direct light with exact hard shadows,\n"
        "one Embree shadow ray per light and pixel, in the same units (cd/m^2).\n"
        "\n"
        "  -o, --output OUT     .exr (linear float RGBA) or .png (sRGB)\n"
        "      --camera C       glTF camera by name or by index in cameras[] (default:\n"
        "                       the lowest index placed)\n"
        "      --eye, --target, --up, --fov  an explicit perspective camera instead\n"
        "                       (--fov: vertical, degrees, default 50)\n"
        "      --size WxH       image size, as elm-apply (default 1024 wide)\n"
        "      --base B         none (default), ambient:R,G,B or unlit, as elm-apply\n"
        "      --exposure EV    PNG: scale by 2^EV before sRGB (default 0)\n"
        "      --bits N         PNG bits per channel, 8 (default) or 16\n"
        "      --masks DIR      write DIR/<light>.png per light: 255 lit, 0 shadowed,\n"
        "                       128 not reached (outside the cone or the range)\n"
        "      --lights FILE    JSON light definitions: add lights or override by name\n"
        "      --light NAME     render only this light (repeatable)\n"
        "      --scene N        glTF scene N instead of the default scene\n"
        "      --brdf M         lambert (default: albedo / pi, as the maps' light channel)\n"
        "                       or gltf (glTF's metallic-roughness BRDF for this camera,\n"
        "                       with metallicRoughness, normal and occlusion textures)\n"
        "      --environment FILE  with --brdf gltf: add the environment's reflection\n"
        "                       where a light sees the surface, as elm-bake\n"
        "                       --environment's maps carry it (same FILE syntax)\n"
        "      --environment-scale S  multiply the environment's pixels by S (default 1)\n"
        "      --layers         also write OUT's diffuse and specular light terms as\n"
        "                       NAME.diffuse.EXT and NAME.specular.EXT beside it\n"
        "  -j, --threads N      threads for the BVH build and the rays\n"
        "  -q, --quiet          errors only;  -v, --verbose: times and ray counts\n"
        "  -h, --help           this help;    -V, --version: version\n");
}

int main(int argc, char **argv)
{
    cli_start("elm-ref");
    const char *out = NULL, *camera_sel = NULL, *masks_dir = NULL, *lights_file = NULL;
    const char *select[MAX_SELECT];
    int nselect = 0, scene_index = -1, threads = 0, bits = 8, have_bits = 0, have_exposure = 0;
    int have_eye = 0, have_target = 0, have_up = 0, have_fov = 0;
    double eye[3] = { 0 }, target[3] = { 0 }, up[3] = { 0, 1, 0 }, fov_deg = 50.0, exposure = 0.0;
    uint32_t size_w = 0, size_h = 0;
    elm_apply_base base = ELM_BASE_NONE;
    float ambient[3] = { 0, 0, 0 };
    elm_ref_brdf brdf = ELM_REF_BRDF_LAMBERT;
    int layers = 0;
    enum { O_CAMERA = 256, O_EYE, O_TARGET, O_UP, O_FOV, O_SIZE, O_BASE, O_EXPOSURE, O_BITS, O_MASKS,
           O_LIGHTS, O_LIGHT, O_SCENE, O_BRDF, O_LAYERS, O_ENVIRONMENT, O_ENVIRONMENT_SCALE };
    const char *env_path = NULL;
    double env_scale = 1.0;
    int have_env_scale = 0;
    elm_environment *env = NULL;
    static const struct option opts[] = {
        { "output", required_argument, NULL, 'o' }, { "camera", required_argument, NULL, O_CAMERA },
        { "eye", required_argument, NULL, O_EYE }, { "target", required_argument, NULL, O_TARGET },
        { "up", required_argument, NULL, O_UP }, { "fov", required_argument, NULL, O_FOV },
        { "size", required_argument, NULL, O_SIZE }, { "base", required_argument, NULL, O_BASE },
        { "exposure", required_argument, NULL, O_EXPOSURE }, { "bits", required_argument, NULL, O_BITS },
        { "masks", required_argument, NULL, O_MASKS }, { "lights", required_argument, NULL, O_LIGHTS },
        { "light", required_argument, NULL, O_LIGHT }, { "scene", required_argument, NULL, O_SCENE },
        { "brdf", required_argument, NULL, O_BRDF }, { "layers", no_argument, NULL, O_LAYERS },
        { "environment", required_argument, NULL, O_ENVIRONMENT },
        { "environment-scale", required_argument, NULL, O_ENVIRONMENT_SCALE },
        { "threads", required_argument, NULL, 'j' }, { "quiet", no_argument, NULL, 'q' },
        { "verbose", no_argument, NULL, 'v' }, { "help", no_argument, NULL, 'h' },
        { "version", no_argument, NULL, 'V' }, { NULL, 0, NULL, 0 }
    };
    int c;
    double v3[3];
    while ((c = getopt_long(argc, argv, "o:j:qvhV", opts, NULL)) != -1) {
        switch (c) {
        case 'o': out = optarg; break;
        case O_CAMERA: camera_sel = optarg; break;
        case O_EYE:
        case O_TARGET:
        case O_UP:
            if (cli_parse_doubles(optarg, v3, 3) != 3) {
                cli_error("--%s: need X,Y,Z, not '%s'", c == O_EYE ? "eye" : c == O_TARGET ? "target" : "up", optarg);
                return EXIT_USAGE;
            }
            memcpy(c == O_EYE ? eye : c == O_TARGET ? target : up, v3, sizeof v3);
            if (c == O_EYE) have_eye = 1; else if (c == O_TARGET) have_target = 1; else have_up = 1;
            break;
        case O_FOV:
            if (!cli_parse_double(optarg, &fov_deg) || !(fov_deg > 0 && fov_deg < 180)) {
                cli_error("--fov: need degrees in (0, 180), not '%s'", optarg);
                return EXIT_USAGE;
            }
            have_fov = 1;
            break;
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
        case O_LAYERS: layers = 1; break;
        case O_ENVIRONMENT: env_path = optarg; break;
        case O_ENVIRONMENT_SCALE:
            if (!cli_parse_env_scale(optarg, &env_scale))
                return EXIT_USAGE;
            have_env_scale = 1;
            break;
        case O_BRDF:
            if (strcmp(optarg, "lambert") == 0)
                brdf = ELM_REF_BRDF_LAMBERT;
            else if (strcmp(optarg, "gltf") == 0)
                brdf = ELM_REF_BRDF_GLTF;
            else {
                cli_error("--brdf: need lambert or gltf, not '%s'", optarg);
                return EXIT_USAGE;
            }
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
        case 'j':
            if (!cli_parse_threads(optarg, 256, &threads))
                return EXIT_USAGE;
            break;
        case 'q': cli_verbosity = 0; break;
        case 'v': cli_verbosity = 2; break;
        case 'h': usage(stdout); return cli_stdout_done();
        case 'V': printf("elm-ref %s (%s)\n", ELM_VERSION_STRING, elm_ref_backend()); return cli_stdout_done();
        default: usage(stderr); return EXIT_USAGE;
        }
    }
    if ((env_path || have_env_scale) && brdf != ELM_REF_BRDF_GLTF) {
        cli_error("--environment%s needs --brdf gltf (the reflection is weighted by the glTF material's Fresnel "
                  "and roughness)", env_path ? "" : "-scale");
        return EXIT_USAGE;
    }
    if (optind != argc - 1) {
        cli_error(optind >= argc ? "no scene file given" : "one scene file only (got %d)", argc - optind);
        usage(stderr);
        return EXIT_USAGE;
    }
    if (!out) {
        cli_error("no output given: use -o FILE.exr or -o FILE.png");
        return EXIT_USAGE;
    }
    elm_frame_format fmt;
    if (!cli_frame_format(out, bits, have_bits, &fmt))
        return EXIT_USAGE;
    double dir[3];
    if (!cli_view_check(&(cli_view_check_desc){ .have_eye = have_eye, .have_target = have_target, .have_up = have_up,
                                                .have_fov = have_fov, .have_camera = camera_sel != NULL, .eye = eye,
                                                .target = target, .up = up },
                        dir))
        return EXIT_USAGE;
    if (have_exposure && fmt == ELM_FRAME_EXR)
        cli_warn("note: --exposure affects PNG output only; the EXR holds radiance as computed");
    const char *scene_path = argv[optind];
    cli_install_signals();
    elm_log log = cli_log();

    /* ---- load ---- */
    double t_load = cli_now();
    elm_gltf_desc gd;
    memset(&gd, 0, sizeof gd);
    gd.path = scene_path;
    gd.scene_index = scene_index;
    gd.set_scene_index = scene_index >= 0;
    gd.log = log;
    /* Lambert samples base colour and emissive only */
    gd.skip_textures = brdf == ELM_REF_BRDF_LAMBERT ? ELM_GLTF_SKIP_PBR : 0u;
    elm_limits limits = { 0 };
    elm_limits_resolve(&limits);
    gd.limits = limits;
    elm_scene *scene = NULL;
    elm_error err = { 0 };
    int rc = EXIT_OK;
    elm_ref *ref = NULL;
    float *image = NULL;
    uint8_t **masks = NULL;
    const elm_light **lights = NULL;
    elm_atomic *img_out = NULL, **mask_out = NULL, *layer_out[2] = { NULL, NULL };
    int img_fd = -1, *mask_fd = NULL, layer_fd[2] = { -1, -1 };
    char layer_paths[2][4096];
    float *layer_px[2] = { NULL, NULL };
    uint8_t *hit = NULL;
    char (*mask_paths)[4096] = NULL;
    uint32_t nl = 0;
    elm_status st = elm_gltf_load(&gd, &scene, &err);
    if (st != ELM_OK) {
        cli_error("%s", err.message[0] ? err.message : elm_status_string(st));
        return cli_exit_for(st);
    }
    if ((rc = cli_scene_finish(scene, scene_path, lights_file, &limits, NULL)) != EXIT_OK)
        goto done;
    if (env_path) {
        st = elm_environment_load(env_path, env_scale, &limits, &env, &err);
        if (st != ELM_OK) {
            cli_error("--environment: %s", err.message[0] ? err.message : elm_status_string(st));
            rc = cli_exit_for(st);
            goto done;
        }
    }
    t_load = cli_now() - t_load;
    cli_info("load: %.3f s (%llu triangles, %u cameras, %u lights)", t_load,
             (unsigned long long)elm_scene_triangle_count(scene), scene->camera_count, scene->light_count);

    /* ---- lights ---- */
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
            cli_error("%s: no light named \"%s\" (lights: %s)", scene_path, select[i], names[0] ? names : "none");
            rc = EXIT_INPUT;
            goto done;
        }
    }
    lights = calloc(scene->light_count + 1, sizeof *lights);
    if (!lights) {
        cli_error("out of memory");
        rc = EXIT_LIMIT;
        goto done;
    }
    for (uint32_t k = 0; k < scene->light_count; k++) {
        int take = nselect == 0;
        for (int i = 0; i < nselect; i++)
            take |= strcmp(scene->lights[k].name, select[i]) == 0;
        if (take)
            lights[nl++] = &scene->lights[k];
    }
    if (!nl)
        cli_warn("warning: %s: no lights (KHR_lights_punctual or --lights): only emissive and base terms",
                 scene_path);

    /* ---- camera, as elm-apply ---- */
    uint32_t W, H;
    double view[16], proj[16];
    const char *cam_name = "eye";
    if (have_eye) {
        W = size_w ? size_w : DEFAULT_WIDTH;
        H = size_h ? size_h : (size_w ? (uint32_t)lrint(size_w * 0.75) : 768);
        if (!H)
            H = 1;
        elm_mat4_look_dir(eye, dir, up, view);
        elm_mat4_perspective(fov_deg * M_PI / 180.0, (double)W / H, cli_explicit_near(scene, eye), 0.0, proj);
    } else {
        int found = cli_camera_find(scene, scene_path, camera_sel);
        if (found < 0) {
            rc = EXIT_INPUT;
            goto done;
        }
        const elm_camera *cam = &scene->cameras[found];
        cam_name = cam->name;
        double aspect = cam->orthographic ? fabs(cam->xmag / cam->ymag) : cam->aspect;
        W = size_w ? size_w : DEFAULT_WIDTH;
        if (size_h)
            H = size_h;
        else if (aspect > 0)
            H = (uint32_t)fmax(1.0, fmin((double)ELM_APPLY_MAX_SIZE, floor(W / aspect + 0.5)));
        else
            H = size_w ? (uint32_t)fmax(1.0, floor(size_w * 0.75 + 0.5)) : 768;
        int adjusted = 0;
        st = elm_camera_matrices(cam, W, H, view, proj, &adjusted);
        if (st != ELM_OK) {
            cli_error("%s: camera \"%s\": invalid (singular transform or projection)", scene_path, cam->name);
            rc = EXIT_INPUT;
            goto done;
        }
        if (adjusted)
            cli_warn("note: camera \"%s\": the image's aspect %ux%u differs from the camera's %.6g: "
                     "kept the vertical %s, the horizontal one follows the image",
                     cam->name, W, H, aspect, cam->orthographic ? "ymag" : "field of view");
    }

    /* ---- outputs first: an unwritable one fails before any ray ---- */
    st = elm_atomic_open(out, &img_out, &img_fd, &err);
    if (st != ELM_OK) {
        cli_error("%s", err.message);
        rc = st == ELM_ERR_LIMIT || st == ELM_ERR_OUT_OF_MEMORY ? EXIT_LIMIT : EXIT_OUTPUT;
        goto done;
    }
    size_t npx = (size_t)W * H;
    for (int q = 0; layers && q < 2; q++) {
        /* NAME.EXT -> NAME.diffuse.EXT, NAME.specular.EXT */
        const char *slash = strrchr(out, '/'), *dot = strrchr(out, '.');
        size_t stem = dot && (!slash || dot > slash) ? (size_t)(dot - out) : strlen(out);
        int n = snprintf(layer_paths[q], sizeof layer_paths[q], "%.*s.%s%s", (int)stem, out,
                         q ? "specular" : "diffuse", out + stem);
        if (n < 0 || (size_t)n >= sizeof layer_paths[q]) {
            cli_error("%s: the path is too long for --layers", out);
            rc = EXIT_USAGE;
            goto done;
        }
        st = elm_atomic_open(layer_paths[q], &layer_out[q], &layer_fd[q], &err);
        if (st != ELM_OK) {
            cli_error("%s", err.message);
            rc = st == ELM_ERR_LIMIT || st == ELM_ERR_OUT_OF_MEMORY ? EXIT_LIMIT : EXIT_OUTPUT;
            goto done;
        }
        layer_px[q] = malloc(npx * 4 * sizeof(float));
        if (!hit)
            hit = malloc(npx);
        if (!layer_px[q] || !hit) {
            cli_error("out of memory for a %ux%u image", W, H);
            rc = EXIT_LIMIT;
            goto done;
        }
    }
    image = malloc(npx * 4 * sizeof(float));
    masks = calloc(nl + 1, sizeof *masks);
    mask_out = calloc(nl + 1, sizeof *mask_out);
    mask_fd = calloc(nl + 1, sizeof *mask_fd);
    mask_paths = calloc(nl + 1, sizeof *mask_paths);
    if (!image || !masks || !mask_out || !mask_fd || !mask_paths) {
        cli_error("out of memory for a %ux%u image", W, H);
        rc = EXIT_LIMIT;
        goto done;
    }
    if (masks_dir) {
        int e = cli_ensure_dir(masks_dir);
        if (e) {
            cli_error("%s: cannot create the mask directory: %s", masks_dir, strerror(e));
            rc = EXIT_OUTPUT;
            goto done;
        }
        size_t dl = strlen(masks_dir);
        for (uint32_t i = 0; i < nl; i++) {
            char b[128], name[160];
            cli_sanitize(lights[i]->name, b, sizeof b);
            for (int n = 1;; n++) {
                if (n == 1) snprintf(name, sizeof name, "%.100s.png", b);
                else snprintf(name, sizeof name, "%.100s-%d.png", b, n);
                int clash = 0;
                for (uint32_t k = 0; k < i && !clash; k++) {
                    const char *o = strrchr(mask_paths[k], '/');
                    clash = strcasecmp(o ? o + 1 : mask_paths[k], name) == 0;
                }
                if (!clash)
                    break;
            }
            snprintf(mask_paths[i], sizeof mask_paths[i], "%s%s%s", masks_dir,
                     dl && masks_dir[dl - 1] == '/' ? "" : "/", name);
            mask_fd[i] = -1;
            masks[i] = malloc(npx);
            if (!masks[i]) {
                cli_error("out of memory for a %ux%u mask", W, H);
                rc = EXIT_LIMIT;
                goto done;
            }
            st = elm_atomic_open(mask_paths[i], &mask_out[i], &mask_fd[i], &err);
            if (st != ELM_OK) {
                cli_error("%s", err.message);
                rc = st == ELM_ERR_LIMIT || st == ELM_ERR_OUT_OF_MEMORY ? EXIT_LIMIT : EXIT_OUTPUT;
                goto done;
            }
        }
    }

    /* ---- render ---- */
    threads = elm_threads_resolve(threads);
    elm_ref_desc rd = { .threads = threads, .log = log };
    double t_build = 0;
    st = elm_ref_create(scene, &rd, &ref, &t_build);
    if (st != ELM_OK) {
        cli_error("%s: cannot build the ray-tracing structure: %s", scene_path, elm_status_string(st));
        rc = st == ELM_ERR_INVALID_SCENE ? EXIT_INPUT : st == ELM_ERR_OUT_OF_MEMORY ? EXIT_LIMIT : EXIT_RENDER;
        goto done;
    }
    cli_info("BVH build: %.3f s", t_build);
    elm_ref_render_desc rr;
    memset(&rr, 0, sizeof rr);
    rr.width = W;
    rr.height = H;
    memcpy(rr.view, view, sizeof view);
    memcpy(rr.proj, proj, sizeof proj);
    rr.lights = lights;
    rr.light_count = nl;
    rr.base = base;
    memcpy(rr.ambient, ambient, sizeof ambient);
    rr.threads = threads;
    rr.brdf = brdf;
    rr.environment = env;
    elm_ref_stats rs;
    /* the layers are rendered as RGB (3 floats per pixel) into the first
     * three quarters of their RGBA buffers, then spread out */
    elm_ref_surface surf = { NULL, NULL, hit, layer_px[0], layer_px[1] };
    st = elm_ref_render(ref, &rr, NULL, &rs, image, masks_dir ? masks : NULL, layers ? &surf : NULL);
    if (st != ELM_OK) {
        cli_error("camera \"%s\": rendering failed: %s", cam_name, elm_status_string(st));
        rc = st == ELM_ERR_INVALID_ARGUMENT ? EXIT_INPUT : EXIT_RENDER;
        goto done;
    }
    cli_info("shading: %s", brdf == ELM_REF_BRDF_GLTF ? "glTF metallic-roughness BRDF" : "Lambert");
    cli_info("camera \"%s\" (%ux%u, %u light%s): render %.3f s; %llu primary and %llu shadow rays; "
             "%llu of %zu pixels show geometry", cam_name, W, H, nl, nl == 1 ? "" : "s", rs.render,
             (unsigned long long)rs.primary_rays, (unsigned long long)rs.shadow_rays,
             (unsigned long long)rs.covered_pixels, npx);

    /* ---- write ---- */
    char software[64];
    snprintf(software, sizeof software, "elm-ref %s (build %s)", ELM_VERSION_STRING, elm_build_id());
    double wtc[16], wtn[16];
    memcpy(wtc, view, sizeof wtc);
    elm_mat4_mul(proj, view, wtn);
    elm_frame_desc fd = { .format = fmt, .width = W, .height = H, .pixels = image, .exposure = exposure,
                          .world_to_camera = wtc, .world_to_ndc = wtn, .camera_name = have_eye ? NULL : cam_name,
                          .software = software, .threads = threads };
    double t_write = cli_now();
    st = elm_frame_write_fd(img_fd, &fd, &err);
    if (st != ELM_OK) {
        cli_error("%s: %s", out, err.message);
        rc = EXIT_OUTPUT;
        goto done;
    }
    for (int q = 0; layers && q < 2; q++) {
        float *px = layer_px[q];
        for (size_t i = npx; i-- > 0;) {    /* RGB -> RGBA in place, back to front */
            float r = px[3 * i], g = px[3 * i + 1], b = px[3 * i + 2];
            px[4 * i] = r; px[4 * i + 1] = g; px[4 * i + 2] = b;
            px[4 * i + 3] = hit[i] ? 1.0f : 0.0f;
        }
        elm_frame_desc ld = fd;
        ld.pixels = px;
        st = elm_frame_write_fd(layer_fd[q], &ld, &err);
        if (st != ELM_OK) {
            cli_error("%s: %s", layer_paths[q], err.message);
            rc = EXIT_OUTPUT;
            goto done;
        }
    }
    for (uint32_t i = 0; i < nl && masks_dir; i++) {
        const char *keys[4] = { "Software", "elm:lightName", "elm:camera", "elm:maskValues" };
        const char *vals[4] = { software, lights[i]->name, cam_name,
                                "255 lit, 0 shadowed or facing away, 128 outside the light's cone or range, "
                                "or no geometry" };
        elm_gray_png_desc mask_desc = { .pixels = masks[i], .width = W, .height = H, .keys = keys, .values = vals,
                                 .text_count = 4 };
        st = elm_gray_png_write_fd(mask_fd[i], &mask_desc, &err);
        if (st != ELM_OK) {
            cli_error("%s: %s", mask_paths[i], err.message);
            rc = EXIT_OUTPUT;
            goto done;
        }
    }
    {
        /* all outputs together: the image and its masks */
        elm_atomic **outs = calloc((size_t)nl + 3, sizeof *outs);
        if (!outs) {
            cli_error("out of memory");
            rc = EXIT_LIMIT;
            goto done;
        }
        size_t k = 0;
        outs[k++] = img_out;
        img_out = NULL;
        for (int q = 0; layers && q < 2; q++) {
            outs[k++] = layer_out[q];
            layer_out[q] = NULL;
        }
        for (uint32_t i = 0; i < nl && masks_dir; i++) {
            outs[k++] = mask_out[i];
            mask_out[i] = NULL;
        }
        st = elm_atomic_commit_all(outs, k, &err);
        free(outs);
        if (st != ELM_OK) {
            cli_error("%s", err.message);
            rc = st == ELM_ERR_OUT_OF_MEMORY ? EXIT_LIMIT : EXIT_OUTPUT;
            goto done;
        }
    }
    cli_info("write: %.3f s; wrote %s", cli_now() - t_write, out);

done:
    elm_atomic_abort(img_out);
    for (int q = 0; q < 2; q++) {
        elm_atomic_abort(layer_out[q]);
        free(layer_px[q]);
    }
    free(hit);
    if (mask_out)
        for (uint32_t i = 0; i < nl; i++)
            elm_atomic_abort(mask_out[i]);
    if (masks)
        for (uint32_t i = 0; i < nl; i++)
            free(masks[i]);
    free(masks);
    free(mask_out);
    free(mask_fd);
    free(mask_paths);
    free(image);
    free(lights);
    elm_ref_destroy(ref);
    elm_scene_destroy(scene);
    elm_environment_destroy(env);
    return cli_exit(rc);
}
