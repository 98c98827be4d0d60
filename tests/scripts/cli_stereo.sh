# Stereo depth from the command line: `semsuper depth` on a stereo-only dataset and on a bare
# pair, `semsuper track` computing depth on the fly, and one-line errors for bad calibrations.
source "$(dirname "$0")/common.sh"
work=$(scratch)
"$SEMSUPER" synth --out "$work/data" --frames 4 --stereo-baseline-mm 5 >/dev/null 2>&1 || fail "synth failed"
[ -s "$work/data/right/000003.png" ] || fail "synth wrote no right images"
grep -q '"baseline_m": 0.005' "$work/data/camera.json" || fail "camera.json has no baseline_m"
rm -rf "$work/data/depth"  # stereo only from here on

"$SEMSUPER" depth "$work/data" --out "$work/depth" --disparity >"$work/log" 2>&1 || { cat "$work/log"; fail "depth failed"; }
for f in depth/000000.exr depth/000003.exr disparity/000003.exr camera.json depth.json; do
  [ -s "$work/depth/$f" ] || fail "depth did not write $f"
done
grep -q '"valid_fraction"' "$work/depth/depth.json" || fail "depth.json has no per-frame stats"
grep -q "of pixels with depth" "$work/log" || fail "no summary line"

# A bare rectified pair, with a calibration and a ground truth (the synthetic disparity of the
# pair is not known here, so the scored file is the pair's own output: error 0).
cat >"$work/calib.json" <<JSON
{"fx": 192.2463798, "cx": 80, "cy": 60, "baseline_m": 0.005}
JSON
"$SEMSUPER" depth --left "$work/data/rgb/000001.png" --right "$work/data/right/000001.png" \
  --out "$work/pair" --calibration "$work/calib.json" --disparity-format pfm \
  --ground-truth "$work/depth/disparity/000001.exr" >"$work/log" 2>&1 || { cat "$work/log"; fail "bare pair failed"; }
for f in disparity.pfm depth.exr depth.json; do [ -s "$work/pair/$f" ] || fail "bare pair did not write $f"; done
grep -q "end-point error 0.00 px" "$work/log" || { cat "$work/log"; fail "bare pair disagrees with the dataset run"; }

# Bad calibrations: exit 1 and one line naming the file.
bad() {  # name, content, expected message
  printf '%s' "$2" >"$work/data/stereo.yml"
  set +e; "$SEMSUPER" depth "$work/data" --out "$work/bad" >"$work/out" 2>"$work/err"; rc=$?; set -e
  [ "$rc" -eq 1 ] || fail "$1: exit $rc, expected 1"
  [ "$(wc -l <"$work/err")" -eq 1 ] || { cat "$work/err"; fail "$1: not one line"; }
  grep -q "stereo.yml" "$work/err" && grep -q "$3" "$work/err" || { cat "$work/err"; fail "$1: message"; }
}
m3='!!opencv-matrix
  rows: 3
  cols: 3
  dt: d
  data: [192., 0., 80., 0., 192., 60., 0., 0., 1.]
'
bad "missing key" "%YAML:1.0
M1: $m3
M2: $m3" "missing key 'R'"
bad "non-positive baseline" '%YAML:1.0
fx: 192
cx: 80
cy: 60
baseline: -0.005
' "baseline must be positive"
bad "wrong size" "%YAML:1.0
P1: $m3
P2: $m3" "'P1' must be a 3x4 matrix"
rm "$work/data/stereo.yml"

set +e; "$SEMSUPER" depth "$work/data" --out "$work/o" --num-disparities 100 >/dev/null 2>&1; rc=$?; set -e
[ "$rc" -eq 2 ] || fail "--num-disparities 100: exit $rc, expected 2"

skip_without_device
"$SEMSUPER" track "$work/data" --out "$work/track" >"$work/log" 2>&1 || { cat "$work/log"; fail "track on stereo failed"; }
grep -q "depth from stereo" "$work/log" || fail "track did not say where depth comes from"
check_outputs "$work/log"
# A recording as it comes: no ground-truth points, no semantics. No tracks.json is written and the
# report does not name one; the semantic views show the model's colour, not the 'none' class.
rm -rf "$work/data/tracks.json" "$work/data/semantics"
"$SEMSUPER" track "$work/data" --out "$work/track-nogt" --render --render-views --render-video off \
  >"$work/log" 2>&1 || { cat "$work/log"; fail "track without ground truth or semantics failed"; }
cmp -s "$work/track-nogt/render/semantic/000002.png" "$work/track-nogt/render/model/000002.png" ||
  fail "without semantics the semantic view is not the model's colour"
check_outputs "$work/log"
grep "^  outputs " "$work/log" | grep -q "tracks.json}" && fail "outputs line names tracks.json that was not written"
[ -e "$work/track-nogt/tracks.json" ] && fail "tracks.json written without ground truth"
[ "$(grep -c '"status": "tracked"' "$work/track/summary.json")" -eq 3 ] || fail "frames 1-3 not tracked on stereo depth"
rm -rf "$work/data/right"
set +e; "$SEMSUPER" track "$work/data" --out "$work/t2" >/dev/null 2>"$work/err"; rc=$?; set -e
[ "$rc" -eq 1 ] && grep -q "no depth maps and no right images" "$work/err" || { cat "$work/err"; fail "no depth, no right: exit $rc"; }
rm -rf "$work"
echo "ok"
