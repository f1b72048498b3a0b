#!/usr/bin/env bash
# Unreadable inputs and unwritable output folders, as an unprivileged user: root
# reads and writes through any permission, so under root (CI) the command runs as
# nobody through setpriv. Usage: permissions_test.sh SPECDEN SOURCE_DIR
set -euo pipefail
specden=$1; src=$2
tmp=$(mktemp -d /tmp/specden_perm.XXXXXX)
trap 'chmod -R u+rwX "$tmp"; rm -rf "$tmp"' EXIT
# Everything the run needs, where nobody can reach it (the clone may sit under /root).
mkdir -p "$tmp/bin" "$tmp/models" "$tmp/ocio" "$tmp/in" "$tmp/out"
cp "$specden" "$tmp/bin/specden"
cp "$src"/models/*.safetensors "$tmp/models/"
cp "$src"/ocio/config/* "$tmp/ocio/"
cp "$src/tests/data/glass64_spp0016.exr" "$tmp/in/ok.exr"
cp "$src/tests/data/glass64_spp0016.exr" "$tmp/in/secret.exr"
chmod 755 "$tmp" "$tmp/bin" "$tmp/models" "$tmp/ocio" "$tmp/in" "$tmp/out"
chmod 644 "$tmp"/models/* "$tmp"/ocio/* "$tmp/in/ok.exr"
chmod 000 "$tmp/in/secret.exr"
echo "keep me" > "$tmp/out/existing.exr"
chmod 555 "$tmp/out"  # nobody may not write here
if [ "$(id -u)" -eq 0 ]; then
  chown -R root:root "$tmp"
  as_user=(setpriv --reuid=65534 --regid=65534 --clear-groups --)
else
  as_user=()
fi
run() { env SPECDEN_MODELS="$tmp/models" OCIO="$tmp/ocio/specden.ocio" "${as_user[@]}" "$tmp/bin/specden" "$@"; }
fail() { echo "permissions_test: $*"; exit 1; }

# 1. An unreadable input: a clear error naming it, a non-zero status.
if run "$tmp/in/secret.exr" --denoise -o "$tmp/secret_out.exr" > "$tmp/1.out" 2> "$tmp/1.err"; then
  fail "an unreadable input did not fail"
fi
grep -q "secret.exr" "$tmp/1.err" || fail "the error does not name the input: $(cat "$tmp/1.err")"
grep -q "cannot open: Permission denied" "$tmp/1.err" || fail "the error does not say why: $(cat "$tmp/1.err")"

# 2. An unwritable output folder: the error names the output, nothing is left
#    there (no temporary file) and what was there is unchanged.
if run "$tmp/in/ok.exr" --denoise -o "$tmp/out/existing.exr" > "$tmp/2.out" 2> "$tmp/2.err"; then
  fail "writing into an unwritable folder did not fail"
fi
grep -q "out/existing.exr" "$tmp/2.err" || fail "the error does not name the output: $(cat "$tmp/2.err")"
[ "$(cat "$tmp/out/existing.exr")" = "keep me" ] || fail "the existing output was changed"
[ "$(ls -A "$tmp/out")" = "existing.exr" ] || fail "files were left in the output folder: $(ls -A "$tmp/out")"

# 3. In a sequence, the unreadable frame is reported by number and the others are
#    written; the status is non-zero.
mkdir -p "$tmp/seq"
chmod 777 "$tmp/seq"
cp -p "$tmp/in/ok.exr" "$tmp/seq/f.0001.exr"
cp -p "$tmp/in/secret.exr" "$tmp/seq/f.0002.exr"
cp -p "$tmp/in/ok.exr" "$tmp/seq/f.0003.exr"
if run --frames 1-3 "$tmp/seq/f.#.exr" --denoise -o "$tmp/seq/d.#.exr" > "$tmp/3.out" 2> "$tmp/3.err"; then
  fail "a sequence with an unreadable frame did not fail"
fi
grep -q "frame 2: .*f.0002.exr" "$tmp/3.err" || fail "frame 2 is not named: $(cat "$tmp/3.err")"
[ -s "$tmp/seq/d.0001.exr" ] && [ -s "$tmp/seq/d.0003.exr" ] || fail "the readable frames were not written"
[ ! -e "$tmp/seq/d.0002.exr" ] || fail "the unreadable frame has an output"
echo "permissions_test: ok (as $("${as_user[@]}" id -un))"
