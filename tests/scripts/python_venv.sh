# The Python module installs into a virtual environment (docs/python.md, "Build, import,
# install"; docs/building.md): a venv of the interpreter the build is for, `cmake --install
# --component python --prefix VENV` from the build tree (no network), then the venv's python
# imports it from outside the source tree and tracks three frames of a synthetic scene. A venv of another Python version is
# refused at install time with the configure line that fixes it.
source "$(dirname "$0")/common.sh"
if ! grep -q "^SEMSUPER_PYTHON:BOOL=ON" "$BINARY_DIR/CMakeCache.txt"; then
  [ "${CI:-}" = "true" ] && fail "CI=true and no Python module in $BINARY_DIR"
  echo "SKIPPED: the build has no Python module"; exit 77
fi
skip_without_device
python=$(sed -n 's/^_Python3_EXECUTABLE:INTERNAL=//p' "$BINARY_DIR/CMakeCache.txt")
work=$(scratch)
"$python" -m venv --system-site-packages --without-pip "$work/venv" || fail "$python -m venv failed"
cmake --install "$BINARY_DIR" --component python --prefix "$work/venv" >"$work/log" 2>&1 \
  || { cat "$work/log"; fail "cmake --install --component python into the venv failed"; }
site=$("$work/venv/bin/python" -c "import sysconfig; print(sysconfig.get_path('platlib'))")
[ -f "$site/semsuper/__init__.pyi" ] || { cat "$work/log"; fail "semsuper not installed in $site"; }
ls "$site"/semsuper/_semsuper*.so >/dev/null || fail "the extension is not in $site/semsuper"
[ -f "$site/semsuper/segmentation/train.py" ] || fail "semsuper.segmentation not installed"
[ ! -e "$work/venv/bin/semsuper" ] || fail "--component python installed the executable too"
out=$(cd "$work" && env -u PYTHONPATH "$work/venv/bin/python" - "$site" <<'EOF'
import sys
import semsuper
assert semsuper.__file__.startswith(sys.argv[1]), semsuper.__file__
scene = semsuper.synth("tiny", frames=3)
tracker = semsuper.Tracker(scene["camera"], classes=scene["classes"])
for f in scene["frames"]:
    r = tracker.track(f["depth"], f["rgb"], labels=f["labels"], probabilities=f["probabilities"])
print("tracked", r.frame, r.status, r.surfels)
EOF
) || fail "the venv's python could not import and track"
echo "$out"
echo "$out" | grep -Eq "^tracked 2 tracked [1-9][0-9]*$" || fail "unexpected tracking output: $out"
# A venv of another Python: refused, naming the interpreter to configure with.
mkdir "$work/other"
echo "version = 3.2.1" >"$work/other/pyvenv.cfg"
if cmake --install "$BINARY_DIR" --component python --prefix "$work/other" >"$work/log" 2>&1; then
  fail "a venv of Python 3.2 was accepted"
fi
grep -q "Python3_EXECUTABLE=$work/other/bin/python" "$work/log" || { cat "$work/log"; fail "no fix named"; }
rm -rf "$work"
echo "ok"
