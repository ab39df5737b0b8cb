# CLI tests of elm-bake: exit codes, messages, outputs, atomicity.
. tests/cli/lib.inc
ROOM=samples/room.gltf

# --- usage ---
expect_rc 2 "$BAKE"
expect_err "no scene file given"
expect_rc 0 "$BAKE" -h
expect_out "usage: elm-bake"
expect_rc 0 "$BAKE" -V
expect_out "elm-bake 0."
expect_rc 2 "$BAKE" --size 0 -o "$T/x" $ROOM
expect_err "--size"
expect_rc 2 "$BAKE" --size 20000 -o "$T/x" $ROOM
expect_rc 2 "$BAKE" --format tiff -o "$T/x" $ROOM
expect_err "unknown format 'tiff'"
expect_rc 2 "$BAKE" --bias -1 -o "$T/x" $ROOM
expect_rc 2 "$BAKE" --near 5 --far 1 -o "$T/x" $ROOM
expect_rc 2 "$BAKE" $ROOM
expect_err "no output given"
expect_rc 2 "$BAKE" --no-such-option $ROOM
expect_rc 2 "$BAKE" -o "$T/one.exr" $ROOM
expect_err "2 lights to bake"
expect_rc 2 "$BAKE" --light Spot -o "$T/one.tif" $ROOM
expect_err "cannot tell the format"
expect_rc 2 "$BAKE" --light Spot --format png8 -o "$T/one.exr" $ROOM
expect_err "contradicts"

# --- bad input ---
expect_rc 3 "$BAKE" -o "$T/x" "$T/missing.gltf"
expect_err "missing.gltf"
expect_rc 3 "$BAKE" --light Nope -o "$T/x" $ROOM
expect_err 'no light named "Nope" (lights: Spot, Bulb)'
check "nothing written for a failed run" test ! -e "$T/x/Spot.exr"

# --- list ---
expect_rc 0 "$BAKE" --list-lights $ROOM
check "two JSON lines" test "$(wc -l <"$T/out")" -eq 2
expect_out '"name":"Spot","type":"spot"'
expect_out '"layout":"cube"'

# --- bake: directory output, all lights ---
expect_rc 0 "$BAKE" --size 256 -o "$T/maps" $ROOM
check "Spot.exr written" test -s "$T/maps/Spot.exr"
check "Bulb.exr written" test -s "$T/maps/Bulb.exr"
check "no temp files left" test "$(ls -A "$T/maps" | wc -l)" -eq 2
# determinism: the same inputs give the same bytes, whatever -j
expect_rc 0 "$BAKE" --size 256 -j 1 -o "$T/maps2/" $ROOM
check "byte-identical Spot.exr" cmp -s "$T/maps/Spot.exr" "$T/maps2/Spot.exr"
check "byte-identical Bulb.exr" cmp -s "$T/maps/Bulb.exr" "$T/maps2/Bulb.exr"
if command -v exrheader >/dev/null 2>&1; then
    exrheader "$T/maps/Bulb.exr" >"$T/hdr" 2>&1
    check "exrheader reads elm:lightName" grep -q 'elm:lightName.*Bulb' "$T/hdr"
    check "exrheader: cube layout" grep -q 'elm:layout.*cube' "$T/hdr"
    check "exrheader: A is float" grep -qE 'A, *32-bit floating-point' "$T/hdr"
else
    echo "SKIPPED: exrheader not installed" >&2; [ -n "$CI" ] && bad "exrheader required in CI"
fi

# --- single file, PNG ---
expect_rc 0 "$BAKE" --light Spot --size 128 -o "$T/spot.png" $ROOM
check "spot.png is a PNG" sh -c "head -c 8 '$T/spot.png' | od -An -c | grep -q 'P   N   G'"

# --- verbose stage times ---
expect_rc 0 "$BAKE" -v --light Spot --size 64 -o "$T/v.exr" $ROOM
expect_err "render"
expect_err "near"

# --- output failures: nothing half-written ---
: >"$T/plainfile"
expect_rc 4 "$BAKE" --light Spot --size 64 -o "$T/plainfile/sub/x.exr" $ROOM
if [ -w /dev/full ]; then
    expect_rc 4 sh -c "'$BAKE' --light Spot --size 64 --list-lights $ROOM >/dev/full"
fi

