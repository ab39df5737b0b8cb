#!/bin/sh
# tests/bench_ab.sh OLD NEW: issue 13's two-light figure for two builds
# (build directories holding elm-bake, elm-apply, elm-ref), interleaved
# run by run so that both see the same load: bake + apply of two point
# lights (tests/bench/room-two-points.json in samples/room.gltf, 1024 cube
# maps, a 1024x768 image) against elm-ref of the same lights and camera,
# medians of $RUNS (default 5) wall and CPU seconds, the load average
# before and after; then each build's -v stages of one more run; then the
# readback and write stages per million texels of a 4096^2 spot bake
# (exr and exr-float, each build's default compression), interleaved too,
# beside the machine's memcpy rate (NEW/elm-speed memcpy).
OLD=${1:?usage: bench_ab.sh OLD_BUILD NEW_BUILD}; NEW=${2:?usage: bench_ab.sh OLD_BUILD NEW_BUILD}
RUNS=${RUNS:-5}
BENCH=bench_ab
export MESA_SHADER_CACHE_DISABLE=true
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
. tests/bench/lib.inc
TWO=tests/bench/room-two-points.json
ROOM=samples/room.gltf
# one FILE CMD...: appends "wall cpu" of a run of CMD to FILE
one() {
    f=$1; shift
    /usr/bin/time -f "%e %U %S" -o "$tmp/t" "$@" >/dev/null 2>"$tmp/err" ||
        { echo "$BENCH: failed: $*" >&2; cat "$tmp/err" >&2; exit 1; }
    awk '{print $1, $2 + $3}' "$tmp/t" >>"$f"
}
pipeline() {  # B FILE: bake + apply with build B, one "wall cpu" line (sums)
    : >"$tmp/p"
    one "$tmp/p" "$1/elm-bake" -q --lights $TWO --light P1 --light P2 --size 1024 -o "$tmp/m/" --force $ROOM
    one "$tmp/p" "$1/elm-apply" -q --lights $TWO --size 1024x768 -o "$tmp/a.exr" $ROOM "$tmp/m/P1.exr" "$tmp/m/P2.exr"
    awk '{w += $1; c += $2} END {print w, c}' "$tmp/p" >>"$2"
}
col() { awk -v c="$2" '{print $c}' "$1" | median; }
mkdir -p "$tmp/m"
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"
: >"$tmp/old"; : >"$tmp/new"; : >"$tmp/ref"
i=0
while [ $i -lt "$RUNS" ]; do
    pipeline "$OLD" "$tmp/old"
    pipeline "$NEW" "$tmp/new"
    one "$tmp/ref" "$NEW/elm-ref" -q --lights $TWO --light P1 --light P2 --size 1024x768 -o "$tmp/r.exr" $ROOM
    i=$((i + 1))
done
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
ow=$(col "$tmp/old" 1); oc=$(col "$tmp/old" 2); nw=$(col "$tmp/new" 1); nc=$(col "$tmp/new" 2)
rw=$(col "$tmp/ref" 1); rc=$(col "$tmp/ref" 2)
echo "bake + apply, 2 point lights, 1024 cubes, 1024x768 (medians of $RUNS):"
echo "  $OLD: $ow s wall, $oc s CPU: elm-ref/elm $(awk -v a="$rw" -v b="$ow" 'BEGIN {printf "%.2f", a / b}') (goal >= 1)"
echo "  $NEW: $nw s wall, $nc s CPU: elm-ref/elm $(awk -v a="$rw" -v b="$nw" 'BEGIN {printf "%.2f", a / b}') (goal >= 1)"
echo "  elm-ref: $rw s wall, $rc s CPU"
echo "  new / old: wall $(awk -v a="$nw" -v b="$ow" 'BEGIN {printf "%.2f", a / b}'), CPU $(awk -v a="$nc" -v b="$oc" 'BEGIN {printf "%.2f", a / b}')"
for b in "$OLD" "$NEW"; do
    echo "-v stages, $b:"
    "$b/elm-bake" -v --lights $TWO --light P1 --light P2 --size 1024 -o "$tmp/m/" --force $ROOM 2>&1 |
        grep -E '^elm-bake: (light "|time:)' | sed 's/^/  /'
    "$b/elm-apply" -v --lights $TWO --size 1024x768 -o "$tmp/a.exr" $ROOM "$tmp/m/P1.exr" "$tmp/m/P2.exr" 2>&1 |
        grep -E 'read 2 maps|camera "Main" \(|time:' | sed 's/^/  /'
done

echo "4096^2 spot (samples/room.gltf), -v readback and write per Mtexel, medians of $RUNS, interleaved:"
echo "  memcpy: $("$NEW/elm-speed" memcpy | awk '/per_mtexel/ {print $2}') ms per million RGBA32F texels"
for fmt in exr exr-float; do
    for b in old new; do : >"$tmp/rb_$b"; : >"$tmp/wr_$b"; : >"$tmp/all_$b"; done
    i=0
    while [ $i -lt "$RUNS" ]; do
        for b in old new; do
            [ $b = old ] && d=$OLD || d=$NEW
            rm -rf "$tmp/s"; mkdir -p "$tmp/s"
            /usr/bin/time -f "%e %U %S" -o "$tmp/t" "$d/elm-bake" -v --light Spot --size 4096 --format $fmt \
                -o "$tmp/s/" --force $ROOM >/dev/null 2>"$tmp/err" || { cat "$tmp/err" >&2; exit 1; }
            awk '{print $1, $2 + $3}' "$tmp/t" >>"$tmp/all_$b"
            grep -oE "readback [0-9.]+ s" "$tmp/err" | awk '{print $2 * 1e3 / 16.777216}' >>"$tmp/rb_$b"
            grep -oE "write [0-9.]+ s" "$tmp/err" | awk '{print $2 * 1e3 / 16.777216}' >>"$tmp/wr_$b"
            [ $b = new ] && ls -l "$tmp/s/Spot.exr" | awk '{print $5}' >"$tmp/size_new" ||
                ls -l "$tmp/s/Spot.exr" | awk '{print $5}' >"$tmp/size_old"
        done
        i=$((i + 1))
    done
    for b in old new; do
        [ $b = old ] && d=$OLD || d=$NEW
        printf "  %s %s: readback %.1f ms/Mtexel, write %.1f ms/Mtexel (goal <= 10 each); whole bake %s s wall, %s s CPU; %s bytes\n" \
            "$d" $fmt "$(median <"$tmp/rb_$b")" "$(median <"$tmp/wr_$b")" "$(col "$tmp/all_$b" 1)" "$(col "$tmp/all_$b" 2)" \
            "$(cat "$tmp/size_$b")"
    done
done
echo "load at the end: $(cut -d' ' -f1-3 /proc/loadavg)"
