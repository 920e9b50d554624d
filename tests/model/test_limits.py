"""Joint limits: inside tests, projection (lands inside, idempotent, nearest), defaults."""

from __future__ import annotations

import importlib
import math
import re
from importlib import resources

import numpy as np
import pytest

from fauna_nb.model import Pose, Segment, Skeleton
from fauna_nb.model.kinematics import segment_endpoints
from fauna_nb.model.limits import (
    JointLimits,
    LimitTable,
    RangeLimit,
    ReachCone,
    default_horse_limits,
    default_human_limits,
    direction_twist_from_euler,
    with_limits,
)
from fauna_nb.model.rotations import matrix_from_euler

SEQS = ["XYZ", "ZXY", "ZYX", "YXZ"]


def _square_cone(half=0.5, twist=(-0.3, 0.4)):
    """A square of directions around +z: corners at (+-s, +-s, c), counter-clockwise."""
    s = math.sin(half)
    c = math.cos(half)
    poly = [(s, s, c), (-s, s, c), (-s, -s, c), (s, -s, c)]
    return ReachCone(poly, *twist)


def _horse():
    presets = importlib.import_module("fauna_nb.model.presets.horse")
    return presets.horse()


# ------------------------------------------------------------------ RangeLimit
def test_range_contains_known_cases():
    r = RangeLimit.from_degrees((-90, -5, -5), (40, 5, 5))
    assert r.contains(np.radians([0, 0, 0]))
    assert r.contains(np.radians([-90, 5, -5]))  # on the boundary
    assert not r.contains(np.radians([41, 0, 0]))
    assert not r.contains(np.radians([0, 6, 0]))
    # compared modulo 2 pi
    assert r.contains(np.radians([360 + 30, 0, 0]))
    flags = r.contains(np.radians([[0, 0, 0], [50, 0, 0], [0, 0, -10]]))
    assert flags.tolist() == [True, False, False]


def test_range_project_goes_to_nearest_bound_on_the_circle():
    r = RangeLimit((-1.0, -0.1, -0.1), (1.0, 0.1, 0.1))
    np.testing.assert_allclose(r.project([1.5, 0.0, 0.0]), [1.0, 0.0, 0.0])
    np.testing.assert_allclose(r.project([-2.0, 0.3, -0.3]), [-1.0, 0.1, -0.1])
    # 3.0 rad is 2.0 past the top but 2*pi - 3 - 1 = 2.28 short of the bottom
    np.testing.assert_allclose(r.project([3.0, 0, 0]), [1.0, 0, 0])
    # -3.0 wraps: closer to the lower bound
    np.testing.assert_allclose(r.project([-3.0, 0, 0]), [-1.0, 0, 0])
    # inside (modulo 2 pi) stays unchanged, with its original value
    np.testing.assert_array_equal(r.project([2 * np.pi + 0.5, 0, 0]), [2 * np.pi + 0.5, 0, 0])


def test_range_open_axes():
    r = RangeLimit((-np.inf, -1, -1), (np.inf, 1, 1))
    assert r.contains([100.0, 0.5, 0.5])
    np.testing.assert_allclose(r.project([100.0, 2.0, 0.0]), [100.0, 1.0, 0.0])


@pytest.mark.parametrize(
    "lo, hi",
    [
        ((0, 0, 0), (-1, 0, 0)),
        ((0, 0), (1, 1)),
        ((-4, 0, 0), (4, 0, 0)),
        ((np.nan, 0, 0), (1, 1, 1)),
    ],
)
def test_range_bad_input(lo, hi):
    with pytest.raises(ValueError):
        RangeLimit(lo, hi)


# ------------------------------------------------------------------ swing-twist
def test_direction_twist_known_cases():
    d, t = direction_twist_from_euler([0.0, 0.0, 0.3])
    np.testing.assert_allclose(d, [0, 0, 1], atol=1e-15)
    assert t == pytest.approx(0.3)
    d, t = direction_twist_from_euler([0.4, 0.0, 0.0])
    np.testing.assert_allclose(d, [0, -np.sin(0.4), np.cos(0.4)], atol=1e-15)
    assert t == pytest.approx(0.0, abs=1e-15)
    rng = np.random.default_rng(3)
    a = rng.uniform(-1.2, 1.2, (50, 3))
    d, t = direction_twist_from_euler(a)
    np.testing.assert_allclose(d, matrix_from_euler(a)[:, :, 2], atol=1e-12)
    assert d.shape == (50, 3) and t.shape == (50,)


