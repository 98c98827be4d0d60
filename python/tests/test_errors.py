# Every bad argument raises ValueError (OSError for files, NoDeviceError without a device) with
# a message naming the argument; parameter errors read as the command line's.
import json
import os
import subprocess
import sys

import numpy as np
import pytest

import semsuper
from conftest import run_cli


def cli_error(tiny, tmp_path, *args):
    """The library's part of the command line's error line."""
    p = run_cli("track", tiny, "--out", tmp_path / "o", *args, check=False)
    assert p.returncode in (1, 2), p.stderr
    line = p.stderr.strip().splitlines()[-1]
    return line


@pytest.mark.parametrize("params, fragment", [
    ({"solver.arap_wieght": 3}, "unknown parameter 'solver.arap_wieght'"),
    ({"solver.arap_weight": "abc"}, "solver.arap_weight: 'abc' is not a number"),
    ({"solver.arap_weight": -5}, "solver weights must be finite and >= 0"),
    ({"solver.damping": "wobbly"}, "solver.damping: 'wobbly' is not"),
    ({"fuse": 3}, "fuse: "),
])
def test_bad_params_read_as_the_cli(params, fragment, tiny, tmp_path, device):
    cam = semsuper.read_camera(tiny / "camera.json")
    with pytest.raises(ValueError) as e:
        semsuper.Tracker(cam, params=params, device=device)
    message = str(e.value)
    assert fragment in message and message.startswith("params")
    (key, value), = params.items()
    text = str(value).lower() if isinstance(value, bool) else str(value)
    line = cli_error(tiny, tmp_path, "--set", f"{key}={text}")
    # "semsuper track: --set: MESSAGE (see ...)" vs "params: MESSAGE"
    library = message.split(" ", 1)[1] if message.startswith("params ") else message.split(": ", 1)[1]
    assert library in line, f"{message!r} vs {line!r}"


def test_bad_method_and_config(tiny, tmp_path, device):
    cam = semsuper.read_camera(tiny / "camera.json")
    with pytest.raises(ValueError, match="^method: ") as e:
        semsuper.Tracker(cam, method="nope", device=device)
    assert str(e.value).split(": ", 1)[1] in cli_error(tiny, tmp_path, "--method", "nope")
    bad = tmp_path / "bad.yaml"
    bad.write_text("solver:\n  arap_wieght: 3\n")
    with pytest.raises(ValueError, match=r"bad.yaml: line 2: unknown parameter 'solver.arap_wieght'"):
        semsuper.Tracker(cam, config=bad, device=device)
    with pytest.raises(OSError, match="missing.yaml"):
        semsuper.Tracker(cam, config=tmp_path / "missing.yaml", device=device)


@pytest.fixture(scope="module")
def frame_and_tracker(tiny, device):
    data = semsuper.Dataset(tiny)
    tr = semsuper.Tracker(data.camera, classes=data.classes, device=device)
    return data[0], tr


@pytest.mark.parametrize("change, argument, fragment", [
    ({"depth": lambda f: f["depth"].astype(np.float64)}, "depth", "float32"),
    ({"depth": lambda f: f["depth"][:-1]}, "depth", "(120, 160)"),
    ({"depth": lambda f: "not an array"}, "depth", "numpy array"),
    ({"rgb": lambda f: f["rgb"][..., :2]}, "rgb", "(120, 160, 3)"),
    ({"rgb": lambda f: f["rgb"].astype(np.float16)}, "rgb", "uint8 or float32"),
    ({"labels": lambda f: f["labels"].astype(np.int32)}, "labels", "uint8 or uint16"),
    ({"labels": lambda f: f["labels"] + 9}, "labels", "class 12 does not exist"),
    ({"probabilities": lambda f: f["probabilities"][:, :-1]}, "probabilities", "(C, 120, 160)"),
    ({"probabilities": lambda f: np.ones((9, 120, 160), np.float32)}, "probabilities", "9 classes"),
    ({"mask": lambda f: np.zeros((120, 160), np.float32)}, "mask", "bool or uint8"),
])
def test_bad_frame_arrays(change, argument, fragment, frame_and_tracker):
    frame, tr = frame_and_tracker
    args = {k: frame[k] for k in ("depth", "rgb", "labels", "probabilities")}
    for k, f in change.items():
        args[k] = f(frame)
    with pytest.raises(ValueError) as e:
        tr.track(**args)
    assert str(e.value).startswith(argument + ": ") and fragment in str(e.value), str(e.value)
    assert tr.frame_count == 0  # nothing was tracked


