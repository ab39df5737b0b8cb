#!/bin/sh
# make bench: the final pass's two shading paths and several cameras from
# one process, each against elm-ref (the Embree ray-cast reference) in the
# same loop; medians of $RUNS runs (default 5), whole processes, wall time.
#   a) bake + apply of two point lights (tests/bench/room-two-points.json
#      in samples/room.gltf; 1024 x 6144 cube maps) into a 1024x768 image
#      vs elm-ref of the same lights, scene and camera (goal: no slower);
#      a') with elm's shader cache warm; a'') both passes in one process
#      through libelm's job API (elm-speed onepass), the maps in memory;
#      a''') that process's bake and final pass alone, shaders cached;
#   b) ToyCar's 8 cameras (1024 wide) from one bake of its two benchmark
#      lights, one elm-apply --camera all, vs 8 elm-ref runs (goal: >= 10x);
#      b') with elm's shader cache warm;
#   c) elm-apply --shade gpu vs --shade exact on both (a and b use the
#      default: exact on llvmpipe).
# Per-stage medians from -v; the load average beside the figures (the
# machine may be shared). Results: build/bench/shade.md and .csv.
B=${1:-build}
RUNS=${RUNS:-5}
OUT="$B/bench"
mkdir -p "$OUT"
export MESA_SHADER_CACHE_DISABLE=true
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
csv="$OUT/shade.csv"; md="$OUT/shade.md"
ROOM=samples/room.gltf
TWO=tests/bench/room-two-points.json
CAR=${ELM_SHARED:-../shared}/scenes/ToyCar/glTF/ToyCar.gltf
CARL=tests/bench/toycar-lights.json

. tests/bench/lib.inc
now() { date +%s.%N; }
since() { awk -v a="$(now)" -v b="$1" 'BEGIN {printf "%.4f\n", a - b}'; }
run() {  # "$@", stderr appended to $tmp/err; a failure ends the benchmark
    "$@" >/dev/null 2>>"$tmp/err" || { echo "bench_shade: failed: $*" >&2; tail -5 "$tmp/err" >&2; exit 1; }
}
stage() {  # median over the runs of one -v stage, summed per run: stage FILE NAME
    awk -v k="$2" '/^=== run/ { if (n) print s; s = 0; n = 1 }
        { while (match($0, k " [0-9.]+ s")) { split(substr($0, RSTART, RLENGTH), f, " "); s += f[2];
          $0 = substr($0, RSTART + RLENGTH) } } END { if (n) print s }' "$1" | median
}
load() { cut -d' ' -f1-3 /proc/loadavg; }
ratio() { awk -v a="$1" -v b="$2" 'BEGIN {printf "%.2f", a / b}'; }
met() { awk -v v="$1" -v g="$2" 'BEGIN {print (v >= g ? "met" : "missed")}'; }   # met RATIO GOAL
[ "$RUNS" -ge 5 ] 2>/dev/null || echo "bench_shade: RUNS=$RUNS: issue 13 asks for medians of at least 5" >&2

load0=$(load)
echo "figure,elm_s,baseline_s,ratio,goal" >"$csv"

# ---- a) two point lights, 1024 maps, 1024x768 ----
L2="--lights $TWO --light P1 --light P2"
for f in ta_elm ta_ref ta_gpu ta_exact; do : >"$tmp/$f"; done
i=0
while [ $i -lt "$RUNS" ]; do
    : >"$tmp/err"
    t=$(now)
    run "$B/elm-bake" -q $L2 --size 1024 -o "$tmp/two/" --force $ROOM
    run "$B/elm-apply" -v --lights $TWO --size 1024x768 -o "$tmp/a.exr" $ROOM "$tmp/two/P1.exr" "$tmp/two/P2.exr"
    since "$t" >>"$tmp/ta_elm"
    { echo "=== run $i"; cat "$tmp/err"; } >>"$tmp/va_def"
    : >"$tmp/err"
    t=$(now); run "$B/elm-apply" -q --shade exact --lights $TWO --size 1024x768 -o "$tmp/x.exr" $ROOM \
        "$tmp/two/P1.exr" "$tmp/two/P2.exr"; since "$t" >>"$tmp/ta_exact"
    t=$(now); run "$B/elm-apply" -v --shade gpu --lights $TWO --size 1024x768 -o "$tmp/g.exr" $ROOM \
        "$tmp/two/P1.exr" "$tmp/two/P2.exr"; since "$t" >>"$tmp/ta_gpu"
    { echo "=== run $i"; cat "$tmp/err"; } >>"$tmp/va_gpu"
    t=$(now); run "$B/elm-ref" -q $L2 --size 1024x768 -o "$tmp/r.exr" $ROOM; since "$t" >>"$tmp/ta_ref"
    i=$((i + 1))
