"""``fauna-nb batch``: shards of a plain job array, --collect, exit codes."""

from __future__ import annotations

import json

import pandas as pd

from fauna_nb.batch import read_manifest
from fauna_nb.cli import main


def _subset(cohort, n):
    lines = (cohort / "manifest.csv").read_text().splitlines()
    path = cohort / "small.csv"
    path.write_text("\n".join(lines[: n + 1]) + "\n")
    return path


def test_shards_then_collect(cohort, tmp_path, capsys):
    manifest = _subset(cohort, 4)
    out = tmp_path / "out"
    ids = [it.id for it in read_manifest(manifest)]
    assert main(["batch", str(manifest), "--out", str(out), "--shard", "0/2", "--quiet"]) == 0
    assert sorted(p.name for p in (out / "items").iterdir()) == sorted(ids[0::2])
    assert not (out / "cohort.parquet").exists()
    summary = json.loads((out / "batch_summary.shard-0-of-2.json").read_text())
    assert [r["id"] for r in summary["items"]] == ids[0::2]
    # before the second shard, --collect reports what is missing
    assert main(["batch", str(manifest), "--out", str(out), "--collect"]) == 1
    assert str(ids[1]) in capsys.readouterr().out
    assert main(["batch", str(manifest), "--out", str(out), "--shard", "1/2", "--quiet"]) == 0
    assert main(["batch", str(manifest), "--out", str(out), "--collect"]) == 0
    cohort_table = pd.read_parquet(out / "cohort.parquet")
    assert sorted(cohort_table["item"].unique()) == sorted(ids)
    assert {"limb", "stride", "duty_factor", "stride_length", "gait", "horse"} <= set(
        cohort_table.columns)
    # a plain rerun in-process finds everything current
    assert main(["batch", str(manifest), "--out", str(out), "--no-dask"]) == 0
    assert "0 done, 4 skipped" in capsys.readouterr().out


def test_failed_item_gives_exit_status_1(cohort, tmp_path, capsys):
    manifest = _subset(cohort, 1)
    text = manifest.read_text().splitlines()
    bad = text[1].replace("_keypoints.csv", "_model.bvh", 1)  # a BVH is no keypoint file
    manifest.write_text("\n".join([text[0], text[1], bad.replace(text[1].split(",")[0],
                                                                   "bad", 1)]) + "\n")
    code = main(["batch", str(manifest), "--out", str(tmp_path / "o"), "--no-dask",
                 "--retries", "0"])
    err = capsys.readouterr().err
    assert code == 1 and "FAILED bad (" in err and "small.csv, line 3, 1 attempts)" in err


def test_bad_manifest_gives_exit_status_2(tmp_path, capsys):
    m = tmp_path / "m.csv"
    m.write_text("project,method\nnone.fauna,slow\n")
    assert main(["batch", str(m), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "m.csv, line 2, column 'project'" in err and "column 'method'" in err
    assert main(["batch", str(m), "--out", str(tmp_path / "o"), "--shard", "2/2"]) == 2
