# Plausibility warnings (#39 row 14), once per run, on stderr and in summary.json "warnings":
# depth whose median lies 10x outside the parameters' depth range (millimetres read as metres),
# a hand-eye translation over 1 m (millimetres), and a parameter that moves the model's
# projection by more than the image's diagonal in one frame (solver.icp_weight=1e30). Before,
# all three tracked without a word, every frame "tracked". A plain run warns of none of them.
source "$(dirname "$0")/common.sh"
skip_without_device
work=$(scratch)
"$SEMSUPER" synth --out "$work/data" --frames 4 >/dev/null 2>&1 || fail "synth failed"
# warned_once ERR SUMMARY PATTERN: PATTERN is on one stderr line, and in summary.json's warnings.
warned_once() {
  [ "$(grep -c "^semsuper: warning: .*$3" "$1")" -eq 1 ] || { cat "$1"; fail "not warned once: '$3'"; }
  [ -z "$2" ] || /usr/bin/python3 - "$2" "$3" <<'PY' || fail "summary.json has no warning '$3'"
import json, re, sys
w = json.load(open(sys.argv[1])).get("warnings", [])
pattern = sys.argv[2].replace("(", r"\(").replace(")", r"\)")  # grep's basic regex: literal
sys.exit(0 if sum(bool(re.search(pattern, x)) for x in w) == 1 else 1)
PY
}
implausible='depth.s median\|hand-eye translation\|the model.s projection'

# A plain run: none of them.
"$SEMSUPER" track "$work/data" --out "$work/plain" >"$work/log" 2>"$work/err" || { cat "$work/log" "$work/err"; fail "plain track"; }
grep -q "$implausible" "$work/err" && { cat "$work/err"; fail "a plain run warned"; }
grep -q '"warnings"' "$work/plain/summary.json" && fail "a plain run has warnings in summary.json"

# Depth in millimetres given as metres (.npy is metres): a 12 cm scene at "120 m".
cp -r "$work/data" "$work/mm"
rm "$work/mm/depth/"*
/usr/bin/python3 - "$work/mm/depth" <<'PY'
import numpy as np, sys
for i in range(4):
    d = np.full((120, 160), 120.0, np.float32) + np.linspace(0, 5, 160, dtype=np.float32)[None, :]
    np.save(f"{sys.argv[1]}/{i:06d}.npy", d)
PY
"$SEMSUPER" track "$work/mm" --out "$work/t-mm" >"$work/log" 2>"$work/err" || true
warned_once "$work/err" "$work/t-mm/summary.json" "the depth's median is 12[0-9.]* m, over 10x max_depth_m (1 m): depth in millimetres read as metres"

# A hand-eye in millimetres: the translation 1000 times too long. `check` warns too.
cp -r "$work/data" "$work/he"
/usr/bin/python3 - "$work/he/kinematics/hand_eye.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
for r in range(3):
    j["T_camera_base"][r][3] *= 1000
json.dump(j, open(sys.argv[1], "w"))
PY
"$SEMSUPER" track "$work/he" --out "$work/t-he" >"$work/log" 2>"$work/err" || true
warned_once "$work/err" "" "$work/he/kinematics/hand_eye.json: the hand-eye translation is [0-9.e+]* m (T_camera_base), over 1 m: given in millimetres"
"$SEMSUPER" check "$work/he" >"$work/log" 2>"$work/err" || true
warned_once "$work/err" "" "hand_eye.json: the hand-eye translation is"

# A weight that throws the model across the image in one frame.
"$SEMSUPER" track "$work/data" --out "$work/t-w" --set solver.icp_weight=1e30 >"$work/log" 2>"$work/err" || true
warned_once "$work/err" "$work/t-w/summary.json" "moved the model's projection by [0-9.e+]* px on average, more than the image's diagonal (200 px)"
echo "ok"
