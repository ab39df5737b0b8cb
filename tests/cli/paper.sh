# CLI tests of --pipeline paper (the paper's fixed-function pipeline):
# bake + apply on the sample room, checked against the ray-cast reference
# (elm-ref) with elm_compare (build/elm-compare), and its error cases.
. tests/cli/lib.inc
APPLY="$B/elm-apply"
REF="$B/elm-ref"
CMP="$B/elm-compare"
ROOM=samples/room.gltf

# a metric from elm-compare's output
metric() { awk -v k="$1" '$1 == k { print $2 }' "$T/cmp"; }
# is A < B (floating point)?
lt() { awk -v a="$1" -v b="$2" 'BEGIN { exit !(a < b) }'; }
# a mask's byte at (x, y)
px() { oiiotool "$1" --cut "1x1+$2+$3" --printstats 2>/dev/null | awk '/Stats Avg/ { print int($3 * 255 + 0.5) }'; }

# --- usage and limits ---
expect_rc 2 "$BAKE" --pipeline sideways -o "$T/x.exr" $ROOM
expect_err "--pipeline: unknown pipeline 'sideways' (elm, paper)"
expect_rc 2 "$BAKE" --pipeline paper --size 2048 -o "$T/big/" $ROOM
expect_err "--size 2048: the paper's pipeline renders maps of at most 1024^2"
check "nothing written for a refused size" test ! -e "$T/big"
printf '{ "lights": [ { "name": "Spot", "bake": { "resolution": 1025 } } ] }\n' >"$T/big.json"
expect_rc 3 "$BAKE" --pipeline paper --lights "$T/big.json" --light Spot -o "$T/big.exr" $ROOM
expect_err 'light "Spot": resolution 1025: the paper'"'"'s pipeline renders maps of at most 1024^2'
check "nothing written for a refused light" test ! -e "$T/big.exr"
expect_rc 2 "$BAKE" --paper-specular 0,1.7,5.2 -o "$T/x.exr" $ROOM
expect_err "--paper-specular needs --pipeline paper"
expect_rc 2 "$BAKE" --pipeline paper --paper-specular 0,1.7 -o "$T/x.exr" $ROOM
expect_rc 2 "$APPLY" --pipeline 8bit -o "$T/x.exr" $ROOM "$T/x.exr"
expect_err "--pipeline: unknown pipeline '8bit'"

# --- bake: ordinary ELM files that say where they came from ---
expect_rc 0 "$BAKE" -v --pipeline paper -o "$T/pm/" $ROOM
expect_err 'light "Spot" (paper pipeline): GL scale'
expect_err "spot exponent"
expect_err "6 passes"                        # the point light's cube: one per face
check "Spot.exr written" test -s "$T/pm/Spot.exr"
check "Bulb.exr written" test -s "$T/pm/Bulb.exr"
if command -v exrheader >/dev/null 2>&1; then
    exrheader "$T/pm/Spot.exr" >"$T/hdr" 2>&1
    check "metadata elm:pipeline paper" grep -q 'elm:pipeline.*paper' "$T/hdr"
    check "metadata elm:glScale" grep -q 'elm:glScale' "$T/hdr"
    check "no slope bias in the paper's map" grep -qE 'elm:biasSlope \(type double\): 0$' "$T/hdr"
else
    echo "SKIPPED: exrheader not installed" >&2; [ -n "$CI" ] && bad "exrheader required in CI"
fi
# PNG8 maps too, and the specular option
expect_rc 0 "$BAKE" -q --pipeline paper --format png8 --size 256 -o "$T/p8/" $ROOM
check "png8 map written" test -s "$T/p8/Spot.png"
expect_rc 0 "$BAKE" -q --pipeline paper --paper-specular 0,1.7,5.2,64 --light Spot -o "$T/spec.exr" $ROOM

# --- apply with the paper's final pass, against the reference ---
expect_rc 0 "$REF" -q --size 320 --masks "$T/rm" -o "$T/ref.exr" $ROOM
expect_rc 0 "$APPLY" -v --pipeline paper --size 320 --masks "$T/pk" -o "$T/paper.exr" $ROOM \
    "$T/pm/Spot.exr" "$T/pm/Bulb.exr"
