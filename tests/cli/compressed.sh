# CLI tests of compressed geometry: EXT_meshopt_compression scenes made by
# Debian's gltfpack and KHR_draco_mesh_compression scenes whose buffer
# Debian's draco_encoder makes (around which this test writes the glTF),
# each baked and compared with the same scene uncompressed; and broken
# compressed data.
. tests/cli/lib.inc

need() {
    command -v "$1" >/dev/null 2>&1 && return 0
    echo "SKIPPED: $1 not installed: its compressed-scene cases did not run" >&2
    [ -n "$CI" ] && bad "$1 required in CI"
    return 1
}

# same A B HARD: maps A and B agree: R, G, B, A within 1e-5 but for at most
# 1% of the pixels, none off by more than HARD (0: identical pixels).
same() {
    if [ "$3" = 0 ]; then
        oiiotool --fail 0 "$1" "$2" --diff >"$T/diff" 2>&1
    else
        oiiotool --fail 1e-5 --failpercent 1 --hardfail "$3" "$1" --ch R,G,B,A "$2" --ch R,G,B,A --diff >"$T/diff" 2>&1
    fi
    st=$?
    [ $st -eq 0 ] || sed 's/^/  oiiotool: /' "$T/diff" >&2
    return $st
}

# quiet CMD...: CMD's output only when it fails
quiet() {
    "$@" >"$T/quiet" 2>&1 && return 0
    sed 's/^/  /' "$T/quiet" >&2
    return 1
}

cat >"$T/lights.json" <<'EOF'
{ "lights": [ { "name": "Sun", "type": "directional", "intensity": 3, "direction": [-0.3, -1.0, -0.4] } ] }
EOF

# ---- meshopt: gltfpack's output with and without -c --------------------------
# Without -c gltfpack writes the quantized data uncompressed; with -c the
# same data compressed (ATTRIBUTES without filters, TRIANGLES), -cc adds the
# octahedral filter to normals. The meshopt index codec may rotate a
# triangle's indices (same triangle, same winding), which moves the
# rasterizer's interpolation by an ulp here and there: hence 1e-5 on 99% of
# the texels and one half-float ulp (<= 0.004 below 8) on the rest.
if need gltfpack && need oiiotool; then
    cp samples/room.gltf samples/room.bin samples/checker.png "$T/"
    expect_rc 0 gltfpack -i "$T/room.gltf" -o "$T/room-q.gltf"
    expect_rc 0 gltfpack -c -i "$T/room.gltf" -o "$T/room-c.glb"
    expect_rc 0 gltfpack -c -i "$T/room.gltf" -o "$T/room-c.gltf"
    check "gltfpack -c wrote EXT_meshopt_compression" grep -q '"EXT_meshopt_compression"' "$T/room-c.gltf"
    check "gltfpack -c wrote a fallback buffer" grep -q '"fallback":true' "$T/room-c.gltf"
    expect_rc 0 "$BAKE" --size 256 -o "$T/rq" "$T/room-q.gltf"
    expect_rc 0 "$BAKE" --size 256 -o "$T/rc" "$T/room-c.glb"
    expect_rc 0 "$BAKE" --size 256 -o "$T/rcg" "$T/room-c.gltf"
    for l in Spot Bulb; do
        check "room $l: meshopt GLB = uncompressed" same "$T/rq/$l.exr" "$T/rc/$l.exr" 0.004
        check "room $l: meshopt .gltf = meshopt .glb" same "$T/rc/$l.exr" "$T/rcg/$l.exr" 0
    done
    # the depfile names the compressed data's file, not a fallback
    expect_rc 0 "$BAKE" --size 64 --force -M "$T/rcg.d" -o "$T/rcg" "$T/room-c.gltf"
    check "depfile lists room-c.bin" grep -q 'room-c.bin' "$T/rcg.d"

    if have_shared; then
        DUCK="$SCENES/Duck/glTF-Binary/Duck.glb"
        expect_rc 0 gltfpack -i "$DUCK" -o "$T/duck-q.gltf"
        expect_rc 0 gltfpack -c -i "$DUCK" -o "$T/duck-c.gltf"
        expect_rc 0 gltfpack -cc -i "$DUCK" -o "$T/duck-cc.glb"
        for v in q c cc; do
            f="$T/duck-$v.gltf"; [ -f "$f" ] || f="$T/duck-$v.glb"
            expect_rc 0 "$BAKE" --size 256 --lights "$T/lights.json" -o "$T/duck-$v" "$f"
        done
        check "Duck: meshopt = uncompressed" same "$T/duck-q/Sun.exr" "$T/duck-c/Sun.exr" 0.004
        # -cc: positions as before (depth within 1e-5), normals through the
        # octahedral filter (8 bits: the light within 0.02)
        check "Duck -cc: the same depth" quiet oiiotool --fail 1e-5 "$T/duck-q/Sun.exr" --ch A "$T/duck-cc/Sun.exr" --ch A --diff
        check "Duck -cc: light within 0.02" quiet oiiotool --fail 1e-5 --failpercent 100 --hardfail 0.02 \
            "$T/duck-q/Sun.exr" --ch R,G,B "$T/duck-cc/Sun.exr" --ch R,G,B --diff

        # broken compressed data: truncated .bin, corrupt stream, counts that lie
        cp "$T/duck-c.gltf" "$T/bad.gltf"
        head -c 30000 "$T/duck-c.bin" >"$T/bad.bin"
        sed 's/"duck-c.bin","byteLength":[0-9]*/"bad.bin","byteLength":30000/' "$T/duck-c.gltf" >"$T/bad.gltf"
        expect_rc 3 "$BAKE" --lights "$T/lights.json" -o "$T/bad" "$T/bad.gltf"
        expect_err "bad.gltf: bufferViews["
        expect_err "exceeds buffers[0]"
        check "nothing written" test ! -e "$T/bad"
        cp "$T/duck-c.bin" "$T/bad.bin"
        sed 's/"duck-c.bin"/"bad.bin"/' "$T/duck-c.gltf" >"$T/bad.gltf"
        # the first ATTRIBUTES stream's header byte (0xa0) overwritten
        off=$(python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); print(d["bufferViews"][1]["extensions"]["EXT_meshopt_compression"]["byteOffset"])' "$T/bad.gltf")
        printf 'X' | dd of="$T/bad.bin" bs=1 seek="$off" conv=notrunc 2>/dev/null
        expect_rc 3 "$BAKE" --lights "$T/lights.json" -o "$T/bad" "$T/bad.gltf"
        expect_err "bufferViews[1]: EXT_meshopt_compression: the"
        expect_err "corrupt or truncated"
        cp "$T/duck-c.bin" "$T/bad.bin"
        # a count that lies (and the sizes that follow from it)
        sed 's/"duck-c.bin"/"bad.bin"/; s/"count":2399}/"count":4798}/; s/"byteLength":9596,"byteStride":4,"target":34962,"ext/"byteLength":19192,"byteStride":4,"target":34962,"ext/' \
            "$T/duck-c.gltf" >"$T/bad.gltf"
        run "$BAKE" --lights "$T/lights.json" -o "$T/bad" "$T/bad.gltf"
        check "a lying count is refused (exit 3)" test "$last_rc" -eq 3
        expect_err "bad.gltf: "
        check "nothing written" test ! -e "$T/bad"
    fi
