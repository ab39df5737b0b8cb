# lib.inc - the tiny framework of the CLI tests (POSIX sh), sourced by tests/cli/*.sh.
# expect_rc CODE CMD...   runs CMD, captures stdout/stderr in $T/out, $T/err
# expect_err TEXT         stderr of the last command contains TEXT
B=${1:-build}
case $B in /*) ;; *) B=$(pwd)/$B ;; esac
BAKE="$B/elm-bake"
ROOT=$(pwd)
SHARED=${ELM_SHARED:-$ROOT/../shared}
SCENES="$SHARED/scenes"
T=$(mktemp -d "${TMPDIR:-/tmp}/elm-cli.XXXXXX")
trap 'rm -rf "$T"' EXIT
export MESA_SHADER_CACHE_DISABLE=true
pass=0; fail=0; last_rc=0

ok() { pass=$((pass + 1)); }
bad() { fail=$((fail + 1)); echo "FAIL: $*" >&2; }

# LeakSanitizer's tracer can itself crash at exit on a loaded machine
# ("Tracer caught signal 11 ... LeakSanitizer has encountered a fatal
# error", exit 1): a failure of the sanitizer, not a finding (a leak reads
# "detected memory leaks" and is never retried). Such a run is repeated,
# twice at most.
run() {
    tries=0
    while :; do
        "$@" >"$T/out" 2>"$T/err"; last_rc=$?
        tries=$((tries + 1))
        [ "$last_rc" -ne 0 ] && [ "$tries" -lt 3 ] &&
            grep -q 'LeakSanitizer has encountered a fatal error' "$T/err" &&
            ! grep -q 'detected memory leaks' "$T/err" || break
        echo "note: LeakSanitizer's tracer crashed (not a finding); running again: $*" >&2
    done
}

# The first 3 and the last 4 lines of the last stderr (the cause is often last).
show_err() {
    n=$(wc -l <"$T/err")
    if [ "$n" -le 7 ]; then sed 's/^/  stderr: /' "$T/err" >&2
    else { head -n 3 "$T/err"; echo "[... $((n - 7)) lines ...]"; tail -n 4 "$T/err"; } | sed 's/^/  stderr: /' >&2; fi
}

expect_rc() {
    want=$1; shift
    run "$@"
    if [ "$last_rc" -eq "$want" ]; then ok; else
        bad "exit $last_rc, expected $want: $*"; show_err; fi
}

expect_err() {
    if grep -qF -- "$1" "$T/err"; then ok; else bad "stderr lacks '$1'"; show_err; fi
}

expect_out() {
    if grep -qF -- "$1" "$T/out"; then ok; else bad "stdout lacks '$1'"; fi
}

check() {
    desc=$1; shift
    if "$@"; then ok; else bad "$desc"; fi
}

have_shared() {
    if [ -f "$SCENES/INDEX.md" ]; then return 0; fi
    echo "SKIPPED: $SCENES not found: third-party scene cases did not run" >&2
    [ -n "$CI" ] && bad "../shared is required in CI"
    return 1
}

summary() {
    echo "$1: $pass passed, $fail failed"
    [ "$fail" -eq 0 ]
}
