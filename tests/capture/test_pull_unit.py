"""The pull's adjustments one by one, settings, limits, validation, and lsq against scipy."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.optimize import least_squares

from fauna_nb.capture import (
    Anchors,
    OrthographicCamera,
    PerspectiveCamera,
    PullSettings,
    prepare_problem,
    pull,
)
from fauna_nb.capture.pull_lsq import lsq_pull_frame, lsq_residuals_and_jacobian
from fauna_nb.capture.pull_torque import torque_pull_frame
from fauna_nb.model import Motion, Segment, Skeleton, forward_kinematics
from fauna_nb.model.limits import JointLimits, RangeLimit

CAM = OrthographicCamera(200.0, 300.0, 300.0)


def _chain(limits=None):
    """Root at 1 m with its long axis along world +X, then two more segments along it."""
    segs = [
        Segment("root", None, (0.0, 1.0, 0.0), (0.0, np.pi / 2, 0.0), 0.3),
        Segment("a", "root", (0.0, 0.0, 0.3), (0.0, 0.0, 0.0), 0.4, limits=limits),
        Segment("b", "a", (0.0, 0.0, 0.4), (0.0, 0.0, 0.0), 0.3),
    ]
    return Skeleton(segs)


def _bone_points(skeleton, rot, trans, fractions=(0.5, 1.0)):
    seg, loc = [], []
    for i, s in enumerate(skeleton.segments):
        for f in fractions:
            seg.append(i)
            loc.append((0.0, 0.0, f * s.length))
    seg = np.array(seg)
    loc = np.array(loc)
    w = forward_kinematics(skeleton, (rot, trans))
    ws = w[..., seg, :, :]
    pts = np.einsum("...nij,nj->...ni", ws[..., :3, :3], loc) + ws[..., :3, 3]
    return seg, loc, CAM.project(pts)


def _anchors(seg, loc):
    return Anchors(seg, loc, np.zeros(len(seg), dtype=int), ("all",) * len(seg))


def _two_frames(skeleton, rot_true, trans_true=None):
    n = skeleton.n_segments
    trans_true = np.zeros(3) if trans_true is None else trans_true
    rot = np.stack([np.zeros((n, 3)), rot_true])
    trans = np.stack([np.zeros(3), trans_true])
    seg, loc, tracks = _bone_points(skeleton, rot, trans)
    init = Motion(np.zeros((2, n, 3)), np.zeros((2, 3)), 30.0)
    return init, tracks, _anchors(seg, loc)


def test_in_plane_torque_recovers_rotation_in_one_sweep():
    sk = _chain()
    # rotate 'a' about the image normal: for this chain (local x = world -Z... ) use the
    # world-Z rotation expressed through the pull itself: truth = in-plane bend of 0.4 rad
    truth = np.zeros((3, 3))
    w0 = forward_kinematics(sk, (truth, np.zeros(3)))
    # the local axis of 'a' that is the world Z axis
    k = int(np.argmax(np.abs(w0[1, :3, :3].T @ [0, 0, 1.0])))
    truth[1, k] = 0.4 * np.sign((w0[1, :3, :3].T @ [0, 0, 1.0])[k])
    init, tracks, anchors = _two_frames(sk, truth)
    settings = PullSettings(adjust=("plane",), root_adjust=(), n_iterations=1)
    r = pull(sk, init, tracks, anchors, CAM, settings=settings)
    np.testing.assert_allclose(r.motion.rotations[1], truth, atol=1e-9)
    assert r.residuals[1] < 1e-6


def test_out_of_plane_closed_form_recovers_foreshortening():
    sk = _chain()
    truth = np.zeros((3, 3))
    truth[2, 1] = 0.5  # 'b' turns about its local y axis = world Y: out of the image plane
    w = forward_kinematics(sk, (truth, np.zeros(3)))
    assert abs(w[2, 2, 2]) > 0.3  # its long axis now has a depth component
    n = sk.n_segments
    seg, loc, tracks = _bone_points(sk, np.stack([np.zeros((n, 3)), truth]),
                                    np.zeros((2, 3)))
    # start on the right side of the depth ambiguity (as a key frame would)
    init_rot = np.zeros((2, n, 3))
    init_rot[1, 2, 1] = 0.1
    init = Motion(init_rot, np.zeros((2, 3)), 30.0)
    settings = PullSettings(adjust=("out",), root_adjust=(), segment_adjust={"a": ()},
                            tolerance=1e-10, n_iterations=50)
    r = pull(sk, init, tracks, _anchors(seg, loc), CAM, settings=settings)
    np.testing.assert_allclose(r.motion.rotations[1, 2], truth[2], atol=1e-6)
    assert r.residuals[1] < 1e-4


def test_root_translation_and_euler_axis_adjustment_keep_other_angles():
    sk = _chain()
    truth = np.zeros((3, 3))
    truth[1] = [0.3, 0.0, 0.0]
    init, tracks, anchors = _two_frames(sk, truth, np.array([0.2, -0.1, 0.0]))
    key = init.rotations.copy()
    key[1, 1, 2] = 0.05  # a key-frame twist that the pull must not touch
    init = Motion(key, init.root_translation, 30.0)
    settings = PullSettings(adjust=("x",), root_adjust=("translate",),
                            segment_adjust={"b": ()})
    r = pull(sk, init, tracks, anchors, CAM, settings=settings)
    np.testing.assert_allclose(r.motion.root_translation[1, :2], [0.2, -0.1], atol=1e-6)
    assert r.motion.rotations[1, 1, 0] == pytest.approx(0.3, abs=1e-5)
    assert r.motion.rotations[1, 1, 2] == 0.05  # not adjusted: key-frame value
    np.testing.assert_array_equal(r.motion.rotations[1, 2], 0.0)  # frozen segment


@pytest.mark.parametrize("method", ["torque", "lsq"])
def test_joint_limits_are_enforced(method):
    lim = JointLimits(range=RangeLimit((-0.2, -1, -1), (0.2, 1, 1)))
    sk = _chain(limits=lim)
    truth = np.zeros((3, 3))
    truth[1, 0] = 0.6  # beyond the 0.2 rad limit
    init, tracks, anchors = _two_frames(sk, truth)
    r = pull(sk, init, tracks, anchors, CAM, method=method)
    assert r.motion.rotations[1, 1, 0] <= 0.2 + 1e-9
    assert r.motion.rotations[1, 1, 0] > 0.15  # pulled as far as allowed
    free = pull(sk, init, tracks, anchors, CAM, method=method,
                settings=PullSettings(enforce_limits=False))
    assert free.residuals[1] < r.residuals[1]


def test_hidden_vertices_do_not_pull():
    sk = _chain()
    truth = np.zeros((3, 3))
    truth[1, 0] = 0.3
    init, tracks, anchors = _two_frames(sk, truth)
    bad = tracks.copy()
    bad[1, -1] += 80.0  # a vertex gone astray (say, it tracks an occluder)
    hidden = np.zeros(bad.shape[:2], dtype=bool)
    hidden[1, -1] = True
    good = pull(sk, init, bad, anchors, CAM, method="lsq", hidden=hidden)
    spoilt = pull(sk, init, bad, anchors, CAM, method="lsq")
    assert abs(good.motion.rotations[1, 1, 0] - 0.3) < 1e-4
    assert abs(spoilt.motion.rotations[1, 1, 0] - 0.3) > 1e-2
    assert good.hidden[1, -1] and np.isnan(good.residuals[0]) is np.False_


def test_lsq_matches_scipy_least_squares():
    sk = _chain()
    rng = np.random.default_rng(3)
    truth = rng.uniform(-0.4, 0.4, (3, 3))
    init, tracks, anchors = _two_frames(sk, truth)
    tracks = tracks + rng.normal(0, 1.0, tracks.shape)
    prob = prepare_problem(sk, anchors, CAM)
    weight = np.ones(anchors.n_points)
    key = prob.params_of(init.rotations[1], init.root_translation[1])
    a, t = init.rotations[1].copy(), init.root_translation[1].copy()
    # converged to the optimum (abs_tolerance=0: only the relative tolerance stops it)
    _, cost = lsq_pull_frame(prob, a, t, tracks[1], weight, key, key, n_iterations=50,
                             damping=1e-3, smoothness=0.0, prior=0.1, abs_tolerance=0.0)
    # an absolute stop ends earlier, within a small fraction of the optimum
    a2, t2 = init.rotations[1].copy(), init.root_translation[1].copy()
    _, cost2 = lsq_pull_frame(prob, a2, t2, tracks[1], weight, key, key, n_iterations=50,
                              damping=1e-3, smoothness=0.0, prior=0.1, abs_tolerance=1e-5)
    assert cost <= cost2 <= cost + 1e-3 * anchors.n_points

    def fun(theta):
        aa, tt = init.rotations[1].copy(), init.root_translation[1].copy()
        prob.set_params(theta, aa, tt)
        return lsq_residuals_and_jacobian(prob, aa, tt, tracks[1], weight, key, key,
                                          smoothness=0.0, prior=0.1)

    sol = least_squares(lambda th: fun(th)[0], key, jac=lambda th: fun(th)[1], method="lm")
    assert cost <= 2 * sol.cost * (1 + 1e-6)


def test_settings_state_and_validation():
    s = PullSettings(adjust=("plane", "x"), segment_adjust={"a": ()}, influence=2,
                     segment_influence={"b": 1}, warm_start="previous", relaxation=1.2)
    meta, arrays = s.to_state()
    back = PullSettings.from_state(json.loads(json.dumps(meta)), arrays)
    assert back == s
    assert s.replace(n_iterations=3).n_iterations == 3
    with pytest.raises(ValueError, match="unknown adjustment"):
        PullSettings(adjust=("twist",))
    with pytest.raises(ValueError, match="influence"):
        PullSettings(influence=4)
    with pytest.raises(ValueError, match="warm_start"):
        PullSettings(warm_start="magic")
    with pytest.raises(TypeError):
        PullSettings("plane")  # keyword-only by convention: positional misuse fails


def test_pull_validation():
    sk = _chain()
    init, tracks, anchors = _two_frames(sk, np.zeros((3, 3)))
    with pytest.raises(ValueError, match="method"):
        pull(sk, init, tracks, anchors, CAM, method="newton")
    with pytest.raises(ValueError, match="tracks"):
        pull(sk, init, tracks[:, :, :1], anchors, CAM)
    with pytest.raises(ValueError, match="frames"):
        pull(sk, init, tracks[:1], anchors, CAM)
    with pytest.raises(ValueError, match="anchors cover"):
        pull(sk, init, tracks[:, :2], anchors, CAM)
    with pytest.raises(TypeError, match="camera"):
        pull(sk, init, tracks, anchors, object())


def test_torque_frame_function_reports_sweeps():
    sk = _chain()
    truth = np.zeros((3, 3))
    truth[1, 0] = 0.2
    init, tracks, anchors = _two_frames(sk, truth)
    prob = prepare_problem(sk, anchors, CAM)
    a, t = init.rotations[1].copy(), init.root_translation[1].copy()
    sweeps, res = torque_pull_frame(prob, a, t, tracks[1], np.ones(anchors.n_points),
                                    n_iterations=50, tolerance=1e-9, max_step=0.5)
    assert 1 <= sweeps < 50 and res < 1e-6


@pytest.mark.parametrize("clip", [False, True])
def test_incremental_subtree_update_matches_forward_kinematics(clip):
    """The torque kernel moves a subtree rigidly; it must equal FK from the new angles."""
    from fauna_nb.capture._kernels import fk_range, pre_joint, rotate_joint_about
    from fauna_nb.capture.pull_torque import _atan2, _rotate_world

    segs = [
        Segment("root", None, (0.0, 1.0, 0.0), (0.0, np.pi / 2, 0.0), 0.3),
        Segment("a", "root", (0.0, 0.0, 0.3), (0.1, 0.2, 0.0), 0.4),
        Segment("b", "a", (0.0, 0.0, 0.4), (0.0, -0.3, 0.1), 0.3),
        Segment("c", "a", (0.05, 0.0, 0.4), (0.2, 0.0, 0.0), 0.2),
        Segment("d", "root", (0.0, 0.1, 0.3), (0.0, 0.0, 0.5), 0.2),
    ]
    sk = Skeleton(segs)
    anchors = _anchors(np.arange(5), np.tile([0.0, 0.0, 0.1], (5, 1)))
    prob = prepare_problem(sk, anchors, CAM)
    rng = np.random.default_rng(3)
    angles = rng.uniform(-0.5, 0.5, (5, 3))
    root_t = np.array([0.1, -0.2, 0.05])
    lower = np.full((5, 3), -np.inf)
    upper = np.full((5, 3), np.inf)
    if clip:
        upper[1] = angles[1] + 0.01
        lower[1] = angles[1] - 0.01
    u = np.array([0.3, -0.2, 0.9])
    u /= np.linalg.norm(u)
    w_inc = np.empty((5, 4, 4))
    fk_range(prob.rest, prob.parents, prob.axes, angles, root_t, w_inc, 0, 5)
    a_inc = angles.copy()
    P, o = np.empty((3, 3)), np.empty(3)
    pre_joint(prob.rest, prob.parents, root_t, w_inc, 1, P, o)
    s = [np.empty((3, 3)) for _ in range(7)]
    _rotate_world(prob.rest, prob.parents, prob.axes, a_inc, root_t, w_inc, 1, 4, P, o, u, 0.3,
                  lower, upper, s[0], s[1], s[2], np.empty(3), s[3], s[4], s[5])
    w_ref = w_inc.copy()
    a_ref = angles.copy()
    fk_range(prob.rest, prob.parents, prob.axes, a_ref, root_t, w_ref, 0, 5)
    rotate_joint_about(prob.rest, prob.parents, prob.axes, a_ref, root_t, w_ref, 1, u, 0.3,
                       lower, upper)
    fk_range(prob.rest, prob.parents, prob.axes, a_ref, root_t, w_ref, 0, 5)
    np.testing.assert_allclose(a_inc, a_ref, atol=1e-12)
    np.testing.assert_allclose(w_inc, w_ref, atol=1e-12)
    # and the untouched branch "d" is bit-for-bit unchanged
    assert np.array_equal(w_inc[4], w_ref[4])
    # the small-angle arctan2 used by the torque kernel
    for y, x in [(1e-3, 1.0), (-0.05, 0.6), (0.3, 1.0), (1.0, -2.0), (0.0, 0.0)]:
        assert abs(_atan2(y, x) - np.arctan2(y, x)) < 1e-15


@pytest.mark.parametrize("camera", [CAM, PerspectiveCamera(400.0, 300.0, 300.0, 4.0)])
def test_lsq_virtual_work_gradient_matches_dense_jacobian(camera):
    """The chord steps' gradient (force and moment sums up the tree) equals J^T r."""
    from fauna_nb.capture._kernels import fk_range
    from fauna_nb.capture.pull_lsq import _axes_origins, _gradient

    sk = _chain()
    rng = np.random.default_rng(5)
    truth = rng.uniform(-0.4, 0.4, (3, 3))
    init, tracks, anchors = _two_frames(sk, truth, np.array([0.05, -0.1, 0.0]))
    prob = prepare_problem(sk, anchors, camera, settings=PullSettings(translate_z=True),
                           supersegments=None)
    weight = rng.uniform(0.2, 1.0, anchors.n_points)
    a, t = init.rotations[1].copy(), np.array([0.01, 0.02, 0.03])
    key = prob.params_of(a, t)
    theta = key + rng.normal(0, 0.05, key.shape)
    prev = key - 0.03
    prob.set_params(theta, a, t)
    r, jac = lsq_residuals_and_jacobian(prob, a, t, tracks[1], weight, prev, key,
                                        smoothness=0.5, prior=0.1)
    n = sk.n_segments
    fk_range(prob.rest, prob.parents, prob.axes, a, t, prob.world, 0, n)
    U, O = np.empty((n, 3, 3)), np.empty((n, 3))
    _axes_origins(prob.rest, prob.parents, prob.axes, a, t, prob.world, U, O)
    g = np.empty(prob.n_params)
    _gradient(prob.world, U, O, prob.cam, prob.pseg, prob.plocal, tracks[1], weight,
              prob.parents, prob.par_seg, prob.par_k, theta, prev, key, prob.is_angle, 0.5, 0.1,
              np.empty((n, 3)), np.empty((n, 3)), np.empty((2, 3)), np.empty(3), np.empty(2), g)
    np.testing.assert_allclose(g, jac.T @ r, rtol=1e-10, atol=1e-9 * np.abs(jac.T @ r).max())
