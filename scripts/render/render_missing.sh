#!/usr/bin/env bash
# Renders what the render manifest (scripts/render/manifest.tsv) lists and the cache lacks, and
# checks every file it finds or makes against the manifest's checksums.
#
#   render_missing.sh [--verify] [--only SET[,SET...]] [--jobs N] [--manifest FILE] [--pbrt PBRT]
#
# Rows of source `render` go to $SPECDEN_DATA/renders/<set>/scene_<id>/<file> (SPECDEN_DATA
# defaults to ~/.cache/specden, a cache that outlives a checkout): the scene is generated from
# the row's generator and seed where it is missing (or taken from the dataset or another set,
# see the manifest's header), then rendered with render_lib.sh's `render` (a temporary name,
# renamed when complete: a killed run resumes where it stopped). Set `real` is the layout of
# specden-train --realisations $SPECDEN_DATA/renders/real. Rows of source `dataset` are in
# $SPECDEN_DATASET/<set>/ (default ../shared/dataset beside the repository) and only checked.
# In manifest order: validation and training scenes first, then realisations, then the rest.
#
# Checks: a file whose sha256 is the manifest's, or whose pixels are (`iinfo --hash`: the same
# render made again has another date in its header), is good. Any other is reported, moved
# aside to FILE.mismatch.<time> (files of the dataset are left where they are) and rendered
# again; the run then ends with status 1. A checksum that is `-` in the manifest is filled in
# there from the file (commit the manifest then). The scene files' checksums likewise.
#
# --verify: render nothing that is missing; check what is there, and render the cheapest file
#   of each selected set that has a checksum (a dataset's file, or one rendered before) again in
#   a temporary folder and compare its pixels: does this pbrt build still give the same bits?
# --only SET,...: only those sets (own_val own_train seq_val spectral_val real coloured textured caustics seq_train).
# --jobs N: N renders at a time, each with SPECDEN_RENDER_THREADS threads (default nproc).
# --pbrt PBRT (or $SPECDEN_PBRT): the renderer; default build_pbrt.sh's binary in the cache
#   (built on first use, about 12 minutes on 2 cores).
# Logs to $SPECDEN_DATA/logs/render_missing-<date>.log. One run at a time (a lock in the cache).
# In the background: nohup nice -n 19 scripts/render/render_missing.sh > LOG 2>&1 &
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
manifest=$here/manifest.tsv verify=0 only="" jobs=1 pbrt=${SPECDEN_PBRT:-}
while [ $# -gt 0 ]; do
  case $1 in
    --verify) verify=1 ;;
    --only) only=${2:?--only needs a set}; shift ;;
    --jobs) jobs=${2:?--jobs needs a number}; shift ;;
    --manifest) manifest=${2:?--manifest needs a file}; shift ;;
    --pbrt) pbrt=${2:?--pbrt needs a binary}; shift ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    *) echo "render_missing.sh: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
  shift
done
case $jobs in ''|*[!0-9]*|0) echo "render_missing.sh: --jobs $jobs is not a positive number" >&2; exit 2 ;; esac
[ -f "$manifest" ] || { echo "render_missing.sh: no manifest $manifest" >&2; exit 2; }
manifest=$(cd "$(dirname "$manifest")" && pwd)/$(basename "$manifest")
data=${SPECDEN_DATA:-$HOME/.cache/specden}
dataset=${SPECDEN_DATASET:-$repo/../shared/dataset}
[ ! -d "$dataset" ] || dataset=$(cd "$dataset" && pwd)
threads=${SPECDEN_RENDER_THREADS:-$(nproc)}
python=${PYTHON:-python3}
renders=$data/renders
mkdir -p "$renders/.locks" "$data/logs"
log=$data/logs/render_missing-$(date +%Y%m%d-%H%M%S)-$$.log
exec > >(tee -a "$log") 2>&1
teepid=$!
exec 9> "$renders/.locks/render_missing"
flock -n 9 || { echo "render_missing.sh: another run holds $renders/.locks/render_missing"; exit 2; }
state=$(mktemp -d "${TMPDIR:-/tmp}/render_missing.XXXXXX")
trap 'rm -rf "$state"; exec >&- 2>&-; wait $teepid' EXIT

say() { echo "$(date +%T) $*"; }

