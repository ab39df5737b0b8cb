# Decompression bombs and off-nominal numbers (issue 10, second round),
# through build/elm-bake and build/elm-apply. Inputs are generated at test
# time by tests/hostile/bombs.py (see there). Each refused case: its exit
# code (cli/common.h), a message naming the file and the element, a peak
# RSS bound (measured as tests/cli/hostile.sh does) and an output that is
# untouched: a previous map stays byte for byte, nothing else appears.
. tests/cli/lib.inc
APPLY="$B/elm-apply"

if ! command -v python3 >/dev/null 2>&1; then
    echo "SKIPPED: python3 not found: the bomb cases (tests/hostile/bombs.py) did not run" >&2
    [ -n "$CI" ] && bad "python3 is required in CI"
    summary bombs
    exit
fi
G=$T/g
python3 tests/hostile/bombs.py "$G" >"$T/gen.log" 2>&1 || { bad "bombs.py failed"; cat "$T/gen.log" >&2; }
# a real map of the scene (PNG and EXR), then the map cases made from it
expect_rc 0 "$BAKE" --size 16 --format png8 -o "$G/small.png" "$G/scene.gltf"
expect_rc 0 "$BAKE" --size 16 -o "$G/small.exr" "$G/scene.gltf"
python3 tests/hostile/bombs.py "$G" "$G/small.png" "$G/small.exr" >"$T/gen.log" 2>&1 ||
    { bad "bombs.py (maps) failed"; cat "$T/gen.log" >&2; }

# An output folder holding a previous map: it must stay as it is.
KEEP=$T/keep
mkdir "$KEEP"
cp "$G/small.exr" "$KEEP/spot.exr"
untouched() {   # untouched NAME: $KEEP holds spot.exr, unchanged, and nothing else
    check "$1: output folder untouched" sh -c "test \"\$(ls -A '$KEEP')\" = spot.exr && cmp -s '$KEEP/spot.exr' '$G/small.exr'"
}

