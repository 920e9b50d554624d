"""Depth-branch disambiguation: mirror a subtree, keep the branch continuous in time."""

from __future__ import annotations

import numpy as np
import pytest

from fauna_nb.capture import Anchors, OrthographicCamera, PullSettings, pull
from fauna_nb.capture.branches import (
    align_to_prediction,
    bone_depths,
    branch_segments,
    choose_branches,
    predicted_depths,
    reflect_subtree,
)
from fauna_nb.model import Motion, Segment, Skeleton, forward_kinematics

CAM = OrthographicCamera(300.0, 400.0, 400.0)


def _leg():
    """Root (pointing down from 1 m), thigh and shin continuing down: local x is world X,
    local y world Z (toward the camera): a turn about local x takes the leg out of the
    image plane, one about local y swings it in the plane."""
    segs = [
        Segment("root", None, (0.0, 1.0, 0.0), (np.pi / 2, 0.0, 0.0), 0.2),
        Segment("thigh", "root", (0.0, 0.0, 0.2), (0.0, 0.0, 0.0), 0.4),
        Segment("shin", "thigh", (0.0, 0.0, 0.4), (0.0, 0.0, 0.0), 0.4),
        Segment("foot", "shin", (0.0, 0.0, 0.4), (0.0, 0.0, 0.0), 0.15),
    ]
    return Skeleton(segs)


def _motion(n, out0, out1):
    """Thigh out of the plane from ``out0`` to ``out1`` rad while the leg swings in it."""
    t = np.linspace(0.0, 1.0, n)
    rot = np.zeros((n, 4, 3))
    rot[:, 1, 0] = out0 + (out1 - out0) * t
    rot[:, 1, 1] = -0.3 + 0.6 * t
    rot[:, 2, 1] = 0.5 - 0.3 * t
    rot[:, 3, 0] = 0.2
    return Motion(rot, np.zeros((n, 3)), 30.0)


def _points(sk, motion):
    seg = np.repeat(np.arange(sk.n_segments), 2)
    loc = np.array([(0.0, 0.0, (0.5 if k % 2 == 0 else 1.0) * sk.segments[s].length)
                    for k, s in enumerate(seg)])
    w = forward_kinematics(sk, motion)
    pts = np.einsum("fnij,nj->fni", w[:, seg, :3, :3], loc) + w[:, seg][..., :3, 3]
    return seg, loc, CAM.project(pts), pts


def test_reflection_keeps_the_image_and_mirrors_depth():
    sk = _leg()
    m = _motion(3, 0.6, 0.2)
    rot, tr = m.rotations[1], m.root_translation[1]
    w = forward_kinematics(sk, (rot, tr))
    new = reflect_subtree(sk, rot, tr, 1, w)
    w2 = forward_kinematics(sk, (new, tr))
    assert np.allclose(new[0], rot[0])  # the parent is untouched
    p, p2 = w[:, :3, 3], w2[:, :3, 3]
    ends = w[:, :3, :3] @ np.array([0, 0, 1.0]) * sk.lengths[:, None] + p
    ends2 = w2[:, :3, :3] @ np.array([0, 0, 1.0]) * sk.lengths[:, None] + p2
    z0 = p[1, 2]
    assert np.allclose(ends2[1:, :2], ends[1:, :2]) and np.allclose(p2[:, :2], p[:, :2])
    assert np.allclose(ends2[1:, 2], 2 * z0 - ends[1:, 2])
    assert np.allclose(bone_depths(sk, w2)[1:], -bone_depths(sk, w)[1:])
    assert abs(bone_depths(sk, w)[1]) > 0.1  # the test means something
    # twice is the identity (the Euler solution nearest the old angles)
    assert np.allclose(reflect_subtree(sk, new, tr, 1, w2), rot)
    with pytest.raises(ValueError, match="non-root"):
        reflect_subtree(sk, rot, tr, 0)


