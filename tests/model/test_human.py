"""Tests of the humanoid preset (fauna_nb.model.presets.human)."""

from __future__ import annotations

import numpy as np
import pytest

from fauna_nb.data import cmu_walk_path
from fauna_nb.io.bvh import read_bvh, write_bvh
from fauna_nb.model import Pose, forward_kinematics, joint_positions, segment_endpoints
from fauna_nb.model.presets import human  # the package's lazy entry point


@pytest.fixture(scope="module")
def cmu():
    return read_bvh(cmu_walk_path())


@pytest.fixture(scope="module")
def person():
    return human()


def test_same_hierarchy_as_cmu(person, cmu):
    sk, _ = cmu
    assert person.names == sk.names
    assert [s.parent for s in person] == [s.parent for s in sk]
    joints = [n for n in person.names if not n.endswith("_end")]
    assert len(joints) == 31 and person.root.name == "Hips"
    for name in (
        "LHipJoint",
        "LeftUpLeg",
        "LeftLeg",
        "LeftFoot",
        "LeftToeBase",
        "LowerBack",
        "Spine",
        "Spine1",
        "Neck",
        "Neck1",
        "Head",
        "LeftShoulder",
        "LeftArm",
        "LeftForeArm",
        "LeftHand",
        "RThumb",
    ):
        assert name in person
    # end sites: one '<parent>_end' leaf per BVH End Site, as read_bvh names them
    ends = [n for n in person.names if n.endswith("_end")]
    assert ends == [
        "LeftToeBase_end",
        "RightToeBase_end",
        "Head_end",
        "LFingers_end",
        "LThumb_end",
        "RFingers_end",
        "RThumb_end",
    ]
    assert all(not person.children(n) for n in ends)
    # same frames as read_bvh: rest rotations identical, translations scaled
    np.testing.assert_array_equal(person.rest_rotations, sk.rest_rotations)
    f = person.metadata["bvh"]["unit_scale"]
    np.testing.assert_allclose(person.rest_translations, f * sk.rest_translations, atol=1e-15)
    np.testing.assert_allclose(person.lengths, f * sk.lengths, rtol=1e-14)


def test_cmu_table_matches_the_bundled_file(person):
    """The preset's table (model layer, no file read) is what the BVH reader gives."""
    import json

    from fauna_nb.io.bvh import read_bvh_skeleton

    base = read_bvh_skeleton(cmu_walk_path())
    ours = dict(person.metadata["bvh"])
    theirs = dict(base.metadata["bvh"])
    assert ours.pop("unit_scale") > 0 and theirs.pop("unit_scale") == 1.0
    assert json.loads(json.dumps(ours)) == json.loads(json.dumps(theirs))
    assert person.euler_sequence == base.euler_sequence


def test_height_scaling():
    a, b = human(1.75), human(1.4)
    np.testing.assert_allclose(b.lengths, a.lengths * 1.4 / 1.75, rtol=1e-12)
    assert b.metadata["height"] == 1.4
    # the definition: hip rise to Head_end + straight thigh and shank, over (1 - ankle share)
    pos = joint_positions(a, Pose.rest(a))
    rise = (
        pos[a.index("Head_end"), 1] - pos[[a.index("LeftUpLeg"), a.index("RightUpLeg")], 1].mean()
    )
    leg = np.mean(
        [a["LeftUpLeg"].length + a["LeftLeg"].length, a["RightUpLeg"].length + a["RightLeg"].length]
    )
    assert (rise + leg) / (1 - 0.039) == pytest.approx(1.75)
    for bad in (0, -1.0, float("nan"), "tall"):
        with pytest.raises((ValueError, TypeError)):
            human(bad)


def test_plausible_proportions(person):
    h = person.metadata["height"]
    thigh, shank = person["LeftUpLeg"].length, person["LeftLeg"].length
    assert 0.2 * h < thigh < 0.3 * h and 0.2 * h < shank < 0.3 * h
    assert abs(person["LeftUpLeg"].length - person["RightUpLeg"].length) < 0.03 * h
    pos = joint_positions(person, Pose.rest(person))
    assert pos[person.index("Head_end"), 1] > pos[person.index("LeftArm"), 1] > 0
    # long axes point along the bones: the thigh's z points down, the spine's up
    world = forward_kinematics(person, Pose.rest(person))
    assert world[person.index("LowerBack"), 1, 2] > 0.9
    assert world[person.index("LeftUpLeg"), 1, 2] < -0.9
    assert world[person.index("LeftUpLeg"), 0, 0] > 0.9  # x lateral: the flexion axis
    _, end = segment_endpoints(person, Pose.rest(person))
    np.testing.assert_allclose(
        end[person.index("LeftUpLeg")], pos[person.index("LeftLeg")], atol=1e-12
    )


