# examples/track_tiny.py runs (without matplotlib where it is not installed).
import os
import subprocess
import sys

from conftest import SOURCE_DIR


def test_track_tiny_example(tmp_path, device):
    p = subprocess.run([sys.executable, str(SOURCE_DIR / "examples" / "track_tiny.py"),
                        "--frames", "4", "--out", str(tmp_path)],
                       capture_output=True, text=True, env=dict(os.environ))
    assert p.returncode == 0, p.stdout + p.stderr
    assert "reprojection error" in p.stdout
    assert p.stdout.count(" tracked ") == 3
    assert (tmp_path / "data" / "tracks.json").exists()
