/* common.h - what the elm commands share: diagnostics, exit codes, signals,
 * number parsing, output names. Only cli/ touches argv, stdio, ttys,
 * signals and exit codes. */
#ifndef ELM_CLI_COMMON_H
#define ELM_CLI_COMMON_H

#include <stdint.h>
#include <stdio.h>

#include "../core/elm.h"
#include "../formats/formats.h"
#include "../formats/job.h"

/* Exit codes (documented in the man pages, EXIT STATUS). */
enum {
    EXIT_OK = 0,
    EXIT_FAILURE_OTHER = 1,   /* internal or unexpected failure */
    EXIT_USAGE = 2,           /* bad command line */
    EXIT_INPUT = 3,           /* unreadable or invalid input file */
    EXIT_OUTPUT = 4,          /* cannot write an output */
    EXIT_RENDER = 5,          /* OpenGL/OSMesa failure */
    EXIT_LIMIT = 6            /* a resource limit was exceeded */
};

extern const char *cli_prog;  /* program name for diagnostics */
/* First call of a main: sets cli_prog and buffers stderr by lines. */
void cli_start(const char *prog);
extern int cli_verbosity;     /* 0 quiet, 1 normal, 2 verbose */

/* "prog: message" to stderr, for errors (always) and warnings (unless -q). */
void cli_error(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
void cli_warn(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
void cli_info(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
/* Errors printed so far (cli_error and level-0 log messages). */
extern unsigned cli_error_count;
/* After a failed call of core: "WHAT: <status>" unless the call printed an
 * error itself (cli_error_count is no longer before). */
void cli_fail(elm_status st, unsigned before, const char *what);
/* main's last word: rc, after a message if rc fails and none was printed. */
int cli_exit(int rc);
/* An elm_log that routes core/formats messages by level and verbosity. */
elm_log cli_log(void);

/* Writes the n bytes of untrusted text s (names and texts from input
 * files, paths, library messages) to f, every byte that could act on a
 * terminal or a log reader made visible; every place that prints such
 * text goes through it. Modes:
 *   CLI_ESC_TEXT  messages: C0/C1 controls and DEL as \xHH (\n, \t),
 *                 bidirectional controls and U+2028/9 as \uXXXX, bytes
 *                 that are not UTF-8 as \xHH;
 *   CLI_ESC_JSON  the inside of a JSON string: '"', '\\' and the same
 *                 code points as \uXXXX (\n, \t), bytes that are not
 *                 UTF-8 as \ufffd (JSON is UTF-8);
 *   CLI_ESC_MAKE  a make/ninja depfile name: ' ', tab, '#', ':' and a '\\'
 *                 before them with a backslash, '$' as "$$"; control
 *                 bytes have no spelling there: written as '?' and 0 is
 *                 returned.
 * Returns 1, or 0 when the text could not be written faithfully. */
typedef enum cli_esc { CLI_ESC_TEXT = 0, CLI_ESC_JSON = 1, CLI_ESC_MAKE = 2 } cli_esc;
int cli_escape(FILE *f, const char *s, size_t n, cli_esc mode);

/* After --help or --version: flushes and closes standard output;
 * EXIT_OK, or EXIT_OUTPUT after a message when it could not be written
 * (a full disk, a closed descriptor). */
int cli_stdout_done(void);

/* Exit code for an input-side status. */
int cli_exit_for(elm_status st);

/* SIGINT/SIGTERM/SIGHUP: unlink registered temp files, then die by the
 * same signal (so the shell sees 128+N). */
void cli_install_signals(void);

/* Strict parsers: the whole string must be consumed. 0 on error. */
int cli_parse_uint(const char *s, unsigned long max, unsigned long *out);
int cli_parse_double(const char *s, double *out);
/* "a,b,c" (1..n numbers); returns the count read, 0 on error. */
int cli_parse_doubles(const char *s, double *out, int n);

/* Monotonic seconds. */
double cli_now(void);

/* 64-bit FNV-1a, continued from h (start with CLI_FNV_INIT). */
#define CLI_FNV_INIT 0xcbf29ce484222325ull
uint64_t cli_fnv(uint64_t h, const void *data, size_t n);

/* A file-name-safe version of name: [A-Za-z0-9._-] kept, others '_', no
 * leading '.', at most 100 bytes, "light" if empty. */
void cli_sanitize(const char *name, char *out, size_t out_size);

/* Progress line on stderr, only when enabled: 1 rewritten with \r (a
 * terminal), 2 plain lines (progress.h). */
extern int cli_progress;
void cli_progress_line(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
void cli_progress_done(void);

/* A list of file paths (for depfiles): deduplicated, in order. */
typedef struct cli_paths {
    char **items;
    size_t count, cap;
    int failed;         /* an add ran out of memory: the list is incomplete */
} cli_paths;
/* Adds a copy of path unless present; 0 (and failed set) when out of memory. */
int cli_paths_add(cli_paths *list, const char *path);
/* Adds path's absolute, resolved name (realpath); nothing when it does not
 * resolve (a file that is not there). */
void cli_paths_add_real(cli_paths *list, const char *path);
void cli_paths_free(cli_paths *list);
/* An elm_gltf_desc.file_fn that adds to the cli_paths in user. */
void cli_paths_collect(void *user, const char *path);

/* Writes a make/ninja depfile "t1 t2: d1 d2 ..." plus an empty rule per
 * prerequisite (like gcc -MP) into a new elm_atomic for path, handed back
 * in *out uncommitted: the caller commits it with the outputs it lists,
 * all together. Names are escaped by cli_escape (CLI_ESC_MAKE). 0 and a
 * message (cli_error) on failure, also when a list is incomplete (out of
 * memory) or a name has no make spelling. */
int cli_depfile_write(const char *path, const cli_paths *targets, const cli_paths *deps, elm_atomic **out);
/* cli_depfile_write, then commits it at once (a run with no other output,
 * e.g. every map up to date). Returns 0 after a message. */
int cli_depfile_commit(const char *path, const cli_paths *targets, const cli_paths *deps);

/* --limit NAME=VALUE: sets one field of *l (VALUE may end in K, M, G or
 * T, powers of 1024). Names: file-bytes, json-depth, vertices, indices,
 * instances, texture-dim, texture-bytes, memory-bytes. 0 and a message
 * on error. */
int cli_parse_limit(const char *arg, elm_limits *l);
/* --pipeline elm|paper: *out_paper = 1 for paper. Prints the error and
 * returns 0 for anything else. */
int cli_parse_pipeline(const char *arg, int *out_paper);
/* The options the commands share, each 1, or 0 after a usage message:
 * --scene N (0..2^30), -j N (1..max), --exposure EV (-100..100 stops),
 * --bits 8|16, --environment-scale S (finite, >= 0). */
int cli_parse_scene(const char *arg, int *out_scene);
int cli_parse_threads(const char *arg, unsigned max, int *out_threads);
int cli_parse_exposure(const char *arg, double *out_ev);
int cli_parse_bits(const char *arg, int *out_bits);
int cli_parse_env_scale(const char *arg, double *out_scale);
/* --compression NAME[:LEVEL] (none, rle, zips, zip, piz; LEVEL 1..9 for
 * zip and zips): elm_write_desc's compression and zip_level. 0 after a
 * message on a bad value. */
int cli_parse_compression(const char *arg, int *out_compression, int *out_zip_level);
/* The OpenGL back end: --gl's argument, else (arg NULL) $ELM_GL, else
 * auto. Prints the error (naming --gl or ELM_GL) and returns 0 for a
 * name that is not osmesa, egl or auto. */
int cli_parse_gl(const char *arg, elm_gl_api *out);

/* The camera image's format from -o's extension (.exr, or .png with
 * bits 8 or 16); 0 after a usage message. */
int cli_frame_format(const char *out, int bits, int have_bits, elm_frame_format *out_fmt);

/* Which of --eye/--target/--up/--fov/--camera were given, and the points. */
typedef struct cli_view_check_desc {
    int have_eye, have_target, have_up, have_fov, have_camera;
    const double *eye, *target, *up;    /* 3 each */
} cli_view_check_desc;
/* Checks the combination and, with --eye, writes the unit view direction;
 * 0 after a usage message. */
int cli_view_check(const cli_view_check_desc *d, double out_dir[3]);

/* The camera options both commands take: --camera NAME|INDEX|all, or an
 * explicit perspective camera --eye X,Y,Z --target X,Y,Z [--up X,Y,Z]
 * [--fov DEG] (vertical, default 50). */
#define CLI_MAX_CAMERAS 256
typedef struct cli_view_opts {
    const char *camera;         /* the last --camera SEL, or NULL */
    const char *cameras[CLI_MAX_CAMERAS];   /* every --camera, in order */
    int ncameras;
    int have_eye, have_target, have_up, have_fov;
    double eye[3], target[3], up[3], fov_deg;
    double dir[3];              /* cli_view_opts_check: unit view direction */
} cli_view_opts;
#define CLI_VIEW_OPTS_INIT { NULL, { NULL }, 0, 0, 0, 0, 0, { 0, 0, 0 }, { 0, 0, 0 }, { 0, 1, 0 }, 50.0, { 0, 0, 0 } }
enum { CLI_OPT_CAMERA = 1000, CLI_OPT_EYE, CLI_OPT_TARGET, CLI_OPT_UP, CLI_OPT_FOV };
/* For a getopt_long table. */
#define CLI_VIEW_LONGOPTS                                                                       \
    { "camera", required_argument, NULL, CLI_OPT_CAMERA }, { "eye", required_argument, NULL, CLI_OPT_EYE }, \
    { "target", required_argument, NULL, CLI_OPT_TARGET }, { "up", required_argument, NULL, CLI_OPT_UP },   \
    { "fov", required_argument, NULL, CLI_OPT_FOV }
/* Handles getopt's c when it is one of CLI_OPT_*: returns 1 (*ok = 0 after
 * a usage message when arg is bad); 0 when c is another option. */
int cli_view_option(int c, const char *arg, cli_view_opts *v, int *ok);
/* cli_view_check on v, filling v->dir; 0 after a usage message. */
int cli_view_opts_check(cli_view_opts *v);
/* 1 when --camera all was given. */
int cli_view_all(const cli_view_opts *v);
/* 1 when the options name several cameras (all, or --camera given more
 * than once with different selections): one output per camera. */
int cli_view_multi(const cli_view_opts *v);

/* One camera the options name, for an image of width x height. */
typedef struct cli_view {
    const char *name;           /* the camera's name; "eye" for --eye */
    int64_t source;             /* cameras[] index, -1 for --eye */
    uint32_t width, height;
    double view[16], proj[16];
    double position[3];         /* world */
    int orthographic;
} cli_view;
/* The views of v (checked): --eye one, --camera all every placed camera
 * (cli_camera_find's message when there are none), else the one
 * cli_camera_find picks.
 * size_w, size_h as --size (0: 1024 wide, the height from the camera's
 * aspect ratio, else 3/4 of the width). out holds scene->camera_count + 1.
 * Returns the count, or -1 after a message (exit EXIT_INPUT). */
int cli_views_resolve(const elm_scene *scene, const char *scene_path, const cli_view_opts *v, uint32_t size_w,
                      uint32_t size_h, cli_view *out);

/* --size: "1024x768" or "1024" (height 0: from the camera's aspect), each
 * 1..ELM_APPLY_MAX_SIZE. 0 on error (no message). */
int cli_parse_size(const char *s, uint32_t *w, uint32_t *h);

/* --base none|unlit|ambient:R,G,B; 0 after a usage message. */
int cli_parse_base(const char *s, elm_apply_base *base, float ambient[3]);

/* Near plane of an --eye camera: just short of the scene's bounds. */
double cli_explicit_near(const elm_scene *s, const double eye[3]);

/* Makes directory path unless it exists; 0 or an errno value (ENOTDIR
 * when path is something else). */
int cli_ensure_dir(const char *path);

/* Reads all of fd (stdin) up to max bytes into a malloc'ed buffer.
 * Returns 0 and sets errno (EFBIG when over max) on failure. */
int cli_read_fd(int fd, uint64_t max, void **out, size_t *out_size);

/* The input digest elm-bake records in elm:inputDigest (16 hex digits +
 * NUL): FNV-1a over the scene's digest, the light (name, type, placement,
 * colour, intensity, range, cone) and the resolved bake parameters
 * (resolution, user near/far, bias, ambient, depth bits). elm-apply
 * recomputes it to check that a map belongs to the scene. */
void cli_map_digest(const elm_scene *scene, const elm_light *light, const elm_bake_params *params,
                    char out[17]);

/* Loads the scene of gd (gd->limits resolved by the caller). gd->path
 * "-" reads a .glb from standard input (refused on a terminal, held to
 * gd->limits.max_file_bytes) and names it "<stdin>" in messages (gd->path
 * is then "<stdin>"). Returns EXIT_OK, or an exit code after a message. */
int cli_scene_load(elm_gltf_desc *gd, elm_scene **out_scene);
/* The rest of loading, the same for every command: the light file, when
 * lights_file is not NULL (elm_lights_file_apply; out_defs may be NULL),
 * then elm_scene_validate (its message prefixed with scene_path). Returns
 * EXIT_OK, or an exit code after a message (*out_defs is then the
 * caller's to free, NULL or not). */
int cli_scene_finish(elm_scene *scene, const char *scene_path, const char *lights_file, const elm_limits *limits,
                     elm_light_def **out_defs);

/* 1 when standard output may take an image (-o -); else 0 after a
 * message: a terminal is refused. */
int cli_stdout_ok(void);

/* --camera SEL (NULL: the default) among the scene's placed cameras:
 * SEL is a camera name first, else an index into the glTF file's
 * cameras[] array (elm_camera.source; a camera placed by several nodes:
 * the first in scene traversal order). The default is the placed camera
 * with the lowest cameras[] index. Returns the index into scene->cameras,
 * or -1 after a message naming the file and listing the cameras. */
int cli_camera_find(const elm_scene *scene, const char *scene_path, const char *sel);
/* startup.c: first thing in main. Points Mesa's shader cache at elm's
 * own directory (unless the user chose), then re-executes the command once with
 * GLIBC_TUNABLES=glibc.malloc.hugetlb=1 when the job is large (the
 * largest --size, else default_texels, at least min_texels) and THP is in
 * madvise mode; returns when it does not. */
void cli_startup(int argc, char **argv, unsigned long long min_texels, unsigned long long default_texels);
/* Seconds since the process started (the first exec included; 10 ms steps). */
double cli_since_start(void);
/* -v's last line, which accounts for the whole run:
 *   time: T s in all = start-up S s (exec to main) + NAME s + ... + other s
 * S = before_main (cli_since_start at main), T = S + the seconds since
 * t_main (cli_now at main), other = what the n named stages leave of them. */
typedef struct cli_stage {
    const char *name;
    double seconds;
} cli_stage;
void cli_time_line(double before_main, double t_main, const cli_stage *stages, int n);

#endif
