"""pull_keypoints from ONE anchor frame on real CMU motion and a galloping horse (issue 10).

A smaller version of benchmarks/bench_accuracy.py: 30 frames at 30 fps, side view, every
joint projected orthographically, the model knows only the pose of frame 0.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fauna_nb.capture import OrthographicCamera
from fauna_nb.capture.groundtruth import rotate_motion
from fauna_nb.capture.keypoint_pull import pull_keypoints
from fauna_nb.model import Motion, forward_kinematics
from fauna_nb.model.rotations import matrix_from_euler

DATA = Path(__file__).resolve().parents[2] / "benchmarks" / "data"


def _scene(take, n=30, noise=0.0):
    if take == "gallop":
        from fauna_nb.capture.synthetic import horse_gait

        g = horse_gait("gallop", n_frames=n, fps=30.0, seed=1)
        sk, m = g.skeleton, g.motion
    else:
        from fauna_nb.io.bvh import read_bvh

        sk, mo = read_bvh(DATA / take)
        s0 = min(100, mo.n_frames - 4 * n)
        idx = np.arange(s0, s0 + 4 * n, 4)  # 120 Hz -> 30 fps
        m = Motion(mo.rotations[idx], mo.root_translation[idx], mo.fps / 4)
    root = forward_kinematics(sk, m)[:, 0, :3, 3]
    d = root[-1] - root[0]
    m = rotate_motion(sk, m, matrix_from_euler([0.0, np.arctan2(-d[2], d[0]), 0.0]))
    jp = forward_kinematics(sk, m)[:, :, :3, 3]
    height = float(np.ptp(jp[0, :, 1]))
    cam = OrthographicCamera(400.0 / height, 500.0, 600.0)
    xy = cam.project(jp)
    if noise:
        xy = xy + np.random.default_rng(0).normal(0.0, noise, xy.shape)
        xy[0] = cam.project(jp[0])
    return sk, m, jp, height, cam, xy


def _error(sk, motion, jp, height):
    est = forward_kinematics(sk, motion)[1:, :, :3, 3].copy()
    tru = jp[1:]
    est[..., 2] += (tru[..., 2].mean(axis=1) - est[..., 2].mean(axis=1))[:, None]
    return float(np.linalg.norm(est - tru, axis=-1).mean() / height * 100)


@pytest.mark.parametrize("take, method, noise, bound", [
    ("cmu_12_01_walk.bvh", "lsq", 0.0, 2.0),
    ("cmu_12_01_walk.bvh", "torque", 0.0, 2.0),
    ("cmu_16_15_walk.bvh", "lsq", 0.0, 2.0),
    ("cmu_12_01_walk.bvh", "lsq", 1.0, 3.5),
    ("gallop", "lsq", 0.0, 2.0),
])
def test_one_anchor_frame_accuracy(take, method, noise, bound):
    sk, m, jp, height, cam, xy = _scene(take, noise=noise)
    out = pull_keypoints(sk, m.pose(0), xy, cam, bodyparts=sk.names, method=method)
    assert out.bodyparts == sk.names and not out.missing
    err = _error(sk, out.motion, jp, height)
    hold = _error(sk, Motion(np.repeat(m.rotations[:1], m.n_frames, 0),
                             np.repeat(m.root_translation[:1], m.n_frames, 0), m.fps), jp, height)
    assert err <= bound, (take, method, err)
    assert hold > 5 * err  # the scene does move


def test_gallop_forward_travel_is_carried():
    """~60 px/frame of forward travel: the root follows from the first frame on."""
    sk, m, jp, height, cam, xy = _scene("gallop", n=12)
    assert np.linalg.norm(np.diff(xy[:, 0], axis=0), axis=1).mean() > 30
    out = pull_keypoints(sk, m.pose(0), xy, cam, bodyparts=sk.names, method="torque")
    assert np.nanmax(out.result.residuals[1:]) < 1.0


@pytest.mark.parametrize("take, n, method", [
    ("cmu_12_01_walk.bvh", 20, "lsq"),
    ("cmu_12_01_walk.bvh", 20, "torque"),
    ("gallop", 20, "lsq"),
])
def test_tiny_input_change_gives_tiny_output_change(take, n, method):
    """Keypoints moved by up to 1e-4 px (anchor frame exact): every joint moves by less than
    0.05 % of the height, and so does the 3D error. (The torque pull on the gallop does not
    meet this yet: its sweeps end at start-dependent points of the horse's nearly flat
    spine directions, which the polish does not remove; see docs/pull.md.)"""
    sk, m, jp, height, cam, xy = _scene(take, n=n)
    moved, (a, b) = _perturbed(sk, m, cam, xy, method, height)
    ea, eb = _error(sk, a.motion, jp, height), _error(sk, b.motion, jp, height)
    assert moved < 0.05 and abs(ea - eb) < 0.05, (take, method, moved, ea, eb)


def _perturbed(sk, m, cam, xy, method, height):
    """Pull ``xy`` and ``xy`` moved by up to 1e-4 px (anchor frame exact): the largest joint
    move between the two in % of the height, and both pulls."""
    xy2 = xy + np.random.default_rng(3).uniform(-1e-4, 1e-4, xy.shape)
    xy2[0] = xy[0]
    a = pull_keypoints(sk, m.pose(0), xy, cam, bodyparts=sk.names, method=method)
    b = pull_keypoints(sk, m.pose(0), xy2, cam, bodyparts=sk.names, method=method)
    pa = forward_kinematics(sk, a.motion)[:, :, :3, 3]
    pb = forward_kinematics(sk, b.motion)[:, :, :3, 3]
    return np.linalg.norm(pa - pb, axis=-1).max() / height * 100, (a, b)


def test_keyframes_are_held_and_errors():
    sk, m, jp, height, cam, xy = _scene("cmu_12_01_walk.bvh", n=20)
    out = pull_keypoints(sk, m.pose(0), xy, cam, bodyparts=sk.names, keyframes={10: m.pose(10)})
    assert np.allclose(out.motion.rotations[10], m.rotations[10])
    assert 10 not in out.result.frames
    with pytest.raises(ValueError, match="key frame 99"):
        pull_keypoints(sk, m.pose(0), xy, cam, bodyparts=sk.names, keyframes={99: m.pose(0)})
    with pytest.raises(ValueError, match="shape"):
        pull_keypoints(sk, m.pose(0), xy[0], cam, bodyparts=sk.names)
    with pytest.raises(ValueError, match="no bodypart"):
        pull_keypoints(sk, m.pose(0), xy, cam, bodyparts=[f"x{i}" for i in range(len(sk.names))])


_NOISE_OFF = {"noise_weight": 0.0, "branch_noise_depth": 0.0, "noise_tolerance": 0.0}


def _settings(sk, method, **changes):
    from fauna_nb.capture.keypoint_pull import default_keypoint_settings

    return default_keypoint_settings(sk, method).replace(**changes)


@pytest.mark.parametrize("method", ["lsq", "torque"])
def test_noise_aware_pull_changes_nothing_on_exact_keypoints(method):
    """Exact 2D: the residuals stay below the noise floor, so the noise-aware settings and
    the two-sided refinement leave the pull bit for bit as without them."""
    sk, m, jp, height, cam, xy = _scene("cmu_12_01_walk.bvh", n=16)
    a = pull_keypoints(sk, m.pose(0), xy, cam, bodyparts=sk.names, method=method,
                       smooth_passes=2)
    b = pull_keypoints(sk, m.pose(0), xy, cam, bodyparts=sk.names, method=method,
                       settings=_settings(sk, method, **_NOISE_OFF))
    assert np.array_equal(a.motion.rotations, b.motion.rotations)
    assert np.array_equal(a.motion.root_translation, b.motion.root_translation)


def test_noise_aware_pull_is_more_accurate_with_noisy_keypoints():
    """1 px keypoint noise: holding the out-of-plane angles by the estimated noise level
    lowers the depth error (the depth of a bone near the image plane is below the noise)."""
    sk, m, jp, height, cam, xy = _scene("cmu_12_01_walk.bvh", n=30, noise=1.0)
    on = pull_keypoints(sk, m.pose(0), xy, cam, bodyparts=sk.names, method="lsq")
    off = pull_keypoints(sk, m.pose(0), xy, cam, bodyparts=sk.names, method="lsq",
                         settings=_settings(sk, "lsq", **_NOISE_OFF))
    e_on, e_off = _error(sk, on.motion, jp, height), _error(sk, off.motion, jp, height)
    assert e_on < 0.85 * e_off and e_on < 3.0, (e_on, e_off)


def test_two_sided_refinement_smooths_noisy_motion():
    """With noise the refinement re-solves each frame toward its neighbours: the joints'
    frame-to-frame acceleration drops, the fit stays within the noise."""
    sk, m, jp, height, cam, xy = _scene("cmu_12_01_walk.bvh", n=20, noise=1.0)
    a = pull_keypoints(sk, m.pose(0), xy, cam, bodyparts=sk.names, method="lsq")
    b = pull_keypoints(sk, m.pose(0), xy, cam, bodyparts=sk.names, method="lsq",
                       smooth_passes=2)

    def accel(motion):
        p = forward_kinematics(sk, motion)[:, :, :3, 3]
        return float(np.linalg.norm(np.diff(p, 2, axis=0), axis=-1).mean())

    assert accel(b.motion) < 0.9 * accel(a.motion)
    assert np.nanmean(b.result.residuals[1:]) < 1.5


@pytest.mark.parametrize("method", ["lsq", "torque"])
def test_tiny_input_change_with_noisy_keypoints(method):
    """The noise-aware decisions are continuous: noisy keypoints moved by 1e-4 px move every
    joint by less than 0.05 % of the height."""
    sk, m, jp, height, cam, xy = _scene("cmu_12_01_walk.bvh", n=20, noise=1.0)
    moved, _ = _perturbed(sk, m, cam, xy, method, height)
    assert moved < 0.05, (method, moved)
