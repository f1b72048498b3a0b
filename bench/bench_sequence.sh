#!/usr/bin/env bash
# bench_sequence: the command end to end on a 10-frame 1280x720 sequence (half EXRs with
# the dataset's 13 channels), against what oiiotool takes to read and write the same
# frames, all in the same run:
#   - oiiotool, one run over the frames (read + write only);
#   - specden --denoise:mode=fast, one run (target: per frame <= 0.8x oiiotool's);
#   - specden --denoise (the default), one run (target: per frame <= the default's
#     in-memory time, bench_frame, + 0.5x oiiotool's), and 10 separate runs;
#   - specden --denoise:temporal=0, one run: the frames as stills. The frames carry pbrt's
#     camera matrices (the same camera: every pixel follows its history), so the default
#     one run is the temporal mode at its full cost (the temporal network where one is
#     installed, or TEMPORAL_MODEL names one; target: <= 1.3x the stills), and
#     --denoise:temporal=blend the blend's (target: <= 1.25x);
#   - bench_frame: the default and fast in memory, for the target and the overhead.
# Usage: bench/bench_sequence.sh [SPECDEN] [FRAMES] [BUILD]
set -euo pipefail
cd "$(dirname "$0")/.."
specden=${1:-./build/plugin/specden}
default=--denoise
[ -n "${TEMPORAL_MODEL:-}" ] && default="--denoise:temporalmodel=$TEMPORAL_MODEL"
frames=${2:-10}
build=${3:-build}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# 720p frames with every AOV, from the bundled example (resized, so each frame is
# a whole 1280x720 image with colour, albedo, normal and depth).
oiiotool examples/data/glass_spp0016.exr --resize 1280x720 -o "$tmp/frame.exr"
for f in $(seq 1 "$frames"); do cp "$tmp/frame.exr" "$(printf "$tmp/in.%04d.exr" "$f")"; done
now() { date +%s.%N; }
t0=$(now)
oiiotool --frames "1-$frames" "$tmp/in.#.exr" -o "$tmp/copy.#.exr"
t1=$(now)
"$specden" --frames "1-$frames" "$tmp/in.#.exr" --denoise:mode=fast -o "$tmp/fast.#.exr" > /dev/null
t2=$(now)
"$specden" --frames "1-$frames" "$tmp/in.#.exr" "$default" -o "$tmp/seq.#.exr" > /dev/null
t3=$(now)
for f in $(seq 1 "$frames"); do
  n=$(printf %04d "$f")
  "$specden" "$tmp/in.$n.exr" "$default" -o "$tmp/one.$n.exr" > /dev/null
done
t4=$(now)
"$specden" --frames "1-$frames" "$tmp/in.#.exr" --denoise:temporal=0 -o "$tmp/still.#.exr" > /dev/null
t5=$(now)
"$specden" --frames "1-$frames" "$tmp/in.#.exr" --denoise:temporal=blend -o "$tmp/blend.#.exr" > /dev/null
t6=$(now)
cmp -s "$tmp/seq.0001.exr" "$tmp/one.0001.exr" || { echo "bench_sequence: outputs differ" >&2; exit 1; }
"$specden" --frames 2 "$tmp/in.#.exr" --info "$default" -o "$tmp/seq.#.exr" | grep -Eq "^temporal: (network: )?history from" ||
  { echo "bench_sequence: the sequence did not run temporally" >&2; exit 1; }
mem_default=$("$build/bench/bench_frame" "$tmp/frame.exr" 3)
mem_fast=$("$build/bench/bench_frame" "$tmp/frame.exr" 3 auto - fast)
python3 - "$t0" "$t1" "$t2" "$t3" "$t4" "$t5" "$t6" "$frames" "$mem_default" "$mem_fast" <<'PY'
import sys
t0, t1, t2, t3, t4, t5, t6, n, mem_default, mem_fast = map(float, sys.argv[1:11])
oiio, fast, seq, sep, still = (t1 - t0) / n, (t2 - t1) / n, (t3 - t2) / n, (t4 - t3) / n, (t5 - t4) / n
blend = (t6 - t5) / n
mem_default, mem_fast = mem_default / 1e3, mem_fast / 1e3
default_target = mem_default + 0.5 * oiio
print(f'{{"case":"sequence_720p","frames":{int(n)},"oiiotool_s":{oiio:.3f},"fast_s":{fast:.3f},'
      f'"default_s":{seq:.3f},"stills_s":{still:.3f},"blend_s":{blend:.3f},"separate_s":{sep:.3f},"default_in_memory_s":{mem_default:.3f},'
      f'"fast_in_memory_s":{mem_fast:.3f}}}')
print("| per frame (1280x720, 13 half channels) | s |")
print("|---|---|")
print(f"| oiiotool read + write (one run over {int(n)} frames) | {oiio:.3f} |")
print(f"| specden --denoise:mode=fast (one run) | {fast:.3f} |")
print(f"| specden --denoise, the default (one run, temporal) | {seq:.3f} |")
print(f"| specden --denoise:temporal=0 (one run, stills) | {still:.3f} |")
print(f"| specden --denoise:temporal=blend (one run) | {blend:.3f} |")
print(f"| specden --denoise, {int(n)} separate runs | {sep:.3f} |")
print(f"| the default in memory (bench_frame) | {mem_default:.3f} |")
print(f"| fast in memory (bench_frame) | {mem_fast:.3f} |")
print(f"fast / oiiotool: {fast / oiio:.2f} (target <= 0.80)")
print(f"default: {seq:.3f} s against in-memory + 0.5 x oiiotool = {default_target:.3f} s: "
      f"{seq / default_target:.2f}x (target <= 1.00)")
print(f"sequence speed-up over separate runs: {sep / seq:.2f}x")
print(f"default (temporal) / stills: {seq / still:.2f} (target <= 1.30)")
print(f"blend / stills: {blend / still:.2f} (target <= 1.25)")
PY
