#!/usr/bin/env bash
# scripts/render/render_missing.sh on a two-line manifest (a scene of our generator, a
# realisation of a dataset scene) with a stand-in for pbrt (it records its arguments and writes
# a fixture): it renders what is missing into the cache's layout and fills in the checksums, a
# second run renders nothing, a removed file and a killed render are rendered again, a corrupted
# file is reported, moved aside and re-rendered with a non-zero exit, and --verify renders in a
# temporary folder only.
# Usage: render_missing_test.sh SOURCE_DIR [PYTHON]
set -euo pipefail
src=$1
export PYTHON=${2:-python3}
script=$src/scripts/render/render_missing.sh
tmp=$(mktemp -d /tmp/specden_render_missing.XXXXXX)
cleanup() { [ -z "${bgpid:-}" ] || kill -- -"$bgpid" 2> /dev/null || true; rm -rf "$tmp"; }
trap cleanup EXIT
fail() { echo "render_missing_test: $*"; for l in "$tmp"/out*.txt; do echo "== $l"; cat "$l"; done; exit 1; }

cat > "$tmp/pbrt" <<PBRT
#!/usr/bin/env bash
# Stand-in pbrt: --spp N --seed S --outfile F SCENE; sleeps first where $tmp/slow exists.
echo "\$*" >> "$tmp/calls.txt"
[ ! -e "$tmp/slow" ] || sleep 60
while [ \$# -gt 1 ]; do [ "\$1" = --outfile ] && out=\$2; shift; done
cp "$src/tests/data/glass64_spp0016.exr" "\$out"
PBRT
chmod +x "$tmp/pbrt"
touch "$tmp/calls.txt"
mkdir -p "$tmp/dataset/train/scene_7"
echo "WorldBegin" > "$tmp/dataset/train/scene_7/scene.pbrt"
r="pbrt-v4 5f7a606 + stand-in"
{
  echo "# a test manifest"
  printf '%s\t' set scene file source generator gen_seed gen_options spp seed renderer scene_sha256 sha256; echo pixels_sha1
  printf '%s\t' own_val 5000 spp0016.exr render scripts/render/gen_textured_scenes.py 5000 - 16 1 "$r" - -; echo -
  printf '%s\t' real 7 spp0016_seed2.exr render dataset:train - - 16 2 "$r" - -; echo -
} > "$tmp/manifest.tsv"
export SPECDEN_DATA=$tmp/data SPECDEN_DATASET=$tmp/dataset SPECDEN_RENDER_THREADS=1 SPECDEN_PBRT=$tmp/pbrt
run() { bash "$script" --manifest "$tmp/manifest.tsv" "$@"; }
calls() { wc -l < "$tmp/calls.txt"; }
a=$tmp/data/renders/own_val/scene_5000/spp0016.exr
b=$tmp/data/renders/real/scene_7/spp0016_seed2.exr

# First run: the scene generated, both rendered, the checksums written into the manifest.
run > "$tmp/out1.txt" 2>&1 || fail "the first run failed"
[ "$(calls)" -eq 2 ] || fail "expected 2 renders, got $(calls)"
[ -s "$tmp/data/renders/own_val/scene_5000/scene.pbrt" ] || fail "the scene of 5000 was not generated"
ls "$tmp/data/renders/own_val/scene_5000/textures/"*.png > /dev/null || fail "the scene's textures were not written"
[ -s "$a" ] && [ -s "$b" ] || fail "a render is missing: $(find "$tmp/data/renders" -type f)"
grep -q -- "--spp 16 --seed 2 --outfile $b.full.tmp.exr $tmp/dataset/train/scene_7/scene.pbrt" "$tmp/calls.txt" ||
  fail "the realisation was not rendered from the dataset's scene with its spp and seed: $(cat "$tmp/calls.txt")"
awk -F'\t' '!/^#/ && ($11 == "-" || $12 == "-" || $13 == "-")' "$tmp/manifest.tsv" | grep -q . &&
  fail "checksums left as -: $(cat "$tmp/manifest.tsv")"
grep -q "$(sha256sum < "$a" | cut -c1-64)" "$tmp/manifest.tsv" || fail "the manifest lacks the sha256 of $a"
ls "$tmp"/data/logs/render_missing-*.log > /dev/null || fail "no log in $tmp/data/logs"
find "$tmp/data/renders" -name '*tmp*' | grep -q . && fail "temporary files left: $(find "$tmp/data/renders" -name '*tmp*')"

# Second run: nothing to render.
run > "$tmp/out2.txt" 2>&1 || fail "the second run failed"
[ "$(calls)" -eq 2 ] || fail "a second run rendered again"

# A removed file is rendered again, and matches the manifest.
rm "$b"
run > "$tmp/out3.txt" 2>&1 || fail "the run after removing $b failed"
[ "$(calls)" -eq 3 ] && [ -s "$b" ] || fail "$b was not rendered again"

# A killed run leaves no file under the final name; the next one renders it.
rm "$a"
touch "$tmp/slow"
setsid bash "$script" --manifest "$tmp/manifest.tsv" > "$tmp/out4.txt" 2>&1 &
bgpid=$!
for _ in $(seq 100); do [ "$(calls)" -ge 4 ] && break; sleep 0.1; done
[ "$(calls)" -ge 4 ] || fail "the slow render did not start"
kill -- -"$bgpid"; wait "$bgpid" 2> /dev/null || true; bgpid=""
[ ! -e "$a" ] || fail "a killed render left $a"
rm "$tmp/slow"
run > "$tmp/out5.txt" 2>&1 || fail "the run after a kill failed"
[ "$(calls)" -eq 5 ] && [ -s "$a" ] || fail "$a was not rendered after the kill"
find "$tmp/data/renders" -name '*tmp*' | grep -q . && fail "temporary files left after the kill: $(find "$tmp/data/renders" -name '*tmp*')"

# A corrupted file: reported, moved aside, rendered again, and the run fails.
size=$(stat -c %s "$b")
printf '\377\377\377\377\377\377\377\377' | dd of="$b" bs=1 seek=$((size / 2)) conv=notrunc status=none
if run > "$tmp/out6.txt" 2>&1; then fail "a corrupted file passed"; fi
grep -q "real scene_7 spp0016_seed2.exr: found, MISMATCH" "$tmp/out6.txt" || fail "the corrupted file was not reported"
ls "$b".mismatch.* > /dev/null 2>&1 || fail "the corrupted file was not kept aside"
[ "$(calls)" -eq 6 ] && [ -s "$b" ] || fail "the corrupted file was not rendered again"
run > "$tmp/out7.txt" 2>&1 || fail "the run after the re-render failed"
[ "$(calls)" -eq 6 ] || fail "rendered again after the re-render"

# --verify: renders the cheapest file of each set again in a temporary folder, compares pixels.
before=$(find "$tmp/data/renders" -type f | sort)
run --verify --only real > "$tmp/out8.txt" 2>&1 || fail "--verify failed"
grep -q "verify real scene_7 spp0016_seed2.exr: rendered again .* the same pixels" "$tmp/out8.txt" || fail "--verify did not compare"
[ "$(calls)" -eq 7 ] || fail "--verify rendered $(($(calls) - 6)) files, not 1"
[ "$(find "$tmp/data/renders" -type f | sort)" = "$before" ] || fail "--verify wrote into the cache"

# Reserved seeds are refused before anything is rendered.
sed 's/\t5000\t/\t9000\t/' "$tmp/manifest.tsv" > "$tmp/reserved.tsv"
if bash "$script" --manifest "$tmp/reserved.tsv" > "$tmp/out9.txt" 2>&1; then fail "a reserved id was accepted"; fi
grep -q "reserved" "$tmp/out9.txt" || fail "unclear refusal of a reserved id"
[ "$(calls)" -eq 7 ] || fail "a refused manifest rendered"
echo "render_missing_test: ok"
