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
rm -rf "$work"
echo "ok"
