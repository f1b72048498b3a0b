#!/usr/bin/env bash
# The README's figures are what scripts/make_figures.sh makes from the shipped models:
# regenerate them and compare. The tolerance allows fp32 summation-order
# differences between CPUs (a few 8-bit levels on a few pixels), not a model change.
set -euo pipefail
specden=$1; source=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cd "$source"
bash scripts/make_figures.sh "$tmp" "$specden" > /dev/null
status=0
for f in glass_noisy glass_srd glass_mc glass_merged glass_single glass_ref glass \
         texture_noisy texture_merged texture_single texture_ref texture_albedo texture; do
  rc=0
  idiff -fail 0.02 -failpercent 0.5 -warn 0.004 "docs/figures/$f.png" "$tmp/$f.png" > "$tmp/$f.diff" || rc=$?
  if [ "$rc" -gt 1 ]; then
    echo "figures: docs/figures/$f.png differs from what the models make now:"; cat "$tmp/$f.diff"; status=1
  fi
done
exit $status
