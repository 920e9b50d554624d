"""Bilateral symmetry helpers of the pull kernels (mirror pairs, left-right axis)."""

import numpy as np

import fauna_nb
from fauna_nb.capture._kernels import lateral_axis, mirror_pairs
from fauna_nb.model import forward_kinematics
from fauna_nb.model.rotations import matrix_from_euler


def _pairs(skeleton, rest=None):
    rest = np.ascontiguousarray(skeleton.rest_matrices if rest is None else rest, dtype=float)
    out = np.zeros((skeleton.n_segments, 3), dtype=np.int64)
    k = mirror_pairs(rest, np.ascontiguousarray(skeleton.parents, dtype=np.int64), out)
    return out[:k]


def test_mirror_pairs_find_the_horses_legs_and_nothing_else():
    sk = fauna_nb.horse()
    names = {(sk.names[i], sk.names[j]) for i, j, _ in _pairs(sk)}
    assert names == {("LH_hip", "RH_hip"), ("LF_scapula", "RF_scapula")}
    # one leg made longer: no longer a mirror image of the other
    rest = sk.rest_matrices.copy()
    rest[sk.index("RH_hock"), :3, 3] *= 1.5
    names = {(sk.names[i], sk.names[j]) for i, j, _ in _pairs(sk, rest)}
    assert names == {("LF_scapula", "RF_scapula")}


def test_lateral_axis_turns_with_the_body_and_falls_back_to_the_image_normal():
    sk = fauna_nb.horse()
    pairs = _pairs(sk)
    n = sk.n_segments
    rot = np.zeros((n, 3))
    axes = []
    for yaw in (0.0, 30.0):
        r = rot.copy()
        world = forward_kinematics(sk, (r, np.zeros(3)))
        R = matrix_from_euler([0.0, np.radians(yaw), 0.0])
        world[:, :3, :] = np.einsum("ij,njk->nik", R, world[:, :3, :])
        out = np.empty(3)
        assert lateral_axis(np.ascontiguousarray(world), pairs, len(pairs), out)
        axes.append(out.copy())
    # the hips and shoulders span the body's width: the axis is (anti)parallel to their offset
    w0 = forward_kinematics(sk, (rot, np.zeros(3)))
    d = w0[sk.index("LH_hip"), :3, 3] - w0[sk.index("RH_hip"), :3, 3]
    assert abs(abs(axes[0] @ d) / np.linalg.norm(d) - 1.0) < 1e-6
    angle = np.degrees(np.arccos(np.clip(abs(axes[0] @ axes[1]), 0.0, 1.0)))
    assert abs(angle - 30.0) < 1e-6
    out = np.empty(3)
    assert not lateral_axis(np.ascontiguousarray(w0), pairs, 0, out)
    np.testing.assert_allclose(out, [0.0, 0.0, 1.0])
