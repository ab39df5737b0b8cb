/* plan.c - elm-bake --plan: the jobs of a bake as a ninja file (plan.h). */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "common.h"
#include "plan.h"
#include "report.h"

/* A word for /bin/sh, single-quoted when it needs to be, then escaped
 * for a ninja variable ($ as $$). */
static void sh_word(cli_json *b, const char *s)
{
    int plain = *s != '\0';
    for (const char *p = s; *p && plain; p++)
        plain = (*p >= 'a' && *p <= 'z') || (*p >= 'A' && *p <= 'Z') || (*p >= '0' && *p <= '9') ||
                strchr("-_./=,:+@%", *p);
    if (plain) {
        cli_buf_puts(b, s);
        return;
    }
    cli_buf_puts(b, "'");
    for (const char *p = s; *p; p++) {
        if (*p == '\'')
            cli_buf_puts(b, "'\\''");
        else if (*p == '$')
            cli_buf_puts(b, "$$");
        else
            cli_buf_put(b, p, 1);
    }
    cli_buf_puts(b, "'");
}

/* A path in a build line: $, space and colon escaped with $. */
static void ninja_path(cli_json *b, const char *s)
{
    for (const char *p = s; *p; p++) {
        if (*p == '$' || *p == ' ' || *p == ':')
            cli_buf_put(b, "$", 1);
        cli_buf_put(b, p, 1);
    }
}

static int has_newline(const char *s)
{
    return strchr(s, '\n') || strchr(s, '\r');
}

int cli_plan_write(const cli_plan_desc *d)
{
    const char *path = d->path, *exe = d->exe, *scene = d->scene;
    const char *const *args = d->args, *const *implicit = d->implicit;
    const int nargs = d->nargs, nimplicit = d->nimplicit, njobs = d->njobs;
    const cli_plan_job *jobs = d->jobs;
    for (int i = 0; i < njobs; i++)
        if (has_newline(jobs[i].light) || has_newline(jobs[i].output)) {
            cli_error("--plan: light \"%s\": a name or path with a line break cannot go into a ninja file",
                      jobs[i].light);
            return 0;
        }
    for (int i = 0; i < nargs; i++)
        if (has_newline(args[i])) {
            cli_error("--plan: an option with a line break cannot go into a ninja file");
            return 0;
        }
    if (has_newline(scene) || has_newline(exe)) {
        cli_error("--plan: a path with a line break cannot go into a ninja file");
        return 0;
    }
    cli_json b;
    memset(&b, 0, sizeof b);
    cli_buf_puts(&b, "# The jobs of one elm-bake run, one per light: ninja -f FILE (from this\n"
                     "# directory) bakes what is out of date. Written by elm-bake --plan.\n"
                     "ninja_required_version = 1.3\n\nelm_bake = ");
    sh_word(&b, exe);
    cli_buf_puts(&b, "\nelm_flags =");
    for (int i = 0; i < nargs; i++) {
        cli_buf_puts(&b, " ");
        sh_word(&b, args[i]);
    }
    cli_buf_puts(&b, "\n\nrule elm_bake\n"
                     "  command = $elm_bake $elm_flags --light $light --format $format -M $out.d -o $out $in\n"
                     "  description = elm-bake $out\n"
                     "  depfile = $out.d\n"
                     "  deps = gcc\n");
    for (int i = 0; i < njobs; i++) {
        cli_buf_puts(&b, "\nbuild ");
        ninja_path(&b, jobs[i].output);
        cli_buf_puts(&b, ": elm_bake ");
        ninja_path(&b, scene);
        if (nimplicit)
            cli_buf_puts(&b, " |");
        for (int k = 0; k < nimplicit; k++) {
            cli_buf_puts(&b, " ");
            ninja_path(&b, implicit[k]);
        }
        cli_buf_puts(&b, "\n  light = ");
        sh_word(&b, jobs[i].light);
        cli_buf_puts(&b, "\n  format = ");
        sh_word(&b, jobs[i].format);
        cli_buf_puts(&b, "\n");
    }
    cli_buf_puts(&b, "\ndefault");
    for (int i = 0; i < njobs; i++) {
        cli_buf_puts(&b, " ");
        ninja_path(&b, jobs[i].output);
    }
    /* cli_report_commit adds the final newline */
    cli_report r;
    int ok = cli_report_open(&r, path) && cli_report_commit(&r, &b);
    cli_json_free(&b);
    return ok;
}
