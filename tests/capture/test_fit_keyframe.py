"""The multi-start key-frame fit, on a synthetic horse with known pose and camera.

The truth: the 15.2 hh horse with the default limits in a pose from the gallop
library with the legs mirrored and a few joints changed, seen by a 250 px/m
orthographic camera; the clicks are the exact projections of the 22 Horse-10
points. Some are withheld from the fit and must land within 5 % of the body
length (the held-out check of the issue).
"""

from __future__ import annotations

import numpy as np
import pytest

from fauna_nb.capture.camera import OrthographicCamera
from fauna_nb.capture.fit import (
    HORSE10_SKIN_SLIDE,
    FitWarning,
    fit_keyframe,
    mirror_pose,
    starting_poses,
    target_residuals,
)
from fauna_nb.capture.landmark_maps import HORSE10_NAMES, horse10_points, with_keypoint_landmarks
from fauna_nb.model import Pose
from fauna_nb.model.geometry import landmark_positions
from fauna_nb.model.limits import default_horse_limits, with_limits
from fauna_nb.model.presets import horse

CAMERA = OrthographicCamera(250.0, 480.0, 470.0)
WITHHELD = ("Elbow", "Offknee", "Nearhindhock", "Stifle")


@pytest.fixture(scope="module")
def skeleton():
    return with_keypoint_landmarks(with_limits(horse(), default_horse_limits()))


@pytest.fixture(scope="module")
def truth(skeleton):
    starts = starting_poses(skeleton, gaits=["gallop"])
    rot = np.array(starts["~gallop@0.50"].rotations)
    rot[skeleton.index("RF_carpus"), 0] -= 0.3
    rot[skeleton.index("LH_hock"), 0] += 0.15
    rot[skeleton.index("skull"), 0] -= 0.2
    rot[0, 0] = np.radians(4.0)
    pose = Pose(rot, np.array([0.15, 0.02, 0.0]) + Pose.rest(skeleton).root_translation)
    pts = landmark_positions(skeleton, pose, HORSE10_NAMES)
    clicks = {n: CAMERA.project(np.asarray(pts[n])[None])[0] for n in HORSE10_NAMES}
    return pose, clicks


def test_horse10_map_names_every_point_on_the_model(skeleton):
    pts = horse10_points(skeleton)
    assert tuple(pts) == HORSE10_NAMES
    rest = landmark_positions(skeleton, Pose.rest(skeleton), HORSE10_NAMES)
    # anatomical order in a side view: nose ahead of the withers, ischium behind the hip,
    # feet on the ground, knees above fetlocks
    assert rest["Nose"][0] > rest["Wither"][0] > rest["Hip"][0] > rest["Ischium"][0]
    for foot in ("Nearfrontfoot", "Offhindfoot"):
        assert 0.0 < rest[foot][1] < 0.06
    assert rest["Offknee"][1] > rest["Offfrontfetlock"][1] > rest["Offfrontfoot"][1]
    assert rest["Girth"][1] < rest["Elbow"][1] + 0.2
    with pytest.raises(ValueError, match="camera_side"):
        horse10_points(skeleton, camera_side="X")


def test_mirror_pose_swaps_the_legs(skeleton):
    rot = np.zeros((skeleton.n_segments, 3))
    rot[skeleton.index("LF_carpus"), 0] = -1.0
    m = mirror_pose(skeleton, Pose(rot, np.zeros(3)))
    assert m.rotations[skeleton.index("RF_carpus"), 0] == -1.0
    assert m.rotations[skeleton.index("LF_carpus"), 0] == 0.0


def test_fit_keyframe_lands_on_every_click_and_the_withheld_joints(skeleton, truth):
    pose, clicks = truth
    given = {n: xy for n, xy in clicks.items() if n not in WITHHELD}
    starts = starting_poses(skeleton, gaits=["gallop", "trot"])
    fit = fit_keyframe(skeleton, given, starts=starts, warn_px=None)
    assert fit.mean_px < 1.5, fit.residuals
    assert set(fit.residuals) == set(given)
    # the withheld points, in metres of the body (point of shoulder to ischium ~1.6 m)
    body = np.linalg.norm(np.subtract(*[landmark_positions(skeleton, pose, [n])[n]
                                        for n in ("Shoulder", "Ischium")]))
    held = target_residuals(fit.skeleton, fit.pose, fit.camera,
                            {n: clicks[n] for n in WITHHELD})
    px_per_body = body * CAMERA.scale
    for n, d in held.items():
        assert d / px_per_body < 0.05, (n, d, px_per_body)
    # the camera is recovered
    assert fit.camera.scale == pytest.approx(CAMERA.scale, rel=0.03)


