"""Pull a skeleton through named 2D keypoint tracks (what ``fauna-nb pull`` does).

:func:`pull_keypoints` maps bodyparts to segments (same name, or a mapping),
anchors each keypoint to its segment in the anchor frame, freezes the
zero-length leaves (BVH end sites), optionally uses further key frames and
joint limits, and pulls every other frame from the anchor outward with the
temporal prediction of :func:`fauna_nb.capture.pull` (``warm_start="predict"``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from fauna_nb.model.motion import Motion
from fauna_nb.model.skeleton import Skeleton

from .anchors import anchor_points, pixel_array
from .pull_driver import PullResult, pull
from .pull_settings import PullSettings

__all__ = ["KeypointPull", "default_keypoint_settings", "match_bodyparts", "pull_keypoints"]


@dataclass(frozen=True, eq=False)
class KeypointPull:
    """What :func:`pull_keypoints` returns.

    Attributes
    ----------
    result : PullResult
        The pull (``result.motion`` is the motion of every frame).
    bodyparts : list of str
        Bodyparts that pulled, in the order of ``segments``.
    segments : list of str
        Segment of each of them.
    skipped : list of str
        Bodyparts without a segment (ignored).
    missing : list of str
        Bodyparts absent in the anchor frame (they never pull).
    """

    result: PullResult
    bodyparts: list
    segments: list
    skipped: list
    missing: list

    @property
    def motion(self) -> Motion:
        return self.result.motion


def match_bodyparts(skeleton: Skeleton, bodyparts: Sequence[str],
                    mapping: Mapping[str, str] | None = None) -> tuple[list, list, list]:
    """Segments of the bodyparts: ``mapping[part]`` or the segment of the same name.

    Returns
    -------
    (names, segments, skipped) : lists of str

    Raises
    ------
    ValueError
        When a mapping names a segment the skeleton lacks, or nothing matches.
    """
    mapping = dict(mapping or {})
    names, segs = [], []
    for part in bodyparts:
        seg = mapping.get(part, part)
        if seg in skeleton:
            names.append(part)
            segs.append(seg)
        elif part in mapping:
            raise ValueError(f"map {part}={seg}: no segment named {seg!r}")
    if not names:
        raise ValueError(
            "no bodypart matches a segment name; map PART=SEGMENT "
            f"(bodyparts: {list(bodyparts)[:8]}...)"
        )
    return names, segs, [p for p in bodyparts if p not in names]


def default_keypoint_settings(skeleton: Skeleton, method: str = "lsq", *,
                              iterations: int | None = None,
                              tolerance: float | None = None,
                              branches: bool = True,
                              smooth_passes: int = 0) -> PullSettings:
    """Settings for pulling through keypoints from one (or a few) anchor frames.

    The pose is predicted from the previous frames (``warm_start="predict"``),
    zero-length leaves (BVH end sites, no rotation channels) are frozen,
    both methods iterate to a tolerance with a generous cap, torque frames are
    finished by the optimisation pull (``polish``) and depth branches are
    disambiguated (``branches``, :mod:`fauna_nb.capture.branches`).

    Noise-aware: the keypoints' noise level is estimated from the residuals (0 on exact
    2D, where nothing below changes); with noise the out-of-plane angles lean on the
    prediction (``noise_weight``), only bones deeper than their depth's noise are
    branch-tested (``branch_noise_depth``) and the torque sweeps stop at a small part of
    the noise (``noise_tolerance``). ``smooth_passes`` > 0 adds the two-sided refinement
    (``smooth_weight`` 20); it is off by default: on the pull protocol's 1 px noise cases
    it changed the 3D error by less than 0.05 % of height (see docs/pull.md).
    """
    leaves = {
        s.name: () for i, s in enumerate(skeleton.segments)
        if s.length == 0 and not np.any(skeleton.parents == i) and i != 0
    }
    kw = {"warm_start": "predict", "segment_adjust": leaves,
          "n_iterations": 300, "lsq_iterations": 100, "velocity_gain": 0.0,
          "out_of_plane_weight": 0.5, "in_plane_weight": 0.5,
          "rescue_residual": 1.0, "polish": True, "branches": bool(branches),
          # noise-aware: with noisy keypoints (residuals above noise_floor) the out-of-plane
          # angles lean on the prediction (0 on exact 2D: unchanged there)
          # and a bone is branch-tested only when deeper than its depth's noise
          "noise_weight": 60.0, "branch_noise_depth": 2.0,
          # and the torque sweeps stop at a small part of the noise (polish converges)
          "noise_tolerance": 0.001,
          "smooth_passes": int(smooth_passes), "smooth_weight": 20.0}
    if iterations is not None:
        kw["n_iterations" if method == "torque" else "lsq_iterations"] = int(iterations)
    if tolerance is not None:
        kw["tolerance" if method == "torque" else "lsq_tolerance"] = float(tolerance)
    return PullSettings(**kw)


def pull_keypoints(
    skeleton: Skeleton,
    pose,
    points,
    camera,
    *,
    bodyparts: Sequence[str],
    anchor_frame: int = 0,
    mapping: Mapping[str, str] | None = None,
    method: str = "lsq",
    fps: float = 30.0,
    keyframes: Mapping[int, object] | None = None,
    settings: PullSettings | None = None,
    iterations: int | None = None,
    tolerance: float | None = None,
    branches: bool = True,
    smooth_passes: int = 0,
) -> KeypointPull:
    """Pull a skeleton through 2D keypoint tracks from one anchor frame.

    Parameters
    ----------
    skeleton : Skeleton
        The model (e.g. from a BVH file); joint limits on its segments apply.
    pose : Pose or (rotations, root_translation)
        The model's pose in the anchor frame.
    points : array_like, shape (n_frames, n_bodyparts, 2)
        Keypoint tracks in pixels, NaN where missing.
    camera : OrthographicCamera or PerspectiveCamera
    bodyparts : sequence of str, length n_bodyparts
    anchor_frame : int
    mapping : mapping bodypart -> segment name, optional
    method : {"lsq", "torque"}
    fps : float
        Frame rate of the result.
    keyframes : mapping frame -> pose, optional
        Further known poses (the anchor frame's pose is always one): they are
        held exactly and the pull starts from them.
    settings : PullSettings, optional
        Default :func:`default_keypoint_settings`.
    iterations, tolerance : optional
        Override the method's iteration cap and tolerance.
    branches : bool
        Depth-branch disambiguation (default on; ignored with ``settings``).
    smooth_passes : int
        Sweeps of the two-sided refinement after the sequential pull (default 0: off;
        ignored with ``settings``; see :func:`default_keypoint_settings`).

    Returns
    -------
    KeypointPull
    """
    from .anchors import _pose_arrays

    pts_all = pixel_array(points, 3, "points")
    n_frames = pts_all.shape[0]
    if len(bodyparts) != pts_all.shape[1]:
        raise ValueError(f"{len(bodyparts)} bodyparts for {pts_all.shape[1]} tracks")
    a = int(anchor_frame)
    if not 0 <= a < n_frames:
        raise ValueError(f"anchor frame {a} outside the tracks' 0..{n_frames - 1}")
    names, segs, skipped = match_bodyparts(skeleton, bodyparts, mapping)
    cols = [list(bodyparts).index(p) for p in names]
    pts = pts_all[:, cols].copy()
    absent = ~np.all(np.isfinite(pts[a]), axis=1)
    missing = [names[j] for j in np.flatnonzero(absent)]
    rot0, t0 = _pose_arrays(skeleton, pose)
    anchors = anchor_points(skeleton, (rot0, t0), pts[a], camera,
                            candidates=[f"segment:{s}" for s in segs], frame=a)
    pts[:, absent] = np.nan  # vertices absent in the anchor frame must never pull
    if settings is None:
        settings = default_keypoint_settings(skeleton, method, iterations=iterations,
                                             tolerance=tolerance, branches=branches,
                                             smooth_passes=smooth_passes)
    rot = np.repeat(np.asarray(rot0, dtype=float)[None], n_frames, axis=0)
    trans = np.repeat(np.asarray(t0, dtype=float)[None], n_frames, axis=0)
    fixed = {a}
    for f, kp in dict(keyframes or {}).items():
        f = int(f)
        if not 0 <= f < n_frames:
            raise ValueError(f"key frame {f} outside the tracks' 0..{n_frames - 1}")
        r, t = _pose_arrays(skeleton, kp)
        rot[f], trans[f] = r, t
        fixed.add(f)
    init = Motion(rot, trans, fps)
    frames = _pull_order(n_frames, sorted(fixed))
    result = pull(skeleton, init, pts, anchors, camera, method=method, settings=settings,
                  frames=frames)
    return KeypointPull(result, names, segs, skipped, missing)


def _pull_order(n_frames: int, keys: list) -> np.ndarray:
    """Frames to pull, outward from each key frame: forward to the next key frame (or the
    end), then backward from the first key frame to the start."""
    order = []
    for k, key in enumerate(keys):
        stop = keys[k + 1] if k + 1 < len(keys) else n_frames
        order.extend(range(key + 1, stop))
    order.extend(range(keys[0] - 1, -1, -1))
    return np.asarray(order, dtype=np.int64)
