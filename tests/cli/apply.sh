# CLI tests of elm-apply: exit codes, messages, outputs, masks, atomicity,
# determinism, interrupts.
. tests/cli/lib.inc
APPLY="$B/elm-apply"
ROOM=samples/room.gltf

is_png() { head -c 8 "$1" | od -An -c | grep -q 'P   N   G'; }
# PNG colour type (IHDR byte 25): 0 gray, 2 RGB
png_type() { od -An -tu1 -j25 -N1 "$1" | tr -d ' '; }
no_temps() { test -z "$(ls -A "$1" | grep '\.tmp' )"; }

# --- maps to apply (small, fast): the scene's two lights, a light the
# light file adds, and the spot again as png8 with an ambient term (which
# makes its digest differ from the scene's own Spot) ---
cat >"$T/lights.json" <<'EOF'
{ "lights": [ { "name": "Extra", "type": "point", "position": [0, 2, 0], "intensity": 5,
                "bake": { "resolution": 32 } } ] }
EOF
expect_rc 0 "$BAKE" --lights "$T/lights.json" --size 128 -o "$T/maps" $ROOM
check "baked Spot.exr" test -s "$T/maps/Spot.exr"
check "baked Bulb.exr" test -s "$T/maps/Bulb.exr"
expect_rc 0 "$BAKE" --light Spot --size 128 --format png8 --ambient 0.1,0.1,0.1 -o "$T/spot8.png" $ROOM
M="$T/maps/Spot.exr $T/maps/Bulb.exr"

# --- usage ---
expect_rc 2 "$APPLY"
expect_err "no scene file given"
expect_rc 0 "$APPLY" -h
expect_out "usage: elm-apply"
expect_rc 0 "$APPLY" -V
expect_out "elm-apply 0."
expect_rc 2 "$APPLY" -o "$T/f.png" $ROOM
expect_err "no ELM given"
expect_rc 2 "$APPLY" $ROOM $M
expect_err "no output given"
expect_rc 2 "$APPLY" -o "$T/f.tif" $ROOM $M
expect_err "cannot tell the format"
expect_rc 2 "$APPLY" --size 0x10 -o "$T/f.png" $ROOM $M
expect_err "--size"
expect_rc 2 "$APPLY" --size 20000 -o "$T/f.png" $ROOM $M
expect_rc 2 "$APPLY" --filter box -o "$T/f.png" $ROOM $M
expect_err "--filter"
expect_rc 2 "$APPLY" --filter pcf:99 -o "$T/f.png" $ROOM $M
expect_rc 2 "$APPLY" --base ambient:1,2 -o "$T/f.png" $ROOM $M
expect_err "--base"
expect_rc 2 "$APPLY" --eye 0,1,5 -o "$T/f.png" $ROOM $M
expect_err "--eye and --target go together"
expect_rc 2 "$APPLY" --camera Main --eye 0,1,5 --target 0,1,0 -o "$T/f.png" $ROOM $M
expect_err "exclude each other"
expect_rc 2 "$APPLY" --eye 0,1,5 --target 0,1,0 --up 0,0,-1 -o "$T/f.png" $ROOM $M
expect_err "parallel"
expect_rc 2 "$APPLY" --bits 16 -o "$T/f.exr" $ROOM $M
expect_err "--bits"
expect_rc 2 "$APPLY" --no-such-option -o "$T/f.png" $ROOM $M
check "nothing written by usage errors" test ! -e "$T/f.png"

