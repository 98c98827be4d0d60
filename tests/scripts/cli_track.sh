# `semsuper track` on a small synthetic dataset writes tracks, the model and a run summary.
source "$(dirname "$0")/common.sh"
skip_without_device
work=$(scratch)
"$SEMSUPER" synth --out "$work/data" --frames 4 >/dev/null 2>&1 || fail "synth failed"
"$SEMSUPER" track "$work/data" --out "$work/out" >"$work/log" 2>&1 || { cat "$work/log"; fail "track failed"; }
for f in tracks.json surfels.ply summary.json; do [ -s "$work/out/$f" ] || fail "track did not write $f"; done
grep -q '"status": "initialised"' "$work/out/summary.json" || fail "frame 0 not initialised"
[ "$(grep -c '"status": "tracked"' "$work/out/summary.json")" -eq 3 ] || fail "frames 1-3 not tracked"
grep -q "reprojection error" "$work/log" || fail "no accuracy line"
"$SEMSUPER" convert-tracks "$work/out/tracks.json" "$work/out/tracks.csv" >/dev/null || fail "predicted tracks unreadable"
head -c 3 "$work/out/surfels.ply" | grep -q ply || fail "surfels.ply is not a PLY"
set +e; "$SEMSUPER" track "$work/data" --out "$work/o2" --method nope >/dev/null 2>&1; rc=$?; set -e
[ "$rc" -eq 2 ] || fail "unknown method: exit $rc, expected 2"
rm -rf "$work"
echo "ok"