# --- interrupt: temps removed, previous output intact ---
cp "$T/maps/Spot.exr" "$T/prev.exr"
cp "$T/maps/Spot.exr" "$T/int.exr"
timeout -s INT 1 "$BAKE" --light Spot --size 8192 -o "$T/int.exr" $ROOM >/dev/null 2>&1
rc=$?
check "interrupted run is not a success (rc $rc)" test "$rc" -ne 0
check "previous output intact after SIGINT" cmp -s "$T/int.exr" "$T/prev.exr"
check "no temp file after SIGINT" test -z "$(ls -A "$T" | grep '\.tmp$')"
timeout -s TERM 1 "$BAKE" --size 8192 -o "$T/maps" $ROOM >/dev/null 2>&1
check "no temp file after SIGTERM" test -z "$(ls -A "$T/maps" | grep -v '^Spot.exr$' | grep -v '^Bulb.exr$')"

# --- pipelines: stdin, stdout, EPIPE, depfile ---
expect_rc 0 sh -c "'$BAKE' --light Spot --size 64 -o - $ROOM >'$T/so.exr'"
check "-o - writes an EXR to stdout" sh -c "head -c 4 '$T/so.exr' | od -An -tx1 | grep -q '76 2f 31 01'"
expect_rc 2 "$BAKE" --size 64 -o - $ROOM
expect_err "standard output takes one"
"$BAKE" --light Spot --size 1024 -o - $ROOM 2>"$T/err" | head -c 10 >/dev/null
expect_err "Broken pipe"
expect_rc 0 "$BAKE" -M "$T/room.d" --size 32 -o "$T/dep dir/" $ROOM
check "depfile names both targets" grep -qF "$T/dep\\ dir/Spot.exr $T/dep\\ dir/Bulb.exr:" "$T/room.d"
check "depfile lists the .bin and the texture" sh -c "grep -q 'room.bin' '$T/room.d' && grep -q 'checker.png' '$T/room.d'"
expect_rc 2 "$BAKE" -M "$T/x.d" --light Spot -o - $ROOM
if have_shared; then
    printf '{"lights":[{"name":"Key","type":"spot","intensity":10,"position":[2,3,2],"target":[0,0,0]}]}' >"$T/key.json"
    expect_rc 0 sh -c "'$BAKE' --lights '$T/key.json' --size 32 -o - - <'$SCENES/Box/glTF-Binary/Box.glb' >'$T/stdin.exr'"
    check "a .glb from stdin bakes" test -s "$T/stdin.exr"
    expect_rc 3 sh -c "'$BAKE' --lights '$T/key.json' -o - - <'$SCENES/BoxTextured/glTF/BoxTextured.gltf' >/dev/null"
    expect_err "needs an asset folder"
    expect_rc 0 sh -c "'$BAKE' --lights '$T/key.json' --size 32 --asset-root '$SCENES/BoxTextured/glTF' -o - - <'$SCENES/BoxTextured/glTF/BoxTextured.gltf' >'$T/stdin2.exr'"
fi

# --- resource limits on the command line ---
expect_rc 6 "$BAKE" --limit texture-dim=64 --light Spot -o "$T/lim.exr" $ROOM
expect_err "over the limit of 64 pixels per side"
expect_rc 6 "$BAKE" --limit file-bytes=1K --light Spot -o "$T/lim.exr" $ROOM
expect_err "exceeds the limit of 1024 bytes"
expect_rc 2 "$BAKE" --limit colours=3 --light Spot -o "$T/lim.exr" $ROOM
expect_err "unknown limit 'colours'"
expect_rc 2 "$BAKE" --limit vertices=lots --light Spot -o "$T/lim.exr" $ROOM
check "no output after a limit failure" test ! -e "$T/lim.exr"
expect_rc 6 "$BAKE" --limit memory-bytes=64M --light Bulb --size 1024 -o "$T/lim.exr" $ROOM
expect_err "a 1024^2 x 6 cube map needs 100663296 bytes, over the memory limit"

# --- third-party scenes ---
if have_shared; then
    expect_rc 3 "$BAKE" -o "$T/d" "$SCENES/UnlitTest/glTF-Binary/UnlitTest.glb"
    expect_err "KHR_materials_unlit"
    expect_rc 3 "$BAKE" -o "$T/d" "$SCENES/Box/glTF-Binary/Box.glb"
    expect_err "no lights"
    expect_rc 0 "$BAKE" --size 128 -o "$T/lamp" "$SCENES/LightsPunctualLamp/glTF/LightsPunctualLamp.gltf"
    check "5 maps for LightsPunctualLamp" test "$(ls "$T/lamp" | wc -l)" -eq 5
    check "d not created for failed runs" test ! -e "$T/d"
fi

summary bake
