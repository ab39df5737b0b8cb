#!/bin/sh
# make bench: the speed goals of issue 13, each a median of $RUNS runs
# (default 5) against a baseline measured in the same run:
#   readback + write per million texels at 4096^2 (exr-float and exr, at
#     their default compression and with --compression none), beside the
#     machine's memcpy rate                       goal <= 10 ms each
#   a textured bake's start-up / an untextured one's (BoxTextured vs Box)
#                                                 goal <= 1.3x
#   a Box bake at 256^2 / a bare OSMesa process   goal <= 2x
#     (shader cache off, and warm in a cache of the bench's own)
#   the same bake through --gl osmesa and --gl egl, whole process and its
#     start-up (exec to main + context, from -v), beside bare OSMesa and
#     bare EGL processes (the default back end is chosen from this)
#   1M triangles into a 2048^2 map, whole process goal < 1 s
#   EXR encode and decode, 2 threads / 1 thread   goal >= 1.7x
# Wall and CPU (user + sys) seconds; the load average before and after,
# since the machine may be shared; a closing table puts each figure beside
# its goal (met / missed). Results: build/bench/speed.md. `make
# bench-goals` runs this and bench_shade.sh (the two-light and ToyCar
# figures) alone.
B=${1:-build}
BAKE="$B/elm-bake"
RUNS=${RUNS:-5}
SHARED=${ELM_SHARED:-../shared}
OUT="$B/bench"
mkdir -p "$OUT"
export MESA_SHADER_CACHE_DISABLE=true
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
md="$OUT/speed.md"
. tests/bench/lib.inc

# run1 FILE CMD...: appends "wall cpu" of one run of CMD to FILE; stderr in $tmp/err
run1() {
    f=$1; shift
    s=$(date +%s.%N)
    if [ -x /usr/bin/time ]; then
        /usr/bin/time -f "%U %S" -o "$tmp/cpu" "$@" >/dev/null 2>"$tmp/err"; rc=$?
    else
        "$@" >/dev/null 2>"$tmp/err"; rc=$?; echo "0 0" >"$tmp/cpu"
    fi
    e=$(date +%s.%N)
    [ $rc -eq 0 ] || { echo "bench: failed: $*" >&2; cat "$tmp/err" >&2; exit 1; }
    awk -v a="$e" -v b="$s" '{printf "%.4f %.4f\n", a - b, $1 + $2}' "$tmp/cpu" >>"$f"
}
# med FILE COLUMN
med() { awk -v c="$2" '{print $c}' "$1" | median; }
# times NAME CMD...: RUNS runs, sets $W and $C to the median wall and CPU
timed() {
    name=$1; shift
    : >"$tmp/$name"
    i=0
    while [ $i -lt "$RUNS" ]; do rm -rf "$tmp/o"; run1 "$tmp/$name" "$@"; i=$((i + 1)); done
    W=$(med "$tmp/$name" 1); C=$(med "$tmp/$name" 2)
}
ratio() { awk -v a="$1" -v b="$2" 'BEGIN {printf "%.2f", a / b}'; }
say() { echo "$*"; echo "$*" >>"$md"; }
# goal FIGURE VALUE OP LIMIT UNIT: one row of the closing table (OP: le, lt, ge)
goal() {
    met=$(awk -v v="$2" -v l="$4" -v op="$3" 'BEGIN {m = op == "le" ? v <= l : op == "lt" ? v < l : v >= l;
        print m ? "met" : "missed"}')
    sym=$(case $3 in le) echo "<=";; lt) echo "<";; ge) echo ">=";; esac)
    echo "| $1 | $2$5 | $sym $4$5 | $met |" >>"$tmp/goals"
}
[ "$RUNS" -ge 5 ] 2>/dev/null || echo "bench_speed: RUNS=$RUNS: issue 13 asks for medians of at least 5" >&2
: >"$tmp/goals"

: >"$md"
say "# elm speed goals ($(date -u +%Y-%m-%dT%H:%MZ), $(nproc) CPUs, median of $RUNS runs)"
say ""
say "load before: $(uptime | sed 's/.*load average/load average/')"
"$B/elm-speed" memcpy >"$tmp/memcpy"
mc=$(awk '/per_mtexel/ {print $2}' "$tmp/memcpy")
say "memcpy: $(awk '/gb_s/ {print $2}' "$tmp/memcpy") GB/s = $mc ms per million RGBA32F texels"
say ""

