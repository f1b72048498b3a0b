#!/usr/bin/env bash
# Proves a pbrt-v4 build renders the dataset's bits: renders a dataset scene made with the
# portable build (ids 1000-1027) at 16 spp, seed 1, as the dataset's render.sh does, and compares
# every channel with the dataset's spp0016.exr, bit for bit (oiiotool --diff, no tolerance).
#
#   check_pbrt_build.sh PBRT SCENE_DIR      e.g. ../shared/dataset/train/scene_1014
#
# Exit status 0 when all 13 channels are identical; otherwise oiiotool's report and 1.
set -euo pipefail
pbrt=$1 scene=$2
keep="R,G,B,Albedo.R,Albedo.G,Albedo.B,Ns.X,Ns.Y,Ns.Z,P.Z,Variance.R,Variance.G,Variance.B"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$pbrt" --quiet --nthreads "$(nproc)" --spp 16 --seed 1 --outfile "$tmp/full.exr" "$scene/scene.pbrt"
oiiotool --nosoftwareattrib "$tmp/full.exr" --ch "$keep" --eraseattrib Exif:ImageHistory -d half \
  --compression zip -o "$tmp/spp0016.exr"
for ch in ${keep//,/ }; do
  if ! oiiotool "$tmp/spp0016.exr" --ch "$ch" "$scene/spp0016.exr" --ch "$ch" --diff --fail 0 --warn 0 > "$tmp/diff.txt" 2>&1; then
    echo "check_pbrt_build.sh: $ch differs from $scene/spp0016.exr:" >&2
    cat "$tmp/diff.txt" >&2
    exit 1
  fi
done
echo "check_pbrt_build.sh: $(basename "$scene") at 16 spp matches the dataset in all 13 channels"
