"""Supersegments: automatic chains, split/merge, pro-rating that composes back."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from fauna_nb.model import Pose, Segment, Skeleton, forward_kinematics
from fauna_nb.model import supersegments as sseg
from fauna_nb.model.rotations import matrix_from_axis_angle, matrix_from_euler


def _tree(rest=(0.0, 0.0, 0.0)):
    """A little creature: a 3-segment spine (group 'spine') from the root, a 2-segment
    'neck' and a 1-segment 'head' on its end, two 3-segment legs ('L', 'R') on the root,
    and a two-way branch inside group 'tail' (t1 -> t2a, t2b)."""
    segs = [Segment("s1", None, length=0.2, group="spine")]
    segs += [Segment("s2", "s1", (0, 0, 0.2), rest, 0.2, "spine")]
    segs += [Segment("s3", "s2", (0, 0, 0.2), rest, 0.2, "spine")]
    segs += [Segment("n1", "s3", (0, 0, 0.2), rest, 0.15, "neck")]
    segs += [Segment("n2", "n1", (0, 0, 0.15), rest, 0.15, "neck")]
    segs += [Segment("head", "n2", (0, 0, 0.15), rest, 0.1, "head")]
    for side in "LR":
        prev = "s1"
        for k in range(3):
            name = f"{side}{k}"
            segs.append(Segment(name, prev, (0, 0, 0.1), rest, 0.3, side))
            prev = name
    segs += [Segment("t1", "s1", (0, 0, -0.1), rest, 0.1, "tail")]
    segs += [Segment("t2a", "t1", (0, 0, 0.1), rest, 0.1, "tail")]
    segs += [Segment("t2b", "t1", (0, 0, 0.1), rest, 0.1, "tail")]
    return Skeleton(segs, name="tree")


def _horse():
    presets = importlib.import_module("fauna_nb.model.presets.horse")
    return presets.horse()


# ------------------------------------------------------------------ Supersegment
def test_supersegment_validation_and_fractions():
    ss = sseg.Supersegment("neck", ("a", "b", "c"))
    assert ss.weights == (1.0, 1.0, 1.0)
    np.testing.assert_allclose(ss.fractions, [1 / 3] * 3)
    w = sseg.Supersegment("neck", ("a", "b"), (1, 3))
    np.testing.assert_allclose(w.fractions, [0.25, 0.75])
    with pytest.raises(ValueError, match="weights"):
        sseg.Supersegment("x", ("a", "b"), (1.0,))
    with pytest.raises(ValueError, match="weights"):
        sseg.Supersegment("x", ("a", "b"), (1.0, -1.0))
    with pytest.raises(ValueError, match="weights"):
        sseg.Supersegment("x", ("a", "b"), (0.0, 0.0))
    with pytest.raises(ValueError, match="at least one"):
        sseg.Supersegment("x", ())
    with pytest.raises(ValueError, match="repeats"):
        sseg.Supersegment("x", ("a", "a"))
    with pytest.raises(TypeError):
        sseg.Supersegment("x", "abc")
    with pytest.raises(ValueError):
        sseg.Supersegment("", ("a",))


def test_supersegments_validation():
    sk = _tree()
    with pytest.raises(ValueError, match="not a chain"):
        sseg.Supersegments((sseg.Supersegment("x", ("s1", "s3")),), sk)
    with pytest.raises(ValueError, match="not in skeleton"):
        sseg.Supersegments((sseg.Supersegment("x", ("zz",)),), sk)
    with pytest.raises(ValueError, match="two supersegments"):
        sseg.Supersegments(
            (sseg.Supersegment("x", ("s1",)), sseg.Supersegment("y", ("s1", "s2"))), sk)
    with pytest.raises(ValueError, match="unique"):
        sseg.Supersegments((sseg.Supersegment("x", ("s1",)), sseg.Supersegment("x", ("s2",))), sk)
    with pytest.raises(TypeError):
        sseg.Supersegments((("s1",),), sk)


# ------------------------------------------------------------------ automatic chains
def test_auto_supersegments_small_tree():
    sk = _tree()
    ss = sseg.auto_supersegments(sk)
    got = {s.name: s.segments for s in ss}
    assert got == {
        "spine": ("s1", "s2", "s3"),
        "neck": ("n1", "n2"),
        "head": ("head",),
        "L": ("L0", "L1", "L2"),
        "R": ("R0", "R1", "R2"),
        "t1": ("t1",),  # the tail branches at t1: the chain ends there
        "t2a": ("t2a",),
        "t2b": ("t2b",),
    }
    assert sorted(n for s in ss for n in s.segments) == sorted(sk.names)
    assert ss.of("n2").name == "neck"
    assert [s.name for s in ss.multi()] == ["spine", "neck", "L", "R"]
    assert ss["spine"] is ss[0] and "neck" in ss and len(ss) == 8
    with pytest.raises(KeyError):
        ss["nope"]


def test_auto_supersegments_without_groups_end_at_branches():
    segs = [Segment("a", None), Segment("b", "a"), Segment("c", "b"), Segment("d", "c"),
            Segment("e", "c")]
    ss = sseg.auto_supersegments(Skeleton(segs))
    assert [s.segments for s in ss] == [("a", "b", "c"), ("d",), ("e",)]
    assert ss.names == ["a", "d", "e"]


def test_auto_supersegments_horse():
    sk = _horse()
    ss = sseg.auto_supersegments(sk)
    multi = {s.name: s.segments for s in ss.multi()}
    assert set(multi) == {"lumbar", "thoracic", "cervical", "caudal", "head",
                          "LF", "RF", "LH", "RH"}
    assert multi["lumbar"] == tuple(f"L{i}" for i in range(1, 7))
    assert multi["thoracic"] == tuple(f"T{i}" for i in range(18, 0, -1))
    assert multi["cervical"] == tuple(f"C{i}" for i in range(7, 0, -1))
    assert multi["caudal"] == tuple(f"Cd{i}" for i in range(1, 19))
    assert multi["head"] == ("skull", "jaw")
    assert multi["LF"] == ("LF_scapula", "LF_shoulder", "LF_elbow", "LF_carpus",
                           "LF_fetlock", "LF_pastern", "LF_coffin")
    assert multi["RH"] == ("RH_hip", "RH_stifle", "RH_hock", "RH_fetlock", "RH_pastern",
                           "RH_coffin")
    singles = {s.name for s in ss if len(s) == 1}
    assert singles == {"pelvis", "L_eye", "R_eye", "L_ear", "R_ear", "nose"}
    assert sum(len(s) for s in ss) == 83


# ------------------------------------------------------------------ split / merge
def test_split_merge_round_trip():
    sk = _tree()
    ss = sseg.auto_supersegments(sk)
    parts = sseg.split(ss, "spine", "s2")
    assert parts.names[:2] == ["spine/1", "spine/2"]
    assert parts["spine/1"].segments == ("s1",)
    assert parts["spine/2"].segments == ("s2", "s3")
    finer = sseg.split(parts, "spine/2", "s3")
    assert finer["spine/2/2"].segments == ("s3",)
    back = sseg.merge(sseg.merge(finer, "spine/2/1", "spine/2/2"), "spine/1", "spine/2")
    assert back == ss
    # weights survive a round trip
    w = sseg.Supersegments(
        tuple(sseg.Supersegment(s.name, s.segments, tuple(range(1, len(s) + 1))) for s in ss), sk)
    # the order of a and b does not matter
    assert sseg.merge(sseg.split(w, "L", "L2"), "L/2", "L/1") == w


def test_merge_adjacent_groups_and_custom_names():
    sk = _tree()
    ss = sseg.auto_supersegments(sk)
    m = sseg.merge(ss, "spine", "neck", name="axial")
    assert m["axial"].segments == ("s1", "s2", "s3", "n1", "n2")
    assert "spine" not in m and "neck" not in m
    assert sseg.merge(ss, "neck", "head")["neck+head"].segments == ("n1", "n2", "head")
    s = sseg.split(ss, "L", "L1", names=("thigh", "shank"))
    assert s["thigh"].segments == ("L0",) and s["shank"].segments == ("L1", "L2")


def test_split_merge_bad_input():
    ss = sseg.auto_supersegments(_tree())
    with pytest.raises(ValueError, match="not adjacent"):
        sseg.merge(ss, "L", "R")
    with pytest.raises(ValueError, match="not adjacent"):
        sseg.merge(ss, "spine", "head")
    with pytest.raises(ValueError, match="itself"):
        sseg.merge(ss, "L", "L")
    with pytest.raises(ValueError, match="first segment"):
        sseg.split(ss, "L", "L0")
    with pytest.raises(ValueError, match="not in supersegment"):
        sseg.split(ss, "L", "R1")
    with pytest.raises(KeyError):
        sseg.split(ss, "nope", "L1")
    with pytest.raises(ValueError, match="already used"):
        sseg.split(ss, "L", "L1", names=("R", "x"))
    with pytest.raises(TypeError):
        sseg.split([], "L", "L1")


# ------------------------------------------------------------------ pro-rating
def _compose(angles, rests=None, seq="XYZ"):
    """E = R_1 Q_2 R_2 ... Q_n R_n and E0 = Q_2 ... Q_n."""
    r = matrix_from_euler(angles, seq)
    q = np.tile(np.eye(3), (len(r), 1, 1)) if rests is None else matrix_from_euler(rests, seq)
    e, e0 = r[0], np.eye(3)
    for i in range(1, len(r)):
        e = e @ q[i] @ r[i]
        e0 = e0 @ q[i]
    return e, e0


@pytest.mark.parametrize("seq", ["XYZ", "ZXY", "ZYX"])
def test_prorate_composes_back_identity_rest(seq):
    rng = np.random.default_rng(7)
    chain = sseg.Supersegment("neck", tuple(f"C{i}" for i in range(7, 0, -1)))
    for _ in range(20):
        total = rng.uniform(-1.5, 1.5, 3)
        angles = sseg.prorate(total, chain, seq)
        assert angles.shape == (7, 3)
        e, _ = _compose(angles, seq=seq)
        np.testing.assert_allclose(e, matrix_from_euler(total, seq), atol=1e-12)


def test_prorate_uniform_shares_the_angle_equally():
    chain = ("a", "b", "c", "d")
    angles = sseg.prorate([0.8, 0.0, 0.0], chain)
    np.testing.assert_allclose(angles, [[0.2, 0, 0]] * 4, atol=1e-14)
    w = sseg.Supersegment("w", chain, (1, 1, 2, 4))
    np.testing.assert_allclose(sseg.prorate([0.8, 0, 0], w)[:, 0], [0.1, 0.1, 0.2, 0.4], atol=1e-14)


def test_prorate_weights_and_matrix_and_rotvec():
    rng = np.random.default_rng(8)
    chain = sseg.Supersegment("tail", ("a", "b", "c"), (0.5, 2.0, 1.0))
    m = matrix_from_axis_angle(rng.normal(size=3), 2.0)
    e, _ = _compose(sseg.prorate(m, chain))
    np.testing.assert_allclose(e, m, atol=1e-12)
    # more than half a turn only as a rotation vector: 3 * 100 degrees about x
    rv = np.array([np.radians(300.0), 0, 0])
    angles = sseg.prorate(rv, ("a", "b", "c"), kind="rotvec")
    np.testing.assert_allclose(angles[:, 0], np.radians(100.0), atol=1e-12)
    e, _ = _compose(angles)
    np.testing.assert_allclose(e, matrix_from_axis_angle([1, 0, 0], rv[0]), atol=1e-12)
    np.testing.assert_allclose(sseg.prorate(np.zeros(3), chain, kind="rotvec"), 0.0, atol=1e-15)


def test_prorate_composes_back_with_rest_rotations():
    """With the skeleton's rest rotations, the last segment turns by exactly R: E = R E0."""
    sk = _tree(rest=(0.2, -0.3, 0.4))
    chain = sseg.auto_supersegments(sk)["spine"]
    rests = sk.rest_rotations[sk.indices(chain.segments)]
    rng = np.random.default_rng(9)
    for _ in range(10):
        total = rng.uniform(-1, 1, 3)
        angles = sseg.prorate(total, chain, skeleton=sk)
        e, e0 = _compose(angles, rests)
        np.testing.assert_allclose(e, matrix_from_euler(total) @ e0, atol=1e-12)


