# Writes that cannot half-happen (#39 rows 1 and 2, docs/many-recordings.md): every output is
# written under a temporary name and renamed when whole, so a failed write (a file-size limit:
# EFBIG; a full tmpfs: ENOSPC) leaves no empty or cut file under a final name; it stops the run
# with one line naming the file and the reason, after writing what it can of the summary; a run
# folder holds its manifest (summary.json, status running) from the first frame, so the same
# command after any stop (a full disk, SIGKILL) tracks it again, with or without --render; and
# --render added to a finished run says exactly why it cannot render from it.
source "$(dirname "$0")/common.sh"
skip_without_device
work=$(scratch)
"$SEMSUPER" synth --out "$work/data" --frames 5 >/dev/null 2>&1 || fail "synth failed"

# one_error ERR PATTERN: stderr holds one line besides progress and the device, matching PATTERN.
one_error() {
  [ "$(grep -vc '^track:\|^semsuper: device \|^semsuper: warning: ' "$1")" -eq 1 ] && grep -q "$2" "$1" \
    || { cat "$1"; fail "expected one error line matching '$2'"; }
}
# whole DIR: no empty file, and every PNG ends with its IEND chunk (none cut short).
whole() {
  local f
  f=$(find "$1" -type f -size 0 ! -name .semsuper.lock | head -1)
  [ -z "$f" ] || fail "an empty file under a final name: $f"
  while IFS= read -r f; do
    tail -c 8 "$f" | grep -q IEND || fail "a cut PNG under a final name: $f"
  done < <(find "$1" -name '*.png' ! -name '.*')
}
status_of() { grep -A1 '"run"' "$1/summary.json" | sed -n 's/.*"status": "\([a-z]*\)".*/\1/p'; }

# A file-size limit (no root needed): the first panel (about 200 KB) is too large. The run stops
# at that frame, writes what fits (the summary, marked failed, with the reason) and says so in
# one line; the same command without the limit tracks it again.
set +e
(trap '' XFSZ; ulimit -f 100; exec "$SEMSUPER" track "$work/data" --out "$work/f1" --render) >"$work/log" 2>"$work/err"
rc=$?; set -e
[ "$rc" -eq 1 ] || { cat "$work/log" "$work/err"; fail "file-size limit: exit $rc, expected 1"; }
one_error "$work/err" "^semsuper track: error: $work/f1/render/panel/000000.png: write failed: File too large; .*(summary.json: run status failed)"
whole "$work/f1"
[ "$(status_of "$work/f1")" = failed ] || fail "file-size limit: summary.json not marked failed"
grep -q '"reason": ".*000000.png: write failed: File too large' "$work/f1/summary.json" || fail "file-size limit: no reason in summary.json"
check_outputs "$work/log"
"$SEMSUPER" track "$work/data" --out "$work/f1" --render >"$work/log" 2>&1 || { cat "$work/log"; fail "rerun after the file-size limit"; }
grep -q "holds this run, unfinished (summary.json: run status failed, exit 1); tracking it again" "$work/log" || { cat "$work/log"; fail "rerun: not tracked again"; }
[ "$(status_of "$work/f1")" = complete ] && [ -s "$work/f1/render/panel.mp4" ] || fail "rerun: not complete"

