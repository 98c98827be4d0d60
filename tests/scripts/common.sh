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
# Every file a command's "outputs  DIR/{a,b,...}" line names exists (the report lists only what was
# written). $1: the command's log.
check_outputs() {
  local line dir list f
  line=$(grep -m1 "^  outputs " "$1") || fail "no outputs line in $1"
  dir=$(echo "$line" | sed -E 's/^  outputs +([^{]*)\/\{.*$/\1/')
  list=$(echo "$line" | sed -E 's/^[^{]*\{([^}]*)\}.*$/\1/')
  for f in ${list//,/ }; do [ -e "$dir/$f" ] || fail "the outputs line names $dir/$f, which was not written"; done
}
# zeros_npy FILE SHAPE COUNT: a float32 .npy of COUNT zeros, e.g. zeros_npy d.npy "(120, 160)" 19200.
zeros_npy() {
  local header="{'descr': '<f4', 'fortran_order': False, 'shape': $2, }"
  local pad=$(( (10 + ${#header} + 1 + 63) / 64 * 64 - 10 - ${#header} - 1 ))
  header="$header$(printf '%*s' "$pad" '')"
  local n=$(( ${#header} + 1 ))
  { printf '\x93NUMPY\x01\x00'; printf "\\x$(printf %02x $((n & 255)))\\x$(printf %02x $((n >> 8)))"
    printf '%s\n' "$header"; head -c $(( $3 * 4 )) /dev/zero; } >"$1"
}
