/* status.c - status codes and their messages (one list in elm.h), and
 * what threads = 0 means. */
#include <unistd.h>

#include "elm.h"

const char *elm_status_string(elm_status status)
{
    static const char *const msgs[] = {
#define ELM_X_MSG(name, msg) msg,
        ELM_STATUS_LIST(ELM_X_MSG)
#undef ELM_X_MSG
    };
    if ((unsigned)status >= (unsigned)ELM_STATUS_COUNT)
        return "unknown status";
    return msgs[status];
}

int elm_default_threads(void)
{
    long n = sysconf(_SC_NPROCESSORS_ONLN);
    return n < 1 ? 1 : n > ELM_DEFAULT_THREADS_MAX ? ELM_DEFAULT_THREADS_MAX : (int)n;
}

int elm_threads_resolve(int threads)
{
    return threads > 0 ? threads : elm_default_threads();
}

#include <stdarg.h>
#include <stdio.h>

#include "internal.h"

void elm_logf(const elm_log *log, int level, const char *fmt, ...)
{
    if (!log || !log->fn)
        return;
    char buf[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    log->fn(log->user, level, buf);
}

static void capture_fn(void *user, int level, const char *message)
{
    elm_log_capture *c = user;
    if (level == 0 && c->err && c->err_size)
        snprintf(c->err, c->err_size, "%s", message);
    if (c->next.fn)
        c->next.fn(c->next.user, level, message);
}

elm_log elm_log_capture_log(elm_log_capture *c)
{
    elm_log l = { capture_fn, c };
    return l;
}
