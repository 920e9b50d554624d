"""Subject calibration (shared proportions, landmark offsets) and the scaled forward kinematics.

Truth: a synthetic horse with known longer forearms and a shifted "Elbow"
landmark, posed in three gallop phases and seen by a known orthographic
camera; the clicks are exact projections. The calibration must find the
length factor and the offset, and bring the fit below what the uncalibrated
preset reaches.
"""

from __future__ import annotations

import numpy as np
import pytest

from fauna_nb.capture.camera import OrthographicCamera
from fauna_nb.capture.fit import (
    PROPORTION_GROUPS,
    _scaled_skeleton,
    _ScaledFK,
    _world_points,
    resolve_targets,
    starting_poses,
)
from fauna_nb.capture.landmark_maps import HORSE10_NAMES, with_keypoint_landmarks
from fauna_nb.capture.subject_fit import (
    fit_landmark_offsets,
    fit_shared_proportions,
    fit_subject,
    with_landmark_offsets,
)
from fauna_nb.model import Pose
from fauna_nb.model.geometry import landmark_positions
from fauna_nb.model.limits import default_horse_limits, with_limits
from fauna_nb.model.presets import horse

CAMERA = OrthographicCamera(250.0, 480.0, 470.0)
PHASES = ("gallop@0.00", "~gallop@0.50", "gallop@0.75")


@pytest.fixture(scope="module")
def skeleton():
    return with_keypoint_landmarks(with_limits(horse(), default_horse_limits()))


@pytest.fixture(scope="module")
def truth(skeleton):
    """The individual (forearm x1.12, Elbow 4 cm off its mapping), poses and clicks."""
    ind = _scaled_skeleton(skeleton, {"foreleg": 1.12})
    ind = with_landmark_offsets(ind, {"Elbow": [0.0, 0.04, 0.0]})
    starts = starting_poses(skeleton, gaits=["gallop"])
    poses, clicks = [], []
    for ph in PHASES:
        pose = Pose(np.array(starts[ph].rotations), np.array(starts[ph].root_translation))
        pts = landmark_positions(ind, pose, HORSE10_NAMES)
        poses.append(pose)
        clicks.append({n: CAMERA.project(np.asarray(pts[n])[None])[0] for n in HORSE10_NAMES})
    return ind, poses, clicks


def test_scaled_fk_matches_the_rescaled_skeleton(skeleton):
    factors = {"foreleg": 1.1, "body": 0.9, "digit": 1.2}
    groups = list(factors)
    names = {n: (0.0, 0.0) for n in HORSE10_NAMES}
    tg = resolve_targets(skeleton, names)
    rot = np.array(starting_poses(skeleton, gaits=["trot"])["trot@0.25"].rotations)
    trans = np.array(Pose.rest(skeleton).root_translation)
    fk = _ScaledFK(skeleton, groups, tg)
    got = fk.points(np.log([factors[g] for g in groups]), rot, trans)
    scaled = _scaled_skeleton(skeleton, factors)
    want = _world_points(scaled, (rot, trans), resolve_targets(scaled, names))
    assert np.max(np.abs(got - want)) < 1e-9
    # unscaled factors give the preset
    base = fk.points(np.zeros(len(groups)), rot, trans)
    assert np.max(np.abs(base - _world_points(skeleton, (rot, trans), tg))) < 1e-9
    assert np.max(np.abs(base - got)) > 0.01


def test_landmark_offsets_recover_a_shift_in_closed_form(skeleton, truth):
    ind, poses, clicks = truth
    # the true proportions, the mapped (wrong) Elbow: only the offset is missing
    sk = _scaled_skeleton(skeleton, {"foreleg": 1.12})
    d = fit_landmark_offsets(sk, [(p, CAMERA) for p in poses], clicks, stiffness=1.0)
    assert np.linalg.norm(d["Elbow"] - [0.0, 0.04, 0.0]) < 0.004, d["Elbow"]
    assert np.linalg.norm(d["Nose"]) < 1e-3
    with pytest.raises(ValueError, match="fits for"):
        fit_landmark_offsets(sk, [(poses[0], CAMERA)], clicks)


