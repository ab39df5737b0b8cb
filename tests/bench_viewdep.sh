#!/bin/sh
# make bench: what a camera-aware bake costs. ToyCar (109k triangles, the
# two benchmark lights, --size $SIZE): wall time of elm-bake without a
# camera (view-independent, Lambert), with --camera 0 (one view-dependent
# map per light: the glTF BRDF variant, two more render targets and
# layers) and with --camera all (its 8 cameras: 16 maps), run alternately
# in the same loop, medians of $RUNS runs (default 5), and the ratios
# against the view-independent bake. Then the several-camera sharing: the
# same --camera all with ELM_SHARE_VIEWS=0 (every camera renders its
# light's view-independent part again, in the same process) and the 8
# cameras baked from scratch (8 separate elm-bake --camera I runs, one
# measurement their sum), against --camera all. Results:
# build/bench/viewdep.md and .csv. Needs ../shared/scenes.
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
: >"$tmp/t0"; : >"$tmp/t1"; : >"$tmp/t8"; : >"$tmp/tns"; : >"$tmp/tsep"
ncam=$(grep -o '"camera" *:' "$SCENE" | wc -l)
i=0
while [ $i -lt "$RUNS" ]; do
    time_cmd "$B/elm-bake" --force --lights "$LIGHTS" --size "$SIZE" -o "$tmp/vi/" "$SCENE" >>"$tmp/t0"
    time_cmd "$B/elm-bake" --force --camera 0 --lights "$LIGHTS" --size "$SIZE" -o "$tmp/vd1/" "$SCENE" >>"$tmp/t1"
    time_cmd "$B/elm-bake" --force --camera all --lights "$LIGHTS" --size "$SIZE" -o "$tmp/vd8/" "$SCENE" >>"$tmp/t8"
    time_cmd env ELM_SHARE_VIEWS=0 "$B/elm-bake" --force --camera all --lights "$LIGHTS" --size "$SIZE" \
        -o "$tmp/ns8/" "$SCENE" >>"$tmp/tns"
    sep=0; c=0
    while [ $c -lt "$ncam" ]; do
        t=$(time_cmd "$B/elm-bake" --force --camera $c --lights "$LIGHTS" --size "$SIZE" -o "$tmp/sep$c/" "$SCENE")
        sep=$(awk -v a="$sep" -v b="$t" 'BEGIN {printf "%.4f", a + b}')
        c=$((c + 1))
    done
    echo "$sep" >>"$tmp/tsep"
    i=$((i + 1))
done
# the shared bake's maps are those of each camera alone, byte for byte
same=1
for f in "$tmp"/vd8/*.exr; do cmp -s "$f" "$tmp/ns8/$(basename "$f")" || same=0; done
c=0
while [ $c -lt "$ncam" ]; do
    for f in "$tmp/sep$c"/*.exr; do
        name=$(exrheader "$f" 2>/dev/null | sed -n 's/^elm:cameraName (type string): "\(.*\)"$/\1/p')
        g=$(ls "$tmp/vd8" | grep -F "$(basename "$f" .exr)." | grep -F ".$name.exr" | head -1)
        cmp -s "$f" "$tmp/vd8/$g" || same=0
    done
    c=$((c + 1))
done
n8=$(ls "$tmp/vd8" | wc -l)
b0=$(du -sk "$tmp/vi" | awk '{print $1}'); b1=$(du -sk "$tmp/vd1" | awk '{print $1}')
t0=$(median <"$tmp/t0"); t1=$(median <"$tmp/t1"); t8=$(median <"$tmp/t8")
r1=$(awk -v a="$t1" -v b="$t0" 'BEGIN {printf "%.3f", a / b}')
r8=$(awk -v a="$t8" -v b="$t0" 'BEGIN {printf "%.3f", a / b}')
tns=$(median <"$tmp/tns"); tsep=$(median <"$tmp/tsep")
rns=$(awk -v a="$tns" -v b="$t8" 'BEGIN {printf "%.3f", a / b}')
rsep=$(awk -v a="$tsep" -v b="$t8" 'BEGIN {printf "%.3f", a / b}')
identical=$([ $same -eq 1 ] && echo yes || echo NO)
echo "scene,size,runs,view_independent_s,camera0_s,camera_all_s,camera0_ratio,camera_all_ratio,camera_all_maps,vi_kib,camera0_kib,camera_all_unshared_s,cameras_separately_s,unshared_over_shared,separately_over_shared,byte_identical" >"$OUT/viewdep.csv"
echo "ToyCar,$SIZE,$RUNS,$t0,$t1,$t8,$r1,$r8,$n8,$b0,$b1,$tns,$tsep,$rns,$rsep,$identical" >>"$OUT/viewdep.csv"
{
echo "# elm-bake --camera ($(date -u +%Y-%m-%d), $(nproc) CPUs, median of $RUNS runs)"
echo
echo "ToyCar, 2 lights (Key spot, Fill point), --size $SIZE; each run a whole elm-bake (load, context, upload, render, write)."
echo
echo "| view-independent (s) | --camera 0 (s) | ratio | --camera all, $n8 maps (s) | ratio | files VI / --camera 0 (KiB) |"
echo "|---|---|---|---|---|---|"
echo "| $t0 | $t1 | $r1 | $t8 | $r8 | $b0 / $b1 |"
echo
echo "Several cameras ($ncam): --camera all renders each light's view-independent part (shadow channel, incident"
echo "layer, light-space G-buffer) once and the view pass per camera; against the same run with ELM_SHARE_VIEWS=0"
echo "(rendered again per camera) and against $ncam separate elm-bake --camera I runs (from scratch, their sum)."
echo
echo "| --camera all (s) | ELM_SHARE_VIEWS=0 (s) | ratio | $ncam separate runs (s) | ratio | maps byte-identical |"
echo "|---|---|---|---|---|---|"
echo "| $t8 | $tns | $rns | $tsep | $rsep | $identical |"
} >"$OUT/viewdep.md"
echo "bake ToyCar ${SIZE}: view-independent $t0 s, --camera 0 $t1 s (x$r1), --camera all ($n8 maps) $t8 s (x$r8)"
echo "bake ToyCar ${SIZE}, $ncam cameras: --camera all $t8 s, unshared (ELM_SHARE_VIEWS=0) $tns s (x$rns), $ncam separate runs $tsep s (x$rsep); byte-identical: $identical"
[ $same -eq 1 ] || { echo "bench_viewdep: the shared maps differ from those baked alone" >&2; exit 1; }
echo "bench: wrote $OUT/viewdep.md and $OUT/viewdep.csv"
