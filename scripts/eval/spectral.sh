#!/usr/bin/env bash
# Band denoising designs side by side on the render manifest's spectral validation scenes
# (set spectral_val: pbrt-v4's spectral film, 16 bands, 128 px; render_missing.sh --only
# spectral_val makes them in the cache), at 16 and 64 spp, each scored by
# `specden eval --bands` against the truth from the scene's two references. The AOVs come from
# each scene's gbuffer.exr (--albedo/--normal/--depth). Prints the tables of
# docs/evaluation.md, "Spectral images"; with FIGURE=PNG also draws its picture.
# Usage: scripts/eval/spectral.sh [SPECDEN] [OUTDIR]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
specden=${1:-$here/../../build/plugin/specden}
out=${2:-$(mktemp -d)}
mkdir -p "$out"
renders=${SPECDEN_DATA:-$HOME/.cache/specden}/renders/spectral_val
python=/usr/bin/python3
[ -x "$python" ] || python=python3
# name=modifiers of --denoise
designs=("off=:spectral=off" "shared, not held to the RGB=:bandmatch=0" "shared (the default)=" "per-band=:spectral=per-band")
scenes=()
for d in "$renders"/scene_*; do [ -s "$d/ref_b.exr" ] && scenes+=("$d"); done
[ ${#scenes[@]} -gt 0 ] || { echo "spectral.sh: no scenes with ref_b.exr in $renders (render_missing.sh --only spectral_val)" >&2; exit 1; }
for d in "${scenes[@]}"; do
  id=${d##*_}
  for spp in 0016 0064; do
    files=()
    for k in "${!designs[@]}"; do
      o="$out/${id}_${spp}_$k.exr"
      "$specden" --info "$d/spp$spp.exr" --albedo "$d/gbuffer.exr" --normal "$d/gbuffer.exr" --depth "$d/gbuffer.exr" \
        "--denoise${designs[k]#*=}" -o "$o" > "$out/${id}_${spp}_$k.log" 2>&1
      files+=("$o")
    done
    "$specden" eval --bands "$d/spp$spp.exr" "${files[@]}" --ref "$d/ref.exr" --ref-b "$d/ref_b.exr" --format json \
      > "$out/${id}_${spp}.json"
  done
done
"$python" "$here/spectral_tables.py" "$out" "${designs[@]%%=*}"
if [ -n "${FIGURE:-}" ]; then
  "$python" "$here/spectral_figure.py" "$FIGURE" "$out" "$renders"
fi
