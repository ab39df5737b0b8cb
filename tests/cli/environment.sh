# CLI tests of environment reflections (elm-bake/elm-ref --environment):
# bad input (no camera, missing file, missing cube face, malformed and
# truncated images, a bomb, faces of different sizes) is refused with the
# file named and nothing written; the map has its reflection layer and
# records the environment, and rebakes when the environment changes; the
# shadow channel does not change; the analytic value (a uniform environment
# on samples/figure2.gltf's metal sphere: F0 times L at normal incidence)
# holds in elm-bake + elm-apply and in elm-ref, which agree on the sample.
# The per-texel eye/world-space equality is tests/unit/test_environment.c.
. tests/cli/lib.inc
APPLY="$B/elm-apply"
REF="$B/elm-ref"
CMP="$B/elm-compare"
S=samples/figure2.gltf
python3 tests/tools/mkpng16.py "$T/white.png" 64 32 flat 65535 65535 65535
python3 tests/tools/mkpng16.py "$T/grad.png" 64 32 grad
python3 tests/tools/mkpng16.py "$T/small.png" 32 16 grad
for f in px nx py ny pz nz; do python3 tests/tools/mkpng16.py "$T/cube-$f.png" 16 16 face 60000 40000 20000; done
python3 tests/tools/mkpng16.py "$T/odd-px.png" 8 8 flat
head -c 100 "$T/grad.png" >"$T/trunc.png"
printf 'not an image at all\n' >"$T/junk.exr"
# a PNG declaring 16384 x 16384 in a few bytes
python3 - "$T/bomb.png" <<'PY'
import struct, sys, zlib
def chunk(t, d):
    return struct.pack('>I', len(d)) + t + d + struct.pack('>I', zlib.crc32(t + d) & 0xffffffff)
open(sys.argv[1], 'wb').write(b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', 16384, 16384, 16, 2, 0, 0, 0))
                              + chunk(b'IDAT', zlib.compress(b'\0' * 64)) + chunk(b'IEND', b''))
PY

# ---- bad input: clear errors, exit codes, nothing written
expect_rc 2 "$BAKE" -q --size 32 --environment "$T/white.png" -o "$T/o1.exr" $S
expect_err "needs a camera"
check "no map without a camera" test ! -e "$T/o1.exr"
expect_rc 2 "$BAKE" -q --size 32 --environment-scale 2 -o "$T/o1.exr" $S
expect_rc 2 "$BAKE" -q --size 32 --camera Main --environment "$T/white.png" --environment-scale -1 -o "$T/o1.exr" $S
expect_rc 3 "$BAKE" -q --size 32 --camera Main --environment "$T/missing.exr" -o "$T/o1.exr" $S
expect_err "$T/missing.exr"
check "no map for a missing environment" test ! -e "$T/o1.exr"
expect_rc 3 "$BAKE" -q --size 32 --camera Main --environment "$T/trunc.png" -o "$T/o1.exr" $S
expect_err "$T/trunc.png: corrupt PNG"
expect_rc 3 "$BAKE" -q --size 32 --camera Main --environment "$T/junk.exr" -o "$T/o1.exr" $S
expect_err "$T/junk.exr: not an OpenEXR or PNG image"
expect_rc 6 "$BAKE" -q --size 32 --camera Main --environment "$T/bomb.png" -o "$T/o1.exr" $S
expect_err "$T/bomb.png: image is 16384x16384"
expect_rc 3 "$BAKE" -q --size 32 --camera Main --environment "$T/nope-%s.png" -o "$T/o1.exr" $S
expect_err "$T/nope-px.png"
cp "$T/cube-px.png" "$T/mixed-px.png"; for f in nx py ny pz nz; do cp "$T/odd-px.png" "$T/mixed-$f.png"; done
expect_rc 3 "$BAKE" -q --size 32 --camera Main --environment "$T/mixed-%s.png" -o "$T/o1.exr" $S
expect_err "$T/mixed-nx.png: the face is 8x8"
check "nothing written by the refused bakes" test ! -e "$T/o1.exr"
expect_rc 2 "$REF" -q --size 32x18 --environment "$T/white.png" -o "$T/r1.exr" $S
expect_err "needs --brdf gltf"
expect_rc 3 "$REF" -q --brdf gltf --size 32x18 --environment "$T/trunc.png" -o "$T/r1.exr" $S
expect_err "$T/trunc.png"
check "elm-ref wrote nothing" test ! -e "$T/r1.exr"
expect_rc 0 "$BAKE" --help
expect_out "--environment FILE"
expect_out "--environment-scale S"

# ---- the layer, the metadata, the digest
expect_rc 0 "$BAKE" -q --size 128 --camera Main --environment "$T/grad.png" -o "$T/g.exr" $S
exrheader "$T/g.exr" >"$T/hdr"
check "reflection layer written" grep -q 'reflection.R' "$T/hdr"
check "elm:environment recorded" grep -q "elm:environment (type string): \"$T/grad.png\"" "$T/hdr"
check "elm:environmentDigest recorded" grep -q 'elm:environmentDigest (type string): "[0-9a-f]\{16\}"' "$T/hdr"
expect_rc 0 "$BAKE" -v --size 128 --camera Main --environment "$T/grad.png" -o "$T/g.exr" $S
expect_err "is up to date"
cp "$T/grad.png" "$T/grad-old.png"; cp "$T/small.png" "$T/grad.png"
expect_rc 0 "$BAKE" -v --size 128 --camera Main --environment "$T/grad.png" -o "$T/g.exr" $S
expect_err "elm:inputDigest differs"
cp "$T/grad-old.png" "$T/grad.png"
expect_rc 0 "$BAKE" -v --size 128 --camera Main --environment "$T/grad.png" --environment-scale 2 -o "$T/g.exr" $S
expect_err "elm:inputDigest differs"
expect_rc 0 "$BAKE" -v --size 128 --camera Main -o "$T/g.exr" $S
expect_err "rebaking"
check "no reflection layer without an environment" sh -c "! exrheader '$T/g.exr' | grep -q reflection"
# the cube faces' pattern
expect_rc 0 "$BAKE" -q --size 64 --camera Main --environment "$T/cube-%s.png" -o "$T/c.exr" $S
check "cube environment recorded by its pattern" sh -c "exrheader '$T/c.exr' | grep -q 'cube-%s.png'"
# elm-apply reads it (the digest matches with the environment); the GPU
# final pass leaves such maps to the exact path
expect_rc 0 "$APPLY" -v --size 96x54 -o "$T/a.exr" $S "$T/c.exr"
expect_rc 3 "$APPLY" -q --size 96x54 --shade gpu -o "$T/a2.exr" $S "$T/c.exr"
expect_err "only the exact path adds"

