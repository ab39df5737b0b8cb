#!/bin/sh
# compression.sh - --compression NAME[:LEVEL] on elm-bake (maps) and
# elm-apply (camera images): each lossless EXR compression is what the file
# header says (exrheader, OpenEXR's own tool), the pixels are those of the
# default file (oiiotool --diff, and elm-apply's images byte for byte), the
# zlib level changes the bytes only, bad values are refused before anything
# is written, and --plan passes the option to its jobs.
. tests/cli/lib.inc
APPLY="$B/elm-apply"
SCENE=samples/room.gltf
have() { command -v "$1" >/dev/null 2>&1; }

expect_rc 0 "$BAKE" -q --size 96 -o "$T/def/" "$SCENE"
expect_rc 0 "$APPLY" -q --size 64x48 -o "$T/def.exr" "$SCENE" "$T/def/Spot.exr" "$T/def/Bulb.exr"
for c in none rle zips zip piz zip:1 zip:9 zips:2; do
    d="$T/$(echo $c | tr : _)"
    expect_rc 0 "$BAKE" -q --size 96 --compression $c -o "$d/" "$SCENE"
    name=${c%%:*}
    want=$(case $name in none) echo "none" ;; rle) echo "run-length" ;; zips) echo "individual scanlines" ;;
           zip) echo "multi-scanline" ;; piz) echo "piz" ;; esac)
    if have exrheader; then
        exrheader "$d/Spot.exr" >"$T/hdr" 2>&1
        check "$c: exrheader says $want" grep -qi "^compression.*$want" "$T/hdr"
    fi
    if have oiiotool; then
        for l in Spot Bulb; do
            check "$c: $l pixels equal the default file's" sh -c \
                "oiiotool --diff '$T/def/$l.exr' '$d/$l.exr' >/dev/null 2>&1"
        done
    fi
    # elm-apply reads every one of them to the same image
    expect_rc 0 "$APPLY" -q --size 64x48 -o "$d.exr" "$SCENE" "$d/Spot.exr" "$d/Bulb.exr"
    check "$c: elm-apply of these maps gives the default maps' image" cmp -s "$T/def.exr" "$d.exr"
done
# the default is zip at level 4: byte-identical to asking for it
check "zip is the default for exr" cmp -s "$T/def/Spot.exr" "$T/zip/Spot.exr"
check "zip:1 writes other bytes than zip:9" sh -c "! cmp -s '$T/zip_1/Spot.exr' '$T/zip_9/Spot.exr'"
s_none=$(wc -c <"$T/none/Spot.exr"); s_zip=$(wc -c <"$T/zip/Spot.exr")
check "none ($s_none bytes) is larger than zip ($s_zip)" test "$s_none" -gt "$s_zip"
# exr-float's default stays piz
expect_rc 0 "$BAKE" -q --size 64 --format exr-float --light Spot -o "$T/f.exr" "$SCENE"
if have exrheader; then
    exrheader "$T/f.exr" >"$T/hdr" 2>&1
    check "exr-float defaults to piz" grep -qi "^compression.*piz" "$T/hdr"
fi

# camera images
for c in none rle piz zip:2; do
    expect_rc 0 "$APPLY" -q --compression $c --size 64x48 -o "$T/img-$c.exr" "$SCENE" "$T/def/Spot.exr"
    expect_rc 0 "$APPLY" -q --size 64x48 -o "$T/img-def.exr" "$SCENE" "$T/def/Spot.exr"
    if have oiiotool; then
        check "elm-apply --compression $c: the default image's pixels" sh -c \
            "oiiotool --diff '$T/img-def.exr' '$T/img-$c.exr' >/dev/null 2>&1"
    fi
done
if have exrheader; then
    exrheader "$T/img-rle.exr" >"$T/hdr" 2>&1
    check "elm-apply --compression rle: exrheader says run-length" grep -qi "^compression.*run-length" "$T/hdr"
fi

# refused, exit 2, nothing written
for bad in lzw dwaa b44 pxr24 zip:0 zip:10 zip:x piz:3 rle:1 none: "" zipzipzipzipzipzip; do
    expect_rc 2 "$BAKE" -q --size 16 --compression "$bad" -o "$T/no/" "$SCENE"
    expect_err "--compression"
    check "bake --compression '$bad': nothing written" test ! -e "$T/no"
    expect_rc 2 "$APPLY" -q --size 16x8 --compression "$bad" -o "$T/no.exr" "$SCENE" "$T/def/Spot.exr"
    check "apply --compression '$bad': nothing written" test ! -e "$T/no.exr"
done
expect_rc 2 "$BAKE" -q --size 16 --format png8 --compression zip -o "$T/no/" "$SCENE"
expect_err "only EXR maps"
check "png8 with --compression: nothing written" test ! -e "$T/no"
expect_rc 2 "$APPLY" -q --size 16x8 --compression none -o "$T/no.png" "$SCENE" "$T/def/Spot.exr"
expect_err "not PNG"
check "PNG image with --compression: nothing written" test ! -e "$T/no.png"

# --plan hands the option to every job
expect_rc 0 "$BAKE" --size 16 --compression zips:7 -o "$T/plan/" --plan "$T/p.ninja" "$SCENE"
check "--plan: the jobs carry --compression zips:7" grep -q -- "--compression zips:7" "$T/p.ninja"
summary compression