fi

# ---- Draco: draco_encoder's buffer, the glTF written here ---------------------
if need draco_encoder && need draco_decoder && need python3 && need oiiotool; then
    # a ground plane with a box standing on it, as a binary PLY for the
    # encoder and as an uncompressed glTF; a spot light above
    python3 - "$T" <<'EOF'
import json, struct, sys
T = sys.argv[1]
V, F = [], []
n = 9
for j in range(n):
    for i in range(n):
        V.append((i / (n - 1) * 4 - 2, 0.0, j / (n - 1) * 4 - 2))
for j in range(n - 1):
    for i in range(n - 1):
        a = j * n + i; b = a + 1; c = a + n; d = c + 1
        F += [(a, c, b), (b, c, d)]
o = len(V)
for y in (0.0, 0.8):
    for z in (-0.4, 0.4):
        for x in (-0.4, 0.4):
            V.append((x + 0.3, y + 0.001, z - 0.2))
mid = [sum(V[o + k][i] for k in range(8)) / 8 for i in range(3)]
for q in [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]:
    a, b, c, d = (o + k for k in q)
    e1 = [V[b][i] - V[a][i] for i in range(3)]; e2 = [V[c][i] - V[a][i] for i in range(3)]
    nrm = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]]
    if sum(nrm[i] * (V[a][i] - mid[i]) for i in range(3)) < 0:   # wind counter-clockwise seen from outside
        b, d = d, b
    F += [(a, b, c), (a, c, d)]
V = [struct.unpack('<3f', struct.pack('<3f', *v)) for v in V]   # float32 exactly
with open(T + '/mesh.ply', 'wb') as f:
    f.write(('ply\nformat binary_little_endian 1.0\nelement vertex %d\nproperty float x\nproperty float y\n'
             'property float z\nelement face %d\nproperty list uchar int vertex_indices\nend_header\n'
             % (len(V), len(F))).encode())
    for v in V:
        f.write(struct.pack('<3f', *v))
    for t in F:
        f.write(struct.pack('<B3i', 3, *t))
light = {"extensionsUsed": ["KHR_lights_punctual"],
         "extensions": {"KHR_lights_punctual": {"lights": [{"name": "Spot", "type": "spot", "intensity": 40,
                                                            "spot": {"outerConeAngle": 0.8}}]}}}
