# CLI tests of the pipeline manners: --camera INDEX counts glTF's cameras[],
# elm-apply reads stdin and writes stdout, progress on a terminal and in a
# log, --report JSON summaries, --plan ninja files run by ninja.
. tests/cli/lib.inc
APPLY="$B/elm-apply"

# --- a scene whose camera nodes come in another order than cameras[]:
# traversal places cameras[2] ("Named"), then the unnamed cameras[0] and
# cameras[1], each at its own position. Also packed as a .glb. ---
cp samples/room.gltf samples/room.bin samples/checker.png "$T/"
python3 - "$T" <<'EOF'
import json, struct, sys
t = sys.argv[1]
d = json.load(open(t + "/room.gltf"))
persp = lambda fov: {"type": "perspective", "perspective": {"yfov": fov, "aspectRatio": 1.5, "znear": 0.1}}
d["cameras"] = [persp(0.7), persp(0.9), dict(persp(0.5), name="Named")]
d["nodes"][10] = {"camera": 2, "translation": [0, 1.7, 5.2]}
d["nodes"].append({"camera": 0, "translation": [1, 1.5, 4.5]})
d["nodes"].append({"camera": 1, "translation": [-1, 1.25, 4]})
d["scenes"][0]["nodes"] += [11, 12]
json.dump(d, open(t + "/cams.gltf", "w"))
# the same as a .glb: buffer 0 and the image in one BIN chunk
binary = open(t + "/" + d["buffers"][0].pop("uri"), "rb").read()
binary += b"\0" * (-len(binary) % 4)
png = open(t + "/" + d["images"][0].pop("uri"), "rb").read()
d["bufferViews"].append({"buffer": 0, "byteOffset": len(binary), "byteLength": len(png)})
d["images"][0].update(bufferView=len(d["bufferViews"]) - 1, mimeType="image/png")
binary += png + b"\0" * (-len(png) % 4)
d["buffers"][0]["byteLength"] = len(binary)
js = json.dumps(d).encode()
js += b" " * (-len(js) % 4)
out = struct.pack("<III", 0x46546C67, 2, 28 + len(js) + len(binary))
out += struct.pack("<II", len(js), 0x4E4F534A) + js + struct.pack("<II", len(binary), 0x004E4942) + binary
open(t + "/cams.glb", "wb").write(out)
EOF
CAMS="$T/cams.gltf"
expect_rc 0 "$BAKE" -q --size 64 -o "$T/maps" "$CAMS"
M="$T/maps/Spot.exr $T/maps/Bulb.exr"
# the camera an image was rendered from: its elm:camera text, and its
# worldToCamera translation (the inverse of the node's)
png_text() {
    python3 - "$1" "$2" <<'PY'
import struct, sys
data = open(sys.argv[1], "rb").read()
pos = 8
while pos + 8 <= len(data):
    n, kind = struct.unpack(">I4s", data[pos:pos + 8])
    body = data[pos + 8:pos + 8 + n]
    if kind == b"tEXt":
        k, v = body.split(b"\0", 1)
        if k.decode() == sys.argv[2]:
            print(v.decode("latin-1"))
    pos += 12 + n
PY
}
cam_of() { png_text "$1" elm:camera; }
wtc_of() { png_text "$1" elm:worldToCamera | awk '{ printf "%g %g %g\n", $13 + 0, $14 + 0, $15 + 0 }'; }
# --- 1. --camera INDEX is the index in cameras[], names use the same index ---
expect_rc 0 "$APPLY" --camera 1 --size 48 -o "$T/c1.png" "$CAMS" $M
check "--camera 1 renders cameras[1], named camera1" test "$(cam_of "$T/c1.png")" = camera1
check "--camera 1 is at cameras[1]'s node" test "$(wtc_of "$T/c1.png")" = "1 -1.25 -4"
expect_rc 0 "$APPLY" --camera camera1 --size 48 -o "$T/c1n.png" "$CAMS" $M
check "--camera camera1 = --camera 1" cmp -s "$T/c1.png" "$T/c1n.png"
expect_rc 0 "$APPLY" --camera 2 --size 48 -o "$T/c2.png" "$CAMS" $M
check "--camera 2 renders the named cameras[2]" test "$(cam_of "$T/c2.png")" = Named
check "--camera 2 is at cameras[2]'s node" test "$(wtc_of "$T/c2.png")" = "0 -1.7 -5.2"
expect_rc 0 "$APPLY" --size 48 -o "$T/c.png" "$CAMS" $M
check "the default camera is cameras[0] (first placed in traversal: cameras[2])" test "$(cam_of "$T/c.png")" = camera0
check "the default camera is at cameras[0]'s node" test "$(wtc_of "$T/c.png")" = "-1 -1.5 -4.5"
expect_rc 3 "$APPLY" --camera 3 --size 48 -o "$T/c3.png" "$CAMS" $M
expect_err "no node of the scene places cameras[3]"
expect_err 'camera1 (cameras[1])'
check "no output for a missing camera" test ! -e "$T/c3.png"
expect_rc 0 "$APPLY" --camera all --size 48 -o "$T/all.png" "$CAMS" $M
check "--camera all: one image per camera, by name" test -s "$T/all-Named.png" -a -s "$T/all-camera0.png" -a -s "$T/all-camera1.png"
check "--camera all's camera1 = --camera 1" cmp -s "$T/all-camera1.png" "$T/c1.png"
if [ -x "$B/elm-ref" ]; then
    expect_rc 0 "$B/elm-ref" --camera 1 --size 32 -o "$T/r1.png" "$CAMS"
    check "elm-ref --camera 1 renders cameras[1]" test "$(cam_of "$T/r1.png")" = camera1
    expect_rc 0 "$B/elm-ref" --size 32 -o "$T/r.png" "$CAMS"
    check "elm-ref's default camera is cameras[0]" test "$(cam_of "$T/r.png")" = camera0
