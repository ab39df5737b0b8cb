/* environment.c - the reflection environment's mip chain (elm.h,
 * elm_environment): box prefiltering, the roughness-to-level rule. */
#include <stdlib.h>
#include <string.h>

#include "elm.h"

static uint32_t level_size(const elm_environment *env, uint32_t l)
{
    uint32_t s = env->size >> l;
    return s ? s : 1;
}

elm_status elm_environment_prefilter(elm_environment *env)
{
    if (!env || !env->size || !env->level[0])
        return ELM_ERR_INVALID_ARGUMENT;
    uint32_t levels = 1;
    while ((env->size >> levels) && levels < ELM_ENV_MAX_LEVELS)
        levels++;
    for (uint32_t l = 1; l < levels; l++) {
        uint32_t s = level_size(env, l), ps = level_size(env, l - 1);
        float *dst = malloc((size_t)s * s * 18 * sizeof(float));
        if (!dst)
            return ELM_ERR_OUT_OF_MEMORY;
        const float *src = env->level[l - 1];
        for (int f = 0; f < 6; f++)
            for (uint32_t y = 0; y < s; y++)
                for (uint32_t x = 0; x < s; x++) {
                    float sum[3] = { 0, 0, 0 };
                    for (uint32_t dy = 0; dy < 2; dy++)
                        for (uint32_t dx = 0; dx < 2; dx++) {
                            uint32_t sx = 2 * x + dx, sy = 2 * y + dy;
                            if (sx >= ps) sx = ps - 1;
                            if (sy >= ps) sy = ps - 1;
                            const float *t = src + (((size_t)f * ps + sy) * ps + sx) * 3;
                            for (int k = 0; k < 3; k++)
                                sum[k] += t[k];
                        }
                    float *d = dst + (((size_t)f * s + y) * s + x) * 3;
                    for (int k = 0; k < 3; k++)
                        d[k] = 0.25f * sum[k];
                }
        env->level[l] = dst;
        env->levels = l + 1;
    }
    env->levels = levels;
    return ELM_OK;
}

void elm_environment_destroy(elm_environment *env)
{
    if (!env)
        return;
    for (int l = 0; l < ELM_ENV_MAX_LEVELS; l++)
        free(env->level[l]);
    free(env);
}

double elm_environment_lod(const elm_environment *env, double roughness)
{
    if (!(roughness > 0))
        roughness = 0;
    if (roughness > 1)
        roughness = 1;
    return roughness * (double)(env->levels - 1);
}
