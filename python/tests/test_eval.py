# semsuper.evaluate gives the figures of `semsuper eval`.
import csv
import json
import math

import semsuper
from conftest import run_cli


def close(a, b):
    return (a is None and b is None) or math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-12)


def check_same(py, summary, per_frame_csv):
    s = summary["predictions"][0]
    for part in ("all", "near_boundary"):
        for k in ("mean", "std"):
            assert close(py[part][k], s[part][k]), (part, k, py[part][k], s[part][k])
        assert py[part]["count"] == s[part]["count"]
    assert py["missing"] == s["missing"]
    assert py["points_without_prediction"] == s["points_without_prediction"]
    assert py["rule"] == summary["rule"]
    rows = list(csv.DictReader(per_frame_csv.open()))
    assert len(rows) == len(py["per_frame"]["frame"])
    name = [k for k in rows[0] if k not in ("frame", "points")][0]
    for row, f, n, e in zip(rows, *(py["per_frame"][k] for k in ("frame", "points", "error"))):
        assert int(row["frame"]) == f and int(row["points"]) == n
        if n:
            assert row[name] == f"{e:.4f}"
        else:
            assert row[name] == "" and math.isnan(e)


def test_evaluate_equals_cli(tiny, cli_run, tmp_path):
    gt, pred = tiny / "tracks.json", cli_run / "tracks.json"
    run_cli("eval", gt, pred, "--out", tmp_path / "e1")
    py = semsuper.evaluate(gt, pred)
    check_same(py, json.loads((tmp_path / "e1" / "summary.json").read_text()),
               tmp_path / "e1" / "per_frame.csv")
    assert py["all"]["count"] > 0
    # Arrays in, the other rules.
    run_cli("eval", gt, pred, "--out", tmp_path / "e2", "--include-first-frame", "--points", "3,7,12")
    py = semsuper.evaluate(semsuper.read_tracks(gt), semsuper.read_tracks(pred),
                           include_first_frame=True, points=[3, 7, 12])
    check_same(py, json.loads((tmp_path / "e2" / "summary.json").read_text()),
               tmp_path / "e2" / "per_frame.csv")
    assert py["near_boundary"]["count"] > 0