def test_groups_volumes_metadata(person):
    groups = {s.group for s in person}
    assert {"pelvis", "spine", "neck", "head", "LL", "RL", "LA", "RA"} == groups
    assert person.group("LL")[0] == "LHipJoint" and "LeftToeBase_end" in person.group("LL")
    assert set(person.group("RA")) >= {"RightShoulder", "RightArm", "RightForeArm", "RThumb"}
    for s in person:
        if s.length > 0 or s.name == "Hips":
            assert s.volume is not None and s.volume.shape == "capsule", s.name
    small = human(0.875)
    assert small["LeftUpLeg"].volume.radius_x == pytest.approx(
        person["LeftUpLeg"].volume.radius_x / 2
    )
    md = person.metadata
    assert md["species"] == "human" and md["height"] == 1.75
    assert md["bvh"]["joints"]["LeftUpLeg"]["channels"] == ["Zrotation", "Yrotation", "Xrotation"]


def test_landmarks(person):
    lm = person.metadata["landmarks"]
    rest = Pose.rest(person)
    world = forward_kinematics(person, rest)

    def point(name):
        seg, p = lm[name]["segment"], np.asarray(lm[name]["point"])
        m = world[person.index(seg)]
        return m[:3, :3] @ p + m[:3, 3]

    pos = joint_positions(person, rest)
    for side in ("Left", "Right"):
        heel, toe, ankle = point(f"{side}Heel"), point(f"{side}Toe"), point(f"{side}Ankle")
        np.testing.assert_allclose(toe, pos[person.index(f"{side}ToeBase_end")], atol=1e-12)
        np.testing.assert_allclose(ankle, pos[person.index(f"{side}Foot")], atol=1e-12)
        assert heel[1] < ankle[1] and heel[2] < ankle[2] < toe[2]  # below, behind; toes forward
    np.testing.assert_allclose(point("HeadTop"), pos[person.index("Head_end")], atol=1e-12)


def test_cmu_motion_drives_human(person):
    f = person.metadata["bvh"]["unit_scale"]
    sk, walk = read_bvh(cmu_walk_path(), scale=f)
    pos = joint_positions(person, walk)
    np.testing.assert_allclose(pos, joint_positions(sk, walk), atol=1e-9)
    h = person.metadata["height"]
    extent = pos[..., 1].max(axis=1) - pos[..., 1].min(axis=1)
    assert 0.8 * h < np.median(extent) < 1.0 * h
    # it walks: the pelvis travels a few metres, at walking speed, and stays at hip height
    hips = pos[:, person.index("Hips")]
    travel = np.linalg.norm(np.diff(hips[:, [0, 2]], axis=0), axis=1).sum()
    seconds = walk.n_frames / walk.fps
    assert travel > 2.0 and 0.4 < travel / seconds < 2.5
    assert 0.5 * h < np.median(hips[:, 1]) < 0.75 * h
    # CMU trial 01_01 is "forward jumps, turn around": the toes touch the ground, and in
    # the jumps both feet leave it together while the pelvis rises
    lt = pos[:, person.index("LeftToeBase_end"), 1]
    rt = pos[:, person.index("RightToeBase_end"), 1]
    assert min(lt.min(), rt.min()) < 0.05 and max(lt.max(), rt.max()) > 0.15
    assert np.corrcoef(lt, rt)[0, 1] > 0.5
    assert hips[:, 1].max() - np.median(hips[:, 1]) > 0.15


def test_human_writes_cmu_style_bvh(person, tmp_path):
    f = person.metadata["bvh"]["unit_scale"]
    _, walk = read_bvh(cmu_walk_path(), scale=f)
    walk = walk.slice(0, 120)
    out = write_bvh(tmp_path / "human.bvh", person, walk)
    text = out.read_text()
    assert "OFFSET 1.36306 -1.79463 0.83929" in text  # back in CMU units
    sk2, walk2 = read_bvh(out, scale=f)
    assert sk2.names == person.names
    np.testing.assert_allclose(walk2.rotations, walk.rotations, atol=1e-7)
    np.testing.assert_allclose(
        joint_positions(sk2, walk2), joint_positions(person, walk), atol=1e-8
    )


def test_rebase_motion_from_other_proportions(person, tmp_path):
    """A CMU-hierarchy file with other bone directions drives human() through rebase_motion."""
    from fauna_nb.io.bvh import rebase_motion

    text = cmu_walk_path().read_text()
    text = text.replace("OFFSET 2.44811 -6.72613 0.00000", "OFFSET 2.0 -6.9 0.5")
    text = text.replace("OFFSET 0.02827 2.03559 -0.19338", "OFFSET 0.3 2.2 0.4")
    lines = text.splitlines(keepends=True)
    src_path = tmp_path / "other.bvh"
    src_path.write_text("".join(lines[:400]).replace("Frames: 2752", "Frames: 213"))
    src, mo = read_bvh(src_path)
    assert not np.allclose(src.rest_rotations, person.rest_rotations)  # other frames
    moved = rebase_motion(mo, src, person)
    out = write_bvh(tmp_path / "rebased.bvh", person, moved)
    a = np.loadtxt(src_path, skiprows=187)
    b = np.loadtxt(out, skiprows=187)
    np.testing.assert_allclose(b[:, 6:], a[:, 6:], atol=1e-6)  # same BVH joint rotations
    same = rebase_motion(mo, src, src)
    np.testing.assert_allclose(same.rotations, mo.rotations, atol=1e-12)
    with pytest.raises(ValueError, match="same segment names"):
        rebase_motion(mo, src, human().replace_segments(person.segments[:-1]))
