# Reliability (README "Reliability"): no believable number where there is none, nothing lost when
# a run fails or is interrupted. Each case below failed before issue 21.
source "$(dirname "$0")/common.sh"
skip_without_device
work=$(scratch)
"$SEMSUPER" synth --out "$work/one" --frames 1 >/dev/null 2>&1 || fail "synth failed"

# A 1-frame run scores nothing: it says so and writes null, not 0.00 px.
"$SEMSUPER" track "$work/one" --out "$work/t1" >"$work/log" 2>&1 || { cat "$work/log"; fail "1-frame track"; }
grep -q "reprojection error   nothing scored" "$work/log" || { cat "$work/log"; fail "1-frame track: a score"; }
grep -A1 '"reprojection_error_px"' "$work/t1/summary.json" | grep -q '"mean": null' \
  || fail "1-frame track: summary.json mean is not null"
# An unusable --out is found before the first frame, with the OS's reason, in one line (exit 1);
# a folder holding another run's outputs needs --overwrite (exit 2, as synth).
touch "$work/file"
for bad in "$work/file" "$work/file/sub"; do
  set +e; "$SEMSUPER" track "$work/one" --out "$bad" >"$work/log" 2>"$work/err"; rc=$?; set -e
  [ "$rc" -eq 1 ] && [ "$(wc -l <"$work/err")" -eq 1 ] || { cat "$work/log" "$work/err"; fail "--out $bad: exit $rc"; }
  grep -q "^semsuper track: error: $work/file" "$work/err" || { cat "$work/err"; fail "--out $bad: not named"; }
  grep -qi "not a folder\|not a directory" "$work/err" || { cat "$work/err"; fail "--out $bad: no reason"; }
  grep -q "frames" "$work/log" && fail "--out $bad: tracked before checking the output folder"
done
set +e; "$SEMSUPER" track "$work/one" --out "$work/t1" >/dev/null 2>"$work/err"; rc=$?; set -e
[ "$rc" -eq 2 ] && grep -q "holds another run's outputs.*--overwrite" "$work/err" || { cat "$work/err"; fail "rerun into t1: exit $rc"; }
"$SEMSUPER" track "$work/one" --out "$work/t1" --overwrite >/dev/null 2>&1 || fail "--overwrite"
rm -rf "$work"
echo "ok"