done
a_elm=$(median <"$tmp/ta_elm"); a_ref=$(median <"$tmp/ta_ref")
a_gpu=$(median <"$tmp/ta_gpu"); a_exact=$(median <"$tmp/ta_exact")
# a') the same with elm's own shader cache, warm (the commands' default
# outside the tests: ~/.cache/elm), in a directory of the bench's own
wc="env -u MESA_SHADER_CACHE_DISABLE ELM_SHADER_CACHE=$tmp/sc"
$wc "$B/elm-bake" -q $L2 --size 1024 -o "$tmp/two/" --force $ROOM 2>/dev/null
$wc "$B/elm-apply" -q --lights $TWO --size 1024x768 -o "$tmp/a.exr" $ROOM "$tmp/two/P1.exr" "$tmp/two/P2.exr" 2>/dev/null
: >"$tmp/ta_warm"; : >"$tmp/vb_bake"
i=0
while [ $i -lt "$RUNS" ]; do
    : >"$tmp/err"
    t=$(now)
    run $wc "$B/elm-bake" -v $L2 --size 1024 -o "$tmp/two/" --force $ROOM
    { echo "=== run $i"; cat "$tmp/err"; } >>"$tmp/vb_bake"
    run $wc "$B/elm-apply" -q --lights $TWO --size 1024x768 -o "$tmp/a.exr" $ROOM "$tmp/two/P1.exr" "$tmp/two/P2.exr"
    since "$t" >>"$tmp/ta_warm"
    i=$((i + 1))
done
a_warm=$(median <"$tmp/ta_warm")
# a'') the same bake and final pass in one process through libelm's job
# API (elm-speed onepass): no map files, no second start-up; the maps stay
# in memory as float (the image equals elm-apply's with exr-float maps);
# with glibc's huge pages, as elm-bake and elm-apply run themselves
hp="env GLIBC_TUNABLES=glibc.malloc.hugetlb=1"
: >"$tmp/ta_one"
i=0
while [ $i -lt "$RUNS" ]; do
    t=$(now); run $hp "$B/elm-speed" onepass $ROOM $TWO "$tmp/one.exr" 1024x768 P1 P2; since "$t" >>"$tmp/ta_one"
    i=$((i + 1))
done
a_one=$(median <"$tmp/ta_one")
# ... and the same with Mesa's shader cache warm: the bake and the final
# pass alone (elm-speed's own bake_s + apply_s: no start-up, no files, no
# compiles), the floor of a) for these maps on this machine
mc="env -u MESA_SHADER_CACHE_DISABLE MESA_SHADER_CACHE_DIR=$tmp/msc GLIBC_TUNABLES=glibc.malloc.hugetlb=1"
$mc "$B/elm-speed" onepass $ROOM $TWO "$tmp/one.exr" 1024x768 P1 P2 >/dev/null 2>&1
: >"$tmp/ta_core"
i=0
while [ $i -lt "$RUNS" ]; do
    $mc "$B/elm-speed" onepass $ROOM $TWO "$tmp/one.exr" 1024x768 P1 P2 >"$tmp/one.out" 2>>"$tmp/err" ||
        { echo "bench_shade: elm-speed onepass failed" >&2; exit 1; }
    awk '$1 == "bake_s" {b = $2} $1 == "apply_s" {a = $2} END {printf "%.4f\n", a + b}' "$tmp/one.out" >>"$tmp/ta_core"
    i=$((i + 1))
done
a_core=$(median <"$tmp/ta_core")
# the default's mask error against the reference (same camera)
"$B/elm-apply" -q --lights $TWO --size 1024x768 --masks "$tmp/em" -o "$tmp/a.exr" $ROOM "$tmp/two/P1.exr" \
    "$tmp/two/P2.exr" && "$B/elm-ref" -q $L2 --size 1024x768 --masks "$tmp/rm" -o "$tmp/r.exr" $ROOM &&
    "$B/elm-compare" "$tmp/r.exr" "$tmp/a.exr" "$tmp/rm/P1.png" "$tmp/em/P1.png" "$tmp/rm/P2.png" "$tmp/em/P2.png" \
        >"$tmp/cmp" 2>&1
