# CLI tests of the incident layer (elm-bake writes it into EXR maps by
# default, elm-apply lights with it): checked with OpenEXR's exrheader and
# OpenImageIO's oiiotool as independent readers, and against elm-ref.
. tests/cli/lib.inc
APPLY="$B/elm-apply"
REF="$B/elm-ref"
ROOM=samples/room.gltf
SZ="--size 256"

# --- what elm-bake writes ---
expect_rc 0 "$BAKE" -q --light Spot $SZ -o "$T/spot.exr" $ROOM
run exrheader "$T/spot.exr"
for ch in incident.R incident.G incident.B; do expect_out "$ch, 16-bit floating-point"; done
expect_out "elm:range"
expect_out "elm:ambientR"
expect_rc 0 "$BAKE" -q --light Spot $SZ --format exr-float -o "$T/spotf.exr" $ROOM
run exrheader "$T/spotf.exr"
expect_out "incident.R, 32-bit floating-point"
expect_rc 0 "$BAKE" -q --light Spot $SZ --no-incident -o "$T/plain.exr" $ROOM
run exrheader "$T/plain.exr"
check "--no-incident: no incident channel" sh -c "! grep -q incident '$T/out'"
check "--no-incident: RGBA only" sh -c "grep -c 'floating-point' '$T/out' | grep -qx 4"
# the RGB and A channels do not depend on the layer
run oiiotool "$T/spot.exr" --ch R,G,B,A "$T/plain.exr" --diff
check "RGBA identical with and without the layer" grep -q "PASS" "$T/out"
expect_rc 0 "$BAKE" -q --light Spot $SZ --format png16 -o "$T/spot.png" $ROOM
check "PNG: no incident layer" sh -c "! grep -aq 'elm:incident' '$T/spot.png'"
# the point light's cube map: the layer covers all six faces
expect_rc 0 "$BAKE" -q --light Bulb $SZ -o "$T/bulb.exr" $ROOM
run exrheader "$T/bulb.exr"
expect_out "incident.B"
expect_out "elm:range (type double): 12"
# incident = colour * intensity * spot / pi: the spot's brightest texel is
# on its axis, 60 cd * (1, 0.92, 0.8) / pi (half floats)
# (oiiotool --stats lists R, G, B, A, incident.R, .G, .B)
run oiiotool --stats "$T/spot.exr"
check "incident max = 60/pi * colour" sh -c "grep 'Stats Max:' '$T/out' | head -1 | awk '{ r=\$7/19.0986; g=\$8/17.5707; b=\$9/15.2789; exit !(r>0.999 && r<1.001 && g>0.999 && g<1.001 && b>0.999 && b<1.001) }'"

# --- what elm-apply does with it ---
expect_rc 0 "$BAKE" -q $SZ -o "$T/maps" $ROOM
expect_rc 0 "$BAKE" -q $SZ --no-incident -o "$T/plain" $ROOM
expect_rc 0 "$APPLY" -q --size 400x267 -o "$T/with.exr" $ROOM "$T/maps/Spot.exr" "$T/maps/Bulb.exr"
expect_rc 0 "$APPLY" -q --size 400x267 --no-incident -o "$T/ignored.exr" $ROOM "$T/maps/Spot.exr" "$T/maps/Bulb.exr"
expect_rc 0 "$APPLY" -q --size 400x267 -o "$T/old.exr" $ROOM "$T/plain/Spot.exr" "$T/plain/Bulb.exr"
check "maps without the layer apply as before" cmp -s "$T/ignored.exr" "$T/old.exr"
check "the layer changes the image" sh -c "! cmp -s '$T/with.exr' '$T/old.exr'"
expect_rc 0 "$REF" -q --size 400x267 -o "$T/ref.exr" $ROOM
# pixels more than 0.05 off the reference: fewer with the layer
count() { oiiotool --fail 0.05 "$1" "$T/ref.exr" --diff 2>&1 | awk '/over 0.05/ { print $1; exit } END { }'; }
w=$(count "$T/with.exr"); o=$(count "$T/old.exr")
check "closer to elm-ref with the layer ($w vs $o pixels over 0.05)" test "${w:-0}" -lt "${o:-0}"
# a tool that keeps only RGBA makes a plain map, which elm-apply still takes
run oiiotool "$T/maps/Spot.exr" --ch R,G,B,A -o "$T/stripped.exr"
expect_rc 0 "$APPLY" -q --size 64x43 -o "$T/stripped-out.exr" $ROOM "$T/stripped.exr"

summary incident.sh
