#!/usr/bin/env bash
# A recipe on a two-scene stand-in dataset: run to the end in one go, and again stopped half
# way through a stage and resumed: the two end with the same weights. A second run skips what is
# done; a changed stage is trained again; the weights name their recipe and data list.
# Also: every shipped model agrees with its recipe, and the Models table is what the recipes make.
#   recipe_test.sh SPECDEN_TRAIN FIXTURES REPO [PYTHON]
set -euo pipefail
train=$1; data=$2; repo=$3; py=${4:-python3}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "recipe_test: $*"; exit 1; }
for s in 1 2; do
  mkdir -p "$tmp/data/scene_$s"
  cp "$data/glass64_ref.exr" "$tmp/data/scene_$s/ref.exr"
  cp "$data/glass64_spp0016.exr" "$tmp/data/scene_$s/spp0016.exr"
done
mkdir -p "$tmp/recipes"
# Two recipes, the second starting from the first's stage (as the default starts from mc's).
cat > "$tmp/recipes/base.json" <<EOF
{"name": "base", "data": {"train": ["path:$tmp/data"], "val_scenes": "2"},
 "defaults": {"net": "srd", "features": "color", "batch": 1, "crop": 32, "lr": 0.001, "warmup": 2,
              "precision": "fp32", "checkpoint_every": 1, "log_every": 1, "threads": 1},
 "stages": [{"name": "b1", "loss": "l1", "steps": 3, "seed": 5}]}
EOF
cat > "$tmp/recipes/tiny.json" <<EOF
{"name": "tiny", "data": {"train": ["path:$tmp/data"], "val_scenes": "2"},
 "defaults": {"net": "srd", "features": "color,albedo", "batch": 1, "crop": 32, "lr": 0.001, "warmup": 2,
              "precision": "fp32", "checkpoint_every": 1, "log_every": 1, "threads": 1},
 "stages": [{"name": "t1", "init": "base/b1", "loss": "mix", "steps": 4, "seed": 7},
            {"name": "t2", "init": "t1", "loss": "l2", "steps": 6, "seed": 9},
            {"name": "t2_color", "init": "t2", "features": "color", "loss": "l2", "steps": 2, "seed": 11}]}
EOF
run() { "$py" "$repo/scripts/train/reproduce.py" "$tmp/recipes/tiny.json" --train "$train" "$@"; }
run --work "$tmp/a" > "$tmp/a.log" || fail "uninterrupted run: $(cat "$tmp/a.log")"
run --work "$tmp/b" --stop-at t2:3 > "$tmp/b1.log" || fail "stopped run: $(cat "$tmp/b1.log")"
grep -q 'stopped t2 at step 3' "$tmp/b1.log" || fail "the run did not stop in t2: $(cat "$tmp/b1.log")"
[ ! -e "$tmp/b/tiny/t2.safetensors" ] || fail "a stopped stage exported weights"
[ -e "$tmp/b/tiny/t2.ckpt" ] || fail "a stopped stage left no checkpoint"
run --work "$tmp/b" > "$tmp/b2.log" || fail "resumed run: $(cat "$tmp/b2.log")"
grep -q 'tiny/t2: resuming' "$tmp/b2.log" || fail "the second run did not resume t2: $(cat "$tmp/b2.log")"
grep -q 'tiny/t1: done, skipped' "$tmp/b2.log" || fail "the second run did not skip t1: $(cat "$tmp/b2.log")"
grep -q 'step 4/6' "$tmp/b/tiny/t2.log" || fail "t2 did not go on from step 3: $(cat "$tmp/b/tiny/t2.log")"
if grep -q 'step 1/6' <(sed -n '/resumed/,$p' "$tmp/b/tiny/t2.log"); then fail "t2 started over after resuming"; fi
# The weights (not the metadata, which holds wall times) of both runs are the same.
tensors() { "$py" - "$1" <<'EOF'
import json, struct, sys, hashlib
f = open(sys.argv[1], 'rb'); n = struct.unpack('<Q', f.read(8))[0]
h = json.loads(f.read(n)); h.pop('__metadata__', None)
print(hashlib.sha256(json.dumps(h, sort_keys=True).encode() + f.read()).hexdigest())
EOF
}
for s in t1 t2 t2_color; do
  [ "$(tensors "$tmp/a/tiny/$s.safetensors")" = "$(tensors "$tmp/b/tiny/$s.safetensors")" ] ||
    fail "$s: a resumed run's weights differ from an uninterrupted run's"
