"""One item's pipeline: a project item on the bundled clip, hoof trajectories, outputs."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from fauna_nb.batch import (
    MARKER,
    OUTPUTS,
    content_digest,
    hoof_trajectories,
    read_manifest,
    run_item,
)
from fauna_nb.batch.examples import race_horse_project, write_manifest


def test_project_item_on_the_bundled_clip(tmp_path):
    proj = race_horse_project(tmp_path / "race.fauna")
    m = write_manifest(tmp_path / "m.csv", [
        {"project": "race.fauna", "id": "race", "frames": 3, "horse": "muybridge"}])
    item = read_manifest(m)[0]
    res = run_item(item, tmp_path / "out", retries=0)
    assert res["status"] == "done", res.get("errors")
    folder = tmp_path / "out" / "items" / "race"
    assert set(OUTPUTS) | {"project.fauna", MARKER} == {p.name for p in folder.iterdir()}
    report = json.loads((folder / "report.json").read_text())
    assert report["n_frames"] == 3 and report["residual"]["frames"] == 2
    assert report["residual"]["mean_px"] < 10.0
    assert set(report["timings_s"]) == {"track", "pull", "table", "gait", "write"}
    assert report["meta"] == {"horse": "muybridge"}
    from fauna_nb.io.tables import read_table
    from fauna_nb.project import Project

    df = read_table(folder / "motion.parquet")
    assert list(df.index) == [0, 1, 2]
    saved = Project.load(folder / "project.fauna")
    assert saved.motion is not None and saved.tracks["back"].has_frame(2)
    original = Project.load(proj)
    assert not original.tracks["back"].has_frame(2)  # the input project is not changed
    # project files: the digest is of their content, not of the zip's write times
    again = tmp_path / "again.fauna"
    saved.save(again)
    assert content_digest(again) == content_digest(folder / "project.fauna")
    assert content_digest(proj) != content_digest(again)


def test_project_item_errors_are_clear(tmp_path):
    race_horse_project(tmp_path / "race.fauna")
    m = write_manifest(tmp_path / "m.csv", [
        {"project": "race.fauna", "id": "late", "first_frame": 5, "frames": 3},
        {"project": "race.fauna", "id": "long", "frames": 100000}])
    late, long_ = read_manifest(m)
    assert "no key frame in the frames worked on 5..7" in run_item(late, tmp_path / "o",
                                                                   retries=0)["error"]
    assert "outside the project's video" in run_item(long_, tmp_path / "o", retries=0)["error"]


def test_hoof_trajectories_from_landmarks_or_coffin_ends():
    from fauna_nb.capture.synthetic import toy_horse
    from fauna_nb.model import Motion
    from fauna_nb.motion.table import compute_landmark_positions

    sk = toy_horse()
    rng = np.random.default_rng(0)
    m = Motion(rng.normal(0, 0.1, (5, sk.n_segments, 3)), rng.normal(0, 0.1, (5, 3)), 50.0)
    traj = hoof_trajectories(sk, m)
    assert sorted(traj) == ["LF", "LH", "RF", "RH"]
    _, toe = compute_landmark_positions(sk, m, names=["LF_toe"])
    np.testing.assert_allclose(traj["LF"], toe[:, 0], atol=1e-12)
    # without landmarks: the distal end of the coffin segment, the same point here
    import dataclasses

    bare = dataclasses.replace(sk, metadata={})
    np.testing.assert_allclose(hoof_trajectories(bare, m)["LF"], toe[:, 0], atol=1e-12)


def test_keypoint_item_outputs(cohort, tmp_path):
    item = read_manifest(cohort / "manifest.csv")[0]
    res = run_item(item, tmp_path / "out")
    assert res["status"] == "done"
    folder = tmp_path / "out" / "items" / item.id
    strides = pd.read_parquet(folder / "strides.parquet")
    assert len(strides) >= 2 and {"limb", "stride", "duty_factor"} <= set(strides.columns)
    # a trot from clean keypoints: duty factors near the gait's own (0.40-0.42)
    assert 0.25 < strides["duty_factor"].median() < 0.5
    events = pd.read_parquet(folder / "events.parquet")
    assert set(events["event"]) == {"on", "off"}
    from fauna_nb.io.bvh import read_bvh

    _, motion = read_bvh(folder / "motion.bvh")
    assert motion.n_frames == 80
    assert res["residual"]["mean_px"] < 0.05


@pytest.mark.parametrize("bad", [{"first_frame": 70, "frames": 20}, {"anchor_frame": 90}])
def test_keypoint_window_errors(cohort, tmp_path, bad):
    import dataclasses

    item = read_manifest(cohort / "manifest.csv")[0]
    item = dataclasses.replace(item, settings={**item.settings, **bad})
    res = run_item(item, tmp_path / "out", retries=0)
    assert res["status"] == "failed" and "outside" in res["error"]
