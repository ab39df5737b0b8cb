#!/bin/sh
# Assembles the run-time seed corpus of the fuzz targets into OUT/TARGET.
# Usage: tests/fuzz/seeds.sh BUILD OUT
# Third-party files (../shared/scenes, or $ELM_SHARED/scenes) are copied
# into OUT only, under the build directory, never into the project; the
# committed corpus (tests/fuzz/corpus) holds elm's own files only.
#   gltf    samples/*.gltf, every .gltf/.glb of the scenes up to 256 KiB,
#           and the hostile cases of tests/hostile/gen.py
#   lights  samples/lights-example.json, tests/bench/*.json
#   elm     maps baked by BUILD/elm-bake from samples/room.gltf: spot
#           (single) and bulb (cube), in all four formats, 4 and 8 texels
#   image   samples/checker.png, every PNG/JPEG of the scenes up to 256 KiB
set -u
B=$1; OUT=$2
SCENES=${ELM_SHARED:-../shared}/scenes
rm -rf "$OUT"
mkdir -p "$OUT/gltf" "$OUT/lights" "$OUT/elm" "$OUT/image"

n=0
copy() {        # copy FILE DIR: under a unique flat name
    n=$((n + 1))
    cp "$1" "$2/$n-$(basename "$1" | tr -c 'A-Za-z0-9._\n-' '_')"
}

cp samples/room.gltf "$OUT/gltf/"
if [ -d "$SCENES" ]; then
    find "$SCENES" -type f \( -name '*.gltf' -o -name '*.glb' \) -size -257k | sort | while read -r f; do copy "$f" "$OUT/gltf"; done
    find "$SCENES" -type f \( -iname '*.png' -o -iname '*.jpg' -o -iname '*.jpeg' \) -size -257k | sort | while read -r f; do copy "$f" "$OUT/image"; done
else
    echo "seeds.sh: $SCENES not found: seeding from elm's own files only" >&2
fi
if command -v python3 >/dev/null 2>&1 && [ -f tests/hostile/gen.py ]; then
    python3 tests/hostile/gen.py "$OUT/hostile" >/dev/null 2>&1 &&
        find "$OUT/hostile" -type f \( -name '*.gltf' -o -name '*.glb' \) -size -257k | sort |
        while read -r f; do copy "$f" "$OUT/gltf"; done
    rm -rf "$OUT/hostile"
fi

cp samples/lights-example.json "$OUT/lights/"
for f in tests/bench/*.json; do [ -f "$f" ] && cp "$f" "$OUT/lights/"; done

cp samples/checker.png "$OUT/image/"

if [ -x "$B/elm-bake" ]; then
    for size in 4 8; do
        for fmt in exr exr-float png8 png16; do
            ext=exr; case $fmt in png*) ext=png ;; esac
            for light in Spot Bulb; do
                "$B/elm-bake" -q --light "$light" --size "$size" --format "$fmt" \
                    -o "$OUT/elm/$light-$size-$fmt.$ext" samples/room.gltf || echo "seeds.sh: baking $light $fmt failed" >&2
            done
        done
    done
else
    echo "seeds.sh: $B/elm-bake not built: no baked ELM seeds" >&2
fi
echo "seeds.sh: $(ls "$OUT/gltf" | wc -l) gltf, $(ls "$OUT/lights" | wc -l) lights, $(ls "$OUT/elm" | wc -l) elm, $(ls "$OUT/image" | wc -l) image seeds in $OUT"
