"""Keypoint name maps to the horse model (fauna_nb.io.keypoint_maps) and ``pull --map``."""

from __future__ import annotations

import numpy as np
import pytest

from fauna_nb.capture.camera import OrthographicCamera
from fauna_nb.io.dlc import read_dlc, write_dlc
from fauna_nb.io.keypoint_maps import (
    HORSE10,
    HORSE10_KEYPOINTS,
    SUPERANIMAL_QUADRUPED,
    SUPERANIMAL_QUADRUPED_KEYPOINTS,
    KeypointTarget,
    keypoint_map,
    keypoint_points,
    segment_map,
)
from fauna_nb.model import Motion, forward_kinematics
from fauna_nb.model.presets import horse


@pytest.fixture(scope="module")
def model():
    return horse()


def _world(skeleton, motion, preset):
    """World positions (n_frames, n_keypoints, 3) of a preset's keypoints, and their names."""
    pts = keypoint_points(preset, skeleton)
    W = forward_kinematics(skeleton, motion)
    names = list(pts)
    out = np.empty((motion.n_frames, len(names), 3))
    for k, n in enumerate(names):
        seg, local = pts[n]
        m = W[:, skeleton.index(seg)]
        out[:, k] = np.einsum("fij,j->fi", m[:, :3, :3], local) + m[:, :3, 3]
    return names, out


def test_sets_are_complete():
    assert len(HORSE10_KEYPOINTS) == len(set(HORSE10_KEYPOINTS)) == 22
    assert len(SUPERANIMAL_QUADRUPED_KEYPOINTS) == len(set(SUPERANIMAL_QUADRUPED_KEYPOINTS)) == 39
    assert list(HORSE10) == list(HORSE10_KEYPOINTS)
    assert list(SUPERANIMAL_QUADRUPED) == list(SUPERANIMAL_QUADRUPED_KEYPOINTS)
    missing = [k for k, t in SUPERANIMAL_QUADRUPED.items() if t is None]
    assert sorted(missing) == sorted(f"{s}_antler_{e}" for s in ("left", "right")
                                     for e in ("base", "end"))
    assert keypoint_map("SuperAnimal-Quadruped") == SUPERANIMAL_QUADRUPED
    with pytest.raises(ValueError, match="presets"):
        keypoint_map("coco")
    with pytest.raises(ValueError):
        KeypointTarget("T6", "landmark")


@pytest.mark.parametrize("preset", ["horse10", "superanimal_quadruped"])
def test_every_target_exists_on_the_horse(model, preset):
    targets = [t for t in keypoint_map(preset).values() if t is not None]
    assert {t.segment for t in targets} <= set(model.names)
    lm = model.metadata["landmarks"]
    for t in targets:
        if t.at == "landmark":
            assert lm[t.landmark][0] == t.segment
    assert len(keypoint_points(preset, model)) == len(targets)
    assert len(segment_map(preset, model)) == len(targets)


def test_horse10_points_are_anatomically_placed(model):
    """Standing square: hooves on the ground, fetlock < knee < elbow < withers, near side -Z."""
    names, w = _world(model, Motion.rest(model, 1), "horse10")
    p = {n: w[0, k] for k, n in enumerate(names)}
    for side in ("Near", "Off"):
        assert abs(p[f"{side}frontfoot"][1]) < 0.01 and abs(p[f"{side}hindfoot"][1]) < 0.01
        assert p[f"{side}frontfoot"][1] < p[f"{side}frontfetlock"][1] < p[f"{side}knee"][1]
        assert p[f"{side}knee"][1] < p["Elbow"][1] < p["Shoulder"][1] < p["Wither"][1]
        assert p[f"{side}hindfetlock"][1] < p[f"{side}hindhock"][1] < p["Stifle"][1] < p["Hip"][1]
    assert p["Nearknee"][2] < 0 < p["Offknee"][2]  # near = left = -Z (away from the camera)
    assert p["Nose"][0] > p["Eye"][0] > p["Wither"][0] > p["Hip"][0] > p["Ischium"][0]
    assert p["Wither"][1] == pytest.approx(1.57, abs=0.01)
    # hooves ahead of hocks behind: the front feet are forward of the girth, the hind behind it
    assert p["Nearfrontfoot"][0] > p["Girth"][0] > p["Nearhindfoot"][0]


