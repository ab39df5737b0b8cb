#!/bin/sh
# make bench: what a camera-aware bake costs. ToyCar (109k triangles, the
# two benchmark lights, --size $SIZE): wall time of elm-bake without a
# camera (view-independent, Lambert), with --camera 0 (one view-dependent
# map per light: the glTF BRDF variant, two more render targets and
# layers) and with --camera all (its 8 cameras: 16 maps), run alternately
# in the same loop, medians of $RUNS runs (default 5), and the ratios
# against the view-independent bake. Results: build/bench/viewdep.md and
# .csv. Needs ../shared/scenes.
B=${1:-build}
RUNS=${RUNS:-5}
SIZE=${SIZE:-1024}
OUT="$B/bench"
SCENE=${ELM_SHARED:-../shared}/scenes/ToyCar/glTF/ToyCar.gltf
LIGHTS=tests/bench/toycar-lights.json
mkdir -p "$OUT"
export MESA_SHADER_CACHE_DISABLE=true
if [ ! -f "$SCENE" ]; then echo "bench_viewdep: SKIPPED: $SCENE not found"; exit 0; fi
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
BENCH=bench_viewdep
. tests/bench/lib.inc
: >"$tmp/t0"; : >"$tmp/t1"; : >"$tmp/t8"
i=0
while [ $i -lt "$RUNS" ]; do
    time_cmd "$B/elm-bake" --force --lights "$LIGHTS" --size "$SIZE" -o "$tmp/vi/" "$SCENE" >>"$tmp/t0"
    time_cmd "$B/elm-bake" --force --camera 0 --lights "$LIGHTS" --size "$SIZE" -o "$tmp/vd1/" "$SCENE" >>"$tmp/t1"
    time_cmd "$B/elm-bake" --force --camera all --lights "$LIGHTS" --size "$SIZE" -o "$tmp/vd8/" "$SCENE" >>"$tmp/t8"
    i=$((i + 1))
done
n8=$(ls "$tmp/vd8" | wc -l)
b0=$(du -sk "$tmp/vi" | awk '{print $1}'); b1=$(du -sk "$tmp/vd1" | awk '{print $1}')
t0=$(median <"$tmp/t0"); t1=$(median <"$tmp/t1"); t8=$(median <"$tmp/t8")
r1=$(awk -v a="$t1" -v b="$t0" 'BEGIN {printf "%.3f", a / b}')
r8=$(awk -v a="$t8" -v b="$t0" 'BEGIN {printf "%.3f", a / b}')
echo "scene,size,runs,view_independent_s,camera0_s,camera_all_s,camera0_ratio,camera_all_ratio,camera_all_maps,vi_kib,camera0_kib" >"$OUT/viewdep.csv"
echo "ToyCar,$SIZE,$RUNS,$t0,$t1,$t8,$r1,$r8,$n8,$b0,$b1" >>"$OUT/viewdep.csv"
{
echo "# elm-bake --camera ($(date -u +%Y-%m-%d), $(nproc) CPUs, median of $RUNS runs)"
echo
echo "ToyCar, 2 lights (Key spot, Fill point), --size $SIZE; each run a whole elm-bake (load, context, upload, render, write)."
echo
echo "| view-independent (s) | --camera 0 (s) | ratio | --camera all, $n8 maps (s) | ratio | files VI / --camera 0 (KiB) |"
echo "|---|---|---|---|---|---|"
echo "| $t0 | $t1 | $r1 | $t8 | $r8 | $b0 / $b1 |"
} >"$OUT/viewdep.md"
echo "bake ToyCar ${SIZE}: view-independent $t0 s, --camera 0 $t1 s (x$r1), --camera all ($n8 maps) $t8 s (x$r8)"
echo "bench: wrote $OUT/viewdep.md and $OUT/viewdep.csv"
