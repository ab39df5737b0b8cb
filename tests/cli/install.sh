#!/bin/sh
# install.sh - libelm as an installed library: `make install DESTDIR=...`
# installs exactly the expected files; the installed headers include only
# installed headers and compile as C and C++; samples/bake-all.c,
# samples/apply-camera.c, the example program in the header comment of
# core/elm.h and the one of elm(3) build against the staged tree with
# `pkg-config --cflags --libs --static elm` and run; their maps are
# byte-identical to the installed elm-bake's (cmp), apply-camera's image
# has the installed elm-apply's pixels (idiff); `make uninstall` removes
# every file install wrote.
. tests/cli/lib.inc

case $B in "$ROOT"/*) BREL=${B#"$ROOT"/} ;; *) BREL=$B ;; esac
STAGE="$T/stage"
P=/usr/local
CC=${CC:-cc}
CXX=${CXX:-c++}
unset DESTDIR PREFIX LIBDIR INCLUDEDIR PKGCONFIGDIR MANDIR BINDIR

# ---- install ----
make -C "$ROOT" --no-print-directory B="$BREL" DESTDIR="$STAGE" PREFIX=$P install >"$T/make.log" 2>&1
rc=$?
check "make install DESTDIR=... exits 0 ($(tail -n 3 "$T/make.log" | tr '\n' ' '))" [ $rc -eq 0 ]

# The exact file list, written out independently of the Makefile.
cat >"$T/want" <<EOF
$P/bin/elm-apply
$P/bin/elm-bake
$P/bin/elm-ref
$P/include/elm/elm.h
$P/include/elm/formats.h
$P/include/elm/job.h
$P/lib/elm/elm-edges.so
$P/lib/elm/elm-oiio.so
$P/lib/libelm.a
$P/lib/libelmformats.a
$P/lib/pkgconfig/elm.pc
$P/share/man/man1/elm-apply.1
$P/share/man/man1/elm-bake.1
$P/share/man/man1/elm-ref.1
$P/share/man/man3/elm.3
$P/share/man/man5/elm.5
EOF
(cd "$STAGE" && find . ! -type d | sed 's|^\.||' | LC_ALL=C sort) >"$T/got"
if cmp -s "$T/want" "$T/got"; then ok; else bad "installed files differ from the expected list"; diff "$T/want" "$T/got" >&2; fi

# Every external C symbol the installed libraries define carries elm's
# prefix, so they link beside any program (C++ symbols are namespaced:
# tinygltf::, draco::, std::, the unwinder's DW.ref.* stubs, and ASan's
# __odr_asan.* markers in make asan's build).
for a in libelm.a libelmformats.a; do
    nm -g --defined-only "$STAGE$P/lib/$a" 2>/dev/null | awk 'NF == 3 && $2 ~ /[TDBRCVW]/ { print $3 }' |
        grep -v -e '^elm_' -e '^_Z' -e '^DW\.ref\.' -e '^__odr_asan\.' | LC_ALL=C sort -u >"$T/unprefixed.$a"
    check "$a defines only elm_* C symbols ($(head -n 5 "$T/unprefixed.$a" | tr '\n' ' '))" [ ! -s "$T/unprefixed.$a" ]
done

INC="$STAGE$P/include/elm"
# Installed headers include only each other (and system headers).
for h in "$INC"/*.h; do
    for dep in $(sed -n 's/^#include "\(.*\)"/\1/p' "$h"); do
        check "$(basename "$h") includes \"$dep\", which is not installed beside it" [ -f "$INC/$dep" ]
    done
done
check "the installed formats.h includes \"elm.h\"" grep -q '^#include "elm.h"' "$INC/formats.h"
printf '#include <elm/job.h>\nint main(void) { return elm_status_string(ELM_OK)[0] != 0 ? 0 : 1; }\n' >"$T/hdr.c"
check "the installed headers compile as C11 with -Wall -Wextra -Werror" \
    "$CC" -std=c11 -Wall -Wextra -Wpedantic -Werror -fsyntax-only -I"$STAGE$P/include" "$T/hdr.c"
cp "$T/hdr.c" "$T/hdr.cpp"
check "the installed headers compile as C++" "$CXX" -std=c++11 -Wall -Wextra -Werror -fsyntax-only -I"$STAGE$P/include" "$T/hdr.cpp"

# ---- pkg-config ----
# The staged tree is the installed one moved under $STAGE: a copy of its
# elm.pc with prefix= changed is all that moves (libdir and includedir
# follow ${prefix}); the system's own .pc files stay as they are.
mkdir -p "$T/pc"
sed "s|^prefix=.*|prefix=$STAGE$P|" "$STAGE$P/lib/pkgconfig/elm.pc" >"$T/pc/elm.pc"
check "elm.pc's directories follow \${prefix}" grep -q '^libdir=${prefix}/lib$' "$T/pc/elm.pc"
export PKG_CONFIG_PATH="$T/pc"
unset PKG_CONFIG_SYSROOT_DIR
pc() { pkg-config "$@"; }
FLAGS=$(pc --cflags --libs --static elm 2>"$T/pc.err")
check "pkg-config --static elm works ($(cat "$T/pc.err"))" [ -n "$FLAGS" ]
case " $FLAGS " in *" -I$STAGE$P/include "*) ok ;; *) bad "pkg-config Cflags lack -I$STAGE$P/include: $FLAGS" ;; esac
for l in -lelmformats -lelm -lOSMesa -lEGL -lOpenEXRCore-3_1 -ltinygltf -ldraco -lmeshoptimizer -lz -ldl -lpthread -lm -lstdc++; do
    case " $FLAGS " in *" $l "*) ok ;; *) bad "pkg-config --libs --static elm lacks $l: $FLAGS" ;; esac
done
ver=$("$STAGE$P/bin/elm-bake" -V | sed -n 's/^elm-bake \([^ ]*\).*/\1/p')
check "pkg-config --modversion elm ($(pc --modversion elm)) is elm-bake's version ($ver)" [ "$(pc --modversion elm)" = "$ver" ]
check "elm.pc's oiiodir is where elm-oiio.so is installed" [ -f "$(pc --variable=oiiodir elm)/elm-oiio.so" ]
case " $(pc --libs elm) " in *" -lOSMesa "*|*" -lEGL "*) bad "pkg-config --libs elm (not --static) lists private libraries" ;; *) ok ;; esac

