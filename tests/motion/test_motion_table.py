"""Motion -> DataFrame layout, attrs, long form and the inverse."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from fauna_nb.model import Motion, Segment, Skeleton, joint_positions
from fauna_nb.motion import (
    angles_from_dataframe,
    motion_from_dataframe,
    motion_to_dataframe,
    signal_columns,
    to_long,
)


@pytest.fixture
def leg():
    """A three-segment leg (hip -> knee -> foot) with a toe landmark."""
    segs = [
        Segment("hip", None, length=0.4),
        Segment("knee", "hip", rest_translation=(0, 0, 0.4), length=0.4),
        Segment("foot", "knee", rest_translation=(0, 0, 0.4), length=0.1),
    ]
    return Skeleton(segs, name="leg", metadata={"landmarks": {"toe": ["foot", [0, 0, 0.1]]}})


@pytest.fixture
def motion(leg):
    """Twelve frames of random joint angles (0.2 rad scale) and translations at 50 fps."""
    rng = np.random.default_rng(5)
    return Motion(rng.normal(0, 0.2, (12, 3, 3)), rng.normal(0, 0.5, (12, 3)), fps=50)


def test_layout(leg, motion):
    flags = {"key_frame": np.arange(12) % 4 == 0, "interpolated": np.zeros(12, bool)}
    df = motion_to_dataframe(leg, motion, residuals=np.linspace(0, 1, 12), flags=flags,
                             positions="all", first_frame=100)
    assert df.index.name == "frame" and df.index[0] == 100 and len(df) == 12
    assert list(df.columns.names) == ["segment", "quantity", "component"]
    np.testing.assert_allclose(df["time"], np.arange(100, 112) / 50)
    deg = np.rad2deg(motion.rotations)
    np.testing.assert_allclose(df[("knee", "angle", "flexion")], deg[:, 1, 0])
    np.testing.assert_allclose(df[("foot", "angle", "rotation")], deg[:, 2, 2])
    np.testing.assert_allclose(df[("root", "translation", "y")], motion.root_translation[:, 1])
    jp = joint_positions(leg, motion)
    np.testing.assert_allclose(df[("knee", "position", "z")], jp[:, 1, 2])
    assert ("toe", "position", "x") in df.columns
    assert df[("frame", "flag", "key_frame")].dtype == bool
    np.testing.assert_allclose(df[("frame", "residual", "px")], np.linspace(0, 1, 12))
    a = df.attrs
    assert a["fps"] == 50 and a["units"]["angle"] == "deg" and a["euler_sequence"] == "XYZ"
    assert a["angle_components"] == ["flexion", "abduction", "rotation"]
    assert a["provenance"][-1]["step"] == "motion_to_dataframe"
    json.dumps(a)  # attrs are JSON-serialisable
    cols = signal_columns(df)
    assert ("time", "", "") not in cols and ("frame", "flag", "key_frame") not in cols
    assert ("frame", "residual", "px") in cols


def test_landmark_toe_position(leg):
    """At rest the toe lies 0.9 m along world z from the root; flexing the hip by 90
    degrees about x swings it to -y."""
    rot = np.zeros((2, 3, 3))
    rot[1, 0, 0] = np.pi / 2
    m = Motion(rot, np.zeros((2, 3)), 10)
    df = motion_to_dataframe(leg, m)
    toe = df[[("toe", "position", c) for c in "xyz"]].to_numpy()
    np.testing.assert_allclose(toe[0], [0, 0, 0.9], atol=1e-12)
    np.testing.assert_allclose(toe[1], [0, -0.9, 0], atol=1e-12)


def test_inverse_round_trip(leg, motion):
    for unit in ("deg", "rad"):
        df = motion_to_dataframe(leg, motion, angle_unit=unit, positions="none")
        np.testing.assert_allclose(angles_from_dataframe(df, leg), motion.rotations, atol=1e-12)
        back = motion_from_dataframe(df, leg)
        assert back.fps == motion.fps
        np.testing.assert_allclose(back.root_translation, motion.root_translation)


def test_long_form(leg, motion):
    df = motion_to_dataframe(leg, motion, flags={"key_frame": np.ones(12, bool)})
    lg = to_long(df)
    assert list(lg.columns) == ["frame", "time", "segment", "quantity", "component", "value",
                                "unit"]
    assert len(lg) == 12 * (df.shape[1] - 1)
    row = lg[(lg.frame == 3) & (lg.segment == "knee") & (lg.component == "abduction")]
    assert row["value"].item() == pytest.approx(np.rad2deg(motion.rotations[3, 1, 1]))
    assert row["unit"].item() == "deg"
    wide = lg.pivot_table(index="frame", columns=["segment", "quantity", "component"],
                          values="value")
    assert wide[("knee", "angle", "flexion")].to_numpy() == pytest.approx(
        df[("knee", "angle", "flexion")].to_numpy())


def test_validation(leg, motion):
    with pytest.raises(ValueError, match="positions must be"):
        motion_to_dataframe(leg, motion, positions="bones")
    with pytest.raises(ValueError, match="angle_unit"):
        motion_to_dataframe(leg, motion, angle_unit="grad")
    with pytest.raises(ValueError, match=r"shape \(12,\)"):
        motion_to_dataframe(leg, motion, residuals=np.zeros(5))
    with pytest.raises(TypeError, match="Motion"):
        motion_to_dataframe(leg, motion.rotations)
    bad = Motion(np.zeros((3, 2, 3)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="segments"):
        motion_to_dataframe(leg, bad)
    plain = Skeleton([Segment("a", None)])
    with pytest.warns(UserWarning, match="no landmarks"):
        df = motion_to_dataframe(plain, Motion(np.zeros((2, 1, 3)), np.zeros((2, 3))))
    assert ("a", "position", "x") in df.columns
    with pytest.raises(ValueError, match="no angle columns"):
        angles_from_dataframe(motion_to_dataframe(leg, motion, segments=["knee"]), leg)


def test_horse_preset_columns():
    from fauna_nb.model import presets
    horse = presets.horse()
    m = Motion.rest(horse, 3, fps=60)
    df = motion_to_dataframe(horse, m)
    for limb in ("LF", "RF", "LH", "RH"):
        assert (f"{limb}_toe", "position", "y") in df.columns
        assert (f"{limb}_fetlock", "angle", "flexion") in df.columns
    assert ("withers", "position", "x") in df.columns
    assert isinstance(df.columns, pd.MultiIndex)