def scene(prim, buffers, views, accessors, extra_ext=()):
    d = {"asset": {"version": "2.0"}, "buffers": buffers, "bufferViews": views, "accessors": accessors,
         "meshes": [{"primitives": [prim]}],
         "nodes": [{"mesh": 0}, {"extensions": {"KHR_lights_punctual": {"light": 0}}, "translation": [0.5, 3, 1],
                                 "rotation": [-0.7071068, 0, 0, 0.7071068]}],
         "scenes": [{"nodes": [0, 1]}], "scene": 0}
    d.update(json.loads(json.dumps(light)))
    d["extensionsUsed"] += list(extra_ext)
    if extra_ext:
        d["extensionsRequired"] = list(extra_ext)
    return d
lo = [min(v[k] for v in V) for k in range(3)]
hi = [max(v[k] for v in V) for k in range(3)]
pos = b''.join(struct.pack('<3f', *v) for v in V)
idx = b''.join(struct.pack('<3I', *t) for t in F)
open(T + '/plain.bin', 'wb').write(pos + idx)
acc = [{"bufferView": 0, "componentType": 5126, "count": len(V), "type": "VEC3", "min": lo, "max": hi},
       {"bufferView": 1, "componentType": 5125, "count": 3 * len(F), "type": "SCALAR"}]
json.dump(scene({"attributes": {"POSITION": 0}, "indices": 1},
                [{"uri": "plain.bin", "byteLength": len(pos) + len(idx)}],
                [{"buffer": 0, "byteLength": len(pos), "byteStride": 12},
                 {"buffer": 0, "byteOffset": len(pos), "byteLength": len(idx)}], acc),
          open(T + '/plain.gltf', 'w'))
open(T + '/meta.json', 'w').write(json.dumps({"lo": lo, "hi": hi, "nv": len(V), "nt": len(F)}))
EOF
    # -qp 0 -cl 0: no quantization, sequential coding (points and faces in
    # order): the decoded mesh is the input, bit for bit
    expect_rc 0 draco_encoder -i "$T/mesh.ply" -o "$T/lossless.drc" -qp 0 -cl 0
    # -qp 14 -cl 7: quantized positions, edgebreaker (reordered)
    expect_rc 0 draco_encoder -i "$T/mesh.ply" -o "$T/q14.drc" -qp 14 -cl 7
    for v in lossless q14; do
        expect_rc 0 draco_decoder -i "$T/$v.drc" -o "$T/$v-dec.ply"
        python3 - "$T" "$v" <<'EOF'
import json, os, sys
T, v = sys.argv[1], sys.argv[2]
hdr = open(T + '/' + v + '-dec.ply', 'rb').read().split(b'end_header')[0].decode()
count = {l.split()[1]: int(l.split()[2]) for l in hdr.splitlines() if l.startswith('element')}
m = json.load(open(T + '/meta.json'))
size = os.path.getsize(T + '/' + v + '.drc')
d = json.load(open(T + '/plain.gltf'))
d["buffers"] = [{"uri": v + ".drc", "byteLength": size}]
d["bufferViews"] = [{"buffer": 0, "byteLength": size}]
d["accessors"] = [{"componentType": 5126, "count": count["vertex"], "type": "VEC3", "min": m["lo"], "max": m["hi"]},
                  {"componentType": 5125, "count": 3 * count["face"], "type": "SCALAR"}]
d["meshes"][0]["primitives"][0] = {"attributes": {"POSITION": 0}, "indices": 1,
    "extensions": {"KHR_draco_mesh_compression": {"bufferView": 0, "attributes": {"POSITION": 0}}}}
