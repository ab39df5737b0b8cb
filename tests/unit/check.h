/* check.h - the tiny assertion layer of elm's unit tests.
 * Each test program counts checks; main returns nonzero on any failure and
 * prints "<prog>: N passed, M failed" last, which tests/run.sh sums. */
#ifndef ELM_CHECK_H
#define ELM_CHECK_H
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int check_passed, check_failed;

#define CHECK(cond) do { if (cond) check_passed++; else { check_failed++; \
    fprintf(stderr, "%s:%d: FAIL: %s\n", __FILE__, __LINE__, #cond); } } while (0)
#define CHECK_MSG(cond, ...) do { if (cond) check_passed++; else { check_failed++; \
    fprintf(stderr, "%s:%d: FAIL: %s: ", __FILE__, __LINE__, #cond); \
    fprintf(stderr, __VA_ARGS__); fputc('\n', stderr); } } while (0)
#define CHECK_NEAR(a, b, tol) do { double check_a_ = (a), check_b_ = (b); \
    if (fabs(check_a_ - check_b_) <= (tol)) check_passed++; else { check_failed++; \
    fprintf(stderr, "%s:%d: FAIL: %s = %.9g, expected %s = %.9g (tol %g)\n", __FILE__, __LINE__, \
            #a, check_a_, #b, check_b_, (double)(tol)); } } while (0)

__attribute__((unused)) static int check_summary(const char *prog) {
    printf("%s: %d passed, %d failed\n", prog, check_passed, check_failed);
    return check_failed ? 1 : 0;
}

/* Path of ../shared/scenes (or $ELM_SHARED/scenes). Returns NULL, after
 * saying so loudly, when it is absent; in CI ($CI set) that is a failure. */
__attribute__((unused)) static const char *check_scenes_dir(void) {
    static char buf[4096];
    const char *shared = getenv("ELM_SHARED");
    snprintf(buf, sizeof buf, "%s/scenes", shared ? shared : "../shared");
    FILE *f;
    char probe[4200];
    snprintf(probe, sizeof probe, "%s/INDEX.md", buf);
    if ((f = fopen(probe, "r")) != NULL) { fclose(f); return buf; }
    fprintf(stderr, "SKIPPED: %s not found: third-party scene tests did not run\n", buf);
    if (getenv("CI")) { check_failed++; fprintf(stderr, "FAIL: ../shared is required in CI\n"); }
    return NULL;
}
#endif