fi

# --- 2. elm-apply reads a .glb from -, writes an image to -o - ---
expect_rc 0 "$APPLY" --camera 1 --size 48 -o "$T/g.exr" "$T/cams.glb" $M
expect_rc 0 sh -c "'$APPLY' --camera 1 --size 48 -o '$T/in.exr' - $M <'$T/cams.glb'"
check "SCENE - gives the same bytes as the .glb's path" cmp -s "$T/g.exr" "$T/in.exr"
expect_rc 0 sh -c "'$APPLY' --camera 1 --size 48 -o - '$T/cams.glb' $M >'$T/out.exr'"
check "-o - gives the same bytes as -o FILE.exr" cmp -s "$T/g.exr" "$T/out.exr"
expect_rc 0 sh -c "'$APPLY' --camera 1 --size 48 -o - - $M <'$T/cams.glb' >'$T/both.exr'"
check "stdin to stdout gives the same bytes" cmp -s "$T/g.exr" "$T/both.exr"
expect_rc 0 "$APPLY" --camera 1 --size 48 --bits 16 -o "$T/g16.png" "$T/cams.glb" $M
expect_rc 0 sh -c "'$APPLY' --camera 1 --size 48 --bits 16 --format png -o - - $M <'$T/cams.glb' >'$T/o16.png'"
check "--format png -o - = -o FILE.png" cmp -s "$T/g16.png" "$T/o16.png"
expect_rc 2 "$APPLY" --format png -o "$T/x.exr" "$CAMS" $M
expect_err "contradicts --format png"
expect_rc 2 "$APPLY" --format tiff -o - "$CAMS" $M
expect_err "--format: need exr or png"
expect_rc 0 sh -c "'$APPLY' --camera 1 --size 48 --masks '$T/mk' -o - '$T/cams.glb' $M >'$T/mk.exr'"
check "--masks with -o - stays a directory" test -s "$T/mk/Spot.png" -a -s "$T/mk/Bulb.png"
check "... and the image still goes to stdout" cmp -s "$T/g.exr" "$T/mk.exr"
expect_rc 2 sh -c "'$APPLY' --camera all -o - '$CAMS' $M >/dev/null"
expect_err "standard output takes one image"
expect_rc 2 sh -c "'$APPLY' -M '$T/x.d' -o - '$CAMS' $M >/dev/null"
expect_err "standard output cannot be a make target"
expect_rc 3 sh -c "'$APPLY' -o - - $M <'$CAMS' >/dev/null"
check "a .gltf on stdin without --asset-root: external URIs refused" test -s "$T/err"
expect_rc 0 sh -c "'$APPLY' --camera 1 --size 48 --asset-root '$T' -o - - $M <'$CAMS' >'$T/ar.exr'"
check "a .gltf on stdin with --asset-root = the path" sh -c "'$APPLY' --camera 1 --size 48 -o '$T/ar2.exr' '$CAMS' $M && cmp -s '$T/ar.exr' '$T/ar2.exr'"
# a terminal is refused on both sides (script gives the command a pty)
script -qec "'$APPLY' -o - '$CAMS' $M" /dev/null >"$T/tty.txt" 2>&1
check "-o - on a terminal is refused" grep -q "refusing to write an image to a terminal" "$T/tty.txt"
script -qec "'$APPLY' -o '$T/t.exr' - $M" /dev/null >"$T/tty.txt" 2>&1
check "SCENE - on a terminal is refused" grep -q "refusing to read a binary scene from a terminal" "$T/tty.txt"

