"""Anatomical joint angles: known geometry of the rest horse, signs of flexion, the human."""

from __future__ import annotations

import numpy as np
import pytest

from fauna_nb.model.motion import Motion, Pose
from fauna_nb.model.presets import horse
from fauna_nb.motion import motion_to_dataframe
from fauna_nb.motion.angles import horse_joint_angles, human_joint_angles, joint_angles


@pytest.fixture(scope="module")
def sk():
    return horse()


def test_rest_horse_angles_match_its_built_geometry(sk):
    a = horse_joint_angles(sk, Pose.rest(sk))
    # from the preset's construction (docs/horse_model.md): cannon vertical, pastern at 57
    # deg below horizontal, humerus 55 deg, scapula 52 deg, tibia 62 deg
    expect = {"RF_carpus": 180.0, "RF_fetlock": 213.0, "RF_elbow": 145.0,
              "RF_shoulder": 107.0, "RH_hock": 152.0, "RH_stifle": 117.0, "LH_fetlock": 213.0}
    for seg, v in expect.items():
        assert a[(seg, "included")][0] == pytest.approx(v, abs=1.0), seg
        assert a[(seg, "flexion")][0] == pytest.approx(180.0 - v, abs=1.0), seg


@pytest.mark.parametrize("seg, flex_sign", [("RF_carpus", -1), ("RF_elbow", +1),
                                            ("RH_hock", +1), ("RH_stifle", -1),
                                            ("RF_fetlock", -1), ("LH_fetlock", -1)])
def test_flexing_a_joint_makes_its_anatomical_flexion_grow(sk, seg, flex_sign):
    # docs/joint_limits.md: flexion is -X at carpus, stifle, fetlock and +X at elbow, hock
    rot = np.zeros((2, sk.n_segments, 3))
    rot[1, sk.index(seg), 0] = flex_sign * np.radians(20.0)
    m = Motion(rot, np.zeros((2, 3)), 30.0)
    a = horse_joint_angles(sk, m)[(seg, "flexion")]
    assert a[1] - a[0] == pytest.approx(20.0, abs=0.5)


def test_fetlock_hyperextension_is_negative_flexion(sk):
    rot = np.zeros((1, sk.n_segments, 3))
    rot[0, sk.index("RF_fetlock"), 0] = np.radians(60.0)  # extension (+X), gallop stance
    a = horse_joint_angles(sk, Motion(rot, np.zeros((1, 3)), 30.0))
    assert a[("RF_fetlock", "flexion")][0] == pytest.approx(-93.0, abs=1.0)
    assert a[("RF_fetlock", "included")][0] == pytest.approx(273.0, abs=1.0)


def test_angles_do_not_depend_on_the_direction_of_travel(sk):
    rot = np.zeros((2, sk.n_segments, 3))
    rot[:, sk.index("RF_carpus"), 0] = -0.8
    rot[1, 0, 1] = np.pi  # turned round (about the vertical): now facing -X
    a = horse_joint_angles(sk, Motion(rot, np.zeros((2, 3)), 30.0))
    for key, v in a.items():
        assert v[1] == pytest.approx(v[0], abs=1e-6), key


def test_motion_table_has_the_anatomical_columns(sk):
    m = Motion.rest(sk, 3, 30.0)
    df = motion_to_dataframe(sk, m)
    assert ("RF_fetlock", "anatomical", "included") in df.columns
    assert df.attrs["units"]["anatomical"] == "deg"
    assert np.allclose(df[("RF_fetlock", "anatomical", "included")], 213.0, atol=1.0)
    df2 = motion_to_dataframe(sk, m, anatomical=False)
    assert "anatomical" not in df2.columns.get_level_values(1)


def test_human_walk_has_plausible_opensim_angles():
    from fauna_nb.data import cmu_walk

    skel, motion = cmu_walk()
    a = human_joint_angles(skel, motion)
    assert set(a) == {(f"{n}_{s}", "angle") for n in ("hip_flexion", "knee_angle",
                                                      "ankle_angle") for s in "lr"}
    knee = a[("knee_angle_l", "angle")]
    # forward jumps: deep knee flexion, never much hyperextension
    assert knee.max() > 60 and knee.min() > -15
    assert joint_angles(skel, motion).keys() == a.keys()
    with pytest.raises(ValueError, match="CMU"):
        human_joint_angles(horse(), Motion.rest(horse(), 1, 30.0))
