#!/usr/bin/env bash
# Runs one libFuzzer target over its seed corpus for a bounded number of inputs or
# seconds. The seeds are read, never written: new inputs go to a scratch folder.
# A crash, a sanitizer report, a leak or a hang (10 s per input) fails the test,
# and the input that caused it is kept in the build folder to be added to the seeds.
# Usage: run_fuzzer.sh FUZZER SEED_DIR RUNS SECONDS
set -euo pipefail
fuzzer=$1; seeds=$2; runs=$3; seconds=$4
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
artifacts="$(dirname "$fuzzer")/fuzz-artifacts/$(basename "$fuzzer")/"
mkdir -p "$artifacts"
"$fuzzer" -runs="$runs" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=16384 \
          -print_final_stats=1 -artifact_prefix="$artifacts" "$scratch" "$seeds"
