/* mem.c - large buffers (maps, readback targets, encoder staging) that do
 * not fault page by page.
 *
 * A fresh malloc'ed buffer of N bytes costs N/4096 page faults when it is
 * first written, about 10 us each on the VMs elm runs on: 65k faults
 * (0.6 s) for one 4096^2 RGBA32F map. Transparent huge pages are usually
 * in "madvise" mode, so a buffer of 4 MiB or more is mapped here on its
 * own, aligned to 2 MiB and marked MADV_HUGEPAGE: 512 times fewer faults.
 * The last freed mapping is kept and handed out again for a request it can
 * hold (at least half its size), so the maps of a run of lights, tiles or
 * images reuse memory that has already been faulted in.
 *
 * elm_big_free accepts any pointer from malloc as well: a block not in the
 * table of mappings goes to free(). ELM_BIG_ALLOC=malloc turns the
 * mappings off (for measurements). */
#include <pthread.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>

#include "internal.h"

#define HUGE_SIZE ((size_t)2 << 20)
#define MIN_MAPPED ((size_t)4 << 20)
#define MAX_BLOCKS 64

typedef struct block {
    void *base;         /* what mmap returned */
    size_t map_size;    /* what was mapped */
    void *data;         /* aligned start handed out */
    size_t capacity;    /* usable bytes from data */
} block;

static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
static block live[MAX_BLOCKS];
static block spare;     /* the last freed mapping, kept for reuse */
static int mode = -1;   /* 1: mappings, 0: plain malloc */

static int use_mappings(void)
{
    if (mode < 0) {
        const char *e = getenv("ELM_BIG_ALLOC");
        mode = !(e && strcmp(e, "malloc") == 0);
    }
    return mode;
}

static int map_block(size_t bytes, block *b)
{
    size_t cap = (bytes + HUGE_SIZE - 1) & ~(HUGE_SIZE - 1);
    if (cap < bytes)
        return 0;
    size_t len = cap + HUGE_SIZE;
    if (len < cap)
        return 0;
    void *p = mmap(NULL, len, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED)
        return 0;
    uintptr_t start = ((uintptr_t)p + HUGE_SIZE - 1) & ~(uintptr_t)(HUGE_SIZE - 1);
    /* Give back the unaligned head and tail. */
    size_t head = start - (uintptr_t)p, tail = len - head - cap;
    if (head)
        munmap(p, head);
    if (tail)
        munmap((char *)start + cap, tail);
#ifdef MADV_HUGEPAGE
    madvise((void *)start, cap, MADV_HUGEPAGE);
#endif
    b->base = (void *)start;
    b->map_size = cap;
    b->data = (void *)start;
    b->capacity = cap;
    return 1;
}

void *elm_big_alloc(size_t bytes)
{
    if (bytes < MIN_MAPPED || !use_mappings())
        return malloc(bytes ? bytes : 1);
    pthread_mutex_lock(&lock);
    int slot = -1;
    for (int i = 0; i < MAX_BLOCKS && slot < 0; i++)
        if (!live[i].data)
            slot = i;
    if (slot < 0) {
        pthread_mutex_unlock(&lock);
        return malloc(bytes);
    }
    block b = { 0 };
    if (spare.data && spare.capacity >= bytes && spare.capacity / 2 <= bytes) {
        b = spare;
        memset(&spare, 0, sizeof spare);
    } else if (!map_block(bytes, &b)) {
        pthread_mutex_unlock(&lock);
        return malloc(bytes);
    }
    live[slot] = b;
    pthread_mutex_unlock(&lock);
    return b.data;
}

void elm_big_free(void *p)
{
    if (!p)
        return;
    pthread_mutex_lock(&lock);
    for (int i = 0; i < MAX_BLOCKS; i++)
        if (live[i].data == p) {
            block b = live[i];
            memset(&live[i], 0, sizeof live[i]);
            /* Keep the larger of this one and the spare. */
            if (spare.data && spare.map_size >= b.map_size) {
                munmap(b.base, b.map_size);
            } else {
                if (spare.data)
                    munmap(spare.base, spare.map_size);
                spare = b;
            }
            pthread_mutex_unlock(&lock);
            return;
        }
    pthread_mutex_unlock(&lock);
    free(p);
}

void elm_big_trim(void)
{
    pthread_mutex_lock(&lock);
    if (spare.data)
        munmap(spare.base, spare.map_size);
    memset(&spare, 0, sizeof spare);
    pthread_mutex_unlock(&lock);
}
