#!/bin/sh
# Remakes the seeds of fuzz_apply (tests/fuzz/corpus/apply/) from elm's own
# files: the ground-quad scene of tests/hostile/bombs.py (its buffer renamed
# a.bin), a light file overriding its spot and adding a sun, and maps baked
# from them by BUILD/elm-bake, put together as fuzz_apply.c reads them.
# Usage: tests/fuzz/apply-seeds.sh BUILD
set -eu
B=$1
OUT=tests/fuzz/corpus/apply
T=$(mktemp -d "${TMPDIR:-/tmp}/elm-apply-seeds.XXXXXX")
trap 'rm -rf "$T"' EXIT
export MESA_SHADER_CACHE_DISABLE=true
python3 tests/hostile/bombs.py "$T" >/dev/null
sed 's/"scene\.bin"/"a.bin"/' "$T/scene.gltf" >"$T/a.gltf"
cp "$T/scene.bin" "$T/a.bin"
cat >"$T/lights.json" <<'J'
{ "lights": [
  { "name": "Spot", "intensity": 40, "bake": { "resolution": 8 } },
  { "name": "Sun", "type": "directional", "direction": [0.3, -1, 0.2], "intensity": 2,
    "bake": { "resolution": 8 } } ] }
J
"$B/elm-bake" -q --lights "$T/lights.json" --light Spot -o "$T/spot.exr" "$T/a.gltf"
"$B/elm-bake" -q --lights "$T/lights.json" --light Sun --format png8 -o "$T/sun.png" "$T/a.gltf"
"$B/elm-bake" -q --size 4 --format exr-float -o "$T/spot4f.exr" "$T/a.gltf"
sep() { printf '\n%%%%elm%%\n'; }
mkdir -p "$OUT"
{ cat "$T/a.gltf"; sep; cat "$T/a.bin"; sep; cat "$T/lights.json"; sep; cat "$T/spot.exr"; sep; cat "$T/sun.png"; } >"$OUT/spot-sun-lights.bin"
{ cat "$T/a.gltf"; sep; cat "$T/a.bin"; sep; sep; cat "$T/spot4f.exr"; } >"$OUT/spot-float.bin"
{ cat "$T/a.gltf"; sep; cat "$T/a.bin"; sep; cat "$T/lights.json"; sep; cat "$T/sun.png"; sep; cat "$T/spot.exr"; sep; cat "$T/spot.exr"; } >"$OUT/three-maps.bin"
ls -la "$OUT"
