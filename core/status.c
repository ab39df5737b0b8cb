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

elm_status elm_verrorf(elm_error *e, elm_status status, const char *fmt, va_list ap)
{
    if (!e)
        return status;
    vsnprintf(e->message, sizeof e->message, fmt, ap);
    e->status = status;
    return status;
}

elm_status elm_errorf(elm_error *e, elm_status status, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    elm_verrorf(e, status, fmt, ap);
    va_end(ap);
    return status;
}

void elm_error_clear(elm_error *e)
{
    if (e) {
        e->status = ELM_OK;
        e->message[0] = '\0';
    }
}

const char *elm_error_message(const elm_error *e)
{
    return e ? e->message : "";
}

static void error_log_fn(void *user, int level, const char *message)
{
    elm_error_log *c = user;
    if (level == 0 && c->err)
        snprintf(c->err->message, sizeof c->err->message, "%s", message);
    if (c->next.fn)
        c->next.fn(c->next.user, level, message);
}

elm_log elm_error_log_log(elm_error_log *c)
{
    elm_log l = { error_log_fn, c };
    return l;
}
