"""Forward kinematics, vectorised over frames.

The world transform of segment ``i`` with parent ``p`` is::

    W_i = W_p @ Rest_i @ Rot(theta_i)

and of the root::

    W_root = Trans(t_root) @ Rest_root @ Rot(theta_root)

where ``Rest_i`` is the rest translation and rest rotation of the segment in
its parent's frame, ``Rot(theta_i)`` the joint rotation of the current state
(skeleton's intrinsic Euler sequence) and ``t_root`` the root translation of
the state (world frame). A segment's joint is the origin of its frame; its
end is ``W_i @ (0, 0, length, 1)``.

The hot loop is compiled with numba; :func:`forward_kinematics_reference` is a
plain per-segment Python version kept as the test oracle and benchmark
baseline.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from .motion import Motion, Pose
from .rotations import axis_indices, matrix_from_euler
from .skeleton import Skeleton

__all__ = [
    "SkeletonArrays",
    "forward_kinematics",
    "forward_kinematics_reference",
    "joint_positions",
    "segment_endpoints",
    "points_to_world",
    "rest_world",
    "skeleton_arrays",
]


class SkeletonArrays(NamedTuple):
    """A skeleton's constant inputs of compiled kernels, bundled (numba takes it whole).

    Attributes
    ----------
    rest : ndarray, float64, shape (n_segments, 4, 4)
        Rest transform of each segment in its parent's frame (metres).
    parents : ndarray, int64, shape (n_segments,)
        Parent index, -1 for the root; parents come before their children.
    axes : ndarray, int64, shape (3,)
        The Euler sequence's axes as component indices.
    """

    rest: np.ndarray
    parents: np.ndarray
    axes: np.ndarray


def skeleton_arrays(skeleton: Skeleton) -> SkeletonArrays:
    """The :class:`SkeletonArrays` of a skeleton (contiguous, the kernels' dtypes)."""
    return SkeletonArrays(
        np.ascontiguousarray(skeleton.rest_matrices, dtype=np.float64),
        np.ascontiguousarray(skeleton.parents, dtype=np.int64),
        axis_indices(skeleton.euler_sequence),
    )


@numba.njit(cache=True, fastmath=False, nogil=True)
def _fk_kernel(sk, angles, root_t, out):  # pragma: no cover - compiled
    """World transforms ``out (F, n, 4, 4)`` from ``sk`` (SkeletonArrays), angles, root."""
    rest, parents, axes = sk.rest, sk.parents, sk.axes
    n_frames = angles.shape[0]
    n_seg = angles.shape[1]
    rot = np.empty((3, 3))
    tmp = np.empty((3, 3))
    loc = np.empty((4, 4))
    for f in range(n_frames):
        for i in range(n_seg):
            # joint rotation: product of three elementary rotations
            for r in range(3):
                for c in range(3):
                    rot[r, c] = 1.0 if r == c else 0.0
            for k in range(3):
                a = angles[f, i, k]
                ca = np.cos(a)
                sa = np.sin(a)
                ax = axes[k]
                # tmp = rot @ R_ax(a)
                for r in range(3):
                    for c in range(3):
                        tmp[r, c] = rot[r, c]
                if ax == 0:
                    for r in range(3):
                        rot[r, 1] = tmp[r, 1] * ca + tmp[r, 2] * sa
                        rot[r, 2] = -tmp[r, 1] * sa + tmp[r, 2] * ca
                elif ax == 1:
                    for r in range(3):
                        rot[r, 0] = tmp[r, 0] * ca - tmp[r, 2] * sa
                        rot[r, 2] = tmp[r, 0] * sa + tmp[r, 2] * ca
                else:
                    for r in range(3):
                        rot[r, 0] = tmp[r, 0] * ca + tmp[r, 1] * sa
                        rot[r, 1] = -tmp[r, 0] * sa + tmp[r, 1] * ca
            # local = rest @ [rot 0; 0 1]
            for r in range(3):
                for c in range(3):
                    s = 0.0
                    for k in range(3):
                        s += rest[i, r, k] * rot[k, c]
                    loc[r, c] = s
                loc[r, 3] = rest[i, r, 3]
            loc[3, 0] = 0.0
            loc[3, 1] = 0.0
            loc[3, 2] = 0.0
            loc[3, 3] = 1.0
            p = parents[i]
            if p < 0:
                for r in range(4):
                    for c in range(4):
                        out[f, i, r, c] = loc[r, c]
                for r in range(3):
                    out[f, i, r, 3] += root_t[f, r]
            else:
                for r in range(3):
                    for c in range(4):
                        s = 0.0
                        for k in range(3):
                            s += out[f, p, r, k] * loc[k, c]
                        if c == 3:
                            s += out[f, p, r, 3]
                        out[f, i, r, c] = s
                out[f, i, 3, 0] = 0.0
                out[f, i, 3, 1] = 0.0
                out[f, i, 3, 2] = 0.0
                out[f, i, 3, 3] = 1.0


def _state_arrays(skeleton: Skeleton, state) -> tuple[np.ndarray, np.ndarray, bool]:
    """Return angles (F, n, 3), root translation (F, 3) and whether the input was one pose."""
    if isinstance(state, Pose):
        rot, trans, single = state.rotations[None], state.root_translation[None], True
    elif isinstance(state, Motion):
        rot, trans, single = state.rotations, state.root_translation, False
    elif isinstance(state, tuple) and len(state) == 2:
        rot = np.asarray(state[0], dtype=float)
        trans = np.asarray(state[1], dtype=float)
        single = rot.ndim == 2
        if single:
            rot, trans = rot[None], trans[None]
    else:
        raise TypeError(
            "state must be a Pose, a Motion or a (rotations, root_translation) tuple, "
            f"got {type(state).__name__}"
        )
    if rot.ndim != 3 or rot.shape[1:] != (skeleton.n_segments, 3):
        raise ValueError(
            f"rotations must have shape (n_frames, {skeleton.n_segments}, 3) for skeleton "
            f"{skeleton.name!r}, got {rot.shape}"
        )
    if trans.shape != (rot.shape[0], 3):
        raise ValueError(f"root translation must have shape ({rot.shape[0]}, 3), got {trans.shape}")
    return rot, trans, single


def forward_kinematics(skeleton: Skeleton, state, out: np.ndarray | None = None) -> np.ndarray:
    """World transforms of every segment.

    Parameters
    ----------
    skeleton : Skeleton
    state : Pose, Motion or tuple
        One pose, a motion, or ``(rotations, root_translation)`` with shapes
        ``(n_segments, 3), (3,)`` or ``(n_frames, n_segments, 3), (n_frames, 3)``.
    out : ndarray, optional
        Preallocated output of shape ``(n_frames, n_segments, 4, 4)``, reused
        in hot loops.

    Returns
    -------
    ndarray
        ``(n_segments, 4, 4)`` for one pose or ``(n_frames, n_segments, 4, 4)``:
        homogeneous transforms from each segment's local frame to the world, metres.
    """
    rot, trans, single = _state_arrays(skeleton, state)
    shape = (rot.shape[0], skeleton.n_segments, 4, 4)
    if out is None:
        out = np.empty(shape)
    elif out.shape != shape or out.dtype != np.float64:
        raise ValueError(
            f"out must be a float64 array of shape {shape}, got {out.shape} {out.dtype}"
        )
    _fk_kernel(skeleton_arrays(skeleton), np.ascontiguousarray(rot), np.ascontiguousarray(trans),
               out)
    return out[0] if single else out


def forward_kinematics_reference(skeleton: Skeleton, state) -> np.ndarray:
    """Plain per-segment Python forward kinematics (test oracle and benchmark baseline).

    Same parameters and result as :func:`forward_kinematics`.
    """
    rot, trans, single = _state_arrays(skeleton, state)
    out = np.empty((rot.shape[0], skeleton.n_segments, 4, 4))
    for f in range(rot.shape[0]):
        for i, p in enumerate(skeleton.parents):
            joint = np.eye(4)
            joint[:3, :3] = matrix_from_euler(rot[f, i], skeleton.euler_sequence)
            local = skeleton.rest_matrices[i] @ joint
            if p < 0:
                base = np.eye(4)
                base[:3, 3] = trans[f]
                out[f, i] = base @ local
            else:
                out[f, i] = out[f, p] @ local
    return out[0] if single else out


def rest_world(skeleton: Skeleton) -> np.ndarray:
    """World transforms ``(n_segments, 4, 4)`` of the rest posture (zero joint angles)."""
    return forward_kinematics(skeleton, Pose.rest(skeleton))


def joint_positions(skeleton: Skeleton, state) -> np.ndarray:
    """World positions of every segment's joint (frame origin), metres.

    Returns
    -------
    ndarray, shape (n_segments, 3) or (n_frames, n_segments, 3)
    """
    return forward_kinematics(skeleton, state)[..., :3, 3].copy()


def segment_endpoints(skeleton: Skeleton, state) -> tuple[np.ndarray, np.ndarray]:
    """World start (joint) and end (``length`` along local z) of every segment.

    Returns
    -------
    start, end : ndarray, shape (n_segments, 3) or (n_frames, n_segments, 3)
    """
    w = forward_kinematics(skeleton, state)
    start = w[..., :3, 3]
    end = start + w[..., :3, 2] * skeleton.lengths[:, None]
    return start.copy(), end


def points_to_world(world: np.ndarray, segment_index, local_points) -> np.ndarray:
    """Map points given in segment frames to the world.

    Parameters
    ----------
    world : ndarray, shape (..., n_segments, 4, 4)
        Output of :func:`forward_kinematics`.
    segment_index : array_like of int, shape (n_points,)
        Segment of each point.
    local_points : array_like, shape (n_points, 3)
        Points in their segment's frame, metres.

    Returns
    -------
    ndarray, shape (..., n_points, 3)
    """
    idx = np.asarray(segment_index, dtype=np.intp)
    p = np.asarray(local_points, dtype=float)
    if p.shape != idx.shape + (3,):
        raise ValueError(f"local_points must have shape ({idx.shape[0]}, 3), got {p.shape}")
    m = world[..., idx, :, :]
    return np.einsum("...nij,nj->...ni", m[..., :3, :3], p) + m[..., :3, 3]
