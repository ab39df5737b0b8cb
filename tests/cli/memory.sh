# --limit memory-bytes holds the whole run, llvmpipe's copies included
# (formats/formats.h elm_memory_*, elm-bake(1) and elm-apply(1) LIMITS):
# over generated scenes of growing triangle count, texture size and map
# size, a bake and an apply with the budget at exactly what elm estimates
# they need succeed with a peak RSS within the budget plus the stated
# process base (256 MiB), and one byte less is refused with exit 6, a
# message naming the need and the budget, and an untouched output folder.
. tests/cli/lib.inc
APPLY="$B/elm-apply"
BASE_KB=$((256 * 1024))
if ! command -v python3 >/dev/null 2>&1; then
    echo "SKIPPED: python3 not found: tests/faults/memscene.py did not run" >&2
    [ -n "$CI" ] && bad "python3 is required in CI"
    summary memory
    exit
fi
if ldd "$BAKE" 2>/dev/null | grep -q libasan; then
    # ASan's shadow memory and quarantine are no part of the budget
    echo "SKIPPED: AddressSanitizer build: peak RSS is not elm's" >&2
    summary memory
    exit
fi
G=$T/g
mkdir -p "$G"
for s in "g100:--grid 100" "g500:--grid 500" "t2048:--tex 2048 --mips" "p1:--point"; do
    python3 tests/faults/memscene.py "$G/${s%%:*}.gltf" ${s#*:} || bad "memscene.py ${s#*:} failed"
done

# rss CMD...: runs CMD (stderr to $T/err); sets last_rc and peak_kb
rss() {
    python3 -c 'import resource, subprocess, sys
with open(sys.argv[1], "wb") as err:
    rc = subprocess.run(sys.argv[2:], stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=err).returncode
print(rc, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)' "$T/err" "$@" >"$T/m"
    read -r last_rc peak_kb <"$T/m"
}
# the estimate in the refusal of $T/err, if any
refused_need() {
    sed -n "s/.*needs\\{0,1\\} \\([0-9][0-9]*\\) bytes[^0-9]*over the memory budget.*/\\1/p" "$T/err" | tail -n 1
}
# [MAP_EST=BYTES] budget NAME OUTDIR PROG ARGS...: elm's estimate for the run, read from the
# refusals of smaller budgets (the scene, then the maps, then the image are
# checked in turn: a budget at one stage's need is refused by the next),
# then the run at the estimate and one byte below it
budget() {
    name=$1 dir=$2; shift 2
    rm -rf "$dir"; mkdir -p "$dir"
    lim=16777216 n=""
    while [ -z "$n" ] && [ $lim -lt 68719476736 ]; do
        "$@" --limit memory-bytes=$lim >/dev/null 2>"$T/err"
        n=$(refused_need)
        lim=$((lim * 2))
    done
    if [ -z "$n" ]; then bad "$name: no estimate in the refusals"; cat "$T/err" >&2; return; fi
    while :; do
        rm -rf "$dir"; mkdir -p "$dir"
        rss "$@" --limit memory-bytes="$n"
        n2=$(refused_need)
        if [ "$last_rc" -eq 6 ] && [ -n "$n2" ] && [ "$n2" -gt "$n" ]; then n=$n2; continue; fi
        # a budget at the scene's need leaves nothing for the maps: the
        # ELM reader refuses by its own account, without the run's total;
        # MAP_EST (the maps' documented 32 bytes a texel) gets past it
        if [ "$last_rc" -eq 6 ] && [ -n "$MAP_EST" ]; then n=$((n + MAP_EST)); MAP_EST=""; continue; fi
        break
    done
    check "$name: budget $n, the estimate: exit 0 (got $last_rc)" test "$last_rc" -eq 0
    [ "$last_rc" -eq 0 ] || tail -n 3 "$T/err" >&2
    check "$name: the run wrote its output" test -n "$(ls -A "$dir")"
    limit_kb=$((n / 1024))
    echo "memory: $name: estimate $((n / 1048576)) MiB, peak RSS $((peak_kb / 1024)) MiB (bound $(((limit_kb + BASE_KB) / 1024)) MiB)"
    check "$name: peak RSS ${peak_kb} KiB <= budget + 256 MiB ($((limit_kb + BASE_KB)) KiB)" test "$peak_kb" -le $((limit_kb + BASE_KB))
    rm -rf "$dir"; mkdir -p "$dir"
    rss "$@" --limit memory-bytes=$((n - 1))
    check "$name: budget $((n - 1)), one byte under the estimate: exit 6 (got $last_rc)" test "$last_rc" -eq 6
    check "$name: the refusal names the budget" grep -q "over the memory budget of $((n - 1)) (--limit memory-bytes" "$T/err"
    check "$name: the refusal leaves the output folder empty" test -z "$(ls -A "$dir")"
    MAP_EST=""
}

budget "bake, 20k triangles, 1024^2" "$T/b1" "$BAKE" -q --size 1024 -o "$T/b1/" "$G/g100.gltf"
budget "bake, 500k triangles, 1024^2" "$T/b2" "$BAKE" -q --size 1024 -o "$T/b2/" "$G/g500.gltf"
budget "bake, 2048^2 texture with mipmaps, 512^2" "$T/b3" "$BAKE" -q --size 512 -o "$T/b3/" "$G/t2048.gltf"
budget "bake, point light, 512^2 cube" "$T/b4" "$BAKE" -q --size 512 -o "$T/b4/" "$G/p1.gltf"
budget "bake, 500k triangles, 2048^2 exr-float" "$T/b5" "$BAKE" -q --size 2048 --format exr-float -o "$T/b5/" "$G/g500.gltf"
# camera-aware bakes: the diffuse and specular layers, the light-space
# G-buffer and the view pass's targets (7 float targets a tile texel)
budget "bake, camera-aware, 2048^2" "$T/b6" "$BAKE" -q --size 2048 --eye 0,3,4 --target 0,0,0 -o "$T/b6/" "$G/g100.gltf"
budget "bake, camera-aware point light, 512^2 cube" "$T/b7" "$BAKE" -q --size 512 --eye 0,3,4 --target 0,0,0 -o "$T/b7/" \
    "$G/p1.gltf"
# with an environment (a 4096x2048 equirectangular PNG: a 1024 cube): its
# cube and levels, the reflection layer and its target
python3 - "$G/env.png" <<'PY'
import struct, sys, zlib
w, h = 4096, 2048
def chunk(t, d):
    return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
row = bytes([0]) + bytes((x * 255 // w) for x in range(w) for _ in range(3))
png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)) + \
    chunk(b"IDAT", zlib.compress(row * h, 1)) + chunk(b"IEND", b"")
open(sys.argv[1], "wb").write(png)
PY
budget "bake, camera-aware, 4096x2048 environment, 1024^2" "$T/b8" "$BAKE" -q --size 1024 --eye 0,3,4 --target 0,0,0 \
    --environment "$G/env.png" -o "$T/b8/" "$G/g100.gltf"

# the maps the applies read
for s in g100:1024 g500:1024 t2048:512 p1:512; do
    mkdir -p "$T/maps/${s%%:*}"
    "$BAKE" -q --size "${s#*:}" -o "$T/maps/${s%%:*}/" "$G/${s%%:*}.gltf" || bad "bake of ${s%%:*} failed"
done

budget "apply, 20k triangles, 1024x768" "$T/a1" "$APPLY" -q --size 1024x768 -o "$T/a1/f.png" "$G/g100.gltf" "$T/maps/g100/Spot.exr"
MAP_EST=$((32 * 1024 * 1024)) budget "apply, 500k triangles, 1024^2 map, masks" "$T/a2" "$APPLY" -q --size 800x600 --masks "$T/a2/m" -o "$T/a2/f.png" \
    "$G/g500.gltf" "$T/maps/g500/Spot.exr"
budget "apply, 2048^2 texture, 1600x1200" "$T/a3" "$APPLY" -q --size 1600x1200 -o "$T/a3/f.exr" "$G/t2048.gltf" "$T/maps/t2048/Spot.exr"
budget "apply, 512^2 cube map" "$T/a4" "$APPLY" -q --size 640x480 -o "$T/a4/f.png" "$G/p1.gltf" "$T/maps/p1/Bulb.exr"
summary memory
