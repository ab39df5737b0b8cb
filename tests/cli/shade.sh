# CLI tests of elm-apply --shade (the lookups in a fragment shader, the
# default, against the exact CPU path in double precision) and of several
# cameras from one process (--camera repeated, --camera all): the shader
# must give the same lit state as the exact path (elm-maskdiff counts
# pixels whose lit state differs) and the same radiance within float
# rounding (elm-compare), on single and cube maps, float and 16-bit maps,
# every filter; a camera rendered after others in one process must give
# the image of a process that renders it alone (maps' textures reused).
. tests/cli/lib.inc
APPLY="$B/elm-apply"
MASKDIFF="$B/elm-maskdiff"
COMPARE="$B/elm-compare"
ROOM=samples/room.gltf
SZ="--size 192"

expect_rc 0 "$BAKE" -q --size 256 -o "$T/maps" $ROOM
expect_rc 0 "$BAKE" -q --size 256 --format png16 -o "$T/pmaps" $ROOM

# rel_rmse (whole image) of elm-compare A B at most 1e-5
close() {
    "$COMPARE" "$1" "$2" >"$T/cmp" 2>&1 &&
        awk '$1 == "rel_rmse" { r = $2 } $1 == "nan" { n = $2 } END { exit !(r != "" && r <= 1e-5 && n == 0) }' "$T/cmp"
}
# no pixel both masks cover changes lit state, and some pixels are covered
same_lit() {
    "$MASKDIFF" "$1" "$2" >"$T/md" 2>&1 && awk '{ exit !($1 == 0 && $2 > 1000) }' "$T/md"
}

for maps in maps pmaps; do
    ext=exr; [ $maps = pmaps ] && ext=png
    for f in pcf:0 nearest pcf:2; do
        for s in gpu exact; do
            expect_rc 0 "$APPLY" -v --shade $s --filter $f $SZ --masks "$T/m-$maps-$f-$s" \
                -o "$T/i-$maps-$f-$s.exr" $ROOM "$T/$maps/Spot.$ext" "$T/$maps/Bulb.$ext"
            expect_err "shade" && expect_err "($s)"
        done
        check "$maps $f: radiance of gpu = exact within float rounding" \
            close "$T/i-$maps-$f-exact.exr" "$T/i-$maps-$f-gpu.exr"
        for l in Spot Bulb; do
            check "$maps $f $l: the same lit state on gpu and exact" \
                same_lit "$T/m-$maps-$f-gpu/$l.png" "$T/m-$maps-$f-exact/$l.png"
        done
    done
done
# the default on llvmpipe (a CPU rasteriser) is the exact path, and -v says
# why; the report says which path shaded
expect_rc 0 "$APPLY" -v $SZ --report "$T/r.json" -o "$T/d.exr" $ROOM "$T/maps/Spot.exr"
expect_err "(exact)"
expect_err "rasterises on the CPU, where the exact path is faster"
check "report: shading exact" grep -q '"shading": *"exact"' "$T/r.json"
expect_rc 0 "$APPLY" -q --shade gpu $SZ --report "$T/r.json" -o "$T/d.exr" $ROOM "$T/maps/Spot.exr"
check "report: shading gpu" grep -q '"shading": *"gpu"' "$T/r.json"
# --edges exact shades on the CPU and says why; with --shade gpu that is a usage error
expect_rc 0 "$APPLY" -v --edges exact $SZ -o "$T/e.exr" $ROOM "$T/maps/Spot.exr"
expect_err "(exact)"
expect_err "exact (CPU) shading: the ambiguous pixels"
expect_rc 2 "$APPLY" --shade gpu --edges exact $SZ -o "$T/e.exr" $ROOM "$T/maps/Spot.exr"
expect_err "--shade gpu: --edges exact shades on the CPU"
expect_rc 2 "$APPLY" --shade fast $SZ -o "$T/e.exr" $ROOM "$T/maps/Spot.exr"
expect_err "--shade: need gpu or exact, not 'fast'"

# --- several cameras from one process ---
if have_shared; then
    CAR="$SCENES/ToyCar/glTF/ToyCar.gltf"
    LIGHTS=tests/bench/toycar-lights.json
    expect_rc 0 "$BAKE" -q --size 256 --lights $LIGHTS -o "$T/car" "$CAR"
    expect_rc 0 "$APPLY" -v --size 128 --lights $LIGHTS --camera Camera002 --camera 5 --camera Camera002 \
        -o "$T/car.exr" "$CAR" "$T/car/Key.exr" "$T/car/Fill.exr"
    check "two cameras, each once: two files" test -f "$T/car-Camera002.exr" -a -f "$T/car-Camera006.exr"
    check "no third file" sh -c "ls '$T' | grep -c '^car-' | grep -qx 2"
    check "the maps are read once" sh -c "grep -c 'read 2 maps' '$T/err' | grep -qx 1"
    check "the scene is uploaded once" sh -c "grep -c 'upload:' '$T/err' | grep -qx 1"
    expect_rc 0 "$APPLY" -q --size 128 --lights $LIGHTS --camera Camera006 -o "$T/alone.exr" \
        "$CAR" "$T/car/Key.exr" "$T/car/Fill.exr"
    run oiiotool "$T/alone.exr" "$T/car-Camera006.exr" --diff
    check "the second camera of a process = the same camera alone" grep -q "PASS" "$T/out"
    expect_rc 0 "$APPLY" -q --size 96 --lights $LIGHTS --camera all -o "$T/all.png" \
        "$CAR" "$T/car/Key.exr" "$T/car/Fill.exr"
    check "--camera all: 8 files" sh -c "ls '$T' | grep -c '^all-Camera00[1-8].png$' | grep -qx 8"
    expect_rc 2 "$APPLY" -q --size 96 --camera 1 --camera 2 -o - "$CAR" "$T/car/Key.exr"
    expect_err "standard output takes one image"
fi

summary shade