# --- bad input: clear messages naming the file, nothing written ---
expect_rc 3 "$APPLY" -o "$T/f.png" $ROOM "$T/maps/Spot.exr" "$T/missing.exr"
expect_err "missing.exr: cannot open"
head -c 3000 "$T/maps/Spot.exr" >"$T/corrupt.exr"
expect_rc 3 "$APPLY" -o "$T/f.png" $ROOM "$T/corrupt.exr"
expect_err "corrupt.exr"
printf 'not an image at all' >"$T/junk.exr"
expect_rc 3 "$APPLY" -o "$T/f.png" $ROOM "$T/junk.exr"
expect_err "junk.exr: not an ELM file"
expect_rc 3 "$APPLY" -o "$T/f.png" "$T/missing.gltf" $M
expect_err "missing.gltf"
expect_rc 3 "$APPLY" --camera Nope -o "$T/f.png" $ROOM $M
expect_err 'no camera named "Nope" (cameras: Main'
expect_rc 3 "$APPLY" --camera 7 -o "$T/f.png" $ROOM $M
expect_err 'no camera named "7"'
check "nothing written for failed runs" test ! -e "$T/f.png"
check "no temp files after failures" no_temps "$T"

# --- a frame: PNG, then EXR with the camera's matrices ---
expect_rc 0 "$APPLY" --size 300x200 --exposure -1.5 -o "$T/frame.png" $ROOM $M
check "frame.png is a PNG" is_png "$T/frame.png"
check "frame.png is RGB" test "$(png_type "$T/frame.png")" -eq 2
check "quiet on success (fresh bake: digests match)" test ! -s "$T/err"
expect_rc 0 "$APPLY" -v --size 300x200 -M "$T/f.d" -o "$T/frame.exr" $ROOM $M
check "depfile names the target" grep -q "frame.exr:" "$T/f.d"
check "depfile names the maps" grep -q "Bulb.exr" "$T/f.d"
check "depfile names the scene" grep -q "room.gltf" "$T/f.d"
expect_err "input digest matches the scene"
expect_err "shade"
expect_err "wrote $T/frame.exr"
if command -v exrheader >/dev/null 2>&1; then
    exrheader "$T/frame.exr" >"$T/hdr" 2>&1
    check "EXR has worldToCamera" grep -q 'worldToCamera' "$T/hdr"
    check "EXR has worldToNDC" grep -q 'worldToNDC' "$T/hdr"
    check "EXR names the camera" grep -q 'elm:camera.*Main' "$T/hdr"
    check "EXR: R is float" grep -qE 'R, *32-bit floating-point' "$T/hdr"
else
    echo "SKIPPED: exrheader not installed" >&2; [ -n "$CI" ] && bad "exrheader required in CI"
fi
# an image is no ELM: its metadata is missing
expect_rc 3 "$APPLY" -o "$T/f.png" $ROOM "$T/frame.exr"
expect_err "frame.exr: not an ELM file (metadata elm:format missing)"
# the default size follows the camera's aspect (1.5): 1024 x 683
expect_rc 0 "$APPLY" -o "$T/default.png" $ROOM "$T/maps/Spot.exr"
check "default size 1024x683" test "$(od -An -tu1 -j16 -N8 "$T/default.png" | tr -s ' ')" = " 0 0 4 0 0 0 2 171"
expect_rc 0 "$APPLY" --size 300x300 -o "$T/square.png" $ROOM "$T/maps/Spot.exr"
expect_err "note: camera \"Main\": the image's aspect 300x300 differs"
# a PNG8 map, an explicit camera, base modes, filters, 16 bits
expect_rc 0 "$APPLY" --size 160x120 --eye 0,1.5,5 --target 0,0.8,0 --fov 45 --base unlit --bits 16 \
    -o "$T/eye.png" $ROOM "$T/spot8.png"
check "eye.png written" is_png "$T/eye.png"