# ---- analytic: uniform L = 0.5 (white 16-bit PNG, scale 0.5); the sphere's
# centre pixel sees N = V: reflection = F0 L = 0.95 * 0.5 (base 0.95, metal)
SZ=96x54
expect_rc 0 "$BAKE" -q --size 512 --camera Main --environment "$T/white.png" --environment-scale 0.5 -o "$T/w.exr" $S
expect_rc 0 "$BAKE" -q --size 512 --camera Main -o "$T/n.exr" $S
expect_rc 0 "$APPLY" -q --size $SZ -o "$T/aw.exr" $S "$T/w.exr"
expect_rc 0 "$APPLY" -q --size $SZ -o "$T/an.exr" $S "$T/n.exr"
expect_rc 0 "$REF" -q --brdf gltf --size $SZ --environment "$T/white.png" --environment-scale 0.5 -o "$T/rw.exr" $S
expect_rc 0 "$REF" -q --brdf gltf --size $SZ -o "$T/rn.exr" $S
expect_rc 0 "$APPLY" -q --size $SZ --exposure -3 --bits 16 -o "$T/aw.png" $S "$T/w.exr"
expect_rc 0 "$APPLY" -q --size $SZ --exposure -3 --bits 16 -o "$T/an.png" $S "$T/n.exr"
expect_rc 0 "$REF" -q --brdf gltf --size $SZ --exposure -3 --bits 16 --environment "$T/white.png" \
    --environment-scale 0.5 -o "$T/rw.png" $S
expect_rc 0 "$REF" -q --brdf gltf --size $SZ --exposure -3 --bits 16 -o "$T/rn.png" $S
# the reflection (with minus without, linear, times 8): on the sphere (the
# pixels where it exceeds 0.3) F L with F in [F0, 1] = [0.95, 1], L = 0.5
band() {
    python3 - "$1" "$2" <<'PY'
import sys
exec(open('tests/tools/env-lost.py').read().split('w, h, mask')[0])
def lin(v):
    return v / 12.92 if v <= 0.04045 else ((v + 0.055) / 1.055) ** 2.4
_, _, a = read_png(sys.argv[1])
_, _, b = read_png(sys.argv[2])
d = [8 * (lin(p[1]) - lin(q[1])) for p, q in zip(a, b)]
s = [v for v in d if v > 0.3]
inside = sum(1 for v in s if 0.475 - 0.004 <= v <= 0.5 + 0.004)
print(len(s), inside, min(s) if s else 0, max(s) if s else 0)
PY
}
set -- $(band "$T/aw.png" "$T/an.png")
echo "elm-apply: $1 sphere pixels reflect, $2 within [F0 L, L], range $3 .. $4"
check "elm-apply: the sphere reflects (>= 500 pixels)" test "$1" -ge 500
# (the sphere's silhouette, where the map's texels mix sphere and wall, may fall outside: 1 %)
check "elm-apply: the reflection is F L, F in [F0, 1]" test $(($2 * 100)) -ge $(($1 * 99))
set -- $(band "$T/rw.png" "$T/rn.png")
echo "elm-ref: $1 sphere pixels reflect, $2 within [F0 L, L], range $3 .. $4"
check "elm-ref: the sphere reflects (>= 500 pixels)" test "$1" -ge 500
check "elm-ref: the reflection is F L, F in [F0, 1]" test "$1" -eq "$2"

# ---- elm-apply against elm-ref on the sample with a non-uniform environment
expect_rc 0 "$BAKE" -q --size 1024 --camera Main --environment 'samples/fig2-env-%s.png' -o "$T/f.exr" $S
expect_rc 0 "$APPLY" -q --size 240x135 --masks "$T/am" -o "$T/fa.exr" $S "$T/f.exr"
expect_rc 0 "$REF" -q --brdf gltf --size 240x135 --environment 'samples/fig2-env-%s.png' --masks "$T/rm" \
    -o "$T/fr.exr" $S
run "$CMP" "$T/fr.exr" "$T/fa.exr"
rmse=$(sed -n 's/^rel_rmse //p' "$T/out")
echo "figure2 sample, elm-apply vs elm-ref: relative RMSE $rmse"
check "relative RMSE at most 3% ($rmse)" awk -v v="$rmse" 'BEGIN { exit !(v <= 0.03) }'
# the shadow channel is the same with and without the environment: the masks agree
expect_rc 0 "$BAKE" -q --size 1024 --camera Main -o "$T/f0.exr" $S
expect_rc 0 "$APPLY" -q --size 240x135 --masks "$T/am0" -o "$T/fa0.exr" $S "$T/f0.exr"
check "masks unchanged by the environment" cmp -s "$T/am/Spot.png" "$T/am0/Spot.png"

summary environment.sh
