/* status.c - status codes and their messages (one list in elm.h). */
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
