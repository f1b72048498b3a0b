#!/usr/bin/env bash
# bench_default: the default mode end to end on one 1280x720 frame in memory (bench_frame,
# median of RUNS), the same without the colour anchor (anchor=0) and without the gamut and
# emitter steps (gamut=0:emitters=0), its one-pass setting
# (symmetric=0), the fast preview with and without its colour anchor, and optionally a candidate all-in-one
# network (e.g. a kernel-predicting one), all timed in the same run on the same machine, with
# the single 3x3 convolution peak of that run (bench_inference --peak), so that figures from
# different CPUs compare as ratios.
# Usage: bench/bench_default.sh [CANDIDATE.safetensors|-] [RUNS] [PRECISION]
set -euo pipefail
cd "$(dirname "$0")/.."
candidate=${1:--} runs=${2:-5} precision=${3:-auto}
bench=./build/bench/bench_frame
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
oiiotool examples/data/glass_spp0016.exr --resize 1280x720 -o "$tmp/frame.exr"
for p in fp32 bf16; do
  ./build/bench/bench_inference --peak "$p" 2> /dev/null || true  # bf16 fails where the CPU has none
done
default=$("$bench" "$tmp/frame.exr" "$runs" "$precision")
no_anchor=$("$bench" "$tmp/frame.exr" "$runs" "$precision" - - 1 0)
no_gamut=$("$bench" "$tmp/frame.exr" "$runs" "$precision" - - 1 1 0)
one_pass=$("$bench" "$tmp/frame.exr" "$runs" "$precision" - - 0)
preview=$("$bench" "$tmp/frame.exr" "$runs" "$precision" - fast)
preview_no_anchor=$("$bench" "$tmp/frame.exr" "$runs" "$precision" - fast -1 0)
other=0
[ "$candidate" = - ] || other=$("$bench" "$tmp/frame.exr" "$runs" "$precision" "$candidate")
python3 - "$default" "$one_pass" "$other" "$candidate" "$no_anchor" "$preview" "$preview_no_anchor" "$no_gamut" <<'PY'
import sys
d, o, c, name, a = float(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]), sys.argv[4], float(sys.argv[5])
f, fa, g = float(sys.argv[6]), float(sys.argv[7]), float(sys.argv[8])
line = (f'{{"case":"default_720p","default_ms":{d:.1f},"no_anchor_ms":{a:.1f},"no_anchor_ratio":{a/d:.3f},'
        f'"one_pass_ms":{o:.1f},"one_pass_ratio":{o/d:.3f},"preview_ms":{f:.1f},"preview_ratio":{f/d:.3f},'
        f'"preview_no_anchor_ms":{fa:.1f},"preview_no_anchor_ratio":{fa/f:.3f},'
        f'"no_gamut_ms":{g:.1f},"no_gamut_ratio":{g/d:.3f}')
if name != '-':
    line += f',"candidate_ms":{c:.1f},"candidate_ratio":{c/d:.3f}'
print(line + '}')
print(f"default (shipped all-in-one, 3 passes, colour anchor): {d:.1f} ms; without the anchor (anchor=0): {a:.1f} ms, "
      f"ratio {a/d:.3f}; one pass (symmetric=0): {o:.1f} ms, ratio {o/d:.3f}; "
      f"without the gamut and emitter steps (gamut=0:emitters=0): {g:.1f} ms, ratio {g/d:.3f}")
print(f"fast preview (mode=fast, one pass, its colour anchor): {f:.1f} ms, ratio {f/d:.3f} to the default; "
      f"without its anchor: {fa:.1f} ms, ratio {fa/f:.3f} to the preview")
if name != '-':
    print(f"{name}: {c:.1f} ms; ratio {c/d:.3f}")
PY
