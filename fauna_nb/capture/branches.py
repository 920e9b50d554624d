"""Depth-branch disambiguation of the pull: try the mirror branch of each bone.

Seen through an orthographic camera, a bone turned out of the image plane by
an angle ``beta`` and the same bone turned by ``-beta`` have the same image:
reflecting a segment's subtree about the plane through its joint parallel to
the image (``z -> 2 z_joint - z``) leaves every point on the bones' long
axes where it projects (a perspective camera: approximately). A per-frame
solver started near the image plane may therefore land on the wrong branch,
and it stays there. After each frame's solve, :func:`choose_branches`
compares every bone's depth (the world Z extent of its long axis) with the
depth predicted from the two previous frames (constant velocity), reflects
the subtrees whose depth has the sign opposite to the prediction, proximal
to distal, re-solves the frame from there and keeps the result when it fits
as well, is more continuous in time and (with joint limits) violates them no
more.

The reflection of a subtree is a proper rotation of each of its segments:
with ``S = diag(1, 1, -1)`` (the mirror), a segment's world rotation ``R``
becomes ``S R F``, where ``F = I - 2 n n^T`` reflects the segment's local
frame across the plane containing its long axis (local z) that is normal to
``n``, the image normal seen in the local frame projected onto local xy.
The long axis is mirrored, the frame stays right-handed, and the change is
the smallest such one (no half turn of twist; a bone lying in the image
plane is left as it is); reflecting twice gives the pose back.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from fauna_nb.model.kinematics import forward_kinematics
from fauna_nb.model.rotations import euler_from_matrix
from fauna_nb.model.skeleton import Skeleton

__all__ = [
    "BranchChoice",
    "align_to_prediction",
    "bone_depths",
    "branch_segments",
    "choose_branches",
    "predicted_depths",
    "reflect_subtree",
]

_S = np.diag([1.0, 1.0, -1.0])


def _mirrored(R: np.ndarray) -> np.ndarray:
    """``S R F`` of a world rotation ``R`` (3x3): see the module docstring."""
    n = np.array([R[2, 0], R[2, 1], 0.0])  # R^T e_z, projected onto local xy
    norm = float(np.hypot(n[0], n[1]))
    n = n / norm if norm > 1e-12 else np.array([1.0, 0.0, 0.0])
    F = np.eye(3) - 2.0 * np.outer(n, n)
    return _S @ R @ F


@dataclass(frozen=True)
class BranchChoice:
    """What :func:`choose_branches` did in one frame.

    Attributes
    ----------
    flipped : tuple of int
        Segments whose subtree was reflected (empty when the solve was kept).
    tried : tuple of int
        Segments proposed for a reflection (their depth disagreed with the prediction).
    iterations : int
        Iterations of the re-solve (0 when nothing was tried).
    """

    flipped: tuple
    tried: tuple
    iterations: int


def branch_segments(skeleton: Skeleton, adjustable: np.ndarray | None = None) -> np.ndarray:
    """Segments with a mirror branch: non-root, of positive length, adjustable, and with
    a subtree that is a simple chain (a limb: no branching below).

    Parameters
    ----------
    skeleton : Skeleton
    adjustable : ndarray of bool or int, shape (n_segments,), optional
        Non-zero where the pull may rotate the segment (default: all).

    Returns
    -------
    ndarray of int
        Segment indices in the skeleton's (proximal before distal) order.
    """
    n = skeleton.n_segments
    ok = np.asarray(skeleton.lengths, dtype=float) > 0
    ok[0] = False
    # limbs only: a segment whose subtree is a simple chain (the mirror of a branching
    # subtree, e.g. a spine carrying the shoulders, does not keep the image of the branches)
    parents = np.asarray(skeleton.parents)
    n_children = np.bincount(parents[parents >= 0], minlength=n)
    simple = n_children <= 1
    for i in range(n - 1, 0, -1):  # children after parents: fold the subtree up
        if not simple[i]:
            simple[parents[i]] = False
    ok &= simple
    if adjustable is not None:
        ok &= np.asarray(adjustable).reshape(n) != 0
    return np.flatnonzero(ok).astype(np.int64)


def bone_depths(skeleton: Skeleton, world: np.ndarray) -> np.ndarray:
    """World Z extent of every bone, ``length * (local z axis).z``, model units.

    Parameters
    ----------
    world : ndarray, shape (n_segments, 4, 4)
        World transforms (:func:`fauna_nb.model.forward_kinematics`).

    Returns
    -------
    ndarray, shape (n_segments,)
    """
    return np.asarray(skeleton.lengths, dtype=float) * world[:, 2, 2]


def predicted_depths(depth_prev: np.ndarray, depth_prev2: np.ndarray | None,
                     gain: float = 1.0) -> np.ndarray:
    """Bone depths extrapolated at constant velocity: ``d1 + gain (d1 - d2)``.

    Without a second previous frame the previous depths are the prediction.
    """
    d1 = np.asarray(depth_prev, dtype=float)
    if depth_prev2 is None:
        return d1.copy()
    return d1 + float(gain) * (d1 - np.asarray(depth_prev2, dtype=float))


def _nearest_euler(R: np.ndarray, seq: str, near: np.ndarray) -> np.ndarray:
    """Euler angles of ``R`` (3x3), the one of its two solutions (each angle wrapped by
    2 pi) nearest to ``near``."""
    a = euler_from_matrix(R, seq)
    alt = np.array([a[0] + np.pi, np.pi - a[1], a[2] + np.pi])
    best, best_d = a, np.inf
    for c in (a, alt):
        c = near + (c - near + np.pi) % (2.0 * np.pi) - np.pi
        d = float(np.sum((c - near) ** 2))
        if d < best_d:
            best, best_d = c, d
    return best


def reflect_subtree(skeleton: Skeleton, angles: np.ndarray, root_t: np.ndarray, segment: int,
                    world: np.ndarray | None = None) -> np.ndarray:
    """Joint angles with the subtree of ``segment`` mirrored in depth about its joint.

    Every segment ``s`` of the subtree gets the world rotation ``S R_s F_s`` (see the
    module docstring); the joint of ``segment`` stays, its parent is untouched.

    Parameters
    ----------
    skeleton : Skeleton
    angles : ndarray, shape (n_segments, 3)
        Joint rotations, radians.
    root_t : ndarray, shape (3,)
    segment : int
        A non-root segment.
    world : ndarray, shape (n_segments, 4, 4), optional
        Forward kinematics of the pose (computed when not given).

    Returns
    -------
    ndarray, shape (n_segments, 3)
        New joint angles (a copy); each changed angle triple is the Euler solution
        nearest to the old one.
    """
    seg = int(segment)
    if not 0 < seg < skeleton.n_segments:
        raise ValueError(f"segment must be a non-root segment index, got {segment!r}")
    angles = np.asarray(angles, dtype=float)
    if world is None:
        world = forward_kinematics(skeleton, (angles, np.asarray(root_t, dtype=float)))
    parents = skeleton.parents
    end = seg + 1
    while end < skeleton.n_segments and parents[end] >= seg:  # depth-first: subtree is contiguous
        end += 1
    rest = skeleton.rest_matrices[:, :3, :3]
    new_rot = {}
    out = angles.copy()
    seq = skeleton.euler_sequence
    for s in range(seg, end):
        Rn = _mirrored(world[s, :3, :3])
        new_rot[s] = Rn
        p = int(parents[s])
        Rp = new_rot[p] if p in new_rot else world[p, :3, :3]
        joint = (Rp @ rest[s]).T @ Rn
        out[s] = _nearest_euler(joint, seq, angles[s])
    return out


def align_to_prediction(skeleton: Skeleton, angles: np.ndarray, root_t: np.ndarray,
                        pred_depth: np.ndarray, segments: np.ndarray, *,
                        min_depth: float | np.ndarray = 0.0) -> tuple[np.ndarray, tuple]:
    """Reflect, proximal to distal, the subtrees of the bones whose depth has the sign
    opposite to the predicted one (both larger than ``min_depth`` in size; a scalar or one
    value per segment, shape (n_segments,), model units).

    Used on the prediction before a frame is solved (so that a bone crossing the image
    plane starts on the far side instead of bouncing back) and by :func:`choose_branches`.

    Returns
    -------
    (angles, reflected) : ndarray (n_segments, 3) (a copy), tuple of int
    """
    a = np.asarray(angles, dtype=float).copy()
    t = np.asarray(root_t, dtype=float)
    pred = np.asarray(pred_depth, dtype=float)
    md = np.broadcast_to(np.asarray(min_depth, dtype=float), pred.shape)
    world = forward_kinematics(skeleton, (a, t))
    done = []
    for s in np.asarray(segments, dtype=np.int64):
        s = int(s)
        d = float(skeleton.lengths[s] * world[s, 2, 2])
        if d * pred[s] < 0 and abs(d) > md[s] and abs(pred[s]) > md[s]:
            a = reflect_subtree(skeleton, a, t, s, world)
            world = forward_kinematics(skeleton, (a, t))
            done.append(s)
    return a, tuple(done)


def _depth_cost(d: np.ndarray, pred: np.ndarray, segs: np.ndarray) -> float:
    return float(np.sum((d[segs] - pred[segs]) ** 2))


def choose_branches(
    skeleton: Skeleton,
    angles: np.ndarray,
    root_t: np.ndarray,
    pred_depth: np.ndarray,
    segments: np.ndarray,
    solve: Callable[[np.ndarray, np.ndarray], int],
    residual: Callable[[np.ndarray, np.ndarray], float],
    *,
    limit_violation: Callable[[np.ndarray], float] | None = None,
    residual_slack: float = 0.05,
    min_depth: float | np.ndarray = 0.0,
    residual_ratio: float = 1.05,
) -> tuple[np.ndarray, np.ndarray, BranchChoice]:
    """Keep the depth branch of each bone that is continuous in time.

    Proximal to distal, a segment whose bone depth has the sign opposite to the
    predicted one (``depth * pred < 0``, both larger than ``min_depth`` in size) has
    its subtree reflected (:func:`reflect_subtree`); the frame is then re-solved once
    (``solve``) from the reflected pose. The re-solved pose is kept when its residual
    is at most ``residual_slack`` px above ``residual_ratio`` times the solve's, its depths are
    closer to the prediction (sum of squared differences over ``segments``) and, with
    ``limit_violation``, it violates the joint limits no more. Equal costs keep the
    solve (a deterministic rule).

    Parameters
    ----------
    skeleton : Skeleton
    angles, root_t : ndarray, shapes (n_segments, 3) and (3,)
        The frame's solved pose (not modified).
    pred_depth : ndarray, shape (n_segments,)
        Predicted bone depths (:func:`predicted_depths` of :func:`bone_depths`).
    segments : ndarray of int
        Segments to test (:func:`branch_segments`), proximal before distal.
    solve : callable (angles, root_t) -> iterations
        Re-solves a frame in place from the given start.
    residual : callable (angles, root_t) -> float
        Mean pixel residual of a pose.
    limit_violation : callable angles -> float, optional
        Size of the joint-limit violation of a pose (0 inside the limits).
    residual_slack : float
        Pixels the re-solved branch may fit worse than the solve.
    min_depth : float or ndarray, shape (n_segments,)
        Bones shallower than this (model units) are not tested (their two branches
        nearly coincide).
    residual_ratio : float
        Relative part of the allowed residual increase (1.05: 5 %).

    Returns
    -------
    (angles, root_t, BranchChoice)
        The chosen pose (copies) and what was done.
    """
    a0 = np.asarray(angles, dtype=float).copy()
    t0 = np.asarray(root_t, dtype=float).copy()
    pred = np.asarray(pred_depth, dtype=float)
    segs = np.asarray(segments, dtype=np.int64)
    d0 = bone_depths(skeleton, forward_kinematics(skeleton, (a0, t0)))
    a, tried = align_to_prediction(skeleton, a0, t0, pred, segs, min_depth=min_depth)
    if not tried:
        return a0, t0, BranchChoice((), (), 0)
    a1, t1 = a.copy(), t0.copy()
    it = int(solve(a1, t1))
    r0 = residual(a0, t0)
    r1 = residual(a1, t1)
    d1 = bone_depths(skeleton, forward_kinematics(skeleton, (a1, t1)))
    better = (r1 <= r0 * residual_ratio + residual_slack
              and _depth_cost(d1, pred, segs) < _depth_cost(d0, pred, segs))
    if better and limit_violation is not None:
        better = limit_violation(a1) <= limit_violation(a0) + 1e-9
    if better:
        return a1, t1, BranchChoice(tuple(tried), tuple(tried), it)
    return a0, t0, BranchChoice((), tuple(tried), it)
