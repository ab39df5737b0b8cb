#!/bin/sh
# reach.sh - maps whose light cannot reach anything the camera sees are
# left out of the final pass: a point light with a range behind the
# camera of samples/room.gltf, one far off to the side, and the room's own
# Bulb (range 12, inside the view) and Spot (no range). Such maps are not
# read (elm-apply), or, read for another camera, left out of this camera's
# final pass (core); the image with them is byte-identical to the image
# without them (they add exactly nothing: the range window is 0 beyond the
# range); -v and the report say so; they are used when masks or --edges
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
expect_err "Behind.exr: its light's range (2 from 0, 1.7, 9.5) reaches nothing the camera sees: not read"
expect_err "Aside.exr: its light's range (1.5 from 30, 1, -2)"
expect_err "read 2 maps"
expect_err "(2 of 4 not read: out of every camera's reach)"
check "the Spot and Bulb maps are read" sh -c "! grep -qE '(Spot|Bulb).exr: its light' '$T/err'"
expect_rc 0 "$APPLY" -q --lights "$T/l.json" --size 160x120 -o "$T/two.exr" "$SCENE" "$M/Spot.exr" "$M/Bulb.exr"
check "the image without them is the same bytes" cmp -s "$T/all.exr" "$T/two.exr"
# a map not read is still a prerequisite in the depfile
expect_rc 0 "$APPLY" -q --lights "$T/l.json" --size 160x120 -M "$T/all.d" -o "$T/all.exr" "$SCENE" "$M/Spot.exr" \
    "$M/Behind.exr"
check "the depfile lists the map not read" grep -q "Behind.exr" "$T/all.d"
# each alone: the image of no light at all
expect_rc 0 "$APPLY" -q --lights "$T/l.json" --size 160x120 -o "$T/behind.exr" "$SCENE" "$M/Behind.exr"
if command -v oiiotool >/dev/null 2>&1; then
    check "an out-of-reach map alone gives black" sh -c \
        "oiiotool '$T/behind.exr' --printstats 2>/dev/null | grep -q 'Max: 0.000* 0.000* 0.000*'"
fi
# --camera all with two cameras: a map one camera reaches is read, and left
# out of the other camera's final pass (the report's mapsSkipped)
cp samples/room.gltf samples/room.bin samples/checker.png "$T/"
python3 - "$T/room.gltf" <<'EOP'
import json, sys
p = sys.argv[1]; d = json.load(open(p))
d["cameras"].append({"name": "Back", "type": "perspective", "perspective": {"yfov": 0.7, "znear": 0.1, "zfar": 50.0}})
d["nodes"].append({"name": "Back", "camera": len(d["cameras"]) - 1, "translation": [0.0, 1.7, 8.0],
                   "rotation": [0, 1, 0, 0]})
d["scenes"][0]["nodes"].append(len(d["nodes"]) - 1)
json.dump(d, open(p, "w"))
EOP
expect_rc 0 "$APPLY" -v --lights "$T/l.json" --camera all --size 160x120 --report "$T/r.json" -o "$T/cams.exr" \
    "$T/room.gltf" "$M/Spot.exr" "$M/Behind.exr" "$M/Aside.exr"
expect_err "Aside.exr: its light's range (1.5 from 30, 1, -2) reaches nothing the cameras see: not read"
check "a map one of the cameras reaches is read" sh -c "! grep -q 'Behind.exr: its light' '$T/err'"
expect_err 'camera "Main": 1 of 2 maps left out'
check "report: mapsSkipped 1 for Main, 0 for Back" python3 -c "
import json, sys
r = json.load(open('$T/r.json'))
c = {x['name']: x['mapsSkipped'] for x in r['cameras']}
sys.exit(0 if c == {'Main': 1, 'Back': 0} else 1)"
check "report: the map not read is listed, read false; the others read true" python3 -c "
import json, sys
r = json.load(open('$T/r.json'))
m = {x['path'].split('/')[-1]: (x['read'], x['light'], x['type'], x['width'], x['height']) for x in r['maps']}
sys.exit(0 if m == {'Spot.exr': (True, 'Spot', 'spot', 64, 64), 'Behind.exr': (True, 'Behind', 'point', 64, 384),
                    'Aside.exr': (False, 'Aside', 'point', 64, 384)} else 1)"
# a view-dependent map for another camera is refused whether it is read or
# not (exit 3, the same message, nothing written); --allow-other-camera
# takes it
expect_rc 0 "$BAKE" -q --lights "$T/l.json" --light Aside --camera Back --size 32 -o "$T/vd/" "$T/room.gltf"
expect_rc 3 "$APPLY" -q --lights "$T/l.json" --camera Main --size 160x120 -o "$T/vd.exr" "$T/room.gltf" \
    "$T/vd/Aside.exr"
cp "$T/err" "$T/err-vd-unread"
expect_err "Aside.exr: a view-dependent map for camera \"Back\""
check "view-dependent map of another camera, not read: no output written" test ! -e "$T/vd.exr"
expect_rc 3 "$APPLY" -q --lights "$T/l.json" --camera Main --size 160x120 --masks "$T/mvd" -o "$T/vd.exr" \
    "$T/room.gltf" "$T/vd/Aside.exr"
