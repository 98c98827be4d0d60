# run_dataset runs `semsuper track` from Python through the same pipeline code: the same tracks
# and summary figures, the tool stage, unreadable frames reported and skipped, --cycle.
import json
import shutil

import numpy as np

import semsuper


def test_same_run_as_the_command_line(cli_run, tiny, device, tmp_path):
    run = semsuper.run_dataset(tiny, params={"solver.arap_weight": 5}, device=device,
                               summary=tmp_path / "summary.json")
    assert run["status"] == "complete"
    cli = semsuper.read_tracks(cli_run / "tracks.json")
    assert np.array_equal(run["predicted"]["xy"], cli["xy"])
    semsuper.write_tracks(tmp_path / "tracks.json", run["predicted"])
    assert (tmp_path / "tracks.json").read_bytes() == (cli_run / "tracks.json").read_bytes()
    ours = json.loads((tmp_path / "summary.json").read_text())
    theirs = json.loads((cli_run / "summary.json").read_text())
    assert ours["reprojection_error_px"] == theirs["reprojection_error_px"]
    assert [f["status"] for f in ours["per_frame"]] == [f["status"] for f in theirs["per_frame"]]
    assert [r.status for r in run["results"]] == [f["status"] for f in theirs["per_frame"]]
    assert abs(run["error"]["mean"] - theirs["reprojection_error_px"]["mean"]) < 1e-9
    # tiny has kinematics/: the tool was filtered on every frame, as tools.json says.
    tools = json.loads((cli_run / "tools.json").read_text())
    assert len(run["tool_tips"]) == len(tools["frames"]) == 6


def test_unreadable_frame_is_reported_and_skipped(tiny, device, tmp_path):
    data = tmp_path / "data"
    shutil.copytree(tiny, data)
    rgb = sorted((data / "rgb").iterdir())[2]
    rgb.write_bytes(rgb.read_bytes()[:100])  # truncated
    run = semsuper.run_dataset(data, device=device, frames=4)
    statuses = [r.status for r in run["results"]]
    assert statuses[2] == "unreadable" and statuses.count("tracked") == 2, statuses
    assert rgb.name in run["results"][2].unreadable
    assert run["status"] == "complete"
    strict = semsuper.run_dataset(data, device=device, frames=4, strict=True)
    assert strict["status"] == "partial" and len(strict["results"]) == 3


def test_cycle(tiny, device):
    run = semsuper.run_dataset(tiny, device=device, frames=4, cycle=True)
    cy = run["cycle"]
    assert cy["error_px"]["count"] > 0 and 0 <= cy["error_px"]["mean"] < 5


def test_a_stereo_folder_is_tracked_on_stereo_depth(device, tmp_path):
    # A folder with right images and no depth maps: opened as `track` opens it, depth by SGBM.
    from conftest import run_cli
    data = tmp_path / "stereo"
    run_cli("synth", "--out", data, "--frames", "3", "--stereo-baseline-mm", "5")
    shutil.rmtree(data / "depth")
    run = semsuper.run_dataset(data, device=device)
    assert [r.status for r in run["results"]] == ["initialised", "tracked", "tracked"]
    assert run["results"][0].surfels > 1000
    cli = tmp_path / "cli"
    run_cli("track", data, "--out", cli)
    semsuper.write_tracks(tmp_path / "tracks.json", run["predicted"])
    assert (tmp_path / "tracks.json").read_bytes() == (cli / "tracks.json").read_bytes()
