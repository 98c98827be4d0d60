"""semsuper: Semantic-SuPer tracking of deforming surgical scenes on Vulkan compute.

The C++ libraries of the ``semsuper`` command line, driven from Python with numpy arrays::

    import semsuper
    data = semsuper.Dataset(semsuper.synth("tiny", out="data"))
    run = semsuper.track_dataset(data)
    print(semsuper.evaluate(data.ground_truth, run["predicted"])["all"])

Every function and class is documented in ``__init__.pyi`` (type stubs) and docs/python.md.
"""
from __future__ import annotations

import os as _os
from typing import Any, Dict, Iterator, List, Optional

from ._semsuper import (  # noqa: F401
    Camera,
    Dataset,
    Device,
    FrameResult,
    NoDeviceError,
    SegmentationModel,
    TrackFollower,
    Tracker,
    __version__,
    camera_preset,
    default_device,
    depth_from_stereo,
    devices,
    evaluate,
    method_names,
    method_params,
    orbit_pose,
    param_help,
    param_names,
    read_camera,
    read_points,
    read_tracks,
    render,
    synth,
    synth_presets,
    write_camera,
    write_tracks,
)
from ._semsuper import run_dataset as _run_dataset


def _iter_dataset(self: Dataset) -> Iterator[Dict[str, Any]]:
    for i in range(len(self)):
        yield self[i]


Dataset.__iter__ = _iter_dataset  # type: ignore[assignment]


def points_tracks(points, frame: Optional[int] = None, first_frame: int = 0) -> Dict[str, Any]:
    """Points to follow as a tracks dict, each point at its query frame: a file or an
    "x,y;x,y" text as ``semsuper track --points`` reads them (read_points), an (N, 2) array of
    pixels (at `frame`, else `first_frame`; ids 0..N-1), or a tracks dict (each point's first
    visible entry, or its entry at `frame`)."""
    if isinstance(points, (str, _os.PathLike)):
        return read_points(_os.fspath(points), frame=frame, first_frame=first_frame)
    if isinstance(points, dict):
        import numpy as np
        xy, vis = np.asarray(points["xy"], dtype=np.float32), np.asarray(points["visible"], bool)
        ids = np.asarray(points.get("point_ids", np.arange(xy.shape[1])), dtype=np.int64)
        frames = np.asarray(points["frame_ids"], dtype=np.int64)
        picked = []
        for p in range(xy.shape[1]):
            rows = [f for f in range(len(frames)) if vis[f, p]
                    and (frame is None or frames[f] == frame)]
            if rows:
                picked.append((int(frames[rows[0]]), int(ids[p]), xy[rows[0], p]))
        return _query_tracks(picked)
    import numpy as np
    xy = np.asarray(points, dtype=np.float32)
    if xy.ndim != 2 or xy.shape[1] != 2:
        raise ValueError("points: expected an (N, 2) array of pixels, got shape %s"
                         % (xy.shape,))
    at = first_frame if frame is None else frame
    return _query_tracks([(at, p, xy[p]) for p in range(len(xy))])


def _query_tracks(picked) -> Dict[str, Any]:
    import numpy as np
    if not picked:
        raise ValueError("points: no point given")
    frames = sorted({f for f, _, _ in picked})
    order = sorted(range(len(picked)), key=lambda k: picked[k][1])
    F, P = len(frames), len(picked)
    xy = np.zeros((F, P, 2), np.float32)
    vis = np.zeros((F, P), bool)
    for col, k in enumerate(order):
        f, _, at = picked[k]
        xy[frames.index(f), col] = at
        vis[frames.index(f), col] = True
    return {"frame_ids": np.asarray(frames, np.int64), "xy": xy, "visible": vis,
            "point_ids": np.asarray([picked[k][1] for k in order], np.int64)}


def track_frames(tracker: Tracker, frames, ground_truth=None, points=None) -> Dict[str, Any]:
    """Tracks `frames` (dicts as Dataset gives them) one by one with `tracker`, and follows the
    ground-truth points the way ``semsuper track`` writes tracks.json (TrackFollower), or, given
    `points` (a tracks dict with each point at its query frame: points_tracks), those points on
    every frame as ``semsuper track --points`` does (the ground truth is then not followed).

    Returns {"results": [FrameResult], "predicted": tracks or None, "no_motion": tracks or None};
    with `points` also "unbound": the points that did not bind, with the reason.
    """
    followed = points if points is not None else ground_truth
    follower = (TrackFollower(followed, every_frame=points is not None)
                if followed is not None else None)
    results: List[FrameResult] = []
    for f in frames:
        r = tracker.track(f["depth"], f["rgb"], labels=f.get("labels"),
                          probabilities=f.get("probabilities"), mask=f.get("mask"),
                          frame_id=f["id"])
        results.append(r)
        if follower is not None:
            follower.update(tracker, followed, f["id"])
    out = {
        "results": results,
        "predicted": follower.predicted if follower is not None else None,
        "no_motion": follower.no_motion if follower is not None else None,
    }
    if points is not None:
        out["unbound"] = follower.unbound
    return out


