# CLI tests of projected light textures ("texture" in a light file, elm(5)):
# bad input (unknown, escaping, malformed, truncated, bomb, wrong cube
# count) is refused with the file and the light named and nothing written;
# the map records the cookie and rebakes when it changes; a white cookie
# changes no pixel; --pipeline paper refuses; elm-apply matches elm-ref.
# The positions are checked analytically in tests/unit/test_cookie.c.
. tests/cli/lib.inc
APPLY="$B/elm-apply"
REF="$B/elm-ref"
CMP="$B/elm-compare"
D="$T/scene"
mkdir -p "$D/sub" "$T/outside"
python3 - "$D" <<'PY'
import base64, json, os, struct, sys, zlib
out = sys.argv[1]
def chunk(t, d):
    return struct.pack('>I', len(d)) + t + d + struct.pack('>I', zlib.crc32(t + d) & 0xffffffff)
def png(name, w, h, px):
    raw = b''.join(b'\0' + b''.join(bytes(px(x, y)) for x in range(w)) for y in range(h))
    data = (b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', w, h, 8, 2, 0, 0, 0)) +
            chunk(b'IDAT', zlib.compress(raw)) + chunk(b'IEND', b''))
    open(os.path.join(out, name), 'wb').write(data)
    return data
png('white.png', 8, 8, lambda x, y: (255, 255, 255))
png('dot.png', 8, 8, lambda x, y: (255, 255, 255) if (x, y) == (5, 2) else (0, 0, 0))
png('sub/checker.png', 8, 8, lambda x, y: (255, 200, 120) if (x + y) % 2 else (40, 40, 40))
png('equi.png', 16, 8, lambda x, y: (255, 255, 255) if y > 4 else (60, 60, 60))
for f in ['px', 'nx', 'py', 'ny', 'pz', 'nz']:
    png(f + '.png', 8, 8, lambda x, y: (255, 255, 255) if (x // 2 + y // 2) % 2 else (20, 20, 20))
png('rect.png', 8, 4, lambda x, y: (0, 0, 0))
d = png('full.png', 8, 8, lambda x, y: (1, 2, 3))
open(os.path.join(out, 'trunc.png'), 'wb').write(d[:len(d) - 20])
open(os.path.join(out, 'text.png'), 'wb').write(b'not an image at all\n')
# a decompression bomb: 31 bytes of header declaring 16000 x 16000 RGB,
# 1 GB as RGBA; the cost bound refuses it from the header
open(os.path.join(out, 'bomb.png'), 'wb').write(b'\x89PNG\r\n\x1a\n' +
    chunk(b'IHDR', struct.pack('>IIBBBBB', 16000, 16000, 8, 2, 0, 0, 0)) +
    chunk(b'IDAT', zlib.compress(b'\0' * 65536)) + chunk(b'IEND', b''))
pos = struct.pack('<12f', -2, 0, -2, -2, 0, 2, 2, 0, 2, 2, 0, -2)
nrm = struct.pack('<12f', *([0, 1, 0] * 4))
buf = pos + nrm + struct.pack('<6H', 0, 1, 2, 0, 2, 3)
g = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0, 1]}],
     "nodes": [{"mesh": 0}, {"camera": 0, "translation": [0.3, 4, 2.5], "rotation": [-0.3826834, 0, 0, 0.9238795]}],
     "cameras": [{"type": "perspective", "perspective": {"yfov": 0.9, "znear": 0.1, "zfar": 20}}],
     "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2, "material": 0}]}],
     "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.8, 1], "metallicFactor": 0}}],
     "buffers": [{"byteLength": len(buf), "uri": "data:application/octet-stream;base64," + base64.b64encode(buf).decode()}],
     "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48}, {"buffer": 0, "byteOffset": 48, "byteLength": 48},
                     {"buffer": 0, "byteOffset": 96, "byteLength": 12}],
     "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-2, 0, -2], "max": [2, 0, 2]},
                   {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"},
                   {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}]}
json.dump(g, open(os.path.join(out, 'plane.gltf'), 'w'))
PY
cp "$D/dot.png" "$T/outside/dot.png"
ln -s "$T/outside/dot.png" "$D/link.png"
PLANE="$D/plane.gltf"

