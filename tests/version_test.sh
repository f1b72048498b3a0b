#!/usr/bin/env bash
# specden --version and specden-train --version: exit 0 and print the project's version, the
# build and each shipped model with the checksum sha256sum gives and the recipe stage that
# ships it; the commit the build records is git's, or "unknown" outside a git checkout.
# Usage: version_test.sh SPECDEN SPECDEN_TRAIN VERSION SOURCE_DIR PYTHON
set -euo pipefail
specden=$1; train=$2; version=$3; src=$4; python=$5
fail() { echo "version_test: $*"; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
export SPECDEN_MODELS="$src/models"

for program in "$specden" "$train"; do
  name=$(basename "$program")
  "$program" --version > "$tmp/$name.txt" || fail "$name --version exited $?"
  [ "$(head -n 1 "$tmp/$name.txt")" = "$name $version" ] || fail "$name: first line \"$(head -n 1 "$tmp/$name.txt")\", expected \"$name $version\""
  grep -Eq '^build: commit ([0-9a-f]{12}(-dirty)?|unknown), ' "$tmp/$name.txt" || fail "$name: no commit line: $(cat "$tmp/$name.txt")"
  grep -Eq '^oneDNN [0-9]+\.[0-9]+\.[0-9]+ \(ISA [a-z0-9_]+\)' "$tmp/$name.txt" || fail "$name: no oneDNN version and ISA"
  grep -qx "models in $src/models:" "$tmp/$name.txt" || fail "$name: no models folder line"
done
cmp -s <(tail -n +2 "$tmp/specden.txt") <(tail -n +2 "$tmp/specden-train.txt") || fail "the two commands print different builds"

# Each shipped model: its short checksum, and the recipe stage whose "ships" names it.
n=0
for model in "$src"/models/*.safetensors; do
  file=$(basename "$model")
  sum=$(sha256sum "$model" | cut -c 1-12)
  stage=$("$python" - "$src/models/recipes" "$file" <<'PY'
import json, os, sys
folder, file = sys.argv[1], sys.argv[2]
for f in sorted(os.listdir(folder)):
    r = json.load(open(os.path.join(folder, f)))
    for s in r['stages']:
        if os.path.basename(s.get('ships', '')) == file:
            print(f"{r['name']}/{s['name']}")
PY
)
  [ -n "$stage" ] || fail "$file: no recipe ships it"
  grep -Eq "^  $file +sha256 $sum  recipe $stage(, [0-9]+ steps)?$" "$tmp/specden.txt" ||
    fail "$file: expected sha256 $sum and recipe $stage in: $(cat "$tmp/specden.txt")"
  n=$((n + 1))
done
[ "$n" -gt 0 ] || fail "no shipped models in $src/models"
listed=$(awk -v head="models in $src/models:" '/^models in /{on = $0 == head; next} on && /^  /' "$tmp/specden.txt" | wc -l)
[ "$listed" = "$n" ] || fail "$listed models listed in $src/models, $n shipped"

# The commit: git's in a checkout, "unknown" in a tarball (no .git).
mkdir "$tmp/tarball"
cmake -DSOURCE_DIR="$tmp/tarball" -DOUTPUT="$tmp/tarball.h" -P "$src/cmake/specdenCommit.cmake"
grep -q '#define SPECDEN_GIT_COMMIT "unknown"' "$tmp/tarball.h" || fail "outside git: $(cat "$tmp/tarball.h")"
if [ -e "$src/.git" ] && head=$(git -C "$src" rev-parse --short=12 HEAD 2> /dev/null); then
  cmake -DSOURCE_DIR="$src" -DOUTPUT="$tmp/git.h" -P "$src/cmake/specdenCommit.cmake"
  grep -Eq "#define SPECDEN_GIT_COMMIT \"$head(-dirty)?\"" "$tmp/git.h" || fail "in git at $head: $(cat "$tmp/git.h")"
fi
echo "version_test: ok ($n models)"
