/* metrics.c - elm-apply's image and masks against the reference's (the
 * definitions are in ref.h, next to elm_compare). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "ref.h"

enum { S_NONE = 0, S_LIT = 1, S_SHADOW = 2 };

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/* q-th quantile (0..1) of v[0..n-1] (sorted in place); 0 when n = 0. */
static double quantile(double *v, size_t n, double q)
{
    if (!n)
        return 0.0;
    qsort(v, n, sizeof *v, cmp_double);
    size_t k = (size_t)ceil(q * (double)n);
    k = k ? k - 1 : 0;
    return v[k < n ? k : n - 1];
}

/* Two-pass chamfer distance (1, sqrt 2) to the nearest seed pixel. */
static void distance_transform(float *d, uint32_t W, uint32_t H)
{
    const float a = 1.0f, b = 1.41421356f;
    for (uint32_t y = 0; y < H; y++)
        for (uint32_t x = 0; x < W; x++) {
            float *p = &d[(size_t)y * W + x];
            if (x > 0 && p[-1] + a < *p) *p = p[-1] + a;
            if (y > 0) {
                const float *u = p - W;
                if (u[0] + a < *p) *p = u[0] + a;
                if (x > 0 && u[-1] + b < *p) *p = u[-1] + b;
                if (x + 1 < W && u[1] + b < *p) *p = u[1] + b;
            }
        }
    for (uint32_t y = H; y-- > 0;)
        for (uint32_t x = W; x-- > 0;) {
            float *p = &d[(size_t)y * W + x];
            if (x + 1 < W && p[1] + a < *p) *p = p[1] + a;
            if (y + 1 < H) {
                const float *dn = p + W;
                if (dn[0] + a < *p) *p = dn[0] + a;
                if (x + 1 < W && dn[1] + b < *p) *p = dn[1] + b;
                if (x > 0 && dn[-1] + b < *p) *p = dn[-1] + b;
            }
        }
}

static double luminance(const float *p)
{
    return 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2];
}

static double pct(uint64_t a, uint64_t b)
{
    return b ? 100.0 * (double)a / (double)b : 0.0;
}

