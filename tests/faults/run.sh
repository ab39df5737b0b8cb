#!/bin/sh
# Fault injection: a bake and an apply of samples/room.gltf (16^2 maps, a
# 32x24 frame with masks and a depfile) run again and again under
# build/tests/libelm-inject.so (tests/faults/inject.cpp), each time with
# exactly one failing call: the Nth allocation, write, read, open, fsync or
# rename/link, counted among the calls of one group of objects (elm itself,
# tinygltf, OpenEXR, OpenImageIO and its codecs, Mesa/LLVM).
#
# Every run must end either
#   - in success (exit 0) with outputs byte-identical to a clean run, or
#   - in a clean error: an exit code of cli/common.h (1..6), a message
#     "elm-bake: ..." / "elm-apply: ..." on stderr, an output directory as
#     it was before (no file, no temp; only a failed rename or directory
#     sync, the last step, may leave the outputs renamed before it, each
#     complete), and no sanitizer report,
# never in a signal, a timeout, or a sanitizer report (under make asan).
# Short writes, short reads and EINTR (every other call) must succeed.
#
# Under make asan the programs carry the injector themselves (linked with
# --wrap, tests/faults/env.inc): elm's own calls are walked, not the
# third-party libraries'.
#
# Usage: tests/faults/run.sh BUILD_DIR [quick|full]
#   quick (default; what make test and make asan run): the allocations
#         at the first and the last call and ELM_FAULTS_EACH (default 2)
#         spread evenly between; the other kinds at their first and last
#         call; each third-party group's first allocation.
#   full (make faults): every N of elm's own calls, ELM_FAULTS_LIB
#         (default 40) points in each third-party group, and a sample of
#         Mesa/LLVM's allocations, reported as THIRD-PARTY lines.
# ELM_FAULTS_KINDS="alloc write ..." limits the kinds, PROGS="bake" the programs.
# Prints "faults: N passed, M failed" last, like the other CLI tests.
. tests/cli/lib.inc
MODE=${2:-${ELM_FAULTS_MODE:-quick}}
APPLY="$B/elm-apply"
. tests/faults/env.inc
if [ "$MODE" = full ]; then EACH=${ELM_FAULTS_EACH:-100000}; LIB=${ELM_FAULTS_LIB:-40}
else EACH=${ELM_FAULTS_EACH:-2}; LIB=${ELM_FAULTS_LIB:-0}; fi
if [ "$INJ_MODE" = none ]; then
    bad "no fault injector: $INJ_WHY"
    summary inject
    exit
fi
echo "fault injector: $INJ_MODE${PRELOAD:+ ($PRELOAD)}" >&2
SCENE=$ROOT/samples/room.gltf
ELM_GROUP="exe,elm-oiio"

# ---- the clean runs: references and call counts
REF=$T/ref
mkdir -p "$REF/maps" "$REF/masks"
bake_cmd() {   # bake_cmd DIR
    echo "$BAKE" -q --size 16 -j 1 -M "$1/maps.d" -o "$1/maps/" "$SCENE"
}
apply_cmd() {  # apply_cmd DIR
    echo "$APPLY" -q --size 32x24 -j 1 --masks "$1/masks" -M "$1/frame.d" -o "$1/frame.png" "$SCENE" \
        "$REF/maps/Spot.exr" "$REF/maps/Bulb.exr"
}
# shellcheck disable=SC2046
if ! $(bake_cmd "$REF") 2>"$T/err" || ! $(apply_cmd "$REF") 2>>"$T/err"; then
    bad "the clean runs failed"; cat "$T/err" >&2
    summary inject
    exit
fi
(cd "$REF" && find . -type f ! -name '*.d' | sort) >"$T/ref.list"
check "the clean runs made 2 maps, a frame and 2 masks" test "$(wc -l <"$T/ref.list")" -eq 5

count() {      # count PROG KIND SCOPE: calls of KIND from SCOPE in a clean run
    d=$T/count; rm -rf "$d"; mkdir -p "$d/maps" "$d/masks"; rm -f "$T/log"
    # shellcheck disable=SC2046
    ELM_FAULT_SCOPE=$3 ELM_FAULT_LOG=$T/log LD_PRELOAD=$PRELOAD $($1_cmd "$d") >/dev/null 2>&1
    sed -n "s/^$2 //p" "$T/log"
}

# The N's to try out of 1..total: all, or up to EACH spread out.
points() {     # points TOTAL EACH
    awk -v t="$1" -v e="$2" 'BEGIN {
        if (t <= e + 2) { for (i = 1; i <= t; i++) print i; exit }
        print 1; print t
        for (k = 1; k <= e; k++) print int(1 + k * (t - 1) / (e + 1))
    }' | sort -n | uniq
}