# The manifest, in its column order (checked against the header).
columns="set scene file source generator gen_seed gen_options spp seed renderer scene_sha256 sha256 pixels_sha1"
declare -a S_SET S_ID S_FILE S_SRC S_SPP S_SEED S_SSHA S_SHA S_PIX
declare -A GEN_OF SRC_OF GSEED_OF GOPT_OF
n=0 header=0
while IFS=$'\t' read -r -a f || [ ${#f[@]} -gt 0 ]; do
  [ ${#f[@]} -eq 0 ] && continue
  case ${f[0]} in '#'*) continue ;; esac
  if [ $header -eq 0 ]; then
    [ "${f[*]}" = "$columns" ] || { echo "render_missing.sh: $manifest: the header is not: $columns"; exit 2; }
    header=1; continue
  fi
  [ ${#f[@]} -eq 13 ] || { echo "render_missing.sh: $manifest: a line with ${#f[@]} columns, not 13: ${f[*]}"; exit 2; }
  for v in "${f[1]}" "${f[5]}" "${f[8]}"; do
    case $v in *[!0-9]*|'') continue ;; esac
    if [ "$v" -ge 9000 ] && [ "$v" -le 9999 ]; then
      echo "render_missing.sh: $manifest: ${f[0]} scene ${f[1]} ${f[2]} uses the reserved $v (9000-9999)"; exit 2
    fi
  done
  S_SET[n]=${f[0]} S_ID[n]=${f[1]} S_FILE[n]=${f[2]} S_SRC[n]=${f[3]} S_SPP[n]=${f[7]} S_SEED[n]=${f[8]} S_SSHA[n]=${f[10]} S_SHA[n]=${f[11]} S_PIX[n]=${f[12]}
  k=${f[0]}/${f[1]}
  GEN_OF[$k]=${f[4]} SRC_OF[$k]=${f[3]} GSEED_OF[$k]=${f[5]} GOPT_OF[$k]=${f[6]}
  n=$((n + 1))
done < "$manifest"
[ $n -gt 0 ] || { echo "render_missing.sh: $manifest lists no renders"; exit 2; }

selected() { [ -z "$only" ] || [[ ",$only," == *",$1,"* ]]; }

if [ -z "$pbrt" ] && { [ $verify -eq 1 ] || [ "$(printf '%s\n' "${S_SRC[@]}" | grep -c '^render$')" -gt 0 ]; }; then
  say "pbrt: build_pbrt.sh (skipped where the cache's build matches its stamp)"
  pbrt=$("$here/build_pbrt.sh")
fi
# shellcheck source-path=SCRIPTDIR source=render_lib.sh
. "$here/render_lib.sh"
say "render_missing.sh: manifest $manifest ($n renders), cache $renders, dataset $dataset, pbrt $pbrt," \
    "$threads threads x $jobs jobs${only:+, only $only}$([ $verify -eq 1 ] && echo ', verify')"

# Fills a checksum that is `-` in the manifest: record SET SCENE FILE COLUMN VALUE.
record() {
  local col
  case $4 in scene_sha256) col=11 ;; sha256) col=12 ;; pixels_sha1) col=13 ;; esac
  (
    flock 7
    awk -F'\t' -v OFS='\t' -v s="$1" -v i="$2" -v f="$3" -v c="$col" -v v="$5" \
      '!/^#/ && $1 == s && $2 == i && $3 == f && $c == "-" { $c = v } { print }' "$manifest" > "$manifest.tmp.$$"
    mv "$manifest.tmp.$$" "$manifest"
  ) 7> "$renders/.locks/manifest"
}
sha() { sha256sum < "$1" | cut -c1-64; }
pixels() { iinfo --hash "$1" | sed -n 's/^ *SHA-1: *//p'; }

# The scene of SET SCENE (prints its scene.pbrt), generated where it is missing.
scene_of() {
  local set=$1 id=$2 k=$1/$2
  local gen=${GEN_OF[$k]:-} src=${SRC_OF[$k]:-} gseed=${GSEED_OF[$k]:-} opts=${GOPT_OF[$k]:-}
  [ -n "$gen" ] || { echo "render_missing.sh: no set $set scene $id in the manifest" >&2; return 1; }
  case $gen in
    scene:*) scene_of "${gen#scene:}" "$id"; return ;;
    dataset:*.py) ;;
    dataset:*) echo "$dataset/${gen#dataset:}/scene_$id/scene.pbrt"; return ;;
  esac
  if [ "$src" = dataset ]; then echo "$dataset/$set/scene_$id/scene.pbrt"; return; fi
  local dir=$renders/$set/scene_$id
  [ "$opts" = - ] && opts=""
  (
    flock 8
    [ -s "$dir/scene.pbrt" ] && exit 0
    tmp=$(mktemp -d "$renders/.locks/gen.XXXXXX")
    # shellcheck disable=SC2086  # the options are words
    case $gen in
      dataset:*.py)
        "$python" "$dataset/${gen#dataset:}" "$tmp" "$gseed" 1 $opts > /dev/null || exit 1
        mkdir -p "$tmp/scene_$gseed" && mv "$tmp/scene_$gseed.pbrt" "$tmp/scene_$gseed/scene.pbrt" || exit 1 ;;
      *) "$python" "$repo/$gen" "$tmp" "$gseed" 1 $opts > /dev/null || exit 1 ;;
    esac
    [ -s "$tmp/scene_$gseed/scene.pbrt" ] || exit 1
    mkdir -p "$dir" || exit 1
    # Textures first, the scene file last: a scene.pbrt means a complete scene.
    for x in "$tmp/scene_$gseed"/*; do
      [ "${x##*/}" = scene.pbrt ] || { rm -rf "${dir:?}/${x##*/}" && mv "$x" "$dir/"; } || exit 1
    done
    mv "$tmp/scene_$gseed/scene.pbrt" "$dir/scene.pbrt" || exit 1
    rm -rf "$tmp"
    echo "$(date +%T) generated $set scene_$id ($gen $gseed${opts:+ $opts})" >&2
  ) 8> "$renders/.locks/gen_${set}_$id" || { echo "render_missing.sh: generating $set scene_$id failed" >&2; return 1; }
  echo "$dir/scene.pbrt"
}