# lights FILE NAME TYPE EXTRA: a light file with one light
lights() {
    case $3 in
    spot) place='"position": [0, 2, 0], "direction": [0, -1, 0], "up": [0, 0, -1], "spot": { "innerConeAngle": 0.45, "outerConeAngle": 0.5 }' ;;
    point) place='"position": [0, 2, 0]' ;;
    *) place='"direction": [0, -1, 0], "up": [0, 0, -1]' ;;
    esac
    printf '{ "lights": [ { "name": "%s", "type": "%s", "intensity": 10, %s, %s } ] }\n' "$2" "$3" "$place" "$4" >"$1"
}

# --- bad input: exit 3 (6 for a limit), file and light named, nothing written ---
refused() {     # refused RC WHAT TEXT...: the last bake was refused as it should be
    rc=$1; what=$2; shift 2
    check "$what: exit $rc (got $last_rc)" test "$last_rc" -eq "$rc"
    for t in "$@"; do expect_err "$t"; done
    check "$what: nothing written" test ! -e "$T/x.exr"
}
lights "$D/l.json" Key spot '"texture": "missing.png"'
run "$BAKE" --lights "$D/l.json" --light Key -o "$T/x.exr" "$PLANE"
refused 3 "unknown file" 'l.json:1:' 'lights[0] "Key": texture '"'"'missing.png'"'"': cannot open: No such file'
lights "$D/l.json" Key spot '"texture": "../outside/dot.png"'
run "$BAKE" --lights "$D/l.json" --light Key -o "$T/x.exr" "$PLANE"
refused 3 "'..' path" 'lights[0] "Key": texture '"'"'../outside/dot.png'"'"' contains a '"'"'..'"'"' segment'
lights "$D/l.json" Key spot "\"texture\": \"$T/outside/dot.png\""
run "$BAKE" --lights "$D/l.json" --light Key -o "$T/x.exr" "$PLANE"
refused 3 "absolute path" 'lights[0] "Key": texture' 'is an absolute path'
lights "$D/l.json" Key spot '"texture": "link.png"'
run "$BAKE" --lights "$D/l.json" --light Key -o "$T/x.exr" "$PLANE"
refused 3 "symbolic link out" 'lights[0] "Key": texture '"'"'link.png'"'"' resolves to' "outside the light file's folder"
lights "$D/l.json" Key spot '"texture": "trunc.png"'
run "$BAKE" --lights "$D/l.json" --light Key -o "$T/x.exr" "$PLANE"
refused 3 "truncated PNG" 'lights[0] "Key": texture '"'"'trunc.png'"'"': corrupt PNG'
lights "$D/l.json" Key spot '"texture": "text.png"'
run "$BAKE" --lights "$D/l.json" --light Key -o "$T/x.exr" "$PLANE"
refused 3 "not an image" 'lights[0] "Key": texture '"'"'text.png'"'"': not a PNG or JPEG image'
lights "$D/l.json" Key spot '"texture": "bomb.png"'
run "$BAKE" --lights "$D/l.json" --light Key -o "$T/x.exr" "$PLANE"
refused 6 "decompression bomb" 'lights[0] "Key": texture '"'"'bomb.png'"'"': image is 16000x16000: it would cost'
lights "$D/l.json" Key spot '"texture": "dot.png"'
run "$BAKE" --lights "$D/l.json" --light Key --limit texture-bytes=500 -o "$T/x.exr" "$PLANE"
refused 6 "texture budget" 'texture-bytes'
lights "$D/l.json" Bulb point '"texture": ["px.png", "nx.png", "py.png", "ny.png", "pz.png"]'
run "$BAKE" --lights "$D/l.json" --light Bulb -o "$T/x.exr" "$PLANE"
refused 3 "five cube faces" 'lights[0] "Bulb": texture must be a file name, an array of 6 file names'
lights "$D/l.json" Bulb point '"texture": ["px.png", "nx.png", "rect.png", "ny.png", "pz.png", "nz.png"]'
run "$BAKE" --lights "$D/l.json" --light Bulb -o "$T/x.exr" "$PLANE"
refused 3 "a non-square face" 'lights[0] "Bulb": texture[2] '"'"'rect.png'"'"' is 8x4: the six cube faces must be square'
lights "$D/l.json" Key spot '"texture": ["px.png", "nx.png", "py.png", "ny.png", "pz.png", "nz.png"]'
run "$BAKE" --lights "$D/l.json" --light Key -o "$T/x.exr" "$PLANE"
refused 3 "a cube on a spot" 'lights[0] "Key": texture: six images (a cube) are for point lights only'
lights "$D/l.json" Sun directional '"texture": "dot.png"'
run "$BAKE" --lights "$D/l.json" --light Sun -o "$T/x.exr" "$PLANE"
refused 3 "directional without extent" 'lights[0] "Sun": a directional light'"'"'s texture needs textureExtent'
lights "$D/l.json" Key spot '"textureScale": 2'
run "$BAKE" --lights "$D/l.json" --light Key -o "$T/x.exr" "$PLANE"
refused 3 "textureScale without texture" 'lights[0] "Key": textureScale needs a texture'
lights "$D/l.json" Key spot '"texture": "dot.png", "textureExtent": [1, 1]'
run "$BAKE" --lights "$D/l.json" --light Key -o "$T/x.exr" "$PLANE"
refused 3 "extent on a spot" 'textureExtent is for directional lights only'
# the other commands read the same file the same way
lights "$D/l.json" Key spot '"texture": "missing.png"'
run "$REF" --lights "$D/l.json" -o "$T/x.exr" "$PLANE"
refused 3 "elm-ref: unknown file" 'lights[0] "Key": texture '"'"'missing.png'"'"''

