# SIGINT / SIGTERM stop `track` cleanly however many arrive (docs/many-recordings.md): the frame
# in progress is finished, the outputs of the frames done are written, marked interrupted, exit
# 130, and the same command then tracks the recording again. GNU parallel's --timeout sends TERM,
# TERM 200 ms later, TERM again (--termseq); here TERMs keep coming every 20 ms while the run
# finishes its frame and writes, and `parallel --timeout` stops a run the same way.
source "$(dirname "$0")/common.sh"
skip_without_device
work=$(scratch)
# 480x360: a frame takes a few hundred ms on lavapipe, so the later signals land while the run
# is still finishing its frame or writing its outputs.
"$SEMSUPER" synth --out "$work/data" --frames 10 --width 480 --height 360 >/dev/null 2>&1 || fail "synth failed"

# wait_for FILE PATTERN: until a background run has printed PATTERN into FILE.
wait_for() {
  for _ in $(seq 1200); do grep -q "$2" "$1" && return 0; sleep 0.05; done
  cat "$1"; fail "the run never printed '$2'"
}
# interrupted DIR LOG ERR RC SIGNAL: the run stopped as documented.
interrupted() {
  [ "$4" -eq 130 ] && [ "$(grep -vc '^track:\|^semsuper: device ' "$3")" -eq 1 ] && grep -q "interrupted by $5" "$3" \
    || { cat "$2" "$3"; fail "$5: exit $4, expected 130 and one line"; }
  grep -A1 '"run"' "$1/summary.json" | grep -q '"status": "interrupted"' || fail "$5: summary.json not marked interrupted"
  grep -q '"exit_code": 130' "$1/summary.json" || fail "$5: summary.json's job has no exit code 130"
  for f in tracks.json surfels.ply config.json camera.json; do [ -s "$1/$f" ] || fail "$5: $f not written"; done
}
# tracked_again DIR: the same command again tracks the recording from frame 0, to the end.
tracked_again() {
  "$SEMSUPER" track "$work/data" --out "$1" >"$work/log" 2>&1 || { cat "$work/log"; fail "rerun into $1"; }
  grep -q "holds this run, unfinished (summary.json: run status interrupted, exit 130); tracking it again" "$work/log" \
    || { cat "$work/log"; fail "rerun into $1: not tracked again"; }
  grep -A1 '"run"' "$1/summary.json" | grep -q '"status": "complete"' || fail "rerun into $1: not complete"
}

# A TERM, then more every 20 ms until the process is gone: through the frame, the writes and the
# shutdown of the device (GNU parallel's second TERM, late under load, once killed the run
# there after its outputs were written: exit by SIGTERM instead of 130).
"$SEMSUPER" track "$work/data" --out "$work/s1" >"$work/log" 2>"$work/err" &
pid=$!
wait_for "$work/err" "^track: 1/10"
kill -TERM "$pid"
while kill -TERM "$pid" 2>/dev/null; do sleep 0.02; done
set +e; wait "$pid"; rc=$?; set -e
interrupted "$work/s1" "$work/log" "$work/err" "$rc" SIGTERM
tracked_again "$work/s1"

# Ctrl-C twice.
"$SEMSUPER" track "$work/data" --out "$work/s2" >"$work/log" 2>"$work/err" &
pid=$!
wait_for "$work/err" "^track: 1/10"
kill -INT "$pid"; sleep 0.02; kill -INT "$pid" 2>/dev/null || true
set +e; wait "$pid"; rc=$?; set -e
interrupted "$work/s2" "$work/log" "$work/err" "$rc" SIGINT

# GNU parallel --timeout (scripts/install-deps.sh installs it): its TERM, TERM 200 ms later, then
# KILL only after the run had time to write (docs/many-recordings.md: --termseq).
if command -v parallel >/dev/null 2>&1; then
  "$SEMSUPER" synth --out "$work/long" --frames 40 --width 480 --height 360 >/dev/null 2>&1 || fail "synth failed"
  set +e
  parallel --will-cite --jobs 1 --timeout 3 --termseq TERM,200,TERM,60000,KILL,25 --joblog "$work/joblog" \
    "$SEMSUPER" track {} --out "$work/p1" ::: "$work/long" >"$work/log" 2>"$work/all"
  set -e
  grep -q "^parallel: Warning: This job was killed because it timed out" "$work/all" \
    || { cat "$work/all"; fail "parallel --timeout: the run finished before the timeout"; }
  grep -v "^parallel: " "$work/all" >"$work/err" || true
  rc=$(awk 'NR == 2 { print $7 }' "$work/joblog")  # Exitval
  interrupted "$work/p1" "$work/log" "$work/err" "$rc" SIGTERM
  grep -q "frames done are in $work/p1" "$work/err" || { cat "$work/err"; fail "parallel --timeout: no outputs line"; }
else
  echo "GNU parallel not installed: its --timeout not tested"
fi
rm -rf "$work"
echo "ok"
