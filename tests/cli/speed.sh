#!/bin/sh
# speed.sh - what makes runs cheaper must not change what they produce:
# up-to-date outputs left alone (elm:inputDigest), --force, the shader
# cache directory, the huge-page re-exec, -v's accounting of the run.
. tests/cli/lib.inc
SCENE=samples/room.gltf
inode() { ls -i "$1" | awk '{print $1}'; }

# ---- up-to-date outputs are not rebaked
expect_rc 0 "$BAKE" --size 64 -o "$T/a/" "$SCENE"
i1=$(inode "$T/a/Spot.exr"); b1=$(inode "$T/a/Bulb.exr")
cp "$T/a/Spot.exr" "$T/spot-first.exr"
expect_rc 0 "$BAKE" -v --size 64 -o "$T/a/" -M "$T/a.d" "$SCENE"
expect_err 'light "Spot": '"$T/a/Spot.exr"' is up to date (elm:inputDigest '
expect_err "not rebaked (--force rebakes)"
check "an up-to-date output is not replaced" test "$(inode "$T/a/Spot.exr")" = "$i1" -a "$(inode "$T/a/Bulb.exr")" = "$b1"
check "no context is created when nothing is to do" sh -c "! grep -q 'context:' '$T/err'"
check "the depfile lists skipped outputs" grep -q "Spot.exr" "$T/a.d"
check "the digest in -v is the one in the file" sh -c "grep -q \"\$(grep -o 'inputDigest [0-9a-f]*' '$T/err' | head -1 | cut -d' ' -f2)\" '$T/a/Spot.exr'"
# --force rebakes the same bytes
expect_rc 0 "$BAKE" -v --force --size 64 -o "$T/a/" "$SCENE"
expect_err "wrote $T/a/Spot.exr"
check "--force replaces the file" test "$(inode "$T/a/Spot.exr")" != "$i1"
check "--force rebakes the same bytes" cmp -s "$T/a/Spot.exr" "$T/spot-first.exr"
# anything that changes the bake rebakes: size, bias, the lights, the format
expect_rc 0 "$BAKE" -v --size 32 -o "$T/a/" "$SCENE"
expect_err "exists but its elm:inputDigest differs: rebaking"
expect_rc 0 "$BAKE" -v --size 32 --bias 0.7 -o "$T/a/" "$SCENE"
expect_err "elm:inputDigest differs"
expect_rc 0 "$BAKE" -v --size 32 --bias 0.7 --format exr-float -o "$T/a/" "$SCENE"
expect_err "exists but its format differs: rebaking"
cat >"$T/l.json" <<'EOF2'
{ "lights": [ { "name": "Spot", "intensity": 31 } ] }
EOF2
expect_rc 0 "$BAKE" -v --lights "$T/l.json" --light Spot --size 32 --bias 0.7 --format exr-float -o "$T/a/" "$SCENE"
expect_err "elm:inputDigest differs"
# a map another build of elm-bake wrote (elm:software names the build: a
# digest of the sources) is rebaked: the build id patched in its header
id=$("$BAKE" -V | sed -n 's/.*(build \([0-9a-f]*\),.*/\1/p')
check "elm-bake -V names its build (12 hex digits: '$id')" sh -c "echo '$id' | grep -qE '^[0-9a-f]{12}\$'"
check "the map's elm:software names the build" grep -q "(build $id)" "$T/a/Bulb.exr"
expect_rc 0 "$BAKE" -v --size 32 --bias 0.7 --format exr-float -o "$T/a/" "$SCENE"
expect_err "Bulb.exr is up to date"
other=$(echo "$id" | tr '0-9a-f' '1-9a-f0')
sed "s/(build $id)/(build $other)/" "$T/a/Bulb.exr" >"$T/patched.exr" && mv "$T/patched.exr" "$T/a/Bulb.exr"
check "the patched map names another build" grep -q "(build $other)" "$T/a/Bulb.exr"
expect_rc 0 "$BAKE" -v --size 32 --bias 0.7 --format exr-float -o "$T/a/" "$SCENE"
expect_err "Bulb.exr exists but another elm-bake version or build wrote it: rebaking"
check "and it is rebaked by this build" grep -q "(build $id)" "$T/a/Bulb.exr"
# PNG outputs too
expect_rc 0 "$BAKE" --size 32 --format png8 -o "$T/p/" "$SCENE"
expect_rc 0 "$BAKE" -v --size 32 --format png8 -o "$T/p/" "$SCENE"
expect_err "Spot.png is up to date"
expect_rc 0 "$BAKE" -v --size 32 --format png16 -o "$T/p/" "$SCENE"
expect_err "Spot.png exists but its elm:inputDigest differs"
# a file that is not an ELM at the output path is replaced, as before
mkdir -p "$T/c"; echo "not an image" >"$T/c/Spot.exr"
expect_rc 0 "$BAKE" -v --light Spot --size 32 -o "$T/c/" "$SCENE"
expect_err "wrote $T/c/Spot.exr"
# standard output is always written
expect_rc 0 sh -c "'$BAKE' --light Spot --size 32 -o - '$SCENE' >'$T/stdout.exr'"
check "-o - writes" test -s "$T/stdout.exr"