# --- 3. progress: a rewritten line on a terminal, plain lines in a log ---
# (script gives the command a pseudo-terminal; its output is the terminal's)
no_esc() { ! od -An -c "$1" | grep -q '033\|\\r'; }
script -qec "'$BAKE' --size 256 -o '$T/pt' '$CAMS'" /dev/null >"$T/tty.txt" 2>&1
check "terminal: the line is rewritten with \\r" grep -q "$(printf '\r')" "$T/tty.txt"
check "terminal: percentages" grep -q '100% \[2/2\] light "Bulb"' "$T/tty.txt"
check "terminal: cube faces counted" grep -q 'render 6/6' "$T/tty.txt"
check "terminal: EXR chunks counted" grep -q 'write .*Bulb.exr [0-9]*/[0-9]*' "$T/tty.txt"
check "terminal: the line is cleared at the end" test "$(tail -c 4 "$T/tty.txt" | od -An -c | tr -d ' ')" = '\r033[K'
check "terminal: the maps are the plain ones" test -s "$T/pt/Spot.exr" -a -s "$T/pt/Bulb.exr"
script -qec "'$BAKE' -q --size 64 -o '$T/pq' '$CAMS'" /dev/null >"$T/tty.txt" 2>&1
check "terminal with -q: silent" test ! -s "$T/tty.txt"
script -qec "'$BAKE' --no-progress --force --size 64 -o '$T/pq' '$CAMS'" /dev/null >"$T/tty.txt" 2>&1
check "terminal with --no-progress: silent" test ! -s "$T/tty.txt"
script -qec "'$APPLY' --camera all --size 64 -o '$T/pa.exr' '$CAMS' $M" /dev/null >"$T/tty.txt" 2>&1
check "elm-apply on a terminal: per camera" grep -q '\[3/3\] camera "camera1"' "$T/tty.txt"
check "elm-apply on a terminal: cleared" test "$(tail -c 4 "$T/tty.txt" | od -An -c | tr -d ' ')" = '\r033[K'
expect_rc 0 "$BAKE" --size 64 -o "$T/pl" "$CAMS"
check "a log without -v: no progress" test ! -s "$T/err"
expect_rc 0 "$BAKE" -v --force --size 64 -o "$T/pl" "$CAMS"   # --force: the maps are up to date
check "a log with -v: no terminal escapes" no_esc "$T/err"
check "a log with -v: one line per step" test "$(grep -c '^elm-bake: *[0-9]*% \[[12]/2\] light' "$T/err")" -eq 4
check "a log with -v: render, then write" grep -q '^elm-bake: *[0-9]*% \[1/2\] light "Spot" (spot, 64^2): render$' "$T/err"
check "a log with -v: the total" grep -q '^elm-bake: 100% done in [0-9.]* s$' "$T/err"
expect_rc 0 "$BAKE" --progress --force --size 64 -o "$T/pl" "$CAMS"
check "--progress in a log: the step lines" test "$(grep -c '% \[[12]/2\] light' "$T/err")" -eq 4
expect_rc 0 "$APPLY" --progress --size 64 -o "$T/pl.exr" "$CAMS" $M
check "elm-apply --progress in a log: plain lines" grep -q '^elm-apply: *[0-9]*% \[1/1\] camera "camera0" (64x43, 2 maps): render$' "$T/err"
check "elm-apply --progress in a log: no escapes" no_esc "$T/err"

