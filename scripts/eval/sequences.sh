#!/usr/bin/env bash
# The temporal mode against per-frame denoising on the validation sequences of the render
# manifest (set seq_val: 5100-5107 a camera path, 5120-5127 with a moving object too), at
# 16 and 64 spp, noise-corrected with the two references of each frame
# (scripts/eval/sequence_metrics.py). Renders come from the cache (render_missing.sh --only
# seq_val makes them). Prints the tables of docs/evaluation.md, "Sequences".
# Usage: scripts/eval/sequences.sh [SPECDEN] [OUTDIR]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
specden=${1:-$here/../../build/plugin/specden}
out=${2:-$(mktemp -d)}
mkdir -p "$out"
renders=${SPECDEN_DATA:-$HOME/.cache/specden}/renders/seq_val
python=/usr/bin/python3
[ -x "$python" ] || python=python3
for first in 5100 5120; do
  last=$((first + 7))
  for spp in 0016 0064; do
    in="$renders/scene_#/spp$spp.exr"
    "$specden" --frames "$first-$last" "$in" --denoise:temporal=0 -o "$out/still_${spp}_#.exr" > /dev/null
    "$specden" --frames "$first-$last" "$in" --denoise -o "$out/temporal_${spp}_#.exr" > /dev/null
    echo "sequence $first-$last, $((10#$spp)) spp:"
    echo
    "$python" "$here/sequence_metrics.py" --ref "$renders/scene_#/ref.exr" --ref-b "$renders/scene_#/ref_b.exr" \
      --frames "$first-$last" "noisy input=$in" "per frame (temporal off)=$out/still_${spp}_#.exr" \
      "temporal (the default)=$out/temporal_${spp}_#.exr"
    echo
  done
done
# The picture (docs/figures/sequence.png with FIGURE=docs/figures/sequence.png): frame 5125 of
# the moving-object sequence at 16 spp, noisy | per frame | temporal | reference, and below
# each its change from frame 5124 (|difference| x 8): shimmer shows as blotches of colour in
# the change, where the reference changes only where the picture moves (and by its noise).
if [ -n "${FIGURE:-}" ]; then
  "$specden" --frames 5120-5127 "$renders/scene_#/spp0016.exr" --denoise:temporal=0 -o "$out/still_0016_#.exr" > /dev/null
  "$specden" --frames 5120-5127 "$renders/scene_#/spp0016.exr" --denoise -o "$out/temporal_0016_#.exr" > /dev/null
  frame() { case $1 in noisy) echo "$renders/scene_$2/spp0016.exr" ;; ref) echo "$renders/scene_$2/ref.exr" ;; *) echo "$out/${1}_0016_$2.exr" ;; esac; }
  tiles=() changes=()
  for k in noisy still temporal ref; do
    tiles+=("$(frame $k 5125)" --ch R,G,B)
    changes+=("$(frame $k 5125)" --ch R,G,B "$(frame $k 5124)" --ch R,G,B --sub --abs --mulc 8)
  done
  oiiotool "${tiles[@]}" "${changes[@]}" --mosaic:pad=2 4x2 --colorconvert linear sRGB -d uint8 -o "$FIGURE"
  echo "wrote $FIGURE"
fi
