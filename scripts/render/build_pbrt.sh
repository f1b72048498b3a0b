#!/usr/bin/env bash
# Build pbrt-v4 the way the training data was rendered: CPU only, Release, portable code
# (-DPBRT_BUILD_NATIVE_EXECUTABLE=OFF gives the same bits on any machine), with one change:
# the albedo AOV is converted at the first hit's wavelengths (pbrt-albedo-first-hit.patch).
#
#   build_pbrt.sh [SRC [BUILD]]
#
# SRC is a pbrt-v4 checkout at commit 5f7a606 with its submodules (default
# $SPECDEN_DATA/pbrt/src; SPECDEN_DATA defaults to ~/.cache/specden, a cache that outlives a
# checkout of specden):
#   git clone --recursive https://github.com/mmp/pbrt-v4 SRC && git -C SRC checkout 5f7a606 &&
#   git -C SRC submodule update --init --recursive
# (pbrt-submodules.txt beside this script says which submodule commits our build used.)
# BUILD defaults to $SPECDEN_DATA/pbrt/build. A stamp there (BUILD/specden-build.stamp: pbrt's
# commit, the patch's sha256, the CMake flags, the binary's sha256) skips the build when all
# of them match and the binary is there; delete it to force a rebuild.
# Installs what it needs from Debian 12 when missing (as root, or with sudo where there is one):
# cmake g++ make libopenexr-dev zlib1g-dev libx11-dev libxrandr-dev libxinerama-dev
# libxcursor-dev libxi-dev libgl-dev (glfw is built even without the GUI).
# Prints the path of the pbrt binary. check_pbrt_build.sh then proves it renders the dataset's bits.
set -euo pipefail
data=${SPECDEN_DATA:-$HOME/.cache/specden}
src=${1:-$data/pbrt/src} build=${2:-$data/pbrt/build}
here=$(cd "$(dirname "$0")" && pwd)
[ -d "$src/src/pbrt" ] || { echo "build_pbrt.sh: $src is not a pbrt-v4 checkout (see the comment at the top of $0)" >&2; exit 1; }

# Git off: pbrt checks each submodule's commit, and mirrors that lack one need the nearest tag.
# Wayland off: glfw would want wayland-scanner, and pbrt is run headless here. Testing off:
# only pbrt itself is needed, not the tests of its submodules.
flags=(-DCMAKE_BUILD_TYPE=Release -DPBRT_BUILD_NATIVE_EXECUTABLE=OFF -DCMAKE_CUDA_COMPILER=NOTFOUND
       -DCMAKE_DISABLE_FIND_PACKAGE_Git=TRUE -DGLFW_BUILD_WAYLAND=OFF -DBUILD_TESTING=OFF)
stamp=$build/specden-build.stamp
want=$(printf 'pbrt %s\npatch %s\nflags %s\n' "$(git -C "$src" rev-parse HEAD)" \
  "$(sha256sum < "$here/pbrt-albedo-first-hit.patch" | cut -d' ' -f1)" "${flags[*]}")
if [ -x "$build/pbrt" ] && [ -f "$stamp" ] &&
   [ "$(head -n 3 "$stamp")" = "$want" ] &&
   [ "$(sed -n 's/^binary //p' "$stamp")" = "$(sha256sum < "$build/pbrt" | cut -d' ' -f1)" ]; then
  echo "$build/pbrt"
  exit 0
fi
rm -f "$stamp"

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
  # To stderr: stdout is the binary's path alone (callers take it with $(...)).
  $sudo apt-get update -q >&2
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -q "${missing[@]}" >&2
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

mkdir -p "$build"
cmake -S "$src" -B "$build" "${flags[@]}" > "$build.cmake.log"
cmake --build "$build" -j"$(nproc)" --target pbrt_exe > "$build.build.log"
printf '%s\nbinary %s\n' "$want" "$(sha256sum < "$build/pbrt" | cut -d' ' -f1)" > "$stamp.tmp"
mv "$stamp.tmp" "$stamp"
echo "$build/pbrt"
