# Maps holding NaN or infinity in any layer (issue 10; the fuzz_apply
# finding tests/fuzz/regress/apply/nonfinite-rgb-reached-the-composite.bin):
# elm_map_read refuses them, naming the layer and the texel, so neither
# elm-apply nor a library user composites a non-finite pixel. The maps are
# real bakes of samples/room.gltf, rewritten uncompressed by oiiotool and
# patched one float at a time here. An A of +inf or NaN that is not the
# map's empty value is refused too; the empty value itself is accepted.
. tests/cli/lib.inc
APPLY="$B/elm-apply"
SCENE=samples/room.gltf

if ! command -v python3 >/dev/null 2>&1 || ! command -v oiiotool >/dev/null 2>&1; then
    echo "SKIPPED: python3 or oiiotool not found: the non-finite map cases did not run" >&2
    [ -n "$CI" ] && bad "python3 and oiiotool are required in CI"
    summary nonfinite
    exit
fi
expect_rc 0 "$BAKE" -q --size 8 --format exr-float -o "$T/bk" "$SCENE"
expect_rc 0 oiiotool "$T/bk/Bulb.exr" --compression none -o "$T/raw.exr"
expect_rc 0 "$APPLY" -q -o "$T/ok.exr" --size 8x6 "$SCENE" "$T/raw.exr"

# patch OUT CHANNEL X Y VALUE: raw.exr with one float of CHANNEL at texel
# (X, Y) of the first face replaced (scanline blocks of one line, float
# channels: the layout of an uncompressed scanline EXR)
patch() {
    python3 - "$T/raw.exr" "$@" <<'PY'
import struct, sys
src, out, chan, x, y, val = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), int(sys.argv[5]), float(sys.argv[6])
d = bytearray(open(src, "rb").read())
p, chans, dw = 8, [], None
while d[p] != 0:                                    # header attributes
    e = d.index(0, p); name = d[p:e].decode(); p = e + 1
    e = d.index(0, p); typ = d[p:e].decode(); p = e + 1
    size, = struct.unpack_from("<i", d, p); p += 4
    v = d[p:p + size]; p += size
    if name == "channels":
        q = 0
        while v[q] != 0:
            e = v.index(0, q); chans.append((v[q:e].decode(), struct.unpack_from("<i", v, e + 1)[0])); q = e + 17
    elif name == "dataWindow":
        dw = struct.unpack_from("<4i", v)
    elif name == "compression":
        assert v[0] == 0, "not uncompressed"
p += 1
w = dw[2] - dw[0] + 1
assert all(t == 2 for _, t in chans), "not all float"
off, = struct.unpack_from("<Q", d, p + 8 * y)       # line y's block
c = [n for n, _ in chans].index(chan)
struct.pack_into("<f", d, off + 8 + 4 * (c * w + x), val)
open(out, "wb").write(bytes(d))
PY
}

refused() {   # refused NAME LAYER: elm-apply exits 3, names file, layer and texel, writes nothing
    expect_rc 3 "$APPLY" -q -o "$T/out-$1.exr" --size 8x6 "$SCENE" "$T/$1.exr"
    expect_err "$T/$1.exr: the map holds non-finite values (layer $2, texel 3,2)"
    check "$1: no output written" test ! -e "$T/out-$1.exr"
}
patch "$T/nan-r.exr" R 3 2 nan;          refused nan-r RGB
patch "$T/inf-g.exr" G 3 2 inf;          refused inf-g RGB
patch "$T/inf-a.exr" A 3 2 inf;          refused inf-a A
patch "$T/nan-inc.exr" incident.B 3 2 nan; refused nan-inc incident
patch "$T/inf-inc.exr" incident.R 3 2 -inf; refused inf-inc incident
# the map's empty value (-1 for exr-float) in A is not a defect
patch "$T/empty-a.exr" A 3 2 -1
expect_rc 0 "$APPLY" -q -o "$T/empty.exr" --size 8x6 "$SCENE" "$T/empty-a.exr"
# a large but finite value is accepted as it is
patch "$T/big.exr" R 3 2 3e38
expect_rc 0 "$APPLY" -q -o "$T/big-out.exr" --size 8x6 "$SCENE" "$T/big.exr"
summary nonfinite
