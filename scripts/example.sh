#!/usr/bin/env bash
# Installs what is missing, builds specden and denoises the bundled example.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
# Its own build folder: the test command's build/ keeps its tests and benchmarks,
# whichever of the two commands runs first.
cmake -S . -B build-example -DCMAKE_BUILD_TYPE=Release -DSPECDEN_BUILD_TESTS=OFF -DSPECDEN_BUILD_BENCH=OFF
cmake --build build-example -j"$(nproc)" --target specden_cli
mkdir -p out
./build-example/plugin/specden examples/data/glass_spp0016.exr --info --denoise -o out/glass_denoised.exr
echo "example: denoised result is in $(pwd)/out/glass_denoised.exr (reference: examples/data/glass_ref.exr)"
