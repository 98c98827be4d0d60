# Tool tracking from the command line: synth writes kinematics, `semsuper tools` corrects them
# (filtered tip error far below the raw one), `eval --tools` scores two tools.json files, and a
# broken kinematics file is one line naming it. Needs no Vulkan device.
source "$(dirname "$0")/common.sh"
work=$(scratch)
"$SEMSUPER" synth --out "$work/d" --preset tiny --frames 10 --width 320 --height 240 >/dev/null 2>&1 \
  || fail "synth failed"
for f in kinematics/tool.yaml kinematics/joints.csv kinematics/hand_eye.json \
         ground_truth/tools.json ground_truth/kinematics/joints.csv; do
  [ -s "$work/d/$f" ] || fail "synth did not write $f"
done
"$SEMSUPER" tools "$work/d" --out "$work/run" >"$work/log" 2>/dev/null || { cat "$work/log"; fail "tools failed"; }
[ -s "$work/run/tools.json" ] || fail "no tools.json"
"$SEMSUPER" eval --tools "$work/d/ground_truth/tools.json" "$work/run/tools.json" --out "$work/eval" \
  >"$work/elog" || { cat "$work/elog"; fail "eval --tools failed"; }
# Filtered mean tip error (mm) below 2 and below a third of the raw one (over 5).
filtered=$(awk '$1 == "filtered" { split($2, a, "("); print a[1] }' "$work/elog")
raw=$(awk '$1 == "raw" { split($2, a, "("); print a[1] }' "$work/elog")
[ -n "$filtered" ] && [ -n "$raw" ] || { cat "$work/elog"; fail "no filtered / raw rows"; }
awk -v f="$filtered" -v r="$raw" 'BEGIN { exit !(f < 2 && r > 5 && f < r / 3) }' \
  || { cat "$work/elog"; fail "filtered $filtered mm vs raw $raw mm"; }
[ -s "$work/eval/tools_summary.json" ] && [ -s "$work/eval/tools_per_frame.csv" ] || fail "eval --out files"
[ "$(wc -l <"$work/eval/tools_per_frame.csv")" -eq 11 ] || fail "tools_per_frame.csv: not 10 frames"
# Broken kinematics: one line naming the file and the reason, exit 1.
expect_one_line() {  # expect_one_line WHAT PATTERN -- command...
  local what=$1 pattern=$2; shift 3
  local err; err=$(mktemp)
  set +e; "$@" >/dev/null 2>"$err"; local rc=$?; set -e
  [ "$rc" -eq 1 ] || fail "$what: exit $rc, expected 1 ($(cat "$err"))"
  [ "$(wc -l <"$err")" -eq 1 ] || fail "$what: expected one error line, got: $(cat "$err")"
  grep -q -- "$pattern" "$err" || fail "$what: message lacks '$pattern': $(cat "$err")"
}
cp -r "$work/d" "$work/b"
sed -i '3s/^\([0-9]*\),[^,]*,/\1,oops,/' "$work/b/kinematics/joints.csv"
expect_one_line "bad joints.csv" "joints.csv: line 3: joint 'x': 'oops' is not a number" -- \
  "$SEMSUPER" tools "$work/b" --out "$work/rb"
cp "$work/d/kinematics/joints.csv" "$work/b/kinematics/joints.csv"
sed -i 's/type: prismatic/type: telescopic/' "$work/b/kinematics/tool.yaml"
expect_one_line "bad tool.yaml" "tool.yaml: line 6: joint 'x': unknown type 'telescopic'" -- \
  "$SEMSUPER" tools "$work/b" --out "$work/rb"
rm "$work/b/kinematics/tool.yaml"
expect_one_line "no tool model" "kinematics: has joints.csv but no tool model" -- \
  "$SEMSUPER" tools "$work/b" --out "$work/rb"
# Usage: a bad particle count is exit 2.
set +e; "$SEMSUPER" tools "$work/d" --out "$work/r2" --tool-particles 0 >/dev/null 2>&1; rc=$?; set -e
[ "$rc" -eq 2 ] || fail "--tool-particles 0: exit $rc, expected 2"
rm -rf "$work"
echo "cli_tools: ok"