# A build of libelm with sanitizers needs them at link time too.
SAN=
nm "$B/libelm.a" 2>/dev/null | grep -q __asan_ && SAN="-fsanitize=address,undefined"
# shellcheck disable=SC2086
"$CC" -std=c11 -Wall -Wextra -Werror -o "$T/bake-all" samples/bake-all.c $FLAGS $SAN >"$T/cc.log" 2>&1
check "samples/bake-all.c builds with pkg-config --static elm: $(head -c 400 "$T/cc.log")" [ -x "$T/bake-all" ]

# shellcheck disable=SC2086
"$CC" -std=c11 -Wall -Wextra -Werror -o "$T/apply-camera" samples/apply-camera.c $FLAGS $SAN >"$T/cc.log" 2>&1
check "samples/apply-camera.c builds with pkg-config --static elm: $(head -c 400 "$T/cc.log")" [ -x "$T/apply-camera" ]

sed -n '/^ \* Example: a complete/,/^ \*\//p' "$INC/elm.h" | sed -n 's/^ \*     //p' >"$T/first-light.c"
check "the example in elm.h was found" grep -q 'int main' "$T/first-light.c"
# shellcheck disable=SC2086
"$CC" -std=c11 -Wall -Wextra -Werror -o "$T/first-light" "$T/first-light.c" $FLAGS $SAN >"$T/cc2.log" 2>&1
check "the example in elm.h builds: $(head -c 400 "$T/cc2.log")" [ -x "$T/first-light" ]
unset PKG_CONFIG_PATH

# ---- run: the installed elm-bake and bake-all make the same files ----
export ELM_OIIO_PATH="$STAGE$P/lib/elm/elm-oiio.so"
IBAKE="$STAGE$P/bin/elm-bake"
SCENE=samples/room.gltf
mkdir -p "$T/lib" "$T/lib-lights"
expect_rc 0 "$IBAKE" -q -o "$T/cli" "$SCENE"
expect_rc 0 "$T/bake-all" "$SCENE" "$T/lib"
check "bake-all prints each file it wrote" [ "$(wc -l <"$T/out")" -eq 2 ]
(cd "$T/cli" && ls) >"$T/cli.ls"
(cd "$T/lib" && ls) >"$T/lib.ls"
check "bake-all writes the files elm-bake writes ($(tr '\n' ' ' <"$T/lib.ls"))" cmp -s "$T/cli.ls" "$T/lib.ls"
check "room.gltf has two lights" [ "$(wc -l <"$T/cli.ls")" -eq 2 ]
for f in $(cat "$T/cli.ls"); do
    check "$f: bake-all's map is byte-identical to elm-bake's" cmp "$T/cli/$f" "$T/lib/$f"
done
# with a light file: an added light, per-light formats and settings
cat >"$T/lights.json" <<EOF
{ "defaults": { "bake": { "resolution": 128 } },
  "lights": [ { "name": "Spot", "intensity": 40, "bake": { "format": "png16", "bias": { "constant": 1 } } },
              { "name": "Extra", "type": "point", "position": [0.5, 1.2, 0.3], "intensity": 5,
                "bake": { "format": "png8", "ambient": [0.1, 0.1, 0.1] } } ] }