def test_bad_other_arguments(frame_and_tracker, tiny, tmp_path):
    _, tr = frame_and_tracker
    with pytest.raises(ValueError, match="^points_xy: "):
        tr.bind(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="^ids: "):
        tr.project(np.zeros(3, np.float32))
    with pytest.raises(ValueError, match="^Camera: "):
        semsuper.Camera(0, 100, 80, 60, 160, 120)
    with pytest.raises(OSError, match="no-such-folder"):
        semsuper.Dataset(tmp_path / "no-such-folder")
    with pytest.raises(ValueError, match="^layout: unknown layout 'bogus'"):
        semsuper.Dataset(tiny, layout="bogus")
    with pytest.raises(OSError, match="nope.json"):
        semsuper.read_camera(tmp_path / "nope.json")
    with pytest.raises(ValueError, match="^preset: "):
        semsuper.synth("huge")
    with pytest.raises(ValueError, match="^segmentation: "):
        semsuper.synth("tiny", segmentation="blurry")
    with pytest.raises(ValueError, match="^out: .*not empty"):
        semsuper.synth("tiny", out=tiny, frames=1)
    gt = semsuper.read_tracks(tiny / "tracks.json")
    with pytest.raises(ValueError, match="^points: 999 "):
        semsuper.evaluate(gt, gt, points=[999])
    with pytest.raises(ValueError, match="^pred: "):
        semsuper.evaluate(gt, 42)
    with pytest.raises(ValueError, match="^pred: tracks need"):
        semsuper.evaluate(gt, {"frame_ids": gt["frame_ids"], "xy": gt["xy"][:, :, :1],
                               "visible": gt["visible"]})
    with pytest.raises(ValueError, match="^pose: "):
        semsuper.render(tr, tr.camera, pose=np.eye(3))
    with pytest.raises(ValueError, match="^surfels: "):
        semsuper.render({"positions": np.zeros((2, 3))}, tr.camera)
    with pytest.raises(ValueError, match="^left: "):
        semsuper.depth_from_stereo(np.zeros((4, 4), np.float64), np.zeros((4, 4)), tr.camera)
    with pytest.raises(ValueError, match="^right: "):
        semsuper.depth_from_stereo(np.zeros((4, 4), np.float32), np.zeros((4, 5), np.float32),
                                   tr.camera)


def test_bind_before_any_frame_says_so(tiny, device):
    # Not a complaint about max_distance_m (the scene scale is unknown before a frame).
    tr = semsuper.Tracker(semsuper.Dataset(tiny).camera, device=device)
    with pytest.raises(RuntimeError, match="no frame tracked yet.*call track\\(\\) first"):
        tr.bind(np.zeros((2, 2), np.float32))


def test_a_buffer_the_device_refuses_explains_itself(device):
    # A 40000 x 40000 camera: its per-pixel buffers exceed any device's memory; the error names
    # the size asked for and the device's limits, not a bare VkResult.
    cam = semsuper.Camera(30000.0, 30000.0, 20000.0, 20000.0, 40000, 40000)
    with pytest.raises(RuntimeError, match=r"for a buffer of \d+ MiB \(device .*largest memory "
                                           r"heap \d+ MiB, storage buffers up to \d+ MiB"):
        semsuper.Tracker(cam, device=device)


def test_no_device_is_one_clear_exception(tmp_path):
    env = dict(os.environ, VK_ICD_FILENAMES="/nonexistent/icd.json",
               VK_DRIVER_FILES="/nonexistent/icd.json")
    code = ("import semsuper\n"
            "try:\n    semsuper.Device()\n"
            "except semsuper.NoDeviceError as e:\n"
            "    assert isinstance(e, RuntimeError); print('NoDeviceError:', e)\n")
    p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    message = p.stdout.strip().split("NoDeviceError: ", 1)[1]
    assert "no usable Vulkan device" in message and "mesa-vulkan-drivers" in message
    cli = subprocess.run([os.environ["SEMSUPER"], "info"], env=env, capture_output=True, text=True)
    assert cli.returncode == 3 and cli.stderr.strip() == "semsuper: " + message
