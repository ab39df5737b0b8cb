#!/bin/sh
# viewdep.sh - camera-aware (view-dependent) bakes from the command line:
# elm-bake --camera/--eye, the maps' camera metadata and layers, file
# names, up-to-date checks, and elm-apply's pairing of maps and cameras
# (refusal of another camera's map, --allow-other-camera, --camera all).
# The scene is generated: a sphere on a plane, two cameras, a spot and a
# point light.
. tests/cli/lib.inc
APPLY="$B/elm-apply"

if ! command -v python3 >/dev/null 2>&1; then
    echo "SKIPPED: python3 not found: viewdep.sh generates its scene with it" >&2
    [ -n "$CI" ] && bad "python3 is required in CI"
    summary viewdep
    exit $?
fi

python3 - "$T/scene.gltf" <<'EOF'
import base64, json, math, struct, sys
pos, nrm, idx = [], [], []
def vert(p, n):
    pos.extend(p); nrm.extend(n); return len(pos) // 3 - 1
# the plane y = 0, 8 m square
q = [vert((x, 0.0, z), (0.0, 1.0, 0.0)) for x, z in ((-4, -4), (-4, 4), (4, 4), (4, -4))]
idx += [q[0], q[1], q[2], q[0], q[2], q[3]]
plane_n = 6
# a UV sphere of radius 0.5 at (0, 0.5, 0)
seg, rings, base = 48, 24, len(pos) // 3
for j in range(rings + 1):
    th = math.pi * j / rings
    for i in range(seg + 1):
        ph = 2 * math.pi * i / seg
        n = (math.sin(th) * math.cos(ph), math.cos(th), -math.sin(th) * math.sin(ph))
        vert((0.5 * n[0], 0.5 + 0.5 * n[1], 0.5 * n[2]), n)
for j in range(rings):
    for i in range(seg):
        a = base + j * (seg + 1) + i; b = a + seg + 1
        idx += [a, b, a + 1, a + 1, b, b + 1]
nv = len(pos) // 3
blob = struct.pack('<%df' % len(pos), *pos) + struct.pack('<%df' % len(nrm), *nrm) + struct.pack('<%dI' % len(idx), *idx)
lo = [min(pos[k::3]) for k in range(3)]; hi = [max(pos[k::3]) for k in range(3)]
def look(eye, target):
    # a node rotation looking from eye at target (up +Y), as a quaternion
    f = [t - e for t, e in zip(target, eye)]; l = math.sqrt(sum(c * c for c in f)); f = [c / l for c in f]
    z = [-c for c in f]; x = [1.0 * z[2], 0.0, -z[0]]; xl = math.sqrt(sum(c * c for c in x)); x = [c / xl for c in x]
    y = [z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0]]
    m = [[x[0], y[0], z[0]], [x[1], y[1], z[1]], [x[2], y[2], z[2]]]
    w = math.sqrt(max(0.0, 1 + m[0][0] + m[1][1] + m[2][2])) / 2
    return [(m[2][1] - m[1][2]) / (4 * w), (m[0][2] - m[2][0]) / (4 * w), (m[1][0] - m[0][1]) / (4 * w), w]
