/* progress.h - the progress meter of elm-bake and elm-apply.
 *
 * A run is a sequence of steps (render a light, write its map, ...), each
 * with a weight (e.g. its texels) known before the run starts, so the
 * meter can show the share done and estimate the time left:
 *   stderr a terminal: one line rewritten with \r ("elm-bake:  42% [2/5]
 *     light "Key": render 3/6, about 12 s left"), cleared at the end and
 *     before any message;
 *   otherwise, with -v or --progress: one plain line per step, no
 *     terminal escapes;
 *   -q or --no-progress: nothing. */
#ifndef ELM_CLI_PROGRESS_H
#define ELM_CLI_PROGRESS_H

#include "../core/elm.h"

/* cli_progress values */
enum { CLI_PROGRESS_OFF = 0, CLI_PROGRESS_TTY = 1, CLI_PROGRESS_LINES = 2 };

/* The mode for --progress (1), --no-progress (0) or neither (-1), given
 * cli_verbosity and whether stderr is a terminal. */
int cli_progress_mode(int option);

/* Starts a run of total weight (> 0). */
void cli_meter_begin(double total);
/* The next step, of this weight, labelled (printf format). Ends the one
 * before (its weight counts as done). */
void cli_meter_step(double weight, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* An elm_progress that reports done/total of the current step. */
elm_progress cli_meter_progress(void);
/* Ends the run: clears the line (terminal) or prints the total time (lines). */
void cli_meter_end(void);

#endif
