# `semsuper bench`: the per-frame medians a speed claim quotes (host share, device time,
# dispatches) are in bench.json; `bench --scaling` tracks a preset at several sizes and fits
# ms per frame against surfels; a bad --sizes is one line and exit 2.
source "$(dirname "$0")/common.sh"
skip_without_device
work=$(scratch)
"$SEMSUPER" bench --preset tiny --frames 3 --out "$work/bench.json" >"$work/log" 2>&1 || { cat "$work/log"; fail "bench failed"; }
for key in median_frame_ms median_host_ms median_device_ms median_dispatches; do
  grep -q "\"$key\": [0-9]" "$work/bench.json" || fail "bench.json: no $key"
done
grep -q "dispatches/frame" "$work/log" || { cat "$work/log"; fail "bench: no dispatches in the summary line"; }
"$SEMSUPER" bench --scaling --preset tiny --frames 3 --sizes 80x60,160x120 --out "$work/scaling.json" >"$work/log" 2>&1 \
  || { cat "$work/log"; fail "bench --scaling failed"; }
python3 - "$work/scaling.json" <<'PY' || fail "scaling.json"
import json, sys
d = json.load(open(sys.argv[1]))
sizes = d["sizes"]
assert [(s["width"], s["height"]) for s in sizes] == [(80, 60), (160, 120)], sizes
assert sizes[1]["median_surfels"] > 3 * sizes[0]["median_surfels"], sizes  # 4x the pixels
for name in ("frame_ms", "device_ms", "host_ms"):
    f = d["fit"][name]
    assert f["r2"] == 1.0 or abs(f["r2"] - 1.0) < 1e-9, f  # a line through two points
    assert f["ms_per_1000_surfels"] == f["ms_per_1000_surfels"], f  # not NaN
PY
grep -q "fit frame" "$work/log" || { cat "$work/log"; fail "--scaling: no fit printed"; }
set +e; "$SEMSUPER" bench --scaling --sizes 640 >/dev/null 2>"$work/err"; rc=$?; set -e
[ "$rc" -eq 2 ] && grep -q "sizes: '640' is not WIDTHxHEIGHT" "$work/err" || { cat "$work/err"; fail "--sizes 640: exit $rc"; }
rm -rf "$work"
echo "ok"
