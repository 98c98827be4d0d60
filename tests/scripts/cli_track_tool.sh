# The tool in `semsuper track` (docs/tools.md): --render draws the filtered tool with the tissue
# (the rendered label channel has the tool where the ground truth has it, and none without
# kinematics); --tool-mask silhouette|both excludes the filtered tool's silhouette from the
# tissue; --tool-biases puts joint biases into tools.json; bad values are usage errors, a
# silhouette mask without kinematics one line naming the folder.
source "$(dirname "$0")/common.sh"
skip_without_device
work=$(scratch)
"$SEMSUPER" synth --out "$work/d" --frames 4 >/dev/null 2>&1 || fail "synth failed"

# --render: the tool drawn. Tool F1 of the tracking view's rendered labels against the truth.
tool_f1() {  # tool_f1 RUN_DIR: F1 of class 'tool' of RUN_DIR/render/channels/*-label.png
  mkdir -p "$1.labels" && cp "$1"/render/channels/*-label.png "$1.labels/"
  "$SEMSUPER" eval --labels "$work/d/ground_truth/labels" "$1.labels" \
    --classes "$work/d/classes.json" >"$1.eval" || { cat "$1.eval"; fail "eval --labels $1"; }
  awk '$1 == "tool" { print $2 }' "$1.eval"
}
"$SEMSUPER" track "$work/d" --out "$work/r" --render --render-channels --render-views \
  --render-video off >"$work/log" 2>&1 || { cat "$work/log"; fail "track --render failed"; }
for f in panel/000003.png model/000003.png semantic/000003.png orbit/000003.png tools.json; do
  [ -s "$work/r/render/$f" ] || [ -s "$work/r/$f" ] || fail "track --render did not write $f"
done
drawn=$(tool_f1 "$work/r")
cp -r "$work/d" "$work/nok" && rm -r "$work/nok/kinematics"
"$SEMSUPER" track "$work/nok" --out "$work/rn" --render --render-channels --render-video off \
  >"$work/log" 2>&1 || { cat "$work/log"; fail "track --render without kinematics failed"; }
[ ! -e "$work/rn/tools.json" ] || fail "tools.json without kinematics"
bare=$(tool_f1 "$work/rn")
awk -v a="$drawn" -v b="$bare" 'BEGIN { exit !(a > 0.75 && b < 0.1) }' \
  || fail "rendered tool F1 $drawn with kinematics, $bare without (expected > 0.75, < 0.1)"

# --tool-mask: surfels of the first frame (one per valid, not excluded pixel). With the tool
# classes made tissue and exact kinematics, the segmentation excludes nothing of the tool and
# the silhouette excludes it; on the dataset as it is, both excludes more than the segmentation.
surfels0() { grep -m1 -o '"surfels": [0-9]*' "$1/summary.json" | grep -o '[0-9]*$'; }
"$SEMSUPER" track "$work/d" --out "$work/s" >/dev/null 2>&1 || fail "track"
"$SEMSUPER" track "$work/d" --out "$work/b" --tool-mask both >/dev/null 2>&1 || fail "track --tool-mask both"
[ "$(surfels0 "$work/b")" -lt "$(surfels0 "$work/s")" ] \
  || fail "--tool-mask both: $(surfels0 "$work/b") surfels, segmentation $(surfels0 "$work/s")"
cp -r "$work/d" "$work/t"
cp "$work/d/ground_truth/kinematics/"{joints.csv,hand_eye.json} "$work/t/kinematics/"
sed -i 's/"role": "tool"/"role": "tissue"/' "$work/t/classes.json"
grep -q '"role": "tool"' "$work/t/classes.json" && fail "classes.json still has a tool class"
"$SEMSUPER" track "$work/t" --out "$work/ts" >/dev/null 2>&1 || fail "track (no tool class)"
"$SEMSUPER" track "$work/t" --out "$work/tm" --tool-mask silhouette --tool-mask-dilate 0 \
  >/dev/null 2>&1 || fail "track --tool-mask silhouette"
seg=$(surfels0 "$work/ts"); sil=$(surfels0 "$work/tm")
[ $((seg - sil)) -gt 150 ] || fail "--tool-mask silhouette: $sil surfels, segmentation $seg"

# Joint biases in tools.json.
"$SEMSUPER" tools "$work/d" --out "$work/jb" --tool-biases roll,wrist >/dev/null 2>&1 \
  || fail "tools --tool-biases"
grep -q '"joint_bias_rad":{"roll":[-0-9.e]*,"wrist":' "$work/jb/tools.json" \
  || fail "tools.json lacks joint_bias_rad"
grep -q 'joint_bias_rad' "$work/r/tools.json" && fail "joint_bias_rad without --tool-biases"

# Usage errors (exit 2) and a silhouette mask without kinematics (one line naming it, exit 1).
usage() {  # usage WHAT PATTERN -- command...
  local what=$1 pattern=$2; shift 3
  set +e; "$@" >/dev/null 2>"$work/err"; local rc=$?; set -e
  [ "$rc" -eq 2 ] && grep -q -- "$pattern" "$work/err" || { cat "$work/err"; fail "$what: exit $rc"; }
}
usage "bad --tool-mask" "--tool-mask: tool.mask: 'outline' is not auto, segmentation, silhouette or both" -- \
  "$SEMSUPER" track "$work/d" --out "$work/u1" --tool-mask outline
usage "bad --tool-mask-dilate" "--tool-mask-dilate" -- \
  "$SEMSUPER" track "$work/d" --out "$work/u2" --tool-mask both --tool-mask-dilate -1
usage "bad --tool-biases" "--tool-biases: bias joint 'elbow'" -- \
  "$SEMSUPER" tools "$work/d" --out "$work/u3" --tool-biases elbow
set +e; "$SEMSUPER" track "$work/nok" --out "$work/u4" --tool-mask silhouette >/dev/null 2>"$work/err"; rc=$?; set -e
[ "$rc" -eq 1 ] && [ "$(wc -l <"$work/err")" -eq 1 ] && grep -q "kinematics: no joints.csv: --tool-mask silhouette" "$work/err" \
  || { cat "$work/err"; fail "--tool-mask silhouette without kinematics: exit $rc"; }
"$SEMSUPER" track --help >"$work/help"  # (not piped into grep -q: pipefail and SIGPIPE)
grep -q -- "--tool-mask" "$work/help" || fail "track --help lacks --tool-mask"
rm -rf "$work"
echo "cli_track_tool: ok (tool F1 $drawn drawn, $bare without kinematics; first-frame surfels $seg segmentation, $sil silhouette)"