# check I FILE: 0 when FILE is the manifest's (filling in checksums that are `-`), 1 when not.
check() {
  local i=$1 file=$2 s p
  s=$(sha "$file")
  if [ "${S_SHA[i]}" = - ]; then
    p=$(pixels "$file")
    record "${S_SET[i]}" "${S_ID[i]}" "${S_FILE[i]}" sha256 "$s"
    record "${S_SET[i]}" "${S_ID[i]}" "${S_FILE[i]}" pixels_sha1 "$p"
    echo "$i" >> "$state/recorded"
    echo "recorded"
    return 0
  fi
  if [ "$s" = "${S_SHA[i]}" ]; then
    [ "${S_PIX[i]}" != - ] || record "${S_SET[i]}" "${S_ID[i]}" "${S_FILE[i]}" pixels_sha1 "$(pixels "$file")"
    echo "matches"
    return 0
  fi
  p=$(pixels "$file")
  if [ "${S_PIX[i]}" != - ] && [ "$p" = "${S_PIX[i]}" ]; then echo "matches (the pixels; another render's header)"; return 0; fi
  echo "MISMATCH: sha256 $s, pixels $p; the manifest says sha256 ${S_SHA[i]}, pixels ${S_PIX[i]}"
  return 1
}

# process I: finds, makes and checks row I; writes its outcome to $state/I (ok, bad, error).
process() {
  local i=$1 set=${S_SET[$1]} id=${S_ID[$1]} file=${S_FILE[$1]} name out scene msg start
  name="$set scene_$id $file"
  if [ "$set" = real ] || [[ $file == *_seed* ]]; then
    case ${S_SEED[i]} in 1|7777|8801)
      say "ERROR $name: seed ${S_SEED[i]} is the inputs' or a reference's, not a realisation's"; echo error > "$state/$i"; return ;;
    esac
  fi
  if [ "${S_SRC[i]}" = dataset ]; then out=$dataset/$set/scene_$id/$file; else out=$renders/$set/scene_$id/$file; fi
  if ! scene=$(scene_of "$set" "$id"); then say "ERROR $name: no scene"; echo error > "$state/$i"; return; fi
  if [ ! -s "$scene" ]; then say "ERROR $name: no scene file $scene"; echo error > "$state/$i"; return; fi
  local ssha
  ssha=$(sha "$scene")
  if [ "${S_SSHA[i]}" = - ]; then
    record "$set" "$id" "$file" scene_sha256 "$ssha"
  elif [ "$ssha" != "${S_SSHA[i]}" ]; then
    say "MISMATCH $name: its scene $scene has sha256 $ssha, the manifest says ${S_SSHA[i]}; not rendered"
    echo bad > "$state/$i"; return
  fi
  if [ -s "$out" ]; then
    if msg=$(check "$i" "$out"); then
      [ "$msg" = matches ] || say "$name: found, $msg"
      echo ok > "$state/$i"; return
    fi
    say "$name: found, $msg"
    if [ "${S_SRC[i]}" = dataset ]; then echo bad > "$state/$i"; return; fi
    local aside
    aside=$out.mismatch.$(date +%Y%m%d-%H%M%S)
    mv "$out" "$aside"
    say "$name: moved aside to $aside"
    echo bad > "$state/$i"
  fi
  if [ "${S_SRC[i]}" = dataset ]; then say "ERROR $name: $out is missing (source dataset: nothing is rendered)"; echo error > "$state/$i"; return; fi
  if [ $verify -eq 1 ]; then [ -e "$state/$i" ] || echo missing > "$state/$i"; return; fi
  mkdir -p "$(dirname "$out")"
  start=$SECONDS
  render "$scene" "$out" "${S_SPP[i]}" "${S_SEED[i]}" || true
  if [ ! -s "$out" ]; then say "ERROR $name: the render failed"; echo error > "$state/$i"; return; fi
  if msg=$(check "$i" "$out"); then
    say "$name: rendered in $((SECONDS - start)) s (spp ${S_SPP[i]}, seed ${S_SEED[i]}, $threads threads), $msg"
    [ -e "$state/$i" ] || echo rendered > "$state/$i"
  else
    local aside
    aside=$out.mismatch.$(date +%Y%m%d-%H%M%S)
    mv "$out" "$aside"
    say "$name: rendered in $((SECONDS - start)) s, $msg; moved aside to $aside"
    echo bad > "$state/$i"
  fi
}