def test_prorate_bad_input():
    chain = ("a", "b")
    with pytest.raises(ValueError, match="shape"):
        sseg.prorate([1.0, 2.0], chain)
    with pytest.raises(ValueError, match="orthonormal"):
        sseg.prorate(np.ones((3, 3)), chain)
    with pytest.raises(ValueError, match="kind"):
        sseg.prorate([0, 0, 0], chain, kind="quat")
    with pytest.raises(ValueError, match="finite"):
        sseg.prorate([np.nan, 0, 0], chain)
    with pytest.raises(TypeError):
        sseg.prorate([0, 0, 0], "ab")
    with pytest.raises(ValueError, match="not a chain"):
        sseg.prorate([0, 0, 0], ("s1", "s3"), skeleton=_tree())


def test_apply_supersegment_rotation_moves_only_the_chain():
    sk = _tree(rest=(0.1, 0.0, -0.2))
    ss = sseg.auto_supersegments(sk)
    neck = ss["spine"]
    pose = Pose(np.random.default_rng(1).normal(0, 0.2, (sk.n_segments, 3)), [0.1, 0.2, 0.3])
    total = np.array([0.3, -0.2, 0.5])
    new = sseg.apply_supersegment_rotation(pose, sk, neck, total)
    idx = sk.indices(neck.segments)
    others = np.setdiff1d(np.arange(sk.n_segments), idx)
    np.testing.assert_array_equal(new.rotations[others], pose.rotations[others])
    np.testing.assert_array_equal(new.root_translation, pose.root_translation)
    np.testing.assert_allclose(sseg.chain_rotation(sk, new, neck), matrix_from_euler(total),
                               atol=1e-12)
    # world check: last segment's orientation = base frame @ Q_1 @ R @ E0
    w = forward_kinematics(sk, new)
    q = matrix_from_euler(sk.rest_rotations[idx])
    e0 = q[1] @ q[2]
    np.testing.assert_allclose(w[idx[-1], :3, :3], q[0] @ matrix_from_euler(total) @ e0,
                               atol=1e-12)
    # relative: adds on top of the current total
    rel = sseg.apply_supersegment_rotation(new, sk, neck, [0.0, 0.0, 0.2], relative=True)
    np.testing.assert_allclose(sseg.chain_rotation(sk, rel, neck),
                               matrix_from_euler([0, 0, 0.2]) @ matrix_from_euler(total),
                               atol=1e-12)
    with pytest.raises(ValueError, match="segments"):
        sseg.apply_supersegment_rotation(Pose(np.zeros((3, 3))), sk, neck, total)
    with pytest.raises(TypeError):
        sseg.apply_supersegment_rotation("pose", sk, neck, total)


def test_horse_neck_three_dof_drive_21():
    sk = _horse()
    neck = sseg.auto_supersegments(sk)["cervical"]
    pose = sseg.apply_supersegment_rotation(Pose.rest(sk), sk, neck, [0.35, 0.2, 0.0])
    idx = sk.indices(neck.segments)
    assert np.count_nonzero(np.abs(pose.rotations[idx]).sum(axis=1) > 0) == 7
    np.testing.assert_allclose(sseg.chain_rotation(sk, pose, neck),
                               matrix_from_euler([0.35, 0.2, 0.0]), atol=1e-12)
