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

# Reserved seeds: refused with a message naming the range, and nothing written.
if $gen "$tmp/r" 8999 3 > "$tmp/out.txt" 2>&1; then fail "seeds 8999-9001 were accepted"; fi
grep -q "9000-9999 are reserved" "$tmp/out.txt" || fail "unclear refusal: $(cat "$tmp/out.txt")"
[ ! -e "$tmp/r" ] || fail "a refused run wrote $tmp/r"
echo "scene_generator_test: ok"
