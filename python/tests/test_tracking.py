# Tracking from Python gives what `semsuper track` gives, bit for bit.
import json

import numpy as np

import semsuper


def test_same_tracks_as_the_command_line(cli_run, py_run, tmp_path):
    cli = semsuper.read_tracks(cli_run / "tracks.json")
    py = py_run["predicted"]
    for key in ("frame_ids", "point_ids", "visible"):
        np.testing.assert_array_equal(py[key], cli[key], err_msg=key)
    assert py["xy"].dtype == np.float32
    assert np.array_equal(py["xy"], cli["xy"]), "predicted positions differ"
    assert py["visible"].sum() > 0
    # Written by the same writer, the files are identical.
    semsuper.write_tracks(tmp_path / "tracks.json", py)
    assert (tmp_path / "tracks.json").read_bytes() == (cli_run / "tracks.json").read_bytes()


def test_frame_results_are_summary_entries(cli_run, py_run):
    summary = json.loads((cli_run / "summary.json").read_text())
    entries = summary["per_frame"]
    results = py_run["results"]
    assert len(results) == len(entries) == 6
    assert results[0].status == "initialised" and results[1].status == "tracked"
    for r, e in zip(results, entries):
        d = r.as_dict()
        assert set(d) - {"trace"} == set(e), "the fields differ from summary.json's"
        for k in e:
            if k not in ("wall_ms", "gpu_ms"):  # timings differ from run to run
                assert d[k] == e[k], f"frame {e['frame']}: {k}"
        assert getattr(r, "surfels") == e["surfels"]
        assert set(r.wall_ms) == set(e["wall_ms"])
    assert len(results[1].trace) == results[1].solves


def test_parameters_as_the_command_line(cli_run, py_run):
    tracker = py_run["tracker"]
    assert tracker.params["solver.arap_weight"] == 5.0
    saved = json.loads((cli_run / "config.json").read_text())
    assert json.loads(tracker.config_json) == saved
    defaults = semsuper.method_params("semantic-super")
    assert set(defaults) == set(semsuper.param_names())
    assert defaults["solver.arap_weight"] != 5.0


def test_model_arrays(py_run, tiny):
    tracker = py_run["tracker"]
    s = tracker.surfels()
    n = len(s["ids"])
    assert n == py_run["results"][-1].surfels > 0
    assert s["positions"].shape == (n, 3) and s["positions"].dtype == np.float32
    assert s["scores"].shape == (n, 4) and s["labels"].max() < 4
    assert np.all(np.diff(s["ids"]) > 0)
    assert np.allclose(np.linalg.norm(s["normals"], axis=1), 1, atol=1e-3)
    g = tracker.graph()
    assert g["positions"].shape[0] == py_run["results"][-1].nodes
    assert g["edges"].shape[1] == 2 and g["edges"].max() < g["positions"].shape[0]
    # bind and project: a surfel's projection binds back to it.
    xy = tracker.project(s["ids"][:50])
    assert xy.shape == (50, 2) and np.isfinite(xy).all()
    assert np.isnan(tracker.project(np.array([-1, 10**12]))).all()
    ids = tracker.bind(np.array([[80.0, 60.0], [-5.0, -5.0]]))
    assert ids.dtype == np.int64 and ids[0] >= 0 and ids[1] == -1


def test_render(py_run):
    tracker = py_run["tracker"]
    cam = tracker.camera
    images = semsuper.render(tracker, cam)
    assert images["colour"].shape == (cam.height, cam.width, 3)
    seen = images["index"] >= 0
    assert seen.mean() > 0.5
    assert np.all(images["depth"][seen] > 0) and np.all(images["depth"][~seen] == 0)
    assert set(np.unique(images["label"][seen])) <= {0, 1, 2, 3}
    # The same surfels as arrays, from an orbit camera.
    pose = semsuper.orbit_pose(cam, [0.0, 0.0, 0.12], 0.12, 30.0, 10.0)
    other = semsuper.render(tracker.surfels(), cam, pose=pose)
    assert (other["index"] >= 0).mean() > 0.2
    assert not np.array_equal(other["index"], images["index"])