# ------------------------------------------------------------------ ReachCone
def test_cone_inside_known_cases():
    cone = _square_cone()
    assert cone.contains([0.0, 0.0, 0.0])
    assert cone.contains([0.3, 0.0, 0.2])  # flexion 0.3 < 0.5, twist inside
    assert not cone.contains([0.7, 0.0, 0.0])  # too much flexion
    assert not cone.contains([0.0, 0.0, 0.5])  # twist beyond 0.4
    assert not cone.contains([np.pi, 0, 0])  # pointing backwards
    assert cone.contains_direction([0, 0, 1])
    assert not cone.contains_direction([1, 0, 0])
    # a direction past a corner is outside
    assert not cone.contains_direction([0.6, 0.6, 0.5])


def test_cone_validation():
    s, c = math.sin(0.5), math.cos(0.5)
    ccw = [(s, s, c), (-s, s, c), (-s, -s, c), (s, -s, c)]
    with pytest.raises(ValueError, match="counter-clockwise"):
        ReachCone(ccw[::-1])
    with pytest.raises(ValueError, match="at least 3"):
        ReachCone(ccw[:2])
    with pytest.raises(ValueError, match="twist"):
        ReachCone(ccw, 0.5, 0.1)
    with pytest.raises(ValueError, match="shape"):
        ReachCone([(1, 0), (0, 1), (1, 1)])
    with pytest.raises(ValueError, match="zero"):
        ReachCone([(0, 0, 0), (0, 1, 1), (1, 0, 1)])
    # winding twice around the centre
    phi = np.linspace(0, 4 * np.pi, 8, endpoint=False) + 0.1
    twice = np.stack([0.5 * np.cos(phi), 0.5 * np.sin(phi), np.ones(8)], 1)
    with pytest.raises(ValueError):
        ReachCone(twice, centre=(0, 0, 1))


def test_elliptical_cone_contains_its_angle_box_centre_and_excludes_outside():
    cone = ReachCone.elliptical((-40, 35), (-10, 10), (-10, 10), degrees=True)
    assert cone.contains(np.radians([0, 0, 0]))
    assert cone.contains(np.radians([-35, 0, 0]))
    assert not cone.contains(np.radians([-45, 0, 0]))
    assert not cone.contains(np.radians([0, 20, 0]))
    with pytest.raises(ValueError):
        ReachCone.elliptical((0, 1), (0, 1), n=3)
    with pytest.raises(ValueError):
        ReachCone.elliptical((1, 0), (0, 1))


def _limit_cases():
    cone = ReachCone.elliptical((-0.6, 0.9), (-0.4, 0.3), (-0.3, 0.2), n=9)
    return {
        "range": JointLimits(range=RangeLimit((-1.0, -0.2, -0.3), (0.5, 0.2, 0.3))),
        "square": JointLimits(cone=_square_cone()),
        "ellipse": JointLimits(cone=cone),
        "both": JointLimits(range=RangeLimit((-0.4, -0.3, -0.2), (0.8, 0.2, 0.25)), cone=cone),
    }


@pytest.mark.parametrize("seq", SEQS)
@pytest.mark.parametrize("case", ["range", "square", "ellipse", "both"])
def test_projection_lands_inside_and_is_idempotent(case, seq):
    lim = _limit_cases()[case]
    rng = np.random.default_rng(hash((case, seq)) % 2**32)
    x = rng.uniform(-np.pi, np.pi, (400, 3))
    p = lim.project(x, seq)
    assert p.shape == x.shape
    assert lim.contains(p, seq).all()
    np.testing.assert_array_equal(lim.project(p, seq), p)
    # rotations already allowed are returned unchanged
    inside = lim.contains(x, seq)
    np.testing.assert_array_equal(p[inside], x[inside])


def test_projection_single_and_batched_agree():
    lim = _limit_cases()["ellipse"]
    x = np.random.default_rng(5).uniform(-2, 2, (20, 3))
    batched = lim.project(x)
    single = np.array([lim.project(row) for row in x])
    np.testing.assert_array_equal(batched, single)
    assert lim.project(x[0]).shape == (3,)
    assert isinstance(lim.contains(x[0]), bool)
    assert lim.project(x.reshape(4, 5, 3)).shape == (4, 5, 3)


def _boundary_samples(cone: ReachCone, per_edge=400) -> np.ndarray:
    v = cone.vertices
    out = []
    for a, b in zip(v, np.roll(v, -1, axis=0), strict=True):
        t = np.linspace(0, 1, per_edge)[:, None]
        p = (1 - t) * a + t * b
        out.append(p / np.linalg.norm(p, axis=1, keepdims=True))
    return np.concatenate(out)


