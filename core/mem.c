/* mem.c - large buffers (maps, readback targets, encoder staging) that do
 * not fault page by page.
 *
 * A fresh malloc'ed buffer of N bytes costs N/4096 page faults when it is
 * first written, about 10 us each on the VMs elm runs on: 65k faults
 * (0.6 s) for one 4096^2 RGBA32F map. Transparent huge pages are usually
 * in "madvise" mode, so a buffer of 4 MiB or more is mapped here on its
 * own, aligned to 2 MiB and marked MADV_HUGEPAGE: 512 times fewer faults.
 * The last SPARES freed mappings are kept and handed out again for a
 * request one can hold (at least half its size), so the maps of a run of
 * lights, tiles or images reuse memory that has already been faulted in:
 * a map's RGBA plane and its layers (incident, diffuse, specular) are
 * freed together, and the next light's take them back. On these VMs the
 * first touch of fresh memory is the cost (the kernel zeroes each page it
 * hands out, and the host backs it on first use); reused memory costs
 * neither. elm_big_calloc zeroes only what it reuses.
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
#define SPARES 4

typedef struct block {
    void *base;         /* what mmap returned */
    size_t map_size;    /* what was mapped */
    void *data;         /* aligned start handed out */
    size_t capacity;    /* usable bytes from data */
} block;

static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
static block live[MAX_BLOCKS];
static block spare[SPARES];     /* freed mappings kept for reuse (data NULL: none) */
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

/* The smallest spare that holds BYTES and is at most twice that; -1: none. */
static int best_spare(size_t bytes)
{
    int best = -1;
    for (int i = 0; i < SPARES; i++)
        if (spare[i].data && spare[i].capacity >= bytes && spare[i].capacity / 2 <= bytes &&
            (best < 0 || spare[i].capacity < spare[best].capacity))
            best = i;
    return best;
}

/* *reused: 1 when the block was handed out before (its bytes are stale). */
static void *big_alloc(size_t bytes, int *reused)
{
    *reused = 1;
    if (bytes < MIN_MAPPED || !use_mappings())
        return NULL;
    pthread_mutex_lock(&lock);
    int slot = -1;
    for (int i = 0; i < MAX_BLOCKS && slot < 0; i++)
        if (!live[i].data)
            slot = i;
    if (slot < 0) {
        pthread_mutex_unlock(&lock);
        return NULL;
    }
    block b = { 0 };
    int s = best_spare(bytes);
    if (s >= 0) {
        b = spare[s];
        memset(&spare[s], 0, sizeof spare[s]);
    } else if (!map_block(bytes, &b)) {
        pthread_mutex_unlock(&lock);
        return NULL;
    } else {
        *reused = 0;
    }
    live[slot] = b;
    pthread_mutex_unlock(&lock);
    return b.data;
}

void *elm_big_alloc(size_t bytes)
{
    int reused;
    void *p = big_alloc(bytes, &reused);
    return p ? p : malloc(bytes ? bytes : 1);
}

void *elm_big_calloc(size_t count, size_t size)
{
    if (size && count > SIZE_MAX / size)
        return NULL;
    size_t bytes = count * size;
    int reused;
    void *p = big_alloc(bytes, &reused);
    if (!p)
        return calloc(bytes ? bytes : 1, 1);
    if (reused)
        memset(p, 0, bytes);
    return p;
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
            /* Kept in a free spare slot, else in place of the smallest
             * spare if it is larger, else unmapped. */
            int s = 0;
            for (int k = 1; k < SPARES && spare[s].data; k++)
                if (!spare[k].data || spare[k].map_size < spare[s].map_size)
                    s = k;
            if (spare[s].data && spare[s].map_size >= b.map_size) {
                munmap(b.base, b.map_size);
            } else {
                if (spare[s].data)
                    munmap(spare[s].base, spare[s].map_size);
                spare[s] = b;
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
    for (int k = 0; k < SPARES; k++)
        if (spare[k].data)
            munmap(spare[k].base, spare[k].map_size);
    memset(spare, 0, sizeof spare);
    pthread_mutex_unlock(&lock);
}
