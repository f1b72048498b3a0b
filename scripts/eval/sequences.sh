#!/usr/bin/env bash
# The temporal modes against per-frame denoising on the validation sequences of the render
# manifest (set seq_val: 5100-5107 a camera path, 5120-5127 with a moving object too), at
# 16 and 64 spp (those in the cache), noise-corrected with the two references of each frame
# (scripts/eval/sequence_metrics.py): frames as stills (:temporal=0), the training-free blend
# (:temporal=blend) and the temporal network (the default where one is installed; TEMPORAL_MODEL
# names other weights), with each run's seconds per frame. Renders come from the cache
# (render_missing.sh --only seq_val makes them). Prints the tables of docs/evaluation.md,
# "Sequences".
# Usage: scripts/eval/sequences.sh [SPECDEN] [OUTDIR]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
specden=${1:-$here/../../build/plugin/specden}
out=${2:-$(mktemp -d)}
mkdir -p "$out"
renders=${SPECDEN_DATA:-$HOME/.cache/specden}/renders/seq_val
python=/usr/bin/python3
[ -x "$python" ] || python=python3
network=--denoise
[ -n "${TEMPORAL_MODEL:-}" ] && network="--denoise:temporalmodel=$TEMPORAL_MODEL"
# Seconds per frame of one run (the whole sequence's wall clock over its frames).
timed() { local t0 t1; t0=$(date +%s.%N); "$@" > /dev/null; t1=$(date +%s.%N); echo "$t0 $t1" | awk '{printf "%.3f", ($2 - $1) / 8}'; }
for first in 5100 5120; do
  last=$((first + 7))
  for spp in 0016 0064; do
    [ -f "$renders/scene_$first/spp$spp.exr" ] || continue
    in="$renders/scene_#/spp$spp.exr"
    t_still=$(timed "$specden" --frames "$first-$last" "$in" --denoise:temporal=0 -o "$out/still_${spp}_#.exr")
    t_blend=$(timed "$specden" --frames "$first-$last" "$in" --denoise:temporal=blend -o "$out/blend_${spp}_#.exr")
    t_net=$(timed "$specden" --frames "$first-$last" "$in" "$network" -o "$out/temporal_${spp}_#.exr")
    echo "sequence $first-$last, $((10#$spp)) spp (seconds a frame: per frame $t_still, blend $t_blend, default $t_net):"
    echo
    "$python" "$here/sequence_metrics.py" --ref "$renders/scene_#/ref.exr" --ref-b "$renders/scene_#/ref_b.exr" \
      --frames "$first-$last" "noisy input=$in" "per frame (temporal off)=$out/still_${spp}_#.exr" \
      "blend (:temporal blend)=$out/blend_${spp}_#.exr" "temporal (the default)=$out/temporal_${spp}_#.exr"
    echo
  done
done
# The picture (docs/figures/sequence.png with FIGURE=docs/figures/sequence.png): frame 5125 of
# the moving-object sequence at 16 spp, noisy | per frame | blend | default | reference, and
# below each its change from frame 5124 (|difference| x 8): shimmer shows as blotches of colour
# in the change, where the reference changes only where the picture moves (and by its noise).
if [ -n "${FIGURE:-}" ]; then
  in="$renders/scene_#/spp0016.exr"
  "$specden" --frames 5120-5127 "$in" --denoise:temporal=0 -o "$out/still_0016_#.exr" > /dev/null
  "$specden" --frames 5120-5127 "$in" --denoise:temporal=blend -o "$out/blend_0016_#.exr" > /dev/null
  "$specden" --frames 5120-5127 "$in" "$network" -o "$out/temporal_0016_#.exr" > /dev/null
  frame() { case $1 in noisy) echo "$renders/scene_$2/spp0016.exr" ;; ref) echo "$renders/scene_$2/ref.exr" ;; *) echo "$out/${1}_0016_$2.exr" ;; esac; }
  tiles=() changes=()
  for k in noisy still blend temporal ref; do
    tiles+=("$(frame $k 5125)" --ch R,G,B)
    changes+=("$(frame $k 5125)" --ch R,G,B "$(frame $k 5124)" --ch R,G,B --sub --abs --mulc 8)
  done
  if [ -n "${FIGURE:-}" ]; then
    oiiotool "${tiles[@]}" "${changes[@]}" --mosaic:pad=2 5x2 --colorconvert linear sRGB -d uint8 -o "$FIGURE"
    echo "wrote $FIGURE"
  fi
  if [ -n "${ANIMATION:-}" ]; then
    frames=()
    for f in $(seq 5120 5127); do
      for k in noisy still blend temporal ref; do frames+=("$(frame $k "$f")" --ch R,G,B); done
      frames+=(--mosaic:pad=2 5x1 --colorconvert linear sRGB -d uint8)
      [ "$f" = 5120 ] || frames+=(--siappend)
    done
    oiiotool "${frames[@]}" --attrib FramesPerSecond 4/1 -o "$ANIMATION"
    echo "wrote $ANIMATION"
  fi
fi