mism=$(awk '/mask[01]_mismatch_pct/ {printf "%s%s %%", s, $2; s = ", "}' "$tmp/cmp")
rmse=$(awk '$1 == "rel_rmse" {print $2}' "$tmp/cmp")

# ---- b) ToyCar, 8 cameras from one bake ----
have_car=0; [ -f "$CAR" ] && have_car=1
if [ $have_car = 1 ]; then
    for f in tb_bake tb_apply tb_ref tb_exact tb_gpu; do : >"$tmp/$f"; done
    i=0
    while [ $i -lt "$RUNS" ]; do
        : >"$tmp/err"
        t=$(now); run "$B/elm-bake" -q --lights $CARL -o "$tmp/car/" --force "$CAR"; since "$t" >>"$tmp/tb_bake"
        t=$(now); run "$B/elm-apply" -v --lights $CARL --camera all --size 1024 -o "$tmp/car.exr" "$CAR" \
            "$tmp/car/Key.exr" "$tmp/car/Fill.exr"; since "$t" >>"$tmp/tb_apply"
        { echo "=== run $i"; cat "$tmp/err"; } >>"$tmp/vb_def"
        : >"$tmp/err"
        t=$(now); run "$B/elm-apply" -q --shade exact --lights $CARL --camera all --size 1024 -o "$tmp/carx.exr" \
            "$CAR" "$tmp/car/Key.exr" "$tmp/car/Fill.exr"; since "$t" >>"$tmp/tb_exact"
        t=$(now); run "$B/elm-apply" -v --shade gpu --lights $CARL --camera all --size 1024 -o "$tmp/carg.exr" \
            "$CAR" "$tmp/car/Key.exr" "$tmp/car/Fill.exr"; since "$t" >>"$tmp/tb_gpu"
        { echo "=== run $i"; cat "$tmp/err"; } >>"$tmp/vb_gpu"
        t=$(now)
        for c in 0 1 2 3 4 5 6 7; do
            run "$B/elm-ref" -q --lights $CARL --camera $c --size 1024 -o "$tmp/ref$c.exr" "$CAR"
        done
        since "$t" >>"$tmp/tb_ref"
        i=$((i + 1))
    done
    b_bake=$(median <"$tmp/tb_bake"); b_apply=$(median <"$tmp/tb_apply")
    b_ref=$(median <"$tmp/tb_ref"); b_exact=$(median <"$tmp/tb_exact"); b_gpu=$(median <"$tmp/tb_gpu")
    b_elm=$(awk -v a="$b_bake" -v b="$b_apply" 'BEGIN {printf "%.4f", a + b}')
    # b') the same with elm's shader cache warm (as a')
    $wc "$B/elm-bake" -q --lights $CARL -o "$tmp/car/" --force "$CAR" 2>/dev/null
    $wc "$B/elm-apply" -q --lights $CARL --camera all --size 1024 -o "$tmp/car.exr" "$CAR" "$tmp/car/Key.exr" \
        "$tmp/car/Fill.exr" 2>/dev/null
    : >"$tmp/tb_warm"
    i=0
    while [ $i -lt "$RUNS" ]; do
        t=$(now)
        run $wc "$B/elm-bake" -q --lights $CARL -o "$tmp/car/" --force "$CAR"
        run $wc "$B/elm-apply" -q --lights $CARL --camera all --size 1024 -o "$tmp/car.exr" "$CAR" "$tmp/car/Key.exr" \
            "$tmp/car/Fill.exr"
        since "$t" >>"$tmp/tb_warm"
        i=$((i + 1))
    done
    b_warm=$(median <"$tmp/tb_warm")
fi
load1=$(load)