# A full disk (a 600 KB tmpfs; root only): the renders fill it. No empty or cut file under a
# final name, one line naming the file and the OS's reason; once there is room again the same
# command tracks it again (not "holds another run's outputs").
mkdir "$work/mt"
if mount -t tmpfs -o size=600k tmpfs "$work/mt" 2>/dev/null; then
  trap 'umount "$work/mt" 2>/dev/null || true' EXIT
  set +e; "$SEMSUPER" track "$work/data" --out "$work/mt/run" --render >"$work/log" 2>"$work/err"; rc=$?; set -e
  [ "$rc" -eq 1 ] || { cat "$work/log" "$work/err"; fail "full disk: exit $rc, expected 1"; }
  one_error "$work/err" "^semsuper track: error: $work/mt/run/.*: write failed: No space left on device"
  whole "$work/mt/run"
  st=$(status_of "$work/mt/run")
  [ "$st" = failed ] || [ "$st" = running ] || fail "full disk: summary.json says '$st'"
  mount -o remount,size=20m "$work/mt"
  "$SEMSUPER" track "$work/data" --out "$work/mt/run" --render >"$work/log" 2>&1 || { cat "$work/log"; fail "rerun after the full disk"; }
  grep -q "holds this run, unfinished" "$work/log" || { cat "$work/log"; fail "full disk rerun: not tracked again"; }
  [ "$(status_of "$work/mt/run")" = complete ] && [ -s "$work/mt/run/render/panel.mp4" ] || fail "full disk rerun: not complete"
  whole "$work/mt/run"
  umount "$work/mt"; trap - EXIT
else
  echo "no tmpfs mount here (not root): the full-disk case is covered by the file-size limit only"
fi

# A --render run killed (SIGKILL: no handler runs) leaves its manifest, status running: the same
# command, with or without --render, tracks it again.
"$SEMSUPER" synth --out "$work/long" --frames 30 >/dev/null 2>&1 || fail "synth failed"
for again in "--render" ""; do
  rm -rf "$work/k1"
  "$SEMSUPER" track "$work/long" --out "$work/k1" --render >"$work/log" 2>&1 &
  pid=$!
  for _ in $(seq 1200); do [ -e "$work/k1/render/panel/000001.png" ] && break; sleep 0.05; done
  kill -KILL "$pid"; wait "$pid" 2>/dev/null || true
  [ -e "$work/k1/render/panel/000001.png" ] || fail "the killed run rendered nothing"
  [ "$(status_of "$work/k1")" = running ] || fail "killed run: summary.json does not say running"
  # shellcheck disable=SC2086
  "$SEMSUPER" track "$work/long" --out "$work/k1" $again >"$work/log" 2>&1 || { cat "$work/log"; fail "rerun ${again:-without --render} after SIGKILL"; }
  grep -q "holds this run, unfinished (summary.json: run status running, stopped after .* of 30 frames" "$work/log" \
    || { cat "$work/log"; fail "rerun ${again:-without --render} after SIGKILL: not tracked again"; }
  [ "$(status_of "$work/k1")" = complete ] || fail "rerun after SIGKILL: not complete"
  if [ -n "$again" ]; then [ -s "$work/k1/render/panel.mp4" ] || fail "rerun after SIGKILL: no video"
  else [ -e "$work/k1/render" ] && fail "rerun without --render after SIGKILL: the killed run's render/ stayed"; fi
done

# --render added to a finished run: refused with the reason (the renders need the model at every
# frame) and what to do; the finished --render run again without --render is finished.
"$SEMSUPER" track "$work/data" --out "$work/r1" >/dev/null 2>&1 || fail "track"
set +e; "$SEMSUPER" track "$work/data" --out "$work/r1" --render >"$work/log" 2>"$work/err"; rc=$?; set -e
[ "$rc" -eq 2 ] || { cat "$work/log" "$work/err"; fail "--render added to a finished run: exit $rc, expected 2"; }
grep -q "holds this run, finished, without these renders (.*not rendered; the renders draw the model as it was at every frame.*--force tracks it again with the renders" "$work/err" \
  || { cat "$work/err"; fail "--render added to a finished run: not said why"; }
[ -e "$work/r1/render" ] && fail "--render added to a finished run: rendered anyway"
"$SEMSUPER" track "$work/data" --out "$work/r1" --render --force >/dev/null 2>&1 || fail "--render --force"
"$SEMSUPER" track "$work/data" --out "$work/r1" >"$work/log" 2>&1 || { cat "$work/log"; fail "without --render after a --render run"; }
grep -q "holds this run, finished (.*rendered with --render); skipped" "$work/log" || { cat "$work/log"; fail "without --render: not skipped"; }
[ -s "$work/r1/render/panel.mp4" ] || fail "without --render: the renders went"
echo "ok"