check "view-dependent map of another camera: the same message read or not" cmp -s "$T/err" "$T/err-vd-unread"
expect_rc 0 "$APPLY" -q --allow-other-camera --lights "$T/l.json" --camera Main --size 160x120 -o "$T/vd.exr" \
    "$T/room.gltf" "$T/vd/Aside.exr"
expect_rc 0 "$APPLY" -q --lights "$T/l.json" --camera Main --size 160x120 -o "$T/main1.exr" "$T/room.gltf" \
    "$M/Spot.exr"
check "Main's image is that of Spot alone" cmp -s "$T/cams-Main.exr" "$T/main1.exr"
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
# A map not read is still checked against the scene, from its header: a
# stale one (its light moved since the bake, its range still out of view)
# gets the warning a read map gets, and with --strict the same error and
# exit status, and no output. The reference is the same map read (with
# --masks every map is read).
sed 's/"position": \[0, 1.7, 9.5\]/"position": [0, 1.7, 9.6]/' "$T/l.json" >"$T/moved.json"
check "the moved-light file differs" sh -c "! cmp -s '$T/l.json' '$T/moved.json'"
STALE='Behind.exr: light "Behind": elm:inputDigest does not match'
expect_rc 0 "$APPLY" -v --lights "$T/moved.json" --size 160x120 -o "$T/stale.exr" "$SCENE" "$M/Behind.exr"
expect_err "Behind.exr: its light's range (2 from 0, 1.7, 9.5) reaches nothing the camera sees: not read"
expect_err "warning: $M/$STALE"
expect_err "(--strict makes this an error)"
expect_rc 0 "$APPLY" --lights "$T/moved.json" --size 160x120 --masks "$T/mstale" -o "$T/stale-read.exr" "$SCENE" \
    "$M/Behind.exr"
expect_err "warning: $M/$STALE"
expect_rc 3 "$APPLY" -q --strict --lights "$T/moved.json" --size 160x120 -o "$T/strict.exr" "$SCENE" "$M/Spot.exr" \
    "$M/Behind.exr"
expect_err "$M/$STALE"
check "--strict, stale map not read: no warning but the error" sh -c "! grep -q 'warning:' '$T/err'"
check "--strict, stale map not read: no output written" test ! -e "$T/strict.exr"
cp "$T/err" "$T/err-unread"
expect_rc 3 "$APPLY" -q --strict --lights "$T/moved.json" --size 160x120 --masks "$T/mstrict" -o "$T/strict.exr" \
    "$SCENE" "$M/Spot.exr" "$M/Behind.exr"
check "--strict: the same message as for the map read" cmp -s "$T/err" "$T/err-unread"
check "--strict, stale map read: no output written" test ! -e "$T/strict.exr"
# its light not in the scene at all (no lights file): the same
expect_rc 0 "$APPLY" --size 160x120 -o "$T/nolight.exr" "$SCENE" "$M/Behind.exr"
expect_err "warning: $M/Behind.exr: light \"Behind\": its light is not in the scene (--strict makes this an error)"
expect_rc 3 "$APPLY" -q --strict --size 160x120 -o "$T/nolight-strict.exr" "$SCENE" "$M/Aside.exr"
expect_err "$M/Aside.exr: light \"Aside\": its light is not in the scene"
check "--strict, light not in the scene: no output written" test ! -e "$T/nolight-strict.exr"
# an up-to-date map not read gets no warning
expect_rc 0 "$APPLY" -q --strict --lights "$T/l.json" --size 160x120 -o "$T/fresh.exr" "$SCENE" "$M/Behind.exr"
check "an up-to-date map not read: no message" test ! -s "$T/err"
# a malformed header of a map not read is an error naming the file and the
# key (elm:biasSlope renamed, the length kept; elm:view intact, so the map
# is still out of reach), as it is when the map is read
python3 -c "
import sys
d = open(sys.argv[1], 'rb').read()
assert d.count(b'elm:biasSlope\\0') == 1
open(sys.argv[2], 'wb').write(d.replace(b'elm:biasSlope\\0', b'elm:biasSlopX\\0'))" "$M/Behind.exr" "$T/nobias.exr"
expect_rc 3 "$APPLY" -q --lights "$T/l.json" --size 160x120 -o "$T/bad.exr" "$SCENE" "$T/nobias.exr"
expect_err "$T/nobias.exr: metadata elm:biasSlope missing"
check "malformed header, map not read: no output written" test ! -e "$T/bad.exr"
# the views are resolved once: the aspect note (160x120 against the
# camera's 1.5) appears once, with maps read and not read
expect_rc 0 "$APPLY" -v --lights "$T/l.json" --size 160x120 -o "$T/note.exr" "$SCENE" "$M/Spot.exr" "$M/Behind.exr"
check "the aspect note appears once" test "$(grep -c 'note: camera "Main": the image.s aspect 160x120 differs' "$T/err")" -eq 1
summary reach
