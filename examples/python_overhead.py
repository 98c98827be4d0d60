#!/usr/bin/env python3
"""The Python path's overhead against the command line: tracks one dataset with
`semsuper track` and with semsuper.track_dataset (the same parameters), alternately, and prints
ms per frame of each: the tracker's own median frame time (summary.json's median_frame_ms; the
same code in both) and the whole run's wall clock divided by the frames (start-up, loading,
binding the tracks and writing included); and for the Python path the time per frame spent
outside the tracker (reading the frame, the binding layer, following the tracks).

    PYTHONPATH=build/python python3 examples/python_overhead.py --semsuper build/tools/semsuper \
        [--preset lab] [--frames 8] [--repeats 2]
"""
import argparse
import json
import pathlib
import statistics
import subprocess
import tempfile
import time

import semsuper


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--semsuper", required=True, help="the semsuper executable")
    ap.add_argument("--preset", default="lab")
    ap.add_argument("--frames", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args()
    work = pathlib.Path(tempfile.mkdtemp(prefix="semsuper-overhead-"))
    data = work / "data"
    semsuper.synth(args.preset, out=data, frames=args.frames)

    cli_wall, cli_tracker, py_wall, py_tracker = [], [], [], []
    load, binding, follow = [], [], []  # per frame of the Python path, ms
    for k in range(args.repeats):
        out = work / f"cli{k}"
        t0 = time.perf_counter()
        subprocess.run([args.semsuper, "track", str(data), "--out", str(out)], check=True,
                       stdout=subprocess.DEVNULL)
        cli_wall.append((time.perf_counter() - t0) * 1000 / args.frames)
        cli_tracker.append(json.loads((out / "summary.json").read_text())["median_frame_ms"])

        # The Python path: track_dataset's loop, with each step timed.
        t0 = time.perf_counter()
        dataset = semsuper.Dataset(data)
        tracker = semsuper.Tracker(dataset.camera, classes=dataset.classes)
        gt = dataset.ground_truth
        follower = semsuper.TrackFollower(gt)
        totals = []
        for i in range(len(dataset)):
            a = time.perf_counter()
            f = dataset[i]
            b = time.perf_counter()
            r = tracker.track(f["depth"], f["rgb"], labels=f["labels"],
                              probabilities=f["probabilities"], mask=f.get("mask"),
                              frame_id=f["id"])
            c = time.perf_counter()
            follower.update(tracker, gt, f["id"])
            d = time.perf_counter()
            load.append((b - a) * 1000)
            binding.append((c - b) * 1000 - r.wall_ms["total"])
            follow.append((d - c) * 1000)
            if r.status != "initialised":
                totals.append(r.wall_ms["total"])
        semsuper.write_tracks(work / f"py{k}.json", follower.predicted)
        py_wall.append((time.perf_counter() - t0) * 1000 / args.frames)
        py_tracker.append(statistics.median(totals))
        same = (work / f"py{k}.json").read_bytes() == (out / "tracks.json").read_bytes()
        print(f"run {k}: tracks {'identical' if same else 'DIFFER'}")

    def show(name, wall, tracker):
        print(f"{name:8s} wall {statistics.median(wall):8.1f} ms/frame   "
              f"tracker median frame {statistics.median(tracker):8.1f} ms")

    print(f"{args.preset}, {args.frames} frames, median of {args.repeats} runs, "
          f"{semsuper.default_device().name}:")
    show("CLI", cli_wall, cli_tracker)
    show("Python", py_wall, py_tracker)
    print(f"Python - CLI: {statistics.median(py_wall) - statistics.median(cli_wall):+.1f} ms/frame")
    print(f"Python path per frame, outside the tracker: reading the frame "
          f"{statistics.median(load):.1f} ms, track() beyond the tracker's own time "
          f"{statistics.median(binding):.2f} ms, TrackFollower.update {statistics.median(follow):.1f} ms")


if __name__ == "__main__":
    main()
