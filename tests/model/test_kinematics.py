"""Forward kinematics against hand-computed cases and the reference loop."""

import numpy as np
import pytest

from fauna_nb.model import (
    Motion,
    Pose,
    Segment,
    Skeleton,
    forward_kinematics,
    forward_kinematics_reference,
    joint_positions,
    points_to_world,
    segment_endpoints,
)


def _arm():
    """Planar two-link arm along world +Y: shoulder at origin, links of 1 m and 0.5 m.

    The upper arm's frame is rotated -90 degrees about X so that its local z
    (long axis) points along world +Y.
    """
    return Skeleton(
        [
            Segment("upper", None, (0, 0, 0), (-np.pi / 2, 0, 0), length=1.0),
            Segment("fore", "upper", (0, 0, 1.0), length=0.5),
        ]
    )


def test_rest_pose_by_hand():
    sk = _arm()
    start, end = segment_endpoints(sk, Pose.rest(sk))
    np.testing.assert_allclose(start, [[0, 0, 0], [0, 1, 0]], atol=1e-15)
    np.testing.assert_allclose(end, [[0, 1, 0], [0, 1.5, 0]], atol=1e-15)


def test_elbow_flexion_by_hand():
    sk = _arm()
    pose = Pose.rest(sk)
    pose.rotations[1, 0] = np.pi / 2  # flex the elbow 90 degrees about its local x
    _, end = segment_endpoints(sk, pose)
    # By hand: the upper frame is Rx(-90), so its y axis is world (0, 0, -1).
    # Rx(+90) turns the forearm's z into -y of the upper frame = world +Z.
    np.testing.assert_allclose(end[1], [0, 1, 0.5], atol=1e-15)


def test_root_translation_and_rotation():
    sk = _arm()
    pose = Pose(np.zeros((2, 3)), np.array([1.0, 2.0, 3.0]))
    pose.rotations[0, 2] = np.pi / 2  # twist about the long axis: positions unchanged
    np.testing.assert_allclose(joint_positions(sk, pose), [[1, 2, 3], [1, 3, 3]], atol=1e-15)


def test_matches_reference_on_random_tree():
    rng = np.random.default_rng(0)
    segs = [Segment("s0", None, (0.1, 0.2, 0.3), (0.3, -0.2, 0.1), 0.5)]
    for i in range(1, 30):
        parent = f"s{rng.integers(0, i)}"
        segs.append(
            Segment(f"s{i}", parent, tuple(rng.normal(size=3)), tuple(rng.normal(size=3)), 0.4)
        )
    for seq in ("XYZ", "ZXY"):
        sk = Skeleton(segs, euler_sequence=seq)
        m = Motion(rng.normal(size=(7, 30, 3)), rng.normal(size=(7, 3)))
        np.testing.assert_allclose(
            forward_kinematics(sk, m), forward_kinematics_reference(sk, m), atol=1e-12
        )


def test_out_buffer_and_points_to_world():
    sk = _arm()
    m = Motion.rest(sk, 3)
    out = np.empty((3, 2, 4, 4))
    w = forward_kinematics(sk, m, out=out)
    assert w is out
    p = points_to_world(w, [1, 0], [[0, 0, 0.5], [0, 0, 0.5]])
    np.testing.assert_allclose(p[0], [[0, 1.5, 0], [0, 0.5, 0]], atol=1e-15)
    with pytest.raises(ValueError, match="out must be"):
        forward_kinematics(sk, m, out=np.empty((2, 2, 4, 4)))


def test_bad_state():
    sk = _arm()
    with pytest.raises(ValueError, match=r"\(n_frames, 2, 3\)"):
        forward_kinematics(sk, Pose(np.zeros((3, 3))))
    with pytest.raises(TypeError, match="Pose, a Motion"):
        forward_kinematics(sk, np.zeros((2, 3)))


def test_rest_world_and_the_bundled_kernel_inputs():
    from fauna_nb.model.kinematics import rest_world, skeleton_arrays
    from fauna_nb.model.presets import horse
    from fauna_nb.model.rotations import axis_indices

    sk = horse()
    np.testing.assert_allclose(rest_world(sk),
                               forward_kinematics_reference(sk, Pose.rest(sk)), atol=1e-12)
    arrs = skeleton_arrays(sk)
    assert arrs.rest.shape == (sk.n_segments, 4, 4) and arrs.parents.dtype == np.int64
    assert arrs.axes.tolist() == [{"X": 0, "Y": 1, "Z": 2}[c] for c in sk.euler_sequence]
    assert axis_indices("ZXY").tolist() == [2, 0, 1]
    with pytest.raises(ValueError, match="Euler sequence"):
        axis_indices("XXY")
