/* plan.h - elm-bake --plan FILE: the bake as a ninja file.
 *
 * One build edge per job (today: per light), each running elm-bake for
 * that light alone into its output, with a depfile (deps = gcc) so that
 * ninja learns every file the job read (scene, buffers, textures, lights
 * file) and reruns only what changed. The file is written atomically. */
#ifndef ELM_CLI_PLAN_H
#define ELM_CLI_PLAN_H

typedef struct cli_plan_job {
    const char *light;      /* --light NAME */
    const char *output;     /* -o FILE */
    const char *format;     /* --format NAME */
} cli_plan_job;

typedef struct cli_plan_desc {
    const char *path;               /* the ninja file to write */
    const char *exe;                /* the elm-bake to run */
    const char *const *args;        /* the options every job repeats (separate words) */
    int nargs;
    const char *scene;              /* the explicit input */
    const char *const *implicit;    /* more inputs known now (the lights file) */
    int nimplicit;
    const cli_plan_job *jobs;
    int njobs;
} cli_plan_desc;

/* Writes d->path; 0 after a message. */
int cli_plan_write(const cli_plan_desc *d);

#endif
