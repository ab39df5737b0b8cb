#!/bin/sh
# make bench: elm-bake run time per scene and resolution.
# Each point is the median of $RUNS runs (default 5). The baseline, measured
# in the same run, is `elm-bake --list-lights` on the same scene (load and
# validate only): the ratio shows what the bake adds on top of loading.
# Per-stage medians come from -v. Results: build/bench/bake.md and .csv.
B=${1:-build}
BAKE="$B/elm-bake"
RUNS=${RUNS:-5}
SHARED=${ELM_SHARED:-../shared}
OUT="$B/bench"
mkdir -p "$OUT"
export MESA_SHADER_CACHE_DISABLE=true
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
csv="$OUT/bake.csv"; md="$OUT/bake.md"
echo "scene,lights,size,format,median_s,baseline_s,ratio,render_s,readback_s,encode_s,write_s,bytes" >"$csv"
{
echo "# elm-bake benchmark ($(date -u +%Y-%m-%d), $(nproc) CPUs, median of $RUNS runs)"
echo
echo "| scene | lights | size | format | bake (s) | load-only baseline (s) | ratio | render | readback | encode | write | output bytes |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
} >"$md"

median() { sort -g | awk '{a[NR]=$1} END {if (NR%2) print a[(NR+1)/2]; else print (a[NR/2]+a[NR/2+1])/2}'; }

# time_cmd: prints wall seconds of one run of "$@"
time_cmd() {
    s=$(date +%s.%N); "$@" >/dev/null 2>"$tmp/err"; rc=$?; e=$(date +%s.%N)
    [ $rc -eq 0 ] || { echo "bench: failed: $*" >&2; cat "$tmp/err" >&2; exit 1; }
    awk -v a="$e" -v b="$s" 'BEGIN {printf "%.4f\n", a - b}'
}

stage() {  # sum of a stage over the lights in one -v log
    grep -oE "$1 [0-9.]+ s" "$2" | awk '{s+=$2} END {printf "%.4f", s}'
}

point() {  # name scene lightsopt size format
    name=$1; scene=$2; lopt=$3; size=$4; fmt=$5
    : >"$tmp/t"; : >"$tmp/b"; : >"$tmp/r"; : >"$tmp/rb"; : >"$tmp/en"; : >"$tmp/w"
    i=0
    while [ $i -lt "$RUNS" ]; do
        rm -rf "$tmp/o"
        time_cmd "$BAKE" $lopt --list-lights "$scene" >>"$tmp/b"
        time_cmd "$BAKE" $lopt -v --size "$size" --format "$fmt" -o "$tmp/o/" "$scene" >>"$tmp/t"
        stage render "$tmp/err" >>"$tmp/r"; echo >>"$tmp/r"
        stage readback "$tmp/err" >>"$tmp/rb"; echo >>"$tmp/rb"
        stage encode "$tmp/err" >>"$tmp/en"; echo >>"$tmp/en"
        stage write "$tmp/err" >>"$tmp/w"; echo >>"$tmp/w"
        i=$((i + 1))
    done
    t=$(median <"$tmp/t"); b=$(median <"$tmp/b")
    r=$(median <"$tmp/r"); rb=$(median <"$tmp/rb"); en=$(median <"$tmp/en"); w=$(median <"$tmp/w")
    bytes=$(cat "$tmp"/o/* | wc -c)
    n=$(ls "$tmp/o" | wc -l)
    ratio=$(awk -v a="$t" -v b="$b" 'BEGIN {printf "%.4f", a / b}')
    printf "%s,%s,%s,%s,%.4f,%.4f,%.2f,%s,%s,%s,%s,%s\n" "$name" "$n" "$size" "$fmt" "$t" "$b" "$ratio" "$r" "$rb" "$en" "$w" "$bytes" >>"$csv"
    printf "| %s | %s | %s | %s | %.3f | %.3f | %.2f | %s | %s | %s | %s | %s |\n" "$name" "$n" "$size" "$fmt" "$t" "$b" "$ratio" "$r" "$rb" "$en" "$w" "$bytes" >>"$md"
    printf "%-10s %2s lights %5s %-9s bake %.3f s  baseline %.3f s  ratio %.2f  (render %s readback %s encode %s write %s)\n" \
        "$name" "$n" "$size" "$fmt" "$t" "$b" "$ratio" "$r" "$rb" "$en" "$w"
}

for size in 512 1024 2048 4096; do
    point room samples/room.gltf "" $size exr
done
point room samples/room.gltf "" 1024 exr-float
point room samples/room.gltf "" 1024 png16
point room samples/room.gltf "" 1024 png8
if [ -f "$SHARED/scenes/INDEX.md" ]; then
    for size in 1024 2048; do
        point toycar "$SHARED/scenes/ToyCar/glTF/ToyCar.gltf" "--lights tests/bench/toycar-lights.json" $size exr
        point spheres "$SHARED/scenes/MetalRoughSpheresNoTextures/glTF-Binary/MetalRoughSpheresNoTextures.glb" \
            "--lights tests/bench/spheres-lights.json" $size exr
    done
else
    echo "bench: SKIPPED third-party scenes: $SHARED/scenes not found" | tee -a "$md"
fi
echo "bench: wrote $md and $csv"
