#!/usr/bin/env bash
# More noisy realisations of scenes: the same view rendered again with other sampler seeds,
# so that training sees several noise patterns per scene (the paper duplicated views with
# different seeds; a 16-spp render costs 1/32 of a 512-spp reference).
#   render_realisations.sh PBRT SCENES_DIR OUT_DIR "SPP_LIST" "SEED_LIST"
# For every SCENES_DIR/scene_<id>/scene.pbrt it writes OUT_DIR/scene_<id>/sppNNNN_seedK.exr
# for each spp and seed, with the channels render_scenes.sh keeps. specden-train reads them
# with --realisations OUT_DIR (or beside sppNNNN.exr). OUT_DIR may be SCENES_DIR itself; it
# never writes into a scene folder's existing files. Resumable: an existing render is skipped.
# Refused seeds: 1 (the inputs sppNNNN.exr already use it), 7777 and 8801 (the references'
# seeds: the same sampler seed would correlate the input's noise with the target's) and the
# dataset's reserved 9000-9999.
set -euo pipefail
pbrt=$1 scenes_dir=$2 out=$3 spps=$4 seeds=$5
threads=${SPECDEN_RENDER_THREADS:-$(nproc)}
for seed in $seeds; do
  case $seed in
    ''|*[!0-9]*) echo "render_realisations.sh: seed \"$seed\" is not a number" >&2; exit 2 ;;
  esac
  if [ "$seed" -eq 1 ] || [ "$seed" -eq 7777 ] || [ "$seed" -eq 8801 ] || { [ "$seed" -ge 9000 ] && [ "$seed" -le 9999 ]; }; then
    echo "render_realisations.sh: seed $seed is refused (1: the inputs' own; 7777, 8801: the references'; 9000-9999: reserved)" >&2
    exit 2
  fi
done

# shellcheck source-path=SCRIPTDIR source=render_lib.sh
. "$(dirname "$0")/render_lib.sh"

shopt -s nullglob
scenes=("$scenes_dir"/scene_*/scene.pbrt)
[ ${#scenes[@]} -gt 0 ] || { echo "render_realisations.sh: no $scenes_dir/scene_*/scene.pbrt" >&2; exit 1; }
for f in "${scenes[@]}"; do
  id=$(basename "$(dirname "$f")")
  mkdir -p "$out/$id"
  start=$SECONDS
  for s in $spps; do
    for seed in $seeds; do render "$f" "$out/$id/spp$(printf %04d "$s")_seed$seed.exr" "$s" "$seed"; done
  done
  echo "$id done in $((SECONDS - start)) s"
done
