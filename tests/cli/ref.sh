# CLI tests of elm-ref: exit codes, messages, outputs.
. tests/cli/lib.inc
REF="$B/elm-ref"
ROOM=samples/room.gltf

# --- usage ---
expect_rc 2 "$REF"
expect_err "no scene file given"
expect_rc 0 "$REF" -h
expect_out "usage: elm-ref"
expect_rc 0 "$REF" -V
expect_out "Embree"
expect_rc 2 "$REF" $ROOM
expect_err "no output given"
expect_rc 2 "$REF" -o "$T/x.tif" $ROOM
expect_err "cannot tell the format"
expect_rc 2 "$REF" --size 0 -o "$T/x.exr" $ROOM
expect_rc 2 "$REF" --eye 1,2,3 -o "$T/x.exr" $ROOM
expect_err "--eye and --target go together"
expect_rc 2 "$REF" --eye 1,2,3 --target 1,2,3 -o "$T/x.exr" $ROOM
expect_err "the same point"
expect_rc 2 "$REF" --bits 16 -o "$T/x.exr" $ROOM
expect_rc 2 "$REF" --base sideways -o "$T/x.exr" $ROOM

# --- bad input ---
expect_rc 3 "$REF" -o "$T/x.exr" "$T/missing.gltf"
expect_err "missing.gltf"
expect_rc 3 "$REF" --light Nope -o "$T/x.exr" $ROOM
expect_err 'no light named "Nope" (lights: Spot, Bulb)'
expect_rc 3 "$REF" --camera Nope -o "$T/x.exr" $ROOM
expect_err 'no camera named "Nope"'
check "nothing written for a failed run" test ! -e "$T/x.exr"
expect_rc 4 "$REF" --size 64 -o "$T/no/such/dir/x.exr" $ROOM

# --- render ---
expect_rc 0 "$REF" --size 160 --masks "$T/m" -o "$T/ref.exr" $ROOM
check "ref.exr written" test -s "$T/ref.exr"
check "Spot.png mask" test -s "$T/m/Spot.png"
check "Bulb.png mask" test -s "$T/m/Bulb.png"
check "no temp files left" test "$(ls -A "$T/m" | wc -l)" -eq 2
expect_rc 0 "$REF" -q --size 160 --light Spot --exposure 1 -o "$T/ref.png" $ROOM
check "ref.png written" test -s "$T/ref.png"
check "quiet" test ! -s "$T/err"
expect_rc 0 "$REF" -v --size 96x64 --eye 0,2,6 --target 0,1,0 --fov 60 -o "$T/eye.exr" $ROOM
expect_err "shadow rays"
expect_err "(96x64, 2 lights)"
# determinism: the same bytes whatever -j
expect_rc 0 "$REF" -j 1 --size 160 --masks "$T/m1" -o "$T/ref1.exr" $ROOM
check "byte-identical image across -j" cmp -s "$T/ref.exr" "$T/ref1.exr"
check "byte-identical mask across -j" cmp -s "$T/m/Spot.png" "$T/m1/Spot.png"
if command -v exrheader >/dev/null 2>&1; then
    exrheader "$T/ref.exr" >"$T/hdr" 2>&1
    check "exrheader: worldToCamera" grep -q 'worldToCamera' "$T/hdr"
fi

summary ref
