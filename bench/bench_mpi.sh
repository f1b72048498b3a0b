#!/usr/bin/env bash
# bench_mpi: the cost of data-parallel training's gradient sum against the step
# time, measured in the same run at 1 and 2 processes on this machine (srd, batch 8,
# crop 128, bf16 where the CPU has it), and the projection to 8 and 64 machines.
# Usage: bench/bench_mpi.sh [SPECDEN_TRAIN] [STEPS]
set -euo pipefail
cd "$(dirname "$0")/.."
train=$(realpath "${1:-./build/plugin/specden-train}")
steps=${2:-40}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for s in 1 2; do
  mkdir -p "$tmp/data/scene_$s"
  cp examples/data/glass_ref.exr "$tmp/data/scene_$s/ref.exr"
  cp examples/data/glass_spp0016.exr "$tmp/data/scene_$s/spp0016.exr"
done
common=(--data "$tmp/data" --net srd --batch 8 --crop 128 --steps "$steps" --log-every "$steps"
        --checkpoint-every 0 --lr 1e-4)
root=(); [ "$(id -u)" -eq 0 ] && root=(--allow-run-as-root)
"$train" "${common[@]}" -o "$tmp/one.safetensors" > "$tmp/one.log"
mpirun "${root[@]}" --oversubscribe -np 2 "$train" "${common[@]}" -o "$tmp/two.safetensors" > "$tmp/two.log" 2>&1
python3 - "$tmp/one.log" "$tmp/two.log" <<'PY'
import re, sys
one, two = (open(p).read() for p in sys.argv[1:3])
def last(log, pat):
    m = re.findall(pat, log)
    if not m: sys.exit(f"bench_mpi: no match for {pat!r} in\n{log}")
    return m[-1]
sps1 = float(last(one, r"([\d.]+) samples/s"))
sps2 = float(last(two, r"([\d.]+) samples/s"))
reduce_ms, reduce_pct = map(float, last(two, r"allreduce ([\d.]+) ms/step \(([\d.]+)%\)"))
floats, mib = last(two, r"\((\d+) floats, ([\d.]+) MiB per step\)")
step1 = 8 / sps1 * 1e3
step2 = 8 / sps2 * 1e3
print(f'{{"case":"mpi_srd_b8_c128","step_ms_1":{step1:.1f},"step_ms_2":{step2:.1f},"allreduce_ms_2":{reduce_ms:.2f},'
      f'"allreduce_share_2":{reduce_pct/100:.4f},"gradient_bytes":{int(floats)*4}}}')
print("| processes | ms/step | samples/s | allreduce ms/step | share of the step |")
print("|---|---|---|---|---|")
print(f"| 1 | {step1:.0f} | {sps1:.1f} | 0 (none) | 0% |")
print(f"| 2 (one machine) | {step2:.0f} | {sps2:.1f} | {reduce_ms:.2f} | {reduce_pct:.1f}% |")
# Projection: machines like this one, each with 8 crops per step (weak scaling), so
# the step's compute is the 1-process step. A ring allreduce moves 2 (N-1)/N of the
# gradient bytes in and out of every machine; keeping it under 10% of the step
# needs at least that many bytes per 0.1 step of bandwidth.
grad = int(floats) * 4
print(f"\ngradient per step: {grad/2**20:.2f} MiB ({floats} float32)")
for n in (8, 64):
    moved = 2 * (n - 1) / n * grad
    need = moved / (0.1 * step1 / 1e3)
    print(f"{n} machines: {moved/2**20:.2f} MiB in and out per machine per step; allreduce < 10% of a "
          f"{step1:.0f} ms step needs >= {need*8/1e9:.2f} Gbit/s per machine (plus 2(N-1) = {2*(n-1)} message latencies)")
PY