doc = {
  "asset": {"version": "2.0"},
  "extensionsUsed": ["KHR_lights_punctual"],
  "extensions": {"KHR_lights_punctual": {"lights": [
      {"name": "Spot", "type": "spot", "intensity": 40, "spot": {"innerConeAngle": 0.6, "outerConeAngle": 0.8}},
      {"name": "Bulb", "type": "point", "intensity": 20}]}},
  "buffers": [{"byteLength": len(blob), "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}],
  "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 12 * nv},
                  {"buffer": 0, "byteOffset": 12 * nv, "byteLength": 12 * nv},
                  {"buffer": 0, "byteOffset": 24 * nv, "byteLength": 4 * len(idx)}],
  "accessors": [{"bufferView": 0, "componentType": 5126, "count": nv, "type": "VEC3", "min": lo, "max": hi},
                {"bufferView": 1, "componentType": 5126, "count": nv, "type": "VEC3"},
                {"bufferView": 2, "componentType": 5125, "count": plane_n, "type": "SCALAR"},
                {"bufferView": 2, "byteOffset": 4 * plane_n, "componentType": 5125, "count": len(idx) - plane_n, "type": "SCALAR"}],
  "materials": [{"name": "floor", "pbrMetallicRoughness": {"baseColorFactor": [0.6, 0.6, 0.6, 1], "metallicFactor": 0, "roughnessFactor": 0.4}},
                {"name": "ball", "pbrMetallicRoughness": {"baseColorFactor": [0.9, 0.6, 0.3, 1], "metallicFactor": 1, "roughnessFactor": 0.3}}],
  "meshes": [{"name": "floor", "primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2, "material": 0}]},
             {"name": "ball", "primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 3, "material": 1}]}],
  "cameras": [{"name": "Front", "type": "perspective", "perspective": {"yfov": 0.8, "aspectRatio": 1.0, "znear": 0.1}},
              {"name": "Side", "type": "perspective", "perspective": {"yfov": 0.8, "aspectRatio": 1.0, "znear": 0.1}},
              {"name": "Top", "type": "orthographic", "orthographic": {"xmag": 3, "ymag": 3, "znear": 0.1, "zfar": 20}}],
  "nodes": [{"mesh": 0}, {"mesh": 1},
            {"name": "front", "camera": 0, "translation": [0, 2, 4], "rotation": look((0, 2, 4), (0, 0.3, 0))},
            {"name": "side", "camera": 1, "translation": [4, 1.5, 0.5], "rotation": look((4, 1.5, 0.5), (0, 0.3, 0))},
            {"name": "top", "camera": 2, "translation": [0, 6, 0], "rotation": [-0.7071068, 0, 0, 0.7071068]},
            {"name": "spot", "translation": [-1, 3, 1], "rotation": look((-1, 3, 1), (0, 0, 0)),
             "extensions": {"KHR_lights_punctual": {"light": 0}}},
            {"name": "bulb", "translation": [1.5, 2, -1], "extensions": {"KHR_lights_punctual": {"light": 1}}}],
  "scenes": [{"nodes": [0, 1, 2, 3, 4, 5, 6]}], "scene": 0}
json.dump(doc, open(sys.argv[1], "w"))
EOF
S="$T/scene.gltf"
check "the scene was generated" [ -s "$S" ]

chan() { exrheader "$1" | grep -c "^    $2, "; }
attr() { exrheader "$1" | grep "^$2 (type" ; }

# ---- without a camera: view-independent, Lambert, as before ----
expect_rc 0 "$BAKE" -q --size 64 -o "$T/vi" "$S"
check "view-independent: elm:model lambert" sh -c "exrheader '$T/vi/Spot.exr' | grep -q 'elm:model (type string): \"lambert\"'"
check "view-independent: elm:viewDependent 0" sh -c "exrheader '$T/vi/Spot.exr' | grep -q 'elm:viewDependent (type int): 0'"
check "view-independent: no specular layer" [ "$(chan "$T/vi/Spot.exr" specular.R)" -eq 0 ]
check "view-independent: no camera key" sh -c "! exrheader '$T/vi/Spot.exr' | grep -q elm:camera"

# ---- --camera all: one map per light and perspective camera, LIGHT.CAMERA.exr ----
expect_rc 0 "$BAKE" --size 64 --camera all -o "$T/all" "$S"
expect_err 'camera "Top" is orthographic: --camera all bakes no maps for it'
for f in Spot.Front Spot.Side Bulb.Front Bulb.Side; do
    check "--camera all wrote $f.exr" [ -f "$T/all/$f.exr" ]
done
check "only those four" [ "$(ls "$T/all" | wc -l)" -eq 4 ]
M="$T/all/Spot.Front.exr"
check "a view-dependent map says so" sh -c "exrheader '$M' | grep -q 'elm:viewDependent (type int): 1'"
check "its model is glTF's" sh -c "exrheader '$M' | grep -q 'elm:model (type string): \"gltf-metallic-roughness\"'"
check "it names its camera" sh -c "exrheader '$M' | grep -q 'elm:cameraName (type string): \"Front\"'"
check "it records the camera position" sh -c "exrheader '$M' | grep -q 'elm:cameraPosition (type v3d)'"
check "it records the camera matrices" sh -c "exrheader '$M' | grep -q 'elm:cameraView (type m44d)' && exrheader '$M' | grep -q 'elm:cameraProj (type m44d)'"
for c in diffuse.R diffuse.G diffuse.B specular.R specular.G specular.B incident.R; do
    check "the view-dependent map has channel $c" [ "$(chan "$M" $c)" -eq 1 ]
done
# the shadow channel is the view-independent bake's, bit for bit
oiiotool "$T/vi/Spot.exr" --ch A -o "$T/a_vi.exr" >/dev/null 2>&1
oiiotool "$M" --ch A -o "$T/a_vd.exr" >/dev/null 2>&1
check "the shadow channel equals the view-independent one" sh -c "oiiotool --diff --fail 0 --failpercent 0 '$T/a_vi.exr' '$T/a_vd.exr' >/dev/null 2>&1"
# RGB = diffuse + specular (in float maps: to float rounding)
expect_rc 0 "$BAKE" -q --size 64 --camera Front --light Spot --format exr-float -o "$T/float.exr" "$S"
F="$T/float.exr"
oiiotool "$F" --ch diffuse.R,diffuse.G,diffuse.B --chnames R,G,B "$F" --ch specular.R,specular.G,specular.B \
    --chnames R,G,B --add -o "$T/sum.exr" >/dev/null 2>&1
oiiotool "$F" --ch R,G,B -o "$T/rgb.exr" >/dev/null 2>&1
check "RGB = diffuse + specular" sh -c "oiiotool --diff --fail 1e-5 '$T/sum.exr' '$T/rgb.exr' >/dev/null 2>&1"
check "the specular layer is not empty" sh -c "oiiotool '$F' --ch specular.R --printstats 2>/dev/null | grep -Eq 'Max: 0*[0-9]*\.0*[1-9]'"
# the specular differs between the cameras; the shadow channel does not
oiiotool "$T/all/Spot.Side.exr" --ch specular.R -o "$T/s_side.exr" >/dev/null 2>&1
oiiotool "$M" --ch specular.R -o "$T/s_front.exr" >/dev/null 2>&1
check "the two cameras' specular layers differ" sh -c "! oiiotool --diff --fail 1e-4 '$T/s_side.exr' '$T/s_front.exr' >/dev/null 2>&1"

# ---- several cameras share each light's view-independent part, byte-identical to baking each alone ----
expect_rc 0 "$BAKE" -v --size 64 --camera all -o "$T/share" "$S"
expect_err 'light "Spot", camera "Side": shadow channel, incident layer and light-space G-buffer shared from camera "Front"'
expect_err 'light "Bulb", camera "Side": shadow channel, incident layer and light-space G-buffer shared from camera "Front"'
expect_err '2 cameras: 2 of the maps shared'
for c in Front Side; do
    expect_rc 0 "$BAKE" -q --size 64 --camera $c -o "$T/alone-$c" "$S"
    for l in Spot Bulb; do
        check "--camera all: $l.$c.exr is byte-identical to --camera $c alone" cmp -s "$T/share/$l.$c.exr" "$T/alone-$c/$l.exr"
    done
done
TC="$SCENES/ToyCar/glTF/ToyCar.gltf"
if [ -f "$TC" ]; then
    # textures, normal maps, a cube map; cameras 0 and 7 of its 8
    expect_rc 0 "$BAKE" -v --size 128 --lights tests/bench/toycar-lights.json --camera all -o "$T/tc-all" "$TC"
    expect_err '8 cameras: 14 of the maps shared'
    for c in 0 7; do
        expect_rc 0 "$BAKE" -q --size 128 --lights tests/bench/toycar-lights.json --camera $c -o "$T/tc-$c" "$TC"
        name=$(exrheader "$T/tc-$c/Key.exr" | sed -n 's/^elm:cameraName (type string): "\(.*\)"$/\1/p')
        for l in Key Fill; do
            f=$(ls "$T/tc-all" | grep -F "$l." | grep -F ".$name.exr" | head -1)
            check "ToyCar --camera all: $f is byte-identical to --camera $c alone" cmp -s "$T/tc-all/$f" "$T/tc-$c/$l.exr"
        done
    done
else
    echo "SKIPPED: $TC not found: the several-camera sharing is not checked on ToyCar" >&2
    [ -n "$CI" ] && bad "ToyCar is required in CI"
fi

# ---- one camera, by index: the file keeps the light's name ----
expect_rc 0 "$BAKE" -q --size 64 --camera 1 --light Spot -o "$T/one" "$S"
check "--camera 1: Spot.exr" [ -f "$T/one/Spot.exr" ]
check "--camera 1 is Side" sh -c "exrheader '$T/one/Spot.exr' | grep -q 'elm:cameraName (type string): \"Side\"'"
# up to date, then rebaked for another camera
expect_rc 0 "$BAKE" -v --size 64 --camera 1 --light Spot -o "$T/one" "$S"
expect_err "is up to date"
expect_rc 0 "$BAKE" -v --size 64 --camera 0 --light Spot -o "$T/one" "$S"
expect_err "its elm:inputDigest differs"
check "rebaked for Front" sh -c "exrheader '$T/one/Spot.exr' | grep -q 'elm:cameraName (type string): \"Front\"'"
# a view-independent map at the same path is not up to date for a camera bake
expect_rc 0 "$BAKE" -v --size 64 --light Spot -o "$T/one" "$S"
expect_err "differs"
check "back to Lambert" sh -c "exrheader '$T/one/Spot.exr' | grep -q 'elm:viewDependent (type int): 0'"

# ---- the paper's trick; PNG maps ----
expect_rc 0 "$BAKE" -q --size 64 --camera Front --specular paper --light Spot -o "$T/paper.exr" "$S"
check "--specular paper: elm:model paper-blinn-phong" sh -c "exrheader '$T/paper.exr' | grep -q 'paper-blinn-phong'"
expect_rc 0 "$BAKE" -q --size 64 --camera Front --light Spot -o "$T/vd.png" "$S"
check "a view-dependent PNG names its camera" sh -c "tr '\\000' ' ' <'$T/vd.png' | grep -aq 'elm:cameraName Front'"
check "a view-dependent PNG records the camera position" sh -c "tr '\\000' ' ' <'$T/vd.png' | grep -aq 'elm:cameraPosition 0 2 4'"

# ---- bad input ----
expect_rc 3 "$BAKE" -q --size 64 --camera Nope -o "$T/bad" "$S"
expect_err "Nope"
check "no camera: nothing written" [ ! -e "$T/bad" ] || [ -z "$(ls "$T/bad")" ]
expect_rc 3 "$BAKE" -q --size 64 --camera Top -o "$T/bad" "$S"
expect_err "orthographic"
check "an orthographic camera: nothing written" [ ! -e "$T/bad" ] || [ -z "$(ls "$T/bad")" ]
expect_rc 2 "$BAKE" -q --size 64 --specular gltf -o "$T/bad2" "$S"
expect_err "--specular needs a camera"
expect_rc 2 "$BAKE" -q --size 64 --specular phong --camera 0 -o "$T/bad2" "$S"
expect_rc 2 "$BAKE" -q --size 64 --camera 0 --eye 1,1,1 --target 0,0,0 -o "$T/bad2" "$S"
expect_rc 2 "$BAKE" -q --size 64 --camera 0 --pipeline paper -o "$T/bad2" "$S"
check "bad options: nothing written" [ ! -e "$T/bad2" ]

# ---- elm-apply: the map's camera only ----
expect_rc 0 "$APPLY" -q --camera Front --size 64 -o "$T/front.exr" "$S" "$M"
check "applied from its camera" [ -s "$T/front.exr" ]
expect_rc 3 "$APPLY" -q --camera Side --size 64 -o "$T/side.exr" "$S" "$M"
expect_err "$M"
expect_err '"Front"'
expect_err '"Side"'
check "refused: nothing written" [ ! -e "$T/side.exr" ]
expect_rc 3 "$APPLY" -q --eye 3,3,3 --target 0,0,0 --size 64 -o "$T/eye.exr" "$S" "$M"
check "refused for --eye: nothing written" [ ! -e "$T/eye.exr" ]
expect_rc 0 "$APPLY" --camera Side --size 64 --allow-other-camera -o "$T/side.exr" "$S" "$M"
expect_err "--allow-other-camera"
check "--allow-other-camera applies it" [ -s "$T/side.exr" ]
# an --eye bake is for that eye
expect_rc 0 "$BAKE" -q --size 64 --eye 3,3,3 --target 0,0,0 --light Spot -o "$T/eye.exr" "$S"
expect_rc 0 "$APPLY" -q --eye 3,3,3 --target 0,0,0 --size 64 -o "$T/eyeimg.exr" "$S" "$T/eye.exr"

# ---- --camera all pairs maps and cameras; masks as the view-independent bake's ----
expect_rc 0 "$APPLY" -v --camera all --size 64 --masks "$T/masks" -o "$T/img.exr" "$S" "$T"/all/*.exr
check "--camera all: one image per camera" [ -s "$T/img-Front.exr" ] && [ -s "$T/img-Side.exr" ] && [ -s "$T/img-Top.exr" ]
expect_err "2 of 4 maps are for it"
# the maps' headers say they are glTF maps: the scene is loaded once, with
# the material textures the camera's BRDF needs (no second load)
check "glTF maps: the scene is loaded once" sh -c "[ \$(grep -c '^elm-apply: load:' '$T/err') -eq 1 ]"
check "glTF maps: no second load for the material textures" sh -c "! grep -q 's more for the' '$T/err'"
expect_rc 0 "$APPLY" -q --camera all --size 64 --masks "$T/masks_vi" -o "$T/imgvi.exr" "$S" "$T/vi/Spot.exr" "$T/vi/Bulb.exr"
# maps in glob order Bulb.Front Bulb.Side Spot.Front Spot.Side: masks Bulb, Bulb-2, Spot, Spot-2
for pair in "Bulb-Front Bulb-Front" "Spot-Front Spot-Front" "Bulb-2-Side Bulb-Side" "Spot-2-Side Spot-Side"; do
    set -- $pair
    check "0 mask changes: $1 (view-dependent) = $2 (view-independent)" cmp -s "$T/masks/$1.png" "$T/masks_vi/$2.png"
done
check "a map for another camera: its mask is all 128" sh -c \
    "oiiotool '$T/masks/Spot-2-Front.png' --printstats 2>/dev/null | grep -q 'Max: 128 '"
# a view-dependent map no camera is at is refused with --camera all too
expect_rc 3 "$APPLY" -q --camera all --size 64 -o "$T/imgeye.exr" "$S" "$T/eye.exr"
check "refused: no image" [ ! -e "$T/imgeye-Front.exr" ]

# The accuracy against elm-ref --brdf gltf (six spheres, spot and point):
# tests/cli/viewdep_brdf.sh.

summary viewdep
