#!/bin/sh
# format-doc.sh - elm(5) lists exactly the metadata keys elm-bake writes:
# every key of a baked EXR (exrheader) and PNG (its tEXt chunks) is an
# item of the page's Metadata list, and every item of that list is in one
# of them; the PNG keys are those elm(5) marks as PNG, in file order.
. tests/cli/lib.inc

PAGE=man/elm.5
expect_rc 0 "$BAKE" -q --size 8 -o "$T/maps" samples/room.gltf
expect_rc 0 "$BAKE" -q --size 8 --light Spot --format png16 -o "$T/spot.png" samples/room.gltf

# the documented keys: the items of .Ss Metadata, up to the next .Ss
doc_keys() {
    sed -n '/^\.Ss Metadata/,/^\.Ss /p' "$PAGE" |
        sed -n 's/^\.It Cm \([^ ]*\) , Cm \([^ ]*\).*/\1 \2/p; t; s/^\.It Cm \([^ ]*\).*/\1/p' | tr ' ' '\n'
}
doc_keys | sort -u >"$T/doc"
check "elm(5) lists metadata keys" [ "$(wc -l <"$T/doc")" -ge 20 ]

# keys written: elm:* and the standard attributes elm(5) names
exrheader "$T/maps/Spot.exr" | sed -n 's/^\([A-Za-z:]*\) (type .*/\1/p' |
    grep -E '^(elm:|chromaticities$|worldToCamera$|worldToNDC$)' >"$T/exr"
strings "$T/spot.png" | grep -o 'tEXtelm:[A-Za-z]*' | sed 's/^tEXt//' >"$T/png"
check "the EXR has elm: keys" [ "$(grep -c '^elm:' "$T/exr")" -ge 15 ]
check "the PNG has elm: keys" [ "$(grep -c '^elm:' "$T/png")" -ge 15 ]
for k in $(cat "$T/exr" "$T/png" | sort -u); do
    check "key $k, written by elm-bake, is documented in elm(5)" grep -qx -- "$k" "$T/doc"
done
# the keys only the paper's pipeline writes
expect_rc 0 "$BAKE" -q --size 8 --light Spot --pipeline paper --format png8 -o "$T/paper.png" samples/room.gltf
strings "$T/paper.png" | grep -o 'tEXtelm:[A-Za-z]*' | sed 's/^tEXt//' >"$T/paperkeys"
check "a paper map has elm:pipeline" grep -qx 'elm:pipeline' "$T/paperkeys"
# the keys only a light with a projected texture writes
cp samples/checker.png "$T/checker.png"
printf '{ "lights": [ { "name": "Spot", "texture": "checker.png" } ] }\n' >"$T/cookie.json"
expect_rc 0 "$BAKE" -q --size 8 --light Spot --lights "$T/cookie.json" --format png8 -o "$T/cookie.png" samples/room.gltf
strings "$T/cookie.png" | grep -o 'tEXtelm:[A-Za-z]*' | sed 's/^tEXt//' >>"$T/paperkeys"
check "a cookie map has elm:cookie" grep -qx 'elm:cookie' "$T/paperkeys"
# the keys only view-dependent (camera-aware) maps write
expect_rc 0 "$BAKE" -q --size 8 --light Spot --camera Main -o "$T/vd.exr" samples/room.gltf
expect_rc 0 "$BAKE" -q --size 8 --light Spot --camera Main --format png8 -o "$T/vd.png" samples/room.gltf
exrheader "$T/vd.exr" | sed -n 's/^\([A-Za-z:]*\) (type .*/\1/p' | grep '^elm:' >"$T/vdexr"
strings "$T/vd.png" | grep -o 'tEXtelm:[A-Za-z]*' | sed 's/^tEXt//' >"$T/vdpng"
check "a view-dependent map has elm:cameraPosition" grep -qx 'elm:cameraPosition' "$T/vdexr"
for k in $(cat "$T/vdexr" "$T/vdpng" | sort -u); do
    check "key $k, written by elm-bake --camera, is documented in elm(5)" grep -qx -- "$k" "$T/doc"
done
# the keys only maps baked with an environment write
python3 tests/tools/mkpng16.py "$T/env.png" 16 8 grad
expect_rc 0 "$BAKE" -q --size 8 --light Spot --camera Main --environment "$T/env.png" -o "$T/env.exr" samples/room.gltf
exrheader "$T/env.exr" | sed -n 's/^\([A-Za-z:]*\) (type .*/\1/p' | grep '^elm:' >>"$T/vdexr"
check "a map baked with an environment has elm:environment" grep -qx 'elm:environment' "$T/vdexr"
for k in $(cat "$T/vdexr" | sort -u); do
    check "key $k, written by elm-bake --environment, is documented in elm(5)" grep -qx -- "$k" "$T/doc"
done
check "elm(5) lists the reflection layer" grep -q '^\.It reflection\.R, reflection\.G, reflection\.B' "$PAGE"
doc_keys | grep -xF -f "$T/vdpng" >"$T/vd-order"
check "elm(5) lists a view-dependent PNG's keys in file order" cmp -s "$T/vd-order" "$T/vdpng"
cat "$T/exr" "$T/png" "$T/paperkeys" "$T/vdexr" "$T/vdpng" | sort -u >"$T/written"
for k in $(cat "$T/doc"); do
    check "key $k, documented in elm(5), is written by elm-bake" grep -qx -- "$k" "$T/written"
done
# the cube map's EXR has no worldToCamera/worldToNDC, as elm(5) says
exrheader "$T/maps/Bulb.exr" >"$T/bulb"
check "a cube map has no worldToCamera" sh -c "! grep -q '^worldToCamera' '$T/bulb'"
check "a cube map has elm:layout cube" grep -q 'elm:layout (type string): "cube"' "$T/bulb"
# file order: the page lists the keys in the order the PNG has them
doc_keys | grep -xF -f "$T/png" >"$T/doc-order"
check "elm(5) lists the PNG keys in file order" cmp -s "$T/doc-order" "$T/png"

summary format-doc
