# Helpers for the script tests. Exit 77 = skipped (ctest SKIP_RETURN_CODE), never under CI=true.
set -euo pipefail
fail() { echo "FAIL: $*" >&2; exit 1; }
skip_without_device() {
  if ! "$SEMSUPER" info >/dev/null 2>&1; then
    [ "${CI:-}" = "true" ] && fail "CI=true and no Vulkan device"
    echo "SKIPPED: no Vulkan device"; exit 77
  fi
}
scratch() { mktemp -d "${TMPDIR:-/tmp}/semsuper-test.XXXXXX"; }
