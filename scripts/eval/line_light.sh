#!/usr/bin/env bash
# Narrow-band light: the held-out caustic scenes lit mostly by a line (7003: 450 nm with CIE F6,
# 7019: 635 nm with a 3371 K blackbody; G is negative in 96 % / 99 % of their references), at
# 16 and 64 spp, with the gamut step and the emitters off and on, and optionally other weights
# for the default. Prints the table of docs/evaluation.md, "Narrow-band light": per scene and
# spp, the default's and the preview's mean luminance over the input's, their emitters over the
# reference's, and MSE and colour shift over the input's (one reference: no truth correction).
# Usage: scripts/eval/line_light.sh [SPECDEN] [NAME=WEIGHTS ...]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
specden=${1:-$here/../../build/plugin/specden}
shift || true
data=${SPECDEN_DATASET:-$here/../../../shared/dataset}/caustics
scenes=${LINE_SCENES:-7003,7019}
[ -d "$data" ] || { echo "line_light.sh: $data: no such folder (set SPECDEN_DATASET)" >&2; exit 1; }
python=/usr/bin/python3
[ -x "$python" ] || python=python3
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
runs=("before (gamut=0, emitters=0)|--gamut 0 --emitters 0|" "today|--gamut 1 --emitters 1|")
for w in "$@"; do runs+=("${w%%=*}|--gamut 1 --emitters 1|--single-model ${w#*=}"); done
for k in "${!runs[@]}"; do
  IFS='|' read -r name flags model <<< "${runs[k]}"
  # shellcheck disable=SC2086
  "$specden" eval --dataset "$data" --scenes "$scenes" --precision fp32 --per-scene --format json $flags $model \
    -o "$tmp/$k.json" > /dev/null 2>&1
  echo "$name" > "$tmp/$k.name"
done
"$python" - "$tmp" "${#runs[@]}" <<'PY'
import json, sys
tmp, n = sys.argv[1], int(sys.argv[2])
print('| weights, steps | scene, spp | default: light / input\'s | emitters | MSE / input\'s | colour shift / input\'s | preview: light / input\'s | colour shift / input\'s |')
print('|---|---|---|---|---|---|---|---|')
for k in range(n):
    name = open(f'{tmp}/{k}.name').read().strip()
    for g in json.load(open(f'{tmp}/{k}.json')):
        r = {x['output']: x for x in g['rows']}
        i, a, f = r['noisy input'], r['all-in-one'], r['fast preview']
        em = f"{a['emitter_light']:.2f}" if 'emitter_light' in a else ''
        print(f"| {name} | {g['group'].replace('scene_', '')} | {a['light'] / i['light']:.3f} | {em} | "
              f"{a['mse'] / i['mse']:.3f} | {a['colour_shift'] / i['colour_shift']:.3f} | "
              f"{f['light'] / i['light']:.3f} | {f['colour_shift'] / i['colour_shift']:.3f} |")
PY
