#!/usr/bin/env python3
"""Synthesise the tiny scene, track it from Python, score the tracks, and (when matplotlib is
installed) plot the mean error per frame, like the paper's Fig. 5.

    PYTHONPATH=build/python python3 examples/track_tiny.py [--frames N] [--out DIR]
"""
import argparse
import pathlib
import tempfile

import numpy as np

import semsuper


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=20, help="frames of the tiny preset")
    ap.add_argument("--out", type=pathlib.Path, help="folder for the data and the plot")
    args = ap.parse_args()
    out = args.out or pathlib.Path(tempfile.mkdtemp(prefix="semsuper-tiny-"))

    # 1. A synthetic deforming scene with exact ground truth (the native dataset layout).
    data = semsuper.Dataset(semsuper.synth("tiny", out=out / "data", frames=args.frames, force=True))
    print(f"{len(data)} frames of {data.camera.width}x{data.camera.height} on {semsuper.default_device().name}")

    # 2. Track it frame by frame; the ground-truth points follow the model as `semsuper track`'s do.
    tracker = semsuper.Tracker(data.camera, method="semantic-super", classes=data.classes)
    gt = data.ground_truth  # read (and checked against the dataset) once
    follower = semsuper.TrackFollower(gt)
    for frame in data:
        r = tracker.track(frame["depth"], frame["rgb"], labels=frame["labels"],
                          probabilities=frame["probabilities"], frame_id=frame["id"])
        follower.update(tracker, gt, frame["id"])
        print(f"  frame {r.frame:2d} {r.status:12s} {r.surfels:6d} surfels  {r.wall_ms['total']:6.1f} ms")

    # 3. Score the tracks (the figures of `semsuper eval`).
    e = semsuper.evaluate(gt, follower.predicted)
    still = semsuper.evaluate(gt, follower.no_motion)
    print(f"reprojection error {e['all']['mean']:.2f} ({e['all']['std']:.2f}) px over "
          f"{e['all']['count']} entries; standing still {still['all']['mean']:.2f} px")

    # 4. The per-frame error, if matplotlib is there.
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not installed: no plot")
        return
    pf, sf = e["per_frame"], still["per_frame"]
    ok = pf["points"] > 0
    plt.plot(pf["frame"][ok], pf["error"][ok], "o-", label="semantic-super")
    plt.plot(sf["frame"][ok], sf["error"][ok], "s--", label="no motion")
    plt.xlabel("frame")
    plt.ylabel("mean reprojection error (px)")
    plt.legend()
    plt.savefig(out / "per_frame.png", dpi=100)
    print(f"plot: {out / 'per_frame.png'}")


if __name__ == "__main__":
    main()
