"""Joint limits inferred from joint names (fauna_nb.model.limits_by_name)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fauna_nb.io.bvh import read_bvh, read_bvh_skeleton
from fauna_nb.model.limits import with_limits
from fauna_nb.model.limits_by_name import joint_role, limits_by_name, load_limits_json

DATA = Path(__file__).resolve().parents[2] / "benchmarks" / "data"
TAKES = ["cmu_12_01_walk.bvh", "cmu_02_01_walk.bvh", "cmu_16_15_walk.bvh", "cmu_02_03_run.bvh"]
LIMB_ROLES = {"hip", "knee", "ankle", "toe", "shoulder", "elbow", "wrist"}


@pytest.mark.parametrize(
    "name, expected",
    [
        ("LeftUpLeg", ("L", "hip")), ("RightLeg", ("R", "knee")), ("LeftFoot", ("L", "ankle")),
        ("RightToeBase", ("R", "toe")), ("LeftForeArm", ("L", "elbow")),
        ("lfemur", ("L", "hip")), ("rtibia", ("R", "knee")), ("lhumerus", ("L", "shoulder")),
        ("rradius", ("R", "elbow")), ("lowerback", ("", "lowerback")), ("thorax", ("", "spine")),
        ("mixamorig:LeftUpLeg", ("L", "hip")), ("mixamorig:RightForeArm", ("R", "elbow")),
        ("UpperLeg_L", ("L", "hip")), ("LowerLeg_R", ("R", "knee")), ("thigh.L", ("L", "hip")),
        ("Foot_R", ("R", "ankle")), ("Neck", ("", "neck")), ("Head", ("", "head")),
        ("Hips", ("", None)), ("hip", ("", None)), ("root", ("", None)),
        ("LeftHandIndex1", ("L", None)),
    ],
)
def test_joint_role(name, expected):
    assert joint_role(name) == expected


@pytest.mark.parametrize("take", TAKES)
def test_every_take_gets_both_legs_and_arms(take):
    """All four naming schemes of the shared CMU takes: 7 limb roles on each side."""
    sk = read_bvh_skeleton(DATA / take)
    roles = {joint_role(n) for n in sk.names}
    for side in "LR":
        assert {(side, r) for r in LIMB_ROLES} <= roles, take
    _, motion = read_bvh(DATA / take)
    lim = limits_by_name(sk, motion.rotations[0])
    assert len(lim) >= 10
    assert sk.names[0] not in lim  # the root stays free
    # the reference pose is inside every limit kept
    limited = with_limits(sk, lim)
    for i, s in enumerate(limited.segments):
        if s.limits is not None:
            a = (motion.rotations[0, i] + np.pi) % (2 * np.pi) - np.pi
            assert np.all(a >= np.asarray(s.limits.range.min) - np.radians(2.0))
            assert np.all(a <= np.asarray(s.limits.range.max) + np.radians(2.0))


def test_reference_outside_drops_the_limit():
    sk = read_bvh_skeleton(DATA / TAKES[0])
    ref = np.zeros((sk.n_segments, 3))
    assert "LeftLeg" in limits_by_name(sk, ref)
    ref[sk.index("LeftLeg"), 1] = np.radians(60.0)  # knee abduction far outside
    assert "LeftLeg" not in limits_by_name(sk, ref)


def test_load_limits_json(tmp_path):
    sk = read_bvh_skeleton(DATA / TAKES[0])
    p = tmp_path / "lim.json"
    p.write_text(json.dumps({"LeftLeg": {"min_deg": [-5, -5, -5], "max_deg": [150, 5, 5]},
                             "RightLeg": None}))
    lim = load_limits_json(p, sk)
    assert np.allclose(np.degrees(lim["LeftLeg"].range.max), [150, 5, 5])
    assert lim["RightLeg"] is None
    p.write_text(json.dumps({"Nope": None}))
    with pytest.raises(ValueError, match="lim.json.*Nope"):
        load_limits_json(p, sk)
    p.write_text("{not json")
    with pytest.raises(ValueError, match="lim.json"):
        load_limits_json(p, sk)