# measure NAME MAX_MB CMD...: runs CMD (stderr to $T/err), sets last_rc,
# checks its peak RSS against MAX_MB and prints it with the wall time
measure() {
    name=$1; max=$2; shift 2
    python3 -c 'import resource, subprocess, sys, time
t = time.time()
with open(sys.argv[1], "wb") as err:
    rc = subprocess.run(sys.argv[2:], stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=err).returncode
print(rc, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss // 1024, "%.2f" % (time.time() - t))' "$T/err" "$@" >"$T/m"
    read -r last_rc mb secs <"$T/m"
    echo "bombs: $name: exit $last_rc, peak RSS $mb MB, $secs s"
    check "$name: peak RSS $mb MB < $max MB" test "$mb" -lt "$max"
}
want() {        # want NAME RC TEXT...: the last command's exit code and message
    name=$1; rc=$2; shift 2
    if [ "$last_rc" -eq "$rc" ]; then ok; else bad "$name: exit $last_rc, expected $rc"; sed 's/^/  stderr: /' "$T/err" | head -3 >&2; fi
    for t in "$@"; do
        if grep -qF -- "$t" "$T/err"; then ok; else bad "$name: stderr lacks '$t'"; sed 's/^/  stderr: /' "$T/err" | head -3 >&2; fi
    done
}

# ---- 1. textures: a 31 KB 1-bit PNG and a 1 MB JPEG, both 16000x16000 (2.4 GB
# once loaded: RGBA and its OpenGL copy with mipmaps). Before: exit 0 after
# 38 s at 3.4 GB peak RSS.
for t in png1 jpeg; do
    measure "texture bomb ($t)" 200 "$BAKE" --size 16 -o "$KEEP/spot.exr" "$G/tex-$t.gltf"
    want "texture bomb ($t)" 6 "tex-$t.gltf" "images[0]" "16000x16000" "texture budget" "--limit texture-bytes"
    untouched "texture bomb ($t)"
done
# the same JPEG construction at 64x64 decodes: the refusal is the size
expect_rc 0 "$BAKE" --size 16 -o "$T/small-jpeg.exr" "$G/tex-jpeg-small.gltf"
# the decode cost (channels x bit depth) against what is left of the memory budget
measure "texture decode cost" 200 "$BAKE" --size 16 --limit memory-bytes=2M -o "$KEEP/spot.exr" "$G/tex-png1.gltf"
want "texture decode cost" 6 "tex-png1.gltf" "images[0]" "memory budget"
untouched "texture decode cost"
# a texture budget raised by the user is honoured (the refusal is the budget,
# not the file): 16000^2 at 28/3 bytes per texel = 2389333334 bytes
"$BAKE" --size 16 --limit texture-bytes=2G -o "$T/x.exr" "$G/tex-png1.gltf" >/dev/null 2>"$T/err"
expect_err "2389333334"

# ---- 2. PNG maps: 318 KB of deflate data declaring 16384^2 RGBA8 (1 GiB of
# pixel data). Before: exit 3 after 21 s at 2.5 GB peak RSS.
measure "PNG map bomb" 200 "$APPLY" --size 64 -o "$T/frame.png" "$G/scene.gltf" "$G/map-bomb.png"
want "PNG map bomb" 3 "map-bomb.png" "16384x16384" "compressed image data"
check "PNG map bomb: no frame written" test ! -e "$T/frame.png"
# the reading cost (24 bytes per texel for PNG, 16 for EXR) against the
# memory budget, and the maps together
expect_rc 6 "$APPLY" --size 64 --limit memory-bytes=6000 -o "$T/frame.png" "$G/scene.gltf" "$G/small.png"
expect_err "small.png"; expect_err "6144 bytes to read"
# 8 KiB leave the reader its 6144 bytes beside the scene's account (about
# 1.2 KB): it reads the map, and the run's own account (the scene, the map
# at 32 bytes a texel with its OpenGL copy, the image: elm-apply(1) LIMITS)
# refuses it
expect_rc 6 "$APPLY" --size 64 --limit memory-bytes=8K -o "$T/frame.png" "$G/scene.gltf" "$G/small.png"
check "8 KiB: the reader reads the map" sh -c "! grep -q 'bytes to read' '$T/err'"
expect_err "small.png: the scene and the maps up to this one need"
expect_err "over the memory budget of 8192 (--limit memory-bytes"
rm -f "$T/frame.png"
expect_rc 6 "$APPLY" --size 64 --limit memory-bytes=6K -o "$T/frame.png" "$G/scene.gltf" "$G/small.exr" "$G/small.exr"
expect_err "over the memory budget of 6144"
check "maps over the budget together: no frame written" test ! -e "$T/frame.png"
# EXR: the metadata before the pixels: an EXR without it is refused before
# its 16384^2 pixels are decoded
measure "EXR without ELM metadata, 16384^2" 200 "$APPLY" --size 64 -o "$T/frame.png" "$G/scene.gltf" "$G/plain.exr"
want "EXR without ELM metadata" 3 "plain.exr" "elm:format"
if command -v exrheader >/dev/null 2>&1; then
    check "plain.exr is a valid 16384^2 EXR (exrheader)" sh -c "exrheader '$G/plain.exr' | grep -q '(0 0) - (16383 16383)'"
fi

# ---- 3. node transforms
for c in "quat-overflow rotation[3]" "matrix-overflow matrix[0]" "scale-overflow scale[0]" \
         "translation-overflow translation[1]" "quat-zero length 0" "quat-tiny length 1.41421e-30"; do
    f=${c%% *}; t=${c#* }
    run "$BAKE" --size 16 -o "$KEEP/spot.exr" "$G/$f.gltf"
    want "$f" 3 "$f.gltf" "nodes[1] ('spot')" "$t"
    untouched "$f"
done
# |q| = 2: normalised with a warning; the map is that of the unit rotation
expect_rc 0 "$BAKE" --size 16 --format exr-float -o "$T/long.exr" "$G/quat-long.gltf"
expect_err "quat-long.gltf: nodes[1] ('spot'): rotation"; expect_err "has length 2, not 1: normalised"
expect_rc 0 "$BAKE" --size 16 --format exr-float -o "$T/unit.exr" "$G/scene.gltf"
check "normalised rotation: no warning for the unit one" test ! -s "$T/err"
if command -v oiiotool >/dev/null 2>&1; then
    check "|q| = 2: the same map as the unit quaternion" oiiotool --fail 1e-6 "$T/long.exr" "$T/unit.exr" --diff
fi
# |q| = 0.99998 (4 digits): silent
expect_rc 0 "$BAKE" --size 16 -o "$T/near.exr" "$G/quat-near-unit.gltf"
check "near-unit rotation: no warning" test ! -s "$T/err"

# ---- 4. half floats: a 1e-6 m scene, radiance ~1e12 cd/m^2
expect_rc 0 "$BAKE" --size 64 -o "$T/tiny.exr" "$G/tiny.gltf"
expect_err "tiny.exr: light \"Spot\": "; expect_err "texels ("; expect_err "clipped to 65504"; expect_err "--format exr-float"
clipped=$(sed -n 's/.*": \([0-9]*\) of 4096 texels.*/\1/p' "$T/err")
expect_rc 0 "$BAKE" --size 64 --format exr-float -o "$T/tiny-float.exr" "$G/tiny.gltf"
check "exr-float: no clipping warning" test ! -s "$T/err"
if command -v oiiotool >/dev/null 2>&1; then
    # the count is that of the float map's texels at 65520 or more in R, G or B
    n=$(oiiotool --dumpdata "$T/tiny-float.exr" 2>/dev/null |
        awk '/Pixel/ { if ($4 + 0 >= 65520 || $5 + 0 >= 65520 || $6 + 0 >= 65520) n++ } END { print n + 0 }')
    check "clipped count $clipped = the float map's texels over 65504 ($n)" test "$clipped" -eq "$n" -a "$n" -gt 0
fi

# ---- 5. ELM metadata out of range: refused by the reader, naming the key
for c in "map-empty-nan elm:emptyValue" "map-near-zero elm:near" "map-near-negative elm:near" \
         "map-far-le-near elm:far" "map-view-inf elm:view" "map-proj-overflow elm:proj" "map-non-square elm:layout"; do
    f=${c%% *}; t=${c#* }
    expect_rc 3 "$APPLY" --size 64 -o "$T/frame.png" "$G/scene.gltf" "$G/$f.png"
    expect_err "$f.png: metadata $t"
    check "$f: no frame written" test ! -e "$T/frame.png"
done
expect_rc 0 "$APPLY" --size 64 -o "$T/frame.png" "$G/scene.gltf" "$G/small.png"

# ---- 6. standard input: 1 GiB of zeros is refused after its first bytes.
# Before: exit 3 after reading it all (50 s, 2.1 GB peak RSS).
measure "1 GiB of zeros on stdin" 200 sh -c "head -c 1073741824 /dev/zero | exec '$BAKE' --size 16 -o '$KEEP/spot.exr' -"
want "zeros on stdin" 3 "<stdin>" "neither a GLB"
untouched "zeros on stdin"
measure "GLB declaring 4 GiB on stdin" 200 sh -c "cat '$G/too-long.glb' /dev/zero | head -c 1073741824 | exec '$BAKE' --size 16 -o '$KEEP/spot.exr' -"
want "GLB declaring 4 GiB" 6 "<stdin>" "GLB header: length 4294967280" "over the limit"
untouched "GLB declaring 4 GiB"
run sh -c "exec '$BAKE' --size 16 -o '$KEEP/spot.exr' - <'$G/bad-version.glb'"
want "GLB version 1 on stdin" 3 "<stdin>" "GLB header: version 1"
untouched "GLB version 1"
run sh -c "exec '$BAKE' --size 16 -o '$KEEP/spot.exr' - </dev/null"
want "empty stdin" 3 "<stdin>" "empty input"
untouched "empty stdin"
# a good scene still comes through stdin, JSON and GLB (tests/cli/bake.sh
# has the GLB with its buffer); JSON with its external buffer:
run sh -c "exec '$BAKE' --size 16 --asset-root '$G' -o '$T/stdin.exr' - <'$G/scene.gltf'"
check "JSON scene on stdin bakes (exit $last_rc)" test "$last_rc" -eq 0 -a -s "$T/stdin.exr"

summary bombs