def test_fit_keyframe_warns_and_validates(skeleton, truth):
    _, clicks = truth
    bad = dict(clicks)
    bad["Nose"] = bad["Nose"] + np.array([120.0, -90.0])
    starts = starting_poses(skeleton, gaits=["gallop"], mirror=False)
    with pytest.warns(FitWarning, match="Nose"):
        fit_keyframe(skeleton, bad, starts=starts, warn_px=5.0)
    with pytest.raises(ValueError, match="at least 3"):
        fit_keyframe(skeleton, {"Nose": (1.0, 2.0)})
    with pytest.raises(ValueError, match="needs a camera"):
        fit_keyframe(skeleton, clicks, fit_camera=False)
    with pytest.raises(ValueError, match="proportion groups"):
        fit_keyframe(skeleton, clicks, proportions=["wings"])


def test_fit_proportions_recovers_a_longer_neck_and_shorter_legs(skeleton):
    from fauna_nb.capture.fit import _scaled_skeleton

    other = _scaled_skeleton(skeleton, {"neck": 1.15, "foreleg": 0.92})
    pose = Pose.rest(other)
    pts = landmark_positions(other, pose, HORSE10_NAMES)
    clicks = {n: CAMERA.project(np.asarray(pts[n])[None])[0] for n in HORSE10_NAMES}
    starts = {"rest": Pose.rest(skeleton)}
    plain = fit_keyframe(skeleton, clicks, starts=starts, warn_px=None)
    fitted = fit_keyframe(skeleton, clicks, starts=starts, proportions=True, warn_px=None,
                          proportion_stiffness=5.0)
    assert fitted.mean_px < plain.mean_px
    assert fitted.proportions["neck"] > 1.05
    assert fitted.proportions["foreleg"] < 0.97


def test_skin_markers_slide_to_labels_off_their_bone_points(skeleton, truth):
    """Skin labels 4 cm off their bone points: the slides take them, the bones stay put."""
    pose, clicks = truth
    moved = dict(clicks)
    slide = {"Shoulder": np.array([0.04, -0.02]), "Stifle": np.array([-0.03, 0.03])}
    for n, d in slide.items():
        moved[n] = clicks[n] + CAMERA.scale * d * [1.0, -1.0]
    kw = dict(pose=pose, starts={}, camera=CAMERA, warn_px=None)
    plain = fit_keyframe(skeleton, moved, **kw)
    skin = fit_keyframe(skeleton, moved, skin=True, skin_weight=1.0, **kw)
    assert skin.mean_px < 0.5 * plain.mean_px, (skin.mean_px, plain.mean_px)
    for n, d in slide.items():
        assert skin.residuals[n] < 2.0, skin.residuals
        # the slide found is most of the one applied, in world X and Y (the joint angles
        # may take a little of it)
        got = skin.skin_slide[n][:2]
        assert 0.75 < got @ d / (d @ d) < 1.1 and np.linalg.norm(got - d) < 0.012, (n, got)
    bone = [v for n, v in skin.residuals.items() if n not in HORSE10_SKIN_SLIDE]
    assert np.mean(bone) < 1.0, skin.residuals
    # a marker whose label is on its bone point barely slides
    assert np.linalg.norm(skin.skin_slide["Ischium"]) < 0.012
    # the returned skeleton carries the slides: its residuals are the reported ones
    again = target_residuals(skin.skeleton, skin.pose, skin.camera, moved)
    assert again["Shoulder"] == pytest.approx(skin.residuals["Shoulder"])
    # without a skin table nothing slides
    assert plain.skin_slide == {}
    with pytest.raises(ValueError, match="skin_weight"):
        fit_keyframe(skeleton, moved, skin=True, skin_weight=0.0, **kw)
    with pytest.raises(ValueError, match="sd of 'Shoulder'"):
        fit_keyframe(skeleton, moved, skin={"Shoulder": -0.01}, **kw)
    with pytest.raises(TypeError, match="skin must be"):
        fit_keyframe(skeleton, moved, skin="yes", **kw)
