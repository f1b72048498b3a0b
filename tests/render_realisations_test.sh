#!/usr/bin/env bash
# scripts/render/render_realisations.sh with a stand-in for pbrt (it records its arguments and
# writes a fixture): the names sppNNNN_seedK.exr, the spp and seed handed to the renderer, the
# kept channels, the resume, and the refused seeds (the inputs', the references', reserved).
# Usage: render_realisations_test.sh SOURCE_DIR
set -euo pipefail
src=$1
script=$src/scripts/render/render_realisations.sh
tmp=$(mktemp -d /tmp/specden_realisations.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "render_realisations_test: $*"; exit 1; }

cat > "$tmp/pbrt" <<PBRT
#!/usr/bin/env bash
# Stand-in pbrt: --spp N --seed S --outfile F SCENE
echo "\$*" >> "$tmp/calls.txt"
while [ \$# -gt 1 ]; do [ "\$1" = --outfile ] && out=\$2; shift; done
cp "$src/tests/data/glass64_spp0016.exr" "\$out"
PBRT
chmod +x "$tmp/pbrt"
for id in 7 8; do mkdir -p "$tmp/scenes/scene_$id" && echo "WorldBegin" > "$tmp/scenes/scene_$id/scene.pbrt"; done

bash "$script" "$tmp/pbrt" "$tmp/scenes" "$tmp/out" "16 64" "2 3" > /dev/null
for id in 7 8; do
  for name in spp0016_seed2 spp0016_seed3 spp0064_seed2 spp0064_seed3; do
    f=$tmp/out/scene_$id/$name.exr
    [ -s "$f" ] || fail "$f was not written"
    iinfo -v "$f" | grep -q 'channel list: R, G, B, Albedo.R, Albedo.G, Albedo.B, Ns.X, Ns.Y, Ns.Z, P.Z, Variance.R, Variance.G, Variance.B' ||
      fail "$f lacks the kept channels"
  done
done
[ "$(wc -l < "$tmp/calls.txt")" -eq 8 ] || fail "expected 8 renders, got $(wc -l < "$tmp/calls.txt")"
grep -q -- "--spp 64 --seed 3 --outfile $tmp/out/scene_8/spp0064_seed3.exr.full.tmp.exr $tmp/scenes/scene_8/scene.pbrt" "$tmp/calls.txt" ||
  fail "the renderer was not given spp, seed and scene: $(cat "$tmp/calls.txt")"
ls "$tmp"/out/scene_7 | grep -q tmp && fail "temporary files left: $(ls "$tmp/out/scene_7")"

# Resume: existing renders are skipped.
bash "$script" "$tmp/pbrt" "$tmp/scenes" "$tmp/out" "16 64" "2 3" > /dev/null
[ "$(wc -l < "$tmp/calls.txt")" -eq 8 ] || fail "a second run rendered again"

# Refused seeds: a clear message, no render, nothing written.
for seed in 1 7777 8801 9000 9999 x; do
  if bash "$script" "$tmp/pbrt" "$tmp/scenes" "$tmp/refused" 16 "2 $seed" > "$tmp/msg.txt" 2>&1; then
    fail "seed $seed was accepted"
  fi
  grep -q "seed \"*$seed\"* \(is refused\|is not a number\)" "$tmp/msg.txt" || fail "unclear refusal of $seed: $(cat "$tmp/msg.txt")"
  [ ! -e "$tmp/refused" ] || fail "a refused run (seed $seed) wrote $tmp/refused"
done
[ "$(wc -l < "$tmp/calls.txt")" -eq 8 ] || fail "a refused run rendered"
echo "render_realisations_test: ok"