EOF
expect_rc 0 "$IBAKE" -q --lights "$T/lights.json" -o "$T/cli-lights" "$SCENE"
expect_rc 0 "$T/bake-all" "$SCENE" "$T/lib-lights" "$T/lights.json"
(cd "$T/cli-lights" && ls) >"$T/cli.ls"
(cd "$T/lib-lights" && ls) >"$T/lib.ls"
check "with a light file, three maps" [ "$(wc -l <"$T/cli.ls")" -eq 3 ]
check "with a light file, the same file names ($(tr '\n' ' ' <"$T/lib.ls"))" cmp -s "$T/cli.ls" "$T/lib.ls"
for f in $(cat "$T/cli.ls"); do
    check "$f (light file): byte-identical to elm-bake's" cmp "$T/cli-lights/$f" "$T/lib-lights/$f"
done
# the installed elm-apply accepts the library's maps (the digest matches)
expect_rc 0 "$STAGE$P/bin/elm-apply" --strict --size 64 -o "$T/frame.exr" "$SCENE" "$T/lib"/*
# the final pass through the library: the same pixels as the installed elm-apply's
expect_rc 0 "$STAGE$P/bin/elm-apply" -o "$T/frame-cli.exr" "$SCENE" "$T/lib"/*
expect_rc 0 "$T/apply-camera" "$SCENE" "$T/frame-lib.exr" "$T/lib"/*
expect_rc 0 idiff -q -fail 0 -warn 0 "$T/frame-cli.exr" "$T/frame-lib.exr"
check "apply-camera's frame has elm-apply's size" \
    [ "$(exrheader "$T/frame-lib.exr" | grep dataWindow)" = "$(exrheader "$T/frame-cli.exr" | grep dataWindow)" ]
# a map baked for another light file does not belong to the scene as it is
expect_rc 1 "$T/apply-camera" "$SCENE" "$T/frame-bad.exr" "$T/lib-lights/Spot.png"
expect_err "elm:inputDigest does not match"
check "apply-camera leaves no frame behind on failure" [ ! -e "$T/frame-bad.exr" ]
# errors: a missing scene, an unwritable directory
expect_rc 1 "$T/bake-all" "$T/nonexistent.gltf" "$T/lib"
expect_err "nonexistent.gltf"
expect_rc 1 "$T/bake-all" "$SCENE" "$T/no/such/dir"
expect_err "$T/no/such/dir"

# The header example bakes light 0 as elm-bake does (same size, coverage
# and depth range as elm-bake -v reports).
expect_rc 0 "$T/first-light" "$SCENE"
name=$(sed -n 's/^\([^:]*\): .*/\1/p' "$T/out")
cov=$(sed -n 's/.*, \([0-9]*\) texels covered.*/\1/p' "$T/out")
nf=$(sed -n 's/.*\(near [^ ]* far [^ ]*\)$/\1/p' "$T/out")
check "first-light names a light ($(cat "$T/out"))" [ -n "$name" ]
expect_rc 0 "$IBAKE" -v --light "$name" -o "$T/one.exr" "$SCENE"
check "first-light covers $cov texels, as elm-bake -v says" grep -q "; $cov of [0-9]* texels covered" "$T/err"
check "first-light's $nf is elm-bake -v's" grep -q "$nf;" "$T/err"
expect_rc 1 "$T/first-light" "$T/nonexistent.gltf"
expect_err "nonexistent.gltf"

# The example of elm(3), as installed, does the same.
sed -n '/^\.Sh EXAMPLES/,/^\.Ed/p' "$STAGE$P/share/man/man3/elm.3" | sed -n '/^\.Bd -literal/,/^\.Ed/p' |
    grep -v '^\.' | sed 's/\\e/\\/g' >"$T/man3.c"
check "the example of elm(3) was found" grep -q 'int main' "$T/man3.c"
# shellcheck disable=SC2086
"$CC" -std=c11 -Wall -Wextra -Werror -o "$T/man3" "$T/man3.c" $FLAGS $SAN >"$T/cc3.log" 2>&1
check "the example of elm(3) builds: $(head -c 400 "$T/cc3.log")" [ -x "$T/man3" ]
mkdir -p "$T/man3-out"
expect_rc 0 "$T/man3" "$SCENE" "$T/man3-out"
for f in $(cd "$T/cli" && ls); do
    check "$f: the elm(3) example's map is byte-identical to elm-bake's" cmp "$T/cli/$f" "$T/man3-out/$f"
done

# ---- uninstall ----
make -C "$ROOT" --no-print-directory B="$BREL" DESTDIR="$STAGE" PREFIX=$P uninstall >"$T/make.log" 2>&1
rc=$?
check "make uninstall exits 0" [ $rc -eq 0 ]
left=$(cd "$STAGE" && find . ! -type d)
check "make uninstall leaves no file behind: $left" [ -z "$left" ]
check "make uninstall removes include/elm" [ ! -e "$STAGE$P/include/elm" ]
check "make uninstall removes lib/elm" [ ! -e "$STAGE$P/lib/elm" ]

summary install
