#!/usr/bin/env bash
# The rooms of the source tree, by their include lines: dependencies point one way
# (docs/design.md, "Layout"). A step of a denoise includes the types header
# <specden/options.h>, never an entry point's header; core/ sees neither OIIO nor OCIO.
# Usage: layout_test.sh SOURCE_DIR
set -uo pipefail
src=$1
status=0
# forbid FOLDER PATTERN WHY: no #include in FOLDER matches PATTERN (an extended regex).
forbid() {
  local hits
  hits=$(grep -rnE "^[[:space:]]*#[[:space:]]*include[[:space:]]*[<\"]($2)" "$src/$1" --include='*.h' --include='*.cpp')
  if [ -n "$hits" ]; then
    echo "layout_test: $1: $3:"
    echo "$hits" | sed "s|$src/||"
    status=1
  fi
}
entry='specden/denoise\.h|specden/build_info\.h|plugin/cli/|plugin/python/'
forbid plugin/steps "$entry|plugin/eval/|plugin/train/" "a step includes no entry point's header, nor eval or training"
forbid plugin/pipeline "$entry|plugin/steps/|plugin/eval/|plugin/train/" "the pipeline of roles is below the steps"
forbid plugin/eval "$entry" "eval includes no entry point's header"
forbid plugin/train "$entry" "the training data reader includes no entry point's header"
forbid core "plugin/|ocio/|OpenImageIO/|OpenColorIO/" "core/ sees neither OIIO nor OCIO"
forbid ocio "plugin/|OpenImageIO/" "ocio/ is colour alone"
[ "$status" = 0 ] && echo "layout_test: ok"
exit "$status"
