#!/bin/sh
# make bench: elm-apply run time for a 1024x1024 camera image of the sample
# room lit by 1, 2 and 8 ELMs (1024^2 maps; point lights are 1024 x 6144
# cubes), next to the elm-bake time of the same maps. Each point is the
# median of $RUNS runs (default 5); per-stage medians come from -v.
# Results: build/bench/apply.md and .csv.
B=${1:-build}
BAKE="$B/elm-bake"
APPLY="$B/elm-apply"
RUNS=${RUNS:-5}
OUT="$B/bench"
mkdir -p "$OUT"
export MESA_SHADER_CACHE_DISABLE=true
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
csv="$OUT/apply.csv"; md="$OUT/apply.md"
SCENE=samples/room.gltf

# Six more lights for the 8-map point: three spots, three points.
cat >"$tmp/lights.json" <<'EOF'
{ "lights": [
  { "name": "S2", "type": "spot", "position": [-2, 2.8, 1.5], "target": [-1, 0, -1], "intensity": 30,
    "spot": { "outerConeAngle": 0.6 } },
  { "name": "S3", "type": "spot", "position": [2, 2.8, 1.5], "target": [1, 0, -1], "intensity": 30,
    "spot": { "outerConeAngle": 0.6 } },
  { "name": "S4", "type": "spot", "position": [0, 2.9, -2], "target": [0, 0, 0], "intensity": 30,
    "spot": { "outerConeAngle": 0.8 } },
  { "name": "P2", "type": "point", "position": [1.8, 2.2, -1.5], "intensity": 4 },
  { "name": "P3", "type": "point", "position": [-1.8, 1.2, -2.2], "intensity": 4 },
  { "name": "P4", "type": "point", "position": [0.5, 0.8, 2.0], "intensity": 4 }
] }
EOF
LIGHTS1="Spot"
LIGHTS2="Spot Bulb"
LIGHTS8="Spot Bulb S2 S3 S4 P2 P3 P4"

. tests/bench/lib.inc

time_cmd() {  # prints wall seconds of one run of "$@"; stderr kept in $tmp/err
    s=$(date +%s.%N); "$@" >/dev/null 2>"$tmp/err"; rc=$?; e=$(date +%s.%N)
    [ $rc -eq 0 ] || { echo "bench: failed: $*" >&2; cat "$tmp/err" >&2; exit 1; }
    awk -v a="$e" -v b="$s" 'BEGIN {printf "%.4f\n", a - b}'
}

stage() {  # one stage's seconds from elm-apply -v
    grep -oE "$1 [0-9.]+ s" "$2" | awk '{s+=$2} END {printf "%.4f", s}'
}

echo "maps,filter,format,apply_median_s,bake_median_s,load_s,read_s,render_s,shade_s,write_s" >"$csv"
{
echo "# elm-apply benchmark ($(date -u +%Y-%m-%d), $(nproc) CPUs, median of $RUNS runs)"
echo
echo "Camera image 1024x1024 of samples/room.gltf; maps 1024^2 (point lights: 1024 x 6144 cube maps)."
echo "bake = elm-bake of the same maps (one run for all of them), for comparison."
echo
echo "| maps | filter | output | apply (s) | bake (s) | load | read maps | render | shade | write |"
echo "|---|---|---|---|---|---|---|---|---|---|"
} >"$md"

for n in 1 2 8; do
    eval names=\$LIGHTS$n
    sel=""; maps=""
    for l in $names; do sel="$sel --light $l"; maps="$maps $tmp/maps/$l.exr"; done
    : >"$tmp/bt"
    i=0
    while [ $i -lt "$RUNS" ]; do
        rm -rf "$tmp/maps"
        time_cmd "$BAKE" --lights "$tmp/lights.json" $sel --size 1024 -o "$tmp/maps/" "$SCENE" >>"$tmp/bt"
        i=$((i + 1))
    done
    bt=$(median <"$tmp/bt")
    for filter in pcf:0 pcf:1 nearest; do
        for fmt in exr png; do
            : >"$tmp/t"; : >"$tmp/l"; : >"$tmp/r"; : >"$tmp/rn"; : >"$tmp/sh"; : >"$tmp/w"
            i=0
            while [ $i -lt "$RUNS" ]; do
                time_cmd "$APPLY" -v --lights "$tmp/lights.json" --size 1024x1024 --filter $filter \
                    -o "$tmp/frame.$fmt" "$SCENE" $maps >>"$tmp/t"
                stage "load:" "$tmp/err" >>"$tmp/l"; echo >>"$tmp/l"
                grep -oE "read [0-9]+ maps?: [0-9.]+ s" "$tmp/err" | awk '{printf "%s\n", $(NF-1)}' >>"$tmp/r"
                stage "render" "$tmp/err" >>"$tmp/rn"; echo >>"$tmp/rn"
                stage "shade" "$tmp/err" >>"$tmp/sh"; echo >>"$tmp/sh"
                stage "write" "$tmp/err" >>"$tmp/w"; echo >>"$tmp/w"
                i=$((i + 1))
            done
            t=$(median <"$tmp/t"); l=$(median <"$tmp/l"); r=$(median <"$tmp/r")
            rn=$(median <"$tmp/rn"); sh=$(median <"$tmp/sh"); w=$(median <"$tmp/w")
            printf "%s,%s,%s,%.4f,%.4f,%s,%s,%s,%s,%s\n" "$n" "$filter" "$fmt" "$t" "$bt" "$l" "$r" "$rn" "$sh" "$w" >>"$csv"
            printf "| %s | %s | %s | %.3f | %.3f | %s | %s | %s | %s | %s |\n" "$n" "$filter" "$fmt" "$t" "$bt" "$l" "$r" "$rn" "$sh" "$w" >>"$md"
            printf "apply %s map%s %-7s %-3s  %.3f s   (bake of the same maps %.3f s; load %s read %s render %s shade %s write %s)\n" \
                "$n" "$([ "$n" -eq 1 ] && echo " " || echo s)" "$filter" "$fmt" "$t" "$bt" "$l" "$r" "$rn" "$sh" "$w"
        done
    done
done
echo "bench: wrote $md and $csv"