def track_dataset(dataset, method: str = "semantic-super", config: Optional[str] = None,
                  params: Optional[Dict[str, Any]] = None, device: Optional[Device] = None,
                  frames: Optional[int] = None,
                  segmentation_model=None, points=None,
                  points_frame: Optional[int] = None) -> Dict[str, Any]:
    """Tracks a dataset (a Dataset or a folder) as ``semsuper track DATA`` does, with the same
    parameters by the same names. `frames`: only the first N frames. `segmentation_model` (a
    SegmentationModel or an .onnx path): segment every frame with it, as ``track
    --segmentation-model``. `points` (``track --points``: a file, "x,y;x,y", an (N, 2) array or
    a tracks dict; at `points_frame`, else the first frame): follow these pixels on every frame
    instead of the ground truth; "predicted" then holds them with xyz and their surfels, and
    "unbound" the points that did not bind.

    Returns track_frames' dict with "tracker" (the Tracker, for surfels() and render()) added.
    """
    if isinstance(dataset, (str, _os.PathLike)):
        dataset = Dataset(dataset)
    if isinstance(segmentation_model, (str, _os.PathLike)):
        segmentation_model = SegmentationModel(segmentation_model)
    tracker = Tracker(dataset.camera, method=method, config=config, params=params,
                      device=device, classes=dataset.classes)
    n = len(dataset) if frames is None else min(frames, len(dataset))

    def frames_in():
        for i in range(n):
            f = dataset[i]
            if segmentation_model is not None:
                f.update(segmentation_model.predict(f["rgb"], classes=dataset.classes))
            yield f

    query = None
    if points is not None:
        query = points_tracks(points, frame=points_frame,
                              first_frame=int(dataset.frame_ids[0]) if len(dataset) else 0)
    out = track_frames(tracker, frames_in(), None if query is not None else dataset.ground_truth,
                       points=query)
    out["tracker"] = tracker
    return out


def run_dataset(dataset, method: str = "semantic-super", config: Optional[str] = None,
                params: Optional[Dict[str, Any]] = None, device: Optional[Device] = None,
                frames=None, segmentation_model=None, points=None,
                points_frame: Optional[int] = None, cycle: bool = False, strict: bool = False,
                summary=None) -> Dict[str, Any]:
    """Runs ``semsuper track DATA`` from Python through the same pipeline code (a folder is
    opened as ``track`` opens it: depth by stereo matching when it has right images and no depth
    maps; a Dataset as it was opened): the tool stage
    when the dataset has kinematics/, a segmentation network (`segmentation_model`: an .onnx
    path), unreadable frames reported and skipped (`strict`: stopped at), `points` to follow
    (as track_dataset), `cycle` (``--cycle``), and summary.json written to `summary` when given.
    `frames`: N or "A:B" as ``--frames``.

    Returns {"results": [FrameResult] (status "unreadable" with "unreadable": the reason for a
    frame that could not be read), "status" (complete, partial, interrupted, failed),
    "predicted", "no_motion", "error", "no_motion_error" (ground truth), "unbound" (points),
    "cycle" (summary.json's section), "tool_tips" [(frame, x, y, z)] (kinematics)}.
    """
    if isinstance(segmentation_model, SegmentationModel):
        raise TypeError("segmentation_model: give the .onnx path (run_dataset loads it as "
                        "`semsuper track --segmentation-model` does)")
    query = None
    if points is not None:
        ids = (dataset if isinstance(dataset, Dataset) else Dataset(dataset)).frame_ids
        query = points_tracks(points, frame=points_frame, first_frame=int(ids[0]) if ids else 0)
    if not isinstance(dataset, Dataset):
        dataset = _os.fspath(dataset)  # opened as `track` opens a folder (stereo depth too)
    return _run_dataset(dataset, method=method, config=config, params=params, device=device,
                        frames=None if frames is None else str(frames),
                        segmentation_model=segmentation_model, points=query, cycle=cycle,
                        strict=strict, summary=summary)
