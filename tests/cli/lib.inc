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

run() { "$@" >"$T/out" 2>"$T/err"; last_rc=$?; }

expect_rc() {
    want=$1; shift
    run "$@"
    if [ "$last_rc" -eq "$want" ]; then ok; else
        bad "exit $last_rc, expected $want: $*"; sed 's/^/  stderr: /' "$T/err" | head -5 >&2; fi
}

expect_err() {
    if grep -qF -- "$1" "$T/err"; then ok; else bad "stderr lacks '$1'"; sed 's/^/  stderr: /' "$T/err" | head -5 >&2; fi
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
