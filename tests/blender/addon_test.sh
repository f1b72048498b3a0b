#!/usr/bin/env bash
# The Blender add-on, headless: Debian's Blender 3.4 with factory settings loads the
# add-on from the source tree and the specden module from the build tree.
# Usage: addon_test.sh SOURCE_DIR PYTHON_MODULE_DIR
set -euo pipefail
src=$1; module=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/scripts/addons"
ln -s "$src/plugin/blender/specden_blender" "$tmp/scripts/addons/specden_blender"
PYTHONDONTWRITEBYTECODE=1 BLENDER_USER_SCRIPTS="$tmp/scripts" SPECDEN_TEST_OUT="$tmp/out" SPECDEN_PYTHON_MODULE="$module" \
  timeout 600 blender -b --factory-startup --python-exit-code 1 -P "$src/tests/blender/addon_test.py"
