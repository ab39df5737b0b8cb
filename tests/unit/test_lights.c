/* test_lights.c - light definition files (elm_lights_file_apply). */
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdint.h>
#include <sys/stat.h>
#include <unistd.h>

#include "../../formats/formats.h"
#include "check.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

static char dir[64];
static char path[128];

static void write_bytes(const char *p, const char *data, size_t n)
{
    FILE *f = fopen(p, "wb");
    if (!f) {
        perror(p);
        exit(1);
    }
    if (n && fwrite(data, 1, n, f) != n)
        exit(1);
    fclose(f);
}

static void add_light(elm_scene *s, const char *name, elm_light_type type, const double pos[3],
                      const double dir3[3], const double up[3])
{
    s->lights = realloc(s->lights, (s->light_count + 1) * sizeof *s->lights);
    elm_light *l = &s->lights[s->light_count++];
    memset(l, 0, sizeof *l);
    l->name = elm_scene_strdup(name);
    l->type = type;
    memcpy(l->position, pos, sizeof l->position);
    memcpy(l->direction, dir3, sizeof l->direction);
    memcpy(l->up, up, sizeof l->up);
    l->color[0] = l->color[1] = l->color[2] = 0.5f;
    l->intensity = 10;
    l->range = type == ELM_LIGHT_DIRECTIONAL ? 0 : 5;
    if (type == ELM_LIGHT_SPOT) {
        l->inner_cone = 0.2f;
        l->outer_cone = 0.5f;
    }
}

/* "Lamp": a point light at (1, 2, 3). With rich != 0 also "Spot1" (spot at
 * (0, 5, 0) pointing down, up -Z) and "Sun0" (directional, pointing -Z). */
static elm_scene *make_scene(int rich)
{
    elm_scene *s = NULL;
    if (elm_scene_create(&s) != ELM_OK)
        exit(1);
    add_light(s, "Lamp", ELM_LIGHT_POINT, (double[]){ 1, 2, 3 }, (double[]){ 0, 0, -1 }, (double[]){ 0, 1, 0 });
    if (rich) {
        add_light(s, "Spot1", ELM_LIGHT_SPOT, (double[]){ 0, 5, 0 }, (double[]){ 0, -1, 0 },
                  (double[]){ 0, 0, -1 });
        add_light(s, "Sun0", ELM_LIGHT_DIRECTIONAL, (double[]){ 0, 0, 0 }, (double[]){ 0, 0, -1 },
                  (double[]){ 0, 1, 0 });
    }
    return s;
}