@pytest.mark.parametrize("case", ["square", "ellipse"])
def test_cone_projection_is_nearest_direction(case):
    cone = _limit_cases()[case].cone
    lim = JointLimits(cone=ReachCone(cone.polygon, -np.pi, np.pi, cone.centre))
    rng = np.random.default_rng(11)
    x = rng.uniform(-2.5, 2.5, (300, 3))
    out = ~lim.contains(x)
    d0, t0 = direction_twist_from_euler(x[out])
    d1, t1 = direction_twist_from_euler(lim.project(x[out]))
    samples = _boundary_samples(cone)
    best = np.arccos(np.clip(d0 @ samples.T, -1, 1)).min(axis=1)
    got = np.arccos(np.clip(np.einsum("ij,ij->i", d0, d1), -1, 1))
    assert np.all(got <= best + 1e-9)
    # full twist range: the twist is kept
    np.testing.assert_allclose(np.cos(t1 - t0), 1.0, atol=1e-9)


def test_twist_is_clamped_to_nearest_bound():
    lim = JointLimits(cone=_square_cone(twist=(-0.3, 0.4)))
    _, t = direction_twist_from_euler(lim.project([0.0, 0.0, 0.9]))
    assert t == pytest.approx(0.4)
    _, t = direction_twist_from_euler(lim.project([0.0, 0.0, -0.9]))
    assert t == pytest.approx(-0.3)


def test_joint_limits_types_and_free():
    assert JointLimits().is_free
    free = JointLimits()
    x = np.array([3.0, -2.0, 1.0])
    np.testing.assert_array_equal(free.project(x), x)
    assert free.contains(x)
    with pytest.raises(TypeError):
        JointLimits(range=(0, 1))
    with pytest.raises(TypeError):
        JointLimits(cone="cone")
    lim = _limit_cases()["square"]
    with pytest.raises(ValueError, match="shape"):
        lim.project([1.0, 2.0])
    with pytest.raises(ValueError, match="finite"):
        lim.project([np.nan, 0, 0])
    with pytest.raises(ValueError, match="Tait-Bryan"):
        lim.project([0, 0, 0], "ZXZ")


def test_limits_hashable_and_comparable():
    a = _limit_cases()["both"]
    b = _limit_cases()["both"]
    assert a == b and hash(a) == hash(b)
    assert a != _limit_cases()["ellipse"]


# ------------------------------------------------------------------ skeleton-level
def _small_skeleton():
    segs = [Segment("root", None, length=0.1, group="body")]
    prev = "root"
    for n in ("a", "b", "c"):
        segs.append(Segment(n, prev, (0, 0, 0.1), length=0.2, group="limb"))
        prev = n
    return Skeleton(segs, name="small")


def test_with_limits_and_table():
    sk = _small_skeleton()
    cases = _limit_cases()
    sk2 = with_limits(sk, {"a": cases["range"], "b": cases["ellipse"], "c": cases["both"]})
    assert sk2["a"].limits == cases["range"] and sk2["root"].limits is None
    assert sk.n_segments == sk2.n_segments and sk["a"].limits is None  # original untouched
    table = LimitTable.from_skeleton(sk2)
    x = np.random.default_rng(2).uniform(-2, 2, (7, 4, 3))
    p = table.project(x)
    assert table.contains(p).all()
    np.testing.assert_array_equal(p[:, 0], x[:, 0])  # free root
    for j, name in enumerate(sk2.names[1:], start=1):
        np.testing.assert_array_equal(p[:, j], sk2[name].limits.project(x[:, j]))
    sub = table.project_subset(x[0], [1, 2])
    np.testing.assert_array_equal(sub[[1, 2]], p[0, [1, 2]])
    np.testing.assert_array_equal(sub[3], x[0, 3])
    pose = table.project_pose(Pose(x[0]))
    np.testing.assert_array_equal(pose.rotations, p[0])
    with pytest.raises(ValueError, match="shape"):
        table.project(np.zeros((3, 3)))


def test_with_limits_bad_input():
    sk = _small_skeleton()
    lim = _limit_cases()["range"]
    with pytest.raises(ValueError, match="not in skeleton"):
        with_limits(sk, {"nope": lim})
    assert with_limits(sk, {"nope": lim}, strict=False)["a"].limits is None
    with pytest.raises(TypeError):
        with_limits(sk, {"a": (0, 1)})
    with pytest.raises(TypeError):
        with_limits(sk, [("a", lim)])


def test_table_is_fast_enough_for_the_pull():
    import time

    sk = _small_skeleton()
    cases = _limit_cases()
    sk2 = with_limits(sk, {"a": cases["range"], "b": cases["ellipse"], "c": cases["square"]})
    table = LimitTable.from_skeleton(sk2)
    x = np.random.default_rng(0).uniform(-2, 2, (4, 3))
    table.project(x)
    n = 2000
    t0 = time.perf_counter()
    for _ in range(n):
        table.project(x)
    per_call = (time.perf_counter() - t0) / n
    assert per_call < 200e-6  # generous: measured ~5 us on the 2-core CI machine