# --- 4. --report FILE: a JSON summary, checked against the files ---
cat >"$T/qlights.json" <<'EOF'
{ "lights": [ { "name": "Q\"uote\\back\u0001sl/ash \u00e9", "type": "spot", "position": [0, 2.5, 1],
                "direction": [0, -1, 0], "intensity": 8, "bake": { "resolution": 32 } } ] }
EOF
expect_rc 0 "$BAKE" --lights "$T/qlights.json" --light Spot --light "$(printf 'Q"uote\\back\001sl/ash \303\251')" \
    --size 48 --report "$T/bake.json" -o "$T/rep" "$CAMS"
check "elm-bake --report is valid JSON" python3 -m json.tool "$T/bake.json" /dev/null
# FNV-1a 64 of a file, computed here
cat >"$T/check_report.py" <<'EOF'
import json, sys
def fnv(path):
    h = 0xcbf29ce484222325
    for b in open(path, "rb").read():
        h = ((h ^ b) * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
    return "%016x" % h
r = json.load(open(sys.argv[2]))
kind = sys.argv[1]
def need(cond, what):
    if not cond:
        sys.exit("report: " + what)
if kind == "bake":
    need(r["tool"] == "elm-bake", "tool")
    names = [l["name"] for l in r["lights"]]
    need(names == ["Spot", 'Q"uote\\back\x01sl/ash \u00e9'], "light names %r" % names)
    need(r["skipped"] == ["Bulb"], "skipped %r" % r["skipped"])
    need(r["scene"]["lights"] == 3, "scene lights")
    for l in r["lights"]:
        need(l["texels"] == l["width"] * l["height"], "texels")
        need(0 < l["texelsCovered"] <= l["texels"], "covered")
        need(l["trianglesDrawn"] > 0 and l["trianglesCulled"] >= 0, "triangles")
        need(all(l["seconds"][k] >= 0 for k in ("render", "readback", "encode", "write")), "seconds")
        need(l["outputDigest"] == fnv(l["output"]), "output digest of " + l["output"])
        need(open(l["output"], "rb").read().find(l["inputDigest"].encode()) > 0, "inputDigest not in the map")
    need(r["lights"][0]["resolution"] == 48 and r["lights"][1]["resolution"] == 48, "resolution")
    need(r["seconds"]["total"] >= r["seconds"]["load"] > 0, "total")
else:
    need(r["tool"] == "elm-apply", "tool")
    cams = [(c["name"], c["cameraIndex"]) for c in r["cameras"]]
    need(cams == [("Named", 2), ("camera0", 0), ("camera1", 1)], "cameras %r" % cams)
    for c in r["cameras"]:
        need(0 < c["pixelsCovered"] <= c["pixels"] == c["width"] * c["height"], "pixels")
        need(c["outputDigest"] == fnv(c["output"]), "output digest")
        need([m["light"] for m in c["masks"]] == ["Spot", "Bulb"], "masks")
        need(all(m["digest"] == fnv(m["path"]) for m in c["masks"]), "mask digests")
    need([m["matchesScene"] for m in r["maps"]] == [True, True], "matchesScene")
    need(all(m["fileDigest"] == fnv(m["path"]) for m in r["maps"]), "map digests")
EOF
check "elm-bake's report: lights, skipped, texels, digests" python3 "$T/check_report.py" bake "$T/bake.json"
expect_rc 0 "$APPLY" --camera all --masks "$T/rmask" --size 40 --report "$T/apply.json" -o "$T/ra.png" "$CAMS" $M
check "elm-apply --report is valid JSON" python3 -m json.tool "$T/apply.json" /dev/null
check "elm-apply's report: cameras by cameras[] index, pixels, digests" python3 "$T/check_report.py" apply "$T/apply.json"
expect_rc 0 sh -c "'$APPLY' --size 40 --report - -o '$T/rs.png' '$CAMS' $M >'$T/rs.json'"
check "--report - writes JSON to stdout" python3 -m json.tool "$T/rs.json" /dev/null
expect_rc 2 "$APPLY" --report - -o - "$CAMS" $M
expect_err "standard output already takes the image"
expect_rc 4 "$BAKE" --size 32 --report "$T/nodir/r.json" -o "$T/rep2" "$CAMS"
check "an unwritable report fails before baking" test ! -e "$T/rep2/Spot.exr"
expect_rc 3 "$APPLY" --camera 9 --report "$T/fail.json" -o "$T/rf.png" "$CAMS" $M
check "a failed run leaves no report" test ! -e "$T/fail.json"
check "no temp files of reports" test -z "$(ls -A "$T" | grep '\.tmp')"
expect_rc 0 "$BAKE" -M "$T/rep.d" --light Spot --size 32 --report "$T/r2.json" -o "$T/rep3" "$CAMS"
check "the report is a target of the depfile" grep -q "r2.json" "$T/rep.d"

# --- 5. --plan FILE: the jobs as a ninja file; ninja runs them ---
if command -v ninja >/dev/null 2>&1; then
    mkdir -p "$T/nj" && cp "$T/room.bin" "$T/checker.png" "$CAMS" "$T/qlights.json" "$T/nj/"
    # ninja runs from the directory the plan was made in
    expect_rc 0 sh -c "cd '$T/nj' && '$BAKE' --lights qlights.json --size 40 --format exr-float --plan bake.ninja -o maps cams.gltf"
    check "--plan bakes nothing itself" test ! -e "$T/nj/maps/Spot.exr"
    check "--plan: one edge per light, with depfile and deps = gcc" sh -c \
        "test \$(grep -c '^build ' '$T/nj/bake.ninja') -eq 3 && grep -q '^  depfile = \$out.d' '$T/nj/bake.ninja' && grep -q '^  deps = gcc' '$T/nj/bake.ninja'"
    expect_rc 0 sh -c "cd '$T/nj' && ninja -f bake.ninja"
    expect_rc 0 "$BAKE" -q --lights "$T/nj/qlights.json" --size 40 --format exr-float -o "$T/nj/plain" "$T/nj/cams.gltf"
    for f in Spot.exr Bulb.exr Q_uote_back_sl_ash___.exr; do
        check "ninja's $f = plain elm-bake -o DIR's" cmp -s "$T/nj/maps/$f" "$T/nj/plain/$f"
    done
    check "the plain run named the odd light as expected" test -s "$T/nj/plain/Q_uote_back_sl_ash___.exr"
    expect_rc 0 sh -c "cd '$T/nj' && ninja -f bake.ninja"
    check "a second ninja run does nothing" grep -q "no work to do" "$T/out"
    check "ninja took the depfiles (the texture is a dependency)" sh -c \
        "cd '$T/nj' && ninja -f bake.ninja -t deps maps/Spot.exr | grep -q '/checker.png'"
    check "the depfiles are consumed" test ! -e "$T/nj/maps/Spot.exr.d"
    sleep 1; touch "$T/nj/cams.gltf"
    expect_rc 0 sh -c "cd '$T/nj' && ninja -f bake.ninja"
    check "touching the scene rebakes every light" grep -q '\[3/3\]' "$T/out"
    sleep 1; touch "$T/nj/checker.png"
    expect_rc 0 sh -c "cd '$T/nj' && ninja -f bake.ninja maps/Spot.exr"
    check "touching a texture rebakes (ninja learnt it from the depfile)" grep -q '\[1/1\] elm-bake maps/Spot.exr' "$T/out"
    sleep 1; touch "$T/nj/qlights.json"
    expect_rc 0 sh -c "cd '$T/nj' && ninja -f bake.ninja -n"
    check "touching the lights file rebakes" grep -q '\[3/3\]' "$T/out"
    check "the outputs are still the plain ones" cmp -s "$T/nj/maps/Bulb.exr" "$T/nj/plain/Bulb.exr"
    expect_rc 2 "$BAKE" --plan "$T/x.ninja" -o - "$CAMS"
    expect_err "the jobs need output files"
    expect_rc 2 sh -c "'$BAKE' --plan '$T/x.ninja' -o '$T/x' - <'$T/cams.glb'"
    expect_rc 4 "$BAKE" --plan "$T/nodir/x.ninja" -o "$T/x" "$CAMS"
else
    bad "ninja (ninja-build) is not installed: setup.sh installs it"
fi

summary manners
