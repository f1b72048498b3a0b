#!/usr/bin/env bash
# `specden eval --report DIR` in a real browser: Debian's Chromium, headless, loads
# the page from disk with the network off, and the test checks that every picture
# loaded, that the table is there, and that the screenshot shows pictures (not a
# blank page). Usage: report_test.sh SPECDEN CHROMIUM SOURCE_DIR [PYTHON]
set -euo pipefail
specden=$1; chromium=$2; src=$3; python=${4:-python3}
tmp=$(mktemp -d /tmp/specden_report.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "report_test: $*"; exit 1; }
browse() {  # URL, then chromium's own arguments
  local url=$1; shift
  # No sandbox: CI runs as root, where Chromium's sandbox refuses to start.
  timeout 120 "$chromium" --headless --no-sandbox --disable-gpu --disable-extensions --no-first-run \
    --disable-background-networking --disable-component-update --disable-sync --no-default-browser-check \
    --user-data-dir="$tmp/profile" --window-size=1000,1000 --virtual-time-budget=10000 "$@" "$url" 2>>"$tmp/chromium.log"
}

"$specden" eval "$src/tests/data/glass64_spp0016.exr" "$src/tests/data/texture64_spp0016.exr" \
  --ref "$src/tests/data/glass64_ref.exr" --precision fp32 --report "$tmp/report" > "$tmp/table.md" 2>/dev/null ||
  fail "eval --report failed"
[ -f "$tmp/report/index.html" ] || fail "no index.html"
# Self-contained: nothing is fetched from elsewhere.
if grep -Eq '(src|href)="(https?:)?//' "$tmp/report/index.html"; then fail "the page refers to the network"; fi
pngs=$(find "$tmp/report" -name '*.png' | wc -l)
[ "$pngs" -ge 20 ] || fail "only $pngs pictures written"

url="file://$tmp/report/index.html"
browse "$url" --dump-dom > "$tmp/dom.html" || fail "chromium could not load the page (see its log: $(tail -3 "$tmp/chromium.log"))"
images=$(grep -c '<img' "$tmp/dom.html" || true)
status=$(grep -o 'images loaded: [0-9]* of [0-9]*' "$tmp/dom.html" || true)
echo "report_test: $status ($pngs PNG files)"
loaded=$(echo "$status" | awk '{print $3}'); total=$(echo "$status" | awk '{print $5}')
[ -n "$total" ] && [ "$total" -gt 0 ] || fail "the page's load check did not run: \"$status\""
[ "$loaded" = "$total" ] || fail "only $loaded of $total pictures loaded"
grep -q '<table>' "$tmp/dom.html" || fail "no table in the page"
grep -q '<td>all-in-one</td>' "$tmp/dom.html" || fail "the table has no all-in-one row"
grep -q 'glass64_spp0016.exr' "$tmp/dom.html" || fail "no section for the glass render"

# The screenshot shows pictures: many distinct colours, and the pictures' area is not white.
browse "$url" --screenshot="$tmp/shot.png" > /dev/null || fail "no screenshot"
"$python" - "$tmp/shot.png" <<'PY' || fail "the screenshot is blank"
import sys
import numpy as np
import OpenImageIO as oiio
shot = oiio.ImageBuf(sys.argv[1]).get_pixels(oiio.UINT8)[..., :3]
distinct = len(np.unique(shot.reshape(-1, 3), axis=0))
coloured = float(np.mean(np.any(np.abs(shot.astype(int) - 255) > 24, axis=2)))
print(f"report_test: screenshot {shot.shape[1]}x{shot.shape[0]}, {distinct} distinct colours, {coloured:.1%} not white")
sys.exit(0 if distinct > 500 and coloured > 0.08 else 1)
PY

# The check can fail: with one picture gone, the page says so.
rm "$(find "$tmp/report" -name 'reference.png' | head -1)"
browse "$url" --dump-dom > "$tmp/dom2.html" || fail "chromium could not load the page again"
# (It shows in the row and in both zoom views: three fewer.)
grep -q "images loaded: $((total - 3)) of $total" "$tmp/dom2.html" || fail "a missing picture went unnoticed"
echo "report_test: all checks passed"