# 1. readback + write per million texels at 4096^2, at each format's
# default compression and with --compression none (what the write costs
# without a codec: the goal's scale)
for v in exr-float exr "exr-float none" "exr none"; do
    set -- $v; fmt=$1; comp=${2:-}
    : >"$tmp/rb"; : >"$tmp/wr"; : >"$tmp/all"
    i=0
    while [ $i -lt "$RUNS" ]; do
        rm -rf "$tmp/o"
        run1 "$tmp/all" "$BAKE" -v --light Spot --size 4096 --format $fmt ${comp:+--compression $comp} \
            -o "$tmp/o/" samples/room.gltf
        grep -oE "readback [0-9.]+ s" "$tmp/err" | awk '{print $2}' >>"$tmp/rb"
        grep -oE "write [0-9.]+ s" "$tmp/err" | awk '{print $2}' >>"$tmp/wr"
        i=$((i + 1))
    done
    rb=$(median <"$tmp/rb"); wr=$(median <"$tmp/wr")
    rbm=$(awk -v t="$rb" 'BEGIN {printf "%.1f", t * 1e3 / 16.777216}')
    wrm=$(awk -v t="$wr" 'BEGIN {printf "%.1f", t * 1e3 / 16.777216}')
    label="$fmt${comp:+ --compression $comp}"
    say "4096^2 $label: readback $rbm ms/Mtexel, write $wrm ms/Mtexel (goal <= 10 each; memcpy $mc ms/Mtexel);" \
        "whole bake $(med "$tmp/all" 1) s wall, $(med "$tmp/all" 2) s CPU; file $(wc -c <"$tmp/o/Spot.exr") bytes"
    goal "readback per Mtexel, 4096^2 $label (memcpy: $mc ms)" "$rbm" le 10 " ms"
    goal "write per Mtexel, 4096^2 $label (memcpy: $mc ms)" "$wrm" le 10 " ms"
done

# 2.-4. start-up: Box, BoxTextured, bare OSMesa
if [ -f "$SHARED/scenes/Box/glTF/Box.gltf" ]; then
    cat >"$tmp/box-lights.json" <<'EOJ'
{ "lights": [ { "name": "Sun", "type": "directional", "intensity": 3, "direction": [0.3, -1, -0.5] } ] }
EOJ
    box="$SHARED/scenes/Box/glTF/Box.gltf"; boxt="$SHARED/scenes/BoxTextured/glTF/BoxTextured.gltf"
    timed bare "$B/bare-osmesa"; bw=$W; bc=$C
    timed box "$BAKE" --lights "$tmp/box-lights.json" --size 256 -o "$tmp/o/" "$box"; xw=$W; xc=$C
    timed boxt "$BAKE" --lights "$tmp/box-lights.json" --size 256 -o "$tmp/o/" "$boxt"; tw=$W; tc=$C
    say "bare OSMesa process: $bw s wall, $bc s CPU"
    say "Box 256^2 bake (shader cache off): $xw s wall, $xc s CPU: $(ratio "$xw" "$bw")x bare (goal <= 2x)"
    say "BoxTextured 256^2 (shader cache off): $tw s wall, $tc s CPU: $(ratio "$tw" "$xw")x Box (goal <= 1.3x)"
    goal "full Box bake at 256 / bare OSMesa process (shader cache off)" "$(ratio "$xw" "$bw")" le 2 x
    goal "textured (BoxTextured) / untextured (Box) bake start-up (shader cache off)" "$(ratio "$tw" "$xw")" le 1.3 x
    (
        unset MESA_SHADER_CACHE_DISABLE
        export ELM_SHADER_CACHE="$tmp/cache"
        "$BAKE" --lights "$tmp/box-lights.json" --size 256 -o "$tmp/o/" "$box" 2>/dev/null
        "$BAKE" --lights "$tmp/box-lights.json" --size 256 -o "$tmp/o/" "$boxt" 2>/dev/null
        timed box "$BAKE" --lights "$tmp/box-lights.json" --size 256 -o "$tmp/o/" "$box"
        say "Box 256^2 bake (shader cache warm): $W s wall, $C s CPU: $(ratio "$W" "$bw")x bare (goal <= 2x)"
        goal "full Box bake at 256 / bare OSMesa process (shader cache warm)" "$(ratio "$W" "$bw")" le 2 x
        xw=$W
        timed boxt "$BAKE" --lights "$tmp/box-lights.json" --size 256 -o "$tmp/o/" "$boxt"
        say "BoxTextured 256^2 (shader cache warm): $W s wall, $C s CPU: $(ratio "$W" "$xw")x Box (goal <= 1.3x)"
        goal "textured / untextured bake start-up (shader cache warm)" "$(ratio "$W" "$xw")" le 1.3 x
    )
    # 4b. the GL back ends: OSMesa and EGL, whole process and start-up
    if "$B/bare-egl" 2>/dev/null; then
        timed bare_egl "$B/bare-egl"; ew=$W; ec=$C
        say "bare EGL process: $ew s wall, $ec s CPU: $(ratio "$ew" "$bw")x bare OSMesa"
        for gl in osmesa egl; do
            : >"$tmp/su"; : >"$tmp/whole"
            i=0
            while [ $i -lt "$RUNS" ]; do
                rm -rf "$tmp/o"
                run1 "$tmp/whole" "$BAKE" -v --gl $gl --lights "$tmp/box-lights.json" --size 256 -o "$tmp/o/" "$box"
                sed -n 's/.* start-up \([0-9.]*\) s (exec to main) + load [0-9.]* s + context \([0-9.]*\) s.*/\1 \2/p' \
                    "$tmp/err" >>"$tmp/su"
                i=$((i + 1))
            done
            gw=$(med "$tmp/whole" 1); gc=$(med "$tmp/whole" 2)
            su=$(awk '{print $1 + $2}' "$tmp/su" | median); cx=$(med "$tmp/su" 2)
            say "Box 256^2 bake --gl $gl (shader cache off): $gw s wall, $gc s CPU: $(ratio "$gw" "$bw")x bare OSMesa" \
                "(goal <= 2x); start-up + context $su s (context $cx s)"
            eval "w_$gl=\$gw"
        done
        say "EGL / OSMesa, whole Box bake: $(ratio "$w_egl" "$w_osmesa")x"
    else
        say "bench: SKIPPED the EGL points: bare-egl has no EGL context here"
    fi
    # 5. 1M triangles into 2048^2
    sph="$SHARED/scenes/MetalRoughSpheresNoTextures/glTF-Binary/MetalRoughSpheresNoTextures.glb"
    timed sph "$BAKE" --lights tests/bench/spheres-lights.json --light Sun --size 2048 -o "$tmp/o/" "$sph"
    say "1M triangles (MetalRoughSpheresNoTextures, Sun) into 2048^2: $W s wall, $C s CPU (goal < 1 s)"
    goal "1M triangles into a 2048^2 map, whole process" "$W" lt 1 " s"
