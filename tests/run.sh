#!/bin/sh
# Runs every unit test program and CLI test script; each prints
# "<name>: N passed, M failed" as its last line. Prints the sum last.
# Usage: tests/run.sh BUILD_DIR
B=${1:-build}
export ELM_BUILD="$B"
export MESA_SHADER_CACHE_DISABLE=true
passed=0; failed=0; broken=""
log=$(mktemp); trap 'rm -f "$log"' EXIT
run() {
    name=$1; shift
    "$@" >"$log" 2>&1; rc=$?
    # LeakSanitizer's tracer crashing at exit under load is not a finding
    # (see tests/cli/lib.inc): run such a program once more
    tries=1
    while [ "$rc" -ne 0 ] && [ "$tries" -lt 3 ] && grep -q 'LeakSanitizer has encountered a fatal error' "$log" &&
        ! grep -q 'detected memory leaks' "$log"; do
        echo "$name: LeakSanitizer's tracer crashed (not a finding); running it again"
        "$@" >"$log" 2>&1; rc=$?
        tries=$((tries + 1))
    done
    line=$(grep -E '^[^ ]+: [0-9]+ passed, [0-9]+ failed$' "$log" | tail -n 1)
    if [ -z "$line" ]; then
        echo "$name: crashed or gave no summary (exit $rc)"; cat "$log"
        failed=$((failed + 1)); broken="$broken $name"; return
    fi
    p=$(echo "$line" | sed -E 's/.*: ([0-9]+) passed.*/\1/')
    f=$(echo "$line" | sed -E 's/.*passed, ([0-9]+) failed/\1/')
    if [ "$f" -ne 0 ] || [ "$rc" -ne 0 ]; then
        cat "$log"; [ "$f" -eq 0 ] && f=1
        broken="$broken $name"
    else
        grep -E '^SKIPPED' "$log"
    fi
    echo "$line"
    passed=$((passed + p)); failed=$((failed + f))
}
for t in "$B"/tests/test_*; do
    case $t in *.o|*.d) continue ;; esac
    [ -x "$t" ] || continue
    run "$(basename "$t")" "$t"
done
for t in tests/cli/*.sh; do
    [ -f "$t" ] || continue
    run "$(basename "$t" .sh)" sh "$t" "$B"
done
[ -n "$broken" ] && echo "failing:$broken"
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
