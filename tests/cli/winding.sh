#!/bin/sh
# winding.sh - the final pass lights a double-sided surface with the
# shading normal glTF 2.0 prescribes ("the back-face must have its normals
# reversed before the lighting equation is evaluated", the back face by
# the triangle's winding), as elm-ref does, while the shadow test still
# looks from the side the camera sees. Three copies of samples/room.gltf,
# every material double-sided:
#   same:     as it is (normals agree with the winding);
#   flipped:  every NORMAL negated: the camera sees front faces whose
#             normals point away, so glTF lights nothing the camera sees
#             (elm-ref: black but for grazing pixels), while the masks
#             (visibility) are those of the room;
#   inverted: normals negated and every triangle's winding reversed: the
#             camera sees back faces, their normals reversed point back
#             at it, so the image is the room's own, bit for bit.
# Before, elm-apply turned the shading normal to the camera whatever the
# winding and lit "flipped" like the room (31x elm-ref's radiance).
. tests/cli/lib.inc
APPLY="$B/elm-apply"
REF="$B/elm-ref"
COMPARE="$B/elm-compare"
if ! command -v python3 >/dev/null 2>&1; then
    echo "SKIPPED: python3 not found: the winding cases did not run" >&2
    [ -n "$CI" ] && bad "python3 required in CI"
    summary winding
    exit $?
fi
for v in same flipped inverted; do
    mkdir -p "$T/$v"
    cp samples/room.gltf samples/room.bin samples/checker.png "$T/$v/"
    python3 - "$T/$v" "$v" <<'EOP'
import json, struct, sys
d, how = sys.argv[1], sys.argv[2]
g = json.load(open(d + '/room.gltf'))
b = bytearray(open(d + '/room.bin', 'rb').read())
def span(a):
    acc = g['accessors'][a]
    bv = g['bufferViews'][acc['bufferView']]
    return acc, bv.get('byteOffset', 0) + acc.get('byteOffset', 0), bv.get('byteStride', 0)
seen = set()
for m in g['meshes']:
    for p in m['primitives']:
        assert p.get('mode', 4) == 4
        n = p['attributes']['NORMAL']
        if how != 'same' and n not in seen:
            seen.add(n)
            acc, off, st = span(n)
            for i in range(acc['count']):
                o = off + i * (st or 12)
                struct.pack_into('<3f', b, o, *[-c for c in struct.unpack_from('<3f', b, o)])
        if how == 'inverted' and p['indices'] not in seen:
            seen.add(p['indices'])
            acc, off, st = span(p['indices'])
            assert acc['componentType'] == 5125
            for t in range(acc['count'] // 3):
                o = off + 12 * t
                i0, i1, i2 = struct.unpack_from('<3I', b, o)
                struct.pack_into('<3I', b, o, i0, i2, i1)
for mat in g['materials']:
    mat['doubleSided'] = True
open(d + '/room.bin', 'wb').write(b)
json.dump(g, open(d + '/room.gltf', 'w'))
EOP
    expect_rc 0 "$BAKE" -q --size 256 -o "$T/$v/m/" "$T/$v/room.gltf"
    for sh in exact gpu; do
        expect_rc 0 "$APPLY" -q --shade $sh --size 160x120 --masks "$T/$v/k-$sh" -o "$T/$v/$sh.exr" "$T/$v/room.gltf" \
            "$T/$v/m/Spot.exr" "$T/$v/m/Bulb.exr"
    done
    expect_rc 0 "$REF" -q --size 160x120 --masks "$T/$v/kr" -o "$T/$v/ref.exr" "$T/$v/room.gltf"
done
# mean radiance of an image (R+G+B over pixels), by oiiotool
mean() { oiiotool "$1" --printstats 2>/dev/null | awk '/Stats Avg/ {print $3 + $4 + $5}'; }
if command -v oiiotool >/dev/null 2>&1; then
    ms=$(mean "$T/same/exact.exr"); mf=$(mean "$T/flipped/exact.exr"); mg=$(mean "$T/flipped/gpu.exr")
    mr=$(mean "$T/flipped/ref.exr")
    echo "mean radiance: same $ms, flipped $mf (gpu $mg), elm-ref flipped $mr" >&2
    check "flipped normals: elm-apply lights almost nothing (mean < 0.2 % of the room's)" \
        awk -v a="$mf" -v b="$ms" 'BEGIN {exit !(b > 0 && a < 0.002 * b)}'
    check "flipped normals: --shade gpu likewise" awk -v a="$mg" -v b="$ms" 'BEGIN {exit !(b > 0 && a < 0.002 * b)}'
    check "flipped normals: elm-ref likewise (the independent reading of glTF)" \
        awk -v a="$mr" -v b="$ms" 'BEGIN {exit !(b > 0 && a < 0.002 * b)}'
else
    echo "SKIPPED: oiiotool not found: the mean-radiance cases did not run" >&2
    [ -n "$CI" ] && bad "oiiotool required in CI"
fi
# the shadow test is the room's: the masks agree with elm-ref's as on the room
for v in same flipped; do
    expect_rc 0 "$COMPARE" "$T/$v/ref.exr" "$T/$v/exact.exr" "$T/$v/kr/Spot.png" "$T/$v/k-exact/Spot.png" \
        "$T/$v/kr/Bulb.png" "$T/$v/k-exact/Bulb.png"
    check "$v: masks within 1 % of elm-ref's" awk '/mask[01]_mismatch_pct/ {n++; if ($2 > 1.0) bad = 1}
        END {exit !(n == 2 && !bad)}' "$T/out"
done
check "flipped normals: the masks are the room's" cmp -s "$T/same/k-exact/Spot.png" "$T/flipped/k-exact/Spot.png"
# inside out but consistent: the room's image, bit for bit, on both paths
for sh in exact gpu; do
    expect_rc 0 "$COMPARE" "$T/same/$sh.exr" "$T/inverted/$sh.exr"
    check "inverted winding and normals ($sh): the room's radiance" awk '$1 == "rel_rmse" {found = 1; if ($2 > 0) bad = 1}
        END {exit !(found && !bad)}' "$T/out"
done
summary winding