cat >"$D/all.json" <<'JSON'
{ "lights": [
  { "name": "Key", "type": "spot", "position": [0, 2, 0], "direction": [0, -1, 0], "up": [0, 0, -1], "intensity": 10,
    "spot": { "innerConeAngle": 0.4, "outerConeAngle": 0.5 }, "texture": "sub/checker.png", "textureScale": [1, 0.8, 1.2] },
  { "name": "Bulb", "type": "point", "position": [0.5, 1.5, 0.5], "intensity": 3,
    "texture": ["px.png", "nx.png", "py.png", "ny.png", "pz.png", "nz.png"] },
  { "name": "Globe", "type": "point", "position": [-1, 1, -1], "intensity": 2, "texture": "equi.png" },
  { "name": "Sun", "type": "directional", "direction": [0.3, -1, 0.2], "intensity": 1,
    "texture": "sub/checker.png", "textureExtent": [1.5, 1.5] } ] }
JSON

# --- a cookie light: metadata, up-to-date skip, rebake on change ---
lights "$D/l.json" Key spot '"texture": "sub/checker.png"'
expect_rc 0 "$BAKE" -q --lights "$D/l.json" --light Key --size 256 -o "$T/key.exr" "$PLANE"
run exrheader "$T/key.exr"
expect_out 'elm:cookie (type string): "sub/checker.png"'
expect_out 'elm:cookieDigest'
expect_rc 0 "$BAKE" -v --lights "$D/l.json" --light Key --size 256 -o "$T/key.exr" "$PLANE"
expect_err "is up to date"
expect_rc 0 "$APPLY" -v --lights "$D/l.json" --size 32x32 -o "$T/k.exr" "$PLANE" "$T/key.exr"
expect_err 'light "Key" (spot, 256x256): input digest matches the scene'
cp "$D/dot.png" "$D/sub/checker.png"       # same name, new pixels
expect_rc 0 "$APPLY" -v --lights "$D/l.json" --size 32x32 -o "$T/k.exr" "$PLANE" "$T/key.exr"
expect_err 'light "Key": elm:inputDigest does not match'
expect_rc 0 "$BAKE" -v --lights "$D/l.json" --light Key --size 256 -o "$T/key.exr" "$PLANE"
check "a changed cookie rebakes" sh -c "! grep -q 'is up to date' '$T/err'"
python3 - "$D/sub/checker.png" <<'PY'
import struct, sys, zlib
def chunk(t, d):
    return struct.pack('>I', len(d)) + t + d + struct.pack('>I', zlib.crc32(t + d) & 0xffffffff)
