"""Inverse kinematics: reachable targets within 1 mm, limits respected when out of reach."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from fauna_nb.model import Pose, Segment, Skeleton, forward_kinematics
from fauna_nb.model.ik import IKResult, solve_ik
from fauna_nb.model.kinematics import segment_endpoints
from fauna_nb.model.limits import (
    JointLimits,
    LimitTable,
    RangeLimit,
    ReachCone,
    default_horse_limits,
    with_limits,
)
from fauna_nb.model.rotations import axis_angle_from_matrix, matrix_from_euler
from fauna_nb.model.supersegments import (
    Supersegment,
    apply_supersegment_rotation,
    auto_supersegments,
)

CHAIN = ["b", "c", "d", "e"]


def _arm(rest=True):
    """A root 'a' at the origin and a 4-segment chain b..e of 0.3 m each, pointing up +z
    at rest; with ``rest`` the segments carry small rest rotations."""
    segs = [Segment("a", None, length=0.0)]
    prev = "a"
    for i, n in enumerate(CHAIN):
        rr = (0.1 * i, 0.05, 0.0) if rest else (0.0, 0.0, 0.0)
        segs.append(Segment(n, prev, (0, 0, 0.0 if prev == "a" else 0.3), rr, 0.3))
        prev = n
    return Skeleton(segs, name="arm")


def _limited_arm():
    lim = {n: JointLimits(range=RangeLimit.from_degrees((-30, -10, -10), (30, 10, 10)))
           for n in CHAIN}
    lim["c"] = JointLimits(cone=ReachCone.elliptical((-40, 40), (-20, 20), (-10, 10),
                                                     degrees=True))
    return with_limits(_arm(), lim)


def _tip(sk, pose, name="e"):
    return segment_endpoints(sk, pose)[1][sk.index(name)]


def test_reachable_targets_without_limits():
    sk = _arm()
    rng = np.random.default_rng(0)
    for _ in range(15):
        truth = np.zeros((sk.n_segments, 3))
        truth[1:] = rng.uniform(-1, 1, (4, 3))
        target = _tip(sk, Pose(truth))
        res = solve_ik(sk, Pose.rest(sk), CHAIN, target)
        assert isinstance(res, IKResult)
        assert res.converged and res.error <= 1e-4
        assert np.linalg.norm(_tip(sk, res.pose) - target) == pytest.approx(res.error, abs=1e-12)
        np.testing.assert_array_equal(res.pose.rotations[0], 0.0)  # outside the chain


def test_reachable_targets_with_limits_stay_inside():
    sk = _limited_arm()
    table = LimitTable.from_skeleton(sk)
    rng = np.random.default_rng(1)
    for _ in range(15):
        truth = np.zeros((sk.n_segments, 3))
        truth[1:] = rng.uniform(-1, 1, (4, 3))
        truth = table.project(truth)
        target = _tip(sk, Pose(truth))
        res = solve_ik(sk, Pose.rest(sk), CHAIN, target)
        assert res.error < 1e-3 and res.converged
        assert table.contains(res.pose.rotations).all()


def test_unreachable_without_limits_stretches_towards_target():
    sk = _arm(rest=False)
    target = np.array([0.9, 0.6, 1.5])
    res = solve_ik(sk, Pose.rest(sk), CHAIN, target)
    reach = 4 * 0.3
    assert not res.converged
    assert res.error == pytest.approx(np.linalg.norm(target) - reach, abs=1e-4)


@pytest.mark.parametrize("target", [[2.0, 0.0, 0.0], [0.0, 0.0, -1.1], [0.0, -1.2, 0.0]])
def test_unreachable_because_of_limits_stops_at_limits(target):
    sk = _limited_arm()
    table = LimitTable.from_skeleton(sk)
    res = solve_ik(sk, Pose.rest(sk), CHAIN, target)
    assert not res.converged and res.error > 0.05
    assert table.contains(res.pose.rotations).all()
    assert np.linalg.norm(_tip(sk, res.pose) - target) == pytest.approx(res.error, abs=1e-12)
    # no allowed pose from a seeded sample of the limits does clearly better
    rng = np.random.default_rng(4)
    rot = np.zeros((4000, sk.n_segments, 3))
    rot[:, 1:] = rng.uniform(-1, 1, (4000, 4, 3))
    rot = table.project(rot)
    w = forward_kinematics(sk, (rot, np.zeros((4000, 3))))
    tips = w[:, -1, :3, 3] + 0.3 * w[:, -1, :3, 2]
    best = np.linalg.norm(tips - np.asarray(target), axis=1).min()
    assert res.error <= best + 1e-3


def test_limits_false_ignores_segment_limits():
    sk = _limited_arm()
    res = solve_ik(sk, Pose.rest(sk), CHAIN, [0.0, 0.0, -0.6], limits=False)
    assert res.converged
    lim = {"b": JointLimits(range=RangeLimit((-0.1,) * 3, (0.1,) * 3))}
    res2 = solve_ik(_arm(), Pose.rest(_arm()), CHAIN, [0.0, 0.5, 0.5], limits=lim)
    assert lim["b"].contains(res2.pose.rotations[1])


def test_custom_point_and_supersegment_chain():
    sk = _arm()
    chain = Supersegment("arm", tuple(CHAIN))
    truth = np.zeros((sk.n_segments, 3))
    truth[1:] = 0.3
    point = np.array([0.05, 0.0, 0.15])
    w = forward_kinematics(sk, Pose(truth))
    target = w[-1, :3, :3] @ point + w[-1, :3, 3]
    res = solve_ik(sk, Pose.rest(sk), chain, target, point=point)
    got = forward_kinematics(sk, res.pose)
    assert np.linalg.norm(got[-1, :3, :3] @ point + got[-1, :3, 3] - target) < 1e-4


def test_supersegment_mode_reaches_prorated_targets():
    sk = _arm(rest=False)
    chain = Supersegment("arm", tuple(CHAIN), (1, 2, 2, 1))
    rng = np.random.default_rng(3)
    for _ in range(8):
        truth = apply_supersegment_rotation(Pose.rest(sk), sk, chain, rng.uniform(-0.8, 0.8, 3))
        target = _tip(sk, truth)
        res = solve_ik(sk, Pose.rest(sk), chain, target, mode="supersegment")
        assert res.converged and res.error < 1e-3
        # the result is a pro-rated pose: joint angles proportional to the weights
        idx = sk.indices(CHAIN)
        _, angle = axis_angle_from_matrix(matrix_from_euler(res.pose.rotations[idx]))
        np.testing.assert_allclose(angle / angle[0], [1, 2, 2, 1], rtol=1e-6)


@pytest.mark.parametrize("name", ["LF", "RH", "cervical"])
def test_horse_chains_reach_within_a_millimetre(name):
    presets = importlib.import_module("fauna_nb.model.presets.horse")
    sk = with_limits(presets.horse(), default_horse_limits())
    table = LimitTable.from_skeleton(sk)
    leg = auto_supersegments(sk)[name]
    idx = sk.indices(leg.segments)
    last = leg.segments[-1]
    rng = np.random.default_rng(5)
    for _ in range(4):
        truth = np.zeros((sk.n_segments, 3))
        truth[idx] = rng.uniform(-0.6, 0.6, (len(idx), 3))
        truth = table.project(truth)
        target = _tip(sk, Pose(truth), last)
        res = solve_ik(sk, Pose.rest(sk), leg, target)
        assert res.error < 1e-3
        assert table.contains(res.pose.rotations).all()
        assert np.all(np.abs(res.pose.rotations) <= np.pi)


@pytest.mark.parametrize(
    "kwargs, exc",
    [
        (dict(chain=["b", "d"]), ValueError),
        (dict(chain=["b", "zz"]), ValueError),
        (dict(chain="b"), TypeError),
        (dict(chain=[]), ValueError),
        (dict(target=[1.0, 2.0]), ValueError),
        (dict(target=[np.nan, 0, 0]), ValueError),
        (dict(point=[0, 0]), ValueError),
        (dict(mode="ccd"), ValueError),
        (dict(max_iter=0), ValueError),
        (dict(tol=-1.0), ValueError),
        (dict(limits="yes"), TypeError),
        (dict(restarts=-1), ValueError),
        (dict(damping=0.0), ValueError),
        (dict(pose=Pose(np.zeros((2, 3)))), ValueError),
        (dict(pose=np.zeros((5, 3))), TypeError),
    ],
)
def test_bad_input(kwargs, exc):
    sk = _arm()
    args = dict(pose=Pose.rest(sk), chain=CHAIN, target=[0.1, 0.2, 0.3])
    args.update(kwargs)
    pose, chain, target = args.pop("pose"), args.pop("chain"), args.pop("target")
    with pytest.raises(exc):
        solve_ik(sk, pose, chain, target, **args)


def test_supersegment_mode_with_limits_on_the_horse_neck():
    presets = importlib.import_module("fauna_nb.model.presets.horse")
    sk = with_limits(presets.horse(), default_horse_limits())
    table = LimitTable.from_skeleton(sk)
    neck = auto_supersegments(sk)["cervical"]
    truth = apply_supersegment_rotation(Pose.rest(sk), sk, neck, [0.4, 0.3, 0.0])
    assert table.contains(truth.rotations).all()  # 0.4 rad over 7 joints is within limits
    target = _tip(sk, truth, "C1")
    res = solve_ik(sk, Pose.rest(sk), neck, target, mode="supersegment")
    assert res.converged and res.error < 1e-3
    assert table.contains(res.pose.rotations).all()
    # far beyond what 7 limited joints allow: stops inside the limits with the error reported
    far = target + np.array([0.0, 1.5, 0.0])
    res = solve_ik(sk, Pose.rest(sk), neck, far, mode="supersegment")
    assert not res.converged and res.error > 0.5
    assert table.contains(res.pose.rotations).all()
    assert np.linalg.norm(_tip(sk, res.pose, "C1") - far) == pytest.approx(res.error, abs=1e-12)