def test_wrong_branch_is_corrected_and_right_branch_kept():
    sk = _leg()
    m = _motion(4, 0.6, 0.3)
    seg, loc, xy, _ = _points(sk, m)
    depth = [bone_depths(sk, forward_kinematics(sk, m.pose(f))) for f in range(3)]
    pred = predicted_depths(depth[1], depth[0])
    segs = branch_segments(sk)
    assert segs.tolist() == [1, 2, 3]
    true_a, tr = m.rotations[2], m.root_translation[2]
    wrong = reflect_subtree(sk, true_a, tr, 1)

    def residual(a, t):
        w = forward_kinematics(sk, (a, t))
        q = CAM.project(np.einsum("nij,nj->ni", w[seg, :3, :3], loc) + w[seg, :3, 3])
        return float(np.linalg.norm(q - xy[2], axis=1).mean())

    calls = []

    def solve(a, t):  # the mirror has the same image: nothing to re-solve here
        calls.append(1)
        return 0

    a, t, choice = choose_branches(sk, wrong, tr, pred, segs, solve, residual)
    assert choice.flipped == (1,) and len(calls) == 1
    assert np.allclose(forward_kinematics(sk, (a, t)), forward_kinematics(sk, (true_a, tr)))
    # the right branch: nothing is tried, the pose is returned unchanged
    a, t, choice = choose_branches(sk, true_a, tr, pred, segs, solve, residual)
    assert choice.tried == () and np.array_equal(a, true_a) and len(calls) == 1
    # the same reflection on a prediction, before a solve; shallow bones are left alone
    aligned, done = align_to_prediction(sk, wrong, tr, pred, segs)
    assert done == (1,) and np.allclose(aligned, true_a)
    assert align_to_prediction(sk, wrong, tr, pred, segs, min_depth=1.0)[1] == ()
    # a branch that fits worse (here: a limit violation) is refused
    a, t, choice = choose_branches(sk, wrong, tr, pred, segs, solve, residual,
                                   limit_violation=lambda ang: float(ang[1, 0] > 0))
    assert choice.tried == (1,) and choice.flipped == () and np.array_equal(a, wrong)


def _pull(sk, m, branches):
    seg, loc, xy, pts = _points(sk, m)
    anchors = Anchors(seg, loc, np.zeros(len(seg), dtype=int), ("all",) * len(seg))
    init = Motion(np.repeat(m.rotations[:1], m.n_frames, 0),
                  np.repeat(m.root_translation[:1], m.n_frames, 0), m.fps)
    st = PullSettings(
        warm_start="predict", velocity_gain=0.0, out_of_plane_weight=0.5, in_plane_weight=0.5,
        polish=True, lsq_iterations=100, n_iterations=300, branches=branches)
    res = pull(sk, init, xy, anchors, CAM, method="lsq", settings=st)
    w = forward_kinematics(sk, res.motion)
    est = np.einsum("fnij,nj->fni", w[:, seg, :3, :3], loc) + w[:, seg][..., :3, 3]
    est[..., 2] += (pts[..., 2].mean(axis=1) - est[..., 2].mean(axis=1))[:, None]
    return res, float(np.linalg.norm(est - pts, axis=-1).mean())


def test_pull_follows_a_bone_through_the_image_plane():
    """The thigh turns from 0.6 rad toward the camera to 0.6 rad away, 0.24 rad per frame:
    without the branch test the solve (started from the previous pose) bounces back at the
    plane (the nearer branch, the same image), with it the leg goes on."""
    sk = _leg()
    m = _motion(6, 0.6, -0.6)
    res_off, err_off = _pull(sk, m, branches=False)
    res_on, err_on = _pull(sk, m, branches=True)
    assert res_on.branch_flips is not None and res_on.branch_flips.sum() >= 1
    assert err_on < 0.01 and err_off > 5 * err_on, (err_on, err_off)
    assert np.nanmax(res_on.residuals) < 0.01


def test_no_ambiguity_no_change():
    """The thigh stays toward the camera: the branch test changes nothing."""
    sk = _leg()
    m = _motion(12, 0.6, 0.25)
    res_off, err_off = _pull(sk, m, branches=False)
    res_on, err_on = _pull(sk, m, branches=True)
    assert res_on.branch_flips.sum() == 0 and res_off.branch_flips is None
    assert np.array_equal(res_on.motion.rotations, res_off.motion.rotations)
    assert err_on < 0.01


def test_align_takes_a_depth_threshold_per_segment():
    """A per-segment ``min_depth`` (the noise-aware threshold of the pull): a bone shallower
    than its own threshold is not reflected, one deeper is."""
    sk = _leg()
    m = _motion(3, 0.6, 0.2)
    rot, tr = m.rotations[1], m.root_translation[1]
    d = bone_depths(sk, forward_kinematics(sk, (rot, tr)))
    pred = -d  # every bone predicted on the other side
    segs = branch_segments(sk)
    assert 1 in segs and abs(d[1]) > 0.1
    _, done = align_to_prediction(sk, rot, tr, pred, segs, min_depth=np.zeros(sk.n_segments))
    assert done and done[0] == 1
    md = np.zeros(sk.n_segments)
    md[1] = abs(d[1]) * 1.01  # the thigh only: too shallow for its threshold
    a, done = align_to_prediction(sk, rot, tr, pred, segs, min_depth=md)
    assert 1 not in done
    assert np.allclose(a[:2], rot[:2])
