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
    read_tracks,
    render,
    synth,
    synth_presets,
    write_camera,
    write_tracks,
)


def _iter_dataset(self: Dataset) -> Iterator[Dict[str, Any]]:
    for i in range(len(self)):
        yield self[i]


Dataset.__iter__ = _iter_dataset  # type: ignore[assignment]


def track_frames(tracker: Tracker, frames, ground_truth=None) -> Dict[str, Any]:
    """Tracks `frames` (dicts as Dataset gives them) one by one with `tracker`, and follows the
    ground-truth points the way ``semsuper track`` writes tracks.json (TrackFollower).

    Returns {"results": [FrameResult], "predicted": tracks or None, "no_motion": tracks or None}.
    """
    follower = TrackFollower(ground_truth) if ground_truth is not None else None
    results: List[FrameResult] = []
    for f in frames:
        r = tracker.track(f["depth"], f["rgb"], labels=f.get("labels"),
                          probabilities=f.get("probabilities"), mask=f.get("mask"),
                          frame_id=f["id"])
        results.append(r)
        if follower is not None:
            follower.update(tracker, ground_truth, f["id"])
    return {
        "results": results,
        "predicted": follower.predicted if follower is not None else None,
        "no_motion": follower.no_motion if follower is not None else None,
    }


def track_dataset(dataset, method: str = "semantic-super", config: Optional[str] = None,
                  params: Optional[Dict[str, Any]] = None, device: Optional[Device] = None,
                  frames: Optional[int] = None) -> Dict[str, Any]:
    """Tracks a dataset (a Dataset or a folder) as ``semsuper track DATA`` does, with the same
    parameters by the same names. `frames`: only the first N frames.

    Returns track_frames' dict with "tracker" (the Tracker, for surfels() and render()) added.
    """
    if isinstance(dataset, (str, _os.PathLike)):
        dataset = Dataset(dataset)
    tracker = Tracker(dataset.camera, method=method, config=config, params=params,
                      device=device, classes=dataset.classes)
    n = len(dataset) if frames is None else min(frames, len(dataset))
    out = track_frames(tracker, (dataset[i] for i in range(n)), dataset.ground_truth)
    out["tracker"] = tracker
    return out