runs=0; crashes=0
one() {        # one PROG KIND N WHAT SCOPE
    prog=$1 kind=$2 n=$3 what=$4 scope=$5
    d=$T/run; rm -rf "$d"; mkdir -p "$d/maps" "$d/masks"; rm -f "$T/log"
    # shellcheck disable=SC2046
    ELM_FAULT="$kind:$n:$what" ELM_FAULT_SCOPE=$scope ELM_FAULT_LOG=$T/log LD_PRELOAD=$PRELOAD \
        timeout 120 $(${prog}_cmd "$d") >"$T/out" 2>"$T/err"
    rc=$?
    runs=$((runs + 1))
    where=$(sed -n 's/^injected //p' "$T/log" 2>/dev/null)
    label="$prog $kind:$n:$what [$scope] (${where:-not reached})"
    if grep -q 'Sanitizer' "$T/err"; then
        bad "$label: sanitizer report"; grep -m 3 -E 'Sanitizer|#[0-4] ' "$T/err" | sed 's/^/  /' >&2; return
    fi
    if [ "$rc" -gt 6 ]; then
        crashes=$((crashes + 1))
        bad "$label: exit $rc (signal or timeout)"; tail -n 3 "$T/err" | sed 's/^/  stderr: /' >&2; return
    fi
    if [ "$rc" -eq 0 ]; then
        for f in $(cat "$T/ref.list"); do
            [ "$prog" = bake ] && case $f in ./maps/*) ;; *) continue ;; esac
            [ "$prog" = apply ] && case $f in ./maps/*) continue ;; esac
            if ! cmp -s "$REF/$f" "$d/$f"; then bad "$label: exit 0 but $f differs from the clean run"; return; fi
        done
        ok; return
    fi
    case $what in short|EINTR)
        bad "$label: exit $rc: a short transfer or EINTR must be retried"; head -n 2 "$T/err" | sed 's/^/  stderr: /' >&2
        return ;;
    esac
    if ! grep -q "^elm-$prog: ..*" "$T/err"; then
        bad "$label: exit $rc without a message"; head -n 3 "$T/err" | sed 's/^/  stderr: /' >&2; return
    fi
    left=$(cd "$d" && find . ! -type d | sort)
    if [ -n "$left" ]; then
        # The renames are the last step and cannot be undone: a failed
        # rename or directory sync may leave the outputs renamed before
        # it, each one complete (elm-bake(1)). Anything else is a defect.
        case $kind in link|fsync) ;; *) bad "$label: exit $rc but left $(echo $left)"; return ;; esac
        for f in $left; do
            case $f in *.d) continue ;; */.*) bad "$label: exit $rc but left a temp $f"; return ;; esac
            if ! cmp -s "$REF/$f" "$d/$f"; then bad "$label: exit $rc and left $f, not the complete output"; return; fi
        done
    fi
    ok
}

walk() {       # walk PROG KIND WHAT SCOPE EACH
    case " ${ELM_FAULTS_KINDS:-$2} " in *" $2 "*) ;; *) return ;; esac
    total=$(count "$1" "$2" "$4")
    [ -z "$total" ] && total=0
    t0=$(date +%s)
    r0=$runs
    for n in $(points "$total" "$5"); do
        one "$1" "$2" "$n" "$3" "$4"
    done
    echo "$1 $2:$3 [$4]: $((runs - r0)) of $total calls tried, $(( $(date +%s) - t0 )) s" >&2
}

# quick: what `make test` can afford (each run that gets past the load pays
# for an OSMesa context, about a second of CPU); full: every point.
if [ "$MODE" = full ]; then IO=$EACH; else IO=0; fi
for prog in ${PROGS:-bake apply}; do
    walk $prog alloc ENOMEM "$ELM_GROUP" "$EACH"
    walk $prog write ENOSPC "$ELM_GROUP" "$IO"
    walk $prog write EIO "$ELM_GROUP" 0
    walk $prog write short "$ELM_GROUP" 0
    walk $prog read EIO "$ELM_GROUP" "$IO"
    walk $prog read short "$ELM_GROUP" 0
    walk $prog open EMFILE "$ELM_GROUP" "$IO"
    walk $prog fsync EIO "$ELM_GROUP" "$IO"
    walk $prog link ENOSPC "$ELM_GROUP" "$IO"
    walk $prog dlopen ENOMEM "$ELM_GROUP" 0
    for k in write read; do
        case " ${ELM_FAULTS_KINDS:-$k} " in *" $k "*) ;; *) continue ;; esac
        one $prog $k every EINTR "$ELM_GROUP"
    done
    # third-party libraries: their first allocation in quick mode (they
    # must turn a failure into an error elm reports), LIB points in full
    # (only the LD_PRELOAD injector reaches them: not under ASan)
    libs="tinygltf OpenEXR OpenImageIO,libpng,libjpeg"
    [ "$INJ_MODE" = preload ] || libs=""
    for lib in $libs; do
        if [ "$MODE" = full ]; then walk $prog alloc ENOMEM "$lib" "$LIB"; else one $prog alloc 1 ENOMEM "$lib"; fi
    done
    # Mesa and LLVM (llvmpipe): several hundred thousand allocations, and
    # they abort or crash on a failed one (LLVM's "out of memory" handler,
    # std::bad_alloc through noexcept code, NULL dereferences): elm cannot
    # turn that into an error exit; its crash handler removes named temps
    # and says so. Sampled in the full mode, reported, not counted as
    # failures of elm.
    if [ "$MODE" = full ] && [ "$INJ_MODE" = preload ] && { [ -z "$ELM_FAULTS_KINDS" ] || case " $ELM_FAULTS_KINDS " in *" alloc "*) true ;; *) false ;; esac; }; then
        total=$(count $prog alloc "OSMesa,gallium,LLVM,glapi")
        for n in $(points "${total:-0}" "$LIB"); do
            d=$T/run; rm -rf "$d"; mkdir -p "$d/maps" "$d/masks"
            # shellcheck disable=SC2046
            ELM_FAULT="alloc:$n:ENOMEM" ELM_FAULT_SCOPE="OSMesa,gallium,LLVM,glapi" LD_PRELOAD=$PRELOAD \
                timeout 120 $(${prog}_cmd "$d") >/dev/null 2>"$T/err"
            rc=$?
            left=$(cd "$d" && find . ! -type d | head -n 1)
            echo "THIRD-PARTY: $prog alloc:$n:ENOMEM [Mesa/LLVM of $total]: exit $rc${left:+, left $left}: $(grep -v '^ *$' "$T/err" | head -n 1)" >&2
        done
    fi
done
check "the faults ran ($runs runs)" test "$runs" -gt 30
echo "$runs fault runs ($MODE), $crashes ended in a signal or timeout" >&2
summary inject
