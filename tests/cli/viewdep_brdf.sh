#!/bin/sh
# viewdep_brdf.sh - accuracy of camera-aware (glTF metallic-roughness)
# results: elm-apply from the camera the maps were baked for, against
# elm-ref --brdf gltf (the ray-cast reference, written from the glTF
# specification), and the masks against a view-independent bake.
# Six spheres (front row dielectric, back row metal; roughness 0.1, 0.4,
# 0.8 left to right) on a floor, under a spot (map 2048) and a point light
# (cube 1024 per face), 600x400. Per sphere: elm-compare's relative RMSE
# outside the 1-pixel edge band (rel_rmse_out) over a crop around the
# sphere; all 12 must be <= 2 % (issue 8), and the masks must equal those
# of the view-independent bake of the same light (0 mask changes).
. tests/cli/lib.inc
APPLY="$B/elm-apply"

if ! command -v python3 >/dev/null 2>&1 || ! command -v oiiotool >/dev/null 2>&1; then
    echo "SKIPPED: python3 or oiiotool not found: viewdep_brdf.sh needs both" >&2
    [ -n "$CI" ] && bad "python3 and oiiotool are required in CI"
    summary viewdep_brdf
    exit $?
fi

cat >"$T/spheres.py" <<'EOF'
import base64, json, math, struct, sys
# six spheres (roughness 0.1, 0.4, 0.8; metallic 0 in front, 1 behind) on a floor
light = sys.argv[2]
pos, nrm, idx, prims = [], [], [], []
def vert(p, n):
    pos.extend(p); nrm.extend(n); return len(pos) // 3 - 1
def prim(first):
    prims.append((first, len(idx) - first))
q = [vert((x, 0.0, z), (0.0, 1.0, 0.0)) for x, z in ((-4, -4), (-4, 4), (4, 4), (4, -4))]
idx += [q[0], q[1], q[2], q[0], q[2], q[3]]
prim(0)
seg, rings = 96, 48
centres = []
for metal in (0, 1):
    for k, rough in enumerate((0.1, 0.4, 0.8)):
        c = (-1.1 + 1.1 * k, 0.45, 0.7 - 1.4 * metal)
        centres.append((c, metal, rough))
        first, base = len(idx), len(pos) // 3
        for j in range(rings + 1):
            th = math.pi * j / rings
            for i in range(seg + 1):
                ph = 2 * math.pi * i / seg
                n = (math.sin(th) * math.cos(ph), math.cos(th), -math.sin(th) * math.sin(ph))
                vert(tuple(c[a] + 0.45 * n[a] for a in range(3)), n)
        for j in range(rings):
            for i in range(seg):
                a = base + j * (seg + 1) + i; b = a + seg + 1
                idx += [a, b, a + 1, a + 1, b, b + 1]
        prim(first)
nv = len(pos) // 3
blob = struct.pack('<%df' % len(pos), *pos) + struct.pack('<%df' % len(nrm), *nrm) + struct.pack('<%dI' % len(idx), *idx)
lo = [min(pos[k::3]) for k in range(3)]; hi = [max(pos[k::3]) for k in range(3)]
def look(eye, target):
    f = [t - e for t, e in zip(target, eye)]; l = math.sqrt(sum(c * c for c in f)); f = [c / l for c in f]
    z = [-c for c in f]; x = [z[2], 0.0, -z[0]]; xl = math.sqrt(sum(c * c for c in x)); x = [c / xl for c in x]
    y = [z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0]]
    m = [[x[0], y[0], z[0]], [x[1], y[1], z[1]], [x[2], y[2], z[2]]]
    w = math.sqrt(max(0.0, 1 + m[0][0] + m[1][1] + m[2][2])) / 2
    return [(m[2][1] - m[1][2]) / (4 * w), (m[0][2] - m[2][0]) / (4 * w), (m[1][0] - m[0][1]) / (4 * w), w]
lights = {"spot": {"name": "Key", "type": "spot", "intensity": 60, "spot": {"innerConeAngle": 0.55, "outerConeAngle": 0.7}},
          "point": {"name": "Key", "type": "point", "intensity": 25}}
