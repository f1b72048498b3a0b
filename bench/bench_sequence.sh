#!/usr/bin/env bash
# bench_sequence: frames per second of one `specden` run over a 10-frame 1280x720
# sequence (models loaded once) against 10 separate invocations of the same frames,
# timed in the same run. Usage: bench/bench_sequence.sh [SPECDEN] [FRAMES]
set -euo pipefail
cd "$(dirname "$0")/.."
specden=${1:-./build/plugin/specden}
frames=${2:-10}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# 720p frames with every AOV, from the bundled example (resized, so each frame is
# a whole 1280x720 image with colour, albedo, normal and depth).
oiiotool examples/data/glass_spp0016.exr --resize 1280x720 -o "$tmp/frame.exr"
for f in $(seq 1 "$frames"); do cp "$tmp/frame.exr" "$(printf "$tmp/in.%04d.exr" "$f")"; done
now() { date +%s.%N; }
t0=$(now)
"$specden" --frames "1-$frames" "$tmp/in.#.exr" --denoise -o "$tmp/seq.#.exr" > /dev/null
t1=$(now)
for f in $(seq 1 "$frames"); do
  n=$(printf %04d "$f")
  "$specden" "$tmp/in.$n.exr" --denoise -o "$tmp/one.$n.exr" > /dev/null
done
t2=$(now)
cmp -s "$tmp/seq.0001.exr" "$tmp/one.0001.exr" || { echo "bench_sequence: outputs differ" >&2; exit 1; }
python3 - "$t0" "$t1" "$t2" "$frames" <<'PY'
import sys
t0, t1, t2, n = map(float, sys.argv[1:5])
seq, sep = t1 - t0, t2 - t1
print(f'{{"case":"sequence_720p","frames":{int(n)},"sequence_s":{seq:.2f},"separate_s":{sep:.2f}}}')
print(f"| one run, --frames 1-{int(n)} | {seq:.2f} s | {n/seq:.2f} frames/s |")
print(f"| {int(n)} separate runs | {sep:.2f} s | {n/sep:.2f} frames/s |")
print(f"sequence speed-up: {sep/seq:.2f}x (same frames, same run)")
PY
