#!/usr/bin/env bash
# Assemble the pbrt-v4 source build_pbrt.sh wants (commit 5f7a606 with its submodules under
# src/ext at the commits pbrt-submodules.txt names as "used") from local git mirrors, for a
# machine that cannot clone from GitHub with --recursive.
#
#   assemble_pbrt_src.sh MIRRORS [SRC]
#
# MIRRORS holds one bare or normal repository per project as MIRRORS/<owner>+<name>/repo
# (mmp+pbrt-v4, wdas+ptex, mmp+double-conversion, ...: the owners and names of pbrt's
# .gitmodules). SRC defaults to $SPECDEN_DATA/pbrt/src (SPECDEN_DATA: ~/.cache/specden).
# Blobs a mirror lacks are left out, not fatal: build_pbrt.sh writes stand-ins for the two of
# pbrt itself that are known to be missing, and pbrt uses none of the submodule files missing so far.
set -euo pipefail
mirrors=${1:?usage: assemble_pbrt_src.sh MIRRORS [SRC]}
src=${2:-${SPECDEN_DATA:-$HOME/.cache/specden}/pbrt/src}
here=$(cd "$(dirname "$0")" && pwd)
commit=5f7a6068

# Check out what a tree has, blob by blob: a mirror may lack some blobs, and `git checkout`
# of the whole tree would stop at the first.
checkout_tree() { # REPO COMMIT DIR
  local repo=$1 rev=$2 dir=$3
  rm -rf "$dir"
  git clone -q --no-checkout "$repo" "$dir"
  git -C "$dir" update-ref --no-deref HEAD "$(git -C "$dir" rev-parse "$rev^{commit}")"
  git -C "$dir" read-tree HEAD
  local missing=0
  while IFS= read -r -d '' path; do
    git -C "$dir" checkout-index -q -- "$path" 2>/dev/null || missing=$((missing + 1))
  done < <(git -C "$dir" ls-files -z)
  [ "$missing" -eq 0 ] || echo "assemble_pbrt_src.sh: $dir: $missing file(s) missing in the mirror" >&2
}

[ -d "$mirrors/mmp+pbrt-v4/repo" ] || { echo "assemble_pbrt_src.sh: no $mirrors/mmp+pbrt-v4/repo" >&2; exit 1; }
checkout_tree "$mirrors/mmp+pbrt-v4/repo" "$commit" "$src"
url_of() { git -C "$src" config -f .gitmodules --get "submodule.$1.url"; }
for name in $(git -C "$src" config -f .gitmodules --name-only --get-regexp 'submodule\..*\.path' | sed 's/^submodule\.//; s/\.path$//'); do
  path=$(git -C "$src" config -f .gitmodules --get "submodule.$name.path")
  repo=$(url_of "$name" | sed -E 's#^https://github.com/##; s#\.git$##; s#/#+#')
  used=$(awk -F'\t' -v p="$path" '$1 == p { print $3 }' "$here/pbrt-submodules.txt")
  [ -n "$used" ] || { echo "assemble_pbrt_src.sh: $path is not in pbrt-submodules.txt" >&2; exit 1; }
  [ -d "$mirrors/$repo/repo" ] || { echo "assemble_pbrt_src.sh: no mirror $mirrors/$repo/repo for $path" >&2; exit 1; }
  checkout_tree "$mirrors/$repo/repo" "$used" "$src/$path"
done
echo "$src"
