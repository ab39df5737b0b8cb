/* progress.c - the progress meter (see progress.h). */
#include <stdarg.h>
#include <stdio.h>
#include <unistd.h>

#include "common.h"
#include "progress.h"

static struct {
    double total, done;         /* weights: of the run, of finished steps */
    double weight, fraction;    /* the current step */
    double t0, last;            /* start of the run, last line drawn */
    char label[200];
    int active;
} m;

int cli_progress_mode(int option)
{
    if (option == 0 || cli_verbosity < 1)
        return CLI_PROGRESS_OFF;
    if (isatty(2))
        return CLI_PROGRESS_TTY;
    return option == 1 || cli_verbosity >= 2 ? CLI_PROGRESS_LINES : CLI_PROGRESS_OFF;
}

void cli_meter_begin(double total)
{
    m.total = total > 0 ? total : 1.0;
    m.done = m.weight = m.fraction = 0.0;
    m.t0 = cli_now();
    m.last = -1.0;
    m.label[0] = '\0';
    m.active = 1;
}

/* "about 12 s left" once a share is done that makes an estimate mean
 * something; else "". */
static void eta(double share, char *out, size_t size)
{
    double el = cli_now() - m.t0;
    out[0] = '\0';
    if (share < 0.02 || share >= 1.0 || el < 0.5)
        return;
    double left = el * (1.0 - share) / share;
    if (left < 60)
        snprintf(out, size, ", about %.0f s left", left < 1 ? 1.0 : left);
    else if (left < 3600)
        snprintf(out, size, ", about %d min %02d s left", (int)(left / 60), (int)left % 60);
    else
        snprintf(out, size, ", about %d h %02d min left", (int)(left / 3600), (int)(left / 60) % 60);
}

static void draw(int force, unsigned long long done, unsigned long long total)
{
    if (!m.active || cli_progress == CLI_PROGRESS_OFF)
        return;
    double now = cli_now();
    if (!force && now - m.last < 0.1)
        return;
    m.last = now;
    double share = (m.done + m.weight * m.fraction) / m.total;
    if (share > 1.0)
        share = 1.0;
    char left[64], units[48] = "";
    eta(share, left, sizeof left);
    if (total > 1)
        snprintf(units, sizeof units, " %llu/%llu", done, total);
    cli_progress_line("%3d%% %s%s%s", (int)(share * 100.0), m.label, units, left);
}

void cli_meter_step(double weight, const char *fmt, ...)
{
    if (!m.active)
        return;
    m.done += m.weight;
    m.weight = weight > 0 ? weight : 0.0;
    m.fraction = 0.0;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(m.label, sizeof m.label, fmt, ap);
    va_end(ap);
    draw(1, 0, 0);
}

static void on_progress(void *user, uint64_t done, uint64_t total)
{
    (void)user;
    if (!m.active || !total)
        return;
    m.fraction = done >= total ? 1.0 : (double)done / (double)total;
    /* Lines: one per step, drawn when it started; the terminal's line
     * follows the units. */
    if (cli_progress == CLI_PROGRESS_TTY)
        draw(done >= total, (unsigned long long)done, (unsigned long long)total);
}

elm_progress cli_meter_progress(void)
{
    elm_progress p = { cli_progress != CLI_PROGRESS_OFF ? on_progress : NULL, NULL };
    return p;
}

void cli_meter_end(void)
{
    if (!m.active)
        return;
    m.active = 0;
    if (cli_progress == CLI_PROGRESS_LINES)
        cli_progress_line("100%% done in %.1f s", cli_now() - m.t0);
    cli_progress_done();
}
