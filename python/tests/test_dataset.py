# Dataset reads the native layout (written by semsuper.synth) and the Python-SuPer layout (the
# checked-in tests/data/python_super_mini); frames as arrays, camera, classes, ground truth.
import math

import numpy as np
import pytest

import semsuper
from conftest import TEST_DATA


def test_native_layout(tiny):
    data = semsuper.Dataset(tiny)
    assert data.layout == "native" and len(data) == 6 and data.has_depth
    assert data.camera == semsuper.read_camera(tiny / "camera.json")
    assert (data.camera.width, data.camera.height) == (160, 120)
    assert [c["name"] for c in data.classes] == ["background", "upper_tissue", "lower_tissue", "tool"] \
        or len(data.classes) == 4
    assert data.classes[3]["role"] == "tool"
    frames = list(data)
    assert [f["id"] for f in frames] == data.frame_ids == list(range(6))
    f = frames[2]
    assert f["rgb"].shape == (120, 160, 3) and f["rgb"].dtype == np.float32
    assert f["depth"].shape == (120, 160) and f["depth"].dtype == np.float32
    assert f["labels"].dtype == np.uint8 and f["labels"].max() <= 3
    assert f["probabilities"].shape == (4, 120, 160)
    np.testing.assert_allclose(f["probabilities"].sum(axis=0), 1, atol=1e-3)
    np.testing.assert_array_equal(f["labels"], f["probabilities"].argmax(axis=0))
    assert 0.05 < np.median(f["depth"][f["depth"] > 0]) < 0.2
    gt = data.ground_truth
    ref = semsuper.read_tracks(tiny / "tracks.json")
    for k in ref:
        np.testing.assert_array_equal(gt[k], ref[k], err_msg=k)
    assert gt["xy"].shape == (6, 60, 2) and gt["boundary_distance_px"].shape == (60,)
    assert np.isfinite(gt["xyz"][gt["visible"]]).all()
    assert data[-1]["id"] == 5


def test_python_super_layout():
    data = semsuper.Dataset(TEST_DATA / "python_super_mini")
    assert data.layout == "python-super" and len(data) == 3
    assert data.camera.width == 16 and data.camera.height == 12
    f = data[1]
    assert f["id"] == 1 and f["right"].shape == (12, 16, 3)
    # Monodepth2 disparity -> metres: 0.05 / (1/80 + (1/0.1 - 1/80) * 0.021).
    expected = 0.05 / (1 / 80 + (10 - 1 / 80) * 0.021)
    assert math.isclose(f["depth"].flat[20], expected, rel_tol=1e-5)
    assert f["probabilities"].shape == (3, 12, 16)
    assert f["labels"][6, 2] == 0 and f["labels"][6, 12] == 1 and f["labels"][1, 3] == 2
    assert f["mask"][1, 3] == 1 and f["mask"][6, 3] == 0
    assert [c["name"] for c in data.classes][:2] == ["beef", "chicken"]
    # The published tracks: read as they are; as the dataset's ground truth they are checked
    # against it (this one labels frames the mini dataset does not have).
    gt = semsuper.read_tracks(data.tracks_file)
    assert gt["xy"].shape == (3, gt["point_ids"].shape[0], 2) and 10 in gt["frame_ids"]
    with pytest.raises(OSError, match="gt_tracks.npy: frame 10 is not a frame of the dataset"):
        data.ground_truth


def test_in_memory_synth():
    scene = semsuper.synth("tiny", frames=2, segmentation="clean")
    assert len(scene["frames"]) == 2 and scene["camera"].width == 160
    f = scene["frames"][1]
    assert f["true_depth"].shape == (120, 160) and f["true_labels"].dtype == np.uint8
    assert scene["ground_truth"]["xy"].shape == (2, 60, 2)


def test_depth_from_stereo():
    data = semsuper.Dataset(TEST_DATA / "python_super_mini")
    f = data[0]
    c = data.camera
    cam = semsuper.Camera(c.fx, c.fy, c.cx, c.cy, c.width, c.height, baseline_m=0.005)
    out = semsuper.depth_from_stereo(f["rgb"], f["right"], cam, num_disparities=16, block_size=3)
    assert out["depth"].shape == out["disparity"].shape == (12, 16)
    d, z = out["disparity"], out["depth"]
    assert np.all(d >= 0) and np.all((z > 0) == (d > 0))
    valid = d > 0
    np.testing.assert_allclose(z[valid], c.fx * 0.005 / d[valid], rtol=1e-4)
    with pytest.raises(OSError, match="baseline"):
        semsuper.depth_from_stereo(f["rgb"], f["right"], c)