raw = b''.join(b'\0' + b''.join(bytes((255, 200, 120) if (x + y) % 2 else (40, 40, 40)) for x in range(8)) for y in range(8))
open(sys.argv[1], 'wb').write(b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', 8, 8, 8, 2, 0, 0, 0)) +
    chunk(b'IDAT', zlib.compress(raw)) + chunk(b'IEND', b''))
PY
expect_rc 0 "$BAKE" -q --lights "$D/l.json" --light Key --size 256 -o "$T/key.exr" "$PLANE"
# the depfile lists the texture files with the light file
expect_rc 0 "$BAKE" -q --force -M "$T/key.d" --lights "$D/all.json" --light Bulb --light Key --size 16 -o "$T/deps/" "$PLANE"
for f in sub/checker.png px.png nx.png py.png ny.png pz.png nz.png; do
    check "depfile lists $f" grep -q "$(cd "$D" && pwd -P)/$f" "$T/key.d"
done
run exrheader "$T/deps/Bulb.exr"
expect_out 'elm:cookie (type string): "px.png, nx.png, py.png, ny.png, pz.png, nz.png"'

# --- a white cookie changes no pixel (RGB, A and the incident layer) ---
lights "$D/w.json" Key spot '"texture": "white.png"'
lights "$D/n.json" Key spot '"color": [1, 1, 1]'
expect_rc 0 "$BAKE" -q --lights "$D/w.json" --light Key --size 128 -o "$T/white.exr" "$PLANE"
expect_rc 0 "$BAKE" -q --lights "$D/n.json" --light Key --size 128 -o "$T/none.exr" "$PLANE"
run oiiotool "$T/white.exr" "$T/none.exr" --fail 0 --diff
check "white cookie = no cookie, every channel" grep -q "PASS" "$T/out"
run exrheader "$T/none.exr"
check "no cookie: no elm:cookie" sh -c "! grep -q 'elm:cookie' '$T/out'"

# --- the paper's pipeline has no per-pixel light colour ---
run "$BAKE" --pipeline paper --lights "$D/l.json" --light Key -o "$T/x.exr" "$PLANE"
refused 3 "--pipeline paper" 'light "Key": its texture (sub/checker.png) is not supported by --pipeline paper'

# --- elm-apply against elm-ref, from the scene's camera ---
# (checker on the spot, cube faces on a point light, an equirect on
# another, a checker over 1.5 m on a directional light)
expect_rc 0 "$BAKE" -q --lights "$D/all.json" --size 1024 -o "$T/maps/" "$PLANE"
expect_rc 0 "$APPLY" -q --size 320x240 --masks "$T/am" -o "$T/app.exr" "$PLANE" \
    "$T/maps/Key.exr" "$T/maps/Bulb.exr" "$T/maps/Globe.exr" "$T/maps/Sun.exr"
expect_rc 0 "$REF" -q --lights "$D/all.json" --size 320x240 --masks "$T/rm" -o "$T/ref.exr" "$PLANE"
expect_rc 0 "$CMP" "$T/ref.exr" "$T/app.exr" "$T/rm/Key.png" "$T/am/Key.png" "$T/rm/Bulb.png" "$T/am/Bulb.png" \
    "$T/rm/Globe.png" "$T/am/Globe.png" "$T/rm/Sun.png" "$T/am/Sun.png"
cp "$T/out" "$T/cmp"
metric() { awk -v k="$1" '$1 == k { print $2 }' "$T/cmp"; }
lt() { awk -v a="$1" -v b="$2" 'BEGIN { exit !(a < b) }'; }
echo "cookie.sh: elm-apply vs elm-ref, 4 cookie lights: relative RMSE outside the edge band $(metric rel_rmse_out)"
check "elm-apply vs elm-ref: relative RMSE outside the band < 2% ($(metric rel_rmse_out))" lt "$(metric rel_rmse_out)" 0.02
check "no NaN" test "$(metric nan)" -eq 0

summary cookie.sh
