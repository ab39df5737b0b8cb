#!/bin/sh
# Runs each libFuzzer target for a bounded time under ASan+UBSan.
# Usage: tests/fuzz/run.sh FUZZ_BUILD BUILD SECONDS TARGET...
#   FUZZ_BUILD  where `make fuzz-build` put fuzz/fuzz_TARGET (build/fuzz)
#   BUILD       the normal build (its elm-bake bakes the ELM seeds)
# FUZZ_JOBS (default: the number of processors) targets run at once.
# Per target, in FUZZ_BUILD: corpus/TARGET (what libFuzzer learned; kept
# between runs, never committed), seeds/TARGET (tests/fuzz/seeds.sh),
# artifacts/TARGET/ (crashers), TARGET.log. Exits 1 if any target found
# something; prints, per target, the time, executions and corpus size.
set -u
FB=$1; B=$2; SECS=$3; shift 3
ROOT=$(pwd)
case $FB in /*) FBA=$FB ;; *) FBA=$ROOT/$FB ;; esac
sh tests/fuzz/seeds.sh "$B" "$FB/seeds" || exit 1
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=0:symbolize=1
export LSAN_OPTIONS="suppressions=$ROOT/tests/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
export MESA_SHADER_CACHE_DISABLE=true
jobs=${FUZZ_JOBS:-$(nproc 2>/dev/null || echo 2)}

run_one() {
    t=$1
    mkdir -p "$FB/corpus/$t" "$FB/artifacts/$t"
    dict=""
    [ -f "tests/fuzz/$t.dict" ] && dict="-dict=tests/fuzz/$t.dict"
    # -rss_limit_mb / -malloc_limit_mb: the harnesses run with small elm
    # limits, so a single allocation of 512 MB is a finding.
    dirs=""
    for d in "$FB/seeds/$t" "tests/fuzz/corpus/$t" "tests/fuzz/regress/$t"; do
        [ -d "$d" ] && dirs="$dirs $d"      # (git keeps no empty directory)
    done
    # the harness's temp files (tests/fuzz/fuzz.h) go under FB/tmp: a
    # crashed run cannot leave them anywhere else
    mkdir -p "$FB/tmp/$t"
    # shellcheck disable=SC2086
    TMPDIR="$FBA/tmp/$t" "$FB/fuzz/fuzz_$t" -max_total_time="$SECS" -timeout=10 -rss_limit_mb=2048 \
        -malloc_limit_mb=512 -max_len=262144 -print_final_stats=1 $dict -artifact_prefix="$FB/artifacts/$t/" \
        "$FB/corpus/$t" $dirs >"$FB/$t.log" 2>&1
    rc=$?
    echo $rc >"$FB/$t.rc"
    rm -rf "$FB/tmp/$t"
    # a finding keeps its log beside its input (the next run overwrites $t.log)
    [ "$rc" -ne 0 ] && cp "$FB/$t.log" "$FB/artifacts/$t/run-$(date +%Y%m%d-%H%M%S).log"
    return 0
}

running=0
for t in "$@"; do
    run_one "$t" &
    running=$((running + 1))
    if [ "$running" -ge "$jobs" ]; then
        wait
        running=0
    fi
done
wait

status=0
for t in "$@"; do
    rc=$(cat "$FB/$t.rc" 2>/dev/null || echo 99)
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$FB/$t.log" | tail -n 1)
    tm=$(sed -n 's/^stat::total_time_s\{0,1\}: *//p' "$FB/$t.log" | tail -n 1)
    cov=$(grep -E '^#[0-9]+' "$FB/$t.log" | tail -n 1 | sed -n 's/.*cov: \([0-9]*\).*corp: \([0-9]*\).*/cov \1, corpus \2/p')
    if [ "$rc" -ne 0 ]; then
        status=1
        echo "fuzz_$t: FOUND SOMETHING (exit $rc) after ${execs:-?} executions; see $FB/$t.log and $FB/artifacts/$t/"
        grep -E 'ERROR: |SUMMARY: |harness check failed|runtime error' "$FB/$t.log" | head -n 8
    else
        echo "fuzz_$t: ok, ${SECS} s, ${execs:-?} executions, ${cov:-?}"
    fi
done
[ "$status" -eq 0 ] && echo "fuzz: $# targets, nothing found" || echo "fuzz: FAILED"
exit $status
