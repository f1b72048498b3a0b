#!/usr/bin/env bash
# Render generated scenes into specden's dataset layout, the same as ../shared/dataset's:
#   render_scenes.sh PBRT DIR "NOISY_SPP_LIST" REF_SPP [REF_B_SEED]
# For every DIR/scene_<id>/scene.pbrt it writes sppNNNN.exr (noisy, seed 1) and ref.exr
# (REF_SPP samples, seed 7777: independent noise) beside it, and with REF_B_SEED a second,
# independent reference ref_b.exr (the same spp, that seed; the dataset's second references
# use 8801), which `specden eval` uses to subtract the references' own noise from its
# scores. It keeps only the channels specden
# reads, in half float with ZIP compression. A render that exists is skipped, so an interrupted
# run resumes; each render is written to a temporary name and renamed when complete.
# Needs pbrt-v4 built by build_pbrt.sh (first-hit albedo) and oiiotool.
set -euo pipefail
pbrt=$1 dir=$2 spps=$3 refspp=$4 refbseed=${5:-}
threads=${SPECDEN_RENDER_THREADS:-$(nproc)}

# shellcheck source-path=SCRIPTDIR source=render_lib.sh
. "$(dirname "$0")/render_lib.sh"

shopt -s nullglob
scenes=("$dir"/scene_*/scene.pbrt)
[ ${#scenes[@]} -gt 0 ] || { echo "render_scenes.sh: no $dir/scene_*/scene.pbrt" >&2; exit 1; }
for f in "${scenes[@]}"; do
  d=$(dirname "$f")
  start=$SECONDS
  for s in $spps; do render "$f" "$d/spp$(printf %04d "$s").exr" "$s" 1; done
  render "$f" "$d/ref.exr" "$refspp" 7777
  [ -z "$refbseed" ] || render "$f" "$d/ref_b.exr" "$refspp" "$refbseed"
  echo "$(basename "$d") done in $((SECONDS - start)) s"
done