# --- masks: one gray PNG per map, named after the light ---
expect_rc 0 "$APPLY" --size 300x200 --filter nearest --base ambient:0.1,0.1,0.1 --masks "$T/masks" -o "$T/m.png" $ROOM $M
check "mask Spot.png" is_png "$T/masks/Spot.png"
check "mask Bulb.png" is_png "$T/masks/Bulb.png"
check "masks are 8-bit gray" test "$(png_type "$T/masks/Spot.png")" -eq 0
check "two masks only" test "$(ls -A "$T/masks" | wc -l)" -eq 2
# the same light twice: unique names; a digest mismatch is a warning
expect_rc 0 "$APPLY" --size 64x40 --masks "$T/masks2/" -o "$T/m2.png" $ROOM "$T/maps/Spot.exr" "$T/spot8.png"
check "Spot.png and Spot-2.png" test -s "$T/masks2/Spot.png" -a -s "$T/masks2/Spot-2.png"
expect_err "warning: $T/spot8.png: light \"Spot\": elm:inputDigest does not match"
# every camera
expect_rc 0 "$APPLY" --camera all --size 64x40 --masks "$T/masks3" -o "$T/all.png" $ROOM $M
check "all: all-Main.png" is_png "$T/all-Main.png"
check "all: masks named light-camera" test -s "$T/masks3/Spot-Main.png"

# --- determinism: the same bytes whatever -j ---
expect_rc 0 "$APPLY" -j 1 --size 300x200 --filter nearest --base ambient:0.1,0.1,0.1 --masks "$T/masks-j1" -o "$T/m-j1.png" $ROOM $M
check "PNG identical for -j 1 and -j default" cmp -s "$T/m.png" "$T/m-j1.png"
check "masks identical for -j 1" cmp -s "$T/masks/Bulb.png" "$T/masks-j1/Bulb.png"
expect_rc 0 "$APPLY" -j 1 -v --size 300x200 -o "$T/frame-j1.exr" $ROOM $M
check "EXR identical for -j 1" cmp -s "$T/frame.exr" "$T/frame-j1.exr"

# --- maps that do not match the scene ---
expect_rc 3 "$APPLY" --strict --size 64x40 -o "$T/w.png" $ROOM "$T/maps/Spot.exr" "$T/spot8.png"
expect_err "spot8.png: light \"Spot\": elm:inputDigest does not match"
check "nothing written with --strict" test ! -e "$T/w.png"
expect_rc 3 "$APPLY" --strict --size 64x40 -o "$T/w.png" $ROOM "$T/maps/Extra.exr"
expect_err "Extra.exr: light \"Extra\": its light is not in the scene"
expect_rc 0 "$APPLY" --strict --lights "$T/lights.json" -v --size 64x40 -o "$T/w.png" $ROOM $M "$T/maps/Extra.exr"
expect_err "Extra.exr: light \"Extra\" (point, 128x768): input digest matches"


# --- output failures: nothing half-written, previous output intact ---
: >"$T/plainfile"
expect_rc 4 "$APPLY" --size 64x40 -o "$T/plainfile/sub/x.png" $ROOM $M
expect_rc 4 "$APPLY" --size 64x40 --masks "$T/plainfile" -o "$T/x.png" $ROOM $M
check "no image when the masks cannot be written" test ! -e "$T/x.png"
cp "$T/frame.png" "$T/keep.png"
expect_rc 3 "$APPLY" --size 64x40 -o "$T/keep.png" $ROOM "$T/corrupt.exr"
check "previous output intact after a failure" cmp -s "$T/keep.png" "$T/frame.png"

# --- interrupt: temps removed, previous output intact ---
cp "$T/frame.png" "$T/int.png"
timeout -s INT 1 "$APPLY" --size 4096x4096 --filter pcf:16 --masks "$T/intmasks" -o "$T/int.png" $ROOM $M \
    >/dev/null 2>&1
rc=$?
check "interrupted run is not a success (rc $rc)" test "$rc" -ne 0
check "previous output intact after SIGINT" cmp -s "$T/int.png" "$T/frame.png"
check "no temp file after SIGINT" no_temps "$T"
check "no mask or temp after SIGINT" test -z "$(ls -A "$T/intmasks" 2>/dev/null)"
timeout -s TERM 0.8 "$APPLY" --size 4096x4096 --filter pcf:16 -o "$T/int.png" $ROOM $M >/dev/null 2>&1
check "no temp file after SIGTERM" no_temps "$T"

summary apply