def test_track_numpy_inputs(tiny, device):
    data = semsuper.Dataset(tiny)
    f = data[0]
    tr = semsuper.Tracker(data.camera, method="super", classes=data.classes, device=device)
    # uint8 colour, uint16 labels, a bool mask and a strided (non-contiguous) depth view.
    rgb8 = np.round(f["rgb"] * 255).astype(np.uint8)
    depth = np.ascontiguousarray(np.stack([f["depth"], f["depth"]], axis=-1))[..., 0]
    assert not depth.flags["C_CONTIGUOUS"]
    r = tr.track(depth, rgb8, labels=f["labels"].astype(np.uint16),
                 mask=np.zeros(f["depth"].shape, bool), frame_id=7)
    assert r.status == "initialised" and r.id == 7 and r.frame == 0
    r = tr.track(data[1]["depth"], data[1]["rgb"], probabilities=data[1]["probabilities"])
    assert r.status == "tracked" and tr.frame_count == 2


def test_gil_released_while_tracking(tiny, device):
    import threading
    import time

    data = semsuper.Dataset(tiny)
    tr = semsuper.Tracker(data.camera, device=device, classes=data.classes)
    frames = [data[i] for i in range(3)]
    ticks = []
    done = threading.Event()

    def tick():
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=tick)
    t.start()
    start = time.perf_counter()
    for f in frames:
        tr.track(f["depth"], f["rgb"], labels=f["labels"], probabilities=f["probabilities"])
    end = time.perf_counter()
    done.set()
    t.join()
    during = [x for x in ticks if start < x < end]
    assert len(during) > 5, "the other thread did not run while the tracker worked"


def test_a_point_whose_surfel_is_deleted_moves_on(tiny, device):
    # Surfels unseen for one frame are deleted and none is stable, so points lose their surfel
    # often (44 predictions frozen and invisible over these 6 frames when a lost point stayed
    # where it was). Each moves on with the surviving surfel nearest where its surfel last was.
    run = semsuper.track_dataset(tiny, params={"fusion.unseen_frames_before_delete": 1,
                                               "fusion.stable_confidence": 1e9}, device=device)
    visible = run["predicted"]["visible"]
    bound = np.maximum.accumulate(visible, axis=0)  # from the frame a point was first predicted
    assert bound[-1].sum() > 10
    assert np.array_equal(visible, bound), "a bound point lost its surfel and stayed lost"
    assert len(run["results"]) == 6 and run["results"][-1].status == "tracked"


def test_labels_only_are_one_hot_probabilities(tiny, device):
    # Labels without probabilities are one-hot scores of the class table's classes: the same
    # model, bit for bit, as one-hot probabilities of those labels (labels-only frames once got
    # a garbage score span: half the surfels, then every frame non_finite).
    data = semsuper.Dataset(tiny)
    frames = [data[i] for i in range(3)]
    runs = []
    for one_hot in (False, True):
        tr = semsuper.Tracker(data.camera, classes=data.classes, device=device)
        results, models = [], []
        for f in frames:
            kw = {"labels": f["labels"]}
            if one_hot:
                classes = np.arange(len(data.classes))[:, None, None]
                kw["probabilities"] = (classes == f["labels"][None]).astype(np.float32)
            results.append(tr.track(f["depth"], f["rgb"], **kw))
            models.append(tr.surfels())
        runs.append((results, models))
    (labels, labels_models), (probs, probs_models) = runs
    assert [r.status for r in labels] == ["initialised", "tracked", "tracked"]
    assert labels_models[0]["positions"].shape[0] > 10000
    for a, b, ma, mb in zip(labels, probs, labels_models, probs_models):
        assert a.status == b.status and a.surfels == b.surfels
        assert a.as_dict()["trace"] == b.as_dict()["trace"]
        assert ma.keys() == mb.keys()
        for k in ma:
            assert ma[k].tobytes() == mb[k].tobytes(), k