done
header() { head -c 8192 "$1" | tr -d '\0'; }
header "$tmp/a/tiny/t2_color.safetensors" | grep -q '"recipe":"tiny/t2_color"' || fail "the weights do not name their recipe"
header "$tmp/a/tiny/t2_color.safetensors" | grep -q '"data_sha256":"[0-9a-f]\{64\}"' || fail "the weights lack the data list's checksum"
header "$tmp/a/tiny/t2_color.safetensors" | grep -q '"features":"color"' || fail "the derived model does not take colour alone"
header "$tmp/a/tiny/t2_color.safetensors" | grep -q '"train_steps":"15"' || fail "the derived model does not count 3 + 4 + 6 + 2 steps"
# Run again: nothing to do.
run --work "$tmp/a" > "$tmp/a2.log"
[ "$(grep -c 'done, skipped' "$tmp/a2.log")" = 4 ] || fail "a finished recipe was trained again: $(cat "$tmp/a2.log")"
# A changed stage trains again, and so does what starts from it; what comes before it does not.
sed -i 's/"steps": 6, "seed": 9/"steps": 5, "seed": 9/' "$tmp/recipes/tiny.json"
run --work "$tmp/a" > "$tmp/a3.log"
grep -q 'tiny/t1: done, skipped' "$tmp/a3.log" || fail "t1 was trained again: $(cat "$tmp/a3.log")"
if grep -q 'tiny/t2: done\|tiny/t2_color: done' "$tmp/a3.log"; then fail "a changed stage was skipped: $(cat "$tmp/a3.log")"; fi
header "$tmp/a/tiny/t2_color.safetensors" | grep -q '"train_steps":"14"' || fail "t2_color was not remade from the new t2"
# A missing data folder and an unknown stage key are named.
sed "s#path:$tmp/data#path:$tmp/nowhere#" "$tmp/recipes/tiny.json" > "$tmp/recipes/missing.json"
if "$py" "$repo/scripts/train/reproduce.py" "$tmp/recipes/missing.json" --train "$train" --work "$tmp/c" 2> "$tmp/c.err"; then
  fail "a missing data folder did not fail"
fi
grep -q "nowhere" "$tmp/c.err" || fail "the error does not name the missing folder: $(cat "$tmp/c.err")"
# A stage alone: it needs the stage it starts from made first; the weights record the stage.
if "$py" "$repo/scripts/train/reproduce.py" "$tmp/recipes/tiny.json" --train "$train" --work "$tmp/d" --stage t2 \
     > "$tmp/d.log" 2>&1; then fail "a stage whose start is not made ran alone"; fi
grep -q "t1, which is not made yet" "$tmp/d.log" || fail "the error does not name the missing start: $(cat "$tmp/d.log")"
header "$tmp/a/tiny/t2.safetensors" | grep -q '"stage_sha256":"[0-9a-f]\{64\}"' || fail "the weights lack the stage's checksum"
header "$tmp/a/tiny/t2.safetensors" | grep -q '"init":"t1"' || fail "the weights do not name their start"
# A temporal stage: sequences beside the stills, a committed still network for first frames,
# the start widened with the history.
for k in 0 1 2; do
  mkdir -p "$tmp/seq/scene_$((5120 + k))"
  cp "$data/pbrt_moving64_f$k.exr" "$tmp/seq/scene_$((5120 + k))/spp0016.exr"
  cp "$data/pbrt_moving64_f$((2 - k)).exr" "$tmp/seq/scene_$((5120 + k))/target.exr"
done
cat > "$tmp/recipes/temporal.json" <<EOF
{"name": "temporal", "data": {"train": ["path:$tmp/data"], "val_scenes": "2"},
 "defaults": {"net": "srd", "batch": 2, "crop": 32, "lr": 0.001, "warmup": 2,
              "precision": "fp32", "checkpoint_every": 1, "log_every": 1, "threads": 1},
 "stages": [{"name": "tt1", "init": "tiny/t2", "features": "color,albedo,history", "loss": "l2", "steps": 2, "seed": 13,
             "still_model": "models/aio.safetensors@HEAD", "history_every": 1, "temporal_weight": 0.5,
             "data": {"train": ["path:$tmp/data"], "sequences": ["path:$tmp/seq"], "val_scenes": "2"}}]}
EOF
"$py" "$repo/scripts/train/reproduce.py" "$tmp/recipes/temporal.json" --train "$train" --work "$tmp/a" > "$tmp/e.log" 2>&1 ||
  fail "a temporal stage: $(cat "$tmp/e.log") $(cat "$tmp/a/temporal/tt1.log" 2>/dev/null)"
grep -q -- "--sequences $tmp/seq" "$tmp/e.log" || fail "the stage's sequences were not passed: $(cat "$tmp/e.log")"
grep -q "1 sequences, 3 frames" "$tmp/a/temporal/tt1.log" || fail "the sequences were not read: $(cat "$tmp/a/temporal/tt1.log")"
grep -q "history of step 1" "$tmp/a/temporal/tt1.log" || fail "the history was not run again: $(cat "$tmp/a/temporal/tt1.log")"
header "$tmp/a/temporal/tt1.safetensors" | grep -q '"features":"color,albedo,history"' || fail "the temporal model takes no history"
"$py" "$repo/scripts/train/reproduce.py" "$tmp/recipes/temporal.json" --train "$train" --work "$tmp/a" > "$tmp/e2.log" 2>&1
grep -q "temporal/tt1: done, skipped" "$tmp/e2.log" || fail "a finished temporal stage was trained again: $(cat "$tmp/e2.log")"
# The shipped models and their recipes; the docs' table.
"$py" "$repo/scripts/train/reproduce.py" --check > "$tmp/check.log" || fail "reproduce.py --check: $(cat "$tmp/check.log")"
"$py" "$repo/scripts/train/models_table.py" --check
"$py" "$repo/scripts/train/models_table.py" --current "$repo/docs/training.md"
echo "recipe_test: ok"