# ---- the shader cache: a directory of elm's own, the same maps
mkdir -p "$T/home"
expect_rc 0 env -u MESA_SHADER_CACHE_DISABLE HOME="$T/home" XDG_CACHE_HOME= ELM_SHADER_CACHE="$T/sc" \
    "$BAKE" --force --size 64 -o "$T/s/" "$SCENE"
check "the cache directory is filled" test -d "$T/sc/mesa_shader_cache"
expect_rc 0 env -u MESA_SHADER_CACHE_DISABLE HOME="$T/home" ELM_SHADER_CACHE="$T/sc" \
    "$BAKE" --force --size 64 -o "$T/s2/" "$SCENE"
check "maps baked with a warm cache are the same bytes" cmp -s "$T/s/Spot.exr" "$T/s2/Spot.exr"
check "and the same as with no cache" cmp -s "$T/s/Spot.exr" "$T/spot-first.exr"
expect_rc 0 env -u MESA_SHADER_CACHE_DISABLE -u XDG_CACHE_HOME HOME="$T/home" \
    "$BAKE" --force --size 64 -o "$T/s3/" "$SCENE"
check "by default in ~/.cache/elm" test -d "$T/home/.cache/elm/mesa_shader_cache"
rm -rf "$T/home/.cache"
expect_rc 0 env -u MESA_SHADER_CACHE_DISABLE HOME="$T/home" ELM_SHADER_CACHE=0 \
    "$BAKE" --force --size 64 -o "$T/s4/" "$SCENE"
check "ELM_SHADER_CACHE=0 writes no cache" test ! -e "$T/home/.cache"
expect_rc 0 env HOME="$T/home" "$BAKE" --force --size 64 -o "$T/s5/" "$SCENE"
check "MESA_SHADER_CACHE_DISABLE set by the user wins" test ! -e "$T/home/.cache"

# ---- the huge-page re-exec changes nothing but the speed
expect_rc 0 "$BAKE" -v --light Spot --size 1024 -o "$T/h1.exr" "$SCENE"
expect_err "time: "
expect_err "start-up "
expect_err "context: "
expect_rc 0 env ELM_HUGEPAGES=0 "$BAKE" --light Spot --size 1024 -o "$T/h0.exr" "$SCENE"
check "the same map with and without the huge-page re-exec" cmp -s "$T/h0.exr" "$T/h1.exr"

# ---- one image behind two glTF textures (uploaded once): the same frame
# as one texture used twice
APPLY="$B/elm-apply"
if have_shared; then
    cp "$SCENES/BoxTextured/glTF/BoxTextured0.bin" "$SCENES/BoxTextured/glTF/CesiumLogoFlat.png" "$T/"
    python3 - "$SCENES/BoxTextured/glTF/BoxTextured.gltf" "$T" <<'EOPY'
import json, sys
d = json.load(open(sys.argv[1]))
d['textures'].append({'sampler': 0, 'source': 0})
d['materials'][0]['emissiveTexture'] = {'index': 1}
d['materials'][0]['emissiveFactor'] = [0.5, 0.5, 0.5]
json.dump(d, open(sys.argv[2] + '/two.gltf', 'w'))
d['materials'][0]['emissiveTexture'] = {'index': 0}
d['textures'].pop()
json.dump(d, open(sys.argv[2] + '/one.gltf', 'w'))
EOPY
    cat >"$T/sun.json" <<'EOF2'
{ "lights": [ { "name": "Sun", "type": "directional", "intensity": 3, "direction": [0.3, -1, -0.5] } ] }
EOF2
    for v in one two; do
        expect_rc 0 "$BAKE" --lights "$T/sun.json" --size 128 -o "$T/$v-sun.exr" "$T/$v.gltf"
        expect_rc 0 "$APPLY" --lights "$T/sun.json" --size 128x128 --eye 2,2,2 --target 0,0,0 -o "$T/$v.png" \
            "$T/$v.gltf" "$T/$v-sun.exr"
    done
    check "two textures of one image give the same frame" cmp -s "$T/one.png" "$T/two.png"
fi

# ---- only what a pass samples is decoded: --list-lights nothing, a bake
# no emissive texture; the digest is the one elm-apply (which decodes
# all) computes, and the depfile still lists every image
if have_shared; then
    LAMP="$SCENES/LightsPunctualLamp/glTF/LightsPunctualLamp.gltf"
    expect_rc 0 "$BAKE" -v --list-lights "$LAMP"
    expect_err "texture decode 0.000 s (6000 triangles, 5 lights, 0 textures)"
    expect_rc 0 "$BAKE" -v --light Point --size 64 -o "$T/lamp/" -M "$T/lamp.d" "$LAMP"
    expect_err "5 lights, 2 textures)"
    emissive=$(python3 -c "
import json, sys
d = json.load(open(sys.argv[1]))
print(' '.join(d['images'][d['textures'][m['emissiveTexture']['index']]['source']]['uri']
               for m in d['materials'] if 'emissiveTexture' in m))" "$LAMP")
    check "the lamp has an emissive texture" test -n "$emissive"
    for img in $emissive; do
        check "the depfile lists the emissive image $img, read but not decoded" grep -qF "$img" "$T/lamp.d"
    done
    expect_rc 0 "$APPLY" -v --size 64x64 --eye 0,0.3,1 --target 0,0.2,0 -o "$T/lamp.png" "$LAMP" "$T/lamp/Point.exr"
    expect_err "input digest matches the scene"
fi

summary speed