def test_shared_proportions_find_the_longer_forearm(skeleton, truth):
    _, poses, clicks = truth
    clean = [{n: xy for n, xy in c.items() if n != "Elbow"} for c in clicks]
    fac, cams, shift = fit_shared_proportions(skeleton, [(p, CAMERA) for p in poses], clean,
                                              stiffness=1.0)
    assert abs(fac["foreleg"] - 1.12) < 0.02, fac
    assert all(abs(fac[g] - 1.0) < 0.03 for g in PROPORTION_GROUPS if g != "foreleg"), fac
    assert np.allclose(shift, 0.0)
    fac2, cams2, shift2 = fit_shared_proportions(skeleton, [(p, CAMERA) for p in poses], clean,
                                                 stiffness=1.0, camera=CAMERA)
    assert abs(fac2["foreleg"] - 1.12) < 0.02 and all(c is CAMERA for c in cams2)
    with pytest.raises(ValueError, match="unknown proportion"):
        fit_shared_proportions(skeleton, [(poses[0], CAMERA)], clean[:1], groups=["tail"])


def test_fit_subject_beats_the_preset_on_its_frames(skeleton, truth):
    _, poses, clicks = truth
    lib = starting_poses(skeleton, gaits=["gallop"])
    starts = {ph: lib[ph] for ph in PHASES}
    sub = fit_subject(skeleton, clicks, rounds=1, starts=starts, camera=CAMERA)
    assert sub.history[-1] < sub.history[0]
    assert sub.mean_px < 0.6 * sub.history[0], sub.history
    assert sub.proportions["foreleg"] > 1.05
    assert len(sub.fits) == len(clicks)
    with pytest.raises(ValueError, match="rounds"):
        fit_subject(skeleton, clicks, rounds=-1)
    with pytest.raises(ValueError, match="at least one frame"):
        fit_subject(skeleton, [])


def test_with_landmark_offsets_checks_its_input(skeleton):
    moved = with_landmark_offsets(skeleton, {"Nose": [0.0, 0.0, 0.01]})
    a = np.asarray(skeleton.metadata["landmarks"]["Nose"][1])
    b = np.asarray(moved.metadata["landmarks"]["Nose"][1])
    assert np.allclose(b - a, [0.0, 0.0, 0.01])
    with pytest.raises(ValueError, match="not a landmark"):
        with_landmark_offsets(skeleton, {"Tail": [0, 0, 0]})
    with pytest.raises(ValueError, match="three finite"):
        with_landmark_offsets(skeleton, {"Nose": [0, 0]})


def test_fit_subject_recovers_another_quadrupeds_proportions(skeleton):
    """A non-horse quadruped on the horse's skeleton: short neck and head, long thighs.

    ``fit_subject`` is the general "fit proportions" step: from three labelled
    side views it must find every changed supersegment length.
    """
    true = {"neck": 0.8, "head": 0.85, "thigh": 1.15, "hind_cannon": 0.8, "foreleg": 0.9}
    other = _scaled_skeleton(skeleton, true)
    lib = starting_poses(skeleton, gaits=["gallop"])
    clicks = []
    for ph in PHASES:
        pts = landmark_positions(other, lib[ph], HORSE10_NAMES)
        clicks.append({n: CAMERA.project(np.asarray(pts[n])[None])[0] for n in HORSE10_NAMES})
    sub = fit_subject(skeleton, clicks, rounds=1, offsets=False, camera=CAMERA,
                      starts={ph: lib[ph] for ph in PHASES}, proportion_stiffness=1.0,
                      proportion_bounds=(0.6, 1.6))
    for g in PROPORTION_GROUPS:
        if g != "neck":
            assert abs(sub.proportions[g] - true.get(g, 1.0)) < 0.04, (g, sub.proportions)
    # only the eye and the nose are on the neck's far side: a shorter neck and straighter
    # neck joints look alike, so its length is found only part of the way
    assert sub.proportions["neck"] < 0.9, sub.proportions
    # and the calibrated animal fits far better than the preset
    from fauna_nb.capture.fit import fit_keyframe

    plain = fit_keyframe(skeleton, clicks[0], starts={PHASES[0]: lib[PHASES[0]]}, camera=CAMERA,
                         fit_camera=False, warn_px=None)
    assert sub.mean_px < 0.3 * plain.mean_px, (sub.history, plain.mean_px)
