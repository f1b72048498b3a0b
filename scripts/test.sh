#!/usr/bin/env bash
# Installs what is missing, builds specden (tests and benchmarks too) and runs ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh blender chromium  # Blender for the add-on test, Chromium for the report's; the example needs neither
# Tests forced on: a build/ configured without them must not pass on zero tests.
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DSPECDEN_BUILD_TESTS=ON -DSPECDEN_BUILD_BENCH=ON
cmake --build build -j"$(nproc)"
ctest --test-dir build --output-on-failure --no-tests=error -j"$(nproc)" --output-junit ctest-results.xml