static double len3(const double v[3])
{
    return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static elm_status apply_text(const char *text, elm_scene *s, elm_light_def **defs, elm_error *err)
{
    write_bytes(path, text, strlen(text));
    return elm_lights_file_apply(path, NULL, s, defs, err);
}

/* ------------------------------------------------------------ valid files */

static void test_example(void)
{
    elm_scene *s = make_scene(0);
    elm_light_def *defs = NULL;
    elm_error err = { 0 };
    elm_status st = elm_lights_file_apply("samples/lights-example.json", NULL, s, &defs, &err);
    CHECK_MSG(st == ELM_OK, "%s", err.message);
    if (st != ELM_OK) {
        elm_scene_destroy(s);
        return;
    }
    CHECK(s->light_count == 3 && defs != NULL);
    CHECK(strcmp(s->lights[0].name, "Lamp") == 0);
    CHECK(strcmp(s->lights[1].name, "Key") == 0);
    CHECK(strcmp(s->lights[2].name, "Sun") == 0);
    CHECK(elm_scene_validate(s, &err) == ELM_OK);

    /* Lamp: only intensity, range (null: infinite) and bake overridden */
    const elm_light *lamp = &s->lights[0];
    CHECK(lamp->type == ELM_LIGHT_POINT);
    CHECK(lamp->intensity == 120.0f && lamp->range == 0.0f);
    CHECK(lamp->color[0] == 0.5f && lamp->color[1] == 0.5f && lamp->color[2] == 0.5f);
    CHECK(lamp->position[0] == 1 && lamp->position[1] == 2 && lamp->position[2] == 3);
    CHECK(lamp->direction[2] == -1 && lamp->up[1] == 1);
    CHECK(defs[0].overrides == 1 && defs[0].light.name == lamp->name);
    CHECK(defs[0].format == ELM_FORMAT_PNG8 && defs[0].bake.depth_bits == 8);
    CHECK(defs[0].bake.resolution == 1024);   /* from defaults */
    CHECK(defs[0].bake.set_bias_constant == 1 && defs[0].bake.bias_constant == 0.0);
    CHECK(defs[0].bake.set_bias_slope == 1 && defs[0].bake.bias_slope == 1.0);
    CHECK(defs[0].bake.set_bias_absolute == 0);
    CHECK(defs[0].bake.near_plane == 0 && defs[0].bake.far_plane == 0);

    /* Key: new spot, aimed with target; default up orthogonalized */
    const elm_light *key = &s->lights[1];
    CHECK(key->type == ELM_LIGHT_SPOT && defs[1].overrides == 0);
    CHECK(key->color[0] == 1.0f && key->color[1] == 0.9f && key->color[2] == 0.8f);
    CHECK(key->intensity == 800.0f && key->range == 20.0f);
    CHECK(key->inner_cone == 0.3f && key->outer_cone == 0.6f);
    CHECK(key->position[0] == 0 && key->position[1] == 4 && key->position[2] == 2);
    CHECK_NEAR(key->direction[0], 0, 1e-12);
    CHECK_NEAR(key->direction[1], -4 / sqrt(20), 1e-12);
    CHECK_NEAR(key->direction[2], -2 / sqrt(20), 1e-12);
    CHECK_NEAR(len3(key->up), 1, 1e-12);
    CHECK_NEAR(dot3(key->up, key->direction), 0, 1e-12);
    CHECK(key->up[1] > 0);
    CHECK_NEAR(key->up[0], 0, 1e-12);
    CHECK_NEAR(key->up[1], 2 / sqrt(20), 1e-12);     /* +Y minus its part along d */
    CHECK_NEAR(key->up[2], -4 / sqrt(20), 1e-12);
    CHECK(defs[1].bake.resolution == 2048);
    CHECK(defs[1].bake.near_plane == 0.1 && defs[1].bake.far_plane == 50);
    CHECK(defs[1].bake.set_bias_constant && defs[1].bake.bias_constant == 0.5);
    CHECK(defs[1].bake.set_bias_slope && defs[1].bake.bias_slope == 1.0);
    CHECK(defs[1].bake.set_bias_absolute && defs[1].bake.bias_absolute == 0.0);
    CHECK(defs[1].format == ELM_FORMAT_EXR_FLOAT && defs[1].bake.depth_bits == 32);

    /* Sun: new directional; direction normalized, given up orthogonalized */
    const elm_light *sun = &s->lights[2];
    double d[3] = { -0.3, -1.0, -0.2 }, dl = len3(d);
    CHECK(sun->type == ELM_LIGHT_DIRECTIONAL && defs[2].overrides == 0);
    CHECK(sun->intensity == 3.5f && sun->range == 0.0f);
    CHECK(sun->color[0] == 1.0f && sun->color[1] == 1.0f && sun->color[2] == 1.0f);   /* default */
    CHECK(sun->position[0] == 0 && sun->position[1] == 0 && sun->position[2] == 0);
    for (int k = 0; k < 3; k++)
        CHECK_NEAR(sun->direction[k], d[k] / dl, 1e-12);
    {
        double y[3] = { 0, 1, 0 }, dn[3] = { d[0] / dl, d[1] / dl, d[2] / dl };
        double k = dot3(y, dn), u[3] = { y[0] - k * dn[0], y[1] - k * dn[1], y[2] - k * dn[2] };
        double ul = len3(u);
        for (int j = 0; j < 3; j++)
            CHECK_NEAR(sun->up[j], u[j] / ul, 1e-12);
    }
    CHECK_NEAR(dot3(sun->up, sun->direction), 0, 1e-12);
    CHECK(defs[2].bake.resolution == 1024);
    CHECK(defs[2].bake.ambient[0] == 0.02f && defs[2].bake.ambient[1] == 0.02f && defs[2].bake.ambient[2] == 0.03f);
    CHECK(defs[2].format == ELM_FORMAT_PNG16 && defs[2].bake.depth_bits == 16);
    CHECK(defs[2].bake.set_bias_constant && defs[2].bake.set_bias_slope && !defs[2].bake.set_bias_absolute);
    free(defs);

    /* out_defs may be NULL; applying again overrides all three */
    st = elm_lights_file_apply("samples/lights-example.json", NULL, s, NULL, &err);
    CHECK_MSG(st == ELM_OK, "%s", err.message);
    CHECK(s->light_count == 3);
    elm_scene_destroy(s);
}

static void test_valid_cases(void)
{
    elm_error err = { 0 };
    elm_light_def *defs = NULL;
    elm_scene *s;

    /* empty object: nothing changes; defs zeroed */
    s = make_scene(1);
    elm_light before = s->lights[1];
    CHECK(apply_text("{}", s, &defs, &err) == ELM_OK);
    CHECK(s->light_count == 3 && defs && memcmp(&s->lights[1], &before, sizeof before) == 0);
    CHECK(defs[1].overrides == 0 && defs[1].format == ELM_FORMAT_DEFAULT && defs[1].bake.resolution == 0);
    free(defs);
    elm_scene_destroy(s);

    /* no lights at all */
    elm_scene_create(&s);
    defs = (elm_light_def *)1;
    CHECK(apply_text(" { \"lights\": [] } ", s, &defs, &err) == ELM_OK);
    CHECK(s->light_count == 0 && defs == NULL);
    elm_scene_destroy(s);

    /* defaults only: every scene light gets them */
    s = make_scene(1);
    CHECK(apply_text("{\"defaults\": {\"bake\": {\"resolution\": 512.0, \"near\": 0.5, \"far\": 9,"
                     " \"bias\": {\"absolute\": 0.01}, \"format\": \"png16\"}}}",
                     s, &defs, &err) == ELM_OK);
    for (int i = 0; i < 3; i++) {
        CHECK(defs[i].bake.resolution == 512 && defs[i].bake.near_plane == 0.5 && defs[i].bake.far_plane == 9);
        CHECK(defs[i].bake.set_bias_absolute && defs[i].bake.bias_absolute == 0.01);
        CHECK(!defs[i].bake.set_bias_constant && !defs[i].bake.set_bias_slope);
        CHECK(defs[i].format == ELM_FORMAT_PNG16 && defs[i].bake.depth_bits == 16 && defs[i].overrides == 0);
    }
    free(defs);
    elm_scene_destroy(s);

    /* override the position only: direction and up are kept bit for bit */
    s = make_scene(1);
    before = s->lights[1];
    CHECK(apply_text("{\"lights\": [{\"name\": \"Spot1\", \"position\": [1, 6, 1],"
                     " \"spot\": {\"outerConeAngle\": 0.7}}]}", s, &defs, &err) == ELM_OK);
    CHECK(s->light_count == 3 && defs[1].overrides && !defs[0].overrides && !defs[2].overrides);
    CHECK(s->lights[1].position[1] == 6 && s->lights[1].name == before.name);
    CHECK(memcmp(s->lights[1].direction, before.direction, sizeof before.direction) == 0);
    CHECK(memcmp(s->lights[1].up, before.up, sizeof before.up) == 0);
    CHECK(s->lights[1].outer_cone == 0.7f && s->lights[1].inner_cone == 0.2f);
    CHECK(s->lights[1].intensity == 10.0f && s->lights[1].range == 5.0f);
    free(defs);
    elm_scene_destroy(s);

    /* a new direction keeps the scene light's up, re-orthogonalized */
    s = make_scene(1);
    CHECK(apply_text("{\"lights\": [{\"name\": \"Spot1\", \"direction\": [0, -1, -1]}]}", s, NULL, &err) == ELM_OK);
    CHECK_NEAR(s->lights[1].direction[1], -sqrt(0.5), 1e-12);
    CHECK_NEAR(s->lights[1].direction[2], -sqrt(0.5), 1e-12);
    CHECK_NEAR(s->lights[1].up[1], sqrt(0.5), 1e-12);     /* (0,0,-1) minus its part along d */
    CHECK_NEAR(s->lights[1].up[2], -sqrt(0.5), 1e-12);
    CHECK(elm_scene_validate(s, &err) == ELM_OK);
    elm_scene_destroy(s);

    /* type change point -> spot: direction resolvable from the scene light,
     * cone from glTF's defaults */
    s = make_scene(1);
    CHECK(apply_text("{\"lights\": [{\"name\": \"Lamp\", \"type\": \"spot\"}]}", s, &defs, &err) ==
          ELM_OK);
    CHECK(s->lights[0].type == ELM_LIGHT_SPOT && s->lights[0].inner_cone == 0.0f &&
          s->lights[0].outer_cone == (float)(M_PI / 4));
    CHECK(s->lights[0].position[0] == 1 && s->lights[0].direction[2] == -1);
    CHECK(elm_scene_validate(s, &err) == ELM_OK);
    free(defs);
    elm_scene_destroy(s);

    /* directional -> point with a position; directional with target + position */
    s = make_scene(1);
    CHECK(apply_text("{\"lights\": [{\"name\": \"Sun0\", \"type\": \"point\", \"position\": [0, 9, 0]},"
                     " {\"name\": \"Sun2\", \"type\": \"directional\", \"position\": [0, 10, 0],"
                     " \"target\": [0, 0, 0]}]}", s, NULL, &err) == ELM_OK);
    CHECK(s->lights[2].type == ELM_LIGHT_POINT && s->lights[2].position[1] == 9);
    CHECK(s->light_count == 4 && s->lights[3].direction[1] == -1);
    CHECK_NEAR(s->lights[3].up[2], 1, 1e-12);     /* direction parallel to Y: up +Z */
    CHECK(elm_scene_validate(s, &err) == ELM_OK);
    elm_scene_destroy(s);

    /* new point light: direction -Z, up +Y; new spot straight down: up +Z;
     * name from \u escapes (surrogate pair); range then null */
    s = make_scene(0);
    CHECK(apply_text("{\"lights\": [{\"name\": \"P\\u00e9\\uD83D\\uDE00\", \"type\": \"point\","
                     " \"position\": [1, 1, 1], \"range\": 3, \"color\": [0, 0.5, 2]},"
                     " {\"name\": \"Down\", \"type\": \"spot\", \"position\": [0, 3, 0],"
                     " \"direction\": [0, -2, 0], \"spot\": {\"innerConeAngle\": 0.4, \"outerConeAngle\": 0.4}},"
                     " {\"name\": \"Lamp\", \"range\": null, \"up\": [1, 1, 0]}]}", s, &defs, &err) == ELM_OK);
    CHECK(s->light_count == 3);
    CHECK(strcmp(s->lights[1].name, "P\xc3\xa9\xf0\x9f\x98\x80") == 0);
    CHECK(s->lights[1].direction[2] == -1 && s->lights[1].up[1] == 1 && s->lights[1].range == 3.0f);
    CHECK(s->lights[1].color[0] == 0 && s->lights[1].color[2] == 2);
    CHECK(s->lights[2].direction[1] == -1 && s->lights[2].up[2] == 1);
    CHECK(s->lights[2].inner_cone == 0.4f && s->lights[2].outer_cone == 0.4f);
    CHECK(s->lights[0].range == 0 && s->lights[0].up[2] == 0);   /* (1,1,0) is already _|_ -Z */
    CHECK_NEAR(s->lights[0].up[0], sqrt(0.5), 1e-15);
    CHECK_NEAR(s->lights[0].up[1], sqrt(0.5), 1e-15);
    CHECK(defs[0].overrides && !defs[1].overrides && !defs[2].overrides);
    CHECK(elm_scene_validate(s, &err) == ELM_OK);
    free(defs);
    elm_scene_destroy(s);

    /* nearly (not quite) parallel up is accepted and orthogonalized */
    s = make_scene(0);
    CHECK(apply_text("{\"lights\": [{\"name\": \"Lamp\", \"direction\": [0, 0, -1], \"up\": [0.001, 0, 1]}]}",
                     s, NULL, &err) == ELM_OK);
    CHECK_NEAR(s->lights[0].up[0], 1, 1e-12);
    elm_scene_destroy(s);

    /* pi/2 is a legal outer cone; limits argument honoured */
    s = make_scene(0);
    elm_limits lim = { 0 };
    lim.max_json_depth = 8;
    {
        const char *t = "{\"lights\": [{\"name\": \"W\", \"type\": \"spot\", \"position\": [0,0,0],"
                        " \"direction\": [1,0,0], \"spot\": {\"outerConeAngle\": 1.5707963267948966}}]}";
        write_bytes(path, t, strlen(t));
    }
    CHECK(elm_lights_file_apply(path, &lim, s, NULL, &err) == ELM_OK);
    CHECK(elm_scene_validate(s, &err) == ELM_OK);
    elm_scene_destroy(s);
}

/* ------------------------------------------------------------ errors */

typedef struct snapshot {
    uint32_t count;
    elm_light *ptr;
    elm_light copy[8];
    char names[8][32];
} snapshot;

static void take(const elm_scene *s, snapshot *sn)
{
    sn->count = s->light_count;
    sn->ptr = s->lights;
    for (uint32_t i = 0; i < s->light_count && i < 8; i++) {
        sn->copy[i] = s->lights[i];
        snprintf(sn->names[i], sizeof sn->names[i], "%s", s->lights[i].name);
    }
}

static int same(const elm_scene *s, const snapshot *sn)
{
    if (s->light_count != sn->count || s->lights != sn->ptr)
        return 0;
    for (uint32_t i = 0; i < s->light_count && i < 8; i++)
        if (memcmp(&s->lights[i], &sn->copy[i], sizeof sn->copy[i]) != 0 || strcmp(s->lights[i].name, sn->names[i]))
            return 0;
    return 1;
}

/* Applies text to the rich scene and expects status st and exactly the
 * message "PATH:L:C: msg", where L:C is the position of the first
 * occurrence of `at` in the text (at == NULL: give line/col directly). */
static void expect(int line, const char *text, size_t len, elm_status st, const char *at, int want_line,
                   int want_col, const char *msg)
{
    elm_scene *s = make_scene(1);
    snapshot sn;
    take(s, &sn);
    write_bytes(path, text, len);
    elm_error err = { 0 };
    elm_light_def *defs = (elm_light_def *)1;
    elm_status got = elm_lights_file_apply(path, NULL, s, &defs, &err);
    if (at) {
        const char *p = strstr(text, at);
        if (!p) {
            CHECK_MSG(0, "line %d: marker %s not in the text", line, at);
            elm_scene_destroy(s);
            return;
        }
        elm_text_position(text, len, (size_t)(p - text), &want_line, &want_col);
    }
    char want[512];
    snprintf(want, sizeof want, "%s:%d:%d: %s", path, want_line, want_col, msg);
    CHECK_MSG(got == st, "line %d: status %s, want %s (%s)", line, elm_status_string(got), elm_status_string(st),
              err.message);
    CHECK_MSG(strcmp(err.message, want) == 0, "line %d:\n   got  %s\n   want %s", line, err.message, want);
    CHECK_MSG(defs == NULL, "line %d: out_defs not NULL on error", line);
    CHECK_MSG(same(s, &sn), "line %d: scene changed on error", line);
    elm_scene_destroy(s);
}
#define EXPECT(text, st, at, msg) expect(__LINE__, text, strlen(text), st, at, 0, 0, msg)
#define EXPECT_AT(text, st, l, c, msg) expect(__LINE__, text, strlen(text), st, NULL, l, c, msg)
/* An entry of lights[] on one line, the marker where the error is. */
#define LIGHT(body) "{\"lights\": [" body "]}"
#define IS ELM_ERR_INVALID_SCENE

static void test_json_errors(void)
{
    /* missing comma: line 3 column 5 */
    EXPECT_AT("{\n  \"defaults\": {}\n    \"lights\": []\n}\n", ELM_ERR_PARSE, 3, 5,
              "expected ',' or '}' after an object member, found '\"'");
    EXPECT_AT("{\"lights\": [], \"lights\": []}", ELM_ERR_PARSE, 1, 16, "duplicate key \"lights\"");
    EXPECT(LIGHT("{\"name\": \"A\", \"type\": \"point\", \"position\": [0,0,0], \"type\": \"spot\"}"), ELM_ERR_PARSE,
           "\"type\": \"spot\"", "duplicate key \"type\"");
    EXPECT_AT("", ELM_ERR_PARSE, 1, 1, "no JSON value (the input is empty)");
    EXPECT_AT("\n\n  ", ELM_ERR_PARSE, 3, 3, "no JSON value (the input is empty)");
    EXPECT(LIGHT("{\"name\": \"A\", \"intensity\": 1e999}"), ELM_ERR_PARSE, "1e999", "number 1e999 is out of range");
    EXPECT(LIGHT("{\"name\": \"A\", \"intensity\": 01}"), ELM_ERR_PARSE, "01",
           "invalid number (leading zeros are not allowed)");
    EXPECT(LIGHT("{\"name\": \"A\", \"intensity\": NaN}"), ELM_ERR_PARSE, "NaN",
           "expected a JSON value, found 'N'");
    EXPECT(LIGHT("{\"name\": \"A\", \"intensity\": 2,}"), ELM_ERR_PARSE, "}]",
           "expected a string key, found '}' (trailing commas are not allowed)");
    EXPECT("{\"lights\": []} // done", ELM_ERR_PARSE, "//", "trailing characters after the JSON value: '/'");
    EXPECT(LIGHT("{\"name\": \"A\xC3\x28\"}"), ELM_ERR_PARSE, "\xC3", "invalid UTF-8 in a string");
    EXPECT(LIGHT("{\"name\": \"A\xED\xA0\x80\"}"), ELM_ERR_PARSE, "\xED", "invalid UTF-8 in a string");
    EXPECT(LIGHT("{\"name\": \"\\uD800x\"}"), ELM_ERR_PARSE, "\\uD800",
           "invalid \\u escape: high surrogate \\uD800 not followed by a low surrogate");
    EXPECT(LIGHT("{\"name\": \"\\uDE00\"}"), ELM_ERR_PARSE, "\\uDE00", "invalid \\u escape: lone low surrogate \\uDE00");
    EXPECT(LIGHT("{\"name\": \"\\u00G0\"}"), ELM_ERR_PARSE, "\\u00G0", "invalid \\u escape (needs 4 hex digits)");
    /* columns count characters, not bytes */
    EXPECT_AT("{\"lights\": [{\"name\": \"\xc3\xa9\xc3\xa9\", \"x\": 1}]}", IS, 1, 28,
              "lights[0]: unknown key \"x\"");
    {
        const char t[] = "{\"lights\": [\n  {\"name\": \"A\0\"}]}";
        expect(__LINE__, t, sizeof t - 1, ELM_ERR_PARSE, NULL, 2, 14, "NUL byte in the text");
    }
    /* 20000 deep: a limit, not a crash */
    {
        size_t n = 20000;
        char *t = malloc(2 * n + 64);
        size_t k = (size_t)sprintf(t, "{\"lights\": ");
        memset(t + k, '[', n);
        memset(t + k + n, ']', n);
        strcpy(t + k + 2 * n, "}");
        expect(__LINE__, t, strlen(t), ELM_ERR_LIMIT, NULL, 1, 11 + 63 + 1, "nesting deeper than 64 levels");
        /* allowed deeper: parsed without recursion, then refused by type */
        elm_scene *s = make_scene(0);
        elm_limits lim = { 0 };
        lim.max_json_depth = 100000;
        elm_error err = { 0 };
        write_bytes(path, t, strlen(t));
        CHECK(elm_lights_file_apply(path, &lim, s, NULL, &err) == IS);
        CHECK_MSG(strstr(err.message, ":1:13: lights[0]: must be an object, not an array") != NULL, "%s", err.message);
        elm_scene_destroy(s);
        free(t);
    }
}

static void test_structure_errors(void)
{
    /* unknown keys, with the key's position */
    {
        char want[192];
        const char *t = "{\n"
                        "  \"lights\": [\n"
                        "    {\n"
                        "      \"name\": \"Key\",\n"
                        "      \"type\": \"point\",\n"
                        "      \"position\": [0, 0, 0],\n"
                        "        \"intensty\": 5\n"
                        "    }\n"
                        "  ]\n"
                        "}\n";
        snprintf(path, sizeof path, "%s/lights.json", dir);
        elm_scene *s = make_scene(0);
        elm_error err = { 0 };
        write_bytes(path, t, strlen(t));
        CHECK(elm_lights_file_apply(path, NULL, s, NULL, &err) == IS);
        snprintf(want, sizeof want, "%s/lights.json:7:9: lights[0]: unknown key \"intensty\"", dir);
        CHECK_MSG(strcmp(err.message, want) == 0, "%s", err.message);
        elm_scene_destroy(s);
        snprintf(path, sizeof path, "%s/t.json", dir);
    }
    EXPECT("{\"light\": []}", IS, "\"light\"", "top level: unknown key \"light\"");
    EXPECT("{\"defaults\": {\"bake\": {}, \"resolution\": 1}}", IS, "\"resolution\"",
           "defaults: unknown key \"resolution\"");
    EXPECT("{\"defaults\": {\"bake\": {\"resolutoin\": 1}}}", IS, "\"resolutoin\"",
           "defaults.bake: unknown key \"resolutoin\"");
    EXPECT("{\"defaults\": {\"bake\": {\"bias\": {\"const\": 1}}}}", IS, "\"const\"",
           "defaults.bake.bias: unknown key \"const\"");
    EXPECT(LIGHT("{\"name\": \"A\"}, {\"name\": \"B\", \"spot\": {\"inner\": 1}}"), IS, "\"inner\"",
           "lights[1].spot: unknown key \"inner\"");
    EXPECT(LIGHT("{\"name\": \"A\", \"bake\": {\"bias\": {\"slope\": 1, \"x\\u001b[31m\": 1}}}"), IS, "\"x",
           "lights[0].bake.bias: unknown key \"x?[31m\"");
    /* wrong types */
    EXPECT("[]", IS, "[", "the top level must be an object, not an array");
    EXPECT("{\"lights\": {}}", IS, "{}", "lights must be an array, not an object");
    EXPECT("{\"defaults\": []}", IS, "[", "defaults must be an object, not an array");
    EXPECT("{\"defaults\": {\"bake\": 1}}", IS, "1", "defaults: bake must be an object, not a number");
    EXPECT(LIGHT("{\"name\": \"A\"}, 7"), IS, "7", "lights[1]: must be an object, not a number");
    EXPECT(LIGHT("{\"type\": \"point\"}"), IS, "{\"type", "lights[0]: name is required");
    EXPECT(LIGHT("{\"name\": 3}"), IS, "3", "lights[0]: name must be a string, not a number");
    EXPECT(LIGHT("{\"name\": \"\"}"), IS, "\"\"", "lights[0]: name must not be empty");
    EXPECT(LIGHT("{\"name\": \"a\\u0000b\"}"), IS, "\"a", "lights[0]: name must not contain \\u0000");
    EXPECT(LIGHT("{\"name\": \"A\", \"intensity\": \"bright\"}"), IS, "\"bright",
           "lights[0] \"A\": intensity must be a number, not a string");
    EXPECT(LIGHT("{\"name\": \"A\", \"type\": 1}"), IS, "1}", "lights[0] \"A\": type must be a string, not a number");
    EXPECT(LIGHT("{\"name\": \"A\", \"color\": \"red\"}"), IS, "\"red",
           "lights[0] \"A\": color must be an array of 3 numbers, not a string");
    EXPECT(LIGHT("{\"name\": \"A\", \"color\": [1, 1]}"), IS, "[1, 1]",
           "lights[0] \"A\": color must be an array of 3 numbers, not an array of another length");
    EXPECT(LIGHT("{\"name\": \"A\", \"position\": [1, null, 1]}"), IS, "[1, null",
           "lights[0] \"A\": position must be an array of 3 numbers, not an array holding a non-number");
    EXPECT(LIGHT("{\"name\": \"A\", \"range\": true}"), IS, "true",
           "lights[0] \"A\": range must be a number or null, not a boolean");
    EXPECT(LIGHT("{\"name\": \"A\", \"spot\": [0.1, 0.2]}"), IS, "[0.1",
           "lights[0] \"A\": spot must be an object, not an array");
    EXPECT(LIGHT("{\"name\": \"A\", \"bake\": {\"resolution\": \"2k\"}}"), IS, "\"2k",
           "lights[0] \"A\": bake.resolution must be a number, not a string");
    EXPECT(LIGHT("{\"name\": \"A\", \"bake\": {\"bias\": 0.5}}"), IS, "0.5",
           "lights[0] \"A\": bake.bias must be an object, not a number");
    EXPECT(LIGHT("{\"name\": \"A\", \"bake\": {\"format\": 8}}"), IS, "8}",
           "lights[0] \"A\": bake.format must be a string, not a number");
    /* names: unique in the file; the first repeat is reported */
    EXPECT(LIGHT("{\"name\": \"Lamp\"}, {\"name\": \"B\"}, {\"name\": \"Lamp\"}, {\"name\": \"B\"}"), IS,
           "\"Lamp\"}, {\"name\": \"B\"}]", "lights[2] \"Lamp\": name already used by lights[0]");
    /* control characters in names are not echoed */
    EXPECT(LIGHT("{\"name\": \"A\\u001b[2J\", \"intensity\": -1}"), IS, "-1",
           "lights[0] \"A?[2J\": intensity must be a finite number >= 0, not -1");
}

static void test_validation_errors(void)
{
    EXPECT(LIGHT("{\"name\": \"A\", \"type\": \"area\"}"), IS, "\"area",
           "lights[0] \"A\": type \"area\" is not one of \"point\", \"spot\", \"directional\"");
    EXPECT(LIGHT("{\"name\": \"A\", \"type\": \"Point\"}"), IS, "\"Point",
           "lights[0] \"A\": type \"Point\" is not one of \"point\", \"spot\", \"directional\"");
    EXPECT(LIGHT("{\"name\": \"Lamp\", \"color\": [1, -0.5, 1]}"), IS, "[1, -",
           "lights[0] \"Lamp\": color must be 3 finite numbers >= 0");
    EXPECT(LIGHT("{\"name\": \"Lamp\", \"color\": [1, 1e39, 1]}"), IS, "[1, 1e39",
           "lights[0] \"Lamp\": color must be 3 finite numbers >= 0");
    EXPECT(LIGHT("{\"name\": \"Lamp\", \"intensity\": -1}"), IS, "-1",
           "lights[0] \"Lamp\": intensity must be a finite number >= 0, not -1");
    EXPECT(LIGHT("{\"name\": \"Lamp\", \"intensity\": 1e300}"), IS, "1e300",
           "lights[0] \"Lamp\": intensity must be a finite number >= 0, not 1e300");
    EXPECT(LIGHT("{\"name\": \"Lamp\", \"range\": 0}"), IS, "0}",
           "lights[0] \"Lamp\": range must be > 0 (or null for infinite), not 0");
    EXPECT(LIGHT("{\"name\": \"Lamp\", \"range\": -2.5}"), IS, "-2.5",
           "lights[0] \"Lamp\": range must be > 0 (or null for infinite), not -2.5");
    EXPECT(LIGHT("{\"name\": \"Lamp\", \"range\": 1e-50}"), IS, "1e-50",
           "lights[0] \"Lamp\": range must be > 0 (or null for infinite), not 1e-50");
    EXPECT(LIGHT("{\"name\": \"Sun0\", \"range\": 4}"), IS, "4}",
           "lights[0] \"Sun0\": range is not allowed for a directional light");
    EXPECT(LIGHT("{\"name\": \"Spot1\", \"spot\": {\"outerConeAngle\": 0}}"), IS, "0}",
           "lights[0] \"Spot1\": spot.outerConeAngle must be in (0, pi/2], not 0");
    EXPECT(LIGHT("{\"name\": \"Spot1\", \"spot\": {\"outerConeAngle\": 1.6}}"), IS, "1.6",
           "lights[0] \"Spot1\": spot.outerConeAngle must be in (0, pi/2], not 1.6");
    EXPECT(LIGHT("{\"name\": \"Spot1\", \"spot\": {\"innerConeAngle\": -0.1}}"), IS, "-0.1",
           "lights[0] \"Spot1\": spot.innerConeAngle must be in [0, outerConeAngle], not -0.1");
    EXPECT(LIGHT("{\"name\": \"Spot1\", \"spot\": {\"innerConeAngle\": 0.5, \"outerConeAngle\": 0.25}}"), IS,
           "0.5", "lights[0] \"Spot1\": spot.innerConeAngle (0.5) must not exceed spot.outerConeAngle (0.25)");
    /* the scene's inner cone (0.2) against a new outer cone */
    EXPECT(LIGHT("{\"name\": \"Spot1\", \"spot\": {\"outerConeAngle\": 0.125}}"), IS, "0.125",
           "lights[0] \"Spot1\": spot.innerConeAngle (0.2) must not exceed spot.outerConeAngle (0.125)");
    EXPECT(LIGHT("{\"name\": \"Lamp\", \"spot\": {}}"), IS, "{}",
           "lights[0] \"Lamp\": spot is only allowed for spot lights (this is a point light)");
    EXPECT(LIGHT("{\"name\": \"Lamp\", \"direction\": [0, 0, 0]}"), IS, "[0, 0, 0]",
           "lights[0] \"Lamp\": direction must not be zero-length");
    EXPECT(LIGHT("{\"name\": \"Lamp\", \"direction\": [0, 0, -1], \"target\": [0, 0, 0]}"), IS, "\"target",
           "lights[0] \"Lamp\": give direction or target, not both");
    EXPECT(LIGHT("{\"name\": \"Lamp\", \"target\": [1, 2, 3]}"), IS, "[1, 2, 3]",
           "lights[0] \"Lamp\": target equals position");
    EXPECT(LIGHT("{\"name\": \"N\", \"type\": \"spot\", \"position\": [4, 4, 4], \"target\": [4, 4, 4]}"), IS,
           "[4, 4, 4]}", "lights[0] \"N\": target equals position");
    EXPECT(LIGHT("{\"name\": \"Sun0\", \"target\": [1, 2, 3]}"), IS, "[1, 2, 3]",
           "lights[0] \"Sun0\": target needs a position (none given, and the light has none)");
    EXPECT(LIGHT("{\"name\": \"Lamp\", \"up\": [0, 0, 0]}"), IS, "[0, 0, 0]",
           "lights[0] \"Lamp\": up must not be zero-length");
    EXPECT(LIGHT("{\"name\": \"Lamp\", \"direction\": [0, -1, 0], \"up\": [0, 2, 0]}"), IS, "[0, 2, 0]",
           "lights[0] \"Lamp\": up is parallel to direction");
    EXPECT(LIGHT("{\"name\": \"Lamp\", \"up\": [0, 0, 1e-9]}"), IS, "[0, 0, 1e-9]",
           "lights[0] \"Lamp\": up is parallel to direction");
    /* required members of new lights, and of a type change */
    EXPECT(LIGHT("{\"name\": \"Lamp\"}, {\"name\": \"New\", \"position\": [0, 1, 0]}"), IS, "{\"name\": \"New",
           "lights[1] \"New\": type is required for a new light (no scene light has this name)");
    EXPECT(LIGHT("{\"name\": \"New\", \"type\": \"point\"}"), IS, "{\"name",
           "lights[0] \"New\": position is required for a new point light");
    EXPECT(LIGHT("{\"name\": \"New\", \"type\": \"spot\", \"direction\": [0, -1, 0]}"), IS, "{\"name",
           "lights[0] \"New\": position is required for a new spot light");
    EXPECT(LIGHT("{\"name\": \"New\", \"type\": \"spot\", \"position\": [0, 1, 0]}"), IS, "{\"name",
           "lights[0] \"New\": direction or target is required for a new spot light");
    EXPECT(LIGHT("{\"name\": \"New\", \"type\": \"directional\"}"), IS, "{\"name",
           "lights[0] \"New\": direction or target is required for a new directional light");
    EXPECT(LIGHT("{\"name\": \"Sun0\", \"type\": \"spot\"}"), IS, "\"spot",
           "lights[0] \"Sun0\": position is required: the scene light was directional and has none");
    /* bake */
    EXPECT(LIGHT("{\"name\": \"Lamp\", \"bake\": {\"resolution\": 0}}"), IS, "0}",
           "lights[0] \"Lamp\": bake.resolution must be an integer in [1, 16384], not 0");
    EXPECT(LIGHT("{\"name\": \"Lamp\", \"bake\": {\"resolution\": 20000}}"), IS, "20000",
           "lights[0] \"Lamp\": bake.resolution must be an integer in [1, 16384], not 20000");
    EXPECT(LIGHT("{\"name\": \"Lamp\", \"bake\": {\"resolution\": 512.5}}"), IS, "512.5",
           "lights[0] \"Lamp\": bake.resolution must be an integer in [1, 16384], not 512.5");
    EXPECT(LIGHT("{\"name\": \"Lamp\", \"bake\": {\"resolution\": 1e-3}}"), IS, "1e-3",
           "lights[0] \"Lamp\": bake.resolution must be an integer in [1, 16384], not 1e-3");
    EXPECT(LIGHT("{\"name\": \"Lamp\", \"bake\": {\"near\": 0}}"), IS, "0}",
           "lights[0] \"Lamp\": bake.near must be > 0, not 0");
    EXPECT(LIGHT("{\"name\": \"Lamp\", \"bake\": {\"far\": -1}}"), IS, "-1",
           "lights[0] \"Lamp\": bake.far must be > 0, not -1");
    EXPECT(LIGHT("{\"name\": \"Lamp\", \"bake\": {\"near\": 5, \"far\": 5.0}}"), IS, "5.0",
           "lights[0] \"Lamp\": bake.far (5.0) must be greater than bake.near (5)");
    EXPECT("{\"defaults\": {\"bake\": {\"near\": 2, \"far\": 1}}}", IS, "1}",
           "defaults: bake.far (1) must be greater than bake.near (2)");
    EXPECT("{\"defaults\": {\"bake\": {\"near\": 2}}, " "\"lights\": [{\"name\": \"Lamp\", \"bake\": {\"far\": 1.5}}]}",
           IS, "1.5", "lights[0] \"Lamp\": bake.far (1.5) must be greater than bake.near (2; one of them from "
           "defaults.bake)");
    EXPECT(LIGHT("{\"name\": \"Lamp\", \"bake\": {\"bias\": {\"constant\": -0.5}}}"), IS, "-0.5",
           "lights[0] \"Lamp\": bake.bias.constant must be >= 0, not -0.5");
    EXPECT(LIGHT("{\"name\": \"Lamp\", \"bake\": {\"bias\": {\"slope\": -1}}}"), IS, "-1",
           "lights[0] \"Lamp\": bake.bias.slope must be >= 0, not -1");
    EXPECT("{\"defaults\": {\"bake\": {\"bias\": {\"absolute\": -1e-3}}}}", IS, "-1e-3",
           "defaults: bake.bias.absolute must be >= 0, not -1e-3");
    EXPECT(LIGHT("{\"name\": \"Lamp\", \"bake\": {\"ambient\": [0, -1, 0]}}"), IS, "[0, -1",
           "lights[0] \"Lamp\": bake.ambient must be 3 finite numbers >= 0");
    EXPECT(LIGHT("{\"name\": \"Lamp\", \"bake\": {\"ambient\": [0, 0]}}"), IS, "[0, 0]",
           "lights[0] \"Lamp\": bake.ambient must be an array of 3 numbers, not an array of another length");
    EXPECT(LIGHT("{\"name\": \"Lamp\", \"bake\": {\"format\": \"tiff\"}}"), IS, "\"tiff",
           "lights[0] \"Lamp\": bake.format \"tiff\" is not one of \"exr\", \"exr-float\", \"png8\", \"png16\"");
    /* a late error leaves the earlier, valid entries unapplied too */
    EXPECT(LIGHT("{\"name\": \"Lamp\", \"intensity\": 1}, {\"name\": \"New\", \"type\": \"point\", \"position\": [0,0,0]},"
                 " {\"name\": \"Spot1\", \"bake\": {\"format\": \"jpg\"}}"), IS, "\"jpg",
           "lights[2] \"Spot1\": bake.format \"jpg\" is not one of \"exr\", \"exr-float\", \"png8\", \"png16\"");
}

static void on_alarm(int sig)
{
    (void)sig;
    static const char m[] = "test_lights: timed out (FIFO open hung?)\n";
    if (write(2, m, sizeof m - 1) < 0) {
    }
    _exit(3);
}

static void test_files(void)
{
    char want[512];
    elm_error err = { 0 };
    elm_scene *s = make_scene(1);
    snapshot sn;
    take(s, &sn);
    elm_light_def *defs = (elm_light_def *)1;

    /* nonexistent */
    char p[200];
    snprintf(p, sizeof p, "%s/nope.json", dir);
    CHECK(elm_lights_file_apply(p, NULL, s, &defs, &err) == ELM_ERR_IO);
    snprintf(want, sizeof want, "%s: cannot open: %s", p, strerror(ENOENT));
    CHECK_MSG(strcmp(err.message, want) == 0, "%s", err.message);
    CHECK(defs == NULL && same(s, &sn));

    /* a directory */
    CHECK(elm_lights_file_apply(dir, NULL, s, NULL, &err) == ELM_ERR_IO);
    snprintf(want, sizeof want, "%s: is a directory", dir);
    CHECK_MSG(strcmp(err.message, want) == 0, "%s", err.message);

    /* a FIFO without a writer: must not block */
    snprintf(p, sizeof p, "%s/fifo", dir);
    if (mkfifo(p, 0600) == 0) {
        signal(SIGALRM, on_alarm);
        alarm(10);
        CHECK(elm_lights_file_apply(p, NULL, s, NULL, &err) == ELM_ERR_IO);
        alarm(0);
        snprintf(want, sizeof want, "%s: not a regular file", p);
        CHECK_MSG(strcmp(err.message, want) == 0, "%s", err.message);
        unlink(p);
    } else {
        CHECK_MSG(0, "mkfifo: %s", strerror(errno));
    }

    /* /dev/null: a character device */
    CHECK(elm_lights_file_apply("/dev/null", NULL, s, NULL, &err) == ELM_ERR_IO);
    CHECK(strcmp(err.message, "/dev/null: not a regular file") == 0);

    /* size cap */
    elm_limits lim = { 0 };
    lim.max_file_bytes = 10;
    write_bytes(path, "{\"lights\": []}", 14);
    CHECK(elm_lights_file_apply(path, &lim, s, NULL, &err) == ELM_ERR_LIMIT);
    snprintf(want, sizeof want, "%s: 14 bytes, more than the limit of 10", path);
    CHECK_MSG(strcmp(err.message, want) == 0, "%s", err.message);
    lim.max_file_bytes = 14;
    CHECK(elm_lights_file_apply(path, &lim, s, NULL, &err) == ELM_OK);
    take(s, &sn);     /* a successful apply may move the array */
    take(s, &sn);     /* a successful apply may move the array */

    /* arguments; err may be NULL */
    CHECK(elm_lights_file_apply(NULL, NULL, s, NULL, &err) == ELM_ERR_INVALID_ARGUMENT);
    CHECK(elm_lights_file_apply(path, NULL, NULL, NULL, &err) == ELM_ERR_INVALID_ARGUMENT);
    write_bytes(path, "{\"lights\": 1}", 13);
    CHECK(elm_lights_file_apply(path, NULL, s, NULL, NULL) == ELM_ERR_INVALID_SCENE);
    CHECK(elm_lights_file_apply(path, NULL, s, NULL, &err) == ELM_ERR_INVALID_SCENE && err.status == ELM_ERR_INVALID_SCENE &&
          strlen(err.message) > 3);
    CHECK(same(s, &sn));
    elm_scene_destroy(s);
}

/* Many lights: no quadratic name matching, names all found. */
static void test_many(void)
{
    size_t n = 20000, cap = n * 96 + 64, k = 0;
    char *t = malloc(cap);
    k += (size_t)snprintf(t + k, cap - k, "{\"lights\": [");
    for (size_t i = 0; i < n; i++)
        k += (size_t)snprintf(t + k, cap - k, "%s{\"name\": \"L%zu\", \"type\": \"point\", \"position\": [%zu, 0, 0]}",
                              i ? ", " : "", i, i);
    k += (size_t)snprintf(t + k, cap - k, ", {\"name\": \"Lamp\", \"intensity\": 2}]}");
    elm_scene *s = make_scene(1);
    elm_light_def *defs = NULL;
    elm_error err = { 0 };
    write_bytes(path, t, k);
    CHECK_MSG(elm_lights_file_apply(path, NULL, s, &defs, &err) == ELM_OK, "%s", err.message);
    CHECK(s->light_count == 3 + n);
    CHECK(s->lights[0].intensity == 2 && defs[0].overrides);
    CHECK(strcmp(s->lights[3 + 12345].name, "L12345") == 0 && s->lights[3 + 12345].position[0] == 12345);
    /* names of the result match themselves on a second pass */
    CHECK(elm_lights_file_apply(path, NULL, s, NULL, &err) == ELM_OK && s->light_count == 3 + n);
    free(defs);
    elm_scene_destroy(s);
    free(t);

    /* more than 65536 entries: a limit */
    n = 65537;
    cap = n * 24 + 64;
    t = malloc(cap);
    k = (size_t)snprintf(t, cap, "{\"lights\": [");
    for (size_t i = 0; i < n; i++)
        k += (size_t)snprintf(t + k, cap - k, "%s{\"name\":\"%zu\"}", i ? "," : "", i);
    k += (size_t)snprintf(t + k, cap - k, "]}");
    expect(__LINE__, t, k, ELM_ERR_LIMIT, NULL, 1, 12, "lights: more than 65536 entries");
    free(t);
}

int main(void)
{
    (void)check_scenes_dir;
    snprintf(dir, sizeof dir, "/tmp/elm-test-lights-XXXXXX");
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return 1;
    }
    snprintf(path, sizeof path, "%s/t.json", dir);
    test_example();
    test_valid_cases();
    test_json_errors();
    test_structure_errors();
    test_validation_errors();
    test_files();
    test_many();
    unlink(path);
    snprintf(path, sizeof path, "%s/lights.json", dir);
    unlink(path);
    rmdir(dir);
    return check_summary("test_lights");
}
