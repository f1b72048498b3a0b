#!/usr/bin/env bash
# specden-train end to end on a two-scene dataset made of the fixtures: a short run
# exports weights, and a fine-tune from them (--init) records the whole budget.
set -euo pipefail
train=$1; data=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for s in 1 2; do
  mkdir -p "$tmp/data/scene_$s"
  cp "$data/glass64_ref.exr" "$tmp/data/scene_$s/ref.exr"
  cp "$data/glass64_spp0016.exr" "$tmp/data/scene_$s/spp0016.exr"
done
common=(--data "$tmp/data" --val-scenes 2 --net srd --batch 1 --crop 32 --log-every 1 --precision fp32)
"$train" "${common[@]}" --steps 3 -o "$tmp/a.safetensors" > "$tmp/a.log"
"$train" "${common[@]}" --steps 2 --loss mix-luma-chroma --init "$tmp/a.safetensors" -o "$tmp/b.safetensors" > "$tmp/b.log"
header() { head -c 4096 "$1" | tr -d '\0'; }
fail() { echo "train_cli_test: $*"; cat "$tmp/a.log" "$tmp/b.log"; exit 1; }
grep -q 'step 3/3' "$tmp/a.log" || fail "no progress line for the last step"
header "$tmp/a.safetensors" | grep -q '"train_steps":"3"' || fail "a.safetensors: train_steps is not 3"
header "$tmp/b.safetensors" | grep -q '"train_steps":"5"' || fail "b.safetensors: train_steps is not 3 + 2"
header "$tmp/b.safetensors" | grep -q 'started from a.safetensors' || fail "b.safetensors: provenance lacks its start"
header "$tmp/b.safetensors" | grep -q '"train_loss":"mix-luma-chroma (Y ' || fail "b.safetensors: loss not recorded"
# A missing --init file is named and writes nothing.
if "$train" "${common[@]}" --steps 1 --init "$tmp/none.safetensors" -o "$tmp/c.safetensors" 2> "$tmp/c.err"; then
  fail "a missing --init file did not fail"
fi
grep -q 'none.safetensors' "$tmp/c.err" || fail "the error does not name the missing file: $(cat "$tmp/c.err")"
[ ! -e "$tmp/c.safetensors" ] || fail "c.safetensors was written"
# Two dataset folders (the shared dataset and one's own renders): scenes of both are found,
# the held-out one is in the second, and the model's provenance names both folders.
mkdir -p "$tmp/own"
mv "$tmp/data/scene_2" "$tmp/own/scene_2"
"$train" --data "$tmp/data" --data "$tmp/own" --val-scenes 2 --net srd --batch 1 --crop 32 --log-every 1 \
  --precision fp32 --steps 1 --detail-weight 0.5 -o "$tmp/d.safetensors" > "$tmp/d.log" || fail "two --data folders: $(cat "$tmp/d.log")"
grep -q '1 training scenes .* 1 validation images' "$tmp/d.log" || fail "two --data folders: $(cat "$tmp/d.log")"
header "$tmp/d.safetensors" | grep -q 'dataset data+own' || fail "d.safetensors: provenance lacks the folders"
header "$tmp/d.safetensors" | grep -q '"train_loss":"mix + 0.5 detail L1"' || fail "d.safetensors: detail term not recorded"
# --help is an answer, not an error.
"$train" --help > "$tmp/help.txt" 2>&1 || fail "--help exited $?: $(cat "$tmp/help.txt")"
grep -q -- '--data DIR' "$tmp/help.txt" || fail "--help printed no options"
if grep -q 'specden-train: error' "$tmp/help.txt"; then fail "--help printed an error: $(cat "$tmp/help.txt")"; fi
echo "train_cli_test: ok"
