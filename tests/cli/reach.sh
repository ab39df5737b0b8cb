#!/bin/sh
# reach.sh - maps whose light cannot reach anything the camera sees are
# left out of the final pass: a point light with a range behind the
# camera of samples/room.gltf, one far off to the side, and the room's own
# Bulb (range 12, inside the view) and Spot (no range). The image with the
# out-of-reach maps is byte-identical to the image without them (they add
# exactly nothing: the range window is 0 beyond the range), -v and the
# report say which were left out, and they are kept when masks or --edges
# exact want every map, or when the map has an ambient term.
. tests/cli/lib.inc
APPLY="$B/elm-apply"
SCENE=samples/room.gltf
cat >"$T/l.json" <<'EOJ'
{ "lights": [
  { "name": "Behind", "type": "point", "intensity": 5, "range": 2, "position": [0, 1.7, 9.5] },
  { "name": "Aside", "type": "point", "intensity": 5, "range": 1.5, "position": [30, 1, -2] },
  { "name": "AsideAmb", "type": "point", "intensity": 5, "range": 1.5, "position": [30, 1, -2],
    "bake": { "ambient": [0.02, 0.02, 0.02] } }
] }
EOJ
expect_rc 0 "$BAKE" -q --lights "$T/l.json" --size 64 -o "$T/m/" "$SCENE"
M="$T/m"
expect_rc 0 "$APPLY" -v --lights "$T/l.json" --size 160x120 -o "$T/all.exr" "$SCENE" "$M/Spot.exr" "$M/Bulb.exr" \
    "$M/Behind.exr" "$M/Aside.exr"
expect_err "2 of 4 maps left out"
check "the Spot and Bulb maps are not left out" sh -c "! grep -q 'range 12' '$T/err'"
expect_rc 0 "$APPLY" -q --lights "$T/l.json" --size 160x120 -o "$T/two.exr" "$SCENE" "$M/Spot.exr" "$M/Bulb.exr"
check "the image without them is the same bytes" cmp -s "$T/all.exr" "$T/two.exr"
# each alone: the image of no light at all
expect_rc 0 "$APPLY" -q --lights "$T/l.json" --size 160x120 -o "$T/behind.exr" "$SCENE" "$M/Behind.exr"
expect_rc 0 "$APPLY" -q --lights "$T/l.json" --size 160x120 --report "$T/r.json" -o "$T/aside.exr" "$SCENE" \
    "$M/Aside.exr"
check "report: mapsSkipped 1" grep -q '"mapsSkipped": *1' "$T/r.json"
if command -v oiiotool >/dev/null 2>&1; then
    check "an out-of-reach map alone gives black" sh -c \
        "oiiotool '$T/behind.exr' --printstats 2>/dev/null | grep -q 'Max: 0.000* 0.000* 0.000*'"
fi
# a map with an ambient term adds it wherever it sees: kept
expect_rc 0 "$APPLY" -v --lights "$T/l.json" --size 160x120 -o "$T/amb.exr" "$SCENE" "$M/AsideAmb.exr"
check "a map with ambient is not left out" sh -c "! grep -q 'left out' '$T/err'"
# masks and --edges exact want every map: nothing left out, masks for all
expect_rc 0 "$APPLY" -v --lights "$T/l.json" --size 160x120 --masks "$T/masks" -o "$T/mk.exr" "$SCENE" \
    "$M/Spot.exr" "$M/Behind.exr"
check "with --masks nothing is left out" sh -c "! grep -q 'left out' '$T/err'"
check "and both masks are written" test -s "$T/masks/Spot.png" -a -s "$T/masks/Behind.png"
expect_rc 0 "$APPLY" -q --lights "$T/l.json" --size 160x120 -o "$T/spot.exr" "$SCENE" "$M/Spot.exr"
check "with --masks the image is the same too" cmp -s "$T/mk.exr" "$T/spot.exr"
summary reach