lnode = {"spot": {"translation": [0.6, 3.5, 2.5], "rotation": look((0.6, 3.5, 2.5), (0, 0.3, 0))},
         "point": {"translation": [0.8, 2.5, 2.0]}}[light]
lnode["extensions"] = {"KHR_lights_punctual": {"light": 0}}
acc = [{"bufferView": 0, "componentType": 5126, "count": nv, "type": "VEC3", "min": lo, "max": hi},
       {"bufferView": 1, "componentType": 5126, "count": nv, "type": "VEC3"}]
mats = [{"name": "floor", "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.5, 0.5, 1], "metallicFactor": 0, "roughnessFactor": 0.9}}]
meshes = []
for n, (first, count) in enumerate(prims):
    acc.append({"bufferView": 2, "byteOffset": 4 * first, "componentType": 5125, "count": count, "type": "SCALAR"})
    if n:
        c, metal, rough = centres[n - 1]
        mats.append({"name": "m%d r%.1f" % (metal, rough), "pbrMetallicRoughness": {"baseColorFactor": [0.9, 0.6, 0.3, 1], "metallicFactor": metal, "roughnessFactor": rough}})
    meshes.append({"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": len(acc) - 1, "material": n}]})
doc = {"asset": {"version": "2.0"}, "extensionsUsed": ["KHR_lights_punctual"],
       "extensions": {"KHR_lights_punctual": {"lights": [lights[light]]}},
       "buffers": [{"byteLength": len(blob), "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}],
       "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 12 * nv}, {"buffer": 0, "byteOffset": 12 * nv, "byteLength": 12 * nv},
                       {"buffer": 0, "byteOffset": 24 * nv, "byteLength": 4 * len(idx)}],
       "accessors": acc, "materials": mats, "meshes": meshes,
       "cameras": [{"name": "View", "type": "perspective", "perspective": {"yfov": 0.7, "aspectRatio": 1.5, "znear": 0.1}}],
       "nodes": [{"mesh": n} for n in range(len(meshes))] + [
           {"camera": 0, "translation": [0, 3.6, 3.6], "rotation": look((0, 3.6, 3.6), (0, 0.3, 0))}, lnode],
       "scenes": [{"nodes": list(range(len(meshes) + 2))}], "scene": 0}
json.dump(doc, open(sys.argv[1], "w"))
EOF
# elm-compare's rel_rmse_out over the crop WxH+X+Y of reference, image and masks
crop_rmse() {   # REF ELM REFMASK ELMMASK CROP
    for f in "$1" "$2" "$3" "$4"; do
        b=$(basename "$f"); oiiotool "$f" --cut "$5" -o "$T/crop-$b" >/dev/null 2>&1 || return 1
    done
    "$B/elm-compare" "$T/crop-$(basename "$1")" "$T/crop-$(basename "$2")" "$T/crop-$(basename "$3")" \
        "$T/crop-$(basename "$4")" | awk '/rel_rmse_out/ {print $2}'
}
rrmse() {   # REF ELM WxH+X+Y: relative RMSE of RGB over the whole crop, edge band included (printed only)
    e=$(oiiotool "$1" "$2" --sub --ch R,G,B --powc 2 --cut "$3" --printstats 2>/dev/null | awk '/Stats Avg/ {print $3 + $4 + $5}')
    r=$(oiiotool "$1" --ch R,G,B --powc 2 --cut "$3" --printstats 2>/dev/null | awk '/Stats Avg/ {print $3 + $4 + $5}')
    awk -v e="${e:-1}" -v r="${r:-0}" 'BEGIN { if (r > 0) printf "%.4f", sqrt(e / r); else print "nan" }'
}
for l in spot point; do
    sz=2048; [ $l = point ] && sz=1024
    P="$T/$l.gltf"
    python3 "$T/spheres.py" "$P" $l
    expect_rc 0 "$BAKE" -q --size $sz --camera View -o "$T/$l-vd.exr" "$P"
    expect_rc 0 "$BAKE" -q --size $sz -o "$T/$l-vi.exr" "$P"
    expect_rc 0 "$APPLY" -q --size 600x400 --masks "$T/$l-mvd" -o "$T/$l-apply.exr" "$P" "$T/$l-vd.exr"
    expect_rc 0 "$APPLY" -q --size 600x400 --masks "$T/$l-mvi" -o "$T/$l-applyvi.exr" "$P" "$T/$l-vi.exr"
    expect_rc 0 "$B/elm-ref" -q --brdf gltf --size 600x400 --masks "$T/$l-mref" -o "$T/$l-ref.exr" "$P"
    check "$l: 0 mask changes against the view-independent bake" cmp -s "$T/$l-mvd/Key.png" "$T/$l-mvi/Key.png"
    img=$("$B/elm-compare" "$T/$l-ref.exr" "$T/$l-apply.exr" "$T/$l-mref/Key.png" "$T/$l-mvd/Key.png" |
          awk '/rel_rmse_out/ {print $2}')
    line="$l (map $sz): whole image $img;"
    for c in 130x125+92+185:dielectric-0.1 130x125+235+183:dielectric-0.4 130x125+377+183:dielectric-0.8 \
             110x100+123+82:metal-0.1 110x100+245+80:metal-0.4 110x100+358+88:metal-0.8; do
        v=$(crop_rmse "$T/$l-ref.exr" "$T/$l-apply.exr" "$T/$l-mref/Key.png" "$T/$l-mvd/Key.png" "${c%%:*}")
        line="$line ${c#*:} ${v:-none} (RGB, band included: $(rrmse "$T/$l-ref.exr" "$T/$l-apply.exr" "${c%%:*}"))"
        check "$l: ${c#*:} sphere: relative RMSE ${v:-none} outside the edge band <= 2 % against elm-ref --brdf gltf" \
            awk -v v="${v:-1}" 'BEGIN { exit !(v + 0 <= 0.02) }'
    done
    echo "viewdep_brdf: relative RMSE outside the edge band against elm-ref --brdf gltf: $line"
    # the GPU shading path evaluates the same BRDF in float: within 0.5 % of the exact path, the same masks
    expect_rc 0 "$APPLY" -q --shade gpu --size 600x400 --masks "$T/$l-mgpu" -o "$T/$l-gpu.exr" "$P" "$T/$l-vd.exr"
    g=$("$B/elm-compare" "$T/$l-apply.exr" "$T/$l-gpu.exr" "$T/$l-mvd/Key.png" "$T/$l-mgpu/Key.png" |
        awk '/^rel_rmse / {print $2}')
    echo "viewdep_brdf: $l: --shade gpu against the exact path: relative RMSE $g"
    check "$l: --shade gpu within 0.5 % of the exact path ($g)" awk -v v="${g:-1}" 'BEGIN { exit !(v + 0 <= 0.005) }'
    check "$l: --shade gpu: the exact path's masks" sh -c "'$B/elm-maskdiff' '$T/$l-mvd/Key.png' '$T/$l-mgpu/Key.png' | grep -q '^0 '"
done

# elm:incidentRule: the glTF maps record it; one without it (an older
# elm-bake's, whose incident layer carried the diffuse weight) is refused
# by the reader, naming the file and the key, and nothing is written
check "glTF map records elm:incidentRule 2" sh -c "exrheader '$T/spot-vd.exr' | grep -q 'elm:incidentRule (type int): 2'"
expect_rc 0 oiiotool "$T/spot-vd.exr" --eraseattrib elm:incidentRule -o "$T/old-rule.exr"
expect_rc 3 "$APPLY" -q --size 60x40 -o "$T/old-rule-out.exr" "$T/spot.gltf" "$T/old-rule.exr"
expect_err "$T/old-rule.exr: metadata elm:incidentRule: 0, this reader knows rule 2"
check "old-rule map: nothing written" test ! -e "$T/old-rule-out.exr"

summary viewdep_brdf
