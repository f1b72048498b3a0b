#!/usr/bin/env bash
# The textured scene generator (scripts/render/gen_textured_scenes.py), without pbrt: a seed
# always gives the same scene and texture bytes, different seeds differ, every texture the
# scene names exists and is a PNG that OIIO reads, and the dataset's reserved seeds are refused.
# Usage: scene_generator_test.sh SOURCE_DIR [PYTHON]
set -euo pipefail
src=$1
gen="${2:-python3} $src/scripts/render/gen_textured_scenes.py"
tmp=$(mktemp -d /tmp/specden_scenes.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "scene_generator_test: $*"; exit 1; }

$gen "$tmp/a" 5000 2 > /dev/null
$gen "$tmp/b" 5000 1 > /dev/null
diff -r "$tmp/a/scene_5000" "$tmp/b/scene_5000" > /dev/null || fail "seed 5000 gave two different scenes"
cmp -s "$tmp/a/scene_5000/scene.pbrt" "$tmp/a/scene_5001/scene.pbrt" && fail "seeds 5000 and 5001 gave the same scene"

for scene in "$tmp"/a/scene_*; do
  f=$scene/scene.pbrt
  grep -q '^WorldBegin$' "$f" || fail "$f: no WorldBegin"
  grep -q '"dielectric" "spectrum eta" "glass-' "$f" || fail "$f: no dispersive glass"
  grep -q 'AreaLightSource' "$f" || fail "$f: no emitter"
  grep -q '"string coordinatesystem" \[ "camera" \]' "$f" || fail "$f: normals not in camera space"
  textures=$(grep -o '"textures/[^"]*\.png"' "$f" | tr -d '"' || true)
  [ -n "$textures" ] || fail "$f: no image texture"
  for t in $textures; do
    [ -s "$scene/$t" ] || fail "$f names $t, which was not written"
    iinfo "$scene/$t" | grep -q ', 3 channel, uint8 png' || fail "$scene/$t is not an 8-bit RGB PNG: $(iinfo "$scene/$t")"
  done
  # Every texture is used by a material.
  for name in $(grep -o '^Texture "[^"]*"' "$f" | cut -d'"' -f2); do
    grep -q "\"texture reflectance\" \"$name\"" "$f" || fail "$f: texture $name is declared but not used"
  done
done

# A fine texture: some texel-to-texel change in every tile (no flat tile).
for t in "$tmp"/a/scene_*/textures/*.png; do
  oiiotool "$t" --stats | grep -q 'Constant: Yes' && fail "$t is flat"
done

# --caustics: narrow-band emission lines in pbrt-v4's inline form, inside the visible range
# (a line outside it would be scaled without bound by pbrt's photometric normalisation), two
# or more glass objects, the same scene for the same seed, and a different one from the
# plain generator's.
$gen "$tmp/c" 7000 2 --caustics > /dev/null
$gen "$tmp/c2" 7000 1 --caustics > /dev/null
diff -r "$tmp/c/scene_7000" "$tmp/c2/scene_7000" > /dev/null || fail "--caustics seed 7000 gave two different scenes"
$gen "$tmp/p" 7000 1 > /dev/null
cmp -s "$tmp/c/scene_7000/scene.pbrt" "$tmp/p/scene_7000/scene.pbrt" && fail "--caustics changed nothing"
for f in "$tmp"/c/scene_*/scene.pbrt; do
  line=$(grep -o '"spectrum L" \[ [0-9. ]* \]' "$f" | head -1)
  [ -n "$line" ] || fail "$f: no narrow-band emitter"
  python3 - "$line" <<'PY' || fail "$f: a bad emission spectrum: $line"
import sys
v = [float(x) for x in sys.argv[1].split("[")[1].split("]")[0].split()]
lam, val = v[0::2], v[1::2]
assert all(a < b for a, b in zip(lam, lam[1:])), "wavelengths not increasing"
peaks = [l for l, x in zip(lam, val) if x > 0]
assert 1 <= len(peaks) <= 3 and all(430 <= p <= 640 for p in peaks), peaks
# Narrow: every line is under 21 nm wide at its base.
for i, x in enumerate(val):
    if x > 0: assert lam[i + 1] - lam[i - 1] < 21, (lam[i - 1], lam[i + 1])
PY
  [ "$(grep -c '"dielectric" "spectrum eta" "glass-' "$f")" -ge 2 ] || fail "$f: fewer than two glass objects"
done

# Reserved seeds: refused with a message naming the range, and nothing written.
if $gen "$tmp/r" 8999 3 > "$tmp/out.txt" 2>&1; then fail "seeds 8999-9001 were accepted"; fi
grep -q "9000-9999 are reserved" "$tmp/out.txt" || fail "unclear refusal: $(cat "$tmp/out.txt")"
[ ! -e "$tmp/r" ] || fail "a refused run wrote $tmp/r"
echo "scene_generator_test: ok"