else
    say "bench: SKIPPED the scene points: $SHARED/scenes not found"
fi

# 6. EXR encode / decode on 1 and 2 threads (a 2048^2 map of the room)
rm -rf "$tmp/o"
"$BAKE" --light Spot --size 2048 --format exr-float -o "$tmp/o/" samples/room.gltf 2>/dev/null
TMPDIR="$tmp" "$B/elm-speed" exr "$tmp/o/Spot.exr" "$RUNS" >"$tmp/exr" || exit 1
for fmt in exr exr-float; do
    say "EXR $fmt 2048^2: encode 1 thread $(awk "/encode_${fmt}_threads1_wall/ {print \$2}" "$tmp/exr") s," \
        "2 threads $(awk "/encode_${fmt}_threads2_wall/ {print \$2}" "$tmp/exr") s:" \
        "$(awk "/encode_${fmt}_speedup/ {print \$2}" "$tmp/exr")x; decode 1 thread" \
        "$(awk "/decode_${fmt}_threads1_wall/ {print \$2}" "$tmp/exr") s, 2 threads" \
        "$(awk "/decode_${fmt}_threads2_wall/ {print \$2}" "$tmp/exr") s:" \
        "$(awk "/decode_${fmt}_speedup/ {print \$2}" "$tmp/exr")x (goal >= 1.7x each)"
    goal "EXR encode, 2 threads vs 1, $fmt 2048^2" "$(awk "/encode_${fmt}_speedup/ {print \$2}" "$tmp/exr")" ge 1.7 x
    goal "EXR decode, 2 threads vs 1, $fmt 2048^2" "$(awk "/decode_${fmt}_speedup/ {print \$2}" "$tmp/exr")" ge 1.7 x
done
say ""
say "load after: $(uptime | sed 's/.*load average/load average/')"
say ""
say "Issue 13's figures against their goals (medians of $RUNS, ratios within this run; the two-light and"
say "ToyCar figures are bench_shade.sh's, build/bench/shade.md):"
say ""
say "| figure | measured | goal | |"
say "|---|---|---|---|"
while IFS= read -r row; do say "$row"; done <"$tmp/goals"
echo "bench: wrote $md"
