# With no usable Vulkan driver every GPU command prints exactly one clear line and exits 3.
source "$(dirname "$0")/common.sh"
out_dir=$(scratch)
for cmd in "info" "demo --out $out_dir"; do
  err=$(mktemp)
  set +e
  # shellcheck disable=SC2086
  VK_ICD_FILENAMES=/nonexistent/icd.json VK_DRIVER_FILES=/nonexistent/icd.json \
    "$SEMSUPER" $cmd >/dev/null 2>"$err"
  rc=$?
  set -e
  [ "$rc" -eq 3 ] || fail "$cmd: exit code $rc, expected 3; stderr: $(cat "$err")"
  lines=$(wc -l <"$err")
  [ "$lines" -eq 1 ] || fail "$cmd: expected one line on stderr, got $lines: $(cat "$err")"
  grep -q "no usable Vulkan device" "$err" || fail "$cmd: message does not say what is missing"
  grep -q "mesa-vulkan-drivers" "$err" || fail "$cmd: message does not say what to install"
done
# A device name that matches nothing is also one line, listing what exists.
set +e
out=$("$SEMSUPER" info --device no-such-gpu 2>&1 >/dev/null); rc=$?
set -e
if "$SEMSUPER" info >/dev/null 2>&1; then
  [ "$rc" -eq 3 ] || fail "--device no-such-gpu: exit $rc"
  [ "$(echo "$out" | wc -l)" -eq 1 ] || fail "--device no-such-gpu: not one line: $out"
  echo "$out" | grep -q "available" || fail "--device no-such-gpu: does not list devices"
fi
[ -z "$(ls -A "$out_dir")" ] || fail "demo wrote files without a device"
rm -rf "$out_dir"
echo "ok"
