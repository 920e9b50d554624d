"""The headless quickstart (``fauna-nb demo``) on the first frames of the bundled clip."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

import fauna_nb
from fauna_nb.demo import annotations_path, build_skeleton, load_annotations, run_demo

N = 6


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    return out, run_demo(out, n_frames=N, progress=False)


def test_outputs_exist_and_are_readable(demo):
    out, s = demo
    for key, name in [("motion_csv", "motion.csv"), ("motion_png", "motion.png"),
                      ("project", "project.fauna"), ("bvh", "motion.bvh")]:
        assert s[key] == str(out / name)
        assert (out / name).stat().st_size > 0, name
    df = pd.read_csv(out / "motion.csv", header=[0, 1, 2], index_col=0)
    assert len(df) == N
    assert ("RF_carpus", "angle", "flexion") in df.columns
    assert np.all(np.isfinite(df[("root", "translation", "x")].to_numpy()))
    assert (out / "motion.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    skeleton, motion = fauna_nb.read_bvh(out / "motion.bvh")
    assert motion.n_frames == N


def test_project_reloads_with_the_pulled_motion(demo):
    out, s = demo
    p = fauna_nb.Project.load(out / "project.fauna")
    assert set(p.tracks) == set(load_annotations()["contours"])
    assert set(p.anchors) == set(p.tracks)
    assert p.keyframe_frames() == [0]
    assert p.motion is not None
    # the pull did something: the motion differs from the key-frame interpolation
    init = p.initial_motion()
    moved = np.abs(p.motion.rotations[1:N] - init.rotations[1:N]).max()
    shifted = np.abs(p.motion.root_translation[1:N] - init.root_translation[1:N]).max()
    assert moved > 1e-3 or shifted > 1e-3
    # frames beyond the demo's range were not pulled
    assert np.array_equal(p.motion.rotations[N:], init.rotations[N:])


def test_pull_reduces_the_residual(demo):
    _, s = demo
    assert s["n_frames"] == N and s["method"] == "torque"
    for key in ("residual_px", "residual_before_px", "residual_max_px", "fit_residual_px"):
        assert np.isfinite(s[key]), key
    assert s["residual_px"] < s["residual_before_px"]
    assert s["residual_px"] < 10.0
    assert 150 < s["camera_scale"] < 350  # a 15-hand horse about 2/3 of the frame long
    assert s["seconds"] < 120


def test_demo_writes_the_contact_sheets(demo):
    out, s = demo
    for key, name in (("stride_png", "stride.png"), ("overlay_png", "overlay.png")):
        assert s[key] == str(out / name)
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert (out / name).stat().st_size > 50_000  # frames, not an empty canvas


def test_first_stride_lands_on_the_annotated_landmarks(demo):
    # truth: the by-eye Horse-10 annotations of all 15 distinct poses (fauna_nb.data)
    _, s = demo
    st = s["stride"]
    assert len(st["landmark_px"]) == 15
    assert st["key_frames"] == [0, 10, 20, 29]
    assert st["key_mean_px"] < 18.0  # measured ~13 px (by-eye labels, blurred frames)
    assert st["mean_px"] < 40.0  # interpolated between key frames: measured ~31 px
    # every hoof has its touchdown and lift-off near the annotated ones
    assert set(st["event_error"]) == {"LF", "RF", "LH", "RH"}
    assert max(st["event_error"].values()) <= 3


def test_first_stride_has_a_stride_table_for_every_hoof(demo):
    out, s = demo
    table = pd.read_csv(out / "stride.csv", index_col=[0, 1])
    assert set(table.index.get_level_values("limb")) == {"LF", "RF", "LH", "RH"}
    assert s["stride"]["n_strides"] == len(table) >= 4
    assert np.all((table["duty_factor"] > 0) & (table["duty_factor"] < 1))
    assert np.all(table["stride_length"] > 0)
    # anatomical flexion of the fetlock reaches hyperextension (negative) in stance
    assert min(s["stride"]["ranges"][f"{leg}_fetlock"][0] for leg in ("LF", "RF")) < -30


def test_lsq_method_runs(tmp_path):
    s = run_demo(tmp_path, n_frames=3, method="lsq", progress=False, stride=False)
    assert s["method"] == "lsq"
    assert s["residual_px"] < s["residual_before_px"]


@pytest.mark.parametrize(
    "kwargs, err",
    [({"n_frames": 1}, ValueError), ({"n_frames": 10**6}, ValueError),
     ({"n_frames": 2.5}, TypeError), ({"method": "magic"}, ValueError)],
)
def test_bad_arguments(tmp_path, kwargs, err):
    with pytest.raises(err):
        run_demo(tmp_path, progress=False, **kwargs)


def test_annotations_are_consistent():
    doc = json.loads(annotations_path().read_text())
    sk = build_skeleton(doc["model"])
    landmarks = sk.metadata["landmarks"]
    for name, xy in doc["landmarks"].items():
        assert name in landmarks or name in sk, name
        assert 0 <= xy[0] < doc["image_size"][0] and 0 <= xy[1] < doc["image_size"][1]
    assert set(doc["camera_landmarks"]) <= set(doc["landmarks"])
    for name, c in doc["contours"].items():
        pts = np.asarray(c["points"])
        assert pts.ndim == 2 and pts.shape[1] == 2 and len(pts) >= 3, name
        assert c["anchor"].split(":")[0] in ("segment", "segments", "supersegment"), name


def test_load_annotations_rejects_other_files(tmp_path):
    bad = tmp_path / "other.json"
    bad.write_text(json.dumps({"format": "something else"}))
    with pytest.raises(ValueError, match="not a fauna_nb annotation file"):
        load_annotations(bad)
    partial = tmp_path / "partial.json"
    partial.write_text(json.dumps({"format": "fauna_nb.annotations", "landmarks": {}}))
    with pytest.raises(ValueError, match="lacks"):
        load_annotations(partial)


def test_stored_contours_are_the_recorded_silhouette_seeds():
    from fauna_nb.contours.seed import silhouette_edge

    doc = load_annotations()
    frame = fauna_nb.data.race_horse()[doc["frame"]]
    for name, c in doc["contours"].items():
        seed = {k: v for k, v in c["seed"].items() if k != "function"}
        pts = silhouette_edge(frame, **seed)
        assert np.abs(pts - np.asarray(c["points"])).max() < 0.5, name
