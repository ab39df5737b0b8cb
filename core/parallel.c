/* parallel.c - the one way libelm runs a piece of work on several threads
 * (internal.h): the workers pull their units from a shared counter, so the
 * number that start never changes a result. */
#include <pthread.h>

#include "internal.h"

int elm_parallel_run(int threads, void *(*fn)(void *), void *arg)
{
    pthread_t tids[ELM_PARALLEL_MAX - 1];
    if (threads > ELM_PARALLEL_MAX)
        threads = ELM_PARALLEL_MAX;
    int started = 0;
    for (; started < threads - 1; started++)
        if (pthread_create(&tids[started], NULL, fn, arg) != 0)
            break;              /* fewer threads: the same result */
    fn(arg);                    /* the calling thread works too */
    for (int t = 0; t < started; t++)
        pthread_join(tids[t], NULL);
    return started + 1;
}
