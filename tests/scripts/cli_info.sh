# `semsuper info` names the device (llvmpipe on CI), its limits and every embedded kernel.
source "$(dirname "$0")/common.sh"
skip_without_device
out=$("$SEMSUPER" info)
echo "$out"
for k in "$SOURCE_DIR"/shaders/*.comp; do
  name=$(basename "$k" .comp)
  echo "$out" | grep -q "$name" || fail "kernel $name not listed"
done
echo "$out" | grep -q "max storage buffer range" || fail "limits missing"
if [ "${CI:-}" = "true" ]; then echo "$out" | grep -q llvmpipe || fail "CI device is not llvmpipe"; fi
"$SEMSUPER" --help | grep -q "info" || fail "--help does not list commands"
"$SEMSUPER" info --help | grep -q -- "--device" || fail "info --help does not describe --device"
set +e; "$SEMSUPER" info --bogus 2>/dev/null; rc=$?; set -e
[ "$rc" -eq 2 ] || fail "unknown option: exit $rc, expected 2"
echo "ok"
