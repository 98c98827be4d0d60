# synth -> check -> convert-tracks from the command line; bad datasets are one line naming the
# file, exit 1.
source "$(dirname "$0")/common.sh"
work=$(scratch)
"$SEMSUPER" synth --out "$work/tiny" --frames 5 --segmentation noisy >/dev/null 2>&1 || fail "synth failed"
for f in camera.json classes.json tracks.json synth.json rgb/000004.png depth/000004.exr \
         semantics/000004.exr ground_truth/depth/000004.exr ground_truth/labels/000004.png; do
  [ -s "$work/tiny/$f" ] || fail "synth did not write $f"
done
"$SEMSUPER" check "$work/tiny" 2>/dev/null | grep -q "^ok$" || fail "check of a synth dataset failed"
set +e; "$SEMSUPER" synth --out "$work/tiny" >/dev/null 2>&1; rc=$?; set -e
[ "$rc" -eq 2 ] || fail "synth into a non-empty folder: exit $rc, expected 2"

# Tracks: published pickled dict -> JSON -> CSV -> JSON gives the same file.
"$SEMSUPER" convert-tracks "$SOURCE_DIR/tests/data/tracks/gt_dict.npy" "$work/a.json" >/dev/null
"$SEMSUPER" convert-tracks "$work/a.json" "$work/b.csv" >/dev/null
"$SEMSUPER" convert-tracks "$work/b.csv" "$work/c.json" >/dev/null
cmp -s "$work/a.json" "$work/c.json" || fail "tracks changed in a JSON -> CSV -> JSON round trip"
"$SEMSUPER" convert-tracks "$SOURCE_DIR/tests/data/tracks/gt_dict.npy" "$work/s.json" --key super >/dev/null
cmp -s "$work/a.json" "$work/s.json" && fail "--key super read the same tracks as gt"

expect_one_line() {  # expect_one_line WHAT PATTERN -- command...
  local what=$1 pattern=$2; shift 3
  local err; err=$(mktemp)
  set +e; "$@" >/dev/null 2>"$err"; local rc=$?; set -e
  [ "$rc" -eq 1 ] || fail "$what: exit $rc, expected 1 ($(cat "$err"))"
  [ "$(grep -vc '^check:' "$err")" -eq 1 ] || fail "$what: expected one error line, got: $(cat "$err")"
  grep -q -- "$pattern" "$err" || fail "$what: message lacks '$pattern': $(cat "$err")"
}
printf 'not an exr' >"$work/tiny/depth/000002.exr"
expect_one_line "corrupt depth" "000002.exr" -- "$SEMSUPER" check "$work/tiny"
rm "$work/tiny/depth/000002.exr"
expect_one_line "missing depth frame" "no matching depth" -- "$SEMSUPER" check "$work/tiny"
rm "$work/tiny/camera.json"
expect_one_line "no camera file" "camera.json" -- "$SEMSUPER" check "$work/tiny"
expect_one_line "bad track file" "unknown track format" -- "$SEMSUPER" convert-tracks "$work/b.csv.txt" "$work/x.json"
rm -rf "$work"
echo "ok"
