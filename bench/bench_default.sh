#!/usr/bin/env bash
# bench_default: the default mode on one 1280x720 frame in memory (bench_frame, median of
# RUNS), against a candidate all-in-one network (e.g. a kernel-predicting one, which runs one
# pass where the direct network runs three), timed in the same run on the same machine.
# Usage: bench/bench_default.sh CANDIDATE.safetensors [RUNS] [PRECISION]
set -euo pipefail
cd "$(dirname "$0")/.."
candidate=$1 runs=${2:-5} precision=${3:-auto}
bench=./build/bench/bench_frame
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
oiiotool examples/data/glass_spp0016.exr --resize 1280x720 -o "$tmp/frame.exr"
default=$("$bench" "$tmp/frame.exr" "$runs" "$precision")
other=$("$bench" "$tmp/frame.exr" "$runs" "$precision" "$candidate")
python3 - "$default" "$other" "$candidate" <<'PY'
import sys
d, c, name = float(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
print(f'{{"case":"default_720p","default_ms":{d:.1f},"candidate_ms":{c:.1f},"ratio":{c/d:.3f}}}')
print(f"default (shipped all-in-one, symmetric): {d:.1f} ms; {name}: {c:.1f} ms; ratio {c/d:.3f}")
PY