expect_err "8 passes"                        # depth + Spot + six Bulb faces
check "quiet about digests (they match)" sh -c "! grep -q inputDigest '$T/err'"
expect_rc 0 "$CMP" "$T/ref.exr" "$T/paper.exr" "$T/rm/Spot.png" "$T/pk/Spot.png" "$T/rm/Bulb.png" "$T/pk/Bulb.png"
cp "$T/out" "$T/cmp"
# Measured (llvmpipe, Mesa 22.3.6): Spot 0.79 %, Bulb 0.24 % of receivers,
# relative RMSE 0.446 (the room's floor and walls are two triangles each:
# per-vertex lighting; results/paper.md). Bounds about twice that, so that
# a real regression (e.g. no bias: 20 %+ acne) fails.
check "paper: Spot mask mismatch < 1.6 % ($(metric mask0_mismatch_pct))" lt "$(metric mask0_mismatch_pct)" 1.6
check "paper: Bulb mask mismatch < 0.6 % ($(metric mask1_mismatch_pct))" lt "$(metric mask1_mismatch_pct)" 0.6
check "paper: Spot has receivers" lt 20000 "$(metric mask0_receivers)"
check "paper: relative RMSE < 0.6 ($(metric rel_rmse))" lt "$(metric rel_rmse)" 0.6
check "paper: relative RMSE > 0.2: per-vertex lighting ($(metric rel_rmse))" lt 0.2 "$(metric rel_rmse)"
check "paper: no NaN" test "$(metric nan)" -eq 0
paper_rmse=$(metric rel_rmse)
# shadows where they belong: the sphere's and the box's shadow on the
# floor, and a lit floor point (same pixels in the reference)
for m in "$T/rm/Spot.png" "$T/pk/Spot.png"; do
    check "$m: sphere shadow" test "$(px "$m" 225 125)" -eq 0
    check "$m: box shadow" test "$(px "$m" 70 110)" -eq 0
    check "$m: lit floor" test "$(px "$m" 100 150)" -eq 255
done
# no bias: the 8-bit shadow channel shadows itself (acne)
expect_rc 0 "$BAKE" -q --pipeline paper --bias 0 --light Spot -o "$T/nobias.exr" $ROOM
expect_rc 0 "$APPLY" -q --pipeline paper --size 320 --masks "$T/nb" -o "$T/nobias.png" $ROOM "$T/nobias.exr"
expect_rc 0 "$CMP" "$T/ref.exr" "$T/ref.exr" "$T/rm/Spot.png" "$T/nb/Spot.png"
cp "$T/out" "$T/cmp"
check "paper without bias: > 5 % mismatch ($(metric mask0_mismatch_pct))" lt 5 "$(metric mask0_mismatch_pct)"

# --- the same room with elm's pipeline: the paper's error is larger ---
expect_rc 0 "$BAKE" -q -o "$T/em/" $ROOM
expect_rc 0 "$APPLY" -q --size 320 --masks "$T/ek" -o "$T/elm.exr" $ROOM "$T/em/Spot.exr" "$T/em/Bulb.exr"
expect_rc 0 "$CMP" "$T/ref.exr" "$T/elm.exr" "$T/rm/Spot.png" "$T/ek/Spot.png" "$T/rm/Bulb.png" "$T/ek/Bulb.png"
cp "$T/out" "$T/cmp"
check "elm's RMSE ($(metric rel_rmse)) is below the paper's ($paper_rmse)" lt "$(metric rel_rmse)" "$paper_rmse"

# --- maps cross pipelines ---
expect_rc 0 "$APPLY" -q --size 160 -o "$T/cross1.exr" $ROOM "$T/pm/Spot.exr"
expect_rc 0 "$APPLY" -q --pipeline paper --size 160 -o "$T/cross2.png" $ROOM "$T/em/Spot.exr"
expect_rc 0 "$APPLY" -q --pipeline paper --size 160 -o "$T/p8.png" $ROOM "$T/p8/Spot.png" "$T/p8/Bulb.png"
check "frame from png8 maps" test -s "$T/p8.png"
# a map over 1024 is refused by the paper's final pass, nothing written
expect_rc 0 "$BAKE" -q --size 1200 --light Spot -o "$T/big1200.exr" $ROOM
expect_rc 3 "$APPLY" --pipeline paper --size 160 -o "$T/refused.exr" $ROOM "$T/big1200.exr"
expect_err "1200^2 is larger than the paper's pipeline takes (1024^2)"
check "nothing written for a refused map" test ! -e "$T/refused.exr"
expect_rc 0 "$APPLY" --pipeline paper --filter pcf:2 --size 160 -o "$T/f.exr" $ROOM "$T/pm/Spot.exr"
expect_err "--filter is ignored"

summary paper
