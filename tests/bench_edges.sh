#!/bin/sh
# make bench: the cost of elm-apply --edges exact on ToyCar (109k
# triangles, the two benchmark lights, its first camera, 1024 wide): wall
# time of the default apply and of --edges exact, run alternately in the
# same loop, medians of $RUNS runs (default 5), and their ratio; the
# ambiguous lookups and rays from -v; the masks compared with elm-ref's.
# Results: build/bench/edges.md and .csv. Needs ../shared/scenes.
B=${1:-build}
RUNS=${RUNS:-5}
SIZE=${SIZE:-1024}
OUT="$B/bench"
SCENE=${ELM_SHARED:-../shared}/scenes/ToyCar/glTF/ToyCar.gltf
LIGHTS=tests/bench/toycar-lights.json
mkdir -p "$OUT"
export MESA_SHADER_CACHE_DISABLE=true
if [ ! -f "$SCENE" ]; then echo "bench_edges: SKIPPED: $SCENE not found"; exit 0; fi
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
BENCH=bench_edges
. tests/bench/lib.inc
"$B/elm-bake" -q --lights "$LIGHTS" -o "$tmp/maps/" "$SCENE" || exit 1
set -- "$tmp/maps/Key.exr" "$tmp/maps/Fill.exr"
: >"$tmp/t0"; : >"$tmp/t1"
i=0
while [ $i -lt "$RUNS" ]; do
    time_cmd "$B/elm-apply" --lights "$LIGHTS" --size "$SIZE" -o "$tmp/a0.exr" "$SCENE" "$@" >>"$tmp/t0"
    time_cmd "$B/elm-apply" -v --edges exact --lights "$LIGHTS" --size "$SIZE" -o "$tmp/a1.exr" "$SCENE" "$@" >>"$tmp/t1"
    i=$((i + 1))
done
line=$(grep -E "edges: [0-9]+ ambiguous" "$tmp/err" | tail -n 1)
amb=$(echo "$line" | sed -E 's/.*edges: ([0-9]+) ambiguous.*/\1/')
rays=$(echo "$line" | sed -E 's/.* with ([0-9]+) rays.*/\1/')
px=$(grep -oE "[0-9]+ of [0-9]+ pixels show geometry" "$tmp/err" | tail -n 1 | awk '{print $1}')
t0=$(median <"$tmp/t0"); t1=$(median <"$tmp/t1")
ratio=$(awk -v a="$t1" -v b="$t0" 'BEGIN {printf "%.3f", a / b}')
# the masks against elm-ref's, same camera and size
"$B/elm-apply" -q --edges exact --lights "$LIGHTS" --size "$SIZE" --masks "$tmp/xm" -o "$tmp/a1.exr" "$SCENE" "$@" &&
"$B/elm-ref" -q --lights "$LIGHTS" --size "$SIZE" --masks "$tmp/rm" -o "$tmp/r.exr" "$SCENE" || exit 1
diff=""
for l in Key Fill; do
    n=$("$B/elm-maskdiff" "$tmp/xm/$l.png" "$tmp/rm/$l.png" 2>/dev/null) || n="?"
    diff="$diff $l:$n"
done
echo "scene,size,runs,default_s,exact_s,ratio,ambiguous_lookups,rays,geometry_pixels,mask_diff" >"$OUT/edges.csv"
echo "ToyCar,$SIZE,$RUNS,$t0,$t1,$ratio,$amb,$rays,$px,$diff" >>"$OUT/edges.csv"
{
echo "# elm-apply --edges exact ($(date -u +%Y-%m-%d), $(nproc) CPUs, median of $RUNS runs)"
echo
echo "ToyCar, 2 lights (Key spot, Fill point), first camera, --size $SIZE; each run a whole elm-apply."
echo
echo "| default (s) | --edges exact (s) | ratio | ambiguous lookups | rays | pixels with geometry (x 2 maps) | masks differing from elm-ref |"
echo "|---|---|---|---|---|---|---|"
echo "| $t0 | $t1 | $ratio | $amb | $rays | $px | $diff |"
} >"$OUT/edges.md"
echo "apply ToyCar ${SIZE}: default $t0 s, --edges exact $t1 s, ratio $ratio; $amb ambiguous lookups of 2 x $px, $rays rays; masks differing from elm-ref:$diff"
echo "bench: wrote $OUT/edges.md and $OUT/edges.csv"