stages() {  # one line of -v stage medians: stages FILE
    printf "load %s, read maps %s, upload %s, map setup %s, render %s, readback %s, shade %s, write %s" \
        "$(stage "$1" "load:")" "$(stage "$1" "maps:")" "$(stage "$1" "upload:")" "$(stage "$1" "map setup")" \
        "$(stage "$1" "render")" \
        "$(stage "$1" "readback")" "$(stage "$1" "shade")" "$(stage "$1" "write")"
}
{
echo "# Final pass: GPU shading and several cameras ($(date -u +%Y-%m-%d), $(nproc) CPUs, median of $RUNS runs)"
echo
echo "Load average before: $load0; after: $load1 (1, 5, 15 min)."
echo "Whole processes, wall time; Mesa's shader cache off (every run compiles its shaders);"
echo "a) and b) with elm-apply's default shading (on llvmpipe: exact)."
echo
echo "| figure | elm (s) | baseline (s) | ratio baseline/elm | goal | |"
echo "|---|---|---|---|---|---|"
echo "| a) bake + apply, 2 point lights (1024 cubes), room, 1024x768 vs elm-ref | $a_elm | $a_ref | $(ratio "$a_ref" "$a_elm") | >= 1 | $(met "$(ratio "$a_ref" "$a_elm")" 1) |"
echo "| a') the same, elm's shader cache warm (its default outside tests) | $a_warm | $a_ref | $(ratio "$a_ref" "$a_warm") | >= 1 | $(met "$(ratio "$a_ref" "$a_warm")" 1) |"
echo "| a'') the same bake and final pass in one process (libelm's job API, elm-speed onepass: no map files) | $a_one | $a_ref | $(ratio "$a_ref" "$a_one") | | |"
echo "| a''') their compute alone: bake + final pass in that process, shaders cached (no start-up, files, compiles) | $a_core | $a_ref | $(ratio "$a_ref" "$a_core") | | |"
[ $have_car = 1 ] && {
echo "| b) ToyCar: 1 bake + elm-apply --camera all (8 x 1024 wide) vs 8 elm-ref runs | $b_elm | $b_ref | $(ratio "$b_ref" "$b_elm") | >= 10 | $(met "$(ratio "$b_ref" "$b_elm")" 10) |"
echo "| b') the same bake + apply, elm's shader cache warm | $b_warm | $b_ref | $(ratio "$b_ref" "$b_warm") | >= 10 | $(met "$(ratio "$b_ref" "$b_warm")" 10) |"
echo "| b) the same, elm-apply --camera all alone (bake not counted) | $b_apply | $b_ref | $(ratio "$b_ref" "$b_apply") | | |"
}
echo "| c) elm-apply --shade gpu vs --shade exact, a)'s maps and image | $a_gpu | $a_exact | $(ratio "$a_exact" "$a_gpu") | | |"
[ $have_car = 1 ] &&
echo "| c) the same, ToyCar --camera all | $b_gpu | $b_exact | $(ratio "$b_exact" "$b_gpu") | | |"
echo
echo "a) the default's masks against elm-ref's: mismatch $mism of receivers (P1, P2); radiance rel. RMSE $rmse."
echo
echo "Where elm-apply's time goes (-v, medians, seconds; render/readback/shade summed over cameras):"
echo
echo "- a') the bake (two lights, -v, medians): render $(stage "$tmp/vb_bake" "render") s, readback $(stage "$tmp/vb_bake" "readback") s, write $(stage "$tmp/vb_bake" "write") s, start-up (exec to main) $(stage "$tmp/vb_bake" "start-up"), in all $(stage "$tmp/vb_bake" "time:"); the apply:"
echo "- a) default: $(stages "$tmp/va_def")"
echo "- a) --shade gpu: $(stages "$tmp/va_gpu")"
[ $have_car = 1 ] && {
echo "- b) default: $(stages "$tmp/vb_def")"
echo "- b) --shade gpu: $(stages "$tmp/vb_gpu")"
}
} >"$md"
{
echo "a_bake_apply_vs_ref,$a_elm,$a_ref,$(ratio "$a_ref" "$a_elm"),1"
echo "a_bake_apply_warm_cache_vs_ref,$a_warm,$a_ref,$(ratio "$a_ref" "$a_warm"),1"
echo "a_onepass_vs_ref,$a_one,$a_ref,$(ratio "$a_ref" "$a_one"),"
echo "a_compute_alone_vs_ref,$a_core,$a_ref,$(ratio "$a_ref" "$a_core"),"
[ $have_car = 1 ] && echo "b_toycar_8cams_vs_8ref,$b_elm,$b_ref,$(ratio "$b_ref" "$b_elm"),10"
[ $have_car = 1 ] && echo "b_toycar_8cams_warm_cache_vs_8ref,$b_warm,$b_ref,$(ratio "$b_ref" "$b_warm"),10"
[ $have_car = 1 ] && echo "b_toycar_apply_only_vs_8ref,$b_apply,$b_ref,$(ratio "$b_ref" "$b_apply"),"
echo "c_gpu_vs_exact_room,$a_gpu,$a_exact,$(ratio "$a_exact" "$a_gpu"),"
[ $have_car = 1 ] && echo "c_gpu_vs_exact_toycar,$b_gpu,$b_exact,$(ratio "$b_exact" "$b_gpu"),"
} >>"$csv"
cat "$md"