def test_superanimal_sides_and_order(model):
    names, w = _world(model, Motion.rest(model, 1), "superanimal_quadruped")
    p = {n: w[0, k] for k, n in enumerate(names)}
    for part in ("eye", "earbase", "earend"):
        assert p[f"left_{part}"][2] < 0 < p[f"right_{part}"][2]
    for leg in ("front", "back"):
        for s in ("left", "right"):
            assert p[f"{leg}_{s}_paw"][1] < p[f"{leg}_{s}_knee"][1] < p[f"{leg}_{s}_thai"][1]
    assert p["back_base"][0] > p["back_middle"][0] > p["back_end"][0] > p["tail_end"][0]
    assert p["nose"][0] > p["upper_jaw"][0] - 0.1 and p["neck_end"][1] > p["neck_base"][1]


def test_multi_animal_horse10_csv_with_individual(tmp_path, model):
    cam = OrthographicCamera(300.0, 100.0, 600.0)
    names, w = _world(model, Motion.rest(model, 3), "horse10")
    px = cam.project(w)
    a = tmp_path / "a.csv"
    write_dlc(a, px, names, individual="mare", scorer="DLC_horse10")
    text = a.read_text().splitlines()
    assert text[1].startswith("individuals,mare")
    t = read_dlc(a, individual="mare")
    assert t.bodyparts == list(HORSE10_KEYPOINTS) and t.individual == "mare"
    assert segment_map("horse10", model)[t.bodyparts[2]] == "LF_elbow"


def test_cli_pull_map_horse10(tmp_path, model, capsys):
    """``fauna-nb pull --map horse10``: Horse-10 tracks of a moving horse pull the model."""
    from fauna_nb.cli import main
    from fauna_nb.io.bvh import read_bvh, write_bvh
    from fauna_nb.model import joint_positions

    n = 4
    rot = np.zeros((n, model.n_segments, 3))
    for seg, amp in (("LF_shoulder", 0.25), ("LF_elbow", -0.3), ("RH_stifle", 0.2)):
        rot[:, model.index(seg), 0] = amp * np.linspace(0, 1, n)
    truth = Motion(rot, np.zeros((n, 3)), 25.0)
    cam = OrthographicCamera(300.0, 100.0, 600.0)
    names, w = _world(model, truth, "horse10")
    csv = tmp_path / "horse10.csv"
    write_dlc(csv, cam.project(w), names)
    bvh = tmp_path / "horse.bvh"
    write_bvh(bvh, model, truth.slice(0, 1))
    out = tmp_path / "out.bvh"
    args = ["pull", "--model", str(bvh), "--keypoints", str(csv), "--camera", "ortho",
            "--scale", "300", "--center", "100,600", "--out", str(out), "--method", "lsq"]
    with pytest.raises(SystemExit, match="no bodypart matches a segment name"):
        main(args)  # Horse-10 names are not segment names ...
    assert main(args + ["--map", "horse10", "--map", "Eye=R_eye"]) == 0  # ... the preset maps them
    assert "with 22 keypoints" in capsys.readouterr().out
    sk2, m2 = read_bvh(out)
    jp = joint_positions(model, truth)
    jp2 = joint_positions(sk2, m2)[:, sk2.indices(model.names)]
    legs = model.indices(["LF_carpus", "LF_fetlock", "RH_fetlock"])
    moved = np.linalg.norm(jp[-1, legs] - jp[0, legs], axis=-1)  # metres, truth
    err = np.linalg.norm(jp2[-1, legs] - jp[-1, legs], axis=-1)  # metres, pulled vs truth
    assert np.all(moved > 0.04)
    assert np.all(err < 0.25 * moved), (err, moved)
    with pytest.raises(SystemExit):
        main(args + ["--map", "horse11"])
