"""Ground-truth experiments for the pull: known motion -> 2D tracks -> pull -> errors.

Used by the tests, the benchmark and ``docs/pull.md``. The recipe
(:func:`ground_truth_pull`):

1. project the joints of a known motion and points along its bones through a
   camera into 2D tracks (optionally with Gaussian pixel noise);
2. anchor every point in frame 0 to its own segment with the true pose;
3. initialise the motion by key-frame interpolation of the true poses every
   ``key_every`` frames (slerp per joint, spline for the root);
4. pull every other frame and compare with the truth: mean 3D joint error as
   a percentage of body height, RMS of the sagittal joint angles, 2D residual.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fauna_nb.model.kinematics import forward_kinematics
from fauna_nb.model.motion import Motion
from fauna_nb.model.rotations import euler_from_matrix, matrix_from_euler
from fauna_nb.model.skeleton import Skeleton

from .anchors import Anchors
from .keyframes import KeyFrames
from .pull_driver import PullResult, pull
from .pull_settings import PullSettings

__all__ = [
    "GroundTruthResult",
    "bone_point_tracks",
    "ground_truth_pull",
    "rotate_motion",
    "sagittal_angles",
]


def rotate_motion(skeleton: Skeleton, motion: Motion, rotation) -> Motion:
    """The motion turned rigidly by a world rotation ``(3, 3)`` about the world origin."""
    R = np.asarray(rotation, dtype=float)
    if R.shape != (3, 3):
        raise ValueError(f"rotation must be (3, 3), got {R.shape}")
    seq = skeleton.euler_sequence
    Rr = skeleton.rest_matrices[0, :3, :3]
    tr = skeleton.rest_matrices[0, :3, 3]
    rot = motion.rotations.copy()
    Q = Rr.T @ R @ Rr @ matrix_from_euler(rot[:, 0], seq)
    rot[:, 0] = np.unwrap(euler_from_matrix(Q, seq), axis=0)
    trans = (motion.root_translation + tr) @ R.T - tr
    return Motion(rot, trans, motion.fps)


def bone_point_tracks(
    skeleton: Skeleton, motion: Motion, camera, *, fractions: Sequence[float] = (1 / 3, 2 / 3)
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """2D tracks of every joint and of points along every bone.

    Returns
    -------
    tracks : ndarray, shape (n_frames, n_points, 2)
        Pixels.
    segment : ndarray of int, shape (n_points,)
        Segment each point belongs to.
    local : ndarray, shape (n_points, 3)
        The point in its segment's frame (``(0, 0, fraction * length)``).
    names : list of str
        ``"<segment>"`` for joints, ``"<segment>@<fraction>"`` for bone points.
    """
    seg, loc, names = [], [], []
    for i, s in enumerate(skeleton.segments):
        seg.append(i)
        loc.append((0.0, 0.0, 0.0))
        names.append(s.name)
        if s.length > 0:
            for fr in fractions:
                seg.append(i)
                loc.append((0.0, 0.0, fr * s.length))
                names.append(f"{s.name}@{fr:.2f}")
    seg = np.array(seg, dtype=np.int64)
    loc = np.array(loc)
    world = forward_kinematics(skeleton, motion)
    ws = world[:, seg]
    pts = np.einsum("fnij,nj->fni", ws[..., :3, :3], loc) + ws[..., :3, 3]
    return camera.project(pts), seg, loc, names


def sagittal_angles(skeleton: Skeleton, world: np.ndarray, segments: Sequence[str]) -> np.ndarray:
    """Joint angles in the image (sagittal) plane, radians.

    For each named segment, the signed angle in the world XY plane between its
    parent's long axis and its own.

    Parameters
    ----------
    world : ndarray, shape (n_frames, n_segments, 4, 4)
    segments : sequence of str

    Returns
    -------
    ndarray, shape (n_frames, len(segments))
    """
    idx = skeleton.indices(segments)
    par = skeleton.parents[idx]
    if np.any(par < 0):
        raise ValueError("sagittal angles need segments with a parent")
    a = world[:, par, :2, 2]
    b = world[:, idx, :2, 2]
    cross = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    dot = np.sum(a * b, axis=-1)
    return np.arctan2(cross, dot)


@dataclass(frozen=True)
class GroundTruthResult:
    """Errors of one ground-truth pull (see :func:`ground_truth_pull`)."""

    method: str
    noise_px: float
    joint_error_pct: float
    angle_rms_deg: float
    residual_px: float
    init_joint_error_pct: float
    init_angle_rms_deg: float
    ms_per_frame: float
    n_points: int
    n_frames: int
    result: PullResult

    def row(self) -> dict:
        """The scalar fields as a dict (for tables)."""
        return {k: getattr(self, k) for k in (
            "method", "noise_px", "joint_error_pct", "angle_rms_deg", "residual_px",
            "init_joint_error_pct", "init_angle_rms_deg", "ms_per_frame", "n_points", "n_frames")}


def ground_truth_pull(
    skeleton: Skeleton,
    truth: Motion,
    camera,
    *,
    method: str = "torque",
    noise_px: float = 0.0,
    key_every: int = 10,
    angle_segments: Sequence[str] = (),
    settings: PullSettings | None = None,
    seed: int = 0,
    fractions: Sequence[float] = (1 / 3, 2 / 3),
) -> GroundTruthResult:
    """Run the ground-truth recipe of the module docstring and measure the errors.

    Parameters
    ----------
    skeleton, truth : Skeleton, Motion
        The known motion.
    camera : Camera
    method : {"torque", "lsq"}
    noise_px : float
        Standard deviation of Gaussian noise added to the 2D tracks (pixels);
        frame 0 (the anchor frame) is left exact.
    key_every : int
        Key frames (true poses) every this many frames, plus the last frame.
    angle_segments : sequence of str
        Segments whose sagittal angle errors are measured.
    settings : PullSettings, optional
    seed : int
        Seed of the noise.

    Returns
    -------
    GroundTruthResult
        Joint error over all joints and pulled frames as % of body height
        (vertical extent of the joints in frame 0), RMS angle error (degrees)
        and mean 2D residual (pixels) over the pulled frames.
    """
    import time

    F = truth.n_frames
    tracks, seg, loc, _ = bone_point_tracks(skeleton, truth, camera, fractions=fractions)
    if noise_px > 0:
        rng = np.random.default_rng(seed)
        noise = rng.normal(0.0, noise_px, tracks.shape)
        noise[0] = 0.0
        tracks = tracks + noise
    anchors = Anchors(seg, loc, np.zeros(len(seg), dtype=np.int64),
                      tuple(f"segment:{skeleton.names[i]}" for i in seg))
    keys = np.unique(np.r_[np.arange(0, F, key_every), F - 1])
    init = KeyFrames.from_motion(truth, keys, euler_sequence=skeleton.euler_sequence).interpolate(
        F, fps=truth.fps
    )
    t0 = time.perf_counter()
    res = pull(skeleton, init, tracks, anchors, camera, method=method, settings=settings)
    elapsed = time.perf_counter() - t0
    w_true = forward_kinematics(skeleton, truth)
    w_pull = forward_kinematics(skeleton, res.motion)
    w_init = forward_kinematics(skeleton, init)
    jt = w_true[:, :, :3, 3]
    height = np.ptp(jt[0, :, 1])
    frames = res.frames

    def joint_err(w):
        return 100.0 * np.linalg.norm(w[frames, :, :3, 3] - jt[frames], axis=-1).mean() / height

    def angle_rms(w):
        if not angle_segments:
            return float("nan")
        a = sagittal_angles(skeleton, w[frames], angle_segments)
        b = sagittal_angles(skeleton, w_true[frames], angle_segments)
        d = np.angle(np.exp(1j * (a - b)))
        return float(np.degrees(np.sqrt(np.mean(d**2))))

    return GroundTruthResult(
        method=method,
        noise_px=float(noise_px),
        joint_error_pct=float(joint_err(w_pull)),
        angle_rms_deg=angle_rms(w_pull),
        residual_px=float(np.nanmean(res.residuals[frames])),
        init_joint_error_pct=float(joint_err(w_init)),
        init_angle_rms_deg=angle_rms(w_init),
        ms_per_frame=1000.0 * elapsed / max(len(frames), 1),
        n_points=int(len(seg)),
        n_frames=int(F),
        result=res,
    )
