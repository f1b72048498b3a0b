#!/usr/bin/env bash
# Regenerates the README's before/after crops from the shipped models:
#   noisy | SRd | MC | merged | default | reference  ->  docs/figures/glass.png (and one PNG each)
#   noisy | merged | all-in-one | reference | albedo  ->  docs/figures/texture.png
# Usage: scripts/make_figures.sh [OUTDIR] [SPECDEN_BINARY]
# fp32 so that the figures do not depend on whether the CPU has bf16.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-docs/figures}
specden=${2:-./build/plugin/specden}
mkdir -p "$out"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
noisy=examples/data/glass_spp0016.exr
ref=examples/data/glass_ref.exr
for mode in srd mc merged single; do
  "$specden" "$noisy" --denoise:mode=$mode:precision=fp32 -o:datatype=float "$tmp/$mode.exr" > /dev/null
done
# One display exposure for every panel (the example's automatic exposure), then sRGB.
exposure=1.5
to_png() { oiiotool "$1" --ch R,G,B --mulc $exposure,$exposure,$exposure --clamp:min=0:max=1 \
             --colorconvert linear sRGB -d uint8 -o "$2"; }
to_png "$noisy" "$out/glass_noisy.png"
to_png "$tmp/srd.exr" "$out/glass_srd.png"
to_png "$tmp/mc.exr" "$out/glass_mc.png"
to_png "$tmp/merged.exr" "$out/glass_merged.png"
to_png "$tmp/single.exr" "$out/glass_single.png"
to_png "$ref" "$out/glass_ref.png"
oiiotool "$out/glass_noisy.png" "$out/glass_srd.png" "$out/glass_mc.png" "$out/glass_merged.png" \
         "$out/glass_single.png" "$out/glass_ref.png" --mosaic:pad=4 6x1 -o "$out/glass.png"
echo "figures: wrote $out/glass.png"

# Texture (a crop of our own validation scene 5001: a grid wall behind dispersive glass, a
# dotted floor): noisy | merged | all-in-one | reference | the albedo the networks see.
noisy=examples/data/texture_spp0016.exr
ref=examples/data/texture_ref.exr
for mode in merged single; do
  "$specden" "$noisy" --denoise:mode=$mode:precision=fp32 -o:datatype=float "$tmp/t_$mode.exr" > /dev/null
done
exposure=4
to_png "$noisy" "$out/texture_noisy.png"
to_png "$tmp/t_merged.exr" "$out/texture_merged.png"
to_png "$tmp/t_single.exr" "$out/texture_single.png"
to_png "$ref" "$out/texture_ref.png"
oiiotool "$noisy" --ch Albedo.R,Albedo.G,Albedo.B --chnames R,G,B --clamp:min=0:max=1 \
         --colorconvert linear sRGB -d uint8 -o "$out/texture_albedo.png"
oiiotool "$out/texture_noisy.png" "$out/texture_merged.png" "$out/texture_single.png" "$out/texture_ref.png" \
         "$out/texture_albedo.png" --mosaic:pad=4 5x1 -o "$out/texture.png"
echo "figures: wrote $out/texture.png"
