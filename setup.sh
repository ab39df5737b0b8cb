#!/bin/sh
# Installs the Debian packages elm needs to build, test and run (Debian 12).
# Runs apt-get update first; uses sudo when not root. Safe to run again:
# does nothing when everything is installed.
set -e
# clang-14 and libclang-rt-14-dev: `make fuzz` (libFuzzer); python3: tests/hostile/gen.py
# libegl-dev, libegl-mesa0: the EGL back end (--gl egl; libglvnd's libEGL and Mesa's driver)
# ninja-build: elm-bake --plan runs under ninja (tests/cli/manners.sh); bsdutils: script(1)
# libdeflate-dev: the ZIP chunks of EXR maps (formats/exrzip.c: 3x zlib's speed)
# libdraco-dev, libmeshoptimizer-dev: compressed glTF geometry; draco (draco_encoder,
# draco_decoder) and gltfpack: tests/cli/compressed.sh makes compressed scenes with them
PKGS="build-essential pkg-config libosmesa6-dev libegl-dev libegl-mesa0 libpng-dev libjpeg62-turbo-dev libopenexr-dev libdeflate-dev libopenimageio-dev
libtinygltf-dev nlohmann-json3-dev libstb-dev openexr openimageio-tools mandoc
libembree-dev gnuplot-nox libdraco-dev libmeshoptimizer-dev draco gltfpack
clang-14 libclang-rt-14-dev python3 ninja-build bsdutils"
missing=""
for p in $PKGS; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "ok installed" || missing="$missing $p"
done
if [ -z "$missing" ]; then
    echo "setup.sh: all packages present"
    exit 0
fi
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO=sudo
echo "setup.sh: installing:$missing"
$SUDO apt-get update
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends $missing
