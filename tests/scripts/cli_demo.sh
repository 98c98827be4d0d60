# The demo runs end to end: the preprocessing check on a small frame, then the tiny synthetic
# scene written as a dataset, tracked with two methods, the first rendered, all evaluated.
source "$(dirname "$0")/common.sh"
skip_without_device
out=$(scratch)
SEMSUPER_VALIDATION=1 "$SEMSUPER" demo --out "$out" --width 160 --height 120 --preset tiny >"$out.log" 2>&1 \
  || { cat "$out.log"; fail "demo failed"; }
for f in depth.exr points.exr normals.exr normals.png depth.png summary.json no-motion-tracks.json; do
  [ -s "$out/$f" ] || fail "missing output $f"
done
grep -q '"validity_mismatches": 0' "$out/summary.json" || fail "GPU and CPU disagree: $(cat "$out/summary.json")"
grep -q '"validation_messages": 0' "$out/summary.json" || fail "validation messages: $(cat "$out/summary.json")"
for m in semantic-super super; do
  for f in tracks.json summary.json surfels.ply camera.json; do [ -s "$out/track-$m/$f" ] || fail "missing track-$m/$f"; done
done
r="$out/track-semantic-super/render"
for f in panel/000019.png panel/000000.png overlay/000005.png panel.mp4 overlay.mp4; do
  [ -s "$r/$f" ] || fail "missing render $f"
done
head -c 12 "$r/panel.mp4" | grep -q ftyp || fail "panel.mp4 is not an MP4"
for f in summary.json per_frame.csv per_frame.png per_point.csv; do [ -s "$out/eval/$f" ] || fail "missing eval/$f"; done
grep -q '"name": "no motion"' "$out/eval/summary.json" || fail "no baseline in the evaluation"
grep -q "time per frame" "$out.log" || fail "no terminal summary"
[ -s "$out/data/tracks.json" ] || fail "demo dataset has no ground truth"
find "$out" -name '*partial*' | grep -q . && fail "temporary files left behind"
rm -rf "$out" "$out.log"
echo "ok"
