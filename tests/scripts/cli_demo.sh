# The demo runs end to end: the preprocessing check on a small frame, then the tiny synthetic
# scene written as a dataset and tracked with the three method presets.
source "$(dirname "$0")/common.sh"
skip_without_device
out=$(scratch)
SEMSUPER_VALIDATION=1 "$SEMSUPER" demo --out "$out" --width 160 --height 120
for f in depth.exr points.exr normals.exr normals.png depth.png summary.json; do
  [ -s "$out/$f" ] || fail "missing output $f"
done
grep -q '"validity_mismatches": 0' "$out/summary.json" || fail "GPU and CPU disagree: $(cat "$out/summary.json")"
grep -q '"validation_messages": 0' "$out/summary.json" || fail "validation messages: $(cat "$out/summary.json")"
for m in super nosoftlabel semantic-super; do
  for f in tracks.json summary.json surfels.ply; do [ -s "$out/track-$m/$f" ] || fail "missing track-$m/$f"; done
done
[ -s "$out/data/tracks.json" ] || fail "demo dataset has no ground truth"
ls -a "$out" | grep -q partial && fail "temporary files left behind"
rm -rf "$out"
echo "ok"
