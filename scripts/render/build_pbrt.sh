#!/usr/bin/env bash
# Build pbrt-v4 the way the training data was rendered: CPU only, Release, portable code
# (-DPBRT_BUILD_NATIVE_EXECUTABLE=OFF gives the same bits on any machine), with one change:
# the albedo AOV is converted at the first hit's wavelengths (pbrt-albedo-first-hit.patch).
#
#   build_pbrt.sh SRC BUILD
#
# SRC is a pbrt-v4 checkout at commit 5f7a606 with its submodules:
#   git clone --recursive https://github.com/mmp/pbrt-v4 SRC && git -C SRC checkout 5f7a606 &&
#   git -C SRC submodule update --init --recursive
# Installs what it needs from Debian 12 when missing (as root, or with sudo where there is one):
# cmake g++ make libopenexr-dev zlib1g-dev libx11-dev libxrandr-dev libxinerama-dev
# libxcursor-dev libxi-dev libgl-dev (glfw is built even without the GUI).
# Prints the path of the pbrt binary. check_pbrt_build.sh then proves it renders the dataset's bits.
set -euo pipefail
src=$1 build=$2
here=$(cd "$(dirname "$0")" && pwd)

pkgs=(cmake g++ make libopenexr-dev zlib1g-dev libx11-dev libxrandr-dev libxinerama-dev libxcursor-dev
      libxi-dev libgl-dev)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  sudo=""
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo > /dev/null || { echo "build_pbrt.sh: needs ${missing[*]}; install them as root" >&2; exit 1; }
    sudo=sudo
  fi
  $sudo apt-get update -q
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -q "${missing[@]}"
fi

# The patch copies the wavelengths before GetBSDF in the path and volpath integrators (a
# dispersive BSDF terminates the secondary ones) and converts the albedo with that copy. A tree
# with an older version of it applied is reset to pbrt's own files first.
if ! grep -q lambdaAtHit "$src/src/pbrt/cpu/integrators.cpp"; then
  git -C "$src" checkout -- src/pbrt/film.cpp src/pbrt/film.h src/pbrt/cpu/integrators.cpp
  git -C "$src" apply "$here/pbrt-albedo-first-hit.patch"
fi

# Some mirrors of the repository leave out its two largest files. Only the pmj02bn sampler and
# 8-bit dithering read them; our scenes use zsobol and write EXR, so zero tables of the same
# shape render the same images.
util=$src/src/pbrt/util
if [ ! -s "$util/pmj02tables.cpp" ]; then
  printf '%s\n' '#include <pbrt/util/pmj02tables.h>' \
    'namespace pbrt { PBRT_CONST uint32_t pmj02bnSamples[nPMJ02bnSets][nPMJ02bnSamples][2] = {}; }' \
    > "$util/pmj02tables.cpp"
fi
if [ ! -s "$util/bluenoise.cpp" ]; then
  printf '%s\n' '#include <pbrt/util/bluenoise.h>' \
    'namespace pbrt { PBRT_CONST uint16_t BlueNoiseTextures[NumBlueNoiseTextures][BlueNoiseResolution][BlueNoiseResolution] = {}; }' \
    > "$util/bluenoise.cpp"
fi

# Git off: pbrt checks each submodule's commit, and mirrors that lack one need the nearest tag.
# Wayland off: glfw would want wayland-scanner, and pbrt is run headless here. Testing off:
# only pbrt itself is needed, not the tests of its submodules.
cmake -S "$src" -B "$build" -DCMAKE_BUILD_TYPE=Release -DPBRT_BUILD_NATIVE_EXECUTABLE=OFF \
  -DCMAKE_CUDA_COMPILER=NOTFOUND -DCMAKE_DISABLE_FIND_PACKAGE_Git=TRUE -DGLFW_BUILD_WAYLAND=OFF -DBUILD_TESTING=OFF > "$build.cmake.log"
cmake --build "$build" -j"$(nproc)" --target pbrt_exe > "$build.build.log"
echo "$build/pbrt"
