# `semsuper info` names the device (llvmpipe on CI), its limits and every embedded kernel.
source "$(dirname "$0")/common.sh"
skip_without_device
out=$("$SEMSUPER" info)
echo "$out"
for k in "$SOURCE_DIR"/shaders/*.comp; do
  name=$(basename "$k" .comp)
  grep -q "$name" <<<"$out" || fail "kernel $name not listed"
done
grep -q "max storage buffer range" <<<"$out" || fail "limits missing"
if [ "${CI:-}" = "true" ]; then grep -q llvmpipe <<<"$out" || fail "CI device is not llvmpipe"; fi
# (grep reads a here-string: a pipe into grep -q can fail the pipeline when grep stops early)
grep -q "info" <<<"$("$SEMSUPER" --help)" || fail "--help does not list commands"
grep -q -- "--device" <<<"$("$SEMSUPER" info --help)" || fail "info --help does not describe --device"
set +e; "$SEMSUPER" info --bogus 2>/dev/null; rc=$?; set -e
[ "$rc" -eq 2 ] || fail "unknown option: exit $rc, expected 2"
echo "ok"