# ------------------------------------------------------------------ defaults
def test_default_horse_limits_cover_the_horse_and_allow_rest():
    sk = _horse()
    lim = default_horse_limits()
    assert set(lim) == set(sk.names) - {"L1"}
    assert all(isinstance(v, JointLimits) and not v.is_free for v in lim.values())
    sk2 = with_limits(sk, lim)
    table = LimitTable.from_skeleton(sk2)
    assert table.contains(np.zeros((sk.n_segments, 3))).all()
    fet = lim["LF_fetlock"].range
    np.testing.assert_allclose(np.degrees([fet.min[0], fet.max[0]]), [-100, 75])
    # gallop stance: the fetlock extends ~60-70 deg beyond standing (docs/joint_limits.md)
    assert np.degrees(fet.max[0]) >= 65
    assert lim["LH_hip"].cone is not None and lim["RF_shoulder"].cone is not None
    assert default_horse_limits() is not lim  # a fresh dict per call


def test_default_horse_flexion_signs_match_the_preset():
    """Carpal flexion (min X) moves the hoof caudally (-X world); elbow flexion (max X)
    brings it cranially; hock flexion (max X) cranially; fetlock flexion (min X) caudally.
    Shoulder flexion is -X and hip flexion +X (reach cones)."""
    sk = _horse()
    lim = default_horse_limits()

    def toe_x(segment, axis_value):
        rot = np.zeros((sk.n_segments, 3))
        rot[sk.index(segment), 0] = axis_value
        leg = segment.split("_")[0]
        end = segment_endpoints(sk, Pose(rot))[1]
        return end[sk.index(f"{leg}_coffin"), 0]

    for seg, bound, direction in [
        ("LF_carpus", "min", -1),
        ("LF_elbow", "max", +1),
        ("LH_hock", "max", +1),
        ("LH_stifle", "min", -1),
        ("RF_fetlock", "min", -1),
    ]:
        value = getattr(lim[seg].range, bound)[0]
        assert direction * (toe_x(seg, value) - toe_x(seg, 0.0)) > 0.01, seg
    # reach cones: shoulder flexion (-X) and hip flexion (+X) are allowed to 30 degrees
    for seg, direction in [("LF_shoulder", -1), ("RH_hip", +1)]:
        value = direction * np.radians(30.0)
        assert lim[seg].contains([value, 0.0, 0.0])
        assert not lim[seg].contains([-direction * np.radians(50.0), 0.0, 0.0])
        moved = toe_x(seg, np.radians(-30.0)) - toe_x(seg, 0.0)
        assert moved < -0.01, seg  # -X always swings the leg caudally


def test_default_human_limits_use_cmu_names():
    text = resources.files("fauna_nb.data").joinpath("cmu_01_01_walk.bvh").read_text()
    names = set(re.findall(r"(?:ROOT|JOINT)\s+(\S+)", text))
    lim = default_human_limits()
    assert set(lim) <= names
    for key in ("LeftUpLeg", "RightLeg", "LeftArm", "RightForeArm", "Neck", "Head"):
        assert key in lim
    zero = np.zeros(3)
    assert all(v.contains(zero) for v in lim.values())


def test_bundled_cmu_walk_lies_inside_default_human_limits():
    from fauna_nb.data import cmu_walk_path
    from fauna_nb.io import bvh

    skeleton, motion = bvh.read_bvh(cmu_walk_path())
    table = LimitTable.from_skeleton(with_limits(skeleton, default_human_limits(), strict=False))
    assert table.contains(motion.rotations).all()


def test_projection_property_hypothesis():
    hyp = pytest.importorskip("hypothesis")
    st = pytest.importorskip("hypothesis.strategies")
    lim = _limit_cases()["both"]
    angle = st.floats(-10.0, 10.0, allow_nan=False)

    @hyp.settings(max_examples=50, deadline=None, derandomize=True)
    @hyp.given(st.tuples(angle, angle, angle), st.sampled_from(SEQS))
    def check(x, seq):
        p = lim.project(np.array(x), seq)
        assert lim.contains(p, seq)
        np.testing.assert_array_equal(lim.project(p, seq), p)

    check()


def test_to_dict_from_dict_round_trip_exactly_through_json():
    import json

    cases = list(_limit_cases().values()) + list(default_horse_limits().values())
    cases.append(JointLimits(range=RangeLimit((-np.inf, -1, -1), (np.inf, 1, 1))))
    for lim in cases:
        d = lim.to_dict()
        back = JointLimits.from_dict(d)
        assert back == lim and back.note == lim.note
        if np.all(np.isfinite(lim.range.min if lim.range else 0.0)):
            assert JointLimits.from_dict(json.loads(json.dumps(d))) == lim
    with pytest.raises(ValueError, match="unknown"):
        JointLimits.from_dict({"ranges": None})
    with pytest.raises(TypeError):
        JointLimits.from_dict([1, 2])