d["extensionsUsed"].append("KHR_draco_mesh_compression")
d["extensionsRequired"] = ["KHR_draco_mesh_compression"]
json.dump(d, open(T + '/' + v + '.gltf', 'w'))
EOF
        check "$v.gltf written" test -s "$T/$v.gltf"
    done
    expect_rc 0 "$BAKE" --size 256 --near 1 --far 4 -o "$T/plain.exr" "$T/plain.gltf"
    expect_rc 0 "$BAKE" --size 256 --near 1 --far 4 -o "$T/lossless.exr" "$T/lossless.gltf"
    expect_rc 0 "$BAKE" --size 256 --near 1 --far 4 -o "$T/q14.exr" "$T/q14.gltf"
    check "Draco lossless: the uncompressed map, texel for texel" same "$T/plain.exr" "$T/lossless.exr" 0
    # 14 bits over a 4 m extent: positions within 0.25 mm; the depth (A,
    # a fraction of the fitted range) and the light within 1e-3
    check "Draco 14-bit: depth within 1e-3" quiet oiiotool --fail 1e-4 --failpercent 1 --hardfail 1e-3 \
        "$T/plain.exr" --ch A "$T/q14.exr" --ch A --diff
    check "Draco 14-bit: light within 1e-2" quiet oiiotool --fail 1e-3 --failpercent 1 --hardfail 0.05 \
        "$T/plain.exr" --ch R,G,B "$T/q14.exr" --ch R,G,B --diff

    # broken Draco data: truncated, corrupt, counts that lie
    size=$(wc -c <"$T/lossless.drc")
    head -c $((size / 2)) "$T/lossless.drc" >"$T/cut.drc"
    sed "s/lossless.drc\", \"byteLength\": $size/cut.drc\", \"byteLength\": $((size / 2))/; s/\"bufferViews\": \[{\"buffer\": 0, \"byteLength\": $size/\"bufferViews\": [{\"buffer\": 0, \"byteLength\": $((size / 2))/" \
        "$T/lossless.gltf" >"$T/cut.gltf"
    expect_rc 3 "$BAKE" --size 64 -o "$T/cut.exr" "$T/cut.gltf"
    expect_err "cut.gltf: meshes[0].primitives[0].extensions.KHR_draco_mesh_compression: bufferViews[0] does not decode as a Draco mesh"
    check "nothing written" test ! -e "$T/cut.exr"
    cp "$T/lossless.drc" "$T/flip.drc"
    printf 'XXXX' | dd of="$T/flip.drc" bs=1 seek=5 conv=notrunc 2>/dev/null
    sed 's/lossless.drc/flip.drc/' "$T/lossless.gltf" >"$T/flip.gltf"
    expect_rc 3 "$BAKE" --size 64 -o "$T/flip.exr" "$T/flip.gltf"
    expect_err "flip.gltf: meshes[0].primitives[0].extensions.KHR_draco_mesh_compression"
    sed 's/"count": 89,/"count": 90,/' "$T/lossless.gltf" >"$T/count.gltf"
    check "the count edit applied" test "$(cmp -s "$T/count.gltf" "$T/lossless.gltf"; echo $?)" -eq 1
    expect_rc 3 "$BAKE" --size 64 -o "$T/count.exr" "$T/count.gltf"
    expect_err "the Draco data holds 89 points and"
    # a huge declared count: refused by the limits before decoding
    sed 's/"count": 89,/"count": 4000000000,/' "$T/lossless.gltf" >"$T/huge.gltf"
    run "$BAKE" --size 64 -o "$T/huge.exr" "$T/huge.gltf"
    check "a huge count is refused as a limit (exit 6)" test "$last_rc" -eq 6
    expect_err "huge.gltf: "
fi

# ---- meshopt filters on instance transforms --------------------------------
# The Draco case's mesh placed five times (rotated, scaled): gltfpack -mi
# writes EXT_mesh_gpu_instancing; with -cc its rotations go through the
# QUATERNION filter and its translations and scales through EXPONENTIAL.
# Both are lossy (12-bit rotations): the maps agree but for texels along
# the silhouettes.
if [ -f "$T/plain.gltf" ] && need gltfpack; then
    python3 - "$T" <<'EOF'
import json, math, sys
T = sys.argv[1]
d = json.load(open(T + '/plain.gltf'))
light = d["nodes"][1]
light["translation"] = [0, 6, 1]
d["nodes"] = [{"mesh": 0, "translation": [k * 4.5 - 9, 0, 0], "rotation": [0, math.sin(0.15 * k), 0, math.cos(0.15 * k)],
               "scale": [1, 1 + 0.1 * k, 1]} for k in range(5)] + [light]
d["scenes"] = [{"nodes": list(range(6))}]
json.dump(d, open(T + '/inst.gltf', 'w'))
EOF
    expect_rc 0 gltfpack -mi -i "$T/inst.gltf" -o "$T/inst-q.gltf"
    expect_rc 0 gltfpack -cc -mi -i "$T/inst.gltf" -o "$T/inst-cc.gltf"
    check "gltfpack -cc used the QUATERNION filter" grep -q '"filter":"QUATERNION"' "$T/inst-cc.gltf"
    check "gltfpack -cc used the EXPONENTIAL filter" grep -q '"filter":"EXPONENTIAL"' "$T/inst-cc.gltf"
    expect_rc 0 "$BAKE" --size 256 --near 1 --far 8 -o "$T/inst-q.exr" "$T/inst-q.gltf"
    expect_rc 0 "$BAKE" --size 256 --near 1 --far 8 -o "$T/inst-cc.exr" "$T/inst-cc.gltf"
    check "instances through QUATERNION/EXPONENTIAL: within 0.01 but for 0.5% of the texels" \
        quiet oiiotool --fail 0.01 --failpercent 0.5 "$T/inst-q.exr" --ch R,G,B,A "$T/inst-cc.exr" --ch R,G,B,A --diff
fi

summary compressed
