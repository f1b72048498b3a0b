#!/usr/bin/env bash
# Data-parallel specden-train over MPI on one machine, on a fixture dataset:
#  - 2 processes give the weights of 1 process with the same global batch and
#    seed, within the tolerance that summation order allows (see compare below);
#  - a checkpoint from 2 processes resumes on 1, and one from 1 resumes on 2;
#  - a process that dies fails the whole job with a message, within a time bound.
# Usage: mpi_train_test.sh SPECDEN_TRAIN DATA_DIR SOURCE_DIR
set -euo pipefail
train=$1; data=$2; src=$3
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for s in 1 2 3; do
  mkdir -p "$tmp/data/scene_$s"
  cp "$data/glass64_ref.exr" "$tmp/data/scene_$s/ref.exr"
  cp "$data/glass64_spp0016.exr" "$tmp/data/scene_$s/spp0016.exr"
done
# Under AddressSanitizer (CI's second build), Open MPI's own allocations in the
# components it dlopens and unloads at MPI_Finalize show up as leaks that LSan
# cannot attribute to a library to suppress; leak checking is off for these runs,
# every other ASan and UBSan check stays on.
export ASAN_OPTIONS="${ASAN_OPTIONS:-}${ASAN_OPTIONS:+:}detect_leaks=0"
mpi=(timeout 120 mpirun --oversubscribe -np 2)
[ "$(id -u)" -eq 0 ] && mpi+=(--allow-run-as-root)
# fp32, so that the only difference between 1 and 2 processes is summation order.
common=(--data "$tmp/data" --val-scenes 3 --net srd --batch 4 --crop 32 --steps 6 --lr 1e-3 --warmup 1
        --precision fp32 --log-every 1 --checkpoint-every 1000)
fail() { echo "mpi_train_test: $*"; exit 1; }
cd "$tmp"
"$train" "${common[@]}" -o one.safetensors > one.log || fail "1 process: $(cat one.log)"
"${mpi[@]}" "$train" "${common[@]}" -o two.safetensors > two.log 2>&1 || fail "2 processes: $(cat two.log)"
grep -q "2 processes, 2 crops each" two.log || fail "the run did not split the batch: $(cat two.log)"
grep -q "allreduce .* ms/step" two.log || fail "no allreduce timing in the progress lines"
[ "$(ls two.safetensors*)" = "$(printf 'two.safetensors\ntwo.safetensors.ckpt')" ] || fail "unexpected files: $(ls two.safetensors*)"
# The starting weights (a step at learning rate 0), and a control from them: another
# seed draws other crops, so it must differ far more than summation order does.
"$train" "${common[@]}" --steps 1 --lr 0 -o init.safetensors > init.log
"$train" "${common[@]}" --init init.safetensors --seed 2 -o other.safetensors > other.log

# Resume across process counts: stop at step 3 with one count, finish with the other.
"${mpi[@]}" "$train" "${common[@]}" --stop-at 3 -o two_then_one.safetensors > a.log 2>&1 || fail "$(cat a.log)"
grep -q "stopped at step 3" a.log || fail "no stop message: $(cat a.log)"
[ ! -e two_then_one.safetensors ] || fail "a stopped run exported weights"
"$train" "${common[@]}" --resume two_then_one.safetensors.ckpt -o two_then_one.safetensors > b.log || fail "$(cat b.log)"
"$train" "${common[@]}" --stop-at 3 -o one_then_two.safetensors > c.log || fail "$(cat c.log)"
"${mpi[@]}" "$train" "${common[@]}" --resume one_then_two.safetensors.ckpt -o one_then_two.safetensors > d.log 2>&1 \
  || fail "$(cat d.log)"

PYTHONPATH="$src/tests" python3 - <<'PY'
# Tolerance. Every run takes the same crops; 1 and 2 processes differ only in the
# order in which per-crop gradients are summed (oneDNN's reduction over the batch
# inside a process, then MPI's sum). In float32 that changes a gradient by a few
# ulps, a relative 1e-6 or so. Adam divides by the running RMS of the gradient, so
# a component's update changes by about that relative amount too, except where a
# gradient is near zero; then its update is still bounded by the learning rate
# (|m / sqrt(v)| <= 1 for steady signs). So: (1) every weight within
# 2 * lr * steps of the 1-process run, the most any rounding can move it, and
# (2) the difference small against how far training moved the weights:
# ||w2 - w1|| <= 1e-3 * ||w1 - w0|| (measured: about 1e-6), while another seed
# differs by more than 1e-1 of it (measured: about 0.5).
import math, read_safetensors as st
def load(p): return st.read(p)[1]
one, two, other = load("one.safetensors"), load("two.safetensors"), load("other.safetensors")
init = load("init.safetensors")
lr, steps = 1e-3, 6
def dist(a, b):
    return math.sqrt(sum((x - y) ** 2 for k in a if not k.startswith("adam") for x, y in zip(a[k], b[k])))
def maxdiff(a, b):
    return max(abs(x - y) for k in a if not k.startswith("adam") for x, y in zip(a[k], b[k]))
moved, control = dist(one, init), dist(one, other)
print(f"mpi_train_test: training moved the weights by {moved:.3e}; another seed ends {control:.3e} away")
assert control > 0.1 * moved, "the control run is too close to tell rounding from different data"
for name, w in [("2 processes", two), ("2 then 1", load("two_then_one.safetensors")),
                ("1 then 2", load("one_then_two.safetensors"))]:
    d, m = dist(one, w), maxdiff(one, w)
    print(f"mpi_train_test: {name}: ||w - w1|| = {d:.3e} ({d / moved:.1e} of the training), max |w - w1| = {m:.3e}")
    assert m <= 2 * lr * steps, f"{name}: a weight moved {m} > 2 * lr * steps"
    assert d <= 1e-3 * moved, f"{name}: differs by {d}, more than 1e-3 of the {moved} training moved"
PY

# A process that dies: the job ends with an error, not a hang.
"${mpi[@]}" "$train" "${common[@]}" --steps 100000 -o dead.safetensors > dead.log 2>&1 &
job=$!
for _ in $(seq 1 100); do grep -q "^step 2/" dead.log 2>/dev/null && break; sleep 0.2; done
grep -q "^step 2/" dead.log || fail "the job to kill did not start: $(cat dead.log)"
victim=$(pgrep -f "specden-train.*dead.safetensors" | grep -v "^$job\$" | tail -n 1)
kill -9 "$victim"
status=0
wait "$job" || status=$?
[ "$status" -ne 0 ] || fail "the job succeeded after a process was killed"
[ "$status" -ne 124 ] || fail "the job hung after a process was killed (timeout)"
grep -qi "signal 9\|killed\|exited on signal\|aborted" dead.log || fail "no message about the dead process: $(tail -5 dead.log)"
echo "mpi_train_test: ok"