elm_status elm_compare(const elm_compare_desc *d, elm_mask_metrics *out_m, elm_radiance_metrics *out_r)
{
    if (!d || !d->ref_pixels || !d->elm_pixels || !d->width || !d->height ||
        (d->mask_count && (!d->ref_masks || !d->elm_masks)))
        return ELM_ERR_INVALID_ARGUMENT;
    const uint32_t W = d->width, H = d->height;
    const size_t N = (size_t)W * H;
    uint8_t *rs = malloc(N), *band_any = calloc(N, 1);
    float *dist = malloc(N * sizeof(float)), *dist2 = malloc(N * sizeof(float));
    double *vals = malloc(N * sizeof(double)), *vals2 = malloc(N * sizeof(double));
    if (!rs || !band_any || !dist || !dist2 || !vals || !vals2) {
        free(rs); free(band_any); free(dist); free(dist2); free(vals); free(vals2);
        return ELM_ERR_OUT_OF_MEMORY;
    }
    for (uint32_t m = 0; m < d->mask_count; m++) {
        elm_mask_metrics mm;
        memset(&mm, 0, sizeof mm);
        const uint8_t *R = d->ref_masks[m], *E = d->elm_masks[m];
        if (!R || !E) {
            if (out_m)
                out_m[m] = mm;
            continue;
        }
        for (size_t i = 0; i < N; i++) {
            int geo = d->ref_pixels[4 * i + 3] > 0.5f;
            rs[i] = !geo || R[i] == ELM_MASK_UNCOVERED ? S_NONE : R[i] > 128 ? S_LIT : S_SHADOW;
        }
        /* seeds: the reference's shadowed receivers (acne), lit ones (peter-panning) */
        for (size_t i = 0; i < N; i++) {
            dist[i] = rs[i] == S_SHADOW ? 0.0f : 1e30f;
            dist2[i] = rs[i] == S_LIT ? 0.0f : 1e30f;
        }
        distance_transform(dist, W, H);
        distance_transform(dist2, W, H);
        size_t npp = 0, npt = 0;
        for (uint32_t y = 0; y < H; y++)
            for (uint32_t x = 0; x < W; x++) {
                size_t i = (size_t)y * W + x;
                int band = 0;
                for (int dy = -1; dy <= 1 && !band; dy++)
                    for (int dx = -1; dx <= 1; dx++) {
                        long yy = (long)y + dy, xx = (long)x + dx;
                        if (yy < 0 || xx < 0 || yy >= (long)H || xx >= (long)W)
                            continue;
                        if (rs[(size_t)yy * W + (size_t)xx] != rs[i]) {
                            band = 1;
                            break;
                        }
                    }
                if (band)
                    band_any[i] = 1;
                int rgeo = d->ref_pixels[4 * i + 3] > 0.5f, egeo = d->elm_pixels[4 * i + 3] > 0.5f;
                if (rgeo != egeo) {
                    mm.geometry_mismatch++;
                    continue;
                }
                if (rs[i] == S_NONE)
                    continue;
                if (E[i] == ELM_MASK_UNCOVERED) {
                    mm.coverage_lost++;
                    continue;
                }
                int elit = E[i] > 128;
                mm.receivers++;
                if (!band)
                    mm.receivers_out++;
                if (rs[i] == S_SHADOW && elit) {
                    mm.false_lit++;
                    if (!band) {
                        mm.false_lit_out++;
                        vals[npp++] = dist2[i];
                        if (d->texel_per_pixel)
                            vals2[npt++] = dist2[i] * d->texel_per_pixel[(size_t)m * N + i];
                    }
                } else if (rs[i] == S_LIT && !elit) {
                    mm.false_shadow++;
                    if (!band)
                        mm.false_shadow_out++;
                    if (dist[i] > (float)ELM_ACNE_RADIUS)
                        mm.acne++;
                }
            }
        mm.peter_pan_px = quantile(vals, npp, 0.99);
        mm.peter_pan_texels = quantile(vals2, npt, 0.99);
        if (mm.peter_pan_px > 1e29)
            mm.peter_pan_px = mm.peter_pan_texels = INFINITY;   /* no lit receiver at all */
        mm.mismatch_pct = pct(mm.false_lit + mm.false_shadow, mm.receivers);
        mm.mismatch_out_pct = pct(mm.false_lit_out + mm.false_shadow_out, mm.receivers_out);
        mm.false_lit_pct = pct(mm.false_lit, mm.receivers);
        mm.false_shadow_pct = pct(mm.false_shadow, mm.receivers);
        mm.false_lit_out_pct = pct(mm.false_lit_out, mm.receivers_out);
        mm.false_shadow_out_pct = pct(mm.false_shadow_out, mm.receivers_out);
        mm.acne_pct = pct(mm.acne, mm.receivers);
        if (out_m)
            out_m[m] = mm;
    }
    if (out_r) {
        elm_radiance_metrics rm;
        memset(&rm, 0, sizeof rm);
        double sum = 0.0;
        size_t npos = 0;
        for (size_t i = 0; i < N; i++) {
            for (int k = 0; k < 4; k++)
                if (!isfinite(d->ref_pixels[4 * i + k]) || !isfinite(d->elm_pixels[4 * i + k]))
                    rm.has_nan = 1;
            double y = luminance(d->ref_pixels + 4 * i);
            if (d->ref_pixels[4 * i + 3] > 0.5f && y > 0 && isfinite(y)) {
                sum += y;
                npos++;
            }
        }
        double thr = npos ? 0.01 * sum / (double)npos : INFINITY;
        double se = 0, sr = 0, se_o = 0, sr_o = 0;
        size_t n = 0, n_o = 0;
        for (size_t i = 0; i < N; i++) {
            if (!(d->ref_pixels[4 * i + 3] > 0.5f && d->elm_pixels[4 * i + 3] > 0.5f))
                continue;
            double yr = luminance(d->ref_pixels + 4 * i), ye = luminance(d->elm_pixels + 4 * i);
            if (!(yr >= thr) || !isfinite(ye))
                continue;
            double e = ye - yr;
            se += e * e;
            sr += yr * yr;
            vals[n++] = fabs(e) / yr;
            if (!band_any[i]) {
                se_o += e * e;
                sr_o += yr * yr;
                vals2[n_o++] = fabs(e) / yr;
            }
        }
        rm.lit_pixels = n;
        rm.lit_pixels_out = n_o;
        rm.rel_rmse = sr > 0 ? sqrt(se / sr) : 0.0;
        rm.rel_rmse_out = sr_o > 0 ? sqrt(se_o / sr_o) : 0.0;
        rm.rel_p99 = quantile(vals, n, 0.99);
        rm.rel_p99_out = quantile(vals2, n_o, 0.99);
        *out_r = rm;
    }
    free(rs); free(band_any); free(dist); free(dist2); free(vals); free(vals2);
    return ELM_OK;
}