# (A plain `wait` would wait for the log's tee as well: the pids of the jobs only.)
pids=()
for ((i = 0; i < n; i++)); do
  selected "${S_SET[i]}" || continue
  if [ "$jobs" -gt 1 ]; then
    while [ "$(jobs -rp | grep -cvx "$teepid")" -ge "$jobs" ]; do wait -n "${pids[@]}" || true; done
    process "$i" &
    pids+=($!)
  else
    process "$i"
  fi
done
[ ${#pids[@]} -eq 0 ] || wait "${pids[@]}" || true

# --verify: the cheapest file of each selected set that has a checksum, rendered again.
verify_bad=0
if [ $verify -eq 1 ]; then
  for set in $(printf '%s\n' "${S_SET[@]}" | awk '!seen[$0]++'); do
    selected "$set" || continue
    best=""
    for ((i = 0; i < n; i++)); do
      [ "${S_SET[i]}" = "$set" ] || continue
      [ "$(cat "$state/$i" 2> /dev/null)" = ok ] || continue
      if [ -z "$best" ] || [ "${S_SPP[i]}" -lt "${S_SPP[best]}" ]; then best=$i; fi
    done
    [ -n "$best" ] || { say "verify $set: no file with a checksum yet"; continue; }
    i=$best
    if [ "${S_SRC[i]}" = dataset ]; then ref=$dataset/$set/scene_${S_ID[i]}/${S_FILE[i]}; else ref=$renders/$set/scene_${S_ID[i]}/${S_FILE[i]}; fi
    scene=$(scene_of "$set" "${S_ID[i]}")
    mkdir -p "$state/verify"
    start=$SECONDS
    render "$scene" "$state/verify/$set.exr" "${S_SPP[i]}" "${S_SEED[i]}" || true
    if [ -s "$state/verify/$set.exr" ] && [ "$(pixels "$state/verify/$set.exr")" = "$(pixels "$ref")" ]; then
      say "verify $set scene_${S_ID[i]} ${S_FILE[i]}: rendered again in $((SECONDS - start)) s, the same pixels as $ref"
    else
      say "verify MISMATCH $set scene_${S_ID[i]} ${S_FILE[i]}: rendered again, the pixels differ from $ref"
      oiiotool "$state/verify/$set.exr" "$ref" --diff 2>&1 | tail -n 4 || true
      verify_bad=1
    fi
  done
fi

count() { cat "$state"/[0-9]* 2> /dev/null | grep -cx "$1" || true; }
ok=$(count ok) made=$(count rendered) bad=$(count bad) err=$(count error) missing=$(count missing)
recorded=0
[ ! -f "$state/recorded" ] || recorded=$(wc -l < "$state/recorded")
say "render_missing.sh: $ok found and matching, $made rendered, $bad mismatches, $err errors" \
    "$([ $verify -eq 1 ] && echo "(verify: $missing missing, nothing rendered) ")- log $log"
[ "$recorded" -eq 0 ] || say "render_missing.sh: the checksums of $recorded renders written into $manifest: commit it"
[ "$bad" -eq 0 ] && [ "$err" -eq 0 ] && [ $verify_bad -eq 0 ]
