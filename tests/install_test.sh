#!/usr/bin/env bash
# Installs the build tree to a temporary prefix, builds examples/cpp against it with
# find_package(specden), and runs it on a fixture. A sanitizer build's static
# libraries need the downstream project built with the same compiler and flags.
# Usage: install_test.sh BUILD SOURCE [CXX] [FLAGS]
set -euo pipefail
build=$1; source=$2; cxx=${3:-c++}; flags=${4:-}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cmake --install "$build" --prefix "$tmp/prefix" > /dev/null
cmake -S "$source/examples/cpp" -B "$tmp/build" -DCMAKE_PREFIX_PATH="$tmp/prefix" -DCMAKE_BUILD_TYPE=Release \
      -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_EXE_LINKER_FLAGS="$flags" > /dev/null
cmake --build "$tmp/build" > /dev/null
SPECDEN_MODELS="$tmp/prefix/share/specden/models" "$tmp/build/example_denoise" \
    "$source/tests/data/glass64_spp0016.exr" "$tmp/out.exr"
test -s "$tmp/out.exr"
# The installed command names the installed models' recipe stages: the recipes install with them.
SPECDEN_MODELS="$tmp/prefix/share/specden/models" "$tmp/prefix/bin/specden" --version > "$tmp/version.txt"
grep -Eq "^  aio.safetensors +sha256 [0-9a-f]{12}  recipe aio/aio[0-9]+" "$tmp/version.txt" || { cat "$tmp/version.txt"; exit 1; }
# The Python module goes where Debian's python3 looks once the prefix is /usr/local
# (the default) or /usr, and imports from there.
module=$(find "$tmp/prefix" -name 'specden.cpython-*.so' | head -n 1)
if [ -n "$module" ]; then
  dir=$(dirname "${module#"$tmp/prefix"}")
  /usr/bin/python3 - "/usr/local$dir" <<'PY'
import site, sys
assert sys.argv[1] in site.getsitepackages(), f"{sys.argv[1]} is not in {site.getsitepackages()}"
PY
  preload=()
  # A sanitizer build's module takes the runtime as a shared library (plugin/python).
  [ -n "$flags" ] && preload=(LD_PRELOAD="$("$cxx" -print-file-name=libclang_rt.asan-x86_64.so)" ASAN_OPTIONS=detect_leaks=0)
  env "${preload[@]}" SPECDEN_MODELS="$tmp/prefix/share/specden/models" PYTHONPATH="$(dirname "$module")" /usr/bin/python3 -c \
    "import specden, numpy as np; assert specden.denoise(np.full((8, 8, 3), 0.5, np.float32), mode='mc').shape == (8, 8, 3)"
fi
